//! Closed-loop behaviour of the centralized sequential NMPC planner.

use swarmcast_core::metrics::EpisodeMetrics;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::Simulation;
use swarmcast_mpc::MpcConfig;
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
    let cfg = MpcConfig {
        max_solve_time_s: Some(0.0),
        ..MpcConfig::default()
    };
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
        let mut planner =
            Centralized::new(scenario.mpc_config(), 2, 0).with_reference_probe(10, reference);
        let log = Simulation::new(&scenario, 5).run(&mut planner);
        (log.commands.len(), planner.reference_gaps().to_vec())
    };
    // The same settings from the same warm start: the very same solve, a gap of exactly 0.
    let (steps, same) = run_with(scenario.mpc_config());
    assert_eq!(same.len(), steps.div_ceil(10), "{same:?}");
    assert!(same.iter().all(|g| *g == 0.0), "{same:?}");
    // A far more accurate solve of the same problem never ends far above the planner's.
    let (_, tight) = run_with(MpcConfig {
        tolerance: 1e-10,
        max_iterations: 20_000,
        ..scenario.mpc_config()
    });
    assert!(tight.iter().all(|g| *g > -1e-3), "{tight:?}");
}
