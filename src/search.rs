//! Derivative-free searches through argmin: Brent's method for one variable
//! (a maximum on an interval, a root in a bracket) and Nelder-Mead for a few.
//!
//! The one wrapper of argmin's searches (its solver types appear nowhere
//! else). A leaf of layer 0 that imports nothing of the crate: eq. 1's curve
//! features, the certificate, the simulator and the tune all search through
//! it without importing a layer above them.

use argmin::core::{CostFunction, Executor};
use argmin::solver::brent::{BrentOpt, BrentRoot};
use argmin::solver::neldermead::NelderMead;
use nalgebra::DVector;

/// A cost function of argmin from a closure.
struct Cost<F>(F);

impl<F: Fn(f64) -> f64> CostFunction for Cost<F> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, r: &f64) -> Result<f64, argmin::core::Error> {
        Ok((self.0)(*r))
    }
}

/// A cost function of several variables from a closure.
struct CostN<F>(F);

impl<F: Fn(&[f64]) -> f64> CostFunction for CostN<F> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, x: &DVector<f64>) -> Result<f64, argmin::core::Error> {
        Ok((self.0)(x.as_slice()))
    }
}

/// The maximum of `f` on `[a, b]` by Brent's method (a unimodal `f` is
/// expected; the better endpoint is returned if the search fails).
pub(crate) fn bracketed_max(f: impl Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let (x, v) = bracketed_min(|x| -f(x), lo, hi, 1e-12, 200);
    let interior = Some((x, -v)).filter(|(x, v)| x.is_finite() && v.is_finite());
    [(lo, f(lo)), (hi, f(hi))]
        .into_iter()
        .chain(interior)
        .filter(|(_, v)| v.is_finite())
        .fold(
            (lo, f64::NEG_INFINITY),
            |best, c| if c.1 > best.1 { c } else { best },
        )
}

/// The minimum of `f` on `[a, b]` by Brent's method to the relative
/// tolerance `tolerance`, at most `iterations` evaluations after the first:
/// `(x, f(x))`, `x` inside the interval (NaN if the search failed).
pub(crate) fn bracketed_min(
    f: impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    tolerance: f64,
    iterations: u64,
) -> (f64, f64) {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    Executor::new(
        Cost(f),
        BrentOpt::new(lo, hi).set_tolerance(tolerance, 1e-14),
    )
    .configure(|s| s.max_iters(iterations))
    .timer(false)
    .run()
    .ok()
    .and_then(|r| Some((r.state.best_param?, r.state.best_cost)))
    .unwrap_or((f64::NAN, f64::NAN))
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
    Executor::new(Cost(known), solver)
        .configure(|s| s.max_iters(200))
        .timer(false)
        .run()
        .ok()
        .and_then(|r| r.state.best_param)
        .filter(|r| r.is_finite())
        .unwrap_or(if flo.abs() <= fhi.abs() { lo } else { hi })
}

/// The least value of `f` found by Nelder-Mead from the simplex of `start`
/// and `start + step_i e_i`, within `iterations` iterations or until the
/// simplex's values agree to `tolerance` (their standard deviation):
/// `(x, f(x))`, never worse than `start` itself. `f` may return infinity
/// where it is undefined (a penalty, or outside a box); it is never called
/// with NaN.
pub(crate) fn nelder_mead(
    f: impl Fn(&[f64]) -> f64,
    start: &[f64],
    step: &[f64],
    tolerance: f64,
    iterations: u64,
) -> (Vec<f64>, f64) {
    let at_start = (start.to_vec(), f(start));
    if iterations == 0 {
        return at_start;
    }
    let simplex: Vec<DVector<f64>> = std::iter::once(DVector::from_column_slice(start))
        .chain((0..start.len()).map(|i| {
            let mut x = DVector::from_column_slice(start);
            x[i] += step.get(i).copied().unwrap_or(0.0);
            x
        }))
        .collect();
    let Ok(solver) = NelderMead::new(simplex).with_sd_tolerance(tolerance) else {
        return at_start;
    };
    let found = Executor::new(CostN(&f), solver)
        .configure(|s| s.max_iters(iterations))
        .timer(false)
        .run()
        .ok()
        .and_then(|r| Some((r.state.best_param?.as_slice().to_vec(), r.state.best_cost)))
        .filter(|(x, v)| v.is_finite() && x.iter().all(|x| x.is_finite()));
    match found {
        Some(found) if found.1 < at_start.1 => found,
        _ => at_start,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_a_simple_root_and_a_maximum() {
        let r = bracketed_root(|x| x * x - 2.0, 0.0, 2.0);
        assert!((r - 2f64.sqrt()).abs() < 1e-13, "{r}");
        let (x, v) = bracketed_max(|x| -(x - 0.3).powi(2) + 1.0, 0.0, 1.0);
        assert!((x - 0.3).abs() < 1e-6 && (v - 1.0).abs() < 1e-12, "{x} {v}");
        // An increasing function: the end of the interval.
        let (x, _) = bracketed_max(|x| x, 0.0, 1.0);
        assert_eq!(x, 1.0);
    }

    #[test]
    fn nelder_mead_finds_the_rosenbrock_minimum_and_never_returns_worse() {
        let rosenbrock = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, v) = nelder_mead(rosenbrock, &[-1.2, 1.0], &[0.1, 0.1], 1e-14, 2000);
        assert!(
            (x[0] - 1.0).abs() < 1e-4 && (x[1] - 1.0).abs() < 1e-4,
            "{x:?}"
        );
        assert!(v < 1e-8, "{v}");
        // Infinite everywhere but the start: the start comes back.
        let only = |x: &[f64]| if x == [0.5] { 1.0 } else { f64::INFINITY };
        assert_eq!(
            nelder_mead(only, &[0.5], &[0.1], 1e-9, 50),
            (vec![0.5], 1.0)
        );
    }
}
