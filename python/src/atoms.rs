//! Ground atoms as Python strings, made once per vocabulary. Perception
//! reads every atom of every observation and answers with atom texts, so
//! formatting `(pred arg ...)` and parsing it back on each call would cost
//! more than the call itself; instead each atom gets a small id the first
//! time it is seen, with its text kept as a Python `str`. Handing a text
//! out is then a reference count, and reading back one of the very strings
//! handed out is a pointer lookup; other spellings go through a Python dict
//! (the string's cached hash) and, the first time only, the parser. The
//! Rust-side maps hash with `rustc-hash` (keys are small integers and ids:
//! no untrusted input to defend against).

use bladec_runtime::{Atom, AtomReading, Vocabulary};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::sync::MutexExt;
use pyo3::types::{PyDict, PyString};
use rustc_hash::FxHashMap;
use std::sync::{Arc, Mutex, MutexGuard};

/// The atoms of one vocabulary seen so far, by id.
#[derive(Debug)]
pub struct AtomNames {
    pub vocab: Arc<Vocabulary>,
    table: Mutex<Table>,
}

/// The table itself; every access holds the GIL (the texts are Python
/// objects), and the mutex only makes that checkable.
#[derive(Debug)]
pub struct Table {
    ids: FxHashMap<Atom, u32>,
    keys: Vec<Atom>,
    texts: Vec<Py<PyString>>,
    /// The address of each text in `texts`: those strings live as long as
    /// the table, so an address cannot be reused by another object.
    by_address: FxHashMap<usize, u32>,
    /// Any spelling read back so far (`str` -> id).
    by_text: Py<PyDict>,
}

impl AtomNames {
    pub fn new(py: Python<'_>, vocab: Arc<Vocabulary>) -> Arc<Self> {
        let table =
            Table { ids: FxHashMap::default(), keys: Vec::new(), texts: Vec::new(), by_address: FxHashMap::default(), by_text: PyDict::new(py).unbind() };
        Arc::new(AtomNames { vocab, table: Mutex::new(table) })
    }

    /// The table, for a batch of lookups under one lock.
    pub fn lock<'a>(&'a self, py: Python<'_>) -> MutexGuard<'a, Table> {
        // A panic while the lock was held leaves the table consistent
        // (each insertion completes before its id is used).
        self.table.lock_py_attached(py).unwrap_or_else(|e| e.into_inner())
    }
}

impl Table {
    /// The id of `atom`, given one now if it is new.
    pub fn id(&mut self, py: Python<'_>, vocab: &Vocabulary, atom: &Atom) -> u32 {
        if let Some(&id) = self.ids.get(atom) {
            return id;
        }
        let id = self.keys.len() as u32;
        let text = PyString::new(py, &vocab.atom_text(atom)).unbind();
        self.by_address.insert(text.as_ptr() as usize, id);
        self.texts.push(text);
        self.keys.push(atom.clone());
        self.ids.insert(atom.clone(), id);
        id
    }

    pub fn key(&self, id: u32) -> &Atom {
        &self.keys[id as usize]
    }

    pub fn text<'py>(&self, py: Python<'py>, id: u32) -> Bound<'py, PyString> {
        self.texts[id as usize].bind(py).clone()
    }

    /// The id of the atom a Python string names; the error says what is
    /// wrong with an unknown or malformed one.
    pub fn read(&mut self, py: Python<'_>, vocab: &Vocabulary, text: &Bound<'_, PyString>) -> PyResult<u32> {
        if let Some(&id) = self.by_address.get(&(text.as_ptr() as usize)) {
            return Ok(id);
        }
        if let Some(id) = self.by_text.bind(py).get_item(text)? {
            return id.extract();
        }
        let key = vocab.parse_atom(&text.to_cow()?).map_err(PyValueError::new_err)?;
        let id = self.id(py, vocab, &key);
        self.by_text.bind(py).set_item(text, id)?;
        Ok(id)
    }

    /// A reading of atom `id`.
    pub fn reading(&self, id: u32, value: bool, confidence: f32) -> AtomReading {
        AtomReading { atom: self.keys[id as usize].clone(), value, confidence }
    }
}
