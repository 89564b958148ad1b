//! The LSP base protocol (`Content-Length: N`, a blank line, N bytes of
//! JSON), read so that no input stops the server or exhausts its memory:
//!
//! - header lines may end in `\r\n` or a bare `\n`, and are read at most
//!   [`MAX_HEADER_LINE`] bytes at a time (a longer line keeps only its tail);
//! - a `Content-Length` above [`MAX_CONTENT_LENGTH`] is never allocated:
//!   the frame is answered with an error and its bytes are skipped as
//!   junk until the next header;
//! - a frame without `Content-Length`, a body that is not UTF-8 JSON (-32700,
//!   parse error) or not a JSON-RPC message (-32600, invalid request) is
//!   answered and reading goes on;
//! - after junk (a body shorter or longer than announced runs into the next
//!   frame) the reader resynchronises on the next `Content-Length:`, found
//!   even in the middle of a line.

use lsp_server::Message;
use serde_json::Value;
use std::io::BufRead;

/// The largest message body read, 64 MiB (a 5 MB document is a 5 MB `didOpen`).
pub const MAX_CONTENT_LENGTH: usize = 64 << 20;
/// Header lines are kept to this many bytes.
pub const MAX_HEADER_LINE: usize = 8 << 10;

/// JSON-RPC's "Parse error".
pub const PARSE_ERROR: i32 = -32700;
/// JSON-RPC's "Invalid Request".
pub const INVALID_REQUEST: i32 = -32600;

/// What one frame held.
#[derive(Debug)]
pub enum Frame {
    Message(Message),
    /// Not a message: answer `code` and `message`, with `id` if the frame
    /// had one (else `null`, as JSON-RPC says for unreadable requests).
    Bad {
        id: Value,
        code: i32,
        message: String,
    },
}

/// Reads one line (without its `\r\n` or `\n`); `None` at the end of the
/// input. A line longer than [`MAX_HEADER_LINE`] keeps its last bytes only,
/// which is where a header run into by junk is.
fn read_line(input: &mut dyn BufRead, line: &mut Vec<u8>) -> std::io::Result<Option<()>> {
    line.clear();
    let mut any = false;
    loop {
        let buf = match input.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if buf.is_empty() {
            return Ok(any.then_some(()));
        }
        any = true;
        let (take, done) = match buf.iter().position(|&b| b == b'\n') {
            Some(i) => (i, true),
            None => (buf.len(), false),
        };
        line.extend_from_slice(&buf[..take]);
        if line.len() > MAX_HEADER_LINE {
            line.drain(..line.len() - 64);
        }
        input.consume(if done { take + 1 } else { take });
        if done {
            if line.last() == Some(&b'\r') {
                line.pop();
            }
            return Ok(Some(()));
        }
    }
}

/// Where `content-length:` (any case) starts in `line`.
fn find_length_header(line: &[u8]) -> Option<usize> {
    const NAME: &[u8] = b"content-length:";
    line.windows(NAME.len()).position(|w| w.eq_ignore_ascii_case(NAME))
}

/// Reads the next frame; `None` at the end of the input (also when it ends
/// inside a frame: the client is gone).
pub fn read(input: &mut dyn BufRead) -> std::io::Result<Option<Frame>> {
    let mut line = Vec::new();
    let mut length: Option<Result<usize, String>> = None;
    let mut headers = 0usize;
    loop {
        if read_line(input, &mut line)?.is_none() {
            return Ok(None);
        }
        if line.is_empty() {
            if headers == 0 {
                // Stray blank lines between frames.
                continue;
            }
            break;
        }
        headers += 1;
        if let Some(at) = find_length_header(&line) {
            // Junk before the header (the end of a body that overran) is dropped.
            let value = String::from_utf8_lossy(&line[at + "content-length:".len()..]).trim().to_string();
            length = Some(match value.parse::<u64>() {
                Ok(n) if n <= MAX_CONTENT_LENGTH as u64 => Ok(n as usize),
                Ok(n) => Err(format!("Content-Length {n} is above the limit of {} MiB; the message is skipped", MAX_CONTENT_LENGTH >> 20)),
                Err(_) => Err(format!("Content-Length `{value}` is not a number")),
            });
        }
    }
    let n = match length {
        Some(Ok(n)) => n,
        Some(Err(why)) => return Ok(Some(Frame::Bad { id: Value::Null, code: INVALID_REQUEST, message: why })),
        None => {
            return Ok(Some(Frame::Bad { id: Value::Null, code: PARSE_ERROR, message: "a message without a Content-Length header".into() }));
        }
    };
    let mut body = vec![0u8; n];
    if let Err(e) = input.read_exact(&mut body) {
        return if e.kind() == std::io::ErrorKind::UnexpectedEof { Ok(None) } else { Err(e) };
    }
    let value: Value = match serde_json::from_slice(&body) {
        Ok(v) => v,
        Err(e) => {
            let what = if std::str::from_utf8(&body).is_err() { "the message is not UTF-8" } else { "the message is not valid JSON" };
            return Ok(Some(Frame::Bad { id: Value::Null, code: PARSE_ERROR, message: format!("{what}: {e}") }));
        }
    };
    let id = value.get("id").cloned().unwrap_or(Value::Null);
    // A request or notification has a method; a response has an id and a result or an error.
    let shaped = value.get("method").is_some() || (value.get("id").is_some() && (value.get("result").is_some() || value.get("error").is_some()));
    if !shaped {
        return Ok(Some(Frame::Bad {
            id,
            code: INVALID_REQUEST,
            message: "not a JSON-RPC request, notification or response: no `method`, `result` or `error`".into(),
        }));
    }
    Ok(Some(match serde_json::from_value::<Message>(value) {
        Ok(m) => Frame::Message(m),
        Err(e) => Frame::Bad { id, code: INVALID_REQUEST, message: format!("not a JSON-RPC request, notification or response: {e}") },
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(body: &str) -> String {
        format!("Content-Length: {}\r\n\r\n{body}", body.len())
    }

    const PING: &str = r#"{"jsonrpc":"2.0","id":7,"method":"ping"}"#;

    fn all(input: impl AsRef<[u8]>) -> Vec<Frame> {
        let mut r = std::io::BufReader::new(input.as_ref());
        std::iter::from_fn(|| read(&mut r).ok().flatten()).collect()
    }

    fn is_ping(f: &Frame) -> bool {
        matches!(f, Frame::Message(Message::Request(r)) if r.method == "ping")
    }

    #[test]
    fn good_frames_with_crlf_or_lf_headers() {
        let lf = format!("Content-Length: {}\n\n{PING}", PING.len());
        let frames = all(&(frame(PING) + &lf + "\r\n" + &frame(PING)));
        assert_eq!(frames.len(), 3, "{frames:?}");
        assert!(frames.iter().all(is_ping));
    }

    #[test]
    fn bad_frames_are_answered_and_reading_resynchronises() {
        let cases = [
            // Invalid JSON, then a good frame.
            frame("{not json") + &frame(PING),
            // No Content-Length: the body runs into the next header.
            format!("Content-Type: x\r\n\r\n{PING}") + &frame(PING),
            // A body shorter than announced swallows part of the next frame.
            format!("Content-Length: {}\r\n\r\n{PING}", PING.len() + 20) + &frame(PING) + &frame(PING),
            // A huge Content-Length is not allocated.
            format!("Content-Length: 100000000000\r\n\r\n{PING}") + &frame(PING),
            // Valid JSON that is no message.
            frame(r#"{"id": 3, "hello": 1}"#) + &frame(PING),
        ];
        for input in cases {
            let frames = all(&input);
            assert!(frames.iter().any(|f| matches!(f, Frame::Bad { .. })), "{input:?}: {frames:?}");
            assert!(frames.last().is_some_and(is_ping), "{input:?} resynchronises: {frames:?}");
        }
        // Invalid UTF-8.
        let mut bytes = b"Content-Length: 3\r\n\r\n\xff\xfe\xfd".to_vec();
        bytes.extend_from_slice(frame(PING).as_bytes());
        let frames = all(&bytes);
        assert!(matches!(&frames[..], [Frame::Bad { code: PARSE_ERROR, message, .. }, f] if message.contains("not UTF-8") && is_ping(f)), "{frames:?}");
        let frames = all(frame(r#"{"id": 3, "hello": 1}"#));
        assert!(matches!(&frames[..], [Frame::Bad { id, code: INVALID_REQUEST, .. }] if *id == serde_json::json!(3)), "{frames:?}");
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_and_a_good_frame_after_them_is_read(junk in proptest::collection::vec(proptest::num::u8::ANY, 0..300)) {
            let mut input = junk.clone();
            input.extend_from_slice(b"\r\n\r\n");
            input.extend_from_slice(frame(PING).as_bytes());
            let mut r = std::io::BufReader::new(&input[..]);
            let mut last = None;
            while let Ok(Some(f)) = read(&mut r) {
                last = Some(f);
            }
            // Junk may hold a Content-Length that eats the frame; otherwise the frame is read.
            if find_length_header(&junk).is_none() {
                proptest::prop_assert!(last.as_ref().is_some_and(is_ping), "{:?}", last);
            }
        }
    }
}
