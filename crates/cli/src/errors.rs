//! Errors in the command line's words: the libraries name the fields of their options
//! (`max_epochs`, `world_m`); this layer alone speaks of flags, and decides the exit code.

use swarmcast_core::OptionError;

/// The one-line message for `err`: its chain joined by ": " (as `{:#}` prints it), with an
/// option field the library names replaced by the flag of `command` that sets it.
pub fn message(err: &anyhow::Error, command: Option<&str>) -> String {
    let mut parts = Vec::new();
    for cause in err.chain() {
        if let Some((field, reason)) = option_of(cause) {
            parts.push(format!(
                "{}: {}",
                flag(command, &field),
                flags_in(command, &reason)
            ));
            break;
        }
        if let Some(swarmcast_io::run_folder::RunFolderError::Foreign { dir, examples }) =
            cause.downcast_ref()
        {
            parts.push(format!(
                "{dir}: holds files that no swarmcast run wrote ({examples}); choose a new or \
                 empty folder, or pass --force to write beside them"
            ));
            break;
        }
        // An error that prints its source in its own message is not printed twice.
        let text = cause.to_string();
        if !parts.last().is_some_and(|p: &String| p.ends_with(&text)) {
            parts.push(text);
        }
    }
    parts.join(": ")
}

/// The option field and reason of an option error, wherever a library wraps it.
fn option_of(cause: &(dyn std::error::Error + 'static)) -> Option<(String, String)> {
    let option = |o: &OptionError| Some((o.option.clone(), o.reason.clone()));
    if let Some(o) = cause.downcast_ref::<OptionError>() {
        return option(o);
    }
    if let Some(s) = cause.downcast_ref::<swarmcast_core::settings::SettingError>() {
        return Some((format!("settings[{}]", s.key), s.reason.clone()));
    }
    match cause.downcast_ref::<swarmcast_eval::EvalError>() {
        Some(swarmcast_eval::EvalError::BadOption(o)) => return option(o),
        #[cfg(feature = "learn")]
        Some(swarmcast_eval::EvalError::Learn(swarmcast_learn::LearnError::Option(o))) => {
            return option(o)
        }
        _ => {}
    }
    #[cfg(feature = "learn")]
    if let Some(swarmcast_learn::LearnError::Option(o)) = cause.downcast_ref() {
        return option(o);
    }
    #[cfg(feature = "runtime")]
    if let Some(swarmcast_runtime::RuntimeError::Invalid { field, reason }) = cause.downcast_ref() {
        return Some((field.clone(), reason.clone()));
    }
    None
}

/// `reason` with each other option it names in backticks (`` `init_from` ``) named by its flag.
fn flags_in(command: Option<&str>, reason: &str) -> String {
    // Splitting at backticks, the odd pieces are the quoted ones.
    let mut out = String::new();
    for (i, piece) in reason.split('`').enumerate() {
        match i % 2 {
            1 if is_option_name(piece) => out.push_str(&flag(command, piece)),
            1 => out.push_str(&format!("`{piece}`")),
            _ => out.push_str(piece),
        }
    }
    out
}

/// Whether a quoted word is an option's field name: snake case with an underscore, or one of
/// the one-word options that a reason names.
fn is_option_name(word: &str) -> bool {
    let snake = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '.');
    snake && (word.contains('_') || ["kill", "force"].contains(&word))
}

/// The flag that sets the library's option `field` in `command`: the field in kebab case
/// without its unit suffix (`goal_height_m` → `--goal-height`) where the command has that flag,
/// else `--set FIELD` where it has `--set`, except where the flag's name differs. A name that is
/// already a flag stays as it is.
fn flag(command: Option<&str>, field: &str) -> String {
    // A flag already, or `merge`'s positional shard folders (`shards[2]`).
    if field.starts_with("--") || (command == Some("merge") && field.starts_with("shards")) {
        return field.to_string();
    }
    if let Some(key) = field
        .strip_prefix("settings[")
        .and_then(|k| k.strip_suffix(']'))
    {
        return format!("--set {key}");
    }
    let renamed = match (command, field) {
        (_, "world_m") => "--world-size",
        (_, "max_epochs") => "--epochs",
        (_, "learning_rate") => "--lr",
        (_, "plan_stride") => "--log-plans",
        (_, "overrides.solver_fault_probability") => "--inject-solver-faults",
        (_, "overrides.plant.velocity_noise_std_mps" | "plant.velocity_noise_std_mps") => {
            "--velocity-noise"
        }
        (_, "overrides.plant.command_delay_steps" | "plant.command_delay_steps") => {
            "--command-delay"
        }
        (_, "overrides.sensing.position_std_m") => "--position-noise",
        (_, "input_noise.levels_m") => "--input-noise",
        (_, "input_noise.accel_psd") => "--input-noise-psd",
        (_, "data") => "--data/--valid",
        (_, "density_per_m2") => "--density",
        (_, "index") => "--name",
        (_, "driver.max_tilt_rad") => "--max-tilt-deg",
        (_, "scenario.vehicle") => "--scenario",
        (_, "config_file") => "--zenoh-config",
        (_, "options_file") => "--options",
        (Some("average"), "weights") => "--weight",
        (Some("average"), "models") => "--model",
        _ => "",
    };
    if !renamed.is_empty() {
        return renamed.to_string();
    }
    let name = field.rsplit('.').next().unwrap_or(field);
    let name = ["_mps", "_s", "_m"]
        .iter()
        .find_map(|unit| name.strip_suffix(unit))
        .unwrap_or(name)
        .replace('_', "-");
    match command {
        Some(c) if !has_flag(c, &name) && has_flag(c, "set") => format!("--set {field}"),
        _ => format!("--{name}"),
    }
}

/// Whether `command` takes the flag `--long`.
fn has_flag(command: &str, long: &str) -> bool {
    let cli = <crate::args::Cli as clap::CommandFactory>::command();
    cli.find_subcommand(command)
        .is_some_and(|c| c.get_arguments().any(|a| a.get_long() == Some(long)))
}

/// Exit code of an error: 2 for bad input (an option, a scenario, a model, a data set), 1 otherwise.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    #[cfg(feature = "runtime")]
    let runtime = swarmcast_runtime::is_bad_input;
    #[cfg(not(feature = "runtime"))]
    let runtime = |_: &(dyn std::error::Error + 'static)| false;
    let bad_input = err
        .chain()
        .any(|e| swarmcast_eval::error::is_bad_input(e) || runtime(e));
    if bad_input {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::flag;

    #[test]
    fn a_source_printed_in_its_error_is_not_printed_twice() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such folder");
        let err = anyhow::Error::new(swarmcast_io::OutputError::Io {
            file: "/x/d.npz".into(),
            source: io,
        });
        assert_eq!(
            super::message(&err, Some("generate")),
            "/x/d.npz: no such folder"
        );
    }

    #[test]
    fn fields_become_the_flags_that_set_them() {
        assert_eq!(flag(Some("run"), "goal_height_m"), "--set goal_height_m");
        assert_eq!(flag(Some("generate"), "robots"), "--robots");
        assert_eq!(
            flag(Some("run"), "settings[sensing.dropout_probability]"),
            "--set sensing.dropout_probability"
        );
        assert_eq!(flag(Some("robot"), "idle_timeout_s"), "--idle-timeout");
        assert_eq!(flag(Some("train"), "max_epochs"), "--epochs");
        assert_eq!(flag(Some("average"), "weights"), "--weight");
        assert_eq!(flag(Some("select-average"), "weights"), "--weights");
        assert_eq!(
            flag(None, "driver.max_vertical_speed_mps"),
            "--max-vertical-speed"
        );
        assert_eq!(flag(None, "--out"), "--out");
        assert_eq!(
            super::flags_in(Some("train"), "give `init_from`, not `interaction`"),
            "give --init-from, not `interaction`"
        );
    }
}
