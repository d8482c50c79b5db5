//! The syntax tree of a `.pol` file, exactly as written (names unresolved), with byte spans.
//!
//! Broken input still yields a tree: an item the parser could not read becomes
//! [`Item::Error`] and the valid items around it are kept, so later stages can check them.

use crate::span::Span;

/// A name as written. Names up to 24 bytes are stored inline (no allocation).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ident {
    pub name: compact_str::CompactString,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct File {
    pub items: Vec<Item>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Item {
    Use(UseDecl),
    Type(TypeDecl),
    Entity(EntityDecl),
    Condition(ConditionDecl),
    Skill(SkillDecl),
    Task(TaskDecl),
    /// Input the parser skipped while recovering; a diagnostic was reported for it.
    Error(Span),
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Use(d) => d.span,
            Item::Type(d) => d.span,
            Item::Entity(d) => d.span,
            Item::Condition(d) => d.span,
            Item::Skill(d) => d.span,
            Item::Task(d) => d.span,
            Item::Error(span) => *span,
        }
    }
}

/// `use moma`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UseDecl {
    pub module: Ident,
    pub span: Span,
}

/// `type Object: Location`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TypeDecl {
    pub name: Ident,
    pub supertype: Option<Ident>,
    pub span: Span,
}

/// `entity cube1, cube2: Object`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EntityDecl {
    pub names: Vec<Ident>,
    pub ty: Ident,
    pub span: Span,
}

/// `name: Type` in a parameter list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Param {
    pub name: Ident,
    pub ty: Ident,
}

/// `condition RobotAt(target: Location) exclusive`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConditionDecl {
    pub name: Ident,
    pub params: Vec<Param>,
    /// Span of the `exclusive` keyword, if present.
    pub exclusive: Option<Span>,
    pub span: Span,
}

/// `skill Place(o: Object, at: Location) { pre ... post ... del ... cost 2 retry 1 timeout 30s }`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SkillDecl {
    pub name: Ident,
    pub params: Vec<Param>,
    pub clauses: Vec<Clause>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ClauseKind {
    Pre,
    Post,
    Del,
}

impl ClauseKind {
    pub fn keyword(self) -> &'static str {
        match self {
            ClauseKind::Pre => "pre",
            ClauseKind::Post => "post",
            ClauseKind::Del => "del",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Clause {
    /// `pre a, b` / `post a` / `del a, b`; `span` covers keyword and atoms.
    Atoms { kind: ClauseKind, atoms: Vec<Atom>, span: Span },
    /// `cost 2` or `cost 1.5`; `text` is the number as written (the formatter keeps it).
    Cost { value: f64, text: String, span: Span },
    /// `retry 2`, `backoff 500ms`, `timeout 30s`: the value exactly as written (a sign, a
    /// number, a unit); the resolver checks it, so every bad value gets its own diagnostic.
    Decorator { kind: DecoratorKind, value: Quantity, span: Span },
}

/// The three clauses that wrap a skill's execution (README "Retry, backoff, timeout").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DecoratorKind {
    /// `retry N`: N more attempts after a failure.
    Retry,
    /// `backoff D`: wait D before each retry.
    Backoff,
    /// `timeout D`: an attempt running longer than D is cancelled and fails.
    Timeout,
}

impl DecoratorKind {
    pub fn keyword(self) -> &'static str {
        match self {
            DecoratorKind::Retry => "retry",
            DecoratorKind::Backoff => "backoff",
            DecoratorKind::Timeout => "timeout",
        }
    }
}

/// A value as written: `2`, `-1`, `500ms`, `1.5s`, `2h`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Quantity {
    /// Whether a `-` came first.
    pub negative: bool,
    /// The digits (`1.5`).
    pub number: String,
    /// The letters right after the digits (`ms`), if any.
    pub unit: Option<String>,
    pub span: Span,
}

// Costs are parsed from decimal literals, never NaN, so equality is total in practice.
impl Eq for Clause {}

impl Clause {
    pub fn span(&self) -> Span {
        match self {
            Clause::Atoms { span, .. } | Clause::Cost { span, .. } | Clause::Decorator { span, .. } => *span,
        }
    }
}

/// `task Fetch { goal ... always ... }`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskDecl {
    pub name: Ident,
    pub goals: Vec<Goal>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GoalKind {
    /// `always A`: must hold at all times, with priority over what follows.
    Always,
    /// `goal A`: to achieve, in order.
    Achieve,
}

impl GoalKind {
    pub fn keyword(self) -> &'static str {
        match self {
            GoalKind::Always => "always",
            GoalKind::Achieve => "goal",
        }
    }
}

/// `goal ObjectAt(o, delivery) for o: Object`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Goal {
    pub kind: GoalKind,
    pub atom: Atom,
    pub for_clause: Option<ForClause>,
    pub span: Span,
}

/// `for o: Object`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ForClause {
    pub var: Ident,
    pub ty: Ident,
    pub span: Span,
}

/// `ObjectAt(o, delivery)` or `BatteryOk`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Atom {
    pub name: Ident,
    pub args: Vec<Term>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Term {
    Name(Ident),
    /// `_`, meaningful only inside `del`.
    Wildcard(Span),
}

impl Term {
    pub fn span(&self) -> Span {
        match self {
            Term::Name(ident) => ident.span,
            Term::Wildcard(span) => *span,
        }
    }
}
