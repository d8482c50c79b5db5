//! Lower bounds on the GED: label and degree multisets, and the bipartite assignment bound
//! (solved by the Hungarian method) over a partial mapping.

use super::graph::{bundle_cost, common_count, Prepared};

/// Lower bound on Σ bundle costs between one node's bundles `a` and another's `b` under any
/// pairing of their neighbours: sorted multiplicities (L1) and the label multiset bound. Sizes
/// come sorted from largest to smallest, labels sorted.
fn local_bound(a: &Local, b: &Local) -> u64 {
    let len = a.sizes.len().max(b.sizes.len());
    let mut l1 = 0u64;
    for i in 0..len {
        let x = a.sizes.get(i).copied().unwrap_or(0);
        let y = b.sizes.get(i).copied().unwrap_or(0);
        l1 += x.abs_diff(y);
    }
    let total = (a.labels.len().max(b.labels.len()) as u64) - common_count(&a.labels, &b.labels);
    l1.max(total)
}

/// A node's bundles to other remaining nodes in one direction: sizes (largest first), their
/// labels (sorted) and the sum of the sizes.
struct Local {
    sizes: Vec<u64>,
    labels: Vec<u32>,
    total: u64,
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
/// multiset bound and the degree bound (sorted loop, out- and in-degree vectors, half each);
/// at least the unlabeled form of the same bounds rounded up to the unlabeled parity.
pub(super) fn multiset_lower_bound(g1: &Prepared, g2: &Prepared) -> u64 {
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
    let labeled = node_bound + edge_label_bound.max(degree_bound);
    // The same bounds on the structure alone, which every labeled cost also pays, at the
    // parity every unlabeled cost has.
    let structure =
        (g1.n.abs_diff(g2.n) as u64) + g1.edge_count().abs_diff(g2.edge_count()).max(degree_bound);
    labeled.max(round_up_to_parity(structure, unlabeled_parity(g1, g2)))
}

/// The parity of every unlabeled cost between `g1` and `g2`: a mapping deletes `n1 - k` nodes
/// and inserts `n2 - k` (k mapped), and each ordered pair of either graph is counted once with
/// `|a - b| ≡ a + b`, its bundle alone, or nothing; so every cost is `n1 + n2 + m1 + m2` mod 2.
pub(super) fn unlabeled_parity(g1: &Prepared, g2: &Prepared) -> u64 {
    (g1.n as u64 + g2.n as u64 + g1.edge_count() + g2.edge_count()) % 2
}

/// The least value `>= value` with the given parity: a lower bound on a cost of that parity.
pub(super) fn round_up_to_parity(value: u64, parity: u64) -> u64 {
    value + (value + parity) % 2
}

/// Hungarian method (shortest augmenting paths with potentials) on a square cost matrix;
/// returns the minimum total and the column of each row.
pub(super) fn hungarian(cost: &[Vec<i64>]) -> (i64, Vec<usize>) {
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
pub(super) struct Partial {
    /// g1 node → `None` unassigned, `Some(None)` deleted, `Some(Some(v))` mapped.
    pub(super) map1: Vec<Option<Option<u32>>>,
    /// g2 node → its g1 preimage.
    pub(super) inverse: Vec<Option<u32>>,
    /// Exact cost of everything between assigned nodes.
    pub(super) cost: u64,
}

impl Partial {
    pub(super) fn new(n1: usize, n2: usize) -> Partial {
        Partial { map1: vec![None; n1], inverse: vec![None; n2], cost: 0 }
    }
}

/// Exact cost added by assigning g1 node `u` to `target`: node cost, its self-loop, and every
/// pair between `u` and already assigned g1 nodes (both directions), including g2 edges
/// between `target` and images of assigned nodes that have no counterpart in g1.
pub(super) fn assignment_delta(
    g1: &Prepared,
    g2: &Prepared,
    partial: &Partial,
    u: usize,
    target: Option<u32>,
) -> u64 {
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

/// The assignment lower bound on the cost of completing `partial`, doubled (half-edges are
/// integers this way), with the assignment's suggested target of each remaining g1 node.
pub(super) struct AssignmentBound {
    pub(super) doubled: i64,
    /// Remaining g1 nodes, in the matrix's row order.
    pub(super) rows: Vec<usize>,
    /// The assignment: for each row, `Some(g2 node)` or `None` (deleted).
    pub(super) suggestion: Vec<Option<u32>>,
}

pub(super) fn assignment_bound(g1: &Prepared, g2: &Prepared, partial: &Partial) -> AssignmentBound {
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
        sizes.sort_unstable_by(|x, y| y.cmp(x));
        labels.sort_unstable();
        let total = sizes.iter().sum();
        Local { sizes, labels, total }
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
    for (i, &u) in rows.iter().enumerate() {
        for (j, &v) in columns.iter().enumerate() {
            let exact = assignment_delta(g1, g2, partial, u, Some(v as u32)) as i64;
            let (out_a, in_a) = &local1[i];
            let (out_b, in_b) = &local2[j];
            let half = local_bound(out_a, out_b) + local_bound(in_a, in_b);
            matrix[i][j] = 2 * exact + half as i64;
        }
        let (out_a, in_a) = &local1[i];
        let deletion =
            2 * assignment_delta(g1, g2, partial, u, None) as i64 + (out_a.total + in_a.total) as i64;
        matrix[i][c + i] = deletion;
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
        let (out_b, in_b) = &local2[j];
        let half = out_b.total + in_b.total;
        matrix[r + j][j] = 2 * exact as i64 + half as i64;
        for k in 0..r {
            matrix[r + j][c + k] = 0;
        }
    }
    let (total, assignment) = hungarian(&matrix);
    let suggestion = (0..r).map(|i| (assignment[i] < c).then(|| columns[assignment[i]] as u32)).collect();
    AssignmentBound { doubled: total, rows, suggestion }
}
