//! The exact model: a square nonlinear system in impulse amplitudes, impulse
//! times and feature frequencies, with residuals and an analytic Jacobian.
//!
//! Everything is dimensionless: times in reference periods, frequencies as
//! ratios r to the reference mode (w = 2 pi r). Each condition is written in
//! the scaled residual `Q` of [`crate::sensitivity`]:
//!
//! - `Sum`: `sum A_i - 1 = 0`;
//! - `Zero { order: j }`: `Re, Im of d^j Q / dw^j = 0` (a zero for j = 0, the
//!   ZVD^k conditions for j = 1..k);
//! - `Hump`: `(|Q|^2 - V^2) / (2V) = 0` and `Re(conj(Q) dQ/dw) / V = 0`, i.e.
//!   `V = limit` and `d(V^2)/dw = 0`, scaled to be of the size of V's error.

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::sensitivity::Terms;

/// Where a condition sits in frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum At {
    /// At a fixed ratio to the reference frequency.
    Pinned(f64),
    /// At an unknown frequency (index into the frequency unknowns).
    Unknown(usize),
}

/// One condition of the system (one or two equations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Condition {
    /// The amplitudes sum to 1 (one equation).
    Sum,
    /// `d^order Q / dw^order = 0` (two equations).
    Zero {
        /// Where.
        at: At,
        /// Damping ratio the condition is evaluated at.
        damping: f64,
        /// Derivative order; 0 is a zero of the curve.
        order: u32,
    },
    /// `V = limit` and `d(V^2)/dw = 0` (two equations).
    Hump {
        /// Where.
        at: At,
        /// Damping ratio.
        damping: f64,
        /// The hump height V.
        limit: f64,
    },
}

impl Condition {
    /// Number of scalar equations.
    pub fn equations(&self) -> usize {
        match self {
            Condition::Sum => 1,
            _ => 2,
        }
    }

    pub(crate) fn at(&self) -> Option<At> {
        match *self {
            Condition::Sum => None,
            Condition::Zero { at, .. } | Condition::Hump { at, .. } => Some(at),
        }
    }

    /// This condition with its parameters moved a fraction `s` of the way to
    /// `other`'s (same kind and location kind), for continuation.
    fn toward(&self, other: &Condition, s: f64) -> Condition {
        let mix = |a: f64, b: f64| a + s * (b - a);
        let at = |a: At, b: At| match (a, b) {
            (At::Pinned(x), At::Pinned(y)) => At::Pinned(mix(x, y)),
            _ => b,
        };
        match (*self, *other) {
            (
                Condition::Zero {
                    at: a, damping: da, ..
                },
                Condition::Zero {
                    at: b,
                    damping: db,
                    order,
                },
            ) => Condition::Zero {
                at: at(a, b),
                damping: mix(da, db),
                order,
            },
            (
                Condition::Hump {
                    at: a,
                    damping: da,
                    limit: la,
                },
                Condition::Hump {
                    at: b,
                    damping: db,
                    limit: lb,
                },
            ) => Condition::Hump {
                at: at(a, b),
                damping: mix(da, db),
                limit: mix(la, lb),
            },
            (_, o) => o,
        }
    }
}

/// How amplitudes enter the exact system (the amplitude *rule* a shaper is
/// held to is certify's `AmplitudeRule`, from the spec's `amplitudes`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExactAmplitudes {
    /// Amplitudes are unknowns.
    Unknown,
    /// Amplitudes are fixed to +1, -1, +1, ... (unity magnitude); not unknowns.
    Alternating,
}

/// A square system of impulse times, amplitudes and feature frequencies.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactModel {
    /// Number of impulses (the first at time 0).
    pub impulses: usize,
    /// Whether amplitudes are unknowns.
    pub amplitudes: ExactAmplitudes,
    /// Number of unknown feature frequencies.
    pub frequencies: usize,
    /// The conditions, the curve's features in ascending frequency first after
    /// `Sum`; `ordered` says which must stay in that order.
    pub conditions: Vec<Condition>,
    /// Indices into `conditions` whose frequencies must strictly increase.
    pub ordered: Vec<usize>,
}

/// A point of the system unpacked: times (t_0 = 0 first), amplitudes and
/// feature frequencies (ratios).
#[derive(Debug, Clone, PartialEq)]
pub struct Unpacked {
    /// Impulse times, reference periods.
    pub times: Vec<f64>,
    /// Impulse amplitudes.
    pub amplitudes: Vec<f64>,
    /// Unknown feature frequencies, ratios.
    pub frequencies: Vec<f64>,
}

/// The [`Terms`] of one point's conditions: a zero's derivative conditions
/// share one frequency and damping, so its terms (an `exp` per impulse) are
/// built once. For the impulse times of one evaluation only.
#[derive(Default)]
struct PointTerms {
    terms: Terms,
    /// The bits of the angular frequency and damping the terms were built at.
    built: Option<(u64, u64)>,
}

impl PointTerms {
    /// The terms at angular frequency `w` and damping `zeta` ([`Terms::set`]).
    fn at(&mut self, times: &[f64], t_ref: f64, w: f64, zeta: f64) -> &Terms {
        let key = Some((w.to_bits(), zeta.to_bits()));
        if self.built != key {
            self.terms.set(times, t_ref, w, zeta);
            self.built = key;
        }
        &self.terms
    }
}

impl ExactModel {
    /// Number of unknowns.
    pub fn unknowns(&self) -> usize {
        let amps = match self.amplitudes {
            ExactAmplitudes::Unknown => self.impulses,
            ExactAmplitudes::Alternating => 0,
        };
        amps + self.impulses.saturating_sub(1) + self.frequencies
    }

    /// Number of scalar equations.
    pub fn equations(&self) -> usize {
        self.conditions.iter().map(Condition::equations).sum()
    }

    /// Whether unknowns and equations agree.
    pub fn is_square(&self) -> bool {
        self.unknowns() == self.equations()
    }

    fn amplitude_offset(&self) -> usize {
        0
    }

    fn time_offset(&self) -> usize {
        match self.amplitudes {
            ExactAmplitudes::Unknown => self.impulses,
            ExactAmplitudes::Alternating => 0,
        }
    }

    fn frequency_offset(&self) -> usize {
        self.time_offset() + self.impulses.saturating_sub(1)
    }

    /// Splits an unknown vector into times, amplitudes and frequencies.
    pub fn unpack(&self, x: &[f64]) -> Unpacked {
        let amplitudes = match self.amplitudes {
            ExactAmplitudes::Unknown => x[..self.impulses].to_vec(),
            ExactAmplitudes::Alternating => (0..self.impulses)
                .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
                .collect(),
        };
        let mut times = Vec::with_capacity(self.impulses);
        times.push(0.0);
        times.extend_from_slice(&x[self.time_offset()..self.frequency_offset()]);
        Unpacked {
            times,
            amplitudes,
            frequencies: x[self.frequency_offset()..].to_vec(),
        }
    }

    /// Builds an unknown vector; `times[0]` (= 0) and fixed amplitudes are dropped.
    pub fn pack(&self, times: &[f64], amplitudes: &[f64], frequencies: &[f64]) -> Vec<f64> {
        let mut x = Vec::with_capacity(self.unknowns());
        if self.amplitudes == ExactAmplitudes::Unknown {
            x.extend_from_slice(amplitudes);
        }
        x.extend_from_slice(&times[1..]);
        x.extend_from_slice(frequencies);
        x
    }

    /// The ratio of a condition at point `p`.
    pub fn ratio_of(&self, at: At, p: &Unpacked) -> f64 {
        match at {
            At::Pinned(r) => r,
            At::Unknown(k) => p.frequencies[k],
        }
    }

    /// The ratios of the `ordered` conditions at `p`, ascending if valid.
    pub fn feature_ratios(&self, p: &Unpacked) -> Vec<f64> {
        self.ordered
            .iter()
            .filter_map(|&c| self.conditions[c].at())
            .map(|at| self.ratio_of(at, p))
            .collect()
    }

    /// This model with every parameter moved a fraction `s` of the way to
    /// `target`'s (which must have the same structure).
    pub fn toward(&self, target: &ExactModel, s: f64) -> ExactModel {
        ExactModel {
            conditions: self
                .conditions
                .iter()
                .zip(&target.conditions)
                .map(|(a, b)| a.toward(b, s))
                .collect(),
            ..target.clone()
        }
    }

    /// Residual vector at `x` (length [`ExactModel::equations`]).
    pub fn residual(&self, x: &[f64]) -> Vec<f64> {
        let p = self.unpack(x);
        let t_ref = *p.times.last().unwrap_or(&0.0);
        let mut out = Vec::with_capacity(self.equations());
        let mut terms = PointTerms::default();
        for c in &self.conditions {
            match *c {
                Condition::Sum => out.push(p.amplitudes.iter().sum::<f64>() - 1.0),
                Condition::Zero { at, damping, order } => {
                    let terms =
                        terms.at(&p.times, t_ref, 2.0 * PI * self.ratio_of(at, &p), damping);
                    let d = terms.moment(&p.amplitudes, order);
                    out.extend([d.re, d.im]);
                }
                Condition::Hump { at, damping, limit } => {
                    let terms =
                        terms.at(&p.times, t_ref, 2.0 * PI * self.ratio_of(at, &p), damping);
                    let q = terms.moment(&p.amplitudes, 0);
                    let q1 = terms.moment(&p.amplitudes, 1);
                    out.push((q.norm_sqr() - limit * limit) / (2.0 * limit));
                    out.push((q.conj() * q1).re / limit);
                }
            }
        }
        out
    }

    /// Dense Jacobian at `x`, row-major (`equations` rows of `unknowns` entries).
    pub fn jacobian(&self, x: &[f64]) -> Vec<Vec<f64>> {
        let p = self.unpack(x);
        let n = self.impulses;
        let t_ref = *p.times.last().unwrap_or(&0.0);
        let cols = self.unknowns();
        let mut rows = Vec::with_capacity(self.equations());
        let mut terms = PointTerms::default();
        for c in &self.conditions {
            match *c {
                Condition::Sum => {
                    let mut row = vec![0.0; cols];
                    if self.amplitudes == ExactAmplitudes::Unknown {
                        row[..n].iter_mut().for_each(|v| *v = 1.0);
                    }
                    rows.push(row);
                }
                Condition::Zero { at, damping, order } => {
                    let terms =
                        terms.at(&p.times, t_ref, 2.0 * PI * self.ratio_of(at, &p), damping);
                    let grads = self.moment_gradient(terms, &p, at, order);
                    rows.push(grads.iter().map(|g| g.re).collect());
                    rows.push(grads.iter().map(|g| g.im).collect());
                }
                Condition::Hump { at, damping, limit } => {
                    let terms =
                        terms.at(&p.times, t_ref, 2.0 * PI * self.ratio_of(at, &p), damping);
                    let q = terms.moment(&p.amplitudes, 0);
                    let q1 = terms.moment(&p.amplitudes, 1);
                    let g0 = self.moment_gradient(terms, &p, at, 0);
                    let g1 = self.moment_gradient(terms, &p, at, 1);
                    rows.push(g0.iter().map(|d| (q.conj() * d).re / limit).collect());
                    rows.push(
                        g0.iter()
                            .zip(&g1)
                            .map(|(d0, d1)| (d0.conj() * q1 + q.conj() * d1).re / limit)
                            .collect(),
                    );
                }
            }
        }
        rows
    }

    /// Gradient of the moment `D_order` with respect to every unknown.
    fn moment_gradient(&self, terms: &Terms, p: &Unpacked, at: At, order: u32) -> Vec<Complex64> {
        let n = self.impulses;
        let mut g = vec![Complex64::new(0.0, 0.0); self.unknowns()];
        if self.amplitudes == ExactAmplitudes::Unknown {
            for i in 0..n {
                g[self.amplitude_offset() + i] = terms.moment_d_amplitude(i, order);
            }
        }
        for i in 1..n {
            let mut d = terms.moment_d_time(p.amplitudes[i], i, order);
            if i == n - 1 {
                d += terms.moment_d_reference_time(&p.amplitudes, order);
            }
            g[self.time_offset() + i - 1] = d;
        }
        if let At::Unknown(k) = at {
            g[self.frequency_offset() + k] = terms.moment(&p.amplitudes, order + 1) * (2.0 * PI);
        }
        g
    }
}
