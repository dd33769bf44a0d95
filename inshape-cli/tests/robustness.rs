//! Property tests: random valid specs and random mutations of the shipped
//! specs, through the library entry point and the built binary. Whatever the
//! input: no panic, no NaN, every success certified, every failure a typed
//! error with a stable code.
//!
//! Case counts are bounded for CI; `PROPTEST_CASES=N` raises them (see
//! docs/testing.md for the longer runs and their counts).

mod common;
#[path = "../../tests/common/random_specs.rs"]
mod random_specs;
use random_specs::spec;
use std::time::Duration;

use inshape::{design_with, Error, RunOptions};
use proptest::prelude::*;
use proptest::strategy::ValueTree;

const TIMEOUT: Duration = Duration::from_secs(3);

fn options() -> RunOptions {
    RunOptions::default().with_timeout(TIMEOUT)
}

/// The outcome of one design must be a certified shaper or a typed error.
fn check_outcome(result: Result<inshape::Design, Error>) -> Result<(), TestCaseError> {
    match result {
        Ok(d) if !d.certificate.passed => {
            // Honest failure: the certificate says why.
            prop_assert!(!d.certificate.failures.is_empty());
        }
        Ok(d) => {
            let times = d.shaper.times();
            let amps = d.shaper.amplitudes();
            prop_assert!(times.iter().chain(&amps).all(|v| v.is_finite()));
            prop_assert!(times.windows(2).all(|w| w[1] > w[0]) && times[0] == 0.0);
            prop_assert!((amps.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            let json = inshape::export::render(&d, inshape::export::Format::Json).unwrap();
            prop_assert!(!json.contains("NaN") && !json.contains("null,\n      \"value\""));
        }
        Err(e) => {
            prop_assert!(e.code().starts_with("inshape::"), "untyped error {e}");
            let message = e.to_string();
            prop_assert!(!message.is_empty());
        }
    }
    Ok(())
}

fn shipped_specs() -> Vec<String> {
    let dir = common::root().join("specs");
    let mut texts: Vec<String> = std::fs::read_dir(dir)
        .expect("specs/ exists")
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "toml"))
        .filter_map(|e| std::fs::read_to_string(e.path()).ok())
        .collect();
    texts.sort();
    texts
}

/// One edit of a spec text.
#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the k-th number with a hostile value.
    Number(usize, &'static str),
    /// Delete line k.
    Delete(usize),
    /// Duplicate line k.
    Duplicate(usize),
    /// Insert a line at k.
    Insert(usize, &'static str),
    /// Cut the text at byte fraction.
    Truncate(f64),
}

const HOSTILE_NUMBERS: [&str; 14] = [
    "0", "-1", "1e300", "nan", "inf", "-inf", "1e-300", "2", "0.5", "12345", "1.0e9", "0.999999",
    "3", "-0.0",
];
const HOSTILE_LINES: [&str; 16] = [
    "humps = 3",
    "derivatives = 2",
    "[grid]",
    "step = 1e-9",
    "[[band]]",
    "ratio = [1.4, 0.6]",
    "limit = \"x\"",
    "= =",
    "[curve",
    "impulses = 10000",
    "amplitudes = { min = 0.5, max = 0.2 }",
    "[[curve.zero]]",
    "frequency = [30.0, 70.0]",
    "at_model = \"hump\"",
    "damping = [0.2, 0.1]",
    "[objective]\nminimize = \"peak\"",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (
            0usize..40,
            proptest::sample::select(HOSTILE_NUMBERS.to_vec())
        )
            .prop_map(|(k, v)| Mutation::Number(k, v)),
        (0usize..40).prop_map(Mutation::Delete),
        (0usize..40).prop_map(Mutation::Duplicate),
        (0usize..40, proptest::sample::select(HOSTILE_LINES.to_vec()))
            .prop_map(|(k, l)| Mutation::Insert(k, l)),
        (0.0f64..1.0).prop_map(Mutation::Truncate),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len();
    match *m {
        Mutation::Number(k, value) => {
            // The k-th token that parses as a number (right-hand sides only).
            let mut seen = 0;
            for line in &mut lines {
                let Some((key, rhs)) = line.split_once('=') else {
                    continue;
                };
                if rhs.trim().parse::<f64>().is_ok() {
                    if seen == k % 8 {
                        *line = format!("{key}= {value}");
                        break;
                    }
                    seen += 1;
                }
            }
        }
        Mutation::Delete(k) => {
            if n > 0 {
                lines.remove(k % n);
            }
        }
        Mutation::Duplicate(k) => {
            if n > 0 {
                let l = lines[k % n].clone();
                lines.insert(k % n, l);
            }
        }
        Mutation::Insert(k, l) => lines.insert(k % (n + 1), l.to_string()),
        Mutation::Truncate(f) => {
            let joined = lines.join("\n");
            let mut cut = (joined.len() as f64 * f) as usize;
            while !joined.is_char_boundary(cut) {
                cut -= 1;
            }
            return joined[..cut].to_string();
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_valid_specs_are_certified_or_typed_errors(spec in spec()) {
        prop_assert!(spec.validate().is_ok(), "generator made an invalid spec: {:?}", spec.validate());
        check_outcome(design_with(&spec, &options()))?;
    }

    #[test]
    fn mutated_shipped_specs_never_panic(
        which in 0usize..64,
        edits in proptest::collection::vec(mutation(), 1..4),
    ) {
        let texts = shipped_specs();
        let mut text = texts[which % texts.len()].clone();
        for m in &edits {
            text = apply(&text, m);
        }
        match inshape::spec::parse(&text, "mutated.toml") {
            Ok(spec) => check_outcome(design_with(&spec, &options()))?,
            // A spec that does not parse is a spec error, by its type.
            Err(e) => {
                prop_assert!(e.code.as_str().starts_with("inshape::spec::"));
                prop_assert!(!e.help.is_empty(), "no hint for {e}");
                // Errors with a position name it.
                if let Some(loc) = e.location() {
                    prop_assert!(loc.file == "mutated.toml");
                }
            }
        }
    }
}

/// The binary on mutated specs: never a panic (status 101), never a hang.
#[test]
fn binary_survives_mutated_specs() {
    let dir = common::temp_dir("robustness");
    let texts = shipped_specs();
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strategy = proptest::collection::vec(mutation(), 1..4);
    for case in 0..24 {
        let edits = strategy.new_tree(&mut runner).expect("strategy").current();
        let mut text = texts[case % texts.len()].clone();
        for m in &edits {
            text = apply(&text, m);
        }
        let path = dir.join(format!("case-{case}.toml"));
        std::fs::write(&path, &text).expect("write case");
        // The binary's own watchdog bounds a hang: past 60 s it ends with
        // its time-out error, which no mutated spec may reach.
        let out = common::command()
            .args(["design", "--format", "json", "--timeout", "60"])
            .arg(&path)
            .output()
            .expect("run inshape");
        let status = out.status.code();
        assert_ne!(
            status,
            Some(101),
            "panic on {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(matches!(status, Some(0..=2)), "status {status:?} on {text}");
        assert!(
            !String::from_utf8_lossy(&out.stderr).contains("inshape::solve::timed_out"),
            "timed out (60 s) on {text}"
        );
        if status == Some(0) {
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert!(!stdout.contains("NaN"), "NaN in output for {text}");
        }
    }
}
