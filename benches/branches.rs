//! Branch-search benchmarks: the full design (branch search, then each
//! branch certified over its own zeros) of the rows of issue 11, which must
//! stay interactive (under 1 s each on 2 cores). Figures are recorded in
//! docs/performance.md.

use criterion::{criterion_group, criterion_main, Criterion};
use inshape::spec::{AtModel, CurveSpec, Mode, Spec, ZeroSpec};
use std::hint::black_box;
use std::time::Duration;

fn rows() -> Vec<(&'static str, Spec)> {
    let two = || CurveSpec::humps(2, 0.05);
    vec![
        (
            "2 humps, zero at 2.7",
            Spec::new(Mode::new(1.0, 0.0)).with_curve(two().with_zero(ZeroSpec::ratio(2.7))),
        ),
        (
            "2 humps, damping 0.05, zero at 3 (0.02)",
            Spec::new(Mode::new(1.0, 0.05))
                .with_curve(two().with_zero(ZeroSpec::ratio(3.0).with_damping(0.02))),
        ),
        (
            "2 humps, zeros at 2.5 and 4",
            Spec::new(Mode::new(1.0, 0.0)).with_curve(
                two()
                    .with_zero(ZeroSpec::ratio(2.5))
                    .with_zero(ZeroSpec::ratio(4.0)),
            ),
        ),
        (
            "skewed 2+1, damping 0.05, zero at 3",
            Spec::new(Mode::new(1.0, 0.05)).with_curve(
                CurveSpec::skewed(2, 1, AtModel::Zero, 0.05).with_zero(ZeroSpec::ratio(3.0)),
            ),
        ),
        (
            "3 humps, damping 0.05, zero at 2.7",
            Spec::new(Mode::new(1.0, 0.05))
                .with_curve(CurveSpec::humps(3, 0.05).with_zero(ZeroSpec::ratio(2.7))),
        ),
        (
            "5 humps, damping 0.18 (past the fold)",
            Spec::new(Mode::new(1.0, 0.18)).with_curve(CurveSpec::humps(5, 0.05)),
        ),
        (
            "4 humps, damping 0.23 (past the fold)",
            Spec::new(Mode::new(1.0, 0.23)).with_curve(CurveSpec::humps(4, 0.05)),
        ),
    ]
}

fn branch_search(c: &mut Criterion) {
    let mut group = c.benchmark_group("branch search (design)");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    for (name, spec) in rows() {
        group.bench_function(name, |b| {
            b.iter(|| inshape::design(black_box(&spec)).expect("certified"))
        });
    }
    group.finish();
}

criterion_group!(benches, branch_search);
criterion_main!(benches);
