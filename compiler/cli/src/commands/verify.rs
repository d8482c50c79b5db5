//! `policyc verify FILE`: in every valuation of the task's ground conditions, the BT, the
//! fault-tolerant FSM's SELECTOR and the HFSM choose the same action (SPEC §4) — checked on the
//! runtime's executors that `run` and `batch` use (`policyc_runtime::verify`), each ticking the
//! structure the compiler lowered.

use super::{analyze_for_task, expect_compiled, options};
use crate::io::{write_output, CliError};
use crate::render::MessageFormat;
use crate::Allow;
use policyc_ir::analysis::verify::{VerifyOptions, VerifyReport};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct VerifyArgs {
    /// The policy file (.pol).
    file: PathBuf,
    /// The task to verify when the file has several.
    #[arg(long)]
    task: Option<String>,
    /// Seed of the sampled valuations (used above 2^20 valuations).
    #[arg(long)]
    seed: Option<u64>,
    /// Valuations to sample when exhaustive checking is too large (at least 1).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    samples: Option<u64>,
    /// Turn these errors into warnings.
    #[arg(long, value_enum)]
    allow: Vec<Allow>,
}

pub fn run(args: &VerifyArgs, message_format: MessageFormat) -> Result<ExitCode, CliError> {
    let (analysis, task) =
        match analyze_for_task(&args.file, args.task.as_deref(), options(&args.allow), message_format)? {
            Ok(found) => found,
            Err(code) => return Ok(code),
        };
    let compiled = expect_compiled(&analysis, task)?;
    let bt = compiled.bt;
    let mut options = VerifyOptions::default();
    if let Some(seed) = args.seed {
        options.seed = seed;
    }
    if let Some(samples) = args.samples {
        options.samples = samples;
    }
    let report: VerifyReport = match policyc_runtime::verify(compiled, options) {
        Ok(report) => report,
        // Every declared skill and condition is implemented by the check's own world; a binding
        // error would be a bug of the check, reported as such.
        Err(error) => return Err(CliError(format!("verify could not bind the executors: {error}"))),
    };
    // With `retry`, each ground action that can give up is one more bit of a valuation.
    let leaves = match report.give_ups {
        0 => format!("{} conditions", report.conditions),
        1 => format!("{} conditions and 1 skill that can give up", report.conditions),
        n => format!("{} conditions and {n} skills that can give up", report.conditions),
    };
    let how = if report.exhaustive {
        format!("all {} valuations of {leaves}", report.valuations)
    } else {
        format!(
            "{} sampled valuations of {leaves} (seed {})",
            report.valuations,
            report.seed.unwrap_or(options.seed)
        )
    };
    match &report.counterexample {
        None => {
            write_output(
                None,
                &format!("verified task {}: BT ≡ FSM ≡ HFSM on {how}, in the runtime's executors\n", bt.task),
            )?;
            Ok(ExitCode::SUCCESS)
        }
        Some(counterexample) => {
            write_output(
                None,
                &format!(
                    "counterexample in task {} after {how}:\n  {}\n",
                    bt.task,
                    counterexample.describe(bt, &analysis.model)
                ),
            )?;
            Ok(ExitCode::from(1))
        }
    }
}
