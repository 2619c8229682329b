//! The robot runtime end to end on loopback: `swarmcast-ros launch` starts the arena and one process
//! per robot. Every test stops all its processes, also when it fails: the launch process is
//! killed on drop, and it kills its own children on any exit; robots exit when the arena stops.

use std::fs::File;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use ndarray::ArrayD;
use ndarray_npy::NpzReader;
use swarmcast_core::settings::Assignment;
use swarmcast_eval::{Overrides, ScenarioSource, Size, TeamSpec};

/// A child process killed (and reaped) when dropped.
struct Guard(Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn swarmcast(args: &[&str], timeout: Duration) -> (bool, String) {
    let child = Command::new(env!("CARGO_BIN_EXE_swarmcast-ros"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("swarmcast starts");
    let mut guard = Guard(child);
    let started = Instant::now();
    loop {
        if let Some(status) = guard.0.try_wait().expect("wait") {
            let mut out = String::new();
            use std::io::Read;
            if let Some(mut o) = guard.0.stdout.take() {
                let _ = o.read_to_string(&mut out);
            }
            if let Some(mut e) = guard.0.stderr.take() {
                let _ = e.read_to_string(&mut out);
            }
            return (status.success(), out);
        }
        assert!(
            started.elapsed() < timeout,
            "swarmcast {args:?} ran past {timeout:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn arrays(path: &Path) -> Vec<(String, ArrayD<f64>)> {
    let mut npz = NpzReader::new(File::open(path).expect("npz")).expect("npz");
    let names = npz.names().expect("names");
    names
        .into_iter()
        .filter_map(|name| {
            // Flags (`solver_failed`, uint8) compare as numbers too.
            let a: ArrayD<f64> = match npz.by_name(&name) {
                Ok(a) => a,
                Err(_) => npz
                    .by_name::<ndarray::OwnedRepr<u8>, _>(&name)
                    .ok()?
                    .mapv(f64::from),
            };
            Some((name, a))
        })
        .collect()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_reader(File::open(path).expect("json")).expect("json")
}

/// `swarmcast-ros launch` of the four-robot lab swap with cvm robots and `extra` flags, into `out`;
/// returns (runtime.json, metrics.json).
fn launch_lab(out: &Path, extra: &[&str]) -> (serde_json::Value, serde_json::Value) {
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/lab-four.toml"
    );
    let mut args = vec![
        "launch",
        "--scenario",
        scenario,
        "--planner",
        "cvm",
        "--timeout",
        "120",
    ];
    args.extend_from_slice(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    let (ok, log) = swarmcast(&args, Duration::from_secs(180));
    assert!(ok, "the arena finishes the episode: {log}");
    (
        json(&out.join("runtime.json")),
        json(&out.join("metrics.json")),
    )
}

/// 0.25 rad: a power of two, so that the Bebop convention's scaling to [−1, 1] and back is exact.
const EXACT_TILT_DEG: &str = "14.323944878270581";

#[test]
fn a_lockstep_distributed_swap_is_the_in_process_run() {
    let dir = tempfile::tempdir().unwrap();
    let (distributed, in_process) = (dir.path().join("d"), dir.path().join("p"));
    let (ok, out) = swarmcast(
        &[
            "launch",
            "--scenario",
            "asymmetric-swap",
            "--planner",
            "rnn",
            "--lockstep",
            "--max-tilt-deg",
            EXACT_TILT_DEG,
            // Failed solves (seeded per robot) and their fallbacks are the same in both runs,
            // and the arena learns of them from the robots' status.
            "--inject-solver-faults",
            "0.1",
            "--timeout",
            "240",
            "--out",
            distributed.to_str().unwrap(),
        ],
        Duration::from_secs(300),
    );
    assert!(ok, "{out}");
    // The same episode in process, as `swarmcast run` flies it (the library's call).
    let overrides = Overrides {
        solver_fault_probability: Some(0.1),
        settings: vec![Assignment::parse("sensing.filter_velocities=true").unwrap()],
        ..Overrides::default()
    };
    let source = ScenarioSource::resolve("asymmetric-swap", Size::default())
        .unwrap()
        .with_overrides(&overrides);
    let team = TeamSpec::parse_with_model("rnn", None, None).unwrap();
    let episode = swarmcast_eval::run_episode(&source, &team, 0, 0, true).unwrap();
    std::fs::create_dir_all(&in_process).unwrap();
    swarmcast_eval::write_episode_outputs(&in_process, &episode, false).unwrap();
    let ours = arrays(&distributed.join("episode.npz"));
    let theirs = arrays(&in_process.join("episode.npz"));
    let mut compared = 0;
    for (name, a) in &ours {
        // Timings are measured, and the arena does not see the robots' plans.
        if name == "planning_time_s" || name == "plan_m" {
            continue;
        }
        let b = &theirs
            .iter()
            .find(|(n, _)| n == name)
            .expect("same arrays")
            .1;
        assert_eq!(a, b, "{name} differs");
        compared += 1;
    }
    assert!(compared >= 10, "{compared} arrays compared");
    let (m, n) = (
        json(&distributed.join("metrics.json")),
        json(&in_process.join("metrics.json")),
    );
    for key in [
        "collision",
        "timeout",
        "steps",
        "min_separation_m",
        "robots",
        "planner",
        "solver_failures",
    ] {
        assert_eq!(m[key], n[key], "{key}");
    }
    let runtime = json(&distributed.join("runtime.json"));
    let steps = m["steps"].as_u64().unwrap();
    let mut reported = 0;
    for robot in runtime["robots"].as_array().unwrap() {
        assert_eq!(robot["commands_on_time"].as_u64(), Some(steps), "{robot}");
        assert_eq!(robot["missing"].as_u64(), Some(0), "{robot}");
        reported += robot["solver_failures"].as_u64().unwrap();
    }
    assert!(reported > 0, "no injected fault reached the arena");
    assert_eq!(m["solver_failures"].as_u64(), Some(reported));
}

#[test]
fn four_robot_processes_fly_the_lab_swap_in_real_time() {
    let dir = tempfile::tempdir().unwrap();
    let (runtime, m) = launch_lab(&dir.path().join("rt"), &[]);
    assert_eq!(m["collision"], false, "{m}");
    assert_eq!(m["timeout"], false, "every goal reached: {m}");
    assert_eq!(runtime["mode"], "real-time");
    let steps = m["steps"].as_u64().unwrap() as f64;
    for robot in runtime["robots"].as_array().unwrap() {
        // On a loaded 2-core machine a few commands may come late; nearly all are on time.
        assert!(
            robot["commands_on_time"].as_f64().unwrap() >= 0.9 * steps,
            "{robot}"
        );
    }
}

#[test]
fn a_killed_robot_process_hovers_and_the_others_avoid_it() {
    let dir = tempfile::tempdir().unwrap();
    // The live robots arrive in about 6 s; the dead one never does, so the episode runs to its
    // time limit, 12 s here instead of the scenario's 25 s.
    let (runtime, m) = launch_lab(
        &dir.path().join("kill"),
        &["--kill", "1@2", "--set", "time_limit_s=12"],
    );
    let robots = runtime["robots"].as_array().unwrap();
    let steps = runtime["steps"].as_u64().unwrap();
    assert!(
        robots[1]["missing"].as_u64().unwrap() > steps / 2,
        "robot_1's missing commands counted: {}",
        robots[1]
    );
    // The live robots' commands arrive: on a loaded 2-core machine one may miss its deadline
    // now and then (real time), far from the dead robot's count.
    for (i, r) in robots.iter().enumerate().filter(|(i, _)| *i != 1) {
        assert!(
            r["missing"].as_u64().unwrap() <= steps / 50,
            "robot_{i}: {r}"
        );
    }
    assert_eq!(
        m["robot_robot_collisions"], 0,
        "nobody hits the hovering robot: {m}"
    );
    // The live robots reach their goals; the dead one cannot.
    let reached: Vec<bool> = m["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["reached"].as_bool().unwrap_or(false))
        .collect();
    assert_eq!(reached, vec![true, false, true, true], "{m}");
}

#[test]
fn a_restarted_robot_process_rejoins_and_everyone_arrives() {
    let dir = tempfile::tempdir().unwrap();
    let (runtime, m) = launch_lab(
        &dir.path().join("restart"),
        &["--kill", "1@2", "--restart-after", "1.5"],
    );
    let robot_1 = &runtime["robots"][1];
    let missing = robot_1["missing"].as_u64().unwrap();
    assert!(missing >= 10, "the gap is counted: {robot_1}");
    assert!(
        robot_1["commands_on_time"].as_u64().unwrap() > 60,
        "and it flew again: {robot_1}"
    );
    assert_eq!(m["robot_robot_collisions"], 0, "{m}");
    assert_eq!(
        m["timeout"], false,
        "every robot, the restarted one too, reached its goal: {m}"
    );
}
