//! Speed of the tune's design half: the fixed-family scan on a realistic
//! spectrum (two modes and noise on the resonance test's 1.5625 Hz bins), the
//! whole tune including the custom design and its Pareto front, and the same
//! fixed-family scan in NumPy (`benches/compare_tune_numpy.py`) in the same
//! run. Targets: the scan at least 20 times faster than NumPy, the whole tune
//! under 5 s on 2 cores.

mod common;

use std::hint::black_box;
use std::process::Command;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};

use inshape::__bench::tune::measures::Scorer;
use inshape::__bench::tune::peaks::Peak;
use inshape::__bench::tune::scan;
use inshape::__bench::tune::scan::Limits;
use inshape::firmware::klipper::FixedFamily;
use inshape::tune::{tune, Spectrum, TuneOptions};

/// |H|^2 of modes at 38 Hz (z = 0.07) and 57 Hz (z = 0.1) with 20 % seeded
/// multiplicative noise, on bins k * 1.5625 Hz up to 200 Hz.
fn spectrum() -> Spectrum {
    let mut rng = rand::rngs::StdRng::seed_from_u64(2026);
    let frequency_hz: Vec<f64> = (1..=128).map(|k| k as f64 * 1.5625).collect();
    let psd = frequency_hz
        .iter()
        .map(|&f| {
            let (mut re, mut im) = (0.0, 0.0);
            for (fm, z, w) in [(38.0, 0.07, 1.0), (57.0, 0.1, 0.8)] {
                let r: f64 = f / fm;
                let (a, b) = (1.0 - r * r, 2.0 * z * r);
                re += w * a / (a * a + b * b);
                im -= w * b / (a * a + b * b);
            }
            (re * re + im * im) * (1.0 + 0.2 * (rng.random::<f64>() - 0.5))
        })
        .collect();
    Spectrum { frequency_hz, psd }
}

fn peaks() -> Vec<Peak> {
    [(38.0, 0.07), (57.0, 0.1)]
        .iter()
        .map(|&(frequency_hz, damping)| Peak::new(frequency_hz, damping, 0.01, 1.0))
        .collect()
}

fn benches(c: &mut Criterion) {
    let spec = spectrum();
    let scorer = Scorer::new(std::slice::from_ref(&spec)).expect("valid spectrum");
    let mut group = c.benchmark_group("tune");
    group.sample_size(20);
    group.bench_function("fixed_family_scan", |b| {
        b.iter(|| {
            black_box(
                scan::scan(&scorer, &FixedFamily::DEFAULT_SCAN, &Limits::default()).expect("scan"),
            )
        })
    });
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(60));
    let (options, run) = (TuneOptions::default(), inshape::RunOptions::default());
    group.bench_function("whole_tune_with_pareto", |b| {
        b.iter(|| {
            let tuned = tune(std::slice::from_ref(&spec), peaks(), &options, &run);
            black_box(tuned.expect("tune"))
        })
    });
    group.finish();
    numpy(&spec, &scorer);
}

/// Times the Rust scan (best of 20), then runs the NumPy script on the same
/// spectrum and prints both, the ratio and whether the picks agree.
fn numpy(spec: &Spectrum, scorer: &Scorer) {
    let mut best = f64::INFINITY;
    let mut pick = None;
    for _ in 0..20 {
        let start = Instant::now();
        let fixed =
            scan::scan(scorer, &FixedFamily::DEFAULT_SCAN, &Limits::default()).expect("scan");
        best = best.min(start.elapsed().as_secs_f64());
        pick = fixed.map(|f| f.pick);
    }
    let Some(pick) = pick else { return };
    println!(
        "rust fixed-family scan: {:.2} ms (best of 20), pick {} at {:.1} Hz",
        best * 1e3,
        pick.family,
        pick.frequency_hz
    );
    let mut csv = String::from("freq,psd\n");
    for (f, p) in spec.frequency_hz.iter().zip(&spec.psd) {
        csv.push_str(&format!("{f:?},{p:?}\n"));
    }
    // Removed when it drops, after the script has read it.
    let file = tempfile::Builder::new()
        .prefix("inshape-tune-bench-")
        .suffix(".csv")
        .tempfile()
        .and_then(|mut f| std::io::Write::write_all(&mut f, csv.as_bytes()).map(|()| f));
    let file = match file {
        Ok(f) => f,
        Err(e) => {
            eprintln!("numpy comparison skipped: cannot write the spectrum: {e}");
            return;
        }
    };
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/compare_tune_numpy.py");
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let mut command = Command::new(python);
    command
        .arg(script)
        .arg("--spectrum")
        .arg(file.path())
        .args(["--rust-seconds", &format!("{best:e}")])
        .args([
            "--pick",
            &format!("{}@{:.1}", pick.family, pick.frequency_hz),
        ]);
    if let Some(text) = common::comparison(command) {
        print!("{text}");
    }
}

criterion_group!(tune_benches, benches);
criterion_main!(tune_benches);
