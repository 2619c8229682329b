//! The open-loop MPC predictor (`open-loop-mpc-cvm`): a privileged reference for prediction.
//! Each query robot's own NMPC is solved with its **true goal** (which no real observer knows),
//! the other robots predicted at constant velocity, obstacles at constant velocity; its plan is
//! the prediction. (The paper's reference, the demonstrating planner's own plan, needs plans
//! logged in the data set: `open-loop-mpc` in `swarmcast-eval`'s prediction evaluation.) The attitude of the query is not observable and is taken as level.

use swarmcast_core::model::State;
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::world::Vec3;
use swarmcast_mpc::{MpcConfig, Nmpc};

use crate::prediction::{add_cvm_obstacles, constant_velocity};

/// Open-loop MPC prediction with privileged goals.
pub struct OpenLoopMpcPredictor {
    mpc: Nmpc,
    goals: Vec<Vec3>,
}

impl OpenLoopMpcPredictor {
    /// A predictor whose NMPC uses `cfg`.
    pub fn new(cfg: MpcConfig, robots: usize, obstacles: usize) -> Self {
        Self {
            mpc: Nmpc::new(cfg, robots, obstacles),
            goals: Vec::new(),
        }
    }

    /// Gives the true goals of every robot (privileged information) for the next prediction,
    /// indexed like the memory's robots.
    pub fn set_goals(&mut self, goals: &[Vec3]) {
        self.goals.clear();
        self.goals.extend_from_slice(goals);
    }
}

impl Predictor for OpenLoopMpcPredictor {
    fn name(&self) -> String {
        "open-loop-mpc-cvm".into()
    }

    fn predict(
        &mut self,
        memory: &ObservationMemory,
        _ego: usize,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    ) {
        let dt = memory.dt_s;
        let n_mpc = self.mpc.config().horizon();
        for (qi, &q) in queries.iter().enumerate() {
            let r = memory.robot(0, q);
            let x0 = State::from([
                r.position[0],
                r.position[1],
                r.position[2],
                r.velocity[0],
                r.velocity[1],
                r.velocity[2],
                0.0,
                0.0,
            ]);
            self.mpc.set_state_and_goal(&x0, self.goals[q]);
            self.mpc.clear_neighbours();
            for j in (0..memory.robots()).filter(|&j| j != q) {
                let other = memory.robot(0, j);
                self.mpc.add_robot(
                    (1..=n_mpc).map(|k| constant_velocity(&other.position, &other.velocity, k, dt)),
                );
            }
            add_cvm_obstacles(&mut self.mpc, memory.obstacles(), dt);
            // A fresh solve per query: the warm start of one robot means nothing for the next.
            self.mpc.reset();
            self.mpc.solve();
            let plan = self.mpc.plan();
            for k in 0..horizon {
                out[qi * horizon + k] = plan[k.min(plan.len() - 1)];
            }
        }
    }
}
