//! The residual vector, percentage vibration V(w, zeta) of eq. 1, their analytic
//! derivatives, and the features of a sensitivity curve (humps, zeros,
//! insensitivity).
//!
//! Eq. 1 of Singhose, Porter & Singer writes `V = exp(-zeta w t_n) |R|` with the
//! residual vector `R = sum_i A_i exp(zeta w t_i) (cos(w_d t_i), sin(w_d t_i))`.
//! The crate works with the *scaled* residual `Q = exp(-zeta w t_ref) R`, where
//! `t_ref` is the time of the last impulse, written as one complex sum
//!
//! ```text
//! Q(w) = sum_i A_i exp(w b_i),   b_i = u t_i - zeta t_ref,   u = zeta + i sqrt(1 - zeta^2)
//! ```
//!
//! so that `V = |Q|` with no overflow at high damping, `d^j Q / dw^j = sum_i A_i
//! b_i^j exp(w b_i)` (the *moments* of [`Terms`]), and `Q = 0` exactly where `R = 0`.
//! Frequencies are angular (radians per unit of the shaper's time); the
//! [`Curve`] type works in normalised frequency (ratio to a model frequency).

pub(crate) mod curve;
pub(crate) mod limit;
pub(crate) mod splane;

pub use crate::residual::vibration;
pub(crate) use crate::residual::{direction, residual_derivative, scaled_residual, Terms};
pub(crate) use crate::search::{bracketed_max, bracketed_root};
pub(crate) use curve::grid;
pub use curve::{Curve, Extremum, ExtremumKind, Insensitivity};
pub(crate) use limit::{limit_threshold, LIMIT_SLACK, MIN_LIMIT};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaper::Shaper;
    use approx::assert_abs_diff_eq;
    use std::f64::consts::PI;

    #[test]
    fn zv_is_zero_at_model_frequency_undamped() {
        let zv = Shaper::from_parts(&[0.0, 0.5], &[0.5, 0.5]).unwrap();
        assert!(vibration(&zv, 2.0 * PI, 0.0) < 1e-15);
        // Independent: |cos(pi r / 2)| for the two-impulse ZV.
        let c = Curve::new(&zv, 2.0 * PI, 0.0);
        for r in [0.3, 0.8, 1.2] {
            assert_abs_diff_eq!(c.value(r), (PI * r / 2.0).cos().abs(), epsilon = 1e-14);
        }
    }
}
