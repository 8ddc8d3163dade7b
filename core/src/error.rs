//! The one error type of the core.

use std::path::PathBuf;

/// Everything that can go wrong in the core: a scene that breaks a rule, a file that cannot be
/// read or decoded, or an I/O failure. Messages name the thing and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A part of a scene breaks a rule.
    #[error("{at}: {problem}")]
    Invalid {
        /// Which part, e.g. `events[2] (river)`.
        at: String,
        /// What is wrong with it.
        problem: String,
    },
    /// Scene JSON that is not well formed or does not have the expected shape.
    #[error("line {line}, column {column}: {message}")]
    Json {
        /// 1-based line of the problem.
        line: usize,
        /// 1-based column of the problem.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A file made by a newer geosketch.
    #[error("made by a newer geosketch ({0}); update geosketch to open it")]
    Newer(String),
    /// A `.gsk` file that is damaged or truncated.
    #[error("damaged file: {0}")]
    Damaged(String),
    /// A file that is not a geosketch scene at all.
    #[error("not a geosketch scene: {0}")]
    NotAScene(String),
    /// The GPU engine could not do its work (no suitable device, a limit too small, a lost
    /// device); the CPU engine can do the same work.
    #[error("GPU engine: {0}")]
    Gpu(String),
    /// Reading or writing failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Something went wrong with a particular file.
    #[error("{}: {error}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// What went wrong (part of this error's message, not a separate source).
        error: Box<Error>,
    },
}
