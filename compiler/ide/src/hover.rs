//! Hover: what the name under the cursor is. A skill shows its signature, pre, post, del and
//! cost; a condition the skills that achieve it and those that falsify it (from
//! `policyc_sema::falsify`); an entity its type; a type its entities. The `//` comment above a
//! declaration is its doc. `retry`, `backoff` and `timeout` explain themselves.

use crate::describe;
use crate::FileAnalysis;
use policyc_ir::model::{ConditionId, Model, SkillId, TypeId};
use policyc_sema::falsify::{self, Undo};
use policyc_sema::Symbol;
use policyc_syntax::lexer::Token;
use policyc_syntax::{ast, Span};

/// What a hover shows: Markdown, about the name (or keyword) at `range` of the analysed file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Hover {
    pub range: Span,
    pub markdown: String,
}

/// At most this many entities or goals are listed in one hover.
const LIST_LIMIT: usize = 20;

/// The hover at byte `offset`; `None` on whitespace, punctuation or an unresolved name.
pub fn hover(analysis: &FileAnalysis, offset: usize) -> Option<Hover> {
    let offset = analysis.clamp(offset);
    if let Some((markdown, range)) = decorator_keyword_at(analysis, offset) {
        return Some(Hover { range, markdown });
    }
    let (symbol, range) = analysis.maybe_symbol_at(offset)?;
    let markdown = describe_symbol(analysis, symbol)?;
    Some(Hover { range, markdown })
}

/// What `retry`, `backoff` and `timeout` do, when the cursor is on one of the keywords.
fn decorator_keyword_at(analysis: &FileAnalysis, offset: usize) -> Option<(String, Span)> {
    let lexed = policyc_syntax::lexer::lex(analysis.file(), analysis.text());
    let token =
        lexed.tokens.iter().find(|t| (t.span.start as usize..=t.span.end as usize).contains(&offset))?;
    let doc = match token.token {
        Token::Retry => {
            "`retry N`: after a failure, N more attempts (each after the `backoff`). When the last one \
             fails the failure is final for this activation: the Fallback above moves on to the next \
             alternative, and with none left the run ends with `failure`. Without `retry` a failing \
             skill is restarted on the next tick."
        }
        Token::Backoff => {
            "`backoff D` (`500ms`, `2s`): wait D of world time before each retry. A condition that \
             becomes true while waiting ends the wait; halting the skill cancels the timer."
        }
        Token::Timeout => {
            "`timeout D` (`500ms`, `2s`): an attempt running longer than D of world time is cancelled \
             and counts as a failure (then `retry` decides)."
        }
        _ => return None,
    };
    Some((format!("{doc}\n\nSame meaning on every target (README \"Retry, backoff, timeout\")."), token.span))
}

fn code_block(text: &str) -> String {
    format!("```pol\n{text}\n```")
}

/// Markdown for one symbol; `None` if the model has no such entry (a stale index).
fn describe_symbol(analysis: &FileAnalysis, symbol: Symbol) -> Option<String> {
    let model = &analysis.model();
    let mut sections = match symbol {
        Symbol::Skill(id) => {
            model.skills.get(id.index())?;
            vec![code_block(&describe::skill_block(model, id))]
        }
        Symbol::Condition(id) => {
            model.conditions.get(id.index())?;
            let mut sections = vec![code_block(&describe::condition_signature(model, id))];
            sections.extend(condition_effects(model, id));
            sections
        }
        Symbol::Entity(id) => {
            let entity = model.entities.get(id.index())?;
            vec![
                code_block(&describe::entity_declaration(model, id)),
                format!("type `{}`", describe::type_chain(model, entity.ty)),
            ]
        }
        Symbol::Type(id) => {
            model.types.get(id.index())?;
            let mut sections = vec![code_block(&describe::type_declaration(model, id))];
            sections.push(entities_line(model, id));
            sections
        }
        Symbol::SkillParam(skill, index) => {
            let param = model.skills.get(skill.index())?.params.get(index as usize)?;
            let ty = model.types.get(param.ty.index()).map_or("?", |t| t.name.as_str());
            vec![
                code_block(&format!("{}: {ty}", param.name)),
                format!("parameter of `{}`", describe::skill_signature(model, skill)),
            ]
        }
        Symbol::ConditionParam(condition, index) => {
            let param = model.conditions.get(condition.index())?.params.get(index as usize)?;
            let ty = model.types.get(param.ty.index()).map_or("?", |t| t.name.as_str());
            vec![
                code_block(&format!("{}: {ty}", param.name)),
                format!("parameter of `{}`", describe::condition_signature(model, condition)),
            ]
        }
        Symbol::ForVar { task, goal } => for_variable(analysis, task as usize, goal as usize)?,
        Symbol::Task(index) => {
            let task = model.tasks.get(index as usize)?;
            let goals: Vec<String> = task
                .goals
                .iter()
                .take(LIST_LIMIT)
                .enumerate()
                .map(|(i, goal)| {
                    let keyword = match goal.kind {
                        policyc_ir::model::GoalKind::Always => "always",
                        policyc_ir::model::GoalKind::Achieve => "goal",
                    };
                    format!("{}. {keyword} `{}`", i + 1, model.atom_name(&goal.atom))
                })
                .collect();
            let more = more_line(task.goals.len());
            let mut sections = vec![code_block(&format!("task {}", task.name))];
            if goals.is_empty() {
                sections.push("no goals".to_string());
            } else {
                sections.push(format!("Goals, in priority order:\n\n{}{more}", goals.join("\n")));
            }
            sections
        }
        Symbol::Module(file) => {
            let source = analysis.sources().iter().find(|(id, _)| *id == file).map(|(_, s)| s)?;
            let skills = model.skills.iter().filter(|s| s.span.file == file).count();
            let conditions = model.conditions.iter().filter(|c| c.span.file == file).count();
            let types = model.types.iter().filter(|t| t.span.file == file).count();
            let what = if source.name == policyc_sema::MOMA_NAME {
                "the embedded standard library"
            } else {
                "module"
            };
            vec![format!("{what} `{}`: {types} types, {conditions} conditions, {skills} skills", source.name)]
        }
    };
    if let Some(definition) = analysis.maybe_definition(symbol) {
        if let Some(doc) = leading_comment(analysis, definition) {
            sections.insert(1, doc);
        }
        if definition.file != analysis.file() {
            let name = &analysis.sources().get(definition.file).name;
            sections.push(format!("*declared in `{name}`*"));
        }
    }
    Some(sections.join("\n\n---\n\n"))
}

/// Which skills make a condition true, and which make it false: the condition-level view of
/// `policyc_sema::falsify` (its `achieving_posts` and `undo_patterns`: a `del` of the
/// condition, or for an `exclusive` condition a `post` that displaces the other instances).
fn condition_effects(model: &Model, id: ConditionId) -> Vec<String> {
    let mut achieved = Vec::new();
    let mut falsified = Vec::new();
    for (index, skill) in model.skills.iter().enumerate() {
        let skill_id = SkillId(index as u32);
        let signature = describe::skill_signature(model, skill_id);
        for post in falsify::achieving_posts(model, skill_id, id) {
            let cost = if skill.cost == 1.0 { String::new() } else { format!(", cost {}", skill.cost) };
            achieved.push(format!(
                "- `{signature}` — post `{}`{cost}",
                describe::pattern_text(model, skill, post)
            ));
        }
        let undoes: Vec<Undo<'_>> =
            falsify::undo_patterns(model, skill_id).filter(|undo| undo.pattern().condition == id).collect();
        // A skill's displacing posts are listed before its dels.
        for undo in undoes.iter().filter(|undo| matches!(undo, Undo::Displaces(_))) {
            falsified.push(format!(
                "- `{signature}` — post `{}` displaces every other instance (exclusive)",
                describe::pattern_text(model, skill, undo.pattern())
            ));
        }
        for undo in undoes.iter().filter(|undo| matches!(undo, Undo::Deletes(_))) {
            falsified.push(format!(
                "- `{signature}` — del `{}`",
                describe::pattern_text(model, skill, undo.pattern())
            ));
        }
    }
    let achieved = if achieved.is_empty() {
        "**Achieved by:** no skill (it stays a plain check)".to_string()
    } else {
        format!("**Achieved by:**\n{}", achieved.join("\n"))
    };
    let falsified = if falsified.is_empty() {
        "**Falsified by:** no skill".to_string()
    } else {
        format!("**Falsified by:**\n{}", falsified.join("\n"))
    };
    vec![achieved, falsified]
}

fn more_line(total: usize) -> String {
    if total > LIST_LIMIT {
        format!("\n\n… and {} more", total - LIST_LIMIT)
    } else {
        String::new()
    }
}

fn entities_line(model: &Model, ty: TypeId) -> String {
    let all: Vec<String> = model.entities_of(ty).map(|e| format!("`{}`", model.entity(e).name)).collect();
    if all.is_empty() {
        return "no entities of this type".to_string();
    }
    let shown: Vec<String> = all.iter().take(LIST_LIMIT).cloned().collect();
    format!("entities: {}{}", shown.join(", "), more_line(all.len()))
}

/// `for o: Object` of goal `goal` (AST index) in task `task` (model index).
fn for_variable(analysis: &FileAnalysis, task: usize, goal: usize) -> Option<Vec<String>> {
    let model = &analysis.model();
    let task_name = &model.tasks.get(task)?.name;
    let decl = analysis.ast()?.items.iter().find_map(|item| match item {
        ast::Item::Task(decl) if decl.name.name == *task_name => Some(decl),
        _ => None,
    })?;
    let clause = decl.goals.get(goal)?.for_clause.as_ref()?;
    let mut sections = vec![code_block(&format!("for {}: {}", clause.var.name, clause.ty.name))];
    if let Some(ty) = model.maybe_type(&clause.ty.name) {
        sections.push(entities_line(model, ty));
    }
    Some(sections)
}

/// The `//` lines directly above the line of `definition`, as the declaration's documentation.
fn leading_comment(analysis: &FileAnalysis, definition: Span) -> Option<String> {
    let source = analysis.sources().iter().find(|(id, _)| *id == definition.file).map(|(_, s)| s)?;
    let (line, _) = source.line_col(definition.start as usize);
    let mut lines = Vec::new();
    // Walk up at most a screenful of comment lines.
    for above in (line.saturating_sub(40)..line).rev() {
        let start = source.line_start(above);
        let end = source.line_start(above + 1);
        let text = source.text.get(start..end).unwrap_or("").trim();
        match text.strip_prefix("//") {
            Some(comment) => lines.push(comment.trim().to_string()),
            None => break,
        }
    }
    if lines.is_empty() {
        return None;
    }
    lines.reverse();
    Some(lines.join("\n"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{analyze_at, nth};
    use policyc_ir::model::{EntityId, GroundAction, GroundAtom};

    /// A local domain: `Teleport` both displaces `RobotAt` (exclusive) and deletes it.
    const DOMAIN: &str = "type Location
type Object: Location

// Where the robot is.
// At one place at a time.
condition RobotAt(target: Location) exclusive
condition InHand(o: Object)

skill MoveTo(target: Location) { post RobotAt(target) }
skill Teleport(from: Location, to: Location) { post RobotAt(to) del RobotAt(from) cost 5 }
skill Pick(o: Object) { pre RobotAt(o) post InHand(o) }
skill Drop(o: Object) { del InHand(o) }

entity kübel: Object
entity delivery: Location

task Fetch { goal InHand(kübel) }
";

    fn hover_at(source: &str) -> Option<Hover> {
        let (analysis, offset) = analyze_at(source);
        hover(&analysis, offset)
    }

    #[test]
    fn a_condition_lists_its_achievers_and_falsifiers_with_its_doc_comment() {
        let source = DOMAIN.replacen("condition RobotAt", "condition Robot|At", 1);
        let Some(hover) = hover_at(&source) else { panic!("a hover on RobotAt") };
        let expected = "```pol\ncondition RobotAt(target: Location) exclusive\n```\n\n---\n\n\
                        Where the robot is.\nAt one place at a time.\n\n---\n\n\
                        **Achieved by:**\n\
                        - `skill MoveTo(target: Location)` — post `RobotAt(target)`\n\
                        - `skill Teleport(from: Location, to: Location)` — post `RobotAt(to)`, cost 5\n\n---\n\n\
                        **Falsified by:**\n\
                        - `skill MoveTo(target: Location)` — post `RobotAt(target)` displaces every other instance (exclusive)\n\
                        - `skill Teleport(from: Location, to: Location)` — post `RobotAt(to)` displaces every other instance (exclusive)\n\
                        - `skill Teleport(from: Location, to: Location)` — del `RobotAt(from)`";
        assert_eq!(hover.markdown, expected);
        let text = DOMAIN;
        let declaration = nth(text, "RobotAt", 0);
        assert_eq!(hover.range.range(), declaration);
    }

    /// The skills a condition's hover names as falsifiers are exactly those with a ground
    /// instance that `policyc_sema::falsify::falsifies` says makes one of its atoms false.
    #[test]
    fn the_falsifiers_agree_with_the_ground_falsifies_relation() {
        let analysis = crate::FileAnalysis::analyze("test.pol", DOMAIN);
        let model = analysis.model();
        let entities: Vec<EntityId> = (0..model.entities.len() as u32).map(EntityId).collect();
        let tuples = |arity: usize| -> Vec<Vec<EntityId>> {
            (0..arity).fold(vec![Vec::new()], |tuples, _| {
                tuples
                    .iter()
                    .flat_map(|t| entities.iter().map(move |e| [t.clone(), vec![*e]].concat()))
                    .collect()
            })
        };
        for (c, condition) in model.conditions.iter().enumerate() {
            let condition_id = ConditionId(c as u32);
            let effects = condition_effects(model, condition_id);
            let listed: Vec<&str> = model
                .skills
                .iter()
                .map(|s| s.name.as_str())
                .filter(|name| effects[1].contains(&format!("`skill {name}")))
                .collect();
            let ground: Vec<&str> = model
                .skills
                .iter()
                .enumerate()
                .filter(|(s, skill)| {
                    tuples(skill.params.len()).into_iter().any(|args| {
                        let action = GroundAction { skill: SkillId(*s as u32), args };
                        tuples(condition.params.len()).into_iter().any(|atom_args| {
                            let atom = GroundAtom { condition: condition_id, args: atom_args };
                            falsify::falsifies(model, &action, &atom)
                        })
                    })
                })
                .map(|(_, skill)| skill.name.as_str())
                .collect();
            assert_eq!(listed, ground, "{}", condition.name);
        }
    }

    #[test]
    fn a_hover_range_is_the_name_in_bytes_after_non_ascii_text() {
        let source = DOMAIN.replacen("goal InHand(kübel)", "goal InHand(kü|bel)", 1);
        let Some(hover) = hover_at(&source) else { panic!("a hover on kübel") };
        // `kübel` is 6 bytes (ü is 2); the LSP turns this into 5 UTF-16 units.
        assert_eq!(hover.range.range(), nth(DOMAIN, "kübel", 1));
        assert_eq!(hover.range.len(), 6);
        assert!(hover.markdown.contains("entity kübel: Object"), "{}", hover.markdown);
        assert!(hover.markdown.contains("type `Object: Location`"), "{}", hover.markdown);
    }

    #[test]
    fn skills_stdlib_names_keywords_and_whitespace() {
        let skill = hover_at(&DOMAIN.replacen("skill Teleport", "skill Tele|port", 1)).map(|h| h.markdown);
        assert_eq!(
            skill.as_deref(),
            Some(
                "```pol\nskill Teleport(from: Location, to: Location) {\n    post RobotAt(to)\n    \
                 del  RobotAt(from)\n    cost 5\n}\n```"
            )
        );
        let stdlib = hover_at("use moma\nentity a: Obj|ect\n").map(|h| h.markdown).unwrap_or_default();
        assert!(stdlib.contains("type Object: Location"), "{stdlib}");
        assert!(stdlib.ends_with("*declared in `<stdlib>/moma.pol`*"), "{stdlib}");
        let keyword = hover_at("use moma\nskill S { post BatteryOk re|try 2 }\n");
        assert!(keyword.is_some_and(|h| h.markdown.starts_with("`retry N`")));
        assert_eq!(hover_at(DOMAIN.replacen("\n\nskill MoveTo", "\n|\nskill MoveTo", 1).as_str()), None);
    }

    #[test]
    fn an_offset_past_the_end_is_clamped() {
        let analysis = crate::FileAnalysis::analyze("test.pol", "type A");
        let Some(hover) = hover(&analysis, usize::MAX) else { panic!("the name at the end") };
        assert_eq!(hover.range.range(), 5..6);
    }
}
