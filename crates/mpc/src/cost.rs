//! The NMPC cost by single shooting: a forward rollout of the vehicle model over the 3N inputs and
//! an adjoint (backward) pass for the exact gradient.
//!
//! J(u) = Σ_{k=0}^{N−1} w_u ‖u_k / u_max‖²
//!      + Σ_{k=1}^{N} [ w_c^k Σ_j σ_j(d_jk)² + w_s Σ_j max(0, 1 − d_jk)² ]      (robots and obstacles)
//!      + Σ_{k=1}^{N} [ w_v ‖max(0, |v_k| − v_max)‖² + w_p ‖dist(p_k, workspace)‖² ]
//!      + w_g ‖p_g − p_N‖² / max(‖p_g − p_0‖², 1)
//!
//! with d_jk the normalised (ellipsoidal) distance of stage k to neighbour j's stage k: d = 1 is
//! contact at 2r (robots) or on the obstacle ellipsoid enlarged by r. The squared hinge
//! max(0, 1 − d)² is exactly the quadratic slack cost of the paper's soft constraint
//! d ≥ 1 − s, s ≥ 0, minimised over s (one slack per constraint).

use nalgebra::{SMatrix, Vector3};
use swarmcast_core::model::{
    Control, ControlJacobian, State, StateJacobian, StepKept, Vehicle, VehicleModel, NX,
};
use swarmcast_core::world::Vec3;

use crate::config::{MpcConfig, Sigmoid};

/// The parameters of one solve: initial state, goal and the trajectories to avoid.
#[derive(Clone, Debug, Default)]
pub struct ProblemData {
    /// Current state x_0.
    pub x0: State,
    /// Goal position (m).
    pub goal: Vec3,
    /// Other robots' positions, `horizon` per robot, stage k at index `j·N + k − 1` (m).
    pub robots: Vec<Vec3>,
    /// Each other robot's combined radius in its collision constraint, 2r + margin (+ the
    /// closing-speed margin) (m); where absent, 2r + margin.
    pub robot_axes: Vec<f64>,
    /// Obstacles' predicted centres, same layout (m).
    pub obstacles: Vec<Vec3>,
    /// Obstacles' combined semi-axes (a + r + margin, …) (m), one per obstacle.
    pub obstacle_axes: Vec<Vec3>,
    /// Half-spaces nᵀp ≤ b (n unit, b in m) every planned position must satisfy (the buffered
    /// Voronoi cell), penalised by `Weights::cell_slack`·max(0, nᵀp − b)².
    pub halfspaces: Vec<(Vec3, f64)>,
    /// Augmented-Lagrangian mode when > 0: the collision constraints 1 − d ≤ 0 get the term
    /// (ρ/2)·max(0, 1 − d + μ/ρ)² with this ρ instead of the slack penalty w_s·max(0, 1 − d)².
    pub alm_penalty: f64,
    /// Multipliers μ ≥ 0 of the ALM mode, one per (stage, pair): index (k − 1)·P + j, with the P
    /// pairs ordered robots first, then obstacles.
    pub multipliers: Vec<f64>,
}

impl ProblemData {
    /// The combined radius of robot `j`'s collision constraint (m).
    pub fn robot_axis(&self, cfg: &MpcConfig, j: usize) -> f64 {
        self.robot_axes
            .get(j)
            .copied()
            .unwrap_or(2.0 * cfg.robot_radius_m + cfg.settings.safety_margin_m)
    }

    /// The combined radius of robot `j`'s collision constraint at stage `k` (1…N), grown by
    /// `MpcSettings::margin_growth_mps` per second of look-ahead (m).
    #[inline]
    pub fn robot_axis_at(&self, cfg: &MpcConfig, j: usize, k: usize) -> f64 {
        self.robot_axis(cfg, j) + cfg.settings.margin_growth_mps * k as f64 * cfg.model.dt_s()
    }

    /// Number of other robots.
    pub fn n_robots(&self, horizon: usize) -> usize {
        self.robots.len() / horizon
    }
    /// Number of obstacles.
    pub fn n_obstacles(&self) -> usize {
        self.obstacle_axes.len()
    }
}

/// Buffers for the rollout (allocated once per controller).
#[derive(Clone, Debug)]
pub struct Rollout {
    /// States x_0…x_N.
    pub states: Vec<State>,
    /// What each step k kept for its adjoint ([`Vehicle::step_keeping`]).
    kept: Vec<StepKept>,
    /// The steps' Jacobians, for the Gauss-Newton step after a [`linearise`].
    a: Vec<StateJacobian>,
    b: Vec<ControlJacobian>,
    last: LastCost,
    metric: ObstacleMetric,
}

/// What every stage's obstacle terms divide by, worked out once per cost evaluation instead of
/// once per stage: each obstacle's 1/s² per axis (the same divisions, so the same bits).
#[derive(Clone, Debug, Default)]
struct ObstacleMetric {
    /// [`inverse_squares`] of each obstacle's combined semi-axes.
    obstacle_inverse_squares: Vec<Vec3>,
}

impl ObstacleMetric {
    /// Recomputes it for `data` (every cost evaluation: the data may change between them).
    fn update(&mut self, data: &ProblemData) {
        self.obstacle_inverse_squares.clear();
        self.obstacle_inverse_squares
            .extend(data.obstacle_axes.iter().map(inverse_squares));
    }
}

/// What the last [`cost`] evaluation found at each stage: PANOC evaluates the cost and then the
/// gradient at each trial point, and [`cost_and_gradient_after_cost`] reuses these instead of
/// evaluating every stage cost a second time.
#[derive(Clone, Debug)]
struct LastCost {
    /// Whether the fields hold an evaluation that may be reused ([`Rollout::forget`] clears it).
    valid: bool,
    /// The input it was evaluated at.
    u: Vec<f64>,
    /// States x_0…x_N of that rollout.
    states: Vec<State>,
    /// ℓ_k(x_k) and ∇ℓ_k(x_k) of stages 1…N.
    stage_cost: Vec<f64>,
    stage_gradient: Vec<State>,
    /// What each step k kept for its Jacobians ([`Vehicle::step_keeping`]).
    kept: Vec<StepKept>,
}

impl Rollout {
    /// Buffers for horizon N.
    pub fn new(horizon: usize) -> Self {
        Self {
            states: vec![State::zeros(); horizon + 1],
            kept: vec![StepKept::default(); horizon],
            a: vec![StateJacobian::zeros(); horizon],
            b: vec![ControlJacobian::zeros(); horizon],
            last: LastCost {
                valid: false,
                u: vec![0.0; 3 * horizon],
                states: vec![State::zeros(); horizon + 1],
                stage_cost: vec![0.0; horizon],
                stage_gradient: vec![State::zeros(); horizon],
                kept: vec![StepKept::default(); horizon],
            },
            metric: ObstacleMetric::default(),
        }
    }

    /// Forgets the last cost evaluation, so that no gradient reuses it: call it whenever the
    /// problem (its data or settings) may have changed since.
    pub(crate) fn forget(&mut self) {
        self.last.valid = false;
    }
}

#[inline]
fn control_at(u: &[f64], k: usize) -> Control {
    Control::new(u[3 * k], u[3 * k + 1], u[3 * k + 2])
}

/// Pairs per chunk of the stage cost (more than most robots have neighbours and obstacles).
const PAIR_CHUNK: usize = 16;

/// One chunk of collision pairs: normalised distances, their gradients, and e^z of each
/// pair's z = λ(d − β) (z itself until the exponentials' loop).
#[derive(Default)]
struct PairChunk {
    d: [f64; PAIR_CHUNK],
    dd: [Vec3; PAIR_CHUNK],
    exp_z: [f64; PAIR_CHUNK],
}

/// Potential σ² plus slack penalty of one pair at normalised distance `d`, with `exp_z` =
/// e^{λ(d − β)} (∞ where the potential is negligible): its value, its derivative in d and its
/// Gauss-Newton curvature in d (2w·(∂r/∂d)² per squared term w·r²).
#[inline]
fn pair_cost(
    d: f64,
    exp_z: f64,
    potential: &Sigmoid,
    w_c: f64,
    constraint: ConstraintTerm,
) -> (f64, f64, f64) {
    let mut value = 0.0;
    let mut slope = 0.0;
    let mut curvature = 0.0;
    if exp_z < f64::INFINITY {
        let sigma = 1.0 / (1.0 + exp_z);
        let dsigma = -potential.lambda * sigma * (1.0 - sigma);
        value += w_c * sigma * sigma;
        slope += w_c * 2.0 * sigma * dsigma;
        curvature += 2.0 * w_c * dsigma * dsigma;
    }
    match constraint {
        ConstraintTerm::Slack(w_s) => {
            let h = 1.0 - d;
            if h > 0.0 {
                value += w_s * h * h;
                slope -= 2.0 * w_s * h;
                curvature += 2.0 * w_s;
            }
        }
        ConstraintTerm::Augmented { rho, mu } => {
            let h = 1.0 - d + mu / rho;
            if h > 0.0 {
                value += 0.5 * rho * h * h;
                slope -= rho * h;
                curvature += rho;
            }
        }
    }
    (value, slope, curvature)
}

/// How a collision constraint enters the cost.
#[derive(Clone, Copy)]
enum ConstraintTerm {
    /// Quadratic slack cost (the paper's soft constraint).
    Slack(f64),
    /// Augmented-Lagrangian term with penalty ρ and multiplier μ.
    Augmented { rho: f64, mu: f64 },
}

#[inline]
fn constraint_term(cfg: &MpcConfig, data: &ProblemData, index: usize) -> ConstraintTerm {
    if data.alm_penalty > 0.0 {
        ConstraintTerm::Augmented {
            rho: data.alm_penalty,
            mu: data.multipliers[index],
        }
    } else {
        ConstraintTerm::Slack(cfg.settings.weights.collision_slack)
    }
}

/// Normalised distance d = ‖(p − q) ⊘ s‖ to an ellipsoid whose semi-axes have the inverse
/// squares `inv_s2`, and ∂d/∂p.
#[inline]
fn scaled_distance(p: &Vec3, q: &Vec3, inv_s2: &Vec3) -> (f64, Vec3) {
    let delta = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    let d2 = delta[0] * delta[0] * inv_s2[0]
        + delta[1] * delta[1] * inv_s2[1]
        + delta[2] * delta[2] * inv_s2[2];
    let d = d2.sqrt().max(1e-9);
    // One division for the three entries of the gradient (divisions are the slow part here).
    let per_d = 1.0 / d;
    (
        d,
        [
            delta[0] * inv_s2[0] * per_d,
            delta[1] * inv_s2[1] * per_d,
            delta[2] * inv_s2[2] * per_d,
        ],
    )
}

/// [`scaled_distance`] to a sphere of radius `s`: d = ‖p − q‖ / s and ∂d/∂p = (p − q) / (s² d).
#[inline]
fn sphere_distance(p: &Vec3, q: &Vec3, s: f64) -> (f64, Vec3) {
    let delta = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    let per_s = 1.0 / s;
    let norm = (delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2]).sqrt();
    let d = (norm * per_s).max(1e-9);
    let scale = per_s * per_s / d;
    (d, [delta[0] * scale, delta[1] * scale, delta[2] * scale])
}

/// Calls the generic `$f::<V>` with the concrete vehicle of `$model`, so that the hot loops are
/// compiled once per vehicle with its step inlined (no dispatch per stage).
macro_rules! with_vehicle {
    ($model:expr, $f:ident($($arg:expr),*)) => {
        match &$model {
            VehicleModel::Bebop2(v) => $f(v, $($arg),*),
            VehicleModel::PointMass(v) => $f(v, $($arg),*),
        }
    };
}

/// Gauss-Newton curvature of a stage cost over the stage's position and velocity (rows and
/// columns p_x, p_y, p_z, v_x, v_y, v_z): each squared term w·r(x)² adds 2w·∇r∇rᵀ. The stage
/// cost does not depend on the attitude states.
pub type StageCurvature = SMatrix<f64, 6, 6>;

/// The stage cost of state `x` at stage `k` (1…N), with its gradient added into `grad` and its
/// Gauss-Newton curvature into `curvature` if given; `vmax` are the velocity bounds (m/s).
#[allow(clippy::too_many_arguments)]
fn state_cost(
    cfg: &MpcConfig,
    data: &ProblemData,
    metric: &ObstacleMetric,
    k: usize,
    x: &State,
    vmax: &Vec3,
    mut grad: Option<&mut State>,
    mut curvature: Option<&mut StageCurvature>,
) -> f64 {
    let n = cfg.settings.horizon;
    let w = &cfg.settings.weights;
    let p = [x[0], x[1], x[2]];
    let mut cost = 0.0;
    let mut gp = [0.0; 3];
    let mut gv = [0.0; 3];
    let w_c = if k == n {
        w.collision_terminal
    } else {
        w.collision_stage
    };

    // Robot–robot terms: spheres of radius r, so the combined semi-axis is 2r (+ margins);
    // robot–obstacle terms: the ellipsoid enlarged by r (+ margin). In chunks of pairs whose
    // distances come first and exponentials next, so that the libm calls run back to back
    // instead of spilling every live value of the stage cost around each one.
    let n_robots = data.robots.len() / n;
    let pairs = n_robots + data.obstacle_axes.len();
    let potential = |pair: usize| match pair < n_robots {
        true => &cfg.settings.robot_potential,
        false => &cfg.settings.obstacle_potential,
    };
    let mut chunk = PairChunk::default();
    for first in (0..pairs).step_by(PAIR_CHUNK) {
        let m = (pairs - first).min(PAIR_CHUNK);
        for (i, pair) in (first..first + m).enumerate() {
            let (d, dd) = if pair < n_robots {
                let s = data.robot_axis_at(cfg, pair, k);
                sphere_distance(&p, &data.robots[pair * n + k - 1], s)
            } else {
                let o = pair - n_robots;
                let q = &data.obstacles[o * n + k - 1];
                scaled_distance(&p, q, &metric.obstacle_inverse_squares[o])
            };
            (chunk.d[i], chunk.dd[i]) = (d, dd);
            chunk.exp_z[i] = potential(pair).lambda * (d - potential(pair).beta);
        }
        for z in &mut chunk.exp_z[..m] {
            // Beyond z = 20 the potential σ² is below 5e-18, under the rounding of any cost
            // it adds to: no exponential (σ = 1/(1 + ∞) = 0 adds exactly nothing).
            *z = if *z < 20.0 { z.exp() } else { f64::INFINITY };
        }
        for (i, pair) in (first..first + m).enumerate() {
            let term = constraint_term(cfg, data, (k - 1) * pairs + pair);
            let (d, dd) = (chunk.d[i], chunk.dd[i]);
            let (c, slope, bend) = pair_cost(d, chunk.exp_z[i], potential(pair), w_c, term);
            cost += c;
            if slope != 0.0 {
                for axis in 0..3 {
                    gp[axis] += slope * dd[axis];
                }
            }
            if let Some(q) = curvature.as_deref_mut() {
                add_outer(q, 0, bend, &dd);
            }
        }
    }
    // Cell half-spaces (buffered Voronoi cell).
    for (normal, offset) in &data.halfspaces {
        let excess = normal[0] * p[0] + normal[1] * p[1] + normal[2] * p[2] - offset;
        if excess > 0.0 {
            cost += w.cell_slack * excess * excess;
            for i in 0..3 {
                gp[i] += 2.0 * w.cell_slack * excess * normal[i];
            }
            if let Some(q) = curvature.as_deref_mut() {
                add_outer(q, 0, 2.0 * w.cell_slack, normal);
            }
        }
    }
    // Velocity bounds.
    for i in 0..3 {
        let excess = x[3 + i].abs() - vmax[i];
        if excess > 0.0 {
            cost += w.velocity_slack * excess * excess;
            gv[i] += 2.0 * w.velocity_slack * excess * x[3 + i].signum();
            if let Some(q) = curvature.as_deref_mut() {
                q[(3 + i, 3 + i)] += 2.0 * w.velocity_slack;
            }
        }
    }
    // Workspace: the centre stays in the world shrunk by r.
    let r = cfg.robot_radius_m;
    for i in 0..3 {
        let below = cfg.world.min_m[i] + r - p[i];
        let above = p[i] - (cfg.world.max_m[i] - r);
        if below > 0.0 {
            cost += w.workspace_slack * below * below;
            gp[i] -= 2.0 * w.workspace_slack * below;
        } else if above > 0.0 {
            cost += w.workspace_slack * above * above;
            gp[i] += 2.0 * w.workspace_slack * above;
        }
        if below > 0.0 || above > 0.0 {
            if let Some(q) = curvature.as_deref_mut() {
                q[(i, i)] += 2.0 * w.workspace_slack;
            }
        }
    }
    // Terminal goal term, normalised by the squared start-to-goal distance (≥ 1 m²).
    if k == n {
        let g = &data.goal;
        let p0 = [data.x0[0], data.x0[1], data.x0[2]];
        let norm =
            ((g[0] - p0[0]).powi(2) + (g[1] - p0[1]).powi(2) + (g[2] - p0[2]).powi(2)).max(1.0);
        let scale = w.goal_terminal / norm;
        for i in 0..3 {
            let e = p[i] - g[i];
            cost += scale * e * e;
            gp[i] += 2.0 * scale * e;
            if let Some(q) = curvature.as_deref_mut() {
                q[(i, i)] += 2.0 * scale;
            }
        }
    }
    if let Some(g) = grad.as_mut() {
        for i in 0..3 {
            g[i] += gp[i];
            g[3 + i] += gv[i];
        }
    }
    cost
}

/// Adds `weight·v vᵀ` to the 3 × 3 block of `q` that starts at row and column `at`.
#[inline]
fn add_outer(q: &mut StageCurvature, at: usize, weight: f64, v: &Vec3) {
    if weight == 0.0 {
        return;
    }
    for r in 0..3 {
        for c in 0..3 {
            q[(at + r, at + c)] += weight * v[r] * v[c];
        }
    }
}

/// 1 / u_max² per input (the input cost is on u / u_max).
fn input_scale(model: &impl Vehicle) -> [f64; 3] {
    let m = model.max_control();
    [
        1.0 / (m[0] * m[0]),
        1.0 / (m[1] * m[1]),
        1.0 / (m[2] * m[2]),
    ]
}

/// The cost J(u).
pub fn cost(cfg: &MpcConfig, data: &ProblemData, u: &[f64], rollout: &mut Rollout) -> f64 {
    with_vehicle!(cfg.model, cost_with(cfg, data, u, rollout))
}

fn cost_with<V: Vehicle>(
    model: &V,
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
    rollout: &mut Rollout,
) -> f64 {
    let n = cfg.settings.horizon;
    let scale = input_scale(model);
    let vmax = model.max_velocity_mps();
    let mut total = 0.0;
    rollout.metric.update(data);
    rollout.states[0] = data.x0;
    let last = &mut rollout.last;
    last.states[0] = data.x0;
    for k in 0..n {
        let uk = control_at(u, k);
        for i in 0..3 {
            total += cfg.settings.weights.input * uk[i] * uk[i] * scale[i];
        }
        let x = model.step_keeping(&rollout.states[k], &uk, &mut last.kept[k]);
        rollout.states[k + 1] = x;
        last.states[k + 1] = x;
        // The stage gradient costs little beside the stage cost and spares the gradient that
        // follows at this point a second evaluation of it.
        let mut gx = State::zeros();
        let c = state_cost(
            cfg,
            data,
            &rollout.metric,
            k + 1,
            &x,
            &vmax,
            Some(&mut gx),
            None,
        );
        last.stage_cost[k] = c;
        last.stage_gradient[k] = gx;
        total += c;
    }
    last.u.copy_from_slice(u);
    last.valid = total.is_finite();
    total
}

/// The cost J(u) and its gradient ∇J(u) (written into `grad`) by the adjoint method:
/// λ_N = ∇ℓ_N(x_N); ∇_{u_k} J = ∇ℓ_u(u_k) + B_kᵀ λ_{k+1}; λ_k = ∇ℓ_k(x_k) + A_kᵀ λ_{k+1}.
pub fn cost_and_gradient(
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
    grad: &mut [f64],
    rollout: &mut Rollout,
) -> f64 {
    with_vehicle!(
        cfg.model,
        cost_and_gradient_with(cfg, data, u, grad, rollout, None)
    )
}

/// [`cost_and_gradient`], reusing the stage costs and gradients of the last [`cost`] evaluation
/// when it was at this same `u` and the rollout was not told to [`Rollout::forget`] it since.
/// The result is the same as [`cost_and_gradient`]'s, bit for bit.
pub(crate) fn cost_and_gradient_after_cost(
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
    grad: &mut [f64],
    rollout: &mut Rollout,
) -> f64 {
    if !(rollout.last.valid && rollout.last.u == u) {
        return cost_and_gradient(cfg, data, u, grad, rollout);
    }
    with_vehicle!(cfg.model, gradient_from_last_cost(cfg, u, grad, rollout))
}

/// The adjoint pass over the states, stage costs and stage gradients of the last cost
/// evaluation, summed in [`cost_and_gradient_with`]'s order.
fn gradient_from_last_cost<V: Vehicle>(
    model: &V,
    cfg: &MpcConfig,
    u: &[f64],
    grad: &mut [f64],
    rollout: &mut Rollout,
) -> f64 {
    let n = cfg.settings.horizon;
    let scale = input_scale(model);
    let mut total = 0.0;
    let last = &rollout.last;
    for k in 0..n {
        let uk = control_at(u, k);
        input_stage(cfg, &scale, &uk, &mut grad[3 * k..3 * k + 3], &mut total);
    }
    rollout.states.copy_from_slice(&last.states);
    let back = |k: usize, lambda: &State| {
        model.adjoint_kept(&last.states[k], &control_at(u, k), &last.kept[k], lambda)
    };
    adjoint_sweep(n, back, grad, total, |k, lambda| {
        *lambda += last.stage_gradient[k];
        last.stage_cost[k]
    })
}

/// The adjoint pass; with `buffers`, it also keeps each stage's gradient and Gauss-Newton
/// curvature there (without, the stage gradients go straight into λ).
fn cost_and_gradient_with<V: Vehicle>(
    model: &V,
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
    grad: &mut [f64],
    rollout: &mut Rollout,
    mut buffers: Option<&mut GaussNewtonBuffers>,
) -> f64 {
    let n = cfg.settings.horizon;
    let scale = input_scale(model);
    let vmax = model.max_velocity_mps();
    let mut total = 0.0;
    if let Some(b) = buffers.as_deref_mut() {
        for (curvature, s) in b.input_curvature.iter_mut().zip(scale) {
            *curvature = 2.0 * cfg.settings.weights.input * s;
        }
    }
    rollout.metric.update(data);
    rollout.states[0] = data.x0;
    for k in 0..n {
        let uk = control_at(u, k);
        input_stage(cfg, &scale, &uk, &mut grad[3 * k..3 * k + 3], &mut total);
        let x = rollout.states[k];
        rollout.states[k + 1] = model.step_keeping(&x, &uk, &mut rollout.kept[k]);
        if buffers.is_some() {
            (rollout.a[k], rollout.b[k]) = model.jacobians_kept(&x, &uk, &rollout.kept[k]);
        }
    }
    let (states, kept, metric) = (&rollout.states, &rollout.kept, &rollout.metric);
    let back = |k: usize, lambda: &State| {
        model.adjoint_kept(&states[k], &control_at(u, k), &kept[k], lambda)
    };
    adjoint_sweep(n, back, grad, total, |k, lambda| {
        // λ_{k+1} += ∇ℓ_{k+1}(x_{k+1})
        let x = states[k + 1];
        match buffers.as_deref_mut() {
            Some(b) => {
                let mut gx = State::zeros();
                let mut q = StageCurvature::zeros();
                let c = state_cost(
                    cfg,
                    data,
                    metric,
                    k + 1,
                    &x,
                    &vmax,
                    Some(&mut gx),
                    Some(&mut q),
                );
                *lambda += gx;
                b.stage_gradient[k] = gx;
                b.curvature[k].fill(0.0);
                b.curvature[k].fixed_view_mut::<6, 6>(0, 0).copy_from(&q);
                c
            }
            None => state_cost(cfg, data, metric, k + 1, &x, &vmax, Some(lambda), None),
        }
    })
}

/// Adds stage `k`'s input cost w·Σ sᵢuᵢ² into `total` term by term (the order every cost
/// evaluation sums in) and writes its gradient into `grad_k` (the stage's 3 entries).
#[inline]
fn input_stage(
    cfg: &MpcConfig,
    scale: &[f64; 3],
    uk: &Control,
    grad_k: &mut [f64],
    total: &mut f64,
) {
    let w = cfg.settings.weights.input;
    for i in 0..3 {
        *total += w * uk[i] * uk[i] * scale[i];
        grad_k[i] = 2.0 * w * uk[i] * scale[i];
    }
}

/// The backward sweep of the adjoint method over the `n` stages from the last: `stage(k, λ)`
/// adds ∇ℓ_{k+1}(x_{k+1}) into λ and returns ℓ_{k+1}, which is added to `total`;
/// `back(k, λ)` gives (B_kᵀλ, A_kᵀλ) ([`Vehicle::adjoint_kept`]); each stage's input gradient
/// gets B_kᵀλ, and λ ← A_kᵀλ. Returns the total.
#[inline]
fn adjoint_sweep(
    n: usize,
    back: impl Fn(usize, &State) -> (Control, State),
    grad: &mut [f64],
    mut total: f64,
    mut stage: impl FnMut(usize, &mut State) -> f64,
) -> f64 {
    let mut lambda = State::zeros();
    for k in (0..n).rev() {
        total += stage(k, &mut lambda);
        let (gu, next) = back(k, &lambda);
        for i in 0..3 {
            grad[3 * k + i] += gu[i];
        }
        lambda = next;
    }
    total
}

/// Buffers of [`linearise`] and [`gauss_newton_step`] for horizon N (allocated once per
/// controller).
#[derive(Clone, Debug)]
pub struct GaussNewtonBuffers {
    /// Q_k of stage k + 1's state (the [`StageCurvature`] in the position and velocity block).
    curvature: Vec<SMatrix<f64, NX, NX>>,
    /// ∇ℓ of stage k + 1's state.
    stage_gradient: Vec<State>,
    /// Exact second derivative of the input cost, per input (the same at every stage).
    input_curvature: Vector3<f64>,
    /// Feedback gains K_k and feed-forward steps d_k of the Riccati recursion.
    gains: Vec<SMatrix<f64, 3, NX>>,
    feedforward: Vec<Vector3<f64>>,
}

impl GaussNewtonBuffers {
    /// Buffers for horizon N.
    pub fn new(horizon: usize) -> Self {
        Self {
            curvature: vec![SMatrix::zeros(); horizon],
            stage_gradient: vec![State::zeros(); horizon],
            input_curvature: Vector3::zeros(),
            gains: vec![SMatrix::zeros(); horizon],
            feedforward: vec![Vector3::zeros(); horizon],
        }
    }
}

/// J(u) and its gradient (into `grad`, by the adjoint as [`cost_and_gradient`]), keeping in
/// `buffers` and `rollout` what [`gauss_newton_step`] needs at `u`: the model's Jacobians, the
/// stages' gradients and their Gauss-Newton curvatures.
pub fn linearise(
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
    grad: &mut [f64],
    buffers: &mut GaussNewtonBuffers,
    rollout: &mut Rollout,
) -> f64 {
    with_vehicle!(
        cfg.model,
        cost_and_gradient_with(cfg, data, u, grad, rollout, Some(buffers))
    )
}

/// The Gauss-Newton step at the `u` of the last [`linearise`] (into `step`, 3N): the minimiser
/// of ½δuᵀ(H + μI)δu + ∇Jᵀδu over the inputs not `held` (those stay 0), with H the Gauss-Newton
/// matrix Σ_k S_kᵀ Q_k S_k + the input cost's Hessian (S_k = ∂x_k/∂u) and μ = `regularisation`.
/// Solved as the linear-quadratic problem it is, by a Riccati recursion over the stages
/// (O(N·NX³) with stack matrices, no dense 3N × 3N factorisation). False when a stage's
/// input block is not positive definite (a non-finite linearisation).
pub fn gauss_newton_step(
    cfg: &MpcConfig,
    u: &[f64],
    held: &[bool],
    regularisation: f64,
    step: &mut [f64],
    buffers: &mut GaussNewtonBuffers,
    rollout: &Rollout,
) -> bool {
    let n = cfg.settings.horizon;
    // P and p of the cost-to-go in δx_{k+1}.
    let mut p = SMatrix::<f64, NX, NX>::zeros();
    let mut pv = State::zeros();
    for k in (0..n).rev() {
        p += buffers.curvature[k];
        pv += buffers.stage_gradient[k];
        let (a, b) = (&rollout.a[k], &rollout.b[k]);
        let pb = p * b;
        let mut g = b.transpose() * pb;
        let mut h = pb.transpose() * a;
        let mut gv = b.transpose() * pv;
        for i in 0..3 {
            g[(i, i)] += buffers.input_curvature[i] + regularisation;
            gv[i] += buffers.input_curvature[i] * u[3 * k + i];
            if held[3 * k + i] {
                g.row_mut(i).fill(0.0);
                g.column_mut(i).fill(0.0);
                g[(i, i)] = 1.0;
                h.row_mut(i).fill(0.0);
                gv[i] = 0.0;
            }
        }
        let Some(factor) = g.cholesky() else {
            return false;
        };
        let gain = -factor.solve(&h);
        let feedforward = -factor.solve(&gv);
        // V_k: P ← AᵀPA + HᵀK, p ← Aᵀp + Hᵀd (the input minimised out).
        p = a.transpose() * p * a + h.transpose() * gain;
        p = 0.5 * (p + p.transpose());
        pv = a.transpose() * pv + h.transpose() * feedforward;
        buffers.gains[k] = gain;
        buffers.feedforward[k] = feedforward;
    }
    let mut dx = State::zeros();
    for k in 0..n {
        let du = buffers.gains[k] * dx + buffers.feedforward[k];
        step[3 * k..3 * k + 3].copy_from_slice(du.as_slice());
        dx = rollout.a[k] * dx + rollout.b[k] * du;
    }
    step.iter().all(|v| v.is_finite())
}

/// The dense Gauss-Newton matrix H = Σ_k S_kᵀ Q_k S_k + the input cost's Hessian (3N × 3N) by
/// forward sensitivities: the reference the Riccati recursion is checked against.
#[cfg(test)]
pub(crate) fn gauss_newton_matrix(
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
) -> nalgebra::DMatrix<f64> {
    let n = cfg.settings.horizon;
    let nu = 3 * n;
    let mut rollout = Rollout::new(n);
    let mut buffers = GaussNewtonBuffers::new(n);
    let mut grad = vec![0.0; nu];
    linearise(cfg, data, u, &mut grad, &mut buffers, &mut rollout);
    let dense =
        |m: &SMatrix<f64, NX, NX>| nalgebra::DMatrix::from_column_slice(NX, NX, m.as_slice());
    let mut s = nalgebra::DMatrix::<f64>::zeros(NX, nu);
    let mut h = nalgebra::DMatrix::<f64>::zeros(nu, nu);
    for k in 0..n {
        for i in 0..3 {
            h[(3 * k + i, 3 * k + i)] = buffers.input_curvature[i];
        }
        s = dense(&rollout.a[k]) * s;
        s.view_mut((0, 3 * k), (NX, 3)).copy_from(&rollout.b[k]);
        h += s.transpose() * dense(&buffers.curvature[k]) * &s;
    }
    h
}

/// 1 / s² per axis for an ellipsoid of semi-axes `axes` (m).
#[inline]
fn inverse_squares(axes: &Vec3) -> Vec3 {
    [
        1.0 / (axes[0] * axes[0]),
        1.0 / (axes[1] * axes[1]),
        1.0 / (axes[2] * axes[2]),
    ]
}

/// Rolls out `u` and calls `visit(stage k (0-based), pair index, g = 1 − d)` for every collision
/// pair (robots first, then obstacles), then `at_stage(position)` once per stage.
fn for_each_collision_constraint(
    model: &impl Vehicle,
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
    rollout: &mut Rollout,
    mut visit: impl FnMut(usize, usize, f64),
    mut at_stage: impl FnMut(&Vec3),
) {
    let n = cfg.settings.horizon;
    let n_robots = data.robots.len() / n;
    rollout.states[0] = data.x0;
    for k in 0..n {
        rollout.states[k + 1] = model.step(&rollout.states[k], &control_at(u, k));
        let x = rollout.states[k + 1];
        let p = [x[0], x[1], x[2]];
        for j in 0..n_robots {
            let s = data.robot_axis_at(cfg, j, k + 1);
            visit(
                k,
                j,
                1.0 - sphere_distance(&p, &data.robots[j * n + k], s).0,
            );
        }
        for (o, axes) in data.obstacle_axes.iter().enumerate() {
            let g = 1.0 - scaled_distance(&p, &data.obstacles[o * n + k], &inverse_squares(axes)).0;
            visit(k, n_robots + o, g);
        }
        at_stage(&p);
    }
}

/// Along the rollout of `u`: whether it and every other robot's predicted positions stay within
/// `tolerance_m` of the start height (a problem symmetric in z), and the smallest scaled distance
/// d to another robot (1 on the constraint's boundary).
pub fn level_and_nearest(
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
    rollout: &mut Rollout,
    tolerance_m: f64,
) -> (bool, f64) {
    let z0 = data.x0[2];
    let n_robots = data.robots.len() / cfg.settings.horizon;
    let mut level = data.robots.iter().all(|q| (q[2] - z0).abs() <= tolerance_m);
    let mut nearest = f64::INFINITY;
    for_each_collision_constraint(
        &cfg.model,
        cfg,
        data,
        u,
        rollout,
        |_, j, g| {
            if j < n_robots {
                nearest = nearest.min(1.0 - g);
            }
        },
        |p| level &= (p[2] - z0).abs() <= tolerance_m,
    );
    (level, nearest)
}

/// Writes every collision constraint value g = 1 − d (≤ 0 when it holds) along the rollout of `u`
/// into `out`, in the multiplier layout of [`ProblemData::multipliers`].
pub fn collision_constraints(
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
    rollout: &mut Rollout,
    out: &mut [f64],
) {
    let pairs = data.robots.len() / cfg.settings.horizon + data.obstacle_axes.len();
    for_each_collision_constraint(
        &cfg.model,
        cfg,
        data,
        u,
        rollout,
        |k, j, g| out[k * pairs + j] = g,
        |_| {},
    );
}

/// Largest violation of a collision constraint (1 − d, normalised units; ≤ 0 when all hold) along
/// the rollout of `u`; a cell half-space counts with its excess divided by 2r (+ margin).
pub fn max_collision_violation(
    cfg: &MpcConfig,
    data: &ProblemData,
    u: &[f64],
    rollout: &mut Rollout,
) -> f64 {
    let s = 2.0 * cfg.robot_radius_m + cfg.settings.safety_margin_m;
    let mut worst = f64::NEG_INFINITY;
    let mut cells = f64::NEG_INFINITY;
    for_each_collision_constraint(
        &cfg.model,
        cfg,
        data,
        u,
        rollout,
        |_, _, g| worst = worst.max(g),
        |p| {
            // Cell half-spaces, in the same units: metres of excess over 2r.
            for (normal, offset) in &data.halfspaces {
                let excess = normal[0] * p[0] + normal[1] * p[1] + normal[2] * p[2] - offset;
                cells = cells.max(excess / s);
            }
        },
    );
    worst.max(cells)
}
