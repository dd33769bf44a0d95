//! Dense evaluation of the scaled residual over uniform grids, with one
//! transcendental per impulse per block of points instead of one per
//! (impulse, point).
//!
//! With the notation of [`crate::sensitivity`], `Q(w) = sum_i A_i exp(w b_i)`
//! and its frequency moments `D_j = d^j Q / dw^j = sum_i A_i b_i^j exp(w b_i)`.
//! On a uniform grid `w_k = w_0 + k h` every term is a geometric sequence in
//! `k`: `exp(w_k b_i) = exp(w_0 b_i) rho_i^k` with `rho_i = exp(h b_i)`, a
//! constant rotation by `h Im b_i` (the damped frequency is linear in `w`) and a
//! constant decay `exp(h Re b_i) <= 1` (`Re b_i = zeta (t_i - t_ref)`).
//!
//! [`Kernel`] evaluates in blocks of [`Kernel::BLOCK`] points. Per impulse it builds a
//! table of `rho_i^m`, `m = 0..=BLOCK` (exact every 8 entries, one
//! multiplication in between); a block's terms are its anchor `exp(w_first b_i)`
//! times the table, and the next anchor is this one times `rho_i^BLOCK`, exact
//! again every 16 blocks (`RENEW`). So every term is at most
//! `7 + RENEW - 1 + 1 = 23` complex multiplications away from an exact value:
//! the relative error of a term stays below about `23 * 3 * 2^-53 = 8e-15`,
//! against the 1e-13 the crate allows, however long the grid. Exact values are
//! computed with the phase `Im(b_i) (w_0 + k h)` in compensated arithmetic (the
//! rounding of the products is recovered with fused multiply-adds), so large
//! `w t` costs no accuracy: direct evaluation of `exp(w b_i)` in plain `f64`
//! loses `|w Im b_i| 2^-53` of phase, which the kernel does not.
//!
//! The layout is structure-of-arrays (real and imaginary parts in separate
//! slices, one entry per impulse or point) so that the inner loop over a
//! block's points vectorises (also on AVX2 where the CPU has it, chosen at run
//! time with the same numbers), and the kernel's buffers are reused across calls:
//! nothing is allocated per point or per block. Arbitrary (non-uniform)
//! frequencies are evaluated from the nearest anchor of a fine grid
//! ([`Kernel::vibration_at`]); single points keep the direct path,
//! [`crate::sensitivity::Terms`].
//!
//! `uniform_time_terms` (crate-private) is the transposed case the band
//! programs need: the terms of one frequency at evenly spaced impulse times.

mod scattered;

use std::ops::ControlFlow;

use num_complex::Complex64;

use crate::sensitivity::direction;

/// Points per block: the length of the power tables and of the inner loop.
pub(crate) const BLOCK: usize = 64;
/// Blocks between exact anchors.
pub(crate) const RENEW: usize = 16;
/// Table entries between exact powers.
const TABLE_RENEW: usize = 8;
/// Highest moment order the kernel evaluates (`D_0` to `D_3`).
pub(crate) const MAX_ORDER: usize = 3;
/// Largest phase correction applied to first order (its square is below
/// a part in 1e16); a larger one is applied as a rotation.
const FIRST_ORDER_PHASE: f64 = 1e-8;
/// Largest factor Veltkamp's split takes unscaled (`(2^27 + 1) a` stays finite).
const SPLIT_MAX: f64 = 1e300;
/// The power of two a larger factor is split at (2^30).
const SPLIT_SCALE: f64 = 1_073_741_824.0;

/// Evenly spaced angular frequencies `w_k = start + k step`, `k = 0..len`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformGrid {
    /// The first frequency.
    pub start: f64,
    /// The spacing.
    pub step: f64,
    /// Number of points.
    pub len: usize,
}

impl UniformGrid {
    /// `len` points from `start` with spacing `step`.
    pub fn new(start: f64, step: f64, len: usize) -> Self {
        Self { start, step, len }
    }

    /// `len` points from `lo` to `hi` inclusive (the spacing of
    /// [`crate::sensitivity::grid`]; at least two points).
    pub fn spanning(lo: f64, hi: f64, len: usize) -> Self {
        let len = len.max(2);
        Self {
            start: lo,
            step: (hi - lo) / (len - 1) as f64,
            len,
        }
    }

    /// The same grid with every frequency multiplied by `factor` (ratios to
    /// angular frequencies).
    pub fn scaled(self, factor: f64) -> Self {
        Self {
            start: self.start * factor,
            step: self.step * factor,
            len: self.len,
        }
    }

    /// The `k`-th frequency.
    pub fn at(&self, k: usize) -> f64 {
        self.start + k as f64 * self.step
    }
}

/// The moments `D_0..=D_order` at the consecutive grid points
/// `first..first + len()`, as handed out by [`Kernel::for_each_block`].
#[derive(Debug, Clone, Copy)]
pub struct Block<'a> {
    first: usize,
    len: usize,
    re: &'a [[f64; BLOCK]],
    im: &'a [[f64; BLOCK]],
}

impl Block<'_> {
    /// Grid index of the block's first point.
    pub fn first(&self) -> usize {
        self.first
    }

    /// Number of points in the block (at most [`Kernel::BLOCK`]).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the block has no points (never the case for handed-out blocks).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Real parts of `D_j` at the block's points.
    pub fn re(&self, j: usize) -> &[f64] {
        &self.re[j][..self.len]
    }

    /// Imaginary parts of `D_j` at the block's points.
    pub fn im(&self, j: usize) -> &[f64] {
        &self.im[j][..self.len]
    }

    /// `D_j` at the block's `m`-th point.
    pub fn moment(&self, j: usize, m: usize) -> Complex64 {
        Complex64::new(self.re[j][m], self.im[j][m])
    }

    /// `|D_0|` at the block's `m`-th point: the scaled V.
    #[inline]
    pub fn value(&self, m: usize) -> f64 {
        let (re, im) = (self.re[0][m], self.im[0][m]);
        (re * re + im * im).sqrt()
    }

    /// `d(V^2)/dw = 2 Re(conj(D_0) D_1)` at the block's `m`-th point (a
    /// block of order 1 or more).
    #[inline]
    pub fn slope(&self, m: usize) -> f64 {
        2.0 * (self.re[0][m] * self.re[1][m] + self.im[0][m] * self.im[1][m])
    }
}

/// The rounding error `a b - p` of the product `p = a * b`, exactly (it is a
/// double): Dekker's product on Veltkamp's halves, the same value as
/// `a.mul_add(b, -p)` for factors below 1e290 whose error is not subnormal
/// (the tables' indices, spacings and phases). Without a compile-time FMA,
/// `mul_add` is a library call that probes the CPU (`cpuid`) on its first
/// use, about 0.1 ms of a process on a virtual machine, where `cpuid` traps.
fn product_error(a: f64, b: f64, p: f64) -> f64 {
    let (ah, al) = halves(a);
    let (bh, bl) = halves(b);
    ((ah * bh - p) + ah * bl + al * bh) + al * bl
}

/// `a = hi + lo` with each half of 26 significant bits, so that products of
/// halves are exact.
fn halves(a: f64) -> (f64, f64) {
    if a.abs() > SPLIT_MAX {
        // Veltkamp's `c` below would overflow: split a / 2^30, exactly scaled back.
        let (hi, lo) = halves(a * SPLIT_SCALE.recip());
        return (hi * SPLIT_SCALE, lo * SPLIT_SCALE);
    }
    // 2^27 + 1.
    let c = 134_217_729.0 * a;
    let hi = c - (c - a);
    (hi, a - hi)
}

/// One geometric sequence `exp(x_k)`, `x_k = (mag0 + k mag1) + i beta (origin + k spacing)`,
/// evaluated exactly at any index (the phase in compensated arithmetic).
#[derive(Debug, Clone, Copy)]
struct Geometric {
    mag0: f64,
    mag1: f64,
    beta: f64,
    origin: f64,
    spacing: f64,
}

impl Geometric {
    /// `exp(x_k)` as `(re, im)`, accurate to a few units in the last place for
    /// any size of the phase.
    fn exact(&self, k: usize) -> (f64, f64) {
        let k = k as f64;
        // origin + k spacing = x + lo (two-sum of the origin and the exact product).
        let p = k * self.spacing;
        let p_err = product_error(k, self.spacing, p);
        let x = self.origin + p;
        let z = x - self.origin;
        let x_err = (self.origin - (x - z)) + (p - z);
        let lo = x_err + p_err;
        // beta (x + lo) = q + q_err.
        let q = self.beta * x;
        let q_err = product_error(self.beta, x, q) + self.beta * lo;
        let magnitude = (self.mag0 + k * self.mag1).exp();
        let (s, c) = q.sin_cos();
        if q_err.abs() <= FIRST_ORDER_PHASE {
            // exp(i (q + q_err)) = exp(i q) (1 + i q_err), exact to a part in 1e16.
            return (magnitude * (c - s * q_err), magnitude * (s + c * q_err));
        }
        // A phase beyond about 1e8 rad (an impulse some 1e7 periods late):
        // the correction is a rotation of its own, else the first-order form
        // grows each term by |q_err| and the tables overflow to NaN.
        let (s_err, c_err) = q_err.sin_cos();
        (
            magnitude * (c * c_err - s * s_err),
            magnitude * (s * c_err + c * s_err),
        )
    }
}

/// Reusable workspace for dense evaluation of one impulse sequence on
/// uniform frequency grids: load a shaper once ([`Kernel::load`]), evaluate
/// any number of grids. Buffers grow to the largest shaper seen and are kept.
#[derive(Debug, Clone, Default)]
pub struct Kernel {
    /// `Re b_i`, `Im b_i` and `A_i`, one entry per impulse.
    b_re: Vec<f64>,
    b_im: Vec<f64>,
    amplitude: Vec<f64>,
    /// `A_i b_i^j`, `j = 1..=MAX_ORDER`, impulse-major (`MAX_ORDER` per impulse).
    coeff_re: Vec<f64>,
    coeff_im: Vec<f64>,
    /// `rho_i^m`, `m = 0..=BLOCK`, impulse-major (`BLOCK + 1` per impulse).
    table_re: Vec<f64>,
    table_im: Vec<f64>,
    /// The current block's anchors `exp(w_first b_i)`.
    anchor_re: Vec<f64>,
    anchor_im: Vec<f64>,
    /// The grid spacing the tables hold powers for (`None` after a load):
    /// consecutive grids of one spacing (a walk in chunks) share them.
    table_step: Option<f64>,
}

impl Kernel {
    /// Points per block of a scan.
    pub const BLOCK: usize = BLOCK;

    /// An empty workspace (no impulses: every moment is 0).
    pub fn new() -> Self {
        Self::default()
    }

    /// A workspace loaded with `times`, `amplitudes`, reference time `t_ref`
    /// and damping `zeta` (see [`Kernel::load`]).
    pub fn with_impulses(times: &[f64], amplitudes: &[f64], t_ref: f64, zeta: f64) -> Self {
        let mut k = Self::new();
        k.load(times, amplitudes, t_ref, zeta);
        k
    }

    /// Loads the impulses: `b_i = u t_i - zeta t_ref` with `u = zeta + i
    /// sqrt(1 - zeta^2)`, as [`crate::sensitivity::Terms`] does. Extra times or
    /// amplitudes beyond the shorter slice are ignored.
    pub fn load(&mut self, times: &[f64], amplitudes: &[f64], t_ref: f64, zeta: f64) {
        let u = direction(zeta);
        let n = times.len().min(amplitudes.len());
        self.b_re.clear();
        self.b_im.clear();
        self.amplitude.clear();
        self.coeff_re.clear();
        self.coeff_im.clear();
        self.table_step = None;
        for (&t, &a) in times.iter().zip(amplitudes).take(n) {
            let b = u * t - zeta * t_ref;
            self.b_re.push(b.re);
            self.b_im.push(b.im);
            self.amplitude.push(a);
            let mut c = Complex64::new(a, 0.0);
            for _ in 0..MAX_ORDER {
                c *= b;
                self.coeff_re.push(c.re);
                self.coeff_im.push(c.im);
            }
        }
    }

    /// Number of loaded impulses.
    pub fn impulses(&self) -> usize {
        self.amplitude.len()
    }

    /// Hands the moments `D_0..=D_order` (`order <= MAX_ORDER`; larger orders
    /// are clamped) of every block of `grid`, in order, to `sink`.
    pub fn for_each_block(
        &mut self,
        grid: UniformGrid,
        order: usize,
        mut sink: impl FnMut(Block<'_>),
    ) {
        let _ = self.try_for_each_block(grid, order, |b| {
            sink(b);
            ControlFlow::<()>::Continue(())
        });
    }

    /// [`Kernel::for_each_block`] until `sink` breaks, with its value: the
    /// blocks after that are not evaluated (a walk that stops early), and the
    /// ones before are the same numbers the whole grid gives.
    pub fn try_for_each_block<B>(
        &mut self,
        grid: UniformGrid,
        order: usize,
        sink: impl FnMut(Block<'_>) -> ControlFlow<B>,
    ) -> ControlFlow<B> {
        match order {
            0 => self.run::<1, B>(grid, sink),
            1 => self.run::<2, B>(grid, sink),
            2 => self.run::<3, B>(grid, sink),
            _ => self.run::<4, B>(grid, sink),
        }
    }

    /// The scaled residual `Q(w_k)` (whose modulus is V) at every grid point
    /// into `out` (up to `min(out.len(), grid.len)` points).
    pub fn residual(&mut self, grid: UniformGrid, out: &mut [Complex64]) {
        let grid = clip(grid, out.len());
        self.for_each_block(grid, 0, |b| {
            let dst = &mut out[b.first()..b.first() + b.len()];
            for ((d, &re), &im) in dst.iter_mut().zip(b.re(0)).zip(b.im(0)) {
                *d = Complex64::new(re, im);
            }
        });
    }

    /// V = |Q| at every grid point into `out` (up to `min(out.len(), grid.len)` points).
    pub fn vibration(&mut self, grid: UniformGrid, out: &mut [f64]) {
        let grid = clip(grid, out.len());
        self.for_each_block(grid, 0, |b| {
            let dst = &mut out[b.first()..b.first() + b.len()];
            for ((d, &re), &im) in dst.iter_mut().zip(b.re(0)).zip(b.im(0)) {
                *d = (re * re + im * im).sqrt();
            }
        });
    }

    /// V and `d(V^2)/dw = 2 Re(conj(D_0) D_1)` (smooth also at zeros of V) at
    /// every grid point (up to the shorter output).
    pub fn vibration_and_slope(
        &mut self,
        grid: UniformGrid,
        values: &mut [f64],
        slopes: &mut [f64],
    ) {
        let grid = clip(grid, values.len().min(slopes.len()));
        self.for_each_block(grid, 1, |b| {
            let range = b.first()..b.first() + b.len();
            for (m, (v, s)) in values[range.clone()]
                .iter_mut()
                .zip(&mut slopes[range])
                .enumerate()
            {
                *v = b.value(m);
                *s = b.slope(m);
            }
        });
    }

    /// `d(V^2)/dw = 2 Re(conj(D_0) D_1)` alone at every grid point (up to
    /// `min(out.len(), grid.len)` points): where its sign changes, V has an extremum.
    pub fn slope(&mut self, grid: UniformGrid, out: &mut [f64]) {
        let grid = clip(grid, out.len());
        self.for_each_block(grid, 1, |b| {
            let dst = &mut out[b.first()..b.first() + b.len()];
            for (m, s) in dst.iter_mut().enumerate() {
                *s = b.slope(m);
            }
        });
    }

    fn run<const M: usize, B>(
        &mut self,
        grid: UniformGrid,
        mut sink: impl FnMut(Block<'_>) -> ControlFlow<B>,
    ) -> ControlFlow<B> {
        let n = self.impulses();
        if grid.len == 0 {
            return ControlFlow::Continue(());
        }
        self.build_tables(grid);
        self.anchor_re.resize(n, 0.0);
        self.anchor_im.resize(n, 0.0);
        let mut re = [[0.0; BLOCK]; M];
        let mut im = [[0.0; BLOCK]; M];
        let blocks = grid.len.div_ceil(BLOCK);
        for block in 0..blocks {
            let first = block * BLOCK;
            self.advance_anchors(grid, block);
            if n == 0 {
                re = [[0.0; BLOCK]; M];
                im = [[0.0; BLOCK]; M];
            }
            self.fill_block::<M>(&mut re, &mut im);
            sink(Block {
                first,
                len: BLOCK.min(grid.len - first),
                re: &re,
                im: &im,
            })?;
        }
        ControlFlow::Continue(())
    }

    /// The current block's moments from every impulse, on the CPU's
    /// widest vectors: the same operations in the same order either way
    /// (vector lanes are separate points, and no multiply-add is fused), so
    /// the same numbers.
    fn fill_block<const M: usize>(&self, re: &mut [[f64; BLOCK]; M], im: &mut [[f64; BLOCK]; M]) {
        #[cfg(target_arch = "x86_64")]
        if wide_vectors() {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { self.fill_block_avx2::<M>(re, im) };
        }
        self.fill_block_any::<M>(re, im)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn fill_block_avx2<const M: usize>(
        &self,
        re: &mut [[f64; BLOCK]; M],
        im: &mut [[f64; BLOCK]; M],
    ) {
        self.fill_block_any::<M>(re, im)
    }

    /// The first impulses write the block, the others add to it.
    #[inline(always)]
    fn fill_block_any<const M: usize>(
        &self,
        re: &mut [[f64; BLOCK]; M],
        im: &mut [[f64; BLOCK]; M],
    ) {
        let n = self.impulses();
        let mut i = 0;
        while i < n {
            match (i == 0, n - i >= 2) {
                (true, true) => self.accumulate::<M, false, 2>(i, re, im),
                (true, false) => self.accumulate::<M, false, 1>(i, re, im),
                (false, true) => self.accumulate::<M, true, 2>(i, re, im),
                (false, false) => self.accumulate::<M, true, 1>(i, re, im),
            }
            i += 2;
        }
    }

    /// `rho_i^m = exp(m h b_i)` for `m = 0..=BLOCK`: exact every
    /// `TABLE_RENEW` entries, one multiplication by `rho_i` in between.
    fn build_tables(&mut self, grid: UniformGrid) {
        if self.table_step == Some(grid.step) {
            return;
        }
        self.table_step = Some(grid.step);
        let n = self.impulses();
        let width = BLOCK + 1;
        self.table_re.resize(n * width, 0.0);
        self.table_im.resize(n * width, 0.0);
        for i in 0..n {
            let g = Geometric {
                mag0: 0.0,
                mag1: self.b_re[i] * grid.step,
                beta: self.b_im[i],
                origin: 0.0,
                spacing: grid.step,
            };
            let (rho_re, rho_im) = g.exact(1);
            let tr = &mut self.table_re[i * width..(i + 1) * width];
            let ti = &mut self.table_im[i * width..(i + 1) * width];
            for m in 0..width {
                (tr[m], ti[m]) = if m % TABLE_RENEW == 0 {
                    g.exact(m)
                } else {
                    complex_mul(tr[m - 1], ti[m - 1], rho_re, rho_im)
                };
            }
        }
    }

    /// Sets every anchor to `exp(w_first b_i)` of `block`: exact every
    /// [`RENEW`] blocks, else the previous anchor times `rho_i^BLOCK`.
    fn advance_anchors(&mut self, grid: UniformGrid, block: usize) {
        let width = BLOCK + 1;
        for i in 0..self.impulses() {
            (self.anchor_re[i], self.anchor_im[i]) = if block.is_multiple_of(RENEW) {
                Geometric {
                    mag0: self.b_re[i] * grid.start,
                    mag1: self.b_re[i] * grid.step,
                    beta: self.b_im[i],
                    origin: grid.start,
                    spacing: grid.step,
                }
                .exact(block * BLOCK)
            } else {
                let last = i * width + BLOCK;
                complex_mul(
                    self.anchor_re[i],
                    self.anchor_im[i],
                    self.table_re[last],
                    self.table_im[last],
                )
            };
        }
    }

    /// Adds the contributions of impulses `i..i + P` to the block's moments
    /// (or, without `ADD`, writes them), in impulse order: the inner loop, one
    /// complex multiplication per point and impulse for the term, one complex
    /// multiply-add per moment. Two impulses per pass halve the loads and
    /// stores of the block without changing the order of the additions.
    #[inline(always)]
    fn accumulate<const M: usize, const ADD: bool, const P: usize>(
        &self,
        i: usize,
        re: &mut [[f64; BLOCK]; M],
        im: &mut [[f64; BLOCK]; M],
    ) {
        let tr: [&[f64; BLOCK]; P] = std::array::from_fn(|p| table_row(&self.table_re, i + p));
        let ti: [&[f64; BLOCK]; P] = std::array::from_fn(|p| table_row(&self.table_im, i + p));
        let anchor: [(f64, f64); P] =
            std::array::from_fn(|p| (self.anchor_re[i + p], self.anchor_im[i + p]));
        let a: [f64; P] = std::array::from_fn(|p| self.amplitude[i + p]);
        let c: [[(f64, f64); M]; P] = std::array::from_fn(|p| {
            std::array::from_fn(|j| match j {
                0 => (0.0, 0.0),
                _ => {
                    let at = (i + p) * MAX_ORDER + j - 1;
                    (self.coeff_re[at], self.coeff_im[at])
                }
            })
        });
        for m in 0..BLOCK {
            let e: [(f64, f64); P] = std::array::from_fn(|p| {
                let (ar, ai) = anchor[p];
                complex_mul(ar, ai, tr[p][m], ti[p][m])
            });
            let (mut sum_re, mut sum_im) = if ADD {
                (re[0][m], im[0][m])
            } else {
                (0.0, 0.0)
            };
            for p in 0..P {
                sum_re += a[p] * e[p].0;
                sum_im += a[p] * e[p].1;
            }
            re[0][m] = sum_re;
            im[0][m] = sum_im;
            for j in 1..M {
                let (mut sum_re, mut sum_im) = if ADD {
                    (re[j][m], im[j][m])
                } else {
                    (0.0, 0.0)
                };
                for p in 0..P {
                    let (er, ei) = e[p];
                    sum_re += c[p][j].0 * er - c[p][j].1 * ei;
                    sum_im += c[p][j].0 * ei + c[p][j].1 * er;
                }
                re[j][m] = sum_re;
                im[j][m] = sum_im;
            }
        }
    }
}

/// Blocks a process evaluates before it asks the CPU for AVX2: asking
/// (`cpuid`, which traps on a virtual machine) costs about 75 µs there,
/// more than the wide path saves on the 50 to 70 blocks of one exact design;
/// a sweep passes this after a few members.
#[cfg(target_arch = "x86_64")]
const WIDE_AFTER: usize = 256;

/// Whether this block runs on AVX2 (either way the same numbers).
#[cfg(target_arch = "x86_64")]
fn wide_vectors() -> bool {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static BLOCKS: AtomicUsize = AtomicUsize::new(0);
    if BLOCKS.load(Ordering::Relaxed) < WIDE_AFTER {
        BLOCKS.fetch_add(1, Ordering::Relaxed);
        return false;
    }
    std::arch::is_x86_feature_detected!("avx2")
}

/// Impulse `i`'s powers `rho_i^m`, `m < BLOCK`, in a table of `BLOCK + 1` per impulse.
#[inline(always)]
fn table_row(table: &[f64], i: usize) -> &[f64; BLOCK] {
    let width = BLOCK + 1;
    table[i * width..i * width + BLOCK]
        .try_into()
        .expect("tables hold BLOCK + 1 entries per impulse")
}

fn clip(grid: UniformGrid, len: usize) -> UniformGrid {
    UniformGrid {
        len: grid.len.min(len),
        ..grid
    }
}

#[inline(always)]
fn complex_mul(ar: f64, ai: f64, br: f64, bi: f64) -> (f64, f64) {
    (ar * br - ai * bi, ar * bi + ai * br)
}

/// The terms `exp(w (u t_k - zeta t_ref))` at the evenly spaced times
/// `t_k = k dt`, `k = 0..out.len()`: for one frequency `w` and damping `zeta`,
/// what multiplies amplitude `A_k` in the scaled residual (the row of a band
/// program's sample). The same geometric recursion as [`Kernel`]: exact every
/// [`Kernel::BLOCK`] terms, one complex multiplication in between.
pub(crate) fn uniform_time_terms(w: f64, zeta: f64, dt: f64, t_ref: f64, out: &mut [Complex64]) {
    let u = direction(zeta);
    let g = Geometric {
        mag0: -w * zeta * t_ref,
        mag1: w * zeta * dt,
        beta: w * u.im,
        origin: 0.0,
        spacing: dt,
    };
    let step = Geometric {
        mag0: 0.0,
        origin: 0.0,
        ..g
    }
    .exact(1);
    let mut previous = (0.0, 0.0);
    for (k, term) in out.iter_mut().enumerate() {
        previous = if k % BLOCK == 0 {
            g.exact(k)
        } else {
            complex_mul(previous.0, previous.1, step.0, step.1)
        };
        *term = Complex64::new(previous.0, previous.1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both builds of a block's inner loop give the same bits: the lanes of
    /// a vector are separate points and no multiply-add is fused.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn wide_vectors_give_the_same_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        // Seven impulses (two per pass and one alone), damped, a long grid.
        let times = [0.0, 0.31, 0.5, 0.97, 1.4, 1.62, 2.05];
        let amplitudes = [0.1, 0.2, -0.05, 0.3, 0.2, 0.15, 0.1];
        let mut kernel = Kernel::with_impulses(&times, &amplitudes, 2.05, 0.12);
        let grid = UniformGrid::spanning(0.1, 300.0, 20 * BLOCK);
        kernel.build_tables(grid);
        kernel.anchor_re.resize(times.len(), 0.0);
        kernel.anchor_im.resize(times.len(), 0.0);
        for block in 0..20 {
            kernel.advance_anchors(grid, block);
            let fill = |wide: bool| {
                let (mut re, mut im) = ([[0.0; BLOCK]; 4], [[0.0; BLOCK]; 4]);
                if wide {
                    // SAFETY: the CPU has AVX2, checked above.
                    unsafe { kernel.fill_block_avx2::<4>(&mut re, &mut im) };
                } else {
                    kernel.fill_block_any::<4>(&mut re, &mut im);
                }
                let bits = |v: &[[f64; BLOCK]; 4]| -> Vec<u64> {
                    v.iter().flatten().map(|x| x.to_bits()).collect()
                };
                (bits(&re), bits(&im))
            };
            let (wide, any) = (fill(true), fill(false));
            assert!(wide.0.iter().any(|&b| b != 0));
            assert_eq!(wide, any, "block {block}");
        }
    }

    #[test]
    fn product_error_is_the_fused_multiply_add_residual_bit_for_bit() {
        // Factors from 1e-9 to 1e9 of both signs (grid indices, spacings,
        // phases and decay rates of every size the tables meet), and exact
        // products (error zero).
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut checked = 0;
        for _ in 0..100_000 {
            let a = (next() - 0.5) * 10f64.powf(18.0 * next() - 9.0);
            let b = (next() - 0.5) * 10f64.powf(18.0 * next() - 9.0);
            for (a, b) in [(a, b), (a.round(), 0.001), (3.0, b), (-2.0, 6.0)] {
                let p = a * b;
                let fused = a.mul_add(b, -p);
                assert_eq!(
                    product_error(a, b, p).to_bits(),
                    fused.to_bits(),
                    "{a:e} * {b:e}"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 400_000);
    }
}
