//! NMPC settings: horizon, weights, collision potential and solver limits.

use std::time::Duration;

use swarmcast_core::model::Bebop;
use swarmcast_core::world::{WorldBox, DEFAULT_ROBOT_RADIUS_M};

/// Cost weights (spec §2.1; the original's `initialize.m`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// Terminal goal weight w_wp on ‖p_g − p_N‖² / max(‖p_g − p_0‖², 1 m²).
    pub goal_terminal: f64,
    /// Input weight w_u on Σ (u / u_max)² at every stage.
    pub input: f64,
    /// Collision-potential weight w_c at stages 1…N−1.
    pub collision_stage: f64,
    /// Collision-potential weight w_c at stage N.
    pub collision_terminal: f64,
    /// Slack weight w_s on each squared collision violation (normalised distance units).
    pub collision_slack: f64,
    /// Weight on each squared velocity-bound violation ((m/s)²).
    pub velocity_slack: f64,
    /// Weight on each squared workspace violation (m²).
    pub workspace_slack: f64,
    /// Weight on each squared violation of a cell half-space (m²) (buffered Voronoi cells).
    pub cell_slack: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            goal_terminal: 8.0,
            input: 0.1,
            collision_stage: 1.0,
            collision_terminal: 1.2,
            collision_slack: 1e4,
            velocity_slack: 1e4,
            workspace_slack: 1e4,
            cell_slack: 1e5,
        }
    }
}

/// Logistic collision potential σ(d) = 1 / (1 + exp(λ (d − β))) on the normalised distance d.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sigmoid {
    /// Steepness λ.
    pub lambda: f64,
    /// Centre β (d = 1 is contact).
    pub beta: f64,
}

/// How the collision constraints are enforced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConstraintMode {
    /// The paper's soft constraints: quadratic slack cost w_s (a squared-hinge penalty), one PANOC
    /// solve per step.
    SlackPenalty,
    /// Hard constraints by an augmented-Lagrangian outer loop around PANOC (the slack is dropped):
    /// μ ← max(0, μ + ρ·g), ρ ← `growth`·ρ while the violation does not shrink by 4×.
    AugmentedLagrangian {
        /// Initial penalty ρ.
        initial_penalty: f64,
        /// Penalty growth factor.
        growth: f64,
        /// Outer iterations at most.
        max_outer_iterations: usize,
        /// Stop when every constraint g = 1 − d is below this.
        tolerance: f64,
    },
}

impl ConstraintMode {
    /// ALM with ρ₀ = 100, growth 10, 10 outer iterations, tolerance 1e-4.
    pub fn alm() -> Self {
        ConstraintMode::AugmentedLagrangian {
            initial_penalty: 100.0,
            growth: 10.0,
            max_outer_iterations: 10,
            tolerance: 1e-4,
        }
    }
}

/// Everything that defines one robot's NMPC.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcConfig {
    /// Horizon N (stages 1…N are planned positions at t + kΔt).
    pub horizon: usize,
    /// Robot model (its Δt is the stage length).
    pub model: Bebop,
    /// Robot radius r (m).
    pub robot_radius_m: f64,
    /// Extra clearance added to every collision constraint (m), so that a plan on the boundary of a
    /// constraint is still clear of the strict collision test.
    pub safety_margin_m: f64,
    /// Box the robot's centre must stay in (the world shrunk by r is used).
    pub world: WorldBox,
    /// Cost weights.
    pub weights: Weights,
    /// Soft (slack penalty, the default) or hard (ALM) collision constraints.
    pub constraint_mode: ConstraintMode,
    /// Robot–robot potential (λ = 10, β = 1.2 in the original).
    pub robot_potential: Sigmoid,
    /// Robot–obstacle potential (λ = 10, β = 1.4 in the original).
    pub obstacle_potential: Sigmoid,
    /// PANOC tolerance on the fixed-point residual.
    pub tolerance: f64,
    /// PANOC iteration cap.
    pub max_iterations: usize,
    /// Wall-clock cap per solve.
    pub max_duration: Duration,
    /// L-BFGS memory.
    pub lbfgs_memory: usize,
    /// Largest constraint violation (normalised distance units) of an unconverged iterate that is
    /// still applied; beyond it the solve counts as failed and the fallback runs.
    pub accept_violation: f64,
}

impl Default for MpcConfig {
    /// The paper's N = 20, Δt = 0.05 s, r = 0.4 m and the original's weights.
    fn default() -> Self {
        Self {
            horizon: 20,
            model: Bebop::default(),
            robot_radius_m: DEFAULT_ROBOT_RADIUS_M,
            safety_margin_m: 0.02,
            world: WorldBox::default(),
            weights: Weights::default(),
            constraint_mode: ConstraintMode::SlackPenalty,
            robot_potential: Sigmoid {
                lambda: 10.0,
                beta: 1.2,
            },
            obstacle_potential: Sigmoid {
                lambda: 10.0,
                beta: 1.4,
            },
            tolerance: 1e-4,
            max_iterations: 200,
            max_duration: Duration::from_millis(20),
            lbfgs_memory: 10,
            accept_violation: 0.02,
        }
    }
}

impl MpcConfig {
    /// Number of decision variables (3 inputs per stage).
    pub fn n_vars(&self) -> usize {
        3 * self.horizon
    }

    /// Sets the horizon N.
    pub fn with_horizon(mut self, horizon: usize) -> Self {
        assert!(horizon > 0, "horizon must be positive");
        self.horizon = horizon;
        self
    }
}
