//! `bladec plan --time-limit/--memory-limit` on the built binary (a process
//! of its own, so that its peak memory is its own): limits stop grounding
//! as well as search, the phase is named, the memory limit bounds the
//! process's peak, and bad limit values are clap errors, never panics.
//! No test asserts on wall-clock times.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

/// A domain whose one 4-ary behavior has no precondition: with 50 objects
/// it has 6.25 million bindings, so grounding alone takes seconds and
/// gigabytes.
fn wide_task(name: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("bladec-limits-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let domain = "(define (domain wide) (:requirements :strips)
      (:predicates (done ?a ?b ?c ?d))
      (:action mark :parameters (?a ?b ?c ?d) :precondition (and) :effect (done ?a ?b ?c ?d)))";
    let objects: Vec<String> = (1..=50).map(|i| format!("o{i}")).collect();
    let problem = format!("(define (problem wide-50) (:domain wide) (:objects {}) (:init) (:goal (done o1 o2 o3 o4)))", objects.join(" "));
    let (d, p) = (dir.join("domain.pddl"), dir.join("problem.pddl"));
    std::fs::write(&d, domain).expect("write");
    std::fs::write(&p, problem).expect("write");
    (d, p)
}

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn bladec(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_bladec")).args(args).output().expect("the binary runs");
    Run { code: out.status.code(), stdout: String::from_utf8_lossy(&out.stdout).into_owned(), stderr: String::from_utf8_lossy(&out.stderr).into_owned() }
}

fn json(r: &Run) -> Value {
    serde_json::from_str(&r.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {}\n{}", r.stdout, r.stderr))
}

#[test]
fn the_time_limit_stops_grounding_and_names_it() {
    let (d, p) = wide_task("time");
    let (d, p) = (d.display().to_string(), p.display().to_string());
    let r = bladec(&["plan", &d, &p, "--time-limit", "0.5"]);
    assert_eq!(r.code, Some(4), "{}", r.stderr);
    assert!(r.stderr.contains("no plan found: the time limit (0.5 s) was reached during grounding"), "{}", r.stderr);
    assert!(r.stdout.is_empty(), "no plan is printed: {}", r.stdout);
    let r = bladec(&["plan", &d, &p, "--time-limit", "0.5", "--format", "json"]);
    assert_eq!(r.code, Some(4), "{}", r.stderr);
    let v = json(&r);
    assert_eq!(v["status"], "time-limit");
    assert_eq!(v["limit"]["kind"], "time");
    assert_eq!(v["limit"]["phase"], "grounding");
}

#[test]
fn the_memory_limit_bounds_the_peak_of_the_process() {
    let (d, p) = wide_task("memory");
    let (d, p) = (d.display().to_string(), p.display().to_string());
    let limit = 100.0;
    let r = bladec(&["plan", &d, &p, "--memory-limit", "100", "--format", "json"]);
    assert_eq!(r.code, Some(5), "{}", r.stderr);
    let v = json(&r);
    assert_eq!(v["status"], "memory-limit");
    assert_eq!(v["limit"]["phase"], "grounding");
    let peak = v["stats"]["peak_rss_mb"].as_f64().expect("peak memory is reported");
    // The limit is checked every few milliseconds, so one growth step of a
    // table may pass it; without the check grounding takes gigabytes.
    assert!(peak < 2.0 * limit, "peak {peak} MiB against a limit of {limit} MiB");
    let r = bladec(&["plan", &d, &p, "--memory-limit", "48"]);
    assert_eq!(r.code, Some(5));
    assert!(r.stderr.contains("no plan found: the memory limit (48 MiB of peak resident memory) was reached during grounding"), "{}", r.stderr);
}

#[test]
fn bad_limit_values_are_usage_errors() {
    let (d, p) = wide_task("values");
    let (d, p) = (d.display().to_string(), p.display().to_string());
    for (flag, value, says) in [
        ("--time-limit", "-1", "more than 0"),
        ("--time-limit", "0", "more than 0"),
        ("--time-limit", "nan", "more than 0"),
        ("--time-limit", "inf", "more than 0"),
        ("--time-limit", "1e300", "at most"),
        ("--time-limit", "soon", "not a number of seconds"),
        ("--memory-limit", "0", "from 1 to"),
        ("--memory-limit", "-5", "not a whole number"),
        ("--memory-limit", "1e300", "not a whole number"),
        ("--memory-limit", "99999999999999999999", "not a whole number"),
        ("--memory-limit", "999999999", "from 1 to"),
    ] {
        let arg = format!("{flag}={value}");
        let r = bladec(&["plan", &d, &p, &arg]);
        assert_eq!(r.code, Some(2), "{flag} {value}: {}", r.stderr);
        assert!(r.stderr.contains(says) && r.stderr.contains(flag), "{flag} {value}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    }
}
