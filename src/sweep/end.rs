//! Where a sweep's path of warm-started members ends, and whether another
//! branch of the family goes on there.

use crate::builtin::{self, BuiltinRequest, Family, DEFAULT_LIMIT};
use crate::compile::{self, Compiled};
use crate::error::Error;
use crate::model::Model;
use crate::solve::{Control, SolveError};
use crate::spec::Prefer;

/// Why the path of warm-started members ended at `damping` with `e`.
///
/// Rows stay on one solution path (a fit across branches would mix
/// unrelated shapers), so the sweep stops here. Past a fold another branch
/// may exist: the branch search runs once, at this member only, and the
/// message says either that a certified design exists there (with the
/// request that designs it) or, with the search's own refusal, that the
/// family ends.
pub(super) fn end_of_path(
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
    let Ok(spec) = builtin::spec_for(family, 1.0, damping, limit).validated() else {
        return refused();
    };
    let Ok(Compiled {
        model: Model::Exact(problem),
        requirements,
    }) = compile::compile(&spec)
    else {
        return refused();
    };
    match crate::select::best_exact(&problem, &requirements, Prefer::Duration, control) {
        Ok(c) if matches!(family, Family::Ei(_)) && c.passed() => (
            format!(
                "at damping {damping}: end of this path (continued from the damping before, it folds near damping {ends_at:.4}); a certified design of {:.4} T on another branch exists at damping {damping}",
                c.shaper.shaper().duration(),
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
