//! The bad-input suite: every malformed input the robustness issue lists (and a few more) is
//! refused with exit code 2 and a one-line message naming the file and field (or the flag), and
//! leaves no output behind. Each case runs in its own empty folder holding only its inputs.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use swarmcast_data::dataset::DemoLog;

mod common;
use common::PAIR;
#[path = "common/suite.rs"]
mod suite;
use suite::{case, files_below, Case};

fn shipped_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../lstm/models/interaction")
}

impl Case {
    fn scenario(self, text: String) -> Self {
        self.file("s.toml", text)
    }

    fn model(mut self, dir: &str, config: serde_json::Value, weights: Vec<u8>) -> Self {
        self.files.push((
            format!("{dir}/config.json"),
            serde_json::to_vec(&config).unwrap(),
        ));
        self.files
            .push((format!("{dir}/model.safetensors"), weights));
        self
    }
}

/// The shipped weights with one entry of the first tensor set to NaN.
fn weights_with_a_nan() -> Vec<u8> {
    let mut bytes = std::fs::read(shipped_model().join("model.safetensors")).unwrap();
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + header_len]).unwrap();
    let (_, tensor) = header
        .as_object()
        .unwrap()
        .iter()
        .find(|(name, _)| *name != "__metadata__")
        .unwrap();
    let start = 8 + header_len + tensor["data_offsets"][0].as_u64().unwrap() as usize;
    bytes[start..start + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    bytes
}

fn shipped_config_with(field: &str, value: serde_json::Value) -> serde_json::Value {
    let text = std::fs::read_to_string(shipped_model().join("config.json")).unwrap();
    let mut config: serde_json::Value = serde_json::from_str(&text).unwrap();
    config[field] = value;
    config
}

fn with_obstacle(motion: &str) -> String {
    format!(
        "{PAIR}\n[[obstacles]]\nposition_m = [0.0, 3.0, 0.9]\nvelocity_mps = [0.5, 0.0, 0.0]\n\
         motion = {{ type = \"constant-velocity\", {motion} }}\n"
    )
}

fn with_line(line: &str) -> String {
    PAIR.replace(
        "time_limit_s = 12.0",
        &format!("time_limit_s = 12.0\n{line}"),
    )
}

/// A data set whose segments (20 frames) are all shorter than a training window (40).
fn short_segments_dataset(exe: &Path) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let status = Command::new(exe)
        .args(["generate", "--robots", "3", "--steps", "60"])
        .args(["--segment-steps", "20", "--out", "d.npz"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(status.status.success(), "{status:?}");
    std::fs::read(dir.path().join("d.npz")).unwrap()
}

/// A small data set from the binary, as bytes.
fn small_dataset(exe: &Path) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let status = Command::new(exe)
        .args([
            "generate",
            "--robots",
            "3",
            "--obstacles",
            "1",
            "--steps",
            "60",
        ])
        .args(["--segment-steps", "60", "--out", "d.npz"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(status.status.success(), "{status:?}");
    std::fs::read(dir.path().join("d.npz")).unwrap()
}

fn dataset_with_nan_obstacle(data: &[u8]) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.npz");
    std::fs::write(&path, data).unwrap();
    let mut log = DemoLog::read(&path).unwrap();
    log.obstacle_position[[3, 0, 1]] = f32::NAN;
    log.write(&path).unwrap();
    std::fs::read(&path).unwrap()
}

/// The data set with logged plans whose frames run backwards.
fn dataset_with_unordered_plans(data: &[u8]) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.npz");
    std::fs::write(&path, data).unwrap();
    let mut log = DemoLog::read(&path).unwrap();
    log.plans = Some(swarmcast_data::dataset::LoggedPlans {
        frames: ndarray::Array1::from(vec![5i64, 2]),
        positions: ndarray::Array4::zeros((2, log.robots(), 20, 3)),
    });
    log.write(&path).unwrap();
    std::fs::read(&path).unwrap()
}

fn cases(exe: &Path) -> Vec<Case> {
    let run = "run --scenario s.toml --planner cvm --out out";
    let data = small_dataset(exe);
    let shipped_weights = std::fs::read(shipped_model().join("model.safetensors")).unwrap();
    let shipped_config: serde_json::Value =
        serde_json::from_slice(&std::fs::read(shipped_model().join("config.json")).unwrap())
            .unwrap();
    let train = "train --data d.npz --valid d.npz --set windows_per_epoch=8 --set valid_windows=8 \
                 --out out";
    vec![
        // Scenario values that used to pass validation and fail later.
        case(
            "obstacle noise inf",
            run,
            &["s.toml", "obstacles[0].motion"],
        )
        .scenario(with_obstacle("noise_std_mps = inf")),
        case(
            "obstacle max speed inf",
            run,
            &["s.toml", "obstacles[0].motion"],
        )
        .scenario(with_obstacle("max_speed_mps = inf")),
        case(
            "obstacle noise nan",
            run,
            &["s.toml", "obstacles[0].motion"],
        )
        .scenario(with_obstacle("noise_std_mps = nan")),
        case(
            "plant noise 1e200",
            &format!("{run} --velocity-noise 1e200"),
            &["--velocity-noise"],
        )
        .scenario(PAIR.to_string()),
        case(
            "plant noise in the file",
            run,
            &["s.toml", "plant.velocity_noise_std_mps"],
        )
        .scenario(format!("{PAIR}\n[plant]\nvelocity_noise_std_mps = 1e200\n")),
        case(
            "respawn look-ahead nan",
            run,
            &["s.toml", "obstacle_respawn_lookahead_s"],
        )
        .scenario(with_line("obstacle_respawn_lookahead_s = nan")),
        case(
            "right-hand turn setting of 2 rad",
            &format!("{run} --set planner.guide.right_hand_turn_rad=2"),
            &["--set planner.guide.right_hand_turn_rad", "π/2"],
        )
        .scenario(PAIR.to_string()),
        case(
            "respawn look-ahead setting",
            &format!("{run} --set obstacle_respawn_lookahead_s=20"),
            &["--set obstacle_respawn_lookahead_s", "[0, 10]"],
        )
        .scenario(PAIR.to_string()),
        case(
            "a setting of a field that does not exist",
            &format!("{run} --set sensing.dropout=0.1"),
            &["--set sensing.dropout", "unknown field"],
        )
        .scenario(PAIR.to_string()),
        case(
            "a setting without a value",
            &format!("{run} --set sensing.dropout_probability"),
            &["--set", "KEY=VALUE"],
        )
        .scenario(PAIR.to_string()),
        case(
            "a setting of the wrong type",
            &format!("{run} --set planner.mpc.horizon=long"),
            &["--set planner.mpc.horizon", "invalid type"],
        )
        .scenario(PAIR.to_string()),
        case("dt 1e-300", run, &["s.toml", "dt_s"]).scenario(with_line("dt_s = 1e-300")),
        case("dt 5 s", run, &["s.toml", "dt_s"]).scenario(with_line("dt_s = 5.0")),
        case("huge time limit", run, &["s.toml", "time_limit_s"])
            .scenario(PAIR.replace("12.0", "1e12")),
        case("four-element goal", run, &["s.toml", "goal_m", "3 numbers"]).scenario(PAIR.replacen(
            "goal_m = [2.0, 0.0, 1.2]",
            "goal_m = [2.0, 0.0, 1.2, 4.0]",
            1,
        )),
        case(
            "goal outside the world",
            run,
            &["s.toml", "robots[1].goal_m"],
        )
        .scenario(PAIR.replace("goal_m = [2.0, 2.0, 1.2]", "goal_m = [2.0, 2.0, 9.0]")),
        case("unknown field", run, &["s.toml", "time_limit"])
            .scenario(PAIR.replace("time_limit_s", "time_limit")),
        case("malformed TOML", run, &["s.toml", "line"]).scenario(PAIR.replace(']', "")),
        case("no robots", run, &["s.toml", "robots"])
            .scenario("name = \"empty\"\ntime_limit_s = 5.0\nrobots = []\n".to_string()),
        case("missing scenario file", run, &["s.toml"]),
        case("negative margin", run, &["s.toml", "safety_margin_m"])
            .scenario(format!("{PAIR}\n[planner.mpc]\nsafety_margin_m = -0.1\n")),
        case(
            "closing-speed margin of 1e9 s",
            run,
            &["s.toml", "closing_speed_margin_s"],
        )
        .scenario(format!(
            "{PAIR}\n[planner.mpc]\nclosing_speed_margin_s = 1e9\n"
        )),
        case(
            "softened refinement weights of 0",
            run,
            &["s.toml", "refine_penalty_scale"],
        )
        .scenario(format!(
            "{PAIR}\n[planner.mpc]\nrefine_penalty_scale = 0.0\n"
        )),
        case(
            "margin growth of 5 m/s",
            run,
            &["s.toml", "margin_growth_mps"],
        )
        .scenario(format!("{PAIR}\n[planner.mpc]\nmargin_growth_mps = 5.0\n")),
        case(
            "a right-hand turn of 90°",
            run,
            &["s.toml", "right_hand_turn_rad"],
        )
        .scenario(format!("{PAIR}\n[planner.guide]\nright_hand_turn_rad = 1.5708\n")),
        case(
            "10,000 Gauss-Newton steps",
            run,
            &["s.toml", "gauss_newton_steps"],
        )
        .scenario(format!(
            "{PAIR}\n[planner.mpc]\ngauss_newton_steps = 10000\n"
        )),
        case(
            "negative gradient tolerance",
            run,
            &["s.toml", "gradient_tolerance"],
        )
        .scenario(format!(
            "{PAIR}\n[planner.mpc]\ngradient_tolerance = -1e-3\n"
        )),
        case(
            "filter density 0 in the file",
            run,
            &["s.toml", "sensing.filter_accel_psd"],
        )
        .scenario(format!("{PAIR}\n[sensing]\nfilter_accel_psd = 0.0\n")),
        case(
            "filter density nan on the command line",
            &format!("{run} --set sensing.filter_accel_psd=nan"),
            &["--set sensing.filter_accel_psd"],
        )
        .scenario(PAIR.to_string()),
        // Counts that used to loop for ever or mean nothing.
        case(
            "80 random-goals robots",
            "run --scenario random-goals --robots 80 --planner cvm --out out",
            &["--robots"],
        ),
        case(
            "10000 random-goals robots",
            "run --scenario random-goals --robots 10000 --planner cvm --out out",
            &["--robots"],
        ),
        case(
            "10000 obstacles",
            "run --scenario random-goals --obstacles 10000 --planner cvm --out out",
            &["--obstacles"],
        ),
        case(
            "generate 1000 robots",
            "generate --robots 1000 --steps 10 --out d.npz",
            &["--robots"],
        ),
        case(
            "plans of a decentralized demonstrator",
            "generate --robots 3 --steps 10 --planner cvm --log-plans 5 --out d.npz",
            &["--log-plans"],
        ),
        case(
            "a model for the centralized demonstrator",
            "generate --robots 3 --steps 10 --model interaction --out d.npz",
            &["--model"],
        ),
        case(
            "unknown demonstrator",
            "generate --robots 3 --steps 10 --planner nope --out d.npz",
            &["--planner"],
        ),
        case(
            "goal height above the region",
            "generate --robots 3 --steps 10 --set goal_height_m=2.5 --out d.npz",
            &["--set goal_height_m"],
        ),
        case(
            "goal height in a scenario file",
            "run --scenario s.toml --planner cvm --out out",
            &["s.toml", "goal_height_m"],
        )
        .scenario(with_line("goal_height_m = -1.0")),
        case(
            "zero robots",
            "evaluate --scenario random-goals --robots 0 --planner cvm --out out",
            &["--robots"],
        ),
        case(
            "robots for a file",
            "run --scenario s.toml --robots 5 --planner cvm --out out",
            &["--robots"],
        )
        .scenario(PAIR.to_string()),
        case(
            "u64::MAX instances",
            "evaluate --scenario symmetric-swap --planner cvm --instances 18446744073709551615 \
             --out out",
            &["--instances"],
        ),
        case(
            "unknown scenario name",
            "run --scenario pair-swap --planner go-to-goal --out out",
            &["pair-swap"],
        ),
        case(
            "negative plant noise",
            &format!("{run} --velocity-noise -0.1"),
            &["--velocity-noise"],
        )
        .scenario(PAIR.to_string()),
        case(
            "unknown planner",
            "run --scenario symmetric-swap --planner magic --out out",
            &["--planner"],
        ),
        // Models.
        case(
            "history 1e12",
            "run --scenario symmetric-swap --planner rnn --model m --out out",
            &["m/config.json", "history"],
        )
        .model(
            "m",
            shipped_config_with("history", serde_json::json!(1_000_000_000_000u64)),
            shipped_weights.clone(),
        ),
        case(
            "horizon 1e12",
            "run --scenario symmetric-swap --planner rnn --model m --out out",
            &["m/config.json", "horizon"],
        )
        .model(
            "m",
            shipped_config_with("horizon", serde_json::json!(1_000_000_000_000u64)),
            shipped_weights.clone(),
        ),
        case(
            "a scaler feature of zero range",
            "run --scenario symmetric-swap --planner rnn --model m --out out",
            &["m/config.json", "scaler.query"],
        )
        .model(
            "m",
            {
                let mut config = shipped_config.clone();
                config["scaler"]["query"]["max"] = config["scaler"]["query"]["min"].clone();
                config
            },
            shipped_weights.clone(),
        ),
        case(
            "NaN weights",
            "run --scenario symmetric-swap --planner rnn --model m --out out",
            &["m/model.safetensors", "NaN"],
        )
        .model("m", shipped_config.clone(), weights_with_a_nan()),
        case(
            "truncated weights",
            "run --scenario symmetric-swap --planner rnn --model m --out out",
            &["m/model.safetensors"],
        )
        .model(
            "m",
            shipped_config.clone(),
            shipped_weights[..1000].to_vec(),
        ),
        case(
            "wrong-shape weights",
            "run --scenario symmetric-swap --planner rnn --model m --out out",
            &["m/model.safetensors"],
        )
        .model(
            "m",
            shipped_config_with(
                "architecture",
                serde_json::json!({"query_hidden": 32, "others_hidden": 64,
                                   "decoder_hidden": 128, "dense": 64}),
            ),
            shipped_weights.clone(),
        ),
        case(
            "average passes NaN on",
            "average --model m m --out out",
            &["m/model.safetensors", "NaN"],
        )
        .model("m", shipped_config.clone(), weights_with_a_nan()),
        // Training.
        case("batch 0", &format!("{train} --set batch=0"), &["--set batch"]).file("d.npz", data.clone()),
        case("epochs 0", &format!("{train} --epochs 0"), &["--epochs"]).file("d.npz", data.clone()),
        case("lr nan", &format!("{train} --lr nan"), &["--lr"]).file("d.npz", data.clone()),
        case(
            "input noise 0",
            &format!("{train} --input-noise 0"),
            &["--input-noise"],
        )
        .file("d.npz", data.clone()),
        case(
            "input noise fraction above 1",
            &format!("{train} --input-noise 0.02 --input-noise-fraction 1.5"),
            &["--input-noise-fraction"],
        )
        .file("d.npz", data.clone()),
        case(
            "init from NaN weights",
            &format!("{train} --epochs 1 --init-from m/model.safetensors"),
            &["m/model.safetensors", "NaN"],
        )
        .file("d.npz", data.clone())
        .model("m", shipped_config.clone(), weights_with_a_nan()),
        case(
            "init-query-from an interaction model",
            &format!("{train} --epochs 1 --init-query-from m"),
            &["m/config.json", "`kind`"],
        )
        .file("d.npz", data.clone())
        .model("m", shipped_config.clone(), shipped_weights.clone()),
        case(
            "init-query-from for a query-only model",
            &format!("{train} --epochs 1 --model query-only --init-query-from m"),
            &["--init-query-from"],
        )
        .file("d.npz", data.clone())
        .model("m", shipped_config.clone(), shipped_weights.clone()),
        case(
            "keep the scaler of a model of another kind",
            &format!("{train} --epochs 1 --model query-only --init-from m/model.safetensors --keep-scaler"),
            &["m/config.json", "`kind`"],
        )
        .file("d.npz", data.clone())
        .model("m", shipped_config.clone(), shipped_weights.clone()),
        case(
            "NaN obstacle in the data",
            &format!("{train} --epochs 1"),
            &["d.npz", "obstacle_position"],
        )
        .file("d.npz", dataset_with_nan_obstacle(&data)),
        case(
            "logged plans out of order",
            "eval-prediction --data d.npz --no-mpc --out out",
            &["d.npz", "plan_frames"],
        )
        .file("d.npz", dataset_with_unordered_plans(&data)),
        case(
            "a stride beyond the data",
            "eval-prediction --data d.npz --no-mpc --stride 100000 --out out",
            &["--stride", "d.npz"],
        )
        .file("d.npz", data.clone()),
        case(
            "truncated data set",
            "eval-prediction --data d.npz --out out",
            &["d.npz"],
        )
        .file("d.npz", data[..data.len() / 2].to_vec()),
        case(
            "generate with a respawn look-ahead of 11 s",
            "generate --robots 2 --steps 10 --set respawn_lookahead_s=11 --out d.npz",
            &["--set respawn_lookahead_s"],
        ),
        case(
            "a mixed team of a communicating planner",
            "evaluate --scenario symmetric-swap --planner shared-plans+bvc:2 --instances 1 --out out",
            &["shared-plans"],
        ),
        // The bad inputs of the newcomer issue.
        case(
            "goal inside a static obstacle",
            run,
            &["s.toml", "robots[1].goal_m", "static"],
        )
        .scenario(format!(
            "{PAIR}\n[[obstacles]]\nposition_m = [2.0, 2.0, 1.2]\nvelocity_mps = [0.0, 0.0, 0.0]\n\
             semi_axes_m = [0.3, 0.3, 1.0]\nmotion = {{ type = \"static\" }}\n"
        )),
        case(
            "data set whose segments are all shorter than a window",
            "train --data short.npz --valid short.npz --set windows_per_epoch=8 --set valid_windows=8 --out out",
            &["short.npz", "segment"],
        )
        .file("short.npz", short_segments_dataset(exe)),
        case(
            "generate into a path under a regular file",
            "generate --robots 2 --steps 10 --out f/d.npz",
            &["f/d.npz", "is a file"],
        )
        .file("f", "a file"),
        case(
            "generate --shard 1/2 of a one-segment run",
            "generate --robots 2 --steps 10 --shard 1/2 --out d.npz",
            &["shard", "1 segment"],
        ),
        // Output folders.
        case(
            "folder of someone else's files",
            "run --scenario symmetric-swap --planner go-to-goal --out out",
            &["--out", "notes.txt", "--force"],
        )
        .file("out/notes.txt", "mine"),
        case(
            "output folder is a file",
            "run --scenario symmetric-swap --planner go-to-goal --out out",
            &["--out", "not a folder"],
        )
        .file("out", "a file"),
    ]
}

/// Whether this build of the binary has `command` (the lean default build has no training).
fn compiled_in(command: &str) -> bool {
    cfg!(feature = "learn") || !["train", "average", "select-average"].contains(&command)
}

#[test]
fn every_malformed_input_exits_2_with_a_named_one_line_error_and_no_output() {
    let exe = Path::new(env!("CARGO_BIN_EXE_swarmcast"));
    let all: Vec<Case> = cases(exe)
        .into_iter()
        .filter(|case| compiled_in(&case.args[0]))
        .collect();
    if cfg!(feature = "learn") {
        assert!(all.len() >= 58, "the suite shrank: {}", all.len());
    }
    let failures = suite::failures(exe, all);
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn a_failed_run_takes_back_its_files_and_a_rerun_replaces_the_earlier_outputs() {
    let exe = Path::new(env!("CARGO_BIN_EXE_swarmcast"));
    let dir = tempfile::tempdir().unwrap();
    let swarmcast = |args: &str| {
        Command::new(exe)
            .args(args.split_whitespace())
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let out =
        swarmcast("evaluate --scenario pairwise-swap --planner go-to-goal --instances 2 --out o");
    assert!(out.status.success(), "{out:?}");
    let evaluated = files_below(&dir.path().join("o"));
    assert!(evaluated.contains("summary.json"), "{evaluated:?}");
    // Bad input: the earlier run's outputs stay as they were.
    let out = swarmcast("run --scenario pairwise-swap --planner magic --out o");
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(files_below(&dir.path().join("o")), evaluated);
    // Another command into the same folder: only its outputs remain.
    let out = swarmcast("run --scenario pairwise-swap --planner go-to-goal --out o");
    assert!(out.status.success(), "{out:?}");
    let ran = files_below(&dir.path().join("o"));
    let expected: BTreeSet<String> = [
        "episode.npz",
        "metrics.json",
        "trajectories.png",
        swarmcast_io::run_folder::MANIFEST,
    ]
    .into_iter()
    .map(String::from)
    .collect();
    assert_eq!(ran, expected);
    // With --force a folder of other files is written into and its files are left alone.
    std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
    let out = swarmcast("run --scenario pairwise-swap --planner go-to-goal --out . --force");
    assert!(out.status.success(), "{out:?}");
    assert!(dir.path().join("notes.txt").exists() && dir.path().join("metrics.json").exists());
}
