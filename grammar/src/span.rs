//! Source positions: a file id plus byte offsets. Line and column numbers are
//! computed only at the rendering edge (CLI, LSP), from a [`LineIndex`].

use serde::{Deserialize, Serialize};

/// Identifies one source text inside a compilation session.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, Default)]
pub struct FileId(pub u32);

/// A half-open byte range `start..end` inside one file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, Default)]
pub struct Span {
    pub file: FileId,
    pub start: u32,
    pub end: u32,
}

impl Span {
    pub fn new(file: FileId, start: usize, end: usize) -> Self {
        Span { file, start: start as u32, end: end as u32 }
    }

    /// The smallest span covering both `self` and `other` (same file assumed).
    pub fn to(self, other: Span) -> Span {
        Span { file: self.file, start: self.start.min(other.start), end: self.end.max(other.end) }
    }

    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }

    pub fn is_empty(self) -> bool {
        self.start >= self.end
    }
}

/// Maps byte offsets to line and column numbers, and back. This is the one
/// line/column convention of bladec:
///
/// - lines count `\n` (a `\r` before it belongs to the line);
/// - for people and tools (CLI messages, `--format json`, scene and
///   manifest errors) lines and columns are 1-based and columns count
///   Unicode scalar values ([`LineIndex::line_col`]);
/// - for the LSP, positions are 0-based and columns count UTF-16 code units,
///   the protocol's default ([`LineIndex::utf16`], [`LineIndex::offset_of_utf16`]).
///
/// Every conversion is O(log n): a table of line starts, and one of the
/// non-ASCII characters with running totals of their extra bytes, so an
/// ASCII line (most of them) costs one binary search and a very long line
/// costs no more than a short one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LineIndex {
    line_starts: Vec<u32>,
    /// Byte offsets of the non-ASCII characters, in order.
    wide: Vec<u32>,
    /// `extra_chars[k]`: bytes minus characters of `wide[..k]` (so one more
    /// entry than `wide`).
    extra_chars: Vec<u32>,
    /// `extra_utf16[k]`: bytes minus UTF-16 units of `wide[..k]`.
    extra_utf16: Vec<u32>,
}

/// A 1-based line/column position.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct LineCol {
    pub line: u32,
    pub column: u32,
}

/// A 0-based line and UTF-16 column (an LSP `Position`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Utf16Pos {
    pub line: u32,
    pub character: u32,
}

impl LineIndex {
    pub fn new(text: &str) -> Self {
        let bytes = text.as_bytes();
        let mut line_starts = vec![0];
        let (mut wide, mut extra_chars, mut extra_utf16) = (Vec::new(), vec![0u32], vec![0u32]);
        let (mut chars, mut utf16) = (0u32, 0u32);
        for (i, &b) in bytes.iter().enumerate() {
            if b == b'\n' {
                line_starts.push(i as u32 + 1);
            } else if b >= 0xC0 {
                // A leading byte: the character's length follows from it.
                let len = if b < 0xE0 {
                    2
                } else if b < 0xF0 {
                    3
                } else {
                    4
                };
                chars += len - 1;
                utf16 += if len == 4 { 2 } else { len - 1 };
                wide.push(i as u32);
                extra_chars.push(chars);
                extra_utf16.push(utf16);
            }
        }
        LineIndex { line_starts, wide, extra_chars, extra_utf16 }
    }

    /// `offset` clamped to the text and moved back to a character boundary.
    fn boundary(text: &str, offset: u32) -> usize {
        let mut at = (offset as usize).min(text.len());
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        at
    }

    /// The 0-based line holding byte `at`.
    fn line_of(&self, at: usize) -> usize {
        self.line_starts.partition_point(|&s| s as usize <= at) - 1
    }

    /// How many non-ASCII characters start before byte `at`.
    fn wide_before(&self, at: usize) -> usize {
        self.wide.partition_point(|&w| (w as usize) < at)
    }

    /// The 1-based line and column (in characters) of byte `offset`
    /// (clamped to the text, and to the start of a character it falls in).
    pub fn line_col(&self, text: &str, offset: u32) -> LineCol {
        let at = Self::boundary(text, offset);
        let line = self.line_of(at);
        let start = self.line_starts[line] as usize;
        let extra = self.extra_chars[self.wide_before(at)] - self.extra_chars[self.wide_before(start)];
        LineCol { line: line as u32 + 1, column: (at - start) as u32 - extra + 1 }
    }

    /// The 0-based line and UTF-16 column of byte `offset` (clamped as for [`Self::line_col`]).
    pub fn utf16(&self, text: &str, offset: u32) -> Utf16Pos {
        let at = Self::boundary(text, offset);
        let line = self.line_of(at);
        let start = self.line_starts[line] as usize;
        let extra = self.extra_utf16[self.wide_before(at)] - self.extra_utf16[self.wide_before(start)];
        Utf16Pos { line: line as u32, character: (at - start) as u32 - extra }
    }

    /// The byte offset of a 0-based line and UTF-16 column, clamped: past
    /// the last line is the end of the text, past the end of a line is the
    /// end of that line (before its `\n`), and a column inside a surrogate
    /// pair is the end of that character.
    pub fn offset_of_utf16(&self, text: &str, pos: Utf16Pos) -> usize {
        let Some(&start) = self.line_starts.get(pos.line as usize) else { return text.len() };
        let start = start as usize;
        let end = self.line_starts.get(pos.line as usize + 1).map_or(text.len(), |&s| s as usize - 1);
        let (first, last) = (self.wide_before(start), self.wide_before(end));
        let base = self.extra_utf16[first];
        // The UTF-16 column where the k-th non-ASCII character starts.
        let column_of = |k: usize| (self.wide[k] as usize - start) as u32 - (self.extra_utf16[k] - base);
        let target = pos.character;
        // The last non-ASCII character of the line starting at or before the target.
        let (mut k, mut hi) = (first, last);
        while k < hi {
            let mid = k + (hi - k) / 2;
            if column_of(mid) <= target {
                k = mid + 1;
            } else {
                hi = mid;
            }
        }
        let at = if k == first {
            start + target as usize
        } else {
            let w = k - 1;
            let c = column_of(w);
            let len = (self.extra_chars[w + 1] - self.extra_chars[w] + 1) as usize;
            let units = len as u32 - (self.extra_utf16[w + 1] - self.extra_utf16[w]);
            let after = self.wide[w] as usize + len;
            if target == c {
                self.wide[w] as usize
            } else if target < c + units {
                after
            } else {
                after + (target - c - units) as usize
            }
        };
        at.min(end)
    }

    /// Byte offset of the start of 0-based `line`, if it exists.
    pub fn line_start(&self, line: usize) -> Option<u32> {
        self.line_starts.get(line).copied()
    }

    pub fn line_count(&self) -> usize {
        self.line_starts.len()
    }
}

/// The 1-based line and column of `offset` in `text`, for a one-off
/// message (builds the index: O(n); keep a [`LineIndex`] for many).
pub fn line_col(text: &str, offset: usize) -> LineCol {
    LineIndex::new(text).line_col(text, offset.min(text.len()) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_is_one_based_and_counts_chars() {
        let text = "ab\ncé d\n";
        let idx = LineIndex::new(text);
        assert_eq!(idx.line_col(text, 0), LineCol { line: 1, column: 1 });
        assert_eq!(idx.line_col(text, 3), LineCol { line: 2, column: 1 });
        // 'é' is two bytes; the space after it is column 3.
        assert_eq!(idx.line_col(text, 6), LineCol { line: 2, column: 3 });
        assert_eq!(idx.line_col(text, 100), LineCol { line: 3, column: 1 });
    }

    #[test]
    fn utf16_columns_and_back() {
        // `é` is 2 bytes and 1 unit; `𝄞` is 4 bytes and 2 units.
        let text = "ab
é𝄞x
";
        let idx = LineIndex::new(text);
        let x = text.find('x').unwrap_or(0);
        assert_eq!(idx.utf16(text, 3), Utf16Pos { line: 1, character: 0 });
        assert_eq!(idx.utf16(text, x as u32), Utf16Pos { line: 1, character: 3 });
        assert_eq!(idx.line_col(text, x as u32), LineCol { line: 2, column: 3 });
        assert_eq!(idx.offset_of_utf16(text, Utf16Pos { line: 1, character: 3 }), x);
        assert_eq!(idx.offset_of_utf16(text, Utf16Pos { line: 1, character: 2 }), x, "inside the surrogate pair: after the character");
        assert_eq!(idx.offset_of_utf16(text, Utf16Pos { line: 1, character: 1 }), 5);
        assert_eq!(idx.offset_of_utf16(text, Utf16Pos { line: 1, character: 99 }), x + 1);
        assert_eq!(idx.offset_of_utf16(text, Utf16Pos { line: 9, character: 0 }), text.len());
    }

    /// Counts the slow way, for the property test.
    fn naive(text: &str, at: usize) -> (LineCol, Utf16Pos) {
        let before = &text[..at];
        let line = before.matches('\n').count();
        let col = before.rfind('\n').map_or(before, |i| &before[i + 1..]);
        (
            LineCol { line: line as u32 + 1, column: col.chars().count() as u32 + 1 },
            Utf16Pos { line: line as u32, character: col.encode_utf16().count() as u32 },
        )
    }

    proptest::proptest! {
        #[test]
        fn conversions_agree_with_counting(text in "(a|é|𝄞|\n|\r| |x){0,40}") {
            let idx = LineIndex::new(&text);
            for (at, _) in text.char_indices().chain(std::iter::once((text.len(), ' '))) {
                let (lc, u) = naive(&text, at);
                proptest::prop_assert_eq!(idx.line_col(&text, at as u32), lc);
                proptest::prop_assert_eq!(idx.utf16(&text, at as u32), u);
                proptest::prop_assert_eq!(idx.offset_of_utf16(&text, u), at);
            }
        }
    }
}
