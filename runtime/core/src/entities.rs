//! A policy's entities as a world sees them: what a skill or condition looks up for the
//! [`EntityId`]s it is given.
//!
//! Skills and conditions receive entity ids of the policy's [`Model`] (dense indices; the same
//! ids the trace's labels are made from). A world that needs more — the entity's name, its
//! declared type, or the world's own data for it (a shelf's position, a ROS frame id) — builds
//! an [`Entities`] table from the same model when it is created, and its skills read it through
//! the `&mut World` they are given:
//!
//! ```
//! use policyc_runtime::{EntityId, Entities};
//!
//! let text = "type Place\nentity dock: Place\nentity shelf_a: Place\n\
//!             condition At(p: Place) exclusive\nskill Drive(to: Place) { post At(to) }\n\
//!             task Go { goal At(shelf_a) }\n";
//! let analysis = policyc_sema::analyze("go.pol", text, &policyc_sema::Stdlib, Default::default());
//! let positions = [("dock", 0.0), ("shelf_a", 12.5)];
//! let entities = Entities::bind(&analysis.model, |entity| {
//!     positions
//!         .iter()
//!         .find(|(name, _)| *name == entity.name)
//!         .map(|&(_, x)| x)
//!         .ok_or_else(|| "the warehouse map has no such place".to_string())
//! })
//! .expect("every place is on the map");
//! let shelf = entities.by_name("shelf_a").expect("declared");
//! assert_eq!((shelf.ty.as_str(), shelf.data), ("Place", 12.5));
//! assert_eq!(entities.get(shelf.id).map(|e| e.name.as_str()), Some("shelf_a"));
//! assert!(entities.get(EntityId(99)).is_none());
//! ```
//!
//! Binding fails, listing every entity, when the world's closure refuses some: the same "check
//! before the first tick" the runtime does for skills and conditions
//! ([`crate::BindingError`]).

use std::fmt;

use policyc_ir::model::{EntityId, Model};

/// One entity of the policy, with the world's data for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Entity<T> {
    /// The id skills and conditions are given.
    pub id: EntityId,
    /// The name declared in the policy (`entity shelf_a: Place`).
    pub name: String,
    /// Its declared type (`Place`).
    pub ty: String,
    /// Its type and that type's supertypes, most specific first.
    pub types: Vec<String>,
    /// What the world keeps for it.
    pub data: T,
}

impl<T> Entity<T> {
    /// Whether the entity's type is `ty` or a subtype of it.
    pub fn is_a(&self, ty: &str) -> bool {
        self.types.iter().any(|t| t == ty)
    }
}

/// Every entity of a model, by id, with the world's data `T` for each.
#[derive(Clone, Debug, PartialEq)]
pub struct Entities<T> {
    entries: Vec<Entity<T>>,
}

/// The entities a world refused while binding: `(entity, why)`, in declaration order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EntitiesError {
    /// Each refused entity's name and the world's reason.
    pub refused: Vec<(String, String)>,
}

impl fmt::Display for EntitiesError {
    /// `` `shelf_z`: the warehouse map has no such place; … `` on one line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let lines: Vec<String> = self.refused.iter().map(|(name, why)| format!("`{name}`: {why}")).collect();
        f.write_str(&lines.join("; "))
    }
}

impl std::error::Error for EntitiesError {}

/// `ty` and its supertypes, most specific first; bounded by the number of types, so a
/// (reported) cycle cannot hang it.
fn type_chain(model: &Model, ty: policyc_ir::model::TypeId) -> Vec<String> {
    let mut chain = Vec::new();
    let mut current = Some(ty);
    while let Some(t) = current {
        if chain.len() > model.types.len() {
            break;
        }
        let def = model.ty(t);
        chain.push(def.name.clone());
        current = def.supertype;
    }
    chain
}

impl<T> Entities<T> {
    /// The table of `model`'s entities, asking `data` for the world's data of each (it sees the
    /// entity's id, name and types, with `data: ()`). Every refusal is collected.
    pub fn bind(
        model: &Model,
        mut data: impl FnMut(&Entity<()>) -> Result<T, String>,
    ) -> Result<Entities<T>, EntitiesError> {
        let mut entries = Vec::with_capacity(model.entities.len());
        let mut refused = Vec::new();
        for (index, def) in model.entities.iter().enumerate() {
            let types = type_chain(model, def.ty);
            let info = Entity {
                id: EntityId(index as u32),
                name: def.name.clone(),
                ty: types.first().cloned().unwrap_or_default(),
                types,
                data: (),
            };
            match data(&info) {
                Ok(value) => entries.push(Entity {
                    id: info.id,
                    name: info.name,
                    ty: info.ty,
                    types: info.types,
                    data: value,
                }),
                Err(why) => refused.push((info.name, why)),
            }
        }
        if refused.is_empty() {
            Ok(Entities { entries })
        } else {
            Err(EntitiesError { refused })
        }
    }

    /// The entity with this id, if the model has it.
    pub fn get(&self, id: EntityId) -> Option<&Entity<T>> {
        self.entries.get(id.0 as usize)
    }

    /// The entity with this id, to update the world's data for it.
    pub fn get_mut(&mut self, id: EntityId) -> Option<&mut Entity<T>> {
        self.entries.get_mut(id.0 as usize)
    }

    /// The entity declared with this name.
    pub fn by_name(&self, name: &str) -> Option<&Entity<T>> {
        self.entries.iter().find(|entity| entity.name == name)
    }

    /// Every entity, in declaration (id) order.
    pub fn iter(&self) -> impl Iterator<Item = &Entity<T>> {
        self.entries.iter()
    }

    /// How many entities the model declares.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the model declares no entity.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "type Place\ntype Shelf: Place\nentity dock: Place\nentity a: Shelf\n\
                        entity b: Shelf\ncondition At(p: Place) exclusive\n\
                        skill Drive(to: Place) { post At(to) }\ntask Go { goal At(a) }\n";

    fn model() -> Model {
        let analysis = policyc_sema::analyze("go.pol", TEXT, &policyc_sema::Stdlib, Default::default());
        assert!(!analysis.has_errors(), "{:?}", analysis.diagnostics);
        analysis.model
    }

    #[test]
    fn names_types_and_data_by_id() {
        let model = model();
        let table = Entities::bind(&model, |entity| Ok(entity.name.len())).expect("binds");
        assert_eq!(table.len(), 3);
        let a = table.by_name("a").expect("a");
        assert_eq!(a.types, vec!["Shelf".to_string(), "Place".to_string()]);
        assert!(a.is_a("Place") && a.is_a("Shelf") && !a.is_a("Object"));
        assert_eq!(table.get(a.id).map(|e| e.data), Some(1));
        let names: Vec<&str> = table.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["dock", "a", "b"]);
        let mut table = table;
        if let Some(entity) = table.get_mut(EntityId(0)) {
            entity.data = 40;
        }
        assert_eq!(table.by_name("dock").map(|e| e.data), Some(40));
    }

    #[test]
    fn every_refusal_is_reported() {
        let model = model();
        let error = Entities::<()>::bind(&model, |entity| {
            if entity.is_a("Shelf") {
                Err("not on the map".to_string())
            } else {
                Ok(())
            }
        })
        .expect_err("shelves refused");
        assert_eq!(error.to_string(), "`a`: not on the map; `b`: not on the map");
    }
}
