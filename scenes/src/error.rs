//! One error type for everything `scenes` reads or writes.
//!
//! Every variant names the file it concerns; format errors also name the place inside the file
//! (a line, an element, a JSON/TOML field) and what was expected there, so a user can fix the
//! input without reading our source.

use std::path::{Path, PathBuf};

/// Errors from loading or writing meshes, catalogues, datasets and presets.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused a read, write, rename or directory listing.
    #[error("{}: {source}", file.display())]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file was read but its content is not what was expected at `place`.
    #[error("{}: {place}: {message}", file.display())]
    Format {
        file: PathBuf,
        /// Where in the file: `line 12`, `element vertex 30`, `field "cam_K"`, ...
        place: String,
        /// What was found and what was expected instead.
        message: String,
    },
    /// The arguments of a call (not a file's content) are unusable.
    #[error("{0}")]
    Invalid(String),
}

/// Result alias used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An I/O error on `file`.
    pub fn io(file: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            file: file.as_ref().to_path_buf(),
            source,
        }
    }

    /// A content error in `file` at `place`.
    pub fn format(
        file: impl AsRef<Path>,
        place: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Format {
            file: file.as_ref().to_path_buf(),
            place: place.into(),
            message: message.into(),
        }
    }

    /// A JSON error in `file`, with the line and column serde_json reports.
    pub fn json(file: impl AsRef<Path>, err: &serde_json::Error) -> Self {
        Error::format(
            file,
            format!("line {}, column {}", err.line(), err.column()),
            err.to_string(),
        )
    }

    /// A TOML error in `file`, with the line and column of the span toml reports.
    pub fn toml(file: impl AsRef<Path>, text: &str, err: &toml::de::Error) -> Self {
        let place = match err.span() {
            Some(span) => {
                let before = &text[..span.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!("line {line}, column {column}")
            }
            None => "document".to_string(),
        };
        Error::format(file, place, err.message().to_string())
    }
}
