//! The canonical formatter (`policyc fmt`): one layout for every file, comments kept.
//!
//! The formatter re-prints the file's tokens in their original order and only decides the
//! whitespace between them, so it cannot change what a file means. The layout, the one of
//! `stdlib/moma.pol`:
//! - one item per line at column 0; between items at most one blank line, kept where the
//!   author put one;
//! - a skill or task body is one clause (goal) per line, indented by 4 spaces, with the
//!   atoms of the clauses aligned (`pre  `, `post `, `del  `, `cost `; `retry`, `backoff` and
//!   `timeout` take one space); an empty body is `{}`;
//! - single spaces between tokens, none before `,` `:` `(` `)` nor after `(`.
//!
//! Comments stay where they were relative to the code: a comment on its own line stays on
//! its own line (indented like the code that follows it), a comment after code on the same
//! line stays after that code, at its original column when the code now ends before it. A
//! `//` comment in the middle of a clause ends the line there; the clause continues on the
//! next line, indented by 4 more.

use crate::diagnostic::Diagnostic;
use crate::lexer::{lex, SpannedToken, Token};
use crate::parser::parse_lexed;
use crate::span::FileId;

/// Indentation of one level: clauses in a body, continuation lines of a broken clause.
const INDENT: usize = 4;

/// Format a whole file. Files with errors are refused: the errors are returned instead, so
/// broken input is never rewritten.
pub fn format_source(file: FileId, text: &str) -> Result<String, Vec<Diagnostic>> {
    let lexed = lex(file, text);
    let (_, diagnostics) = parse_lexed(file, text, &lexed);
    let errors: Vec<Diagnostic> = diagnostics.into_iter().filter(Diagnostic::is_error).collect();
    if !errors.is_empty() {
        return Err(errors);
    }
    let mut printer = Printer::new(text, &lexed.trivia);
    printer.print(&lexed.tokens);
    Ok(printer.finish())
}

/// Where a token sits in the layout.
enum Place {
    /// Starts a line of its own (an item, a clause, a goal, a closing `}`) at this indentation;
    /// comments just before it are indented by `comment_indent`.
    LineStart { indent: usize, comment_indent: usize, blank_line_allowed: bool },
    /// Continues the current line (or a continuation line if a comment broke it).
    Inline,
}

struct Printer<'a> {
    text: &'a str,
    /// Comments (the formatter only runs on files without error tokens), in order.
    comments: &'a [SpannedToken],
    next_comment: usize,
    /// Output lines; a line holding a multi-line block comment contains `\n`s.
    lines: Vec<String>,
    /// Whether the last line takes more tokens of the current item or clause; false after a
    /// line comment or at the start of a line-starting token.
    line_open: bool,
    /// Indentation of the current item's or clause's first line.
    unit_indent: usize,
    /// Source offset where the last printed token or comment ends.
    source_end: usize,
    /// Inside `{ }` of a skill or task.
    in_body: bool,
    /// Right after a body's `{`: no blank line may follow.
    body_just_opened: bool,
}

impl<'a> Printer<'a> {
    fn new(text: &'a str, trivia: &'a [SpannedToken]) -> Printer<'a> {
        Printer {
            text,
            comments: trivia,
            next_comment: 0,
            lines: Vec::new(),
            line_open: false,
            unit_indent: 0,
            source_end: 0,
            in_body: false,
            body_just_opened: false,
        }
    }

    fn print(&mut self, tokens: &[SpannedToken]) {
        let mut previous: Option<Token> = None;
        for (index, spanned) in tokens.iter().enumerate() {
            let token = spanned.token;
            let start = spanned.span.start as usize;
            let place = self.place_of(token);
            match place {
                Place::LineStart { indent, comment_indent, blank_line_allowed } => {
                    self.flush_comments_before(start, comment_indent, true);
                    let blank = blank_line_allowed && !self.body_just_opened && self.blank_line_before(start);
                    self.push_line(indent, blank);
                    self.unit_indent = indent;
                }
                Place::Inline => {
                    self.flush_comments_before(start, self.unit_indent + INDENT, false);
                    if !self.line_open {
                        self.push_line(self.unit_indent + INDENT, false);
                    } else {
                        let spaces = spaces_between(previous, token);
                        self.push_spaces(spaces);
                    }
                }
            }
            self.push_source(spanned.span.range());
            self.line_open = true;
            match token {
                Token::LBrace => {
                    let next = tokens.get(index + 1);
                    let empty_body = next.is_some_and(|next| {
                        next.token == Token::RBrace && !self.comment_before(next.span.start as usize)
                    });
                    if empty_body {
                        // `skill X {}`: the `}` is printed right after, inline.
                        self.in_body = false;
                    } else {
                        self.in_body = true;
                        self.body_just_opened = true;
                    }
                }
                Token::RBrace => self.in_body = false,
                _ => {}
            }
            previous = Some(token);
        }
        self.flush_comments_before(self.text.len() + 1, 0, true);
    }

    fn place_of(&self, token: Token) -> Place {
        match token {
            _ if token.starts_item() && !self.in_body => {
                Place::LineStart { indent: 0, comment_indent: 0, blank_line_allowed: true }
            }
            _ if self.in_body
                && (token.starts_skill_clause() || matches!(token, Token::Goal | Token::Always)) =>
            {
                Place::LineStart { indent: INDENT, comment_indent: INDENT, blank_line_allowed: true }
            }
            Token::RBrace if self.in_body => {
                Place::LineStart { indent: 0, comment_indent: INDENT, blank_line_allowed: false }
            }
            _ => Place::Inline,
        }
    }

    /// Prints the comments that start before `offset`. A comment on the same source line as
    /// the code before it trails that code; any other comment gets a line of its own.
    fn flush_comments_before(&mut self, offset: usize, own_line_indent: usize, blank_line_allowed: bool) {
        while let Some(comment) = self.comments.get(self.next_comment) {
            let range = comment.span.range();
            if range.start >= offset {
                break;
            }
            self.next_comment += 1;
            let between = self.text.get(self.source_end..range.start).unwrap_or("");
            let trailing = !self.lines.is_empty() && !between.contains('\n');
            if trailing {
                let ends_source_line = self.text.get(range.end..).is_none_or(|rest| {
                    rest.trim_start_matches([' ', '\t', '\r']).starts_with('\n') || rest.trim().is_empty()
                });
                let gap = if ends_source_line { self.trailing_gap(range.start) } else { 1 };
                self.push_spaces(gap);
                self.push_comment(comment);
            } else {
                let blank =
                    blank_line_allowed && !self.body_just_opened && self.blank_line_before(range.start);
                self.push_line(own_line_indent, blank);
                self.push_comment(comment);
                // A block comment on its own line is followed by a new line too.
                self.line_open = false;
            }
            if comment.token == Token::LineComment {
                self.line_open = false;
            }
        }
    }

    /// Spaces before a trailing comment: it keeps its source column when the code now ends
    /// before that column (so aligned comments stay aligned), else one space.
    fn trailing_gap(&self, comment_start: usize) -> usize {
        let before = self.text.get(..comment_start).unwrap_or("");
        let line_start = before.rfind('\n').map_or(0, |newline| newline + 1);
        let column = before[line_start..].chars().count();
        let current = self.lines.last().map_or("", |line| line.rsplit('\n').next().unwrap_or(line));
        let width = current.chars().count();
        if column > width {
            column - width
        } else {
            1
        }
    }

    /// Whether the source has an empty line right before `offset` (only whitespace back to it).
    fn blank_line_before(&self, offset: usize) -> bool {
        let before = self.text.get(..offset).unwrap_or("");
        let whitespace = before.len() - before.trim_end().len();
        before[before.len() - whitespace..].matches('\n').count() >= 2
    }

    /// Whether a comment starts before `offset` and has not been printed yet.
    fn comment_before(&self, offset: usize) -> bool {
        self.comments.get(self.next_comment).is_some_and(|comment| (comment.span.start as usize) < offset)
    }

    fn push_line(&mut self, indent: usize, blank_line_first: bool) {
        if blank_line_first && self.lines.last().is_some_and(|line| !line.is_empty()) {
            self.lines.push(String::new());
        }
        self.lines.push(" ".repeat(indent));
        self.line_open = false;
        self.body_just_opened = false;
    }

    fn push_spaces(&mut self, count: usize) {
        if let Some(line) = self.lines.last_mut() {
            line.extend(std::iter::repeat_n(' ', count));
        }
    }

    fn push_source(&mut self, range: std::ops::Range<usize>) {
        let written = self.text.get(range.clone()).unwrap_or("");
        if let Some(line) = self.lines.last_mut() {
            line.push_str(written);
        }
        self.source_end = range.end;
    }

    /// A line comment loses its trailing whitespace (and the `\r` of a CRLF line end).
    fn push_comment(&mut self, comment: &SpannedToken) {
        let range = comment.span.range();
        let mut written = self.text.get(range.clone()).unwrap_or("");
        if comment.token == Token::LineComment {
            written = written.trim_end();
        }
        if let Some(line) = self.lines.last_mut() {
            line.push_str(written);
        }
        self.source_end = range.end;
    }

    fn finish(self) -> String {
        let mut out = String::with_capacity(self.text.len() + 16);
        for line in &self.lines {
            out.push_str(line);
            out.push('\n');
        }
        out
    }
}

/// Spaces between two tokens on one line. Clause keywords are padded so their atoms line up.
fn spaces_between(previous: Option<Token>, token: Token) -> usize {
    match (previous, token) {
        (_, Token::Comma | Token::Colon | Token::LParen | Token::RParen) => 0,
        (Some(Token::LParen), _) | (Some(Token::LBrace), Token::RBrace) | (Some(Token::Minus), _) => 0,
        (Some(Token::Pre | Token::Del), _) => 2,
        _ => 1,
    }
}
