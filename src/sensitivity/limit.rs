//! The limit rule: when a curve "stays at or below" a vibration limit, and
//! the smallest limit any path accepts.

/// Relative slack with which a curve "stays at or below" a limit (humps
/// touch it exactly): V meets `limit` when `V <= limit (1 + LIMIT_SLACK)`.
/// Relative, so that it means the same at every limit (an absolute slack
/// would pass V = 9 limit at limit 1e-10).
pub(crate) const LIMIT_SLACK: f64 = 1e-9;

/// Smallest vibration limit any path accepts (spec curves and bands,
/// built-in families): finer than this the solvers' tolerances (clarabel's
/// 1e-8, the pinned 1e-9) decide the result rather than the limit.
pub(crate) const MIN_LIMIT: f64 = 1e-6;
/// The largest V that still meets `limit`: `limit (1 + LIMIT_SLACK)`.
pub fn limit_threshold(limit: f64) -> f64 {
    limit * (1.0 + LIMIT_SLACK)
}
