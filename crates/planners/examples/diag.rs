use swarmcast_core::metrics::{EpisodeMetrics, Summary};
use swarmcast_core::scenario::Generator;
use swarmcast_core::sim::Simulation;
use swarmcast_mpc::MpcConfig;
use swarmcast_planners::Centralized;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let tol: f64 = args.get(1).map_or(1e-4, |s| s.parse().unwrap());
    let iters: usize = args.get(2).map_or(200, |s| s.parse().unwrap());
    let margin: f64 = args.get(3).map_or(0.02, |s| s.parse().unwrap());
    for g in [Generator::SymmetricSwap, Generator::AsymmetricSwap] {
        let mut ms = vec![];
        let mut jerk = 0.0;
        let mut count = 0.0;
        for k in 0..10 {
            let s = g.generate(k, 0);
            let cfg = MpcConfig {
                tolerance: tol,
                max_iterations: iters,
                safety_margin_m: margin,
                max_duration: std::time::Duration::from_millis(200),
                ..MpcConfig::default()
            };
            let mut cfg = cfg;
            let wc: f64 = std::env::var("WC").map_or(1.0, |s| s.parse().unwrap());
            cfg.weights.collision_stage *= wc;
            cfg.weights.collision_terminal *= wc;
            if let Ok(b) = std::env::var("BETA") {
                cfg.robot_potential.beta = b.parse().unwrap();
            }
            let mut p = Centralized::new(cfg, 6, 0);
            let log = Simulation::new(&s, k).run(&mut p);
            for w in log.commands.windows(2) {
                for i in 0..6 {
                    let d = w[1][i].control - w[0][i].control;
                    jerk += d.norm();
                    count += 1.0;
                }
            }
            ms.push(EpisodeMetrics::from_log(&log));
        }
        let sum = Summary::of(g.name(), "c", &ms);
        println!("{} tol {tol} it {iters}: coll {} dur {:?} len {:?} fails {} p50 {:.3} p99 {:.3} mean|du| {:.4}", g.name(), sum.collision_instances, sum.duration_s.map(|d| (d.mean, d.std)), sum.length_m.map(|d| (d.mean, d.std)), sum.solver_failures, sum.step_time_ms.p50, sum.step_time_ms.p99, jerk / count);
    }
}
