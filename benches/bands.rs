//! Band synthesis speed: the certified minimum-duration SI design of issue 4
//! (band [0.6, 1.4], V = 5 %, undamped, step T/100), the same through the
//! conic path alone, and one clarabel solve of its size. Figures are in
//! docs/performance.md; `benches/compare_scipy.py` times SciPy on the same
//! problem.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};

use inshape::__bench::band::{
    grid_times, BandAmplitudes, BandObjective, BandProblem, BandRegion, GridUse, PeakProgram,
    Sample,
};
use inshape::__bench::conic::{solve, ConicSettings};
use inshape::spec::{Band, Grid, Length, Method, Mode, SolverOptions, Spec};

fn si_spec(method: Method) -> Spec {
    Spec::new(Mode::new(50.0, 0.0))
        .with_band(Band::ratio(0.6, 1.4, 0.05))
        .with_grid(Grid {
            step: Length::Periods(0.01),
            max_duration: Length::Periods(4.0),
        })
        .with_solver(SolverOptions {
            method,
            ..SolverOptions::default()
        })
}

fn one_socp() -> PeakProgram {
    let problem = BandProblem {
        bands: vec![BandRegion {
            mode_ratio: 1.0,
            low: 0.6,
            high: 1.4,
            dampings: vec![0.0],
            limit: 0.05,
        }],
        step: 0.01,
        max_points: 400,
        amplitudes: BandAmplitudes::Positive,
        objective: BandObjective::Duration,
        grid_use: GridUse::Merge,
    };
    // The design's final size: 172 grid points, 16 samples.
    let samples: Vec<Sample> = inshape::__bench::sensitivity::grid(0.6, 1.4, 16)
        .map(|ratio| Sample {
            band: 0,
            ratio,
            damping: 0.0,
        })
        .collect();
    let mut program = PeakProgram::new(grid_times(0.01, 171), problem.amplitudes, None);
    program.extend(&problem, &samples);
    program
}

fn bands(c: &mut Criterion) {
    let auto = si_spec(Method::Auto);
    let conic = si_spec(Method::Conic);
    c.bench_function("si [0.6, 1.4] certified design (auto)", |b| {
        b.iter(|| inshape::design(black_box(&auto)).unwrap())
    });
    c.bench_function("si [0.6, 1.4] certified design (conic)", |b| {
        b.iter(|| inshape::design(black_box(&conic)).unwrap())
    });
    let program = one_socp().program();
    c.bench_function("one SOCP, 172 columns, 16 cones", |b| {
        b.iter(|| solve(black_box(&program), ConicSettings::default()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bands
}
criterion_main!(benches);
