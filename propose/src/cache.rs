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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use serde_json::json;

    #[test]
    fn the_key_is_stable_across_runs_and_builds() {
        // SHA-256 of `{"messages":[{"content":"hi","role":"user"}],"model":"m","n":1,"seed":0,"temperature":0.0}`,
        // computed independently (sha256sum): a key that changed would
        // orphan every cache made before.
        let r = json!({"model": "m", "messages": [{"role": "user", "content": "hi"}], "temperature": 0.0, "n": 1, "seed": 0});
        assert_eq!(r.to_string(), r#"{"messages":[{"content":"hi","role":"user"}],"model":"m","n":1,"seed":0,"temperature":0.0}"#);
        assert_eq!(key(&r), "7d3fbd87b76129417ae729e14903ddb2c4db161fe0e870eb3eadbe4ac93beafc");
    }

    proptest! {
        #[test]
        fn the_key_ignores_field_order_and_tells_requests_apart(model in "[a-z0-9-]{1,12}", a in "\\PC{0,40}", b in "\\PC{0,40}", t in 0.0f64..2.0, seed in any::<u64>()) {
            let one = json!({"model": model, "messages": [{"role": "user", "content": a}], "temperature": t, "seed": seed});
            let mut other = serde_json::Map::new();
            other.insert("seed".into(), seed.into());
            other.insert("temperature".into(), t.into());
            other.insert("messages".into(), json!([{"content": a, "role": "user"}]));
            other.insert("model".into(), model.clone().into());
            prop_assert_eq!(key(&one), key(&serde_json::Value::Object(other)));
            let k = key(&one);
            prop_assert_eq!(k.len(), 64);
            prop_assert!(k.bytes().all(|c| c.is_ascii_hexdigit()));
            if a != b {
                let changed = json!({"model": model, "messages": [{"role": "user", "content": b}], "temperature": t, "seed": seed});
                prop_assert_ne!(k.clone(), key(&changed));
            }
            let reseeded = json!({"model": model, "messages": [{"role": "user", "content": a}], "temperature": t, "seed": seed.wrapping_add(1)});
            prop_assert_ne!(k, key(&reseeded));
        }
    }
}
