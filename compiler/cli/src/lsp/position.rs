//! Conversion between the compiler's byte offsets and LSP positions (zero-based line, column in
//! UTF-16 code units, as the protocol requires by default).
//!
//! Every conversion clamps: a byte offset past the end or inside a multi-byte character, a line
//! past the last one or a column past the end of its line all land on the nearest valid place,
//! so a client that sends a stale or wrong position never makes the server panic.

use lsp_types::{Position, Range};

/// Byte offset of the start of every line of one text, for fast conversions both ways.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LineIndex {
    line_starts: Vec<usize>,
    len: usize,
}

impl LineIndex {
    /// Lines end at `\n`, `\r\n` or a lone `\r`, the three line ends LSP clients count.
    pub fn new(text: &str) -> LineIndex {
        let bytes = text.as_bytes();
        let mut line_starts = vec![0];
        for (index, &byte) in bytes.iter().enumerate() {
            let ends_line = byte == b'\n' || (byte == b'\r' && bytes.get(index + 1) != Some(&b'\n'));
            if ends_line {
                line_starts.push(index + 1);
            }
        }
        LineIndex { line_starts, len: text.len() }
    }

    /// The LSP position of byte `offset` in `text` (the text this index was built from).
    pub fn position(&self, text: &str, offset: usize) -> Position {
        let offset = floor_char_boundary(text, offset.min(self.len).min(text.len()));
        let line = match self.line_starts.binary_search(&offset) {
            Ok(line) => line,
            Err(next) => next.saturating_sub(1),
        };
        let start = self.line_starts.get(line).copied().unwrap_or(0).min(offset);
        let column: usize = text.get(start..offset).map_or(0, |s| s.chars().map(char::len_utf16).sum());
        Position::new(line as u32, column as u32)
    }

    pub fn range(&self, text: &str, start: usize, end: usize) -> Range {
        let start_position = self.position(text, start);
        let end_position = self.position(text, end.max(start));
        Range::new(start_position, end_position)
    }

    /// The byte offset of an LSP position, clamped into the text: a line past the end gives
    /// the end of the text, a column past the end of its line gives the end of that line, and
    /// a column in the middle of a surrogate pair gives the start of that character.
    pub fn offset(&self, text: &str, position: Position) -> usize {
        let line = position.line as usize;
        let Some(&start) = self.line_starts.get(line) else {
            return text.len();
        };
        let end = self.content_end(text, line);
        let Some(content) = text.get(start..end) else {
            return text.len();
        };
        let wanted = position.character as usize;
        let mut units = 0;
        for (index, character) in content.char_indices() {
            let width = character.len_utf16();
            if units + width > wanted {
                return start + index;
            }
            units += width;
        }
        end
    }

    /// The position just past the last character: where a whole-document edit ends.
    #[cfg(test)]
    pub fn end(&self, text: &str) -> Position {
        self.position(text, text.len())
    }

    #[cfg(test)]
    pub fn line_count(&self) -> usize {
        self.line_starts.len()
    }

    /// Byte offset of the end of `line`'s content (before its `\n`, `\r\n` or `\r`).
    fn content_end(&self, text: &str, line: usize) -> usize {
        let start = self.line_starts.get(line).copied().unwrap_or(text.len()).min(text.len());
        let Some(&next) = self.line_starts.get(line + 1) else { return text.len() };
        let bytes = text.as_bytes();
        let mut end = next.min(text.len());
        if end > start && bytes.get(end - 1) == Some(&b'\n') {
            end -= 1;
        }
        if end > start && bytes.get(end - 1) == Some(&b'\r') {
            end -= 1;
        }
        end
    }

    /// Length of `line` in UTF-16 units (without its line break); 0 for a line past the end.
    #[cfg(test)]
    pub fn line_length_utf16(&self, text: &str, line: usize) -> usize {
        let Some(&start) = self.line_starts.get(line) else { return 0 };
        let end = self.content_end(text, line);
        text.get(start..end).map_or(0, |s| s.chars().map(char::len_utf16).sum())
    }
}

/// The largest character boundary at or before `offset`.
fn floor_char_boundary(text: &str, mut offset: usize) -> usize {
    while offset > 0 && !text.is_char_boundary(offset) {
        offset -= 1;
    }
    offset
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(text: &str, offset: usize) -> (Position, usize) {
        let index = LineIndex::new(text);
        let position = index.position(text, offset);
        (position, index.offset(text, position))
    }

    #[test]
    fn ascii_offsets_map_to_line_and_column() {
        let text = "use moma\nentity cube: Object\n";
        let index = LineIndex::new(text);
        assert_eq!(index.position(text, 0), Position::new(0, 0));
        assert_eq!(index.position(text, 9), Position::new(1, 0));
        assert_eq!(index.position(text, 16), Position::new(1, 7));
        assert_eq!(index.offset(text, Position::new(1, 7)), 16);
        assert_eq!(index.end(text), Position::new(2, 0));
    }

    #[test]
    fn non_ascii_identifiers_count_utf16_units_not_bytes() {
        // `é` is 2 bytes and 1 UTF-16 unit; `𝒞` (U+1D49E) is 4 bytes and 2 UTF-16 units.
        let text = "entity café, 𝒞ube: Object";
        let index = LineIndex::new(text);
        let cafe_end = text.find(',').unwrap_or(0);
        assert_eq!(cafe_end, 12);
        assert_eq!(index.position(text, cafe_end), Position::new(0, 11));
        let cube = text.find('𝒞').unwrap_or(0);
        let after_script_c = cube + '𝒞'.len_utf8();
        assert_eq!(index.position(text, cube), Position::new(0, 13));
        assert_eq!(index.position(text, after_script_c), Position::new(0, 15));
        assert_eq!(index.offset(text, Position::new(0, 15)), after_script_c);
        assert_eq!(index.offset(text, Position::new(0, 11)), cafe_end);
    }

    #[test]
    fn comments_with_emoji_shift_later_columns_by_their_utf16_width() {
        let text = "/* 🤖 robot */ type Location // ünïcode\ntype Object: Location";
        let index = LineIndex::new(text);
        let location = text.find("Location").unwrap_or(0);
        // "/* " = 3 units, 🤖 = 2 units, " robot */ type " = 15 units.
        assert_eq!(index.position(text, location), Position::new(0, 20));
        assert_eq!(index.offset(text, Position::new(0, 20)), location);
        let object = text.find("Object").unwrap_or(0);
        assert_eq!(index.position(text, object), Position::new(1, 5));
    }

    #[test]
    fn a_column_inside_a_surrogate_pair_lands_on_the_character_start() {
        let text = "a🤖b";
        let index = LineIndex::new(text);
        assert_eq!(index.offset(text, Position::new(0, 2)), 1);
        assert_eq!(index.offset(text, Position::new(0, 3)), 5);
    }

    #[test]
    fn out_of_range_positions_from_the_client_are_clamped() {
        let text = "type A\ntype B\n";
        let index = LineIndex::new(text);
        assert_eq!(index.offset(text, Position::new(0, 999)), 6);
        assert_eq!(index.offset(text, Position::new(99, 0)), text.len());
        assert_eq!(index.offset(text, Position::new(u32::MAX, u32::MAX)), text.len());
        assert_eq!(index.position(text, 10_000), Position::new(2, 0));
    }

    #[test]
    fn byte_offsets_inside_a_character_round_down() {
        let text = "é";
        let (position, offset) = round_trip(text, 1);
        assert_eq!(position, Position::new(0, 0));
        assert_eq!(offset, 0);
    }

    #[test]
    fn crlf_line_ends_are_not_part_of_the_line() {
        let text = "type A\r\ntype B";
        let index = LineIndex::new(text);
        assert_eq!(index.offset(text, Position::new(0, 50)), 6);
        assert_eq!(index.line_length_utf16(text, 0), 6);
        assert_eq!(index.position(text, 8), Position::new(1, 0));
    }

    #[test]
    fn a_lone_carriage_return_ends_a_line_as_clients_count_it() {
        let text = "type A\rtype B\r\n\rtype C";
        let index = LineIndex::new(text);
        assert_eq!(index.line_count(), 4);
        let c = text.find('C').unwrap_or(0);
        assert_eq!(index.position(text, c), Position::new(3, 5));
        assert_eq!(index.offset(text, Position::new(0, 99)), 6);
        assert_eq!(index.offset(text, Position::new(1, 99)), 13);
        assert_eq!(index.offset(text, Position::new(2, 5)), 15);
        assert_eq!(index.offset(text, Position::new(3, 5)), c);
    }

    #[test]
    fn every_offset_round_trips_through_positions() {
        let text = "skill Grüßen(ö: Ding) {\n  // 💡 idée\n  post Fertig(ö)\n}\n";
        let index = LineIndex::new(text);
        for (offset, _) in text.char_indices() {
            let position = index.position(text, offset);
            assert_eq!(index.offset(text, position), offset, "offset {offset}");
        }
    }
}
