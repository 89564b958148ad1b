//! Byte offsets <-> LSP positions. LSP counts columns in UTF-16 code units
//! (the protocol's default encoding); the compiler counts bytes.

use lsp_types::{Position, Range};

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lines {
    starts: Vec<u32>,
}

impl Lines {
    pub fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.bytes().enumerate().filter(|&(_, b)| b == b'\n').map(|(i, _)| i as u32 + 1));
        Lines { starts }
    }

    pub fn position(&self, text: &str, offset: u32) -> Position {
        let mut offset = (offset as usize).min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.starts.partition_point(|&s| s as usize <= offset) - 1;
        let start = self.starts[line] as usize;
        let character = text[start..offset].encode_utf16().count() as u32;
        Position { line: line as u32, character }
    }

    pub fn range(&self, text: &str, start: u32, end: u32) -> Range {
        Range { start: self.position(text, start), end: self.position(text, end) }
    }

    /// The byte offset of `pos`, clamped: past the last line is the end of
    /// the text, past the end of a line is the end of that line.
    pub fn offset(&self, text: &str, pos: Position) -> usize {
        let Some(&start) = self.starts.get(pos.line as usize) else {
            return text.len();
        };
        let start = start as usize;
        let line_end = self.starts.get(pos.line as usize + 1).map_or(text.len(), |&s| s as usize - 1);
        let mut units = 0u32;
        for (i, c) in text[start..line_end].char_indices() {
            if units >= pos.character {
                return start + i;
            }
            units += c.len_utf16() as u32;
        }
        line_end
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
