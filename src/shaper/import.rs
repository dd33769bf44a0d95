//! Reading a shaper back from a file, e.g. to hold a firmware's shaper to a
//! spec: JSON (a design's `json` output, or any `{"impulses": [{"time": ...,
//! "amplitude": ...}, ...]}`), CSV (`time,amplitude` rows), the Klipper
//! fork's `shaper_a_x`/`shaper_t_x` lines (config or `SET_INPUT_SHAPER`), and
//! RepRapFirmware's `M593 P"custom"` line in its 3.6 and its 3.4/3.5 meaning.
//! Times are in seconds. Named firmware shapers (`M593 P"zvd" F40`, Marlin's
//! `M593 F40 D0.1`, mainline Klipper's `shaper_type_x: mzv`) need the
//! firmware's family definitions and are read by [`crate::firmware`].

use super::ShaperError;
use serde::Deserialize;
use thiserror::Error;

use super::{Impulse, Shaper};
use crate::format::Format;

/// Why a shaper file cannot be read.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ImportError {
    /// Not JSON, or no `impulses` array of `{time, amplitude}` objects.
    #[error("not a shaper file: {0}")]
    Json(String),
    /// A line of a text format that cannot be read.
    #[error("line {line}, column {column}: {message}")]
    Syntax {
        /// 1-based line.
        line: usize,
        /// 1-based column (characters).
        column: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// The text can be read in more than one way, or not as the format asked.
    #[error("{0}")]
    Ambiguous(String),
    /// Impulses that are not a shaper.
    #[error(transparent)]
    Shaper(#[from] ShaperError),
    /// A format designs are written in but shapers are not read from.
    #[error("`{}` is written, not read", .0.as_str())]
    NotRead(Format),
    /// A firmware's named shaper (not a list of impulses): read it with
    /// [`crate::firmware::read_firmware_shaper`].
    #[error("line {line} names a firmware shaper ({what}), not a list of impulses")]
    Named {
        /// 1-based line.
        line: usize,
        /// The line's command or key.
        what: String,
    },
}

impl ImportError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        match self {
            ImportError::Json(_) => "inshape::shaper::json",
            ImportError::Syntax { .. } => "inshape::shaper::syntax",
            ImportError::Ambiguous(_) => "inshape::shaper::ambiguous",
            ImportError::Named { .. } => "inshape::shaper::named",
            ImportError::NotRead(_) => "inshape::shaper::not_read",
            ImportError::Shaper(e) => e.code(),
        }
    }

    /// How to fix the file.
    pub fn help(&self) -> &'static str {
        match self {
            ImportError::Json(_) => {
                "give the JSON of a design (`format` = json), or {\"impulses\": [{\"time\": 0.0, \"amplitude\": 0.5}, ...]} with times in seconds"
            }
            ImportError::Syntax { .. } => {
                "CSV: an optional `time,amplitude` header, then `seconds,amplitude` rows; Klipper: `shaper_a_x: a1, a2, ...` and `shaper_t_x: t1, t2, ...`; RepRapFirmware: `M593 P\"custom\" H... T...`"
            }
            ImportError::Ambiguous(_) => {
                "name the format: `shaper_format` = rrf (RepRapFirmware 3.6+) or rrf35 (3.4/3.5), klipper (mainline), klipper-fork, csv or json"
            }
            ImportError::NotRead(_) => {
                "read json, csv, klipper (mainline), klipper-fork, rrf or rrf35, or leave the format to be decided from the text"
            }
            ImportError::Named { .. } => {
                "read named firmware shapers with `inshape::firmware::read_firmware_shaper`, which knows the firmware's families"
            }
            ImportError::Shaper(e) => e.help(),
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
    /// How the text was read (format, and for RepRapFirmware which meaning).
    pub read_as: String,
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
pub(super) fn read_shaper_json(text: &str) -> Result<ImportedShaper, ImportError> {
    let file: ShaperFile =
        serde_json::from_str(text).map_err(|e| ImportError::Json(e.to_string()))?;
    imported(Shaper::new(file.impulses)?, "JSON")
}

fn imported(raw: Shaper, read_as: &str) -> Result<ImportedShaper, ImportError> {
    let given_sum = raw.amplitude_sum();
    let shaper = if (given_sum - 1.0).abs() > 1e-12 {
        raw.normalized()?
    } else {
        raw
    };
    Ok(ImportedShaper {
        shaper,
        given_sum,
        read_as: read_as.into(),
    })
}

/// Reads a shaper in `format` (one that [`Format::reads`]; `None` decides
/// from the text: `{` JSON, `shaper_a_`/`shaper_t_` Klipper fork
/// (`shaper_type`/`shaper_freq_` alone: mainline Klipper, a named shaper),
/// `M593` RepRapFirmware (3.6 or 3.4/3.5: the one under which the line is a
/// valid shaper, a comment naming the version, or an error), else CSV).
/// Every unreadable line is a located [`ImportError::Syntax`]; a format that
/// is only written is [`ImportError::NotRead`].
///
/// ```
/// use inshape::export::Format;
/// use inshape::shaper::read_shaper;
/// let csv = "time,amplitude\n0,0.5\n0.0125,0.5\n";
/// assert_eq!(read_shaper(csv, None).unwrap().shaper.len(), 2);
/// let fork = "[input_shaper]\nshaper_type_x: custom\nshaper_a_x: 1, 1\nshaper_t_x: 0, 0.0125\n";
/// let s = read_shaper(fork, None).unwrap();
/// assert_eq!(s.shaper.amplitudes(), vec![0.5, 0.5]);
/// let rrf = "M593 P\"custom\" H0.5 T0.0125\n";
/// let s = read_shaper(rrf, Some(Format::Rrf)).unwrap();
/// assert_eq!(s.shaper.times(), vec![0.0, 0.0125]);
/// ```
pub fn read_shaper(text: &str, format: Option<Format>) -> Result<ImportedShaper, ImportError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    match format.or_else(|| detect(text)) {
        Some(Format::Json) => read_shaper_json(text),
        Some(Format::Csv) => read_csv(text),
        Some(Format::KlipperFork) => read_klipper(text),
        Some(Format::Klipper) => read_klipper_mainline(text),
        Some(f @ (Format::Rrf | Format::Rrf35)) => read_m593(text, Some(f)),
        None => read_m593(text, None),
        Some(f @ (Format::Table | Format::Toml | Format::C | Format::Marlin)) => {
            Err(ImportError::NotRead(f))
        }
    }
}

/// The format the text is in (`None` for an `M593` line of either meaning).
fn detect(text: &str) -> Option<Format> {
    if text.trim_start().starts_with('{') {
        return Some(Format::Json);
    }
    let code = |l: &str| strip_comment(l, &['#', ';']).trim().to_ascii_lowercase();
    if text.lines().any(|l| {
        let c = code(l);
        ["shaper_a_", "shaper_t_", "shaper_type", "shaper_freq_"]
            .iter()
            .any(|k| c.contains(k))
    }) {
        Some(Format::KlipperFork)
    } else if text.lines().any(|l| code(l).starts_with("m593")) {
        None
    } else {
        Some(Format::Csv)
    }
}

fn strip_comment<'a>(line: &'a str, marks: &[char]) -> &'a str {
    line.find(marks).map_or(line, |i| &line[..i])
}

/// A located [`ImportError::Syntax`], as whichever error type the caller returns.
fn syntax<E: From<ImportError>>(line: usize, column: usize, message: String) -> E {
    ImportError::Syntax {
        line,
        column,
        message,
    }
    .into()
}

/// A number at a 1-based position, or a located error.
fn number(field: &str, line: usize, column: usize) -> Result<f64, ImportError> {
    let t = field.trim();
    match t.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(syntax(
            line,
            column + (field.chars().count() - field.trim_start().chars().count()),
            format!("expected a finite number, found `{t}`"),
        )),
    }
}

/// Comma-separated numbers starting at column `column` of `line`.
fn numbers(list: &str, sep: char, line: usize, column: usize) -> Result<Vec<f64>, ImportError> {
    let mut out = Vec::new();
    let mut col = column;
    for field in list.split(sep) {
        out.push(number(field, line, col)?);
        col += field.chars().count() + 1;
    }
    Ok(out)
}

/// `time,amplitude` rows (seconds); one optional header line, `#` comments.
fn read_csv(text: &str) -> Result<ImportedShaper, ImportError> {
    let mut times = Vec::new();
    let mut amps = Vec::new();
    let mut header_seen = false;
    for (i, raw) in text.lines().enumerate() {
        let line = strip_comment(raw, &['#']);
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        let is_header = !header_seen
            && times.is_empty()
            && fields.iter().any(|f| f.trim().parse::<f64>().is_err());
        if is_header {
            header_seen = true;
            continue;
        }
        if fields.len() != 2 {
            return Err(syntax(
                i + 1,
                1,
                format!(
                    "expected two fields `time,amplitude`, found {}",
                    fields.len()
                ),
            ));
        }
        times.push(number(fields[0], i + 1, 1)?);
        amps.push(number(fields[1], i + 1, fields[0].chars().count() + 2)?);
    }
    if times.is_empty() {
        return Err(syntax(
            text.lines().count().max(1),
            1,
            "no `time,amplitude` rows".into(),
        ));
    }
    imported(Shaper::from_parts(&times, &amps)?, "CSV")
}

/// One `key: value` of a Klipper configuration, or `KEY=value` of a
/// `SET_INPUT_SHAPER` command: the key lower-cased, the value's text and its
/// 1-based line and column.
pub(crate) struct KlipperKey {
    /// The key, lower-cased (`shaper_freq_x`).
    pub key: String,
    /// The value as written.
    pub value: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column of the value.
    pub column: usize,
}

impl KlipperKey {
    /// The value as a number, located on error.
    pub(crate) fn number(&self) -> Result<f64, ImportError> {
        number(&self.value, self.line, self.column)
    }

    /// The 1-based column of the value's first non-blank character.
    pub(crate) fn value_column(&self) -> usize {
        self.column + (self.value.chars().count() - self.value.trim_start().chars().count())
    }

    /// The value as comma-separated numbers, located on error.
    pub(crate) fn numbers(&self) -> Result<Vec<f64>, ImportError> {
        numbers(&self.value, ',', self.line, self.column)
    }
}

/// Every `key: value` (or `key = value`) line and `SET_INPUT_SHAPER`
/// parameter of `text`, `#` and `;` comments stripped.
pub(crate) fn klipper_keys(text: &str) -> Vec<KlipperKey> {
    let mut keys = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = strip_comment(raw, &['#', ';']);
        if line
            .trim_start()
            .to_ascii_lowercase()
            .starts_with("set_input_shaper")
        {
            let mut col = 1;
            for token in line.split(' ') {
                if let Some((k, v)) = token.split_once('=') {
                    keys.push(KlipperKey {
                        key: k.to_ascii_lowercase(),
                        value: v.to_string(),
                        line: i + 1,
                        column: col + k.chars().count() + 1,
                    });
                }
                col += token.chars().count() + 1;
            }
            continue;
        }
        let Some(sep) = line.find([':', '=']) else {
            continue;
        };
        keys.push(KlipperKey {
            key: line[..sep].trim().to_ascii_lowercase(),
            value: line[sep + 1..].to_string(),
            line: i + 1,
            column: line[..sep].chars().count() + 2,
        });
    }
    keys
}

/// Whether a key configures one of mainline Klipper's fixed families.
fn is_mainline_key(key: &str) -> bool {
    key == "shaper_type" || key.starts_with("shaper_type_") || key.starts_with("shaper_freq_")
}

/// The Klipper fork's `shaper_a_<axis>` and `shaper_t_<axis>`, as config
/// lines (`key: value` or `key = value`) or `SET_INPUT_SHAPER` parameters;
/// mainline's `shaper_type_<axis>`/`shaper_freq_<axis>` without them come
/// back as [`ImportError::Named`].
fn read_klipper(text: &str) -> Result<ImportedShaper, ImportError> {
    // (axis, line, values) of each key.
    let mut a: Vec<(String, usize, Vec<f64>)> = Vec::new();
    let mut t: Vec<(String, usize, Vec<f64>)> = Vec::new();
    let keys = klipper_keys(text);
    for k in &keys {
        for (prefix, into) in [("shaper_a_", &mut a), ("shaper_t_", &mut t)] {
            if let Some(axis) = k.key.strip_prefix(prefix) {
                into.push((axis.into(), k.line, k.numbers()?));
            }
        }
    }
    if a.is_empty() && t.is_empty() {
        if let Some(k) = keys.iter().find(|k| is_mainline_key(&k.key)) {
            return Err(ImportError::Named {
                line: k.line,
                what: format!("mainline Klipper `{}`", k.key),
            });
        }
    }
    let (Some(first_a), Some(first_t)) = (a.first(), t.first()) else {
        return Err(ImportError::Ambiguous(
            "a Klipper custom shaper needs both `shaper_a_<axis>` and `shaper_t_<axis>`".into(),
        ));
    };
    if a.iter().chain(&t).any(|(axis, ..)| *axis != first_a.0) {
        return Err(ImportError::Ambiguous(format!(
            "the file has custom shapers for several axes ({}); keep the lines of one axis",
            a.iter()
                .map(|(x, ..)| x.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let (amps, times) = (&first_a.2, &first_t.2);
    if amps.len() != times.len() {
        return Err(syntax(
            first_t.1,
            1,
            format!(
                "`shaper_t_{}` has {} times but `shaper_a_{}` {} amplitudes",
                first_a.0,
                times.len(),
                first_a.0,
                amps.len()
            ),
        ));
    }
    imported(
        Shaper::from_parts(times, amps)?,
        &format!("Klipper fork custom shaper (axis {})", first_a.0),
    )
}

/// Mainline Klipper's named shaper: always [`ImportError::Named`] (the
/// firmware module builds the shaper), or an error naming the fork's lines
/// when the text has `shaper_a_<axis>`/`shaper_t_<axis>` instead.
fn read_klipper_mainline(text: &str) -> Result<ImportedShaper, ImportError> {
    let keys = klipper_keys(text);
    if let Some(k) = keys
        .iter()
        .find(|k| k.key.starts_with("shaper_a_") || k.key.starts_with("shaper_t_"))
    {
        return Err(syntax(
            k.line,
            k.column,
            format!(
                "`{}` is a line of the Klipper fork's custom shaper, which mainline Klipper does not read; read it with the format `klipper-fork`",
                k.key
            ),
        ));
    }
    match keys.iter().find(|k| is_mainline_key(&k.key)) {
        Some(k) => Err(ImportError::Named {
            line: k.line,
            what: format!("mainline Klipper `{}`", k.key),
        }),
        None => Err(ImportError::Ambiguous(
            "no mainline Klipper shaper: expected `shaper_type_<axis>` (and `shaper_freq_<axis>`) lines".into(),
        )),
    }
}

/// The parameters of an `M593` line: letter -> (column, value text).
pub(crate) struct M593 {
    /// 1-based line.
    pub line: usize,
    /// `(letter, 1-based column of the value, value text)` in order.
    pub params: Vec<(char, usize, String)>,
}

impl M593 {
    /// The value text of `letter`.
    pub(crate) fn get(&self, letter: char) -> Option<(usize, &str)> {
        self.params
            .iter()
            .find(|(l, ..)| *l == letter)
            .map(|(_, c, v)| (*c, v.as_str()))
    }

    /// A number parameter, located on error.
    pub(crate) fn number(&self, letter: char) -> Result<Option<f64>, ImportError> {
        self.get(letter)
            .map(|(c, v)| number(v, self.line, c))
            .transpose()
    }

    /// A `:`-separated list parameter.
    pub(crate) fn list(&self, letter: char) -> Result<Option<Vec<f64>>, ImportError> {
        self.get(letter)
            .map(|(c, v)| numbers(v, ':', self.line, c))
            .transpose()
    }

    /// `P"name"` lower-cased, without quotes.
    pub(crate) fn shaper_type(&self) -> Option<String> {
        self.get('P')
            .map(|(_, v)| v.trim_matches('"').to_ascii_lowercase())
    }
}

/// The single `M593` line of `text` (`;` comments stripped), parsed.
pub(crate) fn m593_line(text: &str) -> Result<M593, ImportError> {
    let mut found: Option<M593> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = strip_comment(raw, &[';']);
        let trimmed = line.trim_start();
        if !trimmed.to_ascii_uppercase().starts_with("M593") {
            if !trimmed.trim().is_empty() {
                return Err(syntax(
                    i + 1,
                    1,
                    format!(
                        "expected only an `M593` line and `;` comments, found `{}`",
                        trimmed.trim()
                    ),
                ));
            }
            continue;
        }
        if found.is_some() {
            return Err(syntax(
                i + 1,
                1,
                "a second `M593` line: give one shaper per file".into(),
            ));
        }
        let start = line.chars().count() - trimmed.chars().count();
        let mut params = Vec::new();
        let mut col = start + 1;
        for (k, token) in trimmed.split(' ').enumerate() {
            if k > 0 && !token.is_empty() {
                let mut chars = token.chars();
                let letter = chars.next().map(|c| c.to_ascii_uppercase()).unwrap_or(' ');
                if !letter.is_ascii_alphabetic() {
                    return Err(syntax(
                        i + 1,
                        col,
                        format!("expected a parameter letter, found `{token}`"),
                    ));
                }
                params.push((letter, col + 1, chars.as_str().to_string()));
            }
            col += token.chars().count() + 1;
        }
        found = Some(M593 {
            line: i + 1,
            params,
        });
    }
    found.ok_or_else(|| syntax(1, 1, "no `M593` line".into()))
}

/// `M593 P"custom" H... T...` in the meaning of `format` (`rrf` or `rrf35`;
/// `None`: the version a comment names, else the only meaning giving a valid
/// shaper).
fn read_m593(text: &str, format: Option<Format>) -> Result<ImportedShaper, ImportError> {
    let m = m593_line(text)?;
    match m.shaper_type().as_deref() {
        Some("custom") => {}
        _ => {
            return Err(ImportError::Named {
                line: m.line,
                what: match m.shaper_type() {
                    Some(p) => format!("M593 P\"{p}\""),
                    None => "M593 without P\"custom\"".into(),
                },
            })
        }
    }
    let h = m.list('H')?.ok_or_else(|| {
        syntax::<ImportError>(
            m.line,
            1,
            "`M593 P\"custom\"` needs `H` (amplitudes)".into(),
        )
    })?;
    let t = m.list('T')?.ok_or_else(|| {
        syntax::<ImportError>(
            m.line,
            1,
            "`M593 P\"custom\"` without `T` spaces the impulses by RRF's own rule; give `T`".into(),
        )
    })?;
    if h.len() != t.len() {
        return Err(syntax(
            m.line,
            m.get('T').map_or(1, |(c, _)| c),
            format!(
                "`H` has {} values but `T` {}; they must match",
                h.len(),
                t.len()
            ),
        ));
    }
    let v36 = || -> Result<Shaper, ImportError> {
        let mut a = h.clone();
        a.push(1.0 - h.iter().sum::<f64>());
        let mut times = vec![0.0];
        times.extend(&t);
        Ok(Shaper::from_parts(&times, &a)?)
    };
    let v35 = || -> Result<Shaper, ImportError> {
        let mut a = Vec::with_capacity(h.len() + 1);
        let mut prev = 0.0;
        for &c in &h {
            a.push(c - prev);
            prev = c;
        }
        a.push(1.0 - prev);
        let mut times = vec![0.0];
        for &d in &t {
            times.push(times[times.len() - 1] + d);
        }
        Ok(Shaper::from_parts(&times, &a)?)
    };
    const V36: &str = "RepRapFirmware 3.6+ M593 P\"custom\" (H amplitudes, T delays)";
    const V35: &str =
        "RepRapFirmware 3.4/3.5 M593 P\"custom\" (H cumulative amplitudes, T durations)";
    let named = |v: &str| {
        text.lines()
            .any(|l| l.contains(&format!("RepRapFirmware {v}")))
    };
    let (shaper, read_as) = match format {
        Some(Format::Rrf) => (v36()?, V36),
        Some(Format::Rrf35) => (v35()?, V35),
        _ if named("3.6") => (v36()?, V36),
        _ if named("3.4") || named("3.5") => (v35()?, V35),
        _ => match (v36(), v35()) {
            (Ok(s), Err(_)) => (s, V36),
            (Err(_), Ok(s)) => (s, V35),
            (Err(e), Err(_)) => return Err(e),
            (Ok(_), Ok(_)) => {
                return Err(ImportError::Ambiguous(format!(
                    "line {}: this M593 line is a valid shaper both as RepRapFirmware 3.6+ (H amplitudes, T delays) and as 3.4/3.5 (H cumulative amplitudes, T durations)",
                    m.line
                )))
            }
        },
    };
    imported(shaper, read_as)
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
            Err(ImportError::Shaper(
                crate::shaper::ShaperError::FirstNotAtZero { .. }
            ))
        ));
        assert!(matches!(
            read_shaper_json("[1, 2]"),
            Err(ImportError::Json(_))
        ));
    }
}
