//! The one error type of the core. The Python bindings map each variant to
//! one Python exception class in one place (`python/mod.rs`).

/// Errors raised by the core.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum Error {
    /// Bad input: the message names the argument and the offending value.
    #[error("{0}")]
    InvalidInput(String),
    /// The search space was exhausted: start and goal are not connected.
    #[error("no path: {0}")]
    NoPath(String),
    /// A search limit (expansions or time) was reached before a path was found.
    #[error("search limit reached: {0}")]
    LimitReached(String),
}

/// Result alias for the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Shorthand to build an [`Error::InvalidInput`].
pub(crate) fn invalid(msg: impl Into<String>) -> Error {
    Error::InvalidInput(msg.into())
}
