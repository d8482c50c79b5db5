//! `policyc compile FILE --target T [--emit E] [-o OUT]`: the policy as a BT, FSM, seq-FSM or HFSM.
//! On any error nothing is written.

use super::{analyze_for_task, options};
use crate::io::{write_output, CliError};
use crate::render::MessageFormat;
use crate::Allow;
use policyc_ir::Target;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// Readable text: the tree (BT) or the transition table (FSMs).
    Text,
    /// Graphviz.
    Dot,
    /// JSON with a documented schema.
    Json,
    /// BehaviorTree.CPP v4 XML (BT target only).
    Btcpp,
    /// A C++ header of BehaviorTree.CPP node skeletons for that XML, to fill in (BT target only).
    BtcppNodes,
    /// W3C SCXML (FSM targets only).
    Scxml,
    /// A Python module for py_trees 2.x with `create_tree(skills, conditions)` (BT target only).
    PyTrees,
}

#[derive(clap::Args)]
pub struct CompileArgs {
    /// The policy file (.pol).
    file: PathBuf,
    #[arg(long, value_parser = super::TargetParser)]
    target: Target,
    #[arg(long, value_enum, default_value = "text")]
    emit: Emit,
    /// Write here instead of stdout (only when compilation succeeds).
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
    /// The task to compile when the file has several.
    #[arg(long)]
    task: Option<String>,
    /// Turn these errors into warnings.
    #[arg(long, value_enum)]
    allow: Vec<Allow>,
}

pub fn run(args: &CompileArgs, format: MessageFormat) -> Result<ExitCode, CliError> {
    let (analysis, task) =
        match analyze_for_task(&args.file, args.task.as_deref(), options(&args.allow), format)? {
            Ok(found) => found,
            Err(code) => return Ok(code),
        };
    let text = crate::commands::emit(&analysis, task, args.target, args.emit)?;
    write_output(args.output.as_deref(), &text)?;
    Ok(ExitCode::SUCCESS)
}
