//! [`Name`]: a short text that many fingerprints repeat (the floor's ID, the receiver's name, often the time).
//! One shared allocation for all that hold the same text: a million fingerprints of one floor hold one `"0"`,
//! not a million (a `String` a field cost 56 bytes a fingerprint and three allocations). Reads and compares
//! as a `&str`; on disk it is a plain string.

use std::fmt;
use std::ops::Deref;
use std::sync::Arc;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

#[derive(Clone, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Name(Arc<str>);

impl Name {
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// This text, sharing `previous`'s allocation when the text is the same (how a reader of many lines
    /// keeps one copy of a repeated name).
    pub fn reuse(text: &str, previous: &mut Option<Name>) -> Self {
        match previous {
            Some(p) if p.as_str() == text => p.clone(),
            _ => {
                let name = Self::from(text);
                *previous = Some(name.clone());
                name
            }
        }
    }
}

impl Deref for Name {
    type Target = str;
    fn deref(&self) -> &str {
        &self.0
    }
}

impl AsRef<str> for Name {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

impl std::borrow::Borrow<str> for Name {
    fn borrow(&self) -> &str {
        &self.0
    }
}

impl From<&str> for Name {
    fn from(text: &str) -> Self {
        Self(Arc::from(text))
    }
}

impl From<String> for Name {
    fn from(text: String) -> Self {
        Self(Arc::from(text))
    }
}

impl From<&String> for Name {
    fn from(text: &String) -> Self {
        Self(Arc::from(text.as_str()))
    }
}

impl PartialEq<str> for Name {
    fn eq(&self, other: &str) -> bool {
        &*self.0 == other
    }
}

impl PartialEq<&str> for Name {
    fn eq(&self, other: &&str) -> bool {
        &*self.0 == *other
    }
}

impl PartialEq<String> for Name {
    fn eq(&self, other: &String) -> bool {
        *self.0 == **other
    }
}

impl PartialEq<Name> for String {
    fn eq(&self, other: &Name) -> bool {
        **self == *other.0
    }
}

impl PartialEq<Name> for &str {
    fn eq(&self, other: &Name) -> bool {
        **self == *other.0
    }
}

impl fmt::Display for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl fmt::Debug for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&*self.0, f)
    }
}

impl Serialize for Name {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.0)
    }
}

impl<'de> Deserialize<'de> for Name {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        String::deserialize(deserializer).map(Self::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_reads_compares_and_shares_like_text() {
        let mut last = None;
        let a = Name::reuse("floor 1", &mut last);
        let b = Name::reuse("floor 1", &mut last);
        assert!(Arc::ptr_eq(&a.0, &b.0));
        let c = Name::reuse("floor 2", &mut last);
        assert_eq!(c, "floor 2");
        assert_eq!("floor 1", a);
        assert_eq!(a, String::from("floor 1"));
        assert_eq!(format!("{a} {a:?}"), "floor 1 \"floor 1\"");
        assert_eq!(ron::to_string(&a).unwrap(), "\"floor 1\"");
        assert_eq!(ron::from_str::<Name>("\"é \\\"q\\\"\"").unwrap(), "é \"q\"");
    }
}
