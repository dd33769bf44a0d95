//! Continuous-time polish of band designs (issue 11 item 3): on a `step`
//! grid the impulse times leave the grid after the grid optimum. For the SI
//! [0.6, 1.4], skewed, damping-band and two-mode specs the polished duration
//! is grid-independent (T/100 and T/200 agree within 0.1 %), no longer than
//! the grid optimum at T/200 (the library's band design with the polish
//! off), and the polished shaper meets every band in a brute-force dense
//! evaluation of eq. 1 written out here, touching the limit.

use std::f64::consts::PI;
use std::path::Path;

mod common;

use common::dense_max;
use inshape::spec::{FrequencyRange, Grid, Length, SolverOptions, Spec};
use inshape::{design, Design};

/// The four specs of the issue.
const SPECS: [&str; 4] = [
    "si-0.8.toml",
    "skewed-band.toml",
    "damping-band.toml",
    "two-mode-band.toml",
];

fn shipped(name: &str) -> Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("specs")
        .join(name);
    inshape::spec::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// `spec` on a grid of `step` periods (its maximum duration kept), with the
/// polish on or off.
fn on_grid(spec: &Spec, step: f64, polish: bool) -> Spec {
    let grid = spec.grid.unwrap_or_default();
    spec.clone()
        .with_grid(Grid {
            step: Length::Periods(step),
            ..grid
        })
        .with_solver(SolverOptions {
            polish,
            ..spec.solver
        })
}

fn periods(spec: &Spec, d: &Design) -> f64 {
    d.duration() * spec.modes[0].frequency
}

/// Largest V / limit over every band of `spec` at every damping sample
/// (the mode's damping, or the range every 0.01, at least 3 and at most 21
/// samples, plus the midpoints between them): 20001 evenly spaced
/// frequencies per band and damping, then golden-section refinement of each
/// grid maximum. Times in reference periods, V by eq. 1 with the real last
/// impulse.
fn dense_peak(spec: &Spec, times: &[f64], amps: &[f64]) -> f64 {
    let f0 = spec.modes[0].frequency;
    let mut peak: f64 = 0.0;
    for band in &spec.bands {
        let fm = spec.modes[band.mode].frequency;
        let w0 = 2.0 * PI * fm / f0;
        let [lo, hi] = match band.at {
            FrequencyRange::Ratio(r) => r,
            FrequencyRange::Hertz([a, b]) => [a / fm, b / fm],
        };
        let dampings: Vec<f64> = match band.damping {
            None => vec![spec.modes[band.mode].damping],
            Some([a, b]) => {
                let n = (((b - a) / 0.01).ceil() as usize + 1).clamp(3, 21);
                // Every sample and every midpoint: 2n - 1 dampings.
                (0..2 * n - 1)
                    .map(|k| a + (b - a) * k as f64 / (2 * n - 2) as f64)
                    .collect()
            }
        };
        for z in dampings {
            let (_, v) = dense_max(times, amps, w0, z, (lo, hi), 20001);
            peak = peak.max(v / band.limit);
        }
    }
    peak
}

#[test]
fn polished_band_designs_are_grid_independent_and_no_longer_than_the_fine_grid() {
    for name in SPECS {
        let spec = shipped(name);
        // The grid optimum at T/200, from the band design with the polish off.
        let fine_grid = on_grid(&spec, 0.005, false);
        let grid = periods(&fine_grid, &design(&fine_grid).unwrap());
        let mut polished = Vec::new();
        for step in [0.01, 0.005] {
            let s = on_grid(&spec, step, true);
            let d = design(&s).unwrap_or_else(|e| panic!("{name} at {step}: {e}"));
            assert!(d.certificate.passed, "{name}: {:?}", d.certificate.failures);
            assert!(
                d.notes.iter().any(|n| n.contains("off the grid")),
                "{name}: {:?}",
                d.notes
            );
            let t = periods(&s, &d);
            // The polished shaper is off the grid and meets every band.
            let times: Vec<f64> = d
                .shaper
                .times()
                .iter()
                .map(|x| x * s.modes[0].frequency)
                .collect();
            let off = times
                .iter()
                .any(|x| (x / step - (x / step).round()).abs() > 1e-6);
            assert!(off, "{name} at {step}: {times:?}");
            let peak = dense_peak(&s, &times, &d.shaper.amplitudes());
            assert!(peak <= 1.0 + 1e-9, "{name} at {step}: V / limit = {peak}");
            // And it ends at the limit (the polish's last stage aims at 1e-9
            // below it), where the damping is one value the scan covers.
            if s.bands.iter().all(|b| b.damping.is_none()) {
                assert!(peak >= 1.0 - 2e-8, "{name} at {step}: V / limit = {peak}");
            }
            assert!(
                t <= grid + 1e-12,
                "{name} at {step}: {t} > grid optimum {grid}"
            );
            polished.push(t);
        }
        let change = (polished[0] - polished[1]).abs() / polished[1];
        assert!(
            change < 1e-3,
            "{name}: {} at T/100, {} at T/200 ({:.3} %)",
            polished[0],
            polished[1],
            100.0 * change
        );
    }
}

#[test]
fn the_polish_can_be_turned_off_and_sample_grids_keep_their_samples() {
    // With `polish = false` the SI design is the merged grid design of
    // T/100 (1.71 T, docs/bands.md); with the polish it is shorter.
    let spec = shipped("si-0.8.toml");
    let off = on_grid(&spec, 0.01, false);
    let d_off = design(&off).unwrap();
    assert!((periods(&off, &d_off) - 1.71).abs() < 1e-9);
    assert!(d_off.notes.is_empty(), "{:?}", d_off.notes);
    let d_on = design(&spec).unwrap();
    assert!(periods(&spec, &d_on) < 1.71 - 1e-3);
    // A controller's sample grid (`step_seconds`) is never polished.
    let sampled = shipped("sample-grid-1khz.toml");
    let d = design(&sampled).unwrap();
    assert!(d.notes.is_empty(), "{:?}", d.notes);
    for t in d.shaper.times() {
        assert!((t / 0.001 - (t / 0.001).round()).abs() < 1e-9, "{t}");
    }
}
