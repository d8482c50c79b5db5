//! Name resolution and type checking: AST → [`Model`], with every front-end check of SPEC §2.

use policyc_ir::model::{ConditionId, EntityId, Model, SkillId, TypeId};
use policyc_syntax::{ast, Diagnostic, FileId, SourceMap, Span};

use crate::ModuleLoader;

/// A named thing a source position can refer to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Symbol {
    Type(TypeId),
    Entity(EntityId),
    Condition(ConditionId),
    Skill(SkillId),
    /// Parameter `index` of a skill.
    SkillParam(SkillId, usize),
    /// Parameter `index` of a condition.
    ConditionParam(ConditionId, usize),
    /// The `for` variable of goal `goal` (AST index) in task `task` (model index).
    ForVar {
        task: usize,
        goal: usize,
    },
    Task(usize),
    /// A module named by `use`.
    Module(FileId),
}

/// Where every symbol is defined and referenced (the language server's index).
#[derive(Clone, Debug, Default)]
pub struct SymbolIndex {
    /// Definition site of each symbol (the name's span).
    pub definitions: Vec<(Symbol, Span)>,
    /// Every use of a symbol, by span.
    pub references: Vec<(Symbol, Span)>,
}

pub struct Resolved {
    pub model: Model,
    pub symbols: SymbolIndex,
    pub diagnostics: Vec<Diagnostic>,
}

/// Resolve `asts[0]` and, transitively, the modules it `use`s (parsed and appended to `asts`).
pub fn resolve(
    _sources: &mut SourceMap,
    _asts: &mut Vec<(FileId, ast::File)>,
    _loader: &dyn ModuleLoader,
) -> Resolved {
    Resolved { model: Model::default(), symbols: SymbolIndex::default(), diagnostics: Vec::new() }
}
