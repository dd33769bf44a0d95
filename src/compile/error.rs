//! Why a spec cannot be compiled, with each reason's stable code and fix.

use thiserror::Error;

/// Why a spec cannot be compiled.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CompileError {
    /// Unknowns and equations differ.
    #[error(
        "the exact system is not square: {unknowns} unknowns but {equations} equations ({hint})"
    )]
    NotSquare {
        /// Unknown count.
        unknowns: usize,
        /// Equation count.
        equations: usize,
        /// What to add or remove.
        hint: String,
    },
    /// The spec combines things this version cannot compile.
    #[error("{0}")]
    Unsupported(String),
}

impl CompileError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        match self {
            Self::NotSquare { .. } => "inshape::compile::not_square",
            Self::Unsupported(_) => "inshape::compile::unsupported",
        }
    }

    /// How to fix it.
    pub fn help(&self) -> String {
        match self {
            Self::NotSquare { hint, .. } => hint.clone(),
            Self::Unsupported(_) => {
                "see docs/spec.md for the combinations this version supports".into()
            }
        }
    }
}
