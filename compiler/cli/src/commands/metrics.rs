//! `policyc metrics FILE [--target T] [--format table|json]`: the paper's metrics of every target.

use super::{analyze_for_task, expect_compiled, options, Format};
use crate::io::{write_output, CliError};
use crate::render::MessageFormat;
use crate::Allow;
use policyc_ir::analysis::metrics::Metrics;
use policyc_ir::Target;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct MetricsArgs {
    /// The policy file (.pol).
    file: PathBuf,
    /// Only this target (default: all four, plus the effort).
    #[arg(long, value_parser = super::TargetParser)]
    target: Option<Target>,
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
    /// The task to measure when the file has several.
    #[arg(long)]
    task: Option<String>,
    /// Turn these errors into warnings.
    #[arg(long, value_enum)]
    allow: Vec<Allow>,
}

pub fn run(args: &MetricsArgs, message_format: MessageFormat) -> Result<ExitCode, CliError> {
    let (analysis, task) =
        match analyze_for_task(&args.file, args.task.as_deref(), options(&args.allow), message_format)? {
            Ok(found) => found,
            Err(code) => return Ok(code),
        };
    let compiled = expect_compiled(&analysis, task)?;
    let bt = compiled.bt;
    let all = compiled.metrics();
    let targets: Vec<Target> = match args.target {
        Some(target) => vec![target],
        None => Target::ALL.to_vec(),
    };
    let text = match args.format {
        // Serialized from the structs (not a JSON map) so keys keep the documented order.
        Format::Json => match args.target {
            None => serde_json::to_string(&all).map_err(json_error)? + "\n",
            Some(target) => {
                let one = std::collections::BTreeMap::from([(target.name(), all.of(target))]);
                serde_json::to_string(&one).map_err(json_error)? + "\n"
            }
        },
        Format::Table => {
            let mut out = format!("task {}\n", bt.task);
            out += &table(targets.iter().map(|&t| (t.name(), all.of(t))));
            if args.target.is_none() {
                let proof = if all.effort_exact { "" } else { " (upper bound, not proved)" };
                out += &format!("effort (GED seq-fsm → fsm): {}{proof}\n", all.effort);
            }
            out
        }
    };
    write_output(None, &text)?;
    Ok(ExitCode::SUCCESS)
}

fn json_error(err: serde_json::Error) -> CliError {
    CliError(format!("cannot encode JSON: {err}"))
}

/// An aligned table of metrics, one row per target.
pub fn table<'a>(rows: impl Iterator<Item = (&'a str, Metrics)>) -> String {
    let mut out = format!(
        "{:<8} {:>6} {:>6} {:>4} {:>10} {:>7}\n",
        "target", "nodes", "edges", "CC", "graphical", "active"
    );
    for (name, m) in rows {
        out += &format!(
            "{:<8} {:>6} {:>6} {:>4} {:>10} {:>7}\n",
            name, m.nodes, m.edges, m.cyclomatic_complexity, m.graphical_elements, m.active_elements
        );
    }
    out
}
