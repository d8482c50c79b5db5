//! A small symbolic [`ScriptedWorld`] driven by a policyc model, to tick BT.CPP trees of a
//! policy against the same rule as policyc's own symbolic world
//! (`policyc_runtime::symbolic`), written again here on names rather than ids so that the two
//! can be compared:
//!
//! - the conditions are a set of true ground atoms (`RobotAt(cube)`); at the start every
//!   `always` goal of every task holds, and nothing else (then [`ModelWorld::with_fact`]);
//! - an action started runs for its skill's duration in ticks, counting the tick it starts in
//!   (a 2-tick action started at tick 5 returns RUNNING from `onStart` and SUCCESS from
//!   `onRunning` at tick 6), then applies the skill's declared effects: `del` first (`_`
//!   matches anything), then `post`, where an `exclusive` condition first drops its other
//!   instances;
//! - a call whose declared pre-conditions do not hold fails at once (`onStart` returns
//!   FAILURE), as a real robot placing a cube it does not hold would;
//! - [`ModelWorld::fail_next`] makes the next calls of an action run their duration and fail
//!   without effects; a halted call has no effect either;
//! - [`ModelWorld::clear_at`] makes a fact false at the start of a tick (the symbolic world's
//!   `clear` event: a battery that drops), before anything of that tick is ticked.
//!
//! The world also records what BT.CPP did with it: every call ([`ModelWorld::calls`]) and every
//! start that came while another call was still running ([`ModelWorld::overlaps`]).

use std::collections::{BTreeMap, BTreeSet};

use policyc_ir::model::{AtomPattern, GoalKind, Model, PatternArg};

use crate::{label, ScriptedWorld, Status};

/// A ground atom by names: `("ObjectAt", ["cube", "delivery"])`.
pub type Fact = (String, Vec<String>);

/// One call in progress.
#[derive(Clone, Debug)]
struct Call {
    skill: usize,
    args: Vec<String>,
    remaining: u32,
    fails: bool,
}

/// A start that BT.CPP made while another action's call was still running.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Overlap {
    pub tick: u64,
    pub started: String,
    pub still_running: Vec<String>,
}

/// The symbolic world of a policy's model (see the module documentation).
#[derive(Clone, Debug)]
pub struct ModelWorld {
    model: Model,
    facts: BTreeSet<Fact>,
    default_duration: u32,
    durations: BTreeMap<String, u32>,
    /// (skill name, exact arguments or any, calls still to fail).
    failures: Vec<(String, Option<Vec<String>>, u32)>,
    /// Calls in progress, oldest first, with their labels: BT.CPP may start an action before
    /// it halts the one that was running, even one with the same label (another node).
    active: Vec<(String, Call)>,
    tick: u64,
    /// `(tick, fact)`: facts to make false once the world reaches the tick, in order.
    clears: Vec<(u64, Fact)>,
    calls: Vec<(u64, String)>,
    overlaps: Vec<Overlap>,
}

impl ModelWorld {
    /// The world of `model` at tick 0, with every skill taking `default_duration` ticks.
    pub fn new(model: &Model, default_duration: u32) -> ModelWorld {
        let mut world = ModelWorld {
            model: model.clone(),
            facts: BTreeSet::new(),
            default_duration: default_duration.max(1),
            durations: BTreeMap::new(),
            failures: Vec::new(),
            active: Vec::new(),
            tick: 0,
            clears: Vec::new(),
            calls: Vec::new(),
            overlaps: Vec::new(),
        };
        for task in &model.tasks {
            for goal in task.goals.iter().filter(|goal| goal.kind == GoalKind::Always) {
                let condition = &model.condition(goal.atom.condition).name;
                let args = goal.atom.args.iter().map(|&e| model.entity(e).name.clone()).collect();
                world.set_fact(condition, args);
            }
        }
        world
    }

    /// Skill `name` takes `ticks` ticks per call (at least 1).
    pub fn with_duration(mut self, name: &str, ticks: u32) -> ModelWorld {
        self.durations.insert(name.to_string(), ticks.max(1));
        self
    }

    /// `RobotAt(cube)` holds at the start.
    pub fn with_fact(mut self, fact: &str) -> ModelWorld {
        let (name, args) = parse_label(fact);
        self.set_fact(&name, args);
        self
    }

    /// The next `count` calls of `action` fail after their duration: `MoveTo(cube)` for one
    /// ground action, `MoveTo` for any.
    pub fn fail_next(mut self, action: &str, count: u32) -> ModelWorld {
        let (name, args) = parse_label(action);
        let args = action.contains('(').then_some(args);
        self.failures.push((name, args, count));
        self
    }

    /// `fact` (`BatteryOk`, `RobotAt(cube)`) becomes false at the start of tick `tick` (at
    /// once for a tick already reached).
    pub fn clear_at(mut self, tick: u64, fact: &str) -> ModelWorld {
        self.clears.push((tick, parse_label(fact)));
        self.apply_due();
        self
    }

    fn apply_due(&mut self) {
        let tick = self.tick;
        let (due, later): (Vec<_>, Vec<_>) =
            std::mem::take(&mut self.clears).into_iter().partition(|(at, _)| *at <= tick);
        self.clears = later;
        for (_, fact) in due {
            self.facts.remove(&fact);
        }
    }

    /// Ticks advanced so far.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Every fact that holds, as labels, sorted.
    pub fn facts(&self) -> Vec<String> {
        self.facts.iter().map(|(name, args)| label(name, args)).collect()
    }

    pub fn holds(&self, fact: &str) -> bool {
        self.facts.contains(&parse_label(fact))
    }

    /// `(tick, label)` of every call started, in order.
    pub fn calls(&self) -> &[(u64, String)] {
        &self.calls
    }

    /// Starts that came while other calls were still running.
    pub fn overlaps(&self) -> &[Overlap] {
        &self.overlaps
    }

    fn expect_skill(&self, name: &str, args: &[String]) -> usize {
        let index = self
            .model
            .skills
            .iter()
            .position(|skill| skill.name == name)
            .unwrap_or_else(|| panic!("BT.CPP called action {name}, which the model does not declare"));
        let arity = self.model.skills[index].params.len();
        assert_eq!(
            args.len(),
            arity,
            "BT.CPP called {} with {} arguments; {name} takes {arity}",
            label(name, args),
            args.len()
        );
        index
    }

    fn duration(&self, skill: usize) -> u32 {
        let name = &self.model.skills[skill].name;
        self.durations.get(name).copied().unwrap_or(self.default_duration)
    }

    /// The pattern with the call's arguments; `None` entries are `_`.
    fn instantiate(&self, pattern: &AtomPattern, args: &[String]) -> (String, Vec<Option<String>>) {
        let condition = self.model.condition(pattern.condition).name.clone();
        let args = pattern
            .args
            .iter()
            .map(|arg| match *arg {
                PatternArg::Param(i) => args.get(i).cloned(),
                PatternArg::Entity(entity) => Some(self.model.entity(entity).name.clone()),
                PatternArg::Wildcard => None,
            })
            .collect();
        (condition, args)
    }

    fn set_fact(&mut self, condition: &str, args: Vec<String>) {
        let exclusive = self.model.conditions.iter().any(|c| c.name == condition && c.exclusive);
        if exclusive {
            self.facts.retain(|(name, _)| name != condition);
        }
        self.facts.insert((condition.to_string(), args));
    }

    fn pre_conditions_hold(&self, skill: usize, args: &[String]) -> bool {
        self.model.skills[skill].pre.iter().all(|pattern| {
            let (condition, pattern_args) = self.instantiate(pattern, args);
            match pattern_args.into_iter().collect::<Option<Vec<String>>>() {
                Some(ground) => self.facts.contains(&(condition, ground)),
                None => true,
            }
        })
    }

    fn complete(&mut self, skill: usize, args: &[String]) {
        let def = self.model.skills[skill].clone();
        for pattern in &def.del {
            let (condition, wanted) = self.instantiate(pattern, args);
            self.facts.retain(|(name, have)| {
                !(name == &condition
                    && have.len() == wanted.len()
                    && have.iter().zip(&wanted).all(|(h, w)| w.as_ref().is_none_or(|w| w == h)))
            });
        }
        for pattern in &def.post {
            let (condition, args) = self.instantiate(pattern, args);
            if let Some(args) = args.into_iter().collect::<Option<Vec<String>>>() {
                self.set_fact(&condition, args);
            }
        }
    }

    /// One poll of the newest call `key` (a node only ticks its own call, and a call that
    /// another node's start overlaps is halted before it can be ticked again): the tick it
    /// starts in counts as the first.
    fn poll(&mut self, key: &str) -> Status {
        let Some(index) = self.active.iter().rposition(|(label, _)| label == key) else {
            panic!("BT.CPP ticked {key}, which is not running");
        };
        let call = &mut self.active[index].1;
        call.remaining = call.remaining.saturating_sub(1);
        if call.remaining > 0 {
            return Status::Running;
        }
        let (_, call) = self.active.remove(index);
        if call.fails {
            return Status::Failure;
        }
        self.complete(call.skill, &call.args);
        Status::Success
    }
}

impl ScriptedWorld for ModelWorld {
    fn condition(&mut self, name: &str, args: &[String]) -> bool {
        assert!(
            self.model.conditions.iter().any(|c| c.name == name && c.params.len() == args.len()),
            "BT.CPP asked for condition {}, which the model does not declare",
            label(name, args)
        );
        self.facts.contains(&(name.to_string(), args.to_vec()))
    }

    fn start(&mut self, name: &str, args: &[String]) -> Status {
        let skill = self.expect_skill(name, args);
        let key = label(name, args);
        if !self.active.is_empty() {
            self.overlaps.push(Overlap {
                tick: self.tick,
                started: key.clone(),
                still_running: self.active.iter().map(|(label, _)| label.clone()).collect(),
            });
        }
        self.calls.push((self.tick, key.clone()));
        if !self.pre_conditions_hold(skill, args) {
            return Status::Failure;
        }
        let budget = self.failures.iter_mut().find(|(skill_name, wanted, remaining)| {
            *remaining > 0 && skill_name == name && wanted.as_deref().is_none_or(|w| w == args)
        });
        let fails = match budget {
            Some(budget) => {
                budget.2 -= 1;
                true
            }
            None => false,
        };
        let call = Call { skill, args: args.to_vec(), remaining: self.duration(skill), fails };
        self.active.push((key.clone(), call));
        self.poll(&key)
    }

    fn running(&mut self, name: &str, args: &[String]) -> Status {
        self.poll(&label(name, args))
    }

    fn halted(&mut self, name: &str, args: &[String]) {
        // The oldest: a halt that follows another node's start of the same action is that
        // start's predecessor.
        let key = label(name, args);
        let Some(index) = self.active.iter().position(|(label, _)| *label == key) else {
            panic!("BT.CPP halted {key}, which was not running");
        };
        self.active.remove(index);
    }

    fn advance(&mut self) {
        self.tick += 1;
        self.apply_due();
    }
}

/// `ObjectAt(cube, delivery)` → `("ObjectAt", ["cube", "delivery"])`; `Docked` → `("Docked", [])`.
pub fn parse_label(text: &str) -> Fact {
    match text.split_once('(') {
        Some((name, rest)) => {
            let inner = rest.trim_end().trim_end_matches(')');
            let args =
                inner.split(',').map(|arg| arg.trim().to_string()).filter(|arg| !arg.is_empty()).collect();
            (name.trim().to_string(), args)
        }
        None => (text.trim().to_string(), Vec::new()),
    }
}
