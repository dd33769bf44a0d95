//! `toml`: the design as a TOML document.

use super::format::ExportError;
use super::json::DesignJson;

use crate::Design;

/// The JSON object as TOML (`iterations` and `residual` are left out for
/// closed forms: TOML has no null).
pub(crate) fn toml(design: &Design) -> Result<String, ExportError> {
    toml::to_string_pretty(&DesignJson::from(design)).map_err(|e| ExportError::Serialize {
        format: "toml",
        reason: e.to_string(),
    })
}
