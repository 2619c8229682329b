//! `--set KEY=VALUE`, and the flags laid over a library's options by their field names.

use clap::Args;
use serde::de::DeserializeOwned;
use serde::Serialize;
use swarmcast_core::settings::{overlay, Assignment, SettingError};

/// `--set KEY=VALUE`: any field of the scenario (or of the command's options) by its path.
/// It serializes to nothing: the settings are laid over options after their flags.
#[derive(Args, Debug, Clone, Default, Serialize)]
pub struct SetArgs {
    /// Sets a field by its dotted path, as a line of a scenario (or options) file would
    /// (repeatable), e.g. `--set sensing.dropout_probability=0.1` (see docs/guide/scenarios.md).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    #[serde(skip)]
    pub settings: Vec<String>,
}

impl SetArgs {
    /// The settings, each parsed as `KEY=VALUE`.
    pub fn assignments(&self) -> Result<Vec<Assignment>, SettingError> {
        self.settings.iter().map(|t| Assignment::parse(t)).collect()
    }
}

/// `base` with the flags `flags` (fields named as `T`'s) and then `set` laid over it, checked
/// by `T`'s own deserialization.
pub fn options<T: Serialize + DeserializeOwned>(
    base: &T,
    flags: &impl Serialize,
    set: &SetArgs,
) -> Result<T, SettingError> {
    overlay(base, flags, &set.assignments()?)
}
