//! TOML text to [`Spec`]: serde types with `deny_unknown_fields`, structural
//! choices (which of two exclusive keys), then [`Spec::validate`]; every error
//! is located through an index of key paths to spans.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use toml::de::{DeTable, DeValue};

use super::error::{SpecError, SpecErrorCode};
use super::{
    Amplitudes, AtModel, Band, CurveForm, CurveSpec, Frequency, FrequencyRange, Grid, Length,
    Method, Minimize, Mode, Multimode, Objective, Prefer, ShaperOptions, SolverOptions, Spec,
    ZeroSpec,
};

impl std::str::FromStr for Spec {
    type Err = SpecError;

    /// Parses spec TOML text (messages name the source `spec.toml`; use
    /// [`parse`] to give the file name, [`load`] to read a file).
    ///
    /// ```
    /// use inshape::spec::Spec;
    /// let spec: Spec = "[[mode]]\nfrequency = 50.0\ndamping = 0.1\n\n[curve]\nhumps = 2\nlimit = 0.05\n"
    ///     .parse()
    ///     .unwrap();
    /// assert_eq!(spec.modes[0].frequency, 50.0);
    /// let err = "[[mode]]\nfrequncy = 50.0\n".parse::<Spec>().unwrap_err();
    /// assert_eq!(err.code.as_str(), "inshape::spec::unknown_key");
    /// ```
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        parse(text, "spec.toml")
    }
}

/// Reads and parses a spec file.
pub fn load(path: impl AsRef<std::path::Path>) -> Result<Spec, SpecError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        SpecError::new(
            SpecErrorCode::Unreadable,
            None,
            format!("cannot read the spec file: {e}"),
            "check the path; spec files are TOML text (see docs/spec.md)",
        )
        .in_file(&name)
    })?;
    parse(&text, &name)
}

/// Parses spec text; `file` names the source in messages.
pub fn parse(text: &str, file: &str) -> Result<Spec, SpecError> {
    // A byte-order mark is not text: columns count from what an editor shows.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let index = SpanIndex::build(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        SpecError::new(
            SpecErrorCode::Syntax,
            None,
            format!("TOML syntax error: {}", e.message().trim()),
            "fix the TOML syntax (strings in quotes, `key = value`, tables in [brackets])",
        )
        .located(file, text, span)
    })?;
    let raw: RawSpec = toml::from_str(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        serde_error(e.message(), index.path_at(span.start)).located(file, text, span)
    })?;
    let spec = raw.into_spec().map_err(|e| index.locate(e, file, text))?;
    super::validate::validate(&spec).map_err(|e| index.locate(e, file, text))?;
    Ok(spec)
}

/// Key paths (`mode[0].damping`) to the spans of their values, from toml's
/// spanned document tree.
struct SpanIndex {
    spans: BTreeMap<String, Range<usize>>,
}

impl SpanIndex {
    fn build(text: &str) -> Result<Self, toml::de::Error> {
        let doc = DeTable::parse(text)?;
        let mut spans = BTreeMap::new();
        spans.insert(String::new(), 0..0);
        index_table(doc.get_ref(), "", &mut spans);
        Ok(Self { spans })
    }

    /// The span of `path`, or of its nearest ancestor that the file has.
    fn span_of(&self, path: &str) -> Range<usize> {
        let mut p = path.to_string();
        loop {
            if let Some(s) = self.spans.get(&p) {
                return s.clone();
            }
            match p.rfind(['.', '[']) {
                Some(i) => p.truncate(i),
                None => return 0..0,
            }
        }
    }

    /// The innermost path whose span contains byte `at`.
    fn path_at(&self, at: usize) -> Option<String> {
        self.spans
            .iter()
            .filter(|(p, s)| !p.is_empty() && s.start <= at && at < s.end.max(s.start + 1))
            .min_by_key(|(_, s)| s.len())
            .map(|(p, _)| p.clone())
    }

    fn locate(&self, e: SpecError, file: &str, text: &str) -> SpecError {
        let span = self.span_of(e.key.as_deref().unwrap_or(""));
        e.located(file, text, span)
    }
}

fn index_table(table: &DeTable<'_>, prefix: &str, spans: &mut BTreeMap<String, Range<usize>>) {
    for (key, value) in table.iter() {
        let path = if prefix.is_empty() {
            key.get_ref().to_string()
        } else {
            format!("{prefix}.{}", key.get_ref())
        };
        // A table's own span may be empty; its key then locates it.
        let span = if value.span().is_empty() {
            key.span()
        } else {
            value.span()
        };
        spans.insert(path.clone(), span);
        index_value(value.get_ref(), &path, spans);
    }
}

fn index_value(value: &DeValue<'_>, path: &str, spans: &mut BTreeMap<String, Range<usize>>) {
    match value {
        DeValue::Table(t) => index_table(t, path, spans),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let p = format!("{path}[{i}]");
                if !item.span().is_empty() {
                    spans.insert(p.clone(), item.span());
                }
                index_value(item.get_ref(), &p, spans);
            }
        }
        _ => {}
    }
}

/// Turns a serde message into a coded error with a hint.
fn serde_error(message: &str, key: Option<String>) -> SpecError {
    let message = message.trim().to_string();
    let (code, help) = if message.starts_with("unknown field") {
        let suggestion = suggest(&message)
            .map(|s| format!("did you mean `{s}`? "))
            .unwrap_or_default();
        (
            SpecErrorCode::UnknownKey,
            format!("{suggestion}remove or rename the key; docs/spec.md lists every key"),
        )
    } else if message.starts_with("unknown variant") {
        (
            SpecErrorCode::UnknownValue,
            "use one of the names listed in the message".to_string(),
        )
    } else if message.starts_with("missing field") {
        (
            SpecErrorCode::MissingKey,
            "add the key; docs/spec.md gives its meaning and default".to_string(),
        )
    } else if message.contains("invalid type") && message.contains("expected a sequence") {
        (
            SpecErrorCode::WrongType,
            "write tables that may repeat as arrays of tables: [[mode]], [[band]], [[curve.zero]]"
                .to_string(),
        )
    } else if message.starts_with("invalid type")
        || message.starts_with("invalid value")
        || message.starts_with("invalid length")
    {
        (
            SpecErrorCode::WrongType,
            "give the value the type docs/spec.md shows (numbers unquoted, ranges as [low, high])"
                .to_string(),
        )
    } else {
        (
            SpecErrorCode::Syntax,
            "see docs/spec.md for the format".to_string(),
        )
    };
    SpecError::new(code, key, message, help)
}

/// The expected key closest to the unknown one in an "unknown field" message.
fn suggest(message: &str) -> Option<String> {
    let mut names = message.split('`').skip(1).step_by(2);
    let unknown = names.next()?;
    names
        .map(|n| (edit_distance(unknown, n), n))
        .filter(|(d, n)| *d <= 2.max(n.len() / 3))
        .min()
        .map(|(_, n)| n.to_string())
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    name: Option<String>,
    description: Option<String>,
    #[serde(default)]
    mode: Vec<RawMode>,
    shaper: Option<RawShaper>,
    curve: Option<RawCurve>,
    #[serde(default)]
    band: Vec<RawBand>,
    grid: Option<RawGrid>,
    objective: Option<RawObjective>,
    solver: Option<RawSolver>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMode {
    frequency: Option<f64>,
    damping: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShaper {
    impulses: Option<u32>,
    amplitudes: Option<Amplitudes>,
    multimode: Option<Multimode>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCurve {
    limit: Option<f64>,
    humps: Option<u32>,
    humps_below: Option<u32>,
    humps_above: Option<u32>,
    at_model: Option<AtModel>,
    derivatives: Option<u32>,
    #[serde(default)]
    zero: Vec<RawZero>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawZero {
    ratio: Option<f64>,
    frequency: Option<f64>,
    damping: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBand {
    ratio: Option<Pair>,
    frequency: Option<Pair>,
    damping: Option<Pair>,
    limit: Option<f64>,
    mode: Option<usize>,
}

/// A `[low, high]` range. serde's `[f64; 2]` would silently drop a third
/// element from a TOML array, so the length is checked here.
struct Pair([f64; 2]);

impl<'de> Deserialize<'de> for Pair {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct PairVisitor;
        impl<'de> Visitor<'de> for PairVisitor {
            type Value = Pair;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a range [low, high] of two numbers")
            }
            fn visit_seq<S: de::SeqAccess<'de>>(self, mut seq: S) -> Result<Pair, S::Error> {
                let mut items = Vec::with_capacity(2);
                while let Some(v) = seq.next_element::<f64>()? {
                    items.push(v);
                }
                match items[..] {
                    [lo, hi] => Ok(Pair([lo, hi])),
                    _ => Err(de::Error::invalid_length(items.len(), &self)),
                }
            }
        }
        deserializer.deserialize_seq(PairVisitor)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    step: Option<f64>,
    step_seconds: Option<f64>,
    max_duration: Option<f64>,
    max_duration_seconds: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObjective {
    minimize: Option<Minimize>,
    duration: Option<f64>,
    duration_seconds: Option<f64>,
    prefer: Option<Prefer>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSolver {
    method: Option<Method>,
    tolerance: Option<f64>,
    polish: Option<bool>,
}

fn conflict(key: String, a: &str, b: &str) -> SpecError {
    SpecError::new(
        SpecErrorCode::Conflict,
        Some(key),
        format!("`{a}` and `{b}` exclude each other"),
        format!("keep one of `{a}` and `{b}`"),
    )
}

fn missing(key: String, what: &str, help: &str) -> SpecError {
    SpecError::new(
        SpecErrorCode::MissingKey,
        Some(key),
        what.to_string(),
        help.to_string(),
    )
}

/// One of two exclusive keys: `Ok(None)` if neither, an error if both.
fn either<T>(
    table: &str,
    (a, va): (&str, Option<T>),
    (b, vb): (&str, Option<T>),
) -> Result<Option<(bool, T)>, SpecError> {
    match (va, vb) {
        (Some(_), Some(_)) => Err(conflict(format!("{table}.{b}"), a, b)),
        (Some(v), None) => Ok(Some((true, v))),
        (None, Some(v)) => Ok(Some((false, v))),
        (None, None) => Ok(None),
    }
}

fn length(
    table: &str,
    periods: (&str, Option<f64>),
    seconds: (&str, Option<f64>),
) -> Result<Option<Length>, SpecError> {
    Ok(either(table, periods, seconds)?.map(|(is_periods, v)| {
        if is_periods {
            Length::Periods(v)
        } else {
            Length::Seconds(v)
        }
    }))
}

impl RawSpec {
    fn into_spec(self) -> Result<Spec, SpecError> {
        let modes = self
            .mode
            .into_iter()
            .enumerate()
            .map(|(i, m)| {
                let frequency = m.frequency.ok_or_else(|| {
                    missing(
                        format!("mode[{i}]"),
                        "this [[mode]] has no `frequency`",
                        "add `frequency = <Hz>` to the [[mode]] table",
                    )
                })?;
                Ok(Mode::hertz(frequency).with_damping(m.damping.unwrap_or(0.0)))
            })
            .collect::<Result<Vec<_>, SpecError>>()?;
        let shaper = self
            .shaper
            .map_or_else(ShaperOptions::default, |s| ShaperOptions {
                impulses: s.impulses,
                amplitudes: s.amplitudes.unwrap_or_default(),
                multimode: s.multimode.unwrap_or_default(),
            });
        let curve = self.curve.map(RawCurve::into_curve).transpose()?;
        let bands = self
            .band
            .into_iter()
            .enumerate()
            .map(|(i, b)| b.into_band(i))
            .collect::<Result<Vec<_>, _>>()?;
        let grid = self.grid.map(RawGrid::into_grid).transpose()?;
        let objective = self
            .objective
            .map(RawObjective::into_objective)
            .transpose()?;
        let solver = self
            .solver
            .map_or_else(SolverOptions::default, |s| SolverOptions {
                method: s.method.unwrap_or_default(),
                tolerance: s.tolerance.unwrap_or(SolverOptions::default().tolerance),
                polish: s.polish.unwrap_or(SolverOptions::default().polish),
            });
        Ok(Spec {
            name: self.name,
            description: self.description,
            modes,
            shaper,
            curve,
            bands,
            grid,
            objective,
            solver,
        })
    }
}

impl RawCurve {
    fn into_curve(self) -> Result<CurveSpec, SpecError> {
        let skewed = self.humps_below.is_some() || self.humps_above.is_some();
        let forms = [
            ("humps", self.humps.is_some()),
            ("humps_below", skewed),
            ("derivatives", self.derivatives.is_some()),
        ];
        let given: Vec<&str> = forms.iter().filter(|f| f.1).map(|f| f.0).collect();
        if given.len() > 1 {
            return Err(conflict(format!("curve.{}", given[1]), given[0], given[1]));
        }
        if self.at_model.is_some() && !skewed {
            return Err(SpecError::new(
                SpecErrorCode::NotApplicable,
                Some("curve.at_model".into()),
                "`at_model` belongs to the skewed form (`humps_below`/`humps_above`)",
                "remove `at_model`, or describe the curve with `humps_below` and `humps_above`",
            ));
        }
        let form = if let Some(n) = self.humps {
            CurveForm::Humps(n)
        } else if let Some(k) = self.derivatives {
            CurveForm::Derivatives(k)
        } else if skewed {
            let at_model = self.at_model.ok_or_else(|| {
                missing(
                    "curve".into(),
                    "the skewed form needs `at_model`",
                    "add `at_model = \"zero\"` or `at_model = \"hump\"`",
                )
            })?;
            CurveForm::Skewed {
                below: self.humps_below.unwrap_or(0),
                above: self.humps_above.unwrap_or(0),
                at_model,
            }
        } else {
            return Err(missing(
                "curve".into(),
                "[curve] does not say what curve to build",
                "add `humps = N` (symmetric EI), `humps_below`/`humps_above`/`at_model` (skewed) or `derivatives = K` (ZV, ZVD, ...)",
            ));
        };
        let zeros =
            self.zero
                .into_iter()
                .enumerate()
                .map(|(i, z)| {
                    let table = format!("curve.zero[{i}]");
                    let at =
                        match either(&table, ("ratio", z.ratio), ("frequency", z.frequency))? {
                            Some((true, r)) => Frequency::Ratio(r),
                            Some((false, f)) => Frequency::Hertz(f),
                            None => return Err(missing(
                                table,
                                "this [[curve.zero]] has no location",
                                "add `ratio = <ratio to the reference mode>` or `frequency = <Hz>`",
                            )),
                        };
                    Ok(ZeroSpec {
                        at,
                        damping: z.damping,
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
        Ok(CurveSpec {
            form,
            limit: self.limit,
            zeros,
        })
    }
}

impl RawBand {
    fn into_band(self, i: usize) -> Result<Band, SpecError> {
        let table = format!("band[{i}]");
        let at = match either(&table, ("ratio", self.ratio), ("frequency", self.frequency))? {
            Some((true, Pair(r))) => FrequencyRange::Ratio(r),
            Some((false, Pair(f))) => FrequencyRange::Hertz(f),
            None => {
                return Err(missing(
                    table,
                    "this [[band]] has no frequency range",
                    "add `ratio = [low, high]` (ratios to the band's mode) or `frequency = [low, high]` (Hz)",
                ))
            }
        };
        let limit = self.limit.ok_or_else(|| {
            missing(
                table.clone(),
                "this [[band]] has no `limit`",
                "add `limit = 0.05` (the largest V allowed over the band)",
            )
        })?;
        Ok(Band {
            at,
            damping: self.damping.map(|Pair(d)| d),
            limit,
            mode: self.mode.unwrap_or(0),
        })
    }
}

impl RawGrid {
    fn into_grid(self) -> Result<Grid, SpecError> {
        let d = Grid::default();
        Ok(Grid {
            step: length(
                "grid",
                ("step", self.step),
                ("step_seconds", self.step_seconds),
            )?
            .unwrap_or(d.step),
            max_duration: length(
                "grid",
                ("max_duration", self.max_duration),
                ("max_duration_seconds", self.max_duration_seconds),
            )?
            .unwrap_or(d.max_duration),
        })
    }
}

impl RawObjective {
    fn into_objective(self) -> Result<Objective, SpecError> {
        Ok(Objective {
            minimize: self.minimize.unwrap_or_default(),
            duration: length(
                "objective",
                ("duration", self.duration),
                ("duration_seconds", self.duration_seconds),
            )?,
            prefer: self.prefer.unwrap_or_default(),
        })
    }
}

impl<'de> Deserialize<'de> for Amplitudes {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct AmplitudesVisitor;
        impl<'de> Visitor<'de> for AmplitudesVisitor {
            type Value = Amplitudes;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"positive\", \"free\", \"unity\" or a table { min = ..., max = ... }")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Amplitudes, E> {
                match v {
                    "positive" => Ok(Amplitudes::Positive),
                    "free" => Ok(Amplitudes::Free),
                    "unity" => Ok(Amplitudes::Unity),
                    other => Err(E::unknown_variant(
                        other,
                        &["positive", "free", "unity", "{ min, max }"],
                    )),
                }
            }
            fn visit_map<M: MapAccess<'de>>(self, mut map: M) -> Result<Amplitudes, M::Error> {
                let (mut min, mut max) = (None, None);
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "min" => min = Some(map.next_value::<f64>()?),
                        "max" => max = Some(map.next_value::<f64>()?),
                        other => return Err(de::Error::unknown_field(other, &["min", "max"])),
                    }
                }
                Ok(Amplitudes::Bounded {
                    min: min.ok_or_else(|| de::Error::missing_field("min"))?,
                    max: max.ok_or_else(|| de::Error::missing_field("max"))?,
                })
            }
        }
        deserializer.deserialize_any(AmplitudesVisitor)
    }
}
