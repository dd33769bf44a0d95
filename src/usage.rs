//! A request that does not make sense (a `limit` for ZVD, a timeout beyond
//! its bound): the error of the entry points' own argument checks.

/// A request that does not make sense. Parameter names appear in backticks
/// (`` `limit` ``, `` `limit` = 2 ``), so that a front end can show its own
/// spelling of them (a command-line flag).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct UsageError {
    /// What is wrong.
    pub message: String,
    /// How to fix it.
    pub help: String,
}

impl UsageError {
    /// A usage error with its fix.
    pub fn new(message: impl Into<String>, help: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            help: help.into(),
        }
    }

    /// The stable code, `inshape::usage`.
    pub fn code(&self) -> &'static str {
        "inshape::usage"
    }
}
