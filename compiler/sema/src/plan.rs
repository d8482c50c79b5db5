//! The backchaining planner of SPEC §3.1: a task's goals → a reactive BT.
//!
//! Planning runs in three passes over one [`Expansion`] per task:
//! 1. *Expand*: starting from every goal, find each ground condition's achievers (skills whose
//!    `post` unifies with it, typed, sorted by cost then declaration order) and ground their
//!    pre-conditions. Each ground condition is expanded once and memoised, so a condition the
//!    tree needs in a thousand places costs one expansion. The walk uses an explicit stack (no
//!    recursion, so deep chains cannot overflow it) and reports cycles, missing achievers and
//!    the depth limit.
//! 2. *Check*: the chattering-order check of SPEC §2 ([`crate::chatter`]) on every Sequence the
//!    tree will contain (each needed skill's pre-conditions, and the goal list).
//! 3. *Emit*: write the tree in pre-order into [`Bt`], with parent links and source spans.
//!
//! The tree itself is a *tree* (a memoised condition is copied wherever it is needed), so its
//! size is computed from the memo before anything is emitted and checked against
//! [`MAX_NODES`].

use std::collections::BTreeMap;

use policyc_ir::{
    bt::{Bt, BtGoal, BtNode, NodeId, NodeKind},
    model::{ConditionId, EntityId, Model, PatternArg, SkillId, Task},
};
use policyc_syntax::{Code, Diagnostic, SourceMap, Span};

use crate::falsify::{ActionRef, AtomRef};
use crate::Options;

mod intern;

pub(crate) use intern::FastMap;
use intern::Interner;

/// The largest tree the planner emits. The 10k-goal benchmark (140k nodes) is well below it;
/// an exponential expansion (two achievers per level, each needing the next level) stops here.
pub const MAX_NODES: u64 = 1 << 20;

/// How many conditions deep an expansion may nest before it is reported as too deep.
/// Later stages (lowering, emitters, executors) may then walk the tree recursively.
pub const MAX_DEPTH: usize = 256;

pub struct Planned {
    /// `None` when planning hit an error (no achiever, cycle, chattering without `--allow`).
    pub bt: Option<Bt>,
    pub diagnostics: Vec<Diagnostic>,
}

/// Plan `task` with fix texts rendered from the model (use [`plan_with_sources`] to copy the
/// author's text into chattering fixes instead).
pub fn plan(model: &Model, task: &Task, options: Options) -> Planned {
    plan_with_sources(model, task, options, None)
}

/// Plan `task`. `sources`, when given, supplies the text of atoms and goal lines that
/// chattering fixes move around; without it the text is rendered from the model.
pub fn plan_with_sources(
    model: &Model,
    task: &Task,
    options: Options,
    sources: Option<&SourceMap>,
) -> Planned {
    let mut expansion = Expansion::new(model);
    // A goal typically needs a handful of conditions and actions; reserving avoids regrowing
    // and lets the interners index the task's entities densely from the first goal on.
    expansion.reserve(task.goals.len() * 4);
    let mut diagnostics = Vec::new();
    let goal_atoms: Vec<AtomIdx> =
        task.goals.iter().map(|goal| expansion.intern_atom(goal.atom.condition, &goal.atom.args)).collect();
    for (goal, &atom) in task.goals.iter().zip(&goal_atoms) {
        expansion.expand(atom, goal.atom_span);
    }
    let mut failed = expansion.report(&mut diagnostics);
    failed |= goal_atoms.iter().any(|&atom| expansion.cond(atom).failed);

    let chatter = crate::chatter::check(&expansion, task, &goal_atoms, options, sources);
    failed |= chatter.has_errors;
    diagnostics.extend(chatter.diagnostics);

    if failed {
        return Planned { bt: None, diagnostics };
    }
    let size = expansion.tree_size(task, &goal_atoms);
    if size > MAX_NODES {
        let message = format!(
            "the behavior tree of `{}` would have {size} nodes, more than the limit of {MAX_NODES}",
            task.name
        );
        diagnostics.push(
            Diagnostic::new(Code::ExpansionLimit, message, task.span)
                .with_help("split the task, or give conditions fewer alternative achievers"),
        );
        return Planned { bt: None, diagnostics };
    }
    let bt = expansion.emit(task, &goal_atoms, size as usize);
    Planned { bt: Some(bt), diagnostics }
}

/// Dense index of a ground atom in an [`Expansion`].
pub(crate) type AtomIdx = u32;
/// Dense index of a ground action in an [`Expansion`].
pub(crate) type ActionIdx = u32;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Visit {
    Unvisited,
    InProgress,
    Done,
}

/// A range of one of the [`Expansion`]'s arenas. The expansion keeps its lists in a few flat
/// vectors instead of one small vector per condition: allocation dominated large tasks.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Slice {
    start: u32,
    len: u32,
}

impl Slice {
    fn range(self) -> std::ops::Range<usize> {
        self.start as usize..(self.start + self.len) as usize
    }
}

/// What the expansion knows about one ground condition.
#[derive(Debug)]
pub(crate) struct CondNode {
    pub visit: Visit,
    /// Achievers in Fallback order (cost, then declaration order), in the achiever arena;
    /// empty: a plain condition. Read with [`Expansion::achievers`].
    achievers: Slice,
    /// Every distinct action anywhere in this condition's expansion subtree, sorted, in the
    /// below arena. Read with [`Expansion::actions_below`].
    actions_below: Slice,
    /// Number of BT nodes `expand(c)` emits (saturating).
    pub size: u64,
    /// Its subtree hit an error (cycle, depth limit, a goal with no achiever below it).
    pub failed: bool,
}

/// What the expansion knows about one ground action.
#[derive(Debug)]
pub(crate) struct ActNode {
    /// Ground pre-conditions in the author's order, in the pre arena. Read with [`Expansion::pre`].
    pre: Slice,
}

/// Achievers of one condition symbol: `(skill, index of the post atom)`, in Fallback order.
type AchieverCandidates = Vec<(SkillId, usize)>;

/// The memoised expansion graph of one task: ground conditions, their achievers, and the
/// ground actions with their pre-conditions.
pub(crate) struct Expansion<'m> {
    pub model: &'m Model,
    /// Ground conditions by [`AtomIdx`] (head: the condition id).
    atoms: Interner,
    /// Ground actions by [`ActionIdx`] (head: the skill id).
    actions: Interner,
    pub conds: Vec<CondNode>,
    pub acts: Vec<ActNode>,
    achiever_arena: Vec<ActionIdx>,
    below_arena: Vec<ActionIdx>,
    pre_arena: Vec<AtomIdx>,
    /// Reused buffers of [`Expansion::find_achievers`] and [`Expansion::intern_action_args`].
    scratch_bindings: Vec<Option<EntityId>>,
    scratch_args: Vec<EntityId>,
    scratch_pre_args: Vec<EntityId>,
    /// The reused stack of [`Expansion::expand`].
    scratch_stack: Vec<Frame>,
    /// By condition id: the skills whose `post` can achieve it, sorted by cost then declaration.
    candidates: Vec<AchieverCandidates>,
    problems: Problems,
}

/// Problems found while expanding, deduplicated by source position and reported once.
#[derive(Default)]
struct Problems {
    /// Goal atom span → the first ground goal with no achiever there.
    no_achiever: BTreeMap<Span, AtomIdx>,
    /// (skill, pre index) → the first ground pre-condition nobody achieves.
    unachieved: BTreeMap<(SkillId, usize), AtomIdx>,
    /// (skill, parameter) → the ground atom whose achievement left it unbound.
    unbound: BTreeMap<(SkillId, usize), AtomIdx>,
    /// Cycles, keyed by the sorted skills of their chain.
    cycles: BTreeMap<Vec<SkillId>, Diagnostic>,
    depth_limit: Option<Diagnostic>,
}

/// One level of the explicit expansion stack.
struct Frame {
    cond: AtomIdx,
    /// Index into the condition's achievers of the one being expanded.
    achiever: usize,
    /// Index into that achiever's pre-conditions of the next one to expand.
    pre: usize,
}

impl<'m> Expansion<'m> {
    pub fn new(model: &'m Model) -> Expansion<'m> {
        let mut candidates: Vec<AchieverCandidates> = vec![Vec::new(); model.conditions.len()];
        for (skill_index, skill) in model.skills.iter().enumerate() {
            for (post_index, post) in skill.post.iter().enumerate() {
                if let Some(list) = candidates.get_mut(post.condition.index()) {
                    list.push((SkillId(skill_index as u32), post_index));
                }
            }
        }
        // Stable: equal costs keep declaration order (skills were pushed in that order).
        for list in &mut candidates {
            list.sort_by(|a, b| model.skill(a.0).cost.total_cmp(&model.skill(b.0).cost));
        }
        Expansion {
            model,
            atoms: Interner::new(model.conditions.len()),
            actions: Interner::new(model.skills.len()),
            conds: Vec::new(),
            acts: Vec::new(),
            achiever_arena: Vec::new(),
            below_arena: Vec::new(),
            pre_arena: Vec::new(),
            scratch_bindings: Vec::new(),
            scratch_args: Vec::new(),
            scratch_pre_args: Vec::new(),
            scratch_stack: Vec::new(),
            candidates,
            problems: Problems::default(),
        }
    }

    pub fn reserve(&mut self, additional: usize) {
        self.atoms.reserve(additional, additional * 2);
        self.conds.reserve(additional);
        self.actions.reserve(additional, additional * 2);
        self.acts.reserve(additional);
        self.achiever_arena.reserve(additional);
        self.below_arena.reserve(additional * 2);
        self.pre_arena.reserve(additional);
    }

    /// The achievers of a condition, in Fallback order.
    pub fn achievers(&self, atom: AtomIdx) -> &[ActionIdx] {
        &self.achiever_arena[self.conds[atom as usize].achievers.range()]
    }

    /// Every distinct action in a condition's expansion subtree, sorted.
    pub fn actions_below(&self, atom: AtomIdx) -> &[ActionIdx] {
        &self.below_arena[self.conds[atom as usize].actions_below.range()]
    }

    /// The ground pre-conditions of an action, in the author's order.
    pub fn pre(&self, action: ActionIdx) -> &[AtomIdx] {
        &self.pre_arena[self.acts[action as usize].pre.range()]
    }

    pub fn cond(&self, atom: AtomIdx) -> &CondNode {
        &self.conds[atom as usize]
    }

    pub fn atom(&self, atom: AtomIdx) -> AtomRef<'_> {
        AtomRef { condition: ConditionId(self.atoms.head(atom)), args: self.atoms.args(atom) }
    }

    pub fn action(&self, action: ActionIdx) -> ActionRef<'_> {
        ActionRef { skill: SkillId(self.actions.head(action)), args: self.actions.args(action) }
    }

    /// Number of ground actions, numbered `0..`.
    pub fn action_count(&self) -> usize {
        self.actions.len()
    }

    /// `ObjectAt(cube, delivery)`.
    pub fn atom_name(&self, atom: AtomIdx) -> String {
        self.model.atom_name(&self.atom(atom).to_owned())
    }

    /// `MoveTo(cube)`.
    pub fn action_name(&self, action: ActionIdx) -> String {
        self.model.action_name(&self.action(action).to_owned())
    }

    /// Intern `condition(args)`.
    fn intern_atom(&mut self, condition: ConditionId, args: &[EntityId]) -> AtomIdx {
        let (index, new) = self.atoms.intern(condition.0, args);
        if new {
            self.conds.push(CondNode {
                visit: Visit::Unvisited,
                achievers: Slice::default(),
                actions_below: Slice::default(),
                size: 1,
                failed: false,
            });
        }
        index
    }

    /// Intern `skill(args)` and, when it is new, ground its pre-conditions.
    fn intern_action_args(&mut self, skill_id: SkillId, args: &[EntityId]) -> ActionIdx {
        let (index, new) = self.actions.intern(skill_id.0, args);
        if !new {
            return index;
        }
        let model = self.model;
        let skill = model.skill(skill_id);
        let mut pre_args = std::mem::take(&mut self.scratch_pre_args);
        let start = self.pre_arena.len() as u32;
        for pattern in &skill.pre {
            pre_args.clear();
            let grounded = pattern.args.iter().all(|arg| {
                let entity = match *arg {
                    PatternArg::Param(i) => args.get(i).copied(),
                    PatternArg::Entity(e) => Some(e),
                    // A `_` in a pre-condition was already rejected by the front end.
                    PatternArg::Wildcard => None,
                };
                entity.map(|e| pre_args.push(e)).is_some()
            });
            if grounded {
                let atom = self.intern_atom(pattern.condition, &pre_args);
                self.pre_arena.push(atom);
            }
        }
        self.scratch_pre_args = pre_args;
        let len = self.pre_arena.len() as u32 - start;
        self.acts.push(ActNode { pre: Slice { start, len } });
        index
    }

    /// Find the skills that achieve `atom` (grounded by unifying their `post` atoms with it)
    /// and append them to the achiever arena.
    fn find_achievers(&mut self, atom: AtomIdx) -> Slice {
        let model = self.model;
        let start = self.achiever_arena.len();
        let condition = self.atoms.head(atom) as usize;
        let candidate_count = self.candidates.get(condition).map_or(0, Vec::len);
        let mut bindings = std::mem::take(&mut self.scratch_bindings);
        let mut args = std::mem::take(&mut self.scratch_args);
        for candidate in 0..candidate_count {
            let (skill_id, post_index) = self.candidates[condition][candidate];
            let skill = model.skill(skill_id);
            let post = &skill.post[post_index];
            let ground = self.atoms.args(atom);
            if post.args.len() != ground.len() {
                continue;
            }
            bindings.clear();
            bindings.resize(skill.params.len(), None);
            let unifies = post.args.iter().zip(ground).all(|(arg, &entity)| match *arg {
                PatternArg::Param(i) => match bindings.get(i) {
                    Some(Some(bound)) => *bound == entity,
                    Some(None) => {
                        let accepted = model.is_subtype(model.entity(entity).ty, skill.params[i].ty);
                        bindings[i] = Some(entity);
                        accepted
                    }
                    None => false,
                },
                PatternArg::Entity(e) => e == entity,
                PatternArg::Wildcard => true,
            });
            if !unifies {
                continue;
            }
            if let Some(param) = bindings.iter().position(Option::is_none) {
                self.problems.unbound.entry((skill_id, param)).or_insert(atom);
                continue;
            }
            args.clear();
            args.extend(bindings.iter().flatten());
            let action = self.intern_action_args(skill_id, &args);
            // Two `post` atoms of one skill may both unify: one achiever is enough.
            if !self.achiever_arena[start..].contains(&action) {
                self.achiever_arena.push(action);
            }
        }
        self.scratch_bindings = bindings;
        self.scratch_args = args;
        Slice { start: start as u32, len: (self.achiever_arena.len() - start) as u32 }
    }

    /// Mark `atom` in progress and find its achievers.
    fn enter(&mut self, atom: AtomIdx) {
        self.conds[atom as usize].visit = Visit::InProgress;
        let achievers = self.find_achievers(atom);
        self.conds[atom as usize].achievers = achievers;
    }

    /// All children of `atom` are done: compute its size, its actions and whether it failed.
    fn finish(&mut self, atom: AtomIdx) {
        let cond = &self.conds[atom as usize];
        let mut failed = cond.failed;
        let achievers = cond.achievers;
        let mut size: u64 = if achievers.len == 0 { 1 } else { 2 };
        // The union of the achievers and their pre-conditions' actions, built at the end of
        // the below arena, then sorted and deduplicated in place.
        let start = self.below_arena.len();
        for slot in achievers.range() {
            let action = self.achiever_arena[slot];
            self.below_arena.push(action);
            let pre = self.acts[action as usize].pre;
            if pre.len == 0 {
                size = size.saturating_add(1);
                continue;
            }
            size = size.saturating_add(2);
            for pre_slot in pre.range() {
                let child = &self.conds[self.pre_arena[pre_slot] as usize];
                // A child still in progress is an ancestor: the cycle was reported when found.
                failed |= child.failed || child.visit != Visit::Done;
                size = size.saturating_add(child.size);
                let below = child.actions_below.range();
                self.below_arena.extend_from_within(below);
            }
        }
        let tail = &mut self.below_arena[start..];
        tail.sort_unstable();
        let mut unique = 0;
        for read in 0..tail.len() {
            if unique == 0 || tail[read] != tail[unique - 1] {
                tail[unique] = tail[read];
                unique += 1;
            }
        }
        self.below_arena.truncate(start + unique);
        let cond = &mut self.conds[atom as usize];
        cond.size = size;
        cond.actions_below = Slice { start: start as u32, len: unique as u32 };
        cond.failed = failed;
        cond.visit = Visit::Done;
    }

    /// Expand goal `root` (its atom at `goal_span`) and everything below it
    /// (memoised; an explicit stack, bounded depth).
    fn expand(&mut self, root: AtomIdx, goal_span: Span) {
        if self.conds[root as usize].visit == Visit::Done {
            self.note_goal_achievers(root, goal_span);
            return;
        }
        self.enter(root);
        self.note_goal_achievers(root, goal_span);
        let mut stack = std::mem::take(&mut self.scratch_stack);
        stack.push(Frame { cond: root, achiever: 0, pre: 0 });
        while let Some(frame) = stack.last_mut() {
            let cond = frame.cond;
            let Some(&action) = self.achievers(cond).get(frame.achiever) else {
                self.finish(cond);
                stack.pop();
                continue;
            };
            let Some(&pre) = self.pre(action).get(frame.pre) else {
                frame.achiever += 1;
                frame.pre = 0;
                continue;
            };
            let pre_index = frame.pre;
            frame.pre += 1;
            match self.conds[pre as usize].visit {
                Visit::Done => {}
                Visit::InProgress => {
                    self.report_cycle(&stack, pre, pre_index);
                    self.conds[cond as usize].failed = true;
                }
                Visit::Unvisited if stack.len() >= MAX_DEPTH => {
                    self.report_depth_limit(action, pre_index);
                    self.conds[cond as usize].failed = true;
                }
                Visit::Unvisited => {
                    self.enter(pre);
                    stack.push(Frame { cond: pre, achiever: 0, pre: 0 });
                }
            }
            // A condition on the stack has achievers (it pushed a child), so this is a leaf;
            // one left unvisited at the depth limit has not looked for achievers yet.
            let pre_cond = &self.conds[pre as usize];
            if pre_cond.achievers.len == 0 && pre_cond.visit != Visit::Unvisited {
                let skill = self.action(action).skill;
                self.problems.unachieved.entry((skill, pre_index)).or_insert(pre);
            }
        }
        self.scratch_stack = stack;
    }

    /// A goal nobody achieves is an error (a pre-condition nobody achieves only a warning).
    fn note_goal_achievers(&mut self, atom: AtomIdx, span: Span) {
        if self.conds[atom as usize].achievers.len == 0 {
            self.conds[atom as usize].failed = true;
            self.problems.no_achiever.entry(span).or_insert(atom);
        }
    }

    /// `pre` (pre-condition `pre_index` of the top frame's achiever) is already on the stack.
    fn report_cycle(&mut self, stack: &[Frame], pre: AtomIdx, pre_index: usize) {
        let model = self.model;
        let Some(start) = stack.iter().position(|frame| frame.cond == pre) else {
            return;
        };
        let chain = &stack[start..];
        let mut text = Vec::new();
        let mut skills = Vec::new();
        let mut labels = Vec::new();
        for (position, frame) in chain.iter().enumerate() {
            let condition = frame.cond;
            let Some(&action) = self.achievers(condition).get(frame.achiever) else {
                return;
            };
            let needed = chain.get(position + 1).map_or(pre, |next| next.cond);
            let skill = self.action(action).skill;
            text.push(self.atom_name(condition));
            text.push(self.action_name(action));
            skills.push(skill);
            labels.push((
                model.skill(skill).span,
                format!("`{}` needs `{}`", self.action_name(action), self.atom_name(needed)),
            ));
        }
        text.push(self.atom_name(pre));
        let Some(last) = chain.last() else {
            return;
        };
        let Some(&closing_action) = self.achievers(last.cond).get(last.achiever) else {
            return;
        };
        let closing_skill = model.skill(self.action(closing_action).skill);
        let Some(closing_pre) = closing_skill.pre.get(pre_index) else {
            return;
        };
        let mut key = skills.clone();
        key.sort();
        key.dedup();
        if self.problems.cycles.contains_key(&key) {
            return;
        }
        let pre_name = self.atom_name(pre);
        let mut diagnostic = Diagnostic::new(
            Code::ExpansionCycle,
            format!("expanding `{pre_name}` needs `{pre_name}` again: the expansion is a cycle"),
            closing_pre.span,
        )
        .with_primary_message(format!("needs `{pre_name}`, which is being expanded"))
        .with_note(format!("the chain: {}", text.join(" ← ")))
        .with_help("give one of these conditions an achiever without this pre-condition, or remove a pre-condition from the chain");
        for (span, message) in labels {
            diagnostic = diagnostic.with_label(span, message);
        }
        self.problems.cycles.insert(key, diagnostic);
    }

    fn report_depth_limit(&mut self, action: ActionIdx, pre_index: usize) {
        if self.problems.depth_limit.is_some() {
            return;
        }
        let skill = self.model.skill(self.action(action).skill);
        let span = skill.pre.get(pre_index).map_or(skill.span, |p| p.span);
        self.problems.depth_limit = Some(
            Diagnostic::new(
                Code::ExpansionLimit,
                format!("the expansion is nested more than {MAX_DEPTH} conditions deep"),
                span,
            )
            .with_primary_message(format!("expanding this pre-condition of `{}` goes too deep", skill.name))
            .with_help("shorten the chain of skills whose pre-conditions need each other"),
        );
    }

    /// Turn the problems found while expanding into diagnostics. True when any is an error.
    fn report(&mut self, diagnostics: &mut Vec<Diagnostic>) -> bool {
        let model = self.model;
        let problems = std::mem::take(&mut self.problems);
        let mut has_errors = false;
        for (span, atom) in problems.no_achiever {
            has_errors = true;
            let name = self.atom_name(atom);
            let condition = &model.condition(self.atom(atom).condition).name;
            diagnostics.push(
                Diagnostic::new(Code::NoAchiever, format!("no skill achieves the goal `{name}`"), span)
                    .with_primary_message(format!("nothing has `{condition}` in its `post` for these arguments"))
                    .with_help(format!("declare a skill with `post {condition}(..)` whose parameter types accept these arguments")),
            );
        }
        for ((skill_id, pre_index), atom) in problems.unachieved {
            let skill = model.skill(skill_id);
            let Some(pattern) = skill.pre.get(pre_index) else {
                continue;
            };
            let name = self.atom_name(atom);
            diagnostics.push(
                Diagnostic::new(
                    Code::UnachievedPrecondition,
                    format!("no skill achieves `{name}`, a pre-condition of `{}`", skill.name),
                    pattern.span,
                )
                .with_primary_message("it stays a plain check in the tree")
                .with_help("declare a skill that achieves it, or make sure the world makes it true"),
            );
        }
        for ((skill_id, param), atom) in problems.unbound {
            has_errors = true;
            let skill = model.skill(skill_id);
            let Some(param_def) = skill.params.get(param) else {
                continue;
            };
            let name = self.atom_name(atom);
            diagnostics.push(
                Diagnostic::new(
                    Code::UnboundParameter,
                    format!(
                        "`{}` can achieve `{name}`, but that leaves its parameter `{}` unbound",
                        skill.name, param_def.name
                    ),
                    param_def.span,
                )
                .with_help(format!("use `{}` in the `post` atom that achieves `{name}`", param_def.name)),
            );
        }
        for (_, diagnostic) in problems.cycles {
            has_errors = true;
            diagnostics.push(diagnostic);
        }
        if let Some(diagnostic) = problems.depth_limit {
            has_errors = true;
            diagnostics.push(diagnostic);
        }
        has_errors
    }

    /// Node count of the whole tree (root Sequence included when there are several goals).
    fn tree_size(&self, task: &Task, goals: &[AtomIdx]) -> u64 {
        let goals_size = goals.iter().fold(0u64, |sum, &g| sum.saturating_add(self.cond(g).size));
        if task.goals.len() == 1 {
            goals_size
        } else {
            goals_size.saturating_add(1)
        }
    }

    /// Write the tree in pre-order. Only called on an expansion without errors.
    fn emit(&self, task: &Task, goals: &[AtomIdx], size: usize) -> Bt {
        let mut emitter = Emitter { expansion: self, nodes: Vec::with_capacity(size), work: Vec::new() };
        let mut bt_goals = Vec::with_capacity(goals.len());
        if goals.len() == 1 {
            bt_goals.push(BtGoal {
                kind: task.goals[0].kind,
                atom: task.goals[0].atom.clone(),
                subtree: Bt::ROOT,
                span: task.goals[0].span,
            });
            emitter.work.push(Work::Condition {
                atom: goals[0],
                span: task.goals[0].atom_span,
                parent: None,
            });
            emitter.run();
        } else {
            let root = emitter.push(NodeKind::Sequence, task.span, None);
            emitter.nodes[root.index()].children.reserve_exact(goals.len());
            for (goal, &atom) in task.goals.iter().zip(goals) {
                let subtree = NodeId(emitter.nodes.len() as u32);
                bt_goals.push(BtGoal { kind: goal.kind, atom: goal.atom.clone(), subtree, span: goal.span });
                emitter.work.push(Work::Condition { atom, span: goal.atom_span, parent: Some(root) });
                emitter.run();
            }
        }
        Bt { task: task.name.clone(), nodes: emitter.nodes, goals: bt_goals }
    }
}

/// A pending piece of the pre-order emission.
enum Work {
    /// `expand(c)`: a Fallback (or a plain Condition when nothing achieves it).
    Condition { atom: AtomIdx, span: Span, parent: Option<NodeId> },
    /// `body(a)`: the action, or a Sequence of its pre-conditions' expansions and the action.
    Body { action: ActionIdx, parent: NodeId },
    /// The action leaf that ends a body Sequence.
    Action { action: ActionIdx, parent: NodeId },
}

struct Emitter<'e, 'm> {
    expansion: &'e Expansion<'m>,
    nodes: Vec<BtNode>,
    work: Vec<Work>,
}

impl Emitter<'_, '_> {
    fn push(&mut self, kind: NodeKind, span: Span, parent: Option<NodeId>) -> NodeId {
        let id = NodeId(self.nodes.len() as u32);
        self.nodes.push(BtNode { kind, children: Vec::new(), parent, span });
        if let Some(parent) = parent {
            self.nodes[parent.index()].children.push(id);
        }
        id
    }

    /// Drain the work stack. Work is pushed in reverse so it pops in pre-order.
    fn run(&mut self) {
        let expansion = self.expansion;
        let model = expansion.model;
        while let Some(work) = self.work.pop() {
            match work {
                Work::Condition { atom, span, parent } => {
                    let achievers = expansion.achievers(atom);
                    let condition = NodeKind::Condition(expansion.atom(atom).to_owned());
                    if achievers.is_empty() {
                        self.push(condition, span, parent);
                        continue;
                    }
                    let fallback = self.push(NodeKind::Fallback, span, parent);
                    self.nodes[fallback.index()].children.reserve_exact(achievers.len() + 1);
                    self.push(condition, span, Some(fallback));
                    for &action in achievers.iter().rev() {
                        self.work.push(Work::Body { action, parent: fallback });
                    }
                }
                Work::Body { action, parent } => {
                    let ground = expansion.action(action);
                    let skill = model.skill(ground.skill);
                    let pre = expansion.pre(action);
                    if pre.is_empty() {
                        self.push(NodeKind::Action(ground.to_owned()), skill.span, Some(parent));
                        continue;
                    }
                    let sequence = self.push(NodeKind::Sequence, skill.span, Some(parent));
                    self.nodes[sequence.index()].children.reserve_exact(pre.len() + 1);
                    self.work.push(Work::Action { action, parent: sequence });
                    for (index, &atom) in pre.iter().enumerate().rev() {
                        let span = skill.pre.get(index).map_or(skill.span, |p| p.span);
                        self.work.push(Work::Condition { atom, span, parent: Some(sequence) });
                    }
                }
                Work::Action { action, parent } => {
                    let ground = expansion.action(action);
                    self.push(
                        NodeKind::Action(ground.to_owned()),
                        model.skill(ground.skill).span,
                        Some(parent),
                    );
                }
            }
        }
    }
}
