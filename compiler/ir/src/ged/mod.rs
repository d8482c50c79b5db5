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
//!
//! The module is generic: [`graph`] (the multigraph and its prepared form), [`bounds`] (lower
//! bounds), [`search`] (upper bounds and branch-and-bound) and [`script`] (edit scripts). It knows
//! nothing of BTs or state machines; the graphs of the compiled targets are built in
//! [`crate::diff`].

mod bounds;
mod graph;
mod script;
mod search;

use serde::Serialize;

use crate::HashMap;
use bounds::{assignment_bound, multiset_lower_bound, Partial};
pub(crate) use graph::Prepared;
pub use graph::{mapping_cost, Graph, GraphEdge, GraphNode};
use graph::{mapping_cost_prepared, Interner};
pub use script::edit_script;
use search::{local_search, structural_mapping, Search};

// Kept here for callers that name them through `ged`.
pub use crate::diff::fsm_ged;
pub(crate) use crate::diff::fsm_ged_with_keys;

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

/// The graph edit distance between `g1` and `g2`, proved where possible within the budget.
pub fn ged(g1: &Graph, g2: &Graph, options: GedOptions) -> GedResult {
    let mut nodes = Interner { ids: HashMap::default() };
    let mut edges = Interner { ids: HashMap::default() };
    let p1 = Prepared::new(g1, options.labeled, &mut nodes, &mut edges);
    let p2 = Prepared::new(g2, options.labeled, &mut nodes, &mut edges);
    ged_prepared(&p1, &p2, options)
}

pub(crate) fn ged_prepared(p1: &Prepared, p2: &Prepared, options: GedOptions) -> GedResult {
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
