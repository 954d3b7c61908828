//! An optimiser's state in a checkpoint folder (`optimizer.bpk`, burn's burnpack record), for
//! every trainer: written atomically, read back with an error that names the file and what it
//! should have held.

use std::path::Path;

use burn::optim::ModuleOptimizer;
use burn::tensor::Bytes;

use crate::error::{Result, TrainError};

/// The optimiser's state in a checkpoint folder.
pub const OPTIMIZER_FILE: &str = "optimizer.bpk";

/// Writes `optim`'s state into `dir`.
pub fn save(optim: &ModuleOptimizer, dir: &Path) -> Result<()> {
    let path = dir.join(OPTIMIZER_FILE);
    let bytes = optim
        .into_bytes()
        .map_err(|e| TrainError::Invalid(format!("{}: cannot serialise: {e}", path.display())))?;
    scenes::io::write_atomic(&path, &bytes)?;
    Ok(())
}

/// `fresh` (an optimiser as the run configures it) with the state [`save`] wrote into `dir`;
/// `kind` names the checkpoint for the error ("a segmentation checkpoint").
pub fn load(fresh: ModuleOptimizer, dir: &Path, kind: &str) -> Result<ModuleOptimizer> {
    let path = dir.join(OPTIMIZER_FILE);
    let bytes = scenes::io::read_bytes(&path)?;
    fresh.from_bytes(Bytes::from_bytes_vec(bytes)).map_err(|e| {
        TrainError::Scenes(scenes::Error::format(
            &path,
            "optimizer record",
            format!("{e}; expected the burnpack file {kind} writes"),
        ))
    })
}
