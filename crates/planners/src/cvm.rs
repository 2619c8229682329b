//! The constant-velocity predictor (Kamel et al. 2017; the paper's "CVM"): each neighbour keeps its
//! latest observed velocity over the horizon.

use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::world::Vec3;

use crate::prediction::constant_velocity;

/// Constant-velocity prediction from the newest observation.
#[derive(Clone, Copy, Debug, Default)]
pub struct ConstantVelocityPredictor;

impl Predictor for ConstantVelocityPredictor {
    fn name(&self) -> String {
        "cvm".into()
    }

    fn predict(
        &mut self,
        memory: &ObservationMemory,
        _ego: usize,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    ) {
        for (q, &robot) in queries.iter().enumerate() {
            let r = memory.robot(0, robot);
            for k in 1..=horizon {
                out[q * horizon + k - 1] =
                    constant_velocity(&r.position, &r.velocity, k, memory.dt_s);
            }
        }
    }
}
