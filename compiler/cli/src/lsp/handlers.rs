//! Request dispatch and the mapping of policyc-ide's answers to lsp-types: each handler turns
//! the client's UTF-16 position into a byte offset, asks policyc-ide, and converts the byte
//! spans and kinds it gets back. Handlers are pure functions of (snapshot, params); no
//! compiler logic lives here.

use super::position::LineIndex;
use super::semantic_tokens;
use super::snapshot::Snapshot;
use lsp_server::Request;
use lsp_types::{
    CodeAction, CodeActionKind, CodeActionOrCommand, CodeActionParams, CodeActionResponse, CompletionItem,
    CompletionItemKind, CompletionParams, CompletionResponse, DocumentSymbol, DocumentSymbolResponse,
    GotoDefinitionParams, GotoDefinitionResponse, Hover, HoverContents, HoverParams, Location, MarkupContent,
    MarkupKind, ReferenceParams, SymbolKind, TextEdit, Uri, WorkspaceEdit,
};
use policyc_ide::{CompletionKind, OutlineItem, OutlineKind};
use serde::de::DeserializeOwned;
use serde_json::Value;
use std::collections::HashMap;

/// Why a handler could not answer (besides a panic, which the server catches).
#[derive(Debug)]
pub enum HandlerError {
    InvalidParams(String),
}

/// The requests answered from the analysis of the document's current version.
pub fn needs_snapshot(method: &str) -> bool {
    matches!(
        method,
        "textDocument/hover"
            | "textDocument/definition"
            | "textDocument/references"
            | "textDocument/documentSymbol"
            | "textDocument/completion"
            | "textDocument/codeAction"
            | "textDocument/semanticTokens/full"
    )
}

/// `params.textDocument.uri` of a request, if it has one.
pub fn request_uri(request: &Request) -> Option<Uri> {
    let uri = request.params.get("textDocument")?.get("uri")?;
    serde_json::from_value(uri.clone()).ok()
}

fn decode<P: DeserializeOwned>(request: Request) -> Result<P, HandlerError> {
    let method = request.method;
    serde_json::from_value(request.params)
        .map_err(|err| HandlerError::InvalidParams(format!("invalid parameters for `{method}`: {err}")))
}

fn encode<R: serde::Serialize>(result: R) -> Value {
    // Serialising lsp-types values cannot fail (no maps with non-string keys, no NaN costs).
    serde_json::to_value(result).unwrap_or(Value::Null)
}

/// Answer one of the [`needs_snapshot`] requests.
pub fn handle(request: Request, snapshot: &Snapshot) -> Result<Value, HandlerError> {
    Ok(match request.method.as_str() {
        "textDocument/hover" => encode(hover(snapshot, decode(request)?)),
        "textDocument/definition" => encode(definition(snapshot, decode(request)?)),
        "textDocument/references" => encode(references(snapshot, decode(request)?)),
        "textDocument/documentSymbol" => {
            let _: lsp_types::DocumentSymbolParams = decode(request)?;
            encode(document_symbols(snapshot))
        }
        "textDocument/completion" => encode(completion(snapshot, decode(request)?)),
        "textDocument/codeAction" => encode(code_actions(snapshot, decode(request)?)),
        "textDocument/semanticTokens/full" => {
            let _: lsp_types::SemanticTokensParams = decode(request)?;
            encode(semantic_tokens::full(snapshot))
        }
        _ => Value::Null,
    })
}

/// `textDocument/formatting`: needs only the text, so it never waits for an analysis.
pub fn formatting(text: &str) -> Value {
    let lines = LineIndex::new(text);
    let edits = policyc_ide::formatting(text).map(|edits| {
        edits
            .into_iter()
            .map(|edit| TextEdit {
                range: lines.range(text, edit.span.range().start, edit.span.range().end),
                new_text: edit.text,
            })
            .collect::<Vec<_>>()
    });
    encode(edits)
}

fn hover(snapshot: &Snapshot, params: HoverParams) -> Option<Hover> {
    let offset = snapshot.offset(params.text_document_position_params.position);
    let hover = policyc_ide::hover(&snapshot.analysis, offset)?;
    Some(Hover {
        contents: HoverContents::Markup(MarkupContent { kind: MarkupKind::Markdown, value: hover.markdown }),
        range: snapshot.maybe_range(hover.range),
    })
}

/// A stdlib name opens the read-only stdlib copy.
fn definition(snapshot: &Snapshot, params: GotoDefinitionParams) -> Option<GotoDefinitionResponse> {
    let offset = snapshot.offset(params.text_document_position_params.position);
    let span = policyc_ide::definition(&snapshot.analysis, offset)?;
    snapshot.maybe_location(span).map(GotoDefinitionResponse::Scalar)
}

fn references(snapshot: &Snapshot, params: ReferenceParams) -> Option<Vec<Location>> {
    let offset = snapshot.offset(params.text_document_position.position);
    let include_declaration = params.context.include_declaration;
    let spans = policyc_ide::references(&snapshot.analysis, offset, include_declaration)?;
    Some(spans.into_iter().filter_map(|span| snapshot.maybe_location(span)).collect())
}

fn document_symbols(snapshot: &Snapshot) -> Option<DocumentSymbolResponse> {
    let outline = policyc_ide::outline(&snapshot.analysis)?;
    Some(DocumentSymbolResponse::Nested(
        outline.into_iter().map(|item| document_symbol(snapshot, item)).collect(),
    ))
}

/// Types are classes, entities constants, conditions booleans, skills functions, parameters
/// variables, tasks namespaces and goals events.
#[allow(deprecated)] // `DocumentSymbol::deprecated` must still be written out.
fn document_symbol(snapshot: &Snapshot, item: OutlineItem) -> DocumentSymbol {
    let kind = match item.kind {
        OutlineKind::Module => SymbolKind::MODULE,
        OutlineKind::Type => SymbolKind::CLASS,
        OutlineKind::Entity => SymbolKind::CONSTANT,
        OutlineKind::Condition => SymbolKind::BOOLEAN,
        OutlineKind::Skill => SymbolKind::FUNCTION,
        OutlineKind::Parameter => SymbolKind::VARIABLE,
        OutlineKind::Task => SymbolKind::NAMESPACE,
        OutlineKind::Goal => SymbolKind::EVENT,
    };
    let children = item
        .kind
        .has_children()
        .then(|| item.children.into_iter().map(|child| document_symbol(snapshot, child)).collect());
    DocumentSymbol {
        name: item.name,
        detail: item.detail,
        kind,
        tags: None,
        deprecated: None,
        range: snapshot.range(item.range),
        selection_range: snapshot.range(item.selection),
        children,
    }
}

fn completion(snapshot: &Snapshot, params: CompletionParams) -> Option<CompletionResponse> {
    let offset = snapshot.offset(params.text_document_position.position);
    let items = policyc_ide::completions(&snapshot.analysis, offset)
        .into_iter()
        .map(|completion| CompletionItem {
            label: completion.label,
            kind: Some(match completion.kind {
                CompletionKind::Keyword => CompletionItemKind::KEYWORD,
                CompletionKind::Module => CompletionItemKind::MODULE,
                CompletionKind::Type => CompletionItemKind::CLASS,
                CompletionKind::Condition => CompletionItemKind::PROPERTY,
                CompletionKind::Entity => CompletionItemKind::CONSTANT,
                CompletionKind::Parameter | CompletionKind::ForVariable => CompletionItemKind::VARIABLE,
            }),
            detail: completion.detail,
            sort_text: completion.sort_text,
            ..Default::default()
        })
        .collect();
    Some(CompletionResponse::Array(items))
}

/// Quick fixes only: a request for other kinds of action gets none.
fn code_actions(snapshot: &Snapshot, params: CodeActionParams) -> Option<CodeActionResponse> {
    if let Some(only) = &params.context.only {
        if !only.iter().any(|kind| CodeActionKind::QUICKFIX.as_str().starts_with(kind.as_str())) {
            return Some(Vec::new());
        }
    }
    let start = snapshot.offset(params.range.start);
    let end = snapshot.offset(params.range.end);
    let actions = policyc_ide::fixes(&snapshot.analysis, start..end)
        .into_iter()
        .map(|fix| {
            let edits: Vec<TextEdit> = fix
                .edits
                .into_iter()
                .map(|edit| TextEdit { range: snapshot.range(edit.span), new_text: edit.text })
                .collect();
            // lsp-types keys `WorkspaceEdit::changes` by `Uri`, whose parser caches data in a
            // `Cell`; the key is never mutated here, and the map has one entry.
            #[allow(clippy::mutable_key_type)]
            let mut changes = HashMap::new();
            changes.insert(snapshot.uri.clone(), edits);
            CodeActionOrCommand::CodeAction(CodeAction {
                title: fix.title,
                kind: Some(CodeActionKind::QUICKFIX),
                diagnostics: snapshot.diagnostics.get(fix.diagnostic).cloned().map(|d| vec![d]),
                edit: Some(WorkspaceEdit {
                    changes: Some(changes),
                    document_changes: None,
                    change_annotations: None,
                }),
                command: None,
                is_preferred: Some(fix.preferred),
                disabled: None,
                data: None,
            })
        })
        .collect();
    Some(actions)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lsp_types::{Position, Range, TextDocumentIdentifier, TextDocumentPositionParams};
    use std::str::FromStr;

    #[test]
    fn policyc_ide_answers_in_bytes_and_the_handler_answers_in_utf16() {
        let Ok(uri) = Uri::from_str("file:///tmp/handlers.pol") else { panic!("a test URI") };
        let text = "use moma\n/* 🤖 */ entity kübel: Object\n";
        let snapshot = Snapshot::analyze(uri.clone(), 1, text, None, false);
        // `/* 🤖 */ entity ` is 18 bytes but 16 UTF-16 units; `kübel` 6 bytes, 5 units.
        let Some(ide) = policyc_ide::hover(&snapshot.analysis, text.find("kübel").unwrap_or(0)) else {
            panic!("a hover on kübel");
        };
        assert_eq!(ide.range.range(), 27..33);
        let params = HoverParams {
            text_document_position_params: TextDocumentPositionParams {
                text_document: TextDocumentIdentifier { uri },
                position: Position::new(1, 17),
            },
            work_done_progress_params: Default::default(),
        };
        let range = hover(&snapshot, params).and_then(|hover| hover.range);
        assert_eq!(range, Some(Range::new(Position::new(1, 16), Position::new(1, 21))));
    }
}
