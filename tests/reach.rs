//! Reach: of the random valid curve specs of the property tests, the share
//! that comes back certified among those that have a solution, judged by an
//! independent multistart on the spec's own equations
//! (`common/multistart.rs`), and the typed refusals of the rest.
//!
//! The measurement is ignored in CI (minutes): run it with
//! `cargo test --release --test reach -- --ignored --nocapture`
//! (`PROPTEST_CASES` sets the count, default 300; docs/testing.md records
//! the figures).

mod common;

use std::time::{Duration, Instant};

use common::multistart::System;
use inshape::{design_with, RunOptions};
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;

/// Per design; the tests' robustness cap is 3 s on a loaded machine, the
/// measurement allows more so that it measures the search, not the load.
const TIMEOUT: Duration = Duration::from_secs(10);
/// Random starts of the reference per refused spec.
const STARTS: usize = 300;

#[test]
#[ignore = "a measurement of several minutes"]
fn certified_share_of_random_specs_that_have_a_solution() {
    let cases: usize = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let mut runner = TestRunner::deterministic();
    let strategy = common::random_specs::spec();
    let options = RunOptions::default().with_timeout(TIMEOUT);
    let (mut certified, mut missed, mut unknown) = (0, 0, 0);
    let mut codes: std::collections::BTreeMap<&'static str, usize> = Default::default();
    let start = Instant::now();
    for case in 0..cases {
        let spec = strategy.new_tree(&mut runner).expect("strategy").current();
        let t = Instant::now();
        let outcome = design_with(&spec, &options);
        let took = t.elapsed().as_secs_f64();
        let e = match outcome {
            Ok(d) => {
                assert!(
                    d.certificate.passed,
                    "a refusal must be a solve error, not an uncertified design: {:?}",
                    d.certificate.failures
                );
                certified += 1;
                continue;
            }
            Err(e) => e,
        };
        let system = System::of(&spec).expect("a curve spec");
        let reference = system.solution(STARTS, case as u64).map(|s| s.duration);
        *codes.entry(e.code()).or_default() += 1;
        match reference {
            Some(_) => missed += 1,
            None => unknown += 1,
        }
        println!(
            "case {case}: {} in {took:.1} s; reference {reference:?}; damping {} {:?} {:?}\n  {e}",
            e.code(),
            spec.reference().damping,
            spec.shaper.amplitudes,
            spec.curve
        );
    }
    let share = certified as f64 / (certified + missed) as f64;
    println!(
        "{cases} cases in {:.0} s: {certified} certified, {missed} refused with a reference solution, {unknown} refused without one; certified share of the solvable {:.1} %",
        start.elapsed().as_secs_f64(),
        100.0 * share
    );
    for (k, n) in &codes {
        println!("  {k}: {n}");
    }
    assert!(share >= 0.95, "certified share {share}");
}

/// Prints the reference's shortest solution of the spec file in
/// `REACH_SPEC` (a diagnostic for refusals the measurement lists).
#[test]
#[ignore = "a diagnostic"]
fn reference_solution_of_a_spec_file() {
    let Ok(path) = std::env::var("REACH_SPEC") else {
        return;
    };
    let text = std::fs::read_to_string(&path).expect("readable spec");
    let spec = inshape::spec::parse(&text, &path).expect("valid spec");
    let system = System::of(&spec).expect("a curve spec");
    println!("{system:?}");
    let starts = std::env::var("REACH_STARTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(STARTS);
    println!("{:#?}", system.shortest(starts, 1));
    println!(
        "{:?}",
        inshape::design(&spec).map(|d| d.shaper_in_periods())
    );
}

/// Past a fold of the n-hump family (V = 5 %, continued in damping from
/// its closed form), the design that exists there, found independently: the
/// undamped Dolph-Chebyshev form at a smaller limit `v0` (where the family
/// reaches the damping), continued in damping to `zeta` by the reference's
/// own solver, then a multistart at 5 % from random perturbations of that
/// point with the top zero moved out (past the fold the top zero sits far
/// from the notch). Continuing in the limit instead folds as well.
fn past_the_fold(humps: usize, zeta: f64, v0: f64, published: f64) {
    use inshape::spec::{CurveSpec, Mode, Spec};
    let spec = Spec::new(Mode::new(1.0, zeta)).with_curve(CurveSpec::humps(humps as u32, 0.05));
    let system = System::of(&spec).unwrap();
    let start = system.at(0.0, v0).dolph_chebyshev();
    let undamped = system.at(0.0, v0).solve(start).expect("the closed form");
    let damped = system
        .continued(undamped, (0.0, v0), (zeta, v0))
        .expect("the family at the smaller limit reaches the damping");
    let found = system
        .shortest_near(&damped, 200, 7)
        .expect("a multistart from the solution at the smaller limit");
    println!("{} of 200 starts accepted", found.accepted);
    let reference = found.duration;
    // The SciPy multistart found the same branch.
    assert!(
        (reference - published).abs() < 0.01 * published,
        "{reference}"
    );
    let d = inshape::design(&spec).expect("a certified design past the fold");
    assert!(d.certificate.passed);
    let ours = d.shaper_in_periods().duration();
    println!("{humps} humps at damping {zeta}: inshape {ours:.5} T, reference {reference:.5} T");
    assert!(
        ours <= reference * 1.01,
        "inshape {ours} vs reference {reference}"
    );
}

#[test]
fn five_humps_past_the_fold_at_damping_0_18() {
    // Issue 11: refused before ("ends near damping 0.1744"); 3.017 T exists.
    past_the_fold(5, 0.18, 0.045, 3.017);
}

#[test]
fn four_humps_past_the_fold_at_damping_0_23() {
    // Issue 11: refused before ("ends near damping 0.2185"); 2.515 T exists.
    past_the_fold(4, 0.23, 0.04, 2.515);
}
