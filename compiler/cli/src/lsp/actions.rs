//! Edits the server offers: quick fixes (every diagnostic that carries a compiler
//! [`Fix`](policyc_syntax::Fix), above all the reordering of a `chattering-order`), and
//! whole-document formatting with the same formatter as `policyc fmt`.

use super::position::LineIndex;
use super::snapshot::Snapshot;
use lsp_types::{
    CodeAction, CodeActionKind, CodeActionOrCommand, CodeActionParams, CodeActionResponse, Range, TextEdit,
    WorkspaceEdit,
};
use policyc_syntax::{Code, Diagnostic, FileId};
use std::collections::HashMap;

pub fn code_actions(snapshot: &Snapshot, params: CodeActionParams) -> Option<CodeActionResponse> {
    if let Some(only) = &params.context.only {
        if !only.iter().any(|kind| CodeActionKind::QUICKFIX.as_str().starts_with(kind.as_str())) {
            return Some(Vec::new());
        }
    }
    let start = snapshot.offset(params.range.start) as u32;
    let end = snapshot.offset(params.range.end) as u32;
    let file = snapshot.file();
    let touches = |span: policyc_syntax::Span| span.file == file && span.start <= end && start <= span.end;
    let mut actions = Vec::new();
    for (index, diagnostic) in snapshot.analysis.diagnostics.iter().enumerate() {
        let Some(fix) = &diagnostic.fix else { continue };
        let here = touches(diagnostic.primary.span) || diagnostic.labels.iter().any(|l| touches(l.span));
        if !here {
            continue;
        }
        let Some(edits) = text_edits(snapshot, diagnostic) else { continue };
        // lsp-types keys `WorkspaceEdit::changes` by `Uri`, whose parser caches data in a
        // `Cell`; the key is never mutated here, and the map has one entry.
        #[allow(clippy::mutable_key_type)]
        let mut changes = HashMap::new();
        changes.insert(snapshot.uri.clone(), edits);
        actions.push(CodeActionOrCommand::CodeAction(CodeAction {
            title: fix.message.clone(),
            kind: Some(CodeActionKind::QUICKFIX),
            diagnostics: snapshot.diagnostics.get(index).cloned().map(|d| vec![d]),
            edit: Some(WorkspaceEdit {
                changes: Some(changes),
                document_changes: None,
                change_annotations: None,
            }),
            command: None,
            is_preferred: Some(diagnostic.code == Code::ChatteringOrder),
            disabled: None,
            data: None,
        }));
    }
    Some(actions)
}

/// The fix's edits as LSP edits; `None` if one of them lies outside this document (in the
/// stdlib, say), since applying only part of a fix would leave a broken file.
fn text_edits(snapshot: &Snapshot, diagnostic: &Diagnostic) -> Option<Vec<TextEdit>> {
    let fix = diagnostic.fix.as_ref()?;
    fix.edits
        .iter()
        .map(|edit| {
            Some(TextEdit { range: snapshot.maybe_range(edit.span)?, new_text: edit.replacement.clone() })
        })
        .collect()
}

/// `textDocument/formatting`: one edit replacing the whole text, no edit when it is already
/// formatted, `None` when the text does not parse (the formatter leaves broken files alone).
pub fn formatting(text: &str) -> Option<Vec<TextEdit>> {
    let formatted = format_text(text)?;
    if formatted == text {
        return Some(Vec::new());
    }
    let lines = LineIndex::new(text);
    Some(vec![TextEdit { range: Range::new(lines.position(text, 0), lines.end(text)), new_text: formatted }])
}

fn format_text(text: &str) -> Option<String> {
    policyc_syntax::format::format_source(FileId(0), text).ok()
}
