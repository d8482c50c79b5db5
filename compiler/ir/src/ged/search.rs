//! Upper bounds (a structural matching by colour refinement, local search over relocations
//! and swaps) and the branch-and-bound that proves the distance.

use super::bounds::{assignment_bound, assignment_delta, insertion_cost, Partial};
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

pub(super) struct Search<'a> {
    pub(super) g1: &'a Prepared,
    pub(super) g2: &'a Prepared,
    pub(super) best_cost: u64,
    pub(super) best_mapping: Vec<Option<u32>>,
    pub(super) expansions: u64,
    pub(super) budget: u64,
    pub(super) exhausted: bool,
    /// Lower bound of the root; the global lower bound when the budget runs out.
    pub(super) root_bound: u64,
}

impl Search<'_> {
    /// Depth-first branch-and-bound below `partial`; the next g1 node is the remaining one with
    /// the fewest good candidates (the smallest assignment row).
    pub(super) fn explore(&mut self, partial: &mut Partial, depth: usize) {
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
