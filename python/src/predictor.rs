//! `swarmcast.Predictor`: the learned predictor (or constant velocity) on arrays of history,
//! on the fast, deep-learning-free inference path.

use std::sync::Mutex;

use pyo3::prelude::*;
use swarmcast_core::observation::{AgentObservation, ObstacleObservation};
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_lstm::{ModelKind, ModelSource};
use swarmcast_planners::ConstantVelocityPredictor;

use crate::convert::{array, floats};
use crate::errors::{self, value_error};

/// Horizon of the constant-velocity predictor when none is given (the paper's N = 20).
const DEFAULT_CVM_HORIZON: usize = 20;

/// Predicts robots' next positions from their recent history. `model` is a shipped model name
/// (`interaction-conditioned`, the default, or `interaction`), a model folder, or `cvm`
/// (constant velocity). A conditioned model is told the world of its inputs: `estimated` (Kalman
/// estimates rather than the true states), `position_std_m` (their position noise, m) and
/// `command_delay_s` (the plant's latency, s).
#[pyclass(name = "Predictor", module = "swarmcast")]
pub struct PyPredictor {
    // Behind a mutex: PyO3 classes must be `Sync`; the predictor reuses its buffers.
    predictor: Mutex<Box<dyn Predictor>>,
    history: usize,
    horizon: usize,
    dt_s: f64,
    kind: &'static str,
}

/// (T, k, 3) array → T frames of k points; `None` → T empty frames.
fn frames(
    obj: Option<&Bound<'_, PyAny>>,
    what: &str,
) -> PyResult<Option<(usize, usize, Vec<f64>)>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let (shape, data) = floats(obj, what)?;
    if shape.len() != 3 || shape[2] != 3 {
        return Err(value_error(format!(
            "{what}: expected shape (T, k, 3), got {shape:?}"
        )));
    }
    if let Some(bad) = data.iter().position(|x| !x.is_finite()) {
        return Err(value_error(format!(
            "{what}: non-finite value at flat index {bad}"
        )));
    }
    Ok(Some((shape[0], shape[1], data)))
}

fn check_shape(what: &str, got: Option<(usize, usize)>, want: (usize, usize)) -> PyResult<()> {
    match got {
        Some(g) if g != want => Err(value_error(format!(
            "{what}: shape ({}, {}, 3) does not match ({}, {}, 3)",
            g.0, g.1, want.0, want.1
        ))),
        _ => Ok(()),
    }
}

fn at(data: &[f64], k: usize, n: usize, i: usize) -> [f64; 3] {
    let b = (k * n + i) * 3;
    [data[b], data[b + 1], data[b + 2]]
}

#[pymethods]
impl PyPredictor {
    #[new]
    #[pyo3(signature = (model="interaction-conditioned", horizon=None, estimated=false, position_std_m=0.0, command_delay_s=0.0))]
    fn new(
        model: &str,
        horizon: Option<usize>,
        estimated: bool,
        position_std_m: f64,
        command_delay_s: f64,
    ) -> PyResult<Self> {
        let condition = swarmcast_lstm::Condition {
            estimated,
            position_std_m,
            command_delay_s,
        };
        condition
            .check()
            .map_err(|(field, reason)| value_error(format!("{field}: {reason}")))?;
        if model == "cvm" {
            let horizon = horizon.unwrap_or(DEFAULT_CVM_HORIZON);
            if horizon == 0 {
                return Err(value_error("horizon: must be at least 1"));
            }
            return Ok(Self {
                predictor: Mutex::new(Box::new(ConstantVelocityPredictor)),
                history: 1,
                horizon,
                dt_s: 0.05,
                kind: "cvm",
            });
        }
        let predictor = ModelSource::parse(model)
            .and_then(|m| m.predictor())
            .map_err(errors::model)?
            .with_condition(condition);
        let cfg = &predictor.network().config;
        let (history, dt_s) = (cfg.history, cfg.dt_s);
        let kind = match cfg.kind {
            ModelKind::Interaction => "interaction",
            ModelKind::QueryOnly => "query-only",
        };
        let horizon = horizon.unwrap_or(cfg.horizon);
        if horizon == 0 {
            return Err(value_error("horizon: must be at least 1"));
        }
        Ok(Self {
            predictor: Mutex::new(Box::new(predictor)),
            history,
            horizon,
            dt_s,
            kind,
        })
    }

    /// Frames of history the model reads (T_O); older frames are ignored.
    #[getter]
    fn history(&self) -> usize {
        self.history
    }

    /// Steps predicted (H).
    #[getter]
    fn horizon(&self) -> usize {
        self.horizon
    }

    /// Sampling time of the history and the predictions (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// `interaction`, `query-only` or `cvm`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind
    }

    /// Predicts the positions at t + Δt … t + H·Δt of robots `queries` (default: all) from the
    /// history of every robot, `robot_positions` and `robot_velocities` (T, n, 3), and of the
    /// obstacles, `obstacle_positions` / `obstacle_velocities` (T, m, 3) with
    /// `obstacle_semi_axes` (m, 3); the last frame is the present, frames are Δt apart.
    /// Returns (len(queries), H, 3) in metres.
    #[pyo3(signature = (robot_positions, robot_velocities, obstacle_positions=None, obstacle_velocities=None, obstacle_semi_axes=None, queries=None))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        robot_positions: &Bound<'py, PyAny>,
        robot_velocities: &Bound<'py, PyAny>,
        obstacle_positions: Option<&Bound<'py, PyAny>>,
        obstacle_velocities: Option<&Bound<'py, PyAny>>,
        obstacle_semi_axes: Option<&Bound<'py, PyAny>>,
        queries: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (t, n, rp) = frames(Some(robot_positions), "robot_positions")?.expect("given");
        let (vt, vn, rv) = frames(Some(robot_velocities), "robot_velocities")?.expect("given");
        check_shape("robot_velocities", Some((vt, vn)), (t, n))?;
        if t == 0 || n == 0 {
            return Err(value_error(
                "robot_positions: needs at least one frame and one robot",
            ));
        }
        let op = frames(obstacle_positions, "obstacle_positions")?;
        let m = op.as_ref().map_or(0, |o| o.1);
        let ov = frames(obstacle_velocities, "obstacle_velocities")?;
        if op.is_some() {
            check_shape(
                "obstacle_positions",
                op.as_ref().map(|o| (o.0, o.1)),
                (t, m),
            )?;
            check_shape(
                "obstacle_velocities",
                ov.as_ref().map(|o| (o.0, o.1)),
                (t, m),
            )?;
        }
        let axes: Vec<[f64; 3]> = match obstacle_semi_axes.filter(|o| !o.is_none()) {
            None => vec![swarmcast_core::world::DEFAULT_OBSTACLE_SEMI_AXES_M; m],
            Some(a) => {
                let (shape, data) = floats(a, "obstacle_semi_axes")?;
                if shape != [m, 3] || data.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                    return Err(value_error(format!(
                        "obstacle_semi_axes: expected ({m}, 3) positive values, got shape {shape:?}"
                    )));
                }
                data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
            }
        };
        let queries = queries.unwrap_or_else(|| (0..n).collect());
        if let Some(q) = queries.iter().find(|q| **q >= n) {
            return Err(value_error(format!("queries: robot {q} of {n}")));
        }
        let mut memory = ObservationMemory::new(self.history);
        let first = t.saturating_sub(self.history);
        let mut robots = vec![AgentObservation::default(); n];
        let mut obstacles = vec![
            ObstacleObservation {
                position: [0.0; 3],
                velocity: [0.0; 3],
                semi_axes: [1.0; 3],
            };
            m
        ];
        for k in first..t {
            for (i, r) in robots.iter_mut().enumerate() {
                r.position = at(&rp, k, n, i);
                r.velocity = at(&rv, k, n, i);
            }
            if let Some((_, _, op)) = &op {
                for (o, ob) in obstacles.iter_mut().enumerate() {
                    ob.position = at(op, k, m, o);
                    ob.velocity = ov.as_ref().map_or([0.0; 3], |(_, _, v)| at(v, k, m, o));
                    ob.semi_axes = axes[o];
                }
            }
            memory.record_frame(k, self.dt_s, &robots, &obstacles);
        }
        let mut out = vec![[0.0; 3]; queries.len() * self.horizon];
        self.predictor
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .predict(&memory, usize::MAX, &queries, self.horizon, &mut out);
        array(
            py,
            &[queries.len(), self.horizon, 3],
            out.iter().flatten().copied().collect(),
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "Predictor(kind={:?}, history={}, horizon={}, dt_s={})",
            self.kind, self.history, self.horizon, self.dt_s
        )
    }
}
