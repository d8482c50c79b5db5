//! `policyc report FILE.jsonl... [--format table|json|csv] [-o report.svg|report.html]
//! [--require-success RATE]`: merge the records of batch runs or their shards (any order,
//! duplicates counted once) and print the target × scenario table `policyc batch` prints,
//! or draw the comparison.
//!
//! Missing episodes (a shard that did not run) are a warning naming them; two different
//! records of the same episode are an error, since the merged numbers could not be trusted.

use crate::evaluation::{
    chart, merge_records, parse_required_success, ranges, render, Evaluation, RequiredSuccess,
};
use crate::io::{read_source, write_atomically, write_output, CliError};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit code of a batch or report whose success rate is below `--require-success`.
const EXIT_BELOW_REQUIRED: u8 = 3;

/// How `policyc report` prints the merged table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ReportFormat {
    Table,
    Json,
    Csv,
}

#[derive(clap::Args)]
pub struct ReportArgs {
    /// Record files written by `policyc batch --out` (whole batches or shards, any order).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    #[arg(long, value_enum, default_value = "table")]
    format: ReportFormat,
    /// Draw the comparison here: an `.svg` chart, or an `.html` page with the chart and table.
    #[arg(short = 'o', long = "out")]
    out: Option<PathBuf>,
    /// Exit 3 when a cell's success rate is below RATE (as `policyc batch --require-success`).
    #[arg(long, value_parser = parse_required_success)]
    require_success: Option<RequiredSuccess>,
}

pub fn run(args: &ReportArgs) -> Result<ExitCode, CliError> {
    let mut files = Vec::with_capacity(args.files.len());
    for path in &args.files {
        files.push((path.display().to_string(), read_source(path)?));
    }
    let merged = match merge_records(&files) {
        Ok(merged) => merged,
        Err(message) => {
            eprintln!("error: {message}");
            return Ok(ExitCode::from(1));
        }
    };
    if !merged.conflicts.is_empty() {
        for (episode, first, second) in &merged.conflicts {
            eprintln!("error: episode {episode} has two different records: {first} and {second}");
        }
        eprintln!("error: these files mix different batches; merge the shards of one batch");
        return Ok(ExitCode::from(1));
    }
    if merged.records.is_empty() {
        return Err(CliError("no episode records in the given files".to_string()));
    }
    if !merged.missing.is_empty() {
        let total = merged.records[0].batch_episodes;
        eprintln!(
            "warning: {} of {total} episodes are missing (a shard did not run or was not given): {}",
            merged.missing.len(),
            ranges(&merged.missing)
        );
    }
    let evaluation = Evaluation::of(&merged.records);
    if let Some(path) = &args.out {
        let title = format!("policyc report: {} episodes", evaluation.episodes);
        let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let document = match extension {
            "svg" => chart::svg(&evaluation, &title),
            "html" | "htm" => chart::html(&evaluation, &title),
            _ => {
                return Err(CliError(format!(
                    "`{}`: the chart is written as .svg or .html; name the file accordingly",
                    path.display()
                )))
            }
        }
        .map_err(CliError)?;
        write_atomically(path, document.as_bytes())?;
    }
    let text = match args.format {
        ReportFormat::Table => render::table(&evaluation),
        ReportFormat::Json => render::json(&evaluation).map_err(|err| CliError(err.to_string()))?,
        ReportFormat::Csv => render::csv(&evaluation),
    };
    write_output(None, &text)?;
    Ok(check_required_success(args.require_success.as_ref(), &evaluation))
}

/// Exit 3, naming the cells, when a required success rate is not met; 0 otherwise.
pub fn check_required_success(required: Option<&RequiredSuccess>, evaluation: &Evaluation) -> ExitCode {
    let Some(required) = required else { return ExitCode::SUCCESS };
    let below = required.cells_below(evaluation);
    if below.is_empty() {
        return ExitCode::SUCCESS;
    }
    for line in &below {
        eprintln!("error: {line}");
    }
    ExitCode::from(EXIT_BELOW_REQUIRED)
}
