//! Algorithm 2's label rows as `bladec annotate` writes them: `demo`,
//! `atom`, `value`, `start`, `end` (the atom has `value` on frames
//! `start..=end` of the demo), read from JSONL, CSV or Parquet (by the
//! file's extension). Every error names the file and, for text, the line.

use crate::error::LearnError;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::RowAccessor;
use serde::Deserialize;
use std::path::Path;

#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelRow {
    pub demo: String,
    pub atom: String,
    pub value: bool,
    pub start: u32,
    pub end: u32,
}

const HINT: &str = "labels come from `bladec annotate DOMAIN DEMOS -o labels.jsonl` (or .csv, .parquet)";

/// Reads every row of a label file.
pub fn read_labels(path: &Path) -> Result<Vec<LabelRow>, LearnError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let rows = match ext {
        "parquet" => read_parquet(path)?,
        "csv" | "jsonl" | "json" => {
            let text = std::fs::read_to_string(path).map_err(|e| LearnError::at(path, None, format!("cannot read the labels: {e}")).help(HINT))?;
            if ext == "csv" {
                read_csv(path, &text)?
            } else {
                read_jsonl(path, &text)?
            }
        }
        _ => {
            return Err(LearnError::at(path, None, format!("cannot tell the label format from `.{ext}`"))
                .help("use a .jsonl, .csv or .parquet file from `bladec annotate`"))
        }
    };
    for (i, r) in rows.iter().enumerate() {
        if r.start > r.end {
            return Err(LearnError::at(
                path,
                Some(i + 1 + (ext == "csv") as usize),
                format!("label of {} starts at frame {} after its end {}", r.atom, r.start, r.end),
            ));
        }
    }
    Ok(rows)
}

fn read_jsonl(path: &Path, text: &str) -> Result<Vec<LabelRow>, LearnError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let row: LabelRow = serde_json::from_str(line).map_err(|e| {
            LearnError::at(path, Some(i + 1), format!("not a label row: {e}")).help("each line is {\"demo\", \"atom\", \"value\", \"start\", \"end\"}")
        })?;
        out.push(row);
    }
    Ok(out)
}

/// Splits one CSV line into fields (double quotes, `""` inside them).
fn csv_fields(line: &str) -> Option<Vec<String>> {
    let mut out = Vec::new();
    let mut field = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', true) => quoted = false,
            ('"', false) if field.is_empty() => quoted = true,
            (',', false) => out.push(std::mem::take(&mut field)),
            (c, _) => field.push(c),
        }
    }
    if quoted {
        return None;
    }
    out.push(field);
    Some(out)
}

fn read_csv(path: &Path, text: &str) -> Result<Vec<LabelRow>, LearnError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == "demo,atom,value,start,end" => {}
        _ => return Err(LearnError::at(path, Some(1), "the header is not `demo,atom,value,start,end`").help(HINT)),
    }
    let mut out = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let bad = |what: &str| LearnError::at(path, Some(i + 1), format!("not a label row: {what}"));
        let f = csv_fields(line).ok_or_else(|| bad("an unclosed quote"))?;
        let [demo, atom, value, start, end] = <[String; 5]>::try_from(f).map_err(|f| bad(&format!("{} fields, expected 5", f.len())))?;
        let value = match value.as_str() {
            "true" => true,
            "false" => false,
            v => return Err(bad(&format!("value `{v}` is neither true nor false"))),
        };
        let frame = |s: &str| s.parse::<u32>().map_err(|_| bad(&format!("`{s}` is not a frame number")));
        out.push(LabelRow { demo, atom, value, start: frame(&start)?, end: frame(&end)? });
    }
    Ok(out)
}

fn read_parquet(path: &Path) -> Result<Vec<LabelRow>, LearnError> {
    let e = |m: String| LearnError::at(path, None, m).help(HINT);
    let file = std::fs::File::open(path).map_err(|x| e(format!("cannot read the labels: {x}")))?;
    let reader = SerializedFileReader::new(file).map_err(|x| e(format!("not a Parquet file: {x}")))?;
    let names: Vec<String> = reader.metadata().file_metadata().schema_descr().columns().iter().map(|c| c.name().to_string()).collect();
    if names != ["demo", "atom", "value", "start", "end"] {
        return Err(e(format!("its columns are {names:?}, expected demo, atom, value, start, end")));
    }
    let mut out = Vec::new();
    for row in reader.get_row_iter(None).map_err(|x| e(x.to_string()))? {
        let row = row.map_err(|x| e(x.to_string()))?;
        let get = || -> Result<LabelRow, parquet::errors::ParquetError> {
            let frame = |v: i64| u32::try_from(v).unwrap_or(u32::MAX);
            Ok(LabelRow {
                demo: row.get_string(0)?.clone(),
                atom: row.get_string(1)?.clone(),
                value: row.get_bool(2)?,
                start: frame(row.get_long(3)?),
                end: frame(row.get_long(4)?),
            })
        };
        out.push(get().map_err(|x| e(format!("row {}: {x}", out.len() + 1)))?);
    }
    Ok(out)
}

/// `(pred a b)` as the predicate and its arguments, lowercase.
pub fn split_atom(atom: &str) -> Option<(String, Vec<String>)> {
    let inner = atom.trim().strip_prefix('(')?.strip_suffix(')')?;
    let mut words = inner.split_whitespace().map(|w| w.to_ascii_lowercase());
    let p = words.next()?;
    Some((p, words.collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, text: &str) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("bladec-learn-labels-{}-{name}", std::process::id()));
        std::fs::write(&p, text).expect("temp");
        p
    }

    #[test]
    fn the_three_formats_read_the_same_rows() {
        let want = vec![
            LabelRow { demo: "d, 1".into(), atom: "(is-on a b)".into(), value: true, start: 0, end: 4 },
            LabelRow { demo: "d2".into(), atom: "(lifted a)".into(), value: false, start: 7, end: 7 },
        ];
        let j = temp(
            "a.jsonl",
            "{\"demo\":\"d, 1\",\"atom\":\"(is-on a b)\",\"value\":true,\"start\":0,\"end\":4}\n\n{\"demo\":\"d2\",\"atom\":\"(lifted a)\",\"value\":false,\"start\":7,\"end\":7}\n",
        );
        let c = temp("a.csv", "demo,atom,value,start,end\n\"d, 1\",(is-on a b),true,0,4\nd2,(lifted a),false,7,7\n");
        assert_eq!(read_labels(&j).expect("jsonl"), want);
        assert_eq!(read_labels(&c).expect("csv"), want);
        let _ = (std::fs::remove_file(j), std::fs::remove_file(c));
    }

    #[test]
    fn bad_rows_name_their_line() {
        let j = temp("b.jsonl", "{\"demo\":\"d\",\"atom\":\"(p a)\",\"value\":true,\"start\":0,\"end\":4}\n{\"demo\":\"d\",\"atom\":\"(p a)\",\"value\":\"yes\",\"start\":0,\"end\":4}\n");
        let e = read_labels(&j).expect_err("bad value").to_string();
        assert!(e.starts_with(&format!("{}:2: not a label row: invalid type", j.display())), "{e}");
        let c = temp("b.csv", "demo,atom,value,start,end\nd,(p a),true,9,4\n");
        assert_eq!(read_labels(&c).expect_err("reversed").to_string(), format!("{}:2: label of (p a) starts at frame 9 after its end 4", c.display()));
        let c2 = temp("c.csv", "demo,atom,value,start,end\nd,(p a),true,x,4\n");
        assert!(read_labels(&c2).expect_err("frame").to_string().ends_with("not a label row: `x` is not a frame number"));
        let _ = (std::fs::remove_file(j), std::fs::remove_file(c), std::fs::remove_file(c2));
    }

    #[test]
    fn atoms_split_into_predicate_and_arguments() {
        assert_eq!(split_atom("(Is-On red-block table)"), Some(("is-on".into(), vec!["red-block".into(), "table".into()])));
        assert_eq!(split_atom("lifted a"), None);
    }
}
