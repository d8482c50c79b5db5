//! Cheap interning for the planner's hot path: a fast non-cryptographic hash map and
//! allocation-free keys for ground atoms and actions (a head id and up to three inline
//! arguments; longer argument lists spill to the heap).
//!
//! The planner interns every ground condition and action it meets, tens of thousands for a
//! large task, so SipHash and a heap-allocated key per look-up showed up in profiles. Hash
//! flooding is not a concern here: the input is the user's own task file.

use std::collections::HashMap;

use policyc_ir::model::EntityId;

/// A `HashMap` with foldhash's fast, fixed-seed hasher (deterministic across runs).
pub(crate) type FastMap<K, V> = HashMap<K, V, foldhash::fast::FixedState>;

/// Most atoms and actions have at most this many arguments.
const INLINE: usize = 3;

/// `(condition or skill id, arguments)` as a map key, without allocating for short lists.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum InternKey {
    Inline { head: u32, len: u8, args: [u32; INLINE] },
    Spilled { head: u32, args: Box<[u32]> },
}

impl InternKey {
    pub fn new(head: u32, args: &[EntityId]) -> InternKey {
        if args.len() <= INLINE {
            let mut inline = [0u32; INLINE];
            for (slot, arg) in inline.iter_mut().zip(args) {
                *slot = arg.0;
            }
            InternKey::Inline { head, len: args.len() as u8, args: inline }
        } else {
            InternKey::Spilled { head, args: args.iter().map(|a| a.0).collect() }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_distinguish_heads_lengths_and_arguments() {
        let e = |i| EntityId(i);
        assert_eq!(InternKey::new(1, &[e(2)]), InternKey::new(1, &[e(2)]));
        assert_ne!(InternKey::new(1, &[e(0)]), InternKey::new(1, &[]));
        assert_ne!(InternKey::new(1, &[e(2)]), InternKey::new(2, &[e(2)]));
        assert_eq!(
            InternKey::new(1, &[e(1), e(2), e(3), e(4)]),
            InternKey::new(1, &[e(1), e(2), e(3), e(4)])
        );
        assert_ne!(
            InternKey::new(1, &[e(1), e(2), e(3), e(4)]),
            InternKey::new(1, &[e(1), e(2), e(3), e(5)])
        );
        let mut map: FastMap<InternKey, u32> = FastMap::default();
        map.insert(InternKey::new(7, &[e(1)]), 3);
        assert_eq!(map.get(&InternKey::new(7, &[e(1)])), Some(&3));
    }
}
