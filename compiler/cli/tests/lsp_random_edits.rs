//! Robustness of `policyc lsp` under typing: 1,000 seeded random edits (text inserted or
//! deleted at random places, including non-ASCII text and half comments) streamed as
//! `didChange`, with requests at random (also out-of-range) positions in between. The server
//! must stay up, answer every request without an internal error, and publish only ranges that
//! lie inside the version of the document they were computed for.

#![allow(clippy::unwrap_used)]

mod lsp_client;

use lsp_client::Client;
use serde_json::{json, Value};

const BIN: &str = env!("CARGO_BIN_EXE_policyc");
const URI: &str = "file:///tmp/policyc-lsp-random/random.pol";
const EDITS: usize = 1_000;

const START: &str = "// Müll ☕ — a comment
use moma

entity kübel: Object
/* 🤖 */ entity box: Object
entity delivery: Location

skill Place2(o: Object, at: Location) {
    pre  RobotAt(at), InHand(o)
    post ObjectAt(o, at)
    del  InHand(o)
    cost 2
}

task Fetch {
    always BatteryOk
    goal ObjectAt(kübel, delivery)
    goal ObjectAt(o, delivery) for o: Object
}
";

/// Pieces of text an editing user (or a cat on the keyboard) might insert.
const FRAGMENTS: &[&str] = &[
    "skill ",
    "task ",
    "goal ",
    "always ",
    "pre ",
    "post ",
    "del ",
    "cost ",
    "for ",
    "condition ",
    "exclusive",
    "entity ",
    "type ",
    "use ",
    "moma",
    "RobotAt",
    "InHand(",
    "ObjectAt(kübel, ",
    "Object",
    "Location",
    "(",
    ")",
    "{",
    "}",
    ",",
    ":",
    "_",
    "1.5",
    "\n",
    "\n\n",
    "    ",
    "//",
    "/*",
    "*/",
    "é",
    "🤖",
    "ü",
    "€",
    "\u{200B}",
    "\r\n",
    "x",
    "o: Object",
    "Pick(o)",
    "MoveTo",
    "\t",
];

/// xorshift64*: deterministic, good enough to pick edits.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// A random character boundary of `text`.
fn boundary(rng: &mut Rng, text: &str) -> usize {
    let boundaries: Vec<usize> =
        text.char_indices().map(|(i, _)| i).chain(std::iter::once(text.len())).collect();
    boundaries[rng.below(boundaries.len())]
}

fn edit(rng: &mut Rng, text: &str) -> String {
    let at = boundary(rng, text);
    let delete = text.len() > 4_000 || (rng.below(10) < 4 && !text.is_empty());
    if delete {
        let count = 1 + rng.below(20);
        let end = text[at..].char_indices().nth(count).map_or(text.len(), |(i, _)| at + i);
        format!("{}{}", &text[..at], &text[end..])
    } else {
        let mut inserted = String::new();
        for _ in 0..1 + rng.below(3) {
            inserted.push_str(FRAGMENTS[rng.below(FRAGMENTS.len())]);
        }
        format!("{}{inserted}{}", &text[..at], &text[at..])
    }
}

/// The lines of `text` as LSP clients count them: ended by `\n`, `\r\n` or a lone `\r`.
fn lsp_lines(text: &str) -> Vec<&str> {
    let mut lines = Vec::new();
    let mut rest = text;
    while let Some(end) = rest.find(['\n', '\r']) {
        lines.push(&rest[..end]);
        let terminator = if rest[end..].starts_with("\r\n") { 2 } else { 1 };
        rest = &rest[end + terminator..];
    }
    lines.push(rest);
    lines
}

/// Is `position` a place in `text` (line exists, column within the line, in UTF-16 units)?
fn inside(text: &str, position: &Value) -> bool {
    let line = position["line"].as_u64().unwrap() as usize;
    let character = position["character"].as_u64().unwrap() as usize;
    match lsp_lines(text).get(line) {
        Some(content) => character <= content.chars().map(char::len_utf16).sum::<usize>(),
        None => false,
    }
}

fn random_position(rng: &mut Rng, text: &str) -> Value {
    let lines = lsp_lines(text).len();
    // One in five is deliberately out of range.
    let (line, character) = if rng.below(5) == 0 {
        (rng.below(1_000), rng.below(1_000))
    } else {
        (rng.below(lines), rng.below(40))
    };
    json!({ "line": line, "character": character })
}

/// Assert every range of one publication lies inside the text of its version; returns how
/// many diagnostics were checked.
fn check_ranges(text: &str, version: i64, diagnostics: &[Value]) -> usize {
    for diagnostic in diagnostics {
        let range = &diagnostic["range"];
        let (start, end) = (&range["start"], &range["end"]);
        assert!(inside(text, start) && inside(text, end), "{range} outside version {version}: {text:?}");
        let key = |p: &Value| (p["line"].as_u64(), p["character"].as_u64());
        assert!(key(start) <= key(end), "{range} is reversed");
        for related in diagnostic["relatedInformation"].as_array().into_iter().flatten() {
            if related["location"]["uri"] == URI {
                let range = &related["location"]["range"];
                assert!(inside(text, &range["start"]) && inside(text, &range["end"]), "related {range}");
            }
        }
    }
    diagnostics.len()
}

#[test]
fn a_thousand_random_edits_never_kill_the_server_and_ranges_stay_inside() {
    let (mut client, _) = Client::start(BIN);
    let mut rng = Rng(0x5EED_0FC0_FFEE);
    let mut texts = vec![String::new(), START.to_string()];
    client.open(URI, 1, START);
    let mut request_ids = Vec::new();
    let mut checked = 0;
    let mut published = 0;
    for step in 0..EDITS {
        let next = edit(&mut rng, texts.last().unwrap());
        let version = texts.len() as i64;
        client.change(URI, version, &next);
        texts.push(next);
        if step % 20 == 0 {
            let text = texts.last().unwrap().clone();
            let position = random_position(&mut rng, &text);
            let document = json!({ "uri": URI });
            let at = json!({ "textDocument": document, "position": position });
            let (method, params) = match rng.below(6) {
                0 => ("textDocument/hover", at),
                1 => ("textDocument/definition", at),
                2 => ("textDocument/completion", at),
                3 => ("textDocument/documentSymbol", json!({ "textDocument": document })),
                4 => ("textDocument/semanticTokens/full", json!({ "textDocument": document })),
                _ => (
                    "textDocument/codeAction",
                    json!({ "textDocument": document, "range": { "start": position, "end": position },
                            "context": { "diagnostics": [] } }),
                ),
            };
            request_ids.push((client.send_request(method, params), method));
        }
        // Most edits stream without waiting (so checks are coalesced); every tenth waits for its
        // diagnostics, so a hundred versions are certainly published and checked.
        if step % 10 == 9 {
            let diagnostics = client.diagnostics(URI, version);
            checked += check_ranges(&texts[version as usize], version, &diagnostics);
            published += 1;
        }
    }
    let last = texts.len() as i64 - 1;
    if (EDITS - 1) % 10 != 9 {
        let diagnostics = client.diagnostics(URI, last);
        checked += check_ranges(&texts[last as usize], last, &diagnostics);
    }
    for (id, method) in request_ids {
        let response = client.response(id);
        assert!(response.get("error").is_none(), "`{method}` failed: {response}");
    }
    assert!(client.is_alive(), "the server died");

    let others = client.drain(|m| m["method"] == "textDocument/publishDiagnostics");
    let mut versions = Vec::new();
    for message in &others {
        let version = message["params"]["version"].as_i64().unwrap();
        versions.push(version);
        let diagnostics = message["params"]["diagnostics"].as_array().unwrap();
        checked += check_ranges(&texts[version as usize], version, diagnostics);
    }
    assert!(versions.windows(2).all(|w| w[0] < w[1]), "stale diagnostics published: {versions:?}");
    assert!(checked > 100, "random edits produced only {checked} diagnostics");
    eprintln!(
        "{} of {EDITS} versions published, {checked} diagnostic ranges checked",
        published + others.len()
    );
    assert!(client.shutdown().success());
}
