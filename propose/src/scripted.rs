//! A scripted OpenAI-compatible server for tests and cost measurements: a
//! real HTTP/1.1 server on a loopback port (one thread per connection)
//! that answers `POST /v1/chat/completions` from a list of rules, each
//! chosen by matching the request's messages (e.g. its `**Current Task:**
//! LABEL` line). Rules can also answer with an HTTP status (429 with
//! `Retry-After`, 5xx, 401), answer late (timeouts), or only a number of
//! times, so that every failure a real server shows can be played.
//!
//! Rules are written in code or read from files (`*.md` in a folder, in
//! name order), each a header of `key: value` lines, a line `---`, and the
//! answer text:
//!
//! ```text
//! when: **Current Task:** place_in_drawer
//! when: undeclared predicate `is-lifted`
//! times: 1
//! ---
//! <code name="mechanism"> ... </code>
//! ```
//!
//! Keys: `when` (a text every message taken together must contain; all of
//! them must), `status` (default 200), `retry-after`, `times`, `delay-ms`.
//! Of the rules that match and are not used up, the one with the most
//! `when` lines wins (the first on a tie). `usage` counts tokens by a
//! tokenizer-free estimate: one per four bytes of text, rounded up.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// One scripted reply.
#[derive(Clone, Debug, Default)]
pub struct Rule {
    pub when: Vec<String>,
    /// 200 answers `answer` as a chat completion; anything else answers
    /// `answer` as the body with that status.
    pub status: u16,
    pub answer: String,
    pub retry_after: Option<String>,
    /// Used at most this often.
    pub times: Option<u32>,
    pub delay: Duration,
    /// Different completions for a request that asks for several (`n`):
    /// choice k answers `samples[k % len]`; empty: every choice is `answer`.
    pub samples: Vec<String>,
    /// Where it was read from, for messages.
    pub source: String,
}

impl Rule {
    pub fn answer(when: &[&str], answer: &str) -> Self {
        Rule { when: when.iter().map(|s| s.to_string()).collect(), status: 200, answer: answer.to_string(), ..Rule::default() }
    }

    pub fn status(mut self, status: u16) -> Self {
        self.status = status;
        self
    }

    pub fn times(mut self, n: u32) -> Self {
        self.times = Some(n);
        self
    }

    pub fn retry_after(mut self, s: &str) -> Self {
        self.retry_after = Some(s.to_string());
        self
    }

    pub fn samples(mut self, answers: &[&str]) -> Self {
        self.samples = answers.iter().map(|a| a.to_string()).collect();
        self
    }

    pub fn delay(mut self, d: Duration) -> Self {
        self.delay = d;
        self
    }

    /// Parses the file format above; `source` names it in errors.
    pub fn parse(text: &str, source: &str) -> Result<Rule, String> {
        let mut rule = Rule { status: 200, source: source.to_string(), ..Rule::default() };
        let mut lines = text.split_inclusive('\n');
        let mut offset = 0;
        for (n, line) in lines.by_ref().enumerate() {
            offset += line.len();
            let l = line.trim_end_matches(['\n', '\r']);
            if l == "---" {
                rule.answer = text[offset..].to_string();
                return Ok(rule);
            }
            if l.trim().is_empty() {
                continue;
            }
            let Some((k, v)) = l.split_once(':') else { return Err(format!("{source}:{}: expected `key: value` or `---`, found `{l}`", n + 1)) };
            let v = v.trim();
            let bad = |what: &str| format!("{source}:{}: `{k}` needs {what}, found `{v}`", n + 1);
            match k.trim() {
                "when" => rule.when.push(v.to_string()),
                "status" => rule.status = v.parse().map_err(|_| bad("an HTTP status"))?,
                "retry-after" => rule.retry_after = Some(v.to_string()),
                "times" => rule.times = Some(v.parse().map_err(|_| bad("a count"))?),
                "delay-ms" => rule.delay = Duration::from_millis(v.parse().map_err(|_| bad("milliseconds"))?),
                other => return Err(format!("{source}:{}: unknown key `{other}` (when, status, retry-after, times, delay-ms)", n + 1)),
            }
        }
        Err(format!("{source}: no `---` line before the answer"))
    }

    /// The rules of every `*.md` file in `dir`, in name order.
    pub fn load_dir(dir: &Path) -> Result<Vec<Rule>, String> {
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .map_err(|e| format!("{}: {e}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "md"))
            .collect();
        files.sort();
        files
            .iter()
            .map(|f| {
                let text = std::fs::read_to_string(f).map_err(|e| format!("{}: {e}", f.display()))?;
                Rule::parse(&text, &f.display().to_string())
            })
            .collect()
    }
}

/// A request as the server saw it.
#[derive(Clone, Debug)]
pub struct Seen {
    pub path: String,
    pub body: serde_json::Value,
    pub authorization: Option<String>,
    /// The index of the rule that answered, if one did.
    pub rule: Option<usize>,
}

struct State {
    rules: Vec<Rule>,
    used: Vec<u32>,
    seen: Vec<Seen>,
    key: Option<String>,
}

/// A running server; stopped when dropped.
pub struct Server {
    addr: SocketAddr,
    state: Arc<Mutex<State>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    /// Starts on an ephemeral loopback port.
    pub fn start(rules: Vec<Rule>) -> std::io::Result<Server> {
        let listener = TcpListener::bind("127.0.0.1:0")?;
        let addr = listener.local_addr()?;
        let used = vec![0; rules.len()];
        let state = Arc::new(Mutex::new(State { rules, used, seen: Vec::new(), key: None }));
        let stop = Arc::new(AtomicBool::new(false));
        let (st, sp) = (state.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            for conn in listener.incoming() {
                if sp.load(Ordering::SeqCst) {
                    break;
                }
                let Ok(conn) = conn else { continue };
                let st = st.clone();
                std::thread::spawn(move || {
                    let _ = serve(conn, &st);
                });
            }
        });
        Ok(Server { addr, state, stop, thread: Some(thread) })
    }

    /// Requires `Authorization: Bearer KEY` (else 401).
    pub fn require_key(&self, key: &str) {
        if let Ok(mut s) = self.state.lock() {
            s.key = Some(key.to_string());
        }
    }

    /// The base URL to give a client: `http://127.0.0.1:PORT/v1`.
    pub fn base_url(&self) -> String {
        format!("http://{}/v1", self.addr)
    }

    /// Every request so far, in arrival order.
    pub fn seen(&self) -> Vec<Seen> {
        self.state.lock().map(|s| s.seen.clone()).unwrap_or_default()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake the accept loop so it sees the flag.
        let _ = TcpStream::connect(self.addr);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// All message contents of a request, one after another.
fn conversation(body: &serde_json::Value) -> String {
    let mut s = String::new();
    for m in body["messages"].as_array().into_iter().flatten() {
        s.push_str(m["content"].as_str().unwrap_or(""));
        s.push('\n');
    }
    s
}

fn tokens(chars: usize) -> u64 {
    chars.div_ceil(4) as u64
}

fn serve(conn: TcpStream, state: &Mutex<State>) -> std::io::Result<()> {
    conn.set_read_timeout(Some(Duration::from_secs(30)))?;
    let mut reader = BufReader::new(conn.try_clone()?);
    let mut line = String::new();
    reader.read_line(&mut line)?;
    let path = line.split_whitespace().nth(1).unwrap_or("").to_string();
    let (mut length, mut auth) = (0usize, None);
    loop {
        let mut h = String::new();
        if reader.read_line(&mut h)? == 0 || h.trim().is_empty() {
            break;
        }
        if let Some((k, v)) = h.split_once(':') {
            match k.trim().to_ascii_lowercase().as_str() {
                "content-length" => length = v.trim().parse().unwrap_or(0),
                "authorization" => auth = Some(v.trim().to_string()),
                _ => {}
            }
        }
    }
    let mut body = vec![0; length.min(64 << 20)];
    reader.read_exact(&mut body)?;
    let body: serde_json::Value = serde_json::from_slice(&body).unwrap_or(serde_json::Value::Null);
    let (status, text, retry_after, delay) = answer(state, &path, body, auth);
    std::thread::sleep(delay);
    let mut out = conn;
    let mut head = format!("HTTP/1.1 {status} {}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n", reason(status), text.len());
    if let Some(r) = retry_after {
        head.push_str(&format!("Retry-After: {r}\r\n"));
    }
    head.push_str("\r\n");
    // The client may have given up (a timeout test): a broken pipe is fine.
    let _ = out.write_all(head.as_bytes()).and_then(|_| out.write_all(text.as_bytes()));
    Ok(())
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        401 => "Unauthorized",
        403 => "Forbidden",
        404 => "Not Found",
        429 => "Too Many Requests",
        500 => "Internal Server Error",
        502 => "Bad Gateway",
        503 => "Service Unavailable",
        _ => "Status",
    }
}

/// (status, body, Retry-After, delay) for one request.
fn answer(state: &Mutex<State>, path: &str, body: serde_json::Value, auth: Option<String>) -> (u16, String, Option<String>, Duration) {
    let Ok(mut s) = state.lock() else { return (500, "{\"error\":\"poisoned\"}".into(), None, Duration::ZERO) };
    let error = |m: &str| serde_json::json!({"error": {"message": m}}).to_string();
    let mut seen = Seen { path: path.to_string(), body: body.clone(), authorization: auth.clone(), rule: None };
    if !path.ends_with("/chat/completions") {
        s.seen.push(seen);
        return (404, error("only /v1/chat/completions is served"), None, Duration::ZERO);
    }
    if let Some(k) = &s.key {
        if auth.as_deref() != Some(&format!("Bearer {k}")) {
            s.seen.push(seen);
            return (401, error("Incorrect API key provided"), None, Duration::ZERO);
        }
    }
    let text = conversation(&body);
    let mut best: Option<usize> = None;
    for (i, r) in s.rules.iter().enumerate() {
        let open = r.times.is_none_or(|t| s.used[i] < t);
        if open && r.when.iter().all(|w| text.contains(w.as_str())) && best.is_none_or(|b| s.rules[b].when.len() < r.when.len()) {
            best = Some(i);
        }
    }
    let Some(i) = best else {
        s.seen.push(seen);
        return (400, error("the scripted server has no answer for this request"), None, Duration::ZERO);
    };
    s.used[i] += 1;
    seen.rule = Some(i);
    s.seen.push(seen);
    let r = &s.rules[i];
    if r.status != 200 {
        return (r.status, r.answer.clone(), r.retry_after.clone(), r.delay);
    }
    let n = body["n"].as_u64().unwrap_or(1).clamp(1, 8) as usize;
    let answers: Vec<&str> = (0..n).map(|k| if r.samples.is_empty() { r.answer.as_str() } else { r.samples[k % r.samples.len()].as_str() }).collect();
    let choices: Vec<serde_json::Value> = answers
        .iter()
        .enumerate()
        .map(|(k, a)| serde_json::json!({"index": k, "message": {"role": "assistant", "content": a}, "finish_reason": "stop"}))
        .collect();
    let completion = serde_json::json!({
        "id": format!("scripted-{i}"),
        "object": "chat.completion",
        "model": body["model"],
        "choices": choices,
        "usage": {"prompt_tokens": tokens(text.len()), "completion_tokens": answers.iter().map(|a| tokens(a.len())).sum::<u64>()},
    });
    (200, completion.to_string(), r.retry_after.clone(), r.delay)
}
