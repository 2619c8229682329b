//! Reading TOML input files (scenarios, planner settings) with errors that name the file, the
//! line and the field.

/// Why a scenario could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    // The reason is part of the message, not a `source`: error chains would print it twice.
    #[error("{file}: cannot read: {reason}")]
    Io {
        /// File path.
        file: String,
        /// Underlying error.
        reason: std::io::Error,
    },
    /// The TOML is malformed or does not match the schema.
    #[error("{file}: {message}")]
    Parse {
        /// File path.
        file: String,
        /// One-line reason, with the line and the offending field.
        message: String,
    },
    /// A field holds a value that cannot be used.
    #[error("{file}: field `{field}`: {reason}")]
    Invalid {
        /// File path (or generator name).
        file: String,
        /// Dotted path of the field, e.g. `robots[2].start_m`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Unknown built-in scenario name.
    #[error(
        "unknown scenario `{0}` (run `swarmcast scenarios` for the list, or pass a .toml file)"
    )]
    UnknownName(String),
}

/// Parses TOML text into `T`, with an error that names `file`, the line and the offending field.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &str,
) -> Result<T, ScenarioError> {
    toml::from_str(text).map_err(|e| {
        // The line number and the line itself, so that the field is named even when the
        // message is about a value.
        let line = e
            .span()
            .map(|s| {
                let start = s.start.min(text.len());
                let number = text[..start].matches('\n').count() + 1;
                let source = text.lines().nth(number - 1).unwrap_or("").trim();
                if source.is_empty() || source.len() > 120 {
                    format!("line {number}: ")
                } else {
                    format!("line {number} (`{source}`): ")
                }
            })
            .unwrap_or_default();
        ScenarioError::Parse {
            file: file.to_string(),
            message: format!("{line}{}", e.message().trim().replace('\n', " ")),
        }
    })
}
