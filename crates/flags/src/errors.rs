//! Errors in the command line's words: the libraries name the fields of their options
//! (`max_epochs`, `world_m`); this layer alone speaks of flags, and decides the exit code.

/// An error in a chain, as `anyhow` and the libraries hand it over.
pub type Cause = dyn std::error::Error + 'static;

/// What a program knows of its libraries' errors beyond those of `swarmcast-eval`, which every
/// program knows: the option errors and the bad inputs of its own libraries.
#[derive(Clone, Copy)]
pub struct Errors {
    /// The option field and reason of one of its libraries' option errors.
    pub option_field: fn(&Cause) -> Option<(String, String)>,
    /// Whether one of its libraries' errors is bad input (exit code 2).
    pub is_bad_input: fn(&Cause) -> bool,
}

impl Errors {
    /// A program whose libraries' errors are all `swarmcast-eval`'s.
    pub const EVAL_ONLY: Errors = Errors {
        option_field: |_| None,
        is_bad_input: |_| false,
    };
}

/// The one-line message for `err`: its chain joined by ": " (as `{:#}` prints it), with an
/// option field the library names replaced by the flag of the subcommand `command` of the
/// program `cli` that sets it.
pub fn message(
    err: &anyhow::Error,
    cli: &clap::Command,
    command: Option<&str>,
    errors: Errors,
) -> String {
    let command = command.and_then(|c| cli.find_subcommand(c));
    let mut parts = Vec::new();
    for cause in err.chain() {
        let option =
            (errors.option_field)(cause).or_else(|| swarmcast_eval::error::option_field(cause));
        if let Some((field, reason)) = option {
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

/// `reason` with each other option it names in backticks (`` `init_from` ``) named by its flag;
/// a list of the field names a settings type has (an unknown field's) stays as it is.
fn flags_in(command: Option<&clap::Command>, reason: &str) -> String {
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
fn flag(command: Option<&clap::Command>, field: &str) -> String {
    let name = command.map(|c| c.get_name());
    // A flag already, or `merge`'s positional shard folders (`shards[2]`).
    if field.starts_with("--") || (name == Some("merge") && field.starts_with("shards")) {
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
        "weights" if name == Some("average") => Some("weight"),
        _ => None,
    };
    let last = field.rsplit('.').next().unwrap_or(field);
    let ids = [odd.unwrap_or(field), last, &field.replace('.', "_")];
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
pub fn exit_code(err: &anyhow::Error, errors: Errors) -> u8 {
    match err
        .chain()
        .any(|e| swarmcast_eval::error::is_bad_input(e) || (errors.is_bad_input)(e))
    {
        true => 2,
        false => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::{flag, flags_in, message, Errors};
    use clap::{Arg, ArgAction, Command};

    /// A program with one subcommand whose flags are named as the fields they set.
    fn program() -> Command {
        let train = Command::new("train")
            .arg(Arg::new("max_epochs").long("epochs"))
            .arg(Arg::new("init_from").long("init-from"))
            .arg(Arg::new("command_delay_steps").long("command-delay"))
            .arg(Arg::new("settings").long("set").action(ArgAction::Append));
        Command::new("p")
            .subcommand(train)
            .subcommand(Command::new("plain"))
    }

    #[test]
    fn a_source_printed_in_its_error_is_not_printed_twice() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such folder");
        let err = anyhow::Error::new(swarmcast_io::OutputError::Io {
            file: "/x/d.npz".into(),
            source: io,
        });
        let text = message(&err, &program(), Some("train"), Errors::EVAL_ONLY);
        assert_eq!(text, "/x/d.npz: no such folder");
    }

    #[test]
    fn fields_become_the_flags_that_set_them() {
        let cli = program();
        let train = cli.find_subcommand("train");
        let plain = cli.find_subcommand("plain");
        assert_eq!(flag(train, "max_epochs"), "--epochs");
        assert_eq!(flag(train, "goal_height_m"), "--set goal_height_m");
        // A command without the flag nor `--set`: the field as a flag.
        assert_eq!(flag(plain, "idle_timeout_s"), "--idle-timeout-s");
        assert_eq!(flag(plain, "settings[sensing.x]"), "--set sensing.x");
        assert_eq!(
            flag(train, "overrides.plant.command_delay_steps"),
            "--command-delay"
        );
        assert_eq!(flag(None, "--out"), "--out");
        assert_eq!(
            flags_in(train, "give `init_from`, not `interaction`"),
            "give --init-from, not `interaction`"
        );
        let unknown = "unknown field `x`, expected one of `seed`, `duration_s`";
        assert_eq!(flags_in(train, unknown), unknown);
    }
}
