//! Policies that policyc accepts with names BehaviorTree.CPP 4.10 refuses: port names `name`,
//! `ID`, `_x`; skills, conditions and tasks named like BT.CPP's built-in nodes (every one of
//! them, read from the vendored source) or like the element names its parser reserves; a task
//! named like one of its nodes; a condition and a skill of the same name. These were emitter
//! bugs (BT.CPP refused the XML); `--emit btcpp` now renames what BT.CPP cannot take
//! (`policyc_ir::emit::btcpp_names`, README "BehaviorTree.CPP, for real"). Each test checks
//! that the XML loads as policyc built it, that it ticks in BT.CPP like policyc's runtime ticks
//! the policy, and the exact new names, and that the original names stay in the file.

mod common;

use common::{compare, expected_outline, uniform_durations, Example, Script};
use policyc_btcpp::{check, cxx, skip_without_btcpp};
use policyc_ir::emit::btcpp_names::{BUILTIN_NODE_IDS, RESERVED_ELEMENT_NAMES};

/// Compile `source`'s first task, load its XML in BT.CPP (BT.CPP must build policyc's tree)
/// and tick it against policyc's runtime (every skill 2 ticks). `Err` is what went wrong; `Ok`
/// has the example, its XML and BT.CPP's outline of the tree.
fn load(source: &str) -> Result<(Example, String, String), String> {
    let example = Example::from_source("bug.pol", source, 0)?;
    let xml = example.xml();
    let outline = check(&xml).map_err(|err| format!("BT.CPP refused it: {err}\n{xml}"))?;
    let expected = expected_outline(example.model(), example.bt());
    if (outline.nodes, &outline.text) != (expected.0, &expected.1) {
        return Err(format!("BT.CPP built\n{}\npolicyc's tree is\n{}\n{xml}", outline.text, expected.1));
    }
    let script = Script::new(uniform_durations(example.model(), 2));
    compare(&example, &script).map_err(|err| format!("ticking: {err}\n{xml}"))?;
    Ok((example, xml, outline.text))
}

#[test]
fn a_parameter_named_like_a_btcpp_attribute_is_a_port() {
    if skip_without_btcpp("a_parameter_named_like_a_btcpp_attribute_is_a_port") {
        return;
    }
    // `<Greet name="bob"/>`: BT.CPP reads `name` (and `ID`) as the node's own attributes, and
    // no node may declare such a port, nor one whose first character is not an ASCII letter
    // (`_skipIf`, `_x`, `é`).
    for (parameter, port) in [
        ("name", "arg_name"),
        ("ID", "arg_ID"),
        ("_x", "arg__x"),
        ("_autoremap", "arg__autoremap"),
        ("_skipIf", "arg__skipIf"),
        ("_onHalted", "arg__onHalted"),
        ("été", "arg_été"),
    ] {
        let source = format!(
            "type P\nentity bob: P\ncondition Greeted({parameter}: P)\nskill Greet({parameter}: P) {{ post Greeted({parameter}) }}\ntask T {{ goal Greeted(bob) }}\n"
        );
        let (_, xml, outline) = load(&source).unwrap_or_else(|err| panic!("parameter {parameter}: {err}"));
        assert!(outline.contains(&format!("Greet {port}=bob\n")), "{parameter}: {outline}");
        assert!(outline.contains(&format!("Greeted {port}=bob\n")), "{parameter}: {outline}");
        assert!(
            xml.contains(&format!(
                "<input_port name=\"{port}\" type=\"std::string\">policyc parameter {parameter}</input_port>"
            )),
            "{parameter}: the original name is the port's description\n{xml}"
        );
        assert!(
            xml.contains(&format!("parameter {parameter} of skill Greet is the port {port}")),
            "{parameter}: the comment lists the renaming\n{xml}"
        );
    }
    // A renamed port never takes another parameter's name: `arg_name` is taken, so `name` is
    // `arg_name2`.
    let source = "type P\nentity bob: P\nentity ann: P\ncondition Met(a: P, b: P)\n\
                  skill Meet(name: P, arg_name: P) { post Met(name, arg_name) }\n\
                  task T { goal Met(bob, ann) }\n";
    let (_, _, outline) = load(source).unwrap_or_else(|err| panic!("name and arg_name: {err}"));
    assert!(outline.contains("Meet arg_name2=bob arg_name=ann\n"), "{outline}");
}

/// The IDs BehaviorTree.CPP 4.10.0's factory registers itself, read from the vendored source:
/// every `registerNodeType<…>("ID")` of the `BehaviorTreeFactory` constructor in
/// `src/bt_factory.cpp`, in order.
fn builtin_ids_of_the_vendored_source() -> Vec<String> {
    let path = std::path::Path::new(cxx::SOURCE).join("src/bt_factory.cpp");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|err| panic!("{}: {err}", path.display()));
    let start = text.find("BehaviorTreeFactory::BehaviorTreeFactory()").expect("the factory's constructor");
    let body = &text[start..];
    let body = &body[..body.find("\n}\n").expect("the constructor's end")];
    let mut ids = Vec::new();
    let mut rest = body;
    while let Some(at) = rest.find("registerNodeType<") {
        rest = &rest[at..];
        let open = rest.find(">(\"").expect("registerNodeType<…>(\"ID\"") + 3;
        let close = rest[open..].find('"').expect("the ID's closing quote") + open;
        ids.push(rest[open..close].to_string());
        rest = &rest[close..];
    }
    ids
}

#[test]
fn the_builtin_node_ids_policyc_avoids_are_btcpps() {
    if skip_without_btcpp("the_builtin_node_ids_policyc_avoids_are_btcpps") {
        return;
    }
    let source = builtin_ids_of_the_vendored_source();
    assert!(source.len() > 40, "{source:?}");
    assert_eq!(BUILTIN_NODE_IDS, source, "policyc's list is the vendored bt_factory.cpp's");
    // What this build's factory registers: all of them but `SequenceStar`, which needs
    // USE_BTCPP3_OLD_NAMES (policyc avoids it too, for builds that define it).
    let mut registered = policyc_btcpp::builtin_node_ids().expect("lists the built-in nodes");
    registered.sort();
    let mut expected: Vec<String> = source.iter().filter(|id| *id != "SequenceStar").cloned().collect();
    expected.sort();
    assert_eq!(registered, expected);
}

#[test]
fn a_skill_or_condition_named_like_a_builtin_node_loads() {
    if skip_without_btcpp("a_skill_or_condition_named_like_a_builtin_node_loads") {
        return;
    }
    load("condition Rested\nskill Sleep { post Rested }\ntask T { goal Rested }\n").expect("skill Sleep");
    load("condition Script\nskill Write { post Script }\ntask T { goal Script }\n")
        .expect("condition Script");

    // Every built-in of the vendored source, and every element name BT.CPP's parser reserves,
    // as a skill, as a condition, and as a task.
    let names: std::collections::BTreeSet<String> = builtin_ids_of_the_vendored_source()
        .into_iter()
        .chain(RESERVED_ELEMENT_NAMES.iter().map(|name| name.to_string()))
        .collect();
    let mut failures = Vec::new();
    for name in &names {
        let cases = [
            (
                "skill",
                format!("condition Done\nskill {name} {{ post Done }}\ntask T {{ goal Done }}\n"),
                format!("    {name}_Action\n"),
            ),
            (
                "condition",
                format!("condition {name}\nskill Make {{ post {name} }}\ntask T {{ goal {name} }}\n"),
                format!("    {name}_Condition\n"),
            ),
            (
                "task",
                format!("condition Done\nskill Make {{ post Done }}\ntask {name} {{ goal Done }}\n"),
                "    Make\n".to_string(),
            ),
        ];
        for (what, source, line) in cases {
            match load(&source) {
                Ok((_, xml, outline)) => {
                    if !outline.contains(&line) {
                        failures.push(format!("{what} {name}: no {line:?} in\n{outline}"));
                    }
                    if what == "task" && !xml.contains(&format!("main_tree_to_execute=\"{name}_Task\"")) {
                        failures.push(format!("task {name}: not the tree {name}_Task\n{xml}"));
                    }
                    if what != "task" && !xml.contains(&format!("<Metadata policyc_name=\"{name}\"/>")) {
                        failures.push(format!("{what} {name}: the original name is not in the model\n{xml}"));
                    }
                }
                Err(err) => failures.push(format!("{what} {name}: {err}")),
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n\n{}",
        failures.len(),
        names.len() * 3,
        failures.join("\n\n")
    );
}

#[test]
fn a_task_named_like_one_of_its_skills_loads() {
    if skip_without_btcpp("a_task_named_like_one_of_its_skills_loads") {
        return;
    }
    let (_, xml, _) =
        load("condition Charged\nskill Recharge { post Charged }\ntask Recharge { goal Charged }\n")
            .expect("task Recharge");
    assert!(xml.contains("<root BTCPP_format=\"4\" main_tree_to_execute=\"Recharge_Task\">"), "{xml}");
    assert!(xml.contains("<BehaviorTree ID=\"Recharge_Task\">"), "{xml}");
    assert!(xml.contains("<Recharge/>"), "the skill keeps its name\n{xml}");
    assert!(xml.contains("task Recharge is the tree Recharge_Task"), "{xml}");
    // Likewise a task named like a condition, and several tasks in one file.
    let (_, xml, _) = load(
        "condition Charged\ncondition Home\nskill Recharge { post Charged }\nskill Go { post Home }\n\
         task Charged { goal Charged }\ntask Home { goal Home }\n",
    )
    .expect("tasks Charged and Home");
    assert!(xml.contains("main_tree_to_execute=\"Charged_Task\""), "{xml}");
    assert!(xml.contains("<BehaviorTree ID=\"Home_Task\">"), "{xml}");
}

#[test]
fn a_condition_and_a_skill_of_the_same_name_load() {
    if skip_without_btcpp("a_condition_and_a_skill_of_the_same_name_load") {
        return;
    }
    let (_, xml, outline) =
        load("condition A\nskill A { post A }\ntask T { goal A }\n").expect("condition A and skill A");
    assert_eq!(outline, "ReactiveFallback\n    A_Condition\n    A_Action\n");
    assert!(
        xml.contains("condition A is the node A_Condition (a condition and a skill share the name)"),
        "{xml}"
    );
    assert!(xml.contains("skill A is the node A_Action (a condition and a skill share the name)"), "{xml}");
}

#[test]
fn a_new_name_never_takes_a_declared_one() {
    if skip_without_btcpp("a_new_name_never_takes_a_declared_one") {
        return;
    }
    // `Sleep_Action` and `Sleep_Action2` are declared: the skill Sleep becomes `Sleep_Action3`;
    // a task `Sleep_Action4` keeps its name; `Delay_Task` is taken, so task Delay is
    // `Delay_Task2`.
    let source = "condition Rested\ncondition Sleep_Action2\ncondition Awake\n\
                  skill Sleep { post Rested }\nskill Sleep_Action { pre Rested post Sleep_Action2 }\n\
                  skill Wake { pre Sleep_Action2 post Awake }\n\
                  task Delay { goal Awake }\ntask Delay_Task { goal Rested }\ntask Sleep_Action4 { goal Rested }\n";
    let (example, xml, outline) = load(source).expect("collisions");
    assert!(outline.contains("Sleep_Action3\n"), "{outline}");
    assert!(outline.contains("Sleep_Action\n") && outline.contains("Sleep_Action2\n"), "{outline}");
    assert!(xml.contains("main_tree_to_execute=\"Delay_Task2\""), "{xml}");
    assert!(xml.contains("<BehaviorTree ID=\"Delay_Task\">"), "{xml}");
    assert!(xml.contains("<BehaviorTree ID=\"Sleep_Action4\">"), "{xml}");
    let names = example.names();
    let ids: Vec<&str> = (0..example.model().skills.len())
        .map(|i| names.skill(policyc_ir::model::SkillId(i as u32)))
        .filter(|id| id.starts_with("Sleep"))
        .collect();
    assert_eq!(ids, ["Sleep_Action3", "Sleep_Action"]);
}
