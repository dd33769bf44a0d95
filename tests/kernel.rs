//! The uniform-grid kernel against direct evaluation: the crate's
//! `sensitivity::Terms` (one complex exponential per impulse and point), and
//! an exact reference on inputs chosen so that every phase `w_k t_i` is exact
//! in floating point (dyadic times and frequencies), where large `w t` leaves
//! direct evaluation no rounding to hide behind.
//!
//! Errors are measured relative to the scale of the sum, `sum_i |A_i b_i^j
//! e_i|` for moment `j`: near a zero of V the sum cancels, and no evaluation
//! in floating point is relatively accurate there.

use std::f64::consts::PI;

use approx::{abs_diff_eq, assert_abs_diff_eq};
use num_complex::Complex64;

use inshape::__bench::band::grid_times;
use inshape::__bench::consts::KERNEL_MAX_ORDER as MAX_ORDER;
use inshape::__bench::families;
use inshape::__bench::sensitivity::Terms;
use inshape::__bench::uniform_time_terms;
use inshape::kernel::{Kernel, UniformGrid};

const BLOCK: usize = Kernel::BLOCK;
use inshape::sensitivity::Curve;

/// The bound the crate promises for the kernel's relative rounding error.
const TOLERANCE: f64 = 1e-13;

/// All moments `D_0..=D_order` of the kernel on `grid`, point-major.
fn kernel_moments(kernel: &mut Kernel, grid: UniformGrid, order: usize) -> Vec<Vec<Complex64>> {
    let mut out = vec![vec![Complex64::new(0.0, 0.0); order + 1]; grid.len];
    kernel.for_each_block(grid, order, |b| {
        for m in 0..b.len() {
            for (j, d) in out[b.first() + m].iter_mut().enumerate() {
                *d = b.moment(j, m);
            }
        }
    });
    out
}

/// Largest `|kernel - direct| / scale` of moments `0..=order` over the grid,
/// against `Terms` at the same frequencies.
fn error_against_terms(
    times: &[f64],
    amps: &[f64],
    zeta: f64,
    grid: UniformGrid,
    order: u32,
) -> f64 {
    let t_ref = *times.last().unwrap();
    let mut kernel = Kernel::with_impulses(times, amps, t_ref, zeta);
    let got = kernel_moments(&mut kernel, grid, order as usize);
    let u = inshape::__bench::sensitivity::direction(zeta);
    let mut worst: f64 = 0.0;
    for (k, moments) in got.iter().enumerate() {
        let terms = Terms::new(times, t_ref, grid.at(k), zeta);
        for j in 0..=order {
            let direct = terms.moment(amps, j);
            let scale: f64 = (0..times.len())
                .map(|i| {
                    amps[i].abs()
                        * (u * times[i] - zeta * t_ref).norm().powi(j as i32)
                        * terms.moment_d_amplitude(i, 0).norm()
                })
                .sum();
            worst = worst.max((moments[j as usize] - direct).norm() / scale);
        }
    }
    worst
}

#[test]
fn a_million_points_of_a_damped_seven_impulse_curve_match_direct_evaluation() {
    // ZVD with five derivatives: 7 impulses over 3 periods; ratios 0..20 of
    // the mode at damping 0.1, 10^6 points (w t up to 380).
    let shaper = families::zvd_family(5, 0.1).unwrap();
    assert_eq!(shaper.len(), 7);
    let grid = UniformGrid::spanning(0.0, 20.0, 1_000_000).scaled(2.0 * PI);
    let err = error_against_terms(&shaper.times(), &shaper.amplitudes(), 0.1, grid, 1);
    assert!(err < TOLERANCE, "relative error {err:e}");
}

#[test]
fn every_moment_order_matches_direct_evaluation() {
    let shaper = families::zvd_family(3, 0.05).unwrap();
    for (zeta, lo, hi) in [(0.0, 0.3, 2.7), (0.05, 0.0, 5.0), (0.4, 1.0, 3.0)] {
        let grid = UniformGrid::spanning(lo, hi, 3001).scaled(2.0 * PI);
        let err = error_against_terms(
            &shaper.times(),
            &shaper.amplitudes(),
            zeta,
            grid,
            MAX_ORDER as u32,
        );
        assert!(err < TOLERANCE, "zeta {zeta}: relative error {err:e}");
    }
}

/// Seven impulses at multiples of 1/64 with uneven amplitudes.
fn dyadic_impulses() -> (Vec<f64>, Vec<f64>) {
    let times = [0, 5, 13, 22, 31, 40, 47].map(|k| k as f64 / 64.0).to_vec();
    let amps = vec![0.11, -0.07, 0.23, 0.3, 0.2, -0.05, 0.28];
    (times, amps)
}

/// `a b` as an unevaluated sum `p + e`, exactly (Dekker's product with
/// Veltkamp's split: no fused multiply-add, unlike the kernel).
fn two_product(a: f64, b: f64) -> (f64, f64) {
    let split = |x: f64| {
        let c = 134_217_729.0 * x;
        let hi = c - (c - x);
        (hi, x - hi)
    };
    let ((ah, al), (bh, bl)) = (split(a), split(b));
    let p = a * b;
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// Largest `|kernel - reference| / sum |A_i e_i|` for `Q` on a grid of
/// exactly representable frequencies, where the reference sums `A_i exp(w_k
/// Re b_i) exp(i w_k Im b_i)` with the phase `w_k Im b_i` as an exact
/// two-term product.
fn error_against_exact_phase(times: &[f64], amps: &[f64], zeta: f64, grid: UniformGrid) -> f64 {
    let t_ref = *times.last().unwrap();
    let u = inshape::__bench::sensitivity::direction(zeta);
    let b: Vec<Complex64> = times.iter().map(|&t| u * t - zeta * t_ref).collect();
    let mut kernel = Kernel::with_impulses(times, amps, t_ref, zeta);
    let mut got = vec![Complex64::new(0.0, 0.0); grid.len];
    kernel.residual(grid, &mut got);
    let mut worst: f64 = 0.0;
    for (k, q) in got.iter().enumerate() {
        let w = grid.at(k);
        // The grid points themselves must be exact for the reference to be.
        assert_eq!(w - grid.start, k as f64 * grid.step);
        let (mut reference, mut scale) = (Complex64::new(0.0, 0.0), 0.0);
        for (bi, &a) in b.iter().zip(amps) {
            let (phase, low) = two_product(w, bi.im);
            let (s, c) = phase.sin_cos();
            let magnitude = (w * bi.re).exp();
            reference += a * magnitude * Complex64::new(c, s) * Complex64::new(1.0, low);
            scale += a.abs() * magnitude;
        }
        worst = worst.max((q - reference).norm() / scale);
    }
    worst
}

#[test]
fn large_w_t_keeps_full_accuracy_on_a_million_points() {
    // w from 2^16 in steps of 2^-4 (every w_k exact), up to 1.3e5: with the
    // dyadic times every phase is exact in floating point, with the times of
    // a real shaper (full mantissas) w t reaches 4e5 and a phase rounded to
    // double precision would be off by up to 3e-11.
    let grid = UniformGrid::new(65536.0, 0.0625, 1_000_000);
    let (times, amps) = dyadic_impulses();
    let err = error_against_exact_phase(&times, &amps, 0.0, grid);
    assert!(err < TOLERANCE, "dyadic times: relative error {err:e}");
    // (The damped ZVD's times, k / (2 sqrt(1 - 0.01)), evaluated undamped.)
    let shaper = families::zvd_family(5, 0.1).unwrap();
    let err = error_against_exact_phase(&shaper.times(), &shaper.amplitudes(), 0.0, grid);
    assert!(err < TOLERANCE, "ZVD times: relative error {err:e}");
}

#[test]
fn absurdly_late_impulses_keep_finite_exact_phases() {
    // A shaper whose impulses come 1e100 to 3e303 time units late (as a
    // user's file may say): the phases w t (1e103 to 4e306 rad) are far
    // beyond any meaning, but the kernel must still sum eq. 1 at them, not
    // overflow to NaN. Reference: the exact phase w t = p + e (e from a fused
    // multiply-add, independent of the kernel's split), exp(i p) exp(i e).
    let grid = UniformGrid::new(1024.0, 0.0625, 5_000);
    let shaper = families::zvd_family(5, 0.1).unwrap();
    let amps = shaper.amplitudes();
    for scale in [1e100, 1e250, 1e290, 1e303] {
        let times: Vec<f64> = shaper.times().iter().map(|t| t * scale).collect();
        let mut kernel = Kernel::with_impulses(&times, &amps, *times.last().unwrap(), 0.0);
        let mut got = vec![Complex64::new(0.0, 0.0); grid.len];
        kernel.residual(grid, &mut got);
        let mut worst: f64 = 0.0;
        for (k, q) in got.iter().enumerate() {
            let w = grid.at(k);
            let reference: Complex64 = times
                .iter()
                .zip(&amps)
                .map(|(&t, &a)| {
                    let p = w * t;
                    let e = w.mul_add(t, -p);
                    a * Complex64::from_polar(1.0, p) * Complex64::from_polar(1.0, e)
                })
                .sum();
            let size: f64 = amps.iter().map(|a| a.abs()).sum();
            assert!(
                q.re.is_finite() && q.im.is_finite(),
                "{scale:e}: {q} at {k}"
            );
            worst = worst.max((q - reference).norm() / size);
        }
        assert!(
            worst < TOLERANCE,
            "times x {scale:e}: relative error {worst:e}"
        );
    }
}

#[test]
fn damped_phases_are_exact_too() {
    // sqrt(1 - zeta^2) = 0.75 exactly for this zeta, so Im b_i = 0.75 t_i is
    // dyadic; w up to 3000 (beyond, the damping leaves only the last impulse).
    let zeta = 7f64.sqrt() / 4.0;
    assert_eq!(inshape::__bench::sensitivity::direction(zeta).im, 0.75);
    let (times, amps) = dyadic_impulses();
    let err = error_against_exact_phase(
        &times,
        &amps,
        zeta,
        UniformGrid::new(0.5, 0.0078125, 384_000),
    );
    assert!(err < TOLERANCE, "relative error {err:e}");
}

#[test]
fn vibration_and_slope_are_the_curve_values() {
    // The curve's slope is d(V^2)/d(ratio) = w0 d(V^2)/dw.
    let shaper = families::zvd_family(5, 0.1).unwrap();
    let (w0, zeta) = (2.0 * PI * 1.3, 0.1);
    let curve = Curve::new(&shaper, w0, zeta);
    let n = 5 * BLOCK + 17;
    let ratios = UniformGrid::spanning(0.2, 3.0, n);
    let (mut values, mut slopes) = (vec![0.0; n], vec![0.0; n]);
    let times = shaper.times();
    let mut kernel = Kernel::with_impulses(&times, &shaper.amplitudes(), shaper.duration(), zeta);
    kernel.vibration_and_slope(ratios.scaled(w0), &mut values, &mut slopes);
    let mut only_values = vec![0.0; n];
    kernel.vibration(ratios.scaled(w0), &mut only_values);
    for k in 0..n {
        let r = ratios.at(k);
        assert!(
            abs_diff_eq!(values[k], curve.value(r), epsilon = 1e-14),
            "V at {r}"
        );
        assert!(
            abs_diff_eq!(only_values[k], values[k], epsilon = 1e-15),
            "V alone at {r}"
        );
        assert!(
            abs_diff_eq!(w0 * slopes[k], curve.slope_squared(r), epsilon = 1e-13),
            "slope at {r}: {} vs {}",
            w0 * slopes[k],
            curve.slope_squared(r)
        );
    }
}

#[test]
fn a_reused_kernel_gives_what_a_fresh_one_gives() {
    let a = families::zvd_family(5, 0.1).unwrap();
    let b = families::zv(0.3).unwrap();
    let grid = UniformGrid::spanning(0.1, 4.0, 1000).scaled(2.0 * PI);
    let eval = |kernel: &mut Kernel, s: &inshape::shaper::Shaper, zeta: f64| {
        kernel.load(&s.times(), &s.amplitudes(), s.duration(), zeta);
        let (mut v, mut d) = (vec![0.0; grid.len], vec![0.0; grid.len]);
        kernel.vibration_and_slope(grid, &mut v, &mut d);
        (v, d)
    };
    let mut reused = Kernel::new();
    let first = eval(&mut reused, &a, 0.1);
    let other = eval(&mut reused, &b, 0.3);
    assert_eq!(other, eval(&mut Kernel::new(), &b, 0.3));
    assert_eq!(first, eval(&mut reused, &a, 0.1));
    // ZV at damping 0.3 vanishes at the mode: ratio 1 is not on this grid,
    // but V stays far below its value of an unshaped impulse nearby.
    assert!(other.0.iter().all(|v| v.is_finite() && *v <= 1.0 + 1e-12));
}

#[test]
fn a_walk_stopped_early_sees_what_the_whole_grid_gives() {
    let s = families::zvd_family(5, 0.1).unwrap();
    let grid = UniformGrid::spanning(0.3, 9.0, 40 * BLOCK + 5).scaled(2.0 * PI);
    let mut kernel = Kernel::with_impulses(&s.times(), &s.amplitudes(), s.duration(), 0.1);
    let whole = kernel_moments(&mut kernel, grid, 1);
    // Stop inside the 19th block (past the first exact re-anchoring).
    let stop = 18 * BLOCK + 7;
    let mut seen = Vec::new();
    let walked = kernel.try_for_each_block(grid, 1, |b| {
        for m in 0..b.len() {
            if b.first() + m == stop {
                return std::ops::ControlFlow::Break(b.first());
            }
            seen.push([b.moment(0, m), b.moment(1, m)]);
        }
        std::ops::ControlFlow::Continue(())
    });
    assert_eq!(walked, std::ops::ControlFlow::Break(18 * BLOCK));
    assert_eq!(seen.len(), stop);
    for (k, moments) in seen.iter().enumerate() {
        assert_eq!(moments[..], whole[k][..], "point {k}");
    }
    // A sink that never breaks walks the whole grid.
    let mut count = 0;
    let all = kernel.try_for_each_block(grid, 0, |b| {
        count += b.len();
        std::ops::ControlFlow::<()>::Continue(())
    });
    assert_eq!(
        (all, count),
        (std::ops::ControlFlow::Continue(()), grid.len)
    );
}

#[test]
fn short_grids_partial_outputs_and_no_impulses() {
    let s = families::zvd(0.0).unwrap();
    let mut kernel = Kernel::with_impulses(&s.times(), &s.amplitudes(), s.duration(), 0.0);
    // One point: the direct value.
    let mut one = [f64::NAN];
    kernel.vibration(UniformGrid::new(2.0 * PI * 0.7, 1.0, 1), &mut one);
    let direct = inshape::sensitivity::vibration(&s, 2.0 * PI * 0.7, 0.0);
    assert_abs_diff_eq!(one[0], direct, epsilon = 1e-15);
    // An output shorter than the grid is filled and nothing more; an empty
    // grid writes nothing.
    let mut short = [f64::NAN; 3];
    kernel.vibration(UniformGrid::spanning(0.0, 10.0, 100), &mut short[..2]);
    assert!(short[0].is_finite() && short[1].is_finite() && short[2].is_nan());
    kernel.vibration(UniformGrid::new(0.0, 1.0, 0), &mut short);
    assert!(short[2].is_nan());
    // No impulses: Q = 0 everywhere.
    let mut empty = Kernel::new();
    let mut q = vec![Complex64::new(1.0, 1.0); 70];
    empty.residual(UniformGrid::new(0.0, 0.1, 70), &mut q);
    assert!(q.iter().all(|z| *z == Complex64::new(0.0, 0.0)));
    assert_eq!(empty.impulses(), 0);
}

#[test]
fn uniform_time_terms_are_the_band_rows() {
    // The terms of model::band's rows: exp(w (u t_k - zeta t_N)) on the grid
    // t_k = k step, against Terms on the same grid times.
    for (points, ratio, zeta) in [
        (4000, 1.4, 0.0),
        (400, 0.6, 0.1),
        (170, 2.5, 0.3),
        (1, 1.0, 0.2),
    ] {
        let times = grid_times(0.01, points - 1);
        let t_ref = *times.last().unwrap();
        let w = 2.0 * PI * ratio;
        let terms = Terms::new(&times, t_ref, w, zeta);
        let mut got = vec![Complex64::new(0.0, 0.0); points];
        uniform_time_terms(w, zeta, 0.01, t_ref, &mut got);
        for (k, g) in got.iter().enumerate() {
            let direct = terms.moment_d_amplitude(k, 0);
            assert!(
                (g - direct).norm() <= TOLERANCE * direct.norm().max(1e-300),
                "{points} points, ratio {ratio}, zeta {zeta}, column {k}: {g} vs {direct}"
            );
        }
    }
}

#[test]
fn an_insensitivity_walk_from_a_checked_region_finds_the_same_edges() {
    // The damped three-hump EI: V <= 5 % between its outermost zeros, so the
    // edges of I(5 %) lie outside them and both walks must end on the same
    // crossings.
    let spec = inshape::spec::Spec::new(inshape::spec::Mode::new(1.0, 0.1))
        .with_curve(inshape::spec::CurveSpec::humps(3, 0.05));
    let design = inshape::design(&spec).unwrap();
    let shaper = design.shaper_in_periods();
    let c = design.certificate;
    let region = (c.curve[0].region[0], c.curve[0].region[1]);
    assert!(region.0 < 0.6 && region.1 > 1.4, "{region:?}");
    let curve = Curve::new(&shaper, 2.0 * PI, 0.1);
    let from_one = curve.insensitivity(0.05);
    let beyond = curve.insensitivity_beyond(0.05, region);
    assert!(
        abs_diff_eq!(from_one.low, beyond.low, epsilon = 1e-12),
        "{from_one:?} {beyond:?}"
    );
    assert!(
        abs_diff_eq!(from_one.high, beyond.high, epsilon = 1e-12),
        "{from_one:?} {beyond:?}"
    );
    assert!(from_one.low < region.0 && from_one.high > region.1);
    // What the certificate reports is that insensitivity.
    assert_abs_diff_eq!(c.insensitivity.width, from_one.width, epsilon = 1e-12);
}

/// `V` at `w` by the plain sum of eq. 1 in the scaled form, written here:
/// `|sum_i A_i exp(-zeta w (t_ref - t_i)) (cos, sin)(w_d t_i)|`, and its scale
/// `sum_i |A_i| exp(-zeta w (t_ref - t_i))`.
fn plain_v(times: &[f64], amps: &[f64], zeta: f64, w: f64) -> (f64, f64) {
    let t_ref = *times.last().unwrap();
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let (mut re, mut im, mut scale) = (0.0, 0.0, 0.0);
    for (&t, &a) in times.iter().zip(amps) {
        let e = (-zeta * w * (t_ref - t)).exp();
        re += a * e * (wd * t).cos();
        im += a * e * (wd * t).sin();
        scale += a.abs() * e;
    }
    ((re * re + im * im).sqrt(), scale)
}

#[test]
fn scattered_frequencies_match_the_plain_sum_in_any_order() {
    // The five-hump EI at damping 0.1 (7 impulses, 0.06 s for a 50 Hz
    // mode): 100,000 frequencies (rad/s) scattered at random over 0..2000
    // (about 21 to a tile of anchors: mostly anchored, a few tiles direct),
    // the same sorted, reversed, in float32, clustered in a few narrow
    // windows and spread over 0..1e7 (too sparse for the anchors: direct
    // evaluation).
    let s = families::multi_hump_ei(5, 0.05).unwrap();
    let (times, amps): (Vec<f64>, Vec<f64>) = s
        .impulses()
        .iter()
        .map(|i| (0.02 * i.time, i.amplitude))
        .unzip();
    let zeta = 0.1;
    let t_ref = *times.last().unwrap();
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let random: Vec<f64> = (0..100_000).map(|_| 2000.0 * next()).collect();
    let mut sorted = random.clone();
    sorted.sort_by(f64::total_cmp);
    let reversed: Vec<f64> = sorted.iter().rev().copied().collect();
    let clustered: Vec<f64> = (0..20_000)
        .map(|k| {
            let far = if k % 97 == 0 { 1000.0 * next() } else { 0.0 };
            [3.0, 400.0, 410.0, 1900.0][k % 4] + 0.1 * next() + far
        })
        .collect();
    let spread: Vec<f64> = (0..2_000).map(|_| 1e7 * next()).collect();
    let mut kernel = Kernel::with_impulses(&times, &amps, t_ref, zeta);
    let check = |kernel: &mut Kernel, w: &[f64]| {
        let mut out = vec![f64::NAN; w.len()];
        let mut calls = 0;
        let flow = kernel.vibration_at(w, &mut out, || {
            calls += 1;
            std::ops::ControlFlow::<()>::Continue(())
        });
        assert!(flow.is_continue());
        let mut worst: f64 = 0.0;
        for (&w, &v) in w.iter().zip(&out) {
            let (expect, scale) = plain_v(&times, &amps, zeta, w);
            // The plain sum's own phase rounding grows with w t.
            let slack = TOLERANCE + 4.0 * f64::EPSILON * w * t_ref;
            worst = worst.max((v - expect).abs() / scale / slack);
        }
        assert!(worst <= 1.0, "worst error {worst} of the allowed");
        calls
    };
    assert!(check(&mut kernel, &random) >= 1);
    check(&mut kernel, &sorted);
    check(&mut kernel, &reversed);
    check(&mut kernel, &clustered);
    check(&mut kernel, &spread);
    // float32 frequencies are evaluated at their own values.
    let single: Vec<f32> = random.iter().map(|&w| w as f32).collect();
    let mut out = vec![0.0; single.len()];
    let _ = kernel.vibration_at(&single, &mut out, || {
        std::ops::ControlFlow::<()>::Continue(())
    });
    for (&w, &v) in single.iter().zip(&out) {
        let (expect, scale) = plain_v(&times, &amps, zeta, f64::from(w));
        assert!((v - expect).abs() <= 2.0 * TOLERANCE * scale, "{w}");
    }
}

#[test]
fn scattered_evaluation_stops_when_asked() {
    let mut kernel = Kernel::with_impulses(&[0.0, 0.01], &[0.5, 0.5], 0.01, 0.0);
    let w: Vec<f64> = (0..1_000_000).map(|k| (k % 1000) as f64 * 0.37).collect();
    let mut out = vec![f64::NAN; w.len()];
    let mut calls = 0;
    let flow = kernel.vibration_at(&w, &mut out, || {
        calls += 1;
        std::ops::ControlFlow::Break(calls)
    });
    assert_eq!(flow, std::ops::ControlFlow::Break(1));
    // Stopped after the first check: most points are not evaluated.
    assert!(out.iter().filter(|v| v.is_nan()).count() > w.len() / 2);
}
