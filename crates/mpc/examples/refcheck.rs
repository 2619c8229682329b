//! Prints the optimality gaps of the default NMPC for a few tolerances (development aid).
use swarmcast_mpc::{reference::reference_check, MpcConfig, MpcSettings};
fn main() {
    for tol in [1e-4, 1e-5, 1e-6] {
        for iters in [200, 1000] {
            let cfg = MpcConfig::with_settings(MpcSettings {
                tolerance: tol,
                max_iterations: iters,
                ..MpcSettings::default()
            });
            let t = std::time::Instant::now();
            let gaps = reference_check(&cfg, 10, 5, 2, 3);
            let mut rel: Vec<f64> = gaps.iter().map(|g| g.relative_cost_gap).collect();
            rel.sort_by(f64::total_cmp);
            let its: usize = gaps.iter().map(|g| g.iterations).sum();
            println!(
                "tol {tol:e} it {iters}: median {:.2e} max {:.2e} iters {} ({:.1}s)",
                rel[5],
                rel[9],
                its,
                t.elapsed().as_secs_f64()
            );
        }
    }
}
