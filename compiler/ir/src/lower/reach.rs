//! The formulas behind the SELECTOR's guards: for every BT node, when a memoryless tick in which
//! every action returns Running reaches it, and when it returns Success or Failure.
//!
//! reach(root) = true; in a Sequence, reach(child i+1) = reach(child i) ∧ S(child i); in a
//! Fallback, reach(child i+1) = reach(child i) ∧ F(child i). A Condition c has S = c, F = ¬c;
//! an Action has S = F = false (it is Running) — except a skill with `retry` that gave up,
//! which fails on every tick of its activation: F = gave_up(a) (README "Retry, backoff,
//! timeout"). So "the BT would tick action a now" is reach(a) (∧ ¬gave_up(a) for a skill with
//! `retry`), "every goal holds" is S(root), and "the root fails for good" is G(root): the
//! failure that reaches the root comes from a skill that gave up. G(leaf) = gave_up(a) for an
//! action with `retry`, false otherwise; a Sequence fails for good when a child does after the
//! earlier ones succeeded; a Fallback when every earlier child failed and its last child fails
//! for good (the last failure is what the Fallback returns).

use crate::bt::{Bt, NodeId, NodeKind};
use crate::fsm::{GuardId, Guards};
use crate::model::Model;

/// reach/S/F of every node, in one guard arena.
pub struct ReachFormulas {
    pub guards: Guards,
    pub reach: Vec<GuardId>,
    pub success: Vec<GuardId>,
    pub failure: Vec<GuardId>,
    /// G: the node fails because a skill with `retry` gave up (FALSE everywhere without `retry`).
    pub gave_up: Vec<GuardId>,
    /// Whether any action of the tree has `retry`.
    pub has_retry: bool,
}

impl ReachFormulas {
    pub fn of_bt(bt: &Bt, model: &Model) -> ReachFormulas {
        let n = bt.len();
        // About one formula per node (shared prefixes): reserved up front.
        let mut guards = Guards::with_capacity(n + n / 4);
        let mut success = vec![Guards::FALSE; n];
        let mut failure = vec![Guards::FALSE; n];
        let mut gave_up = vec![Guards::FALSE; n];
        let mut has_retry = false;
        // Children come after their parent in pre-order, so a reverse walk is a post-order.
        for index in (0..n).rev() {
            let node = &bt.nodes[index];
            let (s, f) = match &node.kind {
                NodeKind::Condition(atom) => {
                    let c = guards.atom(atom);
                    (c, guards.not(c))
                }
                NodeKind::Action(action) => {
                    if model.skills.get(action.skill.index()).is_some_and(|s| s.decorators.has_retry()) {
                        has_retry = true;
                        let g = guards.gave_up(action);
                        gave_up[index] = g;
                        (Guards::FALSE, g)
                    } else {
                        (Guards::FALSE, Guards::FALSE)
                    }
                }
                NodeKind::Sequence | NodeKind::Fallback => {
                    let is_sequence = node.kind == NodeKind::Sequence;
                    // `prefix`: every earlier child continued; `stop`: some child stopped it.
                    let mut prefix = Guards::TRUE;
                    let mut stopped = Guards::FALSE;
                    let mut final_failure = Guards::FALSE;
                    let last = node.children.len().saturating_sub(1);
                    for (position, child) in node.children.iter().enumerate() {
                        let (cs, cf) = (success[child.index()], failure[child.index()]);
                        let (continues, stops) = if is_sequence { (cs, cf) } else { (cf, cs) };
                        let cg = gave_up[child.index()];
                        if cg != Guards::FALSE && (is_sequence || position == last) {
                            let here = guards.and(prefix, cg);
                            final_failure = guards.or(final_failure, here);
                        }
                        let stops_here = guards.and(prefix, stops);
                        stopped = guards.or(stopped, stops_here);
                        prefix = guards.and(prefix, continues);
                    }
                    gave_up[index] = final_failure;
                    // Past the last child the node returns the continuing status.
                    if is_sequence {
                        (prefix, stopped)
                    } else {
                        (stopped, prefix)
                    }
                }
            };
            success[index] = s;
            failure[index] = f;
        }
        let mut reach = vec![Guards::FALSE; n];
        if n > 0 {
            reach[0] = Guards::TRUE;
        }
        for index in 0..n {
            let node = &bt.nodes[index];
            let is_sequence = match node.kind {
                NodeKind::Sequence => true,
                NodeKind::Fallback => false,
                _ => continue,
            };
            let mut current = reach[index];
            for child in &node.children {
                reach[child.index()] = current;
                let continues = if is_sequence { success[child.index()] } else { failure[child.index()] };
                current = guards.and(current, continues);
            }
        }
        ReachFormulas { guards, reach, success, failure, gave_up, has_retry }
    }

    pub fn reach_of(&self, node: NodeId) -> GuardId {
        self.reach[node.index()]
    }
}
