//! `policyc lsp`: the language server on stdio (lsp-server + lsp-types). Thin by design: it
//! reruns `policyc_sema::analyze` — the same front end and checks as `policyc check` — on the
//! edited text, and answers every request with a query of `policyc_ide`, which works in bytes
//! and knows no protocol; what is left here is the protocol.
//!
//! Layout: [`transport`] reads and writes the frames on stdio (a bad message gets an error
//! response instead of ending the server), [`server`] is the event loop (the document store,
//! background analysis, dispatch), [`snapshot`] one analysed version and the conversion of its
//! diagnostics and locations, [`position`] byte ↔ UTF-16, [`handlers`] the mapping of each
//! request to a policyc-ide query and of its answer to lsp-types ([`semantic_tokens`]: the
//! protocol's relative encoding of tokens). Definitions in the stdlib open a read-only copy
//! ([`stdlib`]).

mod handlers;
mod position;
mod semantic_tokens;
mod server;
mod snapshot;
mod stdlib;
mod transport;

use crate::io::CliError;
use lsp_server::{Message, Response};
use lsp_types::{
    CodeActionKind, CodeActionOptions, CodeActionProviderCapability, CompletionOptions,
    HoverProviderCapability, InitializeResult, OneOf, PositionEncodingKind, SaveOptions,
    SemanticTokensFullOptions, SemanticTokensOptions, SemanticTokensServerCapabilities, ServerCapabilities,
    ServerInfo, TextDocumentSyncCapability, TextDocumentSyncKind, TextDocumentSyncOptions,
    TextDocumentSyncSaveOptions,
};
use std::process::ExitCode;
use std::sync::mpsc;

/// What the server can do, as announced in the `initialize` response.
fn capabilities() -> ServerCapabilities {
    ServerCapabilities {
        position_encoding: Some(PositionEncodingKind::UTF16),
        text_document_sync: Some(TextDocumentSyncCapability::Options(TextDocumentSyncOptions {
            open_close: Some(true),
            change: Some(TextDocumentSyncKind::FULL),
            will_save: None,
            will_save_wait_until: None,
            save: Some(TextDocumentSyncSaveOptions::SaveOptions(SaveOptions { include_text: Some(false) })),
        })),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        references_provider: Some(OneOf::Left(true)),
        document_symbol_provider: Some(OneOf::Left(true)),
        completion_provider: Some(CompletionOptions {
            trigger_characters: Some(vec!["(".into(), ",".into(), ":".into()]),
            ..Default::default()
        }),
        code_action_provider: Some(CodeActionProviderCapability::Options(CodeActionOptions {
            code_action_kinds: Some(vec![CodeActionKind::QUICKFIX]),
            ..Default::default()
        })),
        document_formatting_provider: Some(OneOf::Left(true)),
        semantic_tokens_provider: Some(SemanticTokensServerCapabilities::SemanticTokensOptions(
            SemanticTokensOptions {
                legend: semantic_tokens::legend(),
                full: Some(SemanticTokensFullOptions::Bool(true)),
                range: None,
                ..Default::default()
            },
        )),
        ..Default::default()
    }
}

/// Serve the Language Server Protocol on stdin/stdout until `exit`.
pub fn run() -> Result<ExitCode, CliError> {
    // Our own transport, not `Connection::stdio()`: one bad message must not end the server.
    let (connection, transport) = transport::stdio()
        .map_err(|err| CliError(format!("language server: cannot start the stdio threads: {err}")))?;
    let protocol = |err: lsp_server::ProtocolError| CliError(format!("language server: {err}"));
    let (id, _client_params) = connection.initialize_start().map_err(protocol)?;
    let result = InitializeResult {
        capabilities: capabilities(),
        server_info: Some(ServerInfo {
            name: "policyc".into(),
            version: Some(env!("CARGO_PKG_VERSION").into()),
        }),
    };
    let response = Response::new_ok(id, result);
    connection
        .sender
        .send(Message::Response(response))
        .map_err(|err| CliError(format!("language server: {err}")))?;

    let stdlib = stdlib::StdlibDocument::materialize();
    let (events, receive_events) = mpsc::channel();
    // Client messages and finished analyses arrive on one channel, so the loop never has to
    // choose between two blocking receives.
    let client_messages = connection.receiver.clone();
    let forward = events.clone();
    std::thread::Builder::new()
        .name("policyc-lsp-input".to_string())
        .spawn(move || {
            for message in client_messages {
                if forward.send(server::Event::Client(message)).is_err() {
                    return;
                }
            }
            let _ = forward.send(server::Event::ClientGone);
        })
        .map_err(|err| CliError(format!("language server: cannot start the input thread: {err}")))?;

    let exit = server::Server::new(connection, stdlib).run(receive_events, events);
    // The server (and with it the connection's sender) is gone, so the writer thread finishes.
    if let Err(err) = transport.join() {
        eprintln!("policyc lsp: {err}");
    }
    Ok(match exit {
        server::Exit::Clean => ExitCode::SUCCESS,
        server::Exit::Abrupt => ExitCode::from(1),
    })
}
