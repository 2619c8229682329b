//! Without a model named, an `rnn` team flies the shipped default for each scenario's world, and
//! the summary says which.

use swarmcast_core::scenario::{Generator, PlantSpec, SensingSpec};
use swarmcast_eval::{evaluate, NoProgress, Overrides, ScenarioSource, TeamSpec};

#[test]
fn each_world_flies_its_default_model_and_the_summary_names_it() {
    let pairwise = || ScenarioSource::builtin(Generator::PairwiseSwap);
    let latency = Overrides {
        plant: Some(PlantSpec {
            velocity_noise_std_mps: 0.0,
            command_delay_steps: 2,
        }),
        ..Overrides::default()
    };
    let filtered = Overrides {
        sensing: Some(SensingSpec {
            filter_velocities: true,
            ..SensingSpec::default()
        }),
        ..Overrides::default()
    };
    let sources = [
        pairwise(),
        pairwise().with_overrides(&latency),
        pairwise().with_overrides(&filtered),
    ];
    let teams = [
        TeamSpec::parse_with_model("rnn", None, None).unwrap(),
        TeamSpec::parse("cvm", None).unwrap(),
    ];
    let e = evaluate(&sources, &teams, 1, 0, &NoProgress).unwrap();
    let models: Vec<Option<&str>> = e.summaries.iter().map(|s| s.model.as_deref()).collect();
    assert_eq!(
        models,
        [
            Some("interaction-from-query-only"),
            None,
            Some("interaction-d4"),
            None,
            Some("interaction"),
            None,
        ]
    );
    // The chosen model is the one flown: the latency world's rnn episode differs from the same
    // episode flown with the exact-state default.
    let exact = TeamSpec::parse_with_model(
        "rnn",
        None,
        Some(&swarmcast_lstm::ModelSource::parse(
            "interaction-from-query-only",
        )),
    )
    .unwrap();
    let forced = evaluate(&sources[1..2], &[exact], 1, 0, &NoProgress).unwrap();
    assert_eq!(
        forced.summaries[0].model.as_deref(),
        Some("interaction-from-query-only")
    );
    let lengths = |m: &swarmcast_core::metrics::EpisodeMetrics| -> Vec<f64> {
        m.robots.iter().map(|r| r.length_m).collect()
    };
    assert_ne!(lengths(&forced.episodes[0]), lengths(&e.episodes[2]));
}
