//! The one error type of the input crate.

/// What can go wrong reading input.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// A recording that cannot be read.
    #[error("line {line}: {message}")]
    Recording {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
}
