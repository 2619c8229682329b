//! Prediction evaluation (the paper's Fig. 4): position error along the horizon of the CVM, the
//! learned models and the privileged open-loop MPC on demonstration test sets.

use std::path::{Path, PathBuf};

use serde::Serialize;
use swarmcast_core::neighbourhood::Neighbourhood;
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::sim::{AgentObservation, ObstacleObservation};
use swarmcast_core::world::Vec3;
use swarmcast_io::dataset::DemoLog;
use swarmcast_io::windows::windows;
use swarmcast_lstm::{LstmPredictor, ModelSource};
use swarmcast_mpc::MpcConfig;
use swarmcast_planners::{ConstantVelocityPredictor, OpenLoopMpcPredictor};

use crate::error::{bad_option, Result};
use crate::progress::{Progress, Task};

/// One curve of Fig. 4.
#[derive(Clone, Debug, Serialize)]
pub struct PredictionCurve {
    /// Data set name (file stem).
    pub dataset: String,
    /// Method name.
    pub method: String,
    /// Samples (query-steps).
    pub samples: usize,
    /// Mean 3D position error at horizon steps 1…T_H (m).
    pub error_m: Vec<f64>,
    /// Standard deviation at each step (m).
    pub std_m: Vec<f64>,
}

enum Method {
    Cvm(ConstantVelocityPredictor),
    Lstm(String, Box<LstmPredictor>),
    OpenLoop(Box<OpenLoopMpcPredictor>),
}

impl Method {
    fn name(&self) -> String {
        match self {
            Method::Cvm(p) => p.name(),
            Method::Lstm(name, _) => name.clone(),
            Method::OpenLoop(p) => p.name(),
        }
    }
    fn predictor(&mut self) -> &mut dyn Predictor {
        match self {
            Method::Cvm(p) => p,
            Method::Lstm(_, p) => p.as_mut(),
            Method::OpenLoop(p) => p.as_mut(),
        }
    }
}

fn frame_observations(
    log: &DemoLog,
    t: usize,
    robots: &mut Vec<AgentObservation>,
    obstacles: &mut Vec<ObstacleObservation>,
) {
    let f = |a: &ndarray::Array3<f32>, k: usize, i: usize| {
        [
            a[[k, i, 0]] as f64,
            a[[k, i, 1]] as f64,
            a[[k, i, 2]] as f64,
        ]
    };
    robots.clear();
    robots.extend((0..log.robots()).map(|i| AgentObservation {
        position: f(&log.position, t, i),
        velocity: f(&log.velocity, t, i),
    }));
    obstacles.clear();
    obstacles.extend((0..log.obstacles()).map(|o| ObstacleObservation {
        position: f(&log.obstacle_position, t, o),
        velocity: f(&log.obstacle_velocity, t, o),
        semi_axes: [
            log.obstacle_semi_axes[[o, 0]] as f64,
            log.obstacle_semi_axes[[o, 1]] as f64,
            log.obstacle_semi_axes[[o, 2]] as f64,
        ],
    }));
}

/// Evaluates every method on one data set.
fn evaluate_dataset(
    name: &str,
    log: &DemoLog,
    methods: &mut [Method],
    stride: usize,
    horizon: usize,
    task: &dyn Task,
) -> Vec<PredictionCurve> {
    let t_o = 20;
    let all = windows(log, t_o, horizon);
    let mut sums = vec![vec![0.0f64; horizon]; methods.len()];
    let mut squares = vec![vec![0.0f64; horizon]; methods.len()];
    let mut samples = 0usize;
    let mut memory = ObservationMemory::new(t_o);
    let (mut robots, mut obstacles) = (Vec::new(), Vec::new());
    let mut out: Vec<Vec3> = Vec::new();
    let mut queries: Vec<usize> = Vec::new();
    let mut goals: Vec<Vec3> = Vec::new();
    let mut w = 0;
    while w < all.len() {
        let t = all[w].t;
        queries.clear();
        while w < all.len() && all[w].t == t {
            queries.push(all[w].query);
            w += 1;
        }
        if t % stride != 0 {
            continue;
        }
        // The memory holds exactly the window's T_O samples (no padding in evaluation).
        memory.clear();
        for k in (t + 1 - t_o)..=t {
            frame_observations(log, k, &mut robots, &mut obstacles);
            memory.record_frame(k, log.dt_s, &robots, &obstacles);
        }
        goals.clear();
        goals.extend((0..log.robots()).map(|i| {
            [
                log.goal[[t, i, 0]] as f64,
                log.goal[[t, i, 1]] as f64,
                log.goal[[t, i, 2]] as f64,
            ]
        }));
        out.resize(queries.len() * horizon, [0.0; 3]);
        for (mi, method) in methods.iter_mut().enumerate() {
            if let Method::OpenLoop(p) = method {
                p.set_goals(&goals);
            }
            method
                .predictor()
                .predict(&memory, usize::MAX, &queries, horizon, &mut out);
            for (qi, &q) in queries.iter().enumerate() {
                for k in 0..horizon {
                    let truth = [
                        log.position[[t + 1 + k, q, 0]] as f64,
                        log.position[[t + 1 + k, q, 1]] as f64,
                        log.position[[t + 1 + k, q, 2]] as f64,
                    ];
                    let e = swarmcast_core::world::distance(&out[qi * horizon + k], &truth);
                    sums[mi][k] += e;
                    squares[mi][k] += e * e;
                }
            }
        }
        samples += queries.len();
        task.inc(1);
    }
    methods
        .iter()
        .enumerate()
        .map(|(mi, m)| {
            let n = samples.max(1) as f64;
            let mean: Vec<f64> = sums[mi].iter().map(|s| s / n).collect();
            let std = squares[mi]
                .iter()
                .zip(&mean)
                .map(|(sq, mu)| (sq / n - mu * mu).max(0.0).sqrt())
                .collect();
            PredictionCurve {
                dataset: name.to_string(),
                method: m.name(),
                samples,
                error_m: mean,
                std_m: std,
            }
        })
        .collect()
}

/// Evaluates CVM, every model in `models` and (unless `no_mpc`) the open-loop MPC on every data
/// set (every robot a query at every `stride`-th step) and writes `out/prediction.{json,png}`.
/// Each model encodes every robot and obstacle, and once more per entry of `neighbourhoods`
/// only those of each query's neighbourhood (labelled `MODEL k=K`).
pub fn eval_prediction(
    data: &[PathBuf],
    models: &[ModelSource],
    neighbourhoods: &[Neighbourhood],
    stride: usize,
    no_mpc: bool,
    out: &Path,
    progress: &dyn Progress,
) -> Result<Vec<PredictionCurve>> {
    let (curves, dt) = prediction_curves(data, models, neighbourhoods, stride, no_mpc, progress)?;
    swarmcast_io::json::write_json(&out.join("prediction.json"), &curves)?;
    write_plot(&out.join("prediction.png"), &curves, dt)?;
    Ok(curves)
}

/// One line per curve: the errors at 0.25 / 0.5 / 0.75 / 1 s.
pub fn curve_line(c: &PredictionCurve) -> String {
    let at = |k: usize| c.error_m.get(k).copied().unwrap_or(f64::NAN);
    format!(
        "{:<12} {:<16} {:>6} samples  error at 0.25/0.5/0.75/1.0 s: {:.3} / {:.3} / {:.3} / {:.3} m",
        c.dataset,
        c.method,
        c.samples,
        at(4),
        at(9),
        at(14),
        at(19)
    )
}

/// The curves of [`eval_prediction`] without writing anything, and the data's sampling time (s).
/// Every model and data set is read before the first evaluation, so bad input fails fast.
pub fn prediction_curves(
    data: &[PathBuf],
    model_sources: &[ModelSource],
    neighbourhoods: &[Neighbourhood],
    stride: usize,
    no_mpc: bool,
    progress: &dyn Progress,
) -> Result<(Vec<PredictionCurve>, f64)> {
    if stride == 0 {
        return Err(bad_option("--stride", "must be at least 1"));
    }
    let horizon = 20;
    let mut models = Vec::new();
    for source in model_sources {
        let predictor = source.predictor()?;
        for near in neighbourhoods {
            near.check()
                .map_err(|(field, reason)| bad_option(&format!("neighbourhood.{field}"), reason))?;
            models.push((
                format!("{} k={}", source.label(), near.encoded_robots),
                predictor.clone().with_neighbourhood(*near),
            ));
        }
        models.insert(
            models.len() - neighbourhoods.len(),
            (source.label(), predictor),
        );
    }
    let logs = data
        .iter()
        .map(|path| DemoLog::read(path).map(|log| (path, log)))
        .collect::<Result<Vec<_>, _>>()?;
    let mut curves = Vec::new();
    let mut dt = 0.05;
    for (path, log) in &logs {
        dt = log.dt_s;
        let name = path
            .file_stem()
            .map_or("data".into(), |s| s.to_string_lossy().into_owned());
        let mut methods = vec![Method::Cvm(ConstantVelocityPredictor)];
        for (label, p) in &models {
            methods.push(Method::Lstm(label.clone(), Box::new(p.clone())));
        }
        if !no_mpc {
            let cfg = MpcConfig {
                model: swarmcast_core::model::VehicleModel::bebop(log.dt_s),
                robot_radius_m: log.robot_radius_m,
                // The demonstrating planner's setting (see `generate`).
                vertical_starts: false,
                ..MpcConfig::default()
            };
            methods.push(Method::OpenLoop(Box::new(OpenLoopMpcPredictor::new(
                cfg,
                log.robots(),
                log.obstacles(),
            ))));
        }
        let task = progress.task(&name, (log.frames() / stride) as u64);
        let result = evaluate_dataset(&name, log, &mut methods, stride, horizon, task.as_ref());
        drop(task);
        for c in &result {
            progress.note(&curve_line(c));
        }
        curves.extend(result);
    }
    Ok((curves, dt))
}

/// Fig. 4 as a PNG: one panel per data set, one curve per method, 30 % of the std as a band.
pub fn write_plot(path: &Path, curves: &[PredictionCurve], dt: f64) -> Result<()> {
    let series: Vec<swarmcast_io::plot::Curve> = curves
        .iter()
        .map(|c| swarmcast_io::plot::Curve {
            panel: c.dataset.clone(),
            label: c.method.clone(),
            x: (1..=c.error_m.len()).map(|k| k as f64 * dt).collect(),
            y: c.error_m.clone(),
            band: c.std_m.iter().map(|s| 0.3 * s).collect(),
        })
        .collect();
    swarmcast_io::plot::write_curves_png(
        path,
        &series,
        "prediction horizon (s)",
        "position error (m)",
    )?;
    Ok(())
}
