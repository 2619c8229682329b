//! `swarmcast-ros arena`, `robot`, `launch` and `export`: flags → `swarmcast-runtime` calls.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use swarmcast_lstm::ModelSource;
use swarmcast_planners::PlannerKind;
use swarmcast_runtime::bebop::DriverSettings;
use swarmcast_runtime::{ArenaOptions, ChildOptions, Endpoints, LaunchOptions, RobotOptions};

use swarmcast_flags::{model_source, options, ScenarioArgs, SetArgs};

/// Network flags shared by the arena and the robots (the fields of `Endpoints`).
#[derive(Args, Debug, Clone, Serialize)]
pub struct NetArgs {
    /// zenoh endpoints to listen on (default `tcp/127.0.0.1:0`).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// zenoh endpoints to connect to, e.g. the arena's or a router's `tcp/HOST:7447`.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// A zenoh configuration file (JSON5) to start from; multicast scouting stays off.
    #[arg(long = "zenoh-config", value_name = "FILE")]
    pub config_file: Option<PathBuf>,
    /// ROS domain id.
    #[arg(long, default_value_t = 0)]
    pub domain_id: u32,
    #[command(flatten)]
    #[serde(skip)]
    pub driver: DriverArgs,
}

/// The drones' driver settings that `cmd_vel` fractions refer to.
#[derive(Args, Debug, Clone)]
pub struct DriverArgs {
    /// The drones' maximum tilt setting (degrees).
    #[arg(long, default_value_t = 12.0)]
    pub max_tilt_deg: f64,
    /// The drones' maximum vertical speed setting (m/s).
    #[arg(long = "max-vertical-speed", default_value_t = 1.0)]
    pub max_vertical_speed_mps: f64,
}

impl DriverArgs {
    fn settings(&self) -> DriverSettings {
        DriverSettings {
            max_tilt_rad: self.max_tilt_deg.to_radians(),
            max_vertical_speed_mps: self.max_vertical_speed_mps,
        }
    }
}

/// Which scenario instance.
#[derive(Args, Debug, Clone)]
pub struct InstanceArgs {
    /// Built-in scenario name or a scenario .toml file.
    #[arg(long)]
    pub scenario: String,
    /// Instance index of a built-in scenario.
    #[arg(long, default_value_t = 0)]
    pub instance: u64,
    /// Seed of the scenario generator and of the episode's randomness.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub flags: ScenarioArgs,
}

impl InstanceArgs {
    fn scenario(&self) -> Result<swarmcast_core::scenario::Scenario> {
        let names = std::slice::from_ref(&self.scenario);
        let source = swarmcast_flags::scenario_sources(names, &self.flags)?.remove(0);
        Ok(source.instance(self.instance, self.seed))
    }
}

/// `swarmcast arena`.
#[derive(Args, Debug)]
pub struct ArenaArgs {
    #[command(flatten)]
    pub instance: InstanceArgs,
    #[command(flatten)]
    pub net: NetArgs,
    /// Wait for every robot's command each step (deterministic) instead of running at 1/Δt.
    #[arg(long)]
    pub lockstep: bool,
    /// Lockstep: seconds to wait for a robot's command before it counts as missing.
    #[arg(long = "command-timeout", default_value_t = 2.0)]
    pub command_timeout_s: f64,
    /// Seconds to wait for the robots to report ready before step 0.
    #[arg(long = "startup-timeout", default_value_t = 30.0)]
    pub startup_timeout_s: f64,
    /// Motion-capture latency in steps.
    #[arg(long, default_value_t = 0)]
    pub mocap_delay_steps: usize,
    /// Seconds a plain `cmd_vel` (from any ROS 2 node) is flown after it arrives.
    #[arg(long = "command-hold", default_value_t = swarmcast_runtime::arena::DEFAULT_COMMAND_HOLD_S)]
    pub command_hold_s: f64,
    /// The planner name for the log (what the robots fly).
    #[arg(long, default_value = "remote")]
    pub planner_label: String,
    /// Record every topic of the domain as a rosbag2 bag (MCAP) in this new folder.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// `swarmcast robot`.
#[derive(Args, Debug)]
pub struct RobotArgs {
    #[command(flatten)]
    pub instance: InstanceArgs,
    #[command(flatten)]
    pub net: NetArgs,
    /// The robot's name, `robot_<INDEX>` (INDEX: its place in the scenario's robot list).
    #[arg(long, value_parser = robot_name, required_unless_present = "index", conflicts_with = "index")]
    pub name: Option<usize>,
    /// The robot's index in the scenario (the same as `--name robot_<INDEX>`).
    #[arg(long)]
    pub index: Option<usize>,
    /// Planner: rnn, cvm, bvc or go-to-goal.
    #[arg(long, default_value = "rnn")]
    pub planner: PlannerKind,
    /// Model of the rnn planner: a shipped name or a folder (default: the shipped default).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// Snap times to the Δt grid (use with `arena --lockstep`).
    #[arg(long)]
    pub lockstep: bool,
    /// Exit after this many seconds without /clock once flying.
    #[arg(long = "idle-timeout", default_value_t = swarmcast_runtime::robot::ROBOT_IDLE_TIMEOUT_S)]
    pub idle_timeout_s: f64,
    /// Do not publish the plan and predictions.
    #[arg(long)]
    pub no_plans: bool,
}

/// `swarmcast launch`.
#[derive(Args, Debug)]
pub struct LaunchArgs {
    #[command(flatten)]
    pub instance: InstanceArgs,
    /// Planner of every robot: rnn, cvm, bvc or go-to-goal.
    #[arg(long, default_value = "rnn")]
    pub planner: PlannerKind,
    /// Model of the rnn planner (default: as `robot`).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// Deterministic lockstep instead of real time.
    #[arg(long)]
    pub lockstep: bool,
    /// Kill robot I after S seconds (a fault): `I@S`.
    #[arg(long, value_name = "I@S", value_parser = kill)]
    pub kill: Option<(usize, f64)>,
    /// Restart the killed robot after this many seconds.
    #[arg(long = "restart-after", value_name = "S")]
    pub restart_after_s: Option<f64>,
    /// Give up (and stop every process) after this many seconds.
    #[arg(long = "timeout", default_value_t = 600.0)]
    pub timeout_s: f64,
    #[command(flatten)]
    pub driver: DriverArgs,
    /// A zenoh router that every process connects to, e.g. `rmw_zenohd`'s `tcp/127.0.0.1:7447`.
    #[arg(long, value_name = "ENDPOINT")]
    pub router: Vec<String>,
    /// A zenoh configuration file (JSON5) every process starts from; multicast scouting stays off.
    #[arg(long = "zenoh-config", value_name = "FILE")]
    pub config_file: Option<PathBuf>,
    /// Record every topic as a rosbag2 bag (MCAP) in this new folder.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// `swarmcast child` (hidden): one process of a `launch`, its options from the file it wrote.
#[derive(Args, Debug)]
pub struct ChildArgs {
    /// The options file the launch wrote.
    #[arg(long = "options", value_name = "FILE")]
    pub options_file: PathBuf,
    /// The arena's output folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `swarmcast export`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The episode to export (`episode.npz` of `run`, `arena` or `launch`).
    #[arg(long)]
    pub episode: PathBuf,
    /// Write a rosbag2 bag (MCAP) into this new folder.
    #[arg(long, value_name = "DIR")]
    pub rosbag2: PathBuf,
    /// Wall-clock time of the first frame (ns since the Unix epoch; default: the file's
    /// modification time less the episode's length).
    #[arg(long, value_name = "NS")]
    pub start_time_ns: Option<u64>,
    #[command(flatten)]
    pub driver: DriverArgs,
}

/// `--name robot_<INDEX>`: the index.
fn robot_name(text: &str) -> Result<usize, String> {
    swarmcast_runtime::topics::robot_index(text)
        .ok_or_else(|| format!("expected robot_<INDEX>, got `{text}`"))
}

/// `--kill I@S`: robot I after S seconds.
fn kill(text: &str) -> Result<(usize, f64), String> {
    text.split_once('@')
        .and_then(|(i, s)| Some((i.parse().ok()?, s.parse().ok()?)))
        .ok_or_else(|| format!("expected ROBOT@SECONDS, got `{text}`"))
}

pub fn export(a: ExportArgs) -> Result<()> {
    let driver = a.driver.settings();
    let bag = swarmcast_runtime::export::export_episode(
        &a.episode,
        &a.rosbag2,
        a.start_time_ns,
        &driver,
    )?;
    let (n, topics, dir) = (bag.messages, bag.topics, a.rosbag2.display());
    println!("wrote a rosbag2 bag of {n} messages on {topics} topics to {dir}");
    Ok(())
}

pub fn arena(a: ArenaArgs) -> Result<()> {
    let endpoints = options(&Endpoints::default(), &a.net, &SetArgs::default())?;
    let mut o = ArenaOptions::new(a.instance.scenario()?, endpoints);
    (o.instance, o.seed, o.lockstep) = (a.instance.instance, a.instance.seed, a.lockstep);
    (o.command_timeout_s, o.startup_timeout_s) = (a.command_timeout_s, a.startup_timeout_s);
    (o.mocap_delay_steps, o.command_hold_s) = (a.mocap_delay_steps, a.command_hold_s);
    (o.record, o.driver, o.planner_label) = (a.record, a.net.driver.settings(), a.planner_label);
    fly_arena(o, &a.out)
}

/// Runs the arena, writes its outputs into `out` and prints its report.
fn fly_arena(options: ArenaOptions, out: &Path) -> Result<()> {
    let run = swarmcast_runtime::run_arena(options)?;
    run.write_outputs(out)?;
    print!(
        "{}{}",
        swarmcast_eval::tables::episode_table(&run.episode.metrics),
        run.runtime
    );
    Ok(())
}

pub fn robot(a: RobotArgs) -> Result<()> {
    let index = a.index.or(a.name).expect("clap requires --index or --name");
    let endpoints = options(&Endpoints::default(), &a.net, &SetArgs::default())?;
    let model = a.model.unwrap_or_default();
    let mut o = RobotOptions::new(index, a.instance.scenario()?, a.planner, model, endpoints);
    (o.lockstep, o.idle_timeout_s) = (a.lockstep, a.idle_timeout_s);
    (o.driver, o.publish_plans) = (a.net.driver.settings(), !a.no_plans);
    fly_robot(o)
}

/// Runs a robot process and prints its report.
fn fly_robot(options: RobotOptions) -> Result<()> {
    eprintln!("{}", swarmcast_runtime::run_robot(options)?);
    Ok(())
}

/// `swarmcast child`: the process a launch started.
pub fn child(a: ChildArgs) -> Result<()> {
    match (ChildOptions::read(&a.options_file)?, a.out) {
        (ChildOptions::Arena(options), Some(out)) => fly_arena(options, &out),
        (ChildOptions::Arena(_), None) => anyhow::bail!("--out: the arena needs an output folder"),
        (ChildOptions::Robot(options), _) => fly_robot(options),
    }
}

/// `force`: the global `--force`, passed on to the arena, which claims the output folder.
pub fn launch(a: LaunchArgs, force: bool) -> Result<()> {
    let endpoints = Endpoints {
        config_file: a.config_file.clone(),
        ..Endpoints::default()
    };
    let model = a.model.clone().unwrap_or_default();
    let mut options = LaunchOptions::new(a.instance.scenario()?, a.planner, model, endpoints)
        .with_instance(a.instance.instance, a.instance.seed)
        .with_lockstep(a.lockstep)
        .with_driver(a.driver.settings());
    options.arena.record = a.record.clone();
    (options.kill, options.restart_after_s) = (a.kill, a.restart_after_s);
    (options.timeout_s, options.router) = (a.timeout_s, a.router);
    let exe = swarmcast_runtime::launch::current_exe()?;
    let code = swarmcast_runtime::launch(&options, |process, file| {
        let mut c = std::process::Command::new(&exe);
        c.arg("child").arg("--options").arg(file);
        if process == swarmcast_runtime::Process::Arena {
            c.arg("--out").arg(&a.out);
            if force {
                c.arg("--force");
            }
        }
        c
    })?;
    anyhow::ensure!(code == 0, "the arena exited with status {code}");
    Ok(())
}
