//! Projected Gauss-Newton steps on the NMPC cost, the second-order stage of the refinement.
//!
//! Every term of the cost is a weighted square, so its Gauss-Newton matrix holds the curvature
//! of the stiff slack penalties (velocity bounds, collision margins, the BVC cell) that makes a
//! first-order method crawl: a Newton step on the free inputs crosses such a valley in one step
//! where PANOC needs hundreds. The inputs at a bound that the gradient pushes outwards are held
//! (projected Newton, Bertsekas 1982), the step comes from a Riccati recursion over the stages
//! ([`cost::gauss_newton_step`]), and a backtracking line search along the projected path keeps
//! every step a decrease of the cost.

use std::cell::Cell;
use std::time::Instant;

use crate::config::MpcConfig;
use crate::cost::{self, GaussNewtonBuffers, ProblemData, Rollout};

/// Step halvings of one line search before the step counts as stalled.
const MAX_BACKTRACKS: usize = 8;
/// Armijo's sufficient-decrease fraction.
const ARMIJO: f64 = 1e-4;
/// Smallest regularisation μ of the step's matrix: only against round-off, the input cost
/// already makes it positive definite.
const MIN_DAMPING: f64 = 1e-9;
/// After a failed line search μ grows (Levenberg-Marquardt: the step turns towards the
/// gradient and shortens) at least to this, by this factor, up to the largest.
const FIRST_DAMPING: f64 = 1e-2;
const DAMPING_GROWTH: f64 = 100.0;
const MAX_DAMPING: f64 = 1e6;

/// ‖u − Π(u − g)‖₂: the projected gradient with unit step on the box [lower, upper].
pub(crate) fn projected_step_norm(u: &[f64], g: &[f64], lower: &[f64], upper: &[f64]) -> f64 {
    u.iter()
        .zip(g)
        .zip(lower.iter().zip(upper))
        .map(|((u, g), (lo, hi))| {
            let step = u - (u - g).clamp(*lo, *hi);
            step * step
        })
        .sum::<f64>()
        .sqrt()
}

/// Spends one of `left` (an evaluation budget); false when none is left.
pub(crate) fn spend(left: &Cell<usize>) -> bool {
    match left.get() {
        0 => false,
        n => {
            left.set(n - 1);
            true
        }
    }
}

/// Where a run of [`ProjectedGaussNewton::run`] ended.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NewtonOutcome {
    /// Accepted steps.
    pub steps: usize,
    /// Cost at the final `u` (NaN if the budget allowed no evaluation).
    pub cost: f64,
    /// Its projected gradient norm, if the budget allowed evaluating it.
    pub projected_gradient: Option<f64>,
}

/// Buffers of the projected Gauss-Newton refinement (allocated once per controller).
pub(crate) struct ProjectedGaussNewton {
    buffers: GaussNewtonBuffers,
    gradient: Vec<f64>,
    held: Vec<bool>,
    step: Vec<f64>,
    trial: Vec<f64>,
}

impl ProjectedGaussNewton {
    /// Buffers for horizon N (3N inputs).
    pub fn new(horizon: usize) -> Self {
        let nu = 3 * horizon;
        Self {
            buffers: GaussNewtonBuffers::new(horizon),
            gradient: vec![0.0; nu],
            held: vec![false; nu],
            step: vec![0.0; nu],
            trial: vec![0.0; nu],
        }
    }

    /// Tries up to `max_steps` projected Gauss-Newton steps from `u` (updated in place) while its
    /// projected gradient is above `tolerance`; a step whose line search fails is tried again
    /// with more damping. Each linearisation and each cost evaluation of the line search spends
    /// one of `evaluations`; no step starts after `deadline`; `u` moves only to points of lower
    /// cost.
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &mut self,
        cfg: &MpcConfig,
        data: &ProblemData,
        rollout: &mut Rollout,
        u: &mut [f64],
        (lower, upper): (&[f64], &[f64]),
        tolerance: f64,
        max_steps: usize,
        evaluations: &Cell<usize>,
        deadline: Option<Instant>,
    ) -> NewtonOutcome {
        let mut outcome = NewtonOutcome {
            steps: 0,
            cost: f64::NAN,
            projected_gradient: None,
        };
        if !spend(evaluations) {
            return outcome;
        }
        let mut value =
            cost::linearise(cfg, data, u, &mut self.gradient, &mut self.buffers, rollout);
        let mut gradient = projected_step_norm(u, &self.gradient, lower, upper);
        outcome.cost = value;
        outcome.projected_gradient = Some(gradient);
        let mut damping = MIN_DAMPING;
        let mut tries = 0;
        while gradient > tolerance && tries < max_steps && value.is_finite() {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                break;
            }
            tries += 1;
            // Held: at (or within the projected gradient of) a bound the gradient pushes into.
            let near = gradient.min(1e-3);
            for i in 0..u.len() {
                let g = self.gradient[i];
                self.held[i] =
                    (u[i] <= lower[i] + near && g > 0.0) || (u[i] >= upper[i] - near && g < 0.0);
            }
            if !cost::gauss_newton_step(
                cfg,
                u,
                &self.held,
                damping,
                &mut self.step,
                &mut self.buffers,
                rollout,
            ) {
                break;
            }
            // Backtracking along the projected path u(α) = Π(u + α·step).
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..MAX_BACKTRACKS {
                if !spend(evaluations) {
                    break;
                }
                let mut decrease = 0.0;
                for i in 0..u.len() {
                    self.trial[i] = (u[i] + alpha * self.step[i]).clamp(lower[i], upper[i]);
                    decrease += self.gradient[i] * (u[i] - self.trial[i]);
                }
                let trial_cost = cost::cost(cfg, data, &self.trial, rollout);
                if trial_cost.is_finite() && trial_cost < value - ARMIJO * decrease.max(0.0) {
                    accepted = Some(trial_cost);
                    break;
                }
                alpha *= 0.5;
            }
            let Some(trial_cost) = accepted else {
                if damping >= MAX_DAMPING {
                    break;
                }
                damping = (damping * DAMPING_GROWTH).max(FIRST_DAMPING);
                continue;
            };
            damping = (damping / DAMPING_GROWTH).max(MIN_DAMPING);
            u.copy_from_slice(&self.trial);
            outcome.steps += 1;
            outcome.cost = trial_cost;
            outcome.projected_gradient = None;
            if !spend(evaluations) {
                break;
            }
            value = cost::linearise(cfg, data, u, &mut self.gradient, &mut self.buffers, rollout);
            gradient = projected_step_norm(u, &self.gradient, lower, upper);
            outcome.cost = value;
            outcome.projected_gradient = Some(gradient);
        }
        outcome
    }
}
