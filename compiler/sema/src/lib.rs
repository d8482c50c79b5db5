//! Semantic analysis: resolves the AST into the typed [`Model`], backchains every task into a
//! [`Bt`], and runs the checks of SPEC §2 (types, arity, binding, achievers, cycles, chattering).
//!
//! No I/O: modules named by `use` come in through [`ModuleLoader`]; the embedded standard
//! library is [`Stdlib`].

pub mod chatter;
pub mod falsify;
pub mod plan;
pub mod resolve;

use policyc_ir::{bt::Bt, model::Model};
use policyc_syntax::{ast, diagnostic::sort_diagnostics, Diagnostic, FileId, SourceMap};

pub use resolve::{Symbol, SymbolIndex};

/// The text of `stdlib/moma.pol`, embedded so `use moma` works with no files installed.
pub const MOMA_SOURCE: &str = include_str!("../../../stdlib/moma.pol");
/// Display name of the embedded stdlib in diagnostics and the editor.
pub const MOMA_NAME: &str = "<stdlib>/moma.pol";

/// Where `use NAME` finds its source text. The CLI and LSP supply this; the compiler reads no files.
pub trait ModuleLoader {
    /// `(display name, text)` of module `name`, or `None` if there is no such module.
    fn maybe_load(&self, name: &str) -> Option<(String, String)>;
}

/// The embedded standard library: `use moma`.
pub struct Stdlib;

impl ModuleLoader for Stdlib {
    fn maybe_load(&self, name: &str) -> Option<(String, String)> {
        (name == "moma").then(|| (MOMA_NAME.to_string(), MOMA_SOURCE.to_string()))
    }
}

/// Options that change what the checks report.
#[derive(Clone, Copy, Debug, Default)]
pub struct Options {
    /// `--allow chattering`: chattering errors become warnings and the author's order is kept.
    pub allow_chattering: bool,
}

/// Everything the front end learned about one file.
#[derive(Debug)]
pub struct Analysis {
    pub sources: SourceMap,
    /// The file that was checked (modules it uses are other files in `sources`).
    pub file: FileId,
    /// Syntax trees by file: the checked file first, then used modules.
    pub asts: Vec<(FileId, ast::File)>,
    pub model: Model,
    /// Definitions and references of every name, for the language server.
    pub symbols: SymbolIndex,
    /// One BT per task that planned without errors, in task order (`None` where planning failed).
    pub bts: Vec<Option<Bt>>,
    /// All diagnostics of all stages, sorted by position.
    pub diagnostics: Vec<Diagnostic>,
}

impl Analysis {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }

    /// Task `task` (an index into `model.tasks`) ready to be lowered to any target, when it
    /// planned without errors: the entry every command and the runtime lower from
    /// ([`policyc_ir::Compiled::lower`]).
    pub fn compiled(&self, task: usize) -> Option<policyc_ir::Compiled<'_>> {
        let bt = self.bts.get(task)?.as_ref()?;
        Some(policyc_ir::Compiled::new(&self.model, bt))
    }
}

/// Parse, resolve, type-check and plan `text`. Never fails: problems are diagnostics.
pub fn analyze(name: &str, text: &str, loader: &dyn ModuleLoader, options: Options) -> Analysis {
    let mut sources = SourceMap::new();
    let file = sources.add(name, text);
    let (ast, mut diagnostics) = policyc_syntax::parser::parse(file, text);
    let mut asts = vec![(file, ast)];

    let resolved = resolve::resolve(&mut sources, &mut asts, loader);
    diagnostics.extend(resolved.diagnostics);

    // Planning a model with resolution errors would only add confusing follow-up errors.
    let front_end_ok = !diagnostics.iter().any(Diagnostic::is_error);
    let mut bts = Vec::with_capacity(resolved.model.tasks.len());
    for task in &resolved.model.tasks {
        if front_end_ok {
            let planned = plan::plan_with_sources(&resolved.model, task, options, Some(&sources));
            diagnostics.extend(planned.diagnostics);
            bts.push(planned.bt);
        } else {
            bts.push(None);
        }
    }

    diagnostics.extend(unused_skills(&resolved.model, file, &bts));

    sort_diagnostics(&mut diagnostics);
    diagnostics.dedup();
    Analysis { sources, file, asts, model: resolved.model, symbols: resolved.symbols, bts, diagnostics }
}

/// A warning for every skill of the checked file (not of a used module) that no task's BT
/// contains. Only when the file has tasks and every one of them planned, so a skill is not
/// called unused just because planning stopped early.
fn unused_skills(model: &Model, file: FileId, bts: &[Option<Bt>]) -> Vec<Diagnostic> {
    if bts.is_empty() || bts.iter().any(Option::is_none) {
        return Vec::new();
    }
    let mut used = vec![false; model.skills.len()];
    for node in bts.iter().flatten().flat_map(|bt| &bt.nodes) {
        if let policyc_ir::bt::NodeKind::Action(action) = &node.kind {
            if let Some(flag) = used.get_mut(action.skill.index()) {
                *flag = true;
            }
        }
    }
    let unused = model.skills.iter().zip(&used).filter(|(skill, used)| !**used && skill.span.file == file);
    // Sized once: a large file may have thousands of these, and each is a big value.
    let mut diagnostics = Vec::with_capacity(unused.clone().count());
    diagnostics.extend(unused.map(|(skill, _)| {
        Diagnostic::new(
            policyc_syntax::Code::UnusedDeclaration,
            format!("skill `{}` is never used: no task needs what it achieves", skill.name),
            skill.span,
        )
        .with_help("remove it, or add a goal that needs one of its post-conditions")
    }));
    diagnostics
}

/// The task a command (`compile`, `run`, `metrics`, …) works on: the one named `requested`, or
/// the file's only task. A diagnostic when there is none, or several and none was named.
// The error is a whole diagnostic, built at most once per command: its size does not matter.
#[allow(clippy::result_large_err)]
pub fn select_task(analysis: &Analysis, requested: Option<&str>) -> Result<usize, Diagnostic> {
    let file_start = policyc_syntax::Span::new(analysis.file, 0, 0);
    let tasks = &analysis.model.tasks;
    match requested {
        Some(name) => tasks.iter().position(|t| t.name == name).ok_or_else(|| {
            let known: Vec<&str> = tasks.iter().map(|t| t.name.as_str()).collect();
            let help = if known.is_empty() {
                "this file declares no task".to_string()
            } else {
                format!("the file's tasks are: {}", known.join(", "))
            };
            Diagnostic::new(policyc_syntax::Code::MissingTask, format!("no task named `{name}`"), file_start)
                .with_help(help)
        }),
        None => match tasks.len() {
            0 => Err(Diagnostic::new(
                policyc_syntax::Code::MissingTask,
                "this file declares no task",
                file_start,
            )
            .with_help("add a task, e.g. `task Fetch { goal ObjectAt(cube, delivery) }`")),
            1 => Ok(0),
            _ => {
                let names: Vec<&str> = tasks.iter().map(|t| t.name.as_str()).collect();
                let mut diagnostic = Diagnostic::new(
                    policyc_syntax::Code::AmbiguousTask,
                    format!("this file declares {} tasks; say which one to use", tasks.len()),
                    tasks[1].span,
                )
                .with_help(format!("pass `--task NAME`, one of: {}", names.join(", ")));
                diagnostic = diagnostic.with_label(tasks[0].span, "first task");
                Err(diagnostic)
            }
        },
    }
}
