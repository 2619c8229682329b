//! The decentralized planners: constant-velocity prediction, buffered Voronoi cells, mixed teams.

use swarmcast_core::config::BvcSettings;
use swarmcast_core::metrics::EpisodeMetrics;
use swarmcast_core::observation::AgentObservation;
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::Simulation;
use swarmcast_core::world::distance;
use swarmcast_mpc::MpcConfig;
use swarmcast_planners::{
    BufferedVoronoi, ConstantVelocityPredictor, Decentralized, PlannerKind, RobotController,
};

fn record(memory: &mut ObservationMemory, step: usize, robots: &[AgentObservation]) {
    memory.record_frame(step, 0.05, robots, &[]);
}

#[test]
fn cvm_extrapolates_the_latest_velocity() {
    let mut memory = ObservationMemory::new(20);
    // Robot 1 turns: first along +x, then along +y at 0.8 m/s; CVM must use the latest velocity.
    for step in 0..5 {
        let v = if step < 4 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 0.8, 0.1]
        };
        let robots = [
            AgentObservation::default(),
            AgentObservation {
                position: [1.0 + 0.05 * step as f64, 2.0, 1.0],
                velocity: v,
            },
            AgentObservation {
                position: [-1.0, -1.0, 1.5],
                velocity: [0.0; 3],
            },
        ];
        record(&mut memory, step, &robots);
    }
    let mut out = vec![[0.0; 3]; 2 * 20];
    ConstantVelocityPredictor.predict(&memory, 0, &[1, 2], 20, &mut out);
    // Query 1, step 1 (0.05 s) and step 20 (1 s).
    let p0 = [1.2, 2.0, 1.0];
    for (k, expected) in [(1usize, [1.2, 2.04, 1.005]), (20, [1.2, 2.8, 1.1])] {
        for d in 0..3 {
            assert!(
                (out[k - 1][d] - expected[d]).abs() < 1e-12,
                "step {k}: {:?}",
                out[k - 1]
            );
        }
    }
    assert!((distance(&out[19], &p0) - (0.8f64.powi(2) + 0.1f64.powi(2)).sqrt()).abs() < 1e-12);
    // A robot at rest stays put.
    assert!(out[20..].iter().all(|p| *p == [-1.0, -1.0, 1.5]));
}

#[test]
fn bvc_cell_contains_its_robot_and_excludes_buffered_neighbours() {
    let bvc = BufferedVoronoi::new(MpcConfig::default(), BvcSettings::default(), 4, 0);
    let positions = [
        [0.0, 0.0, 1.0],
        [2.0, 0.0, 1.0],
        [0.0, 1.5, 1.2],
        [-1.0, -1.2, 1.4],
    ];
    let r = 0.4;
    for ego in 0..positions.len() {
        let cell = bvc.cell(&positions, ego, r);
        assert_eq!(cell.len(), 3);
        let inside = |p: &[f64; 3], margin: f64| {
            cell.iter()
                .all(|(n, b)| n[0] * p[0] + n[1] * p[1] + n[2] * p[2] <= b - margin)
        };
        assert!(
            inside(&positions[ego], 0.0),
            "robot {ego} outside its own cell"
        );
        for (j, q) in positions.iter().enumerate().filter(|(j, _)| *j != ego) {
            assert!(!inside(q, 0.0), "neighbour {j} inside robot {ego}'s cell");
            // Nothing within r of the neighbour is in the cell either: the cell is buffered.
            let to_ego = {
                let d = distance(&positions[ego], q);
                [
                    (positions[ego][0] - q[0]) / d,
                    (positions[ego][1] - q[1]) / d,
                    (positions[ego][2] - q[2]) / d,
                ]
            };
            for dir in [
                [1.0, 0.0, 0.0],
                [-1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, -1.0, 0.0],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, -1.0],
                to_ego,
            ] {
                let near = [q[0] + r * dir[0], q[1] + r * dir[1], q[2] + r * dir[2]];
                assert!(
                    !inside(&near, 1e-9),
                    "point {near:?} within r of neighbour {j} is in robot {ego}'s cell"
                );
            }
        }
        // Two cells are at least 2r apart along the shared (rotated) face normal.
        for j in (0..positions.len()).filter(|j| *j != ego) {
            let other = bvc.cell(&positions, j, r);
            let k_ego = if j < ego { j } else { j - 1 };
            let k_other = if ego < j { ego } else { ego - 1 };
            let (n1, b1) = cell[k_ego];
            let (n2, b2) = other[k_other];
            for d in 0..3 {
                assert!((n1[d] + n2[d]).abs() < 1e-12, "faces share one plane");
            }
            // n1ᵀp ≤ b1 and −n1ᵀp ≤ b2 ⇒ the gap between the half-spaces is −(b1 + b2) ≥ 2r.
            assert!(-(b1 + b2) >= 2.0 * r - 1e-12, "gap {}", -(b1 + b2));
        }
    }
}

const HEAD_ON: &str = r#"
name = "head-on"
time_limit_s = 25.0
[[robots]]
start_m = [-2.5, 0.0, 1.2]
goal_m = [2.5, 0.0, 1.2]
[[robots]]
start_m = [2.5, 0.0, 1.2]
goal_m = [-2.5, 0.0, 1.2]
"#;

/// A team of `kind` robots for `scenario` (robot i has id i).
fn team(kind: PlannerKind, scenario: &Scenario, latency: usize) -> Decentralized {
    Decentralized::new(
        (0..scenario.robots.len())
            .map(|i| {
                RobotController::builder(i as u64, kind)
                    .scenario(scenario)
                    .latency_compensation_steps(latency)
                    .build()
                    .unwrap()
            })
            .collect(),
    )
}

fn episode(kind: PlannerKind) -> EpisodeMetrics {
    let scenario = Scenario::from_toml_str(HEAD_ON, "head-on.toml").unwrap();
    EpisodeMetrics::from_log(&Simulation::new(&scenario, 2).run(&mut team(kind, &scenario, 0)))
}

#[test]
fn two_bvc_robots_head_on_never_violate_2r() {
    let m = episode(PlannerKind::Bvc);
    assert!(!m.collision, "{m:?}");
    assert!(
        m.min_separation_m >= 0.8,
        "min separation {}",
        m.min_separation_m
    );
    assert!(
        !m.timeout,
        "the right-hand rule resolves the symmetric deadlock: {m:?}"
    );
}

#[test]
fn two_cvm_robots_head_on_swap() {
    let m = episode(PlannerKind::Cvm);
    assert!(!m.collision && !m.timeout, "{m:?}");
}

/// Two robots far apart (no interaction), the second scenario with 4 steps of command latency.
fn solo_pair(delay: usize) -> Scenario {
    let text = format!(
        r#"
name = "solo-pair"
time_limit_s = 12.0
[plant]
command_delay_steps = {delay}
[[robots]]
start_m = [-3.0, 0.0, 1.2]
goal_m = [3.0, 0.0, 1.2]
[[robots]]
start_m = [-3.0, 4.0, 1.5]
goal_m = [3.0, 4.5, 1.2]
"#
    );
    Scenario::from_toml_str(&text, "solo-pair.toml").unwrap()
}

#[test]
fn latency_compensation_replays_the_ideal_flight_delay_steps_later() {
    let cvm = |scenario: &Scenario, latency: usize| {
        team(PlannerKind::Cvm, scenario, latency).sequential()
    };
    let (ideal_world, delayed) = (solo_pair(0), solo_pair(4));
    let ideal = Simulation::new(&ideal_world, 3).run(&mut cvm(&ideal_world, 0));
    let compensated = Simulation::new(&delayed, 3).run(&mut cvm(&delayed, 4));
    let late = Simulation::new(&delayed, 3).run(&mut cvm(&delayed, 0));
    // Without noise the state predicted through the commands in flight is exact, so the robots
    // plan exactly the ideal plan, and fly it 4 steps later (they hover until then).
    assert_eq!(compensated.frames.len(), ideal.frames.len() + 4);
    for (t, frame) in ideal.frames.iter().enumerate() {
        for (a, b) in frame.states.iter().zip(&compensated.frames[t + 4].states) {
            let gap = a
                .iter()
                .zip(b.iter())
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(gap < 1e-9, "frame {t}: {gap}");
        }
    }
    // Planning from the measured state instead flies differently (and here, longer).
    let (m_ideal, m_late) = (
        EpisodeMetrics::from_log(&ideal),
        EpisodeMetrics::from_log(&late),
    );
    let d_ideal = m_ideal.robots[0].duration_s.unwrap();
    let d_late = m_late.robots[0].duration_s.unwrap();
    assert!(d_late > d_ideal + 0.2 + 1e-9, "{d_late} vs {d_ideal}");
}
