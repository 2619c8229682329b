//! `swarmcast.Scenario`: a concrete scenario (from TOML, a built-in family or arrays), with the
//! instance index and seed that select its episode's random stream.

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use swarmcast_core::scenario::{Generator, Scenario};
use swarmcast_eval::{ScenarioSource, Size};

use crate::convert::{array, from_python, is_toml_path, points};
use crate::errors::{self, value_error};

/// A scenario: robots' starts and goals, obstacles, world, timing, plant, sensing and planner
/// settings — the contents of a scenario TOML file. Built from a file or TOML text
/// (`from_toml`), a built-in family (`builtin`), or arrays (the constructor).
#[pyclass(name = "Scenario", module = "swarmcast", frozen, skip_from_py_object)]
#[derive(Clone)]
pub struct PyScenario {
    pub(crate) scenario: Scenario,
    /// Instance index within a built-in family (0 otherwise).
    pub(crate) instance: u64,
    /// Seed the instance was drawn with (0 otherwise).
    pub(crate) seed: u64,
}

#[pymethods]
impl PyScenario {
    /// A scenario from arrays: `starts` and `goals` (n, 3) in metres; optional obstacles as
    /// `obstacle_positions` (m, 3), `obstacle_velocities` (m, 3, m/s) and
    /// `obstacle_semi_axes` (m, 3, m); any other scenario field (`dt_s`, `time_limit_s`,
    /// `robot_radius_m`, `goal_tolerance_m`, `goal_mode`, `world`, `plant`, `sensing`, `vehicle`,
    /// `planner`) as a keyword with its TOML value.
    #[new]
    #[pyo3(signature = (starts, goals, obstacle_positions=None, obstacle_velocities=None, obstacle_semi_axes=None, name="custom", **fields))]
    fn new(
        starts: &Bound<'_, PyAny>,
        goals: &Bound<'_, PyAny>,
        obstacle_positions: Option<&Bound<'_, PyAny>>,
        obstacle_velocities: Option<&Bound<'_, PyAny>>,
        obstacle_semi_axes: Option<&Bound<'_, PyAny>>,
        name: &str,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let py = starts.py();
        let starts = points(Some(starts), "starts")?;
        let goals = points(Some(goals), "goals")?;
        if starts.len() != goals.len() {
            return Err(value_error(format!(
                "goals: {} goals for {} starts",
                goals.len(),
                starts.len()
            )));
        }
        let positions = points(obstacle_positions, "obstacle_positions")?;
        let velocities = points(obstacle_velocities, "obstacle_velocities")?;
        let axes = points(obstacle_semi_axes, "obstacle_semi_axes")?;
        for (what, v) in [
            ("obstacle_velocities", &velocities),
            ("obstacle_semi_axes", &axes),
        ] {
            if !v.is_empty() && v.len() != positions.len() {
                return Err(value_error(format!(
                    "{what}: {} rows for {} obstacles",
                    v.len(),
                    positions.len()
                )));
            }
        }
        let table = PyDict::new(py);
        if let Some(fields) = fields {
            table.update(fields.as_mapping())?;
        }
        table.set_item("name", name)?;
        let robots: Vec<Bound<'_, PyDict>> = starts
            .iter()
            .zip(&goals)
            .map(|(s, g)| {
                let d = PyDict::new(py);
                d.set_item("start_m", s.to_vec())?;
                d.set_item("goal_m", g.to_vec())?;
                Ok(d)
            })
            .collect::<PyResult<_>>()?;
        table.set_item("robots", robots)?;
        let obstacles: Vec<Bound<'_, PyDict>> = positions
            .iter()
            .enumerate()
            .map(|(o, p)| {
                let d = PyDict::new(py);
                d.set_item("position_m", p.to_vec())?;
                if let Some(v) = velocities.get(o) {
                    d.set_item("velocity_mps", v.to_vec())?;
                }
                if let Some(a) = axes.get(o) {
                    d.set_item("semi_axes_m", a.to_vec())?;
                }
                Ok(d)
            })
            .collect::<PyResult<_>>()?;
        table.set_item("obstacles", obstacles)?;
        let scenario: Scenario = from_python(table.as_any(), "scenario")?;
        scenario.validate("scenario").map_err(errors::scenario)?;
        Ok(Self {
            scenario,
            instance: 0,
            seed: 0,
        })
    }

    /// Reads a scenario from a TOML file (a `str` ending in `.toml` or a `pathlib.Path`) or
    /// from TOML text. Errors name the file (`<string>` for text), the line and the field.
    #[staticmethod]
    fn from_toml(source: &Bound<'_, PyAny>) -> PyResult<Self> {
        let scenario = match source.extract::<String>() {
            Ok(text) if !is_toml_path(&text) => {
                Scenario::from_toml_str(&text, "<string>").map_err(errors::scenario)?
            }
            _ => {
                let path: std::path::PathBuf = source.extract().map_err(|_| {
                    value_error("from_toml: expected TOML text, a .toml path or a pathlib.Path")
                })?;
                Scenario::from_toml_file(Path::new(&path)).map_err(errors::scenario)?
            }
        };
        Ok(Self {
            scenario,
            instance: 0,
            seed: 0,
        })
    }

    /// Instance `instance` of a built-in family drawn under `seed` — the scenario that
    /// `swarmcast run --scenario NAME --instance K --seed S` flies. `robots` and `obstacles`
    /// set the counts of `random-goals` (`robots` also of `circle` and `city-block`),
    /// `world_size` the side of the `random-goals` world (m).
    #[staticmethod]
    #[pyo3(signature = (name, instance=0, seed=0, robots=None, obstacles=None, world_size=None))]
    fn builtin(
        name: &str,
        instance: u64,
        seed: u64,
        robots: Option<usize>,
        obstacles: Option<usize>,
        world_size: Option<u32>,
    ) -> PyResult<Self> {
        let generator = Generator::from_name(name).map_err(errors::scenario)?;
        let source = ScenarioSource::builtin(generator)
            .with_size(Size {
                robots,
                obstacles,
                world_m: world_size,
            })
            .map_err(errors::eval)?;
        Ok(Self {
            scenario: source.instance(instance, seed),
            instance,
            seed,
        })
    }

    /// Name.
    #[getter]
    fn name(&self) -> &str {
        &self.scenario.name
    }

    /// Instance index within its built-in family (0 for a file or arrays).
    #[getter]
    fn instance(&self) -> u64 {
        self.instance
    }

    /// Seed the instance was drawn with (0 for a file or arrays); `run` uses it by default.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// Number of robots n.
    #[getter]
    fn robots(&self) -> usize {
        self.scenario.robots.len()
    }

    /// Number of obstacles m.
    #[getter]
    fn obstacles(&self) -> usize {
        self.scenario.obstacles.len()
    }

    /// Sampling time Δt (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.scenario.dt_s
    }

    /// Time limit (s).
    #[getter]
    fn time_limit_s(&self) -> f64 {
        self.scenario.time_limit_s
    }

    /// Robot radius r (m).
    #[getter]
    fn robot_radius_m(&self) -> f64 {
        self.scenario.robot_radius_m
    }

    /// Start positions (n, 3) (m).
    #[getter]
    fn starts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let data = self
            .scenario
            .robots
            .iter()
            .flat_map(|r| r.start_m)
            .collect();
        array(py, &[self.scenario.robots.len(), 3], data)
    }

    /// Goal positions (n, 3) (m).
    #[getter]
    fn goals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let data = self.scenario.robots.iter().flat_map(|r| r.goal_m).collect();
        array(py, &[self.scenario.robots.len(), 3], data)
    }

    /// Obstacle centres at time 0 (m, 3) (m).
    #[getter]
    fn obstacle_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let data = self
            .scenario
            .obstacles
            .iter()
            .flat_map(|o| o.position_m)
            .collect();
        array(py, &[self.scenario.obstacles.len(), 3], data)
    }

    /// The scenario as TOML text (what `from_toml` reads back).
    fn to_toml(&self) -> String {
        self.scenario.to_toml_string()
    }

    /// Rebuilds a pickled scenario (`__reduce__`).
    #[staticmethod]
    fn _unpickle(toml: &str, instance: u64, seed: u64) -> PyResult<Self> {
        let scenario = Scenario::from_toml_str(toml, "<pickle>").map_err(errors::scenario)?;
        Ok(Self {
            scenario,
            instance,
            seed,
        })
    }

    /// Pickles as its TOML text, so a scenario travels to the worker processes of an executor.
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (String, u64, u64))> {
        let rebuild = py.get_type::<PyScenario>().getattr("_unpickle")?;
        Ok((
            rebuild,
            (self.scenario.to_toml_string(), self.instance, self.seed),
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, robots={}, obstacles={}, instance={}, seed={})",
            self.scenario.name,
            self.scenario.robots.len(),
            self.scenario.obstacles.len(),
            self.instance,
            self.seed
        )
    }
}
