//! Cheap interning for the planner's hot path: a fast non-cryptographic hasher and
//! allocation-free keys for ground atoms and actions (a head id and up to three inline
//! arguments; longer argument lists spill to the heap).
//!
//! The planner interns every ground condition and action it meets, tens of thousands for a
//! large task, so SipHash and a heap-allocated key per look-up showed up in profiles. Hash
//! flooding is not a concern here: the input is the user's own task file.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use policyc_ir::model::EntityId;

/// The multiply-rotate hash of rustc's `FxHasher`: fast on small integer keys.
#[derive(Clone, Copy, Default)]
pub(crate) struct FastHasher {
    hash: u64,
}

const SEED: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl FastHasher {
    fn add(&mut self, word: u64) {
        self.hash = (self.hash.rotate_left(5) ^ word).wrapping_mul(SEED);
    }
}

impl Hasher for FastHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(word));
        }
    }
    fn write_u8(&mut self, n: u8) {
        self.add(u64::from(n));
    }
    fn write_u32(&mut self, n: u32) {
        self.add(u64::from(n));
    }
    fn write_u64(&mut self, n: u64) {
        self.add(n);
    }
    fn write_usize(&mut self, n: usize) {
        self.add(n as u64);
    }
    fn finish(&self) -> u64 {
        self.hash
    }
}

/// A `HashMap` with [`FastHasher`].
pub(crate) type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<FastHasher>>;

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
