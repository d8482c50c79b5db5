//! Every example of `examples/` compiles to a BT with the node counts of its header comment,
//! and emits in every format; the chattering example is refused unless chattering is allowed.
#![allow(clippy::unwrap_used)]

use policyc_ir::bt::Bt;
use policyc_ir::emit::bt as emit;
use policyc_sema::Options;
use policyc_syntax::Code;
use policyc_tests::{analyze_example, example_names, examples_dir};

/// (Fallback, Sequence, Condition, Action) counts.
type KindCounts = (usize, usize, usize, usize);

fn counts(bt: &Bt) -> KindCounts {
    let of = |kind: &str| bt.nodes.iter().filter(|n| n.kind.kind_name() == kind).count();
    (of("Fallback"), of("Sequence"), of("Condition"), of("Action"))
}

/// Every example, whether it needs `--allow chattering`, and its node counts by kind.
const EXAMPLES: &[(&str, bool, KindCounts)] = &[
    ("fetch.pol", false, (4, 2, 4, 4)),
    ("recharge.pol", false, (5, 3, 5, 5)),
    ("recharge_dock.pol", false, (6, 3, 6, 6)),
    ("tuck_arm.pol", false, (5, 2, 5, 5)),
    ("safe_move.pol", false, (4, 2, 4, 5)),
    ("five_cubes.pol", false, (22, 11, 22, 22)),
    ("five_cubes_recharge.pol", false, (23, 11, 23, 23)),
    ("five_cubes_per_object.pol", false, (26, 11, 26, 26)),
    ("five_cubes_recharge_per_object.pol", false, (27, 11, 27, 27)),
    ("emergency_stop.pol", false, (7, 3, 7, 7)),
    ("chattering.pol", true, (4, 2, 4, 4)),
];

#[test]
fn every_example_is_listed() {
    let on_disk = example_names();
    let mut listed: Vec<String> = EXAMPLES.iter().map(|(name, _, _)| name.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed);
}

#[test]
fn every_example_compiles_with_its_node_counts() {
    for &(name, needs_allow, expected) in EXAMPLES {
        let analysis = analyze_example(name, Options { allow_chattering: needs_allow });
        let errors: Vec<_> = analysis.diagnostics.iter().filter(|d| d.is_error()).collect();
        assert!(errors.is_empty(), "{name}: {errors:#?}");
        assert_eq!(analysis.bts.len(), 1, "{name} has one task");
        let bt = analysis.bts[0].as_ref().unwrap();
        assert_eq!(counts(bt), expected, "{name}");
    }
}

#[test]
fn the_paper_experiments_have_the_papers_sizes() {
    // Baseline 14, recharge 18, docking 21 (section "Experiments and Results").
    for (name, nodes) in [("fetch.pol", 14), ("recharge.pol", 18), ("recharge_dock.pol", 21)] {
        let analysis = analyze_example(name, Options::default());
        let bt = analysis.bts[0].as_ref().unwrap();
        assert_eq!((bt.len(), bt.edge_count()), (nodes, nodes - 1), "{name}");
    }
}

#[test]
fn the_chattering_example_is_refused_without_allow() {
    let analysis = analyze_example("chattering.pol", Options::default());
    assert!(analysis.has_errors());
    assert!(analysis.bts[0].is_none());
    let chattering: Vec<_> =
        analysis.diagnostics.iter().filter(|d| d.code == Code::ChatteringOrder).collect();
    assert_eq!(chattering.len(), 1, "{:#?}", analysis.diagnostics);
    assert_eq!(chattering[0].help.as_deref(), Some("write 'pre InHand(o), RobotAt(at)'"));
    let allowed = analyze_example("chattering.pol", Options { allow_chattering: true });
    assert!(allowed.diagnostics.iter().any(|d| d.code == Code::ChatteringOrder && !d.is_error()));
}

#[test]
fn every_example_has_a_header_comment() {
    for &(name, _, _) in EXAMPLES {
        let text = std::fs::read_to_string(examples_dir().join(name)).unwrap();
        assert!(text.starts_with("// "), "{name} starts with a header comment");
    }
}

#[test]
fn every_example_emits_in_every_format() {
    for &(name, needs_allow, _) in EXAMPLES {
        let analysis = analyze_example(name, Options { allow_chattering: needs_allow });
        let bt = analysis.bts[0].as_ref().unwrap();
        let text = emit::text(&analysis.model, bt);
        assert_eq!(text.lines().count(), bt.len(), "{name}: one line per node");
        let json: serde_json::Value = serde_json::from_str(&emit::json(&analysis.model, bt)).unwrap();
        assert_eq!(json["nodes"].as_array().unwrap().len(), bt.len(), "{name}");
        let dot = emit::dot(&analysis.model, bt);
        assert_eq!(dot.matches(" -> ").count(), bt.edge_count(), "{name}");
        let xml = emit::btcpp(&analysis.model, &[bt], &bt.task);
        assert!(xml.contains(&format!("main_tree_to_execute=\"{}\"", bt.task)), "{name}");
        assert!(xml.contains("<TreeNodesModel>"), "{name}");
    }
}
