//! The one diagnostic type every stage produces, and the table of stable codes.
//!
//! Stages detect problems and return [`Diagnostic`]s; rendering (ariadne in the CLI,
//! lsp-types in the language server) happens once, at the edge.

use crate::span::Span;
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
        }
    }
}

macro_rules! codes {
    ($( $(#[$doc:meta])* $variant:ident = $name:literal, $sev:ident, $summary:literal; )*) => {
        /// Stable diagnostic codes. Each variant's doc shows input that triggers it.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code {
            $( $(#[$doc])* $variant, )*
        }

        impl Code {
            /// Every code, in the order of the README's table.
            pub const ALL: &'static [Code] = &[$(Code::$variant,)*];

            /// The kebab-case name users see, e.g. `chattering-order`.
            pub fn as_str(self) -> &'static str {
                match self { $(Code::$variant => $name,)* }
            }

            /// Severity unless an option (like `--allow chattering`) changes it.
            pub fn default_severity(self) -> Severity {
                match self { $(Code::$variant => Severity::$sev,)* }
            }

            /// One sentence for the README's table of codes.
            pub fn summary(self) -> &'static str {
                match self { $(Code::$variant => $summary,)* }
            }

            pub fn maybe_from_str(name: &str) -> Option<Code> {
                match name { $($name => Some(Code::$variant),)* _ => None }
            }
        }
    };
}

codes! {
    /// ```text
    /// skill Pick € { }
    ///            ^ not a character of the language
    /// ```
    InvalidCharacter = "invalid-character", Error, "A character that is not part of the language.";
    /// ```text
    /// /* never closed
    /// skill Pick { }
    /// ```
    UnclosedComment = "unclosed-comment", Error, "A block comment `/*` without its closing `*/`.";
    /// ```text
    /// skill Pick(o Object) { }
    ///              ^ expected ':'
    /// ```
    SyntaxError = "syntax-error", Error, "The text does not follow the grammar; parsing recovers at the next item.";
    /// ```text
    /// use vision
    ///     ^^^^^^ no module named `vision`
    /// ```
    UnknownModule = "unknown-module", Error, "`use` names a module that does not exist.";
    /// ```text
    /// entity cube: Objct
    ///              ^^^^^ no type named `Objct`
    /// ```
    UnknownType = "unknown-type", Error, "A type name that is not declared.";
    /// ```text
    /// skill Pick(o: Object) { post Holding(o) }
    ///                              ^^^^^^^ no condition named `Holding`
    /// ```
    UnknownCondition = "unknown-condition", Error, "An atom names a condition that is not declared.";
    /// ```text
    /// task T { goal ObjectAt(cube, kitchen) }
    ///                              ^^^^^^^ no entity or parameter named `kitchen`
    /// ```
    UnknownName = "unknown-name", Error, "An argument is neither a parameter, a `for` variable nor an entity.";
    /// ```text
    /// condition Found(o: Object)
    /// condition Found(o: Object)   // defined twice
    /// ```
    DuplicateDefinition = "duplicate-definition", Error, "Two declarations (or two parameters) share a name.";
    /// ```text
    /// condition InHand(o: Object)
    /// task T { goal InHand(cube, delivery) }   // 2 arguments, 1 expected
    /// ```
    WrongArity = "wrong-arity", Error, "An atom has a different number of arguments than its condition.";
    /// ```text
    /// entity delivery: Location
    /// task T { goal InHand(delivery) }   // InHand expects an Object
    /// ```
    TypeMismatch = "type-mismatch", Error, "An argument's type is not the parameter's type or a subtype of it.";
    /// ```text
    /// type A: B
    /// type B: A
    /// ```
    TypeCycle = "type-cycle", Error, "Supertypes form a cycle.";
    /// ```text
    /// skill Pick(o: Object) { pre RobotAt(_) }
    ///                                     ^ `_` is only allowed in `del`
    /// ```
    WildcardOutsideDel = "wildcard-outside-del", Error, "`_` used outside a `del` clause.";
    /// ```text
    /// skill Wave(o: Object) { post Waved }
    ///            ^ `o` is bound by no `post` atom
    /// ```
    UnboundParameter = "unbound-parameter", Error, "A skill parameter that no `post` atom binds, so achieving a goal cannot choose it.";
    /// ```text
    /// skill Pick { cost 1 cost 2 }
    ///                     ^^^^^^ second `cost`
    /// ```
    DuplicateClause = "duplicate-clause", Error, "A skill declares `cost`, `retry`, `backoff` or `timeout` more than once.";
    /// ```text
    /// skill MoveTo(target: Location) { post RobotAt(target)  timeout 30 }
    ///                                                                ^^ `30` what? write `30s`
    /// ```
    InvalidDuration = "invalid-duration", Error, "A `backoff` or `timeout` value without a unit, with an unknown unit, or finer than a millisecond.";
    /// ```text
    /// skill Pick(o: Object) { post InHand(o)  retry -1 }
    /// ```
    NegativeValue = "negative-value", Error, "A `retry`, `backoff` or `timeout` value below zero.";
    /// ```text
    /// skill Pick(o: Object) { post InHand(o)  timeout 0s }   // every attempt would fail at once
    /// ```
    ZeroTimeout = "zero-timeout", Error, "`timeout 0s`: every attempt would be cancelled as it starts.";
    /// ```text
    /// skill Pick(o: Object) { post InHand(o)  retry 1.5 }
    /// ```
    InvalidRetryCount = "invalid-retry-count", Error, "`retry` takes a whole number of extra attempts (0 to 1000), without a unit.";
    /// ```text
    /// skill Pick(o: Object) { post InHand(o)  backoff 1s }   // no `retry`: nothing waits
    /// ```
    BackoffWithoutRetry = "backoff-without-retry", Warning, "`backoff` without `retry` has no effect: a skill without `retry` is restarted on the next tick, as before.";
    /// ```text
    /// task A { goal BatteryOk }
    /// task B { goal BatteryOk }   // `compile`/`run` need to know which task
    /// ```
    AmbiguousTask = "ambiguous-task", Error, "The file has several tasks and the command needs one: pass `--task NAME`.";
    /// ```text
    /// use moma
    /// entity cube: Object     // no `task` to compile
    /// ```
    MissingTask = "missing-task", Error, "`compile` or `run` was given a file without a task (or `--task` names none).";
    /// ```text
    /// skill Fly { post Flying }
    /// task T { goal ObjectAt(cube, moon) }   // nothing has ObjectAt in its post
    /// ```
    NoAchiever = "no-achiever", Error, "A goal (or a pre-condition of a needed skill) that no skill achieves.";
    /// ```text
    /// skill A { pre Q  post P }
    /// skill B { pre P  post Q }   // expanding P needs Q needs P
    /// ```
    ExpansionCycle = "expansion-cycle", Error, "Backchaining a goal comes back to a condition it is already expanding.";
    /// ```text
    /// skill Scan { pre LightsOn  post Found(cube) }   // nothing achieves LightsOn
    /// ```
    UnachievedPrecondition = "unachieved-precondition", Warning, "A pre-condition no skill achieves: it stays a plain check in the tree.";
    /// ```text
    /// skill Place(o: Object, at: Location) { pre RobotAt(at), InHand(o) ... }
    ///                         achieving InHand(o) moves the robot away from `at`
    /// ```
    ChatteringOrder = "chattering-order", Error, "Achieving a later condition undoes an earlier one: the robot would chatter. A conflict-free order is offered.";
    /// ```text
    /// skill X { pre P, Q ... }   // achieving P undoes Q and achieving Q undoes P
    /// ```
    ChatteringCycle = "chattering-cycle", Error, "Every order of a sequence has a conflict: no reordering avoids chattering.";
    /// ```text
    /// goal ObjectAt(o, delivery) for o: Object   // a million entities
    /// ```
    ExpansionLimit = "expansion-limit", Error, "The generated tree would exceed the compiler's size or depth limit.";
    /// ```text
    /// condition Waved      // never used
    /// ```
    UnusedDeclaration = "unused-declaration", Warning, "A type, entity, condition or skill that nothing uses.";
    /// ```text
    /// type Box: Object
    /// task T { goal InHand(b) for b: Box }   // no entity of type Box
    /// ```
    EmptyExpansion = "empty-expansion", Warning, "A `for` goal over a type with no entities expands to nothing.";
    /// ```text
    /// skill Teleport(o: Object, at: Location) { post ObjectAt(o, at) }
    ///       ^^^^^^^^ the lab has no implementation of skill `Teleport` (`policyc run`)
    /// ```
    UnimplementedSkill = "unimplemented-skill", Error, "`run`/`batch`: the world implements no skill of this name; nothing runs.";
    /// ```text
    /// condition Holding(o: Object)
    ///           ^^^^^^^ the lab has no implementation of condition `Holding` (`policyc run`)
    /// ```
    UnimplementedCondition = "unimplemented-condition", Error, "`run`/`batch`: the world implements no condition of this name; nothing runs.";
    /// ```text
    /// skill Pick(o: Object, at: Location) { ... }
    ///       ^^^^ the lab's `Pick` takes (o: Object); this policy declares `Pick(o: Object, at: Location)`
    /// ```
    ImplementationArityMismatch = "implementation-arity-mismatch", Error, "`run`/`batch`: the world implements the skill or condition with another number of parameters.";
    /// ```text
    /// skill Pick(o: Location) { ... }
    ///          ^^^^^^^^^^^ the lab's `Pick` takes (o: Object)
    /// ```
    ImplementationKindMismatch = "implementation-kind-mismatch", Error, "`run`/`batch`: a parameter's type, or an entity passed to it, is not of the kind the world's implementation takes.";
}

impl std::fmt::Display for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for Code {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

/// A span with a message, shown under the source.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

/// One text replacement, by byte span.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Edit {
    pub span: Span,
    pub replacement: String,
}

/// A machine-applicable fix (a CLI help line, an editor quick fix).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Fix {
    pub message: String,
    pub edits: Vec<Edit>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Diagnostic {
    pub code: Code,
    pub severity: Severity,
    pub message: String,
    /// Where the problem is; its message may be empty.
    pub primary: Label,
    /// Other places that explain it (the first definition of a duplicate, a conflicting atom).
    pub labels: Vec<Label>,
    /// Extra lines after the snippet, e.g. the chain of a chattering conflict.
    pub notes: Vec<String>,
    pub help: Option<String>,
    pub fix: Option<Fix>,
}

impl Diagnostic {
    /// A diagnostic with the code's default severity.
    pub fn new(code: Code, message: impl Into<String>, span: Span) -> Diagnostic {
        Diagnostic {
            code,
            severity: code.default_severity(),
            message: message.into(),
            primary: Label { span, message: String::new() },
            labels: Vec::new(),
            notes: Vec::new(),
            help: None,
            fix: None,
        }
    }

    pub fn with_primary_message(mut self, message: impl Into<String>) -> Self {
        self.primary.message = message.into();
        self
    }

    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Self {
        self.labels.push(Label { span, message: message.into() });
        self
    }

    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }

    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    pub fn with_fix(mut self, fix: Fix) -> Self {
        self.fix = Some(fix);
        self
    }

    pub fn with_severity(mut self, severity: Severity) -> Self {
        self.severity = severity;
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// Sort diagnostics by file and position so output is stable whatever order stages ran in.
pub fn sort_diagnostics(diagnostics: &mut [Diagnostic]) {
    diagnostics.sort_by(|a, b| {
        (a.primary.span.file, a.primary.span.start, a.primary.span.end, a.code).cmp(&(
            b.primary.span.file,
            b.primary.span.start,
            b.primary.span.end,
            b.code,
        ))
    });
}
