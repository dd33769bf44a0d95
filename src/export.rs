//! Output formats of a design (DESIGN.md section 5): `table` for people;
//! `json`, `toml` and `csv` for tools; `rrf`, `klipper` and `c` for firmware
//! (see `docs/firmware.md` for the exact firmware versions); and the reading
//! back of a shaper file for `check --shaper`.
//!
//! ```
//! use inshape::builtin::{builtin, BuiltinRequest, Family};
//! use inshape::export::{self, Format};
//!
//! let zvd = builtin(&BuiltinRequest::new(Family::Zvd, 40.0, 0.0)).unwrap();
//! let csv = export::render(&zvd, Format::Csv).unwrap();
//! assert_eq!(csv.lines().next(), Some("time,amplitude"));
//! assert_eq!(csv.lines().count(), 4);
//! ```

use std::fmt::Write;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::certify::Certificate;
use crate::design::Design;
use crate::sensitivity::LIMIT_SLACK;
use crate::shaper::{Impulse, Shaper, ShaperError};
use crate::solve::SolveReport;
use crate::sweep::{Fit, Sweep, SweepRow};

/// An output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Human-readable table with the certificate summary.
    Table,
    /// One JSON object (DESIGN.md section 5), floats at full precision.
    Json,
    /// The JSON object as TOML.
    Toml,
    /// `time,amplitude` header and one row per impulse (seconds).
    Csv,
    /// A RepRapFirmware `M593 P"custom"` command (RRF 3.6 and later).
    Rrf,
    /// `[input_shaper]` lines for a Klipper fork with custom shapers.
    Klipper,
    /// A self-contained C header with the impulse arrays and metadata.
    C,
}

/// Every format name, as accepted by [`Format::from_str`].
pub const FORMAT_NAMES: [&str; 7] = ["table", "json", "toml", "csv", "rrf", "klipper", "c"];

impl Format {
    /// The format's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Format::Table => "table",
            Format::Json => "json",
            Format::Toml => "toml",
            Format::Csv => "csv",
            Format::Rrf => "rrf",
            Format::Klipper => "klipper",
            Format::C => "c",
        }
    }
}

impl FromStr for Format {
    type Err = ExportError;
    fn from_str(s: &str) -> Result<Self, ExportError> {
        Ok(match s {
            "table" => Format::Table,
            "json" => Format::Json,
            "toml" => Format::Toml,
            "csv" => Format::Csv,
            "rrf" => Format::Rrf,
            "klipper" => Format::Klipper,
            "c" => Format::C,
            other => return Err(ExportError::UnknownFormat(other.to_string())),
        })
    }
}

/// Why a design cannot be written in a format.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ExportError {
    /// Not one of [`FORMAT_NAMES`].
    #[error("unknown format `{0}`")]
    UnknownFormat(String),
    /// The firmware cannot run this shaper.
    #[error("{firmware} cannot run this shaper: {reason}")]
    Firmware {
        /// Which firmware.
        firmware: &'static str,
        /// What it would reject.
        reason: String,
    },
    /// Serialisation failed (a value TOML cannot represent).
    #[error("cannot write {format}: {reason}")]
    Serialize {
        /// Format name.
        format: &'static str,
        /// The serialiser's message.
        reason: String,
    },
}

impl ExportError {
    /// What to do instead.
    pub fn help(&self) -> String {
        match self {
            ExportError::UnknownFormat(_) => format!("use one of {}", FORMAT_NAMES.join(", ")),
            ExportError::Firmware { .. } => {
                "use --format c or json and your own shaper code, or design a shorter shaper (see docs/firmware.md)"
                    .into()
            }
            ExportError::Serialize { .. } => "use --format json".into(),
        }
    }
}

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
        }
    }
}

/// Renders a design in `format`.
pub fn render(design: &Design, format: Format) -> Result<String, ExportError> {
    match format {
        Format::Table => Ok(table(design)),
        Format::Json => Ok(json(design)),
        Format::Toml => toml(design),
        Format::Csv => Ok(csv(&design.shaper)),
        Format::Rrf => rrf(design),
        Format::Klipper => klipper(design),
        Format::C => Ok(c_header(design)),
    }
}

/// The JSON object of DESIGN.md section 5.
pub fn json(design: &Design) -> String {
    // Serialising plain numbers and strings cannot fail.
    serde_json::to_string_pretty(&DesignJson::from(design)).unwrap_or_default() + "\n"
}

/// The JSON object as TOML (`iterations` and `residual` are left out for
/// closed forms: TOML has no null).
pub fn toml(design: &Design) -> Result<String, ExportError> {
    toml::to_string_pretty(&DesignJson::from(design)).map_err(|e| ExportError::Serialize {
        format: "toml",
        reason: e.to_string(),
    })
}

/// `time,amplitude` and one row per impulse, full precision.
pub fn csv(shaper: &Shaper) -> String {
    let mut out = String::from("time,amplitude\n");
    for i in shaper.impulses() {
        let _ = writeln!(out, "{:?},{:?}", i.time, i.amplitude);
    }
    out
}

/// One line of provenance for the firmware formats.
fn provenance(design: &Design) -> String {
    format!(
        "inshape {}: {} for {} Hz, damping {}: {} impulses, {:.6} ms; certificate {}",
        env!("CARGO_PKG_VERSION"),
        design.name,
        design.frequency,
        design.damping,
        design.shaper.len(),
        1e3 * design.shaper.duration(),
        if design.certificate.passed {
            "PASSED".to_string()
        } else {
            format!("FAILED (max excess {:.3e})", design.certificate.max_excess)
        }
    )
}

/// Most impulses RepRapFirmware 3.6 accepts (`MaxImpulses` in `AxisShaper.h`).
pub const RRF_MAX_IMPULSES: usize = 5;

/// A RepRapFirmware 3.6+ `M593 P"custom"` command: `H` lists the amplitudes of
/// every impulse but the last (RRF sets the last to 1 minus their sum) and `T`
/// the delays of every impulse but the first, in seconds.
pub fn rrf(design: &Design) -> Result<String, ExportError> {
    let imps = design.shaper.impulses();
    if imps.len() > RRF_MAX_IMPULSES {
        return Err(ExportError::Firmware {
            firmware: "RepRapFirmware 3.6",
            reason: format!(
                "it accepts at most {RRF_MAX_IMPULSES} impulses, this shaper has {}",
                imps.len()
            ),
        });
    }
    if imps.len() < 2 {
        return Err(ExportError::Firmware {
            firmware: "RepRapFirmware 3.6",
            reason: "a custom shaper needs at least two impulses".into(),
        });
    }
    let head: f64 = imps[..imps.len() - 1].iter().map(|i| i.amplitude).sum();
    if head >= 1.0 {
        return Err(ExportError::Firmware {
            firmware: "RepRapFirmware 3.6",
            reason: format!(
                "the amplitudes of all impulses but the last must sum to less than 1, here {head}"
            ),
        });
    }
    let h: Vec<String> = imps[..imps.len() - 1]
        .iter()
        .map(|i| format!("{:.7}", i.amplitude))
        .collect();
    let t: Vec<String> = imps[1..].iter().map(|i| format!("{:.7}", i.time)).collect();
    let mut out = String::new();
    let _ = writeln!(out, "; {}", provenance(design));
    let _ = writeln!(
        out,
        "; RepRapFirmware 3.6 or later: H = amplitudes of all impulses but the last (the last is 1 - their sum), T = delays [s] of all impulses but the first"
    );
    if imps.iter().any(|i| i.amplitude < 0.0) {
        let _ = writeln!(
            out,
            "; note: negative amplitudes; check that your firmware build accepts them"
        );
    }
    let _ = writeln!(out, "M593 P\"custom\" H{} T{}", h.join(":"), t.join(":"));
    Ok(out)
}

/// Bounds the Klipper fork's `parse_custom_shaper` enforces: every |A| at
/// least 0.001 and a duration between 0.001 s and 0.2 s.
const KLIPPER_MIN_AMPLITUDE: f64 = 0.001;
const KLIPPER_MIN_DURATION: f64 = 0.001;
const KLIPPER_MAX_DURATION: f64 = 0.2;

/// `[input_shaper]` lines with `shaper_type_x: custom`, `shaper_a_x` and
/// `shaper_t_x` (times in seconds), as read by the Klipper fork that accepts
/// custom shapers (dmbutyugin/klipper, see `docs/firmware.md`), and the
/// equivalent `SET_INPUT_SHAPER` command as a comment.
pub fn klipper(design: &Design) -> Result<String, ExportError> {
    let imps = design.shaper.impulses();
    let reject = |reason: String| ExportError::Firmware {
        firmware: "the Klipper fork",
        reason,
    };
    if let Some((k, i)) = imps
        .iter()
        .enumerate()
        .find(|(_, i)| i.amplitude.abs() < KLIPPER_MIN_AMPLITUDE)
    {
        return Err(reject(format!(
            "impulse {} has amplitude {:.2e}; every |A| must be at least {KLIPPER_MIN_AMPLITUDE}",
            k + 1,
            i.amplitude
        )));
    }
    let d = design.shaper.duration();
    if imps.len() > 1 && d < KLIPPER_MIN_DURATION {
        return Err(reject(format!(
            "its duration {d:.6} s is below {KLIPPER_MIN_DURATION} s"
        )));
    }
    if d > KLIPPER_MAX_DURATION {
        return Err(reject(format!(
            "its duration {d:.6} s is above {KLIPPER_MAX_DURATION} s"
        )));
    }
    let a: Vec<String> = imps.iter().map(|i| format!("{:.9}", i.amplitude)).collect();
    let t: Vec<String> = imps.iter().map(|i| format!("{:.9}", i.time)).collect();
    let mut out = String::new();
    let _ = writeln!(out, "# {}", provenance(design));
    let _ = writeln!(
        out,
        "# For a Klipper fork with custom shapers (dmbutyugin/klipper); for the Y axis use the _y keys."
    );
    let _ = writeln!(out, "[input_shaper]");
    let _ = writeln!(out, "shaper_type_x: custom");
    let _ = writeln!(out, "shaper_a_x: {}", a.join(", "));
    let _ = writeln!(out, "shaper_t_x: {}", t.join(", "));
    let _ = writeln!(
        out,
        "# at run time: SET_INPUT_SHAPER SHAPER_TYPE_X=custom SHAPER_A_X={} SHAPER_T_X={}",
        a.join(","),
        t.join(",")
    );
    Ok(out)
}

/// A C identifier from a display name: lower case, `_` for anything else.
fn identifier(name: &str) -> String {
    let mut id = String::from("inshape");
    for c in name.chars() {
        let c = c.to_ascii_lowercase();
        if c.is_ascii_alphanumeric() {
            id.push(c);
        } else if !id.ends_with('_') {
            id.push('_');
        }
        if id.len() >= 48 {
            break;
        }
    }
    while id.ends_with('_') {
        id.pop();
    }
    // "inshape" alone is fine; otherwise make sure the separator is there.
    if id.len() > 7 && !id[7..].starts_with('_') {
        id.insert(7, '_');
    }
    id
}

/// A C string literal body: printable ASCII, with quotes and backslashes escaped.
fn c_string(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            '"' => "\\\"".to_string(),
            '\\' => "\\\\".to_string(),
            c if c.is_ascii() && !c.is_ascii_control() => c.to_string(),
            _ => "?".to_string(),
        })
        .collect()
}

/// A C comment body: no `*/`, ASCII only.
fn c_comment(s: &str) -> String {
    c_string(s).replace("*/", "* /")
}

/// A self-contained C header: impulse times (seconds) and amplitudes as
/// `static const double` arrays, with the frequency, damping, duration,
/// impulse count and certificate status as macros. Identifiers are derived
/// from the design's name, so several headers can be included together.
pub fn c_header(design: &Design) -> String {
    let id = identifier(&design.name);
    let up = id.to_ascii_uppercase();
    let list = |v: Vec<f64>| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = String::new();
    let _ = writeln!(out, "/* {} */", c_comment(&provenance(design)));
    let _ = writeln!(
        out,
        "/* Convolve a command with the impulses: y(t) = sum_i amplitudes[i] * x(t - times_s[i]). */"
    );
    let _ = writeln!(out, "#ifndef {up}_H");
    let _ = writeln!(out, "#define {up}_H");
    let _ = writeln!(out);
    let _ = writeln!(out, "#define {up}_IMPULSES {}", design.shaper.len());
    let _ = writeln!(out, "#define {up}_FREQUENCY_HZ {:?}", design.frequency);
    let _ = writeln!(out, "#define {up}_DAMPING {:?}", design.damping);
    let _ = writeln!(
        out,
        "#define {up}_DURATION_S {:?}",
        design.shaper.duration()
    );
    let _ = writeln!(
        out,
        "#define {up}_CERTIFIED {}",
        u8::from(design.certificate.passed)
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "static const char {id}_name[] = \"{}\";",
        c_string(&design.name)
    );
    let _ = writeln!(
        out,
        "static const double {id}_times_s[{up}_IMPULSES] = {{ {} }};",
        list(design.shaper.times())
    );
    let _ = writeln!(
        out,
        "static const double {id}_amplitudes[{up}_IMPULSES] = {{ {} }};",
        list(design.shaper.amplitudes())
    );
    let _ = writeln!(out);
    let _ = writeln!(out, "#endif /* {up}_H */");
    out
}

/// A table of impulses with the certificate.
pub fn table(design: &Design) -> String {
    let mut out = String::new();
    let period = 1.0 / design.frequency;
    let _ = writeln!(
        out,
        "{}  ({} Hz, damping {})",
        design.name, design.frequency, design.damping
    );
    let _ = writeln!(
        out,
        "{:>4}  {:>18}  {:>12}  {:>18}",
        "#", "time [s]", "time [T]", "amplitude"
    );
    for (i, imp) in design.shaper.impulses().iter().enumerate() {
        let _ = writeln!(
            out,
            "{:>4}  {:>18.12}  {:>12.8}  {:>18.15}",
            i + 1,
            imp.time,
            imp.time / period,
            imp.amplitude
        );
    }
    let _ = writeln!(out, "method {}", design.method.as_str());
    if let Some(r) = &design.report {
        let _ = writeln!(out, "solver: {}", report_line(r));
    }
    out.push_str(&certificate_table(&design.certificate, design.frequency));
    out
}

/// One line on how the solver found the shaper: Newton/LM counters for the
/// exact path, conic counters for the band path.
pub fn report_line(r: &SolveReport) -> String {
    match &r.band {
        Some(b) => format!(
            "{} conic solves ({} interior-point iterations) over {} grid sizes, {} cone samples after {} rounds, {} impulse(s) merged, residual {:.2e}",
            b.solves, b.iterations, b.probes, b.samples, b.rounds, b.merged, b.residual
        ),
        None => format!(
            "{} iterations, residual {:.2e}, {} continuation steps, {} seed(s) tried",
            r.iterations, r.residual, r.continuation_steps, r.seeds_tried
        ),
    }
}

/// The certificate as text; `frequency` (Hz) gives the duration in seconds.
pub fn certificate_table(c: &Certificate, frequency: f64) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "certificate: {}",
        if c.passed { "PASSED" } else { "FAILED" }
    );
    let _ = writeln!(
        out,
        "  duration      {:.9} s = {:.6} periods",
        c.duration_periods / frequency,
        c.duration_periods
    );
    // Hz only where every feature is a ratio to the reference mode.
    let hz = |ratio: f64| {
        if c.curve.len() <= 1 {
            format!(" ({:.4} Hz)", ratio * frequency)
        } else {
            String::new()
        }
    };
    for (k, h) in c.humps.iter().enumerate() {
        let _ = writeln!(
            out,
            "  hump {:<2}      ratio {:.6}{}: V = {:.9}",
            k + 1,
            h.ratio,
            hz(h.ratio),
            h.value
        );
    }
    for (k, z) in c.zeros.iter().enumerate() {
        let _ = writeln!(
            out,
            "  zero {:<2}      ratio {:.6}{}: V = {:.3e}",
            k + 1,
            z.ratio,
            hz(z.ratio),
            z.value
        );
    }
    for r in &c.curve {
        let _ = writeln!(
            out,
            "  curve region  ratio {:.6} to {:.6}: worst V = {:.9} at {:.6} (limit {}, margin {:.3e})",
            r.region[0],
            r.region[1],
            r.worst_value,
            r.worst_ratio,
            r.limit,
            r.limit - r.worst_value
        );
    }
    for p in &c.pinned {
        let _ = writeln!(
            out,
            "  pinned        |d^{}Q/dw^{}| at ratio {:.6}, damping {}: {:.3e}",
            p.order, p.order, p.ratio, p.damping, p.value
        );
    }
    for b in &c.bands {
        let _ = writeln!(
            out,
            "  band          ratio {} to {}: worst V = {:.9} at {:.6} (damping {}), limit {}, margin {:.3e}",
            b.ratio[0], b.ratio[1], b.worst_value, b.worst_ratio, b.worst_damping, b.limit, b.margin
        );
    }
    let i = &c.insensitivity;
    let _ = writeln!(
        out,
        "  insensitivity I({}) = {:.6} (ratio {:.6} to {:.6})",
        i.limit, i.width, i.low, i.high
    );
    if !c.passed {
        let _ = writeln!(out, "  max excess    {:.6e}", c.max_excess);
    }
    for f in &c.failures {
        let _ = writeln!(out, "  FAIL: {f}");
    }
    out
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
pub fn certificate_json(c: &Certificate, frequency: f64) -> String {
    let obj = CertificateJson {
        certificate: c.clone(),
        duration: c.duration_periods / frequency,
        frequency,
    };
    serde_json::to_string_pretty(&obj).unwrap_or_default() + "\n"
}

/// Why a shaper file cannot be read.
#[derive(Debug, Clone, PartialEq, Error)]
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
                "give `design --format json` output, or {\"impulses\": [{\"time\": 0.0, \"amplitude\": 0.5}, ...]} with times in seconds"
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
pub fn read_shaper_json(text: &str) -> Result<ImportedShaper, ImportError> {
    let file: ShaperFile =
        serde_json::from_str(text).map_err(|e| ImportError::Json(e.to_string()))?;
    let raw = Shaper::new(file.impulses)?;
    let given_sum = raw.amplitude_sum();
    let shaper = if (given_sum - 1.0).abs() > 1e-12 {
        raw.normalized()?
    } else {
        raw
    };
    Ok(ImportedShaper { shaper, given_sum })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_are_c_identifiers() {
        assert_eq!(
            identifier("Two-hump EI, V = 5 %"),
            "inshape_two_hump_ei_v_5"
        );
        assert_eq!(identifier("zvd"), "inshape_zvd");
        assert_eq!(identifier("***"), "inshape");
    }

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
            Err(ImportError::Shaper(ShaperError::FirstNotAtZero { .. }))
        ));
        assert!(matches!(
            read_shaper_json("[1, 2]"),
            Err(ImportError::Json(_))
        ));
    }
}

// ---------------------------------------------------------------------------
// Sweeps (`inshape sweep`).

/// One row of the sweep JSON.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct SweepRowJson {
    damping: f64,
    impulses: Vec<Impulse>,
    passed: bool,
    max_excess: f64,
}

/// The sweep JSON object of DESIGN.md section 5 (plus `time_unit`,
/// `frequency`, and per-row certificate status).
#[derive(Debug, Clone, PartialEq, Serialize)]
struct SweepJson<'a> {
    family: &'a str,
    limit: Option<f64>,
    time_unit: &'static str,
    frequency: Option<f64>,
    rows: Vec<SweepRowJson>,
    fit: Option<&'a Fit>,
    #[serde(skip_serializing_if = "Option::is_none")]
    stopped: Option<&'a str>,
}

/// Row times in the output unit: periods, or seconds for a mode of `frequency` Hz.
fn row_shaper(row: &SweepRow, frequency: Option<f64>) -> Shaper {
    match frequency {
        Some(f) => row
            .shaper
            .in_seconds(f)
            .unwrap_or_else(|_| row.shaper.clone()),
        None => row.shaper.clone(),
    }
}

fn sweep_object<'a>(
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
        fit,
        stopped: sweep.stopped.as_deref(),
    }
}

/// Sweeps as JSON: one object for one limit, an array of objects for several.
/// Fit coefficients are always in periods (Table 1's convention).
pub fn sweep_json(sweeps: &[(Sweep, Option<Fit>)], frequency: Option<f64>) -> String {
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

fn time_unit(frequency: Option<f64>) -> &'static str {
    if frequency.is_some() {
        "s"
    } else {
        "T"
    }
}

/// Sweeps as tables, with each fit in Table 1's layout.
pub fn sweep_table(sweeps: &[(Sweep, Option<Fit>)], frequency: Option<f64>) -> String {
    let mut out = String::new();
    for (s, fit) in sweeps {
        let _ = match s.limit {
            Some(v) => writeln!(out, "{} at V = {v}", s.family),
            None => writeln!(out, "{}", s.family),
        };
        let n = s.rows.first().map_or(0, |r| r.shaper.len());
        let unit = time_unit(frequency);
        let mut head = format!("{:>8}", "damping");
        for i in 1..=n {
            let _ = write!(head, "  {:>12}", format!("t{i} [{unit}]"));
        }
        for i in 1..=n {
            let _ = write!(head, "  {:>10}", format!("A{i}"));
        }
        let _ = writeln!(out, "{head}  certificate");
        for r in &s.rows {
            let sh = row_shaper(r, frequency);
            let mut line = format!("{:>8.4}", r.damping);
            for t in sh.times() {
                let _ = write!(line, "  {t:>12.8}");
            }
            for a in sh.amplitudes() {
                let _ = write!(line, "  {a:>10.7}");
            }
            let status = if r.certificate.passed {
                "passed".to_string()
            } else {
                format!("FAILED (excess {:.2e})", r.certificate.max_excess)
            };
            let _ = writeln!(out, "{line}  {status}");
        }
        if let Some(f) = fit {
            out.push_str(&fit_table(f));
        }
        out.push('\n');
    }
    out
}

/// A fit in Table 1's layout: one row per time and amplitude, columns M0..Md.
pub fn fit_table(f: &Fit) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "fit of degree {}: t_i = (M0 + M1 z + ...) T, A_i = M0 + M1 z + ... (T = undamped period)",
        f.degree
    );
    let mut head = format!("{:>6}", "");
    for k in 0..=f.degree {
        let _ = write!(head, "  {:>12}", format!("M{k}"));
    }
    let _ = writeln!(out, "{head}");
    let rows = f
        .coefficients
        .times
        .iter()
        .enumerate()
        .map(|(i, c)| (format!("t{}", i + 2), c))
        .chain(
            f.coefficients
                .amplitudes
                .iter()
                .enumerate()
                .map(|(i, c)| (format!("A{}", i + 1), c)),
        );
    for (name, c) in rows {
        let mut line = format!("{name:>6}");
        for m in c {
            let _ = write!(line, "  {m:>12.6}");
        }
        let _ = writeln!(out, "{line}");
    }
    let _ = writeln!(
        out,
        "max fit error (rows and midpoints): amplitude {:.3e}, time {:.3e} T",
        f.max_amplitude_error, f.max_time_error
    );
    if let Some(e) = f.max_hump_excess {
        let _ = writeln!(
            out,
            "max hump excess of the fitted shapers: {e:+.3e} ({})",
            if e > LIMIT_SLACK {
                "above the limit"
            } else {
                "within the limit"
            }
        );
    }
    out
}

/// Sweeps as CSV: `limit,damping,t1..tn,A1..An,passed`.
pub fn sweep_csv(sweeps: &[(Sweep, Option<Fit>)], frequency: Option<f64>) -> String {
    let mut out = String::new();
    let n = sweeps
        .first()
        .and_then(|(s, _)| s.rows.first())
        .map_or(0, |r| r.shaper.len());
    let mut head = String::from("limit,damping");
    for i in 1..=n {
        let _ = write!(head, ",t{i}");
    }
    for i in 1..=n {
        let _ = write!(head, ",A{i}");
    }
    let _ = writeln!(out, "{head},passed");
    for (s, _) in sweeps {
        for r in &s.rows {
            let sh = row_shaper(r, frequency);
            let mut line = match s.limit {
                Some(v) => format!("{v:?},{:?}", r.damping),
                None => format!(",{:?}", r.damping),
            };
            for v in sh.times().into_iter().chain(sh.amplitudes()) {
                let _ = write!(line, ",{v:?}");
            }
            let _ = writeln!(out, "{line},{}", r.certificate.passed);
        }
    }
    out
}

/// Sweeps as a C header: the damping grid, the impulse tables and, for each
/// fit, its coefficients (ascending powers of zeta, times in periods) with
/// the measured errors as macros.
pub fn sweep_c(sweeps: &[(Sweep, Option<Fit>)], frequency: Option<f64>) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "/* inshape {}: shaper sweep; times in {}. */",
        env!("CARGO_PKG_VERSION"),
        if frequency.is_some() {
            "seconds"
        } else {
            "periods of the undamped mode"
        }
    );
    let _ = writeln!(out, "#ifndef INSHAPE_SWEEP_H\n#define INSHAPE_SWEEP_H\n");
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (s, fit) in sweeps {
        let name = match s.limit {
            Some(v) => format!("{} V {v}", s.family),
            None => s.family.clone(),
        };
        let id = identifier(&name);
        let up = id.to_ascii_uppercase();
        let n = s.rows.first().map_or(0, |r| r.shaper.len());
        let _ = writeln!(out, "#define {up}_ROWS {}", s.rows.len());
        let _ = writeln!(out, "#define {up}_IMPULSES {n}");
        if let Some(v) = s.limit {
            let _ = writeln!(out, "#define {up}_LIMIT {v:?}");
        }
        let z: Vec<f64> = s.rows.iter().map(|r| r.damping).collect();
        let _ = writeln!(
            out,
            "static const double {id}_damping[{up}_ROWS] = {{ {} }};",
            list(&z)
        );
        for (what, get) in [
            ("times", Shaper::times as fn(&Shaper) -> Vec<f64>),
            ("amplitudes", Shaper::amplitudes),
        ] {
            let _ = writeln!(
                out,
                "static const double {id}_{what}[{up}_ROWS][{up}_IMPULSES] = {{"
            );
            for r in &s.rows {
                let _ = writeln!(out, "    {{ {} }},", list(&get(&row_shaper(r, frequency))));
            }
            let _ = writeln!(out, "}};");
        }
        if let Some(f) = fit {
            let _ = writeln!(out, "/* fit: t_i = T * sum_k M_k zeta^k (i = 2..n), A_i = sum_k M_k zeta^k; normalise A by its sum. */");
            let _ = writeln!(out, "#define {up}_FIT_DEGREE {}", f.degree);
            let _ = writeln!(
                out,
                "#define {up}_FIT_MAX_AMPLITUDE_ERROR {:?}",
                f.max_amplitude_error
            );
            let _ = writeln!(
                out,
                "#define {up}_FIT_MAX_TIME_ERROR {:?}",
                f.max_time_error
            );
            if let Some(e) = f.max_hump_excess {
                let _ = writeln!(out, "#define {up}_FIT_MAX_HUMP_EXCESS {e:?}");
            }
            for (what, rows) in [
                ("times", &f.coefficients.times),
                ("amplitudes", &f.coefficients.amplitudes),
            ] {
                let _ = writeln!(
                    out,
                    "static const double {id}_fit_{what}[{}][{up}_FIT_DEGREE + 1] = {{",
                    rows.len()
                );
                for c in rows.iter() {
                    let _ = writeln!(out, "    {{ {} }},", list(c));
                }
                let _ = writeln!(out, "}};");
            }
        }
        out.push('\n');
    }
    let _ = writeln!(out, "#endif /* INSHAPE_SWEEP_H */");
    out
}

/// One entry of `design --branches --format json`: the design object plus
/// the figures a user picks a branch by.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BranchJson {
    /// The design object, as [`json`] writes it.
    #[serde(flatten)]
    pub design: DesignJson,
    /// The smallest impulse amplitude.
    pub min_amplitude: f64,
    /// The certificate's worst margin (null without a limit).
    pub worst_margin: Option<f64>,
    /// I(limit) of the reference curve.
    pub insensitivity: f64,
}

/// `{"branches": [...]}`: every certified branch, shortest first.
pub fn branches_json(branches: &[crate::branches::Branch]) -> String {
    #[derive(Serialize)]
    struct All {
        branches: Vec<BranchJson>,
    }
    let all = All {
        branches: branches
            .iter()
            .map(|b| BranchJson {
                design: DesignJson::from(&b.design),
                min_amplitude: b.min_amplitude,
                worst_margin: b.worst_margin,
                insensitivity: b.insensitivity,
            })
            .collect(),
    };
    serde_json::to_string_pretty(&all).unwrap_or_default() + "\n"
}

/// The branches as a table: one row each, shortest first, numbered for
/// `--branch K`.
pub fn branches_table(branches: &[crate::branches::Branch]) -> String {
    let mut out = String::new();
    if let Some(first) = branches.first() {
        let _ = writeln!(
            out,
            "{}  ({} Hz, damping {}): {} certified branch(es)",
            first.design.name,
            first.design.frequency,
            first.design.damping,
            branches.len()
        );
    }
    let _ = writeln!(
        out,
        "{:>3}  {:>12}  {:>14}  {:>8}  {:>14}  {:>12}  {:>12}",
        "K",
        "duration [T]",
        "duration [s]",
        "impulses",
        "min amplitude",
        "worst margin",
        "I(limit)"
    );
    for (k, b) in branches.iter().enumerate() {
        let margin = b
            .worst_margin
            .map_or_else(|| "-".to_string(), |m| format!("{m:.3e}"));
        let _ = writeln!(
            out,
            "{:>3}  {:>12.6}  {:>14.9}  {:>8}  {:>14.6}  {:>12}  {:>12.6}",
            k + 1,
            b.design.duration() * b.design.frequency,
            b.design.duration(),
            b.design.shaper.len(),
            b.min_amplitude,
            margin,
            b.insensitivity
        );
    }
    if let Some(first) = branches.first() {
        let _ = writeln!(
            out,
            "I(limit) at limit {}; export one with --branch K",
            first.design.certificate.insensitivity.limit
        );
    }
    out
}
