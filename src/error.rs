//! Error types. Every user-facing failure names what it concerns (a file, or the option it is
//! about, such as `--resolution`), so that a binary can print one line `<binary>: <what>:
//! <problem>` and exit with status 2; internal failures exit with status 1 (see
//! [`crate::cli::run`], which also turns panics into internal errors).

use std::path::{Path, PathBuf};

/// A failure of any stage. `Input` errors are the user's (bad file, bad option) and `Io` errors
/// the user's environment (missing, unreadable or unwritable files): exit status 2. `Internal`
/// errors are ours: exit status 1.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A bad input: the file (or option) and what is wrong with it.
    #[error("{}: {message}", path.display())]
    Input { path: PathBuf, message: String },
    /// An I/O failure on a file we read or write (exit status 2, as for `Input`).
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A bug or an environment failure that is not the input's fault.
    #[error("internal error: {0}")]
    Internal(String),
}

impl Error {
    pub fn input(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error::Input { path: path.as_ref().to_path_buf(), message: message.into() }
    }
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io { path: path.as_ref().to_path_buf(), source }
    }
    /// Exit status for this error: 2 for anything caused by the user's input or environment
    /// (bad files, unwritable directories), 1 for internal failures.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::Io { .. } => 2,
            Error::Internal(_) => 1,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
