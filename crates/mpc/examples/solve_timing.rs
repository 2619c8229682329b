//! Times the NMPC on fixed problems: a 6-robot swap's robot among 5 neighbours and 2 obstacles,
//! solved from a cold start, many times; prints min and median per solve (µs) and the iterations.
//! The min is robust to other load on the machine, so two builds compare as a ratio.
//!
//! Run: `cargo run --release -p swarmcast-mpc --example solve_timing`

use std::time::Instant;

use swarmcast_core::model::hover_state;
use swarmcast_mpc::{MpcConfig, Nmpc};

fn main() {
    let cfg = MpcConfig::default();
    let mut mpc = Nmpc::new(cfg, 5, 2);
    let mut times = Vec::new();
    let mut iterations = 0;
    for rep in 0..3000 {
        let k = rep % 10;
        let x0 = hover_state([-2.0 + 0.1 * k as f64, 0.2, 1.2]);
        mpc.set_state_and_goal(&x0, [3.0, 0.5, 1.4]);
        mpc.clear_neighbours();
        for j in 0..5 {
            let a = j as f64 * 1.2566;
            let (px, py) = (1.5 * a.cos(), 1.5 * a.sin());
            mpc.add_robot((1..=20).map(|s| {
                let t = s as f64 * 0.05;
                [px - 0.8 * t * a.cos(), py - 0.8 * t * a.sin(), 1.2]
            }));
        }
        for o in 0..2 {
            let y = -2.0 + 4.0 * o as f64;
            mpc.add_obstacle(
                [0.4, 0.4, 0.9],
                (1..=20).map(|s| [0.5, y + (1.0 - 2.0 * o as f64) * 0.05 * s as f64, 0.9]),
            );
        }
        mpc.reset();
        let start = Instant::now();
        let report = mpc.solve();
        times.push(start.elapsed().as_secs_f64() * 1e6);
        iterations += report.iterations;
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{} cold solves: min {:.1} µs, median {:.1} µs; {} iterations in all",
        times.len(),
        times[0],
        times[times.len() / 2],
        iterations
    );
}
