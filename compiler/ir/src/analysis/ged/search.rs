//! Upper bounds (a structural matching by colour refinement, local search over relocations
//! and swaps) and the branch-and-bound that proves the distance.

use super::bounds::{assignment_bound, round_up_to_parity, unlabeled_parity, Partial};
use super::graph::{bundle_cost, mapping_cost_prepared, starts, Prepared};
use crate::HashMap;

// ---------------------------------------------------------------------------------------------
// Upper bounds: structural matching and local search.

/// Colour refinement (`rounds` rounds of label + sorted neighbour colours), then nodes paired
/// by equal colour at the finest level that matches, in index order; leftovers paired in index
/// order. With 0 rounds: pairing by label alone.
pub(super) fn structural_mapping(g1: &Prepared, g2: &Prepared, rounds: usize) -> Vec<Option<u32>> {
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
pub(super) fn local_search(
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

/// The assignment bound costs O(n³) a node; the search computes it only where its O(degree)
/// bounds leave at least this gap to the best cost. Where the gap is smaller (graphs that
/// nearly embed in each other) a wrong choice shows at once as a g1 node with no candidate
/// left, and the assignment bound only slows the search down (the five-cube HFSMs: 15 ms
/// without it, 580 ms with it at every node).
const ASSIGNMENT_GAP: u64 = 4;

/// Edges that assigning one node settles on its side: its bundles to assigned nodes (g1) or
/// to images (g2), and its self-loop. `labels` counts their cost labels, sorted by label.
#[derive(Default)]
struct Settled {
    edges: u64,
    /// Of `edges`, those not on the self-loop (g2: what an assignment may leave uncovered).
    non_loop: u64,
    labels: Vec<(u32, u32)>,
}

/// Depth-first branch-and-bound over node mappings. Each node of the search tree assigns one
/// g1 node (to a g2 node or to deletion); the bound of a partial mapping is its exact cost so
/// far plus a bound on the rest that is O(1) to read and O(degree) to update:
///
/// * labeled: node and edge label multisets of what is left (`max(|A|, |B|) - |A ∩ B|` each);
/// * unlabeled (and under the labeled cost, which is never less): `|Δnodes| + |Δedges|` of what
///   is left, rounded up to the parity every unlabeled cost has;
/// * on graphs up to 400 nodes where those leave a gap of [`ASSIGNMENT_GAP`], also the
///   assignment bound ([`assignment_bound`]), whose assignment is also an upper bound.
///
/// The next g1 node is the one, among those next to assigned nodes, with the fewest candidates
/// whose bound is below the best cost found (none: the branch is closed; one: it is forced).
/// Candidates are tried by bound, equal labels first.
pub(super) struct Search<'a> {
    g1: &'a Prepared,
    g2: &'a Prepared,
    labeled: bool,
    /// Compute the assignment bound where the gap is at least [`ASSIGNMENT_GAP`] (graphs up to
    /// 400 nodes).
    assignment: bool,
    parity: u64,
    pub(super) best_cost: u64,
    pub(super) best_mapping: Vec<Option<u32>>,
    pub(super) expansions: u64,
    budget: u64,
    pub(super) exhausted: bool,
    /// Lower bound of the root; the global lower bound when the budget runs out.
    pub(super) root_bound: u64,
    partial: Partial,
    /// Unlabeled cost of everything between assigned nodes.
    cost_u: u64,
    /// Unassigned g1 nodes, g2 nodes that are no image.
    left1: u64,
    left2: u64,
    /// Edges with an endpoint unassigned (g1) or no image (g2).
    edges1: u64,
    edges2: u64,
    /// Cost-label counts of what is left, and the size of their multiset intersection.
    node_labels1: Vec<u32>,
    node_labels2: Vec<u32>,
    node_common: u64,
    edge_labels1: Vec<u32>,
    edge_labels2: Vec<u32>,
    edge_common: u64,
    /// Per g1 node: how many of its neighbours are assigned (> 0: on the frontier).
    assigned_neighbours: Vec<u32>,
}

impl<'a> Search<'a> {
    pub(super) fn new(
        g1: &'a Prepared,
        g2: &'a Prepared,
        labeled: bool,
        assignment: bool,
        incumbent: (u64, Vec<Option<u32>>),
        budget: u64,
        root_bound: u64,
    ) -> Search<'a> {
        let node_label_count =
            g1.cost_labels.iter().chain(&g2.cost_labels).max().map_or(0, |&l| l as usize + 1);
        let edge_label_count = g1.cost_flat.iter().chain(&g2.cost_flat).max().map_or(0, |&l| l as usize + 1);
        let counts = |labels: &[u32], size: usize| {
            let mut counts = vec![0u32; size];
            for &label in labels {
                counts[label as usize] += 1;
            }
            counts
        };
        let node_labels1 = counts(&g1.cost_labels, node_label_count);
        let node_labels2 = counts(&g2.cost_labels, node_label_count);
        let edge_labels1 = counts(&g1.cost_flat, edge_label_count);
        let edge_labels2 = counts(&g2.cost_flat, edge_label_count);
        let common = |a: &[u32], b: &[u32]| a.iter().zip(b).map(|(&x, &y)| u64::from(x.min(y))).sum();
        Search {
            g1,
            g2,
            labeled,
            assignment,
            parity: unlabeled_parity(g1, g2),
            best_cost: incumbent.0,
            best_mapping: incumbent.1,
            expansions: 0,
            budget,
            exhausted: false,
            root_bound,
            partial: Partial::new(g1.n, g2.n),
            cost_u: 0,
            left1: g1.n as u64,
            left2: g2.n as u64,
            edges1: g1.edge_count(),
            edges2: g2.edge_count(),
            node_common: common(&node_labels1, &node_labels2),
            edge_common: common(&edge_labels1, &edge_labels2),
            node_labels1,
            node_labels2,
            edge_labels1,
            edge_labels2,
            assigned_neighbours: vec![0; g1.n],
        }
    }

    /// The bound of a partial mapping from its costs and what is left.
    fn bound(
        &self,
        cost: u64,
        cost_u: u64,
        left: (u64, u64),
        edges: (u64, u64),
        node_common: u64,
        edge_common: u64,
    ) -> u64 {
        let unlabeled =
            round_up_to_parity(cost_u + left.0.abs_diff(left.1) + edges.0.abs_diff(edges.1), self.parity);
        if !self.labeled {
            return unlabeled;
        }
        let labeled = cost + left.0.max(left.1) - node_common + edges.0.max(edges.1) - edge_common;
        labeled.max(unlabeled)
    }

    fn current_bound(&self) -> u64 {
        self.bound(
            self.partial.cost,
            self.cost_u,
            (self.left1, self.left2),
            (self.edges1, self.edges2),
            self.node_common,
            self.edge_common,
        )
    }

    /// What assigning g1 node `u` settles on the g1 side (its bundles to assigned nodes).
    fn settled1(&self, u: usize) -> Settled {
        let g1 = self.g1;
        let mut settled = Settled::default();
        let mut labels: Vec<u32> = Vec::new();
        for &(a, bundle) in g1.out(u).iter().chain(g1.inn(u)) {
            if self.partial.map1[a as usize].is_some() {
                settled.non_loop += g1.bundle_len(bundle);
                if self.labeled {
                    labels.extend_from_slice(g1.labels(bundle));
                }
            }
        }
        settled.edges = settled.non_loop + g1.loop_bundle(u).len() as u64;
        if self.labeled {
            labels.extend_from_slice(g1.loop_bundle(u));
            settled.labels = run_lengths(labels);
        }
        settled
    }

    /// What assigning some g1 node to g2 node `v` settles on the g2 side.
    fn settled2(&self, v: usize) -> Settled {
        let g2 = self.g2;
        let mut settled = Settled::default();
        let mut labels: Vec<u32> = Vec::new();
        for &(w, bundle) in g2.out(v).iter().chain(g2.inn(v)) {
            if self.partial.inverse[w as usize].is_some() {
                settled.non_loop += g2.bundle_len(bundle);
                if self.labeled {
                    labels.extend_from_slice(g2.labels(bundle));
                }
            }
        }
        settled.edges = settled.non_loop + g2.loop_bundle(v).len() as u64;
        if self.labeled {
            labels.extend_from_slice(g2.loop_bundle(v));
            settled.labels = run_lengths(labels);
        }
        settled
    }

    /// Exact cost (labeled, unlabeled) added by assigning `u` to `target`: the node, its loop,
    /// its pairs with assigned nodes and the g2 pairs between `target` and images that have no
    /// counterpart in g1 (`settled2` is `target`'s [`Search::settled2`]).
    fn deltas(&self, u: usize, target: Option<u32>, settled2: Option<&Settled>) -> (u64, u64) {
        let (g1, g2) = (self.g1, self.g2);
        let Some(v) = target else {
            let mut cost = 1 + g1.loop_bundle(u).len() as u64;
            for &(a, bundle) in g1.out(u).iter().chain(g1.inn(u)) {
                if self.partial.map1[a as usize].is_some() {
                    cost += g1.bundle_len(bundle);
                }
            }
            return (cost, cost);
        };
        let (loop1, loop2) = (g1.loop_bundle(u), g2.loop_bundle(v as usize));
        let mut labeled =
            u64::from(g1.cost_labels[u] != g2.cost_labels[v as usize]) + bundle_cost(loop1, loop2);
        let mut unlabeled = (loop1.len() as u64).abs_diff(loop2.len() as u64);
        let mut covered = 0u64;
        for (neighbours, outgoing) in [(g1.out(u), true), (g1.inn(u), false)] {
            for &(a, bundle) in neighbours {
                let Some(image) = self.partial.map1[a as usize] else { continue };
                let own = g1.labels(bundle);
                let other: &[u32] = match image {
                    Some(w) if outgoing => g2.bundle(v, w),
                    Some(w) => g2.bundle(w, v),
                    None => &[],
                };
                labeled += bundle_cost(own, other);
                unlabeled += (own.len() as u64).abs_diff(other.len() as u64);
                covered += other.len() as u64;
            }
        }
        let uncovered = settled2.map_or(0, |s| s.non_loop) - covered;
        (labeled + uncovered, unlabeled + uncovered)
    }

    /// The bound after assigning `u` to `target` with the given deltas.
    fn child_bound(
        &self,
        u: usize,
        target: Option<u32>,
        deltas: (u64, u64),
        s1: &Settled,
        s2: Option<&Settled>,
    ) -> u64 {
        let left2 = self.left2 - u64::from(target.is_some());
        let edges2 = self.edges2 - s2.map_or(0, |s| s.edges);
        let (mut node_common, mut edge_common) = (self.node_common, self.edge_common);
        if self.labeled {
            let a = self.g1.cost_labels[u] as usize;
            let (mut c1a, c2a) = (self.node_labels1[a], self.node_labels2[a]);
            if c1a <= c2a {
                node_common -= 1;
            }
            c1a -= 1;
            if let Some(v) = target {
                let b = self.g2.cost_labels[v as usize] as usize;
                let c1b = if b == a { c1a } else { self.node_labels1[b] };
                if self.node_labels2[b] <= c1b {
                    node_common -= 1;
                }
            }
            edge_common = self.edge_common_after(&s1.labels, s2.map_or(&[][..], |s| &s.labels[..]));
        }
        self.bound(
            self.partial.cost + deltas.0,
            self.cost_u + deltas.1,
            (self.left1 - 1, left2),
            (self.edges1 - s1.edges, edges2),
            node_common,
            edge_common,
        )
    }

    /// The edge-label intersection after removing `r1` from g1's side and `r2` from g2's.
    fn edge_common_after(&self, r1: &[(u32, u32)], r2: &[(u32, u32)]) -> u64 {
        let mut common = self.edge_common as i64;
        let (mut i, mut j) = (0, 0);
        while i < r1.len() || j < r2.len() {
            let l1 = r1.get(i).map_or(u32::MAX, |x| x.0);
            let l2 = r2.get(j).map_or(u32::MAX, |x| x.0);
            let label = l1.min(l2);
            let mut d1 = 0;
            let mut d2 = 0;
            if l1 == label {
                d1 = r1[i].1;
                i += 1;
            }
            if l2 == label {
                d2 = r2[j].1;
                j += 1;
            }
            let (c1, c2) = (self.edge_labels1[label as usize], self.edge_labels2[label as usize]);
            common += i64::from((c1 - d1).min(c2 - d2)) - i64::from(c1.min(c2));
        }
        common as u64
    }

    /// Assign `u` to `target` (`forward`) or undo that assignment, keeping every count.
    fn shift(&mut self, u: usize, target: Option<u32>, deltas: (u64, u64), forward: bool) {
        if !forward {
            self.partial.map1[u] = None;
            if let Some(v) = target {
                self.partial.inverse[v as usize] = None;
            }
        }
        let s1 = self.settled1(u);
        let s2 = target.map(|v| self.settled2(v as usize));
        let sign = |count: &mut u64, by: u64| {
            if forward {
                *count -= by
            } else {
                *count += by
            }
        };
        sign(&mut self.left1, 1);
        sign(&mut self.left2, u64::from(target.is_some()));
        sign(&mut self.edges1, s1.edges);
        sign(&mut self.edges2, s2.as_ref().map_or(0, |s| s.edges));
        if forward {
            self.partial.cost += deltas.0;
            self.cost_u += deltas.1;
        } else {
            self.partial.cost -= deltas.0;
            self.cost_u -= deltas.1;
        }
        if self.labeled {
            let a = self.g1.cost_labels[u] as usize;
            shift_count(&mut self.node_labels1[a], self.node_labels2[a], &mut self.node_common, 1, forward);
            if let Some(v) = target {
                let b = self.g2.cost_labels[v as usize] as usize;
                shift_count(
                    &mut self.node_labels2[b],
                    self.node_labels1[b],
                    &mut self.node_common,
                    1,
                    forward,
                );
            }
            for &(label, count) in &s1.labels {
                let l = label as usize;
                shift_count(
                    &mut self.edge_labels1[l],
                    self.edge_labels2[l],
                    &mut self.edge_common,
                    count,
                    forward,
                );
            }
            for &(label, count) in s2.iter().flat_map(|s| &s.labels) {
                let l = label as usize;
                shift_count(
                    &mut self.edge_labels2[l],
                    self.edge_labels1[l],
                    &mut self.edge_common,
                    count,
                    forward,
                );
            }
        }
        for &(w, _) in self.g1.out(u).iter().chain(self.g1.inn(u)) {
            if forward {
                self.assigned_neighbours[w as usize] += 1;
            } else {
                self.assigned_neighbours[w as usize] -= 1;
            }
        }
        if forward {
            self.partial.map1[u] = Some(target);
            if let Some(v) = target {
                self.partial.inverse[v as usize] = Some(u as u32);
            }
        }
    }

    /// Depth-first branch-and-bound below the current partial mapping.
    pub(super) fn explore(&mut self, depth: usize) {
        if self.expansions >= self.budget {
            self.exhausted = true;
            return;
        }
        self.expansions += 1;
        let mut lower = self.current_bound();
        if self.assignment && lower + ASSIGNMENT_GAP <= self.best_cost && self.left1 > 0 {
            let bound = assignment_bound(self.g1, self.g2, &self.partial);
            let mut assigned = self.partial.cost + (bound.doubled.max(0) as u64).div_ceil(2);
            if !self.labeled {
                assigned = round_up_to_parity(assigned, self.parity);
            }
            lower = lower.max(assigned);
            // The assignment is itself a complete mapping: an upper bound for free.
            let mut completed: Vec<Option<u32>> = self.partial.map1.iter().map(|m| m.flatten()).collect();
            for (i, &u) in bound.rows.iter().enumerate() {
                completed[u] = bound.suggestion[i];
            }
            let cost = mapping_cost_prepared(self.g1, self.g2, &completed);
            if cost < self.best_cost {
                self.best_cost = cost;
                self.best_mapping = completed;
            }
        }
        if depth == 0 {
            self.root_bound = self.root_bound.max(lower);
        }
        if lower >= self.best_cost {
            return;
        }
        if self.left1 == 0 {
            // Every g1 node assigned: what is left of g2 is inserted.
            let total = self.partial.cost + self.left2 + self.edges2;
            if total < self.best_cost {
                self.best_cost = total;
                self.best_mapping = self.partial.map1.iter().map(|m| m.flatten()).collect();
            }
            return;
        }
        let Some((u, candidates)) = self.branch() else { return };
        for (bound, target, deltas) in candidates {
            if bound >= self.best_cost {
                continue;
            }
            self.shift(u, target, deltas, true);
            self.explore(depth + 1);
            self.shift(u, target, deltas, false);
            if self.exhausted {
                return;
            }
        }
    }

    /// The g1 node to branch on and its candidates below the best cost, best first; `None`
    /// when some g1 node has no candidate left (the branch is closed).
    fn branch(&self) -> Option<(usize, Vec<Candidate>)> {
        let (g1, g2) = (self.g1, self.g2);
        let unassigned: Vec<usize> = (0..g1.n).filter(|&u| self.partial.map1[u].is_none()).collect();
        let mut frontier: Vec<usize> =
            unassigned.iter().copied().filter(|&u| self.assigned_neighbours[u] > 0).collect();
        if frontier.is_empty() {
            // A new component: start at its node of largest degree.
            let degree = |u: usize| g1.out(u).len() + g1.inn(u).len() + usize::from(g1.loops[u].is_some());
            let start = unassigned.iter().copied().max_by_key(|&u| (degree(u), std::cmp::Reverse(u)))?;
            frontier.push(start);
        }
        let free: Vec<u32> =
            (0..g2.n as u32).filter(|&v| self.partial.inverse[v as usize].is_none()).collect();
        let settled2: Vec<Settled> = free.iter().map(|&v| self.settled2(v as usize)).collect();
        let mut best: Option<(usize, Vec<Candidate>)> = None;
        for &u in &frontier {
            let s1 = self.settled1(u);
            let mut candidates = Vec::new();
            for (target, s2) in
                free.iter().map(|&v| Some(v)).zip(settled2.iter().map(Some)).chain([(None, None)])
            {
                let deltas = self.deltas(u, target, s2);
                let bound = self.child_bound(u, target, deltas, &s1, s2);
                if bound < self.best_cost {
                    candidates.push((bound, target, deltas));
                }
            }
            if candidates.is_empty() {
                return None;
            }
            let better = match &best {
                None => true,
                Some((w, list)) => {
                    (candidates.len(), std::cmp::Reverse(self.assigned_neighbours[u]))
                        < (list.len(), std::cmp::Reverse(self.assigned_neighbours[*w]))
                }
            };
            if better {
                best = Some((u, candidates));
            }
        }
        let (u, mut candidates) = best?;
        let incumbent = self.best_mapping.get(u).copied().flatten();
        candidates.sort_by_key(|&(bound, target, _)| {
            let same_label = target.is_some_and(|v| g1.hint_labels[u] == g2.hint_labels[v as usize]);
            (bound, !same_label, target != incumbent, target.map_or(u32::MAX, |v| v))
        });
        Some((u, candidates))
    }
}

/// A candidate of the branching node: the bound after assigning it, the target (`None`:
/// deletion), and the assignment's exact (labeled, unlabeled) cost.
type Candidate = (u64, Option<u32>, (u64, u64));

/// Sorted labels as (label, count).
fn run_lengths(mut labels: Vec<u32>) -> Vec<(u32, u32)> {
    labels.sort_unstable();
    let mut runs: Vec<(u32, u32)> = Vec::new();
    for label in labels {
        match runs.last_mut() {
            Some((last, count)) if *last == label => *count += 1,
            _ => runs.push((label, 1)),
        }
    }
    runs
}

/// Remove (`forward`) or put back `by` items from one side's count of a label, keeping the
/// intersection `common` (`Σ min(own, other)`) in step.
fn shift_count(own: &mut u32, other: u32, common: &mut u64, by: u32, forward: bool) {
    let before = (*own).min(other);
    if forward {
        *own -= by;
    } else {
        *own += by;
    }
    let after = (*own).min(other);
    *common = *common - u64::from(before) + u64::from(after);
}
