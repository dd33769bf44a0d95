//! Families over a damping range (and optionally a limit range), and
//! polynomial fits of them in the style of Table 1, honest about their error.
//!
//! A sweep solves each member from the previous one: the EI family's spec is
//! compiled to its exact problem, seeded with the previous member's model and
//! solution (so the solver continues from there), solved, and certified by
//! [`crate::certify`]. Closed forms (the ZV family, MZV) come from
//! [`crate::builtin`]. The members are cut into chunks of [`CHUNK`]
//! consecutive ones, each solved in order from a cold start, and the chunks
//! run in parallel (rayon): the output order and every number are the same
//! for any number of threads.
//!
//! A fit ([`fit`]) is a least-squares polynomial in the damping ratio for every
//! impulse time and amplitude. Its errors are measured, not estimated: at every
//! swept damping *and* every midpoint between two (where the exact member is
//! solved too), the fitted shaper (amplitudes divided by their sum, as firmware
//! normalises them) is held to the exact member's certificate region, and the
//! largest `V - limit` there is the fit's hump excess.
//!
//! Times are in periods of the undamped mode (T = 1/f) throughout.
//!
//! ```
//! use inshape::builtin::Family;
//! use inshape::sweep::{self, SweepRequest};
//!
//! let req = SweepRequest::new(Family::Ei(2), vec![0.0, 0.05, 0.1]);
//! let sweeps = sweep::sweep(&req, &mut |_, _| {}).unwrap();
//! assert_eq!(sweeps[0].rows.len(), 3);
//! assert!(sweeps[0].rows.iter().all(|r| r.certificate.passed));
//! ```

use std::sync::OnceLock;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::builtin::{self, BuiltinRequest, Family, DEFAULT_LIMIT};
use crate::certify::{certify, certify_reusing, Certificate, Requirements};
use crate::compile;
use crate::error::Error;
use crate::hybrid::solve_exact;
use crate::model::{DesignedCurve, Model};
use crate::model::{ExactModel, Seed};
use crate::options::DesignOptions;
use crate::sensitivity::{HumpScan, MIN_LIMIT};
use crate::shaper::Shaper;
use crate::solve::{Control, SolveError, SolveReport};
use crate::spec::{Prefer, Spec};

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SweepRequest {
    /// The family (`Family::Ei(n)` for n humps).
    pub family: Family,
    /// Damping ratios, in the order they are solved (ascending is best).
    pub dampings: Vec<f64>,
    /// Vibration limits of the EI family (empty: its default 0.05; must be
    /// empty for other families).
    pub limits: Vec<f64>,
    /// Also solve the midpoint between consecutive dampings (what [`fit`]
    /// checks a fit at, besides the rows).
    pub midpoints: bool,
}

impl SweepRequest {
    /// `family` over `dampings` at the default limit, with midpoints.
    pub fn new(family: Family, dampings: Vec<f64>) -> Self {
        Self {
            family,
            dampings,
            limits: Vec::new(),
            midpoints: true,
        }
    }
}

/// One solved member.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// Damping ratio.
    pub damping: f64,
    /// The shaper, times in periods.
    pub shaper: Shaper,
    /// Its certificate against the family's spec at this damping.
    pub certificate: Certificate,
    /// The solver's report (`None` for closed forms).
    pub report: Option<SolveReport>,
    /// What the certificate checked (kept to judge fits against).
    requirements: Requirements,
}

/// A family at one limit over the damping range.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Family name.
    pub family: String,
    /// The limit V (`None` for families without one).
    pub limit: Option<f64>,
    /// One row per requested damping, in request order.
    pub rows: Vec<SweepRow>,
    /// Midpoint members (between consecutive rows), solved for fit checks.
    midpoints: Vec<SweepRow>,
    /// Why the sweep stopped before its last damping (the first member that
    /// could not be solved, e.g. where the family ends); the rows before it
    /// are kept.
    pub stopped: Option<String>,
    /// When the sweep stopped at the end of its path and another branch of
    /// the family is certified at that damping: the request that designs it
    /// (at 1 Hz; times scale with the period). A front end shows it in its
    /// own terms after [`Self::stopped`] (the command line as a `design`
    /// command).
    pub other_branch: Option<BuiltinRequest>,
    /// Whether it stopped because the time limit passed or the caller
    /// cancelled (then no later limit was swept either).
    pub timed_out: bool,
}

fn usage(message: String, help: &str) -> Error {
    Error::Usage {
        message,
        help: help.into(),
    }
}

/// Most members (rows plus midpoints) one sweep may solve.
pub const MAX_MEMBERS: usize = 20_000;

/// Solves the family at every damping (and every limit), each member
/// warm-started from the previous one within its chunk of [`CHUNK`], chunks
/// in parallel. `progress(done, total)` is called on the calling thread as
/// members (midpoints included) finish, a wave of chunks at a time.
///
/// ```
/// use inshape::builtin::Family;
/// use inshape::sweep::{sweep, SweepRequest};
///
/// let request = SweepRequest::new(Family::Ei(2), vec![0.0, 0.05, 0.1]);
/// let sweeps = sweep(&request, &mut |_done, _total| {})?;
/// let rows = &sweeps[0].rows;
/// assert_eq!(rows.len(), 3);
/// assert!(rows.iter().all(|r| r.certificate.passed && r.shaper.len() == 4));
/// // Undamped, the member is the paper's closed form (eq. 16), times in periods.
/// let closed = inshape::families::two_hump_ei(0.05)?;
/// let same = |a: f64, b: f64| (a - b).abs() < 1e-6;
/// assert!(rows[0].shaper.times().into_iter().zip(closed.times()).all(|(a, b)| same(a, b)));
/// # Ok::<(), inshape::Error>(())
/// ```
pub fn sweep(
    req: &SweepRequest,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<Sweep>, Error> {
    sweep_with(req, &DesignOptions::default(), progress)
}

/// [`sweep`] under `options`' time limit and cancel flag: a sweep that runs
/// out of time keeps the members solved so far and is marked
/// [`Sweep::timed_out`] (an `Err` if not even its first member was solved).
pub fn sweep_with(
    req: &SweepRequest,
    options: &DesignOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<Sweep>, Error> {
    let control = options.control();
    // Below the floor the humps merge. A single limit is the built-in's
    // `limit` and is refused by its own check below; a range is refused here
    // under its own name.
    let range_floor = (req.limits.len() > 1)
        .then(|| req.limits.iter().find(|&&v| v < MIN_LIMIT))
        .flatten();
    if let Some(v) = range_floor {
        return Err(usage(
            format!(
                "`limits` reaches {}, below {MIN_LIMIT:e}: the family's humps merge into one and the solvers resolve no finer",
                crate::readable::number(*v)
            ),
            &format!("start the `limits` range at {MIN_LIMIT:e} or more"),
        ));
    }
    if req.dampings.is_empty() {
        return Err(usage(
            "no damping ratios to sweep".into(),
            "give e.g. `damping` = 0:0.3:0.01",
        ));
    }
    let is_ei = matches!(req.family, Family::Ei(_));
    if !is_ei && !req.limits.is_empty() {
        return Err(usage(
            format!(
                "a limit applies to the EI family, not `{}`",
                req.family.name()
            ),
            "drop `limit`/`limits`: ZV-type shapers have zero vibration at the model frequency",
        ));
    }
    let limits: Vec<Option<f64>> = if !is_ei {
        vec![None]
    } else if req.limits.is_empty() {
        vec![Some(DEFAULT_LIMIT)]
    } else {
        req.limits.iter().map(|&v| Some(v)).collect()
    };
    // Validate every parameter once, through the built-in's own checks.
    for &z in &req.dampings {
        for &v in &limits {
            let mut r = BuiltinRequest::new(req.family, 1.0).with_damping(z);
            r.limit = v;
            builtin::resolve(&r)?;
        }
    }
    let per_limit = if req.midpoints {
        2 * req.dampings.len() - 1
    } else {
        req.dampings.len()
    };
    let members = per_limit * limits.len();
    if members > MAX_MEMBERS {
        return Err(usage(
            format!("the sweep has {members} members (with midpoints), more than {MAX_MEMBERS}"),
            "use a coarser `damping` step",
        ));
    }
    // Solve order per limit: row 0, midpoint 0-1, row 1, ...
    let mut chain: Vec<f64> = Vec::with_capacity(per_limit);
    for (k, &z) in req.dampings.iter().enumerate() {
        if k > 0 && req.midpoints {
            chain.push(0.5 * (req.dampings[k - 1] + z));
        }
        chain.push(z);
    }
    let tasks: Vec<(Option<f64>, &[f64])> = limits
        .iter()
        .flat_map(|&limit| chain.chunks(CHUNK).map(move |c| (limit, c)))
        .collect();
    let total = members;
    let mut solved = solve_chunks(req.family, &tasks, members, control, progress).into_iter();
    let mut out = Vec::with_capacity(limits.len());
    let mut done = 0;
    for &limit in &limits {
        let mut members = Vec::with_capacity(chain.len());
        let mut stopped = None;
        let mut other_branch = None;
        let mut timed_out = false;
        for chunk in solved.by_ref().take(chain.len().div_ceil(CHUNK)) {
            if stopped.is_some() {
                continue;
            }
            for (z, result) in chunk {
                match result {
                    Ok(row) => {
                        members.push(row);
                        done += 1;
                    }
                    Err(
                        e
                        @ Error::Solve(SolveError::TimedOut { .. } | SolveError::Cancelled { .. }),
                    ) => {
                        if members.is_empty() && out.is_empty() {
                            return Err(e);
                        }
                        stopped = Some(format!(
                            "at damping {z} after {done} of {total} members: {e}"
                        ));
                        timed_out = true;
                        break;
                    }
                    // The first member is the sweep's own problem: nothing to keep.
                    Err(e) if members.is_empty() => return Err(e),
                    Err(e) => {
                        let (reason, other) = end_of_path(req.family, z, limit, &e, control);
                        (stopped, other_branch) = (Some(reason), other);
                        break;
                    }
                }
            }
        }
        let (mut rows, mut midpoints) = (Vec::new(), Vec::new());
        let stride = if req.midpoints { 2 } else { 1 };
        for (k, row) in members.into_iter().enumerate() {
            if k % stride == 0 {
                rows.push(row);
            } else {
                midpoints.push(row);
            }
        }
        out.push(Sweep {
            family: req.family.name(),
            limit,
            rows,
            midpoints,
            stopped,
            other_branch,
            timed_out,
        });
        if timed_out {
            break;
        }
    }
    Ok(out)
}

/// Why the path of warm-started members ended at `damping` with `e`.
///
/// Rows stay on one solution path (a fit across branches would mix
/// unrelated shapers), so the sweep stops here. Past a fold another branch
/// may exist: the branch search runs once, at this member only, and the
/// message says either that a certified design exists there (with the
/// request that designs it) or, with the search's own refusal, that the
/// family ends.
fn end_of_path(
    family: Family,
    damping: f64,
    limit: Option<f64>,
    e: &Error,
    control: Control<'_>,
) -> (String, Option<BuiltinRequest>) {
    let path_error = match e {
        Error::Solve(SolveError::EndOfFamily { ends_at, .. }) => Some(*ends_at),
        _ => None,
    };
    let refused = || (format!("at damping {damping}: {e}"), None);
    let Some(ends_at) = path_error else {
        return refused();
    };
    let spec = builtin::spec_for(family, 1.0, damping, limit);
    let Ok(Model::Exact(problem)) = compile::compile(&spec) else {
        return refused();
    };
    match crate::branches::best_exact(&spec, &problem, Prefer::Duration, control) {
        Ok((s, req)) if matches!(family, Family::Ei(_)) && certify(&s.shaper, &req).passed => (
            format!(
                "at damping {damping}: end of this path (continued from the damping before, it folds near damping {ends_at:.4}); a certified design of {:.4} T on another branch exists at damping {damping}",
                s.shaper.duration(),
            ),
            Some(
                BuiltinRequest::new(family, 1.0)
                    .with_damping(damping)
                    .with_limit(limit.unwrap_or(DEFAULT_LIMIT)),
            ),
        ),
        Err(search) => (format!("at damping {damping}: {search}"), None),
        Ok(_) => refused(),
    }
}

/// Members solved in order from one cold start, each warm-started from the
/// one before: the unit of work of a parallel sweep. Fixed rather than
/// derived from the thread count, so that every member's numbers are the
/// same for any number of threads.
pub const CHUNK: usize = 16;

/// One chunk's members with their dampings, up to and including the first
/// that could not be solved.
type Chunk = Vec<(f64, Result<SweepRow, Error>)>;

/// Solves the chunks in parallel (rayon, in the current thread pool) and
/// returns them in order. They run in waves of a few chunks per thread, after
/// each of which the calling thread reports progress.
fn solve_chunks(
    family: Family,
    tasks: &[(Option<f64>, &[f64])],
    members: usize,
    control: Control<'_>,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<Chunk> {
    let wave = 4 * rayon::current_num_threads().max(1);
    let mut out = Vec::with_capacity(tasks.len());
    let mut done = 0;
    for batch in tasks.chunks(wave) {
        let solved = solve_wave(family, batch, control);
        done += solved
            .iter()
            .flatten()
            .filter(|(_, member)| member.is_ok())
            .count();
        progress(done, members);
        out.extend(solved);
    }
    out
}

/// One wave of chunks: the chains of warm starts in parallel, and each
/// solved member's certificate as a task of its own, spawned as soon as the
/// member is solved (no warm start needs it). A thread whose chains are done
/// certifies the members of the others, so the wave ends about together on
/// every thread; every number is what the chain alone would give.
fn solve_wave(family: Family, batch: &[(Option<f64>, &[f64])], control: Control<'_>) -> Vec<Chunk> {
    let rows: Vec<Vec<OnceLock<SweepRow>>> = batch
        .iter()
        .map(|(_, dampings)| dampings.iter().map(|_| OnceLock::new()).collect())
        .collect();
    let mut chains: Vec<Vec<(f64, Result<(), Error>)>> = batch.iter().map(|_| Vec::new()).collect();
    rayon::scope(|scope| {
        for ((chain, rows), &(limit, dampings)) in chains.iter_mut().zip(&rows).zip(batch) {
            scope.spawn(move |scope| {
                *chain = solve_chunk(family, limit, dampings, control, &mut |k, member| {
                    scope.spawn(move |_| {
                        let _ = rows[k].set(member.certified());
                    });
                });
            });
        }
    });
    chains
        .into_iter()
        .zip(rows)
        .map(|(chain, rows)| {
            chain
                .into_iter()
                .zip(rows)
                .map(|((z, result), row)| {
                    let row = |()| row.into_inner().expect("the scope ran every certificate");
                    (z, result.map(row))
                })
                .collect()
        })
        .collect()
}

/// Solves `dampings` in order, each member warm-started from the one before,
/// up to and including the first that could not be solved; the `k`-th
/// solved member goes to `certify(k, member)`.
fn solve_chunk(
    family: Family,
    limit: Option<f64>,
    dampings: &[f64],
    control: Control<'_>,
    certify: &mut dyn FnMut(usize, Member),
) -> Vec<(f64, Result<(), Error>)> {
    let mut warm: Option<(ExactModel, Vec<f64>)> = None;
    let mut out = Vec::with_capacity(dampings.len());
    for (k, &z) in dampings.iter().enumerate() {
        let result = if control.expired() {
            Err(Error::Solve(control.stopped(0)))
        } else {
            member(family, z, limit, &mut warm, control)
        };
        let failed = result.is_err();
        out.push((z, result.map(|m| certify(k, m))));
        if failed {
            break;
        }
    }
    out
}

/// A solved member, its certificate possibly still to make.
struct Member {
    damping: f64,
    shaper: Shaper,
    requirements: Requirements,
    report: Option<SolveReport>,
    /// A closed form's certificate, made with its design (`None`: to make).
    certificate: Option<Certificate>,
    /// The exact solver's acceptance scans, to hand on to the certificate.
    scans: Vec<HumpScan>,
}

impl Member {
    fn certified(self) -> SweepRow {
        let certificate = self
            .certificate
            .unwrap_or_else(|| certify_reusing(&self.shaper, &self.requirements, &self.scans));
        SweepRow {
            damping: self.damping,
            shaper: self.shaper,
            certificate,
            report: self.report,
            requirements: self.requirements,
        }
    }
}

/// One member: a closed form, or the exact system warm-started from `warm`
/// (the previous member's model and solution), which it then replaces.
fn member(
    family: Family,
    damping: f64,
    limit: Option<f64>,
    warm: &mut Option<(ExactModel, Vec<f64>)>,
    control: Control<'_>,
) -> Result<Member, Error> {
    if !matches!(family, Family::Ei(_)) {
        let d = builtin::builtin(&BuiltinRequest::new(family, 1.0).with_damping(damping))?;
        let spec = builtin::spec_for(family, 1.0, damping, None);
        return Ok(Member {
            damping,
            shaper: d.shaper,
            requirements: compile::requirements(&spec, &[DesignedCurve::default()]),
            report: None,
            certificate: Some(d.certificate),
            scans: Vec::new(),
        });
    }
    let spec: Spec = builtin::spec_for(family, 1.0, damping, limit);
    spec.validate()?;
    let Model::Exact(mut problem) = compile::compile(&spec)? else {
        return Err(usage(
            "the family did not compile to one exact system".into(),
            "report this as a bug",
        ));
    };
    let defaults = problem.seeds.clone();
    let solution = match warm.take() {
        Some((model, x)) => {
            problem.seeds = vec![Seed {
                start: Some(model),
                x,
            }];
            problem.first_acceptable = true;
            // Fall back to the compiler's own seeds if the warm start fails;
            // if both fail, the warm start's error says where the family
            // ends along the sweep.
            solve_exact(&problem, control).or_else(|warm_error| {
                if control.expired() {
                    return Err(control.stopped(0));
                }
                problem.seeds = defaults;
                solve_exact(&problem, control).map_err(|_| warm_error)
            })?
        }
        None => solve_exact(&problem, control)?,
    };
    let p = &solution.point;
    *warm = Some((
        problem.model.clone(),
        problem.model.pack(&p.times, &p.amplitudes, &p.frequencies),
    ));
    let requirements = compile::requirements(&spec, &[solution.designed_curve(0)]);
    Ok(Member {
        damping,
        shaper: solution.shaper,
        requirements,
        report: Some(solution.report),
        certificate: None,
        scans: solution.scans,
    })
}

/// A polynomial fit of a sweep, with its measured errors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// Polynomial degree in the damping ratio.
    pub degree: usize,
    /// Coefficients `M0, M1, ...` (ascending powers of zeta).
    pub coefficients: FitCoefficients,
    /// Largest |fitted - exact| amplitude over the checked dampings.
    pub max_amplitude_error: f64,
    /// Largest |fitted - exact| time over the checked dampings, periods.
    pub max_time_error: f64,
    /// Largest `V - limit` of the fitted shaper over the checked dampings, in
    /// the exact member's certificate region (negative: below the limit;
    /// `None` for families without a limit).
    pub max_hump_excess: Option<f64>,
    /// Every checked damping (rows and midpoints) with its errors.
    pub checked: Vec<FitCheck>,
}

/// Fit coefficients, one row per impulse time (t2..tn) and amplitude (A1..An).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitCoefficients {
    /// `t_i = sum_k times[i-2][k] zeta^k` (periods), for i = 2..n.
    pub times: Vec<Vec<f64>>,
    /// `A_i = sum_k amplitudes[i-1][k] zeta^k`, for i = 1..n.
    pub amplitudes: Vec<Vec<f64>>,
}

/// The fit's errors at one damping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitCheck {
    /// Damping ratio.
    pub damping: f64,
    /// Whether this damping is a sweep row (false: a midpoint).
    pub row: bool,
    /// Largest amplitude error.
    pub amplitude_error: f64,
    /// Largest time error, periods.
    pub time_error: f64,
    /// Worst `V - limit` of the fitted shaper in the exact region.
    pub hump_excess: Option<f64>,
}

impl FitCoefficients {
    /// The fitted (raw, unnormalised) times and amplitudes at `damping`.
    pub fn evaluate(&self, damping: f64) -> (Vec<f64>, Vec<f64>) {
        let poly = |c: &Vec<f64>| c.iter().rev().fold(0.0, |acc, m| acc * damping + m);
        let times = std::iter::once(0.0)
            .chain(self.times.iter().map(poly))
            .collect();
        (times, self.amplitudes.iter().map(poly).collect())
    }

    /// The fitted shaper at `damping`, amplitudes divided by their sum.
    pub fn shaper(&self, damping: f64) -> Result<Shaper, Error> {
        let (t, a) = self.evaluate(damping);
        let s = Shaper::from_parts(&t, &a)
            .and_then(|s| s.normalized())
            .map_err(|e| {
                usage(
                    format!("the fitted shaper at damping {damping} is not a shaper: {e}"),
                    "use a higher `fit` degree or a finer `damping` step",
                )
            })?;
        Ok(s)
    }
}

/// Least-squares polynomial `coefficients` of `degree` through `(x, y)`.
fn polyfit(x: &[f64], y: &[f64], degree: usize) -> Vec<f64> {
    let a = DMatrix::from_fn(x.len(), degree + 1, |i, k| x[i].powi(k as i32));
    let b = DVector::from_column_slice(y);
    // SVD least squares: well-posed for distinct dampings and degree < rows.
    a.svd(true, true)
        .solve(&b, 1e-14)
        .map(|c| c.iter().copied().collect())
        .unwrap_or_else(|_| vec![f64::NAN; degree + 1])
}

/// Fits every time and amplitude of the sweep's rows with a polynomial of
/// `degree` in the damping, and measures the fit at every row and every
/// midpoint the sweep solved ([`SweepRequest::midpoints`]).
pub fn fit(sweep: &Sweep, degree: usize) -> Result<Fit, Error> {
    let rows = &sweep.rows;
    if degree > 12 {
        return Err(usage(
            format!("`fit` = {degree} is too high a degree"),
            "use a degree up to 12 (Table 1 uses 3)",
        ));
    }
    if rows.len() <= degree {
        return Err(usage(
            format!(
                "a degree-{degree} fit needs at least {} dampings, the sweep has {}",
                degree + 1,
                rows.len()
            ),
            "use a finer `damping` step or a lower `fit` degree",
        ));
    }
    let n = rows[0].shaper.len();
    if rows.iter().any(|r| r.shaper.len() != n) {
        return Err(usage(
            "the members have different impulse counts; a fit needs one layout".into(),
            "sweep a single family",
        ));
    }
    let z: Vec<f64> = rows.iter().map(|r| r.damping).collect();
    let column =
        |f: &dyn Fn(&Shaper) -> f64| -> Vec<f64> { rows.iter().map(|r| f(&r.shaper)).collect() };
    let coefficients = FitCoefficients {
        times: (1..n)
            .map(|i| polyfit(&z, &column(&|s: &Shaper| s.times()[i]), degree))
            .collect(),
        amplitudes: (0..n)
            .map(|i| polyfit(&z, &column(&|s: &Shaper| s.amplitudes()[i]), degree))
            .collect(),
    };
    if coefficients
        .times
        .iter()
        .chain(&coefficients.amplitudes)
        .flatten()
        .any(|c| !c.is_finite())
    {
        return Err(usage(
            "the fit is singular".into(),
            "use distinct dampings and a lower degree",
        ));
    }
    // Each member's check is independent: in parallel, collected in order.
    use rayon::prelude::*;
    let members: Vec<(&SweepRow, bool)> = rows
        .iter()
        .map(|r| (r, true))
        .chain(sweep.midpoints.iter().map(|r| (r, false)))
        .collect();
    let mut checked = members
        .par_iter()
        .map(|&(row, is_row)| {
            let (t, a) = coefficients.evaluate(row.damping);
            let max_diff = |x: &[f64], y: Vec<f64>| {
                x.iter()
                    .zip(y)
                    .map(|(p, q)| (p - q).abs())
                    .fold(0.0, f64::max)
            };
            let fitted = coefficients.shaper(row.damping)?;
            let hump_excess = sweep.limit.map(|limit| {
                let c = certify(&fitted, &row.requirements);
                c.curve.first().map_or(f64::NAN, |r| r.worst_value - limit)
            });
            Ok(FitCheck {
                damping: row.damping,
                row: is_row,
                amplitude_error: max_diff(&a, row.shaper.amplitudes()),
                time_error: max_diff(&t, row.shaper.times()),
                hump_excess,
            })
        })
        .collect::<Vec<Result<FitCheck, Error>>>()
        // The first failure in order, whichever thread met it first.
        .into_iter()
        .collect::<Result<Vec<FitCheck>, Error>>()?;
    checked.sort_by(|a, b| a.damping.total_cmp(&b.damping));
    let max =
        |f: &dyn Fn(&FitCheck) -> f64| checked.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    Ok(Fit {
        degree,
        max_amplitude_error: max(&|c| c.amplitude_error),
        max_time_error: max(&|c| c.time_error),
        max_hump_excess: sweep
            .limit
            .map(|_| max(&|c| c.hump_excess.unwrap_or(f64::NEG_INFINITY))),
        coefficients,
        checked,
    })
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;
    use crate::sensitivity::Curve;

    /// The certificate of every member takes its region's humps from the
    /// exact solver's acceptance scan; certifying the member afresh (its own
    /// dense scan) gives the same certificate, number for number.
    #[test]
    fn members_certified_with_the_solvers_scan_equal_fresh_certificates() {
        let req = SweepRequest::new(Family::Ei(3), vec![0.0, 0.06, 0.12, 0.18]);
        let sweeps = sweep(&req, &mut |_, _| {}).unwrap();
        let members = sweeps[0].rows.iter().chain(&sweeps[0].midpoints);
        assert_eq!(members.clone().count(), 7);
        for row in members {
            assert!(row.certificate.passed, "damping {}", row.damping);
            assert_eq!(certify(&row.shaper, &row.requirements), row.certificate);
        }
        // The scan handed on is the one of the certificate's own region.
        let mut warm = None;
        let control = DesignOptions::default();
        let spec = builtin::spec_for(Family::Ei(3), 1.0, 0.12, None);
        let Ok(Model::Exact(problem)) = compile::compile(&spec) else {
            panic!("ei3 compiles to an exact system");
        };
        let solution = solve_exact(&problem, control.control()).unwrap();
        let requirements = compile::requirements(&spec, &[solution.designed_curve(0)]);
        let region = &requirements.curve[0];
        let curve = Curve::new(
            &solution.shaper,
            2.0 * PI * region.mode_ratio,
            region.damping,
        );
        assert_eq!(solution.scans.len(), 1);
        assert!(solution.scans[0].is_of(&curve, region.low, region.high));
        assert_eq!(
            member(Family::Ei(3), 0.12, None, &mut warm, control.control())
                .unwrap()
                .certified()
                .certificate,
            certify(&solution.shaper, &requirements)
        );
    }
}
