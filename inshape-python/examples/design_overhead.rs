//! The Rust side of `benches/bench_python.py`'s call-overhead measurement:
//! the mean time of the library calls that `inshape.builtin("zv", 50.0)` and
//! `inshape.design(specs/two-hump-ei.toml text)` make, and of a request the
//! library rejects at once, in microseconds.
//!
//! cargo run --release -p inshape-python --example design_overhead

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use inshape::builtin::{builtin_with, BuiltinRequest, Family};
use inshape::RunOptions;

/// The best of five batches' mean time of `f`, in microseconds (the best
/// batch is the one least disturbed by other work on the machine).
fn mean_micros(n: u32, mut f: impl FnMut()) -> f64 {
    f(); // warm up
    (0..5)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..n {
                f();
            }
            start.elapsed().as_secs_f64() * 1e6 / f64::from(n)
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let request = BuiltinRequest::new(Family::Zv, 50.0);
    let zv = mean_micros(2000, || {
        black_box(builtin_with(black_box(&request), RunOptions::default()).ok());
    });
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/two-hump-ei.toml");
    let text = std::fs::read_to_string(&path).expect("the shipped spec");
    let ei2 = mean_micros(500, || {
        let spec = inshape::spec::parse(black_box(&text), "<string>").ok();
        black_box(spec.map(|s| inshape::design_with(&s, &RunOptions::default()).ok()));
    });
    // Rejected before any work: what is left of a Python call is its overhead.
    let rejected = BuiltinRequest::new(Family::Zv, -1.0);
    let reject = mean_micros(20000, || {
        black_box(builtin_with(black_box(&rejected), RunOptions::default()).err());
    });
    println!("rust builtin zv: {zv:.2} us");
    println!("rust design two-hump-ei (parse + design): {ei2:.2} us");
    println!("rust builtin zv at -1 Hz (rejected): {reject:.3} us");
}
