//! A full tune on the shipped 130 s resonance test (3200 Hz, 416 000 rows,
//! gzip): read, Welch spectrum, peaks, fixed-family scan, custom design with
//! its Pareto front and recommendation. The target is under 5 s on 2 cores.
//!
//! `cargo bench --bench tune_full`

use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use inshape::tune::input::Columns;
use inshape::tune::{self, TuneOptions};

fn recording() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/raw_data_x_synthetic.csv.gz")
}

fn benches(c: &mut Criterion) {
    let paths = vec![recording()];
    let mut group = c.benchmark_group("tune_full");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(30));
    group.bench_function("raw_130s_load_and_tune", |b| {
        b.iter(|| {
            let m = inshape::__bench::tune::measured::load(&paths, None, None, &Columns::default())
                .expect("shipped data");
            let run = inshape::RunOptions::default();
            tune::tune(&m.datasets, m.peaks, &TuneOptions::default(), &run).expect("tunes")
        })
    });
    group.finish();
}

criterion_group!(tune_full, benches);
criterion_main!(tune_full);
