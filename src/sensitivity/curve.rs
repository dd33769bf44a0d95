//! The features of a sensitivity curve V(r): samples, extrema (humps and
//! dips) refined by Brent's method, the largest V on an interval, and the
//! insensitivity band.

use std::ops::ControlFlow;

use num_complex::Complex64;

use super::limit::limit_threshold;
use crate::kernel::{Kernel, UniformGrid};
use crate::residual::direction;
use crate::search::bracketed_root;
use crate::shaper::Shaper;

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

/// What one scan of a curve over a ratio interval finds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Scan {
    /// The refined extrema, in order of ratio.
    pub(crate) extrema: Vec<Extremum>,
    /// The largest V at the scan's evenly spaced grid points, `(ratio, V)`.
    pub(crate) grid_max: (f64, f64),
}

/// A sensitivity curve V(r w0, zeta) as a function of normalised frequency `r`.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    pub(super) times: Vec<f64>,
    pub(super) amplitudes: Vec<f64>,
    pub(super) w0: f64,
    pub(super) zeta: f64,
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
        self.located_until(lo, hi, None, &|| false)
            .unwrap_or_default()
    }

    /// The extrema of [`Curve::extrema`], only those of kind `only` when it
    /// is given (the others are located but not refined); `None` once
    /// `stop`, asked before each kernel block of the scan (a deadline),
    /// returns true. Until then the scan is the same, so an answer is the
    /// same numbers.
    pub(crate) fn located_until(
        &self,
        lo: f64,
        hi: f64,
        only: Option<ExtremumKind>,
        stop: &dyn Fn() -> bool,
    ) -> Option<Vec<Extremum>> {
        self.scan::<false>(lo, hi, only, stop).map(|s| s.extrema)
    }

    /// [`Curve::located_until`] with the largest V at the scan's own grid
    /// points, which it evaluates anyway (next to a hump the slope's signs
    /// miss, it can mark it).
    pub(crate) fn scanned_until(
        &self,
        lo: f64,
        hi: f64,
        only: Option<ExtremumKind>,
        stop: &dyn Fn() -> bool,
    ) -> Option<Scan> {
        self.scan::<true>(lo, hi, only, stop)
    }

    /// The scan of both: the grid's largest V only when `GRID_MAX` (the
    /// certificate's wide feature scans have no use for it), `(lo, 0)`
    /// otherwise. The slope is scanned a kernel block at a time, each
    /// interval judged once the point after it is known, so no grid-sized
    /// buffer is needed.
    fn scan<const GRID_MAX: bool>(
        &self,
        lo: f64,
        hi: f64,
        only: Option<ExtremumKind>,
        stop: &dyn Fn() -> bool,
    ) -> Option<Scan> {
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
        // The grid's largest V^2 (the last of equal values) and its index.
        let mut best = (0, 0.0_f64);
        let scanned = self
            .kernel()
            .try_for_each_block(grid_r.scaled(self.w0), 1, |b| {
                if stop() {
                    return ControlFlow::Break(());
                }
                for m in 0..b.len() {
                    if GRID_MAX {
                        let v2 = b.moment(0, m).norm_sqr();
                        if best.1.total_cmp(&v2) != std::cmp::Ordering::Greater {
                            best = (next, v2);
                        }
                    }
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
                ControlFlow::Continue(())
            });
        if scanned.is_break() {
            return None;
        }
        if next >= 2 {
            judge(next - 2, g0, g1, None);
        }
        Some(Scan {
            extrema: found,
            grid_max: (ratio_at(best.0), best.1.sqrt()),
        })
    }

    /// The humps (local maxima) inside `[lo, hi]`.
    pub fn humps(&self, lo: f64, hi: f64) -> Vec<Extremum> {
        self.located_until(lo, hi, Some(ExtremumKind::Hump), &|| false)
            .unwrap_or_default()
    }

    /// The local minima inside `[lo, hi]` (zeros among them).
    pub fn dips(&self, lo: f64, hi: f64) -> Vec<Extremum> {
        self.located_until(lo, hi, Some(ExtremumKind::Dip), &|| false)
            .unwrap_or_default()
    }

    /// The hump inside `[lo, hi]` when the slope turns there from rising to
    /// falling, refined as the scan refines its humps; `None` otherwise (a
    /// hump followed from where it was: [`Curve::humps`] finds them all).
    pub(crate) fn hump_between(&self, lo: f64, hi: f64) -> Option<Extremum> {
        let slope = |r: f64| self.slope_squared(r);
        if !(slope(lo) > 0.0 && slope(hi) < 0.0) {
            return None;
        }
        let ratio = bracketed_root(slope, lo, hi);
        Some(Extremum {
            ratio,
            value: self.value(ratio),
            kind: ExtremumKind::Hump,
        })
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

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The undamped three-hump EI (eq. 29 at V = 5 %) on a curve of damping
    /// 0.07: humps and dips on both sides of the model frequency.
    pub(in crate::sensitivity) fn damped_ei3() -> Curve {
        let ei3 = crate::families::three_hump_ei(0.05).unwrap();
        Curve::new(&ei3, 2.0 * PI, 0.07)
    }

    #[test]
    fn a_scan_reports_its_grids_largest_value() {
        // The same point as `sample` on the scan's own grid and its maximum
        // (the last of equal values), on a damped curve and on the undamped
        // ZV, whose curve |cos(pi r / 2)| peaks at the ends of [0.5, 1.5].
        let zv = crate::families::zv(0.0).unwrap();
        let curves = [damped_ei3(), Curve::new(&zv, 2.0 * PI, 0.0)];
        for curve in &curves {
            for (lo, hi) in [(0.2, 2.3), (0.8, 1.2), (0.5, 1.5), (1.0, 1.0 + 1e-9)] {
                let (ratio, value) = curve
                    .sample(lo, hi, scan_points(lo, hi))
                    .into_iter()
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                let scan = curve.scanned_until(lo, hi, None, &|| false).unwrap();
                assert_eq!(scan.grid_max.0, ratio, "{lo} {hi}");
                assert!(
                    (scan.grid_max.1 - value).abs() <= 1e-15,
                    "{lo} {hi}: {scan:?}"
                );
                assert_eq!(scan.extrema, curve.extrema(lo, hi));
                // No grid point above the refined humps and the edges.
                let top = scan
                    .extrema
                    .iter()
                    .map(|e| e.value)
                    .chain([curve.value(lo), curve.value(hi)])
                    .fold(0.0, f64::max);
                assert!(scan.grid_max.1 <= top + 1e-14, "{lo} {hi}: {top}");
            }
        }
        let scan = curves[1].scanned_until(0.5, 1.5, None, &|| false).unwrap();
        assert!((scan.grid_max.1 - 0.5f64.sqrt()).abs() < 1e-12, "{scan:?}");
        assert!(scan.grid_max.0 == 0.5 || scan.grid_max.0 == 1.5, "{scan:?}");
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
}
