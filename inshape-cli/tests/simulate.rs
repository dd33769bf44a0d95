//! `inshape simulate` through the binary: the JSON contract, CSV commands,
//! misuse, and a damped plant against eq. 1.

mod common;

use std::f64::consts::PI;

use approx::assert_abs_diff_eq;
use inshape::sensitivity::vibration;

fn inshape(args: &[&str]) -> (i32, String, String) {
    let out = common::command().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn simulate_cli_prints_the_contract_json() {
    let f = format!("{}", 1.0 / (2.0 * PI));
    let (code, stdout, stderr) = inshape(&[
        "simulate",
        "--builtin",
        "zvdd",
        "--frequency",
        &f,
        "--stiffness",
        "1:1.8:0.1",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 9);
    // ZVDD undamped: V(r) = |cos(pi r / 2)|^3 at r = sqrt(k); the sampled
    // shaping (1000 samples per period) is within 1e-5 of it.
    for run in runs {
        let k = run["stiffness"].as_f64().unwrap();
        let expect = (PI * k.sqrt() / 2.0).cos().abs().powi(3);
        assert_abs_diff_eq!(run["residual"].as_f64().unwrap(), expect, epsilon = 1e-5);
    }
    let envelope = v["envelope"].as_f64().unwrap();
    assert_abs_diff_eq!(
        envelope,
        2.0 * (PI * 1.8f64.sqrt() / 2.0).cos().abs().powi(3),
        epsilon = 2e-5
    );
    assert_eq!(v.as_object().unwrap().len(), 2);
}

#[test]
fn values_that_must_be_positive_are_refused_as_typed() {
    // The message shows the user's text, not the double it parses to (301
    // digits for 1e300, 0 for 1e-400, 0.30000000000000004 inside a range).
    for (flag, value, said) in [
        ("--mass", "-1e300", "`-1e300` is not positive"),
        ("--dt", "1e-400", "`1e-400` is not positive"),
        ("--move-time", "0", "`0` is not positive"),
        (
            "--stiffness",
            "-1e-1:4e-1:1e-1",
            "`-1e-1:4e-1:1e-1` starts at `-1e-1`: every value must be positive",
        ),
    ] {
        let mut args = vec![
            "simulate",
            "--builtin",
            "zv",
            "--frequency",
            "0.16",
            "--command",
            "ramp",
        ];
        if flag != "--stiffness" {
            args.extend(["--stiffness", "1:2:0.5"]);
        }
        // FLAG=VALUE: a range starting with `-` is a value, not a flag.
        let given = format!("{flag}={value}");
        args.push(&given);
        let (code, _, stderr) = inshape(&args);
        assert_eq!(code, 2, "{flag} {value}: {stderr}");
        assert!(stderr.contains(flag), "{stderr}");
        assert!(stderr.contains(said), "{stderr}");
        assert!(!stderr.contains("00000"), "{stderr}");
    }
}

#[test]
fn simulate_cli_reads_a_csv_command_and_rejects_misuse() {
    let dir = common::temp_dir("sim");
    let csv = dir.join("move.csv");
    // A unit ramp over 0.05 s sampled at 1 kHz, then held.
    let rows: String = (0..=100)
        .map(|k| format!("{},{}\n", k as f64 * 1e-3, (k as f64 / 50.0).min(1.0)))
        .collect();
    std::fs::write(&csv, format!("time,position\n{rows}")).unwrap();
    let svg = dir.join("runs.svg");
    let (code, stdout, stderr) = inshape(&[
        "simulate",
        "--builtin",
        "ei2",
        "--frequency",
        "20",
        "--stiffness",
        "14000:18000:2000",
        "--mass",
        "1",
        "--command",
        csv.to_str().unwrap(),
        "-o",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("width"), "{stdout}");
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    for bad in [
        vec!["--stiffness", "1:0:0.1"],
        vec!["--stiffness", "-1:1:0.5"],
        vec!["--stiffness", "1:2:0.5", "--command", "/nonexistent.csv"],
        vec!["--stiffness", "1:2:0.5", "--move-time", "2"],
        vec!["--stiffness", "1:2:0.5", "--dt", "0"],
        vec!["--stiffness", "1:2:0.5", "--mass", "nan"],
        vec!["--stiffness", "1:2:0.5", "--plant-damping", "1"],
    ] {
        let mut args = vec!["simulate", "--builtin", "zv", "--frequency", "0.16"];
        args.extend(bad.iter());
        let (code, _, stderr) = inshape(&args);
        assert_eq!(code, 2, "{bad:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

#[test]
fn simulate_cli_damped_plant_matches_eq_1() {
    // A damped two-hump EI on a spring with the same damping: the residual is
    // V(sqrt(k), 0.1) of eq. 1 times the unshaped step's 1 / sqrt(1 - 0.01).
    // The sampled command ends up to two samples (2 / 1000 of a period) after
    // the exact shaper, and a damped residual measured then has decayed by up
    // to exp(-zeta w 2 dt): 0.14 % here.
    let f = format!("{}", 1.0 / (2.0 * PI));
    let (code, stdout, stderr) = inshape(&[
        "simulate",
        "--builtin",
        "ei2",
        "--frequency",
        &f,
        "--damping",
        "0.1",
        "--plant-damping",
        "0.1",
        "--stiffness",
        "0.8:1.2:0.2",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let design = inshape::builtin::builtin(
        &inshape::builtin::BuiltinRequest::new(inshape::builtin::Family::Ei(2), 1.0 / (2.0 * PI))
            .with_damping(0.1),
    )
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    for run in v["runs"].as_array().unwrap() {
        let k = run["stiffness"].as_f64().unwrap();
        let expect = vibration(&design.shaper, k.sqrt(), 0.1) / (1.0f64 - 0.01).sqrt();
        let decay = 0.1 * k.sqrt() * 2.0 * (2.0 * PI / 1.2f64.sqrt() / 1000.0);
        let got = run["residual"].as_f64().unwrap();
        assert!(
            (got - expect).abs() < 1e-6 + decay * expect,
            "k {k}: {got} vs {expect}"
        );
    }
}
