//! `cargo run -p policyc-example-custom-robot -- [bt|fsm|seq-fsm|hfsm] [--rate HZ]
//! [--low-battery] [--misaligned N]`: run the warehouse robot and print what it did. Without
//! `--rate` it runs as fast as it can; `--rate 10` runs it at its own controller's rate, in
//! real time.

use std::process::ExitCode;

use policyc_example_custom_robot::{compile, run, Setup, POLICY};
use policyc_ir::Target;
use policyc_runtime::{MemoryTrace, RunConfig, TickRate};

fn main() -> ExitCode {
    match try_main() {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

fn try_main() -> Result<ExitCode, String> {
    let mut target = Target::Bt;
    let mut config = RunConfig::default();
    let mut setup = Setup::default();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--rate" => {
                let value = args.next().ok_or("`--rate` needs a number of ticks per second")?;
                config.rate = Some(TickRate::parse(&value)?);
            }
            "--low-battery" => setup.battery = 0.32,
            "--misaligned" => {
                let value = args.next().ok_or("`--misaligned` needs a number of lifts")?;
                setup.misaligned_lifts =
                    value.parse().map_err(|_| format!("`{value}` is not a number of lifts"))?;
            }
            other if !other.starts_with('-') => {
                target = Target::maybe_from_name(other)
                    .ok_or_else(|| format!("no target `{other}`: use bt, fsm, seq-fsm or hfsm"))?;
            }
            other => return Err(format!("unknown option `{other}`")),
        }
    }
    let compiled = compile("warehouse.pol", POLICY)?;
    let mut trace = MemoryTrace::default();
    let (summary, world) = run(&compiled, target, &setup, &config, &mut trace).map_err(|e| e.to_string())?;
    for (tick, event, action) in trace.skill_events() {
        println!("{tick:>5}  {event:<16} {action}");
    }
    println!("outcome: {} — {}", summary.outcome, summary.reason);
    println!(
        "ticks: {} ({:.1} s of the robot's time), battery {:.0}%",
        summary.ticks,
        summary.time,
        world.battery * 100.0
    );
    if let Some(real_time) = summary.real_time {
        println!("real time: {real_time}");
    }
    Ok(if summary.is_success() { ExitCode::SUCCESS } else { ExitCode::from(3) })
}
