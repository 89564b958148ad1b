//! Reading a behavior out of a model's answer: the text of its
//! `<code name="mechanism">...</code>` block, prose around it allowed (the
//! paper's prompts ask for it; the thinking steps come before it). An
//! answer without the block, or cut off inside it, is refused with a
//! reason the repair prompt passes back to the model.

/// Why an answer holds no usable block.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Malformed {
    /// No `<code name="NAME">` at all.
    NoBlock,
    /// The block opens but never closes (a truncated answer).
    Unclosed,
    /// The block is there but empty.
    Empty,
    /// The parentheses inside do not balance (truncated, or a typo).
    Unbalanced { open: i64 },
}

impl std::fmt::Display for Malformed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Malformed::NoBlock => write!(f, "the answer has no <code name=\"mechanism\"> block"),
            Malformed::Unclosed => write!(f, "the <code name=\"mechanism\"> block is not closed with </code>: the answer looks cut off"),
            Malformed::Empty => write!(f, "the <code name=\"mechanism\"> block is empty"),
            Malformed::Unbalanced { open } if *open > 0 => {
                write!(f, "the definition has {open} unclosed parenthes{}: it looks cut off", if *open == 1 { "is" } else { "es" })
            }
            Malformed::Unbalanced { open } => write!(f, "the definition closes {} parenthes{} it never opened", -open, if *open == -1 { "is" } else { "es" }),
        }
    }
}

/// The last complete `<code name="NAME">` block of `answer` (a model that
/// revises itself writes the final version last).
pub fn code_block<'a>(answer: &'a str, name: &str) -> Result<&'a str, Malformed> {
    let open_tags = [format!("<code name=\"{name}\">"), format!("<code name='{name}'>"), format!("<code name={name}>")];
    let mut found: Option<&str> = None;
    let mut unclosed = false;
    let mut rest = answer;
    while let Some((at, tag)) = open_tags.iter().filter_map(|t| rest.find(t.as_str()).map(|i| (i, t.len()))).min() {
        let body = &rest[at + tag..];
        match body.find("</code>") {
            Some(end) => {
                found = Some(&body[..end]);
                unclosed = false;
                rest = &body[end + "</code>".len()..];
            }
            None => {
                unclosed = true;
                break;
            }
        }
    }
    match found {
        None if unclosed => Err(Malformed::Unclosed),
        None => Err(Malformed::NoBlock),
        Some(b) => {
            // Markdown fences inside the block are prose, not PDDL.
            let b = b.trim().trim_start_matches("```pddl").trim_start_matches("```lisp").trim_start_matches("```").trim_end_matches("```").trim();
            if b.is_empty() {
                return Err(Malformed::Empty);
            }
            let open = balance(b);
            if open != 0 {
                return Err(Malformed::Unbalanced { open });
            }
            Ok(b)
        }
    }
}

/// Open parentheses minus closed ones, outside comments.
fn balance(text: &str) -> i64 {
    let mut depth = 0i64;
    for line in text.lines() {
        let code = line.split(';').next().unwrap_or("");
        for c in code.chars() {
            match c {
                '(' => depth += 1,
                ')' => depth -= 1,
                _ => {}
            }
        }
    }
    depth
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_block_is_found_among_prose() {
        let a = "Step 1: parse the goal.\n<code name=\"mechanism\">\n(:mechanism m :parameters () :effect (and))\n</code>\nThat is all.";
        assert_eq!(code_block(a, "mechanism"), Ok("(:mechanism m :parameters () :effect (and))"));
        let twice = "<code name=\"mechanism\">(a)</code> on second thought <code name=\"mechanism\">(b)</code>";
        assert_eq!(code_block(twice, "mechanism"), Ok("(b)"), "the last block wins");
        let fenced = "<code name=\"mechanism\">\n```pddl\n(a)\n```\n</code>";
        assert_eq!(code_block(fenced, "mechanism"), Ok("(a)"));
    }

    #[test]
    fn missing_cut_off_and_empty_blocks_are_refused() {
        assert_eq!(code_block("(:action a) no tags", "mechanism"), Err(Malformed::NoBlock));
        assert_eq!(code_block("<code name=\"mechanism\">(:action a :parameters (", "mechanism"), Err(Malformed::Unclosed));
        assert_eq!(code_block("<code name=\"mechanism\">  </code>", "mechanism"), Err(Malformed::Empty));
        assert_eq!(code_block("<code name=\"mechanism\">(:action a (and (p)</code>", "mechanism"), Err(Malformed::Unbalanced { open: 2 }));
        assert!(Malformed::Unclosed.to_string().contains("cut off"));
    }
}
