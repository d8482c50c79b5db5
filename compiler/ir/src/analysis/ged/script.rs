//! Edit scripts: the edits of a node mapping, written in one namespace.
//!
//! Every edit names nodes as the old graph (g1) does; an inserted g2 node keeps its g2 name,
//! primed (`Fallback#1'`) where g1 already has a node of that name, so no name means two
//! things. Where a kept node's name differs between the graphs (renumbered `Fallback#10` ↦
//! `Fallback#13`, or a state mapped to another), the script's `renamed` list says so: applying
//! the edits to g1 in order and then renaming by that list gives g2.
//!
//! The edits come in an order that can be applied one after the other: edge removals, node
//! removals (their edges are gone by then), node relabels, edge relabels, node insertions, edge
//! insertions; each group in g1's order (pairs in first-edge order), insertions in g2's.

use std::fmt;

use serde::Serialize;

use super::graph::Graph;
use crate::{HashMap, HashSet};

/// One edit. Names are the script's ([`EditScript`]): g1's, and inserted nodes' own.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "edit", rename_all = "kebab-case")]
pub enum Edit {
    RemoveEdge { source: String, target: String, label: String },
    RemoveNode { name: String, label: String },
    RelabelNode { name: String, from: String, to: String },
    RelabelEdge { source: String, target: String, from: String, to: String },
    AddNode { name: String, label: String },
    AddEdge { source: String, target: String, label: String },
}

/// `[label]` after a name, nothing for an empty edge label (BT edges have none).
fn edge_label(label: &str) -> String {
    if label.is_empty() {
        String::new()
    } else {
        format!(" [{label}]")
    }
}

impl fmt::Display for Edit {
    /// `remove edge Place(cube, delivery) -> SUCCESS [success]`, `remove node Pick(cube) [Step
    /// Pick(cube)]`, `relabel node MoveTo(cube) [Step MoveTo(cube)] => [Step SafeMoveTo(cube)]`,
    /// `relabel edge A -> B [success] => [failure,success]`, `add node Recharge [Connected
    /// Recharge]`, `add edge Recharge -> SELECTOR [failure,success]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Edit::RemoveEdge { source, target, label } => {
                write!(f, "remove edge {source} -> {target}{}", edge_label(label))
            }
            Edit::RemoveNode { name, label } => write!(f, "remove node {name} [{label}]"),
            Edit::RelabelNode { name, from, to } => write!(f, "relabel node {name} [{from}] => [{to}]"),
            Edit::RelabelEdge { source, target, from, to } => {
                write!(f, "relabel edge {source} -> {target} [{from}] => [{to}]")
            }
            Edit::AddNode { name, label } => write!(f, "add node {name} [{label}]"),
            Edit::AddEdge { source, target, label } => {
                write!(f, "add edge {source} -> {target}{}", edge_label(label))
            }
        }
    }
}

/// A script name that is not the g2 name of the same node.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Renamed {
    /// The name in the script: g1's, or an inserted node's primed name.
    pub old: String,
    /// The node's name in g2.
    pub new: String,
}

/// The edits that turn g1 into g2 under one node mapping, under the labeled or the unlabeled
/// cost: their number is the mapping's cost. Unlabeled, labels are not compared, so there are
/// no relabels and a kept node or edge keeps its g1 label; removed and added edges are chosen
/// among those whose labels differ.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct EditScript {
    pub labeled: bool,
    /// Script name ↦ g2 name, for every g2 node whose script name differs, in g1 order then
    /// inserted nodes in g2 order.
    pub renamed: Vec<Renamed>,
    pub edits: Vec<Edit>,
}

/// Names unique within one graph: a repeated name gets ` (2)`, ` (3)`, … (the first free).
fn unique_names(graph: &Graph) -> Vec<String> {
    let all: HashSet<&str> = graph.nodes.iter().map(|n| n.name.as_str()).collect();
    if all.len() == graph.nodes.len() {
        return graph.nodes.iter().map(|n| n.name.clone()).collect();
    }
    let mut seen: HashSet<String> = HashSet::default();
    graph
        .nodes
        .iter()
        .map(|node| {
            let mut name = node.name.clone();
            let mut k = 2;
            while seen.contains(&name) {
                name = format!("{} ({k})", node.name);
                k += 1;
                if all.contains(name.as_str()) {
                    // Another node's own name: keep looking.
                    name = node.name.clone();
                }
            }
            seen.insert(name.clone());
            name
        })
        .collect()
}

/// A graph's bundles: ordered pairs in first-edge order, every edge's label sorted by pair then
/// label, and each pair's range of them.
struct Bundles<'g> {
    order: Vec<(usize, usize)>,
    labels: Vec<&'g str>,
    range: HashMap<(usize, usize), (u32, u32)>,
}

impl<'g> Bundles<'g> {
    fn new(graph: &'g Graph) -> Bundles<'g> {
        let n = graph.nodes.len();
        let mut edges: Vec<((usize, usize), &str)> = graph
            .edges
            .iter()
            .filter(|e| e.source < n && e.target < n)
            .map(|e| ((e.source, e.target), e.label.as_str()))
            .collect();
        let mut range: HashMap<(usize, usize), (u32, u32)> =
            HashMap::with_capacity_and_hasher(edges.len(), Default::default());
        let order = edges
            .iter()
            .map(|&(pair, _)| pair)
            .filter(|&pair| range.insert(pair, (0, 0)).is_none())
            .collect();
        edges.sort_unstable();
        let mut start = 0;
        while start < edges.len() {
            let pair = edges[start].0;
            let end = start + edges[start..].iter().take_while(|e| e.0 == pair).count();
            range.insert(pair, (start as u32, end as u32));
            start = end;
        }
        Bundles { order, labels: edges.into_iter().map(|(_, l)| l).collect(), range }
    }

    /// The sorted labels of `pair`'s edges (empty when there are none).
    fn labels(&self, pair: (usize, usize)) -> &[&'g str] {
        match self.range.get(&pair) {
            Some(&(start, end)) => &self.labels[start as usize..end as usize],
            None => &[],
        }
    }
}

impl EditScript {
    /// The script of `mapping` (g1 node → g2 node or deleted; unmapped g2 nodes are inserted).
    pub fn new(g1: &Graph, g2: &Graph, mapping: &[Option<usize>], labeled: bool) -> EditScript {
        let names1 = unique_names(g1);
        let names2 = unique_names(g2);
        let image = |u: usize| mapping.get(u).copied().flatten().filter(|&v| v < g2.nodes.len());
        let mut inverse: Vec<Option<usize>> = vec![None; g2.nodes.len()];
        for u in 0..g1.nodes.len() {
            if let Some(v) = image(u) {
                inverse[v] = Some(u);
            }
        }
        // Script names of g2 nodes: the preimage's g1 name, or the node's own, primed until no
        // g1 node and no other inserted node has it.
        let mut taken: HashSet<String> = names1.iter().cloned().collect();
        let mut renamed = Vec::new();
        for (u, name) in names1.iter().enumerate() {
            if let Some(v) = image(u) {
                if *name != names2[v] {
                    renamed.push(Renamed { old: name.clone(), new: names2[v].clone() });
                }
            }
        }
        let script2: Vec<String> = (0..g2.nodes.len())
            .map(|v| match inverse[v] {
                Some(u) => names1[u].clone(),
                None => {
                    let mut name = names2[v].clone();
                    while taken.contains(&name) {
                        name.push('\'');
                    }
                    taken.insert(name.clone());
                    if name != names2[v] {
                        renamed.push(Renamed { old: name.clone(), new: names2[v].clone() });
                    }
                    name
                }
            })
            .collect();

        let mut removed_edges = Vec::new();
        let mut relabeled_edges = Vec::new();
        let mut added_edges = Vec::new();
        let (bundles1, bundles2) = (Bundles::new(g1), Bundles::new(g2));
        for &(a, b) in &bundles1.order {
            let own = bundles1.labels((a, b));
            let pair = image(a).zip(image(b));
            let other = pair.map_or(&[][..], |key| bundles2.labels(key));
            // The labels on one side only; labeled, the first of them are relabeled into each
            // other, unlabeled they are substituted for free.
            let (only_own, only_other) = multiset_difference(own, other);
            let paired = only_own.len().min(only_other.len());
            if only_own.is_empty() && only_other.is_empty() {
                continue;
            }
            let (source, target) = (&names1[a], &names1[b]);
            if labeled {
                for (from, to) in only_own.iter().zip(&only_other) {
                    relabeled_edges.push(Edit::RelabelEdge {
                        source: source.clone(),
                        target: target.clone(),
                        from: from.to_string(),
                        to: to.to_string(),
                    });
                }
            }
            for label in &only_own[paired..] {
                removed_edges.push(Edit::RemoveEdge {
                    source: source.clone(),
                    target: target.clone(),
                    label: label.to_string(),
                });
            }
            if pair.is_some() {
                for label in &only_other[paired..] {
                    added_edges.push(Edit::AddEdge {
                        source: source.clone(),
                        target: target.clone(),
                        label: label.to_string(),
                    });
                }
            }
        }
        for &(c, d) in &bundles2.order {
            let covered = match (inverse[c], inverse[d]) {
                (Some(a), Some(b)) => !bundles1.labels((a, b)).is_empty(),
                _ => false,
            };
            if !covered {
                for label in bundles2.labels((c, d)) {
                    added_edges.push(Edit::AddEdge {
                        source: script2[c].clone(),
                        target: script2[d].clone(),
                        label: label.to_string(),
                    });
                }
            }
        }

        let mut edits = removed_edges;
        for (u, node) in g1.nodes.iter().enumerate() {
            if image(u).is_none() {
                edits.push(Edit::RemoveNode { name: names1[u].clone(), label: node.label.clone() });
            }
        }
        if labeled {
            for (u, node) in g1.nodes.iter().enumerate() {
                if let Some(v) = image(u) {
                    if g2.nodes[v].label != node.label {
                        edits.push(Edit::RelabelNode {
                            name: names1[u].clone(),
                            from: node.label.clone(),
                            to: g2.nodes[v].label.clone(),
                        });
                    }
                }
            }
        }
        edits.extend(relabeled_edges);
        for (v, node) in g2.nodes.iter().enumerate() {
            if inverse[v].is_none() {
                edits.push(Edit::AddNode { name: script2[v].clone(), label: node.label.clone() });
            }
        }
        edits.extend(added_edges);
        EditScript { labeled, renamed, edits }
    }

    /// The edits as text, one line each.
    pub fn lines(&self) -> Vec<String> {
        self.edits.iter().map(Edit::to_string).collect()
    }

    /// Apply the edits to `g1` in order, then rename by `renamed`: a graph equal to g2 up to the
    /// order of nodes and edges (unlabeled: up to labels too). Errors name the first edit that
    /// does not apply (a node or edge that is not there, a node removed with edges left).
    pub fn apply(&self, g1: &Graph) -> Result<Graph, String> {
        let names1 = unique_names(g1);
        let mut nodes: Vec<Option<(String, String)>> = names1
            .iter()
            .zip(&g1.nodes)
            .map(|(name, node)| Some((name.clone(), node.label.clone())))
            .collect();
        let mut index: HashMap<String, usize> =
            names1.iter().cloned().enumerate().map(|(i, n)| (n, i)).collect();
        let mut edges: Vec<Option<(usize, usize, String)>> = g1
            .edges
            .iter()
            .filter(|e| e.source < g1.nodes.len() && e.target < g1.nodes.len())
            .map(|e| Some((e.source, e.target, e.label.clone())))
            .collect();
        for edit in &self.edits {
            let find = |index: &HashMap<String, usize>, name: &str| {
                index.get(name).copied().ok_or_else(|| format!("{edit}: no node {name}"))
            };
            let find_edge = |edges: &[Option<(usize, usize, String)>], s: usize, t: usize, label: &str| {
                edges
                    .iter()
                    .position(|e| e.as_ref().is_some_and(|(a, b, l)| (*a, *b) == (s, t) && l == label))
                    .ok_or_else(|| format!("{edit}: no such edge"))
            };
            match edit {
                Edit::RemoveEdge { source, target, label } => {
                    let (s, t) = (find(&index, source)?, find(&index, target)?);
                    let e = find_edge(&edges, s, t, label)?;
                    edges[e] = None;
                }
                Edit::RemoveNode { name, label } => {
                    let u = find(&index, name)?;
                    if nodes[u].as_ref().is_some_and(|(_, l)| l != label) {
                        return Err(format!("{edit}: its label is not {label}"));
                    }
                    if edges.iter().flatten().any(|(a, b, _)| *a == u || *b == u) {
                        return Err(format!("{edit}: it still has edges"));
                    }
                    nodes[u] = None;
                    index.remove(name);
                }
                Edit::RelabelNode { name, from, to } => {
                    let u = find(&index, name)?;
                    match &mut nodes[u] {
                        Some((_, label)) if label == from => *label = to.clone(),
                        _ => return Err(format!("{edit}: its label is not {from}")),
                    }
                }
                Edit::RelabelEdge { source, target, from, to } => {
                    let (s, t) = (find(&index, source)?, find(&index, target)?);
                    let e = find_edge(&edges, s, t, from)?;
                    edges[e] = Some((s, t, to.clone()));
                }
                Edit::AddNode { name, label } => {
                    if index.contains_key(name) {
                        return Err(format!("{edit}: a node {name} exists"));
                    }
                    index.insert(name.clone(), nodes.len());
                    nodes.push(Some((name.clone(), label.clone())));
                }
                Edit::AddEdge { source, target, label } => {
                    let (s, t) = (find(&index, source)?, find(&index, target)?);
                    edges.push(Some((s, t, label.clone())));
                }
            }
        }
        let renamed: HashMap<&str, &str> =
            self.renamed.iter().map(|r| (r.old.as_str(), r.new.as_str())).collect();
        let mut graph = Graph::default();
        let mut position = vec![usize::MAX; nodes.len()];
        for (u, node) in nodes.iter().enumerate() {
            if let Some((name, label)) = node {
                let name = renamed.get(name.as_str()).map_or(name.as_str(), |n| n);
                position[u] = graph.add_node(label.clone(), name);
            }
        }
        for (s, t, label) in edges.into_iter().flatten() {
            graph.add_edge(position[s], position[t], label);
        }
        Ok(graph)
    }
}

/// [`EditScript::new`]'s edits as text: the edits that turn g1 into g2 under `mapping`.
pub fn edit_script(g1: &Graph, g2: &Graph, mapping: &[Option<usize>], labeled: bool) -> Vec<String> {
    EditScript::new(g1, g2, mapping, labeled).lines()
}

/// Elements of `a` not matched in `b` and of `b` not matched in `a` (sorted multisets).
fn multiset_difference<'g>(a: &[&'g str], b: &[&'g str]) -> (Vec<&'g str>, Vec<&'g str>) {
    let (mut i, mut j) = (0, 0);
    let (mut only_a, mut only_b) = (Vec::new(), Vec::new());
    while i < a.len() || j < b.len() {
        match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) if x == y => {
                i += 1;
                j += 1;
            }
            (Some(x), Some(y)) if x < y => {
                only_a.push(*x);
                i += 1;
            }
            (Some(_), Some(y)) => {
                only_b.push(*y);
                j += 1;
            }
            (Some(x), None) => {
                only_a.push(*x);
                i += 1;
            }
            (None, Some(y)) => {
                only_b.push(*y);
                j += 1;
            }
            (None, None) => break,
        }
    }
    (only_a, only_b)
}
