//! Team specifications: one planner family for every robot, optionally `K` robots of another
//! family (the mixed teams of the paper's Table II), written `cvm` or `cvm+bvc:2`.

use std::sync::Arc;

use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::TeamPlanner;
use swarmcast_lstm::{LstmPredictor, ModelSource};
use swarmcast_planners::{
    latency_compensated_name, Centralized, Decentralized, PlannerKind, RobotController,
};

use crate::error::{bad_option, Result};

/// A team: a family for every robot, optionally with `K` robots of another family.
#[derive(Clone, Debug)]
pub struct TeamSpec {
    /// Family of most robots.
    pub kind: PlannerKind,
    /// Family and count of the mixed-in robots.
    pub mix: Option<(PlannerKind, usize)>,
    /// The learned predictor, loaded once when an `rnn` robot is part of the team.
    pub model: Option<Arc<LstmPredictor>>,
    /// Where that model came from.
    pub model_source: Option<ModelSource>,
    /// The cvm and rnn robots compensate the plant's command latency (they plan from their
    /// state predicted through their own commands in flight).
    pub compensate_latency: bool,
}

impl TeamSpec {
    /// The centralized planner.
    pub const CENTRALIZED: Self = Self {
        kind: PlannerKind::Centralized,
        mix: None,
        model: None,
        model_source: None,
        compensate_latency: false,
    };

    /// Every robot of family `kind` (an `rnn` team needs [`TeamSpec::with_model`]).
    pub fn uniform(kind: PlannerKind) -> Self {
        Self {
            kind,
            ..Self::CENTRALIZED
        }
    }

    /// Parses `name` (`cvm`, `cvm+bvc:2`) and an optional separate mix (`bvc:2`); no model is
    /// loaded.
    pub fn parse(name: &str, mix: Option<&str>) -> Result<Self> {
        let (base, inline) = match name.split_once('+') {
            Some((b, m)) => (b, Some(m)),
            None => (name, None),
        };
        let kind: PlannerKind = base.parse().map_err(|e| bad_option("planner", e))?;
        let mix_text = match (inline, mix) {
            (Some(_), Some(_)) => {
                return Err(bad_option(
                    "mix",
                    format!("planner `{name}` already has a mix; give no second one"),
                ))
            }
            (a, b) => a.or(b),
        };
        let mix = match mix_text {
            None => None,
            Some(text) => {
                let (family, count) = text.split_once(':').ok_or_else(|| {
                    bad_option(
                        "mix",
                        format!("expected FAMILY:COUNT such as bvc:2, got `{text}`"),
                    )
                })?;
                let family: PlannerKind = family.parse().map_err(|e| bad_option("mix", e))?;
                let count: usize = count
                    .parse()
                    .map_err(|_| bad_option("mix", format!("`{count}` is not a robot count")))?;
                if let Some(k) = [kind, family].into_iter().find(|k| k.communicates()) {
                    return Err(bad_option(
                        "mix",
                        format!("the {k} planner communicates and cannot be mixed"),
                    ));
                }
                Some((family, count))
            }
        };
        Ok(Self {
            kind,
            mix,
            ..Self::CENTRALIZED
        })
    }

    /// [`TeamSpec::parse`], then the model from `model` (default: the shipped default,
    /// [`ModelSource::default`]) when an `rnn` robot is part of the team. Every world flies
    /// the same model; each robot tells it the world it is in (its scenario's `[sensing]` and
    /// `[plant]`).
    pub fn parse_with_model(
        name: &str,
        mix: Option<&str>,
        model: Option<&ModelSource>,
    ) -> Result<Self> {
        Self::parse(name, mix)?.with_model(model.cloned().unwrap_or_default())
    }

    /// The model and its source that the team's `rnn` robots fly.
    pub fn model_for(&self) -> Option<(&Arc<LstmPredictor>, &ModelSource)> {
        self.model.as_ref().zip(self.model_source.as_ref())
    }

    /// Loads `source` if an `rnn` robot is part of the team (otherwise keeps nothing).
    pub fn with_model(mut self, source: ModelSource) -> Result<Self> {
        if self.needs_model() {
            self.model = Some(Arc::new(source.predictor()?));
            self.model_source = Some(source);
        }
        Ok(self)
    }

    /// Sets [`TeamSpec::compensate_latency`].
    pub fn with_latency_compensation(mut self, on: bool) -> Self {
        self.compensate_latency = on;
        self
    }

    /// The same team with `k` robots of `family` mixed in.
    pub fn with_mix(mut self, family: PlannerKind, k: usize) -> Self {
        self.mix = (k > 0).then_some((family, k));
        self
    }

    /// True when an `rnn` robot is part of the team.
    pub fn needs_model(&self) -> bool {
        self.kind.needs_model() || self.mix.is_some_and(|(f, _)| f.needs_model())
    }

    /// Name for tables (`cvm`, `cvm+bvc:2`; `… (latency-compensated)` with compensation).
    pub fn name(&self) -> String {
        let base = match self.mix {
            None => self.kind.name().to_string(),
            Some((family, k)) => format!("{}+{}:{k}", self.kind.name(), family.name()),
        };
        let compensated = self.compensate_latency
            && (self.kind.predicts() || self.mix.is_some_and(|(f, _)| f.predicts()));
        if compensated {
            latency_compensated_name(&base)
        } else {
            base
        }
    }

    /// Which robots run the mixed-in family: `k` indices spread evenly over the team
    /// (⌊j·n/k⌋ for j = 0…k−1).
    pub fn mixed_robots(n: usize, k: usize) -> Vec<usize> {
        (0..k.min(n)).map(|j| j * n / k.max(1)).collect()
    }

    /// Builds the team planner for `scenario`. `parallel` lets decentralized robots plan on
    /// several threads within a step (off when episodes already run in parallel, and for timing).
    pub fn build(&self, scenario: &Scenario, parallel: bool) -> Result<Box<dyn TeamPlanner>> {
        if self.kind.communicates() {
            let simultaneous = self.kind == PlannerKind::SharedPlans;
            return Ok(Box::new(Centralized::for_scenario(scenario, simultaneous)));
        }
        let n = scenario.robots.len();
        let mixed = match self.mix {
            Some((_, k)) if k > n => {
                return Err(bad_option(
                    "mix",
                    format!("{k} robots requested but the scenario has {n}"),
                ))
            }
            Some((_, k)) => Self::mixed_robots(n, k),
            None => Vec::new(),
        };
        let latency = if self.compensate_latency {
            scenario.plant.command_delay_steps
        } else {
            0
        };
        let robots = (0..n)
            .map(|i| {
                let kind = match self.mix {
                    Some((family, _)) if mixed.contains(&i) => family,
                    _ => self.kind,
                };
                let mut builder = RobotController::builder(i as u64, kind).scenario(scenario);
                if kind.predicts() {
                    builder = builder.latency_compensation_steps(latency);
                }
                if kind.needs_model() {
                    let model = self.model_for().map(|(m, _)| &**m).ok_or_else(|| {
                        bad_option("model", "an rnn team needs a model (TeamSpec::with_model)")
                    })?;
                    builder = builder.lstm(model.clone());
                }
                Ok(builder.build()?)
            })
            .collect::<Result<Vec<_>>>()?;
        let team = Decentralized::new(robots);
        Ok(Box::new(if parallel { team } else { team.sequential() }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmcast_lstm::ShippedModel;

    fn swap(sensing: &str) -> Scenario {
        let text = format!(
            "name = \"swap\"\n[[robots]]\nstart_m = [-2.0, 0.0, 1.2]\ngoal_m = [2.0, 0.0, 1.2]\n\
             [[robots]]\nstart_m = [2.0, 0.0, 1.2]\ngoal_m = [-2.0, 0.0, 1.2]\n{sensing}"
        );
        Scenario::from_toml_str(&text, "swap.toml").unwrap()
    }

    #[test]
    fn every_world_flies_the_default_told_its_world_and_a_given_model_is_flown() {
        let (clean, noisy) = (swap(""), swap("[sensing]\nposition_std_m = 0.02\n"));
        let team = TeamSpec::parse_with_model("rnn", None, None).unwrap();
        assert_eq!(
            team.model_for().unwrap().1,
            &ModelSource::Shipped(ShippedModel::InteractionConditioned)
        );
        assert!(team.build(&clean, false).is_ok() && team.build(&noisy, false).is_ok());
        let given = ModelSource::Shipped(ShippedModel::Interaction);
        let team = TeamSpec::parse_with_model("rnn", None, Some(&given)).unwrap();
        assert_eq!(team.model_for().unwrap().1, &given);
        // Teams without an rnn robot load no model at all.
        let cvm = TeamSpec::parse_with_model("cvm", None, None).unwrap();
        assert!(cvm.model_for().is_none());
    }
}
