//! A predictor written in Python inside a `swarmcast.Robot`: the controller keeps the id-keyed
//! memory, checks observations, compensates latency and plans with its NMPC; a Python callable
//! says where the neighbours will be — the seam for comparing your own predictor (a PyTorch
//! model, a motion model of your stack) against swarmcast's.

use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::world::Vec3;
use swarmcast_planners::ConstantVelocityPredictor;

use crate::convert::{array, floats};
use crate::errors::value_error;

/// The callable, the history it is shown and the first error it raised (kept for `Robot.step`
/// to raise, since a predictor cannot return one to the planner).
pub struct PythonPredictor {
    callable: Py<PyAny>,
    name: String,
    history_steps: usize,
    failure: Arc<Mutex<Option<PyErr>>>,
}

impl PythonPredictor {
    /// `callable` shown `history_steps` samples per robot; its errors land in `failure`.
    pub fn new(
        callable: Bound<'_, PyAny>,
        history_steps: usize,
        failure: Arc<Mutex<Option<PyErr>>>,
    ) -> PyResult<Self> {
        if !callable.is_callable() {
            return Err(value_error("predictor: expected a callable"));
        }
        let name = callable
            .getattr("__name__")
            .and_then(|n| n.extract::<String>())
            .unwrap_or_else(|_| "python".into());
        Ok(Self {
            callable: callable.unbind(),
            name,
            history_steps,
            failure,
        })
    }

    /// Calls the callable with the memory's contents and copies its (queries, horizon, 3) answer
    /// into `out`.
    fn call(
        &self,
        py: Python<'_>,
        memory: &ObservationMemory,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    ) -> PyResult<()> {
        let (n, t) = (memory.robots(), self.history_steps);
        let mut positions = Vec::with_capacity(n * t * 3);
        let mut velocities = Vec::with_capacity(n * t * 3);
        for j in 0..n {
            for s in 0..t {
                let sample = memory.robot(t - 1 - s, j);
                positions.extend_from_slice(&sample.position);
                velocities.extend_from_slice(&sample.velocity);
            }
        }
        let obstacles = memory.obstacles();
        let flat = |f: fn(&swarmcast_core::observation::ObstacleObservation) -> Vec3| {
            obstacles.iter().flat_map(f).collect::<Vec<f64>>()
        };
        let kwargs = PyDict::new(py);
        let ids: Vec<u64> = (0..n).map(|j| memory.robot_id(j)).collect();
        let query_ids: Vec<u64> = queries.iter().map(|&j| memory.robot_id(j)).collect();
        kwargs.set_item("query_ids", array(py, &[queries.len()], query_ids)?)?;
        kwargs.set_item("ids", array(py, &[n], ids)?)?;
        kwargs.set_item("positions", array(py, &[n, t, 3], positions)?)?;
        kwargs.set_item("velocities", array(py, &[n, t, 3], velocities)?)?;
        let m = obstacles.len();
        kwargs.set_item(
            "obstacle_ids",
            array(py, &[m], memory.obstacle_ids().to_vec())?,
        )?;
        kwargs.set_item(
            "obstacle_positions",
            array(py, &[m, 3], flat(|o| o.position))?,
        )?;
        kwargs.set_item(
            "obstacle_velocities",
            array(py, &[m, 3], flat(|o| o.velocity))?,
        )?;
        kwargs.set_item(
            "obstacle_semi_axes",
            array(py, &[m, 3], flat(|o| o.semi_axes))?,
        )?;
        kwargs.set_item("horizon", horizon)?;
        kwargs.set_item("dt_s", memory.dt_s)?;
        let answer = self.callable.bind(py).call((), Some(&kwargs))?;
        let (shape, data) = floats(&answer, "predictor's answer")?;
        if shape != [queries.len(), horizon, 3] {
            return Err(value_error(format!(
                "predictor `{}`: expected an array of shape ({}, {horizon}, 3) (query, step, axis; m), got {shape:?}",
                self.name,
                queries.len()
            )));
        }
        if let Some(bad) = data.iter().position(|v| !v.is_finite()) {
            return Err(value_error(format!(
                "predictor `{}`: entry {bad} of its answer is {} (positions must be finite)",
                self.name, data[bad]
            )));
        }
        for (point, xyz) in out.iter_mut().zip(data.chunks_exact(3)) {
            *point = [xyz[0], xyz[1], xyz[2]];
        }
        Ok(())
    }
}

impl Predictor for PythonPredictor {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn predict(
        &mut self,
        memory: &ObservationMemory,
        ego: usize,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    ) {
        let outcome = Python::attach(|py| self.call(py, memory, queries, horizon, out));
        if let Err(err) = outcome {
            // The step goes on at constant velocity; `Robot.step` raises the error instead of
            // returning that command.
            ConstantVelocityPredictor.predict(memory, ego, queries, horizon, out);
            let mut failure = self.failure.lock().unwrap_or_else(|e| e.into_inner());
            failure.get_or_insert(err);
        }
    }
}
