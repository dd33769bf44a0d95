//! Mode identification: the peaks of a spectrum, each with its natural
//! frequency, damping ratio and the damping's uncertainty.
//!
//! # Which maxima are peaks
//!
//! Over the bins from [`IdentifyOptions::min_frequency_hz`] to
//! [`IdentifyOptions::max_frequency_hz`] (5 to 200 Hz), every local maximum
//! that reaches [`IdentifyOptions::threshold`] (1/20, the remaining
//! vibrations' threshold, so every maximum above a tenth) of the highest and
//! stands out by a prominence of at least a quarter of its own height
//! ([`MIN_PROMINENCE`]: the spectrum falls that far on both sides before it
//! rises above it, or the range ends) is a peak, unless its half-power
//! damping exceeds [`MAX_HALF_POWER_DAMPING`] (0.4: a hump, not a mode).
//! Maxima fewer than [`MIN_SEPARATION_BINS`] (3) bins apart are one peak,
//! flagged [`Peak::possibly_several`], as is a peak one of whose half-power
//! flanks is more than [`ASYMMETRY`] times the other (a shoulder).
//!
//! # Frequency and damping
//!
//! 1. **Half-power width.** The peak's frequency `f_p` is the refined
//!    maximum of the spectrum: a parabola through the logarithms of the
//!    three top bins (within half a bin of the top bin). The half-power
//!    points `f_1 < f_p < f_2` are where the spectrum, interpolated linearly,
//!    crosses half the peak (half *power*: a PSD is a power, so `max / 2`,
//!    not `max / sqrt 2`), each searched only up to the lowest point between
//!    the peak and its neighbouring peak. Where a neighbour keeps one side
//!    above half power, the other side's half-width is doubled; where both
//!    sides stay above it, the width is taken at the higher of the two cols
//!    and converted as for a Lorentzian line. The window widens every line:
//!    the intrinsic width is the Lorentzian's whose convolution with the
//!    window's kernel ([`WindowKernel`]) has the measured width
//!    ([`intrinsic_width`]), and `zeta = width / (2 f_p)`. Its uncertainty
//!    is the crossings' (a quarter bin each, half a bin for a doubled side)
//!    carried through that deconvolution, and at least 30 % of `zeta`
//!    ([`HALF_POWER_RELATIVE_UNCERTAINTY`]).
//! 2. **Fit with the window's smearing.** A Welch estimate is the true
//!    spectrum convolved with the window's spectral kernel `K(nu) =
//!    |W(nu)|^2 / (fs sum w^2)` ([`WindowKernel`]); a Kaiser-6 window over
//!    half a second smears about 2 Hz, so light damping reads high from the
//!    bandwidth alone. Around each peak (or group of peaks whose windows
//!    overlap) the expectation of the estimate
//!
//!    ```text
//!    E[S](f) = N(f) (K * ((nu^2 + beta / nu^2) |sum_j c_j H_j(nu) + d(nu)|^2))(f),
//!    H_j(nu) = f_j^2 / (f_j^2 - nu^2 + 2 i zeta_j f_j nu),  d(nu) = d_0 + d_1 (nu - f_c) / f_c
//!    ```
//!
//!    is fitted to the spectrum by Levenberg-Marquardt in logarithms (Welch
//!    estimates scatter in proportion to their value), over 1.5 half-power
//!    bandwidths either side of each peak, from 10 Hz up. `nu^2` is the
//!    resonance test's excitation (acceleration amplitude proportional to
//!    frequency at a constant sweep rate), `beta / nu^2` its slow sweeping
//!    motion (a square wave's harmonics; fitted only when the range starts
//!    below 25 Hz, where it reaches 1 % of the sweep), `N` the normalisation of
//!    [`crate::tune::spectrum::normalisation`], `c_j` real mode gains and `d`
//!    a complex background, linear in frequency about the range's centre
//!    `f_c` (the other modes' response, which makes peaks lean). The modes sum coherently, as the modes of one structure do. The
//!    fitted `f_j` is the mode's natural frequency (with this excitation
//!    `nu^2 |H|^2` peaks exactly there and its half-power points are exactly
//!    `2 zeta f_j` apart).
//! 3. **The fit only refines.** The fit's standard error of `zeta` comes
//!    from its covariance `s^2 (J^T J)^-1` (`s^2` the residual variance),
//!    times the square root of the window's equivalent noise bandwidth in
//!    bins (neighbouring bins of a windowed estimate are correlated). The
//!    fitted damping replaces the half-power one only when it lies within
//!    the half-power estimate's uncertainty, and the fitted frequency only
//!    within one bin of `f_p`; otherwise the half-power values are reported
//!    and a warning says the fit disagreed (or did not converge).
//!
//! Spectra that are not the resonance test's (another excitation, another
//! window) are fitted with the same model; the frequency is then still
//! accurate, the damping approximate.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn};
use num_complex::Complex64;

use super::spectrum::{kaiser, normalisation, KAISER_BETA};
use super::warning::Warning;
use super::Spectrum;

/// One identified mode. The first five fields are the JSON contract
/// (`{frequency_hz, damping, damping_uncertainty, height,
/// possibly_several}`); the others are not serialised.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Peak {
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Damping ratio.
    pub damping: f64,
    /// Standard uncertainty of `damping` (one sigma).
    pub damping_uncertainty: f64,
    /// The spectrum's value at the peak bin (the scored spectrum's units).
    pub height: f64,
    /// Whether the peak may be several modes too close to tell apart
    /// (maxima fewer than 3 bins apart, or a shoulder on one flank).
    pub possibly_several: bool,
    /// Standard uncertainty of `frequency_hz`, Hz.
    #[serde(skip)]
    pub frequency_uncertainty_hz: f64,
    /// The damping from the half-power bandwidth alone (window smearing included).
    #[serde(skip)]
    pub half_power_damping: f64,
    /// Whether the fit converged and agreed with the half-power estimate
    /// (else `damping` is the corrected half-power width's).
    #[serde(skip)]
    pub fitted: bool,
    /// Index of the dataset the peak was found in.
    #[serde(skip)]
    pub dataset: usize,
}

impl Peak {
    /// A peak of dataset 0 with the reported fields; the fit details are
    /// unset (uncertainty of the frequency 0, not fitted, half-power damping
    /// equal to `damping`).
    pub fn new(frequency_hz: f64, damping: f64, damping_uncertainty: f64, height: f64) -> Self {
        Self {
            frequency_hz,
            damping,
            damping_uncertainty,
            height,
            possibly_several: false,
            frequency_uncertainty_hz: 0.0,
            half_power_damping: damping,
            fitted: false,
            dataset: 0,
        }
    }
}

/// A window's spectral kernel `K(nu) = |W(nu)|^2 / (fs sum w^2)`, sampled:
/// a Welch estimate's expectation is the true spectrum convolved with it.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowKernel {
    /// Frequency offsets, Hz.
    pub offsets_hz: Vec<f64>,
    /// Weights at those offsets, summing to 1.
    pub weights: Vec<f64>,
    /// Equivalent noise bandwidth, in bins: `M sum w^2 / (sum w)^2`.
    pub enbw_bins: f64,
}

/// Kernel samples per bin, and the kernel's half-width in bins (the Kaiser-6
/// main lobe ends at about 2.2 bins; the side lobes are 44 dB down).
const KERNEL_SAMPLES_PER_BIN: usize = 6;
/// The half-power damping's least relative uncertainty: the tails of
/// neighbouring modes and humps, which add coherently, move the half-power
/// points (on the shipped recording the 61 Hz mode reads 0.106 against the
/// generator's 0.12, 12 % low; a 0.05 mode on a broad hump of a quarter of
/// its height reads 0.063, 26 % high, `tests/tune_peaks.rs`), and a line is
/// only nearly Lorentzian.
pub const HALF_POWER_RELATIVE_UNCERTAINTY: f64 = 0.3;
/// A peak must stand out by this share of its height (its prominence).
pub const MIN_PROMINENCE: f64 = 0.25;
/// Maxima closer than this many bins are one peak (possibly several modes).
pub const MIN_SEPARATION_BINS: usize = 3;
/// A half-power flank this many times the other marks a shoulder.
pub const ASYMMETRY: f64 = 1.6;
/// Broader humps are not modes: flat noise after the resonance test's
/// normalisation makes one near 10 Hz with a half-power damping of about 0.7.
pub const MAX_HALF_POWER_DAMPING: f64 = 0.4;
/// A fit window reaches this many half-power bandwidths either side of its
/// peak: enough tail to tell damping from smearing, and little enough that a
/// constant background stands for the other modes (3 bandwidths read heavy
/// damping 2 % off in frequency on synthetic tests, 1.5 within 0.1 %).
const FIT_HALF_WIDTH_BANDWIDTHS: f64 = 1.5;
/// Fits whose range starts below this frequency model the slow sweeping motion, Hz.
const SWEEPING_MODEL_BELOW_HZ: f64 = 25.0;
/// The default resonance test's `beta` (see [`fit_group`]), Hz^4: the fit's start.
const DEFAULT_SWEEPING_BETA: f64 = 3.9e3;
const KERNEL_HALF_WIDTH_BINS: usize = 4;

impl WindowKernel {
    /// The kernel of the reference's Kaiser window (beta = 6) of `m` samples,
    /// for bins `bin_hz = fs / m` apart.
    pub fn kaiser(m: usize, bin_hz: f64) -> Self {
        let m = m.max(2);
        let w = kaiser(m, KAISER_BETA);
        let steps = (KERNEL_HALF_WIDTH_BINS * KERNEL_SAMPLES_PER_BIN) as i64;
        let mut offsets_hz = Vec::new();
        let mut weights = Vec::new();
        for i in -steps..=steps {
            let x = i as f64 / KERNEL_SAMPLES_PER_BIN as f64;
            let transform: Complex64 = w
                .iter()
                .enumerate()
                .map(|(n, &wn)| {
                    wn * Complex64::from_polar(
                        1.0,
                        -2.0 * std::f64::consts::PI * x * n as f64 / m as f64,
                    )
                })
                .sum();
            offsets_hz.push(x * bin_hz);
            weights.push(transform.norm_sqr());
        }
        let total: f64 = weights.iter().sum();
        weights.iter_mut().for_each(|v| *v /= total);
        let (sum, sum_sq) = w.iter().fold((0.0, 0.0), |(s, q), v| (s + v, q + v * v));
        Self {
            offsets_hz,
            weights,
            enbw_bins: m as f64 * sum_sq / (sum * sum),
        }
    }

    /// No smearing (a spectrum known exactly at its bins).
    pub fn none() -> Self {
        Self {
            offsets_hz: vec![0.0],
            weights: vec![1.0],
            enbw_bins: 1.0,
        }
    }

    /// The full width at half maximum of the kernel, Hz (what a line of zero
    /// width reads as).
    pub fn half_power_width_hz(&self) -> f64 {
        let peak = self.weights.iter().copied().fold(0.0, f64::max);
        let above: Vec<f64> = self
            .offsets_hz
            .iter()
            .zip(&self.weights)
            .filter(|(_, &w)| w >= 0.5 * peak)
            .map(|(&o, _)| o)
            .collect();
        match (above.first(), above.last()) {
            (Some(a), Some(b)) if self.offsets_hz.len() > 1 => {
                let step = self.offsets_hz[1] - self.offsets_hz[0];
                b - a + step
            }
            _ => 0.0,
        }
    }
}

/// The excitation the model assumes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Excitation {
    /// The resonance test's sweep (PSD of the excitation proportional to
    /// `f^2`), on a normalised spectrum (the default).
    #[default]
    ResonanceTest,
    /// A flat excitation on an unnormalised spectrum (e.g. white noise or an
    /// impact).
    Flat,
}

/// Settings of [`identify`] (defaults in brackets).
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyOptions {
    /// Lowest bin considered, Hz (5: the sweep's start).
    pub min_frequency_hz: f64,
    /// Highest bin considered, Hz (200: the scoring's top).
    pub max_frequency_hz: f64,
    /// A peak must reach this share of the spectrum's maximum (1/20, the
    /// remaining-vibrations threshold: a lower mode cannot count).
    pub threshold: f64,
    /// Lowest bin a fit uses, Hz (10: below it the sweep has barely begun
    /// and the slow sweeping motion's harmonics are comparable to it).
    pub min_fit_frequency_hz: f64,
    /// The smearing to model; None: the reference's Kaiser window for the
    /// spectrum's bin spacing, with 2048-sample segments.
    pub kernel: Option<WindowKernel>,
    /// The excitation the model assumes.
    pub excitation: Excitation,
    /// The highest peak must be this many times the spectrum's median over
    /// the considered bins, else the spectrum is called noisy (10).
    pub min_peak_to_median: f64,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            min_frequency_hz: 5.0,
            max_frequency_hz: 200.0,
            threshold: 1.0 / 20.0,
            min_fit_frequency_hz: 10.0,
            kernel: None,
            excitation: Excitation::ResonanceTest,
            min_peak_to_median: 10.0,
        }
    }
}

/// Peaks found in one spectrum, with the warnings about it.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    /// The peaks, by frequency.
    pub peaks: Vec<Peak>,
    /// Noisy spectrum, no clear peak, failed fits, damping below resolution.
    pub warnings: Vec<Warning>,
}

/// A local maximum that passed the rule, with its measured width.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    /// The refined maximum, Hz.
    frequency: f64,
    height: f64,
    /// Full width at `level` of the height, Hz (a doubled side when one side
    /// is blocked by a neighbour).
    width: f64,
    /// The level the width was measured at, a share of the height (0.5 when
    /// the half-power points exist).
    level: f64,
    /// Uncertainty of `width`, Hz.
    width_uncertainty: f64,
    possibly_several: bool,
}

impl Candidate {
    /// The half-power width, Hz, as measured (window smearing included);
    /// for a width at another level, the Lorentzian line's.
    fn half_power_width(&self) -> f64 {
        self.width / lorentz_level_factor(self.level)
    }

    fn half_power_damping(&self) -> f64 {
        self.half_power_width() / (2.0 * self.frequency)
    }
}

/// A Lorentzian line's full width at `level` of its height over its width
/// at half height: `sqrt(1 / level - 1)`.
fn lorentz_level_factor(level: f64) -> f64 {
    (1.0 / level - 1.0).sqrt()
}

/// Where the spectrum, walking from `bin` by `step` up to `stop` (the
/// lowest point before the neighbouring peak, inclusive), first falls to
/// `level` (interpolated linearly), or None if it does not.
fn crossing(s: &Spectrum, bin: usize, step: isize, level: f64, stop: usize) -> Option<f64> {
    let mut i = bin;
    while i != stop {
        let j = i.checked_add_signed(step)?;
        let (a, b) = (s.psd[i], s.psd[j]);
        if b <= level {
            let t = if a > b { (a - level) / (a - b) } else { 0.0 };
            let (fa, fb) = (s.frequency_hz[i], s.frequency_hz[j]);
            return Some(fa + t * (fb - fa));
        }
        i = j;
    }
    None
}

/// The prominence of the maximum at `k`: its height above the higher of the
/// two lowest points reached walking either way before the spectrum rises
/// above it (or the range `[lo, hi]` ends).
fn prominence(p: &[f64], k: usize, lo: usize, hi: usize) -> f64 {
    let side = |step: isize| {
        let (mut low, mut i) = (p[k], k);
        while let Some(j) = i.checked_add_signed(step).filter(|j| (lo..=hi).contains(j)) {
            if p[j] > p[k] {
                break;
            }
            low = low.min(p[j]);
            i = j;
        }
        low
    };
    p[k] - side(-1).max(side(1))
}

/// The refined maximum near bin `k`: a parabola through the logarithms of
/// the three top bins, within half a bin.
fn refined_maximum(s: &Spectrum, k: usize) -> f64 {
    let (a, b, c) = (
        s.psd[k - 1].max(1e-300).ln(),
        s.psd[k].max(1e-300).ln(),
        s.psd[k + 1].max(1e-300).ln(),
    );
    let curvature = a - 2.0 * b + c;
    let delta = if curvature < 0.0 {
        (0.5 * (a - c) / curvature).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let step = if delta < 0.0 {
        s.frequency_hz[k] - s.frequency_hz[k - 1]
    } else {
        s.frequency_hz[k + 1] - s.frequency_hz[k]
    };
    s.frequency_hz[k] + delta * step
}

/// The index of the lowest value in `p[a..=b]` (or `p[b..=a]`).
fn lowest_between(p: &[f64], a: usize, b: usize) -> usize {
    let (x, y) = (a.min(b), a.max(b));
    (x..=y).min_by(|&i, &j| p[i].total_cmp(&p[j])).unwrap_or(x)
}

fn candidates(s: &Spectrum, lo: usize, hi: usize, threshold: f64) -> Vec<Candidate> {
    let p = &s.psd;
    let first = lo.max(1);
    let last = hi.min(p.len().saturating_sub(2));
    if first > last {
        return Vec::new();
    }
    // Local maxima (the first bin of a plateau) reaching the threshold.
    let top = p[lo..=hi].iter().copied().fold(0.0, f64::max);
    let maxima: Vec<usize> = (first..=last)
        .filter(|&k| p[k] > p[k - 1] && p[k] >= p[k + 1] && p[k] > 0.0)
        .filter(|&k| p[k] >= threshold * top)
        .collect();
    let prominent: Vec<usize> = maxima
        .iter()
        .copied()
        .filter(|&k| prominence(p, k, lo, hi) >= MIN_PROMINENCE * p[k])
        .collect();
    // Maxima too close to tell apart are one peak, the highest, flagged.
    let mut kept: Vec<(usize, bool)> = Vec::new();
    for &k in &prominent {
        let near = |j: usize| j.abs_diff(k) < MIN_SEPARATION_BINS;
        let several = maxima.iter().any(|&j| j != k && near(j));
        match kept.last_mut() {
            Some((prev, flag)) if near(*prev) => {
                if p[k] > p[*prev] {
                    *prev = k;
                }
                *flag = true;
            }
            _ => kept.push((k, several)),
        }
    }
    let bounds: Vec<(usize, usize)> = (0..kept.len())
        .map(|i| {
            let k = kept[i].0;
            let left = if i == 0 {
                lo
            } else {
                lowest_between(p, kept[i - 1].0, k)
            };
            let right = if i + 1 == kept.len() {
                hi
            } else {
                lowest_between(p, k, kept[i + 1].0)
            };
            (left, right)
        })
        .collect();
    let bin = bin_spacing(s);
    kept.iter()
        .zip(&bounds)
        .filter_map(|(&(k, several), &(left, right))| {
            let h = p[k];
            let frequency = refined_maximum(s, k);
            let half = 0.5 * h;
            let (l, r) = (
                crossing(s, k, -1, half, left),
                crossing(s, k, 1, half, right),
            );
            let (width, level, uncertainty, shoulder) = match (l, r) {
                (Some(a), Some(b)) => {
                    let (fl, fr) = (frequency - a, b - frequency);
                    (b - a, 0.5, 0.5 * bin, fl.max(fr) > ASYMMETRY * fl.min(fr))
                }
                (Some(a), None) => (2.0 * (frequency - a), 0.5, bin, false),
                (None, Some(b)) => (2.0 * (b - frequency), 0.5, bin, false),
                (None, None) => {
                    // Both neighbours keep it above half power: the width just
                    // above the higher col, as a Lorentzian line's.
                    let col = p[left].max(p[right]) / h;
                    let level = (col + 0.02).min(0.9);
                    let a = crossing(s, k, -1, level * h, left)?;
                    let b = crossing(s, k, 1, level * h, right)?;
                    (b - a, level, bin, false)
                }
            };
            let c = Candidate {
                frequency,
                height: h,
                width,
                level,
                width_uncertainty: uncertainty,
                possibly_several: several || shoulder,
            };
            (c.half_power_damping() <= MAX_HALF_POWER_DAMPING).then_some(c)
        })
        .collect()
}

/// A Lorentzian line of full width at half maximum `line` (Hz) smeared by
/// `kernel`: its full width at `level` of its maximum, Hz.
fn smeared_width(kernel: &WindowKernel, line: f64, level: f64) -> f64 {
    // The kernel, linearly interpolated four times finer than sampled, so
    // that a line narrower than its sampling is still resolved.
    const REFINE: usize = 4;
    let n = kernel.offsets_hz.len();
    let mut offsets = Vec::with_capacity(REFINE * n);
    let mut weights = Vec::with_capacity(REFINE * n);
    for i in 0..n.saturating_sub(1) {
        for r in 0..REFINE {
            let t = r as f64 / REFINE as f64;
            offsets
                .push(kernel.offsets_hz[i] + t * (kernel.offsets_hz[i + 1] - kernel.offsets_hz[i]));
            weights.push(kernel.weights[i] + t * (kernel.weights[i + 1] - kernel.weights[i]));
        }
    }
    offsets.push(kernel.offsets_hz[n - 1]);
    weights.push(kernel.weights[n - 1]);
    let half = 0.5 * line.max(1e-9);
    let g = |x: f64| -> f64 {
        offsets
            .iter()
            .zip(&weights)
            .map(|(&o, &w)| w / (1.0 + ((x - o) / half).powi(2)))
            .sum()
    };
    let peak = g(0.0);
    let target = level * peak;
    // The crossing on the right (the shape is symmetric), by bisection.
    let (mut a, mut b) = (0.0, half.max(kernel.offsets_hz[n - 1]));
    while g(b) > target {
        b *= 2.0;
    }
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if g(m) > target {
            a = m;
        } else {
            b = m;
        }
    }
    a + b
}

/// The intrinsic (Lorentzian) half-power width, Hz, of a line whose width
/// at `level` reads `measured` Hz after smearing by `kernel`: the inverse of
/// `smeared_width`, 0 when the measured width is no more than the
/// kernel's own.
pub fn intrinsic_width(kernel: &WindowKernel, measured: f64, level: f64) -> f64 {
    if measured.is_nan() || measured <= 0.0 {
        return 0.0;
    }
    let floor = smeared_width(kernel, 1e-6, level);
    if measured <= floor {
        return 0.0;
    }
    let factor = lorentz_level_factor(level);
    let (mut a, mut b) = (0.0, measured / factor);
    while smeared_width(kernel, b, level) < measured {
        b *= 2.0;
    }
    for _ in 0..50 {
        let m = 0.5 * (a + b);
        if smeared_width(kernel, m, level) < measured {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The half-power damping of `c` with the window's smearing removed, and its
/// uncertainty (the width's carried through the deconvolution, at least a
/// tenth of the damping).
fn deconvolved_damping(c: &Candidate, kernel: &WindowKernel) -> (f64, f64) {
    let line = |w: f64| intrinsic_width(kernel, w, c.level);
    let zeta = (line(c.width) / (2.0 * c.frequency)).max(1e-4);
    let spread = 0.5
        * (line(c.width + c.width_uncertainty) - line((c.width - c.width_uncertainty).max(0.0)))
        / (2.0 * c.frequency);
    (zeta, spread.max(HALF_POWER_RELATIVE_UNCERTAINTY * zeta))
}

/// The least-squares problem of one group of modes.
struct ModeFit<'a> {
    frequency: &'a [f64],
    log_data: Vec<f64>,
    /// `N(f)` per bin, or 1.
    norm: Vec<f64>,
    kernel: &'a WindowKernel,
    exponent: i32,
    /// Centre of the range, Hz (where the background's slope is measured from).
    centre: f64,
    /// Whether `theta` ends with `ln beta` of the sweeping motion's `beta / nu^2`.
    sweeping: bool,
    /// Per mode, the scale of its gain parameter.
    scales: Vec<f64>,
    theta: DVector<f64>,
}

impl ModeFit<'_> {
    fn modes(&self) -> usize {
        self.scales.len()
    }

    /// `log E[S]` at every bin for parameters `theta`
    /// (`[f_j, ln zeta_j, a_j]` per mode, then the background's `d0` and
    /// `d1` as real and imaginary parts, then `ln beta` if fitted).
    fn log_model(&self, theta: &[f64]) -> Vec<f64> {
        let m = self.modes();
        let d0 = Complex64::new(theta[3 * m], theta[3 * m + 1]) * self.scales[0];
        let d1 = Complex64::new(theta[3 * m + 2], theta[3 * m + 3]) * self.scales[0];
        let centre = self.centre;
        let modes: Vec<(f64, f64, f64)> = (0..m)
            .map(|j| {
                (
                    theta[3 * j],
                    theta[3 * j + 1].exp(),
                    theta[3 * j + 2] * self.scales[j],
                )
            })
            .collect();
        let g = |nu: f64| {
            let response: Complex64 = modes
                .iter()
                .map(|&(f, zeta, c)| {
                    c * f * f / Complex64::new(f * f - nu * nu, 2.0 * zeta * f * nu)
                })
                .sum::<Complex64>()
                + d0
                + d1 * ((nu - centre) / centre);
            let excitation = if self.sweeping {
                nu.powi(self.exponent) + theta[3 * m + 4].exp() / (nu * nu).max(1e-6)
            } else {
                nu.powi(self.exponent)
            };
            excitation * response.norm_sqr()
        };
        self.frequency
            .iter()
            .zip(&self.norm)
            .map(|(&f, &n)| {
                let smeared: f64 = self
                    .kernel
                    .offsets_hz
                    .iter()
                    .zip(&self.kernel.weights)
                    .map(|(&o, &w)| w * g(f - o))
                    .sum();
                (n * smeared).max(1e-300).ln()
            })
            .collect()
    }

    fn residual_vec(&self, theta: &[f64]) -> Vec<f64> {
        self.log_model(theta)
            .iter()
            .zip(&self.log_data)
            .map(|(m, d)| m - d)
            .collect()
    }

    fn step(theta: f64) -> f64 {
        1e-6 * theta.abs().max(1e-2)
    }

    fn jacobian_at(&self, theta: &[f64]) -> Vec<Vec<f64>> {
        (0..theta.len())
            .map(|i| {
                let h = Self::step(theta[i]);
                let mut plus = theta.to_vec();
                let mut minus = theta.to_vec();
                plus[i] += h;
                minus[i] -= h;
                let (a, b) = (self.residual_vec(&plus), self.residual_vec(&minus));
                a.iter().zip(&b).map(|(p, q)| (p - q) / (2.0 * h)).collect()
            })
            .collect()
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for ModeFit<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.theta.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.theta.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.residual_vec(self.theta.as_slice());
        r.iter()
            .all(|v| v.is_finite())
            .then(|| DVector::from_vec(r))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let columns = self.jacobian_at(self.theta.as_slice());
        let n = self.log_data.len();
        let ok = columns.iter().all(|c| c.iter().all(|v| v.is_finite()));
        ok.then(|| DMatrix::from_fn(n, columns.len(), |r, c| columns[c][r]))
    }
}

/// The fitted modes of a group: `(frequency, sigma_f, zeta, sigma_zeta)`, or
/// None if the fit failed or left the group's range.
fn fit_group(
    s: &Spectrum,
    group: &[Candidate],
    range: (usize, usize),
    kernel: &WindowKernel,
    excitation: Excitation,
) -> Option<Vec<(f64, f64, f64, f64)>> {
    let (lo, hi) = range;
    let frequency = &s.frequency_hz[lo..=hi];
    let floor = group.iter().map(|c| c.height).fold(0.0, f64::max) * 1e-12;
    let log_data: Vec<f64> = s.psd[lo..=hi].iter().map(|&p| p.max(floor).ln()).collect();
    let (norm, exponent) = match excitation {
        Excitation::ResonanceTest => (frequency.iter().map(|&f| normalisation(f)).collect(), 2),
        Excitation::Flat => (vec![1.0; frequency.len()], 0),
    };
    // The slow sweeping motion's share, beta / nu^2 against nu^2, is 1 %
    // at 25 Hz for the default test (beta = 8 S^2 r T / (pi^2 P k^2) = 3.9e3 Hz^4
    // with S = 400 mm/s^2, P = 1.2 s, k = 60 mm/s^2/Hz, r = 1 Hz/s, T = 130 s);
    // it is fitted where it can matter.
    let sweeping =
        excitation == Excitation::ResonanceTest && frequency[0] < SWEEPING_MODEL_BELOW_HZ;
    let modes = 3 * group.len() + 4;
    let parameters = modes + usize::from(sweeping);
    if frequency.len() < parameters + 3 {
        return None;
    }
    let kernel_width = kernel.half_power_width_hz();
    let mut theta = Vec::with_capacity(parameters);
    let mut scales = Vec::with_capacity(group.len());
    for c in group {
        let w = c.half_power_width();
        let width = w.powi(2) - kernel_width.powi(2);
        let zeta = (width.max(0.09 * w * w).sqrt() / (2.0 * c.frequency)).clamp(0.003, 0.5);
        let n = match excitation {
            Excitation::ResonanceTest => normalisation(c.frequency) * c.frequency * c.frequency,
            Excitation::Flat => 1.0,
        };
        scales.push(2.0 * zeta * (c.height / n).sqrt());
        theta.extend([c.frequency, zeta.ln(), 1.0]);
    }
    theta.extend([0.0; 4]);
    if sweeping {
        theta.push(DEFAULT_SWEEPING_BETA.ln());
    }
    let problem = ModeFit {
        frequency,
        log_data,
        norm,
        kernel,
        exponent,
        centre: 0.5 * (frequency[0] + frequency[frequency.len() - 1]),
        sweeping,
        scales,
        theta: DVector::from_vec(theta),
    };
    let (fitted, report) = LevenbergMarquardt::new()
        .with_patience(200)
        .minimize(problem);
    if !report.termination.was_successful() {
        return None;
    }
    let theta: Vec<f64> = fitted.theta.iter().copied().collect();
    let residuals = fitted.residual_vec(&theta);
    let dof = (residuals.len() - parameters) as f64;
    let variance = residuals.iter().map(|r| r * r).sum::<f64>() / dof;
    // The covariance of the mode parameters and the background, with the
    // sweeping term held at its fit (it is often unidentifiable, ~0).
    let columns = fitted.jacobian_at(&theta);
    let jtj = DMatrix::from_fn(modes, modes, |a, b| {
        columns[a]
            .iter()
            .zip(&columns[b])
            .map(|(x, y)| x * y)
            .sum::<f64>()
    });
    let covariance = jtj.try_inverse()?;
    let inflate = kernel.enbw_bins.sqrt();
    let (f_lo, f_hi) = (frequency[0], frequency[frequency.len() - 1]);
    (0..group.len())
        .map(|j| {
            let f = theta[3 * j];
            let zeta = theta[3 * j + 1].exp();
            let sigma_f = (variance * covariance[(3 * j, 3 * j)]).max(0.0).sqrt() * inflate;
            let sigma_zeta = zeta
                * (variance * covariance[(3 * j + 1, 3 * j + 1)])
                    .max(0.0)
                    .sqrt()
                * inflate;
            let plausible = f.is_finite()
                && (f_lo..=f_hi).contains(&f)
                && (1e-4..0.9).contains(&zeta)
                && sigma_f.is_finite()
                && sigma_zeta.is_finite();
            plausible.then_some((f, sigma_f, zeta, sigma_zeta))
        })
        .collect()
}

/// The index of the first bin at or above `f`, and of the last at or below `g`.
fn bin_range(s: &Spectrum, f: f64, g: f64) -> Option<(usize, usize)> {
    let lo = s.frequency_hz.partition_point(|&x| x < f);
    let hi = s.frequency_hz.partition_point(|&x| x <= g).checked_sub(1)?;
    (lo + 2 <= hi).then_some((lo, hi))
}

/// The median bin spacing of a spectrum, Hz.
fn bin_spacing(s: &Spectrum) -> f64 {
    let mut steps: Vec<f64> = s.frequency_hz.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return 1.0;
    }
    let mid = steps.len() / 2;
    *steps.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// No peaks, and the warning `no clear peak: {why}`.
fn no_peak(why: String) -> Identified {
    Identified {
        peaks: Vec::new(),
        warnings: vec![Warning::new(
            "inshape::tune::no_peak",
            format!("no clear peak: {why}"),
        )],
    }
}

/// Finds the peaks of `spectrum` and estimates each mode's frequency and
/// damping (see the module docs for the rule and the model). Never fails: a
/// spectrum without peaks gives none, and a warning.
pub fn identify(spectrum: &Spectrum, options: &IdentifyOptions) -> Identified {
    let valid = spectrum.frequency_hz.len() == spectrum.psd.len()
        && spectrum.psd.iter().all(|p| p.is_finite() && *p >= 0.0)
        && spectrum.frequency_hz.windows(2).all(|w| w[1] > w[0]);
    let range =
        bin_range(spectrum, options.min_frequency_hz, options.max_frequency_hz).filter(|_| valid);
    let Some((lo, hi)) = range else {
        return no_peak(format!(
            "the spectrum has fewer than 3 valid bins between {} and {} Hz",
            options.min_frequency_hz, options.max_frequency_hz
        ));
    };
    let band = &spectrum.psd[lo..=hi];
    let mut sorted = band.to_vec();
    let mid = sorted.len() / 2;
    let median = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
    let found = candidates(spectrum, lo, hi, options.threshold);
    if found.is_empty() {
        return no_peak(format!(
            "no maximum between {} and {} Hz falls to half its height on both sides",
            options.min_frequency_hz, options.max_frequency_hz
        ));
    }
    let mut warnings = Vec::new();
    let highest = found.iter().map(|c| c.height).fold(0.0, f64::max);
    if highest <= options.min_peak_to_median * median {
        warnings.push(Warning::new(
            "inshape::tune::noisy",
            format!(
                "noisy spectrum: its highest peak is only {:.1} times its median between {} and {} Hz \
                 (a clear resonance stands {} times or more above it); check the accelerometer's mounting and rerun the test",
                if median > 0.0 { highest / median } else { 0.0 },
                options.min_frequency_hz,
                options.max_frequency_hz,
                options.min_peak_to_median
            ),
        ));
    }
    let bin = bin_spacing(spectrum);
    let kernel = options
        .kernel
        .clone()
        .unwrap_or_else(|| WindowKernel::kaiser(2048, bin));
    let kernel_width = kernel.half_power_width_hz();
    // Fit windows: 1.5 half-power bandwidths (at least six bins) either side.
    let windows: Vec<(f64, f64)> = found
        .iter()
        .map(|c| {
            let half = (FIT_HALF_WIDTH_BANDWIDTHS * c.half_power_width()).max(6.0 * bin);
            (c.frequency - half, c.frequency + half)
        })
        .collect();
    let mut peaks = Vec::with_capacity(found.len());
    let mut start = 0;
    while start < found.len() {
        let mut end = start + 1;
        let mut top = windows[start].1;
        while end < found.len() && windows[end].0 < top {
            top = top.max(windows[end].1);
            end += 1;
        }
        let group = &found[start..end];
        let fit = bin_range(
            spectrum,
            windows[start].0.max(options.min_frequency_hz),
            top.min(options.max_frequency_hz),
        )
        .and_then(|r| fit_group(spectrum, group, r, &kernel, options.excitation));
        for (k, c) in group.iter().enumerate() {
            let (zeta_hp, u_hp) = deconvolved_damping(c, &kernel);
            let mut peak = Peak {
                frequency_hz: c.frequency,
                damping: zeta_hp,
                damping_uncertainty: u_hp,
                height: c.height,
                possibly_several: c.possibly_several,
                frequency_uncertainty_hz: 0.5 * bin,
                half_power_damping: c.half_power_damping(),
                fitted: false,
                dataset: 0,
            };
            match fit.as_ref().map(|m| m[k]) {
                // The fit refines the half-power estimate within its
                // uncertainty, and the frequency within one bin.
                Some((f, sigma_f, zeta, sigma_zeta))
                    if (zeta - zeta_hp).abs() <= u_hp && (f - c.frequency).abs() <= bin =>
                {
                    peak.frequency_hz = f;
                    peak.frequency_uncertainty_hz = sigma_f;
                    peak.damping = zeta;
                    peak.damping_uncertainty = sigma_zeta;
                    peak.fitted = true;
                }
                Some((f, _, zeta, _)) => warnings.push(Warning::new(
                    "inshape::tune::fit",
                    format!(
                        "the mode fit at {:.1} Hz (damping {zeta:.3} at {f:.1} Hz) disagrees with the half-power width \
                         ({zeta_hp:.3} ± {u_hp:.3} at {:.1} Hz): the half-power values are reported",
                        c.frequency, c.frequency
                    ),
                )),
                None => warnings.push(Warning::new(
                    "inshape::tune::fit",
                    format!(
                        "the mode fit at {:.1} Hz did not converge; its damping {zeta_hp:.3} ± {u_hp:.3} is the \
                         half-power width's, corrected for the window",
                        c.frequency
                    ),
                )),
            }
            if 2.0 * peak.damping * peak.frequency_hz < 0.5 * kernel_width {
                warnings.push(Warning::new(
                    "inshape::tune::resolution",
                    format!(
                        "the mode at {:.1} Hz is narrower ({:.2} Hz) than the analysis window resolves ({:.2} Hz): \
                         its damping ({:.3}) is uncertain",
                        peak.frequency_hz,
                        2.0 * peak.damping * peak.frequency_hz,
                        kernel_width,
                        peak.damping
                    ),
                ));
            }
            peaks.push(peak);
        }
        start = end;
    }
    Identified { peaks, warnings }
}
