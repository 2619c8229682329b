//! A robot's neighbourhood in its own memory: the other robots and the obstacles it predicts and
//! plans against (see [`swarmcast_core::neighbourhood`]).

use swarmcast_core::neighbourhood::{Candidate, Neighbourhood, Role, Selector};
use swarmcast_core::observation::ObstacleObservation;
use swarmcast_core::predict::ObservationMemory;

/// A robot's neighbourhood with its reusable buffers.
#[derive(Clone, Debug)]
pub struct Neighbours {
    /// The settings.
    pub settings: Neighbourhood,
    selector: Selector,
    /// Memory indices of the robots of the last selection, ascending (never the ego).
    pub robots: Vec<usize>,
    obstacle_indices: Vec<usize>,
    /// The obstacles of the last selection, in memory order.
    pub obstacles: Vec<ObstacleObservation>,
}

impl Neighbours {
    /// Everyone, with room for `robots` and `obstacles`.
    pub fn new(robots: usize, obstacles: usize) -> Self {
        Self {
            settings: Neighbourhood::everyone(),
            selector: Selector::default(),
            robots: Vec::with_capacity(robots),
            obstacle_indices: Vec::with_capacity(obstacles),
            obstacles: Vec::with_capacity(obstacles),
        }
    }

    /// Selects the robots (never `ego`) and obstacles around robot `ego` of `memory`, both in
    /// memory order, for a horizon of `horizon_s` seconds.
    pub fn select(&mut self, memory: &ObservationMemory, ego: usize, horizon_s: f64) {
        let (selector, settings) = (&mut self.selector, &self.settings);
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
            &mut self.robots,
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
            &mut self.obstacle_indices,
        );
        self.obstacles.clear();
        self.obstacles
            .extend(self.obstacle_indices.iter().map(|&o| memory.obstacles()[o]));
    }
}
