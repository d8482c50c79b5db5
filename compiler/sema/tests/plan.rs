//! The backchaining planner on models built in code: the baseline's full structure, achiever
//! order (cost, declaration, types), spans and parent links, and the planner's diagnostics
//! (no achiever, unachieved pre-condition, cycles, limits, unbound parameters).
#![allow(clippy::unwrap_used)]

mod plan_builder;

use plan_builder::{GoalSpec, ModelBuilder};
use policyc_ir::bt::{Bt, NodeId, NodeKind};
use policyc_ir::emit::bt::text;
use policyc_ir::model::{GoalKind, Model};
use policyc_sema::plan::{plan, Planned, MAX_DEPTH};
use policyc_sema::Options;
use policyc_syntax::{Code, Severity};

fn plan_first(model: &Model) -> Planned {
    plan(model, &model.tasks[0], Options::default())
}

fn fetch() -> ModelBuilder {
    let mut b = ModelBuilder::moma();
    b.entities(&["cube"], "Object").entities(&["delivery"], "Location");
    b
}

fn codes(planned: &Planned) -> Vec<(Code, Severity)> {
    planned.diagnostics.iter().map(|d| (d.code, d.severity)).collect()
}

fn count(bt: &Bt, kind: &str) -> usize {
    bt.nodes.iter().filter(|n| n.kind.kind_name() == kind).count()
}

/// Every child's parent link points back, the nodes are in pre-order, and each Fallback
/// starts with its Condition.
fn assert_well_formed(bt: &Bt) {
    assert_eq!(bt.node(Bt::ROOT).parent, None);
    let order: Vec<NodeId> = bt.descendants(Bt::ROOT);
    assert_eq!(order.len(), bt.len(), "every node is reachable from the root exactly once");
    for (index, id) in order.iter().enumerate() {
        assert_eq!(id.index(), index, "nodes are stored in pre-order");
        for &child in &bt.node(*id).children {
            assert_eq!(bt.node(child).parent, Some(*id));
        }
        if bt.node(*id).kind == NodeKind::Fallback {
            let first = bt.node(*id).children[0];
            assert!(matches!(bt.node(first).kind, NodeKind::Condition(_)));
        }
    }
}

#[test]
fn baseline_fetch_has_the_papers_fourteen_nodes_in_order() {
    let b = {
        let mut b = fetch();
        b.task("Fetch", &[GoalSpec::Achieve("ObjectAt(cube, delivery)")]);
        b
    };
    let model = b.build();
    let planned = plan_first(&model);
    assert!(planned.diagnostics.is_empty(), "{:?}", planned.diagnostics);
    let bt = planned.bt.unwrap();
    assert_eq!(bt.task, "Fetch");
    let expected = [
        (0, "Fallback", None),
        (1, "Condition ObjectAt(cube, delivery)", Some(0)),
        (2, "Sequence", Some(0)),
        (3, "Fallback", Some(2)),
        (4, "Condition InHand(cube)", Some(3)),
        (5, "Sequence", Some(3)),
        (6, "Fallback", Some(5)),
        (7, "Condition RobotAt(cube)", Some(6)),
        (8, "Action MoveTo(cube)", Some(6)),
        (9, "Action Pick(cube)", Some(5)),
        (10, "Fallback", Some(2)),
        (11, "Condition RobotAt(delivery)", Some(10)),
        (12, "Action MoveTo(delivery)", Some(10)),
        (13, "Action Place(cube, delivery)", Some(2)),
    ];
    assert_eq!(bt.len(), expected.len());
    for (id, label, parent) in expected {
        assert_eq!(bt.node_label(&model, NodeId(id)), label, "node {id}");
        assert_eq!(bt.node(NodeId(id)).parent, parent.map(NodeId), "parent of node {id}");
    }
    let children: Vec<Vec<u32>> = bt.nodes.iter().map(|n| n.children.iter().map(|c| c.0).collect()).collect();
    assert_eq!(children[0], vec![1, 2]);
    assert_eq!(children[2], vec![3, 10, 13]);
    assert_eq!(children[3], vec![4, 5]);
    assert_eq!(children[5], vec![6, 9]);
    assert_eq!(children[6], vec![7, 8]);
    assert_eq!(children[10], vec![11, 12]);
    assert_eq!(
        (count(&bt, "Fallback"), count(&bt, "Sequence"), count(&bt, "Condition"), count(&bt, "Action")),
        (4, 2, 4, 4)
    );
    assert_eq!(bt.edge_count(), 13);
    assert_eq!(bt.goals.len(), 1);
    assert_eq!(bt.goals[0].subtree, Bt::ROOT);
    assert_eq!(bt.goals[0].kind, GoalKind::Achieve);
    assert_well_formed(&bt);
    assert_eq!(
        text(&model, &bt),
        "[o] Fallback\n    ? ObjectAt(cube, delivery)\n    [-] Sequence\n        [o] Fallback\n            ? InHand(cube)\n            [-] Sequence\n                [o] Fallback\n                    ? RobotAt(cube)\n                    ! MoveTo(cube)\n                ! Pick(cube)\n        [o] Fallback\n            ? RobotAt(delivery)\n            ! MoveTo(delivery)\n        ! Place(cube, delivery)\n"
    );
}

#[test]
fn spans_point_at_the_declarations_that_produced_each_node() {
    let mut b = fetch();
    b.task("Fetch", &[GoalSpec::Achieve("ObjectAt(cube, delivery)")]);
    let model = b.build();
    let bt = plan_first(&model).bt.unwrap();
    let task = &model.tasks[0];
    let place = model.skill(model.maybe_skill("Place").unwrap());
    let pick = model.skill(model.maybe_skill("Pick").unwrap());
    let move_to = model.skill(model.maybe_skill("MoveTo").unwrap());
    // The goal's Fallback and Condition: the goal atom.
    assert_eq!(bt.node(NodeId(0)).span, task.goals[0].atom_span);
    assert_eq!(bt.node(NodeId(1)).span, task.goals[0].atom_span);
    // Place's Sequence and Action: Place's name; its pre-conditions' nodes: the pre atoms.
    assert_eq!(bt.node(NodeId(2)).span, place.span);
    assert_eq!(bt.node(NodeId(13)).span, place.span);
    assert_eq!(bt.node(NodeId(3)).span, place.pre[0].span);
    assert_eq!(bt.node(NodeId(4)).span, place.pre[0].span);
    assert_eq!(bt.node(NodeId(11)).span, place.pre[1].span);
    // Pick's pre RobotAt(o) and the action MoveTo.
    assert_eq!(bt.node(NodeId(7)).span, pick.pre[0].span);
    assert_eq!(bt.node(NodeId(8)).span, move_to.span);
    assert_eq!(bt.goals[0].span, task.goals[0].span);
}

#[test]
fn several_goals_are_a_sequence_in_priority_order() {
    let mut b = fetch();
    b.task(
        "Fetch",
        &[
            GoalSpec::Always("BatteryOk"),
            GoalSpec::Achieve("ObjectAt(cube, delivery)"),
            GoalSpec::Achieve("Docked"),
        ],
    );
    let model = b.build();
    let planned = plan_first(&model);
    assert!(planned.diagnostics.is_empty(), "{:?}", planned.diagnostics);
    let bt = planned.bt.unwrap();
    // The paper's Experiment 3: 21 nodes.
    assert_eq!(bt.len(), 21);
    assert_eq!(bt.node(Bt::ROOT).kind, NodeKind::Sequence);
    assert_eq!(bt.node(Bt::ROOT).span, model.tasks[0].span);
    let subtrees: Vec<u32> = bt.goals.iter().map(|g| g.subtree.0).collect();
    assert_eq!(subtrees, vec![1, 4, 18]);
    assert_eq!(bt.node(Bt::ROOT).children.iter().map(|c| c.0).collect::<Vec<_>>(), subtrees);
    assert_eq!(bt.node_label(&model, NodeId(2)), "Condition BatteryOk");
    assert_eq!(bt.node_label(&model, NodeId(3)), "Action Recharge");
    assert_eq!(bt.goals[0].kind, GoalKind::Always);
    assert_well_formed(&bt);
}

#[test]
fn typed_alternative_achievers_sorted_by_cost() {
    let mut b = fetch();
    b.skill("SafeMoveTo(target: Object)", &[], &["RobotAt(target)"], &[], 2.0);
    b.task("Fetch", &[GoalSpec::Achieve("ObjectAt(cube, delivery)")]);
    let model = b.build();
    let bt = plan_first(&model).bt.unwrap();
    assert_eq!(bt.len(), 15);
    let labels: Vec<String> = bt.node(NodeId(6)).children.iter().map(|&c| bt.node_label(&model, c)).collect();
    assert_eq!(labels, ["Condition RobotAt(cube)", "Action MoveTo(cube)", "Action SafeMoveTo(cube)"]);
    // `delivery` is a Location, not an Object: SafeMoveTo does not achieve RobotAt(delivery).
    let delivery = bt
        .nodes
        .iter()
        .position(|n| matches!(&n.kind, NodeKind::Condition(a) if model.atom_name(a) == "RobotAt(delivery)"))
        .unwrap();
    let fallback = bt.nodes[delivery].parent.unwrap();
    assert_eq!(bt.node(fallback).children.len(), 2);
}

#[test]
fn a_cheaper_alternative_comes_first_and_ties_keep_declaration_order() {
    let mut b = fetch();
    b.skill("Teleport(target: Location)", &[], &["RobotAt(target)"], &[], 0.5);
    b.skill("Crawl(target: Location)", &[], &["RobotAt(target)"], &[], 1.0);
    b.task("Go", &[GoalSpec::Achieve("RobotAt(delivery)")]);
    let model = b.build();
    let bt = plan_first(&model).bt.unwrap();
    let labels: Vec<String> = bt.node(Bt::ROOT).children.iter().map(|&c| bt.node_label(&model, c)).collect();
    assert_eq!(
        labels,
        [
            "Condition RobotAt(delivery)",
            "Action Teleport(delivery)",
            "Action MoveTo(delivery)",
            "Action Crawl(delivery)"
        ]
    );
}

#[test]
fn a_goal_nobody_achieves_is_an_error() {
    let mut b = fetch();
    b.condition("Flying", false);
    b.task("Fly", &[GoalSpec::Achieve("Flying")]);
    let model = b.build();
    let planned = plan_first(&model);
    assert!(planned.bt.is_none());
    assert_eq!(codes(&planned), vec![(Code::NoAchiever, Severity::Error)]);
    assert_eq!(planned.diagnostics[0].primary.span, model.tasks[0].goals[0].atom_span);
    assert!(planned.diagnostics[0].message.contains("`Flying`"));
}

#[test]
fn a_pre_condition_nobody_achieves_stays_a_plain_check() {
    let mut b = fetch();
    b.condition("LightsOn", false);
    b.skill("Scan(o: Object)", &["LightsOn"], &["Found(o)"], &[], 0.5);
    b.task("Find", &[GoalSpec::Achieve("Found(cube)")]);
    let model = b.build();
    let planned = plan_first(&model);
    assert_eq!(codes(&planned), vec![(Code::UnachievedPrecondition, Severity::Warning)]);
    let scan = model.skill(model.maybe_skill("Scan").unwrap());
    assert_eq!(planned.diagnostics[0].primary.span, scan.pre[0].span);
    let bt = planned.bt.unwrap();
    assert_eq!(
        text(&model, &bt),
        "[o] Fallback\n    ? Found(cube)\n    [-] Sequence\n        ? LightsOn\n        ! Scan(cube)\n    ! Search(cube)\n"
    );
}

#[test]
fn an_expansion_cycle_labels_every_skill_of_the_chain() {
    let mut b = ModelBuilder::new();
    b.condition("P", false).condition("Q", false);
    b.skill("A", &["Q"], &["P"], &[], 1.0).skill("B", &["P"], &["Q"], &[], 1.0);
    b.task("T", &[GoalSpec::Achieve("P")]);
    let model = b.build();
    let planned = plan_first(&model);
    assert!(planned.bt.is_none());
    assert_eq!(codes(&planned), vec![(Code::ExpansionCycle, Severity::Error)]);
    let d = &planned.diagnostics[0];
    let labelled: Vec<_> = d.labels.iter().map(|l| l.span).collect();
    assert_eq!(labelled, vec![model.skills[0].span, model.skills[1].span]);
    assert_eq!(d.notes, vec!["the chain: P ← A ← Q ← B ← P".to_string()]);
    assert_eq!(d.primary.span, model.skills[1].pre[0].span);
}

#[test]
fn a_deep_chain_hits_the_depth_limit_without_overflowing() {
    let mut b = ModelBuilder::new();
    let depth = 5000;
    for i in 0..=depth {
        b.condition(&format!("C{i}"), false);
    }
    for i in 0..depth {
        b.skill(&format!("S{i}"), &[&format!("C{}", i + 1)], &[&format!("C{i}")], &[], 1.0);
    }
    b.skill("Last", &[], &[&format!("C{depth}")], &[], 1.0);
    b.task("Deep", &[GoalSpec::Achieve("C0")]);
    let model = b.build();
    let planned = plan_first(&model);
    assert!(planned.bt.is_none());
    assert_eq!(codes(&planned), vec![(Code::ExpansionLimit, Severity::Error)]);
    assert!(planned.diagnostics[0].message.contains(&MAX_DEPTH.to_string()));
}

#[test]
fn a_chain_just_below_the_depth_limit_plans() {
    let mut b = ModelBuilder::new();
    let depth = MAX_DEPTH - 1;
    for i in 0..=depth {
        b.condition(&format!("C{i}"), false);
    }
    for i in 0..depth {
        b.skill(&format!("S{i}"), &[&format!("C{}", i + 1)], &[&format!("C{i}")], &[], 1.0);
    }
    b.skill("Last", &[], &[&format!("C{depth}")], &[], 1.0);
    b.task("Deep", &[GoalSpec::Achieve("C0")]);
    let model = b.build();
    let planned = plan_first(&model);
    assert!(planned.diagnostics.is_empty(), "{:?}", planned.diagnostics);
    // Each level: Fallback, Condition, Sequence, (Action at the end); the last: Fallback, Condition, Action.
    assert_eq!(planned.bt.unwrap().len(), 4 * depth + 3);
}

#[test]
fn an_exponential_tree_hits_the_size_limit() {
    // Every level has two achievers that both need the next level: 2^40 leaves.
    let mut b = ModelBuilder::new();
    let levels = 40;
    for i in 0..=levels {
        b.condition(&format!("C{i}"), false);
    }
    for i in 0..levels {
        let next = format!("C{}", i + 1);
        b.skill(&format!("A{i}"), &[&next], &[&format!("C{i}")], &[], 1.0);
        b.skill(&format!("B{i}"), &[&next], &[&format!("C{i}")], &[], 1.0);
    }
    b.skill("Base", &[], &[&format!("C{levels}")], &[], 1.0);
    b.task("Wide", &[GoalSpec::Achieve("C0")]);
    let model = b.build();
    let planned = plan_first(&model);
    assert!(planned.bt.is_none());
    assert_eq!(codes(&planned), vec![(Code::ExpansionLimit, Severity::Error)]);
    assert_eq!(planned.diagnostics[0].primary.span, model.tasks[0].span);
}

#[test]
fn a_parameter_the_achieving_post_leaves_unbound_is_reported() {
    let mut b = fetch();
    b.condition("Waved", false);
    b.skill("Wave(o: Object)", &[], &["Waved", "Found(o)"], &[], 1.0);
    b.task("T", &[GoalSpec::Achieve("Waved")]);
    let model = b.build();
    let planned = plan_first(&model);
    assert!(planned.bt.is_none());
    let unbound: Vec<_> = planned.diagnostics.iter().filter(|d| d.code == Code::UnboundParameter).collect();
    assert_eq!(unbound.len(), 1);
    assert!(unbound[0].message.contains("`o`"));
    assert_eq!(unbound[0].primary.span, model.skill(model.maybe_skill("Wave").unwrap()).params[0].span);
}

#[test]
fn for_goals_expand_in_entity_order_and_share_memoised_subtrees() {
    let mut b = ModelBuilder::moma();
    b.entities(&["cube1", "cube2", "cube3"], "Object").entities(&["delivery"], "Location");
    b.task("FetchAll", &[GoalSpec::For("ObjectAt(o, delivery)", "o", "Object")]);
    let model = b.build();
    let planned = plan_first(&model);
    assert!(planned.diagnostics.is_empty(), "{:?}", planned.diagnostics);
    let bt = planned.bt.unwrap();
    assert_eq!(bt.len(), 1 + 3 * 14);
    let goals: Vec<String> = bt.goals.iter().map(|g| model.atom_name(&g.atom)).collect();
    assert_eq!(
        goals,
        ["ObjectAt(cube1, delivery)", "ObjectAt(cube2, delivery)", "ObjectAt(cube3, delivery)"]
    );
    // MoveTo(delivery) appears once per delivery, not once in total: the tree is a tree.
    let moves = bt
        .nodes
        .iter()
        .filter(|n| matches!(&n.kind, NodeKind::Action(a) if model.action_name(a) == "MoveTo(delivery)"))
        .count();
    assert_eq!(moves, 3);
    assert_well_formed(&bt);
}

#[test]
fn a_task_without_goals_is_an_empty_sequence() {
    let mut b = fetch();
    b.task("Idle", &[]);
    let model = b.build();
    let planned = plan_first(&model);
    let bt = planned.bt.unwrap();
    assert_eq!(bt.len(), 1);
    assert_eq!(bt.node(Bt::ROOT).kind, NodeKind::Sequence);
}
