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
//!   units of `1 / f` ([`families::paper_fit`], whose times are in undamped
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
use crate::outcome::Design;
use crate::sensitivity;
use crate::shaper::{self, ImportError, ImportedShaper, Shaper};
use crate::solve::RunOptions;
use crate::spec::Spec;

/// The damping ratio every family is designed at, and `damping_ratio_x`'s
/// default.
pub(crate) const DESIGN_DAMPING: f64 = 0.1;
/// Most impulses the fork with custom shapers runs: its kinematic shaper
/// keeps them in a fixed array of five (`struct shaper_pulses` in
/// `klippy/chelper/kin_shaper.c` of dmbutyugin/klipper).
pub(crate) const FORK_MAX_IMPULSES: usize = 5;
/// Smallest |amplitude| the fork with custom shapers accepts.
pub(crate) const FORK_MIN_AMPLITUDE: f64 = 0.001;
/// Shortest custom shaper the fork accepts, seconds.
pub(crate) const FORK_MIN_DURATION: f64 = 0.001;
/// Longest custom shaper the fork accepts, seconds.
pub(crate) const FORK_MAX_DURATION: f64 = 0.2;
/// The vibration tolerance of the firmware's EI fit.
pub(crate) const EI_TOLERANCE: f64 = 0.05;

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
            FixedFamily::TwoHumpEi => families::paper_fit(2, zeta)?.shaper,
            FixedFamily::ThreeHumpEi => families::paper_fit(3, zeta)?.shaper,
        };
        Ok(periods.in_seconds(frequency_hz)?)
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
    if !(0.0..1.0).contains(&zeta) {
        return Err(FamilyError::Damping(zeta).into());
    }
    let v = EI_TOLERANCE;
    let z = zeta;
    let a1 = (0.24968 + 0.24961 * v) + ((0.80008 + 1.23328 * v) + (0.49599 + 3.17316 * v) * z) * z;
    let a3 = (0.25149 + 0.21474 * v) + ((-0.83249 + 1.41498 * v) + (0.85181 - 4.90094 * v) * z) * z;
    let a2 = 1.0 - a1 - a3;
    let t2 = 0.4999
        + (((0.46159 + 8.57843 * v) * v)
            + (((4.26169 - 108.644 * v) * v) + ((1.75601 + 336.989 * v) * v) * z) * z)
            * z;
    let td = 1.0 / (1.0 - z * z).sqrt();
    Ok(Shaper::from_parts(&[0.0, t2 * td, td], &[a1, a2, a3])?.normalized()?)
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
    /// Every family, in [`FixedFamily::ALL`] order.
    pub candidates: Vec<MainlineCandidate>,
    /// Index of the closest family (least distance) in `candidates`.
    pub closest: usize,
}

impl MainlineComparison {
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

/// Holds every mainline family, at the design's frequency and damping, to
/// the design's `spec` (the spec's own design is solved once, under
/// `options`), and compares each curve with the design's: the closest
/// family is the one whose curve is nearest (least
/// [`MainlineCandidate::distance`]).
pub fn compare_mainline(
    spec: &Spec,
    design: &Design,
    options: &RunOptions,
) -> Result<MainlineComparison, Error> {
    let (f, zeta) = (design.frequency, design.damping);
    let shapers = FixedFamily::ALL
        .iter()
        .map(|family| family.shaper(f, zeta))
        .collect::<Result<Vec<Shaper>, Error>>()?;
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
    let candidates: Vec<MainlineCandidate> = FixedFamily::ALL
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
    })
}
