//! Branch selection: every solution of an exact system certified once
//! against the spec's requirements, and the one [`design`](crate::design())
//! returns (the shortest certified, or the most insensitive with
//! `prefer = "insensitivity"`, read from the kept certificates). Below the
//! pipeline and `branches`, which both choose through it.

use std::cell::RefCell;

use crate::certify::{PeriodShaper, Requirements};
use crate::hybrid::{search_branches, solve_exact};
use crate::model::ExactProblem;
use crate::outcome::Certified;
use crate::solve::branches::{Branches, Goal};
use crate::solve::{Control, ExactSolution, SolveError};
use crate::spec::Prefer;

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
            other => return certified(other?, req, control),
        }
    }
    // The shortest alone needs no census: the search skips the seeds that
    // cannot beat a solution that has already certified. The certificates
    // it asks for are kept, not made again below.
    let kept = RefCell::new(Vec::new());
    let passes = |s: &ExactSolution| {
        // A certificate the deadline cut short passes nothing; the search
        // sees the same deadline and stops.
        let Ok(c) = certified(s.clone(), req, control) else {
            return false;
        };
        let passed = c.passed();
        kept.borrow_mut().push(c);
        passed
    };
    let goal = match prefer {
        Prefer::Duration => Goal::Shortest(&passes),
        Prefer::Insensitivity => Goal::Every,
    };
    let found = search_branches(problem, control, goal);
    let all = certify_each(&found, kept.into_inner(), req, control)?;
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
/// (shortest first): a solution the search already had certified (in
/// `kept`) keeps that certificate, with the search's final report. Past
/// the deadline, the time-out error ([`Certified::new`]).
pub(crate) fn certify_each(
    found: &Branches,
    mut kept: Vec<Certified>,
    req: &Requirements,
    control: Control<'_>,
) -> Result<Vec<Certified>, SolveError> {
    found
        .solutions
        .iter()
        .map(
            |s| match kept.iter().position(|k| k.shaper.shaper() == &s.shaper) {
                Some(i) => Ok(Certified {
                    report: Some(s.report),
                    ..kept.swap_remove(i)
                }),
                None => certified(s.clone(), req, control),
            },
        )
        .collect()
}

/// An exact solution (times in reference periods), certified.
fn certified(
    s: ExactSolution,
    req: &Requirements,
    control: Control<'_>,
) -> Result<Certified, SolveError> {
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
pub(crate) fn refusal(
    problem: &ExactProblem,
    found: &Branches,
    control: Control<'_>,
) -> SolveError {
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
