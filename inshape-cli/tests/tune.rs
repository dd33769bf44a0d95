//! `inshape tune` on the shipped recording and spectrum: the JSON contract,
//! the identified modes against the generator's, the recommendation rule,
//! the reference measure recomputed from its definition, and the errors.

mod common;

use std::f64::consts::PI;
use std::sync::OnceLock;

use serde_json::Value;

use common::{data_path, inshape, stderr, stdout, temp_dir};

const RAW: &str = "raw_data_x_synthetic.csv.gz";
const SPECTRUM: &str = "calibration_data_x_synthetic.csv";
/// The generator's modes (tests/data/README.md).
const MODES_HZ: [f64; 3] = [38.0, 61.0, 96.0];

fn tune_json(file: &str) -> Value {
    let path = data_path(file);
    let o = inshape(&["tune", path.to_str().unwrap(), "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    serde_json::from_str(&stdout(&o)).expect("tune --format json prints one JSON object")
}

fn raw_json() -> &'static Value {
    static J: OnceLock<Value> = OnceLock::new();
    J.get_or_init(|| tune_json(RAW))
}

fn spectrum_json() -> &'static Value {
    static J: OnceLock<Value> = OnceLock::new();
    J.get_or_init(|| tune_json(SPECTRUM))
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is a number in {v}"))
}

/// A candidate `C` of the contract; returns its impulses `(time, amplitude)`.
fn check_candidate(c: &Value) -> Vec<(f64, f64)> {
    let obj = c.as_object().expect("a candidate is an object");
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "config",
            "config_problem",
            "damping",
            "duration_s",
            "frequency_hz",
            "kind",
            "left_out",
            "max_accel_mm_s2",
            "name",
            "shaper",
            "shaper_type",
            "smoothing_mm",
            "vibrations",
            "vibrations_centroid",
            "vibrations_drift"
        ]
    );
    let name = c["name"].as_str().expect("name is a string");
    if name == "custom" {
        assert!(c["frequency_hz"].is_null(), "custom has no frequency");
    } else {
        assert!(num(c, "frequency_hz") > 0.0);
    }
    for key in ["vibrations", "vibrations_centroid"] {
        assert!((0.0..=1.0).contains(&num(c, key)), "{key} of {name}");
    }
    assert!(num(c, "smoothing_mm") > 0.0 && num(c, "max_accel_mm_s2") > 0.0);
    let impulses: Vec<(f64, f64)> = c["shaper"]["impulses"]
        .as_array()
        .expect("shaper.impulses is an array")
        .iter()
        .map(|i| (num(i, "time"), num(i, "amplitude")))
        .collect();
    assert!(impulses.len() >= 2);
    assert_eq!(impulses[0].0, 0.0);
    let sum: f64 = impulses.iter().map(|i| i.1).sum();
    assert!((sum - 1.0).abs() < 1e-9, "{name}: amplitudes sum to {sum}");
    let last = impulses.last().unwrap().0;
    assert!((last - num(c, "duration_s")).abs() < 1e-12);
    impulses
}

fn check_contract(j: &Value) {
    let mut keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "axis",
            "candidates",
            "config",
            "config_problem",
            "custom",
            "datasets",
            "fixed_pick",
            "options",
            "pareto",
            "peaks",
            "recommendations",
            "recommended",
            "warnings"
        ]
    );
    for p in j["peaks"].as_array().unwrap() {
        let mut k: Vec<&str> = p.as_object().unwrap().keys().map(String::as_str).collect();
        k.sort_unstable();
        assert_eq!(
            k,
            [
                "damping",
                "damping_uncertainty",
                "frequency_hz",
                "height",
                "possibly_several"
            ]
        );
    }
    let candidates = j["candidates"].as_array().unwrap();
    assert!(
        candidates.len() >= 5,
        "every fixed family and the custom shaper"
    );
    candidates.iter().for_each(|c| {
        check_candidate(c);
    });
    j["pareto"].as_array().unwrap().iter().for_each(|c| {
        check_candidate(c);
    });
    check_candidate(&j["fixed_pick"]);
    check_candidate(&j["custom"]);
    assert!(j["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .all(Value::is_string));
}

/// Each generator mode is found within 1 %.
fn check_peaks(j: &Value) {
    let found: Vec<f64> = j["peaks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| num(p, "frequency_hz"))
        .collect();
    for mode in MODES_HZ {
        let nearest = found
            .iter()
            .map(|f| (f - mode).abs() / mode)
            .fold(f64::INFINITY, f64::min);
        assert!(nearest < 0.01, "mode {mode} Hz: peaks {found:?}");
    }
}

/// Each firmware's recommendation is the fixed pick, or a candidate that
/// dominates it (vibrations and V_c no higher, up to 0.05 points; smoothing
/// no higher; 10 % better in V_c or smoothing).
fn check_recommendation(j: &Value) {
    let fixed = &j["fixed_pick"];
    for r in j["recommendations"].as_array().unwrap() {
        let c = &j["candidates"][r["candidate_index"].as_u64().unwrap() as usize];
        assert_eq!(r["candidate"], c["name"]);
        if r["dominates"] == true {
            assert!(num(c, "vibrations") <= num(fixed, "vibrations") + 5e-4);
            assert!(num(c, "vibrations_centroid") <= num(fixed, "vibrations_centroid") + 5e-4);
            assert!(num(c, "smoothing_mm") <= num(fixed, "smoothing_mm"));
            assert!(
                num(c, "vibrations_centroid") <= 0.9 * num(fixed, "vibrations_centroid")
                    || num(c, "smoothing_mm") <= 0.9 * num(fixed, "smoothing_mm")
            );
        } else if r["firmware"] != "marlin" {
            assert_eq!(c["name"], fixed["name"]);
        }
    }
    assert_eq!(j["recommended"], j["recommendations"][0]["candidate"]);
}

#[test]
fn recording_json_follows_the_contract() {
    let j = raw_json();
    check_contract(j);
    check_peaks(j);
    check_recommendation(j);
}

#[test]
fn spectrum_json_follows_the_contract() {
    let j = spectrum_json();
    check_contract(j);
    check_peaks(j);
    check_recommendation(j);
}

/// The spectrum file's `freq` and `psd_xyz` columns (the scored PSD: the
/// file is already normalised).
fn spectrum_bins() -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(data_path(SPECTRUM)).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "psd_xyz").unwrap();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().unwrap(), f[col].parse().unwrap())
        })
        .collect()
}

/// Residual vibration of eq. 1 with the clock at the last impulse, per unit
/// amplitude sum.
fn residual(impulses: &[(f64, f64)], f_hz: f64, zeta: f64) -> f64 {
    let w = 2.0 * PI * f_hz;
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let t_end = impulses.last().unwrap().0;
    let (mut c, mut s, mut sum) = (0.0, 0.0, 0.0);
    for &(t, a) in impulses {
        let e = a * (-zeta * w * (t_end - t)).exp();
        c += e * (wd * t).cos();
        s += e * (wd * t).sin();
        sum += a;
    }
    (c * c + s * s).sqrt() / sum
}

#[test]
fn fixed_pick_vibrations_match_the_definition() {
    let j = spectrum_json();
    let impulses = check_candidate(&j["fixed_pick"]);
    let bins: Vec<(f64, f64)> = spectrum_bins()
        .into_iter()
        .filter(|b| b.0 <= 200.0)
        .collect();
    let thr = bins.iter().map(|b| b.1).fold(0.0, f64::max) / 20.0;
    let total: f64 = bins.iter().map(|b| (b.1 - thr).max(0.0)).sum();
    let vib = [0.075, 0.1, 0.15]
        .iter()
        .map(|&z| {
            bins.iter()
                .map(|&(f, p)| (residual(&impulses, f, z) * p - thr).max(0.0))
                .sum::<f64>()
                / total
        })
        .fold(0.0, f64::max);
    let reported = num(&j["fixed_pick"], "vibrations");
    assert!(
        (vib - reported).abs() <= 1e-9 + 1e-6 * vib,
        "recomputed {vib}, reported {reported}"
    );
    assert!(vib > 0.0);
}

#[test]
fn table_shows_the_config_lines() {
    let path = data_path(SPECTRUM);
    let o = inshape(&["tune", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let out = stdout(&o);
    // Mainline Klipper's recommendation: a named or parameterised type.
    let j = spectrum_json();
    let rec = &j["recommendations"][0];
    assert_eq!(rec["firmware"], "klipper");
    let chosen = &j["candidates"][rec["candidate_index"].as_u64().unwrap() as usize];
    let name = chosen["name"].as_str().unwrap();
    assert_eq!(j["recommended"], name);
    assert!(out.contains("[input_shaper]"), "{out}");
    assert!(out.contains(&format!("shaper_type_x: {name}\n")), "{out}");
    // The written numbers are the candidate's (it was measured as written).
    let written = |key: &str| -> f64 {
        out.lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_else(|| panic!("no {key} in {out}"))
            .trim()
            .parse()
            .unwrap()
    };
    assert_eq!(written("shaper_freq_x:"), num(chosen, "frequency_hz"));
    assert_eq!(written("damping_ratio_x:"), num(chosen, "damping"));
    for family in ["zv", "mzv", "ei", "2hump_ei", "3hump_ei"] {
        assert!(out.contains(&format!("  fixed  {family} ")), "{out}");
    }
    assert!(out.contains("  custom custom "), "{out}");

    let o = inshape(&["tune", path.to_str().unwrap(), "--firmware", "rrf"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(stdout(&o).contains("M593 P\"custom\" H"), "{}", stdout(&o));
}

#[test]
fn files_whose_axes_cannot_be_told_apart_are_refused() {
    let dir = temp_dir("tune-axes");
    let y = dir.join("calibration_data_y_copy.csv");
    let unnamed = dir.join("spectrum.csv");
    std::fs::copy(data_path(SPECTRUM), &y).unwrap();
    std::fs::copy(data_path(SPECTRUM), &unnamed).unwrap();
    let x = data_path(SPECTRUM);
    let (x, y, unnamed) = (
        x.to_str().unwrap(),
        y.to_str().unwrap(),
        unnamed.to_str().unwrap(),
    );
    // --axis applies to every file: it cannot name both axes' files.
    for args in [vec!["tune", x, y, "--axis", "x"], vec!["tune", x, unnamed]] {
        let o = inshape(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: stdout {}", stdout(&o));
        let err = stderr(&o);
        assert!(err.contains("inshape::tune::axis_conflict"), "{err}");
        assert!(stdout(&o).is_empty());
    }
}

#[test]
fn a_malformed_file_gives_a_located_error() {
    let dir = temp_dir("tune-bad");
    let bad = dir.join("raw_data_x_bad.csv");
    std::fs::write(
        &bad,
        "#time,accel_x,accel_y,accel_z\n0.000000,1.0,2.0,3.0\n0.000312,1.0,abc,3.0\n",
    )
    .unwrap();
    let o = inshape(&["tune", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "stdout: {}", stdout(&o));
    let err = stderr(&o);
    assert!(err.contains("raw_data_x_bad.csv:3:"), "{err}");
    assert!(err.contains("inshape::tune::number"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_missing_file_is_a_usage_error() {
    let o = inshape(&["tune", "no/such/raw_data_x.csv"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("inshape::tune::unreadable"));
}

#[test]
fn plot_draws_the_spectrum_peaks_and_front() {
    let dir = temp_dir("tune-plot");
    let file = dir.join("tune.svg");
    let path = data_path(SPECTRUM);
    let o = inshape(&[
        "tune",
        path.to_str().unwrap(),
        "--plot",
        file.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("wrote {}", file.display())),
        "{}",
        stderr(&o)
    );
    let texts = common::svg_texts(&file);
    // The peaks the JSON reports are labelled in Hz; the recommendation and
    // the front are in the legend.
    let j = spectrum_json();
    for p in j["peaks"].as_array().unwrap() {
        let label = format!("{:.1} Hz", num(p, "frequency_hz"));
        assert!(texts.contains(&label), "{label} missing: {texts:?}");
    }
    let recommended = j["recommended"].as_str().unwrap();
    assert!(texts
        .iter()
        .any(|t| t.starts_with("recommended: ") && t.contains(recommended)));
    for want in ["frequency  f  [Hz]", "custom Pareto front (reference V)"] {
        assert!(texts.iter().any(|t| t == want), "{want} missing");
    }
    // A directory that does not exist is a usage error, and nothing is written.
    let bad = dir.join("no/such/dir/tune.svg");
    let o = inshape(&[
        "tune",
        path.to_str().unwrap(),
        "--plot",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!bad.exists());
}
