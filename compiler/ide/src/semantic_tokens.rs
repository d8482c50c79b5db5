//! Semantic tokens: colours from meaning, not just from a TextMate grammar. Keywords, comments
//! and numbers come from the lexer; every name is classified by what the resolver bound it to
//! (a skill, a condition, an entity, …), with `declaration` on its definition and
//! `default_library` on names declared in the stdlib (or another used module).

use crate::FileAnalysis;
use policyc_sema::Symbol;
use policyc_syntax::lexer::{lex, Token};
use policyc_syntax::Span;
use std::collections::BTreeMap;

/// One classified token of the analysed file. A block comment is one token even when it spans
/// lines (an editor protocol that forbids that cuts it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SemanticToken {
    pub span: Span,
    pub kind: TokenKind,
    pub modifiers: TokenModifiers,
}

/// What a token is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TokenKind {
    Keyword,
    Comment,
    /// A number or a quantity (`1.5s`).
    Number,
    Type,
    Entity,
    Skill,
    Condition,
    /// A parameter of a skill or condition.
    Parameter,
    /// A `for` variable of a goal.
    Variable,
    /// A task or a module.
    Namespace,
}

/// What else is known about a name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct TokenModifiers {
    /// The name is declared here.
    pub declaration: bool,
    /// The name is declared in a used module (the stdlib), not in the analysed file.
    pub default_library: bool,
}

const PLAIN: TokenModifiers = TokenModifiers { declaration: false, default_library: false };

fn symbol_kind(symbol: Symbol) -> TokenKind {
    match symbol {
        Symbol::Type(_) => TokenKind::Type,
        Symbol::Entity(_) => TokenKind::Entity,
        Symbol::Condition(_) => TokenKind::Condition,
        Symbol::Skill(_) => TokenKind::Skill,
        Symbol::SkillParam(..) | Symbol::ConditionParam(..) => TokenKind::Parameter,
        Symbol::ForVar { .. } => TokenKind::Variable,
        Symbol::Task(_) | Symbol::Module(_) => TokenKind::Namespace,
    }
}

/// Every token worth a colour, in source order. Punctuation, unresolved names and the lexer's
/// error tokens are left out.
pub fn semantic_tokens(analysis: &FileAnalysis) -> Vec<SemanticToken> {
    let file = analysis.file();
    let symbols = &analysis.analysis().symbols;
    let in_library = |symbol: Symbol| analysis.maybe_definition(symbol).is_some_and(|span| span.file != file);
    // Byte start of a name in this file → its kind and modifiers; a definition wins over a
    // reference at the same place.
    let mut names: BTreeMap<u32, (TokenKind, TokenModifiers)> = BTreeMap::new();
    for (symbol, span) in symbols.references.iter().filter(|(_, span)| span.file == file) {
        let modifiers = TokenModifiers { declaration: false, default_library: in_library(*symbol) };
        names.entry(span.start).or_insert((symbol_kind(*symbol), modifiers));
    }
    for (symbol, span) in symbols.definitions.iter().filter(|(_, span)| span.file == file) {
        let modifiers = TokenModifiers { declaration: true, default_library: false };
        names.insert(span.start, (symbol_kind(*symbol), modifiers));
    }

    let lexed = lex(file, analysis.text());
    // The lexer keeps comments (and error tokens) apart from the tokens the parser reads.
    let mut tokens: Vec<_> = lexed.tokens.iter().chain(lexed.trivia.iter()).copied().collect();
    tokens.sort_by_key(|t| t.span.start);
    tokens
        .into_iter()
        .filter_map(|token| {
            let (kind, modifiers) = match token.token {
                Token::LineComment | Token::BlockComment => (TokenKind::Comment, PLAIN),
                Token::Number | Token::Quantity => (TokenKind::Number, PLAIN),
                Token::Ident => names.get(&token.span.start).copied()?,
                Token::Error
                | Token::LParen
                | Token::RParen
                | Token::LBrace
                | Token::RBrace
                | Token::Comma
                | Token::Minus
                | Token::Colon => return None,
                _ => (TokenKind::Keyword, PLAIN),
            };
            Some(SemanticToken { span: token.span, kind, modifiers })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_byte_spans_classified_by_what_names_resolve_to() {
        let text =
            "use moma\n// ☕\nentity kübel: Object\nskill Go(t: Location) { post RobotAt(t) cost 2 }\n";
        let analysis = FileAnalysis::analyze("test.pol", text);
        let tokens: Vec<(std::ops::Range<usize>, TokenKind, bool, bool)> = semantic_tokens(&analysis)
            .into_iter()
            .map(|t| (t.span.range(), t.kind, t.modifiers.declaration, t.modifiers.default_library))
            .collect();
        // The first `len` bytes of the first `needle`.
        let at = |needle: &str, len: usize| {
            let start = text.find(needle).unwrap_or(0);
            start..start + len
        };
        use TokenKind::*;
        assert_eq!(
            tokens,
            vec![
                (0..3, Keyword, false, false),
                (4..8, Namespace, false, true),
                // `// ☕`: 6 bytes (the LSP sends 4 UTF-16 units).
                (9..15, Comment, false, false),
                (16..22, Keyword, false, false),
                (23..29, Entity, true, false),
                (31..37, Type, false, true),
                (at("skill", 5), Keyword, false, false),
                (at("Go", 2), Skill, true, false),
                (at("t:", 1), Parameter, true, false),
                (at("Location", 8), Type, false, true),
                (at("post", 4), Keyword, false, false),
                (at("RobotAt", 7), Condition, false, true),
                (at("t)", 1), Parameter, false, false),
                (at("cost", 4), Keyword, false, false),
                (at("2 }", 1), Number, false, false),
            ]
        );
    }
}
