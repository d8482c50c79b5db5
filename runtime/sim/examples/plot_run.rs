//! Run a policy in the simulated lab and write the top-down SVG of the run, without the CLI:
//!
//! `cargo run -p policyc-sim --example plot_run -- examples/five_cubes_recharge.pol fsm battery-drain run.svg [seed]`

use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};
use policyc_runtime::{run, NoTrace, Policy, RunConfig};
use policyc_sim::{load_lab, load_scenario, plot, SimWorld};
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [file, target, scenario, out, rest @ ..] = args.as_slice() else {
        eprintln!("usage: plot_run FILE.pol bt|fsm|seq-fsm|hfsm SCENARIO OUT.svg [SEED]");
        return ExitCode::from(2);
    };
    let seed = rest.first().and_then(|s| s.parse().ok()).unwrap_or(0);
    let text = match std::fs::read_to_string(file) {
        Ok(text) => text,
        Err(e) => {
            eprintln!("{file}: {e}");
            return ExitCode::from(2);
        }
    };
    let analysis =
        policyc_sema::analyze(file, &text, &policyc_sema::Stdlib, policyc_sema::Options::default());
    let Some(Some(bt)) = analysis.bts.first() else {
        eprintln!("{file}: does not compile: {:?}", analysis.diagnostics);
        return ExitCode::from(1);
    };
    let model = &analysis.model;
    let (fsm, seq, hfsm) = (lower_fsm(bt, model), lower_seq_fsm(bt, model), lower_hfsm(bt, model));
    let policy = match target.as_str() {
        "bt" => Policy::Bt(bt),
        "fsm" => Policy::Fsm(&fsm),
        "seq-fsm" => Policy::Fsm(&seq),
        "hfsm" => Policy::Hfsm(&hfsm),
        other => {
            eprintln!("unknown target `{other}`");
            return ExitCode::from(2);
        }
    };
    let world = load_lab("lab").and_then(|lab| load_scenario(scenario).map(|s| (lab, s)));
    let mut world = match world.and_then(|(lab, s)| SimWorld::new(lab, &s, seed)) {
        Ok(world) => world,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = world.bind(model) {
        eprintln!("{e}");
        return ExitCode::from(1);
    }
    let summary = match run(
        &policy,
        model,
        &mut world,
        &RunConfig { max_ticks: 50_000, ..RunConfig::default() },
        &mut NoTrace,
    ) {
        Ok(summary) => summary,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(1);
        }
    };
    let stats = world.stats();
    println!(
        "{:?}: {} — {:.1} s, {} ticks, {:.1} m driven, {} recharges, battery {:.0} %",
        summary.outcome,
        summary.reason,
        stats.sim_time,
        stats.ticks,
        stats.distance_driven,
        stats.recharges,
        stats.battery_final * 100.0
    );
    let title = format!("{file} --target {target} --scenario {scenario}");
    match plot::render_svg(&world, &title).map(|svg| std::fs::write(out, svg)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("{out}: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(2)
        }
    }
}
