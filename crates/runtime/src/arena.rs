//! The arena: the flying space as a process. It integrates each robot's Bebop 2 model from the
//! commands it receives, moves the obstacles, publishes motion capture (with the scenario's pose
//! noise and dropouts, and an optional delay), and logs the episode exactly as `swarmcast run`
//! does — it *is* the simulator, with the planners replaced by the network.
//!
//! Each step k (t = k·Δt): publish every body's pose sample, each robot's attitude and goal,
//! then `/clock` = t; then collect commands. A command comes in one of two forms:
//! - **stamped** (`/<robot>/cmd_vel_stamped`, `geometry_msgs/TwistStamped`, header stamp = the
//!   simulated time of the step it answers), as every swarmcast robot sends it:
//!   - **lockstep**: wait for every responsive robot's command answering step k, at most
//!     `command_timeout_s`; a robot that misses it is counted and marked unresponsive (later
//!     steps do not wait for it until it answers again);
//!   - **real time**: steps are Δt of wall-clock time apart; the command answering step k is
//!     used if it arrives before step k + 1 starts, otherwise the previous step's command (a
//!     deadline miss), otherwise none. A stamp other than step k's or k − 1's (stale, or from
//!     the future) is dropped and counted.
//! - **plain** (`/<robot>/cmd_vel`, `geometry_msgs/Twist`), as any ROS 2 node sends it (teleop,
//!   another planner, a Nav2 controller): a robot that has sent no stamped command within the
//!   hold (`command_hold_s`, 0.5 s of wall-clock time) flies the newest plain command received
//!   within the hold, as a drone driver flies its last `cmd_vel` until it times out.
//!
//! A robot without a command for the step **hovers**: zero roll, pitch and vertical speed
//! commanded (counted as `missing`).

use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde::Serialize;
use swarmcast_core::episode::{episode_seed, Episode};
use swarmcast_core::metrics::{EpisodeMetrics, Percentiles};
use swarmcast_core::model::Control;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::{RobotCommand, Simulation, TeamPlanner, TeamView};

use crate::bebop::{check_bebop_flight, DriverSettings};
use crate::record::{RecordReport, Recorder};
use crate::ros::msg::{
    Clock, Header, MarkerArray, PoseStamped, Quaternion, RosString, TfMessage, Time, Twist,
    TwistStamped, Vector3, Vector3Stamped,
};
use crate::scene::{self, Body};
use crate::topics;
use crate::transport::{
    check_timeout, Endpoints, Node, Publisher, Result, RuntimeError, Subscriber, Traffic,
};

/// How the arena runs.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ArenaOptions {
    /// The scenario instance to fly.
    pub scenario: Scenario,
    /// Its instance index and seed (the episode's random stream, as `swarmcast run`).
    pub instance: u64,
    /// Seed.
    pub seed: u64,
    /// Network endpoints.
    pub endpoints: Endpoints,
    /// Wait for every robot's command each step (deterministic) instead of real time.
    pub lockstep: bool,
    /// Lockstep: how long to wait for a robot's command before counting it missing (s).
    pub command_timeout_s: f64,
    /// How long to wait for the robots to report ready before step 0 (s).
    pub startup_timeout_s: f64,
    /// Steps between a pose sample and its publication (motion-capture latency).
    pub mocap_delay_steps: usize,
    /// The drones' driver settings (`cmd_vel` fractions are of these).
    pub driver: DriverSettings,
    /// The planner name written into the log and metrics (what the robots fly).
    pub planner_label: String,
    /// How long a plain `cmd_vel` (no step stamp) is flown after it arrives (s of wall-clock
    /// time); also how long a robot's stamped commands keep its plain ones out.
    pub command_hold_s: f64,
    /// Record every topic of the domain as a rosbag2 bag in this (new or empty) folder.
    pub record: Option<PathBuf>,
}

impl ArenaOptions {
    /// Defaults around `scenario`: lockstep off, 2 s command timeout, 30 s startup, no delay.
    pub fn new(scenario: Scenario, endpoints: Endpoints) -> Self {
        Self {
            scenario,
            instance: 0,
            seed: 0,
            endpoints,
            lockstep: false,
            command_timeout_s: 2.0,
            startup_timeout_s: 30.0,
            mocap_delay_steps: 0,
            driver: DriverSettings::default(),
            planner_label: "remote".into(),
            command_hold_s: DEFAULT_COMMAND_HOLD_S,
            record: None,
        }
    }
}

/// The default hold of a plain `cmd_vel` (s): `twist_mux`'s usual timeout.
pub const DEFAULT_COMMAND_HOLD_S: f64 = 0.5;

/// Per-robot counts of one arena run (`runtime.json`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct RobotRuntime {
    /// Robot name.
    pub name: String,
    /// `cmd_vel` samples received.
    pub commands_received: usize,
    /// Steps flown on the command answering that step.
    pub commands_on_time: usize,
    /// Steps flown on the previous step's command (real time: it came too late).
    pub deadline_misses: usize,
    /// Steps with no usable command: the robot hovered.
    pub missing: usize,
    /// Plain `cmd_vel` samples received (no step stamp: any ROS 2 node's).
    pub plain_commands_received: usize,
    /// Steps flown on a plain `cmd_vel` within the hold.
    pub plain_commands_flown: usize,
    /// Stamped commands dropped: their stamp was neither this step's nor the previous one's.
    pub stale_or_future: usize,
    /// Motion capture published → command received (ms), commands answering their step.
    pub latency_ms: Percentiles,
    /// Largest latency (ms).
    pub latency_max_ms: f64,
    /// CPU time the robot process reported at its last step (s).
    pub cpu_s: f64,
    /// Steps whose solve failed, so that the robot flew its fallback (from its status; also
    /// counted in the episode's `solver_failures`).
    pub solver_failures: usize,
    #[serde(skip)]
    latencies: Vec<f64>,
}

/// What an arena run produced.
#[derive(Clone, Debug, Serialize)]
pub struct RuntimeReport {
    /// `lockstep` or `real-time`.
    pub mode: String,
    /// Steps flown.
    pub steps: usize,
    /// Wall-clock duration (s).
    pub wall_s: f64,
    /// Per robot.
    pub robots: Vec<RobotRuntime>,
    /// Command samples dropped because their payload did not decode (stamped, plain).
    pub malformed_commands: usize,
    /// The recording, when one was asked for.
    pub recording: Option<RecordReport>,
}

impl std::fmt::Display for RuntimeReport {
    /// The report as `swarmcast arena` prints it: the run, one line per robot, the recording.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "runtime ({}): {:.1} s wall for {} steps",
            self.mode, self.wall_s, self.steps
        )?;
        for r in &self.robots {
            writeln!(
                f,
                "  {:<9} commands {:>5}  on time {:>5}  late {:>4}  missing {:>4}  latency p50 {:.2} / p99 {:.2} / max {:.2} ms  cpu {:.2} s",
                r.name, r.commands_received, r.commands_on_time, r.deadline_misses, r.missing,
                r.latency_ms.p50, r.latency_ms.p99, r.latency_max_ms, r.cpu_s
            )?;
            if r.plain_commands_flown > 0 || r.stale_or_future > 0 {
                writeln!(
                    f,
                    "  {:<9} plain cmd_vel {:>5} received, {:>5} steps flown on one; {} stamped dropped (stale or future)",
                    "", r.plain_commands_received, r.plain_commands_flown, r.stale_or_future
                )?;
            }
        }
        if let Some(r) = &self.recording {
            writeln!(
                f,
                "recorded {} messages on {} topics as a rosbag2 bag ({} samples of other types, {} malformed, {} dropped)",
                r.messages, r.topics, r.unknown_type, r.malformed, r.overflow
            )?;
        }
        Ok(())
    }
}

/// The episode and the runtime counts.
pub struct ArenaRun {
    /// The episode, as `swarmcast run` would log it.
    pub episode: Episode,
    /// Network-side counts.
    pub runtime: RuntimeReport,
}

impl ArenaRun {
    /// Writes the episode's files (`episode.npz`, `metrics.json`, `trajectories.png`) and
    /// `runtime.json` into `out`.
    pub fn write_outputs(&self, out: &std::path::Path) -> Result<(), swarmcast_io::OutputError> {
        swarmcast_io::episode::write_episode_outputs(out, &self.episode, false)?;
        swarmcast_io::json::write_json(&out.join("runtime.json"), &self.runtime)
    }
}

/// The arena gives up when no robot has answered for this long (s).
pub const ABANDON_AFTER_S: f64 = 15.0;

fn time_ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

/// A pose sample waiting out the motion-capture delay.
struct Pending {
    step: usize,
    body: usize,
    message: PoseStamped,
}

/// The team planner that is the network: publish what motion capture sees, collect commands.
struct RemoteTeam {
    options: ArenaOptions,
    node_mocap: Vec<Publisher<PoseStamped>>,
    attitude: Vec<Publisher<Vector3Stamped>>,
    goal: Vec<Publisher<PoseStamped>>,
    clock: Publisher<Clock>,
    status: Publisher<RosString>,
    scene: Publisher<MarkerArray>,
    tf: Publisher<TfMessage>,
    commands: Subscriber<TwistStamped>,
    plain_commands: Subscriber<Twist>,
    robot_status: Subscriber<RosString>,
    /// Latest stamped command per robot: (the step's time in ns, twist).
    latest: Vec<Option<(i64, Twist)>>,
    /// When each robot's last stamped command arrived.
    last_stamped_at: Vec<Option<Instant>>,
    /// Newest plain command per robot and when it arrived.
    plain: Vec<Option<(Instant, Twist)>>,
    responsive: Vec<bool>,
    /// Per robot, the steps whose solve it reported failed (each once, within the episode, so
    /// that a flood of forged statuses can neither inflate the count nor grow the set unbounded).
    failed_steps: Vec<std::collections::BTreeSet<usize>>,
    pending: VecDeque<Pending>,
    stats: Vec<RobotRuntime>,
    started: Option<Instant>,
    /// When any robot's command last arrived.
    last_answer: Instant,
    n: usize,
}

impl RemoteTeam {
    fn take_command(
        &mut self,
        received: crate::transport::Received<TwistStamped>,
        published_at: Instant,
        t_ns: i64,
        previous_ns: i64,
    ) {
        let Some(i) = topics::robot_of_topic(&received.topic) else {
            return;
        };
        if i >= self.n {
            return;
        }
        let stamp = received.message.header.stamp.nanoseconds();
        self.stats[i].commands_received += 1;
        // A stamp other than this step's or the previous one's cannot answer a step being
        // flown, and one from the future would mask every later command.
        if stamp != t_ns && stamp != previous_ns {
            self.stats[i].stale_or_future += 1;
            return;
        }
        self.last_answer = received.received_at;
        self.last_stamped_at[i] = Some(received.received_at);
        if stamp == t_ns {
            let ms = received
                .received_at
                .saturating_duration_since(published_at)
                .as_secs_f64()
                * 1e3;
            self.stats[i].latencies.push(ms);
            self.responsive[i] = true;
        }
        if self.latest[i].is_none_or(|(s, _)| stamp >= s) {
            self.latest[i] = Some((stamp, received.message.twist));
        }
    }

    fn drain_plain_commands(&mut self) {
        while let Some(r) = self.plain_commands.try_recv() {
            let Some(i) = topics::robot_of_topic(&r.topic).filter(|i| *i < self.n) else {
                continue;
            };
            self.stats[i].plain_commands_received += 1;
            self.last_answer = r.received_at;
            self.plain[i] = Some((r.received_at, r.message));
        }
    }

    fn drain_status(&mut self) {
        while let Some(s) = self.robot_status.try_recv() {
            let Some(i) = topics::robot_of_topic(&s.topic).filter(|i| *i < self.n) else {
                continue;
            };
            let Ok(status) = serde_json::from_str::<serde_json::Value>(&s.message.data) else {
                continue;
            };
            if status["state"] == "ready" {
                self.responsive[i] = true;
            }
            if let Some(cpu) = status["cpu_s"].as_f64() {
                self.stats[i].cpu_s = cpu;
            }
            // A failed solve of the step at `t_s` (the robot flew its fallback).
            if let (Some(true), Some(t)) =
                (status["solver_failed"].as_bool(), status["t_s"].as_f64())
            {
                let dt = self.options.scenario.dt_s;
                let step = (t / dt).round();
                if step >= 0.0 && step <= (self.options.scenario.time_limit_s / dt).ceil() {
                    self.failed_steps[i].insert(step as usize);
                }
            }
        }
    }

    fn wait_for_robots(&mut self) {
        let deadline = Instant::now() + Duration::from_secs_f64(self.options.startup_timeout_s);
        let mut announced = Instant::now() - Duration::from_secs(1);
        while Instant::now() < deadline && self.responsive.iter().any(|r| !r) {
            if announced.elapsed() >= Duration::from_millis(200) {
                let _ = self.status.put(&RosString {
                    data: r#"{"state": "waiting"}"#.into(),
                });
                announced = Instant::now();
            }
            if let Some(s) = self.robot_status.recv_timeout(Duration::from_millis(100)) {
                if let Some(i) = topics::robot_of_topic(&s.topic) {
                    if i < self.n {
                        self.responsive[i] = true;
                    }
                }
            }
        }
    }

    fn publish_step(&mut self, view: &TeamView<'_>) -> Result<()> {
        let t = view.step as f64 * view.dt_s;
        for i in 0..self.n {
            let x = &view.states[i];
            if let Some(Some(p)) = view.samples.robots.get(i) {
                self.pending.push_back(Pending {
                    step: view.step,
                    body: i,
                    message: PoseStamped::world(t, *p, Quaternion::from_roll_pitch(x[6], x[7])),
                });
            }
            self.attitude[i].put(&Vector3Stamped {
                header: Header::world(t),
                vector: Vector3 {
                    x: x[6],
                    y: x[7],
                    z: 0.0,
                },
            })?;
            self.goal[i].put(&PoseStamped::world(t, view.goals[i], Quaternion::default()))?;
        }
        for (o, sample) in view.samples.obstacles.iter().enumerate() {
            if let Some(p) = sample {
                self.pending.push_back(Pending {
                    step: view.step,
                    body: self.n + o,
                    message: PoseStamped::world(t, *p, Quaternion::default()),
                });
            }
        }
        while self
            .pending
            .front()
            .is_some_and(|p| p.step + self.options.mocap_delay_steps <= view.step)
        {
            let p = self.pending.pop_front().expect("checked");
            self.node_mocap[p.body].put(&p.message)?;
        }
        self.clock.put(&Clock {
            clock: Time::from_seconds(t),
        })?;
        self.publish_scene(view, t)
    }

    /// The scene for viewers, after the step's clock (it is telemetry: it must not delay the
    /// robots' inputs).
    fn publish_scene(&mut self, view: &TeamView<'_>, t: f64) -> Result<()> {
        let r = view.robot_radius_m;
        let robots: Vec<Body> = (0..self.n)
            .map(|i| {
                let x = &view.states[i];
                Body {
                    name: topics::robot_name(i),
                    position_m: [x[0], x[1], x[2]],
                    orientation: Quaternion::from_roll_pitch(x[6], x[7]),
                    semi_axes_m: [r; 3],
                }
            })
            .collect();
        let people: Vec<Body> = view
            .obstacles
            .iter()
            .enumerate()
            .map(|(o, ob)| Body {
                name: topics::person_name(o),
                position_m: ob.position,
                orientation: Quaternion::default(),
                semi_axes_m: ob.semi_axes,
            })
            .collect();
        self.scene
            .put(&scene::arena_markers(t, &robots, &people, view.goals))?;
        let mut bodies = robots;
        bodies.extend(people);
        self.tf.put(&scene::transforms(t, &bodies))
    }

    fn collect(&mut self, view: &TeamView<'_>, published_at: Instant) {
        let dt = view.dt_s;
        let t_ns = time_ns(view.step as f64 * dt);
        let previous_ns = time_ns(view.step.saturating_sub(1) as f64 * dt);
        let deadline = if self.options.lockstep {
            published_at + Duration::from_secs_f64(self.options.command_timeout_s)
        } else {
            let start = *self.started.get_or_insert(published_at);
            start + Duration::from_secs_f64((view.step + 1) as f64 * dt)
        };
        loop {
            self.drain_status();
            let answered = |s: &Self| {
                (0..s.n).all(|i| !s.responsive[i] || s.latest[i].is_some_and(|(st, _)| st == t_ns))
            };
            if self.options.lockstep && answered(self) {
                break;
            }
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            // Short waits: plain commands and status arrive on other channels.
            let wait = (deadline - now).min(Duration::from_millis(5));
            if let Some(r) = self.commands.recv_timeout(wait) {
                self.take_command(r, published_at, t_ns, previous_ns);
            }
        }
        // Whatever else arrived in time.
        while let Some(r) = self.commands.try_recv() {
            self.take_command(r, published_at, t_ns, previous_ns);
        }
        self.drain_plain_commands();
    }
}

impl TeamPlanner for RemoteTeam {
    fn name(&self) -> String {
        self.options.planner_label.clone()
    }

    fn communicates(&self) -> bool {
        false
    }

    fn plan_team(&mut self, view: &TeamView<'_>, out: &mut [RobotCommand]) {
        if view.step == 0 {
            self.wait_for_robots();
        }
        let published_at = Instant::now();
        if let Err(e) = self.publish_step(view) {
            eprintln!("arena: publishing step {} failed: {e}", view.step);
        }
        self.collect(view, published_at);
        let t_ns = time_ns(view.step as f64 * view.dt_s);
        let previous_ns = time_ns(view.step.saturating_sub(1) as f64 * view.dt_s);
        let hold = Duration::from_secs_f64(self.options.command_hold_s);
        let now = Instant::now();
        let within_hold = |at: Option<Instant>| at.is_some_and(|a| now.duration_since(a) <= hold);
        for (i, command) in out.iter_mut().enumerate() {
            command.plan.clear();
            command.prediction_time_s = 0.0;
            command.planning_time_s = 0.0;
            command.solver_failed = false;
            let stats = &mut self.stats[i];
            match self.latest[i] {
                Some((stamp, twist)) if stamp == t_ns => {
                    stats.commands_on_time += 1;
                    command.control = crate::bebop::to_control(&self.options.driver, &twist);
                }
                Some((stamp, twist))
                    if !self.options.lockstep && stamp == previous_ns && view.step > 0 =>
                {
                    stats.deadline_misses += 1;
                    command.control = crate::bebop::to_control(&self.options.driver, &twist);
                }
                // No stamped commands from this robot lately: a ROS 2 node's plain command.
                _ if !within_hold(self.last_stamped_at[i])
                    && within_hold(self.plain[i].map(|(at, _)| at)) =>
                {
                    stats.plain_commands_flown += 1;
                    let (_, twist) = self.plain[i].expect("within the hold");
                    command.control = crate::bebop::to_control(&self.options.driver, &twist);
                }
                _ => {
                    stats.missing += 1;
                    command.control = Control::zeros();
                    if self.options.lockstep {
                        self.responsive[i] = false;
                    }
                }
            }
        }
    }
}

/// Runs the arena until the episode ends.
pub fn run_arena(options: ArenaOptions) -> Result<ArenaRun> {
    let mut scenario = options.scenario.clone();
    // Motion capture gives poses only: the robots filter velocities, and so does the episode's
    // own sensing (the same filter, the same samples), which is what the arena publishes.
    scenario.sensing.filter_velocities = true;
    scenario
        .validate("arena scenario")
        .map_err(|e| RuntimeError::Other(e.to_string()))?;
    check_timeout("command_timeout_s", options.command_timeout_s, 60.0)?;
    check_timeout("startup_timeout_s", options.startup_timeout_s, 3600.0)?;
    check_timeout("command_hold_s", options.command_hold_s, 60.0)?;
    if options.mocap_delay_steps > 100 {
        return Err(RuntimeError::Invalid {
            field: "mocap_delay_steps".into(),
            reason: format!("must be at most 100, got {}", options.mocap_delay_steps),
        });
    }
    check_bebop_flight(&scenario, &options.driver)?;
    let n = scenario.robots.len();
    let m = scenario.obstacles.len();
    let session = options.endpoints.open()?;
    // Record from before the first sample, on the arena's own session.
    let recorder = match &options.record {
        Some(dir) => Some(Recorder::start(&session, options.endpoints.domain_id, dir)?),
        None => None,
    };
    let mut node = Node::new(session, options.endpoints.domain_id, "swarmcast_arena")?;
    let mut node_mocap = Vec::with_capacity(n + m);
    for body in topics::body_names(n, m) {
        node_mocap.push(node.publisher(&topics::mocap(&body), Traffic::Control)?);
    }
    let mut attitude = Vec::with_capacity(n);
    let mut goal = Vec::with_capacity(n);
    for i in 0..n {
        let name = topics::robot_name(i);
        attitude.push(node.publisher(&topics::attitude(&name), Traffic::Control)?);
        goal.push(node.publisher(&topics::goal(&name), Traffic::Control)?);
    }
    let per_robot = |topic: fn(&str) -> String| -> Vec<String> {
        (0..n).map(|i| topic(&topics::robot_name(i))).collect()
    };
    let mut team = RemoteTeam {
        clock: node.publisher(topics::CLOCK, Traffic::Control)?,
        status: node.publisher(topics::ARENA_STATUS, Traffic::Control)?,
        scene: node.publisher(topics::SCENE_MARKERS, Traffic::Telemetry)?,
        tf: node.publisher(topics::TF, Traffic::Telemetry)?,
        commands: node.subscriber_on(
            topics::CMD_VEL_STAMPED_ALL,
            &per_robot(topics::cmd_vel_stamped),
        )?,
        plain_commands: node.subscriber_on(topics::CMD_VEL_ALL, &per_robot(topics::cmd_vel))?,
        robot_status: node.subscriber_on(topics::STATUS_ALL, &per_robot(topics::status))?,
        node_mocap,
        attitude,
        goal,
        latest: vec![None; n],
        last_stamped_at: vec![None; n],
        plain: vec![None; n],
        responsive: vec![false; n],
        failed_steps: vec![Default::default(); n],
        pending: VecDeque::new(),
        stats: (0..n)
            .map(|i| RobotRuntime {
                name: topics::robot_name(i),
                ..RobotRuntime::default()
            })
            .collect(),
        started: None,
        last_answer: Instant::now(),
        n,
        options,
    };
    let started = Instant::now();
    let seed = episode_seed(team.options.seed, team.options.instance);
    let mut simulation = Simulation::new(&scenario, seed);
    let mut abandoned = false;
    while !simulation.finished() {
        simulation.step(&mut team);
        // No robot at all for this long: stop rather than fly an empty arena to the time limit.
        if team.last_answer.elapsed() > Duration::from_secs_f64(ABANDON_AFTER_S) {
            abandoned = true;
            break;
        }
    }
    let mut log = simulation.into_log();
    log.planner = team.options.planner_label.clone();
    for _ in 0..5 {
        let _ = team.status.put(&RosString {
            data: format!(
                r#"{{"state": "finished", "steps": {}}}"#,
                log.commands.len()
            ),
        });
        std::thread::sleep(Duration::from_millis(20));
    }
    // The robots' last statuses, then their failed solves into the log, at the step each was for.
    team.drain_status();
    for (i, steps) in team.failed_steps.iter().enumerate() {
        for &k in steps {
            if let Some(command) = log.commands.get_mut(k).and_then(|step| step.get_mut(i)) {
                command.solver_failed = true;
            }
        }
    }
    let metrics = EpisodeMetrics::from_log(&log);
    let mut robots = std::mem::take(&mut team.stats);
    for (r, failed) in robots.iter_mut().zip(&team.failed_steps) {
        r.solver_failures = failed.len();
        r.latency_ms = Percentiles::of(&r.latencies);
        r.latency_max_ms = r.latencies.iter().copied().fold(0.0, f64::max);
    }
    // Let the robots' last samples arrive before the bag is closed.
    let recording = match recorder {
        Some(r) => {
            std::thread::sleep(Duration::from_millis(200));
            Some(r.finish()?)
        }
        None => None,
    };
    if abandoned {
        return Err(RuntimeError::Other(format!(
            "arena: no robot answered for {ABANDON_AFTER_S} s (step {}); stopped",
            log.commands.len()
        )));
    }
    let runtime = RuntimeReport {
        mode: if team.options.lockstep {
            "lockstep"
        } else {
            "real-time"
        }
        .into(),
        steps: log.commands.len(),
        wall_s: started.elapsed().as_secs_f64(),
        robots,
        malformed_commands: team.commands.malformed() + team.plain_commands.malformed(),
        recording,
    };
    Ok(ArenaRun {
        episode: Episode {
            log,
            metrics,
            world: scenario.world,
        },
        runtime,
    })
}
