//! Loads a learned model and predicts: two robots approach each other head-on, and the
//! interaction-aware model's second of prediction for one of them is printed beside the
//! constant-velocity extrapolation.
//!
//! Run: `cargo run --release --example predict [MODEL_DIR]` (default: the shipped model)

use swarmcast_core::observation::AgentObservation;
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_lstm::ModelSource;
use swarmcast_planners::ConstantVelocityPredictor;

/// Predicted positions (m) of robot 1 after a second of head-on approach, by the model and by
/// constant velocity.
fn predict(model: &ModelSource) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut predictor = model.predictor().expect("a loadable model");
    let history = predictor.network().config.history;
    let horizon = predictor.network().config.horizon;
    let mut memory = ObservationMemory::new(history);
    for k in 0..history {
        let t = k as f64 * 0.05;
        let robots = [
            AgentObservation {
                position: [-2.0 + 1.2 * t, 0.0, 1.2],
                velocity: [1.2, 0.0, 0.0],
            },
            AgentObservation {
                position: [2.0 - 1.2 * t, 0.05, 1.2],
                velocity: [-1.2, 0.0, 0.0],
            },
        ];
        memory.record_frame(k, 0.05, &robots, &[]);
    }
    let mut learned = vec![[0.0; 3]; horizon];
    predictor.predict(&memory, 0, &[1], horizon, &mut learned);
    let mut cvm = vec![[0.0; 3]; horizon];
    ConstantVelocityPredictor.predict(&memory, 0, &[1], horizon, &mut cvm);
    (learned, cvm)
}

fn main() {
    let model = match std::env::args()
        .nth(1)
        .map(|text| ModelSource::parse(&text))
    {
        None => ModelSource::default(),
        Some(Ok(model)) => model,
        Some(Err(e)) => {
            eprintln!("predict: {e}");
            std::process::exit(2);
        }
    };
    let (learned, cvm) = predict(&model);
    println!(
        "robot 1 in 1 s: model {:.2?} m, constant velocity {:.2?} m",
        learned.last().unwrap(),
        cvm.last().unwrap()
    );
}

#[test]
fn the_model_predicts_a_plausible_second_of_motion() {
    let (learned, cvm) = predict(&ModelSource::default());
    let end = learned.last().unwrap();
    // Still moving towards −x at a realistic speed (0.5–2 m/s over the second) …
    let travelled = 0.8 - end[0];
    assert!((0.3..2.2).contains(&travelled), "{end:?}");
    // … and not simply the constant-velocity line.
    let gap = (0..3)
        .map(|d| (end[d] - cvm.last().unwrap()[d]).abs())
        .fold(0.0, f64::max);
    assert!(gap > 0.01, "model {end:?} vs cvm {:?}", cvm.last().unwrap());
}
