//! Pass 3 of resolution: skill clauses and task goals, checked against the declared
//! signatures; `for` goals expanded over entities; finally, unused declarations.
//!
//! An atom that fails any check is left out of the model, but every check still runs on it
//! (an unknown condition's arguments are still looked up, for instance), so one run reports
//! every independent problem. Checks that would only repeat an earlier error are skipped:
//! arguments are not type-checked against a condition whose arity was wrong, and a name whose
//! declaration was itself broken (an entity of an unknown type) is accepted silently.

use policyc_ir::model::{
    AtomPattern, ConditionId, EntityId, GoalKind, GroundAtom, PatternArg, SkillDef, Task, TypeId,
};
use policyc_syntax::{ast, Code, Diagnostic, Span};

use super::decorators::DecoratorClauses;
use super::{names::FastMap, suggest, Resolver, SkillPlan, Symbol, TaskPlan};

/// Lists of this length or less are searched by scanning; longer ones get a map.
const SCAN_PARAMS_UP_TO: usize = 16;

/// The default `cost` of a skill (SPEC §1).
const DEFAULT_COST: f64 = 1.0;

/// The parameters a skill's atoms can name.
struct ParamScope<'a> {
    params: &'a [ast::Param],
    /// `None` for short lists, which are scanned instead.
    index: Option<FastMap<&'a str, usize>>,
}

impl<'a> ParamScope<'a> {
    fn new(params: &'a [ast::Param]) -> Self {
        let index = (params.len() > SCAN_PARAMS_UP_TO).then(|| {
            let mut index = FastMap::default();
            for (position, param) in params.iter().enumerate() {
                index.entry(param.name.name.as_str()).or_insert(position);
            }
            index
        });
        ParamScope { params, index }
    }

    /// Index of the first parameter called `name`.
    fn maybe_position(&self, name: &str) -> Option<usize> {
        match &self.index {
            Some(index) => index.get(name).copied(),
            None => self.params.iter().position(|p| p.name.name == name),
        }
    }
}

/// An argument of a goal before `for` expansion.
#[derive(Clone, Copy)]
enum GoalArg {
    Entity(EntityId),
    ForVar,
}

/// The `for` variable a goal's atom can name, with its type (`None` if the type is unknown).
#[derive(Clone, Copy)]
struct ForScope<'a> {
    clause: &'a ast::ForClause,
    ty: Option<TypeId>,
    /// The variable's symbol, when its task is in the model.
    symbol: Option<Symbol>,
}

/// A term after lookup: what it contributes to the model (`None` if it cannot), and its type
/// (`None` when it must not be type-checked: `_`, or a name whose own declaration was broken).
type TermResolution<A> = (Option<A>, Option<TypeId>);

fn plural(count: usize, word: &str) -> String {
    if count == 1 {
        format!("1 {word}")
    } else {
        format!("{count} {word}s")
    }
}

impl<'a> Resolver<'a> {
    pub(super) fn check_bodies(&mut self) {
        let skill_plans = std::mem::take(&mut self.skill_plans);
        for plan in &skill_plans {
            self.check_skill(plan);
        }
        let task_plans = std::mem::take(&mut self.task_plans);
        for plan in &task_plans {
            self.check_task(plan);
        }
    }

    fn check_skill(&mut self, plan: &SkillPlan<'a>) {
        let decl = plan.decl;
        let scope = ParamScope::new(&decl.params);
        let mut pre = Vec::new();
        let mut post = Vec::new();
        let mut del = Vec::new();
        let mut cost: Option<(f64, Span)> = None;
        let mut decorators = DecoratorClauses::default();
        for clause in &decl.clauses {
            match clause {
                ast::Clause::Atoms { kind, atoms, .. } => {
                    for atom in atoms {
                        let resolved = self.check_atom(atom, |resolver, term| {
                            resolver.resolve_skill_term(term, *kind, &scope, plan)
                        });
                        let Some((condition, args)) = resolved else { continue };
                        let pattern = AtomPattern { condition, args, span: atom.span };
                        match kind {
                            ast::ClauseKind::Pre => pre.push(pattern),
                            ast::ClauseKind::Post => post.push(pattern),
                            ast::ClauseKind::Del => del.push(pattern),
                        }
                    }
                }
                ast::Clause::Cost { value, text, span } => match cost {
                    Some((_, first)) => {
                        let diagnostic = Diagnostic::new(
                            Code::DuplicateClause,
                            format!("skill `{}` declares `cost` twice", decl.name.name),
                            *span,
                        )
                        .with_primary_message("second `cost`")
                        .with_label(first, "first `cost` here")
                        .with_help("keep one `cost` clause");
                        self.diagnostics.push(diagnostic);
                    }
                    None if value.is_finite() && *value >= 0.0 => cost = Some((*value, *span)),
                    None => {
                        // The parser only accepts finite, non-negative numbers; this guards
                        // trees built by other means, reporting the literal like the parser would.
                        let diagnostic = Diagnostic::new(
                            Code::SyntaxError,
                            format!("`cost {text}` is not a usable cost"),
                            *span,
                        )
                        .with_primary_message("cost out of range")
                        .with_help(
                            "a cost is a non-negative number no larger than about 1.8e308, e.g. `cost 2`",
                        );
                        self.diagnostics.push(diagnostic);
                        // Remember the clause so a second `cost` is still reported as such.
                        cost = Some((DEFAULT_COST, *span));
                    }
                },
                ast::Clause::Decorator { kind, value, span } => {
                    decorators.add(&decl.name.name, *kind, value, *span, &mut self.diagnostics);
                }
            }
        }
        let decorators = decorators.finish(&decl.name.name, &mut self.diagnostics);
        self.check_parameters_bound(plan, &scope);
        if let Some(id) = plan.id {
            let params = plan
                .decl
                .params
                .iter()
                .zip(&plan.param_types)
                .filter_map(|(param, ty)| {
                    ty.map(|ty| policyc_ir::model::ParamDef {
                        name: param.name.name.to_string(),
                        ty,
                        span: param.name.span,
                    })
                })
                .collect();
            debug_assert_eq!(id.index(), self.model.skills.len());
            // The lists were grown one atom at a time (room for four at first): trimmed, the
            // model of a large file takes about half the memory.
            for list in [&mut pre, &mut post, &mut del] {
                list.shrink_to_fit();
            }
            self.model.skills.push(SkillDef {
                name: decl.name.name.to_string(),
                params,
                pre,
                post,
                del,
                cost: cost.map_or(DEFAULT_COST, |(value, _)| value),
                decorators,
                span: decl.name.span,
                decl_span: decl.span,
            });
        }
    }

    /// Every parameter must occur in a `post` atom: achieving a goal unifies it with a `post`
    /// atom, and that is the only way the planner learns the parameter's value. Written
    /// arguments count even in atoms that had other errors, to avoid follow-up reports.
    fn check_parameters_bound(&mut self, plan: &SkillPlan<'a>, scope: &ParamScope<'a>) {
        let decl = plan.decl;
        let mut bound = vec![false; decl.params.len()];
        for clause in &decl.clauses {
            let ast::Clause::Atoms { kind: ast::ClauseKind::Post, atoms, .. } = clause else { continue };
            for term in atoms.iter().flat_map(|atom| &atom.args) {
                let ast::Term::Name(ident) = term else { continue };
                // A misspelled parameter (reported as an unknown name with this suggestion)
                // was meant to bind it.
                let position = scope.maybe_position(&ident.name).or_else(|| {
                    let close = suggest::maybe_close_name(
                        &ident.name,
                        scope.params.iter().map(|p| p.name.name.as_str()),
                    )?;
                    scope.maybe_position(close)
                });
                if let Some(position) = position {
                    bound[position] = true;
                }
            }
        }
        for (index, param) in decl.params.iter().enumerate() {
            if plan.first_param[index] != index || bound[index] {
                continue;
            }
            let diagnostic = Diagnostic::new(
                Code::UnboundParameter,
                format!("parameter `{}` of skill `{}` is bound by no `post` atom", param.name.name, decl.name.name),
                param.name.span,
            )
            .with_primary_message("not bound by `post`")
            .with_help(format!(
                "a goal chooses a skill's arguments by matching its `post` atoms: use `{}` in a `post` atom, or remove the parameter",
                param.name.name
            ));
            self.diagnostics.push(diagnostic);
        }
    }

    fn resolve_skill_term(
        &mut self,
        term: &'a ast::Term,
        kind: ast::ClauseKind,
        scope: &ParamScope<'a>,
        plan: &SkillPlan<'a>,
    ) -> TermResolution<PatternArg> {
        let ident = match term {
            ast::Term::Wildcard(_) if kind == ast::ClauseKind::Del => {
                return (Some(PatternArg::Wildcard), None)
            }
            ast::Term::Wildcard(span) => {
                let place = format!("`{}`", kind.keyword());
                self.report_wildcard(
                    *span,
                    &place,
                    "name a parameter or an entity here; in `del`, `_` means \"any\"",
                );
                return (None, None);
            }
            ast::Term::Name(ident) => ident,
        };
        if let Some(position) = scope.maybe_position(&ident.name) {
            if let Some(id) = plan.id {
                self.refer(Symbol::SkillParam(id, position as u32), ident.span);
            }
            return (Some(PatternArg::Param(position)), plan.param_types[position]);
        }
        if let Some(found) = self.resolve_entity(ident) {
            return (found.0.map(PatternArg::Entity), found.1);
        }
        let params = scope.params.iter().map(|p| p.name.name.as_str());
        let close = suggest::maybe_close_name(&ident.name, params.chain(self.entities.names()));
        let help = self.unknown_name_help(close, "add it as a parameter (`name: Type`) or declare an entity");
        self.report_unknown_name(ident, help);
        (None, None)
    }

    /// An entity named by an atom: `Some((id, type))`, with `None` parts when its own
    /// declaration was broken; `None` if there is no such entity.
    fn resolve_entity(&mut self, ident: &'a ast::Ident) -> Option<(Option<EntityId>, Option<TypeId>)> {
        let entry = self.entities.get(&ident.name)?;
        let (id, ty) = (entry.id, entry.ty);
        if let Some(id) = id {
            self.entity_used[id.index()] = true;
            self.refer(Symbol::Entity(id), ident.span);
        }
        Some((id, ty))
    }

    /// The help of an unknown name; a suggested entity counts as used, since the author most
    /// likely meant it (so it is not also reported as unused).
    fn unknown_name_help(&mut self, close: Option<&'a str>, otherwise: &str) -> String {
        match close {
            Some(close) => {
                if let Some(id) = self.entities.get(close).and_then(|entry| entry.id) {
                    self.entity_used[id.index()] = true;
                }
                format!("did you mean `{close}`?")
            }
            None => otherwise.to_string(),
        }
    }

    fn report_unknown_name(&mut self, ident: &ast::Ident, help: String) {
        let diagnostic = Diagnostic::new(
            Code::UnknownName,
            format!("no entity, parameter or `for` variable named `{}`", ident.name),
            ident.span,
        )
        .with_primary_message("unknown name")
        .with_help(help);
        self.diagnostics.push(diagnostic);
    }

    fn report_wildcard(&mut self, span: Span, place: &str, help: &str) {
        let diagnostic = Diagnostic::new(
            Code::WildcardOutsideDel,
            format!("`_` is only allowed in `del`, not in {place}"),
            span,
        )
        .with_primary_message("`_` not allowed here")
        .with_help(help);
        self.diagnostics.push(diagnostic);
    }

    /// Check one atom against its condition: the condition exists, the arity matches, and each
    /// argument's type is the parameter's type or a subtype. `Some` only when everything
    /// resolved, with the arguments `resolve_term` produced.
    fn check_atom<A>(
        &mut self,
        atom: &'a ast::Atom,
        mut resolve_term: impl FnMut(&mut Self, &'a ast::Term) -> TermResolution<A>,
    ) -> Option<(ConditionId, Vec<A>)> {
        let known = self
            .conditions
            .get(&atom.name.name)
            .copied()
            .filter(|&info| self.condition_info[info].arity == atom.args.len());
        let Some(info_index) = known else {
            // Unknown condition or wrong arity: the arguments are still looked up (an unknown
            // name is its own mistake), but not type-checked against a signature that does
            // not fit.
            for term in &atom.args {
                resolve_term(self, term);
            }
            match self.conditions.get(&atom.name.name).copied() {
                Some(info_index) => {
                    self.mark_condition_used(info_index, atom.name.span);
                    self.report_wrong_arity(atom, info_index);
                }
                None => self.report_unknown_condition(&atom.name),
            }
            return None;
        };
        self.mark_condition_used(info_index, atom.name.span);
        let id = self.condition_info[info_index].id;
        let mut complete = id.is_some();
        let mut model_args = Vec::with_capacity(atom.args.len());
        for (position, term) in atom.args.iter().enumerate() {
            let (arg, actual) = resolve_term(self, term);
            let expected =
                self.condition_param_types[self.condition_info[info_index].params_start + position];
            if let (Some(expected), Some(actual)) = (expected, actual) {
                if !self.accepts(expected, actual) {
                    self.report_type_mismatch(atom, position, info_index, expected, actual);
                    complete = false;
                }
            }
            match arg {
                Some(arg) => model_args.push(arg),
                None => complete = false,
            }
        }
        let id = id?;
        complete.then_some((id, model_args))
    }

    fn mark_condition_used(&mut self, info_index: usize, reference: Span) {
        self.condition_info[info_index].used = true;
        if let Some(id) = self.condition_info[info_index].id {
            self.refer(Symbol::Condition(id), reference);
        }
    }

    fn report_unknown_condition(&mut self, name: &'a ast::Ident) {
        let help = if self.skills.get(&name.name).is_some() {
            format!(
                "`{}` is a skill, not a condition: atoms name conditions, such as a skill's `post`",
                name.name
            )
        } else {
            match suggest::maybe_close_name(&name.name, self.conditions.names()) {
                Some(close) => {
                    if let Some(&info) = self.conditions.get(close) {
                        self.condition_info[info].used = true;
                    }
                    format!("did you mean `{close}`?")
                }
                None => format!("declare it with `condition {}`", name.name),
            }
        };
        let diagnostic =
            Diagnostic::new(Code::UnknownCondition, format!("no condition named `{}`", name.name), name.span)
                .with_primary_message("unknown condition")
                .with_help(help);
        self.diagnostics.push(diagnostic);
    }

    /// `InHand(o: Object)`: how a condition is declared, for help lines.
    fn condition_signature(&self, info_index: usize) -> String {
        let decl = self.condition_info[info_index].decl;
        if decl.params.is_empty() {
            return decl.name.name.to_string();
        }
        let params: Vec<String> =
            decl.params.iter().map(|p| format!("{}: {}", p.name.name, p.ty.name)).collect();
        format!("{}({})", decl.name.name, params.join(", "))
    }

    fn report_wrong_arity(&mut self, atom: &ast::Atom, info_index: usize) {
        let expected = self.condition_info[info_index].decl.params.len();
        let diagnostic = Diagnostic::new(
            Code::WrongArity,
            format!(
                "`{}` takes {} but {} given",
                atom.name.name,
                plural(expected, "argument"),
                if atom.args.len() == 1 { "1 was".to_string() } else { format!("{} were", atom.args.len()) }
            ),
            atom.span,
        )
        .with_primary_message(format!("expected {}", plural(expected, "argument")))
        .with_label(self.condition_decl_span(info_index), "declared here")
        .with_help(format!("the condition is declared as `{}`", self.condition_signature(info_index)));
        self.diagnostics.push(diagnostic);
    }

    fn report_type_mismatch(
        &mut self,
        atom: &ast::Atom,
        position: usize,
        info_index: usize,
        expected: TypeId,
        actual: TypeId,
    ) {
        let decl = self.condition_info[info_index].decl;
        let param = &decl.params[position];
        let term = &atom.args[position];
        let written = match term {
            ast::Term::Name(ident) => ident.name.as_str(),
            ast::Term::Wildcard(_) => "_",
        };
        let expected_name = self.type_name(expected).to_string();
        let actual_name = self.type_name(actual).to_string();
        let diagnostic = Diagnostic::new(
            Code::TypeMismatch,
            format!(
                "`{written}` has type `{actual_name}`, but `{}` expects `{expected_name}` for `{}`",
                decl.name.name, param.name.name
            ),
            term.span(),
        )
        .with_primary_message(format!("has type `{actual_name}`"))
        .with_label(param.ty.span, format!("`{}` declared as `{expected_name}` here", param.name.name))
        .with_help(format!("pass something of type `{expected_name}` or of a subtype of it"));
        self.diagnostics.push(diagnostic);
    }

    fn check_task(&mut self, plan: &TaskPlan<'a>) {
        let decl = plan.decl;
        let mut goals = Vec::new();
        for (goal_index, goal) in decl.goals.iter().enumerate() {
            let for_scope = goal.for_clause.as_ref().map(|clause| {
                let ty = self.resolve_type(&clause.ty);
                let symbol =
                    plan.index.map(|task| Symbol::ForVar { task: task as u32, goal: goal_index as u32 });
                if let Some(symbol) = symbol {
                    self.define(symbol, clause.var.span);
                }
                ForScope { clause, ty, symbol }
            });
            // Entities the goal ranges over; an unknown type was reported, and ranges over none.
            let members: Option<Vec<EntityId>> = for_scope.map(|scope| match scope.ty {
                Some(ty) => self.model.entities_of(ty).collect(),
                None => Vec::new(),
            });
            if let (Some(scope), Some(members)) = (&for_scope, &members) {
                for &entity in members {
                    self.entity_used[entity.index()] = true;
                }
                if let (Some(ty), true) = (scope.ty, members.is_empty()) {
                    self.report_empty_expansion(scope.clause, ty);
                }
            }
            let resolved =
                self.check_atom(&goal.atom, |resolver, term| resolver.resolve_goal_term(term, for_scope));
            let Some((condition, args)) = resolved else { continue };
            let kind = match goal.kind {
                ast::GoalKind::Always => GoalKind::Always,
                ast::GoalKind::Achieve => GoalKind::Achieve,
            };
            // `None` only for a `for` variable without a value, which the lookup never yields.
            let ground = |value: Option<EntityId>| -> Option<GroundAtom> {
                let args = args
                    .iter()
                    .map(|arg| match *arg {
                        GoalArg::Entity(entity) => Some(entity),
                        GoalArg::ForVar => value,
                    })
                    .collect::<Option<Vec<_>>>()?;
                Some(GroundAtom { condition, args })
            };
            let instances: Vec<Option<EntityId>> = match members {
                Some(members) => members.into_iter().map(Some).collect(),
                None => vec![None],
            };
            for atom in instances.into_iter().filter_map(ground) {
                goals.push(policyc_ir::model::Goal {
                    kind,
                    atom,
                    span: goal.span,
                    atom_span: goal.atom.span,
                });
            }
        }
        if let Some(index) = plan.index {
            debug_assert_eq!(index, self.model.tasks.len());
            self.model.tasks.push(Task { name: decl.name.name.to_string(), goals, span: decl.name.span });
        }
    }

    fn report_empty_expansion(&mut self, clause: &ast::ForClause, ty: TypeId) {
        let type_name = self.type_name(ty).to_string();
        let diagnostic = Diagnostic::new(
            Code::EmptyExpansion,
            format!(
                "`for {}: {type_name}` expands to no goal: no entity has type `{type_name}`",
                clause.var.name
            ),
            clause.span,
        )
        .with_primary_message("no entity of this type")
        .with_help(format!(
            "declare an entity, e.g. `entity {}1: {type_name}`, or remove the goal",
            clause.var.name
        ));
        self.diagnostics.push(diagnostic);
    }

    fn resolve_goal_term(
        &mut self,
        term: &'a ast::Term,
        for_scope: Option<ForScope<'a>>,
    ) -> TermResolution<GoalArg> {
        let ident = match term {
            ast::Term::Wildcard(span) => {
                self.report_wildcard(
                    *span,
                    "a goal",
                    "a goal names entities; to mean every entity of a type, write `goal A(x) for x: Type`",
                );
                return (None, None);
            }
            ast::Term::Name(ident) => ident,
        };
        if let Some(scope) = for_scope.filter(|scope| scope.clause.var.name == ident.name) {
            if let Some(symbol) = scope.symbol {
                self.refer(symbol, ident.span);
            }
            return (Some(GoalArg::ForVar), scope.ty);
        }
        if let Some((id, ty)) = self.resolve_entity(ident) {
            return (id.map(GoalArg::Entity), ty);
        }
        let for_var = for_scope.map(|scope| scope.clause.var.name.as_str());
        let close = suggest::maybe_close_name(&ident.name, for_var.into_iter().chain(self.entities.names()));
        let help =
            self.unknown_name_help(close, &format!("declare it, e.g. `entity {}: Location`", ident.name));
        self.report_unknown_name(ident, help);
        (None, None)
    }

    /// Warn about types, entities and conditions of the checked file that nothing refers to
    /// (modules such as the stdlib declare many things a task does not need).
    pub(super) fn report_unused(&mut self) {
        let mut unused: Vec<(Span, String, &str)> = Vec::new();
        for (index, info) in self.type_info.iter().enumerate() {
            if !info.used {
                let name = format!("type `{}`", self.model.types[index].name);
                unused.push((
                    self.model.types[index].span,
                    name,
                    "use it for an entity or a parameter, or remove it",
                ));
            }
        }
        for (index, used) in self.entity_used.iter().enumerate() {
            if !used {
                let entity = &self.model.entities[index];
                unused.push((
                    entity.span,
                    format!("entity `{}`", entity.name),
                    "use it in a goal or a skill, or remove it",
                ));
            }
        }
        for info in &self.condition_info {
            if !info.used && info.id.is_some() {
                unused.push((
                    info.decl.name.span,
                    format!("condition `{}`", info.decl.name.name),
                    "use it in a skill's `pre`, `post` or `del`, or in a goal, or remove it",
                ));
            }
        }
        for (span, what, help) in unused {
            if span.file != self.root {
                continue;
            }
            let diagnostic = Diagnostic::new(Code::UnusedDeclaration, format!("{what} is never used"), span)
                .with_primary_message("never used")
                .with_help(help);
            self.diagnostics.push(diagnostic);
        }
    }
}
