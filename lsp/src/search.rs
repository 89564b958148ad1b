//! `workspace/symbol`: the definitions of every file the server knows (the
//! open documents and the `.bpddl`/`.pddl` files of the workspace folders),
//! matched against the query as the editor's fuzzy finders do: the query's
//! characters in order, case-insensitively; prefix matches first.

use crate::outline::outline;
use crate::world::World;
use lsp_types::{DocumentSymbol, Location, SymbolInformation, SymbolKind, Url};

/// At most this many answers (the editor refines the query as one types).
const MAX_RESULTS: usize = 256;

/// Whether `query` is a subsequence of `name` (both lowercase ASCII-folded).
fn fuzzy(name: &str, query: &str) -> bool {
    let mut chars = name.chars().map(|c| c.to_ascii_lowercase());
    query.chars().map(|c| c.to_ascii_lowercase()).all(|q| chars.any(|c| c == q))
}

/// Lower is better: exact, prefix, substring, scattered.
fn rank(name: &str, query: &str) -> u8 {
    let (n, q) = (name.to_ascii_lowercase(), query.to_ascii_lowercase());
    if n == q {
        0
    } else if n.starts_with(&q) {
        1
    } else if n.contains(&q) {
        2
    } else {
        3
    }
}

#[allow(deprecated)] // `deprecated` is a required field of the struct
fn flatten(uri: &Url, container: Option<&str>, syms: Vec<DocumentSymbol>, query: &str, out: &mut Vec<(u8, SymbolInformation)>) {
    for s in syms {
        // Problem sections (the goal) are places, not names.
        if s.kind != SymbolKind::EVENT && fuzzy(&s.name, query) {
            out.push((
                rank(&s.name, query),
                SymbolInformation {
                    name: s.name.clone(),
                    kind: s.kind,
                    tags: None,
                    deprecated: None,
                    location: Location { uri: uri.clone(), range: s.selection_range },
                    container_name: container.map(str::to_string),
                },
            ));
        }
        if let Some(children) = s.children {
            flatten(uri, Some(&s.name), children, query, out);
        }
    }
}

pub fn symbols(world: &World, query: &str) -> Vec<SymbolInformation> {
    let query = query.trim();
    let mut out = Vec::new();
    for (i, e) in world.files.iter().enumerate() {
        if !e.removed {
            flatten(&e.uri, None, outline(world, i), query, &mut out);
        }
    }
    // Stable: equally good matches stay in file and declaration order.
    out.sort_by_key(|(r, _)| *r);
    out.truncate(MAX_RESULTS);
    out.into_iter().map(|(_, s)| s).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fuzzy_matching_and_ranking() {
        assert!(fuzzy("open-drawer", "odr"));
        assert!(fuzzy("Open-Drawer", "OPEN"));
        assert!(!fuzzy("open-drawer", "rdo"));
        assert!(fuzzy("anything", ""));
        let mut names = vec!["reopen", "open-drawer", "open", "o-p-e-n"];
        names.sort_by_key(|n| rank(n, "open"));
        assert_eq!(names, vec!["open", "open-drawer", "reopen", "o-p-e-n"]);
    }
}
