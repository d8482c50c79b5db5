//! The graphs GED compares: a directed multigraph with string labels ([`Graph`]), and its
//! prepared form ([`Prepared`]: labels interned, parallel edges grouped into bundles, flat
//! adjacency) that the bounds and the search read.

use crate::HashMap;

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
}

// ---------------------------------------------------------------------------------------------
// Prepared graphs: labels interned, edges grouped into bundles.

/// A graph ready for GED: labels as small integers, parallel edges grouped per ordered pair.
/// Flat arrays throughout (bundles, adjacency and the pair lookup are index ranges into a few
/// vectors), so a 40k-state FSM is a handful of allocations, scanned front to back.
pub(crate) struct Prepared {
    pub(super) n: usize,
    /// Node labels as compared by the cost (all 0 when unlabeled).
    pub(super) cost_labels: Vec<u32>,
    /// Node labels used only to guide the heuristics (the real labels, even when unlabeled).
    pub(super) hint_labels: Vec<u32>,
    /// The ordered pair of each bundle, bundles in first-edge order.
    pub(super) pair_of: Vec<(u32, u32)>,
    /// Bundle `b`'s sorted edge labels are `cost_flat[bundle_start[b]..bundle_start[b + 1]]`
    /// (cost labels) and the same range of `hint_flat` (hint labels).
    pub(super) bundle_start: Vec<u32>,
    pub(super) cost_flat: Vec<u32>,
    pub(super) hint_flat: Vec<u32>,
    /// Non-loop out- and in-neighbours with the bundle index, in bundle order: node `u`'s are
    /// `out_list[out_start[u]..out_start[u + 1]]`.
    pub(super) out_start: Vec<u32>,
    pub(super) out_list: Vec<(u32, u32)>,
    pub(super) inn_start: Vec<u32>,
    pub(super) inn_list: Vec<(u32, u32)>,
    /// Every pair's bundle (loops included), per source sorted by target: the pair lookup.
    pub(super) lookup_start: Vec<u32>,
    pub(super) lookup_list: Vec<(u32, u32)>,
    /// Bundle index of each self-loop bundle.
    pub(super) loops: Vec<Option<u32>>,
}

pub(crate) struct Interner {
    pub(crate) ids: HashMap<String, u32>,
}

impl Interner {
    pub(crate) fn id(&mut self, label: &str) -> u32 {
        if let Some(&id) = self.ids.get(label) {
            return id;
        }
        let next = self.ids.len() as u32;
        self.ids.insert(label.to_string(), next);
        next
    }
}

/// Prefix sums of `counts`: `start[i]..start[i + 1]` is item `i`'s range.
pub(super) fn starts(counts: &[u32]) -> Vec<u32> {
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
pub(super) fn group_by_key(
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
    pub(super) fn incident_pairs<'a>(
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

    pub(super) fn new(graph: &Graph, labeled: bool, nodes: &mut Interner, edges: &mut Interner) -> Prepared {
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

    /// Assemble the flat arrays from bundles (`pair_of`, in first-edge order) and every edge's
    /// (bundle, hint label), in edge order.
    pub(crate) fn build(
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

    pub(super) fn out(&self, u: usize) -> &[(u32, u32)] {
        &self.out_list[self.out_start[u] as usize..self.out_start[u + 1] as usize]
    }

    pub(super) fn inn(&self, u: usize) -> &[(u32, u32)] {
        &self.inn_list[self.inn_start[u] as usize..self.inn_start[u + 1] as usize]
    }

    /// Bundle `b`'s sorted cost labels.
    pub(super) fn labels(&self, b: u32) -> &[u32] {
        &self.cost_flat[self.bundle_start[b as usize] as usize..self.bundle_start[b as usize + 1] as usize]
    }

    /// Bundle `b`'s sorted hint labels.
    pub(super) fn hints(&self, b: u32) -> &[u32] {
        &self.hint_flat[self.bundle_start[b as usize] as usize..self.bundle_start[b as usize + 1] as usize]
    }

    /// Edges, parallel edges and self-loops counted.
    pub(super) fn edge_count(&self) -> u64 {
        self.cost_flat.len() as u64
    }

    pub(super) fn bundle_len(&self, b: u32) -> u64 {
        u64::from(self.bundle_start[b as usize + 1] - self.bundle_start[b as usize])
    }

    pub(super) fn bundles(&self) -> impl Iterator<Item = ((u32, u32), u32)> + '_ {
        self.pair_of.iter().enumerate().map(|(b, &pair)| (pair, b as u32))
    }

    /// The bundle of the ordered pair (source, target), if any.
    pub(super) fn find(&self, source: u32, target: u32) -> Option<u32> {
        let s = source as usize;
        if s >= self.n {
            return None;
        }
        let list = &self.lookup_list[self.lookup_start[s] as usize..self.lookup_start[s + 1] as usize];
        list.binary_search_by_key(&target, |&(t, _)| t).ok().map(|i| list[i].1)
    }

    pub(super) fn has_pair(&self, source: u32, target: u32) -> bool {
        self.find(source, target).is_some()
    }

    pub(super) fn bundle(&self, source: u32, target: u32) -> &[u32] {
        match self.find(source, target) {
            Some(b) => self.labels(b),
            None => &[],
        }
    }

    pub(super) fn loop_bundle(&self, node: usize) -> &[u32] {
        match self.loops[node] {
            Some(b) => self.labels(b),
            None => &[],
        }
    }
}

/// `max(|a|, |b|) - |a ∩ b|` for sorted label multisets.
pub(super) fn bundle_cost(a: &[u32], b: &[u32]) -> u64 {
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
pub(super) fn common_count(a: &[u32], b: &[u32]) -> u64 {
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

/// The exact cost of a node mapping (g1 node → g2 node or deleted).
pub(super) fn mapping_cost_prepared(g1: &Prepared, g2: &Prepared, mapping: &[Option<u32>]) -> u64 {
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
