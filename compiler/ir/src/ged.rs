//! Exact graph edit distance (SPEC §4, `policyc diff`) between two directed multigraphs with
//! unit costs: inserting, deleting or substituting a node or an edge costs 1.
//!
//! * Unlabeled (NetworkX's default, what the paper used): substituting a node or an edge is
//!   free, so only insertions and deletions count.
//! * Labeled: a node's label is its kind and atom/action (`Step MoveTo(cube)`, `Fallback`,
//!   `Action Pick(cube)`); an edge's label is its kind (FSM: the set of its transition kinds
//!   joined, e.g. `failure,success`; HFSM: `entry`/`running`/`success`/`failure`; BT: none).
//!   Substituting a node or edge by one with a different label costs 1, an equal label 0.
//!
//! Edges between the same ordered pair form a *bundle* (parallel edges, self-loops included).
//! Given a node mapping, the cheapest way to turn bundle A into bundle B keeps the equal labels
//! and substitutes or inserts/deletes the rest: `max(|A|, |B|) - |A ∩ B|` (multiset
//! intersection); with no labels that is `||A| - |B||`. So the GED is the minimum over node
//! mappings (each node of g1 to a node of g2 or deleted) of node costs plus bundle costs —
//! which handles self-loops and parallel edges exactly (NetworkX gets self-loops wrong).
//!
//! The result is proved: a lower bound equal to the cost of a mapping. Lower bounds: label and
//! degree multiset bounds, and a bipartite assignment bound (node cost plus the exact cost to
//! already-mapped nodes plus half a local bound on the remaining edges, solved by the Hungarian
//! method). Upper bounds: a structural matching (label refinement), the assignment's mapping,
//! and local search. Branch-and-bound runs only while the bounds differ, within a budget of
//! node expansions; when the budget runs out both bounds are returned with `exact: false`.

use crate::HashMap;

use serde::Serialize;

use crate::bt::Bt;
use crate::fsm::{Fsm, StateKind};
use crate::hfsm::{FlatVertex, Hfsm};
use crate::lower::names::{LocalMap, NameKey, NameKeys, Word};
use crate::model::Model;

/// One vertex of a graph to compare.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GraphNode {
    /// Compared by labeled GED: `Step MoveTo(cube)`.
    pub label: String,
    /// Shown in edit scripts: `MoveTo(cube)`, `SELECTOR`.
    pub name: String,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GraphEdge {
    pub source: usize,
    pub target: usize,
    pub label: String,
}

/// A directed multigraph with string labels, built from a compiled target so that graphs from
/// two files (with different ids) compare by name.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Graph {
    pub nodes: Vec<GraphNode>,
    pub edges: Vec<GraphEdge>,
}

impl Graph {
    pub fn add_node(&mut self, label: impl Into<String>, name: impl Into<String>) -> usize {
        self.nodes.push(GraphNode { label: label.into(), name: name.into() });
        self.nodes.len() - 1
    }

    pub fn add_edge(&mut self, source: usize, target: usize, label: impl Into<String>) {
        self.edges.push(GraphEdge { source, target, label: label.into() });
    }

    /// The BT as a tree: parent → child edges, unlabeled; nodes labeled `Fallback`,
    /// `Condition RobotAt(cube)`, `Action MoveTo(cube)`.
    pub fn of_bt(bt: &Bt, model: &Model) -> Graph {
        let mut graph = Graph::default();
        for index in 0..bt.len() {
            let id = crate::bt::NodeId(index as u32);
            let label = bt.node_label(model, id);
            graph.add_node(label.clone(), label);
        }
        for (index, node) in bt.nodes.iter().enumerate() {
            for child in &node.children {
                graph.add_edge(index, child.index(), "");
            }
        }
        graph
    }

    /// The FSM's metrics graph: one edge per distinct (source, target) pair, labeled with the
    /// set of its transition kinds.
    pub fn of_fsm(fsm: &Fsm, model: &Model) -> Graph {
        let mut graph = Graph::default();
        for id in fsm.state_ids() {
            graph.add_node(fsm.state_label(model, id), fsm.state(id).name.clone());
        }
        // The edges of `Fsm::graph` (one per distinct pair, in first-transition order, labelled
        // with its distinct label kinds in sorted order, comma-joined), built directly: the
        // petgraph and its per-edge `BTreeSet` cost more than the rest of this function.
        let mut position_of: HashMap<(usize, usize), usize> =
            HashMap::with_capacity_and_hasher(fsm.transitions.len(), Default::default());
        let mut pairs: Vec<((usize, usize), Vec<&'static str>)> = Vec::new();
        for transition in &fsm.transitions {
            let key = (transition.source.index(), transition.target.index());
            let position = *position_of.entry(key).or_insert_with(|| {
                pairs.push((key, Vec::new()));
                pairs.len() - 1
            });
            let labels = &mut pairs[position].1;
            let kind = transition.trigger.label_kind();
            if !labels.contains(&kind) {
                labels.push(kind);
            }
        }
        graph.edges.reserve(pairs.len());
        for ((source, target), mut labels) in pairs {
            labels.sort_unstable();
            graph.add_edge(source, target, labels.join(","));
        }
        graph
    }

    /// The HFSM's flattened multigraph.
    pub fn of_hfsm(hfsm: &Hfsm, model: &Model) -> Graph {
        let mut graph = Graph::default();
        let names = hfsm.container_names(model);
        let flat = &hfsm.flat().graph;
        for vertex in flat.node_indices() {
            let v = flat[vertex];
            let name = match v {
                FlatVertex::Container(id) => names[id.index()].clone(),
                FlatVertex::RootOutcome(outcome) => outcome.name().to_uppercase(),
            };
            graph.add_node(hfsm.vertex_label(model, v), name);
        }
        for edge in flat.edge_indices() {
            if let Some((source, target)) = flat.edge_endpoints(edge) {
                graph.add_edge(source.index(), target.index(), flat[edge].kind.name());
            }
        }
        graph
    }
}

/// Lower and upper bound of one GED computation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct GedBounds {
    /// The distance: equal to `upper` (the cost of the best mapping found).
    pub ged: u64,
    /// `lower == upper`: the distance is proved.
    pub exact: bool,
    pub lower: u64,
    pub upper: u64,
}

/// A GED result with the mapping that achieves the upper bound.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GedResult {
    pub bounds: GedBounds,
    /// For every node of g1: the node of g2 it becomes, or `None` (deleted). g2 nodes no one
    /// maps to are inserted.
    pub mapping: Vec<Option<usize>>,
    /// Branch-and-bound node expansions used (1 when the root bounds already agree).
    pub expansions: u64,
}

/// Search limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GedOptions {
    pub labeled: bool,
    /// Branch-and-bound node expansions before giving up the proof.
    pub budget: u64,
}

impl GedOptions {
    pub const DEFAULT_BUDGET: u64 = 50_000;

    pub fn unlabeled() -> GedOptions {
        GedOptions { labeled: false, budget: GedOptions::DEFAULT_BUDGET }
    }

    pub fn labeled() -> GedOptions {
        GedOptions { labeled: true, budget: GedOptions::DEFAULT_BUDGET }
    }
}

/// Above this many nodes (both graphs together) the cubic assignment bound is not computed:
/// only the multiset bounds, the structural mapping and local search are used.
const ASSIGNMENT_LIMIT: usize = 400;
/// Above this many nodes branch-and-bound is not attempted.
const SEARCH_LIMIT: usize = 160;

// ---------------------------------------------------------------------------------------------
// Prepared graphs: labels interned, edges grouped into bundles.

/// A graph ready for GED: labels as small integers, parallel edges grouped per ordered pair.
/// Flat arrays throughout (bundles, adjacency and the pair lookup are index ranges into a few
/// vectors), so a 40k-state FSM is a handful of allocations, scanned front to back.
struct Prepared {
    n: usize,
    /// Node labels as compared by the cost (all 0 when unlabeled).
    cost_labels: Vec<u32>,
    /// Node labels used only to guide the heuristics (the real labels, even when unlabeled).
    hint_labels: Vec<u32>,
    /// The ordered pair of each bundle, bundles in first-edge order.
    pair_of: Vec<(u32, u32)>,
    /// Bundle `b`'s sorted edge labels are `cost_flat[bundle_start[b]..bundle_start[b + 1]]`
    /// (cost labels) and the same range of `hint_flat` (hint labels).
    bundle_start: Vec<u32>,
    cost_flat: Vec<u32>,
    hint_flat: Vec<u32>,
    /// Non-loop out- and in-neighbours with the bundle index, in bundle order: node `u`'s are
    /// `out_list[out_start[u]..out_start[u + 1]]`.
    out_start: Vec<u32>,
    out_list: Vec<(u32, u32)>,
    inn_start: Vec<u32>,
    inn_list: Vec<(u32, u32)>,
    /// Every pair's bundle (loops included), per source sorted by target: the pair lookup.
    lookup_start: Vec<u32>,
    lookup_list: Vec<(u32, u32)>,
    /// Bundle index of each self-loop bundle.
    loops: Vec<Option<u32>>,
}

struct Interner {
    ids: HashMap<String, u32>,
}

impl Interner {
    fn id(&mut self, label: &str) -> u32 {
        if let Some(&id) = self.ids.get(label) {
            return id;
        }
        let next = self.ids.len() as u32;
        self.ids.insert(label.to_string(), next);
        next
    }
}

/// Prefix sums of `counts`: `start[i]..start[i + 1]` is item `i`'s range.
fn starts(counts: &[u32]) -> Vec<u32> {
    let mut start = Vec::with_capacity(counts.len() + 1);
    let mut total = 0u32;
    start.push(0);
    for &count in counts {
        total += count;
        start.push(total);
    }
    start
}

/// `(key, value)` items grouped by key into a flat list (items of one key in input order):
/// returns the start of each key's range and the values.
fn group_by_key(
    keys: usize,
    items: impl Iterator<Item = (u32, (u32, u32))> + Clone,
) -> (Vec<u32>, Vec<(u32, u32)>) {
    let mut counts = vec![0u32; keys];
    for (key, _) in items.clone() {
        counts[key as usize] += 1;
    }
    let start = starts(&counts);
    let mut next: Vec<u32> = start[..keys].to_vec();
    let mut list = vec![(0u32, 0u32); start[keys] as usize];
    for (key, value) in items {
        list[next[key as usize] as usize] = value;
        next[key as usize] += 1;
    }
    (start, list)
}

impl Prepared {
    /// The ordered pairs incident to node `u` with their bundles: out-pairs, in-pairs whose
    /// other end is not in `counted_elsewhere` (those are counted as that node's out-pair), and
    /// the self-loop, each exactly once.
    fn incident_pairs<'a>(
        &'a self,
        u: usize,
        counted_elsewhere: &'a [usize],
    ) -> impl Iterator<Item = ((u32, u32), u32)> + 'a {
        let out = self.out(u).iter().map(move |&(w, b)| ((u as u32, w), b));
        let inn = self
            .inn(u)
            .iter()
            .filter(move |&&(w, _)| !counted_elsewhere.contains(&(w as usize)))
            .map(move |&(w, b)| ((w, u as u32), b));
        let loops = self.loops[u].map(|b| ((u as u32, u as u32), b));
        out.chain(inn).chain(loops)
    }

    fn new(graph: &Graph, labeled: bool, nodes: &mut Interner, edges: &mut Interner) -> Prepared {
        let n = graph.nodes.len();
        let hint_labels: Vec<u32> = graph.nodes.iter().map(|node| nodes.id(&node.label)).collect();
        // Bundles in first-edge order: each pair's bundle index, then every edge's bundle.
        let mut position_of: HashMap<(u32, u32), u32> =
            HashMap::with_capacity_and_hasher(graph.edges.len(), Default::default());
        let mut pair_of: Vec<(u32, u32)> = Vec::new();
        let mut edge_bundles: Vec<(u32, u32)> = Vec::with_capacity(graph.edges.len());
        for edge in &graph.edges {
            if edge.source >= n || edge.target >= n {
                continue;
            }
            let key = (edge.source as u32, edge.target as u32);
            let hint = edges.id(&edge.label);
            let bundle = *position_of.entry(key).or_insert_with(|| {
                pair_of.push(key);
                pair_of.len() as u32 - 1
            });
            edge_bundles.push((bundle, hint));
        }
        Prepared::build(n, labeled, hint_labels, pair_of, &edge_bundles)
    }

    /// The FSM's metrics graph as [`Graph::of_fsm`] then [`Prepared::new`] would prepare it
    /// (the same label ids, in the same first-appearance order), without building label
    /// strings: a node label is its state kind and action (entities and skills compared by
    /// name, as the strings would be), an edge label the set of its transition kinds.
    fn of_fsm(fsm: &Fsm, labeled: bool, labels: &mut FsmLabels) -> Prepared {
        let n = fsm.states.len();
        let hint_labels: Vec<u32> = fsm.states.iter().map(|state| labels.state(&state.kind)).collect();
        // One edge per distinct (source, target) pair in first-transition order, its label the
        // set of its transition kinds. `slot[target]` is the pair's bundle when
        // `slot_source[target]` is the current source: transitions are grouped by source, so
        // this finds repeated pairs without hashing (a hash map handles any other order).
        let mut pair_of: Vec<(u32, u32)> = Vec::with_capacity(fsm.transitions.len());
        let mut masks: Vec<u8> = Vec::with_capacity(fsm.transitions.len());
        let grouped = fsm.transitions.windows(2).all(|w| w[0].source <= w[1].source);
        let mut slot = vec![0u32; n];
        let mut slot_source = vec![u32::MAX; n];
        let mut position_of: HashMap<(u32, u32), u32> = HashMap::default();
        for transition in &fsm.transitions {
            let (source, target) = (transition.source.0, transition.target.0);
            if source as usize >= n || target as usize >= n {
                // `Graph::of_fsm` keeps the edge but `Prepared::new` drops it: so do we.
                continue;
            }
            let existing = if grouped {
                (slot_source[target as usize] == source).then(|| slot[target as usize])
            } else {
                position_of.get(&(source, target)).copied()
            };
            let bundle = match existing {
                Some(bundle) => bundle,
                None => {
                    let bundle = pair_of.len() as u32;
                    pair_of.push((source, target));
                    masks.push(0);
                    if grouped {
                        slot[target as usize] = bundle;
                        slot_source[target as usize] = source;
                    } else {
                        position_of.insert((source, target), bundle);
                    }
                    bundle
                }
            };
            masks[bundle as usize] |= 1 << FsmLabels::label_kind_bit(transition.trigger.label_kind());
        }
        let edge_bundles: Vec<(u32, u32)> =
            masks.iter().enumerate().map(|(b, &mask)| (b as u32, labels.edge(mask))).collect();
        Prepared::build(n, labeled, hint_labels, pair_of, &edge_bundles)
    }

    /// Assemble the flat arrays from bundles (`pair_of`, in first-edge order) and every edge's
    /// (bundle, hint label), in edge order.
    fn build(
        n: usize,
        labeled: bool,
        hint_labels: Vec<u32>,
        pair_of: Vec<(u32, u32)>,
        edge_bundles: &[(u32, u32)],
    ) -> Prepared {
        let bundles = pair_of.len();
        let mut counts = vec![0u32; bundles];
        for &(bundle, _) in edge_bundles {
            counts[bundle as usize] += 1;
        }
        let bundle_start = starts(&counts);
        let mut next: Vec<u32> = bundle_start[..bundles].to_vec();
        let mut hint_flat = vec![0u32; edge_bundles.len()];
        for &(bundle, hint) in edge_bundles {
            hint_flat[next[bundle as usize] as usize] = hint;
            next[bundle as usize] += 1;
        }
        for b in 0..bundles {
            let range = bundle_start[b] as usize..bundle_start[b + 1] as usize;
            if range.len() > 1 {
                hint_flat[range].sort_unstable();
            }
        }
        let cost_flat = if labeled { hint_flat.clone() } else { vec![0; hint_flat.len()] };
        let cost_labels = if labeled { hint_labels.clone() } else { vec![0; n] };
        let mut loops = vec![None; n];
        for (b, &(s, t)) in pair_of.iter().enumerate() {
            if s == t {
                loops[s as usize] = Some(b as u32);
            }
        }
        let non_loops = || pair_of.iter().enumerate().filter(|(_, (s, t))| s != t);
        let (out_start, out_list) = group_by_key(n, non_loops().map(|(b, &(s, t))| (s, (t, b as u32))));
        let (inn_start, inn_list) = group_by_key(n, non_loops().map(|(b, &(s, t))| (t, (s, b as u32))));
        let (lookup_start, mut lookup_list) =
            group_by_key(n, pair_of.iter().enumerate().map(|(b, &(s, t))| (s, (t, b as u32))));
        for u in 0..n {
            let range = lookup_start[u] as usize..lookup_start[u + 1] as usize;
            if range.len() > 1 {
                lookup_list[range].sort_unstable();
            }
        }
        Prepared {
            n,
            cost_labels,
            hint_labels,
            pair_of,
            bundle_start,
            cost_flat,
            hint_flat,
            out_start,
            out_list,
            inn_start,
            inn_list,
            lookup_start,
            lookup_list,
            loops,
        }
    }

    fn out(&self, u: usize) -> &[(u32, u32)] {
        &self.out_list[self.out_start[u] as usize..self.out_start[u + 1] as usize]
    }

    fn inn(&self, u: usize) -> &[(u32, u32)] {
        &self.inn_list[self.inn_start[u] as usize..self.inn_start[u + 1] as usize]
    }

    /// Bundle `b`'s sorted cost labels.
    fn labels(&self, b: u32) -> &[u32] {
        &self.cost_flat[self.bundle_start[b as usize] as usize..self.bundle_start[b as usize + 1] as usize]
    }

    /// Bundle `b`'s sorted hint labels.
    fn hints(&self, b: u32) -> &[u32] {
        &self.hint_flat[self.bundle_start[b as usize] as usize..self.bundle_start[b as usize + 1] as usize]
    }

    fn bundle_len(&self, b: u32) -> u64 {
        u64::from(self.bundle_start[b as usize + 1] - self.bundle_start[b as usize])
    }

    fn bundles(&self) -> impl Iterator<Item = ((u32, u32), u32)> + '_ {
        self.pair_of.iter().enumerate().map(|(b, &pair)| (pair, b as u32))
    }

    /// The bundle of the ordered pair (source, target), if any.
    fn find(&self, source: u32, target: u32) -> Option<u32> {
        let s = source as usize;
        if s >= self.n {
            return None;
        }
        let list = &self.lookup_list[self.lookup_start[s] as usize..self.lookup_start[s + 1] as usize];
        list.binary_search_by_key(&target, |&(t, _)| t).ok().map(|i| list[i].1)
    }

    fn has_pair(&self, source: u32, target: u32) -> bool {
        self.find(source, target).is_some()
    }

    fn bundle(&self, source: u32, target: u32) -> &[u32] {
        match self.find(source, target) {
            Some(b) => self.labels(b),
            None => &[],
        }
    }

    fn loop_bundle(&self, node: usize) -> &[u32] {
        match self.loops[node] {
            Some(b) => self.labels(b),
            None => &[],
        }
    }
}

/// The label ids [`Prepared::of_fsm`] gives states and edges: the ids [`Interner`] would give
/// their label strings, in the same first-appearance order (shared by the two graphs).
struct FsmLabels<'m> {
    /// A state's label is its kind and its action's name (or the kind alone): the name's key
    /// tagged with the kind.
    keys: NameKeys<'m>,
    nodes: LocalMap<NameKey, u32>,
    node_count: u32,
    /// Edge label id of each set of transition kinds (`u32::MAX`: not seen yet).
    edge_ids: [u32; 1 << FsmLabels::KINDS.len()],
    edge_count: u32,
}

impl<'m> FsmLabels<'m> {
    /// Transition kinds (see [`crate::fsm::Trigger::label_kind`]): a set of them is a bit mask.
    const KINDS: [&'static str; 6] = ["done", "failure", "preempt", "running", "select", "success"];

    fn new(keys: NameKeys<'m>) -> FsmLabels<'m> {
        FsmLabels {
            keys,
            nodes: LocalMap::default(),
            node_count: 0,
            edge_ids: [u32::MAX; 1 << FsmLabels::KINDS.len()],
            edge_count: 0,
        }
    }

    fn label_kind_bit(kind: &str) -> u32 {
        FsmLabels::KINDS.iter().position(|&k| k == kind).unwrap_or(0) as u32
    }

    fn edge(&mut self, mask: u8) -> u32 {
        let slot = &mut self.edge_ids[mask as usize];
        if *slot == u32::MAX {
            *slot = self.edge_count;
            self.edge_count += 1;
        }
        *slot
    }

    fn state(&mut self, kind: &StateKind) -> u32 {
        let tag = match kind {
            StateKind::Step { .. } => 0u8,
            StateKind::Alternative { .. } => 1,
            StateKind::Connected { .. } => 2,
            StateKind::Selector => 3,
            StateKind::Success => 4,
            StateKind::Failure => 5,
        };
        let key = match kind.action() {
            Some(action) => self.keys.action(action),
            None if matches!(kind, StateKind::Selector) => self.keys.word(Word::SelectorLabel),
            None if matches!(kind, StateKind::Failure) => self.keys.word(Word::FailureLabel),
            None => self.keys.word(Word::SuccessLabel),
        }
        .tagged(tag);
        let bucket = key.first_arg();
        if let Some(&mut id) = self.nodes.get_mut(bucket, &key) {
            return id;
        }
        let id = self.node_count;
        self.nodes.insert_new(bucket, key, id);
        self.node_count += 1;
        id
    }
}

/// `max(|a|, |b|) - |a ∩ b|` for sorted label multisets.
fn bundle_cost(a: &[u32], b: &[u32]) -> u64 {
    let (mut i, mut j, mut common) = (0, 0, 0u64);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                common += 1;
                i += 1;
                j += 1;
            }
        }
    }
    (a.len().max(b.len()) as u64) - common
}

/// Multiset intersection size of two sorted vectors.
fn common_count(a: &[u32], b: &[u32]) -> u64 {
    let (mut i, mut j, mut common) = (0, 0, 0u64);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                common += 1;
                i += 1;
                j += 1;
            }
        }
    }
    common
}

/// Lower bound on Σ bundle costs between one node's bundles `a` and another's `b` under any
/// pairing of their neighbours: sorted multiplicities (L1) and the label multiset bound.
fn local_bound(a_sizes: &mut [u64], b_sizes: &mut [u64], a_labels: &mut [u32], b_labels: &mut [u32]) -> u64 {
    a_sizes.sort_unstable_by(|x, y| y.cmp(x));
    b_sizes.sort_unstable_by(|x, y| y.cmp(x));
    let len = a_sizes.len().max(b_sizes.len());
    let mut l1 = 0u64;
    for i in 0..len {
        let x = a_sizes.get(i).copied().unwrap_or(0);
        let y = b_sizes.get(i).copied().unwrap_or(0);
        l1 += x.abs_diff(y);
    }
    a_labels.sort_unstable();
    b_labels.sort_unstable();
    let total = (a_labels.len().max(b_labels.len()) as u64) - common_count(a_labels, b_labels);
    l1.max(total)
}

// ---------------------------------------------------------------------------------------------
// Mapping cost and edit script.

/// The exact cost of a node mapping (g1 node → g2 node or deleted).
fn mapping_cost_prepared(g1: &Prepared, g2: &Prepared, mapping: &[Option<u32>]) -> u64 {
    let mut inverse: Vec<Option<u32>> = vec![None; g2.n];
    let mut cost = 0u64;
    for (u, target) in mapping.iter().enumerate() {
        match target {
            Some(v) => {
                inverse[*v as usize] = Some(u as u32);
                if g1.cost_labels[u] != g2.cost_labels[*v as usize] {
                    cost += 1;
                }
            }
            None => cost += 1,
        }
    }
    cost += inverse.iter().filter(|p| p.is_none()).count() as u64;
    for ((a, b), index) in g1.bundles() {
        let bundle = g1.labels(index);
        match (mapping[a as usize], mapping[b as usize]) {
            (Some(c), Some(d)) => cost += bundle_cost(bundle, g2.bundle(c, d)),
            _ => cost += bundle.len() as u64,
        }
    }
    for ((c, d), index) in g2.bundles() {
        let preimage_has_pair = match (inverse[c as usize], inverse[d as usize]) {
            (Some(a), Some(b)) => g1.has_pair(a, b),
            _ => false,
        };
        if !preimage_has_pair {
            cost += g2.bundle_len(index);
        }
    }
    cost
}

/// The cost of `mapping` between two graphs (for tests and callers that hold a mapping).
pub fn mapping_cost(g1: &Graph, g2: &Graph, mapping: &[Option<usize>], labeled: bool) -> u64 {
    let mut nodes = Interner { ids: HashMap::default() };
    let mut edges = Interner { ids: HashMap::default() };
    let p1 = Prepared::new(g1, labeled, &mut nodes, &mut edges);
    let p2 = Prepared::new(g2, labeled, &mut nodes, &mut edges);
    let mapping: Vec<Option<u32>> = mapping.iter().map(|m| m.map(|v| v as u32)).collect();
    mapping_cost_prepared(&p1, &p2, &mapping)
}

/// Readable edits that turn g1 into g2 under `mapping`, with labels compared when `labeled`:
/// `substitute node Step MoveTo(cube) -> Step SafeMoveTo(cube)`, `remove node Step Place(...)`,
/// `add node Connected Recharge`, `remove edge Place(cube, delivery) -> SUCCESS [success]`,
/// `add edge Recharge -> SELECTOR [failure,success]`, `relabel edge A -> B [x] => [y]`.
/// Nodes first (g1 order, then inserted g2 nodes), then edges (g1 pair order, then g2).
pub fn edit_script(g1: &Graph, g2: &Graph, mapping: &[Option<usize>], labeled: bool) -> Vec<String> {
    let mut script = Vec::new();
    let mut inverse: Vec<Option<usize>> = vec![None; g2.nodes.len()];
    for (u, target) in mapping.iter().enumerate() {
        if let Some(v) = target {
            if let Some(slot) = inverse.get_mut(*v) {
                *slot = Some(u);
            }
        }
    }
    for (u, target) in mapping.iter().enumerate() {
        let Some(node) = g1.nodes.get(u) else { continue };
        match target.and_then(|v| g2.nodes.get(v)) {
            Some(other) if labeled && other.label != node.label => {
                script.push(format!("substitute node {} -> {}", node.label, other.label))
            }
            Some(_) => {}
            None => script.push(format!("remove node {}", node.label)),
        }
    }
    for (v, preimage) in inverse.iter().enumerate() {
        if preimage.is_none() {
            script.push(format!("add node {}", g2.nodes[v].label));
        }
    }
    // Bundles in first-edge order, per graph.
    let bundles = |graph: &Graph| {
        let mut order: Vec<(usize, usize)> = Vec::new();
        let mut labels: HashMap<(usize, usize), Vec<String>> = HashMap::default();
        for edge in &graph.edges {
            let key = (edge.source, edge.target);
            labels
                .entry(key)
                .or_insert_with(|| {
                    order.push(key);
                    Vec::new()
                })
                .push(if labeled { edge.label.clone() } else { String::new() });
        }
        for list in labels.values_mut() {
            list.sort();
        }
        (order, labels)
    };
    let (order1, labels1) = bundles(g1);
    let (order2, labels2) = bundles(g2);
    let name1 = |u: usize| g1.nodes.get(u).map_or("?", |n| n.name.as_str()).to_string();
    let name2 = |v: usize| g2.nodes.get(v).map_or("?", |n| n.name.as_str()).to_string();
    let show = |label: &str| if label.is_empty() { String::new() } else { format!(" [{label}]") };
    let empty: Vec<String> = Vec::new();
    for key in &order1 {
        let a = &labels1[key];
        let image = match (mapping.get(key.0).copied().flatten(), mapping.get(key.1).copied().flatten()) {
            (Some(c), Some(d)) => Some((c, d)),
            _ => None,
        };
        let b = image.and_then(|k| labels2.get(&k)).unwrap_or(&empty);
        let (only_a, only_b) = multiset_difference(a, b);
        let substituted = only_a.len().min(only_b.len());
        for i in 0..substituted {
            script.push(format!(
                "relabel edge {} -> {}{} =>{}",
                name1(key.0),
                name1(key.1),
                show(&only_a[i]),
                show(&only_b[i])
            ));
        }
        for label in &only_a[substituted..] {
            script.push(format!("remove edge {} -> {}{}", name1(key.0), name1(key.1), show(label)));
        }
        if let Some((c, d)) = image {
            for label in &only_b[substituted..] {
                script.push(format!("add edge {} -> {}{}", name2(c), name2(d), show(label)));
            }
        }
    }
    for key in &order2 {
        let covered = match (inverse[key.0], inverse[key.1]) {
            (Some(a), Some(b)) => labels1.contains_key(&(a, b)),
            _ => false,
        };
        if !covered {
            for label in &labels2[key] {
                script.push(format!("add edge {} -> {}{}", name2(key.0), name2(key.1), show(label)));
            }
        }
    }
    script
}

/// Elements of `a` not matched in `b` and of `b` not matched in `a` (sorted multisets).
fn multiset_difference(a: &[String], b: &[String]) -> (Vec<String>, Vec<String>) {
    let (mut i, mut j) = (0, 0);
    let (mut only_a, mut only_b) = (Vec::new(), Vec::new());
    while i < a.len() || j < b.len() {
        match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) if x == y => {
                i += 1;
                j += 1;
            }
            (Some(x), Some(y)) if x < y => {
                only_a.push(x.clone());
                i += 1;
            }
            (Some(_), Some(y)) => {
                only_b.push(y.clone());
                j += 1;
            }
            (Some(x), None) => {
                only_a.push(x.clone());
                i += 1;
            }
            (None, Some(y)) => {
                only_b.push(y.clone());
                j += 1;
            }
            (None, None) => break,
        }
    }
    (only_a, only_b)
}

// ---------------------------------------------------------------------------------------------
// Lower bounds.

/// Sort degrees from largest to smallest: by counting when they are small next to their number
/// (linear; a 40k-state FSM's degrees are mostly 3 or 4), else by comparison.
fn sort_descending(values: &mut [u64]) {
    let max = values.iter().copied().max().unwrap_or(0);
    if max > 4 * values.len() as u64 + 64 {
        values.sort_unstable_by(|x, y| y.cmp(x));
        return;
    }
    let mut counts = vec![0usize; max as usize + 1];
    for &value in values.iter() {
        counts[value as usize] += 1;
    }
    let mut slots = values.iter_mut();
    for (value, &count) in counts.iter().enumerate().rev() {
        for slot in slots.by_ref().take(count) {
            *slot = value as u64;
        }
    }
}

/// Bounds that need no mapping: node label multisets plus the larger of the edge label
/// multiset bound and the degree bound (sorted loop, out- and in-degree vectors, half each).
fn multiset_lower_bound(g1: &Prepared, g2: &Prepared) -> u64 {
    let mut l1 = g1.cost_labels.clone();
    let mut l2 = g2.cost_labels.clone();
    l1.sort_unstable();
    l2.sort_unstable();
    let node_bound = (g1.n.max(g2.n) as u64) - common_count(&l1, &l2);

    let mut e1: Vec<u32> = g1.cost_flat.clone();
    let mut e2: Vec<u32> = g2.cost_flat.clone();
    e1.sort_unstable();
    e2.sort_unstable();
    let edge_label_bound = (e1.len().max(e2.len()) as u64) - common_count(&e1, &e2);

    let sorted_l1 = |mut a: Vec<u64>, mut b: Vec<u64>| -> u64 {
        sort_descending(&mut a);
        sort_descending(&mut b);
        (0..a.len().max(b.len()))
            .map(|i| a.get(i).copied().unwrap_or(0).abs_diff(b.get(i).copied().unwrap_or(0)))
            .sum()
    };
    let degrees = |g: &Prepared, dir: u8| -> Vec<u64> {
        (0..g.n)
            .map(|u| match dir {
                0 => g.loop_bundle(u).len() as u64,
                1 => g.out(u).iter().map(|&(_, b)| g.bundle_len(b)).sum(),
                _ => g.inn(u).iter().map(|&(_, b)| g.bundle_len(b)).sum(),
            })
            .collect()
    };
    let loops = sorted_l1(degrees(g1, 0), degrees(g2, 0));
    let out = sorted_l1(degrees(g1, 1), degrees(g2, 1));
    let inn = sorted_l1(degrees(g1, 2), degrees(g2, 2));
    let degree_bound = loops + (out + inn).div_ceil(2);
    node_bound + edge_label_bound.max(degree_bound)
}

/// Hungarian method (shortest augmenting paths with potentials) on a square cost matrix;
/// returns the minimum total and the column of each row.
fn hungarian(cost: &[Vec<i64>]) -> (i64, Vec<usize>) {
    let n = cost.len();
    if n == 0 {
        return (0, Vec::new());
    }
    const INF: i64 = i64::MAX / 4;
    let mut u = vec![0i64; n + 1];
    let mut v = vec![0i64; n + 1];
    let mut p = vec![0usize; n + 1];
    let mut way = vec![0usize; n + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0usize;
        let mut minv = vec![INF; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = INF;
            let mut j1 = 0usize;
            for j in 1..=n {
                if !used[j] {
                    let current = cost[i0 - 1][j - 1] - u[i0] - v[j];
                    if current < minv[j] {
                        minv[j] = current;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut assignment = vec![0usize; n];
    for j in 1..=n {
        if p[j] > 0 {
            assignment[p[j] - 1] = j - 1;
        }
    }
    let total = (0..n).map(|i| cost[i][assignment[i]]).sum();
    (total, assignment)
}

/// A partial mapping during branch-and-bound.
struct Partial {
    /// g1 node → `None` unassigned, `Some(None)` deleted, `Some(Some(v))` mapped.
    map1: Vec<Option<Option<u32>>>,
    /// g2 node → its g1 preimage.
    inverse: Vec<Option<u32>>,
    /// Exact cost of everything between assigned nodes.
    cost: u64,
}

impl Partial {
    fn new(n1: usize, n2: usize) -> Partial {
        Partial { map1: vec![None; n1], inverse: vec![None; n2], cost: 0 }
    }
}

/// Exact cost added by assigning g1 node `u` to `target`: node cost, its self-loop, and every
/// pair between `u` and already assigned g1 nodes (both directions), including g2 edges
/// between `target` and images of assigned nodes that have no counterpart in g1.
fn assignment_delta(g1: &Prepared, g2: &Prepared, partial: &Partial, u: usize, target: Option<u32>) -> u64 {
    let mut cost = match target {
        Some(v) => u64::from(g1.cost_labels[u] != g2.cost_labels[v as usize]),
        None => 1,
    };
    cost += match target {
        Some(v) => bundle_cost(g1.loop_bundle(u), g2.loop_bundle(v as usize)),
        None => g1.loop_bundle(u).len() as u64,
    };
    for (neighbours, outgoing) in [(g1.out(u), true), (g1.inn(u), false)] {
        for &(a, bundle) in neighbours {
            let Some(image) = partial.map1[a as usize] else { continue };
            let other = match (target, image) {
                (Some(v), Some(w)) => {
                    if outgoing {
                        g2.bundle(v, w)
                    } else {
                        g2.bundle(w, v)
                    }
                }
                _ => &[],
            };
            cost += bundle_cost(g1.labels(bundle), other);
        }
    }
    if let Some(v) = target {
        for (neighbours, outgoing) in [(g2.out(v as usize), true), (g2.inn(v as usize), false)] {
            for &(w, bundle) in neighbours {
                let Some(a) = partial.inverse[w as usize] else { continue };
                let has_counterpart =
                    if outgoing { g1.has_pair(u as u32, a) } else { g1.has_pair(a, u as u32) };
                if !has_counterpart {
                    cost += g2.bundle_len(bundle);
                }
            }
        }
    }
    cost
}

/// Exact cost of inserting the unmatched g2 node `v` once every g1 node is assigned: the node,
/// its self-loop, its edges to matched nodes and (counted once, from the source) to unmatched.
fn insertion_cost(g2: &Prepared, partial: &Partial, v: usize) -> u64 {
    let mut cost = 1 + g2.loop_bundle(v).len() as u64;
    for &(_, bundle) in g2.out(v) {
        cost += g2.bundle_len(bundle);
    }
    for &(w, bundle) in g2.inn(v) {
        if partial.inverse[w as usize].is_some() {
            cost += g2.bundle_len(bundle);
        }
    }
    cost
}

/// The assignment lower bound on the cost of completing `partial`, doubled (half-edges are
/// integers this way), with the assignment's suggested target of each remaining g1 node.
struct AssignmentBound {
    doubled: i64,
    /// Remaining g1 nodes, in the matrix's row order.
    rows: Vec<usize>,
    /// Remaining g2 nodes, in column order.
    columns: Vec<usize>,
    /// Doubled cost of row i to column j (j < columns.len()) or to deletion (j = len).
    row_costs: Vec<Vec<i64>>,
    /// The assignment: for each row, `Some(g2 node)` or `None` (deleted).
    suggestion: Vec<Option<u32>>,
}

fn assignment_bound(g1: &Prepared, g2: &Prepared, partial: &Partial) -> AssignmentBound {
    let rows: Vec<usize> = (0..g1.n).filter(|&u| partial.map1[u].is_none()).collect();
    let columns: Vec<usize> = (0..g2.n).filter(|&v| partial.inverse[v].is_none()).collect();
    let mut remaining1 = vec![false; g1.n];
    for &u in &rows {
        remaining1[u] = true;
    }
    let mut remaining2 = vec![false; g2.n];
    for &v in &columns {
        remaining2[v] = true;
    }
    // Each remaining node's bundles to other remaining nodes, out and in: sizes and labels.
    type Local = (Vec<u64>, Vec<u32>);
    let local = |g: &Prepared, node: usize, remaining: &[bool], outgoing: bool| -> Local {
        let list = if outgoing { g.out(node) } else { g.inn(node) };
        let mut sizes = Vec::new();
        let mut labels = Vec::new();
        for &(other, bundle) in list {
            if remaining[other as usize] {
                sizes.push(g.bundle_len(bundle));
                labels.extend_from_slice(g.labels(bundle));
            }
        }
        (sizes, labels)
    };
    let local1: Vec<(Local, Local)> =
        rows.iter().map(|&u| (local(g1, u, &remaining1, true), local(g1, u, &remaining1, false))).collect();
    let local2: Vec<(Local, Local)> = columns
        .iter()
        .map(|&v| (local(g2, v, &remaining2, true), local(g2, v, &remaining2, false)))
        .collect();

    let (r, c) = (rows.len(), columns.len());
    let size = r + c;
    const FORBIDDEN: i64 = i64::MAX / 16;
    let mut matrix = vec![vec![FORBIDDEN; size]; size];
    let mut row_costs = vec![vec![0i64; c + 1]; r];
    for (i, &u) in rows.iter().enumerate() {
        for (j, &v) in columns.iter().enumerate() {
            let exact = assignment_delta(g1, g2, partial, u, Some(v as u32)) as i64;
            let ((out_a, out_la), (in_a, in_la)) = &local1[i];
            let ((out_b, out_lb), (in_b, in_lb)) = &local2[j];
            let half =
                local_bound(&mut out_a.clone(), &mut out_b.clone(), &mut out_la.clone(), &mut out_lb.clone())
                    + local_bound(
                        &mut in_a.clone(),
                        &mut in_b.clone(),
                        &mut in_la.clone(),
                        &mut in_lb.clone(),
                    );
            let value = 2 * exact + half as i64;
            matrix[i][j] = value;
            row_costs[i][j] = value;
        }
        let ((out_a, _), (in_a, _)) = &local1[i];
        let deletion = 2 * assignment_delta(g1, g2, partial, u, None) as i64
            + (out_a.iter().sum::<u64>() + in_a.iter().sum::<u64>()) as i64;
        matrix[i][c + i] = deletion;
        row_costs[i][c] = deletion;
    }
    for (j, &v) in columns.iter().enumerate() {
        // Inserting v: the node, its loop, edges to images of assigned nodes, half of the rest.
        let mut exact = 1 + g2.loop_bundle(v).len() as u64;
        for (list, _) in [(g2.out(v), true), (g2.inn(v), false)] {
            for &(w, bundle) in list {
                if partial.inverse[w as usize].is_some() {
                    exact += g2.bundle_len(bundle);
                }
            }
        }
        let ((out_b, _), (in_b, _)) = &local2[j];
        let half = out_b.iter().sum::<u64>() + in_b.iter().sum::<u64>();
        matrix[r + j][j] = 2 * exact as i64 + half as i64;
        for k in 0..r {
            matrix[r + j][c + k] = 0;
        }
    }
    let (total, assignment) = hungarian(&matrix);
    let suggestion = (0..r).map(|i| (assignment[i] < c).then(|| columns[assignment[i]] as u32)).collect();
    AssignmentBound { doubled: total, rows, columns, row_costs, suggestion }
}

// ---------------------------------------------------------------------------------------------
// Upper bounds: structural matching and local search.

/// Colour refinement (`rounds` rounds of label + sorted neighbour colours), then nodes paired
/// by equal colour at the finest level that matches, in index order; leftovers paired in index
/// order. With 0 rounds: pairing by label alone.
fn structural_mapping(g1: &Prepared, g2: &Prepared, rounds: usize) -> Vec<Option<u32>> {
    let mut colours1: Vec<Vec<u32>> = vec![g1.hint_labels.clone()];
    let mut colours2: Vec<Vec<u32>> = vec![g2.hint_labels.clone()];
    let mut table: HashMap<Vec<u32>, u32> = HashMap::default();
    for _ in 0..rounds {
        let refine = |g: &Prepared, previous: &[u32], table: &mut HashMap<Vec<u32>, u32>| -> Vec<u32> {
            (0..g.n)
                .map(|u| {
                    let mut signature = vec![previous[u]];
                    // Borrowed label slices sort exactly like the owned vectors would.
                    let mut out: Vec<(u32, &[u32])> =
                        g.out(u).iter().map(|&(w, b)| (previous[w as usize], g.hints(b))).collect();
                    let mut inn: Vec<(u32, &[u32])> =
                        g.inn(u).iter().map(|&(w, b)| (previous[w as usize], g.hints(b))).collect();
                    out.sort_unstable();
                    inn.sort_unstable();
                    let loop_labels: &[u32] = g.loops[u].map_or(&[], |b| g.hints(b));
                    signature.push(u32::MAX);
                    signature.extend_from_slice(loop_labels);
                    for (marker, list) in [(u32::MAX - 1, out), (u32::MAX - 2, inn)] {
                        signature.push(marker);
                        for (colour, labels) in list {
                            signature.push(colour);
                            signature.extend_from_slice(labels);
                            signature.push(u32::MAX - 3);
                        }
                    }
                    let next = table.len() as u32;
                    *table.entry(signature).or_insert(next)
                })
                .collect()
        };
        let next1 = refine(g1, colours1.last().map(Vec::as_slice).unwrap_or(&[]), &mut table);
        let next2 = refine(g2, colours2.last().map(Vec::as_slice).unwrap_or(&[]), &mut table);
        colours1.push(next1);
        colours2.push(next2);
    }
    let mut mapping: Vec<Option<u32>> = vec![None; g1.n];
    let mut assigned1 = vec![false; g1.n];
    let mut assigned2 = vec![false; g2.n];
    for level in (0..colours1.len()).rev() {
        let (level1, level2) = (&colours1[level], &colours2[level]);
        // Colours are dense ids: the unassigned g2 nodes of each colour, in index order, as
        // ranges of one vector, and a cursor per colour.
        let colours = level1.iter().chain(level2).max().map_or(0, |&c| c as usize + 1);
        let mut counts = vec![0u32; colours];
        for v in 0..g2.n {
            if !assigned2[v] {
                counts[level2[v] as usize] += 1;
            }
        }
        let start = starts(&counts);
        let mut cursor: Vec<u32> = start[..colours].to_vec();
        let mut candidates = vec![0u32; start[colours] as usize];
        for v in 0..g2.n {
            if !assigned2[v] {
                let colour = level2[v] as usize;
                candidates[cursor[colour] as usize] = v as u32;
                cursor[colour] += 1;
            }
        }
        cursor.copy_from_slice(&start[..colours]);
        for u in 0..g1.n {
            if assigned1[u] {
                continue;
            }
            let colour = level1[u] as usize;
            if cursor[colour] < start[colour + 1] {
                let v = candidates[cursor[colour] as usize];
                cursor[colour] += 1;
                mapping[u] = Some(v);
                assigned1[u] = true;
                assigned2[v as usize] = true;
            }
        }
    }
    let mut free2 = (0..g2.n).filter(|&v| !assigned2[v]);
    for u in 0..g1.n {
        if !assigned1[u] {
            mapping[u] = free2.next().map(|v| v as u32);
        }
    }
    mapping
}

/// The cost terms a move of the g1 nodes `moved` can change: their node costs, the insertion
/// of the g2 nodes `touched` (their images before and after the move), every g1 pair incident
/// to a moved node, and every uncovered g2 pair incident to a touched node. A covered g2 pair
/// at a touched node has its preimage among the moved nodes, so it is counted on the g1 side.
fn affected_cost(
    g1: &Prepared,
    g2: &Prepared,
    mapping: &[Option<u32>],
    inverse: &[Option<u32>],
    moved: &[usize],
    touched: &[usize],
) -> u64 {
    // A pair between two moved (touched) nodes is counted once, as the source's out-pair; so
    // in-pairs from another moved node are skipped. Self-loops are counted once per node.
    let mut cost = 0u64;
    for &u in moved {
        cost += match mapping[u] {
            Some(v) => u64::from(g1.cost_labels[u] != g2.cost_labels[v as usize]),
            None => 1,
        };
        for (key, bundle) in g1.incident_pairs(u, moved) {
            cost += match (mapping[key.0 as usize], mapping[key.1 as usize]) {
                (Some(c), Some(d)) => bundle_cost(g1.labels(bundle), g2.bundle(c, d)),
                _ => g1.bundle_len(bundle),
            };
        }
    }
    for &v in touched {
        if inverse[v].is_none() {
            cost += 1;
        }
        for (key, bundle) in g2.incident_pairs(v, touched) {
            let covered = match (inverse[key.0 as usize], inverse[key.1 as usize]) {
                (Some(a), Some(b)) => g1.has_pair(a, b),
                _ => false,
            };
            if !covered {
                cost += g2.bundle_len(bundle);
            }
        }
    }
    cost
}

/// g1 nodes that incur cost under `mapping`: deleted, relabeled, incident to a pair that
/// costs something, or mapped next to an inserted g2 edge. Moves of other nodes rarely help.
fn costly_nodes(
    g1: &Prepared,
    g2: &Prepared,
    mapping: &[Option<u32>],
    inverse: &[Option<u32>],
) -> Vec<usize> {
    let mut costly = vec![false; g1.n];
    for u in 0..g1.n {
        match mapping[u] {
            None => costly[u] = true,
            Some(v) => {
                if g1.cost_labels[u] != g2.cost_labels[v as usize] {
                    costly[u] = true;
                }
            }
        }
    }
    for ((a, b), index) in g1.bundles() {
        let cost = match (mapping[a as usize], mapping[b as usize]) {
            (Some(c), Some(d)) => bundle_cost(g1.labels(index), g2.bundle(c, d)),
            _ => 1,
        };
        if cost > 0 {
            costly[a as usize] = true;
            costly[b as usize] = true;
        }
    }
    for ((c, d), _) in g2.bundles() {
        let (pc, pd) = (inverse[c as usize], inverse[d as usize]);
        let covered = match (pc, pd) {
            (Some(a), Some(b)) => g1.has_pair(a, b),
            _ => false,
        };
        if !covered {
            for p in [pc, pd].into_iter().flatten() {
                costly[p as usize] = true;
            }
        }
    }
    (0..g1.n).filter(|&u| costly[u]).collect()
}

/// First-improvement local search over relocations (a costly g1 node to a free g2 node or to
/// deletion) and swaps of two costly g1 nodes' images, evaluated incrementally
/// ([`affected_cost`]), within `evaluations` move evaluations.
fn local_search(
    g1: &Prepared,
    g2: &Prepared,
    mapping: &mut [Option<u32>],
    cost: &mut u64,
    evaluations: usize,
) {
    let mut budget = evaluations;
    let mut inverse: Vec<Option<u32>> = vec![None; g2.n];
    for (u, v) in mapping.iter().enumerate() {
        if let Some(v) = v {
            inverse[*v as usize] = Some(u as u32);
        }
    }
    let mut improved = true;
    while improved && budget > 0 {
        improved = false;
        let costly = costly_nodes(g1, g2, mapping, &inverse);
        let free: Vec<Option<u32>> = (0..g2.n)
            .filter(|&v| inverse[v].is_none())
            .map(|v| Some(v as u32))
            .chain(std::iter::once(None))
            .collect();
        'moves: for (i, &u) in costly.iter().enumerate() {
            for &target in &free {
                if budget == 0 {
                    break 'moves;
                }
                if target == mapping[u] {
                    continue;
                }
                budget -= 1;
                let previous = mapping[u];
                let touched: Vec<usize> =
                    [previous, target].into_iter().flatten().map(|v| v as usize).collect();
                let before = affected_cost(g1, g2, mapping, &inverse, &[u], &touched);
                mapping[u] = target;
                if let Some(p) = previous {
                    inverse[p as usize] = None;
                }
                if let Some(t) = target {
                    inverse[t as usize] = Some(u as u32);
                }
                let after = affected_cost(g1, g2, mapping, &inverse, &[u], &touched);
                if after < before {
                    *cost -= before - after;
                    improved = true;
                    break 'moves;
                }
                if let Some(t) = target {
                    inverse[t as usize] = None;
                }
                if let Some(p) = previous {
                    inverse[p as usize] = Some(u as u32);
                }
                mapping[u] = previous;
            }
            for &w in &costly[i + 1..] {
                if budget == 0 {
                    break 'moves;
                }
                if mapping[u] == mapping[w] {
                    continue;
                }
                budget -= 1;
                let touched: Vec<usize> =
                    [mapping[u], mapping[w]].into_iter().flatten().map(|v| v as usize).collect();
                let before = affected_cost(g1, g2, mapping, &inverse, &[u, w], &touched);
                mapping.swap(u, w);
                for x in [u, w] {
                    if let Some(v) = mapping[x] {
                        inverse[v as usize] = Some(x as u32);
                    }
                }
                let after = affected_cost(g1, g2, mapping, &inverse, &[u, w], &touched);
                if after < before {
                    *cost -= before - after;
                    improved = true;
                    break 'moves;
                }
                mapping.swap(u, w);
                for x in [u, w] {
                    if let Some(v) = mapping[x] {
                        inverse[v as usize] = Some(x as u32);
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Branch and bound.

struct Search<'a> {
    g1: &'a Prepared,
    g2: &'a Prepared,
    best_cost: u64,
    best_mapping: Vec<Option<u32>>,
    expansions: u64,
    budget: u64,
    exhausted: bool,
    /// Lower bound of the root; the global lower bound when the budget runs out.
    root_bound: u64,
}

impl Search<'_> {
    /// Depth-first branch-and-bound below `partial`; the next g1 node is the remaining one with
    /// the fewest good candidates (the smallest assignment row).
    fn explore(&mut self, partial: &mut Partial, depth: usize) {
        if self.expansions >= self.budget {
            self.exhausted = true;
            return;
        }
        self.expansions += 1;
        let bound = assignment_bound(self.g1, self.g2, partial);
        let lower = partial.cost + (bound.doubled.max(0) as u64).div_ceil(2);
        if depth == 0 {
            self.root_bound = self.root_bound.max(lower);
        }
        if lower >= self.best_cost {
            return;
        }
        // The assignment is itself a complete mapping: an upper bound for free.
        let mut completed: Vec<Option<u32>> = partial.map1.iter().map(|m| m.flatten()).collect();
        for (i, &u) in bound.rows.iter().enumerate() {
            completed[u] = bound.suggestion[i];
        }
        let completed_cost = mapping_cost_prepared(self.g1, self.g2, &completed);
        if completed_cost < self.best_cost {
            self.best_cost = completed_cost;
            self.best_mapping = completed;
            if lower >= self.best_cost {
                return;
            }
        }
        if bound.rows.is_empty() {
            // Every g1 node assigned: the rest is insertions, already exact in `lower`.
            return;
        }
        // Branch on the remaining g1 node whose best and second-best options differ most.
        let mut branch_row = 0;
        let mut best_regret = i64::MIN;
        for (i, costs) in bound.row_costs.iter().enumerate() {
            let mut sorted = costs.clone();
            sorted.sort_unstable();
            let regret = sorted.get(1).copied().unwrap_or(0) - sorted[0];
            if regret > best_regret {
                best_regret = regret;
                branch_row = i;
            }
        }
        let u = bound.rows[branch_row];
        let mut options: Vec<(i64, Option<u32>)> = bound
            .columns
            .iter()
            .enumerate()
            .map(|(j, &v)| (bound.row_costs[branch_row][j], Some(v as u32)))
            .collect();
        options.push((bound.row_costs[branch_row][bound.columns.len()], None));
        let suggested = bound.suggestion[branch_row];
        options.sort_by_key(|&(cost, target)| (target != suggested, cost));
        for (_, target) in options {
            let delta = assignment_delta(self.g1, self.g2, partial, u, target);
            if partial.cost + delta >= self.best_cost {
                continue;
            }
            partial.map1[u] = Some(target);
            if let Some(v) = target {
                partial.inverse[v as usize] = Some(u as u32);
            }
            partial.cost += delta;
            if partial.map1.iter().all(Option::is_some) {
                // Complete: add insertions of unmatched g2 nodes.
                let insertions: u64 = (0..self.g2.n)
                    .filter(|&v| partial.inverse[v].is_none())
                    .map(|v| insertion_cost(self.g2, partial, v))
                    .sum();
                let total = partial.cost + insertions;
                if total < self.best_cost {
                    self.best_cost = total;
                    self.best_mapping = partial.map1.iter().map(|m| m.flatten()).collect();
                }
            } else {
                self.explore(partial, depth + 1);
            }
            partial.cost -= delta;
            partial.map1[u] = None;
            if let Some(v) = target {
                partial.inverse[v as usize] = None;
            }
            if self.exhausted {
                return;
            }
        }
    }
}

/// The graph edit distance between `g1` and `g2`, proved where possible within the budget.
pub fn ged(g1: &Graph, g2: &Graph, options: GedOptions) -> GedResult {
    let mut nodes = Interner { ids: HashMap::default() };
    let mut edges = Interner { ids: HashMap::default() };
    let p1 = Prepared::new(g1, options.labeled, &mut nodes, &mut edges);
    let p2 = Prepared::new(g2, options.labeled, &mut nodes, &mut edges);
    ged_prepared(&p1, &p2, options)
}

/// `ged(&Graph::of_fsm(g1, model), &Graph::of_fsm(g2, model), options)`, the same result,
/// without building the label strings (the effort metric compares two 40k-state FSMs).
/// Both FSMs must be lowered from one model.
pub fn fsm_ged(g1: &Fsm, g2: &Fsm, model: &Model, options: GedOptions) -> GedResult {
    fsm_ged_with_keys(g1, g2, NameKeys::new(model), options)
}

/// [`fsm_ged`] with name classes computed once for several lowerings.
pub(crate) fn fsm_ged_with_keys(g1: &Fsm, g2: &Fsm, keys: NameKeys, options: GedOptions) -> GedResult {
    let mut labels = FsmLabels::new(keys);
    let p1 = Prepared::of_fsm(g1, options.labeled, &mut labels);
    let p2 = Prepared::of_fsm(g2, options.labeled, &mut labels);
    ged_prepared(&p1, &p2, options)
}

fn ged_prepared(p1: &Prepared, p2: &Prepared, options: GedOptions) -> GedResult {
    let mut lower = multiset_lower_bound(p1, p2);
    // Pairing by label is enough when labels are unique; refine by structure only if not.
    let mut mapping = structural_mapping(p1, p2, 0);
    let mut upper = mapping_cost_prepared(p1, p2, &mapping);
    if lower < upper {
        let refined = structural_mapping(p1, p2, 3);
        let cost = mapping_cost_prepared(p1, p2, &refined);
        if cost < upper {
            upper = cost;
            mapping = refined;
        }
    }
    let total_nodes = p1.n + p2.n;
    let mut expansions = 0;

    if lower < upper && total_nodes <= ASSIGNMENT_LIMIT {
        let root = assignment_bound(p1, p2, &Partial::new(p1.n, p2.n));
        expansions += 1;
        lower = lower.max((root.doubled.max(0) as u64).div_ceil(2));
        let assigned: Vec<Option<u32>> = root.suggestion.clone();
        let cost = mapping_cost_prepared(p1, p2, &assigned);
        if cost < upper {
            upper = cost;
            mapping = assigned;
        }
    }
    if lower < upper {
        local_search(p1, p2, &mut mapping, &mut upper, 200_000);
        debug_assert_eq!(upper, mapping_cost_prepared(p1, p2, &mapping));
    }
    if lower < upper && total_nodes <= SEARCH_LIMIT && options.budget > 0 {
        let mut search = Search {
            g1: p1,
            g2: p2,
            best_cost: upper,
            best_mapping: mapping.clone(),
            expansions: 0,
            budget: options.budget,
            exhausted: false,
            root_bound: lower,
        };
        search.explore(&mut Partial::new(p1.n, p2.n), 0);
        expansions += search.expansions;
        upper = search.best_cost;
        mapping = search.best_mapping;
        lower = if search.exhausted { search.root_bound.min(upper) } else { upper };
    }
    let lower = lower.min(upper);
    GedResult {
        bounds: GedBounds { ged: upper, exact: lower == upper, lower, upper },
        mapping: mapping.into_iter().map(|m| m.map(|v| v as usize)).collect(),
        expansions: expansions.max(1),
    }
}

/// The exact GED by enumerating every node mapping (each g1 node to an unused g2 node or
/// deleted). Exponential: a reference for tests on graphs of a few nodes, nothing else.
pub fn brute_force_ged(g1: &Graph, g2: &Graph, labeled: bool) -> u64 {
    let mut nodes = Interner { ids: HashMap::default() };
    let mut edges = Interner { ids: HashMap::default() };
    let p1 = Prepared::new(g1, labeled, &mut nodes, &mut edges);
    let p2 = Prepared::new(g2, labeled, &mut nodes, &mut edges);
    let mut mapping: Vec<Option<u32>> = vec![None; p1.n];
    let mut used = vec![false; p2.n];
    let mut best = u64::MAX;
    fn enumerate(
        p1: &Prepared,
        p2: &Prepared,
        u: usize,
        mapping: &mut Vec<Option<u32>>,
        used: &mut Vec<bool>,
        best: &mut u64,
    ) {
        if u == p1.n {
            *best = (*best).min(mapping_cost_prepared(p1, p2, mapping));
            return;
        }
        mapping[u] = None;
        enumerate(p1, p2, u + 1, mapping, used, best);
        for v in 0..p2.n {
            if !used[v] {
                used[v] = true;
                mapping[u] = Some(v as u32);
                enumerate(p1, p2, u + 1, mapping, used, best);
                used[v] = false;
            }
        }
        mapping[u] = None;
    }
    enumerate(&p1, &p2, 0, &mut mapping, &mut used, &mut best);
    best
}
