//! `swarmcast`: communication-free multi-robot motion planning — command-line front end over
//! the `swarmcast-eval` library (argument parsing, progress display and printing only).

mod args;
mod bars;
mod commands;
#[cfg(feature = "learn")]
mod learn;
#[cfg(feature = "runtime")]
mod runtime;

use std::process::ExitCode;

use clap::Parser;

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
    let cli = args::Cli::parse();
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
            ExitCode::from(exit_code(&err))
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

/// Exit code of an error: 2 for bad input (an option, a scenario, a model, a data set), 1 otherwise.
fn exit_code(err: &anyhow::Error) -> u8 {
    use swarmcast_eval::EvalError;
    let bad_input = err.chain().any(|e| {
        e.downcast_ref::<EvalError>()
            .is_some_and(EvalError::is_bad_input)
            || e.downcast_ref::<swarmcast_core::scenario::ScenarioError>()
                .is_some()
            || e.downcast_ref::<swarmcast_io::dataset::DatasetError>()
                .is_some()
            || e.downcast_ref::<swarmcast_lstm::ModelError>().is_some()
            || learn_bad_input(e)
            || runtime_bad_input(e)
    });
    if bad_input {
        2
    } else {
        1
    }
}

#[cfg(feature = "learn")]
fn learn_bad_input(e: &(dyn std::error::Error + 'static)) -> bool {
    matches!(
        e.downcast_ref::<swarmcast_learn::LearnError>(),
        Some(swarmcast_learn::LearnError::Dataset(_) | swarmcast_learn::LearnError::Data(_))
    )
}

#[cfg(not(feature = "learn"))]
fn learn_bad_input(_: &(dyn std::error::Error + 'static)) -> bool {
    false
}

#[cfg(feature = "runtime")]
fn runtime_bad_input(e: &(dyn std::error::Error + 'static)) -> bool {
    use swarmcast_runtime::export::ExportError;
    matches!(
        e.downcast_ref::<swarmcast_runtime::RuntimeError>(),
        Some(swarmcast_runtime::RuntimeError::Invalid { .. })
    ) || matches!(
        e.downcast_ref::<ExportError>(),
        Some(
            ExportError::Episode { .. }
                | ExportError::Bag(swarmcast_runtime::bag::BagError::Io { .. })
        )
    ) || matches!(
        e.downcast_ref::<swarmcast_runtime::bag::BagError>(),
        Some(swarmcast_runtime::bag::BagError::Io { .. })
    )
}

#[cfg(not(feature = "runtime"))]
fn runtime_bad_input(_: &(dyn std::error::Error + 'static)) -> bool {
    false
}
