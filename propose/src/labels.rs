//! Language annotations as tasks. A label such as `lift_red_block_table`
//! or "lift the red block from the table" names one occurrence; the
//! behavior is the task with the object specifics taken out, as the
//! paper's prompts group them (`lift_red_block_table`,
//! `lift_blue_block_table` -> `lift_block_table`).
//!
//! A label is split into lowercase words (on `_`, `-`, spaces and
//! punctuation; the articles a, an, the dropped). Object names are found
//! in it, longest first (`red-block` is the words `red block`; a plural
//! such as `blocks` matches `block`): each mention is kept for argument
//! mapping and replaced by the object's class word: the last word of its
//! name when other objects share it (`red-block`, `blue-block` ->
//! `block`), else the name itself (`table`).
//!
//! Labels that describe one task in different words are grouped by a
//! [`key`]: the reading's words without filler (`please`, `from`, `to`,
//! ...), each in its singular, `into`/`onto` read as `in`/`on`, in any
//! order. "Lift the red block from the table" and `lift_blue_block_table`
//! share the key `block lift table`. What the key cannot decide (two
//! sentences over the same objects in different words, "pick up ..." and
//! "lift ...") is [`ambiguous`], and the caller asks the model.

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
    /// The class words of the mentions, in order (`block`, `table`).
    pub classes: Vec<String>,
}

fn words(s: &str) -> Vec<String> {
    s.split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).map(|w| w.to_lowercase()).filter(|w| !matches!(w.as_str(), "a" | "an" | "the")).collect()
}

/// The singular of an English noun, by the regular rules only (`blocks`
/// -> `block`, `boxes` -> `box`, `batteries` -> `battery`); words ending in
/// `ss`, `us` or `is`, and short words, are left alone (`glass`, `is`).
pub fn singular(w: &str) -> String {
    if w.len() <= 3 || !w.is_ascii() {
        return w.to_string();
    }
    if let Some(stem) = w.strip_suffix("ies") {
        return format!("{stem}y");
    }
    for suffix in ["sses", "ches", "shes", "xes", "zes"] {
        if w.ends_with(suffix) {
            return w[..w.len() - 2].to_string();
        }
    }
    if w.ends_with('s') && !w.ends_with("ss") && !w.ends_with("us") && !w.ends_with("is") {
        return w[..w.len() - 1].to_string();
    }
    w.to_string()
}

/// Reads `label` against the object names of its demo.
pub fn read(label: &str, objects: &[&str]) -> Reading {
    let ws = words(label);
    let singular_ws: Vec<String> = ws.iter().map(|w| singular(w)).collect();
    let mut names: Vec<(Vec<String>, &str)> =
        objects.iter().map(|o| (words(o).iter().map(|w| singular(w)).collect::<Vec<_>>(), *o)).filter(|(w, _)| !w.is_empty()).collect();
    // Longest names first, so `red block` is not read as a `block` object.
    names.sort_by(|a, b| b.0.len().cmp(&a.0.len()).then(a.1.cmp(b.1)));
    let class = |name: &[String], object: &str| -> String {
        let last = name.last().map(String::as_str).unwrap_or("");
        let shared = objects.iter().filter(|o| words(o).last().map(|w| singular(w)).as_deref() == Some(last)).count() > 1;
        if shared && name.len() > 1 {
            last.to_string()
        } else {
            words(object).join("_")
        }
    };
    let (mut out, mut mentions, mut classes) = (Vec::new(), Vec::new(), Vec::new());
    let mut i = 0;
    while i < ws.len() {
        match names.iter().find(|(n, _)| singular_ws[i..].starts_with(n)) {
            Some((n, o)) => {
                mentions.push(Mention { object: o.to_string(), at: i });
                let c = class(n, o);
                out.push(c.clone());
                classes.push(c);
                i += n.len();
            }
            None => {
                out.push(ws[i].clone());
                i += 1;
            }
        }
    }
    Reading { task: out.join("_"), mentions, classes }
}

/// Words that do not change which task a label names.
const FILLER: &[&str] =
    &["please", "then", "now", "just", "and", "of", "to", "from", "with", "it", "its", "that", "this", "carefully", "gently", "slowly", "robot", "you"];

/// The grouping key of a reading: its task words without filler, in the
/// singular, `into`/`onto`/`inside` read as `in`/`on`/`in`, sorted (word
/// order does not change the task: "pick the block up", "pick up the
/// block").
pub fn key(reading: &Reading) -> Vec<String> {
    let mut k: Vec<String> = reading
        .task
        .split('_')
        .filter(|w| !w.is_empty() && !FILLER.contains(w))
        .map(|w| match w {
            "into" | "inside" => "in".to_string(),
            "onto" => "on".to_string(),
            w => singular(w),
        })
        .collect();
    k.sort();
    k
}

/// Whether a label reads as a sentence (words separated by spaces), not
/// an identifier such as `lift_red_block_table`: identifiers are taken as
/// the annotator's own task names and never merged by the model.
pub fn is_sentence(label: &str) -> bool {
    label.split_whitespace().count() > 1
}

/// Word pairs that tell two tasks apart whatever else their labels say.
const OPPOSITES: &[(&str, &str)] = &[("left", "right"), ("on", "off"), ("open", "close"), ("up", "down"), ("in", "out"), ("clockwise", "counterclockwise")];

/// Whether two labels' keys may still name one task: they mention the
/// same classes of objects (as multisets), their words differ, and no
/// pair of opposites (left/right, on/off, open/close, ...) sets them apart.
pub fn ambiguous(a_key: &[String], a_classes: &[String], b_key: &[String], b_classes: &[String]) -> bool {
    let sorted = |c: &[String]| {
        let mut c = c.to_vec();
        c.sort();
        c
    };
    if a_key == b_key || sorted(a_classes) != sorted(b_classes) {
        return false;
    }
    let has = |k: &[String], w: &str| k.iter().any(|x| x == w || x.strip_suffix('d') == Some(w) || x.strip_suffix("ed") == Some(w));
    !OPPOSITES.iter().any(|(x, y)| (has(a_key, x) && has(b_key, y) && !has(a_key, y)) || (has(a_key, y) && has(b_key, x) && !has(a_key, x)))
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
        assert_eq!(r.classes, ["block", "table"]);
        assert_eq!(read("lift_pink_block_table", CALVIN).task, "lift_block_table");
        assert_eq!(read("rotate_blue_block_right", CALVIN).task, "rotate_block_right");
        assert_eq!(read("place_in_drawer", CALVIN).task, "place_in_drawer");
        assert_eq!(read("Lift the red block from the table.", CALVIN).task, "lift_block_from_table");
        // What `bladec sim demos` writes: the behavior's words and its arguments.
        assert_eq!(read("lift block table red block table", CALVIN).task, "lift_block_table_block_table");
        assert_eq!(read("turn on led led", CALVIN).task, "turn_on_led_led");
        // Plurals find their objects.
        assert_eq!(read("stack the red blocks", CALVIN).mentions.len(), 1);
    }

    #[test]
    fn keys_drop_filler_plurals_and_word_order() {
        let k = |l: &str| key(&read(l, CALVIN));
        assert_eq!(k("Lift the red block from the table."), k("lift_blue_block_table"));
        assert_eq!(k("please put the pink block into the drawer"), k("put blue block in drawer"));
        assert_eq!(k("pick the red block up"), k("pick up the blue block"));
        assert_ne!(k("turn on the led"), k("turn off the led"));
        assert_ne!(k("lift the red block from the table"), k("lift the red block from the drawer"));
        assert_eq!(singular("batteries"), "battery");
        assert_eq!(singular("boxes"), "box");
        assert_eq!(singular("glass"), "glass");
        assert_eq!(singular("is"), "is");
    }

    #[test]
    fn only_same_objects_in_other_words_are_ambiguous() {
        let r = |l: &str| {
            let r = read(l, CALVIN);
            (key(&r), r.classes)
        };
        let amb = |a: &str, b: &str| {
            let ((ka, ca), (kb, cb)) = (r(a), r(b));
            ambiguous(&ka, &ca, &kb, &cb)
        };
        assert!(amb("pick up the red block from the table", "lift the blue block off the table"));
        assert!(!amb("rotate the red block left", "rotate the red block right"), "opposites tell them apart");
        assert!(!amb("turn on the led", "turn off the led"));
        assert!(!amb("open the drawer", "close the drawer"));
        assert!(!amb("lift the red block from the table", "lift the red block from the drawer"), "other objects");
        assert!(!amb("lift the red block from the table", "Lift the blue block from the table."), "the same key");
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    const VERBS: &[&str] = &["lift", "push", "rotate", "place", "open", "stack", "slide"];
    const COLOURS: &[&str] = &["red", "blue", "pink", "green"];

    proptest! {
        #[test]
        fn reading_never_panics_and_keeps_only_known_objects(label in "\\PC{0,60}", objects in proptest::collection::vec("[a-z]{1,6}(-[a-z]{1,6})?", 0..6)) {
            let names: Vec<&str> = objects.iter().map(String::as_str).collect();
            let r = read(&label, &names);
            prop_assert!(r.mentions.iter().all(|m| objects.contains(&m.object)));
            prop_assert_eq!(r.mentions.len(), r.classes.len());
            let _ = key(&r);
        }

        #[test]
        fn one_task_whatever_the_object_filler_and_word_order(
            verb in proptest::sample::select(VERBS),
            a in proptest::sample::select(COLOURS),
            b in proptest::sample::select(COLOURS),
            filler in proptest::collection::vec(proptest::sample::select(&["the", "a", "please", "from", "to", "then"][..]), 0..3),
            seed in any::<u64>(),
        ) {
            let objects: Vec<String> = COLOURS.iter().map(|c| format!("{c}-block")).chain(["table".to_string()]).collect();
            let names: Vec<&str> = objects.iter().map(String::as_str).collect();
            let plain = format!("{verb}_{a}_block_table");
            // The same task said another way: another block of the class,
            // filler words in between, the words in another order, plural.
            let mut words: Vec<String> = vec![verb.to_string(), b.to_string(), "blocks".to_string(), "table".to_string()];
            // Between the verb and the object, or between the object and the table.
            let at = if seed % 4 < 2 { 1 } else { 3 };
            words.splice(at..at, filler.iter().map(|f| f.to_string()));
            let reordered = if seed % 2 == 0 { words.join(" ") } else { format!("{} {}", words[1..].join(" "), words[0]) };
            let (x, y) = (read(&plain, &names), read(&reordered, &names));
            prop_assert_eq!(&x.task, &format!("{verb}_block_table"));
            prop_assert_eq!(key(&x), key(&y), "{} / {}", plain, reordered);
            prop_assert_eq!(y.mentions.len(), 2, "{}", reordered);
        }
    }
}
