//! The vehicle seam: the same planners fly a second vehicle model (a double integrator with drag).

use swarmcast_core::metrics::EpisodeMetrics;
use swarmcast_core::model::VehicleSpec;
use swarmcast_core::scenario::{Generator, Scenario};
use swarmcast_core::sim::Simulation;
use swarmcast_planners::{Decentralized, PlannerKind, RobotController};

fn team(kind: PlannerKind, scenario: &Scenario) -> Decentralized {
    Decentralized::new(
        (0..scenario.robots.len())
            .map(|i| {
                RobotController::builder(i as u64, kind)
                    .scenario(scenario)
                    .build()
                    .unwrap()
            })
            .collect(),
    )
}

#[test]
fn point_mass_robots_swap_without_collision() {
    let text = r#"
name = "point-mass-swap"
time_limit_s = 20.0
[vehicle]
type = "point-mass"
[[robots]]
start_m = [-3.0, 0.0, 1.5]
goal_m = [3.0, 0.0, 1.5]
[[robots]]
start_m = [3.0, 0.0, 1.5]
goal_m = [-3.0, 0.0, 1.5]
[[robots]]
start_m = [0.0, -3.0, 1.5]
goal_m = [0.0, 3.0, 1.5]
[[robots]]
start_m = [0.0, 3.0, 1.5]
goal_m = [0.0, -3.0, 1.5]
"#;
    let scenario = Scenario::from_toml_str(text, "point-mass-swap.toml").unwrap();
    assert!(matches!(scenario.vehicle, VehicleSpec::PointMass(_)));
    for kind in [PlannerKind::Cvm, PlannerKind::GoToGoal] {
        let log = Simulation::new(&scenario, 0).run(&mut team(kind, &scenario));
        let m = EpisodeMetrics::from_log(&log);
        // The commands are accelerations within the point mass's box (2.5 m/s² horizontally).
        let peak = log
            .commands
            .iter()
            .flatten()
            .map(|c| c.control[0].abs().max(c.control[1].abs()))
            .fold(0.0, f64::max);
        assert!(peak > 1.0 && peak <= 2.5 + 1e-12, "{kind}: peak {peak}");
        if kind == PlannerKind::Cvm {
            assert!(!m.collision && !m.timeout, "{m:?}");
            assert!(m.robots.iter().all(|r| r.reached));
            assert_eq!(m.solver_failures, 0);
            assert!(m.min_separation_m >= 0.8, "{}", m.min_separation_m);
        } else {
            // The baseline flies straight through the crossing: the avoidance is the NMPC's.
            assert!(m.collision, "go-to-goal should collide head-on");
        }
    }
}

#[test]
fn the_six_robot_symmetric_swap_flies_with_both_vehicles() {
    let mut scenario = Generator::SymmetricSwap.generate(0, 0);
    for vehicle in [
        VehicleSpec::default(),
        VehicleSpec::PointMass(Default::default()),
    ] {
        scenario.vehicle = vehicle;
        let log = Simulation::new(&scenario, 0).run(&mut team(PlannerKind::Cvm, &scenario));
        let m = EpisodeMetrics::from_log(&log);
        assert!(!m.collision && !m.timeout, "{vehicle:?}: {m:?}");
    }
}
