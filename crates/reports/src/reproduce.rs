//! The paper's evaluation in one call (`swarmcast reproduce`), written to `DIR/report.md` with
//! every table and figure beside the paper's numbers.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use swarmcast_core::config::{GuideSettings, PlanOrder, PlannerSettings};
use swarmcast_core::metrics::{EpisodeMetrics, Percentiles, Summary};
use swarmcast_core::scenario::{Generator, PlantSpec};
use swarmcast_lstm::{ModelSource, ShippedModel};
use swarmcast_planners::PlannerKind;

use crate::prediction::{eval_prediction, PredictionCurve};
use swarmcast_eval::episode::{run_episode, write_episode_outputs};
use swarmcast_eval::error::Result;
use swarmcast_eval::evaluate::evaluate;
use swarmcast_eval::generate::{generate, GenerateOptions, PRESETS};
use swarmcast_eval::progress::Progress;
use swarmcast_eval::scenarios::{Overrides, ScenarioSource, TABLE_ONE};
use swarmcast_eval::team::TeamSpec;

/// What to reproduce.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReproduceOptions {
    /// A reduced run (4 instances per table cell, short test sets) that finishes in a few
    /// minutes; with `retrain` a smoke test of the training pipeline (tiny data, 2 epochs per stage).
    pub quick: bool,
    /// Also generate the training data and train the three models (hours; minutes with `quick`),
    /// instead of using the shipped ones.
    pub retrain: bool,
    /// Interaction model of the paper's recipe, the subject of the tables (default: the shipped
    /// `interaction`).
    pub model: ModelSource,
    /// The paper's query-only baseline, beside the others in Fig. 4: a training output (see
    /// `models/README.md`), none shipped; `None` leaves its curve out unless `retrain` trains it.
    pub query_model: Option<ModelSource>,
    /// The default model, beside the others in Fig. 4 (default: the shipped
    /// `interaction-conditioned`).
    pub default_model: ModelSource,
    /// The model flown with the non-ideal plant, told its plant (default: the shipped default);
    /// `None` leaves its rows out.
    pub plant_model: Option<ModelSource>,
    /// Instances per table cell (default 50, or 4 with `quick`).
    pub instances: Option<u64>,
    /// Seed.
    pub seed: u64,
    /// Where the report's numbers come from (the command line, commit, date, machine), written
    /// as its header; absent: a header naming the equivalent `swarmcast reproduce` command.
    pub provenance: Option<swarmcast_io::results::Provenance>,
}

impl Default for ReproduceOptions {
    fn default() -> Self {
        Self {
            quick: false,
            retrain: false,
            model: ModelSource::Shipped(ShippedModel::Interaction),
            query_model: None,
            default_model: ModelSource::default(),
            plant_model: Some(ModelSource::default()),
            instances: None,
            seed: 0,
            provenance: None,
        }
    }
}

/// One row of the paper's Table I: (scenario, planner, collision instances, length mean, length
/// std, duration mean, duration std, speed mean).
type PaperRow = (&'static str, &'static str, u32, f64, f64, f64, f64, f64);

/// The paper's Table I.
const PAPER_TABLE_I: [PaperRow; 16] = [
    (
        "symmetric-swap",
        "centralized",
        0,
        7.22,
        0.85,
        5.62,
        0.24,
        1.27,
    ),
    ("symmetric-swap", "bvc", 0, 7.63, 0.87, 12.21, 1.25, 0.63),
    ("symmetric-swap", "cvm", 4, 7.45, 0.88, 6.02, 0.55, 1.23),
    ("symmetric-swap", "rnn", 0, 7.35, 0.91, 5.59, 0.40, 1.30),
    (
        "asymmetric-swap",
        "centralized",
        0,
        6.77,
        0.80,
        5.17,
        0.30,
        1.30,
    ),
    ("asymmetric-swap", "bvc", 0, 7.25, 0.87, 11.34, 1.00, 0.65),
    ("asymmetric-swap", "cvm", 15, 7.76, 1.89, 5.96, 0.51, 1.28),
    ("asymmetric-swap", "rnn", 3, 7.14, 1.10, 5.48, 0.42, 1.29),
    (
        "pairwise-swap",
        "centralized",
        0,
        5.10,
        1.87,
        4.76,
        0.44,
        1.06,
    ),
    ("pairwise-swap", "bvc", 0, 5.25, 1.93, 7.58, 1.66, 0.67),
    ("pairwise-swap", "cvm", 3, 5.54, 2.53, 5.00, 0.65, 1.06),
    ("pairwise-swap", "rnn", 0, 4.94, 2.02, 4.83, 0.45, 1.01),
    (
        "random-moving",
        "centralized",
        0,
        4.66,
        1.94,
        7.72,
        0.40,
        0.98,
    ),
    ("random-moving", "bvc", 0, 4.81, 2.00, 7.13, 1.30, 0.69),
    ("random-moving", "cvm", 0, 4.82, 2.06, 4.89, 0.57, 0.98),
    ("random-moving", "rnn", 0, 4.36, 2.11, 4.76, 0.43, 0.91),
];

/// The paper's Table II: BVC robots, collision instances, average duration (s).
const PAPER_TABLE_II: [(usize, u32, f64); 5] = [
    (0, 0, 5.59),
    (1, 0, 6.82),
    (2, 2, 8.517),
    (3, 4, 9.63),
    (4, 1, 10.27),
];

fn fmt_stat(s: Option<swarmcast_core::metrics::Stats>) -> String {
    s.map_or("—".into(), |s| format!("{:.2} ± {:.2}", s.mean, s.std))
}

fn table_one(rows: &[Summary]) -> String {
    let mut t = String::from(
        "| scenario | planner | source | coll. inst. | time-outs | solver failures | length (m) | duration (s) | avg speed (m/s) | min sep. (m) |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        if let Some(p) = PAPER_TABLE_I
            .iter()
            .find(|p| p.0 == r.scenario && p.1 == r.planner)
        {
            let _ = writeln!(
                t,
                "| {} | {} | paper | {} | — | — | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.2} | — |",
                r.scenario, r.planner, p.2, p.3, p.4, p.5, p.6, p.7
            );
        }
        let _ = writeln!(
            t,
            "| {} | {} | **ours** | **{}** / {} | {} | {} | {} | {} | {} | {:.3} |",
            r.scenario,
            r.planner,
            r.collision_instances,
            r.instances,
            r.timeouts,
            r.solver_failures,
            fmt_stat(r.length_m),
            fmt_stat(r.duration_s),
            r.speed_mps
                .map_or("—".into(), |v| format!("{:.2} ± {:.2}", v.mean, v.std)),
            r.min_separation_m
        );
    }
    t
}

/// Table II beside the paper's: row k is the team with k BVC robots.
fn table_two(rows: &[&Summary]) -> String {
    let mut t = String::from("| BVC robots | paper coll. inst. | ours coll. inst. | ours time-outs | paper avg duration (s) | ours avg duration (s) |\n|---|---|---|---|---|---|\n");
    for (k, (row, paper)) in rows.iter().zip(PAPER_TABLE_II).enumerate() {
        let _ = writeln!(
            t,
            "| {k} | {} | {} / {} | {} | {:.2} | {} |",
            paper.1,
            row.collision_instances,
            row.instances,
            row.timeouts,
            paper.2,
            row.duration_s
                .map_or("—".into(), |d| format!("{:.2}", d.mean))
        );
    }
    t
}

/// The paper's collision instances of CVM and RNN per scenario (Table I).
const PAPER_COLLISIONS: [(&str, u32, u32); 4] = [
    ("symmetric-swap", 4, 0),
    ("asymmetric-swap", 15, 3),
    ("pairwise-swap", 3, 0),
    ("random-moving", 0, 0),
];

fn plant_table(rows: &[Summary], matched: &[Summary], tube: &[Summary]) -> String {
    let mut t = String::from("| scenario | paper CVM | ours CVM | paper RNN | ours RNN (ideal-plant model) | ours RNN (plant-matched) | … with tube | ours centralized | durations cen. / CVM / RNN / RNN matched / with tube (s) | × centralized: matched / with tube |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for (scenario, paper_cvm, paper_rnn) in PAPER_COLLISIONS {
        let find = |rows: &[Summary], p: &str| {
            rows.iter()
                .find(|r| r.scenario.starts_with(scenario) && r.planner == p)
                .cloned()
        };
        let cell = |r: &Option<Summary>| {
            r.as_ref().map_or("—".into(), |r| {
                format!("{} / {}", r.collision_instances, r.instances)
            })
        };
        let mean = |r: &Option<Summary>| r.as_ref().and_then(|r| r.duration_s).map(|d| d.mean);
        let dur = |r: &Option<Summary>| mean(r).map_or("—".into(), |d| format!("{d:.2}"));
        let (cen, cvm, rnn, m, tubed) = (
            find(rows, "centralized"),
            find(rows, "cvm"),
            find(rows, "rnn"),
            find(matched, "rnn"),
            find(tube, "rnn"),
        );
        let ratio = |r: &Option<Summary>| match (mean(r), mean(&cen)) {
            (Some(d), Some(c)) if c > 0.0 => format!("{:.3}", d / c),
            _ => "—".into(),
        };
        let _ = writeln!(
            t,
            "| {scenario} | {paper_cvm} | {} | {paper_rnn} | {} | {} | {} | {} | {} / {} / {} / {} / {} | {} / {} |",
            cell(&cvm),
            cell(&rnn),
            cell(&m),
            cell(&tubed),
            cell(&cen),
            dur(&cen),
            dur(&cvm),
            dur(&rnn),
            dur(&m),
            dur(&tubed),
            ratio(&m),
            ratio(&tubed)
        );
    }
    t
}

fn percent(p: &Percentiles) -> String {
    format!("{:.3} / {:.3} / {:.3}", p.p50, p.p99, p.max)
}

fn prediction_table(curves: &[PredictionCurve]) -> String {
    let mut t = String::from("| test set | method | samples | 0.25 s | 0.5 s | 0.75 s | 1.0 s |\n|---|---|---|---|---|---|---|\n");
    for c in curves {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} |",
            c.dataset,
            c.method,
            c.samples,
            c.error_m[4],
            c.error_m[9],
            c.error_m[14],
            c.error_m[19]
        );
    }
    t
}

fn condition_table(curves: &[PredictionCurve]) -> String {
    use crate::prediction::{pooled_by_condition, Condition};
    let pooled = pooled_by_condition(curves);
    // Pooled by condition, then method: the first condition's entries give the method order.
    let methods: Vec<&str> = pooled
        .iter()
        .filter(|(c, _, _, _)| *c == Condition::ALL[0])
        .map(|(_, m, _, _)| m.as_str())
        .collect();
    let mut t = String::from("| method |");
    for c in Condition::ALL {
        let _ = write!(t, " {} |", c.label());
    }
    t.push_str("\n|---|");
    t.push_str(&"---|".repeat(Condition::ALL.len()));
    t.push('\n');
    for method in methods {
        let _ = write!(t, "| {method} |");
        for c in Condition::ALL {
            match pooled.iter().find(|(cc, m, _, _)| *cc == c && m == method) {
                Some((_, _, n, e)) if *n > 0 => {
                    let _ = write!(t, " {:.3} ({n}) |", e[e.len() - 1]);
                }
                _ => t.push_str(" — |"),
            }
        }
        t.push('\n');
    }
    t
}

/// Runs everything, writes `out/report.md` (with the tables as JSON and the figures beside it)
/// and returns the report's Markdown.
pub fn reproduce(a: &ReproduceOptions, out: &Path, progress: &dyn Progress) -> Result<String> {
    let start = Instant::now();
    let instances = a.instances.unwrap_or(if a.quick { 4 } else { 50 });
    let data_dir = out.join("data");
    let (model_dir, query_dir, default_dir, selection) = if a.retrain {
        let trained = retrain(out, a.seed, instances, a.quick, progress)?;
        (
            ModelSource::Dir(trained.interaction),
            Some(ModelSource::Dir(trained.query_only)),
            ModelSource::Dir(trained.default),
            trained.selection,
        )
    } else {
        (
            a.model.clone(),
            a.query_model.clone(),
            a.default_model.clone(),
            None,
        )
    };
    let rnn = TeamSpec::parse_with_model("rnn", None, Some(&model_dir))?;
    let mut report = String::new();
    let command = format!(
        "swarmcast reproduce --out {}{}{}",
        out.display(),
        if a.quick { " --quick" } else { "" },
        if a.retrain { " --retrain" } else { "" }
    );
    let page = a
        .provenance
        .clone()
        .unwrap_or_else(|| swarmcast_io::results::Provenance::of(command));
    report.push_str(&page.header("swarmcast reproduction report"));
    let _ = writeln!(
        report,
        "Seed {}, {} instances per cell; NMPC on iteration caps only, so the numbers do not depend on machine load. Model: `{}`{}. Every number below was measured by this run; the paper's numbers are beside ours.\n",
        a.seed,
        instances,
        model_dir,
        provenance(&model_dir)
    );
    if let Some(table) = &selection {
        let _ = writeln!(
            report,
            "## Model selection (retrained)\n\nThe interaction model is the weight average of its two training stages that predicts best on the validation data among those that fly within the limit on validation instances:\n\n{table}"
        );
    }

    // Table I.
    progress.note(&format!(
        "Table I: 4 scenarios × 4 planners × {instances} instances"
    ));
    // The paper's planners throughout: the decentralized robots without the right-hand rule,
    // which `evaluate` flies by default (its own table follows Table I).
    let paper = Overrides::paper_planners();
    let defaults: Vec<ScenarioSource> = TABLE_ONE
        .iter()
        .map(|g| ScenarioSource::builtin(*g))
        .collect();
    let scenarios: Vec<ScenarioSource> = defaults
        .iter()
        .cloned()
        .map(|s| s.with_overrides(&paper))
        .collect();
    let planners = vec![
        TeamSpec::CENTRALIZED,
        TeamSpec::uniform(PlannerKind::Bvc),
        TeamSpec::uniform(PlannerKind::Cvm),
        rnn.clone(),
    ];
    let evaluation1 = evaluate(&scenarios, &planners, instances, a.seed, progress)?;
    let (table1, episodes1) = (evaluation1.summaries, evaluation1.episodes);
    swarmcast_io::json::write_json(&out.join("table1.json"), &table1)?;
    let _ = writeln!(
        report,
        "## Table I — planners on the four scenarios\n\nPer robot over the successful instances (no collision, no time-out); collision instances are out of the instances run.\n\n{}",
        table_one(&table1)
    );
    // The centralized planner again with its robots in a random order per episode: in the
    // swaps the index order runs around the hexagon, which is worth 5–7 % in the symmetric one.
    progress.note(&format!(
        "Table I, centralized planner in a shuffled order: 4 scenarios × {instances} instances"
    ));
    let mut shuffled_settings = PlannerSettings::default();
    shuffled_settings.centralized.order = PlanOrder::Shuffled;
    let shuffled_scenarios: Vec<ScenarioSource> = scenarios
        .iter()
        .cloned()
        .map(|s| {
            s.with_overrides(&Overrides {
                planner: Some(shuffled_settings.clone()),
                ..Overrides::default()
            })
        })
        .collect();
    let shuffled = evaluate(
        &shuffled_scenarios,
        &[TeamSpec::CENTRALIZED],
        instances,
        a.seed,
        progress,
    )?
    .summaries;
    swarmcast_io::json::write_json(&out.join("table1_centralized_shuffled.json"), &shuffled)?;
    let _ = writeln!(
        report,
        "RNN versus centralized mean duration (in brackets: against the centralized planner with its robots in a random order per episode, `[planner.centralized] order = \"shuffled\"`; by index, the order runs around the swaps' hexagon):\n"
    );
    let duration = |rows: &[Summary], s: &str, p: &str| {
        rows.iter()
            .find(|r| r.scenario == s && r.planner == p)
            .and_then(|r| r.duration_s)
            .map(|d| d.mean)
    };
    for s in TABLE_ONE.map(|g| g.name()) {
        let (c, r) = (
            duration(&table1, s, "centralized"),
            duration(&table1, s, "rnn"),
        );
        if let (Some(c), Some(r)) = (c, r) {
            let against_shuffled = duration(&shuffled, s, "centralized")
                .map_or(String::new(), |cs| {
                    format!(" ({:+.1} %)", 100.0 * (r / cs - 1.0))
                });
            let _ = writeln!(
                report,
                "- {s}: {:+.1} %{against_shuffled}",
                100.0 * (r / c - 1.0)
            );
        }
    }

    // The decentralized planners' default: the right-hand rule (the centralized planner ignores
    // it, so Table I's centralized rows are its reference).
    progress.note(&format!(
        "Table I with the right-hand rule: 4 scenarios × 2 planners × {instances} instances"
    ));
    let right_hand = evaluate(
        &defaults,
        &[TeamSpec::uniform(PlannerKind::Cvm), rnn.clone()],
        instances,
        a.seed,
        progress,
    )?
    .summaries;
    swarmcast_io::json::write_json(&out.join("table1_right_hand.json"), &right_hand)?;
    let _ = writeln!(
        report,
        "\n## Table I with the right-hand rule (the decentralized planners' default)\n\nThe same instances with `[planner.guide] right_hand_turn_rad = {}` (the default of `evaluate` and `run`; the tables above fly the paper's planners, with 0): a robot whose straight flight to its goal meets a neighbour's prediction aims at its goal turned that far to its right.\n\n{}",
        GuideSettings::default().right_hand_turn_rad,
        table_one(&right_hand)
    );
    let _ = writeln!(report, "RNN versus centralized mean duration:\n");
    for s in TABLE_ONE.map(|g| g.name()) {
        if let (Some(c), Some(r)) = (
            duration(&table1, s, "centralized"),
            duration(&right_hand, s, "rnn"),
        ) {
            let _ = writeln!(report, "- {s}: {:+.1} %", 100.0 * (r / c - 1.0));
        }
    }

    // Table II.
    progress.note(&format!(
        "Table II: symmetric swap with 0–4 BVC robots × {instances} instances"
    ));
    let mixes: Vec<TeamSpec> = (0..=4)
        .map(|k| rnn.clone().with_mix(PlannerKind::Bvc, k))
        .collect();
    let table2 = evaluate(&scenarios[..1], &mixes, instances, a.seed, progress)?.summaries;
    swarmcast_io::json::write_json(&out.join("table2.json"), &table2)?;
    let t2 = table_two(&table2.iter().collect::<Vec<_>>());
    let _ = writeln!(
        report,
        "\n## Table II — symmetric swap, RNN-MPC team with 0–4 BVC robots\n\n{t2}"
    );

    // Table I with a non-ideal plant: 200 ms latency and velocity disturbances.
    let plant = PlantSpec {
        velocity_noise_std_mps: 0.05,
        command_delay_steps: 4,
    };
    progress.note(&format!(
        "Table I with a non-ideal plant: 4 scenarios × 3–4 planners × {instances} instances"
    ));
    let plant_scenarios: Vec<ScenarioSource> = scenarios
        .iter()
        .cloned()
        .map(|s| s.with_plant(plant))
        .collect();
    let plant_rows = evaluate(
        &plant_scenarios,
        &[
            TeamSpec::CENTRALIZED,
            TeamSpec::uniform(PlannerKind::Cvm),
            rnn.clone(),
        ],
        instances,
        a.seed,
        progress,
    )?
    .summaries;
    // Retrained, the plant's rows fly the retrained default.
    let plant_model = if a.retrain {
        Some(default_dir.clone())
    } else {
        a.plant_model.clone()
    };
    let (matched_rows, tube_rows, matched_mixes) = match &plant_model {
        Some(plant_model) => {
            let matched = TeamSpec::parse_with_model("rnn", None, Some(plant_model))?;
            let rows = evaluate(
                &plant_scenarios,
                std::slice::from_ref(&matched),
                instances,
                a.seed,
                progress,
            )?
            .summaries;
            // The same team with the clearance tube measured for this plant.
            let tube = Overrides {
                planner: Some(PlannerSettings::latency_tube()),
                ..Overrides::default()
            };
            let tube_scenarios: Vec<ScenarioSource> = plant_scenarios
                .iter()
                .cloned()
                .map(|s| s.with_overrides(&tube))
                .collect();
            let tube_rows = evaluate(
                &tube_scenarios,
                std::slice::from_ref(&matched),
                instances,
                a.seed,
                progress,
            )?
            .summaries;
            // Table II with the same plant: the plant-matched team with 1–4 BVC robots.
            let mixes: Vec<TeamSpec> = (1..=4)
                .map(|k| matched.clone().with_mix(PlannerKind::Bvc, k))
                .collect();
            let mixed =
                evaluate(&plant_scenarios[..1], &mixes, instances, a.seed, progress)?.summaries;
            (rows, tube_rows, mixed)
        }
        None => (Vec::new(), Vec::new(), Vec::new()),
    };
    let plant_label = plant_model
        .as_ref()
        .map_or_else(|| "(none)".to_string(), |m| m.to_string());
    swarmcast_io::json::write_json(
        &out.join("table1_plant.json"),
        &serde_json::json!({
            "ideal_plant_model": &plant_rows,
            "plant_matched_model": &matched_rows,
            "plant_matched_model_latency_tube": &tube_rows,
            "plant_matched_with_bvc": &matched_mixes,
        }),
    )?;
    let _ = writeln!(
        report,
        "\n## Table I with a non-ideal plant\n\nEvery robot's commands act 4 steps (200 ms) late and its velocity takes a random change of 0.05 m/s (std per axis and step); the planners still plan with the ideal model. \"RNN (plant-matched)\" is `{}`, trained on demonstrations flown with this plant; \"… with tube\" flies it with `[mpc] margin_growth_mps = {}` (`examples/planner/latency-200ms.toml`). Ratios are mean durations over the centralized planner's.\n\n{}",
        plant_label,
        PlannerSettings::LATENCY_TUBE_GROWTH_MPS,
        plant_table(&plant_rows, &matched_rows, &tube_rows)
    );
    if let Some(zero) = matched_rows.first() {
        let rows: Vec<&Summary> = std::iter::once(zero).chain(&matched_mixes).collect();
        let t = table_two(&rows);
        let _ = writeln!(
            report,
            "\nTable II with the same plant (symmetric swap, the plant-matched RNN team with 0–4 BVC robots):\n\n{t}"
        );
    }

    // Computation time.
    let mut timing = String::from("| planner | what | p50 (ms) | p99 (ms) | max (ms) | paper (mean) |\n|---|---|---|---|---|---|\n");
    for p in ["centralized", "cvm", "rnn", "bvc"] {
        let eps: Vec<EpisodeMetrics> = episodes1
            .iter()
            .filter(|e| e.planner == p)
            .cloned()
            .collect();
        let s = Summary::of("all", p, &eps);
        let paper = match p {
            "rnn" => "36.3 ms",
            _ => "—",
        };
        let _ = writeln!(
            timing,
            "| {p} | robot-step (prediction + NMPC) | {} | {paper} |",
            percent(&s.step_time_ms).replace(" / ", " | ")
        );
        if p == "rnn" || p == "cvm" {
            let _ = writeln!(
                timing,
                "| {p} | prediction | {} | — |",
                percent(&s.prediction_time_ms).replace(" / ", " | ")
            );
            let _ = writeln!(
                timing,
                "| {p} | NMPC | {} | — |",
                percent(&s.solve_time_ms).replace(" / ", " | ")
            );
        }
    }
    let swaps: Vec<_> = (0..instances.min(10))
        .map(|k| Generator::AsymmetricSwap.generate(k, a.seed))
        .collect();
    let steps = crate::bench::planner_timings(&TeamSpec::CENTRALIZED, &swaps).per_step;
    let _ = writeln!(
        timing,
        "| centralized | whole step of 6 robots (single thread) | {} | 43.9 ms |",
        percent(&Percentiles::of(&steps)).replace(" / ", " | ")
    );
    let _ = writeln!(
        report,
        "\n## Computation time\n\nPer robot-step, over every step of Table I (episodes ran two at a time on this machine's cores, so these include contention); the centralized whole step is measured alone on one thread.\n\n{timing}"
    );

    // Fig. 5: trajectories of one asymmetric-swap instance.
    let swap = ScenarioSource::builtin(Generator::AsymmetricSwap).with_overrides(&paper);
    let mut figures = String::new();
    for planner in [
        TeamSpec::CENTRALIZED,
        TeamSpec::uniform(PlannerKind::Cvm),
        rnn.clone(),
    ] {
        let episode = run_episode(&swap, &planner, 0, a.seed, true)?;
        let metrics = &episode.metrics;
        let dir = out.join(format!("fig5-{}", planner.name()));
        write_episode_outputs(&dir, &episode, false)?;
        let _ = writeln!(
            figures,
            "- `{}`: ![{}]({}/trajectories.png) collision {}, last arrival {:.2} s",
            planner.name(),
            planner.name(),
            dir.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            if metrics.collision { "YES" } else { "no" },
            metrics
                .robots
                .iter()
                .filter_map(|r| r.duration_s)
                .fold(0.0, f64::max)
        );
    }
    let _ = writeln!(
        report,
        "\n## Fig. 5 — asymmetric swap, instance 0 (top view X-Y, side view X-Z)\n\n{figures}"
    );

    // Fig. 4: prediction error along the horizon.
    let test_sets = prediction_sets(&data_dir, a.quick, a.retrain, a.seed, progress)?;
    let models: Vec<ModelSource> = [
        Some(model_dir.clone()),
        Some(default_dir.clone()),
        query_dir,
    ]
    .into_iter()
    .flatten()
    .collect();
    let stride = if a.quick { 20 } else { 10 };
    let curves = eval_prediction(
        &test_sets,
        &models,
        &[],
        stride,
        false,
        Default::default(),
        out,
        progress,
    )?;
    let _ = writeln!(
        report,
        "\n## Fig. 4 — prediction error along the horizon\n\nMean 3-D position error (m); every robot is a query at every {stride}th step of each test set. ![prediction](prediction.png)\n\n{}",
        prediction_table(&curves)
    );
    let _ = writeln!(
        report,
        "By the query's state at the prediction time, all test sets pooled (error at 1 s, m; samples in brackets). ![conditions](prediction-conditions.png)\n\n{}",
        condition_table(&curves)
    );
    let _ = writeln!(
        report,
        "\nTotal wall time: {:.0} s.",
        start.elapsed().as_secs_f64()
    );
    swarmcast_io::atomic::write_bytes_atomic(&out.join("report.md"), report.as_bytes())?;
    Ok(report)
}

/// " (w₁ × A + w₂ × B)" for a model made by weight averaging (its config's training record), else
/// nothing.
fn provenance(model: &ModelSource) -> String {
    let Ok(network) = model.network() else {
        return String::new();
    };
    let cfg = &network.config;
    let Some(parts) = cfg.training["averaged"].as_array() else {
        return String::new();
    };
    let terms: Vec<String> = parts
        .iter()
        .map(|p| {
            format!(
                "{} × `{}`",
                p["weight"].as_f64().unwrap_or(f64::NAN),
                p["model"].as_str().unwrap_or("?")
            )
        })
        .collect();
    format!(" (weight average {})", terms.join(" + "))
}

/// The five test sets of Fig. 4 generated into `dir`: 600 steps of each preset with --quick, else
/// the full presets when retraining and 4,000 steps otherwise.
fn prediction_sets(
    dir: &Path,
    quick: bool,
    retrain: bool,
    seed: u64,
    progress: &dyn Progress,
) -> Result<Vec<PathBuf>> {
    let mut sets = Vec::new();
    for preset in PRESETS.iter().filter(|p| p.name.starts_with("test-")) {
        let path = dir.join(format!("{}.npz", preset.name));
        if !path.exists() {
            let steps = if quick {
                600
            } else if retrain {
                preset.steps
            } else {
                4000
            };
            let options = GenerateOptions {
                segment_steps: steps.min(5000).div_ceil(2).max(300),
                ..GenerateOptions::preset(preset.name, Some(steps), seed)
            };
            generate(&options, &path, progress)?;
        }
        sets.push(path);
    }
    Ok(sets)
}

/// The models `reproduce --retrain` trained.
struct Retrained {
    /// The interaction model of the paper's recipe (two stages from a random start, averaged).
    interaction: PathBuf,
    /// The query-only model.
    query_only: PathBuf,
    /// The default model (the recipe of `models/README.md`).
    default: PathBuf,
    /// How the interaction model's average was chosen.
    selection: Option<String>,
}

/// Data and the models of `docs/notes/training-log.md` and the default's card: the query-only
/// model; the interaction model started from it (learning rate 3e-4); the default, that model
/// told its world and trained over every world, on the mean squared error, with the worlds
/// balanced, with the constant-velocity gate and last on positions; and the interaction model
/// of the paper's recipe, the weight average of its two stages chosen on validation data and
/// validation instances (seed `seed + 1`). With `quick`, a smoke test of the whole pipeline in
/// minutes: 2,000-step data sets and 2 short epochs per stage (the models are then far from
/// trained).
#[cfg(feature = "learn")]
fn retrain(
    out: &Path,
    seed: u64,
    instances: u64,
    quick: bool,
    progress: &dyn Progress,
) -> Result<Retrained> {
    use swarmcast_learn::train::{train, TrainOptions};
    use swarmcast_lstm::ModelKind;

    let data = out.join("data");
    // The default model also learns from demonstrations flown with 200 ms of latency and
    // 0.05 m/s disturbances (`-d4`).
    let late = swarmcast_core::scenario::PlantSpec {
        command_delay_steps: 4,
        velocity_noise_std_mps: 0.05,
    };
    for preset in ["train", "valid", "train-free", "valid-free"] {
        for (suffix, plant) in [("", None), ("-d4", Some(late))] {
            let path = data.join(format!("{preset}{suffix}.npz"));
            if !path.exists() {
                let options = GenerateOptions {
                    segment_steps: if quick { 1_000 } else { 5_000 },
                    plant,
                    ..GenerateOptions::preset(preset, quick.then_some(2_000), seed)
                };
                generate(&options, &path, progress)?;
            }
        }
    }
    let (epochs, windows_per_epoch, valid_windows) = if quick {
        (2, 2_048, 512)
    } else {
        (50, 20_480, 4_096)
    };
    // With and without obstacles, so that one model serves both (see docs/notes/training-log.md).
    let train_sets = vec![data.join("train.npz"), data.join("train-free.npz")];
    let valid_sets = vec![data.join("valid.npz"), data.join("valid-free.npz")];
    let models = out.join("models");
    let stage_on = |kind: ModelKind,
                    dir: &Path,
                    lr: f64,
                    seed: u64,
                    init: Init,
                    train_sets: &[PathBuf],
                    valid_sets: &[PathBuf],
                    worlds: Worlds| {
        let conditioned = worlds != Worlds::One;
        progress.note(&format!("training {}", dir.display()));
        let options = TrainOptions {
            max_epochs: epochs,
            patience: 4,
            batch: 512,
            l2: 0.0,
            learning_rate: lr,
            windows_per_epoch,
            valid_windows,
            seed,
            resume: true,
            init_from: match &init {
                Init::Weights(file) => Some(file.clone()),
                _ => None,
            },
            init_query_from: match &init {
                Init::QueryOnly(folder) => Some(folder.clone()),
                _ => None,
            },
            // The conditioned model: its parent's scalers, every world's inputs.
            keep_scaler: conditioned,
            conditioned,
            input_noise: conditioned.then(|| swarmcast_data::sensed::InputNoise {
                levels_m: DEFAULT_MODEL_NOISE_LEVELS_M.to_vec(),
                fraction: DEFAULT_MODEL_SENSED_FRACTION,
                accel_psd: 1.0,
            }),
            // Each stage keeps what the ones before it added.
            balance_worlds: worlds >= Worlds::Balanced,
            cvm_blend: worlds >= Worlds::Gated,
            position_loss: worlds >= Worlds::GatedPositions,
            exact_below_m: if worlds == Worlds::Calibrated {
                DEFAULT_MODEL_EXACT_BELOW_M
            } else {
                0.0
            },
            calibrate_steps: worlds == Worlds::Calibrated,
            ..TrainOptions::paper(
                train_sets.to_vec(),
                valid_sets.to_vec(),
                kind,
                dir.to_path_buf(),
            )
        };
        train(&options).map(|_| ())
    };
    let stage = |kind: ModelKind, dir: &Path, lr: f64, seed: u64, init: Init| {
        stage_on(
            kind,
            dir,
            lr,
            seed,
            init,
            &train_sets,
            &valid_sets,
            Worlds::One,
        )
    };
    let query_dir = models.join("query-only");
    stage(ModelKind::QueryOnly, &query_dir, 1e-3, seed, Init::Random)?;
    let from_query_only = models.join("interaction-from-query-only");
    stage(
        ModelKind::Interaction,
        &from_query_only,
        3e-4,
        seed.wrapping_add(2),
        Init::QueryOnly(query_dir.clone()),
    )?;
    // The default: the model above told its world and trained over all of them.
    let with_plant = |sets: &[PathBuf]| -> Vec<PathBuf> {
        sets.iter()
            .cloned()
            .chain(sets.iter().map(|p| {
                p.with_file_name(format!(
                    "{}-d4.npz",
                    p.file_stem()
                        .map_or_else(String::new, |s| s.to_string_lossy().into_owned())
                ))
            }))
            .collect()
    };
    let conditioned = models.join("interaction-conditioned-mse");
    stage_on(
        ModelKind::Interaction,
        &conditioned,
        3e-4,
        seed.wrapping_add(3),
        Init::Weights(from_query_only.join("model.safetensors")),
        &with_plant(&train_sets),
        &with_plant(&valid_sets),
        Worlds::All,
    )?;
    // Then each window's error relative to that model's in its world, so that the true-state
    // windows count as much as the sensed ones (`swarmcast_learn::balance`); then with the
    // constant-velocity gate; then on the predicted positions; last with near-exact estimates
    // read as true states and the per-step blend with constant velocity fitted.
    let mut parent = conditioned;
    for (name, worlds, offset) in [
        ("interaction-conditioned-balanced", Worlds::Balanced, 4),
        ("interaction-conditioned-gated", Worlds::Gated, 5),
        (
            "interaction-conditioned-positions",
            Worlds::GatedPositions,
            6,
        ),
        ("interaction-conditioned", Worlds::Calibrated, 7),
    ] {
        let dir = models.join(name);
        stage_on(
            ModelKind::Interaction,
            &dir,
            3e-4,
            seed.wrapping_add(offset),
            Init::Weights(parent.join("model.safetensors")),
            &with_plant(&train_sets),
            &with_plant(&valid_sets),
            worlds,
        )?;
        parent = dir;
    }
    let default = parent;
    let first = models.join("interaction-stage1");
    let second = models.join("interaction-stage2");
    stage(ModelKind::Interaction, &first, 1e-3, seed, Init::Random)?;
    stage(
        ModelKind::Interaction,
        &second,
        1e-4,
        seed.wrapping_add(1),
        Init::Weights(first.join("model.safetensors")),
    )?;
    let chosen = models.join("interaction");
    let options = crate::selection::SelectOptions {
        instances,
        seed: seed.wrapping_add(1),
        ..crate::selection::SelectOptions::new([first, second], valid_sets)
    };
    let selection = crate::selection::select_average(&options, &chosen, progress)?;
    Ok(Retrained {
        interaction: chosen,
        query_only: query_dir,
        default,
        selection: Some(crate::selection::selection_table(&selection)),
    })
}

/// The position noise levels (m) the default model's sensed training segments draw from: exact
/// positions seen through the filter (0.1 mm) up to 4 cm.
pub const DEFAULT_MODEL_NOISE_LEVELS_M: [f64; 6] = [1e-4, 0.002, 0.005, 0.01, 0.02, 0.04];
/// The noise (m) up to which the default model reads the filter's estimates as the true states
/// (`swarmcast_lstm::ConditionScale::exact_below_m`).
pub const DEFAULT_MODEL_EXACT_BELOW_M: f64 = 5e-4;
/// The share of the default model's training segments whose inputs are sensed.
pub const DEFAULT_MODEL_SENSED_FRACTION: f64 = 0.6;

/// The worlds a training stage of `retrain` learns, in the order of the default's stages (each
/// adds to the one before it).
#[cfg(feature = "learn")]
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Worlds {
    /// True states of the data sets' own plant; an unconditioned model.
    One,
    /// Every world, told to a conditioned model; mean squared error.
    All,
    /// Every world, each window's error relative to the starting model's in its world.
    Balanced,
    /// As `Balanced`, with the constant-velocity gate (`TrainOptions::cvm_blend`).
    Gated,
    /// As `Gated`, the loss on the predicted positions (`TrainOptions::position_loss`).
    GatedPositions,
    /// As `GatedPositions`, near-exact estimates read as true states
    /// (`TrainOptions::exact_below_m`) and the step calibration fitted at the end
    /// (`TrainOptions::calibrate_steps`).
    Calibrated,
}

/// Where a training stage of `retrain` starts.
#[cfg(feature = "learn")]
enum Init {
    Random,
    /// An interaction model from this query-only model folder.
    QueryOnly(PathBuf),
    /// These weights (fine-tuning).
    Weights(PathBuf),
}

#[cfg(not(feature = "learn"))]
fn retrain(_: &Path, _: u64, _: u64, _: bool, _: &dyn Progress) -> Result<Retrained> {
    Err(swarmcast_eval::error::bad_option(
        "retrain",
        "needs the `learn` cargo feature, which this build lacks",
    ))
}
