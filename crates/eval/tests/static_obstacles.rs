//! Static obstacles and the NMPC's local minimum: one robot flying straight at a pillar, and two
//! robots meeting head-on with the pillar midway, and one robot before a wall of three pillars
//! finish within 1.5× the free-space time with
//! every MPC planner (the coarse guide of `swarmcast_planners::guide`); without the guide they
//! stall in front of it.

use swarmcast_core::metrics::EpisodeMetrics;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::Simulation;
use swarmcast_eval::TeamSpec;
use swarmcast_lstm::ModelSource;

const PILLAR: &str = r#"
[[obstacles]]
position_m = [0.0, 0.0, 0.9]
velocity_mps = [0.0, 0.0, 0.0]
motion = { type = "static" }
"#;

/// One robot (or two head-on) flying 6 m past `pillars` pillars in a row across the path (0: free
/// space; 1: one in the middle; 3: a wall 2.4 m wide).
fn scenario(robots: usize, pillars: usize) -> Scenario {
    let mut text = String::from("name = \"pillar\"\ntime_limit_s = 30.0\n");
    text += "[[robots]]\nstart_m = [-3.0, 0.0, 1.2]\ngoal_m = [3.0, 0.0, 1.2]\n";
    if robots == 2 {
        text += "[[robots]]\nstart_m = [3.0, 0.0, 1.2]\ngoal_m = [-3.0, 0.0, 1.2]\n";
    }
    for k in 0..pillars {
        let y = 0.8 * k as f64 - 0.4 * (pillars - 1) as f64;
        text += &PILLAR.replace("[0.0, 0.0, 0.9]", &format!("[0.0, {y}, 0.9]"));
    }
    Scenario::from_toml_str(&text, "pillar.toml").unwrap()
}

fn fly(planner: &str, scenario: &Scenario) -> EpisodeMetrics {
    let team = TeamSpec::parse_with_model(planner, None, Some(&ModelSource::default())).unwrap();
    let mut team = team.build(scenario, false).unwrap();
    EpisodeMetrics::from_log(&Simulation::new(scenario, 0).run(team.as_mut()))
}

#[test]
fn a_pillar_in_the_way_costs_at_most_half_the_free_flight_again() {
    let free = fly("cvm", &scenario(1, 0)).sim_time_s;
    assert!((3.5..5.0).contains(&free), "free flight {free} s");
    for planner in ["centralized", "cvm", "rnn", "bvc"] {
        for (robots, pillars) in [(1, 1), (2, 1), (1, 3)] {
            let m = fly(planner, &scenario(robots, pillars));
            assert!(
                !m.timeout && !m.collision,
                "{planner}, {robots} robots, {pillars} pillars"
            );
            assert!(
                m.sim_time_s <= 1.5 * free,
                "{planner}, {robots} robots, {pillars} pillars: {} s against {free} s free",
                m.sim_time_s
            );
        }
    }
    // Without the guide the NMPC stalls in front of the pillar (13.7 s measured).
    let mut unguided = scenario(1, 1);
    unguided.planner.guide.static_obstacles = false;
    let m = fly("cvm", &unguided);
    assert!(m.sim_time_s > 2.0 * free, "unguided: {} s", m.sim_time_s);
}
