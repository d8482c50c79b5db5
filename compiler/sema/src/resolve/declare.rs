//! Pass 2 of resolution: declare every name and resolve signatures.
//!
//! Types come first (with their supertypes and the cycle check), because every other
//! signature names types. Then entities, conditions, skills and tasks, in declaration order.
//! A model id is given only to an item whose signature resolved completely; skill and task
//! ids are chosen here and the definitions are pushed in the same order by [`super::bodies`].

use policyc_ir::model::{ConditionDef, ConditionId, EntityDef, EntityId, ParamDef, SkillId, TypeDef, TypeId};
use policyc_syntax::{ast, Code, Diagnostic, Span};

use super::{names::FastMap, ConditionInfo, EntityEntry, Resolver, SkillPlan, Symbol, TaskPlan, TypeInfo};

/// Parameter lists up to this length are checked for repeats by scanning; longer ones use a
/// map, so even a pathological list stays linear.
const SCAN_PARAMS_UP_TO: usize = 16;

impl<'a> Resolver<'a> {
    pub(super) fn declare_all(&mut self) {
        let duplicate_types = self.declare_types();
        self.resolve_supertypes(&duplicate_types);
        self.report_type_cycles();
        self.declare_other_items();
    }

    /// Declare every type name; returns the repeated declarations (kept out of the model but
    /// still checked, so a wrong supertype on them is reported too).
    fn declare_types(&mut self) -> Vec<&'a ast::TypeDecl> {
        self.reserve_tables();
        let mut duplicates = Vec::new();
        for file_index in 0..self.files.len() {
            let file = self.files[file_index].1;
            for item in &file.items {
                let ast::Item::Type(decl) = item else { continue };
                let id = TypeId(self.model.types.len() as u32);
                match self.types.maybe_insert(&decl.name.name, id) {
                    Ok(()) => {
                        self.model.types.push(TypeDef {
                            name: decl.name.name.to_string(),
                            supertype: None,
                            span: decl.name.span,
                        });
                        self.type_info.push(TypeInfo { decl, used: false, broken_supertype: false });
                        self.define(Symbol::Type(id), decl.name.span);
                    }
                    Err(&first) => {
                        let first_span = self.model.ty(first).span;
                        self.report_duplicate("type", &decl.name.name, first_span, decl.name.span);
                        duplicates.push(decl);
                    }
                }
            }
        }
        duplicates
    }

    /// Size the big vectors once from a count of the items, instead of growing them step by
    /// step (on large files the repeated copies and fresh pages were a visible cost).
    fn reserve_tables(&mut self) {
        let (mut types, mut entities, mut conditions, mut skills, mut params) = (0, 0, 0, 0, 0);
        for &(_, file) in &self.files {
            for item in &file.items {
                match item {
                    ast::Item::Type(_) => types += 1,
                    ast::Item::Entity(decl) => entities += decl.names.len(),
                    ast::Item::Condition(decl) => {
                        conditions += 1;
                        params += decl.params.len();
                    }
                    ast::Item::Skill(decl) => {
                        skills += 1;
                        params += decl.params.len();
                    }
                    ast::Item::Use(_) | ast::Item::Task(_) | ast::Item::Error(_) => {}
                }
            }
        }
        self.model.types.reserve(types);
        self.type_info.reserve(types);
        self.model.entities.reserve(entities);
        self.entity_used.reserve(entities);
        self.model.conditions.reserve(conditions);
        self.condition_info.reserve(conditions);
        self.model.skills.reserve(skills);
        self.skill_plans.reserve(skills);
        self.types.reserve(types);
        self.entities.reserve(entities);
        self.conditions.reserve(conditions);
        self.skills.reserve(skills);
        let definitions = types + entities + conditions + skills + params;
        self.symbols.definitions.reserve(definitions);
        // Most declarations are referred to about twice (a rough guess; growth handles more).
        self.symbols.references.reserve(2 * definitions);
    }

    fn resolve_supertypes(&mut self, duplicate_types: &[&'a ast::TypeDecl]) {
        for index in 0..self.type_info.len() {
            let decl = self.type_info[index].decl;
            if let Some(supertype) = &decl.supertype {
                let resolved = self.resolve_type(supertype);
                self.model.types[index].supertype = resolved;
                self.type_info[index].broken_supertype = resolved.is_none();
            }
        }
        for decl in duplicate_types {
            if let Some(supertype) = &decl.supertype {
                self.resolve_type(supertype);
            }
        }
    }

    /// Find every cycle of supertypes in one linear walk, report each once (at its earliest
    /// declared member) and cut it there, so subtyping questions later always terminate.
    fn report_type_cycles(&mut self) {
        #[derive(Clone, Copy, PartialEq)]
        enum Visit {
            New,
            OnPath,
            Done,
        }
        let count = self.model.types.len();
        let mut visit = vec![Visit::New; count];
        let mut path: Vec<usize> = Vec::new();
        for start in 0..count {
            if visit[start] != Visit::New {
                continue;
            }
            path.clear();
            let mut current = Some(start);
            while let Some(ty) = current {
                match visit[ty] {
                    Visit::Done => break,
                    Visit::OnPath => {
                        // The cycle is the part of the path from `ty` on.
                        let from = path.iter().position(|&t| t == ty).unwrap_or(0);
                        let cycle = path[from..].to_vec();
                        self.report_type_cycle(&cycle);
                        break;
                    }
                    Visit::New => {
                        visit[ty] = Visit::OnPath;
                        path.push(ty);
                        current = self.model.types[ty].supertype.map(TypeId::index);
                    }
                }
            }
            for &ty in &path {
                visit[ty] = Visit::Done;
            }
        }
    }

    /// `cycle` lists types each of whose supertype is the next (the last's is the first).
    fn report_type_cycle(&mut self, cycle: &[usize]) {
        let Some(first_position) = (0..cycle.len()).min_by_key(|&i| cycle[i]) else { return };
        let ordered: Vec<usize> =
            cycle[first_position..].iter().chain(&cycle[..first_position]).copied().collect();
        let mut chain: Vec<&str> = ordered.iter().map(|&t| self.model.types[t].name.as_str()).collect();
        chain.push(&self.model.types[ordered[0]].name);
        let chain = chain.join(": ");
        let supertype_span = |resolver: &Self, ty: usize| {
            let decl = resolver.type_info[ty].decl;
            decl.supertype.as_ref().map_or(decl.name.span, |s| s.span)
        };
        let head = ordered[0];
        let mut diagnostic = Diagnostic::new(
            Code::TypeCycle,
            format!("the supertypes of `{}` form a cycle: {chain}", self.model.types[head].name),
            supertype_span(self, head),
        )
        .with_primary_message("this supertype leads back to the type itself")
        .with_help("a type cannot be its own supertype: remove one `: Supertype` of the cycle");
        for &ty in &ordered[1..] {
            let message = format!("`{}` continues the cycle here", self.model.types[ty].name);
            diagnostic = diagnostic.with_label(supertype_span(self, ty), message);
        }
        self.diagnostics.push(diagnostic);
        self.model.types[head].supertype = None;
        self.type_info[head].broken_supertype = true;
    }

    fn declare_other_items(&mut self) {
        for file_index in 0..self.files.len() {
            let file = self.files[file_index].1;
            for item in &file.items {
                match item {
                    ast::Item::Entity(decl) => self.declare_entities(decl),
                    ast::Item::Condition(decl) => self.declare_condition(decl),
                    ast::Item::Skill(decl) => self.declare_skill(decl),
                    ast::Item::Task(decl) => self.declare_task(decl),
                    ast::Item::Use(_) | ast::Item::Type(_) | ast::Item::Error(_) => {}
                }
            }
        }
    }

    fn declare_entities(&mut self, decl: &'a ast::EntityDecl) {
        let ty = self.resolve_type(&decl.ty);
        for name in &decl.names {
            let id = ty.map(|_| EntityId(self.model.entities.len() as u32));
            match self.entities.maybe_insert(&name.name, EntityEntry { id, ty, span: name.span }) {
                Ok(()) => {
                    if let (Some(id), Some(ty)) = (id, ty) {
                        self.model.entities.push(EntityDef {
                            name: name.name.to_string(),
                            ty,
                            span: name.span,
                        });
                        self.entity_used.push(false);
                        self.define(Symbol::Entity(id), name.span);
                    }
                }
                Err(first) => {
                    let first_span = first.span;
                    self.report_duplicate("entity", &name.name, first_span, name.span);
                }
            }
        }
    }

    /// Report repeated parameter names; returns, for each parameter, the index of the first
    /// parameter with its name (itself unless it repeats one).
    fn check_parameter_names(&mut self, params: &'a [ast::Param], owner: &str) -> Vec<usize> {
        let mut first_index = Vec::with_capacity(params.len());
        let mut seen: FastMap<&'a str, usize> = FastMap::default();
        for (index, param) in params.iter().enumerate() {
            let earlier = if params.len() <= SCAN_PARAMS_UP_TO {
                params[..index].iter().position(|p| p.name.name == param.name.name)
            } else {
                seen.get(param.name.name.as_str()).copied()
            };
            match earlier {
                Some(first) => {
                    first_index.push(first);
                    let diagnostic = Diagnostic::new(
                        Code::DuplicateDefinition,
                        format!("parameter `{}` is declared twice in `{owner}`", param.name.name),
                        param.name.span,
                    )
                    .with_primary_message("declared again here")
                    .with_label(params[first].name.span, "first declared here")
                    .with_help("give every parameter its own name");
                    self.diagnostics.push(diagnostic);
                }
                None => {
                    first_index.push(index);
                    if params.len() > SCAN_PARAMS_UP_TO {
                        seen.insert(&param.name.name, index);
                    }
                }
            }
        }
        first_index
    }

    fn resolve_param_types(&mut self, params: &'a [ast::Param]) -> Vec<Option<TypeId>> {
        params.iter().map(|param| self.resolve_type(&param.ty)).collect()
    }

    fn param_defs(params: &[ast::Param], types: &[Option<TypeId>]) -> Option<Vec<ParamDef>> {
        params
            .iter()
            .zip(types)
            .map(|(param, ty)| {
                ty.map(|ty| ParamDef { name: param.name.name.to_string(), ty, span: param.name.span })
            })
            .collect()
    }

    fn declare_condition(&mut self, decl: &'a ast::ConditionDecl) {
        let info_index = self.condition_info.len();
        let is_first = match self.conditions.maybe_insert(&decl.name.name, info_index) {
            Ok(()) => true,
            Err(&first) => {
                let first_span = self.condition_info[first].decl.name.span;
                self.report_duplicate("condition", &decl.name.name, first_span, decl.name.span);
                false
            }
        };
        self.check_parameter_names(&decl.params, &decl.name.name);
        let param_types = self.resolve_param_types(&decl.params);
        if !is_first {
            return;
        }
        let id = match Self::param_defs(&decl.params, &param_types) {
            Some(params) => {
                let id = ConditionId(self.model.conditions.len() as u32);
                self.model.conditions.push(ConditionDef {
                    name: decl.name.name.to_string(),
                    params,
                    exclusive: decl.exclusive.is_some(),
                    span: decl.name.span,
                });
                self.define(Symbol::Condition(id), decl.name.span);
                for (index, param) in decl.params.iter().enumerate() {
                    self.define(Symbol::ConditionParam(id, index as u32), param.name.span);
                }
                Some(id)
            }
            None => None,
        };
        let params_start = self.condition_param_types.len();
        self.condition_param_types.extend(param_types);
        self.condition_info.push(ConditionInfo {
            decl,
            arity: decl.params.len(),
            params_start,
            id,
            used: false,
        });
    }

    fn declare_skill(&mut self, decl: &'a ast::SkillDecl) {
        let is_first = match self.skills.maybe_insert(&decl.name.name, decl.name.span) {
            Ok(()) => true,
            Err(&first_span) => {
                self.report_duplicate("skill", &decl.name.name, first_span, decl.name.span);
                false
            }
        };
        let first_param = self.check_parameter_names(&decl.params, &decl.name.name);
        let param_types = self.resolve_param_types(&decl.params);
        let complete = param_types.iter().all(Option::is_some);
        let id = (is_first && complete).then_some(SkillId(self.skills_in_model as u32));
        if let Some(id) = id {
            self.skills_in_model += 1;
            self.define(Symbol::Skill(id), decl.name.span);
            for (index, param) in decl.params.iter().enumerate() {
                if first_param[index] == index {
                    self.define(Symbol::SkillParam(id, index as u32), param.name.span);
                }
            }
        }
        self.skill_plans.push(SkillPlan { decl, param_types, first_param, id });
    }

    fn declare_task(&mut self, decl: &'a ast::TaskDecl) {
        let is_first = match self.tasks.maybe_insert(&decl.name.name, decl.name.span) {
            Ok(()) => true,
            Err(&first_span) => {
                self.report_duplicate("task", &decl.name.name, first_span, decl.name.span);
                false
            }
        };
        let index = is_first.then_some(self.tasks_in_model);
        if let Some(index) = index {
            self.tasks_in_model += 1;
            self.define(Symbol::Task(index as u32), decl.name.span);
        }
        self.task_plans.push(TaskPlan { decl, index });
    }

    /// Span of a skill's or condition's declaration, for labels that say "declared here".
    pub(super) fn condition_decl_span(&self, info_index: usize) -> Span {
        self.condition_info[info_index].decl.name.span
    }
}
