//! Prompt templates: the paper's prompts (appendix listings
//! `lst:prompt-primitive`, `-env`, `-incontext`, `-instruction`, `-user`,
//! `-predicate`) as files under `stdlib/prompts/`, with bladec's own for
//! repairs, regeneration, argument mapping, task grouping and goals,
//! built into the binary; a user's folder (`--prompts DIR`) replaces any
//! of them by name. A template is text with
//! `{{name}}` placeholders; rendering refuses a placeholder it has no
//! value for, so a typo in a user's template is an error, not a silent
//! blank.

use std::collections::BTreeMap;
use std::path::Path;

/// The shipped templates, by file name without `.md`, with the
/// placeholders each is rendered with (a user's template may use any of
/// them, and no other).
const DEFAULTS: &[(&str, &str, &[&str])] = &[
    ("system", include_str!("../../stdlib/prompts/system.md"), &["primitives", "predicates", "environment", "example", "instructions"]),
    ("primitives", include_str!("../../stdlib/prompts/primitives.md"), &[]),
    ("example", include_str!("../../stdlib/prompts/example.md"), &[]),
    ("instructions", include_str!("../../stdlib/prompts/instructions.md"), &[]),
    ("task", include_str!("../../stdlib/prompts/task.md"), &["label", "sequences", "previous", "next"]),
    ("repair", include_str!("../../stdlib/prompts/repair.md"), &["label", "what", "block", "problems"]),
    ("regenerate", include_str!("../../stdlib/prompts/regenerate.md"), &["label", "behavior", "findings"]),
    ("mapping", include_str!("../../stdlib/prompts/mapping.md"), &["label", "behavior", "primitives", "objects", "known", "name", "example_args"]),
    ("goal", include_str!("../../stdlib/prompts/goal.md"), &["predicates", "objects", "init", "instruction"]),
    ("predicates", include_str!("../../stdlib/prompts/predicates.md"), &["primitives", "environment", "tasks", "types", "type"]),
    ("predicates-review", include_str!("../../stdlib/prompts/predicates-review.md"), &["objects"]),
    ("same-task", include_str!("../../stdlib/prompts/same-task.md"), &["descriptions"]),
];

#[derive(Clone, Debug)]
pub struct Templates {
    texts: BTreeMap<&'static str, String>,
}

impl Default for Templates {
    fn default() -> Self {
        Templates { texts: DEFAULTS.iter().map(|&(k, v, _)| (k, v.to_string())).collect() }
    }
}

impl Templates {
    /// The defaults, with every `NAME.md` of `dir` (for a known NAME) in
    /// place of the shipped one; an unknown `.md` file is an error (a
    /// misspelt name would otherwise be ignored), and so is a placeholder
    /// the template is not rendered with (at its line and column, before
    /// any request is made).
    pub fn with_dir(dir: &Path) -> Result<Templates, String> {
        let mut t = Templates::default();
        let entries = std::fs::read_dir(dir).map_err(|e| format!("cannot read the prompt folder `{}`: {e}", dir.display()))?;
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().is_none_or(|x| x != "md") {
                continue;
            }
            let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let Some(&(name, _, allowed)) = DEFAULTS.iter().find(|(n, _, _)| *n == stem) else {
                let names: Vec<&str> = DEFAULTS.iter().map(|(n, _, _)| *n).collect();
                return Err(format!("`{}` is not a prompt template; the templates are {} (each NAME.md)", p.display(), names.join(", ")));
            };
            let text = std::fs::read_to_string(&p).map_err(|e| format!("cannot read `{}`: {e}", p.display()))?;
            if let Some((key, line, column)) = placeholders(&text).into_iter().find(|(k, _, _)| !allowed.contains(&k.as_str())) {
                let has = if allowed.is_empty() { "none".to_string() } else { allowed.join(", ") };
                return Err(format!("{}:{line}:{column}: unknown placeholder `{{{{{key}}}}}`; the {name} template has {has}", p.display()));
            }
            t.texts.insert(name, text);
        }
        Ok(t)
    }

    /// Template `name` with `vars` filled in.
    pub fn render(&self, name: &str, vars: &[(&str, &str)]) -> Result<String, String> {
        // The declared placeholders are what the callers pass: a caller
        // that passes another set would let a user's template be refused
        // (or accepted) wrongly.
        debug_assert!(
            DEFAULTS.iter().any(|(n, _, allowed)| *n == name && allowed.len() == vars.len() && vars.iter().all(|(k, _)| allowed.contains(k))),
            "template {name} rendered with {:?}",
            vars.iter().map(|(k, _)| *k).collect::<Vec<_>>()
        );
        let text = self.texts.get(name).ok_or_else(|| format!("no prompt template `{name}`"))?;
        fill(text, vars).map_err(|e| format!("prompt template `{name}.md`: {e}"))
    }
}

/// The `{{key}}` placeholders of `text` with their 1-based line and
/// column (in characters), in order.
fn placeholders(text: &str) -> Vec<(String, usize, usize)> {
    let mut out = Vec::new();
    let mut rest = text;
    let mut offset = 0;
    while let Some(at) = rest.find("{{") {
        let after = &rest[at + 2..];
        let Some(end) = after.find("}}") else { break };
        let before = &text[..offset + at];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        out.push((after[..end].trim().to_string(), line, column));
        offset += at + 2 + end + 2;
        rest = &after[end + 2..];
    }
    out
}

/// Replaces each `{{key}}` by its value.
fn fill(text: &str, vars: &[(&str, &str)]) -> Result<String, String> {
    let mut out = String::with_capacity(text.len() + 256);
    let mut rest = text;
    while let Some(at) = rest.find("{{") {
        out.push_str(&rest[..at]);
        let after = &rest[at + 2..];
        let Some(end) = after.find("}}") else {
            out.push_str(&rest[at..]);
            return Ok(out);
        };
        let key = after[..end].trim();
        match vars.iter().find(|(k, _)| *k == key) {
            Some((_, v)) => out.push_str(v),
            None => {
                let known: Vec<&str> = vars.iter().map(|(k, _)| *k).collect();
                return Err(format!("unknown placeholder `{{{{{key}}}}}`; this template has {}", known.join(", ")));
            }
        }
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_filled_and_unknown_ones_refused() {
        assert_eq!(fill("a {{x}} b {{ y }}", &[("x", "1"), ("y", "2")]), Ok("a 1 b 2".into()));
        let e = fill("{{label}} {{lable}}", &[("label", "l")]).expect_err("a typo");
        assert!(e.contains("`{{lable}}`") && e.contains("label"), "{e}");
        let t = Templates::default();
        let task = t.render("task", &[("label", "open_drawer"), ("sequences", "S"), ("previous", "P"), ("next", "N")]).expect("renders");
        assert!(task.starts_with("**Current Task:** open_drawer\n"), "{task}");
    }

    #[test]
    fn the_shipped_templates_use_only_their_declared_placeholders() {
        for (name, text, allowed) in DEFAULTS {
            for (key, line, column) in placeholders(text) {
                assert!(allowed.contains(&key.as_str()), "{name}.md:{line}:{column}: {key}");
            }
        }
        assert_eq!(placeholders("a {{x}}\nbé {{ y }} {{z"), [("x".to_string(), 1, 3), ("y".to_string(), 2, 4)]);
    }

    #[test]
    fn a_users_template_is_checked_when_it_is_loaded() {
        let dir = std::env::temp_dir().join(format!("bladec-prompts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp");
        std::fs::write(dir.join("task.md"), "**Current Task:** {{label}}\nSeen: {{sequences}}\nBefore: {{prevous}}\n").expect("write");
        let e = Templates::with_dir(&dir).expect_err("a typo");
        assert!(e.ends_with("task.md:3:9: unknown placeholder `{{prevous}}`; the task template has label, sequences, previous, next"), "{e}");
        std::fs::write(dir.join("task.md"), "**Current Task:** {{label}}\n{{sequences}}\n").expect("write");
        let t = Templates::with_dir(&dir).expect("a template may leave placeholders out");
        assert_eq!(t.render("task", &[("label", "l"), ("sequences", "S"), ("previous", "P"), ("next", "N")]).as_deref(), Ok("**Current Task:** l\nS\n"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
