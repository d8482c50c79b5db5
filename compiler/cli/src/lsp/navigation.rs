//! `textDocument/definition` and `textDocument/references`, straight from the resolver's
//! [`SymbolIndex`](policyc_sema::SymbolIndex): no name lookup happens in the server.

use super::snapshot::Snapshot;
use lsp_types::{GotoDefinitionParams, GotoDefinitionResponse, Location, ReferenceParams};

/// Where the name under the cursor is declared; a stdlib name opens the read-only stdlib copy.
pub fn definition(snapshot: &Snapshot, params: GotoDefinitionParams) -> Option<GotoDefinitionResponse> {
    let offset = snapshot.offset(params.text_document_position_params.position);
    let (symbol, _) = snapshot.maybe_symbol_at(offset)?;
    let span = snapshot.maybe_definition(symbol)?;
    snapshot.maybe_location(span).map(GotoDefinitionResponse::Scalar)
}

/// Every use of the name under the cursor (in this document and the modules it uses), plus
/// its declaration when the client asks for it; sorted by file and position.
pub fn references(snapshot: &Snapshot, params: ReferenceParams) -> Option<Vec<Location>> {
    let offset = snapshot.offset(params.text_document_position.position);
    let (symbol, _) = snapshot.maybe_symbol_at(offset)?;
    let symbols = &snapshot.analysis.symbols;
    let mut spans: Vec<_> =
        symbols.references.iter().filter(|(s, _)| *s == symbol).map(|(_, span)| *span).collect();
    if params.context.include_declaration {
        spans.extend(symbols.definitions.iter().filter(|(s, _)| *s == symbol).map(|(_, span)| *span));
    }
    spans.sort();
    spans.dedup();
    Some(spans.into_iter().filter_map(|span| snapshot.maybe_location(span)).collect())
}
