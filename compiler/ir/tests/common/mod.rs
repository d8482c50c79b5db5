//! Test support for policyc-ir: a hand-built [`Model`] mirroring `stdlib/moma.pol` and a small
//! backchainer following SPEC §3.1, so the lowerings can be tested without the front end
//! (policyc-ir must not depend on policyc-sema; end-to-end tests live in the policyc-tests crate).
//!
//! Also used by the benches through `#[path]`.

#![allow(dead_code)]

use policyc_ir::bt::{Bt, BtGoal, BtNode, NodeId, NodeKind};
use policyc_ir::model::{
    AtomPattern, ConditionDef, EntityDef, EntityId, GoalKind, GroundAction, GroundAtom, Model, ParamDef,
    PatternArg, SkillDef, TypeDef, TypeId,
};
use policyc_syntax::Span;

/// A model under construction: declarations by name, as a `.pol` file would write them.
pub struct Domain {
    pub model: Model,
}

/// An argument of an atom in a skill declaration: a parameter name, an entity name, or `_`.
fn pattern(model: &Model, params: &[(&str, &str)], condition: &str, args: &[&str]) -> AtomPattern {
    let condition = model.maybe_condition(condition).unwrap_or_else(|| panic!("no condition {condition}"));
    let args = args
        .iter()
        .map(|&arg| {
            if arg == "_" {
                PatternArg::Wildcard
            } else if let Some(i) = params.iter().position(|(name, _)| *name == arg) {
                PatternArg::Param(i)
            } else {
                PatternArg::Entity(model.maybe_entity(arg).unwrap_or_else(|| panic!("no entity {arg}")))
            }
        })
        .collect();
    AtomPattern { condition, args, span: Span::default() }
}

impl Domain {
    pub fn new() -> Domain {
        Domain { model: Model::default() }
    }

    pub fn ty(&mut self, name: &str, supertype: Option<&str>) -> &mut Self {
        let supertype = supertype.and_then(|s| self.model.maybe_type(s));
        self.model.types.push(TypeDef { name: name.into(), supertype, span: Span::default() });
        self
    }

    pub fn entity(&mut self, name: &str, ty: &str) -> EntityId {
        let ty = self.type_id(ty);
        self.model.entities.push(EntityDef { name: name.into(), ty, span: Span::default() });
        EntityId(self.model.entities.len() as u32 - 1)
    }

    fn type_id(&self, name: &str) -> TypeId {
        self.model.maybe_type(name).unwrap_or_else(|| panic!("no type {name}"))
    }

    pub fn condition(&mut self, name: &str, params: &[(&str, &str)], exclusive: bool) -> &mut Self {
        let params = params
            .iter()
            .map(|(p, t)| ParamDef { name: (*p).into(), ty: self.type_id(t), span: Span::default() })
            .collect();
        self.model.conditions.push(ConditionDef {
            name: name.into(),
            params,
            exclusive,
            span: Span::default(),
        });
        self
    }

    /// `pre`/`post`/`del` as lists of (condition, args) with args naming parameters, entities or `_`.
    #[allow(clippy::type_complexity)]
    pub fn skill(
        &mut self,
        name: &str,
        params: &[(&str, &str)],
        pre: &[(&str, &[&str])],
        post: &[(&str, &[&str])],
        del: &[(&str, &[&str])],
        cost: f64,
    ) -> &mut Self {
        let m = &self.model;
        let pre = pre.iter().map(|(c, a)| pattern(m, params, c, a)).collect();
        let post = post.iter().map(|(c, a)| pattern(m, params, c, a)).collect();
        let del = del.iter().map(|(c, a)| pattern(m, params, c, a)).collect();
        let params = params
            .iter()
            .map(|(p, t)| ParamDef { name: (*p).into(), ty: self.type_id(t), span: Span::default() })
            .collect();
        self.model.skills.push(SkillDef {
            name: name.into(),
            params,
            pre,
            post,
            del,
            cost,
            decorators: Default::default(),
            span: Span::default(),
            decl_span: Span::default(),
        });
        self
    }

    pub fn atom(&self, condition: &str, args: &[&str]) -> GroundAtom {
        GroundAtom {
            condition: self
                .model
                .maybe_condition(condition)
                .unwrap_or_else(|| panic!("no condition {condition}")),
            args: args
                .iter()
                .map(|a| self.model.maybe_entity(a).unwrap_or_else(|| panic!("no entity {a}")))
                .collect(),
        }
    }

    pub fn action(&self, skill: &str, args: &[&str]) -> GroundAction {
        GroundAction {
            skill: self.model.maybe_skill(skill).unwrap_or_else(|| panic!("no skill {skill}")),
            args: args
                .iter()
                .map(|a| self.model.maybe_entity(a).unwrap_or_else(|| panic!("no entity {a}")))
                .collect(),
        }
    }
}

/// Which variant of the moma domain to declare (the paper's development steps change skills).
#[derive(Clone, Copy, Default)]
pub struct MomaOptions {
    /// `Place` also needs `ArmTucked` (the paper's "Tuck Arm subtree").
    pub place_needs_tucked_arm: bool,
    /// Declare `skill SafeMoveTo(target: Object) { post RobotAt(target) cost 2 }`.
    pub safe_move_to: bool,
    /// `Search` takes no argument: one search finds every marker (the scalability
    /// experiment's shape: the paper's FSM has one Search state).
    pub global_search: bool,
}

/// Types, conditions and skills of `stdlib/moma.pol`, in its declaration order.
pub fn moma(options: MomaOptions) -> Domain {
    let mut d = Domain::new();
    d.ty("Location", None).ty("Object", Some("Location"));
    d.condition("RobotAt", &[("target", "Location")], true)
        .condition("InHand", &[("o", "Object")], false)
        .condition("ObjectAt", &[("o", "Object"), ("at", "Location")], false)
        .condition("ArmTucked", &[], false)
        .condition("BatteryOk", &[], false)
        .condition("Docked", &[], false);
    if options.global_search {
        d.condition("Found", &[], false);
    } else {
        d.condition("Found", &[("o", "Object")], false);
    }
    d.condition("Safe", &[], false);
    d.skill("MoveTo", &[("target", "Location")], &[], &[("RobotAt", &["target"])], &[("Docked", &[])], 1.0);
    d.skill(
        "Pick",
        &[("o", "Object")],
        &[("RobotAt", &["o"])],
        &[("InHand", &["o"])],
        &[("ObjectAt", &["o", "_"]), ("ArmTucked", &[])],
        1.0,
    );
    let place_pre: Vec<(&str, &[&str])> = if options.place_needs_tucked_arm {
        vec![("InHand", &["o"]), ("ArmTucked", &[]), ("RobotAt", &["at"])]
    } else {
        vec![("InHand", &["o"]), ("RobotAt", &["at"])]
    };
    d.skill(
        "Place",
        &[("o", "Object"), ("at", "Location")],
        &place_pre,
        &[("ObjectAt", &["o", "at"])],
        &[("InHand", &["o"])],
        1.0,
    );
    d.skill("TuckArm", &[], &[], &[("ArmTucked", &[])], &[], 1.0);
    d.skill("Recharge", &[], &[], &[("BatteryOk", &[])], &[("RobotAt", &["_"]), ("Docked", &[])], 1.0);
    d.skill("Dock", &[], &[], &[("Docked", &[])], &[], 1.0);
    if options.global_search {
        d.skill("Search", &[], &[], &[("Found", &[])], &[], 1.0);
    } else {
        d.skill("Search", &[("o", "Object")], &[], &[("Found", &["o"])], &[], 1.0);
    }
    d.skill("ShutDown", &[], &[], &[("Safe", &[])], &[], 1.0);
    if options.safe_move_to {
        d.skill("SafeMoveTo", &[("target", "Object")], &[], &[("RobotAt", &["target"])], &[], 2.0);
    }
    d
}

/// Ground actions achieving `atom`, sorted by cost (ties keep declaration order).
fn achievers(model: &Model, atom: &GroundAtom) -> Vec<GroundAction> {
    let mut found: Vec<(f64, usize, GroundAction)> = Vec::new();
    for (skill_index, skill) in model.skills.iter().enumerate() {
        for post in &skill.post {
            if post.condition != atom.condition || post.args.len() != atom.args.len() {
                continue;
            }
            let mut binding: Vec<Option<EntityId>> = vec![None; skill.params.len()];
            let mut ok = true;
            for (arg, &entity) in post.args.iter().zip(&atom.args) {
                match *arg {
                    PatternArg::Param(i) => {
                        let ty_ok = model.is_subtype(model.entity(entity).ty, skill.params[i].ty);
                        if !ty_ok || binding[i].is_some_and(|b| b != entity) {
                            ok = false;
                        }
                        binding[i] = Some(entity);
                    }
                    PatternArg::Entity(e) => ok &= e == entity,
                    PatternArg::Wildcard => ok = false,
                }
            }
            if let (true, Some(args)) = (ok, binding.into_iter().collect::<Option<Vec<_>>>()) {
                let action = GroundAction { skill: policyc_ir::model::SkillId(skill_index as u32), args };
                found.push((skill.cost, skill_index, action));
                break;
            }
        }
    }
    found.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    found.into_iter().map(|(_, _, a)| a).collect()
}

struct Builder<'a> {
    model: &'a Model,
    nodes: Vec<BtNode>,
}

impl Builder<'_> {
    fn push(&mut self, kind: NodeKind, parent: Option<NodeId>) -> NodeId {
        self.nodes.push(BtNode { kind, children: Vec::new(), parent, span: Span::default() });
        let id = NodeId(self.nodes.len() as u32 - 1);
        if let Some(p) = parent {
            self.nodes[p.index()].children.push(id);
        }
        id
    }

    /// expand(c) of SPEC §3.1; a condition already being expanded higher up stays a plain check.
    fn expand(&mut self, atom: &GroundAtom, parent: Option<NodeId>, path: &mut Vec<GroundAtom>) -> NodeId {
        let actions = achievers(self.model, atom);
        if actions.is_empty() || path.contains(atom) || path.len() > 32 {
            return self.push(NodeKind::Condition(atom.clone()), parent);
        }
        path.push(atom.clone());
        let fallback = self.push(NodeKind::Fallback, parent);
        self.push(NodeKind::Condition(atom.clone()), Some(fallback));
        for action in actions {
            let skill = self.model.skill(action.skill);
            if skill.pre.is_empty() {
                self.push(NodeKind::Action(action), Some(fallback));
            } else {
                let sequence = self.push(NodeKind::Sequence, Some(fallback));
                for pre in &skill.pre {
                    if let Some(ground) = self.model.maybe_instantiate(pre, &action.args) {
                        self.expand(&ground, Some(sequence), path);
                    }
                }
                self.push(NodeKind::Action(action), Some(sequence));
            }
        }
        path.pop();
        fallback
    }
}

/// The backchained BT of SPEC §3.1 for `goals` (in order), pre-conditions in declared order.
pub fn backchain(model: &Model, task: &str, goals: &[(GoalKind, GroundAtom)]) -> Bt {
    let mut builder = Builder { model, nodes: Vec::new() };
    let mut bt_goals = Vec::new();
    if goals.len() == 1 {
        let subtree = builder.expand(&goals[0].1, None, &mut Vec::new());
        bt_goals.push(BtGoal { kind: goals[0].0, atom: goals[0].1.clone(), subtree, span: Span::default() });
    } else {
        let root = builder.push(NodeKind::Sequence, None);
        for (kind, atom) in goals {
            let subtree = builder.expand(atom, Some(root), &mut Vec::new());
            bt_goals.push(BtGoal { kind: *kind, atom: atom.clone(), subtree, span: Span::default() });
        }
    }
    Bt { task: task.into(), nodes: builder.nodes, goals: bt_goals }
}

/// A task of the paper's development steps (SPEC examples), with its model.
pub struct Case {
    pub name: &'static str,
    pub model: Model,
    pub bt: Bt,
}

/// The paper's development steps over the baseline fetch task.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    Baseline,
    Tuck,
    SafeMove,
    Dock,
    Recharge,
    RechargeDock,
}

pub fn fetch_case(step: Step) -> Case {
    let options = MomaOptions {
        place_needs_tucked_arm: step == Step::Tuck,
        safe_move_to: step == Step::SafeMove,
        global_search: false,
    };
    let mut d = moma(options);
    d.entity("cube", "Object");
    d.entity("delivery", "Location");
    let mut goals = Vec::new();
    if matches!(step, Step::Recharge | Step::RechargeDock) {
        goals.push((GoalKind::Always, d.atom("BatteryOk", &[])));
    }
    goals.push((GoalKind::Achieve, d.atom("ObjectAt", &["cube", "delivery"])));
    if matches!(step, Step::Dock | Step::RechargeDock) {
        goals.push((GoalKind::Achieve, d.atom("Docked", &[])));
    }
    let bt = backchain(&d.model, "Fetch", &goals);
    Case { name: "fetch", model: d.model, bt }
}

/// The scalability experiment's task as the paper's figure draws it: search once (`goal
/// Found`), fetch `cubes` cubes to the delivery station, dock; with `recharge`, an
/// `always BatteryOk` goal first. Five cubes: FSM 24 nodes / 90 edges, with recharge 25 / 115.
pub fn five_cubes_case(cubes: usize, recharge: bool) -> Case {
    cubes_case(cubes, recharge, true)
}

/// [`five_cubes_case`] with the stdlib's per-object `Search(o)`: one `Found(o)` Fallback per
/// cube (`five_cubes_per_object.pol`, `five_cubes_recharge_per_object.pol`).
pub fn five_cubes_per_object_case(cubes: usize, recharge: bool) -> Case {
    cubes_case(cubes, recharge, false)
}

fn cubes_case(cubes: usize, recharge: bool, global_search: bool) -> Case {
    let mut d = moma(MomaOptions { global_search, ..MomaOptions::default() });
    let names: Vec<String> = (1..=cubes).map(|i| format!("cube{i}")).collect();
    for name in &names {
        d.entity(name, "Object");
    }
    d.entity("delivery", "Location");
    let mut goals = Vec::new();
    if recharge {
        goals.push((GoalKind::Always, d.atom("BatteryOk", &[])));
    }
    if global_search {
        goals.push((GoalKind::Achieve, d.atom("Found", &[])));
    } else {
        for name in &names {
            goals.push((GoalKind::Achieve, d.atom("Found", &[name])));
        }
    }
    for name in &names {
        goals.push((GoalKind::Achieve, d.atom("ObjectAt", &[name, "delivery"])));
    }
    goals.push((GoalKind::Achieve, d.atom("Docked", &[])));
    let bt = backchain(&d.model, "CleanUp", &goals);
    Case { name: "five-cubes", model: d.model, bt }
}

/// `goals` copies of the baseline shape over distinct cubes and delivery stations (with
/// `recharge`, an `always BatteryOk` goal first).
pub fn many_goals_case(goals: usize, recharge: bool) -> Case {
    let mut d = moma(MomaOptions::default());
    let mut atoms = Vec::new();
    if recharge {
        atoms.push((GoalKind::Always, d.atom("BatteryOk", &[])));
    }
    for i in 0..goals {
        let cube = format!("cube{i}");
        let station = format!("station{i}");
        d.entity(&cube, "Object");
        d.entity(&station, "Location");
        atoms.push((GoalKind::Achieve, d.atom("ObjectAt", &[&cube, &station])));
    }
    let bt = backchain(&d.model, "Many", &atoms);
    Case { name: "many", model: d.model, bt }
}

/// always_N.pol: `always P(x) for x: T` over `n` entities, then `goal G`.
pub fn many_always(n: usize) -> Case {
    let mut d = Domain::new();
    d.ty("T", None);
    let names: Vec<String> = (0..n).map(|i| format!("e{i}")).collect();
    for name in &names {
        d.entity(name, "T");
    }
    d.condition("P", &[("x", "T")], false).condition("G", &[], false);
    d.skill("S", &[("x", "T")], &[], &[("P", &["x"])], &[], 1.0);
    d.skill("F", &[], &[], &[("G", &[])], &[], 1.0);
    let mut goals: Vec<_> = names.iter().map(|name| (GoalKind::Always, d.atom("P", &[name]))).collect();
    goals.push((GoalKind::Achieve, d.atom("G", &[])));
    let bt = backchain(&d.model, "Main", &goals);
    Case { name: "many_always", model: d.model, bt }
}
