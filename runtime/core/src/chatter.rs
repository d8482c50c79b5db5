//! The runtime chattering detector: two actions that keep undoing each other's work.
//!
//! The compiler rejects pre-condition orders that chatter (SPEC §2), but with
//! `--allow chattering`, or a hand-written policy, the robot can still loop: `MoveTo(delivery)`
//! achieves `RobotAt(delivery)` for `Place`, `MoveTo(cube)` undoes it before `Place` ran,
//! `MoveTo(delivery)` runs again, and so on. Chattering means the policy undoes itself, so a
//! restart caused by the world — a cube slipping from the gripper, a battery drop, a blocked
//! path, a memoryless Fallback retrying its first achiever — is never counted, however often it
//! happens (the tick limit bounds those runs).
//!
//! # The rule
//!
//! The detector keeps *links*: ground atom p is linked to the action A that achieved it, from
//! the moment A ends — on success for every `post` atom of A the policy checks, on a cancel or a
//! failure for those that hold then (A was achieving them) — until the policy has used p: an
//! action with p among its `pre` atoms succeeds (goals and `always` atoms are never used up).
//!
//! - **Undone by B.** When action B starts, each linked atom p that holds and that B's
//!   *declared* effects falsify (`del`, `_` patterns included, or `post` of an `exclusive`
//!   condition with other arguments: the rule of `policyc_ir::effects`, shared with the
//!   compiler's chattering-order check) is watched; if p no longer holds when B ends (succeeds,
//!   fails or is cancelled), B undid A's work, and the link is marked broken by B.
//! - **Undone by the world.** A linked atom that is false when the next action starts was made
//!   false by something else (a disturbance): its link is dropped, nobody is blamed, and the
//!   atom is *lost*. What held before the first action started is linked to the world, so
//!   losing it (the battery drops) counts the same way. While an atom is lost — until it holds
//!   again or an action that posts it ends — the policy is recovering: the links its actions
//!   break are dropped without blame (after the cube slipped at the delivery station, driving
//!   back to the cube undoes `RobotAt(delivery)`; that is the recovery, not the policy undoing
//!   itself).
//! - **Preemption.** When A starts again while one of its `post` atoms is false and its link was
//!   broken by B, that restart is one preemption of the unordered pair {A, B}.
//!
//! So `MoveTo(cube)` restarting after the cube slipped from the gripper is not blamed on
//! `MoveTo(delivery)`, although `MoveTo(delivery)` declares that it leaves the cube: `Pick` had
//! used `RobotAt(cube)` before `MoveTo(delivery)` ran, and `InHand(cube)`, whose loss is the
//! real cause, was made false by the world. The same hooks serve every executor (BT, FSM,
//! seq-FSM, HFSM): they are called by the engine's single skill slot, so an FSM guard's
//! preemption and a BT's halting are seen the same way.
//!
//! More than `max_preemptions` preemptions of one pair within `window_ticks` ends the run,
//! naming both actions and the last atom one undid of the other's. Everything is sized at bind
//! time (the log is a fixed-size ring, the watch list holds at most one entry per atom), and the
//! hooks run only when a skill starts or ends, so the detector never allocates and costs nothing
//! on a tick that only polls.

use std::fmt;

use policyc_ir::effects;
use policyc_ir::model::{AtomPattern, ConditionId, EntityId, GroundAction, GroundAtom, Model};
use serde::Serialize;

/// When the detector fires: more than `max_preemptions` of one pair within `window_ticks`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ChatterLimit {
    /// The run stops when one pair preempts each other more often than this within the window.
    pub max_preemptions: u32,
    pub window_ticks: u64,
}

impl Default for ChatterLimit {
    fn default() -> Self {
        ChatterLimit { max_preemptions: 3, window_ticks: 1_000 }
    }
}

impl fmt::Display for ChatterLimit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.max_preemptions, self.window_ticks)
    }
}

/// The largest `N` of `--chatter N/WINDOW`: the log keeps `2 (N + 1)` entries.
pub const MAX_CHATTER_PREEMPTIONS: u32 = 10_000;

/// Parse `--chatter`: `N/WINDOW` (more than N preemptions of one pair within WINDOW ticks stop
/// the run) or `off` (`None`: the detector is disabled).
pub fn parse_chatter_limit(text: &str) -> Result<Option<ChatterLimit>, String> {
    let text = text.trim();
    if text.eq_ignore_ascii_case("off") {
        return Ok(None);
    }
    let usage = || {
        format!(
            "`{text}` is not a chattering limit: write N/WINDOW (more than N preemptions of one pair \
             within WINDOW ticks stop the run, e.g. 3/1000, N at most {MAX_CHATTER_PREEMPTIONS}, \
             WINDOW at least 1) or `off`"
        )
    };
    let (count, window) = text.split_once('/').ok_or_else(usage)?;
    let max_preemptions: u32 = count.trim().parse().map_err(|_| usage())?;
    let window_ticks: u64 = window.trim().parse().map_err(|_| usage())?;
    if max_preemptions > MAX_CHATTER_PREEMPTIONS || window_ticks == 0 {
        return Err(usage());
    }
    Ok(Some(ChatterLimit { max_preemptions, window_ticks }))
}

/// The detector fired: the pair (smaller action index first) and the preemption that crossed
/// the limit — `undoer` made `atom` false, which `achiever` had achieved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Chatter {
    pub pair: (u32, u32),
    pub achiever: u32,
    pub undoer: u32,
    pub atom: u32,
}

/// One preemption: tick and the unordered pair (smaller index first).
#[derive(Clone, Copy, Debug, Default)]
struct Preemption {
    tick: u64,
    pair: (u32, u32),
}

/// Ring capacity: enough to see `max_preemptions + 1` events of one pair among a few others.
const MIN_LOG: usize = 64;
const NONE: u32 = u32::MAX;
/// The achiever of what held before any action ran.
const WORLD: u32 = u32::MAX - 1;

/// Ranges into one flat array, one per action (`start[a]..start[a + 1]`).
#[derive(Debug, Default)]
struct Lists {
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Lists {
    fn push(&mut self, items: impl IntoIterator<Item = u32>) {
        if self.start.is_empty() {
            self.start.push(0);
        }
        self.items.extend(items);
        self.start.push(self.items.len() as u32);
    }

    fn of(&self, index: u32) -> &[u32] {
        let index = index as usize;
        match (self.start.get(index), self.start.get(index + 1)) {
            (Some(&start), Some(&end)) => &self.items[start as usize..end as usize],
            _ => &[],
        }
    }
}

/// What the detector knows of the policy, fixed at bind time.
#[derive(Debug, Default)]
struct Tables {
    /// Per model skill: its `post` and `del` patterns.
    skill_post: Vec<Vec<AtomPattern>>,
    skill_del: Vec<Vec<AtomPattern>>,
    /// Per model condition.
    exclusive: Vec<bool>,
    /// Per action: model skill and arguments (`action_args.of(a)` as entity ids).
    action_skill: Vec<u32>,
    action_args: Lists,
    /// Per action: the policy's atoms among its `post` and its `pre` atoms.
    posts: Lists,
    pres: Lists,
    /// Per atom: condition and arguments.
    atom_condition: Vec<ConditionId>,
    atom_args: Lists,
}

impl Tables {
    fn new(model: &Model, actions: &[GroundAction], atoms: &[GroundAtom]) -> Tables {
        let mut tables = Tables {
            skill_post: model.skills.iter().map(|skill| skill.post.clone()).collect(),
            skill_del: model.skills.iter().map(|skill| skill.del.clone()).collect(),
            exclusive: model.conditions.iter().map(|condition| condition.exclusive).collect(),
            ..Tables::default()
        };
        // The policy's atoms by value, to find an action's `pre` and `post` atoms among them.
        let index: std::collections::BTreeMap<&GroundAtom, u32> =
            atoms.iter().enumerate().map(|(i, atom)| (atom, i as u32)).collect();
        let lookup = |patterns: &[AtomPattern], args: &[EntityId]| -> Vec<u32> {
            let mut found: Vec<u32> = patterns
                .iter()
                .filter_map(|pattern| model.maybe_instantiate(pattern, args))
                .filter_map(|atom| index.get(&atom).copied())
                .collect();
            found.dedup();
            found
        };
        for action in actions {
            let skill = model.skill(action.skill);
            tables.action_skill.push(action.skill.0);
            tables.action_args.push(action.args.iter().map(|entity| entity.0));
            tables.posts.push(lookup(&skill.post, &action.args));
            tables.pres.push(lookup(&skill.pre, &action.args));
        }
        for atom in atoms {
            tables.atom_condition.push(atom.condition);
            tables.atom_args.push(atom.args.iter().map(|entity| entity.0));
        }
        tables
    }

    /// Do the declared effects of `action` make `atom` false?
    fn falsifies(&self, action: u32, atom: u32, args: &mut Vec<EntityId>) -> bool {
        let Some(&skill) = self.action_skill.get(action as usize) else { return false };
        let Some(&condition) = self.atom_condition.get(atom as usize) else { return false };
        let skill = skill as usize;
        let (Some(post), Some(del)) = (self.skill_post.get(skill), self.skill_del.get(skill)) else {
            return false;
        };
        // Entity ids are stored as raw u32 to share `Lists`; `args` is scratch space sized at
        // bind time, so this copies and never allocates.
        args.clear();
        args.extend(self.atom_args.of(atom).iter().map(|&e| EntityId(e)));
        let split = args.len();
        args.extend(self.action_args.of(action).iter().map(|&e| EntityId(e)));
        let (atom_args, action_args) = args.split_at(split);
        let exclusive = self.exclusive.get(condition.index()).copied().unwrap_or(false);
        effects::falsifies(post, del, exclusive, action_args, condition, atom_args)
    }
}

#[derive(Debug)]
pub(crate) struct ChatterDetector {
    limit: Option<ChatterLimit>,
    tables: Tables,
    /// Bumped whenever a link is made, so a watch can tell its link was replaced.
    serial: u64,
    /// Per atom: the action that achieved it (`NONE`: no link) and the link's serial.
    achiever: Vec<u32>,
    link_serial: Vec<u64>,
    /// The atoms with a link, and each atom's position in it (`NONE`: not in it).
    linked: Vec<u32>,
    linked_at: Vec<u32>,
    /// Per atom whose link was broken by declared effects: who broke it and whose it was.
    broken_by: Vec<u32>,
    broken_achiever: Vec<u32>,
    /// The running action's watch list: linked atoms it may undo, with the link's serial.
    watch: Vec<(u32, u64)>,
    /// Atoms the world made false (a linked atom found false) and nobody has redone yet: while
    /// there is one, the policy is recovering, and what it undoes is not blamed.
    lost: Vec<u32>,
    is_lost: Vec<bool>,
    /// Whether the atoms that held at the first start have been linked to the world.
    started: bool,
    scratch: Vec<EntityId>,
    log: Vec<Preemption>,
    log_next: usize,
    log_len: usize,
}

impl ChatterDetector {
    /// A detector for the policy's `actions` and `atoms` (the engine's dense indices), or a
    /// disabled one (`limit` is `None`) that keeps no tables.
    pub(crate) fn new(
        limit: Option<ChatterLimit>,
        model: &Model,
        actions: &[GroundAction],
        atoms: &[GroundAtom],
    ) -> Self {
        let Some(limit) = limit else {
            return ChatterDetector::disabled();
        };
        let tables = Tables::new(model, actions, atoms);
        let widest = atoms.iter().map(|a| a.args.len()).max().unwrap_or(0)
            + actions.iter().map(|a| a.args.len()).max().unwrap_or(0);
        let capacity = MIN_LOG.max(2 * (limit.max_preemptions as usize + 1));
        let atom_count = atoms.len();
        ChatterDetector {
            limit: Some(limit),
            tables,
            serial: 0,
            achiever: vec![NONE; atom_count],
            link_serial: vec![0; atom_count],
            linked: Vec::with_capacity(atom_count),
            linked_at: vec![NONE; atom_count],
            broken_by: vec![NONE; atom_count],
            broken_achiever: vec![NONE; atom_count],
            watch: Vec::with_capacity(atom_count),
            lost: Vec::with_capacity(atom_count),
            is_lost: vec![false; atom_count],
            started: false,
            scratch: Vec::with_capacity(widest),
            log: vec![Preemption::default(); capacity],
            log_next: 0,
            log_len: 0,
        }
    }

    fn disabled() -> Self {
        ChatterDetector {
            limit: None,
            tables: Tables::default(),
            serial: 0,
            achiever: Vec::new(),
            link_serial: Vec::new(),
            linked: Vec::new(),
            linked_at: Vec::new(),
            broken_by: Vec::new(),
            broken_achiever: Vec::new(),
            watch: Vec::new(),
            lost: Vec::new(),
            is_lost: Vec::new(),
            started: false,
            scratch: Vec::new(),
            log: Vec::new(),
            log_next: 0,
            log_len: 0,
        }
    }

    pub(crate) fn limit(&self) -> Option<ChatterLimit> {
        self.limit
    }

    fn link(&mut self, atom: u32, achiever: u32) {
        let index = atom as usize;
        self.serial += 1;
        self.achiever[index] = achiever;
        self.link_serial[index] = self.serial;
        self.broken_by[index] = NONE;
        if self.is_lost[index] {
            self.found(atom);
        }
        if self.linked_at[index] == NONE {
            self.linked_at[index] = self.linked.len() as u32;
            self.linked.push(atom);
        }
    }

    /// `atom`, lost to the world, holds again or has been redone.
    fn found(&mut self, atom: u32) {
        self.is_lost[atom as usize] = false;
        self.lost.retain(|&lost| lost != atom);
    }

    fn unlink(&mut self, atom: u32) {
        let index = atom as usize;
        self.achiever[index] = NONE;
        let position = self.linked_at[index];
        if position == NONE {
            return;
        }
        self.linked_at[index] = NONE;
        self.linked.swap_remove(position as usize);
        if let Some(&moved) = self.linked.get(position as usize) {
            self.linked_at[moved as usize] = position;
        }
    }

    /// `action` starts at `tick`; `holds` answers the policy's atoms in the world now. Returns
    /// the chattering pair if this start is a preemption that crosses the limit.
    pub(crate) fn on_start(
        &mut self,
        action: u32,
        tick: u64,
        holds: &dyn Fn(u32) -> bool,
    ) -> Option<Chatter> {
        let limit = self.limit?;
        if !self.started {
            // What holds before anything ran is the world's work, linked to it: losing it (the
            // battery drops) starts a recovery like losing an action's work does.
            self.started = true;
            for atom in 0..self.achiever.len() as u32 {
                if holds(atom) {
                    self.link(atom, WORLD);
                }
            }
        }
        let mut position = 0;
        while position < self.lost.len() {
            let atom = self.lost[position];
            if holds(atom) {
                self.found(atom);
            } else {
                position += 1;
            }
        }
        // Is this a restart to redo work that another action's declared effects undid?
        let mut preemption = None;
        for index in 0..self.tables.posts.of(action).len() {
            let atom = self.tables.posts.of(action)[index];
            let undoer = self.broken_by[atom as usize];
            if undoer == NONE || undoer == action || self.broken_achiever[atom as usize] != action {
                continue;
            }
            self.broken_by[atom as usize] = NONE;
            if preemption.is_none() && !holds(atom) {
                preemption = Some(Chatter {
                    pair: if action < undoer { (action, undoer) } else { (undoer, action) },
                    achiever: action,
                    undoer,
                    atom,
                });
            }
        }
        // Links whose atom is already false were undone by the world; the rest that this action
        // declares to falsify are watched until it ends.
        self.watch.clear();
        let mut position = 0;
        while position < self.linked.len() {
            let atom = self.linked[position];
            if !holds(atom) {
                self.unlink(atom);
                if !self.is_lost[atom as usize] {
                    self.is_lost[atom as usize] = true;
                    self.lost.push(atom);
                }
                continue;
            }
            position += 1;
            if self.achiever[atom as usize] != action
                && self.tables.falsifies(action, atom, &mut self.scratch)
            {
                self.watch.push((atom, self.link_serial[atom as usize]));
            }
        }
        let chatter = preemption?;
        self.record(chatter.pair, tick, limit).then_some(chatter)
    }

    /// `action` ended (`succeeded`, or failed or was cancelled); `holds` as in [`Self::on_start`].
    pub(crate) fn on_end(&mut self, action: u32, succeeded: bool, holds: &dyn Fn(u32) -> bool) {
        if self.limit.is_none() {
            return;
        }
        if succeeded {
            // Its pre-conditions have been used: undoing them now is progress, not chattering.
            for index in 0..self.tables.pres.of(action).len() {
                let atom = self.tables.pres.of(action)[index];
                self.unlink(atom);
                self.broken_by[atom as usize] = NONE;
            }
        }
        for index in 0..self.watch.len() {
            let (atom, serial) = self.watch[index];
            let still_linked =
                self.achiever[atom as usize] != NONE && self.link_serial[atom as usize] == serial;
            if still_linked && !holds(atom) {
                // During a recovery from what the world undid, undoing is part of redoing it.
                if self.lost.is_empty() {
                    self.broken_by[atom as usize] = action;
                    self.broken_achiever[atom as usize] = self.achiever[atom as usize];
                }
                self.unlink(atom);
            }
        }
        self.watch.clear();
        for index in 0..self.tables.posts.of(action).len() {
            let atom = self.tables.posts.of(action)[index];
            if succeeded || holds(atom) {
                self.link(atom, action);
            }
        }
    }

    /// Log one preemption of `pair`; whether the pair now crosses the limit.
    fn record(&mut self, pair: (u32, u32), tick: u64, limit: ChatterLimit) -> bool {
        let capacity = self.log.len();
        if capacity == 0 {
            return false;
        }
        self.log[self.log_next] = Preemption { tick, pair };
        self.log_next = (self.log_next + 1) % capacity;
        self.log_len = (self.log_len + 1).min(capacity);
        let since = tick.saturating_sub(limit.window_ticks);
        let recent = self.log[..self.log_len].iter().filter(|p| p.pair == pair && p.tick >= since).count();
        recent > limit.max_preemptions as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use policyc_ir::model::{
        ConditionDef, EntityDef, ParamDef, PatternArg, SkillDef, SkillId, TypeDef, TypeId,
    };
    use policyc_syntax::Span;
    use std::cell::RefCell;

    fn param(name: &str) -> ParamDef {
        ParamDef { name: name.into(), ty: TypeId(0), span: Span::default() }
    }

    fn pattern(condition: u32, args: Vec<PatternArg>) -> AtomPattern {
        AtomPattern { condition: ConditionId(condition), args, span: Span::default() }
    }

    /// The stdlib's fetch domain, reduced: RobotAt (exclusive), InHand, ObjectAt; MoveTo, Pick,
    /// Place.
    fn domain() -> Model {
        let condition = |name: &str, arity: usize, exclusive: bool| ConditionDef {
            name: name.into(),
            params: (0..arity).map(|i| param(&format!("p{i}"))).collect(),
            exclusive,
            span: Span::default(),
        };
        let skill =
            |name: &str, params: usize, pre: Vec<AtomPattern>, post: Vec<AtomPattern>, del| SkillDef {
                name: name.into(),
                params: (0..params).map(|i| param(&format!("p{i}"))).collect(),
                pre,
                post,
                del,
                cost: 1.0,
                decorators: Default::default(),
                span: Span::default(),
                decl_span: Span::default(),
            };
        let p = PatternArg::Param;
        Model {
            types: vec![TypeDef { name: "Location".into(), supertype: None, span: Span::default() }],
            entities: ["cube", "delivery"]
                .iter()
                .map(|n| EntityDef { name: n.to_string(), ty: TypeId(0), span: Span::default() })
                .collect(),
            conditions: vec![
                condition("RobotAt", 1, true),
                condition("InHand", 1, false),
                condition("ObjectAt", 2, false),
            ],
            skills: vec![
                skill("MoveTo", 1, vec![], vec![pattern(0, vec![p(0)])], vec![]),
                skill(
                    "Pick",
                    1,
                    vec![pattern(0, vec![p(0)])],
                    vec![pattern(1, vec![p(0)])],
                    vec![pattern(2, vec![p(0), PatternArg::Wildcard])],
                ),
                skill(
                    "Place",
                    2,
                    vec![pattern(1, vec![p(0)]), pattern(0, vec![p(1)])],
                    vec![pattern(2, vec![p(0), p(1)])],
                    vec![pattern(1, vec![p(0)])],
                ),
            ],
            tasks: Vec::new(),
        }
    }

    const CUBE: EntityId = EntityId(0);
    const DELIVERY: EntityId = EntityId(1);
    // Actions.
    const MOVE_DELIVERY: u32 = 0;
    const MOVE_CUBE: u32 = 1;
    const PICK: u32 = 2;
    const PLACE: u32 = 3;
    // Atoms.
    const AT_DELIVERY: u32 = 0;
    const AT_CUBE: u32 = 1;
    const IN_HAND: u32 = 2;
    const GOAL: u32 = 3;

    /// A tiny world of the four atoms, with each skill's declared effects applied on success.
    struct Harness {
        detector: ChatterDetector,
        facts: RefCell<[bool; 4]>,
        tick: u64,
    }

    impl Harness {
        fn new(limit: ChatterLimit) -> Harness {
            let model = domain();
            let action = |skill: u32, args: Vec<EntityId>| GroundAction { skill: SkillId(skill), args };
            let actions = [
                action(0, vec![DELIVERY]),
                action(0, vec![CUBE]),
                action(1, vec![CUBE]),
                action(2, vec![CUBE, DELIVERY]),
            ];
            let atom =
                |condition: u32, args: Vec<EntityId>| GroundAtom { condition: ConditionId(condition), args };
            let atoms = [
                atom(0, vec![DELIVERY]),
                atom(0, vec![CUBE]),
                atom(1, vec![CUBE]),
                atom(2, vec![CUBE, DELIVERY]),
            ];
            Harness {
                detector: ChatterDetector::new(Some(limit), &model, &actions, &atoms),
                facts: RefCell::new([false; 4]),
                tick: 0,
            }
        }

        fn start(&mut self, action: u32) -> Option<Chatter> {
            self.tick += 1;
            let facts = &self.facts;
            self.detector.on_start(action, self.tick, &|atom| facts.borrow()[atom as usize])
        }

        fn end(&mut self, action: u32, succeeded: bool) {
            if succeeded {
                let (made_true, made_false) = match action {
                    MOVE_DELIVERY => (AT_DELIVERY, Some(AT_CUBE)),
                    MOVE_CUBE => (AT_CUBE, Some(AT_DELIVERY)),
                    PICK => (IN_HAND, None),
                    _ => (GOAL, Some(IN_HAND)),
                };
                let mut facts = self.facts.borrow_mut();
                facts[made_true as usize] = true;
                if let Some(atom) = made_false {
                    facts[atom as usize] = false;
                }
            }
            let facts = &self.facts;
            self.detector.on_end(action, succeeded, &|atom| facts.borrow()[atom as usize]);
        }

        /// Start and succeed.
        fn run(&mut self, action: u32) -> Option<Chatter> {
            let fired = self.start(action);
            self.end(action, true);
            fired
        }

        fn disturb(&mut self, atom: u32) {
            self.facts.borrow_mut()[atom as usize] = false;
        }
    }

    #[test]
    fn two_moves_undoing_each_other_are_reported_after_the_limit() {
        let mut h = Harness::new(ChatterLimit { max_preemptions: 2, window_ticks: 100 });
        // The chattering order: RobotAt(delivery) first, then the cube, which undoes it before
        // Place could use it; Pick is cancelled each time the robot drives back.
        assert_eq!(h.run(MOVE_DELIVERY), None);
        assert_eq!(h.run(MOVE_CUBE), None);
        assert_eq!(h.start(PICK), None);
        h.end(PICK, false);
        // 1st preemption: MoveTo(delivery) redoes what MoveTo(cube) undid.
        assert_eq!(h.run(MOVE_DELIVERY), None);
        // 2nd: MoveTo(cube) redoes what MoveTo(delivery) undid (Pick never used it).
        assert_eq!(h.run(MOVE_CUBE), None);
        assert_eq!(h.start(PICK), None);
        h.end(PICK, false);
        // 3rd crosses the limit of 2.
        let fired = h.run(MOVE_DELIVERY).expect("fires");
        assert_eq!(fired.pair, (MOVE_DELIVERY, MOVE_CUBE));
        assert_eq!((fired.achiever, fired.undoer, fired.atom), (MOVE_DELIVERY, MOVE_CUBE, AT_DELIVERY));
    }

    #[test]
    fn a_disturbance_that_undoes_work_again_and_again_is_not_chattering() {
        let mut h = Harness::new(ChatterLimit { max_preemptions: 0, window_ticks: 1_000 });
        // The cube slips from the gripper during every transport: MoveTo(delivery) is cancelled
        // and the cube fetched again. MoveTo(delivery) declares that it leaves the cube, but
        // Pick had used RobotAt(cube), and the world took InHand(cube).
        assert_eq!(h.run(MOVE_CUBE), None);
        assert_eq!(h.run(PICK), None);
        for _ in 0..20 {
            assert_eq!(h.start(MOVE_DELIVERY), None);
            h.disturb(IN_HAND);
            h.end(MOVE_DELIVERY, false);
            // In the lab the robot has left the cube by now.
            h.disturb(AT_CUBE);
            assert_eq!(h.run(MOVE_CUBE), None);
            assert_eq!(h.run(PICK), None);
        }
        assert_eq!(h.run(MOVE_DELIVERY), None);
        assert_eq!(h.run(PLACE), None);
    }

    #[test]
    fn undoing_work_to_redo_what_the_world_took_is_a_recovery() {
        let mut h = Harness::new(ChatterLimit { max_preemptions: 0, window_ticks: 1_000 });
        // The FSM's recovery: the cube slipped during the transport, the move finished, Place
        // fails, and driving back to the cube undoes RobotAt(delivery), which Place never used.
        for _ in 0..5 {
            assert_eq!(h.run(MOVE_CUBE), None);
            assert_eq!(h.run(PICK), None);
            assert_eq!(h.start(MOVE_DELIVERY), None);
            h.disturb(IN_HAND);
            h.end(MOVE_DELIVERY, true);
            assert_eq!(h.start(PLACE), None);
            h.end(PLACE, false);
        }
        // Once the cube is in hand again the recovery is over: the same undoing is chattering.
        assert_eq!(h.run(MOVE_CUBE), None);
        assert_eq!(h.run(PICK), None);
        assert_eq!(h.run(MOVE_DELIVERY), None);
        assert_eq!(h.run(MOVE_CUBE), None);
        assert!(h.run(MOVE_DELIVERY).is_some());
    }

    #[test]
    fn the_world_undoing_a_linked_atom_during_an_undoers_run_is_not_blamed_on_it() {
        let mut h = Harness::new(ChatterLimit { max_preemptions: 0, window_ticks: 1_000 });
        assert_eq!(h.run(MOVE_DELIVERY), None);
        // RobotAt(delivery) is lost before MoveTo(cube) starts: the world did it.
        h.disturb(AT_DELIVERY);
        assert_eq!(h.run(MOVE_CUBE), None);
        assert_eq!(h.run(MOVE_DELIVERY), None);
    }

    #[test]
    fn work_the_policy_has_used_may_be_undone() {
        let mut h = Harness::new(ChatterLimit { max_preemptions: 0, window_ticks: 1_000 });
        // The nominal fetch, twice over (the cube moved back after the task was done): every
        // RobotAt the robot leaves had been used by Pick or Place.
        for _ in 0..3 {
            assert_eq!(h.run(MOVE_CUBE), None);
            assert_eq!(h.run(PICK), None);
            assert_eq!(h.run(MOVE_DELIVERY), None);
            assert_eq!(h.run(PLACE), None);
            h.disturb(GOAL);
        }
    }

    #[test]
    fn retries_after_failure_are_not_chattering() {
        let mut h = Harness::new(ChatterLimit { max_preemptions: 0, window_ticks: 100 });
        for _ in 0..50 {
            assert_eq!(h.start(MOVE_CUBE), None);
            h.end(MOVE_CUBE, false);
        }
    }

    #[test]
    fn preemptions_outside_the_window_are_forgotten() {
        // Each round after the first has two preemptions (each move redoes what the other
        // undid), and rounds are 100 ticks apart: never three within 10 ticks.
        let mut h = Harness::new(ChatterLimit { max_preemptions: 2, window_ticks: 10 });
        for _ in 0..10 {
            assert_eq!(h.run(MOVE_DELIVERY), None);
            assert_eq!(h.run(MOVE_CUBE), None);
            h.tick += 100;
        }
        // Without the pause, the third preemption within the window crosses the limit.
        assert_eq!(h.run(MOVE_DELIVERY), None);
        assert_eq!(h.run(MOVE_CUBE), None);
        assert!(h.run(MOVE_DELIVERY).is_some());
    }

    #[test]
    fn a_disabled_detector_never_fires() {
        let model = domain();
        let mut detector = ChatterDetector::new(None, &model, &[], &[]);
        for tick in 0..100 {
            assert_eq!(detector.on_start(0, tick, &|_| false), None);
            detector.on_end(0, true, &|_| false);
        }
        assert_eq!(detector.limit(), None);
    }

    #[test]
    fn chatter_limits_parse_and_bad_ones_say_what_to_write() {
        assert_eq!(parse_chatter_limit("3/1000"), Ok(Some(ChatterLimit::default())));
        assert_eq!(
            parse_chatter_limit(" 0 / 5 "),
            Ok(Some(ChatterLimit { max_preemptions: 0, window_ticks: 5 }))
        );
        assert_eq!(parse_chatter_limit("off"), Ok(None));
        assert_eq!(ChatterLimit::default().to_string(), "3/1000");
        for bad in ["", "3", "3/", "/10", "3/0", "-1/10", "a/b", "3/10/2", "10001/10", "on"] {
            let err = parse_chatter_limit(bad).expect_err(bad);
            assert!(err.contains("write N/WINDOW"), "{bad}: {err}");
        }
    }
}
