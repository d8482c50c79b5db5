//! Name resolution and type checking: AST → [`Model`], with every front-end check of SPEC §2.
//!
//! Resolution runs in passes, so the order of declarations never matters (a type may be
//! used before it is declared):
//! 1. [`modules`]: load every module named by `use` (once each, cycles cannot hang);
//! 2. [`declare`]: declare every name, resolve signatures (supertypes, entity and parameter
//!    types), detect duplicates and supertype cycles;
//! 3. [`bodies`]: check skill clauses and task goals, expand `for` goals;
//! 4. report declarations of the checked file that nothing uses.
//!
//! The [`Model`] only receives items that resolved completely, so later stages never see a
//! half-typed item. Items with errors stay in the resolver's own tables as far as they could
//! be read (a condition whose parameter type is unknown still has an arity), which is what
//! keeps one mistake from producing a cascade of follow-up errors.

mod bodies;
mod declare;
mod decorators;
mod modules;
mod names;
mod suggest;

use std::collections::BTreeMap;

use policyc_ir::model::{ConditionId, EntityId, Model, SkillId, TypeId};
use policyc_syntax::{ast, Diagnostic, FileId, SourceMap, Span};

use crate::ModuleLoader;
use names::NameTable;

/// A named thing a source position can refer to. Indices are `u32` (like spans), so a symbol
/// is 12 bytes: the index holds one per name of the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Symbol {
    Type(TypeId),
    Entity(EntityId),
    Condition(ConditionId),
    Skill(SkillId),
    /// Parameter `index` of a skill.
    SkillParam(SkillId, u32),
    /// Parameter `index` of a condition.
    ConditionParam(ConditionId, u32),
    /// The `for` variable of goal `goal` (AST index) in task `task` (model index).
    ForVar {
        task: u32,
        goal: u32,
    },
    /// Task `index` of the model.
    Task(u32),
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

impl SymbolIndex {
    /// The symbol whose definition or reference covers byte `offset` of `file` (the editor's
    /// cursor). A cursor just after a name still finds it, as editors expect.
    pub fn maybe_symbol_at(&self, file: FileId, offset: usize) -> Option<Symbol> {
        let offset = offset as u32;
        self.definitions
            .iter()
            .chain(&self.references)
            .find(|(_, span)| span.file == file && span.start <= offset && offset <= span.end)
            .map(|&(symbol, _)| symbol)
    }

    /// Where `symbol` is defined.
    pub fn maybe_definition(&self, symbol: Symbol) -> Option<Span> {
        self.definitions.iter().find(|(s, _)| *s == symbol).map(|&(_, span)| span)
    }

    /// Every place `symbol` is used, in source order of the resolver's passes.
    pub fn references_to(&self, symbol: Symbol) -> impl Iterator<Item = Span> + '_ {
        self.references.iter().filter(move |(s, _)| *s == symbol).map(|&(_, span)| span)
    }
}

pub struct Resolved {
    pub model: Model,
    pub symbols: SymbolIndex,
    pub diagnostics: Vec<Diagnostic>,
}

/// Resolve `asts[0]` and, transitively, the modules it `use`s (parsed and appended to `asts`).
pub fn resolve(
    sources: &mut SourceMap,
    asts: &mut Vec<(FileId, ast::File)>,
    loader: &dyn ModuleLoader,
) -> Resolved {
    let mut diagnostics = Vec::new();
    let mut symbols = SymbolIndex::default();
    let Some(&(root, _)) = asts.first() else {
        return Resolved { model: Model::default(), symbols, diagnostics };
    };
    let loaded = modules::load_used_modules(sources, asts, loader, &mut diagnostics, &mut symbols);

    let files = loaded.declaration_order.iter().map(|&index| (asts[index].0, &asts[index].1)).collect();
    let mut resolver = Resolver {
        root,
        sources,
        module_names: loaded.module_names,
        files,
        model: Model::default(),
        symbols,
        diagnostics,
        types: NameTable::default(),
        type_info: Vec::new(),
        entities: NameTable::default(),
        entity_used: Vec::new(),
        conditions: NameTable::default(),
        condition_info: Vec::new(),
        condition_param_types: Vec::new(),
        skills: NameTable::default(),
        skill_plans: Vec::new(),
        skills_in_model: 0,
        tasks: NameTable::default(),
        task_plans: Vec::new(),
        tasks_in_model: 0,
    };
    resolver.declare_all();
    resolver.check_bodies();
    resolver.report_unused();
    Resolved { model: resolver.model, symbols: resolver.symbols, diagnostics: resolver.diagnostics }
}

/// What the resolver knows about a type beyond its [`policyc_ir::model::TypeDef`].
struct TypeInfo<'a> {
    decl: &'a ast::TypeDecl,
    used: bool,
    /// Its declared supertype is unknown, or was cut to break a cycle: what the type is a
    /// subtype of is not known, so arguments of this type (or its subtypes) are not rejected.
    broken_supertype: bool,
}

/// A declared entity name. `id` is `None` when its type is unknown: the entity is kept out
/// of the model, but uses of the name are not reported again.
struct EntityEntry {
    id: Option<EntityId>,
    ty: Option<TypeId>,
    span: Span,
}

/// A declared condition, kept even when a parameter type is unknown so that atoms naming it
/// are still checked for arity and for the types that are known.
struct ConditionInfo<'a> {
    decl: &'a ast::ConditionDecl,
    /// Number of parameters, kept here so checking an atom does not reach into the tree.
    arity: usize,
    /// Where this condition's parameter types start in `Resolver::condition_param_types`.
    params_start: usize,
    /// `None` when the condition could not enter the model.
    id: Option<ConditionId>,
    used: bool,
}

/// A skill declaration waiting for its body to be checked.
struct SkillPlan<'a> {
    decl: &'a ast::SkillDecl,
    param_types: Vec<Option<TypeId>>,
    /// Index of each parameter's first declaration (a repeated name points at the first).
    first_param: Vec<usize>,
    /// `None` for a duplicate skill or one with an unknown parameter type.
    id: Option<SkillId>,
}

/// A task declaration waiting for its goals to be checked.
struct TaskPlan<'a> {
    decl: &'a ast::TaskDecl,
    /// Index in `model.tasks`, `None` for a duplicate task.
    index: Option<usize>,
}

struct Resolver<'a> {
    /// The checked file: only its declarations are reported as unused.
    root: FileId,
    sources: &'a SourceMap,
    /// Module name of every loaded module file, for "already defined by module `moma`".
    module_names: BTreeMap<FileId, String>,
    /// Files in declaration order: used modules first (dependencies before dependents), then
    /// the checked file.
    files: Vec<(FileId, &'a ast::File)>,
    model: Model,
    symbols: SymbolIndex,
    diagnostics: Vec<Diagnostic>,

    types: NameTable<'a, TypeId>,
    /// Parallel to `model.types`.
    type_info: Vec<TypeInfo<'a>>,
    entities: NameTable<'a, EntityEntry>,
    /// Parallel to `model.entities`.
    entity_used: Vec<bool>,
    /// Name → index in `condition_info`.
    conditions: NameTable<'a, usize>,
    condition_info: Vec<ConditionInfo<'a>>,
    /// Parameter types of all conditions, back to back (`None` for an unknown type, where
    /// any argument is accepted).
    condition_param_types: Vec<Option<TypeId>>,
    /// Name → span of the first definition; skills are referred to by nothing in the language.
    skills: NameTable<'a, Span>,
    skill_plans: Vec<SkillPlan<'a>>,
    /// Skills given a model id so far (the next id).
    skills_in_model: usize,
    /// Name → span of the first definition.
    tasks: NameTable<'a, Span>,
    task_plans: Vec<TaskPlan<'a>>,
    /// Tasks given a model index so far (the next index).
    tasks_in_model: usize,
}

impl<'a> Resolver<'a> {
    /// Where a name that is defined twice was first defined, for the duplicate's message:
    /// "" in the same file, else " by module `moma`" (or the file's display name).
    fn defined_elsewhere(&self, first: Span, second: Span) -> String {
        if first.file == second.file {
            return String::new();
        }
        match self.module_names.get(&first.file) {
            Some(module) => format!(" by module `{module}`"),
            None => format!(" in {}", self.sources.get(first.file).name),
        }
    }

    /// Report that `name` (at `second`) repeats a declaration first made at `first`.
    fn report_duplicate(&mut self, what: &str, name: &str, first: Span, second: Span) {
        let elsewhere = self.defined_elsewhere(first, second);
        let help = match self.module_names.get(&first.file) {
            Some(module) if first.file != second.file => format!(
                "rename it, or declare your own domain instead of `use {module}` to change what `{module}` declares"
            ),
            _ => format!("rename one of the two, or remove the second {what}"),
        };
        let diagnostic = Diagnostic::new(
            policyc_syntax::Code::DuplicateDefinition,
            format!("{what} `{name}` is already defined{elsewhere}"),
            second,
        )
        .with_primary_message("defined again here")
        .with_label(first, "first defined here")
        .with_help(help);
        self.diagnostics.push(diagnostic);
    }

    fn define(&mut self, symbol: Symbol, span: Span) {
        self.symbols.definitions.push((symbol, span));
    }

    fn refer(&mut self, symbol: Symbol, span: Span) {
        self.symbols.references.push((symbol, span));
    }

    /// Look up a type named in a signature; reports `unknown-type` and returns `None` if absent.
    fn resolve_type(&mut self, ident: &'a ast::Ident) -> Option<TypeId> {
        if let Some(&id) = self.types.get(&ident.name) {
            self.type_info[id.index()].used = true;
            self.refer(Symbol::Type(id), ident.span);
            return Some(id);
        }
        let suggestion = suggest::maybe_close_name(&ident.name, self.types.names());
        let help = match suggestion {
            Some(close) => {
                // The author most likely meant the close name: do not also call it unused.
                if let Some(&id) = self.types.get(close) {
                    self.type_info[id.index()].used = true;
                }
                format!("did you mean `{close}`?")
            }
            None if self.types.is_empty() => {
                format!(
                    "declare it with `type {}`, or `use moma` for the standard library's types",
                    ident.name
                )
            }
            None => format!("declare it with `type {}`", ident.name),
        };
        let diagnostic = Diagnostic::new(
            policyc_syntax::Code::UnknownType,
            format!("no type named `{}`", ident.name),
            ident.span,
        )
        .with_primary_message("unknown type")
        .with_help(help);
        self.diagnostics.push(diagnostic);
        None
    }

    fn type_name(&self, id: TypeId) -> &str {
        &self.model.ty(id).name
    }

    /// Whether an argument of type `actual` may stand where `expected` is declared. Cycles were
    /// cut when they were reported, and `is_subtype` is bounded anyway.
    fn accepts(&self, expected: TypeId, actual: TypeId) -> bool {
        if self.model.is_subtype(actual, expected) {
            return true;
        }
        // Not provably a subtype: reject only if no broken link could hide the relation, so
        // a misspelled supertype is reported once, not again at every use of its subtypes.
        let mut current = Some(actual);
        for _ in 0..=self.model.types.len() {
            let Some(ty) = current else { break };
            if self.type_info[ty.index()].broken_supertype {
                return true;
            }
            current = self.model.ty(ty).supertype;
        }
        false
    }
}
