//! Lexer tests: token kinds, keywords versus names, trivia, and error tokens.

use policyc_syntax::lexer::{lex, Token};
use policyc_syntax::{Code, FileId, Span};

fn kinds(text: &str) -> Vec<Token> {
    lex(FileId(0), text).tokens.iter().map(|t| t.token).collect()
}

#[test]
fn keywords_names_and_punctuation() {
    use Token::*;
    assert_eq!(
        kinds("use type entity condition exclusive skill pre post del cost task goal always for"),
        [Use, Type, Entity, Condition, Exclusive, Skill, Pre, Post, Del, Cost, Task, Goal, Always, For]
    );
    assert_eq!(kinds("( ) { } , :"), [LParen, RParen, LBrace, RBrace, Comma, Colon]);
    // A keyword prefix or suffix makes a name.
    assert_eq!(kinds("types pre_ xuse Post"), [Ident, Ident, Ident, Ident]);
}

#[test]
fn wildcard_versus_underscore_names() {
    use Token::*;
    assert_eq!(kinds("_ _x __ x_ _1"), [Wildcard, Ident, Ident, Ident, Ident]);
}

#[test]
fn unicode_names() {
    let lexed = lex(FileId(0), "größe café π ñ1");
    assert!(lexed.diagnostics.is_empty());
    assert_eq!(lexed.tokens.len(), 4);
    assert_eq!(lexed.tokens[0].span, Span::new(FileId(0), 0, 7));
}

#[test]
fn numbers() {
    use Token::*;
    let lexed = lex(FileId(0), "1 2.5 10.25");
    assert_eq!(lexed.tokens.iter().map(|t| t.token).collect::<Vec<_>>(), [Number, Number, Number]);
    assert_eq!(lexed.tokens[2].span, Span::new(FileId(0), 6, 11));
    // `1.` is a number and a bad character, never a panic.
    let lexed = lex(FileId(0), "1.");
    assert_eq!(kinds("1."), [Number]);
    assert_eq!(lexed.diagnostics.len(), 1);
}

#[test]
fn comments_are_trivia_not_tokens() {
    let lexed = lex(FileId(0), "type // line\nA /* block\n */ B");
    assert_eq!(lexed.tokens.len(), 3);
    let comments: Vec<(Token, Span)> = lexed.comments().map(|c| (c.token, c.span)).collect();
    assert_eq!(
        comments,
        [
            (Token::LineComment, Span::new(FileId(0), 5, 12)),
            (Token::BlockComment, Span::new(FileId(0), 15, 27))
        ]
    );
    // A line comment stops before the newline; `*/` inside a line comment is just text.
    assert_eq!(kinds("// a */ b\nc"), [Token::Ident]);
}

#[test]
fn a_run_of_bad_characters_is_one_error() {
    let lexed = lex(FileId(0), "a €€€ b $ c");
    assert_eq!(lexed.tokens.len(), 3);
    let errors: Vec<(Code, Span, &str)> =
        lexed.diagnostics.iter().map(|d| (d.code, d.primary.span, d.message.as_str())).collect();
    assert_eq!(
        errors,
        [
            (Code::InvalidCharacter, Span::new(FileId(0), 2, 11), "invalid characters `€€€`"),
            (Code::InvalidCharacter, Span::new(FileId(0), 14, 15), "invalid character `$`"),
        ]
    );
    assert_eq!(lexed.trivia.iter().filter(|t| t.token == Token::Error).count(), 2);
}

#[test]
fn control_characters_are_shown_escaped() {
    let lexed = lex(FileId(0), "\u{7}");
    assert_eq!(lexed.diagnostics[0].message, "invalid character `\\u{7}`");
}

#[test]
fn unclosed_block_comment_runs_to_the_end() {
    let lexed = lex(FileId(0), "type A /* never closed\ntype B");
    assert_eq!(lexed.tokens.len(), 2);
    assert_eq!(lexed.diagnostics.len(), 1);
    assert_eq!(lexed.diagnostics[0].code, Code::UnclosedComment);
    assert_eq!(lexed.trivia[0].token, Token::Error);
    assert_eq!(lexed.trivia[0].span, Span::new(FileId(0), 7, 29));
}

#[test]
fn tokens_and_trivia_cover_all_non_whitespace() {
    let text = "skill € X(a: B) { // c\n pre /* d */ P(_) }";
    let lexed = lex(FileId(0), text);
    let mut covered = vec![false; text.len()];
    for token in lexed.tokens.iter().chain(&lexed.trivia) {
        for byte in &mut covered[token.span.range()] {
            assert!(!*byte, "tokens overlap at {token:?}");
            *byte = true;
        }
    }
    for (index, byte) in text.bytes().enumerate() {
        assert!(covered[index] || byte.is_ascii_whitespace(), "byte {index} is in no token");
    }
    assert!(!covered[text.find('\n').unwrap_or(0)], "the newline ends the line comment");
}

#[test]
fn a_byte_order_mark_at_the_start_is_ignored() {
    let lexed = lex(FileId(0), "\u{FEFF}type A");
    assert!(lexed.diagnostics.is_empty());
    assert_eq!(lexed.tokens[0].span, Span::new(FileId(0), 3, 7));
    // Anywhere else it is a bad character.
    assert_eq!(lex(FileId(0), "type \u{FEFF}A").diagnostics.len(), 1);
}
