//! Dense evaluation at arbitrary frequencies: every point from its nearest
//! anchor of a fine uniform grid.
//!
//! `Q(w + d) = sum_j D_j(w) d^j / j! + R` with the moments `D_0..D_3` of
//! the anchor `w` from the uniform-grid kernel; with `|b_i| <= beta` and `|d|
//! <= h / 2` the remainder is at most `sum_i |A_i e_i| (beta h / 2)^4 / 24
//! e^(beta h / 2)` (the series of `exp(d b_i)` past its fourth term), so an
//! anchor spacing `h = ANCHOR_SPACING / beta` keeps it below `7e-17` of the
//! scale the kernel's own error is measured against. The anchors are
//! evaluated only in tiles of [`BLOCK`] anchors that hold at least
//! [`TILE_POINTS`] of the frequencies (points are bucketed by tile, in any
//! order); the points of sparser tiles, and every point when the
//! frequencies are spread over far more tiles than there are points, are
//! evaluated directly (one `exp` and one `sin_cos` per impulse).

use std::ops::ControlFlow;

use super::{Kernel, UniformGrid, BLOCK};

/// `beta h`: the anchor spacing times the largest `|b_i|`.
const ANCHOR_SPACING: f64 = 4e-4;
/// Fewest points in a tile of [`BLOCK`] anchors for the tile to be
/// evaluated on the grid (a tile costs about as much as this many direct
/// evaluations).
const TILE_POINTS: usize = 8;
/// Most tiles per point before every point is evaluated directly (the
/// bucket counts would outweigh the points).
const TILES_PER_POINT: usize = 4;
/// Points between two calls of the caller's check.
const CHECK_EVERY: usize = 1 << 16;

impl Kernel {
    /// `V = |Q|` at each of `frequencies` (angular, any order, finite; in
    /// the units the loaded times are the inverse of) into `out` (of the
    /// same length), with `between` called every few tens of thousands of
    /// points: a `Break` stops the evaluation (`out` then holds only part
    /// of the values) and is returned.
    pub fn vibration_at<F, B>(
        &mut self,
        frequencies: &[F],
        out: &mut [f64],
        mut between: impl FnMut() -> ControlFlow<B>,
    ) -> ControlFlow<B>
    where
        F: Copy + Into<f64>,
    {
        let n = frequencies.len().min(out.len());
        let (frequencies, out) = (&frequencies[..n], &mut out[..n]);
        let beta = (0..self.impulses())
            .map(|i| self.b_re[i].hypot(self.b_im[i]))
            .fold(0.0, f64::max);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &f in frequencies {
            let w: f64 = f.into();
            lo = lo.min(w);
            hi = hi.max(w);
        }
        let step = ANCHOR_SPACING / beta;
        let inverse = step.recip();
        let span = ((hi - lo) * inverse + 0.5).floor();
        if n < TILE_POINTS
            || !(step.is_finite() && step > 0.0 && span.is_finite())
            || span / BLOCK as f64 >= (TILES_PER_POINT * n) as f64
        {
            return self.direct(frequencies, out, (0..n).collect(), between);
        }
        let tiles = span as usize / BLOCK + 1;
        // Anchor k = round((w - lo) / step); points bucketed by tile k / BLOCK,
        // their frequencies copied in bucket order so that a tile reads them
        // in sequence (only the results go back in the caller's order).
        // Rounded by truncating the non-negative `x + 0.5` (at most `span`):
        // one instruction, where `f64::round` is a library call on baseline
        // x86-64.
        let anchor = |w: f64| ((w - lo) * inverse + 0.5) as usize;
        let mut starts = vec![0usize; tiles + 1];
        let mut ascending = true;
        let mut previous = f64::NEG_INFINITY;
        for &f in frequencies {
            let w: f64 = f.into();
            ascending &= previous <= w;
            previous = w;
            starts[anchor(w) / BLOCK + 1] += 1;
        }
        for t in 0..tiles {
            starts[t + 1] += starts[t];
        }
        // Ascending frequencies are already in bucket order.
        let bucketed = (!ascending).then(|| {
            let mut order = vec![0usize; n];
            let mut sorted = vec![0.0f64; n];
            let mut fill = starts.clone();
            for (i, &f) in frequencies.iter().enumerate() {
                let w: f64 = f.into();
                let slot = &mut fill[anchor(w) / BLOCK];
                order[*slot] = i;
                sorted[*slot] = w;
                *slot += 1;
            }
            (order, sorted)
        });
        // The caller's index and the frequency of the `j`-th point in bucket order.
        let point = |j: usize| match &bucketed {
            Some((order, sorted)) => (order[j], sorted[j]),
            None => (j, frequencies[j].into()),
        };
        let count = |t: usize| starts[t + 1] - starts[t];
        let mut sparse = Vec::new();
        let mut done = 0usize;
        let mut t = 0;
        while t < tiles {
            if count(t) < TILE_POINTS {
                sparse.extend((starts[t]..starts[t + 1]).map(|j| point(j).0));
                t += 1;
                continue;
            }
            // A run of dense tiles, evaluated as one grid.
            let first = t;
            while t < tiles && count(t) >= TILE_POINTS {
                t += 1;
            }
            let grid = UniformGrid::new(
                lo + (first * BLOCK) as f64 * step,
                step,
                (t - first) * BLOCK,
            );
            let flow = self.try_for_each_block(grid, 3, |block| {
                let tile = first + block.first() / BLOCK;
                for j in starts[tile]..starts[tile + 1] {
                    let (i, w) = point(j);
                    let k = anchor(w);
                    let m = k - tile * BLOCK;
                    let d = (w - grid.start) - (k - first * BLOCK) as f64 * step;
                    let (re, im) = taylor(&block, m, d);
                    out[i] = (re * re + im * im).sqrt();
                }
                done += count(tile);
                if done >= CHECK_EVERY {
                    done = 0;
                    return between();
                }
                ControlFlow::Continue(())
            });
            flow?;
        }
        self.direct(frequencies, out, sparse, between)
    }

    /// `V` at `frequencies[i]` for every `i` of `indices`, one term at a time.
    fn direct<F, B>(
        &self,
        frequencies: &[F],
        out: &mut [f64],
        indices: Vec<usize>,
        mut between: impl FnMut() -> ControlFlow<B>,
    ) -> ControlFlow<B>
    where
        F: Copy + Into<f64>,
    {
        let check = (CHECK_EVERY / self.impulses().max(1)).max(1);
        for (done, &i) in indices.iter().enumerate() {
            if done % check == check - 1 {
                between()?;
            }
            let w: f64 = frequencies[i].into();
            let (mut re, mut im) = (0.0, 0.0);
            for ((&br, &bi), &a) in self.b_re.iter().zip(&self.b_im).zip(&self.amplitude) {
                let magnitude = a * (w * br).exp();
                let (s, c) = (w * bi).sin_cos();
                re += magnitude * c;
                im += magnitude * s;
            }
            out[i] = (re * re + im * im).sqrt();
        }
        ControlFlow::Continue(())
    }
}

/// `Q` at `d` past the block's `m`-th point from its moments (Taylor to
/// third order, Horner's scheme), as `(re, im)`.
#[inline]
fn taylor(block: &super::Block<'_>, m: usize, d: f64) -> (f64, f64) {
    let mut re = block.re(3)[m] * (d / 3.0);
    let mut im = block.im(3)[m] * (d / 3.0);
    re = (block.re(2)[m] + re) * (d / 2.0);
    im = (block.im(2)[m] + im) * (d / 2.0);
    re = (block.re(1)[m] + re) * d;
    im = (block.im(1)[m] + im) * d;
    (block.re(0)[m] + re, block.im(0)[m] + im)
}
