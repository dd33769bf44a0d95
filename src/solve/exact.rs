//! The exact-path strategy: from each seed, Newton (with continuation from a
//! solved start model, step halving on failure) and Levenberg-Marquardt as the
//! fallback; then acceptance (ordered times and features, amplitude bounds,
//! humps that are maxima) and the choice of the shortest acceptable solution.

use std::f64::consts::PI;

use super::lm::levenberg_marquardt;
use super::newton::{newton, newton_while, solve_linear, NewtonSettings, NewtonStop};
use super::{Control, Progress, SolveError, SolveReport, SolverMethod};
use crate::model::{AmplitudeBounds, Condition, ExactModel, ExactProblem, Seed, Unpacked};
use crate::sensitivity::{limit_threshold, Curve, Terms};
use crate::shaper::Shaper;

/// A solved exact problem.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactSolution {
    /// The shaper, times in reference periods.
    pub shaper: Shaper,
    /// The solution point (times, amplitudes, feature frequencies).
    pub point: Unpacked,
    /// Ratios of the designed humps, ascending.
    pub humps: Vec<f64>,
    /// Ratios of the curve's designed zeros, ascending (extra pinned zeros excluded).
    pub zeros: Vec<f64>,
    /// How it was found.
    pub report: SolveReport,
}

/// Smallest continuation step before giving up on a seed.
const MIN_STEP: f64 = 1.0 / 4096.0;
/// Residual tolerance at intermediate continuation points.
const STEP_TOLERANCE: f64 = 1e-9;
/// Newton iteration limit within one continuation step.
const STEP_ITERATIONS: usize = 7;
/// Largest damping change of a first continuation step.
const DAMPING_STEP: f64 = 0.08;
/// Levenberg-Marquardt evaluations per seed, in total.
const LM_BUDGET: usize = 4000;
/// Fewest Levenberg-Marquardt evaluations per unknown.
const LM_MIN_PATIENCE: usize = 20;
/// Most Levenberg-Marquardt evaluations per unknown.
const LM_PATIENCE: usize = 200;
/// How far past its bounds an amplitude of a Levenberg-Marquardt iterate
/// may lie and the run still be heading for an acceptable solution (the
/// runs that reached one kept every amplitude inside its bounds at each
/// window's end, by 0.0098 of the sum at least).
const BOUNDS_SLACK: f64 = 0.02;

/// How much longer than a [`Bound`] a structured seed (the compiler's, or
/// a band solution's) may be and still be solved, and an iterate of its
/// Newton or Levenberg-Marquardt run still be heading for a solution
/// within it.
/// Continuation and Levenberg-Marquardt move a structured seed farther
/// than a generated one (issue 11's rows: from 7 % shorter to 13 %
/// longer), so a seed must shorten by a sixth to win.
pub(crate) const STRUCTURED_SLACK: f64 = 0.2;

/// The longest solution still of use (periods): in the branch search the
/// shortest certified branch so far, after a band design the band shaper
/// an exact structure must match ([`solve_within`]). Seeds that cannot
/// reach a solution within it are not solved, and runs heading past it
/// end early; a solution that comes out longer is still returned (the
/// caller judges it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bound(pub f64);

impl Bound {
    /// No bound: every solution is of use.
    pub(crate) const NONE: Self = Self(f64::INFINITY);

    /// Whether a seed (or an iterate) whose last impulse is at `duration`
    /// may still reach a solution within the bound, `slack` being how far
    /// (relative) its solve may move it.
    pub(crate) fn may_win(self, duration: f64, slack: f64) -> bool {
        duration <= self.0 * (1.0 + slack)
    }

    /// Whether a point of `model` (a structured seed, or an iterate of its
    /// run) may still be heading for a solution within the bound: its
    /// latest impulse within [`STRUCTURED_SLACK`] of it. In the runs that
    /// reached an accepted root (the shipped specs and issue 11's rows,
    /// designs and censuses), no Newton iterate and no Levenberg-Marquardt
    /// window's best point had its latest impulse more than 19.5 % past
    /// the root's duration.
    pub(crate) fn within_reach(self, model: &ExactModel, x: &[f64]) -> bool {
        self.0 == f64::INFINITY || self.may_win(latest(model, x), STRUCTURED_SLACK)
    }
}

/// The time (periods) of the latest impulse of a point of `model` (its
/// duration once the times are in order).
pub(crate) fn latest(model: &ExactModel, x: &[f64]) -> f64 {
    model.unpack(x).times.into_iter().fold(0.0, f64::max)
}

/// Why a seed produced no solution.
#[derive(Debug, Clone)]
struct Failure {
    /// Best residual reached.
    residual: f64,
    /// Largest damping continuation reached before it stalled, if it did.
    stalled_at: Option<f64>,
    /// The deadline passed.
    timed_out: bool,
    /// A solution was found but is not acceptable, for this reason.
    rejected: Option<String>,
}

const OUT_OF_ORDER: &str = "the solution's impulse times or curve features are out of order";

impl Failure {
    fn residual(residual: f64) -> Self {
        Self {
            residual,
            stalled_at: None,
            timed_out: false,
            rejected: None,
        }
    }
}

#[derive(Debug, Clone)]
struct Attempt {
    x: Vec<f64>,
    residual: f64,
    iterations: usize,
    continuation_steps: usize,
    method: SolverMethod,
    /// Damping at which continuation stalled before a direct solve took over.
    stalled_at: Option<f64>,
}

/// What the exact solvers ask of the band solvers, which sit beside them:
/// `hybrid` implements it (the cooperation in one place, above both), and
/// [`NoBandSeeds`] solves a problem from its own seeds alone.
pub(crate) trait BandSeeds: Sync {
    /// The `k`-th fallback seed of `problem` (one per entry of its
    /// `band_seeds`), tried only when the problem's own seeds found
    /// nothing; `None` when that one yields no seed.
    fn fallback(&self, problem: &ExactProblem, k: usize, control: Control<'_>) -> Option<Seed>;

    /// A seed for `model` from a shaper with its impulse count (the
    /// features read off the shaper's curve): how a band solution seeds
    /// the exact system.
    fn shaper_seed(&self, model: &ExactModel, shaper: &Shaper) -> Option<Seed>;
}

/// A solve of a problem's own seeds alone (single-seed solves inside the
/// branch search).
pub(crate) struct NoBandSeeds;

impl BandSeeds for NoBandSeeds {
    fn fallback(&self, _: &ExactProblem, _: usize, _: Control<'_>) -> Option<Seed> {
        None
    }

    fn shaper_seed(&self, _: &ExactModel, _: &Shaper) -> Option<Seed> {
        None
    }
}

/// Solves an exact problem; see the module docs for the strategy.
pub(crate) fn solve_exact(
    problem: &ExactProblem,
    control: Control<'_>,
    band: &dyn BandSeeds,
) -> Result<ExactSolution, SolveError> {
    solve_within(problem, Bound::NONE, control, band)
}

/// [`solve_exact`] when only a solution within `bound` is of use: seeds
/// longer than it by more than [`STRUCTURED_SLACK`] are not solved, and
/// Levenberg-Marquardt runs heading past it end (see [`local`]). The base
/// problem's solution is only a source of seeds: it is solved unbounded.
pub(crate) fn solve_within(
    problem: &ExactProblem,
    bound: Bound,
    control: Control<'_>,
    band: &dyn BandSeeds,
) -> Result<ExactSolution, SolveError> {
    let mut seeds = problem.seeds.clone();
    if let Some(base) = &problem.base {
        if let Ok(solution) = solve_exact(base, control, band) {
            seeds.extend(seeds_from_base(&problem.model, &solution));
        }
    }
    solve_seeds(problem, &seeds, bound, control, band)
}

/// Solves `problem` from those of `seeds` that may win against `bound` (in
/// place of its own seeds and its base's), then from its fallback seeds if
/// none gave an acceptable solution.
pub(crate) fn solve_seeds(
    problem: &ExactProblem,
    seeds: &[Seed],
    bound: Bound,
    control: Control<'_>,
    band: &dyn BandSeeds,
) -> Result<ExactSolution, SolveError> {
    let model = &problem.model;
    let runs = Runs {
        settings: NewtonSettings {
            tolerance: problem.tolerance,
            ..NewtonSettings::default()
        },
        lm_first: problem.levenberg_marquardt_first,
        bounds: problem.bounds,
        bound,
    };
    let mut accepted: Vec<Attempt> = Vec::new();
    let mut rejected: Vec<String> = Vec::new();
    let mut best_residual = f64::INFINITY;
    let mut stalled_at: Option<f64> = None;
    let mut tried = 0;
    let mut ruled_out = false;
    for seed in seeds {
        if control.expired() {
            return Err(control.stopped(tried));
        }
        if !bound.within_reach(model, &seed.x) {
            ruled_out = true;
            continue;
        }
        tried += 1;
        control.report(Progress::Seed {
            tried,
            total: seeds.len(),
        });
        let attempt = match &seed.start {
            Some(start) if start != model => {
                // The bound is the target's: the start model's solve is not judged by it.
                let unbounded = Runs {
                    bound: Bound::NONE,
                    ..runs
                };
                local(start, &seed.x, unbounded, control).and_then(|a| {
                    // Continuing from a start solution out of order only finds
                    // an out-of-order target.
                    if !ordered(start, &a.x) {
                        return Err(Failure {
                            rejected: Some(OUT_OF_ORDER.into()),
                            ..Failure::residual(a.residual)
                        });
                    }
                    continuation(start, model, &a.x, runs, control).map(|mut c| {
                        c.iterations += a.iterations;
                        c
                    })
                })
            }
            _ => local(model, &seed.x, runs, control),
        };
        match attempt {
            Ok(a) => match acceptable(model, problem, &a.x) {
                Ok(()) => {
                    accepted.push(a);
                    if problem.first_acceptable {
                        break;
                    }
                }
                Err(reason) => {
                    if let Some(d) = a.stalled_at {
                        stalled_at = Some(stalled_at.map_or(d, |s: f64| s.max(d)));
                    }
                    rejected.push(reason)
                }
            },
            Err(failure) if failure.timed_out => return Err(control.stopped(tried)),
            Err(Failure {
                rejected: Some(reason),
                ..
            }) => rejected.push(reason),
            Err(failure) => {
                best_residual = best_residual.min(failure.residual);
                if let Some(d) = failure.stalled_at {
                    stalled_at = Some(stalled_at.map_or(d, |s: f64| s.max(d)));
                }
            }
        }
    }
    // The fallback stands in for seeds that found nothing: a seed the
    // bound ruled out was not seen to fail (a long seed usually reaches a
    // long root), so then no fallback is tried.
    if accepted.is_empty() && !ruled_out {
        if let Some(a) = from_fallback_seeds(problem, runs, control, band) {
            tried += 1;
            accepted.push(a);
        }
    }
    let found = accepted.len() + rejected.len();
    let best = accepted
        .into_iter()
        .min_by(|a, b| duration(model, &a.x).total_cmp(&duration(model, &b.x)));
    let Some(best) = best else {
        if control.expired() {
            return Err(control.stopped(tried));
        }
        return Err(if let Some(ends_at) = stalled_at {
            SolveError::EndOfFamily {
                ends_at,
                target_damping: max_damping(model),
                seeds_tried: tried,
                best_residual,
            }
        } else if rejected.is_empty() {
            SolveError::NotConverged {
                best_residual,
                seeds_tried: tried,
            }
        } else {
            SolveError::NoAcceptableSolution {
                seeds_tried: tried,
                solutions_found: found,
                reason: rejected[0].clone(),
            }
        });
    };
    let point = model.unpack(&best.x);
    let shaper = Shaper::from_parts(&point.times, &point.amplitudes).map_err(|e| {
        SolveError::NoAcceptableSolution {
            seeds_tried: tried,
            solutions_found: found,
            reason: e.to_string(),
        }
    })?;
    let (humps, zeros) = designed_features(model, &point);
    Ok(ExactSolution {
        shaper,
        humps,
        zeros,
        point,
        report: SolveReport {
            method: best.method,
            iterations: best.iterations,
            residual: best.residual,
            continuation_steps: best.continuation_steps,
            seeds_tried: tried,
            solutions_found: found,
            band: None,
        },
    })
}

/// The first acceptable solution from the fallback seeds (tried only when
/// the structured seeds found nothing).
fn from_fallback_seeds(
    problem: &ExactProblem,
    runs: Runs,
    control: Control<'_>,
    band: &dyn BandSeeds,
) -> Option<Attempt> {
    let model = &problem.model;
    (0..problem.band_seeds.len()).find_map(|k| {
        let seed = band.fallback(problem, k, control)?;
        let attempt = local(model, &seed.x, runs, control).ok()?;
        acceptable(model, problem, &attempt.x).ok()?;
        Some(attempt)
    })
}

/// Time stretches applied to a base solution to seed a problem with more
/// impulses (extra zeros lengthen a shaper).
const BASE_STRETCHES: [f64; 7] = [1.0, 1.1, 1.25, 1.4, 1.6, 1.8, 0.9];

/// Seeds from the solution of a simpler problem with the same unknown
/// frequencies: its times and amplitudes linearly resampled to `model`'s
/// impulse count, stretched in time, with the features moved towards the
/// model frequency in proportion.
pub(crate) fn seeds_from_base(model: &ExactModel, base: &ExactSolution) -> Vec<Seed> {
    let n = model.impulses;
    if n < 2 || base.point.times.len() < 2 || base.point.frequencies.len() != model.frequencies {
        return Vec::new();
    }
    let times = resample(&base.point.times, n);
    let mut amplitudes = resample(&base.point.amplitudes, n);
    let sum: f64 = amplitudes.iter().sum();
    if sum.abs() > 1e-12 {
        amplitudes.iter_mut().for_each(|a| *a /= sum);
    }
    BASE_STRETCHES
        .iter()
        .map(|&stretch| {
            let t: Vec<f64> = times.iter().map(|t| t * stretch).collect();
            let f: Vec<f64> = base
                .point
                .frequencies
                .iter()
                .map(|r| 1.0 + (r - 1.0) / stretch)
                .collect();
            Seed {
                start: None,
                x: model.pack(&t, &amplitudes, &f),
            }
        })
        .collect()
}

/// `v` linearly interpolated at `n` evenly spaced positions.
fn resample(v: &[f64], n: usize) -> Vec<f64> {
    let last = v.len() - 1;
    (0..n)
        .map(|i| {
            let x = i as f64 * last as f64 / (n - 1) as f64;
            let k = (x.floor() as usize).min(last - 1);
            let f = x - k as f64;
            v[k] * (1.0 - f) + v[k + 1] * f
        })
        .collect()
}

/// Ratios of the ordered hump and zero conditions.
fn designed_features(model: &ExactModel, p: &Unpacked) -> (Vec<f64>, Vec<f64>) {
    let (mut humps, mut zeros) = (Vec::new(), Vec::new());
    for &c in &model.ordered {
        match model.conditions[c] {
            Condition::Hump { at, .. } => humps.push(model.ratio_of(at, p)),
            Condition::Zero { at, .. } => zeros.push(model.ratio_of(at, p)),
            Condition::Sum => {}
        }
    }
    (humps, zeros)
}

fn duration(model: &ExactModel, x: &[f64]) -> f64 {
    *model.unpack(x).times.last().unwrap_or(&0.0)
}

/// How a seed's runs go: Newton's settings, whether Levenberg-Marquardt
/// goes first (`method = "lm"`), the amplitude bounds a solution must meet
/// and the bound its duration must (see [`local`]).
#[derive(Debug, Clone, Copy)]
struct Runs {
    settings: NewtonSettings,
    lm_first: bool,
    bounds: AmplitudeBounds,
    bound: Bound,
}

/// Newton from `x0`; Levenberg-Marquardt and a Newton polish if that fails.
/// The seed is given up at a Newton iterate not [`Bound::within_reach`] of
/// the runs' bound, and Levenberg-Marquardt ends at a window's end whose
/// best point is not [`plausible`] under their amplitude bounds or not
/// within reach. `Err` carries the best residual reached.
fn local(
    model: &ExactModel,
    x0: &[f64],
    runs: Runs,
    control: Control<'_>,
) -> Result<Attempt, Failure> {
    let Runs {
        settings,
        lm_first,
        bounds,
        bound,
    } = runs;
    let mut best = f64::INFINITY;
    if !lm_first {
        let r = newton_while(model, x0, settings, &|x| bound.within_reach(model, x));
        if r.converged() {
            return Ok(Attempt {
                x: r.x,
                residual: r.residual,
                iterations: r.iterations,
                continuation_steps: 0,
                method: SolverMethod::Newton,
                stalled_at: None,
            });
        }
        if r.stop == NewtonStop::Abandoned {
            // Heading past the bound: the seed cannot win.
            return Err(Failure::residual(r.residual));
        }
        best = r.residual;
    }
    // Big systems get fewer evaluations per unknown: the total stays bounded.
    let patience = (LM_BUDGET / model.unknowns().max(1)).clamp(LM_MIN_PATIENCE, LM_PATIENCE);
    let admissible = |x: &[f64]| plausible(model, bounds, x) && bound.within_reach(model, x);
    let lm = levenberg_marquardt(model, x0, patience, &admissible, control);
    if lm.stopped && !lm.near_root() {
        // Heading for a rejected point, and not near any root for Newton
        // to polish (from there it would wander).
        return Err(Failure::residual(best.min(lm.residual)));
    }
    let polish = newton(model, &lm.x, settings);
    if polish.converged() {
        return Ok(Attempt {
            x: polish.x,
            residual: polish.residual,
            iterations: lm.evaluations + polish.iterations,
            continuation_steps: 0,
            method: SolverMethod::Lm,
            stalled_at: None,
        });
    }
    Err(Failure::residual(
        best.min(lm.residual).min(polish.residual),
    ))
}

/// Follows the solution `x0` of `start` to `target` by moving the
/// parameters in steps, halving a step whose Newton solve fails or leaves the
/// feature order, doubling it after a success.
fn continuation(
    start: &ExactModel,
    target: &ExactModel,
    x0: &[f64],
    runs: Runs,
    control: Control<'_>,
) -> Result<Attempt, Failure> {
    let settings = runs.settings;
    // Intermediate points need not be exact; a step that needs many
    // iterations is too long: give up early and halve it.
    let step_settings = NewtonSettings {
        max_iterations: STEP_ITERATIONS,
        tolerance: settings.tolerance.max(STEP_TOLERANCE),
    };
    let (mut s, mut h): (f64, f64) = (0.0, initial_step(start, target));
    let mut x = x0.to_vec();
    let mut slope = tangent(start, target, &x, 0.0);
    let (mut iterations, mut steps) = (0, 0);
    while s < 1.0 {
        if control.expired() {
            return Err(Failure {
                timed_out: true,
                ..Failure::residual(f64::INFINITY)
            });
        }
        let next = (s + h).min(1.0);
        let model = start.toward(target, next);
        // Euler predictor along the path's tangent.
        let guess: Vec<f64> = match &slope {
            Some(t) => x.iter().zip(t).map(|(a, d)| a + d * (next - s)).collect(),
            None => x.clone(),
        };
        let r = newton(&model, &guess, step_settings);
        iterations += r.iterations;
        if r.converged() && ordered(&model, &r.x) {
            x = r.x;
            s = next;
            steps += 1;
            h = (2.0 * h).min(1.0);
            if s < 1.0 {
                slope = tangent(start, target, &x, s);
            }
        } else {
            h *= 0.5;
            if h < MIN_STEP {
                // Last resort: a direct solve of the target from the last good point.
                // No progress at all is a failed start, not a fold of the family.
                let reached = (s > 0.0).then(|| max_damping(&start.toward(target, s)));
                return local(target, &x, runs, control)
                    .map(|mut a| {
                        a.iterations += iterations;
                        a.continuation_steps = steps;
                        a.stalled_at = reached;
                        a
                    })
                    .map_err(|f| Failure {
                        stalled_at: reached,
                        ..f
                    });
            }
        }
    }
    // Polish at the target to the full tolerance.
    let r = newton(target, &x, settings);
    iterations += r.iterations;
    if !r.converged() {
        return Err(Failure::residual(r.residual));
    }
    Ok(Attempt {
        x: r.x,
        residual: r.residual,
        iterations,
        continuation_steps: steps,
        method: SolverMethod::Newton,
        stalled_at: None,
    })
}

/// The largest damping any condition of `model` is evaluated at.
pub(crate) fn max_damping(model: &ExactModel) -> f64 {
    model
        .conditions
        .iter()
        .map(|c| match c {
            Condition::Zero { damping, .. } | Condition::Hump { damping, .. } => *damping,
            Condition::Sum => 0.0,
        })
        .fold(0.0, f64::max)
}

/// The (limit, damping) of the curve's humps, if it has any.
pub(crate) fn hump_limit(model: &ExactModel) -> Option<(f64, f64)> {
    model.conditions.iter().find_map(|c| match *c {
        Condition::Hump { limit, damping, .. } => Some((limit, damping)),
        _ => None,
    })
}

/// A first continuation step that moves no damping by more than
/// [`DAMPING_STEP`] (larger steps rarely converge and cost a failed solve).
fn initial_step(start: &ExactModel, target: &ExactModel) -> f64 {
    let change = start
        .conditions
        .iter()
        .zip(&target.conditions)
        .map(|(a, b)| match (a, b) {
            (
                Condition::Zero { damping: da, .. } | Condition::Hump { damping: da, .. },
                Condition::Zero { damping: db, .. } | Condition::Hump { damping: db, .. },
            ) => (db - da).abs(),
            _ => 0.0,
        })
        .fold(0.0, f64::max);
    (DAMPING_STEP / change).clamp(MIN_STEP, 1.0)
}

/// `dx/ds` of the solution path at `(x, s)`: `-J^-1 dF/ds`, with `dF/ds` by
/// a forward difference in the path parameter (the parameters enter
/// transcendentally; one residual evaluation is all it costs).
fn tangent(start: &ExactModel, target: &ExactModel, x: &[f64], s: f64) -> Option<Vec<f64>> {
    const DS: f64 = 1e-6;
    let here = start.toward(target, s);
    let f0 = here.residual(x);
    let f1 = start.toward(target, s + DS).residual(x);
    let rhs: Vec<f64> = f1.iter().zip(&f0).map(|(a, b)| (b - a) / DS).collect();
    solve_linear(&here.jacobian(x), &rhs)
}

/// Times strictly increasing from 0 and features strictly increasing and positive.
pub(crate) fn ordered(model: &ExactModel, x: &[f64]) -> bool {
    let p = model.unpack(x);
    let increasing = |v: &[f64]| v.windows(2).all(|w| w[1] > w[0] + 1e-9);
    let features = model.feature_ratios(&p);
    x.iter().all(|v| v.is_finite())
        && increasing(&p.times)
        && increasing(&features)
        && features.iter().all(|&r| r > 1e-9)
}

/// Whether a point may be on its way to an acceptable solution: in order
/// ([`ordered`]) and no amplitude past `bounds` by more than
/// [`BOUNDS_SLACK`] (the cheap part of [`acceptable`], with room for the
/// amplitudes still to move).
pub(crate) fn plausible(model: &ExactModel, bounds: AmplitudeBounds, x: &[f64]) -> bool {
    let slack = AmplitudeBounds {
        min: bounds.min - BOUNDS_SLACK,
        max: bounds.max + BOUNDS_SLACK,
    };
    ordered(model, x)
        && model
            .unpack(x)
            .amplitudes
            .iter()
            .all(|&a| slack.contains(a))
}

/// Why a converged point is not an acceptable shaper, if it is not.
fn acceptable(model: &ExactModel, problem: &ExactProblem, x: &[f64]) -> Result<(), String> {
    if !ordered(model, x) {
        return Err(OUT_OF_ORDER.into());
    }
    let p = model.unpack(x);
    if let Some((i, a)) = p
        .amplitudes
        .iter()
        .enumerate()
        .find(|(_, &a)| !problem.bounds.contains(a))
    {
        return Err(format!(
            "impulse {} has amplitude {a:.6}, outside the bounds [{}, {}]",
            i + 1,
            problem.bounds.min,
            problem.bounds.max
        ));
    }
    let t_ref = *p.times.last().unwrap_or(&0.0);
    for c in &model.conditions {
        if let Condition::Hump { at, damping, .. } = *c {
            let r = model.ratio_of(at, &p);
            let terms = Terms::new(&p.times, t_ref, 2.0 * PI * r, damping);
            let (q, q1, q2) = (
                terms.moment(&p.amplitudes, 0),
                terms.moment(&p.amplitudes, 1),
                terms.moment(&p.amplitudes, 2),
            );
            // d^2 |Q|^2 / dw^2 = 2 (|Q'|^2 + Re(conj(Q) Q'')) must be negative at a hump.
            if q1.norm_sqr() + (q.conj() * q2).re >= 0.0 {
                return Err(format!(
                    "the designed hump at ratio {r:.6} is a minimum of the curve, not a hump"
                ));
            }
        }
    }
    within_limit(model, &p)
}

/// Between the outermost designed zeros the curve must stay at or below the
/// hump height: a solution with an extra, higher hump there meets the
/// equations but not the spec (it would fail its certificate).
fn within_limit(model: &ExactModel, p: &Unpacked) -> Result<(), String> {
    let Some((limit, damping)) = hump_limit(model) else {
        return Ok(());
    };
    let (_, zeros) = designed_features(model, p);
    let (Some(&low), Some(&high)) = (zeros.first(), zeros.last()) else {
        return Ok(());
    };
    let shaper = Shaper::from_parts(&p.times, &p.amplitudes).map_err(|e| e.to_string())?;
    let (ratio, value) = Curve::new(&shaper, 2.0 * PI, damping).max_on(low, high);
    if value > limit_threshold(limit) {
        return Err(format!(
            "V reaches {value:.6} at ratio {ratio:.6}, above the limit {limit}, between the designed zeros"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compile::compile_curve;
    use crate::spec::{Amplitudes, CurveSpec, Mode, Spec};
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// The exact system of an undamped two-hump EI (limit 5 %).
    fn two_hump_ei(amplitudes: Amplitudes) -> ExactProblem {
        let curve = CurveSpec::humps(2, 0.05);
        let spec = Spec::new(Mode::hertz(50.0))
            .with_curve(curve.clone())
            .with_amplitudes(amplitudes);
        compile_curve(&spec, &curve, 0.0, &[]).unwrap()
    }

    /// Band seeds that count how often they are asked for.
    struct Counting(AtomicUsize);

    impl BandSeeds for Counting {
        fn fallback(&self, _: &ExactProblem, _: usize, _: Control<'_>) -> Option<Seed> {
            self.0.fetch_add(1, Ordering::SeqCst);
            None
        }

        fn shaper_seed(&self, _: &ExactModel, _: &Shaper) -> Option<Seed> {
            None
        }
    }

    #[test]
    fn a_bound_the_solution_meets_changes_nothing() {
        let problem = two_hump_ei(Amplitudes::Positive);
        let control = Control::unlimited();
        let free = solve_exact(&problem, control, &NoBandSeeds).unwrap();
        // The undamped two-hump EI: impulses half a period apart, 1.5 T.
        let times = free.shaper.times();
        for (t, want) in times.iter().zip([0.0, 0.5, 1.0, 1.5]) {
            assert!((t - want).abs() < 1e-9, "{times:?}");
        }
        let bounded = solve_within(&problem, Bound(1.5), control, &NoBandSeeds).unwrap();
        assert_eq!(bounded, free);
    }

    #[test]
    fn seeds_that_cannot_reach_the_bound_are_not_solved() {
        // The closed-form seed lasts 1.5 T, past 1.2 times a bound of 1.2 T
        // (1.44 T): nothing is solved.
        let problem = two_hump_ei(Amplitudes::Positive);
        let seeds = problem.seeds.iter().map(|s| latest(&problem.model, &s.x));
        assert_eq!(seeds.collect::<Vec<f64>>(), [1.5]);
        let control = Control::unlimited();
        match solve_within(&problem, Bound(1.2), control, &NoBandSeeds) {
            Err(SolveError::NotConverged { seeds_tried, .. }) => assert_eq!(seeds_tried, 0),
            other => panic!("{other:?}"),
        }
        // At 1.25 T (reach 1.5 T) it is solved as without a bound.
        let reached = solve_within(&problem, Bound(1.25), control, &NoBandSeeds).unwrap();
        assert!((reached.shaper.duration() - 1.5).abs() < 1e-9);
    }

    #[test]
    fn a_seed_heading_past_the_bound_is_given_up() {
        // The closed form shrunk to 0.95 of its times (1.425 T): Newton
        // goes back to the 1.5 T root. Under a bound of 1.2 T the seed is
        // within reach (1.44 T), but Newton passes that on its way there,
        // and the seed is given up.
        let mut problem = two_hump_ei(Amplitudes::Positive);
        let model = &problem.model;
        let p = model.unpack(&problem.seeds[0].x);
        let times: Vec<f64> = p.times.iter().map(|t| 0.95 * t).collect();
        problem.seeds = vec![Seed {
            start: None,
            x: model.pack(&times, &p.amplitudes, &p.frequencies),
        }];
        let control = Control::unlimited();
        let free = solve_exact(&problem, control, &NoBandSeeds).unwrap();
        assert!((free.shaper.duration() - 1.5).abs() < 1e-9);
        assert_eq!(free.report.method, SolverMethod::Newton);
        assert!(Bound(1.2).within_reach(&problem.model, &problem.seeds[0].x));
        match solve_within(&problem, Bound(1.2), control, &NoBandSeeds) {
            Err(SolveError::NotConverged { seeds_tried, .. }) => assert_eq!(seeds_tried, 1),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_fallback_is_asked_for_only_when_every_seed_was_tried() {
        // Unity amplitudes: eight evenly spaced starts, and three band
        // problems as the fallback. A seed that cannot converge (not a
        // number) fails; alone, the fallback is asked for, once per band
        // problem. With the starts behind it all ruled out by the bound, it
        // is not (they were not seen to fail).
        let mut problem = two_hump_ei(Amplitudes::Unity);
        assert_eq!(problem.band_seeds.len(), 3);
        let starts = std::mem::take(&mut problem.seeds);
        let shortest = starts
            .iter()
            .map(|s| latest(&problem.model, &s.x))
            .fold(f64::INFINITY, f64::min);
        let failing = Seed {
            start: None,
            x: vec![f64::NAN; problem.model.unknowns()],
        };
        problem.seeds = vec![failing];
        let band = Counting(AtomicUsize::new(0));
        assert!(solve_within(&problem, Bound::NONE, Control::unlimited(), &band).is_err());
        assert_eq!(band.0.load(Ordering::SeqCst), 3);
        problem.seeds.extend(starts);
        let band = Counting(AtomicUsize::new(0));
        let bound = Bound(0.99 * shortest / (1.0 + STRUCTURED_SLACK));
        match solve_within(&problem, bound, Control::unlimited(), &band) {
            Err(SolveError::NotConverged { seeds_tried, .. }) => assert_eq!(seeds_tried, 1),
            other => panic!("{other:?}"),
        }
        assert_eq!(band.0.load(Ordering::SeqCst), 0);
    }
}
