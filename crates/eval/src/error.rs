//! One error type for the experiments, that says whether the input was at fault.

use swarmcast_core::scenario::ScenarioError;
use swarmcast_data::dataset::DatasetError;
use swarmcast_io::OutputError;
use swarmcast_lstm::ModelError;
use swarmcast_planners::BuildError;

/// Why an experiment could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// An option is out of range or inconsistent (the option's field is named).
    #[error(transparent)]
    BadOption(#[from] swarmcast_core::OptionError),
    /// A scenario or planner-settings file (or generator) is unusable.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A model folder is unusable.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A data set is unusable.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// A robot could not be built from its settings.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// An output could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// An input file is unusable (the message names the file and why).
    #[error("{0}")]
    Input(String),
    /// A run went numerically wrong (a non-finite state or command); says where.
    #[error("{0}")]
    Diverged(String),
    /// Training failed.
    #[cfg(feature = "learn")]
    #[error(transparent)]
    Learn(#[from] swarmcast_learn::LearnError),
}

impl EvalError {
    /// True when the input (an option, a file, a model, a data set) is at fault, not the machine.
    pub fn is_bad_input(&self) -> bool {
        match self {
            EvalError::BadOption(_)
            | EvalError::Scenario(_)
            | EvalError::Model(_)
            | EvalError::Dataset(_)
            | EvalError::Build(_)
            | EvalError::Input(_) => true,
            EvalError::Output(_) | EvalError::Diverged(_) => false,
            #[cfg(feature = "learn")]
            EvalError::Learn(e) => e.is_bad_input(),
        }
    }
}

/// Results of this crate.
pub type Result<T, E = EvalError> = std::result::Result<T, E>;

/// A [`EvalError::BadOption`] naming the field `option`.
pub fn bad_option(option: &str, reason: impl std::fmt::Display) -> EvalError {
    EvalError::BadOption(swarmcast_core::OptionError::new(option, reason))
}

impl From<swarmcast_core::settings::SettingError> for EvalError {
    /// A refused `KEY=VALUE` setting, as the option `settings[KEY]`.
    fn from(e: swarmcast_core::settings::SettingError) -> Self {
        bad_option(&format!("settings[{}]", e.key), e.reason)
    }
}

/// The option field that `error` names and why it was refused, wherever the experiment's layers
/// wrap it: an [`OptionError`](swarmcast_core::OptionError), alone, in an [`EvalError`] or in a
/// learning error, or a refused setting (as the option `settings[KEY]`).
pub fn option_field(error: &(dyn std::error::Error + 'static)) -> Option<(String, String)> {
    let option = |o: &swarmcast_core::OptionError| Some((o.option.clone(), o.reason.clone()));
    if let Some(s) = error.downcast_ref::<swarmcast_core::settings::SettingError>() {
        return Some((format!("settings[{}]", s.key), s.reason.clone()));
    }
    match error.downcast_ref::<EvalError>() {
        Some(EvalError::BadOption(o)) => return option(o),
        #[cfg(feature = "learn")]
        Some(EvalError::Learn(swarmcast_learn::LearnError::Option(o))) => return option(o),
        _ => {}
    }
    #[cfg(feature = "learn")]
    if let Some(swarmcast_learn::LearnError::Option(o)) = error.downcast_ref() {
        return option(o);
    }
    error.downcast_ref().and_then(option)
}

/// True when `error` — any error of the experiment's layers, wherever it sits in a chain — says
/// the input (an option, a setting, a file, a model, a data set, an output folder that may not
/// be used) is at fault, not the machine: a command line exits 2 for it.
pub fn is_bad_input(error: &(dyn std::error::Error + 'static)) -> bool {
    use swarmcast_io::run_folder::RunFolderError;
    if let Some(e) = error.downcast_ref::<EvalError>() {
        return e.is_bad_input();
    }
    #[cfg(feature = "learn")]
    if let Some(e) = error.downcast_ref::<swarmcast_learn::LearnError>() {
        return e.is_bad_input();
    }
    error
        .downcast_ref::<swarmcast_core::OptionError>()
        .is_some()
        || error
            .downcast_ref::<swarmcast_core::settings::SettingError>()
            .is_some()
        || error.downcast_ref::<ScenarioError>().is_some()
        || error.downcast_ref::<DatasetError>().is_some()
        || error.downcast_ref::<ModelError>().is_some()
        || error.downcast_ref::<BuildError>().is_some()
        || error
            .downcast_ref::<RunFolderError>()
            .is_some_and(|e| !matches!(e, RunFolderError::Output(_)))
}
