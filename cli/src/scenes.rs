//! Where `--scene` finds a scene and its tasks. A name (`calvin`,
//! `boil-water`, `make-tea`) is one of the shipped scenes, built into the
//! binary (see `build.rs`), so it works from any working directory; a path
//! (to a `scene.toml`, or to a folder holding one) reads the user's files.
//! Either way a scene is a folder: `scene.toml`, `domain.bpddl`,
//! `problems/taskN.bpddl` and optionally `truth/taskN.bpddl`.

use std::path::{Path, PathBuf};

/// A scene folder compiled into the binary: paths relative to the folder
/// and their texts.
pub struct ShippedScene {
    pub name: &'static str,
    pub files: &'static [(&'static str, &'static str)],
}

include!(concat!(env!("OUT_DIR"), "/shipped_scenes.rs"));

/// The folder a scene's files come from.
pub enum SceneRoot {
    /// A folder on disk and the scene file in it (`scene.toml`, or the `.toml` file given).
    Dir {
        dir: PathBuf,
        scene: PathBuf,
    },
    Shipped(&'static ShippedScene),
}

/// One file of a scene: the name shown in messages, and its text.
pub struct SceneFile {
    pub name: String,
    pub text: String,
}

/// The names of the shipped scenes, sorted.
pub fn shipped_names() -> Vec<&'static str> {
    SHIPPED.iter().map(|s| s.name).collect()
}

impl SceneRoot {
    /// Resolves `--scene ARG`: a shipped name, else a path to a
    /// `scene.toml` or to a folder with one.
    pub fn resolve(arg: &str) -> Result<SceneRoot, String> {
        let looks_like_path = arg.contains('/') || arg.contains(std::path::MAIN_SEPARATOR) || arg.ends_with(".toml");
        if !looks_like_path {
            if let Some(s) = SHIPPED.iter().find(|s| s.name == arg) {
                return Ok(SceneRoot::Shipped(s));
            }
        }
        let path = Path::new(arg);
        if path.is_dir() && path.join("scene.toml").is_file() {
            return Ok(SceneRoot::Dir { dir: path.to_path_buf(), scene: path.join("scene.toml") });
        }
        if path.is_file() {
            let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).map_or_else(|| PathBuf::from("."), Path::to_path_buf);
            return Ok(SceneRoot::Dir { dir, scene: path.to_path_buf() });
        }
        let shipped = shipped_names().join(", ");
        Err(if looks_like_path {
            format!("no scene at `{arg}`: give a `scene.toml` or a folder holding one (shipped scenes by name: {shipped})")
        } else {
            format!("no shipped scene `{arg}` (the shipped scenes: {shipped}); a scene of your own is given by its path, e.g. `--scene my-scene/scene.toml`")
        })
    }

    /// The file at `rel` (`/`-separated, relative to the scene folder), or
    /// `None` if the scene has none there.
    pub fn file(&self, rel: &str) -> Result<Option<SceneFile>, String> {
        match self {
            SceneRoot::Shipped(s) => {
                Ok(s.files.iter().find(|(p, _)| *p == rel).map(|(p, text)| SceneFile { name: format!("<built-in {}>/{p}", s.name), text: text.to_string() }))
            }
            SceneRoot::Dir { dir, scene } => {
                let path = if rel == "scene.toml" { scene.clone() } else { dir.join(rel) };
                if !path.exists() {
                    return Ok(None);
                }
                crate::files::read_text(&path).map(|text| Some(SceneFile { name: path.display().to_string(), text })).map_err(|e| e.to_string())
            }
        }
    }

    /// Where a file of the scene is, for messages ("does not exist").
    pub fn describe(&self, rel: &str) -> String {
        match self {
            SceneRoot::Shipped(s) => format!("<built-in {}>/{rel}", s.name),
            SceneRoot::Dir { dir, .. } => dir.join(rel).display().to_string(),
        }
    }

    /// The task numbers N of its `problems/taskN.bpddl`, sorted.
    pub fn tasks(&self) -> Vec<u32> {
        let task = |name: &str| name.strip_prefix("task")?.strip_suffix(".bpddl")?.parse::<u32>().ok();
        let mut out: Vec<u32> = match self {
            SceneRoot::Shipped(s) => s.files.iter().filter_map(|(p, _)| task(p.strip_prefix("problems/")?)).collect(),
            SceneRoot::Dir { dir, .. } => std::fs::read_dir(dir.join("problems"))
                .into_iter()
                .flatten()
                .filter_map(|e| e.ok())
                .filter_map(|e| e.file_name().to_str().and_then(task))
                .collect(),
        };
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The stems of task `n`'s variations, `problems/taskN-LABEL.bpddl`
    /// (the paper's task variations: another block colour, the slider the
    /// other way), sorted.
    pub fn variations(&self, n: u32) -> Vec<String> {
        let prefix = format!("task{n}-");
        let stem = |name: &str| name.strip_suffix(".bpddl").filter(|s| s.starts_with(&prefix) && s.len() > prefix.len()).map(str::to_string);
        let mut out: Vec<String> = match self {
            SceneRoot::Shipped(s) => s.files.iter().filter_map(|(p, _)| stem(p.strip_prefix("problems/")?)).collect(),
            SceneRoot::Dir { dir, .. } => std::fs::read_dir(dir.join("problems"))
                .into_iter()
                .flatten()
                .filter_map(|e| e.ok())
                .filter_map(|e| e.file_name().to_str().and_then(stem))
                .collect(),
        };
        out.sort_unstable();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_scenes_are_built_in_with_their_tasks() {
        assert_eq!(shipped_names(), ["boil-water", "calvin", "make-tea"]);
        let calvin = SceneRoot::resolve("calvin").expect("shipped");
        assert_eq!(calvin.tasks(), [1, 2, 3, 4, 5, 6]);
        assert_eq!(calvin.variations(4), ["task4-blue", "task4-pink"]);
        assert!(calvin.variations(1).is_empty());
        assert!(calvin.file("scene.toml").ok().flatten().is_some_and(|f| f.text.contains("[predicates]")));
        let tea = SceneRoot::resolve("make-tea").expect("shipped");
        assert!(tea.file("truth/task7.bpddl").ok().flatten().is_some());
        assert!(tea.file("truth/task1.bpddl").ok().flatten().is_none());
    }

    #[test]
    fn unknown_names_list_the_shipped_scenes() {
        let e = SceneRoot::resolve("kitchen").err().unwrap_or_default();
        assert!(e.contains("boil-water, calvin, make-tea"), "{e}");
        let e = SceneRoot::resolve("no/such/scene.toml").err().unwrap_or_default();
        assert!(e.contains("no scene at `no/such/scene.toml`"), "{e}");
    }
}
