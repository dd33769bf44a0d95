//! Klipper: the fixed shaper families of mainline Klipper, as that firmware
//! defines them (from their published definitions; no code copied), the
//! limits of the fork with custom shapers, reading a mainline configuration
//! back, and how close a mainline family comes to a design.
//!
//! With `f` the shaper frequency, `z` the design damping, `df = sqrt(1 - z^2)`,
//! `t_d = 1 / (f df)` and `K = exp(-z pi / df)`:
//!
//! - `zv`: `A = [1, K]`, `T = [0, t_d / 2]` ([`families::zv`]);
//! - `zvd`: `A = [1, 2K, K^2]`, `T = [0, t_d / 2, t_d]` ([`families::zvd`]);
//! - `mzv`: three impulses at `0.375 i t_d`, the undamped MZV amplitudes scaled
//!   by `K'^i`, `K' = exp(-0.75 z pi / df)` ([`families::mzv`]);
//! - `ei`: the firmware's own fit at `v = 0.05`;
//! - `2hump_ei`, `3hump_ei`: the paper's Table 1 polynomials in `z`, times in
//!   units of `1 / f` ([`families::PaperFit::table1`], whose times are in undamped
//!   periods, i.e. the same units).
//!
//! The firmware uses its amplitudes unnormalised; every measure divides by
//! the amplitude sum, so the shapers here are normalised to unit sum (what the
//! firmware runs) without changing any score.

use std::f64::consts::PI;
use std::fmt;

use crate::builtin::Family;
use crate::certify::Certificate;
use crate::error::Error;
use crate::families::{self, FamilyError};
use crate::firmware::limits::{
    EI_DEFAULT_V_TOL, MAINLINE_MAX_IMPULSES, MAX_DAMPING_2HUMP_EI, MAX_DAMPING_3HUMP_EI,
    MAX_DAMPING_EI, MAX_DAMPING_ZV, MZV_MIN_IMPULSES, MZV_NEGATIVE_AMPLITUDE, MZV_T_MARGIN,
};
use crate::outcome::Design;
use crate::sensitivity;
use crate::shaper::{self, ImportError, ImportedShaper, Shaper};
use crate::solve::RunOptions;
use crate::spec::Spec;

/// The damping ratio every family is designed at, and `damping_ratio_x`'s
/// default.
pub(crate) const DESIGN_DAMPING: f64 = 0.1;
/// The vibration tolerance of the firmware's EI fit without arguments.
pub(crate) const EI_TOLERANCE: f64 = EI_DEFAULT_V_TOL;

/// A fixed shaper family of mainline Klipper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FixedFamily {
    /// Zero vibration, 2 impulses.
    Zv,
    /// Modified ZV, 3 impulses over 0.75 damped periods.
    Mzv,
    /// ZV and derivative, 3 impulses (scanned only on request).
    Zvd,
    /// Extra-insensitive (one hump), the firmware's own fit.
    Ei,
    /// Two-hump EI, Table 1 fit.
    TwoHumpEi,
    /// Three-hump EI, Table 1 fit.
    ThreeHumpEi,
}

impl FixedFamily {
    /// Every family in the firmware's order (which the selection rule uses).
    pub const ALL: [FixedFamily; 6] = [
        FixedFamily::Zv,
        FixedFamily::Mzv,
        FixedFamily::Zvd,
        FixedFamily::Ei,
        FixedFamily::TwoHumpEi,
        FixedFamily::ThreeHumpEi,
    ];

    /// The families the reference calibration scans by default.
    pub const DEFAULT_SCAN: [FixedFamily; 5] = [
        FixedFamily::Zv,
        FixedFamily::Mzv,
        FixedFamily::Ei,
        FixedFamily::TwoHumpEi,
        FixedFamily::ThreeHumpEi,
    ];

    /// The firmware's name (`shaper_type_x` value).
    pub fn name(self) -> &'static str {
        match self {
            FixedFamily::Zv => "zv",
            FixedFamily::Mzv => "mzv",
            FixedFamily::Zvd => "zvd",
            FixedFamily::Ei => "ei",
            FixedFamily::TwoHumpEi => "2hump_ei",
            FixedFamily::ThreeHumpEi => "3hump_ei",
        }
    }

    /// The family of a firmware name (case-insensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        let lower = name.trim().to_ascii_lowercase();
        Self::ALL.into_iter().find(|f| f.name() == lower)
    }

    /// The inshape family this one approximates (the EI family at V = 5 %).
    pub fn exact_family(self) -> Family {
        match self {
            FixedFamily::Zv => Family::Zv,
            FixedFamily::Mzv => Family::Mzv,
            FixedFamily::Zvd => Family::Zvd,
            FixedFamily::Ei => Family::Ei(1),
            FixedFamily::TwoHumpEi => Family::Ei(2),
            FixedFamily::ThreeHumpEi => Family::Ei(3),
        }
    }

    /// The largest `damping_ratio_x` mainline accepts for this family.
    pub fn max_damping(self) -> f64 {
        match self {
            FixedFamily::Zv | FixedFamily::Mzv | FixedFamily::Zvd => MAX_DAMPING_ZV,
            FixedFamily::Ei => MAX_DAMPING_EI,
            FixedFamily::TwoHumpEi => MAX_DAMPING_2HUMP_EI,
            FixedFamily::ThreeHumpEi => MAX_DAMPING_3HUMP_EI,
        }
    }

    /// Lowest test frequency of the calibration scan, Hz.
    pub fn min_frequency(self) -> f64 {
        match self {
            FixedFamily::Zv => 21.0,
            FixedFamily::Mzv => 23.0,
            FixedFamily::Zvd | FixedFamily::Ei => 29.0,
            FixedFamily::TwoHumpEi => 39.0,
            FixedFamily::ThreeHumpEi => 48.0,
        }
    }

    /// The shaper at `frequency_hz` and design damping `zeta`: times in
    /// seconds, amplitudes normalised to unit sum.
    pub fn shaper(self, frequency_hz: f64, zeta: f64) -> Result<Shaper, Error> {
        let periods = match self {
            FixedFamily::Zv => families::zv(zeta)?,
            FixedFamily::Zvd => families::zvd(zeta)?,
            FixedFamily::Mzv => families::mzv(zeta)?,
            FixedFamily::Ei => ei(zeta)?,
            FixedFamily::TwoHumpEi => families::PaperFit::table1(2, zeta)?.shaper,
            FixedFamily::ThreeHumpEi => families::PaperFit::table1(3, zeta)?.shaper,
        };
        Ok(periods.in_seconds(frequency_hz)?)
    }
}

impl serde::Serialize for FixedFamily {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl fmt::Display for FixedFamily {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The firmware's EI fit at `v = 0.05` (times in undamped periods, unit sum):
///
/// ```text
/// a1 = (0.24968 + 0.24961 v) + ((0.80008 + 1.23328 v) + (0.49599 + 3.17316 v) z) z
/// a3 = (0.25149 + 0.21474 v) + ((-0.83249 + 1.41498 v) + (0.85181 - 4.90094 v) z) z
/// a2 = 1 - a1 - a3
/// t2 = 0.4999 + (((0.46159 + 8.57843 v) v) + (((4.26169 - 108.644 v) v)
///      + ((1.75601 + 336.989 v) v) z) z) z
/// T = [0, t2 t_d, t_d]
/// ```
///
/// At `z = 0` it is the paper's eq. 3 EI to 5e-4.
pub(crate) fn ei(zeta: f64) -> Result<Shaper, Error> {
    ei_tolerance(EI_TOLERANCE, zeta)
}

/// Mainline's `ei(v_tol)`: the fit of [`ei`] at `v = v_tol` (times in
/// undamped periods, unit sum). Mainline does not bound `v_tol`; a fit
/// whose amplitudes or middle time leave `(0, 1)` is refused here.
pub(crate) fn ei_tolerance(v_tol: f64, zeta: f64) -> Result<Shaper, Error> {
    if !(0.0..1.0).contains(&zeta) {
        return Err(FamilyError::Damping(zeta).into());
    }
    let v = v_tol;
    let z = zeta;
    let a1 = (0.24968 + 0.24961 * v) + ((0.80008 + 1.23328 * v) + (0.49599 + 3.17316 * v) * z) * z;
    let a3 = (0.25149 + 0.21474 * v) + ((-0.83249 + 1.41498 * v) + (0.85181 - 4.90094 * v) * z) * z;
    let a2 = 1.0 - a1 - a3;
    let t2 = 0.4999
        + (((0.46159 + 8.57843 * v) * v)
            + (((4.26169 - 108.644 * v) * v) + ((1.75601 + 336.989 * v) * v) * z) * z)
            * z;
    let td = 1.0 / (1.0 - z * z).sqrt();
    let inside = |x: f64| x > 0.0 && x < 1.0;
    if !(v.is_finite() && inside(a1) && inside(a2) && inside(a3) && inside(t2)) {
        return Err(FamilyError::Parameter(format!(
            "ei(v_tol={v}) at damping {z} has amplitudes {a1:.4}, {a2:.4}, {a3:.4} and middle time {t2:.4}"
        ))
        .into());
    }
    Ok(Shaper::from_parts(&[0.0, t2 * td, td], &[a1, a2, a3])?.normalized()?)
}

/// Mainline's `mzv(n, t)`: `n` impulses over `t` damped periods (times in
/// undamped periods, unit sum), refused as the firmware refuses it.
///
/// Undamped times `T_j = j t / (n - 1)`; with `tau = t (n - 2) / (n - 2t - 1)`
/// the amplitudes are the least-squares solution of `sum A = 1` and, for
/// `k = 0..n-2`, `sum_j A_j cos(2 pi (1 + k / tau) T_j) = 0` and the same with
/// `sin` (zeros at the ratios `1 + k / tau`); then `A_j *= K^j` with
/// `K = exp(-2 t z pi / ((n - 1) sqrt(1 - z^2)))` and the times stretch to the
/// damped period. `mzv(3, 0.75)` is the classic [`FixedFamily::Mzv`].
pub(crate) fn mzv_shaper(n: usize, t: f64, zeta: f64) -> Result<Shaper, Error> {
    if !(0.0..1.0).contains(&zeta) {
        return Err(FamilyError::Damping(zeta).into());
    }
    let refuse = |why: String| -> Error { FamilyError::Parameter(why).into() };
    if !(MZV_MIN_IMPULSES..=MAINLINE_MAX_IMPULSES).contains(&n) {
        return Err(refuse(format!(
            "mzv needs {MZV_MIN_IMPULSES} to {MAINLINE_MAX_IMPULSES} impulses, not n={n}"
        )));
    }
    let nf = n as f64;
    if !(t > 0.0 && t.is_finite()) || nf <= 2.0 * t + 1.0 + MZV_T_MARGIN {
        return Err(refuse(format!(
            "mzv(n={n}) needs 0 < t < {}, not t={t}",
            0.5 * (nf - 1.0)
        )));
    }
    let tau = t * (nf - 2.0) / (nf - 2.0 * t - 1.0);
    let times: Vec<f64> = (0..n).map(|j| j as f64 * t / (nf - 1.0)).collect();
    let rows = 2 * n - 1;
    let mut m = nalgebra::DMatrix::<f64>::zeros(rows, n);
    let mut rhs = nalgebra::DVector::<f64>::zeros(rows);
    rhs[0] = 1.0;
    for j in 0..n {
        m[(0, j)] = 1.0;
        for k in 0..n - 1 {
            let w = 2.0 * PI * (1.0 + k as f64 / tau) * times[j];
            m[(1 + 2 * k, j)] = w.cos();
            m[(2 + 2 * k, j)] = w.sin();
        }
    }
    let a = m
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .map_err(|e| refuse(format!("mzv(n={n}, t={t}) is ill-formed: {e}")))?;
    if let Some(bad) = a.iter().find(|&&x| x < -MZV_NEGATIVE_AMPLITUDE) {
        return Err(refuse(format!(
            "mzv(n={n}, t={t}) has a negative amplitude {bad:.2e}"
        )));
    }
    let df = (1.0 - zeta * zeta).sqrt();
    let k = (-2.0 * t * zeta * PI / ((nf - 1.0) * df)).exp();
    let amplitudes: Vec<f64> = a
        .iter()
        .enumerate()
        .map(|(j, &x)| x * k.powi(j as i32))
        .collect();
    let times: Vec<f64> = times.iter().map(|x| x / df).collect();
    Ok(Shaper::from_parts(&times, &amplitudes)?.normalized()?)
}

/// A shaper type mainline Klipper parses in `shaper_type_x`: a family by
/// name, or one of the parameterised families with its arguments.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum MainlineType {
    /// A family without arguments (`zv`, `mzv`, `zvd`, `ei`, `2hump_ei`,
    /// `3hump_ei`).
    Named {
        /// The family.
        family: FixedFamily,
    },
    /// `mzv(n=N, t=T)`: `n` impulses over `t` damped periods.
    Mzv {
        /// Impulse count, 3 to 10.
        n: usize,
        /// Duration, damped periods, below `(n - 1) / 2`.
        t: f64,
    },
    /// `ei(v_tol=V)`: the EI fit at vibration tolerance `v_tol`.
    Ei {
        /// The vibration tolerance.
        v_tol: f64,
    },
}

/// Decimals of the arguments and damping ratio as written; the shaper is
/// built from the written values.
pub(crate) const ARGUMENT_DECIMALS: usize = 3;

/// `x` as mainline's argument parser reads it (digits and one dot, no
/// sign, no exponent): `decimals` places with trailing zeros cut, at least
/// one kept (`2.2`, `0.15`, `3.0`). `x` must be finite and non-negative.
pub(crate) fn plain_decimal(x: f64, decimals: usize) -> String {
    let s = format!("{:.*}", decimals, x.max(0.0));
    let trimmed = s.trim_end_matches('0');
    if trimmed.ends_with('.') {
        format!("{trimmed}0")
    } else {
        trimmed.to_string()
    }
}

/// `x` rounded to [`ARGUMENT_DECIMALS`] places, as it is written.
pub(crate) fn written(x: f64) -> f64 {
    written_to(x, ARGUMENT_DECIMALS)
}

/// `x` as [`plain_decimal`] writes it with `decimals` places, read back.
pub(crate) fn written_to(x: f64, decimals: usize) -> f64 {
    plain_decimal(x, decimals).parse().unwrap_or(x)
}

/// The smallest number written with `decimals` places that is at least
/// `x`, read back.
pub(crate) fn written_up(x: f64, decimals: usize) -> f64 {
    let scale = 10f64.powi(decimals as i32);
    written_to((x * scale).ceil() / scale, decimals)
}

impl MainlineType {
    /// The family.
    pub fn family(self) -> FixedFamily {
        match self {
            MainlineType::Named { family } => family,
            MainlineType::Mzv { .. } => FixedFamily::Mzv,
            MainlineType::Ei { .. } => FixedFamily::Ei,
        }
    }

    /// Whether the type carries arguments (only mainline since March 2026
    /// parses those).
    pub fn has_arguments(self) -> bool {
        !matches!(self, MainlineType::Named { .. })
    }

    /// The shaper mainline runs for this type at `frequency_hz` and damping
    /// ratio `zeta`: seconds, unit sum.
    pub fn shaper(self, frequency_hz: f64, zeta: f64) -> Result<Shaper, Error> {
        match self {
            MainlineType::Named { family } => family.shaper(frequency_hz, zeta),
            MainlineType::Mzv { n, t } => Ok(mzv_shaper(n, t, zeta)?.in_seconds(frequency_hz)?),
            MainlineType::Ei { v_tol } => Ok(ei_tolerance(v_tol, zeta)?.in_seconds(frequency_hz)?),
        }
    }

    /// Impulse count.
    pub fn impulses(self) -> usize {
        match self {
            MainlineType::Named { family } => match family {
                FixedFamily::Zv => 2,
                FixedFamily::Mzv | FixedFamily::Zvd | FixedFamily::Ei => 3,
                FixedFamily::TwoHumpEi => 4,
                FixedFamily::ThreeHumpEi => 5,
            },
            MainlineType::Mzv { n, .. } => n,
            MainlineType::Ei { .. } => 3,
        }
    }

    /// Why mainline refuses this type at damping ratio `zeta`, if it does.
    pub fn problem(self, zeta: f64) -> Option<String> {
        let max = self.family().max_damping();
        if !(0.0..=max).contains(&zeta) {
            return Some(format!(
                "damping_ratio {zeta} is outside 0 to {max} for {}",
                self.family()
            ));
        }
        self.shaper(100.0, zeta.min(0.99))
            .err()
            .map(|e| e.to_string())
    }

    /// The `shaper_type_x` value: `2hump_ei`, `mzv(n=8, t=2.2)`,
    /// `ei(v_tol=0.08)`.
    pub fn config_value(self) -> String {
        self.written(", ")
    }

    /// The `SHAPER_TYPE_X` value of `SET_INPUT_SHAPER`, without spaces
    /// (`mzv(n=8,t=2.2)`); one with arguments must be quoted on the command
    /// line, as the G-code parser splits parameters shell-style.
    pub fn gcode_value(self) -> String {
        self.written(",")
    }

    fn written(self, separator: &str) -> String {
        match self {
            MainlineType::Named { family } => family.name().to_string(),
            MainlineType::Mzv { n, t } => format!(
                "mzv(n={n}{separator}t={})",
                plain_decimal(t, ARGUMENT_DECIMALS)
            ),
            MainlineType::Ei { v_tol } => {
                format!("ei(v_tol={})", plain_decimal(v_tol, ARGUMENT_DECIMALS))
            }
        }
    }
}

impl fmt::Display for MainlineType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.config_value())
    }
}

/// Reads mainline Klipper's fixed-family configuration of one axis, as
/// `[input_shaper]` lines (`shaper_type_x: ei`, or `shaper_type` for both
/// axes; `shaper_freq_x: 48.6`; `damping_ratio_x: 0.1`, default 0.1) or a
/// `SET_INPUT_SHAPER` command with the same keys: the impulses that family
/// runs (seconds, unit sum). `shaper_type` defaults to `mzv`, as in Klipper.
pub(crate) fn read_mainline(text: &str) -> Result<ImportedShaper, ImportError> {
    let keys = shaper::klipper_keys(text);
    let axes: Vec<&str> = keys
        .iter()
        .filter_map(|k| k.key.strip_prefix("shaper_freq_"))
        .fold(Vec::new(), |mut axes, a| {
            if !axes.contains(&a) {
                axes.push(a);
            }
            axes
        });
    let axis = match axes.as_slice() {
        [one] => *one,
        [] => {
            let line = keys.first().map_or(1, |k| k.line);
            return Err(ImportError::Syntax {
                line,
                column: 1,
                message: "mainline Klipper needs `shaper_freq_<axis>` (the shaper frequency, Hz)"
                    .into(),
            });
        }
        several => {
            return Err(ImportError::Ambiguous(format!(
                "the file configures several axes ({}); keep the lines of one axis",
                several.join(", ")
            )))
        }
    };
    // The last occurrence of a key wins, as in a configuration file.
    let last = |key: &str| keys.iter().rev().find(|k| k.key == key);
    let freq_key = last(&format!("shaper_freq_{axis}"))
        .ok_or_else(|| ImportError::Ambiguous(format!("no `shaper_freq_{axis}`")))?;
    let frequency = freq_key.number()?;
    if frequency <= 0.0 {
        return Err(ImportError::Syntax {
            line: freq_key.line,
            column: freq_key.value_column(),
            message: format!(
                "`shaper_freq_{axis}: {frequency}` turns the shaper off; give the shaper frequency in Hz"
            ),
        });
    }
    let damping = match last(&format!("damping_ratio_{axis}")) {
        Some(k) => {
            let z = k.number()?;
            if !(0.0..1.0).contains(&z) {
                return Err(ImportError::Syntax {
                    line: k.line,
                    column: k.value_column(),
                    message: format!("`damping_ratio_{axis}: {z}` is outside [0, 1)"),
                });
            }
            z
        }
        None => DESIGN_DAMPING,
    };
    let type_key = last(&format!("shaper_type_{axis}")).or_else(|| last("shaper_type"));
    let family = match type_key {
        None => FixedFamily::Mzv,
        Some(k) => FixedFamily::from_name(&k.value).ok_or_else(|| ImportError::Syntax {
            line: k.line,
            column: k.value_column(),
            message: format!(
                "`{}` is not a mainline Klipper shaper; it has {}{}",
                k.value.trim(),
                FixedFamily::ALL.map(FixedFamily::name).join(", "),
                if k.value.trim().eq_ignore_ascii_case("custom") {
                    " (`custom` needs `shaper_a_<axis>` and `shaper_t_<axis>`, the fork's lines)"
                } else {
                    ""
                }
            ),
        })?,
    };
    let shaper = family
        .shaper(frequency, damping)
        .map_err(|e| ImportError::Syntax {
            line: freq_key.line,
            column: freq_key.value_column(),
            message: e.to_string(),
        })?;
    Ok(ImportedShaper {
        given_sum: shaper.amplitude_sum(),
        shaper,
        read_as: format!(
            "mainline Klipper {family}{} at {frequency} Hz, damping {} (axis {axis})",
            if type_key.is_none() {
                " (the default shaper_type)"
            } else {
                ""
            },
            damping
        ),
    })
}

/// How far a family's curve may stray from the design's and still be called
/// close: at most a fifth of the spec's limit (1 % in V for a 5 % design).
pub(crate) const CLOSE_FRACTION: f64 = 0.2;

/// Points of the dense comparison of two curves over the region.
const COMPARISON_SAMPLES: usize = 4001;

/// One mainline family held to a design's spec.
#[derive(Debug, Clone, PartialEq)]
pub struct MainlineCandidate {
    /// The family.
    pub family: FixedFamily,
    /// Its shaper at the design's frequency and damping, seconds.
    pub shaper: Shaper,
    /// Its certificate against the design's spec.
    pub certificate: Certificate,
    /// How far its curve is from the design's: the largest `|V - V_design|`
    /// over the region (at the design's damping) and the largest difference
    /// of a pinned residual.
    pub distance: f64,
    /// V at the model frequency and damping.
    pub at_model: f64,
    /// Its worst V over the design's curve regions (between the design's
    /// outermost zeros, at each region's mode and damping) and over the
    /// spec's bands (`None` when the spec has no limit: zeros only).
    pub worst: Option<f64>,
}

/// Every mainline family against one design, and the closest.
#[derive(Debug, Clone, PartialEq)]
pub struct MainlineComparison {
    /// `shaper_freq`: the design's reference frequency, Hz.
    pub frequency_hz: f64,
    /// `damping_ratio`: the design's reference damping.
    pub damping: f64,
    /// The spec's limit (5 % for zeros alone), the scale of "close".
    pub limit: f64,
    /// The ratios over which the curves are compared: the design's
    /// I(limit) range (or, where that is empty, its curve region or bands).
    pub region: [f64; 2],
    /// The design's own V at the model frequency.
    pub design_at_model: f64,
    /// Every family that can be built at this damping, in
    /// [`FixedFamily::ALL`] order.
    pub candidates: Vec<MainlineCandidate>,
    /// Index of the closest family (least distance) in `candidates`.
    pub closest: usize,
    /// The families left out, with why (a published fit that does not
    /// reach the damping, e.g. 2hump_ei and 3hump_ei above 0.2).
    pub left_out: Vec<(FixedFamily, String)>,
}

impl MainlineComparison {
    /// Holds every mainline family, at the design's frequency and damping, to
    /// the design's `spec` (the spec's own design is solved once, under
    /// `options`), and compares each curve with the design's: the closest
    /// family is the one whose curve is nearest (least
    /// [`MainlineCandidate::distance`]).
    pub fn of(
        spec: &Spec,
        design: &Design,
        options: &RunOptions,
    ) -> Result<MainlineComparison, Error> {
        let (f, zeta) = (design.frequency, design.damping);
        // A family whose published fit does not reach this damping is left out
        // (and said so), not a reason to compare none.
        let mut families = Vec::new();
        let mut shapers = Vec::new();
        let mut left_out = Vec::new();
        for family in FixedFamily::ALL {
            match family.shaper(f, zeta) {
                Ok(s) => {
                    families.push(family);
                    shapers.push(s);
                }
                Err(Error::Family(e @ FamilyError::FitRange { .. })) => {
                    left_out.push((family, e.to_string()));
                }
                Err(e) => return Err(e),
            }
        }
        let certificates = crate::pipeline::certify_shapers(spec, &shapers, options)?;
        let region = comparison_region(&design.certificate);
        // V over the region at the design's damping (times in seconds, w in rad/s).
        let curve = |s: &Shaper| {
            sensitivity::Curve::new(s, 2.0 * PI * f, zeta).sample(
                region[0],
                region[1],
                COMPARISON_SAMPLES,
            )
        };
        let reference = curve(&design.shaper);
        let at_model = |s: &Shaper| sensitivity::vibration(s, 2.0 * PI * f, zeta);
        let candidates: Vec<MainlineCandidate> = families
            .into_iter()
            .zip(shapers)
            .zip(certificates)
            .map(|((family, shaper), certificate)| {
                let curve_gap = curve(&shaper)
                    .iter()
                    .zip(&reference)
                    .map(|((_, v), (_, w))| (v - w).abs())
                    .fold(0.0, f64::max);
                let pinned_gap = certificate
                    .pinned
                    .iter()
                    .zip(&design.certificate.pinned)
                    .map(|(p, q)| (p.value - q.value).abs())
                    .fold(0.0, f64::max);
                let in_regions = design.certificate.curve.iter().map(|r| {
                    sensitivity::Curve::new(&shaper, 2.0 * PI * f * r.mode_ratio, r.damping)
                        .max_on(r.region[0], r.region[1])
                        .1
                });
                let worst = in_regions
                    .chain(certificate.bands.iter().map(|b| b.worst_value))
                    .reduce(f64::max);
                MainlineCandidate {
                    family,
                    worst,
                    at_model: at_model(&shaper),
                    distance: curve_gap.max(pinned_gap),
                    shaper,
                    certificate,
                }
            })
            .collect();
        let closest = (0..candidates.len())
            .min_by(|&a, &b| candidates[a].distance.total_cmp(&candidates[b].distance))
            .unwrap_or(0);
        Ok(MainlineComparison {
            frequency_hz: f,
            damping: zeta,
            limit: design.certificate.insensitivity.limit,
            region,
            design_at_model: at_model(&design.shaper),
            candidates,
            closest,
            left_out,
        })
    }

    /// The closest family.
    pub fn closest(&self) -> &MainlineCandidate {
        &self.candidates[self.closest]
    }

    /// Whether the closest family is close: its distance at most
    /// 20 % (`CLOSE_FRACTION`) of the limit.
    pub fn is_close(&self) -> bool {
        self.closest().distance <= CLOSE_FRACTION * self.limit
    }
}

/// The worst V over the spec's curve region and bands of a certificate
/// (`None` when the spec has no limit: zeros only).
pub(crate) fn worst_in_region(c: &Certificate) -> Option<f64> {
    c.curve
        .iter()
        .map(|r| r.worst_value)
        .chain(c.bands.iter().map(|b| b.worst_value))
        .reduce(f64::max)
}

/// Where a design's curve is compared: its I(limit) range, else the hull of
/// its curve regions and bands, else 10 % around the model.
fn comparison_region(c: &Certificate) -> [f64; 2] {
    let i = &c.insensitivity;
    if i.width > 0.0 {
        return [i.low, i.high];
    }
    c.curve
        .iter()
        .map(|r| r.region)
        .chain(c.bands.iter().map(|b| b.ratio))
        .reduce(|a, b| [a[0].min(b[0]), a[1].max(b[1])])
        .unwrap_or([0.9, 1.1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mzv_of_three_impulses_over_three_quarters_is_the_classic_mzv() {
        for zeta in [0.0, 0.1, 0.3] {
            let classic = FixedFamily::Mzv.shaper(50.0, zeta).unwrap();
            let general = MainlineType::Mzv { n: 3, t: 0.75 }
                .shaper(50.0, zeta)
                .unwrap();
            for (a, b) in classic.impulses().iter().zip(general.impulses()) {
                assert!((a.time - b.time).abs() < 1e-15, "{a:?} {b:?}");
                assert!((a.amplitude - b.amplitude).abs() < 1e-12, "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn mzv_puts_its_zeros_where_tau_says_and_is_refused_as_mainline_refuses_it() {
        // Undamped, V = |sum A_j exp(2 pi i r T_j)| vanishes at r = 1 + k / tau.
        let (n, t) = (8, 2.2);
        let s = mzv_shaper(n, t, 0.0).unwrap();
        assert_eq!(s.len(), n);
        assert!((s.duration() - t).abs() < 1e-12);
        let tau = t * (n as f64 - 2.0) / (n as f64 - 2.0 * t - 1.0);
        for k in 0..n - 1 {
            let r = 1.0 + k as f64 / tau;
            let v = crate::sensitivity::vibration(&s, 2.0 * PI * r, 0.0);
            assert!(v < 1e-9, "ratio {r}: {v}");
        }
        // n <= 2 t + 1 is refused, as are n = 2 and n = 11.
        assert!(mzv_shaper(5, 2.0, 0.1).is_err());
        assert!(mzv_shaper(5, 1.99, 0.1).is_ok());
        assert!(mzv_shaper(2, 0.4, 0.1).is_err());
        assert!(mzv_shaper(11, 1.0, 0.1).is_err());
    }

    #[test]
    fn ei_with_the_default_tolerance_is_mainlines_ei() {
        let a = ei(0.1).unwrap();
        let b = ei_tolerance(0.05, 0.1).unwrap();
        assert_eq!(a, b);
        assert!(ei_tolerance(0.08, 0.1).unwrap() != a);
        assert!(ei_tolerance(2.0, 0.1).is_err());
    }

    #[test]
    fn written_numbers_are_the_decimals_the_text_holds() {
        assert_eq!(written_to(37.004_999, 2), 37.0);
        assert_eq!(written_to(0.1 + 0.2, 2), 0.3);
        assert_eq!(written_up(37.000_001, 2), 37.01);
        assert_eq!(written_up(37.01, 2), 37.01);
        // Rounded up: the least k / 100 at or above x, for k counted here.
        for k in 1..20_000u32 {
            let below = f64::from(k) / 100.0 - 1e-7;
            let up = written_up(below, 2);
            assert_eq!(up, f64::from(k) / 100.0, "{below}");
            assert_eq!(plain_decimal(up, 2).parse::<f64>(), Ok(up));
        }
    }

    #[test]
    fn written_types_are_what_mainlines_argument_parser_reads() {
        assert_eq!(plain_decimal(2.2, 3), "2.2");
        assert_eq!(plain_decimal(0.15, 3), "0.15");
        assert_eq!(plain_decimal(3.0, 3), "3.0");
        assert_eq!(plain_decimal(1e-9, 3), "0.0");
        assert_eq!(plain_decimal(2.0004, 3), "2.0");
        let t = MainlineType::Mzv { n: 8, t: 2.2 };
        assert_eq!(t.config_value(), "mzv(n=8, t=2.2)");
        assert_eq!(t.gcode_value(), "mzv(n=8,t=2.2)");
        assert_eq!(
            MainlineType::Ei { v_tol: 0.08 }.config_value(),
            "ei(v_tol=0.08)"
        );
        let named = MainlineType::Named {
            family: FixedFamily::TwoHumpEi,
        };
        assert_eq!(named.config_value(), "2hump_ei");
        assert!(!named.has_arguments() && t.has_arguments());
        // Each family's damping limit.
        assert!(named.problem(0.3).is_none() && named.problem(0.31).is_some());
        assert!(t.problem(0.5).is_none());
        assert!(MainlineType::Mzv { n: 8, t: 3.5 }.problem(0.1).is_some());
    }
}
