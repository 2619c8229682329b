//! The one-robot API: `swarmcast.Observation` in, `swarmcast.Command` out of a
//! `swarmcast.Robot` — swarmcast's planner inside someone else's simulator or robot.

use std::sync::{Arc, Mutex, MutexGuard};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use swarmcast_core::observation::{EgoState, RobotObservation, TrackedObstacle, TrackedRobot};
use swarmcast_lstm::ModelSource;
use swarmcast_planners::{not_per_robot, PlannerKind, RobotConfig, RobotController, StepOutput};

use crate::convert::{
    array, from_python, ids, is_toml_path, per_body, points, points_array, to_python, vec3,
};
use crate::errors::{self, value_error};
use crate::python_predictor::PythonPredictor;
use crate::scenario::PyScenario;

/// What one robot observes at one instant: its own state and goal, and the other robots and
/// obstacles it tracks, each by a unique id (any order). Positions in metres, velocities in m/s,
/// attitude in radians; arrays of shape (k, 3).
#[pyclass(
    name = "Observation",
    module = "swarmcast",
    frozen,
    skip_from_py_object
)]
#[derive(Clone)]
pub struct PyObservation {
    pub(crate) observation: RobotObservation,
}

#[pymethods]
impl PyObservation {
    #[new]
    #[pyo3(signature = (time_s, position, velocity, goal, roll=0.0, pitch=0.0, robot_ids=None, robot_positions=None, robot_velocities=None, obstacle_ids=None, obstacle_positions=None, obstacle_velocities=None, obstacle_semi_axes=None, robot_radii=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        time_s: f64,
        position: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        goal: &Bound<'_, PyAny>,
        roll: f64,
        pitch: f64,
        robot_ids: Option<&Bound<'_, PyAny>>,
        robot_positions: Option<&Bound<'_, PyAny>>,
        robot_velocities: Option<&Bound<'_, PyAny>>,
        obstacle_ids: Option<&Bound<'_, PyAny>>,
        obstacle_positions: Option<&Bound<'_, PyAny>>,
        obstacle_velocities: Option<&Bound<'_, PyAny>>,
        obstacle_semi_axes: Option<&Bound<'_, PyAny>>,
        robot_radii: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let own = EgoState::new(vec3(position, "position")?, vec3(velocity, "velocity")?)
            .with_attitude(roll, pitch);
        let rp = points(robot_positions, "robot_positions")?;
        let rv = same_rows(
            points(robot_velocities, "robot_velocities")?,
            rp.len(),
            "robot_velocities",
        )?;
        let rid = ids(robot_ids, rp.len(), "robot_ids")?;
        let radii = per_body(robot_radii, rp.len(), "robot_radii")?;
        let op = points(obstacle_positions, "obstacle_positions")?;
        let ov = same_rows(
            points(obstacle_velocities, "obstacle_velocities")?,
            op.len(),
            "obstacle_velocities",
        )?;
        let oa = same_rows(
            points(obstacle_semi_axes, "obstacle_semi_axes")?,
            op.len(),
            "obstacle_semi_axes",
        )?;
        let oid = ids(obstacle_ids, op.len(), "obstacle_ids")?;
        let observation = RobotObservation::new(time_s, own, vec3(goal, "goal")?)
            .with_robots((0..rp.len()).map(|j| {
                let mut robot = TrackedRobot::new(rid[j], rp[j], rv[j]);
                robot.radius_m = radii[j];
                robot
            }))
            .with_obstacles(
                (0..op.len()).map(|o| TrackedObstacle::new(oid[o], op[o], ov[o], oa[o])),
            );
        Ok(Self { observation })
    }

    /// Time of the observation (s).
    #[getter]
    fn time_s(&self) -> f64 {
        self.observation.time_s
    }

    /// Ids of the other robots, in the order given.
    #[getter]
    fn robot_ids(&self) -> Vec<u64> {
        self.observation.robots.iter().map(|r| r.id).collect()
    }

    /// Ids of the obstacles, in the order given.
    #[getter]
    fn obstacle_ids(&self) -> Vec<u64> {
        self.observation.obstacles.iter().map(|o| o.id).collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Observation(time_s={}, robots={}, obstacles={})",
            self.observation.time_s,
            self.observation.robots.len(),
            self.observation.obstacles.len()
        )
    }
}

/// `rows` when it has `count` rows; `count` zero rows when it is empty (velocities default to 0).
fn same_rows(rows: Vec<[f64; 3]>, count: usize, what: &str) -> PyResult<Vec<[f64; 3]>> {
    match rows.len() {
        0 => Ok(vec![[0.0; 3]; count]),
        n if n == count => Ok(rows),
        n => Err(value_error(format!("{what}: {n} rows for {count} bodies"))),
    }
}

/// One step's result: the command to apply, the plan, and the neighbours' predictions.
#[pyclass(name = "Command", module = "swarmcast", frozen)]
pub struct PyCommand {
    output: StepOutput,
}

#[pymethods]
impl PyCommand {
    /// `[roll_cmd (rad), pitch_cmd (rad), vz_cmd (m/s)]`, shape (3,).
    #[getter]
    fn control<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(
            py,
            &[3],
            self.output.command.control.iter().copied().collect(),
        )
    }

    /// Control periods that passed without an observation before this one (0 when stepped once
    /// per period).
    #[getter]
    fn skipped_periods(&self) -> u64 {
        self.output.skipped_periods
    }

    /// Commanded roll (rad).
    #[getter]
    fn roll_rad(&self) -> f64 {
        self.output.command.control[0]
    }

    /// Commanded pitch (rad).
    #[getter]
    fn pitch_rad(&self) -> f64 {
        self.output.command.control[1]
    }

    /// Commanded vertical speed (m/s).
    #[getter]
    fn vz_mps(&self) -> f64 {
        self.output.command.control[2]
    }

    /// Planned positions of stages 1…N (N, 3) (m); (0, 3) for planners without a horizon.
    #[getter]
    fn plan_m<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        points_array(py, &self.output.command.plan)
    }

    /// True when the solver failed and the planner's fallback was applied.
    #[getter]
    fn solver_failed(&self) -> bool {
        self.output.command.solver_failed
    }

    /// Wall-clock planning time of the step (s), prediction included.
    #[getter]
    fn planning_time_s(&self) -> f64 {
        self.output.command.planning_time_s
    }

    /// Part of `planning_time_s` spent predicting the neighbours (s).
    #[getter]
    fn prediction_time_s(&self) -> f64 {
        self.output.command.prediction_time_s
    }

    /// Ids of the predicted neighbours, in ascending order (the rows of `predictions_m`).
    #[getter]
    fn prediction_ids(&self) -> Vec<u64> {
        self.output.prediction_ids.clone()
    }

    /// Each neighbour's predicted positions at t + Δt … t + H·Δt, (k, H, 3) (m).
    #[getter]
    fn predictions_m<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let k = self.output.prediction_ids.len();
        let h = self.output.prediction_horizon;
        let data = self
            .output
            .predictions_m
            .iter()
            .flatten()
            .copied()
            .collect();
        array(py, &[k, h, 3], data)
    }

    /// The NMPC solve report (status, fallback, iterations, solve time, cost, violation) as a
    /// dict, or None for planners without an NMPC.
    #[getter]
    fn solve<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.output.solve {
            Some(report) => to_python(py, report),
            None => Ok(py.None().into_bound(py)),
        }
    }

    fn __repr__(&self) -> String {
        let c = &self.output.command.control;
        format!(
            "Command(roll_rad={:.4}, pitch_rad={:.4}, vz_mps={:.4}, solver_failed={})",
            c[0], c[1], c[2], self.output.command.solver_failed
        )
    }
}

/// One robot's planner with its memory (swarmcast's one-robot API): give it one `Observation`
/// per control period Δt, apply the `Command` it returns. `id` (default 0) is the robot's own body
/// id; no neighbour in an observation may carry it. `planner` is `rnn` (default), `cvm`,
/// `bvc` or `go-to-goal`; `model` a shipped model name or a model folder (rnn); `config` a dict,
/// TOML text or `.toml` path with the robot-config fields (`dt_s`, `robot_radius_m`, `world`,
/// `vehicle`, `latency_compensation_steps`, `planner`: a name or a table tagged by `kind`);
/// `scenario` takes Δt, radius, world, vehicle and planner settings from a scenario (as the
/// simulator's robots do). `predictor` is your own predictor of the neighbours in place of the
/// planner's (cvm or rnn robots): a callable called with keyword arguments `query_ids` (k,),
/// `ids` (n,), `positions` and `velocities` (n, history_steps, 3; oldest first, m and m/s),
/// `obstacle_ids`, `obstacle_positions`, `obstacle_velocities`, `obstacle_semi_axes`, `horizon`
/// and `dt_s`, returning the queries' positions at the next `horizon` steps, (k, horizon, 3).
#[pyclass(name = "Robot", module = "swarmcast")]
pub struct PyRobot {
    // A mutex makes the class shareable between Python threads (PyO3 requires `Sync`); one
    // robot still plans one step at a time.
    controller: Mutex<RobotController>,
    /// The first error a Python predictor raised during a step, raised by `step`.
    predictor_failure: Arc<Mutex<Option<PyErr>>>,
}

fn robot_config(config: Option<&Bound<'_, PyAny>>) -> PyResult<RobotConfig> {
    let Some(config) = config.filter(|c| !c.is_none()) else {
        return Ok(RobotConfig::default());
    };
    if config.is_instance_of::<PyDict>() {
        return from_python(config, "robot config");
    }
    let text: String = config
        .extract()
        .map_err(|_| value_error("config: expected a dict, TOML text or a .toml path"))?;
    let (text, file) = if is_toml_path(&text) {
        let body = std::fs::read_to_string(&text).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("{text}: cannot read: {e}"))
        })?;
        (body, text)
    } else {
        (text, "<string>".to_string())
    };
    toml::from_str(&text).map_err(|e| value_error(format!("{file}: {}", e.message())))
}

impl PyRobot {
    fn controller(&self) -> MutexGuard<'_, RobotController> {
        // A panic while planning cannot leave the controller half-updated in a way that matters
        // more than the panic itself; keep serving.
        self.controller.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[pymethods]
impl PyRobot {
    #[new]
    #[pyo3(signature = (id=0, planner=None, model=None, config=None, scenario=None, predictor=None, history_steps=20))]
    fn new(
        id: u64,
        planner: Option<&str>,
        model: Option<&str>,
        config: Option<&Bound<'_, PyAny>>,
        scenario: Option<&PyScenario>,
        predictor: Option<Bound<'_, PyAny>>,
        history_steps: usize,
    ) -> PyResult<Self> {
        let mut config = robot_config(config)?;
        if let Some(name) = planner {
            let kind = name
                .parse::<PlannerKind>()
                .map_err(|e| value_error(e.to_string()))?;
            // The config's NMPC, guide and neighbourhood settings carry over to the planner named.
            config.planner = (config.planner.with_kind(kind))
                .ok_or_else(|| value_error(format!("planner: {}", not_per_robot(kind))))?;
        }
        let mut builder = RobotController::builder(id, config.planner.kind()).config(config);
        // Without a model, the shipped default, as everywhere; a scenario tells it its world.
        if let Some(model) = model {
            builder = builder.model(ModelSource::parse(model).map_err(errors::model)?);
        }
        if let Some(s) = scenario {
            builder = builder.scenario(&s.scenario);
        }
        let predictor_failure = Arc::new(Mutex::new(None));
        if let Some(callable) = predictor.filter(|p| !p.is_none()) {
            let failure = Arc::clone(&predictor_failure);
            let predictor = PythonPredictor::new(callable, history_steps, failure)?;
            builder = builder.predictor(predictor, history_steps);
        }
        let controller = builder.build().map_err(errors::build)?;
        Ok(Self {
            controller: Mutex::new(controller),
            predictor_failure,
        })
    }

    /// Plans one step (the GIL is released while it plans). Raises `ValueError` for an
    /// observation it cannot use (non-finite values, duplicate ids, time not increasing), and
    /// whatever your `predictor` raised (or `ValueError` for an answer of the wrong shape).
    fn step(&self, py: Python<'_>, observation: &PyObservation) -> PyResult<PyCommand> {
        let observation = observation.observation.clone();
        let output = py
            .detach(|| self.controller().step(observation))
            .map_err(errors::observation)?;
        let failure = self
            .predictor_failure
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        match failure {
            Some(err) => Err(err),
            None => Ok(PyCommand { output }),
        }
    }

    // The getters wait for the controller with the GIL released: a step in another thread may
    // hold the controller while its Python predictor waits for the GIL.

    /// The robot's id.
    #[getter]
    fn id(&self, py: Python<'_>) -> u64 {
        py.detach(|| self.controller().id())
    }

    /// Planner name (`rnn`, `cvm`, …; your predictor's name with `predictor=`).
    #[getter]
    fn planner(&self, py: Python<'_>) -> String {
        py.detach(|| self.controller().name())
    }

    /// Control period Δt (s).
    #[getter]
    fn dt_s(&self, py: Python<'_>) -> f64 {
        py.detach(|| self.controller().dt_s())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let (id, name) = py.detach(|| {
            // One guard: a second lock in the same expression would wait for the first forever.
            let controller = self.controller();
            (controller.id(), controller.name())
        });
        format!("Robot(id={id}, planner={name:?})")
    }
}

/// Benchmark aid: steps `robot` through `observations` entirely in Rust and returns the
/// wall-clock seconds of the loop alone (the observations are copied out of Python first), so
/// that `Robot.step`'s Python-side overhead can be measured against the same steps in Rust.
#[pyfunction]
#[pyo3(name = "_time_steps_in_rust")]
pub fn time_steps_in_rust(
    py: Python<'_>,
    robot: &PyRobot,
    observations: Vec<PyRef<'_, PyObservation>>,
) -> PyResult<f64> {
    let observations: Vec<RobotObservation> =
        observations.iter().map(|o| o.observation.clone()).collect();
    py.detach(|| {
        let mut controller = robot.controller();
        let mut out = StepOutput::default();
        let start = std::time::Instant::now();
        for o in &observations {
            // `step` (not `step_into`): the same work per call as `Robot.step`.
            out = controller.step(o.clone())?;
        }
        std::hint::black_box(&out);
        Ok(start.elapsed().as_secs_f64())
    })
    .map_err(errors::observation)
}
