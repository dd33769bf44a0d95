//! The certificate alone, per shipped spec: each spec's design is made once,
//! then `certify_shaper` holds it to the spec (requirements from the spec,
//! the band bound over every band's ratio x damping region, the curve scan,
//! the pinned residuals and rules). Issue 20 gives it 5 ms per shipped spec;
//! the figures are in docs/performance.md.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};

use inshape::{certify_shaper, design, Error, RunOptions};

fn shipped() -> Vec<(String, inshape::spec::Spec)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("specs/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            (name, inshape::spec::load(&p).expect("a shipped spec"))
        })
        .collect()
}

fn certificates(c: &mut Criterion) {
    let mut group = c.benchmark_group("certify");
    group.sample_size(20);
    for (name, spec) in shipped() {
        let shaper = match design(&spec) {
            Ok(d) => d.shaper,
            Err(Error::NotCertified(d)) => d.shaper,
            Err(_) => continue,
        };
        let valid = spec.validated().expect("valid");
        let options = RunOptions::default();
        group.bench_function(&name, |b| {
            b.iter(|| black_box(certify_shaper(&valid, &shaper, &options).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, certificates);
criterion_main!(benches);
