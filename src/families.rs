//! Closed-form shapers: the ZV/ZVD^n family, MZV, the undamped EI family of
//! the paper, the Dolph-Chebyshev n-hump EI, and the paper's Table 1 fits.
//!
//! Every shaper here has its times in periods of the *undamped* model
//! frequency (T = 2 pi / w = 1), amplitudes summing to 1. Convert with
//! [`Shaper::in_seconds`]. The EI closed forms are undamped only: damped EI
//! shapers are solutions of the exact constraint system (see [`crate::solve`]).

use std::f64::consts::PI;

use crate::readable::number;
use crate::shaper::Shaper;
use crate::shaper::ShaperError;
use num_complex::Complex64;

/// Why a closed form cannot be built for the given parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FamilyError {
    /// Damping outside `[0, 1)`.
    #[error("damping ratio {} is outside [0, 1)", number(*.0))]
    Damping(f64),
    /// Vibration limit outside `(0, 1)`.
    #[error("vibration limit {} is outside (0, 1)", number(*.0))]
    Limit(f64),
    /// A vibration limit too small for the family to keep its humps apart.
    #[error("vibration limit {} is below 1e-6: the family's humps merge into one and the solvers resolve no finer", number(*.0))]
    LimitTooSmall(f64),
    /// A hump count below 1.
    #[error("an EI shaper needs at least one hump")]
    NoHumps,
    /// A fit used outside the damping range it was fitted on.
    #[error("the paper's {humps}-hump fit covers damping 0 to {}, not {}", number(*.max), number(*.zeta))]
    FitRange {
        /// 2 or 3.
        humps: u32,
        /// Upper end of the fitted damping range.
        max: f64,
        /// The requested damping.
        zeta: f64,
    },
    /// Table 1 has fits for two and three humps only.
    #[error("Table 1 has fits for 2 and 3 humps, not {0}")]
    NoFit(u32),
    /// A firmware family's arguments that the firmware refuses.
    #[error("{0}")]
    Parameter(String),
    /// The family's impulses are not a shaper (e.g. a time overflows).
    #[error(transparent)]
    Shaper(#[from] ShaperError),
}

impl FamilyError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        match self {
            FamilyError::Shaper(e) => e.code(),
            _ => "inshape::family::invalid",
        }
    }

    /// How to fix it.
    pub fn help(&self) -> &'static str {
        match self {
            FamilyError::LimitTooSmall(_) => {
                "give `limit` = 1e-6 or more; for exact zeros use a ZV-family built-in (zvd, zvdd)"
            }
            FamilyError::Shaper(e) => e.help(),
            _ => "check the parameters against `inshape list`",
        }
    }
}

fn check_damping(zeta: f64) -> Result<(), FamilyError> {
    if (0.0..1.0).contains(&zeta) {
        Ok(())
    } else {
        Err(FamilyError::Damping(zeta))
    }
}

fn check_limit(limit: f64) -> Result<(), FamilyError> {
    if limit < crate::sensitivity::MIN_LIMIT && limit > 0.0 {
        return Err(FamilyError::LimitTooSmall(limit));
    }
    if limit > 0.0 && limit < 1.0 {
        Ok(())
    } else {
        Err(FamilyError::Limit(limit))
    }
}

fn normalized(times: &[f64], amplitudes: &[f64]) -> Result<Shaper, FamilyError> {
    Ok(Shaper::from_parts(times, amplitudes)?.normalized()?)
}

/// Damped period in undamped periods, `1 / sqrt(1 - zeta^2)`.
fn damped_period(zeta: f64) -> f64 {
    1.0 / (1.0 - zeta * zeta).sqrt()
}

/// The ZVD^n family (Singer & Seering 1990): `derivatives = 0` is ZV, 1 ZVD,
/// 2 ZVDD, 3 ZVDDD. `derivatives + 2` impulses half a damped period apart with
/// amplitudes proportional to `binomial(derivatives + 1, i) K^i`,
/// `K = exp(-zeta pi / sqrt(1 - zeta^2))`: R and its first `derivatives`
/// frequency derivatives vanish at the model frequency.
pub fn zvd_family(derivatives: u32, zeta: f64) -> Result<Shaper, FamilyError> {
    check_damping(zeta)?;
    let m = derivatives as usize + 1;
    let k = (-zeta * PI * damped_period(zeta)).exp();
    let mut binomial = 1.0;
    let mut amplitudes = Vec::with_capacity(m + 1);
    for i in 0..=m {
        amplitudes.push(binomial * k.powi(i as i32));
        binomial = binomial * (m - i) as f64 / (i + 1) as f64;
    }
    let times: Vec<f64> = (0..=m)
        .map(|i| 0.5 * i as f64 * damped_period(zeta))
        .collect();
    normalized(&times, &amplitudes)
}

/// ZV: two impulses, zero vibration at the model frequency.
pub fn zv(zeta: f64) -> Result<Shaper, FamilyError> {
    zvd_family(0, zeta)
}

/// ZVD: three impulses, zero vibration and zero derivative.
pub fn zvd(zeta: f64) -> Result<Shaper, FamilyError> {
    zvd_family(1, zeta)
}

/// ZVDD: four impulses.
pub fn zvdd(zeta: f64) -> Result<Shaper, FamilyError> {
    zvd_family(2, zeta)
}

/// ZVDDD: five impulses.
pub fn zvddd(zeta: f64) -> Result<Shaper, FamilyError> {
    zvd_family(3, zeta)
}

/// MZV as Klipper's `shaper_defs.py` defines it (3 impulses at 0, 0.375 and
/// 0.75 damped periods, amplitudes `1 - 1/sqrt 2`, `(sqrt 2 - 1) K`,
/// `(1 - 1/sqrt 2) K^2` with `K = exp(-0.75 zeta pi / sqrt(1 - zeta^2))`),
/// normalised to unit sum. Undamped it has zeros at ratios 1 and 5/3.
pub fn mzv(zeta: f64) -> Result<Shaper, FamilyError> {
    check_damping(zeta)?;
    let td = damped_period(zeta);
    let k = (-0.75 * zeta * PI * td).exp();
    let a1 = 1.0 - 1.0 / 2f64.sqrt();
    normalized(
        &[0.0, 0.375 * td, 0.75 * td],
        &[a1, (2f64.sqrt() - 1.0) * k, a1 * k * k],
    )
}

/// Undamped EI, eq. 3: `(1+V)/4, (1-V)/2, (1+V)/4` at 0, T/2, T.
pub fn ei(limit: f64) -> Result<Shaper, FamilyError> {
    check_limit(limit)?;
    let edge = (1.0 + limit) / 4.0;
    normalized(&[0.0, 0.5, 1.0], &[edge, (1.0 - limit) / 2.0, edge])
}

/// `A_12H(V)` of eqs. 14-15: the first amplitude of the undamped two-hump EI.
pub fn a12h(limit: f64) -> f64 {
    let v2 = limit * limit;
    let x = (v2 * ((1.0 - v2).sqrt() + 1.0)).cbrt();
    (3.0 * x * x + 2.0 * x + 3.0 * v2) / (16.0 * x)
}

/// Undamped two-hump EI, eq. 16: `A1, 1/2 - A1, 1/2 - A1, A1` at 0, T/2, T, 3T/2.
pub fn two_hump_ei(limit: f64) -> Result<Shaper, FamilyError> {
    check_limit(limit)?;
    let a1 = a12h(limit);
    let a2 = 0.5 - a1;
    normalized(&[0.0, 0.5, 1.0, 1.5], &[a1, a2, a2, a1])
}

/// `A_13H(V)` of eq. 28: the first amplitude of the undamped three-hump EI.
pub fn a13h(limit: f64) -> f64 {
    (1.0 + 3.0 * limit + 2.0 * (2.0 * (limit * limit + limit)).sqrt()) / 16.0
}

/// Undamped three-hump EI, eq. 29: `A1, (1-V)/4, 1 - 2(A1 + A2), A2, A1` at
/// 0, T/2, T, 3T/2, 2T.
pub fn three_hump_ei(limit: f64) -> Result<Shaper, FamilyError> {
    check_limit(limit)?;
    let a1 = a13h(limit);
    let a2 = (1.0 - limit) / 4.0;
    let a3 = 1.0 - 2.0 * (a1 + a2);
    normalized(&[0.0, 0.5, 1.0, 1.5, 2.0], &[a1, a2, a3, a2, a1])
}

/// Chebyshev polynomial `T_m(x)` by the three-term recurrence (valid for all x).
fn chebyshev(m: usize, x: f64) -> f64 {
    let (mut prev, mut cur) = (1.0, x);
    if m == 0 {
        return prev;
    }
    for _ in 1..m {
        (prev, cur) = (cur, 2.0 * x * cur - prev);
    }
    cur
}

/// Undamped symmetric n-hump EI for any n >= 1: `n + 2` impulses half a
/// period apart whose amplitudes are the Dolph-Chebyshev window with side-lobe
/// level V (`T_(n+1)(x0) = 1/V`), normalised to unit sum.
///
/// At ratio r the impulses' vector sum is `exp(i (n+1) pi r / 2) T_(n+1)(x0
/// cos(pi r / 2)) / T_(n+1)(x0)`, equiripple at V between its n + 1 zeros: the
/// n humps all have height exactly V. It equals eqs. 3, 16 and 29 for n = 1, 2, 3.
pub fn multi_hump_ei(humps: u32, limit: f64) -> Result<Shaper, FamilyError> {
    check_limit(limit)?;
    if humps == 0 {
        return Err(FamilyError::NoHumps);
    }
    let taps = humps as usize + 2;
    let order = taps - 1;
    let x0 = ((1.0 / limit).acosh() / order as f64).cosh();
    // Inverse DFT of the window's response sampled at theta_m = 2 pi m / taps.
    let response: Vec<Complex64> = (0..taps)
        .map(|m| {
            let theta = 2.0 * PI * m as f64 / taps as f64;
            Complex64::from_polar(1.0, 0.5 * order as f64 * theta)
                * chebyshev(order, x0 * (0.5 * theta).cos())
        })
        .collect();
    let amplitudes: Vec<f64> = (0..taps)
        .map(|k| {
            response
                .iter()
                .enumerate()
                .map(|(m, p)| {
                    p * Complex64::from_polar(1.0, -2.0 * PI * (k * m) as f64 / taps as f64)
                })
                .sum::<Complex64>()
                .re
                / taps as f64
        })
        .collect();
    let times: Vec<f64> = (0..taps).map(|k| 0.5 * k as f64).collect();
    normalized(&times, &amplitudes)
}

/// The insensitivity interval `(low, high)` of [`multi_hump_ei`]`(humps,
/// limit)` in closed form (`humps = 0`: the undamped ZV, the window of
/// order 1, whatever the limit): the ratios around 1 where V stays at or
/// below `threshold` (at least `limit`). With `u = cos(pi r / 2)` the curve
/// is `|T_N(x0 u)| / T_N(x0)`, `N = humps + 1`, at or below `threshold`
/// exactly while `x0 |u| <= cosh(acosh(threshold / limit) / N)`: the edges
/// are `1 -+ (2 / pi) asin` of that bound over `x0`. `None` for an invalid
/// limit, a threshold below it, or a bound of 1 or more (V below the
/// threshold at every ratio: no edge).
pub(crate) fn multi_hump_ei_insensitivity(
    humps: u32,
    limit: f64,
    threshold: f64,
) -> Option<(f64, f64)> {
    check_limit(limit).ok()?;
    let order = f64::from(humps) + 1.0;
    let x0 = ((1.0 / limit).acosh() / order).cosh();
    let bound = ((threshold / limit).acosh() / order).cosh() / x0;
    // NaN: a threshold below the limit.
    if bound.is_nan() || bound >= 1.0 {
        return None;
    }
    let half = 2.0 / PI * bound.asin();
    Some((1.0 - half, 1.0 + half))
}

/// Table 1 of the paper: `t_i = M0 + M1 z + M2 z^2 + M3 z^3` (in undamped
/// periods) and the same for `A_i`, two-hump EI (rows t2..t4, A1..A4).
/// The seed prints `z^2` in the last column; the fit is cubic (as Klipper's
/// `shaper_defs.py` evaluates it).
const TABLE1_TWO_HUMP_TIMES: [[f64; 4]; 3] = [
    [0.49890, 0.16270, -0.54262, 6.16180],
    [0.99748, 0.18382, -1.58270, 8.17120],
    [1.49920, -0.09297, -0.28338, 1.85710],
];
const TABLE1_TWO_HUMP_AMPLITUDES: [[f64; 4]; 4] = [
    [0.16054, 0.76699, 2.26560, -1.22750],
    [0.33911, 0.45081, -2.58080, 1.73650],
    [0.34089, -0.61533, -0.68765, 0.42261],
    [0.15997, -0.60246, 1.00280, -0.93145],
];
const TABLE1_THREE_HUMP_TIMES: [[f64; 4]; 4] = [
    [0.49974, 0.23834, 0.44559, 12.4720],
    [0.99849, 0.29808, -2.36460, 23.3990],
    [1.49870, 0.10306, -2.01390, 17.0320],
    [1.99960, -0.28231, 0.61536, 5.40450],
];
const TABLE1_THREE_HUMP_AMPLITUDES: [[f64; 4]; 5] = [
    [0.11275, 0.76632, 3.29160, -1.44380],
    [0.23698, 0.61164, -2.57850, 4.85220],
    [0.30008, -0.19062, -2.14560, 0.13744],
    [0.23775, -0.73297, 0.46885, -2.08650],
    [0.11244, -0.45439, 0.96382, -1.46000],
];

/// The paper's Table 1 fit of a damped multi-hump EI shaper at V = 5 %.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperFit {
    /// Fitted times (undamped periods) and amplitudes as printed; they do not
    /// sum exactly to 1.
    pub raw: Shaper,
    /// `raw`'s amplitude sum (1.00051 for the two-hump fit at zeta = 0).
    pub raw_sum: f64,
    /// `raw` normalised to unit sum: what the `--fit paper` built-in returns.
    pub shaper: Shaper,
}

impl PaperFit {
    /// Table 1 fit for `humps` = 2 (valid for zeta in [0, 0.3]) or 3 ([0, 0.2]).
    pub fn table1(humps: u32, zeta: f64) -> Result<PaperFit, FamilyError> {
        let (times, amplitudes, max): (&[[f64; 4]], &[[f64; 4]], f64) = match humps {
            2 => (&TABLE1_TWO_HUMP_TIMES, &TABLE1_TWO_HUMP_AMPLITUDES, 0.3),
            3 => (&TABLE1_THREE_HUMP_TIMES, &TABLE1_THREE_HUMP_AMPLITUDES, 0.2),
            n => return Err(FamilyError::NoFit(n)),
        };
        if !(0.0..=max).contains(&zeta) {
            return Err(FamilyError::FitRange { humps, max, zeta });
        }
        let t: Vec<f64> = std::iter::once(0.0)
            .chain(times.iter().map(|m| cubic(m, zeta)))
            .collect();
        let a: Vec<f64> = amplitudes.iter().map(|m| cubic(m, zeta)).collect();
        let raw = Shaper::from_parts(&t, &a)?;
        let raw_sum = raw.amplitude_sum();
        let shaper = raw.normalized()?;
        Ok(PaperFit {
            raw,
            raw_sum,
            shaper,
        })
    }
}

fn cubic(m: &[f64; 4], zeta: f64) -> f64 {
    m[0] + zeta * (m[1] + zeta * (m[2] + zeta * m[3]))
}

/// Normalised frequencies of the features of [`multi_hump_ei`] in ascending
/// order: zero, hump, zero, ..., zero (`2 humps + 1` values).
///
/// The response is `T_(n+1)(x0 cos(pi r / 2))`: its zeros sit where the
/// argument is `cos((2k - 1) pi / (2 (n + 1)))` and its humps where it is
/// `cos(k pi / (n + 1))`, so `r = (2 / pi) acos(y / x0)`.
pub fn multi_hump_ei_features(humps: u32, limit: f64) -> Result<Vec<f64>, FamilyError> {
    check_limit(limit)?;
    if humps == 0 {
        return Err(FamilyError::NoHumps);
    }
    let order = humps as f64 + 1.0;
    let x0 = ((1.0 / limit).acosh() / order).cosh();
    Ok((1..=2 * humps + 1)
        .map(|j| {
            // j odd: zero number (j + 1) / 2; j even: hump number j / 2.
            let y = (j as f64 * PI / (2.0 * order)).cos();
            2.0 / PI * (y / x0).acos()
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensitivity::{limit_threshold, Curve};

    #[test]
    fn the_closed_form_insensitivity_is_the_curves_own() {
        // Against the curve's walk outward from ratio 1 (refined crossings)
        // for the ZV and the 1- to 16-hump EI at four limits, and the EI's
        // published [0.8003, 1.1997] at V = 5 %.
        for limit in [0.01, 0.05, 0.1, 0.3] {
            let threshold = limit_threshold(limit);
            for humps in 0..=16 {
                let shaper = if humps == 0 {
                    zv(0.0).unwrap()
                } else {
                    multi_hump_ei(humps, limit).unwrap()
                };
                let walked = Curve::new(&shaper, 2.0 * PI, 0.0).insensitivity(limit);
                let (low, high) = multi_hump_ei_insensitivity(humps, limit, threshold).unwrap();
                assert!(
                    (low - walked.low).abs() < 1e-10,
                    "{humps} {limit}: {low} {walked:?}"
                );
                assert!(
                    (high - walked.high).abs() < 1e-10,
                    "{humps} {limit}: {high} {walked:?}"
                );
            }
        }
        let (low, high) = multi_hump_ei_insensitivity(1, 0.05, 0.05).unwrap();
        assert!(
            (low - 0.8003).abs() < 5e-5 && (high - 1.1997).abs() < 5e-5,
            "{low} {high}"
        );
        // No edge, or no family: nothing.
        assert_eq!(multi_hump_ei_insensitivity(2, 0.05, 1e9), None);
        assert_eq!(multi_hump_ei_insensitivity(2, 0.05, 0.04), None);
        assert_eq!(multi_hump_ei_insensitivity(2, 1.5, 2.0), None);
    }
}
