//! The value rules of spec v1 (docs/spec.md), shared by files and by
//! specs built in Rust. Errors carry key paths; the parser turns them into
//! file locations.

use super::error::{SpecError, SpecErrorCode};
use super::{
    Amplitudes, CurveForm, CurveSpec, Frequency, FrequencyRange, Length, Method, Minimize,
    Multimode, Prefer, Spec,
};
use crate::readable::number;
use crate::sensitivity::MIN_LIMIT;

/// Lowest mode frequency, Hz (a period of about 12 days).
pub(crate) const MIN_FREQUENCY: f64 = 1e-6;
/// Highest mode frequency, Hz.
pub(crate) const MAX_FREQUENCY: f64 = 1e9;
/// Most modes a spec may list.
pub(super) const MAX_MODES: usize = 16;
/// Most humps of a curve.
pub(crate) const MAX_HUMPS: u32 = 16;
/// Highest `derivatives` order: ZVD^9 is already 5.5 periods long, and beyond
/// it the derivative conditions (powers of time up to t^k) lose the precision
/// a 1e-12 residual and a 1e-9 certificate need.
pub(crate) const MAX_DERIVATIVES: u32 = 9;
/// Most `[[curve.zero]]` tables.
pub(super) const MAX_ZEROS: usize = 16;
/// Most `[[band]]` tables.
pub(super) const MAX_BANDS: usize = 32;
/// Largest exact-path impulse count.
pub(super) const MAX_IMPULSES: u32 = 64;
/// Most grid points of the band path.
pub(crate) const MAX_GRID_POINTS: f64 = 4000.0;
/// Longest shaper, in reference periods.
pub(super) const MAX_DURATION_PERIODS: f64 = 100.0;
/// Most impulses of a convolved multi-mode shaper (the product of the
/// modes' impulse counts): beyond this no firmware takes it and certifying
/// it alone takes seconds.
pub(super) const MAX_CONVOLVED_IMPULSES: usize = 1024;
/// Extra zeros lie within these ratios to the reference mode: a shaper a
/// few periods long cannot place a zero 1000 times slower or faster than it.
pub(super) const ZERO_RATIOS: (f64, f64) = (1e-3, 1e3);
/// Bands end below this many times the reference mode's frequency (far
/// beyond what a shaper of a few periods can shape; the phases of the
/// sampled curve lose all precision long before `f64` overflows).
pub(super) const MAX_BAND_RATIO: f64 = 1e9;
/// Longest spec `name`, in characters.
pub(super) const MAX_NAME_CHARS: usize = 200;

fn err(code: SpecErrorCode, key: impl Into<String>, message: String, help: &str) -> SpecError {
    SpecError::new(code, Some(key.into()), message, help)
}

fn range_err(key: impl Into<String>, value: f64, range: &str, help: &str) -> SpecError {
    err(
        SpecErrorCode::OutOfRange,
        key,
        format!("{} is outside {range}", number(value)),
        help,
    )
}

fn positive(key: &str, value: f64, help: &str) -> Result<(), SpecError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(range_err(key, value, "(0, inf) (finite, positive)", help))
    }
}

fn damping(key: &str, value: f64) -> Result<(), SpecError> {
    if value.is_finite() && (0.0..1.0).contains(&value) {
        Ok(())
    } else {
        Err(range_err(
            key,
            value,
            "[0, 1)",
            "a damping ratio is at least 0 and below 1 (critical damping has no vibration to shape)",
        ))
    }
}

fn limit(key: &str, value: f64) -> Result<(), SpecError> {
    if value.is_finite() && value > 0.0 && value < 1.0 {
        if value < MIN_LIMIT {
            return Err(range_err(
                key,
                value,
                &format!("[{MIN_LIMIT:e}, 1)"),
                "limits finer than 1e-6 are below what the solvers resolve; for exact zeros use `derivatives = K` or [[curve.zero]]",
            ));
        }
        Ok(())
    } else {
        Err(range_err(
            key,
            value,
            "(0, 1)",
            "a vibration limit is a fraction of the unshaped vibration, e.g. 0.05 for 5 %",
        ))
    }
}

fn length_key(table: &str, name: &str, l: Length) -> String {
    match l {
        Length::Periods(_) => format!("{table}.{name}"),
        Length::Seconds(_) => format!("{table}.{name}_seconds"),
    }
}

fn length_value(l: Length) -> f64 {
    match l {
        Length::Periods(v) | Length::Seconds(v) => v,
    }
}

impl Spec {
    /// Checks every rule of docs/spec.md.
    pub fn validate(&self) -> Result<(), SpecError> {
        validate(self)
    }
}

pub(super) fn validate(spec: &Spec) -> Result<(), SpecError> {
    validate_name(spec)?;
    validate_modes(spec)?;
    if spec.curve.is_none() && spec.bands.is_empty() {
        return Err(SpecError::new(
            SpecErrorCode::MissingKey,
            None,
            "the spec asks for nothing: it has neither [curve] nor [[band]]",
            "add a [curve] (e.g. `humps = 2` and `limit = 0.05`) or a [[band]] (`ratio = [0.8, 1.2]`, `limit = 0.05`)",
        ));
    }
    validate_shaper(spec)?;
    if let Some(curve) = &spec.curve {
        validate_curve(spec, curve)?;
    }
    validate_bands(spec)?;
    validate_grid_and_objective(spec)?;
    validate_solver(spec)?;
    validate_modes_used(spec)
}

/// The name goes into comments of firmware files and C headers: one line of
/// printable text, so that it can never start a line of its own there.
fn validate_name(spec: &Spec) -> Result<(), SpecError> {
    let Some(name) = &spec.name else {
        return Ok(());
    };
    if let Some(c) = name.chars().find(|c| c.is_control()) {
        return Err(err(
            SpecErrorCode::OutOfRange,
            "name",
            format!(
                "the name contains the control character {:?}; a name is one line of printable text",
                c
            ),
            "remove newlines, tabs, NUL and other control characters from `name`",
        ));
    }
    let chars = name.chars().count();
    if chars > MAX_NAME_CHARS {
        return Err(err(
            SpecErrorCode::TooLarge,
            "name",
            format!("the name has {chars} characters, more than {MAX_NAME_CHARS}"),
            "shorten `name`; it labels outputs and figures",
        ));
    }
    Ok(())
}

fn validate_modes(spec: &Spec) -> Result<(), SpecError> {
    if spec.modes.is_empty() {
        return Err(SpecError::new(
            SpecErrorCode::MissingKey,
            Some("mode".into()),
            "the spec has no [[mode]]",
            "add a mode:\n[[mode]]\nfrequency = 50.0   # Hz\ndamping = 0.0",
        ));
    }
    if spec.modes.len() > MAX_MODES {
        return Err(err(
            SpecErrorCode::TooLarge,
            format!("mode[{MAX_MODES}]"),
            format!(
                "{} modes is more than the {MAX_MODES} supported",
                spec.modes.len()
            ),
            "keep the modes that matter; cover clusters of modes with one [[band]]",
        ));
    }
    for (i, m) in spec.modes.iter().enumerate() {
        let key = format!("mode[{i}].frequency");
        positive(
            &key,
            m.frequency,
            "a mode's frequency is its natural frequency in Hz, e.g. 50.0",
        )?;
        if !(MIN_FREQUENCY..=MAX_FREQUENCY).contains(&m.frequency) {
            return Err(range_err(
                key,
                m.frequency,
                &format!("[{MIN_FREQUENCY:e}, {MAX_FREQUENCY:e}] Hz"),
                "give the natural frequency in Hz; periods outside this range overflow the time arithmetic",
            ));
        }
        damping(&format!("mode[{i}].damping"), m.damping)?;
    }
    Ok(())
}

fn validate_shaper(spec: &Spec) -> Result<(), SpecError> {
    let opts = &spec.shaper;
    if let Some(n) = opts.impulses {
        if spec.curve.is_none() {
            return Err(err(
                SpecErrorCode::NotApplicable,
                "shaper.impulses",
                "`impulses` applies to the exact path ([curve]); on a band spec the grid decides"
                    .into(),
                "remove `impulses`, or set [grid] step and max_duration",
            ));
        }
        if spec.grid.is_some() && spec.bands.is_empty() {
            return Err(err(
                SpecErrorCode::NotApplicable,
                "shaper.impulses",
                "`impulses` does not apply to a [curve] on a [grid]: the curve becomes a band design and the grid decides the impulses".into(),
                "remove `impulses`, or remove [grid] for the exact curve design",
            ));
        }
        if n == 0 || n > MAX_IMPULSES {
            return Err(err(
                SpecErrorCode::TooLarge,
                "shaper.impulses",
                format!("{n} impulses is outside 1..={MAX_IMPULSES}"),
                "leave `impulses` out: the curve determines the count",
            ));
        }
    }
    if let Amplitudes::Bounded { min, max } = opts.amplitudes {
        if !min.is_finite() || !max.is_finite() || min >= max {
            return Err(err(
                SpecErrorCode::EmptyRange,
                "shaper.amplitudes",
                format!("amplitude bounds {{ min = {min}, max = {max} }} are not a range"),
                "give finite bounds with min < max",
            ));
        }
        let grid_compatible = min <= 0.0 && max >= 1.0;
        if (!spec.bands.is_empty() || spec.grid.is_some()) && !grid_compatible {
            return Err(err(
                SpecErrorCode::OutOfRange,
                "shaper.amplitudes",
                format!("on a timing grid the bounds must satisfy min <= 0 < 1 <= max, not min = {min}, max = {max}"),
                "most grid amplitudes are 0 and one impulse may carry everything: use min <= 0 and max >= 1",
            ));
        }
    }
    if opts.multimode == Multimode::Convolve && spec.bands.is_empty() && spec.grid.is_some() {
        return Err(err(
            SpecErrorCode::NotApplicable,
            "shaper.multimode",
            "`multimode = \"convolve\"` convolves exact curve designs, which a [grid] cannot hold"
                .into(),
            "remove [grid], or describe every mode with a [[band]] on the grid",
        ));
    }
    if opts.multimode == Multimode::Convolve && !spec.bands.is_empty() {
        return Err(err(
            SpecErrorCode::NotApplicable,
            "shaper.multimode",
            "`multimode = \"convolve\"` convolves curve designs and does not take [[band]]s".into(),
            "use multimode = \"simultaneous\" (the default) with bands",
        ));
    }
    Ok(())
}

fn validate_curve(spec: &Spec, curve: &CurveSpec) -> Result<(), SpecError> {
    match curve.form {
        CurveForm::Humps(n) => {
            if n == 0 || n > MAX_HUMPS {
                return Err(err(
                    SpecErrorCode::OutOfRange,
                    "curve.humps",
                    format!("{n} humps is outside 1..={MAX_HUMPS}"),
                    "use humps = 1 (EI), 2, 3, ... or `derivatives = K` for ZV-type shapers",
                ));
            }
        }
        CurveForm::Skewed { .. } => {
            let n = curve.hump_count();
            if n == 0 || n > MAX_HUMPS {
                return Err(err(
                    SpecErrorCode::OutOfRange,
                    "curve.humps_below",
                    format!("the skewed curve has {n} humps, outside 1..={MAX_HUMPS}"),
                    "give at least one hump below or above, or at_model = \"hump\"",
                ));
            }
        }
        CurveForm::Derivatives(k) => {
            if k > MAX_DERIVATIVES {
                return Err(err(
                    SpecErrorCode::OutOfRange,
                    "curve.derivatives",
                    format!("{k} derivatives is more than {MAX_DERIVATIVES}"),
                    "ZVD^k shapers beyond a few derivatives are long (k/2 + 1 periods); humps = N gives more insensitivity for the duration",
                ));
            }
        }
    }
    match (curve.form, curve.limit) {
        (CurveForm::Derivatives(_), Some(_)) => {
            return Err(err(
                SpecErrorCode::NotApplicable,
                "curve.limit",
                "`limit` does not apply to `derivatives` (the curve has no humps)".into(),
                "remove `limit`, or use `humps = N` for an EI shaper with limit V",
            ))
        }
        (CurveForm::Derivatives(_), None) => {}
        (_, None) => {
            return Err(err(
                SpecErrorCode::MissingKey,
                "curve",
                "an EI curve needs `limit` (the hump height V)".into(),
                "add `limit = 0.05` to [curve]",
            ))
        }
        (_, Some(v)) => limit("curve.limit", v)?,
    }
    validate_impulse_count(spec, curve)?;
    if curve.zeros.len() > MAX_ZEROS {
        return Err(err(
            SpecErrorCode::TooLarge,
            format!("curve.zero[{MAX_ZEROS}]"),
            format!("{} extra zeros is more than {MAX_ZEROS}", curve.zeros.len()),
            "cover a wide range with a [[band]] instead of many zeros",
        ));
    }
    for (i, z) in curve.zeros.iter().enumerate() {
        let (key, ratio) = match z.at {
            Frequency::Ratio(r) => {
                let key = format!("curve.zero[{i}].ratio");
                positive(
                    &key,
                    r,
                    "a ratio is a frequency divided by the reference mode's",
                )?;
                (key, r)
            }
            Frequency::Hertz(f) => {
                let key = format!("curve.zero[{i}].frequency");
                positive(&key, f, "a zero's frequency is in Hz")?;
                (key, f / spec.reference().frequency)
            }
        };
        let (lo, hi) = ZERO_RATIOS;
        if !(lo..=hi).contains(&ratio) {
            let value = match z.at {
                Frequency::Ratio(r) => r,
                Frequency::Hertz(f) => f,
            };
            let range = match z.at {
                Frequency::Ratio(_) => format!("[{lo:e}, {hi:e}] (ratios to the reference mode)"),
                Frequency::Hertz(_) => format!(
                    "[{}, {}] Hz ({lo:e} to {hi:e} times the reference mode)",
                    number(lo * spec.reference().frequency),
                    number(hi * spec.reference().frequency)
                ),
            };
            return Err(range_err(
                key,
                value,
                &range,
                "an extra zero shapes a frequency near the reference mode; cover far-off modes with their own [[mode]] and multimode = \"convolve\"",
            ));
        }
        if let Some(d) = z.damping {
            damping(&format!("curve.zero[{i}].damping"), d)?;
        }
    }
    if spec.shaper.multimode == Multimode::Convolve && !curve.zeros.is_empty() {
        return Err(err(
            SpecErrorCode::NotApplicable,
            "curve.zero",
            "[[curve.zero]] does not combine with multimode = \"convolve\"".into(),
            "list the frequency as another [[mode]] (convolve shapes each mode), or use multimode = \"simultaneous\"",
        ));
    }
    if spec.shaper.multimode == Multimode::Convolve {
        let per_mode = curve
            .counts(spec.shaper.amplitudes == Amplitudes::Unity)
            .impulses;
        let total = (0..spec.modes.len())
            .try_fold(1usize, |n, _| n.checked_mul(per_mode))
            .unwrap_or(usize::MAX);
        if total > MAX_CONVOLVED_IMPULSES {
            return Err(err(
                SpecErrorCode::TooLarge,
                "shaper.multimode",
                format!(
                    "convolving {} modes of {per_mode} impulses each gives {} impulses, more than {MAX_CONVOLVED_IMPULSES}",
                    spec.modes.len(),
                    if total == usize::MAX { "astronomically many".to_string() } else { total.to_string() }
                ),
                "shape fewer modes by convolution (cover clusters of modes with one [[band]]), or use multimode = \"simultaneous\"",
            ));
        }
    }
    Ok(())
}

/// An explicit `impulses` must make the exact system square.
fn validate_impulse_count(spec: &Spec, curve: &CurveSpec) -> Result<(), SpecError> {
    let Some(asked) = spec.shaper.impulses else {
        return Ok(());
    };
    let unity = spec.shaper.amplitudes == Amplitudes::Unity;
    let counts = curve.counts(unity);
    let unknowns = counts.unknowns(asked as usize, unity);
    if unknowns == counts.equations {
        return Ok(());
    }
    let per_zero = if unity { "two impulses" } else { "one impulse" };
    Err(err(
        SpecErrorCode::NotSquare,
        "shaper.impulses",
        format!(
            "impulses = {asked} gives {unknowns} unknowns but the curve has {} equations; this curve needs impulses = {}",
            counts.equations, counts.impulses
        ),
        &format!(
            "remove `impulses` (the curve decides), or change the curve: each hump adds two equations, each [[curve.zero]] two equations and {per_zero}"
        ),
    ))
}

fn validate_bands(spec: &Spec) -> Result<(), SpecError> {
    if spec.bands.len() > MAX_BANDS {
        return Err(err(
            SpecErrorCode::TooLarge,
            format!("band[{MAX_BANDS}]"),
            format!("{} bands is more than {MAX_BANDS}", spec.bands.len()),
            "merge neighbouring bands",
        ));
    }
    for (i, b) in spec.bands.iter().enumerate() {
        let table = format!("band[{i}]");
        if b.mode >= spec.modes.len() {
            return Err(err(
                SpecErrorCode::OutOfRange,
                format!("{table}.mode"),
                format!(
                    "mode {} does not exist: the spec has {} mode(s), numbered from 0",
                    b.mode,
                    spec.modes.len()
                ),
                "use the index of a [[mode]] table (0 is the first)",
            ));
        }
        let (key, [lo, hi], scale) = match b.at {
            FrequencyRange::Ratio(r) => (format!("{table}.ratio"), r, spec.modes[b.mode].frequency),
            FrequencyRange::Hertz(f) => (format!("{table}.frequency"), f, 1.0),
        };
        if !lo.is_finite() || !hi.is_finite() || lo <= 0.0 {
            return Err(err(
                SpecErrorCode::OutOfRange,
                key,
                format!(
                    "[{}, {}] is not a range of positive frequencies",
                    number(lo),
                    number(hi)
                ),
                "give [low, high] with 0 < low < high",
            ));
        }
        if hi * scale > MAX_BAND_RATIO * spec.reference().frequency {
            return Err(err(
                SpecErrorCode::OutOfRange,
                key,
                format!(
                    "the band reaches {}, more than {MAX_BAND_RATIO:e} times the reference mode",
                    match b.at {
                        FrequencyRange::Ratio(_) => format!("ratio {}", number(hi)),
                        FrequencyRange::Hertz(_) => format!("{} Hz", number(hi)),
                    }
                ),
                "a band describes the uncertainty around a mode: give a range near it, e.g. ratio = [0.8, 1.2]",
            ));
        }
        if lo >= hi {
            return Err(err(
                SpecErrorCode::EmptyRange,
                key,
                format!("[{}, {}] is empty or reversed", number(lo), number(hi)),
                "give [low, high] with low < high",
            ));
        }
        let (lo_hz, hi_hz) = (lo * scale, hi * scale);
        if !spec
            .modes
            .iter()
            .any(|m| m.frequency >= lo_hz && m.frequency <= hi_hz)
        {
            return Err(err(
                SpecErrorCode::Unused,
                key,
                format!("the band [{lo_hz:.6}, {hi_hz:.6}] Hz contains no mode"),
                "a band describes the uncertainty around a mode: widen it to include the mode, add the [[mode]], or check `mode`",
            ));
        }
        if let Some([dlo, dhi]) = b.damping {
            damping(&format!("{table}.damping"), dlo)?;
            damping(&format!("{table}.damping"), dhi)?;
            if dlo > dhi {
                return Err(err(
                    SpecErrorCode::EmptyRange,
                    format!("{table}.damping"),
                    format!("damping range [{dlo}, {dhi}] is reversed"),
                    "give [low, high] with low <= high",
                ));
            }
        }
        limit(&format!("{table}.limit"), b.limit)?;
    }
    Ok(())
}

fn validate_grid_and_objective(spec: &Spec) -> Result<(), SpecError> {
    let f0 = spec.reference().frequency;
    if spec.bands.is_empty() {
        // A [curve] alone takes only `prefer` (which certified branch).
        if let Some(obj) = &spec.objective {
            if obj.minimize == Minimize::Peak || obj.duration.is_some() {
                let key = match obj.duration {
                    Some(d) => length_key("objective", "duration", d),
                    None => "objective.minimize".into(),
                };
                return Err(err(
                    SpecErrorCode::NotApplicable,
                    key,
                    "`minimize` and `duration` apply to [[band]] specs; this spec has none".into(),
                    "remove them: an exact [curve] takes only `prefer = \"duration\"` or `prefer = \"insensitivity\"` in [objective]",
                ));
            }
        }
        if spec.grid.is_none() {
            return Ok(());
        }
        // A [curve] on a grid becomes the equivalent band design: one band
        // around the reference mode, which extra pinned zeros do not fit.
        if spec.curve.as_ref().is_some_and(|c| !c.zeros.is_empty()) {
            return Err(err(
                SpecErrorCode::NotApplicable,
                "curve.zero[0]",
                "[[curve.zero]] cannot be held on a [grid]: a [curve] on a grid becomes one band around the reference mode".into(),
                "remove [grid] for the exact design, or replace each extra zero by a narrow [[band]] at its frequency",
            ));
        }
    }
    if spec.curve.is_none() && spec.objective.is_some_and(|o| o.prefer != Prefer::Duration) {
        return Err(err(
            SpecErrorCode::NotApplicable,
            "objective.prefer",
            "`prefer` chooses among the branches of an exact [curve] system; this spec has none"
                .into(),
            "remove `prefer`: a band spec's objective is `minimize`",
        ));
    }
    let grid = spec.grid_or_default();
    let step_key = length_key("grid", "step", grid.step);
    let max_key = length_key("grid", "max_duration", grid.max_duration);
    positive(
        &step_key,
        length_value(grid.step),
        "the grid step is a time, e.g. step = 0.01 (periods)",
    )?;
    positive(
        &max_key,
        length_value(grid.max_duration),
        "the longest shaper to try, e.g. max_duration = 4.0 (periods)",
    )?;
    let (step, max) = (grid.step.periods(f0), grid.max_duration.periods(f0));
    if max > MAX_DURATION_PERIODS {
        return Err(err(
            SpecErrorCode::TooLarge,
            max_key,
            format!("a maximum duration of {} periods is longer than the {MAX_DURATION_PERIODS} supported", number(max)),
            "shapers longer than a few periods add long delays; use max_duration = 4.0 or so",
        ));
    }
    // The same count the compiler makes: whole steps up to max_duration.
    let points = (max / step + 1e-9).floor();
    if points < 2.0 {
        return Err(err(
            SpecErrorCode::EmptyRange,
            max_key.clone(),
            format!(
                "`{max_key}` ({} periods) holds {} of `{step_key}` ({} periods): a grid needs at least two steps after time 0",
                number(max),
                if points < 1.0 { "less than one step".to_string() } else { "one step".to_string() },
                number(step)
            ),
            "make max_duration several periods and step a small fraction of a period (e.g. step = 0.01, max_duration = 4.0)",
        ));
    }
    if let (Some(_), Length::Seconds(_), false) = (&spec.curve, grid.step, spec.bands.is_empty()) {
        return Err(err(
            SpecErrorCode::NotApplicable,
            step_key,
            "a [curve] with [[band]]s cannot hold its exact zeros with every impulse on a sample grid (`step_seconds`)".into(),
            "use `step` (periods, a design grid the exact polish may leave) with a [curve], or remove [curve] for a band design on the sample grid",
        ));
    }
    if points > MAX_GRID_POINTS {
        return Err(err(
            SpecErrorCode::TooLarge,
            step_key,
            format!(
                "a step of {} periods up to {} periods makes {points:.0} grid points, more than {MAX_GRID_POINTS}",
                number(step),
                number(max)
            ),
            "use a coarser step (0.01 periods is plenty for most shapers) or a shorter max_duration",
        ));
    }
    if let Some(obj) = &spec.objective {
        match (obj.minimize, obj.duration) {
            (Minimize::Peak, None) => {
                return Err(err(
                    SpecErrorCode::MissingKey,
                    "objective",
                    "minimize = \"peak\" needs a fixed `duration`".into(),
                    "add `duration = 1.5` (periods) or `duration_seconds = ...`",
                ))
            }
            (Minimize::Duration, Some(d)) => {
                return Err(err(
                    SpecErrorCode::NotApplicable,
                    length_key("objective", "duration", d),
                    "`duration` applies to minimize = \"peak\"; minimize = \"duration\" finds it"
                        .into(),
                    "remove `duration`, or set minimize = \"peak\"",
                ))
            }
            (Minimize::Peak, Some(d)) => {
                let key = length_key("objective", "duration", d);
                positive(
                    &key,
                    length_value(d),
                    "the fixed shaper duration, e.g. duration = 1.5 (periods)",
                )?;
                if d.periods(f0) > max {
                    return Err(err(
                        SpecErrorCode::OutOfRange,
                        key,
                        format!(
                            "duration {} periods is longer than max_duration {} periods",
                            number(d.periods(f0)),
                            number(max)
                        ),
                        "shorten `duration` or raise [grid] max_duration",
                    ));
                }
            }
            (Minimize::Duration, None) => {}
        }
    }
    Ok(())
}

fn validate_solver(spec: &Spec) -> Result<(), SpecError> {
    let tol = spec.solver.tolerance;
    if !(tol.is_finite() && (1e-15..=1e-3).contains(&tol)) {
        return Err(range_err(
            "solver.tolerance",
            tol,
            "[1e-15, 1e-3]",
            "the exact-path residual tolerance; the default 1e-12 suits nearly everything",
        ));
    }
    match spec.solver.method {
        Method::Conic if spec.bands.is_empty() => Err(err(
            SpecErrorCode::NotApplicable,
            "solver.method",
            "method = \"conic\" solves [[band]]s; this spec has none".into(),
            "use method = \"auto\", \"newton\" or \"lm\" for a [curve]",
        )),
        Method::Newton | Method::Lm if spec.curve.is_none() => Err(err(
            SpecErrorCode::NotApplicable,
            "solver.method",
            format!(
                "method = \"{}\" solves an exact [curve]; this spec has only bands",
                if spec.solver.method == Method::Newton {
                    "newton"
                } else {
                    "lm"
                }
            ),
            "use method = \"auto\" or \"conic\" for bands",
        )),
        _ => Ok(()),
    }
}

fn validate_modes_used(spec: &Spec) -> Result<(), SpecError> {
    if spec.modes.len() < 2 || spec.shaper.multimode == Multimode::Convolve {
        return Ok(());
    }
    let zeros = spec.curve.as_ref().map_or(0, |c| c.zeros.len());
    if spec.bands.is_empty() && zeros == 0 {
        return Err(err(
            SpecErrorCode::Unused,
            "mode[1]",
            format!(
                "{} modes are listed but only the first is shaped",
                spec.modes.len()
            ),
            "add a [[curve.zero]] or a [[band]] for each other mode, or set [shaper] multimode = \"convolve\"",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::number;

    #[test]
    fn numbers_read_as_typed() {
        // 0.018 s and 0.07 s at 50 Hz, computed in binary floating point.
        assert_eq!(0.018 * 50.0, 0.8999999999999999);
        assert_eq!(number(0.018 * 50.0), "0.9");
        assert_eq!(number(0.07 * 50.0), "3.5");
        assert_eq!(number(1e-300), "1e-300");
        assert_eq!(number(1e12), "1e12");
        // Digits a user typed are kept.
        assert_eq!(number(1.00000000000001), "1.00000000000001");
        assert_eq!(number(0.0), "0");
    }
}
