//! The power spectrum of a recording, computed as the 3D-printer field's
//! reference workflow computes it, so that numbers compare:
//!
//! - sample rate `fs = N / (t_last - t_first)` ([`Recording::sample_rate`]);
//! - Welch's method with segments of `M = 1 << bit_length(int(fs / 2) - 1)`
//!   samples (the power of two at or above half a second: 2048 at 3200 Hz),
//!   a Kaiser window of `beta = 6` (the symmetric form, `w[n] = I0(beta
//!   sqrt(1 - (2n / (M - 1) - 1)^2)) / I0(beta)`), 50 % overlap, each
//!   segment's mean removed;
//! - each periodogram `|FFT(w (x - mean))|^2 / (fs sum w^2)`, one-sided (bins
//!   other than 0 and Nyquist doubled), averaged over segments;
//! - `psd_xyz = psd_x + psd_y + psd_z`;
//! - then the resonance test's normalisation ([`normalise`]): its excitation
//!   grows with frequency, so `psd /= f + 0.1`, and below 10 Hz additionally
//!   `psd *= exp(1 - (10 / (f + 0.1))^2)`.
//!
//! Recordings with gaps ([`crate::tune::input::Gap`]) are split into the runs
//! between the gaps, and segments are taken inside runs only (the reference
//! stitches the runs together, which puts a jump into the segments that
//! straddle a gap and, through its `fs`, shifts every frequency by the share
//! of time lost).

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use realfft::{RealFftPlanner, RealToComplex};

use super::input::{InputErrorCode, Recording, TuneInputError};
use super::Spectrum;
use crate::Error;

/// The Kaiser window's shape parameter.
pub const KAISER_BETA: f64 = 6.0;
/// The segment length is the power of two at or above this many seconds of samples.
pub const SEGMENT_SECONDS: f64 = 0.5;

/// Welch segment length for sample rate `fs`: `1 << bit_length(int(fs / 2) - 1)`
/// (2048 at 3200 Hz, 256 at 400 Hz, 4096 at 6400 Hz).
pub fn segment_length(fs: f64) -> usize {
    let half = (fs * SEGMENT_SECONDS).clamp(0.0, 1e15) as u64;
    let bits = 64 - half.saturating_sub(1).leading_zeros();
    1usize << bits
}

/// The modified Bessel function of the first kind of order 0, by its power
/// series `I0(x) = sum_k ((x / 2)^k / k!)^2` (all terms positive, so it is
/// summed to full precision; about 30 terms for `x = 6`).
pub fn bessel_i0(x: f64) -> f64 {
    let q = 0.25 * x * x;
    let (mut term, mut sum, mut k) = (1.0, 1.0, 1.0);
    while term > sum * 1e-17 {
        term *= q / (k * k);
        sum += term;
        k += 1.0;
    }
    sum
}

/// The symmetric Kaiser window of length `m` and shape `beta`:
/// `w[n] = I0(beta sqrt(1 - (2n / (m - 1) - 1)^2)) / I0(beta)`.
pub fn kaiser(m: usize, beta: f64) -> Vec<f64> {
    if m == 1 {
        return vec![1.0];
    }
    let norm = bessel_i0(beta);
    (0..m)
        .map(|n| {
            let r = 2.0 * n as f64 / (m - 1) as f64 - 1.0;
            bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / norm
        })
        .collect()
}

/// Welch's method for one sample rate and segment length (a planned FFT and
/// the window, reusable across channels).
pub struct Welch {
    fs: f64,
    window: Vec<f64>,
    scale: f64,
    fft: Arc<dyn RealToComplex<f64>>,
}

impl fmt::Debug for Welch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Welch")
            .field("fs", &self.fs)
            .field("segment_length", &self.window.len())
            .finish()
    }
}

impl Welch {
    /// Welch's method at sample rate `fs` with segments of `m` samples
    /// (rounded up to an even number, at least 2) and the Kaiser window of
    /// [`KAISER_BETA`].
    pub fn new(fs: f64, m: usize) -> Self {
        let m = (m.max(2) + 1) & !1;
        let window = kaiser(m, KAISER_BETA);
        let scale = 1.0 / (fs * window.iter().map(|w| w * w).sum::<f64>());
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(m);
        Self {
            fs,
            window,
            scale,
            fft,
        }
    }

    /// The reference's choice for `fs`: segments of [`segment_length`].
    pub fn for_sample_rate(fs: f64) -> Self {
        Self::new(fs, segment_length(fs))
    }

    /// Segment length.
    pub fn segment_length(&self) -> usize {
        self.window.len()
    }

    /// Bin frequencies `k fs / M`, `k = 0..=M/2`.
    pub fn frequencies(&self) -> Vec<f64> {
        let m = self.window.len();
        (0..=m / 2).map(|k| k as f64 * self.fs / m as f64).collect()
    }

    /// Number of segments in `n` samples: `floor((n - M) / (M / 2)) + 1`, 0 if `n < M`.
    pub fn segments(&self, n: usize) -> usize {
        let m = self.window.len();
        if n < m {
            0
        } else {
            (n - m) / (m / 2) + 1
        }
    }

    /// Adds the one-sided periodogram of every segment of `samples` to `sum`
    /// (length `M/2 + 1`); returns the number of segments.
    pub fn accumulate(&self, samples: &[f64], sum: &mut [f64]) -> usize {
        let m = self.window.len();
        let mut input = self.fft.make_input_vec();
        let mut output = self.fft.make_output_vec();
        let mut scratch = self.fft.make_scratch_vec();
        let count = self.segments(samples.len());
        for s in 0..count {
            let segment = &samples[s * (m / 2)..s * (m / 2) + m];
            let mean = segment.iter().sum::<f64>() / m as f64;
            for ((x, &v), &w) in input.iter_mut().zip(segment).zip(&self.window) {
                *x = w * (v - mean);
            }
            self.fft
                .process_with_scratch(&mut input, &mut output, &mut scratch)
                .expect("the buffers come from the plan");
            let last = output.len() - 1;
            for (k, (acc, c)) in sum.iter_mut().zip(&output).enumerate() {
                let one_sided = if k == 0 || k == last { 1.0 } else { 2.0 };
                *acc += one_sided * self.scale * c.norm_sqr();
            }
        }
        count
    }

    /// The Welch PSD over all segments of all `runs` (segments never cross
    /// from one run into the next), or None if no run holds a segment.
    pub fn psd(&self, runs: &[&[f64]]) -> Option<Vec<f64>> {
        let mut sum = vec![0.0; self.window.len() / 2 + 1];
        let count: usize = runs.iter().map(|r| self.accumulate(r, &mut sum)).sum();
        (count > 0).then(|| {
            let inv = 1.0 / count as f64;
            sum.iter().map(|s| s * inv).collect()
        })
    }
}

/// The Welch PSD of one gap-free signal sampled at `fs`, with the reference's
/// segment length; None if the signal is shorter than one segment.
pub fn welch_psd(samples: &[f64], fs: f64) -> Option<Spectrum> {
    let welch = Welch::for_sample_rate(fs);
    welch.psd(&[samples]).map(|psd| Spectrum {
        frequency_hz: welch.frequencies(),
        psd,
    })
}

/// The resonance test's normalisation factor at `f` Hz:
/// `1 / (f + 0.1)`, times `exp(1 - (10 / (f + 0.1))^2)` below 10 Hz.
pub fn normalisation(f: f64) -> f64 {
    let g = f + 0.1;
    let base = 1.0 / g;
    if f < 10.0 {
        base * (1.0 - (10.0 / g) * (10.0 / g)).exp()
    } else {
        base
    }
}

/// Applies the resonance test's normalisation ([`normalisation`]) to a raw PSD.
pub fn normalise(spectrum: &Spectrum) -> Spectrum {
    Spectrum {
        frequency_hz: spectrum.frequency_hz.clone(),
        psd: spectrum
            .frequency_hz
            .iter()
            .zip(&spectrum.psd)
            .map(|(&f, &p)| p * normalisation(f))
            .collect(),
    }
}

/// Which PSD of a three-axis measurement is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PsdChoice {
    /// `psd_x`.
    X,
    /// `psd_y`.
    Y,
    /// `psd_z`.
    Z,
    /// `psd_xyz = psd_x + psd_y + psd_z`, the reference workflow's choice (default).
    #[default]
    Xyz,
}

impl PsdChoice {
    /// `x`, `y`, `z` or `xyz`.
    pub fn name(self) -> &'static str {
        match self {
            PsdChoice::X => "x",
            PsdChoice::Y => "y",
            PsdChoice::Z => "z",
            PsdChoice::Xyz => "xyz",
        }
    }

    /// Position among `psd_x, psd_y, psd_z, psd_xyz`.
    pub fn index(self) -> usize {
        match self {
            PsdChoice::X => 0,
            PsdChoice::Y => 1,
            PsdChoice::Z => 2,
            PsdChoice::Xyz => 3,
        }
    }
}

impl fmt::Display for PsdChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PsdChoice {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "x" => Ok(PsdChoice::X),
            "y" => Ok(PsdChoice::Y),
            "z" => Ok(PsdChoice::Z),
            "xyz" => Ok(PsdChoice::Xyz),
            other => Err(TuneInputError::new(
                InputErrorCode::Columns,
                None,
                format!("expected the PSD `x`, `y`, `z` or `xyz`, found `{other}`"),
                "use `psd` = xyz (the sum of the three axes, the default) or one axis",
            )
            .into()),
        }
    }
}

/// The raw (unnormalised) Welch PSDs of a recording's channels.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSpectrum {
    /// The sample rate used, Hz ([`Recording::sample_rate`]).
    pub sample_rate: f64,
    /// Welch segment length, samples.
    pub segment_length: usize,
    /// Segments averaged.
    pub segments: usize,
    /// Bin frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// One raw PSD per channel of the recording, in its order.
    pub channels: Vec<Vec<f64>>,
}

impl RecordingSpectrum {
    /// The Welch PSDs of every channel of `recording`, over the runs between
    /// its gaps. Fails if no run is as long as one segment.
    pub fn of(recording: &Recording) -> Result<Self, Error> {
        let fs = recording.sample_rate();
        let welch = Welch::for_sample_rate(fs);
        let runs = recording.runs();
        let longest = runs.iter().map(|r| r.len()).max().unwrap_or(0);
        let segments: usize = runs.iter().map(|r| welch.segments(r.len())).sum();
        if segments == 0 {
            let m = welch.segment_length();
            return Err(TuneInputError::new(
                InputErrorCode::TooShort,
                Some(&recording.source),
                format!(
                    "expected at least {m} samples ({:.2} s) without a gap, found {longest}",
                    m as f64 / fs
                ),
                "record for longer: the resonance test takes about 130 s",
            )
            .into());
        }
        let channels = recording
            .channels
            .iter()
            .map(|c| {
                let pieces: Vec<&[f64]> = runs.iter().map(|r| &c.values[r.clone()]).collect();
                welch.psd(&pieces).unwrap_or_default()
            })
            .collect();
        Ok(Self {
            sample_rate: fs,
            segment_length: welch.segment_length(),
            segments,
            frequency_hz: welch.frequencies(),
            channels,
        })
    }

    /// The raw PSD `choice` picks: one channel, or the sum of all three for
    /// `xyz`. A single-channel (generic) recording has only its channel,
    /// whatever the choice.
    pub fn raw(&self, choice: PsdChoice) -> Spectrum {
        let psd = match (self.channels.as_slice(), choice) {
            ([only], _) => only.clone(),
            (all, PsdChoice::Xyz) => (0..self.frequency_hz.len())
                .map(|k| all.iter().map(|c| c[k]).sum())
                .collect(),
            (all, c) => all.get(c.index()).cloned().unwrap_or_default(),
        };
        Spectrum {
            frequency_hz: self.frequency_hz.clone(),
            psd,
        }
    }

    /// [`raw`](Self::raw) after the resonance test's [`normalise`]: the scored spectrum.
    pub fn normalised(&self, choice: PsdChoice) -> Spectrum {
        normalise(&self.raw(choice))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn segment_lengths_of_the_reference() {
        // 1 << bit_length(int(fs * 0.5) - 1), evaluated by hand.
        assert_eq!(segment_length(3200.0), 2048);
        assert_eq!(segment_length(400.0), 256);
        assert_eq!(segment_length(6400.0), 4096);
        assert_eq!(segment_length(1600.0), 1024);
        assert_eq!(segment_length(3199.9), 2048);
        assert_eq!(segment_length(2050.0), 2048);
        assert_eq!(segment_length(2048.0), 1024);
    }

    #[test]
    fn bessel_i0_matches_published_values() {
        // Abramowitz & Stegun, table 9.8: I0(1) = 1.266065878, I0(6) = 67.23440698.
        assert_abs_diff_eq!(bessel_i0(0.0), 1.0, epsilon = 1e-16);
        assert_abs_diff_eq!(bessel_i0(1.0), 1.266_065_877_752_008, epsilon = 1e-14);
        assert_abs_diff_eq!(bessel_i0(6.0), 67.234_406_976_478_1, epsilon = 1e-10);
    }

    #[test]
    fn kaiser_is_symmetric_with_unit_peak() {
        let w = kaiser(9, 6.0);
        assert_abs_diff_eq!(w[4], 1.0, epsilon = 1e-15);
        assert_abs_diff_eq!(w[0], 1.0 / bessel_i0(6.0), epsilon = 1e-15);
        for k in 0..9 {
            assert_abs_diff_eq!(w[k], w[8 - k], epsilon = 1e-15);
        }
    }

    #[test]
    fn normalisation_formula() {
        // psd / (f + 0.1), times exp(1 - (10 / (f + 0.1))^2) below 10 Hz.
        assert_abs_diff_eq!(normalisation(50.0), 1.0 / 50.1, epsilon = 1e-15);
        let f = 5.0;
        let expected = (1.0 - (10.0_f64 / 5.1).powi(2)).exp() / 5.1;
        assert_abs_diff_eq!(normalisation(f), expected, epsilon = 1e-15);
        assert!(
            (normalisation(9.9) - (1.0 - (10.0_f64 / 10.0).powi(2)).exp() / 10.0).abs() < 1e-15
        );
    }
}
