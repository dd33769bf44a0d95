//! The certified branches a spec admits: every distinct solution of its
//! exact system that the branch search (`solve::branches`) finds, each
//! certified once against the spec's requirements, sorted by duration.
//!
//! [`design`](crate::design()) returns one of them (the shortest, or the
//! most insensitive with `prefer = "insensitivity"`); [`branches`] returns
//! them all, so a user can pick a longer one with, say, only positive
//! amplitudes or a wider insensitivity.
//!
//! ```
//! use inshape::spec::{CurveSpec, Mode, Spec, ZeroSpec};
//!
//! // Two-hump EI, V = 5 %, with an extra zero at 2.7 times the mode.
//! let curve = CurveSpec::humps(2, 0.05).with_zero(ZeroSpec::ratio(2.7));
//! let spec = Spec::new(Mode::hertz(1.0)).with_curve(curve);
//! let branches = inshape::branches::branches(&spec, &Default::default()).unwrap();
//! assert!(branches.len() >= 2);
//! assert!(branches.windows(2).all(|w| w[0].design.duration() <= w[1].design.duration()));
//! assert!(branches.iter().all(|b| b.design.certificate.passed));
//! ```

use serde::Serialize;

use crate::certify::{Certificate, PeriodShaper, Requirements};
use crate::compile::{self, Compiled};
use crate::error::Error;
use crate::hybrid::{search_branches, solve_exact};
use crate::model::{ExactProblem, Model};
use crate::outcome::{Certified, Design};
use crate::pipeline::solve_compiled;
use crate::solve::branches::Branches;
use crate::solve::{Control, ExactSolution, Progress, RunOptions, SolveError};
pub use crate::spec::Prefer;
use crate::spec::SpecInput;

/// One certified branch with the figures a user picks by.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Branch {
    /// The design (certified against the spec).
    pub design: Design,
    /// The smallest impulse amplitude.
    pub min_amplitude: f64,
    /// The certificate's worst margin: the smallest `limit - max V` over
    /// the curve region and every band (about 0 where humps touch the limit);
    /// `None` when the spec sets no limit (a `derivatives` curve alone).
    pub worst_margin: Option<f64>,
    /// The insensitivity width I(limit) of the reference curve.
    pub insensitivity: f64,
}

impl Branch {
    fn of(design: Design) -> Self {
        let min_amplitude = design
            .shaper
            .amplitudes()
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        Self {
            worst_margin: worst_margin(&design.certificate),
            insensitivity: design.certificate.insensitivity.width,
            min_amplitude,
            design,
        }
    }
}

/// The smallest `limit - worst V` over the curve regions and bands.
fn worst_margin(c: &Certificate) -> Option<f64> {
    c.curve
        .iter()
        .map(|r| r.limit - r.worst_value)
        .chain(c.bands.iter().map(|b| b.margin))
        .reduce(f64::min)
}

/// Every certified branch the search finds for `spec`, shortest first.
///
/// A spec that compiles to one exact system is searched for all its
/// branches; any other spec (bands, `multimode = "convolve"`, a `[curve]`
/// on a `[grid]`, which is designed as its equivalent band) has its one
/// design as the only branch. Every branch is certified against the spec's
/// own requirements (the same for all). No certified branch is an error:
/// the search's refusal ([`Error::Solve`]), or [`Error::NotCertified`] with
/// the shortest solution when solutions exist but none certifies.
pub fn branches(
    spec: &(impl SpecInput + ?Sized),
    options: &RunOptions,
) -> Result<Vec<Branch>, Error> {
    let spec = spec.valid()?;
    let control = options.control();
    if spec.curve.is_some() && spec.bands.is_empty() && spec.grid.is_some() {
        return crate::design_with(&*spec, options).map(|d| vec![Branch::of(d)]);
    }
    control.report(Progress::Compiling);
    let Compiled {
        model,
        requirements,
    } = compile::compile(&spec)?;
    let Model::Exact(problem) = model else {
        let design = solve_compiled(&spec, model, &requirements, control)?.into_design(&spec)?;
        return Error::unless_uncertified(design).map(|d| vec![Branch::of(d)]);
    };
    let found = search_branches(&problem, control);
    let all = certify_each(&found, &requirements, control);
    let Some(shortest) = all.first() else {
        return Err(refusal(&problem, &found, control).into());
    };
    if !all.iter().any(Certified::passed) {
        // None certifies, so the shortest is reported as the uncertified one.
        return Err(Error::NotCertified(Box::new(
            shortest.clone().into_design(&spec)?,
        )));
    }
    all.into_iter()
        .filter(Certified::passed)
        .map(|c| Ok(Branch::of(c.into_design(&spec)?)))
        .collect()
}

/// The solution `design` returns for an exact problem, certified against
/// `req`.
///
/// Closed-form problems are solved as before (the structured path is known
/// to reach their optimum) and searched only when their continuation folds;
/// multi-start problems (extra zeros, unity amplitudes) are searched, every
/// solution certified once. Among the certified branches `prefer` picks (by
/// the kept certificates); with none certified, the shortest solution is
/// returned (its certificate says why).
pub(crate) fn best_exact(
    problem: &ExactProblem,
    req: &Requirements,
    prefer: Prefer,
    control: Control<'_>,
) -> Result<Certified, SolveError> {
    if problem.first_acceptable {
        match solve_exact(problem, control) {
            Err(SolveError::EndOfFamily { .. }) => {}
            other => return Ok(certified(other?, req, control)),
        }
    }
    let found = search_branches(problem, control);
    let all = certify_each(&found, req, control);
    let mut passing: Vec<&Certified> = all.iter().filter(|c| c.passed()).collect();
    if prefer == Prefer::Insensitivity {
        // Stable sort: equal widths keep the shorter first.
        passing.sort_by(|a, b| {
            let width = |c: &Certified| c.certificate.insensitivity.width;
            width(b).total_cmp(&width(a))
        });
    }
    match passing.first().copied().or(all.first()) {
        Some(best) => Ok(best.clone()),
        None => Err(refusal(problem, &found, control)),
    }
}

/// Every solution of the search, certified once, in the search's order
/// (shortest first).
fn certify_each(found: &Branches, req: &Requirements, control: Control<'_>) -> Vec<Certified> {
    found
        .solutions
        .iter()
        .map(|s| certified(s.clone(), req, control))
        .collect()
}

/// An exact solution (times in reference periods), certified.
fn certified(s: ExactSolution, req: &Requirements, control: Control<'_>) -> Certified {
    Certified::new(
        PeriodShaper::from_periods(s.shaper),
        s.report.method,
        Some(s.report),
        req,
        control,
    )
}

/// Why the search found no branch: the time limit, the fold of the
/// structured path (the end of the family continued from its closed form),
/// or no branch from any seed, with the best residual reached.
fn refusal(problem: &ExactProblem, found: &Branches, control: Control<'_>) -> SolveError {
    if control.expired() {
        return control.stopped(found.seeds_tried);
    }
    match &found.structured_error {
        Some(SolveError::NoAcceptableSolution {
            solutions_found,
            reason,
            ..
        }) if found.fold.is_none() => SolveError::NoAcceptableSolution {
            seeds_tried: found.seeds_tried,
            solutions_found: *solutions_found,
            reason: reason.clone(),
        },
        _ => match found.fold {
            Some(ends_at) => SolveError::EndOfFamily {
                ends_at,
                target_damping: crate::solve::exact::max_damping(&problem.model),
                seeds_tried: found.seeds_tried,
                best_residual: found.best_residual,
            },
            None => SolveError::NotConverged {
                best_residual: found.best_residual,
                seeds_tried: found.seeds_tried,
            },
        },
    }
}
