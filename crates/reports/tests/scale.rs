//! Scale: a 50-robot team with the learned predictor, in its 23 m world, finishes a short
//! episode collision-free within a wall-clock bound; the neighbourhood bounds each robot's work;
//! and a neighbourhood that holds the whole team changes nothing.

use std::time::Instant;

use swarmcast_core::config::{PlanOrder, PlannerSettings};
use swarmcast_core::neighbourhood::Neighbourhood;
use swarmcast_core::scenario::Generator;
use swarmcast_core::sim::Simulation;
use swarmcast_eval::TeamSpec;
use swarmcast_lstm::ModelSource;
use swarmcast_reports::scale::{scale_scenario, ScaleOptions};

#[test]
fn fifty_rnn_robots_fly_a_short_episode_collision_free_and_fast() {
    let options = ScaleOptions {
        duration_s: 2.0,
        ..ScaleOptions::default()
    };
    let scenario = scale_scenario(&options, 50).unwrap();
    assert_eq!(scenario.robots.len(), 50);
    assert_eq!(scenario.obstacles.len(), 50);
    assert_eq!(scenario.world.max_m[0] - scenario.world.min_m[0], 23.0);
    let mut team = TeamSpec::parse_with_model("rnn", None, Some(&ModelSource::default()))
        .unwrap()
        .build(&scenario, true)
        .unwrap();
    let start = Instant::now();
    let log = Simulation::new(&scenario, 0).run(team.as_mut());
    let wall_s = start.elapsed().as_secs_f64();
    let m = swarmcast_core::metrics::EpisodeMetrics::from_log(&log);
    assert_eq!(log.frames.len(), 41, "2 s at 20 Hz");
    assert_eq!(m.robot_robot_collisions + m.robot_obstacle_collisions, 0);
    assert!(m.min_separation_m > 0.8, "{}", m.min_separation_m);
    assert_eq!(m.solver_failures, 0);
    // 2,000 robot-steps: about 1.3 ms each on this project's 2-core VM, so ≈ 1.3 s on two
    // cores (≈ 2.6 s on one). Without neighbourhoods (49 predicted robots, each encoding 49)
    // the same episode takes minutes.
    assert!(wall_s < 20.0, "50 robots, 2 s: {wall_s:.1} s wall");
    // Everyone moves: the robots are planning, not hovering.
    let moved = (0..50)
        .filter(|&i| {
            let (a, b) = (&log.frames[0].states[i], &log.frames[40].states[i]);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() > 0.3
        })
        .count();
    assert!(moved >= 40, "only {moved} of 50 robots moved 0.3 m in 2 s");
}

#[test]
fn a_neighbourhood_holding_the_whole_team_changes_nothing() {
    // 10 robots and 10 obstacles in the 10 m world: with 12 m and counts ≥ 9 / 10, every robot
    // keeps everyone, so the episode equals the paper's all-to-all one bit for bit.
    let mut scenario = Generator::random_goals(10, 10, 10).unwrap().generate(1, 5);
    scenario.time_limit_s = 1.5;
    let run = |near: Neighbourhood| {
        let mut s = scenario.clone();
        s.planner = PlannerSettings {
            neighbourhood: near,
            ..PlannerSettings::default()
        };
        let mut team = TeamSpec::parse_with_model("rnn", None, Some(&ModelSource::default()))
            .unwrap()
            .build(&s, false)
            .unwrap();
        Simulation::new(&s, 0).run(team.as_mut())
    };
    let all = run(Neighbourhood::everyone());
    let wide = run(Neighbourhood {
        radius_m: 20.0,
        max_robots: 9,
        max_obstacles: 10,
        learned_robots: 9,
        encoded_robots: 9,
        encoded_obstacles: 10,
        ..Neighbourhood::default()
    });
    let states = |log: &swarmcast_core::sim::EpisodeLog| -> Vec<f64> {
        log.frames
            .iter()
            .flat_map(|f| f.states.iter().flat_map(|s| s.iter().copied()))
            .collect()
    };
    assert_eq!(states(&all), states(&wide));
    // A small neighbourhood is a different computation (and still flies).
    let small = run(Neighbourhood {
        max_robots: 2,
        encoded_robots: 2,
        max_obstacles: 2,
        encoded_obstacles: 2,
        ..Neighbourhood::default()
    });
    assert_ne!(states(&all), states(&small));
}

#[test]
fn the_shipped_planner_presets_parse() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/planner");
    let all = PlannerSettings::from_toml_file(&dir.join("all-to-all.toml")).unwrap();
    assert!(all.neighbourhood.is_everyone());
    let large = PlannerSettings::from_toml_file(&dir.join("large-team.toml")).unwrap();
    assert_eq!(large.neighbourhood.learned_robots, 3);
    assert_eq!(
        Neighbourhood {
            learned_robots: 5,
            ..large.neighbourhood
        },
        Neighbourhood::default(),
        "the preset differs from the defaults in the learned count only"
    );
    let latency = PlannerSettings::from_toml_file(&dir.join("latency-200ms.toml")).unwrap();
    assert_eq!(
        latency,
        PlannerSettings::latency_tube(),
        "the preset is the measured tube"
    );
    assert_ne!(latency, PlannerSettings::default());
    let people = PlannerSettings::from_toml_file(&dir.join("among-people.toml")).unwrap();
    assert_eq!(people.mpc.obstacle_margin_m, 0.13);
    let mut only_the_margin = people.clone();
    only_the_margin.mpc.obstacle_margin_m = 0.0;
    assert_eq!(
        only_the_margin,
        PlannerSettings::default(),
        "the preset differs from the defaults in the obstacle margin only"
    );
    let shuffled = PlannerSettings::from_toml_file(&dir.join("shuffled-order.toml")).unwrap();
    assert_eq!(shuffled.centralized.order, PlanOrder::Shuffled);
    assert_eq!(
        PlannerSettings {
            centralized: Default::default(),
            ..shuffled
        },
        PlannerSettings::default(),
        "the preset differs from the defaults in the centralized order only"
    );
}

#[test]
fn the_centralized_team_plans_in_the_configured_order() {
    let mut scenario = Generator::SymmetricSwap.generate(2, 0);
    scenario.time_limit_s = 3.0;
    let run = |settings: &PlannerSettings| {
        let mut s = scenario.clone();
        s.planner = settings.clone();
        let mut team = TeamSpec::parse_with_model("centralized", None, None)
            .unwrap()
            .build(&s, false)
            .unwrap();
        Simulation::new(&s, 0).run(team.as_mut()).frames
    };
    let by_index = run(&PlannerSettings::default());
    let mut settings = PlannerSettings::default();
    settings.centralized.order = PlanOrder::Shuffled;
    let shuffled = run(&settings);
    assert_ne!(by_index, shuffled, "the order changes who gives way");
    assert_eq!(run(&settings), shuffled, "the same seed, the same order");
}
