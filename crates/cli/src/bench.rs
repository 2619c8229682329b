//! `swarmcast bench`: measured speeds, written to DIR/bench.json.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use serde::Serialize;
use swarmcast_core::scenario::Generator;
use swarmcast_core::sim::Simulation;
use swarmcast_io::json::write_json;

use crate::select::PlannerChoice;

/// Simulation speed of 6 robots and 10 moving obstacles under `go-to-goal`, single-threaded.
#[derive(Serialize)]
struct SimSpeed {
    robots: usize,
    obstacles: usize,
    planner: &'static str,
    steps: usize,
    wall_s: f64,
    steps_per_s: f64,
    real_time_factor: f64,
}

#[derive(Serialize)]
struct Bench {
    machine: String,
    simulation: SimSpeed,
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

/// Runs the benchmarks and writes `out/bench.json`.
pub fn bench(out: &Path, steps: usize) -> Result<()> {
    let mut scenario = Generator::RandomGoals {
        robots: 6,
        obstacles: 10,
    }
    .generate(0, 0);
    scenario.time_limit_s = steps as f64 * scenario.dt_s;
    let planner = PlannerChoice::GoToGoal;
    let mut team = planner.build(&scenario, false);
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
    println!(
        "simulation: {} steps of 6 robots + 10 obstacles ({}) in {:.3} s → {:.0} steps/s ({:.0}× real time)",
        done, simulation.planner, wall_s, simulation.steps_per_s, simulation.real_time_factor
    );
    let bench = Bench {
        machine: machine(),
        simulation,
    };
    write_json(&out.join("bench.json"), &bench)?;
    println!("wrote {}/bench.json", out.display());
    Ok(())
}
