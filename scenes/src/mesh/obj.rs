//! placeholder
use super::{LoadOptions, Mesh};
use crate::error::{Error, Result};
use std::path::Path;
pub fn load(path: &Path, _o: &LoadOptions) -> Result<Mesh> {
    Err(Error::format(path, "file", "OBJ reader not built yet"))
}
