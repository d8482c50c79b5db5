//! Interning of the planner's ground atoms and actions: `(head, arguments)` → a dense index,
//! where the head is a condition or skill id and the arguments are entities.
//!
//! The planner interns every ground condition and action it meets, tens of thousands for a
//! large task. A hash map over all of them made every look-up a random access into a table of
//! megabytes, which on large tasks cost more than everything else in the expansion (cache and
//! TLB misses grow with the table). Instead, each head has a table indexed by the entity of its
//! first argument: the goals of a task, and so the atoms they need, are usually met in entity
//! order, so look-ups walk those tables nearly sequentially. Items with the same head and first
//! argument are chained (at most [`CHAIN`] of them; more go to a hash map), and a head whose
//! table would be mostly empty (large entity ids, few items) uses the hash map only, so memory
//! stays proportional to the number of items (interned or reserved).
//!
//! The arguments of all items are stored in one flat arena (no allocation per item).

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

/// Items with one head and one first argument chained in a head's table before the rest go to
/// the hash map (a bound on the length of a look-up's walk).
const CHAIN: u32 = 8;
/// No item.
const NONE: u32 = u32::MAX;
/// Dense table slots allowed per item (interned or reserved, plus [`SLOT_ALLOWANCE`]) before a
/// head falls back to the hash map.
const SLOTS_PER_ITEM: usize = 8;
const SLOT_ALLOWANCE: usize = 4096;

/// The items with one head and first argument: the newest one (chained through
/// [`Interner::next`] to older ones) and how many are chained.
#[derive(Clone, Copy)]
struct Chain {
    newest: u32,
    len: u32,
}

const EMPTY: Chain = Chain { newest: NONE, len: 0 };

/// The index of one head.
#[derive(Default)]
struct HeadTable {
    /// The item without arguments.
    nullary: Option<u32>,
    /// By first argument's entity index.
    by_first: Vec<Chain>,
    /// Every item of this head is in the hash map instead.
    hashed: bool,
}

/// A range of the argument arena.
#[derive(Clone, Copy, Debug)]
struct Args {
    start: u32,
    len: u32,
}

/// Interned `(head, arguments)` items, numbered densely in insertion order.
pub(crate) struct Interner {
    heads: Vec<u32>,
    args: Vec<Args>,
    arena: Vec<EntityId>,
    /// By item: the next older item of its chain.
    next: Vec<u32>,
    /// By head id.
    tables: Vec<HeadTable>,
    /// Dense slots allocated over all heads.
    slots: usize,
    /// Items announced by [`Interner::reserve`]: they count towards the slot budget from the
    /// start (a task often names an entity declared after all the others, say the delivery
    /// location, in its first goal).
    reserved: usize,
    /// Items of hashed heads and of full chains.
    overflow: FastMap<InternKey, u32>,
}

impl Interner {
    /// An interner for heads `0..heads`.
    pub fn new(heads: usize) -> Interner {
        Interner {
            heads: Vec::new(),
            args: Vec::new(),
            arena: Vec::new(),
            next: Vec::new(),
            tables: (0..heads).map(|_| HeadTable::default()).collect(),
            slots: 0,
            reserved: 0,
            overflow: FastMap::default(),
        }
    }

    pub fn reserve(&mut self, items: usize, args: usize) {
        self.reserved += items;
        self.heads.reserve(items);
        self.args.reserve(items);
        self.next.reserve(items);
        self.arena.reserve(args);
    }

    pub fn len(&self) -> usize {
        self.heads.len()
    }

    pub fn head(&self, item: u32) -> u32 {
        self.heads[item as usize]
    }

    pub fn args(&self, item: u32) -> &[EntityId] {
        let Args { start, len } = self.args[item as usize];
        &self.arena[start as usize..(start + len) as usize]
    }

    /// The item `(head, args)`, if interned.
    pub fn get(&self, head: u32, args: &[EntityId]) -> Option<u32> {
        let Some(table) = self.tables.get(head as usize) else {
            return self.overflow.get(&InternKey::new(head, args)).copied();
        };
        let Some(first) = args.first() else {
            return table.nullary;
        };
        if table.hashed {
            return self.overflow.get(&InternKey::new(head, args)).copied();
        }
        let chain = table.by_first.get(first.index()).copied().unwrap_or(EMPTY);
        let mut item = chain.newest;
        while item != NONE {
            if self.args(item) == args {
                return Some(item);
            }
            item = self.next[item as usize];
        }
        if chain.len >= CHAIN {
            return self.overflow.get(&InternKey::new(head, args)).copied();
        }
        None
    }

    /// Intern `(head, args)`: its item, and whether it is new.
    pub fn intern(&mut self, head: u32, args: &[EntityId]) -> (u32, bool) {
        if let Some(item) = self.get(head, args) {
            return (item, false);
        }
        let item = self.heads.len() as u32;
        self.heads.push(head);
        self.args.push(Args { start: self.arena.len() as u32, len: args.len() as u32 });
        self.arena.extend_from_slice(args);
        self.next.push(NONE);
        self.index(head, args, item);
        (item, true)
    }

    fn index(&mut self, head: u32, args: &[EntityId], item: u32) {
        let budget = self.heads.len().max(self.reserved) * SLOTS_PER_ITEM + SLOT_ALLOWANCE;
        let Some(table) = self.tables.get_mut(head as usize) else {
            self.overflow.insert(InternKey::new(head, args), item);
            return;
        };
        let Some(first) = args.first().map(|e| e.index()) else {
            table.nullary = Some(item);
            return;
        };
        if !table.hashed && first >= table.by_first.len() {
            // Double (amortised growth), or grow just enough when doubling is over budget.
            let len = table.by_first.len();
            let doubled = (first + 1).max(len * 2).max(16);
            match [doubled, first + 1].into_iter().find(|&grown| self.slots + (grown - len) <= budget) {
                Some(grown) => {
                    self.slots += grown - len;
                    table.by_first.resize(grown, EMPTY);
                }
                None => self.hash_head(head),
            }
        }
        let table = &mut self.tables[head as usize];
        let chain = match table.by_first.get_mut(first) {
            Some(chain) if !table.hashed && chain.len < CHAIN => chain,
            _ => {
                self.overflow.insert(InternKey::new(head, args), item);
                return;
            }
        };
        self.next[item as usize] = chain.newest;
        *chain = Chain { newest: item, len: chain.len + 1 };
    }

    /// Move a head's chained items to the hash map (its table would be too sparse).
    fn hash_head(&mut self, head: u32) {
        let table = &mut self.tables[head as usize];
        table.hashed = true;
        let by_first = std::mem::take(&mut table.by_first);
        self.slots -= by_first.len();
        for chain in by_first {
            let mut item = chain.newest;
            while item != NONE {
                let key = InternKey::new(head, self.args(item));
                self.overflow.insert(key, item);
                item = self.next[item as usize];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(i: u32) -> EntityId {
        EntityId(i)
    }

    #[test]
    fn keys_distinguish_heads_lengths_and_arguments() {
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

    #[test]
    fn interning_numbers_distinct_items_densely() {
        let mut interner = Interner::new(3);
        assert_eq!(interner.intern(0, &[]), (0, true));
        assert_eq!(interner.intern(1, &[e(4)]), (1, true));
        assert_eq!(interner.intern(1, &[e(4), e(5)]), (2, true));
        assert_eq!(interner.intern(2, &[e(4)]), (3, true));
        assert_eq!(interner.intern(0, &[]), (0, false));
        assert_eq!(interner.intern(1, &[e(4)]), (1, false));
        assert_eq!(interner.intern(1, &[e(4), e(5)]), (2, false));
        assert_eq!(interner.get(1, &[e(5)]), None);
        assert_eq!(interner.get(0, &[e(5)]), None);
        assert_eq!((interner.head(2), interner.args(2)), (1, &[e(4), e(5)][..]));
        assert_eq!(interner.len(), 4);
    }

    #[test]
    fn long_chains_and_sparse_heads_use_the_map() {
        let mut interner = Interner::new(2);
        // A hub: many items share head 0 and first argument 7 (more than one chain holds).
        let hub: Vec<u32> = (0..50).map(|i| interner.intern(0, &[e(7), e(i)]).0).collect();
        // A very large entity id with few items: head 1 cannot afford a dense table.
        let far = interner.intern(1, &[e(1 << 24)]).0;
        let near = interner.intern(1, &[e(3)]).0;
        assert!(interner.tables[1].hashed);
        assert!(interner.tables[0].by_first.len() < 1 << 10);
        for (i, &item) in hub.iter().enumerate() {
            assert_eq!(interner.intern(0, &[e(7), e(i as u32)]), (item, false));
        }
        assert_eq!(interner.intern(1, &[e(1 << 24)]), (far, false));
        assert_eq!(interner.intern(1, &[e(3)]), (near, false));
        assert_eq!(interner.len(), 52);
    }
}
