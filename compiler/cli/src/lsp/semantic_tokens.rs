//! `textDocument/semanticTokens/full` on the wire: policyc-ide's classified byte spans as the
//! protocol's relative UTF-16 encoding, against the legend announced in `initialize`.

use super::snapshot::Snapshot;
use lsp_types::{
    SemanticToken, SemanticTokenModifier, SemanticTokenType, SemanticTokens, SemanticTokensLegend,
    SemanticTokensResult,
};
use policyc_ide::{TokenKind, TokenModifiers};

/// The token types and modifiers, in the order their indices and bits encode them.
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

/// Index of a kind in [`legend`]'s token types.
fn token_type(kind: TokenKind) -> u32 {
    match kind {
        TokenKind::Keyword => 0,
        TokenKind::Comment => 1,
        TokenKind::Number => 2,
        TokenKind::Type => 3,
        TokenKind::Entity => 4,
        TokenKind::Skill => 5,
        TokenKind::Condition => 6,
        TokenKind::Parameter => 7,
        TokenKind::Variable => 8,
        TokenKind::Namespace => 9,
    }
}

/// Bits of [`legend`]'s token modifiers.
fn modifier_bits(modifiers: TokenModifiers) -> u32 {
    u32::from(modifiers.declaration) | u32::from(modifiers.default_library) << 1
}

pub fn full(snapshot: &Snapshot) -> Option<SemanticTokensResult> {
    let text = snapshot.text();
    let tokens = policyc_ide::semantic_tokens(&snapshot.analysis);
    let mut data = Vec::with_capacity(tokens.len());
    let (mut previous_line, mut previous_start) = (0u32, 0u32);
    for token in tokens {
        let (start, end) = (token.span.start as usize, token.span.end as usize);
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
                token_type: token_type(token.kind),
                token_modifiers_bitset: modifier_bits(token.modifiers),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_legend_has_a_type_for_every_kind_and_a_bit_for_every_modifier() {
        let legend = legend();
        let kinds = [
            TokenKind::Keyword,
            TokenKind::Comment,
            TokenKind::Number,
            TokenKind::Type,
            TokenKind::Entity,
            TokenKind::Skill,
            TokenKind::Condition,
            TokenKind::Parameter,
            TokenKind::Variable,
            TokenKind::Namespace,
        ];
        let mut indices: Vec<u32> = kinds.iter().map(|k| token_type(*k)).collect();
        indices.sort_unstable();
        indices.dedup();
        assert_eq!(indices.len(), legend.token_types.len());
        assert_eq!(indices.last().copied(), Some(legend.token_types.len() as u32 - 1));
        let all = TokenModifiers { declaration: true, default_library: true };
        assert_eq!(modifier_bits(all), (1 << legend.token_modifiers.len()) - 1);
    }

    #[test]
    fn a_block_comment_over_lines_is_cut_at_each_line_break() {
        let text = "/* a\r\n b */ type";
        assert_eq!(line_pieces(text, 0, 11), vec![(0, 4), (6, 11)]);
    }
}
