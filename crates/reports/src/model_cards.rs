//! Model cards: `models/README.md`, written from what each shipped model's folder holds — its
//! `config.json` (architecture, training record), its `card.json` (what it is, the commands that
//! make its data and train it) and the measurements it lists (files written by `eval-prediction`
//! and `evaluate`, copied unchanged into the folder). Nothing in the page is typed by hand, so a
//! test can regenerate it and fail on any drift.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use swarmcast_core::metrics::Summary;
use swarmcast_lstm::{ModelConfig, Products, ShippedModel};

use swarmcast_eval::error::{EvalError, Result};

/// What a model folder's `card.json` says.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Card {
    /// What the model is and where it is flown (one paragraph).
    pub summary: String,
    /// The commands that make its data, in order.
    pub data: Vec<String>,
    /// The commands that train it, in order.
    pub recipe: Vec<String>,
    /// Measurements of the model, each a file in the folder.
    pub measured: Vec<Measurement>,
}

/// One measurement: a command's output file, copied into the model folder.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// What was measured.
    pub title: String,
    /// The exact command.
    pub command: String,
    /// When (YYYY-MM-DD) and on which machine.
    pub date: String,
    /// The machine.
    pub machine: String,
    /// The command's output in the folder: an `eval-prediction` `prediction.json` or an
    /// `evaluate` `summary.json`.
    pub file: String,
    /// Which kind of file it is.
    pub kind: MeasurementKind,
}

/// The kind of a measurement file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MeasurementKind {
    /// `eval-prediction`'s curves.
    Prediction,
    /// `evaluate`'s summaries.
    ClosedLoop,
}

fn bad(file: &Path, reason: impl std::fmt::Display) -> EvalError {
    EvalError::Input(format!("{}: {reason}", file.display()))
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    serde_json::from_str(&text).map_err(|e| bad(path, e))
}

/// The prediction curves of a `prediction.json` (only the fields the card shows).
#[derive(Deserialize)]
struct Curve {
    dataset: String,
    method: String,
    #[serde(default)]
    input_noise_m: Option<f64>,
    samples: usize,
    error_m: Vec<f64>,
    /// The same error over subsets of the queries (`slow`: slower than 0.25 m/s).
    #[serde(default)]
    by_condition: Vec<ConditionCurve>,
}

/// One subset's error along the horizon.
#[derive(Clone, Debug, Deserialize)]
struct ConditionCurve {
    condition: String,
    samples: usize,
    error_m: Vec<f64>,
}

/// The page for the models in `dir` (one folder per shipped model, the default first).
pub fn model_cards(dir: &Path) -> Result<String> {
    let mut page = String::from(
        "# Shipped models\n\nThis page is written by `swarmcast model-cards` from each model's \
         folder (`config.json`, `card.json` and the measurement files it lists); a test fails \
         when it is out of date. The commands are run from the repository root; data sets are \
         not in git and the data commands regenerate them bit for bit.\n\n",
    );
    for model in ShippedModel::ALL {
        let folder = dir.join(model.name());
        card_section(&mut page, model, &folder)?;
    }
    Ok(page)
}

fn card_section(page: &mut String, model: ShippedModel, folder: &Path) -> Result<()> {
    let config = ModelConfig::read(&folder.join("config.json"))
        .map_err(|e| EvalError::Input(e.to_string()))?;
    let card: Card = read_json(&folder.join("card.json"))?;
    let default = if model == ShippedModel::ALL[0] {
        " (the default)"
    } else {
        ""
    };
    let _ = writeln!(page, "## `{}`{default}\n\n{}\n", model.name(), card.summary);
    let a = config.architecture;
    let _ = writeln!(
        page,
        "Network: {:?}, LSTM {} / {} / decoder {} / Dense {}, history {} and horizon {} steps of {} s{}{}{}.\n",
        config.kind,
        a.query_hidden,
        a.others_hidden,
        a.decoder_hidden,
        a.dense,
        config.history,
        config.horizon,
        config.dt_s,
        match &config.conditioning {
            Some(s) => format!(
                ", conditioned on its world (position noise read in units of {} m, latency in units of {} s)",
                s.position_std_m, s.command_delay_s
            ),
            None => String::new(),
        },
        if config.cvm_blend {
            "; each predicted velocity blended with constant velocity by a learned gate"
        } else {
            ""
        },
        match config.products {
            Products::Bf16 => {
                "; products in bf16: the LSTMs' recurrent weights, the decoder's input and the dense layers (`\"products\": \"bf16\"` in `config.json`)"
            }
            Products::F32 => "",
        }
    );
    let record = &config.training;
    if let Some(wall) = record["wall_s"].as_f64() {
        let _ = writeln!(
            page,
            "Training (its last run, from `config.json`): {} epochs, best epoch {}, validation MSE {:.5} (scaled units), {:.0} s on one core of the 2-core development machine.\n",
            record["epochs"],
            record["best_epoch"],
            record["best_valid_mse_scaled"].as_f64().unwrap_or(f64::NAN),
            wall
        );
    }
    let commands = |page: &mut String, title: &str, list: &[String]| {
        let _ = writeln!(page, "{title}:\n\n```sh");
        for c in list {
            let _ = writeln!(page, "{c}");
        }
        let _ = writeln!(page, "```\n");
    };
    commands(page, "Data", &card.data);
    commands(page, "Recipe", &card.recipe);
    for m in &card.measured {
        let _ = writeln!(
            page,
            "### {}\n\n`{}` ({}, {})\n",
            m.title, m.command, m.date, m.machine
        );
        let file = folder.join(&m.file);
        match m.kind {
            MeasurementKind::Prediction => prediction_table(page, &read_json::<Vec<Curve>>(&file)?),
            MeasurementKind::ClosedLoop => {
                closed_loop_table(page, &read_json::<Vec<Summary>>(&file)?)
            }
        }
    }
    Ok(())
}

fn prediction_table(page: &mut String, curves: &[Curve]) {
    let _ = writeln!(
        page,
        "| data set | inputs | method | samples | error at 0.5 s (m) | error at 1 s (m) | × CVM at 1 s |\n|---|---|---|---|---|---|---|"
    );
    for c in curves {
        let cvm = curves
            .iter()
            .find(|x| x.dataset == c.dataset && x.method == "cvm")
            .and_then(|x| x.error_m.last().copied());
        let last = c.error_m.last().copied().unwrap_or(f64::NAN);
        let half = c.error_m.get(9).copied().unwrap_or(f64::NAN);
        let inputs = c
            .input_noise_m
            .map_or_else(|| "true states".into(), |n| format!("{n} m noise"));
        let _ = writeln!(
            page,
            "| {} | {inputs} | {} | {} | {half:.3} | {last:.3} | {} |",
            c.dataset,
            c.method,
            c.samples,
            cvm.map_or_else(|| "—".into(), |v| format!("{:.2}", last / v))
        );
    }
    page.push('\n');
    near_hover_table(page, curves);
}

/// For the true states: the near-hover queries' error at the first steps and the last, and the
/// horizon steps at which each model is above constant velocity there.
fn near_hover_table(page: &mut String, curves: &[Curve]) {
    let slow = |c: &Curve| {
        c.by_condition
            .iter()
            .find(|s| s.condition == "slow")
            .cloned()
    };
    let clean: Vec<(&Curve, ConditionCurve)> = curves
        .iter()
        .filter(|c| c.input_noise_m.is_none())
        .filter_map(|c| slow(c).map(|s| (c, s)))
        .collect();
    if clean.is_empty() {
        return;
    }
    let _ = writeln!(
        page,
        "Near-hover queries (slower than 0.25 m/s), true states:\n\n| data set | method | samples | error at step 1 (mm) | step 2 (mm) | step 5 (mm) | 1 s (m) | steps above CVM |\n|---|---|---|---|---|---|---|---|"
    );
    for (c, s) in &clean {
        let cvm = clean
            .iter()
            .find(|(x, _)| x.dataset == c.dataset && x.method == "cvm")
            .map(|(_, s)| s.error_m.clone());
        let above = match (&cvm, c.method.as_str()) {
            (_, "cvm") => "—".to_string(),
            (Some(reference), _) => {
                let steps: Vec<String> = s
                    .error_m
                    .iter()
                    .zip(reference)
                    .enumerate()
                    .filter(|(_, (e, r))| e > r)
                    .map(|(k, _)| (k + 1).to_string())
                    .collect();
                if steps.is_empty() {
                    "none".into()
                } else {
                    steps.join(", ")
                }
            }
            (None, _) => "—".into(),
        };
        let at = |k: usize| s.error_m.get(k).copied().unwrap_or(f64::NAN);
        let _ = writeln!(
            page,
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.3} | {above} |",
            c.dataset,
            c.method,
            s.samples,
            1e3 * at(0),
            1e3 * at(1),
            1e3 * at(4),
            s.error_m.last().copied().unwrap_or(f64::NAN),
        );
    }
    page.push('\n');
}

fn closed_loop_table(page: &mut String, rows: &[Summary]) {
    let _ = writeln!(
        page,
        "| scenario | planner | model | collision instances | time-outs | duration mean (s) |\n|---|---|---|---|---|---|"
    );
    for r in rows {
        let _ = writeln!(
            page,
            "| {} | {} | {} | {} of {} | {} | {} |",
            r.scenario,
            r.planner,
            r.model.as_deref().unwrap_or("—"),
            r.collision_instances,
            r.instances,
            r.timeouts,
            r.duration_s
                .as_ref()
                .map_or_else(|| "—".into(), |d| format!("{:.2}", d.mean))
        );
    }
    page.push('\n');
}

/// The repository's model folder (`crates/lstm/models`, also reachable as `models/`).
pub fn shipped_models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../lstm/models")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `models/README.md` is what `swarmcast model-cards` writes today.
    #[test]
    fn the_model_cards_are_current() {
        let dir = shipped_models_dir();
        let page = model_cards(&dir).unwrap();
        let written = std::fs::read_to_string(dir.join("README.md")).unwrap_or_default();
        assert!(
            written == page,
            "models/README.md is out of date: run `swarmcast model-cards`"
        );
    }

    #[test]
    fn a_missing_card_names_its_file() {
        let dir = tempfile::tempdir().unwrap();
        let err = model_cards(dir.path()).unwrap_err().to_string();
        assert!(err.contains("config.json"), "{err}");
    }
}
