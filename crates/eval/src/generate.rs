//! Demonstration data: the centralized planner (or a decentralized team) flying the
//! `random-goals` world (goals re-drawn on reach), logged as `.npz` data sets, and the joining of
//! data-set shards.

use std::path::Path;

use ndarray::{Array1, Array2, Array3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use swarmcast_core::rng::{label_hash, mix64};
use swarmcast_core::scenario::{Generator, PlantSpec};
use swarmcast_core::sim::{EpisodeLog, Simulation};
use swarmcast_data::dataset::{DemoLog, LoggedPlans};
use swarmcast_lstm::ModelSource;
use swarmcast_planners::PlannerKind;

use crate::error::{bad_option, Result};
use crate::progress::Progress;
use crate::team::TeamSpec;

/// A data-set preset of the paper: name, robots, obstacles, steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Preset {
    /// Name (`train`, `test-20-10`, …).
    pub name: &'static str,
    /// Robots.
    pub robots: usize,
    /// Moving obstacles.
    pub obstacles: usize,
    /// Simulated steps.
    pub steps: usize,
    /// How long a robot hovers at a reached goal before the next is drawn (s).
    pub goal_dwell_s: f64,
    /// Bound on the robots' horizontal speed |v_x|, |v_y| (m/s) when it is not the vehicle's
    /// own (the Bebop 2's 2 m/s).
    pub max_vxy_mps: Option<f64>,
    /// Bound on the roll and pitch commands (rad) when it is not the vehicle's own (12°).
    pub max_tilt_cmd_rad: Option<f64>,
    /// Log the demonstrating planner's plans at every this many frames (test sets: the
    /// privileged open-loop reference of Fig. 4).
    pub plan_stride: Option<usize>,
}

const fn preset(name: &'static str, robots: usize, obstacles: usize, steps: usize) -> Preset {
    Preset {
        name,
        robots,
        obstacles,
        steps,
        goal_dwell_s: 0.0,
        max_vxy_mps: None,
        max_tilt_cmd_rad: None,
        plan_stride: None,
    }
}

/// A test set: it logs the demonstrating planner's plans at every 10th frame (the stride of the
/// Fig. 4 evaluation).
const fn test_set(preset: Preset) -> Preset {
    Preset {
        plan_stride: Some(TEST_PLAN_STRIDE),
        ..preset
    }
}

/// Frames between logged plans in the test sets.
pub const TEST_PLAN_STRIDE: usize = 10;

/// The training and validation sets, the five test sets of Fig. 4, a test set rich in hovering
/// robots (each waits 3 s at every goal it reaches, among the others still flying) and one flown
/// faster than any training data (3 m/s instead of 2 m/s per axis, 20° of tilt instead of 12°).
pub const PRESETS: [Preset; 11] = [
    preset("train", 10, 10, 100_000),
    preset("valid", 10, 10, 20_000),
    // Obstacle-free companions: one model serves any obstacle count only if it saw both.
    preset("train-free", 10, 0, 50_000),
    preset("valid-free", 10, 0, 10_000),
    test_set(preset("test-4", 4, 0, 20_000)),
    test_set(preset("test-10", 10, 0, 20_000)),
    test_set(preset("test-10-10", 10, 10, 20_000)),
    test_set(preset("test-20", 20, 0, 20_000)),
    test_set(preset("test-20-10", 20, 10, 20_000)),
    Preset {
        goal_dwell_s: 3.0,
        ..test_set(preset("test-hover", 10, 10, 20_000))
    },
    Preset {
        max_vxy_mps: Some(3.0),
        max_tilt_cmd_rad: Some(20.0 * std::f64::consts::PI / 180.0),
        ..test_set(preset("test-fast", 10, 10, 20_000))
    },
];

/// Largest data set (steps).
pub const MAX_STEPS: usize = 100_000_000;

/// What to generate. A preset sets robots, obstacles and steps; explicit fields override it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GenerateOptions {
    /// A preset name (see [`PRESETS`]).
    pub preset: Option<String>,
    /// Robots (default 10).
    pub robots: Option<usize>,
    /// Moving obstacles (default 10).
    pub obstacles: Option<usize>,
    /// Simulated steps in all, split into independent segments (default 100,000).
    pub steps: Option<usize>,
    /// Steps per independent segment (episode).
    pub segment_steps: usize,
    /// Seed (a preset mixes its name in, so presets differ under one seed).
    pub seed: u64,
    /// Only shard (I, N): segments k with k mod N = I.
    pub shard: Option<(usize, usize)>,
    /// Demonstrations flown with a non-ideal plant (default: the ideal one).
    pub plant: Option<PlantSpec>,
    /// Hover this long at each reached goal before the next is drawn (s; default: the
    /// preset's, else 0).
    pub goal_dwell_s: Option<f64>,
    /// Log the planner's plans at every this many frames (default: the preset's, else none; 0:
    /// none).
    pub plan_stride: Option<usize>,
    /// Re-drawn goals at this height (m): a level world (`Scenario::goal_height_m`; default: any
    /// height).
    pub goal_height_m: Option<f64>,
    /// A walker respawning at the wall keeps its walk over this many seconds clear of every
    /// robot (`Scenario::obstacle_respawn_lookahead_s`; default 0, as the shipped data sets were
    /// flown).
    pub respawn_lookahead_s: Option<f64>,
    /// Solve with the NMPC's vertical starts (default off: the shipped data sets were flown with
    /// a single start per solve and regenerate bit for bit only so).
    pub vertical_starts: bool,
    /// Solve with the NMPC's projected-gradient test (`MpcSettings::gradient_tolerance`; default
    /// off: the shipped data sets were flown with PANOC's own test only and regenerate bit for
    /// bit only so).
    pub gradient_test: bool,
    /// The team that flies the demonstrations, as `evaluate --planner` writes it (default: the
    /// centralized planner). A decentralized team (`rnn`, `cvm`) records how such robots really
    /// move among each other, e.g. their late reactions under a plant's latency: data for
    /// training the predictor with the planner in the loop.
    pub planner: Option<String>,
    /// The model an `rnn` demonstrator flies (a shipped name or a folder; default: the planner's
    /// default model).
    pub model: Option<String>,
}

impl Default for GenerateOptions {
    fn default() -> Self {
        Self {
            preset: None,
            robots: None,
            obstacles: None,
            steps: None,
            segment_steps: 5000,
            seed: 0,
            shard: None,
            plant: None,
            goal_dwell_s: None,
            plan_stride: None,
            goal_height_m: None,
            respawn_lookahead_s: None,
            vertical_starts: false,
            gradient_test: false,
            planner: None,
            model: None,
        }
    }
}

impl GenerateOptions {
    /// The options of preset `name` (the full number of steps unless `steps` is given).
    pub fn preset(name: &str, steps: Option<usize>, seed: u64) -> Self {
        Self {
            preset: Some(name.to_string()),
            steps,
            seed,
            ..Self::default()
        }
    }
}

/// Parses `I/N` (0 ≤ I < N).
pub fn parse_shard(text: &str) -> Result<(usize, usize)> {
    let bad = || {
        bad_option(
            "shard",
            format!("expected I/N with 0 ≤ I < N, got `{text}`"),
        )
    };
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// The plans of one segment, collected while it is flown.
struct PlanLog {
    robots: usize,
    stages: usize,
    frames: Vec<i64>,
    positions: Vec<f32>,
}

impl PlanLog {
    fn new(robots: usize, stages: usize) -> Self {
        Self {
            robots,
            stages,
            frames: Vec::new(),
            positions: Vec::new(),
        }
    }

    /// The team's plans made from the state of `frame`.
    fn record(&mut self, frame: usize, plans: &[Vec<swarmcast_core::world::Vec3>]) {
        self.frames.push(frame as i64);
        for plan in plans {
            for p in plan.iter().take(self.stages) {
                self.positions.extend(p.iter().map(|&v| v as f32));
            }
        }
    }

    fn finish(self) -> LoggedPlans {
        let rows = self.frames.len();
        LoggedPlans {
            frames: Array1::from(self.frames),
            positions: ndarray::Array4::from_shape_vec(
                (rows, self.robots, self.stages, 3),
                self.positions,
            )
            .expect("every plan has N stages"),
        }
    }
}

/// Turns one segment's episode log into a [`DemoLog`] (float32 arrays).
fn to_demo(
    log: &EpisodeLog,
    segment: i64,
    semi_axes: &[[f64; 3]],
    seed: u64,
    plant: PlantSpec,
) -> DemoLog {
    let f = log.frames.len();
    let n = log.frames[0].states.len();
    let m = semi_axes.len();
    let mut position = Array3::<f32>::zeros((f, n, 3));
    let mut velocity = Array3::<f32>::zeros((f, n, 3));
    let mut goal = Array3::<f32>::zeros((f, n, 3));
    let mut obstacle_position = Array3::<f32>::zeros((f, m, 3));
    let mut obstacle_velocity = Array3::<f32>::zeros((f, m, 3));
    for (k, frame) in log.frames.iter().enumerate() {
        for (i, s) in frame.states.iter().enumerate() {
            for d in 0..3 {
                position[[k, i, d]] = s[d] as f32;
                velocity[[k, i, d]] = s[3 + d] as f32;
                goal[[k, i, d]] = frame.goals[i][d] as f32;
            }
        }
        for (o, obstacle) in frame.obstacles.iter().enumerate() {
            for d in 0..3 {
                obstacle_position[[k, o, d]] = obstacle.position[d] as f32;
                obstacle_velocity[[k, o, d]] = obstacle.velocity[d] as f32;
            }
        }
    }
    let mut axes = Array2::<f32>::zeros((m, 3));
    for (o, a) in semi_axes.iter().enumerate() {
        for d in 0..3 {
            axes[[o, d]] = a[d] as f32;
        }
    }
    let failures = log
        .commands
        .iter()
        .flatten()
        .filter(|c| c.solver_failed)
        .count() as i64;
    DemoLog {
        position,
        velocity,
        goal,
        obstacle_position,
        obstacle_velocity,
        obstacle_semi_axes: axes,
        segment: Array1::from_elem(f, segment),
        dt_s: log.dt_s,
        robot_radius_m: log.robot_radius_m,
        seed,
        segment_ids: Array1::from_elem(1, segment),
        segment_solver_failures: Array1::from_elem(1, failures),
        segment_collision_events: Array1::from_elem(1, log.collisions.len() as i64),
        plans: None,
        plant,
    }
}

/// Generates the data set `options` describe and writes it to `out` (temp file, then rename).
pub fn generate(options: &GenerateOptions, out: &Path, progress: &dyn Progress) -> Result<DemoLog> {
    let preset = match &options.preset {
        None => None,
        Some(name) => Some(*PRESETS.iter().find(|p| p.name == name).ok_or_else(|| {
            bad_option(
                "preset",
                format!(
                    "unknown preset `{name}` (known: {})",
                    PRESETS
                        .iter()
                        .map(|p| p.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?),
    };
    let robots = options.robots.or(preset.map(|p| p.robots)).unwrap_or(10);
    let obstacles = options
        .obstacles
        .or(preset.map(|p| p.obstacles))
        .unwrap_or(10);
    let steps = options.steps.or(preset.map(|p| p.steps)).unwrap_or(100_000);
    let goal_dwell_s = options
        .goal_dwell_s
        .or(preset.map(|p| p.goal_dwell_s))
        .unwrap_or(0.0);
    if !(goal_dwell_s.is_finite() && (0.0..=3600.0).contains(&goal_dwell_s)) {
        return Err(bad_option(
            "goal_dwell_s",
            format!("must be in [0, 3600] s, got {goal_dwell_s}"),
        ));
    }
    if let Some(s) = options.respawn_lookahead_s {
        swarmcast_core::scenario::check_respawn_lookahead(s)
            .map_err(|reason| bad_option("respawn_lookahead_s", reason))?;
    }
    let (team, simultaneous) = match demonstrator(options)? {
        Demonstrator::Team(team) => (Some(team), false),
        // `shared-plans` flies the communicating team without its order.
        Demonstrator::Communicating(kind) => (None, kind == PlannerKind::SharedPlans),
    };
    // Only the centralized planner has the team's plans to log.
    let plan_stride = match (&team, options.plan_stride) {
        (Some(_), Some(stride)) if stride > 0 => {
            return Err(bad_option(
                "plan_stride",
                "only the centralized demonstrator's plans can be logged; give 0 or no planner",
            ))
        }
        (Some(_), _) => 0,
        (None, stride) => stride.or(preset.and_then(|p| p.plan_stride)).unwrap_or(0),
    };
    if plan_stride > MAX_STEPS {
        return Err(bad_option(
            "plan_stride",
            format!("must be in 0..={MAX_STEPS} frames, got {plan_stride}"),
        ));
    }
    let generator = Generator::random_goals(robots, obstacles, 10)?;
    if let Some(h) = options.goal_height_m {
        // Every segment's world has the first one's box and robot size; only the draws differ.
        let first = generator.generate(0, 0);
        swarmcast_core::scenario::check_goal_height(&first.world, first.robot_radius_m, h)
            .map_err(|reason| bad_option("goal_height_m", reason))?;
    }
    if steps == 0 || steps > MAX_STEPS {
        return Err(bad_option(
            "steps",
            format!("must be in 1..={MAX_STEPS}, got {steps}"),
        ));
    }
    if options.segment_steps == 0 || options.segment_steps > MAX_STEPS {
        return Err(bad_option(
            "segment_steps",
            format!("must be in 1..={MAX_STEPS}, got {}", options.segment_steps),
        ));
    }
    if let Some(plant) = options.plant {
        plant
            .check()
            .map_err(|(field, reason)| bad_option(&format!("plant.{field}"), reason))?;
    }
    let seed = match preset {
        Some(p) => mix64(options.seed ^ label_hash(p.name)),
        None => options.seed,
    };
    let (shard, shards) = options.shard.unwrap_or((0, 1));
    if shards == 0 || shard >= shards {
        return Err(bad_option(
            "shard",
            format!("need 0 ≤ I < N, got {shard}/{shards}"),
        ));
    }
    swarmcast_io::atomic::check_target(out).map_err(|e| bad_option("out", e.to_string()))?;
    let segment_steps = options.segment_steps;
    let segments = steps.div_ceil(segment_steps);
    let mine: Vec<usize> = (0..segments).filter(|k| k % shards == shard).collect();
    if mine.is_empty() {
        return Err(bad_option(
            "shard",
            format!(
                "shard {shard}/{shards} holds none of the run's {segments} segment(s) of ≤ {segment_steps} steps; use at most {segments} shard(s) or shorter segments"
            ),
        ));
    }
    let my_steps: usize = mine
        .iter()
        .map(|&k| segment_steps.min(steps - k * segment_steps))
        .sum();
    progress.note(&format!(
        "generate: {robots} robots, {obstacles} obstacles, {steps} steps in {segments} segments of ≤ {segment_steps} (shard {shard}/{shards}: {} segments, {my_steps} steps), seed {seed}",
        mine.len()
    ));
    let task = progress.task("generate", my_steps as u64);
    let parts: Vec<DemoLog> = mine
        .par_iter()
        .map(|&k| {
            let mut scenario = generator.generate(k as u64, seed);
            let seg_steps = segment_steps.min(steps - k * segment_steps);
            scenario.time_limit_s = seg_steps as f64 * scenario.dt_s;
            if let Some(plant) = options.plant {
                scenario.plant = plant;
            }
            scenario.goal_dwell_s = goal_dwell_s;
            scenario.goal_height_m = options.goal_height_m;
            if let Some(s) = options.respawn_lookahead_s {
                scenario.obstacle_respawn_lookahead_s = s;
            }
            if let (Some(p), swarmcast_core::model::VehicleSpec::Bebop2(params)) =
                (preset, &mut scenario.vehicle)
            {
                params.max_vxy_mps = p.max_vxy_mps.unwrap_or(params.max_vxy_mps);
                params.max_tilt_cmd_rad = p.max_tilt_cmd_rad.unwrap_or(params.max_tilt_cmd_rad);
            }
            // Iteration caps only (the settings' default): the data must not depend on load.
            // Vertical starts and the gradient test off unless asked, as in the demonstrations
            // the shipped models learned from, so that the presets regenerate those data sets
            // bit for bit.
            let mpc = &mut scenario.planner.mpc;
            mpc.vertical_starts = options.vertical_starts;
            if !options.gradient_test {
                mpc.gradient_tolerance = 0.0;
            }
            let mut sim = Simulation::new(&scenario, mix64(seed ^ mix64(k as u64 + 1)));
            if let Some(team) = &team {
                // Segments already run in parallel: the robots plan one after another.
                let mut planner = team.build(&scenario, false)?;
                while !sim.finished() {
                    sim.step(planner.as_mut());
                    task.inc(1);
                }
                return Ok(to_demo(
                    &sim.into_log(),
                    k as i64,
                    &semi_axes_of(&scenario),
                    seed,
                    scenario.plant,
                ));
            }
            let mut planner =
                swarmcast_planners::Centralized::for_scenario(&scenario, simultaneous);
            let stages = scenario.planner.mpc.horizon;
            // Plans are logged where the merged data set's frame index is a multiple of the
            // stride: segment k starts at frame k · (segment_steps + 1) of the whole set.
            let first_frame = k * (segment_steps + 1);
            let mut plans = (plan_stride > 0).then(|| PlanLog::new(robots, stages));
            let mut frame = 0usize;
            while !sim.finished() {
                sim.step(&mut planner);
                if let Some(log) = plans.as_mut() {
                    if (first_frame + frame).is_multiple_of(plan_stride) {
                        log.record(frame, planner.plans());
                    }
                }
                frame += 1;
                task.inc(1);
            }
            let mut demo = to_demo(
                &sim.into_log(),
                k as i64,
                &semi_axes_of(&scenario),
                seed,
                scenario.plant,
            );
            demo.plans = plans.map(PlanLog::finish);
            Ok(demo)
        })
        .collect::<Result<_>>()?;
    drop(task);
    let names: Vec<String> = mine.iter().map(|k| format!("segment {k}")).collect();
    let merged = DemoLog::merge(parts, &names)?;
    merged.write(out)?;
    Ok(merged)
}

/// Who flies the demonstrations.
enum Demonstrator {
    /// A communicating planner (`centralized`, the default, or `shared-plans`), whose plans can
    /// be logged.
    Communicating(PlannerKind),
    /// A decentralized team, with its model.
    Team(TeamSpec),
}

/// The demonstrator `options.planner` names (the centralized planner by default).
fn demonstrator(options: &GenerateOptions) -> Result<Demonstrator> {
    let model = options
        .model
        .as_deref()
        .map(ModelSource::parse)
        .transpose()
        .map_err(|e| bad_option("model", e.to_string()))?;
    let team = match &options.planner {
        Some(name) => Some(TeamSpec::parse_with_model(name, None, model.as_ref())?),
        None => None,
    };
    if model.is_some() && !team.as_ref().is_some_and(TeamSpec::needs_model) {
        return Err(bad_option(
            "model",
            "only a team with rnn robots flies a model; give planner rnn",
        ));
    }
    // A communicating planner is never mixed, so its kind says all.
    Ok(match team {
        Some(team) if !team.kind.communicates() => Demonstrator::Team(team),
        Some(team) => Demonstrator::Communicating(team.kind),
        None => Demonstrator::Communicating(PlannerKind::Centralized),
    })
}

/// The semi-axes of a scenario's obstacles (m).
fn semi_axes_of(scenario: &swarmcast_core::scenario::Scenario) -> Vec<[f64; 3]> {
    scenario.obstacles.iter().map(|o| o.semi_axes_m).collect()
}

/// One line on a data set.
pub fn describe(log: &DemoLog, out: &Path) -> String {
    format!(
        "wrote {}: {} frames, {} robots, {} obstacles, {} segments; solver failures {} robot-steps, collision events {}",
        out.display(),
        log.frames(),
        log.robots(),
        log.obstacles(),
        log.segment_ids.len(),
        log.segment_solver_failures.sum(),
        log.segment_collision_events.sum()
    )
}

/// Joins data-set shards into one data set written to `out`.
pub fn merge(inputs: &[std::path::PathBuf], out: &Path) -> Result<DemoLog> {
    let names: Vec<String> = inputs.iter().map(|p| p.display().to_string()).collect();
    let parts = inputs
        .iter()
        .map(|p| DemoLog::read(p))
        .collect::<Result<Vec<_>, _>>()?;
    let merged = DemoLog::merge(parts, &names)?;
    merged.write(out)?;
    Ok(merged)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::NoProgress;

    fn small(planner: Option<&str>) -> GenerateOptions {
        GenerateOptions {
            robots: Some(3),
            obstacles: Some(1),
            steps: Some(120),
            segment_steps: 60,
            seed: 3,
            planner: planner.map(str::to_string),
            ..GenerateOptions::default()
        }
    }

    #[test]
    fn a_decentralized_team_flies_its_own_demonstrations_reproducibly() {
        let dir = tempfile::tempdir().unwrap();
        let run = |options: &GenerateOptions, name: &str| {
            let path = dir.path().join(name);
            generate(options, &path, &NoProgress).unwrap();
            (std::fs::read(&path).unwrap(), DemoLog::read(&path).unwrap())
        };
        let (centralized_bytes, centralized) = run(&small(None), "c.npz");
        let (rnn_bytes, rnn) = run(&small(Some("rnn")), "r.npz");
        let (again, _) = run(&small(Some("rnn")), "r2.npz");
        assert_eq!(rnn_bytes, again, "the same seed must give the same data");
        // Same worlds (starts, goals, walkers), different flights.
        assert_eq!(rnn.frames(), centralized.frames());
        assert_eq!(
            rnn.position.slice(ndarray::s![0, .., ..]),
            centralized.position.slice(ndarray::s![0, .., ..])
        );
        assert_ne!(rnn_bytes, centralized_bytes);
        assert!(rnn.plans.is_none());
        // The robots moved towards their goals.
        let last = rnn.frames() / 2 - 1;
        let moved = (&rnn.position.slice(ndarray::s![last, .., ..])
            - &rnn.position.slice(ndarray::s![0, .., ..]))
            .mapv(f32::abs)
            .sum();
        assert!(moved > 1.0, "{moved}");
    }
}
