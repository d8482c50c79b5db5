//! Symbolic execution of a BT under the assumptions of SPEC §3.2: every action returns Running
//! when ticked, and (for the nominal plan) succeeds and applies its declared effects.
//!
//! One tick function, [`IncrementalTicker`], which re-evaluates only the subtrees whose
//! conditions changed so that simulating the nominal plan of a 10k-goal task stays linear. The
//! definition of a tick is the runtime's BT executor; a test (`tests/lower_fsm.rs`) checks the
//! ticker against it on random trees.

use std::collections::BTreeSet;

use crate::bt::{Bt, NodeId, NodeKind};
use crate::fsm::{NominalPlan, Outcome, PlanEnd};
use crate::model::{GoalKind, GroundAtom, Model, PatternArg};

use super::names::LocalMap;

/// The ground conditions a BT reads, densely numbered in pre-order of first appearance.
#[derive(Clone, Debug, Default)]
pub struct AtomTable {
    pub atoms: Vec<GroundAtom>,
    /// Atom → its index, bucketed by the atom's first entity (see [`LocalMap`]).
    index: LocalMap<AtomKey, usize>,
    /// The atom of each BT node `of_bt` read (`NO_ATOM` for other nodes), so the ticker need
    /// not look the atoms up again.
    of_node: Vec<u32>,
}

const NO_ATOM: u32 = u32::MAX;

/// An atom as a map key: inline for up to two arguments, so comparing keys reads no heap.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum AtomKey {
    Short { condition: u32, arity: u8, args: u64 },
    Long(GroundAtom),
}

impl AtomKey {
    fn of(atom: &GroundAtom) -> AtomKey {
        if atom.args.len() <= 2 {
            let args = atom.args.iter().fold(0u64, |packed, e| packed << 32 | u64::from(e.0));
            AtomKey::Short { condition: atom.condition.0, arity: atom.args.len() as u8, args }
        } else {
            AtomKey::Long(atom.clone())
        }
    }
}

/// The [`LocalMap`] bucket of an atom: its first entity.
fn atom_bucket(atom: &GroundAtom) -> Option<u32> {
    atom.args.first().map(|e| e.0)
}

impl AtomTable {
    /// Every Condition atom of the BT and every goal atom.
    pub fn of_bt(bt: &Bt) -> AtomTable {
        let mut table = AtomTable::default();
        // At most one atom per node (reserving costs no pass over a tree that may not fit in
        // the cache, and untouched reserved memory costs nothing).
        table.atoms.reserve(bt.len() / 2);
        table.index.reserve(bt.len() / 2);
        table.of_node = vec![NO_ATOM; bt.len()];
        for (index, node) in bt.nodes.iter().enumerate() {
            if let NodeKind::Condition(atom) = &node.kind {
                table.of_node[index] = table.insert(atom) as u32;
            }
        }
        for goal in &bt.goals {
            table.insert(&goal.atom);
        }
        table
    }

    fn insert(&mut self, atom: &GroundAtom) -> usize {
        let (bucket, key) = (atom_bucket(atom), AtomKey::of(atom));
        if let Some(&i) = self.index.get(bucket, &key) {
            return i;
        }
        self.atoms.push(atom.clone());
        self.index.insert_new(bucket, key, self.atoms.len() - 1);
        self.atoms.len() - 1
    }

    pub fn maybe_index(&self, atom: &GroundAtom) -> Option<usize> {
        self.index.get(atom_bucket(atom), &AtomKey::of(atom)).copied()
    }

    pub fn len(&self) -> usize {
        self.atoms.len()
    }

    pub fn is_empty(&self) -> bool {
        self.atoms.is_empty()
    }
}

/// What one memoryless tick of the BT does when every action returns Running.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TickResult {
    /// Running when an action was reached, else the root's Success or Failure.
    pub outcome: Outcome,
    /// The Action node that was ticked (and returned Running).
    pub action: Option<NodeId>,
}

/// The cached result of one node in the [`IncrementalTicker`].
/// Packed into 12 bytes (an `Option` of it too): the cache has an entry per BT node.
#[derive(Clone, Copy, Debug)]
struct CachedResult {
    /// The ticked Action node, or `NO_ACTION`.
    action: u32,
    /// For a control node: the position of the child that decided its status (the number of
    /// children when every child continued).
    stop: u32,
    outcome: Outcome,
}

const NO_ACTION: u32 = u32::MAX;

impl CachedResult {
    fn new(result: TickResult, stop: usize) -> CachedResult {
        CachedResult {
            action: result.action.map_or(NO_ACTION, |node| node.0),
            stop: stop as u32,
            outcome: result.outcome,
        }
    }

    fn result(self) -> TickResult {
        TickResult {
            outcome: self.outcome,
            action: (self.action != NO_ACTION).then_some(NodeId(self.action)),
        }
    }
}

/// Re-ticks a BT after a few conditions change, re-evaluating only the affected subtrees.
///
/// Invariant: a node whose cached status depends on a condition that changed is dirty. A
/// Condition node that was evaluated watches its atom; a change marks it dirty and walks up,
/// recording the child in its parent's dirty set, and stops at a parent that never reached the
/// child (its position is after the parent's deciding child) or that is already dirty.
pub struct IncrementalTicker<'a> {
    bt: &'a Bt,
    /// The atom index of each Condition node (`NO_ATOM`: none).
    atom_of_node: Vec<u32>,
    position_in_parent: Vec<u32>,
    cache: Vec<Option<CachedResult>>,
    dirty: Vec<bool>,
    /// Per control node: the first position of a child that changed since it last looked
    /// (`NONE`: none). The first is all re-evaluation needs: it re-evaluates the children from
    /// there in order, and a changed child further on is marked dirty itself, so it is
    /// recomputed when reached.
    first_dirty_child: Vec<u32>,
    /// Condition nodes whose cached status reads each atom (each subscribed at most once), as
    /// lists chained through `next_watcher`: the newest watcher of each atom (`NONE`: none).
    first_watcher: Vec<u32>,
    next_watcher: Vec<u32>,
    watching: Vec<bool>,
}

const NONE: u32 = u32::MAX;

impl<'a> IncrementalTicker<'a> {
    pub fn new(bt: &'a Bt, atoms: &AtomTable) -> IncrementalTicker<'a> {
        // The table remembers the atom of each node it read; a table of another tree is looked up.
        let atom_of_node = bt
            .nodes
            .iter()
            .enumerate()
            .map(|(index, node)| match &node.kind {
                NodeKind::Condition(atom) => match atoms.of_node.get(index) {
                    Some(&known) if atoms.atoms.get(known as usize) == Some(atom) => known,
                    _ => atoms.maybe_index(atom).map_or(NO_ATOM, |a| a as u32),
                },
                _ => NO_ATOM,
            })
            .collect();
        IncrementalTicker::with_atom_of_node(bt, atoms.len(), atom_of_node)
    }

    /// A ticker with the atom index of each node already known (`AtomTable::of_node` of a
    /// table built from `bt` itself: no atom is compared or looked up again).
    fn with_atom_of_node(bt: &'a Bt, atoms: usize, atom_of_node: Vec<u32>) -> IncrementalTicker<'a> {
        let n = bt.len();
        let mut position_in_parent = vec![0u32; n];
        for node in &bt.nodes {
            for (position, child) in node.children.iter().enumerate() {
                position_in_parent[child.index()] = position as u32;
            }
        }
        IncrementalTicker {
            bt,
            atom_of_node,
            position_in_parent,
            cache: vec![None; n],
            dirty: vec![true; n],
            first_dirty_child: vec![NONE; n],
            first_watcher: vec![NONE; atoms],
            next_watcher: vec![NONE; n],
            watching: vec![false; n],
        }
    }

    /// Tick the root with the current atom values.
    pub fn tick(&mut self, values: &[bool]) -> TickResult {
        if self.bt.is_empty() {
            return TickResult { outcome: Outcome::Failure, action: None };
        }
        self.evaluate(Bt::ROOT, values, 0).result()
    }

    /// Atom `atom` changed value: invalidate what read it.
    pub fn atom_changed(&mut self, atom: usize) {
        let Some(first) = self.first_watcher.get_mut(atom) else {
            return;
        };
        // Marking subscribes nothing, so the list can be taken whole.
        let mut watcher = std::mem::replace(first, NONE);
        while watcher != NONE {
            let node = watcher as usize;
            watcher = std::mem::replace(&mut self.next_watcher[node], NONE);
            self.watching[node] = false;
            self.mark_dirty(NodeId(node as u32));
        }
    }

    fn mark_dirty(&mut self, mut node: NodeId) {
        loop {
            if self.dirty[node.index()] {
                return;
            }
            self.dirty[node.index()] = true;
            let Some(parent) = self.bt.node(node).parent else {
                return;
            };
            let position = self.position_in_parent[node.index()];
            // A parent that never reached this child does not depend on it.
            if let Some(cached) = self.cache[parent.index()] {
                if !self.dirty[parent.index()] && position > cached.stop {
                    return;
                }
            }
            let first = &mut self.first_dirty_child[parent.index()];
            *first = (*first).min(position);
            node = parent;
        }
    }

    fn evaluate(&mut self, id: NodeId, values: &[bool], depth: usize) -> CachedResult {
        if !self.dirty[id.index()] {
            if let Some(cached) = self.cache[id.index()] {
                return cached;
            }
        }
        let bt = self.bt;
        let node = bt.node(id);
        let computed = match &node.kind {
            NodeKind::Condition(_) => {
                let atom = self.atom_of_node[id.index()];
                let atom = (atom != NO_ATOM).then_some(atom as usize);
                let holds = atom.and_then(|a| values.get(a).copied()).unwrap_or(false);
                if let Some(atom) = atom {
                    if !self.watching[id.index()] {
                        self.watching[id.index()] = true;
                        self.next_watcher[id.index()] = self.first_watcher[atom];
                        self.first_watcher[atom] = id.0;
                    }
                }
                let outcome = if holds { Outcome::Success } else { Outcome::Failure };
                CachedResult::new(TickResult { outcome, action: None }, 0)
            }
            NodeKind::Action(_) => {
                CachedResult::new(TickResult { outcome: Outcome::Running, action: Some(id) }, 0)
            }
            NodeKind::Sequence | NodeKind::Fallback => {
                let continue_on =
                    if node.kind == NodeKind::Sequence { Outcome::Success } else { Outcome::Failure };
                // Re-evaluate from the first changed child it reached; `None` when only
                // children it never reached changed, so its status stands.
                let start = match self.cache[id.index()] {
                    None => Some(0),
                    Some(previous) => Some(self.first_dirty_child[id.index()])
                        .filter(|&position| position != NONE && position <= previous.stop)
                        .map(|position| position as usize),
                };
                match start {
                    None => self.cache[id.index()].unwrap_or(CachedResult::new(
                        TickResult { outcome: Outcome::Failure, action: None },
                        0,
                    )),
                    Some(start) => self.evaluate_children(id, start, continue_on, values, depth),
                }
            }
        };
        self.cache[id.index()] = Some(computed);
        self.dirty[id.index()] = false;
        computed
    }

    fn evaluate_children(
        &mut self,
        id: NodeId,
        start: usize,
        continue_on: Outcome,
        values: &[bool],
        depth: usize,
    ) -> CachedResult {
        let children = &self.bt.node(id).children;
        // Depth is bounded by the planner (no expansion cycles); this guards a malformed tree.
        if depth > 10_000 {
            return CachedResult::new(TickResult { outcome: Outcome::Failure, action: None }, 0);
        }
        // Every child from `start` (the first changed one) is re-evaluated in order until one
        // decides; a changed child past that one is dirty itself.
        self.first_dirty_child[id.index()] = NONE;
        let mut position = start;
        while position < children.len() {
            let child = children[position];
            let child_result = self.evaluate(child, values, depth + 1);
            if child_result.outcome != continue_on {
                return CachedResult { stop: position as u32, ..child_result };
            }
            position += 1;
        }
        CachedResult::new(TickResult { outcome: continue_on, action: None }, children.len())
    }
}

/// The world of the nominal-plan simulation: one value per atom of the BT, with the effects of
/// skills applied as SPEC §1 says (`del` then `post`; an `exclusive` post falsifies its siblings).
pub struct NominalWorld<'a> {
    model: &'a Model,
    atoms: &'a AtomTable,
    pub values: Vec<bool>,
    /// The atoms of `always` goals: forced true throughout.
    always: Vec<usize>,
    /// Atoms currently true, by condition (so exclusivity never scans every atom).
    true_by_condition: Vec<BTreeSet<usize>>,
    /// Atoms currently true, by condition and first argument (so `del ObjectAt(o, _)` looks only
    /// at the atoms about `o`).
    true_by_first_arg: LocalMap<(u32, u32), Vec<u32>>,
    /// Zobrist hash of `values`, to detect a repeated world state in constant time per change.
    hash: u128,
    /// How many atoms are true: equal world states have equal counts, and a plan's states of
    /// one count are close in time, so the states seen are kept by count (see `nominal_plan`).
    true_count: u32,
}

fn zobrist_key(index: usize) -> u128 {
    // splitmix64, twice: a fixed, well-mixed key per atom (determinism matters, secrecy not).
    fn splitmix(mut x: u64) -> u64 {
        x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
        x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        x ^ (x >> 31)
    }
    let low = splitmix(index as u64);
    let high = splitmix(low ^ 0xD6E8_FEB8_6659_FD93);
    ((high as u128) << 64) | low as u128
}

impl<'a> NominalWorld<'a> {
    /// Every `always` goal holds, every other condition is false.
    pub fn new(model: &'a Model, bt: &Bt, atoms: &'a AtomTable) -> NominalWorld<'a> {
        let always: Vec<usize> = bt
            .goals
            .iter()
            .filter(|g| g.kind == GoalKind::Always)
            .filter_map(|g| atoms.maybe_index(&g.atom))
            .collect();
        let mut world = NominalWorld {
            model,
            atoms,
            values: vec![false; atoms.len()],
            always: always.clone(),
            true_by_condition: Vec::new(),
            true_by_first_arg: LocalMap::default(),
            hash: 0,
            true_count: 0,
        };
        for atom in always {
            world.set(atom, true, &mut Vec::new());
        }
        world
    }

    pub fn hash(&self) -> u128 {
        self.hash
    }

    /// How many atoms are true.
    pub fn true_count(&self) -> u32 {
        self.true_count
    }

    fn set(&mut self, atom: usize, value: bool, changed: &mut Vec<usize>) {
        if self.values[atom] == value {
            return;
        }
        self.values[atom] = value;
        self.hash ^= zobrist_key(atom);
        if value {
            self.true_count += 1;
        } else {
            self.true_count -= 1;
        }
        let condition = self.atoms.atoms[atom].condition.0;
        if self.true_by_condition.len() <= condition as usize {
            self.true_by_condition.resize_with(condition as usize + 1, BTreeSet::new);
        }
        let set = &mut self.true_by_condition[condition as usize];
        if value {
            set.insert(atom);
        } else {
            set.remove(&atom);
        }
        if let Some(first) = self.atoms.atoms[atom].args.first() {
            // A sorted vector: few atoms share a condition and a first entity.
            let (bucket, key) = (Some(first.0), (condition, first.0));
            match self.true_by_first_arg.get_mut(bucket, &key) {
                Some(list) => match (list.binary_search(&(atom as u32)), value) {
                    (Err(at), true) => list.insert(at, atom as u32),
                    (Ok(at), false) => {
                        list.remove(at);
                    }
                    _ => {}
                },
                None if value => self.true_by_first_arg.insert_new(bucket, key, vec![atom as u32]),
                None => {}
            }
        }
        changed.push(atom);
    }

    /// Apply the effects of the action at `node` (which must be an Action node); returns the
    /// atoms whose value changed (an atom may appear twice if it flipped back).
    pub fn apply(&mut self, bt: &Bt, node: NodeId) -> Vec<usize> {
        let mut changed = Vec::new();
        let NodeKind::Action(action) = &bt.node(node).kind else {
            return changed;
        };
        let model = self.model;
        let Some(skill) = model.skills.get(action.skill.index()) else {
            return changed;
        };
        for pattern in &skill.del {
            let first = match pattern.args.first() {
                Some(PatternArg::Param(i)) => action.args.get(*i).copied(),
                Some(PatternArg::Entity(e)) => Some(*e),
                _ => None,
            };
            let true_now: Vec<usize> = match first {
                Some(entity) => self
                    .true_by_first_arg
                    .get(Some(entity.0), &(pattern.condition.0, entity.0))
                    .map(|list| list.iter().map(|&atom| atom as usize).collect())
                    .unwrap_or_default(),
                None => self
                    .true_by_condition
                    .get(pattern.condition.index())
                    .map(|set| set.iter().copied().collect())
                    .unwrap_or_default(),
            };
            for atom in true_now {
                let matches =
                    pattern.args.iter().zip(&self.atoms.atoms[atom].args).all(|(arg, entity)| match *arg {
                        PatternArg::Param(i) => action.args.get(i) == Some(entity),
                        PatternArg::Entity(e) => e == *entity,
                        PatternArg::Wildcard => true,
                    });
                if matches {
                    self.set(atom, false, &mut changed);
                }
            }
        }
        for pattern in &skill.post {
            let Some(ground) = model.maybe_instantiate(pattern, &action.args) else {
                continue;
            };
            let exclusive = model.conditions.get(ground.condition.index()).is_some_and(|c| c.exclusive);
            if exclusive {
                let true_now: Vec<usize> = self
                    .true_by_condition
                    .get(ground.condition.index())
                    .map(|s| s.iter().copied().collect())
                    .unwrap_or_default();
                for atom in true_now {
                    if self.atoms.atoms[atom] != ground {
                        self.set(atom, false, &mut changed);
                    }
                }
            }
            if let Some(atom) = self.atoms.maybe_index(&ground) {
                self.set(atom, true, &mut changed);
            }
        }
        for atom in self.always.clone() {
            self.set(atom, true, &mut changed);
        }
        changed
    }
}

/// The nominal plan of SPEC §3.2: tick the BT, run the action it reaches, assume it succeeds
/// and apply its effects, until the root succeeds or fails, the world repeats (chattering) or
/// the step bound (4 steps per BT node, plus 16) is reached.
pub fn nominal_plan(bt: &Bt, model: &Model) -> NominalPlan {
    let mut atoms = AtomTable::of_bt(bt);
    // The table was built from this tree: its atom per node is the ticker's as it is.
    let atom_of_node = std::mem::take(&mut atoms.of_node);
    let mut ticker = IncrementalTicker::with_atom_of_node(bt, atoms.len(), atom_of_node);
    let mut world = NominalWorld::new(model, bt, &atoms);
    let bound = bt.len() * 4 + 16;
    // World hashes seen, bucketed by the number of true atoms: the lookups stay among recent
    // states, where one hash set over every state of a long plan misses the cache each step.
    let mut seen: LocalMap<u128, ()> = LocalMap::default();
    seen.insert_new(Some(world.true_count()), world.hash(), ());
    let mut steps = Vec::new();
    loop {
        let tick = ticker.tick(&world.values);
        let action = match (tick.outcome, tick.action) {
            (Outcome::Success, _) => return NominalPlan { steps, end: PlanEnd::Success },
            (Outcome::Running, Some(action)) => action,
            _ => return NominalPlan { steps, end: PlanEnd::Failure },
        };
        if steps.len() >= bound {
            return NominalPlan { steps, end: PlanEnd::Bounded };
        }
        for atom in world.apply(bt, action) {
            ticker.atom_changed(atom);
        }
        let (bucket, hash) = (Some(world.true_count()), world.hash());
        if seen.get(bucket, &hash).is_some() {
            return NominalPlan { steps, end: PlanEnd::Repeats };
        }
        seen.insert_new(bucket, hash, ());
        steps.push(action);
    }
}
