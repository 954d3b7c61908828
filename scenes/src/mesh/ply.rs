//! placeholder
use super::Mesh;
use crate::error::{Error, Result};
use std::path::Path;
pub fn load(path: &Path) -> Result<Mesh> {
    Err(Error::format(path, "file", "PLY reader not built yet"))
}
