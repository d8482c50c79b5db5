//! The fault-tolerant FSM (SPEC §3.2, the paper's "Reactive State Machine") and the sequential
//! FSM (§3.3), as executable data: states, transitions in the order a state checks them, and
//! guards (boolean formulas over ground conditions).
//!
//! Both are built from the BT by [`crate::lower`]; every state and transition keeps the BT node
//! and source span it came from, so traces, diagnostics and the editor point back at the file.
//!
//! Guards live in one hash-consed arena ([`Guards`]) because the guard of a step in goal k of a
//! task repeats "goals 1..k-1 hold": sharing that prefix keeps a 10k-goal FSM linear in size.

use std::collections::BTreeSet;

use crate::HashMap;

use petgraph::graph::{DiGraph, NodeIndex};
use policyc_syntax::Span;
use serde::Serialize;

use crate::bt::NodeId;
use crate::model::{GroundAction, GroundAtom, Model};

/// The status a running skill, a BT node or an HFSM container reports on a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    Running,
    Success,
    Failure,
}

impl Outcome {
    pub const ALL: [Outcome; 3] = [Outcome::Running, Outcome::Success, Outcome::Failure];

    /// `running`, `success`, `failure`: the event names of the emitters and SCXML.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Running => "running",
            Outcome::Success => "success",
            Outcome::Failure => "failure",
        }
    }
}

/// Index of a state in [`Fsm::states`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct StateId(pub u32);

impl StateId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Index of a formula in a [`Guards`] arena.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct GuardId(pub u32);

impl GuardId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One node of a guard formula. Children always have smaller ids than their parent, so the
/// arena is in topological order and can be evaluated front to back.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Formula {
    Const(bool),
    Atom(GroundAtom),
    /// The skill of this ground action gave up: its `retry` is exhausted and its activation
    /// goes on (README "Retry, backoff, timeout"). The BT's action node then fails on every
    /// tick, so what the BT ticks next depends on it. Only skills with `retry` have one.
    GaveUp(GroundAction),
    Not(GuardId),
    And(Vec<GuardId>),
    Or(Vec<GuardId>),
}

/// The values of a guard's leaves: the ground conditions, and which skills gave up. A closure
/// over atoms is a valuation in which no skill gave up (every guard of a policy without
/// `retry`).
pub trait Valuation {
    fn atom(&mut self, atom: &GroundAtom) -> bool;
    fn gave_up(&mut self, action: &GroundAction) -> bool {
        let _ = action;
        false
    }
}

impl<F: FnMut(&GroundAtom) -> bool + ?Sized> Valuation for F {
    fn atom(&mut self, atom: &GroundAtom) -> bool {
        self(atom)
    }
}

/// A valuation of both kinds of leaf: `conditions` for the atoms, `gave_up` for the skills.
pub struct WithGiveUps<A, G>(pub A, pub G);

impl<A: FnMut(&GroundAtom) -> bool, G: FnMut(&GroundAction) -> bool> Valuation for WithGiveUps<A, G> {
    fn atom(&mut self, atom: &GroundAtom) -> bool {
        (self.0)(atom)
    }
    fn gave_up(&mut self, action: &GroundAction) -> bool {
        (self.1)(action)
    }
}

/// Hash-consed arena of guard formulas, simplified as they are built (constants folded,
/// `x ∧ x` = `x`, `x ∧ ¬x` = false, double negation removed).
#[derive(Clone, Debug)]
pub struct Guards {
    nodes: Vec<Formula>,
    /// Formulas are found again by *anchor*: a conjunction or disjunction by its newest
    /// operand, a negation by its operand, an atom by its first entity. Each anchor chains its
    /// formulas (newest first) through `next`; lowering builds a formula right after its newest
    /// operand, so the lookups stay in recently written memory (a hash table over 170k formulas
    /// would miss the cache on nearly every lookup). `NONE`: empty chain.
    by_operand: Vec<u32>,
    by_entity: Vec<u32>,
    bare_atoms: u32,
    next: Vec<u32>,
    /// Formulas whose anchor's chain was already `CHAIN_LIMIT` long (and the constants), by
    /// hash: the first formula of each hash...
    interned: HashMap<u64, GuardId>,
    /// ...and further formulas whose hash equals an earlier one's (rare).
    collisions: HashMap<u64, Vec<GuardId>>,
}

/// Where a formula is looked up: which chain, or the hash table.
#[derive(Clone, Copy)]
enum Anchor {
    Operand(u32),
    Entity(u32),
    BareAtom,
    Hashed,
}

/// A formula to intern, borrowed: the arena clones or collects it only when it is new.
#[derive(Clone, Copy)]
enum FormulaRef<'a> {
    Atom(&'a GroundAtom),
    GaveUp(&'a GroundAction),
    Not(GuardId),
    And(&'a [GuardId]),
    Or(&'a [GuardId]),
}

impl FormulaRef<'_> {
    fn matches(self, formula: &Formula) -> bool {
        match (self, formula) {
            (FormulaRef::Atom(a), Formula::Atom(b)) => a == b,
            (FormulaRef::GaveUp(a), Formula::GaveUp(b)) => a == b,
            (FormulaRef::Not(a), Formula::Not(b)) => a == *b,
            (FormulaRef::And(a), Formula::And(b)) | (FormulaRef::Or(a), Formula::Or(b)) => a == b.as_slice(),
            _ => false,
        }
    }

    fn to_formula(self) -> Formula {
        match self {
            FormulaRef::Atom(atom) => Formula::Atom(atom.clone()),
            FormulaRef::GaveUp(action) => Formula::GaveUp(action.clone()),
            FormulaRef::Not(inner) => Formula::Not(inner),
            FormulaRef::And(operands) => Formula::And(operands.to_vec()),
            FormulaRef::Or(operands) => Formula::Or(operands.to_vec()),
        }
    }

    fn anchor(self) -> Anchor {
        match self {
            FormulaRef::Atom(atom) => match atom.args.first() {
                Some(entity) => Anchor::Entity(entity.0),
                None => Anchor::BareAtom,
            },
            FormulaRef::GaveUp(_) => Anchor::Hashed,
            FormulaRef::Not(inner) => Anchor::Operand(inner.0),
            FormulaRef::And(operands) | FormulaRef::Or(operands) => {
                operands.iter().map(|g| g.0).max().map_or(Anchor::Hashed, Anchor::Operand)
            }
        }
    }
}

const NONE: u32 = u32::MAX;

impl Default for Guards {
    fn default() -> Self {
        Guards::new()
    }
}

impl Guards {
    pub const TRUE: GuardId = GuardId(0);
    pub const FALSE: GuardId = GuardId(1);

    /// Past this many formulas on one anchor, further formulas of it are hashed.
    const CHAIN_LIMIT: u32 = 32;

    pub fn new() -> Guards {
        Guards::with_capacity(2)
    }

    /// An arena with room for `formulas` formulas.
    pub fn with_capacity(formulas: usize) -> Guards {
        let mut guards = Guards {
            nodes: Vec::with_capacity(formulas),
            by_operand: Vec::with_capacity(formulas),
            by_entity: Vec::new(),
            bare_atoms: NONE,
            next: Vec::with_capacity(formulas),
            interned: HashMap::default(),
            collisions: HashMap::default(),
        };
        guards.intern_hashed(Formula::Const(true));
        guards.intern_hashed(Formula::Const(false));
        guards
    }

    /// The chain head of `anchor` (growing the head tables as needed).
    fn head_slot(&mut self, anchor: Anchor) -> Option<&mut u32> {
        let (table, index) = match anchor {
            Anchor::Operand(id) => (&mut self.by_operand, id as usize),
            Anchor::Entity(entity) => (&mut self.by_entity, entity as usize),
            Anchor::BareAtom => return Some(&mut self.bare_atoms),
            Anchor::Hashed => return None,
        };
        if table.len() <= index {
            table.resize(index + 1, NONE);
        }
        Some(&mut table[index])
    }

    fn intern(&mut self, formula: FormulaRef) -> GuardId {
        let anchor = formula.anchor();
        let head = self.head_slot(anchor).map(|slot| *slot);
        if let Some(head) = head {
            let (mut current, mut length) = (head, 0);
            while current != NONE {
                if formula.matches(&self.nodes[current as usize]) {
                    return GuardId(current);
                }
                current = self.next[current as usize];
                length += 1;
            }
            if length < Guards::CHAIN_LIMIT {
                let id = self.nodes.len() as u32;
                self.nodes.push(formula.to_formula());
                self.next.push(head);
                if let Some(slot) = self.head_slot(anchor) {
                    *slot = id;
                }
                return GuardId(id);
            }
        }
        self.intern_hashed(formula.to_formula())
    }

    fn intern_hashed(&mut self, formula: Formula) -> GuardId {
        use std::hash::BuildHasher;
        let hash = foldhash::fast::FixedState::default().hash_one(&formula);
        let id = GuardId(self.nodes.len() as u32);
        match self.interned.get(&hash) {
            None => {
                self.interned.insert(hash, id);
            }
            Some(&first) => {
                if self.nodes[first.index()] == formula {
                    return first;
                }
                let same_hash = self.collisions.entry(hash).or_default();
                if let Some(&existing) = same_hash.iter().find(|&&other| self.nodes[other.index()] == formula)
                {
                    return existing;
                }
                same_hash.push(id);
            }
        }
        self.nodes.push(formula);
        self.next.push(NONE);
        id
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn formula(&self, id: GuardId) -> &Formula {
        &self.nodes[id.index()]
    }

    pub fn atom(&mut self, atom: &GroundAtom) -> GuardId {
        self.intern(FormulaRef::Atom(atom))
    }

    /// "The skill of `action` gave up" (see [`Formula::GaveUp`]).
    pub fn gave_up(&mut self, action: &GroundAction) -> GuardId {
        self.intern(FormulaRef::GaveUp(action))
    }

    pub fn not(&mut self, id: GuardId) -> GuardId {
        match self.formula(id) {
            Formula::Const(value) => {
                if *value {
                    Guards::FALSE
                } else {
                    Guards::TRUE
                }
            }
            Formula::Not(inner) => *inner,
            _ => self.intern(FormulaRef::Not(id)),
        }
    }

    /// `a ∧ b`, simplified.
    pub fn and(&mut self, a: GuardId, b: GuardId) -> GuardId {
        self.combine(a, b, true)
    }

    /// `a ∨ b`, simplified.
    pub fn or(&mut self, a: GuardId, b: GuardId) -> GuardId {
        self.combine(a, b, false)
    }

    /// Conjunction (`is_and`) or disjunction of two formulas. Small operands are flattened so
    /// readable guards stay flat; a large operand is kept as a shared child so chains of
    /// conjunctions (goal prefixes) stay linear in size.
    fn combine(&mut self, a: GuardId, b: GuardId, is_and: bool) -> GuardId {
        let (absorbing, neutral) =
            if is_and { (Guards::FALSE, Guards::TRUE) } else { (Guards::TRUE, Guards::FALSE) };
        if a == absorbing || b == absorbing {
            return absorbing;
        }
        if a == neutral {
            return b;
        }
        if b == neutral {
            return a;
        }
        if a == b {
            return a;
        }
        const FLATTEN_LIMIT: usize = 8;
        // Operands in order, duplicates dropped, gathered straight into one vector (this runs
        // for every Sequence/Fallback child: an extra scratch vector here is a hot allocation).
        fn flatten<'a>(guards: &'a Guards, side: &'a GuardId, is_and: bool) -> &'a [GuardId] {
            match guards.formula(*side) {
                Formula::And(children) if is_and && children.len() <= FLATTEN_LIMIT => children,
                Formula::Or(children) if !is_and && children.len() <= FLATTEN_LIMIT => children,
                _ => std::slice::from_ref(side),
            }
        }
        let sides = [flatten(self, &a, is_and), flatten(self, &b, is_and)];
        // At most 2 × FLATTEN_LIMIT operands: gathered on the stack, collected only if new.
        let mut buffer = [GuardId(0); 2 * FLATTEN_LIMIT];
        let mut count = 0;
        for flattened in sides {
            for &operand in flattened {
                if !buffer[..count].contains(&operand) {
                    buffer[count] = operand;
                    count += 1;
                }
            }
        }
        let unique = &buffer[..count];
        // A literal next to its negation decides the whole formula.
        for &operand in unique {
            if let Formula::Not(inner) = self.formula(operand) {
                if unique.contains(inner) {
                    return absorbing;
                }
            }
        }
        if unique.len() == 1 {
            return unique[0];
        }
        if is_and {
            self.intern(FormulaRef::And(unique))
        } else {
            self.intern(FormulaRef::Or(unique))
        }
    }

    /// The value of every formula in the arena under one valuation (index = [`GuardId`]).
    /// Linear in the arena; the way to evaluate many guards on one tick.
    pub fn evaluate_all(&self, holds: &mut dyn Valuation) -> Vec<bool> {
        let mut values: Vec<bool> = Vec::with_capacity(self.nodes.len());
        for formula in &self.nodes {
            let value = match formula {
                Formula::Const(value) => *value,
                Formula::Atom(atom) => holds.atom(atom),
                Formula::GaveUp(action) => holds.gave_up(action),
                Formula::Not(inner) => !values[inner.index()],
                Formula::And(children) => children.iter().all(|c| values[c.index()]),
                Formula::Or(children) => children.iter().any(|c| values[c.index()]),
            };
            values.push(value);
        }
        values
    }

    /// The value of one guard, visiting only the formulas it uses (iterative: shared chains can
    /// be thousands deep).
    pub fn holds(&self, id: GuardId, holds: &mut dyn Valuation) -> bool {
        let mut memo: HashMap<GuardId, bool> = HashMap::default();
        let mut stack: Vec<(GuardId, bool)> = vec![(id, false)];
        while let Some((current, children_done)) = stack.pop() {
            if memo.contains_key(&current) {
                continue;
            }
            let formula = self.formula(current);
            let children: &[GuardId] = match formula {
                Formula::Not(inner) => std::slice::from_ref(inner),
                Formula::And(children) | Formula::Or(children) => children,
                Formula::Const(_) | Formula::Atom(_) | Formula::GaveUp(_) => &[],
            };
            if !children_done && children.iter().any(|c| !memo.contains_key(c)) {
                stack.push((current, true));
                stack.extend(children.iter().filter(|c| !memo.contains_key(c)).map(|&c| (c, false)));
                continue;
            }
            let value = match formula {
                Formula::Const(value) => *value,
                Formula::Atom(atom) => holds.atom(atom),
                Formula::GaveUp(action) => holds.gave_up(action),
                Formula::Not(inner) => !memo[inner],
                Formula::And(children) => children.iter().all(|c| memo[c]),
                Formula::Or(children) => children.iter().any(|c| memo[c]),
            };
            memo.insert(current, value);
        }
        memo.get(&id).copied().unwrap_or(false)
    }

    /// Every ground condition a guard reads, in order.
    pub fn atoms(&self, id: GuardId) -> BTreeSet<GroundAtom> {
        let mut out = BTreeSet::new();
        self.visit_leaves(id, |formula| {
            if let Formula::Atom(atom) = formula {
                out.insert(atom.clone());
            }
        });
        out
    }

    /// Every skill whose giving up a guard reads, in order (empty without `retry`).
    pub fn give_ups(&self, id: GuardId) -> BTreeSet<GroundAction> {
        let mut out = BTreeSet::new();
        self.visit_leaves(id, |formula| {
            if let Formula::GaveUp(action) = formula {
                out.insert(action.clone());
            }
        });
        out
    }

    /// Call `visit` once on every leaf formula (constant, atom, give-up) `id` uses.
    fn visit_leaves<'g>(&'g self, id: GuardId, mut visit: impl FnMut(&'g Formula)) {
        let mut seen: BTreeSet<GuardId> = BTreeSet::new();
        let mut stack = vec![id];
        while let Some(current) = stack.pop() {
            if !seen.insert(current) {
                continue;
            }
            match self.formula(current) {
                Formula::Not(inner) => stack.push(*inner),
                Formula::And(children) | Formula::Or(children) => stack.extend(children),
                leaf => visit(leaf),
            }
        }
    }

    /// The guard as text, conjunctions and disjunctions flattened:
    /// `not ObjectAt(cube, delivery) and InHand(cube)` ([`GuardSyntax::Words`]) or
    /// `!ObjectAt(cube, delivery) && InHand(cube)` ([`GuardSyntax::Code`], for SCXML `cond`).
    pub fn display(&self, id: GuardId, model: &Model, syntax: GuardSyntax) -> String {
        let mut out = String::new();
        self.write_formula(id, model, syntax, &mut out);
        out
    }

    /// Operands of a flattened conjunction/disjunction, through shared nested nodes of the same
    /// kind (iterative, since goal-prefix chains can be deep).
    fn flattened(&self, id: GuardId, is_and: bool) -> Vec<GuardId> {
        let mut out = Vec::new();
        let mut stack = vec![id];
        while let Some(current) = stack.pop() {
            match self.formula(current) {
                Formula::And(children) if is_and => stack.extend(children.iter().rev()),
                Formula::Or(children) if !is_and => stack.extend(children.iter().rev()),
                _ => {
                    if !out.contains(&current) {
                        out.push(current)
                    }
                }
            }
        }
        out
    }

    fn write_formula(&self, id: GuardId, model: &Model, syntax: GuardSyntax, out: &mut String) {
        let (not, and, or) = match syntax {
            GuardSyntax::Words => ("not ", " and ", " or "),
            GuardSyntax::Code | GuardSyntax::Ecmascript => ("!", " && ", " || "),
        };
        match self.formula(id) {
            Formula::Const(value) => out.push_str(if *value { "true" } else { "false" }),
            Formula::Atom(atom) if syntax == GuardSyntax::Ecmascript => {
                // A call of the platform's condition with entity names as strings.
                let args: Vec<String> =
                    atom.args.iter().map(|&e| format!("'{}'", model.entity(e).name)).collect();
                out.push_str(&format!("{}({})", model.condition(atom.condition).name, args.join(", ")));
            }
            Formula::Atom(atom) => out.push_str(&model.atom_name(atom)),
            Formula::GaveUp(action) if syntax == GuardSyntax::Ecmascript => {
                // The SCXML datamodel's flag (see the SCXML emitter's `<datamodel>`).
                out.push_str(&format!("gaveUp['{}']", model.action_name(action)));
            }
            Formula::GaveUp(action) => {
                out.push_str(&model.action_name(action));
                out.push_str(if syntax == GuardSyntax::Words { " gave up" } else { ".gave_up" });
            }
            Formula::Not(inner) => {
                out.push_str(not);
                self.write_operand(*inner, model, syntax, out);
            }
            Formula::And(_) | Formula::Or(_) => {
                let is_and = matches!(self.formula(id), Formula::And(_));
                let operands = self.flattened(id, is_and);
                for (i, operand) in operands.iter().enumerate() {
                    if i > 0 {
                        out.push_str(if is_and { and } else { or });
                    }
                    self.write_operand(*operand, model, syntax, out);
                }
            }
        }
    }

    /// An operand inside `not`/`and`/`or`: composite formulas get parentheses.
    fn write_operand(&self, id: GuardId, model: &Model, syntax: GuardSyntax, out: &mut String) {
        match self.formula(id) {
            Formula::And(_) | Formula::Or(_) => {
                out.push('(');
                self.write_formula(id, model, syntax, out);
                out.push(')');
            }
            _ => self.write_formula(id, model, syntax, out),
        }
    }
}

/// Writes guards compactly. A guard whose flattened text would name more than
/// [`GuardPrinter::INLINE_LIMIT`] conditions is written as a reference `g<N>` (`N`: its arena
/// id) to a shared sub-formula, and [`GuardPrinter::definitions`] defines each referenced one
/// once, in terms of its direct operands (themselves inlined or referenced). The guards of a
/// task with many `always` goals repeat the conjunction of every earlier goal: printed in full,
/// n goals give O(n³) text; by reference, one line per transition plus one per shared formula.
/// Guards below the limit print exactly as [`Guards::display`].
pub struct GuardPrinter<'a> {
    guards: &'a Guards,
    model: &'a Model,
    syntax: GuardSyntax,
    /// Conditions named by each formula's flattened text (an upper bound, capped).
    leaves: Vec<u32>,
    referenced: BTreeSet<GuardId>,
}

impl<'a> GuardPrinter<'a> {
    /// Guards naming up to this many conditions print in full.
    pub const INLINE_LIMIT: u32 = 24;

    pub fn new(guards: &'a Guards, model: &'a Model, syntax: GuardSyntax) -> GuardPrinter<'a> {
        let cap = GuardPrinter::INLINE_LIMIT + 1;
        // The arena is in topological order: one pass front to back.
        let mut leaves: Vec<u32> = Vec::with_capacity(guards.len());
        for formula in &guards.nodes {
            let count = match formula {
                Formula::Const(_) | Formula::Atom(_) | Formula::GaveUp(_) => 1,
                Formula::Not(inner) => leaves[inner.index()],
                Formula::And(children) | Formula::Or(children) => {
                    children.iter().fold(0u32, |sum, c| sum.saturating_add(leaves[c.index()])).min(cap)
                }
            };
            leaves.push(count);
        }
        GuardPrinter { guards, model, syntax, leaves, referenced: BTreeSet::new() }
    }

    fn is_inline(&self, id: GuardId) -> bool {
        self.leaves.get(id.index()).is_some_and(|&n| n <= GuardPrinter::INLINE_LIMIT)
    }

    /// `g<N>`: the name of a shared sub-formula.
    pub fn reference(id: GuardId) -> String {
        format!("g{}", id.0)
    }

    /// The guard's text: in full when small, else a reference (remembered for
    /// [`GuardPrinter::definitions`]).
    pub fn write(&mut self, id: GuardId, out: &mut String) {
        if self.is_inline(id) {
            self.guards.write_formula(id, self.model, self.syntax, out);
        } else {
            self.write_reference(id, out);
        }
    }

    /// [`GuardPrinter::write`] into a new string.
    pub fn text(&mut self, id: GuardId) -> String {
        let mut out = String::new();
        self.write(id, &mut out);
        out
    }

    fn write_reference(&mut self, id: GuardId, out: &mut String) {
        self.referenced.insert(id);
        out.push('g');
        out.push_str(&id.0.to_string());
    }

    /// An operand of a definition: in full (parenthesised when composite) or a reference.
    fn write_operand(&mut self, id: GuardId, out: &mut String) {
        if self.is_inline(id) {
            self.guards.write_operand(id, self.model, self.syntax, out);
        } else {
            self.write_reference(id, out);
        }
    }

    /// Every referenced formula (and those its definition refers to), by increasing id, with
    /// its definition: `(g17, "g12 and not P(e3)")`.
    pub fn definitions(&mut self) -> Vec<(GuardId, String)> {
        let (not, and, or) = match self.syntax {
            GuardSyntax::Words => ("not ", " and ", " or "),
            GuardSyntax::Code | GuardSyntax::Ecmascript => ("!", " && ", " || "),
        };
        let mut defined: BTreeSet<GuardId> = BTreeSet::new();
        let mut out: Vec<(GuardId, String)> = Vec::new();
        // Definitions refer only to smaller ids: the largest pending one is never needed again.
        let mut pending = std::mem::take(&mut self.referenced);
        while let Some(id) = pending.pop_last() {
            if !defined.insert(id) {
                continue;
            }
            let mut text = String::new();
            match self.guards.formula(id).clone() {
                Formula::Not(inner) => {
                    text.push_str(not);
                    self.write_operand(inner, &mut text);
                }
                Formula::And(children) | Formula::Or(children) => {
                    let is_and = matches!(self.guards.formula(id), Formula::And(_));
                    // Small operands of the same connective are spliced in, as `display` does.
                    let mut operands: Vec<GuardId> = Vec::new();
                    for child in children {
                        if self.is_inline(child) {
                            for operand in self.guards.flattened(child, is_and) {
                                if !operands.contains(&operand) {
                                    operands.push(operand);
                                }
                            }
                        } else if !operands.contains(&child) {
                            operands.push(child);
                        }
                    }
                    for (i, operand) in operands.into_iter().enumerate() {
                        if i > 0 {
                            text.push_str(if is_and { and } else { or });
                        }
                        self.write_operand(operand, &mut text);
                    }
                }
                Formula::Const(_) | Formula::Atom(_) | Formula::GaveUp(_) => {
                    self.guards.write_formula(id, self.model, self.syntax, &mut text);
                }
            }
            pending.append(&mut self.referenced);
            out.push((id, text));
        }
        out.reverse();
        out
    }
}

/// How [`Guards::display`] spells the connectives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GuardSyntax {
    /// `not A and B or C`: text tables and dot labels.
    Words,
    /// `!A && B || C`: code-like text.
    Code,
    /// `!ObjectAt('cube', 'delivery') && BatteryOk()`: an ECMAScript expression calling the
    /// platform's conditions, for SCXML `cond` attributes.
    Ecmascript,
}

/// What a state is for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StateKind {
    /// Step `index` (0-based) of the nominal plan: runs `action`. A step with
    /// `index >= plan.steps.len()` is a *recovery step*: an action the BT can tick that the
    /// nominal run never reached (e.g. a chattering plan); its Success goes to SELECTOR.
    Step { action: GroundAction, index: usize },
    /// A second or later achiever, run when `primary` (a step or an earlier alternative) fails.
    Alternative { action: GroundAction, primary: StateId },
    /// Runs an achiever of the `always` goal `goal` whenever the goal is false; `priority` 0 is
    /// the highest (the goal written first).
    Connected { action: GroundAction, goal: GroundAtom, priority: usize },
    /// Inspects the world and picks the step to resume (fault-tolerant FSM only).
    Selector,
    /// The task's outcome: every goal holds. Reaching it ends the FSM.
    Success,
    /// The task failed for good: a skill with `retry` gave up and nothing else remains (the BT's
    /// root fails through it). Reaching it ends the FSM with `failure`. Only FSMs of policies
    /// with `retry` have one.
    Failure,
}

impl StateKind {
    pub fn kind_name(&self) -> &'static str {
        match self {
            StateKind::Step { .. } => "Step",
            StateKind::Alternative { .. } => "Alternative",
            StateKind::Connected { .. } => "Connected",
            StateKind::Selector => "Selector",
            StateKind::Success => "Success",
            StateKind::Failure => "Failure",
        }
    }

    /// The skill the state runs (`None` for SELECTOR and SUCCESS).
    pub fn action(&self) -> Option<&GroundAction> {
        match self {
            StateKind::Step { action, .. }
            | StateKind::Alternative { action, .. }
            | StateKind::Connected { action, .. } => Some(action),
            StateKind::Selector | StateKind::Success | StateKind::Failure => None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct State {
    /// Unique within the FSM: `MoveTo(cube)`, `MoveTo(cube)#2` for a second step running the
    /// same action, `SELECTOR`, `SUCCESS`.
    pub name: String,
    pub kind: StateKind,
    /// The BT node the state came from: the Action node it runs; the root for SELECTOR/SUCCESS.
    pub bt_node: NodeId,
    /// Span of that BT node.
    pub span: Span,
}

/// Why a guarded transition is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GuardRole {
    /// SELECTOR → a step: the BT would tick the step's action now.
    Select,
    /// SELECTOR → SUCCESS: every goal holds (the BT's root returns Success).
    Done,
    /// SELECTOR → FAILURE: the BT's root fails because a skill with `retry` gave up.
    GiveUp,
    /// Any state → a connected state: its `always` goal is false. Checked before the state's own
    /// transitions, highest priority first.
    Preempt,
}

/// What fires a transition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Trigger {
    /// The running skill reported this outcome.
    Outcome(Outcome),
    /// The guard holds.
    Guard { guard: GuardId, role: GuardRole },
}

impl Trigger {
    /// The label kind used for metrics graphs and labeled GED: `running`, `success`, `failure`,
    /// `select`, `done`, `preempt`.
    pub fn label_kind(&self) -> &'static str {
        match self {
            Trigger::Outcome(outcome) => outcome.name(),
            Trigger::Guard { role: GuardRole::Select, .. } => "select",
            Trigger::Guard { role: GuardRole::Done, .. } => "done",
            Trigger::Guard { role: GuardRole::GiveUp, .. } => "give_up",
            Trigger::Guard { role: GuardRole::Preempt, .. } => "preempt",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Transition {
    pub source: StateId,
    pub target: StateId,
    pub trigger: Trigger,
    /// The BT node whose semantics produced the transition (the action node for outcome edges,
    /// the target's action node for SELECTOR and preemption guards, the root for → SUCCESS).
    pub bt_node: NodeId,
    pub span: Span,
}

/// Which of the two FSM targets a [`Fsm`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FsmFlavor {
    /// `--target fsm`: SELECTOR, Running self-loops, alternatives, connected states.
    FaultTolerant,
    /// `--target seq-fsm`: the nominal plan, `Success` → next only; anything else ends the run.
    Sequential,
}

/// How the simulation of the nominal plan ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanEnd {
    /// The BT's root returned Success: the plan achieves every goal.
    Success,
    /// The BT's root returned Failure (a plain check nobody achieves is false).
    Failure,
    /// The BT came back to a world state it had already been in: it chatters.
    Repeats,
    /// The step bound ran out first.
    Bounded,
}

/// The actions in the order the BT runs them under the nominal assumptions of SPEC §3.2.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NominalPlan {
    /// The BT Action node of each step (the same node may appear several times).
    pub steps: Vec<NodeId>,
    pub end: PlanEnd,
}

/// An FSM target. Transitions are stored grouped by source, in the order the source checks
/// them: preemptions into connected states (highest priority first), then the state's own.
#[derive(Clone, Debug)]
pub struct Fsm {
    pub task: String,
    pub flavor: FsmFlavor,
    pub states: Vec<State>,
    pub transitions: Vec<Transition>,
    pub guards: Guards,
    /// Where execution starts: SELECTOR for the fault-tolerant FSM (it picks the step the world
    /// calls for), the first step for the sequential FSM (SUCCESS if the plan is empty).
    pub initial: StateId,
    pub plan: NominalPlan,
    /// For each ground action whose skill has `retry`: when the BT would still reach one of its
    /// nodes (its reach formula). A skill that gave up stays given up while this holds at the
    /// SELECTOR, as the BT keeps failing its node while the tick reaches it; empty without
    /// `retry`.
    pub give_up_scopes: Vec<(GroundAction, GuardId)>,
}

/// The labels of one edge of the metrics graph: every transition between one (source, target)
/// pair, as label kinds (see [`Trigger::label_kind`]).
#[derive(Clone, Debug, PartialEq, Eq, Default, Serialize)]
pub struct EdgeLabels {
    pub labels: BTreeSet<&'static str>,
}

impl EdgeLabels {
    /// `failure,success`: the label of the edge in labeled GED and emitters.
    pub fn joined(&self) -> String {
        let mut joined = String::new();
        for (i, label) in self.labels.iter().enumerate() {
            if i > 0 {
                joined.push(',');
            }
            joined.push_str(label);
        }
        joined
    }
}

/// [`Fsm::outgoing_table`]: transition indices grouped by source state.
#[derive(Clone, Debug)]
pub struct OutgoingTable {
    order: Vec<u32>,
    starts: Vec<u32>,
}

impl OutgoingTable {
    /// The transitions out of `source`, in the order it checks them.
    pub fn of<'a>(&'a self, fsm: &'a Fsm, source: StateId) -> impl Iterator<Item = &'a Transition> + 'a {
        let start = self.starts.get(source.index()).copied().unwrap_or(0) as usize;
        let end = self.starts.get(source.index() + 1).copied().unwrap_or(0) as usize;
        self.order.get(start..end).unwrap_or(&[]).iter().map(move |&i| &fsm.transitions[i as usize])
    }
}

impl Fsm {
    pub fn state(&self, id: StateId) -> &State {
        &self.states[id.index()]
    }

    pub fn state_ids(&self) -> impl Iterator<Item = StateId> {
        (0..self.states.len() as u32).map(StateId)
    }

    /// The SELECTOR state (fault-tolerant FSM only).
    pub fn maybe_selector(&self) -> Option<StateId> {
        self.states.iter().position(|s| s.kind == StateKind::Selector).map(|i| StateId(i as u32))
    }

    /// The SUCCESS state (every FSM has one).
    pub fn maybe_success(&self) -> Option<StateId> {
        self.states.iter().position(|s| s.kind == StateKind::Success).map(|i| StateId(i as u32))
    }

    pub fn maybe_state_named(&self, name: &str) -> Option<StateId> {
        self.states.iter().position(|s| s.name == name).map(|i| StateId(i as u32))
    }

    /// Transitions out of `source`, in the order it checks them. A scan of every transition:
    /// to visit every state's, build [`Fsm::outgoing_table`] once (a 1,000-`always`-goal FSM has
    /// half a million transitions).
    pub fn outgoing(&self, source: StateId) -> impl Iterator<Item = &Transition> {
        self.transitions.iter().filter(move |t| t.source == source)
    }

    /// The transitions of every state, grouped by source in check order (a stable counting
    /// sort, so it holds whatever order [`Fsm::transitions`] is in).
    pub fn outgoing_table(&self) -> OutgoingTable {
        let mut starts = vec![0u32; self.states.len() + 1];
        for transition in &self.transitions {
            if let Some(count) = starts.get_mut(transition.source.index() + 1) {
                *count += 1;
            }
        }
        for i in 1..starts.len() {
            starts[i] += starts[i - 1];
        }
        let mut next = starts.clone();
        let mut order = vec![0u32; starts.last().copied().unwrap_or(0) as usize];
        for (index, transition) in self.transitions.iter().enumerate() {
            if let Some(slot) = next.get_mut(transition.source.index()) {
                order[*slot as usize] = index as u32;
                *slot += 1;
            }
        }
        OutgoingTable { order, starts }
    }

    /// The first preemption out of `source` whose guard holds: the runtime checks this before
    /// ticking the current state, and cancels its skill when one fires.
    pub fn maybe_preemption(&self, source: StateId, holds: &mut dyn Valuation) -> Option<&Transition> {
        self.outgoing(source).find(|t| match t.trigger {
            Trigger::Guard { guard, role: GuardRole::Preempt } => self.guards.holds(guard, holds),
            _ => false,
        })
    }

    /// Where `source` goes when its skill reports `outcome` (`None`: no transition, the run ends
    /// with that outcome — the sequential FSM on Failure).
    pub fn maybe_next_on_outcome(&self, source: StateId, outcome: Outcome) -> Option<StateId> {
        self.outgoing(source).find(|t| t.trigger == Trigger::Outcome(outcome)).map(|t| t.target)
    }

    /// The graph the paper's metrics count: one vertex per state, one edge per distinct
    /// (source, target) pair carrying the set of its labels. Vertices are in state order,
    /// edges in first-transition order, so the result is deterministic.
    pub fn graph(&self) -> DiGraph<StateId, EdgeLabels> {
        let mut graph: DiGraph<StateId, EdgeLabels> =
            DiGraph::with_capacity(self.states.len(), self.transitions.len());
        let vertices: Vec<NodeIndex> = self.state_ids().map(|id| graph.add_node(id)).collect();
        let mut edge_of_pair: HashMap<(StateId, StateId), petgraph::graph::EdgeIndex> = HashMap::default();
        for transition in &self.transitions {
            let key = (transition.source, transition.target);
            let edge = *edge_of_pair.entry(key).or_insert_with(|| {
                graph.add_edge(
                    vertices[transition.source.index()],
                    vertices[transition.target.index()],
                    EdgeLabels::default(),
                )
            });
            graph[edge].labels.insert(transition.trigger.label_kind());
        }
        graph
    }

    /// `Step MoveTo(cube)`, `Selector`, `Success`: the node label of labeled GED (the kind and
    /// the action, with no ids, so two files' FSMs compare by name).
    pub fn state_label(&self, model: &Model, id: StateId) -> String {
        let state = self.state(id);
        match state.kind.action() {
            Some(action) => {
                let mut label = state.kind.kind_name().to_string();
                label.push(' ');
                label.push_str(&model.action_name(action));
                label
            }
            None => state.kind.kind_name().to_string(),
        }
    }
}
