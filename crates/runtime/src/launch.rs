//! `swarmcast launch`: the arena and one process per robot on loopback, for a one-command
//! demonstration. Every process it starts is stopped when it returns, also on failure (a guard
//! kills what is still running when dropped).

use std::net::TcpListener;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::transport::{check_timeout, Result, RuntimeError};

/// What to launch.
#[derive(Clone, Debug)]
pub struct LaunchOptions {
    /// The `swarmcast` binary to start the processes from.
    pub exe: PathBuf,
    /// The scenario argument (a built-in name or a `.toml` file), as `run` takes it.
    pub scenario: String,
    /// Instance and seed.
    pub instance: u64,
    /// Seed.
    pub seed: u64,
    /// Number of robots in the scenario (one process each).
    pub robots: usize,
    /// Planner of every robot.
    pub planner: String,
    /// Model argument (rnn), passed on.
    pub model: Option<String>,
    /// Lockstep instead of real time.
    pub lockstep: bool,
    /// Output folder (the arena writes `metrics.json`, `episode.npz`, `runtime.json` there).
    pub out: PathBuf,
    /// Extra arguments for the arena and every robot alike (e.g. `--max-tilt-deg 14`).
    pub common_args: Vec<String>,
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
    /// A zenoh configuration file every process starts from.
    pub zenoh_config: Option<PathBuf>,
    /// The arena records every topic as a rosbag2 bag in this folder.
    pub record: Option<PathBuf>,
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

/// `--connect E` for each endpoint, and `--zenoh-config FILE`.
fn network_args(c: &mut Command, o: &LaunchOptions, connect: &[String]) {
    for e in connect {
        c.args(["--connect", e]);
    }
    if let Some(file) = &o.zenoh_config {
        c.arg("--zenoh-config").arg(file);
    }
}

fn robot_command(o: &LaunchOptions, connect: &[String], i: usize) -> Command {
    let mut c = Command::new(&o.exe);
    c.args(["robot", "--scenario", &o.scenario])
        .args([
            "--instance",
            &o.instance.to_string(),
            "--seed",
            &o.seed.to_string(),
        ])
        .args([
            "--name",
            &crate::topics::robot_name(i),
            "--planner",
            &o.planner,
        ]);
    network_args(&mut c, o, connect);
    if let Some(m) = &o.model {
        c.args(["--model", m]);
    }
    if o.lockstep {
        c.arg("--lockstep");
    }
    c.args(&o.common_args);
    c.stdout(Stdio::null()).stderr(Stdio::inherit());
    c
}

fn spawn(mut c: Command, what: &str) -> Result<Child> {
    c.spawn()
        .map_err(|e| RuntimeError::Other(format!("cannot start {what}: {e}")))
}

/// Starts the arena and the robots, waits for the arena to finish the episode, and stops
/// everything. Returns the arena's exit status (0 on success).
pub fn launch(o: &LaunchOptions) -> Result<i32> {
    check_timeout("timeout_s", o.timeout_s, MAX_LAUNCH_TIMEOUT_S)?;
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
    let mut children = Children(Vec::new());
    let mut arena = Command::new(&o.exe);
    arena
        .args(["arena", "--scenario", &o.scenario])
        .args([
            "--instance",
            &o.instance.to_string(),
            "--seed",
            &o.seed.to_string(),
        ])
        .args(["--planner-label", &o.planner]);
    // Through a router every process connects to it (and listens on a free loopback port, for
    // its peers on this computer); without one the robots connect to the arena's endpoint.
    let robots_connect = if o.router.is_empty() {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
        arena.args(["--listen", &endpoint]);
        network_args(&mut arena, o, &[]);
        vec![endpoint]
    } else {
        network_args(&mut arena, o, &o.router);
        o.router.clone()
    };
    if let Some(dir) = &o.record {
        arena.arg("--record").arg(dir);
    }
    arena.arg("--out").arg(&o.out).args(&o.common_args);
    if o.lockstep {
        arena.arg("--lockstep");
    }
    arena.stdout(Stdio::inherit()).stderr(Stdio::inherit());
    children
        .0
        .push(("arena".into(), spawn(arena, "the arena")?));
    // Let the arena listen before the robots connect (they retry anyway).
    std::thread::sleep(Duration::from_millis(300));
    for i in 0..o.robots {
        let child = spawn(robot_command(o, &robots_connect, i), &format!("robot {i}"))?;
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
            if killed_at.is_none() && elapsed >= at && i < o.robots {
                let (_, child) = &mut children.0[1 + i];
                let _ = child.kill();
                let _ = child.wait();
                eprintln!("launch: killed robot_{i} at {elapsed:.1} s");
                killed_at = Some(Instant::now());
            }
            if let (Some(k), Some(after), false) = (killed_at, o.restart_after_s, restarted) {
                if k.elapsed().as_secs_f64() >= after {
                    let child = spawn(robot_command(o, &robots_connect, i), &format!("robot {i}"))?;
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
