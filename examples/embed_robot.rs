//! Embeds swarmcast's decentralized RNN-MPC robots in a loop of your own: your simulator (or
//! your robot's state estimator) owns the world; each robot gets one id-keyed, time-stamped
//! observation per control period and returns its command. No swarmcast simulator is involved.
//!
//! Run: `cargo run --release --example embed_robot`

use swarmcast_core::model::{State, Vehicle, VehicleModel};
use swarmcast_core::observation::{EgoState, RobotObservation, TrackedObstacle, TrackedRobot};
use swarmcast_core::world::distance;
use swarmcast_planners::{PlannerKind, RobotController};

/// Three robots with ids of your choosing cross a room while a person walks through it.
/// Returns (goals reached, smallest robot–robot distance in m, seconds flown).
fn fly() -> (usize, f64, f64) {
    let dt = 0.05;
    let ids = [11u64, 42, 7];
    let starts = [[-3.0, 0.0, 1.2], [2.0, -2.5, 1.2], [2.0, 2.5, 1.2]];
    let goals = [[3.0, 0.0, 1.2], [-2.0, 2.5, 1.2], [-2.0, -2.5, 1.2]];
    // One controller per robot, each built from its own config (the shipped model by default).
    let mut robots: Vec<RobotController> = ids
        .iter()
        .map(|&id| {
            RobotController::builder(id, PlannerKind::Rnn)
                .build()
                .expect("valid config")
        })
        .collect();
    // "Your simulator": here the Bebop 2 model stepped at 20 Hz, and one walking person.
    let plant = VehicleModel::default();
    let mut states: Vec<State> = starts.iter().map(|p| plant.rest_state(*p)).collect();
    let mut person = ([0.0, -4.0, 0.9], [0.0, 0.8, 0.0]);
    let mut reached = [false; 3];
    let mut closest = f64::INFINITY;
    let mut t = 0.0;
    while t < 20.0 && !reached.iter().all(|r| *r) {
        let mut controls = Vec::with_capacity(robots.len());
        for (i, robot) in robots.iter_mut().enumerate() {
            // What robot i observes: the others by id (any order), the person as an obstacle.
            let others = (0..ids.len()).filter(|&j| j != i).map(|j| {
                let s = &states[j];
                TrackedRobot::new(ids[j], [s[0], s[1], s[2]], [s[3], s[4], s[5]])
            });
            let observation = RobotObservation::new(t, EgoState::from_state(&states[i]), goals[i])
                .with_robots(others)
                .with_obstacles([TrackedObstacle::new(1, person.0, person.1, [0.4, 0.4, 0.9])]);
            let out = robot.step(observation).expect("a valid observation");
            controls.push(out.command.control);
        }
        for (state, u) in states.iter_mut().zip(&controls) {
            *state = plant.step(state, u);
        }
        for k in 0..3 {
            person.0[k] += dt * person.1[k];
        }
        t += dt;
        for i in 0..3 {
            let p = [states[i][0], states[i][1], states[i][2]];
            reached[i] |= distance(&p, &goals[i]) < 0.1;
            for j in (i + 1)..3 {
                closest = closest.min(distance(&p, &[states[j][0], states[j][1], states[j][2]]));
            }
        }
    }
    (reached.iter().filter(|r| **r).count(), closest, t)
}

fn main() {
    let (reached, closest, t) = fly();
    println!("{reached}/3 goals reached in {t:.2} s; closest approach {closest:.2} m (2r = 0.8 m)");
}

#[test]
fn three_embedded_robots_reach_their_goals_without_collision() {
    let (reached, closest, _) = fly();
    assert_eq!(reached, 3);
    assert!(closest >= 0.8, "closest approach {closest} m");
}
