//! The command-line contract (docs/cli.md): exit statuses, `check`,
//! every `design` format, plots and sweeps, run through the binary.

use std::f64::consts::PI;
use std::path::Path;
mod common;

use approx::assert_abs_diff_eq;
use common::{inshape, stderr, stdout, svg_texts, EI3_PAPER_FIT};

/// `text` written to `name` in the test's own `dir`; the path as text.
fn write(dir: &Path, name: &str, text: &str) -> String {
    common::write_file(&dir.join(name), text)
}

#[test]
fn every_subcommand_has_help_with_examples() {
    for cmd in ["design", "check", "plot", "sweep", "list"] {
        let o = inshape(&[cmd, "--help"]);
        assert_eq!(o.status.code(), Some(0), "{cmd}");
        if cmd != "list" {
            assert!(
                stdout(&o).contains("Examples:"),
                "{cmd} --help has no examples"
            );
        }
    }
    assert!(stdout(&inshape(&["--help"])).contains("Exit status"));
}

#[test]
fn misuse_exits_2_and_failures_exit_1() {
    let dir = common::temp_dir("misuse_exits_2_and_failures_exit_1");
    for args in [
        &["design", "--frobnicate"][..],
        &["design", "--builtin", "zz", "--frequency", "50"],
        &[
            "design",
            "--builtin",
            "zvd",
            "--frequency",
            "50",
            "--limit",
            "0.05",
        ],
        &["design", "no/such/spec.toml"],
        &[
            "check",
            "specs/two-hump-ei.toml",
            "--shaper",
            "no/such.json",
        ],
        &[
            "plot",
            "--builtin",
            "ei2",
            "--kind",
            "vector",
            "--compare",
            "zv",
            "-o",
            "x.svg",
        ],
        &["sweep", "--builtin", "ei2", "--damping", "0:0.3"],
        &[
            "sweep",
            "--builtin",
            "zvd",
            "--damping",
            "0:0.2:0.1",
            "--limit",
            "0.05",
        ],
        &[
            "design",
            "--builtin",
            "ei3",
            "--frequency",
            "50",
            "--format",
            "rrf",
            "--humps",
            "9",
        ],
    ] {
        let o = inshape(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).is_empty());
    }
    // A shaper that does not fit the firmware's format is a flag that does not apply.
    let o = inshape(&[
        "design",
        "--builtin",
        "ei",
        "--humps",
        "5",
        "--frequency",
        "40",
        "--format",
        "rrf",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("at most 5 impulses"));
    // A spec with an error is 1, with the file's line in the message.
    let bad = write(
        &dir,
        "bad.toml",
        "[[mode]]\nfrequency = -3.0\n[curve]\nhumps = 2\nlimit = 0.05\n",
    );
    let o = inshape(&["check", &bad]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("bad.toml"), "{}", stderr(&o));
}

#[test]
fn absurd_hump_counts_are_usage_errors_not_crashes() {
    // Found by review: --humps 4294967295 used to abort allocating 68 GB.
    for n in ["17", "100000", "4294967295"] {
        for cmd in ["design", "plot"] {
            let mut args = vec![cmd, "--builtin", "ei", "--humps", n, "--frequency", "50"];
            if cmd == "plot" {
                args.extend(["-o", "/dev/null"]);
            }
            let o = inshape(&args);
            assert_eq!(
                o.status.code(),
                Some(2),
                "{cmd} --humps {n}: {}",
                stderr(&o)
            );
            assert!(stderr(&o).contains("16"), "{}", stderr(&o));
        }
    }
}

#[test]
fn overflowing_amplitudes_are_rejected_by_check() {
    let dir = common::temp_dir("overflowing_amplitudes_are_rejected_by_check");
    // Found by review: amplitudes summing to inf normalised to all zeros and passed.
    let file = write(
        &dir,
        "overflow.json",
        r#"{"impulses": [{"time": 0.0, "amplitude": 1e308}, {"time": 0.01, "amplitude": 1e308}]}"#,
    );
    let o = inshape(&["check", "specs/two-hump-ei.toml", "--shaper", &file]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("inshape::shaper::invalid") && err.contains("help"),
        "{err}"
    );
    assert!(!stdout(&o).contains("PASSED"));
}

#[test]
fn huge_free_amplitudes_are_flagged() {
    let dir = common::temp_dir("huge_free_amplitudes_are_flagged");
    // Unbounded free amplitudes on a grid reach about 3e4 (docs/bands.md).
    let spec = write(&dir,
        "free-band.toml",
        "[[mode]]\nfrequency = 50\n[shaper]\namplitudes = \"free\"\n[[band]]\nratio = [0.6, 1.4]\nlimit = 0.05\n",
    );
    let o = inshape(&["design", &spec]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("amplitudes reach"), "{}", stderr(&o));
    let o = inshape(&["design", "specs/si-0.6.toml"]);
    assert!(!stderr(&o).contains("amplitudes reach"));
}

#[test]
fn cli_failures_carry_codes_and_hints() {
    let dir = common::temp_dir("cli_failures_carry_codes_and_hints");
    let o = inshape(&[
        "check",
        "specs/two-hump-ei.toml",
        "--shaper",
        "/nonexistent.json",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("inshape::io::read"), "{}", stderr(&o));
    let o = inshape(&[
        "design",
        "specs/two-hump-ei.toml",
        "-o",
        "/nonexistent/dir/x.json",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("inshape::io::write"), "{}", stderr(&o));
    // The hint survives -q.
    let bad = write(&dir, "bad.json", "not json");
    let o = inshape(&["-q", "check", "specs/two-hump-ei.toml", "--shaper", &bad]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("inshape::shaper::json") && stderr(&o).contains("help"));
}

#[test]
fn diagnostics_wrap_at_columns_and_are_plain_off_a_terminal() {
    // A usage error whose message is 107 characters long.
    let args = [
        "sweep",
        "--builtin",
        "ei2",
        "--damping",
        "0:0.1:0.05",
        "--limits",
        "1e-7:0.05:0.01",
    ];
    let run = |columns: Option<&str>| {
        let mut c = common::command();
        c.args(args).env_remove("COLUMNS");
        if let Some(columns) = columns {
            c.env("COLUMNS", columns);
        }
        let o = c.output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        stderr(&o)
    };
    let widest = |text: &str| text.lines().map(|l| l.chars().count()).max().unwrap();
    let help = "the family's humps merge into one and the solvers resolve no finer";
    // Wide enough: one line each, as the tests read them.
    let wide = run(Some("100000"));
    assert!(wide.contains(help), "{wide}");
    // COLUMNS narrows it; without COLUMNS, 100 characters.
    let narrow = run(Some("40"));
    assert!(widest(&narrow) <= 40 && !narrow.contains(help), "{narrow}");
    let default = run(None);
    assert!(
        widest(&default) <= 100 && !default.contains(help),
        "{default}"
    );
    // Not a terminal: no escape sequences, whatever NO_COLOR says.
    for text in [wide, narrow, default] {
        assert!(!text.contains('\u{1b}'), "{text:?}");
    }
}

#[test]
fn check_reports_every_feature_of_the_shipped_spec() {
    let o = inshape(&["check", "specs/two-hump-ei.toml"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let t = stdout(&o);
    for needle in [
        "certificate: PASSED",
        "duration",
        "hump 1",
        "hump 2",
        "zero 3",
        "curve region",
        "insensitivity I(0.05)",
    ] {
        assert!(t.contains(needle), "{needle} missing:\n{t}");
    }
    let o = inshape(&["check", "specs/two-hump-ei.toml", "--format", "json"]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["passed"], true);
    // Duration in seconds = periods / 50 Hz.
    let (s, p) = (
        j["duration"].as_f64().unwrap(),
        j["duration_periods"].as_f64().unwrap(),
    );
    assert_abs_diff_eq!(s, p / 50.0, epsilon = 1e-15);
    assert_eq!(j["humps"].as_array().unwrap().len(), 2);
    for h in j["humps"].as_array().unwrap() {
        assert_abs_diff_eq!(h["value"].as_f64().unwrap(), 0.05, epsilon = 1e-9);
    }
}

#[test]
fn design_json_read_back_by_check_certifies() {
    let dir = common::temp_dir("design_json_read_back_by_check_certifies");
    let json = dir.join("ei2.json");
    let o = inshape(&[
        "design",
        "specs/two-hump-ei.toml",
        "--format",
        "json",
        "-o",
        json.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0));
    let o = inshape(&[
        "check",
        "specs/two-hump-ei.toml",
        "--shaper",
        json.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("PASSED"));
    // Bare impulses with amplitudes summing to 2: normalised with a warning.
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let doubled: Vec<serde_json::Value> = d["impulses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| serde_json::json!({"time": i["time"], "amplitude": 2.0 * i["amplitude"].as_f64().unwrap()}))
        .collect();
    let bare = write(
        &dir,
        "doubled.json",
        &serde_json::json!({ "impulses": doubled }).to_string(),
    );
    let o = inshape(&["-q", "check", "specs/two-hump-ei.toml", "--shaper", &bare]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning") && stderr(&o).contains("sum to 2"));
}

/// V of a shaper (times in seconds) for a 50 Hz mode at damping z, eq. 1 written out.
fn eq1(times: &[f64], amps: &[f64], r: f64, z: f64) -> f64 {
    eq1_at(50.0, times, amps, r, z)
}

/// V at ratio r to a mode of `hz` Hz and damping z (eq. 1).
fn eq1_at(hz: f64, times: &[f64], amps: &[f64], r: f64, z: f64) -> f64 {
    common::eq1(times, amps, 2.0 * PI * hz * r, z)
}

#[test]
fn table_1_three_hump_fit_fails_the_exact_spec_at_zeta_0_2() {
    let dir = common::temp_dir("table_1_three_hump_fit_fails_the_exact_spec_at_zeta_0_2");
    // docs/mathematics.md: the fitted shaper's humps reach about 5.4 % at
    // zeta = 0.2, above the exact three-hump spec's V = 5 %.
    let spec = write(
        &dir,
        "three-hump-0.2.toml",
        "[[mode]]\nfrequency = 50.0\ndamping = 0.2\n[curve]\nhumps = 3\nlimit = 0.05\n",
    );
    let fit = dir.join("ei3-fit.json");
    let o = inshape(
        &[
            &EI3_PAPER_FIT[..],
            &["--format", "json", "-o", fit.to_str().unwrap()],
        ]
        .concat(),
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "the fit is written but uncertified"
    );
    let o = inshape(&[
        "check",
        &spec,
        "--shaper",
        fit.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("excess"));
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(c["passed"], false);
    // Independent dense evaluation of the Table 1 shaper: its third hump
    // rises to about 5.36 %, and none of its humps is at the limit, so the
    // scan finds no hump at 5 % where the spec asks for one below, one at
    // and one above the mode.
    let f = inshape::__bench::families::PaperFit::table1(3, 0.2)
        .unwrap()
        .shaper;
    let times: Vec<f64> = f.times().iter().map(|t| t / 50.0).collect();
    let dense = (0..=20_000)
        .map(|k| {
            eq1(
                &times,
                &f.amplitudes(),
                0.5 + 1.2 * k as f64 / 20_000.0,
                0.2,
            )
        })
        .fold(0.0, f64::max);
    assert!((0.0535..0.0537).contains(&dense), "{dense}");
    let failures = c["failures"].to_string();
    assert!(
        failures.contains("finds 0/0/0 humps at the limit"),
        "{failures}"
    );
    assert!(failures.contains("the spec asks for 1/1/1"), "{failures}");
    // The largest distance from the limit of the humps the spec asks for:
    // V(1) = 4.43 % where the hump at the mode should be 5 %, the first hump
    // 4.07 %, the third 5.36 % (dense values above and in the comment).
    let v1 = eq1(&times, &f.amplitudes(), 1.0, 0.2);
    let excess = c["max_excess"].as_f64().unwrap();
    assert!(
        excess >= (v1 - 0.05).abs() - 1e-9 && excess < 0.01,
        "{excess} vs V(1) = {v1}"
    );
}

#[test]
fn every_design_format_is_produced() {
    for (format, needle) in [
        ("table", "certificate: PASSED"),
        ("json", "\"certificate\""),
        ("toml", "[certificate]"),
        ("csv", "time,amplitude"),
        ("rrf", "M593 P\"custom\" H"),
        ("klipper", "shaper_type_x: 2hump_ei"),
        ("klipper-mainline", "shaper_type_x: 2hump_ei"),
        ("klipper-fork", "shaper_type_x: custom"),
        ("c", "static const double"),
    ] {
        let o = inshape(&["design", "specs/two-hump-ei.toml", "--format", format]);
        assert_eq!(o.status.code(), Some(0), "{format}: {}", stderr(&o));
        assert!(stdout(&o).contains(needle), "{format}:\n{}", stdout(&o));
    }
}

#[test]
fn every_plot_kind_writes_a_valid_svg_with_its_series() {
    let dir = common::temp_dir("every_plot_kind_writes_a_valid_svg_with_its_series");
    let cases: [(&[&str], &[&str]); 5] = [
        (
            &["plot", "specs/two-hump-ei.toml"],
            &[
                "Two-hump EI, V = 5 %",
                "limit V = 5 %",
                "designed humps",
                "frequency  f  [Hz]",
                "normalised frequency  \u{3c9} / \u{3c9}\u{2098}  [-]",
            ],
        ),
        (
            &[
                "plot",
                "--builtin",
                "ei2",
                "--compare",
                "zvdd,ei",
                "--damping-ratios",
                "0,0.1",
            ],
            &[
                "ei2, \u{3b6} = 0.1",
                "zvdd, \u{3b6} = 0",
                "ei, \u{3b6} = 0.1",
            ],
        ),
        (
            &[
                "plot",
                "--builtin",
                "ei3",
                "--damping",
                "0.1",
                "--kind",
                "splane",
                "--compare",
                "ei2",
            ],
            &["ei3 zeros", "ei2 zeros", "mode pole"],
        ),
        (
            &[
                "plot",
                "--builtin",
                "ei2",
                "--kind",
                "vector",
                "--at-ratio",
                "0.8",
            ],
            &["impulse vectors", "A4 = 0.1598"],
        ),
        (
            &[
                "plot",
                "--builtin",
                "ei2",
                "--frequency",
                "50",
                "--kind",
                "response",
                "--compare",
                "zv",
            ],
            &["ei2", "zv", "unshaped, \u{3b6} = 0", "time  t  [s]"],
        ),
    ];
    for (k, (args, labels)) in cases.iter().enumerate() {
        let file = dir.join(format!("plot{k}.svg"));
        let mut a = args.to_vec();
        a.extend(["-o", file.to_str().unwrap()]);
        let o = inshape(&a);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        let t = svg_texts(&file);
        for l in *labels {
            assert!(t.iter().any(|x| x == l), "{args:?}: {l} missing from {t:?}");
        }
    }
    // A band spec: the band boxes are in the legend, each with its mode's
    // damping written on it.
    let file = dir.join("band.svg");
    let o = inshape(&[
        "plot",
        "specs/two-mode-band.toml",
        "-o",
        file.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let t = svg_texts(&file);
    for l in ["bands", "\u{3b6} = 0.01", "\u{3b6} = 0.02"] {
        assert!(t.iter().any(|x| x == l), "{l} missing from {t:?}");
    }
    // --normalised keeps the ratio axis alone.
    let o = inshape(&[
        "plot",
        "specs/two-hump-ei.toml",
        "--normalised",
        "-o",
        file.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let t = svg_texts(&file);
    assert!(t.iter().any(|x| x.starts_with("normalised frequency")));
    assert!(!t.iter().any(|x| x.contains("[Hz]")), "{t:?}");
}

#[test]
fn sweep_formats_and_quiet_stderr_when_not_a_terminal() {
    let o = inshape(&[
        "sweep",
        "--builtin",
        "ei2",
        "--damping",
        "0:0.2:0.1",
        "--frequency",
        "50",
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(0));
    // No progress bar when stderr is not a terminal.
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["time_unit"], "seconds");
    assert!(j["fit"].is_null());
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    // Undamped two-hump EI: last impulse at 1.5 periods = 0.03 s at 50 Hz (eq. 16).
    assert_abs_diff_eq!(
        rows[0]["impulses"][3]["time"].as_f64().unwrap(),
        0.03,
        epsilon = 1e-12
    );
    let o = inshape(&[
        "sweep",
        "--builtin",
        "ei",
        "--damping",
        "0:0.1:0.05",
        "--limits",
        "0.03:0.05:0.02",
        "--format",
        "json",
    ]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j.as_array().unwrap().len(), 2, "one object per limit");
    let o = inshape(&[
        "sweep",
        "--builtin",
        "zvd",
        "--damping",
        "0:0.2:0.1",
        "--format",
        "csv",
    ]);
    let csv = stdout(&o);
    assert_eq!(
        csv.lines().next(),
        Some("limit,damping,t1,t2,t3,A1,A2,A3,passed")
    );
    assert_eq!(csv.lines().count(), 4);
}

#[test]
fn list_describes_every_builtin() {
    let o = inshape(&["list"]);
    assert_eq!(o.status.code(), Some(0));
    let t = stdout(&o);
    for name in inshape::builtin::Family::NAMES {
        assert!(t.lines().any(|l| l.starts_with(name)), "{name}");
    }
    // I(5 %) of the undamped two-hump EI: 0.7245 (docs/mathematics.md).
    assert!(t
        .lines()
        .any(|l| l.starts_with("ei2") && l.contains("0.7245")));
}

#[test]
fn check_reports_band_worst_points_and_margins() {
    let o = inshape(&["design", "specs/two-mode-band.toml", "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let d: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let imp = d["impulses"].as_array().unwrap();
    let times: Vec<f64> = imp.iter().map(|i| i["time"].as_f64().unwrap()).collect();
    let amps: Vec<f64> = imp
        .iter()
        .map(|i| i["amplitude"].as_f64().unwrap())
        .collect();
    let o = inshape(&["check", "specs/two-mode-band.toml", "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let bands = c["bands"].as_array().unwrap();
    assert_eq!(bands.len(), 2);
    // Band 0: 20 Hz mode, damping 0.01, ratios [0.8, 1.2]; band 1: 54 Hz mode,
    // damping 0.02, ratios [0.95, 1.05] (specs/two-mode-band.toml).
    for (b, (hz, z, lo, hi)) in bands
        .iter()
        .zip([(20.0, 0.01, 0.8, 1.2), (54.0, 0.02, 0.95, 1.05)])
    {
        let worst = b["worst_value"].as_f64().unwrap();
        let limit = b["limit"].as_f64().unwrap();
        assert_eq!(b["margin"].as_f64().unwrap(), limit - worst);
        assert!(worst <= limit + 1e-9);
        // Independent dense evaluation: never above the refined worst point.
        let dense = (0..=20_000)
            .map(|k| eq1_at(hz, &times, &amps, lo + (hi - lo) * k as f64 / 20_000.0, z))
            .fold(0.0, f64::max);
        assert!(
            dense <= worst + 1e-12 && worst - dense < 1e-6,
            "{dense} vs {worst}"
        );
    }
    let o = inshape(&["check", "specs/two-mode-band.toml"]);
    assert_eq!(stdout(&o).matches("margin").count(), 2);
}

#[test]
fn branches_are_listed_and_one_is_exported() {
    // specs/second-mode-zero.toml has several certified branches (issue 11):
    // the JSON lists them shortest first with the figures a user picks by,
    // each a design object; --branch K exports one in any format.
    let o = inshape(&[
        "design",
        "specs/second-mode-zero.toml",
        "--branches",
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let list = j["branches"].as_array().unwrap();
    assert!(list.len() >= 2, "{} branches", list.len());
    let durations: Vec<f64> = list
        .iter()
        .map(|b| b["duration"].as_f64().unwrap())
        .collect();
    assert!(durations.windows(2).all(|w| w[0] < w[1]), "{durations:?}");
    for b in list {
        assert_eq!(b["certificate"]["passed"], true);
        let amps: Vec<f64> = b["impulses"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| i["amplitude"].as_f64().unwrap())
            .collect();
        let smallest = amps.iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(b["min_amplitude"].as_f64().unwrap(), smallest);
        assert!(b["worst_margin"].as_f64().unwrap().abs() < 1e-9);
        assert_eq!(
            b["insensitivity"],
            b["certificate"]["insensitivity"]["width"]
        );
    }
    // The plain design is the first branch.
    let plain = inshape(&["design", "specs/second-mode-zero.toml", "--format", "json"]);
    let p: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    assert_eq!(p["impulses"], list[0]["impulses"]);
    // Branch 2 as CSV: the second entry's impulses.
    let o = inshape(&[
        "design",
        "specs/second-mode-zero.toml",
        "--branch",
        "2",
        "--format",
        "csv",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows: Vec<(f64, f64)> = stdout(&o)
        .lines()
        .skip(1)
        .map(|l| {
            let (t, a) = l.split_once(',').unwrap();
            (t.parse().unwrap(), a.parse().unwrap())
        })
        .collect();
    let second = list[1]["impulses"].as_array().unwrap();
    assert_eq!(rows.len(), second.len());
    for (row, imp) in rows.iter().zip(second) {
        assert_eq!(row.0, imp["time"].as_f64().unwrap());
        assert_eq!(row.1, imp["amplitude"].as_f64().unwrap());
    }
    // A table otherwise, numbered for --branch.
    let table = stdout(&inshape(&[
        "design",
        "specs/second-mode-zero.toml",
        "--branches",
    ]));
    assert!(table.contains("certified branch(es)") && table.contains("min amplitude"));
}

#[test]
fn branches_misuse_is_a_usage_error() {
    for args in [
        &[
            "design",
            "specs/second-mode-zero.toml",
            "--branches",
            "--format",
            "klipper",
        ][..],
        &[
            "design",
            "specs/second-mode-zero.toml",
            "--branches",
            "--format",
            "rrf",
        ],
        &[
            "design",
            "specs/second-mode-zero.toml",
            "--branches",
            "--format",
            "c",
        ],
        &["design", "specs/second-mode-zero.toml", "--branch", "99"],
        &[
            "design",
            "--builtin",
            "ei2",
            "--frequency",
            "50",
            "--branches",
        ],
        &[
            "design",
            "specs/second-mode-zero.toml",
            "--branches",
            "--branch",
            "1",
        ],
    ] {
        let o = inshape(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stdout(&o).is_empty(), "{args:?}");
    }
}

/// `-o` goes through a private temporary file: the written file must still
/// get an ordinary mode (new) or keep the mode of the file it replaces.
#[cfg(unix)]
#[test]
fn output_files_get_the_mode_of_an_ordinary_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir = common::temp_dir("output_files_get_the_mode_of_an_ordinary_file");
    let out = dir.join("mode.json");
    let path = out.to_string_lossy().into_owned();
    let args = [
        "design",
        "--builtin",
        "zv",
        "--frequency",
        "40",
        "--format",
        "json",
        "-o",
        &path,
    ];
    let o = inshape(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&out), 0o644);
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o600)).unwrap();
    let o = inshape(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(mode(&out), 0o600);
}
