//! Levenberg-Marquardt for square systems, through the `levenberg-marquardt`
//! crate (a port of MINPACK's `lmder`).
//!
//! Minimising `|F(x)|^2` with a trust region is slower than Newton near a
//! solution but converges from much farther away and survives singular
//! Jacobians, so it is the fallback when Newton stalls and the workhorse of
//! multi-start seeding. Its result is polished by Newton afterwards.
//!
//! Reference: J. J. Moré, "The Levenberg-Marquardt algorithm: implementation
//! and theory", *Numerical Analysis*, Lecture Notes in Mathematics 630, 1978.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn};

use super::newton::inf_norm;
use super::Control;
use crate::model::SquareSystem;

/// Outcome of [`levenberg_marquardt()`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LmResult {
    /// The final point.
    pub x: Vec<f64>,
    /// `|F(x)|_inf`.
    pub residual: f64,
    /// Function evaluations used.
    pub evaluations: usize,
}

struct Adapter<'a, S: SquareSystem> {
    system: &'a S,
    x: DVector<f64>,
    control: Control<'a>,
}

impl<S: SquareSystem> LeastSquaresProblem<f64, Dyn, Dyn> for Adapter<'_, S> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        // Returning no residual is how the crate lets a caller stop it.
        if self.control.expired() {
            return None;
        }
        let f = self.system.residual(self.x.as_slice());
        f.iter()
            .all(|v| v.is_finite())
            .then(|| DVector::from_vec(f))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let j = self.system.jacobian(self.x.as_slice());
        let n = self.x.len();
        let m = j.len();
        let ok = j
            .iter()
            .all(|r| r.len() == n && r.iter().all(|v| v.is_finite()));
        ok.then(|| DMatrix::from_fn(m, n, |r, c| j[r][c]))
    }
}

/// Minimises `|F(x)|^2` from `x0`, with at most `patience` evaluations per
/// unknown, stopping early when `control` expires.
pub(crate) fn levenberg_marquardt(
    system: &impl SquareSystem,
    x0: &[f64],
    patience: usize,
    control: Control<'_>,
) -> LmResult {
    let start = Adapter {
        system,
        x: DVector::from_column_slice(x0),
        control,
    };
    let (solved, report) = LevenbergMarquardt::new()
        .with_patience(patience)
        .with_ftol(1e-15)
        .with_xtol(1e-15)
        .with_gtol(1e-15)
        .minimize(start);
    let x: Vec<f64> = solved.x.iter().copied().collect();
    let residual = inf_norm(&system.residual(&x));
    LmResult {
        x,
        residual: if residual.is_finite() {
            residual
        } else {
            f64::INFINITY
        },
        evaluations: report.number_of_evaluations,
    }
}
