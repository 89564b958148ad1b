//! `bladec graph DOMAIN`: the behavior dependency graph, as DOT or (with
//! Graphviz installed) SVG.

use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::args::OutFile;
use crate::files::Files;
use crate::{render, Io};
use bladec_compiler::deps::{dependency_graph, to_dot};
use bladec_compiler::{check, Input};
use std::io::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum GraphFormat {
    Dot,
    Svg,
}

fn svg(dot: &str) -> Result<Vec<u8>, String> {
    let mut child = Command::new("dot")
        .arg("-Tsvg")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|_| "SVG needs Graphviz's `dot` on PATH (Debian: apt-get install graphviz); `--out-format dot` works without it".to_string())?;
    child.stdin.take().ok_or("cannot write to dot")?.write_all(dot.as_bytes()).map_err(|e| e.to_string())?;
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(format!("dot failed: {}", String::from_utf8_lossy(&out.stderr)));
    }
    Ok(out.stdout)
}

pub fn run(domain: &Path, format: Option<GraphFormat>, out: Option<&OutFile>, io: &mut Io) -> u8 {
    if let Err(code) = super::refuse_output_among_inputs(out, &[domain], io) {
        return code;
    }
    // The format follows the output's extension unless given.
    let format = format.unwrap_or(match out.and_then(|o| o.path().extension()) {
        Some(x) if x.eq_ignore_ascii_case("svg") => GraphFormat::Svg,
        _ => GraphFormat::Dot,
    });
    let mut files = Files::new();
    let id = match super::read(&mut files, domain, io) {
        Ok(id) => id,
        Err(code) => return code,
    };
    let analysis = check(Input { file: id, text: &files.get(id).text }, &[]);
    let Some(d) = analysis.domain.as_ref().filter(|_| analysis.error_count() == 0) else {
        let mut human = render::Human::new(&files, io.color());
        for diag in analysis.diagnostics.iter().filter(|d| d.is_error()) {
            let _ = human.write(diag, io.err);
        }
        return EXIT_ERRORS;
    };
    let dot = to_dot(d, &dependency_graph(d));
    let bytes = match format {
        GraphFormat::Dot => dot.into_bytes(),
        GraphFormat::Svg => match svg(&dot) {
            Ok(b) => b,
            Err(e) => {
                let _ = writeln!(io.err, "error: {e}");
                return EXIT_USAGE;
            }
        },
    };
    match out.map(OutFile::path) {
        Some(path) => {
            if let Err(e) = crate::atomic::write(path, &bytes) {
                let _ = writeln!(io.err, "error: cannot write `{}`: {e}", path.display());
                return EXIT_USAGE;
            }
        }
        None => {
            let _ = io.out.write_all(&bytes);
        }
    }
    EXIT_OK
}
