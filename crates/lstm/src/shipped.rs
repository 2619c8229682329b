//! The trained models shipped with swarmcast, compiled into the binary so that the planner works
//! from any folder (`cargo install` included). A model folder given by the user (`--model DIR`)
//! still takes precedence wherever one is accepted.

use std::sync::{Arc, OnceLock};

use serde::{Deserialize, Serialize};

use swarmcast_core::scenario::{PlantSpec, SensingSpec};

use crate::config::ModelConfig;
use crate::network::Network;
use crate::{LstmPredictor, ModelError};

/// One of the shipped models (`models/<name>/` in the repository).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShippedModel {
    /// The interaction-aware model of the paper, trained by the paper's recipe: a random start,
    /// two stages, their weight average. The reproduced baseline, and the default of robots
    /// that estimate their neighbours' states without much noise ([`ModelSource::default_for`]).
    Interaction,
    /// The same architecture started from the trained query-only model and fine-tuned with its
    /// neighbour encoders: more accurate on demonstration data, less robust in closed loop under
    /// sensing noise and latency (`docs/training.md`), hence the default only with the true
    /// states and the ideal plant ([`ModelSource::default_for`]).
    InteractionFromQueryOnly,
    /// The paper's query-only baseline ("simple RNN").
    QueryOnly,
    /// The interaction model trained on demonstrations flown with 200 ms latency and 0.05 m/s
    /// velocity disturbances (the non-ideal plant of `reproduce`): the default wherever the
    /// plant is not ideal ([`ModelSource::default_for`]).
    InteractionPlant,
    /// The interaction model started from the query-only one and trained on sensed inputs
    /// (half of the segments seen through 2 cm position noise and the Kalman filter): the
    /// default of robots whose positions are measured with noise ([`ModelSource::default_for`]).
    InteractionSensed,
}

macro_rules! model_file {
    ($dir:literal, $file:literal) => {
        include_bytes!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/",
            $dir,
            "/",
            $file
        ))
    };
}

impl ShippedModel {
    /// Every shipped model.
    pub const ALL: [ShippedModel; 5] = [
        ShippedModel::Interaction,
        ShippedModel::InteractionFromQueryOnly,
        ShippedModel::QueryOnly,
        ShippedModel::InteractionPlant,
        ShippedModel::InteractionSensed,
    ];

    /// The folder name in the repository (`interaction`, `interaction-from-query-only`,
    /// `query-only`, `interaction-d4`, `interaction-sensed`).
    pub fn name(self) -> &'static str {
        match self {
            ShippedModel::Interaction => "interaction",
            ShippedModel::InteractionFromQueryOnly => "interaction-from-query-only",
            ShippedModel::QueryOnly => "query-only",
            ShippedModel::InteractionPlant => "interaction-d4",
            ShippedModel::InteractionSensed => "interaction-sensed",
        }
    }

    /// The model of folder name `name`, if it is a shipped one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Its `model.safetensors` bytes.
    pub fn weights(self) -> &'static [u8] {
        match self {
            ShippedModel::Interaction => model_file!("interaction", "model.safetensors"),
            ShippedModel::InteractionFromQueryOnly => {
                model_file!("interaction-from-query-only", "model.safetensors")
            }
            ShippedModel::QueryOnly => model_file!("query-only", "model.safetensors"),
            ShippedModel::InteractionPlant => model_file!("interaction-d4", "model.safetensors"),
            ShippedModel::InteractionSensed => {
                model_file!("interaction-sensed", "model.safetensors")
            }
        }
    }

    /// Its `config.json` text.
    pub fn config_json(self) -> &'static str {
        let bytes: &'static [u8] = match self {
            ShippedModel::Interaction => model_file!("interaction", "config.json"),
            ShippedModel::InteractionFromQueryOnly => {
                model_file!("interaction-from-query-only", "config.json")
            }
            ShippedModel::QueryOnly => model_file!("query-only", "config.json"),
            ShippedModel::InteractionPlant => model_file!("interaction-d4", "config.json"),
            ShippedModel::InteractionSensed => model_file!("interaction-sensed", "config.json"),
        };
        std::str::from_utf8(bytes).expect("shipped config.json is UTF-8")
    }

    /// The network, parsed and packed once per process.
    pub fn network(self) -> Result<&'static Network, ModelError> {
        self.cached().as_ref().map(|n| &**n).map_err(Clone::clone)
    }

    /// The parsed network, shared.
    fn cached(self) -> &'static Result<Arc<Network>, ModelError> {
        static CACHE: [OnceLock<Result<Arc<Network>, ModelError>>; 5] = [
            OnceLock::new(),
            OnceLock::new(),
            OnceLock::new(),
            OnceLock::new(),
            OnceLock::new(),
        ];
        let index = Self::ALL.iter().position(|m| *m == self).expect("listed");
        CACHE[index].get_or_init(|| {
            let file = format!("(shipped) models/{}/model.safetensors", self.name());
            let config = ModelConfig::from_json_str(
                self.config_json(),
                &format!("(shipped) models/{}/config.json", self.name()),
            )?;
            Network::from_bytes(self.weights(), &file, config).map(Arc::new)
        })
    }

    /// A predictor on this model (every predictor of a process shares its weights).
    pub fn predictor(self) -> Result<LstmPredictor, ModelError> {
        let network = self.cached().as_ref().map_err(Clone::clone)?;
        Ok(LstmPredictor::shared(Arc::clone(network)))
    }
}

/// Position noise (std per axis, m) from which [`ModelSource::default_for`] picks the model
/// trained on sensed inputs: on `test-10-10` at 1 s the paper recipe's model is 13 % better at
/// 1 mm (0.271 against 0.310 m), the sensed one 7 % better at 2 mm and 56 % at 2 cm.
pub const SENSED_MODEL_MIN_NOISE_M: f64 = 0.002;

/// Where a model comes from: a shipped one by name, or a folder holding `model.safetensors` and
/// `config.json`. Written as text, a shipped name (`interaction`, `interaction-from-query-only`,
/// `query-only`, `interaction-d4`, `interaction-sensed`) is the shipped model and anything else
/// is a folder path.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum ModelSource {
    /// A model compiled into the binary.
    Shipped(ShippedModel),
    /// A model folder on disk.
    Dir(std::path::PathBuf),
}

impl Default for ModelSource {
    /// The shipped interaction-aware model of the paper's recipe: the one-robot API's default,
    /// whose observations are the caller's estimates (for a world known to be simulated with
    /// exact states, [`ModelSource::default_for`] picks per world).
    fn default() -> Self {
        ModelSource::Shipped(ShippedModel::Interaction)
    }
}

impl ModelSource {
    /// The shipped default for a robot that senses its world as `sensing` says and flies the
    /// plant `plant`: each shipped model where it was measured best (`docs/training.md`,
    /// "Which model a robot flies by default"):
    /// - a non-ideal plant (command latency, velocity disturbances): `interaction-d4`, trained
    ///   on demonstrations flown with such a plant (200 ms, 0.05 m/s);
    /// - positions measured with noise of at least [`SENSED_MODEL_MIN_NOISE_M`]:
    ///   `interaction-sensed`, trained on such estimates;
    /// - any other estimated state (fainter noise, Kalman-filtered velocities of exact positions,
    ///   dropped samples; the robot runtime's case): `interaction`, the paper recipe's model,
    ///   the least sensitive to its inputs' small errors;
    /// - the true states and the ideal plant: `interaction-from-query-only`, the most accurate on
    ///   clean states.
    pub fn default_for(sensing: &SensingSpec, plant: &PlantSpec) -> Self {
        ModelSource::Shipped(if !plant.is_ideal() {
            ShippedModel::InteractionPlant
        } else if sensing.position_std_m >= SENSED_MODEL_MIN_NOISE_M {
            ShippedModel::InteractionSensed
        } else if !sensing.is_perfect() {
            ShippedModel::Interaction
        } else {
            ShippedModel::InteractionFromQueryOnly
        })
    }

    /// Every model [`ModelSource::default_for`] can give.
    pub const WORLD_DEFAULTS: [ShippedModel; 4] = [
        ShippedModel::InteractionFromQueryOnly,
        ShippedModel::Interaction,
        ShippedModel::InteractionSensed,
        ShippedModel::InteractionPlant,
    ];

    /// Reads the text form (see the type's docs).
    pub fn parse(text: &str) -> Self {
        match ShippedModel::from_name(text) {
            Some(m) => ModelSource::Shipped(m),
            None => ModelSource::Dir(text.into()),
        }
    }

    /// The network (a shipped one is parsed once per process).
    pub fn network(&self) -> Result<Network, ModelError> {
        match self {
            ModelSource::Shipped(m) => m.network().cloned(),
            ModelSource::Dir(dir) => Network::load_dir(dir),
        }
    }

    /// A predictor on this model.
    pub fn predictor(&self) -> Result<LstmPredictor, ModelError> {
        match self {
            ModelSource::Shipped(m) => m.predictor(),
            ModelSource::Dir(dir) => Ok(LstmPredictor::new(Network::load_dir(dir)?)),
        }
    }

    /// A label for tables: the shipped name or the folder's last component.
    pub fn label(&self) -> String {
        match self {
            ModelSource::Shipped(m) => m.name().to_string(),
            ModelSource::Dir(dir) => dir.file_name().map_or_else(
                || dir.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            ),
        }
    }
}

impl std::fmt::Display for ModelSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModelSource::Shipped(m) => write!(f, "{} (shipped)", m.name()),
            ModelSource::Dir(dir) => write!(f, "{}", dir.display()),
        }
    }
}

impl Serialize for ModelSource {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ModelSource::Shipped(m) => s.serialize_str(m.name()),
            ModelSource::Dir(dir) => s.serialize_str(&dir.display().to_string()),
        }
    }
}

impl<'de> Deserialize<'de> for ModelSource {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(ModelSource::parse(&String::deserialize(d)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_models_load_and_match_their_folders() {
        for model in ShippedModel::ALL {
            let network = model.network().unwrap();
            let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../models")
                .join(model.name());
            let from_disk = Network::load_dir(&dir).unwrap();
            assert_eq!(network.config, from_disk.config, "{}", model.name());
            assert_eq!(ShippedModel::from_name(model.name()), Some(model));
        }
        assert_eq!(
            ShippedModel::Interaction.network().unwrap().config.kind,
            crate::ModelKind::Interaction
        );
    }

    #[test]
    fn non_finite_weights_and_absurd_configs_are_refused() {
        let model = ShippedModel::Interaction;
        let config = || ModelConfig::from_json_str(model.config_json(), "c.json").unwrap();
        let mut bytes = model.weights().to_vec();
        let n = bytes.len();
        bytes[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
        let err = Network::from_bytes(&bytes, "m.safetensors", config())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("m.safetensors") && err.contains("finite"),
            "{err}"
        );
        for (from, to, field) in [
            ("\"history\": 20", "\"history\": 1000000000000", "history"),
            ("\"horizon\": 20", "\"horizon\": 0", "horizon"),
            ("\"dt_s\": 0.05", "\"dt_s\": -1.0", "dt_s"),
            (
                "\"decoder_hidden\": 128",
                "\"decoder_hidden\": 100000",
                "decoder_hidden",
            ),
        ] {
            let text = model.config_json().replace(from, to);
            assert_ne!(text, model.config_json(), "{from} not found");
            let err = ModelConfig::from_json_str(&text, "c.json")
                .unwrap_err()
                .to_string();
            assert!(err.contains("c.json") && err.contains(field), "{err}");
        }
    }

    #[test]
    fn sources_parse_names_and_paths() {
        assert_eq!(
            ModelSource::parse("query-only"),
            ModelSource::Shipped(ShippedModel::QueryOnly)
        );
        assert_eq!(
            ModelSource::parse("models/query-only"),
            ModelSource::Dir("models/query-only".into())
        );
        let err = ModelSource::parse("/nonexistent/model")
            .predictor()
            .unwrap_err();
        assert!(err.to_string().contains("/nonexistent/model"), "{err}");
    }
}
