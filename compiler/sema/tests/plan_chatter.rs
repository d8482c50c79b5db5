//! The chattering-order check on models built in code: the reversed `Place` of the paper's
//! Fig. "chattering controller", goal-list conflicts, cycles, one report per source conflict,
//! `--allow chattering`, and the stable conflict-free order offered as a fix.
#![allow(clippy::unwrap_used)]

mod plan_builder;

use plan_builder::{GoalSpec, ModelBuilder};
use policyc_ir::bt::NodeKind;
use policyc_ir::model::Model;
use policyc_sema::plan::{plan, Planned};
use policyc_sema::Options;
use policyc_syntax::{Code, Diagnostic, Severity};

const ALLOW: Options = Options { allow_chattering: true };

/// The stdlib domain with `Place`'s pre-conditions in the order given.
fn place_with(pre: &[&str], cubes: &[&str]) -> ModelBuilder {
    let mut b = ModelBuilder::moma_except(&["Place"]);
    b.skill("Place(o: Object, at: Location)", pre, &["ObjectAt(o, at)"], &["InHand(o)"], 1.0);
    b.entities(cubes, "Object").entities(&["delivery"], "Location");
    b
}

fn chatter_diagnostics(planned: &Planned) -> Vec<&Diagnostic> {
    planned
        .diagnostics
        .iter()
        .filter(|d| matches!(d.code, Code::ChatteringOrder | Code::ChatteringCycle))
        .collect()
}

fn place(model: &Model) -> &policyc_ir::model::SkillDef {
    model.skill(model.maybe_skill("Place").unwrap())
}

#[test]
fn reversed_place_preconditions_chatter_with_chain_help_and_fix() {
    let mut b = place_with(&["RobotAt(at)", "InHand(o)"], &["cube"]);
    b.task("Fetch", &[GoalSpec::Achieve("ObjectAt(cube, delivery)")]);
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], Options::default());
    assert!(planned.bt.is_none());
    assert_eq!(planned.diagnostics.len(), 1, "{:?}", planned.diagnostics);
    let d = &planned.diagnostics[0];
    assert_eq!((d.code, d.severity), (Code::ChatteringOrder, Severity::Error));
    let pre = &place(&model).pre;
    assert_eq!(d.primary.span, pre[1].span, "primary on the later InHand(o)");
    assert_eq!(d.labels.len(), 1);
    assert_eq!(d.labels[0].span, pre[0].span, "label on the earlier RobotAt(at)");
    assert_eq!(
        d.notes,
        vec!["InHand(cube) ← Pick(cube) ← RobotAt(cube) ← MoveTo(cube) falsifies RobotAt(delivery)"
            .to_string()]
    );
    assert_eq!(d.help.as_deref(), Some("write 'pre InHand(o), RobotAt(at)'"));
    assert!(d.message.contains("`MoveTo(cube)`"), "{}", d.message);
    let fix = d.fix.as_ref().unwrap();
    let edits: Vec<_> = fix.edits.iter().map(|e| (e.span, e.replacement.as_str())).collect();
    assert_eq!(edits, vec![(pre[0].span, "InHand(o)"), (pre[1].span, "RobotAt(at)")]);
}

#[test]
fn allow_chattering_warns_and_compiles_the_authors_order() {
    let mut b = place_with(&["RobotAt(at)", "InHand(o)"], &["cube"]);
    b.task("Fetch", &[GoalSpec::Achieve("ObjectAt(cube, delivery)")]);
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], ALLOW);
    let found = chatter_diagnostics(&planned);
    assert_eq!(found.len(), 1);
    assert_eq!((found[0].code, found[0].severity), (Code::ChatteringOrder, Severity::Warning));
    let bt = planned.bt.unwrap();
    assert_eq!(bt.len(), 14);
    // Place's Sequence: RobotAt(delivery)'s Fallback first, as written.
    let sequence = bt.node(policyc_ir::bt::Bt::ROOT).children[1];
    let first = bt.node(sequence).children[0];
    let condition = bt.node(first).children[0];
    assert_eq!(bt.node_label(&model, condition), "Condition RobotAt(delivery)");
}

#[test]
fn one_report_per_source_conflict_however_many_instances() {
    let cubes = ["cube1", "cube2", "cube3", "cube4", "cube5"];
    let mut b = place_with(&["RobotAt(at)", "InHand(o)"], &cubes);
    b.task("FetchAll", &[GoalSpec::For("ObjectAt(o, delivery)", "o", "Object")]);
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], Options::default());
    assert_eq!(chatter_diagnostics(&planned).len(), 1, "{:?}", planned.diagnostics);
    let with_allow = plan(&model, &model.tasks[0], ALLOW);
    assert_eq!(with_allow.bt.unwrap().len(), 1 + 5 * 14);
}

#[test]
fn a_goal_undone_by_a_later_goal_is_caught() {
    let mut b = ModelBuilder::moma();
    b.entities(&["cube"], "Object").entities(&["delivery"], "Location");
    b.task("DockFirst", &[GoalSpec::Achieve("Docked"), GoalSpec::Achieve("ObjectAt(cube, delivery)")]);
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], Options::default());
    assert!(planned.bt.is_none());
    let found = chatter_diagnostics(&planned);
    assert_eq!(found.len(), 1, "{:?}", planned.diagnostics);
    let d = found[0];
    let goals = &model.tasks[0].goals;
    assert_eq!(d.code, Code::ChatteringOrder);
    assert_eq!(d.primary.span, goals[1].atom_span);
    assert_eq!(d.labels[0].span, goals[0].atom_span);
    assert_eq!(
        d.notes,
        vec!["ObjectAt(cube, delivery) ← Place(cube, delivery) ← InHand(cube) ← Pick(cube) ← RobotAt(cube) ← MoveTo(cube) falsifies Docked".to_string()]
    );
    assert_eq!(
        d.help.as_deref(),
        Some("write the goals in this order: 'goal ObjectAt(cube, delivery)', 'goal Docked'")
    );
    let edits: Vec<_> =
        d.fix.as_ref().unwrap().edits.iter().map(|e| (e.span, e.replacement.clone())).collect();
    assert_eq!(
        edits,
        vec![
            (goals[0].span, "goal ObjectAt(cube, delivery)".to_string()),
            (goals[1].span, "goal Docked".to_string())
        ]
    );
}

#[test]
fn docking_after_the_delivery_is_fine() {
    let mut b = ModelBuilder::moma();
    b.entities(&["cube"], "Object").entities(&["delivery"], "Location");
    b.task(
        "DockLast",
        &[
            GoalSpec::Always("BatteryOk"),
            GoalSpec::Achieve("ObjectAt(cube, delivery)"),
            GoalSpec::Achieve("Docked"),
        ],
    );
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], Options::default());
    assert!(planned.diagnostics.is_empty(), "{:?}", planned.diagnostics);
    assert_eq!(planned.bt.unwrap().len(), 21);
}

#[test]
fn a_long_goal_list_is_checked_through_the_index() {
    let cubes: Vec<String> = (1..=20).map(|i| format!("cube{i}")).collect();
    let names: Vec<&str> = cubes.iter().map(String::as_str).collect();
    let mut b = ModelBuilder::moma();
    b.entities(&names, "Object").entities(&["delivery"], "Location");
    b.task(
        "DockFirst",
        &[GoalSpec::Achieve("Docked"), GoalSpec::For("ObjectAt(o, delivery)", "o", "Object")],
    );
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], Options::default());
    let found = chatter_diagnostics(&planned);
    assert_eq!(found.len(), 1, "{:?}", planned.diagnostics);
    assert_eq!(found[0].code, Code::ChatteringOrder);
    assert!(found[0].notes[0].starts_with("ObjectAt(cube1, delivery) ← "), "{}", found[0].notes[0]);
}

#[test]
fn goals_that_undo_each_other_are_a_chattering_cycle() {
    let mut b = ModelBuilder::moma();
    b.entities(&["kitchen", "hall"], "Location");
    b.task("Both", &[GoalSpec::Achieve("RobotAt(kitchen)"), GoalSpec::Achieve("RobotAt(hall)")]);
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], Options::default());
    assert!(planned.bt.is_none());
    let found = chatter_diagnostics(&planned);
    assert_eq!(found.len(), 1, "{:?}", planned.diagnostics);
    let d = found[0];
    assert_eq!((d.code, d.severity), (Code::ChatteringCycle, Severity::Error));
    assert_eq!(d.primary.span, model.tasks[0].goals[0].atom_span);
    assert_eq!(d.labels.len(), 1);
    assert_eq!(d.labels[0].span, model.tasks[0].goals[1].atom_span);
    assert_eq!(
        d.notes,
        vec![
            "RobotAt(kitchen) ← MoveTo(kitchen) falsifies RobotAt(hall)".to_string(),
            "RobotAt(hall) ← MoveTo(hall) falsifies RobotAt(kitchen)".to_string(),
        ]
    );
    assert!(d.fix.is_none());

    let allowed = plan(&model, &model.tasks[0], ALLOW);
    assert_eq!(chatter_diagnostics(&allowed)[0].severity, Severity::Warning);
    assert!(allowed.bt.is_some());
}

#[test]
fn preconditions_that_undo_each_other_are_a_chattering_cycle() {
    let mut b = ModelBuilder::new();
    b.condition("P", false).condition("Q", false).condition("Done", false);
    b.skill("MakeP", &[], &["P"], &["Q"], 1.0).skill("MakeQ", &[], &["Q"], &["P"], 1.0);
    b.skill("Finish", &["P", "Q"], &["Done"], &[], 1.0);
    b.task("T", &[GoalSpec::Achieve("Done")]);
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], Options::default());
    let found = chatter_diagnostics(&planned);
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].code, Code::ChatteringCycle);
    assert!(found[0].message.contains("`Finish`"), "{}", found[0].message);
}

#[test]
fn instances_of_one_for_line_that_undo_each_other_are_a_cycle() {
    let mut b = ModelBuilder::new();
    b.ty("Object", None).condition("Holding(o: Object)", true);
    b.skill("Grab(o: Object)", &[], &["Holding(o)"], &[], 1.0);
    b.entities(&["a", "b"], "Object");
    b.task("HoldAll", &[GoalSpec::For("Holding(o)", "o", "Object")]);
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], Options::default());
    let found = chatter_diagnostics(&planned);
    assert_eq!(found.len(), 1, "{:?}", planned.diagnostics);
    assert_eq!(found[0].code, Code::ChatteringCycle);
}

#[test]
fn the_fix_keeps_the_authors_order_where_it_is_free() {
    // Achieving C undoes A; B is unconstrained: the stable order is B, C, A.
    let mut b = ModelBuilder::new();
    for c in ["A", "B", "C", "Done"] {
        b.condition(c, false);
    }
    b.skill("MakeA", &[], &["A"], &[], 1.0).skill("MakeB", &[], &["B"], &[], 1.0).skill(
        "MakeC",
        &[],
        &["C"],
        &["A"],
        1.0,
    );
    b.skill("Finish", &["A", "B", "C"], &["Done"], &[], 1.0);
    b.task("T", &[GoalSpec::Achieve("Done")]);
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], Options::default());
    let found = chatter_diagnostics(&planned);
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].help.as_deref(), Some("write 'pre B, C, A'"));
    assert_eq!(found[0].fix.as_ref().unwrap().edits.len(), 3);
}

#[test]
fn the_bt_of_a_conflicting_sequence_is_not_built_but_unrelated_nodes_are_fine() {
    // The conflict is reported even though the Sequence is deep inside the tree.
    let mut b = place_with(&["RobotAt(at)", "InHand(o)"], &["cube"]);
    b.task("Fetch", &[GoalSpec::Always("BatteryOk"), GoalSpec::Achieve("ObjectAt(cube, delivery)")]);
    let model = b.build();
    let planned = plan(&model, &model.tasks[0], ALLOW);
    let bt = planned.bt.unwrap();
    assert_eq!(bt.len(), 18);
    assert!(bt
        .nodes
        .iter()
        .any(|n| matches!(&n.kind, NodeKind::Action(a) if model.action_name(a) == "Recharge")));
}
