//! Benchmarks (`swarmcast bench`): prediction, NMPC, planner and simulation speed, written to
//! `DIR/bench.json`. Single-threaded, on fixed instances, so that runs compare as ratios.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;
use swarmcast_core::metrics::Percentiles;
use swarmcast_core::scenario::Generator;
use swarmcast_core::sim::Simulation;
use swarmcast_io::json::write_json;
use swarmcast_io::results::Provenance;
use swarmcast_lstm::ModelSource;

use crate::machine_reference::MachineReference;
use swarmcast_eval::error::Result;
use swarmcast_eval::progress::Progress;
use swarmcast_eval::team::TeamSpec;

/// Simulation speed of 6 robots and 10 moving obstacles under `go-to-goal`, single-threaded.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SimSpeed {
    /// Robots.
    pub robots: usize,
    /// Moving obstacles.
    pub obstacles: usize,
    /// Planner (the go-to-goal baseline: the loop without solver cost).
    pub planner: String,
    /// Steps simulated.
    pub steps: usize,
    /// Wall time (s).
    pub wall_s: f64,
    /// Steps per second.
    pub steps_per_s: f64,
    /// Simulated time over wall time.
    pub real_time_factor: f64,
}

/// Optimality of the default NMPC against long high-accuracy solves.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ReferenceSummary {
    /// Problems checked.
    pub instances: usize,
    /// Other robots per problem.
    pub neighbours: usize,
    /// Obstacles per problem.
    pub obstacles: usize,
    /// Median of (J_default − J_reference) / |J_reference|.
    pub median_relative_cost_gap: f64,
    /// Share of problems within 1e-3 of the reference.
    pub share_within_1e3: f64,
    /// Largest relative gap.
    pub max_relative_cost_gap: f64,
    /// Largest collision-constraint violation of a default solve (normalised).
    pub max_violation: f64,
}

/// The planner's own solves against a high-accuracy solve of the same problem from the same
/// warm start, sampled in closed loop (robot 0 of the centralized planner, every 10th step of the
/// asymmetric swaps).
#[derive(Clone, Debug, Default, Serialize)]
pub struct ClosedLoopGap {
    /// Robot-steps sampled.
    pub samples: usize,
    /// Median of (J − J_reference) / |J_reference| (negative: the planner found a better point).
    pub median_relative_cost_gap: f64,
    /// Share of samples within 1e-3 above the reference (or below it).
    pub share_within_1e3: f64,
    /// 99th percentile of the gap.
    pub p99_relative_cost_gap: f64,
}

fn closed_loop_gap(scenarios: &[swarmcast_core::scenario::Scenario]) -> ClosedLoopGap {
    let mut gaps = Vec::new();
    for (k, scenario) in scenarios.iter().enumerate() {
        let cfg = swarmcast_mpc::MpcConfig::for_scenario(scenario);
        let reference = swarmcast_mpc::MpcConfig {
            settings: swarmcast_mpc::MpcSettings {
                tolerance: 1e-10,
                max_iterations: 20_000,
                max_solve_time_s: None,
                ..cfg.settings.clone()
            },
            ..cfg.clone()
        };
        let mut planner = swarmcast_planners::Centralized::for_scenario(scenario, false)
            .with_reference_probe(10, reference);
        Simulation::new(scenario, k as u64).run(&mut planner);
        gaps.extend_from_slice(planner.reference_gaps());
    }
    let percentiles = Percentiles::of(&gaps);
    ClosedLoopGap {
        samples: gaps.len(),
        median_relative_cost_gap: percentiles.p50,
        share_within_1e3: gaps.iter().filter(|g| **g <= 1e-3).count() as f64
            / gaps.len().max(1) as f64,
        p99_relative_cost_gap: percentiles.p99,
    }
}

/// Soft (slack penalty) versus hard (ALM) collision constraints, centralized, asymmetric swap.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ModeComparison {
    /// `slack-penalty` or `alm`.
    pub mode: &'static str,
    /// Episodes.
    pub instances: usize,
    /// Planning time per robot-step (ms).
    pub mpc_solve_ms: Percentiles,
    /// Robot-steps with a solver failure.
    pub solver_failures: usize,
    /// Episodes with a collision.
    pub collision_instances: usize,
    /// Smallest robot–robot distance (m).
    pub min_separation_m: f64,
    /// Mean per-robot duration (s).
    pub mean_duration_s: f64,
}

/// One robot's learned prediction of its neighbours (fast f32 path), single-threaded.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PredictTimes {
    /// The model timed.
    pub model: String,
    /// 6-robot team, no obstacles: 5 neighbours.
    pub five_neighbours: Percentiles,
    /// 20 robots and 10 obstacles: 19 neighbours.
    pub nineteen_neighbours_ten_obstacles: Percentiles,
}

/// Times `calls` predictions of all neighbours of robot 0 after 20 observed steps of a
/// `random-goals` world with `robots` robots and `obstacles` obstacles.
pub(crate) fn time_prediction(
    model: &swarmcast_lstm::LstmPredictor,
    robots: usize,
    obstacles: usize,
    calls: usize,
) -> Percentiles {
    use swarmcast_core::predict::{ObservationMemory, Predictor};
    let mut scenario = Generator::random_goals(robots, obstacles, 10)
        .expect("a valid size")
        .generate(0, 0);
    scenario.time_limit_s = 1.0;
    let mut team = TeamSpec::uniform(swarmcast_planners::PlannerKind::GoToGoal)
        .build(&scenario, false)
        .expect("fits");
    let log = Simulation::new(&scenario, 0).run(team.as_mut());
    let mut memory = ObservationMemory::new(20);
    for frame in &log.frames[log.frames.len() - 20..] {
        let robots: Vec<_> = frame
            .states
            .iter()
            .map(|s| swarmcast_core::sim::AgentObservation {
                position: [s[0], s[1], s[2]],
                velocity: [s[3], s[4], s[5]],
            })
            .collect();
        memory.record_frame(0, scenario.dt_s, &robots, &frame.obstacles);
    }
    let mut predictor = model.clone();
    let queries: Vec<usize> = (1..robots).collect();
    let mut out = vec![[0.0; 3]; queries.len() * 20];
    let mut times = Vec::with_capacity(calls);
    for _ in 0..calls {
        let start = Instant::now();
        predictor.predict(&memory, 0, &queries, 20, &mut out);
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    Percentiles::of(&times)
}

/// Everything `bench` measured.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Bench {
    /// The fixed reference workload, timed at the start and the end of the run (their mean):
    /// every timing below is also reported as a multiple of its unit ([`bench_markdown`]).
    pub reference: MachineReference,
    /// Learned prediction (absent when no model is found).
    pub predict_ms: Option<PredictTimes>,
    /// CPU and core count.
    pub machine: String,
    /// One robot's NMPC solve among 6 robots in `asymmetric-swap` (centralized, closed loop).
    pub mpc_solve_ms: Percentiles,
    /// The same with a single PANOC start (`vertical_starts = false`), in the same run.
    pub mpc_solve_ms_single_start: Percentiles,
    /// Mean duration of those episodes (s): with the vertical starts, and with a single start.
    pub mpc_mean_duration_s: [f64; 2],
    /// One robot's NMPC solve with 9 other robots and 10 obstacles in `random-goals`.
    pub mpc_solve_ms_random_goals: Percentiles,
    /// The whole centralized step of 6 robots in `asymmetric-swap`.
    pub centralized_step_ms: Percentiles,
    /// One decentralized CVM robot's whole step (prediction of 5 neighbours + NMPC), `asymmetric-swap`.
    pub decentralized_step_ms: Percentiles,
    /// One decentralized RNN-MPC robot's step and its parts, `asymmetric-swap` (absent without
    /// a model).
    pub decentralized_rnn_step_ms: Option<StepParts>,
    /// Solver failures over the measured episodes (robot-steps).
    pub solver_failures: usize,
    /// The default NMPC against long high-accuracy solves.
    pub mpc_reference: ReferenceSummary,
    /// The same in closed loop, from the planner's own warm starts.
    pub mpc_closed_loop_gap: ClosedLoopGap,
    /// The same with a single PANOC start.
    pub mpc_closed_loop_gap_single_start: ClosedLoopGap,
    /// Soft and hard collision constraints compared.
    pub constraint_modes: Vec<ModeComparison>,
    /// Simulation speed.
    pub simulation: SimSpeed,
}

fn compare_modes(
    scenarios: &[swarmcast_core::scenario::Scenario],
    progress: &dyn Progress,
) -> Vec<ModeComparison> {
    use swarmcast_core::metrics::{EpisodeMetrics, Summary};
    use swarmcast_mpc::ConstraintMode;
    [("slack-penalty", ConstraintMode::SlackPenalty), ("alm", ConstraintMode::alm())]
        .into_iter()
        .map(|(name, mode)| {
            let mut times = Vec::new();
            let mut episodes = Vec::new();
            for (k, scenario) in scenarios.iter().enumerate() {
                let mut scenario = scenario.clone();
                scenario.planner.mpc.constraint_mode = mode;
                let mut planner = swarmcast_planners::Centralized::for_scenario(&scenario, false);
                let log = Simulation::new(&scenario, k as u64).run(&mut planner);
                times.extend(log.commands.iter().flat_map(|s| s.iter().map(|c| c.planning_time_s * 1e3)));
                episodes.push(EpisodeMetrics::from_log(&log));
            }
            let summary = Summary::of("asymmetric-swap", name, &episodes);
            let row = ModeComparison {
                mode: name,
                instances: scenarios.len(),
                mpc_solve_ms: Percentiles::of(&times),
                solver_failures: summary.solver_failures,
                collision_instances: summary.collision_instances,
                min_separation_m: summary.min_separation_m,
                mean_duration_s: summary.duration_s.map_or(f64::NAN, |d| d.mean),
            };
            progress.note(&format!(
                "constraints {name:>13}: solve p50 {:.3} / p99 {:.3} / max {:.3} ms, failures {}, collision instances {}, min separation {:.3} m, mean duration {:.2} s",
                row.mpc_solve_ms.p50, row.mpc_solve_ms.p99, row.mpc_solve_ms.max, row.solver_failures, row.collision_instances, row.min_separation_m, row.mean_duration_s
            ));
            row
        })
        .collect()
}

/// Planning times (ms) of closed-loop episodes on one thread.
pub struct PlannerTimings {
    /// Each robot's whole step (prediction + NMPC).
    pub per_robot: Vec<f64>,
    /// The part of each robot's step spent predicting its neighbours (same order).
    pub prediction: Vec<f64>,
    /// The sum over robots of each simulation step.
    pub per_step: Vec<f64>,
    /// Robot-steps whose solve failed.
    pub failures: usize,
    /// Mean duration of the robots that reached their goals (s).
    pub mean_duration_s: f64,
}

/// Runs `planner` on each scenario single-threaded and collects its planning times.
pub fn planner_timings(
    planner: &TeamSpec,
    scenarios: &[swarmcast_core::scenario::Scenario],
) -> PlannerTimings {
    let mut t = PlannerTimings {
        per_robot: Vec::new(),
        prediction: Vec::new(),
        per_step: Vec::new(),
        failures: 0,
        mean_duration_s: 0.0,
    };
    let mut durations = Vec::new();
    for (k, scenario) in scenarios.iter().enumerate() {
        let mut team = planner
            .build(scenario, false)
            .expect("bench planners fit their scenarios");
        let log = Simulation::new(scenario, k as u64).run(team.as_mut());
        let metrics = swarmcast_core::metrics::EpisodeMetrics::from_log(&log);
        durations.extend(metrics.robots.iter().filter_map(|r| r.duration_s));
        for step in &log.commands {
            t.per_step
                .push(step.iter().map(|c| c.planning_time_s * 1e3).sum());
            t.per_robot
                .extend(step.iter().map(|c| c.planning_time_s * 1e3));
            t.prediction
                .extend(step.iter().map(|c| c.prediction_time_s * 1e3));
            t.failures += step.iter().filter(|c| c.solver_failed).count();
        }
    }
    t.mean_duration_s = durations.iter().sum::<f64>() / durations.len().max(1) as f64;
    t
}

/// A decentralized robot's step split into its parts (ms).
#[derive(Clone, Debug, Default, Serialize)]
pub struct StepParts {
    /// Planner name.
    pub planner: String,
    /// Robot-steps measured.
    pub robot_steps: usize,
    /// Prediction + NMPC.
    pub step: Percentiles,
    /// Prediction (ms).
    pub prediction: Percentiles,
    /// NMPC and the rest (ms).
    pub nmpc: Percentiles,
}

impl StepParts {
    fn of(planner: String, t: &PlannerTimings) -> Self {
        let nmpc: Vec<f64> = t
            .per_robot
            .iter()
            .zip(&t.prediction)
            .map(|(s, p)| s - p)
            .collect();
        Self {
            planner,
            robot_steps: t.per_robot.len(),
            step: Percentiles::of(&t.per_robot),
            prediction: Percentiles::of(&t.prediction),
            nmpc: Percentiles::of(&nmpc),
        }
    }

    fn line(&self) -> String {
        format!(
            "decentralized {} robot step, 6 robots (asymmetric-swap, {} robot-steps): whole p50 {:.3} / p99 {:.3} / max {:.3} ms; prediction p50 {:.3}; NMPC p50 {:.3} ms",
            self.planner,
            self.robot_steps,
            self.step.p50,
            self.step.p99,
            self.step.max,
            self.prediction.p50,
            self.nmpc.p50
        )
    }
}

/// Writes `out/bench.md`, the results page of `run` under `provenance`, and returns its body.
pub fn write_page(out: &Path, run: &Bench, provenance: &Provenance) -> Result<String> {
    let page = bench_markdown(run);
    swarmcast_io::results::write_page(&out.join("bench.md"), provenance, "Benchmarks", &page)?;
    Ok(page)
}

/// The results page of a benchmark run: every timing in ms and as a multiple of the run's
/// machine unit ([`MachineReference::unit_ms`]), so that runs on different machines, or in a
/// virtual machine's fast and slow phases, compare as ratios.
pub fn bench_markdown(b: &Bench) -> String {
    use std::fmt::Write as _;
    let r = &b.reference;
    let mut t = format!(
        "Machine unit: {:.3} ms, the geometric mean of a fixed 128³ f32 matrix product ({:.3} ms) \
         and a chain of 2²¹ dependent f64 multiply-adds ({:.3} ms), timed at the start and the \
         end of this run (`swarmcast_reports::machine_reference`). Ratios are timings divided by \
         it; compare those across runs.\n\n\
         | timing | p50 ms | p99 ms | p50 / unit | p99 / unit |\n|---|---|---|---|---|\n",
        r.unit_ms(),
        r.gemm_ms,
        r.scalar_ms
    );
    let mut row = |name: &str, p: &Percentiles| {
        let _ = writeln!(
            t,
            "| {name} | {:.3} | {:.3} | {:.3} | {:.3} |",
            p.p50,
            p.p99,
            r.ratio(p.p50),
            r.ratio(p.p99)
        );
    };
    if let Some(p) = &b.predict_ms {
        row(
            &format!("prediction of 5 neighbours (`{}`)", p.model),
            &p.five_neighbours,
        );
        row(
            &format!("prediction of 19 neighbours and 10 walkers (`{}`)", p.model),
            &p.nineteen_neighbours_ten_obstacles,
        );
    }
    if let Some(s) = &b.decentralized_rnn_step_ms {
        row(&format!("{} robot step, 6-robot swap", s.planner), &s.step);
        row("… of which prediction", &s.prediction);
        row("… of which NMPC", &s.nmpc);
    }
    if b.simulation.steps > 0 {
        row(
            "NMPC solve, 6-robot swap (centralized, closed loop)",
            &b.mpc_solve_ms,
        );
        row("NMPC solve, single start", &b.mpc_solve_ms_single_start);
        row(
            "NMPC solve, 10 robots and 10 walkers",
            &b.mpc_solve_ms_random_goals,
        );
        row("centralized step, 6 robots", &b.centralized_step_ms);
        row("cvm robot step, 6-robot swap", &b.decentralized_step_ms);
        let _ = write!(
            t,
            "\nNMPC quality: {:.1} % of {} closed-loop solves within 1e-3 of a high-accuracy \
             solve (relative cost; p99 gap {:.1e}); {} solver failures. Simulation: {} robots \
             and {} walkers with {} at {:.1} × real time.\n",
            100.0 * b.mpc_closed_loop_gap.share_within_1e3,
            b.mpc_closed_loop_gap.samples,
            b.mpc_closed_loop_gap.p99_relative_cost_gap,
            b.solver_failures,
            b.simulation.robots,
            b.simulation.obstacles,
            b.simulation.planner,
            b.simulation.real_time_factor
        );
    }
    t
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!(
        "{cpu}, {} logical cores",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    )
}

/// Runs the benchmarks and writes `out/bench.json`; `model` is the learned predictor to time,
/// `steps` the simulated steps of the simulation-speed run, `settings` the planner settings of
/// every MPC-based timing (the defaults without).
pub fn bench(
    out: &Path,
    steps: usize,
    model: &ModelSource,
    predict_only: bool,
    settings: Option<&swarmcast_core::config::PlannerSettings>,
    progress: &dyn Progress,
) -> Result<Bench> {
    let reference_at_start = MachineReference::measure();
    let with_settings = |mut scenario: swarmcast_core::scenario::Scenario| {
        if let Some(settings) = settings {
            scenario.planner = settings.clone();
        }
        scenario
    };
    let predict_ms = match model.predictor() {
        Ok(p) => {
            let times = PredictTimes {
                model: model.to_string(),
                five_neighbours: time_prediction(&p, 6, 0, 2000),
                nineteen_neighbours_ten_obstacles: time_prediction(&p, 20, 10, 500),
            };
            progress.note(&format!(
                "prediction ({}): 5 neighbours p50 {:.3} / p99 {:.3} ms; 19 neighbours + 10 obstacles p50 {:.3} / p99 {:.3} ms",
                times.model,
                times.five_neighbours.p50,
                times.five_neighbours.p99,
                times.nineteen_neighbours_ten_obstacles.p50,
                times.nineteen_neighbours_ten_obstacles.p99
            ));
            Some(times)
        }
        Err(e) => {
            progress.note(&format!("prediction: skipped ({e})"));
            None
        }
    };
    // The same 10 asymmetric swaps for every closed-loop timing below.
    let swaps: Vec<_> = (0..10)
        .map(|k| with_settings(Generator::AsymmetricSwap.generate(k, 0)))
        .collect();
    let decentralized_rnn_step_ms = match predict_ms {
        Some(_) => {
            let rnn = TeamSpec::parse_with_model("rnn", None, Some(model))?;
            let parts = StepParts::of(rnn.name(), &planner_timings(&rnn, &swaps));
            progress.note(&parts.line());
            Some(parts)
        }
        None => None,
    };
    if predict_only {
        let bench = Bench {
            reference: MachineReference::mean(reference_at_start, MachineReference::measure()),
            predict_ms,
            machine: machine(),
            decentralized_rnn_step_ms,
            ..Bench::default()
        };
        write_json(&out.join("bench.json"), &bench)?;
        return Ok(bench);
    }
    let mut scenario = Generator::random_goals(6, 10, 10)
        .expect("a valid size")
        .generate(0, 0);
    scenario.time_limit_s = steps as f64 * scenario.dt_s;
    let planner = TeamSpec::uniform(swarmcast_planners::PlannerKind::GoToGoal);
    let mut team = planner.build(&scenario, false).expect("fits");
    let start = Instant::now();
    let log = Simulation::new(&scenario, 0).run(team.as_mut());
    let wall_s = start.elapsed().as_secs_f64();
    let done = log.commands.len();
    let simulation = SimSpeed {
        robots: 6,
        obstacles: 10,
        planner: planner.name(),
        steps: done,
        wall_s,
        steps_per_s: done as f64 / wall_s,
        real_time_factor: done as f64 * scenario.dt_s / wall_s,
    };
    progress.note(&format!(
        "simulation: {} steps of 6 robots + 10 obstacles ({}) in {:.3} s → {:.0} steps/s ({:.0}× real time)",
        done, simulation.planner, wall_s, simulation.steps_per_s, simulation.real_time_factor
    ));

    // NMPC: closed-loop centralized episodes, single-threaded.
    let centralized = planner_timings(&TeamSpec::CENTRALIZED, &swaps);
    let mut crowd = with_settings(
        Generator::random_goals(10, 10, 10)
            .expect("a valid size")
            .generate(0, 0),
    );
    crowd.time_limit_s = 20.0;
    let crowd = planner_timings(&TeamSpec::CENTRALIZED, &[crowd]);
    let single_start: Vec<_> = swaps
        .iter()
        .cloned()
        .map(|mut s| {
            s.planner.mpc.vertical_starts = false;
            s
        })
        .collect();
    let single = planner_timings(&TeamSpec::CENTRALIZED, &single_start);
    let mpc_solve_ms_single_start = Percentiles::of(&single.per_robot);
    let mpc_mean_duration_s = [centralized.mean_duration_s, single.mean_duration_s];
    progress.note(&format!(
        "mpc solve, single start: p50 {:.3} / p99 {:.3} / max {:.3} ms; mean duration {:.2} s with vertical starts, {:.2} s without",
        mpc_solve_ms_single_start.p50,
        mpc_solve_ms_single_start.p99,
        mpc_solve_ms_single_start.max,
        mpc_mean_duration_s[0],
        mpc_mean_duration_s[1]
    ));
    let mpc_solve_ms = Percentiles::of(&centralized.per_robot);
    let mpc_solve_ms_random_goals = Percentiles::of(&crowd.per_robot);
    let centralized_step_ms = Percentiles::of(&centralized.per_step);
    progress.note(&format!(
        "mpc solve, 6 robots (asymmetric-swap, {} robot-steps): p50 {:.3} / p99 {:.3} / max {:.3} ms",
        centralized.per_robot.len(), mpc_solve_ms.p50, mpc_solve_ms.p99, mpc_solve_ms.max
    ));
    progress.note(&format!(
        "mpc solve, 10 robots + 10 obstacles (random-goals, {} robot-steps): p50 {:.3} / p99 {:.3} / max {:.3} ms",
        crowd.per_robot.len(), mpc_solve_ms_random_goals.p50, mpc_solve_ms_random_goals.p99, mpc_solve_ms_random_goals.max
    ));
    progress.note(&format!(
        "centralized step, 6 robots: p50 {:.3} / p99 {:.3} / max {:.3} ms",
        centralized_step_ms.p50, centralized_step_ms.p99, centralized_step_ms.max
    ));
    let mpc_closed_loop_gap = closed_loop_gap(&swaps);
    let mpc_closed_loop_gap_single_start = closed_loop_gap(&single_start);
    for (label, g) in [
        ("vertical starts", &mpc_closed_loop_gap),
        ("single start", &mpc_closed_loop_gap_single_start),
    ] {
        progress.note(&format!(
            "mpc vs reference in closed loop, {label} ({} robot-steps of robot 0): median relative cost gap {:.2e}, {:.0}% within 1e-3, p99 {:.2e}",
            g.samples,
            g.median_relative_cost_gap,
            100.0 * g.share_within_1e3,
            g.p99_relative_cost_gap
        ));
    }
    let gaps = swarmcast_mpc::reference::reference_check(
        &swarmcast_mpc::MpcConfig::with_settings(
            settings.map(|p| p.mpc.clone()).unwrap_or_default(),
        ),
        20,
        5,
        2,
        0,
    );
    let mut rel: Vec<f64> = gaps.iter().map(|g| g.relative_cost_gap).collect();
    rel.sort_by(f64::total_cmp);
    let mpc_reference = ReferenceSummary {
        instances: gaps.len(),
        neighbours: 5,
        obstacles: 2,
        median_relative_cost_gap: rel[rel.len() / 2],
        share_within_1e3: rel.iter().filter(|g| **g < 1e-3).count() as f64 / rel.len() as f64,
        max_relative_cost_gap: *rel.last().unwrap(),
        max_violation: gaps
            .iter()
            .map(|g| g.max_violation)
            .fold(f64::NEG_INFINITY, f64::max),
    };
    progress.note(&format!(
        "mpc vs reference ({} instances): median relative cost gap {:.2e}, {:.0}% within 1e-3, max {:.2e}, max violation {:.3}",
        mpc_reference.instances,
        mpc_reference.median_relative_cost_gap,
        100.0 * mpc_reference.share_within_1e3,
        mpc_reference.max_relative_cost_gap,
        mpc_reference.max_violation
    ));
    let cvm = TeamSpec::uniform(swarmcast_planners::PlannerKind::Cvm);
    let cvm_timings = planner_timings(&cvm, &swaps);
    let decentralized_step_ms = Percentiles::of(&cvm_timings.per_robot);
    progress.note(&format!(
        "decentralized CVM robot step (prediction + NMPC), 6 robots: p50 {:.3} / p99 {:.3} / max {:.3} ms",
        decentralized_step_ms.p50, decentralized_step_ms.p99, decentralized_step_ms.max
    ));
    let constraint_modes = compare_modes(&swaps, progress);
    let bench = Bench {
        reference: MachineReference::mean(reference_at_start, MachineReference::measure()),
        predict_ms,
        machine: machine(),
        constraint_modes,
        mpc_solve_ms,
        mpc_solve_ms_single_start,
        mpc_mean_duration_s,
        mpc_solve_ms_random_goals,
        centralized_step_ms,
        decentralized_step_ms,
        decentralized_rnn_step_ms,
        solver_failures: centralized.failures + crowd.failures + cvm_timings.failures,
        mpc_reference,
        mpc_closed_loop_gap,
        mpc_closed_loop_gap_single_start,
        simulation,
    };
    write_json(&out.join("bench.json"), &bench)?;
    Ok(bench)
}
