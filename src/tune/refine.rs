//! A custom shaper of a fixed impulse count that dominates the fixed pick on
//! the nominal measures: sequential convex programming in the impulse times
//! and amplitudes, as the band path's polish refines its shapers.
//!
//! **The program.** Around the current shaper `(A, t)` (`t_0 = 0`, unit sum)
//! every residual `Q(f, z)` of eq. 1 is linearised in the amplitudes and
//! times, its clock included (the last impulse for the reference measure,
//! the centroid `c = sum A t` for `V_c`, both moving with the shaper), and so
//! are both corner offsets of the smoothing. It then minimises the
//! drift-robust `V_c` of the design spectrum ([`DesignSpectrum`], each bin
//! charged the worst over its drift window and the test dampings) subject to
//! the nominal reference vibrations and `V_c` on the user's bins (one hinge
//! sum per test damping, as the measure takes the worst) at most the fixed
//! pick's plus most of the rule's slack, and smoothing at most the fixed
//! pick's: a second-order cone per bin and damping, linear rows for the
//! rest. The bounds are elastic (slacks priced far above the objective), so
//! a start that breaks them is led back.
//!
//! **The steps.** A trust region bounds the change of every time and
//! amplitude; each step's shaper is measured exactly
//! ([`crate::tune::measures`]) and accepted only if, from a shaper that keeps
//! every bound, it keeps them too and lowers the robust `V_c` (from one that
//! does not, if it lowers the violation-weighted merit). An accepted step
//! widens the region, a rejected one shrinks it. So the result is never
//! worse than its start, and it stays within the firmware limits it is
//! given (impulse count fixed, smallest amplitude, duration).

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::firmware::limits::CustomLimits;
use crate::model::band::{Affine, ConicBuilder, SparseRow};
use crate::sensitivity::Terms;
use crate::shaper::Shaper;
use crate::solve::conic::{self, ConicSettings};
use crate::solve::Control;
use crate::tune::custom::DesignSpectrum;
use crate::tune::measures::{
    Measures, Scorer, SCORING_ACCEL, SQUARE_CORNER_VELOCITY, TEST_DAMPINGS,
};
use crate::tune::result::VIBRATION_SLACK;

/// Most linearised steps of one refinement.
const MAX_STEPS: usize = 10;
/// Share of the rule's vibration slack the refinement may use.
const SLACK_SHARE: f64 = 0.6;
/// Relative margin below the fixed pick's smoothing (the written text's
/// rounding must not undo the bound).
const SMOOTHING_MARGIN: f64 = 1e-5;
/// Price of the bounds' slacks against the robust `V_c`.
const PENALTY: f64 = 100.0;
/// The trust region on the times starts at this share of the duration.
const TRUST_TIME: f64 = 0.05;
/// The trust region on the amplitudes starts at this.
const TRUST_AMPLITUDE: f64 = 0.05;
/// The refinement stops when the trust region on the times is below this
/// share of the duration.
const MIN_TRUST: f64 = 1e-4;
/// A step is accepted when it lowers the robust `V_c` by at least this
/// share (and keeps every bound).
const MIN_GAIN: f64 = 1e-4;
/// The refinement stops after a step from a shaper that keeps every bound
/// that lowers the robust `V_c` by less than this share.
const CONVERGED: f64 = 1e-3;
/// Smallest amplitude as a multiple of the firmware's (room for rounding).
const AMPLITUDE_MARGIN: f64 = 1.5;
/// Smallest amplitude when the firmware sets none.
const MIN_AMPLITUDE: f64 = 1e-4;
/// Interior-point tolerance of the steps (each is measured exactly after).
const SOLVER_TOLERANCE: f64 = 1e-6;

/// What a refined shaper must keep: the fixed pick's nominal measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bounds {
    /// Reference vibrations at most this (fraction).
    pub vibrations: f64,
    /// `V_c` at most this (fraction).
    pub centroid: f64,
    /// Smoothing at most this, mm.
    pub smoothing_mm: f64,
}

impl Bounds {
    /// The fixed pick's measures with most of the rule's slack.
    pub(crate) fn dominating(fixed: &Measures) -> Self {
        Self {
            vibrations: fixed.vibrations + SLACK_SHARE * VIBRATION_SLACK,
            centroid: fixed.vibrations_centroid + SLACK_SHARE * VIBRATION_SLACK,
            smoothing_mm: fixed.smoothing_mm * (1.0 - SMOOTHING_MARGIN),
        }
    }

    /// How far `m` breaks the bounds (0 when it keeps them), relative.
    fn violation(&self, m: &Measures) -> f64 {
        (m.vibrations - self.vibrations).max(0.0)
            + (m.vibrations_centroid - self.centroid).max(0.0)
            + (m.smoothing_mm / self.smoothing_mm - 1.0).max(0.0)
    }
}

/// A refined shaper.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Refined {
    /// Seconds, unit sum, the first impulse at 0.
    pub shaper: Shaper,
    /// Its measures on the user's bins.
    pub measures: Measures,
    /// Its drift-robust `V_c` on the design spectrum.
    pub robust: f64,
    /// Accepted steps.
    pub steps: usize,
}

/// A shaper measured.
struct Point {
    shaper: Shaper,
    measures: Measures,
    robust: f64,
    violation: f64,
}

impl Point {
    fn new(
        shaper: Shaper,
        spec: &DesignSpectrum,
        scorer: &Scorer,
        bounds: &Bounds,
    ) -> Option<Self> {
        let measures = scorer.measure(&shaper).ok()?;
        let robust = spec.robust_centroid_vibrations(&shaper);
        let violation = bounds.violation(&measures);
        robust.is_finite().then_some(Self {
            shaper,
            measures,
            robust,
            violation,
        })
    }

    fn merit(&self) -> f64 {
        self.robust + PENALTY * self.violation
    }
}

/// Refines `start` (seconds, unit sum, within `limits` by impulse count)
/// against `bounds`; `None` when `start` cannot be measured or `limits`
/// cannot hold it. Stops early (with the best shaper so far) when `control`
/// says to.
pub(crate) fn refine(
    spec: &DesignSpectrum,
    scorer: &Scorer,
    bounds: &Bounds,
    limits: &CustomLimits,
    start: &Shaper,
    control: &Control<'_>,
) -> Option<Refined> {
    let start = start.normalized().ok()?;
    if start.len() > limits.max_impulses || start.len() < limits.min_impulses.max(2) {
        return None;
    }
    let mut current = Point::new(start, spec, scorer, bounds)?;
    let mut trust_time = TRUST_TIME;
    let mut trust_amplitude = TRUST_AMPLITUDE;
    let mut accepted = 0;
    for _ in 0..MAX_STEPS {
        if trust_time < MIN_TRUST || control.expired() {
            break;
        }
        let step = Step {
            spec,
            scorer,
            bounds,
            limits,
            trust_time,
            trust_amplitude,
        };
        let next = step
            .solve(&current.shaper)
            .and_then(|s| Point::new(s, spec, scorer, bounds));
        let better = next.filter(|n| {
            if current.violation == 0.0 {
                n.violation == 0.0 && n.robust < current.robust * (1.0 - MIN_GAIN)
            } else {
                n.merit() < current.merit() * (1.0 - MIN_GAIN)
            }
        });
        match better {
            Some(n) => {
                // A feasible step that gains little: the descent has converged.
                let converged =
                    current.violation == 0.0 && n.robust > current.robust * (1.0 - CONVERGED);
                current = n;
                accepted += 1;
                if converged {
                    break;
                }
                trust_time = (trust_time * 2.0).min(4.0 * TRUST_TIME);
                trust_amplitude = (trust_amplitude * 2.0).min(4.0 * TRUST_AMPLITUDE);
            }
            None => {
                trust_time *= 0.3;
                trust_amplitude *= 0.3;
            }
        }
    }
    Some(Refined {
        shaper: current.shaper,
        measures: current.measures,
        robust: current.robust,
        steps: accepted,
    })
}

/// One linearised step.
struct Step<'a> {
    spec: &'a DesignSpectrum,
    scorer: &'a Scorer,
    bounds: &'a Bounds,
    limits: &'a CustomLimits,
    /// Largest change of a time, as a share of the duration.
    trust_time: f64,
    /// Largest change of an amplitude.
    trust_amplitude: f64,
}

/// Where the exponential clock of a linearised residual sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Clock {
    /// At the last impulse (the reference measure).
    Last,
    /// At the centroid `sum A t` (`V_c`).
    Centroid,
}

/// The variables of a step: amplitudes `0..n`, then the times `t_1..t_{n-1}`
/// in units of `scale` seconds (`t_0 = 0`).
struct Layout {
    n: usize,
    scale: f64,
}

impl Layout {
    fn time(&self, k: usize) -> usize {
        self.n + k - 1
    }

    /// `Q(w, z)` linearised around `(a, t)` as two affine expressions (real
    /// and imaginary part) in the step's variables.
    fn residual(&self, a: &[f64], t: &[f64], w: f64, z: f64, clock: Clock) -> (Affine, Affine) {
        let n = self.n;
        let (t_ref, d_ref_d_a, d_ref_d_t): (f64, Vec<f64>, Vec<f64>) = match clock {
            Clock::Last => {
                let mut dt = vec![0.0; n];
                dt[n - 1] = 1.0;
                (t[n - 1], vec![0.0; n], dt)
            }
            Clock::Centroid => {
                let c = a.iter().zip(t).map(|(a, t)| a * t).sum();
                (c, t.to_vec(), a.to_vec())
            }
        };
        let terms = Terms::new(t, t_ref, w, z);
        let q0 = terms.moment(a, 0);
        let d_ref = terms.moment_d_reference_time(a, 0);
        let mut constant = q0;
        let (mut re, mut im): (SparseRow, SparseRow) = (Vec::new(), Vec::new());
        for k in 0..n {
            let g = terms.moment_d_amplitude(k, 0) + d_ref * d_ref_d_a[k];
            re.push((k, g.re));
            im.push((k, g.im));
            constant -= g * a[k];
            if k > 0 {
                // Per unit of the scaled time variable.
                let g: Complex64 =
                    (terms.moment_d_time(a[k], k, 0) + d_ref * d_ref_d_t[k]) * self.scale;
                re.push((self.time(k), g.re));
                im.push((self.time(k), g.im));
                constant -= g * (t[k] / self.scale);
            }
        }
        ((re, constant.re), (im, constant.im))
    }
}

/// Both corner offsets (mm) of impulses `(a, t)` (unit sum) and their
/// gradients in the step's variables, with the impulses after the centroid
/// held to those after it now.
fn offsets(layout: &Layout, a: &[f64], t: &[f64]) -> [(f64, SparseRow); 2] {
    let (acc, scv) = (SCORING_ACCEL, SQUARE_CORNER_VELOCITY);
    let n = layout.n;
    let c: f64 = a.iter().zip(t).map(|(a, t)| a * t).sum();
    let root2 = 2f64.sqrt();
    // offset_180 = a/2 (sum A t^2 - c^2).
    let o180 = 0.5
        * acc
        * a.iter()
            .zip(t)
            .map(|(a, t)| a * (t - c).powi(2))
            .sum::<f64>();
    let mut g180 = Vec::new();
    // offset_90 = sqrt2 sum_{t_i >= c} A_i g(t_i - c), g(d) = scv d + a/2 d^2.
    let after: Vec<usize> = (0..n).filter(|&i| t[i] >= c).collect();
    let g = |d: f64| scv * d + 0.5 * acc * d * d;
    let dg = |d: f64| scv + acc * d;
    let o90 = root2 * after.iter().map(|&i| a[i] * g(t[i] - c)).sum::<f64>();
    let pull: f64 = after.iter().map(|&i| a[i] * dg(t[i] - c)).sum();
    let mut g90 = Vec::new();
    for k in 0..n {
        let own = if t[k] >= c { g(t[k] - c) } else { 0.0 };
        g180.push((k, 0.5 * acc * (t[k] * t[k] - 2.0 * c * t[k])));
        g90.push((k, root2 * (own - pull * t[k])));
        if k > 0 {
            let own = if t[k] >= c { a[k] * dg(t[k] - c) } else { 0.0 };
            g180.push((layout.time(k), acc * a[k] * (t[k] - c) * layout.scale));
            g90.push((layout.time(k), root2 * (own - pull * a[k]) * layout.scale));
        }
    }
    [(o90, g90), (o180, g180)]
}

impl Step<'_> {
    /// The step's shaper, or `None` if the program could not be solved.
    fn solve(&self, shaper: &Shaper) -> Option<Shaper> {
        let (t, a) = (shaper.times(), shaper.amplitudes());
        let n = t.len();
        let duration = shaper.duration();
        let layout = Layout { n, scale: duration };
        let mut p = ConicBuilder::new(2 * n - 1);
        // Slacks of the three bounds.
        let slack = p.add_variables(3);
        for j in 0..3 {
            p.at_most(vec![(slack + j, -1.0)], 0.0);
            p.minimise(slack + j, PENALTY);
        }
        p.equal((0..n).map(|k| (k, 1.0)).collect(), 1.0);
        let smallest = (self.limits.min_amplitude * AMPLITUDE_MARGIN).max(MIN_AMPLITUDE);
        for (k, &ak) in a.iter().enumerate() {
            p.at_most(vec![(k, -1.0)], -smallest);
            p.at_most(vec![(k, 1.0)], ak + self.trust_amplitude);
            p.at_most(vec![(k, -1.0)], self.trust_amplitude - ak);
        }
        let trust = self.trust_time;
        let longest = self.limits.max_duration.min(1e3) / duration;
        let shortest = self.limits.min_duration / duration;
        for k in 1..n {
            let tk = t[k] / duration;
            p.at_most(vec![(layout.time(k), 1.0)], tk + trust);
            p.at_most(vec![(layout.time(k), -1.0)], trust - tk);
            // Gaps keep at least half their size: the order holds.
            let half = 0.5 * (t[k] - t[k - 1]) / duration;
            let mut row = vec![(layout.time(k), -1.0)];
            if k > 1 {
                row.push((layout.time(k - 1), 1.0));
            }
            p.at_most(row, -half);
        }
        p.at_most(vec![(layout.time(n - 1), 1.0)], longest * (1.0 - 1e-6));
        p.at_most(vec![(layout.time(n - 1), -1.0)], -shortest * (1.0 + 1e-6));
        // Smoothing: both linearised offsets at most the bound (+ slack).
        for (value, grad) in offsets(&layout, &a, &t) {
            let mut row: SparseRow = grad
                .iter()
                .map(|&(j, g)| (j, g / self.bounds.smoothing_mm))
                .collect();
            let at = grad
                .iter()
                .map(|&(j, g)| {
                    let x = if j < n { a[j] } else { t[j - n + 1] / duration };
                    g * x
                })
                .sum::<f64>();
            row.push((slack + 2, -1.0));
            p.at_most(row, 1.0 - (value - at) / self.bounds.smoothing_mm);
        }
        // Nominal reference vibrations and V_c on the user's bins.
        for (clock, bound, s) in [
            (Clock::Last, self.bounds.vibrations, slack),
            (Clock::Centroid, self.bounds.centroid, slack + 1),
        ] {
            for d in self.scorer.datasets() {
                let thr = d.threshold();
                let bins: Vec<(f64, f64)> = d
                    .frequency_hz()
                    .iter()
                    .zip(d.psd())
                    .filter(|(_, &p)| p > thr)
                    .map(|(&f, &p)| (f, p))
                    .collect();
                for &z in &TEST_DAMPINGS {
                    let h = p.add_variables(bins.len());
                    for (i, &(f, psd)) in bins.iter().enumerate() {
                        // h >= 0, h >= psd |Q| - thr: |Q| <= (h + thr) / psd.
                        p.at_most(vec![(h + i, -1.0)], 0.0);
                        let (re, im) = layout.residual(&a, &t, 2.0 * PI * f, z, clock);
                        p.norm_at_most((vec![(h + i, 1.0 / psd)], thr / psd), vec![re, im]);
                    }
                    let mut row: SparseRow =
                        (0..bins.len()).map(|i| (h + i, 1.0 / d.excess())).collect();
                    row.push((s, -1.0));
                    p.at_most(row, bound);
                }
            }
        }
        // The objective: the drift-robust V_c of the design spectrum.
        let tau = p.add_variables(1);
        p.minimise(tau, 1.0);
        self.spec.robust_rows(&mut p, tau, &mut |w, z| {
            layout.residual(&a, &t, w, z, Clock::Centroid)
        });
        let program = p.build();
        let settings = ConicSettings {
            tolerance: SOLVER_TOLERANCE,
            ..ConicSettings::default()
        };
        let out = conic::solve(&program, settings, Control::unlimited());
        if !out.solved() {
            return None;
        }
        let mut times = vec![0.0];
        times.extend((1..n).map(|k| out.x[layout.time(k)] * duration));
        if times.windows(2).any(|w| w[1] <= w[0]) {
            return None;
        }
        let amplitudes: Vec<f64> = out.x[..n].iter().map(|&x| x.max(smallest)).collect();
        Shaper::from_parts(&times, &amplitudes)
            .ok()?
            .normalized()
            .ok()
    }
}
