//! Property tests of the planner on random small domains (random skills with random
//! pre/post/del over a few conditions and entities, random goals): it plans or diagnoses and
//! never panics; every tree it builds is in pre-order with consistent parent links and a
//! Condition first under every Fallback; no Sequence has a chattering conflict unless
//! chattering is allowed; and applying a suggested reorder removes the conflict.
#![allow(clippy::unwrap_used)]

mod plan_builder;

use plan_builder::{GoalSpec, ModelBuilder};
use policyc_ir::bt::{Bt, NodeId, NodeKind};
use policyc_ir::model::{AtomPattern, GroundAtom, Model, PatternArg};
use policyc_sema::falsify::falsifies;
use policyc_sema::plan::{plan, Planned};
use policyc_sema::Options;
use policyc_syntax::{Code, Diagnostic};
use proptest::prelude::*;

/// Draws decisions from a byte string proptest generates (and shrinks).
struct Choices<'a> {
    bytes: &'a [u8],
    next: usize,
}

impl Choices<'_> {
    /// A number in `0..n` (n ≥ 1).
    fn below(&mut self, n: usize) -> usize {
        let byte = self.bytes.get(self.next).copied().unwrap_or(0);
        self.next += 1;
        byte as usize % n.max(1)
    }

    fn chance(&mut self, percent: usize) -> bool {
        self.below(100) < percent
    }
}

const TYPES: [&str; 2] = ["Location", "Object"];

/// A random domain as builder input; returns the builder with one task `T`.
fn random_domain(bytes: &[u8]) -> ModelBuilder {
    let mut c = Choices { bytes, next: 0 };
    let mut b = ModelBuilder::new();
    b.ty("Location", None).ty("Object", Some("Location"));
    let objects: Vec<String> = (0..1 + c.below(3)).map(|i| format!("o{i}")).collect();
    let locations: Vec<String> = (0..1 + c.below(2)).map(|i| format!("l{i}")).collect();
    b.entities(&objects.iter().map(String::as_str).collect::<Vec<_>>(), "Object");
    b.entities(&locations.iter().map(String::as_str).collect::<Vec<_>>(), "Location");

    // Conditions: (name, parameter types as indices into TYPES).
    let conditions: Vec<(String, Vec<usize>)> = (0..2 + c.below(4))
        .map(|i| (format!("C{i}"), (0..c.below(3)).map(|_| c.below(2)).collect()))
        .collect();
    for (name, params) in &conditions {
        let params: Vec<String> =
            params.iter().enumerate().map(|(i, &t)| format!("p{i}: {}", TYPES[t])).collect();
        let signature =
            if params.is_empty() { name.clone() } else { format!("{name}({})", params.join(", ")) };
        let exclusive = c.chance(30);
        b.condition(&signature, exclusive);
    }

    // An argument for a parameter of type `want`: a skill parameter of a compatible type, an
    // entity, or (in `del`) `_`.
    let argument = |c: &mut Choices<'_>, skill_params: &[usize], want: usize, wildcard: bool| -> String {
        if wildcard && c.chance(25) {
            return "_".to_string();
        }
        let compatible: Vec<usize> =
            (0..skill_params.len()).filter(|&i| want == 0 || skill_params[i] == 1).collect();
        if !compatible.is_empty() && c.chance(80) {
            return format!("a{}", compatible[c.below(compatible.len())]);
        }
        let pool: Vec<&String> =
            if want == 1 { objects.iter().collect() } else { objects.iter().chain(&locations).collect() };
        pool[c.below(pool.len())].clone()
    };
    // An atom over one of the conditions `0..below` (all of them when `below` is 0).
    let atom_below = |c: &mut Choices<'_>, skill_params: &[usize], wildcard: bool, below: usize| -> String {
        let range = if below == 0 { conditions.len() } else { below };
        let (name, params) = &conditions[c.below(range)];
        if params.is_empty() {
            return name.clone();
        }
        let args: Vec<String> = params.iter().map(|&t| argument(c, skill_params, t, wildcard)).collect();
        format!("{name}({})", args.join(", "))
    };
    let atom = |c: &mut Choices<'_>, skill_params: &[usize], wildcard: bool| {
        atom_below(c, skill_params, wildcard, 0)
    };

    // Each skill achieves one "main" condition with exactly that condition's parameters, so
    // achieving it binds every parameter; extra post atoms (rare) may leave some unbound.
    let mut achieved: Vec<usize> = Vec::new();
    for s in 0..1 + c.below(5) {
        let main = c.below(conditions.len());
        achieved.push(main);
        let (main_name, params) = conditions[main].clone();
        let list: Vec<String> =
            params.iter().enumerate().map(|(i, &t)| format!("a{i}: {}", TYPES[t])).collect();
        let signature =
            if params.is_empty() { format!("S{s}") } else { format!("S{s}({})", list.join(", ")) };
        let main_post = if params.is_empty() {
            main_name.clone()
        } else {
            let args: Vec<String> = (0..params.len()).map(|i| format!("a{i}")).collect();
            format!("{main_name}({})", args.join(", "))
        };
        let mut post = vec![main_post];
        if c.chance(20) {
            post.push(atom(&mut c, &params, false));
        }
        // Pre-conditions mostly over "lower" conditions, so most domains are acyclic.
        let pre: Vec<String> = (0..c.below(4))
            .filter_map(|_| match (c.chance(90), main) {
                (true, 0) => None,
                (true, main) => Some(atom_below(&mut c, &params, false, main)),
                (false, _) => Some(atom(&mut c, &params, false)),
            })
            .collect();
        let del: Vec<String> = (0..c.below(3)).map(|_| atom(&mut c, &params, true)).collect();
        let cost = [0.5, 1.0, 2.0][c.below(3)];
        b.skill(
            &signature,
            &pre.iter().map(String::as_str).collect::<Vec<_>>(),
            &post.iter().map(String::as_str).collect::<Vec<_>>(),
            &del.iter().map(String::as_str).collect::<Vec<_>>(),
            cost,
        );
    }
    // Goals: mostly conditions some skill achieves, with random entities.
    let ground = |c: &mut Choices<'_>, condition: usize| -> String {
        let (name, params) = &conditions[condition];
        if params.is_empty() {
            return name.clone();
        }
        let args: Vec<String> = params.iter().map(|&t| argument(c, &[], t, false)).collect();
        format!("{name}({})", args.join(", "))
    };
    let goals: Vec<String> = (0..1 + c.below(4))
        .map(|_| {
            let condition =
                if c.chance(85) { achieved[c.below(achieved.len())] } else { c.below(conditions.len()) };
            ground(&mut c, condition)
        })
        .collect();
    let specs: Vec<GoalSpec<'_>> =
        goals.iter().map(|g| if c.chance(20) { GoalSpec::Always(g) } else { GoalSpec::Achieve(g) }).collect();
    b.task("T", &specs);
    b
}

/// The atom a Sequence child stands for: a Fallback's first Condition, or the Condition itself.
fn item_atom(bt: &Bt, id: NodeId) -> Option<&GroundAtom> {
    let node = bt.node(id);
    match &node.kind {
        NodeKind::Condition(atom) => Some(atom),
        NodeKind::Fallback => match &bt.node(*node.children.first()?).kind {
            NodeKind::Condition(atom) => Some(atom),
            _ => None,
        },
        _ => None,
    }
}

/// Structural invariants of every tree, and (unless allowed) no chattering in any Sequence.
fn check_tree(model: &Model, bt: &Bt, chattering_allowed: bool) -> Result<(), TestCaseError> {
    let order = bt.descendants(Bt::ROOT);
    prop_assert_eq!(order.len(), bt.len());
    for (index, &id) in order.iter().enumerate() {
        prop_assert_eq!(id.index(), index);
        let node = bt.node(id);
        for &child in &node.children {
            prop_assert_eq!(bt.node(child).parent, Some(id));
        }
        if node.kind == NodeKind::Fallback {
            let first = node.children.first().map(|&f| &bt.node(f).kind);
            prop_assert!(
                matches!(first, Some(NodeKind::Condition(_))),
                "Fallback {} starts with a Condition",
                index
            );
        }
        if node.kind != NodeKind::Sequence || chattering_allowed {
            continue;
        }
        let items: Vec<(NodeId, &GroundAtom)> =
            node.children.iter().filter_map(|&child| item_atom(bt, child).map(|a| (child, a))).collect();
        for (j, &(later, later_atom)) in items.iter().enumerate() {
            for action in bt.descendants(later) {
                let NodeKind::Action(action) = &bt.node(action).kind else { continue };
                for &(_, earlier_atom) in &items[..j] {
                    prop_assert!(
                        earlier_atom == later_atom || !falsifies(model, action, earlier_atom),
                        "achieving {} runs {} which falsifies the earlier {}",
                        model.atom_name(later_atom),
                        model.action_name(action),
                        model.atom_name(earlier_atom)
                    );
                }
            }
        }
    }
    Ok(())
}

fn errors(planned: &Planned) -> Vec<&Diagnostic> {
    planned.diagnostics.iter().filter(|d| d.is_error()).collect()
}

/// The text the fix moves for a pre atom (as the planner renders it without sources).
fn pattern_text(model: &Model, skill: usize, pre: usize) -> String {
    let skill = &model.skills[skill];
    let pattern = &skill.pre[pre];
    let args: Vec<String> = pattern
        .args
        .iter()
        .map(|a| match *a {
            PatternArg::Param(i) => skill.params[i].name.clone(),
            PatternArg::Entity(e) => model.entity(e).name.clone(),
            PatternArg::Wildcard => "_".into(),
        })
        .collect();
    let name = &model.condition(pattern.condition).name;
    if args.is_empty() {
        name.clone()
    } else {
        format!("{name}({})", args.join(", "))
    }
}

/// Apply a pre-condition reorder fix to the model: each edited slot takes the atom whose text
/// is the replacement.
fn apply_pre_fix(model: &mut Model, diagnostic: &Diagnostic) -> bool {
    let Some(fix) = &diagnostic.fix else { return false };
    let Some(skill) =
        model.skills.iter().position(|s| s.pre.iter().any(|p| p.span == diagnostic.primary.span))
    else {
        return false;
    };
    let texts: Vec<String> =
        (0..model.skills[skill].pre.len()).map(|i| pattern_text(model, skill, i)).collect();
    let old = model.skills[skill].pre.clone();
    let mut taken = vec![false; old.len()];
    let mut new = old.clone();
    for edit in &fix.edits {
        let Some(slot) = old.iter().position(|p| p.span == edit.span) else { return false };
        let Some(source) =
            (0..old.len()).find(|&i| !taken[i] && texts[i] == edit.replacement && old[i].span != edit.span)
        else {
            return false;
        };
        taken[source] = true;
        // Moving an atom keeps the slot's span, as replacing the text in place does.
        new[slot] = AtomPattern { span: old[slot].span, ..old[source].clone() };
    }
    model.skills[skill].pre = new;
    true
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_domains_plan_or_diagnose(bytes in prop::collection::vec(any::<u8>(), 160)) {
        let builder = random_domain(&bytes);
        let model = builder.build();
        let task = &model.tasks[0];
        let strict = plan(&model, task, Options::default());
        let allowed = plan(&model, task, Options { allow_chattering: true });

        prop_assert_eq!(strict.bt.is_some(), errors(&strict).is_empty());
        prop_assert_eq!(allowed.bt.is_some(), errors(&allowed).is_empty());
        // Allowing chattering only turns chattering errors into warnings.
        let chattering = |d: &&Diagnostic| matches!(d.code, Code::ChatteringOrder | Code::ChatteringCycle);
        prop_assert!(errors(&allowed).iter().all(|d| !chattering(d)));
        let strict_others: Vec<_> = errors(&strict).into_iter().filter(|d| !chattering(d)).collect();
        prop_assert_eq!(strict_others, errors(&allowed));

        if let Some(bt) = &strict.bt {
            check_tree(&model, bt, false)?;
            prop_assert_eq!(Some(bt), allowed.bt.as_ref(), "without conflicts both options build the same tree");
        }
        if let Some(bt) = &allowed.bt {
            check_tree(&model, bt, true)?;
        }

        // Applying a suggested pre-condition order removes that skill's conflicts.
        for diagnostic in strict.diagnostics.iter().filter(|d| d.code == Code::ChatteringOrder) {
            let mut fixed = model.clone();
            if !apply_pre_fix(&mut fixed, diagnostic) {
                continue;
            }
            let replanned = plan(&fixed, &fixed.tasks[0], Options::default());
            let same_sequence = replanned.diagnostics.iter().any(|d| {
                d.code == Code::ChatteringOrder && diagnostic.fix.as_ref().unwrap().edits.iter().any(|e| e.span == d.primary.span)
            });
            prop_assert!(!same_sequence, "the fix {:?} left a conflict: {:#?}", diagnostic.fix, replanned.diagnostics);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    /// With `retry` on random skills, the FSM's SELECTOR (with its FAILURE state and give-up
    /// guards) and the HFSM still decide as the BT in every valuation of the conditions and of
    /// which skills gave up (README "Retry, backoff, timeout").
    #[test]
    fn random_policies_with_retry_verify(bytes in prop::collection::vec(any::<u8>(), 160), retry_mask in any::<u16>()) {
        let builder = random_domain(&bytes);
        let mut model = builder.build();
        for (index, skill) in model.skills.iter_mut().enumerate() {
            if retry_mask >> (index % 16) & 1 == 1 {
                skill.decorators.retry = Some((index % 3) as u32);
            }
        }
        let planned = plan(&model, &model.tasks[0], Options { allow_chattering: true });
        if let Some(bt) = &planned.bt {
            let options = policyc_ir::analysis::verify::VerifyOptions { exhaustive_bits: 12, samples: 1 << 11, seed: 7 };
            let report = policyc_runtime::verify(policyc_ir::Compiled::new(&model, bt), options).expect("binds");
            if let Some(counterexample) = &report.counterexample {
                prop_assert!(false, "{}", counterexample.describe(bt, &model));
            }
        }
    }
}
