//! The command-line layer that the `swarmcast` and `swarmcast-ros` binaries share: the flags
//! over a scenario, `--set KEY=VALUE` laid over a library's options, errors in the words of the
//! flags, and the program's entry (exit codes, a closed pipe, clap's own errors).
//!
//! The libraries name the fields of their options; only this layer and the binaries speak of
//! flags.
#![warn(missing_docs)]

pub mod errors;
pub mod folder;
pub mod scenario;
pub mod set;

use std::process::ExitCode;

pub use errors::Errors;
pub use scenario::{
    model_source, planner_settings, scenario_sources, shard, PlantArgs, ScenarioArgs,
};
pub use set::{options, SetArgs};

/// Parses the command line into `C`, runs `execute` on it and turns its error into one line on
/// stderr (`NAME: message`, with the option fields the libraries name as the flags that set
/// them) and the exit code: 0, 2 for bad input, 1 otherwise. A closed pipe (`| head`) is no
/// error; clap's help and usage errors print as clap prints them.
pub fn main<C: clap::Parser>(
    name: &str,
    errors: Errors,
    execute: impl FnOnce(C, &clap::ArgMatches) -> anyhow::Result<()>,
) -> ExitCode {
    // Die quietly on a closed pipe (`swarmcast scenarios | head`) like other Unix tools, instead
    // of panicking inside `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = C::command();
    let parsed = cli.clone().try_get_matches();
    let (parsed, matches) = match parsed.and_then(|m| Ok((C::from_arg_matches(&m)?, m))) {
        Ok(parsed) => parsed,
        // A value its parser refused is one line, as the libraries' errors are.
        Err(err) if err.kind() == clap::error::ErrorKind::ValueValidation => {
            let text = err.render().to_string();
            let line = text.lines().next().unwrap_or_default();
            eprintln!("{name}: {}", line.trim_start_matches("error: "));
            return ExitCode::from(2);
        }
        Err(err) => err.exit(),
    };
    let command = matches.subcommand_name().map(str::to_string);
    match execute(parsed, &matches) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            if let Some(io) = err.downcast_ref::<std::io::Error>() {
                if io.kind() == std::io::ErrorKind::BrokenPipe {
                    return ExitCode::SUCCESS;
                }
            }
            let text = errors::message(&err, &cli, command.as_deref(), errors);
            eprintln!("{name}: {text}");
            ExitCode::from(errors::exit_code(&err, errors))
        }
    }
}
