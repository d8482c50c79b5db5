//! BT → fault-tolerant FSM (SPEC §3.2) and BT → sequential FSM (§3.3).
//!
//! The steps are the nominal plan; the SELECTOR's guards are the BT's own reach formulas
//! ([`super::reach`]), so the SELECTOR picks exactly the action the BT would tick; connected
//! states come from the subtrees of `always` goals, alternatives from second and later
//! achievers of a Fallback.

use crate::HashMap;

use crate::bt::{Bt, NodeId, NodeKind};
use crate::fsm::{
    Formula, Fsm, FsmFlavor, GuardId, GuardRole, Guards, NominalPlan, Outcome, State, StateId, StateKind,
    Transition, Trigger, WithGiveUps,
};
use crate::model::{GoalKind, GroundAction, GroundAtom, Model, PatternArg};

use super::names::{NameKeys, NameUses, Word};
use super::reach::ReachFormulas;
use super::simulate::nominal_plan;

/// The Action node a Fallback child runs last: the child itself, or a Sequence's last child.
fn body_action(bt: &Bt, child: NodeId) -> Option<NodeId> {
    let node = bt.node(child);
    match node.kind {
        NodeKind::Action(_) => Some(child),
        NodeKind::Sequence => {
            let last = *node.children.last()?;
            matches!(bt.node(last).kind, NodeKind::Action(_)).then_some(last)
        }
        _ => None,
    }
}

fn action_of(bt: &Bt, node: NodeId) -> Option<&GroundAction> {
    match &bt.node(node).kind {
        NodeKind::Action(action) => Some(action),
        _ => None,
    }
}

/// Builds states with unique names.
struct StateTable<'a> {
    bt: &'a Bt,
    model: &'a Model,
    states: Vec<State>,
    /// Uses of each base name so far, keyed without building the name twice.
    name_uses: NameUses,
    keys: NameKeys<'a>,
}

impl<'a> StateTable<'a> {
    /// A table for at most `capacity` states (reserved up front: they are large).
    fn new(bt: &'a Bt, model: &'a Model, keys: NameKeys<'a>, capacity: usize) -> StateTable<'a> {
        StateTable {
            bt,
            model,
            states: Vec::with_capacity(capacity),
            name_uses: NameUses::with_capacity(capacity),
            keys,
        }
    }

    fn add(&mut self, kind: StateKind, bt_node: NodeId) -> StateId {
        let (base, key) = match kind.action() {
            Some(action) => (self.model.action_name(action), self.keys.action(action)),
            None => {
                let (word, text) = match kind {
                    StateKind::Selector => (Word::SelectorName, "SELECTOR"),
                    StateKind::Failure => (Word::FailureName, "FAILURE"),
                    _ => (Word::SuccessName, "SUCCESS"),
                };
                (text.to_string(), self.keys.word(word))
            }
        };
        let name = match self.name_uses.record(key) {
            Some(count) => format!("{base}#{count}"),
            None => base,
        };
        let span = self.bt.nodes.get(bt_node.index()).map(|n| n.span).unwrap_or_default();
        self.states.push(State { name, kind, bt_node, span });
        StateId(self.states.len() as u32 - 1)
    }
}

/// The alternatives of `action` when it is a Fallback's primary achiever (the Fallback's later
/// achievers), else none. Found from the node up (its Fallback is its parent, or its parent
/// Sequence's parent), so no pass over the whole tree is needed.
fn alternatives_of(bt: &Bt, action: NodeId) -> Vec<NodeId> {
    let Some(parent) = bt.node(action).parent else {
        return Vec::new();
    };
    let fallback = match bt.node(parent).kind {
        NodeKind::Fallback => Some(parent),
        NodeKind::Sequence => bt.node(parent).parent.filter(|&g| bt.node(g).kind == NodeKind::Fallback),
        _ => None,
    };
    let Some(fallback) = fallback else {
        return Vec::new();
    };
    let mut achievers = bt.node(fallback).children.iter().filter_map(|&c| body_action(bt, c));
    if achievers.next() != Some(action) {
        return Vec::new();
    }
    achievers.collect()
}

/// Where a state's Success and Failure lead, before alternatives are wired in.
struct PendingState {
    id: StateId,
    on_success: StateId,
}

/// Whether some valuation makes `guard` true: decided by enumeration when it reads at most 16
/// conditions, assumed otherwise (an extra recovery state is harmless, a missing one is not).
fn maybe_satisfiable(guards: &Guards, guard: GuardId) -> bool {
    if guard == Guards::FALSE {
        return false;
    }
    if matches!(guards.formula(guard), Formula::Const(true) | Formula::Atom(_) | Formula::Not(_)) {
        return true;
    }
    let atoms: Vec<_> = guards.atoms(guard).into_iter().collect();
    let give_ups: Vec<_> = guards.give_ups(guard).into_iter().collect();
    let leaves = atoms.len() + give_ups.len();
    if leaves > 16 {
        return true;
    }
    (0..1u32 << leaves).any(|bits| {
        let mut valuation = WithGiveUps(
            |atom: &GroundAtom| atoms.iter().position(|a| a == atom).is_some_and(|i| bits >> i & 1 == 1),
            |action: &GroundAction| {
                give_ups.iter().position(|a| a == action).is_some_and(|i| bits >> (atoms.len() + i) & 1 == 1)
            },
        );
        guards.holds(guard, &mut valuation)
    })
}

/// Whether running `action` (its `del`, then its `post`, an `exclusive` post falsifying its
/// siblings: SPEC §1) leaves `atom` false when it was true.
fn falsifies(model: &Model, action: &GroundAction, atom: &GroundAtom) -> bool {
    let Some(skill) = model.skills.get(action.skill.index()) else {
        return false;
    };
    let posts: Vec<GroundAtom> =
        skill.post.iter().filter_map(|pattern| model.maybe_instantiate(pattern, &action.args)).collect();
    if posts.contains(atom) {
        return false;
    }
    let deleted = skill.del.iter().any(|pattern| {
        pattern.condition == atom.condition
            && pattern.args.len() == atom.args.len()
            && pattern.args.iter().zip(&atom.args).all(|(arg, entity)| match *arg {
                PatternArg::Param(i) => action.args.get(i) == Some(entity),
                PatternArg::Entity(e) => e == *entity,
                PatternArg::Wildcard => true,
            })
    });
    let exclusive = model.conditions.get(atom.condition.index()).is_some_and(|c| c.exclusive);
    deleted || (exclusive && posts.iter().any(|post| post.condition == atom.condition))
}

/// Where the last nominal step's Success leads: straight to SUCCESS unless the step can undo
/// an `always` goal (the nominal simulation keeps those true, so the plan cannot show it);
/// then to SELECTOR, which re-checks every goal and preempts into the connected state that
/// restores the `always` goal. (A plan cut short by chattering still ends at SUCCESS: README
/// "Where BT and FSM differ by design".)
fn last_step_ends_task(bt: &Bt, model: &Model, plan: &NominalPlan) -> bool {
    let Some(&last) = plan.steps.last() else {
        return true;
    };
    let Some(action) = action_of(bt, last) else {
        return true;
    };
    !bt.goals.iter().any(|goal| goal.kind == GoalKind::Always && falsifies(model, action, &goal.atom))
}

/// Lower a BT to the fault-tolerant FSM of SPEC §3.2.
pub fn lower_fsm(bt: &Bt, model: &Model) -> Fsm {
    let plan = nominal_plan(bt, model);
    lower_fsm_with_plan(bt, model, plan)
}

/// [`lower_fsm`] with a nominal plan computed elsewhere (tests corrupt or inspect it).
pub fn lower_fsm_with_plan(bt: &Bt, model: &Model, plan: NominalPlan) -> Fsm {
    lower_fsm_with_keys(bt, model, plan, NameKeys::new(model))
}

/// [`lower_fsm_with_plan`] with name classes computed once for several lowerings.
pub(crate) fn lower_fsm_with_keys(bt: &Bt, model: &Model, plan: NominalPlan, keys: NameKeys) -> Fsm {
    let mut reach = ReachFormulas::of_bt(bt, model);
    // "The BT would tick this action": its reach, and for a skill with `retry` that it has not
    // given up (a node that gave up fails at once and the tick goes on past it).
    let mut tick_guard = reach.reach.clone();
    for (index, node) in bt.nodes.iter().enumerate() {
        if matches!(node.kind, NodeKind::Action(_)) && reach.gave_up[index] != Guards::FALSE {
            let not_given_up = reach.guards.not(reach.gave_up[index]);
            tick_guard[index] = reach.guards.and(reach.reach[index], not_given_up);
        }
    }
    // Where a given-up skill stays given up: wherever the BT still reaches one of its nodes.
    let mut scopes: std::collections::BTreeMap<GroundAction, GuardId> = std::collections::BTreeMap::new();
    for (index, node) in bt.nodes.iter().enumerate() {
        if let NodeKind::Action(action) = &node.kind {
            if reach.gave_up[index] != Guards::FALSE {
                let previous = scopes.get(action).copied().unwrap_or(Guards::FALSE);
                let scope = reach.guards.or(previous, reach.reach[index]);
                scopes.insert(action.clone(), scope);
            }
        }
    }
    let give_up_scopes: Vec<(GroundAction, GuardId)> = scopes.into_iter().collect();
    // Steps, a few alternatives, recovery and connected states, SELECTOR and SUCCESS.
    let mut table = StateTable::new(bt, model, keys, plan.steps.len() + plan.steps.len() / 4 + 16);
    if bt.is_empty() {
        let guards = Guards::new();
        let selector = table.add(StateKind::Selector, NodeId(0));
        return Fsm {
            task: bt.task.clone(),
            flavor: FsmFlavor::FaultTolerant,
            states: table.states,
            transitions: Vec::new(),
            guards,
            initial: selector,
            plan,
            give_up_scopes: Vec::new(),
        };
    }

    // States, in output order: each step followed by its alternatives, then connected states.
    let mut steps: Vec<StateId> = Vec::new();
    let mut alternative_chain: HashMap<StateId, Vec<StateId>> = HashMap::default();
    let add_with_alternatives = |table: &mut StateTable,
                                 alternative_chain: &mut HashMap<StateId, Vec<StateId>>,
                                 kind: StateKind,
                                 node: NodeId|
     -> StateId {
        let id = table.add(kind, node);
        let mut chain = Vec::new();
        let mut primary = id;
        for alternative in alternatives_of(bt, node) {
            let Some(action) = action_of(bt, alternative) else { continue };
            let alt = table.add(StateKind::Alternative { action: action.clone(), primary }, alternative);
            chain.push(alt);
            primary = alt;
        }
        if !chain.is_empty() {
            alternative_chain.insert(id, chain);
        }
        id
    };
    for (index, &node) in plan.steps.iter().enumerate() {
        let Some(action) = action_of(bt, node) else { continue };
        let id = add_with_alternatives(
            &mut table,
            &mut alternative_chain,
            StateKind::Step { action: action.clone(), index },
            node,
        );
        steps.push(id);
    }
    // Recovery steps: actions the BT can tick that the nominal run never reached (a chattering
    // plan, or a pre-condition made true as a side effect). Without them the SELECTOR could not
    // resume where the BT would; with a complete plan there are none.
    let recovery_from = steps.len();
    // BT nodes that already have a state (or are run by connected states): one flag per node.
    let mut covered = vec![false; bt.len()];
    fn cover(covered: &mut [bool], node: NodeId) {
        if let Some(flag) = covered.get_mut(node.index()) {
            *flag = true;
        }
    }
    plan.steps.iter().for_each(|&node| cover(&mut covered, node));
    for goal in bt.goals.iter().filter(|g| g.kind == GoalKind::Always) {
        bt.descendants(goal.subtree).into_iter().for_each(|node| cover(&mut covered, node));
    }
    // A state's alternatives (its Fallback's later achievers) run from that state. Only a
    // primary that has a state covers them: when the BT can never reach the primary (fuzzing
    // found a pre-condition's Fallback whose first achiever needs a condition that an earlier
    // branch already tests false), a later achiever the BT does tick is a step of its own.
    let cover_alternatives = |covered: &mut [bool],
                              chains: &HashMap<StateId, Vec<StateId>>,
                              table: &StateTable,
                              state: StateId| {
        for &alt in chains.get(&state).map(Vec::as_slice).unwrap_or(&[]) {
            cover(covered, table.states[alt.index()].bt_node);
        }
    };
    for &step in &steps {
        cover_alternatives(&mut covered, &alternative_chain, &table, step);
    }
    for (index, node) in bt.nodes.iter().enumerate() {
        let id = NodeId(index as u32);
        let NodeKind::Action(action) = &node.kind else { continue };
        if covered[index] {
            continue;
        }
        if !maybe_satisfiable(&reach.guards, reach.reach_of(id)) {
            continue;
        }
        let kind = StateKind::Step { action: action.clone(), index: steps.len() };
        let state = add_with_alternatives(&mut table, &mut alternative_chain, kind, id);
        // Its alternatives come after it in pre-order: covered in time.
        cover_alternatives(&mut covered, &alternative_chain, &table, state);
        steps.push(state);
    }
    // Connected states: the reachable actions of each `always` goal's subtree, in goal order.
    let mut connected: Vec<(StateId, usize)> = Vec::new();
    let always_goals = bt.goals.iter().filter(|g| g.kind == GoalKind::Always);
    for (priority, goal) in always_goals.enumerate() {
        for node in bt.descendants(goal.subtree) {
            let Some(action) = action_of(bt, node) else { continue };
            if reach.reach_of(node) == Guards::FALSE {
                continue;
            }
            let kind = StateKind::Connected { action: action.clone(), goal: goal.atom.clone(), priority };
            let id = add_with_alternatives(&mut table, &mut alternative_chain, kind, node);
            connected.push((id, priority));
        }
    }
    let selector = table.add(StateKind::Selector, Bt::ROOT);
    let success = table.add(StateKind::Success, Bt::ROOT);
    let give_up_guard = reach.gave_up[Bt::ROOT.index()];
    let failure = (give_up_guard != Guards::FALSE).then(|| table.add(StateKind::Failure, Bt::ROOT));
    let states = table.states;

    // Where each runnable state's Success leads.
    let last_to_success = last_step_ends_task(bt, model, &plan);
    let mut pending: Vec<PendingState> = Vec::new();
    for (i, &step) in steps.iter().enumerate() {
        let on_success = if i >= recovery_from {
            selector
        } else if i + 1 < recovery_from {
            steps[i + 1]
        } else if last_to_success {
            success
        } else {
            selector
        };
        pending.push(PendingState { id: step, on_success });
    }
    for &(id, _) in &connected {
        pending.push(PendingState { id, on_success: selector });
    }

    let ReachFormulas { guards, success: success_of_node, .. } = reach;
    let reach_of_node = tick_guard;
    let root_span = bt.node(Bt::ROOT).span;
    let state_priority = |id: StateId| -> Option<usize> {
        match states[id.index()].kind {
            StateKind::Connected { priority, .. } => Some(priority),
            _ => None,
        }
    };
    // Every runner (a pending state or one of its alternatives) has its preemptions and three
    // outcome transitions; the SELECTOR its preemptions, Running, Done and one per step.
    let runner_count: usize =
        pending.iter().map(|entry| 1 + alternative_chain.get(&entry.id).map_or(0, Vec::len)).sum();
    let mut transitions: Vec<Transition> =
        Vec::with_capacity((runner_count + 1) * (connected.len() + 3) + steps.len());
    let preemptions_from = |source: StateId, transitions: &mut Vec<Transition>| {
        let own = state_priority(source);
        for &(target, priority) in &connected {
            if own.is_some_and(|own| priority >= own) {
                continue;
            }
            let node = states[target.index()].bt_node;
            transitions.push(Transition {
                source,
                target,
                trigger: Trigger::Guard { guard: reach_of_node[node.index()], role: GuardRole::Preempt },
                bt_node: node,
                span: states[target.index()].span,
            });
        }
    };
    let outcome = |source: StateId, target: StateId, outcome: Outcome| {
        let state = &states[source.index()];
        Transition {
            source,
            target,
            trigger: Trigger::Outcome(outcome),
            bt_node: state.bt_node,
            span: state.span,
        }
    };
    for entry in &pending {
        let chain = alternative_chain.get(&entry.id).map(Vec::as_slice).unwrap_or(&[]);
        // The state, then its alternatives: each one's Failure runs the next.
        let runners = std::iter::once(entry.id).chain(chain.iter().copied());
        let next_runners = chain.iter().copied().map(Some).chain(std::iter::once(None));
        for (runner, next) in runners.zip(next_runners) {
            preemptions_from(runner, &mut transitions);
            transitions.push(outcome(runner, runner, Outcome::Running));
            transitions.push(outcome(runner, entry.on_success, Outcome::Success));
            transitions.push(outcome(runner, next.unwrap_or(selector), Outcome::Failure));
        }
    }
    preemptions_from(selector, &mut transitions);
    transitions.push(outcome(selector, selector, Outcome::Running));
    transitions.push(Transition {
        source: selector,
        target: success,
        trigger: Trigger::Guard { guard: success_of_node[Bt::ROOT.index()], role: GuardRole::Done },
        bt_node: Bt::ROOT,
        span: root_span,
    });
    if let Some(failure) = failure {
        transitions.push(Transition {
            source: selector,
            target: failure,
            trigger: Trigger::Guard { guard: give_up_guard, role: GuardRole::GiveUp },
            bt_node: Bt::ROOT,
            span: root_span,
        });
    }
    // Every action the BT can tick is a SELECTOR target: each step, then those of its
    // alternatives the BT can reach on a tick (a later achiever whose pre-conditions hold when
    // the primary's do not; with the same pre-conditions as the primary it is never reached).
    for &step in &steps {
        let chain = alternative_chain.get(&step).map(Vec::as_slice).unwrap_or(&[]);
        for (position, &target) in std::iter::once(&step).chain(chain).enumerate() {
            let node = states[target.index()].bt_node;
            let guard = reach_of_node[node.index()];
            if position > 0 && !maybe_satisfiable(&guards, guard) {
                continue;
            }
            transitions.push(Transition {
                source: selector,
                target,
                trigger: Trigger::Guard { guard, role: GuardRole::Select },
                bt_node: node,
                span: states[target.index()].span,
            });
        }
    }
    // Group by source, keeping each source's check order (a stable sort). They are built in
    // source order already (states are numbered in the order their transitions are added).
    if !transitions.is_sorted_by_key(|t| t.source) {
        transitions.sort_by_key(|t| t.source);
    }

    Fsm {
        task: bt.task.clone(),
        flavor: FsmFlavor::FaultTolerant,
        states,
        transitions,
        guards,
        initial: selector,
        plan,
        give_up_scopes,
    }
}

/// Lower a BT to the sequential FSM of SPEC §3.3: the nominal plan's steps and SUCCESS, each
/// step's `Success` leading to the next. Running stays in the state; any other outcome ends
/// the run (there is no transition for it).
pub fn lower_seq_fsm(bt: &Bt, model: &Model) -> Fsm {
    lower_seq_fsm_with_plan(bt, model, nominal_plan(bt, model))
}

/// [`lower_seq_fsm`] with a nominal plan computed elsewhere (the metrics lower both FSMs from
/// one simulation).
pub(crate) fn lower_seq_fsm_with_plan(bt: &Bt, model: &Model, plan: NominalPlan) -> Fsm {
    lower_seq_fsm_with_keys(bt, model, plan, NameKeys::new(model))
}

/// [`lower_seq_fsm_with_plan`] with name classes computed once for several lowerings.
pub(crate) fn lower_seq_fsm_with_keys(bt: &Bt, model: &Model, plan: NominalPlan, keys: NameKeys) -> Fsm {
    let mut table = StateTable::new(bt, model, keys, plan.steps.len() + 1);
    let mut steps = Vec::with_capacity(plan.steps.len());
    for (index, &node) in plan.steps.iter().enumerate() {
        let Some(action) = action_of(bt, node) else { continue };
        steps.push(table.add(StateKind::Step { action: action.clone(), index }, node));
    }
    let root = if bt.is_empty() { NodeId(0) } else { Bt::ROOT };
    let success = table.add(StateKind::Success, root);
    let states = table.states;
    let mut transitions = Vec::with_capacity(steps.len());
    for (i, &step) in steps.iter().enumerate() {
        let state = &states[step.index()];
        transitions.push(Transition {
            source: step,
            target: steps.get(i + 1).copied().unwrap_or(success),
            trigger: Trigger::Outcome(Outcome::Success),
            bt_node: state.bt_node,
            span: state.span,
        });
    }
    let initial = steps.first().copied().unwrap_or(success);
    Fsm {
        task: bt.task.clone(),
        flavor: FsmFlavor::Sequential,
        states,
        transitions,
        guards: Guards::new(),
        initial,
        plan,
        give_up_scopes: Vec::new(),
    }
}
