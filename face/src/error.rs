//! The crate's error type: what can go wrong loading a head from files.

use std::path::PathBuf;

/// Why a head could not be loaded.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FaceError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The OBJ text is malformed at a line (1-based).
    #[error("OBJ line {line}: {message}")]
    Obj {
        /// 1-based line number.
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// The OBJ text parses but cannot be a head (no vertices, no faces, …).
    #[error("OBJ mesh: {0}")]
    Mesh(String),
    /// A shape parameter is not a number or out of its range.
    #[error("shape parameters: {0}")]
    Shape(String),
    /// The landmark file is malformed or does not fit the mesh.
    #[error("landmark file: {0}")]
    Landmarks(String),
}
