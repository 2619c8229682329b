//! `swarmcast-ros`: the robot bus of swarmcast — the flying space, each robot's planner and a
//! whole team as processes that speak ROS 2 over zenoh, and episodes as rosbag2 bags
//! (argument parsing and printing over `swarmcast-runtime`). `swarmcast arena …` runs it too.

mod commands;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use swarmcast_flags::folder::{write_into, OutputFolder};
use swarmcast_flags::Errors;
use swarmcast_io::run_folder::Reuse;

/// Quadrotors on a ROS 2 bus over zenoh: the flying space, robot planners, launches, bags.
#[derive(Parser, Debug)]
#[command(name = "swarmcast-ros", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
    /// Write into an output folder that holds files no swarmcast run wrote (they are left alone).
    #[arg(long, global = true)]
    pub force: bool,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// The flying space as a process: plant, obstacles, motion capture over zenoh → DIR/{metrics.json, episode.npz, runtime.json}.
    Arena(commands::ArenaArgs),
    /// One robot's planner as a process: motion capture in, Bebop commands out (zenoh, ROS 2 messages).
    Robot(commands::RobotArgs),
    /// The arena and one process per robot on loopback → DIR/{metrics.json, episode.npz, runtime.json}.
    Launch(commands::LaunchArgs),
    /// An episode.npz as a rosbag2 bag (MCAP, ROS 2 Jazzy) → DIR/{metadata.yaml, DIR_0.mcap}.
    Export(commands::ExportArgs),
    /// One process of a `launch` (the arena or a robot), its options from the file it wrote.
    #[command(hide = true)]
    Child(commands::ChildArgs),
}

fn main() -> ExitCode {
    let errors = Errors {
        option_field: swarmcast_runtime::option_field,
        is_bad_input: swarmcast_runtime::is_bad_input,
    };
    swarmcast_flags::main("swarmcast-ros", errors, dispatch)
}

/// Runs a parsed command line; the arena (alone or a launch's) claims its output folder first.
fn dispatch(cli: Cli, matches: &clap::ArgMatches) -> anyhow::Result<()> {
    let out = matches
        .subcommand()
        .and_then(|(_, m)| m.try_get_one::<PathBuf>("out").ok()?);
    let claims = matches!(cli.command, Command::Arena(_) | Command::Child(_));
    let (Some(dir), true) = (out.cloned(), claims) else {
        return execute(cli.command, cli.force);
    };
    let settings = std::env::args().skip(1).collect::<Vec<_>>().join(" ");
    let (dir, force) = (&dir, cli.force);
    let out = OutputFolder {
        dir,
        command: "arena",
        reuse: Reuse::Fresh,
        settings: &settings,
        force,
    };
    write_into(out, || execute(cli.command, force))
}

fn execute(command: Command, force: bool) -> anyhow::Result<()> {
    match command {
        Command::Arena(a) => commands::arena(a),
        Command::Robot(a) => commands::robot(a),
        Command::Launch(a) => commands::launch(a, force),
        Command::Export(a) => commands::export(a),
        Command::Child(a) => commands::child(a),
    }
}

#[cfg(test)]
mod tests {
    /// `docs/guide/cli-ros.md`, the reference of every command and flag, is generated from the
    /// command line itself and checked here for drift.
    #[test]
    fn the_command_reference_is_current() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/guide/cli-ros.md");
        let generated = format!(
            "<!-- Generated from the command line by `SWARMCAST_UPDATE_DOCS=1 cargo test -p \
             swarmcast-ros the_command_reference_is_current`; do not edit by hand. -->\n\n{}",
            clap_markdown::help_markdown::<crate::Cli>()
        );
        if std::env::var_os("SWARMCAST_UPDATE_DOCS").is_some() {
            std::fs::write(&path, &generated).unwrap();
        }
        let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            on_disk == generated,
            "{} is out of date: run SWARMCAST_UPDATE_DOCS=1 cargo test --release -p swarmcast-ros \
             the_command_reference_is_current",
            path.display()
        );
    }
}
