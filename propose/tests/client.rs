//! The client against a real HTTP server on loopback (the scripted one):
//! answers, 429 with Retry-After, 5xx, timeouts, a refused key, offline
//! with and without a cache hit, and the cache itself.

use bladec_propose::cache::{MemoryStore, Store};
use bladec_propose::scripted::{Rule, Server};
use bladec_propose::{Client, Config, LlmError, Message};
use std::time::Duration;

const ANSWER: &str = "<code name=\"mechanism\">(:action a :parameters () :effect (and))</code>";

fn config(server: &Server) -> Config {
    let mut c = Config::new(&server.base_url(), "scripted");
    c.api_key = None;
    c.backoff = Duration::from_millis(5);
    c.timeout = Duration::from_secs(5);
    c
}

fn ask(client: &mut Client) -> Result<bladec_propose::Exchange, LlmError> {
    client.complete("test", &[Message::system("s"), Message::user("**Current Task:** open_drawer")])
}

#[test]
fn an_answer_carries_usage_and_is_cached() {
    let server = Server::start(vec![Rule::answer(&["**Current Task:** open_drawer"], ANSWER)]).expect("server");
    let store = MemoryStore::default();
    let mut client = Client::new(config(&server), &store);
    let ex = ask(&mut client).expect("answered");
    assert_eq!(ex.answers, [ANSWER]);
    assert!(!ex.cached && ex.attempts == 1);
    let usage = ex.usage.expect("the server's usage");
    assert_eq!(usage.completion_tokens, ANSWER.len().div_ceil(4) as u64);
    // The same request again comes from the cache: the server sees one.
    let again = ask(&mut client).expect("cached");
    assert!(again.cached && again.attempts == 0 && again.answers == ex.answers && again.key == ex.key);
    assert_eq!(server.seen().len(), 1);
    assert!(store.get(&ex.key).is_some());
    // The request is what the API expects.
    let body = &server.seen()[0].body;
    assert_eq!((body["model"].as_str(), body["n"].as_u64(), body["seed"].as_u64()), (Some("scripted"), Some(1), Some(0)));
    assert_eq!(body["messages"][1]["role"], "user");
}

#[test]
fn a_429_waits_as_retry_after_says_and_5xx_are_retried() {
    let rules = vec![
        // The most specific rule that is not used up answers first.
        Rule::answer(&["open_drawer", "system", "**Current"], "{\"error\":\"slow down\"}").status(429).retry_after("0.2").times(1),
        Rule::answer(&["open_drawer", "system"], "{\"error\":\"down\"}").status(503).times(2),
        Rule::answer(&[], ANSWER),
    ];
    let server = Server::start(rules).expect("server");
    let store = MemoryStore::default();
    let mut client = Client::new(config(&server), &store);
    let ex = client.complete("t", &[Message::system("system"), Message::user("**Current Task:** open_drawer")]).expect("answered in the end");
    assert_eq!(ex.attempts, 4, "429, 503, 503, then the answer");
    assert_eq!(ex.waits_ms[0], 200, "the first wait is the server's Retry-After");
    assert_eq!(ex.waits_ms.len(), 3);
    let rules: Vec<Option<usize>> = server.seen().iter().map(|s| s.rule).collect();
    assert_eq!(rules, [Some(0), Some(1), Some(1), Some(2)]);
}

#[test]
fn retries_run_out_on_a_server_that_keeps_failing() {
    let server = Server::start(vec![Rule::answer(&[], "{\"error\":\"overloaded\"}").status(500)]).expect("server");
    let store = MemoryStore::default();
    let mut c = config(&server);
    c.retries = 2;
    let mut client = Client::new(c, &store);
    match ask(&mut client) {
        Err(LlmError::GaveUp { attempts, last }) => {
            assert_eq!(attempts, 3);
            assert!(last.contains("HTTP 500") && last.contains("overloaded"), "{last}");
        }
        other => panic!("expected to give up: {other:?}"),
    }
    assert_eq!(server.seen().len(), 3);
}

#[test]
fn a_slow_server_times_out_and_is_retried() {
    let rules = vec![Rule::answer(&[], ANSWER).delay(Duration::from_millis(1500)).times(1), Rule::answer(&[], ANSWER)];
    let server = Server::start(rules).expect("server");
    let store = MemoryStore::default();
    let mut c = config(&server);
    c.timeout = Duration::from_millis(300);
    let mut client = Client::new(c, &store);
    let ex = ask(&mut client).expect("the second attempt answers at once");
    assert_eq!(ex.attempts, 2);
    let mut c = config(&server);
    c.timeout = Duration::from_millis(300);
    c.retries = 0;
    let server2 = Server::start(vec![Rule::answer(&[], ANSWER).delay(Duration::from_millis(1500))]).expect("server");
    c.base_url = server2.base_url();
    let mut client = Client::new(c, &store);
    match client.complete("t", &[Message::user("another request")]) {
        Err(LlmError::GaveUp { attempts: 1, last }) => assert!(last.contains("timed out"), "{last}"),
        other => panic!("expected a timeout: {other:?}"),
    }
}

#[test]
fn a_refused_key_fails_at_once_with_a_clear_error() {
    let server = Server::start(vec![Rule::answer(&[], ANSWER)]).expect("server");
    server.require_key("sk-right");
    let store = MemoryStore::default();
    let mut c = config(&server);
    c.api_key = Some("sk-wrong".into());
    let mut client = Client::new(c, &store);
    let e = ask(&mut client).expect_err("refused");
    assert!(matches!(e, LlmError::Refused { status: 401, .. }), "{e:?}");
    assert!(e.to_string().contains("BLADEC_LLM_API_KEY"), "{e}");
    assert_eq!(server.seen().len(), 1, "a refused key is not retried");
    let mut c = config(&server);
    c.api_key = Some("sk-right".into());
    let mut client = Client::new(c, &store);
    assert!(ask(&mut client).is_ok());
    assert_eq!(server.seen()[1].authorization.as_deref(), Some("Bearer sk-right"));
}

#[test]
fn offline_answers_from_the_cache_or_fails_without_calling() {
    let server = Server::start(vec![Rule::answer(&[], ANSWER)]).expect("server");
    let store = MemoryStore::default();
    let mut c = config(&server);
    c.offline = true;
    let mut client = Client::new(c.clone(), &store);
    assert!(matches!(ask(&mut client), Err(LlmError::Offline { .. })));
    assert!(server.seen().is_empty());
    let mut online = Client::new(config(&server), &store);
    ask(&mut online).expect("fills the cache");
    let mut client = Client::new(c, &store);
    assert!(ask(&mut client).expect("a hit").cached);
    assert_eq!(server.seen().len(), 1);
}

#[test]
fn a_bad_request_is_not_retried() {
    // The scripted server answers 400 when it has no rule for a request.
    let server = Server::start(vec![Rule::answer(&["never said"], ANSWER)]).expect("server");
    let store = MemoryStore::default();
    let mut client = Client::new(config(&server), &store);
    assert!(matches!(ask(&mut client), Err(LlmError::Rejected { status: 400, .. })));
    assert_eq!(server.seen().len(), 1);
}
