//! The object names file of a BOP models folder ([`OBJECT_NAMES_FILE`]): reading it and
//! writing it.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};
use crate::model::ObjectModel;

/// `{"6": "banana", ...}`: the object names of a BOP models folder, which BOP itself does not
/// store. Read from the models folder or the dataset folder above it.
pub const OBJECT_NAMES_FILE: &str = "object_names.json";

/// The most bytes an [`OBJECT_NAMES_FILE`] may have (a name per object, a few thousand objects).
const MAX_NAMES_FILE_BYTES: u64 = 1 << 20;

/// The names in [`OBJECT_NAMES_FILE`] of `models` or its parent, by id; empty without one.
pub(super) fn read_object_names(models: &Path) -> Result<BTreeMap<u32, String>> {
    let Some(path) = [Some(models), models.parent()]
        .into_iter()
        .flatten()
        .map(|d| d.join(OBJECT_NAMES_FILE))
        .find(|p| p.is_file())
    else {
        return Ok(BTreeMap::new());
    };
    let size = std::fs::metadata(&path)
        .map_err(|e| Error::io(&path, e))?
        .len();
    if size > MAX_NAMES_FILE_BYTES {
        return Err(Error::format(
            &path,
            "document",
            format!("{size} bytes; expected at most {MAX_NAMES_FILE_BYTES}"),
        ));
    }
    let raw: BTreeMap<String, String> = crate::io::read_json(&path)?;
    let mut names = BTreeMap::new();
    for (key, name) in raw {
        let id = key
            .parse::<u32>()
            .ok()
            .filter(|&id| id >= 1)
            .ok_or_else(|| {
                Error::format(
                    &path,
                    format!("key {key:?}"),
                    "expected a BOP object id (a whole number >= 1)",
                )
            })?;
        if name.trim().is_empty() {
            return Err(Error::format(
                &path,
                format!("object \"{key}\""),
                "an empty name; expected the object's name",
            ));
        }
        names.insert(id, name);
    }
    Ok(names)
}

/// Writes `dir/`[`OBJECT_NAMES_FILE`]: every object's name by id.
pub(super) fn write_object_names(dir: &Path, objects: &[ObjectModel]) -> Result<()> {
    let names: BTreeMap<String, &str> = objects
        .iter()
        .map(|m| (m.id.to_string(), m.name.as_str()))
        .collect();
    let mut text = serde_json::to_string_pretty(&names)
        .map_err(|e| Error::Invalid(format!("object names: {e}")))?;
    text.push('\n');
    crate::io::write_atomic(&dir.join(OBJECT_NAMES_FILE), text.as_bytes())
}
