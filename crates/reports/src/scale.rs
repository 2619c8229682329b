//! The scale benchmark (`swarmcast bench --scale`): one `random-goals` episode per team size and
//! planner, at a fixed density (the world grows with the team, goals stay as far away as in the
//! default world), the whole team planned on every core as a real-time deployment would, → `DIR/scale.json`, `DIR/scale.md` and a log-log plot of
//! the cost per robot-step against the team size, `DIR/scale.png`.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;
use swarmcast_core::config::PlannerSettings;
use swarmcast_core::metrics::{EpisodeMetrics, Percentiles};
use swarmcast_core::scenario::{Generator, Scenario, RANDOM_WORLD_RANGE_M};
use swarmcast_core::sim::Simulation;
use swarmcast_io::json::write_json;
use swarmcast_io::plot::{write_loglog_png, Curve};
use swarmcast_io::results::Provenance;
use swarmcast_lstm::ModelSource;

use crate::machine_reference::MachineReference;
use swarmcast_eval::error::{bad_option, Result};
use swarmcast_eval::progress::Progress;
use swarmcast_eval::team::TeamSpec;

/// What to measure.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScaleOptions {
    /// Team sizes.
    pub robots: Vec<usize>,
    /// Planners (names as `--planner` takes them).
    pub planners: Vec<String>,
    /// Model of the rnn planner.
    pub model: ModelSource,
    /// Simulated time per episode (s).
    pub duration_s: f64,
    /// Robots per square metre of floor: the world's side is √(n / density), rounded up.
    pub density_per_m2: f64,
    /// Moving obstacles per robot.
    pub obstacles_per_robot: f64,
    /// Scenario seed.
    pub seed: u64,
    /// Planner settings instead of the defaults (e.g. another neighbourhood).
    pub planner: Option<PlannerSettings>,
    /// Also write each episode's scenario and outputs to `DIR/ROBOTS-PLANNER/` (scenario.toml,
    /// episode.npz, metrics.json, trajectories.png).
    pub keep_episodes: bool,
}

impl Default for ScaleOptions {
    /// 10, 20, 50, 100 and 200 robots, cvm and rnn, 10 s, 0.1 robots and 0.1 obstacles per m²
    /// (the paper's 10 robots and 10 people in 10 × 10 m).
    fn default() -> Self {
        Self {
            robots: vec![10, 20, 50, 100, 200],
            planners: vec!["cvm".into(), "rnn".into()],
            model: ModelSource::default(),
            duration_s: 10.0,
            density_per_m2: 0.1,
            obstacles_per_robot: 1.0,
            seed: 0,
            planner: None,
            keep_episodes: false,
        }
    }
}

/// One measured episode.
#[derive(Clone, Debug, Serialize)]
pub struct ScaleRow {
    /// Team size.
    pub robots: usize,
    /// Planner.
    pub planner: String,
    /// Side of the square world (m).
    pub world_m: u32,
    /// Moving obstacles.
    pub obstacles: usize,
    /// One robot's whole step (prediction + NMPC), ms.
    pub step_ms: Percentiles,
    /// Its prediction part, ms.
    pub prediction_ms: Percentiles,
    /// The whole team's step (all robots, wall time on every core, simulation included), ms.
    pub team_step_ms: Percentiles,
    /// Simulated time over wall time (≥ 1: faster than real time).
    pub real_time_factor: f64,
    /// Peak resident memory of the process during the episode (MB; `None` where the operating
    /// system does not say).
    pub peak_memory_mb: Option<f64>,
    /// Robot–robot plus robot–obstacle collision events.
    pub collision_events: usize,
    /// Smallest centre distance between two robots (m).
    pub min_separation_m: f64,
    /// Goals reached by the whole team.
    pub goals_reached: usize,
    /// Goals reached per robot and minute (comparable across team sizes).
    pub goals_per_robot_minute: f64,
    /// Robot-steps whose solve failed (the fallback acted).
    pub solver_failures: usize,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// The machine unit measured just before this episode (ms; a fixed workload no change to
    /// swarmcast touches, [`MachineReference`]), so that rows measured in a slow phase of a
    /// shared machine can be told apart and timings compare as ratios to it.
    pub machine_unit_ms: f64,
}

/// Side of the square around a robot in which its goals are drawn (m): the default world's
/// random region, so that a goal is as far in a 45 m world as in the paper's 10 m one.
pub const GOAL_SQUARE_M: f64 = 8.0;

/// The scenario of team size `robots`: `random-goals` in the world of the requested density,
/// each goal drawn within [`GOAL_SQUARE_M`] of the robot (see
/// [`Scenario::with_local_goals`]).
pub fn scale_scenario(options: &ScaleOptions, robots: usize) -> Result<Scenario> {
    let side = (robots as f64 / options.density_per_m2).sqrt().ceil() as u32;
    let world_m = side.max(10);
    if !RANDOM_WORLD_RANGE_M.contains(&world_m) {
        return Err(bad_option(
            "density_per_m2",
            format!("{robots} robots at this density need a {world_m} m world"),
        ));
    }
    let obstacles = (robots as f64 * options.obstacles_per_robot).round() as usize;
    let obstacles = obstacles.min(Generator::random_goals_capacity(world_m).1);
    let mut scenario = Generator::random_goals(robots, obstacles, world_m)?
        .generate(0, options.seed)
        .with_local_goals(GOAL_SQUARE_M, options.seed);
    scenario.time_limit_s = options.duration_s;
    if let Some(planner) = &options.planner {
        scenario.planner = planner.clone();
    }
    Ok(scenario)
}

/// Runs every (team size, planner) episode and writes `out/scale.{json,png}` ([`write_page`]
/// writes `scale.md`).
pub fn scale(out: &Path, options: &ScaleOptions, progress: &dyn Progress) -> Result<Vec<ScaleRow>> {
    if options.robots.is_empty() || options.planners.is_empty() {
        return Err(bad_option("robots", "needs at least one size and planner"));
    }
    if !(options.duration_s.is_finite() && options.duration_s > 0.0 && options.duration_s <= 600.0)
    {
        return Err(bad_option(
            "duration_s",
            format!("must be in (0, 600] s, got {}", options.duration_s),
        ));
    }
    if !(options.density_per_m2.is_finite() && options.density_per_m2 > 0.0) {
        return Err(bad_option(
            "density_per_m2",
            "must be a positive number of robots per m²",
        ));
    }
    if !(options.obstacles_per_robot.is_finite() && options.obstacles_per_robot >= 0.0) {
        return Err(bad_option("obstacles_per_robot", "must be ≥ 0"));
    }
    let teams: Vec<TeamSpec> = options
        .planners
        .iter()
        .map(|p| TeamSpec::parse_with_model(p, None, Some(&options.model)))
        .collect::<Result<_>>()?;
    // Check every size before the first long episode.
    let scenarios: Vec<Scenario> = options
        .robots
        .iter()
        .map(|&n| scale_scenario(options, n))
        .collect::<Result<_>>()?;
    let mut rows = Vec::new();
    for scenario in &scenarios {
        for team in &teams {
            let unit_ms = MachineReference::measure().unit_ms();
            let folder = options
                .keep_episodes
                .then(|| out.join(format!("{}-{}", scenario.robots.len(), team.name())));
            let mut row = measure(scenario, team, folder.as_deref(), progress)?;
            row.machine_unit_ms = unit_ms;
            progress.note(&row_line(&row));
            rows.push(row);
        }
    }
    write_json(&out.join("scale.json"), &rows)?;
    let curves: Vec<Curve> = teams
        .iter()
        .map(|t| {
            let mine: Vec<&ScaleRow> = rows.iter().filter(|r| r.planner == t.name()).collect();
            Curve {
                panel: String::new(),
                label: format!("{} robot-step p50", t.name()),
                x: mine.iter().map(|r| r.robots as f64).collect(),
                y: mine.iter().map(|r| r.step_ms.p50).collect(),
                band: Vec::new(),
            }
        })
        .collect();
    write_loglog_png(
        &out.join("scale.png"),
        "cost per robot-step against team size (equal density)",
        &curves,
        "robots",
        "robot-step p50 (ms)",
    )?;
    Ok(rows)
}

fn measure(
    scenario: &Scenario,
    team: &TeamSpec,
    keep: Option<&Path>,
    progress: &dyn Progress,
) -> Result<ScaleRow> {
    let n = scenario.robots.len();
    let mut planner = team.build(scenario, true)?;
    reset_peak_memory();
    let mut sim = Simulation::new(scenario, 0);
    let steps = scenario.max_steps() as u64;
    let task = progress.task(&format!("{} robots, {}", n, team.name()), steps);
    let mut team_step_ms = Vec::with_capacity(steps as usize);
    let start = Instant::now();
    while !sim.finished() {
        let t = Instant::now();
        sim.step(planner.as_mut());
        team_step_ms.push(t.elapsed().as_secs_f64() * 1e3);
        task.inc(1);
    }
    let wall_s = start.elapsed().as_secs_f64();
    drop(task);
    let peak_memory_mb = peak_memory_mb();
    let log = sim.into_log();
    let m = EpisodeMetrics::from_log(&log);
    if let Some(dir) = keep {
        swarmcast_io::atomic::write_bytes_atomic(
            &dir.join("scenario.toml"),
            scenario.to_toml_string().as_bytes(),
        )?;
        let episode = swarmcast_eval::Episode {
            log,
            metrics: m.clone(),
            world: scenario.world,
        };
        swarmcast_eval::write_episode_outputs(dir, &episode, false)?;
    }
    Ok(row_of(
        scenario,
        team,
        &m,
        &team_step_ms,
        wall_s,
        peak_memory_mb,
    ))
}

fn row_of(
    scenario: &Scenario,
    team: &TeamSpec,
    m: &EpisodeMetrics,
    team_step_ms: &[f64],
    wall_s: f64,
    peak_memory_mb: Option<f64>,
) -> ScaleRow {
    let n = scenario.robots.len();
    let goals: usize = m.robots.iter().map(|r| r.goals_reached).sum();
    ScaleRow {
        robots: n,
        planner: team.name(),
        world_m: (scenario.world.max_m[0] - scenario.world.min_m[0]).round() as u32,
        obstacles: scenario.obstacles.len(),
        step_ms: m.step_time_ms,
        prediction_ms: m.prediction_time_ms,
        team_step_ms: Percentiles::of(team_step_ms),
        real_time_factor: m.sim_time_s / wall_s,
        peak_memory_mb,
        collision_events: m.robot_robot_collisions + m.robot_obstacle_collisions,
        min_separation_m: m.min_separation_m,
        goals_reached: goals,
        goals_per_robot_minute: goals as f64 / n as f64 / (m.sim_time_s / 60.0),
        solver_failures: m.solver_failures,
        sim_time_s: m.sim_time_s,
        machine_unit_ms: f64::NAN,
    }
}

/// The table's column headers, in the order of [`cells`].
const COLUMNS: [&str; 14] = [
    "robots",
    "world (m)",
    "obstacles",
    "planner",
    "robot-step p50 / p99 (ms)",
    "prediction p50 (ms)",
    "team step p50 (ms)",
    "real-time factor",
    "peak memory (MB)",
    "collision events",
    "min separation (m)",
    "goals / robot-min",
    "machine unit (ms)",
    "robot-step p50 / unit",
];

fn cells(r: &ScaleRow) -> [String; 14] {
    let or_dash =
        |v: Option<f64>, digits: usize| v.map_or("–".into(), |m| format!("{m:.digits$}"));
    [
        r.robots.to_string(),
        r.world_m.to_string(),
        r.obstacles.to_string(),
        r.planner.clone(),
        format!("{:.3} / {:.3}", r.step_ms.p50, r.step_ms.p99),
        format!("{:.3}", r.prediction_ms.p50),
        format!("{:.1}", r.team_step_ms.p50),
        format!("{:.2}", r.real_time_factor),
        or_dash(r.peak_memory_mb, 0),
        r.collision_events.to_string(),
        format!("{:.2}", r.min_separation_m),
        format!("{:.2}", r.goals_per_robot_minute),
        format!("{:.3}", r.machine_unit_ms),
        format!("{:.3}", r.step_ms.p50 / r.machine_unit_ms),
    ]
}

/// One row as a line of `header value` pairs, for progress notes.
fn row_line(r: &ScaleRow) -> String {
    COLUMNS
        .iter()
        .zip(cells(r))
        .map(|(h, c)| format!("{h} {c}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Writes `out/scale.md`, the results page of `rows` under `provenance`, and returns its body.
pub fn write_page(out: &Path, rows: &[ScaleRow], provenance: &Provenance) -> Result<String> {
    let page = table(rows);
    let title = "Scale: the robot step against the team size";
    swarmcast_io::results::write_page(&out.join("scale.md"), provenance, title, &page)?;
    Ok(page)
}

/// The rows as a Markdown table.
pub fn table(rows: &[ScaleRow]) -> String {
    let mut s = format!(
        "| {} |\n|{}\n",
        COLUMNS.join(" | "),
        "---|".repeat(COLUMNS.len())
    );
    for r in rows {
        s.push_str(&format!("| {} |\n", cells(r).join(" | ")));
    }
    s
}

/// Resets the kernel's peak-RSS mark of this process (Linux: `clear_refs` 5); elsewhere a no-op.
fn reset_peak_memory() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Peak resident memory since the last reset (MB), from `/proc/self/status` (`VmHWM`).
fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
