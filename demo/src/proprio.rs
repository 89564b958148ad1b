//! The proprioception stream that segmentation reads: one row per frame,
//! `t, gripper_width, contact[, support]`, as CSV (with a header) or JSONL.
//! `contact` is the object touching the gripper (empty if none); `support`
//! is what that object rests on.

use super::format::DemoError;
use serde::Deserialize;

#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct ProprioRow {
    pub t: u32,
    pub gripper_width: f64,
    #[serde(default, deserialize_with = "null_as_empty")]
    pub contact: String,
    #[serde(default, deserialize_with = "null_as_empty")]
    pub support: String,
}

fn null_as_empty<'de, D: serde::Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    Ok(Option::<String>::deserialize(d)?.unwrap_or_default())
}

/// Every stream error has a line, and the stream's code.
fn at_line(mut e: DemoError, line: usize) -> DemoError {
    e.line = Some(line as u32);
    e.code = bladec_grammar::Code::DemoStream;
    e
}

/// Splits one CSV record; fields may be double-quoted (`""` for a quote).
fn csv_fields(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', false) if cur.is_empty() => quoted = true,
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                cur.push('"');
            }
            ('"', true) => quoted = false,
            (',', false) => out.push(std::mem::take(&mut cur).trim().to_string()),
            (c, _) => cur.push(c),
        }
    }
    if quoted {
        return Err("a quoted field is not closed".into());
    }
    out.push(cur.trim().to_string());
    Ok(out)
}

/// Parses CSV with a header naming the columns (any order; `support`
/// optional). Lines are numbered from 1, the header being line 1.
pub fn parse_csv(text: &str) -> Result<Vec<ProprioRow>, DemoError> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((hline, header)) = lines.next() else {
        return Err(DemoError::new("", "the stream is empty").expected("a header `t,gripper_width,contact[,support]` and one row per frame"));
    };
    let header = csv_fields(header).map_err(|m| at_line(DemoError::new("", m), hline + 1))?;
    let col = |name: &str| header.iter().position(|h| h.eq_ignore_ascii_case(name));
    let (Some(ct), Some(cw), Some(cc)) = (col("t"), col("gripper_width"), col("contact")) else {
        return Err(at_line(
            DemoError::new("header", format!("the header `{}` lacks a required column", header.join(",")))
                .expected("columns t, gripper_width and contact (and optionally support)"),
            hline + 1,
        ));
    };
    let cs = col("support");
    let mut rows = Vec::new();
    for (i, line) in lines {
        let n = i + 1;
        let f = csv_fields(line).map_err(|m| at_line(DemoError::new("", m), n))?;
        if f.len() != header.len() {
            return Err(at_line(
                DemoError::new("", format!("{} fields, but the header has {}", f.len(), header.len()))
                    .expected(format!("{} comma-separated fields", header.len())),
                n,
            ));
        }
        let t = f[ct]
            .parse::<u32>()
            .map_err(|_| at_line(DemoError::new("t", format!("`{}` is not a frame index", f[ct])).expected("a non-negative integer"), n))?;
        let w = f[cw]
            .parse::<f64>()
            .ok()
            .filter(|w| w.is_finite())
            .ok_or_else(|| at_line(DemoError::new("gripper_width", format!("`{}` is not a width", f[cw])).expected("a finite number"), n))?;
        rows.push(ProprioRow { t, gripper_width: w, contact: f[cc].to_ascii_lowercase(), support: cs.map(|c| f[c].to_ascii_lowercase()).unwrap_or_default() });
        check_time(&rows, n)?;
    }
    Ok(rows)
}

/// Parses JSONL: one `{"t", "gripper_width", "contact", "support"?}` per line.
pub fn parse_jsonl(text: &str) -> Result<Vec<ProprioRow>, DemoError> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let de = &mut serde_json::Deserializer::from_str(line);
        let mut row: ProprioRow = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            let mut err = DemoError::new(if field == "." { String::new() } else { field }, inner.to_string());
            err.column = Some(inner.column() as u32);
            at_line(err, i + 1)
        })?;
        if !row.gripper_width.is_finite() {
            return Err(at_line(DemoError::new("gripper_width", "the width is not finite").expected("a finite number"), i + 1));
        }
        row.contact = row.contact.to_ascii_lowercase();
        row.support = row.support.to_ascii_lowercase();
        rows.push(row);
        check_time(&rows, i + 1)?;
    }
    Ok(rows)
}

fn check_time(rows: &[ProprioRow], line: usize) -> Result<(), DemoError> {
    // Frames are numbered below the demo format's limit, so `t + 1` (the
    // frame count of the demo written) never wraps.
    if let Some(last) = rows.last().filter(|r| r.t >= crate::format::MAX_FRAMES) {
        return Err(at_line(
            DemoError::new("t", format!("frame {} is past the last frame a demo may have", last.t))
                .expected(format!("frame indices below {}", crate::format::MAX_FRAMES))
                .hint("t is the frame index (0, 1, 2, ...), not a timestamp"),
            line,
        ));
    }
    if let [.., a, b] = rows {
        if b.t <= a.t {
            return Err(at_line(
                DemoError::new("t", format!("frame {} follows frame {}", b.t, a.t))
                    .expected("strictly increasing frame indices")
                    .hint("rows must be sorted by t, one per frame"),
                line,
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_with_any_column_order_and_quotes() {
        let rows = parse_csv("contact,t,gripper_width\n,0,0.08\n\"Red-Block\",1,0.04\n").expect("valid");
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1], ProprioRow { t: 1, gripper_width: 0.04, contact: "red-block".into(), support: String::new() });
    }

    #[test]
    fn csv_errors_name_line_and_field() {
        let e = parse_csv("t,gripper_width,contact\n0,0.08,\n1,wide,\n").expect_err("bad width");
        assert_eq!((e.line, e.field.as_str()), (Some(3), "gripper_width"));
        let e = parse_csv("t,gripper_width,contact\n3,0.08,\n2,0.08,\n").expect_err("unsorted");
        assert_eq!((e.line, e.field.as_str()), (Some(3), "t"));
        let e = parse_csv("t,width\n").expect_err("bad header");
        assert_eq!(e.field, "header");
    }

    #[test]
    fn jsonl_rows() {
        let rows =
            parse_jsonl("{\"t\":0,\"gripper_width\":0.08,\"contact\":null}\n\n{\"t\":1,\"gripper_width\":0.05,\"contact\":\"b\",\"support\":\"table\"}\n")
                .expect("valid");
        assert_eq!(rows[1].support, "table");
        let e = parse_jsonl("{\"t\":0,\"gripper_width\":\"x\",\"contact\":\"\"}").expect_err("bad");
        assert_eq!((e.line, e.field.as_str()), (Some(1), "gripper_width"));
    }
}
