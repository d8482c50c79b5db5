//! `policyc diff`: its edit scripts as printed — applying a script to the old graph, edit by
//! edit, then renaming its nodes by the printed mapping gives the new graph (with labels when
//! the script follows the labeled mapping, up to labels when it follows the unlabeled one), and
//! the script has as many edits as the distances it is printed for; for every pair of the
//! README's diff table and every target, from the table output and from the JSON, which must
//! agree — and what it says of a distance it does not prove.

mod common;
use common::{fresh_dir, policyc, root, stderr, stdout};
use policyc_ir::analysis::ged::Graph;
use policyc_ir::Target;
use policyc_sema::{analyze, Options, Stdlib};
use std::collections::BTreeMap;

/// The README's table "Graph edit distance between the paper's development steps".
const PAIRS: [(&str, &str); 7] = [
    ("fetch", "recharge"),
    ("recharge", "recharge_dock"),
    ("five_cubes", "five_cubes_recharge"),
    ("five_cubes_per_object", "five_cubes_recharge_per_object"),
    ("fetch", "safe_move"),
    ("fetch", "tuck_arm"),
    ("recharge", "emergency_stop"),
];

const TARGETS: [(&str, Target); 4] =
    [("bt", Target::Bt), ("fsm", Target::Fsm), ("seq-fsm", Target::SeqFsm), ("hfsm", Target::Hfsm)];

/// The graph `policyc diff` compares for an example and a target.
fn graph(name: &str, target: Target) -> Graph {
    let text = std::fs::read_to_string(root().join(format!("examples/{name}.pol"))).expect("example");
    let analysis = analyze(name, &text, &Stdlib, Options::default());
    analysis.compiled(0).expect("a BT").graph(target)
}

/// A graph by node names: name → label, and the multiset of (source, target, label) edges.
#[derive(Debug, PartialEq, Eq)]
struct Named {
    nodes: BTreeMap<String, String>,
    edges: BTreeMap<(String, String, String), usize>,
}

impl Named {
    fn of(graph: &Graph) -> Named {
        let mut nodes = BTreeMap::new();
        for node in &graph.nodes {
            assert!(
                nodes.insert(node.name.clone(), node.label.clone()).is_none(),
                "repeated name {}",
                node.name
            );
        }
        let mut edges = BTreeMap::new();
        for edge in &graph.edges {
            let key = (
                graph.nodes[edge.source].name.clone(),
                graph.nodes[edge.target].name.clone(),
                edge.label.clone(),
            );
            *edges.entry(key).or_insert(0) += 1;
        }
        Named { nodes, edges }
    }

    /// The same graph without labels.
    fn structure(&self) -> Named {
        let nodes = self.nodes.keys().map(|n| (n.clone(), String::new())).collect();
        let mut edges = BTreeMap::new();
        for ((s, t, _), count) in &self.edges {
            *edges.entry((s.clone(), t.clone(), String::new())).or_insert(0) += count;
        }
        Named { nodes, edges }
    }

    fn remove_edge(&mut self, key: (String, String, String)) -> Result<(), String> {
        match self.edges.get_mut(&key) {
            Some(count) if *count > 1 => *count -= 1,
            Some(_) => {
                self.edges.remove(&key);
            }
            None => return Err(format!("no edge {key:?}")),
        }
        Ok(())
    }

    /// Apply one printed edit.
    fn apply(&mut self, edit: &str) -> Result<(), String> {
        let (verb, rest) = edit.split_once(' ').ok_or("no verb")?;
        let (noun, rest) = rest.split_once(' ').ok_or("no noun")?;
        match (verb, noun) {
            ("add" | "remove", "node") => {
                let (name, label) = name_and_label(rest)?;
                if verb == "add" {
                    if self.nodes.insert(name.clone(), label).is_some() {
                        return Err(format!("{name} exists"));
                    }
                } else {
                    if self.nodes.remove(&name) != Some(label) {
                        return Err(format!("no node {name} with that label"));
                    }
                    if self.edges.keys().any(|(s, t, _)| *s == name || *t == name) {
                        return Err(format!("{name} removed with edges left"));
                    }
                }
            }
            ("relabel", "node") => {
                let (name, from, to) = relabel(rest)?;
                match self.nodes.get_mut(&name) {
                    Some(label) if *label == from => *label = to,
                    _ => return Err(format!("no node {name} [{from}]")),
                }
            }
            ("add" | "remove", "edge") => {
                let (source, rest) = rest.split_once(" -> ").ok_or("no arrow")?;
                let (target, label) = match rest.split_once(" [") {
                    Some((target, label)) => {
                        (target.to_string(), label.strip_suffix(']').ok_or("no ]")?.to_string())
                    }
                    None => (rest.to_string(), String::new()),
                };
                for end in [source, target.as_str()] {
                    if !self.nodes.contains_key(end) {
                        return Err(format!("no node {end}"));
                    }
                }
                let key = (source.to_string(), target, label);
                if verb == "add" {
                    *self.edges.entry(key).or_insert(0) += 1;
                } else {
                    self.remove_edge(key)?;
                }
            }
            ("relabel", "edge") => {
                let (source, rest) = rest.split_once(" -> ").ok_or("no arrow")?;
                let (target, from, to) = relabel(rest)?;
                self.remove_edge((source.to_string(), target.clone(), from))?;
                *self.edges.entry((source.to_string(), target, to)).or_insert(0) += 1;
            }
            _ => return Err("unknown edit".to_string()),
        }
        Ok(())
    }

    /// Rename nodes by old ↦ new, all at once.
    fn rename(&self, renamed: &[(String, String)]) -> Named {
        let map: BTreeMap<&str, &str> = renamed.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        let name = |n: &String| map.get(n.as_str()).map_or(n.clone(), |m| m.to_string());
        let nodes = self.nodes.iter().map(|(n, l)| (name(n), l.clone())).collect();
        let edges = self.edges.iter().map(|((s, t, l), c)| ((name(s), name(t), l.clone()), *c)).collect();
        Named { nodes, edges }
    }
}

/// `NAME [LABEL]`.
fn name_and_label(text: &str) -> Result<(String, String), String> {
    let (name, label) = text.split_once(" [").ok_or("no label")?;
    Ok((name.to_string(), label.strip_suffix(']').ok_or("no ]")?.to_string()))
}

/// `NAME [FROM] => [TO]`.
fn relabel(text: &str) -> Result<(String, String, String), String> {
    let (name, rest) = text.split_once(" [").ok_or("no label")?;
    let (from, to) = rest.split_once("] => [").ok_or("no =>")?;
    Ok((name.to_string(), from.to_string(), to.strip_suffix(']').ok_or("no ]")?.to_string()))
}

/// One printed script: the distances it is for, the mapping it follows, renamed nodes, edits.
#[derive(Debug, PartialEq, Eq)]
struct Printed {
    distances: Vec<String>,
    follows: String,
    renamed: Vec<(String, String)>,
    edits: Vec<String>,
}

fn parse_table(text: &str) -> (u64, u64, Vec<Printed>) {
    let ged = |prefix: &str| -> u64 {
        let line = text.lines().find_map(|l| l.strip_prefix(prefix)).expect(prefix);
        line.trim().split(' ').next().and_then(|n| n.parse().ok()).expect("a proved distance")
    };
    let (unlabeled, labeled) = (ged("unlabeled GED:"), ged("labeled GED:"));
    let mut scripts: Vec<Printed> = Vec::new();
    if text.lines().any(|l| l == "no changes") {
        // One script for both distances, with no edit and no node renamed.
        let both = vec!["unlabeled".to_string(), "labeled".to_string()];
        scripts.push(Printed {
            distances: both,
            follows: "labeled".to_string(),
            renamed: vec![],
            edits: vec![],
        });
    }
    for line in text.lines() {
        if let Some(head) = line.strip_prefix("edit script of ") {
            let (distances, follows) = if let Some(rest) = head.strip_prefix("both GEDs (the ") {
                let follows = rest.split(' ').next().expect("a mapping").to_string();
                (vec!["unlabeled".to_string(), "labeled".to_string()], follows)
            } else {
                let only = head.strip_prefix("the ").and_then(|r| r.split(' ').next()).expect("one GED");
                (vec![only.to_string()], only.to_string())
            };
            let count: usize = head
                .split("; ")
                .nth(1)
                .and_then(|r| r.split(' ').next())
                .and_then(|n| n.parse().ok())
                .expect("an edit count");
            scripts.push(Printed {
                distances,
                follows,
                renamed: Vec::new(),
                edits: Vec::with_capacity(count),
            });
        } else if let Some(pair) = line.strip_prefix("    ") {
            let (old, new) = pair.split_once(" ↦ ").expect("old ↦ new");
            scripts.last_mut().expect("a script").renamed.push((old.to_string(), new.to_string()));
        } else if let Some(edit) = line.strip_prefix("  ") {
            if edit != "renamed (old ↦ new):" {
                scripts.last_mut().expect("a script").edits.push(edit.to_string());
            }
        }
    }
    (unlabeled, labeled, scripts)
}

fn parse_json(value: &serde_json::Value) -> (u64, u64, Vec<Printed>) {
    let strings = |v: &serde_json::Value| -> Vec<String> {
        v.as_array().expect("array").iter().map(|s| s.as_str().expect("string").to_string()).collect()
    };
    let scripts = value["scripts"]
        .as_array()
        .expect("scripts")
        .iter()
        .map(|s| Printed {
            distances: strings(&s["distances"]),
            follows: s["follows"].as_str().expect("follows").to_string(),
            renamed: s["renamed"]
                .as_array()
                .expect("renamed")
                .iter()
                .map(|r| {
                    (r["old"].as_str().expect("old").to_string(), r["new"].as_str().expect("new").to_string())
                })
                .collect(),
            edits: strings(&s["edits"]),
        })
        .collect();
    for distance in ["unlabeled", "labeled"] {
        assert_eq!(value[distance]["exact"], true, "{distance}: {value}");
    }
    (
        value["unlabeled"]["ged"].as_u64().expect("ged"),
        value["labeled"]["ged"].as_u64().expect("ged"),
        scripts,
    )
}

#[test]
fn printed_scripts_turn_the_old_graph_into_the_new_one() {
    let mut checked = 0;
    for (old, new) in PAIRS {
        for (target_name, target) in TARGETS {
            let what = format!("{old} -> {new} {target_name}");
            let (g1, g2) = (graph(old, target), graph(new, target));
            let (old_path, new_path) = (format!("examples/{old}.pol"), format!("examples/{new}.pol"));
            let args = ["diff", old_path.as_str(), new_path.as_str(), "--target", target_name];
            let table = policyc(&args);
            assert_eq!(table.status.code(), Some(0), "{what}: {}", stderr(&table));
            let json = policyc(&[&args[..], &["--format", "json"]].concat());
            assert_eq!(json.status.code(), Some(0), "{what}: {}", stderr(&json));
            let value: serde_json::Value = serde_json::from_str(&stdout(&json)).expect("JSON");
            let (unlabeled, labeled, scripts) = parse_json(&value);
            assert_eq!(parse_table(&stdout(&table)), (unlabeled, labeled, scripts), "{what}: table and JSON");
            let (_, _, scripts) = parse_json(&value);
            assert_eq!(scripts.len(), if unlabeled == labeled { 1 } else { 2 }, "{what}");
            for script in &scripts {
                for distance in &script.distances {
                    let ged = if distance == "unlabeled" { unlabeled } else { labeled };
                    assert_eq!(script.edits.len() as u64, ged, "{what}: {distance}: {:?}", script.edits);
                }
                let mut applied = Named::of(&g1);
                for edit in &script.edits {
                    applied.apply(edit).unwrap_or_else(|e| panic!("{what}: `{edit}`: {e}"));
                }
                let applied = applied.rename(&script.renamed);
                let expected = Named::of(&g2);
                if script.follows == "labeled" {
                    assert_eq!(applied, expected, "{what}: {:?}", script.edits);
                } else {
                    assert_eq!(applied.structure(), expected.structure(), "{what}: {:?}", script.edits);
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= PAIRS.len() * TARGETS.len());
}

/// The development step whose distances differ (FSM, tuck arm: unlabeled 5, labeled 7) prints
/// one script per distance and says which mapping each follows.
#[test]
fn differing_distances_print_one_script_each() {
    let out = policyc(&["diff", "examples/fetch.pol", "examples/tuck_arm.pol", "--target", "fsm"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("unlabeled GED: 5 (exact)\nlabeled GED:   7 (exact)\n"), "{text}");
    assert!(
        text.contains("edit script of the unlabeled GED (its mapping; 5 edits, labels not compared):\n"),
        "{text}"
    );
    assert!(text.contains("edit script of the labeled GED (its mapping; 7 edits):\n"), "{text}");
    assert!(text.contains("  add node TuckArm [Step TuckArm]\n"), "{text}");
}

/// A renumbered node is named once, by its old name, with the renaming printed: the HFSM of the
/// five-cube recharge step removes the root's entry into the old first child and enters the new
/// one, whose name the old HFSM already uses, so it is primed.
#[test]
fn renumbered_nodes_are_mapped_and_added_nodes_primed() {
    let out =
        policyc(&["diff", "examples/five_cubes.pol", "examples/five_cubes_recharge.pol", "--target", "hfsm"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("unlabeled GED: 14 (exact)\nlabeled GED:   14 (exact)\n"), "{text}");
    for line in [
        "    Fallback#1 ↦ Fallback#4\n",
        "    Fallback#1' ↦ Fallback#1\n",
        "  remove edge Sequence#0 -> Fallback#1 [entry]\n",
        "  add node Fallback#1' [Fallback]\n",
        "  add edge Sequence#0 -> Fallback#1' [entry]\n",
        "  add edge Fallback#1' -> Fallback#1 [success]\n",
    ] {
        assert!(text.contains(line), "{line:?} in\n{text}");
    }
    assert!(!text.contains("budget"), "{text}");
}

/// `entity cube1, …, cubeN: Object` fetched to one station.
fn many_cubes(dir: &std::path::Path, cubes: usize) -> String {
    let names: Vec<String> = (1..=cubes).map(|i| format!("cube{i}")).collect();
    let text = format!(
        "use moma\n\nentity {}: Object\nentity delivery: Location\n\ntask Many {{\n    goal ObjectAt(o, delivery) for o: Object\n}}\n",
        names.join(", ")
    );
    let path = dir.join(format!("many{cubes}.pol"));
    std::fs::write(&path, text).expect("write");
    path.display().to_string()
}

/// Graphs too large for the exact search (FSMs of 202 and 206 states: 41,612 node pairs, above
/// 40,000): the labeled distance is only bounds, and the output says the search was not run
/// instead of asking for a budget that would not help; JSON says why.
#[test]
fn a_distance_the_search_cannot_reach_says_why() {
    let dir = fresh_dir("diff", "too-large");
    let (old, new) = (many_cubes(&dir, 50), many_cubes(&dir, 51));
    let out = policyc(&["diff", &old, &new, "--target", "fsm"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("unlabeled GED: 20 (exact)\n"), "{text}");
    assert!(
        text.contains(
            "labeled GED:   between 20 and 22 (not proved: the exact search was not run, the graphs have \
             408 nodes and 41612 node pairs (its limits are 600 and 40000); a larger --budget does not \
             change that)\n"
        ),
        "{text}"
    );
    assert!(!text.contains("raise --budget"), "{text}");
    let json = policyc(&["diff", &old, &new, "--target", "fsm", "--format", "json"]);
    let value: serde_json::Value = serde_json::from_str(&stdout(&json)).expect("JSON");
    assert_eq!(value["labeled"]["exact"], false);
    assert_eq!(
        value["labeled"]["unproved"],
        serde_json::json!({"reason": "too-large", "nodes": 408, "pairs": 41612, "node_limit": 600, "pair_limit": 40000})
    );
    assert!(value["unlabeled"].get("unproved").is_none(), "{value}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A budget too small for the proof: both bounds, and the advice to raise the budget, which
/// would help (the default proves it).
#[test]
fn a_budget_too_small_for_the_proof_says_so() {
    let args = ["diff", "examples/five_cubes.pol", "examples/five_cubes_recharge.pol", "--target", "hfsm"];
    let out = policyc(&[&args[..], &["--budget", "1"]].concat());
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains(
            "unlabeled GED: between 12 and 14 (not proved within the budget of 1 node expansion; raise --budget)\n"
        ),
        "{text}"
    );
    let json = policyc(&[&args[..], &["--budget", "1", "--format", "json"]].concat());
    let value: serde_json::Value = serde_json::from_str(&stdout(&json)).expect("JSON");
    assert_eq!(value["unlabeled"]["unproved"], serde_json::json!({"reason": "budget", "budget": 1}));
}
