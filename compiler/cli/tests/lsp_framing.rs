//! The language server survives bad messages: a well-framed body that is not JSON gets the
//! JSON-RPC error -32700, well-framed JSON that is not a JSON-RPC message gets -32600, and the
//! server goes on serving; only a broken frame (an unparsable header) ends it.

#![allow(clippy::unwrap_used)]

mod lsp_client;

use lsp_client::Client;
use serde_json::{json, Value};

const BIN: &str = env!("CARGO_BIN_EXE_policyc");
const URI: &str = "file:///tmp/policyc-lsp-framing/fetch.pol";

fn frame(body: &[u8]) -> Vec<u8> {
    let mut out = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
    out.extend_from_slice(body);
    out
}

/// The error response (id and code) that follows a bad body.
fn error_reply(client: &mut Client) -> (Value, i64) {
    let reply = client.wait_for(|m| m.get("error").is_some() && m.get("method").is_none());
    (reply["id"].clone(), reply["error"]["code"].as_i64().unwrap())
}

/// The server still answers: formatting a document needs a working loop and writer.
fn still_serves(client: &mut Client) {
    let edits = client.request(
        "textDocument/formatting",
        json!({
            "textDocument": { "uri": URI }, "options": { "tabSize": 4, "insertSpaces": true }
        }),
    );
    assert!(edits.is_array(), "{edits}");
    assert!(client.is_alive());
}

#[test]
fn bad_bodies_get_json_rpc_errors_and_the_server_goes_on() {
    let (mut client, _) = Client::start(BIN);
    client.open(URI, 1, "entity   cube: Object\n");

    // Truncated JSON inside a correct frame.
    client.send_raw(&frame(br#"{"jsonrpc":"2.0","id":99,"method":"shutdown""#));
    assert_eq!(error_reply(&mut client), (Value::Null, -32700));
    still_serves(&mut client);

    // Valid JSON that is no JSON-RPC message.
    client.send_raw(&frame(br#"{"hello":"world"}"#));
    assert_eq!(error_reply(&mut client), (Value::Null, -32600));
    still_serves(&mut client);

    // An id that can be read is echoed.
    client.send_raw(&frame(br#"{"jsonrpc":"2.0","id":41,"params":{}}"#));
    assert_eq!(error_reply(&mut client), (json!(41), -32600));

    // Not UTF-8.
    client.send_raw(&frame(b"\xff\xfe\x00"));
    assert_eq!(error_reply(&mut client), (Value::Null, -32700));
    still_serves(&mut client);

    let status = client.shutdown();
    assert!(status.success(), "a clean shutdown after bad messages: {status:?}");
}

#[test]
fn an_unparsable_header_ends_the_server() {
    let (mut client, _) = Client::start(BIN);
    client.send_raw(b"Content-Length: many\r\n\r\n{}");
    let status = client.wait_exit();
    assert!(!status.success(), "{status:?}");
}

#[test]
fn the_end_of_input_ends_the_server() {
    let (mut client, _) = Client::start(BIN);
    // Half a frame, then the end of the stream.
    client.send_raw(b"Content-Length: 100\r\n\r\n{\"jsonrpc\"");
    client.close_stdin();
    let status = client.wait_exit();
    assert!(!status.success(), "{status:?}");
}
