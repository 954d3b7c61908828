//! What [`Catalogue::load`](super::Catalogue::load) loads: [`CatalogueOptions`] and the
//! [`ObjectRef`] that selects an object by id or name.

use std::str::FromStr;

use super::dataset::Dataset;
use crate::mesh::LoadOptions;

/// An object chosen by BOP id or by name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ObjectRef {
    Id(u32),
    Name(String),
}

impl FromStr for ObjectRef {
    type Err = std::convert::Infallible;
    /// A string of digits is an id, anything else a name.
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        let s = s.trim();
        Ok(match s.parse::<u32>() {
            Ok(id) if s.bytes().all(|b| b.is_ascii_digit()) => ObjectRef::Id(id),
            _ => ObjectRef::Name(s.to_string()),
        })
    }
}

impl From<u32> for ObjectRef {
    fn from(id: u32) -> Self {
        ObjectRef::Id(id)
    }
}

impl From<&str> for ObjectRef {
    fn from(s: &str) -> Self {
        s.parse().unwrap_or_else(|never| match never {})
    }
}

/// Options for [`Catalogue::load`](super::Catalogue::load).
#[derive(Debug, Clone, Default)]
pub struct CatalogueOptions {
    /// Load only these objects (by id or name); `None` loads all. Unknown ones are an error
    /// listing the valid ones.
    pub objects: Option<Vec<ObjectRef>>,
    /// Texture size limit and whether to decode textures at all.
    pub mesh: LoadOptions,
    /// The name table for a BOP folder; `None` recognises it from the folder name.
    pub dataset: Option<Dataset>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digits_are_ids_and_anything_else_a_name() {
        assert_eq!(ObjectRef::from("12"), ObjectRef::Id(12));
        assert_eq!(ObjectRef::from("ape"), ObjectRef::Name("ape".into()));
        assert_eq!(ObjectRef::from("+3"), ObjectRef::Name("+3".into()));
    }
}
