//! Evaluation is deterministic: the same seed gives the same results with 1 and 2 threads, with
//! the machine loaded by other work.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use swarmcast_core::scenario::Generator;
use swarmcast_eval::{evaluate, Evaluation, NoProgress, ScenarioSource, TeamSpec};
use swarmcast_planners::PlannerKind;

fn run(threads: usize) -> Evaluation {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let sources = [ScenarioSource::builtin(Generator::AsymmetricSwap)];
    let teams = [
        TeamSpec::CENTRALIZED,
        TeamSpec::uniform(PlannerKind::Cvm),
        TeamSpec::parse_with_model("rnn", None, None).unwrap(),
    ];
    pool.install(|| evaluate(&sources, &teams, 2, 5, &NoProgress).unwrap())
}

/// Spins `n` threads of floating-point work until dropped.
struct Load(Arc<AtomicBool>, Vec<std::thread::JoinHandle<()>>);

impl Load {
    fn start(n: usize) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let handles = (0..n)
            .map(|i| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    let mut x = 1.0 + i as f64;
                    while !stop.load(Ordering::Relaxed) {
                        for _ in 0..10_000 {
                            x = (x * 1.000001).sin().abs() + 1.0;
                        }
                    }
                    std::hint::black_box(x);
                })
            })
            .collect();
        Self(stop, handles)
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
        for h in self.1.drain(..) {
            let _ = h.join();
        }
    }
}

fn outcome(e: &Evaluation) -> String {
    let summaries: Vec<_> = e.summaries.iter().map(|s| s.without_timings()).collect();
    let episodes: Vec<_> = e
        .episodes
        .iter()
        .map(|m| {
            let mut m = m.clone();
            m.step_time_ms = Default::default();
            m.prediction_time_ms = Default::default();
            m.planning_times_ms.clear();
            m.prediction_times_ms.clear();
            m
        })
        .collect();
    serde_json::to_string(&(summaries, episodes)).unwrap()
}

#[test]
fn one_and_two_threads_under_load_give_identical_results() {
    let quiet = run(1);
    let loaded = {
        let _load = Load::start(3);
        run(2)
    };
    assert_eq!(outcome(&quiet), outcome(&loaded));
    // The comparison is not vacuous: every team flew, and their flights differ.
    assert_eq!(quiet.summaries.len(), 3);
    assert!(quiet.summaries.iter().all(|s| s.duration_s.is_some()));
    let durations: Vec<f64> = quiet
        .summaries
        .iter()
        .map(|s| s.duration_s.unwrap().mean)
        .collect();
    assert!(
        durations[0] != durations[1] && durations[1] != durations[2],
        "{durations:?}"
    );
}

#[test]
fn injected_solver_faults_are_counted_and_seeded() {
    let source = ScenarioSource::builtin(Generator::SymmetricSwap).with_overrides(
        &swarmcast_eval::Overrides {
            solver_fault_probability: Some(0.05),
            ..Default::default()
        },
    );
    let teams = [TeamSpec::CENTRALIZED, TeamSpec::uniform(PlannerKind::Cvm)];
    let a = evaluate(std::slice::from_ref(&source), &teams, 1, 0, &NoProgress).unwrap();
    let b = evaluate(&[source], &teams, 1, 0, &NoProgress).unwrap();
    assert_eq!(outcome(&a), outcome(&b));
    for row in &a.summaries {
        // About 5 % of some 700 robot-steps fail on purpose; the fallback keeps them safe.
        assert!(
            (10..=80).contains(&row.solver_failures),
            "{}: {}",
            row.planner,
            row.solver_failures
        );
        assert_eq!(row.collision_instances, 0, "{}", row.planner);
    }
    let bad = ScenarioSource::builtin(Generator::SymmetricSwap).with_overrides(
        &swarmcast_eval::Overrides {
            solver_fault_probability: Some(1.5),
            ..Default::default()
        },
    );
    let err = evaluate(&[bad], &teams, 1, 0, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(err.contains("overrides.solver_fault_probability"), "{err}");
}

#[test]
fn sensing_noise_is_seeded_and_changes_what_the_robots_see() {
    let noisy = |std: f64| {
        ScenarioSource::builtin(Generator::AsymmetricSwap).with_overrides(
            &swarmcast_eval::Overrides {
                sensing: Some(swarmcast_core::scenario::SensingSpec {
                    position_std_m: std,
                    dropout_probability: 0.1,
                    ..Default::default()
                }),
                ..Default::default()
            },
        )
    };
    let teams = [TeamSpec::uniform(PlannerKind::Cvm)];
    let a = evaluate(&[noisy(0.02)], &teams, 1, 0, &NoProgress).unwrap();
    let b = evaluate(&[noisy(0.02)], &teams, 1, 0, &NoProgress).unwrap();
    let perfect = evaluate(
        &[ScenarioSource::builtin(Generator::AsymmetricSwap)],
        &teams,
        1,
        0,
        &NoProgress,
    )
    .unwrap();
    assert_eq!(outcome(&a), outcome(&b), "same seed, same noise");
    let (da, dp) = (
        a.summaries[0].duration_s.unwrap().mean,
        perfect.summaries[0].duration_s.unwrap().mean,
    );
    assert!(da != dp, "the noise reaches the planners");
    assert_eq!(a.summaries[0].collision_instances, 0);
    assert!(a.summaries[0].scenario.contains("sensing 0.02 m"));
}
