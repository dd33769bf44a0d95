//! The shipped spec files (`specs/*.toml`): each loads, designs, passes its
//! certificate, and is the shaper its comments promise (checked against the
//! closed forms of `inshape::__bench::families` and the independent feature locator).
//! Band specs are the band engineer's; here every curve-only spec is solved.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use approx::{abs_diff_eq, assert_abs_diff_eq};
use inshape::__bench::families;
use inshape::sensitivity::Curve;
use inshape::shaper::Shaper;
use inshape::spec::{self, Spec};
use inshape::Design;

fn specs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("specs")
}

fn load(name: &str) -> Spec {
    spec::load(specs_dir().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Loads and designs a shipped spec; the design must pass its certificate.
fn design(name: &str) -> (Spec, Design) {
    let spec = load(name);
    let d = inshape::design(&spec).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(d.certificate.passed, "{name}: {:?}", d.certificate.failures);
    assert!(d.certificate.max_excess <= 0.0, "{name}");
    (spec, d)
}

fn assert_same_shaper(name: &str, actual: &Shaper, expected: &Shaper, tol: f64) {
    assert_eq!(actual.len(), expected.len(), "{name}");
    for (a, e) in actual.impulses().iter().zip(expected.impulses()) {
        assert!(
            abs_diff_eq!(a.time, e.time, epsilon = tol)
                && abs_diff_eq!(a.amplitude, e.amplitude, epsilon = tol),
            "{name}: {actual:?} vs {expected:?}"
        );
    }
}

/// Every reported hump is at the curve's limit (the certificate measures them
/// with the independent locator).
fn assert_humps_at_limit(name: &str, d: &Design, count: usize, limit: f64) {
    assert_eq!(
        d.certificate.humps.len(),
        count,
        "{name}: {:?}",
        d.certificate.humps
    );
    for h in &d.certificate.humps {
        assert!(
            abs_diff_eq!(h.value, limit, epsilon = 1e-9),
            "{name}: hump {h:?}"
        );
    }
    for z in &d.certificate.zeros {
        assert!(z.value < 1e-9, "{name}: zero {z:?}");
    }
}

#[test]
fn zv_spec() {
    let (spec, d) = design("zv.toml");
    let zeta = spec.reference().damping;
    assert_same_shaper(
        "zv",
        &d.shaper_in_periods(),
        &families::zv(zeta).unwrap(),
        1e-10,
    );
}

#[test]
fn zvd_spec() {
    let (spec, d) = design("zvd.toml");
    let zeta = spec.reference().damping;
    assert_same_shaper(
        "zvd",
        &d.shaper_in_periods(),
        &families::zvd(zeta).unwrap(),
        1e-10,
    );
    // The pinned residual and first derivative are certified.
    assert_eq!(d.certificate.pinned.len(), 2);
    assert!(d.certificate.pinned.iter().all(|p| p.value < 1e-9));
}

#[test]
fn zvdd_spec() {
    let (spec, d) = design("zvdd.toml");
    let zeta = spec.reference().damping;
    assert_same_shaper(
        "zvdd",
        &d.shaper_in_periods(),
        &families::zvdd(zeta).unwrap(),
        1e-10,
    );
}

#[test]
fn ei_spec() {
    let (_, d) = design("ei.toml");
    assert_eq!(d.shaper.len(), 3);
    assert_humps_at_limit("ei", &d, 1, 0.05);
    // The one hump is at the model frequency.
    assert_abs_diff_eq!(d.certificate.humps[0].ratio, 1.0, epsilon = 1e-9);
}

#[test]
fn two_hump_ei_spec() {
    let (spec, d) = design("two-hump-ei.toml");
    assert_eq!(d.shaper.len(), 4);
    assert_humps_at_limit("two-hump", &d, 2, 0.05);
    // Its comment promises V <= 5 % from 0.60 to 1.46 of the model frequency.
    let i = d.certificate.insensitivity;
    assert!(i.low < 0.60 && i.high > 1.458, "{i:?}");
    assert_abs_diff_eq!(spec.reference().damping, 0.1, epsilon = 1e-15);
}

#[test]
fn two_hump_ei_undamped_spec_is_eq_16() {
    let (_, d) = design("two-hump-ei-undamped.toml");
    assert_same_shaper(
        "two-hump undamped",
        &d.shaper_in_periods(),
        &families::two_hump_ei(0.05).unwrap(),
        1e-10,
    );
    assert_humps_at_limit("two-hump undamped", &d, 2, 0.05);
    // I(5 %) of eq. 16 (docs/mathematics.md).
    assert_abs_diff_eq!(d.certificate.insensitivity.width, 0.7245, epsilon = 1e-4);
}

#[test]
fn three_hump_ei_undamped_spec_is_eq_29() {
    let (_, d) = design("three-hump-ei.toml");
    assert_same_shaper(
        "three-hump",
        &d.shaper_in_periods(),
        &families::three_hump_ei(0.05).unwrap(),
        1e-10,
    );
    assert_humps_at_limit("three-hump", &d, 3, 0.05);
    // I(5 %) of eq. 29 (docs/mathematics.md).
    assert_abs_diff_eq!(d.certificate.insensitivity.width, 0.9639, epsilon = 1e-4);
}

#[test]
fn three_hump_ei_damped_spec() {
    let (spec, d) = design("three-hump-ei-damped.toml");
    assert_abs_diff_eq!(spec.reference().damping, 0.1, epsilon = 1e-15);
    assert_eq!(d.shaper.len(), 5);
    assert_humps_at_limit("three-hump damped", &d, 3, 0.05);
}

#[test]
fn four_hump_ei_spec() {
    let (_, d) = design("four-hump-ei.toml");
    assert_eq!(d.shaper.len(), 6);
    assert_humps_at_limit("four-hump", &d, 4, 0.05);
}

#[test]
fn skewed_ei_spec() {
    let (_, d) = design("skewed-ei.toml");
    assert_humps_at_limit("skewed", &d, 3, 0.05);
    let below = d.certificate.humps.iter().filter(|h| h.ratio < 1.0).count();
    assert_eq!(below, 2, "{:?}", d.certificate.humps);
    // More of the insensitive band lies below the model frequency than above.
    let i = d.certificate.insensitivity;
    assert!(1.0 - i.low > i.high - 1.0, "{i:?}");
}

#[test]
fn second_mode_zero_spec() {
    let (spec, d) = design("second-mode-zero.toml");
    assert_eq!(d.shaper.len(), 5);
    assert_humps_at_limit("second mode", &d, 2, 0.05);
    // The second mode (150 Hz, damping 0.02) sees an exact zero.
    let second = spec.modes[1];
    let ratio = second.frequency / spec.reference().frequency;
    let v = Curve::new(&d.shaper_in_periods(), 2.0 * PI, second.damping).value(ratio);
    assert!(v < 1e-9, "V = {v:e} at the second mode");
    assert!(d
        .certificate
        .pinned
        .iter()
        .any(|p| abs_diff_eq!(p.ratio, ratio, epsilon = 1e-12)
            && abs_diff_eq!(p.damping, second.damping, epsilon = 1e-15)));
}

#[test]
fn damping_robust_spec() {
    let (_, d) = design("damping-robust.toml");
    let periods = d.shaper_in_periods();
    for zeta in [0.05, 0.15] {
        let v = Curve::new(&periods, 2.0 * PI, zeta).value(1.0);
        assert!(v < 1e-9, "V = {v:e} at the model frequency, damping {zeta}");
    }
    // ZVD's own shaper is far from zero at damping 0.15: the extra zero matters.
    let zvd = families::zvd(0.05).unwrap();
    assert!(Curve::new(&zvd, 2.0 * PI, 0.15).value(1.0) > 1e-3);
}

#[test]
fn um_zv_spec() {
    let (_, d) = design("um-zv.toml");
    let s = d.shaper_in_periods();
    let expected = Shaper::from_parts(&[0.0, 1.0 / 6.0, 1.0 / 3.0], &[1.0, -1.0, 1.0]).unwrap();
    assert_same_shaper("um-zv", &s, &expected, 1e-10);
}

/// Every shipped spec parses and opens with a comment; every curve-only spec
/// designs and passes its certificate (new files are covered automatically).
#[test]
fn every_shipped_curve_spec_designs() {
    let mut curve_specs = 0;
    let mut files: Vec<PathBuf> = std::fs::read_dir(specs_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let text = std::fs::read_to_string(path).unwrap();
        assert!(
            text.starts_with('#'),
            "{name} does not open with a comment explaining it"
        );
        let spec = spec::load(path).unwrap_or_else(|e| panic!("{name}: {e}"));
        if spec.bands.is_empty() {
            design(&name);
            curve_specs += 1;
        }
    }
    assert!(
        curve_specs >= 12,
        "only {curve_specs} curve specs in specs/"
    );
}

/// The worked examples of docs/spec.md: each shows a shipped spec verbatim and
/// impulses that the current design reproduces (the solver line may differ).
#[test]
fn docs_spec_examples_are_current() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/spec.md")).unwrap();
    let mut examples = 0;
    for section in doc.split("\n### Example").skip(1) {
        let heading = section.lines().next().unwrap_or_default();
        let file = heading
            .split('`')
            .find(|s| s.starts_with("specs/"))
            .unwrap_or_else(|| panic!("example without a spec file: {heading}"));
        let block = |fence: &str| -> String {
            let start = section
                .find(fence)
                .unwrap_or_else(|| panic!("{file}: no {fence}"))
                + fence.len();
            let end = section[start..].find("```").unwrap() + start;
            section[start..end].trim_start_matches('\n').to_string()
        };
        let shipped = std::fs::read_to_string(root.join(file)).unwrap();
        assert_eq!(
            block("```toml"),
            shipped,
            "docs/spec.md shows a stale {file}"
        );
        let (_, d) = design(file.trim_start_matches("specs/"));
        // Impulse rows: index, time [s], time [T], amplitude.
        let rows: Vec<Vec<f64>> = block("```console")
            .lines()
            .filter_map(|l| {
                let cols: Vec<f64> = l
                    .split_whitespace()
                    .filter_map(|c| c.parse().ok())
                    .collect();
                (cols.len() == 4 && cols[0] >= 1.0 && l.trim_start().starts_with(char::is_numeric))
                    .then_some(cols)
            })
            .collect();
        assert_eq!(rows.len(), d.shaper.len(), "{file}: impulse rows {rows:?}");
        for (row, imp) in rows.iter().zip(d.shaper.impulses()) {
            assert!(
                abs_diff_eq!(row[1], imp.time, epsilon = 1e-9)
                    && abs_diff_eq!(row[3], imp.amplitude, epsilon = 1e-9),
                "{file}: docs show {row:?}, design gives {imp:?}"
            );
        }
        examples += 1;
    }
    assert!(examples >= 5, "docs/spec.md has {examples} worked examples");
}

#[test]
fn a_curve_on_a_grid_is_designed_as_its_equivalent_band() {
    let text = "[[mode]]\nfrequency = 40.0\ndamping = 0.05\n\n[curve]\nhumps = 1\nlimit = 0.05\n\n[grid]\nstep_seconds = 0.001\n";
    let spec: inshape::spec::Spec = text.parse().unwrap();
    let d = inshape::design(&spec).unwrap();
    assert!(d.notes[0].contains("equivalent band"), "{:?}", d.notes);
    // The band is where the exact EI keeps V <= 0.05 (its I(0.05)), edges
    // rounded inwards to 1e-4.
    let mut exact = spec.clone();
    exact.grid = None;
    let i = inshape::design(&exact).unwrap().certificate.insensitivity;
    let b = d.certificate.bands[0];
    assert!(
        b.ratio[0] >= i.low && b.ratio[0] - i.low < 1e-4,
        "{b:?} {i:?}"
    );
    assert!(
        b.ratio[1] <= i.high && i.high - b.ratio[1] < 1e-4,
        "{b:?} {i:?}"
    );
    // Every impulse on the 1 ms grid, and V <= 0.05 over the band by brute force.
    for t in d.shaper.times() {
        assert!(
            abs_diff_eq!(t * 1000.0, (t * 1000.0).round(), epsilon = 1e-9),
            "{t}"
        );
    }
    let w0 = 2.0 * std::f64::consts::PI * 40.0;
    for k in 0..=5000 {
        let r = b.ratio[0] + (b.ratio[1] - b.ratio[0]) * k as f64 / 5000.0;
        assert!(inshape::sensitivity::vibration(&d.shaper, r * w0, 0.05) <= 0.05 + 1e-9);
    }
}
