//! A robot's neighbourhood in its own memory: the other robots and the obstacles it predicts and
//! plans against (see [`swarmcast_core::neighbourhood`]).

use swarmcast_core::neighbourhood::{Candidate, Neighbourhood, Role, Selector};
use swarmcast_core::predict::ObservationMemory;

/// Writes the memory indices of the robots (never `ego`) and obstacles in the neighbourhood of
/// robot `ego`, both ascending, for a horizon of `horizon_s` seconds.
pub fn select_neighbours(
    selector: &mut Selector,
    settings: &Neighbourhood,
    memory: &ObservationMemory,
    ego: usize,
    horizon_s: f64,
    robots: &mut Vec<usize>,
    obstacles: &mut Vec<usize>,
) {
    let own = memory.robot(0, ego);
    let (centre, centre_velocity) = (own.position, own.velocity);
    selector.select(
        settings,
        Role::PlannedRobots,
        centre,
        centre_velocity,
        horizon_s,
        (0..memory.robots()).filter(|&j| j != ego).map(|j| {
            let r = memory.robot(0, j);
            Candidate {
                index: j,
                position_m: r.position,
                velocity_mps: r.velocity,
            }
        }),
        robots,
    );
    selector.select(
        settings,
        Role::PlannedObstacles,
        centre,
        centre_velocity,
        horizon_s,
        memory
            .obstacles()
            .iter()
            .enumerate()
            .map(|(o, ob)| Candidate {
                index: o,
                position_m: ob.position,
                velocity_mps: ob.velocity,
            }),
        obstacles,
    );
}
