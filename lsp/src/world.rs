//! The server's view of the workspace: every known file (on disk or open in
//! the editor) as a `SourceFile` input of the database, by URI, plus the
//! queries the features share.

use crate::lines::Lines;
use crate::symbols::{self, FileSymbols, Key};
use bladec_compiler::db::{self, Database, SourceFile, Workspace};
use bladec_demo::db::DemoFile;
use bladec_grammar::ast::{self, Document};
use bladec_grammar::{FileId, Span};
use lsp_types::{Location, Position, Url};
use salsa::Setter;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

#[salsa::tracked]
fn file_symbols(db: &dyn salsa::Database, file: SourceFile) -> Arc<FileSymbols> {
    Arc::new(symbols::index(&db::parse_file(db, file).documents))
}

#[salsa::tracked]
fn file_lines(db: &dyn salsa::Database, file: SourceFile) -> Arc<Lines> {
    Arc::new(Lines::new(file.text(db)))
}

pub struct Entry {
    pub uri: Url,
    pub source: SourceFile,
    /// Open in the editor (its text comes from the editor, not the disk).
    pub open: bool,
    /// Closed and gone from disk: out of the workspace (ids are never reused).
    pub removed: bool,
    /// Why the server's copy may differ from the editor's (a change that
    /// could not be applied), until the editor sends the whole text again.
    pub out_of_sync: Option<String>,
}

pub struct World {
    pub db: Database,
    pub ws: Workspace,
    /// `files[i]` has `FileId(i + 1)`; `FileId(0)` is the built-in stdlib.
    pub files: Vec<Entry>,
    by_uri: HashMap<Url, usize>,
    /// The demos of each domain file looked at so far (`None`: it has none).
    pub demos: HashMap<Idx, Option<crate::demos::Setup>>,
    /// One input per demo file read, shared by the domains that use it.
    pub demo_files: HashMap<PathBuf, DemoFile>,
}

/// A file of the world, by index into `World::files`.
pub type Idx = usize;

impl World {
    pub fn new() -> Self {
        let db = Database::default();
        let ws = Workspace::new(&db, Vec::new());
        World { db, ws, files: Vec::new(), by_uri: HashMap::new(), demos: HashMap::new(), demo_files: HashMap::new() }
    }

    pub fn lookup(&self, uri: &Url) -> Option<Idx> {
        self.by_uri.get(uri).copied()
    }

    /// Sets the text of `uri`, adding the file to the workspace if new.
    pub fn set(&mut self, uri: &Url, text: String) -> Idx {
        if let Some(i) = self.lookup(uri) {
            let source = self.files[i].source;
            if source.text(&self.db) != &text {
                source.set_text(&mut self.db).to(text);
            }
            return i;
        }
        let i = self.files.len();
        let source = SourceFile::new(&self.db, FileId(i as u32 + 1), uri.to_string(), text);
        self.files.push(Entry { uri: uri.clone(), source, open: false, removed: false, out_of_sync: None });
        self.by_uri.insert(uri.clone(), i);
        self.update_workspace();
        i
    }

    fn update_workspace(&mut self) {
        let list: Vec<SourceFile> = self.files.iter().filter(|e| !e.removed).map(|e| e.source).collect();
        self.ws.set_files(&mut self.db).to(list);
    }

    /// Takes file `i` out of the workspace (a closed document that is not on disk).
    pub fn remove(&mut self, i: Idx) {
        // Ids stay stable: the entry keeps its slot but leaves the workspace.
        self.files[i].removed = true;
        self.files[i].source.set_text(&mut self.db).to(String::new());
        self.update_workspace();
        self.by_uri.remove(&self.files[i].uri);
    }

    pub fn text(&self, i: Idx) -> &str {
        self.files[i].source.text(&self.db)
    }

    pub fn lines(&self, i: Idx) -> Arc<Lines> {
        file_lines(&self.db, self.files[i].source)
    }

    pub fn symbols(&self, i: Idx) -> Arc<FileSymbols> {
        file_symbols(&self.db, self.files[i].source)
    }

    pub fn documents(&self, i: Idx) -> Arc<db::ParsedFile> {
        db::parse_file(&self.db, self.files[i].source)
    }

    pub fn diagnostics(&self, i: Idx) -> Arc<Vec<bladec_grammar::Diagnostic>> {
        db::file_diagnostics(&self.db, self.ws, self.files[i].source)
    }

    pub fn idx_of(&self, file: FileId) -> Option<Idx> {
        (file.0 as usize).checked_sub(1).filter(|&i| i < self.files.len())
    }

    /// The byte offset of an LSP position in file `i`.
    pub fn offset(&self, i: Idx, pos: Position) -> u32 {
        self.lines(i).offset(self.text(i), pos) as u32
    }

    /// An editor location for a span (`None` in the stdlib).
    pub fn location(&self, span: Span) -> Option<Location> {
        let i = self.idx_of(span.file)?;
        Some(Location { uri: self.files[i].uri.clone(), range: self.lines(i).range(self.text(i), span.start, span.end) })
    }

    pub fn source_of(&self, span: Span) -> Option<&str> {
        let i = self.idx_of(span.file)?;
        self.text(i).get(span.range())
    }

    /// The file defining the domain that `i` belongs to.
    pub fn domain_file(&self, i: Idx) -> Option<Idx> {
        let d = db::domain_for(&self.db, self.ws, self.files[i].source)?;
        self.idx_of(d.file(&self.db))
    }

    /// The domain AST that `i` belongs to.
    pub fn domain_ast(&self, i: Idx) -> Option<(Idx, Arc<db::ParsedFile>)> {
        let d = self.domain_file(i)?;
        let parsed = self.documents(d);
        parsed.documents.iter().any(|doc| matches!(doc, Document::Domain(_))).then_some((d, parsed))
    }

    /// `i`, its domain file and every problem file linked to that domain.
    pub fn family(&self, i: Idx) -> Vec<Idx> {
        let Some(d) = self.domain_file(i) else {
            return vec![i];
        };
        let mut out = vec![d];
        for p in db::problems_of(&self.db, self.ws, self.files[d].source) {
            out.extend(self.idx_of(p.file(&self.db)));
        }
        if !out.contains(&i) {
            out.push(i);
        }
        out
    }

    /// Every occurrence of `key` visible from file `i`: (file, occurrence span, is definition).
    pub fn occurrences(&self, i: Idx, key: &Key) -> Vec<(Idx, Span, bool)> {
        let files = if key.is_global() { self.family(i) } else { vec![i] };
        let mut out = Vec::new();
        for f in files {
            out.extend(self.symbols(f).of(key).map(|o| (f, o.span, o.def)));
        }
        out
    }
}

/// The first domain of a parsed file.
pub fn first_domain(parsed: &db::ParsedFile) -> Option<&ast::Domain> {
    parsed.documents.iter().find_map(|d| match d {
        Document::Domain(d) => Some(d),
        _ => None,
    })
}
