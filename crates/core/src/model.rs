//! Parrot Bebop 2 quadrotor model, as identified in the original MATLAB simulator (tud-amr/mrca-mav).
//!
//! State (8): `x = [p_x, p_y, p_z, v_x, v_y, v_z, roll, pitch]` — position (m), velocity (m/s),
//! roll and pitch (rad). Control (3): `u = [roll_cmd, pitch_cmd, vz_cmd]` (rad, rad, m/s).
//!
//! **Yaw is held at 0.** The original identified model has a yaw state and a yaw-rate input, but its
//! acceleration equations are written for ψ = 0 (the yaw-rotated form is commented out) and the goal
//! yaw is always 0, so yaw never influences the translational motion. We drop it from the state.
//!
//! Continuous dynamics (g = 9.81 m/s²):
//! ```text
//! ṗ      = v
//! v̇_x    =  g·tan(pitch) − k_Dx·v_x
//! v̇_y    = −g·tan(roll)  − k_Dy·v_y
//! v̇_z    = (k_vz·vz_cmd − v_z)/τ_vz
//! roll'  = (k_roll·roll_cmd − roll)/τ_roll
//! pitch' = (k_pitch·pitch_cmd − pitch)/τ_pitch
//! ```
//!
//! Discretisation: one step of the **explicit midpoint rule** (Runge–Kutta of order 2) per
//! Δt = 0.05 s, in the plant and in the MPC alike (the original uses FORCES' `RK2` for both, so
//! there is no model mismatch):
//! `k1 = f(x, u)`, `x_mid = x + Δt/2·k1`, `x⁺ = x + Δt·f(x_mid, u)`.
//!
//! # The vehicle seam
//! The simulator and the NMPC take their dynamics through the [`Vehicle`] trait (one step and its
//! Jacobians, the input box, the velocity bounds, a braking input). Every vehicle shares the state
//! layout `[p (m), v (m/s), i₁, i₂]`: position and velocity first (what an observer measures),
//! then two internal states of the vehicle's own meaning, and three inputs. [`Bebop`] is the
//! paper's quadrotor (internal states roll and pitch); [`PointMass`] is a double integrator with
//! linear drag (acceleration inputs, internal states unused), the textbook model of multi-robot
//! planning papers, there to keep the seam honest. [`VehicleModel`] names the built-in ones, and
//! [`VehicleSpec`] is their file format (the `[vehicle]` table of a scenario).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::world::Vec3;

/// Number of state components.
pub const NX: usize = 8;
/// Number of control components.
pub const NU: usize = 3;

/// State vector `[p (m), v (m/s), roll (rad), pitch (rad)]`.
pub type State = SVector<f64, NX>;
/// Control vector `[roll_cmd (rad), pitch_cmd (rad), vz_cmd (m/s)]`.
pub type Control = SVector<f64, NU>;
/// Jacobian of the discrete step with respect to the state.
pub type StateJacobian = SMatrix<f64, NX, NX>;
/// Jacobian of the discrete step with respect to the control.
pub type ControlJacobian = SMatrix<f64, NX, NU>;

/// Identified Bebop 2 parameters and bounds (spec §1; `bebop_dynamics.m` of the original).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BebopParams {
    /// Gravitational acceleration (m/s²).
    pub gravity: f64,
    /// Linear drag coefficient along x (1/s).
    pub drag_x: f64,
    /// Linear drag coefficient along y (1/s).
    pub drag_y: f64,
    /// Gain of the vertical-speed loop (dimensionless).
    pub gain_vz: f64,
    /// Time constant of the vertical-speed loop (s).
    pub tau_vz: f64,
    /// Gain of the roll loop (dimensionless).
    pub gain_roll: f64,
    /// Time constant of the roll loop (s).
    pub tau_roll: f64,
    /// Gain of the pitch loop (dimensionless).
    pub gain_pitch: f64,
    /// Time constant of the pitch loop (s).
    pub tau_pitch: f64,
    /// Bound on |roll_cmd| and |pitch_cmd| (rad); 12°.
    pub max_tilt_cmd_rad: f64,
    /// Bound on |vz_cmd| (m/s).
    pub max_vz_cmd_mps: f64,
    /// Bound on |v_x| and |v_y| (m/s), a state constraint of the MPC.
    pub max_vxy_mps: f64,
    /// Bound on |v_z| (m/s), a state constraint of the MPC.
    pub max_vz_mps: f64,
}

impl Default for BebopParams {
    fn default() -> Self {
        Self {
            gravity: 9.81,
            drag_x: 0.25,
            drag_y: 0.33,
            gain_vz: 1.2270,
            tau_vz: 0.3367,
            gain_roll: 1.1260,
            tau_roll: 0.2368,
            gain_pitch: 1.1075,
            tau_pitch: 0.2318,
            max_tilt_cmd_rad: 12.0_f64.to_radians(),
            max_vz_cmd_mps: 1.0,
            max_vxy_mps: 2.0,
            max_vz_mps: 1.0,
        }
    }
}

/// The Bebop 2 model with its sampling time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bebop {
    /// Identified parameters.
    pub params: BebopParams,
    /// Sampling time Δt (s).
    pub dt: f64,
}

impl Default for Bebop {
    fn default() -> Self {
        Self {
            params: BebopParams::default(),
            dt: 0.05,
        }
    }
}

/// Where the Bebop's step Jacobian ∂x⁺/∂x differs from the identity, in the order of
/// [`JacobianEntries::a`].
const A_ENTRIES: [(usize, usize); 12] = [
    (0, 3),
    (0, 7),
    (1, 4),
    (1, 6),
    (2, 5),
    (3, 3),
    (3, 7),
    (4, 4),
    (4, 6),
    (5, 5),
    (6, 6),
    (7, 7),
];

/// Where the Bebop's step Jacobian ∂x⁺/∂u is not zero, in the order of [`JacobianEntries::b`].
const B_ENTRIES: [(usize, usize); 6] = [(2, 2), (3, 1), (4, 0), (5, 2), (6, 0), (7, 1)];

/// The entries of the Bebop's step Jacobians at [`A_ENTRIES`] and [`B_ENTRIES`].
struct JacobianEntries {
    a: [f64; 12],
    b: [f64; 6],
}

impl Bebop {
    /// A model with the identified parameters and sampling time `dt` (s).
    pub fn with_dt(dt: f64) -> Self {
        Self {
            params: BebopParams::default(),
            dt,
        }
    }

    /// Continuous-time dynamics ẋ = f(x, u).
    pub fn derivative(&self, x: &State, u: &Control) -> State {
        self.derivative_with_tangents(x, u, [x[6].tan(), x[7].tan()])
    }

    /// ẋ = f(x, u) given `[tan roll, tan pitch]` of `x`: the tangents are the dynamics' only
    /// transcendental functions, and the Jacobians reuse them (∂ tan φ / ∂φ = 1 + tan² φ).
    #[inline]
    fn derivative_with_tangents(&self, x: &State, u: &Control, tangents: [f64; 2]) -> State {
        let p = &self.params;
        let (roll, pitch) = (x[6], x[7]);
        let [tan_roll, tan_pitch] = tangents;
        State::from([
            x[3],
            x[4],
            x[5],
            p.gravity * tan_pitch - p.drag_x * x[3],
            -p.gravity * tan_roll - p.drag_y * x[4],
            (p.gain_vz * u[2] - x[5]) / p.tau_vz,
            (p.gain_roll * u[0] - roll) / p.tau_roll,
            (p.gain_pitch * u[1] - pitch) / p.tau_pitch,
        ])
    }

    /// ∂f/∂x of the continuous dynamics at `x` (independent of `u`).
    pub fn derivative_state_jacobian(&self, x: &State) -> StateJacobian {
        let p = &self.params;
        let mut a = StateJacobian::zeros();
        a[(0, 3)] = 1.0;
        a[(1, 4)] = 1.0;
        a[(2, 5)] = 1.0;
        a[(3, 3)] = -p.drag_x;
        a[(3, 7)] = p.gravity / x[7].cos().powi(2);
        a[(4, 4)] = -p.drag_y;
        a[(4, 6)] = -p.gravity / x[6].cos().powi(2);
        a[(5, 5)] = -1.0 / p.tau_vz;
        a[(6, 6)] = -1.0 / p.tau_roll;
        a[(7, 7)] = -1.0 / p.tau_pitch;
        a
    }

    /// ∂f/∂u of the continuous dynamics (constant: the model is affine in `u`).
    pub fn derivative_control_jacobian(&self) -> ControlJacobian {
        let p = &self.params;
        let mut b = ControlJacobian::zeros();
        b[(5, 2)] = p.gain_vz / p.tau_vz;
        b[(6, 0)] = p.gain_roll / p.tau_roll;
        b[(7, 1)] = p.gain_pitch / p.tau_pitch;
        b
    }

    /// One explicit-midpoint step of Δt: x⁺ = x + Δt·f(x + Δt/2·f(x, u), u).
    pub fn step(&self, x: &State, u: &Control) -> State {
        self.step_and_tangents(x, u).0
    }

    /// [`Bebop::step`] with the tangents of roll and pitch it computed at the step's start and
    /// at its midpoint, which the Jacobians reuse.
    #[inline]
    fn step_and_tangents(&self, x: &State, u: &Control) -> (State, StepKept) {
        let at_x = [x[6].tan(), x[7].tan()];
        let mid = x + self.derivative_with_tangents(x, u, at_x) * (0.5 * self.dt);
        let at_mid = [mid[6].tan(), mid[7].tan()];
        let next = x + self.derivative_with_tangents(&mid, u, at_mid) * self.dt;
        (next, StepKept { at_x, at_mid })
    }

    /// One step together with its analytic Jacobians `(x⁺, ∂x⁺/∂x, ∂x⁺/∂u)`.
    ///
    /// With `F = ∂f/∂x` and `G = ∂f/∂u`:
    /// `∂x⁺/∂x = I + Δt·F(x_mid)·(I + Δt/2·F(x))`, `∂x⁺/∂u = Δt·(F(x_mid)·Δt/2·G + G)`.
    pub fn step_with_jacobians(
        &self,
        x: &State,
        u: &Control,
    ) -> (State, StateJacobian, ControlJacobian) {
        let (next, kept) = self.step_and_tangents(x, u);
        let (a, b) = self.jacobians_from_tangents(&kept);
        (next, a, b)
    }

    /// The step's Jacobians `(∂x⁺/∂x, ∂x⁺/∂u)` alone, as [`Bebop::step_with_jacobians`] gives
    /// them, without the step itself.
    pub fn jacobians(&self, x: &State, u: &Control) -> (StateJacobian, ControlJacobian) {
        self.jacobians_from_tangents(&self.step_and_tangents(x, u).1)
    }

    /// The Jacobians from the tangents of roll and pitch at the step's start and midpoint.
    fn jacobians_from_tangents(&self, kept: &StepKept) -> (StateJacobian, ControlJacobian) {
        let e = self.jacobian_entries(kept);
        let mut a = StateJacobian::identity();
        for (&(r, c), v) in A_ENTRIES.iter().zip(e.a) {
            a[(r, c)] = v;
        }
        let mut b = ControlJacobian::zeros();
        for (&(r, c), v) in B_ENTRIES.iter().zip(e.b) {
            b[(r, c)] = v;
        }
        (a, b)
    }

    /// The entries of the Jacobians at [`A_ENTRIES`] and [`B_ENTRIES`]; every other entry is
    /// the identity's (A) or zero.
    ///
    /// `F` has ten nonzeros and `G` three, so the products of [`Bebop::step_with_jacobians`]'s
    /// formula are written out entry by entry: with `M = F_mid·(I + h·F_x)`, `h = Δt/2`,
    /// `∂x⁺/∂x = I + Δt·M` and `∂x⁺/∂u = Δt·(h·F_mid·G + G)`.
    #[inline]
    fn jacobian_entries(&self, kept: &StepKept) -> JacobianEntries {
        let StepKept { at_x, at_mid } = *kept;
        let p = &self.params;
        let (dt, h, g) = (self.dt, 0.5 * self.dt, p.gravity);
        // ∂(g tan φ)/∂φ = g (1 + tan² φ) at the start (x) and the midpoint (m).
        let roll_x = g * (1.0 + at_x[0] * at_x[0]);
        let pitch_x = g * (1.0 + at_x[1] * at_x[1]);
        let roll_m = g * (1.0 + at_mid[0] * at_mid[0]);
        let pitch_m = g * (1.0 + at_mid[1] * at_mid[1]);
        let (dx, dy) = (p.drag_x, p.drag_y);
        let (ez, er, ep) = (-1.0 / p.tau_vz, -1.0 / p.tau_roll, -1.0 / p.tau_pitch);
        let (gz, gr, gp) = (
            p.gain_vz / p.tau_vz,
            p.gain_roll / p.tau_roll,
            p.gain_pitch / p.tau_pitch,
        );
        JacobianEntries {
            a: [
                dt * (1.0 - h * dx),
                dt * h * pitch_x,
                dt * (1.0 - h * dy),
                -dt * h * roll_x,
                dt * (1.0 + h * ez),
                1.0 + dt * (-dx + h * dx * dx),
                dt * (pitch_m + h * (pitch_m * ep - dx * pitch_x)),
                1.0 + dt * (-dy + h * dy * dy),
                dt * (-roll_m + h * (dy * roll_x - roll_m * er)),
                1.0 + dt * (ez + h * ez * ez),
                1.0 + dt * (er + h * er * er),
                1.0 + dt * (ep + h * ep * ep),
            ],
            b: [
                dt * h * gz,
                dt * h * pitch_m * gp,
                -dt * h * roll_m * gr,
                dt * (gz + h * ez * gz),
                dt * (gr + h * er * gr),
                dt * (gp + h * ep * gp),
            ],
        }
    }

    /// The Jacobians by the dense products of [`Bebop::step_with_jacobians`]'s formula, which
    /// [`Bebop::jacobians_from_tangents`] writes out (a test compares the two).
    #[cfg(test)]
    fn jacobians_by_products(&self, x: &State, u: &Control) -> (StateJacobian, ControlJacobian) {
        let mid = x + self.derivative(x, u) * (0.5 * self.dt);
        let f_x = self.derivative_state_jacobian(x);
        let f_mid = self.derivative_state_jacobian(&mid);
        let g = self.derivative_control_jacobian();
        let half = 0.5 * self.dt;
        let a =
            StateJacobian::identity() + f_mid * (StateJacobian::identity() + f_x * half) * self.dt;
        let b = (f_mid * g * half + g) * self.dt;
        (a, b)
    }
}

impl Vehicle for Bebop {
    fn dt_s(&self) -> f64 {
        self.dt
    }

    #[inline]
    fn step(&self, x: &State, u: &Control) -> State {
        Bebop::step(self, x, u)
    }

    #[inline]
    fn step_with_jacobians(
        &self,
        x: &State,
        u: &Control,
    ) -> (State, StateJacobian, ControlJacobian) {
        Bebop::step_with_jacobians(self, x, u)
    }

    #[inline]
    fn step_keeping(&self, x: &State, u: &Control, kept: &mut StepKept) -> State {
        let next;
        (next, *kept) = self.step_and_tangents(x, u);
        next
    }

    #[inline]
    fn jacobians_kept(
        &self,
        _x: &State,
        _u: &Control,
        kept: &StepKept,
    ) -> (StateJacobian, ControlJacobian) {
        self.jacobians_from_tangents(kept)
    }

    /// Aᵀλ and Bᵀλ over the 18 entries of A and B that are not those of the identity or zero
    /// (20 products instead of 88).
    #[inline]
    fn adjoint_kept(
        &self,
        _x: &State,
        _u: &Control,
        kept: &StepKept,
        l: &State,
    ) -> (Control, State) {
        let JacobianEntries { a, b } = self.jacobian_entries(kept);
        // Aᵀλ: row j of Aᵀ is column j of A (A_ENTRIES), the identity's 1 where A has it.
        let at_l = State::from([
            l[0],
            l[1],
            l[2],
            a[0] * l[0] + a[5] * l[3],
            a[2] * l[1] + a[7] * l[4],
            a[4] * l[2] + a[9] * l[5],
            a[3] * l[1] + a[8] * l[4] + a[10] * l[6],
            a[1] * l[0] + a[6] * l[3] + a[11] * l[7],
        ]);
        let bt_l = Control::new(
            b[2] * l[4] + b[4] * l[6],
            b[1] * l[3] + b[5] * l[7],
            b[0] * l[2] + b[3] * l[5],
        );
        (bt_l, at_l)
    }

    #[inline]
    fn jacobians(&self, x: &State, u: &Control) -> (StateJacobian, ControlJacobian) {
        Bebop::jacobians(self, x, u)
    }

    /// |roll_cmd|, |pitch_cmd| ≤ 12°, |vz_cmd| ≤ 1 m/s.
    fn max_control(&self) -> Control {
        let t = self.params.max_tilt_cmd_rad;
        Control::new(t, t, self.params.max_vz_cmd_mps)
    }

    fn max_velocity_mps(&self) -> Vec3 {
        let p = &self.params;
        [p.max_vxy_mps, p.max_vxy_mps, p.max_vz_mps]
    }

    /// Level out and decelerate: tilt against the velocity for a deceleration of 2 s⁻¹ · v, no
    /// climb command (the vertical loop brings v_z to 0).
    fn brake_control(&self, x: &State) -> Control {
        let p = &self.params;
        let (vx, vy) = if x[3].is_finite() && x[4].is_finite() {
            (x[3], x[4])
        } else {
            (0.0, 0.0)
        };
        let pitch = (-2.0 * vx / p.gravity).atan() / p.gain_pitch;
        let roll = (2.0 * vy / p.gravity).atan() / p.gain_roll;
        self.clamp_control(&Control::new(roll, pitch, 0.0))
    }
}

/// What a vehicle's step computed that its Jacobians at the same point reuse
/// ([`Vehicle::step_keeping`], [`Vehicle::jacobians_kept`]): for the Bebop, the tangents of roll
/// and pitch at the step's start and midpoint, the dynamics' only transcendental functions.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepKept {
    /// `[tan roll, tan pitch]` at the step's start.
    at_x: [f64; 2],
    /// `[tan roll, tan pitch]` at the step's midpoint.
    at_mid: [f64; 2],
}

/// What the simulator and the NMPC need of a vehicle: a discrete step of Δt with its Jacobians,
/// the input box and the velocity bounds. States follow the shared layout `[p, v, i₁, i₂]` (see
/// the module docs); inputs are three numbers of the vehicle's own meaning.
pub trait Vehicle {
    /// Sampling time Δt of one step (s).
    fn dt_s(&self) -> f64;
    /// One step of Δt under input `u`.
    fn step(&self, x: &State, u: &Control) -> State;
    /// One step with its Jacobians `(x⁺, ∂x⁺/∂x, ∂x⁺/∂u)`.
    fn step_with_jacobians(
        &self,
        x: &State,
        u: &Control,
    ) -> (State, StateJacobian, ControlJacobian);
    /// The Jacobians `(∂x⁺/∂x, ∂x⁺/∂u)` of [`Vehicle::step_with_jacobians`] alone, for a step
    /// whose result is already known; a vehicle may compute them without the step.
    fn jacobians(&self, x: &State, u: &Control) -> (StateJacobian, ControlJacobian) {
        let (_, a, b) = self.step_with_jacobians(x, u);
        (a, b)
    }
    /// One step of Δt, as [`Vehicle::step`], that also keeps in `kept` what
    /// [`Vehicle::jacobians_kept`] at the same `x` and `u` reuses (a vehicle with nothing to keep
    /// leaves it alone).
    #[inline]
    fn step_keeping(&self, x: &State, u: &Control, kept: &mut StepKept) -> State {
        let _ = kept;
        self.step(x, u)
    }
    /// The Jacobians of [`Vehicle::jacobians`] at the `x` and `u` of a [`Vehicle::step_keeping`]
    /// that filled `kept`, equal to them bit for bit.
    #[inline]
    fn jacobians_kept(
        &self,
        x: &State,
        u: &Control,
        kept: &StepKept,
    ) -> (StateJacobian, ControlJacobian) {
        let _ = kept;
        self.jacobians(x, u)
    }
    /// The adjoint method's backward step through the step at the `x` and `u` of a
    /// [`Vehicle::step_keeping`] that filled `kept`: `λ ↦ ((∂x⁺/∂u)ᵀλ, (∂x⁺/∂x)ᵀλ)`. By
    /// default through [`Vehicle::jacobians_kept`]; a vehicle may apply its sparse Jacobians
    /// without forming them.
    #[inline]
    fn adjoint_kept(
        &self,
        x: &State,
        u: &Control,
        kept: &StepKept,
        lambda: &State,
    ) -> (Control, State) {
        let (a, b) = self.jacobians_kept(x, u, kept);
        (b.transpose() * lambda, a.transpose() * lambda)
    }
    /// The input box is |u_i| ≤ `max_control()[i]` (each entry > 0).
    fn max_control(&self) -> Control;
    /// Velocity bounds |v_x|, |v_y|, |v_z| (m/s) the NMPC keeps (soft state constraints).
    fn max_velocity_mps(&self) -> Vec3;
    /// An input that slows the vehicle down towards hover from state `x` (the solver's last
    /// fallback); it must be finite for any `x`.
    fn brake_control(&self, x: &State) -> Control;
    /// The state at rest at position `p` (m).
    fn rest_state(&self, p: Vec3) -> State {
        hover_state(p)
    }
    /// `u` clamped to the input box.
    fn clamp_control(&self, u: &Control) -> Control {
        let m = self.max_control();
        Control::new(
            u[0].clamp(-m[0], m[0]),
            u[1].clamp(-m[1], m[1]),
            u[2].clamp(-m[2], m[2]),
        )
    }
}

/// Parameters of the [`PointMass`] vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PointMassParams {
    /// Linear drag coefficient k (1/s): v̇ = a − k·v.
    pub drag_per_s: f64,
    /// Bound on |a_x| and |a_y| (m/s²).
    pub max_accel_xy_mps2: f64,
    /// Bound on |a_z| (m/s²).
    pub max_accel_z_mps2: f64,
    /// Bound on |v_x| and |v_y| (m/s), a state constraint of the MPC.
    pub max_vxy_mps: f64,
    /// Bound on |v_z| (m/s), a state constraint of the MPC.
    pub max_vz_mps: f64,
}

impl Default for PointMassParams {
    /// A small multirotor flown in acceleration mode: 2.5 m/s² horizontally (about 14° of tilt),
    /// 1.5 m/s² vertically, the Bebop's velocity bounds and a light drag of 0.3 s⁻¹.
    fn default() -> Self {
        Self {
            drag_per_s: 0.3,
            max_accel_xy_mps2: 2.5,
            max_accel_z_mps2: 1.5,
            max_vxy_mps: 2.0,
            max_vz_mps: 1.0,
        }
    }
}

/// A double integrator with linear drag: ṗ = v, v̇ = a − k·v, inputs `a = [a_x, a_y, a_z]`
/// (m/s²), internal states unused (always 0). Stepped by the same explicit midpoint rule as the
/// Bebop, so that its NMPC is exact for its plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointMass {
    /// Parameters and bounds.
    pub params: PointMassParams,
    /// Sampling time Δt (s).
    pub dt: f64,
}

impl PointMass {
    fn derivative(&self, x: &State, u: &Control) -> State {
        let k = self.params.drag_per_s;
        State::from([
            x[3],
            x[4],
            x[5],
            u[0] - k * x[3],
            u[1] - k * x[4],
            u[2] - k * x[5],
            0.0,
            0.0,
        ])
    }

    /// The midpoint step's Jacobians in closed form. With F = ∂f/∂x (constant: p' = v,
    /// v' = −k·v) and G = ∂f/∂u: ∂x⁺/∂x = I + Δt·F + Δt²/2·F², ∂x⁺/∂u = Δt·(Δt/2·F·G + G), i.e.
    /// per axis ∂p⁺/∂v = Δt − kΔt²/2, ∂v⁺/∂v = 1 − kΔt + k²Δt²/2, ∂p⁺/∂a = Δt²/2,
    /// ∂v⁺/∂a = Δt − kΔt²/2.
    fn jacobians(&self) -> (StateJacobian, ControlJacobian) {
        let (k, dt) = (self.params.drag_per_s, self.dt);
        let half = 0.5 * dt * dt;
        let mut a = StateJacobian::identity();
        let mut b = ControlJacobian::zeros();
        for i in 0..3 {
            a[(i, 3 + i)] = dt - k * half;
            a[(3 + i, 3 + i)] = 1.0 - k * dt + k * k * half;
            b[(i, i)] = half;
            b[(3 + i, i)] = dt - k * half;
        }
        (a, b)
    }
}

impl Vehicle for PointMass {
    fn dt_s(&self) -> f64 {
        self.dt
    }

    #[inline]
    fn step(&self, x: &State, u: &Control) -> State {
        let k1 = self.derivative(x, u);
        let mid = x + k1 * (0.5 * self.dt);
        x + self.derivative(&mid, u) * self.dt
    }

    fn step_with_jacobians(
        &self,
        x: &State,
        u: &Control,
    ) -> (State, StateJacobian, ControlJacobian) {
        let (a, b) = self.jacobians();
        (Vehicle::step(self, x, u), a, b)
    }

    fn max_control(&self) -> Control {
        let p = &self.params;
        Control::new(p.max_accel_xy_mps2, p.max_accel_xy_mps2, p.max_accel_z_mps2)
    }

    fn max_velocity_mps(&self) -> Vec3 {
        let p = &self.params;
        [p.max_vxy_mps, p.max_vxy_mps, p.max_vz_mps]
    }

    /// Decelerate at 2 s⁻¹ · v on every axis (clamped).
    fn brake_control(&self, x: &State) -> Control {
        let v = |i: usize| if x[i].is_finite() { x[i] } else { 0.0 };
        self.clamp_control(&Control::new(-2.0 * v(3), -2.0 * v(4), -2.0 * v(5)))
    }
}

/// The vehicles swarmcast ships, with their sampling time: what the simulator integrates and the
/// NMPC plans with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VehicleModel {
    /// The Parrot Bebop 2 (the paper's quadrotor).
    Bebop2(Bebop),
    /// A double integrator with drag.
    PointMass(PointMass),
}

impl Default for VehicleModel {
    fn default() -> Self {
        VehicleModel::Bebop2(Bebop::default())
    }
}

impl VehicleModel {
    /// The Bebop 2 with its identified parameters and sampling time `dt` (s).
    pub fn bebop(dt: f64) -> Self {
        VehicleModel::Bebop2(Bebop::with_dt(dt))
    }

    /// The vehicle of `spec` with sampling time `dt` (s).
    pub fn from_spec(spec: &VehicleSpec, dt: f64) -> Self {
        match *spec {
            VehicleSpec::Bebop2(params) => VehicleModel::Bebop2(Bebop { params, dt }),
            VehicleSpec::PointMass(params) => VehicleModel::PointMass(PointMass { params, dt }),
        }
    }

    /// Short name (`bebop2`, `point-mass`).
    pub fn name(&self) -> &'static str {
        match self {
            VehicleModel::Bebop2(_) => "bebop2",
            VehicleModel::PointMass(_) => "point-mass",
        }
    }
}

impl Vehicle for VehicleModel {
    #[inline]
    fn dt_s(&self) -> f64 {
        match self {
            VehicleModel::Bebop2(v) => v.dt,
            VehicleModel::PointMass(v) => v.dt,
        }
    }
    #[inline]
    fn step(&self, x: &State, u: &Control) -> State {
        match self {
            VehicleModel::Bebop2(v) => Vehicle::step(v, x, u),
            VehicleModel::PointMass(v) => v.step(x, u),
        }
    }
    #[inline]
    fn step_with_jacobians(
        &self,
        x: &State,
        u: &Control,
    ) -> (State, StateJacobian, ControlJacobian) {
        match self {
            VehicleModel::Bebop2(v) => Vehicle::step_with_jacobians(v, x, u),
            VehicleModel::PointMass(v) => v.step_with_jacobians(x, u),
        }
    }
    #[inline]
    fn jacobians(&self, x: &State, u: &Control) -> (StateJacobian, ControlJacobian) {
        match self {
            VehicleModel::Bebop2(v) => Vehicle::jacobians(v, x, u),
            VehicleModel::PointMass(v) => Vehicle::jacobians(v, x, u),
        }
    }
    #[inline]
    fn step_keeping(&self, x: &State, u: &Control, kept: &mut StepKept) -> State {
        match self {
            VehicleModel::Bebop2(v) => v.step_keeping(x, u, kept),
            VehicleModel::PointMass(v) => v.step_keeping(x, u, kept),
        }
    }
    #[inline]
    fn jacobians_kept(
        &self,
        x: &State,
        u: &Control,
        kept: &StepKept,
    ) -> (StateJacobian, ControlJacobian) {
        match self {
            VehicleModel::Bebop2(v) => v.jacobians_kept(x, u, kept),
            VehicleModel::PointMass(v) => v.jacobians_kept(x, u, kept),
        }
    }
    #[inline]
    fn adjoint_kept(
        &self,
        x: &State,
        u: &Control,
        kept: &StepKept,
        lambda: &State,
    ) -> (Control, State) {
        match self {
            VehicleModel::Bebop2(v) => v.adjoint_kept(x, u, kept, lambda),
            VehicleModel::PointMass(v) => v.adjoint_kept(x, u, kept, lambda),
        }
    }
    #[inline]
    fn max_control(&self) -> Control {
        match self {
            VehicleModel::Bebop2(v) => v.max_control(),
            VehicleModel::PointMass(v) => v.max_control(),
        }
    }
    #[inline]
    fn max_velocity_mps(&self) -> Vec3 {
        match self {
            VehicleModel::Bebop2(v) => v.max_velocity_mps(),
            VehicleModel::PointMass(v) => v.max_velocity_mps(),
        }
    }
    fn brake_control(&self, x: &State) -> Control {
        match self {
            VehicleModel::Bebop2(v) => v.brake_control(x),
            VehicleModel::PointMass(v) => v.brake_control(x),
        }
    }
}

/// The `[vehicle]` table of a scenario: which model, with which parameters (the sampling time is
/// the scenario's `dt_s`). Default: the Bebop 2 with its identified parameters.
/// ```toml
/// [vehicle]
/// type = "point-mass"        # or "bebop2" (default)
/// max_accel_xy_mps2 = 2.5    # every parameter is optional
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum VehicleSpec {
    /// [`Bebop`] with these parameters.
    Bebop2(BebopParams),
    /// [`PointMass`] with these parameters.
    PointMass(PointMassParams),
}

impl Default for VehicleSpec {
    fn default() -> Self {
        VehicleSpec::Bebop2(BebopParams::default())
    }
}

impl VehicleSpec {
    /// Checks the parameters; on error gives the offending field's name and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((name, format!("must be a positive number, got {v}")))
            }
        };
        match self {
            VehicleSpec::Bebop2(p) => {
                positive("gravity", p.gravity)?;
                positive("tau_vz", p.tau_vz)?;
                positive("tau_roll", p.tau_roll)?;
                positive("tau_pitch", p.tau_pitch)?;
                positive("gain_vz", p.gain_vz)?;
                positive("gain_roll", p.gain_roll)?;
                positive("gain_pitch", p.gain_pitch)?;
                positive("max_vz_cmd_mps", p.max_vz_cmd_mps)?;
                positive("max_vxy_mps", p.max_vxy_mps)?;
                positive("max_vz_mps", p.max_vz_mps)?;
                if !(p.drag_x.is_finite() && p.drag_x >= 0.0) {
                    return Err((
                        "drag_x",
                        format!("must be a finite number ≥ 0, got {}", p.drag_x),
                    ));
                }
                if !(p.drag_y.is_finite() && p.drag_y >= 0.0) {
                    return Err((
                        "drag_y",
                        format!("must be a finite number ≥ 0, got {}", p.drag_y),
                    ));
                }
                // tan(roll) must stay finite: the attitude settles at gain · command.
                let settle = p.gain_roll.max(p.gain_pitch) * p.max_tilt_cmd_rad;
                if !(p.max_tilt_cmd_rad > 0.0 && settle < 1.2) {
                    return Err((
                        "max_tilt_cmd_rad",
                        format!(
                            "must be in (0, {:.3}] rad so that the attitude stays below 1.2 rad, got {}",
                            1.2 / p.gain_roll.max(p.gain_pitch),
                            p.max_tilt_cmd_rad
                        ),
                    ));
                }
                Ok(())
            }
            VehicleSpec::PointMass(p) => {
                if !(p.drag_per_s.is_finite() && p.drag_per_s >= 0.0) {
                    return Err((
                        "drag_per_s",
                        format!("must be a finite number ≥ 0, got {}", p.drag_per_s),
                    ));
                }
                positive("max_accel_xy_mps2", p.max_accel_xy_mps2)?;
                positive("max_accel_z_mps2", p.max_accel_z_mps2)?;
                positive("max_vxy_mps", p.max_vxy_mps)?;
                positive("max_vz_mps", p.max_vz_mps)
            }
        }
    }
}

/// Builds a hovering state at position `p` (m): zero velocity and attitude.
pub fn hover_state(p: [f64; 3]) -> State {
    State::from([p[0], p[1], p[2], 0.0, 0.0, 0.0, 0.0, 0.0])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_state() -> State {
        State::from([0.3, -1.2, 1.4, 0.8, -0.5, 0.2, 0.07, -0.11])
    }

    #[test]
    fn hover_is_an_equilibrium() {
        let m = Bebop::default();
        let x = hover_state([1.0, 2.0, 1.5]);
        let next = m.step(&x, &Control::zeros());
        assert_eq!(next, x);
    }

    #[test]
    fn step_matches_hand_computed_midpoint() {
        // Hand computation for x = hover at origin, u = [0, 0.1 rad, 0.5 m/s], Δt = 0.05 s.
        let m = Bebop::default();
        let p = m.params;
        let x = State::zeros();
        let u = Control::new(0.0, 0.1, 0.5);
        let dt = 0.05;
        // k1: only vz, pitch rates are non-zero.
        let k1_vz = p.gain_vz * 0.5 / p.tau_vz;
        let k1_pitch = p.gain_pitch * 0.1 / p.tau_pitch;
        let mid_vz = 0.5 * dt * k1_vz;
        let mid_pitch = 0.5 * dt * k1_pitch;
        // k2 evaluated at the midpoint.
        let k2_pz = mid_vz;
        let k2_vx = p.gravity * mid_pitch.tan();
        let k2_vz = (p.gain_vz * 0.5 - mid_vz) / p.tau_vz;
        let k2_pitch = (p.gain_pitch * 0.1 - mid_pitch) / p.tau_pitch;
        let next = m.step(&x, &u);
        let expected = [
            0.0,
            0.0,
            dt * k2_pz,
            dt * k2_vx,
            0.0,
            dt * k2_vz,
            0.0,
            dt * k2_pitch,
        ];
        for i in 0..NX {
            assert!((next[i] - expected[i]).abs() < 1e-15, "component {i}");
        }
        // By hand: k1 = 1.1075·0.1/0.2318 = 0.47778, mid = 0.011944, k2 = 0.42626 → 0.021313 rad.
        assert!((next[7] - 0.021313).abs() < 2e-6, "pitch {}", next[7]);
    }

    #[test]
    fn roll_drives_negative_y_and_pitch_positive_x() {
        let m = Bebop::default();
        let mut x = State::zeros();
        let u = Control::new(0.1, 0.1, 0.0);
        for _ in 0..20 {
            x = m.step(&x, &u);
        }
        assert!(x[3] > 0.1, "pitch should accelerate +x: vx = {}", x[3]);
        assert!(x[4] < -0.1, "roll should accelerate −y: vy = {}", x[4]);
    }

    #[test]
    fn jacobians_match_central_differences() {
        let m = Bebop::default();
        let x = sample_state();
        let u = Control::new(0.12, -0.09, 0.6);
        let (next, a, b) = m.step_with_jacobians(&x, &u);
        assert_eq!(next, m.step(&x, &u));
        let h = 1e-6;
        for j in 0..NX {
            let mut xp = x;
            let mut xm = x;
            xp[j] += h;
            xm[j] -= h;
            let col = (m.step(&xp, &u) - m.step(&xm, &u)) / (2.0 * h);
            for i in 0..NX {
                assert!(
                    (col[i] - a[(i, j)]).abs() < 1e-7,
                    "A[{i},{j}]: fd {} vs {}",
                    col[i],
                    a[(i, j)]
                );
            }
        }
        for j in 0..NU {
            let mut up = u;
            let mut um = u;
            up[j] += h;
            um[j] -= h;
            let col = (m.step(&x, &up) - m.step(&x, &um)) / (2.0 * h);
            for i in 0..NX {
                assert!(
                    (col[i] - b[(i, j)]).abs() < 1e-7,
                    "B[{i},{j}]: fd {} vs {}",
                    col[i],
                    b[(i, j)]
                );
            }
        }
    }

    #[test]
    fn the_kept_step_gives_the_same_step_and_jacobians_bit_for_bit() {
        for m in [
            VehicleModel::default(),
            VehicleModel::from_spec(&VehicleSpec::PointMass(PointMassParams::default()), 0.05),
        ] {
            let (x, u) = (sample_state(), Control::new(0.12, -0.09, 0.6));
            let mut kept = StepKept::default();
            assert_eq!(m.step_keeping(&x, &u, &mut kept), m.step(&x, &u));
            assert_eq!(m.jacobians_kept(&x, &u, &kept), m.jacobians(&x, &u));
            let (_, a, b) = m.step_with_jacobians(&x, &u);
            assert_eq!(m.jacobians(&x, &u), (a, b));
        }
    }

    #[test]
    fn the_bebop_s_adjoint_step_is_the_transposed_jacobians_product() {
        let m = Bebop::default();
        let (x, u) = (sample_state(), Control::new(0.12, -0.09, 0.6));
        let mut kept = StepKept::default();
        m.step_keeping(&x, &u, &mut kept);
        let lambda = State::from([0.3, -1.1, 0.7, 2.0, -0.4, 0.9, -1.7, 0.25]);
        let (a, b) = m.jacobians(&x, &u);
        let (bt, at) = m.adjoint_kept(&x, &u, &kept, &lambda);
        assert!((at - a.transpose() * lambda).amax() < 1e-14);
        assert!((bt - b.transpose() * lambda).amax() < 1e-14);
    }

    #[test]
    fn the_written_out_jacobians_are_the_dense_products() {
        let m = Bebop::default();
        for (x, u) in [
            (sample_state(), Control::new(0.12, -0.09, 0.6)),
            (hover_state([1.0, -2.0, 1.5]), Control::new(-0.2, 0.2, -1.0)),
        ] {
            let (a, b) = m.jacobians(&x, &u);
            let (a_ref, b_ref) = m.jacobians_by_products(&x, &u);
            assert!((a - a_ref).amax() < 1e-14, "{a} vs {a_ref}");
            assert!((b - b_ref).amax() < 1e-14, "{b} vs {b_ref}");
            assert_eq!((a, b), {
                let (_, a, b) = m.step_with_jacobians(&x, &u);
                (a, b)
            });
        }
    }

    fn check_jacobians(m: &impl Vehicle, x: State, u: Control) {
        let (next, a, b) = m.step_with_jacobians(&x, &u);
        assert_eq!(next, m.step(&x, &u));
        let h = 1e-6;
        for j in 0..NX {
            let (mut xp, mut xm) = (x, x);
            xp[j] += h;
            xm[j] -= h;
            let col = (m.step(&xp, &u) - m.step(&xm, &u)) / (2.0 * h);
            for i in 0..NX {
                assert!((col[i] - a[(i, j)]).abs() < 1e-7, "A[{i},{j}]");
            }
        }
        for j in 0..NU {
            let (mut up, mut um) = (u, u);
            up[j] += h;
            um[j] -= h;
            let col = (m.step(&x, &up) - m.step(&x, &um)) / (2.0 * h);
            for i in 0..NX {
                assert!((col[i] - b[(i, j)]).abs() < 1e-7, "B[{i},{j}]");
            }
        }
    }

    #[test]
    fn point_mass_is_a_damped_double_integrator() {
        let m = PointMass {
            params: PointMassParams::default(),
            dt: 0.05,
        };
        let x = State::from([0.3, -1.2, 1.4, 0.8, -0.5, 0.2, 0.0, 0.0]);
        let u = Control::new(1.0, -0.5, 0.3);
        check_jacobians(&m, x, u);
        // Hover is an equilibrium; the midpoint rule is exact for a constant acceleration without drag.
        assert_eq!(
            m.step(&hover_state([1.0, 2.0, 1.5]), &Control::zeros()),
            hover_state([1.0, 2.0, 1.5])
        );
        let free = PointMass {
            params: PointMassParams {
                drag_per_s: 0.0,
                ..PointMassParams::default()
            },
            dt: 0.1,
        };
        let next = free.step(&State::zeros(), &Control::new(2.0, 0.0, 0.0));
        assert!((next[0] - 0.5 * 2.0 * 0.01).abs() < 1e-15 && (next[3] - 0.2).abs() < 1e-15);
        // The brake opposes the velocity and respects the box.
        let brake = m.brake_control(&x);
        assert!(brake[0] < 0.0 && brake[1] > 0.0 && brake[2] < 0.0);
        assert_eq!(m.clamp_control(&brake), brake);
    }

    #[test]
    fn vehicle_model_dispatches_to_the_bebop_exactly() {
        let bebop = Bebop::default();
        let model = VehicleModel::Bebop2(bebop);
        let x = sample_state();
        let u = Control::new(0.12, -0.09, 0.6);
        assert_eq!(model.step(&x, &u), bebop.step(&x, &u));
        assert_eq!(
            model.step_with_jacobians(&x, &u),
            bebop.step_with_jacobians(&x, &u)
        );
        check_jacobians(&model, x, u);
        let spec: VehicleSpec =
            toml::from_str("type = \"point-mass\"\nmax_accel_xy_mps2 = 3.0").unwrap();
        assert_eq!(
            VehicleModel::from_spec(&spec, 0.05).max_control(),
            Control::new(3.0, 3.0, 1.5)
        );
        assert!(toml::from_str::<VehicleSpec>("type = \"bebop2\"\ndrag = 1.0").is_err());
        assert!(VehicleSpec::Bebop2(BebopParams {
            tau_vz: 0.0,
            ..Default::default()
        })
        .check()
        .is_err());
    }

    #[test]
    fn full_tilt_settles_near_identified_gain() {
        let m = Bebop::default();
        let mut x = State::zeros();
        let u = Control::new(m.params.max_tilt_cmd_rad, 0.0, 0.0);
        for _ in 0..100 {
            x = m.step(&x, &u);
        }
        let expected = m.params.gain_roll * m.params.max_tilt_cmd_rad;
        assert!((x[6] - expected).abs() < 1e-6);
    }
}
