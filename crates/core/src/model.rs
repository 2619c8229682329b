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

use nalgebra::{SMatrix, SVector};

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
#[derive(Clone, Copy, Debug, PartialEq)]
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
        let p = &self.params;
        let (roll, pitch) = (x[6], x[7]);
        State::from([
            x[3],
            x[4],
            x[5],
            p.gravity * pitch.tan() - p.drag_x * x[3],
            -p.gravity * roll.tan() - p.drag_y * x[4],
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
        let k1 = self.derivative(x, u);
        let mid = x + k1 * (0.5 * self.dt);
        x + self.derivative(&mid, u) * self.dt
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
        let k1 = self.derivative(x, u);
        let mid = x + k1 * (0.5 * self.dt);
        let next = x + self.derivative(&mid, u) * self.dt;
        let f_x = self.derivative_state_jacobian(x);
        let f_mid = self.derivative_state_jacobian(&mid);
        let g = self.derivative_control_jacobian();
        let half = 0.5 * self.dt;
        let a =
            StateJacobian::identity() + f_mid * (StateJacobian::identity() + f_x * half) * self.dt;
        let b = (f_mid * g * half + g) * self.dt;
        (next, a, b)
    }

    /// Clamps a control to the input box (|roll_cmd|, |pitch_cmd| ≤ 12°, |vz_cmd| ≤ 1 m/s).
    pub fn clamp_control(&self, u: &Control) -> Control {
        let t = self.params.max_tilt_cmd_rad;
        let vz = self.params.max_vz_cmd_mps;
        Control::new(u[0].clamp(-t, t), u[1].clamp(-t, t), u[2].clamp(-vz, vz))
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
