//! Reading a shaper back from JSON (a design's `json` output, or any
//! `{"impulses": [{"time": ..., "amplitude": ...}, ...]}` with times in
//! seconds), e.g. to hold a firmware's shaper to a spec.

use crate::Error;
use serde::Deserialize;
use thiserror::Error;

use super::{Impulse, Shaper, ShaperError};

/// Why a shaper file cannot be read.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ImportError {
    /// Not JSON, or no `impulses` array of `{time, amplitude}` objects.
    #[error("not a shaper file: {0}")]
    Json(String),
    /// The impulses do not form a shaper.
    #[error("the impulses are not a shaper: {0}")]
    Shaper(#[from] ShaperError),
}

impl ImportError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        match self {
            ImportError::Json(_) => "inshape::shaper::json",
            ImportError::Shaper(_) => "inshape::shaper::invalid",
        }
    }

    /// How to fix the file.
    pub fn help(&self) -> &'static str {
        match self {
            ImportError::Json(_) => {
                "give the JSON of a design (`format` = json), or {\"impulses\": [{\"time\": 0.0, \"amplitude\": 0.5}, ...]} with times in seconds"
            }
            ImportError::Shaper(ShaperError::ZeroSum { .. }) => {
                "the amplitudes must sum to a finite, nonzero number (a shaper keeps the command's end point)"
            }
            ImportError::Shaper(_) => {
                "times are seconds from the first impulse (which is at 0) and must strictly increase"
            }
        }
    }
}

#[derive(Deserialize)]
struct ShaperFile {
    impulses: Vec<Impulse>,
}

/// A shaper read from a file, times in seconds, amplitudes normalised.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedShaper {
    /// The shaper with unit amplitude sum.
    pub shaper: Shaper,
    /// The amplitude sum as given (1 unless normalisation was needed).
    pub given_sum: f64,
}

impl ImportedShaper {
    /// Whether the amplitudes had to be normalised (sum off 1 by more than 1e-12).
    pub fn was_normalised(&self) -> bool {
        (self.given_sum - 1.0).abs() > 1e-12
    }
}

/// Reads a shaper from JSON: the whole `design --format json` object, or any
/// object with an `impulses` array of `{"time", "amplitude"}` (seconds).
/// Amplitudes that do not sum to 1 are normalised; the given sum is kept.
pub fn read_shaper_json(text: &str) -> Result<ImportedShaper, Error> {
    let file: ShaperFile =
        serde_json::from_str(text).map_err(|e| ImportError::Json(e.to_string()))?;
    let raw = Shaper::new(file.impulses).map_err(ImportError::Shaper)?;
    let given_sum = raw.amplitude_sum();
    let shaper = if (given_sum - 1.0).abs() > 1e-12 {
        raw.normalized().map_err(ImportError::Shaper)?
    } else {
        raw
    };
    Ok(ImportedShaper { shaper, given_sum })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reading_normalises_and_validates() {
        let s = read_shaper_json(
            r#"{"impulses":[{"time":0,"amplitude":1},{"time":0.01,"amplitude":1}]}"#,
        )
        .unwrap();
        assert_eq!(s.given_sum, 2.0);
        assert!(s.was_normalised());
        assert_eq!(s.shaper.amplitudes(), vec![0.5, 0.5]);
        assert!(matches!(
            read_shaper_json(r#"{"impulses":[{"time":0.01,"amplitude":1}]}"#),
            Err(crate::Error::Import(ImportError::Shaper(
                ShaperError::FirstNotAtZero { .. }
            )))
        ));
        assert!(matches!(
            read_shaper_json("[1, 2]"),
            Err(crate::Error::Import(ImportError::Json(_)))
        ));
    }
}
