//! Demo-verification findings inline: finding a domain's demos (the folder
//! `demos/` beside it, or `demos = "..."` in the nearest `bladec.toml`),
//! keeping them in the database as inputs (read again on save and on
//! watched-file events, never on a keystroke), and turning
//! `db::demo_findings` into one diagnostic per behavior the demos exercise:
//! a warning (W0100) when the behavior must be regenerated, information
//! (W0101) when some occurrences fail, a hint (W0101) when none do, with its error rate, the first contradicting literals
//! and links to the demo lines and to the literal.

use crate::config::{self, Config};
use crate::diagnostics::SOURCE;
use crate::lines::Lines;
use crate::world::{first_domain, Idx, World};
use bladec_demo::db::{self, DemoFile, DemoSet};
use bladec_demo::findings::{Example, Place};
use bladec_demo::verify::Value;
use bladec_grammar::Code;
use lsp_types::{Diagnostic, DiagnosticRelatedInformation, DiagnosticSeverity, Location, NumberOrString, Position, Url};
use salsa::Setter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Demos that do not fit the domain logged per answer, at most.
const MAX_LOGGED: usize = 20;
/// At most this many demo files per domain are read.
const MAX_FILES: usize = 10_000;
/// At most this many bytes of demos per domain are read: verification runs
/// on every edit of the domain, at about 1 ms per MiB of demos (CALVIN's,
/// release build), so this keeps an edit's answer interactive.
const MAX_BYTES: u64 = 8 << 20;

#[salsa::tracked]
fn demo_lines(db: &dyn salsa::Database, file: DemoFile) -> Arc<Lines> {
    Arc::new(Lines::new(file.text(db)))
}

/// The demos of one domain file.
pub struct Setup {
    pub set: DemoSet,
    /// Parallel to `set.files`.
    pub paths: Vec<PathBuf>,
}

/// What a (re)discovery has to tell: log lines, and the `bladec.toml` read
/// (with its text, for the positions of its problems).
#[derive(Default)]
pub struct Found {
    pub logs: Vec<String>,
    pub config: Option<(Config, String)>,
}

/// Demo files of `dir` (`bladec_demo::is_demo_file_name`), sorted (as `bladec verify DIR`).
fn demo_files_in(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut found: Vec<PathBuf> = entries.flatten().map(|e| e.path()).filter(|p| p.is_file() && bladec_demo::is_demo_file_name(p)).collect();
    found.sort();
    found
}

/// Finds (again) the demos of domain file `i` and loads them into the
/// database; `None` in the world when it has none.
pub fn discover(world: &mut World, i: Idx) -> Found {
    let mut found = Found::default();
    let Some(path) = world.files[i].uri.to_file_path().ok() else {
        world.demos.insert(i, None);
        return found;
    };
    let dir = path.parent().unwrap_or(Path::new("/")).to_path_buf();
    let cfg =
        config::find(&dir).and_then(|p| match crate::server::read_regular(&p, 1 << 20).and_then(|b| String::from_utf8(b).map_err(std::io::Error::other)) {
            Ok(text) => Some((config::parse(&p, &text), text)),
            Err(e) => {
                found.logs.push(format!("bladec: cannot read {}: {e}", p.display()));
                None
            }
        });
    let source = cfg.as_ref().and_then(|(c, _)| c.demos.clone()).or_else(|| Some(dir.join("demos")).filter(|d| d.is_dir()));
    found.config.clone_from(&cfg);
    let Some(source) = source else {
        world.demos.insert(i, None);
        return found;
    };
    let mut listed = if source.is_dir() { demo_files_in(&source) } else { vec![source.clone()] };
    if listed.len() > MAX_FILES {
        found.logs.push(format!(
            "bladec: {} holds {} demo files; only the first {MAX_FILES} are verified in the editor (`bladec verify` takes them all)",
            source.display(),
            listed.len()
        ));
        listed.truncate(MAX_FILES);
    }
    let (mut files, mut paths, mut bytes) = (Vec::new(), Vec::new(), 0u64);
    for p in listed {
        let size = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        let jsonl = p.extension().is_some_and(|x| x == "jsonl");
        if bytes + size > MAX_BYTES && !(jsonl && bytes < MAX_BYTES) {
            found.logs.push(format!(
                "bladec: demos past {} MiB are not verified in the editor, from {} on (`bladec verify` takes them all)",
                MAX_BYTES >> 20,
                p.display()
            ));
            break;
        }
        // At most what is left of the budget, plus one record's worth for a JSONL cut.
        let text = match crate::server::read_regular(&p, MAX_BYTES).map(String::from_utf8) {
            Ok(Ok(t)) => t,
            Ok(Err(_)) => {
                found.logs.push(format!("bladec: demo file {} is not UTF-8 text; skipped", p.display()));
                continue;
            }
            Err(e) => {
                found.logs.push(format!("bladec: cannot read demo file {}: {e}", p.display()));
                continue;
            }
        };
        // A JSONL file past the budget is verified up to its last whole
        // record within it.
        let mut text = text;
        if bytes + text.len() as u64 > MAX_BYTES {
            let room = (MAX_BYTES - bytes) as usize;
            let cut = text.as_bytes()[..room.min(text.len())].iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            found.logs.push(format!(
                "bladec: only the first {} lines of {} are verified in the editor (the demos past {} MiB; `bladec verify` takes them all)",
                text[..cut].matches('\n').count(),
                p.display(),
                MAX_BYTES >> 20
            ));
            text.truncate(cut);
        }
        bytes += text.len() as u64;
        let key = p.display().to_string();
        let file = match world.demo_files.get(&p) {
            Some(&f) => {
                if f.text(&world.db) != &text {
                    f.set_text(&mut world.db).to(text);
                }
                f
            }
            None => {
                let f = DemoFile::new(&world.db, key, text);
                world.demo_files.insert(p.clone(), f);
                f
            }
        };
        files.push(file);
        paths.push(p);
    }
    let (threshold, primitives) = cfg.as_ref().map_or((config::DEFAULT_THRESHOLD, true), |(c, _)| (c.threshold, c.primitives));
    let set = match world.demos.get(&i) {
        Some(Some(old)) => {
            let set = old.set;
            if set.files(&world.db) != &files {
                set.set_files(&mut world.db).to(files.clone());
            }
            if set.threshold(&world.db) != threshold {
                set.set_threshold(&mut world.db).to(threshold);
            }
            if set.primitives(&world.db) != primitives {
                set.set_primitives(&mut world.db).to(primitives);
            }
            set
        }
        _ => {
            found.logs.push(format!(
                "bladec: {} is verified against {} demo file{} in {}",
                world.files[i].uri,
                files.len(),
                if files.len() == 1 { "" } else { "s" },
                source.display()
            ));
            DemoSet::new(&world.db, files, threshold, primitives)
        }
    };
    // Demos that do not parse are reported here, once per reading; those
    // that do not fit the domain depend on its text, so `diagnostics` does.
    for (k, &f) in set.files(&world.db).iter().enumerate() {
        for (_, r) in db::parse_demo_file(&world.db, f).iter() {
            if let Err(e) = r {
                let hint = e.hint.as_ref().map(|h| format!(" (help: {h})")).unwrap_or_default();
                let path = paths.get(k).map_or_else(String::new, |p: &PathBuf| p.display().to_string());
                let at = e.line.map_or(path.clone(), |l| format!("{path}:{l}"));
                found.logs.push(format!("bladec: demo {at}: {e}{hint}; skipped"));
            }
        }
    }
    world.demos.insert(i, Some(Setup { set, paths }));
    found
}

fn value(v: &Value) -> String {
    match v {
        Value::Bool(b) => b.to_string(),
        Value::Text(t) => t.clone(),
    }
}

/// Where the demo of `place` lies, at its `segment`-th segment when found.
fn demo_location(world: &World, setup: &Setup, place: Place, segment: u32) -> Option<Location> {
    let file = *setup.set.files(&world.db).get(place.file as usize)?;
    let uri = Url::from_file_path(setup.paths.get(place.file as usize)?).ok()?;
    let (text, lines) = (file.text(&world.db), demo_lines(&world.db, file));
    let line = place.line.unwrap_or(1).saturating_sub(1);
    let start = lines.offset(text, Position { line, character: 0 });
    let end = if place.line.is_some() { lines.offset(text, Position { line: line + 1, character: 0 }) } else { text.len() };
    // Segments are the only objects with a `"behavior"` key.
    let record = &text[start..end.max(start)];
    let mut keys = record.match_indices("\"behavior\"").filter(|(k, _)| record[k + 10..].trim_start().starts_with(':'));
    let at = keys.nth(segment as usize).map_or(start, |(k, _)| start + k);
    let range = lines.range(text, at as u32, (at + if at == start { 0 } else { 10 }) as u32);
    Some(Location { uri, range })
}

fn file_name(setup: &Setup, place: Place) -> String {
    let name = setup.paths.get(place.file as usize).and_then(|p| p.file_name()).map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    match place.line {
        Some(l) => format!("{name}:{l}"),
        None => name,
    }
}

fn example_text(setup: &Setup, e: &Example) -> String {
    let f = &e.finding;
    let cause = match f.culprits.first().filter(|c| c.segment != f.segment) {
        Some(c) => format!("; likely cause: segment {} ({}): {}", c.segment, c.behavior, c.why),
        None => String::new(),
    };
    format!(
        "{} ({}) segment {}, frame {}: {}: expected {}, found {}{cause}",
        f.demo,
        file_name(setup, e.place),
        f.segment,
        f.frame,
        f.literal,
        value(&f.expected),
        value(&f.found)
    )
}

/// The finding `e` seen from its top suspect: where that segment is, and why.
fn blamed_text(setup: &Setup, e: &Example) -> (u32, String) {
    let f = &e.finding;
    let c = f.culprits.first();
    let segment = c.map_or(f.segment, |c| c.segment);
    let why = c.map_or_else(String::new, |c| c.why.clone());
    (
        segment,
        format!("{} ({}) segment {}: {why}; it shows at segment {} ({}): {}", f.demo, file_name(setup, e.place), segment, f.segment, f.behavior, f.literal),
    )
}

/// The demo diagnostics of file `i` (none unless it defines a domain with
/// demos and has no errors), and log lines about demos that could not be
/// used (the caller logs each once).
pub fn diagnostics(world: &World, i: Idx) -> (Vec<Diagnostic>, Vec<String>) {
    let (mut out, mut logs) = (Vec::new(), Vec::new());
    let Some(Some(setup)) = world.demos.get(&i) else { return (out, logs) };
    if world.domain_file(i) != Some(i) {
        return (out, logs);
    }
    let source = world.files[i].source;
    let Some(summary) = db::demo_findings(&world.db, world.ws, source, setup.set) else { return (out, logs) };
    for (place, d) in summary.outliers.iter().take(MAX_LOGGED) {
        logs.push(format!(
            "bladec: demo {} ({}) looks corrupted (outlier score {:.2}): {} of its {} occurrences fail where no other demo's do; its findings are not blamed on behaviors",
            d.demo,
            at_text(setup, *place),
            d.score,
            d.unexplained,
            d.occurrences
        ));
    }
    for (place, e) in summary.skipped.iter().take(MAX_LOGGED) {
        let hint = e.hint.as_ref().map(|h| format!(" (help: {h})")).unwrap_or_default();
        logs.push(format!(
            "bladec: demo {} does not fit the domain: {e}{hint}; skipped",
            at_text(setup, Place { line: e.line.map(|l| l + place.line.unwrap_or(1) - 1).or(place.line), ..*place })
        ));
    }
    let parsed = world.documents(i);
    let Some(ast) = first_domain(&parsed) else { return (out, logs) };
    let (text, lines) = (world.text(i), world.lines(i));
    let uri = &world.files[i].uri;
    for b in &summary.behaviors {
        let s = &b.stat;
        if s.occurrences == 0 && !s.culprit {
            continue;
        }
        let Some(name) = ast.actions.iter().find(|a| a.name.text.eq_ignore_ascii_case(&s.name)).map(|a| a.name.span) else { continue };
        let range = lines.range(text, name.start, name.end);
        let rate = format!(
            "error rate {:.3} ({} of {} occurrence{} in the demos, threshold {})",
            s.error_rate,
            s.erroneous,
            s.occurrences,
            if s.occurrences == 1 { "" } else { "s" },
            summary.threshold
        );
        let mut message = if s.regenerate {
            format!("`{}` disagrees with the demos: {rate}; regenerate it or fix the literal", s.name)
        } else if s.erroneous > 0 {
            format!("`{}`: {rate}", s.name)
        } else {
            format!("`{}` agrees with the demos: {rate}", s.name)
        };
        let mut related = Vec::new();
        if s.culprit {
            // Checks that failed in other behaviors point here.
            let why = b.blamed.first().and_then(|e| e.finding.culprits.first()).map_or_else(String::new, |c| format!(": {}", c.why));
            message.push_str(&format!("\nlikely cause of findings in other behaviors (blame {:.2}){why}", s.blame));
            for e in &b.blamed {
                let (segment, text) = blamed_text(setup, e);
                if let Some(location) = demo_location(world, setup, e.place, segment) {
                    related.push(DiagnosticRelatedInformation { location, message: text });
                }
            }
        }
        for (n, e) in b.examples.iter().enumerate() {
            if n == 0 {
                message.push_str(&format!("\nfirst: {}", e.finding.message));
            }
            if let Some(location) = demo_location(world, setup, e.place, e.finding.segment) {
                related.push(DiagnosticRelatedInformation { location, message: example_text(setup, e) });
            }
            if let Some(span) = e.literal.filter(|sp| sp.file == world.files[i].source.file(&world.db)) {
                related.push(DiagnosticRelatedInformation {
                    location: Location { uri: uri.clone(), range: lines.range(text, span.start, span.end) },
                    message: format!("the literal {} contradicts", e.finding.literal),
                });
            }
        }
        let warn = s.regenerate || s.culprit;
        let code = if warn { Code::DemoRegenerate } else { Code::DemoVerified };
        out.push(Diagnostic {
            range,
            // A clean record is worth a glance, not a line in the problems
            // panel: editors show hints inline only.
            severity: Some(if warn {
                DiagnosticSeverity::WARNING
            } else if s.erroneous > 0 {
                DiagnosticSeverity::INFORMATION
            } else {
                DiagnosticSeverity::HINT
            }),
            code: Some(NumberOrString::String(code.as_str().to_string())),
            source: Some(SOURCE.to_string()),
            message,
            related_information: (!related.is_empty()).then_some(related),
            ..Diagnostic::default()
        });
    }
    (out, logs)
}

/// What the demos say about behavior `name` of domain file `d`, for its hover.
pub fn stat_line(world: &World, d: Idx, name: &str) -> Option<String> {
    let setup = world.demos.get(&d)?.as_ref()?;
    let summary = db::demo_findings(&world.db, world.ws, world.files[d].source, setup.set)?;
    let s = &summary.behaviors.iter().find(|b| b.stat.name.eq_ignore_ascii_case(name))?.stat;
    Some(if s.occurrences == 0 {
        format!("demos: not exercised by any of the {} verified demos", summary.demos)
    } else {
        format!(
            "demos: error rate {:.3} ({} of {} occurrences erroneous){}{}",
            s.error_rate,
            s.erroneous,
            s.occurrences,
            if s.regenerate { "; regenerate" } else { "" },
            if s.culprit { format!("; likely cause of findings elsewhere (blame {:.2})", s.blame) } else { String::new() }
        )
    })
}

fn at_text(setup: &Setup, place: Place) -> String {
    let path = setup.paths.get(place.file as usize).map_or_else(String::new, |p| p.display().to_string());
    match place.line {
        Some(l) => format!("{path}:{l}"),
        None => path,
    }
}

/// The diagnostics of a `bladec.toml`.
pub fn config_diagnostics(config: &Config, text: &str) -> Vec<Diagnostic> {
    let lines = Lines::new(text);
    config
        .problems
        .iter()
        .map(|p| Diagnostic {
            range: lines.range(text, p.range.start as u32, p.range.end as u32),
            severity: Some(if p.error { DiagnosticSeverity::ERROR } else { DiagnosticSeverity::WARNING }),
            source: Some(SOURCE.to_string()),
            message: p.message.clone(),
            ..Diagnostic::default()
        })
        .collect()
}
