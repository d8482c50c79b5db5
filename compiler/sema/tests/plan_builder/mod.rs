//! A small builder of [`Model`]s for planner tests, so the planner can be tested without the
//! parser and resolver: declarations are written as compact strings (`"Place(o: Object, at: Location)"`,
//! `"InHand(o)"`) and every declaration and atom gets its own synthetic span.
//!
//! Test-only code: malformed builder input panics, which fails the test that wrote it.
#![allow(dead_code, clippy::unwrap_used)]

use policyc_ir::model::{
    AtomPattern, ConditionDef, EntityDef, Goal, GoalKind, GroundAtom, Model, ParamDef, PatternArg, SkillDef,
    Task, TypeDef,
};
use policyc_syntax::{FileId, Span};

pub struct ModelBuilder {
    model: Model,
    next_offset: u32,
}

/// One goal line of a task.
pub enum GoalSpec<'a> {
    /// `goal ObjectAt(cube, delivery)`.
    Achieve(&'a str),
    /// `always BatteryOk`.
    Always(&'a str),
    /// `goal ObjectAt(o, delivery) for o: Object` — (atom, variable, type).
    For(&'a str, &'a str, &'a str),
}

/// `Name(a, b)` → ("Name", ["a", "b"]).
fn split_atom(text: &str) -> (String, Vec<String>) {
    match text.find('(') {
        None => (text.trim().to_string(), Vec::new()),
        Some(open) => {
            let name = text[..open].trim().to_string();
            let inner = text[open + 1..].trim_end().trim_end_matches(')');
            let args = inner.split(',').map(|a| a.trim().to_string()).filter(|a| !a.is_empty()).collect();
            (name, args)
        }
    }
}

impl Default for ModelBuilder {
    fn default() -> Self {
        ModelBuilder::new()
    }
}

impl ModelBuilder {
    pub fn new() -> ModelBuilder {
        ModelBuilder { model: Model::default(), next_offset: 0 }
    }

    /// The stdlib's domain (stdlib/moma.pol).
    pub fn moma() -> ModelBuilder {
        ModelBuilder::moma_except(&[])
    }

    /// The stdlib's domain without the skills named in `skipped` (a test declares its own).
    pub fn moma_except(skipped: &[&str]) -> ModelBuilder {
        let mut b = ModelBuilder::new();
        b.ty("Location", None).ty("Object", Some("Location"));
        b.condition("RobotAt(target: Location)", true)
            .condition("InHand(o: Object)", false)
            .condition("ObjectAt(o: Object, at: Location)", false)
            .condition("ArmTucked", false)
            .condition("BatteryOk", false)
            .condition("Docked", false)
            .condition("Found(o: Object)", false)
            .condition("Safe", false);
        type SkillSpec<'a> = (&'a str, &'a [&'a str], &'a [&'a str], &'a [&'a str]);
        let skills: [SkillSpec<'_>; 8] = [
            ("MoveTo(target: Location)", &[], &["RobotAt(target)"], &["Docked"]),
            ("Pick(o: Object)", &["RobotAt(o)"], &["InHand(o)"], &["ObjectAt(o, _)", "ArmTucked"]),
            (
                "Place(o: Object, at: Location)",
                &["InHand(o)", "RobotAt(at)"],
                &["ObjectAt(o, at)"],
                &["InHand(o)"],
            ),
            ("TuckArm", &[], &["ArmTucked"], &[]),
            ("Recharge", &[], &["BatteryOk"], &["RobotAt(_)", "Docked"]),
            ("Dock", &[], &["Docked"], &[]),
            ("Search(o: Object)", &[], &["Found(o)"], &[]),
            ("ShutDown", &[], &["Safe"], &[]),
        ];
        for (signature, pre, post, del) in skills {
            if !skipped.iter().any(|s| signature.starts_with(&format!("{s}(")) || signature == *s) {
                b.skill(signature, pre, post, del, 1.0);
            }
        }
        b
    }

    pub fn span(&mut self, len: u32) -> Span {
        let start = self.next_offset;
        self.next_offset += len + 1;
        Span { file: FileId(0), start, end: start + len }
    }

    fn type_id(&self, name: &str) -> policyc_ir::model::TypeId {
        self.model.maybe_type(name).unwrap_or_else(|| panic!("unknown type {name}"))
    }

    pub fn ty(&mut self, name: &str, supertype: Option<&str>) -> &mut Self {
        let supertype = supertype.map(|s| self.type_id(s));
        let span = self.span(name.len() as u32);
        self.model.types.push(TypeDef { name: name.into(), supertype, span });
        self
    }

    pub fn entities(&mut self, names: &[&str], ty: &str) -> &mut Self {
        let ty = self.type_id(ty);
        for name in names {
            let span = self.span(name.len() as u32);
            self.model.entities.push(EntityDef { name: name.to_string(), ty, span });
        }
        self
    }

    fn params(&mut self, signature: &str) -> (String, Vec<ParamDef>) {
        let (name, args) = split_atom(signature);
        let params = args
            .iter()
            .map(|arg| {
                let (param, ty) = arg.split_once(':').unwrap();
                let ty = self.type_id(ty.trim());
                let span = self.span(param.trim().len() as u32);
                ParamDef { name: param.trim().to_string(), ty, span }
            })
            .collect();
        (name, params)
    }

    pub fn condition(&mut self, signature: &str, exclusive: bool) -> &mut Self {
        let (name, params) = self.params(signature);
        let span = self.span(name.len() as u32);
        self.model.conditions.push(ConditionDef { name, params, exclusive, span });
        self
    }

    fn pattern(&mut self, text: &str, params: &[ParamDef]) -> AtomPattern {
        let (name, args) = split_atom(text);
        let condition =
            self.model.maybe_condition(&name).unwrap_or_else(|| panic!("unknown condition {name}"));
        let args = args
            .iter()
            .map(|arg| {
                if arg == "_" {
                    PatternArg::Wildcard
                } else if let Some(i) = params.iter().position(|p| &p.name == arg) {
                    PatternArg::Param(i)
                } else {
                    PatternArg::Entity(
                        self.model.maybe_entity(arg).unwrap_or_else(|| panic!("unknown name {arg}")),
                    )
                }
            })
            .collect();
        let span = self.span(text.len() as u32);
        AtomPattern { condition, args, span }
    }

    pub fn skill(
        &mut self,
        signature: &str,
        pre: &[&str],
        post: &[&str],
        del: &[&str],
        cost: f64,
    ) -> &mut Self {
        let start = self.next_offset;
        let (name, params) = self.params(signature);
        let span = self.span(name.len() as u32);
        let pre = pre.iter().map(|a| self.pattern(a, &params)).collect();
        let post = post.iter().map(|a| self.pattern(a, &params)).collect();
        let del = del.iter().map(|a| self.pattern(a, &params)).collect();
        let decl_span = Span { file: FileId(0), start, end: self.next_offset };
        self.model.skills.push(SkillDef {
            name,
            params,
            pre,
            post,
            del,
            cost,
            decorators: Default::default(),
            span,
            decl_span,
        });
        self
    }

    pub fn ground(&self, text: &str) -> GroundAtom {
        let (name, args) = split_atom(text);
        let condition =
            self.model.maybe_condition(&name).unwrap_or_else(|| panic!("unknown condition {name}"));
        let args = args
            .iter()
            .map(|a| self.model.maybe_entity(a).unwrap_or_else(|| panic!("unknown entity {a}")))
            .collect();
        GroundAtom { condition, args }
    }

    pub fn task(&mut self, name: &str, goals: &[GoalSpec<'_>]) -> &mut Self {
        let start = self.next_offset;
        let mut model_goals = Vec::new();
        for spec in goals {
            let (kind, text, var) = match *spec {
                GoalSpec::Achieve(text) => (GoalKind::Achieve, text, None),
                GoalSpec::Always(text) => (GoalKind::Always, text, None),
                GoalSpec::For(text, var, ty) => (GoalKind::Achieve, text, Some((var, ty))),
            };
            let span = self.span(text.len() as u32 + 5);
            let atom_span = Span { file: span.file, start: span.start + 5, end: span.end };
            match var {
                None => {
                    let atom = self.ground(text);
                    model_goals.push(Goal { kind, atom, span, atom_span });
                }
                Some((var, ty)) => {
                    let ty = self.type_id(ty);
                    let entities: Vec<String> =
                        self.model.entities_of(ty).map(|e| self.model.entity(e).name.clone()).collect();
                    for entity in entities {
                        let (head, args) = split_atom(text);
                        let args: Vec<String> =
                            args.into_iter().map(|a| if a == var { entity.clone() } else { a }).collect();
                        let atom = self.ground(&format!("{head}({})", args.join(", ")));
                        model_goals.push(Goal { kind, atom, span, atom_span });
                    }
                }
            }
        }
        let span = Span { file: FileId(0), start, end: self.next_offset };
        self.model.tasks.push(Task { name: name.into(), goals: model_goals, span });
        self
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn build(&self) -> Model {
        self.model.clone()
    }
}
