//! The reference measures of inshape's tune measures against values computed
//! by hand on small cases and against brute-force evaluation in the tests.

use approx::{abs_diff_eq, assert_abs_diff_eq};
use std::f64::consts::PI;

use inshape::__bench::tune::custom::DesignSpectrum;
use inshape::__bench::tune::measures::{
    centroid, max_accel, smoothing, vibration, Clock, MeasureError, ScoredSpectrum, Scorer,
    TARGET_SMOOTHING, TEST_DAMPINGS,
};
use inshape::firmware::klipper::FixedFamily;
use inshape::sensitivity;
use inshape::shaper::Shaper;
use inshape::tune::{Spectrum, TuneError};
use inshape::Error;
use rand::{Rng, SeedableRng};

fn spectrum(f: &[f64], p: &[f64]) -> Spectrum {
    Spectrum {
        frequency_hz: f.to_vec(),
        psd: p.to_vec(),
    }
}

/// A = [0.6, 0.4] at T = [0, 10 ms] on bins 25, 50, 100 Hz with psd 1, 4, 2.
fn two_impulses() -> (Shaper, Spectrum) {
    (
        Shaper::from_parts(&[0.0, 0.01], &[0.6, 0.4]).unwrap(),
        spectrum(&[25.0, 50.0, 100.0], &[1.0, 4.0, 2.0]),
    )
}

#[test]
fn two_impulse_shaper_on_three_bins_matches_the_hand_computation() {
    // By hand: thr = 4 / 20 = 0.2, the unshaped hinge sum 0.8 + 3.8 + 1.8 = 6.4.
    // For two impulses V = sqrt(a^2 + b^2 + 2 a b cos(w_d T)) / (A1 + A2) with
    // a = A1 exp(-z w t_ref), b = A2 exp(-z w (t_ref - T)). Reference clock
    // t_ref = T: at 50 Hz, z = 0.1: w T = pi, a = 0.6 e^{-0.1 pi} = 0.438242,
    // b = 0.4, w_d T = pi sqrt(0.99) = 3.125835, V = 0.038806; at 25 Hz
    // V = 0.652821, at 100 Hz V = 0.720005. Hinge terms (V psd - 0.2)+:
    // 0.452821, 0, 1.240009 -> 1.692830 / 6.4 = 0.264505. Likewise z = 0.075
    // gives 0.299012 (the worst) and z = 0.15 gives 0.233206.
    let (shaper, spec) = two_impulses();
    let s = ScoredSpectrum::new(&spec).unwrap();
    assert_eq!(s.threshold(), 0.2);
    assert_abs_diff_eq!(s.excess(), 6.4, epsilon = 1e-12);
    let v = s.vibration_curve(&shaper, 0.1, Clock::LastImpulse);
    for (got, want) in v
        .iter()
        .zip([0.652820750664, 0.038805805359, 0.720004671106])
    {
        assert!(abs_diff_eq!(*got, want, epsilon = 1e-11), "{got} vs {want}");
    }
    assert_abs_diff_eq!(
        s.remaining_at(&shaper, 0.1, Clock::LastImpulse),
        0.264504702012,
        epsilon = 1e-11
    );
    assert_abs_diff_eq!(
        s.remaining(&shaper, Clock::LastImpulse),
        0.299012310526,
        epsilon = 1e-11
    );
    // Centroid clock: c = 0.4 * 0.01 = 4 ms, so b = A2 exp(+z w 6 ms): at
    // 100 Hz and z = 0.15, a = 0.6 e^{-0.12 pi}, b = 0.4 e^{0.18 pi}, V = 1.115019
    // (above 1: a late impulse counts more than an early one). Worst case
    // z = 0.15: (0.720679 - 0.2) + 0 + (2.230038 - 0.2) = 2.550716 / 6.4 = 0.398549.
    let vc = s.vibration_curve(&shaper, 0.15, Clock::Centroid);
    assert!(
        abs_diff_eq!(vc[2], 1.115018798879, epsilon = 1e-11),
        "{}",
        vc[2]
    );
    assert_abs_diff_eq!(
        s.remaining(&shaper, Clock::Centroid),
        0.398549394757,
        epsilon = 1e-11
    );
}

#[test]
fn smoothing_and_max_accel_match_the_hand_computation() {
    // c = 4 ms, d = (-4 ms, +6 ms). offset_90 = sqrt 2 * 0.4 (5 + 2500 * 0.006)
    // * 0.006 = sqrt 2 * 0.048 = 0.0678823; offset_180 = 2500 (0.6 * 1.6e-5
    // + 0.4 * 3.6e-5) = 0.06; smoothing = 0.0678823. max_accel: offset_180 =
    // 1.2e-5 a reaches 0.12 at a = 10000; offset_90 = 0.0169706 + 1.01823e-5 a
    // at a = 10118.4; the first to reach it wins: 10000.
    let (shaper, _) = two_impulses();
    assert_abs_diff_eq!(centroid(&shaper), 0.004, epsilon = 1e-15);
    let s = smoothing(&shaper, 5000.0, 5.0);
    assert!(abs_diff_eq!(s, 2f64.sqrt() * 0.048, epsilon = 1e-12), "{s}");
    assert_abs_diff_eq!(smoothing(&shaper, 20000.0, 0.0), 0.24, epsilon = 1e-12);
    assert_abs_diff_eq!(max_accel(&shaper, 5.0), 10000.0, epsilon = 1e-8);
}

/// Smoothing is increasing in the acceleration; bisect it like the reference
/// tool does (to 1e-8 mm/s²).
fn bisect_max_accel(shaper: &Shaper, scv: f64) -> f64 {
    let ok = |a: f64| smoothing(shaper, a, scv) <= TARGET_SMOOTHING;
    if !ok(1e-9) {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while ok(hi) {
        lo = hi;
        hi *= 2.0;
    }
    while hi - lo > 1e-8 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn closed_form_max_accel_equals_bisection_for_every_family() {
    for family in FixedFamily::ALL {
        for f in [21.0, 37.4, 80.0, 149.8] {
            let shaper = family.shaper(f, 0.1).unwrap();
            for scv in [0.0, 5.0, 20.0] {
                let exact = max_accel(&shaper, scv);
                let bisected = bisect_max_accel(&shaper, scv);
                assert!(
                    abs_diff_eq!(exact, bisected, epsilon = 1e-6 * exact.max(1.0)),
                    "{family} {f} Hz scv {scv}: {exact} vs {bisected}"
                );
            }
        }
    }
    // A huge square-corner velocity alone exceeds the target: 0.
    let (shaper, _) = two_impulses();
    assert_eq!(max_accel(&shaper, 1e4), 0.0);
    // A single impulse has no smoothing at any acceleration.
    let single = Shaper::from_parts(&[0.0], &[1.0]).unwrap();
    assert_eq!(max_accel(&single, 5.0), f64::INFINITY);
}

fn random_shaper(rng: &mut impl Rng, n: usize, duration: f64) -> Shaper {
    let mut times: Vec<f64> = (0..n).map(|_| rng.random::<f64>() * duration).collect();
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    times[0] = 0.0;
    let amps: Vec<f64> = (0..n).map(|_| 0.05 + rng.random::<f64>()).collect();
    Shaper::from_parts(&times, &amps).unwrap()
}

/// Dense brute force of the hinge-sum ratio with eq. 1 written out.
fn brute_remaining(shaper: &Shaper, spec: &Spectrum, clock: Clock) -> f64 {
    let keep: Vec<usize> = (0..spec.frequency_hz.len())
        .filter(|&k| spec.frequency_hz[k] <= 200.0)
        .collect();
    let max = keep.iter().map(|&k| spec.psd[k]).fold(0.0, f64::max);
    let thr = max / 20.0;
    let t_ref = match clock {
        Clock::LastImpulse => shaper.duration(),
        Clock::Centroid => centroid(shaper),
    };
    let sum: f64 = shaper.amplitudes().iter().sum();
    let mut worst = 0.0f64;
    for z in [0.075f64, 0.1, 0.15] {
        let (mut num, mut den) = (0.0, 0.0);
        for &k in &keep {
            let w = 2.0 * PI * spec.frequency_hz[k];
            let wd = w * (1.0 - z * z).sqrt();
            let (mut re, mut im) = (0.0, 0.0);
            for i in shaper.impulses() {
                let m = i.amplitude * (-z * w * (t_ref - i.time)).exp();
                re += m * (wd * i.time).cos();
                im += m * (wd * i.time).sin();
            }
            let v = (re * re + im * im).sqrt() / sum;
            num += (v * spec.psd[k] - thr).max(0.0);
            den += (spec.psd[k] - thr).max(0.0);
        }
        worst = worst.max(num / den);
    }
    worst
}

#[test]
fn fast_evaluation_matches_brute_force_on_uniform_and_rounded_grids() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(15);
    for trial in 0..20 {
        // 1.5625 Hz bins to 250 Hz (the ones above 200 Hz are ignored), and
        // the same bins rounded to 3 decimals as a CSV may hold them (not
        // evenly spaced: the direct path).
        let rounded = trial % 2 == 1;
        let f: Vec<f64> = (0..161)
            .map(|k| {
                let x = k as f64 * 1.5625;
                if rounded {
                    (x * 1e3).round() / 1e3
                } else {
                    x
                }
            })
            .collect();
        let p: Vec<f64> = f
            .iter()
            .map(|&x| 1.0 / (1.0 + ((x - 47.0) / 4.0).powi(2)) + 0.3 * rng.random::<f64>())
            .collect();
        let spec = spectrum(&f, &p);
        let shaper = random_shaper(&mut rng, 2 + trial % 6, 0.05);
        let scorer = Scorer::new(std::slice::from_ref(&spec)).unwrap();
        for clock in [Clock::LastImpulse, Clock::Centroid] {
            let got = scorer.remaining(&shaper, clock);
            let want = brute_remaining(&shaper, &spec, clock);
            assert!(
                abs_diff_eq!(got, want, epsilon = 1e-12),
                "trial {trial} {clock:?}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn reference_clock_is_eq_1_of_the_sensitivity_module() {
    // The crate's eq. 1 (normalised amplitudes, clock at the last impulse).
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let shaper = random_shaper(&mut rng, 5, 0.04).normalized().unwrap();
    let f: Vec<f64> = (0..129).map(|k| k as f64 * 1.5625).collect();
    let s = ScoredSpectrum::new(&spectrum(&f, &vec![1.0; f.len()])).unwrap();
    for &z in &TEST_DAMPINGS {
        let curve = s.vibration_curve(&shaper, z, Clock::LastImpulse);
        for (k, &fk) in f.iter().enumerate() {
            let want = sensitivity::vibration(&shaper, 2.0 * PI * fk, z);
            assert!(
                abs_diff_eq!(curve[k], want, epsilon = 1e-12),
                "{fk} Hz: {} vs {want}",
                curve[k]
            );
            assert_abs_diff_eq!(
                vibration(&shaper, fk, z, Clock::LastImpulse),
                want,
                epsilon = 1e-14
            );
        }
    }
}

#[test]
fn worst_case_over_datasets_and_bins_above_200_hz_ignored() {
    let (shaper, a) = two_impulses();
    let b = spectrum(&[25.0, 50.0, 100.0, 300.0], &[3.0, 0.5, 1.0, 1e6]);
    let sa = ScoredSpectrum::new(&a).unwrap();
    let sb = ScoredSpectrum::new(&b).unwrap();
    // The 300 Hz bin neither sets the threshold nor is scored.
    assert_eq!(sb.threshold(), 3.0 / 20.0);
    assert_eq!(sb.frequency_hz().len(), 3);
    let both = Scorer::new(&[a, b]).unwrap();
    for clock in [Clock::LastImpulse, Clock::Centroid] {
        let want = sa
            .remaining(&shaper, clock)
            .max(sb.remaining(&shaper, clock));
        assert_eq!(both.remaining(&shaper, clock), want);
    }
}

/// The measurement detail of a scoring error, which is (as an
/// `inshape::Error`) the code `inshape::tune::spectrum`.
fn measure_error(e: impl Into<Error>) -> MeasureError {
    let e = e.into();
    assert_eq!(e.code(), "inshape::tune::spectrum", "{e}");
    match e {
        Error::Tune(TuneError::Measure(m)) => m,
        other => panic!("expected a measurement error, got {other:?}"),
    }
}

#[test]
fn bad_spectra_are_refused() {
    let bad =
        |f: &[f64], p: &[f64]| measure_error(ScoredSpectrum::new(&spectrum(f, p)).unwrap_err());
    assert_eq!(
        bad(&[1.0, 2.0], &[1.0]),
        MeasureError::Length {
            frequencies: 2,
            values: 1
        }
    );
    assert_eq!(
        bad(&[1.0, 1.0], &[1.0, 1.0]),
        MeasureError::Bin { index: 1 }
    );
    assert_eq!(
        bad(&[1.0, 2.0], &[1.0, f64::NAN]),
        MeasureError::Bin { index: 1 }
    );
    assert_eq!(
        bad(&[1.0, 2.0], &[-1.0, 1.0]),
        MeasureError::Bin { index: 0 }
    );
    assert_eq!(bad(&[1.0, 2.0], &[0.0, 0.0]), MeasureError::NoEnergy);
    assert_eq!(bad(&[250.0], &[1.0]), MeasureError::NoEnergy);
    assert_eq!(
        measure_error(Scorer::new(&[]).unwrap_err()),
        MeasureError::NoDatasets
    );
    // The scorer refuses what each dataset refuses, and the design spectrum
    // what the scorer refuses (the same errors for the same input).
    let zero = spectrum(&[1.0, 2.0], &[0.0, 0.0]);
    assert_eq!(
        measure_error(Scorer::new(std::slice::from_ref(&zero)).unwrap_err()),
        MeasureError::NoEnergy
    );
    assert_eq!(
        measure_error(DesignSpectrum::new(&[zero], 0.03).unwrap_err()),
        MeasureError::NoEnergy
    );
    assert_eq!(
        measure_error(DesignSpectrum::new(&[], 0.03).unwrap_err()),
        MeasureError::NoDatasets
    );
}

#[test]
fn a_shaper_with_a_negative_sum_is_not_measured() {
    let scorer = Scorer::new(&[spectrum(&[10.0, 20.0], &[1.0, 2.0])]).unwrap();
    let shaper = Shaper::from_parts(&[0.0, 0.01], &[-1.0, 0.5]).unwrap();
    assert_eq!(
        measure_error(scorer.measure(&shaper).unwrap_err()),
        MeasureError::AmplitudeSum(-0.5)
    );
}
