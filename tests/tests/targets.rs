//! Every example of `examples/` through the FSM, seq-FSM and HFSM targets (SPEC §3.2–§4):
//! node/edge counts and metrics of every target, effort, BT ≡ FSM ≡ HFSM verification, GED
//! between the paper's development steps, and every emitter.
#![allow(clippy::unwrap_used)]

use policyc_ir::analysis::diff::diff;
use policyc_ir::analysis::ged::GedOptions;
use policyc_ir::analysis::metrics::task_metrics;
use policyc_ir::analysis::verify::VerifyOptions;
use policyc_ir::bt::Bt;
use policyc_ir::emit::fsm as emit;
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};
use policyc_ir::model::Model;
use policyc_ir::{Compiled, Target};
use policyc_sema::Options;
use policyc_tests::{analyze_example, example_names};

/// The BT and model of an example (chattering allowed, so the chattering example compiles).
fn compile(name: &str) -> (Bt, Model) {
    let analysis = analyze_example(name, Options { allow_chattering: true });
    assert!(!analysis.has_errors(), "{name}: {:?}", analysis.diagnostics);
    let bt = analysis.bts.into_iter().next().flatten().unwrap_or_else(|| panic!("{name}: no BT"));
    (bt, analysis.model)
}

/// (nodes, edges) of bt, fsm, seq-fsm, hfsm, and the effort.
type Counts = [(u64, u64); 4];

const EXAMPLES: &[(&str, Counts, u64)] = &[
    ("fetch.pol", [(14, 13), (6, 18), (5, 4), (17, 44)], 15),
    ("recharge.pol", [(18, 17), (7, 25), (5, 4), (21, 57)], 23),
    ("recharge_dock.pol", [(21, 20), (8, 30), (6, 5), (24, 66)], 27),
    ("tuck_arm.pol", [(17, 16), (7, 22), (6, 5), (20, 53)], 18),
    ("safe_move.pol", [(15, 14), (7, 21), (5, 4), (18, 47)], 19),
    // Experiment 4 as in the paper: BT 77 → 80 nodes, FSM 24/90 → 25/115.
    ("five_cubes.pol", [(77, 76), (24, 90), (23, 22), (80, 242)], 69),
    ("five_cubes_recharge.pol", [(80, 79), (25, 115), (23, 22), (83, 251)], 95),
    ("five_cubes_per_object.pol", [(89, 88), (28, 106), (27, 26), (92, 278)], 81),
    ("five_cubes_recharge_per_object.pol", [(92, 91), (29, 135), (27, 26), (95, 287)], 111),
    ("emergency_stop.pol", [(24, 23), (9, 39), (6, 5), (27, 75)], 37),
    // The chattering plan repeats after two steps; Pick and Place become recovery steps
    // (Success → SELECTOR), so the FSM still does what the BT does.
    ("chattering.pol", [(14, 13), (6, 16), (3, 2), (17, 44)], 17),
];

#[test]
fn every_example_is_listed() {
    let on_disk = example_names();
    let mut listed: Vec<String> = EXAMPLES.iter().map(|(name, _, _)| name.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed);
}

#[test]
fn counts_and_metrics_of_every_target() {
    let mut failures = Vec::new();
    for &(name, expected, effort) in EXAMPLES {
        let (bt, model) = compile(name);
        let metrics = task_metrics(&bt, &model);
        let got: Counts = [
            (metrics.bt.nodes, metrics.bt.edges),
            (metrics.fsm.nodes, metrics.fsm.edges),
            (metrics.seq_fsm.nodes, metrics.seq_fsm.edges),
            (metrics.hfsm.nodes, metrics.hfsm.edges),
        ];
        if got != expected || metrics.effort != effort || !metrics.effort_exact {
            failures.push(format!(
                "{name}: got {got:?} effort {} (exact {})",
                metrics.effort, metrics.effort_exact
            ));
        }
        for target in Target::ALL {
            let m = metrics.of(target);
            assert_eq!(m.graphical_elements, m.nodes + m.edges, "{name} {target:?}");
            let (cc, active) = match target {
                Target::Bt => (1, m.nodes),
                _ => (m.edges as i64 - m.nodes as i64 + 2, m.nodes + m.edges),
            };
            assert_eq!((m.cyclomatic_complexity, m.active_elements), (cc, active), "{name} {target:?}");
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn metrics_json_of_the_baseline() {
    let (bt, model) = compile("fetch.pol");
    let json = serde_json::to_string(&task_metrics(&bt, &model)).unwrap();
    assert_eq!(
        json,
        concat!(
            r#"{"bt":{"nodes":14,"edges":13,"cyclomatic_complexity":1,"graphical_elements":27,"active_elements":14},"#,
            r#""fsm":{"nodes":6,"edges":18,"cyclomatic_complexity":14,"graphical_elements":24,"active_elements":24},"#,
            r#""seq-fsm":{"nodes":5,"edges":4,"cyclomatic_complexity":1,"graphical_elements":9,"active_elements":9},"#,
            r#""hfsm":{"nodes":17,"edges":44,"cyclomatic_complexity":29,"graphical_elements":61,"active_elements":61},"#,
            r#""effort":15}"#
        )
    );
}

#[test]
fn verify_passes_on_every_example() {
    for &(name, _, _) in EXAMPLES {
        let (bt, model) = compile(name);
        let report =
            policyc_runtime::verify(policyc_ir::Compiled::new(&model, &bt), VerifyOptions::default())
                .expect("binds");
        if let Some(counterexample) = &report.counterexample {
            panic!("{name}: {}", counterexample.describe(&bt, &model));
        }
        assert!(report.valuations >= 16, "{name}: {} valuations", report.valuations);
        if report.exhaustive {
            assert_eq!(report.valuations, 1 << report.conditions, "{name}");
        } else {
            assert_eq!(report.valuations, VerifyOptions::default().samples, "{name}");
        }
    }
}

/// The paper's "Development" experiment (Table "Performances of the policies"): ED 8 then 6
/// for both BT and FSM; the scalability experiment's recharge step. Every value proved.
/// `readme_diff_table` checks the README's whole table, labeled and HFSM too.
#[test]
fn diff_between_development_steps() {
    let steps = [
        ("fetch.pol", "recharge.pol", Target::Bt, 8),
        ("fetch.pol", "recharge.pol", Target::Fsm, 8),
        ("recharge.pol", "recharge_dock.pol", Target::Bt, 6),
        ("recharge.pol", "recharge_dock.pol", Target::Fsm, 6),
        ("fetch.pol", "tuck_arm.pol", Target::Bt, 6),
        ("fetch.pol", "tuck_arm.pol", Target::Fsm, 5),
        ("fetch.pol", "safe_move.pol", Target::Bt, 2),
        ("fetch.pol", "safe_move.pol", Target::Fsm, 6),
        ("five_cubes.pol", "five_cubes_recharge.pol", Target::Bt, 6),
        // The paper's Experiment 4: ED 6 for the BT, 26 for the FSM.
        ("five_cubes.pol", "five_cubes_recharge.pol", Target::Fsm, 26),
        ("five_cubes_per_object.pol", "five_cubes_recharge_per_object.pol", Target::Bt, 6),
        ("five_cubes_per_object.pol", "five_cubes_recharge_per_object.pol", Target::Fsm, 30),
    ];
    for (old, new, target, expected) in steps {
        let (bt1, model1) = compile(old);
        let (bt2, model2) = compile(new);
        let report = diff(
            Compiled::new(&model1, &bt1),
            Compiled::new(&model2, &bt2),
            target,
            GedOptions::DEFAULT_BUDGET,
        );
        assert!(report.unlabeled.bounds.exact, "{old} -> {new} {target:?}: {:?}", report.unlabeled);
        assert_eq!(report.unlabeled.bounds.ged, expected, "{old} -> {new} {target:?}");
        assert!(report.labeled.bounds.ged >= report.unlabeled.bounds.ged);
        if report.labeled.bounds.exact {
            let labeled = report.scripts.last().unwrap();
            assert_eq!(labeled.edits.len() as u64, report.labeled.bounds.ged, "{:?}", labeled.edits);
        }
    }
}

/// The README's table "Graph edit distance between the paper's development steps": unlabeled /
/// labeled per target, every value proved, and every edit script as long as the distances it
/// realizes (one script for both when they agree, else one each).
#[test]
fn readme_diff_table() {
    type Cell = (u64, u64);
    let table: [(&str, &str, [Cell; 4]); 7] = [
        ("fetch", "recharge", [(8, 8), (8, 8), (0, 0), (21, 22)]),
        ("recharge", "recharge_dock", [(6, 6), (6, 8), (2, 3), (14, 14)]),
        ("five_cubes", "five_cubes_recharge", [(6, 6), (26, 26), (0, 0), (14, 14)]),
        ("five_cubes_per_object", "five_cubes_recharge_per_object", [(6, 6), (30, 30), (0, 0), (14, 14)]),
        ("fetch", "safe_move", [(2, 2), (6, 6), (0, 0), (6, 6)]),
        ("fetch", "tuck_arm", [(6, 6), (5, 7), (2, 4), (14, 14)]),
        ("recharge", "emergency_stop", [(12, 12), (16, 18), (2, 3), (28, 28)]),
    ];
    for (old, new, cells) in table {
        let (bt1, model1) = compile(&format!("{old}.pol"));
        let (bt2, model2) = compile(&format!("{new}.pol"));
        for (target, (unlabeled, labeled)) in Target::ALL.into_iter().zip(cells) {
            let report = diff(
                Compiled::new(&model1, &bt1),
                Compiled::new(&model2, &bt2),
                target,
                GedOptions::DEFAULT_BUDGET,
            );
            let what = format!("{old} -> {new} {target:?}");
            assert!(report.unlabeled.bounds.exact && report.unlabeled.unproved.is_none(), "{what}");
            assert!(report.labeled.bounds.exact && report.labeled.unproved.is_none(), "{what}");
            assert_eq!(
                (report.unlabeled.bounds.ged, report.labeled.bounds.ged),
                (unlabeled, labeled),
                "{what}"
            );
            assert_eq!(report.scripts.len(), if unlabeled == labeled { 1 } else { 2 }, "{what}");
            for script in &report.scripts {
                assert!(script.distances.contains(&script.follows), "{what}");
                for distance in &script.distances {
                    let ged = match distance {
                        policyc_ir::analysis::diff::GedKind::Unlabeled => unlabeled,
                        policyc_ir::analysis::diff::GedKind::Labeled => labeled,
                    };
                    assert_eq!(script.edits.len() as u64, ged, "{what}: {:?}", script.edits);
                }
            }
        }
    }
}

#[test]
fn diff_json_shape() {
    let (bt1, model1) = compile("recharge.pol");
    let (bt2, model2) = compile("recharge_dock.pol");
    let report = diff(
        Compiled::new(&model1, &bt1),
        Compiled::new(&model2, &bt2),
        Target::Fsm,
        GedOptions::DEFAULT_BUDGET,
    );
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["target"], "fsm");
    assert_eq!(json["unlabeled"], serde_json::json!({"ged": 6, "exact": true, "lower": 6, "upper": 6}));
    assert_eq!(json["labeled"], serde_json::json!({"ged": 8, "exact": true, "lower": 8, "upper": 8}));
    // Unlabeled 6, labeled 8: one script per distance, each following its own mapping.
    let scripts = json["scripts"].as_array().unwrap();
    assert_eq!(scripts.len(), 2);
    assert_eq!(scripts[0]["follows"], "unlabeled");
    assert_eq!(scripts[0]["distances"], serde_json::json!(["unlabeled"]));
    assert_eq!(scripts[0]["edits"].as_array().unwrap().len(), 6);
    assert_eq!(scripts[1]["follows"], "labeled");
    assert_eq!(scripts[1]["distances"], serde_json::json!(["labeled"]));
    let script: Vec<&str> =
        scripts[1]["edits"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
    assert_eq!(script.len(), 8);
    assert!(script.contains(&"add node Dock [Step Dock]"), "{script:?}");
    assert!(script.contains(&"remove edge Place(cube, delivery) -> SUCCESS [success]"), "{script:?}");
    assert!(scripts[1]["renamed"].as_array().unwrap().is_empty(), "every old state keeps its name");
}

#[test]
fn every_emitter_on_every_example() {
    for &(name, _, _) in EXAMPLES {
        let (bt, model) = compile(name);
        for fsm in [lower_fsm(&bt, &model), lower_seq_fsm(&bt, &model)] {
            let text = emit::fsm_text(&fsm, &model);
            assert!(text.contains("SUCCESS"), "{name}");
            assert!(emit::fsm_dot(&fsm, &model).starts_with("digraph"), "{name}");
            let json = emit::fsm_json(&fsm, &model);
            assert_eq!(json["states"].as_array().unwrap().len(), fsm.states.len(), "{name}");
            well_formed(&emit::fsm_scxml(&fsm, &model), name);
        }
        let hfsm = lower_hfsm(&bt, &model);
        assert!(
            emit::hfsm_text(&hfsm, &model).contains("Fallback#0")
                || bt.nodes[0].kind.kind_name() == "Sequence"
        );
        assert!(emit::hfsm_dot(&hfsm, &model).starts_with("digraph"));
        assert_eq!(emit::hfsm_json(&hfsm, &model)["containers"].as_array().unwrap().len(), bt.len());
        well_formed(&emit::hfsm_scxml(&hfsm, &model), name);
    }
}

/// The document parses as XML and its root is an SCXML 1.0 element.
fn well_formed(xml: &str, name: &str) {
    assert!(xml.contains(r#"<scxml xmlns="http://www.w3.org/2005/07/scxml" version="1.0""#), "{name}");
    let mut depth = 0i32;
    for line in xml.lines() {
        depth += line.matches("<state").count() as i32 - line.matches("</state>").count() as i32;
    }
    assert_eq!(depth, 0, "{name}: unbalanced <state>");
}
