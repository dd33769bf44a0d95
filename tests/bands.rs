//! Tolerance-band synthesis (issue 4): the positive-shaper frontier of the
//! paper's shapers, certification of every band shaper by an independent
//! dense evaluation of eq. 1, minimax peak, unity magnitude, infeasible
//! specs, the hybrid polish and the shipped band specs.

use std::f64::consts::PI;
use std::path::Path;

use approx::{abs_diff_eq, assert_abs_diff_eq};
mod common;

use inshape::__bench::families;
use inshape::sensitivity::Curve;
use inshape::solve::{SolveError, SolverMethod};
use inshape::spec::{
    Amplitudes, Band, FrequencyRange, Grid, Length, Method, Minimize, Mode, Objective,
    SolverOptions, Spec,
};
use inshape::{design, Design, Error, RunOptions};

/// Largest V on `[lo, hi]` (ratios to a mode of angular frequency `w0`):
/// 4001 evenly spaced points, then golden-section refinement of every local
/// maximum of that grid.
fn dense_max(times: &[f64], amps: &[f64], w0: f64, z: f64, lo: f64, hi: f64) -> (f64, f64) {
    common::dense_max(times, amps, w0, z, (lo, hi), 4001)
}

/// The damping samples a band is held to: the mode's damping, or a range
/// sampled every 0.01 (at least 3, at most 21 samples; docs/bands.md).
fn damping_samples(spec: &Spec, band: &Band) -> Vec<f64> {
    match band.damping {
        None => vec![spec.modes[band.mode].damping],
        Some([lo, hi]) if hi - lo < 1e-12 => vec![lo],
        Some([lo, hi]) => {
            let n = (((hi - lo) / 0.01).ceil() as usize + 1).clamp(3, 21);
            (0..n)
                .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
                .collect()
        }
    }
}

/// Largest excess of V over its limit, over every band of `spec` and every
/// damping sample, for `design`'s shaper with its real last impulse.
fn band_excess(spec: &Spec, design: &Design) -> f64 {
    let f0 = spec.modes[0].frequency;
    let times: Vec<f64> = design.shaper.times().iter().map(|t| t * f0).collect();
    let amps = design.shaper.amplitudes();
    let mut excess = f64::NEG_INFINITY;
    for band in &spec.bands {
        let fm = spec.modes[band.mode].frequency;
        let [lo, hi] = match band.at {
            FrequencyRange::Ratio(r) => r,
            FrequencyRange::Hertz([a, b]) => [a / fm, b / fm],
        };
        for z in damping_samples(spec, band) {
            let (_, v) = dense_max(&times, &amps, 2.0 * PI * fm / f0, z, lo, hi);
            excess = excess.max(v - band.limit);
        }
    }
    excess
}

fn band_spec(lo: f64, hi: f64, limit: f64) -> Spec {
    Spec::new(Mode::new(50.0, 0.0))
        .with_band(Band::ratio(lo, hi, limit))
        .with_grid(Grid {
            step: Length::Periods(0.01),
            max_duration: Length::Periods(4.0),
        })
}

fn conic(spec: Spec) -> Spec {
    spec.with_solver(SolverOptions {
        method: Method::Conic,
        ..SolverOptions::default()
    })
}

fn periods(spec: &Spec, design: &Design) -> f64 {
    design.duration() * spec.modes[0].frequency
}

/// Designs `spec` and checks the result independently: certified, amplitudes
/// summing to 1, every band held to 1e-9 with the real last impulse.
fn certified(spec: &Spec) -> Design {
    certified_with(spec, &RunOptions::default())
}

/// [`certified`], run with `options`.
fn certified_with(spec: &Spec, options: &RunOptions) -> Design {
    let d = inshape::design_with(spec, options)
        .unwrap_or_else(|e| panic!("{}: {e}", spec.display_name()));
    assert!(d.certificate.passed, "{:?}", d.certificate.failures);
    assert_abs_diff_eq!(d.shaper.amplitude_sum(), 1.0, epsilon = 1e-12);
    let excess = band_excess(spec, &d);
    assert!(
        excess <= 1e-9,
        "{}: V exceeds a limit by {excess:e}",
        spec.display_name()
    );
    d
}

#[test]
fn paper_shapers_lie_on_the_positive_frontier() {
    // Insensitivity I(5 %) and duration of the EI (eq. 3), two-hump EI (eq. 16)
    // and three-hump EI (eq. 29), undamped (docs/mathematics.md, the paper's
    // figures 2, 3 and 5): the shortest positive band shaper for the band
    // [1 - I/2, 1 + I/2] is within one grid step (T/100) of their duration.
    for (i, duration) in [(0.3994, 1.0), (0.7245, 1.5), (0.9639, 2.0)] {
        let spec = conic(band_spec(1.0 - i / 2.0, 1.0 + i / 2.0, 0.05));
        let d = certified(&spec);
        let t = periods(&spec, &d);
        assert!(
            abs_diff_eq!(t, duration, epsilon = 0.01 + 1e-9),
            "I = {i}: minimum duration {t}, expected {duration} T"
        );
        assert_eq!(d.method, SolverMethod::Conic);
    }
}

#[test]
fn one_step_shorter_cannot_meet_the_band() {
    // The duration search's answer is minimal: the minimax peak one grid
    // step shorter is above the limit.
    let spec = conic(band_spec(0.6, 1.4, 0.05));
    let d = certified(&spec);
    let peak = peak_one_step_shorter(&spec, periods(&spec, &d));
    assert!(peak > 0.05, "{peak}");
}

/// The minimax peak (the `minimize = "peak"` solve at a fixed duration) of
/// `spec` one grid step (T/100) shorter than `t` periods, whose certificate
/// must fail.
fn peak_one_step_shorter(spec: &Spec, t: f64) -> f64 {
    let shorter = conic(spec.clone()).with_objective(Objective {
        minimize: Minimize::Peak,
        duration: Some(Length::Periods(t - 0.01)),
        ..Default::default()
    });
    match design(&shorter) {
        Ok(b) if !b.certificate.passed => b.certificate.bands[0].worst_value,
        other => panic!("expected a failing certificate, got {other:?}"),
    }
}

/// `spec` designed on its grid alone (no polish): the grid sizes its
/// duration search probed, in order, and the certified grid design.
fn probed_grid_design(spec: &Spec) -> (Vec<usize>, Design) {
    let spec = spec.clone().with_solver(SolverOptions {
        method: Method::Conic,
        polish: false,
        ..SolverOptions::default()
    });
    let (d, events) = certified_events(&spec);
    let probes = events
        .iter()
        .filter_map(|p| match p {
            inshape::Progress::GridSize { points, .. } => Some(*points),
            _ => None,
        })
        .collect();
    (probes, d)
}

/// [`certified`], with its progress events in order.
fn certified_events(spec: &Spec) -> (Design, Vec<inshape::Progress>) {
    use std::sync::{Arc, Mutex};
    let seen = Arc::new(Mutex::new(Vec::new()));
    let log = Arc::clone(&seen);
    let options = RunOptions::default().on_progress(move |p| log.lock().unwrap().push(*p));
    let d = certified_with(spec, &options);
    let events = seen.lock().unwrap().clone();
    (d, events)
}

/// The grid size (steps of T/100) of a certified grid design, checked to
/// be the shortest independently of the duration search: the minimax peak
/// (the `minimize = "peak"` solve at a fixed duration) one step shorter is
/// above the limit.
fn minimal_points(spec: &Spec, d: &Design) -> usize {
    let t = periods(spec, d);
    let points = (t / 0.01).round() as usize;
    assert_abs_diff_eq!(t, points as f64 * 0.01, epsilon = 1e-9);
    let peak = peak_one_step_shorter(spec, t);
    assert!(peak > 0.05, "{peak}");
    points
}

#[test]
fn the_first_guess_of_a_damped_band_lands_near_its_grid_optimum() {
    // Damping 0.1 on the SI bands [1 - I/2, 1 + I/2] at 5 %, and the
    // damping range [0, 0.2] on [0.8, 1.2] (`damping-band.toml`): the first
    // probe (the family cover times the damping factor) is within two grid
    // steps of the shortest certified grid size, except at I = 0.6, the
    // factor's worst (6 % short).
    let damped = |i: f64| {
        let mut spec = band_spec(1.0 - i / 2.0, 1.0 + i / 2.0, 0.05);
        spec.modes[0] = Mode::new(50.0, 0.1);
        spec
    };
    let range = Spec::new(Mode::new(30.0, 0.1))
        .with_band(Band::ratio(0.8, 1.2, 0.05).with_damping(0.0, 0.2))
        .with_grid(Grid {
            step: Length::Periods(0.01),
            max_duration: Length::Periods(4.0),
        });
    for (spec, steps) in [
        (damped(0.4), 2),
        (damped(0.6), 8),
        (damped(0.8), 2),
        (damped(1.0), 2),
        (range, 2),
    ] {
        let (probes, d) = probed_grid_design(&spec);
        let answer = minimal_points(&spec, &d);
        assert!(
            probes[0].abs_diff(answer) <= steps,
            "{}: first probe {probes:?}, answer {answer}",
            spec.display_name()
        );
        // From there the search closes in within four probes (seven before
        // the damping factor was refitted, on I = 0.8).
        assert!(probes.len() <= 4, "{probes:?}");
    }
}

#[test]
fn the_first_guess_next_to_a_family_member_lands_next_to_its_grid_optimum() {
    // SI I = 0.4 at 5 % is 0.1 % wider than the EI's band (I = 0.3994), and
    // `specs/two-mode-band.toml` holds that band around its first mode plus
    // a narrow band around its second: the first probe is within one grid
    // step of the shortest certified grid size (the half-way rule of the
    // family interpolation started 9 steps above the first and 3 above the
    // second), and the search ends in two probes. Each answer is checked
    // independently of the search: certified, and the minimax solve one step
    // shorter above the limit on some band.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/two-mode-band.toml");
    let two_modes = inshape::spec::load(path).unwrap();
    for spec in [band_spec(0.8, 1.2, 0.05), two_modes] {
        let (probes, d) = probed_grid_design(&spec);
        let t = periods(&spec, &d);
        let answer = (t / 0.01).round() as usize;
        assert_abs_diff_eq!(t, answer as f64 * 0.01, epsilon = 1e-9);
        peak_one_step_shorter(&spec, t);
        assert!(
            probes[0].abs_diff(answer) <= 1,
            "{probes:?}, answer {answer}"
        );
        assert_eq!(probes.len(), 2, "{probes:?}");
    }
}

#[test]
fn a_probe_whose_shaper_overshoots_steps_down_by_one() {
    // SI [0.5, 1.5]: the first guess is the grid optimum, whose grid
    // solution is feasible on the first samples (peak 0.94 of the limit)
    // but not densely. Its slack is the thin samples', so the search steps
    // down by one grid point (not by the slack's 1.5 % to 2.09 T) and ends
    // in three probes.
    let spec = band_spec(0.5, 1.5, 0.05);
    let (probes, d) = probed_grid_design(&spec);
    let answer = minimal_points(&spec, &d);
    assert_eq!(probes[0], answer, "{probes:?}");
    assert!(probes.len() <= 3, "{probes:?}");
}

#[test]
fn fine_grids_searched_coarse_first_still_find_the_grid_optimum() {
    // At T/500 the search runs on T/100 first and starts the fine search
    // from there: the answer is still the fine grid's optimum, a multiple
    // of T/500 whose minimax peak one fine step shorter is above the limit.
    let step = 0.002;
    let mut spec = conic(band_spec(0.6, 1.4, 0.05)).with_solver(SolverOptions {
        method: Method::Conic,
        polish: false,
        ..SolverOptions::default()
    });
    spec.grid = Some(Grid {
        step: Length::Periods(step),
        max_duration: Length::Periods(4.0),
    });
    let d = certified(&spec);
    let t = periods(&spec, &d);
    assert!(
        abs_diff_eq!(t / step, (t / step).round(), epsilon = 1e-6),
        "{t}"
    );
    // No longer than the T/100 optimum (1.71 T, tests above).
    assert!(t <= 1.71 + 1e-9, "{t}");
    let shorter = spec.clone().with_objective(Objective {
        minimize: Minimize::Peak,
        duration: Some(Length::Periods(t - step)),
        ..Default::default()
    });
    let peak = match design(&shorter) {
        Ok(b) if !b.certificate.passed => b.certificate.bands[0].worst_value,
        other => panic!("expected a failing certificate, got {other:?}"),
    };
    assert!(peak > 0.05, "{peak}");
}

#[test]
fn every_shipped_band_spec_is_certified() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs");
    let mut solved = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let spec = inshape::spec::load(&path).unwrap();
        if spec.bands.is_empty() {
            continue;
        }
        let d = certified(&spec);
        assert!(d.shaper.len() >= 2, "{}", path.display());
        solved += 1;
    }
    // si-{0.4,0.6,0.8,1.0}{,-damped}, skewed, damping, two-mode, unity,
    // sample grid, two-hump EI with a band.
    assert!(solved >= 14, "{solved}");
}

#[test]
fn merged_impulses_leave_the_grid_and_still_certify() {
    // I = 0.8: the grid solution has adjacent pairs of impulses; merged, at
    // least one impulse lies between grid times, and the independent check
    // (real last impulse, 4001 points, refined maxima) still passes. (The
    // continuous-time polish is off: it moves every impulse.)
    let spec = conic(band_spec(0.6, 1.4, 0.05)).with_solver(SolverOptions {
        method: Method::Conic,
        polish: false,
        ..SolverOptions::default()
    });
    let d = certified(&spec);
    let off_grid = d
        .shaper
        .times()
        .iter()
        .map(|t| t * 50.0 / 0.01)
        .any(|k| (k - k.round()).abs() > 1e-6);
    assert!(off_grid, "{:?}", d.shaper.times());
    // Symmetric band, undamped: the optimum is symmetric in time (a
    // reflected shaper has the same curve), so the first and last
    // amplitudes agree.
    let a = d.shaper.amplitudes();
    assert!(abs_diff_eq!(a[0], a[a.len() - 1], epsilon = 1e-6), "{a:?}");
}

#[test]
fn sample_grid_keeps_every_impulse_on_a_sample() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/sample-grid-1khz.toml");
    let spec = inshape::spec::load(path).unwrap();
    let d = certified(&spec);
    for t in d.shaper.times() {
        let samples = t / 0.001;
        assert!(
            abs_diff_eq!(samples, samples.round(), epsilon = 1e-9),
            "{t}"
        );
    }
}

#[test]
fn minimax_peak_at_the_two_hump_duration_stays_under_five_percent() {
    // The band where the two-hump EI (eq. 16) stays under 5 %: its
    // insensitivity interval, rounded inward to 1e-4 (0.6378 to 1.3622; the
    // paper's I = 0.7245).
    let ei2 = families::two_hump_ei(0.05).unwrap();
    let ins = Curve::new(&ei2, 2.0 * PI, 0.0).insensitivity(0.05);
    let (lo, hi) = ((ins.low * 1e4).ceil() / 1e4, (ins.high * 1e4).floor() / 1e4);
    assert!(abs_diff_eq!(hi - lo, 0.7244, epsilon = 2e-4), "{lo} {hi}");
    let spec = conic(band_spec(lo, hi, 0.05)).with_objective(Objective {
        minimize: Minimize::Peak,
        duration: Some(Length::Periods(1.5)),
        ..Default::default()
    });
    let d = certified(&spec);
    let worst = d.certificate.bands[0].worst_value;
    assert!(worst <= 0.05 + 1e-9, "{worst}");
    assert!(periods(&spec, &d) <= 1.5 + 1e-12);
    // No worse than the two-hump EI itself on that band (its humps are 5 %).
    let (_, ei2_peak) = dense_max(&ei2.times(), &ei2.amplitudes(), 2.0 * PI, 0.0, lo, hi);
    assert!(worst <= ei2_peak + 1e-9, "{worst} vs {ei2_peak}");
}

#[test]
fn unity_magnitude_minimum_duration_is_a_third_of_a_period() {
    // UM-ZV (amplitudes 1, -1, 1 at 0, T/6, T/3) has I(5 %) = 0.0552; its
    // band [0.9724, 1.0276] needs T/3, i.e. 0.34 T on a T/100 grid.
    let spec = conic(band_spec(0.9724, 1.0276, 0.05)).with_amplitudes(Amplitudes::Unity);
    let d = certified(&spec);
    let t = periods(&spec, &d);
    assert!(abs_diff_eq!(t, 1.0 / 3.0, epsilon = 0.01 + 1e-9), "{t}");
    let mut partial = 0.0;
    for a in d.shaper.amplitudes() {
        assert!(a.abs() <= 1.0 + 1e-9, "{a}");
        partial += a;
        assert!(
            (-1e-9..=1.0 + 1e-9).contains(&partial),
            "partial sum {partial}"
        );
    }
}

#[test]
fn infeasible_spec_reports_the_best_peak() {
    // A band of width 2.0 cannot be covered within one period.
    let spec = Spec::new(Mode::new(1.0, 0.0))
        .with_band(Band::ratio(0.2, 2.2, 0.05))
        .with_grid(Grid {
            step: Length::Periods(0.01),
            max_duration: Length::Periods(1.0),
        });
    match design(&spec) {
        Err(Error::Solve(SolveError::Infeasible {
            max_duration,
            best_peak,
            best_value,
        })) => {
            assert_abs_diff_eq!(max_duration, 1.0, epsilon = 1e-12);
            assert!(best_peak > 1.0 && best_peak.is_finite(), "{best_peak}");
            assert_abs_diff_eq!(best_value, 0.05 * best_peak, epsilon = 1e-12);
        }
        other => panic!("expected Infeasible, got {other:?}"),
    }
}

#[test]
fn hertz_band_gives_the_ratio_band_shaper() {
    let ratio = conic(band_spec(0.7, 1.3, 0.05));
    let mut hertz = ratio.clone();
    hertz.bands = vec![Band::hertz(35.0, 65.0, 0.05)];
    let (a, b) = (certified(&ratio), certified(&hertz));
    assert_eq!(a.shaper.len(), b.shaper.len());
    for (x, y) in a.shaper.impulses().iter().zip(b.shaper.impulses()) {
        assert_abs_diff_eq!(x.time, y.time, epsilon = 1e-9);
        assert_abs_diff_eq!(x.amplitude, y.amplitude, epsilon = 1e-6);
    }
}

#[test]
fn auto_polishes_the_ei_band_to_the_exact_ei() {
    // Band = the EI's own insensitivity interval at 5 % (I = 0.3994): the
    // band solution has three impulses, the EI structure; polished, it is
    // eq. 3 exactly: amplitudes (1 + V)/4, (1 - V)/2, (1 + V)/4 at 0, T/2, T.
    let spec = band_spec(0.8003, 1.1997, 0.05);
    let d = certified(&spec);
    assert_eq!(d.method, SolverMethod::ConicNewton);
    let expect = [(0.0, 0.2625), (0.5, 0.475), (1.0, 0.2625)];
    assert_eq!(d.shaper.len(), 3);
    for (imp, (t, a)) in d.shaper.impulses().iter().zip(expect) {
        assert!(abs_diff_eq!(imp.time * 50.0, t, epsilon = 1e-9), "{imp:?}");
        assert!(abs_diff_eq!(imp.amplitude, a, epsilon = 1e-9), "{imp:?}");
    }
}

#[test]
fn hybrid_returns_the_exact_shaper_only_when_it_meets_the_band() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/two-hump-ei-band.toml");
    let spec = inshape::spec::load(path).unwrap();
    let hybrid = certified(&spec);
    assert_eq!(hybrid.method, SolverMethod::ConicNewton);
    // The same shaper as the exact path alone.
    let mut exact_only = spec.clone();
    exact_only.bands.clear();
    let exact = design(&exact_only).unwrap();
    for (x, y) in hybrid.shaper.impulses().iter().zip(exact.shaper.impulses()) {
        assert_abs_diff_eq!(x.time, y.time, epsilon = 1e-12);
        assert_abs_diff_eq!(x.amplitude, y.amplitude, epsilon = 1e-9);
    }
    // A band wider than the two-hump EI's insensitivity ([0.60, 1.46] at
    // damping 0.1): the exact shaper fails it, the band shaper comes back
    // and its certificate says it misses the curve.
    let mut wide = spec.clone();
    wide.bands = vec![Band::ratio(0.5, 1.5, 0.05)];
    match design(&wide) {
        Ok(d) if !d.certificate.passed => {
            assert_eq!(d.method, SolverMethod::Conic);
            assert!(!d.certificate.failures.is_empty());
            assert!(d.certificate.bands[0].margin >= -1e-9);
        }
        other => panic!("expected the band shaper with a failing certificate, got {other:?}"),
    }
}

#[test]
fn bounded_amplitudes_stay_within_their_bounds() {
    // Negative amplitudes down to -0.3 shorten the I = 0.8 shaper (1.71 T
    // with positive amplitudes, as in `one_step_shorter_cannot_meet_the_band`);
    // the solution has runs of impulses at the bounds, which merging must
    // not push past them. Its conic solves (about 15 s of CPU) are bounded
    // by the grid, not by a clock: no time limit, so a loaded machine takes
    // longer but gives the same design.
    let spec = conic(band_spec(0.6, 1.4, 0.05)).with_amplitudes(Amplitudes::Bounded {
        min: -0.3,
        max: 1.0,
    });
    let d = certified_with(&spec, &RunOptions::default().without_timeout());
    for a in d.shaper.amplitudes() {
        assert!((-0.3 - 1e-9..=1.0 + 1e-9).contains(&a), "{a}");
    }
    assert!(periods(&spec, &d) < 1.71 - 0.1, "{}", periods(&spec, &d));
}

#[test]
fn limits_finer_than_the_solver_are_refused_with_a_reason() {
    // clarabel's tolerances are 1e-8: a 1e-7 limit cannot be certified, and
    // every path refuses it before solving (the spec's validation; the band
    // solver keeps its own guard).
    let spec = band_spec(0.95, 1.05, 1e-7);
    match design(&spec) {
        Err(e @ Error::Spec(_)) => {
            assert_eq!(e.code(), "inshape::spec::out_of_range");
            assert!(e.to_string().contains("1e-7 is outside [1e-6, 1)"), "{e}");
        }
        other => panic!("expected an out-of-range limit, got {other:?}"),
    }
    // 1e-6 is still resolved and certified.
    certified(&band_spec(0.95, 1.05, 1e-6));
}

#[test]
fn heavily_damped_band_is_certified_with_the_real_last_impulse() {
    // At damping 0.99 the grid program's factor exp(-z w (t_N - t_k)) lets
    // an impulse at t = 0 with trailing zeros look vibration-free: V of
    // eq. 1 with the grid end instead of the real last impulse. The cut grid
    // is infeasible, so the solution keeps an impulse at the grid end, and
    // eq. 1 with the real last impulse (the test's own evaluation) holds.
    let spec = Spec::new(Mode::new(10.0, 0.99))
        .with_band(Band::ratio(0.8, 1.2, 0.05))
        .with_grid(Grid {
            step: Length::Periods(0.01),
            max_duration: Length::Periods(4.0),
        });
    let d = certified(&spec);
    // A single impulse is not a shaper here: V = 1 at every frequency.
    assert!(d.shaper.len() >= 2);
    assert!(periods(&spec, &d) > 0.0);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 12, ..Default::default() })]

    /// Random single-band specs never panic; every shaper that comes back is
    /// certified and holds under the test's own evaluation of eq. 1, and
    /// every failure is a typed error with finite numbers.
    #[test]
    fn random_band_specs_are_certified_or_refused(
        lo in 0.3f64..0.99,
        hi in 1.01f64..2.0,
        limit_log in -5.0f64..-0.7,
        damping in 0.0f64..0.3,
        rule in 0usize..3,
    ) {
        let amplitudes = [
            Amplitudes::Positive,
            Amplitudes::Unity,
            Amplitudes::Bounded { min: -0.5, max: 1.5 },
        ][rule];
        let limit = 10f64.powf(limit_log);
        let spec = Spec::new(Mode::new(25.0, damping))
            .with_band(Band::ratio(lo, hi, limit))
            .with_amplitudes(amplitudes)
            .with_grid(Grid {
                step: Length::Periods(0.02),
                max_duration: Length::Periods(3.0),
            });
        match design(&spec) {
            Ok(d) => {
                proptest::prop_assert!(d.certificate.passed);
                let excess = band_excess(&spec, &d);
                proptest::prop_assert!(excess <= 1e-9, "excess {excess:e}");
            }
            Err(Error::Solve(SolveError::Infeasible { best_peak, .. })) => {
                proptest::prop_assert!(best_peak.is_finite() && best_peak > 1.0);
            }
            Err(e) => proptest::prop_assert!(false, "unexpected error: {e}"),
        }
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 8, ..Default::default() })]

    /// Two modes, a damping range on the first band, either objective: the
    /// same guarantees as for single bands (a peak above the limit comes back
    /// as a failing certificate that says so).
    #[test]
    fn random_two_mode_specs_are_certified_or_refused(
        second in 1.5f64..3.5,
        width in 0.05f64..0.5,
        z_hi in 0.0f64..0.2,
        limit in 0.02f64..0.1,
        peak_at in proptest::option::of(0.5f64..2.5),
    ) {
        let mut spec = Spec::new(Mode::new(20.0, 0.02))
            .with_mode(Mode::new(20.0 * second, 0.01))
            .with_band(Band::ratio(1.0 - width / 2.0, 1.0 + width / 2.0, limit).with_damping(0.0, z_hi))
            .with_band(Band::ratio(0.95, 1.05, limit).around_mode(1))
            .with_grid(Grid {
                step: Length::Periods(0.02),
                max_duration: Length::Periods(3.0),
            });
        if let Some(d) = peak_at {
            spec = spec.with_objective(Objective {
                minimize: Minimize::Peak,
                duration: Some(Length::Periods(d)),
                ..Default::default()
            });
        }
        match design(&spec) {
            Ok(d) if d.certificate.passed => {
                let excess = band_excess(&spec, &d);
                proptest::prop_assert!(excess <= 1e-9, "excess {excess:e}");
            }
            Ok(d) => {
                proptest::prop_assert!(peak_at.is_some());
                proptest::prop_assert!(d.certificate.max_excess > 0.0);
                proptest::prop_assert!(d.certificate.bands.iter().all(|b| b.worst_value.is_finite()));
            }
            Err(Error::Solve(SolveError::Infeasible { best_peak, .. })) => {
                proptest::prop_assert!(peak_at.is_none());
                proptest::prop_assert!(best_peak.is_finite() && best_peak > 1.0);
            }
            Err(e) => proptest::prop_assert!(false, "unexpected error: {e}"),
        }
    }
}

/// A band over ratios 0.3 to 3 and damping 0 to 0.3 at V = 0.5 % on a
/// 0.0025-period grid: its first grid probe alone has 1000 columns and its
/// design runs for more than a minute (it stops at its deadline, not by
/// finishing, with any deadline below that).
const LARGE_GRID: &str = "[[mode]]\nfrequency = 30.0\ndamping = 0.1\n\n[[band]]\nratio = [0.3, 3.0]\ndamping = [0.0, 0.3]\nlimit = 0.005\n\n[grid]\nstep = 0.0025\nmax_duration = 10.0\n";

/// The large-grid design under `options`, with its progress events in
/// order (each also given to `hook` as it comes).
fn large_grid(
    options: inshape::RunOptions,
    hook: impl Fn(&inshape::Progress) + Send + Sync + 'static,
) -> (Result<Design, Error>, Vec<inshape::Progress>) {
    use std::sync::{Arc, Mutex};
    let spec = inshape::spec::parse(LARGE_GRID, "large-grid.toml").unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let log = Arc::clone(&seen);
    let options = options.on_progress(move |p| {
        log.lock().unwrap().push(*p);
        hook(p);
    });
    let result = inshape::design_with(&spec, &options);
    let events = seen.lock().unwrap().clone();
    (result, events)
}

fn is_probe(p: &inshape::Progress) -> bool {
    matches!(p, inshape::Progress::GridSize { .. })
}

/// A design stopped at its first grid probe: exactly one probe reported,
/// and no certificate started.
fn assert_one_probe_and_no_certificate(events: &[inshape::Progress]) {
    assert_eq!(
        events.iter().filter(|p| is_probe(p)).count(),
        1,
        "{events:?}"
    );
    assert!(!events
        .iter()
        .any(|p| matches!(p, inshape::Progress::Certifying)));
}

#[test]
fn a_large_grid_stops_at_a_tiny_deadline_inside_its_first_probe() {
    use std::time::Duration;
    // 20 ms: far less than the first probe's conic solves of 1000 columns
    // take on any machine, so the deadline passes inside that probe.
    let options = inshape::RunOptions::default().with_timeout(Duration::from_millis(20));
    let (result, events) = large_grid(options, |_| {});
    match result {
        Err(Error::Solve(SolveError::TimedOut { .. })) => {}
        other => panic!("{:?}", other.map(|d| d.shaper)),
    }
    // Stopped inside the probe: no grid reported, nothing certified.
    assert!(
        !events
            .iter()
            .any(|p| is_probe(p) || matches!(p, inshape::Progress::Certifying)),
        "{events:?}"
    );
}

#[test]
fn a_large_grid_cancelled_at_its_first_probe_probes_no_other() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&cancel);
    let options = inshape::RunOptions::default()
        .without_timeout()
        .with_cancel_flag(cancel);
    // Cancelled as the first probe is reported: its dense evaluation and
    // the next probe's program build and solves must see the flag.
    let (result, events) = large_grid(options, move |p| {
        if is_probe(p) {
            flag.store(true, Ordering::Relaxed);
        }
    });
    match result {
        Err(Error::Solve(SolveError::Cancelled { seeds_tried })) => {
            assert!(seeds_tried >= 1, "the first probe solved: {seeds_tried}")
        }
        other => panic!("{:?}", other.map(|d| d.shaper)),
    }
    assert_one_probe_and_no_certificate(&events);
}

/// `examples/data/wide-band.toml`: a band over ratios 0.5 to 1e8, whose
/// dense evaluation's hump scan (2,000,000 points, nearly every interval a
/// turn to refine) takes minutes on any machine.
fn wide_band() -> Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/data/wide-band.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    inshape::spec::parse(&text, "wide-band.toml").unwrap()
}

#[test]
fn a_band_out_to_ratio_1e8_stops_at_its_deadline_inside_the_hump_scan() {
    use std::time::{Duration, Instant};
    let deadline = Duration::from_secs(1);
    let options = inshape::RunOptions::default().with_timeout(deadline);
    let start = Instant::now();
    let result = inshape::design_with(&wide_band(), &options);
    let took = start.elapsed();
    match result {
        Err(Error::Solve(SolveError::TimedOut { .. })) => {}
        other => panic!("{:?}", other.map(|d| d.shaper)),
    }
    // A sanity bound, not a timing: the scan alone runs for minutes.
    assert!(took < 10 * deadline, "stopped after {took:?}");
}

#[test]
fn a_band_out_to_ratio_1e8_cancelled_at_its_first_probe_ends_its_scan() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, Mutex};
    use std::time::{Duration, Instant};
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&cancel);
    let seen = Arc::new(Mutex::new(Vec::new()));
    let log = Arc::clone(&seen);
    let options = inshape::RunOptions::default()
        .without_timeout()
        .with_cancel_flag(cancel)
        .on_progress(move |p| {
            log.lock().unwrap().push(*p);
            if is_probe(p) {
                flag.store(true, Ordering::Relaxed);
            }
        });
    let start = Instant::now();
    let result = inshape::design_with(&wide_band(), &options);
    let took = start.elapsed();
    match result {
        Err(Error::Solve(SolveError::Cancelled { seeds_tried })) => {
            assert!(seeds_tried >= 1, "the first probe solved: {seeds_tried}")
        }
        other => panic!("{:?}", other.map(|d| d.shaper)),
    }
    let events = seen.lock().unwrap().clone();
    assert_one_probe_and_no_certificate(&events);
    assert!(took < Duration::from_secs(10), "stopped after {took:?}");
}

/// The progress events, in order, of the certified design of `toml`.
fn design_events(toml: &str) -> Vec<inshape::Progress> {
    let spec = inshape::spec::parse(toml, "grid.toml").unwrap();
    certified_events(&spec).1
}

#[test]
fn a_sample_grid_design_solves_no_exact_system() {
    // The 40 Hz mode of `specs/sample-grid-1khz.toml`: on its 1 kHz sample
    // grid (`step_seconds`) an exact shaper would leave the grid, so no exact
    // seed is tried; the same grid in periods (0.04 T) does try the exact
    // structure of the band solution. (That the impulses stay on the
    // samples: `sample_grid_keeps_every_impulse_on_a_sample`.)
    let spec = |grid: &str| {
        format!(
            "[[mode]]\nfrequency = 40.0\ndamping = 0.05\n\n[[band]]\nratio = [0.75, 1.25]\n\
             limit = 0.05\n\n[grid]\n{grid}\n"
        )
    };
    let seeds = |events: &[inshape::Progress]| {
        events
            .iter()
            .filter(|p| matches!(p, inshape::Progress::Seed { .. }))
            .count()
    };
    let on_samples = design_events(&spec("step_seconds = 0.001\nmax_duration_seconds = 0.1"));
    assert_eq!(seeds(&on_samples), 0);
    let in_periods = design_events(&spec("step = 0.04\nmax_duration = 4.0"));
    assert!(seeds(&in_periods) >= 1);
}
