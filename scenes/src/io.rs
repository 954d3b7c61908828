//! File helpers shared by every writer: atomic replacement and reads with the path in the error.

use std::fs;
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, flushed and
/// synced, then renamed over `path`. A reader (or a process killed half-way) sees either the
/// old file or the new one, never a partial file. Missing parent folders are created.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Like [`write_atomic`], with the content produced by `fill` into a buffered writer.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let file_name = path
        .file_name()
        .ok_or_else(|| Error::Invalid(format!("{}: not a file path", path.display())))?;
    // The temporary name is unique per process and call, so parallel writers of different
    // files never collide, and a leftover from a killed run is recognisable by its suffix.
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(
        ".{}.{}-{}.tmp",
        file_name.to_string_lossy(),
        std::process::id(),
        n
    ));
    let result = (|| {
        let file = fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    fs::rename(&tmp, path).map_err(|e| {
        let _ = fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// Reads a whole file as UTF-8 text, naming the file in the error.
pub fn read_text(path: &Path) -> Result<String> {
    fs::read_to_string(path).map_err(|e| Error::io(path, e))
}

/// Reads a whole file as bytes, naming the file in the error.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    fs::read(path).map_err(|e| Error::io(path, e))
}

/// Parses a JSON file into `T`, with line and column in the error.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    // Straight from the text: errors keep their line and column, and large files (scene_gt,
    // models_info) are not built as a `Value` first.
    let text = read_text(path)?;
    serde_json::from_str(&text).map_err(|e| Error::json(path, &e))
}

/// [`read_json`] with `upgrade` applied to the document first: how files written before a
/// field existed get it (see [`fill_missing`]).
pub fn read_json_upgraded<T: serde::de::DeserializeOwned>(
    path: &Path,
    upgrade: impl FnOnce(&mut serde_json::Value),
) -> Result<T> {
    let text = read_text(path)?;
    let mut value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| Error::json(path, &e))?;
    upgrade(&mut value);
    serde_json::from_value(value).map_err(|e| Error::format(path, "document", e.to_string()))
}

/// Copies each of `keys` that the JSON object `doc` lacks from the object `defaults`. burn's
/// `Config` derive reads no serde defaults, so a field added to a config type would make every
/// file written before it unreadable; its owner lists such fields here, with their defaults.
/// Only the named keys are filled, so a file that lacks a field it always needed still fails,
/// by name. Anything that is not an object is left alone.
pub fn fill_missing(doc: &mut serde_json::Value, defaults: &serde_json::Value, keys: &[&str]) {
    let (Some(doc), Some(defaults)) = (doc.as_object_mut(), defaults.as_object()) else {
        return;
    };
    for &key in keys {
        if let (false, Some(v)) = (doc.contains_key(key), defaults.get(key)) {
            doc.insert(key.to_string(), v.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_named_missing_keys_are_filled() {
        let defaults = serde_json::json!({"a": 1, "b": 2, "c": 3});
        let mut doc = serde_json::json!({"a": 10});
        fill_missing(&mut doc, &defaults, &["a", "b", "z"]);
        assert_eq!(doc, serde_json::json!({"a": 10, "b": 2}));
        let mut not_object = serde_json::json!([1]);
        fill_missing(&mut not_object, &defaults, &["a"]);
        assert_eq!(not_object, serde_json::json!([1]));
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = fs::read_dir(p.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn failed_fill_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"old").unwrap();
        let err = write_atomic_with(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("a.txt"), "{err}");
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn unwritable_folder_is_an_error_naming_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let blocker = dir.path().join("file");
        fs::write(&blocker, b"x").unwrap();
        let err = write_atomic(&blocker.join("inner.txt"), b"y").unwrap_err();
        assert!(err.to_string().contains("file"), "{err}");
    }
}
