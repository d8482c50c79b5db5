//! The "falsifies" relation: which ground atoms a skill instance makes false (`del`, `_`,
//! `exclusive`), and which it makes true (`post`).
//!
//! Every check that reasons about effects (the chattering-order check, the property tests)
//! and the editor's "falsified by" hover (through [`undo_patterns`]) use these functions,
//! and they delegate the rule to `policyc_ir::effects`, which the runtime's chattering
//! detector uses too, so "undoes" means one thing everywhere.
//! They are on the hot path of planning large trees, so none of them allocates except
//! [`post_atoms`].
//!
//! Semantics (STRIPS-like, `post` wins over `del`): a ground action falsifies a ground atom
//! when it does not make the atom true and either
//! - one of its `del` patterns matches the atom (`_` matches any entity), or
//! - it makes `C(x)` true for an `exclusive` condition `C` and the atom is `C(y)` with y ≠ x
//!   (the robot is at one place at a time).

use policyc_ir::effects;
use policyc_ir::model::{
    AtomPattern, ConditionId, EntityId, GroundAction, GroundAtom, Model, PatternArg, SkillId,
};

/// A ground atom by parts, borrowed from wherever its arguments are stored (the planner keeps
/// them in one arena instead of a vector per atom).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct AtomRef<'a> {
    pub condition: ConditionId,
    pub args: &'a [EntityId],
}

/// A ground action by parts; see [`AtomRef`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ActionRef<'a> {
    pub skill: SkillId,
    pub args: &'a [EntityId],
}

impl AtomRef<'_> {
    pub fn of(atom: &GroundAtom) -> AtomRef<'_> {
        AtomRef { condition: atom.condition, args: &atom.args }
    }

    pub fn to_owned(self) -> GroundAtom {
        GroundAtom { condition: self.condition, args: self.args.to_vec() }
    }
}

impl ActionRef<'_> {
    pub fn of(action: &GroundAction) -> ActionRef<'_> {
        ActionRef { skill: action.skill, args: &action.args }
    }

    pub fn to_owned(self) -> GroundAction {
        GroundAction { skill: self.skill, args: self.args.to_vec() }
    }
}

/// Does `pattern`, instantiated with the action's arguments, match `atom`? `_` matches anything.
/// A parameter index out of range (a malformed model) never matches.
pub fn pattern_matches(pattern: &AtomPattern, action_args: &[EntityId], atom: &GroundAtom) -> bool {
    matches(pattern, action_args, AtomRef::of(atom))
}

fn matches(pattern: &AtomPattern, action_args: &[EntityId], atom: AtomRef<'_>) -> bool {
    effects::pattern_matches(pattern, action_args, atom.condition, atom.args)
}

/// Does the action make `atom` true (one of its `post` atoms is exactly `atom`)?
pub fn makes_true(model: &Model, action: &GroundAction, atom: &GroundAtom) -> bool {
    makes_true_ref(model, ActionRef::of(action), AtomRef::of(atom))
}

fn makes_true_ref(model: &Model, action: ActionRef<'_>, atom: AtomRef<'_>) -> bool {
    effects::makes_true(&model.skill(action.skill).post, action.args, atom.condition, atom.args)
}

/// Does the action make `atom` false? See the module documentation for the rule.
pub fn falsifies(model: &Model, action: &GroundAction, atom: &GroundAtom) -> bool {
    falsifies_ref(model, ActionRef::of(action), AtomRef::of(atom))
}

/// [`falsifies`] on borrowed parts.
pub(crate) fn falsifies_ref(model: &Model, action: ActionRef<'_>, atom: AtomRef<'_>) -> bool {
    effects::skill_falsifies(model, action.skill, action.args, atom.condition, atom.args)
}

/// The ground atoms the action makes true, in the order of its `post` clause.
/// A `post` atom that cannot be grounded (a `_`, rejected by the front end) is skipped.
pub fn post_atoms(model: &Model, action: &GroundAction) -> Vec<GroundAtom> {
    model
        .skill(action.skill)
        .post
        .iter()
        .filter_map(|post| model.maybe_instantiate(post, &action.args))
        .collect()
}

/// Where to look for the atoms an action may falsify, without allocating: one
/// `(condition, first fixed argument)` per `del` pattern (the argument narrows an index
/// look-up; `None` when every argument is `_`), and `(condition, None)` per `post` atom of an
/// `exclusive` condition (it displaces the condition's other instances). These are
/// candidates only: [`falsifies`] is the final word (it also applies "post wins").
pub fn undo_keys<'a>(
    model: &'a Model,
    action: &'a GroundAction,
) -> impl Iterator<Item = (ConditionId, Option<(usize, EntityId)>)> + 'a {
    undo_keys_ref(model, ActionRef::of(action))
}

/// [`undo_keys`] on borrowed parts.
pub(crate) fn undo_keys_ref<'a>(
    model: &'a Model,
    action: ActionRef<'a>,
) -> impl Iterator<Item = (ConditionId, Option<(usize, EntityId)>)> + 'a {
    undo_patterns(model, action.skill).map(move |undo| match undo {
        Undo::Deletes(del) => {
            let fixed = del.args.iter().enumerate().find_map(|(position, arg)| match *arg {
                PatternArg::Param(i) => action.args.get(i).map(|&e| (position, e)),
                PatternArg::Entity(e) => Some((position, e)),
                PatternArg::Wildcard => None,
            });
            (del.condition, fixed)
        }
        Undo::Displaces(post) => (post.condition, None),
    })
}

/// One way a skill's declared effects can make atoms false: the pattern-level view of
/// [`falsifies`], for questions about a skill or a condition rather than a ground atom (the
/// language server's "falsified by" list). Like [`undo_keys`] these are candidates: for a
/// ground atom, [`falsifies`] is the final word (it also applies "post wins").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Undo<'a> {
    /// A `del` pattern: it makes the atoms it matches false.
    Deletes(&'a AtomPattern),
    /// A `post` atom of an `exclusive` condition: it displaces the condition's other instances.
    Displaces(&'a AtomPattern),
}

impl<'a> Undo<'a> {
    /// The pattern of the clause that undoes.
    pub fn pattern(self) -> &'a AtomPattern {
        match self {
            Undo::Deletes(pattern) | Undo::Displaces(pattern) => pattern,
        }
    }
}

/// Every way `skill` can make atoms false: its `del` patterns in clause order, then its `post`
/// atoms of `exclusive` conditions. Does not allocate.
pub fn undo_patterns(model: &Model, skill: SkillId) -> impl Iterator<Item = Undo<'_>> + '_ {
    let skill = model.skill(skill);
    let deleted = skill.del.iter().map(Undo::Deletes);
    let displaced =
        skill.post.iter().filter(move |post| model.condition(post.condition).exclusive).map(Undo::Displaces);
    deleted.chain(displaced)
}

/// The `post` atoms through which `skill` makes instances of `condition` true, in clause order.
pub fn achieving_posts(
    model: &Model,
    skill: SkillId,
    condition: ConditionId,
) -> impl Iterator<Item = &AtomPattern> + '_ {
    model.skill(skill).post.iter().filter(move |post| post.condition == condition)
}

#[cfg(test)]
mod tests {
    use super::*;
    use policyc_ir::model::{ConditionDef, EntityDef, ParamDef, SkillDef, TypeDef, TypeId};
    use policyc_syntax::Span;

    fn param(name: &str) -> ParamDef {
        ParamDef { name: name.into(), ty: TypeId(0), span: Span::default() }
    }

    fn atom(condition: u32, args: Vec<PatternArg>) -> AtomPattern {
        AtomPattern { condition: ConditionId(condition), args, span: Span::default() }
    }

    /// RobotAt(exclusive), InHand, ObjectAt, Docked; MoveTo and Pick as in the stdlib.
    fn domain() -> Model {
        let condition = |name: &str, arity: usize, exclusive: bool| ConditionDef {
            name: name.into(),
            params: (0..arity).map(|i| param(&format!("p{i}"))).collect(),
            exclusive,
            span: Span::default(),
        };
        let skill = |name: &str, params: usize, post: Vec<AtomPattern>, del: Vec<AtomPattern>| SkillDef {
            name: name.into(),
            params: (0..params).map(|i| param(&format!("p{i}"))).collect(),
            pre: Vec::new(),
            post,
            del,
            cost: 1.0,
            decorators: Default::default(),
            span: Span::default(),
            decl_span: Span::default(),
        };
        Model {
            types: vec![TypeDef { name: "Location".into(), supertype: None, span: Span::default() }],
            entities: ["cube", "delivery"]
                .iter()
                .map(|n| EntityDef { name: n.to_string(), ty: TypeId(0), span: Span::default() })
                .collect(),
            conditions: vec![
                condition("RobotAt", 1, true),
                condition("InHand", 1, false),
                condition("ObjectAt", 2, false),
                condition("Docked", 0, false),
            ],
            skills: vec![
                skill("MoveTo", 1, vec![atom(0, vec![PatternArg::Param(0)])], vec![atom(3, vec![])]),
                skill(
                    "Pick",
                    1,
                    vec![atom(1, vec![PatternArg::Param(0)])],
                    vec![atom(2, vec![PatternArg::Param(0), PatternArg::Wildcard])],
                ),
            ],
            tasks: Vec::new(),
        }
    }

    const CUBE: EntityId = EntityId(0);
    const DELIVERY: EntityId = EntityId(1);

    fn ground(condition: u32, args: &[EntityId]) -> GroundAtom {
        GroundAtom { condition: ConditionId(condition), args: args.to_vec() }
    }

    #[test]
    fn exclusive_post_falsifies_other_instances_only() {
        let model = domain();
        let move_to_cube = GroundAction { skill: SkillId(0), args: vec![CUBE] };
        assert!(falsifies(&model, &move_to_cube, &ground(0, &[DELIVERY])));
        assert!(!falsifies(&model, &move_to_cube, &ground(0, &[CUBE])));
        assert!(makes_true(&model, &move_to_cube, &ground(0, &[CUBE])));
    }

    #[test]
    fn del_with_wildcard_matches_any_argument() {
        let model = domain();
        let pick_cube = GroundAction { skill: SkillId(1), args: vec![CUBE] };
        assert!(falsifies(&model, &pick_cube, &ground(2, &[CUBE, DELIVERY])));
        assert!(falsifies(&model, &pick_cube, &ground(2, &[CUBE, CUBE])));
        assert!(!falsifies(&model, &pick_cube, &ground(2, &[DELIVERY, DELIVERY])));
        assert!(!falsifies(&model, &pick_cube, &ground(1, &[CUBE])));
    }

    #[test]
    fn nullary_del_falsifies_the_nullary_atom() {
        let model = domain();
        let move_to = GroundAction { skill: SkillId(0), args: vec![DELIVERY] };
        assert!(falsifies(&model, &move_to, &ground(3, &[])));
        assert!(!falsifies(&model, &move_to, &ground(1, &[DELIVERY])));
    }

    #[test]
    fn undo_keys_name_the_conditions_to_look_at() {
        let model = domain();
        let move_to_cube = GroundAction { skill: SkillId(0), args: vec![CUBE] };
        let keys: Vec<_> = undo_keys(&model, &move_to_cube).collect();
        // del Docked (no argument), then the exclusive post RobotAt.
        assert_eq!(keys, vec![(ConditionId(3), None), (ConditionId(0), None)]);
        let pick_cube = GroundAction { skill: SkillId(1), args: vec![CUBE] };
        let keys: Vec<_> = undo_keys(&model, &pick_cube).collect();
        // del ObjectAt(o, _): narrowed by its first argument, the cube.
        assert_eq!(keys, vec![(ConditionId(2), Some((0, CUBE)))]);
        assert_eq!(post_atoms(&model, &move_to_cube), vec![ground(0, &[CUBE])]);
    }

    #[test]
    fn undo_patterns_are_the_dels_then_the_exclusive_posts() {
        let model = domain();
        let move_to = &model.skills[0];
        let undoes: Vec<_> = undo_patterns(&model, SkillId(0)).collect();
        assert_eq!(undoes, vec![Undo::Deletes(&move_to.del[0]), Undo::Displaces(&move_to.post[0])]);
        // Pick posts InHand, which is not exclusive: only its del undoes.
        let pick = &model.skills[1];
        let undoes: Vec<_> = undo_patterns(&model, SkillId(1)).map(Undo::pattern).collect();
        assert_eq!(undoes, vec![&pick.del[0]]);
        // Every ground falsification goes through one of these patterns.
        let pick_cube = GroundAction { skill: SkillId(1), args: vec![CUBE] };
        let atom = ground(2, &[CUBE, DELIVERY]);
        assert!(falsifies(&model, &pick_cube, &atom));
        assert!(undo_patterns(&model, SkillId(1)).any(|u| u.pattern().condition == atom.condition));
    }

    #[test]
    fn achieving_posts_are_the_posts_of_the_condition() {
        let model = domain();
        let posts: Vec<_> = achieving_posts(&model, SkillId(0), ConditionId(0)).collect();
        assert_eq!(posts, vec![&model.skills[0].post[0]]);
        assert_eq!(achieving_posts(&model, SkillId(0), ConditionId(1)).count(), 0);
    }
}
