//! Model selection (`swarmcast select-average`): choose a predictor for both things it is for — predicting well and
//! letting the planner fly well — among weight averages of two models of one training run.
//!
//! Every candidate w·B + (1 − w)·A is scored on validation data (mean position error at the end
//! of the horizon) and flown by the RNN-MPC team on validation instances beside the centralized
//! planner. The chosen one is the most accurate candidate with no collision, no time-out and a
//! mean duration at most `max_slowdown` above the centralized planner's in every scenario.
//! Validation instances use their own seed, apart from the seeds of reported tables.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use swarmcast_core::metrics::Summary;
use swarmcast_lstm::ModelSource;

use crate::prediction::{prediction_curves, PredictionCurve};
use swarmcast_eval::error::{bad_option, Result};
use swarmcast_eval::evaluate::evaluate;
use swarmcast_eval::progress::Progress;
use swarmcast_eval::scenarios::{Overrides, ScenarioSource, TABLE_ONE};
use swarmcast_eval::team::TeamSpec;

/// Weights of model B tried by default.
pub const DEFAULT_WEIGHTS: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];
/// Default slowdown limit: the 5 % target less a margin for instance-to-instance variation.
pub const DEFAULT_MAX_SLOWDOWN: f64 = 0.03;
/// Default stride over the validation data (every S-th step).
pub const DEFAULT_STRIDE: usize = 10;

/// What `select-average` compares.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelectOptions {
    /// The two models A and B (weight 0 and weight 1), e.g. two stages of one training run.
    pub models: [PathBuf; 2],
    /// Weights of B to try.
    pub weights: Vec<f64>,
    /// Validation data sets (.npz) for the prediction error.
    pub valid: Vec<PathBuf>,
    /// Scenarios of the closed-loop runs (empty: the four of Table I).
    pub scenarios: Vec<String>,
    /// Instances per scenario.
    pub instances: u64,
    /// Seed of the validation instances (keep it apart from the seeds of reported results).
    pub seed: u64,
    /// Largest accepted slowdown of the RNN-MPC team against the centralized planner (fraction
    /// of its mean duration).
    pub max_slowdown: f64,
    /// Use every S-th step of the validation data.
    pub stride: usize,
}

impl SelectOptions {
    /// The defaults for models `a` and `b` and validation data `valid`.
    pub fn new(models: [PathBuf; 2], valid: Vec<PathBuf>) -> Self {
        Self {
            models,
            weights: DEFAULT_WEIGHTS.to_vec(),
            valid,
            scenarios: Vec::new(),
            instances: 50,
            seed: 1,
            max_slowdown: DEFAULT_MAX_SLOWDOWN,
            stride: DEFAULT_STRIDE,
        }
    }
}

/// One candidate's scores.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    /// Weight of model B.
    pub weight: f64,
    /// Mean position error at the end of the horizon over the validation data (m).
    pub valid_error_m: f64,
    /// The same for constant-velocity prediction (m).
    pub cvm_error_m: f64,
    /// Per scenario: (name, collision instances, time-outs, RNN / centralized − 1 of the mean
    /// duration; `None` without a successful instance).
    pub scenarios: Vec<(String, usize, usize, Option<f64>)>,
    /// No collision, no time-out, every slowdown within the limit.
    pub admissible: bool,
}

/// The outcome of a selection.
#[derive(Clone, Debug, Serialize)]
pub struct Selection {
    /// The two models.
    pub models: Vec<String>,
    /// Seed and instances of the closed-loop runs.
    pub seed: u64,
    /// Instances per scenario.
    pub instances: u64,
    /// The slowdown limit.
    pub max_slowdown: f64,
    /// Every candidate, in the order tried.
    pub candidates: Vec<Candidate>,
    /// Weight of B in the chosen model.
    pub chosen_weight: f64,
    /// Whether some candidate was admissible (otherwise the least-bad one was taken).
    pub met_limit: bool,
}

/// Runs the selection and writes the chosen model and `selection.{md,json}` into `out`.
pub fn select_average(
    args: &SelectOptions,
    out: &std::path::Path,
    progress: &dyn Progress,
) -> Result<Selection> {
    if args.weights.is_empty() || args.weights.iter().any(|w| !(0.0..=1.0).contains(w)) {
        return Err(bad_option("weights", "give weights in [0, 1]"));
    }
    if !(args.max_slowdown.is_finite() && args.max_slowdown >= 0.0) {
        return Err(bad_option("max_slowdown", "must be a finite number ≥ 0"));
    }
    let sources: Vec<ScenarioSource> = if args.scenarios.is_empty() {
        // The paper's planners, as the selection of the shipped `interaction` flew them.
        TABLE_ONE
            .iter()
            .map(|g| ScenarioSource::builtin(*g).with_overrides(&Overrides::paper_planners()))
            .collect()
    } else {
        args.scenarios
            .iter()
            .map(|s| ScenarioSource::resolve(s, swarmcast_eval::Size::default()))
            .collect::<Result<_>>()?
    };
    let work = tempfile::tempdir().map_err(|e| {
        swarmcast_io::OutputError::io(std::path::Path::new("(temporary folder)"), e)
    })?;
    let dirs: Vec<PathBuf> = args
        .weights
        .iter()
        .map(|w| work.path().join(format!("w{w}")))
        .collect();
    for (&w, dir) in args.weights.iter().zip(&dirs) {
        swarmcast_learn::average::average_models(&args.models, &[1.0 - w, w], None, dir)?;
    }
    progress.note(&format!(
        "select-average: prediction error of {} candidates",
        dirs.len()
    ));
    // One pass over the data for all candidates (CVM is evaluated once), before the closed-loop
    // runs so that bad models or data fail fast.
    let sources_of_models: Vec<ModelSource> = dirs.iter().cloned().map(ModelSource::Dir).collect();
    let (curves, _) = prediction_curves(
        &args.valid,
        &sources_of_models,
        &[],
        args.stride,
        true,
        Default::default(),
        progress,
    )?;
    progress.note(&format!(
        "select-average: centralized baseline, {} scenarios × {} instances (seed {})",
        sources.len(),
        args.instances,
        args.seed
    ));
    let centralized = evaluate(
        &sources,
        &[TeamSpec::CENTRALIZED],
        args.instances,
        args.seed,
        progress,
    )?
    .summaries;
    let mut candidates = Vec::new();
    for (&w, model) in args.weights.iter().zip(&sources_of_models) {
        progress.note(&format!("select-average: weight {w}: closed loop"));
        let label = format!("w{w}");
        let errors = end_of_horizon_errors(&curves, &label);
        let rnn = TeamSpec::parse_with_model("rnn", None, Some(model))?;
        let flown = evaluate(&sources, &[rnn], args.instances, args.seed, progress)?.summaries;
        candidates.push(score(w, errors, &flown, &centralized, args.max_slowdown));
    }
    let (chosen, met_limit) = choose(&candidates);
    let selection = Selection {
        models: args
            .models
            .iter()
            .map(|m| m.display().to_string())
            .collect(),
        seed: args.seed,
        instances: args.instances,
        max_slowdown: args.max_slowdown,
        chosen_weight: candidates[chosen].weight,
        met_limit,
        candidates,
    };
    let record = serde_json::to_value(&selection);
    let w = selection.chosen_weight;
    let record = record.map_err(|e| bad_option("(selection record)", e))?;
    swarmcast_learn::average::average_models(&args.models, &[1.0 - w, w], Some(&record), out)?;
    swarmcast_io::json::write_json(&out.join("selection.json"), &selection)?;
    swarmcast_io::atomic::write_bytes_atomic(
        &out.join("selection.md"),
        selection_table(&selection).as_bytes(),
    )?;
    Ok(selection)
}

/// Mean of the last-step error over the data sets, weighted by their samples, of the method
/// `label` and of CVM.
fn end_of_horizon_errors(curves: &[PredictionCurve], label: &str) -> (f64, f64) {
    let mean = |method: &str| {
        let (sum, n) =
            curves
                .iter()
                .filter(|c| c.method == method)
                .fold((0.0, 0usize), |(sum, n), c| {
                    let last = c.error_m.last().copied().unwrap_or(f64::NAN);
                    (sum + last * c.samples as f64, n + c.samples)
                });
        if n == 0 {
            f64::NAN
        } else {
            sum / n as f64
        }
    };
    (mean(label), mean("cvm"))
}

fn score(
    weight: f64,
    (valid_error_m, cvm_error_m): (f64, f64),
    flown: &[Summary],
    centralized: &[Summary],
    max_slowdown: f64,
) -> Candidate {
    let scenarios: Vec<(String, usize, usize, Option<f64>)> = flown
        .iter()
        .zip(centralized)
        .map(|(r, c)| {
            let slowdown = match (&r.duration_s, &c.duration_s) {
                (Some(r), Some(c)) => Some(r.mean / c.mean - 1.0),
                _ => None,
            };
            (
                r.scenario.clone(),
                r.collision_instances,
                r.timeouts,
                slowdown,
            )
        })
        .collect();
    let admissible = scenarios.iter().all(|(_, coll, out, slow)| {
        *coll == 0 && *out == 0 && slow.is_some_and(|s| s <= max_slowdown)
    });
    Candidate {
        weight,
        valid_error_m,
        cvm_error_m,
        scenarios,
        admissible,
    }
}

/// Index of the chosen candidate and whether it was admissible: the most accurate admissible
/// one, else the one with the fewest collision and time-out instances, then the smallest worst
/// slowdown.
pub fn choose(candidates: &[Candidate]) -> (usize, bool) {
    let by_error = |a: &&Candidate, b: &&Candidate| a.valid_error_m.total_cmp(&b.valid_error_m);
    if let Some(best) = candidates.iter().filter(|c| c.admissible).min_by(by_error) {
        let index = candidates
            .iter()
            .position(|c| std::ptr::eq(c, best))
            .expect("member");
        return (index, true);
    }
    let badness = |c: &Candidate| {
        let failures: usize = c.scenarios.iter().map(|(_, coll, out, _)| coll + out).sum();
        let worst = c
            .scenarios
            .iter()
            .map(|(_, _, _, s)| s.unwrap_or(f64::INFINITY))
            .fold(f64::NEG_INFINITY, f64::max);
        (failures, worst)
    };
    let index = (0..candidates.len())
        .min_by(|&a, &b| {
            let (fa, wa) = badness(&candidates[a]);
            let (fb, wb) = badness(&candidates[b]);
            fa.cmp(&fb).then(wa.total_cmp(&wb))
        })
        .expect("at least one candidate");
    (index, false)
}

/// The selection as a Markdown table.
pub fn selection_table(s: &Selection) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Candidates w·B + (1 − w)·A with A = `{}`, B = `{}`; closed loop on seed {} × {} instances per scenario; admissible: no collision, no time-out, RNN − centralized mean duration ≤ {:+.1} % in every scenario.\n",
        s.models[0],
        s.models[1],
        s.seed,
        s.instances,
        100.0 * s.max_slowdown
    );
    let scenario_names: Vec<&str> = s.candidates[0]
        .scenarios
        .iter()
        .map(|(n, _, _, _)| n.as_str())
        .collect();
    let _ = writeln!(
        out,
        "| w | validation error at end of horizon (m) | × CVM | {} | admissible |",
        scenario_names
            .iter()
            .map(|n| format!("{n}: coll. / time-outs / RNN − cen."))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(
        out,
        "|---|---|---|{}---|",
        "---|".repeat(scenario_names.len())
    );
    for c in &s.candidates {
        let cells: Vec<String> = c
            .scenarios
            .iter()
            .map(|(_, coll, out, slow)| {
                let slow = slow.map_or("—".to_string(), |v| format!("{:+.1} %", 100.0 * v));
                format!("{coll} / {out} / {slow}")
            })
            .collect();
        let chosen = if c.weight == s.chosen_weight {
            " (chosen)"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "| {}{} | {:.3} | {:.2} | {} | {} |",
            c.weight,
            chosen,
            c.valid_error_m,
            c.valid_error_m / c.cvm_error_m,
            cells.join(" | "),
            if c.admissible { "yes" } else { "no" }
        );
    }
    if !s.met_limit {
        let _ = writeln!(
            out,
            "\nNo candidate met the limit; the one with the fewest failed instances, then the smallest worst slowdown, was taken."
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(weight: f64, error: f64, coll: usize, slowdown: f64, limit: f64) -> Candidate {
        Candidate {
            weight,
            valid_error_m: error,
            cvm_error_m: 0.47,
            scenarios: vec![
                ("a".into(), coll, 0, Some(slowdown)),
                ("b".into(), 0, 0, Some(0.0)),
            ],
            admissible: coll == 0 && slowdown <= limit,
        }
    }

    #[test]
    fn the_most_accurate_admissible_candidate_wins() {
        let c = vec![
            candidate(0.0, 0.230, 0, -0.017, 0.03),
            candidate(0.5, 0.222, 0, 0.022, 0.03),
            candidate(0.75, 0.216, 0, 0.044, 0.03),
            candidate(1.0, 0.214, 0, 0.069, 0.03),
        ];
        assert_eq!(choose(&c), (1, true));
        // A collision makes the most accurate one inadmissible however fast it is.
        let c = vec![
            candidate(0.0, 0.230, 0, 0.01, 0.03),
            candidate(1.0, 0.214, 1, 0.0, 0.03),
        ];
        assert_eq!(choose(&c), (0, true));
    }

    #[test]
    fn without_an_admissible_candidate_the_least_bad_is_taken() {
        let c = vec![
            candidate(0.0, 0.230, 2, 0.01, 0.03),
            candidate(0.5, 0.222, 0, 0.08, 0.03),
            candidate(1.0, 0.214, 0, 0.06, 0.03),
        ];
        assert_eq!(choose(&c), (2, false));
    }

    #[test]
    fn table_marks_the_choice() {
        let c = vec![
            candidate(0.0, 0.230, 0, -0.017, 0.03),
            candidate(0.5, 0.222, 0, 0.022, 0.03),
        ];
        let s = Selection {
            models: vec!["A".into(), "B".into()],
            seed: 1,
            instances: 50,
            max_slowdown: 0.03,
            chosen_weight: 0.5,
            met_limit: true,
            candidates: c,
        };
        let t = selection_table(&s);
        assert!(
            t.contains("| 0.5 (chosen) | 0.222 | 0.47 | 0 / 0 / +2.2 % | 0 / 0 / +0.0 % | yes |"),
            "{t}"
        );
        assert!(t.contains("| 0 | 0.230 | 0.49 | 0 / 0 / -1.7 % |"), "{t}");
    }
}
