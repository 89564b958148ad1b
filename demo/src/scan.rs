//! A hand-written reader for the demo trace shape, straight into a
//! [`DemoView`] that borrows its names from the text. It accepts a subset
//! of what the serde path accepts and gives the same demo for it; on
//! anything else (bad JSON, a wrong type, a missing or repeated field, a
//! lone surrogate, deep nesting) it gives up and the caller reads the text
//! again with serde, whose errors name the line, column and field. So the
//! fast path decides speed, never messages.

use super::view::{DemoView, Ix, PrimitiveView, SegmentView};
use std::borrow::Cow;

/// The demo in `text`, or `None` where the serde path must decide.
pub fn scan(text: &str) -> Option<DemoView<'_>> {
    let mut s = Scanner { text, b: text.as_bytes(), i: 0 };
    let v = s.demo()?;
    s.ws();
    (s.i == s.b.len()).then_some(v)
}

struct Scanner<'a> {
    text: &'a str,
    b: &'a [u8],
    i: usize,
}

/// `Some` when a field has not been read yet (serde refuses repeats).
fn once<T>(slot: &Option<T>) -> Option<()> {
    slot.is_none().then_some(())
}

/// Nesting allowed inside values of unknown fields (serde_json allows 128).
const MAX_DEPTH: u32 = 64;

impl<'a> Scanner<'a> {
    fn ws(&mut self) {
        while let Some(b' ' | b'\t' | b'\n' | b'\r') = self.b.get(self.i) {
            self.i += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.b.get(self.i).copied()
    }

    fn eat(&mut self, c: u8) -> Option<()> {
        (self.peek()? == c).then(|| self.i += 1)
    }

    /// `null`, consumed, if it comes next.
    fn null(&mut self) -> bool {
        self.ws();
        if self.b[self.i..].starts_with(b"null") {
            self.i += 4;
            return true;
        }
        false
    }

    fn string(&mut self) -> Option<Cow<'a, str>> {
        self.eat(b'"')?;
        let start = self.i;
        self.skip_plain();
        loop {
            match *self.b.get(self.i)? {
                b'"' => {
                    let s = &self.text[start..self.i];
                    self.i += 1;
                    return Some(Cow::Borrowed(s));
                }
                b'\\' => return self.escaped(start),
                c if c < 0x20 => return None,
                _ => self.i += 1,
            }
        }
    }

    /// Moves to the first byte that ends a plain run in a string (a quote,
    /// a backslash or a control character), eight bytes at a time.
    fn skip_plain(&mut self) {
        const ONES: u64 = 0x0101_0101_0101_0101;
        const HIGH: u64 = 0x8080_8080_8080_8080;
        // The lowest byte flagged is exact (borrows only run upwards).
        let below = |w: u64, n: u8| w.wrapping_sub(ONES * n as u64) & !w & HIGH;
        while let Some(chunk) = self.b.get(self.i..self.i + 8) {
            let mut bytes = [0u8; 8];
            bytes.copy_from_slice(chunk);
            let w = u64::from_le_bytes(bytes);
            let hits = below(w ^ (ONES * b'"' as u64), 1) | below(w ^ (ONES * b'\\' as u64), 1) | below(w, 0x20);
            if hits != 0 {
                self.i += hits.trailing_zeros() as usize / 8;
                return;
            }
            self.i += 8;
        }
    }

    /// The rest of a string that escapes a character, from `start`.
    fn escaped(&mut self, start: usize) -> Option<Cow<'a, str>> {
        let mut out = String::from(&self.text[start..self.i]);
        loop {
            let run = self.i;
            while let Some(&c) = self.b.get(self.i) {
                if c == b'"' || c == b'\\' || c < 0x20 {
                    break;
                }
                self.i += 1;
            }
            out.push_str(&self.text[run..self.i]);
            match *self.b.get(self.i)? {
                b'"' => {
                    self.i += 1;
                    return Some(Cow::Owned(out));
                }
                b'\\' => {
                    let c = *self.b.get(self.i + 1)?;
                    self.i += 2;
                    out.push(match c {
                        b'"' => '"',
                        b'\\' => '\\',
                        b'/' => '/',
                        b'b' => '\u{8}',
                        b'f' => '\u{c}',
                        b'n' => '\n',
                        b'r' => '\r',
                        b't' => '\t',
                        b'u' => {
                            let hex = self.text.get(self.i..self.i + 4)?;
                            if !hex.bytes().all(|h| h.is_ascii_hexdigit()) {
                                return None;
                            }
                            self.i += 4;
                            // Surrogates (pairs or lone) are left to serde.
                            char::from_u32(u32::from_str_radix(hex, 16).ok()?)?
                        }
                        _ => return None,
                    });
                }
                _ => return None,
            }
        }
    }

    /// A non-negative integer that fits in `u32`, written as serde_json
    /// reads one (no leading zeros, no fraction or exponent).
    fn u32(&mut self) -> Option<u32> {
        self.ws();
        let start = self.i;
        let mut n: u64 = 0;
        while let Some(&d @ b'0'..=b'9') = self.b.get(self.i) {
            n = n * 10 + (d - b'0') as u64;
            if n > u32::MAX as u64 {
                return None;
            }
            self.i += 1;
        }
        let len = self.i - start;
        if len == 0 || (len > 1 && self.b[start] == b'0') || matches!(self.b.get(self.i), Some(b'.' | b'e' | b'E')) {
            return None;
        }
        Some(n as u32)
    }

    /// Calls `f` on each key of an object, positioned at its value.
    fn object(&mut self, mut f: impl FnMut(&mut Self, Cow<'a, str>) -> Option<()>) -> Option<()> {
        self.eat(b'{')?;
        if self.peek()? == b'}' {
            self.i += 1;
            return Some(());
        }
        loop {
            let key = self.string()?;
            self.eat(b':')?;
            f(self, key)?;
            match self.peek()? {
                b',' => self.i += 1,
                b'}' => {
                    self.i += 1;
                    return Some(());
                }
                _ => return None,
            }
        }
    }

    /// Calls `f` on each element of an array.
    fn array(&mut self, mut f: impl FnMut(&mut Self) -> Option<()>) -> Option<()> {
        self.eat(b'[')?;
        if self.peek()? == b']' {
            self.i += 1;
            return Some(());
        }
        loop {
            f(self)?;
            match self.peek()? {
                b',' => self.i += 1,
                b']' => {
                    self.i += 1;
                    return Some(());
                }
                _ => return None,
            }
        }
    }

    /// Skips a value of a field the format does not know (serde ignores
    /// those), checking that it is valid JSON.
    fn skip(&mut self, depth: u32) -> Option<()> {
        if depth > MAX_DEPTH {
            return None;
        }
        match self.peek()? {
            b'"' => self.string().map(drop),
            b'{' => self.object(|s, _| s.skip(depth + 1)),
            b'[' => self.array(|s| s.skip(depth + 1)),
            b't' | b'f' | b'n' => {
                let rest = &self.b[self.i..];
                let n = [&b"true"[..], b"false", b"null"].iter().find(|w| rest.starts_with(w))?.len();
                self.i += n;
                Some(())
            }
            _ => self.number(),
        }
    }

    /// `-?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?`
    fn number(&mut self) -> Option<()> {
        let digits = |s: &mut Self| {
            let from = s.i;
            while s.b.get(s.i).is_some_and(u8::is_ascii_digit) {
                s.i += 1;
            }
            s.i - from
        };
        if self.b.get(self.i) == Some(&b'-') {
            self.i += 1;
        }
        let first = *self.b.get(self.i)?;
        let n = digits(self);
        if n == 0 || (first == b'0' && n > 1) {
            return None;
        }
        if self.b.get(self.i) == Some(&b'.') {
            self.i += 1;
            if digits(self) == 0 {
                return None;
            }
        }
        if let Some(b'e' | b'E') = self.b.get(self.i) {
            self.i += 1;
            if let Some(b'+' | b'-') = self.b.get(self.i) {
                self.i += 1;
            }
            if digits(self) == 0 {
                return None;
            }
        }
        Some(())
    }

    /// An array of strings into the arena.
    fn names(&mut self, v: &mut DemoView<'a>) -> Option<Ix> {
        let from = v.mark();
        self.array(|s| {
            let x = s.string()?;
            v.push(x);
            Some(())
        })?;
        Some(from..v.mark())
    }

    fn demo(&mut self) -> Option<DemoView<'a>> {
        let mut v = DemoView { strs: Vec::with_capacity(128), segments: Vec::with_capacity(16), primitives: Vec::with_capacity(64), ..DemoView::default() };
        // Fields seen, to refuse repeats as serde does.
        let (mut id, mut frames, mut objects, mut init, mut segments, mut top) = (false, false, false, false, false, false);
        let seen = |flag: &mut bool| (!std::mem::replace(flag, true)).then_some(());
        self.object(|s, key| {
            match &*key {
                "id" => {
                    seen(&mut id)?;
                    v.id = s.string()?;
                }
                "frames" => {
                    seen(&mut frames)?;
                    v.frames = s.u32()?;
                }
                "objects" => {
                    seen(&mut objects)?;
                    if !s.null() {
                        let from = v.mark();
                        s.object(|s, name| {
                            let ty = s.string()?;
                            v.push(name);
                            v.push(ty);
                            Some(())
                        })?;
                        v.close_objects(from);
                    }
                }
                "init" => {
                    seen(&mut init)?;
                    v.init = s.names(&mut v)?;
                }
                "segments" => {
                    seen(&mut segments)?;
                    s.array(|s| s.segment(&mut v))?;
                }
                "primitives" => {
                    seen(&mut top)?;
                    let from = v.primitives.len() as u32;
                    s.array(|s| s.primitive(&mut v))?;
                    v.top = from..v.primitives.len() as u32;
                }
                _ => s.skip(0)?,
            }
            Some(())
        })?;
        (id && frames && segments).then_some(v)
    }

    fn segment(&mut self, v: &mut DemoView<'a>) -> Option<()> {
        let (mut behavior, mut args, mut start, mut end, mut language, mut prims) = (None, None, None, None, None, None);
        self.object(|s, key| {
            match &*key {
                "behavior" => {
                    once(&behavior)?;
                    let b = s.string()?;
                    behavior = Some(v.push(b));
                }
                "args" => {
                    once(&args)?;
                    args = Some(s.names(v)?);
                }
                "start" => {
                    once(&start)?;
                    start = Some(s.u32()?);
                }
                "end" => {
                    once(&end)?;
                    end = Some(s.u32()?);
                }
                "language" => {
                    once(&language)?;
                    language = Some(if s.null() {
                        None
                    } else {
                        let l = s.string()?;
                        Some(v.push(l))
                    });
                }
                "primitives" => {
                    once(&prims)?;
                    prims = Some(if s.null() {
                        None
                    } else {
                        let from = v.primitives.len() as u32;
                        s.array(|s| s.primitive(v))?;
                        Some(from..v.primitives.len() as u32)
                    });
                }
                _ => s.skip(0)?,
            }
            Some(())
        })?;
        let at = v.mark();
        // An unmapped segment (annotation only) has no behavior: an empty name.
        let behavior = match behavior {
            Some(b) => b,
            None => v.push(Cow::Borrowed("")),
        };
        v.segments.push(SegmentView {
            behavior,
            args: args.unwrap_or(at..at),
            start: start?,
            end: end?,
            language: language.flatten(),
            primitives: prims.flatten(),
        });
        Some(())
    }

    fn primitive(&mut self, v: &mut DemoView<'a>) -> Option<()> {
        let (mut name, mut args, mut start, mut end) = (None, None, None, None);
        self.object(|s, key| {
            match &*key {
                "name" => {
                    once(&name)?;
                    let n = s.string()?;
                    name = Some(v.push(n));
                }
                "args" => {
                    once(&args)?;
                    args = Some(s.names(v)?);
                }
                "start" => {
                    once(&start)?;
                    start = Some(s.u32()?);
                }
                "end" => {
                    once(&end)?;
                    end = Some(s.u32()?);
                }
                _ => s.skip(0)?,
            }
            Some(())
        })?;
        let at = v.mark();
        v.primitives.push(PrimitiveView { name: name?, args: args.unwrap_or(at..at), start: start?, end: end? });
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::scan;
    use crate::format::{parse_demo, parse_view, DemoTrace, PrimitiveCall, Segment};
    use proptest::prelude::*;
    use std::collections::BTreeMap;

    /// The fast path and the serde path agree on `text`: the same demo, or
    /// the same located error.
    fn agree(text: &str) {
        let fast = parse_view(text).map(|v| v.to_trace());
        assert_eq!(fast, parse_demo(text), "on {text:?}");
        if let Some(v) = scan(text) {
            assert_eq!(Ok(v.to_trace()), serde_json::from_str::<DemoTrace>(text).map_err(|e| e.to_string()), "the scanner accepted {text:?}");
        }
    }

    fn name() -> impl Strategy<Value = String> {
        prop_oneof![
            8 => "[a-z][a-z0-9-]{0,8}",
            1 => "[a-zA-Z \"\\\\/\u{8}\u{c}\n\r\t\u{1}\u{7f}é☃\u{1F600}]{0,6}",
        ]
    }

    fn prim() -> impl Strategy<Value = PrimitiveCall> {
        (name(), prop::collection::vec(name(), 0..3), 0u32..40, 0u32..40).prop_map(|(name, args, start, end)| PrimitiveCall { name, args, start, end })
    }

    fn demo() -> impl Strategy<Value = DemoTrace> {
        // Unmapped segments (no behavior, no args) are a fifth of them.
        let behavior = prop_oneof![4 => name(), 1 => Just(String::new())];
        let segment = (
            behavior,
            prop::collection::vec(name(), 0..3),
            0u32..40,
            0u32..40,
            prop::option::of(name()),
            prop::option::of(prop::collection::vec(prim(), 0..3)),
        )
            .prop_map(|(behavior, args, start, end, language, primitives)| Segment {
                behavior,
                args,
                start,
                end,
                language,
                primitives,
                ..Segment::default()
            });
        (
            name(),
            0u32..50,
            prop::option::of(prop::collection::btree_map(name(), name(), 0..4)),
            prop::collection::vec(name(), 0..3),
            prop::collection::vec(segment, 0..4),
            prop::collection::vec(prim(), 0..2),
        )
            .prop_map(|(id, frames, objects, init, segments, primitives)| DemoTrace { id, frames, objects, init, segments, primitives })
    }

    /// Pieces a broken or unusual demo file might contain.
    const TOKENS: &[&str] = &[
        "\"",
        "\\",
        ",",
        ":",
        "{",
        "}",
        "[",
        "]",
        " ",
        "\n",
        "null",
        "true",
        "0",
        "01",
        "-1",
        "1.5",
        "1e3",
        "4294967296",
        "\"x\":1,",
        "\"extra\":{\"a\":[1,2.5e-3,null,\"\\u00e9\"]},",
        "\"frames\":3,",
        "\"id\":\"dup\",",
        "\"objects\":{\"b\":\"t\",\"a\":\"u\",\"b\":\"v\"},",
        "\"objects\":null,",
        "\"language\":null,",
        "\"primitives\":null,",
        "\"args\":null,",
        "\\u0041",
        "\\ud83d\\ude00",
        "\\ud800",
        "\\x",
        "\u{1}",
        "é",
    ];

    fn mutate(text: &str, edits: &[(usize, usize, usize)]) -> String {
        let mut s = text.to_string();
        for &(at, len, token) in edits {
            let mut at = at % (s.len() + 1);
            while !s.is_char_boundary(at) {
                at -= 1;
            }
            let mut end = (at + len % 4).min(s.len());
            while !s.is_char_boundary(end) {
                end += 1;
            }
            let t = if token % 3 == 0 { "" } else { TOKENS[token % TOKENS.len()] };
            s.replace_range(at..end, t);
        }
        s
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        #[test]
        fn the_scanner_reads_what_serde_writes(d in demo(), pretty in any::<bool>()) {
            let text = if pretty { serde_json::to_string_pretty(&d) } else { serde_json::to_string(&d) }.expect("serializes");
            let v = scan(&text).expect("the fast path reads a well-formed demo");
            prop_assert_eq!(v.to_trace(), d);
            agree(&text);
        }

        #[test]
        fn the_fast_path_agrees_with_serde_on_edited_demos(d in demo(), edits in prop::collection::vec((any::<usize>(), any::<usize>(), any::<usize>()), 1..4)) {
            let text = serde_json::to_string(&d).expect("serializes");
            agree(&mutate(&text, &edits));
        }
    }

    #[test]
    fn cases_where_the_two_paths_could_part() {
        for text in [
            r#"{"id":"d","frames":5,"segments":[],"objects":{"b":"t","a":"u","b":"v"}}"#,
            r#"{"id":"d","frames":5,"segments":[],"objects":{"a":"t","a":"u"}}"#,
            r#"{"id":"d","frames":5,"segments":[],"id":"e"}"#,
            r#"{"id":"d","frames":05,"segments":[]}"#,
            r#"{"id":"d","frames":5.0,"segments":[]}"#,
            r#"{"id":"d","frames":-0,"segments":[]}"#,
            r#"{"id":"d","frames":4294967295,"segments":[]}"#,
            r#"{"id":"d","frames":4294967296,"segments":[]}"#,
            r#"{"id":"d\ud83d\ude00","frames":5,"segments":[]}"#,
            r#"{"id":"d\ud800","frames":5,"segments":[]}"#,
            r#"{"id":"d","frames":5,"segments":[]} x"#,
            r#"{"id":"d","frames":5,"segments":[],}"#,
            r#"{"id":"d","frames":5,"segments":[{"behavior":"b","start":0,"end":1,"language":null,"primitives":null,"x":[{"y":-1.5E+3}]}]}"#,
            r#"{"id":"d","frames":5,"segments":[{"behavior":"b","start":0,"end":1,"args":null}]}"#,
            r#"{"id":"d","frames":5,"segments":[{"behavior":"b","start":0,"end":9}]}"#,
            r#"{"id":"d","frames":5,"segments":[],"init":null}"#,
            r#"{"id":"d","frames":5,"segments":[],"objects":null}"#,
            r#"{"id":"d","frames":5,"segments":[],"x":tru}"#,
            r#"{"id":"d","frames":5,"segments":[],"x":[1e999,-0.0e-0,123456789012345678901234567890,-1E+2,0.5,-0]}"#,
            r#"{"id":"d","frames":5,"segments":[],"x":[1.,.5,+1,-,1e,01]}"#,
            r#"{"id":"d","frames":5,"segments":[],"x":"\u00e9\ud83d\ude00","y":{"id":1,"id":2}}"#,
            "{\"id\":\"d\",\r\n\"frames\":5,\t\"segments\":[]}\r\n",
            r#"{"id":"d","frames":5,"segments":[],"x":[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]}"#,
            "\u{feff}{\"id\":\"d\",\"frames\":5,\"segments\":[]}",
            "{\"id\":\"a\tb\",\"frames\":5,\"segments\":[]}",
            "",
            "   ",
            "[\"d\",5]",
        ] {
            agree(text);
        }
    }

    #[test]
    fn a_quote_backslash_or_control_character_is_found_at_any_offset() {
        // The plain-run skip reads eight bytes at a time: put the special
        // byte at every position of strings around that width.
        for len in 0..20 {
            for at in 0..=len {
                for special in ["\\\"", "\\n", "\n", "\u{1f}", "\"", "é"] {
                    let id: String = (0..len).map(|i| if i == at { special.to_string() } else { "x".to_string() }).collect();
                    agree(&format!("{{\"id\":\"{id}\",\"frames\":5,\"segments\":[]}}"));
                }
            }
        }
    }

    #[test]
    fn objects_come_out_sorted_with_the_last_of_a_repeated_name() {
        let v = scan(r#"{"id":"d","frames":5,"segments":[],"objects":{"b":"t","a":"u","b":"v"}}"#).expect("accepted");
        let objects: BTreeMap<String, String> = [("a".into(), "u".into()), ("b".into(), "v".into())].into();
        assert_eq!(v.to_trace().objects, Some(objects));
    }
}
