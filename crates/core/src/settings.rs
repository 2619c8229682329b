//! Setting one field of any serde settings type by its dotted path: `sensing.position_std_m =
//! 0.02`, `planner.mpc.horizon = 30`, `robots[2].goal_m = [1.0, 0.0, 1.2]`.
//!
//! The value is TOML (a bare word that is not TOML is read as a string), written into the
//! type's own serialized form and read back through its `Deserialize`, so the type's own rules
//! (field names, types, `deny_unknown_fields`) judge it: a setting is exactly as valid as the
//! same line in a file.
//!
//! ```
//! use swarmcast_core::scenario::Generator;
//! use swarmcast_core::settings::Assignment;
//!
//! let scenario = Generator::SymmetricSwap.generate(0, 0);
//! let noisy = Assignment::parse("sensing.position_std_m=0.02")
//!     .unwrap()
//!     .apply_to(&scenario)
//!     .unwrap();
//! assert_eq!(noisy.sensing.position_std_m, 0.02);
//! assert!(Assignment::parse("sensing.position_stdev_m=0.02").unwrap().apply_to(&scenario).is_err());
//! ```

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// One `key=value` setting: a dotted field path (`[i]` indexes a list) and a TOML value.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Assignment {
    /// Dotted path of the field, e.g. `planner.mpc.horizon` or `robots[0].goal_m`.
    pub key: String,
    /// The value as TOML text, e.g. `0.02`, `true`, `[1.0, 0.0, 1.2]`, `"fixed"` (or `fixed`).
    pub value: String,
}

/// Why a setting was refused; `key` is its field path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("setting `{key}`: {reason}")]
pub struct SettingError {
    /// The field path of the setting.
    pub key: String,
    /// What is wrong with it.
    pub reason: String,
}

impl Assignment {
    /// Parses `key=value` (spaces around either side are dropped).
    pub fn parse(text: &str) -> Result<Self, SettingError> {
        let Some((key, value)) = text.split_once('=') else {
            return Err(SettingError {
                key: text.trim().to_string(),
                reason: "expected KEY=VALUE, e.g. sensing.position_std_m=0.02".into(),
            });
        };
        let (key, value) = (key.trim(), value.trim());
        if key.is_empty() || value.is_empty() {
            return Err(SettingError {
                key: key.to_string(),
                reason: format!("expected KEY=VALUE with both parts, got `{text}`"),
            });
        }
        Ok(Self {
            key: key.to_string(),
            value: value.to_string(),
        })
    }

    /// `settings` with this field replaced, checked by `T`'s own deserialization.
    pub fn apply_to<T: Serialize + DeserializeOwned>(
        &self,
        settings: &T,
    ) -> Result<T, SettingError> {
        apply_all(settings, std::slice::from_ref(self))
    }
}

/// `settings` with every assignment applied in order, each read back through `T` so that an
/// error names the assignment that caused it.
pub fn apply_all<T: Serialize + DeserializeOwned>(
    settings: &T,
    assignments: &[Assignment],
) -> Result<T, SettingError> {
    let values: Vec<(String, toml::Value)> = assignments
        .iter()
        .map(|a| (a.key.clone(), value_of(&a.value)))
        .collect();
    apply_values(settings, &values)
}

/// `base` with every field that `fields` serializes written over it (a field that serializes
/// to nothing, such as an option left `None`, is skipped; a nested table is written field by
/// field), then `assignments`: how a command line's flags, each named as the option field it
/// sets, and its `--set`s become one options value, checked by `T`'s own deserialization.
///
/// ```
/// use swarmcast_core::settings::{overlay, Assignment};
///
/// #[derive(serde::Serialize, serde::Deserialize, Debug, PartialEq)]
/// struct Options { epochs: usize, rate: f64 }
/// #[derive(serde::Serialize)]
/// struct Flags { epochs: Option<usize>, rate: Option<f64> }
///
/// let base = Options { epochs: 50, rate: 1e-3 };
/// let flags = Flags { epochs: Some(3), rate: None };
/// let set = [Assignment::parse("rate=0.01").unwrap()];
/// assert_eq!(overlay(&base, &flags, &set).unwrap(), Options { epochs: 3, rate: 0.01 });
/// ```
pub fn overlay<T: Serialize + DeserializeOwned>(
    base: &T,
    fields: &impl Serialize,
    assignments: &[Assignment],
) -> Result<T, SettingError> {
    let tree = toml::Value::try_from(fields).map_err(|e| SettingError {
        key: String::new(),
        reason: format!("these fields have no TOML form: {e}"),
    })?;
    let mut values = Vec::new();
    leaves(&tree, "", &mut values);
    values.extend(
        assignments
            .iter()
            .map(|a| (a.key.clone(), value_of(&a.value))),
    );
    apply_values(base, &values)
}

/// Every non-table value of `tree` with its dotted path.
fn leaves(tree: &toml::Value, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    match tree.as_table() {
        Some(table) => {
            for (name, value) in table {
                let key = if prefix.is_empty() {
                    name.clone()
                } else {
                    format!("{prefix}.{name}")
                };
                leaves(value, &key, out);
            }
        }
        None => out.push((prefix.to_string(), tree.clone())),
    }
}

/// `settings` with each (path, value) written in order and read back through `T`.
fn apply_values<T: Serialize + DeserializeOwned>(
    settings: &T,
    values: &[(String, toml::Value)],
) -> Result<T, SettingError> {
    let mut tree = toml::Value::try_from(settings).map_err(|e| SettingError {
        key: String::new(),
        reason: format!("these settings have no TOML form: {e}"),
    })?;
    let mut result = None;
    for (key, value) in values {
        let refuse = |reason: String| SettingError {
            key: key.clone(),
            reason,
        };
        *slot(&mut tree, key).map_err(refuse)? = value.clone();
        let read: T = tree
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| refuse(e.message().trim().replace('\n', " ")))?;
        result = Some(read);
    }
    match result {
        Some(read) => Ok(read),
        None => tree.try_into().map_err(|e: toml::de::Error| SettingError {
            key: String::new(),
            reason: e.message().trim().to_string(),
        }),
    }
}

/// The TOML value of `text`: TOML if it parses as one, else the text as a string.
fn value_of(text: &str) -> toml::Value {
    #[derive(Deserialize)]
    struct One {
        v: toml::Value,
    }
    toml::from_str::<One>(&format!("v = {text}"))
        .map(|one| one.v)
        .unwrap_or_else(|_| toml::Value::String(text.to_string()))
}

/// The place `key` names in `tree`, created in its table when absent (an optional field left
/// out of the serialized form); a list index must exist.
fn slot<'a>(tree: &'a mut toml::Value, key: &str) -> Result<&'a mut toml::Value, String> {
    let mut here = tree;
    let parts: Vec<&str> = key.split('.').collect();
    for (depth, part) in parts.iter().enumerate() {
        let (name, indices) = split_indices(part)?;
        let last = depth + 1 == parts.len();
        let table = here
            .as_table_mut()
            .ok_or_else(|| format!("`{}` is not a table", parts[..depth].join(".")))?;
        let filler = if last && indices.is_empty() {
            toml::Value::Boolean(false)
        } else {
            toml::Value::Table(Default::default())
        };
        here = table.entry(name.to_string()).or_insert(filler);
        for i in indices {
            let list = here
                .as_array_mut()
                .ok_or_else(|| format!("`{name}` is not a list"))?;
            let len = list.len();
            here = list
                .get_mut(i)
                .ok_or_else(|| format!("`{name}` has {len} entries, no [{i}]"))?;
        }
    }
    Ok(here)
}

/// `robots[2][0]` → (`robots`, [2, 0]).
fn split_indices(part: &str) -> Result<(&str, Vec<usize>), String> {
    let (name, mut rest) = part.split_once('[').map_or((part, ""), |(n, r)| (n, r));
    if name.is_empty() {
        return Err(format!("`{part}`: a field name is missing"));
    }
    let mut indices = Vec::new();
    if !rest.is_empty() {
        rest = rest
            .strip_suffix(']')
            .ok_or(format!("`{part}`: unclosed ["))?;
        for index in rest.split("][") {
            indices.push(
                index
                    .parse()
                    .map_err(|_| format!("`{part}`: `{index}` is not a list index"))?,
            );
        }
    }
    Ok((name, indices))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Generator, GoalMode};

    fn set(text: &str) -> Assignment {
        Assignment::parse(text).unwrap()
    }

    #[test]
    fn fields_at_any_depth_take_toml_values() {
        let s = Generator::SymmetricSwap.generate(0, 0);
        let t = apply_all(
            &s,
            &[
                set("planner.mpc.horizon = 30"),
                set("goal_mode=redraw-on-reach"),
                set("goal_height_m=1.5"),
                set("robots[2].goal_m=[1, 0, 1.2]"),
                set("sensing.filter_velocities=true"),
            ],
        )
        .unwrap();
        assert_eq!(t.planner.mpc.horizon, 30);
        assert_eq!(t.goal_mode, GoalMode::RedrawOnReach);
        assert_eq!(t.goal_height_m, Some(1.5));
        assert_eq!(t.robots[2].goal_m, [1.0, 0.0, 1.2]);
        assert!(t.sensing.filter_velocities);
        // Everything else is untouched.
        assert_eq!(t.robots[0], s.robots[0]);
        assert_eq!(t.obstacles, s.obstacles);
    }

    #[test]
    fn wrong_names_types_and_indices_are_refused_with_the_key() {
        let s = Generator::SymmetricSwap.generate(0, 0);
        for (text, key, words) in [
            (
                "sensing.position_stdev_m=0.1",
                "sensing.position_stdev_m",
                "unknown field",
            ),
            (
                "planner.mpc.horizon=many",
                "planner.mpc.horizon",
                "invalid type",
            ),
            ("robots[9].goal_m=[0, 0, 1]", "robots[9].goal_m", "no [9]"),
            ("name.first=x", "name.first", "not a table"),
        ] {
            let err = set(text).apply_to(&s).unwrap_err();
            assert_eq!(err.key, key, "{text}: {err}");
            assert!(err.reason.contains(words), "{text}: {err}");
        }
        assert!(Assignment::parse("horizon").is_err());
        assert!(Assignment::parse("=3").is_err());
    }
}
