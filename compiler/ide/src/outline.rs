//! The outline of the analysed file, from its syntax tree (so it works even when resolution
//! fails): `use` lines, types, entities, conditions, skills with their parameters as children,
//! tasks with their goals as children.

use crate::FileAnalysis;
use policyc_syntax::{ast, Span};

/// One entry of the outline.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutlineItem {
    /// The declared name (a goal: its atom as written, `ObjectAt(cube, delivery)`).
    pub name: String,
    /// A short description beside the name (`: Object`, `(o: Object)`, `goal`).
    pub detail: Option<String>,
    pub kind: OutlineKind,
    /// The whole declaration; it always contains `selection`.
    pub range: Span,
    /// The name.
    pub selection: Span,
    /// A skill's parameters, a task's goals; empty for the other kinds.
    pub children: Vec<OutlineItem>,
}

/// What an outline entry declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OutlineKind {
    Module,
    Type,
    Entity,
    Condition,
    Skill,
    Parameter,
    Task,
    Goal,
}

impl OutlineKind {
    /// Whether entries of this kind have children (a skill without parameters has none, but
    /// still could have).
    pub fn has_children(self) -> bool {
        matches!(self, OutlineKind::Skill | OutlineKind::Task)
    }
}

/// The outline in source order; `None` when the file has no syntax tree.
pub fn outline(analysis: &FileAnalysis) -> Option<Vec<OutlineItem>> {
    let ast = analysis.ast()?;
    Some(ast.items.iter().flat_map(|item| item_symbols(analysis, item)).collect())
}

fn item_symbols(analysis: &FileAnalysis, item: &ast::Item) -> Vec<OutlineItem> {
    match item {
        ast::Item::Use(decl) => symbol(
            analysis,
            &decl.module.name,
            OutlineKind::Module,
            Some("use".into()),
            decl.span,
            decl.module.span,
        )
        .into_iter()
        .collect(),
        ast::Item::Type(decl) => {
            let detail = decl.supertype.as_ref().map(|s| format!(": {}", s.name));
            symbol(analysis, &decl.name.name, OutlineKind::Type, detail, decl.span, decl.name.span)
                .into_iter()
                .collect()
        }
        ast::Item::Entity(decl) => decl
            .names
            .iter()
            .filter_map(|name| {
                let detail = Some(format!(": {}", decl.ty.name));
                symbol(analysis, &name.name, OutlineKind::Entity, detail, decl.span, name.span)
            })
            .collect(),
        ast::Item::Condition(decl) => {
            let mut detail = params_detail(&decl.params);
            if decl.exclusive.is_some() {
                detail.push_str(" exclusive");
            }
            let detail = Some(detail.trim().to_string()).filter(|d| !d.is_empty());
            symbol(analysis, &decl.name.name, OutlineKind::Condition, detail, decl.span, decl.name.span)
                .into_iter()
                .collect()
        }
        ast::Item::Skill(decl) => {
            let detail = Some(params_detail(&decl.params)).filter(|d| !d.is_empty());
            let Some(mut skill) =
                symbol(analysis, &decl.name.name, OutlineKind::Skill, detail, decl.span, decl.name.span)
            else {
                return Vec::new();
            };
            let children: Vec<OutlineItem> = decl
                .params
                .iter()
                .filter_map(|param| {
                    let span = param.name.span.to(param.ty.span);
                    let detail = Some(format!(": {}", param.ty.name));
                    symbol(analysis, &param.name.name, OutlineKind::Parameter, detail, span, param.name.span)
                })
                .collect();
            skill.children = children;
            vec![skill]
        }
        ast::Item::Task(decl) => {
            let Some(mut task) =
                symbol(analysis, &decl.name.name, OutlineKind::Task, None, decl.span, decl.name.span)
            else {
                return Vec::new();
            };
            let children: Vec<OutlineItem> = decl
                .goals
                .iter()
                .filter_map(|goal| {
                    let text = analysis.sources().slice(goal.atom.span);
                    let name =
                        if text.is_empty() { goal.atom.name.name.to_string() } else { text.to_string() };
                    let detail = Some(goal.kind.keyword().to_string());
                    symbol(analysis, &name, OutlineKind::Goal, detail, goal.span, goal.atom.span)
                })
                .collect();
            task.children = children;
            vec![task]
        }
        ast::Item::Error(_) => Vec::new(),
    }
}

fn params_detail(params: &[ast::Param]) -> String {
    if params.is_empty() {
        return String::new();
    }
    let params: Vec<String> = params.iter().map(|p| format!("{}: {}", p.name.name, p.ty.name)).collect();
    format!("({})", params.join(", "))
}

/// One outline entry. The selection (the name) must lie inside the full range, so the range is
/// widened to cover it; `None` for a name outside the analysed file or an empty name.
fn symbol(
    analysis: &FileAnalysis,
    name: &str,
    kind: OutlineKind,
    detail: Option<String>,
    full: Span,
    selection: Span,
) -> Option<OutlineItem> {
    if name.trim().is_empty() || selection.file != analysis.file() {
        return None;
    }
    let range = if full.file == selection.file { full.to(selection) } else { selection };
    Some(OutlineItem { name: name.to_string(), detail, kind, range, selection, children: Vec::new() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::nth;

    #[test]
    fn the_outline_has_byte_spans_and_children() {
        let text = "type Ding\ncondition Fertig(ö: Ding) exclusive\n/* ☕ */ skill Grüßen(ö: Ding) {\n    post Fertig(ö)\n}\n\
                    entity dïng, düng: Ding\ntask Tüdeln {\n    goal Fertig(dïng)\n}\n";
        let analysis = FileAnalysis::analyze("test.pol", text);
        let Some(outline) = outline(&analysis) else { panic!("the file parses") };
        let summary: Vec<(&str, OutlineKind, Option<&str>)> =
            outline.iter().map(|item| (item.name.as_str(), item.kind, item.detail.as_deref())).collect();
        assert_eq!(
            summary,
            vec![
                ("Ding", OutlineKind::Type, None),
                ("Fertig", OutlineKind::Condition, Some("(ö: Ding) exclusive")),
                ("Grüßen", OutlineKind::Skill, Some("(ö: Ding)")),
                ("dïng", OutlineKind::Entity, Some(": Ding")),
                ("düng", OutlineKind::Entity, Some(": Ding")),
                ("Tüdeln", OutlineKind::Task, None),
            ]
        );
        let skill = &outline[2];
        assert_eq!(skill.selection.range(), nth(text, "Grüßen", 0));
        let skill_start = text.find("skill Grüßen").unwrap_or(0);
        let skill_end = text.find("}\n").map_or(0, |i| i + 1);
        assert_eq!(skill.range.range(), skill_start..skill_end);
        let parameter = &skill.children[0];
        assert_eq!((parameter.name.as_str(), parameter.kind), ("ö", OutlineKind::Parameter));
        // `ö: Ding`: the name (2 bytes) to the end of the type.
        let ö = nth(text, "ö", 1);
        assert_eq!(parameter.selection.range(), ö.clone());
        assert_eq!(parameter.range.range(), ö.start..ö.end + ": Ding".len());
        let goal = &outline[5].children[0];
        assert_eq!(
            (goal.name.as_str(), goal.kind, goal.detail.as_deref()),
            ("Fertig(dïng)", OutlineKind::Goal, Some("goal"))
        );
        assert_eq!(goal.selection.range(), nth(text, "Fertig(dïng)", 0));
        assert!(outline
            .iter()
            .all(|item| item.range.start <= item.selection.start && item.selection.end <= item.range.end));
    }
}
