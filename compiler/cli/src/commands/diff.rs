//! `policyc diff OLD NEW [--target T] [--format table|json]`: exact graph edit distance between
//! two compiled policies, unlabeled (NetworkX's default, as in the paper) and labeled, with the
//! edit script that turns OLD into NEW (one per distance when their mappings differ), written
//! with OLD's node names and the renaming that takes them to NEW's.

use super::{analyze_for_task, expect_compiled, options, Format};
use crate::io::{write_output, CliError};
use crate::render::MessageFormat;
use crate::Allow;
use policyc_ir::analysis::diff::{diff, Distance, GedKind, Script};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct DiffArgs {
    /// The policy before the change (.pol).
    old: PathBuf,
    /// The policy after the change (.pol).
    new: PathBuf,
    #[arg(long, default_value = "fsm", value_parser = super::TargetParser)]
    target: policyc_ir::Target,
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
    let report =
        diff(expect_compiled(&old, old_task)?, expect_compiled(&new, new_task)?, args.target, args.budget);
    let text = match args.format {
        Format::Json => {
            serde_json::to_string(&report).map_err(|err| CliError(format!("cannot encode JSON: {err}")))?
                + "\n"
        }
        Format::Table => {
            let mut out =
                format!("{} → {} ({})\n", args.old.display(), args.new.display(), args.target.name());
            out += &format!("unlabeled GED: {}\n", distance(&report.unlabeled));
            out += &format!("labeled GED:   {}\n", distance(&report.labeled));
            if report.scripts.iter().all(|s| s.edits.is_empty() && s.renamed.is_empty()) {
                out += "no changes\n";
            } else {
                out += "edits name nodes as the old policy does; an added node has its new name, primed (') \
                        where the old policy has a node of that name\n";
                for script in &report.scripts {
                    out += &script_text(script);
                }
            }
            out
        }
    };
    write_output(None, &text)?;
    Ok(ExitCode::SUCCESS)
}

fn distance(d: &Distance) -> String {
    match &d.unproved {
        None => format!("{} (exact)", d.bounds.ged),
        Some(why) => format!("between {} and {} ({})", d.bounds.lower, d.bounds.upper, why.describe()),
    }
}

fn kind(k: GedKind) -> &'static str {
    match k {
        GedKind::Unlabeled => "unlabeled",
        GedKind::Labeled => "labeled",
    }
}

/// `edit script of the unlabeled GED (its mapping; 5 edits, labels not compared):`, the
/// renamed nodes, the edits.
fn script_text(script: &Script) -> String {
    let count = script.edits.len();
    let edits = if count == 1 { "1 edit".to_string() } else { format!("{count} edits") };
    let mut out = match script.distances.as_slice() {
        [only] if *only == script.follows => {
            let labels = if *only == GedKind::Unlabeled { ", labels not compared" } else { "" };
            format!("edit script of the {} GED (its mapping; {edits}{labels}):\n", kind(*only))
        }
        _ => format!(
            "edit script of both GEDs (the {} GED's mapping, which also realizes the other; {edits}):\n",
            kind(script.follows)
        ),
    };
    if !script.renamed.is_empty() {
        out += "  renamed (old ↦ new):\n";
        for renamed in &script.renamed {
            out += &format!("    {} ↦ {}\n", renamed.old, renamed.new);
        }
    }
    for edit in &script.edits {
        out += &format!("  {edit}\n");
    }
    out
}
