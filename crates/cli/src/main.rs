//! `swarmcast`: communication-free multi-robot motion planning — command-line front end over
//! the `swarmcast-eval` library (argument parsing, progress display and printing only).

mod args;
mod bars;
mod commands;
mod errors;
#[cfg(feature = "learn")]
mod learn;
#[cfg(feature = "runtime")]
mod runtime;
mod scenario_flags;
mod set;

use std::process::ExitCode;

use clap::FromArgMatches;

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`swarmcast scenarios | head`) like other Unix tools, instead of
    // panicking inside `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    if let Some(message) = std::env::args().nth(1).as_deref().and_then(not_built_in) {
        eprintln!("swarmcast: {message}");
        return ExitCode::from(2);
    }
    let parsed = <args::Cli as clap::CommandFactory>::command().try_get_matches();
    let (cli, matches) = match parsed.and_then(|m| Ok((args::Cli::from_arg_matches(&m)?, m))) {
        Ok(parsed) => parsed,
        // A value its parser refused is one line, as the libraries' errors are.
        Err(err) if err.kind() == clap::error::ErrorKind::ValueValidation => {
            let text = err.render().to_string();
            let line = text.lines().next().unwrap_or_default();
            eprintln!("swarmcast: {}", line.trim_start_matches("error: "));
            return ExitCode::from(2);
        }
        Err(err) => err.exit(),
    };
    let command = matches.subcommand_name().map(str::to_string);
    match commands::dispatch(cli, &matches) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // A closed pipe (e.g. `| head`) is not an error.
            if let Some(io) = err.downcast_ref::<std::io::Error>() {
                if io.kind() == std::io::ErrorKind::BrokenPipe {
                    return ExitCode::SUCCESS;
                }
            }
            eprintln!("swarmcast: {}", errors::message(&err, command.as_deref()));
            ExitCode::from(errors::exit_code(&err))
        }
    }
}

/// The reason a command of the full build is missing from this one, with how to get it.
fn not_built_in(command: &str) -> Option<String> {
    let feature = match command {
        "train" | "average" | "select-average" if !cfg!(feature = "learn") => "learn",
        "arena" | "robot" | "launch" | "export" if !cfg!(feature = "runtime") => "runtime",
        _ => return None,
    };
    Some(format!(
        "`{command}` is not built into this binary (cargo feature `{feature}`); \
         install every command with `cargo install --path crates/cli --features full`"
    ))
}

/// `docs/guide/cli.md`, the reference of every command and flag, is generated from the command
/// line itself (with every feature, so that it lists every command) and checked here for drift.
#[cfg(all(test, feature = "learn", feature = "runtime", feature = "tls"))]
mod reference {
    #[test]
    fn the_command_reference_is_current() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/guide/cli.md");
        let generated = format!(
            "<!-- Generated from the command line by `SWARMCAST_UPDATE_DOCS=1 cargo test -p swarmcast \
             --all-features the_command_reference_is_current`; do not edit by hand. -->\n\n{}",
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
