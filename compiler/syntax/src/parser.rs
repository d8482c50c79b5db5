//! Parser (chumsky 0.12) with error recovery: `parse` always returns a tree and every syntax error.
//!
//! The grammar (SPEC §1) has no nesting deeper than an atom's argument list, so the parser
//! never recurses and deeply nested input cannot overflow the stack. Recovery works at three
//! levels, each resuming at a token that cannot be misread:
//! - a broken item becomes [`ast::Item::Error`] and parsing resumes at the next item keyword;
//! - a broken clause of a skill (or goal of a task) is dropped and parsing resumes at the next
//!   `pre`/`post`/`del`/`cost` (or `goal`/`always`), so the other clauses are kept;
//! - a missing `}` right before the next item (or the end of the file) is reported and assumed.

use crate::ast::{
    self, Atom, Clause, ClauseKind, ConditionDecl, DecoratorKind, EntityDecl, ForClause, Goal, GoalKind,
    Ident, Item, Param, Quantity, SkillDecl, TaskDecl, Term, TypeDecl, UseDecl,
};
use crate::diagnostic::{sort_diagnostics, Code, Diagnostic};
#[cfg(test)]
use crate::lexer::lex;
use crate::lexer::{Lexed, SpannedToken, Token, TokenStream};
use crate::span::{FileId, Span};
use chumsky::error::LabelError;
use chumsky::input::{Input as _, ValueInput};
use chumsky::prelude::*;
use chumsky::util::MaybeRef;
use chumsky::DefaultExpected;

// chumsky builds spans through its own trait; ours carry the file as the span's context.
impl chumsky::span::Span for Span {
    type Context = FileId;
    type Offset = usize;

    fn new(context: FileId, range: std::ops::Range<usize>) -> Span {
        Span::new(context, range.start, range.end)
    }

    fn context(&self) -> FileId {
        self.file
    }

    fn start(&self) -> usize {
        self.start as usize
    }

    fn end(&self) -> usize {
        self.end as usize
    }
}

/// The parser's error: what was found and the set of tokens that would have been accepted.
///
/// chumsky builds an error for every alternative that fails, also in valid input (each
/// `choice` and each end of a repetition), so this type is `Copy` and allocation-free: the
/// expected set is a bit set over [`Token`]. (chumsky's `Rich` allocates per failure, which
/// made parsing several times slower.) It becomes a [`Diagnostic`] only when reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct SyntaxError {
    span: Span,
    found: Option<Token>,
    expected: ExpectedSet,
    /// Set when the problem is not a missing token (a number too large).
    custom: Option<CustomError>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CustomError {
    CostTooLarge,
}

/// Bit `i` is the token whose discriminant is `i`; [`ExpectedSet::END`] is the end of the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
struct ExpectedSet(u64);

impl ExpectedSet {
    const END: u64 = 1 << 63;

    fn insert(&mut self, expected: DefaultExpected<'_, Token>) {
        match expected {
            DefaultExpected::Token(token) => self.0 |= 1 << (*token as u8),
            DefaultExpected::EndOfInput => self.0 |= Self::END,
            // "anything" / "something else" add nothing a reader can act on.
            _ => {}
        }
    }

    fn contains(self, token: Token) -> bool {
        self.0 & (1 << (token as u8)) != 0
    }

    fn contains_end(self) -> bool {
        self.0 & Self::END != 0
    }
}

impl<'t, I> LabelError<'t, I, DefaultExpected<'t, Token>> for SyntaxError
where
    I: chumsky::input::Input<'t, Token = Token, Span = Span>,
{
    #[inline]
    fn expected_found<E: IntoIterator<Item = DefaultExpected<'t, Token>>>(
        expected: E,
        found: Option<MaybeRef<'t, Token>>,
        span: Span,
    ) -> Self {
        let mut set = ExpectedSet::default();
        expected.into_iter().for_each(|e| set.insert(e));
        SyntaxError { span, found: found.map(|token| *token), expected: set, custom: None }
    }

    #[inline]
    fn merge_expected_found<E: IntoIterator<Item = DefaultExpected<'t, Token>>>(
        mut self,
        expected: E,
        found: Option<MaybeRef<'t, Token>>,
        _span: Span,
    ) -> Self {
        expected.into_iter().for_each(|e| self.expected.insert(e));
        self.found = self.found.or(found.map(|token| *token));
        self
    }

    #[inline]
    fn replace_expected_found<E: IntoIterator<Item = DefaultExpected<'t, Token>>>(
        self,
        expected: E,
        found: Option<MaybeRef<'t, Token>>,
        span: Span,
    ) -> Self {
        <Self as LabelError<'t, I, DefaultExpected<'t, Token>>>::expected_found(expected, found, span)
    }
}

impl<'t, I> chumsky::error::Error<'t, I> for SyntaxError
where
    I: chumsky::input::Input<'t, Token = Token, Span = Span>,
{
    #[inline]
    fn merge(mut self, other: Self) -> Self {
        self.expected.0 |= other.expected.0;
        self.found = self.found.or(other.found);
        self.custom = self.custom.or(other.custom);
        self
    }
}

type Extra<'t> = extra::Err<SyntaxError>;

/// At most this many syntax errors are turned into diagnostics, then one counts the rest;
/// far past the number a person reads, it keeps garbage input from using unbounded memory.
pub const SYNTAX_DIAGNOSTIC_LIMIT: usize = 1000;

/// Parse one file. Never fails: broken items become `Item::Error` with a diagnostic each.
///
/// The diagnostics include the lexer's (invalid characters, unclosed comments); the tokens
/// those diagnostics cover are left out of the parse, so they are not reported twice.
///
/// Tokens are lexed one item at a time into a small buffer that is reused (see
/// [`Segments`]), so a big file never has all its tokens in memory at once.
pub fn parse(file: FileId, text: &str) -> (ast::File, Vec<Diagnostic>) {
    let mut stream = TokenStream::new(file, text, false);
    let parser = Segments::parse_all(file, text, &mut stream);
    let (_, lex_diagnostics) = stream.finish();
    parser.finish(lex_diagnostics)
}

/// [`parse`] for a caller that has lexed the text already (the formatter needs the tokens
/// and comments too). The diagnostics include `lexed.diagnostics`, sorted by position.
pub fn parse_lexed(file: FileId, text: &str, lexed: &Lexed) -> (ast::File, Vec<Diagnostic>) {
    let parser = Segments::parse_all(file, text, &mut lexed.tokens.iter().copied());
    parser.finish(lexed.diagnostics.clone())
}

/// The parse of a file, one segment at a time: a segment is an item keyword and every token
/// up to the next one (the first segment may start with stray tokens instead).
///
/// Parsing segment by segment gives exactly the tree and the errors of one parse of the
/// whole file (a test checks this against [`parse_whole`]): no item can contain an item
/// keyword, and every recovery resumes at one. The next segment's keyword stands in for the
/// end of the input, so an error there still says "found `skill`".
struct Segments<'t> {
    file: FileId,
    text: &'t str,
    items: Vec<Item>,
    diagnostics: Vec<Diagnostic>,
    /// Syntax errors so far, reported or not, and the first one past the limit.
    errors: usize,
    first_unreported: Option<Span>,
}

impl<'t> Segments<'t> {
    fn new(file: FileId, text: &'t str) -> Self {
        // Items take 20 to 150 bytes of text; room for one per 32 bytes is rarely outgrown, so
        // the vector of a large file is not copied while it grows (untouched room costs nothing).
        let items = Vec::with_capacity(text.len() / 32);
        Segments { file, text, items, diagnostics: Vec::new(), errors: 0, first_unreported: None }
    }

    /// Cut `tokens` into segments, reusing one buffer, and parse each.
    fn parse_all(file: FileId, text: &'t str, tokens: &mut impl Iterator<Item = SpannedToken>) -> Self {
        let mut parser = Segments::new(file, text);
        let mut segment = Vec::with_capacity(64);
        let mut next = tokens.next();
        while let Some(first) = next {
            segment.clear();
            segment.push(first);
            next = None;
            for token in tokens.by_ref() {
                if token.token.starts_item() {
                    next = Some(token);
                    break;
                }
                segment.push(token);
            }
            parser.parse_segment(&segment, next);
        }
        parser
    }

    fn parse_segment(&mut self, segment: &[SpannedToken], next: Option<SpannedToken>) {
        let end_span =
            next.map_or(Span::new(self.file, self.text.len(), self.text.len()), |token| token.span);
        let input = segment.map(end_span, |spanned: &SpannedToken| (&spanned.token, &spanned.span));
        let (items, errors) = item_parser(self.text)
            .repeated()
            .collect::<Vec<Item>>()
            .then_ignore(end())
            .parse(input)
            .into_output_errors();
        self.items.extend(items.unwrap_or_default());
        // chumsky reports the end of the input as an empty span at its end.
        let at_end = Span::new(self.file, end_span.end as usize, end_span.end as usize);
        for mut error in errors {
            if let Some(next) = next.filter(|_| error.found.is_none() && error.span == at_end) {
                error.found = Some(next.token);
                error.span = next.span;
            }
            self.errors += 1;
            if self.diagnostics.len() < SYNTAX_DIAGNOSTIC_LIMIT {
                self.diagnostics.push(syntax_diagnostic(&error, self.text, segment));
            } else {
                self.first_unreported.get_or_insert(error.span);
            }
        }
    }

    fn finish(mut self, lex_diagnostics: Vec<Diagnostic>) -> (ast::File, Vec<Diagnostic>) {
        if let Some(first_unreported) = self.first_unreported {
            self.diagnostics.push(
                Diagnostic::new(
                    Code::SyntaxError,
                    format!("{} more syntax errors not shown", self.errors - SYNTAX_DIAGNOSTIC_LIMIT),
                    first_unreported,
                )
                .with_help("is this a text file in the policy language?"),
            );
        }
        let mut diagnostics = lex_diagnostics;
        diagnostics.append(&mut self.diagnostics);
        sort_diagnostics(&mut diagnostics);
        (ast::File { items: self.items }, diagnostics)
    }
}

/// The whole file through one chumsky parse: the reference [`Segments`] is tested against.
#[cfg(test)]
fn parse_whole(file: FileId, text: &str) -> (ast::File, Vec<Diagnostic>) {
    let lexed = lex(file, text);
    let tokens = &lexed.tokens;
    let mut diagnostics = lexed.diagnostics.clone();
    let end_of_file = Span::new(file, text.len(), text.len());
    let input = tokens.map(end_of_file, |spanned: &SpannedToken| (&spanned.token, &spanned.span));
    let (items, errors) = item_parser(text)
        .repeated()
        .collect::<Vec<Item>>()
        .then_ignore(end())
        .parse(input)
        .into_output_errors();
    diagnostics.extend(
        errors.iter().take(SYNTAX_DIAGNOSTIC_LIMIT).map(|error| syntax_diagnostic(error, text, tokens)),
    );
    if let Some(first_unreported) = errors.get(SYNTAX_DIAGNOSTIC_LIMIT) {
        diagnostics.push(
            Diagnostic::new(
                Code::SyntaxError,
                format!("{} more syntax errors not shown", errors.len() - SYNTAX_DIAGNOSTIC_LIMIT),
                first_unreported.span,
            )
            .with_help("is this a text file in the policy language?"),
        );
    }
    sort_diagnostics(&mut diagnostics);
    (ast::File { items: items.unwrap_or_default() }, diagnostics)
}

/// Any token that starts an item: where recovery resumes.
fn item_start<'t, I>() -> impl Parser<'t, I, (), Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    any().filter(|token: &Token| token.starts_item()).ignored()
}

fn item_parser<'t, I>(text: &'t str) -> impl Parser<'t, I, Item, Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    let ident = ident_parser(text);
    let params = params_parser(text);

    let use_decl = just(Token::Use)
        .ignore_then(ident.clone())
        .map_with(|module, e| Item::Use(UseDecl { module, span: e.span() }));

    let type_decl = just(Token::Type)
        .ignore_then(ident.clone())
        .then(optional_after(Token::Colon, just(Token::Colon).ignore_then(ident.clone())))
        .map_with(|(name, supertype), e| Item::Type(TypeDecl { name, supertype, span: e.span() }));

    let entity_decl = just(Token::Entity)
        .ignore_then(comma_list(ident.clone()))
        .then_ignore(just(Token::Colon))
        .then(ident.clone())
        .map_with(|(names, ty), e| Item::Entity(EntityDecl { names, ty, span: e.span() }));

    let condition_decl = just(Token::Condition)
        .ignore_then(ident.clone())
        .then(optional_after(Token::LParen, params.clone()))
        .then(just(Token::Exclusive).map_with(|_, e| e.span()).or_not())
        .map_with(|((name, params), exclusive), e| {
            Item::Condition(ConditionDecl {
                name,
                params: params.unwrap_or_default(),
                exclusive,
                span: e.span(),
            })
        });

    let skill_decl = just(Token::Skill)
        .ignore_then(ident.clone())
        .then(optional_after(Token::LParen, params))
        .then(braced_body(clause_parser(text), |token| token.starts_skill_clause()))
        .map_with(|((name, params), clauses), e| {
            Item::Skill(SkillDecl { name, params: params.unwrap_or_default(), clauses, span: e.span() })
        });

    let task_decl = just(Token::Task)
        .ignore_then(ident)
        .then(braced_body(goal_parser(text), |token| matches!(token, Token::Goal | Token::Always)))
        .map_with(|(name, goals), e| Item::Task(TaskDecl { name, goals, span: e.span() }));

    // The item that failed is skipped up to the next item keyword; its first token is
    // skipped unconditionally (it may itself be an item keyword) so recovery always advances.
    let skip_broken_item =
        any().then(any().and_is(item_start().not()).repeated()).map_with(|_, e| Item::Error(e.span()));

    // The first token says which item this is: dispatching on it (instead of a `choice` that
    // tries the six item parsers in turn) saves five failing attempts per item.
    let item = custom(move |input| match input.peek() {
        Some(Token::Use) => input.parse(&use_decl),
        Some(Token::Type) => input.parse(&type_decl),
        Some(Token::Entity) => input.parse(&entity_decl),
        Some(Token::Condition) => input.parse(&condition_decl),
        Some(Token::Skill) => input.parse(&skill_decl),
        Some(Token::Task) => input.parse(&task_decl),
        _ => Err(unexpected_here(
            input,
            &[Token::Use, Token::Type, Token::Entity, Token::Condition, Token::Skill, Token::Task],
        )),
    });
    item.recover_with(via_parser(skip_broken_item))
}

/// The error for a `custom` dispatcher that found none of `expected` next.
fn unexpected_here<'t, 'p, I>(
    input: &mut chumsky::input::InputRef<'t, 'p, I, Extra<'t>>,
    expected: &[Token],
) -> SyntaxError
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    let before = input.cursor();
    let found = input.next();
    let span = input.span_since(&before);
    let mut set = ExpectedSet::default();
    for token in expected {
        set.0 |= 1 << (*token as u8);
    }
    SyntaxError { span, found, expected: set, custom: None }
}

/// `{ part* }` for skill clauses and task goals. A broken part is reported and dropped, the
/// parse resuming at the next token for which `starts_part` holds; a missing `}` before the
/// next item or the end of the file is reported and assumed.
fn braced_body<'t, I, O>(
    part: impl Parser<'t, I, O, Extra<'t>> + Clone,
    starts_part: fn(&Token) -> bool,
) -> impl Parser<'t, I, Vec<O>, Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    let ends_body = move |token: &Token| *token == Token::RBrace || token.starts_item();
    let stops_skip = move |token: &Token| ends_body(token) || starts_part(token);
    // The first token of the broken part is skipped whatever it is (unless it ends the body),
    // so a broken `pre ...` does not stop at its own keyword.
    let skip_broken_part = any()
        .filter(move |token: &Token| !ends_body(token))
        .then(any().filter(move |token: &Token| !stops_skip(token)).repeated())
        .map(|_| None);
    let close = just(Token::RBrace).ignored().recover_with(via_parser(item_start().or(end()).rewind()));
    part.map(Some)
        .recover_with(via_parser(skip_broken_part))
        .repeated()
        .collect::<KeptParts<O>>()
        .map(|parts| exact(parts.0))
        .delimited_by(just(Token::LBrace), close)
}

/// Collects the parts of a body that parsed, skipping the dropped (`None`) ones, without a
/// second vector.
struct KeptParts<O>(Vec<O>);

impl<O> Default for KeptParts<O> {
    fn default() -> Self {
        KeptParts(Vec::new())
    }
}

impl<O> chumsky::container::Container<Option<O>> for KeptParts<O> {
    fn push(&mut self, part: Option<O>) {
        self.0.extend(part);
    }
}

fn ident_parser<'t, I>(text: &'t str) -> impl Parser<'t, I, Ident, Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    just(Token::Ident).map_with(move |_, e| {
        let span: Span = e.span();
        Ident { name: text.get(span.range()).unwrap_or_default().into(), span }
    })
}

/// `(name: Type, ...)`, at least one parameter.
fn params_parser<'t, I>(text: &'t str) -> impl Parser<'t, I, Vec<Param>, Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    let ident = ident_parser(text);
    let param =
        ident.clone().then_ignore(just(Token::Colon)).then(ident).map(|(name, ty)| Param { name, ty });
    comma_list(param).delimited_by(just(Token::LParen), just(Token::RParen))
}

/// `Name` or `Name(term, ...)`.
fn atom_parser<'t, I>(text: &'t str) -> impl Parser<'t, I, Atom, Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    let ident = ident_parser(text);
    let term =
        ident.clone().map(Term::Name).or(just(Token::Wildcard).map_with(|_, e| Term::Wildcard(e.span())));
    let args = comma_list(term).delimited_by(just(Token::LParen), just(Token::RParen));
    ident.then(optional_after(Token::LParen, args)).map_with(|(name, args), e| Atom {
        name,
        args: args.unwrap_or_default(),
        span: e.span(),
    })
}

/// `pre a, b` / `post a` / `del a` / `cost 2`.
fn clause_parser<'t, I>(text: &'t str) -> impl Parser<'t, I, Clause, Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    // One dispatch on the next token instead of three `just`s; at the end of the input (or of
    // an item's tokens, see `Segments`) it still says which keywords were expected.
    let kind = custom(|input| {
        let kind = match input.peek() {
            Some(Token::Pre) => ClauseKind::Pre,
            Some(Token::Post) => ClauseKind::Post,
            Some(Token::Del) => ClauseKind::Del,
            _ => return Err(unexpected_here(input, &[Token::Pre, Token::Post, Token::Del])),
        };
        input.skip();
        Ok(kind)
    });
    let atoms = comma_list(atom_parser(text));
    let atoms_clause =
        kind.then(atoms).map_with(|(kind, atoms), e| Clause::Atoms { kind, atoms, span: e.span() });

    let number = just(Token::Number).try_map(move |_, span: Span| {
        let written = text.get(span.range()).unwrap_or_default();
        match written.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok((value, written.to_owned())),
            _ => Err(SyntaxError {
                span,
                found: Some(Token::Number),
                expected: ExpectedSet::default(),
                custom: Some(CustomError::CostTooLarge),
            }),
        }
    });
    let cost_clause = just(Token::Cost).ignore_then(number).map_with(|(value, text), e| Clause::Cost {
        value,
        text,
        span: e.span(),
    });

    // `retry 2`, `backoff 500ms`, `timeout -1s`: any sign, number and unit is taken here and
    // checked by the resolver, which knows what each clause accepts.
    let decorator_kind = just(Token::Retry)
        .to(DecoratorKind::Retry)
        .or(just(Token::Backoff).to(DecoratorKind::Backoff))
        .or(just(Token::Timeout).to(DecoratorKind::Timeout));
    let value = just(Token::Minus)
        .or_not()
        .then(just(Token::Number).or(just(Token::Quantity)).map_with(|_, e| e.span()))
        .map_with(move |(minus, digits_span): (Option<Token>, Span), e| {
            let written = text.get(digits_span.range()).unwrap_or_default();
            let split = written.find(|c: char| c.is_ascii_alphabetic() || c == '_').unwrap_or(written.len());
            let (number, unit) = written.split_at(split);
            Quantity {
                negative: minus.is_some(),
                number: number.to_owned(),
                unit: (!unit.is_empty()).then(|| unit.to_owned()),
                span: e.span(),
            }
        });
    let decorator_clause = decorator_kind.then(value).map_with(|(kind, value), e| Clause::Decorator {
        kind,
        value,
        span: e.span(),
    });

    atoms_clause.or(cost_clause).or(decorator_clause)
}

/// `goal A`, `always A`, `goal A(o) for o: T`.
fn goal_parser<'t, I>(text: &'t str) -> impl Parser<'t, I, Goal, Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    let ident = ident_parser(text);
    let kind = just(Token::Goal).to(GoalKind::Achieve).or(just(Token::Always).to(GoalKind::Always));
    let for_clause = just(Token::For)
        .ignore_then(ident.clone())
        .then_ignore(just(Token::Colon))
        .then(ident)
        .map_with(|(var, ty), e| ForClause { var, ty, span: e.span() });
    kind.then(atom_parser(text))
        .then(optional_after(Token::For, for_clause))
        .map_with(|((kind, atom), for_clause), e| Goal { kind, atom, for_clause, span: e.span() })
}

/// `a, b, c`: one or more, comma-separated. A comma not followed by a valid element fails
/// the list (`separated_by` alone would end the list before the comma and succeed).
fn comma_list<'t, I, O>(
    element: impl Parser<'t, I, O, Extra<'t>> + Clone,
) -> impl Parser<'t, I, Vec<O>, Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    element
        .separated_by(just(Token::Comma))
        .at_least(1)
        .collect::<Vec<O>>()
        .map(exact)
        .then_ignore(just(Token::Comma).not())
}

/// `list` without its spare capacity. A collected list starts with room for four, and most
/// lists in a policy have one or two elements: trimming them makes the tree about half as
/// big, so a large file's tree stays in cache for the resolver (the spare blocks are reused).
fn exact<O>(mut list: Vec<O>) -> Vec<O> {
    list.shrink_to_fit();
    list
}

/// An optional part that starts with `start`: once `start` is there the part must follow,
/// so a broken part fails the enclosing item (or clause) instead of silently being left out
/// (`.or_not()` would backtrack and keep, say, `condition X` without its broken parameters).
fn optional_after<'t, I, O>(
    start: Token,
    part: impl Parser<'t, I, O, Extra<'t>> + Clone,
) -> impl Parser<'t, I, Option<O>, Extra<'t>> + Clone
where
    I: ValueInput<'t, Token = Token, Span = Span>,
{
    part.map(Some).or(just(start).not().map(|_| None))
}

/// At most 40 characters of a long token, for messages.
fn shorten(written: &str) -> String {
    let mut chars = written.chars();
    let mut short: String = chars.by_ref().take(40).collect();
    if chars.next().is_some() {
        short.push('…');
    }
    short
}

/// One parser error as a `syntax-error` diagnostic: "expected `:`, found `)`" plus a help
/// line that shows the form of the item being parsed.
fn syntax_diagnostic(error: &SyntaxError, text: &str, tokens: &[SpannedToken]) -> Diagnostic {
    let span = error.span;
    let written = text.get(span.range()).unwrap_or_default();
    let message = match error.custom {
        Some(CustomError::CostTooLarge) => format!("the cost `{}` is too large", shorten(written)),
        None => {
            let found = match error.found {
                Some(Token::Ident) => format!("`{}`", shorten(written)),
                Some(token) => token.describe().to_owned(),
                None => "the end of the file".to_owned(),
            };
            let expected = describe_expected(error.expected);
            if expected.is_empty() {
                format!("unexpected {found}")
            } else {
                format!("expected {expected}, found {found}")
            }
        }
    };
    let diagnostic = Diagnostic::new(Code::SyntaxError, message, span);
    match help_for(error, tokens) {
        Some(help) => diagnostic.with_help(help),
        None => diagnostic,
    }
}

/// Every token kind in the order a message lists them.
const TOKEN_ORDER: [Token; 28] = [
    Token::Ident,
    Token::Wildcard,
    Token::Number,
    Token::Quantity,
    Token::Minus,
    Token::Colon,
    Token::Comma,
    Token::LParen,
    Token::RParen,
    Token::LBrace,
    Token::Exclusive,
    Token::For,
    Token::Pre,
    Token::Post,
    Token::Del,
    Token::Cost,
    Token::Retry,
    Token::Backoff,
    Token::Timeout,
    Token::Always,
    Token::Goal,
    Token::RBrace,
    Token::Use,
    Token::Type,
    Token::Entity,
    Token::Condition,
    Token::Skill,
    Token::Task,
];

/// "`,` or `)`", "`pre`, `post`, `del`, `cost` or `}`".
fn describe_expected(expected: ExpectedSet) -> String {
    let mut names: Vec<&str> = Vec::new();
    let items = [Token::Use, Token::Type, Token::Entity, Token::Condition, Token::Skill, Token::Task];
    let all_items = items.iter().all(|token| expected.contains(*token));
    for token in TOKEN_ORDER {
        if expected.contains(token) && !(all_items && token.starts_item()) {
            names.push(token.describe());
        }
    }
    // The six item keywords read best as one phrase.
    if all_items {
        names.push("an item (`use`, `type`, `entity`, `condition`, `skill` or `task`)");
    }
    if expected.contains_end() {
        names.push("the end of the file");
    }
    match names.as_slice() {
        [] => String::new(),
        [one] => (*one).to_owned(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// A help line for the common mistakes, else the form of the item the error is in.
fn help_for(error: &SyntaxError, tokens: &[SpannedToken]) -> Option<String> {
    let found = error.found;
    let expects_name = error.expected.contains(Token::Ident);
    // The significant tokens before the error, to find what is being parsed.
    let position = tokens.partition_point(|token| token.span.start < error.span.start);
    let previous = position.checked_sub(1).and_then(|index| tokens.get(index)).map(|token| token.token);
    if error.custom == Some(CustomError::CostTooLarge) {
        return Some("costs are small numbers, e.g. `cost 2`".to_owned());
    }
    if expects_name && found == Some(Token::RParen) && previous == Some(Token::LParen) {
        return Some("leave out the parentheses when there is nothing to put in them".to_owned());
    }
    // Right after `type`, `skill`, ... or `for` a name is being declared: a keyword there was
    // meant as a name. Elsewhere (`B(  post C`) a keyword more likely means something is missing.
    let declares_name = previous.is_some_and(|token| token.starts_item() || token == Token::For);
    if let Some(keyword) = found.filter(|token| is_keyword(*token)) {
        if expects_name && declares_name {
            return Some(format!("{} is a keyword and cannot be used as a name", keyword.describe()));
        }
    }
    if found.is_none_or(|token| token.starts_item()) && error.expected.contains(Token::RBrace) {
        return Some("add `}` to close the body".to_owned());
    }
    // The innermost item keyword before the error says which item is broken.
    let item = tokens[..position].iter().rev().map(|token| token.token).find(|token| token.starts_item());
    let form = match item {
        Some(Token::Use) => "a module is loaded with `use NAME`, e.g. `use moma`",
        Some(Token::Type) => "a type is declared as `type Name` or `type Name: Supertype`",
        Some(Token::Entity) => "entities are declared as `entity a, b: Type`",
        Some(Token::Condition) => {
            "a condition is declared as `condition Name(p: Type, q: Type)`, optionally followed by `exclusive`"
        }
        Some(Token::Skill) => "a skill is declared as `skill Name(p: Type) { pre A, B  post C(p)  del D  cost 1 }`",
        Some(Token::Task) => "a task is declared as `task Name { always A  goal B  goal C(x) for x: Type }`",
        _ => "a file is a sequence of items: `use`, `type`, `entity`, `condition`, `skill` and `task`",
    };
    Some(form.to_owned())
}

fn is_keyword(token: Token) -> bool {
    !matches!(
        token,
        Token::Ident
            | Token::Wildcard
            | Token::Number
            | Token::Quantity
            | Token::Minus
            | Token::LParen
            | Token::RParen
            | Token::LBrace
            | Token::RBrace
            | Token::Comma
            | Token::Colon
            | Token::LineComment
            | Token::BlockComment
            | Token::Error
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use proptest::sample::select;

    /// Lexemes of the language and near misses, for token soups that break every rule.
    const LEXEMES: &[&str] = &[
        "use",
        "type",
        "entity",
        "condition",
        "skill",
        "task",
        "pre",
        "post",
        "del",
        "cost",
        "retry",
        "backoff",
        "timeout",
        "500ms",
        "2s",
        "-",
        "goal",
        "always",
        "for",
        "exclusive",
        "(",
        ")",
        "{",
        "}",
        ",",
        ":",
        "_",
        "1",
        "2.5",
        "99999999999999999999",
        "a",
        "B",
        "moma",
        "RobotAt",
        "€",
        "/* c */",
        "// c\n",
        "/*",
        "\n",
    ];

    const VALID: &str = "use moma\ntype Crate: Object\nentity c1, c2: Crate\n\
        condition Sealed(c: Crate) exclusive\n\
        skill Seal(c: Crate) {\n  pre InHand(c)\n  post Sealed(c)\n  del ObjectAt(c, _)\n  cost 2\n}\n\
        task T {\n  always Sealed(c1)\n  goal ObjectAt(o, delivery) for o: Object\n}\n";

    fn assert_same(text: &str) {
        let whole = parse_whole(FileId(0), text);
        assert_eq!(parse(FileId(0), text), whole, "streaming parse of {text:?}");
        assert_eq!(parse_lexed(FileId(0), text, &lex(FileId(0), text)), whole, "parse_lexed of {text:?}");
    }

    #[test]
    fn segments_equal_the_whole_file_parse_on_known_cases() {
        for text in [
            "",
            VALID,
            "skill A(x: T\nskill B { pre C }",
            "skill A { pre X } }\ntask T { goal G }",
            "junk ( ) task T { goal G",
            "skill A { pre X\ntask T {",
            "entity a, b\ncondition C(",
            "type skill",
            "} } use",
        ] {
            assert_same(text);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1000))]

        #[test]
        fn segments_equal_the_whole_file_parse_on_token_soups(
            soup in prop::collection::vec(select(LEXEMES), 0..60)
        ) {
            assert_same(&soup.join(" "));
        }

        #[test]
        fn segments_equal_the_whole_file_parse_on_broken_valid_files(
            cuts in prop::collection::vec((0..VALID.len(), 0..6usize, select(LEXEMES)), 1..4)
        ) {
            let mut text = VALID.to_owned();
            for (at, len, insert) in cuts {
                let at = (0..=at.min(text.len())).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
                let end = (at..=(at + len).min(text.len())).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(at);
                text.replace_range(at..end, insert);
            }
            assert_same(&text);
        }
    }
}
