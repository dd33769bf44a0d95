//! The band strategy: which conic programs to solve, and when a grid solution
//! is a certified shaper (docs/bands.md).
//!
//! - **Programs.** Every solve is the minimax program of [`PeakProgram`]
//!   (`minimise tau`, `V / limit <= tau` at every sample). A grid size is
//!   feasible when `tau <= 1 - MARGIN`; the margin absorbs the solver's
//!   tolerance and the curve between samples.
//! - **Minimum duration.** Feasibility is monotone in the grid size N, so the
//!   shortest feasible N is bracketed by a first guess from the closed-form
//!   families (the EI family scaled to the band), then found by a safeguarded
//!   secant search on `tau(N)` that falls back to bisection. An infeasible
//!   answer on a sample set is final (more samples only add cones); a
//!   feasible one is confirmed by settling (below) before it is returned.
//! - **Adaptive sampling.** A few frequencies and damping ratios per band to
//!   start with; after a solve the shaper is evaluated densely (per band
//!   and damping sample the largest of the hump scan's 2000 points per unit
//!   ratio and every refined local maximum, and over a damping range the
//!   certificate's bound of the whole region) and the points above the
//!   target are added.
//! - **Column generation.** Grid programs of positive amplitudes are solved
//!   over a few columns and grown by pricing the others with the dual point
//!   (`pricing.rs`).
//! - **Settling a grid size.** Solve; drop the zero impulses and solve again
//!   over the remaining grid times only, with the grid cut at the real last
//!   impulse (for damped bands, if the cut grid fails, once more with the last
//!   grid point kept and pinned); evaluate densely with the real last impulse;
//!   add samples and repeat until the dense maximum is within the limit (or,
//!   for `minimize = "peak"`, within a relative 1e-6 of the sampled optimum).
//! - **Merging.** Adjacent grid impulses of one sign become one impulse at
//!   their amplitude-weighted time, amplitudes are re-solved on the merged
//!   times, and the result is kept only if it still passes the dense check.

mod amplitudes;
mod merge;
mod polish;
mod pricing;
mod sampling;
mod search;

pub(crate) use amplitudes::ZERO_AMPLITUDE;
pub(crate) use merge::clustered;

use amplitudes::respects;

use std::cell::RefCell;
use std::collections::HashMap;

use super::conic::{self, ConicOutcome, ConicSettings, ConicStatus, LdlBackend};
use super::{BandReport, Control, SolveError};
use crate::families;
use crate::model::band::{
    grid_times, BandAmplitudes, BandObjective, BandProblem, ConicProgram, GridUse, PeakProgram,
    Sample,
};
use crate::sensitivity::limit_threshold;
use crate::shaper::Shaper;

/// Relative margin on every limit when deciding that a grid size is
/// feasible: the sampled optimum must satisfy `tau <= 1 - MARGIN`.
pub(crate) const MARGIN: f64 = 1e-5;
/// Smallest band limit the conic path accepts.
pub(crate) const MIN_LIMIT: f64 = crate::certify::MIN_LIMIT;
/// Smallest last amplitude when the last grid point is pinned.
const PIN: f64 = 1e-3;
/// Sample refinement rounds per grid size before giving up on it.
const MAX_ROUNDS: usize = 24;
/// Rounds spent on the best peak that an infeasible spec reports (it is the
/// dense peak of the best shaper found, an upper bound of the minimax).
const REPORT_ROUNDS: usize = 3;
/// Ratios closer than this to a refined maximum are not separate candidates.
const NEAR: f64 = 1e-3;
/// Samples closer than this (same band and damping) are the same sample.
const SAME_SAMPLE: f64 = 1e-9;
/// Most samples added by one refinement round (the worst points first).
const MAX_NEW_SAMPLES: usize = 16;
/// Most initial frequency samples per band and damping sample: the KKT
/// factor grows with the square of the sample count, and refinement adds
/// what a wide band needs.
const MAX_INITIAL_SAMPLES: usize = 48;
/// `minimize = "peak"` stops when the dense peak is within this relative
/// distance of the sampled optimum (which is a lower bound).
const PEAK_TOLERANCE: f64 = 1e-6;
/// Typical exponent `k` of `tau ~ N^-k`, the minimax peak against the grid
/// size near the feasibility boundary (2 to 5 on the shipped specs): sets
/// the second probe of the duration search from the first one's `tau`.
const TAU_EXPONENT: f64 = 4.0;
/// Largest support of a probe solution whose maxima are added as samples.
const PROBE_SUPPORT: usize = 24;
/// Initial frequency samples per band per unit of (band width x duration).
const SAMPLES_PER_FEATURE: f64 = 4.0;

/// A band problem's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct BandSolution {
    /// The shaper, times in reference periods, amplitudes summing to 1.
    pub shaper: Shaper,
    /// Its dense maximum of V / limit over every band (with the real last impulse).
    pub peak: f64,
    /// Grid size N of the settled program (`N * step` is its grid end).
    pub points: usize,
    /// How it was found.
    pub report: BandReport,
}

/// Solves a band problem (see the module docs); `control` bounds the time.
pub(crate) fn solve_band(
    problem: &BandProblem,
    control: Control<'_>,
) -> Result<BandSolution, SolveError> {
    if let Some(b) = problem.bands.iter().find(|b| b.limit < MIN_LIMIT) {
        return Err(SolveError::LimitTooSmall {
            limit: b.limit,
            smallest: MIN_LIMIT,
        });
    }
    let guess = match problem.objective {
        BandObjective::Duration => guess_duration(problem),
        BandObjective::Peak { points } => points as f64 * problem.step,
    };
    let mut search = Search::new(problem, guess, control);
    let (candidate, points) = match problem.objective {
        BandObjective::Duration => {
            let hint = match coarse(problem) {
                Some((coarse, factor)) => search.coarse_first(&coarse, factor, guess)?,
                None => None,
            };
            search.minimum_duration(guess, hint)?
        }
        BandObjective::Peak { points } => (search.minimax(points)?, points),
    };
    let candidate = match (problem.grid_use, problem.objective) {
        (GridUse::Merge, _) | (GridUse::Polish, BandObjective::Peak { .. }) => {
            search.merge(candidate)?
        }
        (GridUse::Polish, BandObjective::Duration) => {
            let merged = search.merge(candidate)?;
            search.report.grid_duration = Some(merged.shaper.duration());
            search.polish(merged)?
        }
        (GridUse::KeepOnGrid, _) => candidate,
    };
    search.report.samples = search.samples.len();
    if let Err(reason) = respects(problem.amplitudes, &candidate.shaper) {
        return Err(SolveError::ConicFailed {
            status: reason,
            points,
        });
    }
    Ok(BandSolution {
        shaper: candidate.shaper,
        peak: candidate.peak,
        points,
        report: search.report,
    })
}

/// A shaper with its dense peak.
#[derive(Debug, Clone)]
struct Candidate {
    shaper: Shaper,
    peak: f64,
    /// What the settled program promised: `tau` on the samples.
    sampled: f64,
}

/// Dense evaluation of one shaper (`sampling.rs`).
#[derive(Debug, Clone)]
struct Dense {
    /// Largest V / limit over every band and damping sample.
    peak: f64,
    /// Local maxima (and band edges) with their V / limit.
    maxima: Vec<(Sample, f64)>,
}

/// The outcome of settling one grid size.
enum Settled {
    Feasible(Candidate),
    Infeasible(f64),
}

/// What settling aims at.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Goal {
    /// A shaper whose dense peak is at most 1.
    Feasible,
    /// The minimax shaper.
    Minimax,
}

struct Search<'a> {
    problem: &'a BandProblem,
    samples: Vec<Sample>,
    /// Full-grid programs by grid size, with their sample rows cached.
    programs: HashMap<usize, PeakProgram>,
    /// The last solution by grid size, with the sample count it was solved over.
    solved: HashMap<usize, (usize, (f64, Vec<f64>))>,
    report: BandReport,
    control: Control<'a>,
    /// Whether any damping sample is positive (only then does cutting the grid change V).
    damped: bool,
    /// The last solver failure (reported when nothing else succeeds).
    failure: Option<SolveError>,
    /// Impulse positions (fractions of the grid) of the last priced grid
    /// solution: where the next grid program's first columns go.
    support: Vec<f64>,
    /// The last finished certificate-grade evaluation and its shaper: the
    /// duration search, the merge and the polish each evaluate the candidate
    /// they are handed, which the stage before has often just evaluated.
    last_certificate: RefCell<Option<(Shaper, Dense)>>,
}

impl<'a> Search<'a> {
    fn new(problem: &'a BandProblem, duration: f64, control: Control<'a>) -> Self {
        let mut samples = Vec::new();
        for (b, band) in problem.bands.iter().enumerate() {
            let features = (band.high - band.low) * band.mode_ratio * duration.max(0.5);
            let count = ((SAMPLES_PER_FEATURE * features).ceil() as usize + 2)
                .clamp(5, MAX_INITIAL_SAMPLES);
            let dampings = initial_dampings(&band.dampings);
            for ratio in crate::sensitivity::grid(band.low, band.high, count) {
                for &damping in &dampings {
                    samples.push(Sample {
                        band: b,
                        ratio,
                        damping,
                    });
                }
            }
        }
        let damped = problem
            .bands
            .iter()
            .any(|b| b.dampings.iter().any(|&z| z > 0.0));
        Self {
            problem,
            samples,
            programs: HashMap::new(),
            solved: HashMap::new(),
            report: BandReport::default(),
            control,
            damped,
            failure: None,
            support: Vec::new(),
            last_certificate: RefCell::new(None),
        }
    }

    fn check_control(&self) -> Result<(), SolveError> {
        if self.control.expired() {
            return Err(self.control.stopped(self.report.solves));
        }
        Ok(())
    }

    /// Solves `program` over the current samples: `(tau, amplitudes)`, with
    /// `tau = inf` when the amplitude constraints themselves are infeasible.
    fn run(&mut self, program: &mut PeakProgram) -> Result<(f64, Vec<f64>), SolveError> {
        self.check_control()?;
        program.extend(self.problem, &self.samples);
        if let Some(solution) = self.priced(program)? {
            return Ok(solution);
        }
        let columns = program.times().len();
        let out = self.solve_conic(&program.program(), columns, self.samples.len())?;
        Ok(match out {
            Some(out) => (out.x[columns], out.x[..columns].to_vec()),
            None => (f64::INFINITY, Vec::new()),
        })
    }

    /// Solves one conic program with `columns` impulse columns and `samples`
    /// cones: its outcome (primal and dual point), or `None` when it is
    /// infeasible or the solver failed numerically (twice: the retry turns
    /// on iterative refinement).
    fn solve_conic(
        &mut self,
        built: &ConicProgram,
        columns: usize,
        samples: usize,
    ) -> Result<Option<ConicOutcome>, SolveError> {
        let settings = ConicSettings {
            backend: LdlBackend::for_size(columns, samples),
            ..ConicSettings::default()
        };
        let mut out = conic::solve(built, settings, self.control);
        if matches!(&out.status, ConicStatus::Failed(s) if s != "MaxTime")
            && !self.control.expired()
        {
            // Numerical trouble: once more with iterative refinement.
            self.report.solves += 1;
            self.report.iterations += out.iterations as usize;
            out = conic::solve(
                built,
                ConicSettings {
                    refinement: true,
                    ..settings
                },
                self.control,
            );
        }
        self.report.solves += 1;
        self.report.iterations += out.iterations as usize;
        self.report.residual = out.residual;
        match out.status {
            ConicStatus::Solved | ConicStatus::AlmostSolved => Ok(Some(out)),
            ConicStatus::Infeasible => Ok(None),
            ConicStatus::Failed(_) if self.control.expired() => {
                Err(self.control.stopped(self.report.solves))
            }
            ConicStatus::Failed(status) if status == "MaxTime" => Err(SolveError::TimedOut {
                seeds_tried: self.report.solves,
            }),
            // Numerical trouble on one program is not fatal: that grid size
            // counts as infeasible, and the failure is reported only if no
            // shaper comes out at all.
            ConicStatus::Failed(status) => {
                self.failure = Some(SolveError::ConicFailed {
                    status,
                    points: columns,
                });
                Ok(None)
            }
        }
    }

    /// The full grid `0..=n`; a program already solved over the current
    /// samples is not solved again.
    fn grid(&mut self, n: usize) -> Result<(f64, Vec<f64>), SolveError> {
        if let Some((count, solution)) = self.solved.get(&n) {
            if *count == self.samples.len() {
                return Ok(solution.clone());
            }
        }
        let mut program = self.programs.remove(&n).unwrap_or_else(|| {
            PeakProgram::new(
                grid_times(self.problem.step, n),
                self.problem.amplitudes,
                None,
            )
        });
        let out = self.run(&mut program);
        self.programs.insert(n, program);
        if let Ok(solution) = &out {
            if solution.0.is_finite() {
                self.solved
                    .insert(n, (self.samples.len(), solution.clone()));
            }
        }
        out
    }

    /// The program over arbitrary impulse times (the last is the reference time).
    fn over(&mut self, times: Vec<f64>, pin: Option<f64>) -> Result<(f64, Vec<f64>), SolveError> {
        let mut program = PeakProgram::new(times, self.problem.amplitudes, pin);
        self.run(&mut program)
    }
}

/// Grids finer than half this step (reference periods) are searched on a
/// coarse grid of about this step first.
const COARSE_STEP: f64 = 0.01;

/// The coarse version of a minimum-duration problem on a fine grid, and the
/// integer ratio of the steps: its grid is a subset of the fine one, so a
/// coarse shaper is a fine one too.
fn coarse(problem: &BandProblem) -> Option<(BandProblem, usize)> {
    let factor = (COARSE_STEP / problem.step + 1e-9).floor() as usize;
    // A coarse grid needs a point besides 0.
    if factor < 2 || problem.max_points < factor || problem.objective != BandObjective::Duration {
        return None;
    }
    Some((
        BandProblem {
            step: problem.step * factor as f64,
            max_points: problem.max_points / factor,
            grid_use: GridUse::KeepOnGrid,
            ..problem.clone()
        },
        factor,
    ))
}

impl Search<'_> {
    /// Searches `coarse` (this problem on every `factor`-th grid point)
    /// first: its samples join this search's, and its certified grid size,
    /// in fine grid points, is a feasible upper end for the fine search
    /// (with its sampled peak), or `None` if the coarse search found no
    /// shaper.
    fn coarse_first(
        &mut self,
        coarse: &BandProblem,
        factor: usize,
        guess: f64,
    ) -> Result<Option<(usize, f64)>, SolveError> {
        let mut search = Search::new(coarse, guess, self.control);
        let found = search.minimum_duration(guess, None);
        for counter in [
            (&mut self.report.solves, search.report.solves),
            (&mut self.report.iterations, search.report.iterations),
            (&mut self.report.probes, search.report.probes),
            (&mut self.report.rounds, search.report.rounds),
        ] {
            *counter.0 += counter.1;
        }
        // Its impulses (fractions of its grid) are where the fine grid's
        // first priced columns go.
        self.support = search.support;
        for s in search.samples {
            let known = self.samples.iter().any(|o| same_sample(o, &s, SAME_SAMPLE));
            if !known {
                self.samples.push(s);
            }
        }
        match found {
            Ok((candidate, points)) => Ok(Some((points * factor, candidate.sampled))),
            Err(SolveError::Infeasible { .. }) | Err(SolveError::ConicFailed { .. }) => Ok(None),
            Err(e) => Err(e),
        }
    }
}

/// The next grid size to try above an infeasible one with peak `tau`: as
/// far up as `tau ~ N^-k` suggests (at most 1.3 times).
fn grow(n: usize, tau: f64, max: usize) -> usize {
    let factor = if tau.is_finite() {
        tau.powf(1.0 / TAU_EXPONENT).clamp(1.0, 1.3)
    } else {
        1.3
    };
    (((n as f64) * factor).ceil() as usize).max(n + 1).min(max)
}

/// A first guess of the minimum duration (reference periods): per band, the
/// closed-form family's cover of the band ([`family_cover`]), corrected for
/// damping ([`damping_factor`]); the longest of them plus
/// [`OTHER_BANDS`] times the others; then a correction for amplitudes that
/// may be negative (unity magnitude's fitted to `specs/unity-band.toml`,
/// whose grid optimum it then meets).
fn guess_duration(problem: &BandProblem) -> f64 {
    let longest = problem.max_points as f64 * problem.step;
    let covers: Vec<f64> = problem
        .bands
        .iter()
        .map(|band| {
            let (lo, hi) = (band.low * band.mode_ratio, band.high * band.mode_ratio);
            family_cover(lo, hi, band.limit).map_or(longest, |cover| {
                cover.duration * damping_factor(&band.dampings, cover.past)
            })
        })
        .collect();
    let most = covers.iter().copied().fold(0.0, f64::max);
    let guess = most + OTHER_BANDS * (covers.iter().sum::<f64>() - most);
    let amplitudes = match problem.amplitudes {
        BandAmplitudes::Positive => 1.0,
        BandAmplitudes::Unity => 0.83,
        BandAmplitudes::Free | BandAmplitudes::Bounded { .. } => 0.75,
    };
    (guess * amplitudes).clamp(problem.step, longest.max(problem.step))
}

/// What the bands other than the longest-covered one add to the first
/// guess, as a fraction of their own covers: between 0 (the longest band
/// alone decides) and 1 (the convolution of one shaper per band, which holds
/// every band, an upper bound). Fitted to `specs/two-mode-band.toml` (its
/// second mode's narrow band makes the grid optimum 6 % longer than the
/// first band's), whose first probe it puts one grid step below the optimum.
const OTHER_BANDS: f64 = 0.19;

/// How a band's damping ratios scale its family cover: a damped mode alone
/// shortens the shaper (eq. 1 measures against the last impulse), by
/// `1 - c zeta_lo`; a range of dampings lengthens it, by `1 + 0.81 (zeta_hi
/// - zeta_lo)`. A band just past a family member (`past` near 0, see
/// [`Cover`]) is solved by about that member's damped version, which damping
/// shortens least: `c = 0.475` there, rising to 1.11 at `past = 0.5` and
/// beyond. All three numbers are fitted to the shipped specs
/// (docs/bands.md): at damping 0.1 the grid optima of the SI bands are 0.96
/// (I = 0.4, next to the EI) and 0.87 to 0.92 (I = 0.6 to 1.0) of the
/// undamped ones; 1.11 puts the first probes of I = 0.8 and 1.0 one step
/// above their optima, 0.475 and the range factor those of I = 0.4 and
/// `damping-band.toml` one step below.
fn damping_factor(dampings: &[f64], past: f64) -> f64 {
    let z_hi = dampings.iter().copied().fold(0.0, f64::max);
    let z_lo = dampings.iter().copied().fold(z_hi, f64::min);
    let c = 0.475 + (1.11 - 0.475) * (past / 0.5).min(1.0);
    (1.0 - c * z_lo) * (1.0 + 0.81 * (z_hi - z_lo))
}

/// A band's cover by the closed-form family.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cover {
    /// The guessed minimum duration (reference periods).
    duration: f64,
    /// Where it lies between the last member that falls short (0) and the
    /// first that covers the band (1): see [`family_cover`].
    past: f64,
}

/// How far past a family member (in `x` of [`family_cover`]) its cover
/// takes to reach the half-way rule.
const MEMBER_RAMP: f64 = 0.05;

/// The closed-form family's cover of `[lo, hi]` (reference ratios): the
/// family members (ZV, then the n-hump EI) scaled in time so that their
/// insensitivity interval starts at `lo`, between the last member that falls
/// short (duration `d0`, ratio `high / low` `r0`) and the first that covers
/// the band (`d1`, `r1`): at `x = (wanted - r0) / (r1 - r0)`, `d0 + (d1 -
/// d0) past` with `past = (1 + x) / 2`, half way from the linear
/// interpolation towards the covering member, except just past a member:
/// there the minimum duration is continuous, so `past` rises linearly from
/// 0 to the half-way rule over `x < MEMBER_RAMP` (SI I = 0.4, `x = 0.0013`,
/// is the EI's +0.2 %, where the half-way rule guessed +10 %).
fn family_cover(lo: f64, hi: f64, limit: f64) -> Option<Cover> {
    let threshold = limit_threshold(limit);
    let members = std::iter::once((0, families::zv(0.0)))
        .chain((1..=16).map(|n| (n, families::multi_hump_ei(n, limit))));
    let wanted = hi / lo;
    let mut short: Option<(f64, f64)> = None;
    for (humps, shaper) in members {
        let (Ok(shaper), Some((low, high))) = (
            shaper,
            families::multi_hump_ei_insensitivity(humps, limit, threshold),
        ) else {
            continue;
        };
        // Times scaled by s move the interval to [low / s, high / s].
        let scale = low / lo;
        let (ratio, duration) = (high / low, shaper.duration() * scale);
        if ratio < wanted {
            short = Some((ratio, duration));
            continue;
        }
        return Some(match short {
            Some((r0, d0)) if ratio > r0 => {
                let x = (wanted - r0) / (ratio - r0);
                let past = 0.5 * (1.0 + x) * (x / MEMBER_RAMP).min(1.0);
                Cover {
                    duration: d0 + (duration - d0) * past,
                    past,
                }
            }
            _ => Cover {
                duration,
                past: 0.0,
            },
        });
    }
    None
}

/// Whether `a` and `b` are the same sample: the same band and damping, and
/// ratios within `within` of each other.
pub(super) fn same_sample(a: &Sample, b: &Sample, within: f64) -> bool {
    a.band == b.band && a.damping == b.damping && (a.ratio - b.ratio).abs() < within
}

/// Damping samples of the first solves: the ends and the middle of the range.
pub(super) fn initial_dampings(all: &[f64]) -> Vec<f64> {
    match all.len() {
        0..=3 => all.to_vec(),
        n => vec![all[0], all[n / 2], all[n - 1]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::{abs_diff_eq, assert_abs_diff_eq};
    use std::f64::consts::PI;

    #[test]
    fn the_ei_band_is_solved_by_the_ei() {
        // The EI's own band at 5 % (I = 0.3994): the shortest positive shaper
        // on the default T/100 grid is the EI itself, one period long.
        use crate::spec::{Band, Mode, Spec};
        let spec = Spec::new(Mode::hertz(50.0)).with_band(Band::ratio(0.8003, 1.1997, 0.05));
        let mut problem = crate::compile::compile_bands(&spec.validated().unwrap());
        assert_eq!(problem.grid_use, GridUse::Polish);
        let polished = solve_band(&problem, Control::unlimited()).unwrap();
        problem.grid_use = GridUse::Merge;
        let solution = solve_band(&problem, Control::unlimited()).unwrap();
        assert_abs_diff_eq!(solution.shaper.duration(), 1.0, epsilon = 1e-9);
        assert!(solution.peak <= 1.0);
        // Polished off the grid it is the EI squeezed onto the band, whose
        // edges are the EI's interval rounded inwards to 1e-4: no longer,
        // and within 1e-4 T.
        let d = polished.shaper.duration();
        assert!(d <= 1.0 && d > 1.0 - 1e-4, "{d}");
        assert!(polished.peak <= 1.0);
    }

    #[test]
    fn family_cover_of_the_ei_band_is_the_ei() {
        // The EI (eq. 3) covers its own insensitivity band [0.8003, 1.1997]
        // (docs/mathematics.md: I = 0.3994) at its own duration of one period.
        let d = family_cover(0.8003, 1.1997, 0.05).unwrap().duration;
        assert!(abs_diff_eq!(d, 1.0, epsilon = 1e-3), "{d}");
    }

    #[test]
    fn family_cover_is_continuous_past_a_member() {
        // A band 1e-4 wider than the EI's own is covered by about the EI
        // (eq. 3, one period, scaled to the band's low edge): within 0.1 %,
        // not half way to the two-hump EI (1.2 T here).
        let d = family_cover(0.8003, 1.1998, 0.05).unwrap().duration;
        assert!(abs_diff_eq!(d, 1.0, epsilon = 1e-3), "{d}");
        let two_hump = families::multi_hump_ei(2, 0.05).unwrap();
        let ins = crate::sensitivity::Curve::new(&two_hump, 2.0 * PI, 0.0).insensitivity(0.05);
        assert!(two_hump.duration() * ins.low / 0.8003 > 1.15);
    }
}
