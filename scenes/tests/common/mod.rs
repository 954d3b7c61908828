//! Locating the shared data (real meshes, fixtures) for tests, and copying a tree of it (or of
//! a run folder) where a test may change it.
//!
//! `PAM_SHARED` names the shared folder; otherwise it is `../shared` beside the workspace.
//! `PAM_MESHES` overrides the meshes folder alone. When the data is missing the test is skipped
//! with a message, except under `CI=true`, where missing data is a failure.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The shared folder, if present.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("PAM_SHARED") {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
    };
    dir.is_dir().then_some(dir)
}

/// `shared/<sub>`, or `None` (a skip) when it is missing outside CI; panics under `CI=true`.
pub fn shared(sub: &str) -> Option<PathBuf> {
    let path = if sub == "meshes" || sub.starts_with("meshes/") {
        match std::env::var_os("PAM_MESHES") {
            Some(m) => {
                PathBuf::from(m).join(sub.trim_start_matches("meshes").trim_start_matches('/'))
            }
            None => shared_dir().map(|d| d.join(sub)).unwrap_or_default(),
        }
    } else {
        shared_dir().map(|d| d.join(sub)).unwrap_or_default()
    };
    if path.exists() {
        return Some(path);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("shared data {sub} is missing (looked at {path:?}); set PAM_SHARED or PAM_MESHES");
    }
    eprintln!("skipping: shared data {sub} not found (set PAM_SHARED or PAM_MESHES)");
    None
}

/// A copy of the tree `from` in `to` (created if missing), so that a test can add, change or
/// remove files without touching the original.
pub fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let dest = to.join(entry.file_name());
        if entry.path().is_dir() {
            copy_tree(&entry.path(), &dest);
        } else {
            std::fs::copy(entry.path(), &dest).unwrap();
        }
    }
}
