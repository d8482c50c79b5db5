//! Declarations of the model written back as `.pol` text, for hovers and completion details:
//! `skill Place(o: Object, at: Location)`, `InHand(o)`, `entity cube: Object`.

use policyc_ir::model::{
    format_duration_ms, AtomPattern, ConditionId, EntityId, Model, ParamDef, PatternArg, SkillDef, SkillId,
    TypeId,
};

fn type_name(model: &Model, ty: TypeId) -> &str {
    model.types.get(ty.index()).map_or("?", |t| t.name.as_str())
}

fn params_text(model: &Model, params: &[ParamDef]) -> String {
    if params.is_empty() {
        return String::new();
    }
    let params: Vec<String> =
        params.iter().map(|p| format!("{}: {}", p.name, type_name(model, p.ty))).collect();
    format!("({})", params.join(", "))
}

pub fn skill_signature(model: &Model, skill: SkillId) -> String {
    let Some(skill) = model.skills.get(skill.index()) else { return String::new() };
    format!("skill {}{}", skill.name, params_text(model, &skill.params))
}

pub fn condition_signature(model: &Model, condition: ConditionId) -> String {
    let Some(condition) = model.conditions.get(condition.index()) else { return String::new() };
    let exclusive = if condition.exclusive { " exclusive" } else { "" };
    format!("condition {}{}{exclusive}", condition.name, params_text(model, &condition.params))
}

pub fn type_declaration(model: &Model, ty: TypeId) -> String {
    let Some(def) = model.types.get(ty.index()) else { return String::new() };
    match def.supertype {
        Some(supertype) => format!("type {}: {}", def.name, type_name(model, supertype)),
        None => format!("type {}", def.name),
    }
}

pub fn entity_declaration(model: &Model, entity: EntityId) -> String {
    let Some(def) = model.entities.get(entity.index()) else { return String::new() };
    format!("entity {}: {}", def.name, type_name(model, def.ty))
}

/// `Object: Location`: a type and its chain of supertypes, for an entity's hover.
pub fn type_chain(model: &Model, ty: TypeId) -> String {
    let mut names = vec![type_name(model, ty).to_string()];
    let mut current = model.types.get(ty.index()).and_then(|t| t.supertype);
    // Bounded by the number of types: a (reported) cycle cannot loop forever.
    for _ in 0..model.types.len() {
        let Some(next) = current else { break };
        names.push(type_name(model, next).to_string());
        current = model.types.get(next.index()).and_then(|t| t.supertype);
    }
    names.join(": ")
}

/// An atom of a skill, with the skill's parameter names: `ObjectAt(o, _)`.
pub fn pattern_text(model: &Model, skill: &SkillDef, pattern: &AtomPattern) -> String {
    let head = model.conditions.get(pattern.condition.index()).map_or("?", |c| c.name.as_str());
    if pattern.args.is_empty() {
        return head.to_string();
    }
    let args: Vec<&str> = pattern
        .args
        .iter()
        .map(|arg| match *arg {
            PatternArg::Param(i) => skill.params.get(i).map_or("?", |p| p.name.as_str()),
            PatternArg::Entity(e) => model.entities.get(e.index()).map_or("?", |d| d.name.as_str()),
            PatternArg::Wildcard => "_",
        })
        .collect();
    format!("{head}({})", args.join(", "))
}

pub fn patterns_text(model: &Model, skill: &SkillDef, patterns: &[AtomPattern]) -> String {
    patterns.iter().map(|p| pattern_text(model, skill, p)).collect::<Vec<_>>().join(", ")
}

/// The whole skill as a `.pol` block: signature, clauses, cost.
pub fn skill_block(model: &Model, id: SkillId) -> String {
    let Some(skill) = model.skills.get(id.index()) else { return String::new() };
    let mut text = format!("{} {{\n", skill_signature(model, id));
    for (keyword, patterns) in [("pre ", &skill.pre), ("post", &skill.post), ("del ", &skill.del)] {
        if !patterns.is_empty() {
            text.push_str(&format!("    {keyword} {}\n", patterns_text(model, skill, patterns)));
        }
    }
    text.push_str(&format!("    cost {}\n", skill.cost));
    if let Some(retry) = skill.decorators.retry {
        text.push_str(&format!("    retry {retry}\n"));
        if skill.decorators.backoff_ms > 0 {
            text.push_str(&format!("    backoff {}\n", format_duration_ms(skill.decorators.backoff_ms)));
        }
    }
    if let Some(timeout) = skill.decorators.timeout_ms {
        text.push_str(&format!("    timeout {}\n", format_duration_ms(timeout)));
    }
    text.push('}');
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use policyc_ir::model::{ConditionDef, EntityDef, TypeDef};
    use policyc_syntax::Span;

    fn model() -> Model {
        let span = Span::default();
        let param = |name: &str, ty: u32| ParamDef { name: name.into(), ty: TypeId(ty), span };
        let atom = |condition: u32, args: Vec<PatternArg>| AtomPattern {
            condition: ConditionId(condition),
            args,
            span,
        };
        Model {
            types: vec![
                TypeDef { name: "Location".into(), supertype: None, span },
                TypeDef { name: "Object".into(), supertype: Some(TypeId(0)), span },
            ],
            entities: vec![EntityDef { name: "cube".into(), ty: TypeId(1), span }],
            conditions: vec![
                ConditionDef {
                    name: "RobotAt".into(),
                    params: vec![param("target", 0)],
                    exclusive: true,
                    span,
                },
                ConditionDef { name: "InHand".into(), params: vec![param("o", 1)], exclusive: false, span },
                ConditionDef {
                    name: "ObjectAt".into(),
                    params: vec![param("o", 1), param("at", 0)],
                    exclusive: false,
                    span,
                },
            ],
            skills: vec![SkillDef {
                name: "Pick".into(),
                params: vec![param("o", 1)],
                pre: vec![atom(0, vec![PatternArg::Param(0)])],
                post: vec![atom(1, vec![PatternArg::Param(0)])],
                del: vec![atom(2, vec![PatternArg::Param(0), PatternArg::Wildcard])],
                cost: 1.5,
                decorators: Default::default(),
                span,
                decl_span: span,
            }],
            tasks: Vec::new(),
        }
    }

    #[test]
    fn declarations_read_back_as_source() {
        let model = model();
        assert_eq!(skill_signature(&model, SkillId(0)), "skill Pick(o: Object)");
        assert_eq!(
            condition_signature(&model, ConditionId(0)),
            "condition RobotAt(target: Location) exclusive"
        );
        assert_eq!(type_declaration(&model, TypeId(1)), "type Object: Location");
        assert_eq!(entity_declaration(&model, EntityId(0)), "entity cube: Object");
        assert_eq!(type_chain(&model, TypeId(1)), "Object: Location");
    }

    #[test]
    fn a_skill_block_lists_its_clauses_with_parameter_names() {
        let model = model();
        assert_eq!(
            skill_block(&model, SkillId(0)),
            "skill Pick(o: Object) {\n    pre  RobotAt(o)\n    post InHand(o)\n    del  ObjectAt(o, _)\n    cost 1.5\n}"
        );
    }
}
