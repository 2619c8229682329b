//! End-to-end tests of the `swarmcast` binary in a temporary folder.

use std::path::Path;
use std::process::Command;

fn swarmcast(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("binary runs")
}

mod common;
use common::PAIR;

#[test]
fn run_writes_the_three_outputs() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("pair.toml"), PAIR).unwrap();
    let out = swarmcast(
        &[
            "run",
            "--scenario",
            "pair.toml",
            "--planner",
            "go-to-goal",
            "--out",
            "ep",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["episode.npz", "metrics.json", "trajectories.png"] {
        let meta = std::fs::metadata(dir.path().join("ep").join(f)).unwrap();
        assert!(meta.len() > 100, "{f} too small");
    }
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("ep/metrics.json")).unwrap())
            .unwrap();
    assert_eq!(metrics["collision"], false);
    assert_eq!(metrics["robots"][0]["reached"], true);
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path().join("ep"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".swarmcast-"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn evaluate_writes_summary_with_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    let out = swarmcast(
        &[
            "evaluate",
            "--scenario",
            "symmetric-swap",
            "random-moving",
            "--planner",
            "go-to-goal",
            "--instances",
            "3",
            "--out",
            "ev",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("ev/summary.json")).unwrap())
            .unwrap();
    let rows = summary.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for row in rows {
        for key in [
            "scenario",
            "planner",
            "instances",
            "collision_instances",
            "timeouts",
            "solver_failures",
            "length_m",
            "duration_s",
            "speed_mps",
            "min_separation_m",
            "step_time_ms",
        ] {
            assert!(row.get(key).is_some(), "missing {key}");
        }
        assert_eq!(row["instances"], 3);
    }
    // Symmetric swap without avoidance: every instance collides at the centre.
    assert_eq!(rows[0]["collision_instances"], 3);
    let md = std::fs::read_to_string(dir.path().join("ev/summary.md")).unwrap();
    assert!(
        md.contains("| symmetric-swap | go-to-goal | 3 | 3 |"),
        "{md}"
    );
}

#[test]
fn rnn_planner_with_the_shipped_model_swaps_two_robots() {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/interaction");
    let dir = tempfile::tempdir().unwrap();
    let pair = r#"
name = "offset-swap"
time_limit_s = 15.0
[[robots]]
start_m = [-2.5, 0.5, 1.2]
goal_m = [2.5, 0.5, 1.2]
[[robots]]
start_m = [2.5, -0.5, 1.3]
goal_m = [-2.5, -0.5, 1.3]
[[robots]]
start_m = [0.0, 3.5, 1.5]
goal_m = [0.0, -3.5, 1.5]
"#;
    std::fs::write(dir.path().join("swap.toml"), pair).unwrap();
    let out = swarmcast(
        &[
            "run",
            "--scenario",
            "swap.toml",
            "--planner",
            "rnn",
            "--model",
            model.to_str().unwrap(),
            "--out",
            "ep",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("ep/metrics.json")).unwrap())
            .unwrap();
    assert_eq!(metrics["collision"], false, "{metrics}");
    assert_eq!(metrics["timeout"], false, "{metrics}");
    for r in metrics["robots"].as_array().unwrap() {
        assert_eq!(r["reached"], true);
    }
    // A wrong-shape model is refused with exit code 2 and the file named.
    let bad = dir.path().join("bad-model");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::copy(
        model.join("model.safetensors"),
        bad.join("model.safetensors"),
    )
    .unwrap();
    let config = std::fs::read_to_string(model.join("config.json"))
        .unwrap()
        .replace("\"decoder_hidden\": 128", "\"decoder_hidden\": 64");
    std::fs::write(bad.join("config.json"), config).unwrap();
    let out = swarmcast(
        &[
            "run",
            "--scenario",
            "swap.toml",
            "--planner",
            "rnn",
            "--model",
            bad.to_str().unwrap(),
            "--out",
            "ep2",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("model.safetensors"));
}

#[test]
fn sharded_generation_merges_into_the_unsharded_data_set() {
    let dir = tempfile::tempdir().unwrap();
    let common = [
        "generate",
        "--robots",
        "3",
        "--obstacles",
        "1",
        "--steps",
        "240",
        "--segment-steps",
        "80",
        "--seed",
        "4",
        // Plans at every 7th frame of the whole set: the shards' frames must be renumbered.
        "--log-plans",
        "7",
    ];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = common
            .iter()
            .copied()
            .chain(extra.iter().copied())
            .collect();
        let out = swarmcast(&args, dir.path());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(&["--out", "full.npz"]);
    run(&["--shard", "0/2", "--out", "a.npz"]);
    run(&["--shard", "1/2", "--out", "b.npz"]);
    let out = swarmcast(
        &["merge", "b.npz", "a.npz", "--out", "merged.npz"],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let full = swarmcast_data::dataset::DemoLog::read(&dir.path().join("full.npz")).unwrap();
    let merged = swarmcast_data::dataset::DemoLog::read(&dir.path().join("merged.npz")).unwrap();
    assert_eq!(full.frames(), 3 * 81);
    assert_eq!(
        full, merged,
        "shards merged in any order equal the single run"
    );
    // Every 7th frame of the whole set but a segment's last (nothing is planned from it: frame
    // 161) holds the team's plan, whose first stage is the next frame's position (ideal plant).
    let plans = full.plans.as_ref().unwrap();
    let expected: Vec<i64> = (0..3 * 81)
        .step_by(7)
        .filter(|k| (k + 1) % 81 != 0)
        .map(|k| k as i64)
        .collect();
    assert_eq!(plans.frames.to_vec(), expected);
    for (row, &k) in plans.frames.iter().enumerate() {
        let next = k as usize + 1;
        if next < full.frames() && full.segment[next] == full.segment[k as usize] {
            for i in 0..3 {
                for d in 0..3 {
                    assert_eq!(plans.positions[[row, i, 0, d]], full.position[[next, i, d]]);
                }
            }
        }
    }
    // Merging a shard twice is refused.
    let out = swarmcast(
        &["merge", "a.npz", "a.npz", "--out", "twice.npz"],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    // A truncated data set is refused with its name.
    let bytes = std::fs::read(dir.path().join("a.npz")).unwrap();
    std::fs::write(dir.path().join("cut.npz"), &bytes[..bytes.len() / 2]).unwrap();
    let out = swarmcast(&["merge", "cut.npz", "b.npz", "--out", "x.npz"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cut.npz"));
}

#[cfg(feature = "learn")]
#[test]
fn average_of_the_shipped_model_with_itself_and_bad_weights() {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/interaction");
    let model = model.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = swarmcast(
        &["average", "--model", model, model, "--out", "avg"],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("0.5 ×"), "{stdout}");
    // The new config records its parents and their weights.
    let config: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("avg/config.json")).unwrap())
            .unwrap();
    assert_eq!(config["training"]["averaged"][0]["weight"], 0.5);
    assert!(dir.path().join("avg/model.safetensors").exists());
    let out = swarmcast(
        &[
            "average", "--model", model, model, "--weight", "0.5", "0.6", "--out", "bad",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--weight") && stderr.contains("1.1"),
        "{stderr}"
    );
    assert!(!dir.path().join("bad").exists());
}

/// The whole `--retrain` pipeline in its smoke-test size: data, the three models in their stages,
/// the choice among the interaction stages' averages, and every table of the report. Slow tier
/// (about 3 minutes on 2 cores): run before each release with `-- --ignored`.
#[cfg(feature = "learn")]
#[test]
#[ignore = "slow tier: cargo test --release --workspace --all-features -- --ignored"]
fn quick_retrain_runs_the_whole_pipeline() {
    let dir = tempfile::tempdir().unwrap();
    let out = swarmcast(
        &[
            "reproduce",
            "--quick",
            "--retrain",
            "--instances",
            "1",
            "--out",
            "r",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = dir.path().join("r");
    for model in [
        "query-only",
        "interaction-from-query-only",
        "interaction-conditioned",
        "interaction-stage1",
        "interaction-stage2",
        "interaction",
    ] {
        assert!(
            r.join("models")
                .join(model)
                .join("model.safetensors")
                .exists(),
            "{model}"
        );
    }
    // The default's last stage: near-exact estimates read as true states, the step blend fitted.
    let default: serde_json::Value = serde_json::from_slice(
        &std::fs::read(r.join("models/interaction-conditioned/config.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(default["conditioning"]["exact_below_m"], 5e-4);
    assert_eq!(
        default["step_calibration"]["coefficients"]
            .as_array()
            .unwrap()
            .len(),
        20
    );
    let chosen: serde_json::Value = serde_json::from_slice(
        &std::fs::read(r.join("models/interaction/selection.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(chosen["candidates"].as_array().unwrap().len(), 5);
    let report = std::fs::read_to_string(r.join("report.md")).unwrap();
    for section in [
        "## Model selection (retrained)",
        "## Table I",
        "## Table II",
        "## Fig. 4",
        "## Computation time",
    ] {
        assert!(report.contains(section), "{section}");
    }
    assert!(report.contains("(chosen)"));
    // Table I's RNN team is also compared with the centralized planner in a shuffled order.
    assert!(report.contains("order = \"shuffled\""), "{report}");
    let shuffled: serde_json::Value =
        serde_json::from_slice(&std::fs::read(r.join("table1_centralized_shuffled.json")).unwrap())
            .unwrap();
    assert_eq!(shuffled.as_array().unwrap().len(), 4, "{shuffled}");
    // The non-ideal plant's table carries the plant-matched team with the latency tube.
    assert!(report.contains("… with tube"), "{report}");
    let plant: serde_json::Value =
        serde_json::from_slice(&std::fs::read(r.join("table1_plant.json")).unwrap()).unwrap();
    assert_eq!(
        plant["plant_matched_model_latency_tube"]
            .as_array()
            .unwrap()
            .len(),
        4
    );
}

#[test]
fn compensated_cvm_pair_reaches_its_goals_under_latency() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("pair.toml"), PAIR).unwrap();
    let out = swarmcast(
        &[
            "run",
            "--scenario",
            "pair.toml",
            "--planner",
            "cvm",
            "--command-delay",
            "4",
            "--compensate-latency",
            "--out",
            "ep",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("ep/metrics.json")).unwrap())
            .unwrap();
    assert_eq!(metrics["planner"], "cvm (latency-compensated)");
    assert_eq!(metrics["collision"], false);
    assert_eq!(metrics["timeout"], false);
}

#[test]
fn planner_settings_come_from_the_scenario_or_a_file_and_bad_ones_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let tuned =
        format!("{PAIR}[planner.mpc]\nhorizon = 10\n[planner.mpc.weights]\ngoal_terminal = 2.0\n");
    std::fs::write(dir.path().join("tuned.toml"), &tuned).unwrap();
    std::fs::write(dir.path().join("pair.toml"), PAIR).unwrap();
    let run = |args: &[&str]| swarmcast(args, dir.path());
    let duration = |dir_name: &str| {
        let metrics: serde_json::Value = serde_json::from_slice(
            &std::fs::read(dir.path().join(dir_name).join("metrics.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(metrics["collision"], false);
        metrics["robots"][0]["duration_s"].as_f64().unwrap()
    };
    for (scenario, out_dir) in [("tuned.toml", "ep"), ("pair.toml", "ep-default")] {
        let out = run(&[
            "run",
            "--scenario",
            scenario,
            "--planner",
            "cvm",
            "--out",
            out_dir,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // The table's settings took effect: a weaker goal pull over a shorter horizon flies slower.
    let (tuned_s, default_s) = (duration("ep"), duration("ep-default"));
    assert!(tuned_s > default_s + 0.05, "{tuned_s} vs {default_s}");
    let bad = tuned.replace("horizon = 10", "horizon = 0");
    std::fs::write(dir.path().join("bad.toml"), bad).unwrap();
    let out = run(&[
        "run",
        "--scenario",
        "bad.toml",
        "--planner",
        "cvm",
        "--out",
        "ep2",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.toml") && stderr.contains("planner.mpc.horizon"),
        "{stderr}"
    );
    assert!(!dir.path().join("ep2").exists());
    // A separate planner file with a misspelt field.
    std::fs::write(dir.path().join("mpc.toml"), "[mpc]\nhorizn = 15\n").unwrap();
    let out = run(&[
        "run",
        "--scenario",
        "pair.toml",
        "--planner",
        "cvm",
        "--planner-config",
        "mpc.toml",
        "--out",
        "ep3",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("mpc.toml") && stderr.contains("horizn"),
        "{stderr}"
    );
}

#[test]
fn counts_are_refused_where_they_mean_nothing_and_shipped_models_load_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = swarmcast(
        &[
            "run",
            "--scenario",
            "symmetric-swap",
            "--planner",
            "cvm",
            "--robots",
            "8",
            "--out",
            "ep",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--robots"));
    let out = swarmcast(
        &[
            "run",
            "--scenario",
            "random-goals",
            "--planner",
            "cvm",
            "--robots",
            "0",
            "--out",
            "ep",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    let out = swarmcast(
        &[
            "run",
            "--scenario",
            "pairwise-swap",
            "--planner",
            "rnn",
            "--model",
            "interaction",
            "--out",
            "ep",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The printed table and metrics.json name the model flown.
    assert!(String::from_utf8_lossy(&out.stdout).contains("model interaction"));
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("ep/metrics.json")).unwrap())
            .unwrap();
    assert_eq!(metrics["planner"], "rnn");
    assert_eq!(metrics["model"], "interaction");
    // A typo of a shipped name that is no folder either: exit 2, the shipped names listed.
    let out = swarmcast(
        &[
            "run",
            "--scenario",
            "pairwise-swap",
            "--planner",
            "rnn",
            "--model",
            "interacton",
            "--out",
            "ep2",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("interacton") && stderr.contains("interaction-conditioned, interaction"),
        "{stderr}"
    );
}

#[test]
fn soak_streams_one_line_per_window_and_checks_its_flags() {
    let dir = tempfile::tempdir().unwrap();
    let out = swarmcast(
        &[
            "soak",
            "--planner",
            "cvm",
            "--steps",
            "400",
            "--window",
            "100",
            "--out",
            "s",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines = std::fs::read_to_string(dir.path().join("s/soak.jsonl")).unwrap();
    let windows: Vec<serde_json::Value> = lines
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(windows.len(), 4);
    assert_eq!(windows[3]["steps"], serde_json::json!([300, 400]));
    assert!(windows.iter().all(|w| w["contacts"].is_array()));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s/soak.json")).unwrap())
            .unwrap();
    assert_eq!(summary["steps"], 400);
    assert_eq!(summary["windows"], 4);
    assert_eq!(summary["collision_events"], serde_json::json!([0, 0]));
    assert!(summary["goals_reached"].as_u64().unwrap() > 0);
    assert!(summary["min_separation_m"].as_f64().unwrap() > 0.8);
    // The results page carries the exact command, the commit, the date and the machine.
    let page = std::fs::read_to_string(dir.path().join("s/soak.md")).unwrap();
    assert!(page.starts_with("# Soak"), "{page}");
    assert!(
        page.contains(
            "| command | `swarmcast soak --planner cvm --steps 400 --window 100 --out s` |"
        ),
        "{page}"
    );
    for row in [
        "| commit | `",
        "| date | 20",
        "| machine | ",
        "| steps (simulated time) | 400 (",
    ] {
        assert!(page.contains(row), "{row} in {page}");
    }
    // Ranges are checked before anything runs.
    let bad = swarmcast(
        &["soak", "--steps", "100", "--window", "200", "--out", "b"],
        dir.path(),
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--window"));
    assert!(!dir.path().join("b/soak.json").exists());
}

/// `evaluate --shard i/n` runs every n-th episode; `merge` of the shard folders writes the
/// unsharded run's summary and episodes (timings aside, which no two runs share), and refuses an
/// incomplete set.
#[test]
fn sharded_evaluation_merges_into_the_unsharded_summary() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "evaluate",
            "--scenario",
            "symmetric-swap",
            "random-moving",
            "--planner",
            "go-to-goal",
            "cvm",
            "--instances",
            "2",
            "--seed",
            "4",
        ];
        args.extend_from_slice(extra);
        let out = swarmcast(&args, dir.path());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(&["--out", "whole"]);
    for i in 0..3 {
        run(&["--shard", &format!("{i}/3"), "--out", &format!("part{i}")]);
    }
    let merged = swarmcast(
        &["merge", "part0", "part1", "part2", "--out", "joined"],
        dir.path(),
    );
    assert!(
        merged.status.success(),
        "{}",
        String::from_utf8_lossy(&merged.stderr)
    );
    let read = |path: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.path().join(path)).unwrap()).unwrap()
    };
    let without_timings = |mut v: serde_json::Value| {
        for row in v.as_array_mut().unwrap() {
            let row = row.as_object_mut().unwrap();
            for key in ["step_time_ms", "prediction_time_ms", "solve_time_ms"] {
                row.remove(key);
            }
        }
        v
    };
    let whole = without_timings(read("whole/summary.json"));
    assert_eq!(whole.as_array().unwrap().len(), 4);
    assert_eq!(whole, without_timings(read("joined/summary.json")));
    assert_eq!(
        without_timings(read("whole/episodes.json")),
        without_timings(read("joined/episodes.json"))
    );
    // A shard missing is named, and nothing is written.
    let short = swarmcast(&["merge", "part0", "part2", "--out", "short"], dir.path());
    assert_eq!(short.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&short.stderr).contains("shards"),
        "{}",
        String::from_utf8_lossy(&short.stderr)
    );
    assert!(!dir.path().join("short").exists());
    // The Slurm job-array script, here without Slurm: the same shards one after another.
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/slurm-evaluate.sh");
    let slurm = Command::new("bash")
        .arg(script)
        .env("OUT", dir.path().join("slurm"))
        .env("SHARDS", "2")
        .env("SWARMCAST", env!("CARGO_BIN_EXE_swarmcast"))
        .env(
            "EVALUATE_ARGS",
            "--scenario symmetric-swap random-moving --planner go-to-goal cvm --instances 2 --seed 4",
        )
        .env("PATH", "/usr/bin:/bin") // no `sbatch` here, whatever the machine has
        .current_dir(dir.path())
        .output()
        .expect("bash runs");
    assert!(
        slurm.status.success(),
        "{}",
        String::from_utf8_lossy(&slurm.stderr)
    );
    assert_eq!(whole, without_timings(read("slurm/merged/summary.json")));
}

/// A copy of the binary alone in a folder of its own, where no `swarmcast-ros` is beside it.
fn lone_binary(dir: &Path) -> std::path::PathBuf {
    let exe = dir.join("swarmcast");
    std::fs::copy(env!("CARGO_BIN_EXE_swarmcast"), &exe).unwrap();
    exe
}

/// Runs a command whose executable was just written, retrying while the kernel calls it busy:
/// a child that another test's thread forked meanwhile holds the file open until it execs.
fn output_of_fresh_executable(command: &mut Command) -> std::process::Output {
    for _ in 0..100 {
        match command.output() {
            Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy => {
                std::thread::sleep(std::time::Duration::from_millis(20))
            }
            other => return other.expect("the copied binary runs"),
        }
    }
    panic!("the copied binary stayed busy for 2 s");
}

#[test]
fn a_robot_bus_command_without_swarmcast_ros_says_how_to_install_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = output_of_fresh_executable(
        Command::new(lone_binary(dir.path()))
            .args(["arena", "--scenario", "symmetric-swap", "--out", "o"])
            .env("PATH", dir.path())
            .current_dir(dir.path()),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("cargo install --path crates/ros"), "{err}");
    assert!(!dir.path().join("o").exists());
}

#[cfg(unix)]
#[test]
fn a_robot_bus_command_runs_swarmcast_ros_beside_the_binary_with_the_same_arguments() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let exe = lone_binary(dir.path());
    // A stand-in that records its arguments and exits with a code of its own.
    let ros = dir.path().join("swarmcast-ros");
    std::fs::write(&ros, "#!/bin/sh\nprintf '%s|' \"$@\" > args.txt\nexit 7\n").unwrap();
    std::fs::set_permissions(&ros, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = output_of_fresh_executable(
        Command::new(exe)
            .args(["--force", "launch", "--scenario", "a b", "--lockstep"])
            .current_dir(dir.path()),
    );
    assert_eq!(out.status.code(), Some(7), "{out:?}");
    let args = std::fs::read_to_string(dir.path().join("args.txt")).unwrap();
    assert_eq!(args, "--force|launch|--scenario|a b|--lockstep|");
}
