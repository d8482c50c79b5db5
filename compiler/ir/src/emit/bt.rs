//! Emitters of the BT target: text (py_trees-like), Graphviz dot, JSON, BehaviorTree.CPP v4 XML.
//!
//! Every emitter walks the tree with an explicit stack (no recursion, so a deep tree cannot
//! overflow the stack) and visits nodes in pre-order, children in order, so output is stable.
//!
//! # `text`
//! One node per line, four spaces of indentation per depth, nothing else:
//! `[-] Sequence`, `[o] Fallback`, `? RobotAt(cube)` (condition), `! MoveTo(cube)` (action).
//! A skill with `retry`/`timeout` gets its decorators as parent lines of its action, outermost
//! first: `[r] Retry(2, backoff 1s)` then `[t] Timeout(60s)`, the action one level deeper each.
//!
//! # `dot`
//! A Graphviz `digraph` named after the task; node `nI` is BT node I. Shapes by kind:
//! Sequence `box` ("→ Sequence"), Fallback `octagon` ("? Fallback"), Condition `ellipse`,
//! Action `box` with rounded corners, filled. Labels are escaped for dot strings. Decorators
//! are `hexagon` nodes `nI_retry` ("↻ Retry(2, backoff 1s)") and `nI_timeout` ("⏱ Timeout(60s)")
//! on the edge from the action's parent to action node `nI`.
//!
//! # `json`
//! One object (schema `policyc-bt/1`), keys always in this order:
//! ```text
//! {
//!   "schema": "policyc-bt/1",
//!   "task": "Fetch",                       // task name
//!   "root": 0,                             // id of the root node
//!   "goals": [                             // the task's goals, in priority order
//!     { "kind": "goal" | "always",
//!       "name": "ObjectAt", "args": ["cube", "delivery"],   // the ground goal atom
//!       "subtree": 0,                      // id of the node that achieves it
//!       "span": { "file": 0, "start": 105, "end": 134 } }   // the goal line in the source
//!   ],
//!   "nodes": [                             // every node, in pre-order; "id" = index
//!     { "id": 0,
//!       "kind": "Sequence" | "Fallback" | "Condition" | "Action",
//!       "name": "ObjectAt", "args": ["cube", "delivery"],   // Condition and Action only:
//!                                          //   condition / skill name and entity arguments
//!       "parent": null | 3,                // id of the parent node
//!       "children": [1, 2],                // ids of the children, in tick order
//!       "decorators": {"retry": 2, "backoff_ms": 1000, "timeout_ms": 60000},
//!                                          // Action only, and only for a skill with `retry` or
//!                                          //   `timeout`; a key is left out when its clause is
//!       "span": { "file": 0, "start": 110, "end": 134 } }   // byte span of the declaration
//!   ]                                      //   that produced the node (see `bt::BtNode::span`)
//! }
//! ```
//! `file` is the [`policyc_syntax::FileId`] index of the compilation's source map. The
//! `decorators` key keeps the schema `policyc-bt/1`: readers of policies without decorators see
//! no change.
//!
//! # `btcpp`
//! BehaviorTree.CPP v4 XML: `<root BTCPP_format="4" main_tree_to_execute="Task">`, one
//! `<BehaviorTree ID="…">` per task, `ReactiveSequence` / `ReactiveFallback` for the
//! memoryless composites, each condition and action as a node named by its ID whose attributes
//! are its parameters by name (`<RobotAt target="cube"/>`), and a `<TreeNodesModel>` that
//! declares every Action and Condition ID used, with one `<input_port>` per parameter, so
//! BT.CPP can load the file once the IDs are registered and Groot2 can open it.
//!
//! Names are BT.CPP's of [`super::btcpp_names`]: a skill, condition, task or parameter named
//! as BT.CPP cannot take it (a built-in node such as `Sleep`, a condition and a skill of the
//! same name, a task named like a node, a port `name`, `ID` or `_x`) is renamed
//! (`Sleep_Action`, `A_Condition`/`A_Action`, `Recharge_Task`, `arg_name`); the file then starts
//! with a comment listing the renamings, a renamed node's model entry carries
//! `<MetadataFields><Metadata policyc_name="Sleep"/></MetadataFields>`, and a renamed port the
//! parameter's name as its description. A file without such names is unchanged by this.
//!
//! A skill with decorators is wrapped in BT.CPP's own nodes (nothing more to register):
//! `timeout D` is `<Timeout msec="…">` around the action; `retry N` is
//! `<RetryUntilSuccessful num_attempts="N+1">` around that. BT.CPP's retry has no backoff, so
//! `backoff D` becomes a `<Delay delay_msec="…">` that a failed attempt waits through before
//! the retry sees the failure: `<Fallback>` of the attempt and `<ForceFailure><Delay><AlwaysSuccess/>`.
//! Two differences remain (README "Retry, backoff, timeout"): BT.CPP also waits after the last
//! attempt, and its retry starts over on the next tick after giving up, where policyc keeps the
//! skill failed while the tree still reaches it.

use super::{dot_escape, xml_escape};
use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::btcpp_names::{BtcppNames, METADATA_KEY};
use crate::bt::{Bt, NodeId, NodeKind};
use crate::model::{format_duration_ms, ConditionId, Decorators, EntityId, Model, SkillId};
use policyc_syntax::Span;

/// Pre-order walk with depths, by explicit stack.
fn walk(bt: &Bt) -> Vec<(NodeId, usize)> {
    let mut out = Vec::with_capacity(bt.len());
    if bt.is_empty() {
        return out;
    }
    let mut stack = vec![(Bt::ROOT, 0usize)];
    while let Some((id, depth)) = stack.pop() {
        out.push((id, depth));
        for &child in bt.node(id).children.iter().rev() {
            stack.push((child, depth + 1));
        }
    }
    out
}

/// The decorators of an action node's skill, when it has any.
fn decorators_of<'m>(model: &'m Model, kind: &NodeKind) -> Option<&'m Decorators> {
    let NodeKind::Action(action) = kind else { return None };
    let decorators = &model.skills.get(action.skill.index())?.decorators;
    (!decorators.is_plain()).then_some(decorators)
}

/// `Retry(2, backoff 1s)` and `Timeout(60s)`: the decorator nodes of a skill, outermost first.
fn decorator_labels(decorators: &Decorators) -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    if let Some(retry) = decorators.retry {
        let backoff = match decorators.backoff_ms {
            0 => String::new(),
            ms => format!(", backoff {}", format_duration_ms(ms)),
        };
        out.push(("retry", format!("Retry({retry}{backoff})")));
    }
    if let Some(timeout) = decorators.timeout_ms {
        out.push(("timeout", format!("Timeout({})", format_duration_ms(timeout))));
    }
    out
}

/// The py_trees-like outline: one node per line.
pub fn text(model: &Model, bt: &Bt) -> String {
    let mut out = String::with_capacity(bt.len() * 24);
    for (id, depth) in walk(bt) {
        let mut depth = depth;
        if let Some(decorators) = decorators_of(model, &bt.node(id).kind) {
            for (kind, label) in decorator_labels(decorators) {
                out.push_str(&"    ".repeat(depth));
                out.push_str(if kind == "retry" { "[r] " } else { "[t] " });
                out.push_str(&label);
                out.push('\n');
                depth += 1;
            }
        }
        for _ in 0..depth {
            out.push_str("    ");
        }
        match &bt.node(id).kind {
            NodeKind::Sequence => out.push_str("[-] Sequence"),
            NodeKind::Fallback => out.push_str("[o] Fallback"),
            NodeKind::Condition(atom) => {
                out.push_str("? ");
                out.push_str(&model.atom_name(atom));
            }
            NodeKind::Action(action) => {
                out.push_str("! ");
                out.push_str(&model.action_name(action));
            }
        }
        out.push('\n');
    }
    out
}

/// Graphviz: nodes shaped by kind, edges parent → child in tick order.
pub fn dot(model: &Model, bt: &Bt) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "digraph \"{}\" {{", dot_escape(&bt.task));
    out.push_str("    graph [ordering=out];\n    node [fontname=\"Helvetica\"];\n");
    let order = walk(bt);
    for &(id, _) in &order {
        let node = bt.node(id);
        let (label, attributes) = match &node.kind {
            NodeKind::Sequence => ("→ Sequence".to_string(), "shape=box"),
            NodeKind::Fallback => ("? Fallback".to_string(), "shape=octagon"),
            NodeKind::Condition(atom) => (model.atom_name(atom), "shape=ellipse"),
            NodeKind::Action(action) => {
                (model.action_name(action), "shape=box, style=\"rounded,filled\", fillcolor=\"#dde8f7\"")
            }
        };
        let _ = writeln!(out, "    n{} [label=\"{}\", {attributes}];", id.0, dot_escape(&label));
        if let Some(decorators) = decorators_of(model, &node.kind) {
            for (kind, label) in decorator_labels(decorators) {
                let symbol = if kind == "retry" { "↻" } else { "⏱" };
                let _ = writeln!(
                    out,
                    "    n{}_{kind} [label=\"{symbol} {}\", shape=hexagon];",
                    id.0,
                    dot_escape(&label)
                );
            }
        }
    }
    // The edge into a decorated action runs through its decorators.
    let entry = |id: NodeId| -> String {
        match decorators_of(model, &bt.node(id).kind).map(decorator_labels) {
            Some(labels) if !labels.is_empty() => format!("n{}_{}", id.0, labels[0].0),
            _ => format!("n{}", id.0),
        }
    };
    for &(id, _) in &order {
        for &child in &bt.node(id).children {
            let _ = writeln!(out, "    n{} -> {};", id.0, entry(child));
        }
        if let Some(decorators) = decorators_of(model, &bt.node(id).kind) {
            let labels = decorator_labels(decorators);
            let chain: Vec<String> = labels
                .iter()
                .map(|(kind, _)| format!("n{}_{kind}", id.0))
                .chain(std::iter::once(format!("n{}", id.0)))
                .collect();
            for pair in chain.windows(2) {
                let _ = writeln!(out, "    {} -> {};", pair[0], pair[1]);
            }
        }
    }
    out.push_str("}\n");
    out
}

/// Append `text` as a JSON string literal.
fn json_string(out: &mut String, text: &str) {
    out.push('"');
    // Names are identifiers: nearly always nothing to escape.
    if !text.bytes().any(|b| b == b'"' || b == b'\\' || b < 0x20) {
        out.push_str(text);
        out.push('"');
        return;
    }
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn json_name_args(out: &mut String, model: &Model, name: &str, args: &[EntityId]) {
    out.push_str("\"name\": ");
    json_string(out, name);
    out.push_str(", \"args\": [");
    for (i, &arg) in args.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        json_string(out, &model.entity(arg).name);
    }
    out.push_str("], ");
}

/// `"00"`, `"01"`, …, `"99"`: two digits at a time.
const DIGIT_PAIRS: &str = "0001020304050607080910111213141516171819\
                           2021222324252627282930313233343536373839\
                           4041424344454647484950515253545556575859\
                           6061626364656667686970717273747576777879\
                           8081828384858687888990919293949596979899";

/// Append a decimal number without going through `fmt` (the JSON of a large tree is mostly
/// numbers): the leading one or two digits, then pairs from a table (half the appends of one
/// digit at a time, and no UTF-8 validation of a buffer).
fn push_u32(out: &mut String, n: u32) {
    let mut pairs = [0u8; 5];
    let mut count = 0;
    let mut rest = n;
    while rest >= 100 {
        pairs[count] = (rest % 100) as u8;
        rest /= 100;
        count += 1;
    }
    if rest >= 10 {
        let at = 2 * rest as usize;
        out.push_str(&DIGIT_PAIRS[at..at + 2]);
    } else {
        out.push(char::from(b'0' + rest as u8));
    }
    for &pair in pairs[..count].iter().rev() {
        let at = 2 * pair as usize;
        out.push_str(&DIGIT_PAIRS[at..at + 2]);
    }
}

/// `"span": {"file": 0, "start": 110, "end": 134}` for each of the recently written spans: a
/// tree repeats the few spans of its declarations on thousands of nodes, so most nodes copy
/// their span's text instead of formatting three numbers.
struct SpanTexts {
    /// Direct-mapped by a hash of the span: the span and the range of its text in `text`.
    slots: Vec<Option<(Span, std::ops::Range<usize>)>>,
    text: String,
}

impl SpanTexts {
    const SLOTS: usize = 64;
    /// Text kept before the cache starts over (bounds its memory when few spans repeat).
    const MAX_TEXT: usize = 1 << 16;

    fn new() -> SpanTexts {
        SpanTexts { slots: vec![None; Self::SLOTS], text: String::new() }
    }

    fn push(&mut self, out: &mut String, span: Span) {
        let hash =
            (span.start ^ span.end.rotate_left(11) ^ span.file.0.rotate_left(22)).wrapping_mul(0x9e37_79b9);
        let slot = (hash >> 26) as usize % Self::SLOTS;
        if let Some((cached, range)) = &self.slots[slot] {
            if *cached == span {
                out.push_str(&self.text[range.clone()]);
                return;
            }
        }
        if self.text.len() > Self::MAX_TEXT {
            self.text.clear();
            self.slots.iter_mut().for_each(|slot| *slot = None);
        }
        let start = self.text.len();
        json_span(&mut self.text, span);
        out.push_str(&self.text[start..]);
        self.slots[slot] = Some((span, start..self.text.len()));
    }
}

fn json_span(out: &mut String, span: Span) {
    out.push_str("\"span\": {\"file\": ");
    push_u32(out, span.file.0);
    out.push_str(", \"start\": ");
    push_u32(out, span.start);
    out.push_str(", \"end\": ");
    push_u32(out, span.end);
    out.push('}');
}

/// Decimal digits of `n`.
fn digits(n: usize) -> usize {
    n.checked_ilog10().map_or(1, |log| log as usize + 1)
}

/// An upper bound of the length of [`json`]'s output (unless a name needs escaping), from the
/// longest names and numbers that can occur, so the string never grows: growing a string of
/// tens of megabytes copies it and touches twice the memory.
fn json_capacity(model: &Model, bt: &Bt) -> usize {
    let heads = model
        .conditions
        .iter()
        .map(|c| (&c.name, &c.params))
        .chain(model.skills.iter().map(|s| (&s.name, &s.params)));
    let (name, params) =
        heads.fold((0, 0), |(name, params), (n, p)| (name.max(n.len()), params.max(p.len())));
    let arity = bt.goals.iter().map(|g| g.atom.args.len()).fold(params, usize::max);
    let entity_name = model.entities.iter().map(|e| e.name.len()).max().unwrap_or(0);
    // An id, or "null" as the root's parent.
    let id = digits(bt.len()).max(4);
    // `,\n    {"id": …, "kind": "Condition", "name": "…", "args": […], "parent": …,
    // "children": [], "span": {"file": …, "start": …, "end": …}}` has 127 bytes of fixed text.
    let per_node = 128 + 2 * id + name + arity * (entity_name + 4) + 3 * 10;
    // Every node but the root is one child, written as `id, `.
    let children = bt.len() * (id + 2);
    256 + bt.task.len() + (bt.len() + bt.goals.len()) * per_node + children
}

/// The documented JSON schema `policyc-bt/1` (see the module documentation).
pub fn json(model: &Model, bt: &Bt) -> String {
    let mut out = String::with_capacity(json_capacity(model, bt));
    out.push_str("{\n  \"schema\": \"policyc-bt/1\",\n  \"task\": ");
    json_string(&mut out, &bt.task);
    out.push_str(",\n  \"root\": 0,\n  \"goals\": [");
    for (i, goal) in bt.goals.iter().enumerate() {
        out.push_str(if i == 0 { "\n    {" } else { ",\n    {" });
        let kind = match goal.kind {
            crate::model::GoalKind::Always => "always",
            crate::model::GoalKind::Achieve => "goal",
        };
        out.push_str("\"kind\": \"");
        out.push_str(kind);
        out.push_str("\", ");
        json_name_args(&mut out, model, &model.condition(goal.atom.condition).name, &goal.atom.args);
        out.push_str("\"subtree\": ");
        push_u32(&mut out, goal.subtree.0);
        out.push_str(", ");
        json_span(&mut out, goal.span);
        out.push('}');
    }
    out.push_str(if bt.goals.is_empty() { "],\n  \"nodes\": [" } else { "\n  ],\n  \"nodes\": [" });
    let mut spans = SpanTexts::new();
    for (i, node) in bt.nodes.iter().enumerate() {
        out.push_str(if i == 0 { "\n    {" } else { ",\n    {" });
        out.push_str("\"id\": ");
        push_u32(&mut out, i as u32);
        out.push_str(", \"kind\": \"");
        out.push_str(node.kind.kind_name());
        out.push_str("\", ");
        match &node.kind {
            NodeKind::Condition(atom) => {
                json_name_args(&mut out, model, &model.condition(atom.condition).name, &atom.args)
            }
            NodeKind::Action(action) => {
                json_name_args(&mut out, model, &model.skill(action.skill).name, &action.args)
            }
            NodeKind::Sequence | NodeKind::Fallback => {}
        }
        match node.parent {
            Some(parent) => {
                out.push_str("\"parent\": ");
                push_u32(&mut out, parent.0);
                out.push_str(", ");
            }
            None => out.push_str("\"parent\": null, "),
        }
        out.push_str("\"children\": [");
        for (j, child) in node.children.iter().enumerate() {
            if j > 0 {
                out.push_str(", ");
            }
            push_u32(&mut out, child.0);
        }
        out.push_str("], ");
        if let Some(decorators) = decorators_of(model, &node.kind) {
            out.push_str("\"decorators\": {");
            let mut fields = Vec::new();
            if let Some(retry) = decorators.retry {
                fields.push(format!("\"retry\": {retry}"));
                if decorators.backoff_ms > 0 {
                    fields.push(format!("\"backoff_ms\": {}", decorators.backoff_ms));
                }
            }
            if let Some(timeout) = decorators.timeout_ms {
                fields.push(format!("\"timeout_ms\": {timeout}"));
            }
            out.push_str(&fields.join(", "));
            out.push_str("}, ");
        }
        spans.push(&mut out, node.span);
        out.push('}');
    }
    out.push_str(if bt.nodes.is_empty() { "]\n}\n" } else { "\n  ]\n}\n" });
    out
}

/// A leaf as a BT.CPP node: `<RobotAt target="cube"/>`, under its BT.CPP ID and port names.
fn btcpp_leaf(model: &Model, names: &BtcppNames, kind: &NodeKind) -> Option<String> {
    let (id, ports, args) = match kind {
        NodeKind::Condition(atom) => {
            (names.condition(atom.condition), names.condition_ports(atom.condition), &atom.args)
        }
        NodeKind::Action(action) => {
            (names.skill(action.skill), names.skill_ports(action.skill), &action.args)
        }
        NodeKind::Sequence | NodeKind::Fallback => return None,
    };
    let mut out = format!("<{}", xml_escape(id));
    for (port, &arg) in ports.iter().zip(args) {
        let _ = write!(out, " {}=\"{}\"", xml_escape(port), xml_escape(&model.entity(arg).name));
    }
    out.push_str("/>");
    Some(out)
}

/// A decorated action in BT.CPP's nodes (see the module documentation), at `depth`.
fn btcpp_decorated(out: &mut String, depth: usize, leaf: &str, decorators: &Decorators) {
    // (open tag, close tag) from the outside in; the leaf goes innermost.
    let mut layers: Vec<(String, &'static str)> = Vec::new();
    if let Some(retry) = decorators.retry {
        layers.push((
            format!("<RetryUntilSuccessful num_attempts=\"{}\">", retry + 1),
            "</RetryUntilSuccessful>",
        ));
    }
    let backoff = decorators.retry.is_some() && decorators.backoff_ms > 0;
    if backoff {
        layers.push(("<Fallback>".to_string(), "</Fallback>"));
    }
    if let Some(timeout) = decorators.timeout_ms {
        layers.push((format!("<Timeout msec=\"{timeout}\">"), "</Timeout>"));
    }
    let line = |out: &mut String, level: usize, text: &str| {
        let _ = writeln!(out, "{}{text}", "    ".repeat(level));
    };
    for (level, (open, _)) in layers.iter().enumerate() {
        line(out, depth + level, open);
    }
    line(out, depth + layers.len(), leaf);
    for (level, (open, close)) in layers.iter().enumerate().rev() {
        if open.starts_with("<Timeout") || !backoff || open.starts_with("<RetryUntilSuccessful") {
            line(out, depth + level, close);
            continue;
        }
        // Closing the Fallback: first its second child, the wait before the retry sees the failure.
        line(out, depth + level + 1, "<ForceFailure>");
        line(out, depth + level + 2, &format!("<Delay delay_msec=\"{}\">", decorators.backoff_ms));
        line(out, depth + level + 3, "<AlwaysSuccess/>");
        line(out, depth + level + 2, "</Delay>");
        line(out, depth + level + 1, "</ForceFailure>");
        line(out, depth + level, close);
    }
}

/// A condition or skill used by a tree, for the `<TreeNodesModel>` (ordered as it lists them:
/// Actions, then Conditions, each by ID).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum UsedNode {
    Skill(SkillId),
    Condition(ConditionId),
}

/// The skills and conditions `bts` use, Actions first, each sorted by BT.CPP ID: the order of
/// the `<TreeNodesModel>` and of the `--emit btcpp-nodes` classes.
pub(crate) fn used_nodes(bts: &[&Bt], names: &BtcppNames) -> Vec<UsedNode> {
    let mut used: BTreeMap<(bool, &str), UsedNode> = BTreeMap::new();
    for bt in bts {
        for node in &bt.nodes {
            match &node.kind {
                NodeKind::Condition(atom) => {
                    used.insert((true, names.condition(atom.condition)), UsedNode::Condition(atom.condition));
                }
                NodeKind::Action(action) => {
                    used.insert((false, names.skill(action.skill)), UsedNode::Skill(action.skill));
                }
                NodeKind::Sequence | NodeKind::Fallback => {}
            }
        }
    }
    used.into_values().collect()
}

/// BehaviorTree.CPP v4 XML with one `<BehaviorTree>` per tree and a `<TreeNodesModel>`. Names
/// BT.CPP cannot take as they are are renamed ([`BtcppNames`]), and the renamings listed in a
/// comment at the top.
pub fn btcpp(model: &Model, bts: &[&Bt], main_tree: &str) -> String {
    let names = BtcppNames::new(model, bts.iter().map(|bt| bt.task.as_str()).chain([main_tree]));
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<root BTCPP_format=\"4\" main_tree_to_execute=\"{}\">",
        xml_escape(names.tree(main_tree))
    );
    if !names.renamed().is_empty() {
        out.push_str("    <!-- policyc renamed what BehaviorTree.CPP cannot take as it is (README \"BehaviorTree.CPP, for real\"):\n");
        for renamed in names.renamed() {
            let _ = writeln!(out, "         {}", comment_text(&names.describe(model, renamed)));
        }
        out.push_str("    -->\n");
    }
    for bt in bts {
        let _ = writeln!(out, "    <BehaviorTree ID=\"{}\">", xml_escape(names.tree(&bt.task)));
        // Events: Some(node) opens (or writes a leaf), None closes the innermost composite.
        let mut open: Vec<&'static str> = Vec::new();
        let mut stack: Vec<Option<NodeId>> = if bt.is_empty() { Vec::new() } else { vec![Some(Bt::ROOT)] };
        while let Some(event) = stack.pop() {
            let depth = open.len() + 2;
            let indent = "    ".repeat(depth);
            let Some(id) = event else {
                let tag = open.pop().unwrap_or("ReactiveSequence");
                let _ = writeln!(out, "{}</{tag}>", "    ".repeat(open.len() + 2));
                continue;
            };
            let node = bt.node(id);
            match &node.kind {
                NodeKind::Sequence | NodeKind::Fallback => {
                    let tag =
                        if node.kind == NodeKind::Sequence { "ReactiveSequence" } else { "ReactiveFallback" };
                    let _ = writeln!(out, "{indent}<{tag}>");
                    if node.children.is_empty() {
                        // BT.CPP rejects a control node without children; an empty Sequence succeeds.
                        let _ = writeln!(out, "{indent}    <AlwaysSuccess/>");
                    }
                    open.push(tag);
                    stack.push(None);
                    for &child in node.children.iter().rev() {
                        stack.push(Some(child));
                    }
                }
                kind => {
                    if let Some(leaf) = btcpp_leaf(model, &names, kind) {
                        match decorators_of(model, kind) {
                            Some(decorators) => btcpp_decorated(&mut out, depth, &leaf, decorators),
                            None => {
                                let _ = writeln!(out, "{indent}{leaf}");
                            }
                        }
                    }
                }
            }
        }
        out.push_str("    </BehaviorTree>\n");
    }
    out.push_str("    <TreeNodesModel>\n");
    for used in used_nodes(bts, &names) {
        let (tag, id, params, ports, original) = match used {
            UsedNode::Condition(c) => {
                let def = model.condition(c);
                ("Condition", names.condition(c), &def.params, names.condition_ports(c), &def.name)
            }
            UsedNode::Skill(s) => {
                let def = model.skill(s);
                ("Action", names.skill(s), &def.params, names.skill_ports(s), &def.name)
            }
        };
        let renamed = id != original;
        if ports.is_empty() && !renamed {
            let _ = writeln!(out, "        <{tag} ID=\"{}\"/>", xml_escape(id));
            continue;
        }
        let _ = writeln!(out, "        <{tag} ID=\"{}\">", xml_escape(id));
        for (param, port) in params.iter().zip(ports) {
            if *port == param.name {
                let _ = writeln!(
                    out,
                    "            <input_port name=\"{}\" type=\"std::string\"/>",
                    xml_escape(port)
                );
            } else {
                // A renamed port's description is the parameter's policyc name.
                let _ = writeln!(
                    out,
                    "            <input_port name=\"{}\" type=\"std::string\">policyc parameter {}</input_port>",
                    xml_escape(port),
                    xml_escape(&param.name)
                );
            }
        }
        if renamed {
            let _ = writeln!(
                out,
                "            <MetadataFields><Metadata {METADATA_KEY}=\"{}\"/></MetadataFields>",
                xml_escape(original)
            );
        }
        let _ = writeln!(out, "        </{tag}>");
    }
    out.push_str("    </TreeNodesModel>\n</root>\n");
    out
}

/// `text` safe inside an XML comment (no `--`; policyc's names never have one).
fn comment_text(text: &str) -> String {
    let mut out = text.replace("--", "- -");
    if out.ends_with('-') {
        out.push(' ');
    }
    out
}
