//! A custom shaper designed for the measured spectrum, as conic programs on a
//! timing grid.
//!
//! **Why it is convex.** Impulses sit on the grid `t_k = k step`, their
//! amplitudes `A_k >= 0` are the unknowns, `sum A = 1`, and the time centroid
//! is fixed, `sum A_k t_k = c`. Then the centroid-clock residual
//! `Q_c(f, z) = sum_k A_k exp(-z w (c - t_k)) exp(i w_d t_k)` is linear in `A`,
//! so `V_c(f, z) <= w_f` is a second-order cone; both corner offsets of the
//! smoothing measure are linear in `A` (the set `t_k >= c` is fixed); and the
//! hinge sum of the remaining vibrations is convex. Two programs result:
//! [`Goal::MinSmoothing`] (least smoothing with `vib_c <= r`) and
//! [`Goal::MinVibrations`] (least `vib_c` with smoothing `<= s`).
//!
//! **The program.** The spectrum is interpolated linearly to 0.2 Hz; bins
//! with `psd <= thr` cannot contribute to the hinge sum and are dropped. For
//! a frequency drift `d` (default ±3 %), a bin `f` is charged the worst
//! `V_c` over the evaluation frequencies (every [`EVALUATION_STEP_HZ`])
//! bracketing `[f (1 - d), f (1 + d)]` and over the test dampings {0.075,
//! 0.1, 0.15}: one cone per evaluation frequency and damping bounds `w_g`.
//! Neighbouring bins have the same window, so one `m_j >= w_g` (g in window
//! j) per distinct window bounds their worst case, and the linear rows
//! `psd(f) m_j - h_f <= thr`, `h_f >= 0` make `h_f` the bin's hinge term
//! (worst case over datasets: one set of `h` per dataset, sharing `w` and
//! `m`). Sharing the windows is exact and cuts the program's rows by a
//! quarter (on the shipped recording 348 bins share 137 windows, and 3143
//! rows become 2302).
//!
//! **The grid.** 0.5 ms steps (coarser if needed to keep at most
//! [`MAX_COLUMNS`] columns) up to a maximum duration of [`DURATION_PERIODS`]
//! periods of the lowest peak, at most 0.2 s (the Klipper fork's limit).
//!
//! **The centroid.** The optimum as a function of `c` can have several dips:
//! [`CENTROID_SAMPLES`] values across the grid are scanned with "least
//! `vib_c` at the fixed pick's smoothing" on the grid coarsened
//! [`SCAN_COARSENING`] times (same span, a third of the columns: the scan only
//! has to say where the dips are), then the best dips are refined by
//! Brent's search on the full grid. Every measure is invariant under a common shift of
//! the impulses and `c`, so `c` only decides how much of the grid lies
//! before and after the centroid: the scanned curve is flat wherever neither
//! end of the grid binds (measured: within 0.5 % for c from 17 % to 75 % of the
//! grid on a two-mode spectrum) and rises where one does. Every grid
//! solution's adjacent impulses are merged (amplitude-weighted time, which
//! keeps `sum A` and the centroid) and the result is certified by
//! re-evaluating it with
//! [`crate::tune::measures`] on the user's own bins.

use std::f64::consts::PI;
use std::sync::atomic::Ordering;

use crate::model::band::{Affine, ConicBuilder, ConicProgram, SparseRow};
use crate::search::bracketed_min;
use crate::sensitivity::Terms;
use crate::shaper::Shaper;
use crate::solve::band::clustered;
use crate::solve::band::ZERO_AMPLITUDE;
use crate::solve::conic::{self, ConicSettings};
use crate::solve::control::TuneStage;
use crate::solve::{Progress, RunOptions};
use crate::tune::error::TuneError;
use crate::tune::measures::{
    centroid, MeasureError, Measures, Motion, Scorer, MAX_FREQUENCY_HZ, TEST_DAMPINGS,
    THRESHOLD_DIVISOR,
};
use crate::tune::Spectrum;
use crate::Error;

/// Default frequency drift the design is robust to (±3 %).
pub const DEFAULT_DRIFT: f64 = 0.03;
/// Spacing of the interpolated design spectrum, Hz.
pub const DESIGN_STEP_HZ: f64 = 0.2;
/// Spacing of the frequencies at which `V_c` is bounded, Hz. `V_c` of a
/// shaper shorter than 0.2 s varies on a scale of 5 Hz or more, so each bin is
/// charged the worst bound over the evaluation points bracketing its drift
/// window; the dense certification afterwards is what is reported.
pub const EVALUATION_STEP_HZ: f64 = 1.0;
/// Preferred grid step, seconds.
pub const GRID_STEP_S: f64 = 0.0005;
/// Most grid columns (the step grows beyond 0.5 ms for long grids). The
/// programs' cost grows with the square of the column count (every cone row
/// is dense in the amplitudes); merging adjacent grid impulses and
/// re-solving on the merged times ([`polish`]) recovers impulse times between
/// grid points. Measured on two two-mode spectra: 48 columns give the same
/// centroid vibrations as 64 to 1 % at 0.79 of the CPU time.
pub const MAX_COLUMNS: usize = 36;
/// Longest grid in periods of the lowest peak (a 3-hump EI spans 2).
pub const DURATION_PERIODS: f64 = 2.0;
/// Longest grid, seconds (the Klipper fork refuses longer custom shapers).
pub const MAX_DURATION_S: f64 = 0.2;
/// Centroid values scanned before refining.
pub const CENTROID_SAMPLES: usize = 8;
/// The centroid scan runs on a grid with this many times fewer columns over
/// the same span. Measured on the shipped recording and spectrum: the scanned
/// curve keeps its shape (flat from 20 % to 70 % of the grid, rising at both
/// ends; within 11 % of the full grid's values) and a solve costs a third.
pub const SCAN_COARSENING: usize = 3;
/// Dips of the centroid scan that are refined.
const REFINED_DIPS: usize = 1;
/// Brent iterations per refined dip.
const REFINE_STEPS: u64 = 3;
/// Relative tolerance of the refined centroid.
const REFINE_TOLERANCE: f64 = 1e-3;
/// Interior-point tolerance: every design is certified densely afterwards,
/// so the programs need not be solved to the band path's 1e-8.
const SOLVER_TOLERANCE: f64 = 1e-7;
/// A smoothing bound no shaper on the grid reaches, mm: "least vib_c at any
/// smoothing".
const UNBOUNDED_SMOOTHING: f64 = 1e3;
/// Relative margin below the reference smoothing at which the anchor
/// program is solved.
const ANCHOR_MARGIN: f64 = 1e-3;

/// What a conic program minimises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Goal {
    /// Least smoothing subject to `vib_c <= vibrations` (fraction).
    MinSmoothing {
        /// Bound on the centroid-clock remaining vibrations.
        vibrations: f64,
    },
    /// Least `vib_c` subject to smoothing `<= smoothing_mm`.
    MinVibrations {
        /// Bound on smoothing, mm.
        smoothing_mm: f64,
    },
}

/// The deadline, cancel flag and progress callback of a design (progress as
/// the custom stage's fraction): the solvers' own run control.
pub(crate) use crate::solve::Control;

/// Stops a design that was cancelled or ran past its deadline.
pub(crate) fn check_stop(control: &Control<'_>) -> Result<(), TuneError> {
    if control.expired() {
        Err(stopped(control))
    } else {
        Ok(())
    }
}

/// Tells the caller the share of the design done.
fn report(control: &Control<'_>, fraction: f64) {
    control.report(Progress::Tune {
        stage: TuneStage::Custom,
        fraction: fraction.clamp(0.0, 1.0),
    });
}

/// One dataset on the design grid: the bins above threshold.
#[derive(Debug, Clone, PartialEq)]
struct DesignBins {
    frequency_hz: Vec<f64>,
    psd: Vec<f64>,
    threshold: f64,
    excess: f64,
    /// Index into [`DesignSpectrum::windows`] of each bin's drift window.
    window: Vec<usize>,
}

/// The spectra interpolated to 0.2 Hz, thresholded, with the evaluation
/// frequencies the drift windows need.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpectrum {
    datasets: Vec<DesignBins>,
    /// The motion of the smoothing constraints.
    motion: Motion,
    /// Evaluation frequencies, Hz (multiples of [`EVALUATION_STEP_HZ`]).
    evaluation_hz: Vec<f64>,
    /// The distinct drift windows: inclusive ranges of evaluation indices.
    windows: Vec<(usize, usize)>,
}

/// `spectrum` linearly interpolated at `j * DESIGN_STEP_HZ` for every `j`
/// inside its range and at most 200 Hz: `(j, psd)` pairs.
fn interpolated(spectrum: &Spectrum) -> Vec<(i64, f64)> {
    let (f, p) = (&spectrum.frequency_hz, &spectrum.psd);
    let (Some(&first), Some(&last)) = (f.first(), f.last()) else {
        return Vec::new();
    };
    let j0 = (first / DESIGN_STEP_HZ).ceil() as i64;
    let j1 = (last.min(MAX_FREQUENCY_HZ) / DESIGN_STEP_HZ + 1e-9).floor() as i64;
    let mut out = Vec::new();
    let mut k = 0;
    for j in j0..=j1 {
        let x = j as f64 * DESIGN_STEP_HZ;
        while k + 2 < f.len() && f[k + 1] < x {
            k += 1;
        }
        let y = if f.len() == 1 {
            p[0]
        } else {
            let t = ((x - f[k]) / (f[k + 1] - f[k])).clamp(0.0, 1.0);
            p[k] + t * (p[k + 1] - p[k])
        };
        out.push((j, y));
    }
    out
}

impl DesignSpectrum {
    /// Interpolates and thresholds every dataset (validated by `scorer`).
    pub fn new(datasets: &[Spectrum], drift: f64) -> Result<Self, Error> {
        // Validation is the scorer's: the same errors for the same input.
        Scorer::new(datasets)?;
        let grids: Vec<Vec<(i64, f64)>> = datasets.iter().map(interpolated).collect();
        let mut needed: Vec<i64> = Vec::new();
        let mut kept: Vec<Vec<(i64, f64, f64, f64)>> = Vec::new();
        for g in &grids {
            let max = g.iter().map(|x| x.1).fold(0.0, f64::max);
            if max <= 0.0 {
                return Err(MeasureError::NoEnergy.into());
            }
            // PSD in units of the threshold keeps the program well scaled.
            let thr = max / THRESHOLD_DIVISOR;
            let excess: f64 = g.iter().map(|x| (x.1 - thr).max(0.0)).sum();
            let bins: Vec<(i64, f64, f64, f64)> = g
                .iter()
                .filter(|x| x.1 > thr)
                .map(|&(j, p)| (j, p / thr, 1.0, excess / thr))
                .collect();
            for &(j, ..) in &bins {
                let (lo, hi) = window(j as f64 * DESIGN_STEP_HZ, drift);
                needed.extend(lo..=hi);
            }
            kept.push(bins);
        }
        needed.sort_unstable();
        needed.dedup();
        let index = |j: i64| needed.partition_point(|&x| x < j);
        let range = |j: i64| {
            let (lo, hi) = window(j as f64 * DESIGN_STEP_HZ, drift);
            (index(lo), index(hi))
        };
        let mut windows: Vec<(usize, usize)> =
            kept.iter().flatten().map(|&(j, ..)| range(j)).collect();
        windows.sort_unstable();
        windows.dedup();
        let datasets = kept
            .iter()
            .map(|bins| DesignBins {
                frequency_hz: bins.iter().map(|b| b.0 as f64 * DESIGN_STEP_HZ).collect(),
                psd: bins.iter().map(|b| b.1).collect(),
                threshold: bins.first().map_or(0.0, |b| b.2),
                excess: bins.first().map_or(1.0, |b| b.3),
                window: bins
                    .iter()
                    .map(|&(j, ..)| windows.partition_point(|&w| w < range(j)))
                    .collect(),
            })
            .collect();
        Ok(Self {
            datasets,
            motion: Motion::default(),
            evaluation_hz: needed
                .iter()
                .map(|&j| j as f64 * EVALUATION_STEP_HZ)
                .collect(),
            windows,
        })
    }

    /// The same design spectrum with its smoothing constraints at `motion`.
    pub fn with_motion(mut self, motion: Motion) -> Self {
        self.motion = motion;
        self
    }

    /// Number of (bin, dataset) hinge terms and of evaluation frequencies.
    pub fn size(&self) -> (usize, usize) {
        (
            self.datasets.iter().map(|d| d.psd.len()).sum(),
            self.evaluation_hz.len(),
        )
    }

    /// The design measure of a shaper without drift: the worst over datasets
    /// and dampings of the hinge-sum ratio of `V_c` on the 0.2 Hz bins above
    /// threshold. The conic programs bound this from above.
    pub fn centroid_vibrations(&self, shaper: &Shaper) -> f64 {
        let c = centroid(shaper);
        let (times, amps) = (shaper.times(), shaper.amplitudes());
        let sum = shaper.amplitude_sum();
        let mut worst = 0.0f64;
        for d in &self.datasets {
            for &z in &TEST_DAMPINGS {
                let num: f64 = d
                    .frequency_hz
                    .iter()
                    .zip(&d.psd)
                    .map(|(&f, &p)| {
                        let v = Terms::new(&times, c, 2.0 * PI * f, z)
                            .moment(&amps, 0)
                            .norm()
                            / sum;
                        (v * p - d.threshold).max(0.0)
                    })
                    .sum();
                worst = worst.max(num / d.excess);
            }
        }
        worst
    }
}

impl DesignSpectrum {
    /// The drift-robust design measure of a shaper: each bin charged the
    /// worst `V_c` over the evaluation frequencies of its drift window and
    /// the test dampings, the hinge-sum ratio, worst over datasets. The
    /// conic programs bound exactly this.
    pub fn robust_centroid_vibrations(&self, shaper: &Shaper) -> f64 {
        let c = centroid(shaper);
        let (times, amps) = (shaper.times(), shaper.amplitudes());
        let sum = shaper.amplitude_sum();
        let w: Vec<f64> = self
            .evaluation_hz
            .iter()
            .map(|&f| {
                TEST_DAMPINGS
                    .iter()
                    .map(|&z| {
                        Terms::new(&times, c, 2.0 * PI * f, z)
                            .moment(&amps, 0)
                            .norm()
                            / sum
                    })
                    .fold(0.0, f64::max)
            })
            .collect();
        let m: Vec<f64> = self
            .windows
            .iter()
            .map(|&(lo, hi)| w[lo..=hi].iter().copied().fold(0.0, f64::max))
            .collect();
        self.datasets
            .iter()
            .map(|d| {
                d.psd
                    .iter()
                    .zip(&d.window)
                    .map(|(&p, &j)| (p * m[j] - d.threshold).max(0.0))
                    .sum::<f64>()
                    / d.excess
            })
            .fold(0.0, f64::max)
    }

    /// Adds the rows that make `tau` at least the robust design measure
    /// ([`Self::robust_centroid_vibrations`]) to `p`, the centroid-clock
    /// residual at each angular frequency and damping given by `residual`
    /// as (real, imaginary) affine expressions in `p`'s variables.
    pub(crate) fn robust_rows(
        &self,
        p: &mut ConicBuilder,
        tau: usize,
        residual: &mut dyn FnMut(f64, f64) -> (Affine, Affine),
    ) {
        let w0 = p.add_variables(self.evaluation_hz.len());
        let m0 = p.add_variables(self.windows.len());
        for (gi, &f) in self.evaluation_hz.iter().enumerate() {
            for &z in &TEST_DAMPINGS {
                let (re, im) = residual(2.0 * PI * f, z);
                p.norm_at_most((vec![(w0 + gi, 1.0)], 0.0), vec![re, im]);
            }
        }
        for (j, &(lo, hi)) in self.windows.iter().enumerate() {
            for gi in lo..=hi {
                p.at_most(vec![(w0 + gi, 1.0), (m0 + j, -1.0)], 0.0);
            }
        }
        for d in &self.datasets {
            let h0 = p.add_variables(d.psd.len());
            for (i, &psd) in d.psd.iter().enumerate() {
                p.at_most(vec![(h0 + i, -1.0)], 0.0);
                p.at_most(vec![(m0 + d.window[i], psd), (h0 + i, -1.0)], d.threshold);
            }
            let mut row: SparseRow = (0..d.psd.len()).map(|i| (h0 + i, 1.0 / d.excess)).collect();
            row.push((tau, -1.0));
            p.at_most(row, 0.0);
        }
    }
}

/// Evaluation indices `[lo, hi]` (multiples of [`EVALUATION_STEP_HZ`])
/// bracketing the drift window `[f (1 - drift), f (1 + drift)]` of a bin at `f` Hz.
fn window(f: f64, drift: f64) -> (i64, i64) {
    (
        (f * (1.0 - drift) / EVALUATION_STEP_HZ + 1e-9).floor() as i64,
        (f * (1.0 + drift) / EVALUATION_STEP_HZ - 1e-9).ceil() as i64,
    )
}

/// The timing grid of a design: `0, step, ..., n step`.
#[derive(Debug, Clone, PartialEq)]
pub struct TimingGrid {
    /// Step, seconds.
    pub step_s: f64,
    /// Grid times, seconds.
    pub times: Vec<f64>,
}

impl TimingGrid {
    /// 0.5 ms steps up to [`DURATION_PERIODS`] periods of `lowest_hz` (at
    /// most [`MAX_DURATION_S`]), the step grown to keep at most
    /// [`MAX_COLUMNS`] columns. `lowest_hz` must be positive and finite.
    pub fn for_lowest_peak(lowest_hz: f64) -> Self {
        let duration = (DURATION_PERIODS / lowest_hz).min(MAX_DURATION_S);
        let step_s = GRID_STEP_S.max(duration / MAX_COLUMNS as f64);
        let n = ((duration / step_s) + 1e-9).floor().max(2.0) as usize;
        Self {
            step_s,
            times: (0..=n).map(|k| k as f64 * step_s).collect(),
        }
    }

    /// Grid end, seconds.
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// The same span with `factor` times the step (at least two steps).
    pub fn coarsened(&self, factor: usize) -> Self {
        let duration = self.duration();
        let n = ((self.times.len().saturating_sub(1)) / factor.max(1)).max(2);
        let step_s = duration / n as f64;
        Self {
            step_s,
            times: (0..=n).map(|k| k as f64 * step_s).collect(),
        }
    }
}

/// `(offset_90, offset_180)` coefficients per grid amplitude at centroid `c`
/// (with `sum A = 1`): both corner offsets are these dot products.
fn offset_rows(times: &[f64], c: f64, motion: Motion) -> (Vec<f64>, Vec<f64>) {
    let half = 0.5 * motion.accel;
    times
        .iter()
        .map(|&t| {
            let d = t - c;
            let o90 = if d >= 0.0 {
                2f64.sqrt() * (motion.scv + half * d) * d
            } else {
                0.0
            };
            (o90, half * d * d)
        })
        .unzip()
}

/// One solved program on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridSolution {
    /// The fixed centroid, seconds.
    pub centroid_s: f64,
    /// The program solved.
    pub goal: Goal,
    /// Grid times, seconds.
    pub times: Vec<f64>,
    /// Amplitude at each grid time (sum 1).
    pub amplitudes: Vec<f64>,
    /// The program's bound on the design `vib_c` (drift and dampings included).
    pub claimed_vibrations_centroid: f64,
    /// Smoothing of the grid amplitudes, mm.
    pub claimed_smoothing_mm: f64,
}

impl GridSolution {
    /// The nonzero grid impulses, shifted to start at time 0.
    pub fn grid_shaper(&self) -> Option<Shaper> {
        let (t, a): (Vec<f64>, Vec<f64>) = self
            .times
            .iter()
            .zip(&self.amplitudes)
            .filter(|(_, &a)| a > ZERO_AMPLITUDE)
            .map(|(&t, &a)| (t, a))
            .unzip();
        let start = *t.first()?;
        let t: Vec<f64> = t.iter().map(|x| x - start).collect();
        Shaper::from_parts(&t, &a).ok()?.normalized().ok()
    }

    /// [`Self::grid_shaper`] with runs of adjacent grid impulses merged into
    /// one at their amplitude-weighted time (sum and centroid unchanged).
    pub fn merged_shaper(&self, step_s: f64) -> Option<Shaper> {
        clustered(&self.grid_shaper()?, step_s)
    }
}

/// The conic program of `goal` at centroid `c` over impulses at `times`.
///
/// Variables: amplitudes (one per time), `w_g` per evaluation frequency,
/// `m_j` per drift window, `h` per dataset and bin, and the objective's
/// epigraph variable.
fn program(spec: &DesignSpectrum, times: &[f64], c: f64, goal: Goal) -> ConicProgram {
    let n = times.len();
    let w0 = n;
    let m0 = w0 + spec.evaluation_hz.len();
    let h0 = m0 + spec.windows.len();
    let hinge: usize = spec.datasets.iter().map(|d| d.psd.len()).sum();
    let tau = h0 + hinge;
    let mut p = ConicBuilder::new(tau + 1);
    p.minimise(tau, 1.0);
    // sum A = 1 and sum A (t - c) = 0.
    p.equal((0..n).map(|k| (k, 1.0)).collect(), 1.0);
    p.equal(
        times.iter().enumerate().map(|(k, &t)| (k, t - c)).collect(),
        0.0,
    );
    for k in 0..n {
        p.at_most(vec![(k, -1.0)], 0.0);
    }
    for (j, &(lo, hi)) in spec.windows.iter().enumerate() {
        for gi in lo..=hi {
            // w_g <= m_j.
            p.at_most(vec![(w0 + gi, 1.0), (m0 + j, -1.0)], 0.0);
        }
    }
    let mut h = h0;
    for d in &spec.datasets {
        for (i, &psd) in d.psd.iter().enumerate() {
            // h >= 0 and h >= psd m_j - thr.
            p.at_most(vec![(h + i, -1.0)], 0.0);
            p.at_most(vec![(m0 + d.window[i], psd), (h + i, -1.0)], d.threshold);
        }
        let sum: SparseRow = (0..d.psd.len()).map(|i| (h + i, 1.0 / d.excess)).collect();
        match goal {
            Goal::MinSmoothing { vibrations } => p.at_most(sum, vibrations),
            Goal::MinVibrations { .. } => {
                let mut row = sum;
                row.push((tau, -1.0));
                p.at_most(row, 0.0);
            }
        }
        h += d.psd.len();
    }
    let (o90, o180) = offset_rows(times, c, spec.motion);
    for o in [o90, o180] {
        let mut row: SparseRow = o.iter().enumerate().map(|(k, &v)| (k, v)).collect();
        match goal {
            Goal::MinSmoothing { .. } => {
                row.push((tau, -1.0));
                p.at_most(row, 0.0);
            }
            Goal::MinVibrations { smoothing_mm } => p.at_most(row, smoothing_mm),
        }
    }
    for (gi, &f) in spec.evaluation_hz.iter().enumerate() {
        for &z in &TEST_DAMPINGS {
            // |Q_c(f, z)| <= w_g.
            let terms = Terms::new(times, c, 2.0 * PI * f, z);
            let (re, im): (SparseRow, SparseRow) = (0..n)
                .map(|k| {
                    let e = terms.moment_d_amplitude(k, 0);
                    ((k, e.re), (k, e.im))
                })
                .unzip();
            p.norm_at_most((vec![(w0 + gi, 1.0)], 0.0), vec![(re, 0.0), (im, 0.0)]);
        }
    }
    p.build()
}

/// Solves `goal` at centroid `c`; `None` if the program is infeasible or the
/// solver fails.
pub fn solve(spec: &DesignSpectrum, grid: &TimingGrid, c: f64, goal: Goal) -> Option<GridSolution> {
    let prog = program(spec, &grid.times, c, goal);
    let settings = ConicSettings {
        tolerance: SOLVER_TOLERANCE,
        ..ConicSettings::default()
    };
    // The caller checks its deadline and cancel flag between solves.
    let out = conic::solve(&prog, settings, Control::unlimited());
    if !out.solved() {
        return None;
    }
    let n = grid.times.len();
    let amplitudes: Vec<f64> = out.x[..n].iter().map(|a| a.max(0.0)).collect();
    let mut h = n + spec.evaluation_hz.len() + spec.windows.len();
    let mut claimed = 0.0f64;
    for d in &spec.datasets {
        let s: f64 = out.x[h..h + d.psd.len()].iter().sum();
        claimed = claimed.max(s / d.excess);
        h += d.psd.len();
    }
    let (o90, o180) = offset_rows(&grid.times, c, spec.motion);
    let dot = |o: &[f64]| o.iter().zip(&amplitudes).map(|(o, a)| o * a).sum::<f64>();
    Some(GridSolution {
        centroid_s: c,
        goal,
        times: grid.times.clone(),
        claimed_vibrations_centroid: claimed,
        claimed_smoothing_mm: dot(&o90).max(dot(&o180)),
        amplitudes,
    })
}

/// `shaper` (seconds, unit sum) with its amplitudes re-solved for `goal` on
/// its own impulse times and centroid: after merging, the impulses sit
/// between grid points, and on a fixed set of times the program is the same
/// convex program with a handful of columns. `None` when the program fails.
pub fn polish(spec: &DesignSpectrum, shaper: &Shaper, goal: Goal) -> Option<Shaper> {
    let grid = TimingGrid {
        step_s: 0.0,
        times: shaper.times(),
    };
    let s = solve(spec, &grid, centroid(shaper), goal)?;
    s.grid_shaper()
}

/// The value a goal minimises, from a solution.
fn objective(s: &GridSolution) -> f64 {
    match s.goal {
        Goal::MinSmoothing { .. } => s.claimed_smoothing_mm,
        Goal::MinVibrations { .. } => s.claimed_vibrations_centroid,
    }
}

/// One certified point of the design.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignPoint {
    /// The program's solution on the grid.
    pub solution: GridSolution,
    /// The shaper (seconds, unit sum): the merged grid solution, or the grid
    /// solution itself when merging made it worse.
    pub shaper: Shaper,
    /// Its measures re-evaluated on the user's bins.
    pub measures: Measures,
}

/// The custom design: the centroid scan and the certified Pareto front.
#[derive(Debug, Clone, PartialEq)]
pub struct CustomDesign {
    /// The timing grid used.
    pub grid: TimingGrid,
    /// `(centroid s, least vib_c at the reference smoothing)` per scanned
    /// centroid, on the coarsened scan grid (infinite where the program
    /// failed).
    pub centroid_scan: Vec<(f64, f64)>,
    /// The centroid used for the front, seconds.
    pub centroid_s: f64,
    /// Certified points, by increasing smoothing bound.
    pub front: Vec<DesignPoint>,
    /// Conic programs solved.
    pub solves: usize,
}

/// Certifies a grid solution: merge, re-evaluate, keep the merged shaper
/// unless it is worse in `vib_c` or smoothing than the grid shaper.
fn certify(s: GridSolution, step_s: f64, scorer: &Scorer) -> Option<DesignPoint> {
    let grid = s.grid_shaper()?;
    let grid_measures = scorer.measure(&grid).ok()?;
    let merged = s
        .merged_shaper(step_s)
        .and_then(|m| scorer.measure(&m).ok().map(|mm| (m, mm)));
    let (shaper, measures) = match merged {
        Some((m, mm))
            if mm.vibrations_centroid <= grid_measures.vibrations_centroid * 1.001 + 1e-6
                && mm.smoothing_mm <= grid_measures.smoothing_mm * 1.001 =>
        {
            (m, mm)
        }
        _ => (grid, grid_measures),
    };
    Some(DesignPoint {
        solution: s,
        shaper,
        measures,
    })
}

/// Runs `work` over `jobs` in parallel, results in the order of `jobs`;
/// the tune's error once `control` says to stop.
pub(crate) fn parallel<J: Sync, T: Send>(
    jobs: &[J],
    control: &Control<'_>,
    work: impl Fn(&J) -> T + Sync,
) -> Result<Vec<T>, TuneError> {
    control.parallel(jobs, work).ok_or_else(|| stopped(control))
}

/// The error of a design `control` stopped.
pub(crate) fn stopped(control: &Control<'_>) -> TuneError {
    if control.cancelled() {
        TuneError::Cancelled
    } else {
        TuneError::TimedOut
    }
}

/// Designs the custom shaper against a reference (the fixed pick's
/// measures): scans the centroid with "least `vib_c` at the reference's
/// smoothing" on the coarsened grid, refines the best dips on `grid`, then traces the front of "least
/// smoothing with `vib_c <= r`" for `points` bounds `r` spaced geometrically
/// from a third of that point's `vib_c` (or just above the least `vib_c` the
/// grid allows) to three times it, plus the reference's own vibrations when
/// inside, every point certified on `scorer`'s bins; under `run`'s deadline,
/// cancel flag and progress (the custom stage's fraction).
pub fn design(
    spec: &DesignSpectrum,
    scorer: &Scorer,
    grid: &TimingGrid,
    reference: &Measures,
    points: usize,
    run: &RunOptions,
) -> Result<CustomDesign, Error> {
    design_under(spec, scorer, grid, reference, points, &run.control())
}

/// [`design`] under a tune's own run control (its deadline set when the
/// tune started).
pub(crate) fn design_under(
    spec: &DesignSpectrum,
    scorer: &Scorer,
    grid: &TimingGrid,
    reference: &Measures,
    points: usize,
    control: &Control<'_>,
) -> Result<CustomDesign, Error> {
    let total =
        (CENTROID_SAMPLES + REFINED_DIPS * (REFINE_STEPS as usize + 2) + points.max(2) + 2) as f64;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        report(control, n as f64 / total);
    };
    // Just below the reference's smoothing, so that solver tolerance and
    // merging cannot leave the anchor point above it.
    let anchor = Goal::MinVibrations {
        smoothing_mm: reference.smoothing_mm * (1.0 - ANCHOR_MARGIN),
    };
    let value_on = |g: &TimingGrid, c: f64| {
        let v = solve(spec, g, c, anchor).map_or(f64::INFINITY, |s| objective(&s));
        tick();
        v
    };
    let coarse = grid.coarsened(SCAN_COARSENING);
    let duration = grid.duration();
    let cs: Vec<f64> = (0..CENTROID_SAMPLES)
        .map(|i| duration * (0.1 + 0.8 * i as f64 / (CENTROID_SAMPLES - 1) as f64))
        .collect();
    let values = parallel(&cs, control, |&c| value_on(&coarse, c))?;
    let mut solves = cs.len();
    let centroid_scan: Vec<(f64, f64)> = cs.iter().copied().zip(values.iter().copied()).collect();
    // Local minima of the scan, best first.
    let mut dips: Vec<usize> = (0..values.len())
        .filter(|&i| {
            values[i].is_finite()
                && (i == 0 || values[i] <= values[i - 1])
                && (i + 1 == values.len() || values[i] <= values[i + 1])
        })
        .collect();
    dips.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    if dips.is_empty() {
        return Err(TuneError::NoSolution("no centroid gave a solvable program".into()).into());
    }
    // The best dips are refined in parallel on the full grid, one
    // golden-section search each.
    let mut best = (f64::NAN, f64::INFINITY);
    let chosen: Vec<usize> = dips.iter().take(REFINED_DIPS).copied().collect();
    let refine = |&i: &usize| {
        let lo = cs[i.saturating_sub(1)];
        let hi = cs[(i + 1).min(cs.len() - 1)];
        // Brent's search; once stopped every value is infinite, and the
        // stop is reported after the search.
        let value = |c: f64| {
            if control.expired() {
                f64::INFINITY
            } else {
                value_on(grid, c)
            }
        };
        bracketed_min(value, lo, hi, REFINE_TOLERANCE, REFINE_STEPS)
    };
    for found in parallel(&chosen, control, refine)? {
        check_stop(control)?;
        solves += REFINE_STEPS as usize;
        if found.1 < best.1 {
            best = found;
        }
    }
    if !best.1.is_finite() {
        return Err(TuneError::NoSolution(
            "no centroid gave a solvable program on the full grid".into(),
        )
        .into());
    }
    let c = best.0;
    // The front spans a factor 3 either side of the anchor's vib_c (the
    // design measure, drift included): below it the points trade smoothing
    // for vibration, above it vibration for smoothing. Its lower end is kept
    // above the least vib_c the grid allows at any smoothing.
    let low = best.1.max(1e-5);
    check_stop(control)?;
    let unbounded = Goal::MinVibrations {
        smoothing_mm: UNBOUNDED_SMOOTHING,
    };
    let floor = solve(spec, grid, c, unbounded).map_or(0.0, |s| objective(&s));
    solves += 1;
    let bottom = (low / 3.0).max(floor * 1.02).min(low);
    let n = points.max(2);
    let mut bounds: Vec<f64> = (0..n)
        .map(|j| bottom * (3.0 * low / bottom).powf(j as f64 / (n - 1) as f64))
        .collect();
    if reference.vibrations > bottom && reference.vibrations < 3.0 * low {
        bounds.push(reference.vibrations);
    }
    bounds.sort_by(f64::total_cmp);
    // The front's points and the anchor point itself (least vib_c at the
    // reference smoothing), solved together.
    let goals: Vec<Goal> = bounds
        .iter()
        .map(|&r| Goal::MinSmoothing { vibrations: r })
        .chain([anchor])
        .collect();
    let front_point = |&goal: &Goal| {
        let s = solve(spec, grid, c, goal);
        tick();
        s.and_then(|s| certify(s, grid.step_s, scorer))
    };
    let mut front: Vec<DesignPoint> = parallel(&goals, control, front_point)?
        .into_iter()
        .flatten()
        .collect();
    solves += goals.len();
    front.sort_by(|a, b| a.measures.smoothing_mm.total_cmp(&b.measures.smoothing_mm));
    report(control, 1.0);
    Ok(CustomDesign {
        grid: grid.clone(),
        centroid_scan,
        centroid_s: c,
        front,
        solves,
    })
}
