//! Families over a damping range (and optionally a limit range), and
//! polynomial fits of them in the style of Table 1, honest about their error.
//!
//! A sweep solves each member from the previous one: the EI family's spec is
//! compiled to its exact problem, seeded with the previous member's model and
//! solution (so the solver continues from there), solved, and certified by
//! [`crate::certify`]. Closed forms (the ZV family, MZV) come from
//! [`crate::builtin`]. The members are cut into chunks of 16
//! consecutive ones, each solved in order from a cold start, and the chunks
//! run in parallel (rayon): the output order and every number are the same
//! for any number of threads.
//!
//! A fit ([`Sweep::fit`]) is a least-squares polynomial in the damping ratio for every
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
//! let sweeps = sweep::sweep(&req, &inshape::RunOptions::default()).unwrap();
//! assert_eq!(sweeps[0].rows.len(), 3);
//! assert!(sweeps[0].rows.iter().all(|r| r.certificate.passed));
//! ```

mod end;
mod fit;
mod request;
mod schedule;

use crate::builtin::{self, BuiltinRequest, Family, DEFAULT_LIMIT};
use crate::error::Error;
use crate::sensitivity::MIN_LIMIT;
use crate::solve::RunOptions;
use crate::solve::SolveError;
use end::end_of_path;
use request::usage;
use schedule::solve_chunks;

pub use fit::{Fit, FitCheck, FitCoefficients};
pub use request::{Sweep, SweepRequest, SweepRow};
pub(crate) use schedule::CHUNK;

/// Most members (rows plus midpoints) one sweep may solve.
pub(crate) const MAX_MEMBERS: usize = 20_000;

/// Solves the family at every damping (and every limit), each member
/// warm-started from the previous one within its chunk of 16, chunks
/// in parallel, under `run`'s time limit and cancel flag: a sweep that runs
/// out of time keeps the members solved so far and is marked
/// [`Sweep::timed_out`] (an `Err` if not even its first member was solved).
/// Its progress, [`Progress::Members`](crate::Progress::Members) (midpoints
/// included), comes on the calling thread a wave of chunks at a time.
///
/// ```
/// use inshape::builtin::{BuiltinRequest, Family};
/// use inshape::sweep::{sweep, SweepRequest};
///
/// let request = SweepRequest::new(Family::Ei(2), vec![0.0, 0.05, 0.1]);
/// let sweeps = sweep(&request, &inshape::RunOptions::default())?;
/// let rows = &sweeps[0].rows;
/// assert_eq!(rows.len(), 3);
/// assert!(rows.iter().all(|r| r.certificate.passed && r.shaper.len() == 4));
/// // Undamped, the member is the paper's closed form (eq. 16), times in periods.
/// let closed = inshape::builtin::builtin(&BuiltinRequest::new(Family::Ei(2), 1.0))?.shaper;
/// let same = |a: f64, b: f64| (a - b).abs() < 1e-6;
/// assert!(rows[0].shaper.times().into_iter().zip(closed.times()).all(|(a, b)| same(a, b)));
/// # Ok::<(), inshape::Error>(())
/// ```
pub fn sweep(req: &SweepRequest, run: &RunOptions) -> Result<Vec<Sweep>, Error> {
    let control = run.control();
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
    let mut solved = solve_chunks(req.family, &tasks, members, control).into_iter();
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
