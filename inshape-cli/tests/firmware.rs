//! Firmware targets through the binary: the formats and flags of
//! docs/firmware.md, run as written there.

mod common;

use common::{
    eq1, inshape, root, run_failing, run_ok, run_usage_error, smoothing, stderr, stdout,
    stdout_json, words,
};
use std::f64::consts::PI;
use std::path::Path;

/// The whitespace-separated fields of the first line starting with `name `.
fn columns<'a>(text: &'a str, name: &str) -> Vec<&'a str> {
    text.lines()
        .find(|l| l.starts_with(&format!("{name} ")))
        .unwrap_or_else(|| panic!("no `{name}` row in\n{text}"))
        .split_whitespace()
        .collect()
}

/// The `# name ...` comparison row of a klipper-mainline output.
fn mainline_row<'a>(text: &'a str, name: &str) -> Vec<&'a str> {
    text.lines()
        .filter_map(|l| l.strip_prefix("# "))
        .find(|l| l.starts_with(&format!("{name} ")))
        .unwrap_or_else(|| panic!("no `{name}` row in\n{text}"))
        .split_whitespace()
        .collect()
}

/// Klipper's EI fit at V = 0.05 written out from its published polynomials
/// (times in seconds at `f` Hz, amplitudes normalised).
fn klipper_ei(f: f64, z: f64) -> (Vec<f64>, Vec<f64>) {
    let v = 0.05;
    let a1 = 0.24968 + 0.24961 * v + (0.80008 + 1.23328 * v) * z + (0.49599 + 3.17316 * v) * z * z;
    let a3 = 0.25149 + 0.21474 * v + (-0.83249 + 1.41498 * v) * z + (0.85181 - 4.90094 * v) * z * z;
    let a2 = 1.0 - a1 - a3;
    let t2 = 0.4999
        + (0.46159 + 8.57843 * v) * v * z
        + (4.26169 - 108.644 * v) * v * z * z
        + (1.75601 + 336.989 * v) * v * z * z * z;
    let td = 1.0 / (f * (1.0 - z * z).sqrt());
    (vec![0.0, t2 * td, td], vec![a1, a2, a3])
}

/// `max V` of eq. 1 over `n` evenly spaced ratios of `[lo, hi]` (mode `f` Hz).
fn dense_max(t: &[f64], a: &[f64], f: f64, z: f64, [lo, hi]: [f64; 2], n: usize) -> f64 {
    (0..n)
        .map(|k| {
            let r = lo + (hi - lo) * k as f64 / (n - 1) as f64;
            eq1(t, a, 2.0 * PI * f * r, z)
        })
        .fold(0.0, f64::max)
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = inshape(args);
    serde_json::from_str(&stdout(&o)).unwrap_or_else(|e| panic!("{e}: {}", stderr(&o)))
}

/// The path of `name` in the test's own `dir`, as text.
fn tmp(dir: &Path, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}

#[test]
fn klipper_lines_round_trip_through_check_on_either_axis() {
    let dir = common::temp_dir("klipper_lines_round_trip_through_check_on_either_axis");
    let cfg = tmp(&dir, "printer.cfg");
    run_ok(&[
        "design",
        "specs/two-hump-ei.toml",
        "--format",
        "klipper-fork",
        "--axis",
        "y",
        "-o",
        &cfg,
    ]);
    let text = std::fs::read_to_string(&cfg).unwrap();
    assert!(text.contains("shaper_type_y: custom"), "{text}");
    let o = run_ok(&["check", "specs/two-hump-ei.toml", "--shaper", &cfg]);
    assert!(stderr(&o).contains("read as Klipper fork custom shaper (axis y)"));
    // The same file named as the fork's format; mainline's format refuses
    // the fork's keys (mainline Klipper rejects them too).
    let o = run_ok(&[
        "check",
        "specs/two-hump-ei.toml",
        "--shaper",
        &cfg,
        "--shaper-format",
        "klipper-fork",
    ]);
    assert!(stderr(&o).contains("read as Klipper fork custom shaper (axis y)"));
    let o = inshape(&[
        "check",
        "specs/two-hump-ei.toml",
        "--shaper",
        &cfg,
        "--shaper-format",
        "klipper",
    ]);
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("klipper-fork"), "{}", stderr(&o));
    // The fork runs at most 5 impulses: a 4-hump EI (6) is refused with
    // status 2, as --format rrf refuses it.
    for format in ["klipper-fork", "rrf"] {
        let o = inshape(&words(&format!(
            "design --builtin ei --humps 4 --frequency 50 --format {format}"
        )));
        assert_eq!(o.status.code(), Some(2), "{format}: {}", stderr(&o));
        assert!(stdout(&o).is_empty(), "{format}: {}", stdout(&o));
    }
    // `klipper` is mainline: its named types, never the fork's keys.
    let o = run_ok(&words(
        "design --builtin ei --humps 4 --frequency 50 --format klipper",
    ));
    assert!(!stdout(&o).contains("shaper_a_"), "{}", stdout(&o));
    assert!(stdout(&o).contains("shaper_type_x: "), "{}", stdout(&o));
}

#[test]
fn rrf_lines_of_both_versions_and_named_shapers_are_checked() {
    let dir = common::temp_dir("rrf_lines_of_both_versions_and_named_shapers_are_checked");
    // The 7-decimal 3.6 and 3.4/3.5 lines read back within RRF's precision:
    // the spec's pinned zero is then 1.4e-6, not 1e-9, and check says so.
    for format in ["rrf", "rrf35"] {
        let g = tmp(&dir, &format!("{format}.g"));
        run_ok(&[
            "design",
            "specs/two-hump-ei.toml",
            "--format",
            format,
            "-o",
            &g,
        ]);
        let o = run_failing(&[
            "check",
            "specs/two-hump-ei.toml",
            "--shaper",
            &g,
            "--format",
            "json",
        ]);
        let c = stdout_json(&o);
        let excess = c["max_excess"].as_f64().unwrap();
        assert!(excess > 1e-7 && excess < 1e-5, "{format}: {excess}");
    }
    // RepRapFirmware's own ei2 at 50 Hz, damping 0.1 against the exact ei2:
    // V at the model frequency 1.56e-3 where the exact design has a zero.
    let g = tmp(&dir, "ei2.g");
    std::fs::write(&g, "M593 P\"ei2\" F50 S0.1\n").unwrap();
    let o = inshape(&[
        "check",
        "specs/two-hump-ei.toml",
        "--shaper",
        &g,
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let c = stdout_json(&o);
    let pinned = c["pinned"][0]["value"].as_f64().unwrap();
    assert!((pinned - 1.558e-3).abs() < 1e-5, "{pinned}");
}

#[test]
fn marlin_takes_zv_only() {
    let o = run_ok(&words(
        "design --builtin zv --frequency 40 --damping 0.1 --format marlin",
    ));
    // The design's echo is half a damped period late; Marlin's comes half
    // the undamped period of F late: F = 40 sqrt(1 - 0.1^2).
    assert_eq!(stdout(&o).lines().last(), Some("M593 X F39.7995 D0.100000"));
    let o = inshape(&words("design specs/two-hump-ei.toml --format marlin"));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("runs only ZV"), "{}", stderr(&o));
}

#[test]
fn sample_rate_header_says_what_it_is() {
    let o = run_ok(&words(
        "design --builtin ei2 --frequency 50 --damping 0.1 --sample-rate 1000 --format c",
    ));
    let h = stdout(&o);
    assert!(
        h.contains("equivalent band V <= 0.05 over ratio 0.599 to 1.4586"),
        "{h}"
    );
    assert!(h.contains("#define INSHAPE_EI2_SAMPLE_RATE_HZ 1000.0"));
    assert!(h.contains("Q15: certificate PASSED"));
    // A bad rate is a usage error naming the flag.
    let o = run_usage_error(&words(
        "design --builtin zv --frequency 40 --sample-rate=-5",
    ));
    assert!(stderr(&o).contains("--sample-rate"), "{}", stderr(&o));
}

#[test]
fn a_rate_too_slow_for_the_shaper_states_its_bound_rounded() {
    // At 51 Hz the 50 Hz mode's default grid (up to 4 periods) ends at its
    // 4th sample, 4 / 51 s = 200 / 51 periods (3.921568...), and no shaper
    // on it meets the spec: the message gives that bound to 6 digits.
    let o = run_failing(&words(
        "design --builtin zvd --frequency 50 --sample-rate 51",
    ));
    let bound = format!("{:.5}", 200.0 / 51.0);
    assert_eq!(bound, "3.92157");
    let text = common::unwrapped(&stderr(&o));
    assert!(text.contains("inshape::solve::infeasible"), "{text}");
    assert!(
        text.contains(&format!("no shaper of at most {bound} reference periods")),
        "{text}"
    );
}

#[test]
fn firmware_builtins_are_listed_and_compared() {
    let dir = common::temp_dir("firmware_builtins_are_listed_and_compared");
    let o = inshape(&["list"]);
    let t = stdout(&o);
    // Table 1's last time, 1.49920 undamped periods (the paper's M0 of t4).
    let ei2 = columns(&t, "rrf:ei2");
    assert_eq!(ei2[1], "4", "{t}");
    assert_eq!(ei2[2], "1.499200", "{t}");
    let svg = tmp(&dir, "rrf.svg");
    let o = run_ok(&[
        "plot",
        "--builtin",
        "ei2",
        "--frequency",
        "50",
        "--damping",
        "0.1",
        "--compare",
        "rrf:ei2",
        "-o",
        &svg,
    ]);
    assert!(stderr(&o).contains("`rrf:ei2` fails its own certificate"));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("rrf:ei2"));
}

#[test]
fn list_takes_damping_limit_and_frequency() {
    let o = run_ok(&words("list --damping 0.1 --frequency 50 --limit 0.03"));
    let t = stdout(&o);
    // ZV lasts half a damped period: 0.5 / sqrt(1 - 0.1^2) periods, 10.050378 ms at 50 Hz.
    let zv = t.lines().find(|l| l.starts_with("zv ")).unwrap();
    let cols: Vec<&str> = zv.split_whitespace().collect();
    let periods: f64 = cols[2].parse().unwrap();
    let ms: f64 = cols[3].parse().unwrap();
    assert!((periods - 0.5 / 0.99f64.sqrt()).abs() < 1e-6, "{zv}");
    assert!(
        (ms - 1e3 * 0.5 / 0.99f64.sqrt() / 50.0).abs() < 1e-6,
        "{zv}"
    );
    assert!(t.contains("I(3 %)"), "{t}");
    let o = run_usage_error(&["list", "--damping", "2"]);
    assert!(stderr(&o).contains("--damping"), "{}", stderr(&o));
}

#[test]
fn mainline_lines_name_the_closest_family_and_what_its_fit_loses() {
    let dir = common::temp_dir("mainline_lines_name_the_closest_family_and_what_its_fit_loses");
    let o = run_ok(&words(
        "design specs/ei.toml --format klipper-mainline --axis y",
    ));
    let text = stdout(&o);
    let tail: Vec<&str> = text.lines().rev().take(4).collect();
    assert_eq!(
        tail,
        [
            "damping_ratio_y: 0.05",
            "shaper_freq_y: 40",
            "shaper_type_y: ei",
            "[input_shaper]"
        ],
        "{text}"
    );
    // The spec's region: between the exact EI's designed zeros.
    let design = json(&words("design specs/ei.toml --format json"));
    let cert = &design["certificate"];
    let region = [
        cert["curve"][0]["region"][0].as_f64().unwrap(),
        cert["curve"][0]["region"][1].as_f64().unwrap(),
    ];
    let (t, a) = klipper_ei(40.0, 0.05);
    let sum: f64 = a.iter().sum();
    let a: Vec<f64> = a.iter().map(|x| x / sum).collect();
    // Columns: name, duration [ms], worst V, V at model, I, max |dV|, verdict.
    let ei = mainline_row(&text, "ei");
    let worst: f64 = ei[2].parse().unwrap();
    let dense = dense_max(&t, &a, 40.0, 0.05, region, 200_001);
    assert!((worst - dense).abs() < 2e-6, "{worst} vs {dense}");
    assert!(
        dense > 0.05,
        "the fit's hump exceeds the exact 5 %: {dense}"
    );
    let at_model: f64 = ei[3].parse().unwrap();
    let v1 = eq1(&t, &a, 2.0 * PI * 40.0, 0.05);
    assert!((at_model - v1).abs() < 1e-3 * v1, "{at_model} vs {v1}");
    // V at the model is above the limit, so I(0.05) is empty.
    assert!(v1 > 0.05);
    assert_eq!(ei[4], "0.0000", "{text}");
    // The exact design's I(0.05) as its certificate measures it.
    let i_design: f64 = mainline_row(&text, "design")[4].parse().unwrap();
    let width = cert["insensitivity"]["width"].as_f64().unwrap();
    assert!((i_design - width).abs() < 1e-4, "{i_design} vs {width}");
    // max |dV| over the design's I(0.05) range, from both curves densely.
    let times: Vec<f64> = design["impulses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["time"].as_f64().unwrap())
        .collect();
    let amps: Vec<f64> = design["impulses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["amplitude"].as_f64().unwrap())
        .collect();
    let (lo, hi) = (
        cert["insensitivity"]["low"].as_f64().unwrap(),
        cert["insensitivity"]["high"].as_f64().unwrap(),
    );
    let gap = (0..100_001)
        .map(|k| {
            let w = 2.0 * PI * 40.0 * (lo + (hi - lo) * k as f64 / 100_000.0);
            (eq1(&t, &a, w, 0.05) - eq1(&times, &amps, w, 0.05)).abs()
        })
        .fold(0.0, f64::max);
    let shown: f64 = ei[5].parse().unwrap();
    assert!((shown - gap).abs() < 2e-3 * gap, "{shown} vs {gap}");
    assert!(gap < 0.2 * 0.05, "close: {gap}");

    // The lines read back as what mainline Klipper runs, held to the spec.
    let cfg = tmp(&dir, "mainline.cfg");
    std::fs::write(&cfg, &text).unwrap();
    let o = run_failing(&[
        "check",
        "specs/ei.toml",
        "--shaper",
        &cfg,
        "--format",
        "json",
    ]);
    assert!(
        stderr(&o).contains("read as mainline Klipper ei at 40 Hz, damping 0.05 (axis y)"),
        "{}",
        stderr(&o)
    );
    // The curve rule on the shaper itself: its hump at the model frequency
    // is V(1) (dense above), not the limit, so the check fails by that much.
    let c = stdout_json(&o);
    let excess = c["max_excess"].as_f64().unwrap();
    assert!(excess >= v1 - 0.05 - 1e-9, "{excess} vs {}", v1 - 0.05);
    assert!(
        c["failures"]
            .to_string()
            .contains("at the mode's frequency"),
        "{c}"
    );
}

#[test]
fn mainline_says_when_no_family_is_close() {
    // A four-hump EI: I(5 %) 1.14, far wider than any mainline family's.
    let o = run_ok(&words(
        "design --builtin ei --humps 4 --frequency 40 --format klipper-mainline",
    ));
    let text = stdout(&o);
    assert!(
        stderr(&o).contains("no mainline Klipper family is close"),
        "{}",
        stderr(&o)
    );
    // Nothing a config would read: every line is a comment.
    assert!(text.lines().all(|l| l.starts_with('#')), "{text}");
    assert!(text.contains("# shaper_type_x: 3hump_ei"), "{text}");
    // Every family's curve is more than a fifth of the limit away.
    for family in ["zv", "mzv", "zvd", "ei", "2hump_ei", "3hump_ei"] {
        let d: f64 = mainline_row(&text, family)[5].parse().unwrap();
        assert!(d > 0.2 * 0.05, "{family}: {d}");
    }
    // Mainline Klipper has no sample grid.
    run_usage_error(&words(
        "design specs/ei.toml --format klipper-mainline --sample-rate 1000",
    ));
}

#[test]
fn branches_refuse_every_firmware_format() {
    for format in [
        "rrf",
        "rrf35",
        "klipper",
        "klipper-mainline",
        "klipper-fork",
        "marlin",
        "c",
    ] {
        let o = inshape(&[
            "design",
            "specs/second-mode-zero.toml",
            "--branches",
            "--format",
            format,
        ]);
        assert_eq!(o.status.code(), Some(2), "{format}: {}", stderr(&o));
        assert!(stderr(&o).contains("takes one"), "{format}: {}", stderr(&o));
    }
}

#[test]
fn klipper_builtins_compare_in_plot_check_and_list() {
    let dir = common::temp_dir("klipper_builtins_compare_in_plot_check_and_list");
    // plot --compare draws them for what they are.
    let svg = tmp(&dir, "klipper.svg");
    run_ok(&[
        "plot",
        "--builtin",
        "ei",
        "--frequency",
        "50",
        "--damping",
        "0.1",
        "--compare",
        "klipper:ei,klipper:mzv,klipper:zv,klipper:zvd,klipper:2hump_ei,klipper:3hump_ei",
        "-o",
        &svg,
    ]);
    let drawn = std::fs::read_to_string(&svg).unwrap();
    for name in ["klipper:ei", "klipper:mzv", "klipper:3hump_ei"] {
        assert!(drawn.contains(name), "{name} not drawn");
    }
    run_usage_error(&[
        "plot",
        "--builtin",
        "ei",
        "--compare",
        "klipper:zz",
        "-o",
        &svg,
    ]);

    // check --shaper reads mainline's SET_INPUT_SHAPER: Table 1's two-hump
    // EI (the paper's coefficients, times in undamped periods) leaves V at
    // the model frequency where the exact design has its zero.
    let g = tmp(&dir, "two-hump.gcode");
    std::fs::write(
        &g,
        "SET_INPUT_SHAPER SHAPER_TYPE_X=2hump_ei SHAPER_FREQ_X=50 DAMPING_RATIO_X=0.1\n",
    )
    .unwrap();
    let c = json(&[
        "check",
        "specs/two-hump-ei.toml",
        "--shaper",
        &g,
        "--format",
        "json",
    ]);
    let z: f64 = 0.1;
    let poly = |m: [f64; 4]| m[0] + m[1] * z + m[2] * z * z + m[3] * z * z * z;
    let t: Vec<f64> = [
        [0.0; 4],
        [0.49890, 0.16270, -0.54262, 6.16180],
        [0.99748, 0.18382, -1.58270, 8.17120],
        [1.49920, -0.09297, -0.28338, 1.85710],
    ]
    .map(poly)
    .to_vec();
    let a: Vec<f64> = [
        [0.16054, 0.76699, 2.26560, -1.22750],
        [0.33911, 0.45081, -2.58080, 1.73650],
        [0.34089, -0.61533, -0.68765, 0.42261],
        [0.15997, -0.60246, 1.00280, -0.93145],
    ]
    .map(poly)
    .to_vec();
    let sum: f64 = a.iter().sum();
    let a: Vec<f64> = a.iter().map(|x| x / sum).collect();
    let v1 = eq1(&t, &a, 2.0 * PI, z);
    let pinned = c["pinned"][0]["value"].as_f64().unwrap();
    assert!((pinned - v1).abs() < 1e-9, "{pinned} vs {v1}");
    assert_eq!(c["passed"], false);
    // A mainline config with both axes is refused, not guessed.
    let both = tmp(&dir, "both.cfg");
    std::fs::write(
        &both,
        "[input_shaper]\nshaper_freq_x: 48.6\nshaper_freq_y: 38.2\nshaper_type: mzv\n",
    )
    .unwrap();
    let o = run_failing(&["check", "specs/two-hump-ei.toml", "--shaper", &both]);
    assert!(
        stderr(&o).starts_with("inshape::shaper::ambiguous\n"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("several axes (x, y)"), "{}", stderr(&o));
    // An unknown type is located.
    std::fs::write(
        &both,
        "[input_shaper]\nshaper_freq_x: 48.6\nshaper_type_x: zz\n",
    )
    .unwrap();
    let o = run_failing(&["check", "specs/two-hump-ei.toml", "--shaper", &both]);
    assert!(
        stderr(&o).starts_with("inshape::shaper::syntax\n"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("line 3, column 16"), "{}", stderr(&o));
}

#[test]
fn list_shows_klippers_smoothing_and_max_accel_at_the_frequency() {
    let o = run_ok(&words("list --damping 0.1 --frequency 50"));
    let text = stdout(&o);
    // ZV at 50 Hz, damping 0.1: A = [1, K] at [0, t_d / 2].
    let z: f64 = 0.1;
    let k = (-z * PI / (1.0 - z * z).sqrt()).exp();
    let td = 1.0 / (50.0 * (1.0 - z * z).sqrt());
    let klipper = (vec![0.0, td / 2.0], vec![1.0, k]);
    // Marlin's ZV: the echo half the undamped period later, 54/128 of the
    // step at damping 0.1 (its stepper's 1/128 steps).
    let marlin = (vec![0.0, 0.5 / 50.0], vec![74.0 / 128.0, 54.0 / 128.0]);
    // Columns: name, impulses, duration [T], [ms], I, smoothing, max_accel.
    for (name, (t, a)) in [
        ("zv", &klipper),
        ("klipper:zv", &klipper),
        ("marlin:zv", &marlin),
    ] {
        let s = smoothing(t, a, 5000.0, 5.0);
        // max_accel by bisection on the definition.
        let (mut lo, mut hi) = (0.0, 1e6);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if smoothing(t, a, mid, 5.0) < 0.12 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let row = columns(&text, name);
        let shown: f64 = row[5].parse().unwrap();
        assert!((shown - s).abs() < 5e-5, "{name}: {shown} vs {s}");
        let accel: f64 = row[6].parse().unwrap();
        assert!((accel - lo).abs() <= 0.5, "{name}: {accel} vs {lo}");
    }
    assert!(
        text.contains("smoothing [mm]") && text.contains("at 50 Hz"),
        "{text}"
    );
    // Without a frequency they are left out, and the note says how to get them.
    let text = stdout(&inshape(&["list"]));
    assert!(!text.contains("smoothing [mm]"), "{text}");
    assert!(text.contains("add --frequency HZ"), "{text}");
    // Every firmware built-in has its row.
    for name in [
        "klipper:zv",
        "klipper:mzv",
        "klipper:zvd",
        "klipper:ei",
        "klipper:2hump_ei",
        "klipper:3hump_ei",
    ] {
        assert!(columns(&text, name).len() >= 5, "{name}");
    }
}

/// The output blocks under these commands in the docs are real output: run
/// each and compare with what the docs show.
#[test]
fn docs_firmware_outputs_are_current() {
    let shown = [
        (
            "firmware.md",
            "inshape design specs/two-hump-ei.toml --format klipper",
        ),
        (
            "firmware.md",
            "inshape design specs/two-hump-ei.toml --format klipper-fork",
        ),
        (
            "firmware.md",
            "inshape design --builtin zv --frequency 40 --damping 0.1 --format marlin",
        ),
        ("cli.md", "inshape list"),
        ("cli.md", "inshape list --damping 0.1 --frequency 50"),
    ];
    for (doc, command) in shown {
        let text = std::fs::read_to_string(root().join("docs").join(doc)).unwrap();
        let start = text
            .find(&format!("$ {command}\n"))
            .unwrap_or_else(|| panic!("{doc} has no `$ {command}`"))
            + command.len()
            + 3;
        let block = &text[start..start + text[start..].find("```").unwrap()];
        let args: Vec<&str> = command.split_whitespace().skip(1).collect();
        let o = inshape(&args);
        assert_eq!(o.status.code(), Some(0), "{command}: {}", stderr(&o));
        assert_eq!(
            block,
            stdout(&o),
            "{doc}: the output of `{command}` changed"
        );
    }
}

#[test]
fn a_failing_fixed_point_rendering_says_what_fails() {
    // The unity-magnitude band on a 1 kHz grid has amplitudes of magnitude 1,
    // which Q15 (at most 32767 / 2^15) cannot hold: they saturate, and the
    // unity rule (partial sums in [0, 1]) fails though V stays below 5 %.
    let o = run_ok(&words(
        "design specs/unity-band.toml --sample-rate 1000 --format json",
    ));
    let d = stdout_json(&o);
    let saturating = d["impulses"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| {
            let q = (i["amplitude"].as_f64().unwrap() * 32768.0).round();
            !(-32768.0..=32767.0).contains(&q)
        })
        .count();
    assert!(saturating > 0);
    let o = inshape(&words(
        "design specs/unity-band.toml --sample-rate 1000 --format c",
    ));
    let h = stdout(&o);
    let q15 = h.lines().find(|l| l.starts_with("/* Q15:")).unwrap();
    assert!(q15.contains("certificate FAILED"), "{q15}");
    assert!(
        q15.contains(&format!("{saturating} coefficient(s) saturated")),
        "{q15}"
    );
    assert!(q15.contains("; fails: "), "{q15}");
    assert!(
        h.contains("#define INSHAPE_UNITY_MAGNITUDE_BAND_0_95_1_05_V_5_Q15_CERTIFIED 0"),
        "{h}"
    );
}
