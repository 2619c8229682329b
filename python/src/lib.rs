//! # swarmcast (Python)
//!
//! The `swarmcast._swarmcast` extension module: thin bindings over the Rust library — scenarios
//! (module `scenario`), episodes and evaluations (`run`), the one-robot API (`robot`), the
//! learned predictor (`predictor`) and motion-capture tracking with the Bebop command convention
//! (`tracking`). No second implementation: every call goes to the same
//! functions the `swarmcast` command line uses. The `swarmcast` Python package
//! (`python/swarmcast/__init__.py`) re-exports these and adds the `Episode` record.
#![warn(missing_docs)]

mod convert;
mod errors;
mod predictor;
mod python_predictor;
mod robot;
mod run;
mod scenario;
mod tracking;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _swarmcast(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<robot::PyObservation>()?;
    m.add_class::<robot::PyCommand>()?;
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<predictor::PyPredictor>()?;
    m.add_class::<tracking::PyTracker>()?;
    m.add_function(wrap_pyfunction!(tracking::cmd_vel, m)?)?;
    m.add_function(wrap_pyfunction!(tracking::control_from_cmd_vel, m)?)?;
    m.add_function(wrap_pyfunction!(run::run_episode, m)?)?;
    m.add_function(wrap_pyfunction!(run::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(run::evaluate_shard, m)?)?;
    m.add_function(wrap_pyfunction!(run::merge_evaluation, m)?)?;
    m.add_function(wrap_pyfunction!(run::load_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(run::shipped_models, m)?)?;
    m.add_function(wrap_pyfunction!(run::planners, m)?)?;
    m.add_function(wrap_pyfunction!(run::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(robot::time_steps_in_rust, m)?)?;
    Ok(())
}
