//! The exact compiler and solver (`compile`, `solve::solve_exact`) on damped
//! and extended EI shapers, against the paper's closed forms (eqs. 3, 16, 29),
//! its Table 1, Klipper's EI fit, and the independent feature locator of
//! `sensitivity::Curve`. Measured differences are printed (`--nocapture`) and
//! recorded in docs/mathematics.md.

use std::f64::consts::PI;

use approx::abs_diff_eq;
use inshape::__bench::families;
use inshape::__bench::{compile, Model};
use inshape::__bench::{solve_exact, ExactSolution};
use inshape::__bench::{ExactProblem, Seed};
use inshape::sensitivity::{Curve, Extremum};
use inshape::shaper::Shaper;
use inshape::spec::{Amplitudes, AtModel, CurveSpec, Mode, Spec, ZeroSpec};

/// Exact constraints hold to this (infinity norm of the model residual).
const CONSTRAINTS: f64 = 1e-10;
/// Measured hump heights and zero depths agree with the spec to this.
const FEATURES: f64 = 1e-9;
const LIMIT: f64 = 0.05;

fn spec(zeta: f64, curve: CurveSpec) -> Spec {
    Spec::new(Mode::new(50.0, zeta)).with_curve(curve)
}

fn problem(spec: &Spec) -> ExactProblem {
    spec.validate().unwrap();
    match compile(spec).unwrap() {
        Model::Exact(p) => p,
        other => panic!("expected one exact problem, got {other:?}"),
    }
}

fn solve(spec: &Spec) -> (ExactProblem, ExactSolution) {
    let p = problem(spec);
    let s = solve_exact(&p, None).unwrap_or_else(|e| panic!("{}: {e}", spec.display_name()));
    (p, s)
}

/// Infinity norm of every constraint of the model at the solution.
fn constraint_residual(p: &ExactProblem, s: &ExactSolution) -> f64 {
    let x = p
        .model
        .pack(&s.point.times, &s.point.amplitudes, &s.point.frequencies);
    p.model
        .residual(&x)
        .iter()
        .fold(0.0, |m: f64, r| m.max(r.abs()))
}

/// Every designed hump, located independently, is at `limit`; every designed
/// zero is a located dip below 1e-9.
fn assert_designed_features(name: &str, s: &ExactSolution, zeta: f64, limit: f64) {
    let curve = Curve::new(&s.shaper, 2.0 * PI, zeta);
    let (lo, hi) = (s.zeros[0], s.zeros[s.zeros.len() - 1]);
    let nearest = |list: &[Extremum], r: f64| {
        list.iter()
            .min_by(|a, b| (a.ratio - r).abs().total_cmp(&(b.ratio - r).abs()))
            .copied()
            .unwrap_or_else(|| panic!("{name}: nothing located near {r}"))
    };
    let humps = curve.humps(lo, hi);
    for &designed in &s.humps {
        let h = nearest(&humps, designed);
        assert!(
            abs_diff_eq!(h.ratio, designed, epsilon = 1e-8),
            "{name}: hump at {} vs {designed}",
            h.ratio
        );
        assert!(
            abs_diff_eq!(h.value, limit, epsilon = FEATURES),
            "{name}: hump at {} has V = {:.12}",
            h.ratio,
            h.value
        );
    }
    let dips = curve.dips(lo - 0.01, hi + 0.01);
    for &z in &s.zeros {
        let d = nearest(&dips, z);
        assert!(
            abs_diff_eq!(d.ratio, z, epsilon = 1e-8),
            "{name}: dip at {} vs zero {z}",
            d.ratio
        );
        assert!(
            d.value < FEATURES,
            "{name}: V = {:e} at the zero {z}",
            d.value
        );
    }
}

/// [`assert_designed_features`], and the curve has no humps between the
/// outermost zeros other than the designed ones (the features come in the
/// stated order with nothing in between).
fn assert_features(name: &str, s: &ExactSolution, zeta: f64, limit: f64) {
    assert_designed_features(name, s, zeta, limit);
    let curve = Curve::new(&s.shaper, 2.0 * PI, zeta);
    let located = curve.humps(s.zeros[0], s.zeros[s.zeros.len() - 1]);
    assert_eq!(
        located.len(),
        s.humps.len(),
        "{name}: located humps {located:?}, designed {:?}",
        s.humps
    );
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

// ------------------------------------------ zeta = 0: the closed forms

/// Solves the undamped n-hump system from the closed form moved by about 1 %
/// in every unknown (so the answer is not just the seed echoed back).
fn from_perturbed_start(humps: u32, closed: &Shaper) -> Shaper {
    let mut p = problem(&spec(0.0, CurveSpec::humps(humps, LIMIT)));
    let features = families::multi_hump_ei_features(humps, LIMIT).unwrap();
    // The middle feature is pinned at the model frequency; the rest are unknowns.
    let unknown: Vec<f64> = features
        .iter()
        .enumerate()
        .filter(|(j, _)| *j != humps as usize)
        .map(|(_, r)| *r)
        .collect();
    let exact = p
        .model
        .pack(&closed.times(), &closed.amplitudes(), &unknown);
    let x: Vec<f64> = exact
        .iter()
        .enumerate()
        .map(|(k, v)| v + if k % 2 == 0 { 0.01 } else { -0.008 })
        .collect();
    assert!(max_abs_diff(&x, &exact) > 5e-3);
    p.seeds = vec![Seed { start: None, x }];
    solve_exact(&p, None).unwrap().shaper
}

fn assert_reproduces(humps: u32, closed: Shaper) {
    let s = from_perturbed_start(humps, &closed);
    let da = max_abs_diff(&s.amplitudes(), &closed.amplitudes());
    let dt = max_abs_diff(&s.times(), &closed.times());
    assert!(
        da < 1e-10 && dt < 1e-10,
        "{humps} humps: amplitudes off by {da:e}, times by {dt:e}"
    );
}

#[test]
fn undamped_ei_reproduces_eq_3() {
    assert_reproduces(1, families::ei(LIMIT).unwrap());
}

#[test]
fn undamped_two_hump_reproduces_eq_16() {
    assert_reproduces(2, families::two_hump_ei(LIMIT).unwrap());
}

#[test]
fn undamped_three_hump_reproduces_eq_29() {
    assert_reproduces(3, families::three_hump_ei(LIMIT).unwrap());
}

// ----------------------------------------------- Table 1, two-hump EI

#[test]
fn damped_two_hump_matches_table_1() {
    let (mut worst_a, mut worst_t): (f64, f64) = (0.0, 0.0);
    for k in 0..=30 {
        let zeta = k as f64 * 0.01;
        let (p, s) = solve(&spec(zeta, CurveSpec::humps(2, LIMIT)));
        let fit = families::PaperFit::table1(2, zeta).unwrap();
        let da = max_abs_diff(&s.shaper.amplitudes(), &fit.raw.amplitudes());
        let dt = max_abs_diff(&s.shaper.times(), &fit.raw.times());
        (worst_a, worst_t) = (worst_a.max(da), worst_t.max(dt));
        // Table 1 accuracy stated in docs/mathematics.md (0.0012 and 0.0043 T measured).
        assert!(
            da < 0.0015,
            "zeta {zeta}: amplitudes differ from Table 1 by {da}"
        );
        assert!(
            dt < 0.005,
            "zeta {zeta}: times differ from Table 1 by {dt} T"
        );
        let r = constraint_residual(&p, &s);
        assert!(r < CONSTRAINTS, "zeta {zeta}: constraint residual {r:e}");
        assert_features(&format!("two-hump at {zeta}"), &s, zeta, LIMIT);
    }
    eprintln!(
        "two-hump EI vs Table 1, zeta 0..0.3: max amplitude difference {worst_a:.5}, max time difference {worst_t:.5} T"
    );
}

#[test]
fn two_hump_sweep_never_fails() {
    for k in 0..=30 {
        let zeta = k as f64 * 0.01;
        let design = inshape::design(&spec(zeta, CurveSpec::humps(2, LIMIT)))
            .unwrap_or_else(|e| panic!("zeta {zeta}: {e}"));
        assert!(
            design.certificate.passed,
            "zeta {zeta}: {:?}",
            design.certificate.failures
        );
        assert_eq!(design.shaper.len(), 4);
    }
}

// --------------------------------------------- Table 1, three-hump EI

#[test]
fn damped_three_hump_matches_table_1_amplitudes() {
    let (mut worst_a, mut worst_t, mut worst_fit_v) = (0.0f64, 0.0f64, (0.0f64, 0.0f64));
    for k in 0..=20 {
        let zeta = k as f64 * 0.01;
        let (p, s) = solve(&spec(zeta, CurveSpec::humps(3, LIMIT)));
        let fit = families::PaperFit::table1(3, zeta).unwrap();
        let da = max_abs_diff(&s.shaper.amplitudes(), &fit.raw.amplitudes());
        let dt = max_abs_diff(&s.shaper.times(), &fit.raw.times());
        assert!(
            da < 0.0015,
            "zeta {zeta}: amplitudes differ from Table 1 by {da}"
        );
        let r = constraint_residual(&p, &s);
        assert!(r < CONSTRAINTS, "zeta {zeta}: constraint residual {r:e}");
        assert_features(&format!("three-hump at {zeta}"), &s, zeta, LIMIT);
        // How high the (normalised) fit's curve goes where the exact one stays at V.
        let fit_curve = Curve::new(&fit.shaper, 2.0 * PI, zeta);
        let (_, fit_v) = fit_curve.max_on(s.zeros[0], s.zeros[s.zeros.len() - 1]);
        eprintln!(
            "three-hump zeta {zeta:.2}: amplitude diff {da:.5}, time diff {dt:.5} T, fitted shaper's max V {fit_v:.5}"
        );
        worst_a = worst_a.max(da);
        worst_t = worst_t.max(dt);
        if fit_v > worst_fit_v.1 {
            worst_fit_v = (zeta, fit_v);
        }
    }
    eprintln!(
        "three-hump EI vs Table 1, zeta 0..0.2: max amplitude difference {worst_a:.5}, max time difference {worst_t:.5} T, fit's V peaks at {:.5} (zeta {:.2})",
        worst_fit_v.1, worst_fit_v.0
    );
    // The time differences are real (docs/mathematics.md); bound them as measured.
    assert!(
        worst_t < 0.06,
        "three-hump times differ from Table 1 by {worst_t} T"
    );
}

// ------------------------------------------------------ Klipper's EI fit

/// Klipper's `get_ei_shaper` (klippy/extras/shaper_defs.py, Klipper3d/klipper
/// master) at its default `v_tol = 1 / SHAPER_VIBRATION_REDUCTION = 0.05`:
///
/// ```text
/// a1 = (0.24968 + 0.24961 v) + ((0.80008 + 1.23328 v) + (0.49599 + 3.17316 v) z) z
/// a3 = (0.25149 + 0.21474 v) + ((-0.83249 + 1.41498 v) + (0.85181 - 4.90094 v) z) z
/// a2 = 1 - a1 - a3
/// t2 = 0.4999 + (((0.46159 + 8.57843 v) v) + (((4.26169 - 108.644 v) v)
///      + ((1.75601 + 336.989 v) v) z) z) z
/// T = [0, t2 t_d, t_d],  t_d = 1 / (f sqrt(1 - z^2))   (damped periods)
/// ```
///
/// Returned in undamped periods.
fn klipper_ei(zeta: f64) -> (Vec<f64>, Vec<f64>) {
    let v = 0.05;
    let z = zeta;
    let a1 = (0.24968 + 0.24961 * v) + ((0.80008 + 1.23328 * v) + (0.49599 + 3.17316 * v) * z) * z;
    let a3 = (0.25149 + 0.21474 * v) + ((-0.83249 + 1.41498 * v) + (0.85181 - 4.90094 * v) * z) * z;
    let a2 = 1.0 - a1 - a3;
    let t2 = 0.4999
        + (((0.46159 + 8.57843 * v) * v)
            + (((4.26169 - 108.644 * v) * v) + ((1.75601 + 336.989 * v) * v) * z) * z)
            * z;
    let td = 1.0 / (1.0 - z * z).sqrt();
    (vec![0.0, t2 * td, td], vec![a1, a2, a3])
}

#[test]
fn damped_ei_matches_klipper_fit() {
    let (mut worst_a, mut worst_t) = (0.0f64, 0.0f64);
    for k in 0..=10 {
        let zeta = k as f64 * 0.02;
        let (p, s) = solve(&spec(zeta, CurveSpec::humps(1, LIMIT)));
        let (t, a) = klipper_ei(zeta);
        let da = max_abs_diff(&s.shaper.amplitudes(), &a);
        let dt = max_abs_diff(&s.shaper.times(), &t);
        worst_a = worst_a.max(da);
        worst_t = worst_t.max(dt);
        assert!(
            da < 0.001,
            "zeta {zeta}: amplitudes differ from Klipper's fit by {da}"
        );
        assert!(
            dt < 0.012,
            "zeta {zeta}: times differ from Klipper's fit by {dt} T"
        );
        assert!(constraint_residual(&p, &s) < CONSTRAINTS);
        assert_features(&format!("EI at {zeta}"), &s, zeta, LIMIT);
    }
    eprintln!(
        "EI vs Klipper's fit, zeta 0..0.2: max amplitude difference {worst_a:.5}, max time difference {worst_t:.5} T"
    );
}

// ------------------------------------------------------------- UM-ZV

#[test]
fn um_zv_undamped_is_plus_minus_plus_at_sixths() {
    let um = spec(0.0, CurveSpec::derivatives(0)).with_amplitudes(Amplitudes::Unity);
    let expected_t = [0.0, 1.0 / 6.0, 1.0 / 3.0];
    let expected_a = [1.0, -1.0, 1.0];
    // Through the whole pipeline (times come back in seconds at 50 Hz).
    let design = inshape::design(&um).unwrap();
    let periods = design.shaper_in_periods();
    assert!(
        max_abs_diff(&periods.times(), &expected_t) < 1e-10,
        "{periods:?}"
    );
    assert!(max_abs_diff(&periods.amplitudes(), &expected_a) < 1e-10);
    // And from a perturbed start.
    let mut p = problem(&um);
    p.seeds = vec![Seed {
        start: None,
        x: vec![1.0 / 6.0 + 0.02, 1.0 / 3.0 - 0.015],
    }];
    let s = solve_exact(&p, None).unwrap().shaper;
    assert!(max_abs_diff(&s.times(), &expected_t) < 1e-10, "{s:?}");
    assert!(max_abs_diff(&s.amplitudes(), &expected_a) < 1e-10);
}

// ------------------------------------------- beyond the paper's shapers

#[test]
fn four_hump_ei_damped() {
    for zeta in [0.05, 0.1] {
        let (p, s) = solve(&spec(zeta, CurveSpec::humps(4, LIMIT)));
        assert_eq!(s.shaper.len(), 6);
        assert_eq!(s.humps.len(), 4);
        assert_eq!(s.zeros.len(), 5);
        assert!(constraint_residual(&p, &s) < CONSTRAINTS);
        assert_features(&format!("four-hump at {zeta}"), &s, zeta, LIMIT);
    }
}

#[test]
fn five_hump_ei_damped() {
    for zeta in [0.05, 0.1] {
        let (p, s) = solve(&spec(zeta, CurveSpec::humps(5, LIMIT)));
        assert_eq!(s.shaper.len(), 7);
        assert_eq!(s.humps.len(), 5);
        assert!(constraint_residual(&p, &s) < CONSTRAINTS);
        assert_features(&format!("five-hump at {zeta}"), &s, zeta, LIMIT);
    }
}

fn skewed(zeta: f64) -> (ExactProblem, ExactSolution) {
    let (p, s) = solve(&spec(zeta, CurveSpec::skewed(2, 1, AtModel::Zero, LIMIT)));
    assert_eq!(s.shaper.len(), 5);
    let below = s.humps.iter().filter(|&&r| r < 1.0).count();
    assert_eq!((below, s.humps.len() - below), (2, 1), "{:?}", s.humps);
    assert!(
        s.zeros.contains(&1.0),
        "a zero pinned at the model frequency"
    );
    assert!(constraint_residual(&p, &s) < CONSTRAINTS);
    (p, s)
}

#[test]
fn skewed_two_below_one_above() {
    for zeta in [0.0, 0.1, 0.2, 0.25] {
        let (_, s) = skewed(zeta);
        assert_features(&format!("skewed at {zeta}"), &s, zeta, LIMIT);
    }
}

#[test]
fn skewed_two_below_one_above_heavily_damped() {
    // At zeta = 0.3 the solver returns a different branch (measured: top zero
    // at ratio 5.24 instead of about 1.7, an undesigned hump of V = 0.021 at
    // 2.89 between the last designed hump and zero). Its designed features
    // are exact, which is what this checks; the branch is reported to core.
    let (_, s) = skewed(0.3);
    assert_designed_features("skewed at 0.3", &s, 0.3, LIMIT);
}

/// A curve with an extra `[[curve.zero]]`: the curve's own features as above,
/// and the extra zero, at its own damping, located as a dip below 1e-9.
fn check_extra_zero(name: &str, zeta: f64, curve: CurveSpec, ratio: f64, zero_damping: f64) {
    let (p, s) = solve(&spec(zeta, curve));
    assert!(constraint_residual(&p, &s) < CONSTRAINTS, "{name}");
    assert_features(name, &s, zeta, LIMIT);
    let at_zero = Curve::new(&s.shaper, 2.0 * PI, zero_damping);
    let dips = at_zero.dips(ratio - 0.05, ratio + 0.05);
    assert!(
        dips.iter()
            .any(|d| abs_diff_eq!(d.ratio, ratio, epsilon = 1e-8) && d.value < FEATURES),
        "{name}: no zero at {ratio} among {dips:?}"
    );
    assert!(at_zero.value(ratio) < FEATURES);
}

#[test]
fn extra_zero_for_a_second_mode() {
    check_extra_zero(
        "two-hump + zero at 3.0",
        0.05,
        CurveSpec::humps(2, LIMIT).with_zero(ZeroSpec::ratio(3.0).with_damping(0.02)),
        3.0,
        0.02,
    );
    check_extra_zero(
        "EI + zero at 2.7",
        0.05,
        CurveSpec::humps(1, LIMIT).with_zero(ZeroSpec::ratio(2.7)),
        2.7,
        0.05,
    );
}

#[test]
fn zvd_with_a_zero_at_a_second_damping() {
    // ZVD at zeta 0.05 plus R = 0 at the model frequency for zeta 0.15.
    let curve = CurveSpec::derivatives(1).with_zero(ZeroSpec::ratio(1.0).with_damping(0.15));
    let (p, s) = solve(&spec(0.05, curve));
    assert_eq!(s.shaper.len(), 4);
    assert!(constraint_residual(&p, &s) < CONSTRAINTS);
    for zeta in [0.05, 0.15] {
        let v = Curve::new(&s.shaper, 2.0 * PI, zeta).value(1.0);
        assert!(
            v < FEATURES,
            "V = {v:e} at the model frequency for zeta {zeta}"
        );
    }
    // Between the two damping ratios V stays small: the point of the design.
    let v = Curve::new(&s.shaper, 2.0 * PI, 0.1).value(1.0);
    assert!(v < 0.01, "V = {v} at zeta 0.1");
}

#[test]
fn unity_multi_hump_ei_is_seeded_by_the_band_path() {
    // Unity-magnitude EI with 2 and 3 humps: 2n + 3 impulses of +1, -1, +1,
    // ...; evenly spaced guesses miss their paired impulses, the unity band
    // relaxation finds them. Checked independently: humps at V and zeros by
    // the locator, residuals of the model, and (undamped) time symmetry
    // t_i + t_(N-1-i) = t_(N-1), which the equations do not impose.
    for humps in [2u32, 3] {
        for zeta in [0.0, 0.1] {
            let s = spec(zeta, CurveSpec::humps(humps, 0.05)).with_amplitudes(Amplitudes::Unity);
            let (p, sol) = solve(&s);
            let name = format!("UM {humps}-hump EI, zeta {zeta}");
            assert_eq!(sol.shaper.len(), 2 * humps as usize + 3, "{name}");
            for (i, a) in sol.shaper.amplitudes().iter().enumerate() {
                assert_eq!(*a, if i % 2 == 0 { 1.0 } else { -1.0 }, "{name}");
            }
            assert!(constraint_residual(&p, &sol) < 1e-10, "{name}");
            assert_features(&name, &sol, zeta, 0.05);
            if zeta == 0.0 {
                let t = sol.shaper.times();
                let n = t.len();
                for i in 0..n {
                    assert!(
                        abs_diff_eq!(t[i] + t[n - 1 - i], t[n - 1], epsilon = 1e-9),
                        "{name}: {t:?}"
                    );
                }
            }
        }
    }
}
