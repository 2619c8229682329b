//! What one NMPC solves with: the file settings (`swarmcast_core::config::MpcSettings`, the
//! `[planner.mpc]` table) joined with the vehicle model, the robot's radius and the world box,
//! which come from the scenario or the robot's config and are not part of the settings.

use swarmcast_core::model::VehicleModel;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::world::{WorldBox, DEFAULT_ROBOT_RADIUS_M};

pub use swarmcast_core::config::{
    ConstraintMode, FaultInjection, MpcSettings, Sigmoid, Weights, MAX_HORIZON,
};

/// Everything that defines one robot's NMPC.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcConfig {
    /// Horizon, margins, weights, potentials and solver limits.
    pub settings: MpcSettings,
    /// Vehicle model (its Δt is the stage length).
    pub model: VehicleModel,
    /// Robot radius r (m).
    pub robot_radius_m: f64,
    /// Box the robot's centre must stay in (the world shrunk by r is used).
    pub world: WorldBox,
}

impl Default for MpcConfig {
    /// The paper's settings, the Bebop 2 at Δt = 0.05 s, r = 0.4 m, the 10 × 10 × 3 m world.
    fn default() -> Self {
        Self::new(
            MpcSettings::default(),
            VehicleModel::default(),
            DEFAULT_ROBOT_RADIUS_M,
            WorldBox::default(),
        )
    }
}

impl MpcConfig {
    /// `settings` for a robot of radius `robot_radius_m` (m) flying `model` in `world`.
    pub fn new(
        settings: MpcSettings,
        model: VehicleModel,
        robot_radius_m: f64,
        world: WorldBox,
    ) -> Self {
        Self {
            settings,
            model,
            robot_radius_m,
            world,
        }
    }

    /// The NMPC of `scenario`'s robots: its `[planner.mpc]` table with its vehicle, Δt, robot
    /// radius and world.
    pub fn for_scenario(scenario: &Scenario) -> Self {
        Self::new(
            scenario.planner.mpc.clone(),
            scenario.vehicle_model(),
            scenario.robot_radius_m,
            scenario.world,
        )
    }

    /// The defaults with these settings.
    pub fn with_settings(settings: MpcSettings) -> Self {
        Self {
            settings,
            ..Self::default()
        }
    }

    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.settings.horizon
    }

    /// The same NMPC with its faults (if any) drawn from a seed of robot `robot`'s own.
    pub fn for_robot(mut self, robot: u64) -> Self {
        let faults = &mut self.settings.fault_injection;
        *faults = faults.map(|f| f.for_robot(robot));
        self
    }

    /// The same NMPC with the slack weights times `refine_penalty_scale`: the softened problem of
    /// the refinement rounds.
    pub fn softened(&self) -> Self {
        Self {
            settings: self.settings.softened(),
            ..self.clone()
        }
    }
}
