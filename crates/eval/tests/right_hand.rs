//! The decentralized planners' right-hand rule (`[planner.mpc] right_hand_turn_rad`,
//! `swarmcast_planners::right_hand`): in the symmetric swap, where six robots converge on the
//! centre, robots that predict their neighbours at constant velocity brake together without it
//! (8.97 s mean on seed 1's 50 instances) and flow round the centre with it (6.34 s).

use swarmcast_core::metrics::EpisodeMetrics;
use swarmcast_core::scenario::{Generator, Scenario};
use swarmcast_core::sim::Simulation;
use swarmcast_eval::TeamSpec;

fn fly(planner: &str, scenario: &Scenario) -> EpisodeMetrics {
    let team = TeamSpec::parse(planner, None).unwrap();
    let mut team = team.build(scenario, false).unwrap();
    EpisodeMetrics::from_log(&Simulation::new(scenario, 0).run(team.as_mut()))
}

fn mean_duration_s(m: &EpisodeMetrics) -> f64 {
    let durations: Vec<f64> = m.robots.iter().filter_map(|r| r.duration_s).collect();
    assert_eq!(durations.len(), m.robots.len(), "a robot did not arrive");
    durations.iter().sum::<f64>() / durations.len() as f64
}

#[test]
fn the_right_hand_rule_lets_converging_robots_through_the_symmetric_swap_sooner() {
    let (mut with_rule, mut without) = (0.0, 0.0);
    for k in 0..3 {
        let scenario = Generator::SymmetricSwap.generate(k, 1);
        assert!(
            scenario.planner.guide.right_hand_turn_rad > 0.0,
            "on by default"
        );
        let mut paper = scenario.clone();
        paper.planner = paper.planner.without_right_hand_rule();
        for (total, s) in [(&mut with_rule, &scenario), (&mut without, &paper)] {
            let m = fly("cvm", s);
            assert!(!m.collision && !m.timeout, "instance {k}");
            *total += mean_duration_s(&m);
        }
    }
    assert!(
        with_rule < 0.9 * without,
        "with the rule {with_rule:.2} s, without {without:.2} s (3 instances)"
    );
}
