//! The soak (`swarmcast soak`): one very long episode (10⁵ steps by default, 83 simulated
//! minutes of `random-goals` with re-drawn goals) that must neither fail, nor hang, nor leak,
//! nor drift into garbage. The log is drained every window (1,000 steps), each window summarised
//! as one JSON line (with each contact: the pair, when, how long, the robot's speed, the other
//! body's distance to the world's wall) appended to `DIR/soak.jsonl` as it ends (a long run can be watched, and a
//! killed one keeps what it did), and memory stays bounded; `DIR/soak.json` (written atomically
//! at the end) holds the whole run's summary. Non-finite states or commands end the run with an
//! error naming the step.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use serde::Serialize;
use swarmcast_core::metrics::{closest_approaches, Percentiles};
use swarmcast_core::scenario::{Scenario, MAX_EPISODE_STEPS};
use swarmcast_core::sim::{CollisionKind, EpisodeLog, Simulation};
use swarmcast_io::json::write_json;

use swarmcast_eval::error::{bad_option, EvalError, Result};
use swarmcast_eval::progress::Progress;
use swarmcast_eval::team::TeamSpec;

/// One window of the soak.
#[derive(Clone, Debug, Serialize)]
pub struct SoakWindow {
    /// First and one-past-last step.
    pub steps: [usize; 2],
    /// One robot's planning time per step (ms).
    pub step_ms: Percentiles,
    /// The whole team's step, simulation included (ms; the largest is the longest stall).
    pub team_step_ms: Percentiles,
    /// Robot–robot and robot–obstacle collision events.
    pub collision_events: [usize; 2],
    /// Smallest centre distance between two robots (m).
    pub min_separation_m: f64,
    /// Robot-steps whose solve failed (the fallback acted).
    pub solver_failures: usize,
    /// Goals reached by the team.
    pub goals_reached: usize,
    /// Resident memory at the window's end (MB; `None` where the OS does not say).
    pub memory_mb: Option<f64>,
    /// Each contact of the window: a run of consecutive collision steps of one pair.
    pub contacts: Vec<Contact>,
}

/// A run of consecutive collision steps of one robot with one robot or obstacle.
#[derive(Clone, Debug, Serialize)]
pub struct Contact {
    /// `robot-robot` or `robot-obstacle`.
    pub kind: &'static str,
    /// The robot and the other robot or obstacle.
    pub bodies: [usize; 2],
    /// First step and steps in contact.
    pub first_step: usize,
    /// Steps in contact.
    pub steps: usize,
    /// At the first step: the robot's speed (m/s).
    pub robot_speed_mps: f64,
    /// At the first step: the other body's horizontal distance to the nearest wall of the world
    /// (m) — a walker that has just respawned at the boundary is within a metre of it.
    pub other_from_wall_m: f64,
    /// At the first step: the other body's horizontal speed away from that nearest wall (m/s;
    /// positive: walking in, as a walker that has just respawned does; negative: walking out).
    pub other_inward_speed_mps: f64,
}

/// The whole soak.
#[derive(Clone, Debug, Serialize)]
pub struct SoakSummary {
    /// Scenario and planner.
    pub scenario: String,
    /// Planner.
    pub planner: String,
    /// Steps run and simulated time (s).
    pub steps: usize,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// Wall time (s).
    pub wall_s: f64,
    /// Windows summarised in `soak.jsonl`.
    pub windows: usize,
    /// Over all windows: collision events (robot–robot, robot–obstacle).
    pub collision_events: [usize; 2],
    /// Smallest robot–robot distance of the run (m).
    pub min_separation_m: f64,
    /// Solver failures (robot-steps).
    pub solver_failures: usize,
    /// Goals reached.
    pub goals_reached: usize,
    /// Longest team step (ms): no step hung.
    pub max_team_step_ms: f64,
    /// Resident memory after the first and the last window (MB).
    pub memory_mb: [Option<f64>; 2],
}

impl SoakSummary {
    /// The summary as one line of text (the command line prints it).
    pub fn line(&self) -> String {
        format!(
            "soak: {} steps ({:.0} s simulated) of {} with {} in {:.0} s: {} windows; collision events {} robot–robot, {} robot–obstacle; min separation {:.3} m; solver failures {}; goals reached {}; longest team step {:.1} ms; memory {} → {} MB",
            self.steps,
            self.sim_time_s,
            self.scenario,
            self.planner,
            self.wall_s,
            self.windows,
            self.collision_events[0],
            self.collision_events[1],
            self.min_separation_m,
            self.solver_failures,
            self.goals_reached,
            self.max_team_step_ms,
            mb(self.memory_mb[0]),
            mb(self.memory_mb[1]),
        )
    }

    /// Writes `out/soak.md`, the results page of this run under `provenance`.
    pub fn write_page(
        &self,
        out: &Path,
        provenance: &swarmcast_io::results::Provenance,
    ) -> Result<(), swarmcast_io::OutputError> {
        let title = "Soak: one long episode";
        swarmcast_io::results::write_page(&out.join("soak.md"), provenance, title, &self.markdown())
    }

    /// The results page body: one table of the run's figures.
    pub fn markdown(&self) -> String {
        format!(
            "| | |\n|---|---|\n\
             | scenario, planner | {}, {} |\n\
             | steps (simulated time) | {} ({:.0} s) |\n\
             | wall time | {:.0} s ({:.1} × real time) |\n\
             | windows in `soak.jsonl` | {} |\n\
             | collision events robot–robot / robot–walker | {} / {} |\n\
             | smallest robot–robot distance | {:.3} m |\n\
             | solver failures (robot-steps) | {} |\n\
             | goals reached | {} |\n\
             | longest team step | {:.1} ms |\n\
             | resident memory after the first / last window | {} / {} MB |\n",
            self.scenario,
            self.planner,
            self.steps,
            self.sim_time_s,
            self.wall_s,
            self.sim_time_s / self.wall_s,
            self.windows,
            self.collision_events[0],
            self.collision_events[1],
            self.min_separation_m,
            self.solver_failures,
            self.goals_reached,
            self.max_team_step_ms,
            mb(self.memory_mb[0]),
            mb(self.memory_mb[1]),
        )
    }
}

fn mb(m: Option<f64>) -> String {
    m.map_or("?".into(), |m| format!("{m:.0}"))
}

/// The contacts of a drained log (a contact that spans two windows counts in both).
fn contacts(log: &EpisodeLog, world: &swarmcast_core::world::WorldBox) -> Vec<Contact> {
    let mut runs: Vec<Contact> = Vec::new();
    for c in &log.collisions {
        let kind = match c.kind {
            CollisionKind::RobotRobot => "robot-robot",
            CollisionKind::RobotObstacle => "robot-obstacle",
        };
        if let Some(run) = runs.iter_mut().rev().find(|r| {
            r.kind == kind && r.bodies == [c.robot, c.other] && r.first_step + r.steps == c.step
        }) {
            run.steps += 1;
            continue;
        }
        // The frame of the step the contact began (a drained log holds its own window's).
        let frame = log
            .frames
            .iter()
            .find(|f| (f.time_s / log.dt_s).round() as usize == c.step);
        let (speed, from_wall, inward) = frame.map_or((f64::NAN, f64::NAN, f64::NAN), |f| {
            let s = &f.states[c.robot];
            let speed = (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]).sqrt();
            let (p, v) = match c.kind {
                CollisionKind::RobotObstacle => {
                    let o = &f.obstacles[c.other];
                    (o.position, o.velocity)
                }
                CollisionKind::RobotRobot => {
                    let o = &f.states[c.other];
                    ([o[0], o[1], o[2]], [o[3], o[4], o[5]])
                }
            };
            // The nearest wall: (distance, axis, +1 for the lower wall and −1 for the upper,
            // the sign of the inward direction).
            let (wall, axis, inward_sign) = (0..2)
                .flat_map(|i| {
                    [
                        (p[i] - world.min_m[i], i, 1.0),
                        (world.max_m[i] - p[i], i, -1.0),
                    ]
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .expect("four walls");
            (speed, wall, inward_sign * v[axis])
        });
        runs.push(Contact {
            kind,
            bodies: [c.robot, c.other],
            first_step: c.step,
            steps: 1,
            robot_speed_mps: speed,
            other_from_wall_m: from_wall,
            other_inward_speed_mps: inward,
        });
    }
    runs
}

/// Runs `steps` steps of `scenario` (its time limit is replaced) with `team`, summarising every
/// `window` steps into `out/soak.jsonl`, and writes `out/soak.json`.
pub fn soak(
    out: &Path,
    scenario: &Scenario,
    team: &TeamSpec,
    steps: usize,
    window: usize,
    seed: u64,
    progress: &dyn Progress,
) -> Result<SoakSummary> {
    if steps == 0 || steps > MAX_EPISODE_STEPS {
        return Err(bad_option(
            "steps",
            format!("must be in 1..={MAX_EPISODE_STEPS}, got {steps}"),
        ));
    }
    if window == 0 || window > steps {
        return Err(bad_option(
            "window",
            format!("must be in 1..=steps ({steps}), got {window}"),
        ));
    }
    let mut scenario = scenario.clone();
    scenario.time_limit_s = steps as f64 * scenario.dt_s;
    let mut planner = team.build(&scenario, true)?;
    std::fs::create_dir_all(out).map_err(|e| swarmcast_io::OutputError::io(out, e))?;
    let stream_path = out.join("soak.jsonl");
    let mut stream = std::fs::File::create(&stream_path)
        .map_err(|e| swarmcast_io::OutputError::io(&stream_path, e))?;
    let mut sim = Simulation::new(&scenario, seed);
    let task = progress.task("soak", steps as u64);
    let start = Instant::now();
    let mut summary = SoakSummary {
        scenario: scenario.name.clone(),
        planner: team.name(),
        steps: 0,
        sim_time_s: 0.0,
        wall_s: 0.0,
        windows: 0,
        collision_events: [0, 0],
        min_separation_m: f64::INFINITY,
        solver_failures: 0,
        goals_reached: 0,
        max_team_step_ms: 0.0,
        memory_mb: [None, None],
    };
    let mut team_ms = Vec::with_capacity(window);
    let mut first_step = 0;
    while !sim.finished() {
        let t = Instant::now();
        sim.step(planner.as_mut());
        team_ms.push(t.elapsed().as_secs_f64() * 1e3);
        task.inc(1);
        let done = sim.step_index();
        if done - first_step == window || sim.finished() {
            let log = sim.drain_log();
            let mut w = summarise(&log, [first_step, done], &team_ms)?;
            w.contacts = contacts(&log, &scenario.world);
            let line = serde_json::to_string(&w).expect("plain data");
            writeln!(stream, "{line}")
                .and_then(|_| stream.flush())
                .map_err(|e| swarmcast_io::OutputError::io(&stream_path, e))?;
            summary.windows += 1;
            summary.collision_events[0] += w.collision_events[0];
            summary.collision_events[1] += w.collision_events[1];
            summary.min_separation_m = summary.min_separation_m.min(w.min_separation_m);
            summary.solver_failures += w.solver_failures;
            summary.goals_reached += w.goals_reached;
            summary.max_team_step_ms = summary.max_team_step_ms.max(w.team_step_ms.max);
            if summary.windows == 1 {
                summary.memory_mb[0] = w.memory_mb;
            }
            summary.memory_mb[1] = w.memory_mb;
            team_ms.clear();
            first_step = done;
        }
    }
    drop(task);
    summary.steps = sim.step_index();
    summary.sim_time_s = summary.steps as f64 * scenario.dt_s;
    summary.wall_s = start.elapsed().as_secs_f64();
    write_json(&out.join("soak.json"), &summary)?;
    Ok(summary)
}

/// One window's figures; an error if a state or command is not finite.
fn summarise(log: &EpisodeLog, steps: [usize; 2], team_ms: &[f64]) -> Result<SoakWindow> {
    for (k, frame) in log.frames.iter().enumerate() {
        if frame
            .states
            .iter()
            .any(|s| s.iter().any(|v| !v.is_finite()))
        {
            return Err(EvalError::Diverged(format!(
                "soak: a robot state is not finite at step {}",
                steps[0] + k + 1
            )));
        }
    }
    let mut planning = Vec::new();
    let mut failures = 0;
    for (k, step) in log.commands.iter().enumerate() {
        for c in step {
            if c.control.iter().any(|v| !v.is_finite()) {
                return Err(EvalError::Diverged(format!(
                    "soak: a command is not finite at step {}",
                    steps[0] + k
                )));
            }
            planning.push(c.planning_time_s * 1e3);
            failures += c.solver_failed as usize;
        }
    }
    let (min_separation, _) = closest_approaches(&log.frames, log.robot_radius_m);
    let count = |kind: CollisionKind| log.collisions.iter().filter(|c| c.kind == kind).count();
    Ok(SoakWindow {
        steps,
        step_ms: Percentiles::of(&planning),
        team_step_ms: Percentiles::of(team_ms),
        collision_events: [
            count(CollisionKind::RobotRobot),
            count(CollisionKind::RobotObstacle),
        ],
        min_separation_m: min_separation,
        solver_failures: failures,
        goals_reached: log.goal_reached_steps.iter().map(Vec::len).sum(),
        memory_mb: resident_memory_mb(),
        contacts: Vec::new(),
    })
}

/// Resident memory now (MB), from `/proc/self/status` (`VmRSS`).
fn resident_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
