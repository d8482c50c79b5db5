//! The BT emitters on hand-built trees: exact text, valid dot, the documented JSON schema, and
//! BehaviorTree.CPP v4 XML checked with quick-xml (well-formed, v4 root attributes, one
//! BehaviorTree per task, a TreeNodesModel entry with matching ports for every node ID used).
#![allow(clippy::unwrap_used)]

use std::collections::{BTreeMap, BTreeSet};

use policyc_ir::bt::{Bt, BtGoal, BtNode, NodeId, NodeKind};
use policyc_ir::emit::bt::{btcpp, dot, json, text};
use policyc_ir::model::{
    ConditionDef, ConditionId, EntityDef, EntityId, GoalKind, GroundAction, GroundAtom, Model, ParamDef,
    SkillDef, SkillId, TypeDef, TypeId,
};
use policyc_syntax::{FileId, Span};
use quick_xml::events::Event;

fn span(start: u32) -> Span {
    Span { file: FileId(0), start, end: start + 3 }
}

fn params(names: &[&str]) -> Vec<ParamDef> {
    names.iter().map(|n| ParamDef { name: n.to_string(), ty: TypeId(0), span: span(0) }).collect()
}

/// The stdlib's conditions and skills that the baseline uses (effects are irrelevant here).
fn model(entity_names: &[&str]) -> Model {
    let condition = |name: &str, p: &[&str]| ConditionDef {
        name: name.into(),
        params: params(p),
        exclusive: false,
        span: span(1),
    };
    let skill = |name: &str, p: &[&str]| SkillDef {
        name: name.into(),
        params: params(p),
        pre: Vec::new(),
        post: Vec::new(),
        del: Vec::new(),
        cost: 1.0,
        decorators: Default::default(),
        span: span(2),
        decl_span: span(2),
    };
    Model {
        types: vec![TypeDef { name: "Location".into(), supertype: None, span: span(0) }],
        entities: entity_names
            .iter()
            .map(|n| EntityDef { name: n.to_string(), ty: TypeId(0), span: span(0) })
            .collect(),
        conditions: vec![
            condition("ObjectAt", &["o", "at"]),
            condition("InHand", &["o"]),
            condition("RobotAt", &["target"]),
            condition("BatteryOk", &[]),
        ],
        skills: vec![
            skill("MoveTo", &["target"]),
            skill("Pick", &["o"]),
            skill("Place", &["o", "at"]),
            skill("Recharge", &[]),
        ],
        tasks: Vec::new(),
    }
}

/// A tree written as nested tuples, flattened into pre-order with parent links.
enum Spec {
    Seq(Vec<Spec>),
    Fall(Vec<Spec>),
    Cond(u32, Vec<u32>),
    Act(u32, Vec<u32>),
}

fn build(task: &str, root: Spec) -> Bt {
    let mut nodes: Vec<BtNode> = Vec::new();
    let mut stack = vec![(root, None::<NodeId>)];
    while let Some((spec, parent)) = stack.pop() {
        let id = NodeId(nodes.len() as u32);
        let (kind, children) = match spec {
            Spec::Seq(c) => (NodeKind::Sequence, c),
            Spec::Fall(c) => (NodeKind::Fallback, c),
            Spec::Cond(c, args) => (
                NodeKind::Condition(GroundAtom {
                    condition: ConditionId(c),
                    args: args.into_iter().map(EntityId).collect(),
                }),
                Vec::new(),
            ),
            Spec::Act(s, args) => (
                NodeKind::Action(GroundAction {
                    skill: SkillId(s),
                    args: args.into_iter().map(EntityId).collect(),
                }),
                Vec::new(),
            ),
        };
        nodes.push(BtNode { kind, children: Vec::new(), parent, span: span(10 + id.0) });
        if let Some(p) = parent {
            nodes[p.index()].children.push(id);
        }
        for child in children.into_iter().rev() {
            stack.push((child, Some(id)));
        }
    }
    let atom = GroundAtom { condition: ConditionId(0), args: vec![EntityId(0), EntityId(1)] };
    Bt {
        task: task.into(),
        nodes,
        goals: vec![BtGoal { kind: GoalKind::Achieve, atom, subtree: Bt::ROOT, span: span(5) }],
    }
}

/// The paper's baseline (entities: 0 = cube, 1 = delivery).
fn baseline(task: &str) -> Bt {
    use Spec::*;
    build(
        task,
        Fall(vec![
            Cond(0, vec![0, 1]),
            Seq(vec![
                Fall(vec![
                    Cond(1, vec![0]),
                    Seq(vec![Fall(vec![Cond(2, vec![0]), Act(0, vec![0])]), Act(1, vec![0])]),
                ]),
                Fall(vec![Cond(2, vec![1]), Act(0, vec![1])]),
                Act(2, vec![0, 1]),
            ]),
        ]),
    )
}

fn recharge(task: &str) -> Bt {
    use Spec::*;
    build(task, Seq(vec![Fall(vec![Cond(3, vec![]), Act(3, vec![])])]))
}

#[test]
fn text_is_one_indented_line_per_node() {
    let m = model(&["cube", "delivery"]);
    let bt = baseline("Fetch");
    assert_eq!(bt.len(), 14);
    let expected = "\
[o] Fallback
    ? ObjectAt(cube, delivery)
    [-] Sequence
        [o] Fallback
            ? InHand(cube)
            [-] Sequence
                [o] Fallback
                    ? RobotAt(cube)
                    ! MoveTo(cube)
                ! Pick(cube)
        [o] Fallback
            ? RobotAt(delivery)
            ! MoveTo(delivery)
        ! Place(cube, delivery)
";
    assert_eq!(text(&m, &bt), expected);
}

#[test]
fn dot_has_one_statement_per_node_and_edge_and_escapes_labels() {
    let m = model(&["cu\"be", "deli\\very"]);
    let bt = baseline("Fe\"tch");
    let out = dot(&m, &bt);
    assert!(out.starts_with("digraph \"Fe\\\"tch\" {\n"), "{out}");
    assert!(out.ends_with("}\n"));
    assert_eq!(out.matches(" -> ").count(), 13);
    assert_eq!(out.matches("[label=").count(), 14);
    assert!(out.contains("n1 [label=\"ObjectAt(cu\\\"be, deli\\\\very)\", shape=ellipse];"), "{out}");
    assert!(out.contains("n0 [label=\"? Fallback\", shape=octagon];"));
    assert!(out.contains("n2 [label=\"→ Sequence\", shape=box];"));
    assert!(out.contains("n0 -> n1;\n    n0 -> n2;"));
    // Every quote inside a label is escaped: unescaped quotes come in pairs on every line.
    for line in out.lines() {
        let unescaped = line.replace("\\\\", "").replace("\\\"", "");
        assert_eq!(unescaped.matches('"').count() % 2, 0, "{line}");
    }
}

#[test]
fn json_follows_the_documented_schema() {
    let m = model(&["cube", "delivery"]);
    let bt = baseline("Fetch");
    let value: serde_json::Value = serde_json::from_str(&json(&m, &bt)).unwrap();
    assert_eq!(value["schema"], "policyc-bt/1");
    assert_eq!(value["task"], "Fetch");
    assert_eq!(value["root"], 0);
    let goal = &value["goals"][0];
    assert_eq!(goal["kind"], "goal");
    assert_eq!(goal["name"], "ObjectAt");
    assert_eq!(goal["args"], serde_json::json!(["cube", "delivery"]));
    assert_eq!(goal["subtree"], 0);
    assert_eq!(goal["span"], serde_json::json!({"file": 0, "start": 5, "end": 8}));
    let nodes = value["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 14);
    assert_eq!(
        nodes[0],
        serde_json::json!({"id": 0, "kind": "Fallback", "parent": null, "children": [1, 2], "span": {"file": 0, "start": 10, "end": 13}})
    );
    assert_eq!(
        nodes[13],
        serde_json::json!({"id": 13, "kind": "Action", "name": "Place", "args": ["cube", "delivery"], "parent": 2, "children": [], "span": {"file": 0, "start": 23, "end": 26}})
    );
    for (i, node) in nodes.iter().enumerate() {
        assert_eq!(node["id"], i);
        for child in node["children"].as_array().unwrap() {
            assert_eq!(nodes[child.as_u64().unwrap() as usize]["parent"], i);
        }
    }
    // Key order is part of the schema (stable output).
    let raw = json(&m, &bt);
    let first = raw.find("\"schema\"").unwrap();
    assert!(
        first < raw.find("\"task\"").unwrap()
            && raw.find("\"goals\"").unwrap() < raw.find("\"nodes\"").unwrap()
    );
}

/// Numbers of every width (ids past 10k, offsets up to `u32::MAX`) and spans that repeat,
/// alternate and collide, as the emitter's number formatting and span cache see them.
#[test]
fn json_numbers_and_spans_round_trip_on_a_wide_tree() {
    let m = model(&["cube", "delivery"]);
    let edges = [0, 1, 9, 10, 99, 100, 999, 1_000, 65_535, 99_999, 100_000, 4_294_967_294, u32::MAX];
    let span_of = |i: u32| -> Span {
        match i % 5 {
            // A few spans that repeat all over the tree.
            0 | 1 => Span { file: FileId(i % 3), start: 100 + i % 4, end: 200 + i % 4 },
            // Every width of number.
            2 => {
                let edge = edges[(i as usize / 5) % edges.len()];
                Span { file: FileId(edge), start: edge, end: edge }
            }
            // Distinct spans, more than the cache holds.
            _ => Span { file: FileId(0), start: i.wrapping_mul(2_654_435_761), end: i * 7 },
        }
    };
    let count = 12_000u32;
    let mut nodes =
        vec![BtNode { kind: NodeKind::Sequence, children: Vec::new(), parent: None, span: span_of(0) }];
    for i in 1..count {
        let kind = if i % 2 == 0 {
            NodeKind::Condition(GroundAtom { condition: ConditionId(2), args: vec![EntityId(i % 2)] })
        } else {
            NodeKind::Sequence
        };
        nodes.push(BtNode { kind, children: Vec::new(), parent: Some(Bt::ROOT), span: span_of(i) });
        nodes[0].children.push(NodeId(i));
    }
    let bt = Bt { task: "Wide".into(), nodes, goals: Vec::new() };
    let value: serde_json::Value = serde_json::from_str(&json(&m, &bt)).unwrap();
    let nodes = value["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), count as usize);
    for (i, node) in nodes.iter().enumerate() {
        let expected = span_of(i as u32);
        assert_eq!(node["id"], i);
        assert_eq!(
            node["span"],
            serde_json::json!({"file": expected.file.0, "start": expected.start, "end": expected.end})
        );
        assert_eq!(node["parent"], if i == 0 { serde_json::Value::Null } else { serde_json::json!(0) });
    }
    let children: Vec<u64> =
        nodes[0]["children"].as_array().unwrap().iter().map(|c| c.as_u64().unwrap()).collect();
    assert_eq!(children, (1..count as u64).collect::<Vec<_>>());
}

#[test]
fn json_escapes_strings() {
    let m = model(&["a\"b\\c\nd", "delivery"]);
    let bt = baseline("T\u{1}");
    let value: serde_json::Value = serde_json::from_str(&json(&m, &bt)).unwrap();
    assert_eq!(value["task"], "T\u{1}");
    assert_eq!(value["nodes"][1]["args"][0], "a\"b\\c\nd");
}

/// What the XML says: root attributes, trees (ID → leaf tags with attributes), and the model.
#[derive(Default, Debug)]
struct Parsed {
    root: BTreeMap<String, String>,
    trees: Vec<String>,
    /// Leaves used in trees: (tag, attribute names).
    leaves: Vec<(String, BTreeSet<String>)>,
    composites: BTreeSet<String>,
    /// TreeNodesModel: ID → (kind, ports).
    model: BTreeMap<String, (String, BTreeSet<String>)>,
}

fn attributes(e: &quick_xml::events::BytesStart<'_>) -> BTreeMap<String, String> {
    e.attributes()
        .map(|a| {
            let a = a.unwrap();
            let key = a.key.as_ref().to_string();
            (key, a.normalized_value(quick_xml::XmlVersion::Implicit1_0).unwrap().into_owned())
        })
        .collect()
}

fn parse(xml: &str) -> Parsed {
    let mut reader = quick_xml::Reader::from_str(xml);
    reader.config_mut().check_end_names = true;
    let mut parsed = Parsed::default();
    let mut path: Vec<String> = Vec::new();
    let mut model_entry: Option<(String, String)> = None;
    loop {
        let event = reader.read_event().unwrap();
        let (e, empty) = match &event {
            Event::Start(e) => (e.clone(), false),
            Event::Empty(e) => (e.clone(), true),
            Event::End(_) => {
                path.pop();
                if path.last().map(String::as_str) == Some("TreeNodesModel") {
                    model_entry = None;
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let tag = e.name().as_ref().to_string();
        let attrs = attributes(&e);
        let parent = path.last().cloned().unwrap_or_default();
        match (parent.as_str(), tag.as_str()) {
            ("", "root") => parsed.root = attrs,
            ("root", "BehaviorTree") => parsed.trees.push(attrs["ID"].clone()),
            ("root", "TreeNodesModel") => {}
            ("TreeNodesModel", kind) => {
                let id = attrs["ID"].clone();
                parsed.model.insert(id.clone(), (kind.to_string(), BTreeSet::new()));
                model_entry = Some((id, kind.to_string()));
            }
            (_, "input_port") => {
                let (id, _) = model_entry.clone().unwrap();
                parsed.model.get_mut(&id).unwrap().1.insert(attrs["name"].clone());
            }
            (_, "ReactiveSequence" | "ReactiveFallback") => {
                parsed.composites.insert(tag.clone());
            }
            (_, "AlwaysSuccess") => {}
            _ => parsed.leaves.push((tag.clone(), attrs.keys().cloned().collect())),
        }
        if !empty {
            path.push(tag);
        }
    }
    parsed
}

#[test]
fn btcpp_is_loadable_v4_xml_with_a_complete_node_model() {
    let m = model(&["cube", "delivery"]);
    let (fetch, battery) = (baseline("Fetch"), recharge("Battery"));
    let xml = btcpp(&m, &[&fetch, &battery], "Fetch");
    let parsed = parse(&xml);
    assert_eq!(parsed.root.get("BTCPP_format").map(String::as_str), Some("4"));
    assert_eq!(parsed.root.get("main_tree_to_execute").map(String::as_str), Some("Fetch"));
    assert_eq!(parsed.trees, ["Fetch", "Battery"]);
    assert_eq!(
        parsed.composites,
        BTreeSet::from(["ReactiveFallback".to_string(), "ReactiveSequence".to_string()])
    );
    assert_eq!(parsed.leaves.len(), 8 + 2);
    for (tag, attrs) in &parsed.leaves {
        let (kind, ports) =
            parsed.model.get(tag).unwrap_or_else(|| panic!("{tag} missing from TreeNodesModel"));
        assert_eq!(ports, attrs, "ports of {tag}");
        assert!(kind == "Action" || kind == "Condition");
    }
    let ids: BTreeSet<&String> = parsed.leaves.iter().map(|(t, _)| t).collect();
    assert_eq!(ids.len(), parsed.model.len(), "the model declares exactly the IDs used");
    assert_eq!(parsed.model["RobotAt"].0, "Condition");
    assert_eq!(parsed.model["MoveTo"].0, "Action");
    assert_eq!(parsed.model["Place"].1, BTreeSet::from(["o".to_string(), "at".to_string()]));
    assert!(xml.contains("<RobotAt target=\"cube\"/>"), "{xml}");
    assert!(xml.contains("<Place o=\"cube\" at=\"delivery\"/>"));
}

#[test]
fn btcpp_escapes_names_and_values() {
    let m = model(&["a&b", "<d>\"'"]);
    let bt = baseline("T&\"");
    let xml = btcpp(&m, &[&bt], "T&\"");
    let parsed = parse(&xml);
    assert_eq!(parsed.root["main_tree_to_execute"], "T&\"");
    assert_eq!(parsed.trees, ["T&\""]);
    assert!(xml.contains("<RobotAt target=\"&lt;d&gt;&quot;&apos;\"/>"), "{xml}");
}

#[test]
fn an_empty_sequence_gets_a_child_bt_cpp_accepts() {
    let m = model(&[]);
    let bt = build("Idle", Spec::Seq(Vec::new()));
    let xml = btcpp(&m, &[&bt], "Idle");
    assert!(
        xml.contains("<ReactiveSequence>\n            <AlwaysSuccess/>\n        </ReactiveSequence>"),
        "{xml}"
    );
    parse(&xml);
    assert_eq!(text(&m, &bt), "[-] Sequence\n");
}
