//! `bladec validate DOMAIN PROBLEM PLAN [--format json] [--all-levels]`:
//! simulates an IPC plan with `bladec_planner::validate` (independent of
//! the planner) and says whether it reaches the goal, or why not.
//!
//! Exit codes: 0 valid; 1 invalid, or the domain/problem has errors; 2 an
//! unreadable file or a plan syntax error.

use super::{load, EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::files::Files;
use crate::{Format, Io};
use bladec_planner::validate::{self, Failure, Options, PlanStep, Report};
use std::path::Path;

pub fn run(domain: &Path, problem: &Path, plan: &Path, format: Format, all_levels: bool, io: &mut Io) -> u8 {
    // The plan first: a missing plan file is a usage error whatever the domain says.
    let mut plan_files = Files::new();
    let plan_text = match super::read(&mut plan_files, plan, io) {
        Ok(id) => plan_files.get(id).text.clone(),
        Err(code) => return code,
    };
    let steps = match validate::parse_plan(&plan_text) {
        Ok(s) => s,
        Err(e) => {
            let _ = writeln!(io.err, "error: {}:{}:{}: {}", plan.display(), e.line, e.column, e.message);
            return EXIT_USAGE;
        }
    };
    let loaded = match load::domain_and_problem(domain, problem, io) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let report = validate::validate(&loaded.domain, &loaded.problem, &steps, &Options { all_levels });
    match format {
        Format::Json => {
            let doc = json(&report, &steps);
            let _ = writeln!(io.out, "{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
        }
        Format::Human => human(&report, &steps, io),
    }
    if report.valid {
        EXIT_OK
    } else {
        EXIT_ERRORS
    }
}

fn at(step: usize, steps: &[PlanStep]) -> String {
    match steps.get(step.wrapping_sub(1)) {
        Some(s) => format!("step {step} (line {}) {}", s.line, s.text()),
        None => format!("step {step}"),
    }
}

fn human(report: &Report, steps: &[PlanStep], io: &mut Io) {
    let plural = |n: usize| if n == 1 { "" } else { "s" };
    match &report.failure {
        None => {
            let n = report.steps_executed;
            let _ = writeln!(io.out, "Plan valid: {n} step{}, cost {}", plural(n), report.cost);
        }
        Some(f) => {
            let _ = match f.step() {
                Some(k) => writeln!(io.out, "Plan invalid: {}: {}", at(k, steps), f.message()),
                None => writeln!(io.out, "Plan invalid: after {} step{}: {}", report.steps_executed, plural(report.steps_executed), f.message()),
            };
        }
    }
    for note in &report.level2_unmet {
        let _ = writeln!(io.out, "note: {}: {}; the runtime checks it before the step (`--all-levels` requires it)", at(note.step, steps), note.explanation);
    }
    for w in &report.warnings {
        let _ = writeln!(io.out, "warning: {w}");
    }
}

fn json(report: &Report, steps: &[PlanStep]) -> serde_json::Value {
    use serde_json::{json, Value};
    let failure = report.failure.as_ref().map(|f: &Failure| {
        let mut v = serde_json::to_value(f).unwrap_or(Value::Null);
        if let Value::Object(map) = &mut v {
            let step = f.step().and_then(|k| steps.get(k - 1));
            map.insert("step".into(), f.step().map_or(Value::Null, |k| json!(k)));
            map.insert("line".into(), step.map_or(Value::Null, |s| json!(s.line)));
            map.insert("action".into(), step.map_or(Value::Null, |s| json!(s.text())));
            map.insert("message".into(), json!(f.message()));
        }
        v
    });
    let level2: Vec<Value> = report
        .level2_unmet
        .iter()
        .map(|n| {
            let s = steps.get(n.step - 1);
            json!({
                "step": n.step,
                "line": s.map(|s| s.line),
                "action": s.map(|s| s.text()),
                "level": n.level,
                "unsatisfied": n.unsatisfied,
                "message": n.explanation,
            })
        })
        .collect();
    json!({
        "valid": report.valid,
        "steps": steps.len(),
        "steps_executed": report.steps_executed,
        "cost": report.cost,
        "failure": failure,
        "level2_unmet": level2,
        "warnings": report.warnings,
    })
}
