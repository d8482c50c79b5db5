//! The BT target as a Python module for py_trees 2.x (`--emit py-trees`).
//!
//! The module defines `create_tree(skills, conditions)`, which returns a
//! `py_trees.trees.BehaviourTree` with exactly policyc's reactive structure:
//!
//! - a Sequence is `py_trees.composites.Sequence(name="Sequence", memory=False)`, a Fallback
//!   `py_trees.composites.Selector(name="Fallback", memory=False)` — memoryless, so every tick
//!   starts at the root and re-checks every condition, as policyc's BT executor does;
//! - a condition leaf is the module's `Condition` behaviour named `RobotAt(cube)`: each tick it
//!   calls `conditions["RobotAt"]("cube")` and returns SUCCESS when the result is true, FAILURE
//!   otherwise;
//! - an action leaf is the behaviour `skills["MoveTo"]("cube")` returns, renamed `MoveTo(cube)`
//!   (the node labels of `--emit text`). Entities are passed as their names (strings), in the
//!   declared parameter order; the factory is called once per action node, in pre-order.
//!
//! Names are only ever string literals (dictionary keys, arguments, labels): a skill called
//! `class` or an entity called `None` needs no mangling, and the only Python identifiers in the
//! file are the module's own.
//!
//! # Layout
//! A docstring (what it is, how to use it, the factories it needs), then `TASK`, `SKILLS` and
//! `CONDITIONS` (every skill and condition the tree uses, name → parameter names, sorted), then
//! `TREE`: the tree as data, one node per line in pre-order, indented by depth —
//! `(parent, kind, label, …)` where `parent` is the index of an earlier line (-1 for the root).
//! `create_tree` builds the behaviours from it in a loop, so a tree of any depth or size gives a
//! flat file (no nested expressions for Python's parser to overflow on).
//!
//! # Decorators (README "py_trees")
//! A skill's decorators become parent lines of its action, outermost first, as in `--emit text`:
//! - `timeout D` is `py_trees.decorators.Timeout(name="Timeout(D)", duration=D in seconds)`;
//! - `retry N` is `py_trees.decorators.Retry(name="Retry(N)", num_failures=N + 1)`: 1 + N attempts,
//!   the next one on the tick after a failure, as in policyc;
//! - `backoff D` (with `retry N ≥ 1`): py_trees has no backoff, so the retry is the module's
//!   `RetryWithBackoff` (py_trees' `Retry`, noting when an attempt failed) over
//!   `Sequence(name="Attempt", memory=True)` of the module's `Backoff(D)` behaviour and the
//!   attempt: Backoff succeeds at once on an activation's first attempt and, after a failure,
//!   returns RUNNING until D has passed on `time.monotonic()` (py_trees' Timeout's clock) since
//!   the failure. Nothing runs while it waits, and the next attempt starts in the tick the wait
//!   ends, as in policyc.
//!
//! Differences from policyc's semantics that remain (py_trees' own nodes): its `Timeout` ticks
//! the attempt first and fails only once the clock is strictly past the deadline (an attempt
//! policyc cancels in the tick its timeout is reached gets that tick and one more), and its
//! `Retry` starts over on the next tick that reaches it after the last attempt failed, where
//! policyc keeps the skill failed (and ends the run when the root fails through it). Like
//! BT.CPP, py_trees' reactive composites tick the child they switch to before they stop the one
//! that was running: the new behaviour's `initialise` runs before the old one's
//! `terminate(INVALID)`, where policyc's runtime cancels first.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::bt::{Bt, NodeId, NodeKind};
use crate::model::{format_duration_ms, EntityId, Model, ParamDef};

/// `"…"`: `text` as a Python string literal (double quotes; backslash, quote and every control
/// or line-separating character escaped, everything else kept as UTF-8).
fn py_str(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() || c == '\u{2028}' || c == '\u{2029}' => {
                let code = c as u32;
                if code <= 0xff {
                    let _ = write!(out, "\\x{code:02x}");
                } else {
                    let _ = write!(out, "\\u{code:04x}");
                }
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// `("cube", "delivery")`: a Python tuple of strings (`()` when empty, `("cube",)` for one).
fn py_tuple(items: &[String]) -> String {
    match items {
        [] => "()".to_string(),
        [one] => format!("({},)", py_str(one)),
        _ => format!("({})", items.iter().map(|item| py_str(item)).collect::<Vec<_>>().join(", ")),
    }
}

/// Milliseconds as an exact Python float literal of seconds: `60.0`, `1.5`, `0.03`.
fn py_seconds(ms: u64) -> String {
    let (whole, fraction) = (ms / 1000, ms % 1000);
    if fraction == 0 {
        return format!("{whole}.0");
    }
    let digits = format!("{fraction:03}");
    format!("{whole}.{}", digits.trim_end_matches('0'))
}

/// Text safe inside a `"""` docstring: names are identifiers, but escape anyway.
fn doc_safe(text: &str) -> String {
    py_str(text).trim_matches('"').to_string()
}

/// `MoveTo(target)`: a declaration's signature in the docstring and the error messages.
fn signature(name: &str, params: &[ParamDef]) -> String {
    let params: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
    format!("{name}({})", params.join(", "))
}

/// Python's keywords: names a generated identifier must not be.
const PYTHON_KEYWORDS: &[&str] = &[
    "False", "None", "True", "and", "as", "assert", "async", "await", "break", "class", "continue", "def",
    "del", "elif", "else", "except", "finally", "for", "from", "global", "if", "import", "in", "is",
    "lambda", "nonlocal", "not", "or", "pass", "raise", "return", "try", "while", "with", "yield",
];

/// `lambda target:` / `lambda o, at:` / `lambda:`, for the usage example: the parameter names
/// (policyc's names are Unicode identifiers, as Python's are), or `arg0, arg1, …` when one is a
/// Python keyword.
fn lambda_head(params: &[ParamDef]) -> String {
    if params.is_empty() {
        return "lambda:".to_string();
    }
    let plain = params.iter().all(|p| {
        let mut chars = p.name.chars();
        !PYTHON_KEYWORDS.contains(&p.name.as_str())
            && chars.next().is_some_and(|c| c == '_' || c.is_alphabetic())
            && chars.all(|c| c == '_' || c.is_alphanumeric())
    });
    let names: Vec<String> = if plain {
        params.iter().map(|p| p.name.clone()).collect()
    } else {
        (0..params.len()).map(|i| format!("arg{i}")).collect()
    };
    format!("lambda {}:", names.join(", "))
}

/// One line of `TREE`.
struct Row {
    parent: Option<usize>,
    depth: usize,
    /// `"sequence", "Sequence"` and so on: the kind, the label, then the kind's fields.
    fields: String,
}

/// The skill's decorators as rows above its action, outermost first (retry, then timeout).
fn decorator_rows(model: &Model, skill: crate::model::SkillId) -> Vec<String> {
    let decorators = &model.skill(skill).decorators;
    let mut rows = Vec::new();
    if decorators.is_plain() {
        return rows;
    }
    if let Some(retry) = decorators.retry {
        let (label, backoff, backoff_label) = match decorators.backoff_ms {
            0 => (format!("Retry({retry})"), "0.0".to_string(), "None".to_string()),
            ms => (
                format!("Retry({retry}, backoff {})", format_duration_ms(ms)),
                py_seconds(ms),
                py_str(&format!("Backoff({})", format_duration_ms(ms))),
            ),
        };
        rows.push(format!("\"retry\", {}, {retry}, {backoff}, {backoff_label}", py_str(&label)));
    }
    if let Some(timeout) = decorators.timeout_ms {
        let label = format!("Timeout({})", format_duration_ms(timeout));
        rows.push(format!("\"timeout\", {}, {}", py_str(&label), py_seconds(timeout)));
    }
    rows
}

fn entity_names(model: &Model, args: &[EntityId]) -> Vec<String> {
    args.iter().map(|&arg| model.entity(arg).name.clone()).collect()
}

/// The rows of `TREE`, in pre-order, by explicit stack (a deep tree cannot overflow the stack).
fn rows(model: &Model, bt: &Bt) -> Vec<Row> {
    let mut rows: Vec<Row> = Vec::with_capacity(bt.len());
    if bt.is_empty() {
        // An empty policy succeeds at once: an empty Sequence does too.
        rows.push(Row { parent: None, depth: 0, fields: "\"sequence\", \"Sequence\"".to_string() });
        return rows;
    }
    // (node, depth, the row of its parent).
    let mut stack: Vec<(NodeId, usize, Option<usize>)> = vec![(Bt::ROOT, 0, None)];
    while let Some((id, depth, parent)) = stack.pop() {
        let node = bt.node(id);
        let (mut depth, mut parent) = (depth, parent);
        let fields = match &node.kind {
            NodeKind::Sequence => "\"sequence\", \"Sequence\"".to_string(),
            NodeKind::Fallback => "\"fallback\", \"Fallback\"".to_string(),
            NodeKind::Condition(atom) => format!(
                "\"condition\", {}, {}, {}",
                py_str(&model.atom_name(atom)),
                py_str(&model.condition(atom.condition).name),
                py_tuple(&entity_names(model, &atom.args))
            ),
            NodeKind::Action(action) => {
                for fields in decorator_rows(model, action.skill) {
                    rows.push(Row { parent, depth, fields });
                    parent = Some(rows.len() - 1);
                    depth += 1;
                }
                format!(
                    "\"action\", {}, {}, {}",
                    py_str(&model.action_name(action)),
                    py_str(&model.skill(action.skill).name),
                    py_tuple(&entity_names(model, &action.args))
                )
            }
        };
        rows.push(Row { parent, depth, fields });
        let row = rows.len() - 1;
        for &child in node.children.iter().rev() {
            stack.push((child, depth + 1, Some(row)));
        }
    }
    rows
}

/// A skill or condition the tree uses: its parameters and (skills) its decorator clauses.
struct Used<'m> {
    params: &'m [ParamDef],
    clauses: String,
}

/// The skills and conditions the tree uses, each sorted by name.
fn used<'m>(model: &'m Model, bt: &Bt) -> (BTreeMap<&'m str, Used<'m>>, BTreeMap<&'m str, Used<'m>>) {
    let mut skills = BTreeMap::new();
    let mut conditions = BTreeMap::new();
    for node in &bt.nodes {
        match &node.kind {
            NodeKind::Action(action) => {
                let skill = model.skill(action.skill);
                skills.entry(skill.name.as_str()).or_insert_with(|| {
                    let d = &skill.decorators;
                    let mut clauses = Vec::new();
                    if let Some(retry) = d.retry {
                        clauses.push(format!("retry {retry}"));
                        if d.backoff_ms > 0 {
                            clauses.push(format!("backoff {}", format_duration_ms(d.backoff_ms)));
                        }
                    }
                    if let Some(timeout) = d.timeout_ms {
                        clauses.push(format!("timeout {}", format_duration_ms(timeout)));
                    }
                    Used { params: &skill.params, clauses: clauses.join(", ") }
                });
            }
            NodeKind::Condition(atom) => {
                let condition = model.condition(atom.condition);
                conditions
                    .entry(condition.name.as_str())
                    .or_insert_with(|| Used { params: &condition.params, clauses: String::new() });
            }
            NodeKind::Sequence | NodeKind::Fallback => {}
        }
    }
    (skills, conditions)
}

fn param_names(params: &[ParamDef]) -> Vec<String> {
    params.iter().map(|p| p.name.clone()).collect()
}

/// The module for `bt` (see the module documentation). Deterministic: the same tree gives the
/// same bytes.
pub fn module(model: &Model, bt: &Bt) -> String {
    let (skills, conditions) = used(model, bt);
    let rows = rows(model, bt);
    let mut out = String::with_capacity(4096 + rows.len() * 80);

    // The docstring: what it is, how to use it, what it needs.
    let _ = writeln!(
        out,
        "\"\"\"Task `{}` of a policyc policy as a py_trees behaviour tree.",
        doc_safe(&bt.task)
    );
    out.push_str(DOC_USAGE);
    for (name, skill) in &skills {
        let _ =
            writeln!(out, "            \"{}\": {} MySkill(...),", doc_safe(name), lambda_head(skill.params));
    }
    out.push_str("        },\n        conditions={\n");
    for (name, condition) in &conditions {
        let _ = writeln!(
            out,
            "            \"{}\": {} robot.holds(...),",
            doc_safe(name),
            lambda_head(condition.params)
        );
    }
    out.push_str("        },\n    )\n    tree.tick()  # once per control period\n\nSkills it runs:\n");
    if skills.is_empty() {
        out.push_str("    (none)\n");
    }
    for (name, skill) in &skills {
        let head = doc_safe(&signature(name, skill.params));
        if skill.clauses.is_empty() {
            let _ = writeln!(out, "    {head}");
        } else {
            let _ = writeln!(out, "    {head}  ({})", skill.clauses);
        }
    }
    out.push_str("Conditions it checks:\n");
    if conditions.is_empty() {
        out.push_str("    (none)\n");
    }
    for (name, condition) in &conditions {
        let _ = writeln!(out, "    {}", doc_safe(&signature(name, condition.params)));
    }
    out.push_str(DOC_DECORATORS);

    let _ = writeln!(out, "TASK = {}", py_str(&bt.task));
    out.push_str(
        "\n# Every skill and condition the tree uses: name -> parameter names (the arguments' order).\n",
    );
    out.push_str("SKILLS = {\n");
    for (name, skill) in &skills {
        let _ = writeln!(out, "    {}: {},", py_str(name), py_tuple(&param_names(skill.params)));
    }
    out.push_str("}\nCONDITIONS = {\n");
    for (name, condition) in &conditions {
        let _ = writeln!(out, "    {}: {},", py_str(name), py_tuple(&param_names(condition.params)));
    }
    out.push_str("}\n");
    out.push_str(TREE_COMMENT);
    for row in &rows {
        let parent = row.parent.map_or(-1, |p| p as i64);
        let _ = writeln!(out, "    {}({parent}, {}),", "    ".repeat(row.depth), row.fields);
    }
    out.push_str(")\n");
    out.push_str(RUNTIME);
    out
}

/// The docstring after its first line, up to the factories of the usage example.
const DOC_USAGE: &str = "
Generated by `policyc compile FILE --target bt --emit py-trees`: do not edit, compile again.
Needs py_trees 2.x (`pip install 'py_trees>=2.2,<3'`).

`create_tree(skills, conditions)` returns a `py_trees.trees.BehaviourTree` with policyc's
reactive structure: memoryless (`memory=False`) Sequences and Selectors (policyc's Fallbacks),
so every tick starts at the root and checks the conditions again. `skills` maps a skill name to
a factory `f(*args) -> py_trees.behaviour.Behaviour`, called once per action node (return a new
behaviour each time; it is renamed to policyc's label, `MoveTo(cube)`); `conditions` maps a
condition name to `f(*args) -> bool`, called at every tick that reaches one of its nodes.
Arguments are entity names (strings), in the declared parameter order. A skill behaviour starts
in `initialise`, reports RUNNING/SUCCESS/FAILURE from `update`, and is cancelled by
`terminate(py_trees.common.Status.INVALID)` while RUNNING (py_trees ticks the newly chosen child
before it stops the old one).

    import py_trees
    import this_module

    tree = this_module.create_tree(
        skills={
";

/// The end of the docstring and the imports.
const DOC_DECORATORS: &str = "
Decorators: `retry N` is py_trees.decorators.Retry(num_failures=N + 1), `timeout D` is
py_trees.decorators.Timeout(duration=D), `backoff D` is this module's Backoff behaviour before
each retry (on time.monotonic(), the clock of py_trees' Timeout). Where py_trees' decorators
differ from policyc's semantics: policyc's README, section \"py_trees\".
\"\"\"

import time

import py_trees

";

/// The comment and opening of `TREE`.
const TREE_COMMENT: &str = "
# The tree in pre-order, one node per line, indented by depth: (parent, kind, label, ...), where
# parent is the index of an earlier line (-1 for the root) and the kind's fields follow:
#   \"sequence\" / \"fallback\"                       Sequence / Selector, memory=False
#   \"condition\", name, arguments                  Condition(label, conditions[name], arguments)
#   \"action\", name, arguments                     skills[name](*arguments), renamed label
#   \"retry\", retries, backoff seconds, wait label  Retry(num_failures=retries + 1) of the next line
#   \"timeout\", seconds                            Timeout(duration=seconds) of the next line
TREE = (
";

/// The module's fixed part: the leaf and decorator classes, and `create_tree`.
const RUNTIME: &str = r#"

class Condition(py_trees.behaviour.Behaviour):
    """A condition leaf: SUCCESS when `function(*arguments)` is true at this tick, else FAILURE."""

    def __init__(self, name, function, arguments):
        super().__init__(name=name)
        self.function = function
        self.arguments = arguments

    def update(self):
        if self.function(*self.arguments):
            return py_trees.common.Status.SUCCESS
        return py_trees.common.Status.FAILURE


class RetryWithBackoff(py_trees.decorators.Retry):
    """py_trees' Retry that also notes when an attempt failed, for the Backoff before the next."""

    def __init__(self, name, child, num_failures):
        super().__init__(name=name, child=child, num_failures=num_failures)
        self.failed_at = None

    def initialise(self):
        super().initialise()
        self.failed_at = None

    def update(self):
        if self.decorated.status == py_trees.common.Status.FAILURE:
            self.failed_at = time.monotonic()
        return super().update()


class Backoff(py_trees.behaviour.Behaviour):
    """The wait before a retry: SUCCESS at once on an activation's first attempt; after a failed
    attempt RUNNING until `seconds` have passed on time.monotonic() since the failure."""

    def __init__(self, name, seconds):
        super().__init__(name=name)
        self.seconds = seconds
        self.retry = None

    def update(self):
        failed_at = None if self.retry is None else self.retry.failed_at
        # The slack of policyc's runtime: a wait of whole ticks ends on its tick.
        if failed_at is None or time.monotonic() + 1e-9 >= failed_at + self.seconds:
            return py_trees.common.Status.SUCCESS
        return py_trees.common.Status.RUNNING


def _signature(name, params):
    return name + "(" + ", ".join(params) + ")"


def create_tree(skills, conditions):
    """The task's tree: a py_trees.trees.BehaviourTree (see the module's docstring).

    Raises ValueError when a factory is missing or returns a behaviour already in the tree, and
    TypeError when a factory is not callable or returns something that is not a behaviour."""
    missing = ["skill " + _signature(name, params) for name, params in SKILLS.items() if name not in skills]
    missing += [
        "condition " + _signature(name, params) for name, params in CONDITIONS.items() if name not in conditions
    ]
    if missing:
        raise ValueError("create_tree: no factory for " + ", ".join(missing))
    for kind, table in (("skill", skills), ("condition", conditions)):
        for name in SKILLS if kind == "skill" else CONDITIONS:
            if not callable(table[name]):
                raise TypeError(f"create_tree: the {kind} factory for {name!r} is not callable")
    nodes = [None] * len(TREE)
    children = [[] for _ in TREE]
    labels = {}
    # Leaves first, in pre-order: the factories are called in the tree's order.
    for index, (parent, kind, label, *fields) in enumerate(TREE):
        if parent >= 0:
            children[parent].append(index)
        if kind == "condition":
            name, arguments = fields
            nodes[index] = Condition(label, conditions[name], arguments)
        elif kind == "action":
            name, arguments = fields
            behaviour = skills[name](*arguments)
            if not isinstance(behaviour, py_trees.behaviour.Behaviour):
                call = f"skills[{name!r}](" + ", ".join(repr(argument) for argument in arguments) + ")"
                raise TypeError(
                    f"create_tree: {call} returned {type(behaviour).__name__}, not a py_trees.behaviour.Behaviour"
                )
            if id(behaviour) in labels:
                raise ValueError(
                    f"create_tree: skills[{name!r}] returned for {label} a behaviour already in the tree "
                    f"(as {labels[id(behaviour)]}): return a new behaviour per call"
                )
            labels[id(behaviour)] = label
            behaviour.name = label
            nodes[index] = behaviour
    # Then the inner nodes, children before parents.
    for index in range(len(TREE) - 1, -1, -1):
        parent, kind, label, *fields = TREE[index]
        below = [nodes[child] for child in children[index]]
        if kind == "sequence":
            nodes[index] = py_trees.composites.Sequence(name=label, memory=False, children=below)
        elif kind == "fallback":
            nodes[index] = py_trees.composites.Selector(name=label, memory=False, children=below)
        elif kind == "timeout":
            (seconds,) = fields
            nodes[index] = py_trees.decorators.Timeout(name=label, child=below[0], duration=seconds)
        elif kind == "retry":
            retries, seconds, wait_label = fields
            if retries > 0 and seconds > 0:
                backoff = Backoff(wait_label, seconds)
                attempt = py_trees.composites.Sequence(name="Attempt", memory=True, children=[backoff, below[0]])
                nodes[index] = RetryWithBackoff(name=label, child=attempt, num_failures=retries + 1)
                backoff.retry = nodes[index]
            else:
                nodes[index] = py_trees.decorators.Retry(name=label, child=below[0], num_failures=retries + 1)
    return py_trees.trees.BehaviourTree(nodes[0])
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_string_literals_escape_what_python_would_misread() {
        assert_eq!(py_str("MoveTo(cube)"), "\"MoveTo(cube)\"");
        assert_eq!(py_str("a\"b\\c"), "\"a\\\"b\\\\c\"");
        assert_eq!(py_str("x\ny\u{0}z\u{85}\u{2028}"), "\"x\\ny\\x00z\\x85\\u2028\"");
        assert_eq!(py_str("Größe"), "\"Größe\"");
    }

    #[test]
    fn tuples_and_seconds_are_python_literals() {
        assert_eq!(py_tuple(&[]), "()");
        assert_eq!(py_tuple(&["cube".to_string()]), "(\"cube\",)");
        assert_eq!(py_tuple(&["o".to_string(), "at".to_string()]), "(\"o\", \"at\")");
        assert_eq!(py_seconds(60_000), "60.0");
        assert_eq!(py_seconds(1_500), "1.5");
        assert_eq!(py_seconds(30), "0.03");
        assert_eq!(py_seconds(1), "0.001");
        assert_eq!(py_seconds(0), "0.0");
    }
}
