//! The graphs `policyc diff` compares, one per target, for the generic GED of [`crate::ged`]:
//! the BT as a tree, the FSM's metrics graph (one edge per distinct pair, labeled with its set
//! of transition kinds) and the HFSM's flattened multigraph; and the FSM's graph prepared
//! directly (the effort metric compares two 40k-state FSMs).

use crate::bt::Bt;
use crate::fsm::{Fsm, StateKind};
use crate::ged::{ged_prepared, GedOptions, GedResult, Graph, Prepared};
use crate::hfsm::{FlatVertex, Hfsm};
use crate::lower::names::{LocalMap, NameKey, NameKeys, Word};
use crate::model::Model;
use crate::HashMap;

impl Graph {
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

/// The FSM's metrics graph as [`Graph::of_fsm`] then the generic preparation would prepare it
/// (the same label ids, in the same first-appearance order), without building label strings: a
/// node label is its state kind and action (entities and skills compared by name, as the
/// strings would be), an edge label the set of its transition kinds.
fn prepare_fsm(fsm: &Fsm, labeled: bool, labels: &mut FsmLabels) -> Prepared {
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
            // `Graph::of_fsm` keeps the edge but the generic preparation drops it: so do we.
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

/// The label ids [`prepare_fsm`] gives states and edges: the ids the generic interner would give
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
        };
        let key = match kind.action() {
            Some(action) => self.keys.action(action),
            None if matches!(kind, StateKind::Selector) => self.keys.word(Word::SelectorLabel),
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

/// `ged(&Graph::of_fsm(g1, model), &Graph::of_fsm(g2, model), options)`, the same result,
/// without building the label strings (the effort metric compares two 40k-state FSMs).
/// Both FSMs must be lowered from one model.
pub fn fsm_ged(g1: &Fsm, g2: &Fsm, model: &Model, options: GedOptions) -> GedResult {
    fsm_ged_with_keys(g1, g2, NameKeys::new(model), options)
}

/// [`fsm_ged`] with name classes computed once for several lowerings.
pub(crate) fn fsm_ged_with_keys(g1: &Fsm, g2: &Fsm, keys: NameKeys, options: GedOptions) -> GedResult {
    let mut labels = FsmLabels::new(keys);
    let p1 = prepare_fsm(g1, options.labeled, &mut labels);
    let p2 = prepare_fsm(g2, options.labeled, &mut labels);
    ged_prepared(&p1, &p2, options)
}
