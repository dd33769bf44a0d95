//! The exact-path strategy: from each seed, Newton (with continuation from a
//! solved start model, step halving on failure) and Levenberg-Marquardt as the
//! fallback; then acceptance (ordered times and features, amplitude bounds,
//! humps that are maxima) and the choice of the shortest acceptable solution.

use std::f64::consts::PI;

use super::lm::levenberg_marquardt;
use super::newton::{newton, solve_linear, NewtonSettings};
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
    let mut seeds = problem.seeds.clone();
    if let Some(base) = &problem.base {
        if let Ok(solution) = solve_exact(base, control, band) {
            seeds.extend(seeds_from_base(&problem.model, &solution));
        }
    }
    solve_seeds(problem, &seeds, control, band)
}

/// Solves `problem` from `seeds` (in place of its own seeds and its base's),
/// then from its fallback seeds if none gave an acceptable solution.
pub(crate) fn solve_seeds(
    problem: &ExactProblem,
    seeds: &[Seed],
    control: Control<'_>,
    band: &dyn BandSeeds,
) -> Result<ExactSolution, SolveError> {
    let model = &problem.model;
    let settings = NewtonSettings {
        tolerance: problem.tolerance,
        ..NewtonSettings::default()
    };
    let mut accepted: Vec<Attempt> = Vec::new();
    let mut rejected: Vec<String> = Vec::new();
    let mut best_residual = f64::INFINITY;
    let mut stalled_at: Option<f64> = None;
    let mut tried = 0;
    for seed in seeds {
        if control.expired() {
            return Err(control.stopped(tried));
        }
        tried += 1;
        control.report(Progress::Seed {
            tried,
            total: seeds.len(),
        });
        let (lm_first, bounds) = (problem.levenberg_marquardt_first, problem.bounds);
        let attempt = match &seed.start {
            Some(start) if start != model => {
                local(start, &seed.x, settings, lm_first, bounds, control).and_then(|a| {
                    // Continuing from a start solution out of order only finds
                    // an out-of-order target.
                    if !ordered(start, &a.x) {
                        return Err(Failure {
                            rejected: Some(OUT_OF_ORDER.into()),
                            ..Failure::residual(a.residual)
                        });
                    }
                    continuation(start, model, &a.x, settings, lm_first, bounds, control).map(
                        |mut c| {
                            c.iterations += a.iterations;
                            c
                        },
                    )
                })
            }
            _ => local(model, &seed.x, settings, lm_first, bounds, control),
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
    if accepted.is_empty() {
        if let Some(a) = from_fallback_seeds(problem, settings, control, band) {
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
    settings: NewtonSettings,
    control: Control<'_>,
    band: &dyn BandSeeds,
) -> Option<Attempt> {
    let model = &problem.model;
    (0..problem.band_seeds.len()).find_map(|k| {
        let seed = band.fallback(problem, k, control)?;
        let attempt = local(
            model,
            &seed.x,
            settings,
            problem.levenberg_marquardt_first,
            problem.bounds,
            control,
        )
        .ok()?;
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

/// Newton from `x0`; Levenberg-Marquardt and a Newton polish if that fails
/// (the run ends once it is heading for a point that is not [`plausible`]
/// under `bounds`). `Err` carries the best residual reached.
fn local(
    model: &ExactModel,
    x0: &[f64],
    settings: NewtonSettings,
    lm_first: bool,
    bounds: AmplitudeBounds,
    control: Control<'_>,
) -> Result<Attempt, Failure> {
    let mut best = f64::INFINITY;
    if !lm_first {
        let r = newton(model, x0, settings);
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
        best = r.residual;
    }
    // Big systems get fewer evaluations per unknown: the total stays bounded.
    let patience = (LM_BUDGET / model.unknowns().max(1)).clamp(LM_MIN_PATIENCE, LM_PATIENCE);
    let admissible = |x: &[f64]| plausible(model, bounds, x);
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
    settings: NewtonSettings,
    lm_first: bool,
    bounds: AmplitudeBounds,
    control: Control<'_>,
) -> Result<Attempt, Failure> {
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
                return local(target, &x, settings, lm_first, bounds, control)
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
