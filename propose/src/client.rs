//! A blocking client for OpenAI-compatible chat completions
//! (`POST {base}/chat/completions`), which vLLM, llama.cpp's server,
//! Ollama and hosted services speak. Timeouts per request; retries with
//! exponential backoff and jitter on timeouts, transport errors, 429 (its
//! `Retry-After` honoured) and 5xx; a refused key (401/403) fails at once
//! with a clear error. Every answer is cached by a hash of the request
//! ([`crate::cache`]); offline, a miss is an error instead of a call.
//! Each exchange records tokens (the server's `usage`), latency and
//! whether it came from the cache.

use crate::cache::{self, Store};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// The environment variable the API key is read from.
pub const KEY_VAR: &str = "BLADEC_LLM_API_KEY";

/// How to reach the model.
#[derive(Clone, Debug)]
pub struct Config {
    /// E.g. `http://127.0.0.1:8000/v1` (the path up to `/chat/completions`).
    pub base_url: String,
    pub model: String,
    pub api_key: Option<String>,
    pub temperature: f64,
    pub seed: Option<u64>,
    /// Completions asked per request (`n`); the first usable one is taken.
    pub samples: u32,
    pub timeout: Duration,
    /// Retries after the first attempt.
    pub retries: u32,
    /// The first backoff; doubled per retry, with jitter, capped by `max_wait`.
    pub backoff: Duration,
    pub max_wait: Duration,
    pub offline: bool,
}

impl Config {
    pub fn new(base_url: &str, model: &str) -> Self {
        Config {
            base_url: base_url.trim_end_matches('/').to_string(),
            model: model.to_string(),
            api_key: std::env::var(KEY_VAR).ok().filter(|k| !k.is_empty()),
            temperature: 0.0,
            seed: Some(0),
            samples: 1,
            timeout: Duration::from_secs(120),
            retries: 4,
            backoff: Duration::from_millis(500),
            max_wait: Duration::from_secs(60),
            offline: false,
        }
    }
}

/// `s` as a base URL: `http://` or `https://`, a host, no spaces, and not
/// the endpoint itself (the client adds `/chat/completions`). The error
/// says what was expected, with the fix where one is likely.
pub fn check_base_url(s: &str) -> Result<String, String> {
    let s = s.trim();
    let example = "such as http://127.0.0.1:8000/v1";
    let Some(rest) = s.strip_prefix("http://").or_else(|| s.strip_prefix("https://")) else {
        let hint = if s.contains("://") { String::new() } else { format!("; did you mean http://{s}?") };
        return Err(format!("`{s}` is not an http:// or https:// URL (expected the server's API root, {example}){hint}"));
    };
    if rest.split(['/', '?', '#']).next().is_none_or(|host| host.is_empty() || host.starts_with(':')) {
        return Err(format!("`{s}` names no host (expected the server's API root, {example})"));
    }
    if s.chars().any(char::is_whitespace) {
        return Err(format!("`{s}` contains a space (expected the server's API root, {example})"));
    }
    if let Some(root) = s.trim_end_matches('/').strip_suffix("/chat/completions") {
        return Err(format!("`{s}` is the endpoint; give its API root `{root}` (the client adds /chat/completions)"));
    }
    Ok(s.to_string())
}

/// A `Retry-After` value in seconds from `now`: delay-seconds (`120`), or
/// an HTTP date (`Wed, 21 Oct 2026 07:28:00 GMT`, RFC 9110's IMF-fixdate),
/// a date in the past being 0. `None` for anything else (the backoff
/// applies).
pub fn retry_after_seconds(v: &str, now: std::time::SystemTime) -> Option<f64> {
    let v = v.trim();
    if let Ok(s) = v.parse::<f64>() {
        return Some(s);
    }
    // `Day, DD Mon YYYY HH:MM:SS GMT`
    let rest = v.split_once(", ")?.1;
    let f: Vec<&str> = rest.split(' ').collect();
    let [day, month, year, time, "GMT"] = f[..] else { return None };
    const MONTHS: [&str; 12] = ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"];
    let m = MONTHS.iter().position(|x| *x == month)? as i64 + 1;
    let (d, y): (i64, i64) = (day.parse().ok()?, year.parse().ok()?);
    let hms: Vec<i64> = time.split(':').map(|x| x.parse().ok()).collect::<Option<_>>()?;
    let [hh, mm, ss] = hms[..] else { return None };
    if !(1..=31).contains(&d) || !(0..24).contains(&hh) || !(0..60).contains(&mm) || !(0..=60).contains(&ss) {
        return None;
    }
    // Days from the civil date (Howard Hinnant's algorithm).
    let (y2, m2) = if m <= 2 { (y - 1, m + 9) } else { (y, m - 3) };
    let era = y2.div_euclid(400);
    let yoe = y2 - era * 400;
    let doy = (153 * m2 + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    let at = days * 86_400 + hh * 3600 + mm * 60 + ss;
    let now = now.duration_since(std::time::UNIX_EPOCH).ok()?.as_secs_f64();
    Some((at as f64 - now).max(0.0))
}

/// One chat message.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Message {
    pub role: String,
    pub content: String,
}

impl Message {
    pub fn system(content: impl Into<String>) -> Self {
        Message { role: "system".into(), content: content.into() }
    }
    pub fn user(content: impl Into<String>) -> Self {
        Message { role: "user".into(), content: content.into() }
    }
    pub fn assistant(content: impl Into<String>) -> Self {
        Message { role: "assistant".into(), content: content.into() }
    }
}

/// Token counts as the server reported them (`usage`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Usage {
    #[serde(default)]
    pub prompt_tokens: u64,
    #[serde(default)]
    pub completion_tokens: u64,
}

/// What one request gave.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Exchange {
    /// What the request was for (`propose lift_block_table`, ...).
    pub purpose: String,
    /// The completions' texts, `samples` of them at most.
    #[serde(skip)]
    pub answers: Vec<String>,
    /// `None` when the server sent no `usage`.
    pub usage: Option<Usage>,
    pub latency_ms: u64,
    pub cached: bool,
    /// Attempts made (0 from the cache).
    pub attempts: u32,
    /// What the retries waited, in order (backoff or `Retry-After`).
    pub waits_ms: Vec<u64>,
    pub key: String,
}

/// Why no answer came.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LlmError {
    /// 401 or 403: the key is missing or refused.
    Refused { status: u16, body: String },
    /// `--offline` and the request is not in the cache.
    Offline { key: String },
    /// The retries are spent; the last failure.
    GaveUp { attempts: u32, last: String },
    /// Another 4xx: the request itself is wrong (model name, ...).
    Rejected { status: u16, body: String },
    /// A 200 whose body is not a chat completion.
    Malformed(String),
}

impl std::fmt::Display for LlmError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LlmError::Refused { status, body } => {
                write!(f, "the server refused the API key (HTTP {status}): {}; set {KEY_VAR} to a key this server accepts", short(body))
            }
            LlmError::Offline { key } => write!(f, "--offline, and this request is not in the cache (key {key}); run once online with --cache DIR"),
            LlmError::GaveUp { attempts, last } => write!(
                f,
                "no answer after {attempts} attempt{}; last: {last}; check that the server is up and --base-url is its API root (the part before /chat/completions)",
                if *attempts == 1 { "" } else { "s" }
            ),
            LlmError::Rejected { status, body } => write!(f, "the server rejected the request (HTTP {status}): {}", short(body)),
            LlmError::Malformed(m) => write!(f, "the server's answer is not a chat completion: {m}"),
        }
    }
}

fn short(s: &str) -> String {
    let s = s.trim();
    if s.chars().count() > 300 {
        format!("{}...", s.chars().take(300).collect::<String>())
    } else {
        s.to_string()
    }
}

/// A client with its cache.
pub struct Client<'s> {
    pub config: Config,
    agent: ureq::Agent,
    store: &'s dyn Store,
    jitter: u64,
}

/// The outcome of one attempt.
enum Attempt {
    Done(String),
    /// Worth retrying, after at least this long (`Retry-After`).
    Retry {
        why: String,
        after: Option<Duration>,
    },
    Fail(LlmError),
}

impl<'s> Client<'s> {
    pub fn new(config: Config, store: &'s dyn Store) -> Self {
        let agent = ureq::Agent::config_builder()
            .timeout_global(Some(config.timeout))
            .http_status_as_error(false)
            .tls_config(ureq::tls::TlsConfig::builder().provider(ureq::tls::TlsProvider::NativeTls).build())
            .build()
            .into();
        // The jitter only spreads retries; any seed will do.
        let jitter = Instant::now().elapsed().as_nanos() as u64 ^ 0x9E37_79B9_7F4A_7C15 ^ std::process::id() as u64;
        Client { config, agent, store, jitter }
    }

    /// The request body for `messages`, as sent and as hashed.
    pub fn request(&self, messages: &[Message]) -> serde_json::Value {
        let mut r = serde_json::json!({
            "model": self.config.model,
            "messages": messages,
            "temperature": self.config.temperature,
            "n": self.config.samples,
        });
        if let Some(seed) = self.config.seed {
            r["seed"] = seed.into();
        }
        r
    }

    /// Asks the model; the answer comes from the cache when it has one.
    pub fn complete(&mut self, purpose: &str, messages: &[Message]) -> Result<Exchange, LlmError> {
        let request = self.request(messages);
        let key = cache::key(&request);
        if let Some(hit) = self.store.get(&key) {
            if let Ok(mut ex) = parse_completion(&hit) {
                ex.purpose = purpose.to_string();
                ex.cached = true;
                ex.key = key;
                return Ok(ex);
            }
        }
        if self.config.offline {
            return Err(LlmError::Offline { key });
        }
        let url = format!("{}/chat/completions", self.config.base_url);
        let body = request.to_string();
        let started = Instant::now();
        let mut waits = Vec::new();
        let mut attempts = 0;
        let text = loop {
            attempts += 1;
            let why = match self.attempt(&url, &body) {
                Attempt::Done(text) => break text,
                Attempt::Fail(e) => return Err(e),
                Attempt::Retry { why, after } => (why, after),
            };
            if attempts > self.config.retries {
                return Err(LlmError::GaveUp { attempts, last: why.0 });
            }
            let wait = why.1.unwrap_or_else(|| self.backoff(attempts)).min(self.config.max_wait);
            waits.push(wait.as_millis() as u64);
            std::thread::sleep(wait);
        };
        let mut ex = parse_completion(&text).map_err(LlmError::Malformed)?;
        ex.purpose = purpose.to_string();
        ex.latency_ms = started.elapsed().as_millis() as u64;
        ex.attempts = attempts;
        ex.waits_ms = waits;
        ex.key = key.clone();
        // A cache that cannot be written costs reproducibility, not the run.
        let _ = self.store.put(&key, &text);
        Ok(ex)
    }

    fn attempt(&self, url: &str, body: &str) -> Attempt {
        let mut req = self.agent.post(url).header("Content-Type", "application/json");
        if let Some(k) = &self.config.api_key {
            req = req.header("Authorization", &format!("Bearer {k}"));
        }
        let mut resp = match req.send(body) {
            Ok(r) => r,
            Err(e) => return Attempt::Retry { why: transport(&e), after: None },
        };
        let status = resp.status().as_u16();
        let retry_after = resp.headers().get("retry-after").and_then(|v| v.to_str().ok()).and_then(|v| retry_after_seconds(v, std::time::SystemTime::now()));
        let text = match resp.body_mut().with_config().limit(64 << 20).read_to_string() {
            Ok(t) => t,
            Err(e) => return Attempt::Retry { why: format!("reading the answer: {}", transport(&e)), after: None },
        };
        match status {
            200..=299 => Attempt::Done(text),
            401 | 403 => Attempt::Fail(LlmError::Refused { status, body: text }),
            429 => Attempt::Retry {
                why: format!("HTTP 429 (rate limited): {}", short(&text)),
                after: retry_after.filter(|s| s.is_finite() && *s >= 0.0).map(Duration::from_secs_f64),
            },
            500..=599 => Attempt::Retry { why: format!("HTTP {status}: {}", short(&text)), after: None },
            _ => Attempt::Fail(LlmError::Rejected { status, body: text }),
        }
    }

    /// `backoff * 2^(attempt-1)`, times a jitter factor in [0.5, 1.5).
    fn backoff(&mut self, attempt: u32) -> Duration {
        self.jitter = self.jitter.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.jitter;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        let unit = ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64;
        let base = self.config.backoff.as_secs_f64() * 2f64.powi(attempt.saturating_sub(1).min(16) as i32);
        Duration::from_secs_f64(base * (0.5 + unit))
    }
}

fn transport(e: &ureq::Error) -> String {
    match e {
        ureq::Error::Timeout(t) => format!("timed out ({t})"),
        other => other.to_string(),
    }
}

/// The choices' texts and the usage of a chat-completion body.
fn parse_completion(text: &str) -> Result<Exchange, String> {
    #[derive(Deserialize)]
    struct Body {
        choices: Vec<Choice>,
        #[serde(default)]
        usage: Option<Usage>,
    }
    #[derive(Deserialize)]
    struct Choice {
        message: ChoiceMessage,
    }
    #[derive(Deserialize)]
    struct ChoiceMessage {
        #[serde(default)]
        content: Option<String>,
    }
    let body: Body = serde_json::from_str(text).map_err(|e| format!("{e} in {}", short(text)))?;
    if body.choices.is_empty() {
        return Err("no choices".into());
    }
    Ok(Exchange {
        purpose: String::new(),
        answers: body.choices.into_iter().map(|c| c.message.content.unwrap_or_default()).collect(),
        usage: body.usage,
        latency_ms: 0,
        cached: false,
        attempts: 0,
        waits_ms: Vec::new(),
        key: String::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::check_base_url;

    #[test]
    fn base_urls_are_checked_with_the_fix_in_the_message() {
        assert_eq!(check_base_url("http://127.0.0.1:8000/v1").as_deref(), Ok("http://127.0.0.1:8000/v1"));
        assert_eq!(check_base_url(" https://api.openai.com/v1 ").as_deref(), Ok("https://api.openai.com/v1"));
        let e = |s: &str| check_base_url(s).expect_err(s);
        assert!(e("localhost:8000/v1").contains("did you mean http://localhost:8000/v1?"), "{}", e("localhost:8000/v1"));
        assert!(e("ftp://host/v1").contains("not an http:// or https:// URL") && !e("ftp://host/v1").contains("did you mean"));
        assert!(e("http:///v1").contains("names no host"));
        assert!(e("http://:8000/v1").contains("names no host"));
        assert!(e("http://host/v 1").contains("contains a space"));
        assert!(e("http://host:8000/v1/chat/completions").contains("give its API root `http://host:8000/v1`"));
    }

    #[test]
    fn retry_after_is_seconds_or_an_http_date() {
        use super::retry_after_seconds;
        use std::time::{Duration, UNIX_EPOCH};
        // 2026-10-21 07:28:00 UTC is 1792567680 seconds after the epoch.
        let now = UNIX_EPOCH + Duration::from_secs(1_792_567_680 - 90);
        assert_eq!(retry_after_seconds(" 120 ", now), Some(120.0));
        assert_eq!(retry_after_seconds("Wed, 21 Oct 2026 07:28:00 GMT", now), Some(90.0));
        assert_eq!(retry_after_seconds("Sun, 06 Nov 1994 08:49:37 GMT", now), Some(0.0), "a date in the past");
        assert_eq!(retry_after_seconds("Thu, 29 Feb 2024 00:00:00 GMT", UNIX_EPOCH + Duration::from_secs(1_709_164_800)), Some(0.0));
        assert_eq!(retry_after_seconds("Thu, 29 Feb 2024 00:00:10 GMT", UNIX_EPOCH + Duration::from_secs(1_709_164_800)), Some(10.0));
        for bad in ["soon", "Wed, 21 Oct 2026 07:28:00 CET", "Wed, 32 Oct 2026 07:28:00 GMT", "Wed, 21 Foo 2026 07:28:00 GMT", "Wed, 21 Oct 2026 7:28 GMT", ""]
        {
            assert_eq!(retry_after_seconds(bad, now), None, "{bad}");
        }
    }
}
