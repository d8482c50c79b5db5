//! One module per `policyc` sub-command, plus the front-end plumbing they share.

pub mod batch;
pub mod check;
pub mod compile;
pub mod diff;
pub mod fmt;
pub mod metrics;
pub mod report;
pub mod run;
pub mod scenarios;
pub mod verify;
pub mod view;

use crate::io::{read_source, CliError};
use crate::render::{self, MessageFormat};
use crate::Allow;
use policyc_ir::{Compiled, Lowered, Target};
use policyc_sema::{Analysis, Options};
use std::path::Path;

/// Output format of the reporting commands (`metrics`, `diff`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Table,
    Json,
}

/// Options of the checks from `--allow` flags.
pub fn options(allow: &[Allow]) -> Options {
    Options { allow_chattering: allow.contains(&Allow::Chattering) }
}

/// Read and analyze one file with the embedded standard library.
pub fn analyze_file(path: &Path, options: Options) -> Result<Analysis, CliError> {
    let text = read_source(path)?;
    Ok(policyc_sema::analyze(&path.display().to_string(), &text, &policyc_sema::Stdlib, options))
}

/// Print an analysis' diagnostics to stderr (human, short) or stdout (json).
pub fn print_diagnostics(analysis: &Analysis, extra: &[policyc_syntax::Diagnostic], format: MessageFormat) {
    let mut all: Vec<policyc_syntax::Diagnostic> = analysis.diagnostics.clone();
    all.extend(extra.iter().cloned());
    print_diagnostic_list(&analysis.sources, &all, format);
}

pub fn print_diagnostic_list(
    sources: &policyc_syntax::SourceMap,
    diagnostics: &[policyc_syntax::Diagnostic],
    format: MessageFormat,
) {
    if diagnostics.is_empty() && format != MessageFormat::Json {
        return;
    }
    let color = render::use_color();
    let result = if format == MessageFormat::Json {
        render::write_diagnostics(&mut std::io::stdout().lock(), sources, diagnostics, format, false)
    } else {
        render::write_diagnostics(&mut std::io::stderr().lock(), sources, diagnostics, format, color)
    };
    // Nothing sensible can be done if the terminal itself is gone.
    let _ = result;
}

/// Analyze `path` and pick the task a command works on; on errors print them and return the exit code.
pub fn analyze_for_task(
    path: &Path,
    task: Option<&str>,
    options: Options,
    format: MessageFormat,
) -> Result<Result<(Analysis, usize), std::process::ExitCode>, CliError> {
    let analysis = analyze_file(path, options)?;
    if analysis.has_errors() {
        print_diagnostics(&analysis, &[], format);
        return Ok(Err(std::process::ExitCode::from(1)));
    }
    match policyc_sema::select_task(&analysis, task) {
        Ok(index) => {
            // Warnings are still worth seeing when a command goes on.
            if format != MessageFormat::Json {
                print_diagnostics(&analysis, &[], format);
            }
            Ok(Ok((analysis, index)))
        }
        Err(diagnostic) => {
            print_diagnostics(&analysis, &[diagnostic], format);
            Ok(Err(std::process::ExitCode::from(1)))
        }
    }
}

/// Task `task` ready to lower, which it is when the analysis has no errors.
pub fn expect_compiled(analysis: &Analysis, task: usize) -> Result<Compiled<'_>, CliError> {
    analysis
        .compiled(task)
        .ok_or_else(|| CliError("internal error: a task without errors has no BT".to_string()))
}

/// `--target bt|fsm|seq-fsm|hfsm`, parsed straight into the compiler's one [`Target`] (with
/// each target's description in `--help`).
#[derive(Clone, Copy, Debug)]
pub struct TargetParser;

impl clap::builder::TypedValueParser for TargetParser {
    type Value = Target;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<Target, clap::Error> {
        let names = clap::builder::PossibleValuesParser::new(Target::ALL.map(Target::name));
        let name = names.parse_ref(cmd, arg, value)?;
        Target::maybe_from_name(&name).ok_or_else(|| clap::Error::new(clap::error::ErrorKind::InvalidValue))
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = clap::builder::PossibleValue> + '_>> {
        Some(Box::new(
            Target::ALL
                .into_iter()
                .map(|t| clap::builder::PossibleValue::new(t.name()).help(t.description())),
        ))
    }
}

/// Render task `task` of `analysis` for `target` as `emit`.
pub fn emit(
    analysis: &Analysis,
    task: usize,
    target: Target,
    emit: compile::Emit,
) -> Result<String, CliError> {
    use compile::Emit;
    use policyc_ir::emit::{bt as bt_emit, btcpp_nodes, fsm as fsm_emit, py_trees as py_trees_emit};
    let compiled = expect_compiled(analysis, task)?;
    let model = compiled.model;
    let json = |value: serde_json::Value| {
        serde_json::to_string_pretty(&value).map(|text| text + "\n").map_err(|err| CliError(err.to_string()))
    };
    let unsupported =
        |what: &str| Err(CliError(format!("`--emit {what}` is not available for `--target {target}`")));
    match compiled.lower(target) {
        Lowered::Bt(bt) => match emit {
            Emit::Text => Ok(bt_emit::text(model, bt)),
            Emit::Dot => Ok(bt_emit::dot(model, bt)),
            Emit::Json => Ok(bt_emit::json(model, bt)),
            Emit::Btcpp => {
                // BehaviorTree.CPP files hold every tree; the selected task is the one to execute.
                let bts: Vec<&policyc_ir::bt::Bt> = analysis.bts.iter().flatten().collect();
                Ok(bt_emit::btcpp(model, &bts, &bt.task))
            }
            Emit::BtcppNodes => {
                // The nodes of the same trees, registered under the XML's IDs.
                let bts: Vec<&policyc_ir::bt::Bt> = analysis.bts.iter().flatten().collect();
                let namespace = btcpp_nodes::default_namespace(&bt.task);
                Ok(btcpp_nodes::btcpp_nodes(model, &bts, &bt.task, &namespace))
            }
            Emit::Scxml => unsupported("scxml"),
            Emit::PyTrees => Ok(py_trees_emit::module(model, bt)),
        },
        Lowered::Fsm(fsm) => match emit {
            Emit::Text => Ok(fsm_emit::fsm_text(&fsm, model)),
            Emit::Dot => Ok(fsm_emit::fsm_dot(&fsm, model)),
            Emit::Json => json(fsm_emit::fsm_json(&fsm, model)),
            Emit::Scxml => Ok(fsm_emit::fsm_scxml(&fsm, model)),
            Emit::Btcpp => unsupported("btcpp"),
            Emit::PyTrees => unsupported("py-trees"),
            Emit::BtcppNodes => unsupported("btcpp-nodes"),
        },
        Lowered::Hfsm(hfsm) => match emit {
            Emit::Text => Ok(fsm_emit::hfsm_text(&hfsm, model)),
            Emit::Dot => Ok(fsm_emit::hfsm_dot(&hfsm, model)),
            Emit::Json => json(fsm_emit::hfsm_json(&hfsm, model)),
            Emit::Scxml => Ok(fsm_emit::hfsm_scxml(&hfsm, model)),
            Emit::Btcpp => unsupported("btcpp"),
            Emit::PyTrees => unsupported("py-trees"),
            Emit::BtcppNodes => unsupported("btcpp-nodes"),
        },
    }
}
