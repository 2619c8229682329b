//! Each subcommand: flags → library options → library call → printed result.

use std::path::Path;

use anyhow::{Context, Result};
use swarmcast_core::scenario::Generator;
use swarmcast_core::settings::apply_all;
use swarmcast_eval::generate::{describe, GenerateOptions};
use swarmcast_eval::tables::episode_table;
use swarmcast_eval::{run_episode, write_episode_outputs, Episode, ScenarioSource, TeamSpec};
use swarmcast_io::json::write_json;
use swarmcast_io::results::Provenance;
use swarmcast_lstm::{ModelSource, ShippedModel};
use swarmcast_planners::PlannerKind;

use crate::args::*;
use crate::bars::Bars;

/// Runs a parsed command line; a command that writes a folder claims it first and, on failure,
/// takes back what it wrote (`swarmcast_io::run_folder`).
pub fn dispatch(cli: Cli) -> Result<()> {
    use swarmcast_io::run_folder::{RunFolder, RunFolderError};
    let Some((name, dir, reuse)) = cli.command.output_folder() else {
        return execute(cli.command, cli.force);
    };
    let settings = cli.command.settings_key();
    let folder = match RunFolder::claim(dir, name, &settings, reuse, cli.force) {
        Ok(folder) => folder,
        Err(RunFolderError::Output(e)) => return Err(e.into()),
        Err(refused) => return Err(anyhow::Error::new(refused).context("--out")),
    };
    // A panic is a bug, but even then the folder must not keep a half-written run: take its
    // files back, then let the panic go on (exit 101).
    let force = cli.force;
    let outcome =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(cli.command, force)));
    match outcome {
        Ok(Ok(())) => Ok(folder.finish()?),
        Ok(Err(err)) => {
            abandon(folder);
            Err(err)
        }
        Err(panic) => {
            abandon(folder);
            std::panic::resume_unwind(panic)
        }
    }
}

/// Takes back a failed run's files (a failure to do so is reported, not raised).
fn abandon(folder: swarmcast_io::run_folder::RunFolder) {
    if let Err(cleanup) = folder.abandon() {
        eprintln!("swarmcast: could not take back the failed run's files: {cleanup}");
    }
}

fn execute(command: Command, force: bool) -> Result<()> {
    match command {
        Command::Demo(a) => demo(a),
        Command::Scenarios => {
            println!("Built-in scenarios:");
            for generator in Generator::ALL {
                println!("  {:<16} {}", generator.name(), generator.about());
            }
            println!("  (sizes: --robots N, --obstacles M, --world-size METRES)");
            println!("\nPlanners:");
            for kind in PlannerKind::ALL {
                println!("  {:<16} {}", kind.name(), kind.about());
            }
            println!("\nShipped models (--model NAME, or --model DIR for a folder):");
            for model in ShippedModel::ALL {
                println!("  {}", model.name());
            }
            Ok(())
        }
        Command::Run(a) => run(a),
        Command::Soak(a) => soak(a),
        Command::Evaluate(a) => evaluate(a),
        Command::Bench(a) if a.scale => {
            let options = swarmcast_reports::scale::ScaleOptions {
                robots: a.robots.clone(),
                planners: a.planners.clone(),
                model: a.model.clone().unwrap_or_default(),
                duration_s: a.duration,
                density_per_m2: a.density,
                obstacles_per_robot: a.obstacles_per_robot,
                seed: a.seed,
                planner: planner_settings(a.planner_config.as_deref())?,
                keep_episodes: a.episodes,
            };
            let rows = swarmcast_reports::scale::scale(&a.out, &options, &Bars)?;
            let table = swarmcast_reports::scale::table(&rows);
            results_page(
                &a.out,
                "scale.md",
                "Scale: the robot step against the team size",
                &table,
            )?;
            print!("{table}");
            println!("wrote {}/scale.{{json,md,png}}", a.out.display());
            Ok(())
        }
        Command::Bench(a) => {
            let planner = planner_settings(a.planner_config.as_deref())?;
            let bench = swarmcast_reports::bench::bench(
                &a.out,
                a.steps,
                &a.model.clone().unwrap_or_default(),
                a.predict_only,
                planner.as_ref(),
                &Bars,
            )?;
            let page = swarmcast_reports::bench::bench_markdown(&bench);
            results_page(&a.out, "bench.md", "Benchmarks", &page)?;
            print!("{page}");
            println!("wrote {0}/bench.json and {0}/bench.md", a.out.display());
            Ok(())
        }
        Command::Generate(a) => generate(a),
        Command::ModelCards(a) => {
            let page = swarmcast_reports::model_cards::model_cards(&a.dir)?;
            let path = a.dir.join("README.md");
            swarmcast_io::atomic::write_bytes_atomic(&path, page.as_bytes())?;
            println!("wrote {}", path.display());
            Ok(())
        }
        Command::Merge(a) if a.inputs.iter().all(|p| p.is_dir()) => {
            merge_evaluation(&a.inputs, &a.out)
        }
        Command::Merge(a) => {
            let merged = swarmcast_eval::generate::merge(&a.inputs, &a.out)?;
            println!("{}", describe(&merged, &a.out));
            Ok(())
        }
        Command::EvalPrediction(a) => {
            let models = if a.model.is_empty() {
                ShippedModel::ALL.map(ModelSource::Shipped).to_vec()
            } else {
                a.model
            };
            // The library notes each curve as it is done.
            let neighbourhoods: Vec<_> = a
                .neighbours
                .iter()
                .map(|&k| swarmcast_core::neighbourhood::Neighbourhood {
                    radius_m: a.radius,
                    encoded_robots: k,
                    ..Default::default()
                })
                .collect();
            let curves = swarmcast_reports::prediction::eval_prediction(
                &a.data,
                &models,
                &neighbourhoods,
                a.stride,
                a.no_mpc,
                swarmcast_reports::prediction::PredictionInputs {
                    noise: a.input_noise.map(|std| {
                        swarmcast_io::sensed::InputNoise::single(std, 1.0, a.input_noise_psd)
                    }),
                    seed: a.input_noise_seed,
                },
                &a.out,
                &Bars,
            )?;
            let page = swarmcast_reports::prediction::curves_markdown(&curves);
            results_page(
                &a.out,
                "prediction.md",
                "Prediction error along the horizon",
                &page,
            )?;
            println!(
                "wrote {0}/prediction.{{json,md,png}} and {0}/prediction-conditions.png",
                a.out.display()
            );
            Ok(())
        }
        Command::Reproduce(a) => {
            let defaults = swarmcast_reports::reproduce::ReproduceOptions::default();
            let options = swarmcast_reports::reproduce::ReproduceOptions {
                quick: a.quick,
                retrain: a.retrain,
                model: a.model.unwrap_or(defaults.model),
                query_model: a.query_model.or(defaults.query_model),
                default_model: a.default_model.unwrap_or(defaults.default_model),
                plant_model: a.plant_model.or(defaults.plant_model),
                instances: a.instances,
                seed: a.seed,
                provenance: Some(Provenance::of(command_line())),
            };
            let report = swarmcast_reports::reproduce::reproduce(&options, &a.out, &Bars)?;
            println!("{report}");
            println!("wrote {}/report.md", a.out.display());
            Ok(())
        }
        #[cfg(feature = "learn")]
        Command::Train(a) => crate::learn::train(a),
        #[cfg(feature = "learn")]
        Command::Average(a) => crate::learn::average(a),
        #[cfg(feature = "learn")]
        Command::SelectAverage(a) => crate::learn::select_average(a),
        #[cfg(feature = "runtime")]
        Command::Arena(a) => crate::runtime::arena(a),
        #[cfg(feature = "runtime")]
        Command::Robot(a) => crate::runtime::robot(a),
        #[cfg(feature = "runtime")]
        Command::Launch(a) => crate::runtime::launch(a, force),
        #[cfg(feature = "runtime")]
        Command::Export(a) => crate::runtime::export(a),
        #[cfg(feature = "runtime")]
        Command::Child(a) => crate::runtime::child(a),
    }
}

/// The command line as typed, with the program named `swarmcast` (arguments with spaces quoted).
fn command_line() -> String {
    let args = std::env::args().skip(1).map(|a| {
        if a.contains(char::is_whitespace) {
            format!("'{a}'")
        } else {
            a
        }
    });
    std::iter::once("swarmcast".to_string())
        .chain(args)
        .collect::<Vec<_>>()
        .join(" ")
}

/// Writes `dir/file`, a results page under this run's header (command, commit, date, machine).
fn results_page(dir: &Path, file: &str, title: &str, body: &str) -> Result<()> {
    let provenance = Provenance::of(command_line());
    Ok(swarmcast_io::results::write_page(
        &dir.join(file),
        &provenance,
        title,
        body,
    )?)
}

fn print_episode(out: &Path, episode: &Episode, gif: bool) -> Result<()> {
    write_episode_outputs(out, episode, gif)?;
    print!("{}", episode_table(&episode.metrics));
    println!(
        "wrote {}/{{episode.npz, metrics.json, trajectories.png{}}}",
        out.display(),
        if gif { ", replay.gif" } else { "" }
    );
    Ok(())
}

fn run(a: RunArgs) -> Result<()> {
    let source = ScenarioSource::resolve(&a.scenario, a.counts.size())?
        .with_overrides(&a.counts.overrides()?);
    source.check()?;
    let team = TeamSpec::parse_with_model(&a.planner, a.mix.as_deref(), a.model.as_ref())?
        .with_latency_compensation(a.counts.compensate_latency);
    #[cfg(feature = "runtime")]
    let started_ns = swarmcast_runtime::ros::keys::wall_clock_ns().max(0) as u64;
    let episode = run_episode(&source, &team, a.instance, a.seed, true)?;
    print_episode(&a.out, &episode, a.gif)?;
    #[cfg(feature = "runtime")]
    if let Some(dir) = &a.record {
        crate::runtime::record_episode(&a.out.join("episode.npz"), dir, started_ns)?;
    }
    Ok(())
}

fn soak(a: SoakArgs) -> Result<()> {
    let source = ScenarioSource::resolve(&a.scenario, a.counts.size())?
        .with_overrides(&a.counts.overrides()?);
    source.check()?;
    let team = TeamSpec::parse_with_model(&a.planner, None, a.model.as_ref())?
        .with_latency_compensation(a.counts.compensate_latency);
    let scenario = source.instance(0, a.seed);
    let s =
        swarmcast_reports::soak::soak(&a.out, &scenario, &team, a.steps, a.window, a.seed, &Bars)?;
    results_page(&a.out, "soak.md", "Soak: one long episode", &s.markdown())?;
    println!("{}", s.line());
    println!(
        "wrote {0}/soak.jsonl, {0}/soak.json and {0}/soak.md",
        a.out.display()
    );
    Ok(())
}

fn demo(a: DemoArgs) -> Result<()> {
    let source = ScenarioSource::builtin(Generator::AsymmetricSwap);
    // The paper's planner: decentralized RNN-MPC on the shipped default model, as in every
    // other command.
    let team = TeamSpec::parse_with_model("rnn", None, a.model.as_ref())?;
    let model = team
        .model_for()
        .map_or_else(String::new, |(_, model)| model.to_string());
    println!(
        "demo: 6-robot asymmetric swap (instance {}, seed {}) with the `{}` planner (model {model})",
        a.instance,
        a.seed,
        team.name(),
    );
    let episode = run_episode(&source, &team, a.instance, a.seed, true)?;
    print_episode(&a.out, &episode, true)
}

fn evaluate(a: EvaluateArgs) -> Result<()> {
    let overrides = a.counts.overrides()?;
    let sources = a
        .scenario
        .iter()
        .map(|s| {
            ScenarioSource::resolve(s, a.counts.size())
                .map(|source| source.with_overrides(&overrides))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let teams = a
        .planner
        .iter()
        .map(|p| {
            TeamSpec::parse_with_model(p, a.mix.as_deref(), a.model.as_ref())
                .map(|t| t.with_latency_compensation(a.counts.compensate_latency))
        })
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(text) = &a.shard {
        let shard = swarmcast_eval::generate::parse_shard(text)?;
        let part = swarmcast_eval::evaluate::evaluate_shard(
            &sources,
            &teams,
            a.instances,
            a.seed,
            shard,
            &Bars,
        )?;
        write_json(&a.out.join("shard.json"), &part)?;
        println!(
            "shard {}/{}: {} episodes → {}/shard.json; join all shards with `swarmcast merge DIR_0 … --out DIR`",
            part.shard,
            part.shards,
            part.episodes.len(),
            a.out.display()
        );
        return Ok(());
    }
    let result = swarmcast_eval::evaluate(&sources, &teams, a.instances, a.seed, &Bars)?;
    print_evaluation(&a.out, &result)
}

/// Writes and prints an evaluation's outputs.
fn print_evaluation(out: &Path, result: &swarmcast_eval::Evaluation) -> Result<()> {
    let table = swarmcast_eval::evaluate::write_evaluation(out, result)?;
    print!("{table}");
    for s in &result.summaries {
        if let Some(own) = s.own_robot_collision_instances {
            println!(
                "{} / {}: {own} of {} instances with a collision of the team's own robots ({} with any)",
                s.scenario, s.planner, s.instances, s.collision_instances
            );
        }
    }
    println!(
        "wrote {0}/summary.json, {0}/summary.md, {0}/episodes.json",
        out.display()
    );
    Ok(())
}

/// `merge` of evaluation shards: every input is a folder holding a `shard.json`.
fn merge_evaluation(inputs: &[std::path::PathBuf], out: &Path) -> Result<()> {
    let shards = inputs
        .iter()
        .map(|dir| swarmcast_eval::evaluate::EvaluationShard::read(&dir.join("shard.json")))
        .collect::<Result<Vec<_>, _>>()?;
    let result = swarmcast_eval::evaluate::merge_shards(&shards)?;
    swarmcast_io::atomic::check_target(out)?;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    print_evaluation(out, &result)
}

fn generate(a: GenerateArgs) -> Result<()> {
    let options = GenerateOptions {
        preset: a.preset,
        robots: a.robots,
        obstacles: a.obstacles,
        steps: a.steps,
        segment_steps: a.segment_steps,
        seed: a.seed,
        shard: a
            .shard
            .as_deref()
            .map(swarmcast_eval::generate::parse_shard)
            .transpose()?,
        plant: a.plant.plant(),
        plan_stride: a.log_plans,
        planner: a.planner,
        model: a.model,
        ..GenerateOptions::default()
    };
    let options = apply_all(&options, &assignments(&a.settings)?)?;
    let log = swarmcast_eval::generate::generate(&options, &a.out, &Bars)?;
    println!("{}", describe(&log, &a.out));
    Ok(())
}
