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
//! degree multiset bounds; a bipartite assignment bound (node cost plus the exact cost to
//! already-mapped nodes plus half a local bound on the remaining edges, solved by the Hungarian
//! method); and parity: every unlabeled cost is `n1 + n2 + m1 + m2` mod 2, so an unlabeled bound
//! rounds up to that parity, and the labeled cost, never below the unlabeled one, is bounded by
//! it too. Upper bounds: a structural matching (label refinement), the assignment's mapping,
//! and local search. Branch-and-bound runs only while the bounds differ, within a budget of
//! node expansions: it assigns the g1 node next to assigned ones with the fewest candidates left
//! below the best cost (so a wrong choice closes its branch as soon as some node has none), with
//! O(degree) bounds at every node and the assignment bound where they leave a gap. When the
//! budget runs out both bounds are returned with `exact: false` and [`Unproved::Budget`]; on
//! graphs too large for the search it is not run ([`Unproved::TooLarge`]).
//!
//! The module is generic: [`graph`] (the multigraph and its prepared form), [`bounds`] (lower
//! bounds), [`search`] (upper bounds and branch-and-bound) and [`script`] (edit scripts). It knows
//! nothing of BTs or state machines; the graphs of the compiled targets are built in
//! [`crate::analysis::diff`].

mod bounds;
mod graph;
mod script;
mod search;

use serde::Serialize;

use crate::HashMap;
use bounds::{assignment_bound, multiset_lower_bound, round_up_to_parity, unlabeled_parity, Partial};
pub(crate) use graph::Prepared;
pub use graph::{mapping_cost, Graph, GraphEdge, GraphNode};
use graph::{mapping_cost_prepared, Interner};
pub use script::{edit_script, Edit, EditScript, Renamed};
use search::{local_search, structural_mapping, Search};

// Kept here for callers that name it through `ged`.
pub use crate::analysis::diff::fsm_ged;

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
    /// Why the distance is not proved (`None` when it is).
    pub unproved: Option<Unproved>,
}

/// Why a GED result is only bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "reason", rename_all = "kebab-case")]
pub enum Unproved {
    /// The search ran out of its budget of node expansions: a larger budget may prove it.
    Budget { budget: u64 },
    /// The graphs are too large for the exact search, which was not run: a budget cannot help.
    /// Its limits: nodes (both graphs together: one g1 node per level of the search) and node
    /// pairs (g1 × g2: each expansion looks at the frontier's candidate pairs).
    TooLarge { nodes: u64, pairs: u64, node_limit: u64, pair_limit: u64 },
}

impl Unproved {
    /// `not proved within the budget of 50000 node expansions; raise --budget`, or why the
    /// search was not run.
    pub fn describe(&self) -> String {
        match self {
            Unproved::Budget { budget } => {
                let plural = if *budget == 1 { "" } else { "s" };
                format!("not proved within the budget of {budget} node expansion{plural}; raise --budget")
            }
            Unproved::TooLarge { nodes, pairs, node_limit, pair_limit } => format!(
                "not proved: the exact search was not run, the graphs have {nodes} nodes and {pairs} \
                 node pairs (its limits are {node_limit} and {pair_limit}); a larger --budget does not \
                 change that"
            ),
        }
    }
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

/// Above this many nodes (both graphs together) the cubic assignment bound is not computed,
/// neither at the root nor in the search: only the multiset bounds, the structural mapping,
/// local search and the search's O(degree) bounds are used.
const ASSIGNMENT_LIMIT: usize = 400;
/// Above this many node pairs (g1 nodes × g2 nodes) branch-and-bound is not attempted: one
/// expansion looks at every candidate pair of the frontier.
pub const SEARCH_PAIR_LIMIT: u64 = 40_000;
/// Above this many nodes (both graphs together) branch-and-bound is not attempted: it recurses
/// one level per g1 node.
pub const SEARCH_NODE_LIMIT: u64 = 600;

/// The graph edit distance between `g1` and `g2`, proved where possible within the budget.
pub fn ged(g1: &Graph, g2: &Graph, options: GedOptions) -> GedResult {
    let mut nodes = Interner { ids: HashMap::default() };
    let mut edges = Interner { ids: HashMap::default() };
    let p1 = Prepared::new(g1, options.labeled, &mut nodes, &mut edges);
    let p2 = Prepared::new(g2, options.labeled, &mut nodes, &mut edges);
    ged_prepared(&p1, &p2, options)
}

pub(crate) fn ged_prepared(p1: &Prepared, p2: &Prepared, options: GedOptions) -> GedResult {
    ged_prepared_with(p1, p2, options, Limits::DEFAULT)
}

/// Size limits of the bounds and the search (constants but for tests).
#[derive(Clone, Copy)]
struct Limits {
    assignment: usize,
    assignment_in_search: usize,
    search_nodes: u64,
    search_pairs: u64,
}

impl Limits {
    const DEFAULT: Limits = Limits {
        assignment: ASSIGNMENT_LIMIT,
        assignment_in_search: ASSIGNMENT_LIMIT,
        search_nodes: SEARCH_NODE_LIMIT,
        search_pairs: SEARCH_PAIR_LIMIT,
    };
}

fn ged_prepared_with(p1: &Prepared, p2: &Prepared, options: GedOptions, limits: Limits) -> GedResult {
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

    if lower < upper && total_nodes <= limits.assignment {
        let root = assignment_bound(p1, p2, &Partial::new(p1.n, p2.n));
        expansions += 1;
        let mut assigned = (root.doubled.max(0) as u64).div_ceil(2);
        if !options.labeled {
            assigned = round_up_to_parity(assigned, unlabeled_parity(p1, p2));
        }
        lower = lower.max(assigned);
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
    let pairs = p1.n as u64 * p2.n as u64;
    let mut unproved = None;
    let nodes = total_nodes as u64;
    if lower < upper && (pairs > limits.search_pairs || nodes > limits.search_nodes) {
        unproved = Some(Unproved::TooLarge {
            nodes,
            pairs,
            node_limit: limits.search_nodes,
            pair_limit: limits.search_pairs,
        });
    } else if lower < upper {
        let mut search = Search::new(
            p1,
            p2,
            options.labeled,
            total_nodes <= limits.assignment_in_search,
            (upper, mapping.clone()),
            options.budget,
            lower,
        );
        search.explore(0);
        expansions += search.expansions;
        upper = search.best_cost;
        mapping = search.best_mapping;
        if search.exhausted {
            lower = search.root_bound.min(upper);
            if lower < upper {
                unproved = Some(Unproved::Budget { budget: options.budget });
            }
        } else {
            lower = upper;
        }
    }
    let lower = lower.min(upper);
    debug_assert_eq!(unproved.is_none(), lower == upper);
    GedResult {
        bounds: GedBounds { ged: upper, exact: lower == upper, lower, upper },
        mapping: mapping.into_iter().map(|m| m.map(|v| v as usize)).collect(),
        expansions: expansions.max(1),
        unproved,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64*, seeded.
    struct Rng(u64);

    impl Rng {
        fn below(&mut self, n: u64) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) % n.max(1)
        }
    }

    fn random_graph(rng: &mut Rng, max_nodes: u64) -> Graph {
        let mut graph = Graph::default();
        let n = rng.below(max_nodes + 1) as usize;
        for i in 0..n {
            graph.add_node(["A", "B", "C"][rng.below(3) as usize], format!("n{i}"));
        }
        for _ in 0..if n > 0 { rng.below(2 * n as u64 + 2) } else { 0 } {
            let s = rng.below(n as u64) as usize;
            let t = if rng.below(4) == 0 { s } else { rng.below(n as u64) as usize };
            graph.add_edge(s, t, ["x", "y"][rng.below(2) as usize]);
        }
        graph
    }

    /// The search without the assignment bound (as on graphs above 160 nodes, and here not at
    /// the root either, so that it runs more often) is exact too.
    #[test]
    fn search_without_the_assignment_bound_equals_brute_force() {
        let mut rng = Rng(0xC0FF_EE00_1234_5678);
        let limits = Limits {
            assignment: 0,
            assignment_in_search: 0,
            search_nodes: SEARCH_NODE_LIMIT,
            search_pairs: SEARCH_PAIR_LIMIT,
        };
        let mut searched = 0;
        for case in 0..300 {
            let g1 = random_graph(&mut rng, 6);
            let g2 = random_graph(&mut rng, 5);
            for labeled in [false, true] {
                let mut nodes = Interner { ids: HashMap::default() };
                let mut edges = Interner { ids: HashMap::default() };
                let p1 = Prepared::new(&g1, labeled, &mut nodes, &mut edges);
                let p2 = Prepared::new(&g2, labeled, &mut nodes, &mut edges);
                let result = ged_prepared_with(&p1, &p2, GedOptions { labeled, budget: 1_000_000 }, limits);
                let expected = brute_force_ged(&g1, &g2, labeled);
                assert_eq!(result.bounds.ged, expected, "case {case} labeled={labeled}: {g1:?} vs {g2:?}");
                assert!(result.bounds.exact && result.unproved.is_none(), "case {case}");
                if result.expansions > 1 {
                    searched += 1;
                }
            }
        }
        assert!(searched > 100, "the search must run in many cases ({searched})");
    }

    /// Above the pair limit the search is not run, and the result says so without asking for a
    /// larger budget.
    #[test]
    fn too_large_for_the_search_says_why() {
        let mut rng = Rng(99);
        let limits = Limits {
            assignment: 0,
            assignment_in_search: 0,
            search_nodes: SEARCH_NODE_LIMIT,
            search_pairs: 4,
        };
        for _ in 0..50 {
            let g1 = random_graph(&mut rng, 6);
            let g2 = random_graph(&mut rng, 6);
            let mut nodes = Interner { ids: HashMap::default() };
            let mut edges = Interner { ids: HashMap::default() };
            let p1 = Prepared::new(&g1, true, &mut nodes, &mut edges);
            let p2 = Prepared::new(&g2, true, &mut nodes, &mut edges);
            let result = ged_prepared_with(&p1, &p2, GedOptions::labeled(), limits);
            if result.bounds.exact {
                continue;
            }
            let pairs = (g1.nodes.len() * g2.nodes.len()) as u64;
            let nodes = (g1.nodes.len() + g2.nodes.len()) as u64;
            assert_eq!(
                result.unproved,
                Some(Unproved::TooLarge { nodes, pairs, node_limit: SEARCH_NODE_LIMIT, pair_limit: 4 })
            );
            let text = result.unproved.map(|u| u.describe()).unwrap_or_default();
            assert!(text.contains("not run") && !text.contains("raise"), "{text}");
            return;
        }
        panic!("no case left unproved at the root");
    }
}
