//! Trace equivalence on the lowering bugs fuzzing found (issue 13; the files are
//! `tests/suite/lower/*.pol`): where the targets now agree (an alternative only the BT's
//! memoryless tick reached, an `always` goal undone by the last step), and the one designed
//! difference (a side effect that makes an earlier condition true, README "Where BT and FSM
//! differ by design").

mod common;

use common::Compiled;
use policyc_runtime::RunConfig;

fn compile(file: &str) -> Compiled {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/suite/lower").join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
    let analysis =
        policyc_sema::analyze(file, &text, &policyc_sema::Stdlib, policyc_sema::Options::default());
    assert!(!analysis.has_errors(), "{file}: {:?}", analysis.diagnostics);
    let bt = analysis.bts[0].clone().expect("a BT");
    Compiled::new(file, analysis.model, bt)
}

#[test]
fn side_effect_the_bt_and_hfsm_start_and_cancel_via_b_the_fsm_does_not() {
    let case = compile("side_effect.pol");
    let config = RunConfig::default();
    let bt = case.run("bt", "", 0, &config);
    let hfsm = case.run("hfsm", "", 0, &config);
    assert_eq!(bt.trace.skill_starts(), ["MakeB", "ViaB", "Finish"]);
    assert_eq!(hfsm.trace.skill_events(), bt.trace.skill_events(), "the HFSM ticks like the BT");
    assert_eq!((bt.summary.preemptions, hfsm.summary.preemptions), (1, 1));
    for target in ["fsm", "seq-fsm"] {
        let run = case.run(target, "", 0, &config);
        assert_eq!(run.trace.skill_starts(), ["MakeB", "Finish"], "{target}");
        assert_eq!(run.summary.preemptions, 0, "{target}");
        assert!(run.summary.is_success(), "{target}: {}", run.summary.reason);
    }
    assert!(bt.summary.is_success() && hfsm.summary.is_success());
}

#[test]
fn an_always_goal_deleted_by_the_last_step_is_restored_by_every_target() {
    let case = compile("always_deleted.pol");
    let config = RunConfig::default();
    for target in ["bt", "fsm", "hfsm"] {
        let run = case.run(target, "", 0, &config);
        assert_eq!(run.trace.skill_starts(), ["Work", "Fix"], "{target}");
        assert!(run.summary.is_success(), "{target}: {}", run.summary.reason);
    }
}

#[test]
fn an_alternative_only_the_bt_reached_now_runs_in_the_fsm_too() {
    let case = compile("alt_unreached.pol");
    let config = RunConfig::default();
    let scenario = "initial = [\"Q\"]\n";
    let bt = case.run("bt", scenario, 0, &config);
    for target in ["fsm", "hfsm"] {
        let run = case.run(target, scenario, 0, &config);
        assert_eq!(run.trace.skill_starts(), bt.trace.skill_starts(), "{target}");
        assert!(run.summary.is_success(), "{target}: {}", run.summary.reason);
    }
    assert_eq!(bt.trace.skill_starts(), ["B"]);
}
