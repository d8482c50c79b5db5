//! Formatter tests: the canonical layout, comments kept in place, idempotence, refusal of
//! broken files, and insta snapshots of formatted output.

use policyc_syntax::{format::format_source, parser::parse, FileId};

#[path = "common/mod.rs"]
mod common;

fn fmt(text: &str) -> String {
    let formatted = match format_source(FileId(0), text) {
        Ok(formatted) => formatted,
        Err(diagnostics) => panic!("refused: {diagnostics:#?}"),
    };
    let again = format_source(FileId(0), &formatted).unwrap_or_default();
    assert_eq!(again, formatted, "not idempotent");
    let (before, _) = parse(FileId(0), text);
    let (after, _) = parse(FileId(0), &formatted);
    assert_eq!(common::shape(&before), common::shape(&after), "meaning changed");
    formatted
}

#[test]
fn the_standard_library_is_already_formatted() {
    let text = include_str!("../../../stdlib/moma.pol");
    assert_eq!(fmt(text), text);
}

#[test]
fn skills_get_one_aligned_clause_per_line() {
    assert_eq!(
        fmt("skill Place(o:Object,at : Location){pre InHand(o),RobotAt(at) post ObjectAt(o,at) del InHand(o) cost 2}"),
        "skill Place(o: Object, at: Location) {\n    pre  InHand(o), RobotAt(at)\n    post ObjectAt(o, at)\n    del  InHand(o)\n    cost 2\n}\n"
    );
}

#[test]
fn retry_backoff_and_timeout_get_a_line_each() {
    let formatted = fmt(
        "skill MoveTo(target: Location) { post RobotAt(target) retry 2 backoff 1s timeout   30s } skill B { post X retry - 1 }",
    );
    assert_eq!(
        formatted,
        "skill MoveTo(target: Location) {\n    post RobotAt(target)\n    retry 2\n    backoff 1s\n    timeout 30s\n}\nskill B {\n    post X\n    retry -1\n}\n"
    );
}

#[test]
fn empty_bodies_stay_on_one_line() {
    assert_eq!(fmt("skill Idle {\n\n}\ntask T {  }"), "skill Idle {}\ntask T {}\n");
}

#[test]
fn entities_and_tasks() {
    assert_eq!(
        fmt("entity a ,b:T\ntask Fetch { always BatteryOk goal At(a, b)   goal At(o, b) for o : T }"),
        "entity a, b: T\ntask Fetch {\n    always BatteryOk\n    goal At(a, b)\n    goal At(o, b) for o: T\n}\n"
    );
}

#[test]
fn blank_lines_between_items_are_kept_and_collapsed() {
    assert_eq!(fmt("\n\ntype A\ntype B\n\n\n\ntype C\n\n\n"), "type A\ntype B\n\ntype C\n");
}

#[test]
fn blank_lines_inside_a_body_are_kept_once_but_not_after_the_brace() {
    assert_eq!(
        fmt("skill S {\n\n    pre A\n\n\n    post B\n\n}"),
        "skill S {\n    pre  A\n\n    post B\n}\n"
    );
}

#[test]
fn own_line_comments_are_indented_like_the_next_line() {
    assert_eq!(
        fmt("  // about S\nskill S {\n// before pre\n        pre A\n  // at the end\n}\n"),
        "// about S\nskill S {\n    // before pre\n    pre  A\n    // at the end\n}\n"
    );
}

#[test]
fn trailing_comments_keep_their_column_or_get_one_space() {
    assert_eq!(
        fmt("type   A          // aligned\ntype B: A  // close\n"),
        "type A            // aligned\ntype B: A  // close\n"
    );
    assert_eq!(fmt("entity    a,b,c:T // moved left\n"), "entity a, b, c: T // moved left\n");
    assert_eq!(fmt("type Long: Supertype//tight\n"), "type Long: Supertype //tight\n");
}

#[test]
fn a_line_comment_inside_a_clause_breaks_it() {
    assert_eq!(
        fmt("skill S(a: A, // why a\n b: B) { pre P(a), // first\n Q(b) }"),
        // `// first` keeps its source column (19).
        "skill S(a: A, // why a\n    b: B) {\n    pre  P(a),     // first\n        Q(b)\n}\n"
    );
}

#[test]
fn block_comments_inline_and_multi_line() {
    assert_eq!(fmt("type /* the */ A"), "type /* the */ A\n");
    assert_eq!(
        fmt("skill S {\n      /* two\n         lines */\n  post A\n}"),
        "skill S {\n    /* two\n         lines */\n    post A\n}\n"
    );
}

#[test]
fn comments_in_an_otherwise_empty_body_keep_it_open() {
    assert_eq!(fmt("skill S { /* todo */ }"), "skill S { /* todo */\n}\n");
    assert_eq!(fmt("task T {\n// later\n}"), "task T {\n    // later\n}\n");
}

#[test]
fn line_comments_lose_trailing_whitespace_and_carriage_returns() {
    assert_eq!(fmt("type A // c  \r\ntype B\r\n"), "type A // c\ntype B\n");
}

#[test]
fn empty_and_comment_only_files() {
    assert_eq!(fmt(""), "");
    assert_eq!(fmt("\n\n"), "");
    assert_eq!(fmt("// only\n\n\n// comments"), "// only\n\n// comments\n");
}

#[test]
fn files_with_errors_are_refused_with_their_diagnostics() {
    let Err(diagnostics) = format_source(FileId(0), "type A\nskill S { pre }\ntype €") else {
        panic!("a broken file was formatted")
    };
    let codes: Vec<&str> = diagnostics.iter().map(|d| d.code.as_str()).collect();
    // Sorted by position: `pre }`, then `€`, then the end of the file after `type`.
    assert_eq!(codes, ["syntax-error", "invalid-character", "syntax-error"]);
}

#[test]
fn snapshot_of_a_messy_domain() {
    let messy = "use moma\n\
                 // types\n\
                 type   Tool : Object   // hand tools\n\
                 entity hammer,wrench :Tool\n\n\n\n\
                 condition Holding( t:Tool ) exclusive\n\
                 /* Grab a tool\n   from the rack. */\n\
                 skill Grab(t:Tool){ pre RobotAt(t) post Holding(t)  del ArmTucked,Holding(_) cost 1.5 }\n\
                 skill Nothing{}\n\
                 task Fix{always BatteryOk // never below 20%\n goal Holding(hammer) goal Holding(t) for t:Tool}\n";
    insta::assert_snapshot!("messy_domain", fmt(messy));
}

#[test]
fn snapshot_of_comments_everywhere() {
    let text = "/* header */ type A // after a\n\
                skill S( // params\n  x: A ) /* before body */ {\n\
                // first\n pre P(x) /* mid */ , Q // end of pre\n\
                \n\n // second\n post R(x)\n // last\n} // after skill\n\
                // end of file\n";
    insta::assert_snapshot!("comments_everywhere", fmt(text));
}

#[test]
fn snapshot_of_a_generated_file() {
    insta::assert_snapshot!("generated_40_lines", fmt(&common::generated_file(40)));
}
