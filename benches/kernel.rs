//! Dense evaluation of V: the uniform-grid kernel against direct evaluation
//! (one complex exponential per impulse and point) and against NumPy
//! (`benches/kernel_numpy.py`, run in the same invocation), on 10^6
//! frequencies of a 7-impulse shaper, plus the certificate's 2001-point band.
//!
//! `cargo bench --bench kernel`; figures in docs/performance.md. Target
//! (issue 12): at least 20 times faster than NumPy on the 10^6 points.

mod common;

use std::f64::consts::PI;
use std::hint::black_box;
use std::process::Command;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use inshape::__bench::families;
use inshape::kernel::{Kernel, UniformGrid};
use inshape::sensitivity::Curve;
use inshape::shaper::Shaper;

/// Frequencies of the long grid.
const POINTS: usize = 1_000_000;
/// Damping of the evaluated curve.
const DAMPING: f64 = 0.1;

/// ZVD with five derivatives at 10 % damping: 7 impulses over 3 periods.
fn shaper() -> Shaper {
    families::zvd_family(5, DAMPING).expect("the ZVD family exists at 10 % damping")
}

/// Ratios 0 to 20 of the mode, as angular frequencies (radians per period).
fn grid() -> UniformGrid {
    UniformGrid::spanning(0.0, 20.0, POINTS).scaled(2.0 * PI)
}

fn kernel(c: &mut Criterion) {
    let shaper = shaper();
    let (times, amps) = (shaper.times(), shaper.amplitudes());
    let mut kernel = Kernel::with_impulses(&times, &amps, shaper.duration(), DAMPING);
    let mut out = vec![0.0; POINTS];
    let mut group = c.benchmark_group("kernel");
    group.throughput(Throughput::Elements(POINTS as u64));
    group.sample_size(20);
    group.measurement_time(Duration::from_secs(5));
    group.bench_function("vibration_1e6_7_impulses", |b| {
        b.iter(|| {
            kernel.vibration(black_box(grid()), &mut out);
            black_box(&out);
        })
    });
    let curve = Curve::new(&shaper, 2.0 * PI, DAMPING);
    group.sample_size(10);
    group.bench_function("direct_1e6_7_impulses", |b| {
        b.iter(|| {
            let step = 20.0 / (POINTS - 1) as f64;
            for (k, o) in out.iter_mut().enumerate() {
                *o = curve.value(black_box(k as f64 * step));
            }
            black_box(&out);
        })
    });
    group.finish();

    // The certificate's dense pass over one band: 2001 points of V and slope.
    let mut group = c.benchmark_group("kernel_band");
    let band = UniformGrid::spanning(0.6, 1.4, 2001).scaled(2.0 * PI);
    let (mut values, mut slopes) = (vec![0.0; 2001], vec![0.0; 2001]);
    group.bench_function("vibration_and_slope_2001", |b| {
        b.iter(|| {
            kernel.vibration_and_slope(black_box(band), &mut values, &mut slopes);
            black_box((&values, &slopes));
        })
    });
    group.bench_function("direct_vibration_and_slope_2001", |b| {
        b.iter(|| {
            for k in 0..2001 {
                let r = 0.6 + 0.8 * k as f64 / 2000.0;
                values[k] = curve.value(black_box(r));
                slopes[k] = curve.slope_squared(r);
            }
            black_box((&values, &slopes));
        })
    });
    group.finish();
    numpy(&shaper, &mut kernel);
}

/// Best of `runs` wall-clock times of `f`, seconds.
fn best_of(runs: usize, mut f: impl FnMut()) -> f64 {
    (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Runs the NumPy script on the same curve and grid, and prints both times
/// and their ratio (each the best of several runs, taken back to back).
fn numpy(shaper: &Shaper, kernel: &mut Kernel) {
    let grid = grid();
    let mut out = vec![0.0; POINTS];
    let rust = best_of(20, || kernel.vibration(grid, &mut out));
    let checksum: f64 = out.iter().sum();
    let list = |v: Vec<f64>| {
        v.iter()
            .map(|x| format!("{x:e}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/kernel_numpy.py");
    let mut command = Command::new("python3");
    command
        .arg(script)
        .args(["--times", &list(shaper.times())])
        .args(["--amplitudes", &list(shaper.amplitudes())])
        .args(["--damping", &format!("{DAMPING:e}")])
        .args(["--start", &format!("{:e}", grid.start)])
        .args(["--step", &format!("{:e}", grid.step)])
        .args(["--points", &POINTS.to_string()])
        .args(["--checksum", &format!("{checksum:e}")]);
    let Some(text) = common::comparison(command) else {
        return;
    };
    print!("{text}");
    let numpy = text
        .lines()
        .find_map(|l| l.strip_prefix("numpy_seconds "))
        .and_then(|s| s.trim().parse::<f64>().ok());
    println!(
        "inshape kernel: {:.3} ms for 10^6 points of V, 7 impulses",
        rust * 1e3
    );
    if let Some(numpy) = numpy {
        println!(
            "numpy: {:.1} ms; ratio numpy / inshape: {:.1}x (target >= 20x)",
            numpy * 1e3,
            numpy / rust
        );
    }
}

criterion_group!(benches, kernel);
criterion_main!(benches);
