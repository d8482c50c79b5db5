//! The symbolic world (`--world symbolic`): ground conditions are a set of facts, and each skill
//! applies its declared `del` then `post` effects (exclusive conditions drop their other
//! instance) after a number of ticks. Scripted disturbances and seeded random failures come from
//! a [`Scenario`]. Fast and physics-free: the world every executor test runs on.
//!
//! Facts are kept per condition in hash sets keyed by the argument list, with a fixed
//! (unseeded) hasher: a condition lookup is one short hash and no allocation, and nothing ever
//! iterates a set into output, so runs stay deterministic.

mod scenario;

use std::collections::{BTreeMap, BTreeSet, HashSet};

use policyc_ir::model::{AtomPattern, EntityId, GoalKind, GroundAtom, Model, PatternArg, SkillId};

pub use crate::rng::SplitMix64;
pub use scenario::{AtomQuery, Disturbance, DisturbanceKind, Scenario, ScenarioError};

use crate::skill::{ConditionFn, Implemented, ParamSignature, Signature, Skill, Status, World};

/// Ticks per call of a skill the scenario does not override. Names are the stdlib's skills;
/// any other skill takes [`DEFAULT_DURATION`].
pub const DEFAULT_DURATIONS: &[(&str, u32)] = &[
    ("MoveTo", 5),
    ("SafeMoveTo", 8),
    ("Pick", 3),
    ("Place", 3),
    ("TuckArm", 2),
    ("Recharge", 6),
    ("Dock", 3),
    ("Search", 4),
    ("ShutDown", 2),
];
pub const DEFAULT_DURATION: u32 = 3;

/// Fixed-seed foldhash: a few cycles for the short keys of facts, and the same on every run.
type FastBuild = foldhash::fast::FixedState;

/// The facts of one condition. Conditions of arity 0–2 (all of the stdlib's) pack their
/// arguments into one `u64` key, so a lookup hashes one word and compares inline keys with no
/// pointer to chase; wider conditions key by the argument list.
#[derive(Clone, Debug)]
struct FactSet {
    arity: usize,
    packed: HashSet<u64, FastBuild>,
    wide: HashSet<Vec<EntityId>, FastBuild>,
}

impl FactSet {
    fn new(arity: usize) -> FactSet {
        FactSet { arity, packed: HashSet::default(), wide: HashSet::default() }
    }

    #[inline]
    fn pack(args: &[EntityId]) -> u64 {
        match args {
            [] => 0,
            [a] => u64::from(a.0),
            [a, b, ..] => (u64::from(a.0) << 32) | u64::from(b.0),
        }
    }

    fn unpack(&self, key: u64) -> Vec<EntityId> {
        match self.arity {
            0 => Vec::new(),
            1 => vec![EntityId(key as u32)],
            _ => vec![EntityId((key >> 32) as u32), EntityId(key as u32)],
        }
    }

    #[inline]
    fn contains(&self, args: &[EntityId]) -> bool {
        if args.len() != self.arity {
            return false;
        }
        if self.arity <= 2 {
            self.packed.contains(&Self::pack(args))
        } else {
            self.wide.contains(args)
        }
    }

    fn insert(&mut self, args: &[EntityId]) {
        if args.len() != self.arity {
            return;
        }
        if self.arity <= 2 {
            self.packed.insert(Self::pack(args));
        } else {
            self.wide.insert(args.to_vec());
        }
    }

    fn remove(&mut self, args: &[EntityId]) {
        if self.arity <= 2 {
            if args.len() == self.arity {
                self.packed.remove(&Self::pack(args));
            }
        } else {
            self.wide.remove(args);
        }
    }

    fn clear(&mut self) {
        self.packed.clear();
        self.wide.clear();
    }

    fn retain(&mut self, mut keep: impl FnMut(&[EntityId]) -> bool) {
        if self.arity <= 2 {
            let arity = self.arity;
            self.packed.retain(|&key| {
                let args = [EntityId((key >> 32) as u32), EntityId(key as u32)];
                let args: &[EntityId] = match arity {
                    0 => &[],
                    1 => &args[1..],
                    _ => &args,
                };
                keep(args)
            });
        } else {
            self.wide.retain(|args| keep(args));
        }
    }

    /// Every fact's arguments (in no particular order: callers sort).
    fn all(&self) -> Vec<Vec<EntityId>> {
        self.packed.iter().map(|&key| self.unpack(key)).chain(self.wide.iter().cloned()).collect()
    }
}

/// What the world knows of one declared skill.
#[derive(Clone, Debug)]
struct SkillInfo {
    name: String,
    arity: usize,
    pre: Vec<AtomPattern>,
    post: Vec<AtomPattern>,
    del: Vec<AtomPattern>,
    duration: u32,
}

/// Scripted failures still owed to future calls.
#[derive(Clone, Debug)]
struct FailureBudget {
    skill: SkillId,
    args: Option<Vec<EntityId>>,
    remaining: u32,
    reason: String,
}

/// One call of a skill, as the world recorded it (tests, the CLI's summary).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Call {
    pub tick: u64,
    pub skill: SkillId,
    pub args: Vec<EntityId>,
}

/// The fact-set world. Build it with [`SymbolicWorld::new`] from the model of the policy.
#[derive(Debug)]
pub struct SymbolicWorld {
    condition_names: Vec<String>,
    entity_names: Vec<String>,
    exclusive: Vec<bool>,
    facts: Vec<FactSet>,
    skills: Vec<SkillInfo>,
    tick: u64,
    /// Sorted by tick (stable), applied up to `next_event`.
    events: Vec<Disturbance>,
    next_event: usize,
    budgets: Vec<FailureBudget>,
    random_failures: f64,
    rng: SplitMix64,
    /// Skill names this world pretends not to implement (to test binding).
    unimplemented: BTreeSet<String>,
    /// What the world implements: exactly the model's skills and conditions, each parameter's
    /// kind being its declared type's name (so the signature check always passes).
    implemented: Implemented,
    calls: Vec<Call>,
}

/// The model's declarations as signatures (parameter kinds are type names).
fn model_signatures(model: &Model) -> Implemented {
    let signature = |name: &str, params: &[policyc_ir::model::ParamDef]| Signature {
        name: name.to_string(),
        params: params
            .iter()
            .map(|p| ParamSignature { name: p.name.clone(), kind: model.ty(p.ty).name.clone() })
            .collect(),
    };
    Implemented {
        skills: model.skills.iter().map(|s| signature(&s.name, &s.params)).collect(),
        conditions: model.conditions.iter().map(|c| signature(&c.name, &c.params)).collect(),
    }
}

impl SymbolicWorld {
    /// A world for `model` at tick 0: every `always` goal of every task holds, everything else
    /// is false (the nominal assumptions of SPEC §3.2), then the scenario's initial facts and
    /// its tick-0 events. `seed` drives the random failures.
    pub fn new(model: &Model, scenario: &Scenario, seed: u64) -> SymbolicWorld {
        let skills = model
            .skills
            .iter()
            .enumerate()
            .map(|(index, skill)| {
                let default = DEFAULT_DURATIONS
                    .iter()
                    .find(|(name, _)| *name == skill.name)
                    .map_or(DEFAULT_DURATION, |(_, ticks)| *ticks);
                let duration = scenario.durations.get(&SkillId(index as u32)).copied().unwrap_or(default);
                SkillInfo {
                    name: skill.name.clone(),
                    arity: skill.params.len(),
                    pre: skill.pre.clone(),
                    post: skill.post.clone(),
                    del: skill.del.clone(),
                    duration: duration.max(1),
                }
            })
            .collect();
        let mut events = scenario.events.clone();
        events.sort_by_key(|event| event.tick);
        let mut world = SymbolicWorld {
            condition_names: model.conditions.iter().map(|c| c.name.clone()).collect(),
            entity_names: model.entities.iter().map(|e| e.name.clone()).collect(),
            exclusive: model.conditions.iter().map(|c| c.exclusive).collect(),
            facts: model.conditions.iter().map(|c| FactSet::new(c.params.len())).collect(),
            skills,
            tick: 0,
            events,
            next_event: 0,
            budgets: Vec::new(),
            random_failures: scenario.random_failures,
            rng: SplitMix64::new(seed),
            unimplemented: BTreeSet::new(),
            implemented: model_signatures(model),
            calls: Vec::new(),
        };
        for task in &model.tasks {
            for goal in task.goals.iter().filter(|goal| goal.kind == GoalKind::Always) {
                world.set_fact(&goal.atom);
            }
        }
        for fact in &scenario.initial {
            world.set_fact(fact);
        }
        world.apply_due_events();
        world
    }

    /// Pretend this world has no implementation of skill `name` (binding tests).
    pub fn without_skill(mut self, name: &str) -> SymbolicWorld {
        self.unimplemented.insert(name.to_string());
        self
    }

    /// Override the duration of one skill, in ticks (at least 1).
    pub fn set_duration(&mut self, skill: SkillId, ticks: u32) {
        if let Some(info) = self.skills.get_mut(skill.index()) {
            info.duration = ticks.max(1);
        }
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    pub fn holds(&self, atom: &GroundAtom) -> bool {
        self.facts.get(atom.condition.index()).is_some_and(|set| set.contains(atom.args.as_slice()))
    }

    /// Make `atom` true; an exclusive condition first drops its other instances.
    pub fn set_fact(&mut self, atom: &GroundAtom) {
        let index = atom.condition.index();
        if index >= self.facts.len() {
            return;
        }
        if self.exclusive[index] {
            self.facts[index].clear();
        }
        self.facts[index].insert(&atom.args);
    }

    /// Make every fact matching `query` false.
    pub fn clear_facts(&mut self, query: &AtomQuery) {
        if let Some(set) = self.facts.get_mut(query.condition.index()) {
            if query.args.iter().all(Option::is_some) {
                let exact: Vec<EntityId> = query.args.iter().flatten().copied().collect();
                set.remove(exact.as_slice());
            } else {
                set.retain(|args| !query.matches(args));
            }
        }
    }

    /// Every fact that holds, as `ObjectAt(cube, delivery)` labels, sorted.
    pub fn facts(&self, model: &Model) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for (index, set) in self.facts.iter().enumerate() {
            for args in set.all() {
                let atom = GroundAtom { condition: policyc_ir::model::ConditionId(index as u32), args };
                out.push(model.atom_name(&atom));
            }
        }
        out.sort();
        out
    }

    /// Every skill call so far, in order.
    pub fn calls(&self) -> &[Call] {
        &self.calls
    }

    fn apply_due_events(&mut self) {
        while let Some(event) = self.events.get(self.next_event) {
            if event.tick > self.tick {
                break;
            }
            let kind = event.kind.clone();
            self.next_event += 1;
            match kind {
                DisturbanceKind::Set(atom) => self.set_fact(&atom),
                DisturbanceKind::Clear(query) => self.clear_facts(&query),
                DisturbanceKind::FailNext { skill, args, count, reason } => {
                    self.budgets.push(FailureBudget { skill, args, remaining: count, reason })
                }
            }
        }
    }

    /// The first declared pre-condition of `skill(args)` that does not hold, as a label.
    fn maybe_unmet_precondition(&self, skill: SkillId, args: &[EntityId]) -> Option<String> {
        for pattern in &self.skills[skill.index()].pre {
            let instantiated: Option<Vec<EntityId>> = pattern
                .args
                .iter()
                .map(|arg| match *arg {
                    PatternArg::Param(i) => args.get(i).copied(),
                    PatternArg::Entity(entity) => Some(entity),
                    PatternArg::Wildcard => None,
                })
                .collect();
            let Some(instantiated) = instantiated else { continue };
            let holds =
                self.facts.get(pattern.condition.index()).is_some_and(|set| set.contains(&instantiated));
            if !holds {
                let name = self.condition_names.get(pattern.condition.index()).map_or("?", String::as_str);
                let args: Vec<&str> = instantiated
                    .iter()
                    .map(|e| self.entity_names.get(e.index()).map_or("?", String::as_str))
                    .collect();
                let atom =
                    if args.is_empty() { name.to_string() } else { format!("{name}({})", args.join(", ")) };
                return Some(atom);
            }
        }
        None
    }

    /// A call of `skill` begins: record it and decide whether it will fail (and why). A call
    /// whose declared pre-conditions do not hold fails at its first poll, as a real robot would
    /// (placing a cube it does not hold).
    fn begin_call(&mut self, skill: SkillId, args: &[EntityId]) -> (u32, Option<String>) {
        self.calls.push(Call { tick: self.tick, skill, args: args.to_vec() });
        if let Some(unmet) = self.maybe_unmet_precondition(skill, args) {
            return (1, Some(format!("pre-condition {unmet} does not hold")));
        }
        let duration = self.skills[skill.index()].duration;
        let scripted = self.budgets.iter_mut().find(|budget| {
            budget.remaining > 0
                && budget.skill == skill
                && budget.args.as_deref().is_none_or(|want| want == args)
        });
        if let Some(budget) = scripted {
            budget.remaining -= 1;
            return (duration, Some(budget.reason.clone()));
        }
        if self.random_failures > 0.0 && self.rng.next_f64() < self.random_failures {
            return (duration, Some("random failure".to_string()));
        }
        (duration, None)
    }

    /// Apply the declared effects of `skill(args)`: `del` first, then `post`.
    fn complete_call(&mut self, skill: SkillId, args: &[EntityId]) {
        let info = &self.skills[skill.index()];
        let (del, post) = (info.del.clone(), info.post.clone());
        for pattern in &del {
            let query = AtomQuery {
                condition: pattern.condition,
                args: pattern
                    .args
                    .iter()
                    .map(|arg| match *arg {
                        PatternArg::Param(i) => args.get(i).copied(),
                        PatternArg::Entity(entity) => Some(entity),
                        PatternArg::Wildcard => None,
                    })
                    .collect(),
            };
            self.clear_facts(&query);
        }
        for pattern in &post {
            let instantiated: Option<Vec<EntityId>> = pattern
                .args
                .iter()
                .map(|arg| match *arg {
                    PatternArg::Param(i) => args.get(i).copied(),
                    PatternArg::Entity(entity) => Some(entity),
                    PatternArg::Wildcard => None,
                })
                .collect();
            if let Some(instantiated) = instantiated {
                self.set_fact(&GroundAtom { condition: pattern.condition, args: instantiated });
            }
        }
    }
}

/// A skill of the symbolic world: counts its polls down from the duration, then fails or
/// applies the declared effects.
struct SymbolicSkill {
    skill: SkillId,
    args: Vec<EntityId>,
    remaining: u32,
    failure: Option<String>,
    last_failure: Option<String>,
    active: bool,
}

impl Skill<SymbolicWorld> for SymbolicSkill {
    fn start(&mut self, world: &mut SymbolicWorld, args: &[EntityId]) {
        self.args.clear();
        self.args.extend_from_slice(args);
        let (duration, failure) = world.begin_call(self.skill, args);
        self.remaining = duration;
        self.failure = failure;
        self.active = true;
    }

    fn poll(&mut self, world: &mut SymbolicWorld) -> Status {
        if !self.active {
            return Status::Failure;
        }
        self.remaining = self.remaining.saturating_sub(1);
        if self.remaining > 0 {
            return Status::Running;
        }
        self.active = false;
        if let Some(reason) = self.failure.take() {
            self.last_failure = Some(reason);
            return Status::Failure;
        }
        world.complete_call(self.skill, &self.args);
        Status::Success
    }

    fn cancel(&mut self, _world: &mut SymbolicWorld) {
        // A cancelled call has no effect: effects apply only on completion.
        self.active = false;
        self.failure = None;
    }

    fn failure_reason(&self) -> Option<&str> {
        self.last_failure.as_deref()
    }
}

impl World for SymbolicWorld {
    fn description(&self) -> String {
        "the symbolic world".to_string()
    }

    fn implemented(&self) -> Implemented {
        let mut implemented = self.implemented.clone();
        implemented.skills.retain(|skill| !self.unimplemented.contains(&skill.name));
        implemented
    }

    fn maybe_skill(&self, name: &str) -> Option<Box<dyn Skill<Self>>> {
        if self.unimplemented.contains(name) {
            return None;
        }
        let index = self.skills.iter().position(|skill| skill.name == name)?;
        Some(Box::new(SymbolicSkill {
            skill: SkillId(index as u32),
            args: Vec::with_capacity(self.skills[index].arity),
            remaining: 0,
            failure: None,
            last_failure: None,
            active: false,
        }))
    }

    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>> {
        let index = self.condition_names.iter().position(|condition| condition == name)?;
        Some(Box::new(move |world: &SymbolicWorld, args: &[EntityId]| world.facts[index].contains(args)))
    }

    fn advance(&mut self) {
        self.tick += 1;
        self.apply_due_events();
    }

    fn time(&self) -> f64 {
        self.tick as f64
    }

    fn disturbances_pending(&self) -> bool {
        self.next_event < self.events.len()
    }
}

/// Durations by skill name, for reports (`MoveTo` → 5).
pub fn durations_by_name(world: &SymbolicWorld) -> BTreeMap<String, u32> {
    world.skills.iter().map(|skill| (skill.name.clone(), skill.duration)).collect()
}
