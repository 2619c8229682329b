//! The learned predictor behind the core's [`Predictor`] seam: features from the robot's own
//! memory, one batched forward pass for all neighbours, velocities integrated from the current
//! positions (forward Euler, as the original: p̂_{t+k} = p̂_{t+k−1} + Δt·v̂_{t+k}).

use std::path::Path;
use std::sync::Arc;

use swarmcast_core::neighbourhood::{Candidate, Neighbourhood, Role, Selector};
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::world::Vec3;

use crate::condition::Condition;
use crate::config::{ModelKind, Products};
use crate::features::{write_neighbour_features, write_query_features, History, MemoryHistory};
use crate::network::{Network, Workspace};
use crate::ModelError;

/// An LSTM predictor (interaction-aware or query-only) with its buffers.
///
/// Clones share the network's weights (one copy per process stays hot in the cache when many
/// robots run on one core) and own their buffers.
///
/// Each predicted robot's environment encoder takes the robots and obstacles of its own
/// [`Neighbourhood`] (everyone unless [`LstmPredictor::with_neighbourhood`] says otherwise), so
/// that a prediction's cost is bounded whatever the team's size.
#[derive(Clone, Debug)]
pub struct LstmPredictor {
    network: Arc<Network>,
    workspace: Workspace,
    query_buf: Vec<f32>,
    others_buf: Vec<f32>,
    obstacles_buf: Vec<f32>,
    label: String,
    neighbourhood: Neighbourhood,
    selector: Selector,
    chosen_robots: Vec<usize>,
    chosen_obstacles: Vec<usize>,
    others_at: Vec<usize>,
    obstacles_at: Vec<usize>,
    condition: Condition,
    /// The condition's inputs for this network (empty for an unconditioned one).
    condition_inputs: Vec<f32>,
    /// Predicted velocities of the last [`Predictor::predict`] call (m/s), kept so that a warm
    /// call reuses its memory.
    velocities: Vec<f32>,
}

impl LstmPredictor {
    /// Wraps a loaded network.
    pub fn new(network: Network) -> Self {
        Self::shared(Arc::new(network))
    }

    /// A predictor on a network shared with others.
    pub fn shared(network: Arc<Network>) -> Self {
        let label = match network.config.kind {
            ModelKind::Interaction => "rnn",
            ModelKind::QueryOnly => "query-only-rnn",
        }
        .to_string();
        Self {
            network,
            workspace: Workspace::default(),
            velocities: Vec::new(),
            query_buf: Vec::new(),
            others_buf: Vec::new(),
            obstacles_buf: Vec::new(),
            label,
            neighbourhood: Neighbourhood::everyone(),
            selector: Selector::default(),
            chosen_robots: Vec::new(),
            chosen_obstacles: Vec::new(),
            others_at: Vec::new(),
            obstacles_at: Vec::new(),
            condition: Condition::TRUE_STATES,
            condition_inputs: Vec::new(),
        }
        .with_condition(Condition::TRUE_STATES)
    }

    /// The same predictor, told that it predicts in the world `condition` describes. A
    /// conditioned model reads it as inputs ([`crate::condition`]); any other ignores it.
    pub fn with_condition(mut self, condition: Condition) -> Self {
        self.set_condition(condition);
        self
    }

    /// Sets the world the predictor predicts in ([`LstmPredictor::with_condition`]).
    pub fn set_condition(&mut self, condition: Condition) {
        self.condition = condition;
        self.condition_inputs = match &self.network.config.conditioning {
            Some(scale) => condition.inputs(scale).to_vec(),
            None => Vec::new(),
        };
    }

    /// The world the predictor was told it predicts in.
    pub fn condition(&self) -> Condition {
        self.condition
    }

    /// The condition as this network reads it (empty for an unconditioned one).
    pub fn condition_inputs(&self) -> &[f32] {
        &self.condition_inputs
    }

    /// The same predictor, each predicted robot encoding only its own `neighbourhood`.
    pub fn with_neighbourhood(mut self, neighbourhood: Neighbourhood) -> Self {
        self.neighbourhood = neighbourhood;
        self
    }

    /// The neighbourhood each predicted robot's encoder takes.
    pub fn neighbourhood(&self) -> &Neighbourhood {
        &self.neighbourhood
    }

    /// The same predictor with the products `products` instead of the model's own
    /// ([`crate::ModelConfig::products`]).
    pub fn with_products(mut self, products: Products) -> Self {
        self.workspace.products = Some(products);
        self
    }

    /// The products its forward passes use.
    pub fn products(&self) -> Products {
        self.workspace
            .products
            .unwrap_or(self.network.config.products)
    }

    /// Loads `DIR/model.safetensors` and `DIR/config.json`.
    pub fn load_dir(dir: &Path) -> Result<Self, ModelError> {
        Ok(Self::new(Network::load_dir(dir)?))
    }

    /// The network.
    pub fn network(&self) -> &Network {
        &self.network
    }

    /// Predicts the scaled-back velocities of `queries` from any [`History`] into `out`
    /// (Q × T_H × 3, m/s), blended with each query's current velocity where the model has a
    /// step calibration ([`crate::calibration`]).
    pub fn predict_velocities<H: History + ?Sized>(
        &mut self,
        history: &H,
        queries: &[usize],
        out: &mut Vec<f32>,
    ) {
        let cfg = &self.network.config;
        let (t_o, t_h) = (cfg.history, cfg.horizon);
        let interaction = cfg.kind == ModelKind::Interaction;
        // The reach rule of a neighbourhood looks as far ahead as the model predicts.
        let horizon_s = t_h as f64 * cfg.dt_s;
        let q_count = queries.len();
        self.query_buf.resize(q_count * t_o * 3, 0.0);
        self.others_buf.clear();
        self.obstacles_buf.clear();
        self.others_at.clear();
        self.others_at.push(0);
        self.obstacles_at.clear();
        self.obstacles_at.push(0);
        for (qi, &q) in queries.iter().enumerate() {
            write_query_features(
                history,
                q,
                t_o,
                &cfg.scaler,
                &mut self.query_buf[qi * t_o * 3..(qi + 1) * t_o * 3],
            );
            if interaction {
                let (pq, vq) = history.robot(0, q);
                let (centre, centre_velocity) = (f64x3(&pq), f64x3(&vq));
                self.selector.select(
                    &self.neighbourhood,
                    Role::EncodedRobots,
                    centre,
                    centre_velocity,
                    horizon_s,
                    (0..history.robots()).filter(|&j| j != q).map(|j| {
                        let (p, v) = history.robot(0, j);
                        Candidate {
                            index: j,
                            position_m: f64x3(&p),
                            velocity_mps: f64x3(&v),
                        }
                    }),
                    &mut self.chosen_robots,
                );
                self.selector.select(
                    &self.neighbourhood,
                    Role::EncodedObstacles,
                    centre,
                    centre_velocity,
                    horizon_s,
                    (0..history.obstacles()).map(|o| {
                        let (p, v) = history.obstacle(o);
                        Candidate {
                            index: o,
                            position_m: f64x3(&p),
                            velocity_mps: f64x3(&v),
                        }
                    }),
                    &mut self.chosen_obstacles,
                );
                let (r0, o0) = (self.others_buf.len(), self.obstacles_buf.len());
                self.others_buf
                    .resize(r0 + self.chosen_robots.len() * t_o * 6, 0.0);
                self.obstacles_buf
                    .resize(o0 + self.chosen_obstacles.len() * 6, 0.0);
                write_neighbour_features(
                    history,
                    q,
                    self.chosen_robots.iter().copied(),
                    self.chosen_obstacles.iter().copied(),
                    t_o,
                    &cfg.scaler,
                    &mut self.others_buf[r0..],
                    &mut self.obstacles_buf[o0..],
                );
            }
            // Rows written so far: T_O·6 values per robot, 6 per obstacle (none query-only).
            self.others_at.push(self.others_buf.len() / (t_o * 6));
            self.obstacles_at.push(self.obstacles_buf.len() / 6);
        }
        let scaled = self.network.forward_ragged(
            &mut self.workspace,
            q_count,
            &self.query_buf,
            &self.others_at,
            &self.others_buf,
            &self.obstacles_at,
            &self.obstacles_buf,
            &self.condition_inputs,
        );
        out.clear();
        out.extend(
            scaled
                .iter()
                .enumerate()
                .map(|(i, s)| self.network.config.scaler.target.unscale(i % 3, *s)),
        );
        if let Some(calibration) = &cfg.step_calibration {
            for (qi, &q) in queries.iter().enumerate() {
                let (_, current) = history.robot(0, q);
                let phi = crate::calibration::features(&self.condition_inputs, current);
                calibration.apply(&phi, current, &mut out[qi * t_h * 3..(qi + 1) * t_h * 3]);
            }
        }
        debug_assert_eq!(out.len(), q_count * t_h * 3);
    }
}

fn f64x3(v: &[f32; 3]) -> Vec3 {
    [v[0] as f64, v[1] as f64, v[2] as f64]
}

impl Predictor for LstmPredictor {
    fn name(&self) -> String {
        self.label.clone()
    }

    fn predict(
        &mut self,
        memory: &ObservationMemory,
        _ego: usize,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    ) {
        let history = MemoryHistory(memory);
        let mut velocities = std::mem::take(&mut self.velocities);
        self.predict_velocities(&history, queries, &mut velocities);
        let t_h = self.network.config.horizon;
        let dt = memory.dt_s;
        for (qi, &q) in queries.iter().enumerate() {
            let (p, _) = history.robot(0, q);
            let mut pos = [p[0] as f64, p[1] as f64, p[2] as f64];
            for k in 0..horizon {
                // Beyond the model's horizon the last predicted velocity is held.
                let s = k.min(t_h - 1);
                let v = &velocities[(qi * t_h + s) * 3..(qi * t_h + s) * 3 + 3];
                for d in 0..3 {
                    pos[d] += dt * v[d] as f64;
                }
                out[qi * horizon + k] = pos;
            }
        }
        self.velocities = velocities;
    }
}
