//! `swarmcast.Tracker` (per-body Kalman filters: motion-capture poses to positions and
//! velocities) and the Bebop 2 `cmd_vel` convention (`cmd_vel`, `control_from_cmd_vel`), so that
//! a ROS 2 or DDS node in Python needs no swarmcast middleware to feed a `Robot` and fly its
//! command.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use swarmcast_core::bebop::{CmdVel, DriverSettings};
use swarmcast_core::estimation::{Estimate, FilterSettings, Tracker};
use swarmcast_core::model::Control;

use crate::convert::{array, floats};
use crate::errors::value_error;

/// Reads `n` finite numbers (a sequence or a 1-d array).
fn numbers<const N: usize>(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; N]> {
    let (shape, data) = floats(obj, what)?;
    if shape != [N] {
        return Err(value_error(format!(
            "{what}: expected {N} numbers, got shape {shape:?}"
        )));
    }
    let mut out = [0.0; N];
    out.copy_from_slice(&data);
    Ok(out)
}

fn option_error(e: swarmcast_core::option_error::OptionError) -> PyErr {
    value_error(e.to_string())
}

/// One constant-velocity Kalman filter per tracked body, by id: fold in time-stamped position
/// samples (any order within `replay_window_s`) and read each body's position and velocity
/// estimate. Units: metres, seconds.
#[pyclass(name = "Tracker", module = "swarmcast")]
pub struct PyTracker {
    tracker: Tracker,
}

fn estimate_dict<'py>(py: Python<'py>, e: &Estimate) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("time_s", e.time_s)?;
    d.set_item("position_m", array(py, &[3], e.position_m.to_vec())?)?;
    d.set_item("velocity_mps", array(py, &[3], e.velocity_mps.to_vec())?)?;
    d.set_item(
        "position_std_m",
        array(py, &[3], e.position_std_m.to_vec())?,
    )?;
    d.set_item(
        "velocity_std_mps",
        array(py, &[3], e.velocity_std_mps.to_vec())?,
    )?;
    Ok(d)
}

#[pymethods]
impl PyTracker {
    #[new]
    #[pyo3(signature = (position_std_m=None, accel_psd=None, initial_velocity_std_mps=None, replay_window_s=None, track_reset_m=None))]
    fn new(
        position_std_m: Option<f64>,
        accel_psd: Option<f64>,
        initial_velocity_std_mps: Option<f64>,
        replay_window_s: Option<f64>,
        track_reset_m: Option<f64>,
    ) -> PyResult<Self> {
        let d = FilterSettings::default();
        let settings = FilterSettings {
            position_std_m: position_std_m.unwrap_or(d.position_std_m),
            accel_psd: accel_psd.unwrap_or(d.accel_psd),
            initial_velocity_std_mps: initial_velocity_std_mps
                .unwrap_or(d.initial_velocity_std_mps),
            replay_window_s: replay_window_s.unwrap_or(d.replay_window_s),
            track_reset_m: track_reset_m.unwrap_or(d.track_reset_m),
        };
        settings.check().map_err(option_error)?;
        Ok(Self {
            tracker: Tracker::new(settings),
        })
    }

    /// Folds in body `id`'s position sample (m) taken at `time_s`. A non-finite sample, or one
    /// older than the replay window, is dropped and counted (`dropped(id)`).
    fn update(&mut self, id: u64, time_s: f64, position_m: &Bound<'_, PyAny>) -> PyResult<()> {
        // A NaN is the filter's to drop and count; only the shape is checked here.
        let (shape, data) = floats(position_m, "position_m")?;
        if shape != [3] {
            return Err(value_error(format!(
                "position_m: expected 3 numbers, got shape {shape:?}"
            )));
        }
        self.tracker.update(id, time_s, [data[0], data[1], data[2]]);
        Ok(())
    }

    /// Each body's estimate at `time_s` whose newest sample is at most `max_age_s` old: a dict
    /// id → {time_s, position_m, velocity_mps, position_std_m, velocity_std_mps}.
    #[pyo3(signature = (time_s, max_age_s=0.5))]
    fn estimates<'py>(
        &self,
        py: Python<'py>,
        time_s: f64,
        max_age_s: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for (id, e) in self.tracker.estimates(time_s, max_age_s) {
            out.set_item(id, estimate_dict(py, &e)?)?;
        }
        Ok(out)
    }

    /// Forgets bodies whose newest sample is older than `max_age_s` at `time_s`.
    fn prune(&mut self, time_s: f64, max_age_s: f64) {
        self.tracker.prune(time_s, max_age_s);
    }

    /// Samples of body `id` dropped (non-finite or too late); 0 for an unknown id.
    fn dropped(&self, id: u64) -> usize {
        self.tracker.body(id).map_or(0, |b| b.dropped())
    }

    /// Times body `id`'s track restarted on a jump beyond `track_reset_m`.
    fn resets(&self, id: u64) -> usize {
        self.tracker.body(id).map_or(0, |b| b.resets())
    }
}

fn driver(
    max_tilt_rad: Option<f64>,
    max_vertical_speed_mps: Option<f64>,
) -> PyResult<DriverSettings> {
    let d = DriverSettings::default();
    let s = DriverSettings {
        max_tilt_rad: max_tilt_rad.unwrap_or(d.max_tilt_rad),
        max_vertical_speed_mps: max_vertical_speed_mps.unwrap_or(d.max_vertical_speed_mps),
    };
    s.check().map_err(option_error)?;
    Ok(s)
}

/// The Bebop 2 driver's `cmd_vel` (`geometry_msgs/Twist` fields, fractions in [−1, 1]) for
/// `control` = (roll rad, pitch rad, vertical speed m/s), as `(linear, angular)` arrays of 3.
/// `max_tilt_rad` and `max_vertical_speed_mps` are the drone's driver settings (12°, 1 m/s).
#[pyfunction]
#[pyo3(signature = (control, max_tilt_rad=None, max_vertical_speed_mps=None))]
pub fn cmd_vel<'py>(
    py: Python<'py>,
    control: &Bound<'_, PyAny>,
    max_tilt_rad: Option<f64>,
    max_vertical_speed_mps: Option<f64>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let s = driver(max_tilt_rad, max_vertical_speed_mps)?;
    let c = s.cmd_vel(&Control::from(numbers::<3>(control, "control")?));
    Ok((
        array(py, &[3], c.linear.to_vec())?,
        array(py, &[3], c.angular.to_vec())?,
    ))
}

/// The control (roll rad, pitch rad, vertical speed m/s) a Bebop 2 with these driver settings
/// flies for a `cmd_vel` whose `linear` fields are given (fractions, clamped to [−1, 1]).
#[pyfunction]
#[pyo3(signature = (linear, max_tilt_rad=None, max_vertical_speed_mps=None))]
pub fn control_from_cmd_vel<'py>(
    py: Python<'py>,
    linear: &Bound<'_, PyAny>,
    max_tilt_rad: Option<f64>,
    max_vertical_speed_mps: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let s = driver(max_tilt_rad, max_vertical_speed_mps)?;
    let cmd = CmdVel {
        linear: numbers::<3>(linear, "linear")?,
        angular: [0.0; 3],
    };
    let u = s.control(&cmd);
    array(py, &[3], vec![u[0], u[1], u[2]])
}
