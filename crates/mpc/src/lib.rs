//! # swarmcast-mpc
//!
//! The per-robot nonlinear MPC of the paper (eq. (2)): N = 20 stages of Δt = 0.05 s of the Bebop 2
//! model, solved by single shooting over the 3N inputs with PANOC (`optimization_engine`), the
//! input box as the projection set.
//!
//! **Why penalties and not ALM.** The paper's collision constraints are soft: `d ≥ 1 − s`, `s ≥ 0`
//! with a quadratic slack cost. Minimising a quadratic slack cost over s is exactly a squared-hinge
//! penalty on the constraint, so PANOC on the penalised cost solves the paper's problem itself,
//! not an approximation of it (one slack per constraint instead of the original's one slack shared
//! per stage). The velocity and workspace bounds are treated the same way with large weights.
//! See `docs/notes/benchmarks-log.md` for the measured comparison with an augmented-Lagrangian outer loop.
//!
//! Costs follow the original code (spec §2.1): terminal goal term 8·‖p_g − p_N‖²/max(‖p_g − p_0‖², 1),
//! input cost 0.1·‖u/u_max‖² at every stage (the original's bug that counts v_z,cmd twice and never
//! the yaw rate is not reproduced: there is no yaw here), squared logistic collision potential
//! (λ = 10, β = 1.2 robots / 1.4 obstacles, weight 1.0, 1.2 at stage N) and slack weight 1e4.
//!
//! One solve, as a planner makes it each step:
//! ```
//! use swarmcast_core::model::hover_state;
//! use swarmcast_mpc::{MpcConfig, Nmpc, SolveStatus};
//!
//! // Room for 1 other robot and 1 obstacle; the paper's N = 20 stages of 0.05 s.
//! let mut mpc = Nmpc::new(MpcConfig::default(), 1, 1);
//! mpc.set_state_and_goal(&hover_state([0.0, 0.0, 1.2]), [3.0, 0.0, 1.2]);
//! // Another robot's predicted positions at stages 1…N (m), crossing ahead …
//! mpc.add_robot((1..=20).map(|k| [1.5, -1.0 + 0.05 * k as f64, 1.2]));
//! // … and a walking person (semi-axes in m), predicted at constant velocity.
//! mpc.add_obstacle([0.4, 0.4, 0.9], (1..=20).map(|k| [2.0, 1.5 - 0.04 * k as f64, 0.9]));
//! let report = mpc.solve();
//! assert!(!report.failed());
//! assert!(matches!(report.status, SolveStatus::Converged | SolveStatus::AcceptedUnconverged));
//! let u = mpc.control(); // [roll_cmd (rad), pitch_cmd (rad), vz_cmd (m/s)] to apply now
//! assert!(u[1] > 0.0, "pitch forward, towards the goal");
//! assert_eq!(mpc.plan().len(), 20); // planned positions (m), warm start of the next solve
//! ```
#![warn(missing_docs)]

pub mod config;
pub mod cost;
mod newton;
pub mod reference;
mod solver;

pub use config::{ConstraintMode, FaultInjection, MpcConfig, MpcSettings, Sigmoid, Weights};
pub use cost::ProblemData;
pub use solver::{FailureReason, Fallback, Nmpc, SolveReport, SolveStatus};

#[cfg(test)]
mod tests {
    use super::cost::{cost, cost_and_gradient, Rollout};
    use super::*;
    use swarmcast_core::model::{State, Vehicle};

    fn busy_problem(cfg: &MpcConfig) -> ProblemData {
        let n = cfg.settings.horizon;
        let mut data = ProblemData {
            x0: State::from([0.1, -0.2, 1.3, 0.9, -0.3, 0.1, 0.05, 0.08]),
            goal: [3.0, 1.0, 1.6],
            ..Default::default()
        };
        // Two robots crossing the ego's path and one obstacle walking towards it.
        for k in 1..=n {
            let t = k as f64 * cfg.model.dt_s();
            data.robots.push([0.6 + 0.3 * t, -0.1 + 0.2 * t, 1.3]);
            data.robots.push([1.2 - 1.0 * t, 0.4, 1.2 + 0.1 * t]);
            data.obstacles.push([1.5 - 0.8 * t, -0.6 + 0.4 * t, 0.9]);
        }
        // Re-layout robots: trajectory-major as ProblemData expects (j·N + k − 1).
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for (i, p) in data.robots.iter().enumerate() {
            if i % 2 == 0 {
                a.push(*p)
            } else {
                b.push(*p)
            }
        }
        data.robots = a.into_iter().chain(b).collect();
        data.obstacle_axes
            .push([0.4 + 0.42, 0.4 + 0.42, 0.9 + 0.42]);
        data
    }

    #[test]
    fn default_solves_are_near_the_high_accuracy_reference() {
        let gaps = reference::reference_check(&MpcConfig::default(), 10, 5, 2, 3);
        let mut rel: Vec<f64> = gaps.iter().map(|g| g.relative_cost_gap).collect();
        rel.sort_by(f64::total_cmp);
        // Same local minimum: the default tolerance stops within 1e-4 (median) of the optimum.
        let median = rel[rel.len() / 2];
        assert!(median < 1e-4, "median relative cost gap {median}: {rel:?}");
        // The problem is non-convex: on a minority of instances the long run leaves the default
        // solution for another local minimum (passing a neighbour on its other side).
        let close = rel.iter().filter(|g| **g < 1e-3).count();
        assert!(close >= 7, "only {close}/10 within 1e-3: {rel:?}");
        let mut best: Vec<f64> = gaps.iter().map(|g| g.best_known_gap).collect();
        best.sort_by(f64::total_cmp);
        assert!(best[best.len() / 2] < 1e-3, "{best:?}");
        // The soft constraints are met to within a centimetre-scale fraction of 2r.
        assert!(gaps.iter().all(|g| g.max_violation < 0.01), "{gaps:?}");
    }

    #[test]
    fn gradient_matches_central_differences() {
        let cfg = MpcConfig::default();
        let data = busy_problem(&cfg);
        let mut rollout = Rollout::new(cfg.settings.horizon);
        // Inputs inside the box, varied per stage, including velocity-bound and collision activity.
        let u: Vec<f64> = (0..cfg.settings.n_vars())
            .map(|i| 0.15 * ((i as f64) * 0.7).sin())
            .collect();
        let mut grad = vec![0.0; u.len()];
        let j = cost_and_gradient(&cfg, &data, &u, &mut grad, &mut rollout);
        assert!((j - cost(&cfg, &data, &u, &mut rollout)).abs() < 1e-9 * j.abs().max(1.0));
        let h = 1e-6;
        let mut worst = 0.0f64;
        for i in 0..u.len() {
            let mut up = u.clone();
            let mut um = u.clone();
            up[i] += h;
            um[i] -= h;
            let fd = (cost(&cfg, &data, &up, &mut rollout) - cost(&cfg, &data, &um, &mut rollout))
                / (2.0 * h);
            let err = (fd - grad[i]).abs() / fd.abs().max(1.0);
            worst = worst.max(err);
        }
        assert!(worst < 1e-5, "worst relative gradient error {worst}");
        // The collision terms are active in this problem (the check is not vacuous).
        let mut far = data.clone();
        far.robots
            .iter_mut()
            .chain(far.obstacles.iter_mut())
            .for_each(|p| p[0] += 50.0);
        assert!(cost(&cfg, &data, &u, &mut rollout) > cost(&cfg, &far, &u, &mut rollout) + 1.0);
    }

    #[test]
    fn the_gradient_after_a_cost_at_the_same_input_is_the_gradient_bit_for_bit() {
        let cfg = MpcConfig::default();
        let data = busy_problem(&cfg);
        let n = cfg.settings.n_vars();
        let at = |phase: f64| -> Vec<f64> {
            (0..n)
                .map(|i| 0.15 * ((i as f64) * 0.7 + phase).sin())
                .collect()
        };
        let (u, other) = (at(0.0), at(1.0));
        let mut fresh = Rollout::new(cfg.settings.horizon);
        let mut expected = vec![0.0; n];
        let j = cost_and_gradient(&cfg, &data, &u, &mut expected, &mut fresh);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut rollout = Rollout::new(cfg.settings.horizon);
        let mut grad = vec![0.0; n];
        // After a cost at the same input: reused, and equal to the full evaluation.
        cost(&cfg, &data, &u, &mut rollout);
        let reused = cost::cost_and_gradient_after_cost(&cfg, &data, &u, &mut grad, &mut rollout);
        assert_eq!(reused.to_bits(), j.to_bits());
        assert_eq!(bits(&grad), bits(&expected));
        assert_eq!(rollout.states, fresh.states);
        // After a cost at another input, or after `forget` (the problem changed: here its
        // goal), the gradient is evaluated afresh for the problem it is given.
        cost(&cfg, &data, &other, &mut rollout);
        cost::cost_and_gradient_after_cost(&cfg, &data, &u, &mut grad, &mut rollout);
        assert_eq!(bits(&grad), bits(&expected));
        let mut moved = data.clone();
        moved.goal[0] += 1.0;
        let mut expected_moved = vec![0.0; n];
        cost_and_gradient(&cfg, &moved, &u, &mut expected_moved, &mut fresh);
        cost(&cfg, &data, &u, &mut rollout);
        rollout.forget();
        cost::cost_and_gradient_after_cost(&cfg, &moved, &u, &mut grad, &mut rollout);
        assert_eq!(bits(&grad), bits(&expected_moved));
        assert_ne!(bits(&expected_moved), bits(&expected));
    }

    /// The busy problem at varied inputs, with the buffers of a linearisation.
    fn busy_linearisation() -> (
        MpcConfig,
        ProblemData,
        Vec<f64>,
        Rollout,
        cost::GaussNewtonBuffers,
    ) {
        let cfg = MpcConfig::default();
        let data = busy_problem(&cfg);
        let u = (0..cfg.settings.n_vars())
            .map(|i| 0.15 * ((i as f64) * 0.7).sin())
            .collect();
        let rollout = Rollout::new(cfg.settings.horizon);
        let buffers = cost::GaussNewtonBuffers::new(cfg.settings.horizon);
        (cfg, data, u, rollout, buffers)
    }

    #[test]
    fn the_linearisation_has_the_adjoint_gradient_and_a_positive_semi_definite_matrix() {
        let (cfg, data, u, mut rollout, mut buffers) = busy_linearisation();
        let nu = cfg.settings.n_vars();
        let (mut adjoint, mut linearised) = (vec![0.0; nu], vec![0.0; nu]);
        let j_adjoint = cost_and_gradient(&cfg, &data, &u, &mut adjoint, &mut rollout);
        let j = cost::linearise(&cfg, &data, &u, &mut linearised, &mut buffers, &mut rollout);
        assert!((j_adjoint - j).abs() <= 1e-12 * j_adjoint.abs());
        assert_eq!(adjoint, linearised);
        let hessian = cost::gauss_newton_matrix(&cfg, &data, &u);
        let largest = hessian.amax();
        assert!((&hessian - hessian.transpose()).amax() <= 1e-9 * largest);
        let lowest = hessian.clone().symmetric_eigen().eigenvalues.min();
        assert!(lowest >= -1e-9 * largest, "{lowest} of {largest}");
        // The collision terms' curvature is in it: without the neighbours it is smaller.
        let mut alone = data.clone();
        alone.robots.clear();
        alone.obstacles.clear();
        alone.obstacle_axes.clear();
        let free = cost::gauss_newton_matrix(&cfg, &alone, &u);
        assert!(hessian.trace() > free.trace() + 1.0);
    }

    #[test]
    fn the_riccati_step_solves_the_dense_gauss_newton_system_with_held_inputs() {
        let (cfg, data, u, mut rollout, mut buffers) = busy_linearisation();
        let nu = cfg.settings.n_vars();
        let mut grad = vec![0.0; nu];
        cost::linearise(&cfg, &data, &u, &mut grad, &mut buffers, &mut rollout);
        // Every fifth input held (as at a bound), the rest free.
        let held: Vec<bool> = (0..nu).map(|i| i % 5 == 2).collect();
        let mu = 1e-3;
        let mut step = vec![0.0; nu];
        assert!(cost::gauss_newton_step(
            &cfg,
            &u,
            &held,
            mu,
            &mut step,
            &mut buffers,
            &rollout
        ));
        let mut h = cost::gauss_newton_matrix(&cfg, &data, &u);
        let mut rhs = nalgebra::DVector::from_iterator(nu, grad.iter().map(|g| -g));
        for i in 0..nu {
            if held[i] {
                h.row_mut(i).fill(0.0);
                h.column_mut(i).fill(0.0);
                h[(i, i)] = 1.0;
                rhs[i] = 0.0;
            } else {
                h[(i, i)] += mu;
            }
        }
        let dense = h.cholesky().expect("positive definite").solve(&rhs);
        let scale = dense.amax();
        for i in 0..nu {
            assert!(
                (step[i] - dense[i]).abs() <= 1e-8 * scale,
                "{i}: {} vs {}",
                step[i],
                dense[i]
            );
            if held[i] {
                assert_eq!(step[i], 0.0);
            }
        }
    }

    #[test]
    fn the_gauss_newton_matrix_is_the_hessian_where_the_model_and_the_terms_are_linear() {
        use swarmcast_core::model::{PointMass, VehicleModel};
        // A double integrator above its velocity bound with the goal ahead: every term is a
        // (hinged) linear residual, so Gauss-Newton is the exact Hessian.
        let cfg = MpcConfig {
            model: VehicleModel::PointMass(PointMass {
                params: Default::default(),
                dt: 0.05,
            }),
            ..MpcConfig::default()
        };
        let data = ProblemData {
            x0: State::from([0.0, 0.0, 1.5, 2.5, 0.3, 0.0, 0.0, 0.0]),
            goal: [4.0, 1.0, 1.2],
            ..Default::default()
        };
        let nu = cfg.settings.n_vars();
        let mut rollout = Rollout::new(cfg.settings.horizon);
        let u: Vec<f64> = (0..nu)
            .map(|i| 0.4 + 0.2 * ((i as f64) * 0.9).sin())
            .collect();
        let hessian = cost::gauss_newton_matrix(&cfg, &data, &u);
        cost(&cfg, &data, &u, &mut rollout);
        let velocity_active = rollout.states[1..].iter().all(|x| x[3] > 2.0);
        assert!(
            velocity_active,
            "the velocity bound's term is active at every stage"
        );
        let step = 1e-5;
        let (mut up, mut down) = (vec![0.0; nu], vec![0.0; nu]);
        let mut worst = 0.0f64;
        for i in 0..nu {
            let mut v = u.clone();
            v[i] += step;
            cost_and_gradient(&cfg, &data, &v, &mut up, &mut rollout);
            v[i] -= 2.0 * step;
            cost_and_gradient(&cfg, &data, &v, &mut down, &mut rollout);
            for r in 0..nu {
                let fd = (up[r] - down[r]) / (2.0 * step);
                worst = worst.max((fd - hessian[(r, i)]).abs());
            }
        }
        assert!(
            worst <= 1e-5 * hessian.amax(),
            "{worst} of {}",
            hessian.amax()
        );
    }

    #[test]
    fn alm_gradient_matches_central_differences() {
        let cfg = MpcConfig::default();
        let mut data = busy_problem(&cfg);
        let pairs = data.n_robots(cfg.settings.horizon) + data.n_obstacles();
        data.alm_penalty = 300.0;
        data.multipliers = (0..cfg.settings.horizon * pairs)
            .map(|i| (i % 7) as f64 * 0.3)
            .collect();
        let mut rollout = Rollout::new(cfg.settings.horizon);
        let u: Vec<f64> = (0..cfg.settings.n_vars())
            .map(|i| 0.15 * ((i as f64) * 0.7).sin())
            .collect();
        let mut grad = vec![0.0; u.len()];
        cost_and_gradient(&cfg, &data, &u, &mut grad, &mut rollout);
        let h = 1e-6;
        for i in 0..u.len() {
            let mut up = u.clone();
            let mut um = u.clone();
            up[i] += h;
            um[i] -= h;
            let fd = (cost(&cfg, &data, &up, &mut rollout) - cost(&cfg, &data, &um, &mut rollout))
                / (2.0 * h);
            assert!(
                (fd - grad[i]).abs() / fd.abs().max(1.0) < 1e-5,
                "u[{i}]: fd {fd} vs {}",
                grad[i]
            );
        }
    }

    #[test]
    fn alm_makes_an_overlapping_constraint_hard() {
        // A neighbour parked right on the straight path: the soft penalty and ALM must both go
        // round, ALM to within its tolerance of contact at most.
        let cfg = MpcConfig::with_settings(MpcSettings {
            constraint_mode: ConstraintMode::alm(),
            max_solve_time_s: Some(0.5),
            ..MpcSettings::default()
        });
        let mut mpc = Nmpc::new(cfg, 1, 0);
        mpc.set_state_and_goal(
            &swarmcast_core::model::hover_state([0.0, 0.0, 1.0]),
            [2.0, 0.0, 1.0],
        );
        mpc.add_robot((0..20).map(|_| [0.9, 0.05, 1.0]));
        let report = mpc.solve();
        assert!(!report.failed(), "{report:?}");
        assert!(report.max_violation <= 1e-3, "{report:?}");
    }

    /// The ego flies +x at 1.5 m/s towards a neighbour coming head-on at the same height, slightly
    /// off the line so that the problem is symmetric in z only.
    fn level_head_on(cfg: &MpcConfig) -> Nmpc {
        let mut mpc = Nmpc::new(cfg.clone(), 1, 0);
        let mut x0 = swarmcast_core::model::hover_state([0.0, 0.0, 1.2]);
        x0[3] = 1.5;
        mpc.set_state_and_goal(&x0, [5.0, 0.0, 1.2]);
        let dt = cfg.model.dt_s();
        mpc.add_robot((1..=cfg.settings.horizon).map(|k| [2.4 - 1.5 * dt * k as f64, 0.05, 1.2]));
        mpc
    }

    fn largest_climb(mpc: &Nmpc) -> f64 {
        mpc.plan()
            .iter()
            .map(|p| (p[2] - 1.2).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn vertical_starts_leave_the_plane_of_a_level_head_on_encounter() {
        // PANOC alone: the Gauss-Newton steps, which do not stop at a saddle, would leave this
        // plane too, but only through the round-off (1e-9 m) of the level solution.
        let single = MpcConfig::with_settings(MpcSettings {
            vertical_starts: false,
            gauss_newton_steps: 0,
            ..MpcSettings::default()
        });
        let mut level = level_head_on(&single);
        let one = level.solve();
        assert!(
            largest_climb(&level) < 1e-6,
            "one start stays level: {}",
            largest_climb(&level)
        );
        let multi = MpcConfig::with_settings(MpcSettings {
            vertical_starts: true,
            ..MpcSettings::default()
        });
        let mut mpc = level_head_on(&multi);
        let three = mpc.solve();
        assert!(!three.failed(), "{three:?}");
        assert!(
            three.cost < one.cost * 0.98,
            "{} vs {}",
            three.cost,
            one.cost
        );
        assert!(
            largest_climb(&mpc) > 0.1,
            "climbs or dives {}",
            largest_climb(&mpc)
        );
        // The exact-solve reference: a long, high-accuracy run (10⁴ iterations) from the result
        // improves it by well under 1 % (at the default tolerance PANOC stops 0.35 % above this
        // ill-conditioned optimum; the warm start of later steps refines it), and the same run
        // from the level solution stays in the plane, above it.
        let exact = MpcConfig {
            settings: MpcSettings {
                tolerance: 1e-10,
                max_iterations: 20_000,
                ..single.settings.clone()
            },
            ..single.clone()
        };
        let mut reference = level_head_on(&exact);
        reference.set_initial_guess(mpc.inputs());
        let polished = reference.solve();
        let gap = (three.cost - polished.cost) / polished.cost.abs();
        assert!(gap < 1e-2, "relative gap {gap}: {three:?} {polished:?}");
        let mut reference = level_head_on(&exact);
        let level_optimum = reference.solve();
        assert!(
            level_optimum.cost > polished.cost,
            "{level_optimum:?} vs {polished:?}"
        );
    }

    #[test]
    fn the_gradient_test_runs_on_where_panocs_own_test_stops_early() {
        let panoc_only = MpcConfig::with_settings(MpcSettings {
            gradient_tolerance: 0.0,
            ..MpcSettings::default()
        });
        // The two checks are independent and long (their reference solves): side by side.
        let (plain, refined) = std::thread::scope(|scope| {
            let plain = scope.spawn(|| crate::reference::reference_check(&panoc_only, 20, 5, 2, 7));
            let default = MpcConfig::default();
            let refined = crate::reference::reference_check(&default, 20, 5, 2, 7);
            (plain.join().expect("the check does not panic"), refined)
        });
        let within = |gaps: &[crate::reference::ReferenceGap]| {
            gaps.iter().filter(|g| g.best_known_gap <= 1e-3).count()
        };
        // Measured: 15 and 19 of 20. PANOC's own test stops instance 2 after 4 iterations 38 %
        // above the optimum of its basin, instance 16 after 2 iterations 88 % above it.
        assert!(within(&plain) <= 16, "{plain:?}");
        assert!(within(&refined) >= 18, "{refined:?}");
        // In its own basin nearly every default solve is at the optimum (measured: 19 of 20
        // within 2e-8; instance 18, where the hinges switch from step to step, stops 10 % above
        // what the long reference run reaches from it).
        let at_optimum = refined
            .iter()
            .filter(|g| g.relative_cost_gap <= 1e-6)
            .count();
        assert!(at_optimum >= 19, "{refined:?}");
        for k in [2, 16] {
            assert!(plain[k].best_known_gap > 0.1, "{k}: {:?}", plain[k]);
            assert!(refined[k].best_known_gap < 1e-6, "{k}: {:?}", refined[k]);
            assert!(refined[k].iterations <= plain[k].iterations + 50);
        }
    }

    #[test]
    fn the_margin_growth_widens_the_constraint_with_the_look_ahead() {
        // A hovering neighbour 0.9 m away: clear of 2r + margin = 0.82 m at every stage, but not
        // of a tube that grows by 0.5 m/s × kΔt (0.845 m at stage 1, 1.32 m at stage 20).
        let fixed = MpcConfig::default();
        let growing = MpcConfig::with_settings(MpcSettings {
            margin_growth_mps: 0.5,
            ..MpcSettings::default()
        });
        let mut data = ProblemData {
            x0: swarmcast_core::model::hover_state([0.0, 0.0, 1.2]),
            goal: [0.0, 0.0, 1.2],
            ..Default::default()
        };
        data.robots = vec![[0.9, 0.0, 1.2]; fixed.settings.horizon];
        let hover = vec![0.0; fixed.settings.n_vars()];
        let mut rollout = Rollout::new(fixed.settings.horizon);
        let violation = |cfg: &MpcConfig, rollout: &mut Rollout| {
            cost::max_collision_violation(cfg, &data, &hover, rollout)
        };
        assert!(violation(&fixed, &mut rollout) < 0.0);
        let grown = violation(&growing, &mut rollout);
        assert!((grown - (1.0 - 0.9 / 1.32)).abs() < 1e-9, "{grown}");
        assert!(
            cost(&growing, &data, &hover, &mut rollout)
                > cost(&fixed, &data, &hover, &mut rollout) + 1.0
        );
        assert!((data.robot_axis_at(&growing, 0, 1) - 0.845).abs() < 1e-12);
    }

    #[test]
    fn the_obstacle_margin_widens_obstacles_only() {
        // A walker 0.8 + 0.02 + 0.05 m ahead of a hovering robot: clear with the shared margin,
        // inside the constraint with 0.1 m more from obstacles; a robot as close stays clear.
        let axes = swarmcast_core::world::DEFAULT_OBSTACLE_SEMI_AXES_M;
        let with = |obstacle_margin_m: f64, obstacle: bool| {
            let cfg = MpcConfig::with_settings(MpcSettings {
                obstacle_margin_m,
                ..MpcSettings::default()
            });
            let mut mpc = Nmpc::new(cfg.clone(), 1, 1);
            mpc.set_state_and_goal(
                &swarmcast_core::model::hover_state([0.0, 0.0, 0.9]),
                [0.0, 0.0, 0.9],
            );
            let at = [axes[0] + 0.4 + 0.07, 0.0, 0.9];
            if obstacle {
                mpc.add_obstacle(axes, vec![at; cfg.settings.horizon]);
            } else {
                mpc.add_robot(vec![[0.87, 0.0, 0.9]; cfg.settings.horizon]);
            }
            let hover = vec![0.0; cfg.settings.n_vars()];
            let mut rollout = Rollout::new(cfg.settings.horizon);
            cost::max_collision_violation(&cfg, mpc.data(), &hover, &mut rollout)
        };
        assert!(with(0.0, true) < 0.0);
        assert!(with(0.1, true) > 0.0);
        assert!(with(0.1, false) < 0.0);
    }

    #[test]
    fn the_closing_speed_margin_grows_for_an_approaching_robot_only() {
        let cfg = MpcConfig::with_settings(MpcSettings {
            closing_speed_margin_s: 0.2,
            ..MpcSettings::default()
        });
        let mut mpc = level_head_on(&cfg);
        let dt = cfg.model.dt_s();
        // A second neighbour flying away at the ego's speed.
        mpc.add_robot((1..=cfg.settings.horizon).map(|k| [-2.0 - 1.5 * dt * k as f64, 0.0, 1.2]));
        let base = 2.0 * cfg.robot_radius_m + cfg.settings.safety_margin_m;
        let axes = &mpc.data().robot_axes;
        // Closing at 3 m/s: 0.2 s × 3 m/s = 0.6 m more (nearly: the neighbour is a little off line).
        assert!((axes[0] - base - 0.6).abs() < 0.01, "{axes:?}");
        assert_eq!(axes[1], base);
    }

    #[test]
    fn solve_reaches_towards_goal_and_respects_bounds() {
        let cfg = MpcConfig::default();
        let mut mpc = Nmpc::new(cfg.clone(), 0, 0);
        mpc.set_state_and_goal(
            &swarmcast_core::model::hover_state([0.0, 0.0, 1.0]),
            [3.0, 0.0, 1.0],
        );
        let report = mpc.solve();
        assert!(!report.failed(), "{report:?}");
        let u = mpc.control();
        // Full forward tilt (pitch command positive) to accelerate towards +x.
        assert!(u[1] > 0.1, "pitch {}", u[1]);
        assert!(u[1] <= cfg.model.max_control()[1] + 1e-12);
        let plan = mpc.plan();
        assert_eq!(plan.len(), 20);
        assert!(plan[19][0] > plan[0][0] + 0.5);
    }

    #[test]
    fn injected_faults_fail_a_seeded_fraction_of_solves() {
        let run = |probability: f64, seed: u64| {
            let cfg = MpcConfig::with_settings(MpcSettings {
                fault_injection: Some(swarmcast_core::config::FaultInjection { probability, seed }),
                ..MpcSettings::default()
            });
            let mut mpc = Nmpc::new(cfg, 0, 0);
            let x0 = swarmcast_core::model::hover_state([0.0, 0.0, 1.0]);
            (0..200)
                .map(|_| {
                    mpc.set_state_and_goal(&x0, [3.0, 0.0, 1.0]);
                    mpc.solve().status == SolveStatus::Failed(FailureReason::Injected)
                })
                .collect::<Vec<bool>>()
        };
        let some = run(0.1, 4);
        let count = some.iter().filter(|f| **f).count();
        assert!((8..=35).contains(&count), "{count} of 200");
        assert_eq!(some, run(0.1, 4), "same seed, same faults");
        assert_ne!(some, run(0.1, 5));
        assert!(run(1.0, 0).iter().all(|f| *f));
        assert!(!run(0.0, 0).iter().any(|f| *f));
    }

    #[test]
    fn forced_failure_uses_shifted_plan_then_brakes() {
        let cfg = MpcConfig::default();
        let mut mpc = Nmpc::new(cfg.clone(), 0, 0);
        let x0 = swarmcast_core::model::hover_state([0.0, 0.0, 1.0]);
        mpc.set_state_and_goal(&x0, [3.0, 0.0, 1.0]);
        assert!(!mpc.solve().failed());
        let good: Vec<f64> = mpc.inputs().to_vec();
        // A non-finite state forces a numerical failure: the fallback is the plan shifted by one.
        let mut bad = x0;
        bad[3] = f64::NAN;
        mpc.set_state_and_goal(&bad, [3.0, 0.0, 1.0]);
        let report = mpc.solve();
        assert_eq!(report.status, SolveStatus::Failed(FailureReason::Numerical));
        assert_eq!(report.fallback, Fallback::ShiftedPlan);
        assert_eq!(&mpc.inputs()[..3], &good[3..6]);
        // Out of time: a zero wall-clock cap.
        let mut strict = Nmpc::new(
            MpcConfig {
                settings: MpcSettings {
                    max_solve_time_s: Some(0.0),
                    ..cfg.settings.clone()
                },
                ..cfg
            },
            0,
            0,
        );
        strict.set_state_and_goal(&x0, [3.0, 0.0, 1.0]);
        let report = strict.solve();
        assert_eq!(report.status, SolveStatus::Failed(FailureReason::OutOfTime));
        // No accepted plan yet: brake (level attitude at hover).
        assert_eq!(report.fallback, Fallback::Brake);
        assert_eq!(strict.control(), swarmcast_core::model::Control::zeros());
    }
}
