//! `swarmcast`: communication-free multi-robot motion planning — command-line front end over
//! the `swarmcast-eval` library (argument parsing, progress display and printing only).
//! The robot-bus commands are the `swarmcast-ros` binary's; `swarmcast arena …` runs it.

mod args;
mod bars;
mod commands;
#[cfg(feature = "learn")]
mod learn;
mod ros;

use std::process::ExitCode;

use swarmcast_flags::Errors;

fn main() -> ExitCode {
    // The first argument that is no flag (only `--force` comes before the subcommand); read
    // without `env::args`, which panics on an argument that is not UTF-8 (clap reports it).
    let command = std::env::args_os()
        .skip(1)
        .find(|a| !a.to_string_lossy().starts_with('-'))
        .and_then(|a| a.into_string().ok());
    if let Some(code) = command.as_deref().and_then(ros::forward) {
        return code;
    }
    if let Some(message) = command.as_deref().and_then(not_built_in) {
        eprintln!("swarmcast: {message}");
        return ExitCode::from(2);
    }
    swarmcast_flags::main("swarmcast", Errors::EVAL_ONLY, commands::dispatch)
}

/// The reason a command of the full build is missing from this one, with how to get it.
fn not_built_in(command: &str) -> Option<String> {
    match command {
        "train" | "average" | "select-average" if !cfg!(feature = "learn") => Some(format!(
            "`{command}` is not built into this binary (cargo feature `learn`); install every \
             command with `cargo install --path crates/cli --features full`"
        )),
        _ => None,
    }
}

/// `docs/guide/cli.md`, the reference of every command and flag, is generated from the command
/// line itself (with every feature, so that it lists every command) and checked here for drift.
#[cfg(all(test, feature = "learn"))]
mod reference {
    #[test]
    fn the_command_reference_is_current() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/guide/cli.md");
        let generated = format!(
            "<!-- Generated from the command line by `SWARMCAST_UPDATE_DOCS=1 cargo test -p swarmcast \
             --all-features the_command_reference_is_current`; do not edit by hand. -->\n\n\
             The robot-bus commands (`arena`, `robot`, `launch`, `export`) are the \
             `swarmcast-ros` binary's: [their reference](cli-ros.md).\n\n{}",
            clap_markdown::help_markdown::<crate::args::Cli>()
        );
        if std::env::var_os("SWARMCAST_UPDATE_DOCS").is_some() {
            std::fs::write(&path, &generated).unwrap();
        }
        let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            on_disk == generated,
            "{} is out of date: run SWARMCAST_UPDATE_DOCS=1 cargo test --release -p swarmcast \
             --all-features the_command_reference_is_current",
            path.display()
        );
    }
}
