//! One compile per design and no shaper certified twice, counted by the
//! library's own log of every compile, requirements derivation and certificate
//! (`__bench::audit`). The log sees every thread of the process, so this
//! file holds a single test.

use inshape::__bench::audit::{record, Log};
use inshape::builtin::{builtin, BuiltinRequest, Family};
use inshape::shaper::Shaper;
use inshape::spec::Spec;
use inshape::sweep::{sweep, SweepRequest};
use inshape::{Design, RunOptions};

fn spec(text: &str) -> Spec {
    text.parse().unwrap()
}

/// No two certified shapers are the same shaper.
fn assert_distinct(log: &Log, what: &str) {
    for (i, a) in log.certified.iter().enumerate() {
        for b in &log.certified[i + 1..] {
            assert_ne!(a, b, "{what}: a shaper certified twice");
        }
    }
}

/// The design's shaper (seconds) is one of the certified ones (periods of
/// `f0`): its certificate is the kept one, not made again.
fn assert_kept(log: &Log, design: &Design, f0: f64, what: &str) {
    let close = |x: &[f64], y: &[f64]| {
        x.len() == y.len()
            && x.iter()
                .zip(y)
                .all(|(a, b)| (a - b).abs() <= 1e-12 * a.abs().max(1.0))
    };
    let times: Vec<f64> = design.shaper.times().iter().map(|t| t * f0).collect();
    let amplitudes = design.shaper.amplitudes();
    assert!(
        log.certified
            .iter()
            .any(|(t, a)| close(t, &times) && close(a, &amplitudes)),
        "{what}: the design's shaper was not among those certified"
    );
}

const DAMPED_EI2: &str =
    "[[mode]]\nfrequency = 50.0\ndamping = 0.1\n[curve]\nhumps = 2\nlimit = 0.05\n";
const BAND: &str = "[[mode]]\nfrequency = 50.0\n[[band]]\nratio = [0.8, 1.2]\nlimit = 0.05\n";
const CURVE_AND_BAND: &str = "[[mode]]\nfrequency = 50.0\ndamping = 0.1\n[curve]\nhumps = 2\nlimit = 0.05\n[[band]]\nratio = [0.65, 1.35]\nlimit = 0.05\n";
/// A multi-start search with three branches (the shortest by default).
const EXTRA_ZERO: &str =
    "[[mode]]\nfrequency = 1.0\n[curve]\nhumps = 2\nlimit = 0.05\n[[curve.zero]]\nratio = 2.7\n";
const PREFER_INSENSITIVITY: &str = "\n[objective]\nprefer = \"insensitivity\"\n";
const GRID_CURVE: &str =
    "[[mode]]\nfrequency = 40.0\n[curve]\nderivatives = 1\n[grid]\nstep = 0.001\n";

#[test]
fn each_design_compiles_once_and_certifies_each_shaper_once() {
    let o = RunOptions::default();

    // design: closed-form seeded exact, band solution (and its exact
    // polish), a curve with a band (hybrid), and the branch search for the
    // shortest (certificates asked for during the search are kept).
    let insensitive = format!("{EXTRA_ZERO}{PREFER_INSENSITIVITY}");
    for (text, f0) in [
        (DAMPED_EI2, 50.0),
        (BAND, 50.0),
        (CURVE_AND_BAND, 50.0),
        (EXTRA_ZERO, 1.0),
        (insensitive.as_str(), 1.0),
    ] {
        let s = spec(text);
        let (d, log) = record(|| inshape::design_with(&s, &o).unwrap());
        assert!(d.certificate.passed, "{text}");
        assert_eq!(log.compiles, 1, "{text}");
        assert!(!log.certified.is_empty(), "{text}");
        assert_distinct(&log, text);
        assert_kept(&log, &d, f0, text);
    }

    // The branch search certifies every solution it finds once; choosing
    // the most insensitive certifies nothing more (it reads the kept
    // certificates), and the shortest-only search certifies no more than
    // the full census.
    let (listed, census) = record(|| inshape::branches::branches(&spec(EXTRA_ZERO), &o).unwrap());
    assert_eq!(census.compiles, 1);
    assert_eq!(listed.len(), 3);
    assert_eq!(
        census.certified.len(),
        3,
        "one certificate per solution found"
    );
    assert_distinct(&census, "branches");
    let (_, by_insensitivity) = record(|| inshape::design_with(&spec(&insensitive), &o).unwrap());
    assert_eq!(by_insensitivity.certified, census.certified);
    let (_, by_duration) = record(|| inshape::design_with(&spec(EXTRA_ZERO), &o).unwrap());
    assert!(by_duration.certified.len() <= census.certified.len());

    // A `[curve]` on a `[grid]` is two specs: the curve's own exact design
    // (which finds the frequency range) and the band it is restated as.
    let (d, log) = record(|| inshape::design_with(&spec(GRID_CURVE), &o).unwrap());
    assert_eq!(log.compiles, 2);
    assert_eq!(log.certified.len(), 2);
    assert_distinct(&log, GRID_CURVE);
    assert_kept(&log, &d, 40.0, GRID_CURVE);

    // Built-ins: a closed form is certified without a compile; the damped
    // EI family is solved exactly, one compile.
    let zvd = BuiltinRequest::new(Family::Zvd, 40.0);
    let (d, log) = record(|| builtin(&zvd).unwrap());
    assert_eq!(
        (log.compiles, log.requirements, log.certified.len()),
        (0, 1, 1)
    );
    assert_kept(&log, &d, 40.0, "zvd");
    let ei2 = BuiltinRequest::new(Family::Ei(2), 40.0).with_damping(0.1);
    let (d, log) = record(|| builtin(&ei2).unwrap());
    assert_eq!((log.compiles, log.certified.len()), (1, 1));
    assert_kept(&log, &d, 40.0, "ei2");

    // A sweep: 4 rows and the 3 midpoints between them, each member one
    // compile (the exact family), one derivation of its requirements and
    // one certificate; a closed-form family compiles nothing.
    let dampings = vec![0.0, 0.06, 0.12, 0.18];
    let (s, log) =
        record(|| sweep(&SweepRequest::new(Family::Ei(3), dampings.clone()), &o).unwrap());
    assert_eq!(s[0].rows.len(), 4);
    assert_eq!(
        (log.compiles, log.requirements, log.certified.len()),
        (7, 7, 7)
    );
    assert_distinct(&log, "sweep ei3");
    let (_, log) = record(|| sweep(&SweepRequest::new(Family::Zvd, dampings.clone()), &o).unwrap());
    assert_eq!(
        (log.compiles, log.requirements, log.certified.len()),
        (0, 7, 7)
    );
    assert_distinct(&log, "sweep zvd");

    // Certifying given shapers derives the requirements without compiling.
    let zvd_spec = spec("[[mode]]\nfrequency = 50.0\n[curve]\nderivatives = 1\n");
    let zvd_50 = Shaper::from_parts(&[0.0, 0.01, 0.02], &[0.25, 0.5, 0.25]).unwrap();
    let zv_50 = Shaper::from_parts(&[0.0, 0.01], &[0.5, 0.5]).unwrap();
    let (_, log) = record(|| {
        inshape::certify_shapers(&zvd_spec, &[zvd_50.clone(), zv_50.clone()], &o).unwrap()
    });
    assert_eq!(
        (log.compiles, log.requirements, log.certified.len()),
        (0, 1, 2)
    );
    assert_distinct(&log, "certify_shapers");
    let (d, log) = record(|| inshape::given_design(&zvd_spec, &zvd_50, &o).unwrap());
    assert_eq!((log.compiles, log.certified.len()), (0, 1));
    assert_kept(&log, &d, 50.0, "given_design");
}
