//! Property test of the loaders: thousands of seeded mutations of valid files (truncations,
//! replaced and inserted characters, extreme numbers) never panic. A file that still parses and
//! validates is also flown for a few steps by every per-robot planner, which must not panic either.

use rand::{Rng, SeedableRng};
use swarmcast_core::config::PlannerSettings;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::Simulation;
use swarmcast_planners::{Decentralized, PlannerKind, RobotConfig, RobotController};

const SCENARIO: &str = r#"name = "fuzz"
dt_s = 0.05
time_limit_s = 2.0
goal_mode = "redraw-on-reach"
[world]
min_m = [-3.0, -3.0, 0.0]
max_m = [3.0, 3.0, 2.5]
[plant]
velocity_noise_std_mps = 0.01
command_delay_steps = 1
[vehicle]
type = "bebop2"
[planner.mpc]
horizon = 10
max_iterations = 20
[[robots]]
start_m = [-2.0, 0.0, 1.2]
goal_m = [2.0, 0.0, 1.2]
[[robots]]
start_m = [2.0, 0.5, 1.2]
goal_m = [-2.0, 0.5, 1.2]
[[obstacles]]
position_m = [0.0, 2.0, 0.9]
velocity_mps = [0.0, -1.0, 0.0]
motion = { type = "constant-velocity", noise_std_mps = 0.05 }
"#;

const PIECES: [&str; 14] = [
    "0", "-", ".", "e", "9", "[", "]", "=", "\"", ",", "\n", "inf", "nan", "1e308",
];

fn mutate(text: &str, rng: &mut rand_chacha::ChaCha8Rng) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for _ in 0..rng.gen_range(1..3) {
        match rng.gen_range(0..8) {
            0 => s.truncate(rng.gen_range(0..=s.len())),
            1..=3 if !s.is_empty() => {
                let at = rng.gen_range(0..s.len());
                s.remove(at);
            }
            _ => {
                let at = rng.gen_range(0..=s.len());
                let piece = PIECES[rng.gen_range(0..PIECES.len())];
                for (k, c) in piece.chars().enumerate() {
                    s.insert(at + k, c);
                }
            }
        }
    }
    s.into_iter().collect()
}

fn fly_briefly(scenario: &Scenario) {
    for kind in [PlannerKind::Cvm, PlannerKind::Bvc, PlannerKind::GoToGoal] {
        let robots = (0..scenario.robots.len())
            .map(|i| {
                RobotController::builder(i as u64, kind)
                    .scenario(scenario)
                    .build()
                    .expect("a validated scenario builds its robots")
            })
            .collect();
        let mut team = Decentralized::new(robots).sequential();
        let mut sim = Simulation::new(scenario, 0);
        for _ in 0..5 {
            if sim.finished() {
                break;
            }
            sim.step(&mut team);
        }
    }
}

#[test]
fn mutated_scenarios_never_panic() {
    assert!(Scenario::from_toml_str(SCENARIO, "fuzz.toml").is_ok());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut accepted, mut flown) = (0, 0);
    for case in 0..10_000 {
        let text = mutate(SCENARIO, &mut rng);
        if let Ok(scenario) = Scenario::from_toml_str(&text, "fuzz.toml") {
            accepted += 1;
            // Flying is slower: a sample of the accepted ones.
            if case % 3 == 0 {
                fly_briefly(&scenario);
                flown += 1;
            }
        }
    }
    // Not vacuous: many mutants still parse, and some were flown.
    assert!(
        accepted > 300 && flown > 20,
        "accepted {accepted}, flown {flown}"
    );
}

#[test]
fn mutated_planner_and_robot_configs_never_panic() {
    let planner = "[mpc]\nhorizon = 15\ntolerance = 1e-4\nmax_solve_time_s = 0.02\n[mpc.weights]\ngoal_terminal = 8.0\n[bvc]\nextra_buffer_m = 0.02\n";
    let robot = "dt_s = 0.05\nrobot_radius_m = 0.4\n[planner]\nkind = \"cvm\"\n[planner.mpc]\nhorizon = 12\n[world]\nmin_m = [-5.0, -5.0, 0.0]\nmax_m = [5.0, 5.0, 3.0]\n";
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let mut built = 0;
    for _ in 0..3000 {
        let _ = PlannerSettings::from_toml_str(&mutate(planner, &mut rng), "p.toml");
        if let Ok(config) = toml::from_str::<RobotConfig>(&mutate(robot, &mut rng)) {
            if RobotController::from_config(0, &config).is_ok() {
                built += 1;
            }
        }
    }
    assert!(built > 100, "built {built}");
}
