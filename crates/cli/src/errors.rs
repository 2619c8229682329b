//! Errors in the command line's words: the libraries name the fields of their options
//! (`max_epochs`, `world_m`); this layer alone speaks of flags, and decides the exit code.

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
    #[cfg(feature = "runtime")]
    if let Some(field) = swarmcast_runtime::option_field(cause) {
        return Some(field);
    }
    swarmcast_eval::error::option_field(cause)
}

/// `reason` with each other option it names in backticks (`` `init_from` ``) named by its flag;
/// a list of the field names a settings type has (an unknown field's) stays as it is.
fn flags_in(command: Option<&str>, reason: &str) -> String {
    if reason.contains("expected one of") {
        return reason.to_string();
    }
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

/// The flag that sets the library's option `field` in `command`. Flags are named as the fields
/// they set (`#[arg(long = "epochs")] max_epochs`), so the flag is the command's argument whose
/// id is the field, its last part or the field with its dots as underscores
/// (`overrides.plant.command_delay_steps` → `--command-delay`); else `--set FIELD` where the
/// command has `--set`. A name that is already a flag stays as it is.
fn flag(command: Option<&str>, field: &str) -> String {
    // A flag already, or `merge`'s positional shard folders (`shards[2]`).
    if field.starts_with("--") || (command == Some("merge") && field.starts_with("shards")) {
        return field.to_string();
    }
    let key = field
        .strip_prefix("settings[")
        .and_then(|k| k.strip_suffix(']'));
    let overridden = field.starts_with("overrides.");
    let field = key.unwrap_or(field.strip_prefix("overrides.").unwrap_or(field));
    // Fields whose flag takes another unit or form.
    let odd = match field {
        "driver.max_tilt_rad" => Some("max_tilt_deg"),
        "scenario.vehicle" => Some("scenario"),
        "sensing.position_std_m" if overridden => Some("sensing"),
        "weights" if command == Some("average") => Some("weight"),
        _ => None,
    };
    let last = field.rsplit('.').next().unwrap_or(field);
    let ids = [odd.unwrap_or(field), last, &field.replace('.', "_")];
    let cli = <crate::args::Cli as clap::CommandFactory>::command();
    let command = command.and_then(|c| cli.find_subcommand(c));
    let long = |id: &str| {
        let arg = command?.get_arguments().find(|a| a.get_id() == id)?;
        arg.get_long().map(|long| format!("--{long}"))
    };
    if let Some(flag) = ids.iter().find_map(|id| long(id)) {
        return flag;
    }
    let has_set = command.is_some_and(|c| c.get_arguments().any(|a| a.get_id() == "settings"));
    match key.is_some() || has_set {
        true => format!("--set {field}"),
        false => format!("--{}", last.replace('_', "-")),
    }
}

/// Exit code of an error: 2 for bad input (an option, a scenario, a model, a data set), 1 otherwise.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    #[cfg(feature = "runtime")]
    let runtime = swarmcast_runtime::is_bad_input;
    #[cfg(not(feature = "runtime"))]
    let runtime = |_: &(dyn std::error::Error + 'static)| false;
    match err
        .chain()
        .any(|e| swarmcast_eval::error::is_bad_input(e) || runtime(e))
    {
        true => 2,
        false => 1,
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
        assert_eq!(flag(Some("select-average"), "weights"), "--set weights");
        assert_eq!(flag(Some("train"), "settings[kind]"), "--model");
        assert_eq!(
            flag(Some("train"), "input_noise.fraction"),
            "--input-noise-fraction"
        );
        assert_eq!(
            flag(Some("run"), "overrides.plant.command_delay_steps"),
            "--command-delay"
        );
        assert_eq!(flag(Some("robot"), "driver.max_tilt_rad"), "--max-tilt-deg");
        assert_eq!(
            flag(Some("robot"), "driver.max_vertical_speed_mps"),
            "--max-vertical-speed"
        );
        assert_eq!(flag(None, "--out"), "--out");
        assert_eq!(
            super::flags_in(Some("train"), "give `init_from`, not `interaction`"),
            "give --init-from, not `interaction`"
        );
        let unknown = "unknown field `x`, expected one of `seed`, `duration_s`";
        assert_eq!(super::flags_in(Some("bench"), unknown), unknown);
    }
}
