//! One episode's output files, as `run`, `arena` and the reports write them.

use std::path::Path;

use swarmcast_core::episode::Episode;

use crate::{json::write_json, npz::write_episode_npz, plot, OutputError};

/// Writes `DIR/episode.npz`, `DIR/metrics.json`, `DIR/trajectories.png` (and `DIR/replay.gif`
/// with `gif`), each to a temporary name first.
pub fn write_episode_outputs(out: &Path, episode: &Episode, gif: bool) -> Result<(), OutputError> {
    write_episode_npz(&out.join("episode.npz"), &episode.log)?;
    write_json(&out.join("metrics.json"), &episode.metrics)?;
    plot::write_trajectory_png(&out.join("trajectories.png"), &episode.log, &episode.world)?;
    if gif {
        plot::write_replay_gif(&out.join("replay.gif"), &episode.log, &episode.world, 4)?;
    }
    Ok(())
}
