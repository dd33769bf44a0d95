//! Small square systems with known roots, shared by the solvers' unit tests.

use crate::model::SquareSystem;

/// `x^2 + y^2 = 4, x = y`: roots `+-(sqrt 2, sqrt 2)`, a singular Jacobian
/// at the origin.
pub(crate) struct Circle;

impl SquareSystem for Circle {
    fn dimension(&self) -> usize {
        2
    }
    fn residual(&self, x: &[f64]) -> Vec<f64> {
        vec![x[0] * x[0] + x[1] * x[1] - 4.0, x[0] - x[1]]
    }
    fn jacobian(&self, x: &[f64]) -> Vec<Vec<f64>> {
        vec![vec![2.0 * x[0], 2.0 * x[1]], vec![1.0, -1.0]]
    }
}
