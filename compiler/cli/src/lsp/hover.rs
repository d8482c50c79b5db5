//! `textDocument/hover`: what the name under the cursor is. A skill shows its signature, pre,
//! post, del and cost; a condition the skills that achieve it and those that falsify it; an
//! entity its type; a type its entities. The `//` comment above a declaration is its doc.

use super::describe;
use super::snapshot::Snapshot;
use lsp_types::{Hover, HoverContents, HoverParams, MarkupContent, MarkupKind};
use policyc_ir::model::{ConditionId, Model, SkillId, TypeId};
use policyc_sema::Symbol;
use policyc_syntax::lexer::Token;
use policyc_syntax::{ast, Span};

/// At most this many entities or goals are listed in one hover.
const LIST_LIMIT: usize = 20;

pub fn hover(snapshot: &Snapshot, params: HoverParams) -> Option<Hover> {
    let offset = snapshot.offset(params.text_document_position_params.position);
    if let Some((value, span)) = decorator_keyword_at(snapshot, offset) {
        return Some(Hover {
            contents: HoverContents::Markup(MarkupContent { kind: MarkupKind::Markdown, value }),
            range: snapshot.maybe_range(span),
        });
    }
    let (symbol, span) = snapshot.maybe_symbol_at(offset)?;
    let value = describe_symbol(snapshot, symbol)?;
    Some(Hover {
        contents: HoverContents::Markup(MarkupContent { kind: MarkupKind::Markdown, value }),
        range: snapshot.maybe_range(span),
    })
}

/// What `retry`, `backoff` and `timeout` do, when the cursor is on one of the keywords.
fn decorator_keyword_at(snapshot: &Snapshot, offset: usize) -> Option<(String, Span)> {
    let text = snapshot.text();
    let lexed = policyc_syntax::lexer::lex(snapshot.analysis.file, text);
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
pub fn describe_symbol(snapshot: &Snapshot, symbol: Symbol) -> Option<String> {
    let model = &snapshot.analysis.model;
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
        Symbol::ForVar { task, goal } => for_variable(snapshot, task as usize, goal as usize)?,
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
            let source = snapshot.analysis.sources.iter().find(|(id, _)| *id == file).map(|(_, s)| s)?;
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
    if let Some(definition) = snapshot.maybe_definition(symbol) {
        if let Some(doc) = leading_comment(snapshot, definition) {
            sections.insert(1, doc);
        }
        if definition.file != snapshot.file() {
            let name = &snapshot.analysis.sources.get(definition.file).name;
            sections.push(format!("*declared in `{name}`*"));
        }
    }
    Some(sections.join("\n\n---\n\n"))
}

/// Which skills make a condition true, and which make it false: a `del` atom of the
/// condition, or (for an `exclusive` condition) a `post` of another instance. This is the
/// condition-level view of `policyc_sema::falsify`, whose functions answer the same question
/// for ground atoms.
fn condition_effects(model: &Model, id: ConditionId) -> Vec<String> {
    let exclusive = model.conditions.get(id.index()).is_some_and(|c| c.exclusive);
    let mut achieved = Vec::new();
    let mut falsified = Vec::new();
    for (index, skill) in model.skills.iter().enumerate() {
        let skill_id = SkillId(index as u32);
        let signature = describe::skill_signature(model, skill_id);
        for post in skill.post.iter().filter(|p| p.condition == id) {
            let cost = if skill.cost == 1.0 { String::new() } else { format!(", cost {}", skill.cost) };
            achieved.push(format!(
                "- `{signature}` — post `{}`{cost}",
                describe::pattern_text(model, skill, post)
            ));
            if exclusive {
                falsified.push(format!(
                    "- `{signature}` — post `{}` displaces every other instance (exclusive)",
                    describe::pattern_text(model, skill, post)
                ));
            }
        }
        for del in skill.del.iter().filter(|d| d.condition == id) {
            falsified.push(format!("- `{signature}` — del `{}`", describe::pattern_text(model, skill, del)));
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
fn for_variable(snapshot: &Snapshot, task: usize, goal: usize) -> Option<Vec<String>> {
    let model = &snapshot.analysis.model;
    let task_name = &model.tasks.get(task)?.name;
    let decl = snapshot.ast()?.items.iter().find_map(|item| match item {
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
fn leading_comment(snapshot: &Snapshot, definition: Span) -> Option<String> {
    let source = snapshot.analysis.sources.iter().find(|(id, _)| *id == definition.file).map(|(_, s)| s)?;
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
