//! One robot's NMPC controller: solver memory built once, warm start, wall-clock cap, fallback.

use std::cell::RefCell;
use std::time::{Duration, Instant};

use optimization_engine::constraints::{Constraint, Rectangle};
use optimization_engine::core::ExitStatus;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};
use swarmcast_core::model::{Control, State, Vehicle};
use swarmcast_core::world::Vec3;

use serde::{Deserialize, Serialize};

use crate::config::{ConstraintMode, MpcConfig};
use crate::cost::{self, ProblemData, Rollout};
use crate::newton::{projected_step_norm, spend, ProjectedGaussNewton};

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolveStatus {
    /// PANOC met its tolerance.
    Converged,
    /// Iteration cap reached with an iterate whose constraint violation is acceptable: applied.
    AcceptedUnconverged,
    /// The solver failed (see [`FailureReason`]): the fallback was applied.
    Failed(FailureReason),
}

/// Why a solve counts as failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailureReason {
    /// The wall-clock cap ran out.
    OutOfTime,
    /// Iteration cap reached and the iterate violates a collision constraint.
    Infeasible,
    /// Non-finite numbers or another solver error.
    Numerical,
    /// Made to fail on purpose (`MpcSettings::fault_injection`).
    Injected,
}

/// What the fallback applied after a failure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fallback {
    /// No fallback: the solution was applied.
    None,
    /// The last accepted plan, shifted by the steps elapsed since it was computed.
    ShiftedPlan,
    /// No usable plan left: level out and brake towards hover.
    Brake,
}

/// Outcome of one [`Nmpc::solve`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// How the solve ended.
    pub status: SolveStatus,
    /// The fallback used, if any.
    pub fallback: Fallback,
    /// PANOC iterations (of all runs).
    pub iterations: usize,
    /// PANOC runs: 1, or 3 when the vertical starts were tried, one per outer iteration in the
    /// ALM mode, plus those of the projected-gradient refinement; 0 for an injected fault.
    pub runs: usize,
    /// Accepted projected Gauss-Newton steps of the refinement.
    pub gauss_newton_steps: usize,
    /// Wall-clock time of the whole call (s).
    pub solve_time_s: f64,
    /// Cost of the returned iterate (NaN on a numerical failure).
    pub cost: f64,
    /// Largest collision-constraint violation of the iterate (normalised; ≤ 0 when all hold).
    pub max_violation: f64,
}

impl SolveReport {
    /// True when the fallback had to be applied.
    pub fn failed(&self) -> bool {
        matches!(self.status, SolveStatus::Failed(_))
    }
}

/// Cost or gradient evaluations the refinement may spend per iteration of
/// `MpcSettings::max_refine_iterations`.
const REFINE_EVALUATIONS_PER_ITERATION: usize = 4;
/// A plan and its neighbours within this height of the start (m) count as level.
const LEVEL_M: f64 = 0.01;
/// Vertical starts are tried when another robot comes within this many combined radii.
const VERTICAL_START_REACH: f64 = 2.0;

/// One robot's NMPC: PANOC over the 3N inputs with box constraints, cost and gradient from
/// [`crate::cost`]. Every buffer is allocated in [`Nmpc::new`]; a solve allocates nothing as long as
/// the number of neighbours does not exceed what the buffers have held before.
pub struct Nmpc {
    cfg: MpcConfig,
    cache: PANOCCache,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Decision variables: warm start on entry, solution on exit.
    u: Vec<f64>,
    /// Gradient of the cost at `u` (the projected-gradient test).
    gradient: Vec<f64>,
    /// A converged `u` kept while PANOC runs on from it.
    refined: Vec<f64>,
    /// The configuration with the slack weights times `refine_penalty_scale` (refinement).
    softened: MpcConfig,
    /// Buffers of the refinement's projected Gauss-Newton steps.
    newton: ProjectedGaussNewton,
    /// The warm start and the best solution so far of a multi-start solve.
    warm: Vec<f64>,
    best: Vec<f64>,
    /// PANOC runs of the current solve.
    runs: usize,
    /// Accepted Gauss-Newton steps of the current solve.
    newton_steps: usize,
    /// The last accepted input sequence and how many steps ago it was computed.
    accepted: Vec<f64>,
    accepted_age: Option<usize>,
    data: ProblemData,
    rollout: RefCell<Rollout>,
    plan: Vec<Vec3>,
    control: Control,
    /// Constraint values g = 1 − d of the ALM mode (same layout as the multipliers).
    constraint_values: Vec<f64>,
    /// Draws of the fault injection, if on.
    faults: Option<(f64, swarmcast_core::rng::ChaCha8Rng)>,
}

impl Nmpc {
    /// Builds the controller and its solver memory. Reserves room for `max_robots` other robots
    /// and `max_obstacles` obstacles (more are accepted, at the cost of one reallocation).
    pub fn new(cfg: MpcConfig, max_robots: usize, max_obstacles: usize) -> Self {
        let n = cfg.settings.horizon;
        let nu = cfg.settings.n_vars();
        let max = cfg.model.max_control();
        let upper: Vec<f64> = (0..nu).map(|i| max[i % 3]).collect();
        let lower: Vec<f64> = upper.iter().map(|v| -v).collect();
        let data = ProblemData {
            x0: State::zeros(),
            goal: [0.0; 3],
            robots: Vec::with_capacity(max_robots * n),
            robot_axes: Vec::with_capacity(max_robots),
            obstacles: Vec::with_capacity(max_obstacles * n),
            obstacle_axes: Vec::with_capacity(max_obstacles),
            halfspaces: Vec::with_capacity(max_robots),
            alm_penalty: 0.0,
            multipliers: Vec::with_capacity(n * (max_robots + max_obstacles)),
        };
        Self {
            cache: PANOCCache::new(nu, cfg.settings.tolerance, cfg.settings.lbfgs_memory),
            lower,
            upper,
            u: vec![0.0; nu],
            gradient: vec![0.0; nu],
            refined: vec![0.0; nu],
            softened: cfg.softened(),
            newton: ProjectedGaussNewton::new(n),
            warm: vec![0.0; nu],
            best: vec![0.0; nu],
            runs: 0,
            newton_steps: 0,
            accepted: vec![0.0; nu],
            accepted_age: None,
            data,
            rollout: RefCell::new(Rollout::new(n)),
            plan: vec![[0.0; 3]; n],
            control: Control::zeros(),
            constraint_values: Vec::with_capacity(n * (max_robots + max_obstacles)),
            faults: cfg.settings.fault_injection.map(|f| {
                (
                    f.probability,
                    swarmcast_core::rng::stream(f.seed, "solver-faults", 0),
                )
            }),
            cfg,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &MpcConfig {
        &self.cfg
    }

    /// Sets the current state and the goal (m) for the next solve.
    pub fn set_state_and_goal(&mut self, x0: &State, goal: Vec3) {
        self.data.x0 = *x0;
        self.data.goal = goal;
    }

    /// Removes every robot and obstacle to avoid.
    pub fn clear_neighbours(&mut self) {
        self.data.robots.clear();
        self.data.robot_axes.clear();
        self.data.obstacles.clear();
        self.data.obstacle_axes.clear();
        self.data.halfspaces.clear();
    }

    /// Adds a half-space nᵀp ≤ b (n is normalised here; b in m) that every planned position must
    /// satisfy.
    pub fn add_halfspace(&mut self, normal: Vec3, offset: f64) {
        let norm = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
        assert!(norm > 0.0, "half-space normal must be non-zero");
        self.data.halfspaces.push((
            [normal[0] / norm, normal[1] / norm, normal[2] / norm],
            offset / norm,
        ));
    }

    /// Adds another robot's trajectory: exactly N positions for stages 1…N (m). Call after
    /// [`Nmpc::set_state_and_goal`]: the closing-speed margin uses the state.
    pub fn add_robot(&mut self, trajectory: impl IntoIterator<Item = Vec3>) {
        self.add_robot_of_radius(trajectory, self.cfg.robot_radius_m);
    }

    /// [`Nmpc::add_robot`] for a robot of radius `radius_m` (m) instead of the own: the two
    /// radii and the margin are kept between the centres.
    pub fn add_robot_of_radius(
        &mut self,
        trajectory: impl IntoIterator<Item = Vec3>,
        radius_m: f64,
    ) {
        let before = self.data.robots.len();
        self.data.robots.extend(trajectory);
        assert_eq!(
            self.data.robots.len() - before,
            self.cfg.settings.horizon,
            "one position per stage"
        );
        let axis = self.robot_axis(&self.data.robots[before..], radius_m);
        self.data.robot_axes.push(axis);
    }

    /// r + r_j + margin, plus the closing-speed margin for a neighbour of radius r_j with these
    /// predicted positions:
    /// the closing speed between the own current velocity and the neighbour's predicted one over
    /// its first two stages, along the line between the two at stage 1 (own position extrapolated).
    fn robot_axis(&self, trajectory: &[Vec3], radius_m: f64) -> f64 {
        let base = self.cfg.robot_radius_m + radius_m + self.cfg.settings.safety_margin_m;
        let tau = self.cfg.settings.closing_speed_margin_s;
        if tau == 0.0 || trajectory.len() < 2 {
            return base;
        }
        let dt = self.cfg.model.dt_s();
        let x = &self.data.x0;
        let mut along = [0.0; 3];
        let mut relative_velocity = [0.0; 3];
        for i in 0..3 {
            along[i] = trajectory[0][i] - (x[i] + x[i + 3] * dt);
            relative_velocity[i] = (trajectory[1][i] - trajectory[0][i]) / dt - x[i + 3];
        }
        let distance = along.iter().map(|a| a * a).sum::<f64>().sqrt();
        if distance <= 1e-9 {
            return base;
        }
        let closing = -along
            .iter()
            .zip(&relative_velocity)
            .map(|(a, v)| a * v)
            .sum::<f64>()
            / distance;
        base + tau * closing.max(0.0)
    }

    /// Adds an obstacle with semi-axes (a, b, c) (m) and its predicted centres for stages 1…N (m).
    pub fn add_obstacle(&mut self, semi_axes: Vec3, trajectory: impl IntoIterator<Item = Vec3>) {
        let before = self.data.obstacles.len();
        self.data.obstacles.extend(trajectory);
        assert_eq!(
            self.data.obstacles.len() - before,
            self.cfg.settings.horizon,
            "one position per stage"
        );
        let grow = self.cfg.robot_radius_m
            + self.cfg.settings.safety_margin_m
            + self.cfg.settings.obstacle_margin_m;
        self.data.obstacle_axes.push([
            semi_axes[0] + grow,
            semi_axes[1] + grow,
            semi_axes[2] + grow,
        ]);
    }

    /// The problem data of the next solve (read-only).
    pub fn data(&self) -> &ProblemData {
        &self.data
    }

    /// The control to apply after the last solve.
    pub fn control(&self) -> Control {
        self.control
    }

    /// Planned positions of stages 1…N after the last solve (m).
    pub fn plan(&self) -> &[Vec3] {
        &self.plan
    }

    /// The input sequence after the last solve (3N values).
    pub fn inputs(&self) -> &[f64] {
        &self.u
    }

    /// Sets the initial guess of the next solve (3N inputs), replacing the shifted warm start.
    pub fn set_initial_guess(&mut self, inputs: &[f64]) {
        self.u.copy_from_slice(inputs);
        self.accepted_age = None;
    }

    /// Takes over `other`'s problem as it stands before its next solve: state, goal, neighbours,
    /// obstacles, cell, warm start and the plan it shifts. A reference solver with other
    /// settings then solves exactly the problem `other` is about to solve (allocates).
    pub fn copy_problem_from(&mut self, other: &Nmpc) {
        self.data = other.data.clone();
        self.u.copy_from_slice(&other.u);
        self.accepted.copy_from_slice(&other.accepted);
        self.accepted_age = other.accepted_age;
    }

    /// Forgets the warm start and the fallback plan (e.g. on a new episode).
    pub fn reset(&mut self) {
        self.u.iter_mut().for_each(|v| *v = 0.0);
        self.accepted_age = None;
    }

    /// Solves with the current state, goal and neighbours; afterwards [`Nmpc::control`] and
    /// [`Nmpc::plan`] hold the result (or the fallback's).
    pub fn solve(&mut self) -> SolveReport {
        let start = Instant::now();
        let n = self.cfg.settings.horizon;
        // Warm start: the last accepted plan shifted by the steps since, last stage repeated.
        if let Some(age) = self.accepted_age.as_mut() {
            *age += 1;
            let age = *age;
            for k in 0..n {
                let src = (k + age).min(n - 1);
                for i in 0..3 {
                    self.u[3 * k + i] = self.accepted[3 * src + i];
                }
            }
        }
        self.runs = 0;
        self.newton_steps = 0;
        let injected = match &mut self.faults {
            Some((p, rng)) => rand::Rng::gen_bool(rng, p.clamp(0.0, 1.0)),
            None => false,
        };
        let outcome = match self.cfg.settings.constraint_mode {
            _ if injected => Err(SolverError::Cost("injected fault")),
            ConstraintMode::SlackPenalty => {
                self.data.alm_penalty = 0.0;
                let outcome = if self.cfg.settings.vertical_starts && !self.data.robots.is_empty() {
                    self.run_vertical_starts(start)
                } else {
                    self.run_panoc(self.cfg.settings.max_duration())
                };
                outcome.map(|result| self.refine(start, result))
            }
            ConstraintMode::AugmentedLagrangian { .. } => self.run_alm(start),
        };
        let mut violation = f64::NAN;
        let (status, iterations, cost_value) = match outcome {
            Ok((exit, iterations, cost_value)) => {
                violation = {
                    let mut rollout = self.rollout.borrow_mut();
                    cost::max_collision_violation(&self.cfg, &self.data, &self.u, &mut rollout)
                };
                let status = match exit {
                    ExitStatus::Converged => SolveStatus::Converged,
                    ExitStatus::NotConvergedOutOfTime => {
                        SolveStatus::Failed(FailureReason::OutOfTime)
                    }
                    ExitStatus::NotConvergedIterations
                        if violation <= self.cfg.settings.accept_violation =>
                    {
                        SolveStatus::AcceptedUnconverged
                    }
                    ExitStatus::NotConvergedIterations => {
                        SolveStatus::Failed(FailureReason::Infeasible)
                    }
                };
                (status, iterations, cost_value)
            }
            Err(_) if injected => (SolveStatus::Failed(FailureReason::Injected), 0, f64::NAN),
            Err(_) => (SolveStatus::Failed(FailureReason::Numerical), 0, f64::NAN),
        };
        let fallback = if matches!(status, SolveStatus::Failed(_)) {
            self.apply_fallback()
        } else {
            self.accepted.copy_from_slice(&self.u);
            self.accepted_age = Some(0);
            Fallback::None
        };
        self.control = Control::new(self.u[0], self.u[1], self.u[2]);
        self.fill_plan();
        // The fallback replaced the inputs: their violation is the one to report.
        let max_violation = if fallback == Fallback::None {
            violation
        } else {
            let mut rollout = self.rollout.borrow_mut();
            cost::max_collision_violation(&self.cfg, &self.data, &self.u, &mut rollout)
        };
        SolveReport {
            status,
            fallback,
            iterations,
            runs: self.runs,
            gauss_newton_steps: self.newton_steps,
            solve_time_s: start.elapsed().as_secs_f64(),
            cost: cost_value,
            max_violation,
        }
    }

    /// Augmented-Lagrangian outer loop around PANOC for hard collision constraints.
    fn run_alm(&mut self, start: Instant) -> Result<(ExitStatus, usize, f64), SolverError> {
        let ConstraintMode::AugmentedLagrangian {
            initial_penalty,
            growth,
            max_outer_iterations,
            tolerance,
        } = self.cfg.settings.constraint_mode
        else {
            unreachable!("called in ALM mode only")
        };
        let n = self.cfg.settings.horizon;
        let size = n * (self.data.n_robots(n) + self.data.n_obstacles());
        self.data.multipliers.clear();
        self.data.multipliers.resize(size, 0.0);
        self.constraint_values.clear();
        self.constraint_values.resize(size, 0.0);
        let mut rho = initial_penalty;
        let mut previous = f64::INFINITY;
        let mut iterations = 0;
        let mut last = (ExitStatus::NotConvergedIterations, 0.0);
        for _ in 0..max_outer_iterations.max(1) {
            let left = self
                .cfg
                .settings
                .max_duration()
                .map(|cap| cap.saturating_sub(start.elapsed()));
            self.data.alm_penalty = rho;
            let (exit, its, value) = self.run_panoc(left)?;
            iterations += its;
            last = (exit, value);
            if exit == ExitStatus::NotConvergedOutOfTime {
                break;
            }
            {
                let mut rollout = self.rollout.borrow_mut();
                cost::collision_constraints(
                    &self.cfg,
                    &self.data,
                    &self.u,
                    &mut rollout,
                    &mut self.constraint_values,
                );
            }
            let violation = self.constraint_values.iter().cloned().fold(0.0, f64::max);
            if violation <= tolerance {
                last.0 = ExitStatus::Converged;
                break;
            }
            for (mu, g) in self
                .data
                .multipliers
                .iter_mut()
                .zip(&self.constraint_values)
            {
                *mu = (*mu + rho * g).max(0.0);
            }
            if violation > 0.25 * previous {
                rho *= growth;
            }
            previous = violation;
            last.0 = ExitStatus::NotConvergedIterations;
        }
        self.data.alm_penalty = 0.0;
        Ok((last.0, iterations, last.1))
    }

    /// One PANOC solve from the current `u`, within `budget` if given (iteration cap only otherwise).
    fn run_panoc(
        &mut self,
        budget: Option<Duration>,
    ) -> Result<(ExitStatus, usize, f64), SolverError> {
        if !self.data.x0.iter().all(|v| v.is_finite()) {
            return Err(SolverError::NotFiniteComputation(
                "initial state is not finite",
            ));
        }
        self.panoc_with(
            false,
            budget,
            self.cfg.settings.tolerance,
            self.cfg.settings.max_iterations,
            None,
        )
    }

    /// Runs on from a `u` that met PANOC's tolerance (or its iteration cap) while its projected gradient is above
    /// `gradient_tolerance`: first up to `gauss_newton_steps` projected Gauss-Newton steps
    /// ([`crate::newton`]), which cross the stiff penalties' valleys that PANOC crawls along;
    /// then, if the test still fails, rounds of PANOC: each round, a PANOC run of the softened
    /// problem (slack weights times `refine_penalty_scale`, half the iterations left) and then one
    /// of the problem itself with the tolerance tightened by the ratio of the two, kept only if it
    /// lowers the cost; at most `max_refine_iterations` more PANOC iterations and four times as
    /// many cost or gradient evaluations in all (beyond `result`'s, the Gauss-Newton steps'
    /// included), within the wall-clock cap counted from `start`. A
    /// run stopped by the evaluation budget leaves its iterate, projected on the input box, if
    /// that is better. A converged result stays converged; one stopped by PANOC's iteration cap
    /// is refined the same way and counts as converged if it then passes the test; a result
    /// stopped by the wall-clock cap is returned as it is.
    ///
    /// Why: PANOC stops on the γ-scaled residual ‖u − Π(u − γ∇J)‖ with γ ≈ 1/L, and where a
    /// slack penalty (w = 10⁴) is active — a plan riding its velocity bound or touching a
    /// collision margin — L is so large that it stops after a few iterations with a projected
    /// gradient of order 1, up to tens of percent above the optimum of the same basin.
    fn refine(
        &mut self,
        start: Instant,
        result: (ExitStatus, usize, f64),
    ) -> (ExitStatus, usize, f64) {
        let (exit, mut iterations, mut value) = result;
        let refinable = matches!(
            exit,
            ExitStatus::Converged | ExitStatus::NotConvergedIterations
        );
        if !refinable || self.cfg.settings.gradient_tolerance == 0.0 {
            return result;
        }
        // An iterate at the iteration cap is refined too: where the stiff penalties held PANOC
        // back, the Gauss-Newton steps often finish it, and it then counts as converged.
        let mut passed = false;
        let mut tolerance = self.cfg.settings.tolerance;
        let cap = iterations + self.cfg.settings.max_refine_iterations;
        // A stiff problem's line search backtracks about ten times per iteration: the budget
        // in evaluations is what bounds the time.
        let evaluations = std::cell::Cell::new(
            REFINE_EVALUATIONS_PER_ITERATION * self.cfg.settings.max_refine_iterations,
        );
        // The projected gradient at `u` where the Gauss-Newton run has already evaluated it.
        let mut known_gradient = None;
        if self.cfg.settings.gauss_newton_steps > 0 {
            let newton = self.newton.run(
                &self.cfg,
                &self.data,
                &mut self.rollout.borrow_mut(),
                &mut self.u,
                (&self.lower, &self.upper),
                self.cfg.settings.gradient_tolerance,
                self.cfg.settings.gauss_newton_steps,
                &evaluations,
                self.cfg.settings.max_duration().map(|cap| start + cap),
            );
            self.newton_steps = newton.steps;
            if newton.cost.is_finite() && newton.cost <= value {
                value = newton.cost;
            }
            if newton
                .projected_gradient
                .is_some_and(|g| g <= self.cfg.settings.gradient_tolerance)
            {
                return (ExitStatus::Converged, iterations, value);
            }
            known_gradient = newton.projected_gradient;
        }
        loop {
            let gradient = match known_gradient.take() {
                Some(g) => g,
                None => self.projected_gradient_norm(),
            };
            // Tightening stops where f64 does (a residual of 1e-12 on inputs of order 1).
            if gradient <= self.cfg.settings.gradient_tolerance {
                passed = true;
                break;
            }
            if tolerance < 1e-9 || iterations >= cap {
                break;
            }
            let left = match self
                .cfg
                .settings
                .max_duration()
                .map(|cap| cap.checked_sub(start.elapsed()))
            {
                Some(None) => break,
                Some(Some(left)) => Some(left),
                None => None,
            };
            tolerance *= (self.cfg.settings.gradient_tolerance / gradient).min(0.5);
            self.refined.copy_from_slice(&self.u);
            // The softened problem's valley is crossed in long steps; the stiff penalties then
            // only correct its small violations.
            if self.cfg.settings.refine_penalty_scale < 1.0 && iterations + 10 < cap {
                let half = (cap - iterations) / 2;
                match self.panoc_with(
                    true,
                    left,
                    self.cfg.settings.tolerance,
                    half,
                    Some(&evaluations),
                ) {
                    Ok((_, its, _)) => iterations += its,
                    Err(_) => {
                        self.u.copy_from_slice(&self.refined);
                        // Nothing left for the run below: it would only re-evaluate `refined`.
                        if evaluations.get() == 0 {
                            break;
                        }
                    }
                }
            }
            match self.panoc_with(false, left, tolerance, cap - iterations, Some(&evaluations)) {
                Ok((more, its, lower)) if lower <= value => {
                    iterations += its;
                    value = lower;
                    if more != ExitStatus::Converged {
                        break;
                    }
                }
                Ok((_, its, _)) => {
                    iterations += its;
                    self.u.copy_from_slice(&self.refined);
                    break;
                }
                Err(_) => {
                    // Out of evaluations mid-run: the iterate, projected on the input box, is
                    // kept if it is better.
                    let projected =
                        Rectangle::new(Some(&self.lower), Some(&self.upper)).project(&mut self.u);
                    let reached = {
                        let mut rollout = self.rollout.borrow_mut();
                        cost::cost(&self.cfg, &self.data, &self.u, &mut rollout)
                    };
                    if projected.is_ok() && reached.is_finite() && reached < value {
                        value = reached;
                    } else {
                        self.u.copy_from_slice(&self.refined);
                    }
                    break;
                }
            }
        }
        let status = if passed { ExitStatus::Converged } else { exit };
        (status, iterations, value)
    }

    /// ‖u − Π(u − ∇J(u))‖₂ of the current inputs (after a solve: its solution, or the fallback's):
    /// the projected gradient with unit step, zero at a stationary point of the cost J on the
    /// input box; the quantity of `MpcSettings::gradient_tolerance`.
    pub fn projected_gradient_norm(&mut self) -> f64 {
        let mut rollout = self.rollout.borrow_mut();
        cost::cost_and_gradient(
            &self.cfg,
            &self.data,
            &self.u,
            &mut self.gradient,
            &mut rollout,
        );
        projected_step_norm(&self.u, &self.gradient, &self.lower, &self.upper)
    }

    /// One PANOC run from the current `u` with this tolerance and iteration cap, of the problem
    /// or, with `softened`, of the problem with softened slack penalties (the cost it reports is
    /// then of that problem); with `evaluations`, it fails once that many cost or gradient
    /// evaluations are spent.
    fn panoc_with(
        &mut self,
        softened: bool,
        budget: Option<Duration>,
        tolerance: f64,
        max_iterations: usize,
        evaluations: Option<&std::cell::Cell<usize>>,
    ) -> Result<(ExitStatus, usize, f64), SolverError> {
        self.runs += 1;
        let cfg = if softened { &self.softened } else { &self.cfg };
        let data = &self.data;
        let rollout = &self.rollout;
        let bounds = Rectangle::new(Some(&self.lower), Some(&self.upper));
        let spend = || match evaluations {
            Some(left) if !spend(left) => Err(SolverError::Cost("evaluation budget spent")),
            _ => Ok(()),
        };
        let f = |u: &[f64], c: &mut f64| {
            spend()?;
            *c = cost::cost(cfg, data, u, &mut rollout.borrow_mut());
            Ok(())
        };
        let df = |u: &[f64], g: &mut [f64]| {
            spend()?;
            cost::cost_and_gradient_after_cost(cfg, data, u, g, &mut rollout.borrow_mut());
            Ok(())
        };
        // An evaluation of an earlier run may have been of another problem (softened, other
        // multipliers): only this run's own cost evaluations are reused.
        rollout.borrow_mut().forget();
        let problem = Problem::new(&bounds, df, f);
        let optimizer = PANOCOptimizer::new(problem, &mut self.cache)
            .with_tolerance(tolerance)
            .with_max_iter(max_iterations.max(1));
        let status = match budget {
            Some(budget) => optimizer
                .with_max_duration(budget.max(Duration::from_nanos(1)))
                .solve(&mut self.u)?,
            None => {
                let mut optimizer = optimizer;
                optimizer.solve(&mut self.u)?
            }
        };
        if !status.cost_value().is_finite() {
            return Err(SolverError::NotFiniteComputation("cost is not finite"));
        }
        Ok((
            status.exit_status(),
            status.iterations(),
            status.cost_value(),
        ))
    }

    /// PANOC from the warm start, then from the warm start with half the vertical input range
    /// added (climbing), then subtracted (descending); `u` ends as the lowest-cost result. The
    /// iterations are summed; a wall-clock cap covers all three.
    fn run_vertical_starts(
        &mut self,
        start: Instant,
    ) -> Result<(ExitStatus, usize, f64), SolverError> {
        self.warm.copy_from_slice(&self.u);
        let mut best = self.run_panoc(self.cfg.settings.max_duration());
        let mut iterations = best.as_ref().map_or(0, |b| b.1);
        // Only a plan that stays level near another robot can be stuck in the plane: once the
        // problem is not symmetric in z, its gradient leads out of the plane by itself.
        let (level, nearest) = {
            let mut rollout = self.rollout.borrow_mut();
            cost::level_and_nearest(&self.cfg, &self.data, &self.u, &mut rollout, LEVEL_M)
        };
        if !level || nearest > VERTICAL_START_REACH {
            return best;
        }
        self.best.copy_from_slice(&self.u);
        let push = 0.5 * self.upper[2];
        for sign in [1.0, -1.0] {
            let budget = match self.cfg.settings.max_duration() {
                Some(cap) => match cap.checked_sub(start.elapsed()) {
                    Some(left) if !left.is_zero() => Some(left),
                    _ => break,
                },
                None => None,
            };
            for (k, (u, w)) in self.u.iter_mut().zip(&self.warm).enumerate() {
                *u = if k % 3 == 2 {
                    (w + sign * push).clamp(self.lower[k], self.upper[k])
                } else {
                    *w
                };
            }
            let outcome = self.run_panoc(budget);
            if let Ok((_, its, _)) = &outcome {
                iterations += its;
            }
            let better = match (&outcome, &best) {
                (Ok(o), Ok(b)) => o.2 < b.2,
                (Ok(_), Err(_)) => true,
                _ => false,
            };
            if better {
                best = outcome;
                self.best.copy_from_slice(&self.u);
            }
        }
        self.u.copy_from_slice(&self.best);
        best.map(|(exit, _, cost)| (exit, iterations, cost))
    }

    /// Replaces `u` by the fallback sequence and says which one it was.
    fn apply_fallback(&mut self) -> Fallback {
        let n = self.cfg.settings.horizon;
        match self.accepted_age {
            Some(age) if age < n => {
                for k in 0..n {
                    let src = k + age;
                    for i in 0..3 {
                        self.u[3 * k + i] = if src < n {
                            self.accepted[3 * src + i]
                        } else {
                            0.0
                        };
                    }
                }
                Fallback::ShiftedPlan
            }
            _ => {
                let brake = self.brake_control();
                for k in 0..n {
                    for i in 0..3 {
                        self.u[3 * k + i] = brake[i];
                    }
                }
                Fallback::Brake
            }
        }
    }

    /// The vehicle's braking input from the current state.
    fn brake_control(&self) -> Control {
        self.cfg.model.brake_control(&self.data.x0)
    }

    fn fill_plan(&mut self) {
        let mut x = self.data.x0;
        for k in 0..self.cfg.settings.horizon {
            x = self.cfg.model.step(
                &x,
                &Control::new(self.u[3 * k], self.u[3 * k + 1], self.u[3 * k + 2]),
            );
            self.plan[k] = [x[0], x[1], x[2]];
        }
    }
}
