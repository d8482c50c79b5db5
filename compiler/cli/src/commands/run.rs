//! `policyc run FILE --target T [--world lab|symbolic|W.toml] [--scenario S] [--seed N]
//! [--trace OUT.jsonl] [--plot OUT.svg] [--max-time SECONDS] [--max-ticks N]
//! [--chatter N/WINDOW|off] [--rate HZ] [--view PAGE.html] [--serve ADDR]`: run the policy on
//! the simulated lab (the default) or the symbolic world and print a summary. `--rate` paces the
//! ticks on the wall clock and reports ticks that overran their period. `--view` writes the
//! run's page (`policyc view`) when it ends; `--serve` shows it live while it runs, at `--rate`
//! or else at real time (see `view.rs`).
//!
//! Exit codes: 0 when the outcome is `success` (the goal holds at the end); 3 when it ran but
//! ended otherwise (`failure`, `plan-ended-goal-false`, `tick-limit`, `chattering`,
//! `stopped-by-emergency`); 1 for errors in the policy (including names the world does not
//! know, and skills or conditions the world does not implement as declared: every mismatch is
//! a diagnostic, before the first tick); 2 for usage and I/O errors; 130 when Ctrl-C stopped a
//! served run (it has no outcome; `--trace` and `--view` still get what ran).

use super::{analyze_for_task, expect_compiled, options, print_diagnostic_list, print_diagnostics};
use crate::io::{read_source, write_atomically, CliError};
use crate::render::MessageFormat;
use crate::Allow;
use policyc_runtime::{ChatterLimit, Policy, RunConfig, RunSummary, TickRate};
use policyc_sim::episode::{run_episode_watched, EpisodeError, Watched};
use policyc_view::live::Finish;
use policyc_view::watch::SimObserver;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Exit code of a run that executed but did not reach its goal.
pub const EXIT_RUN_FAILED: u8 = 3;
/// Exit code of a served run stopped by Ctrl-C (128 + SIGINT, as shells report it).
pub const EXIT_STOPPED: u8 = 130;

#[derive(clap::Args, Clone)]
pub struct RunArgs {
    /// The policy file (.pol).
    pub file: PathBuf,
    #[arg(long, value_parser = super::TargetParser)]
    pub target: policyc_ir::Target,
    /// `lab` (the embedded simulated lab, default), `symbolic` (declared effects only, no
    /// physics), or a world TOML file.
    #[arg(long, default_value = "lab")]
    pub world: String,
    /// A scenario by name, a scenario TOML file, or `help` to list the named ones. (The long
    /// help lists every named scenario, from the same table as `policyc scenarios`.)
    #[arg(long, default_value = "nominal", long_help = super::scenarios::help_text())]
    pub scenario: String,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the trace (one JSON object per line) here.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Write a top-down SVG of the robot's path (simulated worlds only).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Stop after this much simulated time (simulated worlds; default 900 s).
    #[arg(long, value_parser = parse_seconds)]
    pub max_time: Option<f64>,
    /// Stop after this many ticks (overrides --max-time).
    #[arg(long)]
    pub max_ticks: Option<u64>,
    /// The task to run when the file has several.
    #[arg(long)]
    pub task: Option<String>,
    /// Turn these errors into warnings (e.g. run a chattering policy to watch it chatter).
    #[arg(long, value_enum)]
    pub allow: Vec<Allow>,
    #[command(flatten)]
    pub chatter: ChatterArg,
    /// Pace the ticks on the wall clock at HZ ticks per second (a real robot's control rate);
    /// ticks that overrun their period are counted and reported. Default: as fast as possible
    /// (with `--serve`: real time).
    #[arg(long, value_name = "HZ", value_parser = TickRate::parse)]
    pub rate: Option<TickRate>,
    /// Write the run's page here when it ends: the policy's graph coloured tick by tick, the
    /// lab, the conditions and the events (the page `policyc view` makes of the trace).
    #[arg(long, value_name = "PAGE.html")]
    pub view: Option<PathBuf>,
    /// Serve that page live on ADDR while the run goes on, at `--rate` or real time
    /// (`127.0.0.1:8000`; a PORT alone is loopback; port 0 picks a free one, printed on
    /// stderr). Ctrl-C stops the run.
    #[arg(long, value_name = "ADDR", value_parser = super::view::parse_serve_address)]
    pub serve: Option<SocketAddr>,
}

/// `--chatter`, shared by `run` and `batch`.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct ChatterArg {
    /// The runtime chattering detector: stop the run when one pair of actions undoes each
    /// other's work more than N times within WINDOW ticks (`3/1000`), or `off`.
    #[arg(long = "chatter", value_name = "N/WINDOW|off", default_value = "3/1000", value_parser = parse_chatter)]
    pub limit: ChatterSetting,
}

/// The parsed `--chatter` value: `None` is `off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChatterSetting(pub Option<ChatterLimit>);

fn parse_chatter(text: &str) -> Result<ChatterSetting, String> {
    policyc_runtime::chatter::parse_chatter_limit(text).map(ChatterSetting)
}

/// The value parser of every option in seconds: a finite number above zero (`nan`, `inf`
/// and negative budgets would otherwise become a one-tick or endless run).
pub fn parse_seconds(text: &str) -> Result<f64, String> {
    let seconds: f64 = text.trim().parse().map_err(|_| format!("`{text}` is not a number of seconds"))?;
    if !seconds.is_finite() || seconds <= 0.0 {
        return Err(format!("`{text}` is not a positive, finite number of seconds"));
    }
    Ok(seconds)
}

/// Default simulated-time budget of one run.
const DEFAULT_MAX_TIME: f64 = 900.0;
/// Default tick budget of a symbolic run.
const DEFAULT_SYMBOLIC_TICKS: u64 = 10_000;

pub fn run(args: &RunArgs, format: MessageFormat) -> Result<ExitCode, CliError> {
    if args.scenario == "help" {
        return super::scenarios::run();
    }
    let (analysis, task) =
        match analyze_for_task(&args.file, args.task.as_deref(), options(&args.allow), format)? {
            Ok(found) => found,
            Err(code) => return Ok(code),
        };
    let model = &analysis.model;
    let compiled = expect_compiled(&analysis, task)?;
    let lowered = compiled.lower(args.target);
    let policy = Policy::from(&lowered);

    if args.world == "symbolic" {
        if args.plot.is_some() {
            return Err(CliError(
                "`--plot` needs a simulated world; the symbolic world has no geometry".into(),
            ));
        }
        let scenario = if args.scenario == "nominal" {
            policyc_runtime::Scenario::default()
        } else {
            let path = Path::new(&args.scenario);
            if !path.exists() {
                return Err(CliError(format!(
                    "the symbolic world takes a scenario TOML file, and `{}` is not one (named scenarios belong to the simulated lab)",
                    args.scenario
                )));
            }
            let text = read_source(path)?;
            policyc_runtime::Scenario::parse(&text, model)
                .map_err(|err| CliError(format!("{}: {err}", path.display())))?
        };
        let mut world = policyc_runtime::SymbolicWorld::new(model, &scenario, args.seed);
        let rate = super::view::run_rate(args.rate, args.serve.is_some(), super::view::SYMBOLIC_TICK_SECONDS);
        let config = run_config(args.max_ticks.unwrap_or(DEFAULT_SYMBOLIC_TICKS), args.chatter, rate);
        let mut watch = watch(args, &policy, model, None)?;
        let result = if watch.serving() {
            super::view::run_symbolic_served(&policy, model, &mut world, &config, &mut watch)
        } else {
            policyc_runtime::run(&policy, model, &mut world, &config, watch.sink()).map(Ok)
        };
        let summary = match result {
            Ok(Ok(summary)) => summary,
            Ok(Err(ticks)) => {
                watch.finish(Finish::Stopped)?;
                print_stopped(ticks, None);
                return Ok(ExitCode::from(EXIT_STOPPED));
            }
            Err(error) => {
                print_binding_error(&analysis, &error, format);
                return Ok(ExitCode::from(1));
            }
        };
        watch.finish(Finish::Ended)?;
        print_summary(&summary, None, 0.0);
        return Ok(exit_for(&summary));
    }

    let lab = load_lab(&args.world)?;
    let scenario = load_scenario(&args.scenario)?;
    let max_ticks = args.max_ticks.unwrap_or_else(|| {
        (args.max_time.unwrap_or(DEFAULT_MAX_TIME) / policyc_sim::TICK).ceil().max(1.0) as u64
    });
    let config = run_config(
        max_ticks,
        args.chatter,
        super::view::run_rate(args.rate, args.serve.is_some(), policyc_sim::TICK),
    );
    let progress = progress_bar();
    let mut live_line = |world: &policyc_sim::SimWorld, tick: u64| {
        if let Some(bar) = progress.as_ref().filter(|_| tick.is_multiple_of(10)) {
            let live = world.live_status();
            bar.set_message(format!(
                "t={:>6.1} s  battery {:>3.0}%  {}",
                live.sim_time,
                live.battery * 100.0,
                live.active_skill.unwrap_or("-")
            ));
            bar.tick();
        }
    };
    let mut watch = watch(args, &policy, model, Some(&lab))?;
    let mut observer = SimObserver::new(watch.stop_flag(), &mut live_line);
    let episode =
        run_episode_watched(&policy, model, lab, &scenario, args.seed, &config, watch.sink(), &mut observer);
    if let Some(bar) = &progress {
        bar.finish_and_clear();
    }
    let episode = match episode {
        Ok(Watched::Ended(episode)) => episode,
        Ok(Watched::Stopped { ticks, world, .. }) => {
            watch.finish(Finish::Stopped)?;
            print_stopped(ticks, Some(policyc_runtime::World::time(&*world)));
            return Ok(ExitCode::from(EXIT_STOPPED));
        }
        Err(EpisodeError::Scenario(err)) => {
            return Err(CliError(format!("scenario `{}`: {err}", args.scenario)))
        }
        Err(EpisodeError::Signatures { error, .. }) => {
            print_binding_error(&analysis, &error, format);
            return Ok(ExitCode::from(1));
        }
        Err(err) => {
            eprintln!("error: {err}");
            return Ok(ExitCode::from(1));
        }
    };
    watch.finish(Finish::Ended)?;
    let (summary, world) = (&episode.summary, &episode.world);
    print_summary(summary, Some(&episode.stats), episode.wall_seconds);
    if let Some(path) = &args.plot {
        let title =
            format!("{} — {} on {} ({})", compiled.task(), policy.target_name(), args.world, args.scenario);
        let svg = policyc_sim::plot::render_svg(world, &title)
            .map_err(|err| CliError(format!("cannot draw the plot: {err}")))?;
        write_atomically(path, svg.as_bytes())?;
    }
    Ok(exit_for(summary))
}

/// Print why the policy cannot be bound to the world: one diagnostic per mismatch. In JSON the
/// analysis' warnings (not printed yet) go into the same array, so stdout stays one document.
pub fn print_binding_error(
    analysis: &policyc_sema::Analysis,
    error: &policyc_runtime::BindingError,
    format: MessageFormat,
) {
    if format == MessageFormat::Json {
        print_diagnostics(analysis, &error.diagnostics(), format);
    } else {
        print_diagnostic_list(&analysis.sources, &error.diagnostics(), format);
    }
}

/// What the run records for `--trace`, `--view` and `--serve` (nothing, at no cost, without them).
fn watch(
    args: &RunArgs,
    policy: &Policy<'_>,
    model: &policyc_ir::model::Model,
    lab: Option<&policyc_sim::Lab>,
) -> Result<super::view::Watch, CliError> {
    super::view::Watch::start(args.trace.as_deref(), args.view.as_deref(), args.serve, policy, model, lab)
}

fn print_stopped(ticks: u64, time: Option<f64>) {
    let at = time.map(|t| format!(" (sim time {t:.1} s)")).unwrap_or_default();
    let _ = crate::io::write_output(
        None,
        &format!("stopped: Ctrl-C after {ticks} ticks{at}; the run has no outcome\n"),
    );
}

fn run_config(max_ticks: u64, chatter: ChatterArg, rate: Option<TickRate>) -> RunConfig {
    RunConfig { max_ticks, chatter: chatter.limit.0, rate, ..RunConfig::default() }
}

fn exit_for(summary: &RunSummary) -> ExitCode {
    if summary.is_success() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_RUN_FAILED)
    }
}

/// The world named by `--world`: `lab` or a world file.
pub fn load_lab(world: &str) -> Result<std::sync::Arc<policyc_sim::Lab>, CliError> {
    if world == "lab" {
        return policyc_sim::Lab::default_lab().map_err(|err| CliError(format!("the embedded lab: {err}")));
    }
    let path = Path::new(world);
    if !path.exists() {
        return Err(CliError(format!(
            "no world `{world}`: use `lab` (the default), `symbolic`, or the path of a world TOML file"
        )));
    }
    let text = read_source(path)?;
    policyc_sim::Lab::from_toml(&text, &path.display().to_string()).map_err(|err| CliError(err.to_string()))
}

/// The scenario named by `--scenario`: a built-in name or a scenario file.
pub fn load_scenario(scenario: &str) -> Result<policyc_sim::Scenario, CliError> {
    if let Some(named) = policyc_sim::Scenario::named(scenario) {
        return Ok(named);
    }
    let path = Path::new(scenario);
    if !path.exists() {
        return Err(CliError(format!(
            "no scenario `{scenario}`: use one of {} or the path of a scenario TOML file",
            policyc_sim::NAMED_SCENARIOS.join(", ")
        )));
    }
    let text = read_source(path)?;
    policyc_sim::Scenario::from_toml(&text, &path.display().to_string())
        .map_err(|err| CliError(err.to_string()))
}

/// A live status line on stderr, only when it is a terminal.
fn progress_bar() -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_style(indicatif::ProgressStyle::with_template("{spinner} {msg}").ok()?);
    Some(bar)
}

fn print_summary(summary: &RunSummary, stats: Option<&policyc_sim::RunStats>, wall_seconds: f64) {
    let mut out = String::new();
    // One outcome vocabulary: `success` is reported only when the goal holds at the end.
    out += &format!("outcome: {} — {}\n", summary.outcome, summary.reason);
    if !summary.is_success() && summary.goal_holds {
        out += "goal: holds at the end\n";
    }
    match stats {
        Some(stats) => {
            out += &format!("sim time: {:.1} s in {} ticks\n", stats.sim_time, summary.ticks);
            out +=
                &format!("distance driven: {:.1} m, recharges: {}\n", stats.distance_driven, stats.recharges);
            out += &format!(
                "battery: {:.0}% at the end, {:.0}% lowest\n",
                stats.battery_final * 100.0,
                stats.battery_min * 100.0
            );
            if wall_seconds > 0.0 {
                out += &format!("real-time factor: {:.0}×\n", stats.sim_time / wall_seconds);
            }
        }
        None => out += &format!("ticks: {}\n", summary.ticks),
    }
    if let Some(real_time) = &summary.real_time {
        out += &format!("real time: {real_time}\n");
    }
    out += &format!(
        "skills: {} started, {} failed, {} preempted, {} recoveries\n",
        summary.skill_starts, summary.skill_failures, summary.preemptions, summary.recoveries
    );
    // Actions the policy could run but never started are not worth a line each.
    for (action, counts) in summary.skills.iter().filter(|(_, counts)| counts.starts > 0) {
        out += &format!(
            "  {action}: {} started, {} succeeded, {} failed, {} cancelled\n",
            counts.starts, counts.successes, counts.failures, counts.cancels
        );
    }
    let failures = policyc_runtime::failure_lines(&summary.failures);
    if !failures.is_empty() {
        out += "failure reasons:\n";
        for line in failures {
            out += &format!("  {line}\n");
        }
    }
    // A closed stdout is not worth an error at the end of a run.
    let _ = crate::io::write_output(None, &out);
}
