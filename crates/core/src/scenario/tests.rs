use super::*;
use crate::rng;
use crate::world::{distance, obstacle_omega_distance};

const GOOD: &str = r#"
name = "two"
time_limit_s = 10.0
[[robots]]
start_m = [-2.0, 0.0, 1.2]
goal_m = [2.0, 0.0, 1.2]
[[robots]]
start_m = [2.0, 1.0, 1.2]
goal_m = [-2.0, 1.0, 1.2]
[[obstacles]]
position_m = [0.0, 3.0, 0.9]
velocity_mps = [0.0, -1.0, 0.0]
motion = { type = "static" }
"#;

#[test]
fn out_of_range_values_are_refused_with_their_field() {
    for (from, to, field) in [
        (
            "time_limit_s = 10.0",
            "time_limit_s = 10.0\ndt_s = 5.0",
            "dt_s",
        ),
        (
            "time_limit_s = 10.0",
            "time_limit_s = 10.0\ndt_s = 1e-300",
            "dt_s",
        ),
        ("time_limit_s = 10.0", "time_limit_s = 1e12", "time_limit_s"),
        (
            "goal_m = [2.0, 0.0, 1.2]",
            "goal_m = [2.0, 0.0, 1.2, 7.0]",
            "goal_m",
        ),
        ("goal_m = [2.0, 0.0, 1.2]", "goal_m = [2.0, 0.0]", "goal_m"),
        (
            "motion = { type = \"static\" }",
            "motion = { type = \"constant-velocity\", noise_std_mps = inf }",
            "obstacles[0].motion",
        ),
        (
            "motion = { type = \"static\" }",
            "motion = { type = \"constant-velocity\", max_speed_mps = inf }",
            "obstacles[0].motion",
        ),
        (
            "velocity_mps = [0.0, -1.0, 0.0]",
            "velocity_mps = [0.0, -1e300, 0.0]",
            "velocity_mps",
        ),
        (
            "time_limit_s = 10.0",
            "time_limit_s = 10.0\n[plant]\nvelocity_noise_std_mps = 1e200",
            "plant.velocity_noise_std_mps",
        ),
    ] {
        let text = GOOD.replace(from, to);
        assert_ne!(text, GOOD, "{from}");
        let err = Scenario::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("bad.toml") && err.contains(field),
            "{to}: {err}"
        );
    }
}

#[test]
fn the_largest_random_goals_world_is_always_placed() {
    assert_eq!(
        Generator::random_goals_capacity(10),
        (MAX_RANDOM_ROBOTS, MAX_RANDOM_OBSTACLES)
    );
    for (world_m, instances) in [(10, 20), (20, 3), (40, 2)] {
        let (robots, obstacles) = Generator::random_goals_capacity(world_m);
        for k in 0..instances {
            let g = Generator::random_goals(robots, obstacles, world_m).unwrap();
            let s = g.generate(k, 3);
            assert_eq!(s.robots.len(), robots);
            s.validate("largest").unwrap();
        }
    }
    assert!(Generator::check_random_goals(51, 0, 10).is_err());
    assert!(Generator::check_random_goals(200, 40, 20).is_ok());
    assert_eq!(
        Generator::check_random_goals(10, 0, 5).unwrap_err().option,
        "world_m"
    );
}

#[test]
fn local_goals_stay_near_and_starts_leave_the_walkers_way() {
    let s = Generator::random_goals(150, 150, 40)
        .unwrap()
        .generate(0, 2)
        .with_local_goals(8.0, 2);
    s.validate("local").unwrap();
    assert_eq!(s.goal_redraw_side_m, Some(8.0));
    for robot in &s.robots {
        for i in 0..2 {
            assert!((robot.goal_m[i] - robot.start_m[i]).abs() <= 4.0 + 1e-9);
        }
        for o in &s.obstacles {
            for k in 0..=20 {
                let t = 0.1 * k as f64;
                let at = [
                    o.position_m[0] + t * o.velocity_mps[0],
                    o.position_m[1] + t * o.velocity_mps[1],
                    o.position_m[2],
                ];
                assert!(obstacle_omega_distance(&robot.start_m, &at, &o.semi_axes_m, 0.4) >= 1.2);
            }
        }
    }
}

#[test]
fn formations_fit_their_worlds() {
    for robots in [2, 7, 24, 100, MAX_FORMATION_ROBOTS] {
        for g in [
            Generator::circle(robots).unwrap(),
            Generator::city_block(robots).unwrap(),
        ] {
            let s = g.generate(0, 1);
            assert_eq!(s.robots.len(), robots, "{}", g.name());
            s.validate(g.name())
                .unwrap_or_else(|e| panic!("{robots}: {e}"));
            let min_gap = (0..robots)
                .flat_map(|i| (0..i).map(move |j| (i, j)))
                .map(|(i, j)| distance(&s.robots[i].start_m, &s.robots[j].start_m))
                .fold(f64::INFINITY, f64::min);
            assert!(
                min_gap >= 1.4,
                "{} {robots}: starts {min_gap} m apart",
                g.name()
            );
        }
    }
}

#[test]
fn random_placement_terminates_and_respects_the_region() {
    let mut rng = rng::stream(0, "t", 0);
    let small = WorldBox {
        min_m: [0.0, 0.0, 0.0],
        max_m: [3.0, 3.0, 2.0],
    };
    let region = random_region(&small, 0.4);
    let points = try_random_points(&mut rng, 4, &[], &region, 0.4, 1.2).unwrap();
    assert!(points.iter().all(|p| small.contains_sphere(p, 0.4)));
    // Far too many for the box: a clear None, not a hang.
    assert!(try_random_points(&mut rng, 500, &[], &region, 0.4, 1.2).is_none());
    // The default world keeps the generators' region.
    let default = random_region(&WorldBox::default(), 0.4);
    assert_eq!(
        (default.min_m, default.max_m),
        ([-4.0, -4.0, 0.8], [4.0, 4.0, 2.2])
    );
}

#[test]
fn parses_a_good_file_with_defaults() {
    let s = Scenario::from_toml_str(GOOD, "good.toml").unwrap();
    assert_eq!(s.robots.len(), 2);
    assert_eq!(s.dt_s, 0.05);
    assert_eq!(s.robot_radius_m, 0.4);
    assert_eq!(s.obstacles[0].semi_axes_m, [0.4, 0.4, 0.9]);
    assert_eq!(s.obstacles[0].motion, ObstacleMotion::Static);
    assert_eq!(s.max_steps(), 200);
    // Round trip.
    let again = Scenario::from_toml_str(&s.to_toml_string(), "again.toml").unwrap();
    assert_eq!(again, s);
    // The planner tables too, the injected solver faults and the aiming rules included.
    let mut with_faults = s.clone();
    with_faults.planner.mpc.fault_injection = Some(crate::config::FaultInjection {
        probability: 0.05,
        seed: i64::MAX as u64,
    });
    with_faults.planner.guide.right_hand_turn_rad = 0.0;
    let text = with_faults.to_toml_string();
    assert!(
        text.contains("[planner.guide]") && text.contains("fault_injection"),
        "{text}"
    );
    assert_eq!(
        Scenario::from_toml_str(&text, "again.toml").unwrap(),
        with_faults
    );
    // A seed TOML cannot hold is refused up front, not when the scenario is written.
    with_faults
        .planner
        .mpc
        .fault_injection
        .as_mut()
        .unwrap()
        .seed = u64::MAX;
    let refused = with_faults.planner.check().unwrap_err();
    assert_eq!(refused.0, "mpc.fault_injection.seed");
}

#[test]
fn unknown_field_is_named() {
    let text = GOOD.replace(
        "goal_m = [2.0, 0.0, 1.2]",
        "goal_m = [2.0, 0.0, 1.2]\nspeed = 3",
    );
    let err = Scenario::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("bad.toml: "), "{err}");
    assert!(err.contains("speed"), "{err}");
    assert!(!err.contains('\n'), "one line: {err}");
}

#[test]
fn missing_field_is_named() {
    let text = GOOD.replace("goal_m = [2.0, 0.0, 1.2]\n", "");
    let err = Scenario::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("goal_m"), "{err}");
}

#[test]
fn start_outside_world_is_named() {
    let text = GOOD.replace("start_m = [2.0, 1.0, 1.2]", "start_m = [4.8, 1.0, 1.2]");
    let err = Scenario::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("robots[1].start_m"), "{err}");
    assert!(err.contains("outside the world"), "{err}");
}

#[test]
fn colliding_goals_are_named() {
    let text = GOOD.replace("goal_m = [-2.0, 1.0, 1.2]", "goal_m = [2.0, 0.5, 1.2]");
    let err = Scenario::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("robots[1].goal_m"), "{err}");
}

#[test]
fn start_inside_obstacle_is_named() {
    let text = GOOD.replace(
        "position_m = [0.0, 3.0, 0.9]",
        "position_m = [2.0, 1.3, 0.9]",
    );
    let err = Scenario::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("robots[1].start_m") && err.contains("obstacles[0]"),
        "{err}"
    );
}

#[test]
fn wrong_type_is_named() {
    let text = GOOD.replace("time_limit_s = 10.0", "time_limit_s = \"ten\"");
    let err = Scenario::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("line 3"), "{err}");
    let text = GOOD.replace("time_limit_s = 10.0", "time_limit_s = -1.0");
    let err = Scenario::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("time_limit_s"), "{err}");
}

fn all_generators() -> Vec<Generator> {
    vec![
        Generator::SymmetricSwap,
        Generator::AsymmetricSwap,
        Generator::PairwiseSwap,
        Generator::RandomMoving,
        Generator::random_goals(10, 10, 10).unwrap(),
        Generator::random_goals(20, 10, 10).unwrap(),
        Generator::random_goals(60, 20, 24).unwrap(),
        Generator::circle(12).unwrap(),
        Generator::city_block(20).unwrap(),
    ]
}

#[test]
fn generators_are_reproducible_and_valid() {
    for g in all_generators() {
        for k in 0..25 {
            let a = g.generate(k, 42);
            let b = g.generate(k, 42);
            assert_eq!(a, b, "{} #{k} not reproducible", g.name());
            a.validate(g.name()).unwrap_or_else(|e| panic!("{e}"));
        }
        assert_ne!(g.generate(0, 42), g.generate(1, 42));
        assert_ne!(g.generate(0, 42), g.generate(0, 43));
    }
}

#[test]
fn swap_shapes() {
    for k in 0..20 {
        let s = Generator::SymmetricSwap.generate(k, 1);
        let z = s.robots[0].start_m[2];
        let r0 = (s.robots[0].start_m[0].powi(2) + s.robots[0].start_m[1].powi(2)).sqrt();
        for (i, robot) in s.robots.iter().enumerate() {
            // Opposite vertex = antipode on a regular hexagon; same height everywhere.
            assert!((robot.goal_m[0] + robot.start_m[0]).abs() < 1e-12);
            assert!((robot.goal_m[1] + robot.start_m[1]).abs() < 1e-12);
            assert_eq!(robot.start_m[2], z);
            let r = (robot.start_m[0].powi(2) + robot.start_m[1].powi(2)).sqrt();
            assert!((r - r0).abs() < 1e-9, "robot {i}");
            let len = distance(&robot.start_m, &robot.goal_m);
            assert!((5.5..=8.5).contains(&len), "length {len}");
        }
        let a = Generator::AsymmetricSwap.generate(k, 1);
        let lengths: Vec<f64> = a
            .robots
            .iter()
            .map(|r| distance(&r.start_m, &r.goal_m))
            .collect();
        let spread = lengths.iter().cloned().fold(0.0, f64::max)
            - lengths.iter().cloned().fold(f64::MAX, f64::min);
        assert!(
            spread > 1e-3,
            "irregular hexagon should have unequal lengths"
        );
        let p = Generator::PairwiseSwap.generate(k, 1);
        assert_eq!(p.robots[0].goal_m, p.robots[1].start_m);
        assert_eq!(p.robots[5].goal_m, p.robots[4].start_m);
    }
}

#[test]
fn a_generator_is_made_only_with_sizes_it_can_place() {
    // What used to panic inside `generate` is refused when the generator is made, with the field.
    let too_many = Generator::random_goals(10_000, 0, 10).unwrap_err();
    assert_eq!(too_many.option, "robots");
    assert_eq!(
        Generator::random_goals(10, 10_000, 10).unwrap_err().option,
        "obstacles"
    );
    assert_eq!(
        Generator::random_goals(10, 0, 1).unwrap_err().option,
        "world_m"
    );
    assert_eq!(Generator::circle(1).unwrap_err().option, "robots");
    assert_eq!(Generator::city_block(100_000).unwrap_err().option, "robots");
    // The largest accepted sizes are placed.
    let (robots, obstacles) = Generator::random_goals_capacity(6);
    let s = Generator::random_goals(robots, obstacles, 6)
        .unwrap()
        .generate(0, 0);
    assert_eq!((s.robots.len(), s.obstacles.len()), (robots, obstacles));
}
