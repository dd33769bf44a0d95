//! Eq. 1 itself: the direction `u`, the per-impulse terms and their moments,
//! the residual vector, V and its analytic derivatives (re-exported by
//! [`crate::sensitivity`]). A leaf below both `sensitivity` and `kernel`: it
//! needs only the shaper, so the uniform-grid kernel shares its notation
//! without the two importing each other.

use num_complex::Complex64;

use crate::shaper::Shaper;

/// The complex direction `u = zeta + i sqrt(1 - zeta^2)`; `w u` is the rate
/// whose exponential builds the residual vector.
pub fn direction(zeta: f64) -> Complex64 {
    Complex64::new(zeta, (1.0 - zeta * zeta).max(0.0).sqrt())
}

/// Per-impulse terms of the scaled residual at one frequency and damping:
/// `b_i = u t_i - zeta t_ref` and `e_i = exp(w b_i)`.
///
/// Every residual, derivative and Jacobian entry the crate needs is a moment
/// `D_j = sum_i A_i b_i^j e_i` or one of its partial derivatives, all given here
/// in closed form.
#[derive(Debug, Clone, Default)]
pub struct Terms {
    w: f64,
    zeta: f64,
    u: Complex64,
    b: Vec<Complex64>,
    e: Vec<Complex64>,
}

impl Terms {
    /// Terms for impulse `times`, reference (last-impulse) time `t_ref`, angular
    /// frequency `w` and damping ratio `zeta`.
    pub fn new(times: &[f64], t_ref: f64, w: f64, zeta: f64) -> Self {
        let mut terms = Self::default();
        terms.set(times, t_ref, w, zeta);
        terms
    }

    /// Makes these the terms of [`Terms::new`] for the given arguments,
    /// reusing the buffers (a residual evaluates one set per condition).
    pub fn set(&mut self, times: &[f64], t_ref: f64, w: f64, zeta: f64) {
        let u = direction(zeta);
        (self.w, self.zeta, self.u) = (w, zeta, u);
        self.b.clear();
        self.b.extend(times.iter().map(|&t| u * t - zeta * t_ref));
        self.e.clear();
        self.e.extend(self.b.iter().map(|&bi| (bi * w).exp()));
    }

    /// The angular frequency the terms were built at.
    pub fn frequency(&self) -> f64 {
        self.w
    }

    /// `D_j = d^j Q / dw^j = sum_i A_i b_i^j e_i`.
    pub fn moment(&self, amplitudes: &[f64], j: u32) -> Complex64 {
        self.b
            .iter()
            .zip(&self.e)
            .zip(amplitudes)
            .map(|((b, e), &a)| a * b.powu(j) * e)
            .sum()
    }

    /// `d D_j / d A_i = b_i^j e_i`.
    pub fn moment_d_amplitude(&self, i: usize, j: u32) -> Complex64 {
        self.b[i].powu(j) * self.e[i]
    }

    /// `d D_j / d t_i` with `t_ref` held fixed: `A_i (j b_i^(j-1) u + b_i^j w u) e_i`.
    pub fn moment_d_time(&self, amplitude: f64, i: usize, j: u32) -> Complex64 {
        let b = self.b[i];
        let lower = if j == 0 {
            Complex64::new(0.0, 0.0)
        } else {
            b.powu(j - 1) * (j as f64)
        };
        amplitude * (lower + b.powu(j) * self.w) * self.u * self.e[i]
    }

    /// `d D_j / d t_ref = -zeta (j D_(j-1) + w D_j)`.
    pub fn moment_d_reference_time(&self, amplitudes: &[f64], j: u32) -> Complex64 {
        let lower = if j == 0 {
            Complex64::new(0.0, 0.0)
        } else {
            self.moment(amplitudes, j - 1) * (j as f64)
        };
        -self.zeta * (lower + self.moment(amplitudes, j) * self.w)
    }

    /// `d Q / d zeta` at fixed `w`, times and amplitudes.
    pub fn residual_d_damping(&self, amplitudes: &[f64], times: &[f64], t_ref: f64) -> Complex64 {
        let root = (1.0 - self.zeta * self.zeta).max(f64::MIN_POSITIVE).sqrt();
        let du = Complex64::new(1.0, -self.zeta / root);
        self.e
            .iter()
            .zip(amplitudes)
            .zip(times)
            .map(|((e, &a), &t)| a * self.w * (du * t - t_ref) * e)
            .sum()
    }
}

fn reference_time(shaper: &Shaper) -> f64 {
    shaper.duration()
}

fn terms(shaper: &Shaper, w: f64, zeta: f64) -> Terms {
    Terms::new(&shaper.times(), reference_time(shaper), w, zeta)
}

/// The residual vector `R` of eq. 1 (unscaled): `sum_i A_i exp(zeta w t_i) (cos, sin)(w_d t_i)`.
///
/// It grows like `exp(zeta w t_n)`; prefer [`scaled_residual`] for computation.
pub fn residual(shaper: &Shaper, w: f64, zeta: f64) -> Complex64 {
    scaled_residual(shaper, w, zeta) * (zeta * w * reference_time(shaper)).exp()
}

/// The scaled residual `Q = exp(-zeta w t_n) R`, whose modulus is V.
pub fn scaled_residual(shaper: &Shaper, w: f64, zeta: f64) -> Complex64 {
    terms(shaper, w, zeta).moment(&shaper.amplitudes(), 0)
}

/// Percentage vibration V(w, zeta) of eq. 1: residual vibration with the shaper
/// divided by that of a single unit impulse.
pub fn vibration(shaper: &Shaper, w: f64, zeta: f64) -> f64 {
    scaled_residual(shaper, w, zeta).norm()
}

/// `d^k Q / dw^k` at `(w, zeta)`. `R` and its first `k` frequency derivatives
/// vanish exactly when these do for `0..=k` (Leibniz: `Q = exp(-zeta w t_n) R`).
pub fn residual_derivative(shaper: &Shaper, w: f64, zeta: f64, k: u32) -> Complex64 {
    terms(shaper, w, zeta).moment(&shaper.amplitudes(), k)
}

/// V and its analytic partial derivatives at one `(w, zeta)`.
#[derive(Debug, Clone, PartialEq)]
pub struct VibrationGradient {
    /// V(w, zeta).
    pub value: f64,
    /// dV/dw.
    pub d_frequency: f64,
    /// dV/dzeta.
    pub d_damping: f64,
    /// dV/dA_i.
    pub d_amplitude: Vec<f64>,
    /// dV/dt_i (the last impulse's entry includes its role as `t_n`).
    pub d_time: Vec<f64>,
}

/// V and all its partial derivatives. At a zero of V (a cusp) the derivatives
/// are reported as 0; use the residual's derivatives there.
pub fn vibration_gradient(shaper: &Shaper, w: f64, zeta: f64) -> VibrationGradient {
    let times = shaper.times();
    let amps = shaper.amplitudes();
    let t_ref = reference_time(shaper);
    let terms = Terms::new(&times, t_ref, w, zeta);
    let q = terms.moment(&amps, 0);
    let value = q.norm();
    let slope = |dq: Complex64| {
        if value > 0.0 {
            (q.conj() * dq).re / value
        } else {
            0.0
        }
    };
    let last = times.len() - 1;
    let d_time = (0..times.len())
        .map(|i| {
            let mut dq = terms.moment_d_time(amps[i], i, 0);
            if i == last {
                dq += terms.moment_d_reference_time(&amps, 0);
            }
            slope(dq)
        })
        .collect();
    VibrationGradient {
        value,
        d_frequency: slope(terms.moment(&amps, 1)),
        d_damping: slope(terms.residual_d_damping(&amps, &times, t_ref)),
        d_amplitude: (0..amps.len())
            .map(|i| slope(terms.moment_d_amplitude(i, 0)))
            .collect(),
        d_time,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn reset_terms_are_fresh_terms() {
        let ei3 = crate::families::three_hump_ei(0.05).unwrap();
        let (times, amps) = (ei3.times(), ei3.amplitudes());
        let mut reused = Terms::new(&[0.0, 0.7], 0.7, 3.0, 0.3);
        for (w, zeta) in [(2.0 * PI, 0.0), (5.1, 0.12), (0.4, 0.3)] {
            reused.set(&times, 2.0, w, zeta);
            let fresh = Terms::new(&times, 2.0, w, zeta);
            for j in 0..3 {
                assert_eq!(reused.moment(&amps, j), fresh.moment(&amps, j));
            }
            assert_eq!((reused.b.len(), reused.frequency()), (5, w));
        }
    }
}
