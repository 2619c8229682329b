//! Constant-velocity extrapolation, used for obstacles by every planner (the paper's assumption for
//! walking people over the 1 s horizon) and for robots whose plan is not known.

use swarmcast_core::observation::ObstacleObservation;
use swarmcast_core::sim::RobotCommand;
use swarmcast_core::world::Vec3;
use swarmcast_mpc::{Nmpc, SolveReport};

/// Position `k·dt` seconds ahead of `p` at constant velocity `v`.
#[inline]
pub fn constant_velocity(p: &Vec3, v: &Vec3, k: usize, dt: f64) -> Vec3 {
    let t = k as f64 * dt;
    [p[0] + t * v[0], p[1] + t * v[1], p[2] + t * v[2]]
}

/// Stage k = 1…N of a plan made one step ago (its stages are one Δt older): old stage k + 1, and
/// for the last stage a linear extrapolation of the old plan's last two stages.
#[inline]
pub fn shifted_stage(old_plan: &[Vec3], k: usize) -> Vec3 {
    let n = old_plan.len();
    if k < n {
        old_plan[k]
    } else if n >= 2 {
        let (a, b) = (old_plan[n - 2], old_plan[n - 1]);
        [2.0 * b[0] - a[0], 2.0 * b[1] - a[1], 2.0 * b[2] - a[2]]
    } else {
        old_plan[n - 1]
    }
}

/// Adds every obstacle to `mpc` with its constant-velocity prediction over the horizon.
pub fn add_cvm_obstacles(mpc: &mut Nmpc, obstacles: &[ObstacleObservation], dt: f64) {
    add_cvm_obstacles_ahead(mpc, obstacles, dt, 0);
}

/// [`add_cvm_obstacles`] for a plan whose stage k lies `ahead` + k steps in the future (a plan
/// made from a state predicted `ahead` steps on, see latency compensation).
pub fn add_cvm_obstacles_ahead(
    mpc: &mut Nmpc,
    obstacles: &[ObstacleObservation],
    dt: f64,
    ahead: usize,
) {
    let horizon = mpc.config().horizon();
    for o in obstacles {
        mpc.add_obstacle(
            o.semi_axes,
            (1..=horizon).map(|k| constant_velocity(&o.position, &o.velocity, ahead + k, dt)),
        );
    }
}

/// Writes the controller's result (control, plan, failure flag) into a command.
pub fn fill_command(mpc: &Nmpc, report: &SolveReport, out: &mut RobotCommand) {
    out.control = mpc.control();
    out.plan.clear();
    out.plan.extend_from_slice(mpc.plan());
    out.solver_failed = report.failed();
}
