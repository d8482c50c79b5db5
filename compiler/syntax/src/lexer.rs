//! Tokens of the language (logos). A bad character becomes an error token; lexing never aborts.
//!
//! Comments are kept as trivia tokens because the formatter must put them back; the parser
//! does not see them, nor the error tokens, which already carry their own diagnostic (see
//! [`Lexed::trivia`]).

use crate::diagnostic::{Code, Diagnostic};
use crate::span::{FileId, Span};
use logos::Logos;

/// What went wrong in one error token.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LexError {
    /// A character that starts no token.
    #[default]
    InvalidCharacter,
    /// `/*` with no `*/` before the end of the file.
    UnclosedComment,
}

/// The kinds of tokens. Tokens carry no text: the span points into the source.
#[derive(Logos, Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[logos(error = LexError)]
#[logos(skip r"[ \t\r\n\f\v]+")]
pub enum Token {
    #[token("use")]
    Use,
    #[token("type")]
    Type,
    #[token("entity")]
    Entity,
    #[token("condition")]
    Condition,
    #[token("exclusive")]
    Exclusive,
    #[token("skill")]
    Skill,
    #[token("pre")]
    Pre,
    #[token("post")]
    Post,
    #[token("del")]
    Del,
    #[token("cost")]
    Cost,
    #[token("retry")]
    Retry,
    #[token("backoff")]
    Backoff,
    #[token("timeout")]
    Timeout,
    #[token("task")]
    Task,
    #[token("goal")]
    Goal,
    #[token("always")]
    Always,
    #[token("for")]
    For,

    /// A name: Unicode letters, digits after the first character, and `_` (`_x` is a name).
    #[regex(r"[\p{XID_Start}_][\p{XID_Continue}]*")]
    Ident,
    /// A lone `_`, the wildcard of `del` atoms.
    #[token("_", priority = 3)]
    Wildcard,
    #[regex(r"[0-9]+(\.[0-9]+)?")]
    Number,
    /// A number with letters right after it: `500ms`, `2s` (and mistakes such as `2h`, which
    /// the resolver reports with the units it knows).
    #[regex(r"[0-9]+(\.[0-9]+)?[A-Za-z_]+")]
    Quantity,
    /// `-`: only meaningful as a (refused) sign of a `retry`, `backoff` or `timeout` value.
    #[token("-")]
    Minus,

    #[token("(")]
    LParen,
    #[token(")")]
    RParen,
    #[token("{")]
    LBrace,
    #[token("}")]
    RBrace,
    #[token(",")]
    Comma,
    #[token(":")]
    Colon,

    /// `// ...` up to (not including) the end of the line.
    #[regex(r"//[^\n]*", allow_greedy = true)]
    LineComment,
    /// `/* ... */`, not nested (the first `*/` closes it).
    #[token("/*", block_comment_rest)]
    BlockComment,

    /// Input that is no token; [`Lexed::diagnostics`] says why.
    Error,
}

/// Consumes a block comment after its `/*`; an unclosed one runs to the end of the file,
/// so the text after it is not misread as code.
fn block_comment_rest(lex: &mut logos::Lexer<Token>) -> Result<(), LexError> {
    let rest = lex.remainder();
    match rest.find("*/") {
        Some(end) => {
            lex.bump(end + 2);
            Ok(())
        }
        None => {
            lex.bump(rest.len());
            Err(LexError::UnclosedComment)
        }
    }
}

impl Token {
    /// Comments: kept for the formatter, skipped by the parser.
    pub fn is_trivia(self) -> bool {
        matches!(self, Token::LineComment | Token::BlockComment)
    }

    /// Keywords that start an item; the parser resumes at them after an error.
    pub fn starts_item(self) -> bool {
        matches!(
            self,
            Token::Use | Token::Type | Token::Entity | Token::Condition | Token::Skill | Token::Task
        )
    }

    /// Keywords that start a clause of a skill body (`pre`, …, `timeout`): the parser resumes
    /// at them inside a body and the formatter starts a line with them.
    pub fn starts_skill_clause(self) -> bool {
        matches!(
            self,
            Token::Pre
                | Token::Post
                | Token::Del
                | Token::Cost
                | Token::Retry
                | Token::Backoff
                | Token::Timeout
        )
    }

    /// How the token is named in a diagnostic ("expected `:`, found identifier").
    pub fn describe(self) -> &'static str {
        match self {
            Token::Use => "`use`",
            Token::Type => "`type`",
            Token::Entity => "`entity`",
            Token::Condition => "`condition`",
            Token::Exclusive => "`exclusive`",
            Token::Skill => "`skill`",
            Token::Pre => "`pre`",
            Token::Post => "`post`",
            Token::Del => "`del`",
            Token::Cost => "`cost`",
            Token::Retry => "`retry`",
            Token::Backoff => "`backoff`",
            Token::Timeout => "`timeout`",
            Token::Task => "`task`",
            Token::Goal => "`goal`",
            Token::Always => "`always`",
            Token::For => "`for`",
            Token::Ident => "a name",
            Token::Wildcard => "`_`",
            Token::Number => "a number",
            Token::Quantity => "a duration",
            Token::Minus => "`-`",
            Token::LParen => "`(`",
            Token::RParen => "`)`",
            Token::LBrace => "`{`",
            Token::RBrace => "`}`",
            Token::Comma => "`,`",
            Token::Colon => "`:`",
            Token::LineComment | Token::BlockComment => "a comment",
            Token::Error => "an invalid character",
        }
    }
}

/// A token and the bytes it covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SpannedToken {
    pub token: Token,
    pub span: Span,
}

/// The result of lexing one file. Tokens, trivia and the whitespace between them cover the
/// whole text.
#[derive(Clone, Debug, Default)]
pub struct Lexed {
    /// The tokens the parser reads, in order: no comments, no error tokens.
    pub tokens: Vec<SpannedToken>,
    /// Comments and error tokens, in order. Kept apart so the parser reads `tokens` as they
    /// are, without a filtering copy.
    pub trivia: Vec<SpannedToken>,
    /// Invalid characters and unclosed comments.
    pub diagnostics: Vec<Diagnostic>,
}

impl Lexed {
    /// The comments, in order.
    pub fn comments(&self) -> impl Iterator<Item = &SpannedToken> + '_ {
        self.trivia.iter().filter(|t| t.token.is_trivia())
    }
}

/// Lex a whole file. Never fails: a run of bad characters becomes one error token with one
/// diagnostic, and lexing goes on after it.
pub fn lex(file: FileId, text: &str) -> Lexed {
    let mut stream = TokenStream::new(file, text, true);
    // Real files have one token per 5 to 9 bytes; reserving for one per 4 avoids regrowing
    // (and copying) the vector on big inputs, and pages reserved but never written cost nothing.
    let mut tokens = Vec::with_capacity(text.len() / 4 + 16);
    tokens.extend(stream.by_ref());
    let (trivia, diagnostics) = stream.finish();
    Lexed { tokens, trivia, diagnostics }
}

/// The significant tokens of a file, one at a time, for a parser that never needs them all
/// at once (the parser reads one item at a time, so its tokens stay in cache on big files).
/// Invalid characters and unclosed comments are reported as [`lex`] reports them; comments
/// are kept as trivia only if asked for.
pub struct TokenStream<'t> {
    lexer: logos::Lexer<'t, Token>,
    file: FileId,
    text: &'t str,
    /// `Some` when comments and error tokens are kept.
    trivia: Option<Vec<SpannedToken>>,
    diagnostics: Vec<Diagnostic>,
    /// Byte range of the run of invalid characters not yet reported.
    bad_run: Option<(usize, usize)>,
    /// Error tokens so far, and the first one past the diagnostic limit.
    errors: usize,
    first_unreported: Option<Span>,
}

impl<'t> TokenStream<'t> {
    pub fn new(file: FileId, text: &'t str, keep_trivia: bool) -> Self {
        let mut lexer = Token::lexer(text);
        // Some Windows editors start UTF-8 files with a byte order mark; it is not text.
        if text.starts_with('\u{FEFF}') {
            lexer.bump('\u{FEFF}'.len_utf8());
        }
        TokenStream {
            lexer,
            file,
            text,
            trivia: keep_trivia.then(Vec::new),
            diagnostics: Vec::new(),
            bad_run: None,
            errors: 0,
            first_unreported: None,
        }
    }

    /// The trivia (empty unless kept) and the lexical diagnostics, once the stream is done.
    pub fn finish(mut self) -> (Vec<SpannedToken>, Vec<Diagnostic>) {
        self.flush_bad_run();
        if let Some(first_unreported) = self.first_unreported {
            let reported = self.diagnostics.len();
            self.diagnostics.push(
                Diagnostic::new(
                    Code::InvalidCharacter,
                    format!(
                        "{} more invalid characters or unclosed comments not shown",
                        self.errors - reported
                    ),
                    first_unreported,
                )
                .with_help("is this a text file in the policy language?"),
            );
        }
        (self.trivia.unwrap_or_default(), self.diagnostics)
    }

    /// Records an error token; `false` when it is past the diagnostic limit (not reported).
    fn error_token(&mut self, span: Span) -> bool {
        self.errors += 1;
        if let Some(trivia) = &mut self.trivia {
            trivia.push(SpannedToken { token: Token::Error, span });
        }
        if self.diagnostics.len() >= LEX_DIAGNOSTIC_LIMIT {
            self.first_unreported.get_or_insert(span);
            return false;
        }
        true
    }

    fn flush_bad_run(&mut self) {
        let Some((start, end)) = self.bad_run.take() else { return };
        let span = Span::new(self.file, start, end);
        if self.error_token(span) {
            self.diagnostics.push(
                Diagnostic::new(
                    Code::InvalidCharacter,
                    invalid_message(self.text.get(start..end).unwrap_or("")),
                    span,
                )
                .with_primary_message("not part of the language")
                .with_help("names are letters, digits and `_`; the only punctuation is `( ) { } , :`"),
            );
        }
    }
}

impl Iterator for TokenStream<'_> {
    type Item = SpannedToken;

    fn next(&mut self) -> Option<SpannedToken> {
        while let Some(result) = self.lexer.next() {
            let range = self.lexer.span();
            if result == Err(LexError::InvalidCharacter) {
                // Adjacent bad characters are one problem, not one per character.
                match self.bad_run {
                    Some((start, end)) if end == range.start => self.bad_run = Some((start, range.end)),
                    _ => {
                        self.flush_bad_run();
                        self.bad_run = Some((range.start, range.end));
                    }
                }
                continue;
            }
            self.flush_bad_run();
            let span = Span::new(self.file, range.start, range.end);
            match result {
                Ok(token) if token.is_trivia() => {
                    if let Some(trivia) = &mut self.trivia {
                        trivia.push(SpannedToken { token, span });
                    }
                }
                Ok(token) => return Some(SpannedToken { token, span }),
                Err(_) => {
                    if self.error_token(span) {
                        let opening = Span::new(self.file, range.start, range.start + 2);
                        self.diagnostics.push(
                            Diagnostic::new(Code::UnclosedComment, "unclosed block comment", opening)
                                .with_primary_message("this `/*` has no matching `*/`")
                                .with_help("close the comment with `*/`"),
                        );
                    }
                }
            }
        }
        None
    }
}

/// At most this many lexical diagnostics per file, then one that counts the rest: random
/// bytes would otherwise give a diagnostic per few bytes and use far more memory than the text.
pub const LEX_DIAGNOSTIC_LIMIT: usize = 1000;

/// "invalid character `€`", quoting at most a few characters of a long run.
fn invalid_message(bad: &str) -> String {
    let mut chars = bad.chars();
    // Control characters are shown escaped (`\u{7}`) so the message stays printable.
    let mut shown = String::new();
    for c in chars.by_ref().take(8) {
        if c.is_control() {
            shown.extend(c.escape_default());
        } else {
            shown.push(c);
        }
    }
    let more = if chars.next().is_some() { "…" } else { "" };
    if bad.chars().nth(1).is_none() {
        format!("invalid character `{shown}`")
    } else {
        format!("invalid characters `{shown}{more}`")
    }
}
