//! Request dispatch: which requests need an analysed snapshot, and the call of each feature's
//! handler with its decoded parameters. Handlers are pure functions of (snapshot, params).

use super::snapshot::Snapshot;
use super::{actions, completion, hover, navigation, outline, semantic_tokens};
use lsp_server::Request;
use lsp_types::Uri;
use serde::de::DeserializeOwned;
use serde_json::Value;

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
        "textDocument/hover" => encode(hover::hover(snapshot, decode(request)?)),
        "textDocument/definition" => encode(navigation::definition(snapshot, decode(request)?)),
        "textDocument/references" => encode(navigation::references(snapshot, decode(request)?)),
        "textDocument/documentSymbol" => {
            let _: lsp_types::DocumentSymbolParams = decode(request)?;
            encode(outline::document_symbols(snapshot))
        }
        "textDocument/completion" => encode(completion::completion(snapshot, decode(request)?)),
        "textDocument/codeAction" => encode(actions::code_actions(snapshot, decode(request)?)),
        "textDocument/semanticTokens/full" => {
            let _: lsp_types::SemanticTokensParams = decode(request)?;
            encode(semantic_tokens::full(snapshot))
        }
        _ => Value::Null,
    })
}

/// `textDocument/formatting`: needs only the text, so it never waits for an analysis.
pub fn formatting(text: &str) -> Value {
    encode(actions::formatting(text))
}
