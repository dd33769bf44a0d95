//! Damped Newton's method for square systems.
//!
//! Each step solves `J dx = -F` by an LU factorisation with partial pivoting
//! (nalgebra: measured against faer's partial-pivot LU on this machine, it
//! was faster at every size shaper systems reach, 1.4 vs 3.9 µs at 15
//! unknowns and 248 vs 472 µs at 120, so faer is not a dependency) and backtracks along `dx` until the residual norm falls (Armijo
//! condition on `|F|^2`), so a step never makes things worse. The method
//! needs an analytic Jacobian ([`SquareSystem`]); near a solution it converges
//! quadratically, which is what makes continuation cheap.
//!
//! Reference: J. E. Dennis & R. B. Schnabel, *Numerical Methods for
//! Unconstrained Optimization and Nonlinear Equations*, ch. 6 (line search).

use crate::model::SquareSystem;

/// Why Newton's method stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NewtonStop {
    /// `|F|_inf <= tolerance`.
    Converged,
    /// The Newton step was not finite (singular or ill-conditioned Jacobian).
    Singular,
    /// No step length down to 2^-20 reduced the residual.
    Stalled,
    /// The iteration limit was reached.
    MaxIterations,
    /// The residual was not finite at the start.
    NonFinite,
    /// An iterate not yet within tolerance failed the caller's test
    /// ([`newton_while`]).
    Abandoned,
}

/// Extra steps taken after the tolerance is met.
const POLISH_STEPS: usize = 2;
/// A residual at which polishing stops early.
const POLISHED: f64 = 1e-15;

/// Settings of [`newton`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NewtonSettings {
    /// Residual tolerance, infinity norm (default 1e-12).
    pub tolerance: f64,
    /// Iteration limit (default 60).
    pub max_iterations: usize,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-12,
            max_iterations: 60,
        }
    }
}

/// Outcome of [`newton`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NewtonResult {
    /// The last (best) point.
    pub x: Vec<f64>,
    /// `|F(x)|_inf`.
    pub residual: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// Why it stopped.
    pub stop: NewtonStop,
}

impl NewtonResult {
    /// Whether the tolerance was met.
    pub(crate) fn converged(&self) -> bool {
        self.stop == NewtonStop::Converged
    }
}

/// Infinity norm, NaN-propagating (a NaN entry makes the norm NaN).
pub(crate) fn inf_norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x.abs()).fold(0.0, |m, x| {
        if x.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(x)
        }
    })
}

fn sq_norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// The Newton step `dx` with `J dx = -f`, or `None` if it is not finite.
fn newton_step(jacobian: &[Vec<f64>], f: &[f64]) -> Option<Vec<f64>> {
    let minus: Vec<f64> = f.iter().map(|v| -v).collect();
    solve_linear(jacobian, &minus)
}

/// Solves `J x = b` (square, dense) by LU with partial pivoting; `None` if the
/// shapes disagree or the solution is not finite (singular `J`).
pub(crate) fn solve_linear(jacobian: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    if jacobian.len() != n || jacobian.iter().any(|r| r.len() != n) {
        return None;
    }
    let j = nalgebra::DMatrix::from_fn(n, n, |r, c| jacobian[r][c]);
    let x = j.lu().solve(&nalgebra::DVector::from_column_slice(b))?;
    let x: Vec<f64> = x.iter().copied().collect();
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Solves `F(x) = 0` from `x0` by damped Newton.
pub(crate) fn newton(
    system: &impl SquareSystem,
    x0: &[f64],
    settings: NewtonSettings,
) -> NewtonResult {
    newton_while(system, x0, settings, &|_| true)
}

/// [`newton`] that ends at the first iterate outside the tolerance for
/// which `goes_on` is false (a run heading where no solution of use lies).
pub(crate) fn newton_while(
    system: &impl SquareSystem,
    x0: &[f64],
    settings: NewtonSettings,
    goes_on: &dyn Fn(&[f64]) -> bool,
) -> NewtonResult {
    let mut x = x0.to_vec();
    let mut f = system.residual(&x);
    let mut residual = inf_norm(&f);
    if !residual.is_finite() {
        return NewtonResult {
            x,
            residual: f64::INFINITY,
            iterations: 0,
            stop: NewtonStop::NonFinite,
        };
    }
    // Once within tolerance, up to two more steps polish to rounding level.
    let mut polish = 0;
    for iteration in 0..settings.max_iterations {
        if residual <= settings.tolerance {
            polish += 1;
            if polish > POLISH_STEPS || residual <= POLISHED {
                return NewtonResult {
                    x,
                    residual,
                    iterations: iteration,
                    stop: NewtonStop::Converged,
                };
            }
        }
        let Some(dx) = newton_step(&system.jacobian(&x), &f) else {
            // A singular Jacobian while polishing a point within tolerance
            // leaves that point converged.
            let stop = if residual <= settings.tolerance {
                NewtonStop::Converged
            } else {
                NewtonStop::Singular
            };
            return NewtonResult {
                x,
                residual,
                iterations: iteration,
                stop,
            };
        };
        let phi = sq_norm(&f);
        let mut alpha = 1.0;
        let accepted = loop {
            let trial: Vec<f64> = x.iter().zip(&dx).map(|(xi, di)| xi + alpha * di).collect();
            let ft = system.residual(&trial);
            let phit = sq_norm(&ft);
            if phit.is_finite() && phit <= (1.0 - 1e-4 * alpha) * phi {
                break Some((trial, ft));
            }
            alpha *= 0.5;
            if alpha < 1e-6 {
                break None;
            }
        };
        let Some((xn, fnew)) = accepted else {
            let stop = if residual <= settings.tolerance {
                NewtonStop::Converged
            } else {
                NewtonStop::Stalled
            };
            return NewtonResult {
                x,
                residual,
                iterations: iteration + 1,
                stop,
            };
        };
        x = xn;
        f = fnew;
        residual = inf_norm(&f);
        if residual > settings.tolerance && !goes_on(&x) {
            return NewtonResult {
                x,
                residual,
                iterations: iteration + 1,
                stop: NewtonStop::Abandoned,
            };
        }
    }
    let stop = if residual <= settings.tolerance {
        NewtonStop::Converged
    } else {
        NewtonStop::MaxIterations
    };
    NewtonResult {
        x,
        residual,
        iterations: settings.max_iterations,
        stop,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::test_systems::Circle;
    use approx::assert_abs_diff_eq;

    #[test]
    fn newton_solves_a_small_system() {
        let r = newton(&Circle, &[3.0, 1.0], NewtonSettings::default());
        assert!(r.converged());
        // Independent: x = y = sqrt 2.
        assert_abs_diff_eq!(r.x[0], 2f64.sqrt(), epsilon = 1e-12);
        assert!(r.iterations < 10);
    }

    #[test]
    fn newton_while_ends_at_the_first_iterate_failing_the_test() {
        // From (3, 1) the first step lands on (1.75, 1.75) (J dx = -F by
        // hand: dx = -1.25, dy = 0.75), the second on 1.75 - 2.125 / 7 on
        // both axes; a test asking x >= 1.5 ends the run there.
        let r = newton_while(&Circle, &[3.0, 1.0], NewtonSettings::default(), &|x| {
            x[0] >= 1.5
        });
        assert_eq!(r.stop, NewtonStop::Abandoned);
        assert_eq!(r.iterations, 2);
        assert_abs_diff_eq!(r.x[0], 1.75 - 2.125 / 7.0, epsilon = 1e-12);
        assert_abs_diff_eq!(r.x[1], 1.75 - 2.125 / 7.0, epsilon = 1e-12);
        assert_abs_diff_eq!(r.residual, 2.0 * r.x[0] * r.x[0] - 4.0, epsilon = 1e-12);
    }

    #[test]
    fn newton_while_does_not_test_a_point_within_tolerance() {
        // A test that fails only within tolerance (the polish steps' points)
        // leaves the run as plain Newton's.
        let tolerance = NewtonSettings::default().tolerance;
        let goes_on = |x: &[f64]| inf_norm(&Circle.residual(x)) > tolerance;
        let r = newton_while(&Circle, &[3.0, 1.0], NewtonSettings::default(), &goes_on);
        assert_eq!(r, newton(&Circle, &[3.0, 1.0], NewtonSettings::default()));
        assert!(r.converged());
        assert_abs_diff_eq!(r.x[0], 2f64.sqrt(), epsilon = 1e-12);
    }

    #[test]
    fn singular_start_is_reported() {
        let r = newton(&Circle, &[0.0, 0.0], NewtonSettings::default());
        assert_eq!(r.stop, NewtonStop::Singular);
    }
}
