//! Rust errors as Python exceptions, with the Rust message unchanged: bad input (a scenario, a
//! model, a data set, a setting, an observation) raises `ValueError`; a file that cannot be read
//! raises `OSError`; anything else `RuntimeError`.

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::PyErr;
use swarmcast_core::observation::ObservationError;
use swarmcast_core::scenario::ScenarioError;
use swarmcast_data::dataset::DatasetError;
use swarmcast_eval::EvalError;
use swarmcast_lstm::ModelError;
use swarmcast_planners::BuildError;

/// A `ValueError` with `message`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// The exception for a scenario error.
pub fn scenario(e: ScenarioError) -> PyErr {
    match e {
        ScenarioError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => value_error(e.to_string()),
    }
}

/// The exception for an evaluation error. An option the library names by its Rust field is
/// named by the Python keyword that sets it.
pub fn eval(e: EvalError) -> PyErr {
    match e {
        EvalError::Scenario(e) => scenario(e),
        EvalError::BadOption(o) => {
            let keyword = match o.option.as_str() {
                "world_m" => "world_size",
                other => other,
            };
            value_error(format!("{keyword}: {}", o.reason))
        }
        e if e.is_bad_input() => value_error(e.to_string()),
        e => PyRuntimeError::new_err(e.to_string()),
    }
}

/// The exception for a controller that could not be built.
pub fn build(e: BuildError) -> PyErr {
    value_error(e.to_string())
}

/// The exception for a model that could not be loaded.
pub fn model(e: ModelError) -> PyErr {
    value_error(e.to_string())
}

/// The exception for a refused observation.
pub fn observation(e: ObservationError) -> PyErr {
    value_error(e.to_string())
}

/// The exception for a data set that could not be read.
pub fn dataset(e: DatasetError) -> PyErr {
    value_error(e.to_string())
}
