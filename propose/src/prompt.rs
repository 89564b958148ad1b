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

/// The shipped templates, by file name without `.md`.
const DEFAULTS: &[(&str, &str)] = &[
    ("system", include_str!("../../stdlib/prompts/system.md")),
    ("primitives", include_str!("../../stdlib/prompts/primitives.md")),
    ("example", include_str!("../../stdlib/prompts/example.md")),
    ("instructions", include_str!("../../stdlib/prompts/instructions.md")),
    ("task", include_str!("../../stdlib/prompts/task.md")),
    ("repair", include_str!("../../stdlib/prompts/repair.md")),
    ("regenerate", include_str!("../../stdlib/prompts/regenerate.md")),
    ("mapping", include_str!("../../stdlib/prompts/mapping.md")),
    ("goal", include_str!("../../stdlib/prompts/goal.md")),
    ("predicates", include_str!("../../stdlib/prompts/predicates.md")),
    ("predicates-review", include_str!("../../stdlib/prompts/predicates-review.md")),
    ("same-task", include_str!("../../stdlib/prompts/same-task.md")),
];

#[derive(Clone, Debug)]
pub struct Templates {
    texts: BTreeMap<&'static str, String>,
}

impl Default for Templates {
    fn default() -> Self {
        Templates { texts: DEFAULTS.iter().map(|&(k, v)| (k, v.to_string())).collect() }
    }
}

impl Templates {
    /// The defaults, with every `NAME.md` of `dir` (for a known NAME) in
    /// place of the shipped one; an unknown `.md` file is an error (a
    /// misspelt name would otherwise be ignored).
    pub fn with_dir(dir: &Path) -> Result<Templates, String> {
        let mut t = Templates::default();
        let entries = std::fs::read_dir(dir).map_err(|e| format!("cannot read the prompt folder `{}`: {e}", dir.display()))?;
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().is_none_or(|x| x != "md") {
                continue;
            }
            let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let Some(&(name, _)) = DEFAULTS.iter().find(|(n, _)| *n == stem) else {
                let names: Vec<&str> = DEFAULTS.iter().map(|(n, _)| *n).collect();
                return Err(format!("`{}` is not a prompt template; the templates are {} (each NAME.md)", p.display(), names.join(", ")));
            };
            let text = std::fs::read_to_string(&p).map_err(|e| format!("cannot read `{}`: {e}", p.display()))?;
            t.texts.insert(name, text);
        }
        Ok(t)
    }

    /// Template `name` with `vars` filled in.
    pub fn render(&self, name: &str, vars: &[(&str, &str)]) -> Result<String, String> {
        let text = self.texts.get(name).ok_or_else(|| format!("no prompt template `{name}`"))?;
        fill(text, vars).map_err(|e| format!("prompt template `{name}.md`: {e}"))
    }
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
}
