//! Emitters of the FSM targets: the text table, dot colours and escaping, JSON schema and
//! order, and SCXML well-formedness (parsed with quick-xml) and references.

mod common;

use std::collections::BTreeSet;

use common::{fetch_case, Step};
use policyc_ir::emit::fsm::{fsm_dot, fsm_json, fsm_scxml, hfsm_dot, hfsm_json, hfsm_scxml, hfsm_text};
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};
use quick_xml::events::Event;
use quick_xml::Reader;

/// Parsed SCXML: (root attributes, state ids with element name and depth, transitions
/// (event, cond, target)).
struct Scxml {
    root: Vec<(String, String)>,
    states: Vec<(String, String, usize)>,
    transitions: Vec<(Option<String>, Option<String>, Option<String>)>,
}

fn parse_scxml(xml: &str) -> Scxml {
    let mut reader = Reader::from_str(xml);
    let mut scxml = Scxml { root: Vec::new(), states: Vec::new(), transitions: Vec::new() };
    let mut depth = 0usize;
    loop {
        let event = reader.read_event().unwrap_or_else(|e| panic!("not well-formed: {e}\n{xml}"));
        let (element, is_empty) = match &event {
            Event::Start(e) => (Some(e.clone()), false),
            Event::Empty(e) => (Some(e.clone()), true),
            Event::End(_) => {
                depth -= 1;
                (None, false)
            }
            Event::Eof => break,
            _ => (None, false),
        };
        let Some(element) = element else { continue };
        let name = element.name().0.to_string();
        let attributes: Vec<(String, String)> = element
            .attributes()
            .map(|a| {
                let a = a.unwrap_or_else(|e| panic!("bad attribute: {e}"));
                {
                    let raw: &str = &a.value;
                    let value =
                        quick_xml::escape::unescape(raw).unwrap_or_else(|e| panic!("bad escape: {e}"));
                    (a.key.0.to_string(), value.into_owned())
                }
            })
            .collect();
        let get = |key: &str| attributes.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
        match name.as_str() {
            "scxml" => scxml.root = attributes.clone(),
            "state" | "final" => scxml.states.push((get("id").unwrap_or_default(), name.clone(), depth)),
            "transition" => scxml.transitions.push((get("event"), get("cond"), get("target"))),
            _ => {}
        }
        if !is_empty {
            depth += 1;
        }
    }
    assert_eq!(depth, 0, "unbalanced elements");
    scxml
}

fn check_references(scxml: &Scxml) {
    let ids: BTreeSet<&str> = scxml.states.iter().map(|(id, _, _)| id.as_str()).collect();
    assert_eq!(ids.len(), scxml.states.len(), "duplicate ids");
    for id in &ids {
        assert!(
            id.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
                && !id.starts_with(|c: char| c.is_ascii_digit()),
            "not an XML ID: {id}"
        );
    }
    for (event, cond, target) in &scxml.transitions {
        assert!(event.is_some() || cond.is_some(), "a transition needs an event or a cond");
        if let Some(target) = target {
            assert!(ids.contains(target.as_str()), "unknown target {target}");
        }
    }
    let root: Vec<(&str, &str)> = scxml.root.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    assert!(root.contains(&("xmlns", "http://www.w3.org/2005/07/scxml")));
    assert!(root.contains(&("version", "1.0")));
}

#[test]
fn scxml_of_the_baseline_fsm() {
    let case = fetch_case(Step::Baseline);
    let fsm = lower_fsm(&case.bt, &case.model);
    let scxml = parse_scxml(&fsm_scxml(&fsm, &case.model));
    check_references(&scxml);
    let states: Vec<(&str, &str)> =
        scxml.states.iter().map(|(id, el, _)| (id.as_str(), el.as_str())).collect();
    assert_eq!(
        states,
        [
            ("MoveTo_cube", "state"),
            ("Pick_cube", "state"),
            ("MoveTo_delivery", "state"),
            ("Place_cube_delivery", "state"),
            ("SELECTOR", "state"),
            ("SUCCESS", "final"),
        ]
    );
    assert!(scxml.root.contains(&("initial".to_string(), "SELECTOR".to_string())));
    // SELECTOR: the done guard and four select guards, as ECMAScript conditions.
    let conds: Vec<(String, String)> =
        scxml.transitions.iter().filter_map(|(_, c, t)| Some((c.clone()?, t.clone()?))).collect();
    assert_eq!(conds[0], ("ObjectAt('cube', 'delivery')".to_string(), "SUCCESS".to_string()));
    assert_eq!(
        conds[1],
        (
            "!ObjectAt('cube', 'delivery') && !InHand('cube') && !RobotAt('cube')".to_string(),
            "MoveTo_cube".to_string()
        )
    );
    assert_eq!(conds.len(), 5);
    // Five Running self-loops (four steps and SELECTOR) are targetless: a targeted self-loop
    // would exit and re-enter the state, restarting the skill.
    let running: Vec<_> =
        scxml.transitions.iter().filter(|(e, _, _)| e.as_deref() == Some("running")).collect();
    assert_eq!(running.len(), 5);
    assert!(running.iter().all(|(_, _, t)| t.is_none()));
}

#[test]
fn scxml_of_every_development_step_is_well_formed() {
    for step in [Step::Baseline, Step::Tuck, Step::SafeMove, Step::Dock, Step::Recharge, Step::RechargeDock] {
        let case = fetch_case(step);
        for fsm in [lower_fsm(&case.bt, &case.model), lower_seq_fsm(&case.bt, &case.model)] {
            let scxml = parse_scxml(&fsm_scxml(&fsm, &case.model));
            check_references(&scxml);
            assert_eq!(scxml.states.len(), fsm.states.len());
        }
        let hfsm = lower_hfsm(&case.bt, &case.model);
        let scxml = parse_scxml(&hfsm_scxml(&hfsm, &case.model));
        check_references(&scxml);
        // One <state> per container, three <final>s per control container, 3 root finals.
        let controls = hfsm.containers.iter().filter(|c| !c.kind.is_leaf()).count();
        let states = scxml.states.iter().filter(|(_, el, _)| el == "state").count();
        let finals = scxml.states.iter().filter(|(_, el, _)| el == "final").count();
        assert_eq!((states, finals), (hfsm.containers.len(), 3 * controls + 3), "{step:?}");
    }
}

#[test]
fn hfsm_scxml_nests_like_the_bt() {
    let case = fetch_case(Step::Baseline);
    let hfsm = lower_hfsm(&case.bt, &case.model);
    let scxml = parse_scxml(&hfsm_scxml(&hfsm, &case.model));
    let depth_of = |id: &str| scxml.states.iter().find(|(i, _, _)| i == id).map(|(_, _, d)| *d);
    // Fallback#0 (root) at depth 1 under <scxml>; MoveTo(cube) is 5 containers below it
    // (Sequence#2, Fallback#3, Sequence#5, Fallback#6).
    assert_eq!(depth_of("Fallback_0"), Some(1));
    assert_eq!(depth_of("Sequence_5"), Some(4));
    assert_eq!(depth_of("MoveTo_cube"), Some(6));
    assert_eq!(depth_of("SUCCESS"), Some(1));
}

#[test]
fn dot_colours_and_escaping() {
    let case = fetch_case(Step::Recharge);
    let fsm = lower_fsm(&case.bt, &case.model);
    let dot = fsm_dot(&fsm, &case.model);
    assert!(dot.contains("\"MoveTo(cube)\" -> \"MoveTo(cube)\" [color=gold, label=\"running\"];"), "{dot}");
    assert!(dot.contains("\"MoveTo(cube)\" -> \"Pick(cube)\" [color=forestgreen, label=\"success\"];"));
    assert!(dot.contains("\"MoveTo(cube)\" -> \"SELECTOR\" [color=red, label=\"failure\"];"));
    assert!(dot.contains("\"SELECTOR\" -> \"Recharge\" [color=blue, style=dashed, label=\"not BatteryOk\"];"));
    assert_eq!(dot.matches(" -> ").count(), fsm.transitions.len());
    let hdot = hfsm_dot(&lower_hfsm(&case.bt, &case.model), &case.model);
    assert_eq!(hdot.matches(" -> ").count(), 57);
    assert!(hdot.contains("color=gold") && hdot.contains("color=red") && hdot.contains("color=forestgreen"));
    // A task name with quotes is escaped.
    let mut odd = fsm.clone();
    odd.task = "say \"hi\"\\".into();
    assert!(fsm_dot(&odd, &case.model).starts_with("digraph \"fsm say \\\"hi\\\"\\\\\" {"));
    assert!(fsm_scxml(&odd, &case.model).contains("name=\"say &quot;hi&quot;\\\""));
}

#[test]
fn json_is_stable_and_complete() {
    let case = fetch_case(Step::SafeMove);
    let fsm = lower_fsm(&case.bt, &case.model);
    let json = fsm_json(&fsm, &case.model);
    assert_eq!(json, fsm_json(&lower_fsm(&case.bt, &case.model), &case.model));
    assert_eq!(json["target"], "fsm");
    assert_eq!(json["initial"], "SELECTOR");
    assert_eq!(json["plan"]["end"], "success");
    assert_eq!(
        json["plan"]["steps"],
        serde_json::json!(["MoveTo(cube)", "Pick(cube)", "MoveTo(delivery)", "Place(cube, delivery)"])
    );
    let states = json["states"].as_array().map(Vec::len);
    assert_eq!(states, Some(7));
    assert_eq!(json["states"][1]["kind"], "alternative");
    assert_eq!(json["states"][1]["primary"], "MoveTo(cube)");
    assert_eq!(
        json["transitions"][2],
        serde_json::json!({"source": "MoveTo(cube)", "target": "SafeMoveTo(cube)", "event": "failure", "bt_node": 8})
    );
    let select =
        json["transitions"].as_array().and_then(|t| t.iter().find(|t| t["role"] == "select").cloned());
    assert_eq!(
        select.map(|t| t["guard"].clone()),
        Some(serde_json::json!("not ObjectAt(cube, delivery) and not InHand(cube) and not RobotAt(cube)"))
    );
    let hjson = hfsm_json(&lower_hfsm(&case.bt, &case.model), &case.model);
    assert_eq!(hjson["flat"], serde_json::json!({"vertices": 18, "edges": 47}));
    assert_eq!(
        hjson["containers"][0]["wiring"][0],
        serde_json::json!({"child": 0, "outcome": "success", "to": {"exit": "success"}})
    );
}

#[test]
fn hfsm_text_shows_wiring() {
    let case = fetch_case(Step::Baseline);
    let text = hfsm_text(&lower_hfsm(&case.bt, &case.model), &case.model);
    assert!(text.starts_with("hfsm Fetch: 14 containers; flattened graph 17 vertices, 44 edges\n"));
    assert!(text.contains("  | ObjectAt(cube, delivery) failure -> Sequence#2\n"), "{text}");
    assert!(text.contains("    | Fallback#3 success -> Fallback#10\n"), "{text}");
}
