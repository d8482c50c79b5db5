//! The graphs `policyc diff` compares, one per target, for the generic GED of [`crate::analysis::ged`]:
//! the BT as a tree, the FSM's metrics graph (one edge per distinct pair, labeled with its set
//! of transition kinds) and the HFSM's flattened multigraph; and the FSM's graph prepared
//! directly (the effort metric compares two 40k-state FSMs); and `policyc diff`'s report: both
//! distances and their edit scripts.

use serde::Serialize;

use crate::analysis::ged::{
    ged, ged_prepared, Edit, EditScript, GedBounds, GedOptions, GedResult, Graph, Prepared, Renamed, Unproved,
};
use crate::bt::{Bt, NodeKind};
use crate::fsm::{Fsm, StateKind};
use crate::hfsm::{FlatVertex, Hfsm};
use crate::lower::names::{LocalMap, NameKey, NameKeys, Word};
use crate::model::Model;
use crate::target::{Compiled, Target};
use crate::{HashMap, HashSet};

impl Graph {
    /// The BT as a tree: parent → child edges, unlabeled; nodes labeled `Fallback`,
    /// `Condition RobotAt(cube)`, `Action MoveTo(cube)` and named as the HFSM's containers are
    /// (`Fallback#3`, `RobotAt(cube)`, a repeated leaf `MoveTo(delivery)#30`), so that edit
    /// scripts can tell nodes apart.
    pub fn of_bt(bt: &Bt, model: &Model) -> Graph {
        let mut graph = Graph::default();
        let mut leaf_names: HashSet<String> = HashSet::default();
        for index in 0..bt.len() {
            let id = crate::bt::NodeId(index as u32);
            let label = bt.node_label(model, id);
            let name = match &bt.node(id).kind {
                NodeKind::Sequence | NodeKind::Fallback => format!("{label}#{index}"),
                NodeKind::Condition(atom) => model.atom_name(atom),
                NodeKind::Action(action) => model.action_name(action),
            };
            let name = if matches!(bt.node(id).kind, NodeKind::Sequence | NodeKind::Fallback)
                || leaf_names.insert(name.clone())
            {
                name
            } else {
                format!("{name}#{index}")
            };
            graph.add_node(label, name);
        }
        // A skill's `retry`/`timeout` are decorator nodes between the action and its parent
        // (README "Retry, backoff, timeout"), after the BT's nodes: `entry` is where an edge
        // into each BT node lands.
        let mut entry: Vec<usize> = (0..bt.len()).collect();
        for (index, node) in bt.nodes.iter().enumerate() {
            let NodeKind::Action(action) = &node.kind else { continue };
            let Some(skill) = model.skills.get(action.skill.index()) else { continue };
            let d = skill.decorators;
            let mut layers = Vec::new();
            if let Some(retry) = d.retry {
                let backoff = if d.backoff_ms > 0 {
                    format!(", backoff {}", crate::model::format_duration_ms(d.backoff_ms))
                } else {
                    String::new()
                };
                layers.push(format!("Retry({retry}{backoff})"));
            }
            if let Some(timeout) = d.timeout_ms {
                layers.push(format!("Timeout({})", crate::model::format_duration_ms(timeout)));
            }
            let action_name = graph.nodes[index].name.clone();
            let mut below = index;
            for label in layers.iter().rev() {
                let kind = label.split('(').next().unwrap_or("Decorator");
                let id = graph.add_node(label.clone(), format!("{kind}#{action_name}"));
                graph.add_edge(id, below, "");
                below = id;
            }
            entry[index] = below;
        }
        for (index, node) in bt.nodes.iter().enumerate() {
            for child in &node.children {
                graph.add_edge(index, entry[child.index()], "");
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

// ---------------------------------------------------------------------------------------------
// `policyc diff`.

/// One distance of a [`DiffReport`]: `{"ged":14,"exact":true,"lower":14,"upper":14}`, with
/// `"unproved":{"reason":"budget","budget":N}` (or `"too-large"`) when it is only bounds.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Distance {
    #[serde(flatten)]
    pub bounds: GedBounds,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unproved: Option<Unproved>,
}

/// The unlabeled or the labeled GED: which distances an edit script realizes, and whose node
/// mapping it follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum GedKind {
    Unlabeled,
    Labeled,
}

/// One edit script of a [`DiffReport`] ([`EditScript`], its edits as text).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Script {
    /// The mapping it follows (and the cost it counts: unlabeled, no relabels).
    pub follows: GedKind,
    /// The distances whose value it realizes, as many edits as each: both when the labeled
    /// mapping also costs the unlabeled distance, else the one it follows.
    pub distances: Vec<GedKind>,
    /// Old name ↦ new name of every node whose name differs (inserted nodes primed where the
    /// old graph has their name).
    pub renamed: Vec<Renamed>,
    /// `remove edge Sequence#0 -> Fallback#1 [entry]`, `add node Fallback#1' [Fallback]`, …,
    /// naming nodes as the old graph does.
    pub edits: Vec<String>,
}

/// `policyc diff` JSON: `{"target":"fsm","unlabeled":{"ged":5,"exact":true,"lower":5,"upper":5},
/// "labeled":{…},"scripts":[{"follows":"unlabeled","distances":["unlabeled"],"renamed":[…],
/// "edits":[…]},{"follows":"labeled",…}]}`: one script when the labeled GED's mapping realizes
/// both distances, else one per distance.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct DiffReport {
    pub target: Target,
    pub unlabeled: Distance,
    pub labeled: Distance,
    pub scripts: Vec<Script>,
}

/// Compare two compiled tasks (typically two files' versions of one task) on one target.
pub fn diff(old: Compiled<'_>, new: Compiled<'_>, target: Target, budget: u64) -> DiffReport {
    let g1 = old.graph(target);
    let g2 = new.graph(target);
    diff_graphs(&g1, &g2, target, budget)
}

/// [`diff`] on graphs already built.
pub fn diff_graphs(g1: &Graph, g2: &Graph, target: Target, budget: u64) -> DiffReport {
    let unlabeled = ged(g1, g2, GedOptions { labeled: false, budget });
    let labeled = ged(g1, g2, GedOptions { labeled: true, budget });
    let text = |script: EditScript, follows: GedKind, distances: Vec<GedKind>| Script {
        follows,
        distances,
        edits: script.lines(),
        renamed: script.renamed,
    };
    // The labeled mapping's script costs its labeled cost; without its relabels, its unlabeled
    // cost. If that is the unlabeled distance too, one script serves both.
    let labeled_script = EditScript::new(g1, g2, &labeled.mapping, true);
    let relabels = labeled_script
        .edits
        .iter()
        .filter(|e| matches!(e, Edit::RelabelNode { .. } | Edit::RelabelEdge { .. }))
        .count() as u64;
    let shared = labeled.bounds.upper == unlabeled.bounds.upper && relabels == 0;
    let scripts = if shared {
        vec![text(labeled_script, GedKind::Labeled, vec![GedKind::Unlabeled, GedKind::Labeled])]
    } else {
        vec![
            text(
                EditScript::new(g1, g2, &unlabeled.mapping, false),
                GedKind::Unlabeled,
                vec![GedKind::Unlabeled],
            ),
            text(labeled_script, GedKind::Labeled, vec![GedKind::Labeled]),
        ]
    };
    DiffReport {
        target,
        unlabeled: Distance { bounds: unlabeled.bounds, unproved: unlabeled.unproved },
        labeled: Distance { bounds: labeled.bounds, unproved: labeled.unproved },
        scripts,
    }
}
