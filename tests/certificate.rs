//! The certificate against the reproducers: every spec that once
//! came back `"passed": true` while breaking itself now either comes back
//! certified *and* within its spec by the independent oracle
//! (`tests/common/oracle.rs`, dense evaluation written from the spec
//! format), or fails its certificate, or is refused with a located error.
//! The shapers the old certificate passed (recorded in
//! `tests/data/certificate/`) fail the new one.

mod common;

use std::path::Path;

use common::oracle;
use inshape::certify::Certificate;
use inshape::shaper::Shaper;
use inshape::spec::Spec;
use inshape::{certify_shaper, design, Progress, RunOptions};

fn spec(text: &str) -> Spec {
    text.parse().expect("a valid spec")
}

/// The shaper of a recorded design (`{"impulses": [...]}`, seconds).
fn recorded(name: &str) -> Shaper {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/certificate")
        .join(format!("{name}-old.json"));
    let text = std::fs::read_to_string(path).expect("recorded shaper");
    inshape::shaper::read_shaper(&text, None)
        .expect("a shaper")
        .shaper
}

fn check(spec: &Spec, shaper: &Shaper) -> Certificate {
    certify_shaper(spec, shaper, &RunOptions::default()).expect("judged")
}

/// A design of `spec`: certified and confirmed by the oracle, or not
/// certified with its failures stated. Returns the certificate.
fn designed_honestly(spec: &Spec) -> Certificate {
    match design(spec) {
        Ok(d) if d.certificate.passed => {
            let p = d.shaper_in_periods();
            let problems = oracle::problems(spec, &p.times(), &p.amplitudes());
            assert!(problems.is_empty(), "certified but {problems:?}");
            d.certificate
        }
        Ok(d) => {
            assert!(!d.certificate.failures.is_empty());
            d.certificate
        }
        Err(e) => panic!("unexpected {e}"),
    }
}

const DAMPING_RANGE: &str = "[[mode]]\nfrequency = 5.7285\ndamping = 0.1\n[[band]]\nratio = [0.89, 1.197]\ndamping = [0.0, 0.9]\nlimit = 0.001\n";
const WIDE_DAMPING: &str = "[[mode]]\nfrequency = 10.0\n[[band]]\nratio = [0.9, 1.1]\ndamping = [0.0, 0.95]\nlimit = 0.05\n";
const CURVE_AND_BAND: &str =
    "[[mode]]\nfrequency = 40.0\ndamping = 0.05\n[[band]]\nratio = [0.75, 1.25]\nlimit = 0.05\n";

#[test]
fn damping_ranges_are_held_everywhere_not_at_samples() {
    // Issue reproducer 1: V = 1.00991e-3 at ratio 0.89, damping 0.1125,
    // between the old samples 0.09 and 0.135; and 0.0500132 at 9 Hz,
    // damping 0.64. The recorded shapers fail, the new designs hold.
    for (text, name, limit) in [(DAMPING_RANGE, "r1", 0.001), (WIDE_DAMPING, "r1b", 0.05)] {
        let spec = spec(text);
        let old = check(&spec, &recorded(name));
        assert!(!old.passed, "{name}: {old:?}");
        let band = &old.bands[0];
        assert!(band.worst_value > limit * (1.0 + 1e-9) && band.bound.is_none());
        // The oracle sees the same violation, at least as large.
        let p = recorded(name).in_periods(spec.modes[0].frequency).unwrap();
        let problems = oracle::problems(&spec, &p.times(), &p.amplitudes());
        assert!(!problems.is_empty());
        let c = designed_honestly(&spec);
        if c.passed {
            let bound = c.bands[0].bound.expect("a proven bound");
            assert!(bound <= limit * (1.0 + 1e-9), "{bound}");
        }
    }
}

#[test]
fn a_curve_with_bands_keeps_the_grid_and_the_objective() {
    // Issue reproducer 2: the exact shaper ignored [grid] and [objective].
    let on_samples =
        format!("{CURVE_AND_BAND}[curve]\nhumps = 2\nlimit = 0.05\n[grid]\nstep_seconds = 0.001\n");
    let err = on_samples.parse::<Spec>().unwrap_err();
    assert_eq!(err.code.as_str(), "inshape::spec::not_applicable");
    assert!(err.to_string().contains("grid.step_seconds"), "{err}");
    for (extra, name, rule) in [
        (
            "[curve]\nhumps = 3\nlimit = 0.05\n[grid]\nmax_duration = 1.2\n",
            "r2b",
            "max_duration",
        ),
        (
            "[curve]\nhumps = 2\nlimit = 0.05\n[objective]\nminimize = \"peak\"\nduration = 0.5\n",
            "r2c",
            "duration",
        ),
    ] {
        let spec = spec(&format!("{CURVE_AND_BAND}{extra}"));
        let old = check(&spec, &recorded(name));
        assert!(!old.passed, "{name}");
        assert!(
            old.rules.iter().any(|r| r.rule == rule && !r.passed),
            "{:?}",
            old.rules
        );
        designed_honestly(&spec);
    }
}

#[test]
fn the_conic_method_keeps_the_curves_pinned_conditions() {
    // Issue reproducer 3: V(1) = 0.05 passed with method = "conic".
    let spec = spec("[[mode]]\nfrequency = 40.0\n[curve]\nderivatives = 1\n[[band]]\nratio = [0.8, 1.2]\nlimit = 0.05\n[solver]\nmethod = \"conic\"\n");
    let old = check(&spec, &recorded("r3"));
    assert!(!old.passed);
    assert_eq!(old.pinned.len(), 2);
    assert!(
        old.pinned.iter().all(|p| p.value > 1e-9),
        "{:?}",
        old.pinned
    );
    let c = designed_honestly(&spec);
    assert!(!c.passed, "a grid shaper holds no exact zero: {c:?}");
}

#[test]
fn the_band_fallback_fails_the_curve_it_cannot_hold() {
    // Issue reproducer 4: a hump at the model, no pinned residual to fail.
    let spec = spec("[[mode]]\nfrequency = 50.0\ndamping = 0.1\n[curve]\nhumps = 1\nlimit = 0.05\n[[band]]\nratio = [0.6, 1.4]\nlimit = 0.05\n");
    let old = check(&spec, &recorded("r4"));
    assert!(!old.passed);
    assert!(
        old.failures
            .iter()
            .any(|f| f.contains("humps at the limit")),
        "{:?}",
        old.failures
    );
    // The recorded shaper: V(1) is about 1e-3, far from the hump of 0.05.
    let p = recorded("r4").in_periods(50.0).unwrap();
    let v1 = oracle::v(&p.times(), &p.amplitudes(), 2.0 * std::f64::consts::PI, 0.1);
    assert!(v1 < 0.01, "{v1}");
    designed_honestly(&spec);
    // With unity amplitudes the band relaxation is no +1, -1, +1 shaper.
    let unity = Spec {
        shaper: inshape::spec::ShaperOptions {
            amplitudes: inshape::spec::Amplitudes::Unity,
            ..spec.shaper
        },
        ..spec.clone()
    };
    designed_honestly(&unity);
}

#[test]
fn branches_keep_the_grid() {
    // Issue reproducer 5: a branch of ZV on a 1 ms grid had an impulse at
    // 12.5157 ms.
    let spec = spec(
        "[[mode]]\nfrequency = 40.0\n[curve]\nderivatives = 0\n[grid]\nstep_seconds = 0.001\n",
    );
    let branches = inshape::branches::branches(&spec, &RunOptions::default()).unwrap();
    assert_eq!(branches.len(), 1);
    for b in &branches {
        for t in b.design.shaper.times() {
            let k = t / 0.001;
            assert!((k - k.round()).abs() < 1e-6, "{t} s is off the 1 ms grid");
        }
        let p = b.design.shaper_in_periods();
        // The equivalent band the design stands for is the certificate's.
        assert!(b.design.certificate.passed);
        assert!(b.design.notes.iter().any(|n| n.contains("equivalent band")));
        assert!(oracle::problems(&spec, &p.times(), &p.amplitudes())
            .iter()
            .all(|m| !m.contains("grid")));
    }
}

#[test]
fn a_degenerate_grid_is_a_located_error_naming_both_keys() {
    // Issue: `max_duration = step` panicked at solve/band/search.rs ("min > max").
    for (step, max) in [("0.001", "0.001"), ("0.5", "0.1"), ("0.01", "0.015")] {
        let text = format!("[[mode]]\nfrequency = 40.0\n[[band]]\nratio = [0.8, 1.2]\nlimit = 0.05\n[grid]\nstep = {step}\nmax_duration = {max}\n");
        let err = text.parse::<Spec>().unwrap_err();
        assert_eq!(err.code.as_str(), "inshape::spec::empty_range", "{err}");
        let message = err.to_string();
        assert!(
            message.contains("grid.max_duration") && message.contains("grid.step"),
            "{message}"
        );
        assert!(
            message.contains(":8:"),
            "located at max_duration's line: {message}"
        );
    }
    // Two steps are a grid.
    let text = "[[mode]]\nfrequency = 40.0\n[[band]]\nratio = [0.8, 1.2]\nlimit = 0.05\n[grid]\nstep = 0.5\nmax_duration = 1.0\n";
    assert!(text.parse::<Spec>().is_ok());
}

/// One compile per design, and no shaper certified twice: the progress
/// events count them (the chosen shaper's certificate is the kept one).
#[test]
fn a_design_compiles_once_and_certifies_each_shaper_once() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;
    let cases = [
        // Closed-form seeded exact: one solution, one certificate.
        ("[[mode]]\nfrequency = 50.0\ndamping = 0.1\n[curve]\nhumps = 2\nlimit = 0.05\n", 1..=1),
        // Bands: the band shaper, and the exact structure it may polish to.
        ("[[mode]]\nfrequency = 50.0\n[[band]]\nratio = [0.8, 1.2]\nlimit = 0.05\n", 1..=2),
        // A curve with a band: the polished exact shaper passes.
        ("[[mode]]\nfrequency = 50.0\ndamping = 0.1\n[curve]\nhumps = 2\nlimit = 0.05\n[[band]]\nratio = [0.65, 1.35]\nlimit = 0.05\n", 1..=1),
    ];
    for (text, certificates) in cases {
        let compiles = Arc::new(AtomicUsize::new(0));
        let certified = Arc::new(AtomicUsize::new(0));
        let (c, k) = (compiles.clone(), certified.clone());
        let options = RunOptions::default().on_progress(move |p| match p {
            Progress::Compiling => {
                c.fetch_add(1, Ordering::Relaxed);
            }
            Progress::Certifying => {
                k.fetch_add(1, Ordering::Relaxed);
            }
            _ => {}
        });
        let d = inshape::design_with(&spec(text), &options).unwrap();
        assert!(d.certificate.passed);
        assert_eq!(compiles.load(Ordering::Relaxed), 1, "{text}");
        let n = certified.load(Ordering::Relaxed);
        assert!(certificates.contains(&n), "{n} certificates for {text}");
    }
    // A branch search with prefer = "insensitivity": one certificate per
    // solution found, as many as listing the branches takes (which sorts
    // nothing); the choice reads the kept certificates.
    let text = "[[mode]]\nfrequency = 1.0\n[curve]\nhumps = 2\nlimit = 0.05\n[[curve.zero]]\nratio = 2.7\n[objective]\nprefer = \"insensitivity\"\n";
    let counted = |run: &mut dyn FnMut(&RunOptions)| {
        let certified = Arc::new(AtomicUsize::new(0));
        let k = certified.clone();
        let options = RunOptions::default().on_progress(move |p| {
            if matches!(p, Progress::Certifying) {
                k.fetch_add(1, Ordering::Relaxed);
            }
        });
        run(&options);
        certified.load(Ordering::Relaxed)
    };
    let mut chosen = None;
    let by_design = counted(&mut |o| chosen = Some(inshape::design_with(&spec(text), o).unwrap()));
    let mut listed = Vec::new();
    let by_listing =
        counted(&mut |o| listed = inshape::branches::branches(&spec(text), o).unwrap());
    assert!(listed.len() >= 2);
    assert_eq!(by_design, by_listing);
    let chosen = chosen.unwrap();
    assert!(listed
        .iter()
        .all(|b| b.insensitivity <= chosen.certificate.insensitivity.width));
}

/// A shaper 1e306 s long at 50 Hz (5e307 periods: phases of 3e308 rad and
/// more overflow) is refused with a located reason, never judged on NaN;
/// 1e15 periods is the longest held to a spec.
#[test]
fn a_shaper_too_long_to_evaluate_is_refused_not_judged_on_nan() {
    let spec = spec("[[mode]]\nfrequency = 50.0\n[curve]\nderivatives = 0\n");
    for late in [1e306, 2.1e13] {
        let shaper = Shaper::from_parts(&[0.0, late], &[0.5, 0.5]).unwrap();
        let error = certify_shaper(&spec, &shaper, &RunOptions::default()).unwrap_err();
        assert_eq!(error.code(), "inshape::shaper::invalid", "{late:e}");
        assert!(error.to_string().contains("more than 1e15"), "{error}");
    }
    // Exactly 1e15 periods (2e13 s) is still judged, on finite numbers.
    let shaper = Shaper::from_parts(&[0.0, 2e13], &[0.5, 0.5]).unwrap();
    let certificate = certify_shaper(&spec, &shaper, &RunOptions::default()).unwrap();
    assert!(certificate.max_excess.is_finite());
    assert_eq!(certificate.passed, certificate.failures.is_empty());
    let i = &certificate.insensitivity;
    assert!(i.low.is_finite() && i.high.is_finite() && i.width.is_finite());
}

/// A band over ratios 0.5 to 1e8 (`examples/data/wide-band.toml`): its
/// certificate's scan of the band (2,000,000 points, nearly every interval
/// a turn to refine) takes minutes on any machine.
fn wide_band() -> Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/data/wide-band.toml");
    spec(&std::fs::read_to_string(path).expect("the example"))
}

/// A certificate the deadline reaches is the time-out error: not a failed
/// certificate (it proved nothing either way), and promptly.
#[test]
fn a_certificate_past_its_deadline_is_the_time_out_error() {
    use std::time::{Duration, Instant};
    // 40 equal impulses 1.41421 ms apart: a step that is no simple fraction
    // of the 20 ms period, so the scan's 2,000,000 points (50 apart in
    // ratio) see a curve that turns between nearly all of them (its
    // certificate took 45 s at load 7; a step of 10 ms aliases and is quick).
    let times: Vec<f64> = (0..40).map(|k| k as f64 * 1.41421e-3).collect();
    let long = Shaper::from_parts(&times, &[1.0 / 40.0; 40]).unwrap();
    let deadline = Duration::from_millis(500);
    let start = Instant::now();
    let result = certify_shaper(
        &wide_band(),
        &long,
        &RunOptions::default().with_timeout(deadline),
    );
    let took = start.elapsed();
    match result {
        Err(inshape::Error::Solve(inshape::solve::SolveError::TimedOut { seeds_tried: 0 })) => {}
        other => panic!("{other:?}"),
    }
    // A sanity bound, not a timing: the scan alone runs for minutes.
    assert!(took < 10 * deadline, "stopped after {took:?}");
    // A band of ratios 0.5 to 2 is judged under the same deadline: ZV at
    // 50 Hz (Singer & Seering: 1/2, 1/2 half a period apart) has
    // V(r) = |cos(pi r / 2)| undamped, 1 at ratio 2, far above 5 %.
    let zv = Shaper::from_parts(&[0.0, 0.01], &[0.5, 0.5]).unwrap();
    let narrow = spec("[[mode]]\nfrequency = 50.0\n[[band]]\nratio = [0.5, 2.0]\nlimit = 0.05\n");
    let judged = certify_shaper(&narrow, &zv, &RunOptions::default().with_timeout(deadline))
        .expect("a certificate");
    assert!(!judged.passed);
    approx::assert_abs_diff_eq!(judged.bands[0].worst_value, 1.0, epsilon = 1e-9);
}

/// A design cancelled as its first certificate starts is the cancellation
/// error with the solves it tried, on every path (exact, band, hybrid):
/// never a shaper, certified or failed.
#[test]
fn a_design_cancelled_while_certifying_is_cancelled_not_failed() {
    use inshape::solve::SolveError;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, Mutex};
    for name in ["zv", "two-hump-ei", "two-hump-ei-band", "damping-band"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("specs/{name}.toml"));
        let spec = spec(&std::fs::read_to_string(path).unwrap());
        let whole = design(&spec).unwrap();
        assert!(whole.certificate.passed, "{name}");
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&cancel);
        let seen = Arc::new(Mutex::new(Vec::new()));
        let log = Arc::clone(&seen);
        let options = RunOptions::default()
            .with_cancel_flag(cancel)
            .on_progress(move |p| {
                log.lock().unwrap().push(*p);
                if matches!(p, Progress::Certifying) {
                    flag.store(true, Ordering::Relaxed);
                }
            });
        let seeds_tried = match inshape::design_with(&spec, &options) {
            Err(inshape::Error::Solve(SolveError::Cancelled { seeds_tried })) => seeds_tried,
            other => panic!("{name}: {:?}", other.map(|d| d.certificate)),
        };
        let events = seen.lock().unwrap().clone();
        let before: Vec<&Progress> = events
            .iter()
            .take_while(|p| !matches!(p, Progress::Certifying))
            .collect();
        let seeds = before
            .iter()
            .filter(|p| matches!(p, Progress::Seed { .. }))
            .count();
        let probes = before
            .iter()
            .filter(|p| matches!(p, Progress::GridSize { .. }))
            .count();
        // One certificate was started, none after it.
        assert_eq!(
            events
                .iter()
                .filter(|p| matches!(p, Progress::Certifying))
                .count(),
            1,
            "{name}: {events:?}"
        );
        if probes == 0 {
            // The exact solver: every seed started before the certificate.
            assert_eq!(seeds_tried, seeds, "{name}: {events:?}");
        } else {
            // The band solver counts conic solves: at least one a probe.
            assert!(seeds_tried >= probes, "{name}: {seeds_tried} < {probes}");
        }
        assert!(
            seeds_tried <= whole.report.map_or(0, |r| r.seeds_tried),
            "{name}"
        );
    }
}
