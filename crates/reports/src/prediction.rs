//! Prediction evaluation (the paper's Fig. 4): position error along the horizon of the CVM, the
//! learned models and the privileged open-loop MPC on demonstration test sets.

use std::path::{Path, PathBuf};

use serde::Serialize;
use swarmcast_core::neighbourhood::Neighbourhood;
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::sim::{AgentObservation, ObstacleObservation};
use swarmcast_core::world::Vec3;
use swarmcast_data::dataset::DemoLog;
use swarmcast_data::sensed::{sensed_copy, InputNoise};
use swarmcast_data::windows::windows;
use swarmcast_lstm::{LstmPredictor, ModelSource};
use swarmcast_mpc::{MpcConfig, MpcSettings};
use swarmcast_planners::{ConstantVelocityPredictor, OpenLoopMpcPredictor};

use swarmcast_eval::error::{bad_option, Result};
use swarmcast_eval::progress::{Progress, Task};

/// One curve of Fig. 4.
#[derive(Clone, Debug, Serialize)]
pub struct PredictionCurve {
    /// Data set name (file stem).
    pub dataset: String,
    /// Method name.
    pub method: String,
    /// The position noise (std per axis, m) of the sensed inputs the methods were fed, if any
    /// (`eval-prediction --input-noise`); errors are always against the true positions.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_noise_m: Option<f64>,
    /// Samples (query-steps).
    pub samples: usize,
    /// Mean 3D position error at horizon steps 1…T_H (m).
    pub error_m: Vec<f64>,
    /// Standard deviation at each step (m).
    pub std_m: Vec<f64>,
    /// The mean error of the samples in each [`Condition`] at the prediction time, in
    /// [`Condition::ALL`] order.
    pub by_condition: Vec<ConditionCurve>,
}

/// Speed below which a query counts as slow: hovering, starting, stopping, yielding (m/s).
pub const SLOW_MPS: f64 = 0.25;
/// Centre distance below which a query's nearest other robot counts as near (m).
pub const NEAR_M: f64 = 1.5;

/// A subset of the samples, by the query's state at the prediction time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Condition {
    /// The query's speed is below [`SLOW_MPS`].
    Slow,
    /// The query's speed is at least [`SLOW_MPS`].
    Moving,
    /// Another robot's centre is within [`NEAR_M`] of the query's.
    NearRobot,
    /// No other robot within [`NEAR_M`] (or none at all).
    NoRobotNear,
}

impl Condition {
    /// Every condition: two splits of all samples.
    pub const ALL: [Condition; 4] = [
        Condition::Slow,
        Condition::Moving,
        Condition::NearRobot,
        Condition::NoRobotNear,
    ];

    /// How the figure and the tables name it.
    pub fn label(self) -> &'static str {
        match self {
            Condition::Slow => "speed < 0.25 m/s",
            Condition::Moving => "speed ≥ 0.25 m/s",
            Condition::NearRobot => "a robot within 1.5 m",
            Condition::NoRobotNear => "no robot within 1.5 m",
        }
    }

    /// Which of [`Condition::ALL`] query `q` of `log` meets at step `t` (its speed and its
    /// nearest robot computed once for all four).
    fn met_by(log: &DemoLog, t: usize, q: usize) -> [bool; 4] {
        let at = |a: &ndarray::Array3<f32>, i: usize| {
            [
                a[[t, i, 0]] as f64,
                a[[t, i, 1]] as f64,
                a[[t, i, 2]] as f64,
            ]
        };
        let slow = swarmcast_core::world::distance(&at(&log.velocity, q), &[0.0; 3]) < SLOW_MPS;
        let p = at(&log.position, q);
        let near = (0..log.robots())
            .filter(|&j| j != q)
            .any(|j| swarmcast_core::world::distance(&at(&log.position, j), &p) < NEAR_M);
        Condition::ALL.map(|c| match c {
            Condition::Slow => slow,
            Condition::Moving => !slow,
            Condition::NearRobot => near,
            Condition::NoRobotNear => !near,
        })
    }
}

/// The mean error along the horizon of the samples meeting one condition.
#[derive(Clone, Debug, Serialize)]
pub struct ConditionCurve {
    /// Which samples.
    pub condition: Condition,
    /// How many.
    pub samples: usize,
    /// Mean 3D position error at horizon steps 1…T_H (m); NaN where there are no samples.
    pub error_m: Vec<f64>,
}

enum Method {
    Cvm(ConstantVelocityPredictor),
    Lstm(String, Box<LstmPredictor>),
    OpenLoop(Box<OpenLoopMpcPredictor>),
    /// The demonstrating planner's own plans, logged in the data set: the paper's privileged
    /// reference (it knows every goal and the other robots' plans).
    LoggedPlan,
}

/// The name of the logged-plan reference in the results.
pub const LOGGED_PLAN: &str = "open-loop-mpc";

impl Method {
    fn name(&self) -> String {
        match self {
            Method::Cvm(p) => p.name(),
            Method::Lstm(name, _) => name.clone(),
            Method::OpenLoop(p) => p.name(),
            Method::LoggedPlan => LOGGED_PLAN.into(),
        }
    }
}

/// Whether `log` holds the demonstrating planner's plan, N ≥ `horizon` stages long, at every
/// frame that the evaluation with `stride` uses; else why not.
fn logged_plans_cover(log: &DemoLog, stride: usize, horizon: usize) -> Result<(), String> {
    let Some(plans) = &log.plans else {
        return Err("no logged plans (generate with a plan stride, `plan_stride`)".into());
    };
    if plans.stages() < horizon {
        return Err(format!(
            "its logged plans have {} stages, fewer than the horizon {horizon}",
            plans.stages()
        ));
    }
    match windows(log, 20, horizon)
        .iter()
        .map(|w| w.t)
        .find(|&t| t % stride == 0 && plans.row_of(t).is_none())
    {
        Some(t) => Err(format!(
            "no logged plan at frame {t} (the stride must be a multiple of the logging stride)"
        )),
        None => Ok(()),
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

/// Frames of observed history before each prediction (T_O).
const HISTORY_FRAMES: usize = 20;

/// Evaluates every method on one data set: the methods see `inputs` (the log itself, or its
/// sensed copy), their errors are measured against the true positions of `log`.
#[allow(clippy::too_many_arguments)]
fn evaluate_dataset(
    name: &str,
    log: &DemoLog,
    inputs: &DemoLog,
    methods: &mut [Method],
    stride: usize,
    horizon: usize,
    task: &dyn Task,
) -> Vec<PredictionCurve> {
    let t_o = HISTORY_FRAMES;
    let all = windows(log, t_o, horizon);
    let mut sums = vec![vec![0.0f64; horizon]; methods.len()];
    let mut squares = vec![vec![0.0f64; horizon]; methods.len()];
    let mut samples = 0usize;
    // Per condition: per-method error sums, and the sample count.
    let conditions = Condition::ALL;
    let mut condition_sums = vec![vec![vec![0.0f64; horizon]; methods.len()]; conditions.len()];
    let mut condition_samples = vec![0usize; conditions.len()];
    let mut meets: Vec<[bool; 4]> = Vec::new();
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
        if !t.is_multiple_of(stride) {
            continue;
        }
        // The memory holds exactly the window's T_O samples (no padding in evaluation).
        memory.clear();
        for k in (t + 1 - t_o)..=t {
            frame_observations(inputs, k, &mut robots, &mut obstacles);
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
        meets.clear();
        meets.extend(queries.iter().map(|&q| Condition::met_by(log, t, q)));
        for m in &meets {
            for (ci, &holds) in m.iter().enumerate() {
                condition_samples[ci] += usize::from(holds);
            }
        }
        for (mi, method) in methods.iter_mut().enumerate() {
            match method {
                Method::Cvm(p) => p.predict(&memory, usize::MAX, &queries, horizon, &mut out),
                Method::Lstm(_, p) => p.predict(&memory, usize::MAX, &queries, horizon, &mut out),
                Method::OpenLoop(p) => {
                    p.set_goals(&goals);
                    p.predict(&memory, usize::MAX, &queries, horizon, &mut out)
                }
                Method::LoggedPlan => {
                    let plans = log.plans.as_ref().expect("checked before the evaluation");
                    let row = plans.row_of(t).expect("checked before the evaluation");
                    for (qi, &q) in queries.iter().enumerate() {
                        for k in 0..horizon {
                            out[qi * horizon + k] =
                                std::array::from_fn(|d| plans.positions[[row, q, k, d]] as f64);
                        }
                    }
                }
            }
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
                    for (ci, &holds) in meets[qi].iter().enumerate() {
                        if holds {
                            condition_sums[ci][mi][k] += e;
                        }
                    }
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
            let by_condition = conditions
                .iter()
                .enumerate()
                .map(|(ci, &condition)| {
                    let n = condition_samples[ci];
                    ConditionCurve {
                        condition,
                        samples: n,
                        error_m: condition_sums[ci][mi]
                            .iter()
                            .map(|s| if n == 0 { f64::NAN } else { s / n as f64 })
                            .collect(),
                    }
                })
                .collect();
            PredictionCurve {
                dataset: name.to_string(),
                method: m.name(),
                input_noise_m: None,
                samples,
                error_m: mean,
                std_m: std,
                by_condition,
            }
        })
        .collect()
}

/// What the predictors are fed in [`eval_prediction`]: the logged true states, or Kalman
/// estimates of noisy positions (every segment, `fraction` ignored) drawn from `seed`.
#[derive(Clone, Debug, Default)]
pub struct PredictionInputs {
    /// Sensing noise and filter, if any.
    pub noise: Option<InputNoise>,
    /// Seed of the noise draws.
    pub seed: u64,
}

/// What `eval-prediction` measures: the data, the methods and what they are fed.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PredictionOptions {
    /// Test data sets (`.npz` of `generate`).
    pub data: Vec<PathBuf>,
    /// The learned models (empty: every shipped model).
    pub models: Vec<ModelSource>,
    /// Use every `stride`-th time step of a data set (every robot is a query at each).
    pub stride: usize,
    /// Leave out the open-loop MPC baseline (the slowest).
    pub no_mpc: bool,
    /// Also evaluate each model encoding only the K nearest robots of each query, for each K
    /// here (within `radius_m`, and its 10 nearest obstacles).
    pub neighbours: Vec<usize>,
    /// Radius of those neighbourhoods (m).
    pub radius_m: f64,
    /// Feed the predictors Kalman estimates of positions measured with this noise (std per
    /// axis, m), as a robot with `[sensing]` sees them; errors stay against the true positions.
    pub input_noise_m: Option<f64>,
    /// The sensing filters' white-acceleration density ((m/s²)²·s), as `[sensing]
    /// filter_accel_psd`.
    pub input_noise_psd: f64,
    /// Seed of the input-noise draws.
    pub input_noise_seed: u64,
}

impl Default for PredictionOptions {
    /// Every shipped model, every 10th step, with the MPC baseline, true states.
    fn default() -> Self {
        Self {
            data: Vec::new(),
            models: Vec::new(),
            stride: 10,
            no_mpc: false,
            neighbours: Vec::new(),
            radius_m: 12.0,
            input_noise_m: None,
            input_noise_psd: 1.0,
            input_noise_seed: 0,
        }
    }
}

/// Runs `options` ([`eval_prediction`]) and also writes `out/prediction.md`, a results page under
/// `provenance`.
pub fn eval_prediction_page(
    options: &PredictionOptions,
    out: &Path,
    provenance: &swarmcast_io::results::Provenance,
    progress: &dyn Progress,
) -> Result<Vec<PredictionCurve>> {
    let models = if options.models.is_empty() {
        swarmcast_lstm::ShippedModel::ALL
            .map(ModelSource::Shipped)
            .to_vec()
    } else {
        options.models.clone()
    };
    let neighbourhoods: Vec<_> = (options.neighbours.iter())
        .map(|&k| Neighbourhood {
            radius_m: options.radius_m,
            encoded_robots: k,
            ..Default::default()
        })
        .collect();
    let inputs = PredictionInputs {
        noise: (options.input_noise_m)
            .map(|std| InputNoise::single(std, 1.0, options.input_noise_psd)),
        seed: options.input_noise_seed,
    };
    let curves = eval_prediction(
        &options.data,
        &models,
        &neighbourhoods,
        options.stride,
        options.no_mpc,
        inputs,
        out,
        progress,
    )?;
    let page = curves_markdown(&curves);
    let title = "Prediction error along the horizon";
    swarmcast_io::results::write_page(&out.join("prediction.md"), provenance, title, &page)?;
    Ok(curves)
}

/// Evaluates CVM, every model in `models` and (unless `no_mpc`) the open-loop MPC on every data
/// set (every robot a query at every `stride`-th step) and writes `out/prediction.{json,png}`.
/// Each model encodes every robot and obstacle, and once more per entry of `neighbourhoods`
/// only those of each query's neighbourhood (labelled `MODEL k=K`).
#[allow(clippy::too_many_arguments)]
pub fn eval_prediction(
    data: &[PathBuf],
    models: &[ModelSource],
    neighbourhoods: &[Neighbourhood],
    stride: usize,
    no_mpc: bool,
    inputs: PredictionInputs,
    out: &Path,
    progress: &dyn Progress,
) -> Result<Vec<PredictionCurve>> {
    let (curves, dt) = prediction_curves(
        data,
        models,
        neighbourhoods,
        stride,
        no_mpc,
        inputs,
        progress,
    )?;
    swarmcast_io::json::write_json(&out.join("prediction.json"), &curves)?;
    write_plot(&out.join("prediction.png"), &curves, dt)?;
    write_condition_plot(&out.join("prediction-conditions.png"), &curves, dt)?;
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
    inputs: PredictionInputs,
    progress: &dyn Progress,
) -> Result<(Vec<PredictionCurve>, f64)> {
    if stride == 0 {
        return Err(bad_option("stride", "must be at least 1"));
    }
    let noise = inputs.noise.map(|n| InputNoise { fraction: 1.0, ..n });
    if let Some(n) = &noise {
        n.check()
            .map_err(|(field, reason)| bad_option(field, reason))?;
        if n.levels_m.len() != 1 {
            return Err(bad_option(
                "input_noise.levels_m",
                "give one noise level to evaluate with",
            ));
        }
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
    for (index, (path, log)) in logs.iter().enumerate() {
        dt = log.dt_s;
        let sensed = noise
            .as_ref()
            .map(|n| sensed_copy(log, n, inputs.seed, index as u64).log);
        // A conditioned model is told the world of this data set: its plant, and the estimates'
        // noise where the inputs are sensed.
        let condition = swarmcast_lstm::Condition {
            estimated: noise.is_some(),
            position_std_m: noise.as_ref().map_or(0.0, |n| n.levels_m[0]),
            command_delay_s: log.plant.command_delay_steps as f64 * log.dt_s,
        };
        let name = path
            .file_stem()
            .map_or("data".into(), |s| s.to_string_lossy().into_owned());
        let mut methods = vec![Method::Cvm(ConstantVelocityPredictor)];
        for (label, p) in &models {
            methods.push(Method::Lstm(
                label.clone(),
                Box::new(p.clone().with_condition(condition)),
            ));
        }
        if !no_mpc {
            // The demonstrating planner's settings (see `generate`).
            let settings = MpcSettings {
                vertical_starts: false,
                gradient_tolerance: 0.0,
                ..MpcSettings::default()
            };
            let cfg = MpcConfig {
                model: swarmcast_core::model::VehicleModel::bebop(log.dt_s),
                robot_radius_m: log.robot_radius_m,
                ..MpcConfig::with_settings(settings)
            };
            methods.push(Method::OpenLoop(Box::new(OpenLoopMpcPredictor::new(
                cfg,
                log.robots(),
                log.obstacles(),
            ))));
        }
        match logged_plans_cover(log, stride, horizon) {
            Ok(()) => methods.push(Method::LoggedPlan),
            Err(why) if log.plans.is_some() => {
                progress.note(&format!("{name}: no {LOGGED_PLAN} curve: {why}"))
            }
            Err(_) => {}
        }
        let task = progress.task(&name, (log.frames() / stride) as u64);
        let mut result = evaluate_dataset(
            &name,
            log,
            sensed.as_ref().unwrap_or(log),
            &mut methods,
            stride,
            horizon,
            task.as_ref(),
        );
        drop(task);
        if result.first().is_none_or(|c| c.samples == 0) {
            return Err(bad_option(
                "stride",
                format!(
                    "{stride} leaves no prediction window in {} ({} frames; a window is {} \
                     consecutive frames of one segment, its last observed frame a multiple of the stride)",
                    path.display(),
                    log.frames(),
                    HISTORY_FRAMES + horizon
                ),
            ));
        }
        for c in result.iter_mut() {
            c.input_noise_m = noise.as_ref().map(|n| n.levels_m[0]);
            progress.note(&curve_line(c));
        }
        curves.extend(result);
    }
    Ok((curves, dt))
}

/// The errors by condition, every data set pooled (sample-weighted): one panel per
/// [`Condition`], one curve per method.
pub fn pooled_by_condition(
    curves: &[PredictionCurve],
) -> Vec<(Condition, String, usize, Vec<f64>)> {
    let mut methods: Vec<&str> = Vec::new();
    for c in curves {
        if !methods.contains(&c.method.as_str()) {
            methods.push(&c.method);
        }
    }
    let mut pooled = Vec::new();
    for (ci, &condition) in Condition::ALL.iter().enumerate() {
        for method in &methods {
            let mut samples = 0;
            let mut sum: Vec<f64> = Vec::new();
            for c in curves.iter().filter(|c| c.method == *method) {
                let Some(part) = c.by_condition.get(ci) else {
                    continue;
                };
                if part.samples == 0 {
                    continue;
                }
                sum.resize(part.error_m.len(), 0.0);
                for (s, e) in sum.iter_mut().zip(&part.error_m) {
                    *s += e * part.samples as f64;
                }
                samples += part.samples;
            }
            let mean = sum.iter().map(|s| s / samples.max(1) as f64).collect();
            pooled.push((condition, method.to_string(), samples, mean));
        }
    }
    pooled
}

fn write_condition_plot(path: &Path, curves: &[PredictionCurve], dt: f64) -> Result<()> {
    let series: Vec<swarmcast_io::plot::Curve> = pooled_by_condition(curves)
        .into_iter()
        .filter(|(_, _, samples, _)| *samples > 0)
        .map(
            |(condition, method, samples, error)| swarmcast_io::plot::Curve {
                panel: format!("{} ({samples} samples)", condition.label()),
                label: method,
                x: (1..=error.len()).map(|k| k as f64 * dt).collect(),
                band: vec![0.0; error.len()],
                y: error,
            },
        )
        .collect();
    swarmcast_io::plot::write_curves_png(
        path,
        &series,
        "prediction horizon (s)",
        "position error (m), all sets",
    )?;
    Ok(())
}

/// Fig. 4 as a PNG: one panel per data set, one curve per method, 30 % of the std as a band.
pub fn write_plot(path: &Path, curves: &[PredictionCurve], dt: f64) -> Result<()> {
    let series: Vec<swarmcast_io::plot::Curve> = curves
        .iter()
        .map(|c| swarmcast_io::plot::Curve {
            panel: match c.input_noise_m {
                Some(std) => format!("{}, sensed inputs ({:.1} cm)", c.dataset, 100.0 * std),
                None => c.dataset.clone(),
            },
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

/// The results page body of a prediction evaluation: per data set, each method's mean position
/// error at 0.25, 0.5 and 1 s (horizon steps 5, 10 and 20 at Δt = 0.05 s, or the nearest) and
/// its ratio to CVM at the last step; then the same at the last step by the query's condition.
pub fn curves_markdown(curves: &[PredictionCurve]) -> String {
    use std::fmt::Write as _;
    let mut t = String::new();
    let mut datasets: Vec<&str> = curves.iter().map(|c| c.dataset.as_str()).collect();
    datasets.dedup();
    for dataset in datasets {
        let mine: Vec<&PredictionCurve> = curves.iter().filter(|c| c.dataset == dataset).collect();
        let horizon = mine.iter().map(|c| c.error_m.len()).max().unwrap_or(0);
        if horizon == 0 {
            continue;
        }
        let steps: Vec<usize> = [horizon / 4, horizon / 2, horizon]
            .into_iter()
            .map(|k| k.max(1))
            .collect();
        let cvm_last = mine
            .iter()
            .find(|c| c.method == "cvm")
            .and_then(|c| c.error_m.last().copied());
        let noise = mine[0].input_noise_m.map_or(String::new(), |n| {
            format!(", inputs sensed with {n} m of position noise")
        });
        let _ = writeln!(
            t,
            "## `{dataset}`{noise}\n\n| method | samples | error at step {} (m) | step {} (m) | step {} (m) | last step / CVM |\n|---|---|---|---|---|---|",
            steps[0], steps[1], steps[2]
        );
        for c in &mine {
            let at = |k: usize| {
                c.error_m
                    .get(k - 1)
                    .map_or("–".into(), |e| format!("{e:.3}"))
            };
            let ratio = match (c.error_m.last(), cvm_last) {
                (Some(e), Some(cvm)) if cvm > 0.0 => format!("{:.2}", e / cvm),
                _ => "–".into(),
            };
            let _ = writeln!(
                t,
                "| {} | {} | {} | {} | {} | {ratio} |",
                c.method,
                c.samples,
                at(steps[0]),
                at(steps[1]),
                at(steps[2])
            );
        }
        let _ = writeln!(
            t,
            "\nBy the query's state, error at the last step (m; samples):\n\n| method | {} |\n|---|{}",
            Condition::ALL.map(Condition::label).join(" | "),
            "---|".repeat(Condition::ALL.len())
        );
        for c in &mine {
            let cells: Vec<String> = Condition::ALL
                .iter()
                .map(|cond| {
                    c.by_condition
                        .iter()
                        .find(|b| b.condition == *cond)
                        .map_or("–".into(), |b| {
                            let e = b.error_m.last().copied().unwrap_or(f64::NAN);
                            format!("{e:.3} ({})", b.samples)
                        })
                })
                .collect();
            let _ = writeln!(t, "| {} | {} |", c.method, cells.join(" | "));
        }
        t.push('\n');
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array1, Array2, Array3};

    /// Robot 0 hovers at the origin; robot 1 flies past it along y = 1 m, speeding up.
    fn hover_and_pass(frames: usize, dt: f64) -> DemoLog {
        let mut position = Array3::<f32>::zeros((frames, 2, 3));
        let mut velocity = Array3::<f32>::zeros((frames, 2, 3));
        for k in 0..frames {
            let t = k as f64 * dt;
            position[[k, 0, 2]] = 1.0;
            // x = −3 + t + 0.25 t², v = 1 + 0.5 t.
            position[[k, 1, 0]] = (-3.0 + t + 0.25 * t * t) as f32;
            position[[k, 1, 1]] = 1.0;
            position[[k, 1, 2]] = 1.0;
            velocity[[k, 1, 0]] = (1.0 + 0.5 * t) as f32;
        }
        let goal = Array3::<f32>::ones((frames, 2, 3));
        DemoLog {
            position,
            velocity,
            goal,
            obstacle_position: Array3::zeros((frames, 0, 3)),
            obstacle_velocity: Array3::zeros((frames, 0, 3)),
            obstacle_semi_axes: Array2::zeros((0, 3)),
            segment: Array1::zeros(frames),
            dt_s: dt,
            robot_radius_m: 0.4,
            seed: 0,
            segment_ids: Array1::zeros(1),
            segment_solver_failures: Array1::zeros(1),
            segment_collision_events: Array1::zeros(1),
            plans: None,
            plant: Default::default(),
        }
    }

    #[test]
    fn errors_are_split_by_the_querys_speed_and_its_nearest_robot() {
        let log = hover_and_pass(100, 0.05);
        let mut methods = vec![Method::Cvm(ConstantVelocityPredictor)];
        let progress = swarmcast_eval::progress::NoProgress;
        let task = progress.task("test", 1);
        let curves = evaluate_dataset("test", &log, &log, &mut methods, 1, 20, task.as_ref());
        let cvm = &curves[0];
        let part =
            |c: Condition| &cvm.by_condition[Condition::ALL.iter().position(|x| *x == c).unwrap()];
        // Each split covers every sample once: one query hovering, one moving.
        let (slow, moving) = (part(Condition::Slow), part(Condition::Moving));
        assert_eq!(slow.samples + moving.samples, cvm.samples);
        assert_eq!(slow.samples, moving.samples);
        // Constant velocity is exact for the hovering robot and wrong for the accelerating one.
        assert!(slow.error_m.iter().all(|e| *e < 1e-6), "{:?}", slow.error_m);
        assert!(moving.error_m[19] > 0.05, "{:?}", moving.error_m);
        let (near, far) = (part(Condition::NearRobot), part(Condition::NoRobotNear));
        assert_eq!(near.samples + far.samples, cvm.samples);
        // The pass brings the robots within 1.5 m for part of the log, both counted each time.
        assert!(near.samples > 0 && far.samples > 0 && near.samples % 2 == 0);
        let expected_near = (19..80)
            .filter(|&t| {
                let x = log.position[[t, 1, 0]] as f64;
                (x * x + 1.0).sqrt() < NEAR_M
            })
            .count();
        assert_eq!(near.samples, 2 * expected_near);
        // Fed sensed inputs (2 cm noise, Kalman velocities), constant velocity is no longer
        // exact for the hovering robot; the splits still come from the true states.
        let noise = InputNoise::single(0.02, 1.0, 1.0);
        let sensed = sensed_copy(&log, &noise, 0, 0).log;
        let noisy = evaluate_dataset("test", &log, &sensed, &mut methods, 1, 20, task.as_ref());
        let noisy_slow = &noisy[0].by_condition[0];
        assert_eq!(noisy_slow.samples, slow.samples);
        assert!(noisy_slow.error_m[19] > 0.02, "{:?}", noisy_slow.error_m);
    }

    #[test]
    fn the_logged_plan_reference_reads_the_plan_made_at_the_query_frame() {
        let mut log = hover_and_pass(100, 0.05);
        // Plans at every 5th frame: the true future, plus 1 cm per stage for robot 1.
        let frames: Vec<usize> = (0..80).step_by(5).collect();
        let mut positions = ndarray::Array4::<f32>::zeros((frames.len(), 2, 20, 3));
        for (row, &t) in frames.iter().enumerate() {
            for q in 0..2 {
                for k in 0..20 {
                    for d in 0..3 {
                        positions[[row, q, k, d]] = log.position[[t + 1 + k, q, d]];
                    }
                    positions[[row, q, k, 2]] += 0.01 * q as f32 * (k + 1) as f32;
                }
            }
        }
        log.plans = Some(swarmcast_data::dataset::LoggedPlans {
            frames: frames.iter().map(|&t| t as i64).collect(),
            positions,
        });
        assert!(logged_plans_cover(&log, 10, 20).is_ok());
        assert!(logged_plans_cover(&log, 3, 20)
            .unwrap_err()
            .contains("frame 21"));
        assert!(logged_plans_cover(&log, 10, 25)
            .unwrap_err()
            .contains("stages"));
        let mut methods = vec![Method::LoggedPlan];
        let progress = swarmcast_eval::progress::NoProgress;
        let task = progress.task("test", 1);
        let curves = evaluate_dataset("test", &log, &log, &mut methods, 10, 20, task.as_ref());
        assert_eq!(curves[0].method, LOGGED_PLAN);
        // Half the queries exact, half off by 1 cm per stage.
        for (k, e) in curves[0].error_m.iter().enumerate() {
            let expected = 0.5 * 0.01 * (k + 1) as f64;
            assert!((e - expected).abs() < 1e-6, "stage {k}: {e} vs {expected}");
        }
    }
}
