//! Buffered Voronoi cells (Zhou et al. 2017) with the Bebop NMPC.
//!
//! From the current positions only, robot i keeps, for every other robot j, the half-space
//! `aᵀp ≤ aᵀ(p_i + p_j)/2 − r` with `a = (p_j − p_i)/‖p_j − p_i‖` (the sister project's
//! hyperplanes, buffer r_bvc = r): its Voronoi cell shrunk by the robot radius. Every planned
//! position of the horizon must stay in the cell (a heavily weighted squared-hinge penalty in the
//! same NMPC), obstacles are avoided as by the other planners, and no neighbour trajectory is used.
//! Two cells never overlap and are 2r apart, so robots that stay in their cells never collide.
//!
//! **Deadlock rule.** Symmetric encounters (a head-on swap) stall on the shared face. As Zhou et
//! al.'s right-hand rule, every separating plane is rotated by `right_hand_rule_rad` about the
//! vertical through the pair's midpoint. Both robots rotate it the same way (R(−a) = −R(a)), so
//! the two cells still share one plane, 2r apart: safety is kept and both slide to their right.
//! Jams of several robots (six meeting at the centre of a swap) still stall on their faces, so a
//! robot that is slower than `deadlock_speed_mps` while more than 0.5 m from its goal aims at a
//! point 1 m to the right of its goal direction until it moves again. Both values (15°, 0.3 m/s)
//! were chosen on instances 0–9 of the swap scenarios: with the plane rotation alone 6–10 of 10
//! symmetric swaps time out; with the goal rule alone 1–2 of 10 still do; with both, none.

use swarmcast_core::config::{BvcSettings, GuideSettings};
use swarmcast_core::neighbourhood::Neighbourhood;
use swarmcast_mpc::{MpcConfig, Nmpc};

use crate::neighbours::Neighbours;
use crate::prediction::{add_cvm_obstacles, fill_command};
use crate::robot_planner::{PlanInput, RobotPlanner, StepOutput};

/// A BVC robot.
pub struct BufferedVoronoi {
    mpc: Nmpc,
    /// The cell and deadlock rules.
    pub settings: BvcSettings,
    guide: GuideSettings,
    near: Neighbours,
    positions: Vec<[f64; 3]>,
}

impl BufferedVoronoi {
    /// A BVC robot of a team of `robots` among `obstacles` obstacles (room is reserved for them).
    pub fn new(cfg: MpcConfig, settings: BvcSettings, robots: usize, obstacles: usize) -> Self {
        Self {
            mpc: Nmpc::new(cfg, robots.saturating_sub(1), obstacles),
            settings,
            guide: GuideSettings::default(),
            near: Neighbours::new(robots, obstacles),
            positions: Vec::with_capacity(robots),
        }
    }

    /// The same robot, with cell faces and obstacles of only its `neighbourhood` (everyone by
    /// default).
    pub fn with_neighbourhood(mut self, neighbourhood: Neighbourhood) -> Self {
        self.near.settings = neighbourhood;
        self
    }

    /// The same robot, aiming round static obstacles as `guide` says (on by default; its
    /// right-hand rule is the predictive planners', BVC has its own in `settings`).
    pub fn with_guide(mut self, guide: GuideSettings) -> Self {
        self.guide = guide;
        self
    }

    /// The cell half-spaces (unit normal, offset in m) of robot `ego` among `positions`.
    pub fn cell(
        &self,
        positions: &[[f64; 3]],
        ego: usize,
        robot_radius_m: f64,
    ) -> Vec<([f64; 3], f64)> {
        let mut faces = Vec::with_capacity(positions.len());
        let buffer = robot_radius_m + self.settings.extra_buffer_m;
        cell_faces(
            positions.iter().copied(),
            ego,
            |_| buffer,
            self.settings.right_hand_rule_rad,
            |n, b| faces.push((n, b)),
        );
        faces
    }
}

/// Calls `face(a, b)` for the half-space aᵀp ≤ b of every robot j ≠ `ego`: the plane between the
/// two robots (rotated by `rotation_rad` about the vertical), moved towards the ego by `buffer(j)`
/// (m).
fn cell_faces(
    positions: impl Iterator<Item = [f64; 3]> + Clone,
    ego: usize,
    buffer: impl Fn(usize) -> f64,
    rotation_rad: f64,
    mut face: impl FnMut([f64; 3], f64),
) {
    let p = positions.clone().nth(ego).expect("ego index in range");
    let (sin, cos) = (-rotation_rad).sin_cos();
    for (j, q) in positions.enumerate() {
        if j == ego {
            continue;
        }
        let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
        let a = [d[0] / norm, d[1] / norm, d[2] / norm];
        // Clockwise about z (seen from above), so that both robots pass on their right.
        let a = [cos * a[0] - sin * a[1], sin * a[0] + cos * a[1], a[2]];
        let mid = [
            (p[0] + q[0]) / 2.0,
            (p[1] + q[1]) / 2.0,
            (p[2] + q[2]) / 2.0,
        ];
        face(a, a[0] * mid[0] + a[1] * mid[1] + a[2] * mid[2] - buffer(j));
    }
}

impl RobotPlanner for BufferedVoronoi {
    fn name(&self) -> String {
        "bvc".into()
    }

    fn plan(&mut self, input: &PlanInput<'_>, out: &mut StepOutput) {
        let memory = input.memory;
        let own = memory.robot(0, input.ego_index);
        let (p, v) = (own.position, own.velocity);
        let goal_m = input.observation.goal_m;
        let to_goal = [goal_m[0] - p[0], goal_m[1] - p[1], goal_m[2] - p[2]];
        let distance = (to_goal[0].powi(2) + to_goal[1].powi(2) + to_goal[2].powi(2)).sqrt();
        let speed = (v[0].powi(2) + v[1].powi(2) + v[2].powi(2)).sqrt();
        let radius_m = self.mpc.config().robot_radius_m;
        let obstacles = memory.obstacles();
        let goal_m = crate::guide::goal_for(&self.guide, radius_m, &input.state, goal_m, obstacles);
        let goal = if distance > 0.5 && speed < self.settings.deadlock_speed_mps {
            // Right of the goal direction, seen from above, 1 m out.
            let (ex, ey) = (to_goal[0] / distance, to_goal[1] / distance);
            [p[0] + 0.5 * ex + ey, p[1] + 0.5 * ey - ex, goal_m[2]]
        } else {
            goal_m
        };
        self.mpc.set_state_and_goal(&input.state, goal);
        self.mpc.clear_neighbours();
        let buffer = input.robot_radius_m + self.settings.extra_buffer_m;
        let horizon_s = self.mpc.config().horizon() as f64 * input.dt_s;
        self.near.select(memory, input.ego_index, horizon_s);
        // The ego first, then its neighbours in index order (the faces' order of a full team).
        self.positions.clear();
        self.positions
            .push(memory.robot(0, input.ego_index).position);
        self.positions.extend(
            self.near
                .robots
                .iter()
                .map(|&j| memory.robot(0, j).position),
        );
        // A neighbour of another radius r_j moves the plane by (r + r_j)/2 from the midpoint, so
        // that the two cells keep r + r_j between the centres (r for equal radii).
        let (near, observation) = (&self.near.robots, input.observation);
        let face_buffer = |index: usize| {
            let id = |q: usize| memory.robot_id(near[q]);
            let r_j = index
                .checked_sub(1)
                .and_then(|q| observation.robot_radius_m(id(q)));
            r_j.map_or(buffer, |r_j| {
                (input.robot_radius_m + r_j) / 2.0 + self.settings.extra_buffer_m
            })
        };
        let mpc = &mut self.mpc;
        cell_faces(
            self.positions.iter().copied(),
            0,
            face_buffer,
            self.settings.right_hand_rule_rad,
            |a, b| mpc.add_halfspace(a, b),
        );
        add_cvm_obstacles(&mut self.mpc, &self.near.obstacles, input.dt_s);
        let report = self.mpc.solve();
        fill_command(&self.mpc, &report, &mut out.command);
        out.solve = Some(report);
    }
}
