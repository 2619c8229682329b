//! Each subcommand: flags → library options → library call → printed result.

use std::path::{Path, PathBuf};

use swarmcast_io::run_folder::Reuse;

use anyhow::Result;
use swarmcast_core::scenario::Generator;
use swarmcast_eval::generate::{describe, GenerateOptions};
use swarmcast_eval::tables::episode_table;
use swarmcast_eval::{run_episode, write_episode_outputs, Episode, ScenarioSource, TeamSpec};
use swarmcast_io::results::Provenance;
use swarmcast_reports::{bench, prediction, reproduce, scale};

use crate::args::*;
use crate::bars::Bars;
use swarmcast_flags::folder::{write_into, OutputFolder};
use swarmcast_flags::{options, planner_settings, scenario_sources};

/// The output folder a command claims (its `--out`, named by the command) and what a rerun may
/// reuse there: every command with an `--out` folder, but not `generate` and `merge` of data
/// sets (a file).
fn output_folder(matches: &clap::ArgMatches) -> Option<(&str, PathBuf, Reuse)> {
    let (name, m) = matches.subcommand()?;
    let out = m.try_get_one::<PathBuf>("out").ok().flatten()?.clone();
    let reuse = match name {
        "generate" => return None,
        "merge" if !m.get_many::<PathBuf>("inputs")?.all(|p| p.is_dir()) => return None,
        "reproduce" => Reuse::SameSettings,
        "train" if m.get_flag("resume") => Reuse::Always,
        _ => Reuse::Fresh,
    };
    Some((name, out, reuse))
}

/// Runs a parsed command line; a command that writes a folder claims it first
/// (`swarmcast_flags::folder`).
pub fn dispatch(cli: Cli, matches: &clap::ArgMatches) -> Result<()> {
    let Some((command, dir, reuse)) = output_folder(matches) else {
        return execute(cli.command);
    };
    let settings = cli.command.settings_key();
    let (dir, force) = (&dir, cli.force);
    let out = OutputFolder {
        dir,
        command,
        reuse,
        settings: &settings,
        force,
    };
    write_into(out, || execute(cli.command))
}

fn execute(command: Command) -> Result<()> {
    match command {
        Command::Demo(a) => demo(a),
        Command::Scenarios => {
            print!("{}", swarmcast_eval::scenarios::catalogue());
            Ok(())
        }
        Command::Run(a) => run(a),
        Command::Soak(a) => soak(a),
        Command::Evaluate(a) => evaluate(a),
        Command::Bench(a) if a.scale => {
            let planner = planner_settings(a.planner_config.as_deref())?;
            let base = scale::ScaleOptions {
                planner,
                ..Default::default()
            };
            let rows = scale::scale(&a.out, &options(&base, &a, &a.set)?, &Bars)?;
            print!("{}", scale::write_page(&a.out, &rows, &provenance())?);
            Ok(())
        }
        Command::Bench(a) => {
            let planner = planner_settings(a.planner_config.as_deref())?;
            let model = a.model.clone().unwrap_or_default();
            let (out, steps, only) = (&a.out, a.steps, a.predict_only);
            let run = bench::bench(out, steps, &model, only, planner.as_ref(), &Bars)?;
            print!("{}", bench::write_page(out, &run, &provenance())?);
            Ok(())
        }
        Command::Generate(a) => {
            let options = options(&GenerateOptions::default(), &a, &a.set)?;
            let log = swarmcast_eval::generate::generate(&options, &a.out, &Bars)?;
            println!("{}", describe(&log, &a.out));
            Ok(())
        }
        Command::ModelCards(a) => {
            let page = swarmcast_reports::model_cards::model_cards(&a.dir)?;
            let path = a.dir.join("README.md");
            swarmcast_io::atomic::write_bytes_atomic(&path, page.as_bytes())?;
            println!("wrote {}", path.display());
            Ok(())
        }
        Command::Merge(a) if a.inputs.iter().all(|p| p.is_dir()) => print_evaluation(
            &a.out,
            &swarmcast_eval::evaluate::merge_shard_folders(&a.inputs)?,
        ),
        Command::Merge(a) => {
            let merged = swarmcast_eval::generate::merge(&a.inputs, &a.out)?;
            println!("{}", describe(&merged, &a.out));
            Ok(())
        }
        Command::EvalPrediction(a) => {
            let options = options(&prediction::PredictionOptions::default(), &a, &a.set)?;
            prediction::eval_prediction_page(&options, &a.out, &provenance(), &Bars)?;
            Ok(())
        }
        Command::Reproduce(a) => {
            let mut options = options(&reproduce::ReproduceOptions::default(), &a, &a.set)?;
            options.provenance = Some(provenance());
            println!("{}", reproduce::reproduce(&options, &a.out, &Bars)?);
            Ok(())
        }
        #[cfg(feature = "learn")]
        Command::Train(a) => crate::learn::train(a),
        #[cfg(feature = "learn")]
        Command::Average(a) => crate::learn::average(a),
        #[cfg(feature = "learn")]
        Command::SelectAverage(a) => crate::learn::select_average(a),
    }
}

/// This run's provenance: the command line as typed (arguments with spaces quoted), the
/// commit, the date and the machine.
fn provenance() -> Provenance {
    let args = std::env::args()
        .skip(1)
        .map(|a| match a.contains(char::is_whitespace) {
            true => format!("'{a}'"),
            false => a,
        });
    Provenance::of(
        std::iter::once("swarmcast".into())
            .chain(args)
            .collect::<Vec<_>>()
            .join(" "),
    )
}

fn print_episode(out: &Path, episode: &Episode, gif: bool) -> Result<()> {
    write_episode_outputs(out, episode, gif)?;
    print!("{}", episode_table(&episode.metrics));
    Ok(())
}

/// The scenarios of `names` and the teams of `planners` that the flags ask for.
fn sources_and_teams(
    names: &[String],
    planners: &[String],
    a: &TeamArgs,
) -> Result<(Vec<ScenarioSource>, Vec<TeamSpec>)> {
    let sources = scenario_sources(names, &a.scenario)?;
    let teams = (planners.iter())
        .map(|p| {
            Ok(
                TeamSpec::parse_with_model(p, a.mix.as_deref(), a.model.as_ref())?
                    .with_latency_compensation(a.compensate_latency),
            )
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((sources, teams))
}

fn run(a: RunArgs) -> Result<()> {
    let (sources, teams) = sources_and_teams(&[a.scenario], &[a.planner], &a.team)?;
    let started_ns = crate::ros::wall_clock_ns();
    let episode = run_episode(&sources[0], &teams[0], a.instance, a.team.seed, true)?;
    print_episode(&a.team.out, &episode, a.gif)?;
    if let Some(dir) = &a.record {
        crate::ros::record_episode(&a.team.out.join("episode.npz"), dir, started_ns)?;
    }
    Ok(())
}

fn soak(a: SoakArgs) -> Result<()> {
    let (sources, teams) = sources_and_teams(&[a.scenario], &[a.planner], &a.team)?;
    let (out, seed) = (&a.team.out, a.team.seed);
    let scenario = sources[0].instance(0, seed);
    let s =
        swarmcast_reports::soak::soak(out, &scenario, &teams[0], a.steps, a.window, seed, &Bars)?;
    s.write_page(out, &provenance())?;
    println!("{}", s.line());
    Ok(())
}

fn demo(a: DemoArgs) -> Result<()> {
    let source = ScenarioSource::builtin(Generator::AsymmetricSwap);
    // The paper's planner: decentralized RNN-MPC on the shipped default model.
    let team = TeamSpec::parse_with_model("rnn", None, a.model.as_ref())?;
    let model = team
        .model_for()
        .map_or_else(String::new, |(_, m)| m.to_string());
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
    let (sources, teams) = sources_and_teams(&a.scenario, &a.planner, &a.team)?;
    let (out, seed) = (&a.team.out, a.team.seed);
    let Some(shard) = a.shard else {
        let result = swarmcast_eval::evaluate(&sources, &teams, a.instances, seed, &Bars)?;
        return print_evaluation(out, &result);
    };
    let part = swarmcast_eval::evaluate::evaluate_shard(
        &sources,
        &teams,
        a.instances,
        seed,
        shard,
        &Bars,
    )?;
    let file = part.write_into(out)?;
    let (i, n, k) = (part.shard, part.shards, part.episodes.len());
    println!("shard {i}/{n}: {k} episodes → {}; join all shards with `swarmcast merge DIR_0 … --out DIR`", file.display());
    Ok(())
}

/// Writes and prints an evaluation's outputs.
fn print_evaluation(out: &Path, result: &swarmcast_eval::Evaluation) -> Result<()> {
    print!(
        "{}",
        swarmcast_eval::evaluate::write_evaluation(out, result)?
    );
    Ok(())
}
