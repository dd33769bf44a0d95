//! Continuous-time polish: after the grid optimum, the impulse times leave
//! the grid.
//!
//! Sequential quadratic programming in (amplitudes, times) with a trust
//! region on the times: each step solves [`ShiftProgram`] (the band cones
//! linearised around the current shaper, minimising the last impulse's time
//! plus the curvature of the Lagrangian, [`lagrangian_curvature`], with the
//! multipliers of the last step the trust region did not cut), over the
//! near-active samples only (the dense maxima and the samples within
//! [`ACTIVE_LEVEL`] of their limit). A step that overshoots the limit a
//! little gets second-order corrections (the program again from where it
//! landed, asking for the limit without shortening), after projections
//! onto the limit (one small linear solve each, [`Search::projected`],
//! guided by the maxima followed locally, [`Search::followed`]);
//! failing those, the minimax amplitudes over its times are re-solved
//! ([`PeakProgram`]). A
//! step is accepted only if the result passes the certificate's dense
//! evaluation and is shorter. A rejected step shrinks the trust region, an
//! accepted one widens it, to at most half the smallest trust region
//! rejected so far (growing back into a region whose model failed costs a
//! rejected step each time); that bound doubles after [`REGROW`] steps in
//! a row accepted at it (the path has moved on from the rejection). Once a
//! step at the search's margin promises less than [`MARGIN_GAIN`], the
//! model moves to [`STEP_MARGIN`] below the
//! limit; the polish stops at the optimum for that (in the widest trust
//! region allowed), when the trust region is below [`MIN_TRUST`], or after
//! [`MAX_STEPS`] steps. Last, up to [`SQUEEZES`] shortenings along the
//! flat valley of the duration, each the last time shortened and the rest
//! projected onto [`SQUEEZE_MARGIN`] below the limit, kept if the dense
//! evaluation passes.

use super::amplitudes::{respects, shaper_from};
use super::sampling::Evaluation;
use super::{initial_dampings, same_sample};
use super::{Candidate, Dense, Search, MARGIN, MAX_NEW_SAMPLES, NEAR, PIN, SAME_SAMPLE};

use crate::model::band::{lagrangian_curvature, PeakProgram, Sample, ShiftProgram};
use crate::residual::vibration_gradient;
use crate::shaper::Shaper;
use crate::solve::conic::ConicOutcome;
use crate::solve::SolveError;

/// Most linearised steps of one polish.
const MAX_STEPS: usize = 60;
/// The polish stops when the trust region on the times is below this
/// (reference periods).
const MIN_TRUST: f64 = 1e-6;
/// Smallest gain, relative to the duration, a step must promise to be
/// tried (the goal is grid independence to 0.1 %).
const MIN_GAIN: f64 = 1e-8;
/// Gain, relative to the duration, below which the steps at the search's
/// [`MARGIN`] end and the model moves to [`STEP_MARGIN`]: converging at
/// the first margin only to leave it costs steps and gains nothing.
const MARGIN_GAIN: f64 = 1e-6;
/// Sample refinement rounds of one restoration.
const RESTORE_ROUNDS: usize = 4;
/// Evenly spaced frequency samples per band per unit of (band width x
/// duration) in the linearised programs (at least [`MIN_SPREAD`]).
const SPREAD_PER_FEATURE: f64 = 12.0;
/// Fewest evenly spaced frequency samples per band and damping sample.
const MIN_SPREAD: usize = 16;
/// A step whose gain is below this fraction of the trust region was not cut
/// by it: its duals are the Lagrangian's multipliers.
const CUT: f64 = 0.99;
/// A step over the limit by at most this (relative) gets second-order
/// corrections before the amplitudes are re-solved.
const CORRECTABLE: f64 = 0.01;
/// Samples below this fraction of their limit at the current shaper are
/// left out of the linearised programs (the dense maxima down to
/// [`MAXIMA_LEVEL`] are in): a step is small, and the dense evaluation adds
/// any maximum it raises.
const ACTIVE_LEVEL: f64 = 0.97;
/// Dense maxima below this fraction of their limit are left out of the
/// linearised programs: far from the limit, a cone only makes the program
/// larger (a damping band has a maximum or an edge at each of its damping
/// samples, most of them well below the limit).
const MAXIMA_LEVEL: f64 = 0.9;
/// Relative margin below the limit that the last steps aim at in their
/// model (the first ones aim at the search's [`MARGIN`]): the dense
/// evaluation decides. Smaller than the polish's own wander between
/// stopping points (about 1e-8 of the duration), so the designs end
/// closer to the limit, i.e. shorter, whatever the path.
const STEP_MARGIN: f64 = 1e-8;
/// An amplitude (or unity partial sum) this close to its bound is on it.
const HELD: f64 = 1e-9;
/// The weight of the last time's change in a projection onto the limit,
/// against the other times': it lengthens the shaper only where the others
/// would have to move far.
const LAST_TIME_SCALE: f64 = 0.1;
/// The first shortening of the polish's last stage, relative to the
/// duration: each passing one doubles, each failing one halves.
const SQUEEZE: f64 = 1e-8;
/// The margin below the limit the last stage's shortenings aim at (below
/// [`STEP_MARGIN`]: the dense evaluation decides).
const SQUEEZE_MARGIN: f64 = 1e-9;
/// Shortenings tried in the polish's last stage.
const SQUEEZES: usize = 4;
/// Steps accepted in a row at the widest trust region allowed after which
/// it doubles.
const REGROW: usize = 6;
/// Most projections onto the limit of one step.
const PROJECTIONS: usize = 8;
/// Most second-order corrections of one step.
const CORRECTIONS: usize = 3;

/// Singular values of a projection's rows below this fraction of the
/// largest count as zero.
const RANK_TOLERANCE: f64 = 1e-10;
/// A projection's solution meets its rows to this fraction of their
/// largest right-hand side, or the rows are inconsistent.
const ROW_TOLERANCE: f64 = 1e-6;

/// What a projection onto the limit does with the last time (the duration).
#[derive(Debug, Clone, Copy, PartialEq)]
enum LastTime {
    /// It stays.
    Kept,
    /// It moves freely, at [`LAST_TIME_SCALE`] of the others' weight (a
    /// move later is still a shorter step when the step shortened more).
    Free,
    /// It moves earlier by exactly this (reference periods).
    Shortened(f64),
}

/// The times and amplitudes of a linearised step, and each sample's conic
/// dual in its program.
type Shifted = (Vec<f64>, Vec<f64>, Vec<(Sample, [f64; 3])>);

impl Search<'_> {
    /// The polished `start` (minimum duration on a `step` grid): never
    /// longer, always passing the certificate's evaluation. Runs until the
    /// deadline at most, then returns the best shaper so far.
    pub(super) fn polish(&mut self, start: Candidate) -> Result<Candidate, SolveError> {
        let mut dense = self.dense(&start.shaper, Evaluation::Certificate);
        let mut current = start;
        let mut trust = self.problem.step;
        // Half the smallest rejected trust region: the widest one tried again.
        let mut widest = self.problem.step;
        // Steps accepted in a row at the widest trust region: after
        // [`REGROW`] of them the widest doubles (a rejection far back along
        // the path says little about the model here).
        let mut at_widest = 0;
        let mut steps = 0;
        let mut samples = self.polish_samples(&current.shaper, &dense);
        // The model's margin below the limit: the search's first, then,
        // from that optimum, a step closer (a small move, so a small
        // second-order error).
        let mut margin = MARGIN;
        // The duals of the last program whose step the trust region did not
        // cut: the Lagrangian's multipliers (none before the first step).
        let mut duals: Vec<(Sample, [f64; 3])> = Vec::new();
        while steps < MAX_STEPS && trust >= MIN_TRUST && !self.control.expired() {
            steps += 1;
            let times = current.shaper.times();
            let amplitudes = current.shaper.amplitudes();
            let curvature = lagrangian_curvature(self.problem, &times, &amplitudes, &duals);
            let cap = self
                .sampled_peak(&current.shaper, &samples)
                .max(1.0 - margin);
            let Some((times, amplitudes, step_duals)) =
                self.shift(&current.shaper, &samples, trust, &curvature, cap, None)?
            else {
                break;
            };
            let gain = current.shaper.duration() - times.last().copied().unwrap_or(0.0);
            if gain < CUT * trust {
                duals = step_duals;
            }
            let least = if margin == STEP_MARGIN {
                MIN_GAIN
            } else {
                MARGIN_GAIN
            };
            if gain < least * current.shaper.duration() {
                // No shorter shaper in the model: a local optimum, unless a
                // wider trust region finds one (the valley of the duration
                // is flat: its gain grows with the square of the move).
                if trust < widest {
                    trust = widest;
                    continue;
                }
                if margin == STEP_MARGIN {
                    break;
                }
                margin = STEP_MARGIN;
                continue;
            }
            let step = self.accept(
                &times,
                &amplitudes,
                &samples,
                trust,
                &curvature,
                (margin, cap),
            )?;
            match step {
                Some((c, d)) if c.shaper.duration() < current.shaper.duration() => {
                    current = c;
                    dense = d;
                    samples = self.polish_samples(&current.shaper, &dense);
                    at_widest = if trust >= widest { at_widest + 1 } else { 0 };
                    if at_widest == REGROW {
                        widest = (2.0 * widest).min(self.problem.step);
                        at_widest = 0;
                    }
                    trust = (2.0 * trust).min(widest);
                }
                _ => {
                    at_widest = 0;
                    widest = widest.min(0.5 * trust);
                    trust *= 0.25;
                }
            }
        }
        self.report.polish_steps += steps;
        // The valley of the duration is flat near its optimum: shorten along
        // it by projections onto the limit while they pass.
        let mut shorten = SQUEEZE * current.shaper.duration();
        for _ in 0..SQUEEZES {
            if self.control.expired() {
                break;
            }
            let Some(next) = self.projected(
                &current.shaper,
                &dense.maxima,
                1.0 - SQUEEZE_MARGIN,
                trust.max(MIN_TRUST),
                LastTime::Shortened(shorten),
            ) else {
                break;
            };
            let d = self.dense(&next, Evaluation::Certificate);
            if d.peak <= 1.0 && next.duration() < current.shaper.duration() {
                current = Candidate {
                    peak: d.peak,
                    sampled: d.peak,
                    shaper: next,
                };
                dense = d;
                shorten *= 2.0;
            } else {
                shorten *= 0.5;
            }
        }

        Ok(current)
    }

    /// The shaper a step to `times` and `amplitudes` yields, with its dense
    /// evaluation: the step's own shaper when it passes; when it exceeds the
    /// limit by a little (the model's error), up to [`PROJECTIONS`]
    /// projections onto the step's `cap` ([`Search::projected`], the last
    /// time kept, or moved if keeping it does not lower the peak), each
    /// taken while it lowers the peak, then up to [`CORRECTIONS`]
    /// second-order corrections, each the step's program again from the
    /// point reached, not shorter, asking for the limit itself; otherwise,
    /// or if they fail, the exact minimax amplitudes over its times
    /// (`margin` and `cap` the step's own). After a projection the peak is
    /// that of the point's dense maxima followed to it
    /// ([`Search::followed`]; a projection moves them little), so the dense
    /// evaluation runs once the followed peak is under the limit (or out of
    /// reach) rather than after every projection; it alone accepts.
    fn accept(
        &mut self,
        times: &[f64],
        amplitudes: &[f64],
        samples: &[Sample],
        trust: f64,
        curvature: &[f64],
        (margin, cap): (f64, f64),
    ) -> Result<Option<(Candidate, Dense)>, SolveError> {
        let Some(shaper) = shaper_from(self.problem.amplitudes, times, amplitudes) else {
            return Ok(None);
        };
        let passing = |shaper: Shaper, dense: Dense| {
            let candidate = Candidate {
                peak: dense.peak,
                sampled: dense.peak,
                shaper,
            };
            (candidate, dense)
        };
        let mut point = shaper;
        let mut dense = self.dense(&point, Evaluation::Certificate);
        // Whether `dense` is only the maxima of the point before followed to
        // `point` ([`Search::followed`]): a projection's guide, evaluated in
        // full before anything is decided on it.
        let mut followed = false;
        let mut at = samples.to_vec();
        let (mut projections, mut corrections) = (0, 0);
        loop {
            let done_projecting = projections == PROJECTIONS;
            if followed && (dense.peak <= 1.0 || dense.peak > 1.0 + CORRECTABLE || done_projecting)
            {
                dense = self.dense(&point, Evaluation::Certificate);
                followed = false;
            }
            if dense.peak <= 1.0 {
                return Ok(Some(passing(point, dense)));
            }
            if dense.peak > 1.0 + CORRECTABLE {
                break;
            }
            if projections < PROJECTIONS {
                projections += 1;
                // The last time kept first; moving it (at a tenth of the
                // others' weight) only if that does not lower the peak.
                let mut better = None;
                for last in [LastTime::Kept, LastTime::Free] {
                    let Some(next) = self.projected(&point, &dense.maxima, cap, trust, last) else {
                        continue;
                    };
                    let (projected, guide) = match self.followed(&next, &dense.maxima) {
                        Some(d) => (d, true),
                        None => (self.dense(&next, Evaluation::Certificate), false),
                    };
                    if projected.peak < dense.peak {
                        better = Some((next, projected, guide));
                        break;
                    }
                }
                if let Some(b) = better {
                    (point, dense, followed) = b;
                    continue;
                }
                projections = PROJECTIONS;
                if followed {
                    continue;
                }
            }
            if corrections == CORRECTIONS {
                break;
            }
            corrections += 1;
            for &(s, v) in &dense.maxima {
                if v > 1.0 - MARGIN && !at.iter().any(|o| same_sample(o, &s, NEAR)) {
                    at.push(s);
                }
            }
            let floor = Some(point.duration());
            let Some((t, a, _)) = self.shift(&point, &at, trust, curvature, 1.0 - margin, floor)?
            else {
                break;
            };
            let Some(next) = shaper_from(self.problem.amplitudes, &t, &a) else {
                break;
            };
            point = next;
            dense = self.dense(&point, Evaluation::Certificate);
        }
        self.restore(times, samples.to_vec())
    }

    /// The samples of the linearised programs: every dense maximum of
    /// `shaper` (all damping samples) from [`MAXIMA_LEVEL`] of its limit up,
    /// and, from [`ACTIVE_LEVEL`] up, the search's own and evenly spaced
    /// frequencies at the first damping samples; none within [`NEAR`] of
    /// another (near-duplicate cones trouble the solver).
    fn polish_samples(&self, shaper: &Shaper, dense: &Dense) -> Vec<Sample> {
        let mut out: Vec<Sample> = Vec::new();
        for &(s, v) in &dense.maxima {
            if v >= MAXIMA_LEVEL && !out.iter().any(|o| same_sample(o, &s, NEAR)) {
                out.push(s);
            }
        }
        let mut add = |s: Sample| {
            let near = out.iter().any(|o| same_sample(o, &s, NEAR));
            let band = &self.problem.bands[s.band];
            let active = crate::sensitivity::vibration(shaper, band.angular(s.ratio), s.damping)
                >= ACTIVE_LEVEL * band.limit;
            if !near && active {
                out.push(s);
            }
        };
        for &s in &self.samples {
            add(s);
        }
        for (b, band) in self.problem.bands.iter().enumerate() {
            let features = (band.high - band.low) * band.mode_ratio * shaper.duration();
            let count = ((SPREAD_PER_FEATURE * features).ceil() as usize).max(MIN_SPREAD);
            for damping in initial_dampings(&band.dampings) {
                for ratio in crate::sensitivity::grid(band.low, band.high, count) {
                    add(Sample {
                        band: b,
                        ratio,
                        damping,
                    });
                }
            }
        }
        out
    }

    /// The times and amplitudes of the second-order step from `shaper`
    /// within `trust` (objective curvature `curvature`, the last time at
    /// least `floor`), each sample's `V / limit` at most `cap` in the model
    /// (the current peak on the samples or more makes the zero step
    /// feasible), with the samples' duals; `None` if the program could not
    /// be solved.
    fn shift(
        &mut self,
        shaper: &Shaper,
        samples: &[Sample],
        trust: f64,
        curvature: &[f64],
        cap: f64,
        floor: Option<f64>,
    ) -> Result<Option<Shifted>, SolveError> {
        let (times, amplitudes) = (shaper.times(), shaper.amplitudes());
        let m = times.len();
        if m < 2 {
            return Ok(None);
        }
        let fastest = self.fastest();
        let program = ShiftProgram {
            times: &times,
            amplitudes: &amplitudes,
            rule: self.problem.amplitudes,
            trust,
            amplitude_trust: fastest * trust,
            cap,
            curvature: Some(curvature),
            floor,
        }
        .program(self.problem, samples);
        let Some(ConicOutcome { x, z, .. }) = self.solve_conic(&program, m, samples.len())? else {
            return Ok(None);
        };
        // The sample cones are the program's last rows.
        let first = z.len() - 3 * samples.len();
        let duals = samples
            .iter()
            .enumerate()
            .map(|(j, &s)| {
                (
                    s,
                    [z[first + 3 * j], z[first + 3 * j + 1], z[first + 3 * j + 2]],
                )
            })
            .collect();
        let mut shifted = vec![0.0];
        shifted.extend_from_slice(&x[m..2 * m - 1]);
        // The solver's last 1e-9 may disorder nearly equal times.
        if shifted.windows(2).any(|w| w[1] <= w[0]) {
            return Ok(None);
        }
        Ok(Some((shifted, x[..m].to_vec(), duals)))
    }

    /// The highest band frequency (rad per reference period): the scale of
    /// an amplitude against a time in the trust region.
    fn fastest(&self) -> f64 {
        self.problem
            .bands
            .iter()
            .map(|b| b.angular(b.high))
            .fold(0.0, f64::max)
    }

    /// The least change of `shaper` that puts each of its dense `maxima`
    /// above `target` (and any the change would lift above it) on `target`
    /// in the linear model of eq. 1, keeping the unit sum and the amplitude
    /// bounds it touches, and putting on its bound any sum of amplitudes
    /// the change would take past one: a Gauss-Newton projection onto the
    /// limit (one small linear solve; at a maximum, which moves, the value
    /// changes to first order only through the shaper). The change is
    /// weighed as the trust region weighs it (an amplitude against a time
    /// by the highest band frequency); `last` says what the last time
    /// does. `None` if nothing is over the target (unless the last time is
    /// shortened), the conditions are inconsistent or too many, the change
    /// leaves the `trust` region, or the result breaks the amplitude rule.
    fn projected(
        &self,
        shaper: &Shaper,
        maxima: &[(Sample, f64)],
        target: f64,
        trust: f64,
        last: LastTime,
    ) -> Option<Shaper> {
        let (times, amplitudes) = (shaper.times(), shaper.amplitudes());
        let m = times.len();
        if m < 2 {
            return None;
        }
        let n = 2 * m - 1;
        let fastest = self.fastest();
        // Rows in the scaled variables (amplitudes / fastest, times).
        let scale = |k: usize| {
            if k < m {
                fastest
            } else if k == n - 1 && last == LastTime::Free {
                LAST_TIME_SCALE
            } else {
                1.0
            }
        };
        let row = |columns: &mut dyn Iterator<Item = usize>| {
            let mut r = vec![0.0; n];
            for k in columns {
                r[k] = scale(k);
            }
            r
        };
        let mut fixed: Vec<(Vec<f64>, f64)> =
            vec![(row(&mut (0..m)), 1.0 - amplitudes.iter().sum::<f64>())];
        match last {
            LastTime::Kept => fixed.push((row(&mut std::iter::once(n - 1)), 0.0)),
            LastTime::Shortened(d) => fixed.push((row(&mut std::iter::once(n - 1)), -d)),
            LastTime::Free => {}
        }
        // The amplitude rule's sums, each with the bound it is kept on (the
        // bounds the amplitudes touch, then any the change would cross).
        let sums = self.problem.amplitudes.bounded_sums(m);
        let values: Vec<f64> = sums.iter().map(|s| s.of(&amplitudes)).collect();
        let mut kept: Vec<Option<f64>> = sums
            .iter()
            .zip(&values)
            .map(|(s, v)| [s.low, s.high].into_iter().find(|b| (v - b).abs() <= HELD))
            .collect();
        let sum_rows: Vec<Vec<f64>> = sums.iter().map(|s| row(&mut s.columns.clone())).collect();
        // The near-active maxima: each a row and its value (two maxima
        // close together give nearly equal rows; the rank tolerance and the
        // consistency check below handle them, and merging them instead
        // cost `damping-band.toml` 30 % more: its projections then missed
        // the neighbour and fell back to correction programs).
        let limits: Vec<(Vec<f64>, f64)> = maxima
            .iter()
            .filter(|(_, v)| *v >= MAXIMA_LEVEL)
            .map(|(s, _)| {
                let band = &self.problem.bands[s.band];
                let at = vibration_gradient(shaper, band.angular(s.ratio), s.damping);
                let g = at.d_amplitude.iter().chain(&at.d_time[1..]);
                let g = g
                    .enumerate()
                    .map(|(k, g)| g * scale(k) / band.limit)
                    .collect();
                (g, at.value / band.limit)
            })
            .collect();
        let mut on: Vec<bool> = limits.iter().map(|(_, v)| *v > target).collect();
        if !matches!(last, LastTime::Shortened(_)) && !on.contains(&true) {
            return None;
        }
        // Active set: the maxima over the target and the bounds kept, plus
        // any the change would take over, until none is.
        loop {
            let bounds = sum_rows
                .iter()
                .zip(&values)
                .zip(&kept)
                .filter_map(|((g, v), b)| b.map(|b| (g.as_slice(), b - v)));
            let rows: Vec<(&[f64], f64)> = fixed
                .iter()
                .map(|(g, r)| (g.as_slice(), *r))
                .chain(bounds)
                .chain(
                    limits
                        .iter()
                        .zip(&on)
                        .filter(|(_, &on)| on)
                        .map(|((g, v), _)| (g.as_slice(), target - v)),
                )
                .collect();
            if rows.len() > n {
                return None;
            }
            let c = nalgebra::DMatrix::from_fn(rows.len(), n, |i, j| rows[i].0[j]);
            let r = nalgebra::DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
            let svd = c.clone().svd(true, true);
            let largest = svd.singular_values.max();
            let y = svd.solve(&r, RANK_TOLERANCE * largest).ok()?;
            // A dropped direction leaves its rows unmet: inconsistent rows.
            let miss = (&c * &y - &r).amax();
            if miss.is_nan() || miss > ROW_TOLERANCE * r.amax().max(f64::MIN_POSITIVE) {
                return None;
            }
            if y.iter().any(|v| !v.is_finite() || v.abs() > trust) {
                return None;
            }
            let mut lifted = false;
            for ((g, v), on) in limits.iter().zip(on.iter_mut()) {
                let predicted = v + g.iter().zip(y.iter()).map(|(g, y)| g * y).sum::<f64>();
                if !*on && predicted > target {
                    *on = true;
                    lifted = true;
                }
            }
            for ((s, v), kept) in sums.iter().zip(&values).zip(kept.iter_mut()) {
                let moved = fastest * s.columns.clone().map(|k| y[k]).sum::<f64>();
                let predicted = v + moved;
                let crossed = if predicted < s.low {
                    Some(s.low)
                } else if predicted > s.high {
                    Some(s.high)
                } else {
                    None
                };
                if kept.is_none() && crossed.is_some() {
                    *kept = crossed;
                    lifted = true;
                }
            }
            if lifted {
                continue;
            }
            let a: Vec<f64> = (0..m).map(|k| amplitudes[k] + fastest * y[k]).collect();
            let mut t = vec![0.0];
            t.extend((1..m).map(|k| times[k] + scale(m + k - 1) * y[m + k - 1]));
            if t.windows(2).any(|w| w[1] <= w[0]) {
                return None;
            }
            let next = shaper_from(self.problem.amplitudes, &t, &a)?;
            return respects(self.problem.amplitudes, &next)
                .is_ok()
                .then_some(next);
        }
    }

    /// Largest `V / limit` of `shaper` at `samples`.
    fn sampled_peak(&self, shaper: &Shaper, samples: &[Sample]) -> f64 {
        samples
            .iter()
            .map(|s| {
                let band = &self.problem.bands[s.band];
                crate::sensitivity::vibration(shaper, band.angular(s.ratio), s.damping) / band.limit
            })
            .fold(0.0, f64::max)
    }

    /// The minimax amplitudes over `times` (the last is the reference time;
    /// for damped bands its amplitude is kept at least [`PIN`]), refined on
    /// the dense maxima until the certificate's evaluation passes: the
    /// shaper, or `None` if it does not pass.
    fn restore(
        &mut self,
        times: &[f64],
        mut samples: Vec<Sample>,
    ) -> Result<Option<(Candidate, Dense)>, SolveError> {
        let pin = self.damped.then_some(PIN);
        let mut program = PeakProgram::new(times.to_vec(), self.problem.amplitudes, pin);
        for _ in 0..RESTORE_ROUNDS {
            self.check_control()?;
            program.extend(self.problem, &samples);
            let columns = times.len();
            let Some(ConicOutcome { x, .. }) =
                self.solve_conic(&program.program(), columns, samples.len())?
            else {
                return Ok(None);
            };
            let tau = x[columns];
            if tau > 1.0 - MARGIN {
                return Ok(None);
            }
            let Some(shaper) = shaper_from(self.problem.amplitudes, times, &x[..columns]) else {
                return Ok(None);
            };
            let dense = self.dense(&shaper, Evaluation::Certificate);
            if dense.peak <= 1.0 {
                let candidate = Candidate {
                    shaper,
                    peak: dense.peak,
                    sampled: tau,
                };
                return Ok(Some((candidate, dense)));
            }
            let mut above: Vec<(Sample, f64)> = dense
                .maxima
                .iter()
                .copied()
                .filter(|&(_, v)| v > 1.0 - MARGIN)
                .collect();
            above.sort_by(|a, b| b.1.total_cmp(&a.1));
            let before = samples.len();
            for (s, _) in above.into_iter().take(MAX_NEW_SAMPLES) {
                let near = samples.iter().any(|o| same_sample(o, &s, SAME_SAMPLE));
                if !near {
                    samples.push(s);
                }
            }
            if samples.len() == before {
                return Ok(None);
            }
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::Control;
    use crate::spec::{Band, Mode, Spec};
    use std::f64::consts::PI;

    /// Largest `V / limit` on `[lo, hi]` of an undamped mode, eq. 1 summed
    /// directly at 20001 evenly spaced ratios.
    fn brute_peak(shaper: &Shaper, (lo, hi): (f64, f64), limit: f64) -> f64 {
        let (t, a) = (shaper.times(), shaper.amplitudes());
        (0..=20000)
            .map(|i| {
                let w = 2.0 * PI * (lo + (hi - lo) * i as f64 / 20000.0);
                let re: f64 = t.iter().zip(&a).map(|(t, a)| a * (w * t).cos()).sum();
                let im: f64 = t.iter().zip(&a).map(|(t, a)| a * (w * t).sin()).sum();
                re.hypot(im) / limit
            })
            .fold(0.0, f64::max)
    }

    /// The EI of V = 5 % over one period with its middle impulse at `middle`
    /// (0.5 is the EI itself).
    fn ei_with_middle_at(middle: f64) -> Shaper {
        let v = 0.05;
        let amplitudes = [(1.0 + v) / 4.0, (1.0 - v) / 2.0, (1.0 + v) / 4.0];
        Shaper::from_parts(&[0.0, middle, 1.0], &amplitudes).unwrap()
    }

    /// A search over one undamped band of positive amplitudes.
    fn band(lo: f64, hi: f64, limit: f64) -> crate::model::band::BandProblem {
        let spec = Spec::new(Mode::hertz(50.0)).with_band(Band::ratio(lo, hi, limit));
        crate::compile::compile_bands(&spec.validated().unwrap())
    }

    #[test]
    fn a_projection_puts_the_maxima_on_the_cap_within_the_amplitude_rule() {
        // The EI of V = 5 % (eq. 3) against 4.9 % on [0.85, 1.15]: its hump
        // at the model frequency is 2.4 % over. A 2e-5 impulse at 0.05 T
        // sits where lowering the hump takes amplitude (the least change
        // alone would make it -1.7e-4, which clamping would move onto
        // another impulse, 0.7 % off the cap).
        let (lo, hi, limit) = (0.85, 1.15, 0.049);
        let problem = band(lo, hi, limit);
        let search = Search::new(&problem, 1.0, Control::unlimited());
        let (v, small) = (0.05, 2e-5);
        let amplitudes = [
            (1.0 + v) / 4.0,
            small,
            (1.0 - v) / 2.0 - small,
            (1.0 + v) / 4.0,
        ];
        let shaper = Shaper::from_parts(&[0.0, 0.05, 0.5, 1.0], &amplitudes).unwrap();
        assert!(brute_peak(&shaper, (lo, hi), limit) > 1.02);
        let maxima = search.dense(&shaper, Evaluation::Certificate).maxima;
        let next = search
            .projected(&shaper, &maxima, 1.0, 0.01, LastTime::Kept)
            .unwrap();
        // On the cap to second order in the change (about 1e-3).
        let peak = brute_peak(&next, (lo, hi), limit);
        assert!((peak - 1.0).abs() < 1e-4, "{peak}");
        // The small impulse ends on its bound (zero, so it is dropped); the
        // unit sum and the last time hold.
        assert_eq!(next.len(), 3, "{next:?}");
        let a = next.amplitudes();
        assert!(a.iter().all(|&a| a >= 0.0), "{a:?}");
        assert!((a.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((next.duration() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_free_last_time_moves_as_the_least_change_says() {
        // The EI of V = 5 % with its middle impulse 0.005 T off centre,
        // against 5.2 % on [0.85, 1.15]: the hump is 0.8 % over. The least
        // change with the last time free moves it 1.5e-8 T later when the
        // middle impulse is late, 1.5e-8 T earlier when it is early (the
        // same projection written out in the test's own least squares);
        // either way the hump ends on the cap and the unit sum holds.
        let (lo, hi, limit) = (0.85, 1.15, 0.052);
        let problem = band(lo, hi, limit);
        let search = Search::new(&problem, 1.0, Control::unlimited());
        let at = ei_with_middle_at;
        for (middle, later) in [(0.505, true), (0.495, false)] {
            let shaper = at(middle);
            assert!(brute_peak(&shaper, (lo, hi), limit) > 1.007);
            let maxima = search.dense(&shaper, Evaluation::Certificate).maxima;
            let next = search
                .projected(&shaper, &maxima, 1.0, 0.01, LastTime::Free)
                .unwrap();
            let moved = next.duration() - 1.0;
            let moved = if later { moved } else { -moved };
            assert!(moved > 1e-8 && moved < 2e-8, "{middle}: {moved}");
            let peak = brute_peak(&next, (lo, hi), limit);
            assert!((peak - 1.0).abs() < 1e-4, "{middle}: {peak}");
            assert!((next.amplitudes().iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn a_kept_evaluation_is_only_handed_out_for_its_own_shaper() {
        // Two EIs of V = 5 % against 5 % on [0.85, 1.15], the second with its
        // middle impulse 0.005 T late (0.8 % over): each evaluation, asked
        // again after the other, is the one a fresh search gives, and its
        // peak is the brute-force one.
        let (lo, hi, limit) = (0.85, 1.15, 0.05);
        let problem = band(lo, hi, limit);
        let search = Search::new(&problem, 1.0, Control::unlimited());
        let at = ei_with_middle_at;
        let (ei, late) = (at(0.5), at(0.505));
        for shaper in [&ei, &late, &late, &ei] {
            let kept = search.dense(shaper, Evaluation::Certificate);
            let fresh = Search::new(&problem, 1.0, Control::unlimited())
                .dense(shaper, Evaluation::Certificate);
            assert_eq!(kept.peak, fresh.peak);
            assert_eq!(kept.maxima, fresh.maxima);
            let brute = brute_peak(shaper, (lo, hi), limit);
            assert!((kept.peak - brute).abs() < 1e-6, "{} {brute}", kept.peak);
        }
        assert!(search.dense(&ei, Evaluation::Certificate).peak <= 1.0 + 1e-9);
        assert!(search.dense(&late, Evaluation::Certificate).peak > 1.007);
    }

    #[test]
    fn followed_maxima_are_the_dense_evaluation_of_the_moved_shaper() {
        // An EI of V = 5 % over [0.6, 1.4] (its hump at the limit and both
        // edges), then its middle impulse moved 1e-4 T and 1e-3 T later:
        // each maximum followed from the EI is the one a fresh dense
        // evaluation of the moved shaper finds, to the refinement's
        // precision, and the peak is the brute-force one. Moved 0.05 T, a
        // hump leaves the reach of the follow: no guide.
        let (lo, hi, limit) = (0.6, 1.4, 0.05);
        let problem = band(lo, hi, limit);
        let search = Search::new(&problem, 1.0, Control::unlimited());
        let at = ei_with_middle_at;
        let from = search.dense(&at(0.5), Evaluation::Certificate);
        assert_eq!(from.maxima.len(), 3, "{:?}", from.maxima);
        for middle in [0.5001, 0.501] {
            let moved = at(middle);
            let followed = search.followed(&moved, &from.maxima).expect("within reach");
            let fresh = search.dense(&moved, Evaluation::Certificate);
            assert_eq!(followed.maxima.len(), fresh.maxima.len());
            for ((f, fv), (d, dv)) in followed.maxima.iter().zip(&fresh.maxima) {
                assert!((f.ratio - d.ratio).abs() < 1e-9, "{f:?} {d:?}");
                assert!((fv - dv).abs() < 1e-12, "{fv} {dv}");
            }
            let brute = brute_peak(&moved, (lo, hi), limit);
            assert!(
                (followed.peak - brute).abs() < 1e-6,
                "{} {brute}",
                followed.peak
            );
        }
        assert!(search.followed(&at(0.55), &from.maxima).is_none());
    }
}
