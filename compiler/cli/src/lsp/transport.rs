//! The language server's stdio transport: Content-Length frames on stdin and stdout.
//!
//! lsp-server's own `Connection::stdio()` ends its reader (and so the server) on the first body
//! that is not a JSON-RPC message. Here one bad message costs only itself: a well-framed body
//! that is not JSON gets the JSON-RPC error response -32700 (parse error), well-framed JSON
//! that is not a JSON-RPC message gets -32600 (invalid request), and the server goes on. Only a
//! broken frame — end of input, an unparsable header, a body cut short — ends the input,
//! after a line on stderr, because nothing after it can be trusted to start a frame.
//!
//! The server itself still sees an `lsp_server::Connection`: the transport threads sit on the
//! other side of an in-memory connection.

use lsp_server::{Connection, Message};
use serde_json::{json, Value};
use std::io::{self, BufRead, Read, Write};

/// JSON-RPC 2.0's error code for a body that is not JSON.
const PARSE_ERROR: i64 = -32700;
/// JSON-RPC 2.0's error code for JSON that is not a request, response or notification.
const INVALID_REQUEST: i64 = -32600;
/// The longest header line read; a longer one is a broken frame, not a reason to fill memory.
const MAX_HEADER_LINE: u64 = 8 * 1024;

/// The writer thread, to be joined so every response is flushed before the process ends.
pub struct Transport {
    writer: std::thread::JoinHandle<io::Result<()>>,
}

impl Transport {
    /// Wait until the server's connection is dropped and everything it sent is written.
    pub fn join(self) -> io::Result<()> {
        self.writer.join().map_err(|_| io::Error::other("the output thread panicked"))?
    }
}

/// A connection for the server over stdin/stdout, and the transport to join at the end.
pub fn stdio() -> io::Result<(Connection, Transport)> {
    let (server, client) = Connection::memory();
    let Connection { sender: to_server, receiver: from_server } = client;
    let writer = std::thread::Builder::new().name("policyc-lsp-output".to_string()).spawn(move || {
        for message in from_server {
            message.write(&mut io::stdout().lock())?;
        }
        Ok(())
    })?;
    std::thread::Builder::new().name("policyc-lsp-read".to_string()).spawn(move || {
        let stdin = io::stdin();
        let mut input = stdin.lock();
        read_messages(
            &mut input,
            |message| to_server.send(message).is_ok(),
            |reply| write_frame(&mut io::stdout().lock(), reply),
        );
    })?;
    Ok((server, Transport { writer }))
}

/// Read frames from `input` until its end or a broken frame, passing each message to
/// `deliver` (which returns false when the server is gone) and each error response for a
/// bad body to `reply`. Stops after the `exit` notification, as the protocol ends there.
pub fn read_messages(
    input: &mut dyn BufRead,
    mut deliver: impl FnMut(Message) -> bool,
    mut reply: impl FnMut(&str) -> io::Result<()>,
) {
    loop {
        let body = match read_frame(input) {
            Ok(Some(body)) => body,
            Ok(None) => return,
            Err(err) => {
                eprintln!("policyc lsp: broken frame on stdin ({err}); stopping");
                return;
            }
        };
        match decode(&body) {
            Ok(message) => {
                let is_exit = matches!(&message, Message::Notification(n) if n.method == "exit");
                if !deliver(message) || is_exit {
                    return;
                }
            }
            Err(response) => {
                eprintln!("policyc lsp: ignored a bad message: {}", response["error"]["message"]);
                if reply(&response.to_string()).is_err() {
                    return;
                }
            }
        }
    }
}

/// One frame's body; `None` at the end of input before a frame starts.
fn read_frame(input: &mut dyn BufRead) -> io::Result<Option<Vec<u8>>> {
    let broken = |what: String| io::Error::new(io::ErrorKind::InvalidData, what);
    let mut length = None;
    let mut first = true;
    loop {
        let mut line = Vec::new();
        let read = (&mut *input).take(MAX_HEADER_LINE).read_until(b'\n', &mut line)?;
        if read == 0 {
            return if first { Ok(None) } else { Err(broken("the input ended inside a header".into())) };
        }
        first = false;
        let Some(line) = line.strip_suffix(b"\r\n") else {
            let shown = String::from_utf8_lossy(&line);
            return Err(broken(format!("malformed header line {shown:?}")));
        };
        if line.is_empty() {
            break;
        }
        let text = std::str::from_utf8(line).map_err(|_| broken("a header line is not UTF-8".into()))?;
        let (name, value) =
            text.split_once(':').ok_or_else(|| broken(format!("malformed header line {text:?}")))?;
        if name.trim().eq_ignore_ascii_case("Content-Length") {
            let size: u64 =
                value.trim().parse().map_err(|_| broken(format!("bad Content-Length {:?}", value.trim())))?;
            length = Some(size);
        }
    }
    let length = length.ok_or_else(|| broken("a header without Content-Length".into()))?;
    // Read through `take`, so a huge announced length grows the buffer only as bytes arrive.
    let mut body = Vec::new();
    (&mut *input).take(length).read_to_end(&mut body)?;
    if (body.len() as u64) < length {
        return Err(broken(format!("the input ended {} bytes into a {length}-byte body", body.len())));
    }
    Ok(Some(body))
}

/// The message in `body`, or the JSON-RPC error response that answers it.
fn decode(body: &[u8]) -> Result<Message, Value> {
    let value: Value = serde_json::from_slice(body).map_err(|err| {
        error_response(Value::Null, PARSE_ERROR, format!("parse error: the message is not JSON ({err})"))
    })?;
    // An id that can be read is echoed, so the client can match the error to its request.
    let id = match value.get("id") {
        Some(id @ (Value::Number(_) | Value::String(_))) => id.clone(),
        _ => Value::Null,
    };
    let is_object = value.is_object();
    serde_json::from_value::<Message>(value).map_err(|_| {
        let why = if is_object {
            "invalid request: not a JSON-RPC request, response or notification"
        } else {
            "invalid request: a JSON-RPC message is an object"
        };
        error_response(id, INVALID_REQUEST, why.to_string())
    })
}

fn error_response(id: Value, code: i64, message: String) -> Value {
    json!({ "jsonrpc": "2.0", "id": id, "error": { "code": code, "message": message } })
}

fn write_frame(out: &mut dyn Write, body: &str) -> io::Result<()> {
    write!(out, "Content-Length: {}\r\n\r\n", body.len())?;
    out.write_all(body.as_bytes())?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(body: &[u8]) -> Vec<u8> {
        let mut out = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
        out.extend_from_slice(body);
        out
    }

    /// The messages delivered and the error codes replied for `input`.
    fn read_all(input: &[u8]) -> (Vec<String>, Vec<(Value, i64)>) {
        let mut delivered = Vec::new();
        let mut replies = Vec::new();
        read_messages(
            &mut &input[..],
            |message| {
                delivered.push(match message {
                    Message::Request(r) => r.method,
                    Message::Notification(n) => n.method,
                    Message::Response(r) => format!("response {:?}", r.id),
                });
                true
            },
            |reply| {
                let value: Value = serde_json::from_str(reply).map_err(io::Error::other)?;
                replies.push((value["id"].clone(), value["error"]["code"].as_i64().unwrap_or(0)));
                Ok(())
            },
        );
        (delivered, replies)
    }

    #[test]
    fn bad_bodies_get_error_responses_and_reading_goes_on() {
        let mut input = Vec::new();
        input.extend(frame(br#"{"jsonrpc":"2.0","id":1,"method":"initialize","#));
        input.extend(frame(br#"{"hello":"world"}"#));
        input.extend(frame(br#"{"id":7,"hello":"world"}"#));
        input.extend(frame(b"[1, 2]"));
        input.extend(frame(b"\xff\xfe not utf-8"));
        input.extend(frame(br#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#));
        let (delivered, replies) = read_all(&input);
        assert_eq!(delivered, ["initialized"]);
        assert_eq!(
            replies,
            [
                (Value::Null, PARSE_ERROR),
                (Value::Null, INVALID_REQUEST),
                (json!(7), INVALID_REQUEST),
                (Value::Null, INVALID_REQUEST),
                (Value::Null, PARSE_ERROR),
            ]
        );
    }

    #[test]
    fn a_broken_frame_ends_the_input() {
        for broken in [
            &b"Content-Length: abc\r\n\r\n{}"[..],
            b"Content-Length: 10\n\n{}",
            b"Content-Type: x\r\n\r\n{}",
            b"Content-Length: 100\r\n\r\n{\"jsonrpc\":\"2.0\"}",
            b"Content-Length: 2\r\nno colon\r\n\r\n{}",
        ] {
            let mut input = frame(br#"{"jsonrpc":"2.0","method":"a"}"#);
            input.extend_from_slice(broken);
            input.extend(frame(br#"{"jsonrpc":"2.0","method":"never"}"#));
            let (delivered, replies) = read_all(&input);
            assert_eq!(delivered, ["a"], "{:?}", String::from_utf8_lossy(broken));
            assert!(replies.is_empty());
        }
    }

    #[test]
    fn the_exit_notification_ends_the_input() {
        let mut input = frame(br#"{"jsonrpc":"2.0","method":"exit"}"#);
        input.extend(frame(br#"{"jsonrpc":"2.0","method":"after"}"#));
        assert_eq!(read_all(&input).0, ["exit"]);
    }
}
