//! Exact-path benchmarks: one damped three-hump EI solve at zeta = 0.2
//! (continuation from the undamped closed form included), and a 301-point
//! zeta sweep of the two-hump EI. Figures are recorded in docs/performance.md.

use criterion::{criterion_group, criterion_main, Criterion};
use inshape::__bench::solve_exact;
use inshape::__bench::{compile, Model};
use inshape::__bench::{ExactProblem, Seed};
use inshape::spec::{CurveSpec, Mode, Spec};
use std::hint::black_box;

fn problem(humps: u32, zeta: f64) -> ExactProblem {
    let spec = Spec::new(Mode::new(1.0, zeta)).with_curve(CurveSpec::humps(humps, 0.05));
    match compile(&spec) {
        Ok(Model::Exact(p)) => p,
        other => panic!("expected an exact model, got {other:?}"),
    }
}

fn three_hump_damped(c: &mut Criterion) {
    let p = problem(3, 0.2);
    c.bench_function("solve three-hump EI, zeta 0.2 (with continuation)", |b| {
        b.iter(|| solve_exact(black_box(&p), None).expect("solves"))
    });
}

/// Each member warm-starts from the previous one (continuation in zeta).
fn two_hump_sweep(c: &mut Criterion) {
    let problems: Vec<ExactProblem> = (0..=300).map(|i| problem(2, i as f64 * 0.001)).collect();
    c.bench_function("sweep two-hump EI, zeta 0..0.3, 301 members", |b| {
        b.iter(|| {
            let mut previous = solve_exact(&problems[0], None).expect("solves");
            let mut prev_model = problems[0].model.clone();
            for p in &problems[1..] {
                let x = prev_model.pack(
                    &previous.point.times,
                    &previous.point.amplitudes,
                    &previous.point.frequencies,
                );
                let warm = ExactProblem {
                    seeds: vec![Seed {
                        start: Some(prev_model.clone()),
                        x,
                    }],
                    ..p.clone()
                };
                previous = solve_exact(&warm, None).expect("solves");
                prev_model = p.model.clone();
            }
            black_box(previous)
        })
    });
}

criterion_group!(benches, three_hump_damped, two_hump_sweep);
criterion_main!(benches);
