//! End-to-end planner tests from `.pol` text through [`policyc_sema::analyze`]: chattering
//! fixes applied to the text make it compile, spans slice to the right source text, and
//! unused skills are reported.
#![allow(clippy::unwrap_used)]

use policyc_ir::bt::NodeKind;
use policyc_ir::emit::bt::text as bt_text;
use policyc_sema::{analyze, Analysis, Options, Stdlib};
use policyc_syntax::{Code, Diagnostic, Edit};

fn check(text: &str) -> Analysis {
    analyze("test.pol", text, &Stdlib, Options::default())
}

/// Apply non-overlapping edits (as an editor applies a quick fix).
fn apply(text: &str, edits: &[Edit]) -> String {
    let mut edits: Vec<&Edit> = edits.iter().collect();
    edits.sort_by_key(|e| std::cmp::Reverse(e.span.start));
    let mut out = text.to_string();
    for edit in edits {
        out.replace_range(edit.span.range(), &edit.replacement);
    }
    out
}

fn only(analysis: &Analysis, code: Code) -> &Diagnostic {
    let found: Vec<&Diagnostic> = analysis.diagnostics.iter().filter(|d| d.code == code).collect();
    assert_eq!(found.len(), 1, "{:#?}", analysis.diagnostics);
    found[0]
}

fn errors(analysis: &Analysis) -> Vec<&Diagnostic> {
    analysis.diagnostics.iter().filter(|d| d.is_error()).collect()
}

const CHATTERING_PLACE: &str = "\
type Location
type Object: Location
condition RobotAt(target: Location) exclusive
condition InHand(o: Object)
condition ObjectAt(o: Object, at: Location)
skill MoveTo(target: Location) { post RobotAt(target) }
skill Pick(o: Object) { pre RobotAt(o) post InHand(o) del ObjectAt(o, _) }
skill Place(o: Object, at: Location) {
    pre  RobotAt(at), InHand(o)
    post ObjectAt(o, at)
    del  InHand(o)
}
entity cube: Object
entity delivery: Location
task Fetch { goal ObjectAt(cube, delivery) }
";

#[test]
fn applying_the_chattering_fix_makes_the_file_compile() {
    let analysis = check(CHATTERING_PLACE);
    let d = only(&analysis, Code::ChatteringOrder);
    assert!(d.is_error());
    assert_eq!(analysis.sources.slice(d.primary.span), "InHand(o)");
    assert_eq!(analysis.sources.slice(d.labels[0].span), "RobotAt(at)");
    let fixed = apply(CHATTERING_PLACE, &d.fix.as_ref().unwrap().edits);
    assert!(fixed.contains("pre  InHand(o), RobotAt(at)\n"), "{fixed}");
    let again = check(&fixed);
    assert!(errors(&again).is_empty(), "{:#?}", again.diagnostics);
    let bt = again.bts[0].as_ref().unwrap();
    assert_eq!(bt.len(), 14);
    assert!(bt_text(&again.model, bt).contains("        [o] Fallback\n            ? RobotAt(delivery)\n"));
}

#[test]
fn the_fix_works_across_several_pre_clauses() {
    let text = CHATTERING_PLACE.replace("pre  RobotAt(at), InHand(o)", "pre RobotAt(at)\n    pre InHand(o)");
    let analysis = check(&text);
    let d = only(&analysis, Code::ChatteringOrder);
    let fixed = apply(&text, &d.fix.as_ref().unwrap().edits);
    assert!(fixed.contains("pre InHand(o)\n    pre RobotAt(at)\n"), "{fixed}");
    assert!(errors(&check(&fixed)).is_empty());
}

#[test]
fn allow_chattering_compiles_the_authors_order_with_a_warning() {
    let analysis = analyze("test.pol", CHATTERING_PLACE, &Stdlib, Options { allow_chattering: true });
    let d = only(&analysis, Code::ChatteringOrder);
    assert!(!d.is_error());
    assert!(errors(&analysis).is_empty());
    assert_eq!(analysis.bts[0].as_ref().unwrap().len(), 14);
}

#[test]
fn a_goal_list_conflict_is_fixed_by_reordering_whole_goal_lines() {
    let text = "\
use moma
entity cube1, cube2: Object
entity delivery: Location
task Tidy {
    always BatteryOk
    goal Docked
    goal ObjectAt(o, delivery) for o: Object
}
";
    let analysis = check(text);
    let d = only(&analysis, Code::ChatteringOrder);
    assert_eq!(analysis.sources.slice(d.primary.span), "ObjectAt(o, delivery)");
    assert_eq!(analysis.sources.slice(d.labels[0].span), "Docked");
    assert_eq!(
        d.help.as_deref(),
        Some("write the goals in this order: 'always BatteryOk', 'goal ObjectAt(o, delivery) for o: Object', 'goal Docked'")
    );
    let fixed = apply(text, &d.fix.as_ref().unwrap().edits);
    assert!(fixed.contains("    goal ObjectAt(o, delivery) for o: Object\n    goal Docked\n"), "{fixed}");
    let again = check(&fixed);
    assert!(errors(&again).is_empty(), "{:#?}", again.diagnostics);
    assert_eq!(again.bts[0].as_ref().unwrap().len(), 1 + 3 + 2 * 14 + 3);
}

#[test]
fn conflicting_goals_with_no_good_order_are_a_chattering_cycle() {
    let text = "use moma\nentity kitchen, hall: Location\ntask Both {\n    goal RobotAt(kitchen)\n    goal RobotAt(hall)\n}\n";
    let analysis = check(text);
    let d = only(&analysis, Code::ChatteringCycle);
    assert_eq!(analysis.sources.slice(d.primary.span), "RobotAt(kitchen)");
    assert!(analysis.bts[0].is_none());
}

#[test]
fn node_spans_slice_to_the_source_that_produced_them() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/fetch.pol")).unwrap();
    let analysis = check(&text);
    let bt = analysis.bts[0].as_ref().unwrap();
    let slices: Vec<(&str, &str)> =
        bt.nodes.iter().map(|n| (n.kind.kind_name(), analysis.sources.slice(n.span))).collect();
    assert_eq!(slices[0], ("Fallback", "ObjectAt(cube, delivery)"));
    assert_eq!(slices[1], ("Condition", "ObjectAt(cube, delivery)"));
    assert_eq!(slices[2], ("Sequence", "Place"));
    assert_eq!(slices[4], ("Condition", "InHand(o)"));
    assert_eq!(slices[7], ("Condition", "RobotAt(o)"));
    assert_eq!(slices[8], ("Action", "MoveTo"));
    assert_eq!(slices[13], ("Action", "Place"));
    // Stdlib nodes point into the embedded stdlib, not the user's file.
    assert_ne!(bt.nodes[4].span.file, analysis.file);
    assert_eq!(bt.nodes[0].span.file, analysis.file);
}

#[test]
fn an_unused_skill_of_the_checked_file_is_a_warning() {
    let text = "use moma\ncondition Waved\nskill Wave { post Waved }\nentity cube: Object\nentity delivery: Location\ntask Fetch { goal ObjectAt(cube, delivery) }\n";
    let analysis = check(text);
    let d = only(&analysis, Code::UnusedDeclaration);
    assert_eq!(analysis.sources.slice(d.primary.span), "Wave");
    assert!(!d.is_error());
    // The stdlib's unused skills (Dock, Search, ...) are not reported.
    assert!(analysis.diagnostics.iter().all(|d| d.primary.span.file == analysis.file));
}

#[test]
fn skills_are_not_called_unused_in_a_file_without_tasks_or_when_planning_failed() {
    let library = "condition Waved\nskill Wave { post Waved }\n";
    assert!(!check(library)
        .diagnostics
        .iter()
        .any(|d| d.code == Code::UnusedDeclaration && d.message.contains("skill")));
    let failing =
        "use moma\ncondition Waved\ncondition Flying\nskill Wave { post Waved }\ntask T { goal Flying }\n";
    let analysis = check(failing);
    assert!(analysis.diagnostics.iter().any(|d| d.code == Code::NoAchiever));
    assert!(!analysis
        .diagnostics
        .iter()
        .any(|d| d.code == Code::UnusedDeclaration && d.message.contains("skill")));
}

#[test]
fn an_expansion_cycle_from_text_labels_both_skills() {
    let text =
        "condition P\ncondition Q\nskill A { pre Q post P }\nskill B { pre P post Q }\ntask T { goal P }\n";
    let analysis = check(text);
    let d = only(&analysis, Code::ExpansionCycle);
    let labels: Vec<&str> = d.labels.iter().map(|l| analysis.sources.slice(l.span)).collect();
    assert_eq!(labels, ["A", "B"]);
    assert_eq!(d.notes, ["the chain: P ← A ← Q ← B ← P"]);
}

#[test]
fn the_safer_move_alternative_only_reaches_objects() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/safe_move.pol"))
        .unwrap();
    let analysis = check(&text);
    let bt = analysis.bts[0].as_ref().unwrap();
    let safe: Vec<String> = bt
        .nodes
        .iter()
        .filter_map(|n| match &n.kind {
            NodeKind::Action(a) if analysis.model.skill(a.skill).name == "SafeMoveTo" => {
                Some(analysis.model.action_name(a))
            }
            _ => None,
        })
        .collect();
    assert_eq!(safe, ["SafeMoveTo(cube)"]);
}
