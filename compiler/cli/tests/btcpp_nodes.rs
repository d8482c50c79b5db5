//! `policyc compile --emit btcpp-nodes`: the C++ header of BehaviorTree.CPP node skeletons
//! for the `--emit btcpp` XML (compiled against the real BT.CPP by `tests/btcpp`).

mod common;
use common::{policyc, stderr, stdout};

fn compile(file: &str, target: &str, emit: &str) -> std::process::Output {
    policyc(&["compile", file, "--target", target, "--emit", emit])
}

#[test]
fn the_header_registers_every_node_of_the_xml_under_its_id() {
    let out = compile("examples/recharge.pol", "bt", "btcpp-nodes");
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let header = stdout(&out);
    assert!(header.contains("THIS IS A SKELETON BY DESIGN"), "{header}");
    assert!(header.contains("#pragma once\n"));
    assert!(header.contains("#include \"behaviortree_cpp/bt_factory.h\"\n"));
    assert!(header.contains("namespace policyc::FetchRecharge\n{"), "{header}");
    assert!(header.contains("class MoveToAction : public BT::StatefulActionNode\n"), "{header}");
    assert!(header.contains("class BatteryOkCondition : public BT::ConditionNode\n"), "{header}");
    assert!(header.contains("            BT::InputPort<std::string>(\"target\", \"target: Location\"),\n"));
    assert!(header.contains("inline void registerNodes(BT::BehaviorTreeFactory& factory)\n"));
    // Exactly the IDs of the XML's <TreeNodesModel>, in its order.
    let xml = stdout(&compile("examples/recharge.pol", "bt", "btcpp"));
    let model: Vec<&str> = xml
        .lines()
        .filter_map(|line| {
            let line = line.trim();
            let rest =
                line.strip_prefix("<Action ID=\"").or_else(|| line.strip_prefix("<Condition ID=\""))?;
            rest.split('"').next()
        })
        .collect();
    let registered: Vec<&str> = header
        .lines()
        .filter_map(|line| line.trim().strip_prefix("factory.registerNodeType<"))
        .map(|rest| rest.split("(\"").nth(1).and_then(|id| id.split('"').next()).expect("an ID"))
        .collect();
    assert_eq!(registered, model);
    assert_eq!(model, ["MoveTo", "Pick", "Place", "Recharge", "BatteryOk", "InHand", "ObjectAt", "RobotAt"]);
    // The same bytes every time.
    assert_eq!(stdout(&compile("examples/recharge.pol", "bt", "btcpp-nodes")), header);
}

#[test]
fn renamed_nodes_keep_their_policyc_name() {
    let dir = common::fresh_dir("btcpp_nodes", "renamed");
    let file = dir.join("sleep.pol");
    std::fs::write(&file, "condition Rested\nskill Sleep { post Rested }\ntask Sleep_Task { goal Rested }\n")
        .expect("write");
    let out = compile(&file.display().to_string(), "bt", "btcpp-nodes");
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let header = stdout(&out);
    assert!(header.contains("factory.registerNodeType<SleepAction>(\"Sleep_Action\");"), "{header}");
    assert!(header.contains("return { { \"policyc_name\", \"Sleep\" } };"), "{header}");
    assert!(
        header.contains("//     skill Sleep is the node Sleep_Action (a BehaviorTree.CPP built-in node)"),
        "{header}"
    );
    let xml = stdout(&compile(&file.display().to_string(), "bt", "btcpp"));
    assert!(xml.contains("<Sleep_Action/>"), "{xml}");
    assert!(xml.contains("<Metadata policyc_name=\"Sleep\"/>"), "{xml}");
}

#[test]
fn the_header_is_for_the_bt_target_only() {
    for target in ["fsm", "seq-fsm", "hfsm"] {
        let out = compile("examples/fetch.pol", target, "btcpp-nodes");
        assert_eq!(out.status.code(), Some(2), "{target} is a usage error");
        assert_eq!(
            stderr(&out).trim_end(),
            format!("error: `--emit btcpp-nodes` is not available for `--target {target}`"),
        );
        assert_eq!(stdout(&out), "");
    }
}
