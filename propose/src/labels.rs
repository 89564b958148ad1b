//! Language annotations as tasks. A label such as `lift_red_block_table`
//! or "lift the red block from the table" names one occurrence; the
//! behavior is the task with the object specifics taken out, as the
//! paper's prompts group them (`lift_red_block_table`,
//! `lift_blue_block_table` -> `lift_block_table`).
//!
//! A label is split into lowercase words (on `_`, `-`, spaces and
//! punctuation; the articles a, an, the dropped). Object names are found
//! in it, longest first (`red-block` is the words `red block`): each
//! mention is kept for argument mapping and replaced by the object's
//! class word: the last word of its name when other objects share it
//! (`red-block`, `blue-block` -> `block`), else the name itself (`table`).

/// An object named in a label, in order of appearance.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mention {
    pub object: String,
    /// The word index where it starts.
    pub at: usize,
}

/// A label read against a demo's objects.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reading {
    /// The task: words joined by `_`, mentions replaced by class words.
    pub task: String,
    pub mentions: Vec<Mention>,
}

fn words(s: &str) -> Vec<String> {
    s.split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).map(|w| w.to_lowercase()).filter(|w| !matches!(w.as_str(), "a" | "an" | "the")).collect()
}

/// Reads `label` against the object names of its demo.
pub fn read(label: &str, objects: &[&str]) -> Reading {
    let ws = words(label);
    let mut names: Vec<(Vec<String>, &str)> = objects.iter().map(|o| (words(o), *o)).filter(|(w, _)| !w.is_empty()).collect();
    // Longest names first, so `red block` is not read as a `block` object.
    names.sort_by(|a, b| b.0.len().cmp(&a.0.len()).then(a.1.cmp(b.1)));
    let class = |name: &[String], object: &str| -> String {
        let last = name.last().map(String::as_str).unwrap_or("");
        let shared = objects.iter().filter(|o| words(o).last().map(String::as_str) == Some(last)).count() > 1;
        if shared && name.len() > 1 {
            last.to_string()
        } else {
            words(object).join("_")
        }
    };
    let (mut out, mut mentions) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < ws.len() {
        match names.iter().find(|(n, _)| ws[i..].starts_with(n)) {
            Some((n, o)) => {
                mentions.push(Mention { object: o.to_string(), at: i });
                out.push(class(n, o));
                i += n.len();
            }
            None => {
                out.push(ws[i].clone());
                i += 1;
            }
        }
    }
    Reading { task: out.join("_"), mentions }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CALVIN: &[&str] = &["table", "drawer", "slider", "red-block", "blue-block", "pink-block", "led", "lightbulb"];

    #[test]
    fn per_object_labels_group_into_the_papers_tasks() {
        let r = read("lift_red_block_table", CALVIN);
        assert_eq!(r.task, "lift_block_table");
        assert_eq!(r.mentions.iter().map(|m| m.object.as_str()).collect::<Vec<_>>(), ["red-block", "table"]);
        assert_eq!(read("lift_pink_block_table", CALVIN).task, "lift_block_table");
        assert_eq!(read("rotate_blue_block_right", CALVIN).task, "rotate_block_right");
        assert_eq!(read("place_in_drawer", CALVIN).task, "place_in_drawer");
        assert_eq!(read("Lift the red block from the table.", CALVIN).task, "lift_block_from_table");
        // What `bladec sim demos` writes: the behavior's words and its arguments.
        assert_eq!(read("lift block table red block table", CALVIN).task, "lift_block_table_block_table");
        assert_eq!(read("turn on led led", CALVIN).task, "turn_on_led_led");
    }
}
