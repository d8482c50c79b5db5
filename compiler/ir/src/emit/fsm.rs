//! Emitters of the FSM, seq-FSM and HFSM targets: transition table, Graphviz dot, JSON, W3C SCXML.
//!
//! * `text`: a readable transition table, one block per state, transitions in check order.
//! * `dot`: transitions coloured as in the paper — Running yellow, Success green, Failure red;
//!   guarded transitions (SELECTOR choices, preemptions) black/blue with the guard as label.
//! * `json`: stable order (states and transitions as stored). FSM schema:
//!   `{"target": "fsm"|"seq-fsm", "task", "initial", "plan": {"steps": [action names], "end":
//!   "success"|"failure"|"repeats"|"bounded"}, "states": [{"name", "kind":
//!   "step"|"alternative"|"connected"|"selector"|"success", "action"?, "goal"?, "priority"?,
//!   "primary"?, "recovery"?: true, "bt_node", "span": {"file","start","end"}}], "transitions": [{"source",
//!   "target", "event": "running"|"success"|"failure"} or {"source", "target", "guard", "role":
//!   "select"|"done"|"preempt"}, each with "bt_node"]}`. HFSM schema: `{"target": "hfsm",
//!   "task", "containers": [{"id", "name", "kind": "sequence"|"fallback"|"condition"|"action",
//!   "atom"?, "action"?, "children": [ids], "wiring": [{"child", "outcome", "to": {"child": i}
//!   | {"exit": outcome}}], "bt_node", "span"}], "flat": {"vertices", "edges"}}`.
//! * `scxml`: W3C SCXML 1.0 (`xmlns="http://www.w3.org/2005/07/scxml" version="1.0"`,
//!   ECMAScript data model). A `<state>` per state; a skill is an `<invoke type="policyc:skill"
//!   src="MoveTo(cube)">` that reports the events `running`, `success`, `failure`; guards are
//!   eventless `<transition cond="…" target="…">` listed before the event transitions (SCXML
//!   takes the first enabled transition in document order, which is the preemption priority);
//!   a Running self-loop is a targetless transition (it must not restart the skill);
//!   `<final id="SUCCESS">`. The HFSM nests one `<state>` per container, each with
//!   `<final>` children for its three outcomes that `<raise>` the outcome to the parent.
//!
//! State ids in SCXML are XML IDs, so names are sanitised (`MoveTo(cube)` → `MoveTo_cube`) and
//! the readable name is kept in a comment.

use super::{dot_escape, xml_escape};
use crate::HashMap;
use std::fmt::Write;

use serde_json::{json, Value};

use crate::fsm::{
    Fsm, FsmFlavor, GuardPrinter, GuardRole, GuardSyntax, Outcome, PlanEnd, StateKind, Trigger,
};
use crate::hfsm::{ContainerKind, FlatEdgeKind, FlatVertex, Hfsm, WireTarget};
use crate::model::{Decorators, Model};

fn flavor_name(fsm: &Fsm) -> &'static str {
    match fsm.flavor {
        FsmFlavor::FaultTolerant => "fsm",
        FsmFlavor::Sequential => "seq-fsm",
    }
}

fn plan_end_name(end: PlanEnd) -> &'static str {
    match end {
        PlanEnd::Success => "success",
        PlanEnd::Failure => "failure",
        PlanEnd::Repeats => "repeats",
        PlanEnd::Bounded => "bounded",
    }
}

/// What a transition says in the text table: `success`, `when <guard>`, `preempt when <guard>`.
fn trigger_text(printer: &mut GuardPrinter, trigger: &Trigger) -> String {
    match trigger {
        Trigger::Outcome(outcome) => outcome.name().to_string(),
        Trigger::Guard { guard, role } => {
            let text = printer.text(*guard);
            match role {
                GuardRole::Preempt => format!("preempt when {text}"),
                GuardRole::Select | GuardRole::Done | GuardRole::GiveUp => format!("when {text}"),
            }
        }
    }
}

fn state_description(fsm: &Fsm, model: &Model, kind: &StateKind) -> String {
    match kind {
        StateKind::Step { index, .. } if *index >= fsm.plan.steps.len() => {
            "recovery step: the nominal plan never reaches it".to_string()
        }
        StateKind::Step { index, .. } => format!("step {}", index + 1),
        StateKind::Alternative { primary, .. } => format!("alternative to {}", fsm.state(*primary).name),
        StateKind::Connected { goal, priority, .. } => {
            format!("connected: always {}, priority {}", model.atom_name(goal), priority + 1)
        }
        StateKind::Selector => "selector".to_string(),
        StateKind::Success => "final".to_string(),
        StateKind::Failure => "final: a skill gave up".to_string(),
    }
}

/// `; retry 2 backoff 1s timeout 60s` for a state whose skill has decorator clauses: the state
/// keeps the attempt counter and the timers (the runtime's engine executes them).
fn decorator_note(model: &Model, kind: &StateKind) -> String {
    let Some(action) = kind.action() else { return String::new() };
    let Some(skill) = model.skills.get(action.skill.index()) else { return String::new() };
    if skill.decorators.is_plain() {
        String::new()
    } else {
        format!("; {}", skill.decorators.describe())
    }
}

/// A readable transition table.
pub fn fsm_text(fsm: &Fsm, model: &Model) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} {}: {} states, {} transitions, initial {}",
        flavor_name(fsm),
        fsm.task,
        fsm.states.len(),
        fsm.transitions.len(),
        fsm.state(fsm.initial).name
    );
    let table = fsm.outgoing_table();
    let mut printer = GuardPrinter::new(&fsm.guards, model, GuardSyntax::Words);
    for id in fsm.state_ids() {
        let state = fsm.state(id);
        let _ = writeln!(
            out,
            "\nstate {} ({}{})",
            state.name,
            state_description(fsm, model, &state.kind),
            decorator_note(model, &state.kind)
        );
        for transition in table.of(fsm, id) {
            let _ = writeln!(
                out,
                "  {} -> {}",
                trigger_text(&mut printer, &transition.trigger),
                fsm.state(transition.target).name
            );
        }
    }
    let definitions = printer.definitions();
    if !definitions.is_empty() {
        let _ = writeln!(out, "\nguards (shared sub-formulas of the guards above)");
        for (id, text) in definitions {
            let _ = writeln!(out, "  {} = {text}", GuardPrinter::reference(id));
        }
    }
    if fsm.plan.end != PlanEnd::Success {
        let _ = writeln!(out, "\nnote: the nominal plan ends with `{}`", plan_end_name(fsm.plan.end));
    }
    out
}

fn outcome_colour(outcome: Outcome) -> &'static str {
    match outcome {
        Outcome::Running => "gold",
        Outcome::Success => "forestgreen",
        Outcome::Failure => "red",
    }
}

/// Graphviz dot, every transition drawn (not merged), coloured by outcome.
pub fn fsm_dot(fsm: &Fsm, model: &Model) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "digraph \"{}\" {{", dot_escape(&format!("{} {}", flavor_name(fsm), fsm.task)));
    let _ = writeln!(
        out,
        "  rankdir=LR;\n  node [fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\", fontsize=10];"
    );
    for id in fsm.state_ids() {
        let state = fsm.state(id);
        let shape = match state.kind {
            StateKind::Success => "doublecircle",
            StateKind::Failure => "doublecircle, color=red",
            StateKind::Selector => "diamond",
            StateKind::Connected { .. } => "box, style=\"rounded,bold\"",
            StateKind::Alternative { .. } => "box, style=\"rounded,dashed\"",
            StateKind::Step { .. } => "box, style=rounded",
        };
        let _ = writeln!(out, "  \"{}\" [shape={shape}];", dot_escape(&state.name));
    }
    let mut printer = GuardPrinter::new(&fsm.guards, model, GuardSyntax::Words);
    for transition in &fsm.transitions {
        let source = dot_escape(&fsm.state(transition.source).name);
        let target = dot_escape(&fsm.state(transition.target).name);
        let attributes = match transition.trigger {
            Trigger::Outcome(outcome) => {
                format!("color={}, label=\"{}\"", outcome_colour(outcome), outcome.name())
            }
            Trigger::Guard { guard, role } => {
                let text = dot_escape(&printer.text(guard));
                let colour = if role == GuardRole::Preempt { "blue" } else { "black" };
                format!("color={colour}, style=dashed, label=\"{text}\"")
            }
        };
        let _ = writeln!(out, "  \"{source}\" -> \"{target}\" [{attributes}];");
    }
    // Shared sub-formulas of large guards: one note listing their definitions.
    let definitions = printer.definitions();
    if !definitions.is_empty() {
        let mut legend = String::new();
        for (id, text) in definitions {
            let _ = write!(legend, "{} = {text}\\l", GuardPrinter::reference(id));
        }
        let _ = writeln!(out, "  \"guards\" [shape=note, label=\"{}\"];", legend.replace('"', "\\\""));
    }
    out.push_str("}\n");
    out
}

fn span_json(span: policyc_syntax::Span) -> Value {
    json!({"file": span.file.0, "start": span.start, "end": span.end})
}

/// The FSM as JSON (schema in the module documentation).
pub fn fsm_json(fsm: &Fsm, model: &Model) -> Value {
    let mut printer = GuardPrinter::new(&fsm.guards, model, GuardSyntax::Words);
    let states: Vec<Value> = fsm
        .state_ids()
        .map(|id| {
            let state = fsm.state(id);
            let mut entry = json!({
                "name": state.name,
                "kind": state.kind.kind_name().to_lowercase(),
                "bt_node": state.bt_node.0,
                "span": span_json(state.span),
            });
            if let Some(action) = state.kind.action() {
                entry["action"] = json!(model.action_name(action));
            }
            match &state.kind {
                StateKind::Connected { goal, priority, .. } => {
                    entry["goal"] = json!(model.atom_name(goal));
                    entry["priority"] = json!(priority + 1);
                }
                StateKind::Alternative { primary, .. } => entry["primary"] = json!(fsm.state(*primary).name),
                StateKind::Step { index, .. } if *index >= fsm.plan.steps.len() => {
                    entry["recovery"] = json!(true)
                }
                _ => {}
            }
            entry
        })
        .collect();
    let transitions: Vec<Value> = fsm
        .transitions
        .iter()
        .map(|t| {
            let mut entry = json!({
                "source": fsm.state(t.source).name,
                "target": fsm.state(t.target).name,
                "bt_node": t.bt_node.0,
            });
            match t.trigger {
                Trigger::Outcome(outcome) => entry["event"] = json!(outcome.name()),
                Trigger::Guard { guard, role } => {
                    entry["guard"] = json!(printer.text(guard));
                    entry["role"] = json!(serde_json::to_value(role).unwrap_or(Value::Null));
                }
            }
            entry
        })
        .collect();
    let steps: Vec<String> = fsm
        .states
        .iter()
        .filter_map(|s| match &s.kind {
            StateKind::Step { action, index } if *index < fsm.plan.steps.len() => {
                Some(model.action_name(action))
            }
            _ => None,
        })
        .collect();
    let mut value = json!({
        "target": flavor_name(fsm),
        "task": fsm.task,
        "initial": fsm.state(fsm.initial).name,
        "plan": {"steps": steps, "end": plan_end_name(fsm.plan.end)},
        "states": states,
        "transitions": transitions,
    });
    let definitions = printer.definitions();
    if !definitions.is_empty() {
        let shared: serde_json::Map<String, Value> =
            definitions.into_iter().map(|(id, text)| (GuardPrinter::reference(id), json!(text))).collect();
        value["guards"] = Value::Object(shared);
    }
    value
}

/// Text safe inside an XML comment (no `--`).
fn comment_text(text: &str) -> String {
    text.replace("--", "- -")
}

/// Unique XML IDs (NCName) for readable names: `MoveTo(cube, delivery)#2` → `MoveTo_cube_delivery_2`.
struct XmlIds {
    used: HashMap<String, usize>,
}

impl XmlIds {
    fn new() -> XmlIds {
        XmlIds { used: HashMap::default() }
    }

    fn make(&mut self, name: &str) -> String {
        let mut id = String::new();
        for c in name.chars() {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' {
                id.push(c);
            } else if !id.ends_with('_') {
                id.push('_');
            }
        }
        let mut id = id.trim_end_matches('_').to_string();
        if id.is_empty() || !id.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
            id.insert(0, '_');
        }
        let count = self.used.entry(id.clone()).or_insert(0);
        *count += 1;
        if *count > 1 {
            id = format!("{id}_{count}");
        }
        id
    }
}

/// W3C SCXML 1.0 of an FSM.
pub fn fsm_scxml(fsm: &Fsm, model: &Model) -> String {
    let mut ids = XmlIds::new();
    let state_ids: Vec<String> = fsm.states.iter().map(|s| ids.make(&s.name)).collect();
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<scxml xmlns=\"http://www.w3.org/2005/07/scxml\" version=\"1.0\" datamodel=\"ecmascript\" name=\"{}\" initial=\"{}\">",
        xml_escape(&fsm.task),
        state_ids[fsm.initial.index()]
    );
    let table = fsm.outgoing_table();
    let mut printer = GuardPrinter::new(&fsm.guards, model, GuardSyntax::Ecmascript);
    let decorated = |kind: &StateKind| {
        kind.action().and_then(|action| model.skills.get(action.skill.index())).map(|skill| skill.decorators)
    };
    // Skills with `retry`/`timeout`: the datamodel keeps each one's failed attempts (this
    // activation) and whether it gave up; timers are delayed `<send>`s.
    let any_decorated = fsm.states.iter().any(|state| decorated(&state.kind).is_some_and(|d| !d.is_plain()));
    if any_decorated {
        out.push_str("  <datamodel>\n");
        out.push_str(
            "    <data id=\"attempts\" expr=\"{}\"/>  <!-- failed attempts per action, this activation -->\n",
        );
        out.push_str("    <data id=\"gaveUp\" expr=\"{}\"/>  <!-- actions whose retry is exhausted -->\n");
        out.push_str("  </datamodel>\n");
    }
    let mut body = String::new();
    let out_of_states = &mut body;
    for id in fsm.state_ids() {
        let out = &mut *out_of_states;
        let state = fsm.state(id);
        let xml_id = &state_ids[id.index()];
        if state.kind == StateKind::Success || state.kind == StateKind::Failure {
            let _ = writeln!(out, "  <final id=\"{xml_id}\"/>");
            continue;
        }
        let _ = writeln!(
            out,
            "  <!-- {} ({}{}) -->",
            comment_text(&state.name),
            comment_text(&state_description(fsm, model, &state.kind)),
            comment_text(&decorator_note(model, &state.kind))
        );
        let decorators = decorated(&state.kind).filter(|d| !d.is_plain());
        // The failure transition of a decorated state leaves from its `.failed` child, after the
        // retries; its other transitions from the state itself.
        let failure_target = table
            .of(fsm, id)
            .find(|t| t.trigger == Trigger::Outcome(Outcome::Failure))
            .map(|t| state_ids[t.target.index()].clone());
        let initial =
            if decorators.is_some() { format!(" initial=\"{xml_id}.attempt\"") } else { String::new() };
        let _ = writeln!(out, "  <state id=\"{xml_id}\"{initial}>");
        if state.kind == StateKind::Selector {
            // A skill that gave up gets its attempts again once the tree no longer reaches it.
            for (action, scope) in &fsm.give_up_scopes {
                let mut cond = printer.text(*scope);
                if cond == GuardPrinter::reference(*scope) {
                    cond.push_str("()");
                }
                let name = xml_escape(&model.action_name(action));
                let _ = writeln!(
                    out,
                    "    <onentry><if cond=\"!({})\"><assign location=\"gaveUp['{name}']\" expr=\"false\"/></if></onentry>",
                    xml_escape(&cond)
                );
            }
        }
        match (state.kind.action(), decorators) {
            (Some(action), Some(decorators)) => scxml_decorated(
                out,
                xml_id,
                &model.action_name(action),
                &decorators,
                failure_target.as_deref(),
            ),
            (Some(action), None) => {
                let _ = writeln!(
                    out,
                    "    <invoke type=\"policyc:skill\" src=\"{}\"/>",
                    xml_escape(&model.action_name(action))
                );
            }
            (None, _) => {}
        }
        // Guards first (document order is priority order), then the skill's events.
        let outgoing: Vec<_> = table.of(fsm, id).collect();
        for transition in outgoing.iter().filter(|t| matches!(t.trigger, Trigger::Guard { .. })) {
            if let Trigger::Guard { guard, .. } = transition.trigger {
                let mut cond = printer.text(guard);
                if cond == GuardPrinter::reference(guard) {
                    // A shared sub-formula: a function of the <script> above.
                    cond.push_str("()");
                }
                let _ = writeln!(
                    out,
                    "    <transition cond=\"{}\" target=\"{}\"/>",
                    xml_escape(&cond),
                    state_ids[transition.target.index()]
                );
            }
        }
        for transition in outgoing.iter().filter(|t| matches!(t.trigger, Trigger::Outcome(_))) {
            if let Trigger::Outcome(outcome) = transition.trigger {
                if decorators.is_some() && outcome != Outcome::Success {
                    // Running and Failure are handled inside (see `scxml_decorated`).
                    continue;
                }
                if transition.target == id {
                    // Running: stay, keep the skill running (a targeted self-loop would re-enter).
                    let _ = writeln!(out, "    <transition event=\"{}\"/>", outcome.name());
                } else {
                    let _ = writeln!(
                        out,
                        "    <transition event=\"{}\" target=\"{}\"/>",
                        outcome.name(),
                        state_ids[transition.target.index()]
                    );
                }
            }
        }
        out.push_str("  </state>\n");
    }
    // Shared sub-formulas of large guards, as ECMAScript functions (defined before use).
    let definitions = printer.definitions();
    if !definitions.is_empty() {
        out.push_str("  <script>\n");
        for (id, text) in definitions {
            let text = call_references(&text);
            let _ = writeln!(
                out,
                "    function {}() {{ return {}; }}",
                GuardPrinter::reference(id),
                xml_escape(&text)
            );
        }
        out.push_str("  </script>\n");
    }
    out.push_str(&body);
    out.push_str("</scxml>\n");
    out
}

/// The inside of a state whose skill has `retry`/`timeout`: an `.attempt` child that invokes the
/// skill with the timeout as a delayed event, a transient `.failed` child that counts the
/// failure and either waits in `.backoff` or gives up (to `failure_target`, the state's Failure
/// transition in the FSM), and `.backoff`, whose delayed event starts the next attempt.
fn scxml_decorated(
    out: &mut String,
    id: &str,
    action: &str,
    decorators: &Decorators,
    failure_target: Option<&str>,
) {
    let name = xml_escape(action);
    let _ = writeln!(out, "    <onentry><assign location=\"attempts['{name}']\" expr=\"0\"/></onentry>");
    let _ = writeln!(out, "    <state id=\"{id}.attempt\">");
    if let Some(timeout) = decorators.timeout_ms {
        let _ = writeln!(
            out,
            "      <onentry><send event=\"timeout.{id}\" id=\"timer.{id}\" delay=\"{timeout}ms\"/></onentry>"
        );
        let _ = writeln!(out, "      <onexit><cancel sendid=\"timer.{id}\"/></onexit>");
    }
    let _ = writeln!(out, "      <invoke type=\"policyc:skill\" src=\"{name}\"/>");
    let _ = writeln!(out, "      <transition event=\"running\"/>");
    let _ = writeln!(out, "      <transition event=\"failure\" target=\"{id}.failed\"/>");
    if decorators.timeout_ms.is_some() {
        // Leaving the state cancels the invoked skill.
        let _ = writeln!(out, "      <transition event=\"timeout.{id}\" target=\"{id}.failed\"/>");
    }
    out.push_str("    </state>\n");
    let _ = writeln!(out, "    <state id=\"{id}.failed\">");
    let _ = writeln!(
        out,
        "      <onentry><assign location=\"attempts['{name}']\" expr=\"attempts['{name}'] + 1\"/></onentry>"
    );
    let exit = failure_target.map(|target| format!(" target=\"{target}\"")).unwrap_or_default();
    match decorators.retry {
        Some(retry) => {
            let _ = writeln!(
                out,
                "      <transition cond=\"attempts['{name}'] &lt;= {retry}\" target=\"{id}.backoff\"/>"
            );
            let _ = writeln!(
                out,
                "      <transition{exit}><assign location=\"gaveUp['{name}']\" expr=\"true\"/></transition>"
            );
        }
        None => {
            let _ = writeln!(out, "      <transition{exit}/>");
        }
    }
    out.push_str("    </state>\n");
    if decorators.retry.is_some() {
        let _ = writeln!(out, "    <state id=\"{id}.backoff\">");
        let _ = writeln!(
            out,
            "      <onentry><send event=\"retry.{id}\" id=\"backoff.{id}\" delay=\"{}ms\"/></onentry>",
            decorators.backoff_ms
        );
        let _ = writeln!(out, "      <onexit><cancel sendid=\"backoff.{id}\"/></onexit>");
        let _ = writeln!(out, "      <transition event=\"retry.{id}\" target=\"{id}.attempt\"/>");
        out.push_str("    </state>\n");
    }
}

/// `g3 && !g2 && InHand('cube')` → `g3() && !g2() && InHand('cube')`: references to shared
/// sub-formulas become calls of their functions (condition calls already have parentheses).
fn call_references(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 8);
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'\'' {
            // An entity name in quotes: copied as it is.
            let end = text[i + 1..].find('\'').map_or(text.len(), |at| i + 2 + at);
            out.push_str(&text[i..end]);
            i = end;
            continue;
        }
        let starts_word = i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
        if starts_word && bytes[i] == b'g' {
            let digits = bytes[i + 1..].iter().take_while(|b| b.is_ascii_digit()).count();
            let after = i + 1 + digits;
            let ends_word = after >= bytes.len()
                || !(bytes[after].is_ascii_alphanumeric() || bytes[after] == b'_' || bytes[after] == b'(');
            if digits > 0 && ends_word {
                out.push_str(&text[i..after]);
                out.push_str("()");
                i = after;
                continue;
            }
        }
        let c = text[i..].chars().next().unwrap_or(' ');
        out.push(c);
        i += c.len_utf8();
    }
    out
}

// ---------------------------------------------------------------------------------------------
// HFSM.

/// The container tree, indented, with each control container's wiring.
pub fn hfsm_text(hfsm: &Hfsm, model: &Model) -> String {
    let (vertices, edges) = hfsm.flat_counts();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "hfsm {}: {} containers; flattened graph {vertices} vertices, {edges} edges",
        hfsm.task,
        hfsm.containers.len(),
    );
    let names = hfsm.container_names(model);
    // Pre-order with depth (iterative).
    let mut stack = vec![(crate::hfsm::Hfsm::ROOT, 0usize)];
    while let Some((id, depth)) = stack.pop() {
        let Some(container) = hfsm.containers.get(id.index()) else { continue };
        let indent = "  ".repeat(depth);
        let name = &names[id.index()];
        let decorators = match &container.kind {
            // A decorator container wraps the action: it counts attempts and runs the timers.
            ContainerKind::Action(action) => model
                .skills
                .get(action.skill.index())
                .filter(|skill| !skill.decorators.is_plain())
                .map(|skill| format!(" in decorator container ({})", skill.decorators.describe()))
                .unwrap_or_default(),
            _ => String::new(),
        };
        let _ = writeln!(out, "{indent}{name} [{}]{decorators}", hfsm.container_label(model, id));
        for wire in &container.wiring {
            let child =
                container.children.get(wire.child as usize).map_or("?", |c| names[c.index()].as_str());
            let target = match wire.target {
                WireTarget::Child(next) => container
                    .children
                    .get(next as usize)
                    .map_or("?".to_string(), |c| names[c.index()].clone()),
                WireTarget::Exit(outcome) => {
                    format!("{} of {name}", outcome.name().to_uppercase())
                }
            };
            let _ = writeln!(out, "{indent}  | {child} {} -> {target}", wire.outcome.name());
        }
        for child in container.children.iter().rev() {
            stack.push((*child, depth + 1));
        }
    }
    out
}

/// Graphviz dot of the flattened multigraph, outcome edges coloured as in the paper.
pub fn hfsm_dot(hfsm: &Hfsm, model: &Model) -> String {
    let flat = hfsm.flat();
    let graph = &flat.graph;
    let names = hfsm.container_names(model);
    let name_of = |vertex: FlatVertex| match vertex {
        FlatVertex::Container(id) => names[id.index()].clone(),
        FlatVertex::RootOutcome(outcome) => outcome.name().to_uppercase(),
    };
    let mut out = String::new();
    let _ = writeln!(out, "digraph \"{}\" {{", dot_escape(&format!("hfsm {}", hfsm.task)));
    let _ = writeln!(out, "  node [fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\", fontsize=10];");
    for vertex in graph.node_indices() {
        let v = graph[vertex];
        let shape = match v {
            FlatVertex::RootOutcome(_) => "doublecircle",
            FlatVertex::Container(id) if hfsm.container(id).kind.is_leaf() => "box, style=rounded",
            FlatVertex::Container(_) => "box",
        };
        let _ = writeln!(
            out,
            "  \"{}\" [shape={shape}, label=\"{}\"];",
            dot_escape(&name_of(v)),
            dot_escape(&hfsm.vertex_label(model, v))
        );
    }
    for edge in graph.edge_indices() {
        let Some((s, t)) = graph.edge_endpoints(edge) else { continue };
        let attributes = match graph[edge].kind {
            FlatEdgeKind::Entry => "color=black, style=bold, label=\"entry\"".to_string(),
            FlatEdgeKind::Outcome(outcome) => {
                format!("color={}, label=\"{}\"", outcome_colour(outcome), outcome.name())
            }
        };
        let _ = writeln!(
            out,
            "  \"{}\" -> \"{}\" [{attributes}];",
            dot_escape(&name_of(graph[s])),
            dot_escape(&name_of(graph[t]))
        );
    }
    out.push_str("}\n");
    out
}

/// The HFSM as JSON (schema in the module documentation).
pub fn hfsm_json(hfsm: &Hfsm, model: &Model) -> Value {
    let names = hfsm.container_names(model);
    let containers: Vec<Value> = hfsm
        .containers
        .iter()
        .enumerate()
        .map(|(index, c)| {
            let mut entry = json!({
                "id": index,
                "name": names[index],
                "kind": c.kind.kind_name().to_lowercase(),
                "children": c.children.iter().map(|x| x.0).collect::<Vec<_>>(),
                "wiring": c.wiring.iter().map(|w| json!({
                    "child": w.child,
                    "outcome": w.outcome.name(),
                    "to": match w.target {
                        WireTarget::Child(next) => json!({"child": next}),
                        WireTarget::Exit(outcome) => json!({"exit": outcome.name()}),
                    },
                })).collect::<Vec<_>>(),
                "bt_node": c.bt_node.0,
                "span": span_json(c.span),
            });
            match &c.kind {
                ContainerKind::Condition(atom) => entry["atom"] = json!(model.atom_name(atom)),
                ContainerKind::Action(action) => {
                    entry["action"] = json!(model.action_name(action));
                    if let Some(skill) =
                        model.skills.get(action.skill.index()).filter(|s| !s.decorators.is_plain())
                    {
                        // The decorator container around the action (README "Retry, backoff, timeout").
                        entry["decorators"] = json!(skill.decorators);
                    }
                }
                _ => {}
            }
            entry
        })
        .collect();
    let (flat_vertices, flat_edges) = hfsm.flat_counts();
    json!({
        "target": "hfsm",
        "task": hfsm.task,
        "containers": containers,
        "flat": {"vertices": flat_vertices, "edges": flat_edges},
    })
}

/// W3C SCXML 1.0 of the HFSM: one nested `<state>` per container.
pub fn hfsm_scxml(hfsm: &Hfsm, model: &Model) -> String {
    let mut ids = XmlIds::new();
    let container_ids: Vec<String> = hfsm.container_names(model).iter().map(|name| ids.make(name)).collect();
    let outcome_ids: Vec<[String; 3]> = container_ids
        .iter()
        .map(|id| Outcome::ALL.map(|o| ids.make(&format!("{id}.{}", o.name()))))
        .collect();
    let root_finals = Outcome::ALL.map(|o| ids.make(&o.name().to_uppercase()));
    let outcome_position = |o: Outcome| Outcome::ALL.iter().position(|&x| x == o).unwrap_or(0);

    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    if hfsm.containers.is_empty() {
        let _ = writeln!(
            out,
            "<scxml xmlns=\"http://www.w3.org/2005/07/scxml\" version=\"1.0\" datamodel=\"ecmascript\" name=\"{}\">\n  <final id=\"{}\"/>\n</scxml>",
            xml_escape(&hfsm.task),
            root_finals[2]
        );
        return out;
    }
    let _ = writeln!(
        out,
        "<scxml xmlns=\"http://www.w3.org/2005/07/scxml\" version=\"1.0\" datamodel=\"ecmascript\" name=\"{}\" initial=\"{}\">",
        xml_escape(&hfsm.task),
        container_ids[0]
    );
    // Iterative walk: Open(container, depth) writes the start and pushes Close after children.
    enum Step {
        Open(usize, usize),
        Close(usize, usize),
    }
    let mut stack = vec![Step::Open(0, 1)];
    while let Some(step) = stack.pop() {
        match step {
            Step::Open(index, depth) => {
                let container = &hfsm.containers[index];
                let indent = "  ".repeat(depth);
                let id = &container_ids[index];
                let _ = writeln!(
                    out,
                    "{indent}<!-- {} -->",
                    comment_text(&hfsm.container_label(model, crate::hfsm::ContainerId(index as u32)))
                );
                match &container.kind {
                    ContainerKind::Sequence | ContainerKind::Fallback if !container.children.is_empty() => {
                        let first = &container_ids[container.children[0].index()];
                        let _ = writeln!(out, "{indent}<state id=\"{id}\" initial=\"{first}\">");
                    }
                    _ => {
                        let _ = writeln!(out, "{indent}<state id=\"{id}\">");
                    }
                }
                match &container.kind {
                    ContainerKind::Condition(atom) => {
                        let mut guards = crate::fsm::Guards::new();
                        let guard = guards.atom(atom);
                        let cond = guards.display(guard, model, GuardSyntax::Ecmascript);
                        let _ = writeln!(
                            out,
                            "{indent}  <onentry><if cond=\"{}\"><raise event=\"success\"/><else/><raise event=\"failure\"/></if></onentry>",
                            xml_escape(&cond)
                        );
                    }
                    ContainerKind::Action(action) => {
                        let _ = writeln!(
                            out,
                            "{indent}  <invoke type=\"policyc:skill\" src=\"{}\"/>",
                            xml_escape(&model.action_name(action))
                        );
                    }
                    _ => {}
                }
                // How the parent wires this container's outcomes.
                match container.parent {
                    None => {
                        for &outcome in container.kind.outcomes() {
                            let _ = writeln!(
                                out,
                                "{indent}  <transition event=\"{}\" target=\"{}\"/>",
                                outcome.name(),
                                root_finals[outcome_position(outcome)]
                            );
                        }
                    }
                    Some(parent) => {
                        let parent_container = &hfsm.containers[parent.index()];
                        let position =
                            parent_container.children.iter().position(|c| c.index() == index).unwrap_or(0);
                        for &outcome in container.kind.outcomes() {
                            let target = match parent_container.maybe_wire(position, outcome) {
                                Some(WireTarget::Child(next)) => {
                                    container_ids[parent_container.children[next as usize].index()].clone()
                                }
                                Some(WireTarget::Exit(exit)) => {
                                    outcome_ids[parent.index()][outcome_position(exit)].clone()
                                }
                                None => outcome_ids[parent.index()][outcome_position(outcome)].clone(),
                            };
                            let _ = writeln!(
                                out,
                                "{indent}  <transition event=\"{}\" target=\"{target}\"/>",
                                outcome.name()
                            );
                        }
                    }
                }
                stack.push(Step::Close(index, depth));
                for child in container.children.iter().rev() {
                    stack.push(Step::Open(child.index(), depth + 1));
                }
            }
            Step::Close(index, depth) => {
                let container = &hfsm.containers[index];
                let indent = "  ".repeat(depth);
                if !container.kind.is_leaf() {
                    for outcome in Outcome::ALL {
                        let _ = writeln!(
                            out,
                            "{indent}  <final id=\"{}\"><onentry><raise event=\"{}\"/></onentry></final>",
                            outcome_ids[index][outcome_position(outcome)],
                            outcome.name()
                        );
                    }
                }
                let _ = writeln!(out, "{indent}</state>");
            }
        }
    }
    for (outcome, id) in Outcome::ALL.iter().zip(&root_finals) {
        let _ = writeln!(out, "  <final id=\"{id}\"/><!-- the root's {} -->", outcome.name());
    }
    out.push_str("</scxml>\n");
    out
}
