//! Parallel families and batches give the same numbers, in the same order,
//! for any number of threads: a sweep or batch run in rayon pools of 1, 2
//! and 3 threads must agree to the bit, and with one-at-a-time evaluation.

mod common;

use inshape::__bench::consts::SWEEP_CHUNK as CHUNK;
use inshape::builtin::Family;
use inshape::shaper::Shaper;
use inshape::spec::{CurveSpec, Mode, Spec};
use inshape::sweep::{self, SweepRequest};
use inshape::RunOptions;

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(f)
}

#[test]
fn sweeps_are_bit_identical_for_any_thread_count() {
    // Two limits x (31 rows + 30 midpoints): 122 members in 8 chunks.
    let mut req = SweepRequest::new(Family::Ei(2), (0..=30).map(|k| 0.005 * k as f64).collect());
    req.limits = vec![0.03, 0.05];
    let run = |threads| {
        in_pool(threads, || {
            let last = std::sync::Arc::new(std::sync::Mutex::new((0, 0)));
            let seen = last.clone();
            let options = inshape::RunOptions::default().on_progress(move |p| {
                if let inshape::Progress::Members { done, total } = *p {
                    *seen.lock().unwrap() = (done, total);
                }
            });
            let sweeps = sweep::sweep(&req, &options).unwrap();
            let last = *last.lock().unwrap();
            (sweeps, last)
        })
    };
    let (one, progress) = run(1);
    assert_eq!(progress, (122, 122));
    // 61 members per limit: several chunks each.
    assert_eq!(61usize.div_ceil(CHUNK), 4);
    for threads in [2, 3] {
        let (other, _) = run(threads);
        assert_eq!(one, other, "{threads} threads");
    }
    // Every member is the family's certified member at its damping.
    for s in &one {
        assert_eq!(s.rows.len(), 31);
        assert!(s.rows.iter().all(|r| r.certificate.passed));
    }
}

#[test]
fn fits_are_bit_identical_for_any_thread_count() {
    let req = SweepRequest::new(Family::Ei(1), (0..=20).map(|k| 0.01 * k as f64).collect());
    let sweeps = sweep::sweep(&req, &inshape::RunOptions::default()).unwrap();
    let one = in_pool(1, || sweeps[0].fit(3).unwrap());
    let two = in_pool(2, || sweeps[0].fit(3).unwrap());
    assert_eq!(one, two);
    assert_eq!(one.checked.len(), 41);
}

#[test]
fn batch_certificates_are_the_single_ones_in_order() {
    let spec = Spec::new(Mode::new(50.0, 0.05)).with_curve(CurveSpec::humps(2, 0.05));
    let options = RunOptions::default();
    // The design itself and stretched copies (the longer ones fail).
    let design = inshape::design(&spec).unwrap().shaper;
    let shapers: Vec<Shaper> = (0..12)
        .map(|k| {
            let stretch = 1.0 + 0.004 * k as f64;
            let times: Vec<f64> = design.times().iter().map(|t| t * stretch).collect();
            Shaper::from_parts(&times, &design.amplitudes()).unwrap()
        })
        .collect();
    let single: Vec<_> = shapers
        .iter()
        .map(|s| inshape::certify_shaper(&spec, s, &options).unwrap())
        .collect();
    for threads in [1, 2, 3] {
        // Progress: one `Certifying` per shaper, whichever thread runs it.
        let told = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let count = told.clone();
        let counted = RunOptions::default().on_progress(move |p| {
            if matches!(p, inshape::Progress::Certifying) {
                count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        });
        let batch = in_pool(threads, || {
            inshape::certify_shapers(&spec, &shapers, &counted)
        });
        assert_eq!(batch.unwrap(), single, "{threads} threads");
        let told = told.load(std::sync::atomic::Ordering::Relaxed);
        assert_eq!(told, shapers.len(), "{threads} threads");
    }
    assert!(single[0].passed && !single[11].passed);
}

#[test]
fn branch_searches_are_bit_identical_for_any_thread_count() {
    // The search solves its seeds on every thread of the pool and records
    // them in order: the design (which prunes against its bound) and the
    // census must not depend on the width. Issue 11's rows with an extra
    // zero (the shipped second-mode-zero.toml among them).
    let specs = &common::zero_rows::specs()[..2];
    let options = RunOptions::default();
    for spec in specs {
        let run = |threads| {
            in_pool(threads, || {
                let design = inshape::design(spec).unwrap();
                let census = inshape::branches::branches(spec, &options).unwrap();
                (design, census)
            })
        };
        let (one, census) = run(1);
        assert!(one.certificate.passed);
        assert!(census.len() >= 2, "{} branches", census.len());
        assert_eq!(one.shaper, census[0].design.shaper);
        for threads in [2, 3] {
            assert_eq!(
                run(threads),
                (one.clone(), census.clone()),
                "{threads} threads"
            );
        }
    }
}
