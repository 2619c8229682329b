//! Planner settings: the NMPC's horizon, weights, collision potentials, solver limits and
//! constraint mode, and the buffered-Voronoi-cell rules, with the paper's values as defaults.
//!
//! They are plain data so that a scenario file can carry them (its `[planner]` table), a robot's
//! config can embed them and a separate TOML file can hold them; unknown fields are rejected.
//! ```toml
//! [planner.mpc]
//! horizon = 20               # stages N of Δt
//! safety_margin_m = 0.02
//! obstacle_margin_m = 0.0      # more clearance from obstacles (people) than from robots
//! closing_speed_margin_s = 0.0   # more clearance from robots closing in: this many s × closing speed
//! margin_growth_mps = 0.0        # more clearance from robots at later stages: this × look-ahead time
//! vertical_starts = true         # also start PANOC climbing and descending, keep the best plan
//! tolerance = 1e-4           # PANOC fixed-point residual
//! gradient_tolerance = 1e-3  # and the projected gradient (0: PANOC's test only)
//! max_refine_iterations = 50 # iterations the gradient test may add
//! refine_penalty_scale = 0.01 # its rounds first solve with the slack weights × this
//! gauss_newton_steps = 20     # before them, projected Gauss-Newton steps
//! max_iterations = 200
//! # max_solve_time_s = 0.02  # wall-clock cap per solve; absent = iteration caps only (deterministic)
//! [planner.mpc.weights]
//! goal_terminal = 8.0
//! [planner.mpc.constraint_mode]
//! type = "slack-penalty"     # or "augmented-lagrangian" (with its own fields)
//! [planner.guide]
//! static_obstacles = true        # aim past a pillar that blocks the way to the goal
//! right_hand_turn_rad = 0.3      # decentralized robots: aim this far right of a blocked goal (0: off)
//! [planner.bvc]
//! right_hand_rule_rad = 0.2618
//! [planner.centralized]
//! order = "index"            # or "shuffled": a random order per episode, drawn from order_seed
//! order_seed = 0
//! ```

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// Cost weights (spec §2.1; the original's `initialize.m`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sigmoid {
    /// Steepness λ.
    pub lambda: f64,
    /// Centre β (d = 1 is contact).
    pub beta: f64,
}

/// How the collision constraints are enforced.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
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

/// The NMPC's settings, as the `[planner.mpc]` table holds them: horizon, margins, weights,
/// potentials and solver limits. Plain data: the vehicle model, the robot's radius and the world
/// box the solver also needs come from the scenario or the robot's config, and
/// `swarmcast_mpc::MpcConfig` joins them with these settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcSettings {
    /// Horizon N (stages 1…N are planned positions at t + kΔt).
    pub horizon: usize,
    /// Extra clearance added to every collision constraint (m), so that a plan on the boundary of a
    /// constraint is still clear of the strict collision test.
    pub safety_margin_m: f64,
    /// More clearance from obstacles (walking people) than from robots (m): added to the
    /// obstacle constraints on top of `safety_margin_m`; 0 (the default) is the paper's one
    /// margin for both.
    pub obstacle_margin_m: f64,
    /// Extra clearance from another robot per m/s at which the pair closes in, in seconds: the
    /// robot-robot constraint of neighbour j grows by this × max(0, closing speed_j) (m), from the
    /// own velocity and the neighbour's predicted one at the first stages. About the command
    /// latency covers how far the pair closes before a command acts; 0 (the default) is the
    /// paper's fixed margin.
    pub closing_speed_margin_s: f64,
    /// Extra clearance from another robot per second of look-ahead (m/s): the robot–robot
    /// constraint at stage k grows by this × kΔt, a tube around the neighbour's prediction that
    /// widens as the prediction grows less certain; 0 (the default) is the paper's fixed margin.
    pub margin_growth_mps: f64,
    /// With other robots to avoid, run PANOC twice more, from the warm start with a climbing and
    /// with a descending vertical input added, and keep the plan of lowest cost. A team at one
    /// height poses a problem symmetric in z whose gradient has no vertical component, so a single
    /// start never leaves the plane even where passing over or under is faster.
    pub vertical_starts: bool,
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
    /// Second stopping test, on the projected gradient ‖u − Π(u − ∇J(u))‖₂ (unit step, J's own
    /// scale): a solve that meets `tolerance` with a larger one runs on, with the tolerance
    /// tightened in proportion, until it passes or `max_refine_iterations` are spent; 0 turns it
    /// off. PANOC's own test is on the γ-scaled residual, and γ = 1/L is tiny where a slack
    /// penalty is stiff, so that test alone stops up to tens of percent above the optimum there.
    pub gradient_tolerance: f64,
    /// PANOC iterations the projected-gradient test may add to a converged solve, with four cost
    /// or gradient evaluations per iteration on average (a stiff problem's line search
    /// backtracks about ten times per iteration): where the penalties are so stiff that it needs
    /// more, the solve stops there, so that the test costs at most this much time.
    pub max_refine_iterations: usize,
    /// While the projected-gradient test runs on, each round first solves the problem with the
    /// slack weights (collision, velocity, workspace, cell) times this factor, then the problem
    /// itself from there; in (0, 1], 1 = no softened round.
    pub refine_penalty_scale: f64,
    /// While the projected-gradient test runs on, at most this many projected Gauss-Newton
    /// steps are tried first (each the minimiser of the model with the Gauss-Newton matrix,
    /// which holds the stiff penalties' curvature, by a Riccati recursion over the stages; a
    /// failed line search counts as a try), before the PANOC rounds; 0: PANOC rounds only.
    pub gauss_newton_steps: usize,
    /// PANOC iteration cap per solve.
    pub max_iterations: usize,
    /// Wall-clock cap per solve (s); `None` (the default) stops on the iteration cap only, so that
    /// results do not depend on machine load. Real-time use sets it (see [`MpcSettings::real_time`]).
    pub max_solve_time_s: Option<f64>,
    /// L-BFGS memory.
    pub lbfgs_memory: usize,
    /// Largest constraint violation (normalised distance units) of an unconverged iterate that is
    /// still applied; beyond it the solve counts as failed and the fallback runs.
    pub accept_violation: f64,
    /// Test harness: make a seeded fraction of solves fail on purpose, so that the fallback is
    /// exercised in closed loop (absent: none). Each robot draws its own faults from `seed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fault_injection: Option<FaultInjection>,
}

/// A seeded fraction of NMPC solves that fail on purpose (the fallback then acts).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultInjection {
    /// Probability that a solve fails, in [0, 1].
    pub probability: f64,
    /// Seed of the draws (mixed with the robot's index by the planners).
    #[serde(default)]
    pub seed: u64,
}

impl FaultInjection {
    /// The same injection with a seed of robot `robot`'s own, so that every robot draws its own
    /// faults.
    pub fn for_robot(self, robot: u64) -> Self {
        Self {
            seed: crate::rng::mix64(self.seed ^ crate::rng::mix64(robot)),
            ..self
        }
    }
}

impl Default for MpcSettings {
    /// The paper's N = 20 and the original's weights; iteration caps only.
    fn default() -> Self {
        Self {
            horizon: 20,
            safety_margin_m: 0.02,
            obstacle_margin_m: 0.0,
            closing_speed_margin_s: 0.0,
            margin_growth_mps: 0.0,
            vertical_starts: true,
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
            gradient_tolerance: 1e-3,
            max_refine_iterations: 50,
            refine_penalty_scale: 0.01,
            gauss_newton_steps: 20,
            max_iterations: 200,
            max_solve_time_s: None,
            lbfgs_memory: 10,
            accept_violation: 0.02,
            fault_injection: None,
        }
    }
}

/// Largest accepted NMPC horizon (stages).
pub const MAX_HORIZON: usize = 500;

impl MpcSettings {
    /// The wall-clock cap of real-time use (20 ms per solve, under the 50 ms control period).
    pub const REAL_TIME_CAP_S: f64 = 0.02;

    /// The defaults with the real-time wall-clock cap of [`MpcSettings::REAL_TIME_CAP_S`].
    pub fn real_time() -> Self {
        Self {
            max_solve_time_s: Some(Self::REAL_TIME_CAP_S),
            ..Self::default()
        }
    }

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

    /// The same settings with the slack weights times `refine_penalty_scale`: the softened
    /// problem of the NMPC's refinement rounds.
    pub fn softened(&self) -> Self {
        let scale = self.refine_penalty_scale;
        let mut softened = self.clone();
        let w = &mut softened.weights;
        w.collision_slack *= scale;
        w.velocity_slack *= scale;
        w.workspace_slack *= scale;
        w.cell_slack *= scale;
        softened
    }

    /// The wall-clock cap as a duration (`None`: no cap).
    pub fn max_duration(&self) -> Option<Duration> {
        self.max_solve_time_s.map(Duration::from_secs_f64)
    }

    /// Checks the solver settings; on error gives the offending field's name and why.
    pub fn check(&self) -> Result<(), (String, String)> {
        let err = |field: &str, reason: String| Err((field.to_string(), reason));
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if self.horizon == 0 || self.horizon > MAX_HORIZON {
            return err(
                "horizon",
                format!("must be in 1..={MAX_HORIZON}, got {}", self.horizon),
            );
        }
        if !finite_nonneg(self.safety_margin_m) || self.safety_margin_m > 1.0 {
            return err(
                "safety_margin_m",
                format!("must be in [0, 1] m, got {}", self.safety_margin_m),
            );
        }
        if !finite_nonneg(self.obstacle_margin_m) || self.obstacle_margin_m > 2.0 {
            return err(
                "obstacle_margin_m",
                format!("must be in [0, 2] m, got {}", self.obstacle_margin_m),
            );
        }
        if !finite_nonneg(self.margin_growth_mps) || self.margin_growth_mps > 2.0 {
            return err(
                "margin_growth_mps",
                format!("must be in [0, 2] m/s, got {}", self.margin_growth_mps),
            );
        }
        if !finite_nonneg(self.closing_speed_margin_s) || self.closing_speed_margin_s > 2.0 {
            return err(
                "closing_speed_margin_s",
                format!("must be in [0, 2] s, got {}", self.closing_speed_margin_s),
            );
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return err(
                "tolerance",
                format!("must be a positive number, got {}", self.tolerance),
            );
        }
        if !(self.gradient_tolerance.is_finite() && self.gradient_tolerance >= 0.0) {
            return err(
                "gradient_tolerance",
                format!(
                    "must be a finite number ≥ 0, got {}",
                    self.gradient_tolerance
                ),
            );
        }
        if !(self.refine_penalty_scale > 0.0 && self.refine_penalty_scale <= 1.0) {
            return err(
                "refine_penalty_scale",
                format!("must be in (0, 1], got {}", self.refine_penalty_scale),
            );
        }
        if self.gauss_newton_steps > 1000 {
            return err(
                "gauss_newton_steps",
                format!("must be in 0..=1000, got {}", self.gauss_newton_steps),
            );
        }
        if self.max_refine_iterations > 1_000_000 {
            return err(
                "max_refine_iterations",
                format!("must be in 0..=1000000, got {}", self.max_refine_iterations),
            );
        }
        if self.max_iterations == 0 || self.max_iterations > 1_000_000 {
            return err(
                "max_iterations",
                format!("must be in 1..=1000000, got {}", self.max_iterations),
            );
        }
        if let Some(t) = self.max_solve_time_s {
            if !(t.is_finite() && t > 0.0 && t <= 60.0) {
                return err("max_solve_time_s", format!("must be in (0, 60] s, got {t}"));
            }
        }
        if self.lbfgs_memory == 0 || self.lbfgs_memory > 100 {
            return err(
                "lbfgs_memory",
                format!("must be in 1..=100, got {}", self.lbfgs_memory),
            );
        }
        if !finite_nonneg(self.accept_violation) {
            return err(
                "accept_violation",
                format!("must be a finite number ≥ 0, got {}", self.accept_violation),
            );
        }
        if let Some(f) = self.fault_injection {
            if !(0.0..=1.0).contains(&f.probability) {
                return err(
                    "fault_injection.probability",
                    format!("must be in [0, 1], got {}", f.probability),
                );
            }
            if f.seed > i64::MAX as u64 {
                return err(
                    "fault_injection.seed",
                    format!("must be below 2^63 (a TOML integer), got {}", f.seed),
                );
            }
        }
        let w = &self.weights;
        for (name, v) in [
            ("goal_terminal", w.goal_terminal),
            ("input", w.input),
            ("collision_stage", w.collision_stage),
            ("collision_terminal", w.collision_terminal),
            ("collision_slack", w.collision_slack),
            ("velocity_slack", w.velocity_slack),
            ("workspace_slack", w.workspace_slack),
            ("cell_slack", w.cell_slack),
        ] {
            if !finite_nonneg(v) || v > 1e12 {
                return err(
                    &format!("weights.{name}"),
                    format!("must be in [0, 1e12], got {v}"),
                );
            }
        }
        for (name, s) in [
            ("robot_potential", &self.robot_potential),
            ("obstacle_potential", &self.obstacle_potential),
        ] {
            if !(s.lambda.is_finite() && s.lambda > 0.0 && s.beta.is_finite() && s.beta > 0.0) {
                return err(
                    name,
                    format!("lambda and beta must be positive numbers, got {s:?}"),
                );
            }
        }
        if let ConstraintMode::AugmentedLagrangian {
            initial_penalty,
            growth,
            max_outer_iterations,
            tolerance,
        } = self.constraint_mode
        {
            if !(initial_penalty.is_finite() && initial_penalty > 0.0)
                || !(growth.is_finite() && growth >= 1.0)
                || max_outer_iterations == 0
                || max_outer_iterations > 1000
                || !(tolerance.is_finite() && tolerance > 0.0)
            {
                return err(
                    "constraint_mode",
                    "augmented-lagrangian needs initial_penalty > 0, growth ≥ 1, 1 ≤ max_outer_iterations ≤ 1000, tolerance > 0".into(),
                );
            }
        }
        Ok(())
    }
}

/// Where the MPC-based planners aim: the goal itself (the paper) or a point the planner picks on
/// the way, to go round a pillar or give way to the right. These are the planners' rules, not
/// the NMPC's: the solver only sees the point it is given.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GuideSettings {
    /// Aim beside and past a near-static obstacle that blocks the straight line to the goal (the
    /// planners' coarse global guide, `swarmcast_planners::guide`); off: the goal itself, as in
    /// the paper.
    pub static_obstacles: bool,
    /// The decentralized predictive planners' right-hand rule (rad, in [0, π/2); 0: off, the
    /// paper's planner): when the straight flight to the goal would meet a neighbour's
    /// prediction, aim at the goal turned this far to the right about the robot (unless the
    /// turned flight meets an obstacle), so that robots converging on one point all give way the
    /// same way round (`swarmcast_planners::right_hand`).
    pub right_hand_turn_rad: f64,
}

impl Default for GuideSettings {
    /// The guide round static obstacles on, the right-hand rule at 0.3 rad.
    fn default() -> Self {
        Self {
            static_obstacles: true,
            right_hand_turn_rad: 0.3,
        }
    }
}

impl GuideSettings {
    /// Checks the values; on error gives the offending field's name and why.
    pub fn check(&self) -> Result<(), (String, String)> {
        let turn = self.right_hand_turn_rad;
        if !(turn.is_finite() && (0.0..std::f64::consts::FRAC_PI_2).contains(&turn)) {
            return Err((
                "right_hand_turn_rad".into(),
                format!("must be in [0, π/2) rad, got {turn}"),
            ));
        }
        Ok(())
    }
}

/// Settings of the buffered-Voronoi-cell robots (see the planner's docs for the rules).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BvcSettings {
    /// Rotation of each separating plane about the vertical (rad); 0 disables the right-hand rule.
    pub right_hand_rule_rad: f64,
    /// Extra buffer beyond r (m), for the soft cell constraint's tiny violations.
    pub extra_buffer_m: f64,
    /// Deadlock escape: slower than this (m/s) while more than 0.5 m from its goal, a robot aims
    /// to the right of its goal direction (0 disables it).
    pub deadlock_speed_mps: f64,
}

impl Default for BvcSettings {
    /// 15°, 0.02 m, 0.3 m/s (chosen on swap instances 0–9, see the planner's docs).
    fn default() -> Self {
        Self {
            right_hand_rule_rad: 15f64.to_radians(),
            extra_buffer_m: 0.02,
            deadlock_speed_mps: 0.3,
        }
    }
}

impl BvcSettings {
    /// Checks the values; on error gives the offending field's name and why.
    pub fn check(&self) -> Result<(), (String, String)> {
        if !(self.right_hand_rule_rad.is_finite() && self.right_hand_rule_rad.abs() < 1.5) {
            return Err((
                "right_hand_rule_rad".into(),
                format!(
                    "must be in (−1.5, 1.5) rad, got {}",
                    self.right_hand_rule_rad
                ),
            ));
        }
        if !(self.extra_buffer_m.is_finite() && (0.0..=1.0).contains(&self.extra_buffer_m)) {
            return Err((
                "extra_buffer_m".into(),
                format!("must be in [0, 1] m, got {}", self.extra_buffer_m),
            ));
        }
        if !(self.deadlock_speed_mps.is_finite() && self.deadlock_speed_mps >= 0.0) {
            return Err((
                "deadlock_speed_mps".into(),
                format!(
                    "must be a finite number ≥ 0, got {}",
                    self.deadlock_speed_mps
                ),
            ));
        }
        Ok(())
    }
}

/// The order in which the centralized sequential planner's robots plan at every step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanOrder {
    /// By index (robot 0 first), as the paper's planner and the demonstrations.
    #[default]
    Index,
    /// A random permutation per episode, drawn from `order_seed` and the robots' starts, kept
    /// for the whole episode.
    Shuffled,
}

/// Settings of the centralized sequential planner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CentralizedSettings {
    /// Who plans first.
    pub order: PlanOrder,
    /// Seed of the shuffled order (with `order = "shuffled"`).
    pub order_seed: u64,
}

impl CentralizedSettings {
    /// The planning order for robots starting at `starts` (m): `0..n` by index, or a
    /// permutation drawn from `order_seed` and the starts' bits (the same episode always gets
    /// the same order, whatever the machine).
    pub fn order(&self, starts: &[[f64; 3]]) -> Vec<usize> {
        let mut order: Vec<usize> = (0..starts.len()).collect();
        if self.order == PlanOrder::Shuffled {
            use rand::seq::SliceRandom;
            let episode = starts
                .iter()
                .flatten()
                .fold(0u64, |h, v| crate::rng::mix64(h ^ v.to_bits()));
            order.shuffle(&mut crate::rng::stream(
                self.order_seed,
                "plan-order",
                episode,
            ));
        }
        order
    }
}

/// The `[planner]` table of a scenario (or a planner file of its own): NMPC, BVC,
/// neighbourhood and centralized-planner settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerSettings {
    /// The NMPC of every MPC-based planner.
    pub mpc: MpcSettings,
    /// Where the MPC-based planners aim (round static obstacles, the right-hand rule).
    pub guide: GuideSettings,
    /// The buffered Voronoi cells.
    pub bvc: BvcSettings,
    /// Which robots and obstacles each decentralized robot plans against and predicts from.
    pub neighbourhood: crate::neighbourhood::Neighbourhood,
    /// The centralized sequential planner's order.
    pub centralized: CentralizedSettings,
}

impl PlannerSettings {
    /// Tube growth (m/s) of [`PlannerSettings::latency_tube`].
    pub const LATENCY_TUBE_GROWTH_MPS: f64 = 0.175;

    /// The defaults with a robot–robot clearance that grows by
    /// [`PlannerSettings::LATENCY_TUBE_GROWTH_MPS`] per second of look-ahead: the setting measured
    /// for 200 ms of command latency and 0.05 m/s disturbances with the plant-matched model
    /// (`examples/planner/latency-200ms.toml`, `docs/notes/reliability-log.md`), with the right-hand rule
    /// off as it was measured (with the rule the symmetric swap takes 1.11 × the centralized
    /// planner's duration).
    pub fn latency_tube() -> Self {
        let mut settings = Self::default().without_right_hand_rule();
        settings.mpc.margin_growth_mps = Self::LATENCY_TUBE_GROWTH_MPS;
        settings
    }

    /// The same settings with the decentralized planners as the paper flew them: no right-hand
    /// rule ([`GuideSettings::right_hand_turn_rad`] = 0), so that each robot aims at its goal itself.
    pub fn without_right_hand_rule(mut self) -> Self {
        self.guide.right_hand_turn_rad = 0.0;
        self
    }

    /// Parses a planner-settings TOML file's text (tables `[mpc]` and `[bvc]`); `file` names the
    /// source in errors, which name the field.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, crate::toml_input::ScenarioError> {
        let settings: Self = crate::toml_input::parse_toml(text, file)?;
        settings.check().map_err(
            |(field, reason)| crate::toml_input::ScenarioError::Invalid {
                file: file.to_string(),
                field,
                reason,
            },
        )?;
        Ok(settings)
    }

    /// Reads a planner-settings TOML file.
    pub fn from_toml_file(
        path: &std::path::Path,
    ) -> Result<Self, crate::toml_input::ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|reason| {
            crate::toml_input::ScenarioError::Io {
                file: file.clone(),
                reason,
            }
        })?;
        Self::from_toml_str(&text, &file)
    }

    /// Checks both tables; the field is named with its table (`mpc.horizon`).
    pub fn check(&self) -> Result<(), (String, String)> {
        self.mpc.check().map_err(|(f, r)| (format!("mpc.{f}"), r))?;
        self.guide
            .check()
            .map_err(|(f, r)| (format!("guide.{f}"), r))?;
        self.bvc.check().map_err(|(f, r)| (format!("bvc.{f}"), r))?;
        self.neighbourhood
            .check()
            .map_err(|(f, r)| (format!("neighbourhood.{f}"), r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shuffled_plan_order_is_a_seeded_permutation_per_episode() {
        let starts: Vec<[f64; 3]> = (0..6).map(|k| [k as f64, 0.5, 1.2]).collect();
        assert_eq!(
            CentralizedSettings::default().order(&starts),
            vec![0, 1, 2, 3, 4, 5]
        );
        let text = "[centralized]\norder = \"shuffled\"\norder_seed = 3\n";
        let settings = PlannerSettings::from_toml_str(text, "order.toml")
            .unwrap()
            .centralized;
        assert_eq!(settings.order, PlanOrder::Shuffled);
        let order = settings.order(&starts);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(
            settings.order(&starts),
            order,
            "the same episode, the same order"
        );
        // Other seeds and other episodes draw other orders (of 720).
        let other_seeds: Vec<_> = (4..8)
            .map(|s| {
                CentralizedSettings {
                    order_seed: s,
                    ..settings
                }
                .order(&starts)
            })
            .collect();
        assert!(other_seeds.iter().any(|o| *o != order), "{other_seeds:?}");
        let moved: Vec<[f64; 3]> = starts.iter().map(|p| [p[0], p[1] + 0.1, p[2]]).collect();
        assert_ne!(settings.order(&moved), order);
        let bad = PlannerSettings::from_toml_str("[centralized]\norder = \"random\"\n", "o.toml");
        assert!(bad.unwrap_err().to_string().contains("o.toml"));
    }

    #[test]
    fn defaults_are_the_papers_and_round_trip() {
        let s = PlannerSettings::default();
        assert_eq!(s.mpc.horizon, 20);
        assert_eq!(s.mpc.max_solve_time_s, None);
        s.check().unwrap();
        let text = toml::to_string(&s).unwrap();
        let back = PlannerSettings::from_toml_str(&text, "round-trip").unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn a_partial_table_keeps_the_other_defaults_and_unknown_fields_are_named() {
        let s = PlannerSettings::from_toml_str(
            "[mpc]\nhorizon = 15\nmax_solve_time_s = 0.02\n[mpc.weights]\ngoal_terminal = 6.0\n[mpc.constraint_mode]\ntype = \"augmented-lagrangian\"\ninitial_penalty = 100.0\ngrowth = 10.0\nmax_outer_iterations = 5\ntolerance = 1e-4\n",
            "p.toml",
        )
        .unwrap();
        assert_eq!(s.mpc.horizon, 15);
        assert_eq!(s.mpc.weights.goal_terminal, 6.0);
        assert_eq!(s.mpc.weights.input, 0.1);
        assert_eq!(s.mpc.max_duration(), Some(Duration::from_millis(20)));
        let err = PlannerSettings::from_toml_str("[mpc]\nhorizn = 15\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("p.toml") && err.contains("horizn"), "{err}");
        let err = PlannerSettings::from_toml_str("[mpc]\nhorizon = 0\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("mpc.horizon"), "{err}");
        // The vehicle and the world are not part of the format.
        assert!(PlannerSettings::from_toml_str("[mpc]\nrobot_radius_m = 1.0\n", "p.toml").is_err());
    }
}
