//! The hostile cases of the "honest limits" batch, run through the binary:
//! time-outs, work bounds, certificates that must not pass, injected names,
//! located errors, safe `-o` writes.

use std::path::Path;
mod common;

use common::{inshape, stderr, stdout, EI3_PAPER_FIT};

/// The four-hump EI swept past the end of its family at V = 0.07 (it folds
/// near damping 0.19): a sweep that stops (add the format and output flags).
const FOLDING_SWEEP: [&str; 9] = [
    "sweep",
    "--builtin",
    "ei",
    "--humps",
    "4",
    "--damping",
    "0:0.2:0.02",
    "--limit",
    "0.07",
];

/// A built-in design of many seconds of exact solves (16 humps at V = 0.001,
/// damping 0.2: 9.2 s of CPU time on the reference machine before it
/// reaches the end of its family, against 0.84 s at V = 0.01, damping 0.3),
/// run without a watchdog thread: the library alone must stop it at
/// `--timeout` and at Ctrl-C.
const LONG_BUILTIN: [&str; 11] = [
    "design",
    "--builtin",
    "ei",
    "--humps",
    "16",
    "--frequency",
    "50",
    "--damping",
    "0.2",
    "--limit",
    "0.001",
];

/// A long tune: the shipped recording as 12 recordings of one axis (links
/// under their own names) for a firmware that runs custom shapers, so that
/// the custom design runs too: 1.5 s of CPU time for one recording on the
/// reference machine, several times that for the twelve.
fn long_tune(dir: &Path) -> Vec<String> {
    let recording = common::data_path("raw_data_x_synthetic.csv.gz");
    let mut args = vec!["tune".to_string()];
    for k in 0..12 {
        let link = dir.join(format!("raw_data_x_copy{k}.csv.gz"));
        std::os::unix::fs::symlink(&recording, &link).unwrap();
        args.push(link.to_string_lossy().into_owned());
    }
    args.extend(["--firmware".into(), "klipper-fork".into()]);
    args
}

/// `text` written to `name` in the test's own `dir`; the path as text.
fn write(dir: &Path, name: &str, text: &str) -> String {
    common::write_file(&dir.join(name), text)
}

/// stderr with miette's wrapping undone (`│` gutters, line breaks).
fn err_text(o: &std::process::Output) -> String {
    common::unwrapped(&stderr(o))
}

/// The `FILE:LINE:COL` of the message and the `[FILE:LINE:COL]` of miette's
/// source frame.
fn locations(err: &str, file: &str) -> (String, String) {
    let message = err
        .split(&format!("{file}:"))
        .nth(1)
        .and_then(|rest| rest.split(':').take(2).collect::<Vec<_>>().join(":").into())
        .unwrap_or_default();
    let frame = err
        .split(&format!("[{file}:"))
        .nth(1)
        .and_then(|rest| rest.split(']').next())
        .unwrap_or_default()
        .to_string();
    (message, frame)
}

#[test]
fn error_columns_count_characters_with_a_bom_and_non_ascii_text() {
    let dir = common::temp_dir("error_columns_count_characters_with_a_bom_and_non_ascii_text");
    // `5` is the 8th character an editor shows on the line (the BOM is not shown).
    let bom = write(
        &dir,
        "bom.toml",
        "\u{feff}name = 5\n[[mode]]\nfrequency = 5.0\n",
    );
    // `=` after three two-byte letters: character 14, byte 17.
    let accents = write(
        &dir,
        "accents.toml",
        "name = \"ééé\" = 1\n[[mode]]\nfrequency = 5.0\n",
    );
    for (path, expected) in [(bom, "1:8"), (accents, "1:14")] {
        let o = inshape(&["design", &path]);
        assert_eq!(o.status.code(), Some(1));
        let file = path.clone();
        let (message, frame) = locations(&stderr(&o), &file);
        assert_eq!(message, expected, "{}", stderr(&o));
        assert_eq!(frame, expected, "{}", stderr(&o));
    }
    // A BOM does not change what a valid spec means.
    let plain = "[[mode]]\nfrequency = 40.0\n[curve]\nhumps = 2\nlimit = 0.05\n";
    let with_bom = write(&dir, "bom-ok.toml", &format!("\u{feff}{plain}"));
    let without = write(&dir, "plain-ok.toml", plain);
    let a = inshape(&["design", &with_bom, "--format", "csv"]);
    let b = inshape(&["design", &without, "--format", "csv"]);
    assert_eq!(a.status.code(), Some(0), "{}", stderr(&a));
    assert_eq!(stdout(&a), stdout(&b));
}

#[test]
fn check_holds_a_shaper_to_the_spec_amplitude_rule() {
    let dir = common::temp_dir("check_holds_a_shaper_to_the_spec_amplitude_rule");
    // 1, 0.5, -0.5 at 0, T/2, T: R = 1 - 0.5 - 0.5 = 0 at the mode, so the ZV
    // spec's pinned residual is met, but its amplitudes are not positive.
    let shaper = write(
        &dir,
        "negative.json",
        r#"{"impulses": [{"time": 0.0, "amplitude": 1.0}, {"time": 0.01, "amplitude": 0.5}, {"time": 0.02, "amplitude": -0.5}]}"#,
    );
    let positive = write(
        &dir,
        "zv.toml",
        "[[mode]]\nfrequency = 50.0\n[curve]\nderivatives = 0\n",
    );
    let o = inshape(&["check", &positive, "--shaper", &shaper]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("amplitudes    positive: VIOLATED"),
        "{}",
        stdout(&o)
    );
    assert!(
        err_text(&o).contains("outside the amplitude rule"),
        "{}",
        stderr(&o)
    );
    let free = write(
        &dir,
        "zv-free.toml",
        "[[mode]]\nfrequency = 50.0\n[curve]\nderivatives = 0\n[shaper]\namplitudes = \"free\"\n",
    );
    let o = inshape(&["check", &free, "--shaper", &shaper, "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(json["rules"][0]["rule"], "amplitudes");
    assert_eq!(json["rules"][0]["passed"], true);
}

#[test]
fn limits_below_1e_6_are_refused_on_every_path() {
    let dir = common::temp_dir("limits_below_1e_6_are_refused_on_every_path");
    let spec = write(
        &dir,
        "tiny-limit.toml",
        "[[mode]]\nfrequency = 5.0\n[curve]\nhumps = 2\nlimit = 1e-300\n",
    );
    let band = write(
        &dir,
        "tiny-band.toml",
        "[[mode]]\nfrequency = 5.0\n[[band]]\nratio = [0.9, 1.1]\nlimit = 1e-10\n",
    );
    for args in [
        &[
            "design",
            "--builtin",
            "ei2",
            "--frequency",
            "5",
            "--limit",
            "1e-300",
        ][..],
        &[
            "design",
            "--builtin",
            "ei2",
            "--frequency",
            "5",
            "--limit",
            "1e-300",
            "--damping",
            "0.1",
        ],
        &[
            "sweep",
            "--builtin",
            "ei2",
            "--damping",
            "0:0.1:0.05",
            "--limit",
            "1e-7",
        ],
        &["design", &spec],
        &["check", &spec],
        &["design", &band],
        &["check", &band],
    ] {
        let o = inshape(args);
        let err = err_text(&o);
        assert!(matches!(o.status.code(), Some(1 | 2)), "{args:?}: {err}");
        assert!(stdout(&o).is_empty(), "{args:?}: {}", stdout(&o));
        assert!(err.contains("1e-6"), "{args:?}: {err}");
        // Numbers as people write them, not 300 zeros.
        assert!(!err.contains("0.0000000"), "{args:?}: {err}");
    }
    // A range of limits is refused under its own flag's name.
    let o = inshape(&[
        "sweep",
        "--builtin",
        "ei2",
        "--damping",
        "0:0.1:0.05",
        "--limits",
        "1e-7:0.05:0.01",
    ]);
    let err = err_text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    // The library refuses the range as `limits`; the command line shows its flag.
    assert!(err.contains("--limits reaches 1e-7"), "{err}");
    assert!(err.contains("start the --limits range at 1e-6"), "{err}");
    assert!(!err.contains("--limit "), "{err}");
    assert!(!err.contains('`'), "{err}");
}

/// Runs the binary, returning its output and how long it took.
fn timed(args: &[&str]) -> (std::process::Output, std::time::Duration) {
    let start = std::time::Instant::now();
    let o = inshape(args);
    (o, start.elapsed())
}

#[test]
fn every_command_honours_its_timeout() {
    let dir = common::temp_dir("every_command_honours_its_timeout");
    // A band over ratios 0.5 to 1000 (and one up to 1e8): minutes of dense
    // evaluation without a bound.
    let wide = write(
        &dir,
        "wide-band.toml",
        "[[mode]]\nfrequency = 50.0\n[[band]]\nratio = [0.5, 1000.0]\nlimit = 0.05\n",
    );
    let huge = write(
        &dir,
        "huge-band.toml",
        "[[mode]]\nfrequency = 50.0\n[[band]]\nratio = [0.5, 1e8]\nlimit = 0.05\n",
    );
    let many = impulses(&dir, "4096.json", 4096);
    let tune = long_tune(&dir);
    let tune: Vec<&str> = tune.iter().map(String::as_str).collect();
    for args in [
        &["design", &wide, "--timeout", "1"][..],
        &["design", &huge, "--timeout", "1"],
        &["check", &wide, "--timeout", "1"],
        &["plot", &wide, "--timeout", "1", "-o", "/dev/null"],
        &[
            "simulate",
            &wide,
            "--stiffness",
            "1:2:0.5",
            "--timeout",
            "1",
        ],
        &[
            "sweep",
            "--builtin",
            "ei",
            "--humps",
            "16",
            "--damping",
            "0:0.2:0.0001",
            "--timeout",
            "1",
        ],
        // The most a certificate evaluates, against the wide band.
        &["check", &wide, "--shaper", &many, "--timeout", "1"],
    ] {
        let (o, elapsed) = timed(args);
        // Generous slack for a loaded machine: the bound is timeout + 1 s.
        assert!(elapsed.as_secs_f64() < 6.0, "{args:?} took {elapsed:?}");
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        // A fast machine may finish the wide band inside its limit and
        // prove it infeasible; either way it stops in time with status 1.
        assert!(
            stderr(&o).contains("inshape::solve::timed_out")
                || stderr(&o).contains("inshape::tune::timed_out")
                || stderr(&o).contains("inshape::solve::infeasible")
                || stderr(&o).contains("inshape::solve::sweep_stopped"),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    // A tune keeps what it found by its limit: the fixed pick, exit 0 and a
    // warning; stopped while still reading (a loaded machine), it ends with
    // the time-out error like every command. Either way within the bound.
    let (o, elapsed) = timed(&[&tune[..], &["--timeout", "1"]].concat());
    assert!(elapsed.as_secs_f64() < 6.0, "took {elapsed:?}");
    match o.status.code() {
        Some(0) => {
            assert!(stderr(&o).contains("time limit"), "{}", stderr(&o));
            assert!(stdout(&o).contains("fixed pick (reference rule): "));
            assert!(stdout(&o).contains("[input_shaper]"), "{}", stdout(&o));
        }
        _ => assert!(stderr(&o).contains("timed_out"), "{}", stderr(&o)),
    }
    // The long built-in is many times its limit of work on any machine: the
    // library's own deadline check stops it, with the time-out error.
    let (o, elapsed) = timed(&[&LONG_BUILTIN[..], &["--timeout", "1"]].concat());
    assert!(elapsed.as_secs_f64() < 6.0, "took {elapsed:?}");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("inshape::solve::timed_out"),
        "{}",
        stderr(&o)
    );
    // That a stopped sweep still writes the members solved before the stop,
    // and says so, is checked with a stop after a known amount of work
    // (tests/sweep.rs), not a time that depends on the machine.
}

/// A JSON shaper of `n` equal impulses 0.1 ms apart.
fn impulses(dir: &Path, name: &str, n: usize) -> String {
    let all: Vec<String> = (0..n)
        .map(|i| {
            format!(
                "{{\"time\": {}, \"amplitude\": {}}}",
                i as f64 * 1e-4,
                1.0 / n as f64
            )
        })
        .collect();
    write(dir, name, &format!("{{\"impulses\": [{}]}}", all.join(",")))
}

#[test]
fn work_is_bounded_before_it_starts() {
    let dir = common::temp_dir("work_is_bounded_before_it_starts");
    let shaper = impulses(&dir, "20000.json", 20_000);
    let spec = common::spec_path("two-hump-ei.toml");
    let spec = spec.to_str().unwrap();
    // Eleven ZV modes convolved are 2^11 impulses.
    let modes: String = (0..11)
        .map(|i| format!("[[mode]]\nfrequency = {}.0\n", 10 + 7 * i))
        .collect();
    let eleven = write(
        &dir,
        "convolve-11.toml",
        &format!("{modes}[curve]\nderivatives = 0\n[shaper]\nmultimode = \"convolve\"\n"),
    );
    let cases: [(&[&str], i32, &str); 6] = [
        (
            &["design", &eleven, "--timeout", "2"],
            1,
            "2048 impulses, more than 1024",
        ),
        (
            &["check", spec, "--shaper", &shaper],
            1,
            "more than the 4096 a certificate evaluates",
        ),
        (
            &[
                "plot",
                "--builtin",
                "ei2",
                "--kind",
                "splane",
                "--ratios",
                "0.5:1e5",
                "-o",
                "/dev/null",
            ],
            2,
            "must lie in [0, 50]",
        ),
        (
            &[
                "simulate",
                "--builtin",
                "ei2",
                "--frequency",
                "0.159",
                "--stiffness",
                "1:40000:1",
            ],
            2,
            "more than the limit of 1e7",
        ),
        (&["design", "--timeout", "1e9", spec], 2, "at most 1e6"),
        (
            &[
                "sweep",
                "--builtin",
                "ei",
                "--humps",
                "16",
                "--damping",
                "0:0.2:0.00001",
            ],
            2,
            "more than 20000",
        ),
    ];
    for (args, code, fragment) in cases {
        let (o, elapsed) = timed(args);
        assert!(elapsed.as_secs_f64() < 5.0, "{args:?} took {elapsed:?}");
        assert_eq!(o.status.code(), Some(code), "{args:?}: {}", stderr(&o));
        assert!(err_text(&o).contains(fragment), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn command_csv_takes_one_header_skips_a_bom_and_locates_errors() {
    let dir = common::temp_dir("command_csv_takes_one_header_skips_a_bom_and_locates_errors");
    let base = [
        "simulate",
        "--builtin",
        "zvd",
        "--frequency",
        "1",
        // Soft springs: the rows' 0.25 s step is below a tenth of their
        // periods (2.8 s and 3.1 s) and the ZVD's spacing (0.5 s).
        "--stiffness",
        "4:5:1",
        "--format",
        "json",
    ];
    let run = |csv: &str, name: &str| {
        let path = write(&dir, name, csv);
        let mut args: Vec<&str> = base.to_vec();
        args.extend(["--command", &path]);
        let o = inshape(&args);
        (o, path)
    };
    let rows = "0,0\n0.25,0.5\n0.5,1\n0.75,1\n";
    let (plain, _) = run(rows, "plain.csv");
    assert_eq!(plain.status.code(), Some(0), "{}", stderr(&plain));
    let (bom, _) = run(&format!("\u{feff}{rows}"), "bom.csv");
    assert_eq!(stdout(&bom), stdout(&plain), "a BOM changed the result");
    let (header, _) = run(&format!("time,position\n{rows}"), "header.csv");
    assert_eq!(stdout(&header), stdout(&plain));
    // FILE:LINE:COLUMN: at the bad field (columns counted by hand), FILE:LINE:
    // for a file that is wrong as a whole.
    for (csv, location, fragment) in [
        (
            format!("time,position\nunits,m\n{rows}"),
            "2:1:",
            "only one header line",
        ),
        ("time,position\n".to_string(), "1:", "no rows of numbers"),
        (format!("{rows}1,1e999\n"), "5:3:", "not a finite number"),
        // 1e308 is finite, but the command's slopes would overflow.
        (format!("{rows}1,1e308\n"), "5:3:", "`1e308` is too large"),
        (format!("{rows}1,x\n"), "5:3:", "`x` is not a number"),
        (format!("{rows} 1 , x\n"), "5:6:", "`x` is not a number"),
    ] {
        let (o, path) = run(&csv, "bad.csv");
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let err = err_text(&o);
        assert!(err.contains(&format!("{path}:{location} ")), "{err}");
        assert!(err.contains(fragment), "{err}");
    }
}

#[test]
fn a_failed_result_never_replaces_an_existing_output_file_unless_forced() {
    let dir =
        common::temp_dir("a_failed_result_never_replaces_an_existing_output_file_unless_forced");
    let good = "an earlier good result\n";
    let path = write(&dir, "kept.txt", good);
    // Table 1's three-hump fit at damping 0.2 fails the exact spec.
    let fit = [&EI3_PAPER_FIT[..], &["-o", &path]].concat();
    let o = inshape(&fit);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&path).unwrap(), good);
    assert!(err_text(&o).contains("kept the existing"), "{}", stderr(&o));
    // A stopped sweep: its rows are kept out of the good file too.
    let sweep = [&FOLDING_SWEEP[..], &["--format", "csv", "-o", &path]].concat();
    let o = inshape(&sweep);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&path).unwrap(), good);
    // --force writes the failed result, marked as such.
    let mut forced = sweep.to_vec();
    forced.push("--force");
    let o = inshape(&forced);
    assert_eq!(o.status.code(), Some(1));
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.lines()
            .last()
            .unwrap()
            .starts_with("# STOPPED at V = 0.07"),
        "{text}"
    );
    // A new file gets the failed result (nothing to protect), and every -o
    // write says so; no temporary file is left behind.
    let fresh = dir.join("fresh.txt");
    let mut args = fit.to_vec();
    args.pop();
    let fresh_path = fresh.to_str().unwrap();
    args.push(fresh_path);
    let o = inshape(&args);
    assert_eq!(o.status.code(), Some(1));
    assert!(std::fs::read_to_string(&fresh).unwrap().contains("FAILED"));
    assert!(
        stderr(&o).contains(&format!("wrote {fresh_path}")),
        "{}",
        stderr(&o)
    );
    let spec = common::spec_path("two-hump-ei.toml");
    let o = inshape(&["design", spec.to_str().unwrap(), "-o", &path]);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        stderr(&o).contains(&format!("wrote {path}")),
        "{}",
        stderr(&o)
    );
    let leftovers: Vec<_> = std::fs::read_dir(&*dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn verbose_design_shows_its_phases() {
    let spec = common::spec_path("two-mode-band.toml");
    let o = inshape(&["design", spec.to_str().unwrap(), "-v"]);
    let err = stderr(&o);
    // Every step of the duration search, numbered, with its verdict.
    assert!(
        err.contains("band duration search, step 1: grid of"),
        "{err}"
    );
    assert!(
        err.contains("(feasible)") && err.contains("(infeasible)"),
        "{err}"
    );
    assert!(err.contains("certificate: dense evaluation"), "{err}");
    let spec = common::spec_path("two-hump-ei.toml");
    let o = inshape(&["design", spec.to_str().unwrap(), "-v"]);
    assert!(
        stderr(&o).contains("exact system: seed 1 of"),
        "{}",
        stderr(&o)
    );
    let o = inshape(&["design", spec.to_str().unwrap()]);
    assert!(!stderr(&o).contains("seed"), "{}", stderr(&o));
}

/// Sends SIGINT to a running child, as Ctrl-C in a terminal does.
fn interrupt(child: &std::process::Child) {
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
}

#[test]
fn ctrl_c_ends_every_long_command_promptly_with_status_130() {
    let dir = common::temp_dir("ctrl_c_ends_every_long_command_promptly_with_status_130");
    let huge = write(
        &dir,
        "ctrl-c-band.toml",
        "[[mode]]\nfrequency = 50.0\n[[band]]\nratio = [0.5, 1e8]\nlimit = 0.05\n",
    );
    let tune = long_tune(&dir);
    let tune: Vec<&str> = tune.iter().map(String::as_str).collect();
    let sweep = [
        "sweep",
        "--builtin",
        "ei",
        "--humps",
        "16",
        "--damping",
        "0:0.19998:0.00001",
    ];
    // Each runs for many seconds (up to its 120 s default) when left alone.
    for args in [
        &["design", &huge][..],
        &LONG_BUILTIN,
        &["check", &huge],
        &["plot", &huge, "-o", "/dev/null"],
        &["simulate", &huge, "--stiffness", "1:2:0.5"],
        &sweep,
        &tune,
    ] {
        let mut child = common::command()
            .args(args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("the binary runs");
        std::thread::sleep(std::time::Duration::from_millis(700));
        assert!(child.try_wait().unwrap().is_none(), "{args:?} ended early");
        interrupt(&child);
        let sent = std::time::Instant::now();
        // Generous for a loaded machine: the contract is about half a second.
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            assert!(
                sent.elapsed().as_secs_f64() < 10.0,
                "{args:?} ignored Ctrl-C"
            );
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        let err = String::from_utf8_lossy(&child.wait_with_output().unwrap().stderr).into_owned();
        assert_eq!(status.code(), Some(130), "{args:?}: {err}");
        assert!(err.contains("inshape::solve::cancelled"), "{args:?}: {err}");
        assert!(err.contains("cancelled"), "{args:?}: {err}");
    }
}

#[test]
fn grid_rules_print_the_numbers_the_user_typed() {
    let dir = common::temp_dir("grid_rules_print_the_numbers_the_user_typed");
    // 0.0014 s and 0.07 s at 50 Hz are 0.06999999999999999 and
    // 3.5000000000000004 periods in floating point.
    let spec = write(&dir,
        "grid-seconds.toml",
        "[[mode]]\nfrequency = 50.0\n[[band]]\nratio = [0.9, 1.1]\nlimit = 0.05\n[grid]\nstep_seconds = 0.0014\nmax_duration_seconds = 0.07\n",
    );
    let o = inshape(&["check", &spec]);
    let text = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        text.contains("every time a multiple of 0.07 periods: met"),
        "{text}"
    );
    assert!(text.contains("at most 3.5 periods: met"), "{text}");
    assert!(
        !text.contains("9999999") && !text.contains("0000000004"),
        "{text}"
    );
    // The same in a refusal: a step far too fine for its grid.
    let fine = write(&dir,
        "grid-fine.toml",
        "[[mode]]\nfrequency = 50.0\n[[band]]\nratio = [0.9, 1.1]\nlimit = 0.05\n[grid]\nstep_seconds = 0.000014\nmax_duration_seconds = 0.07\n",
    );
    let o = inshape(&["check", &fine]);
    let err = err_text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(
            "a step of 0.0007 periods up to 3.5 periods makes 5000 grid points, more than 4000"
        ),
        "{err}"
    );
}

#[test]
fn a_hostile_name_is_inert_in_every_format() {
    let dir = common::temp_dir("a_hostile_name_is_inert_in_every_format");
    // One printable line that closes a C comment, opens a string and carries
    // a G-code command after a comment mark.
    let name = r#"x */ int evil; /* " M112 ; y # z"#;
    let spec = write(
        &dir,
        "hostile-name.toml",
        &format!(
            "name = {}\n[[mode]]\nfrequency = 50.0\n[curve]\nderivatives = 0\n",
            toml_string(name)
        ),
    );
    let formats = [
        "table",
        "json",
        "toml",
        "csv",
        "rrf",
        "rrf35",
        "klipper",
        "klipper-fork",
        "marlin",
        "c",
    ];
    for format in formats {
        let o = inshape(&["design", &spec, "--format", format]);
        assert_eq!(o.status.code(), Some(0), "{format}: {}", stderr(&o));
        let text = stdout(&o);
        let lines = || text.lines();
        match format {
            "json" => {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                assert_eq!(v["name"], name);
            }
            "rrf" | "rrf35" | "marlin" => assert!(
                lines().all(|l| l.starts_with(';') || l.starts_with("M593")),
                "{format}: {text}"
            ),
            "klipper" | "klipper-fork" => assert!(
                lines().all(|l| l.starts_with('#')
                    || l.starts_with("[input_shaper]")
                    || l.starts_with("shaper_")
                    || l.starts_with("damping_ratio_")),
                "{format}: {text}"
            ),
            "c" => {
                // Every comment closes exactly once, at its end; the name's
                // quote is escaped in the string.
                for l in lines().filter(|l| l.starts_with("/*")) {
                    assert_eq!(l.matches("*/").count(), 1, "{l}");
                    assert!(l.ends_with("*/"), "{l}");
                }
                assert!(text.contains(r#"\" M112"#), "{text}");
            }
            _ => {}
        }
        assert!(
            !lines().any(|l| l.trim_start().starts_with("M112")),
            "{format}: {text}"
        );
    }
}

/// `s` as a TOML basic string.
fn toml_string(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

#[test]
fn every_output_file_write_says_wrote() {
    let dir = common::temp_dir("every_output_file_write_says_wrote");
    let spec = common::spec_path("two-hump-ei.toml");
    let spec = spec.to_str().unwrap();
    let second = common::spec_path("second-mode-zero.toml");
    let second = second.to_str().unwrap();
    let recording = common::data_path("raw_data_x_synthetic.csv.gz");
    let recording = recording.to_string_lossy().into_owned();
    let file = dir.join("written.out");
    let path = file.to_str().unwrap();
    for args in [
        &["design", spec, "-o", path][..],
        &[
            "design",
            "--builtin",
            "ei2",
            "--frequency",
            "50",
            "--sample-rate",
            "1000",
            "--format",
            "c",
            "-o",
            path,
        ],
        &["design", second, "--branches", "-o", path],
        &["plot", spec, "-o", path],
        &[
            "simulate",
            "--builtin",
            "zvd",
            "--frequency",
            "1",
            "--stiffness",
            "39:40:1",
            "-o",
            path,
        ],
        &[
            "sweep",
            "--builtin",
            "ei2",
            "--damping",
            "0:0.1:0.05",
            "-o",
            path,
        ],
        &["tune", &recording, "-o", path],
    ] {
        let _ = std::fs::remove_file(&file);
        let o = inshape(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("wrote {path}")),
            "{args:?}: {}",
            stderr(&o)
        );
        assert!(std::fs::metadata(&file).unwrap().len() > 0, "{args:?}");
        // -q keeps stderr for failures only.
        let mut quiet = args.to_vec();
        quiet.push("-q");
        let o = inshape(&quiet);
        assert!(!stderr(&o).contains("wrote"), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn numeric_flags_read_and_echo_numbers_as_typed() {
    let cases: [(&[&str], &str); 7] = [
        (
            &["design", "--builtin", "zv", "--frequency", "1e309"],
            "`1e309` is beyond the largest number",
        ),
        (
            &["design", "--builtin", "zv", "--frequency", "nan"],
            "`nan` is not a number",
        ),
        (
            &["design", "--builtin", "zv", "--frequency", "1e308"],
            "--frequency 1e308 is outside",
        ),
        (
            &[
                "design",
                "--builtin",
                "zv",
                "--frequency",
                "5",
                "--damping",
                "-0.1",
            ],
            "--damping -0.1 is outside [0, 1)",
        ),
        (
            &[
                "design",
                "--builtin",
                "zv",
                "--frequency",
                "5",
                "--sample-rate",
                "1e308",
            ],
            "--sample-rate 1e308 is not a rate",
        ),
        (
            &[
                "simulate",
                "--builtin",
                "zv",
                "--frequency",
                "1",
                "--stiffness",
                "1:2:1",
                "--mass",
                "-1",
            ],
            "'--mass <M>': `-1` is not positive",
        ),
        (&["--timeout", "1e9", "list"], "at most 1e6"),
    ];
    for (args, fragment) in cases {
        let o = inshape(args);
        let err = err_text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(fragment), "{args:?}: {err}");
        assert!(!err.contains("0000000000"), "{args:?}: {err}");
    }
}

/// Runs `args` with each `--format` and asserts exit status 1 and that the
/// output carries that format's `marker`.
fn fails_in_every_format(args: &[&str], cases: &[(&str, &str)]) {
    for &(format, marker) in cases {
        let o = inshape(&[args, &["--format", format]].concat());
        assert_eq!(o.status.code(), Some(1), "{format}");
        assert!(stdout(&o).contains(marker), "{format}: {}", stdout(&o));
    }
}

#[test]
fn a_failed_result_says_so_in_every_format() {
    // Table 1's three-hump fit at damping 0.2 fails the exact spec (V
    // reaches about 0.0536 between its zeros).
    fails_in_every_format(
        &EI3_PAPER_FIT,
        &[
            ("table", "certificate: FAILED"),
            ("json", "\"passed\": false"),
            ("toml", "passed = false"),
            ("csv", "# certificate FAILED"),
            ("rrf", "certificate FAILED"),
            ("rrf35", "certificate FAILED"),
            ("klipper", "certificate FAILED"),
            ("c", "_CERTIFIED 0"),
        ],
    );
    // A sweep past the end of the four-hump family at V = 0.07 (it folds
    // near damping 0.19): every format carries the stop.
    fails_in_every_format(
        &FOLDING_SWEEP,
        &[
            ("table", "STOPPED at damping 0.2"),
            ("json", "\"stopped\": \"at damping 0.2"),
            ("csv", "# STOPPED at V = 0.07 at damping 0.2"),
            ("c", "_COMPLETE 0"),
        ],
    );
}

#[test]
fn a_shaper_too_long_to_evaluate_is_refused_not_passed() {
    let dir = common::temp_dir("a_shaper_too_long_to_evaluate_is_refused_not_passed");
    // 1e308 s is finite, but 5e309 periods of the 50 Hz mode are not: this
    // was certified PASSED with V = NaN everywhere.
    let cfg = write(
        &dir,
        "overflow.cfg",
        "shaper_type_x: custom\nshaper_a_x: 0.5, 0.5\nshaper_t_x: 0, 1e308\n",
    );
    let spec = common::spec_path("two-hump-ei.toml");
    let o = inshape(&["check", spec.to_str().unwrap(), "--shaper", &cfg]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(!stdout(&o).contains("PASSED"), "{}", stdout(&o));
    assert!(!stdout(&o).contains("NaN"), "{}", stdout(&o));
    assert!(err_text(&o).contains("non-finite time"), "{}", stderr(&o));
}
