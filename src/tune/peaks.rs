//! Mode identification: the peaks of a spectrum, each with its natural
//! frequency, damping ratio and the damping's uncertainty.
//!
//! # Which maxima are peaks
//!
//! Over the bins from [`IdentifyOptions::min_frequency_hz`] to
//! [`IdentifyOptions::max_frequency_hz`] (5 to 200 Hz), a bin is a peak if
//! it is a local maximum, at least [`IdentifyOptions::threshold`] (1/20) of
//! the spectrum's maximum (the remaining-vibrations measure subtracts
//! exactly that level, so a lower mode cannot count), and its half-power
//! points exist: on both sides the spectrum falls to half the peak before it
//! rises above the peak, within a half-power damping of
//! [`MAX_HALF_POWER_DAMPING`] (0.4). Two modes too close to dip to half power between
//! them are therefore one peak.
//!
//! # Frequency and damping
//!
//! 1. **Half-power bandwidth.** The peak's frequency `f_p` is refined by a
//!    parabola through the logarithms of the three top bins; the half-power
//!    points `f_1 < f_p < f_2` are where the spectrum, interpolated linearly,
//!    crosses half the peak (half *power*: a PSD is a power, so `max / 2`, not
//!    `max / sqrt 2`), and `zeta_hp = (f_2 - f_1) / (2 f_p)`.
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
//! 3. **Uncertainty.** The standard error of `zeta` from the fit's
//!    covariance `s^2 (J^T J)^-1` (`s^2` the residual variance), times the
//!    square root of the window's equivalent noise bandwidth in bins
//!    (neighbouring bins of a windowed estimate are correlated, so there are
//!    fewer independent bins than bins). When a fit fails, the damping is
//!    the bandwidth's, corrected for the window's own width, with an
//!    uncertainty of half its value, and a warning says so.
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

/// One identified mode. The first four fields are the JSON contract
/// (`{frequency_hz, damping, damping_uncertainty, height}`); the others are
/// not serialised.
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
    /// Standard uncertainty of `frequency_hz`, Hz.
    #[serde(skip)]
    pub frequency_uncertainty_hz: f64,
    /// The damping from the half-power bandwidth alone (window smearing included).
    #[serde(skip)]
    pub half_power_damping: f64,
    /// Whether the fit converged (else `damping` is the corrected bandwidth's).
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
    /// remaining-vibrations threshold).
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

/// A local maximum that passed the rule, with its bandwidth.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    frequency: f64,
    height: f64,
    low: f64,
    high: f64,
}

impl Candidate {
    fn half_power_damping(&self) -> f64 {
        (self.high - self.low) / (2.0 * self.frequency)
    }
}

/// Where the spectrum, walking from `bin` by `step`, first falls to `level`
/// (interpolated linearly), or None if it rises above `peak` first or the
/// range `[lo, hi]` ends.
fn crossing(
    s: &Spectrum,
    bin: usize,
    step: isize,
    level: f64,
    peak: f64,
    lo: usize,
    hi: usize,
) -> Option<f64> {
    let mut i = bin;
    loop {
        let j = i.checked_add_signed(step)?;
        if j < lo || j > hi {
            return None;
        }
        let (a, b) = (s.psd[i], s.psd[j]);
        if b > peak {
            return None;
        }
        if b <= level {
            let t = if a > b { (a - level) / (a - b) } else { 0.0 };
            let (fa, fb) = (s.frequency_hz[i], s.frequency_hz[j]);
            return Some(fa + t * (fb - fa));
        }
        i = j;
    }
}

fn candidates(s: &Spectrum, lo: usize, hi: usize, threshold: f64) -> Vec<Candidate> {
    let max = s.psd[lo..=hi].iter().copied().fold(0.0, f64::max);
    (lo.max(1)..=hi.min(s.psd.len().saturating_sub(2)))
        .filter(|&k| {
            let p = &s.psd;
            p[k] > p[k - 1] && p[k] >= p[k + 1] && p[k] >= threshold * max && p[k] > 0.0
        })
        .filter_map(|k| {
            let h = s.psd[k];
            let low = crossing(s, k, -1, 0.5 * h, h, lo, hi)?;
            let high = crossing(s, k, 1, 0.5 * h, h, lo, hi)?;
            if high - low > 2.0 * MAX_HALF_POWER_DAMPING * s.frequency_hz[k] {
                return None;
            }
            let (a, b, c) = (
                s.psd[k - 1].max(1e-300).ln(),
                h.ln(),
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
            Some(Candidate {
                frequency: s.frequency_hz[k] + delta * step,
                height: h,
                low,
                high,
            })
        })
        .collect()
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
        let width = (c.high - c.low).powi(2) - kernel_width.powi(2);
        let zeta = (width.max(0.09 * (c.high - c.low).powi(2)).sqrt() / (2.0 * c.frequency))
            .clamp(0.003, 0.5);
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

/// Finds the peaks of `spectrum` and estimates each mode's frequency and
/// damping (see the module docs for the rule and the model). Never fails: a
/// spectrum without peaks gives none, and a warning.
pub fn identify(spectrum: &Spectrum, options: &IdentifyOptions) -> Identified {
    let mut warnings = Vec::new();
    let valid = spectrum.frequency_hz.len() == spectrum.psd.len()
        && spectrum.psd.iter().all(|p| p.is_finite() && *p >= 0.0)
        && spectrum.frequency_hz.windows(2).all(|w| w[1] > w[0]);
    let range =
        bin_range(spectrum, options.min_frequency_hz, options.max_frequency_hz).filter(|_| valid);
    let Some((lo, hi)) = range else {
        warnings.push(Warning::new(
            "inshape::tune::no_peak",
            format!(
                "no clear peak: the spectrum has fewer than 3 valid bins between {} and {} Hz",
                options.min_frequency_hz, options.max_frequency_hz
            ),
        ));
        return Identified {
            peaks: Vec::new(),
            warnings,
        };
    };
    let band = &spectrum.psd[lo..=hi];
    let mut sorted = band.to_vec();
    let mid = sorted.len() / 2;
    let median = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
    let found = candidates(spectrum, lo, hi, options.threshold);
    if found.is_empty() {
        warnings.push(Warning::new(
            "inshape::tune::no_peak",
            format!(
                "no clear peak: no maximum between {} and {} Hz falls to half its height on both sides",
                options.min_frequency_hz, options.max_frequency_hz
            ),
        ));
        return Identified {
            peaks: Vec::new(),
            warnings,
        };
    }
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
            let half = (FIT_HALF_WIDTH_BANDWIDTHS * (c.high - c.low)).max(6.0 * bin);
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
            let hp = c.half_power_damping();
            let peak = match &fit {
                Some(modes) => Peak {
                    frequency_hz: modes[k].0,
                    damping: modes[k].2,
                    damping_uncertainty: modes[k].3,
                    height: c.height,
                    frequency_uncertainty_hz: modes[k].1,
                    half_power_damping: hp,
                    fitted: true,
                    dataset: 0,
                },
                None => {
                    let width = ((c.high - c.low).powi(2) - kernel_width.powi(2))
                        .max(0.0)
                        .sqrt();
                    let zeta = (width / (2.0 * c.frequency)).max(1e-4);
                    warnings.push(Warning::new(
                        "inshape::tune::fit",
                        format!(
                            "the mode fit at {:.1} Hz did not converge; its damping {:.3} is the half-power bandwidth's, \
                             corrected for the window, and uncertain by about half",
                            c.frequency, zeta
                        ),
                    ));
                    Peak {
                        frequency_hz: c.frequency,
                        damping: zeta,
                        damping_uncertainty: 0.5 * zeta,
                        height: c.height,
                        frequency_uncertainty_hz: bin,
                        half_power_damping: hp,
                        fitted: false,
                        dataset: 0,
                    }
                }
            };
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
