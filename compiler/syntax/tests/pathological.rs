//! Hostile inputs: each must give diagnostics (or a clean tree), never a stack overflow,
//! hang or panic. They run in ordinary test threads (2 MB stack), not in a big-stack thread,
//! because the parser must not need one.

use policyc_syntax::lexer::LEX_DIAGNOSTIC_LIMIT;
use policyc_syntax::parser::SYNTAX_DIAGNOSTIC_LIMIT;
use policyc_syntax::{format::format_source, parser::parse, Code, FileId};

/// A deterministic pseudo-random byte stream (64-bit LCG, high bits), so failures replay.
fn random_bytes(count: usize, mut state: u64) -> Vec<u8> {
    (0..count)
        .map(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 56) as u8
        })
        .collect()
}

#[test]
fn twenty_thousand_nested_parentheses() {
    let text = format!("condition C{}{}", "(".repeat(20_000), ")".repeat(20_000));
    let (file, diagnostics) = parse(FileId(0), &text);
    assert!(diagnostics.iter().any(|d| d.code == Code::SyntaxError));
    assert!(!file.items.is_empty());
    assert!(format_source(FileId(0), &text).is_err());
}

#[test]
fn twenty_thousand_nested_parentheses_in_a_skill_body() {
    let text = format!("skill S {{ pre A{} }}\ntype T", "(".repeat(20_000));
    let (file, diagnostics) = parse(FileId(0), &text);
    assert!(!diagnostics.is_empty());
    // Recovery resumes at the next item.
    assert!(file
        .items
        .iter()
        .any(|item| matches!(item, policyc_syntax::ast::Item::Type(t) if t.name.name == "T")));
}

#[test]
fn twenty_thousand_nested_braces() {
    let text = format!("task T {}{}", "{".repeat(20_000), "}".repeat(20_000));
    let (_, diagnostics) = parse(FileId(0), &text);
    assert!(diagnostics.iter().any(|d| d.code == Code::SyntaxError));
}

#[test]
fn a_ten_megabyte_single_line() {
    // Valid items on one line: the parse must be linear, not just survive.
    let unit = "entity a, b: T ";
    let text = unit.repeat(10 * 1024 * 1024 / unit.len());
    assert!(text.len() >= 10 * 1024 * 1024 - unit.len() && !text.contains('\n'));
    let (file, diagnostics) = parse(FileId(0), &text);
    assert!(diagnostics.is_empty());
    assert_eq!(file.items.len(), text.len() / unit.len());
}

#[test]
fn a_ten_megabyte_single_line_of_garbage() {
    let text = ") , : ".repeat(10 * 1024 * 1024 / 6);
    let (file, diagnostics) = parse(FileId(0), &text);
    // One broken "item" covering everything, one error.
    assert_eq!(diagnostics.len(), 1);
    assert_eq!(file.items.len(), 1);
}

#[test]
fn a_ten_megabyte_identifier() {
    let text = format!("type {}", "x".repeat(10 * 1024 * 1024));
    let (file, diagnostics) = parse(FileId(0), &text);
    assert!(diagnostics.is_empty());
    assert_eq!(file.items.len(), 1);
}

#[test]
fn a_file_that_is_only_an_opening_comment() {
    let (file, diagnostics) = parse(FileId(0), "/*");
    assert!(file.items.is_empty());
    assert_eq!(diagnostics.len(), 1);
    assert_eq!(diagnostics[0].code, Code::UnclosedComment);
    assert!(format_source(FileId(0), "/*").is_err());
}

#[test]
fn random_bytes_decoded_lossily() {
    for seed in 0..8 {
        let bytes = random_bytes(256 * 1024, seed);
        let text = String::from_utf8_lossy(&bytes);
        let (_, diagnostics) = parse(FileId(0), &text);
        assert!(!diagnostics.is_empty(), "seed {seed}");
        assert!(diagnostics.len() <= LEX_DIAGNOSTIC_LIMIT + SYNTAX_DIAGNOSTIC_LIMIT + 2);
        assert!(format_source(FileId(0), &text).is_err());
    }
}

#[test]
fn random_printable_ascii_soup() {
    // Mostly letters and punctuation of the language, so the parser gets deep into items.
    let alphabet = b"abc _(){},: \n/*ueks";
    for seed in 0..8 {
        let text: String = random_bytes(64 * 1024, seed)
            .iter()
            .map(|b| alphabet[*b as usize % alphabet.len()] as char)
            .collect();
        let _ = parse(FileId(0), &text);
        let _ = format_source(FileId(0), &text);
    }
}

#[test]
fn endless_errors_are_counted_not_all_listed() {
    // Two million broken items: every one is an error, but the list stays readable and small.
    let text = "type ".repeat(2_000_000);
    let (file, diagnostics) = parse(FileId(0), &text);
    assert_eq!(file.items.len(), 2_000_000);
    assert_eq!(diagnostics.len(), SYNTAX_DIAGNOSTIC_LIMIT + 1);
    let last = &diagnostics[SYNTAX_DIAGNOSTIC_LIMIT];
    assert_eq!(last.message, format!("{} more syntax errors not shown", 2_000_000 - SYNTAX_DIAGNOSTIC_LIMIT));
    assert_eq!(last.primary.span.start as usize, SYNTAX_DIAGNOSTIC_LIMIT * 5 + 5);

    let text = "€ ".repeat(5000);
    let (_, diagnostics) = parse(FileId(0), &text);
    assert_eq!(diagnostics.len(), LEX_DIAGNOSTIC_LIMIT + 1);
    assert_eq!(
        diagnostics[LEX_DIAGNOSTIC_LIMIT].message,
        "4000 more invalid characters or unclosed comments not shown"
    );
}
