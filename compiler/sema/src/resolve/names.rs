//! Name tables of the resolver: a compact hash table for lookups plus the declaration order
//! for deterministic suggestions.
//!
//! Lookups run once per identifier of the input, so they must be cheap: names hash with
//! foldhash (fixed seed) instead of SipHash. Resistance to crafted collisions does not matter for a compiler of local files,
//! and a colliding input would only be slower, never wrong.

use std::collections::HashMap;
use std::hash::BuildHasher;

pub(super) type FastMap<K, V> = HashMap<K, V, foldhash::fast::FixedState>;

/// The first declaration of every name of one kind (types, entities, ...).
///
/// A small open-addressing table instead of a `HashMap<&str, T>`: the names it compares
/// against are copied into one contiguous arena, so a lookup never chases a pointer into the
/// syntax tree. On large files the tree is far bigger than the caches, and those pointer
/// chases (one cache miss per identifier) were most of the resolver's time.
pub(super) struct NameTable<'a, T> {
    /// Index + 1 into `entries` (0 = empty); the length is a power of two, at most half full.
    slots: Vec<u32>,
    entries: Vec<Entry<T>>,
    /// Every name, back to back.
    arena: String,
    /// Names in declaration order, so suggestions never depend on hash order.
    order: Vec<&'a str>,
}

struct Entry<T> {
    hash: u64,
    start: u32,
    len: u32,
    value: T,
}

impl<T> Default for NameTable<'_, T> {
    fn default() -> Self {
        NameTable { slots: Vec::new(), entries: Vec::new(), arena: String::new(), order: Vec::new() }
    }
}

fn hash_name(name: &str) -> u64 {
    foldhash::fast::FixedState::default().hash_one(name)
}

impl<'a, T> NameTable<'a, T> {
    /// Declare `name`; if it is already declared, returns the first declaration's value
    /// and keeps it.
    pub(super) fn maybe_insert(&mut self, name: &'a str, value: T) -> Result<(), &T> {
        let hash = hash_name(name);
        if let Some(index) = self.maybe_entry_index(name, hash) {
            return Err(&self.entries[index].value);
        }
        if (self.entries.len() + 1) * 2 > self.slots.len() {
            self.grow();
        }
        let start = self.arena.len() as u32;
        self.arena.push_str(name);
        self.entries.push(Entry { hash, start, len: name.len() as u32, value });
        let entry_number = self.entries.len() as u32;
        let slot = self.free_slot(hash);
        self.slots[slot] = entry_number;
        self.order.push(name);
        Ok(())
    }

    /// Make room for `additional` more names without growing (and so copying, and taking
    /// fresh pages for) the table step by step.
    pub(super) fn reserve(&mut self, additional: usize) {
        let wanted = self.entries.len() + additional;
        self.entries.reserve(additional);
        self.order.reserve(additional);
        // Most names are short; a longer one only makes the arena grow once more.
        self.arena.reserve(additional * 12);
        if wanted * 2 > self.slots.len() {
            let size = (wanted * 2).next_power_of_two().max(16);
            self.rehash(size);
        }
    }

    pub(super) fn get(&self, name: &str) -> Option<&T> {
        let index = self.maybe_entry_index(name, hash_name(name))?;
        Some(&self.entries[index].value)
    }

    pub(super) fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Names in declaration order.
    pub(super) fn names(&self) -> impl Iterator<Item = &'a str> + '_ {
        self.order.iter().copied()
    }

    fn mask(&self) -> usize {
        self.slots.len().wrapping_sub(1)
    }

    /// Linear probing; it ends because the table is never more than half full.
    fn maybe_entry_index(&self, name: &str, hash: u64) -> Option<usize> {
        if self.slots.is_empty() {
            return None;
        }
        let mut slot = hash as usize & self.mask();
        loop {
            let index = (self.slots[slot] as usize).checked_sub(1)?;
            let entry = &self.entries[index];
            if entry.hash == hash
                && self.arena.get(entry.start as usize..(entry.start + entry.len) as usize) == Some(name)
            {
                return Some(index);
            }
            slot = (slot + 1) & self.mask();
        }
    }

    fn free_slot(&self, hash: u64) -> usize {
        let mut slot = hash as usize & self.mask();
        while self.slots[slot] != 0 {
            slot = (slot + 1) & self.mask();
        }
        slot
    }

    fn grow(&mut self) {
        self.rehash((self.slots.len() * 2).max(16));
    }

    fn rehash(&mut self, size: usize) {
        self.slots = vec![0; size];
        for (index, entry) in self.entries.iter().enumerate() {
            let slot = self.free_slot(entry.hash);
            self.slots[slot] = index as u32 + 1;
        }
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
    fn many_names_survive_growth() {
        let names: Vec<String> = (0..10_000).map(|i| format!("name{i}")).collect();
        let mut table = NameTable::default();
        for (i, name) in names.iter().enumerate() {
            assert_eq!(table.maybe_insert(name, i), Ok(()));
        }
        for (i, name) in names.iter().enumerate() {
            assert_eq!(table.get(name), Some(&i));
            assert_eq!(table.maybe_insert(name, 0), Err(&i));
        }
        assert_eq!(table.get("name10000"), None);
        assert_eq!(table.get(""), None);
        assert_eq!(table.names().count(), 10_000);
    }

    #[test]
    fn reserved_table_finds_what_it_held_and_what_came_after() {
        let names: Vec<String> = (0..1_000).map(|i| format!("n{i}")).collect();
        let mut table = NameTable::default();
        for (i, name) in names.iter().take(10).enumerate() {
            assert_eq!(table.maybe_insert(name, i), Ok(()));
        }
        table.reserve(500);
        for (i, name) in names.iter().enumerate().skip(10) {
            assert_eq!(table.maybe_insert(name, i), Ok(()));
        }
        for (i, name) in names.iter().enumerate() {
            assert_eq!(table.get(name), Some(&i));
        }
        assert_eq!(table.names().count(), 1_000);
    }

    #[test]
    fn hasher_distinguishes_long_and_short_names() {
        let hash = hash_name;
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
                buckets.insert(hash_name(&pattern.replace("{}", &i.to_string())) & 0x1_ffff);
            }
            assert!(buckets.len() > 60_000, "{pattern}: only {} buckets used", buckets.len());
        }
    }
}
