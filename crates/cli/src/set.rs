//! `--set KEY=VALUE`: a field of the scenario, or of a command's options, by its dotted path.

use clap::Args;
use swarmcast_core::settings::{Assignment, SettingError};

/// `--set KEY=VALUE`: any field of the scenario (or of the command's options) by its path.
#[derive(Args, Debug, Clone, Default)]
pub struct SetArgs {
    /// Sets a field by its dotted path, as a line of a scenario file would (repeatable), e.g.
    /// `--set sensing.dropout_probability=0.1`, `--set planner.mpc.right_hand_turn_rad=0`,
    /// `--set obstacle_respawn_lookahead_s=2` (see docs/guide/scenarios.md).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub settings: Vec<String>,
}

impl SetArgs {
    /// The settings, each parsed as `KEY=VALUE`.
    pub fn assignments(&self) -> std::result::Result<Vec<Assignment>, SettingError> {
        assignments(&self.settings)
    }
}

/// Each `--set` as `KEY=VALUE`.
pub fn assignments(texts: &[String]) -> std::result::Result<Vec<Assignment>, SettingError> {
    texts.iter().map(|text| Assignment::parse(text)).collect()
}
