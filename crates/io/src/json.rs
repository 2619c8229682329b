//! JSON outputs (metrics, summaries, benchmarks), written atomically.

use std::path::Path;

use serde::Serialize;

use crate::atomic::write_bytes_atomic;
use crate::OutputError;

/// Serialises `value` as pretty JSON into `path`, atomically. Non-finite floats become `null`.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), OutputError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| OutputError::Format {
        file: path.display().to_string(),
        reason: e.to_string(),
    })?;
    text.push('\n');
    write_bytes_atomic(path, text.as_bytes())
}
