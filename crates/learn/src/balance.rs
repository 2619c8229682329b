//! World-balanced loss: each training window's squared error divided by the starting model's
//! mean squared error in the window's world, so that every world counts by its error relative
//! to where it started instead of in metres².
//!
//! A mixed data set's plain mean-squared loss is dominated by its sensed windows, whose errors
//! are several times those of true-state windows: a model trained on it gives up precision on
//! true states for small gains under noise (`docs/notes/one-model.md`). A world here is what a
//! conditioned model is told: the noise level of the window's inputs (none: true states) and
//! the plant's command latency.

use candle_core::{Device, Tensor};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use swarmcast_core::rng;
use swarmcast_data::windows::Window;
use swarmcast_lstm::ModelConfig;

pub use crate::batch::WindowSource;
use crate::model::{compared, per_sample_mse, PredictorNet};
use crate::LearnError;

/// Training windows sampled to measure the starting model's error in each world.
pub const REFERENCE_WINDOWS: usize = 8_192;

/// One world's weight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldWeight {
    /// Noise level of the window's sensed inputs (std per axis, m); none for true states.
    pub position_std_m: Option<f32>,
    /// The plant's command latency (steps) recorded in the window's data set.
    pub command_delay_steps: usize,
    /// Sampled windows of this world.
    pub windows: usize,
    /// The starting model's mean squared error in this world (scaled units).
    pub reference_mse: f64,
    /// The loss weight: 1 / `reference_mse`, scaled so that the sampled windows' mean weight is 1.
    pub weight: f64,
}

impl WorldWeight {
    fn is(&self, position_std_m: Option<f32>, command_delay_steps: usize) -> bool {
        self.position_std_m == position_std_m && self.command_delay_steps == command_delay_steps
    }
}

/// The weight of every world met in the training windows.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WorldWeights {
    /// One entry per world, in the order first met.
    pub worlds: Vec<WorldWeight>,
}

impl WorldWeights {
    /// Measures `net`'s error in each world on up to [`REFERENCE_WINDOWS`] of `items` (a seeded
    /// sample; on positions with `position_loss`, [`compared`]) and weighs each world by its
    /// inverse.
    pub fn measure(
        net: &PredictorNet,
        source: WindowSource<'_>,
        items: &[(usize, Window)],
        cfg: &ModelConfig,
        batch: usize,
        seed: u64,
        position_loss: bool,
    ) -> Result<Self, LearnError> {
        let mut sample = items.to_vec();
        sample.shuffle(&mut rng::stream(seed, "world-weights", 0));
        sample.truncate(REFERENCE_WINDOWS);
        let mut worlds: Vec<WorldWeight> = Vec::new();
        for chunk in sample.chunks(batch.max(1)) {
            let b = source.batch(chunk, cfg)?;
            let errors = per_sample_mse(
                &compared(&net.forward(&b)?, position_loss)?,
                &compared(&b.target, position_loss)?,
            )?
            .to_vec1::<f32>()?;
            for (item, e) in chunk.iter().zip(errors) {
                let (std, delay) = source.world(item);
                let at = worlds.iter().position(|w| w.is(std, delay));
                let world = match at {
                    Some(i) => &mut worlds[i],
                    None => {
                        worlds.push(WorldWeight {
                            position_std_m: std,
                            command_delay_steps: delay,
                            windows: 0,
                            reference_mse: 0.0,
                            weight: 0.0,
                        });
                        worlds.last_mut().expect("just pushed")
                    }
                };
                world.windows += 1;
                world.reference_mse += f64::from(e);
            }
        }
        for w in &mut worlds {
            w.reference_mse /= w.windows as f64;
            if !(w.reference_mse.is_finite() && w.reference_mse > 0.0) {
                return Err(LearnError::Data(format!(
                    "`balance_worlds`: the starting model's error in the world with noise {:?} m \
                     and latency {} steps is {}, not a positive number",
                    w.position_std_m, w.command_delay_steps, w.reference_mse
                )));
            }
            w.weight = 1.0 / w.reference_mse;
        }
        let total: usize = worlds.iter().map(|w| w.windows).sum();
        let mean = worlds
            .iter()
            .map(|w| w.weight * w.windows as f64)
            .sum::<f64>()
            / total.max(1) as f64;
        for w in &mut worlds {
            w.weight /= mean;
        }
        Ok(Self { worlds })
    }

    /// The weight of `item`'s world; 1 for a world the sample did not meet.
    pub fn weight_of(&self, source: WindowSource<'_>, item: &(usize, Window)) -> f32 {
        let (std, delay) = source.world(item);
        self.worlds
            .iter()
            .find(|w| w.is(std, delay))
            .map_or(1.0, |w| w.weight as f32)
    }

    /// The weights of `items` as a (B,) tensor.
    pub fn tensor(
        &self,
        source: WindowSource<'_>,
        items: &[(usize, Window)],
    ) -> candle_core::Result<Tensor> {
        let w: Vec<f32> = items.iter().map(|i| self.weight_of(source, i)).collect();
        Tensor::from_vec(w, items.len(), &Device::Cpu)
    }
}

/// The mean of `weights` (B,) × each sample's mean squared error.
pub fn weighted_mse(
    prediction: &Tensor,
    target: &Tensor,
    weights: &Tensor,
) -> candle_core::Result<Tensor> {
    (per_sample_mse(prediction, target)? * weights)?.mean_all()
}
