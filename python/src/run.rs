//! Episodes, evaluations, data sets and the registries: `swarmcast.run` (through the package's
//! `Episode` wrapper), `evaluate`, `load_dataset`, `shipped_models`, `planners`, `scenarios`.

use std::path::PathBuf;

use ndarray::ArrayViewD;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use swarmcast_core::scenario::{Generator, PlantSpec, SensingSpec};
use swarmcast_data::dataset::DemoLog;
use swarmcast_eval::{episode_seed, run_scenario, write_episode_outputs, NoProgress, Overrides};
use swarmcast_eval::{ScenarioSource, TeamSpec};
use swarmcast_io::npz::{ArrayVisitor, EpisodeArrays};
use swarmcast_lstm::{ModelSource, ShippedModel};
use swarmcast_planners::PlannerKind;

use crate::convert::{array, dict, from_python, to_python};
use crate::errors::{self, value_error};
use crate::scenario::PyScenario;

/// Collects an episode's arrays into a dict of numpy arrays.
struct DictVisitor<'py> {
    dict: Bound<'py, PyDict>,
}

impl DictVisitor<'_> {
    fn add<T: numpy::Element + Copy>(
        &mut self,
        name: &'static str,
        a: ArrayViewD<'_, T>,
    ) -> PyResult<()> {
        self.dict.set_item(name, view(self.dict.py(), a)?)
    }
}

/// A numpy copy of a library array.
fn view<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    a: ArrayViewD<'_, T>,
) -> PyResult<Bound<'py, PyAny>> {
    array(py, a.shape(), a.iter().copied().collect())
}

impl ArrayVisitor for DictVisitor<'_> {
    type Error = PyErr;
    fn f64(&mut self, name: &'static str, a: ArrayViewD<'_, f64>) -> PyResult<()> {
        self.add(name, a)
    }
    fn u8(&mut self, name: &'static str, a: ArrayViewD<'_, u8>) -> PyResult<()> {
        self.add(name, a)
    }
    fn i64(&mut self, name: &'static str, a: ArrayViewD<'_, i64>) -> PyResult<()> {
        self.add(name, a)
    }
}

fn team(planner: &str, model: Option<&str>) -> PyResult<TeamSpec> {
    let model = model
        .map(ModelSource::parse)
        .transpose()
        .map_err(errors::model)?;
    TeamSpec::parse_with_model(planner, None, model.as_ref()).map_err(errors::eval)
}

fn overrides(
    plant: Option<&Bound<'_, PyAny>>,
    sensing: Option<&Bound<'_, PyAny>>,
) -> PyResult<Overrides> {
    let mut o = Overrides::default();
    if let Some(p) = plant.filter(|p| !p.is_none()) {
        let plant: PlantSpec = from_python(p, "plant")?;
        plant
            .check()
            .map_err(|(field, reason)| value_error(format!("plant: field `{field}`: {reason}")))?;
        o.plant = Some(plant);
    }
    if let Some(s) = sensing.filter(|s| !s.is_none()) {
        let sensing: SensingSpec = from_python(s, "sensing")?;
        sensing.check().map_err(|(field, reason)| {
            value_error(format!("sensing: field `{field}`: {reason}"))
        })?;
        o.sensing = Some(sensing);
    }
    Ok(o)
}

/// Runs one episode of `scenario` with a team of `planner` robots and returns
/// `(arrays, metrics)`: the arrays of `episode.npz` and the dict of `metrics.json`. The
/// episode's random stream is seeded as `swarmcast run` seeds it: from `seed` (default: the
/// scenario's own) and the scenario's instance index. With `out`, writes the command line's
/// outputs (`episode.npz`, `metrics.json`, `trajectories.png`) there too. The GIL is released
/// while the episode runs.
#[pyfunction]
#[pyo3(name = "_run", signature = (scenario, planner="rnn", model=None, seed=None, plant=None, sensing=None, out=None))]
#[allow(clippy::too_many_arguments)]
pub fn run_episode<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    planner: &str,
    model: Option<&str>,
    seed: Option<u64>,
    plant: Option<&Bound<'py, PyAny>>,
    sensing: Option<&Bound<'py, PyAny>>,
    out: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyAny>)> {
    let team = team(planner, model)?;
    let source = ScenarioSource::scenario(scenario.scenario.clone())
        .with_overrides(&overrides(plant, sensing)?);
    let concrete = source.instance(scenario.instance, seed.unwrap_or(scenario.seed));
    let stream = episode_seed(seed.unwrap_or(scenario.seed), scenario.instance);
    let episode = py
        .detach(|| {
            let episode = run_scenario(&concrete, &team, stream, true)?;
            if let Some(dir) = &out {
                write_episode_outputs(dir, &episode, false)?;
            }
            Ok(episode)
        })
        .map_err(errors::eval)?;
    let mut visitor = DictVisitor {
        dict: PyDict::new(py),
    };
    EpisodeArrays::from_log(&episode.log).visit(&mut visitor)?;
    Ok((visitor.dict, to_python(py, &episode.metrics)?))
}

/// The sweep of an `evaluate` call: its scenarios (with the overrides) and teams, checked.
fn sweep<'py>(
    scenarios: &[Bound<'py, PyAny>],
    planners: &[String],
    instances: u64,
    model: Option<&str>,
    plant: Option<&Bound<'py, PyAny>>,
    sensing: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Vec<ScenarioSource>, Vec<TeamSpec>)> {
    if !(1..=swarmcast_eval::evaluate::MAX_INSTANCES).contains(&instances) {
        return Err(value_error(format!(
            "instances: must be in 1..={}, got {instances}",
            swarmcast_eval::evaluate::MAX_INSTANCES
        )));
    }
    if scenarios.is_empty() || planners.is_empty() {
        return Err(value_error(
            "evaluate: needs at least one scenario and one planner",
        ));
    }
    let o = overrides(plant, sensing)?;
    let sources: Vec<ScenarioSource> = scenarios
        .iter()
        .map(|s| {
            let source = if let Ok(name) = s.extract::<String>() {
                ScenarioSource::builtin(Generator::from_name(&name).map_err(errors::scenario)?)
            } else {
                let s: PyRef<'_, PyScenario> = s.extract().map_err(|_| {
                    value_error("scenarios: expected built-in names or swarmcast.Scenario objects")
                })?;
                ScenarioSource::scenario(s.scenario.clone())
            };
            Ok(source.with_overrides(&o))
        })
        .collect::<PyResult<_>>()?;
    let teams: Vec<TeamSpec> = planners
        .iter()
        .map(|p| team(p, model))
        .collect::<PyResult<_>>()?;
    Ok((sources, teams))
}

/// Evaluates every (scenario, planner) pair over `instances` instances under `seed`, episodes in
/// parallel, and returns the Table I summary rows (dicts with the keys of the command line's
/// `summary.json`: `scenario`, `planner`, `instances`, `collision_instances`, `timeouts`,
/// `solver_failures`, `length_m`, `duration_s`, `speed_mps`, `min_separation_m`, timings).
/// `scenarios` holds built-in names or `Scenario`s (a file scenario is the same every instance;
/// its episodes differ by their random streams). Deterministic for a seed, whatever the thread
/// count. The GIL is released while it runs. (`swarmcast.evaluate` adds `executor=`.)
#[pyfunction]
#[pyo3(signature = (scenarios, planners, instances=10, seed=0, model=None, plant=None, sensing=None))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<'py>(
    py: Python<'py>,
    scenarios: Vec<Bound<'py, PyAny>>,
    planners: Vec<String>,
    instances: u64,
    seed: u64,
    model: Option<&str>,
    plant: Option<&Bound<'py, PyAny>>,
    sensing: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let (sources, teams) = sweep(&scenarios, &planners, instances, model, plant, sensing)?;
    let result = py
        .detach(|| swarmcast_eval::evaluate(&sources, &teams, instances, seed, &NoProgress))
        .map_err(errors::eval)?;
    to_python(py, &result.summaries)
}

/// Shard `shard` of `shards` of the evaluation `evaluate` runs whole: every `shards`-th
/// episode, as the JSON text of the shard (what `swarmcast evaluate --shard` writes). A worker
/// of an executor runs this; `_merge_evaluation` joins the shards.
#[pyfunction]
#[pyo3(name = "_evaluate_shard", signature = (scenarios, planners, instances, seed, model, plant, sensing, shard, shards))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_shard<'py>(
    py: Python<'py>,
    scenarios: Vec<Bound<'py, PyAny>>,
    planners: Vec<String>,
    instances: u64,
    seed: u64,
    model: Option<&str>,
    plant: Option<&Bound<'py, PyAny>>,
    sensing: Option<&Bound<'py, PyAny>>,
    shard: usize,
    shards: usize,
) -> PyResult<String> {
    let (sources, teams) = sweep(&scenarios, &planners, instances, model, plant, sensing)?;
    // A thread pool of this call's own: an executor's worker may be a forked copy of a process
    // whose global pool's threads did not survive the fork.
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    let part = py
        .detach(|| {
            pool.install(|| {
                swarmcast_eval::evaluate::evaluate_shard(
                    &sources,
                    &teams,
                    instances,
                    seed,
                    (shard, shards),
                    &NoProgress,
                )
            })
        })
        .map_err(errors::eval)?;
    serde_json::to_string(&part).map_err(|e| value_error(e.to_string()))
}

/// Joins the shards of one evaluation (`_evaluate_shard`'s JSON texts, any order) into its
/// summary rows, equal to `evaluate`'s.
#[pyfunction]
#[pyo3(name = "_merge_evaluation")]
pub fn merge_evaluation<'py>(py: Python<'py>, shards: Vec<String>) -> PyResult<Bound<'py, PyAny>> {
    let parts = shards
        .iter()
        .enumerate()
        .map(|(i, text)| {
            serde_json::from_str::<swarmcast_eval::evaluate::EvaluationShard>(text)
                .map_err(|e| value_error(format!("shards[{i}]: {e}")))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let result = swarmcast_eval::evaluate::merge_shards(&parts).map_err(errors::eval)?;
    to_python(py, &result.summaries)
}

/// Reads a demonstration data set written by `swarmcast generate` (validated: shapes consistent,
/// values finite) and returns its arrays by their file names: `position`, `velocity`, `goal`
/// (F, n, 3), `obstacle_position`, `obstacle_velocity` (F, m, 3), `obstacle_semi_axes` (m, 3),
/// `segment` (F,), `segment_ids`, `segment_solver_failures`, `segment_collision_events` (S,),
/// and `dt_s`, `robot_radius_m`, `seed`.
#[pyfunction]
pub fn load_dataset<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let log = py
        .detach(|| DemoLog::read(&path))
        .map_err(errors::dataset)?;
    dict(
        py,
        [
            ("position", view(py, log.position.view().into_dyn())?),
            ("velocity", view(py, log.velocity.view().into_dyn())?),
            ("goal", view(py, log.goal.view().into_dyn())?),
            (
                "obstacle_position",
                view(py, log.obstacle_position.view().into_dyn())?,
            ),
            (
                "obstacle_velocity",
                view(py, log.obstacle_velocity.view().into_dyn())?,
            ),
            (
                "obstacle_semi_axes",
                view(py, log.obstacle_semi_axes.view().into_dyn())?,
            ),
            ("segment", view(py, log.segment.view().into_dyn())?),
            ("segment_ids", view(py, log.segment_ids.view().into_dyn())?),
            (
                "segment_solver_failures",
                view(py, log.segment_solver_failures.view().into_dyn())?,
            ),
            (
                "segment_collision_events",
                view(py, log.segment_collision_events.view().into_dyn())?,
            ),
            ("dt_s", log.dt_s.into_pyobject(py)?.into_any()),
            (
                "robot_radius_m",
                log.robot_radius_m.into_pyobject(py)?.into_any(),
            ),
            ("seed", log.seed.into_pyobject(py)?.into_any()),
            (
                "command_delay_steps",
                (log.plant.command_delay_steps as u64)
                    .into_pyobject(py)?
                    .into_any(),
            ),
            (
                "velocity_noise_std_mps",
                log.plant
                    .velocity_noise_std_mps
                    .into_pyobject(py)?
                    .into_any(),
            ),
        ],
    )
}

/// The shipped models' names (usable wherever a model is asked for, without a path).
#[pyfunction]
pub fn shipped_models() -> Vec<&'static str> {
    ShippedModel::ALL.iter().map(|m| m.name()).collect()
}

/// The planner names with a one-line description each.
#[pyfunction]
pub fn planners() -> Vec<(&'static str, &'static str)> {
    PlannerKind::ALL
        .iter()
        .map(|k| (k.name(), k.about()))
        .collect()
}

/// The built-in scenario families with a one-line description each.
#[pyfunction]
pub fn scenarios() -> Vec<(&'static str, &'static str)> {
    Generator::ALL
        .iter()
        .map(|g| (g.name(), g.about()))
        .collect()
}
