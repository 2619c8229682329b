//! Plugs a predictor and a planner written outside swarmcast into its robot controller — as a
//! ROS 2 node would bring its own motion model. The controller keeps the id-keyed memory of
//! observations, checks each observation, times the step and compensates latency; the NMPC
//! plans against whatever the predictor says.
//!
//! Run: `cargo run --release -p swarmcast-planners --example custom_predictor`

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use swarmcast_core::model::{State, Vehicle, VehicleModel};
use swarmcast_core::observation::{EgoState, RobotObservation, TrackedRobot};
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::world::{distance, Vec3};
use swarmcast_planners::{
    GoToGoal, PlanInput, PlannerKind, RobotController, RobotPlanner, StepOutput,
};

/// Constant acceleration, estimated from each neighbour's last two velocity samples and capped
/// at `max_accel_mps2`: the kind of model a robot team may already run in its own stack.
struct ConstantAcceleration {
    dt_s: f64,
    max_accel_mps2: f64,
    calls: Arc<AtomicUsize>,
}

impl Predictor for ConstantAcceleration {
    fn name(&self) -> String {
        "constant-acceleration".into()
    }

    fn predict(
        &mut self,
        memory: &ObservationMemory,
        _ego: usize,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    ) {
        self.calls.fetch_add(1, Ordering::Relaxed);
        for (q, &j) in queries.iter().enumerate() {
            let now = memory.robot(0, j);
            let before = memory.robot(1, j);
            let mut a = [0.0; 3];
            for k in 0..3 {
                a[k] = ((now.velocity[k] - before.velocity[k]) / self.dt_s)
                    .clamp(-self.max_accel_mps2, self.max_accel_mps2);
            }
            for step in 1..=horizon {
                let t = step as f64 * self.dt_s;
                for k in 0..3 {
                    out[q * horizon + step - 1][k] =
                        now.position[k] + now.velocity[k] * t + 0.5 * a[k] * t * t;
                }
            }
        }
    }
}

/// Your own planner: swarmcast's go-to-goal baseline, wrapped to record what the controller
/// hands it (here: how many of its own commands are still in flight).
struct Recording {
    inner: GoToGoal,
    in_flight_seen: Arc<AtomicUsize>,
}

impl RobotPlanner for Recording {
    fn name(&self) -> String {
        "recording go-to-goal".into()
    }

    fn plan(&mut self, input: &PlanInput<'_>, out: &mut StepOutput) {
        self.in_flight_seen
            .store(input.commands_in_flight.len(), Ordering::Relaxed);
        self.inner.plan(input, out);
    }
}

/// Four robots cross in pairs, each predicting the others with the constant-acceleration model.
/// Returns (goals reached, smallest robot–robot distance in m, predictor calls).
fn fly_with_own_predictor() -> (usize, f64, usize) {
    let dt = 0.05;
    let starts = [
        [-3.0, 0.2, 1.2],
        [3.0, -0.2, 1.2],
        [0.2, -3.0, 1.2],
        [-0.2, 3.0, 1.2],
    ];
    let goals = [
        [3.0, 0.2, 1.2],
        [-3.0, -0.2, 1.2],
        [0.2, 3.0, 1.2],
        [-0.2, -3.0, 1.2],
    ];
    let calls = Arc::new(AtomicUsize::new(0));
    let mut robots: Vec<RobotController> = (0..4)
        .map(|id| {
            let own = ConstantAcceleration {
                dt_s: dt,
                max_accel_mps2: 3.0,
                calls: calls.clone(),
            };
            RobotController::builder(id, PlannerKind::Cvm)
                .predictor(own, 2)
                .build()
                .expect("valid config")
        })
        .collect();
    let plant = VehicleModel::default();
    let mut states: Vec<State> = starts.iter().map(|p| plant.rest_state(*p)).collect();
    let mut reached = [false; 4];
    let mut closest = f64::INFINITY;
    let mut t = 0.0;
    while t < 20.0 && !reached.iter().all(|r| *r) {
        let mut controls = Vec::new();
        for (i, robot) in robots.iter_mut().enumerate() {
            let others = (0..4).filter(|&j| j != i).map(|j| {
                let s = &states[j];
                TrackedRobot::new(j as u64, [s[0], s[1], s[2]], [s[3], s[4], s[5]])
            });
            let observation = RobotObservation::new(t, EgoState::from_state(&states[i]), goals[i])
                .with_robots(others);
            let out = robot.step(observation).expect("a valid observation");
            controls.push(out.command.control);
        }
        for (state, u) in states.iter_mut().zip(&controls) {
            *state = plant.step(state, u);
        }
        t += dt;
        for i in 0..4 {
            let p = [states[i][0], states[i][1], states[i][2]];
            reached[i] |= distance(&p, &goals[i]) < 0.1;
            for j in (i + 1)..4 {
                closest = closest.min(distance(&p, &[states[j][0], states[j][1], states[j][2]]));
            }
        }
    }
    let calls = calls.load(Ordering::Relaxed);
    (reached.iter().filter(|r| **r).count(), closest, calls)
}

fn main() {
    let (reached, closest, calls) = fly_with_own_predictor();
    println!(
        "{reached}/4 goals reached with the constant-acceleration predictor ({calls} calls); \
         closest approach {closest:.2} m (2r = 0.8 m)"
    );
    // A planner of your own, inside the controller (with 2 steps of latency compensation).
    let seen = Arc::new(AtomicUsize::new(0));
    let mut robot = RobotController::builder(3, PlannerKind::GoToGoal)
        .planner(
            Recording {
                inner: GoToGoal::new(VehicleModel::default()),
                in_flight_seen: seen.clone(),
            },
            5,
        )
        .latency_compensation_steps(2)
        .build()
        .expect("valid config");
    let ego = EgoState::from_state(&VehicleModel::default().rest_state([0.0, 0.0, 1.2]));
    let out = robot
        .step(RobotObservation::new(0.0, ego, [2.0, 0.0, 1.2]))
        .expect("a valid observation");
    println!(
        "{}: command {:?}, {} own commands in flight",
        robot.name(),
        out.command.control,
        seen.load(Ordering::Relaxed)
    );
}

#[test]
fn robots_with_a_predictor_of_their_own_reach_their_goals_without_collision() {
    let (reached, closest, calls) = fly_with_own_predictor();
    assert_eq!(reached, 4);
    assert!(closest >= 0.8, "closest approach {closest} m");
    assert!(
        calls > 100,
        "the NMPC planned against the own predictor ({calls} calls)"
    );
}

#[test]
fn the_predictions_reported_are_the_own_predictors() {
    let calls = Arc::new(AtomicUsize::new(0));
    let own = ConstantAcceleration {
        dt_s: 0.05,
        max_accel_mps2: 3.0,
        calls: calls.clone(),
    };
    let mut robot = RobotController::builder(1, PlannerKind::Rnn)
        .predictor(own, 2)
        .build()
        .unwrap();
    assert_eq!(robot.name(), "constant-acceleration");
    // A neighbour accelerating along x at 1 m/s²: seen at 1.0 then 1.05 m/s.
    let ego = EgoState::from_state(&VehicleModel::default().rest_state([0.0, 0.0, 1.2]));
    for (k, v) in [1.0, 1.05].into_iter().enumerate() {
        let t = k as f64 * 0.05;
        let x = 2.0 + v * t;
        let obs = RobotObservation::new(t, ego, [0.0, 3.0, 1.2]).with_robots([TrackedRobot::new(
            9,
            [x, 0.0, 1.2],
            [v, 0.0, 0.0],
        )]);
        let out = robot.step(obs).unwrap();
        if k == 1 {
            let p = out.prediction(9).expect("the neighbour is predicted");
            let one_second = p[19];
            // x + v·t + a·t²/2 with a = 1 m/s² at t = 1 s.
            assert!(
                (one_second[0] - (x + 1.05 + 0.5)).abs() < 1e-9,
                "{one_second:?}"
            );
        }
    }
    assert_eq!(calls.load(Ordering::Relaxed), 2);
    // A robot that does not predict cannot take a predictor.
    let own = ConstantAcceleration {
        dt_s: 0.05,
        max_accel_mps2: 3.0,
        calls,
    };
    let Err(err) = RobotController::builder(2, PlannerKind::Bvc)
        .predictor(own, 2)
        .build()
    else {
        panic!("a bvc robot took a predictor");
    };
    assert!(err.to_string().contains("predictor"), "{err}");
}

#[test]
fn a_planner_of_ones_own_gets_the_controllers_memory_and_latency_compensation() {
    let seen = Arc::new(AtomicUsize::new(usize::MAX));
    let planner = Recording {
        inner: GoToGoal::new(VehicleModel::default()),
        in_flight_seen: seen.clone(),
    };
    let mut robot = RobotController::builder(3, PlannerKind::GoToGoal)
        .planner(planner, 5)
        .latency_compensation_steps(2)
        .build()
        .unwrap();
    let ego = EgoState::from_state(&VehicleModel::default().rest_state([0.0, 0.0, 1.2]));
    let out = robot
        .step(RobotObservation::new(0.0, ego, [2.0, 0.0, 1.2]))
        .unwrap();
    assert_eq!(
        seen.load(Ordering::Relaxed),
        2,
        "two own commands in flight"
    );
    assert!(out.command.control.iter().any(|u| *u != 0.0), "it flies");
    assert_eq!(robot.memory().capacity(), 5);
    // A second observation at the same time is refused by the controller, not the planner.
    assert!(robot
        .step(RobotObservation::new(0.0, ego, [2.0, 0.0, 1.2]))
        .is_err());
}
