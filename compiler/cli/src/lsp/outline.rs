//! `textDocument/documentSymbol`: the outline of the user's file, from its syntax tree (so it
//! works even when resolution fails). Types are classes, entities constants, conditions
//! booleans, skills functions with their parameters as children, tasks namespaces with their
//! goals as children.

use super::snapshot::Snapshot;
use lsp_types::{DocumentSymbol, DocumentSymbolResponse, Range, SymbolKind};
use policyc_syntax::{ast, Span};

pub fn document_symbols(snapshot: &Snapshot) -> Option<DocumentSymbolResponse> {
    let ast = snapshot.ast()?;
    let symbols = ast.items.iter().flat_map(|item| item_symbols(snapshot, item)).collect();
    Some(DocumentSymbolResponse::Nested(symbols))
}

fn item_symbols(snapshot: &Snapshot, item: &ast::Item) -> Vec<DocumentSymbol> {
    match item {
        ast::Item::Use(decl) => symbol(
            snapshot,
            &decl.module.name,
            SymbolKind::MODULE,
            Some("use".into()),
            decl.span,
            decl.module.span,
        )
        .into_iter()
        .collect(),
        ast::Item::Type(decl) => {
            let detail = decl.supertype.as_ref().map(|s| format!(": {}", s.name));
            symbol(snapshot, &decl.name.name, SymbolKind::CLASS, detail, decl.span, decl.name.span)
                .into_iter()
                .collect()
        }
        ast::Item::Entity(decl) => decl
            .names
            .iter()
            .filter_map(|name| {
                let detail = Some(format!(": {}", decl.ty.name));
                symbol(snapshot, &name.name, SymbolKind::CONSTANT, detail, decl.span, name.span)
            })
            .collect(),
        ast::Item::Condition(decl) => {
            let mut detail = params_detail(&decl.params);
            if decl.exclusive.is_some() {
                detail.push_str(" exclusive");
            }
            let detail = Some(detail.trim().to_string()).filter(|d| !d.is_empty());
            symbol(snapshot, &decl.name.name, SymbolKind::BOOLEAN, detail, decl.span, decl.name.span)
                .into_iter()
                .collect()
        }
        ast::Item::Skill(decl) => {
            let detail = Some(params_detail(&decl.params)).filter(|d| !d.is_empty());
            let Some(mut skill) =
                symbol(snapshot, &decl.name.name, SymbolKind::FUNCTION, detail, decl.span, decl.name.span)
            else {
                return Vec::new();
            };
            let children: Vec<DocumentSymbol> = decl
                .params
                .iter()
                .filter_map(|param| {
                    let span = param.name.span.to(param.ty.span);
                    let detail = Some(format!(": {}", param.ty.name));
                    symbol(snapshot, &param.name.name, SymbolKind::VARIABLE, detail, span, param.name.span)
                })
                .collect();
            skill.children = Some(children);
            vec![skill]
        }
        ast::Item::Task(decl) => {
            let Some(mut task) =
                symbol(snapshot, &decl.name.name, SymbolKind::NAMESPACE, None, decl.span, decl.name.span)
            else {
                return Vec::new();
            };
            let children: Vec<DocumentSymbol> = decl
                .goals
                .iter()
                .filter_map(|goal| {
                    let text = snapshot.analysis.sources.slice(goal.atom.span);
                    let name =
                        if text.is_empty() { goal.atom.name.name.to_string() } else { text.to_string() };
                    let detail = Some(goal.kind.keyword().to_string());
                    symbol(snapshot, &name, SymbolKind::EVENT, detail, goal.span, goal.atom.span)
                })
                .collect();
            task.children = Some(children);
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

/// One outline entry. LSP requires the selection (the name) to lie inside the full range, so
/// the range is widened to cover it; `None` for a span outside the document or an empty name.
#[allow(deprecated)] // `DocumentSymbol::deprecated` must still be written out.
fn symbol(
    snapshot: &Snapshot,
    name: &str,
    kind: SymbolKind,
    detail: Option<String>,
    full: Span,
    selection: Span,
) -> Option<DocumentSymbol> {
    if name.trim().is_empty() {
        return None;
    }
    let full = if full.file == selection.file { full.to(selection) } else { selection };
    let range: Range = snapshot.maybe_range(full)?;
    let selection_range = snapshot.maybe_range(selection)?;
    Some(DocumentSymbol {
        name: name.to_string(),
        detail,
        kind,
        tags: None,
        deprecated: None,
        range,
        selection_range,
        children: None,
    })
}
