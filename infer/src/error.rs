//! The crate's error type: every variant says what was wrong and where.

use std::path::PathBuf;

/// Errors from loading weights, reading inputs and running the networks.
#[derive(Debug, thiserror::Error)]
pub enum InferError {
    /// A dataset, model, image or JSON file could not be read or written.
    #[error(transparent)]
    Scenes(#[from] scenes::Error),
    /// A weights file holds a tensor whose shape does not fit the configured network.
    #[error(
        "{}: tensor `{name}` has shape {found:?}, but the configured network expects {expected:?}",
        file.display()
    )]
    TensorShape {
        file: PathBuf,
        name: String,
        expected: Vec<usize>,
        found: Vec<usize>,
    },
    /// A weights file lacks tensors the network needs, or has tensors it does not know.
    #[error("{}: {message}", file.display())]
    Weights { file: PathBuf, message: String },
    /// The arguments of a call are unusable (sizes that disagree, an unknown object, ...).
    #[error("{0}")]
    Invalid(String),
}

/// Result alias used throughout the crate.
pub type Result<T, E = InferError> = std::result::Result<T, E>;
