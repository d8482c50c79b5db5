//! The formulas behind the SELECTOR's guards: for every BT node, when a memoryless tick in which
//! every action returns Running reaches it, and when it returns Success or Failure.
//!
//! reach(root) = true; in a Sequence, reach(child i+1) = reach(child i) ∧ S(child i); in a
//! Fallback, reach(child i+1) = reach(child i) ∧ F(child i). A Condition c has S = c, F = ¬c;
//! an Action has S = F = false (it is Running). So "the BT would tick action a now" is
//! reach(a), and "every goal holds" is S(root).

use crate::bt::{Bt, NodeId, NodeKind};
use crate::fsm::{GuardId, Guards};

/// reach/S/F of every node, in one guard arena.
pub struct ReachFormulas {
    pub guards: Guards,
    pub reach: Vec<GuardId>,
    pub success: Vec<GuardId>,
    pub failure: Vec<GuardId>,
}

impl ReachFormulas {
    pub fn of_bt(bt: &Bt) -> ReachFormulas {
        let n = bt.len();
        // About one formula per node (shared prefixes): reserved up front.
        let mut guards = Guards::with_capacity(n + n / 4);
        let mut success = vec![Guards::FALSE; n];
        let mut failure = vec![Guards::FALSE; n];
        // Children come after their parent in pre-order, so a reverse walk is a post-order.
        for index in (0..n).rev() {
            let node = &bt.nodes[index];
            let (s, f) = match &node.kind {
                NodeKind::Condition(atom) => {
                    let c = guards.atom(atom);
                    (c, guards.not(c))
                }
                NodeKind::Action(_) => (Guards::FALSE, Guards::FALSE),
                NodeKind::Sequence | NodeKind::Fallback => {
                    let is_sequence = node.kind == NodeKind::Sequence;
                    // `prefix`: every earlier child continued; `stop`: some child stopped it.
                    let mut prefix = Guards::TRUE;
                    let mut stopped = Guards::FALSE;
                    for child in &node.children {
                        let (cs, cf) = (success[child.index()], failure[child.index()]);
                        let (continues, stops) = if is_sequence { (cs, cf) } else { (cf, cs) };
                        let stops_here = guards.and(prefix, stops);
                        stopped = guards.or(stopped, stops_here);
                        prefix = guards.and(prefix, continues);
                    }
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
        ReachFormulas { guards, reach, success, failure }
    }

    pub fn reach_of(&self, node: NodeId) -> GuardId {
        self.reach[node.index()]
    }
}
