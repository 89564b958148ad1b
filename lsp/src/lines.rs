//! Byte offsets <-> LSP positions: a thin layer over the grammar's
//! [`LineIndex`], which holds bladec's one line/column convention (LSP
//! positions are 0-based, columns in UTF-16 code units, the protocol's
//! default encoding; every conversion is O(log n), so a document of one
//! very long line answers as fast as any other).

use bladec_grammar::{LineIndex, Utf16Pos};
use lsp_types::{Position, Range};

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lines(LineIndex);

impl Lines {
    pub fn new(text: &str) -> Self {
        Lines(LineIndex::new(text))
    }

    pub fn position(&self, text: &str, offset: u32) -> Position {
        let p = self.0.utf16(text, offset);
        Position { line: p.line, character: p.character }
    }

    pub fn range(&self, text: &str, start: u32, end: u32) -> Range {
        Range { start: self.position(text, start), end: self.position(text, end) }
    }

    /// How many lines the text has (one more than it has `\n`s).
    pub fn line_count(&self) -> usize {
        self.0.line_count()
    }

    /// The byte offset of `pos`, clamped: past the last line is the end of
    /// the text, past the end of a line is the end of that line.
    pub fn offset(&self, text: &str, pos: Position) -> usize {
        self.0.offset_of_utf16(text, Utf16Pos { line: pos.line, character: pos.character })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_utf16_units() {
        // `é` is 2 bytes and 1 unit; `𝄞` is 4 bytes and 2 units.
        let text = "ab\né𝄞x\n";
        let lines = Lines::new(text);
        assert_eq!(lines.position(text, 3), Position { line: 1, character: 0 });
        let x = text.find('x').unwrap_or(0) as u32;
        assert_eq!(lines.position(text, x), Position { line: 1, character: 3 });
        assert_eq!(lines.offset(text, Position { line: 1, character: 3 }), x as usize);
        assert_eq!(lines.offset(text, Position { line: 1, character: 99 }), x as usize + 1);
        assert_eq!(lines.offset(text, Position { line: 9, character: 0 }), text.len());
    }
}
