//! Reading shapers back: every firmware format `export` writes reads back to
//! the same impulses (to the format's printed precision), named firmware
//! shapers read as that firmware's definitions, and bad lines are located.

use std::f64::consts::PI;

use approx::{abs_diff_eq, assert_abs_diff_eq};
use inshape::export::{self, Format};
use inshape::firmware::read_firmware_shaper;
use inshape::shaper::Shaper;
use inshape::shaper::{read_shaper, ImportError};
use inshape::{Design, Error};

fn shipped(name: &str) -> Design {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/").to_string() + name;
    inshape::design(&inshape::spec::load(path).unwrap()).unwrap()
}

/// Each text fails to read as a syntax error at its (line, column).
fn located_at(cases: &[(&str, usize, usize)]) {
    for &(text, line, column) in cases {
        match read_firmware_shaper(text, None) {
            Err(Error::Import(ImportError::Syntax {
                line: l, column: c, ..
            })) => assert_eq!((l, c), (line, column), "{text}"),
            other => panic!("{text}: {other:?}"),
        }
    }
}

fn close(a: &Shaper, b: &Shaper, tol: f64) {
    assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
    for (x, y) in a.impulses().iter().zip(b.impulses()) {
        assert!(
            abs_diff_eq!(x.time, y.time, epsilon = tol)
                && abs_diff_eq!(x.amplitude, y.amplitude, epsilon = tol),
            "{a:?} vs {b:?}"
        );
    }
}

#[test]
fn every_export_reads_back() {
    let d = shipped("two-hump-ei.toml");
    // CSV and the Klipper fork lines are written at full precision.
    for format in [Format::Csv, Format::KlipperFork, Format::Json] {
        let text = export::render(&d, format).unwrap();
        let back = read_shaper(&text, None).unwrap();
        close(&back.shaper, &d.shaper, 0.0);
    }
    // RepRapFirmware's line has 7 decimals (single-precision firmware).
    let rrf = export::render(&d, Format::Rrf).unwrap();
    let back = read_shaper(&rrf, None).unwrap();
    assert!(back.read_as.contains("3.6"), "{}", back.read_as);
    close(&back.shaper, &d.shaper, 5e-8);
}

#[test]
fn rrf_custom_lines_read_in_both_meanings() {
    // 3.6: H = amplitudes but the last, T = delays from the first impulse.
    let s = read_shaper("M593 P\"custom\" H0.25:0.5 T0.01:0.02", Some(Format::Rrf)).unwrap();
    assert_eq!(s.shaper.times(), vec![0.0, 0.01, 0.02]);
    assert_eq!(s.shaper.amplitudes(), vec![0.25, 0.5, 0.25]);
    // 3.4/3.5: H cumulative, T durations between impulses.
    let s = read_shaper(
        "M593 P\"custom\" H0.25:0.75 T0.01:0.01",
        Some(Format::Rrf35),
    )
    .unwrap();
    assert_eq!(s.shaper.times(), vec![0.0, 0.01, 0.02]);
    assert_eq!(s.shaper.amplitudes(), vec![0.25, 0.5, 0.25]);
    // The M593 dictionary's example reads only as 3.4/3.5 (as 3.6 its two
    // delays coincide).
    let s = read_shaper("M593 P\"custom\" H0.4:0.7 T0.0135:0.0135", None).unwrap();
    assert!(s.read_as.contains("3.4/3.5"));
    assert_eq!(s.shaper.times(), vec![0.0, 0.0135, 0.027]);
    // A line valid both ways is refused in `Auto`.
    let e = read_shaper("M593 P\"custom\" H0.25:0.5 T0.01:0.02", None).unwrap_err();
    assert!(matches!(e, ImportError::Ambiguous(_)), "{e}");
}

#[test]
fn named_firmware_shapers_are_the_firmware_definitions() {
    let (f, z) = (40.0, 0.1);
    let k = (-z * PI / (1.0 - z * z).sqrt()).exp();
    let td = 1.0 / (f * (1.0 - z * z).sqrt());
    // RRF zvd: binomial amplitudes in K, half a damped period apart.
    let s = read_firmware_shaper("M593 P\"zvd\" F40 S0.1", None).unwrap();
    let j = (1.0 + k) * (1.0 + k);
    let want =
        Shaper::from_parts(&[0.0, td / 2.0, td], &[1.0 / j, 2.0 * k / j, k * k / j]).unwrap();
    close(&s.shaper, &want, 1e-15);
    // RRF ei2: Table 1 (A1..A3, the last completing 1) on the damped period.
    let s =
        inshape::__bench::firmware::rrf_shaper(inshape::__bench::firmware::RrfShaper::Ei2, f, z)
            .unwrap();
    let cubic = |m: [f64; 4]| m[0] + z * (m[1] + z * (m[2] + z * m[3]));
    let a1 = cubic([0.16054, 0.76699, 2.26560, -1.22750]);
    let a2 = cubic([0.33911, 0.45081, -2.58080, 1.73650]);
    let a3 = cubic([0.34089, -0.61533, -0.68765, 0.42261]);
    let t2 = cubic([0.49890, 0.16270, -0.54262, 6.16180]) * td;
    let t4 = cubic([1.49920, -0.09297, -0.28338, 1.85710]) * td;
    assert_abs_diff_eq!(s.amplitudes()[0], a1, epsilon = 1e-12);
    assert_abs_diff_eq!(s.amplitudes()[2], a3, epsilon = 1e-12);
    assert_abs_diff_eq!(s.amplitudes()[3], 1.0 - a1 - a2 - a3, epsilon = 1e-12);
    assert_abs_diff_eq!(s.times()[1], t2, epsilon = 1e-12);
    assert_abs_diff_eq!(s.times()[3], t4, epsilon = 1e-12);
    // Marlin M593 F D: ZV as its stepper runs it (`stepper.cpp`): the echo
    // half the undamped period later (STEPPER_TIMER_RATE / 2 / F ticks),
    // its share in 1/128 steps, the floor of the firmware's cubic fit of
    // 128 K/(1+K) (54.51 at damping 0.1; 128 K/(1+K) itself is 53.98).
    let s = read_firmware_shaper("M593 Y F40 D0.1 ; ZV", None).unwrap();
    let fit: f64 = 64.44056192 - 99.02008832 * 0.1 - 7.58095488 * 0.01 + 43.073216 * 0.001;
    assert_eq!(fit.floor(), 54.0);
    assert!((128.0 * k / (1.0 + k) - 53.979).abs() < 1e-3);
    let want = Shaper::from_parts(&[0.0, 0.5 / 40.0], &[74.0 / 128.0, 54.0 / 128.0]).unwrap();
    close(&s.shaper, &want, 1e-15);
    // Klipper's ZV waits half a damped period: 0.5 % later at damping 0.1.
    assert!((td / 2.0 / (0.5 / 40.0) - 1.0 / 0.99f64.sqrt()).abs() < 1e-12);
}

#[test]
fn bad_lines_are_located() {
    let cases: [(&str, usize, usize); 5] = [
        ("time,amplitude\n0,0.5\n0.01,abc\n", 3, 6),
        ("time,amplitude\n0,0.5,1\n", 2, 1),
        (
            "[input_shaper]\nshaper_a_x: 0.5, 0.5\nshaper_t_x: 0, x\n",
            3,
            16,
        ),
        ("M593 P\"custom\" H0.5:zz T0.01:0.02\n", 1, 21),
        ("M593 P\"warp\" F40\n", 1, 7),
    ];
    located_at(&cases);
    // Two axes in one Klipper file: say so rather than pick one.
    let two = "shaper_a_x: 1, 1\nshaper_t_x: 0, 0.01\nshaper_a_y: 1, 1\nshaper_t_y: 0, 0.02\n";
    assert!(matches!(
        read_shaper(two, None),
        Err(ImportError::Ambiguous(_))
    ));
}

#[test]
fn rrf35_and_marlin_lines_read_back() {
    use inshape::builtin::{builtin, BuiltinRequest, Family};
    use inshape::firmware::Axis;
    let d = shipped("two-hump-ei.toml");
    let line = export::render(&d, Format::Rrf35).unwrap();
    // H is cumulative: its last value is 1 - A_n.
    let h = line.lines().last().unwrap().split(" H").nth(1).unwrap();
    let last_h: f64 = h
        .split(' ')
        .next()
        .unwrap()
        .rsplit(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_abs_diff_eq!(last_h, 1.0 - d.shaper.amplitudes()[3], epsilon = 1e-7);
    let back = read_shaper(&line, None).unwrap();
    assert!(back.read_as.contains("3.4/3.5"), "{}", back.read_as);
    close(&back.shaper, &d.shaper, 2e-7);
    // Marlin: a ZV design gives back its frequency and damping, and the
    // line reads back as Marlin's own ZV.
    let zv = builtin(&BuiltinRequest::new(Family::Zv, 40.0).with_damping(0.1)).unwrap();
    let m = export::render_for_axis(&zv, Format::Marlin, Axis::Y).unwrap();
    // Marlin's echo comes half the undamped period of F late: F = 40 sqrt(0.99).
    assert_eq!(m.lines().last(), Some("M593 Y F39.7995 D0.100000"));
    let back = read_firmware_shaper(&m, None).unwrap();
    // Read back as Marlin runs it: the delay the design's (to the line's 4
    // decimals of F), the echo 54/128 (its stepper floors its cubic fit of
    // 128 K/(1+K), 54.51 at zeta 0.1; exactly 53.98) instead of K/(1+K).
    let k = (-0.1 * std::f64::consts::PI / 0.99f64.sqrt()).exp();
    assert_abs_diff_eq!(zv.shaper.amplitudes()[1], k / (1.0 + k), epsilon = 1e-12);
    assert_abs_diff_eq!(back.shaper.times()[1], 0.5 / 39.7995, epsilon = 1e-15);
    assert_abs_diff_eq!(back.shaper.times()[1], zv.shaper.times()[1], epsilon = 2e-8);
    assert_eq!(back.shaper.amplitudes(), [74.0 / 128.0, 54.0 / 128.0]);
    assert!(export::render(&d, Format::Marlin).is_err());
    // Klipper keys follow the axis.
    let k = export::render_for_axis(&d, Format::KlipperFork, Axis::Y).unwrap();
    assert!(k.contains("shaper_type_y: custom") && k.contains("shaper_a_y: "));
    assert!(!k.contains("shaper_a_x"));
}

#[test]
fn mainline_klipper_lines_are_its_fixed_families() {
    let (f, z) = (48.6, 0.1);
    let k = (-z * PI / (1.0 - z * z).sqrt()).exp();
    let td = 1.0 / (f * (1.0 - z * z).sqrt());
    // zvd: A = [1, 2K, K^2] at [0, t_d / 2, t_d], normalised.
    let zvd = "[input_shaper]\nshaper_type_x: zvd\nshaper_freq_x: 48.6\ndamping_ratio_x: 0.1\n";
    let s = read_firmware_shaper(zvd, None).unwrap();
    let j = (1.0 + k) * (1.0 + k);
    let want =
        Shaper::from_parts(&[0.0, td / 2.0, td], &[1.0 / j, 2.0 * k / j, k * k / j]).unwrap();
    close(&s.shaper, &want, 1e-15);
    assert!(
        s.read_as.contains("mainline Klipper zvd at 48.6 Hz"),
        "{}",
        s.read_as
    );
    // SET_INPUT_SHAPER with the same keys; `shaper_type` for both axes;
    // damping 0.1 and `mzv` by default, as in Klipper.
    for text in [
        "SET_INPUT_SHAPER SHAPER_TYPE_Y=zvd SHAPER_FREQ_Y=48.6 DAMPING_RATIO_Y=0.1",
        "shaper_type: zvd\nshaper_freq_y = 48.6 # Hz\n",
    ] {
        let s = read_firmware_shaper(text, None).unwrap();
        close(&s.shaper, &want, 1e-15);
        assert!(s.read_as.ends_with("(axis y)"), "{}", s.read_as);
    }
    let s = read_firmware_shaper("shaper_freq_x: 48.6", Some(Format::Klipper)).unwrap();
    assert!(
        s.read_as.contains("mzv (the default shaper_type)"),
        "{}",
        s.read_as
    );
    assert_eq!(s.shaper.len(), 3);
    // The axis's own type overrides `shaper_type`.
    let s = read_firmware_shaper(
        "shaper_type: mzv\nshaper_type_x: zv\nshaper_freq_x: 48.6\n",
        None,
    )
    .unwrap();
    assert_eq!(s.shaper.len(), 2);
    // Bad values are located; a frequency of 0 (the shaper off) is refused.
    let cases: [(&str, usize, usize); 4] = [
        ("shaper_type_x: zz\nshaper_freq_x: 48.6\n", 1, 16),
        ("shaper_type_x: ei\nshaper_freq_x: 4x\n", 2, 16),
        ("shaper_freq_x: 0\n", 1, 16),
        ("shaper_freq_x: 40\ndamping_ratio_x: 1.5\n", 2, 18),
    ];
    located_at(&cases);
    let e = read_firmware_shaper("shaper_type_x: custom\nshaper_freq_x: 40\n", None).unwrap_err();
    assert!(e.to_string().contains("shaper_a_<axis>"), "{e}");
}

#[test]
fn the_closest_mainline_family_is_the_one_whose_curve_is_nearest() {
    use inshape::firmware::klipper::{FixedFamily, MainlineComparison};
    use inshape::RunOptions;
    // The exact ZVD at Klipper's design damping: mainline's zvd is the same
    // closed form, so its curve is the design's (distance 0 to rounding)
    // and it passes; every other family's is measurably away.
    let spec: inshape::spec::Spec =
        "[[mode]]\nfrequency = 48.6\ndamping = 0.1\n\n[curve]\nderivatives = 1\n"
            .parse()
            .unwrap();
    let design = inshape::design(&spec).unwrap();
    let c = MainlineComparison::of(&spec, &design, &RunOptions::default()).unwrap();
    assert_eq!(c.closest().family, FixedFamily::Zvd);
    assert!(c.closest().distance < 1e-12, "{}", c.closest().distance);
    assert!(c.closest().certificate.passed && c.is_close());
    for m in c.candidates.iter().filter(|m| m.family != FixedFamily::Zvd) {
        assert!(m.distance > 1e-3, "{}: {}", m.family, m.distance);
    }
    // V at the model of each family is eq. 1 at ratio 1.
    for m in &c.candidates {
        let v = inshape::sensitivity::vibration(&m.shaper, 2.0 * PI * 48.6, 0.1);
        assert_eq!(m.at_model, v);
    }
}

/// Every format name parses back to its format (and `klipper-mainline` to
/// mainline Klipper's); the names are distinct; an unknown one is refused.
#[test]
fn every_format_name_round_trips() {
    for f in Format::ALL {
        assert_eq!(Format::from_name(f.as_str()), Some(f));
        assert_eq!(f.as_str().parse::<Format>(), Ok(f));
        assert!(
            Format::ALL
                .iter()
                .filter(|g| g.as_str() == f.as_str())
                .count()
                == 1
        );
    }
    assert_eq!(
        Format::from_name(Format::KLIPPER_ALIAS),
        Some(Format::Klipper)
    );
    assert_eq!(Format::from_name("klipper"), Some(Format::Klipper));
    let e = "yaml".parse::<Format>().unwrap_err();
    assert_eq!(e.code(), "inshape::export::unknown_format");
    for f in Format::ALL {
        assert!(e.help().contains(f.as_str()), "{}", e.help());
    }
}

/// The formats docs/cli.md says `check --shaper` reads and `design --format`
/// writes through `render`.
#[test]
fn formats_know_whether_they_read_and_write() {
    let names = |keep: fn(Format) -> bool| -> Vec<&str> {
        Format::ALL
            .into_iter()
            .filter(|&f| keep(f))
            .map(Format::as_str)
            .collect()
    };
    assert_eq!(
        names(Format::reads),
        ["json", "csv", "rrf", "klipper", "klipper-fork", "rrf35"]
    );
    assert_eq!(
        names(Format::writes),
        [
            "table",
            "json",
            "toml",
            "csv",
            "rrf",
            "klipper-fork",
            "c",
            "rrf35",
            "marlin"
        ]
    );
    assert_eq!(
        Format::names_that(Format::reads),
        names(Format::reads).join(", ")
    );
    assert_eq!(
        Format::of_file_name("dir.x/shaper.json"),
        Some(Format::Json)
    );
    assert_eq!(Format::of_file_name("shaper.csv"), Some(Format::Csv));
    assert_eq!(Format::of_file_name("printer.cfg"), None);
    assert_eq!(Format::of_file_name("csv"), None);
    // A chosen format wins over the extension; without one the extension
    // settles it, and a name it does not settle leaves it to the text.
    assert_eq!(
        Format::of_shaper_file(Some(Format::Klipper), "shaper.json"),
        Some(Format::Klipper)
    );
    assert_eq!(
        Format::of_shaper_file(None, "shaper.csv"),
        Some(Format::Csv)
    );
    assert_eq!(Format::of_shaper_file(None, "printer.cfg"), None);
}

/// Reading in a format that is only written is refused, naming every format
/// that reads; rendering in one that is only read is refused, naming every
/// format that writes (and, for mainline Klipper, the function that does).
#[test]
fn read_only_and_write_only_formats_are_refused() {
    let d = shipped("two-hump-ei.toml");
    let csv = export::render(&d, Format::Csv).unwrap();
    for f in Format::ALL.into_iter().filter(|f| !f.reads()) {
        let e = read_shaper(&csv, Some(f)).unwrap_err();
        assert_eq!(e, ImportError::NotRead(f));
        assert_eq!(e.code(), "inshape::shaper::not_read");
        assert!(e.to_string().contains(f.as_str()), "{e}");
        for r in Format::ALL.into_iter().filter(|r| r.reads()) {
            assert!(e.help().contains(r.as_str()), "{}", e.help());
        }
        let e = read_firmware_shaper(&csv, Some(f)).unwrap_err();
        assert_eq!(e.code(), "inshape::shaper::not_read");
    }
    for f in Format::ALL.into_iter().filter(|f| !f.writes()) {
        let e = export::render(&d, f).unwrap_err();
        assert_eq!(e, export::ExportError::NotWritten(f));
        assert_eq!(e.code(), "inshape::export::not_written");
        let help = e.help();
        assert!(help.contains("klipper_mainline"), "{help}");
        for w in Format::ALL.into_iter().filter(|w| w.writes()) {
            assert!(help.contains(w.as_str()), "{help}");
        }
    }
}

/// Every format that both writes and reads gives back the design's impulses
/// when named and when decided from the text.
#[test]
fn every_written_format_that_reads_round_trips() {
    let d = shipped("two-hump-ei.toml");
    for f in Format::ALL.into_iter().filter(|f| f.reads() && f.writes()) {
        let text = export::render(&d, f).unwrap();
        // M593 lines carry 7 decimals; the other formats full precision.
        let tol = if matches!(f, Format::Rrf | Format::Rrf35) {
            5e-7
        } else {
            0.0
        };
        let named = read_shaper(&text, Some(f)).unwrap();
        close(&named.shaper, &d.shaper, tol);
        let detected = read_shaper(&text, None).unwrap();
        assert_eq!(detected.shaper, named.shaper, "{f:?}");
    }
}
