//! Policies that policyc accepts but whose `--emit btcpp` XML BehaviorTree.CPP 4.10 refuses to
//! load. Each test asserts what should hold (the XML loads with policyc's tree) and is ignored
//! until the emitter (or the checks) handle the case; the ignore reason quotes BT.CPP.
//! `cargo test -p policyc-btcpp --test emitter_bugs -- --ignored` shows them failing.

mod common;

use policyc_btcpp::{check, skip_without_btcpp};
use policyc_sema::{Options, Stdlib};

/// Compile `source`'s task and load its XML in BT.CPP: `Err` is what BT.CPP said.
fn load(source: &str) -> Result<(), String> {
    let analysis = policyc_sema::analyze("bug.pol", source, &Stdlib, Options::default());
    let errors: Vec<_> = analysis.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert!(errors.is_empty(), "policyc refuses it: {errors:#?}");
    let bts: Vec<&policyc_ir::bt::Bt> = analysis.bts.iter().flatten().collect();
    let bt = bts.first().expect("one task");
    let xml = policyc_ir::emit::bt::btcpp(&analysis.model, &bts, &bt.task);
    let outline = check(&xml).map_err(|err| format!("{err}\n{xml}"))?;
    assert_eq!((outline.nodes, outline.text), common::expected_outline(&analysis.model, bt));
    Ok(())
}

#[test]
#[ignore = "emitter bug: BT.CPP: \"The name of a port must not be `name` or `ID` and must start with an alphabetic character. Underscore is reserved.\""]
fn a_parameter_named_like_a_btcpp_attribute_is_a_port() {
    if skip_without_btcpp("a_parameter_named_like_a_btcpp_attribute_is_a_port") {
        return;
    }
    // `<Greet name="bob"/>`: BT.CPP reads `name` (and `ID`) as the node's own attributes, and
    // no node may declare such a port, nor one starting with `_` (`_skipIf`, `_x`).
    for parameter in ["name", "ID", "_x"] {
        let source = format!(
            "type P\nentity bob: P\ncondition Greeted(p: P)\nskill Greet({parameter}: P) {{ post Greeted({parameter}) }}\ntask T {{ goal Greeted(bob) }}\n"
        );
        load(&source).unwrap_or_else(|err| panic!("parameter {parameter}: {err}"));
    }
}

#[test]
#[ignore = "emitter bug: BT.CPP: \"ID [Sleep] already registered\" (likewise Script, Delay, Timeout, Repeat, Precondition, …)"]
fn a_skill_or_condition_named_like_a_builtin_node_loads() {
    if skip_without_btcpp("a_skill_or_condition_named_like_a_builtin_node_loads") {
        return;
    }
    load("condition Rested\nskill Sleep { post Rested }\ntask T { goal Rested }\n").expect("skill Sleep");
    load("condition Script\nskill Write { post Script }\ntask T { goal Script }\n")
        .expect("condition Script");
}

#[test]
#[ignore = "emitter bug: BT.CPP: \"The attribute [ID] of tag <BehaviorTree> must not use the name of a registered Node\""]
fn a_task_named_like_one_of_its_skills_loads() {
    if skip_without_btcpp("a_task_named_like_one_of_its_skills_loads") {
        return;
    }
    load("condition Charged\nskill Recharge { post Charged }\ntask Recharge { goal Charged }\n")
        .expect("task Recharge");
}

#[test]
#[ignore = "emitter bug: BT.CPP has one namespace of node IDs: <Action ID=\"A\"> and <Condition ID=\"A\"> cannot both be registered (\"ID [A] already registered\")"]
fn a_condition_and_a_skill_of_the_same_name_load() {
    if skip_without_btcpp("a_condition_and_a_skill_of_the_same_name_load") {
        return;
    }
    load("condition A\nskill A { post A }\ntask T { goal A }\n").expect("condition A and skill A");
}
