//! One-dimensional searches on a bracket: Brent's maximum and Brent's root
//! (argmin), with the fallbacks the curve scans rely on.

use argmin::core::{CostFunction, Executor};
use argmin::solver::brent::{BrentOpt, BrentRoot};

struct Scalar<F: Fn(f64) -> f64>(F);

impl<F: Fn(f64) -> f64> CostFunction for Scalar<F> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, r: &f64) -> Result<f64, argmin::core::Error> {
        Ok((self.0)(*r))
    }
}

/// The maximum of `f` on `[a, b]` by Brent's method (a unimodal `f` is
/// expected; the better endpoint is returned if the search fails).
pub(crate) fn bracketed_max(f: impl Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let neg = |x: f64| -f(x);
    let interior = Executor::new(
        Scalar(neg),
        BrentOpt::new(lo, hi).set_tolerance(1e-12, 1e-14),
    )
    .configure(|s| s.max_iters(200))
    .timer(false)
    .run()
    .ok()
    .and_then(|r| r.state.best_param)
    .filter(|x| x.is_finite());
    [Some(lo), Some(hi), interior]
        .into_iter()
        .flatten()
        .map(|x| (x, f(x)))
        .filter(|(_, v)| v.is_finite())
        .fold(
            (lo, f64::NEG_INFINITY),
            |best, c| if c.1 > best.1 { c } else { best },
        )
}

/// Root of `f` between `a` and `b` (a sign change is expected), by Brent's
/// method to 1e-14 absolute. Without a sign change the endpoint with the
/// smaller |f| is returned.
pub(crate) fn bracketed_root(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let (flo, fhi) = (f(lo), f(hi));
    if flo == 0.0 {
        return lo;
    }
    if fhi == 0.0 {
        return hi;
    }
    if flo.signum() == fhi.signum() || !flo.is_finite() || !fhi.is_finite() {
        return if flo.abs() <= fhi.abs() { lo } else { hi };
    }
    let solver = BrentRoot::new(lo, hi, 1e-14);
    // The solver evaluates both ends again first: hand it the values above.
    let known = |r: f64| {
        if r == lo {
            flo
        } else if r == hi {
            fhi
        } else {
            f(r)
        }
    };
    Executor::new(Scalar(known), solver)
        .configure(|s| s.max_iters(200))
        .timer(false)
        .run()
        .ok()
        .and_then(|r| r.state.best_param)
        .filter(|r| r.is_finite())
        .unwrap_or(if flo.abs() <= fhi.abs() { lo } else { hi })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn brent_finds_a_simple_root() {
        let r = bracketed_root(|x| x * x - 2.0, 0.0, 2.0);
        assert_abs_diff_eq!(r, 2f64.sqrt(), epsilon = 1e-13);
    }
}
