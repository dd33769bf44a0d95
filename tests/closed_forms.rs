//! Closed-form shapers (`inshape::__bench::families`) against the paper's own equations.
//!
//! Equation and table numbers are those of Singhose, Porter & Singer,
//! *Vibration Reduction Using Multi-Hump Extra-Insensitive Input Shapers*.
//! Eqs. 7, 8, 21 and 22 are used with the sign correction in docs/mathematics.md:
//! at the model frequency consecutive impulse vectors point in
//! opposite directions, so the vector sum at a frequency shift `phi` is
//! `sum_i (-1)^(i-1) A_i exp(i (i-1) phi)`. Humps are always located by
//! `sensitivity::Curve::humps`, never assumed from the closed form.

use std::f64::consts::PI;

use approx::abs_diff_eq;
use inshape::__bench::families;
use inshape::__bench::sensitivity::vibration_gradient;
use inshape::builtin::{builtin, BuiltinRequest, Family, PublishedFit};
use inshape::sensitivity::Curve;
use inshape::shaper::Shaper;
use num_complex::Complex64;

/// The paper's constraint equations hold to this (docs/mathematics.md).
const EXACT: f64 = 1e-12;
/// Normalised-frequency range that holds every designed feature of the undamped
/// half-period-spaced shapers (their curves are 2-periodic in the ratio, with
/// V = 1 at ratios 0 and 2).
const SCAN: (f64, f64) = (0.02, 1.98);

/// Vector sum of eqs. 7 and 21 with the sign correction, at shift `phi`.
fn vector_sum(amplitudes: &[f64], phi: f64) -> Complex64 {
    amplitudes
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            sign * a * Complex64::from_polar(1.0, i as f64 * phi)
        })
        .sum()
}

/// d|S|/dphi of eqs. 8 and 22: `Re(conj(S) S') / |S|`.
fn vector_sum_slope(amplitudes: &[f64], phi: f64) -> f64 {
    let s = vector_sum(amplitudes, phi);
    let ds: Complex64 = amplitudes
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            sign * a * Complex64::new(0.0, i as f64) * Complex64::from_polar(1.0, i as f64 * phi)
        })
        .sum();
    (s.conj() * ds).re / s.norm()
}

/// The same sum without the sign correction, as the seed transcribes eq. 7.
fn unsigned_vector_sum(amplitudes: &[f64], phi: f64) -> Complex64 {
    amplitudes
        .iter()
        .enumerate()
        .map(|(i, &a)| a * Complex64::from_polar(1.0, i as f64 * phi))
        .sum()
}

fn assert_close(actual: f64, expected: f64, tol: f64, what: &str) {
    assert!(
        abs_diff_eq!(actual, expected, epsilon = tol),
        "{what}: {actual:.15e} differs from {expected:.15e} by {:.3e} (tolerance {tol:e})",
        (actual - expected).abs()
    );
}

fn undamped_curve(shaper: &Shaper) -> Curve {
    Curve::new(shaper, 2.0 * PI, 0.0)
}

/// Humps located independently on the undamped curve: each at `limit`, each a
/// stationary point of V, at the ratios `expected` (from the closed form's phi).
fn assert_located_humps(shaper: &Shaper, limit: f64, expected: &[f64]) {
    let humps = undamped_curve(shaper).humps(SCAN.0, SCAN.1);
    assert_eq!(
        humps.len(),
        expected.len(),
        "located humps {humps:?}, expected them at {expected:?}"
    );
    for (h, &r) in humps.iter().zip(expected) {
        assert_close(h.ratio, r, 1e-10, "hump ratio");
        assert_close(h.value, limit, EXACT, "hump height V");
        let slope = vibration_gradient(shaper, 2.0 * PI * h.ratio, 0.0).d_frequency;
        assert!(
            abs_diff_eq!(slope, 0.0, epsilon = 1e-11),
            "dV/dw = {slope:e} at the hump {}",
            h.ratio
        );
    }
}

// ---------------------------------------------------------------- EI, eq. 3

fn check_ei(limit: f64) {
    let s = families::ei(limit).unwrap();
    let a = s.amplitudes();
    // Eq. 3 as printed.
    let expected = [
        (1.0 + limit) / 4.0,
        (1.0 - limit) / 2.0,
        (1.0 + limit) / 4.0,
    ];
    for (x, e) in a.iter().zip(expected) {
        assert_close(*x, e, EXACT, "eq. 3 amplitude");
    }
    for (t, e) in s.times().iter().zip([0.0, 0.5, 1.0]) {
        assert_close(*t, e, EXACT, "eq. 3 time");
    }
    assert_close(s.amplitude_sum(), 1.0, EXACT, "sum of amplitudes");
    // V at the model frequency is the limit (phi = 0 in the vector sum).
    assert_close(
        vector_sum(&a, 0.0).norm(),
        limit,
        EXACT,
        "V at the model frequency",
    );
    // The single hump is at the model frequency.
    assert_located_humps(&s, limit, &[1.0]);
    // Zeros where (1+V)/2 cos(pi r) + (1-V)/2 = 0 (eq. 3 written as a function of r).
    let c = -(1.0 - limit) / (1.0 + limit);
    let zeros = [c.acos() / PI, 2.0 - c.acos() / PI];
    let dips = undamped_curve(&s).dips(SCAN.0, SCAN.1);
    assert_eq!(dips.len(), 2, "{dips:?}");
    for (d, z) in dips.iter().zip(zeros) {
        assert_close(d.ratio, z, 1e-12, "EI zero");
        assert!(d.value < EXACT, "V = {:e} at the zero", d.value);
    }
}

#[test]
fn ei_eq_3_at_5_percent() {
    check_ei(0.05);
}

#[test]
fn ei_eq_3_at_1_and_20_percent() {
    check_ei(0.01);
    check_ei(0.2);
}

// ------------------------------------------------------ two-hump EI, eqs. 4-16

fn check_two_hump(limit: f64) {
    let s = families::two_hump_ei(limit).unwrap();
    let a = s.amplitudes();
    let (a1, a2, a3, a4) = (a[0], a[1], a[2], a[3]);
    for (t, e) in s.times().iter().zip([0.0, 0.5, 1.0, 1.5]) {
        assert_close(*t, e, EXACT, "eq. 16 time");
    }
    assert_close(a1 - a2 + a3 - a4, 0.0, EXACT, "eq. 4");
    assert_close(a1, a4, EXACT, "eq. 5");
    assert_close(a2, a3, EXACT, "eq. 6");
    assert_close(a.iter().sum(), 1.0, EXACT, "eq. 9");
    // Eqs. 14-15, evaluated here from the printed formula.
    let v2 = limit * limit;
    let x = (v2 * ((1.0 - v2).sqrt() + 1.0)).cbrt();
    assert_close(
        a1,
        (3.0 * x * x + 2.0 * x + 3.0 * v2) / (16.0 * x),
        EXACT,
        "eq. 14",
    );
    // Eq. 13 gives the hump's shift phi.
    let cos_phi = (1.0 + 1.0 / (4.0 * a1)) / 3.0;
    let phi = cos_phi.acos();
    let (s1, s2, s3) = (phi.sin(), (2.0 * phi).sin(), (3.0 * phi).sin());
    let (c1, c2, c3) = (phi.cos(), (2.0 * phi).cos(), (3.0 * phi).cos());
    let eq11 = (3.0 * s3 + 4.0 * s2 - s1) * a1 * a1 - 2.0 * s2 * a1 + s1 / 4.0;
    let eq12 =
        (4.0 + 2.0 * c1 - 4.0 * c2 - 2.0 * c3) * a1 * a1 + 2.0 * (c2 - 1.0) * a1 + (1.0 - c1) / 2.0
            - v2;
    assert_close(eq11, 0.0, EXACT, "eq. 11");
    assert_close(eq12, 0.0, EXACT, "eq. 12");
    // Eqs. 7 and 8 with the sign correction.
    assert_close(
        vector_sum(&a, phi).norm(),
        limit,
        EXACT,
        "eq. 7 (sign-corrected)",
    );
    assert_close(
        vector_sum_slope(&a, phi),
        0.0,
        EXACT,
        "eq. 8 (sign-corrected)",
    );
    // As transcribed (no alternating sign), eq. 7 does not give V at all.
    assert!((unsigned_vector_sum(&a, phi).norm() - limit).abs() > 0.1);
    // The humps sit a shift phi (in half periods: phi / pi in ratio) either side.
    assert_located_humps(&s, limit, &[1.0 - phi / PI, 1.0 + phi / PI]);
}

#[test]
fn two_hump_ei_eqs_4_to_16_at_5_percent() {
    check_two_hump(0.05);
}

#[test]
fn two_hump_ei_eqs_4_to_16_at_other_limits() {
    for limit in [0.01, 0.03, 0.1, 0.2] {
        check_two_hump(limit);
    }
}

// ---------------------------------------------------- three-hump EI, eqs. 17-29

fn check_three_hump(limit: f64) {
    let s = families::three_hump_ei(limit).unwrap();
    let a = s.amplitudes();
    let (a1, a2, a3, a4, a5) = (a[0], a[1], a[2], a[3], a[4]);
    for (t, e) in s.times().iter().zip([0.0, 0.5, 1.0, 1.5, 2.0]) {
        assert_close(*t, e, EXACT, "eq. 29 time");
    }
    assert_close(a.iter().sum(), 1.0, EXACT, "eq. 17");
    assert_close(a1 - a2 + a3 - a4 + a5, limit, EXACT, "eq. 18");
    assert_close(a1, a5, EXACT, "eq. 19");
    assert_close(a2, a4, EXACT, "eq. 20");
    assert_close(a2, (1.0 - limit) / 4.0, EXACT, "eq. 23");
    assert_close(a3, 1.0 - 2.0 * a1 - (1.0 - limit) / 2.0, EXACT, "eq. 24");
    let a13h = (1.0 + 3.0 * limit + 2.0 * (2.0 * (limit * limit + limit)).sqrt()) / 16.0;
    assert_close(a1, a13h, EXACT, "eq. 28");
    // Eq. 27 gives cos(phi); eqs. 25 and 26 hold at (A1, cos phi).
    let c = (1.0 - limit) / (16.0 * a1);
    let v = limit;
    let eq25 = 16.0 * (1.0 - c * c) * c * a1 * a1
        + ((3.0 * c * c - 1.0) * (1.0 - v) - 2.0 * c * (1.0 + v)) * a1
        + ((1.0 - v * v) / 8.0 - (1.0 - v).powi(2) / 8.0 * c);
    let eq26 = 4.0 * (1.0 - c * c).powi(2) * a1 * a1
        + 2.0 * (c * c - 1.0) * (1.0 - (1.0 - v) / 2.0 * (1.0 + c)) * a1
        + (1.0 - v) / 4.0 * ((1.0 - v) / 4.0 * (c * c + 2.0 * c - 3.0) + (1.0 - c));
    assert_close(eq25, 0.0, EXACT, "eq. 25");
    assert_close(eq26, 0.0, EXACT, "eq. 26");
    let phi = c.acos();
    assert_close(
        vector_sum(&a, phi).norm(),
        limit,
        EXACT,
        "eq. 21 (sign-corrected)",
    );
    assert_close(
        vector_sum_slope(&a, phi),
        0.0,
        EXACT,
        "eq. 22 (sign-corrected)",
    );
    assert!((unsigned_vector_sum(&a, phi).norm() - limit).abs() > 0.1);
    // Three humps: at the model frequency (eq. 18) and a shift phi either side.
    assert_located_humps(&s, limit, &[1.0 - phi / PI, 1.0, 1.0 + phi / PI]);
}

#[test]
fn three_hump_ei_eqs_17_to_29_at_5_percent() {
    check_three_hump(0.05);
}

#[test]
fn three_hump_ei_eqs_17_to_29_at_other_limits() {
    for limit in [0.01, 0.03, 0.1, 0.2] {
        check_three_hump(limit);
    }
}

// ------------------------------------------------------------ insensitivity

/// I(5 %) of an undamped shaper; reference values from docs/mathematics.md
/// (ZV..ZVDDD from the closed forms' |cos|^k curves, EI from eq. 3, the
/// multi-hump values from eqs. 16 and 29).
fn assert_insensitivity(shaper: Shaper, expected: f64) {
    let i = undamped_curve(&shaper).insensitivity(0.05);
    assert_close(i.width, expected, 1e-4, "I(5 %)");
    assert_close(i.width, i.high - i.low, 1e-15, "width = high - low");
}

#[test]
fn insensitivity_zv() {
    assert_insensitivity(families::zv(0.0).unwrap(), 0.0637);
}

#[test]
fn insensitivity_zvd() {
    assert_insensitivity(families::zvd(0.0).unwrap(), 0.2871);
}

#[test]
fn insensitivity_zvdd() {
    assert_insensitivity(families::zvdd(0.0).unwrap(), 0.4804);
}

#[test]
fn insensitivity_zvddd() {
    assert_insensitivity(families::zvddd(0.0).unwrap(), 0.6271);
}

#[test]
fn insensitivity_ei() {
    assert_insensitivity(families::ei(0.05).unwrap(), 0.3994);
}

#[test]
fn insensitivity_two_hump_ei() {
    assert_insensitivity(families::two_hump_ei(0.05).unwrap(), 0.7245);
}

#[test]
fn insensitivity_three_hump_ei() {
    assert_insensitivity(families::three_hump_ei(0.05).unwrap(), 0.9639);
}

// ------------------------------------------------------- damped ZV^n family

/// `d^j R / dw^j` of eq. 1's unscaled residual vector, computed directly:
/// `R(w) = sum_i A_i exp(w u t_i)` with `u = zeta + i sqrt(1 - zeta^2)`.
fn residual_derivative_eq1(shaper: &Shaper, w: f64, zeta: f64, j: i32) -> Complex64 {
    let u = Complex64::new(zeta, (1.0 - zeta * zeta).sqrt());
    shaper
        .impulses()
        .iter()
        .map(|imp| imp.amplitude * (u * imp.time).powi(j) * (u * imp.time * w).exp())
        .sum()
}

#[test]
fn damped_zv_zvd_zvdd_residual_and_derivatives_vanish() {
    for k in 0..=2u32 {
        for zeta in [0.0, 0.05, 0.1, 0.3, 0.7] {
            let s = families::zvd_family(k, zeta).unwrap();
            assert_eq!(s.len(), k as usize + 2);
            assert_close(s.amplitude_sum(), 1.0, EXACT, "sum");
            for j in 0..=k as i32 {
                let d = residual_derivative_eq1(&s, 2.0 * PI, zeta, j).norm();
                assert!(d < EXACT, "ZVD^{k} at zeta {zeta}: |d^{j}R/dw^{j}| = {d:e}");
            }
            // The next derivative does not vanish: the order is exactly k.
            let next = residual_derivative_eq1(&s, 2.0 * PI, zeta, k as i32 + 1).norm();
            assert!(
                next > 1e-3,
                "ZVD^{k} at zeta {zeta}: next derivative {next:e}"
            );
        }
    }
}

#[test]
fn damped_zvddd_residual_and_derivatives_vanish() {
    for zeta in [0.0, 0.05, 0.1, 0.3, 0.7] {
        let s = families::zvddd(zeta).unwrap();
        for j in 0..=3 {
            let d = residual_derivative_eq1(&s, 2.0 * PI, zeta, j).norm();
            assert!(d < EXACT, "ZVDDD at zeta {zeta}: |d^{j}R/dw^{j}| = {d:e}");
        }
    }
}

// ------------------------------------------------------------------ MZV

/// Klipper's `get_mzv_shaper` (klippy/extras/shaper_defs.py, 2020-2021
/// versions): `a1 = 1 - 1/sqrt 2`, `a2 = (sqrt 2 - 1) K`, `a3 = a1 K^2`,
/// `K = exp(-0.75 zeta pi / df)`, times `0, 0.375 t_d, 0.75 t_d` with
/// `t_d = 1 / (f df)`, `df = sqrt(1 - zeta^2)`; Klipper normalises by the sum.
fn klipper_mzv(zeta: f64) -> (Vec<f64>, Vec<f64>) {
    let df = (1.0 - zeta * zeta).sqrt();
    let k = (-0.75 * zeta * PI / df).exp();
    let a1 = 1.0 - 1.0 / 2f64.sqrt();
    let a = [a1, (2f64.sqrt() - 1.0) * k, a1 * k * k];
    let sum: f64 = a.iter().sum();
    let td = 1.0 / df;
    (
        vec![0.0, 0.375 * td, 0.75 * td],
        a.iter().map(|x| x / sum).collect(),
    )
}

#[test]
fn mzv_as_klipper_defines_it() {
    for zeta in [0.0, 0.05, 0.1, 0.2, 0.5] {
        let s = families::mzv(zeta).unwrap();
        let (t, a) = klipper_mzv(zeta);
        for (x, e) in s.times().iter().zip(&t) {
            assert_close(*x, *e, 1e-14, "MZV time");
        }
        for (x, e) in s.amplitudes().iter().zip(&a) {
            assert_close(*x, *e, 1e-14, "MZV amplitude");
        }
        // Zero vibration at the model frequency at every damping.
        let r = residual_derivative_eq1(&s, 2.0 * PI, zeta, 0).norm();
        assert!(r < EXACT, "MZV at zeta {zeta}: |R| = {r:e}");
    }
    // Undamped, the second zero is at 5/3 of the model frequency: the vectors
    // a1 at 0, a2 at 225 degrees and a1 at 90 degrees cancel since a2 = sqrt 2 a1.
    let s = families::mzv(0.0).unwrap();
    let dips = undamped_curve(&s).dips(0.5, 2.0);
    assert_eq!(dips.len(), 2, "{dips:?}");
    assert_close(dips[0].ratio, 1.0, 1e-12, "MZV first zero");
    assert_close(dips[1].ratio, 5.0 / 3.0, 1e-12, "MZV second zero");
    assert!(dips.iter().all(|d| d.value < EXACT));
}

// -------------------------------------------------------------- Table 1

#[test]
fn table_1_two_hump_fit_at_zero_damping() {
    let fit = families::PaperFit::table1(2, 0.0).unwrap();
    // Table 1, column M0: t2..t4 and A1..A4.
    let times = [0.0, 0.49890, 0.99748, 1.49920];
    let amplitudes = [0.16054, 0.33911, 0.34089, 0.15997];
    for (x, e) in fit.raw.times().iter().zip(times) {
        assert_close(*x, e, 1e-15, "Table 1 two-hump time");
    }
    for (x, e) in fit.raw.amplitudes().iter().zip(amplitudes) {
        assert_close(*x, e, 1e-15, "Table 1 two-hump amplitude");
    }
    // The printed amplitudes sum to 1.00051, not 1.
    eprintln!(
        "Table 1 two-hump raw amplitude sum at zeta = 0: {:.5}",
        fit.raw_sum
    );
    assert_close(fit.raw_sum, 1.00051, 1e-12, "raw sum");
    assert_close(fit.shaper.amplitude_sum(), 1.0, 1e-15, "normalised sum");
    for (n, r) in fit.shaper.amplitudes().iter().zip(&amplitudes) {
        assert_close(*n, r / 1.00051, 1e-15, "normalised amplitude");
    }
    // The fit is within the paper's claimed accuracy of eq. 16.
    let exact = families::two_hump_ei(0.05).unwrap();
    for (x, e) in fit.shaper.amplitudes().iter().zip(exact.amplitudes()) {
        assert_close(*x, e, 0.0015, "fit vs eq. 16 amplitude");
    }
}

#[test]
fn table_1_three_hump_fit_at_zero_damping() {
    let fit = families::PaperFit::table1(3, 0.0).unwrap();
    let times = [0.0, 0.49974, 0.99849, 1.49870, 1.99960];
    let amplitudes = [0.11275, 0.23698, 0.30008, 0.23775, 0.11244];
    for (x, e) in fit.raw.times().iter().zip(times) {
        assert_close(*x, e, 1e-15, "Table 1 three-hump time");
    }
    for (x, e) in fit.raw.amplitudes().iter().zip(amplitudes) {
        assert_close(*x, e, 1e-15, "Table 1 three-hump amplitude");
    }
    // These printed amplitudes happen to sum to 1.00000.
    eprintln!(
        "Table 1 three-hump raw amplitude sum at zeta = 0: {:.5}",
        fit.raw_sum
    );
    assert_close(fit.raw_sum, 1.0, 1e-12, "raw sum");
    assert_close(fit.shaper.amplitude_sum(), 1.0, 1e-15, "normalised sum");
}

#[test]
fn table_1_last_column_multiplies_zeta_cubed() {
    // Hand evaluation of Table 1 at zeta = 0.2 with M3 * zeta^3:
    // two-hump t2 = 0.49890 + 0.16270 (0.2) - 0.54262 (0.04) + 6.16180 (0.008).
    let two = families::PaperFit::table1(2, 0.2).unwrap();
    assert_close(two.raw.times()[1], 0.5590296, 1e-12, "two-hump t2(0.2)");
    // A1 = 0.16054 + 0.76699 (0.2) + 2.26560 (0.04) - 1.22750 (0.008).
    assert_close(two.raw.amplitudes()[0], 0.394742, 1e-12, "two-hump A1(0.2)");
    let three = families::PaperFit::table1(3, 0.2).unwrap();
    // A1 = 0.11275 + 0.76632 (0.2) + 3.29160 (0.04) - 1.44380 (0.008).
    assert_close(
        three.raw.amplitudes()[0],
        0.3861276,
        1e-12,
        "three-hump A1(0.2)",
    );
    // t5 = 1.99960 - 0.28231 (0.2) + 0.61536 (0.04) + 5.40450 (0.008).
    assert_close(three.raw.times()[4], 2.0109884, 1e-12, "three-hump t5(0.2)");
    // Outside the fitted ranges the fits are refused.
    assert!(families::PaperFit::table1(2, 0.31).is_err());
    assert!(families::PaperFit::table1(3, 0.21).is_err());
    assert!(families::PaperFit::table1(4, 0.0).is_err());
}

#[test]
fn paper_fit_builtin_is_normalised() {
    for (family, humps) in [(Family::Ei(2), 2), (Family::Ei(3), 3)] {
        for zeta in [0.0, 0.1] {
            let mut req = BuiltinRequest::new(family, 1.0).with_damping(zeta);
            req.fit = Some(PublishedFit::Paper);
            // The fit may fail its certificate (its humps overshoot V); it is
            // returned with that certificate, for inspection.
            let design = match builtin(&req) {
                Ok(d) => d,
                Err(e) => panic!("--fit paper for ei{humps} at {zeta}: {e}"),
            };
            let fit = families::PaperFit::table1(humps, zeta).unwrap();
            assert_close(design.shaper.amplitude_sum(), 1.0, 1e-14, "builtin sum");
            for (x, e) in design
                .shaper
                .amplitudes()
                .iter()
                .zip(fit.shaper.amplitudes())
            {
                assert_close(*x, e, 1e-15, "builtin amplitude");
            }
            for (x, e) in design.shaper.times().iter().zip(fit.raw.times()) {
                assert_close(*x, e, 1e-14, "builtin time (1 Hz: seconds = periods)");
            }
        }
    }
}

// ------------------------------------------------- Dolph-Chebyshev n-hump EI

#[test]
fn dolph_chebyshev_equals_eqs_3_16_29() {
    for limit in [0.01, 0.05, 0.1, 0.3] {
        let pairs = [
            (
                families::multi_hump_ei(1, limit).unwrap(),
                families::ei(limit).unwrap(),
            ),
            (
                families::multi_hump_ei(2, limit).unwrap(),
                families::two_hump_ei(limit).unwrap(),
            ),
            (
                families::multi_hump_ei(3, limit).unwrap(),
                families::three_hump_ei(limit).unwrap(),
            ),
        ];
        for (n, (dc, closed)) in pairs.iter().enumerate() {
            assert_eq!(dc.len(), closed.len());
            for (x, e) in dc.amplitudes().iter().zip(closed.amplitudes()) {
                assert_close(
                    *x,
                    e,
                    EXACT,
                    &format!("{}-hump amplitude at V = {limit}", n + 1),
                );
            }
            for (x, e) in dc.times().iter().zip(closed.times()) {
                assert_close(*x, e, EXACT, "time");
            }
        }
    }
}

#[test]
fn dolph_chebyshev_four_to_eight_humps() {
    for limit in [0.05, 0.01] {
        for n in 4..=8u32 {
            let s = families::multi_hump_ei(n, limit).unwrap();
            assert_eq!(s.len(), n as usize + 2);
            assert!(s.amplitudes().iter().all(|&a| a > 0.0), "{n} humps: {s:?}");
            assert_close(s.amplitude_sum(), 1.0, EXACT, "sum");
            let curve = undamped_curve(&s);
            let humps = curve.humps(SCAN.0, SCAN.1);
            let dips = curve.dips(SCAN.0, SCAN.1);
            assert_eq!(
                humps.len(),
                n as usize,
                "{n} humps at V = {limit}: {humps:?}"
            );
            assert_eq!(dips.len(), n as usize + 1, "{n} humps: zeros {dips:?}");
            for h in &humps {
                assert_close(h.value, limit, EXACT, &format!("{n}-hump height"));
            }
            for d in &dips {
                assert!(d.value < EXACT, "{n} humps: V = {:e} at a zero", d.value);
            }
            // The located features are where the Chebyshev form puts them.
            let features = families::multi_hump_ei_features(n, limit).unwrap();
            let mut located: Vec<f64> = humps.iter().chain(&dips).map(|e| e.ratio).collect();
            located.sort_by(f64::total_cmp);
            for (x, e) in located.iter().zip(&features) {
                assert_close(*x, *e, 1e-10, "feature ratio");
            }
        }
    }
}
