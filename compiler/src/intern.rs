//! Case-insensitive symbol interning. PDDL names are case-insensitive, so a
//! symbol is keyed by its lowercase form; the first spelling seen is kept for
//! display, so output and diagnostics echo what the user wrote.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use smol_str::SmolStr;
use std::collections::HashMap;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Symbol(pub u32);

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Interner {
    names: Vec<SmolStr>,
    map: HashMap<SmolStr, Symbol>,
}

fn fold(name: &str) -> SmolStr {
    if name.bytes().any(|b| b.is_ascii_uppercase()) {
        SmolStr::new(name.to_ascii_lowercase())
    } else {
        SmolStr::new(name)
    }
}

impl Interner {
    pub fn intern(&mut self, name: &str) -> Symbol {
        let key = fold(name);
        if let Some(&s) = self.map.get(&key) {
            return s;
        }
        let s = Symbol(self.names.len() as u32);
        self.names.push(SmolStr::new(name));
        self.map.insert(key, s);
        s
    }

    /// The symbol of `name`, if it was interned (case-insensitive).
    pub fn get(&self, name: &str) -> Option<Symbol> {
        self.map.get(&fold(name)).copied()
    }

    /// The display spelling of a symbol.
    pub fn resolve(&self, s: Symbol) -> &str {
        self.names.get(s.0 as usize).map_or("<invalid symbol>", |n| n.as_str())
    }

    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

// Serialized as the plain list of names: index = symbol id.
impl Serialize for Interner {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.names.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Interner {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let names: Vec<SmolStr> = Vec::deserialize(d)?;
        let mut i = Interner::default();
        for n in &names {
            i.intern(n);
        }
        if i.len() != names.len() {
            return Err(serde::de::Error::custom("symbol table has duplicate names"));
        }
        Ok(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interning_is_case_insensitive_and_keeps_first_spelling() {
        let mut i = Interner::default();
        let a = i.intern("On-Table");
        assert_eq!(i.intern("on-table"), a);
        assert_eq!(i.get("ON-TABLE"), Some(a));
        assert_eq!(i.resolve(a), "On-Table");
        let json = serde_json::to_string(&i).expect("serializes");
        let back: Interner = serde_json::from_str(&json).expect("deserializes");
        assert_eq!(back.get("on-table"), Some(a));
    }
}
