//! Every output format of a shipped spec, parsed back (json, toml, csv) or
//! checked by structure (rrf, klipper, c; the C headers compile).

use std::process::Command;

use approx::assert_abs_diff_eq;
use inshape::__bench::export::DesignJson;
use inshape::builtin::{builtin, BuiltinRequest, Family};
use inshape::export::{self, Format};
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
    let zvd = builtin(&BuiltinRequest::new(Family::Zvd, 40.0)).unwrap();
    let t: DesignJson = toml::from_str(&export::render(&zvd, Format::Toml).unwrap()).unwrap();
    assert_eq!(t.iterations, None);
    assert!(export::render(&zvd, Format::Json)
        .unwrap()
        .contains("\"iterations\": null"));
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
            assert_abs_diff_eq!(h[k], i.amplitude, epsilon = 1e-7);
        }
        if k > 0 {
            assert_abs_diff_eq!(t[k - 1], i.time, epsilon = 1e-7);
        }
    }
    // RRF 3.6 sets the last amplitude to 1 minus the others.
    assert_abs_diff_eq!(
        1.0 - h.iter().sum::<f64>(),
        d.shaper.amplitudes()[n - 1],
        epsilon = 1e-6
    );
    // More than five impulses (RRF 3.6's MaxImpulses) cannot be sent.
    let mut req = BuiltinRequest::new(Family::Ei(1), 40.0);
    req.humps = Some(4);
    let six = builtin(&req).unwrap();
    assert!(matches!(
        export::render(&six, Format::Rrf),
        Err(export::ExportError::Firmware { .. })
    ));
}

#[test]
fn klipper_lines_list_every_impulse() {
    let d = shipped("two-hump-ei.toml");
    let text = export::render(&d, Format::KlipperFork).unwrap();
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
        assert_abs_diff_eq!(*a, i.amplitude, epsilon = 1e-9);
        assert_abs_diff_eq!(*t, i.time, epsilon = 1e-9);
    }
    // The fork rejects shapers longer than 0.2 s (ei3 at 5 Hz: 0.4 s).
    let long = builtin(&BuiltinRequest::new(Family::Ei(3), 5.0)).unwrap();
    assert!(export::render(&long, Format::KlipperFork).is_err());
    // Its kinematic shaper holds 5 impulses: a 4-hump EI (6 impulses) is
    // refused, not truncated.
    let mut req = BuiltinRequest::new(Family::Ei(1), 50.0);
    req.humps = Some(4);
    let six = builtin(&req).unwrap();
    assert_eq!(six.shaper.len(), 6);
    let err = export::render(&six, Format::KlipperFork).unwrap_err();
    assert_eq!(err.code(), "inshape::export::firmware");
    assert!(err.to_string().contains("at most 5 impulses"), "{err}");
    let five = builtin(&BuiltinRequest::new(Family::Ei(3), 50.0)).unwrap();
    assert_eq!(five.shaper.len(), 5);
    assert!(export::render(&five, Format::KlipperFork).is_ok());
}

/// Compiles `header` with the system C compiler, from a file that uses every
/// array it declares (so -Wall -Wextra -Werror also sees them used).
fn compiles(header: &str, stem: &str) {
    let scratch = tempfile::Builder::new()
        .prefix(&format!("inshape-c-{stem}-"))
        .tempdir()
        .unwrap();
    let dir = scratch.path();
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
        .current_dir(dir)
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
    let s = sweep::sweep(&req, &inshape::RunOptions::default())
        .unwrap()
        .remove(0);
    let f = s.fit(3).unwrap();
    compiles(
        &export::render_sweeps(&[(s, Some(f))], None, Format::C).unwrap(),
        "sweep",
    );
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
    let back = inshape::shaper::read_shaper(
        &export::render(&d, Format::Json).unwrap(),
        Some(inshape::export::Format::Json),
    )
    .unwrap();
    assert!(!back.was_normalised());
    assert_eq!(back.shaper, d.shaper);
    let c = inshape::certify_shaper(&spec, &back.shaper, &Default::default()).unwrap();
    assert!(c.passed, "{:?}", c.failures);
    assert_eq!(c, d.certificate);
}

/// A name with newlines, NUL and other control characters (specs refuse
/// them; a `Design` built in code can still carry one) never starts a line
/// of its own in any text format: every line of the firmware formats is a
/// comment or a command, and the data formats escape it.
#[test]
fn injected_names_stay_on_one_line_in_every_format() {
    let mut d = shipped("two-hump-ei.toml");
    d.name = "ok\n[printer]\nM112 ; injected\u{0}\r\tend".into();
    for format in Format::ALL {
        let Ok(text) = export::render(&d, format) else {
            continue;
        };
        assert!(!text.contains('\0'), "{format:?}: NUL in\n{text}");
        // The data formats keep the name as an escaped string value.
        let back: Option<DesignJson> = match format {
            Format::Json => Some(serde_json::from_str(&text).unwrap()),
            Format::Toml => Some(toml::from_str(&text).unwrap()),
            _ => None,
        };
        if let Some(back) = back {
            assert_eq!(back.name, d.name);
            continue;
        }
        for line in text.lines() {
            assert!(
                !line.starts_with("M112") && !line.starts_with("[printer]"),
                "{format:?}: injected line `{line}` in\n{text}"
            );
        }
        match format {
            Format::Rrf => assert!(text
                .lines()
                .all(|l| l.starts_with(';') || l.starts_with("M593"))),
            Format::KlipperFork => assert!(text.lines().all(|l| l.starts_with('#')
                || l.starts_with("[input_shaper]")
                || l.starts_with("shaper_"))),
            _ => {}
        }
    }
    // The spec path refuses the name outright.
    let spec = "name = \"a\\nM112\"\n[[mode]]\nfrequency = 50.0\n[curve]\nderivatives = 1\n";
    let err = spec.parse::<inshape::spec::Spec>().unwrap_err();
    assert!(err.to_string().contains("control character"), "{err}");
}

/// Numbers between braces on the line declaring `name`.
fn c_array(header: &str, name: &str) -> Vec<f64> {
    header
        .lines()
        .find(|l| l.contains(&format!("{name}[")))
        .and_then(|l| l.split_once('{'))
        .map(|(_, r)| {
            r.trim_end_matches("};")
                .trim()
                .trim_end_matches('}')
                .split(',')
                .map(|x| x.trim().trim_end_matches(['u', 'L', 'f']).parse().unwrap())
                .collect()
        })
        .unwrap()
}

#[test]
fn sampled_c_header_has_integer_delays_and_fixed_point_coefficients() {
    use inshape::sampled::{on_sample_grid, quantise};
    use inshape::RunOptions;
    // The 2-hump EI at 50 Hz, damping 0.1, for a 1 kHz loop: the curve on the
    // grid becomes its equivalent band.
    let spec = Family::Ei(2).spec(50.0, 0.1, None);
    let fs = 1000.0;
    let (gridded, _) = on_sample_grid(&spec, fs).unwrap();
    let d = inshape::design(&gridded).unwrap();
    assert!(d.notes[0].contains("equivalent band"), "{:?}", d.notes);
    let q = quantise(&d, &gridded, fs, &RunOptions::default()).unwrap();
    let h = export::c_header_sampled(&d, &q);
    let delays = c_array(&h, "_delay_samples");
    let q15 = c_array(&h, "_q15");
    let q31 = c_array(&h, "_q31");
    for (k, imp) in d.shaper.impulses().iter().enumerate() {
        // Sample delays are round(t fs); Q15/Q31 are round(a 2^15), round(a 2^31).
        assert_eq!(delays[k], (imp.time * fs).round());
        assert_abs_diff_eq!(imp.time * fs, delays[k], epsilon = 1e-6);
        assert_eq!(
            q15[k],
            (imp.amplitude * 32768.0).round().clamp(-32768.0, 32767.0)
        );
        assert_eq!(q31[k], (imp.amplitude * 2147483648.0).round());
    }
    assert!(h.contains("#define INSHAPE_EI2_SAMPLE_RATE_HZ 1000.0"));
    // The Q15 certificate is that of the quantised shaper: brute force over
    // the band at 20001 points agrees with its worst V.
    let band = &q.q15.certificate.bands[0];
    let times: Vec<f64> = delays.iter().map(|n| n / fs).collect();
    let amps: Vec<f64> = q15.iter().map(|c| c / 32768.0).collect();
    let shaper = inshape::shaper::Shaper::from_parts(&times, &amps).unwrap();
    let w0 = 2.0 * std::f64::consts::PI * 50.0;
    let brute = (0..=20000)
        .map(|i| band.ratio[0] + (band.ratio[1] - band.ratio[0]) * i as f64 / 20000.0)
        .map(|r| inshape::sensitivity::vibration(&shaper, r * w0, 0.1))
        .fold(0.0, f64::max);
    assert_abs_diff_eq!(brute, band.worst_value, epsilon = 1e-6);
    assert!(brute <= band.worst_value + 1e-12);
    assert!(q.q15.certificate.passed && q.q31.certificate.passed);
    assert_eq!(q.q15.gain, q15.iter().sum::<f64>() / 32768.0);
    compiles(&h, "sampled");
}

#[test]
fn a_design_off_the_sample_grid_is_refused() {
    use inshape::sampled::quantise;
    let d = shipped("two-hump-ei.toml");
    let spec = inshape::spec::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/specs/two-hump-ei.toml"
    ))
    .unwrap();
    let e = quantise(&d, &spec, 1000.0, &inshape::RunOptions::default()).unwrap_err();
    assert!(e.to_string().contains("not on the grid"), "{e}");
}
