//! The one-robot API: histories follow ids, not list positions.

use swarmcast_core::model::{Control, State, Vehicle, VehicleModel};
use swarmcast_core::observation::{EgoState, RobotObservation, TrackedObstacle, TrackedRobot};
use swarmcast_planners::{PlannerKind, RobotController, StepOutput};

/// Neighbour `id`'s scripted position at step `k` (m): straight lines across the ego's path.
fn neighbour(id: u64, k: usize) -> TrackedRobot {
    let t = k as f64 * 0.05;
    let (p0, v) = match id {
        3 => ([2.5, -2.0, 1.2], [0.0, 0.9, 0.0]),
        5 => ([1.0, 2.5, 1.3], [0.3, -0.8, 0.0]),
        8 => ([4.0, 0.3, 1.1], [-0.9, 0.0, 0.05]),
        _ => unreachable!(),
    };
    TrackedRobot::new(
        id,
        [p0[0] + v[0] * t, p0[1] + v[1] * t, p0[2] + v[2] * t],
        v,
    )
}

/// Who is in sight at step k: robot 3 always, robot 5 until step 40, robot 8 from step 20.
fn visible(k: usize) -> Vec<u64> {
    let mut ids = vec![3];
    if k < 40 {
        ids.push(5);
    }
    if k >= 20 {
        ids.push(8);
    }
    ids
}

/// Flies robot 0 for 60 steps on its own integrator; `order` permutes each step's lists and
/// `label` relabels ids. Returns every step's output.
fn fly(
    order: impl Fn(usize, &mut Vec<TrackedRobot>, &mut Vec<TrackedObstacle>),
    label: impl Fn(usize, u64) -> u64,
) -> Vec<StepOutput> {
    let mut robot = RobotController::builder(0, PlannerKind::Rnn)
        .build()
        .unwrap();
    let vehicle = VehicleModel::default();
    let mut state = State::from([-3.0, 0.0, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let mut outputs = Vec::new();
    for k in 0..60 {
        let mut robots: Vec<TrackedRobot> = visible(k)
            .into_iter()
            .map(|id| {
                let mut r = neighbour(id, k);
                r.id = label(k, id);
                r
            })
            .collect();
        let t = k as f64 * 0.05;
        let mut obstacles = vec![
            TrackedObstacle::new(
                1,
                [0.5, 3.0 - 0.7 * t, 0.9],
                [0.0, -0.7, 0.0],
                [0.4, 0.4, 0.9],
            ),
            TrackedObstacle::new(
                2,
                [-1.0, -3.5 + 0.6 * t, 0.9],
                [0.0, 0.6, 0.0],
                [0.4, 0.4, 0.9],
            ),
        ];
        order(k, &mut robots, &mut obstacles);
        let observation = RobotObservation::new(t, EgoState::from_state(&state), [3.0, 0.0, 1.2])
            .with_robots(robots)
            .with_obstacles(obstacles);
        let out = robot.step(observation).unwrap();
        let u: Control = out.command.control;
        state = vehicle.step(&state, &u);
        outputs.push(out);
    }
    outputs
}

fn no_reorder(_: usize, _: &mut Vec<TrackedRobot>, _: &mut Vec<TrackedObstacle>) {}

#[test]
fn appearing_disappearing_and_reordered_neighbours_give_the_id_consistent_commands() {
    let reference = fly(no_reorder, |_, id| id);
    // Every step a different order of robots and obstacles.
    let shuffled = fly(
        |k, robots, obstacles| {
            robots.reverse();
            let n = robots.len();
            robots.rotate_left(k % n);
            if k % 2 == 0 {
                obstacles.reverse();
            }
        },
        |_, id| id,
    );
    for (k, (a, b)) in reference.iter().zip(&shuffled).enumerate() {
        assert_eq!(a.command.control, b.command.control, "step {k}");
        assert_eq!(a.command.plan, b.command.plan, "step {k}");
        assert_eq!(a.prediction_ids, b.prediction_ids, "step {k}");
        assert_eq!(a.predictions_m, b.predictions_m, "step {k}");
    }
    // The neighbours that are in sight are the ones predicted.
    assert_eq!(reference[10].prediction_ids, vec![3, 5]);
    assert_eq!(reference[30].prediction_ids, vec![3, 5, 8]);
    assert_eq!(reference[50].prediction_ids, vec![3, 8]);
    // The ego moved and avoided nobody into a failure.
    assert!(reference.iter().all(|o| !o.command.solver_failed));
    // Not vacuous: swapping the labels of two neighbours mid-episode (their histories then belong
    // to the other one) changes what the robot predicts and does.
    let mislabelled = fly(no_reorder, |k, id| match (k >= 30, id) {
        (true, 3) => 5,
        (true, 5) => 3,
        _ => id,
    });
    assert_eq!(
        reference[29].command.control,
        mislabelled[29].command.control
    );
    let differs = (30..40).any(|k| reference[k].predictions_m != mislabelled[k].predictions_m);
    assert!(differs, "histories must follow ids");
}

#[test]
fn a_robot_alone_plans_with_every_planner() {
    // Nobody else in sight (a single-robot scenario): nothing to predict, still a plan.
    for kind in [
        PlannerKind::Rnn,
        PlannerKind::Cvm,
        PlannerKind::Bvc,
        PlannerKind::GoToGoal,
    ] {
        let mut robot = RobotController::builder(0, kind).build().unwrap();
        let obs = RobotObservation::new(
            0.0,
            EgoState::new([0.0, 0.0, 1.0], [0.0; 3]),
            [2.0, 0.0, 1.0],
        );
        let out = robot.step(obs).unwrap();
        assert!(
            out.command.control[1] > 0.0,
            "{kind}: pitch towards the goal"
        );
        assert!(out.prediction_ids.is_empty());
    }
}

#[test]
fn periods_without_an_observation_are_reported() {
    let mut robot = RobotController::builder(0, PlannerKind::Cvm)
        .build()
        .unwrap();
    let at = |t: f64| {
        RobotObservation::new(t, EgoState::new([0.0, 0.0, 1.0], [0.0; 3]), [2.0, 0.0, 1.0])
    };
    assert_eq!(robot.step(at(0.0)).unwrap().skipped_periods, 0);
    assert_eq!(robot.step(at(0.05)).unwrap().skipped_periods, 0);
    // 0.2 s later: four periods, three of them without an observation.
    assert_eq!(robot.step(at(0.25)).unwrap().skipped_periods, 3);
    // A little early or late still counts as the next period.
    assert_eq!(robot.step(at(0.29)).unwrap().skipped_periods, 0);
}

/// A track measured earlier (per-track sample time) plans as the same track carried to the
/// observation's time at its velocity.
#[test]
fn older_tracks_fly_as_their_extrapolation() {
    let run = |late: bool| {
        let mut robot = RobotController::builder(0, PlannerKind::Cvm)
            .build()
            .unwrap();
        let mut last = None;
        for k in 0..30 {
            let t = k as f64 * 0.05;
            let tracks = visible(k).into_iter().map(|id| {
                if late {
                    // Measured 0.15 s ago, at the scripted position of that time.
                    let earlier = neighbour(id, k.saturating_sub(3));
                    earlier.measured_at(t - 0.05 * k.min(3) as f64)
                } else {
                    neighbour(id, k)
                }
            });
            let observation =
                RobotObservation::new(t, EgoState::new([0.0, 0.0, 1.2], [0.0; 3]), [4.0, 0.0, 1.2])
                    .with_robots(tracks);
            last = Some(robot.step(observation).unwrap());
        }
        last.unwrap()
    };
    let (now, late) = (run(false), run(true));
    for (a, b) in now.command.control.iter().zip(&late.command.control) {
        assert!(
            (a - b).abs() < 1e-9,
            "{:?} vs {:?}",
            now.command.control,
            late.command.control
        );
    }
}

/// The closest the ego (radius 0.4 m) comes to a hovering neighbour 0.6 m beside its straight
/// path to the goal, flying `kind` for 140 steps; `radius_m`: the neighbour's tracked radius.
fn closest_pass(kind: PlannerKind, radius_m: Option<f64>) -> f64 {
    let mut robot = RobotController::builder(0, kind).build().unwrap();
    let vehicle = VehicleModel::default();
    let mut state = State::from([-3.0, 0.0, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let beside = [0.0, 0.6, 1.2];
    let mut closest = f64::INFINITY;
    for k in 0..140 {
        let mut neighbour = TrackedRobot::new(7, beside, [0.0; 3]);
        neighbour.radius_m = radius_m;
        let observation = RobotObservation::new(
            k as f64 * 0.05,
            EgoState::from_state(&state),
            [3.0, 0.0, 1.2],
        )
        .with_robots([neighbour]);
        let out = robot.step(observation).unwrap();
        state = vehicle.step(&state, &out.command.control);
        let d = (0..3).map(|i| (state[i] - beside[i]).powi(2)).sum::<f64>();
        closest = closest.min(d.sqrt());
    }
    closest
}

#[test]
fn a_neighbour_of_another_radius_is_kept_at_the_sum_of_the_radii() {
    for kind in [PlannerKind::Cvm, PlannerKind::Rnn, PlannerKind::Bvc] {
        // A 0.9 m neighbour is kept 1.3 m away (0.4 + 0.9) …
        let big = closest_pass(kind, Some(0.9));
        assert!(big > 1.25, "{kind:?}: {big}");
        // … where the predictive planners pass one of their own size closer (the BVC robot
        // swerves wide of any neighbour).
        if kind != PlannerKind::Bvc {
            let same = closest_pass(kind, None);
            assert!(
                same < 1.2 && big > same + 0.1,
                "{kind:?}: {same} against {big}"
            );
        }
    }
    // A radius that is no number is refused, naming the track.
    let mut robot = RobotController::builder(0, PlannerKind::Cvm)
        .build()
        .unwrap();
    let own = EgoState::new([0.0, 0.0, 1.2], [0.0; 3]);
    let bad = TrackedRobot::new(7, [1.0, 0.0, 1.2], [0.0; 3]).with_radius(-0.1);
    let err = robot
        .step(RobotObservation::new(0.0, own, [3.0, 0.0, 1.2]).with_robots([bad]))
        .unwrap_err();
    assert!(err.to_string().contains("robots[id 7].radius_m"), "{err}");
}

/// The commands of an rnn robot built from `[planner]` TOML flown 40 steps past robots 3, 5
/// and 8 (as floats, to compare bit for bit).
fn fly_config(planner: &str) -> Vec<[f64; 3]> {
    let config: swarmcast_planners::RobotConfig = toml::from_str(planner).unwrap();
    let mut robot = RobotController::from_config(0, &config).unwrap();
    let vehicle = VehicleModel::default();
    let mut state = State::from([-3.0, 0.0, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0]);
    (0..40)
        .map(|k| {
            let robots: Vec<TrackedRobot> =
                visible(k).into_iter().map(|id| neighbour(id, k)).collect();
            let t = k as f64 * 0.05;
            let observation =
                RobotObservation::new(t, EgoState::from_state(&state), [3.0, 0.0, 1.2])
                    .with_robots(robots);
            let u = robot.step(observation).unwrap().command.control;
            state = vehicle.step(&state, &u);
            [u[0], u[1], u[2]]
        })
        .collect()
}

#[test]
fn an_rnn_robot_config_chooses_its_predictors_products() {
    let shipped = fly_config("[planner]\nkind = \"rnn\"\n");
    // The shipped model's own products are bf16; f32 ones move the predictions, and so the
    // commands, by their rounding.
    assert_eq!(
        fly_config("[planner]\nkind = \"rnn\"\nproducts = \"bf16\"\n"),
        shipped
    );
    assert_ne!(
        fly_config("[planner]\nkind = \"rnn\"\nproducts = \"f32\"\n"),
        shipped
    );
    let refused = toml::from_str::<swarmcast_planners::RobotConfig>(
        "[planner]\nkind = \"cvm\"\nproducts = \"f32\"\n",
    )
    .unwrap_err()
    .to_string();
    assert!(refused.contains("`products`"), "{refused}");
}
