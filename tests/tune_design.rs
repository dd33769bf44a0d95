//! The fixed families, the calibration's selection rules, the custom design and
//! the tune result.

use std::f64::consts::PI;

use inshape::tune::custom::{self, DesignSpectrum, Goal, TimingGrid};
use inshape::tune::klipper::FixedFamily;
use inshape::tune::measures::Scorer;
use inshape::tune::scan;
use inshape::tune::Spectrum;
use rand::{Rng, SeedableRng};

/// |H(f)|^2 of a sum of damped second-order modes (unit static gain each,
/// weights `w`) on 1.5625 Hz bins to 200 Hz, times (1 + noise) with seeded
/// uniform noise of the given relative size.
fn modal_spectrum(modes: &[(f64, f64, f64)], noise: f64, seed: u64) -> Spectrum {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let frequency_hz: Vec<f64> = (1..=128).map(|k| k as f64 * 1.5625).collect();
    let psd = frequency_hz
        .iter()
        .map(|&f| {
            let (mut re, mut im) = (0.0, 0.0);
            for &(fm, z, w) in modes {
                let r = f / fm;
                // H = w / (1 - r^2 + 2 i z r)
                let (a, b) = (1.0 - r * r, 2.0 * z * r);
                let d = a * a + b * b;
                re += w * a / d;
                im -= w * b / d;
            }
            (re * re + im * im) * (1.0 + noise * (rng.random::<f64>() - 0.5))
        })
        .collect();
    Spectrum { frequency_hz, psd }
}

#[test]
fn probe_design() {
    let spec = modal_spectrum(&[(42.0, 0.08, 1.0), (61.0, 0.1, 0.7)], 0.1, 1);
    let scorer = Scorer::new(std::slice::from_ref(&spec)).unwrap();
    let fixed = scan::scan(&scorer, &FixedFamily::DEFAULT_SCAN)
        .unwrap()
        .unwrap();
    let pick = fixed
        .pick
        .family
        .shaper(fixed.pick.frequency_hz, 0.1)
        .unwrap();
    let m = scorer.measure(&pick).unwrap();
    eprintln!("fixed {:?} {m:?}", fixed.pick);
    let t = std::time::Instant::now();
    let ds = DesignSpectrum::new(std::slice::from_ref(&spec), 0.03).unwrap();
    let grid = TimingGrid::for_lowest_peak(42.0);
    let d = custom::design(&ds, &scorer, &grid, &m, 12, &custom::Control::default()).unwrap();
    eprintln!(
        "design {:?} solves {} c {}",
        t.elapsed(),
        d.solves,
        d.centroid_s
    );
    for (c, v) in &d.centroid_scan {
        eprint!("({:.4} {:.4}) ", c, v);
    }
    eprintln!();
    for p in &d.front {
        eprintln!(
            "n={} claimed ({:.4} {:.4}) cert {:?}",
            p.shaper.len(),
            p.solution.claimed_vibrations_centroid,
            p.solution.claimed_smoothing_mm,
            p.measures
        );
    }
}

#[test]
fn probe_iters() {
    use inshape::solve::conic::{solve, ConicSettings};
    let spec = modal_spectrum(&[(42.0, 0.08, 1.0), (61.0, 0.1, 0.7)], 0.1, 1);
    let ds = DesignSpectrum::new(std::slice::from_ref(&spec), 0.03).unwrap();
    let grid = TimingGrid::for_lowest_peak(42.0);
    let c = grid.duration() * 0.4;
    let p = custom::program(
        &ds,
        &grid.times,
        c,
        Goal::MinVibrations { smoothing_mm: 0.13 },
    );
    for tol in [1e-7, 1e-6, 1e-5] {
        let mut set = ConicSettings::default();
        set.tolerance = tol;
        let t = std::time::Instant::now();
        let mut it = 0;
        let mut obj = 0.0;
        for _ in 0..10 {
            let out = solve(&p, set);
            it = out.iterations;
            obj = out.objective;
        }
        eprintln!(
            "cols {} tol {tol} per solve {:?} iters {it} obj {obj}",
            grid.times.len(),
            t.elapsed() / 10
        );
    }
}
