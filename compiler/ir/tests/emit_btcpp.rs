//! The BehaviorTree.CPP names (`emit::btcpp_names`) and the node-skeleton header
//! (`emit::btcpp_nodes`) on hand-built models. The real BT.CPP 4.10 loads, ticks and compiles
//! them in `tests/btcpp`; these checks run without it.
#![allow(clippy::unwrap_used)]

use policyc_ir::bt::{Bt, BtNode, NodeId, NodeKind};
use policyc_ir::emit::bt::btcpp;
use policyc_ir::emit::btcpp_names::{is_allowed_port_name, BtcppNames, RenamedKind};
use policyc_ir::emit::btcpp_nodes::{btcpp_nodes, default_namespace};
use policyc_ir::model::{
    ConditionDef, ConditionId, EntityDef, EntityId, GroundAction, GroundAtom, Model, ParamDef, SkillDef,
    SkillId, Task, TypeDef, TypeId,
};
use policyc_syntax::{FileId, Span};

fn span() -> Span {
    Span { file: FileId(0), start: 0, end: 1 }
}

fn params(names: &[&str]) -> Vec<ParamDef> {
    names.iter().map(|n| ParamDef { name: n.to_string(), ty: TypeId(0), span: span() }).collect()
}

/// Conditions and skills by name and parameters, and tasks by name (no goals: only names matter).
fn model(conditions: &[(&str, &[&str])], skills: &[(&str, &[&str])], tasks: &[&str]) -> Model {
    Model {
        types: vec![TypeDef { name: "P".into(), supertype: None, span: span() }],
        entities: vec![EntityDef { name: "bob".into(), ty: TypeId(0), span: span() }],
        conditions: conditions
            .iter()
            .map(|(name, p)| ConditionDef {
                name: name.to_string(),
                params: params(p),
                exclusive: false,
                span: span(),
            })
            .collect(),
        skills: skills
            .iter()
            .map(|(name, p)| SkillDef {
                name: name.to_string(),
                params: params(p),
                pre: Vec::new(),
                post: Vec::new(),
                del: Vec::new(),
                cost: 1.0,
                decorators: Default::default(),
                span: span(),
                decl_span: span(),
            })
            .collect(),
        tasks: tasks
            .iter()
            .map(|name| Task { name: name.to_string(), goals: Vec::new(), span: span() })
            .collect(),
    }
}

/// `Fallback(condition 0, action 0)`, every argument `bob`.
fn tree(m: &Model, task: &str) -> Bt {
    let atom =
        GroundAtom { condition: ConditionId(0), args: vec![EntityId(0); m.conditions[0].params.len()] };
    let action = GroundAction { skill: SkillId(0), args: vec![EntityId(0); m.skills[0].params.len()] };
    let node =
        |kind, parent: Option<NodeId>, children: Vec<NodeId>| BtNode { kind, parent, children, span: span() };
    Bt {
        task: task.to_string(),
        nodes: vec![
            node(NodeKind::Fallback, None, vec![NodeId(1), NodeId(2)]),
            node(NodeKind::Condition(atom), Some(NodeId(0)), Vec::new()),
            node(NodeKind::Action(action), Some(NodeId(0)), Vec::new()),
        ],
        goals: Vec::new(),
    }
}

#[test]
fn names_btcpp_accepts_are_kept() {
    let m = model(&[("RobotAt", &["target"])], &[("MoveTo", &["target"])], &["Fetch"]);
    let names = BtcppNames::new(&m, []);
    assert_eq!((names.condition(ConditionId(0)), names.skill(SkillId(0))), ("RobotAt", "MoveTo"));
    assert_eq!(names.skill_ports(SkillId(0)), ["target"]);
    assert_eq!(names.tree("Fetch"), "Fetch");
    assert!(names.renamed().is_empty());
}

#[test]
fn builtins_shared_names_and_tasks_get_a_suffix_that_collides_with_nothing() {
    let m = model(
        &[("A", &[]), ("Script", &[]), ("Sleep_Action2", &[])],
        &[("A", &[]), ("Sleep", &[]), ("Sleep_Action", &[]), ("Recharge", &[])],
        &["Recharge", "Delay", "Delay_Task", "root"],
    );
    let names = BtcppNames::new(&m, []);
    let conditions: Vec<&str> = (0..3).map(|i| names.condition(ConditionId(i))).collect();
    let skills: Vec<&str> = (0..4).map(|i| names.skill(SkillId(i))).collect();
    assert_eq!(conditions, ["A_Condition", "Script_Condition", "Sleep_Action2"]);
    assert_eq!(skills, ["A_Action", "Sleep_Action3", "Sleep_Action", "Recharge"]);
    let trees: Vec<&str> =
        ["Recharge", "Delay", "Delay_Task", "root"].iter().map(|t| names.tree(t)).collect();
    assert_eq!(trees, ["Recharge_Task", "Delay_Task2", "Delay_Task", "root_Task"]);
    let kinds: Vec<RenamedKind> = names.renamed().iter().map(|r| r.kind).collect();
    assert_eq!(kinds.len(), 7, "{:?}", names.renamed());
    assert_eq!(
        names.describe(&m, &names.renamed()[0]),
        "condition A is the node A_Condition (a condition and a skill share the name)"
    );
    // The same model always gives the same names.
    let again = BtcppNames::new(&m, []);
    assert_eq!(names.renamed(), again.renamed());
}

#[test]
fn ports_btcpp_reserves_get_a_prefix() {
    assert!(is_allowed_port_name("target") && is_allowed_port_name("x_1"));
    for refused in ["name", "ID", "_x", "_skipIf", "été", "1a", ""] {
        assert!(!is_allowed_port_name(refused), "{refused}");
    }
    let m = model(&[("Met", &["name", "arg_name", "_x", "ok"])], &[("Meet", &["ID"])], &[]);
    let names = BtcppNames::new(&m, []);
    assert_eq!(names.condition_ports(ConditionId(0)), ["arg_name2", "arg_name", "arg__x", "ok"]);
    assert_eq!(names.skill_ports(SkillId(0)), ["arg_ID"]);
}

#[test]
fn the_xml_names_renamed_nodes_and_keeps_the_originals() {
    let m = model(&[("Greeted", &["name"])], &[("Sleep", &["name"])], &["Sleep"]);
    let xml = btcpp(&m, &[&tree(&m, "Sleep")], "Sleep");
    assert!(xml.contains("main_tree_to_execute=\"Sleep_Task\""), "{xml}");
    assert!(
        xml.contains("<Greeted arg_name=\"bob\"/>") && xml.contains("<Sleep_Action arg_name=\"bob\"/>"),
        "{xml}"
    );
    assert!(
        xml.contains("         skill Sleep is the node Sleep_Action (a BehaviorTree.CPP built-in node)\n"),
        "{xml}"
    );
    assert!(xml.contains("        <Action ID=\"Sleep_Action\">\n            <input_port name=\"arg_name\" type=\"std::string\">policyc parameter name</input_port>\n            <MetadataFields><Metadata policyc_name=\"Sleep\"/></MetadataFields>\n        </Action>\n"), "{xml}");
}

#[test]
fn the_header_has_one_class_per_node_used_and_registers_the_xml_ids() {
    let m = model(
        &[("RobotAt", &["target"]), ("Unused", &[])],
        &[("Sleep", &["new", "_x"]), ("Idle", &[])],
        &["Go"],
    );
    let bt = tree(&m, "Go");
    let namespace = default_namespace("Go");
    assert_eq!(namespace, "policyc::Go");
    assert_eq!(default_namespace("delete"), "policyc::delete_");
    let header = btcpp_nodes(&m, &[&bt], "Go", &namespace);
    assert!(header.starts_with("// BehaviorTree.CPP 4 node skeletons"), "{header}");
    assert!(header.contains("THIS IS A SKELETON BY DESIGN"));
    assert!(header.contains("namespace policyc::Go\n{\n"));
    assert!(header.contains("class SleepAction : public BT::StatefulActionNode\n"), "{header}");
    assert!(header.contains("class RobotAtCondition : public BT::ConditionNode\n"), "{header}");
    assert!(!header.contains("Unused") && !header.contains("IdleAction"), "only the nodes the trees use");
    assert!(header.contains("BT::InputPort<std::string>(\"new\", \"new: P\"),"), "{header}");
    assert!(header.contains("BT::InputPort<std::string>(\"arg__x\", \"_x: P\"),"), "{header}");
    assert!(
        header.contains("const std::string new_ = requireInput(*this, \"new\");"),
        "a keyword gets a `_`"
    );
    assert!(header.contains("const std::string x = requireInput(*this, \"arg__x\");"), "{header}");
    assert!(header.contains("return { { \"policyc_name\", \"Sleep\" } };"), "{header}");
    let registered: Vec<&str> =
        header.lines().filter(|line| line.contains("factory.registerNodeType<")).map(str::trim).collect();
    assert_eq!(
        registered,
        [
            "factory.registerNodeType<SleepAction>(\"Sleep_Action\");",
            "factory.registerNodeType<RobotAtCondition>(\"RobotAt\");"
        ]
    );
    assert_eq!(btcpp_nodes(&m, &[&bt], "Go", &namespace), header, "deterministic");
}
