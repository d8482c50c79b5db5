//! The typed task model: what name resolution and type checking produce from the AST.
//!
//! Names are resolved to dense ids; atoms inside skills are patterns over the skill's
//! parameters, atoms in goals are ground. Every definition keeps its source span so
//! diagnostics, traces and the editor can point back at the declaration.

use policyc_syntax::Span;
use serde::Serialize;

macro_rules! id_type {
    ($($name:ident),*) => {$(
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
        pub struct $name(pub u32);
        impl $name {
            pub fn index(self) -> usize { self.0 as usize }
        }
    )*};
}
id_type!(TypeId, EntityId, ConditionId, SkillId);

#[derive(Clone, Debug)]
pub struct TypeDef {
    pub name: String,
    pub supertype: Option<TypeId>,
    /// Span of the name in the declaration.
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct EntityDef {
    pub name: String,
    pub ty: TypeId,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct ParamDef {
    pub name: String,
    pub ty: TypeId,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct ConditionDef {
    pub name: String,
    pub params: Vec<ParamDef>,
    /// At most one ground instance holds at a time (`RobotAt`).
    pub exclusive: bool,
    pub span: Span,
}

/// An argument of an atom inside a skill declaration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum PatternArg {
    /// The skill's parameter with this index.
    Param(usize),
    /// A constant entity.
    Entity(EntityId),
    /// `_` (only in `del`): matches any entity.
    Wildcard,
}

/// `InHand(o)` inside a skill: a condition applied to parameters, entities or `_`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AtomPattern {
    pub condition: ConditionId,
    pub args: Vec<PatternArg>,
    /// Span of the atom in the source, for labels on pre-conditions.
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct SkillDef {
    pub name: String,
    pub params: Vec<ParamDef>,
    /// Pre-conditions in the order the author wrote them (all `pre` clauses, concatenated).
    pub pre: Vec<AtomPattern>,
    pub post: Vec<AtomPattern>,
    pub del: Vec<AtomPattern>,
    /// Lower is tried first among achievers of one condition (default 1).
    pub cost: f64,
    /// `retry`, `backoff`, `timeout`; all absent for a plain skill.
    pub decorators: Decorators,
    /// Span of the skill's name.
    pub span: Span,
    /// Span of the whole declaration.
    pub decl_span: Span,
}

/// How a skill's execution is wrapped (README "Retry, backoff, timeout"): the same for every
/// target, executed by the runtime's engine on the world's clock.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
pub struct Decorators {
    /// `retry N`: N more attempts after a failure; then the failure is final for the activation.
    /// `None`: no `retry` clause, a failure is reported and the skill restarts on a later tick.
    pub retry: Option<u32>,
    /// `backoff D`: milliseconds to wait before each retry (0 without the clause).
    pub backoff_ms: u64,
    /// `timeout D`: an attempt running this many milliseconds is cancelled and fails.
    pub timeout_ms: Option<u64>,
}

impl Decorators {
    /// No clause: the skill runs as a plain action (every figure of the paper).
    pub fn is_plain(&self) -> bool {
        self.retry.is_none() && self.timeout_ms.is_none()
    }

    /// Whether a failure can become final (a `retry` clause).
    pub fn has_retry(&self) -> bool {
        self.retry.is_some()
    }

    /// `retry 2 backoff 1s timeout 30s`, the clauses as a policy writes them (empty when plain).
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(retry) = self.retry {
            parts.push(format!("retry {retry}"));
            if self.backoff_ms > 0 {
                parts.push(format!("backoff {}", format_duration_ms(self.backoff_ms)));
            }
        }
        if let Some(timeout) = self.timeout_ms {
            parts.push(format!("timeout {}", format_duration_ms(timeout)));
        }
        parts.join(" ")
    }
}

/// `1500ms` → `1.5s`, `500` → `500ms`, `2000` → `2s`: the shortest exact spelling.
pub fn format_duration_ms(ms: u64) -> String {
    if ms >= 1000 && ms.is_multiple_of(100) {
        let seconds = ms as f64 / 1000.0;
        format!("{seconds}s")
    } else {
        format!("{ms}ms")
    }
}

/// A condition applied to entities: `ObjectAt(cube, delivery)`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct GroundAtom {
    pub condition: ConditionId,
    pub args: Vec<EntityId>,
}

/// A skill applied to entities: `MoveTo(cube)`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct GroundAction {
    pub skill: SkillId,
    pub args: Vec<EntityId>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GoalKind {
    Always,
    Achieve,
}

/// One goal after `for` expansion.
#[derive(Clone, Debug)]
pub struct Goal {
    pub kind: GoalKind,
    pub atom: GroundAtom,
    /// Span of the goal line it came from (shared by all instances of a `for` goal).
    pub span: Span,
    /// Span of the goal's atom.
    pub atom_span: Span,
}

#[derive(Clone, Debug)]
pub struct Task {
    pub name: String,
    pub goals: Vec<Goal>,
    pub span: Span,
}

/// Everything a file (and the modules it uses) declares, resolved and type-checked.
#[derive(Clone, Debug, Default)]
pub struct Model {
    pub types: Vec<TypeDef>,
    pub entities: Vec<EntityDef>,
    pub conditions: Vec<ConditionDef>,
    pub skills: Vec<SkillDef>,
    pub tasks: Vec<Task>,
}

impl Model {
    pub fn ty(&self, id: TypeId) -> &TypeDef {
        &self.types[id.index()]
    }
    pub fn entity(&self, id: EntityId) -> &EntityDef {
        &self.entities[id.index()]
    }
    pub fn condition(&self, id: ConditionId) -> &ConditionDef {
        &self.conditions[id.index()]
    }
    pub fn skill(&self, id: SkillId) -> &SkillDef {
        &self.skills[id.index()]
    }

    pub fn maybe_type(&self, name: &str) -> Option<TypeId> {
        self.types.iter().position(|t| t.name == name).map(|i| TypeId(i as u32))
    }
    pub fn maybe_entity(&self, name: &str) -> Option<EntityId> {
        self.entities.iter().position(|e| e.name == name).map(|i| EntityId(i as u32))
    }
    pub fn maybe_condition(&self, name: &str) -> Option<ConditionId> {
        self.conditions.iter().position(|c| c.name == name).map(|i| ConditionId(i as u32))
    }
    pub fn maybe_skill(&self, name: &str) -> Option<SkillId> {
        self.skills.iter().position(|s| s.name == name).map(|i| SkillId(i as u32))
    }
    pub fn maybe_task(&self, name: &str) -> Option<&Task> {
        self.tasks.iter().find(|t| t.name == name)
    }

    /// `sub` is `sup` or (transitively) declared with `sup` as supertype.
    /// Bounded by the number of types, so a cycle (already reported) cannot hang it.
    pub fn is_subtype(&self, sub: TypeId, sup: TypeId) -> bool {
        let mut current = Some(sub);
        for _ in 0..=self.types.len() {
            match current {
                Some(t) if t == sup => return true,
                Some(t) => current = self.ty(t).supertype,
                None => return false,
            }
        }
        false
    }

    /// Entities whose type is `ty` or a subtype of it, in declaration order.
    pub fn entities_of(&self, ty: TypeId) -> impl Iterator<Item = EntityId> + '_ {
        self.entities
            .iter()
            .enumerate()
            .filter(move |(_, e)| self.is_subtype(e.ty, ty))
            .map(|(i, _)| EntityId(i as u32))
    }

    /// `ObjectAt(cube, delivery)`.
    pub fn atom_name(&self, atom: &GroundAtom) -> String {
        self.applied_name(&self.condition(atom.condition).name, &atom.args)
    }

    /// `MoveTo(cube)`.
    pub fn action_name(&self, action: &GroundAction) -> String {
        self.applied_name(&self.skill(action.skill).name, &action.args)
    }

    fn applied_name(&self, head: &str, args: &[EntityId]) -> String {
        if args.is_empty() {
            return head.to_string();
        }
        // Written into one buffer: names are built for every state and container of a lowering.
        let mut name = String::with_capacity(head.len() + 2 + args.len() * 12);
        name.push_str(head);
        name.push('(');
        for (i, &entity) in args.iter().enumerate() {
            if i > 0 {
                name.push_str(", ");
            }
            name.push_str(&self.entity(entity).name);
        }
        name.push(')');
        name
    }

    /// Instantiate a skill's pattern with ground arguments. `None` for a `_` argument.
    pub fn maybe_instantiate(&self, pattern: &AtomPattern, args: &[EntityId]) -> Option<GroundAtom> {
        let args = pattern
            .args
            .iter()
            .map(|arg| match *arg {
                PatternArg::Param(i) => args.get(i).copied(),
                PatternArg::Entity(e) => Some(e),
                PatternArg::Wildcard => None,
            })
            .collect::<Option<Vec<_>>>()?;
        Some(GroundAtom { condition: pattern.condition, args })
    }
}
