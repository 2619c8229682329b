//! The training subcommands (feature `learn`): flags → `swarmcast-learn` / `swarmcast-eval`.

use anyhow::Result;
use swarmcast_eval::error::bad_option;

use crate::args::{AverageArgs, SelectAverageArgs, TrainArgs};
use crate::bars::Bars;

/// `swarmcast train`.
pub fn train(a: TrainArgs) -> Result<()> {
    use swarmcast_io::sensed::InputNoise;
    use swarmcast_learn::train::{train, TrainOptions};
    let kind = match a.model.as_str() {
        "interaction" => swarmcast_lstm::ModelKind::Interaction,
        "query-only" => swarmcast_lstm::ModelKind::QueryOnly,
        other => {
            return Err(bad_option(
                "--model",
                format!("`{other}` is not interaction or query-only"),
            )
            .into())
        }
    };
    // candle's CPU kernels are faster on one thread for this small network.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    let opts = TrainOptions {
        max_epochs: a.epochs,
        patience: a.patience,
        batch: a.batch,
        l2: a.l2,
        learning_rate: a.lr,
        windows_per_epoch: a.windows_per_epoch,
        valid_windows: a.valid_windows,
        seed: a.seed,
        resume: a.resume,
        init_from: a.init_from,
        init_query_from: a.init_query_from,
        keep_scaler: a.keep_scaler,
        input_noise: (!a.input_noise.is_empty()).then(|| InputNoise {
            levels_m: a.input_noise.clone(),
            fraction: a.input_noise_fraction,
            accel_psd: a.input_noise_psd,
        }),
        conditioned: a.conditioned,
        ..TrainOptions::paper(a.data, a.valid, kind, a.out.clone())
    };
    // The library names its fields; the command line speaks of its flags.
    if let Some(noise) = &opts.input_noise {
        noise.check().map_err(|(field, reason)| {
            let flag = match field {
                "input_noise.fraction" => "--input-noise-fraction",
                "input_noise.accel_psd" => "--input-noise-psd",
                _ => "--input-noise",
            };
            bad_option(flag, reason)
        })?;
    }
    let report = train(&opts)?;
    println!(
        "trained {} epochs (best {} with validation MSE {:.5} on scaled velocities) in {:.0} s; {} training windows available; wrote {}/model.safetensors and {}/config.json",
        report.state.epoch,
        report.state.best_epoch,
        report.state.best_valid,
        report.state.wall_s,
        report.train_windows,
        a.out.display(),
        a.out.display()
    );
    Ok(())
}

/// `swarmcast average`.
pub fn average(a: AverageArgs) -> Result<()> {
    let weights = if a.weight.is_empty() {
        vec![1.0 / a.model.len() as f64; a.model.len()]
    } else {
        a.weight
    };
    swarmcast_learn::average::average_models(&a.model, &weights, None, &a.out)?;
    let parts: Vec<String> = a
        .model
        .iter()
        .zip(&weights)
        .map(|(m, w)| format!("{w} × {}", m.display()))
        .collect();
    println!(
        "wrote {}/model.safetensors and {}/config.json = {}",
        a.out.display(),
        a.out.display(),
        parts.join(" + ")
    );
    Ok(())
}

/// `swarmcast select-average`.
pub fn select_average(a: SelectAverageArgs) -> Result<()> {
    use swarmcast_reports::selection::{select_average, selection_table, SelectOptions};
    let [first, second]: [std::path::PathBuf; 2] = a
        .model
        .clone()
        .try_into()
        .map_err(|_| bad_option("--model", "give exactly two models"))?;
    let options = SelectOptions {
        weights: a.weights,
        scenarios: a.scenario,
        instances: a.instances,
        seed: a.seed,
        max_slowdown: a.max_slowdown,
        stride: a.stride,
        ..SelectOptions::new([first, second], a.valid)
    };
    let selection = select_average(&options, &a.out, &Bars)?;
    println!("{}", selection_table(&selection));
    println!(
        "chose weight {} of {}; wrote {}/model.safetensors, config.json, selection.md and selection.json",
        selection.chosen_weight,
        a.model[1].display(),
        a.out.display()
    );
    Ok(())
}
