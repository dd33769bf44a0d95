//! A full tune: read, spectrum, peaks, fixed-family scan, mainline's tuned
//! families, custom design with its Pareto front and refinement, and the
//! recommendations, on the shipped spectrum file (the issue 21 target: under
//! 1.0 s for the whole process at load below 1.5) and on the shipped 130 s
//! resonance test (3200 Hz, 416 000 rows, gzip). Measured whole process on
//! the idle machine (load below 1, main 6e02302): 0.52 s wall for the
//! spectrum file; docs/performance.md ("Full tune") has the runs.
//!
//! `cargo bench --bench tune_full`

use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use inshape::tune::input::Columns;
use inshape::tune::{self, TuneOptions};

fn data(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(file)
}

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("tune_full");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    for (name, file) in [
        (
            "spectrum_file_load_and_tune",
            "calibration_data_x_synthetic.csv",
        ),
        ("raw_130s_load_and_tune", "raw_data_x_synthetic.csv.gz"),
    ] {
        let paths = vec![data(file)];
        group.bench_function(name, |b| {
            b.iter(|| {
                let m =
                    inshape::__bench::tune::measured::load(&paths, None, None, &Columns::default())
                        .expect("shipped data");
                let run = inshape::RunOptions::default();
                tune::tune(&m.datasets, m.peaks, &TuneOptions::default(), &run).expect("tunes")
            })
        });
    }
    group.finish();
}

criterion_group!(tune_full, benches);
criterion_main!(tune_full);
