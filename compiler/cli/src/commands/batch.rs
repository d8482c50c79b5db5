//! `policyc batch FILE --targets bt,fsm,hfsm --scenarios nominal,… --episodes N [--jobs N]
//! [--seed S] [--shard I/N] [--out results.jsonl] [--chatter N/WINDOW|off]
//! [--require-success RATE]`: many simulated episodes in parallel, summarised by the table
//! `policyc report` prints.
//!
//! Episode `k` is counted over targets × scenarios × episodes, in that order; episode `e` of
//! scenario `s` runs with seed `S + s·N + e` for every target, so targets meet the same
//! disturbances and the report can pair them. Shard `I/N` runs the episodes with
//! `k % N == I`; so shards run on several machines produce exactly the records of one big run,
//! and `policyc report` merges them in any order.

use super::{analyze_for_task, expect_compiled, options};
use crate::commands::run::{load_lab, load_scenario, parse_seconds, ChatterArg};
use crate::evaluation::{parse_required_success, render, EpisodeRecord, Evaluation, RequiredSuccess};
use crate::io::{write_atomically, write_output, CliError};
use crate::render::MessageFormat;
use crate::Allow;
use policyc_ir::{Lowered, Target};
use policyc_runtime::{NoTrace, Policy, RunConfig};
use policyc_sim::episode::run_episode;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct BatchArgs {
    /// The policy file (.pol).
    file: PathBuf,
    /// Comma-separated targets.
    #[arg(long, value_delimiter = ',', default_value = "bt,fsm,hfsm", value_parser = super::TargetParser)]
    targets: Vec<Target>,
    /// Comma-separated scenario names or scenario files.
    #[arg(long, value_delimiter = ',', default_value = "nominal")]
    scenarios: Vec<String>,
    /// Episodes per target and scenario.
    #[arg(long, default_value_t = 10)]
    episodes: u64,
    /// Worker threads (default: one per core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Seed of the first episode; episode e of the s-th scenario uses seed + s·episodes + e,
    /// the same for every target.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Run only shard I of N (0-based), e.g. `--shard 3/8`.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<(u64, u64)>,
    /// Write one JSON record per episode here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// `lab` (default) or a world TOML file.
    #[arg(long, default_value = "lab")]
    world: String,
    /// Simulated-time budget of one episode, in seconds.
    #[arg(long, default_value_t = 900.0, value_parser = parse_seconds)]
    max_time: f64,
    #[arg(long)]
    task: Option<String>,
    /// Turn these errors into warnings.
    #[arg(long, value_enum)]
    allow: Vec<Allow>,
    #[command(flatten)]
    chatter: ChatterArg,
    /// Exit 3 when a cell's success rate is below RATE: `0.9` for every reactive target (bt,
    /// fsm, hfsm), or per target, `bt=0.9,fsm=0.8`.
    #[arg(long, value_parser = parse_required_success)]
    require_success: Option<RequiredSuccess>,
}

/// The first name that occurs earlier in `names` too.
fn first_repeated<'a>(names: &[&'a str]) -> Option<&'a str> {
    names.iter().enumerate().find(|(index, name)| names[..*index].contains(name)).map(|(_, name)| *name)
}

fn parse_shard(text: &str) -> Result<(u64, u64), String> {
    let usage = || format!("`{text}` is not a shard: write I/N with 0 <= I < N, e.g. 0/4");
    let (index, count) = text.split_once('/').ok_or_else(usage)?;
    let index: u64 = index.trim().parse().map_err(|_| usage())?;
    let count: u64 = count.trim().parse().map_err(|_| usage())?;
    if count == 0 || index >= count {
        return Err(usage());
    }
    Ok((index, count))
}

pub fn run(args: &BatchArgs, format: MessageFormat) -> Result<ExitCode, CliError> {
    if args.world == "symbolic" {
        return Err(CliError(
            "`policyc batch` runs simulated episodes: use `--world lab` or a world file".into(),
        ));
    }
    // A target or scenario given twice would merge two runs into one cell of the table.
    let targets: Vec<&str> = args.targets.iter().map(|t| t.name()).collect();
    let scenario_names: Vec<&str> = args.scenarios.iter().map(String::as_str).collect();
    for (option, names) in [("--targets", &targets), ("--scenarios", &scenario_names)] {
        if let Some(name) = first_repeated(names) {
            return Err(CliError(format!("`{name}` is given twice in {option}")));
        }
    }
    let (analysis, task) =
        match analyze_for_task(&args.file, args.task.as_deref(), options(&args.allow), format)? {
            Ok(found) => found,
            Err(code) => return Ok(code),
        };
    let model = &analysis.model;
    let compiled = expect_compiled(&analysis, task)?;
    let lab = load_lab(&args.world)?;
    let scenarios: Vec<(String, policyc_sim::Scenario)> = args
        .scenarios
        .iter()
        .map(|name| load_scenario(name).map(|s| (name.clone(), s)))
        .collect::<Result<_, _>>()?;

    // Lower each target once; episodes share the structures read-only.
    let lowered: BTreeMap<Target, Lowered> =
        args.targets.iter().map(|&target| (target, compiled.lower(target))).collect();
    // Every episode's target is one of `args.targets`, all lowered just above.
    let policy_of = |target: Target| Policy::from(&lowered[&target]);

    // Check the bindings once, so a naming mistake is one clear error, not N failed episodes.
    {
        let mut probe = policyc_sim::SimWorld::new(lab.clone(), &scenarios[0].1, args.seed)
            .map_err(|err| CliError(format!("scenario `{}`: {err}", scenarios[0].0)))?;
        if let Err(err) = probe.bind(model) {
            eprintln!("error: {err}");
            return Ok(ExitCode::from(1));
        }
        // Every target uses the same skills and conditions, so the first mismatching target's
        // diagnostics are all of them.
        for &target in &args.targets {
            if let Err(error) =
                policyc_runtime::Session::new(&policy_of(target), model, &probe, &RunConfig::default())
            {
                super::run::print_binding_error(&analysis, &error, format);
                return Ok(ExitCode::from(1));
            }
        }
    }

    let mut episodes = Vec::new();
    let mut k = 0u64;
    for &target in &args.targets {
        for (scenario_index, _) in scenarios.iter().enumerate() {
            for episode in 0..args.episodes {
                if args.shard.is_none_or(|(index, count)| k % count == index) {
                    let seed = args.seed.wrapping_add(scenario_index as u64 * args.episodes + episode);
                    episodes.push((k, target, scenario_index, seed));
                }
                k += 1;
            }
        }
    }
    let batch_episodes = k;

    let max_ticks = (args.max_time / policyc_sim::TICK).ceil().max(1.0) as u64;
    let config = RunConfig { max_ticks, chatter: args.chatter.limit.0, ..RunConfig::default() };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .map_err(|err| CliError(format!("cannot start worker threads: {err}")))?;
    let progress = indicatif::ProgressBar::new(episodes.len() as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} episodes, {elapsed} (eta {eta})")
    {
        progress.set_style(style);
    }
    let results: Vec<Result<EpisodeRecord, String>> = pool.install(|| {
        episodes
            .par_iter()
            .map(|&(k, target, scenario_index, seed)| {
                let (scenario_name, scenario) = &scenarios[scenario_index];
                let episode = run_episode(
                    &policy_of(target),
                    model,
                    lab.clone(),
                    scenario,
                    seed,
                    &config,
                    &mut NoTrace,
                )
                .map_err(|e| e.to_string())?;
                let (summary, stats) = (episode.summary, episode.stats);
                progress.inc(1);
                Ok(EpisodeRecord {
                    episode: k,
                    batch_episodes,
                    target: target.name().to_string(),
                    scenario: scenario_name.clone(),
                    seed,
                    outcome: summary.outcome,
                    success: summary.is_success(),
                    reason: summary.reason,
                    sim_time: policyc_runtime::round_time(stats.sim_time),
                    ticks: summary.ticks,
                    skill_starts: summary.skill_starts,
                    skill_failures: summary.skill_failures,
                    preemptions: summary.preemptions,
                    recoveries: summary.recoveries,
                    distance_driven: crate::evaluation::round_to(stats.distance_driven, 1e3),
                    recharges: stats.recharges,
                    battery_min: crate::evaluation::round_to(stats.battery_min, 1e6),
                    failures: summary.failures,
                })
            })
            .collect()
    });
    progress.finish_and_clear();
    let records: Vec<EpisodeRecord> = results.into_iter().collect::<Result<_, _>>().map_err(CliError)?;

    if let Some(path) = &args.out {
        let mut jsonl = String::new();
        for record in &records {
            jsonl += &serde_json::to_string(record).map_err(|err| CliError(err.to_string()))?;
            jsonl.push('\n');
        }
        write_atomically(path, jsonl.as_bytes())?;
    }
    let evaluation = Evaluation::of(&records);
    write_output(None, &render::table(&evaluation))?;
    Ok(super::report::check_required_success(args.require_success.as_ref(), &evaluation))
}
