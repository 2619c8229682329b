//! One default everywhere: without a model named, an `rnn` team flies the shipped default in
//! every world (true states, estimated states, a non-ideal plant), the summary says so, and each
//! robot tells the model its world, so that the same model predicts differently in each.

use swarmcast_core::scenario::{Generator, PlantSpec, SensingSpec};
use swarmcast_eval::{evaluate, NoProgress, Overrides, ScenarioSource, TeamSpec};
use swarmcast_lstm::{Condition, ModelSource};
use swarmcast_planners::{RobotConfig, RobotPlannerConfig};

#[test]
fn every_world_flies_the_one_default_and_the_summary_names_it() {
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
    let default = Some("interaction-conditioned");
    assert_eq!(models, [default, None, default, None, default, None]);
    // The library's one-robot config flies the same default.
    let RobotPlannerConfig::Rnn(rnn) = RobotConfig::default().planner else {
        panic!("the default robot flies rnn")
    };
    assert_eq!(rnn.model, ModelSource::default());
    assert_eq!(rnn.condition, Condition::TRUE_STATES);
}

#[test]
fn the_default_model_reads_the_world_it_is_told() {
    // The same history, told three worlds: three predictions.
    let mut memory = swarmcast_core::predict::ObservationMemory::new(20);
    for k in 0..20 {
        let t = k as f64 * 0.05;
        let robots = [
            swarmcast_core::sim::AgentObservation {
                position: [-2.0 + t, 0.0, 1.2],
                velocity: [1.0, 0.0, 0.0],
            },
            swarmcast_core::sim::AgentObservation {
                position: [2.0 - t, 0.1, 1.2],
                velocity: [-1.0, 0.0, 0.0],
            },
        ];
        memory.record_frame(k, 0.05, &robots, &[]);
    }
    let predict = |condition: Condition| {
        use swarmcast_core::predict::Predictor;
        let mut p = ModelSource::default()
            .predictor()
            .unwrap()
            .with_condition(condition);
        let mut out = vec![[0.0; 3]; 20];
        p.predict(&memory, 0, &[1], 20, &mut out);
        out[19]
    };
    let truth = predict(Condition::TRUE_STATES);
    let noisy = predict(Condition {
        estimated: true,
        position_std_m: 0.02,
        command_delay_s: 0.0,
    });
    let late = predict(Condition {
        command_delay_s: 0.2,
        ..Condition::TRUE_STATES
    });
    assert_ne!(truth, noisy);
    assert_ne!(truth, late);
}
