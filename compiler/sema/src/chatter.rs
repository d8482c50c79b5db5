//! The chattering-order check of SPEC §2, at every Sequence the planner builds.
//!
//! In a sequence `p1, ..., pk` (a skill's pre-conditions, or the task's goal list), if
//! achieving a later `pj` runs a skill that falsifies an earlier `pi`, the robot achieves
//! `pi`, undoes it while achieving `pj`, achieves it again, and so on forever. The check
//! works on the planner's memoised [`Expansion`]: each ground condition knows every action
//! in its subtree, so a sequence costs one pass over its items' actions, with the items
//! indexed by condition (and first fixed argument) for long goal lists.
//!
//! Conflicts are collected per *source* sequence (a skill used with a thousand ground
//! instances is one sequence in the file) and reported once per pair of source atoms. The
//! fix is a stable topological order of the source positions under "the undoing atom comes
//! first", which keeps the author's order wherever it is free; when no order exists the
//! conflicts form a cycle and `chattering-cycle` is reported instead.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};

use policyc_ir::model::{ConditionId, EntityId, GoalKind, Model, PatternArg, SkillId, Task};
use policyc_syntax::{Code, Diagnostic, Edit, Fix, Severity, SourceMap, Span};

use crate::falsify::{falsifies_ref, undo_keys_ref};
use crate::plan::{ActionIdx, AtomIdx, Expansion, FastMap, MAX_DEPTH};
use crate::Options;

/// Sequences up to this length are checked pair by pair; longer ones through an index.
const SMALL_SEQUENCE: usize = 8;
/// Ground conflicts collected per sequence before the rest are ignored (they are all
/// reported through the same source-level pairs anyway).
const MAX_GROUND_CONFLICTS: usize = 1 << 16;

/// The outcome of the check for one task.
pub(crate) struct Checked {
    pub diagnostics: Vec<Diagnostic>,
    /// A conflict was found and `--allow chattering` was not given.
    pub has_errors: bool,
}

/// A ground conflict between source positions: achieving `undoer` undoes `undone`.
#[derive(Clone, Copy, Debug)]
struct Witness {
    undoer: AtomIdx,
    undone: AtomIdx,
}

/// Source-level conflicts of one sequence: `(undoer position, undone position)` → the first
/// ground witness. The undoer must come first.
type SourceConflicts = BTreeMap<(usize, usize), Witness>;

/// Which sequence of the source a set of conflicts belongs to.
#[derive(Clone, Copy)]
enum SequenceSource<'t> {
    /// The pre-conditions of a skill, positions = indices into `pre`.
    Pre(SkillId),
    /// The goal lines of the task, positions = goal lines in order.
    Goals(&'t Task),
}

/// One atom (or goal line) of a source sequence, as a fix moves it.
struct Position {
    /// Where labels point: the atom.
    atom_span: Span,
    /// What a fix replaces: the atom, or the whole goal line.
    edit_span: Span,
    /// The text that moves with it.
    text: String,
}

/// Run the check on every Sequence of the task's tree.
pub(crate) fn check(
    expansion: &Expansion<'_>,
    task: &Task,
    goal_atoms: &[AtomIdx],
    options: Options,
    sources: Option<&SourceMap>,
) -> Checked {
    let mut by_skill: BTreeMap<SkillId, SourceConflicts> = BTreeMap::new();
    let mut index = ConflictIndex::default();
    let mut conflicts = Vec::new();
    for action in 0..expansion.action_count() as ActionIdx {
        let pre = expansion.pre(action);
        if pre.len() < 2 || pre.iter().any(|&p| expansion.cond(p).failed) {
            continue;
        }
        let skill = expansion.action(action).skill;
        index.ground_conflicts(expansion, pre, &mut conflicts);
        for &(undoer, undone) in &conflicts {
            let witness = Witness { undoer: pre[undoer], undone: pre[undone] };
            by_skill.entry(skill).or_default().entry((undoer, undone)).or_insert(witness);
        }
    }

    let mut goal_conflicts = SourceConflicts::new();
    let line_of_goal = goal_lines(task);
    if goal_atoms.len() >= 2 && !goal_atoms.iter().any(|&g| expansion.cond(g).failed) {
        index.ground_conflicts(expansion, goal_atoms, &mut conflicts);
        for &(undoer, undone) in &conflicts {
            let (undoer_line, undone_line) = (line_of_goal[undoer], line_of_goal[undone]);
            // Two instances of one `for` line: only a later one undoing an earlier one chatters,
            // and no order of the lines can fix it (a self-loop, reported as a cycle).
            if undoer_line == undone_line && undoer < undone {
                continue;
            }
            let witness = Witness { undoer: goal_atoms[undoer], undone: goal_atoms[undone] };
            goal_conflicts.entry((undoer_line, undone_line)).or_insert(witness);
        }
    }

    let severity = if options.allow_chattering { Severity::Warning } else { Severity::Error };
    let mut diagnostics = Vec::new();
    for (skill, conflicts) in &by_skill {
        report(expansion, SequenceSource::Pre(*skill), conflicts, severity, sources, &mut diagnostics);
    }
    report(expansion, SequenceSource::Goals(task), &goal_conflicts, severity, sources, &mut diagnostics);
    let has_errors = diagnostics.iter().any(Diagnostic::is_error);
    Checked { diagnostics, has_errors }
}

/// The goal line (index among distinct goal spans, in order) of every goal.
fn goal_lines(task: &Task) -> Vec<usize> {
    let mut lines: FastMap<Span, usize> = FastMap::default();
    task.goals
        .iter()
        .map(|goal| {
            let next = lines.len();
            *lines.entry(goal.span).or_insert(next)
        })
        .collect()
}

/// Finds, for a sequence of ground atoms, every pair where achieving one undoes another.
/// Long sequences (goal lists) are indexed by condition and by (argument position, condition,
/// entity), as sorted vectors whose runs of equal keys are found through a hash map (one
/// look-up instead of a binary search per key), so an action only looks at the items it
/// could falsify.
#[derive(Default)]
struct ConflictIndex {
    /// By condition id: some item has this condition (most undo keys name none, and need no
    /// look-up).
    present: Vec<bool>,
    /// `(condition, item)`, sorted.
    by_condition: Vec<(ConditionId, u32)>,
    /// `(argument position, condition, entity, item)`, sorted. Built position by position, so
    /// a goal list written in entity order is already sorted.
    by_argument: Vec<(u32, ConditionId, EntityId, u32)>,
    /// Condition → its run in `by_condition`.
    condition_runs: FastMap<ConditionId, Run>,
    /// (position, condition, entity) → its run in `by_argument`.
    argument_runs: FastMap<(u32, ConditionId, EntityId), Run>,
}

/// `start..end` of a sorted vector of the [`ConflictIndex`].
#[derive(Clone, Copy)]
struct Run {
    start: u32,
    end: u32,
}

impl Run {
    fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
}

/// The runs of equal keys of a sorted vector, into `runs`.
fn runs<T, K: std::hash::Hash + Eq>(sorted: &[T], key: impl Fn(&T) -> K, runs: &mut FastMap<K, Run>) {
    runs.clear();
    runs.reserve(sorted.len());
    let mut start = 0;
    while let Some(first) = sorted.get(start) {
        let run_key = key(first);
        let mut end = start + 1;
        while sorted.get(end).is_some_and(|item| key(item) == run_key) {
            end += 1;
        }
        runs.insert(run_key, Run { start: start as u32, end: end as u32 });
        start = end;
    }
}

impl ConflictIndex {
    /// `(undoer, undone)` item indices, sorted, into `conflicts`, where an action in the
    /// undoer's subtree falsifies the undone item (identical atoms never conflict: one holding
    /// means both do).
    fn ground_conflicts(
        &mut self,
        expansion: &Expansion<'_>,
        items: &[AtomIdx],
        conflicts: &mut Vec<(usize, usize)>,
    ) {
        let model = expansion.model;
        conflicts.clear();
        if items.len() <= SMALL_SEQUENCE {
            for (undoer, &undoer_atom) in items.iter().enumerate() {
                for &action in expansion.actions_below(undoer_atom) {
                    let ground = expansion.action(action);
                    for (undone, &undone_atom) in items.iter().enumerate() {
                        if undone_atom != undoer_atom
                            && falsifies_ref(model, ground, expansion.atom(undone_atom))
                        {
                            conflicts.push((undoer, undone));
                        }
                    }
                }
            }
        } else {
            self.build(expansion, items);
            'items: for (undoer, &undoer_atom) in items.iter().enumerate() {
                for &action in expansion.actions_below(undoer_atom) {
                    let ground = expansion.action(action);
                    for (condition, fixed) in undo_keys_ref(model, ground) {
                        for undone in self.candidates(condition, fixed) {
                            let undone_atom = items[undone];
                            if undone_atom != undoer_atom
                                && falsifies_ref(model, ground, expansion.atom(undone_atom))
                            {
                                conflicts.push((undoer, undone));
                            }
                        }
                    }
                    if conflicts.len() >= MAX_GROUND_CONFLICTS {
                        break 'items;
                    }
                }
            }
        }
        conflicts.sort_unstable();
        conflicts.dedup();
    }

    fn build(&mut self, expansion: &Expansion<'_>, items: &[AtomIdx]) {
        // Unmark the previous sequence's conditions (cheaper than clearing by condition count
        // for every long pre-condition list).
        for &(condition, _) in &self.by_condition {
            self.present[condition.index()] = false;
        }
        self.by_condition.clear();
        self.by_argument.clear();
        let mut arity = 0;
        for (item, &atom) in items.iter().enumerate() {
            let ground = expansion.atom(atom);
            let condition = ground.condition.index();
            if condition >= self.present.len() {
                self.present.resize(condition + 1, false);
            }
            self.present[condition] = true;
            self.by_condition.push((ground.condition, item as u32));
            arity = arity.max(ground.args.len());
        }
        for position in 0..arity {
            for (item, &atom) in items.iter().enumerate() {
                let ground = expansion.atom(atom);
                if let Some(&entity) = ground.args.get(position) {
                    self.by_argument.push((position as u32, ground.condition, entity, item as u32));
                }
            }
        }
        self.by_condition.sort_unstable();
        self.by_argument.sort_unstable();
        runs(&self.by_condition, |&(c, _)| c, &mut self.condition_runs);
        runs(&self.by_argument, |&(p, c, e, _)| (p, c, e), &mut self.argument_runs);
    }

    /// The items an undo key may hit: a run of the index.
    fn candidates(&self, condition: ConditionId, fixed: Option<(usize, EntityId)>) -> CandidateItems<'_> {
        if !self.present.get(condition.index()).copied().unwrap_or(false) {
            return CandidateItems::Condition([].iter());
        }
        match fixed {
            Some((position, entity)) => {
                let key = (position as u32, condition, entity);
                let run = self.argument_runs.get(&key).map_or(0..0, |r| r.range());
                CandidateItems::Argument(self.by_argument[run].iter())
            }
            None => {
                let run = self.condition_runs.get(&condition).map_or(0..0, |r| r.range());
                CandidateItems::Condition(self.by_condition[run].iter())
            }
        }
    }
}

/// A range of one of the [`ConflictIndex`] vectors, iterated as item numbers.
enum CandidateItems<'i> {
    Condition(std::slice::Iter<'i, (ConditionId, u32)>),
    Argument(std::slice::Iter<'i, (u32, ConditionId, EntityId, u32)>),
}

impl Iterator for CandidateItems<'_> {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        match self {
            CandidateItems::Condition(range) => range.next().map(|&(_, item)| item as usize),
            CandidateItems::Argument(range) => range.next().map(|&(_, _, _, item)| item as usize),
        }
    }
}

/// Report the conflicts of one source sequence: `chattering-order` per backward pair when a
/// conflict-free order exists, else one `chattering-cycle`.
fn report(
    expansion: &Expansion<'_>,
    source: SequenceSource<'_>,
    conflicts: &SourceConflicts,
    severity: Severity,
    sources: Option<&SourceMap>,
    diagnostics: &mut Vec<Diagnostic>,
) {
    if !conflicts.keys().any(|&(undoer, undone)| undoer >= undone) {
        return;
    }
    let positions = positions(expansion.model, source, sources);
    match stable_topological_order(positions.len(), conflicts) {
        Some(order) => {
            for (&(undoer, undone), &witness) in
                conflicts.iter().filter(|((undoer, undone), _)| undoer > undone)
            {
                let diagnostic =
                    order_diagnostic(expansion, source, &positions, (undoer, undone), witness, &order);
                diagnostics.push(diagnostic.with_severity(severity));
            }
        }
        None => {
            let cycle = find_cycle(positions.len(), conflicts);
            if let Some(diagnostic) = cycle_diagnostic(expansion, source, &positions, conflicts, &cycle) {
                diagnostics.push(diagnostic.with_severity(severity));
            }
        }
    }
}

fn order_diagnostic(
    expansion: &Expansion<'_>,
    source: SequenceSource<'_>,
    positions: &[Position],
    (undoer, undone): (usize, usize),
    witness: Witness,
    order: &[usize],
) -> Diagnostic {
    let model = expansion.model;
    let later = expansion.atom_name(witness.undoer);
    let earlier = expansion.atom_name(witness.undone);
    let (chain, culprit) = chain_text(expansion, witness);
    let (message, help, fix_message) = match source {
        SequenceSource::Pre(skill) => {
            let skill = model.skill(skill);
            let atoms: Vec<&str> = order.iter().map(|&p| positions[p].text.as_str()).collect();
            (
                format!(
                    "achieving `{later}` runs `{culprit}`, which undoes `{earlier}`, an earlier pre-condition of `{}`: the robot would chatter",
                    skill.name
                ),
                format!("write 'pre {}'", atoms.join(", ")),
                format!("reorder the pre-conditions of `{}`", skill.name),
            )
        }
        SequenceSource::Goals(task) => {
            let lines: Vec<String> = order.iter().map(|&p| format!("'{}'", positions[p].text)).collect();
            (
                format!("achieving goal `{later}` runs `{culprit}`, which undoes the earlier goal `{earlier}`: the robot would chatter"),
                format!("write the goals in this order: {}", lines.join(", ")),
                format!("reorder the goals of `{}`", task.name),
            )
        }
    };
    Diagnostic::new(Code::ChatteringOrder, message, positions[undoer].atom_span)
        .with_primary_message(format!("achieving this undoes `{earlier}`"))
        .with_label(positions[undone].atom_span, format!("undone by `{culprit}`"))
        .with_note(chain)
        .with_help(help)
        .with_fix(Fix { message: fix_message, edits: reorder_edits(positions, order) })
}

fn cycle_diagnostic(
    expansion: &Expansion<'_>,
    source: SequenceSource<'_>,
    positions: &[Position],
    conflicts: &SourceConflicts,
    cycle: &[(usize, usize)],
) -> Option<Diagnostic> {
    let model = expansion.model;
    let &(first_undoer, _) = cycle.first()?;
    let what = match source {
        SequenceSource::Pre(skill) => format!("the pre-conditions of `{}`", model.skill(skill).name),
        SequenceSource::Goals(task) => format!("the goals of `{}`", task.name),
    };
    let names: Vec<String> = cycle
        .iter()
        .filter_map(|edge| conflicts.get(edge))
        .map(|w| format!("`{}`", expansion.atom_name(w.undoer)))
        .collect();
    let mut diagnostic = Diagnostic::new(
        Code::ChatteringCycle,
        format!("no order of {what} avoids chattering: achieving {} undo each other", names.join(", ")),
        positions[first_undoer].atom_span,
    )
    .with_help(
        "no reordering helps: change the skills' `del` effects or split the sequence into separate tasks",
    );
    for (index, edge) in cycle.iter().enumerate() {
        let Some(&witness) = conflicts.get(edge) else {
            continue;
        };
        let (chain, culprit) = chain_text(expansion, witness);
        let undone = expansion.atom_name(witness.undone);
        let message = format!("achieving this undoes `{undone}` (by `{culprit}`)");
        diagnostic = if index == 0 {
            diagnostic.with_primary_message(message)
        } else {
            diagnostic.with_label(positions[edge.0].atom_span, message)
        };
        diagnostic = diagnostic.with_note(chain);
    }
    Some(diagnostic)
}

/// Each position's atom (or goal line) with the text a fix moves, from the source when given.
fn positions(model: &Model, source: SequenceSource<'_>, sources: Option<&SourceMap>) -> Vec<Position> {
    let slice =
        |span: Span| sources.map(|s| s.slice(span)).filter(|text| !text.is_empty()).map(str::to_string);
    match source {
        SequenceSource::Pre(skill_id) => {
            let skill = model.skill(skill_id);
            skill
                .pre
                .iter()
                .map(|pattern| {
                    let text = slice(pattern.span).unwrap_or_else(|| {
                        let args: Vec<&str> = pattern
                            .args
                            .iter()
                            .map(|arg| match *arg {
                                PatternArg::Param(i) => skill.params.get(i).map_or("?", |p| p.name.as_str()),
                                PatternArg::Entity(e) => model.entity(e).name.as_str(),
                                PatternArg::Wildcard => "_",
                            })
                            .collect();
                        let name = &model.condition(pattern.condition).name;
                        if args.is_empty() {
                            name.clone()
                        } else {
                            format!("{name}({})", args.join(", "))
                        }
                    });
                    Position { atom_span: pattern.span, edit_span: pattern.span, text }
                })
                .collect()
        }
        SequenceSource::Goals(task) => {
            let mut lines: Vec<Position> = Vec::new();
            for goal in &task.goals {
                if lines.iter().any(|line| line.edit_span == goal.span) {
                    continue;
                }
                let text = slice(goal.span).unwrap_or_else(|| {
                    let keyword = match goal.kind {
                        GoalKind::Always => "always",
                        GoalKind::Achieve => "goal",
                    };
                    format!("{keyword} {}", model.atom_name(&goal.atom))
                });
                lines.push(Position { atom_span: goal.atom_span, edit_span: goal.span, text });
            }
            lines
        }
    }
}

/// Replace each position's text by the text of the position that moves there.
fn reorder_edits(positions: &[Position], order: &[usize]) -> Vec<Edit> {
    order
        .iter()
        .enumerate()
        .filter(|(slot, moved)| *slot != **moved)
        .map(|(slot, &moved)| Edit {
            span: positions[slot].edit_span,
            replacement: positions[moved].text.clone(),
        })
        .collect()
}

/// The order of `0..count` where every undoer comes before what it undoes, choosing the
/// smallest free position first (so the author's order is kept wherever it is free).
/// `None` when the constraints form a cycle.
fn stable_topological_order(count: usize, conflicts: &SourceConflicts) -> Option<Vec<usize>> {
    let mut in_degree = vec![0usize; count];
    let mut successors: Vec<Vec<usize>> = vec![Vec::new(); count];
    for &(undoer, undone) in conflicts.keys() {
        if undoer < count && undone < count {
            in_degree[undone] += 1;
            successors[undoer].push(undone);
        }
    }
    let mut ready: BinaryHeap<Reverse<usize>> =
        (0..count).filter(|&p| in_degree[p] == 0).map(Reverse).collect();
    let mut order = Vec::with_capacity(count);
    while let Some(Reverse(position)) = ready.pop() {
        order.push(position);
        for &next in &successors[position] {
            in_degree[next] -= 1;
            if in_degree[next] == 0 {
                ready.push(Reverse(next));
            }
        }
    }
    (order.len() == count).then_some(order)
}

/// One cycle of conflicts, as edges `(undoer, undone)` in the order they chain
/// (each edge's undone is the next edge's undoer). Empty if there is none.
fn find_cycle(count: usize, conflicts: &SourceConflicts) -> Vec<(usize, usize)> {
    // Positions left after peeling every position with no remaining predecessor all sit on
    // or behind a cycle, so walking predecessors from one of them must repeat a position.
    let mut alive = vec![true; count];
    loop {
        let removable: Vec<usize> = (0..count)
            .filter(|&p| alive[p] && !conflicts.keys().any(|&(u, d)| d == p && u < count && alive[u]))
            .collect();
        if removable.is_empty() {
            break;
        }
        for p in removable {
            alive[p] = false;
        }
    }
    let Some(start) = (0..count).find(|&p| alive[p]) else {
        return Vec::new();
    };
    let mut walk = vec![start];
    for _ in 0..=count {
        let Some(&current) = walk.last() else {
            break;
        };
        let Some(&(predecessor, _)) = conflicts.keys().find(|&&(u, d)| d == current && u < count && alive[u])
        else {
            break;
        };
        if let Some(repeat) = walk.iter().position(|&p| p == predecessor) {
            // walk[i + 1] undoes walk[i], and `predecessor` (= walk[repeat]) undoes the last.
            let last = walk.len() - 1;
            let mut cycle = vec![(predecessor, walk[last])];
            for i in (repeat..last).rev() {
                cycle.push((walk[i + 1], walk[i]));
            }
            return rotate_to_smallest(cycle);
        }
        walk.push(predecessor);
    }
    Vec::new()
}

/// Rotate a chained cycle so it starts at the edge whose undoer comes first in the source.
fn rotate_to_smallest(mut cycle: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    if let Some(start) = cycle.iter().enumerate().min_by_key(|(_, edge)| edge.0).map(|(i, _)| i) {
        cycle.rotate_left(start);
    }
    cycle
}

/// `InHand(cube) ← Pick(cube) ← RobotAt(cube) ← MoveTo(cube) falsifies RobotAt(delivery)`,
/// and the name of the action at its end.
fn chain_text(expansion: &Expansion<'_>, witness: Witness) -> (String, String) {
    let model = expansion.model;
    let undone = expansion.atom(witness.undone);
    let undoes = |action: ActionIdx| falsifies_ref(model, expansion.action(action), undone);
    let mut parts = vec![expansion.atom_name(witness.undoer)];
    let mut condition = witness.undoer;
    let mut culprit = None;
    // Each step goes one condition deeper, so the walk is bounded by the expansion depth.
    for _ in 0..=MAX_DEPTH {
        let achievers = expansion.achievers(condition);
        if let Some(&action) = achievers.iter().find(|&&a| undoes(a)) {
            parts.push(expansion.action_name(action));
            culprit = Some(action);
            break;
        }
        let next = achievers.iter().find_map(|&action| {
            expansion
                .pre(action)
                .iter()
                .find(|&&pre| expansion.actions_below(pre).iter().any(|&a| undoes(a)))
                .map(|&pre| (action, pre))
        });
        let Some((action, pre)) = next else {
            break;
        };
        parts.push(expansion.action_name(action));
        parts.push(expansion.atom_name(pre));
        condition = pre;
    }
    let culprit = culprit.map_or_else(|| "?".to_string(), |a| expansion.action_name(a));
    (format!("{} falsifies {}", parts.join(" ← "), expansion.atom_name(witness.undone)), culprit)
}
