//! The trained models shipped with swarmcast, compiled into the binary so that the planner works
//! from any folder (`cargo install` included). A model folder given by the user (`--model DIR`)
//! still takes precedence wherever one is accepted.

use std::sync::{Arc, OnceLock};

use serde::{Deserialize, Serialize};

use crate::config::ModelConfig;
use crate::network::Network;
use crate::{LstmPredictor, ModelError};

/// One of the shipped models (`crates/lstm/models/<name>/`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShippedModel {
    /// The default everywhere: the interaction-aware network conditioned on its world
    /// ([`crate::condition`]) and trained over true states, Kalman estimates of positions with
    /// 0.1 mm to 4 cm of noise, and demonstrations flown with 200 ms of command latency, with its
    /// per-step blend with constant velocity ([`crate::calibration`]). Each robot tells it the
    /// world it flies in (its `[sensing]` and `[plant]`).
    InteractionConditioned,
    /// The interaction-aware model of the paper, trained by the paper's recipe (a random start,
    /// two stages, their weight average): the reproduced baseline of `reproduce`.
    Interaction,
    /// The default distilled into half its layer sizes (32 / 32 / 64 / 32), for large teams:
    /// it predicts in about a third of the default's time at a few per cent more error, told
    /// the world as the default is.
    InteractionFast,
}

macro_rules! model_file {
    ($dir:literal, $file:literal) => {
        include_bytes!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/models/",
            $dir,
            "/",
            $file
        ))
    };
}

impl ShippedModel {
    /// Every shipped model, the default first.
    pub const ALL: [ShippedModel; 3] = [
        ShippedModel::InteractionConditioned,
        ShippedModel::Interaction,
        ShippedModel::InteractionFast,
    ];

    /// The folder name (`interaction-conditioned`, `interaction`, `interaction-fast`).
    pub fn name(self) -> &'static str {
        match self {
            ShippedModel::InteractionConditioned => "interaction-conditioned",
            ShippedModel::Interaction => "interaction",
            ShippedModel::InteractionFast => "interaction-fast",
        }
    }

    /// The model of folder name `name`, if it is a shipped one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The shipped names, comma-separated (for messages).
    pub fn names() -> String {
        Self::ALL.map(|m| m.name()).join(", ")
    }

    /// Its `model.safetensors` bytes.
    pub fn weights(self) -> &'static [u8] {
        match self {
            ShippedModel::InteractionConditioned => {
                model_file!("interaction-conditioned", "model.safetensors")
            }
            ShippedModel::Interaction => model_file!("interaction", "model.safetensors"),
            ShippedModel::InteractionFast => {
                model_file!("interaction-fast", "model.safetensors")
            }
        }
    }

    /// Its `config.json` text.
    pub fn config_json(self) -> &'static str {
        let bytes: &'static [u8] = match self {
            ShippedModel::InteractionConditioned => {
                model_file!("interaction-conditioned", "config.json")
            }
            ShippedModel::Interaction => model_file!("interaction", "config.json"),
            ShippedModel::InteractionFast => model_file!("interaction-fast", "config.json"),
        };
        std::str::from_utf8(bytes).expect("shipped config.json is UTF-8")
    }

    /// The network, parsed and packed once per process.
    pub fn network(self) -> Result<&'static Network, ModelError> {
        self.cached().as_ref().map(|n| &**n).map_err(Clone::clone)
    }

    /// The parsed network, shared.
    fn cached(self) -> &'static Result<Arc<Network>, ModelError> {
        static CACHE: [OnceLock<Result<Arc<Network>, ModelError>>; ShippedModel::ALL.len()] =
            [const { OnceLock::new() }; ShippedModel::ALL.len()];
        let index = Self::ALL.iter().position(|m| *m == self).expect("listed");
        CACHE[index].get_or_init(|| {
            let file = format!("(shipped) {}/model.safetensors", self.name());
            let config = ModelConfig::from_json_str(
                self.config_json(),
                &format!("(shipped) {}/config.json", self.name()),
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

/// Where a model comes from: a shipped one by name, or a folder holding `model.safetensors` and
/// `config.json`. Written as text, a shipped name is the shipped model and anything else must be
/// an existing folder ([`ModelSource::parse`]).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum ModelSource {
    /// A model compiled into the binary.
    Shipped(ShippedModel),
    /// A model folder on disk.
    Dir(std::path::PathBuf),
}

impl Default for ModelSource {
    /// The shipped default, `interaction-conditioned`, for every robot in every world: the
    /// command line, the library's builder, Python and the robot processes all fly it unless
    /// told otherwise.
    fn default() -> Self {
        ModelSource::Shipped(ShippedModel::InteractionConditioned)
    }
}

impl ModelSource {
    /// Reads the text form: a shipped name, else an existing folder. Anything else (a typo of
    /// a shipped name, a folder that does not exist) is an error that lists the shipped names.
    pub fn parse(text: &str) -> Result<Self, ModelError> {
        if let Some(m) = ShippedModel::from_name(text) {
            return Ok(ModelSource::Shipped(m));
        }
        let path = std::path::Path::new(text);
        if path.is_dir() {
            Ok(ModelSource::Dir(path.into()))
        } else {
            Err(ModelError::Unknown {
                name: text.to_string(),
                shipped: ShippedModel::names(),
            })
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
        ModelSource::parse(&String::deserialize(d)?).map_err(serde::de::Error::custom)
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
                .join("models")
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
        // The default's calibration needs a row per horizon step, its threshold a sane size.
        let text = ShippedModel::InteractionConditioned.config_json();
        for (edit, field) in [
            (
                (|v: &mut serde_json::Value| {
                    v["step_calibration"]["coefficients"]
                        .as_array_mut()
                        .unwrap()
                        .pop();
                }) as fn(&mut serde_json::Value),
                "step_calibration.coefficients",
            ),
            (
                |v| v["conditioning"]["exact_below_m"] = serde_json::json!(1.0),
                "conditioning.exact_below_m",
            ),
        ] {
            let mut value: serde_json::Value = serde_json::from_str(text).unwrap();
            edit(&mut value);
            let err = ModelConfig::from_json_str(&value.to_string(), "c.json")
                .unwrap_err()
                .to_string();
            assert!(err.contains("c.json") && err.contains(field), "{err}");
        }
    }

    #[test]
    fn sources_parse_names_and_folders_and_refuse_anything_else() {
        assert_eq!(
            ModelSource::parse("interaction").unwrap(),
            ModelSource::Shipped(ShippedModel::Interaction)
        );
        assert_eq!(
            ModelSource::default(),
            ModelSource::parse("interaction-conditioned").unwrap()
        );
        let folder = concat!(env!("CARGO_MANIFEST_DIR"), "/models/interaction");
        assert_eq!(
            ModelSource::parse(folder).unwrap(),
            ModelSource::Dir(folder.into())
        );
        // A typo is neither a shipped name nor a folder: the error lists the shipped names.
        let err = ModelSource::parse("interacton").unwrap_err().to_string();
        assert!(
            err.contains("`interacton`") && err.contains("interaction-conditioned, interaction"),
            "{err}"
        );
        // A folder that lacks the files names the file.
        let empty = std::env::temp_dir();
        let err = ModelSource::parse(empty.to_str().unwrap())
            .unwrap()
            .predictor()
            .unwrap_err();
        assert!(err.to_string().contains("config.json"), "{err}");
    }
}
