//! Name tables of the resolver: a hash map for lookups plus the declaration order for
//! deterministic suggestions.
//!
//! Lookups run once per identifier of the input, so they must be cheap: the keys borrow the
//! AST's strings (no allocation) and hash with a small multiplicative hasher (the FxHash
//! scheme rustc uses) instead of SipHash. Resistance to crafted collisions does not matter for
//! a compiler of local files, and a colliding input would only be slower, never wrong.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// FxHash: rotate, xor a word, multiply; with a finalizer (see `finish`).
#[derive(Clone, Copy, Default)]
pub(super) struct FxHasher {
    hash: u64,
}

const SEED: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl FxHasher {
    fn add_word(&mut self, word: u64) {
        self.hash = (self.hash.rotate_left(5) ^ word).wrapping_mul(SEED);
    }
}

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for chunk in &mut chunks {
            let mut word = [0u8; 8];
            word.copy_from_slice(chunk);
            self.add_word(u64::from_le_bytes(word));
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut word = [0u8; 8];
            word[..rest.len()].copy_from_slice(rest);
            self.add_word(u64::from_le_bytes(word));
        }
    }

    fn write_u8(&mut self, byte: u8) {
        self.add_word(u64::from(byte));
    }

    fn write_usize(&mut self, value: usize) {
        self.add_word(value as u64);
    }

    /// Fx alone leaves the low bits (which pick the hash table's bucket) poorly mixed for
    /// names that differ only in a few characters (`crate1`, `crate2`, …), which made tables
    /// of generated names collide heavily. A murmur3 finalizer spreads every bit.
    fn finish(&self) -> u64 {
        let mut hash = self.hash;
        hash ^= hash >> 33;
        hash = hash.wrapping_mul(0xff51_afd7_ed55_8ccd);
        hash ^= hash >> 33;
        hash = hash.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
        hash ^ (hash >> 33)
    }
}

pub(super) type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// The first declaration of every name of one kind (types, entities, ...).
pub(super) struct NameTable<'a, T> {
    map: FastMap<&'a str, T>,
    /// Names in declaration order, so suggestions never depend on hash order.
    order: Vec<&'a str>,
}

impl<T> Default for NameTable<'_, T> {
    fn default() -> Self {
        NameTable { map: FastMap::default(), order: Vec::new() }
    }
}

impl<'a, T> NameTable<'a, T> {
    /// Declare `name`; if it is already declared, returns the first declaration's value
    /// and keeps it.
    pub(super) fn maybe_insert(&mut self, name: &'a str, value: T) -> Result<(), &T> {
        use std::collections::hash_map::Entry;
        match self.map.entry(name) {
            Entry::Occupied(first) => Err(first.into_mut()),
            Entry::Vacant(slot) => {
                slot.insert(value);
                self.order.push(name);
                Ok(())
            }
        }
    }

    pub(super) fn get(&self, name: &str) -> Option<&T> {
        self.map.get(name)
    }

    pub(super) fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Names in declaration order.
    pub(super) fn names(&self) -> impl Iterator<Item = &'a str> + '_ {
        self.order.iter().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_declaration_wins_and_order_is_kept() {
        let mut table = NameTable::default();
        assert_eq!(table.maybe_insert("b", 1), Ok(()));
        assert_eq!(table.maybe_insert("a", 2), Ok(()));
        assert_eq!(table.maybe_insert("b", 3), Err(&1));
        assert_eq!(table.get("b"), Some(&1));
        assert_eq!(table.get("c"), None);
        assert_eq!(table.names().collect::<Vec<_>>(), vec!["b", "a"]);
    }

    #[test]
    fn hasher_distinguishes_long_and_short_names() {
        let hash = |s: &str| {
            let mut h = FxHasher::default();
            std::hash::Hash::hash(s, &mut h);
            h.finish()
        };
        assert_ne!(hash("ObjectAt"), hash("ObjectAu"));
        assert_ne!(hash("entity_number_1"), hash("entity_number_2"));
    }

    #[test]
    fn similar_names_spread_over_buckets() {
        // 100,000 names that differ only in digits, over 2^17 buckets: a uniform hash fills
        // about 1 - e^(-100000/131072) ≈ 53 % of them; poorly mixed low bits filled 0.2 %.
        for pattern in ["crate{}a", "Crate{}", "e{}"] {
            let mut buckets = std::collections::HashSet::new();
            for i in 0..100_000 {
                let mut hasher = FxHasher::default();
                std::hash::Hash::hash(pattern.replace("{}", &i.to_string()).as_str(), &mut hasher);
                buckets.insert(hasher.finish() & 0x1_ffff);
            }
            assert!(buckets.len() > 60_000, "{pattern}: only {} buckets used", buckets.len());
        }
    }
}
