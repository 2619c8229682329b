//! Whole-episode properties of the simulation loop, exercised with the go-to-goal baseline.

use swarmcast_core::metrics::EpisodeMetrics;
use swarmcast_core::model::hover_state;
use swarmcast_core::scenario::{Generator, Scenario};
use swarmcast_core::sim::{EpisodeLog, Frame, RobotCommand, Simulation};
use swarmcast_core::world::distance;
use swarmcast_planners::{Decentralized, PlannerKind, RobotController};

fn team(n: usize) -> Decentralized {
    Decentralized::new(
        (0..n)
            .map(|i| {
                RobotController::builder(i as u64, PlannerKind::GoToGoal)
                    .build()
                    .unwrap()
            })
            .collect(),
    )
}

const PARALLEL_PAIR: &str = r#"
name = "parallel-pair"
time_limit_s = 15.0
[[robots]]
start_m = [-2.0, 0.0, 1.2]
goal_m = [2.0, 0.0, 1.2]
[[robots]]
start_m = [-2.0, 2.0, 1.2]
goal_m = [2.0, 2.0, 1.2]
"#;

#[test]
fn go_to_goal_reaches_both_goals_of_a_collision_free_pair() {
    let scenario = Scenario::from_toml_str(PARALLEL_PAIR, "parallel-pair.toml").unwrap();
    let log = Simulation::new(&scenario, 1).run(&mut team(2));
    let m = EpisodeMetrics::from_log(&log);
    assert!(!m.collision && !m.timeout, "{m:?}");
    for r in &m.robots {
        assert!(r.reached);
        // A straight 4 m leg that stops within 0.1 m of the goal: between 3.9 and 4.05 m.
        assert!((3.9..4.05).contains(&r.length_m), "length {}", r.length_m);
        // At ≤ 1.5 m/s it takes more than 2.6 s; the feedback converges well before 10 s.
        let d = r.duration_s.unwrap();
        assert!((2.6..10.0).contains(&d), "duration {d}");
    }
    // Identical motions 2 m apart: the separation never changes.
    assert!(
        (m.min_separation_m - 2.0).abs() < 1e-9,
        "{}",
        m.min_separation_m
    );
    // The episode stops at the frame where the last robot reached its goal.
    let last = log.goal_reached_steps.iter().map(|s| s[0]).max().unwrap();
    assert_eq!(log.frames.len() - 1, last);
    assert_eq!(m.solver_failures, 0);
}

#[test]
fn same_seed_gives_bit_identical_episodes() {
    let scenario = Generator::random_goals(6, 10, 10).unwrap().generate(3, 11);
    let mut short = scenario.clone();
    short.time_limit_s = 15.0;
    let a = Simulation::new(&short, 99).run(&mut team(6));
    let b = Simulation::new(&short, 99).run(&mut team(6));
    assert_eq!(a.frames.len(), b.frames.len());
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        for (sa, sb) in fa.states.iter().zip(&fb.states) {
            for k in 0..8 {
                assert_eq!(sa[k].to_bits(), sb[k].to_bits());
            }
        }
        assert_eq!(fa.goals, fb.goals);
        assert_eq!(fa.obstacles, fb.obstacles);
    }
    assert_eq!(a.collisions, b.collisions);
    assert_eq!(a.goal_reached_steps, b.goal_reached_steps);
    // Goals are re-drawn in this world: at least one robot reached more than one goal.
    assert!(
        a.goal_reached_steps.iter().any(|s| s.len() >= 2),
        "{:?}",
        a.goal_reached_steps
    );
    // A different seed changes the obstacle noise.
    let c = Simulation::new(&short, 100).run(&mut team(6));
    assert_ne!(
        a.frames.last().unwrap().obstacles,
        c.frames.last().unwrap().obstacles
    );
}

#[test]
fn head_on_go_to_goal_collides_and_is_counted() {
    // The baseline has no avoidance: a head-on swap must be reported as a collision.
    let text = PARALLEL_PAIR.replace(
        "start_m = [-2.0, 2.0, 1.2]\ngoal_m = [2.0, 2.0, 1.2]",
        "start_m = [2.0, 0.0, 1.2]\ngoal_m = [-2.0, 0.0, 1.2]",
    );
    let scenario = Scenario::from_toml_str(&text, "head-on.toml").unwrap();
    let log = Simulation::new(&scenario, 1).run(&mut team(2));
    let m = EpisodeMetrics::from_log(&log);
    assert!(m.collision && m.robot_robot_collisions > 0);
    assert!(m.min_separation_m < 0.8);
}

#[test]
fn metrics_match_hand_computed_values() {
    // Robot 0 moves 0.25 m per frame along x towards (1, 0, 1); robot 1 hovers on its goal.
    let p0 = [0.0, 0.0, 1.0];
    let goal0 = [1.0, 0.0, 1.0];
    let p1 = [0.0, 3.0, 1.0];
    let frames: Vec<Frame> = (0..=6)
        .map(|k| {
            let x = (0.25 * k as f64).min(1.0);
            Frame {
                time_s: 0.05 * k as f64,
                states: vec![hover_state([x, p0[1], p0[2]]), hover_state(p1)],
                goals: vec![goal0, p1],
                obstacles: vec![],
            }
        })
        .collect();
    let (mut fast, mut failed) = (RobotCommand::default(), RobotCommand::default());
    fast.planning_time_s = 0.001;
    failed.planning_time_s = 0.003;
    failed.solver_failed = true;
    let commands = vec![vec![fast, failed]; 6];
    let log = EpisodeLog {
        scenario: "hand".into(),
        planner: "hand".into(),
        seed: 0,
        dt_s: 0.05,
        robot_radius_m: 0.4,
        goal_tolerance_m: 0.1,
        goal_mode: Default::default(),
        time_limit_s: 1.0,
        frames,
        commands,
        collisions: vec![],
        goal_reached_steps: vec![vec![4], vec![0]],
    };
    let m = EpisodeMetrics::from_log(&log);
    assert_eq!(m.robots[0].duration_s, Some(0.2));
    assert!((m.robots[0].length_m - 1.0).abs() < 1e-12);
    assert_eq!(m.robots[1].duration_s, Some(0.0));
    assert_eq!(m.robots[1].length_m, 0.0);
    assert_eq!(m.solver_failures, 6);
    assert!(!m.collision && !m.timeout);
    // Closest approach: robot 0 at x = 0 (frame 0) is 3 m from robot 1.
    assert!((m.min_separation_m - 3.0).abs() < 1e-12);
    assert_eq!(m.step_time_ms.max, 3.0);
    assert_eq!(m.step_time_ms.p50, 1.0);
    assert!(distance(&p0, &goal0) == 1.0);
}
