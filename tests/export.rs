//! Every output format of a shipped spec, parsed back (json, toml, csv) or
//! checked by structure (rrf, klipper, c; the C headers compile).

use std::path::PathBuf;
use std::process::Command;

use inshape::builtin::{builtin, BuiltinRequest, Family};
use inshape::export::{self, DesignJson, Format};
use inshape::sweep::{self, SweepRequest};
use inshape::Design;

fn shipped(name: &str) -> Design {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/").to_string() + name;
    inshape::design(&inshape::spec::load(path).unwrap()).unwrap()
}

fn numbers(list: &str, sep: char) -> Vec<f64> {
    list.split(sep).map(|x| x.trim().parse().unwrap()).collect()
}

#[test]
fn json_and_toml_parse_back_to_the_design() {
    let d = shipped("two-hump-ei.toml");
    let from_json: DesignJson =
        serde_json::from_str(&export::render(&d, Format::Json).unwrap()).unwrap();
    assert_eq!(from_json, DesignJson::from(&d));
    let from_toml: DesignJson = toml::from_str(&export::render(&d, Format::Toml).unwrap()).unwrap();
    assert_eq!(from_toml, DesignJson::from(&d));
    // Closed forms have no iterations: absent in TOML, null in JSON.
    let zvd = builtin(&BuiltinRequest::new(Family::Zvd, 40.0, 0.0)).unwrap();
    let t: DesignJson = toml::from_str(&export::render(&zvd, Format::Toml).unwrap()).unwrap();
    assert_eq!(t.iterations, None);
    assert!(export::json(&zvd).contains("\"iterations\": null"));
}

#[test]
fn csv_rows_are_the_impulses_at_full_precision() {
    let d = shipped("two-hump-ei.toml");
    let csv = export::render(&d, Format::Csv).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("time,amplitude"));
    let rows: Vec<Vec<f64>> = lines.map(|l| numbers(l, ',')).collect();
    assert_eq!(rows.len(), d.shaper.len());
    for (r, i) in rows.iter().zip(d.shaper.impulses()) {
        assert_eq!((r[0], r[1]), (i.time, i.amplitude));
    }
}

#[test]
fn rrf_line_has_amplitudes_but_the_last_and_delays_but_the_first() {
    let d = shipped("two-hump-ei.toml");
    let text = export::render(&d, Format::Rrf).unwrap();
    let line = text.lines().find(|l| l.starts_with("M593")).unwrap();
    assert!(text
        .lines()
        .filter(|l| !l.starts_with("M593"))
        .all(|l| l.starts_with(';')));
    let (h, t) = line
        .strip_prefix("M593 P\"custom\" H")
        .unwrap()
        .split_once(" T")
        .unwrap();
    let (h, t) = (numbers(h, ':'), numbers(t, ':'));
    let n = d.shaper.len();
    assert_eq!((h.len(), t.len()), (n - 1, n - 1));
    for (k, i) in d.shaper.impulses().iter().enumerate() {
        if k + 1 < n {
            assert!((h[k] - i.amplitude).abs() < 1e-7);
        }
        if k > 0 {
            assert!((t[k - 1] - i.time).abs() < 1e-7);
        }
    }
    // RRF 3.6 sets the last amplitude to 1 minus the others.
    assert!((1.0 - h.iter().sum::<f64>() - d.shaper.amplitudes()[n - 1]).abs() < 1e-6);
    // More than five impulses (RRF 3.6's MaxImpulses) cannot be sent.
    let mut req = BuiltinRequest::new(Family::Ei(1), 40.0, 0.0);
    req.humps = Some(4);
    let six = builtin(&req).unwrap();
    assert!(matches!(
        export::rrf(&six),
        Err(inshape::Error::Export(export::ExportError::Firmware { .. }))
    ));
}

#[test]
fn klipper_lines_list_every_impulse() {
    let d = shipped("two-hump-ei.toml");
    let text = export::render(&d, Format::Klipper).unwrap();
    let get = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .map(|v| numbers(v, ','))
            .unwrap()
    };
    assert!(text.lines().any(|l| l == "[input_shaper]"));
    assert!(text.lines().any(|l| l == "shaper_type_x: custom"));
    let (a, t) = (get("shaper_a_x: "), get("shaper_t_x: "));
    for ((a, t), i) in a.iter().zip(&t).zip(d.shaper.impulses()) {
        assert!((a - i.amplitude).abs() < 1e-9 && (t - i.time).abs() < 1e-9);
    }
    // The fork rejects shapers longer than 0.2 s (ei3 at 5 Hz: 0.4 s).
    let long = builtin(&BuiltinRequest::new(Family::Ei(3), 5.0, 0.0)).unwrap();
    assert!(export::klipper(&long).is_err());
}

/// Compiles `header` with the system C compiler, from a file that uses every
/// array it declares (so -Wall -Wextra -Werror also sees them used).
fn compiles(header: &str, stem: &str) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("c-{stem}"));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("shaper.h"), header).unwrap();
    let names: Vec<&str> = header
        .lines()
        .filter_map(|l| l.strip_prefix("static const "))
        .filter_map(|l| l.split_whitespace().nth(1))
        .map(|n| n.split('[').next().unwrap())
        .collect();
    assert!(!names.is_empty());
    let uses: String = names.iter().map(|n| format!("  (void){n};\n")).collect();
    std::fs::write(
        dir.join("main.c"),
        format!("#include \"shaper.h\"\n#include \"shaper.h\"\nint main(void) {{\n{uses}  return 0;\n}}\n"),
    )
    .unwrap();
    let out = Command::new("cc")
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            "-fsyntax-only",
            "main.c",
        ])
        .current_dir(&dir)
        .output()
        .expect("a C compiler (cc) is installed");
    assert!(
        out.status.success(),
        "{}\n{header}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn c_headers_compile_and_carry_the_impulses() {
    let d = shipped("two-hump-ei.toml");
    let h = export::render(&d, Format::C).unwrap();
    assert!(h.contains("#define INSHAPE_TWO_HUMP_EI_V_5_IMPULSES 4"));
    assert!(h.contains("#define INSHAPE_TWO_HUMP_EI_V_5_CERTIFIED 1"));
    let times = h
        .lines()
        .find(|l| l.contains("_times_s["))
        .and_then(|l| l.split_once('{'))
        .map(|(_, r)| numbers(r.trim_end_matches("};").trim().trim_end_matches('}'), ','))
        .unwrap();
    assert_eq!(times, d.shaper.times());
    compiles(&h, "design");

    let req = SweepRequest::new(Family::Ei(2), vec![0.0, 0.05, 0.1, 0.15, 0.2]);
    let s = sweep::sweep(&req, &mut |_, _| {}).unwrap().remove(0);
    let f = sweep::fit(&s, 3).unwrap();
    compiles(&export::sweep_c(&[(s, Some(f))], None), "sweep");
}

#[test]
fn json_read_back_certifies() {
    // The round trip of the issue: design JSON -> shaper -> certificate.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/specs/three-hump-ei-damped.toml"
    );
    let spec = inshape::spec::load(path).unwrap();
    let d = inshape::design(&spec).unwrap();
    let back = inshape::shaper::read_shaper_json(&export::json(&d)).unwrap();
    assert!(!back.was_normalised());
    assert_eq!(back.shaper, d.shaper);
    let c = inshape::certify_shaper(&spec, &back.shaper, &Default::default()).unwrap();
    assert!(c.passed, "{:?}", c.failures);
    assert_eq!(c, d.certificate);
}
