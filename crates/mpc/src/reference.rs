//! Optimality check: the default solve against a long, high-accuracy reference solve on random
//! instances (random state, goal, neighbours and obstacles).
//!
//! The reference is the better of two long PANOC runs (tolerance 1e-10, up to 20,000 iterations):
//! one started from the default solution (same basin: measures how far the default tolerance stops
//! from the local optimum) and one from zero inputs (another basin: catches a worse local minimum).

use swarmcast_core::model::Vehicle;

use rand::Rng;
use serde::Serialize;
use swarmcast_core::model::State;
use swarmcast_core::rng;

use crate::config::{MpcConfig, MpcSettings};
use crate::cost::{self, Rollout};
use crate::Nmpc;

/// Result on one instance.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ReferenceGap {
    /// Accuracy: (J_default − J_ref) / max(|J_ref|, 1e-9) with the reference run started from the
    /// default solution (the same local minimum).
    pub relative_cost_gap: f64,
    /// Local-minimum quality: the same gap against the better of both reference runs (the one from
    /// zero inputs may land in another basin: passing a neighbour on its other side).
    pub best_known_gap: f64,
    /// Largest collision violation of the default solution (normalised; ≤ 0 when all hold).
    pub max_violation: f64,
    /// PANOC iterations of the default solve.
    pub iterations: usize,
}

/// Fills `mpc` with random instance `index` of `seed`: hovering-to-moving ego, goal 2–6 m away,
/// `robots` neighbours 1–3 m away moving at up to 1 m/s, `obstacles` walkers 1.5–3.5 m away.
pub fn random_instance(mpc: &mut Nmpc, robots: usize, obstacles: usize, seed: u64, index: u64) {
    let mut rng = rng::stream(seed, "mpc-reference", index);
    let horizon = mpc.config().settings.horizon;
    let dt = mpc.config().model.dt_s();
    let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let speed: f64 = rng.gen_range(0.0..1.2);
    let x0 = State::from([
        0.0,
        0.0,
        1.5,
        speed * angle.cos(),
        speed * angle.sin(),
        0.0,
        0.0,
        0.0,
    ]);
    let heading: f64 = angle + rng.gen_range(-1.0..1.0);
    let distance: f64 = rng.gen_range(2.0..6.0);
    let goal = [
        distance * heading.cos(),
        distance * heading.sin(),
        rng.gen_range(1.0..2.0),
    ];
    mpc.set_state_and_goal(&x0, goal);
    mpc.clear_neighbours();
    for _ in 0..robots {
        let (a, r): (f64, f64) = (
            rng.gen_range(0.0..std::f64::consts::TAU),
            rng.gen_range(1.0..3.0),
        );
        let p = [r * a.cos(), r * a.sin(), 1.5 + rng.gen_range(-0.4..0.4)];
        let (b, s): (f64, f64) = (
            rng.gen_range(0.0..std::f64::consts::TAU),
            rng.gen_range(0.0..1.0),
        );
        let v = [s * b.cos(), s * b.sin(), 0.0];
        mpc.add_robot((1..=horizon).map(|k| {
            let t = k as f64 * dt;
            [p[0] + t * v[0], p[1] + t * v[1], p[2] + t * v[2]]
        }));
    }
    for _ in 0..obstacles {
        let (a, r): (f64, f64) = (
            rng.gen_range(0.0..std::f64::consts::TAU),
            rng.gen_range(1.5..3.5),
        );
        let p = [r * a.cos(), r * a.sin(), 0.9];
        let b: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        let s: f64 = rng.gen_range(0.5..1.2);
        mpc.add_obstacle(
            [0.4, 0.4, 0.9],
            (1..=horizon).map(|k| {
                let t = k as f64 * dt;
                [p[0] + t * s * b.cos(), p[1] + t * s * b.sin(), 0.9]
            }),
        );
    }
}

/// Runs the check on `instances` random instances of `robots` neighbours and `obstacles` obstacles.
pub fn reference_check(
    cfg: &MpcConfig,
    instances: usize,
    robots: usize,
    obstacles: usize,
    seed: u64,
) -> Vec<ReferenceGap> {
    let long = MpcConfig {
        settings: MpcSettings {
            tolerance: 1e-10,
            max_iterations: 20_000,
            max_solve_time_s: Some(10.0),
            ..cfg.settings.clone()
        },
        ..cfg.clone()
    };
    let mut rollout = Rollout::new(cfg.settings.horizon);
    (0..instances as u64)
        .map(|index| {
            let mut fast = Nmpc::new(cfg.clone(), robots, obstacles);
            random_instance(&mut fast, robots, obstacles, seed, index);
            let report = fast.solve();
            let j_fast = cost::cost(fast.config(), fast.data(), fast.inputs(), &mut rollout);
            let mut costs = [f64::INFINITY; 2];
            for (slot, warm) in [true, false].into_iter().enumerate() {
                let mut reference = Nmpc::new(long.clone(), robots, obstacles);
                random_instance(&mut reference, robots, obstacles, seed, index);
                if warm {
                    reference.set_initial_guess(fast.inputs());
                }
                reference.solve();
                costs[slot] = cost::cost(
                    reference.config(),
                    reference.data(),
                    reference.inputs(),
                    &mut rollout,
                );
            }
            let gap = |j_ref: f64| (j_fast - j_ref) / j_ref.abs().max(1e-9);
            ReferenceGap {
                relative_cost_gap: gap(costs[0]),
                best_known_gap: gap(costs[0].min(costs[1])),
                max_violation: report.max_violation,
                iterations: report.iterations,
            }
        })
        .collect()
}
