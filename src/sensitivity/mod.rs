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

mod splane;

pub use splane::{shaper_zeros, SZero};

use std::ops::ControlFlow;

use argmin::core::{CostFunction, Executor};
use argmin::solver::brent::{BrentOpt, BrentRoot};
use num_complex::Complex64;

use crate::kernel::{Kernel, UniformGrid};
use crate::shaper::Shaper;

/// Relative slack with which a curve "stays at or below" a limit (humps
/// touch it exactly): V meets `limit` when `V <= limit (1 + LIMIT_SLACK)`.
/// Relative, so that it means the same at every limit (an absolute slack
/// would pass V = 9 limit at limit 1e-10).
pub const LIMIT_SLACK: f64 = 1e-9;

/// Smallest vibration limit any path accepts (spec curves and bands,
/// built-in families): finer than this the solvers' tolerances (clarabel's
/// 1e-8, the pinned 1e-9) decide the result rather than the limit.
pub const MIN_LIMIT: f64 = 1e-6;
/// The largest V that still meets `limit`: `limit (1 + LIMIT_SLACK)`.
pub fn limit_threshold(limit: f64) -> f64 {
    limit * (1.0 + LIMIT_SLACK)
}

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

/// Kind of a local extremum of a sensitivity curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExtremumKind {
    /// A local maximum: a hump.
    Hump,
    /// A local minimum; a zero when its value is (numerically) 0.
    Dip,
}

/// A refined local extremum of a sensitivity curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    /// Normalised frequency.
    pub ratio: f64,
    /// V there.
    pub value: f64,
    /// Hump or dip.
    pub kind: ExtremumKind,
}

/// Insensitivity I(V): the contiguous band of normalised frequency around the
/// model frequency where the curve stays at or below [`limit_threshold`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Insensitivity {
    /// The vibration limit V the band is measured at.
    pub limit: f64,
    /// Lower edge (normalised frequency).
    pub low: f64,
    /// Upper edge (normalised frequency).
    pub high: f64,
    /// `high - low`.
    pub width: f64,
}

/// A sensitivity curve V(r w0, zeta) as a function of normalised frequency `r`.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    times: Vec<f64>,
    amplitudes: Vec<f64>,
    w0: f64,
    zeta: f64,
}

/// Grid points per unit of normalised frequency when scanning for features.
const SCAN_DENSITY: f64 = 2000.0;
/// How far above the model frequency the insensitivity scan looks.
const SCAN_RATIO_MAX: f64 = 50.0;

impl Curve {
    /// The curve of `shaper` for a mode of angular frequency `w0` (radians per
    /// unit of the shaper's time; 2 pi for a shaper in periods) and damping `zeta`.
    pub fn new(shaper: &Shaper, w0: f64, zeta: f64) -> Self {
        Self {
            times: shaper.times(),
            amplitudes: shaper.amplitudes(),
            w0,
            zeta,
        }
    }

    /// The damping ratio of the curve.
    pub fn damping(&self) -> f64 {
        self.zeta
    }

    fn t_ref(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// A [`Kernel`] loaded with the curve's impulses, for dense evaluation
    /// on uniform grids of angular frequency (ratio times `w0`).
    fn kernel(&self) -> Kernel {
        Kernel::with_impulses(&self.times, &self.amplitudes, self.t_ref(), self.zeta)
    }

    /// V at normalised frequency `ratio`.
    pub fn value(&self, ratio: f64) -> f64 {
        self.moments::<false>(ratio).0.norm()
    }

    /// d(V^2)/d(ratio), smooth everywhere (also at zeros, where V has a cusp).
    pub fn slope_squared(&self, ratio: f64) -> f64 {
        let (q, d) = self.moments::<true>(ratio);
        2.0 * self.w0 * (q.conj() * d).re
    }

    /// `D_0` and (with `SLOPE`) `D_1` at one ratio, term by term in the order
    /// [`Terms`] sums them, without allocating: the direct path of the
    /// single-point evaluations (Brent refinement) that dense scans hand on.
    fn moments<const SLOPE: bool>(&self, ratio: f64) -> (Complex64, Complex64) {
        let (w, u, t_ref) = (ratio * self.w0, direction(self.zeta), self.t_ref());
        let zero = Complex64::new(0.0, 0.0);
        self.times
            .iter()
            .zip(&self.amplitudes)
            .fold((zero, zero), |(q, d), (&t, &a)| {
                let b = u * t - self.zeta * t_ref;
                let e = (b * w).exp();
                (q + a * e, if SLOPE { d + a * b * e } else { d })
            })
    }

    /// V at `n` evenly spaced ratios from `lo` to `hi` inclusive (at least
    /// two), evaluated by the uniform-grid [`Kernel`].
    pub fn sample(&self, lo: f64, hi: f64, n: usize) -> Vec<(f64, f64)> {
        let grid_r = UniformGrid::spanning(lo, hi, n);
        let mut values = vec![0.0; grid_r.len];
        self.kernel().vibration(grid_r.scaled(self.w0), &mut values);
        grid(lo, hi, n).zip(values).collect()
    }

    /// All local extrema strictly inside `[lo, hi]`, located on a dense grid and
    /// refined by Brent's method on d(V^2)/dr to about 1e-13 in ratio.
    pub fn extrema(&self, lo: f64, hi: f64) -> Vec<Extremum> {
        self.located(lo, hi, None)
    }

    /// The extrema of [`Curve::extrema`], only those of kind `only` when it
    /// is given (the others are located but not refined). The slope is
    /// scanned a kernel block at a time, each interval judged once the point
    /// after it is known, so no grid-sized buffer is needed.
    fn located(&self, lo: f64, hi: f64, only: Option<ExtremumKind>) -> Vec<Extremum> {
        let n = scan_points(lo, hi);
        let grid_r = UniformGrid::spanning(lo, hi, n);
        let ratio_at = |k: usize| {
            if k == grid_r.len - 1 {
                hi
            } else {
                grid_r.at(k)
            }
        };
        let mut found = Vec::new();
        // An exact zero of the slope on a grid point is claimed by the
        // interval to its right, so it is reported once; `after` is the
        // slope two points on (`None` past the grid's end).
        let mut judge = |k: usize, g0: f64, g1: f64, after: Option<f64>| {
            let kind = if g0 > 0.0 && g1 <= 0.0 && !(g1 == 0.0 && after.is_some_and(|g| g > 0.0)) {
                ExtremumKind::Hump
            } else if g0 < 0.0 && g1 >= 0.0 && !(g1 == 0.0 && after.is_some_and(|g| g < 0.0)) {
                ExtremumKind::Dip
            } else {
                return;
            };
            if only.is_some_and(|o| o != kind) {
                return;
            }
            let ratio = if g1 == 0.0 {
                ratio_at(k + 1)
            } else {
                bracketed_root(|r| self.slope_squared(r), ratio_at(k), ratio_at(k + 1))
            };
            found.push(Extremum {
                ratio,
                value: self.value(ratio),
                kind,
            });
        };
        // The two latest slopes, at grid points `next - 2` and `next - 1`.
        let (mut g0, mut g1) = (0.0, 0.0);
        let mut next = 0;
        self.kernel()
            .for_each_block(grid_r.scaled(self.w0), 1, |b| {
                for m in 0..b.len() {
                    // d(V^2)/d(ratio) = w0 d(V^2)/dw; only the sign is scanned.
                    let g = b.slope(m) * self.w0;
                    // Most intervals keep their sign: judged here, without a call.
                    let turns = (g0 > 0.0 && g1 <= 0.0) || (g0 < 0.0 && g1 >= 0.0);
                    if next >= 2 && turns {
                        judge(next - 2, g0, g1, Some(g));
                    }
                    (g0, g1) = (g1, g);
                    next += 1;
                }
            });
        if next >= 2 {
            judge(next - 2, g0, g1, None);
        }
        found
    }

    /// The humps (local maxima) inside `[lo, hi]`.
    pub fn humps(&self, lo: f64, hi: f64) -> Vec<Extremum> {
        self.located(lo, hi, Some(ExtremumKind::Hump))
    }

    /// The local minima inside `[lo, hi]` (zeros among them).
    pub fn dips(&self, lo: f64, hi: f64) -> Vec<Extremum> {
        self.located(lo, hi, Some(ExtremumKind::Dip))
    }

    /// The largest V on `[lo, hi]`: the endpoints and every refined hump.
    pub fn max_on(&self, lo: f64, hi: f64) -> (f64, f64) {
        self.max_among(lo, hi, &self.humps(lo, hi))
    }

    /// The largest V on `[lo, hi]` given its humps there (from
    /// [`Curve::humps`]): the endpoints and every hump.
    pub fn max_among(&self, lo: f64, hi: f64, humps: &[Extremum]) -> (f64, f64) {
        let mut best = (lo, self.value(lo));
        let end = (hi, self.value(hi));
        if end.1 > best.1 {
            best = end;
        }
        for h in humps {
            if h.value > best.1 {
                best = (h.ratio, h.value);
            }
        }
        best
    }

    /// Insensitivity I(limit) around the model frequency (ratio 1): edges found
    /// by scanning outward (refining any hump inside a step) and refining the
    /// first crossing of [`limit_threshold`] by Brent's method. If V(1) already
    /// exceeds the limit the band is empty (`low = high = 1`). The upper edge
    /// stops at ratio 50 if the curve never rises.
    pub fn insensitivity(&self, limit: f64) -> Insensitivity {
        self.insensitivity_beyond(limit, (1.0, 1.0))
    }

    /// [`Curve::insensitivity`] for a curve already known to stay at or
    /// below [`limit_threshold`] on `known = (a, b)` with `a <= 1 <= b` (a checked
    /// region): no edge lies inside, so the walks start at `a` and `b`. The
    /// edges are the same crossings, refined the same way.
    pub fn insensitivity_beyond(&self, limit: f64, known: (f64, f64)) -> Insensitivity {
        let threshold = limit_threshold(limit);
        if self.value(1.0).is_nan() || self.value(1.0) > threshold {
            return Insensitivity {
                limit,
                low: 1.0,
                high: 1.0,
                width: 0.0,
            };
        }
        let (a, b) = if known.0 <= 1.0 && 1.0 <= known.1 {
            known
        } else {
            (1.0, 1.0)
        };
        let low = self.edge(threshold, a, -1.0);
        let high = self.edge(threshold, b, 1.0);
        Insensitivity {
            limit,
            low,
            high,
            width: high - low,
        }
    }

    /// First crossing of `threshold` walking from ratio `start` in
    /// `direction` (+-1) in steps of `1 / SCAN_DENSITY` (V and its slope at
    /// the steps by the uniform-grid [`Kernel`], a chunk at a time, each
    /// chunk's blocks only up to the crossing).
    fn edge(&self, threshold: f64, start: f64, direction: f64) -> f64 {
        let step = 1.0 / SCAN_DENSITY;
        let end = if direction > 0.0 { SCAN_RATIO_MAX } else { 0.0 };
        let excess = |r: f64| self.value(r) - threshold;
        let slope = |r: f64| self.slope_squared(r);
        if (end - start) * direction <= 0.0 {
            return end;
        }
        // Steps k = 1..last land strictly before `end`; step `last` is `end`.
        let last = ((end - start) * direction / step).ceil().max(1.0) as usize;
        // The step from `prev` to `next` (V and the slope at `next`): the
        // edge, if it lies in between.
        let crossing = |(prev, slope_prev): (f64, f64), next: f64, value: f64, slope_next: f64| {
            let (lo, hi, slope_lo, slope_hi) = if direction > 0.0 {
                (prev, next, slope_prev, slope_next)
            } else {
                (next, prev, slope_next, slope_prev)
            };
            // A hump inside the step may poke above the threshold between grid points.
            let peak = (slope_lo > 0.0 && slope_hi <= 0.0)
                .then(|| bracketed_root(slope, lo, hi))
                .filter(|&r| excess(r) > 0.0);
            peak.or((value - threshold > 0.0).then_some(next))
                .map(|bad| bracketed_root(excess, prev, bad))
        };
        // Most steps neither cross nor hold a hump: told apart here, without a call.
        let quiet = |(_, slope_prev): (f64, f64), value: f64, slope_next: f64| {
            let hump = if direction > 0.0 {
                slope_prev > 0.0 && slope_next <= 0.0
            } else {
                slope_next > 0.0 && slope_prev <= 0.0
            };
            !hump && value - threshold <= 0.0
        };
        let mut at = (start, slope(start));
        let mut kernel = self.kernel();
        for first in (1..last).step_by(EDGE_CHUNK) {
            let grid = UniformGrid::new(
                start + direction * first as f64 * step,
                direction * step,
                EDGE_CHUNK,
            );
            let walked = kernel.try_for_each_block(grid.scaled(self.w0), 1, |b| {
                for m in 0..b.len() {
                    let k = first + b.first() + m;
                    if k == last {
                        return ControlFlow::Break(None);
                    }
                    let value = b.value(m);
                    let slope = self.w0 * b.slope(m);
                    let next = start + direction * k as f64 * step;
                    if !quiet(at, value, slope) {
                        if let Some(edge) = crossing(at, next, value, slope) {
                            return ControlFlow::Break(Some(edge));
                        }
                    }
                    at = (next, slope);
                }
                ControlFlow::Continue(())
            });
            if let ControlFlow::Break(Some(edge)) = walked {
                return edge;
            }
        }
        crossing(at, end, self.value(end), slope(end)).unwrap_or(end)
    }
}

/// Steps of the insensitivity walk evaluated per kernel call (most edges lie
/// within a few hundred steps of the model frequency).
const EDGE_CHUNK: usize = 256;

fn scan_points(lo: f64, hi: f64) -> usize {
    (((hi - lo) * SCAN_DENSITY).ceil() as usize).clamp(8, 2_000_000)
}

/// `n` evenly spaced points from `lo` to `hi` inclusive.
pub fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    let n = n.max(2);
    let step = (hi - lo) / (n - 1) as f64;
    (0..n).map(move |k| if k == n - 1 { hi } else { lo + step * k as f64 })
}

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

    /// The undamped three-hump EI (eq. 29 at V = 5 %) on a curve of damping
    /// 0.07: humps and dips on both sides of the model frequency.
    fn damped_ei3() -> Curve {
        let ei3 = crate::families::three_hump_ei(0.05).unwrap();
        Curve::new(&ei3, 2.0 * PI, 0.07)
    }

    #[test]
    fn block_scan_finds_what_a_whole_grid_scan_finds() {
        let curve = damped_ei3();
        let (lo, hi) = (0.2, 2.3);
        // Reference: the slope on the whole grid into one buffer (the same
        // kernel values), every interval judged with the buffer at hand.
        let n = scan_points(lo, hi);
        let rs: Vec<f64> = grid(lo, hi, n).collect();
        let mut gs = vec![0.0; n];
        curve
            .kernel()
            .slope(UniformGrid::spanning(lo, hi, n).scaled(curve.w0), &mut gs);
        gs.iter_mut().for_each(|g| *g *= curve.w0);
        let mut reference = Vec::new();
        for k in 0..n - 1 {
            let (g0, g1) = (gs[k], gs[k + 1]);
            let kind = if g0 > 0.0 && g1 <= 0.0 {
                ExtremumKind::Hump
            } else if g0 < 0.0 && g1 >= 0.0 {
                ExtremumKind::Dip
            } else {
                continue;
            };
            let ratio = bracketed_root(|r| curve.slope_squared(r), rs[k], rs[k + 1]);
            reference.push(Extremum {
                ratio,
                value: curve.value(ratio),
                kind,
            });
        }
        let found = curve.extrema(lo, hi);
        // Damping 0.07 on the undamped design: two humps near the model
        // frequency with three dips beside them, and the next hump up.
        assert_eq!(found.len(), 6, "{found:?}");
        assert_eq!(found, reference);
        let only = |kind| -> Vec<Extremum> {
            reference
                .iter()
                .copied()
                .filter(|e| e.kind == kind)
                .collect()
        };
        assert_eq!(curve.humps(lo, hi), only(ExtremumKind::Hump));
        assert_eq!(curve.dips(lo, hi), only(ExtremumKind::Dip));
        // Independently of the kernel: the direct slope changes sign across
        // every refined extremum, the right way.
        for e in &found {
            let (before, after) = (
                curve.slope_squared(e.ratio - 1e-6),
                curve.slope_squared(e.ratio + 1e-6),
            );
            match e.kind {
                ExtremumKind::Hump => assert!(before > 0.0 && after < 0.0, "{e:?}"),
                ExtremumKind::Dip => assert!(before < 0.0 && after > 0.0, "{e:?}"),
            }
        }
    }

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

    #[test]
    fn brent_finds_a_simple_root() {
        let r = bracketed_root(|x| x * x - 2.0, 0.0, 2.0);
        assert_abs_diff_eq!(r, 2f64.sqrt(), epsilon = 1e-13);
    }
}
