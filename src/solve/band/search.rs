//! The duration search: probing grid sizes, settling one (solve, cut, check
//! densely, add samples), the secant/bisection search for the shortest
//! feasible size, and the minimax program at a fixed size.

use super::amplitudes::{conform, shaper_from, support};
use super::sampling::Evaluation;
use super::{
    grow, Candidate, Goal, Search, Settled, MARGIN, MAX_ROUNDS, PEAK_TOLERANCE, PIN, PROBE_SUPPORT,
    REPORT_ROUNDS, TAU_EXPONENT,
};

use crate::shaper::Shaper;
use crate::solve::{Progress, SolveError};

/// What one probe of the duration search found.
#[derive(Debug, Clone, Copy)]
struct Probe {
    /// The grid program's `tau` over the samples of its solve.
    tau: f64,
    /// The solution's effective length in grid points (see [`Search::probe`]).
    length: usize,
    /// Whether the solution's own dense maxima exceed the limit: the samples
    /// missed its worst points, so the slack `1 - tau` they show is not real.
    overshoots: bool,
}

/// A grid size feasible on the samples of its probe.
#[derive(Debug, Clone, Copy)]
struct FeasibleSize {
    points: usize,
    tau: f64,
    overshoots: bool,
}

impl Search<'_> {
    /// One solve of the full grid `n`: its `tau` and the effective length of
    /// the solution (the real span of its impulses when that is exact, i.e.
    /// undamped; otherwise `n` minus the leading zeros). A feasible solution
    /// is also evaluated densely, and its worst points join the samples.
    fn probe(&mut self, n: usize) -> Result<Probe, SolveError> {
        self.report.probes += 1;
        let (tau, amplitudes) = self.grid(n)?;
        self.control.report(Progress::GridSize {
            points: n,
            peak: tau,
        });
        let mut probe = Probe {
            tau,
            length: n,
            overshoots: false,
        };
        if tau > 1.0 - MARGIN {
            return Ok(probe);
        }
        let support = support(&amplitudes);
        let (Some(&first), Some(&last)) = (support.first(), support.last()) else {
            return Ok(probe);
        };
        let length = if self.damped { n - first } else { last - first };
        probe.length = length.max(1);
        // A sparse solution sits at the boundary of the feasible set and its
        // maxima show where the samples are thin; a dense one has slack.
        if support.len() <= PROBE_SUPPORT {
            if let Some(s) = self.on_grid(&support, &amplitudes) {
                let dense = self.dense(&s, Evaluation::Maxima);
                probe.overshoots = dense.peak > 1.0;
                self.refine(&dense, 1.0 - MARGIN);
            }
        }
        Ok(probe)
    }

    /// The thresholded grid solution as a shaper (renormalised).
    pub(super) fn on_grid(&self, support: &[usize], amplitudes: &[f64]) -> Option<Shaper> {
        let first = *support.first()?;
        let times: Vec<f64> = support
            .iter()
            .map(|&k| (k - first) as f64 * self.problem.step)
            .collect();
        let amps: Vec<f64> = support.iter().map(|&k| amplitudes[k]).collect();
        conform(self.problem.amplitudes, &times, &amps)
    }

    /// Re-solves over the support of a grid solution only, with the grid cut
    /// at the real last impulse: exact zeros, the real reference time.
    /// Damped bands whose cut grid is infeasible get one more try with the
    /// grid end kept and its amplitude pinned.
    pub(super) fn clean(
        &mut self,
        n: usize,
        amplitudes: &[f64],
    ) -> Result<Option<Shaper>, SolveError> {
        let support = support(amplitudes);
        let Some(&first) = support.first() else {
            return Ok(None);
        };
        let step = self.problem.step;
        let times = |idx: &[usize]| -> Vec<f64> {
            idx.iter().map(|&k| (k - first) as f64 * step).collect()
        };
        if 2 * support.len() > n + 1 {
            // Hardly any zeros: the re-solve would be as large as the grid.
            return Ok(self.on_grid(&support, amplitudes));
        }
        let cut = times(&support);
        let (tau, amps) = self.over(cut.clone(), None)?;
        if tau <= 1.0 - MARGIN {
            return Ok(shaper_from(self.problem.amplitudes, &cut, &amps));
        }
        let last = *support.last().unwrap_or(&first);
        if self.damped && last < n {
            let mut pinned = support.clone();
            pinned.push(n);
            let t = times(&pinned);
            let (tau, amps) = self.over(t.clone(), Some(PIN))?;
            if tau <= 1.0 - MARGIN {
                return Ok(shaper_from(self.problem.amplitudes, &t, &amps));
            }
        }
        // The support lost too much: the thresholded grid solution.
        Ok(self.on_grid(&support, amplitudes))
    }

    /// Settles grid size `n` for `goal` (see the module docs).
    pub(super) fn settle(
        &mut self,
        n: usize,
        goal: Goal,
        rounds: usize,
    ) -> Result<Settled, SolveError> {
        let mut best: Option<Candidate> = None;
        let mut tau = f64::INFINITY;
        for _ in 0..rounds {
            self.report.rounds += 1;
            let (t, amplitudes) = self.grid(n)?;
            if !t.is_finite() && best.is_some() {
                // The solver failed on the grown sample set: keep the best so far.
                break;
            }
            tau = t;
            if goal == Goal::Feasible && tau > 1.0 - MARGIN {
                return Ok(Settled::Infeasible(tau));
            }
            let Some(shaper) = self.clean(n, &amplitudes)? else {
                return Ok(Settled::Infeasible(tau));
            };
            let dense = self.dense(&shaper, Evaluation::Certificate);
            // A dense evaluation cut short by the deadline proves nothing.
            self.check_control()?;
            let candidate = Candidate {
                shaper,
                peak: dense.peak,
                sampled: tau,
            };
            let (done, level) = match goal {
                Goal::Feasible => (dense.peak <= 1.0, 1.0 - MARGIN),
                Goal::Minimax => {
                    let level = tau * (1.0 + PEAK_TOLERANCE);
                    (dense.peak <= level, level)
                }
            };
            if best.as_ref().is_none_or(|b| candidate.peak < b.peak) {
                best = Some(candidate);
            }
            if done {
                break;
            }
            if self.refine(&dense, level) == 0 {
                // Nothing new to add: the dense maxima are sampled already and
                // the residual gap is the solver's.
                break;
            }
        }
        match (goal, best) {
            (Goal::Feasible, Some(c)) if c.peak <= 1.0 => Ok(Settled::Feasible(c)),
            (Goal::Minimax, Some(c)) => Ok(Settled::Feasible(c)),
            _ => Ok(Settled::Infeasible(tau)),
        }
    }

    /// The shortest grid size whose settled shaper is certified.
    ///
    /// `hint` is a grid size known to be feasible, with its sampled peak
    /// (from a coarser grid), to start the search from.
    pub(super) fn minimum_duration(
        &mut self,
        guess: f64,
        hint: Option<(usize, f64)>,
    ) -> Result<(Candidate, usize), SolveError> {
        let max = self.problem.max_points;
        let target = 1.0 - MARGIN;
        // `lo` is infeasible on the samples (hence truly); `hi` feasible on the
        // samples at the time of its probe, confirmed only by settling.
        let mut lo: (usize, Option<f64>) = (0, None);
        let mut hi: Option<FeasibleSize> =
            hint.filter(|&(n, _)| n <= max)
                .map(|(points, tau)| FeasibleSize {
                    points,
                    tau,
                    overshoots: false,
                });
        let mut feasible: Vec<FeasibleSize> = hi.into_iter().collect();
        let mut next = ((guess / self.problem.step).ceil() as usize).clamp(1, max);
        // Consecutive probes on one side of the boundary, and that side.
        let mut same_side = 0usize;
        let mut previous: Option<bool> = None;
        loop {
            // Probes of cached grid sizes solve nothing, so the deadline is
            // checked here too.
            self.check_control()?;
            if let Some(FeasibleSize { points: h, .. }) = hi {
                if h <= lo.0 + 1 {
                    match self.settle(h, Goal::Feasible, MAX_ROUNDS)? {
                        Settled::Feasible(c) => return Ok((c, h)),
                        Settled::Infeasible(tau) => {
                            lo = (h, Some(tau));
                            feasible.retain(|f| f.points > h);
                            hi = feasible.iter().copied().min_by_key(|f| f.points);
                            if hi.is_none() && h >= max {
                                return Err(self.infeasible());
                            }
                            next = hi.map_or_else(|| grow(h, tau, max), |f| f.points);
                            continue;
                        }
                    }
                }
            }
            let p = match (hi, lo.1) {
                (None, _) => next,
                // No infeasible probe yet: below the feasible one by what its
                // slack suggests (tau ~ N^-k near the boundary: a secant in
                // (N, ln tau) through the two shortest feasible probes, or
                // the typical exponent from one), at least one step; exactly
                // one if that probe's shaper overshoots (its slack is the
                // thin samples', not the grid's).
                (
                    Some(FeasibleSize {
                        points: h,
                        overshoots: true,
                        ..
                    }),
                    None,
                ) => h.saturating_sub(1).max(lo.0 + 1),
                (
                    Some(FeasibleSize {
                        points: h, tau: th, ..
                    }),
                    None,
                ) => {
                    let wanted = shorter(&feasible, h, th).unwrap_or_else(|| {
                        h as f64 * (th.max(1e-3) / target).powf(1.0 / TAU_EXPONENT)
                    });
                    (wanted.floor().max(0.0) as usize)
                        .clamp(lo.0 + 1, h.saturating_sub(1).max(lo.0 + 1))
                }
                (
                    Some(FeasibleSize {
                        points: h, tau: th, ..
                    }),
                    Some(tl),
                ) => {
                    let l = lo.0;
                    let secant = l as f64 + (h - l) as f64 * (tl - target) / (tl - th);
                    let p = if same_side >= 2 || !secant.is_finite() {
                        // The same side won twice in a row: bisect.
                        same_side = 0;
                        (l + h) / 2
                    } else if previous == Some(true) {
                        // Approach the boundary from the other side next.
                        secant.floor() as usize
                    } else {
                        secant.ceil() as usize
                    };
                    p.clamp(l + 1, h - 1)
                }
            };
            let Probe {
                tau,
                length,
                overshoots,
            } = self.probe(p)?;
            let side = tau <= target;
            same_side = if previous == Some(side) {
                same_side + 1
            } else {
                1
            };
            previous = Some(side);
            if side {
                // The solution's own length, unless a grid that short is
                // already proven infeasible (feasibility is not monotone in
                // the support's length on damped bands): then the probe's.
                let points = if length > lo.0 { length.min(p) } else { p };
                let probe = FeasibleSize {
                    points,
                    tau,
                    overshoots,
                };
                feasible.push(probe);
                hi = Some(probe);
            } else {
                lo = (p, Some(tau));
                if hi.is_none() {
                    if p >= max {
                        return Err(self.infeasible());
                    }
                    next = grow(p, tau, max);
                }
            }
        }
    }

    /// `Infeasible` with the lowest peak reached at the longest duration.
    pub(super) fn infeasible(&mut self) -> SolveError {
        let max = self.problem.max_points;
        let mut best = match self.settle(max, Goal::Minimax, REPORT_ROUNDS) {
            Ok(Settled::Feasible(c)) => c.peak,
            Ok(Settled::Infeasible(tau)) => tau,
            Err(e) => return e,
        };
        if !best.is_finite() {
            // The settled solve failed: the probe's own solution at this size,
            // if there was one, is a shaper whose peak was reached.
            if let Some((_, (_, amplitudes))) = self.solved.get(&max) {
                let support = support(amplitudes);
                if let Some(s) = self.on_grid(&support, amplitudes) {
                    best = self.dense(&s, Evaluation::Certificate).peak;
                }
            }
        }
        if let Err(stopped) = self.check_control() {
            return stopped;
        }
        if !best.is_finite() {
            if let Some(failure) = self.failure.take() {
                return failure;
            }
        }
        let limit = self
            .problem
            .bands
            .iter()
            .map(|b| b.limit)
            .fold(f64::INFINITY, f64::min);
        SolveError::Infeasible {
            max_duration: max as f64 * self.problem.step,
            best_peak: best,
            best_value: best * limit,
        }
    }

    pub(super) fn minimax(&mut self, n: usize) -> Result<Candidate, SolveError> {
        match self.settle(n, Goal::Minimax, MAX_ROUNDS)? {
            Settled::Feasible(c) => Ok(c),
            Settled::Infeasible(_) => Err(self.failure.take().unwrap_or(SolveError::ConicFailed {
                status: "no solution".into(),
                points: n + 1,
            })),
        }
    }
}

/// Where `tau` reaches the target by the secant in `(N, ln tau)` through
/// the two shortest feasible probes (the shortest `(h, th)`), when they
/// have different sizes and `tau` rises as `N` falls.
fn shorter(feasible: &[FeasibleSize], h: usize, th: f64) -> Option<f64> {
    let (n1, t1) = feasible
        .iter()
        .filter(|f| f.points > h && f.tau > 0.0)
        .map(|f| (f.points, f.tau))
        .min_by_key(|&(n, _)| n)?;
    let slope = (th.ln() - t1.ln()) / (h as f64 - n1 as f64);
    let n = h as f64 - th.ln() / slope;
    (slope < 0.0 && n.is_finite()).then_some(n)
}
