//! `swarmcast arena`, `robot` and `launch`: flags → `swarmcast-runtime` calls.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use swarmcast_core::scenario::SensingSpec;
use swarmcast_eval::tables::episode_table;
use swarmcast_eval::{write_episode_outputs, Overrides, ScenarioSource};
use swarmcast_io::json::write_json;
use swarmcast_lstm::ModelSource;
use swarmcast_planners::PlannerKind;
use swarmcast_runtime::bebop::DriverSettings;
use swarmcast_runtime::{ArenaOptions, Endpoints, LaunchOptions, RobotOptions, RuntimeError};

/// Network flags shared by the arena and the robots.
#[derive(Args, Debug, Clone)]
pub struct NetArgs {
    /// zenoh endpoints to listen on (default `tcp/127.0.0.1:0`).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// zenoh endpoints to connect to, e.g. the arena's or a router's `tcp/HOST:7447`.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// A zenoh configuration file (JSON5) to start from; multicast scouting stays off.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// ROS domain id.
    #[arg(long, default_value_t = 0)]
    pub domain_id: u32,
    #[command(flatten)]
    pub driver: DriverArgs,
}

/// The drones' driver settings that `cmd_vel` fractions refer to.
#[derive(Args, Debug, Clone)]
pub struct DriverArgs {
    /// The drones' maximum tilt setting (degrees) that `cmd_vel` fractions refer to.
    #[arg(long, default_value_t = 12.0)]
    pub max_tilt_deg: f64,
    /// The drones' maximum vertical speed setting (m/s).
    #[arg(long, default_value_t = 1.0)]
    pub max_vertical_speed: f64,
}

impl DriverArgs {
    fn settings(&self) -> DriverSettings {
        DriverSettings {
            max_tilt_rad: self.max_tilt_deg.to_radians(),
            max_vertical_speed_mps: self.max_vertical_speed,
        }
    }
}

impl NetArgs {
    fn endpoints(&self) -> Endpoints {
        Endpoints {
            listen: self.listen.clone(),
            connect: self.connect.clone(),
            config_file: self.zenoh_config.clone(),
            domain_id: self.domain_id,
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
    /// Robots for `random-goals`.
    #[arg(long)]
    pub robots: Option<usize>,
    /// Obstacles for `random-goals`.
    #[arg(long)]
    pub obstacles: Option<usize>,
    /// Motion-capture position noise (m, std per axis), replacing the scenario's `[sensing]`.
    #[arg(long, value_name = "M")]
    pub position_noise: Option<f64>,
    #[command(flatten)]
    pub set: crate::set::SetArgs,
}

impl InstanceArgs {
    fn scenario(&self) -> Result<swarmcast_core::scenario::Scenario> {
        let size = swarmcast_eval::Size {
            robots: self.robots,
            obstacles: self.obstacles,
            world_m: None,
        };
        let source = ScenarioSource::resolve(&self.scenario, size)?.with_overrides(&Overrides {
            sensing: self.position_noise.map(|std| SensingSpec {
                position_std_m: std,
                ..SensingSpec::default()
            }),
            settings: self.set.assignments()?,
            ..Overrides::default()
        });
        source.check()?;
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
    #[arg(long, default_value_t = 2.0)]
    pub command_timeout: f64,
    /// Seconds to wait for the robots to report ready before step 0.
    #[arg(long, default_value_t = 30.0)]
    pub startup_timeout: f64,
    /// Motion-capture latency in steps.
    #[arg(long, default_value_t = 0)]
    pub mocap_delay_steps: usize,
    /// Seconds a plain `cmd_vel` (from any ROS 2 node: teleop, another planner) is flown after
    /// it arrives, for a robot that sends no stamped commands.
    #[arg(long, default_value_t = swarmcast_runtime::arena::DEFAULT_COMMAND_HOLD_S)]
    pub command_hold: f64,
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
    #[arg(long, required_unless_present = "index", conflicts_with = "index")]
    pub name: Option<String>,
    /// The robot's index in the scenario (the same as `--name robot_<INDEX>`).
    #[arg(long)]
    pub index: Option<usize>,
    /// Planner: rnn, cvm, bvc or go-to-goal.
    #[arg(long, default_value = "rnn")]
    pub planner: String,
    /// Model of the rnn planner: a shipped name or a folder (default: the shipped
    /// interaction-conditioned, told that it sees Kalman estimates of motion capture).
    #[arg(long)]
    pub model: Option<String>,
    /// Snap times to the Δt grid (use with `arena --lockstep`).
    #[arg(long)]
    pub lockstep: bool,
    /// Exit after this many seconds without /clock once flying.
    #[arg(long, default_value_t = swarmcast_runtime::robot::ROBOT_IDLE_TIMEOUT_S)]
    pub idle_timeout: f64,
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
    pub planner: String,
    /// Model of the rnn planner (default: as `robot`).
    #[arg(long)]
    pub model: Option<String>,
    /// Deterministic lockstep instead of real time.
    #[arg(long)]
    pub lockstep: bool,
    /// Kill robot I after S seconds (a fault): `I@S`.
    #[arg(long, value_name = "I@S")]
    pub kill: Option<String>,
    /// Restart the killed robot after this many seconds.
    #[arg(long, value_name = "S")]
    pub restart_after: Option<f64>,
    /// Give up (and stop every process) after this many seconds.
    #[arg(long, default_value_t = 600.0)]
    pub timeout: f64,
    #[command(flatten)]
    pub driver: DriverArgs,
    /// A zenoh router that the arena and every robot connect to, e.g. `rmw_zenohd`'s
    /// `tcp/127.0.0.1:7447` (default: the robots connect to the arena).
    #[arg(long, value_name = "ENDPOINT")]
    pub router: Vec<String>,
    /// A zenoh configuration file (JSON5) every process starts from; multicast scouting stays off.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Record every topic as a rosbag2 bag (MCAP) in this new folder.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// `swarmcast child` (hidden): one process of a `launch`, its options read from the file the
/// launch wrote.
#[derive(Args, Debug)]
pub struct ChildArgs {
    /// The options file the launch wrote.
    #[arg(long, value_name = "FILE")]
    pub options: PathBuf,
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

pub fn export(a: ExportArgs) -> Result<()> {
    let summary = swarmcast_runtime::export::export_episode(
        &a.episode,
        &a.rosbag2,
        a.start_time_ns,
        &a.driver.settings(),
    )?;
    println!(
        "wrote a rosbag2 bag of {} messages on {} topics to {}",
        summary.messages,
        summary.topics,
        a.rosbag2.display()
    );
    Ok(())
}

/// `run --record DIR`: the episode just written, as a bag whose first frame is `started_ns`.
pub fn record_episode(
    episode: &std::path::Path,
    dir: &std::path::Path,
    started_ns: u64,
) -> Result<()> {
    let summary = swarmcast_runtime::export::export_episode(
        episode,
        dir,
        Some(started_ns),
        &DriverSettings::default(),
    )?;
    println!(
        "recorded {} messages on {} topics as a rosbag2 bag in {}",
        summary.messages,
        summary.topics,
        dir.display()
    );
    Ok(())
}

fn arena_options(a: &ArenaArgs) -> Result<ArenaOptions> {
    let mut options = ArenaOptions::new(a.instance.scenario()?, a.net.endpoints());
    options.instance = a.instance.instance;
    options.seed = a.instance.seed;
    options.lockstep = a.lockstep;
    options.command_timeout_s = a.command_timeout;
    options.startup_timeout_s = a.startup_timeout;
    options.mocap_delay_steps = a.mocap_delay_steps;
    options.command_hold_s = a.command_hold;
    options.record = a.record.clone();
    options.driver = a.net.driver.settings();
    options.planner_label = a.planner_label.clone();
    Ok(options)
}

pub fn arena(a: ArenaArgs) -> Result<()> {
    fly_arena(arena_options(&a)?, &a.out)
}

/// Runs the arena, writes its outputs into `out` and prints its report.
fn fly_arena(options: ArenaOptions, out: &std::path::Path) -> Result<()> {
    let run = swarmcast_runtime::run_arena(options)?;
    write_episode_outputs(out, &run.episode, false)?;
    write_json(&out.join("runtime.json"), &run.runtime)?;
    print!("{}{}", episode_table(&run.episode.metrics), run.runtime);
    println!(
        "wrote {}/{{episode.npz, metrics.json, trajectories.png, runtime.json}}",
        out.display()
    );
    Ok(())
}

/// The planner and model of a robot process: the model's default is the shipped one (every robot
/// process tells it that it sees Kalman estimates of motion capture, `swarmcast_runtime`).
fn planner_and_model(planner: &str, model: Option<&str>) -> Result<(PlannerKind, ModelSource)> {
    let kind = planner
        .parse()
        .map_err(|e: swarmcast_planners::UnknownPlanner| invalid("planner", e.to_string()))?;
    let model = match model {
        None => ModelSource::default(),
        Some(text) => ModelSource::parse(text).map_err(|e| invalid("model", e.to_string()))?,
    };
    Ok((kind, model))
}

fn invalid(field: &str, reason: String) -> RuntimeError {
    RuntimeError::Invalid {
        field: field.into(),
        reason,
    }
}

pub fn robot(a: RobotArgs) -> Result<()> {
    let (planner, model) = planner_and_model(&a.planner, a.model.as_deref())?;
    let index = match (&a.name, a.index) {
        (_, Some(i)) => i,
        (Some(name), None) => swarmcast_runtime::topics::robot_index(name)
            .ok_or_else(|| invalid("index", format!("expected robot_<INDEX>, got `{name}`")))?,
        (None, None) => unreachable!("clap requires one"),
    };
    let scenario = a.instance.scenario()?;
    let mut options = RobotOptions::new(index, scenario, planner, model, a.net.endpoints());
    options.lockstep = a.lockstep;
    options.idle_timeout_s = a.idle_timeout;
    options.driver = a.net.driver.settings();
    options.publish_plans = !a.no_plans;
    fly_robot(options)
}

/// Runs a robot process and prints its report.
fn fly_robot(options: RobotOptions) -> Result<()> {
    eprintln!("{}", swarmcast_runtime::run_robot(options)?);
    Ok(())
}

/// `swarmcast child`: the process a launch started.
pub fn child(a: ChildArgs) -> Result<()> {
    match swarmcast_runtime::ChildOptions::read(&a.options)? {
        swarmcast_runtime::ChildOptions::Arena(options) => {
            let out = a
                .out
                .ok_or_else(|| invalid("out", "the arena needs an output folder".into()))?;
            fly_arena(options, &out)
        }
        swarmcast_runtime::ChildOptions::Robot(options) => fly_robot(options),
    }
}

/// `force`: the global `--force`, passed on to the arena, which claims the output folder.
pub fn launch(a: LaunchArgs, force: bool) -> Result<()> {
    let scenario = a.instance.scenario()?;
    let (planner, model) = planner_and_model(&a.planner, a.model.as_deref())?;
    let endpoints = Endpoints {
        config_file: a.zenoh_config.clone(),
        ..Endpoints::default()
    };
    let mut arena = ArenaOptions::new(scenario.clone(), endpoints.clone());
    arena.instance = a.instance.instance;
    arena.seed = a.instance.seed;
    arena.lockstep = a.lockstep;
    arena.driver = a.driver.settings();
    arena.planner_label = a.planner.clone();
    arena.record = a.record.clone();
    let mut robot = RobotOptions::new(0, scenario, planner, model, endpoints);
    robot.lockstep = a.lockstep;
    robot.driver = a.driver.settings();
    let kill = a.kill.as_deref().map(parse_kill).transpose()?;
    let options = LaunchOptions {
        arena,
        robot,
        kill,
        restart_after_s: a.restart_after,
        timeout_s: a.timeout,
        router: a.router,
    };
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
    if code != 0 {
        anyhow::bail!("the arena exited with status {code}");
    }
    Ok(())
}

/// `--kill I@S`: robot I after S seconds.
fn parse_kill(text: &str) -> Result<(usize, f64), RuntimeError> {
    text.split_once('@')
        .and_then(|(i, s)| Some((i.parse().ok()?, s.parse().ok()?)))
        .ok_or_else(|| invalid("kill", format!("expected ROBOT@SECONDS, got `{text}`")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmcast_lstm::ShippedModel;

    #[test]
    fn a_robot_process_flies_the_default_unless_told_and_refuses_unknown_models() {
        assert_eq!(
            planner_and_model("rnn", None).unwrap().1,
            ModelSource::default()
        );
        assert_eq!(
            planner_and_model("rnn", Some("interaction")).unwrap().1,
            ModelSource::Shipped(ShippedModel::Interaction)
        );
        let err = planner_and_model("rnn", Some("interacton"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("model") && err.contains("interaction-conditioned"),
            "{err}"
        );
    }
}
