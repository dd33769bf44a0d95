//! Reading and analysing a full resonance test: 130 s at 3200 Hz (416 000
//! rows of Klipper's raw format). The whole `tune` must take under 5 s; this
//! part should take well under 1 s.
//!
//! `cargo bench --bench tune_input`

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use inshape::__bench::tune::input::{parse, write_klipper_raw, Columns, InputFile};
use inshape::__bench::tune::spectrum::{PsdChoice, RecordingSpectrum};
use inshape::__bench::tune::synth::{record, Synthesis};
use inshape::firmware::Axis;
use inshape::sim::{Plant, PlantMode};

fn full_test_text() -> String {
    let plant = Plant::new(vec![
        PlantMode::from_hertz(38.0, 0.08)
            .unwrap()
            .with_gain(0.6)
            .unwrap(),
        PlantMode::from_hertz(61.0, 0.12)
            .unwrap()
            .with_gain(0.4)
            .unwrap(),
    ])
    .unwrap();
    let recording = record(&plant, &Synthesis::new(Axis::X, 1)).unwrap();
    let mut bytes = Vec::new();
    write_klipper_raw(&recording, &mut bytes).unwrap();
    String::from_utf8(bytes).unwrap()
}

fn bench(c: &mut Criterion) {
    let text = full_test_text();
    assert_eq!(text.lines().count(), 416_001);
    let mut group = c.benchmark_group("tune_input");
    group.sample_size(10);
    group.bench_function("parse_130s_3200hz", |b| {
        b.iter(|| parse("raw_data_x.csv", &text, &Columns::Klipper).unwrap())
    });
    group.bench_function("parse_and_welch_130s_3200hz", |b| {
        b.iter(|| {
            let InputFile::Recording(r) =
                parse("raw_data_x.csv", &text, &Columns::Klipper).unwrap()
            else {
                unreachable!()
            };
            RecordingSpectrum::of(&r)
                .unwrap()
                .normalised(PsdChoice::Xyz)
        })
    });
    // From the shipped gzip file to identified peaks, as `inshape tune` starts.
    let shipped =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/raw_data_x_synthetic.csv.gz");
    group.bench_function("load_shipped_gz_with_peaks", |b| {
        b.iter(|| {
            inshape::__bench::tune::measured::load(
                std::slice::from_ref(&shipped),
                None,
                None,
                &Columns::Klipper,
            )
            .unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
