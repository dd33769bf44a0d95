//! `json`: the design, certificate and sweep JSON contracts (docs/cli.md).

use super::row_shaper;

use crate::certify::Certificate;
use crate::shaper::Impulse;
use crate::sweep::{Fit, Sweep};
use crate::Design;
use serde::{Deserialize, Serialize};

/// The JSON form of a design (the fixed `design --format json` contract).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignJson {
    /// Display name.
    pub name: String,
    /// Reference frequency, Hz.
    pub frequency: f64,
    /// Reference damping.
    pub damping: f64,
    /// Impulses, times in seconds from the first impulse.
    pub impulses: Vec<Impulse>,
    /// Time of the last impulse, seconds.
    pub duration: f64,
    /// `closed-form`, `newton`, `lm`, `conic` or `conic+newton`.
    pub method: String,
    /// Solver iterations (null for closed forms).
    pub iterations: Option<usize>,
    /// Final residual (null for closed forms).
    pub residual: Option<f64>,
    /// The certificate.
    pub certificate: Certificate,
    /// What the design is where it differs from the literal request (e.g.
    /// impulse times refined off a band's grid); absent when there is
    /// nothing to say.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl From<&Design> for DesignJson {
    fn from(d: &Design) -> Self {
        Self {
            name: d.name.clone(),
            frequency: d.frequency,
            damping: d.damping,
            impulses: d.shaper.impulses().to_vec(),
            duration: d.shaper.duration(),
            method: d.method.as_str().to_string(),
            iterations: d.report.map(|r| r.iterations),
            residual: d.report.map(|r| r.residual),
            certificate: d.certificate.clone(),
            notes: d.notes.clone(),
        }
    }
}

/// The JSON object of docs/cli.md.
pub(crate) fn json(design: &Design) -> String {
    // Serialising plain numbers and strings cannot fail.
    serde_json::to_string_pretty(&DesignJson::from(design)).unwrap_or_default() + "\n"
}

/// `check --format json`: the certificate object, with the duration in
/// seconds and the reference frequency added.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CertificateJson {
    /// The certificate's own fields.
    #[serde(flatten)]
    pub certificate: Certificate,
    /// Duration in seconds.
    pub duration: f64,
    /// Reference frequency, Hz.
    pub frequency: f64,
}

/// The certificate as one JSON object (see [`CertificateJson`]).
pub(crate) fn certificate_json(c: &Certificate, frequency: f64) -> String {
    let obj = CertificateJson {
        certificate: c.clone(),
        duration: c.duration_periods / frequency,
        frequency,
    };
    serde_json::to_string_pretty(&obj).unwrap_or_default() + "\n"
}

/// Several certificates: one certificate object for one, a JSON
/// array of them, in order, for more (`check --shaper A --shaper B`).
pub fn certificates_json(certificates: &[Certificate], frequency: f64) -> String {
    match certificates {
        [one] => certificate_json(one, frequency),
        many => {
            let objects: Vec<String> = many
                .iter()
                .map(|c| certificate_json(c, frequency).trim_end().to_string())
                .collect();
            format!("[\n{}\n]\n", objects.join(",\n"))
        }
    }
}

/// One row of the sweep JSON.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct SweepRowJson {
    damping: f64,
    impulses: Vec<Impulse>,
    passed: bool,
    max_excess: f64,
}

/// The sweep JSON object of docs/cli.md (plus `time_unit`,
/// `frequency`, and per-row certificate status).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct SweepJson<'a> {
    family: &'a str,
    limit: Option<f64>,
    time_unit: &'static str,
    frequency: Option<f64>,
    rows: Vec<SweepRowJson>,
    fit: Option<FitJson<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    stopped: Option<&'a str>,
}

/// A fit with the order of its coefficients said (`numpy.polynomial`'s,
/// not `numpy.polyval`'s).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct FitJson<'a> {
    #[serde(flatten)]
    fit: &'a Fit,
    /// `"ascending"`: `coefficients[i][k]` multiplies `zeta^k`.
    powers: &'static str,
}

pub(super) fn sweep_object<'a>(
    sweep: &'a Sweep,
    fit: Option<&'a Fit>,
    frequency: Option<f64>,
) -> SweepJson<'a> {
    SweepJson {
        family: &sweep.family,
        limit: sweep.limit,
        time_unit: if frequency.is_some() {
            "seconds"
        } else {
            "periods"
        },
        frequency,
        rows: sweep
            .rows
            .iter()
            .map(|r| SweepRowJson {
                damping: r.damping,
                impulses: row_shaper(r, frequency).impulses().to_vec(),
                passed: r.certificate.passed,
                max_excess: r.certificate.max_excess,
            })
            .collect(),
        fit: fit.map(|fit| FitJson {
            fit,
            powers: "ascending",
        }),
        stopped: sweep.stopped.as_deref(),
    }
}

/// Sweeps as JSON: one object for one limit, an array of objects for several.
/// Fit coefficients are always in periods (Table 1's convention).
pub(crate) fn sweep_json(sweeps: &[(Sweep, Option<Fit>)], frequency: Option<f64>) -> String {
    let objects: Vec<SweepJson> = sweeps
        .iter()
        .map(|(s, f)| sweep_object(s, f.as_ref(), frequency))
        .collect();
    let text = match objects.as_slice() {
        [one] => serde_json::to_string_pretty(one),
        many => serde_json::to_string_pretty(many),
    };
    text.unwrap_or_default() + "\n"
}
