//! Completion: names in scope, filtered by what the grammar expects at the
//! cursor, and keywords.
//!
//! The position is classified from the tokens before the cursor (the lexer's, so this works
//! on half-typed, unparsable text): after `use` a module, after `:` a type, inside an atom's
//! argument list the entities and parameters whose type fits that argument's parameter (and
//! `_` inside `del`), after `pre`/`post`/`del`/`goal`/`always`/`,` a condition, elsewhere the
//! keywords that may follow. Types, names and scopes come from the compiler's model.

use crate::describe;
use crate::FileAnalysis;
use policyc_ir::model::{Model, TypeId};
use policyc_syntax::ast::ClauseKind;
use policyc_syntax::lexer::{lex, SpannedToken, Token};

/// Where the cursor is, as far as completion cares.
#[derive(Debug, PartialEq)]
enum Context {
    /// Inside a comment, naming a new declaration, after `cost`: nothing to offer.
    Nothing,
    Module,
    Type,
    /// Between items; `after_condition` when `exclusive` may still follow.
    Items {
        after_condition: bool,
    },
    SkillBody {
        expecting_atom: bool,
    },
    TaskBody {
        expecting_atom: bool,
        after_atom: bool,
    },
    Argument {
        head: String,
        index: usize,
        skill: Option<String>,
        in_del: bool,
        for_vars: Vec<(String, String)>,
    },
}

/// One completion: `label` is both what the list shows and what is inserted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Completion {
    pub label: String,
    pub kind: CompletionKind,
    /// The declaration it names, as `.pol` text (`entity cube: Object`).
    pub detail: Option<String>,
    /// Where the list must keep the order given here (arguments), the key to sort by.
    pub sort_text: Option<String>,
}

/// What a completion names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CompletionKind {
    /// A keyword, or `_` in a `del`.
    Keyword,
    Module,
    Type,
    Condition,
    Entity,
    /// A parameter of the enclosing skill.
    Parameter,
    /// The `for` variable of the enclosing goal.
    ForVariable,
}

/// What may be typed at byte `offset`, in the order an editor should offer it.
pub fn completions(analysis: &FileAnalysis, offset: usize) -> Vec<Completion> {
    let offset = analysis.clamp(offset);
    let context = classify_text(analysis.file(), analysis.text(), offset);
    items_for(analysis.model(), context)
}

fn classify_text(file: policyc_syntax::FileId, text: &str, offset: usize) -> Context {
    let lexed = lex(file, text);
    let in_comment = lexed.comments().any(|c| {
        let (start, end) = (c.span.start as usize, c.span.end as usize);
        // A line comment runs to the end of its line, so its end is still inside it.
        start < offset && (offset < end || (offset == end && c.token == Token::LineComment))
    });
    if in_comment {
        return Context::Nothing;
    }
    let mut before: Vec<SpannedToken> =
        lexed.tokens.iter().filter(|t| t.span.end as usize <= offset).copied().collect();
    // The word being typed is the prefix the client filters on, not context.
    if before.last().is_some_and(|t| t.span.end as usize == offset && is_word(t.token)) {
        before.pop();
    }
    let after: Vec<SpannedToken> =
        lexed.tokens.iter().filter(|t| t.span.start as usize >= offset).copied().collect();
    classify_tokens(text, &before, &after)
}

fn is_word(token: Token) -> bool {
    matches!(
        token,
        Token::Ident
            | Token::Use
            | Token::Type
            | Token::Entity
            | Token::Condition
            | Token::Exclusive
            | Token::Skill
            | Token::Pre
            | Token::Post
            | Token::Del
            | Token::Cost
            | Token::Retry
            | Token::Backoff
            | Token::Timeout
            | Token::Task
            | Token::Goal
            | Token::Always
            | Token::For
    )
}

fn slice<'t>(text: &'t str, token: &SpannedToken) -> &'t str {
    text.get(token.span.range()).unwrap_or("")
}

/// The enclosing brace block: the index of its `{` in `before`, or `None` at top level.
fn enclosing_brace(before: &[SpannedToken]) -> Option<usize> {
    let mut depth = 0usize;
    for (index, token) in before.iter().enumerate().rev() {
        match token.token {
            Token::RBrace => depth += 1,
            Token::LBrace if depth == 0 => return Some(index),
            Token::LBrace => depth -= 1,
            // Braces do not span items: an item keyword at depth 0 means we are outside.
            t if t.starts_item() && depth == 0 => return None,
            _ => {}
        }
    }
    None
}

/// The unmatched `(` the cursor is inside, and how many commas precede the cursor in it.
fn enclosing_paren(before: &[SpannedToken]) -> Option<(usize, usize)> {
    let mut depth = 0usize;
    let mut commas = 0;
    for (index, token) in before.iter().enumerate().rev() {
        match token.token {
            Token::RParen => depth += 1,
            Token::LParen if depth == 0 => return Some((index, commas)),
            Token::LParen => depth -= 1,
            Token::Comma if depth == 0 => commas += 1,
            Token::LBrace | Token::RBrace => return None,
            t if t.starts_item()
                || matches!(t, Token::Pre | Token::Post | Token::Del | Token::Goal | Token::Always) =>
            {
                return None
            }
            _ => {}
        }
    }
    None
}

/// The item keyword (`skill`, `task`, …) that the token at `index` belongs to.
fn item_keyword(before: &[SpannedToken], index: usize) -> Option<(usize, Token)> {
    before[..index.min(before.len())]
        .iter()
        .enumerate()
        .rev()
        .find(|(_, t)| t.token.starts_item())
        .map(|(i, t)| (i, t.token))
}

fn classify_tokens(text: &str, before: &[SpannedToken], after: &[SpannedToken]) -> Context {
    let last = before.last().map(|t| t.token);
    match last {
        Some(Token::Use) => return Context::Module,
        Some(Token::Colon) => return Context::Type,
        Some(
            Token::Type
            | Token::Entity
            | Token::Condition
            | Token::Skill
            | Token::Task
            | Token::For
            | Token::Cost
            | Token::Retry
            | Token::Backoff
            | Token::Timeout
            | Token::Minus,
        ) => return Context::Nothing,
        _ => {}
    }
    let brace = enclosing_brace(before);
    let owner = brace.and_then(|b| item_keyword(before, b));
    if let Some((paren, commas)) = enclosing_paren(before) {
        let head = paren.checked_sub(1).and_then(|i| before.get(i)).filter(|t| t.token == Token::Ident);
        let Some(head) = head else { return Context::Nothing };
        let declares = paren.checked_sub(2).and_then(|i| before.get(i)).map(|t| t.token);
        if matches!(declares, Some(Token::Skill | Token::Condition)) {
            // A parameter list being declared: the next thing is a new name.
            return Context::Nothing;
        }
        let (skill, in_del) = match (brace, owner) {
            (Some(brace), Some((keyword, Token::Skill))) => {
                let name = before
                    .get(keyword + 1)
                    .filter(|t| t.token == Token::Ident)
                    .map(|t| slice(text, t).to_string());
                let clause = current_clause(&before[brace + 1..paren]);
                (name, clause == Some(ClauseKind::Del))
            }
            _ => (None, false),
        };
        let for_vars = if matches!(owner, Some((_, Token::Task))) {
            following_for_vars(text, after)
        } else {
            Vec::new()
        };
        return Context::Argument {
            head: slice(text, head).to_string(),
            index: commas,
            skill,
            in_del,
            for_vars,
        };
    }
    match (brace, owner) {
        (Some(_), Some((_, Token::Skill))) => Context::SkillBody {
            expecting_atom: matches!(last, Some(Token::Pre | Token::Post | Token::Del | Token::Comma)),
        },
        (Some(_), Some((_, Token::Task))) => Context::TaskBody {
            expecting_atom: matches!(last, Some(Token::Goal | Token::Always)),
            after_atom: matches!(last, Some(Token::Ident | Token::RParen)),
        },
        (Some(_), _) => Context::Nothing,
        (None, _) => {
            if last == Some(Token::Comma) {
                // `entity a, |`: a new entity name.
                return Context::Nothing;
            }
            let current = item_keyword(before, before.len()).map(|(_, t)| t);
            let after_condition =
                current == Some(Token::Condition) && matches!(last, Some(Token::Ident | Token::RParen));
            Context::Items { after_condition }
        }
    }
}

/// The clause keyword the tokens of a skill body (after `{`) end in.
fn current_clause(body: &[SpannedToken]) -> Option<ClauseKind> {
    body.iter().rev().find_map(|t| match t.token {
        Token::Pre => Some(ClauseKind::Pre),
        Token::Post => Some(ClauseKind::Post),
        Token::Del => Some(ClauseKind::Del),
        _ => None,
    })
}

/// `for o: Object` after the cursor in the same goal (the atom is typed before its `for`).
fn following_for_vars(text: &str, after: &[SpannedToken]) -> Vec<(String, String)> {
    let mut vars = Vec::new();
    for (index, token) in after.iter().enumerate() {
        match token.token {
            Token::Goal | Token::Always | Token::RBrace => break,
            Token::For => {
                let var = after.get(index + 1).filter(|t| t.token == Token::Ident);
                let colon = after.get(index + 2).filter(|t| t.token == Token::Colon);
                let ty = after.get(index + 3).filter(|t| t.token == Token::Ident);
                if let (Some(var), Some(_), Some(ty)) = (var, colon, ty) {
                    vars.push((slice(text, var).to_string(), slice(text, ty).to_string()));
                }
                break;
            }
            _ => {}
        }
    }
    vars
}

fn keyword_items(keywords: &[&str]) -> Vec<Completion> {
    keywords
        .iter()
        .map(|k| Completion {
            label: (*k).to_string(),
            kind: CompletionKind::Keyword,
            detail: None,
            sort_text: None,
        })
        .collect()
}

fn condition_items(model: &Model) -> Vec<Completion> {
    model
        .conditions
        .iter()
        .enumerate()
        .map(|(i, c)| Completion {
            label: c.name.clone(),
            kind: CompletionKind::Condition,
            detail: Some(describe::condition_signature(model, policyc_ir::model::ConditionId(i as u32))),
            sort_text: None,
        })
        .collect()
}

/// Does a value of type `actual` fit where `expected` is wanted? Unknown expectations accept all.
fn fits(model: &Model, actual: TypeId, expected: Option<TypeId>) -> bool {
    expected.is_none_or(|expected| model.is_subtype(actual, expected))
}

fn items_for(model: &Model, context: Context) -> Vec<Completion> {
    const ITEM_KEYWORDS: [&str; 6] = ["use", "type", "entity", "condition", "skill", "task"];
    match context {
        Context::Nothing => Vec::new(),
        Context::Module => {
            use policyc_sema::ModuleLoader;
            let modules = ["moma"].into_iter().filter(|m| policyc_sema::Stdlib.maybe_load(m).is_some());
            modules
                .map(|m| Completion {
                    label: m.to_string(),
                    kind: CompletionKind::Module,
                    detail: Some("the embedded standard library".to_string()),
                    sort_text: None,
                })
                .collect()
        }
        Context::Type => model
            .types
            .iter()
            .enumerate()
            .map(|(i, t)| Completion {
                label: t.name.clone(),
                kind: CompletionKind::Type,
                detail: Some(describe::type_declaration(model, TypeId(i as u32))),
                sort_text: None,
            })
            .collect(),
        Context::Items { after_condition } => {
            let mut items = keyword_items(&ITEM_KEYWORDS);
            if after_condition {
                items.extend(keyword_items(&["exclusive"]));
            }
            items
        }
        Context::SkillBody { expecting_atom: true } | Context::TaskBody { expecting_atom: true, .. } => {
            condition_items(model)
        }
        Context::SkillBody { expecting_atom: false } => {
            keyword_items(&["pre", "post", "del", "cost", "retry", "backoff", "timeout"])
        }
        Context::TaskBody { expecting_atom: false, after_atom } => {
            let mut items = keyword_items(&["goal", "always"]);
            if after_atom {
                items.extend(keyword_items(&["for"]));
            }
            items
        }
        Context::Argument { head, index, skill, in_del, for_vars } => {
            let expected =
                model.maybe_condition(&head).and_then(|c| model.condition(c).params.get(index)).map(|p| p.ty);
            argument_items(model, expected, skill.as_deref(), in_del, &for_vars)
        }
    }
}

/// Parameters and `for` variables first (they are what a skill or goal usually means), then
/// entities in declaration order, then `_` in `del`.
fn argument_items(
    model: &Model,
    expected: Option<TypeId>,
    skill: Option<&str>,
    in_del: bool,
    for_vars: &[(String, String)],
) -> Vec<Completion> {
    let mut items = Vec::new();
    let mut push = |label: &str, kind: CompletionKind, detail: String| {
        let rank = items.len();
        items.push(Completion {
            label: label.to_string(),
            kind,
            detail: Some(detail),
            sort_text: Some(format!("{rank:05}")),
        });
    };
    if let Some(skill) = skill.and_then(|name| model.maybe_skill(name)).map(|id| model.skill(id)) {
        for param in skill.params.iter().filter(|p| fits(model, p.ty, expected)) {
            let ty = model.types.get(param.ty.index()).map_or("?", |t| t.name.as_str());
            push(&param.name, CompletionKind::Parameter, format!("{}: {ty} (parameter)", param.name));
        }
    }
    for (var, ty_name) in for_vars {
        let fits_expected = model.maybe_type(ty_name).is_none_or(|ty| fits(model, ty, expected));
        if fits_expected {
            push(var, CompletionKind::ForVariable, format!("for {var}: {ty_name}"));
        }
    }
    for (i, entity) in model.entities.iter().enumerate() {
        if fits(model, entity.ty, expected) {
            push(
                &entity.name,
                CompletionKind::Entity,
                describe::entity_declaration(model, policyc_ir::model::EntityId(i as u32)),
            );
        }
    }
    if in_del {
        push("_", CompletionKind::Keyword, "any entity".to_string());
    }
    items
}

#[cfg(test)]
mod tests {
    use super::*;
    use policyc_syntax::FileId;

    /// Classify the position marked `|` in `source`.
    fn context_at(source: &str) -> Context {
        let offset = source.find('|').unwrap_or(source.len());
        let text = source.replacen('|', "", 1);
        classify_text(FileId(0), &text, offset)
    }

    #[test]
    fn after_use_a_module_and_after_a_colon_a_type() {
        assert_eq!(context_at("use |"), Context::Module);
        assert_eq!(context_at("use mo|"), Context::Module);
        assert_eq!(context_at("entity cube: |"), Context::Type);
        assert_eq!(context_at("skill Pick(o: Ob|"), Context::Type);
    }

    #[test]
    fn arguments_know_their_condition_index_skill_and_clause() {
        assert_eq!(
            context_at("skill Place(o: Object, at: Location) {\n pre InHand(o), RobotAt(|"),
            Context::Argument {
                head: "RobotAt".into(),
                index: 0,
                skill: Some("Place".into()),
                in_del: false,
                for_vars: vec![]
            }
        );
        assert_eq!(
            context_at("skill Pick(o: Object) { post InHand(o) del ObjectAt(o, |) }"),
            Context::Argument {
                head: "ObjectAt".into(),
                index: 1,
                skill: Some("Pick".into()),
                in_del: true,
                for_vars: vec![]
            }
        );
        assert_eq!(
            context_at("task T { goal ObjectAt(o, d|) for o: Object }"),
            Context::Argument {
                head: "ObjectAt".into(),
                index: 1,
                skill: None,
                in_del: false,
                for_vars: vec![("o".into(), "Object".into())]
            }
        );
    }

    #[test]
    fn clause_and_goal_positions_expect_conditions_or_keywords() {
        assert_eq!(context_at("skill S { pre |"), Context::SkillBody { expecting_atom: true });
        assert_eq!(context_at("skill S { pre A, |"), Context::SkillBody { expecting_atom: true });
        assert_eq!(context_at("skill S { pre A |"), Context::SkillBody { expecting_atom: false });
        assert_eq!(
            context_at("task T { goal |"),
            Context::TaskBody { expecting_atom: true, after_atom: false }
        );
        assert_eq!(
            context_at("task T { goal A(b) |"),
            Context::TaskBody { expecting_atom: false, after_atom: true }
        );
    }

    #[test]
    fn new_names_comments_and_top_level() {
        assert_eq!(context_at("skill |"), Context::Nothing);
        assert_eq!(context_at("skill Pick(|"), Context::Nothing);
        assert_eq!(context_at("entity a, |"), Context::Nothing);
        assert_eq!(context_at("// a comment |"), Context::Nothing);
        assert_eq!(context_at("type A\n|"), Context::Items { after_condition: false });
        assert_eq!(context_at("condition C(x: A) |"), Context::Items { after_condition: true });
        assert_eq!(context_at("skill S { post A }\n|"), Context::Items { after_condition: false });
    }

    fn labels(source: &str) -> Vec<(String, CompletionKind)> {
        let (analysis, offset) = crate::test_support::analyze_at(source);
        completions(&analysis, offset).into_iter().map(|c| (c.label, c.kind)).collect()
    }

    #[test]
    fn arguments_offer_what_fits_with_parameters_first_after_non_ascii_text() {
        let domain = "// Kübel ☕ domain\nuse moma\nentity kübel: Object\nentity dépôt: Location\n";
        let source = format!("{domain}task T {{ goal InHand(|) }}\n");
        assert_eq!(labels(&source), vec![("kübel".to_string(), CompletionKind::Entity)]);
        let source = format!("{domain}skill Wave(o: Object) {{ pre ObjectAt(o, |) post InHand(o) }}\n");
        let (analysis, offset) = crate::test_support::analyze_at(&source);
        let items = completions(&analysis, offset);
        let summary: Vec<(&str, CompletionKind, Option<&str>, Option<&str>)> = items
            .iter()
            .map(|c| (c.label.as_str(), c.kind, c.detail.as_deref(), c.sort_text.as_deref()))
            .collect();
        assert_eq!(
            summary,
            vec![
                ("o", CompletionKind::Parameter, Some("o: Object (parameter)"), Some("00000")),
                ("kübel", CompletionKind::Entity, Some("entity kübel: Object"), Some("00001")),
                ("dépôt", CompletionKind::Entity, Some("entity dépôt: Location"), Some("00002")),
            ]
        );
    }

    #[test]
    fn for_variables_wildcards_keywords_and_modules() {
        let domain = "use moma\nentity a: Object\n";
        let source = format!("{domain}task T {{ goal InHand(|) for x: Object }}\n");
        assert_eq!(
            labels(&source),
            vec![("x".to_string(), CompletionKind::ForVariable), ("a".to_string(), CompletionKind::Entity)]
        );
        let source = format!("{domain}skill S(o: Object) {{ post InHand(o) del ObjectAt(o, |) }}\n");
        assert_eq!(labels(&source).last(), Some(&("_".to_string(), CompletionKind::Keyword)));
        assert_eq!(labels("use |"), vec![("moma".to_string(), CompletionKind::Module)]);
        let body: Vec<String> = labels("skill S { post A |}").into_iter().map(|(l, _)| l).collect();
        assert_eq!(body, ["pre", "post", "del", "cost", "retry", "backoff", "timeout"]);
        assert_eq!(labels("type A\n// note |"), Vec::new());
    }
}
