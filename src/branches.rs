//! The certified branches a spec admits: every distinct solution of its
//! exact system that the branch search (`solve::branches`) finds,
//! each certified over its own region (its own outermost designed zeros),
//! sorted by duration.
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

use crate::certify::{certify, Certificate, Requirements};
use crate::compile;
use crate::error::Error;
use crate::hybrid::{search_branches, solve_exact};
use crate::model::{ExactProblem, Model};
use crate::outcome::Design;
use crate::pipeline::finish;
use crate::solve::branches::Branches;
use crate::solve::RunOptions;
use crate::solve::{Control, ExactSolution, SolveError};
use crate::spec::Prefer;
use crate::spec::Spec;

/// One certified branch with the figures a user picks by.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Branch {
    /// The design (certified over this branch's own region).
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
/// branches; any other spec (bands, `multimode = "convolve"`) has its one
/// design as the only branch. No certified branch is an error: the search's
/// refusal ([`Error::Solve`]), or [`Error::NotCertified`] with the shortest
/// solution when solutions exist but none certifies.
pub fn branches(spec: &Spec, options: &RunOptions) -> Result<Vec<Branch>, Error> {
    spec.validate()?;
    let control = options.control();
    let Model::Exact(problem) = compile::compile(spec)? else {
        return crate::design_with(spec, options).map(|d| vec![Branch::of(d)]);
    };
    let found = search_branches(&problem, control);
    let certified = certified_branches(spec, &found);
    if certified.is_empty() {
        let Some(shortest) = found.solutions.first() else {
            return Err(refusal(&problem, &found, control).into());
        };
        let req = own_requirements(spec, shortest);
        // None certifies, so the shortest is reported as the uncertified one.
        return Err(Error::NotCertified(Box::new(design_of(
            spec, shortest, &req,
        )?)));
    }
    certified
        .into_iter()
        .map(|(s, req)| design_of(spec, &s, &req).map(Branch::of))
        .collect()
}

/// The solution `design` returns for an exact problem, with the
/// requirements it is certified against.
///
/// Closed-form problems are solved as before (the structured path is known
/// to reach their optimum) and searched only when their continuation folds;
/// multi-start problems (extra zeros, unity amplitudes) are searched. Among
/// the certified branches `prefer` picks; with none certified, the shortest
/// solution is returned (its certificate will say why).
pub(crate) fn best_exact(
    spec: &Spec,
    problem: &ExactProblem,
    prefer: Prefer,
    control: Control<'_>,
) -> Result<(ExactSolution, Requirements), SolveError> {
    if problem.first_acceptable {
        match solve_exact(problem, control) {
            Err(SolveError::EndOfFamily { .. }) => {}
            other => {
                let s = other?;
                let req = own_requirements(spec, &s);
                return Ok((s, req));
            }
        }
    }
    let found = search_branches(problem, control);
    let mut certified = certified_branches(spec, &found);
    if prefer == Prefer::Insensitivity {
        // Stable sort: equal widths keep the shorter first.
        certified.sort_by(|a, b| insensitivity(b).total_cmp(&insensitivity(a)));
    }
    if let Some(best) = certified.into_iter().next() {
        return Ok(best);
    }
    match found.solutions.first() {
        Some(s) => Ok((s.clone(), own_requirements(spec, s))),
        None => Err(refusal(problem, &found, control)),
    }
}

fn insensitivity((s, req): &(ExactSolution, Requirements)) -> f64 {
    certify(&s.shaper, req).insensitivity.width
}

/// The search's solutions that pass their own certificate, with it.
fn certified_branches(spec: &Spec, found: &Branches) -> Vec<(ExactSolution, Requirements)> {
    found
        .solutions
        .iter()
        .map(|s| (s.clone(), own_requirements(spec, s)))
        .filter(|(s, req)| certify(&s.shaper, req).passed)
        .collect()
}

/// What a branch is certified against: the spec over the branch's own
/// designed zeros.
fn own_requirements(spec: &Spec, s: &ExactSolution) -> Requirements {
    compile::requirements(spec, &[s.designed_curve(0)])
}

/// The design of one branch (times in seconds).
fn design_of(spec: &Spec, s: &ExactSolution, req: &Requirements) -> Result<Design, Error> {
    let shaper = s
        .shaper
        .in_seconds(spec.reference().frequency)
        .map_err(|e| compile::CompileError::Unsupported(e.to_string()))?;
    Ok(finish(spec, shaper, s.report.method, Some(s.report), req))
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
