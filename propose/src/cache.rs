//! Every exchange with the model is kept under a hash of its request, so a
//! rerun is reproducible and can run offline. The store is a trait: the
//! CLI keeps entries as files in `--cache DIR`, written atomically; tests
//! use [`MemoryStore`].

use sha2::{Digest, Sha256};
use std::cell::RefCell;
use std::collections::HashMap;

/// Where cached answers live, by key.
pub trait Store {
    fn get(&self, key: &str) -> Option<String>;
    fn put(&self, key: &str, value: &str) -> std::io::Result<()>;
}

/// A store in memory (tests, and runs without `--cache`).
#[derive(Default)]
pub struct MemoryStore {
    entries: RefCell<HashMap<String, String>>,
}

impl Store for MemoryStore {
    fn get(&self, key: &str) -> Option<String> {
        self.entries.borrow().get(key).cloned()
    }

    fn put(&self, key: &str, value: &str) -> std::io::Result<()> {
        self.entries.borrow_mut().insert(key.to_string(), value.to_string());
        Ok(())
    }
}

/// The cache key of a request body: hex SHA-256 of its canonical JSON
/// (serde_json writes object keys in sorted order). The base URL is left
/// out, so a cache made against one server replays against another
/// serving the same model.
pub fn key(request: &serde_json::Value) -> String {
    let digest = Sha256::digest(request.to_string().as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}
