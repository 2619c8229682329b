//! Any text as a scenario file: parsing and validation never panic, and a scenario that passes
//! validation can be simulated (a few steps of go-to-goal robots) without panicking.
#![no_main]

use libfuzzer_sys::fuzz_target;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::Simulation;
use swarmcast_planners::{Decentralized, PlannerKind, RobotController};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(scenario) = Scenario::from_toml_str(text, "fuzz.toml") else { return };
    // Validated: it must be usable. Keep the episode short and small.
    if scenario.robots.len() > 8 || scenario.obstacles.len() > 8 {
        return;
    }
    let robots: Vec<RobotController> = (0..scenario.robots.len())
        .filter_map(|i| {
            RobotController::builder(i as u64, PlannerKind::GoToGoal)
                .scenario(&scenario)
                .build()
                .ok()
        })
        .collect();
    if robots.len() != scenario.robots.len() {
        return;
    }
    let mut team = Decentralized::new(robots).sequential();
    let mut sim = Simulation::new(&scenario, 1);
    for _ in 0..5 {
        if sim.finished() {
            break;
        }
        sim.step(&mut team);
    }
});
