//! The error of an option that is out of range or inconsistent, in the library's own words.

/// An option of a library call that cannot be used, named as the library names it: the field of
/// the options type (`instances`, `input_noise.fraction`, `world_m`). Front ends translate the
/// name into their own language (the command line into its flags); the library never speaks of
/// flags.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{option}: {reason}")]
pub struct OptionError {
    /// The option's field name.
    pub option: String,
    /// What is wrong with its value, and the valid range where there is one.
    pub reason: String,
}

impl OptionError {
    /// An error naming `option` with `reason`.
    pub fn new(option: impl Into<String>, reason: impl std::fmt::Display) -> Self {
        OptionError {
            option: option.into(),
            reason: reason.to_string(),
        }
    }
}
