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

impl Malformed {
    /// The reason, as the repair prompt words it, for the block `name`.
    pub fn message(&self, name: &str) -> String {
        match self {
            Malformed::NoBlock => format!("the answer has no <code name=\"{name}\"> block"),
            Malformed::Unclosed => format!("the <code name=\"{name}\"> block is not closed with </code>: the answer looks cut off"),
            Malformed::Empty => format!("the <code name=\"{name}\"> block is empty"),
            Malformed::Unbalanced { open } if *open > 0 => {
                format!("the text has {open} unclosed parenthes{}: it looks cut off", if *open == 1 { "is" } else { "es" })
            }
            Malformed::Unbalanced { open } => format!("the text closes {} parenthes{} it never opened", -open, if *open == -1 { "is" } else { "es" }),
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

/// The bytes of `text` outside `;` comments, with their offsets: what
/// every scan for parentheses here and in `library` reads.
pub fn code_bytes(text: &str) -> impl Iterator<Item = (usize, u8)> + '_ {
    let mut in_comment = false;
    text.bytes().enumerate().filter(move |&(_, b)| {
        match b {
            b';' => in_comment = true,
            b'\n' => in_comment = false,
            _ => {}
        }
        !in_comment
    })
}

/// The top-level parenthesised forms of `text`, outside comments, with
/// what lies between them that is not whitespace or a comment (`stray`).
/// Used to check that a block holds only the sections it should.
pub fn top_forms(text: &str) -> (Vec<&str>, Vec<&str>) {
    let (mut forms, mut stray) = (Vec::new(), Vec::new());
    let (mut depth, mut start, mut loose) = (0i64, 0usize, None::<usize>);
    for (i, b) in code_bytes(text) {
        match b {
            b'(' => {
                if depth == 0 {
                    if let Some(l) = loose.take() {
                        stray.push(text[l..i].trim());
                    }
                    start = i;
                }
                depth += 1;
            }
            b')' => {
                depth -= 1;
                if depth == 0 {
                    forms.push(&text[start..=i]);
                }
                depth = depth.max(0);
            }
            c if depth == 0 && !c.is_ascii_whitespace() && loose.is_none() => loose = Some(i),
            _ => {}
        }
    }
    if let Some(l) = loose {
        stray.push(text[l..].split(';').next().unwrap_or("").trim());
    }
    (forms, stray)
}

/// Open parentheses minus closed ones, outside comments.
fn balance(text: &str) -> i64 {
    code_bytes(text)
        .map(|(_, b)| match b {
            b'(' => 1,
            b')' => -1,
            _ => 0,
        })
        .sum()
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
        assert!(Malformed::Unclosed.message("mechanism").contains("cut off"));
        assert_eq!(Malformed::NoBlock.message("goal"), "the answer has no <code name=\"goal\"> block");
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    /// Prose a model might write around its block: anything without the
    /// tags themselves.
    fn prose() -> impl Strategy<Value = String> {
        "[^<>]{0,80}".prop_map(|s| s.replace("code", "cod"))
    }

    /// A balanced definition, as the front end would read it.
    fn definition() -> impl Strategy<Value = String> {
        ("[a-z][a-z-]{0,12}", proptest::collection::vec("[a-z?][a-z -]{0,10}", 0..4)).prop_map(|(name, parts)| {
            let inner: Vec<String> = parts.iter().map(|p| format!("({})", p.trim())).collect();
            format!("(:mechanism {name} {})", inner.join(" "))
        })
    }

    proptest! {
        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,200}", name in "[a-z]{1,10}") {
            let _ = code_block(&text, &name);
            let _ = code_block(&format!("<code name=\"{name}\">{text}"), &name);
            let _ = top_forms(&text);
        }

        #[test]
        fn the_block_is_found_with_prose_around_it(before in prose(), def in definition(), after in prose()) {
            let answer = format!("{before}\n<code name=\"mechanism\">\n{def}\n</code>\n{after}");
            prop_assert_eq!(code_block(&answer, "mechanism"), Ok(def.as_str()));
            let (forms, stray) = top_forms(&def);
            prop_assert_eq!(forms, vec![def.as_str()]);
            prop_assert!(stray.is_empty());
        }

        #[test]
        fn a_truncated_answer_is_refused_as_cut_off(before in prose(), def in definition(), cut in 0.0f64..1.0) {
            let open = format!("{before}<code name=\"mechanism\">");
            let full = format!("{open}\n{def}\n</code>");
            // Cut anywhere after the opening tag and before the closing one ends.
            let lo = open.len();
            let hi = full.len() - 1;
            let mut at = lo + ((hi - lo) as f64 * cut) as usize;
            while !full.is_char_boundary(at) {
                at -= 1;
            }
            prop_assert_eq!(code_block(&full[..at], "mechanism"), Err(Malformed::Unclosed));
            // Cut inside the opening tag: no block at all.
            let inside = before.len() + 1 + ((open.len() - before.len() - 2) as f64 * cut) as usize;
            prop_assert_eq!(code_block(&full[..inside], "mechanism"), Err(Malformed::NoBlock));
        }
    }
}
