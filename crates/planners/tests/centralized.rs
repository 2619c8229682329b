//! Closed-loop behaviour of the centralized sequential NMPC planner.

use swarmcast_core::metrics::EpisodeMetrics;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::Simulation;
use swarmcast_mpc::{MpcConfig, MpcSettings};
use swarmcast_planners::Centralized;

const HEAD_ON: &str = r#"
name = "head-on"
time_limit_s = 15.0
[[robots]]
start_m = [-2.5, 0.0, 1.2]
goal_m = [2.5, 0.0, 1.2]
[[robots]]
start_m = [2.5, 0.0, 1.2]
goal_m = [-2.5, 0.0, 1.2]
"#;

const CROSSING: &str = r#"
name = "crossing"
time_limit_s = 15.0
[[robots]]
start_m = [-3.0, 0.0, 1.2]
goal_m = [3.0, 0.0, 1.2]
[[obstacles]]
position_m = [0.0, -3.0, 0.9]
velocity_mps = [0.0, 1.3, 0.0]
motion = { type = "constant-velocity", noise_std_mps = 0.05 }
"#;

fn run(text: &str, cfg: MpcConfig) -> EpisodeMetrics {
    let scenario = Scenario::from_toml_str(text, "test.toml").unwrap();
    let mut planner = Centralized::new(cfg, scenario.robots.len(), scenario.obstacles.len());
    EpisodeMetrics::from_log(&Simulation::new(&scenario, 5).run(&mut planner))
}

#[test]
fn head_on_swap_finishes_without_collision() {
    let m = run(HEAD_ON, MpcConfig::default());
    assert!(!m.collision, "{m:?}");
    assert!(!m.timeout);
    assert!(
        m.min_separation_m >= 0.8,
        "min separation {}",
        m.min_separation_m
    );
    assert!(m.robots.iter().all(|r| r.duration_s.unwrap() < 10.0));
    assert_eq!(m.solver_failures, 0);
}

#[test]
fn robot_crossing_a_moving_obstacle_avoids_it() {
    let m = run(CROSSING, MpcConfig::default());
    assert!(!m.collision, "{m:?}");
    assert!(!m.timeout);
    assert!(
        m.min_obstacle_omega >= 1.0,
        "Ω-distance {}",
        m.min_obstacle_omega
    );
    // The obstacle's path crosses the straight line: the robot had to come close to it.
    assert!(
        m.min_obstacle_omega < 2.0,
        "Ω-distance {}",
        m.min_obstacle_omega
    );
}

#[test]
fn forced_solver_failures_fall_back_and_are_counted() {
    // A zero wall-clock cap makes every solve run out of time.
    let cfg = MpcConfig::with_settings(MpcSettings {
        max_solve_time_s: Some(0.0),
        ..MpcSettings::default()
    });
    let m = run(HEAD_ON, cfg);
    assert_eq!(m.solver_failures, 2 * m.steps, "every robot-step failed");
    // With no accepted plan the fallback brakes: the robots hover at their starts, time out,
    // and never collide.
    assert!(m.timeout && !m.collision);
    assert!(m.robots.iter().all(|r| r.length_m < 1e-9));
}

#[test]
fn the_reference_probe_re_solves_exactly_the_planners_problem() {
    let scenario = Scenario::from_toml_str(HEAD_ON, "test.toml").unwrap();
    let run_with = |reference: MpcConfig| {
        let mut planner = Centralized::new(MpcConfig::for_scenario(&scenario), 2, 0)
            .with_reference_probe(10, reference);
        let log = Simulation::new(&scenario, 5).run(&mut planner);
        (log.commands.len(), planner.reference_gaps().to_vec())
    };
    // The same settings from the same warm start: the very same solve, a gap of exactly 0.
    let (steps, same) = run_with(MpcConfig::for_scenario(&scenario));
    assert_eq!(same.len(), steps.div_ceil(10), "{same:?}");
    assert!(same.iter().all(|g| *g == 0.0), "{same:?}");
    // A far more accurate solve of the same problem never ends far above the planner's.
    let (_, tight) = run_with(MpcConfig {
        settings: MpcSettings {
            tolerance: 1e-10,
            max_iterations: 20_000,
            ..MpcConfig::for_scenario(&scenario).settings.clone()
        },
        ..MpcConfig::for_scenario(&scenario)
    });
    assert!(tight.iter().all(|g| *g > -1e-3), "{tight:?}");
}

/// Robot 1's plan mirrored through x = 0 (the head-on swap's plane of symmetry) lies on robot
/// 0's plan: both robots solved mirror-image problems.
fn mirrored_gap_m(plans: &[Vec<[f64; 3]>]) -> f64 {
    plans[0]
        .iter()
        .zip(&plans[1])
        .map(|(a, b)| {
            ((a[0] + b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

/// The head-on swap's plans after 0.85 s, when the robots have just come within reach of each
/// other (mirror-image solves agree to the solver's tolerance, and the symmetric swap is
/// unstable: later, rounding alone would split them).
fn head_on_plans_at_0_85_s(mut planner: Centralized) -> Vec<Vec<[f64; 3]>> {
    let scenario = Scenario::from_toml_str(HEAD_ON, "test.toml").unwrap();
    let mut sim = Simulation::new(&scenario, 5);
    for _ in 0..17 {
        sim.step(&mut planner);
    }
    planner.plans().to_vec()
}

#[test]
fn simultaneous_robots_plan_without_priority() {
    let scenario = Scenario::from_toml_str(HEAD_ON, "test.toml").unwrap();
    let first_plans = head_on_plans_at_0_85_s;
    // Sequential: robot 1 reads robot 0's fresh plan, robot 0 only robot 1's previous one;
    // their problems differ.
    let sequential = first_plans(Centralized::new(MpcConfig::for_scenario(&scenario), 2, 0));
    assert!(mirrored_gap_m(&sequential) > 0.05, "{sequential:?}");
    // Simultaneous: nobody sees a plan of this step, so the mirror-image problems give
    // mirror-image plans.
    let simultaneous = Centralized::simultaneous(MpcConfig::for_scenario(&scenario), 2, 0);
    assert!(simultaneous.is_simultaneous());
    let simultaneous = first_plans(simultaneous);
    assert!(mirrored_gap_m(&simultaneous) < 1e-3, "{simultaneous:?}");
}

#[test]
fn the_plan_order_decides_who_gives_way() {
    let scenario = Scenario::from_toml_str(HEAD_ON, "test.toml").unwrap();
    let plans_after_17_steps = head_on_plans_at_0_85_s;
    let by_index = plans_after_17_steps(Centralized::new(MpcConfig::for_scenario(&scenario), 2, 0));
    let reversed =
        Centralized::new(MpcConfig::for_scenario(&scenario), 2, 0).with_order(vec![1, 0]);
    assert_eq!(reversed.order(), [1, 0]);
    let reversed = plans_after_17_steps(reversed);
    // The swap is its own mirror image with the robots exchanged: robot 1 planning first does
    // what robot 0 did when it planned first.
    for (first, second) in [(0, 1), (1, 0)] {
        let pair = [by_index[first].clone(), reversed[second].clone()];
        assert!(mirrored_gap_m(&pair) < 1e-3, "{by_index:?} {reversed:?}");
    }
    assert!(mirrored_gap_m(&by_index) > 0.05);
}

#[test]
#[should_panic(expected = "not a permutation")]
fn a_plan_order_must_be_a_permutation() {
    let _ = Centralized::new(MpcConfig::default(), 3, 0).with_order(vec![0, 2, 2]);
}

#[test]
fn simultaneous_robots_swap_without_collision() {
    // Off the axis by 0.2 m: an exactly mirrored swap would stay mirrored for ever.
    let text = HEAD_ON.replacen("[-2.5, 0.0, 1.2]", "[-2.5, 0.2, 1.2]", 1);
    let scenario = Scenario::from_toml_str(&text, "test.toml").unwrap();
    let mut planner = Centralized::simultaneous(MpcConfig::for_scenario(&scenario), 2, 0);
    let m = EpisodeMetrics::from_log(&Simulation::new(&scenario, 5).run(&mut planner));
    assert!(!m.collision && !m.timeout, "{m:?}");
    assert!(m.min_separation_m >= 0.8, "{}", m.min_separation_m);
}
