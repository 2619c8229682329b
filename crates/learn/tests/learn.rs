//! Learning: window cutting and features on a constructed log, masking, the DL-free inference
//! against candle, a short training run, and bad files.

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use ndarray::{Array1, Array2, Array3};
use swarmcast_data::dataset::DemoLog;
use swarmcast_data::windows::{windows, LogHistory};
use swarmcast_learn::model::{Batch, PredictorNet};
use swarmcast_learn::train::{paper_config, seeded_init, train, TrainOptions};
use swarmcast_lstm::features::write_features;
use swarmcast_lstm::{MinMax, ModelKind, Network, Scaler, Workspace};

/// candle reads `RAYON_NUM_THREADS` at each matrix product: one thread trains these small
/// networks about 3× faster than two on a 2-core machine (`swarmcast train` sets it too), and
/// this file's tests run side by side. Every test calls this first.
fn one_candle_thread() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| std::env::set_var("RAYON_NUM_THREADS", "1"));
}

fn unit_scaler() -> Scaler {
    Scaler {
        query: MinMax::unit(3),
        others: MinMax::unit(6),
        obstacles: MinMax::unit(6),
        target: MinMax::unit(3),
    }
}

/// Robot 0 moves along +x at 1 m/s, robot 1 sits at (0, 2, 1); goal of robot 0 changes at frame 50.
fn constructed_log(frames: usize) -> DemoLog {
    let mut position = Array3::<f32>::zeros((frames, 2, 3));
    let mut velocity = Array3::<f32>::zeros((frames, 2, 3));
    let mut goal = Array3::<f32>::zeros((frames, 2, 3));
    for k in 0..frames {
        position[[k, 0, 0]] = 0.05 * k as f32;
        position[[k, 0, 2]] = 1.0;
        velocity[[k, 0, 0]] = 1.0;
        position[[k, 1, 1]] = 2.0;
        position[[k, 1, 2]] = 1.0;
        goal[[k, 0, 0]] = if k < 50 { 5.0 } else { -5.0 };
        goal[[k, 1, 1]] = 2.0;
    }
    let mut obstacle_position = Array3::<f32>::zeros((frames, 1, 3));
    let mut obstacle_velocity = Array3::<f32>::zeros((frames, 1, 3));
    for k in 0..frames {
        obstacle_position[[k, 0, 0]] = 3.0;
        obstacle_velocity[[k, 0, 1]] = 0.5;
    }
    DemoLog {
        position,
        velocity,
        goal,
        obstacle_position,
        obstacle_velocity,
        obstacle_semi_axes: Array2::from_elem((1, 3), 0.4),
        segment: Array1::zeros(frames),
        dt_s: 0.05,
        robot_radius_m: 0.4,
        seed: 0,
        segment_ids: Array1::zeros(1),
        segment_solver_failures: Array1::zeros(1),
        segment_collision_events: Array1::zeros(1),
        plans: None,
        plant: Default::default(),
    }
}

/// The framework's forward pass, flattened.
fn candle_forward(net: &PredictorNet, batch: &Batch) -> Vec<f32> {
    net.forward(batch)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap()
}

#[test]
fn windows_skip_goal_changes_and_features_are_relative() {
    one_candle_thread();
    let log = constructed_log(100);
    let ws = windows(&log, 20, 20);
    // Robot 1 (fixed goal): every t in 19..80. Robot 0: windows whose 40 frames avoid the change at
    // frame 50: t − 19 ≥ 50 or t + 20 < 50, i.e. t ≤ 29 or t ≥ 69.
    let r1: Vec<usize> = ws.iter().filter(|w| w.query == 1).map(|w| w.t).collect();
    assert_eq!(r1, (19..80).collect::<Vec<_>>());
    let r0: Vec<usize> = ws.iter().filter(|w| w.query == 0).map(|w| w.t).collect();
    assert_eq!(r0, (19..=29).chain(69..80).collect::<Vec<_>>());
    // Features of robot 1 as the query at t = 30 (unit scaler: raw values).
    let h = LogHistory { log: &log, t: 30 };
    let (mut q, mut o, mut ob) = (vec![0.0; 60], vec![0.0; 120], vec![0.0; 6]);
    write_features(&h, 1, 20, &unit_scaler(), &mut q, &mut o, &mut ob);
    assert!(q.iter().all(|v| *v == 0.0), "robot 1 is at rest");
    // Other robot (0) relative to the query at the oldest sample (t = 11) and the newest (t = 30).
    let oldest = &o[0..6];
    let newest = &o[19 * 6..20 * 6];
    assert!((oldest[0] - 0.55).abs() < 1e-6 && (oldest[1] + 2.0).abs() < 1e-6 && oldest[3] == 1.0);
    assert!((newest[0] - 1.5).abs() < 1e-6 && (newest[1] + 2.0).abs() < 1e-6);
    // Obstacle, current sample: (3, −2, −1) relative position, (0, 0.5, 0) relative velocity.
    assert_eq!(ob, vec![3.0, -2.0, -1.0, 0.0, 0.5, 0.0]);
}

fn random_model(kind: ModelKind, seed: u64) -> (VarMap, PredictorNet, swarmcast_lstm::ModelConfig) {
    let cfg = paper_config(kind, unit_scaler(), 0.05);
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
    let net = PredictorNet::new(&cfg, vb).unwrap();
    seeded_init(&varmap, seed).unwrap();
    (varmap, net, cfg)
}

fn random_conditioned_model(
    kind: ModelKind,
    seed: u64,
) -> (VarMap, PredictorNet, swarmcast_lstm::ModelConfig) {
    let mut cfg = paper_config(kind, unit_scaler(), 0.05);
    cfg.conditioning = Some(swarmcast_lstm::ConditionScale::default());
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
    let net = PredictorNet::new(&cfg, vb).unwrap();
    seeded_init(&varmap, seed).unwrap();
    (varmap, net, cfg)
}

fn random_inputs(b: usize, k: usize, m: usize, seed: u64) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    use rand::Rng;
    let mut r = swarmcast_core::rng::stream(seed, "inputs", 0);
    let mut v = |n: usize| {
        (0..n)
            .map(|_| r.gen_range(-1.0f32..1.0))
            .collect::<Vec<f32>>()
    };
    (v(b * 20 * 3), v(b * k * 20 * 6), v(b * m * 6))
}

fn batch(b: usize, k: usize, m: usize, q: &[f32], o: &[f32], ob: &[f32]) -> Batch {
    conditioned_batch(b, k, m, q, o, ob, &[])
}

fn conditioned_batch(
    b: usize,
    k: usize,
    m: usize,
    q: &[f32],
    o: &[f32],
    ob: &[f32],
    condition: &[f32],
) -> Batch {
    let d = Device::Cpu;
    let c = condition.len();
    let repeated: Vec<f32> = (0..b).flat_map(|_| condition.iter().copied()).collect();
    Batch {
        condition: Tensor::from_vec(repeated, (b, c), &d).unwrap(),
        query: Tensor::from_slice(q, (b, 20, 3), &d).unwrap(),
        others: Tensor::from_slice(o, (b, k, 20, 6), &d).unwrap(),
        others_mask: Tensor::ones((b, k), DType::F32, &d).unwrap(),
        obstacles: Tensor::from_slice(ob, (b, m, 6), &d).unwrap(),
        obstacles_mask: Tensor::ones((b, m), DType::F32, &d).unwrap(),
        target: Tensor::zeros((b, 20, 3), DType::F32, &d).unwrap(),
    }
}

#[test]
fn fast_inference_matches_candle() {
    one_candle_thread();
    // Other layer sizes too (each a multiple of 8; the two encoders of different widths).
    let small = swarmcast_lstm::Architecture {
        query_hidden: 24,
        others_hidden: 40,
        decoder_hidden: 48,
        dense: 16,
    };
    for (kind, conditioned, sizes) in [
        (ModelKind::Interaction, false, None),
        (ModelKind::QueryOnly, false, None),
        (ModelKind::Interaction, true, None),
        (ModelKind::QueryOnly, true, None),
        (ModelKind::Interaction, true, Some(small)),
    ] {
        let (varmap, net, cfg) = match (conditioned, sizes) {
            (_, Some(sizes)) => {
                let mut cfg = paper_config(kind, unit_scaler(), 0.05);
                cfg.conditioning = Some(swarmcast_lstm::ConditionScale::default());
                cfg.architecture = sizes;
                let varmap = VarMap::new();
                let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
                let net = PredictorNet::new(&cfg, vb).unwrap();
                seeded_init(&varmap, 3).unwrap();
                (varmap, net, cfg)
            }
            (true, None) => random_conditioned_model(kind, 3),
            (false, None) => random_model(kind, 3),
        };
        // A world with noisy estimates and latency: inputs 1, 0.5, 1.
        let condition: Vec<f32> = if conditioned {
            vec![1.0, 0.5, 1.0]
        } else {
            vec![]
        };
        let dir = tempfile::tempdir().unwrap();
        varmap.save(dir.path().join("model.safetensors")).unwrap();
        std::fs::write(
            dir.path().join("config.json"),
            serde_json::to_string(&cfg).unwrap(),
        )
        .unwrap();
        let fast = Network::load_dir(dir.path()).unwrap();
        let (b, k, m) = (4, 5, 3);
        let (q, o, ob) = random_inputs(b, k, m, 9);
        let reference = candle_forward(&net, &conditioned_batch(b, k, m, &q, &o, &ob, &condition));
        let mut ws = Workspace::default();
        let (k_in, m_in) = if kind == ModelKind::Interaction {
            (k, m)
        } else {
            (0, 0)
        };
        let ours = fast
            .forward(&mut ws, b, &q, k_in, &o, m_in, &ob, &condition)
            .to_vec();
        assert_eq!(ours.len(), reference.len());
        let worst = ours
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(
            worst < 1e-5,
            "{kind:?} conditioned {conditioned} {sizes:?}: max abs difference {worst}"
        );
        // A second call of the same size reuses the buffers and gives the same numbers.
        assert_eq!(
            fast.forward(&mut ws, b, &q, k_in, &o, m_in, &ob, &condition)
                .to_vec(),
            ours
        );
        if conditioned {
            // The condition is an input: another world, another prediction.
            let other = fast
                .forward(&mut ws, b, &q, k_in, &o, m_in, &ob, &[0.0, 0.0, 0.0])
                .to_vec();
            assert_ne!(other, ours);
        }
    }
}

#[test]
fn the_constant_velocity_gate_matches_candle_and_starts_as_the_network_without_it() {
    one_candle_thread();
    // Query and target velocities scaled differently, so that the gate's constant velocity
    // must be carried from one scale to the other.
    let mut scaler = unit_scaler();
    scaler.query = MinMax {
        min: vec![-2.0, -1.0, -0.5],
        max: vec![2.0, 3.0, 0.5],
    };
    scaler.target = MinMax {
        min: vec![-1.5, -2.0, -1.0],
        max: vec![2.5, 2.0, 0.6],
    };
    let mut cfg = paper_config(ModelKind::Interaction, scaler, 0.05);
    cfg.conditioning = Some(swarmcast_lstm::ConditionScale::default());
    cfg.cvm_blend = true;
    let varmap = VarMap::new();
    let net = PredictorNet::new(
        &cfg,
        VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu),
    )
    .unwrap();
    seeded_init(&varmap, 4).unwrap();
    let (b, k, m) = (3, 4, 2);
    let (q, o, ob) = random_inputs(b, k, m, 11);
    let condition = [1.0, 0.5, 0.0];
    let save = |cfg: &swarmcast_lstm::ModelConfig, name: &str| {
        let dir = tempfile::tempdir().unwrap().keep().join(name);
        std::fs::create_dir_all(&dir).unwrap();
        varmap.save(dir.join("model.safetensors")).unwrap();
        std::fs::write(dir.join("config.json"), serde_json::to_string(cfg).unwrap()).unwrap();
        Network::load_dir(&dir).unwrap()
    };
    let mut ws = Workspace::default();
    let mut fast = |net: &Network| {
        net.forward(&mut ws, b, &q, k, &o, m, &ob, &condition)
            .to_vec()
    };
    // A zero gate (the seeded start): the prediction of the same network without the gate.
    let mut plain_cfg = cfg.clone();
    plain_cfg.cvm_blend = false;
    let start = fast(&save(&cfg, "start"));
    assert_eq!(start, fast(&save(&plain_cfg, "plain")));
    // A gate that opens fully (a large bias): constant velocity, the query's last velocity in
    // the target's scale, at every step.
    let data = varmap.data().lock().unwrap().clone();
    let set = |name: &str, values: Vec<f32>, shape: &[usize]| {
        data[name]
            .set(&Tensor::from_vec(values, shape, &Device::Cpu).unwrap())
            .unwrap()
    };
    set("blend.bias", vec![30.0], &[1]);
    let constant = fast(&save(&cfg, "constant"));
    for i in 0..b {
        for t in 0..20 {
            for d in 0..3 {
                let current = scaler_velocity(&cfg, d, q[(i * 20 + 19) * 3 + d]);
                let v = constant[(i * 20 + t) * 3 + d];
                assert!(
                    (v - current).abs() < 1e-5,
                    "sample {i} step {t}: {v} vs {current}"
                );
            }
        }
    }
    // A gate that depends on the hidden state: the fast path computes what candle does.
    let w: Vec<f32> = (0..128)
        .map(|j| ((j * 37 % 17) as f32 - 8.0) * 0.05)
        .collect();
    set("blend.weight", w, &[1, 128]);
    set("blend.bias", vec![-0.3], &[1]);
    let ours = fast(&save(&cfg, "gated"));
    let reference = candle_forward(&net, &conditioned_batch(b, k, m, &q, &o, &ob, &condition));
    let worst = ours
        .iter()
        .zip(&reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "max abs difference {worst}");
    assert_ne!(ours, start);
}

#[test]
fn the_position_loss_counts_an_early_error_at_every_later_step() {
    use swarmcast_learn::model::{compared, mse};
    let d = Device::Cpu;
    // One sample, three steps: velocity 1 at the first step only (x), else zero.
    let mut v = vec![0f32; 9];
    v[0] = 1.0;
    let prediction = Tensor::from_vec(v, (1, 3, 3), &d).unwrap();
    let target = Tensor::zeros((1, 3, 3), DType::F32, &d).unwrap();
    let sums = compared(&prediction, true)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    assert_eq!(sums, vec![1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    let loss = |positions: bool| {
        mse(
            &compared(&prediction, positions).unwrap(),
            &compared(&target, positions).unwrap(),
        )
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
    };
    assert!((loss(false) - 1.0 / 9.0).abs() < 1e-7);
    assert!((loss(true) - 3.0 / 9.0).abs() < 1e-7);
}

/// A scaled query velocity component carried to the target's scale.
fn scaler_velocity(cfg: &swarmcast_lstm::ModelConfig, d: usize, scaled: f32) -> f32 {
    cfg.scaler
        .target
        .scale(d, cfg.scaler.query.unscale(d, scaled))
}

#[test]
fn padded_batch_gives_the_unpadded_output() {
    one_candle_thread();
    let (_, net, _) = random_model(ModelKind::Interaction, 4);
    let (b, k, m) = (3, 2, 1);
    let (q, o, ob) = random_inputs(b, k, m, 5);
    let plain = candle_forward(&net, &batch(b, k, m, &q, &o, &ob));
    // Pad to 4 robots and 3 obstacles with garbage in the padded slots, masked out.
    let (kp, mp) = (4, 3);
    let mut op = vec![7.0f32; b * kp * 20 * 6];
    let mut obp = vec![-9.0f32; b * mp * 6];
    let mut om = vec![0.0f32; b * kp];
    let mut obm = vec![0.0f32; b * mp];
    for i in 0..b {
        op[i * kp * 120..(i * kp + k) * 120].copy_from_slice(&o[i * k * 120..(i + 1) * k * 120]);
        obp[i * mp * 6..(i * mp + m) * 6].copy_from_slice(&ob[i * m * 6..(i + 1) * m * 6]);
        om[i * kp..i * kp + k].iter_mut().for_each(|v| *v = 1.0);
        obm[i * mp..i * mp + m].iter_mut().for_each(|v| *v = 1.0);
    }
    let d = Device::Cpu;
    let mut padded = batch(b, kp, mp, &q, &op, &obp);
    padded.others_mask = Tensor::from_vec(om, (b, kp), &d).unwrap();
    padded.obstacles_mask = Tensor::from_vec(obm, (b, mp), &d).unwrap();
    let out = candle_forward(&net, &padded);
    let worst = out
        .iter()
        .zip(&plain)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-6, "padding changed the output by {worst}");
}

/// A small training run of an interaction model on constructed logs written into `dir`
/// (`train.npz`, `valid.npz`), its output in `dir/model`.
fn constructed_training(
    dir: &std::path::Path,
    epochs: usize,
    windows_per_epoch: usize,
    valid_windows: usize,
) -> TrainOptions {
    let (train_path, valid_path) = (dir.join("train.npz"), dir.join("valid.npz"));
    // Demonstrations: the constructed motions, shifted per segment so that they vary.
    constructed_log(120).write(&train_path).unwrap();
    constructed_log(100).write(&valid_path).unwrap();
    let mut opts = TrainOptions::paper(
        vec![train_path],
        vec![valid_path],
        ModelKind::Interaction,
        dir.join("model"),
    );
    opts.max_epochs = epochs;
    opts.batch = 32;
    opts.windows_per_epoch = windows_per_epoch;
    opts.valid_windows = valid_windows;
    opts.progress = false;
    opts
}

#[test]
fn short_training_lowers_the_validation_loss() {
    one_candle_thread();
    let dir = tempfile::tempdir().unwrap();
    let mut opts = constructed_training(dir.path(), 4, 256, 128);
    let report = train(&opts).unwrap();
    let first = report.state.history[0].1;
    let best = report.state.best_valid;
    assert!(best < 0.7 * first, "validation loss {first} → {best}");
    let net = Network::load_dir(&dir.path().join("model")).unwrap();
    assert_eq!(net.config.kind, ModelKind::Interaction);
    // Resume continues after the last epoch instead of starting over.
    opts.max_epochs = 5;
    opts.resume = true;
    let resumed = train(&opts).unwrap();
    assert_eq!(resumed.state.epoch, 5);
    assert_eq!(resumed.state.history.len(), 5);
    // Fine-tuning starts from the initial weights' validation loss: with a vanishing learning
    // rate no epoch beats it, and the written model is the one it started from.
    let initial = std::fs::read(dir.path().join("model/model.safetensors")).unwrap();
    let mut fine = opts.clone();
    fine.out = dir.path().join("fine");
    fine.resume = false;
    fine.max_epochs = 1;
    fine.learning_rate = 1e-12;
    fine.init_from = Some(dir.path().join("model/model.safetensors"));
    let tuned = train(&fine).unwrap();
    assert_eq!(tuned.state.best_epoch, 0);
    assert!((tuned.state.best_valid - resumed.state.best_valid).abs() < 1e-6);
    let tuned_net = Network::load_dir(&fine.out).unwrap();
    let initial_net = Network::from_bytes(&initial, "initial", tuned_net.config.clone()).unwrap();
    let mut ws = swarmcast_lstm::Workspace::default();
    let q = vec![0.1f32; 20 * 3];
    let a = tuned_net
        .forward(&mut ws, 1, &q, 0, &[], 0, &[], &[])
        .to_vec();
    let b = initial_net
        .forward(&mut ws, 1, &q, 0, &[], 0, &[], &[])
        .to_vec();
    assert_eq!(a, b);
    // A conditioned model started from the unconditioned one: zero weights from the condition
    // inputs, so that before any step it predicts exactly as its parent, in every world.
    let mut conditioned = fine.clone();
    conditioned.out = dir.path().join("conditioned");
    conditioned.conditioned = true;
    conditioned.keep_scaler = true;
    let start = train(&conditioned).unwrap();
    assert_eq!(start.state.best_epoch, 0);
    let conditioned_net = Network::load_dir(&conditioned.out).unwrap();
    assert_eq!(conditioned_net.config.condition_inputs(), 3);
    for world in [[0.0, 0.0, 0.0], [1.0, 2.0, 1.0]] {
        let c = conditioned_net
            .forward(&mut ws, 1, &q, 0, &[], 0, &[], &world)
            .to_vec();
        assert_eq!(c, b);
    }
    // The same start judged on sensed inputs (5 cm noise, Kalman velocities) against the true
    // targets: the model trained on the truth does worse, and the run records its inputs.
    let mut sensed = fine.clone();
    sensed.out = dir.path().join("sensed");
    sensed.input_noise = Some(swarmcast_data::sensed::InputNoise::single(0.05, 1.0, 1.0));
    let on_sensed = train(&sensed).unwrap();
    let (clean, noisy) = (
        tuned.state.initial_valid.unwrap(),
        on_sensed.state.initial_valid.unwrap(),
    );
    assert!(noisy > 1.2 * clean, "sensed {noisy} against clean {clean}");
    let record = swarmcast_lstm::ModelConfig::read(&sensed.out.join("config.json"))
        .unwrap()
        .training;
    assert_eq!(record["input_noise"]["levels_m"][0], 0.05);
    // Balanced worlds: each world weighed by the inverse of the start's error in it, the
    // weights' mean over the sampled windows 1, kept by a resumed run and recorded.
    let mut segmented = constructed_log(480);
    segmented.segment = Array1::from_iter((0..480).map(|k| (k / 60) as i64));
    segmented.segment_ids = Array1::from_iter(0..8);
    segmented.segment_solver_failures = Array1::zeros(8);
    segmented.segment_collision_events = Array1::zeros(8);
    let segmented_path = dir.path().join("segmented.npz");
    segmented.write(&segmented_path).unwrap();
    let mut balanced = sensed.clone();
    balanced.data = vec![segmented_path];
    balanced.out = dir.path().join("balanced");
    balanced.input_noise = Some(swarmcast_data::sensed::InputNoise {
        levels_m: vec![0.01, 0.05],
        fraction: 0.6,
        accel_psd: 1.0,
    });
    balanced.balance_worlds = true;
    let report = train(&balanced).unwrap();
    let weights = report.state.world_weights.clone().expect("measured");
    assert!(weights.worlds.len() >= 2, "{weights:?}");
    assert!(weights.worlds.iter().any(|w| w.position_std_m.is_none()));
    let windows: usize = weights.worlds.iter().map(|w| w.windows).sum();
    let mean: f64 = weights
        .worlds
        .iter()
        .map(|w| w.weight * w.windows as f64)
        .sum::<f64>()
        / windows as f64;
    assert!((mean - 1.0).abs() < 1e-9, "mean weight {mean}");
    let products: Vec<f64> = weights
        .worlds
        .iter()
        .map(|w| w.weight * w.reference_mse)
        .collect();
    assert!(
        products
            .iter()
            .all(|p| (p / products[0] - 1.0).abs() < 1e-9),
        "weight × error is one number: {products:?}"
    );
    let clean = weights.worlds.iter().find(|w| w.position_std_m.is_none());
    let noisiest = weights
        .worlds
        .iter()
        .find(|w| w.position_std_m == Some(0.05));
    if let (Some(c), Some(n)) = (clean, noisiest) {
        assert!(c.weight > n.weight, "{weights:?}");
    }
    let mut resumed = balanced.clone();
    resumed.resume = true;
    resumed.max_epochs = 2;
    assert_eq!(train(&resumed).unwrap().state.world_weights, Some(weights));
    let record = swarmcast_lstm::ModelConfig::read(&balanced.out.join("config.json"))
        .unwrap()
        .training;
    assert!(record["balance_worlds"]["worlds"].is_array());
    // Without trained starting weights there is no error to weigh by.
    let mut unstarted = opts.clone();
    unstarted.out = dir.path().join("unstarted");
    unstarted.resume = false;
    unstarted.balance_worlds = true;
    let e = train(&unstarted).unwrap_err().to_string();
    assert!(
        e.contains("balance_worlds") && e.contains("init_from"),
        "{e}"
    );
}

#[test]
fn the_step_calibration_is_fitted_after_training_and_served_by_the_predictor() {
    one_candle_thread();
    let dir = tempfile::tempdir().unwrap();
    // Constant velocities: constant velocity is exact here, and a briefly trained network is not.
    let mut opts = constructed_training(dir.path(), 1, 64, 64);
    opts.calibrate_steps = true;
    train(&opts).unwrap();
    let cfg = swarmcast_lstm::ModelConfig::read(&opts.out.join("config.json")).unwrap();
    let calibration = cfg.step_calibration.clone().expect("fitted");
    assert_eq!(calibration.coefficients.len(), cfg.horizon);
    let rms = &cfg.training["step_calibration_rms_mps"];
    for s in 0..cfg.horizon {
        let (network, calibrated, cvm) = (
            rms["network"][s].as_f64().unwrap(),
            rms["calibrated"][s].as_f64().unwrap(),
            rms["cvm"][s].as_f64().unwrap(),
        );
        assert!(cvm < 1e-4, "constant velocity is exact here: {cvm}");
        assert!(
            network > 1e-3,
            "step {s}: the network alone errs: {network}"
        );
        assert!(
            calibrated < 0.05 * network,
            "step {s}: {network} → {calibrated}"
        );
    }
    // The predictor applies the blend: the calibrated model predicts each robot's constant
    // velocity, the same weights without the calibration do not.
    let calibrated = swarmcast_lstm::LstmPredictor::load_dir(&opts.out).unwrap();
    let mut plain_cfg = cfg.clone();
    plain_cfg.step_calibration = None;
    let weights = std::fs::read(opts.out.join("model.safetensors")).unwrap();
    let plain = swarmcast_lstm::LstmPredictor::new(
        Network::from_bytes(&weights, "model", plain_cfg).unwrap(),
    );
    let log = constructed_log(100);
    let history = LogHistory { log: &log, t: 30 };
    let (mut with, mut without) = (Vec::new(), Vec::new());
    for (predictor, out) in [(calibrated, &mut with), (plain, &mut without)] {
        let mut predictor = predictor;
        predictor.predict_velocities(&history, &[0, 1], out);
    }
    let worst = |v: &[f32]| {
        v.chunks_exact(3)
            .enumerate()
            .map(|(i, x)| {
                let truth = if i < cfg.horizon { 1.0 } else { 0.0 };
                (x[0] - truth).abs().max(x[1].abs()).max(x[2].abs())
            })
            .fold(0f32, f32::max)
    };
    assert!(
        worst(&with) < 0.05 * worst(&without),
        "{} against {}",
        worst(&with),
        worst(&without)
    );
}

#[test]
fn bad_model_and_data_files_give_clear_errors() {
    one_candle_thread();
    let (varmap, _, cfg) = random_model(ModelKind::Interaction, 1);
    let dir = tempfile::tempdir().unwrap();
    varmap.save(dir.path().join("model.safetensors")).unwrap();
    // Wrong shape: a config claiming a larger decoder.
    let mut wrong = cfg.clone();
    wrong.architecture.decoder_hidden = 96;
    std::fs::write(
        dir.path().join("config.json"),
        serde_json::to_string(&wrong).unwrap(),
    )
    .unwrap();
    let err = Network::load_dir(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("model.safetensors")
            && err.contains("decoder.weight_ih_l0")
            && err.contains("shape"),
        "{err}"
    );
    // Truncated weights.
    std::fs::write(
        dir.path().join("config.json"),
        serde_json::to_string(&cfg).unwrap(),
    )
    .unwrap();
    let bytes = std::fs::read(dir.path().join("model.safetensors")).unwrap();
    std::fs::write(
        dir.path().join("model.safetensors"),
        &bytes[..bytes.len() / 2],
    )
    .unwrap();
    let err = Network::load_dir(dir.path()).unwrap_err().to_string();
    assert!(err.contains("model.safetensors"), "{err}");
    // Truncated data set.
    let data = dir.path().join("data.npz");
    constructed_log(60).write(&data).unwrap();
    let bytes = std::fs::read(&data).unwrap();
    std::fs::write(&data, &bytes[..bytes.len() / 3]).unwrap();
    let err = DemoLog::read(&data).unwrap_err().to_string();
    assert!(err.contains("data.npz"), "{err}");
    // Mismatched shapes inside a data set.
    let mut log = constructed_log(60);
    log.goal = Array3::zeros((59, 2, 3));
    log.write(&data).unwrap();
    let err = DemoLog::read(&data).unwrap_err().to_string();
    assert!(err.contains("`goal`") && err.contains("shape"), "{err}");
}

fn saved_model(kind: ModelKind, seed: u64, dir: &std::path::Path) -> swarmcast_lstm::ModelConfig {
    let (varmap, _, cfg) = random_model(kind, seed);
    std::fs::create_dir_all(dir).unwrap();
    varmap.save(dir.join("model.safetensors")).unwrap();
    std::fs::write(
        dir.join("config.json"),
        serde_json::to_string(&cfg).unwrap(),
    )
    .unwrap();
    cfg
}

#[test]
fn weight_average_is_the_convex_combination_and_checks_its_inputs() {
    one_candle_thread();
    use swarmcast_learn::average::average_models;
    let root = tempfile::tempdir().unwrap();
    let (a, b, out) = (
        root.path().join("a"),
        root.path().join("b"),
        root.path().join("avg"),
    );
    saved_model(ModelKind::Interaction, 1, &a);
    let cfg_b = saved_model(ModelKind::Interaction, 2, &b);
    average_models(&[a.clone(), b.clone()], &[0.25, 0.75], None, &out).unwrap();
    let load = |d: &std::path::Path| {
        candle_core::safetensors::load(d.join("model.safetensors"), &Device::Cpu).unwrap()
    };
    let (ta, tb, tavg) = (load(&a), load(&b), load(&out));
    assert_eq!(tavg.len(), ta.len());
    for (name, avg) in &tavg {
        let expect = ((&ta[name] * 0.25).unwrap() + (&tb[name] * 0.75).unwrap()).unwrap();
        let diff = (avg - expect)
            .unwrap()
            .abs()
            .unwrap()
            .flatten_all()
            .unwrap()
            .max(0)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert!(diff < 1e-7, "{name}: {diff}");
    }
    // The result loads in the DL-free network and records where it came from.
    Network::load_dir(&out).unwrap();
    let cfg = swarmcast_lstm::ModelConfig::read(&out.join("config.json")).unwrap();
    assert_eq!(cfg.scaler, cfg_b.scaler);
    assert_eq!(cfg.training["averaged"][1]["weight"], 0.75);

    // Averaging a model with itself gives the same predictions.
    let same = root.path().join("same");
    average_models(&[a.clone(), a.clone()], &[0.5, 0.5], None, &same).unwrap();
    let (q, o, ob) = random_inputs(2, 3, 2, 7);
    let mut ws = Workspace::default();
    let p_a = Network::load_dir(&a)
        .unwrap()
        .forward(&mut ws, 2, &q, 3, &o, 2, &ob, &[])
        .to_vec();
    let p_same = Network::load_dir(&same)
        .unwrap()
        .forward(&mut ws, 2, &q, 3, &o, 2, &ob, &[])
        .to_vec();
    assert_eq!(p_a, p_same);

    // Bad inputs: a clear error naming the file or the field, and nothing written.
    let bad = root.path().join("bad");
    let err = |models: &[std::path::PathBuf], w: &[f64]| {
        average_models(models, w, None, &bad)
            .unwrap_err()
            .to_string()
    };
    let e = err(&[a.clone(), b.clone()], &[0.5, 0.6]);
    assert!(e.contains("weights") && e.contains("sum"), "{e}");
    let e = err(&[a.clone(), b.clone()], &[1.5, -0.5]);
    assert!(e.contains("weights") && e.contains("-0.5"), "{e}");
    let e = err(std::slice::from_ref(&a), &[1.0]);
    assert!(e.contains("at least two"), "{e}");
    let q_only = root.path().join("q");
    saved_model(ModelKind::QueryOnly, 1, &q_only);
    let e = err(&[a.clone(), q_only], &[0.5, 0.5]);
    assert!(e.contains("q/config.json") && e.contains("kind"), "{e}");
    let mut other_scale = cfg_b.clone();
    other_scale.scaler.target.max[0] = 3.0;
    std::fs::write(
        b.join("config.json"),
        serde_json::to_string(&other_scale).unwrap(),
    )
    .unwrap();
    let e = err(&[a.clone(), b.clone()], &[0.5, 0.5]);
    assert!(e.contains("b/config.json") && e.contains("scaler"), "{e}");
    assert!(!bad.exists());
}

#[test]
fn training_options_out_of_range_are_refused_before_anything_is_written() {
    one_candle_thread();
    use swarmcast_learn::train::{train, TrainOptions};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let base = TrainOptions::paper(
        vec![dir.path().join("a.npz")],
        vec![dir.path().join("b.npz")],
        swarmcast_lstm::ModelKind::Interaction,
        out.clone(),
    );
    for (options, flag) in [
        (
            TrainOptions {
                batch: 0,
                ..base.clone()
            },
            "batch",
        ),
        (
            TrainOptions {
                max_epochs: 0,
                ..base.clone()
            },
            "max_epochs",
        ),
        (
            TrainOptions {
                learning_rate: f64::NAN,
                ..base.clone()
            },
            "learning_rate",
        ),
        (
            TrainOptions {
                l2: -1.0,
                ..base.clone()
            },
            "l2",
        ),
        (
            TrainOptions {
                exact_below_m: 0.001,
                ..base.clone()
            },
            "exact_below_m",
        ),
        (
            TrainOptions {
                exact_below_m: -1.0,
                conditioned: true,
                ..base.clone()
            },
            "exact_below_m",
        ),
        (
            TrainOptions {
                architecture: swarmcast_lstm::Architecture {
                    dense: 12,
                    ..Default::default()
                },
                ..base.clone()
            },
            "architecture.dense",
        ),
        (
            TrainOptions {
                distill_from: Some(dir.path().join("teacher")),
                init_from: Some(dir.path().join("parent.safetensors")),
                keep_scaler: true,
                ..base.clone()
            },
            "keep_scaler",
        ),
    ] {
        let err = train(&options).expect_err("refused").to_string();
        assert!(err.contains(flag), "{err}");
        assert!(!out.exists(), "nothing is written for {flag}");
    }
}

/// The constructed interaction case: robot 0 flies along +x at 1 m/s; robot 1 keeps pace with it
/// in x and closes in sideways from 3 m at 0.5 m/s. In the "yield" phases robot 1 comes from
/// robot 0's right (−y) and robot 0 brakes to a stop from frame 40 on (robot 1 then 2 m away); in
/// the other phases robot 1 comes from its left and robot 0 keeps its speed. Windows ending
/// before frame 40 have the same query history in both phases, so only the neighbour tells the
/// yield (its side) and when it starts (its distance); every phase is its own segment (episode).
fn yield_log(phases: usize, first_yields: bool) -> DemoLog {
    const FRAMES: usize = 80;
    let frames = phases * FRAMES;
    let mut position = Array3::<f32>::zeros((frames, 2, 3));
    let mut velocity = Array3::<f32>::zeros((frames, 2, 3));
    let mut goal = Array3::<f32>::zeros((frames, 2, 3));
    let mut segment = Array1::<i64>::zeros(frames);
    for p in 0..phases {
        let yields = (p % 2 == 0) == first_yields;
        let side = if yields { -1.0 } else { 1.0 };
        let mut x0 = 0.0f32;
        for k in 0..FRAMES {
            let f = p * FRAMES + k;
            let v0 = if yields && k >= 40 {
                (1.0 - 0.1 * (k as f32 - 39.0)).max(0.0)
            } else {
                1.0
            };
            x0 += 0.05 * v0;
            position[[f, 0, 0]] = x0;
            velocity[[f, 0, 0]] = v0;
            position[[f, 1, 0]] = 0.05 * k as f32;
            position[[f, 1, 1]] = side * (3.0 - 0.025 * k as f32);
            velocity[[f, 1, 0]] = 1.0;
            velocity[[f, 1, 1]] = -side * 0.5;
            for r in 0..2 {
                position[[f, r, 2]] = 1.0;
                goal[[f, r, 0]] = 5.0;
            }
            segment[f] = p as i64;
        }
    }
    DemoLog {
        position,
        velocity,
        goal,
        obstacle_position: Array3::zeros((frames, 0, 3)),
        obstacle_velocity: Array3::zeros((frames, 0, 3)),
        obstacle_semi_axes: Array2::zeros((0, 3)),
        segment,
        dt_s: 0.05,
        robot_radius_m: 0.4,
        seed: 0,
        segment_ids: Array1::from_iter(0..phases as i64),
        segment_solver_failures: Array1::zeros(phases),
        segment_collision_events: Array1::zeros(phases),
        plans: None,
        plant: Default::default(),
    }
}

#[test]
fn the_interaction_model_learns_a_yield_the_query_only_model_cannot_see() {
    one_candle_thread();
    let dir = tempfile::tempdir().unwrap();
    let (train_path, valid_path) = (dir.path().join("train.npz"), dir.path().join("valid.npz"));
    yield_log(16, true).write(&train_path).unwrap();
    yield_log(8, false).write(&valid_path).unwrap();
    let options = |kind: ModelKind, out: &str| {
        let mut o = TrainOptions::paper(
            vec![train_path.clone()],
            vec![valid_path.clone()],
            kind,
            dir.path().join(out),
        );
        o.max_epochs = 4;
        o.patience = 4;
        o.batch = 64;
        o.learning_rate = 3e-3;
        o.windows_per_epoch = 1536;
        o.valid_windows = 256;
        o.progress = false;
        o
    };
    let query_only = train(&options(ModelKind::QueryOnly, "query-only")).unwrap();
    let mut from_query = options(ModelKind::Interaction, "from-query-only");
    from_query.init_query_from = Some(dir.path().join("query-only"));
    let started = train(&from_query).unwrap();
    let q_valid = query_only.state.best_valid;
    // Started from the query-only model, the interaction network predicts exactly as it does
    // (epoch 0 is the copied model's validation loss) …
    let initial = started.state.initial_valid.unwrap();
    assert!(
        (initial - q_valid).abs() <= 1e-5 * q_valid,
        "query-only {q_valid}, start {initial}"
    );
    let recorded = swarmcast_lstm::ModelConfig::read(&from_query.out.join("config.json")).unwrap();
    let recorded = recorded.training["initial_valid_mse_scaled"]
        .as_f64()
        .unwrap();
    assert!((recorded - initial).abs() <= 1e-9 * initial);
    // … and learns what the neighbour tells, on the windows whose query history cannot tell it
    // (robot 0, ending before frame 40 of a phase): 0.44 × the query-only error after 4 epochs
    // each (0.43 after 6; 3 are too few to pass).
    let valid = vec![DemoLog::read(&valid_path).unwrap()];
    let ambiguous: Vec<(usize, swarmcast_data::windows::Window)> = windows(&valid[0], 20, 20)
        .into_iter()
        .filter(|w| w.query == 0 && w.t % 80 < 40)
        .map(|w| (0, w))
        .collect();
    assert!(ambiguous.len() >= 8 * 20, "{} windows", ambiguous.len());
    let q = loss_of(&dir.path().join("query-only"), &valid, &ambiguous);
    let i = loss_of(&from_query.out, &valid, &ambiguous);
    assert!(i < 0.6 * q, "interaction {i} against query-only {q}");
}

/// Validation MSE (scaled units) of the trained model in `dir` on `items`.
fn loss_of(
    dir: &std::path::Path,
    logs: &[DemoLog],
    items: &[(usize, swarmcast_data::windows::Window)],
) -> f64 {
    let cfg = swarmcast_lstm::ModelConfig::read(&dir.join("config.json")).unwrap();
    let mut varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
    let net = PredictorNet::new(&cfg, vb).unwrap();
    varmap.load(dir.join("model.safetensors")).unwrap();
    let source = swarmcast_learn::balance::WindowSource {
        inputs: logs,
        truths: logs,
        frame_std_m: None,
    };
    swarmcast_learn::train::validation_loss(&net, source, items, &cfg, 256, None, false).unwrap()
}

#[test]
fn an_interaction_network_started_from_a_query_only_model_computes_its_prediction() {
    one_candle_thread();
    use swarmcast_learn::query_start::load_query_only;
    let dir = tempfile::tempdir().unwrap();
    let source = dir.path().join("query-only");
    let (qvars, qnet, mut qcfg) = random_model(ModelKind::QueryOnly, 5);
    qcfg.scaler.query = MinMax {
        min: vec![-2.0, -1.5, -0.5],
        max: vec![2.0, 1.5, 0.5],
    };
    std::fs::create_dir_all(&source).unwrap();
    qvars.save(source.join("model.safetensors")).unwrap();
    std::fs::write(
        source.join("config.json"),
        serde_json::to_string(&qcfg).unwrap(),
    )
    .unwrap();
    let (ivars, inet, mut icfg) = random_model(ModelKind::Interaction, 6);
    let (q, o, ob) = random_inputs(4, 3, 2, 7);
    let inputs = batch(4, 3, 2, &q, &o, &ob);
    let expected = candle_forward(&qnet, &inputs);
    let before = candle_forward(&inet, &inputs);
    load_query_only(&ivars, &mut icfg, &source).unwrap();
    let after = candle_forward(&inet, &inputs);
    let gap = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    assert!(gap(&before, &expected) > 1e-2, "the random start differs");
    assert!(gap(&after, &expected) < 1e-6, "{}", gap(&after, &expected));
    assert_eq!(icfg.scaler.query, qcfg.scaler.query);
    assert_eq!(icfg.scaler.others, unit_scaler().others);
    // Any other source is refused, naming the file and the field.
    saved_model(ModelKind::Interaction, 8, &dir.path().join("interaction"));
    let err = load_query_only(&ivars, &mut icfg, &dir.path().join("interaction"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("config.json") && err.contains("`kind`"),
        "{err}"
    );
}

#[test]
fn fine_tuning_keeps_the_parent_scaler_only_when_asked() {
    one_candle_thread();
    use swarmcast_learn::average::average_models;
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name);
    // The parent learns the constructed motions; the new data (the yield phases) span other
    // ranges, so a refitted scaler differs from the parent's.
    constructed_log(120).write(&path("parent.npz")).unwrap();
    yield_log(4, true).write(&path("other.npz")).unwrap();
    let mut parent = TrainOptions::paper(
        vec![path("parent.npz")],
        vec![path("parent.npz")],
        ModelKind::Interaction,
        path("parent"),
    );
    parent.max_epochs = 1;
    parent.batch = 32;
    parent.windows_per_epoch = 64;
    parent.valid_windows = 64;
    parent.progress = false;
    train(&parent).unwrap();
    let parent_cfg = swarmcast_lstm::ModelConfig::read(&path("parent/config.json")).unwrap();
    let fine_tune = |out: &str, keep_scaler: bool| {
        let mut o = parent.clone();
        o.data = vec![path("other.npz")];
        o.valid = vec![path("other.npz")];
        o.out = path(out);
        o.init_from = Some(path("parent/model.safetensors"));
        o.keep_scaler = keep_scaler;
        train(&o).map(|_| swarmcast_lstm::ModelConfig::read(&path(out).join("config.json")))
    };
    let kept = fine_tune("kept", true).unwrap().unwrap();
    assert_eq!(kept.scaler, parent_cfg.scaler);
    assert_eq!(kept.training["keep_scaler"], true);
    let refitted = fine_tune("refitted", false).unwrap().unwrap();
    assert_ne!(refitted.scaler, parent_cfg.scaler);
    // Only the kept scaler lets the child be averaged with its parent.
    average_models(
        &[path("parent"), path("kept")],
        &[0.5, 0.5],
        None,
        &path("avg"),
    )
    .unwrap();
    Network::load_dir(&path("avg")).unwrap();
    let e = average_models(
        &[path("parent"), path("refitted")],
        &[0.5, 0.5],
        None,
        &path("bad"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("scaler"), "{e}");
    // Without a parent there is no scaler to keep; a parent of another kind is named.
    let mut orphan = parent.clone();
    orphan.out = path("orphan");
    orphan.keep_scaler = true;
    let e = train(&orphan).unwrap_err().to_string();
    assert!(e.contains("keep_scaler") && e.contains("init_from"), "{e}");
    let mut wrong_kind = parent.clone();
    wrong_kind.kind = ModelKind::QueryOnly;
    wrong_kind.out = path("wrong");
    saved_model(ModelKind::Interaction, 3, &path("donor"));
    wrong_kind.init_from = Some(path("donor/model.safetensors"));
    wrong_kind.keep_scaler = true;
    let e = train(&wrong_kind).unwrap_err().to_string();
    assert!(e.contains("donor/config.json") && e.contains("kind"), "{e}");
    // A refused run creates no output folder.
    assert!(!path("orphan").exists() && !path("wrong").exists());
}

/// The mean squared difference of two predictors' velocities for both robots of the constructed
/// log at several moments.
fn prediction_gap(a: &std::path::Path, b: &std::path::Path) -> f32 {
    let log = constructed_log(100);
    let predict = |dir: &std::path::Path, t: usize| {
        let mut predictor = swarmcast_lstm::LstmPredictor::load_dir(dir).unwrap();
        let mut out = Vec::new();
        predictor.predict_velocities(&LogHistory { log: &log, t }, &[0, 1], &mut out);
        out
    };
    let mut sum = 0.0;
    let mut n = 0;
    for t in [25, 40, 60, 80] {
        for (x, y) in predict(a, t).iter().zip(predict(b, t)) {
            sum += (x - y) * (x - y);
            n += 1;
        }
    }
    sum / n as f32
}

#[test]
fn a_distilled_network_learns_what_its_teacher_predicts() {
    one_candle_thread();
    let dir = tempfile::tempdir().unwrap();
    // A teacher whose predictions are far from the recorded motion: random weights.
    let teacher_cfg = saved_model(ModelKind::Interaction, 3, &dir.path().join("teacher"));
    let small = swarmcast_lstm::Architecture {
        query_hidden: 8,
        others_hidden: 8,
        decoder_hidden: 16,
        dense: 8,
    };
    let mut opts = constructed_training(dir.path(), 3, 512, 128);
    opts.architecture = small;
    opts.out = dir.path().join("on-truth");
    train(&opts).unwrap();
    opts.distill_from = Some(dir.path().join("teacher"));
    opts.out = dir.path().join("distilled");
    train(&opts).unwrap();
    let cfg = swarmcast_lstm::ModelConfig::read(&opts.out.join("config.json")).unwrap();
    assert_eq!(cfg.architecture, small);
    // The student reads its inputs with the teacher's scaler, not one fitted on the data.
    assert_eq!(cfg.scaler, teacher_cfg.scaler);
    assert!(cfg.training["distill_from"]
        .as_str()
        .unwrap()
        .ends_with("teacher"));
    let distilled = prediction_gap(&opts.out, &dir.path().join("teacher"));
    let on_truth = prediction_gap(&dir.path().join("on-truth"), &dir.path().join("teacher"));
    assert!(
        distilled < 0.3 * on_truth,
        "gap to the teacher: distilled {distilled}, trained on the truth {on_truth}"
    );
    // A student told of other condition inputs than its teacher reads is refused.
    opts.conditioned = true;
    opts.out = dir.path().join("never");
    let e = train(&opts).unwrap_err().to_string();
    assert!(
        e.contains("teacher/config.json") && e.contains("`conditioning`"),
        "{e}"
    );
    opts.conditioned = false;
    // A teacher of another kind is refused, naming its config and the field.
    saved_model(ModelKind::QueryOnly, 4, &dir.path().join("query-teacher"));
    opts.distill_from = Some(dir.path().join("query-teacher"));
    opts.out = dir.path().join("never");
    let e = train(&opts).unwrap_err().to_string();
    assert!(
        e.contains("query-teacher/config.json") && e.contains("`kind`"),
        "{e}"
    );
    assert!(!opts.out.exists());
}

#[test]
fn a_pruned_start_keeps_the_teachers_weights_between_the_kept_units() {
    one_candle_thread();
    let dir = tempfile::tempdir().unwrap();
    let teacher_cfg = saved_model(ModelKind::Interaction, 5, &dir.path().join("teacher"));
    let weights = dir.path().join("teacher/model.safetensors");
    let (q, o, ob) = random_inputs(4, 3, 2, 9);
    let input = batch(4, 3, 2, &q, &o, &ob);
    let (_, teacher, _) = random_model(ModelKind::Interaction, 5);
    // Pruned to its own sizes, every unit is kept in order: the teacher itself.
    let (whole, whole_net, _) = random_model(ModelKind::Interaction, 6);
    let loaded = swarmcast_learn::distill::Teacher::load(&dir.path().join("teacher")).unwrap();
    let kept = swarmcast_learn::prune::start_pruned(&whole, &teacher_cfg, &loaded).unwrap();
    assert_eq!(kept.decoder, (0..128).collect::<Vec<u32>>());
    assert_eq!(
        candle_forward(&whole_net, &input),
        candle_forward(&teacher, &input)
    );
    // Pruned to half its sizes: each kept weight is the teacher's weight between kept units.
    let mut half_cfg = teacher_cfg.clone();
    half_cfg.architecture = swarmcast_lstm::Architecture {
        query_hidden: 32,
        others_hidden: 32,
        decoder_hidden: 64,
        dense: 32,
    };
    let half = VarMap::new();
    let vb = VarBuilder::from_varmap(&half, DType::F32, &Device::Cpu);
    PredictorNet::new(&half_cfg, vb).unwrap();
    let kept = swarmcast_learn::prune::start_pruned(&half, &half_cfg, &loaded).unwrap();
    assert_eq!(kept.dense.len(), 32);
    let tensors = candle_core::safetensors::load(&weights, &Device::Cpu).unwrap();
    let teacher_dense = tensors["dense.weight"].to_vec2::<f32>().unwrap();
    let student_dense = half.data().lock().unwrap()["dense.weight"]
        .as_tensor()
        .to_vec2::<f32>()
        .unwrap();
    for (r, &row) in kept.dense.iter().enumerate() {
        for (c, &column) in kept.decoder.iter().enumerate() {
            assert_eq!(
                student_dense[r][c],
                teacher_dense[row as usize][column as usize]
            );
        }
    }
    // The decoder's forget gate of its first kept unit comes from the teacher's rows 128 + unit.
    let teacher_hh = tensors["decoder.weight_hh_l0"].to_vec2::<f32>().unwrap();
    let student_hh = half.data().lock().unwrap()["decoder.weight_hh_l0"]
        .as_tensor()
        .to_vec2::<f32>()
        .unwrap();
    let (u, v) = (kept.decoder[0] as usize, kept.decoder[1] as usize);
    assert_eq!(student_hh[64][1], teacher_hh[128 + u][v]);
    // Larger than the teacher, or without a teacher to distil, is refused by name.
    let mut wide = half_cfg.clone();
    wide.architecture.dense = 72;
    let e = swarmcast_learn::prune::start_pruned(&half, &wide, &loaded)
        .unwrap_err()
        .to_string();
    assert!(e.contains("architecture.dense"), "{e}");
    let mut opts = constructed_training(dir.path(), 1, 64, 64);
    opts.prune_init = true;
    let e = train(&opts).unwrap_err().to_string();
    assert!(
        e.contains("prune_init") && e.contains("distill_from"),
        "{e}"
    );
}
