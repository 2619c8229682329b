//! The robot-bus commands, which the `swarmcast-ros` binary holds so that this one links no
//! zenoh: `swarmcast arena …` runs `swarmcast-ros arena …` (as `git` and `cargo` run their
//! external commands), and `run --record` has it export the episode just written.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use anyhow::{ensure, Context, Result};

/// The subcommands of `swarmcast-ros`.
const ROS_COMMANDS: [&str; 4] = ["arena", "robot", "launch", "export"];

/// The `swarmcast-ros` binary: the one beside this one, else the one on `PATH`.
fn ros_binary() -> PathBuf {
    let name = format!("swarmcast-ros{}", std::env::consts::EXE_SUFFIX);
    let beside = std::env::current_exe().map(|exe| exe.with_file_name(&name));
    match beside {
        Ok(path) if path.is_file() => path,
        _ => PathBuf::from(name),
    }
}

/// How to get `swarmcast-ros` where it is missing.
fn missing(command: &str) -> String {
    format!(
        "`{command}` is a command of the `swarmcast-ros` binary, which is neither beside this \
         one nor on PATH; install it with `cargo install --path crates/ros`"
    )
}

/// Runs `swarmcast-ros` with this command line if `command` is one of its commands, and gives
/// its exit code; `None` for every other command.
pub fn forward(command: &str) -> Option<ExitCode> {
    if !ROS_COMMANDS.contains(&command) {
        return None;
    }
    let args: Vec<OsString> = std::env::args_os().skip(1).collect();
    let mut child = Command::new(ros_binary());
    child.args(&args);
    #[cfg(unix)]
    let error = {
        // The same process goes on as `swarmcast-ros`: a signal to it (a `launch` stopped with
        // Ctrl-C or killed by a test) reaches the process that holds the robots.
        use std::os::unix::process::CommandExt;
        child.exec()
    };
    #[cfg(not(unix))]
    let error = match child.status() {
        Ok(status) => return Some(ExitCode::from(status.code().unwrap_or(1) as u8)),
        Err(error) => error,
    };
    match error.kind() {
        std::io::ErrorKind::NotFound => eprintln!("swarmcast: {}", missing(command)),
        _ => eprintln!("swarmcast: cannot run swarmcast-ros: {error}"),
    }
    Some(ExitCode::from(2))
}

/// The wall-clock time now, in nanoseconds since the Unix epoch (a bag's time base).
pub fn wall_clock_ns() -> u64 {
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
    now.map_or(0, |d| d.as_nanos() as u64)
}

/// `run --record DIR`: the episode just written, as a rosbag2 bag whose first frame is
/// `started_ns`, written by `swarmcast-ros export`.
pub fn record_episode(episode: &Path, dir: &Path, started_ns: u64) -> Result<()> {
    let status = Command::new(ros_binary())
        .arg("export")
        .arg("--episode")
        .arg(episode)
        .arg("--rosbag2")
        .arg(dir)
        .arg("--start-time-ns")
        .arg(started_ns.to_string())
        .status();
    let status = match status {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            anyhow::bail!("--record: {}", missing("export"))
        }
        other => other.context("--record: cannot run swarmcast-ros")?,
    };
    ensure!(
        status.success(),
        "--record: swarmcast-ros export failed ({status})"
    );
    Ok(())
}
