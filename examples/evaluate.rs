//! Runs an evaluation from code: the CVM and RNN-MPC teams on symmetric swaps, summarised as
//! the paper's Table I rows. Deterministic: the same seed gives the same table on any machine
//! load and thread count.
//!
//! Run: `cargo run --release --example evaluate`

use swarmcast_core::scenario::Generator;
use swarmcast_eval::tables::summary_markdown;
use swarmcast_eval::{evaluate, Evaluation, NoProgress, ScenarioSource, TeamSpec};
use swarmcast_planners::PlannerKind;

fn table(instances: u64) -> Evaluation {
    let scenarios = [ScenarioSource::builtin(Generator::SymmetricSwap)];
    let teams = [
        TeamSpec::uniform(PlannerKind::Cvm),
        // `rnn` on the shipped interaction-aware model.
        TeamSpec::parse_with_model("rnn", None, None).expect("shipped model"),
    ];
    evaluate(&scenarios, &teams, instances, 0, &NoProgress).expect("valid evaluation")
}

fn main() {
    print!("{}", summary_markdown(&table(4).summaries));
}

#[test]
fn both_teams_swap_without_collision() {
    let result = table(2);
    for row in &result.summaries {
        assert_eq!(row.collision_instances, 0, "{}", row.planner);
        assert_eq!(row.timeouts, 0, "{}", row.planner);
    }
    assert_eq!(result.episodes.len(), 4);
}
