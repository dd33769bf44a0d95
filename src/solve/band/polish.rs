//! Continuous-time polish: after the grid optimum, the impulse times leave
//! the grid.
//!
//! Sequential convex programming in (amplitudes, times) with a trust region
//! on the times: each step solves [`ShiftProgram`] (the band cones
//! linearised in the times around the current shaper, minimising the last
//! impulse's time), then restores feasibility exactly by re-solving the
//! minimax amplitudes over the new times ([`PeakProgram`]), and accepts the
//! step only if the result passes the certificate's dense evaluation and is
//! shorter. A rejected step shrinks the trust region, an accepted one widens
//! it; the polish stops when the linear model promises no gain, the trust
//! region is below [`MIN_TRUST`], or after [`MAX_STEPS`] steps.

use super::amplitudes::shaper_from;
use super::sampling::{Dense, Evaluation};
use super::{initial_dampings, same_sample};
use super::{Candidate, Search, MARGIN, MAX_NEW_SAMPLES, NEAR, PIN, SAME_SAMPLE};

use crate::model::band::{PeakProgram, Sample, ShiftProgram};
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
const MIN_GAIN: f64 = 1e-6;
/// Sample refinement rounds of one restoration.
const RESTORE_ROUNDS: usize = 4;
/// Evenly spaced frequency samples per band per unit of (band width x
/// duration) in the linearised programs (at least [`MIN_SPREAD`]).
const SPREAD_PER_FEATURE: f64 = 12.0;
/// Fewest evenly spaced frequency samples per band and damping sample.
const MIN_SPREAD: usize = 16;

/// The times and amplitudes of a linearised step.
type Shifted = (Vec<f64>, Vec<f64>);

impl Search<'_> {
    /// The polished `start` (minimum duration on a `step` grid): never
    /// longer, always passing the certificate's evaluation. Runs until the
    /// deadline at most, then returns the best shaper so far.
    pub(super) fn polish(&mut self, start: Candidate) -> Result<Candidate, SolveError> {
        let mut dense = self.dense(&start.shaper, Evaluation::Certificate);
        let mut current = start;
        let mut trust = self.problem.step;
        let mut steps = 0;
        let mut samples = self.polish_samples(&current.shaper, &dense);
        while steps < MAX_STEPS && trust >= MIN_TRUST && !self.control.expired() {
            steps += 1;
            let Some((times, amplitudes)) = self.shift(&current.shaper, &samples, trust)? else {
                break;
            };
            let gain = current.shaper.duration() - times.last().copied().unwrap_or(0.0);
            if gain < MIN_GAIN * current.shaper.duration() {
                // No shorter shaper in the linear model: a local optimum.
                break;
            }
            // The linearised step's own shaper when it passes as it is,
            // otherwise the exact minimax amplitudes over its times.
            let direct = shaper_from(self.problem.amplitudes, &times, &amplitudes)
                .map(|s| (self.dense(&s, Evaluation::Certificate), s))
                .filter(|(d, _)| d.peak <= 1.0)
                .map(|(d, shaper)| {
                    let candidate = Candidate {
                        peak: d.peak,
                        sampled: d.peak,
                        shaper,
                    };
                    (candidate, d)
                });
            let step = match direct {
                Some(found) => Some(found),
                None => self.restore(&times, samples.clone())?,
            };
            match step {
                Some((c, d)) if c.shaper.duration() < current.shaper.duration() => {
                    current = c;
                    dense = d;
                    samples = self.polish_samples(&current.shaper, &dense);
                    trust = (2.0 * trust).min(self.problem.step);
                }
                _ => trust *= 0.25,
            }
        }
        self.report.polish_steps += steps;

        Ok(current)
    }

    /// The samples of the linearised programs: the search's own, every
    /// dense maximum of `shaper` (all damping samples), and evenly spaced
    /// frequencies at the first damping samples; none within [`NEAR`] of
    /// another (near-duplicate cones trouble the solver).
    fn polish_samples(&self, shaper: &Shaper, dense: &Dense) -> Vec<Sample> {
        let mut out: Vec<Sample> = Vec::new();
        let mut add = |s: Sample| {
            let near = out.iter().any(|o| same_sample(o, &s, NEAR));
            if !near {
                out.push(s);
            }
        };
        for &(s, _) in &dense.maxima {
            add(s);
        }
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

    /// The times and amplitudes of the linearised step from `shaper` within
    /// `trust`, or `None` if the program could not be solved.
    fn shift(
        &mut self,
        shaper: &Shaper,
        samples: &[Sample],
        trust: f64,
    ) -> Result<Option<Shifted>, SolveError> {
        let (times, amplitudes) = (shaper.times(), shaper.amplitudes());
        let m = times.len();
        if m < 2 {
            return Ok(None);
        }
        let fastest = self
            .problem
            .bands
            .iter()
            .map(|b| b.angular(b.high))
            .fold(0.0, f64::max);
        // The current shaper's own peak on the samples: the zero step is
        // feasible, so the program always is.
        let current = self.sampled_peak(shaper, samples);
        let program = ShiftProgram {
            times: &times,
            amplitudes: &amplitudes,
            rule: self.problem.amplitudes,
            trust,
            amplitude_trust: fastest * trust,
            cap: current.max(1.0 - MARGIN),
        }
        .program(self.problem, samples);
        let Some(ConicOutcome { x, .. }) = self.solve_conic(&program, m, samples.len())? else {
            return Ok(None);
        };
        let mut shifted = vec![0.0];
        shifted.extend_from_slice(&x[m..2 * m - 1]);
        // The solver's last 1e-9 may disorder nearly equal times.
        if shifted.windows(2).any(|w| w[1] <= w[0]) {
            return Ok(None);
        }
        Ok(Some((shifted, x[..m].to_vec())))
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
