//! Where scenarios come from: a built-in family (instance k of seed s is reproducible) or one
//! file, with optional overrides of the plant, the planner settings and the solver's wall-clock
//! cap.

use std::path::Path;

use serde::{Deserialize, Serialize};
use swarmcast_core::config::PlannerSettings;
use swarmcast_core::scenario::{
    FormationSize, Generator, PlantSpec, RandomGoalsSize, Scenario, ScenarioError, SensingSpec,
};
use swarmcast_core::settings::{apply_all, Assignment};

use crate::error::{bad_option, Result};

/// The four planning scenarios of the paper's Table I.
pub const TABLE_ONE: [Generator; 4] = [
    Generator::SymmetricSwap,
    Generator::AsymmetricSwap,
    Generator::PairwiseSwap,
    Generator::RandomMoving,
];

/// Overrides applied to every instance of a source.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Overrides {
    /// Another plant instead of the scenario's own.
    pub plant: Option<PlantSpec>,
    /// Other sensing (motion-capture noise, Kalman-filtered velocities) instead of the scenario's.
    pub sensing: Option<SensingSpec>,
    /// Other planner settings instead of the scenario's `[planner]` table.
    pub planner: Option<PlannerSettings>,
    /// A wall-clock cap per NMPC solve (s), for real-time-like runs; `None` keeps the settings'
    /// own (no cap by default: deterministic results).
    pub solve_time_cap_s: Option<f64>,
    /// Fraction of NMPC solves made to fail on purpose (seeded by the scenario instance and the
    /// robot), to exercise the fallbacks; `None` or 0: none.
    pub solver_fault_probability: Option<f64>,
    /// Another respawn look-ahead of the walkers (s, the scenario's
    /// `obstacle_respawn_lookahead_s`).
    pub respawn_lookahead_s: Option<f64>,
    /// Another turn of the decentralized robots' right-hand rule (rad,
    /// `GuideSettings::right_hand_turn_rad`; 0: the paper's planners), applied over any planner
    /// settings.
    pub right_hand_turn_rad: Option<f64>,
    /// Any other field of the scenario, set by its dotted path (`sensing.dropout_probability`,
    /// `planner.mpc.horizon`) after the overrides above, in order.
    pub settings: Vec<Assignment>,
}

impl Overrides {
    /// The paper's planners: the decentralized robots' right-hand rule off, over any planner
    /// settings. `reproduce` and the model selection fly them, so that their tables and the
    /// chosen model stay the paper recipe's.
    pub fn paper_planners() -> Self {
        Self {
            right_hand_turn_rad: Some(0.0),
            ..Self::default()
        }
    }

    /// Checks every override against the scenario format's ranges; the error names the field
    /// (`overrides.plant.velocity_noise_std_mps`, `overrides.solver_fault_probability`). The settings are checked
    /// against a scenario by [`ScenarioSource::check`].
    pub fn check(&self) -> Result<()> {
        if let Some(plant) = &self.plant {
            plant.check().map_err(|(field, reason)| {
                bad_option(&format!("overrides.plant.{field}"), reason)
            })?;
        }
        if let Some(sensing) = &self.sensing {
            sensing.check().map_err(|(field, reason)| {
                bad_option(&format!("overrides.sensing.{field}"), reason)
            })?;
        }
        if let Some(cap) = self.solve_time_cap_s {
            if !(cap.is_finite() && cap > 0.0 && cap <= MAX_SOLVE_TIME_CAP_S) {
                return Err(bad_option(
                    "overrides.solve_time_cap_s",
                    format!("must be in (0, {MAX_SOLVE_TIME_CAP_S}] s, got {cap}"),
                ));
            }
        }
        if let Some(p) = self.solver_fault_probability {
            if !(0.0..=1.0).contains(&p) {
                return Err(bad_option(
                    "overrides.solver_fault_probability",
                    format!("must be a fraction in [0, 1], got {p}"),
                ));
            }
        }
        if let Some(s) = self.respawn_lookahead_s {
            swarmcast_core::scenario::check_respawn_lookahead(s)
                .map_err(|reason| bad_option("overrides.respawn_lookahead_s", reason))?;
        }
        if let Some(turn) = self.right_hand_turn_rad {
            let guide = swarmcast_core::config::GuideSettings {
                right_hand_turn_rad: turn,
                ..Default::default()
            };
            guide
                .check()
                .map_err(|(_, reason)| bad_option("overrides.right_hand_turn_rad", reason))?;
        }
        Ok(())
    }
}

/// Longest accepted wall-clock cap of one NMPC solve (s).
pub const MAX_SOLVE_TIME_CAP_S: f64 = 60.0;

/// The size settings of a built-in family (`--robots`, `--obstacles`, `--world-size`); `None`
/// keeps the family's default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Size {
    /// Robots (`random-goals`, `circle`, `city-block`).
    pub robots: Option<usize>,
    /// Moving obstacles (`random-goals`).
    pub obstacles: Option<usize>,
    /// Side of the square world (m, `random-goals`).
    pub world_m: Option<u32>,
}

/// A built-in family or a file, with overrides.
#[derive(Clone, Debug)]
pub struct ScenarioSource {
    origin: Origin,
    overrides: Overrides,
}

#[derive(Clone, Debug)]
enum Origin {
    Builtin(Generator),
    File(Box<Scenario>),
}

impl ScenarioSource {
    /// A built-in family.
    pub fn builtin(generator: Generator) -> Self {
        Self {
            origin: Origin::Builtin(generator),
            overrides: Overrides::default(),
        }
    }

    /// One scenario (the same for every instance).
    pub fn scenario(scenario: Scenario) -> Self {
        Self {
            origin: Origin::File(Box::new(scenario)),
            overrides: Overrides::default(),
        }
    }

    /// Resolves a scenario argument: a path ending in `.toml` (or an existing file) is read;
    /// anything else must be a built-in name. `size` sets the counts (and world) of the families
    /// that have them and is refused for any other scenario.
    pub fn resolve(arg: &str, size: Size) -> Result<Self> {
        let source = if arg.ends_with(".toml") || Path::new(arg).is_file() {
            Self::scenario(Scenario::from_toml_file(Path::new(arg))?)
        } else {
            Self::builtin(Generator::from_name(arg)?)
        };
        source.with_size(size)
    }

    /// Sets the robot count of `random-goals`, `circle` and `city-block`, and the obstacle count
    /// and world size of `random-goals`, each checked against what the family can place.
    pub fn with_size(mut self, size: Size) -> Result<Self> {
        if size == Size::default() {
            return Ok(self);
        }
        let label = self.base_label();
        let refuse = |field: &str| Err(bad_option(field, format!("is not a setting of `{label}`")));
        match &mut self.origin {
            Origin::Builtin(Generator::RandomGoals(current)) => {
                *current = RandomGoalsSize::new(
                    size.robots.unwrap_or(current.robots()),
                    size.obstacles.unwrap_or(current.obstacles()),
                    size.world_m.unwrap_or(current.world_m()),
                )?;
            }
            Origin::Builtin(Generator::Circle(current) | Generator::CityBlock(current)) => {
                if size.obstacles.is_some() {
                    return refuse("obstacles");
                }
                if size.world_m.is_some() {
                    return refuse("world_m");
                }
                if let Some(r) = size.robots {
                    *current = FormationSize::new(r)?;
                }
            }
            _ => {
                return refuse(if size.robots.is_some() {
                    "robots"
                } else if size.obstacles.is_some() {
                    "obstacles"
                } else {
                    "world_m"
                })
            }
        }
        Ok(self)
    }

    /// Applies `overrides` to every instance (fields left `None` keep the current ones).
    pub fn with_overrides(mut self, overrides: &Overrides) -> Self {
        if overrides.plant.is_some() {
            self.overrides.plant = overrides.plant;
        }
        if overrides.sensing.is_some() {
            self.overrides.sensing = overrides.sensing;
        }
        if overrides.planner.is_some() {
            self.overrides.planner = overrides.planner.clone();
        }
        if overrides.solve_time_cap_s.is_some() {
            self.overrides.solve_time_cap_s = overrides.solve_time_cap_s;
        }
        if overrides.solver_fault_probability.is_some() {
            self.overrides.solver_fault_probability = overrides.solver_fault_probability;
        }
        if overrides.respawn_lookahead_s.is_some() {
            self.overrides.respawn_lookahead_s = overrides.respawn_lookahead_s;
        }
        if overrides.right_hand_turn_rad.is_some() {
            self.overrides.right_hand_turn_rad = overrides.right_hand_turn_rad;
        }
        self.overrides
            .settings
            .extend(overrides.settings.iter().cloned());
        self
    }

    /// Every instance with this plant instead of the scenario's own.
    pub fn with_plant(mut self, plant: PlantSpec) -> Self {
        self.overrides.plant = Some(plant);
        self
    }

    /// The overrides in force.
    pub fn overrides(&self) -> &Overrides {
        &self.overrides
    }

    fn base_label(&self) -> String {
        match &self.origin {
            Origin::Builtin(g) => g.name().to_string(),
            Origin::File(s) => s.name.clone(),
        }
    }

    /// Label for tables (overrides are named: `symmetric-swap (noise 0.05 m/s, delay 2)`,
    /// `… (sensing 0.02 m, dropout 0.1)`).
    pub fn label(&self) -> String {
        let mut label = self.base_label();
        if let Some(p) = self.overrides.plant.filter(|p| !p.is_ideal()) {
            label = format!(
                "{label} (noise {} m/s, delay {})",
                p.velocity_noise_std_mps, p.command_delay_steps
            );
        }
        if let Some(s) = self.overrides.sensing.filter(|s| !s.is_perfect()) {
            label = format!(
                "{label} (sensing {} m, dropout {})",
                s.position_std_m, s.dropout_probability
            );
        }
        if !self.overrides.settings.is_empty() {
            let settings: Vec<String> = self
                .overrides
                .settings
                .iter()
                .map(|a| format!("{}={}", a.key, a.value))
                .collect();
            label = format!("{label} ({})", settings.join(", "));
        }
        label
    }

    /// Instance `k` under `seed`, with the overrides applied.
    pub fn instance(&self, k: u64, seed: u64) -> Scenario {
        let mut scenario = match &self.origin {
            Origin::Builtin(g) => g.generate(k, seed),
            Origin::File(s) => (**s).clone(),
        };
        if let Some(plant) = self.overrides.plant {
            scenario.plant = plant;
        }
        if let Some(sensing) = self.overrides.sensing {
            scenario.sensing = sensing;
        }
        if let Some(planner) = &self.overrides.planner {
            scenario.planner = planner.clone();
        }
        if let Some(cap) = self.overrides.solve_time_cap_s {
            scenario.planner.mpc.max_solve_time_s = Some(cap);
        }
        if let Some(lookahead) = self.overrides.respawn_lookahead_s {
            scenario.obstacle_respawn_lookahead_s = lookahead;
        }
        if let Some(turn) = self.overrides.right_hand_turn_rad {
            scenario.planner.guide.right_hand_turn_rad = turn;
        }
        if let Some(p) = self.overrides.solver_fault_probability.filter(|p| *p > 0.0) {
            scenario.planner.mpc.fault_injection = Some(swarmcast_core::config::FaultInjection {
                probability: p,
                // 63 bits: a scenario that carries it still writes to TOML (i64 integers).
                seed: (swarmcast_core::rng::label_hash(&scenario.name) ^ seed) >> 1,
            });
        }
        // `check` refuses settings that do not apply; unchecked ones that fail are left out.
        if self.overrides.settings.is_empty() {
            return scenario;
        }
        apply_all(&scenario, &self.overrides.settings).unwrap_or(scenario)
    }

    /// Checks the overrides against the scenario format's ranges (the field is named).
    /// Call it before flying a source's instances: [`ScenarioSource::instance`] leaves out
    /// settings that do not apply.
    pub fn check(&self) -> Result<()> {
        self.overrides.check()?;
        let scenario = if self.overrides.settings.is_empty() {
            self.instance(0, 0)
        } else {
            // The settings applied here, where a refusal is reported (`instance` leaves them out).
            let mut unset = self.clone();
            unset.overrides.settings.clear();
            apply_all(&unset.instance(0, 0), &self.overrides.settings)?
        };
        scenario.validate("(overrides)").map_err(|e| match e {
            ScenarioError::Invalid { field, reason, .. } => bad_option(&field, reason),
            other => other.into(),
        })
    }
}

/// The built-in scenarios, the planners and the shipped models, one per line with what it is
/// (`swarmcast scenarios`).
pub fn catalogue() -> String {
    let mut text = String::from("Built-in scenarios:\n");
    for generator in Generator::ALL {
        text += &format!("  {:<16} {}\n", generator.name(), generator.about());
    }
    text += "  (random-goals, circle and city-block take a size: robots, obstacles, world side)\n";
    text += "\nPlanners:\n";
    for kind in swarmcast_planners::PlannerKind::ALL {
        text += &format!("  {:<16} {}\n", kind.name(), kind.about());
    }
    text += "\nShipped models (a name, or a model folder):\n";
    for model in swarmcast_lstm::ShippedModel::ALL {
        text += &format!("  {}\n", model.name());
    }
    text
}
