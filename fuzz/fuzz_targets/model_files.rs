//! Any bytes as a model's `config.json` (with the shipped weights) and as its weights (with the
//! shipped config): loading never panics, and a model that loads predicts finite numbers.
#![no_main]

use libfuzzer_sys::fuzz_target;
use swarmcast_lstm::network::Network;
use swarmcast_lstm::{LstmPredictor, ModelConfig, ShippedModel};
use swarmcast_core::observation::AgentObservation;
use swarmcast_core::predict::{ObservationMemory, Predictor};

fn exercise(network: Network) {
    let mut predictor = LstmPredictor::new(network);
    let history = predictor.network().config.history.min(50);
    let mut memory = ObservationMemory::new(history.max(1));
    for k in 0..history {
        let t = k as f64 * 0.05;
        let robots = [
            AgentObservation { position: [t, 0.0, 1.0], velocity: [1.0, 0.0, 0.0] },
            AgentObservation { position: [2.0 - t, 0.1, 1.0], velocity: [-1.0, 0.0, 0.0] },
        ];
        memory.record_frame(k, 0.05, &robots, &[]);
    }
    let mut out = vec![[0.0; 3]; 2 * 5];
    predictor.predict(&memory, usize::MAX, &[0, 1], 5, &mut out);
    assert!(out.iter().flatten().all(|x| x.is_finite()), "non-finite prediction from a loaded model");
}

fuzz_target!(|data: &[u8]| {
    let shipped = ShippedModel::Interaction;
    // 1. The bytes as config.json.
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(config) = ModelConfig::from_json_str(text, "fuzz/config.json") {
            if let Ok(network) = Network::from_bytes(shipped.weights(), "shipped", config) {
                exercise(network);
            }
        }
    }
    // 2. The bytes as model.safetensors.
    let config = ModelConfig::from_json_str(shipped.config_json(), "shipped").expect("shipped config");
    if let Ok(network) = Network::from_bytes(data, "fuzz/model.safetensors", config) {
        exercise(network);
    }
});
