//! `swarmcast launch`: the arena and one process per robot on loopback, for a one-command
//! demonstration. Every process it starts is stopped when it returns, also on failure (a guard
//! kills what is still running when dropped).

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use swarmcast_core::bebop::DriverSettings;
use swarmcast_core::scenario::Scenario;
use swarmcast_lstm::ModelSource;
use swarmcast_planners::PlannerKind;

use crate::transport::{check_timeout, Result, RuntimeError};
use crate::{ArenaOptions, Endpoints, RobotOptions};

/// What to launch: the arena's options and every robot's (the same but for its index and, set
/// here, its endpoints).
#[derive(Clone, Debug)]
pub struct LaunchOptions {
    /// The arena. Its endpoints are set by the launch: it listens on a free loopback port, or
    /// connects to `router`; its `config_file` is kept.
    pub arena: ArenaOptions,
    /// Every robot: `index` is set per process, the endpoints as the arena's.
    pub robot: RobotOptions,
    /// Kill robot `i` after `s` seconds of wall-clock time (a fault), and restart it after
    /// another `restart_after_s` seconds when given.
    pub kill: Option<(usize, f64)>,
    /// Restart the killed robot after this long (s).
    pub restart_after_s: Option<f64>,
    /// Longest the whole launch may take (s).
    pub timeout_s: f64,
    /// zenoh endpoints of a router (e.g. `rmw_zenohd`'s `tcp/127.0.0.1:7447`) that the arena and
    /// every robot connect to, as ROS 2 nodes do; empty: the robots connect to the arena.
    pub router: Vec<String>,
}

impl LaunchOptions {
    /// A launch of `planner` robots (the rnn planner flying `model`) in `scenario`: the arena
    /// labels its log with the planner's name, and every process starts from `endpoints` (its
    /// `config_file`; the launch sets the rest). Real time, no fault, a 600 s limit.
    pub fn new(
        scenario: Scenario,
        planner: PlannerKind,
        model: ModelSource,
        endpoints: Endpoints,
    ) -> Self {
        let mut arena = ArenaOptions::new(scenario.clone(), endpoints.clone());
        arena.planner_label = planner.name().to_string();
        Self {
            arena,
            robot: RobotOptions::new(0, scenario, planner, model, endpoints),
            kill: None,
            restart_after_s: None,
            timeout_s: 600.0,
            router: Vec::new(),
        }
    }

    /// Flies `instance` of the scenario with `seed` (the episode's random stream).
    pub fn with_instance(mut self, instance: u64, seed: u64) -> Self {
        (self.arena.instance, self.arena.seed) = (instance, seed);
        self
    }

    /// Lockstep (deterministic) or real time, for the arena and every robot alike.
    pub fn with_lockstep(mut self, lockstep: bool) -> Self {
        (self.arena.lockstep, self.robot.lockstep) = (lockstep, lockstep);
        self
    }

    /// The drones' driver settings, which the arena's and the robots' `cmd_vel` share.
    pub fn with_driver(mut self, driver: DriverSettings) -> Self {
        (self.arena.driver, self.robot.driver) = (driver, driver);
        self
    }
}

/// One process of a launch, as it reads its options from the file the launch writes.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChildOptions {
    /// The arena.
    Arena(ArenaOptions),
    /// One robot.
    Robot(RobotOptions),
}

impl ChildOptions {
    /// Reads the options a launch wrote to `file`.
    pub fn read(file: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(file).map_err(|e| RuntimeError::Invalid {
            field: "options_file".into(),
            reason: format!("{}: cannot read: {e}", file.display()),
        })?;
        serde_json::from_str(&text).map_err(|e| RuntimeError::Invalid {
            field: "options_file".into(),
            reason: format!("{}: {e}", file.display()),
        })
    }
}

/// Which process a launch is starting, for the caller's command line of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Process {
    /// The arena.
    Arena,
    /// Robot `i`.
    Robot(usize),
}

/// The longest `timeout_s` and `restart_after_s` (s): a day.
pub const MAX_LAUNCH_TIMEOUT_S: f64 = 86_400.0;

/// Kills and reaps every child still running when dropped.
struct Children(Vec<(String, Child)>);

impl Drop for Children {
    fn drop(&mut self) {
        for (_, child) in &mut self.0 {
            if matches!(child.try_wait(), Ok(None)) {
                let _ = child.kill();
            }
            let _ = child.wait();
        }
    }
}

/// A free TCP port on 127.0.0.1.
pub fn free_port() -> Result<u16> {
    let listener = TcpListener::bind("127.0.0.1:0")
        .map_err(|e| RuntimeError::Other(format!("no free port on 127.0.0.1: {e}")))?;
    listener
        .local_addr()
        .map(|a| a.port())
        .map_err(|e| RuntimeError::Other(e.to_string()))
}

/// Writes `options` as the options file of one process.
fn write_options(dir: &Path, name: &str, options: &ChildOptions) -> Result<PathBuf> {
    let file = dir.join(format!("{name}.json"));
    let text = serde_json::to_string(options).map_err(|e| RuntimeError::Other(e.to_string()))?;
    std::fs::write(&file, text)
        .map_err(|e| RuntimeError::Other(format!("{}: cannot write: {e}", file.display())))?;
    Ok(file)
}

fn spawn(mut c: Command, what: &str) -> Result<Child> {
    c.spawn()
        .map_err(|e| RuntimeError::Other(format!("cannot start {what}: {e}")))
}

/// Checks the options before any process starts: the robots' (once, for all of them), the
/// fault's and the time limits.
fn check_launch(o: &LaunchOptions) -> Result<()> {
    check_timeout("timeout_s", o.timeout_s, MAX_LAUNCH_TIMEOUT_S)?;
    let robots = o.arena.scenario.robots.len();
    if let Some((i, at)) = o.kill {
        if i >= robots || !(at.is_finite() && at >= 0.0) {
            return Err(RuntimeError::Invalid {
                field: "kill".into(),
                reason: format!(
                    "robot {i} at {at} s: the robot must be one of the {robots} and the time ≥ 0 s"
                ),
            });
        }
    }
    match (o.restart_after_s, o.kill) {
        (Some(_), None) => {
            return Err(RuntimeError::Invalid {
                field: "restart_after_s".into(),
                reason: "restarts the robot that `kill` stops: give `kill` too".into(),
            })
        }
        (Some(s), Some(_)) if !(0.0..=MAX_LAUNCH_TIMEOUT_S).contains(&s) => {
            return Err(RuntimeError::Invalid {
                field: "restart_after_s".into(),
                reason: format!("must be in [0, {MAX_LAUNCH_TIMEOUT_S}] s, got {s}"),
            })
        }
        _ => {}
    }
    crate::check_robot(&RobotOptions {
        index: 0,
        ..o.robot.clone()
    })
}

/// Starts the arena and the robots, waits for the arena to finish the episode, and stops
/// everything. Each process reads its options from a file the launch writes
/// ([`ChildOptions::read`]); `command` is the caller's command line of process `p` with options
/// file `file` (the launch sets its standard streams). Returns the arena's exit status (0 on
/// success).
pub fn launch(o: &LaunchOptions, command: impl Fn(Process, &Path) -> Command) -> Result<i32> {
    check_launch(o)?;
    let robots = o.arena.scenario.robots.len();
    let files = tempfile::Builder::new()
        .prefix("swarmcast-launch-")
        .tempdir()
        .map_err(|e| RuntimeError::Other(format!("no folder for the processes' options: {e}")))?;
    // Through a router every process connects to it; without one the robots connect to the
    // arena's endpoint on a free loopback port.
    let mut arena = o.arena.clone();
    let mut robot = o.robot.clone();
    robot.endpoints.listen.clear();
    robot.endpoints.config_file = arena.endpoints.config_file.clone();
    if o.router.is_empty() {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
        arena.endpoints.listen = vec![endpoint.clone()];
        arena.endpoints.connect.clear();
        robot.endpoints.connect = vec![endpoint];
    } else {
        arena.endpoints.listen.clear();
        arena.endpoints.connect = o.router.clone();
        robot.endpoints.connect = o.router.clone();
    }
    let arena_file = write_options(files.path(), "arena", &ChildOptions::Arena(arena))?;
    let robot_files = (0..robots)
        .map(|i| {
            let options = ChildOptions::Robot(RobotOptions {
                index: i,
                ..robot.clone()
            });
            write_options(files.path(), &crate::topics::robot_name(i), &options)
        })
        .collect::<Result<Vec<_>>>()?;
    let robot_command = |i: usize| {
        let mut c = command(Process::Robot(i), &robot_files[i]);
        c.stdout(Stdio::null()).stderr(Stdio::inherit());
        c
    };
    let mut children = Children(Vec::new());
    let mut arena_command = command(Process::Arena, &arena_file);
    arena_command
        .stdout(Stdio::inherit())
        .stderr(Stdio::inherit());
    children
        .0
        .push(("arena".into(), spawn(arena_command, "the arena")?));
    // Let the arena listen before the robots connect (they retry anyway).
    std::thread::sleep(Duration::from_millis(300));
    for i in 0..robots {
        let child = spawn(robot_command(i), &format!("robot {i}"))?;
        children.0.push((format!("robot_{i}"), child));
    }
    let started = Instant::now();
    let mut killed_at: Option<Instant> = None;
    let mut restarted = false;
    loop {
        if let Some(status) = children.0[0]
            .1
            .try_wait()
            .map_err(|e| RuntimeError::Other(e.to_string()))?
        {
            // The episode is over; the robots exit on the arena's `finished` (give them a moment).
            let deadline = Instant::now() + Duration::from_secs(5);
            while Instant::now() < deadline
                && children.0[1..]
                    .iter_mut()
                    .any(|(_, c)| matches!(c.try_wait(), Ok(None)))
            {
                std::thread::sleep(Duration::from_millis(20));
            }
            return Ok(status.code().unwrap_or(1));
        }
        let elapsed = started.elapsed().as_secs_f64();
        if elapsed > o.timeout_s {
            return Err(RuntimeError::Other(format!(
                "launch: the episode did not finish within {} s; every process was stopped",
                o.timeout_s
            )));
        }
        if let Some((i, at)) = o.kill {
            if killed_at.is_none() && elapsed >= at {
                let (_, child) = &mut children.0[1 + i];
                let _ = child.kill();
                let _ = child.wait();
                eprintln!("launch: killed robot_{i} at {elapsed:.1} s");
                killed_at = Some(Instant::now());
            }
            if let (Some(k), Some(after), false) = (killed_at, o.restart_after_s, restarted) {
                if k.elapsed().as_secs_f64() >= after {
                    let child = spawn(robot_command(i), &format!("robot {i}"))?;
                    children.0[1 + i].1 = child;
                    restarted = true;
                    eprintln!("launch: restarted robot_{i}");
                }
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The `swarmcast` binary next to the running one (the current executable).
pub fn current_exe() -> Result<PathBuf> {
    std::env::current_exe()
        .map_err(|e| RuntimeError::Other(format!("cannot find the swarmcast binary: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmcast_core::scenario::Generator;

    #[test]
    fn a_process_reads_back_exactly_the_options_the_launch_wrote() {
        let dir = tempfile::tempdir().unwrap();
        // Generated positions have full-precision decimals: any rounding would show.
        let scenario = Generator::AsymmetricSwap.generate(3, 11);
        let mut arena = ArenaOptions::new(scenario, Default::default());
        arena.seed = u64::MAX;
        let file = write_options(dir.path(), "arena", &ChildOptions::Arena(arena.clone())).unwrap();
        match ChildOptions::read(&file).unwrap() {
            ChildOptions::Arena(back) => {
                assert_eq!(back.scenario, arena.scenario);
                assert_eq!(back.seed, u64::MAX);
                assert_eq!(back.driver, arena.driver);
            }
            other => panic!("read back {other:?}"),
        }
        std::fs::write(&file, "{\"arena\": 3}").unwrap();
        let err = ChildOptions::read(&file).unwrap_err().to_string();
        assert!(
            err.contains("options_file") && err.contains("arena.json"),
            "{err}"
        );
    }
}
