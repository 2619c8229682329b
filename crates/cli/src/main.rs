//! `swarmcast`: communication-free multi-robot motion planning — command-line front end.

mod bench;
mod commands;
mod generate;
#[cfg(feature = "learn")]
mod model_selection;
mod predict_eval;
mod report;
mod reproduce;
mod select;

use std::process::ExitCode;

use clap::Parser;

use crate::commands::Cli;

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`swarmcast scenarios | head`) like other Unix tools, instead of
    // panicking inside `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    match commands::dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // A closed pipe (e.g. `| head`) is not an error.
            if let Some(io) = err.downcast_ref::<std::io::Error>() {
                if io.kind() == std::io::ErrorKind::BrokenPipe {
                    return ExitCode::SUCCESS;
                }
            }
            eprintln!("swarmcast: {err:#}");
            ExitCode::from(commands::exit_code(&err))
        }
    }
}
