//! The sensitivity mathematics (`inshape::sensitivity`) against independent
//! references: eq. 1 of Singhose, Porter & Singer written out in real
//! arithmetic here, central differences (Richardson-extrapolated), the
//! convolution theorem, analytic feature locations and bisection.

use std::f64::consts::PI;

use approx::{abs_diff_eq, assert_abs_diff_eq};
use inshape::__bench::ExactModel;
use inshape::__bench::{compile, Condition, Model};
mod common;

use common::eq1;
use inshape::__bench::consts::LIMIT_SLACK;
use inshape::__bench::families;
use inshape::__bench::sensitivity::{residual, scaled_residual, vibration_gradient, Terms};
use inshape::sensitivity::{vibration, Curve};
use inshape::shaper::Shaper;
use inshape::spec::{Amplitudes, AtModel, CurveSpec, Mode, Spec, ZeroSpec};
use num_complex::Complex64;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Relative agreement required between analytic and numerical derivatives.
const RELATIVE: f64 = 1e-6;
/// Random shapers per property.
const SAMPLES: usize = 25;

// ------------------------------------------------------------ references

/// d(V^2)/dw from eq. 1 by the product rule, in real arithmetic.
fn dv2_eq1(times: &[f64], amps: &[f64], w: f64, zeta: f64) -> f64 {
    let tn = times[times.len() - 1];
    let root = (1.0 - zeta * zeta).sqrt();
    let wd = w * root;
    let (mut c, mut s, mut dc, mut ds) = (0.0, 0.0, 0.0, 0.0);
    for (&t, &a) in times.iter().zip(amps) {
        let e = a * (zeta * w * t).exp();
        let (cos, sin) = ((wd * t).cos(), (wd * t).sin());
        c += e * cos;
        s += e * sin;
        dc += e * t * (zeta * cos - root * sin);
        ds += e * t * (zeta * sin + root * cos);
    }
    (-2.0 * zeta * w * tn).exp() * (-2.0 * zeta * tn * (c * c + s * s) + 2.0 * (c * dc + s * ds))
}

/// Central difference of `f` at `x`, Richardson-extrapolated (error O(h^4)).
fn central(f: impl Fn(f64) -> f64, x: f64) -> f64 {
    let h = 1e-4 * x.abs().max(1.0);
    let d = |h: f64| (f(x + h) - f(x - h)) / (2.0 * h);
    (4.0 * d(h / 2.0) - d(h)) / 3.0
}

fn central_complex(f: impl Fn(f64) -> Complex64, x: f64) -> Complex64 {
    Complex64::new(central(|y| f(y).re, x), central(|y| f(y).im, x))
}

fn assert_derivative(analytic: f64, numerical: f64, what: &str) {
    let tol = RELATIVE * analytic.abs().max(1e-3);
    assert!(
        abs_diff_eq!(analytic, numerical, epsilon = tol),
        "{what}: analytic {analytic:.12e}, central difference {numerical:.12e}"
    );
}

fn assert_complex_derivative(analytic: Complex64, numerical: Complex64, what: &str) {
    let tol = RELATIVE * analytic.norm().max(1e-3);
    assert!(
        (analytic - numerical).norm() <= tol,
        "{what}: analytic {analytic:.12e}, central difference {numerical:.12e}"
    );
}

/// A random point: times strictly increasing from 0 (up to 3 periods),
/// amplitudes of either sign, frequency and damping, with V not near a zero
/// (where V has a cusp).
struct Point {
    times: Vec<f64>,
    amps: Vec<f64>,
    w: f64,
    zeta: f64,
}

fn random_point(rng: &mut StdRng) -> Point {
    loop {
        let n = rng.random_range(2..=6);
        let mut times = vec![0.0];
        for _ in 1..n {
            let last = times[times.len() - 1];
            times.push(last + rng.random_range(0.1..0.7));
        }
        let amps: Vec<f64> = (0..n).map(|_| rng.random_range(-0.5..1.0)).collect();
        let w = rng.random_range(2.0..12.0);
        let zeta = rng.random_range(0.0..0.4);
        if eq1(&times, &amps, w, zeta) > 1e-2 {
            return Point {
                times,
                amps,
                w,
                zeta,
            };
        }
    }
}

fn shaper(p: &Point) -> Shaper {
    Shaper::from_parts(&p.times, &p.amps).unwrap()
}

fn with(v: &[f64], i: usize, x: f64) -> Vec<f64> {
    let mut v = v.to_vec();
    v[i] = x;
    v
}

// ------------------------------------------------------ V and its gradient

#[test]
fn vibration_is_eq_1() {
    let mut rng = StdRng::seed_from_u64(1);
    for _ in 0..SAMPLES {
        let p = random_point(&mut rng);
        let s = shaper(&p);
        let v = eq1(&p.times, &p.amps, p.w, p.zeta);
        assert_abs_diff_eq!(vibration(&s, p.w, p.zeta), v, epsilon = 1e-12 * v);
        // R unscaled has modulus exp(zeta w t_n) V.
        let r = residual(&s, p.w, p.zeta).norm();
        let scale = (p.zeta * p.w * s.duration()).exp();
        assert_abs_diff_eq!(r, scale * v, epsilon = 1e-12 * scale * v);
        assert_abs_diff_eq!(
            scaled_residual(&s, p.w, p.zeta).norm(),
            v,
            epsilon = 1e-12 * v
        );
    }
}

#[test]
fn vibration_gradient_matches_central_differences() {
    let mut rng = StdRng::seed_from_u64(2);
    for _ in 0..SAMPLES {
        let p = random_point(&mut rng);
        let g = vibration_gradient(&shaper(&p), p.w, p.zeta);
        assert_abs_diff_eq!(
            g.value,
            eq1(&p.times, &p.amps, p.w, p.zeta),
            epsilon = 1e-12
        );
        assert_derivative(
            g.d_frequency,
            central(|w| eq1(&p.times, &p.amps, w, p.zeta), p.w),
            "dV/dw",
        );
        assert_derivative(
            g.d_damping,
            central(|z| eq1(&p.times, &p.amps, p.w, z), p.zeta),
            "dV/dzeta",
        );
        for i in 0..p.amps.len() {
            assert_derivative(
                g.d_amplitude[i],
                central(
                    |a| eq1(&p.times, &with(&p.amps, i, a), p.w, p.zeta),
                    p.amps[i],
                ),
                &format!("dV/dA_{i}"),
            );
            // t_n is the last impulse's time, so its derivative includes that role.
            assert_derivative(
                g.d_time[i],
                central(
                    |t| eq1(&with(&p.times, i, t), &p.amps, p.w, p.zeta),
                    p.times[i],
                ),
                &format!("dV/dt_{i}"),
            );
        }
    }
}

// ---------------------------------------------------------------- moments

#[test]
fn moments_match_central_differences() {
    let mut rng = StdRng::seed_from_u64(3);
    for _ in 0..SAMPLES {
        let p = random_point(&mut rng);
        let t_ref = p.times[p.times.len() - 1];
        let terms =
            |times: &[f64], t_ref: f64, w: f64, zeta: f64| Terms::new(times, t_ref, w, zeta);
        let base = terms(&p.times, t_ref, p.w, p.zeta);
        // D_0 is the scaled residual of eq. 1 (modulus V).
        let d0 = base.moment(&p.amps, 0);
        assert_abs_diff_eq!(
            d0.norm(),
            eq1(&p.times, &p.amps, p.w, p.zeta),
            epsilon = 1e-12
        );
        for j in 0..=3u32 {
            // D_(j+1) = dD_j/dw.
            assert_complex_derivative(
                base.moment(&p.amps, j + 1),
                central_complex(
                    |w| terms(&p.times, t_ref, w, p.zeta).moment(&p.amps, j),
                    p.w,
                ),
                &format!("D_{} = dD_{j}/dw", j + 1),
            );
            for i in 0..p.amps.len() {
                assert_complex_derivative(
                    base.moment_d_amplitude(i, j),
                    central_complex(|a| base.moment(&with(&p.amps, i, a), j), p.amps[i]),
                    &format!("dD_{j}/dA_{i}"),
                );
                // t_ref is held fixed here; it has its own derivative below.
                assert_complex_derivative(
                    base.moment_d_time(p.amps[i], i, j),
                    central_complex(
                        |t| terms(&with(&p.times, i, t), t_ref, p.w, p.zeta).moment(&p.amps, j),
                        p.times[i],
                    ),
                    &format!("dD_{j}/dt_{i}"),
                );
            }
            assert_complex_derivative(
                base.moment_d_reference_time(&p.amps, j),
                central_complex(
                    |t| terms(&p.times, t, p.w, p.zeta).moment(&p.amps, j),
                    t_ref,
                ),
                &format!("dD_{j}/dt_ref"),
            );
        }
        assert_complex_derivative(
            base.residual_d_damping(&p.amps, &p.times, t_ref),
            central_complex(
                |z| terms(&p.times, t_ref, p.w, z).moment(&p.amps, 0),
                p.zeta,
            ),
            "dQ/dzeta",
        );
    }
}

// ---------------------------------------------------- exact model Jacobian

fn model(spec: Spec) -> ExactModel {
    spec.validate().unwrap();
    match compile(&spec).unwrap() {
        Model::Exact(p) => p.model,
        other => panic!("expected one exact model, got {other:?}"),
    }
}

/// The Jacobian of several curve forms against central differences of the
/// residual, at the compiler's first seed moved off any symmetric point.
#[test]
fn exact_model_jacobian_matches_central_differences() {
    let specs = [
        (
            "EI",
            Spec::new(Mode::new(50.0, 0.05)).with_curve(CurveSpec::humps(1, 0.05)),
        ),
        (
            "two-hump",
            Spec::new(Mode::new(50.0, 0.1)).with_curve(CurveSpec::humps(2, 0.05)),
        ),
        (
            "three-hump",
            Spec::new(Mode::new(50.0, 0.2)).with_curve(CurveSpec::humps(3, 0.03)),
        ),
        (
            "skewed 2/1 zero",
            Spec::new(Mode::new(50.0, 0.05)).with_curve(CurveSpec::skewed(
                2,
                1,
                AtModel::Zero,
                0.05,
            )),
        ),
        (
            "skewed 1/0 hump",
            Spec::new(Mode::new(50.0, 0.1)).with_curve(CurveSpec::skewed(
                1,
                0,
                AtModel::Hump,
                0.05,
            )),
        ),
        (
            "ZVDD",
            Spec::new(Mode::new(50.0, 0.1)).with_curve(CurveSpec::derivatives(2)),
        ),
        (
            "EI + zero",
            Spec::new(Mode::new(50.0, 0.05)).with_curve(
                CurveSpec::humps(1, 0.05).with_zero(ZeroSpec::ratio(2.7).with_damping(0.02)),
            ),
        ),
        (
            "UM-ZVD",
            Spec::new(Mode::new(50.0, 0.1))
                .with_amplitudes(Amplitudes::Unity)
                .with_curve(CurveSpec::derivatives(1)),
        ),
    ];
    let mut rng = StdRng::seed_from_u64(4);
    for (name, spec) in specs {
        let spec_problem = match compile(&spec).unwrap() {
            Model::Exact(p) => p,
            other => panic!("{other:?}"),
        };
        let m = model(spec);
        assert!(m.is_square(), "{name}");
        let mut x = spec_problem.seeds[0].x.clone();
        for v in &mut x {
            *v += rng.random_range(-0.02..0.02);
        }
        let jac = m.jacobian(&x);
        assert_eq!(jac.len(), m.equations(), "{name}");
        for (k, &xk) in x.iter().enumerate() {
            let fd: Vec<f64> = (0..m.equations())
                .map(|row| central(|v| m.residual(&with(&x, k, v))[row], xk))
                .collect();
            for (row, &d) in fd.iter().enumerate() {
                assert_derivative(jac[row][k], d, &format!("{name}: J[{row}][{k}]"));
            }
        }
    }
}

/// The residual of zeros that share a point (a zero and its derivative
/// at the model's damping) and of a zero at another damping, row by row
/// against eq. 1: `|D_0| = V` and `2 Re(conj(D_0) D_1) = d(V^2)/dw` at
/// each condition's own damping.
#[test]
fn exact_model_residual_of_zeros_is_eq_1_at_each_damping() {
    let spec = Spec::new(Mode::new(50.0, 0.05))
        .with_curve(CurveSpec::derivatives(1).with_zero(ZeroSpec::ratio(1.0).with_damping(0.15)));
    let seed = match compile(&spec).unwrap() {
        Model::Exact(p) => p.seeds[0].x.clone(),
        other => panic!("{other:?}"),
    };
    let m = model(spec);
    let mut rng = StdRng::seed_from_u64(7);
    let x: Vec<f64> = seed
        .iter()
        .map(|v| v + rng.random_range(-0.02..0.02))
        .collect();
    let p = m.unpack(&x);
    let f = m.residual(&x);
    let (mut row, mut dampings) = (0, Vec::new());
    let mut d0 = Complex64::new(0.0, 0.0);
    for c in &m.conditions {
        if let Condition::Zero { at, damping, order } = *c {
            let w = 2.0 * PI * m.ratio_of(at, &p);
            let d = Complex64::new(f[row], f[row + 1]);
            if order == 0 {
                let v = eq1(&p.times, &p.amplitudes, w, damping);
                assert_abs_diff_eq!(d.norm(), v, epsilon = 1e-12);
                d0 = d;
            } else {
                let dv2 = dv2_eq1(&p.times, &p.amplitudes, w, damping);
                assert_abs_diff_eq!(2.0 * (d0.conj() * d).re, dv2, epsilon = 1e-10);
            }
            dampings.push((damping, order));
        }
        row += c.equations();
    }
    assert_eq!(dampings, [(0.05, 0), (0.05, 1), (0.15, 0)]);
}

// ------------------------------------------------------------ convolution

#[test]
fn convolution_multiplies_residuals() {
    let mut rng = StdRng::seed_from_u64(5);
    for _ in 0..SAMPLES {
        let (p, q) = (random_point(&mut rng), random_point(&mut rng));
        let (a, b) = (shaper(&p), shaper(&q));
        let c = a.convolve(&b);
        assert_abs_diff_eq!(c.duration() - a.duration(), b.duration(), epsilon = 1e-12);
        for _ in 0..4 {
            let w = rng.random_range(0.5..15.0);
            let zeta = rng.random_range(0.0..0.5);
            // Unscaled R multiplies exactly; so does Q, because the convolved
            // shaper's last impulse is at t_n(a) + t_n(b).
            let (ra, rb, rc) = (
                residual(&a, w, zeta),
                residual(&b, w, zeta),
                residual(&c, w, zeta),
            );
            assert!((rc - ra * rb).norm() <= 1e-12 * (ra * rb).norm().max(1.0));
            let (qa, qb, qc) = (
                scaled_residual(&a, w, zeta),
                scaled_residual(&b, w, zeta),
                scaled_residual(&c, w, zeta),
            );
            assert!((qc - qa * qb).norm() <= 1e-12);
            let v = vibration(&c, w, zeta);
            assert_abs_diff_eq!(
                v,
                vibration(&a, w, zeta) * vibration(&b, w, zeta),
                epsilon = 1e-12
            );
        }
    }
}

#[test]
fn zv_convolved_with_itself_is_zvd() {
    // (1 + K z)^2 = 1 + 2K z + K^2 z^2: coincident impulses must merge.
    for zeta in [0.0, 0.1, 0.3] {
        let zv = families::zv(zeta).unwrap();
        let c = zv.convolve(&zv);
        let zvd = families::zvd(zeta).unwrap();
        assert_eq!(c.len(), 3);
        for (x, e) in c.impulses().iter().zip(zvd.impulses()) {
            assert_abs_diff_eq!(x.time, e.time, epsilon = 1e-14);
            assert_abs_diff_eq!(x.amplitude, e.amplitude, epsilon = 1e-14);
        }
    }
}

// ------------------------------------------------------ feature location

/// Bisection on d(V^2)/dr from eq. 1 (real arithmetic) to the last bit.
fn bisect_stationary(times: &[f64], amps: &[f64], zeta: f64, mut lo: f64, mut hi: f64) -> f64 {
    let f = |r: f64| dv2_eq1(times, amps, 2.0 * PI * r, zeta);
    let flo = f(lo);
    assert!(
        flo * f(hi) <= 0.0,
        "no sign change of d(V^2)/dr in [{lo}, {hi}]"
    );
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if (f(mid) > 0.0) == (flo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn humps_and_dips_refined_to_1e_12() {
    let mut rng = StdRng::seed_from_u64(6);
    let mut checked = 0;
    for _ in 0..SAMPLES {
        let p = random_point(&mut rng);
        let curve = Curve::new(&shaper(&p), 2.0 * PI, p.zeta);
        for e in curve.extrema(0.2, 3.0) {
            let r = bisect_stationary(&p.times, &p.amps, p.zeta, e.ratio - 1e-4, e.ratio + 1e-4);
            assert!(
                abs_diff_eq!(e.ratio, r, epsilon = 1e-12),
                "{:?} at {} vs bisection {r}",
                e.kind,
                e.ratio
            );
            checked += 1;
        }
    }
    assert!(checked > 2 * SAMPLES, "only {checked} extrema checked");
}

#[test]
fn zeros_located_where_the_closed_forms_put_them() {
    // EI, eq. 3: (1+V)/2 cos(pi r) + (1-V)/2 = 0.
    let limit = 0.05;
    let ei = families::ei(limit).unwrap();
    let c = -(1.0 - limit) / (1.0 + limit);
    let dips = Curve::new(&ei, 2.0 * PI, 0.0).dips(0.1, 1.9);
    let expected = [c.acos() / PI, 2.0 - c.acos() / PI];
    assert_eq!(dips.len(), 2);
    for (d, e) in dips.iter().zip(expected) {
        assert!(
            abs_diff_eq!(d.ratio, e, epsilon = 1e-12),
            "{} vs {e}",
            d.ratio
        );
        assert!(d.value < 1e-12);
    }
    // Damped ZV: a simple zero exactly at the model frequency.
    for zeta in [0.05, 0.2, 0.5] {
        let zv = families::zv(zeta).unwrap();
        let dips = Curve::new(&zv, 2.0 * PI, zeta).dips(0.5, 1.5);
        assert_eq!(dips.len(), 1, "{dips:?}");
        assert!(
            abs_diff_eq!(dips[0].ratio, 1.0, epsilon = 1e-12),
            "{}",
            dips[0].ratio
        );
        assert!(dips[0].value < 1e-12);
    }
    // Damped ZVD: a double zero, V ~ (r - 1)^2, which stays at rounding level
    // within about sqrt(1e-16) = 1e-8 of the zero: no method can place it to
    // 1e-12 in double precision (measured offsets up to 3.4e-9). V there is
    // still zero to rounding.
    for zeta in [0.05, 0.2, 0.5] {
        let zvd = families::zvd(zeta).unwrap();
        let dips = Curve::new(&zvd, 2.0 * PI, zeta).dips(0.5, 1.5);
        assert_eq!(dips.len(), 1, "{dips:?}");
        assert!(
            abs_diff_eq!(dips[0].ratio, 1.0, epsilon = 1e-7),
            "{}",
            dips[0].ratio
        );
        assert!(dips[0].value < 1e-15);
    }
}

// ---------------------------------------------------------- insensitivity

#[test]
fn insensitivity_edges_undamped_closed_forms() {
    let limit = 0.05;
    let threshold = limit * (1.0 + LIMIT_SLACK);
    // ZV: V = |cos(pi r / 2)|.
    let zv = Curve::new(&families::zv(0.0).unwrap(), 2.0 * PI, 0.0).insensitivity(limit);
    let low = 2.0 / PI * threshold.acos();
    assert!(
        abs_diff_eq!(zv.low, low, epsilon = 1e-12)
            && abs_diff_eq!(zv.high, 2.0 - low, epsilon = 1e-12),
        "{zv:?}"
    );
    // EI: V = |(1+V)/2 cos(pi r) + (1-V)/2|, edges beyond the zeros where it is +threshold.
    let ei = Curve::new(&families::ei(limit).unwrap(), 2.0 * PI, 0.0).insensitivity(limit);
    let c = (2.0 * threshold - (1.0 - limit)) / (1.0 + limit);
    let low = c.acos() / PI;
    assert!(
        abs_diff_eq!(ei.low, low, epsilon = 1e-12)
            && abs_diff_eq!(ei.high, 2.0 - low, epsilon = 1e-12),
        "{ei:?}"
    );
}

/// Walks from ratio 1 with `v_eq1` in steps of 1e-3 and bisects the first
/// crossing of `threshold`.
fn edge_by_bisection(s: &Shaper, zeta: f64, threshold: f64, direction: f64) -> f64 {
    let (t, a) = (s.times(), s.amplitudes());
    let excess = |r: f64| eq1(&t, &a, 2.0 * PI * r, zeta) - threshold;
    let mut inside = 1.0;
    let mut outside = loop {
        let next = inside + direction * 1e-3;
        if excess(next) > 0.0 {
            break next;
        }
        inside = next;
    };
    for _ in 0..200 {
        let mid = 0.5 * (inside + outside);
        if mid == inside || mid == outside {
            break;
        }
        if excess(mid) > 0.0 {
            outside = mid;
        } else {
            inside = mid;
        }
    }
    0.5 * (inside + outside)
}

#[test]
fn insensitivity_edges_damped_by_root_refinement() {
    let limit = 0.05;
    for (name, s, zeta) in [
        ("ZVD", families::zvd(0.1).unwrap(), 0.1),
        ("ZVDD", families::zvdd(0.3).unwrap(), 0.3),
        ("MZV", families::mzv(0.05).unwrap(), 0.05),
    ] {
        let i = Curve::new(&s, 2.0 * PI, zeta).insensitivity(limit);
        let low = edge_by_bisection(&s, zeta, limit * (1.0 + LIMIT_SLACK), -1.0);
        let high = edge_by_bisection(&s, zeta, limit * (1.0 + LIMIT_SLACK), 1.0);
        assert!(
            abs_diff_eq!(i.low, low, epsilon = 1e-12),
            "{name}: low {} vs {low}",
            i.low
        );
        assert!(
            abs_diff_eq!(i.high, high, epsilon = 1e-12),
            "{name}: high {} vs {high}",
            i.high
        );
        // The edge is where V crosses the threshold, not a grid point near it.
        let v = eq1(&s.times(), &s.amplitudes(), 2.0 * PI * i.high, zeta);
        assert!(
            abs_diff_eq!(v, limit * (1.0 + LIMIT_SLACK), epsilon = 1e-13),
            "{name}: V at the edge {v}"
        );
    }
}
