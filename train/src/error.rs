//! The errors of training: bad data, bad configs and run folders, and the networks' own.

use std::path::PathBuf;

/// What can go wrong while preparing or running a training job.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Reading or writing a dataset, a config or a run folder.
    #[error(transparent)]
    Scenes(#[from] scenes::Error),
    /// Loading or saving networks.
    #[error(transparent)]
    Infer(#[from] pam_infer::error::InferError),
    /// A training config or run folder that cannot be used, with the file and the field.
    #[error("{file}: {field}: {message}")]
    Config {
        file: PathBuf,
        field: String,
        message: String,
    },
    /// Anything else that makes the job impossible (an empty dataset, ...).
    #[error("{0}")]
    Invalid(String),
}

impl TrainError {
    /// A file-system error on `path`.
    pub fn io(path: &std::path::Path, e: std::io::Error) -> Self {
        TrainError::Scenes(scenes::Error::io(path, e))
    }
}

pub type Result<T> = std::result::Result<T, TrainError>;
