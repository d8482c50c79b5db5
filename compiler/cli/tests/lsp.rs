//! End-to-end tests of `policyc lsp`: start the real binary and speak JSON-RPC over stdio.
//! Every wait has a timeout (see `lsp_client`), so a hung server fails instead of hanging.

#![allow(clippy::unwrap_used)]

mod lsp_client;

use lsp_client::{apply_edits, position_of, Client};
use serde_json::{json, Value};

const BIN: &str = env!("CARGO_BIN_EXE_policyc");
const URI: &str = "file:///tmp/policyc-lsp-test/fetch.pol";

/// Two unknown types, after a comment and a block comment with non-ASCII text, so byte,
/// character and UTF-16 columns all differ.
const WITH_ERRORS: &str = "// Müll ☕ — a comment with non-ASCII text
use moma

entity kübel: Objct
/* 🤖 */ entity box: Objekt
entity delivery: Location

task Fetch { goal ObjectAt(kübel, delivery) }
";

const FETCH: &str = "// Müll ☕ — a comment with non-ASCII text
use moma

entity kübel: Object
/* 🤖 */ entity box: Object
entity delivery: Location

task Fetch {
    goal ObjectAt(kübel, delivery)
    goal ObjectAt(box, delivery)
}
";

/// The paper's chattering example: `Place` wants the robot at `at` before it picks `o`.
const CHATTERING: &str = "type Location
type Object: Location

condition RobotAt(target: Location) exclusive
condition InHand(o: Object)
condition ObjectAt(o: Object, at: Location)

skill MoveTo(target: Location) { post RobotAt(target) }
skill Pick(o: Object) { pre RobotAt(o) post InHand(o) del ObjectAt(o, _) }
skill Place(o: Object, at: Location) {
    pre  RobotAt(at), InHand(o)
    post ObjectAt(o, at)
    del  InHand(o)
}

entity cube: Object
entity delivery: Location

task Fetch { goal ObjectAt(cube, delivery) }
";

fn range(start: (u64, u64), end: (u64, u64)) -> Value {
    json!({ "start": { "line": start.0, "character": start.1 }, "end": { "line": end.0, "character": end.1 } })
}

fn at(uri: &str, position: Value) -> Value {
    json!({ "textDocument": { "uri": uri }, "position": position })
}

fn open_fetch(client: &mut Client) {
    client.open(URI, 1, FETCH);
    let diagnostics = client.diagnostics(URI, 1);
    assert_eq!(diagnostics, Vec::<Value>::new(), "the fetch example has no problems");
}

#[test]
fn initialize_announces_the_capabilities() {
    let (client, init) = Client::start(BIN);
    let capabilities = &init["capabilities"];
    assert_eq!(capabilities["positionEncoding"], "utf-16");
    assert_eq!(capabilities["textDocumentSync"]["change"], 1, "full sync");
    for capability in [
        "hoverProvider",
        "definitionProvider",
        "referencesProvider",
        "documentSymbolProvider",
        "documentFormattingProvider",
    ] {
        assert_eq!(capabilities[capability], true, "{capability}");
    }
    assert_eq!(capabilities["codeActionProvider"]["codeActionKinds"], json!(["quickfix"]));
    assert!(capabilities["completionProvider"].is_object());
    assert!(capabilities["semanticTokensProvider"]["legend"]["tokenTypes"].is_array());
    assert_eq!(init["serverInfo"]["name"], "policyc");
    assert!(client.shutdown().success());
}

#[test]
fn diagnostics_have_utf16_ranges_and_clear_when_fixed() {
    let (mut client, _) = Client::start(BIN);
    client.open(URI, 1, WITH_ERRORS);
    let diagnostics = client.diagnostics(URI, 1);
    assert_eq!(diagnostics.len(), 2, "{diagnostics:#?}");
    let first = &diagnostics[0];
    assert_eq!(first["code"], "unknown-type");
    assert_eq!(first["severity"], 1);
    assert_eq!(first["source"], "policyc");
    // `entity kübel: ` is 14 UTF-16 units (15 bytes).
    assert_eq!(first["range"], range((3, 14), (3, 19)));
    assert!(first["message"].as_str().unwrap().contains("no type named `Objct`"));
    assert!(first["message"].as_str().unwrap().contains("help: did you mean `Object`?"));
    let second = &diagnostics[1];
    // `/* 🤖 */ entity box: ` is 21 UTF-16 units (20 characters, 24 bytes).
    assert_eq!(second["range"], range((4, 21), (4, 27)));

    client.change(URI, 2, FETCH);
    assert_eq!(client.diagnostics(URI, 2), Vec::<Value>::new());

    // Saving publishes again (for the same version).
    client.notify("textDocument/didSave", json!({ "textDocument": { "uri": URI } }));
    assert_eq!(client.diagnostics(URI, 2), Vec::<Value>::new());

    // Closing clears the document's diagnostics.
    client.notify("textDocument/didClose", json!({ "textDocument": { "uri": URI } }));
    let cleared = client.wait_for(|m| {
        m["method"] == "textDocument/publishDiagnostics"
            && m["params"]["uri"] == URI
            && m["params"]["version"].is_null()
    });
    assert_eq!(cleared["params"]["diagnostics"], json!([]));
    assert!(client.shutdown().success());
}

#[test]
fn warnings_and_related_information_are_published() {
    let (mut client, _) = Client::start(BIN);
    let text = "type Location\ntype Location\ncondition Waved\n";
    client.open(URI, 1, text);
    let diagnostics = client.diagnostics(URI, 1);
    let duplicate = diagnostics.iter().find(|d| d["code"] == "duplicate-definition").expect("a duplicate");
    assert_eq!(duplicate["range"], range((1, 5), (1, 13)));
    let related = duplicate["relatedInformation"].as_array().expect("related information");
    assert_eq!(related[0]["location"]["uri"], URI);
    assert_eq!(related[0]["location"]["range"], range((0, 5), (0, 13)));
    let unused = diagnostics.iter().find(|d| d["code"] == "unused-declaration").expect("an unused warning");
    assert_eq!(unused["severity"], 2);
    assert_eq!(unused["tags"], json!([1]));
    assert!(client.shutdown().success());
}

#[test]
fn hover_describes_skills_conditions_and_entities() {
    let (mut client, _) = Client::start(BIN);
    let text = format!("{FETCH}skill Fly(o: Object) {{ pre RobotAt(o) post InHand(o) cost 3 }}\n");
    client.open(URI, 1, &text);
    client.diagnostics(URI, 1);

    // A skill: signature and clauses.
    let hover = client.request("textDocument/hover", at(URI, position_of(&text, "Fly", 0, 1)));
    let value = hover["contents"]["value"].as_str().unwrap();
    assert!(
        value.contains("skill Fly(o: Object) {\n    pre  RobotAt(o)\n    post InHand(o)\n    cost 3\n}"),
        "{value}"
    );
    assert_eq!(hover["range"], json!(position_range(&text, "Fly", 0, 3)));

    // A stdlib condition: who achieves it and who falsifies it.
    let hover = client.request("textDocument/hover", at(URI, position_of(&text, "RobotAt", 0, 2)));
    let value = hover["contents"]["value"].as_str().unwrap();
    assert!(value.contains("condition RobotAt(target: Location) exclusive"), "{value}");
    assert!(
        value.contains("**Achieved by:**\n- `skill MoveTo(target: Location)` — post `RobotAt(target)`"),
        "{value}"
    );
    assert!(value.contains("- `skill Recharge` — del `RobotAt(_)`"), "{value}");
    assert!(value.contains("displaces every other instance (exclusive)"), "{value}");
    assert!(value.contains("declared in `<stdlib>/moma.pol`"), "{value}");

    // An entity: its type and supertypes.
    let hover = client.request("textDocument/hover", at(URI, position_of(&text, "kübel", 1, 1)));
    let value = hover["contents"]["value"].as_str().unwrap();
    assert!(value.contains("entity kübel: Object"), "{value}");
    assert!(value.contains("type `Object: Location`"), "{value}");

    // Whitespace: nothing.
    let hover = client.request("textDocument/hover", at(URI, json!({ "line": 2, "character": 0 })));
    assert_eq!(hover, Value::Null);
    assert!(client.shutdown().success());
}

/// The LSP range of the `n`th `needle` (of `len` bytes of ASCII) in `text`.
fn position_range(text: &str, needle: &str, n: usize, len: usize) -> Value {
    let start = position_of(text, needle, n, 0);
    let end =
        json!({ "line": start["line"], "character": start["character"].as_u64().unwrap() + len as u64 });
    json!({ "start": start, "end": end })
}

#[test]
fn definition_jumps_within_the_file_and_into_the_stdlib() {
    let (mut client, _) = Client::start(BIN);
    open_fetch(&mut client);

    // `kübel` in the goal → its entity declaration (line 3, after `entity `).
    let location = client.request("textDocument/definition", at(URI, position_of(FETCH, "kübel", 1, 0)));
    assert_eq!(location["uri"], URI);
    assert_eq!(location["range"], range((3, 7), (3, 12)));

    // `Object` → `type Object: Location` in the read-only stdlib copy.
    let location = client.request("textDocument/definition", at(URI, position_of(FETCH, "Object", 0, 0)));
    let uri = location["uri"].as_str().unwrap();
    assert!(uri.starts_with("file:///") && uri.ends_with("/moma.pol"), "{uri}");
    let line = location["range"]["start"]["line"].as_u64().unwrap() as usize;
    let stdlib_line = policyc_sema::MOMA_SOURCE.lines().nth(line).unwrap();
    assert!(stdlib_line.starts_with("type Object"), "{stdlib_line}");
    let path = uri.trim_start_matches("file://");
    assert_eq!(std::fs::read_to_string(path).unwrap(), policyc_sema::MOMA_SOURCE);
    assert!(client.shutdown().success());
}

#[test]
fn references_list_every_use() {
    let (mut client, _) = Client::start(BIN);
    open_fetch(&mut client);
    let params = |include: bool| {
        let mut params = at(URI, position_of(FETCH, "delivery", 0, 1));
        params["context"] = json!({ "includeDeclaration": include });
        params
    };
    let uses = client.request("textDocument/references", params(false));
    let ranges: Vec<&Value> = uses.as_array().unwrap().iter().map(|l| &l["range"]).collect();
    assert_eq!(ranges, vec![&range((8, 25), (8, 33)), &range((9, 23), (9, 31))]);
    let with_declaration = client.request("textDocument/references", params(true));
    assert_eq!(with_declaration.as_array().unwrap().len(), 3);
    assert_eq!(with_declaration[0]["range"], range((5, 7), (5, 15)));
    assert!(client.shutdown().success());
}

#[test]
fn document_symbols_give_the_outline() {
    let (mut client, _) = Client::start(BIN);
    client.open(URI, 1, CHATTERING);
    client.diagnostics(URI, 1);
    let symbols = client.request("textDocument/documentSymbol", json!({ "textDocument": { "uri": URI } }));
    let names: Vec<&str> = symbols.as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        vec![
            "Location", "Object", "RobotAt", "InHand", "ObjectAt", "MoveTo", "Pick", "Place", "cube",
            "delivery", "Fetch"
        ]
    );
    let place = &symbols[7];
    assert_eq!(place["kind"], 12, "a skill is a function");
    assert_eq!(place["selectionRange"], range((9, 6), (9, 11)));
    assert_eq!(place["range"]["start"], json!({ "line": 9, "character": 0 }));
    assert_eq!(place["range"]["end"], json!({ "line": 13, "character": 1 }));
    let params: Vec<&str> =
        place["children"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(params, vec!["o", "at"]);
    let task = &symbols[10];
    assert_eq!(task["children"][0]["name"], "ObjectAt(cube, delivery)");
    assert!(client.shutdown().success());
}

#[test]
fn completion_offers_names_of_the_expected_type_and_keywords() {
    let (mut client, _) = Client::start(BIN);
    let text = "use moma\nentity cube: Object\nentity delivery: Location\ntask Fetch {\n    goal InHand()\n    goal ObjectAt(cube, )\n    goal \n}\n";
    client.open(URI, 1, text);
    client.diagnostics(URI, 1);
    let labels = |result: Value| -> Vec<String> {
        let items = if result.is_array() { result } else { result["items"].clone() };
        items.as_array().unwrap().iter().map(|i| i["label"].as_str().unwrap().to_string()).collect()
    };

    // `InHand(|)`: only objects fit.
    let items = client.request("textDocument/completion", at(URI, position_of(text, "InHand(", 0, 7)));
    assert_eq!(labels(items), vec!["cube"]);
    // `ObjectAt(cube, |)`: a Location, and an Object is a Location.
    let items = client.request("textDocument/completion", at(URI, position_of(text, "cube, ", 0, 6)));
    assert_eq!(labels(items), vec!["cube", "delivery"]);
    // After `goal`: the conditions in scope.
    let items =
        labels(client.request("textDocument/completion", at(URI, position_of(text, "goal \n", 0, 5))));
    for condition in ["RobotAt", "InHand", "ObjectAt", "BatteryOk", "Safe"] {
        assert!(items.contains(&condition.to_string()), "{condition} in {items:?}");
    }
    assert!(!items.contains(&"cube".to_string()));
    // After `entity cube: ` … a type.
    let items = labels(client.request("textDocument/completion", at(URI, position_of(text, "Object", 0, 0))));
    assert_eq!(items, vec!["Location", "Object"]);
    // Inside a skill: its parameters that fit come first, then the entities.
    let skill = "skill Wave(o: Object, n: Number) { pre RobotAt() post InHand(o) }\n";
    let with_skill = format!("{text}type Number\n{skill}");
    client.change(URI, 2, &with_skill);
    client.diagnostics(URI, 2);
    let items =
        client.request("textDocument/completion", at(URI, position_of(&with_skill, "RobotAt()", 0, 8)));
    assert_eq!(labels(items), vec!["o", "cube", "delivery"]);
    // At the top level: the item keywords.
    let items =
        labels(client.request("textDocument/completion", at(URI, json!({ "line": 8, "character": 0 }))));
    assert_eq!(items, vec!["use", "type", "entity", "condition", "skill", "task"]);
    assert!(client.shutdown().success());
}

#[test]
fn the_chattering_quick_fix_reorders_the_preconditions() {
    let (mut client, _) = Client::start(BIN);
    client.open(URI, 1, CHATTERING);
    let diagnostics = client.diagnostics(URI, 1);
    let chattering =
        diagnostics.iter().find(|d| d["code"] == "chattering-order").expect("a chattering diagnostic");
    assert_eq!(chattering["range"], range((10, 22), (10, 31)));

    let params = json!({
        "textDocument": { "uri": URI },
        "range": chattering["range"],
        "context": { "diagnostics": [chattering] },
    });
    let actions = client.request("textDocument/codeAction", params);
    let actions = actions.as_array().unwrap();
    assert_eq!(actions.len(), 1, "{actions:#?}");
    let action = &actions[0];
    assert_eq!(action["kind"], "quickfix");
    assert_eq!(action["isPreferred"], true);
    assert_eq!(action["diagnostics"][0]["code"], "chattering-order");
    let edits = action["edit"]["changes"][URI].as_array().unwrap();
    let fixed = apply_edits(CHATTERING, edits);
    assert!(fixed.contains("pre  InHand(o), RobotAt(at)"), "{fixed}");

    client.change(URI, 2, &fixed);
    let errors: Vec<Value> = client.diagnostics(URI, 2).into_iter().filter(|d| d["severity"] == 1).collect();
    assert_eq!(errors, Vec::<Value>::new());
    // Away from the conflict there is nothing to fix.
    let params = json!({
        "textDocument": { "uri": URI },
        "range": range((0, 0), (0, 1)),
        "context": { "diagnostics": [] },
    });
    assert_eq!(client.request("textDocument/codeAction", params), json!([]));
    assert!(client.shutdown().success());
}

#[test]
fn formatting_gives_the_fmt_layout() {
    let (mut client, _) = Client::start(BIN);
    let text = "use moma\nentity   cube:Object\nentity delivery: Location\ntask Fetch {\ngoal ObjectAt(cube,delivery)\n   }\n";
    client.open(URI, 1, text);
    let params = json!({ "textDocument": { "uri": URI }, "options": { "tabSize": 4, "insertSpaces": true } });
    let edits = client.request("textDocument/formatting", params.clone());
    let formatted = apply_edits(text, edits.as_array().unwrap());
    let expected = policyc_syntax::format::format_source(policyc_syntax::FileId(0), text).unwrap();
    assert_eq!(formatted, expected);
    assert_ne!(formatted, text);

    // Formatted text needs no edits; text that does not parse gets none (null).
    client.change(URI, 2, &formatted);
    assert_eq!(client.request("textDocument/formatting", params.clone()), json!([]));
    client.change(URI, 3, "skill {{{ (");
    assert_eq!(client.request("textDocument/formatting", params), Value::Null);
    assert!(client.shutdown().success());
}

#[test]
fn unknown_requests_fail_and_unknown_notifications_are_ignored() {
    let (mut client, _) = Client::start(BIN);
    client.notify("policyc/somethingNew", json!({ "x": 1 }));
    client.notify("$/setTrace", json!({ "value": "off" }));
    let id = client.send_request("policyc/unknownRequest", json!({}));
    let response = client.response(id);
    assert_eq!(response["error"]["code"], -32601);
    // Malformed parameters of a known request: an error response, not a crash.
    let id = client
        .send_request("textDocument/hover", json!({ "textDocument": { "uri": URI }, "position": "nowhere" }));
    client.open(URI, 1, FETCH);
    let response = client.response(id);
    assert!(response["error"].is_object() || response["result"].is_null(), "{response}");
    // Requests about documents that are not open answer null.
    let hover = client
        .request("textDocument/hover", at("file:///not/open.pol", json!({ "line": 0, "character": 0 })));
    assert_eq!(hover, Value::Null);
    // Positions far outside the document are clamped, not fatal.
    let hover = client.request("textDocument/hover", at(URI, json!({ "line": 100000, "character": 100000 })));
    assert_eq!(hover, Value::Null);
    assert!(client.is_alive());
    assert!(client.shutdown().success());
}

#[test]
fn exit_without_shutdown_is_an_error_exit() {
    let (mut client, _) = Client::start(BIN);
    client.notify("exit", Value::Null);
    client.close_stdin();
    assert_eq!(client.wait_exit().code(), Some(1));
}

#[test]
fn requests_after_shutdown_are_refused() {
    let (mut client, _) = Client::start(BIN);
    assert_eq!(client.request("shutdown", Value::Null), Value::Null);
    let id = client.send_request("textDocument/hover", at(URI, json!({ "line": 0, "character": 0 })));
    assert_eq!(client.response(id)["error"]["code"], -32600);
    client.notify("exit", Value::Null);
    client.close_stdin();
    assert_eq!(client.wait_exit().code(), Some(0));
}

#[test]
fn a_burst_of_changes_publishes_the_newest_version_last_and_never_a_stale_one() {
    let (mut client, _) = Client::start(BIN);
    client.open(URI, 1, FETCH);
    let last = 60;
    for version in 2..=last {
        // Even versions are broken, odd ones fine; the last one (even) is broken.
        let text = if version % 2 == 0 { WITH_ERRORS } else { FETCH };
        client.change(URI, version, text);
    }
    assert_eq!(client.diagnostics(URI, last).len(), 2);
    let published: Vec<i64> = client
        .drain(|m| m["method"] == "textDocument/publishDiagnostics")
        .iter()
        .map(|m| m["params"]["version"].as_i64().unwrap())
        .collect();
    // Whatever was published before the last one came in increasing order (no stale result
    // overwrote a newer one); and coalescing usually skips many versions.
    assert!(published.windows(2).all(|w| w[0] < w[1]), "{published:?}");
    assert!(published.iter().all(|&v| v < last));
    // A request after the burst answers from the newest text.
    let hover = client.request("textDocument/hover", at(URI, position_of(WITH_ERRORS, "Objct", 0, 1)));
    assert_eq!(hover, Value::Null, "an unknown type has no hover");
    assert!(client.shutdown().success());
}

#[test]
fn semantic_tokens_classify_names_by_what_they_resolve_to() {
    let (mut client, _) = Client::start(BIN);
    let text = "use moma\n// ☕\nentity kübel: Object\n";
    client.open(URI, 1, text);
    client.diagnostics(URI, 1);
    let result =
        client.request("textDocument/semanticTokens/full", json!({ "textDocument": { "uri": URI } }));
    let data: Vec<u64> = result["data"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    // (delta line, delta start, length, type, modifiers) per token; types index the legend:
    // keyword 0, comment 1, type 3, enumMember (entity) 4, namespace 9; modifiers: declaration 1,
    // defaultLibrary 2.
    let tokens: Vec<&[u64]> = data.chunks(5).collect();
    assert_eq!(
        tokens,
        vec![
            &[0, 0, 3, 0, 0][..], // use
            &[0, 4, 4, 9, 2],     // moma (a module from the standard library)
            &[1, 0, 4, 1, 0],     // // ☕ (4 UTF-16 units)
            &[1, 0, 6, 0, 0],     // entity
            &[0, 7, 5, 4, 1],     // kübel, declared here
            &[0, 7, 6, 3, 2],     // Object, from the stdlib
        ]
    );
    assert!(client.shutdown().success());
}

#[test]
fn hover_on_types_tasks_for_variables_and_modules() {
    let (mut client, _) = Client::start(BIN);
    let text = "use moma\nentity a, b: Object\ntask Tidy {\n    goal InHand(o) for o: Object\n}\n";
    client.open(URI, 1, text);
    client.diagnostics(URI, 1);
    let hover_text = |client: &mut Client, needle: &str, n: usize| -> String {
        let hover = client.request("textDocument/hover", at(URI, position_of(text, needle, n, 0)));
        hover["contents"]["value"].as_str().unwrap_or("").to_string()
    };
    let value = hover_text(&mut client, "Object", 0);
    assert!(value.contains("type Object: Location"), "{value}");
    assert!(value.contains("entities: `a`, `b`"), "{value}");
    let value = hover_text(&mut client, "Tidy", 0);
    assert!(value.contains("task Tidy"), "{value}");
    assert!(value.contains("1. goal `InHand(a)`\n2. goal `InHand(b)`"), "{value}");
    let value = hover_text(&mut client, "o)", 0);
    assert!(value.contains("for o: Object"), "{value}");
    let value = hover_text(&mut client, "moma", 0);
    assert!(value.contains("the embedded standard library `<stdlib>/moma.pol`"), "{value}");
    assert!(client.shutdown().success());
}

#[test]
fn retry_backoff_and_timeout_in_the_editor() {
    let (mut client, _) = Client::start(BIN);
    let text = "use moma\nentity cube: Object\nentity delivery: Location\n\
                skill Drive(target: Location) {\n    post RobotAt(target)\n    retry 2\n    backoff 1.5s\n    timeout 30s\n}\n\
                skill Crawl(target: Location) {\n    post RobotAt(target)\n    cost 3\n    \n}\n\
                task Fetch { goal ObjectAt(cube, delivery) }\n";
    client.open(URI, 1, text);
    assert_eq!(client.diagnostics(URI, 1), Vec::<Value>::new());
    let hover_text = |client: &mut Client, needle: &str| -> String {
        let hover = client.request("textDocument/hover", at(URI, position_of(text, needle, 0, 1)));
        hover["contents"]["value"].as_str().unwrap_or("").to_string()
    };
    // The skill's hover lists the clauses; each keyword explains itself.
    let value = hover_text(&mut client, "Drive");
    assert!(value.contains("    cost 1\n    retry 2\n    backoff 1.5s\n    timeout 30s\n}"), "{value}");
    assert!(hover_text(&mut client, "retry").contains("N more attempts"));
    assert!(hover_text(&mut client, "backoff").contains("before each retry"));
    assert!(hover_text(&mut client, "timeout").contains("is cancelled"));
    // In a skill body the three keywords are offered with the others.
    let labels = |result: Value| -> Vec<String> {
        let items = if result.is_array() { result } else { result["items"].clone() };
        items.as_array().unwrap().iter().map(|i| i["label"].as_str().unwrap().to_string()).collect()
    };
    let items =
        labels(client.request("textDocument/completion", at(URI, position_of(text, "cost 3\n    ", 0, 11))));
    assert_eq!(items, ["pre", "post", "del", "cost", "retry", "backoff", "timeout"]);
    // Semantic tokens: the keywords are keywords, the durations numbers.
    let result =
        client.request("textDocument/semanticTokens/full", json!({ "textDocument": { "uri": URI } }));
    let data: Vec<u64> = result["data"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    let tokens: Vec<&[u64]> = data.chunks(5).collect();
    let backoff_line = text[..text.find("backoff").unwrap()].matches('\n').count() as u64;
    let mut line = 0;
    let mut on_backoff_line = Vec::new();
    for token in &tokens {
        line += token[0];
        if line == backoff_line {
            on_backoff_line.push((token[2], token[3]));
        }
    }
    // `backoff` (7 characters, keyword 0) and `1.5s` (4 characters, number).
    assert_eq!(on_backoff_line[0], (7, 0));
    assert_eq!(on_backoff_line[1].0, 4);
    assert_ne!(on_backoff_line[1].1, 0, "a duration is not a keyword");
    // A bad value is a diagnostic with its code in the editor too.
    let broken = text.replace("timeout 30s", "timeout 30");
    client.change(URI, 2, &broken);
    let diagnostics = client.diagnostics(URI, 2);
    assert_eq!(diagnostics.len(), 1, "{diagnostics:?}");
    assert_eq!(diagnostics[0]["code"], "invalid-duration");
    assert!(client.shutdown().success());
}
