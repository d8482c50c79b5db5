//! `textDocument/semanticTokens/full`: colours from meaning, not just from the TextMate grammar.
//! Keywords, comments and numbers come from the lexer; every name is classified by what the
//! resolver bound it to (a skill, a condition, an entity, …), with `declaration` on its
//! definition and `defaultLibrary` on names declared in the stdlib.

use super::snapshot::Snapshot;
use lsp_types::{
    SemanticToken, SemanticTokenModifier, SemanticTokenType, SemanticTokens, SemanticTokensLegend,
    SemanticTokensResult,
};
use policyc_sema::Symbol;
use policyc_syntax::lexer::{lex, Token};
use std::collections::BTreeMap;

/// Indices into [`legend`]'s token types.
mod kind {
    pub const KEYWORD: u32 = 0;
    pub const COMMENT: u32 = 1;
    pub const NUMBER: u32 = 2;
    pub const TYPE: u32 = 3;
    pub const ENTITY: u32 = 4;
    pub const SKILL: u32 = 5;
    pub const CONDITION: u32 = 6;
    pub const PARAMETER: u32 = 7;
    pub const VARIABLE: u32 = 8;
    pub const NAMESPACE: u32 = 9;
}

/// Bits of [`legend`]'s token modifiers.
const DECLARATION: u32 = 1 << 0;
const DEFAULT_LIBRARY: u32 = 1 << 1;

pub fn legend() -> SemanticTokensLegend {
    SemanticTokensLegend {
        token_types: vec![
            SemanticTokenType::KEYWORD,
            SemanticTokenType::COMMENT,
            SemanticTokenType::NUMBER,
            SemanticTokenType::TYPE,
            SemanticTokenType::ENUM_MEMBER,
            SemanticTokenType::FUNCTION,
            SemanticTokenType::INTERFACE,
            SemanticTokenType::PARAMETER,
            SemanticTokenType::VARIABLE,
            SemanticTokenType::NAMESPACE,
        ],
        token_modifiers: vec![SemanticTokenModifier::DECLARATION, SemanticTokenModifier::DEFAULT_LIBRARY],
    }
}

fn symbol_kind(symbol: Symbol) -> u32 {
    match symbol {
        Symbol::Type(_) => kind::TYPE,
        Symbol::Entity(_) => kind::ENTITY,
        Symbol::Condition(_) => kind::CONDITION,
        Symbol::Skill(_) => kind::SKILL,
        Symbol::SkillParam(..) | Symbol::ConditionParam(..) => kind::PARAMETER,
        Symbol::ForVar { .. } => kind::VARIABLE,
        Symbol::Task(_) | Symbol::Module(_) => kind::NAMESPACE,
    }
}

pub fn full(snapshot: &Snapshot) -> Option<SemanticTokensResult> {
    let text = snapshot.text();
    let file = snapshot.file();
    let symbols = &snapshot.analysis.symbols;
    let in_stdlib = |symbol: Symbol| snapshot.maybe_definition(symbol).is_some_and(|span| span.file != file);
    // Byte start of a name in this document → (token type, modifiers).
    let mut names: BTreeMap<u32, (u32, u32)> = BTreeMap::new();
    for (symbol, span) in symbols.references.iter().filter(|(_, span)| span.file == file) {
        let library = if in_stdlib(*symbol) { DEFAULT_LIBRARY } else { 0 };
        names.entry(span.start).or_insert((symbol_kind(*symbol), library));
    }
    for (symbol, span) in symbols.definitions.iter().filter(|(_, span)| span.file == file) {
        names.insert(span.start, (symbol_kind(*symbol), DECLARATION));
    }

    let mut absolute: Vec<(usize, usize, u32, u32)> = Vec::new();
    let lexed = lex(file, text);
    // The lexer keeps comments (and error tokens) apart from the tokens the parser reads.
    let mut tokens: Vec<_> = lexed.tokens.iter().chain(lexed.trivia.iter()).copied().collect();
    tokens.sort_by_key(|t| t.span.start);
    for token in tokens {
        let (start, end) = (token.span.start as usize, token.span.end as usize);
        let classified = match token.token {
            Token::LineComment | Token::BlockComment => Some((kind::COMMENT, 0)),
            Token::Number | Token::Quantity => Some((kind::NUMBER, 0)),
            Token::Ident => names.get(&token.span.start).copied(),
            Token::Error
            | Token::LParen
            | Token::RParen
            | Token::LBrace
            | Token::RBrace
            | Token::Comma
            | Token::Minus
            | Token::Colon => None,
            _ => Some((kind::KEYWORD, 0)),
        };
        if let Some((token_type, modifiers)) = classified {
            absolute.push((start, end, token_type, modifiers));
        }
    }

    let mut data = Vec::with_capacity(absolute.len());
    let (mut previous_line, mut previous_start) = (0u32, 0u32);
    for (start, end, token_type, modifiers) in absolute {
        // A token may not span lines in LSP: a block comment becomes one token per line.
        for (line_start, line_end) in line_pieces(text, start, end) {
            let from = snapshot.lines.position(text, line_start);
            let to = snapshot.lines.position(text, line_end);
            let length = to.character.saturating_sub(from.character);
            if length == 0 {
                continue;
            }
            let delta_line = from.line - previous_line;
            let delta_start = if delta_line == 0 { from.character - previous_start } else { from.character };
            data.push(SemanticToken {
                delta_line,
                delta_start,
                length,
                token_type,
                token_modifiers_bitset: modifiers,
            });
            previous_line = from.line;
            previous_start = from.character;
        }
    }
    Some(SemanticTokensResult::Tokens(SemanticTokens { result_id: None, data }))
}

/// `start..end` cut at line breaks (the breaks themselves excluded).
fn line_pieces(text: &str, start: usize, end: usize) -> Vec<(usize, usize)> {
    let Some(slice) = text.get(start..end) else { return Vec::new() };
    let mut pieces = Vec::new();
    let mut piece_start = start;
    for (index, _) in slice.match_indices('\n') {
        let line_end = start + index;
        let without_cr = if text.as_bytes().get(line_end.wrapping_sub(1)) == Some(&b'\r') {
            line_end - 1
        } else {
            line_end
        };
        pieces.push((piece_start, without_cr.max(piece_start)));
        piece_start = line_end + 1;
    }
    pieces.push((piece_start, end));
    pieces
}
