//! What a ground action's declared effects do to a ground atom: the one definition of
//! "undoes", shared by the compiler (sema's falsifies relation and its chattering-order check)
//! and the runtime's chattering detector, which lives below sema in the dependency graph.
//!
//! Semantics (STRIPS-like, `post` wins over `del`): a ground action falsifies a ground atom
//! when it does not make the atom true and either
//! - one of its `del` patterns matches the atom (`_` matches any entity), or
//! - it makes `C(x)` true for an `exclusive` condition `C` and the atom is `C(y)` with y ≠ x
//!   (the robot is at one place at a time).
//!
//! Atoms and actions are taken by parts (condition or skill plus an argument slice), so callers
//! that keep arguments in an arena — the planner, the runtime's bound atoms — never build a
//! `GroundAtom` to ask. Nothing here allocates.

use crate::model::{AtomPattern, ConditionId, EntityId, Model, PatternArg, SkillId};

/// Does `pattern`, instantiated with the action's arguments, match the atom
/// `condition(atom_args)`? `_` matches anything; a parameter index out of range (a malformed
/// model) never matches.
#[inline]
pub fn pattern_matches(
    pattern: &AtomPattern,
    action_args: &[EntityId],
    condition: ConditionId,
    atom_args: &[EntityId],
) -> bool {
    if pattern.condition != condition || pattern.args.len() != atom_args.len() {
        return false;
    }
    pattern.args.iter().zip(atom_args).all(|(arg, &entity)| match *arg {
        PatternArg::Param(i) => action_args.get(i) == Some(&entity),
        PatternArg::Entity(e) => e == entity,
        PatternArg::Wildcard => true,
    })
}

/// Does an action with these `post` patterns and arguments make the atom true?
#[inline]
pub fn makes_true(
    post: &[AtomPattern],
    action_args: &[EntityId],
    condition: ConditionId,
    atom_args: &[EntityId],
) -> bool {
    post.iter().any(|pattern| pattern_matches(pattern, action_args, condition, atom_args))
}

/// Does an action with these `post` and `del` patterns and arguments make the atom false?
/// `exclusive` says whether the atom's condition is `exclusive`. See the module documentation.
#[inline]
pub fn falsifies(
    post: &[AtomPattern],
    del: &[AtomPattern],
    exclusive: bool,
    action_args: &[EntityId],
    condition: ConditionId,
    atom_args: &[EntityId],
) -> bool {
    let deleted = del.iter().any(|pattern| pattern_matches(pattern, action_args, condition, atom_args));
    let displaced = !deleted
        && exclusive
        && post.iter().any(|pattern| {
            pattern.condition == condition && !pattern_matches(pattern, action_args, condition, atom_args)
        });
    (deleted || displaced) && !makes_true(post, action_args, condition, atom_args)
}

/// [`falsifies`] with the patterns and the exclusivity looked up in `model`.
#[inline]
pub fn skill_falsifies(
    model: &Model,
    skill: SkillId,
    action_args: &[EntityId],
    condition: ConditionId,
    atom_args: &[EntityId],
) -> bool {
    let skill = model.skill(skill);
    let exclusive = model.condition(condition).exclusive;
    falsifies(&skill.post, &skill.del, exclusive, action_args, condition, atom_args)
}

#[cfg(test)]
mod tests {
    use super::*;
    use policyc_syntax::Span;

    fn pattern(condition: u32, args: Vec<PatternArg>) -> AtomPattern {
        AtomPattern { condition: ConditionId(condition), args, span: Span::default() }
    }

    const CUBE: EntityId = EntityId(0);
    const DELIVERY: EntityId = EntityId(1);

    #[test]
    fn an_exclusive_post_displaces_the_other_instances_only() {
        // MoveTo(target): post RobotAt(target), RobotAt exclusive.
        let post = [pattern(0, vec![PatternArg::Param(0)])];
        assert!(falsifies(&post, &[], true, &[CUBE], ConditionId(0), &[DELIVERY]));
        assert!(!falsifies(&post, &[], true, &[CUBE], ConditionId(0), &[CUBE]));
        // The same post of a condition that is not exclusive displaces nothing.
        assert!(!falsifies(&post, &[], false, &[CUBE], ConditionId(0), &[DELIVERY]));
    }

    #[test]
    fn a_wildcard_del_matches_any_argument_and_post_wins() {
        // Pick(o): post InHand(o), del ObjectAt(o, _).
        let post = [pattern(1, vec![PatternArg::Param(0)])];
        let del = [pattern(2, vec![PatternArg::Param(0), PatternArg::Wildcard])];
        assert!(falsifies(&post, &del, false, &[CUBE], ConditionId(2), &[CUBE, DELIVERY]));
        assert!(!falsifies(&post, &del, false, &[CUBE], ConditionId(2), &[DELIVERY, DELIVERY]));
        // A del the action also posts is not undone.
        let del_own_post = [pattern(1, vec![PatternArg::Wildcard])];
        assert!(!falsifies(&post, &del_own_post, false, &[CUBE], ConditionId(1), &[CUBE]));
        assert!(falsifies(&post, &del_own_post, false, &[CUBE], ConditionId(1), &[DELIVERY]));
    }
}
