//! The training subcommands (feature `learn`): flags → `swarmcast-learn` / `swarmcast-reports`.

use anyhow::Result;
use swarmcast_data::sensed::InputNoise;
use swarmcast_learn::train::TrainOptions;
use swarmcast_lstm::ModelKind;
use swarmcast_reports::selection::{selection_table, SelectOptions};

use crate::args::{AverageArgs, SelectAverageArgs, TrainArgs};
use crate::bars::Bars;
use swarmcast_flags::options;

/// `swarmcast train`.
pub fn train(a: TrainArgs) -> Result<()> {
    // candle's CPU kernels are faster on one thread for this small network.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    let mut base = TrainOptions::paper(vec![], vec![], ModelKind::Interaction, a.out.clone());
    base.input_noise = (!a.input_noise_levels_m.is_empty()).then(|| InputNoise {
        levels_m: a.input_noise_levels_m.clone(),
        fraction: a.input_noise_fraction.unwrap_or(0.5),
        accel_psd: 1.0,
    });
    let report = swarmcast_learn::train::train(&options(&base, &a, &a.set)?)?;
    let s = &report.state;
    let (e, best, mse, wall, n) = (
        s.epoch,
        s.best_epoch,
        s.best_valid,
        s.wall_s,
        report.train_windows,
    );
    println!("trained {e} epochs (best {best}, validation MSE {mse:.5} on scaled velocities) in {wall:.0} s; {n} training windows");
    Ok(())
}

/// `swarmcast average`.
pub fn average(a: AverageArgs) -> Result<()> {
    let n = a.model.len();
    let weights = if a.weight.is_empty() {
        vec![1.0 / n as f64; n]
    } else {
        a.weight
    };
    swarmcast_learn::average::average_models(&a.model, &weights, None, &a.out)?;
    let parts: Vec<String> = (a.model.iter().zip(&weights))
        .map(|(m, w)| format!("{w} × {}", m.display()))
        .collect();
    println!("averaged {}", parts.join(" + "));
    Ok(())
}

/// `swarmcast select-average`.
pub fn select_average(a: SelectAverageArgs) -> Result<()> {
    let models = [a.models[0].clone(), a.models[1].clone()];
    let options = options(&SelectOptions::new(models, a.valid.clone()), &a, &a.set)?;
    let selection = swarmcast_reports::selection::select_average(&options, &a.out, &Bars)?;
    println!("{}", selection_table(&selection));
    let (w, b) = (selection.chosen_weight, a.models[1].display());
    println!("chose weight {w} of {b}");
    Ok(())
}
