//! `policyc diff OLD NEW [--target T] [--format table|json]`: exact graph edit distance between
//! two compiled policies, unlabeled (NetworkX's default, as in the paper) and labeled, with the
//! edit script that turns OLD into NEW.

use super::{analyze_for_task, expect_bt, options, Format};
use crate::io::{write_output, CliError};
use crate::render::MessageFormat;
use crate::Allow;
use policyc_ir::ged::GedBounds;
use policyc_ir::metrics::diff;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct DiffArgs {
    /// The policy before the change (.pol).
    old: PathBuf,
    /// The policy after the change (.pol).
    new: PathBuf,
    #[arg(long, value_enum, default_value = "fsm")]
    target: super::compile::Target,
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
    /// Search budget (node expansions) before giving up on a proof and printing both bounds.
    #[arg(long, default_value_t = 2_000_000)]
    budget: u64,
    /// The task to compare when the files have several (the same name in both).
    #[arg(long)]
    task: Option<String>,
    /// Turn these errors into warnings.
    #[arg(long, value_enum)]
    allow: Vec<Allow>,
}

pub fn run(args: &DiffArgs, message_format: MessageFormat) -> Result<ExitCode, CliError> {
    let (old, old_task) =
        match analyze_for_task(&args.old, args.task.as_deref(), options(&args.allow), message_format)? {
            Ok(found) => found,
            Err(code) => return Ok(code),
        };
    let (new, new_task) =
        match analyze_for_task(&args.new, args.task.as_deref(), options(&args.allow), message_format)? {
            Ok(found) => found,
            Err(code) => return Ok(code),
        };
    let report = diff(
        (expect_bt(&old, old_task)?, &old.model),
        (expect_bt(&new, new_task)?, &new.model),
        args.target.to_ir(),
        args.budget,
    );
    let text = match args.format {
        Format::Json => {
            serde_json::to_string(&report).map_err(|err| CliError(format!("cannot encode JSON: {err}")))?
                + "\n"
        }
        Format::Table => {
            let mut out =
                format!("{} → {} ({})\n", args.old.display(), args.new.display(), args.target.name());
            out += &format!("unlabeled GED: {}\n", bounds(&report.unlabeled));
            out += &format!("labeled GED:   {}\n", bounds(&report.labeled));
            if report.edit_script.is_empty() {
                out += "no changes\n";
            } else {
                out += "edit script (labeled):\n";
                for step in &report.edit_script {
                    out += &format!("  {step}\n");
                }
            }
            out
        }
    };
    write_output(None, &text)?;
    Ok(ExitCode::SUCCESS)
}

fn bounds(b: &GedBounds) -> String {
    if b.exact {
        format!("{} (exact)", b.ged)
    } else {
        format!("between {} and {} (not proved within the budget; raise --budget)", b.lower, b.upper)
    }
}
