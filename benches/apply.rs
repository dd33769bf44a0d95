//! `Shaper::apply` on a 10^7-sample command with a 5-impulse shaper, and the
//! same shift-and-add in NumPy (`benches/apply_numpy.py`) in the same run.
//!
//! `cargo bench --bench apply`; the numbers go to docs/performance.md
//! ("Applying shapers"). Target: at least 200 million samples per second.

mod common;

use std::hint::black_box;
use std::process::Command;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use inshape::__bench::families;
use inshape::shaper::Shaper;

/// Samples in the command.
const SAMPLES: usize = 10_000_000;
/// Sample step, seconds (a 10 kHz setpoint stream).
const DT: f64 = 1e-4;
/// Mode frequency the shaper is designed for, Hz (off the sample grid).
const FREQUENCY: f64 = 43.0;

/// The undamped three-hump EI (eq. 29): 5 impulses over two periods.
fn shaper() -> Shaper {
    families::three_hump_ei(0.05)
        .expect("eq. 29 at V = 5 % is a valid shaper")
        .in_seconds(FREQUENCY)
        .expect("its times in seconds at 43 Hz")
}

/// A smooth back-and-forth motion command.
fn command() -> Vec<f64> {
    (0..SAMPLES).map(|k| (k as f64 * DT * 0.7).sin()).collect()
}

fn apply(c: &mut Criterion) {
    let shaper = shaper();
    let command = command();
    let mut group = c.benchmark_group("apply");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    group.sample_size(20);
    group.measurement_time(Duration::from_secs(10));
    group.bench_function("shaper_apply_1e7_5_impulses", |b| {
        b.iter(|| black_box(shaper.apply(black_box(&command), DT).expect("dt is valid")))
    });
    let mut out = Vec::new();
    group.bench_function("shaper_apply_into_reused_buffer", |b| {
        b.iter(|| {
            shaper
                .apply_into(black_box(&command), DT, &mut out)
                .expect("dt is valid");
            black_box(&out);
        })
    });
    group.finish();
    numpy(&shaper, &command);
}

/// Runs the NumPy script on the same shaper and command and prints its
/// throughput, checking that it computes the same shaped command.
fn numpy(shaper: &Shaper, command: &[f64]) {
    let shaped = shaper.apply(command, DT).expect("dt is valid");
    let checksum: f64 = shaped.iter().sum();
    let times: Vec<String> = shaper.times().iter().map(|t| format!("{t:e}")).collect();
    let amps: Vec<String> = shaper
        .amplitudes()
        .iter()
        .map(|a| format!("{a:e}"))
        .collect();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/apply_numpy.py");
    let mut command = Command::new("python3");
    command
        .arg(script)
        .args(["--samples", &SAMPLES.to_string()])
        .args(["--dt", &format!("{DT:e}")])
        .args(["--times", &times.join(",")])
        .args(["--amplitudes", &amps.join(",")])
        .args(["--checksum", &format!("{checksum:e}")]);
    if let Some(text) = common::comparison(command) {
        print!("{text}");
    }
}

criterion_group!(benches, apply);
criterion_main!(benches);
