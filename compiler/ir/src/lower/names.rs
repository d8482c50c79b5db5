//! Compact keys for applied names (`MoveTo(cube)`, `Place(cube, delivery)`): two names are
//! equal strings exactly when their keys are equal, so the FSM lowerings can find repeated state
//! names, and GED can intern labels, without building and hashing the strings.
//!
//! A name is its head (a skill's name, or a fixed word like `SELECTOR`) and its
//! arguments' entity names. Heads and entities are replaced by the class of their name (ids of
//! equal names share a class), so even a model with duplicate names keys exactly as its strings.

use crate::model::{EntityId, GroundAction, Model};
use crate::HashMap;

/// The key of one applied name. Names of up to two arguments are packed into integers.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum NameKey {
    Short { head: u32, arity: u8, args: u64 },
    Long { head: u32, args: Vec<u32> },
}

/// The fixed words that name states without an action: `SELECTOR`/`SUCCESS`/`FAILURE` (state
/// names) and `Selector`/`Success`/`Failure` (state labels). A skill or condition may be spelled the same.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Word {
    SelectorName,
    SuccessName,
    SelectorLabel,
    SuccessLabel,
    FailureName,
    FailureLabel,
}

impl Word {
    const ALL: [Word; 6] = [
        Word::SelectorName,
        Word::SuccessName,
        Word::SelectorLabel,
        Word::SuccessLabel,
        Word::FailureName,
        Word::FailureLabel,
    ];

    fn text(self) -> &'static str {
        match self {
            Word::SelectorName => "SELECTOR",
            Word::SuccessName => "SUCCESS",
            Word::SelectorLabel => "Selector",
            Word::SuccessLabel => "Success",
            Word::FailureName => "FAILURE",
            Word::FailureLabel => "Failure",
        }
    }
}

/// The name class of every head (skill, fixed word) and entity of one model: ids
/// whose names are equal share a class. Computed once, front to back, and shared by the
/// lowerings of one compilation (hashing 20k entity names in each lowering, in the random order
/// a tree visits them, costs more than the lookups it serves).
#[derive(Clone, Debug, Default)]
pub(crate) struct NameClasses {
    skill: Vec<u32>,
    entity: Vec<u32>,
    words: [u32; 6],
}

impl NameClasses {
    pub(crate) fn of(model: &Model) -> NameClasses {
        fn class<'n>(by_name: &mut HashMap<&'n str, u32>, name: &'n str) -> u32 {
            let next = by_name.len() as u32;
            *by_name.entry(name).or_insert(next)
        }
        let mut heads: HashMap<&str, u32> = HashMap::default();
        let skill = model.skills.iter().map(|s| class(&mut heads, s.name.as_str())).collect();
        let words = Word::ALL.map(|word| class(&mut heads, word.text()));
        let mut entities: HashMap<&str, u32> =
            HashMap::with_capacity_and_hasher(model.entities.len(), Default::default());
        let entity = model.entities.iter().map(|e| class(&mut entities, e.name.as_str())).collect();
        NameClasses { skill, entity, words }
    }
}

/// Keys names of one model (see [`NameClasses`]).
pub(crate) struct NameKeys<'a> {
    classes: std::borrow::Cow<'a, NameClasses>,
}

/// The class of id `index` (ids the model does not declare share one class).
fn class_at(classes: &[u32], index: usize) -> u32 {
    classes.get(index).copied().unwrap_or(u32::MAX)
}

impl<'a> NameKeys<'a> {
    pub(crate) fn new(model: &Model) -> NameKeys<'a> {
        NameKeys { classes: std::borrow::Cow::Owned(NameClasses::of(model)) }
    }

    /// Keys with classes computed before (shared by the lowerings of one compilation).
    pub(crate) fn with_classes(classes: &'a NameClasses) -> NameKeys<'a> {
        NameKeys { classes: std::borrow::Cow::Borrowed(classes) }
    }

    /// A fixed word with no arguments (`SELECTOR`).
    pub(crate) fn word(&mut self, word: Word) -> NameKey {
        let head = self.classes.words[Word::ALL.iter().position(|&w| w == word).unwrap_or(0)];
        NameKey::Short { head, arity: 0, args: 0 }
    }

    pub(crate) fn action(&mut self, action: &GroundAction) -> NameKey {
        let head = class_at(&self.classes.skill, action.skill.index());
        self.applied(head, &action.args)
    }

    fn applied(&mut self, head: u32, args: &[EntityId]) -> NameKey {
        let entity = &self.classes.entity;
        let mut classes = args.iter().map(|e| class_at(entity, e.index()));
        if args.len() <= 2 {
            let args_key = classes.by_ref().fold(0u64, |packed, class| packed << 32 | u64::from(class));
            NameKey::Short { head, arity: args.len() as u8, args: args_key }
        } else {
            NameKey::Long { head, args: classes.collect() }
        }
    }
}

impl NameKey {
    /// The name class of the first argument (`None` for a bare head).
    pub(crate) fn first_arg(&self) -> Option<u32> {
        match self {
            NameKey::Short { arity: 0, .. } => None,
            NameKey::Short { arity, args, .. } => Some((args >> (32 * (u32::from(*arity) - 1))) as u32),
            NameKey::Long { args, .. } => args.first().copied(),
        }
    }

    /// The same name distinguished by a small tag (`tag < 8`): `Step X` and `Alternative X`.
    pub(crate) fn tagged(mut self, tag: u8) -> NameKey {
        match &mut self {
            NameKey::Short { head, .. } | NameKey::Long { head, .. } => {
                *head = *head << 3 | u32::from(tag & 7)
            }
        }
        self
    }
}

/// A map whose keys carry a small dense *bucket* number (a name's first argument, an atom's
/// first entity): entries of one bucket are chained in one vector, in insertion order of the
/// buckets' first use. Lowering visits the BT goal by goal and each goal's names share its
/// entities, so lookups stay in recently written memory, where a hash map over 100k names
/// would miss the cache on nearly every lookup. Keys without a bucket, and buckets whose chain
/// grows long, go to a hash map.
#[derive(Clone, Debug)]
pub(crate) struct LocalMap<K, V> {
    /// Newest entry of each bucket (`u32::MAX`: none) and the bucket's chain length.
    heads: Vec<(u32, u32)>,
    /// (key, value, next older entry of the same bucket).
    entries: Vec<(K, V, u32)>,
    others: HashMap<K, V>,
}

impl<K: std::hash::Hash + Eq, V> Default for LocalMap<K, V> {
    fn default() -> Self {
        LocalMap { heads: Vec::new(), entries: Vec::new(), others: HashMap::default() }
    }
}

impl<K: std::hash::Hash + Eq, V> LocalMap<K, V> {
    /// Past this many entries in one bucket, further keys of the bucket are hashed.
    const CHAIN_LIMIT: u32 = 24;

    /// Room for `entries` more keys (one allocation instead of repeated doubling).
    pub(crate) fn reserve(&mut self, entries: usize) {
        self.entries.reserve(entries);
    }

    /// The entry of `key` in its bucket's chain.
    fn find(&self, bucket: Option<u32>, key: &K) -> Option<usize> {
        let &(mut entry, _) = bucket.and_then(|b| self.heads.get(b as usize))?;
        while entry != u32::MAX {
            let (candidate, _, next) = &self.entries[entry as usize];
            if candidate == key {
                return Some(entry as usize);
            }
            entry = *next;
        }
        None
    }

    pub(crate) fn get(&self, bucket: Option<u32>, key: &K) -> Option<&V> {
        match self.find(bucket, key) {
            Some(entry) => Some(&self.entries[entry].1),
            None if self.others.is_empty() => None,
            None => self.others.get(key),
        }
    }

    pub(crate) fn get_mut(&mut self, bucket: Option<u32>, key: &K) -> Option<&mut V> {
        match self.find(bucket, key) {
            Some(entry) => Some(&mut self.entries[entry].1),
            None if self.others.is_empty() => None,
            None => self.others.get_mut(key),
        }
    }

    /// Insert a key that is not in the map.
    pub(crate) fn insert_new(&mut self, bucket: Option<u32>, key: K, value: V) {
        match bucket {
            Some(b) => {
                let b = b as usize;
                if self.heads.len() <= b {
                    self.heads.resize(b + 1, (u32::MAX, 0));
                }
                let (head, length) = self.heads[b];
                if length >= LocalMap::<K, V>::CHAIN_LIMIT {
                    self.others.insert(key, value);
                    return;
                }
                self.entries.push((key, value, head));
                self.heads[b] = (self.entries.len() as u32 - 1, length + 1);
            }
            None => {
                self.others.insert(key, value);
            }
        }
    }
}

/// Uses of each name so far.
#[derive(Default)]
pub(crate) struct NameUses(LocalMap<NameKey, usize>);

impl NameUses {
    /// Room for `names` distinct names.
    pub(crate) fn with_capacity(names: usize) -> NameUses {
        let mut uses = NameUses::default();
        uses.0.reserve(names);
        uses
    }

    /// Record one use of `key`: `None` the first time, else the number of uses so far (2, 3…).
    pub(crate) fn record(&mut self, key: NameKey) -> Option<usize> {
        let bucket = key.first_arg();
        match self.0.get_mut(bucket, &key) {
            Some(count) => {
                *count += 1;
                Some(*count)
            }
            None => {
                self.0.insert_new(bucket, key, 1);
                None
            }
        }
    }
}
