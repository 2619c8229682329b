//! A robot's configuration as a file or a binding gives it: the vehicle, the control period and
//! the world, and the planner as a tagged table that carries only the settings of that planner.
//! A communicating planner (`centralized`, `shared-plans`) cannot be written in it.

use serde::{Deserialize, Deserializer, Serialize};
use swarmcast_core::config::{BvcSettings, GuideSettings, MpcSettings};
use swarmcast_core::model::VehicleSpec;
use swarmcast_core::neighbourhood::Neighbourhood;
use swarmcast_core::world::{WorldBox, DEFAULT_ROBOT_RADIUS_M};
use swarmcast_lstm::{Condition, ModelSource, Products};

use crate::PlannerKind;

/// A robot's whole configuration. Every field has a default: the paper's planner (`rnn` on the
/// shipped default model), the Bebop 2 at Δt = 0.05 s, r = 0.4 m, the paper's 10 × 10 × 3 m
/// world and NMPC, no latency compensation.
/// ```toml
/// dt_s = 0.05
/// robot_radius_m = 0.4
/// latency_compensation_steps = 0
/// [vehicle]
/// type = "bebop2"
/// [world]
/// min_m = [-5.0, -5.0, 0.0]
/// max_m = [5.0, 5.0, 3.0]
/// [planner]
/// kind = "rnn"                 # rnn | cvm | bvc | go-to-goal
/// model = "interaction-conditioned"   # rnn only: a shipped model or a folder
/// products = "bf16"            # rnn only: f32 or bf16 products (default: the model's)
/// [planner.mpc]
/// horizon = 20
/// max_solve_time_s = 0.02      # a wall-clock cap for real-time use
/// [planner.guide]
/// right_hand_turn_rad = 0.3
/// [planner.neighbourhood]      # who it predicts and plans against
/// radius_m = 12.0
/// max_robots = 5
/// ```
/// `planner = "cvm"` is short for a `[planner]` table of that kind with its defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct RobotConfig {
    /// The planner and its own settings.
    pub planner: RobotPlannerConfig,
    /// Vehicle model.
    pub vehicle: VehicleSpec,
    /// Control period Δt (s); the vehicle model's step and the model's sampling time.
    pub dt_s: f64,
    /// Robot radius r (m).
    pub robot_radius_m: f64,
    /// The box the robot must stay in (m).
    pub world: WorldBox,
    /// Steps of command latency to compensate: plan from the own state predicted through the
    /// commands still in flight. 0 = off; the cvm and rnn planners (and your own) use it, the
    /// others refuse it.
    pub latency_compensation_steps: usize,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            planner: RobotPlannerConfig::Rnn(RnnSettings::default()),
            vehicle: VehicleSpec::default(),
            dt_s: 0.05,
            robot_radius_m: DEFAULT_ROBOT_RADIUS_M,
            world: WorldBox::default(),
            latency_compensation_steps: 0,
        }
    }
}

impl RobotConfig {
    /// The defaults with `planner`.
    pub fn with_planner(planner: RobotPlannerConfig) -> Self {
        Self {
            planner,
            ..Self::default()
        }
    }
}

/// A per-robot planner with the settings it uses, tagged by `kind`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
#[non_exhaustive]
pub enum RobotPlannerConfig {
    /// NMPC against neighbours predicted by the learned interaction-aware LSTM (the paper's).
    Rnn(RnnSettings),
    /// NMPC against neighbours predicted at constant velocity.
    Cvm(PredictiveSettings),
    /// NMPC inside a buffered Voronoi cell.
    Bvc(BvcRobotSettings),
    /// Saturated feedback to the goal, no collision avoidance (a reference).
    GoToGoal(GoToGoalSettings),
}

// Each planner's settings repeat the tables they share rather than flatten a common struct:
// serde's `flatten` cannot be combined with `deny_unknown_fields`, and a misspelt key must be
// refused.

/// The `rnn` planner's settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct RnnSettings {
    /// The learned model: a shipped name or a folder.
    pub model: ModelSource,
    /// The world the robot predicts in, as it knows it: whether its observations are filter
    /// estimates, their position noise, the plant's command latency. A conditioned model reads
    /// it (`swarmcast_lstm::condition`); [`crate::RobotBuilder::scenario`] sets it from the
    /// scenario's `[sensing]` and `[plant]`. Default: the true states and the ideal plant.
    pub condition: Condition,
    /// NMPC settings.
    pub mpc: MpcSettings,
    /// Where it aims (round static obstacles, the right-hand rule).
    pub guide: GuideSettings,
    /// The robots and obstacles it predicts and plans against, and those its learned
    /// predictor encodes around each predicted robot.
    pub neighbourhood: Neighbourhood,
    /// Its predictor's products (`swarmcast_lstm::Products`), `f32` or `bf16`, where not as the
    /// model's `config.json` says (the shipped models: `bf16`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub products: Option<Products>,
}

/// The `cvm` planner's settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct PredictiveSettings {
    /// NMPC settings.
    pub mpc: MpcSettings,
    /// Where it aims (round static obstacles, the right-hand rule).
    pub guide: GuideSettings,
    /// The robots and obstacles it predicts and plans against.
    pub neighbourhood: Neighbourhood,
}

/// The `bvc` planner's settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct BvcRobotSettings {
    /// NMPC settings.
    pub mpc: MpcSettings,
    /// Where it aims round static obstacles (its own right-hand rule is `bvc`'s).
    pub guide: GuideSettings,
    /// The cell and deadlock rules.
    pub bvc: BvcSettings,
    /// The robots and obstacles whose cell faces and constraints it plans with.
    pub neighbourhood: Neighbourhood,
}

/// The `go-to-goal` planner has no settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoToGoalSettings {}

impl Default for RobotPlannerConfig {
    /// `rnn` with its defaults.
    fn default() -> Self {
        Self::Rnn(RnnSettings::default())
    }
}

impl RobotPlannerConfig {
    /// `kind` with its defaults; `None` for a communicating planner, which is not per robot.
    pub fn of_kind(kind: PlannerKind) -> Option<Self> {
        Some(match kind {
            PlannerKind::Rnn => Self::Rnn(RnnSettings::default()),
            PlannerKind::Cvm => Self::Cvm(PredictiveSettings::default()),
            PlannerKind::Bvc => Self::Bvc(BvcRobotSettings::default()),
            PlannerKind::GoToGoal => Self::GoToGoal(GoToGoalSettings {}),
            PlannerKind::Centralized | PlannerKind::SharedPlans => return None,
        })
    }

    /// The planner family.
    pub fn kind(&self) -> PlannerKind {
        match self {
            Self::Rnn(_) => PlannerKind::Rnn,
            Self::Cvm(_) => PlannerKind::Cvm,
            Self::Bvc(_) => PlannerKind::Bvc,
            Self::GoToGoal(_) => PlannerKind::GoToGoal,
        }
    }

    /// `kind` keeping the NMPC, guide and neighbourhood settings these have in common with it
    /// (`None` for a communicating planner).
    pub fn with_kind(&self, kind: PlannerKind) -> Option<Self> {
        let mut other = Self::of_kind(kind)?;
        if let (Some((mpc, guide, near)), Some((m, g, n))) =
            (self.mpc_parts(), other.mpc_parts_mut())
        {
            (*m, *g, *n) = (mpc.clone(), *guide, *near);
        }
        Some(other)
    }

    /// The NMPC settings, for the planners that have an NMPC.
    pub fn mpc(&self) -> Option<&MpcSettings> {
        self.mpc_parts().map(|(mpc, _, _)| mpc)
    }

    /// The NMPC, guide and neighbourhood settings of an MPC-based planner.
    pub(crate) fn mpc_parts(&self) -> Option<(&MpcSettings, &GuideSettings, &Neighbourhood)> {
        match self {
            Self::Rnn(s) => Some((&s.mpc, &s.guide, &s.neighbourhood)),
            Self::Cvm(s) => Some((&s.mpc, &s.guide, &s.neighbourhood)),
            Self::Bvc(s) => Some((&s.mpc, &s.guide, &s.neighbourhood)),
            Self::GoToGoal(_) => None,
        }
    }

    /// The same, to change.
    pub(crate) fn mpc_parts_mut(
        &mut self,
    ) -> Option<(&mut MpcSettings, &mut GuideSettings, &mut Neighbourhood)> {
        match self {
            Self::Rnn(s) => Some((&mut s.mpc, &mut s.guide, &mut s.neighbourhood)),
            Self::Cvm(s) => Some((&mut s.mpc, &mut s.guide, &mut s.neighbourhood)),
            Self::Bvc(s) => Some((&mut s.mpc, &mut s.guide, &mut s.neighbourhood)),
            Self::GoToGoal(_) => None,
        }
    }
}

/// The `[planner]` table as written: its kind and whichever settings are given. Read as a plain
/// struct (not a buffered tagged enum), so that an error deep in a table keeps its field path.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    kind: PlannerKind,
    model: Option<ModelSource>,
    condition: Option<Condition>,
    products: Option<Products>,
    mpc: Option<MpcSettings>,
    guide: Option<GuideSettings>,
    neighbourhood: Option<Neighbourhood>,
    bvc: Option<BvcSettings>,
}

impl Table {
    /// The planner of `kind` with the given settings; a setting it does not have is named.
    fn planner(self) -> Result<RobotPlannerConfig, String> {
        let kind = self.kind;
        let mut planner = RobotPlannerConfig::of_kind(kind).ok_or_else(|| not_per_robot(kind))?;
        let refuse = |field: &str| format!("`{field}`: a {kind} robot has no such setting");
        match planner.mpc_parts_mut() {
            Some((mpc, guide, near)) => {
                *mpc = self.mpc.unwrap_or_default();
                *guide = self.guide.unwrap_or_default();
                *near = self.neighbourhood.unwrap_or_default();
            }
            None if self.mpc.is_some() => return Err(refuse("mpc")),
            None if self.guide.is_some() => return Err(refuse("guide")),
            None if self.neighbourhood.is_some() => return Err(refuse("neighbourhood")),
            None => {}
        }
        match &mut planner {
            RobotPlannerConfig::Rnn(rnn) => {
                rnn.model = self.model.unwrap_or_default();
                rnn.condition = self.condition.unwrap_or_default();
                rnn.products = self.products;
            }
            _ if self.model.is_some() => return Err(refuse("model")),
            _ if self.condition.is_some() => return Err(refuse("condition")),
            _ if self.products.is_some() => return Err(refuse("products")),
            _ => {}
        }
        match &mut planner {
            RobotPlannerConfig::Bvc(s) => s.bvc = self.bvc.unwrap_or_default(),
            _ if self.bvc.is_some() => return Err(refuse("bvc")),
            _ => {}
        }
        Ok(planner)
    }
}

/// Why `kind` cannot be a robot's planner (a communicating planner plans the whole team).
pub fn not_per_robot(kind: PlannerKind) -> String {
    format!("`{kind}` plans the whole team with shared plans; a robot flies rnn, cvm, bvc or go-to-goal")
}

impl<'de> Deserialize<'de> for RobotPlannerConfig {
    /// A `[planner]` table tagged by `kind`, or a planner's name alone (its defaults).
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        struct Either;
        impl<'de> serde::de::Visitor<'de> for Either {
            type Value = RobotPlannerConfig;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a planner name (rnn, cvm, bvc, go-to-goal) or a table with `kind`")
            }
            fn visit_str<E: Error>(self, name: &str) -> Result<Self::Value, E> {
                let kind: PlannerKind = name.parse().map_err(E::custom)?;
                RobotPlannerConfig::of_kind(kind).ok_or_else(|| E::custom(not_per_robot(kind)))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<Self::Value, A::Error> {
                let table = Table::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                table.planner().map_err(A::Error::custom)
            }
        }
        deserializer.deserialize_any(Either)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_planner_is_a_tagged_table_or_a_name_and_only_per_robot_planners_are_accepted() {
        let text = "[planner]\nkind = \"bvc\"\n[planner.mpc]\nhorizon = 15\n[planner.bvc]\nextra_buffer_m = 0.05\n";
        let config: RobotConfig = toml::from_str(text).unwrap();
        let RobotPlannerConfig::Bvc(bvc) = &config.planner else {
            panic!("{config:?}")
        };
        assert_eq!((bvc.mpc.horizon, bvc.bvc.extra_buffer_m), (15, 0.05));
        let back: RobotConfig = toml::from_str(&toml::to_string(&config).unwrap()).unwrap();
        assert_eq!(back, config);
        let short: RobotConfig = toml::from_str("planner = \"cvm\"").unwrap();
        assert_eq!(
            short.planner,
            RobotPlannerConfig::of_kind(PlannerKind::Cvm).unwrap()
        );
        let refused = |text: &str| toml::from_str::<RobotConfig>(text).unwrap_err().to_string();
        // A setting of another planner is an unknown field, named.
        assert!(
            refused("[planner]\nkind = \"cvm\"\nmodel = \"interaction\"\n").contains("`model`")
        );
        assert!(
            refused("[planner]\nkind = \"go-to-goal\"\n[planner.mpc]\nhorizon = 3\n")
                .contains("`mpc`")
        );
        assert!(refused("planner = \"centralized\"").contains("whole team"));
        assert!(refused("[planner]\nkind = \"shared-plans\"\n").contains("shared-plans"));
        assert!(refused("planer = \"bvc\"").contains("planer"));
        // JSON (Python's dicts, the robot processes' options) reads the same.
        let json: RobotConfig = serde_json::from_str(r#"{"planner": {"kind": "bvc", "mpc": {"horizon": 15}, "bvc": {"extra_buffer_m": 0.05}}}"#).unwrap();
        assert_eq!(json, config);
    }

    #[test]
    fn changing_the_kind_keeps_the_shared_settings() {
        let mut rnn = RnnSettings::default();
        rnn.mpc.horizon = 12;
        rnn.guide.right_hand_turn_rad = 0.0;
        let cvm = RobotPlannerConfig::Rnn(rnn)
            .with_kind(PlannerKind::Cvm)
            .unwrap();
        assert_eq!(cvm.kind(), PlannerKind::Cvm);
        assert_eq!(cvm.mpc().unwrap().horizon, 12);
        assert!(cvm.with_kind(PlannerKind::Centralized).is_none());
    }
}
