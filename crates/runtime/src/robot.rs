//! One robot's planner as a process: it subscribes to motion capture only (every body's pose),
//! its own attitude and goal, and `/clock`; runs a Kalman filter per tracked body; plans through
//! the one-robot API; and publishes its Bebop command, its plan, its predictions of the others
//! and a status line. No other robot's plan ever reaches it.
//!
//! It plans once per `/clock` message, after folding every pose sample that arrived before it.
//! With `lockstep`, sample and clock times are snapped to the Δt grid (k·Δt), exactly the times
//! the in-process simulator uses, so a lockstep run repeats the in-process one.
//!
//! Faults: when `/clock` stops for `idle_timeout_s` (the arena stopped) or the arena reports
//! `finished`, the robot publishes one hover command and exits cleanly.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use serde::Serialize;
use swarmcast_core::estimation::Tracker;
use swarmcast_core::observation::{EgoState, RobotObservation, TrackedObstacle, TrackedRobot};
use swarmcast_core::scenario::Scenario;
use swarmcast_core::world::Vec3;
use swarmcast_lstm::ModelSource;
use swarmcast_planners::{BuildError, PlannerKind, RobotController};

use crate::bebop::{check_bebop_flight, DriverSettings};
use crate::ros::msg::{
    Clock, MarkerArray, Path, PoseStamped, Quaternion, RosString, Time, Twist, TwistStamped,
    Vector3Stamped,
};
use crate::scene;
use crate::topics;
use crate::transport::{check_timeout, Endpoints, Node, Publisher, Result, RuntimeError, Traffic};

/// How a robot process runs.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct RobotOptions {
    /// Its index in the scenario (its name is `robot_<index>`).
    pub index: usize,
    /// The scenario (Δt, radius, world, vehicle, planner settings, obstacle shapes, first goal).
    pub scenario: Scenario,
    /// Planner family (`cvm`, `rnn`, `bvc`, `go-to-goal`).
    pub planner: PlannerKind,
    /// The learned model (rnn).
    pub model: ModelSource,
    /// Network endpoints.
    pub endpoints: Endpoints,
    /// Snap times to the Δt grid (for deterministic lockstep runs).
    pub lockstep: bool,
    /// Exit after this long without `/clock` once flying (s).
    pub idle_timeout_s: f64,
    /// Give up when no `/clock` arrives this long after start (s).
    pub startup_timeout_s: f64,
    /// The drone's driver settings.
    pub driver: DriverSettings,
    /// Publish the plan and the predictions (for RViz).
    pub publish_plans: bool,
}

/// A robot process's default idle timeout (s): it exits this long after the last `/clock`.
pub const ROBOT_IDLE_TIMEOUT_S: f64 = 5.0;
/// How long a robot process waits for the arena's first `/clock` (s).
pub const ROBOT_STARTUP_TIMEOUT_S: f64 = 60.0;

impl RobotOptions {
    /// Robot `index` of `scenario` flying `planner` (with `model` for rnn): real time, the
    /// default timeouts and driver, plans and predictions published.
    pub fn new(
        index: usize,
        scenario: Scenario,
        planner: PlannerKind,
        model: ModelSource,
        endpoints: Endpoints,
    ) -> Self {
        Self {
            index,
            scenario,
            planner,
            model,
            endpoints,
            lockstep: false,
            idle_timeout_s: ROBOT_IDLE_TIMEOUT_S,
            startup_timeout_s: ROBOT_STARTUP_TIMEOUT_S,
            driver: DriverSettings::default(),
            publish_plans: true,
        }
    }
}

impl std::fmt::Display for RobotReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} steps, {} clock ticks skipped (late), {} solver failures; {}",
            self.name, self.steps, self.skipped, self.solver_failures, self.stopped
        )
    }
}

/// What a robot process did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RobotReport {
    /// Its name.
    pub name: String,
    /// Steps planned.
    pub steps: usize,
    /// Steps whose solver failed (fallback flown).
    pub solver_failures: usize,
    /// Observations the controller refused (a hover command was sent).
    pub refused: usize,
    /// Clock ticks skipped because a newer one was already waiting (running late).
    pub skipped: usize,
    /// Why it stopped.
    pub stopped: String,
    /// Inputs dropped, by reason.
    pub dropped: DroppedInputs,
}

/// Inputs a robot process dropped instead of acting on them (reported in its status).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct DroppedInputs {
    /// Samples whose payload did not decode as the topic's type.
    pub malformed: usize,
    /// Poses or goals with a non-finite coordinate.
    pub non_finite: usize,
    /// Poses stamped more than [`POSE_WINDOW_S`] before or after the clock tick.
    pub out_of_window: usize,
    /// Clock ticks earlier than one already planned on.
    pub clock_backwards: usize,
    /// Clock ticks more than [`MAX_CLOCK_JUMP_S`] after the last one planned on.
    pub clock_jumps: usize,
    /// Goals outside the scenario's world box.
    pub goal_outside_world: usize,
}

/// The largest step forward of `/clock` a robot follows (s): twenty 50 ms periods.
pub const MAX_CLOCK_JUMP_S: f64 = 1.0;

/// How far from the wall clock a first tick may be when the clock is a ROS system clock (s).
pub const WALL_CLOCK_TOLERANCE_S: f64 = 60.0;

/// What [`ClockGate::admit`] says of a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Admission {
    /// Plan on it.
    Admitted,
    /// At or before the last tick planned on (a replay, a duplicate, another clock).
    Backwards,
    /// Too far ahead: more than [`MAX_CLOCK_JUMP_S`] after the last tick planned on, or a
    /// first tick that is neither near 0 (a simulated clock) nor near the wall clock (a system
    /// clock) and does not follow its own publisher's previous tick by at most the jump.
    Implausible,
}

/// Which `/clock` ticks a robot plans on. A tick must follow the last one planned on by at
/// most [`MAX_CLOCK_JUMP_S`]; the first one must start a clock (near 0 or near the wall clock)
/// or follow its own publisher's previous tick by at most the jump (a robot restarted
/// mid-episode joins on the arena's second tick). A publisher flooding far-future or stale
/// ticks cannot capture or stall a robot; one that forges a plausible clock can, and only
/// access control keeps it off the bus (`docs/guide/robots.md`, "Security").
#[derive(Clone, Debug, Default)]
pub struct ClockGate {
    last_planned_ns: Option<i64>,
    /// Each publisher's newest tick (by the GID in its attachment; `None`: no attachment).
    sources: HashMap<Option<[u8; 16]>, i64>,
}

impl ClockGate {
    /// Whether to plan on a tick at `ns` from publisher `source`.
    pub fn admit(&mut self, ns: i64, source: Option<[u8; 16]>) -> Admission {
        let jump = (MAX_CLOCK_JUMP_S * 1e9) as i64;
        let previous = self.sources.get(&source).copied();
        if self.sources.len() >= 64 && previous.is_none() {
            self.sources.clear();
        }
        self.sources
            .insert(source, previous.map_or(ns, |p| p.max(ns)));
        match self.last_planned_ns {
            Some(last) if ns <= last => Admission::Backwards,
            Some(last) if ns - last > jump => Admission::Implausible,
            Some(_) => Admission::Admitted,
            None => {
                let wall = crate::ros::keys::wall_clock_ns();
                let starts =
                    ns.abs() <= jump || (ns - wall).abs() <= (WALL_CLOCK_TOLERANCE_S * 1e9) as i64;
                let follows = previous.is_some_and(|p| ns > p && ns - p <= jump);
                if starts || follows {
                    Admission::Admitted
                } else {
                    Admission::Implausible
                }
            }
        }
    }

    /// A tick at `ns` was planned on.
    pub fn planned(&mut self, ns: i64) {
        self.last_planned_ns = Some(ns);
    }
}

/// How far a pose's stamp may lie from the clock tick it is folded for (s): the filter re-folds
/// late samples within 0.5 s, and nothing real is stamped seconds ahead of the clock.
pub const POSE_WINDOW_S: f64 = 2.0;

fn finite(p: Vec3) -> bool {
    p.iter().all(|x| x.is_finite())
}

fn position(p: &PoseStamped) -> Vec3 {
    [p.pose.position.x, p.pose.position.y, p.pose.position.z]
}

fn path(t: f64, points: &[Vec3]) -> Path {
    Path {
        header: crate::ros::msg::Header::world(t),
        poses: points
            .iter()
            .map(|p| PoseStamped::world(t, *p, Quaternion::default()))
            .collect(),
    }
}

/// CPU time this process has used (s): user + system, from `/proc/self/stat` (Linux; 0 elsewhere).
pub fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name (which may hold spaces) start after the last ')'.
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
        return 0.0;
    };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the whole line, 12 and 13 after the name.
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // Linux reports them in clock ticks of 1/100 s (USER_HZ).
    (ticks(11) + ticks(12)) / 100.0
}

/// Checks what a robot process would be started with — its index, planner, vehicle, driver
/// settings and model — without opening a session: `launch` calls it before it starts any
/// process, so that a bad flag is one clear error instead of a robot that never answers.
pub fn check_robot(options: &RobotOptions) -> Result<()> {
    robot_controller(options).map(drop)
}

/// The checked options' controller.
fn robot_controller(options: &RobotOptions) -> Result<RobotController> {
    let s = &options.scenario;
    let n = s.robots.len();
    if options.index >= n {
        return Err(RuntimeError::Invalid {
            field: "index".into(),
            reason: format!("robot {} of a {n}-robot scenario", options.index),
        });
    }
    if options.planner.communicates() {
        return Err(RuntimeError::Invalid {
            field: "planner".into(),
            reason: format!(
                "the {} planner needs the others' plans; a robot process only observes",
                options.planner
            ),
        });
    }
    check_bebop_flight(s, &options.driver)?;
    check_timeout("idle_timeout_s", options.idle_timeout_s, 3600.0)?;
    check_timeout("startup_timeout_s", options.startup_timeout_s, 3600.0)?;
    // A robot process estimates every state from motion capture (Kalman-filtered velocities),
    // whatever the scenario says about sensing: its predictor is told so.
    let sensing = swarmcast_core::scenario::SensingSpec {
        filter_velocities: true,
        ..s.sensing
    };
    let mut builder = RobotController::builder(options.index as u64, options.planner).scenario(s);
    if options.planner.needs_model() {
        let condition = swarmcast_lstm::Condition::of_world(&sensing, &s.plant, s.dt_s);
        builder = builder.condition(condition).model(options.model.clone());
    }
    builder.build().map_err(|e| match e {
        BuildError::Invalid { field, reason } => RuntimeError::Invalid { field, reason },
        BuildError::Model(e) => RuntimeError::Invalid {
            field: "model".into(),
            reason: e.to_string(),
        },
    })
}

/// Runs one robot until the arena stops.
pub fn run_robot(options: RobotOptions) -> Result<RobotReport> {
    let mut controller = robot_controller(&options)?;
    let s = &options.scenario;
    let n = s.robots.len();
    let name = topics::robot_name(options.index);
    let dt = s.dt_s;
    let mut sensing = s.sensing;
    sensing.filter_velocities = true;
    let mut robots = Tracker::new(sensing.filter_settings());
    let mut obstacles = Tracker::new(sensing.filter_settings());
    let semi_axes: Vec<Vec3> = s.obstacles.iter().map(|o| o.semi_axes_m).collect();

    let session = options.endpoints.open()?;
    let mut node = Node::new(
        session,
        options.endpoints.domain_id,
        &format!("swarmcast_{name}"),
    )?;
    let bodies: Vec<String> = topics::body_names(n, semi_axes.len())
        .iter()
        .map(|b| topics::mocap(b))
        .collect();
    let mocap = node.subscriber_on::<PoseStamped>(topics::MOCAP_ALL, &bodies)?;
    let clock = node.subscriber::<Clock>(topics::CLOCK)?;
    let attitude = node.subscriber::<Vector3Stamped>(&topics::attitude(&name))?;
    let goal_topic = node.subscriber::<PoseStamped>(&topics::goal(&name))?;
    let arena = node.subscriber::<RosString>(topics::ARENA_STATUS)?;
    let mut cmd = Command {
        plain: node.publisher(&topics::cmd_vel(&name), Traffic::Control)?,
        stamped: node.publisher(&topics::cmd_vel_stamped(&name), Traffic::Control)?,
        frame_id: name.clone(),
    };
    let mut plan: Publisher<Path> = node.publisher(&topics::plan(&name), Traffic::Telemetry)?;
    let mut markers: Publisher<MarkerArray> =
        node.publisher(&topics::markers(&name), Traffic::Telemetry)?;
    let mut status: Publisher<RosString> =
        node.publisher(&topics::status(&name), Traffic::Telemetry)?;
    let mut predictions: HashMap<u64, Publisher<Path>> = HashMap::new();
    let mut gate = ClockGate::default();

    let snap = |t: f64| {
        if options.lockstep {
            (t / dt).round() * dt
        } else {
            t
        }
    };
    let mut report = RobotReport {
        name: name.clone(),
        ..RobotReport::default()
    };
    let mut own_attitude = (0.0, 0.0);
    let mut goal = s.robots[options.index].goal_m;
    let started = Instant::now();
    let mut last_clock: Option<Instant> = None;
    let mut last_ready = Instant::now() - Duration::from_secs(1);
    // When a step was last planned. While it has planned none for 200 ms the robot says it is
    // ready, every 100 ms: a clock tick alone does not end that, since anyone on the bus can
    // publish `/clock` (and stale poses) before the arena starts, and the arena waits for every
    // robot's word before its first step.
    let mut last_planned: Option<Instant> = None;
    loop {
        let idle = last_planned.is_none_or(|t| t.elapsed() > Duration::from_millis(200));
        if idle && last_ready.elapsed() > Duration::from_millis(100) {
            status.put(&RosString {
                data: format!(r#"{{"state": "ready", "robot": "{name}"}}"#),
            })?;
            last_ready = Instant::now();
        }
        // Drain it all: a full channel would stall every other subscription of the session.
        let mut finished = false;
        while let Some(a) = arena.try_recv() {
            finished |= a.message.data.contains("\"finished\"");
        }
        if finished {
            report.stopped = "the arena finished".into();
            break;
        }
        let Some(first) = clock.recv_timeout(Duration::from_millis(50)) else {
            let idle = match last_clock {
                Some(t) => t.elapsed().as_secs_f64() > options.idle_timeout_s,
                None => started.elapsed().as_secs_f64() > options.startup_timeout_s,
            };
            if idle {
                report.stopped = if last_clock.is_some() {
                    "no /clock: the arena stopped".into()
                } else {
                    "no /clock since start".into()
                };
                break;
            }
            continue;
        };
        // Running late (real time on a loaded machine): plan for the newest admissible tick
        // only (see `ClockGate`).
        let mut tick: Option<crate::transport::Received<Clock>> = None;
        let mut waiting = Some(first);
        while let Some(candidate) = waiting.take().or_else(|| clock.try_recv()) {
            let source = candidate.attachment.map(|a| a.source_gid);
            match gate.admit(candidate.message.clock.nanoseconds(), source) {
                Admission::Backwards => report.dropped.clock_backwards += 1,
                Admission::Implausible => report.dropped.clock_jumps += 1,
                Admission::Admitted => {
                    let newer = tick.as_ref().is_none_or(|t| {
                        t.message.clock.nanoseconds() < candidate.message.clock.nanoseconds()
                    });
                    if tick.is_some() {
                        report.skipped += 1;
                    }
                    if newer {
                        tick = Some(candidate);
                    }
                }
            }
        }
        let Some(tick) = tick else {
            continue;
        };
        last_clock = Some(Instant::now());
        gate.planned(tick.message.clock.nanoseconds());
        let t = snap(tick.message.clock.seconds());
        // Everything published before this clock is already waiting in the channels.
        while let Some(sample) = mocap.try_recv() {
            let Some(body) = topics::mocap_body(&sample.topic) else {
                continue;
            };
            let p = position(&sample.message);
            if !finite(p) {
                report.dropped.non_finite += 1;
                continue;
            }
            let sample_t = snap(sample.message.header.stamp.seconds());
            if (sample_t - t).abs() > POSE_WINDOW_S {
                report.dropped.out_of_window += 1;
                continue;
            }
            let t = sample_t;
            if let Some(j) = topics::robot_index(body).filter(|j| *j < n) {
                robots.update(j as u64, t, position(&sample.message));
            } else if let Some(o) = topics::person_index(body).filter(|o| *o < semi_axes.len()) {
                obstacles.update(o as u64, t, position(&sample.message));
            }
        }
        while let Some(a) = attitude.try_recv() {
            let v = &a.message.vector;
            if v.x.is_finite() && v.y.is_finite() {
                own_attitude = (v.x, v.y);
            } else {
                report.dropped.non_finite += 1;
            }
        }
        while let Some(g) = goal_topic.try_recv() {
            let p = position(&g.message);
            if !finite(p) {
                report.dropped.non_finite += 1;
            } else if !s.world.contains(&p) {
                report.dropped.goal_outside_world += 1;
            } else {
                goal = p;
            }
        }
        report.dropped.malformed = mocap.malformed()
            + clock.malformed()
            + attitude.malformed()
            + goal_topic.malformed()
            + arena.malformed();
        // The command answers this tick: its stamp is the tick's own time, unchanged.
        let stamp = tick.message.clock;
        let own_id = options.index as u64;
        let Some(own) = robots.body(own_id).and_then(|f| f.estimate(t)) else {
            // Not yet seen by motion capture: hold.
            cmd.put(&Twist::default(), stamp)?;
            continue;
        };
        let mut observation = RobotObservation::new(
            t,
            EgoState::new(own.position_m, own.velocity_mps)
                .with_attitude(own_attitude.0, own_attitude.1),
            goal,
        );
        observation
            .robots
            .extend((0..n as u64).filter(|j| *j != own_id).filter_map(|j| {
                robots
                    .body(j)
                    .and_then(|f| f.estimate(t))
                    .map(|e| TrackedRobot::new(j, e.position_m, e.velocity_mps))
            }));
        observation
            .obstacles
            .extend((0..semi_axes.len() as u64).filter_map(|o| {
                obstacles.body(o).and_then(|f| f.estimate(t)).map(|e| {
                    TrackedObstacle::new(o, e.position_m, e.velocity_mps, semi_axes[o as usize])
                })
            }));
        match controller.step(observation) {
            Ok(out) => {
                cmd.put(
                    &crate::bebop::to_twist(&options.driver, &out.command.control),
                    stamp,
                )?;
                report.steps += 1;
                last_planned = Some(Instant::now());
                report.solver_failures += out.command.solver_failed as usize;
                if options.publish_plans {
                    plan.put(&path(t, &out.command.plan))?;
                    let mut lines = vec![scene::line_strip(
                        t,
                        &format!("{name}/plan"),
                        0,
                        options.index,
                        &out.command.plan,
                        false,
                    )];
                    for (id, predicted) in out.predictions() {
                        lines.push(scene::line_strip(
                            t,
                            &format!("{name}/predictions"),
                            id as i32,
                            options.index,
                            predicted,
                            true,
                        ));
                    }
                    markers.put(&MarkerArray { markers: lines })?;
                    for (id, predicted) in out.predictions() {
                        if let std::collections::hash_map::Entry::Vacant(slot) =
                            predictions.entry(id)
                        {
                            let topic = topics::prediction(&name, &topics::robot_name(id as usize));
                            slot.insert(node.publisher(&topic, Traffic::Telemetry)?);
                        }
                        if let Some(p) = predictions.get_mut(&id) {
                            p.put(&path(t, predicted))?;
                        }
                    }
                }
                let d = report.dropped;
                status.put(&RosString {
                    data: format!(
                        r#"{{"state": "flying", "robot": "{name}", "t_s": {t}, "solver_failed": {}, "planning_ms": {:.3}, "cpu_s": {:.3}, "dropped": {{"malformed": {}, "non_finite": {}, "out_of_window": {}, "clock_backwards": {}, "clock_jumps": {}, "goal_outside_world": {}}}}}"#,
                        out.command.solver_failed,
                        out.command.planning_time_s * 1e3,
                        cpu_seconds(),
                        d.malformed,
                        d.non_finite,
                        d.out_of_window,
                        d.clock_backwards,
                        d.clock_jumps,
                        d.goal_outside_world,
                    ),
                })?;
            }
            Err(e) => {
                report.refused += 1;
                cmd.put(&Twist::default(), stamp)?;
                eprintln!("{name}: observation refused at t = {t:.2} s: {e}");
            }
        }
    }
    // Leave the drone hovering.
    let _ = cmd.plain.put(&Twist::default());
    Ok(report)
}

/// A robot's command outputs: the plain `cmd_vel` a drone driver flies and the stamped copy that
/// tells the arena which step it answers.
struct Command {
    plain: Publisher<Twist>,
    stamped: Publisher<TwistStamped>,
    frame_id: String,
}

impl Command {
    fn put(&mut self, twist: &Twist, step: Time) -> Result<()> {
        self.stamped.put(&TwistStamped {
            header: crate::ros::msg::Header {
                stamp: step,
                frame_id: self.frame_id.clone(),
            },
            twist: *twist,
        })?;
        self.plain.put(twist)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: i64 = 50_000_000;

    #[test]
    fn the_gate_follows_a_clock_and_refuses_stale_and_far_future_ticks() {
        let arena = Some([1u8; 16]);
        let hostile = Some([2u8; 16]);
        let mut gate = ClockGate::default();
        // A hostile far-future tick cannot be the first planned on; a simulated clock from 0 is.
        assert_eq!(
            gate.admit(1_000_000 * 1_000_000_000, hostile),
            Admission::Implausible
        );
        assert_eq!(gate.admit(0, arena), Admission::Admitted);
        gate.planned(0);
        assert_eq!(gate.admit(DT, arena), Admission::Admitted);
        gate.planned(DT);
        // Replays and far jumps are refused; the clock goes on.
        assert_eq!(gate.admit(0, hostile), Admission::Backwards);
        assert_eq!(gate.admit(DT, arena), Admission::Backwards);
        assert_eq!(
            gate.admit(DT + 2_000_000_000, hostile),
            Admission::Implausible
        );
        assert_eq!(gate.admit(2 * DT, arena), Admission::Admitted);
    }

    #[test]
    fn a_restarted_robot_joins_on_its_clocks_second_tick_or_a_system_clock() {
        let arena = Some([1u8; 16]);
        let mut gate = ClockGate::default();
        let t = 12_350_000_000;
        assert_eq!(gate.admit(t, arena), Admission::Implausible);
        assert_eq!(gate.admit(t + DT, arena), Admission::Admitted);
        let mut ros = ClockGate::default();
        assert_eq!(
            ros.admit(crate::ros::keys::wall_clock_ns(), None),
            Admission::Admitted
        );
    }
}
