//! The largest V over a band's ratio x damping region, proven rather than
//! sampled (docs/mathematics.md, "The band bound").
//!
//! `f = V^2 = |Q|^2` is smooth in ratio r and damping zeta (V itself has a
//! cusp at every zero). The region is cut into cells; on a cell with corners
//! evaluated exactly, the bilinear interpolant of `f` takes its maximum at a
//! corner, and differs from `f` by at most `(M_r h_r^2 + M_z h_z^2) / 8`,
//! where `M_r`, `M_z` bound `|f_rr|`, `|f_zz|` on the cell and `h_r`, `h_z`
//! are its sides. The curvature bounds come from the impulses alone:
//! `|f_rr| <= 2 (|Q| |Q_rr| + |Q_r|^2)` with every factor bounded by sums of
//! `|A_i|` times powers of the times and the largest exponential factor on
//! the cell (tightened by the values at the corners). A cell whose bound is
//! at most the level is cleared; one with a corner above the level holds a
//! violation; any other is halved along the side that contributes more, until
//! every cell is one or the other. The bound falls like `h^2` towards the
//! true maximum, so a curve that touches the level from below is cleared once
//! the cells are small enough for the `1e-9` slack of [`limit_threshold`].
//!
//! [`limit_threshold`]: crate::sensitivity::limit_threshold

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::sensitivity::bracketed_max;
use crate::shaper::Shaper;

/// A ratio x damping region around one mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Region {
    /// Frequency of the region's mode as a ratio to the reference mode.
    pub mode_ratio: f64,
    /// Lowest and highest ratio to that mode.
    pub ratio: [f64; 2],
    /// Lowest and highest damping ratio (equal for one damping).
    pub damping: [f64; 2],
}

/// What the search established about `max V` over a region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Verdict {
    /// Every cell is cleared: V is at most `bound` everywhere in the region.
    Cleared {
        /// The proven upper bound of V (at most the level).
        bound: f64,
    },
    /// V exceeds the level at the worst point.
    Exceeded,
    /// The refinement budget ran out before every cell was decided.
    Unresolved,
    /// The caller's `stop` said so before every cell was decided.
    Stopped,
}

/// The outcome of [`search`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RegionMax {
    /// The largest V evaluated, refined by a local search: `(ratio, damping, V)`.
    pub worst: (f64, f64, f64),
    /// Points above the level, worst first, at most [`MAX_VIOLATIONS`] and
    /// no two within one initial cell of each other.
    pub violations: Vec<(f64, f64, f64)>,
    /// The verdict.
    pub verdict: Verdict,
    /// Corners evaluated (the work done).
    pub evaluations: usize,
}

/// Most violating points [`search`] reports.
pub(crate) const MAX_VIOLATIONS: usize = 16;
/// Phase change (radians) across one initial cell: fine enough that most
/// cells away from the level clear at once.
const INITIAL_PHASE: f64 = 0.5;
/// Most initial cells along one side.
const MAX_INITIAL: usize = 1 << 14;
/// Most corners evaluated in one search before giving up (`Unresolved`).
const MAX_EVALUATIONS: usize = 4_000_000;
/// Smallest cell side, relative to the region's, before giving up.
const MIN_SIDE: f64 = 1e-13;

/// The shaper's impulses in the form the bounds use.
struct Impulses {
    /// Times `t_i` (the first is 0).
    t: Vec<f64>,
    /// Time to the last impulse `d_i = t_n - t_i`.
    d: Vec<f64>,
    /// Amplitudes.
    a: Vec<f64>,
    /// `2 pi` times the mode ratio: angular frequency per unit ratio.
    w0: f64,
}

/// `Q`, `dQ/dr` and `dQ/dzeta` at one point, and `f = |Q|^2`.
#[derive(Debug, Clone, Copy)]
struct Corner {
    r: f64,
    z: f64,
    q: Complex64,
    qr: Complex64,
    qz: Complex64,
    f: f64,
}

impl Impulses {
    fn new(shaper: &Shaper, mode_ratio: f64) -> Self {
        let t = shaper.times();
        let last = t.last().copied().unwrap_or(0.0);
        Self {
            d: t.iter().map(|&ti| last - ti).collect(),
            a: shaper.amplitudes(),
            t,
            w0: 2.0 * PI * mode_ratio,
        }
    }

    /// `Q = sum_i A_i exp(-w zeta d_i) exp(i w s t_i)` (`w = w0 r`,
    /// `s = sqrt(1 - zeta^2)`) and its two partial derivatives:
    /// `dQ/dr = w0 sum_i A_i beta_i g_i` with `beta_i = -zeta d_i + i s t_i`,
    /// `dQ/dzeta = w sum_i A_i gamma_i g_i` with `gamma_i = -d_i - i (zeta / s) t_i`.
    fn corner(&self, r: f64, z: f64) -> Corner {
        let w = self.w0 * r;
        let s = (1.0 - z * z).max(0.0).sqrt();
        let k = if s > 0.0 { z / s } else { 0.0 };
        let zero = Complex64::new(0.0, 0.0);
        let (mut q, mut qr, mut qz) = (zero, zero, zero);
        for ((&t, &d), &a) in self.t.iter().zip(&self.d).zip(&self.a) {
            let (sin, cos) = (w * s * t).sin_cos();
            let g = Complex64::new(cos, sin) * (a * (-w * z * d).exp());
            q += g;
            qr += g * Complex64::new(-z * d, s * t);
            qz += g * Complex64::new(-d, -k * t);
        }
        let (qr, qz) = (qr * self.w0, qz * w);
        Corner {
            r,
            z,
            q,
            qr,
            qz,
            f: q.norm_sqr(),
        }
    }

    /// Bounds on `|Q|`, its first and second partial derivatives over the
    /// cell `[r0, r1] x [z0, z1]` (`r0 >= 0`, `0 <= z0 <= z1 < 1`).
    fn bounds(&self, [r0, r1]: [f64; 2], [z0, z1]: [f64; 2]) -> Bounds {
        let w1 = self.w0 * r1;
        let s1 = (1.0 - z1 * z1).max(f64::MIN_POSITIVE).sqrt();
        let k1 = z1 / s1;
        let mut b = Bounds::default();
        for ((&t, &d), &a) in self.t.iter().zip(&self.d).zip(&self.a) {
            // |g_i| = exp(-w zeta d_i) is largest at the cell's lowest w and zeta.
            let g = a.abs() * (-self.w0 * r0 * z0 * d).exp();
            // |beta_i|^2 = zeta^2 d^2 + (1 - zeta^2) t^2 is linear in zeta^2:
            // largest at an end.
            let beta2 = (z0 * z0 * d * d + (1.0 - z0 * z0) * t * t)
                .max(z1 * z1 * d * d + (1.0 - z1 * z1) * t * t);
            let beta = beta2.sqrt();
            // |gamma_i|^2 = d^2 + (zeta / s)^2 t^2 grows with zeta.
            let gamma2 = d * d + k1 * k1 * t * t;
            let gamma = gamma2.sqrt();
            b.q += g;
            b.qr += g * beta;
            b.qrr += g * beta2;
            b.qz += g * gamma;
            // d gamma_i / dzeta = -i t_i / s^3.
            b.qzz += g * (w1 * t / (s1 * s1 * s1) + w1 * w1 * gamma2);
            // d(beta_i g_i)/dzeta = gamma_i (1 + w beta_i) g_i.
            b.qrz += g * gamma * (1.0 + w1 * beta);
        }
        let w0 = self.w0;
        Bounds {
            q: b.q,
            qr: w0 * b.qr,
            qrr: w0 * w0 * b.qrr,
            qz: w1 * b.qz,
            qzz: b.qzz,
            qrz: w0 * b.qrz,
        }
    }
}

/// Upper bounds of `|Q|`, `|Q_r|`, `|Q_rr|`, `|Q_z|`, `|Q_zz|`, `|Q_rz|` on a cell.
#[derive(Debug, Clone, Copy, Default)]
struct Bounds {
    q: f64,
    qr: f64,
    qrr: f64,
    qz: f64,
    qzz: f64,
    qrz: f64,
}

/// A cell: its sides, its corners (two for one damping, else four:
/// (r0, z0), (r1, z0), (r0, z1), (r1, z1)) and the bounds of the initial
/// cell it lies in (valid on every part of it).
struct Cell {
    r: [f64; 2],
    z: [f64; 2],
    corners: [Corner; 4],
    bounds: Bounds,
}

impl Cell {
    fn flat(&self) -> bool {
        self.z[0] == self.z[1]
    }

    fn corners(&self) -> &[Corner] {
        if self.flat() {
            &self.corners[..2]
        } else {
            &self.corners
        }
    }

    /// The largest corner value, and the error terms `M_r h_r^2 / 8` and
    /// `M_z h_z^2 / 8` of the bilinear interpolant.
    fn bound(&self) -> (f64, f64, f64) {
        let b = &self.bounds;
        let (hr, hz) = (self.r[1] - self.r[0], self.z[1] - self.z[0]);
        let corners = self.corners();
        let top = corners.iter().map(|c| c.f).fold(0.0, f64::max);
        // Every point lies within half a side of some corner in each
        // coordinate, and within a whole side of every corner.
        let near = |value: &dyn Fn(&Corner) -> f64, dr: f64, dz: f64, global: f64| {
            let from_max =
                corners.iter().map(value).fold(0.0, f64::max) + 0.5 * (hr * dr + hz * dz);
            let from_any = corners
                .iter()
                .map(|c| value(c) + hr * dr + hz * dz)
                .fold(f64::INFINITY, f64::min);
            global.min(from_max).min(from_any)
        };
        let q = near(&|c| c.q.norm(), b.qr, b.qz, b.q);
        let qr = near(&|c| c.qr.norm(), b.qrr, b.qrz, b.qr);
        let mr = 2.0 * (q * b.qrr + qr * qr);
        let ez = if hz > 0.0 {
            let qz = near(&|c| c.qz.norm(), b.qrz, b.qzz, b.qz);
            2.0 * (q * b.qzz + qz * qz) * hz * hz / 8.0
        } else {
            0.0
        };
        (top, mr * hr * hr / 8.0, ez)
    }
}

/// Searches `region` of `shaper` (times in reference periods) for V above
/// `level`: either every cell is cleared (V <= the returned bound <= level
/// everywhere), or points above the level are found, or the budget runs
/// out, or `stop` (asked before each cell is decided: a deadline; one or two
/// corner evaluations between two asks) returns true.
pub(crate) fn search(
    shaper: &Shaper,
    region: &Region,
    level: f64,
    stop: &dyn Fn() -> bool,
) -> RegionMax {
    let imp = Impulses::new(shaper, region.mode_ratio);
    let [r_lo, r_hi] = region.ratio;
    let [z_lo, z_hi] = region.damping;
    let level2 = level * level;
    let duration = shaper.duration().max(1e-3);
    // Initial cells: about INITIAL_PHASE of phase change across each.
    let phase_r = (r_hi - r_lo) * imp.w0 * duration;
    let s_hi = (1.0 - z_hi * z_hi).max(1e-12).sqrt();
    let phase_z = (z_hi - z_lo) * imp.w0 * r_hi * duration / s_hi;
    let count = |phase: f64| ((phase / INITIAL_PHASE).ceil() as usize).clamp(1, MAX_INITIAL);
    let nr = count(phase_r);
    let nz = if z_hi > z_lo { count(phase_z) } else { 0 };
    let at = |lo: f64, hi: f64, n: usize, k: usize| {
        if k == n {
            hi
        } else {
            lo + (hi - lo) * k as f64 / n as f64
        }
    };
    let rs: Vec<f64> = (0..=nr).map(|k| at(r_lo, r_hi, nr, k)).collect();
    let zs: Vec<f64> = (0..=nz).map(|k| at(z_lo, z_hi, nz.max(1), k)).collect();
    let grid: Vec<Vec<Corner>> = zs
        .iter()
        .map(|&z| rs.iter().map(|&r| imp.corner(r, z)).collect())
        .collect();
    let mut evaluations = rs.len() * zs.len();
    let mut worst = grid[0][0];
    let mut violations: Vec<Corner> = Vec::new();
    let note = |c: &Corner, worst: &mut Corner, violations: &mut Vec<Corner>| {
        if c.f > worst.f {
            *worst = *c;
        }
        if c.f > level2 {
            violations.push(*c);
        }
    };
    for row in &grid {
        for c in row {
            note(c, &mut worst, &mut violations);
        }
    }
    let min_r = MIN_SIDE * (r_hi - r_lo).max(r_hi.abs()).max(1e-300);
    let min_z = MIN_SIDE * (z_hi - z_lo).max(1e-300);
    let mut bound2: f64 = 0.0;
    let mut unresolved = false;
    let mut stopped = false;
    let mut stack: Vec<Cell> = Vec::new();
    'cells: for j in 0..zs.len().saturating_sub(1).max(1) {
        let (ja, jb) = if nz == 0 { (0, 0) } else { (j, j + 1) };
        for i in 0..nr {
            let (r, z) = ([rs[i], rs[i + 1]], [zs[ja], zs[jb]]);
            stack.push(Cell {
                r,
                z,
                corners: [grid[ja][i], grid[ja][i + 1], grid[jb][i], grid[jb][i + 1]],
                bounds: imp.bounds(r, z),
            });
            while let Some(cell) = stack.pop() {
                if stop() {
                    stopped = true;
                    break 'cells;
                }
                let (top, er, ez) = cell.bound();
                if top > level2 {
                    // A violation lies at a corner (noted when evaluated).
                    continue;
                }
                if top + er + ez <= level2 {
                    bound2 = bound2.max(top + er + ez);
                    continue;
                }
                let split_r = er >= ez;
                let side = if split_r {
                    cell.r[1] - cell.r[0]
                } else {
                    cell.z[1] - cell.z[0]
                };
                if side < if split_r { min_r } else { min_z } || evaluations >= MAX_EVALUATIONS {
                    unresolved = true;
                    continue;
                }
                let [a, b, c, d] = cell.corners;
                let children = if split_r {
                    let m = 0.5 * (cell.r[0] + cell.r[1]);
                    let lower = imp.corner(m, cell.z[0]);
                    let upper = if cell.flat() {
                        lower
                    } else {
                        imp.corner(m, cell.z[1])
                    };
                    evaluations += if cell.flat() { 1 } else { 2 };
                    note(&lower, &mut worst, &mut violations);
                    note(&upper, &mut worst, &mut violations);
                    [
                        Cell {
                            r: [cell.r[0], m],
                            z: cell.z,
                            corners: [a, lower, c, upper],
                            bounds: cell.bounds,
                        },
                        Cell {
                            r: [m, cell.r[1]],
                            z: cell.z,
                            corners: [lower, b, upper, d],
                            bounds: cell.bounds,
                        },
                    ]
                } else {
                    let m = 0.5 * (cell.z[0] + cell.z[1]);
                    let left = imp.corner(cell.r[0], m);
                    let right = imp.corner(cell.r[1], m);
                    evaluations += 2;
                    note(&left, &mut worst, &mut violations);
                    note(&right, &mut worst, &mut violations);
                    [
                        Cell {
                            r: cell.r,
                            z: [cell.z[0], m],
                            corners: [a, b, left, right],
                            bounds: cell.bounds,
                        },
                        Cell {
                            r: cell.r,
                            z: [m, cell.z[1]],
                            corners: [left, right, c, d],
                            bounds: cell.bounds,
                        },
                    ]
                };
                stack.extend(children);
            }
        }
    }
    let cell_r = (r_hi - r_lo) / nr as f64;
    let cell_z = if nz == 0 {
        0.0
    } else {
        (z_hi - z_lo) / nz as f64
    };
    let verdict = if !violations.is_empty() {
        Verdict::Exceeded
    } else if stopped {
        Verdict::Stopped
    } else if unresolved {
        Verdict::Unresolved
    } else {
        Verdict::Cleared {
            bound: bound2.sqrt(),
        }
    };
    let refine = |c: &Corner| refined(&imp, region, (c.r, c.z, c.f.sqrt()), (cell_r, cell_z));
    violations.sort_by(|a, b| b.f.total_cmp(&a.f));
    let mut distinct: Vec<(f64, f64, f64)> = Vec::new();
    for v in &violations {
        let apart = |o: &(f64, f64, f64)| {
            (o.0 - v.r).abs() > cell_r || (cell_z > 0.0 && (o.1 - v.z).abs() > cell_z)
        };
        if distinct.iter().all(apart) {
            distinct.push(refine(v));
            if distinct.len() == MAX_VIOLATIONS {
                break;
            }
        }
    }
    RegionMax {
        worst: distinct.first().copied().unwrap_or_else(|| refine(&worst)),
        violations: distinct,
        verdict,
        evaluations,
    }
}

/// A local maximum of V near `start` (ratio, damping, V): alternate Brent
/// searches in ratio and in damping within one initial cell of it, inside the
/// region; never below `start`.
fn refined(
    imp: &Impulses,
    region: &Region,
    start: (f64, f64, f64),
    (dr, dz): (f64, f64),
) -> (f64, f64, f64) {
    let v = |r: f64, z: f64| imp.corner(r, z).f.sqrt();
    let (mut r, mut z, mut best) = start;
    let [r_lo, r_hi] = region.ratio;
    let [z_lo, z_hi] = region.damping;
    for _ in 0..4 {
        let (rr, vr) = bracketed_max(|x| v(x, z), (r - dr).max(r_lo), (r + dr).min(r_hi));
        let mut moved = false;
        if vr > best {
            (r, best, moved) = (rr, vr, true);
        }
        if dz > 0.0 {
            let (zz, vz) = bracketed_max(|y| v(r, y), (z - dz).max(z_lo), (z + dz).min(z_hi));
            if vz > best {
                (z, best, moved) = (zz, vz, true);
            }
        }
        if !moved {
            break;
        }
    }
    (r, z, best)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of the corner's `f` against its analytic partials.
    #[test]
    fn corner_derivatives_match_differences() {
        let s = Shaper::from_parts(&[0.0, 0.37, 0.81, 1.3], &[0.3, -0.2, 0.6, 0.3]).unwrap();
        let imp = Impulses::new(&s, 1.7);
        let (r, z, h) = (0.93, 0.21, 1e-6);
        let c = imp.corner(r, z);
        let dr = (imp.corner(r + h, z).q - imp.corner(r - h, z).q) / (2.0 * h);
        let dz = (imp.corner(r, z + h).q - imp.corner(r, z - h).q) / (2.0 * h);
        assert!(
            (dr - c.qr).norm() < 1e-7 * c.qr.norm().max(1.0),
            "{dr} {}",
            c.qr
        );
        assert!(
            (dz - c.qz).norm() < 1e-7 * c.qz.norm().max(1.0),
            "{dz} {}",
            c.qz
        );
        // V agrees with eq. 1 written out.
        let w = 2.0 * PI * 1.7 * r;
        let wd = w * (1.0 - z * z).sqrt();
        let (t, a) = (s.times(), s.amplitudes());
        let (mut re, mut im) = (0.0, 0.0);
        for (ti, ai) in t.iter().zip(&a) {
            let e = ai * (z * w * (ti - 1.3)).exp();
            re += e * (wd * ti).cos();
            im += e * (wd * ti).sin();
        }
        assert!((c.f - (re * re + im * im)).abs() < 1e-14);
    }

    /// Every bound holds on a cell: the largest |Q|, its partials and the
    /// second partials of f on a fine grid inside stay below them.
    #[test]
    fn cell_bounds_hold() {
        let s = Shaper::from_parts(&[0.0, 0.4, 0.9, 1.6], &[0.5, -0.3, 0.5, 0.3]).unwrap();
        let imp = Impulses::new(&s, 1.0);
        let (rc, zc) = ([0.6, 1.4], [0.05, 0.6]);
        let b = imp.bounds(rc, zc);
        let h = 1e-4;
        let f = |r: f64, z: f64| imp.corner(r, z).f;
        let (mut frr, mut fzz): (f64, f64) = (0.0, 0.0);
        for i in 1..40 {
            for j in 1..40 {
                let r = rc[0] + (rc[1] - rc[0]) * i as f64 / 40.0;
                let z = zc[0] + (zc[1] - zc[0]) * j as f64 / 40.0;
                let c = imp.corner(r, z);
                assert!(c.q.norm() <= b.q && c.qr.norm() <= b.qr && c.qz.norm() <= b.qz);
                frr = frr.max(((f(r + h, z) - 2.0 * c.f + f(r - h, z)) / (h * h)).abs());
                fzz = fzz.max(((f(r, z + h) - 2.0 * c.f + f(r, z - h)) / (h * h)).abs());
            }
        }
        assert!(frr <= 2.0 * (b.q * b.qrr + b.qr * b.qr), "{frr}");
        assert!(fzz <= 2.0 * (b.q * b.qzz + b.qz * b.qz), "{fzz}");
    }

    /// A `stop` that says so ends the search before the next cell, with
    /// the verdict `Stopped`, not `Cleared`: what a deadline in the band
    /// solver's dense evaluation relies on.
    #[test]
    fn a_stop_ends_the_search_before_the_next_cell() {
        // 41 impulses over 5 periods, amplitudes a Hann window, over a wide
        // damped region: a long shaper, as the band solver's are.
        let n = 41;
        let window: Vec<f64> = (0..n)
            .map(|k| (PI * (k as f64 + 0.5) / n as f64).sin().powi(2))
            .collect();
        let sum: f64 = window.iter().sum();
        let times: Vec<f64> = (0..n).map(|k| k as f64 * 0.125).collect();
        let amplitudes: Vec<f64> = window.iter().map(|w| w / sum).collect();
        let s = Shaper::from_parts(&times, &amplitudes).unwrap();
        let region = Region {
            mode_ratio: 1.0,
            ratio: [0.3, 3.0],
            damping: [0.0, 0.3],
        };
        // Just above the largest V: the cells around it must shrink to prove it.
        let level = search(&s, &region, 10.0, &|| false).worst.2 * (1.0 + 1e-12);
        let whole = search(&s, &region, level, &|| false);
        assert!(
            matches!(whole.verdict, Verdict::Cleared { bound } if bound <= level),
            "{:?}",
            whole.verdict
        );
        // Stopped at the k-th ask: k - 1 cells decided, each split adding
        // one or two corners to the initial grid's.
        let stopped_at = |k: usize| {
            let asked = std::cell::Cell::new(0);
            let cut = search(&s, &region, level, &|| {
                asked.set(asked.get() + 1);
                asked.get() >= k
            });
            assert_eq!(asked.get(), k);
            assert_eq!(cut.verdict, Verdict::Stopped);
            assert!(cut.worst.2 <= whole.worst.2);
            cut.evaluations
        };
        let initial = stopped_at(1);
        for k in [2, 10, 30] {
            let extra = stopped_at(k) - initial;
            assert!(extra <= 2 * (k - 1), "{k}: {extra}");
        }
        // The whole search decides more cells than the stopped ones.
        assert!(
            whole.evaluations > initial + 60,
            "{} {initial}",
            whole.evaluations
        );
    }
}
