//! Warnings: findings that do not stop the analysis but that a user should
//! read (gaps in a recording, a noisy spectrum, no clear peak).

use std::fmt;

/// A warning with a stable code (e.g. `inshape::tune::gaps`) and a message
/// naming the file or frequency it is about.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Warning {
    /// Stable code, `inshape::tune::<name>`.
    pub code: &'static str,
    /// What was found and what it means.
    pub message: String,
}

impl Warning {
    /// A warning of kind `code`.
    pub fn new(code: &'static str, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}
