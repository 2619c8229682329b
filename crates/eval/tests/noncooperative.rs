//! Mixed teams: the collisions of the mixed-in robots among themselves are told apart from those
//! of the team's own robots.

use swarmcast_core::scenario::Generator;
use swarmcast_eval::{evaluate, NoProgress, ScenarioSource, TeamSpec};

#[test]
fn two_go_to_goal_partners_collide_but_the_cvm_robots_do_not() {
    let sources = [ScenarioSource::builtin(Generator::SymmetricSwap)];
    let teams = [
        TeamSpec::parse("cvm+go-to-goal:2", None).unwrap(),
        TeamSpec::parse("cvm", None).unwrap(),
    ];
    let e = evaluate(&sources, &teams, 2, 0, &NoProgress).unwrap();
    let mixed = &e.summaries[0];
    // Robots 0 and 3 ignore everybody and are each other's swap partners.
    assert_eq!(mixed.collision_instances, 2);
    assert_eq!(mixed.own_robot_collision_instances, Some(0));
    assert!(e.episodes[..2]
        .iter()
        .all(|m| m.colliding_pairs == vec![[0, 3]]));
    assert_eq!(e.summaries[1].own_robot_collision_instances, None);
}
