//! The branch search against independent references: a seeded multistart
//! on the same equations, written here directly from eq. 1 (its own
//! residuals, finite-difference Levenberg-Marquardt, acceptance by dense
//! evaluation), convolution constructions, and for the rows past a fold the
//! issue's published figure with an independent check of the solution. Rows are the table of
//! issue 11 (whose SciPy multistarts found the durations quoted in the
//! comments) and the two folds of the n-hump EI family.

mod common;

use std::f64::consts::PI;

use approx::{abs_diff_eq, assert_abs_diff_eq};
use common::eq1;
use inshape::spec::{AtModel, CurveSpec, Mode, Spec, ZeroSpec};
use inshape::{design, Design};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A curve feature of the reference system, ascending in frequency.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Zero,
    Hump,
}

/// The square system of a spec, built independently of the crate's compiler:
/// unit amplitude sum, a zero or hump per feature (one pinned at ratio 1),
/// and the extra zeros.
struct Reference {
    impulses: usize,
    damping: f64,
    limit: f64,
    features: Vec<Kind>,
    pinned: usize,
    extra: Vec<(f64, f64)>,
}

/// Eq. 1 with the exponential referred to time 0: R(w) = sum A_i e^{s t_i},
/// s = w (zeta + i sqrt(1 - zeta^2)); V = e^{-zeta w t_n} |R|.
fn residual(times: &[f64], amps: &[f64], ratio: f64, zeta: f64) -> (Complex64, Complex64) {
    let w = 2.0 * PI * ratio;
    let s = Complex64::new(zeta, (1.0 - zeta * zeta).sqrt()) * w;
    let dir = s / w;
    let tn = *times.last().unwrap();
    let mut r = Complex64::new(0.0, 0.0);
    let mut dr = Complex64::new(0.0, 0.0);
    for (&t, &a) in times.iter().zip(amps) {
        // Scaled by e^{-zeta w t_n} so that |r| = V.
        let e = (s * t - zeta * w * tn).exp() * a;
        r += e;
        // d/dw of e^{s t - zeta w t_n}.
        dr += e * (dir * t - zeta * tn);
    }
    (r, dr)
}

/// V at `ratio` (times in periods), by the shared eq. 1.
fn vibration(times: &[f64], amps: &[f64], ratio: f64, zeta: f64) -> f64 {
    eq1(times, amps, 2.0 * PI * ratio, zeta)
}

impl Reference {
    fn unknowns(&self) -> usize {
        2 * self.impulses - 1 + self.features.len() - 1
    }

    /// Amplitudes, time steps and feature gaps enter squared, so every point
    /// is a positive shaper with ordered times and features (what makes
    /// random starts land on acceptable solutions, as bounds do in SciPy).
    fn unpack(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.impulses;
        let amps: Vec<f64> = x[..n].iter().map(|u| u * u).collect();
        let mut times = vec![0.0];
        for g in &x[n..2 * n - 1] {
            times.push(times.last().unwrap() + g * g);
        }
        let gaps = &x[2 * n - 1..];
        let (below, above) = gaps.split_at(self.pinned);
        let mut ratios = vec![1.0];
        for g in below {
            ratios.insert(0, ratios[0] - g * g);
        }
        for g in above {
            ratios.push(ratios.last().unwrap() + g * g);
        }
        (times, amps, ratios)
    }

    /// The inverse of [`Reference::unpack`] for a start point.
    fn pack(&self, times: &[f64], amps: &[f64], ratios: &[f64]) -> Vec<f64> {
        let mut x: Vec<f64> = amps.iter().map(|a| a.sqrt()).collect();
        x.extend(times.windows(2).map(|w| (w[1] - w[0]).sqrt()));
        let p = self.pinned;
        x.extend((0..p).map(|j| (ratios[p - j] - ratios[p - j - 1]).sqrt()));
        x.extend(ratios[p..].windows(2).map(|w| (w[1] - w[0]).sqrt()));
        x
    }

    fn equations(&self, x: &[f64]) -> Vec<f64> {
        let (t, a, ratios) = self.unpack(x);
        let mut f = vec![a.iter().sum::<f64>() - 1.0];
        for (kind, &r) in self.features.iter().zip(&ratios) {
            let (q, dq) = residual(&t, &a, r, self.damping);
            match kind {
                Kind::Zero => f.extend([q.re, q.im]),
                Kind::Hump => f.extend([
                    (q.norm_sqr() - self.limit * self.limit) / self.limit,
                    (q.conj() * dq).re / self.limit,
                ]),
            }
        }
        for &(r, z) in &self.extra {
            let (q, _) = residual(&t, &a, r, z);
            f.extend([q.re, q.im]);
        }
        f
    }

    /// Levenberg-Marquardt with a central-difference Jacobian.
    fn solve(&self, mut x: Vec<f64>) -> Option<Vec<f64>> {
        let n = x.len();
        let mut lambda = 1e-3;
        let mut f = self.equations(&x);
        let norm = |v: &[f64]| v.iter().map(|e| e * e).sum::<f64>();
        for _ in 0..200 {
            if f.iter().all(|e| e.abs() < 1e-11) {
                return Some(x);
            }
            let mut j = DMatrix::zeros(n, n);
            for c in 0..n {
                let h = 1e-7 * x[c].abs().max(1.0);
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[c] += h;
                xm[c] -= h;
                let (fp, fm) = (self.equations(&xp), self.equations(&xm));
                for r in 0..n {
                    j[(r, c)] = (fp[r] - fm[r]) / (2.0 * h);
                }
            }
            let fv = DVector::from_column_slice(&f);
            let jt = j.transpose();
            loop {
                let mut m = &jt * &j;
                for d in 0..n {
                    m[(d, d)] *= 1.0 + lambda;
                    m[(d, d)] += 1e-14;
                }
                let step = m.lu().solve(&(-(&jt * &fv)))?;
                let trial: Vec<f64> = x.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
                let ft = self.equations(&trial);
                if ft.iter().all(|e| e.is_finite()) && norm(&ft) < norm(&f) {
                    x = trial;
                    f = ft;
                    lambda = (lambda / 3.0).max(1e-12);
                    break;
                }
                lambda *= 4.0;
                if lambda > 1e8 {
                    return None;
                }
            }
        }
        None
    }

    /// Whether a solution is a shaper the spec accepts: ordered times and
    /// features, positive amplitudes, humps that are maxima, and V within
    /// the limit between the outermost zeros (dense evaluation).
    fn accepts(&self, x: &[f64]) -> bool {
        let (t, a, ratios) = self.unpack(x);
        let increasing = |v: &[f64]| v.windows(2).all(|w| w[1] > w[0] + 1e-9);
        if !increasing(&t) || !increasing(&ratios) || ratios[0] <= 0.0 {
            return false;
        }
        if a.iter().any(|&v| v < -1e-12) {
            return false;
        }
        let v = |r: f64| vibration(&t, &a, r, self.damping);
        for (kind, &r) in self.features.iter().zip(&ratios) {
            if *kind == Kind::Hump && (v(r - 1e-3) > v(r) || v(r + 1e-3) > v(r)) {
                return false;
            }
        }
        let (lo, hi) = (ratios[0], *ratios.last().unwrap());
        (0..=4000).all(|k| v(lo + (hi - lo) * k as f64 / 4000.0) <= self.limit + 1e-7)
    }

    /// The shortest accepted solution from `starts` random starts: times
    /// sorted uniform over a random duration, random positive amplitudes,
    /// features spread evenly over a notch that narrows as the duration grows.
    fn multistart(&self, starts: usize, durations: (f64, f64), seed: u64) -> Option<f64> {
        let mut rng = StdRng::seed_from_u64(seed);
        let n = self.impulses;
        let mut best: Option<f64> = None;
        for _ in 0..starts {
            let d = rng.random_range(durations.0..durations.1);
            // Half the starts uniform, half evenly spaced with jitter.
            let mut t: Vec<f64> = if rng.random_bool(0.5) {
                (1..n).map(|_| rng.random_range(0.0..d)).collect()
            } else {
                let h = d / (n - 1) as f64;
                (1..n)
                    .map(|k| (k as f64 + rng.random_range(-0.3..0.3)) * h)
                    .collect()
            };
            t.sort_by(f64::total_cmp);
            *t.last_mut().unwrap() = d;
            let mut a: Vec<f64> = (0..n).map(|_| rng.random_range(0.2..1.0)).collect();
            let sum: f64 = a.iter().sum();
            a.iter_mut().for_each(|v| *v /= sum);
            // Features evenly spread over a notch, or geometrically with
            // separate widths below and above (a zero far out, as past a fold).
            let m = self.features.len();
            let half = rng.random_range(0.2..0.6);
            let (below, above) = (rng.random_range(0.1..0.4), rng.random_range(0.1..0.7));
            let geometric = rng.random_bool(0.5);
            let ratios: Vec<f64> = (0..m)
                .map(|j| {
                    let k = j as f64 - self.pinned as f64;
                    match (geometric, k < 0.0) {
                        (false, _) => 1.0 + 2.0 * half * k / (m as f64 - 1.0),
                        (true, true) => (below * k).exp(),
                        (true, false) => (above * k).exp(),
                    }
                })
                .collect();
            if ratios[0] <= 0.05 {
                continue;
            }
            let mut times = vec![0.0];
            times.extend(t);
            let x = self.pack(&times, &a, &ratios);
            assert_eq!(x.len(), self.unknowns());
            if let Some(sol) = self.solve(x).filter(|s| self.accepts(s)) {
                let dur = self.unpack(&sol).0.last().copied().unwrap();
                best = Some(best.map_or(dur, |b: f64| b.min(dur)));
            }
        }
        best
    }
}

/// Checks that `d` solves the reference's own equations (at its impulses
/// and the features its certificate reports) and passes its acceptance.
fn verify(reference: &Reference, d: &Design) {
    let p = d.shaper_in_periods();
    let mut ratios: Vec<f64> = d
        .certificate
        .humps
        .iter()
        .chain(&d.certificate.zeros)
        .map(|f| f.ratio)
        .collect();
    ratios.sort_by(f64::total_cmp);
    assert_eq!(ratios.len(), reference.features.len());
    let x = reference.pack(&p.times(), &p.amplitudes(), &ratios);
    let (t, a, r) = reference.unpack(&x);
    assert!(t
        .iter()
        .zip(p.times())
        .all(|(u, v)| abs_diff_eq!(*u, v, epsilon = 1e-12)));
    assert!(a
        .iter()
        .zip(p.amplitudes())
        .all(|(u, v)| abs_diff_eq!(*u, v, epsilon = 1e-12)));
    assert!(r
        .iter()
        .zip(&ratios)
        .all(|(u, v)| abs_diff_eq!(u, v, epsilon = 1e-12)));
    let worst = reference
        .equations(&x)
        .iter()
        .fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(worst < 1e-7, "reference equations: residual {worst:e}");
    assert!(
        reference.accepts(&x),
        "rejected by the reference's own checks"
    );
}

/// The n-hump curve: zeros and humps alternating, n humps.
fn symmetric(humps: usize) -> (Vec<Kind>, usize) {
    let features = (0..2 * humps + 1)
        .map(|j| if j % 2 == 0 { Kind::Zero } else { Kind::Hump })
        .collect();
    (features, humps)
}

fn duration_periods(d: &Design) -> f64 {
    d.shaper_in_periods().duration()
}

/// One row: inshape's design is certified and at most 1 % longer than the
/// independent multistart's shortest solution, which reproduces the issue's
/// reference to 1 %.
fn check_row(spec: &Spec, reference: &Reference, starts: usize, span: (f64, f64), issue: f64) {
    let d = design(spec).expect("a certified design where a reference exists");
    assert!(d.certificate.passed);
    let ours = duration_periods(&d);
    let best = reference
        .multistart(starts, span, 11)
        .expect("the reference multistart finds a solution");
    assert!(
        best <= issue * 1.01,
        "reference multistart found {best}, the issue's {issue}"
    );
    assert!(
        ours <= best * 1.01,
        "inshape {ours} vs independent multistart {best}"
    );
    verify(reference, &d);
}

/// A row past a fold: inshape's design solves the reference's equations,
/// passes its acceptance, and is at most 1 % longer than the published
/// multistart's solution. (Random starts rarely reach these branches: the
/// fold leaves local minima of the residual everywhere, so the reference
/// here is the issue's figure and the independent check of the solution.)
fn check_fold(spec: &Spec, reference: &Reference, published: f64) {
    let d = design(spec).expect("a certified design past the fold");
    assert!(d.certificate.passed);
    verify(reference, &d);
    let ours = duration_periods(&d);
    assert!(
        ours <= published * 1.01,
        "inshape {ours} vs published {published}"
    );
}

fn two_hump(zeta: f64, extra: Vec<(f64, f64)>) -> Reference {
    let (features, pinned) = symmetric(2);
    Reference {
        impulses: 4 + extra.len(),
        damping: zeta,
        limit: 0.05,
        features,
        pinned,
        extra,
    }
}

#[test]
fn two_hump_ei_with_a_zero_at_2_7() {
    // Issue 11: 1.918 T before; a SciPy multistart found 1.506 T. The
    // two-hump EI (eq. 16, 1.5 T) convolved with a ZV for 2.7 is 1.5 + 1/5.4 T.
    let spec = Spec::new(Mode::new(1.0, 0.0))
        .with_curve(CurveSpec::humps(2, 0.05).with_zero(ZeroSpec::ratio(2.7)));
    let reference = two_hump(0.0, vec![(2.7, 0.0)]);
    check_row(&spec, &reference, 400, (1.2, 2.4), 1.506);
    let d = design(&spec).unwrap();
    assert!(duration_periods(&d) < 1.5 + 1.0 / 5.4);
}

#[test]
fn two_hump_ei_damped_with_a_lightly_damped_zero_at_3() {
    // Issue 11 (the shipped specs/second-mode-zero.toml): 1.663 T before,
    // 1.494 T found by a multistart.
    let spec = Spec::new(Mode::new(1.0, 0.05))
        .with_curve(CurveSpec::humps(2, 0.05).with_zero(ZeroSpec::ratio(3.0).with_damping(0.02)));
    let reference = two_hump(0.05, vec![(3.0, 0.02)]);
    check_row(&spec, &reference, 400, (1.2, 2.4), 1.494);
}

#[test]
fn two_hump_ei_with_zeros_at_2_5_and_4() {
    // Issue 11: 1.6245 T before, 1.604 T found by a multistart; the
    // convolution with ZVs for both zeros is 1.5 + 1/5 + 1/8 T.
    let spec = Spec::new(Mode::new(1.0, 0.0)).with_curve(
        CurveSpec::humps(2, 0.05)
            .with_zero(ZeroSpec::ratio(2.5))
            .with_zero(ZeroSpec::ratio(4.0)),
    );
    let reference = two_hump(0.0, vec![(2.5, 0.0), (4.0, 0.0)]);
    check_row(&spec, &reference, 400, (1.2, 2.4), 1.604);
    assert!(duration_periods(&design(&spec).unwrap()) < 1.5 + 0.2 + 0.125);
}

#[test]
fn skewed_ei_with_a_zero_at_3() {
    // Issue 11: two humps below, one above, a zero at the model frequency,
    // damping 0.05, a zero at 3: 2.436 T before, 2.352 T found by a multistart.
    let spec = Spec::new(Mode::new(1.0, 0.05))
        .with_curve(CurveSpec::skewed(2, 1, AtModel::Zero, 0.05).with_zero(ZeroSpec::ratio(3.0)));
    let (features, _) = symmetric(3);
    let reference = Reference {
        impulses: 6,
        damping: 0.05,
        limit: 0.05,
        features,
        pinned: 4,
        extra: vec![(3.0, 0.05)],
    };
    check_row(&spec, &reference, 400, (1.8, 3.4), 2.352);
}

#[test]
fn three_hump_ei_damped_with_a_zero_at_2_7() {
    // Issue 11: refused before (no_acceptable_solution); a multistart found
    // 17 certified solutions, the shortest 1.990 T.
    let spec = Spec::new(Mode::new(1.0, 0.05))
        .with_curve(CurveSpec::humps(3, 0.05).with_zero(ZeroSpec::ratio(2.7)));
    let (features, pinned) = symmetric(3);
    let reference = Reference {
        impulses: 6,
        damping: 0.05,
        limit: 0.05,
        features,
        pinned,
        extra: vec![(2.7, 0.05)],
    };
    check_row(&spec, &reference, 400, (1.6, 3.0), 1.990);
}

#[test]
fn five_hump_ei_past_the_fold_at_damping_0_18() {
    // Issue 11: the family continued from the undamped Dolph-Chebyshev form
    // folds near damping 0.1744; a multistart found a certified 3.017 T
    // solution at 0.18.
    let spec = Spec::new(Mode::new(1.0, 0.18)).with_curve(CurveSpec::humps(5, 0.05));
    let (features, pinned) = symmetric(5);
    let reference = Reference {
        impulses: 7,
        damping: 0.18,
        limit: 0.05,
        features,
        pinned,
        extra: Vec::new(),
    };
    check_fold(&spec, &reference, 3.017);
}

#[test]
fn four_hump_ei_past_the_fold_at_damping_0_23() {
    // Issue 11: folds near damping 0.2185; a multistart found 2.515 T at 0.23.
    let spec = Spec::new(Mode::new(1.0, 0.23)).with_curve(CurveSpec::humps(4, 0.05));
    let (features, pinned) = symmetric(4);
    let reference = Reference {
        impulses: 6,
        damping: 0.23,
        limit: 0.05,
        features,
        pinned,
        extra: Vec::new(),
    };
    check_fold(&spec, &reference, 2.515);
}

#[test]
fn branches_are_distinct_certified_and_sorted() {
    // The 2.7 row has several branches (the issue: 1.506 T with a close
    // pair and I(5 %) = 0.725, 1.918 T with 0.956): all certified over their
    // own zeros, shortest first, the design's among them.
    let spec = Spec::new(Mode::new(1.0, 0.0))
        .with_curve(CurveSpec::humps(2, 0.05).with_zero(ZeroSpec::ratio(2.7)));
    let branches = inshape::branches::branches(&spec, &Default::default()).unwrap();
    assert!(branches.len() >= 2, "{} branches", branches.len());
    for w in branches.windows(2) {
        assert!(w[0].design.duration() < w[1].design.duration() - 1e-9);
    }
    for b in &branches {
        assert!(b.design.certificate.passed);
        let t = b.design.shaper.times();
        let a = b.design.shaper.amplitudes();
        assert!(residual(&t, &a, 2.7, 0.0).0.norm() < 1e-9);
        assert_eq!(
            b.min_amplitude,
            a.iter().copied().fold(f64::INFINITY, f64::min)
        );
        // The curve region is the branch's own: its outermost zeros are zeros.
        let region = b.design.certificate.curve[0].region;
        for r in region {
            assert!(vibration(&t, &a, r, 0.0) < 1e-9);
        }
    }
    let d = design(&spec).unwrap();
    assert_abs_diff_eq!(branches[0].design.duration(), d.duration(), epsilon = 1e-12);
    // The longer, evenly spaced branch is the more insensitive one.
    let widest = branches
        .iter()
        .max_by(|a, b| a.insensitivity.total_cmp(&b.insensitivity))
        .unwrap();
    assert!(widest.insensitivity > branches[0].insensitivity + 0.1);
}

#[test]
fn prefer_insensitivity_picks_the_widest_certified_branch() {
    // `[objective] prefer = "insensitivity"`: of the certified branches of
    // specs/second-mode-zero.toml the one with the widest I(5 %), which the
    // branch list also shows; the default picks the shortest.
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/second-mode-zero.toml"),
    )
    .unwrap();
    let shortest = inshape::spec::parse(&text, "second-mode-zero.toml").unwrap();
    let widest = inshape::spec::parse(
        &format!("{text}\n[objective]\nprefer = \"insensitivity\"\n"),
        "second-mode-zero.toml",
    )
    .unwrap();
    assert_eq!(widest.prefer(), inshape::spec::Prefer::Insensitivity);
    let branches = inshape::branches::branches(&shortest, &Default::default()).unwrap();
    let best = branches
        .iter()
        .map(|b| b.insensitivity)
        .fold(f64::MIN, f64::max);
    let d = design(&widest).unwrap();
    assert!(d.certificate.passed);
    assert_eq!(d.certificate.insensitivity.width, best);
    // Measured independently on the curve: V <= 5 % + 1e-9 across the
    // reported interval, and above it just outside.
    let p = d.shaper_in_periods();
    let (t, a) = (p.times(), p.amplitudes());
    let ins = d.certificate.insensitivity;
    for k in 0..=2000 {
        let r = ins.low + (ins.high - ins.low) * k as f64 / 2000.0;
        assert!(vibration(&t, &a, r, 0.05) <= 0.05 + 1e-9);
    }
    assert!(vibration(&t, &a, ins.low - 1e-3, 0.05) > 0.05);
    assert!(vibration(&t, &a, ins.high + 1e-3, 0.05) > 0.05);
    let short = design(&shortest).unwrap();
    assert!(short.duration() < d.duration());
    assert!(short.certificate.insensitivity.width < best);
}

#[test]
fn the_shortest_branch_search_skips_seeds_that_cannot_win() {
    // The default design skips the structured seeds longer than its
    // shortest certified branch so far by 20 % and stops solving base seeds
    // longer by 2 %; the census (`branches`) solves them all. Both give the
    // same shortest certified branch, impulse for impulse; here the design
    // solves 21 of 36, 21 of 36 and 78 of 109 seeds.
    let specs = common::zero_rows::specs();
    for spec in &specs {
        let census = inshape::branches::branches(spec, &Default::default()).unwrap();
        let d = design(spec).unwrap();
        assert!(d.certificate.passed);
        assert_eq!(d.shaper, census[0].design.shaper);
        let (pruned, all) = (
            d.report.unwrap().seeds_tried,
            census[0].design.report.unwrap().seeds_tried,
        );
        assert!(pruned < all, "{pruned} seeds against {all}");
    }
}
