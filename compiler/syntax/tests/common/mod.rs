//! Helpers shared by the syntax tests and the parse benchmark: a generator of large valid
//! files and a span-erasing view of the AST for "same meaning" comparisons.

#![allow(dead_code)] // each test binary uses a different subset

use policyc_syntax::ast::{Atom, Clause, File, Goal, Item, Term};

/// A valid `.pol` file of about `lines` lines, shaped like real domains: types, entities,
/// conditions, multi-line skills with comments, and tasks. Deterministic.
pub fn generated_file(lines: usize) -> String {
    let mut out = String::with_capacity(lines * 24);
    out.push_str("// generated domain\nuse moma\n\ntype Place\ntype Thing: Place\n\n");
    let mut line_count = 6;
    let mut block = 0usize;
    while line_count < lines {
        let n = block;
        out.push_str(&format!(
            "entity thing{n}a, thing{n}b: Thing\n\
             condition At{n}(t: Thing, p: Place) exclusive\n\
             condition Held{n}(t: Thing)\n\
             \n\
             // Carry a thing of block {n} to a place.\n\
             skill Carry{n}(t: Thing, p: Place) {{\n    \
             pre  Held{n}(t), RobotAt(p)   /* must hold it first */\n    \
             post At{n}(t, p)\n    \
             del  Held{n}(t), ObjectAt(t, _)\n    \
             cost 1.5\n\
             }}\n\
             \n\
             task Deliver{n} {{\n    \
             always BatteryOk\n    \
             goal At{n}(thing{n}a, thing{n}b)\n    \
             goal Held{n}(t) for t: Thing\n\
             }}\n\n"
        ));
        line_count += 18;
        block += 1;
    }
    out
}

/// The AST without spans: what a file means, for comparing a file with its formatted form.
#[derive(Debug, PartialEq)]
pub enum Shape {
    Use(String),
    Type(String, Option<String>),
    Entity(Vec<String>, String),
    Condition(String, Vec<(String, String)>, bool),
    Skill(String, Vec<(String, String)>, Vec<ClauseShape>),
    Task(String, Vec<GoalShape>),
    Error,
}

#[derive(Debug, PartialEq)]
pub enum ClauseShape {
    Atoms(&'static str, Vec<AtomShape>),
    Cost(String),
    /// `retry`/`backoff`/`timeout` and the value as written (`-1`, `500ms`).
    Decorator(&'static str, String),
}

#[derive(Debug, PartialEq)]
pub struct AtomShape(pub String, pub Vec<Option<String>>);

#[derive(Debug, PartialEq)]
pub struct GoalShape(pub &'static str, pub AtomShape, pub Option<(String, String)>);

fn atom_shape(atom: &Atom) -> AtomShape {
    AtomShape(
        atom.name.name.to_string(),
        atom.args
            .iter()
            .map(|term| match term {
                Term::Name(ident) => Some(ident.name.to_string()),
                Term::Wildcard(_) => None,
            })
            .collect(),
    )
}

fn goal_shape(goal: &Goal) -> GoalShape {
    GoalShape(
        goal.kind.keyword(),
        atom_shape(&goal.atom),
        goal.for_clause.as_ref().map(|f| (f.var.name.to_string(), f.ty.name.to_string())),
    )
}

pub fn shape(file: &File) -> Vec<Shape> {
    file.items
        .iter()
        .map(|item| match item {
            Item::Use(d) => Shape::Use(d.module.name.to_string()),
            Item::Type(d) => {
                Shape::Type(d.name.name.to_string(), d.supertype.as_ref().map(|s| s.name.to_string()))
            }
            Item::Entity(d) => {
                Shape::Entity(d.names.iter().map(|n| n.name.to_string()).collect(), d.ty.name.to_string())
            }
            Item::Condition(d) => Shape::Condition(
                d.name.name.to_string(),
                d.params.iter().map(|p| (p.name.name.to_string(), p.ty.name.to_string())).collect(),
                d.exclusive.is_some(),
            ),
            Item::Skill(d) => Shape::Skill(
                d.name.name.to_string(),
                d.params.iter().map(|p| (p.name.name.to_string(), p.ty.name.to_string())).collect(),
                d.clauses
                    .iter()
                    .map(|clause| match clause {
                        Clause::Atoms { kind, atoms, .. } => {
                            ClauseShape::Atoms(kind.keyword(), atoms.iter().map(atom_shape).collect())
                        }
                        Clause::Cost { text, .. } => ClauseShape::Cost(text.clone()),
                        Clause::Decorator { kind, value, .. } => ClauseShape::Decorator(
                            kind.keyword(),
                            format!(
                                "{}{}{}",
                                if value.negative { "-" } else { "" },
                                value.number,
                                value.unit.as_deref().unwrap_or("")
                            ),
                        ),
                    })
                    .collect(),
            ),
            Item::Task(d) => Shape::Task(d.name.name.to_string(), d.goals.iter().map(goal_shape).collect()),
            Item::Error(_) => Shape::Error,
        })
        .collect()
}
