//! Reading measurements in the exact formats users have, the located errors
//! of malformed files, `load`, and the Welch PSD against independent
//! references (a direct DFT, Parseval, SciPy).

use approx::{abs_diff_eq, assert_abs_diff_eq};
use std::path::{Path, PathBuf};

use inshape::__bench::tune::input::{
    parse, read_file, read_recording, read_spectrum, read_text, write_klipper_raw,
    write_klipper_spectrum, Column, Columns, InputErrorCode, InputFile, Recording, RecordingFormat,
    SpectrumFile, SpectrumLayout, TuneInputError,
};
use inshape::__bench::tune::measured::load;
use inshape::__bench::tune::measured::measure;
use inshape::__bench::tune::spectrum::{welch_psd, PsdChoice, RecordingSpectrum, Welch};
use inshape::__bench::tune::synth::{record, ResonanceTest, Synthesis};
use inshape::firmware::Axis;
use inshape::sim::{Plant, PlantMode};
use inshape::Error;

const RAW_HEADER: &str = "#time,accel_x,accel_y,accel_z";

/// The located detail of an input error, which is an `inshape::Error` with
/// the detail's code.
fn input_error(e: Error) -> TuneInputError {
    let code = e.code();
    match e {
        Error::TuneInput(detail) => {
            assert_eq!(code, detail.code.as_str(), "{detail}");
            *detail
        }
        other => panic!("expected an input error, got {other:?}"),
    }
}

fn klipper(text: &str) -> Result<InputFile, TuneInputError> {
    parse("f.csv", text, &Columns::Klipper).map_err(input_error)
}

fn recording(text: &str) -> Recording {
    match klipper(text).unwrap() {
        InputFile::Recording(r) => r,
        other => panic!("expected a recording, got {other:?}"),
    }
}

fn spectrum(text: &str) -> SpectrumFile {
    match klipper(text).unwrap() {
        InputFile::Spectrum(s) => s,
        other => panic!("expected a spectrum, got {other:?}"),
    }
}

/// `rows` rows of a raw recording at 3200 Hz as Klipper formats them (`%.6f`).
fn raw_rows(rows: usize, newline: &str) -> String {
    (0..rows)
        .map(|k| {
            let t = 7654.321 + k as f64 / 3200.0;
            format!(
                "{t:.6},{:.6},{:.6},{:.6}{newline}",
                12.5 * (k % 3) as f64,
                -3.25,
                9806.65
            )
        })
        .collect()
}

fn error_of(text: &str) -> TuneInputError {
    klipper(text).unwrap_err()
}

/// An error's kind, line and column.
type Location = (InputErrorCode, Option<usize>, Option<usize>);

fn located(e: &TuneInputError) -> Location {
    (e.code, e.line, e.column)
}

#[test]
fn raw_recording_as_klipper_writes_it() {
    let text = format!(
        "##drops=0,overflows=0\n{RAW_HEADER}\n{}",
        raw_rows(4000, "\n")
    );
    let r = recording(&text);
    assert_eq!(r.len(), 4000);
    assert_eq!(r.channels.len(), 3);
    assert_eq!(r.channels[0].name, "accel_x");
    assert_eq!(r.time[0], 7654.321);
    assert_eq!(r.channels[0].values[2], 25.0);
    assert_eq!(r.channels[2].values[3999], 9806.65);
    assert!(r.gaps.is_empty());
    // fs = N / (t_last - t_first), from the rounded times as written.
    let expected = 4000.0 / (r.time[3999] - r.time[0]);
    assert_eq!(r.sample_rate(), expected);
    assert_abs_diff_eq!(r.sample_rate() / 3200.0, 1.0, epsilon = 1e-3);
}

#[test]
fn bom_crlf_blank_lines_and_comments_are_accepted() {
    let text = format!(
        "\u{feff}{RAW_HEADER}\r\n# a note\r\n\r\n{}",
        raw_rows(3000, "\r\n")
    );
    let r = recording(&text);
    assert_eq!(r.len(), 3000);
    assert_eq!(r.channels[1].values[0], -3.25);
}

#[test]
fn malformed_raw_files_are_located() {
    let rows = raw_rows(3, "\n");
    let cases: Vec<(String, Location)> = vec![
        // Empty: line 1, not line 0.
        (String::new(), (InputErrorCode::Empty, Some(1), Some(1))),
        ("\n\n".into(), (InputErrorCode::Empty, Some(1), Some(1))),
        // Header only: the row was expected on line 2 (or 3 after a comment).
        (
            format!("{RAW_HEADER}\n"),
            (InputErrorCode::NoData, Some(2), Some(1)),
        ),
        (
            RAW_HEADER.to_string(),
            (InputErrorCode::NoData, Some(2), Some(1)),
        ),
        (
            format!("##drops=0\n{RAW_HEADER}\n"),
            (InputErrorCode::NoData, Some(3), Some(1)),
        ),
        // A field that is not a number: line and column of the field.
        (
            format!("{RAW_HEADER}\n{rows}7654.4,1.0,abc,9806.65\n"),
            (InputErrorCode::Number, Some(5), Some(12)),
        ),
        (
            format!("{RAW_HEADER}\n{rows}7654.4,nan,1.0,9806.65\n"),
            (InputErrorCode::Number, Some(5), Some(8)),
        ),
        (
            format!("{RAW_HEADER}\n{rows}7654.4,inf,1.0,9806.65\n"),
            (InputErrorCode::Number, Some(5), Some(8)),
        ),
        // A decimal comma: five fields, the fifth located.
        (
            format!("{RAW_HEADER}\n7654,5,1.0,2.0,9806.65\n"),
            (InputErrorCode::FieldCount, Some(2), Some(16)),
        ),
        // A truncated last line: cut (no line ending), located after the end,
        // whether three fields are left or four (the last one cut short).
        (
            format!("{RAW_HEADER}\n{rows}7654.4,1.0,2.0"),
            (InputErrorCode::Truncated, Some(5), Some(15)),
        ),
        (
            format!("{RAW_HEADER}\n{rows}7654.4,1.0,2.0,98"),
            (InputErrorCode::Truncated, Some(5), Some(18)),
        ),
        // Three fields on a complete line: the row is short.
        (
            format!("{RAW_HEADER}\n{rows}7654.4,1.0,2.0\n"),
            (InputErrorCode::FieldCount, Some(5), Some(15)),
        ),
        // Time going backwards.
        (
            format!("{RAW_HEADER}\n{rows}7654.0,1.0,2.0,3.0\n"),
            (InputErrorCode::Order, Some(5), Some(1)),
        ),
        // A mistyped header is not a comment.
        (
            format!("#time,ax,ay,az\n{rows}"),
            (InputErrorCode::Header, Some(1), Some(1)),
        ),
        // A second header: two recordings pasted together.
        (
            format!("{RAW_HEADER}\n{rows}{RAW_HEADER}\n{rows}"),
            (InputErrorCode::Header, Some(5), Some(1)),
        ),
        // No header at all.
        (rows.clone(), (InputErrorCode::Header, Some(1), Some(1))),
        (
            "a,b,c\n1,2,3\n".into(),
            (InputErrorCode::Header, Some(1), Some(1)),
        ),
        // Only comments.
        (
            "# one\n# two\n".into(),
            (InputErrorCode::Header, Some(3), Some(1)),
        ),
    ];
    for (text, expected) in cases {
        let e = error_of(&text);
        assert_eq!(located(&e), expected, "{text:?}: {e}");
        assert!(e.to_string().starts_with("f.csv:"), "{e}");
        assert!(!e.help().is_empty());
        assert!(e.code().starts_with("inshape::tune::"));
    }
    // A time column in milliseconds is caught by its sample rate.
    let ms: String = (0..3000)
        .map(|k| format!("{:.6},1.0,2.0,3.0\n", 1000.0 + k as f64 * 0.3125))
        .collect();
    let e = error_of(&format!("{RAW_HEADER}\n{ms}"));
    assert_eq!(e.code, InputErrorCode::SampleRate, "{e}");
    assert!(e.help().contains("seconds"));
}

#[test]
fn error_columns_count_characters() {
    // A non-ASCII comment line before does not matter; a non-ASCII field does.
    let text = format!("{RAW_HEADER}\n7654.0,1.0,2.0,3.0\n7654.1,µ,2.0,3.0\n");
    let e = error_of(&text);
    assert_eq!(located(&e), (InputErrorCode::Number, Some(3), Some(8)));
    let text = format!("{RAW_HEADER}\n7654.0,1.0,2.0,3.0\n7654.1,1.0,µ2,x\n");
    let e = error_of(&text);
    assert_eq!(located(&e), (InputErrorCode::Number, Some(3), Some(12)));
}

#[test]
fn synthetic_recording_round_trips_through_the_raw_format() {
    let plant = Plant::single(PlantMode::from_hertz(50.0, 0.1).unwrap());
    let synthesis = Synthesis {
        test: ResonanceTest {
            freq_start_hz: 40.0,
            freq_end_hz: 45.0,
            ..ResonanceTest::default()
        },
        ..Synthesis::new(Axis::Y, 2)
    };
    let made = record(&plant, &synthesis).unwrap();
    let mut bytes = Vec::new();
    write_klipper_raw(&made, &mut bytes).unwrap();
    let text = String::from_utf8(bytes).unwrap();
    let first = text.lines().nth(1).unwrap();
    // Exactly four %.6f fields.
    assert!(
        first
            .split(',')
            .all(|f| f.split_once('.').is_some_and(|(_, d)| d.len() == 6)),
        "{first}"
    );
    assert!(text.starts_with(&format!("{RAW_HEADER}\n")));
    let read = recording(&text);
    assert_eq!(read.len(), made.len());
    for (a, b) in made.channels.iter().zip(&read.channels) {
        for (x, y) in a.values.iter().zip(&b.values) {
            assert_abs_diff_eq!(x, y, epsilon = 5e-7 + 1e-12 * x.abs());
        }
    }
    // Gravity on z, the response on y (the tested axis), its share on x.
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert_abs_diff_eq!(mean(&read.channels[2].values), 9806.65, epsilon = 20.0);
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    assert!(rms(&read.channels[1].values) > 10.0 * rms(&read.channels[0].values) * 0.05);
}

const SPECTRUM_HEADER: &str = "freq,psd_x,psd_y,psd_z,psd_xyz";

#[test]
fn spectrum_files_as_klipper_writes_them() {
    // TEST_RESONANCES: the raw PSD, to be normalised.
    let s = spectrum(&format!("{SPECTRUM_HEADER}\n0.0,0.000e+00,0.000e+00,0.000e+00,0.000e+00\n1.6,1.234e+02,5.678e+01,9.876e+00,1.900e+02\n3.1,2.000e-01,1.000e-01,5.000e-02,3.500e-01\n"));
    assert_eq!(s.layout, SpectrumLayout::Axes);
    assert!(!s.normalised);
    assert_eq!(s.frequency_hz, vec![0.0, 1.6, 3.1]);
    assert_eq!(s.columns[3].name, "psd_xyz");
    assert_eq!(s.columns[3].values[1], 190.0);
    assert!(s.shapers.is_empty());
    // SHAPER_CALIBRATE: normalised, with shaper columns and an empty cell under `shapers:`.
    let s = spectrum(&format!("{SPECTRUM_HEADER},shapers:,zv(59.8),mzv(53.2)\n1.6,1.0e+00,2.0e+00,3.0e+00,6.0e+00,,0.998,0.999\n3.1,1.0e+00,2.0e+00,3.0e+00,6.0e+00,,0.990,0.995\n"));
    assert!(s.normalised);
    assert_eq!(s.shapers.len(), 2);
    assert_eq!(
        (s.shapers[1].name.as_str(), s.shapers[1].frequency_hz),
        ("mzv", 53.2)
    );
    assert_eq!(s.shapers[0].values, vec![0.998, 0.990]);
    // Rows that omit the empty cell.
    let s = spectrum(&format!(
        "{SPECTRUM_HEADER},shapers:,ei(60.0)\n1.6,1,2,3,6,0.5\n"
    ));
    assert_eq!(s.shapers[0].values, vec![0.5]);
    assert_eq!(s.columns[0].values, vec![1.0]);
    // Multi-dataset, names quoted where they hold a comma; CRLF and BOM.
    let s = spectrum("\u{feff}freq,\"run, A\",run B,shapers:,mzv(40.0)\r\n1.6,0.3,0.4,,0.5\r\n3.1,0.6,0.8,,0.4\r\n");
    assert_eq!(s.layout, SpectrumLayout::Datasets);
    assert_eq!(s.columns[0].name, "run, A");
    assert_eq!(s.columns[1].values, vec![0.4, 0.8]);
}

#[test]
fn malformed_spectrum_files_are_located() {
    let h = SPECTRUM_HEADER;
    let cases: Vec<(String, Location)> = vec![
        (format!("{h}\n"), (InputErrorCode::NoData, Some(2), Some(1))),
        (
            format!("{h}\r\n"),
            (InputErrorCode::NoData, Some(2), Some(1)),
        ),
        (
            format!("{h}\n1.6,1,2,3\n"),
            (InputErrorCode::FieldCount, Some(2), Some(10)),
        ),
        (
            format!("{h}\n1.6,1,2,x,6\n"),
            (InputErrorCode::Number, Some(2), Some(9)),
        ),
        (
            format!("{h}\n1.6,1,2,-3,6\n"),
            (InputErrorCode::Number, Some(2), Some(9)),
        ),
        (
            format!("{h}\n3.1,1,2,3,6\n1.6,1,2,3,6\n"),
            (InputErrorCode::Order, Some(3), Some(1)),
        ),
        (
            format!("{h}\n1.6,1,2,3,6\n1.6,1,2,3,6\n"),
            (InputErrorCode::Order, Some(3), Some(1)),
        ),
        (
            "freq,psd_x,psd_y\n1.6,1,2\n".into(),
            (InputErrorCode::Header, Some(1), Some(6)),
        ),
        (
            "freq\n1.6\n".into(),
            (InputErrorCode::Header, Some(1), Some(1)),
        ),
        (
            "frequency,psd\n1,2\n".into(),
            (InputErrorCode::Header, Some(1), Some(1)),
        ),
        (
            format!("{h},shapers:,zv58\n1.6,1,2,3,6,,0.5\n"),
            (InputErrorCode::Header, Some(1), Some(41)),
        ),
        (
            format!("{h},shapers:,zv(x)\n1.6,1,2,3,6,,0.5\n"),
            (InputErrorCode::Header, Some(1), Some(41)),
        ),
        (
            format!("{h},shapers:,zv(50)\n1.6,1,2,3,6,7,0.5\n"),
            (InputErrorCode::FieldCount, Some(2), Some(13)),
        ),
        (
            "freq,a,a\n1,2,3\n".into(),
            (InputErrorCode::Header, Some(1), Some(8)),
        ),
        (
            "freq,\"a\n1,2\n".into(),
            (InputErrorCode::Header, Some(1), Some(6)),
        ),
    ];
    for (text, expected) in cases {
        let e = error_of(&text);
        assert_eq!(located(&e), expected, "{text:?}: {e}");
    }
}

#[test]
fn generic_csv_with_explicit_columns() {
    let text: String = std::iter::once("t,ax,ay\n".to_string())
        .chain((0..3000).map(|k| format!("{},{},{}\n", k as f64 / 1000.0, k % 5, -(k as f64))))
        .collect();
    let by_name: Columns = "time=t,accel=AY".parse().unwrap();
    let InputFile::Recording(r) = parse("g.csv", &text, &by_name).unwrap() else {
        panic!()
    };
    assert_eq!(r.channels.len(), 1);
    assert_eq!(r.channels[0].name, "ay");
    assert_eq!(r.channels[0].values[10], -10.0);
    assert_abs_diff_eq!(r.sample_rate(), 3000.0 / 2.999, epsilon = 1e-9);
    let by_position = Columns::Recording {
        time: Column::Index(1),
        accel: Column::Index(2),
    };
    let InputFile::Recording(r) = parse("g.csv", &text, &by_position).unwrap() else {
        panic!()
    };
    assert_eq!(r.channels[0].values[7], 2.0);
    // Without a header, positions work and names cannot.
    let headless: String = text.lines().skip(1).map(|l| format!("{l}\n")).collect();
    assert!(parse("g.csv", &headless, &by_position).is_ok());
    let e = input_error(parse("g.csv", &headless, &by_name).unwrap_err());
    assert_eq!(e.code, InputErrorCode::Columns);
    let e = input_error(parse("g.csv", &text, &"time=t,accel=az".parse().unwrap()).unwrap_err());
    assert_eq!((e.code, e.line), (InputErrorCode::Columns, Some(1)));
    assert!(e.help().contains("ax"), "{}", e.help());
    let e = input_error(parse("g.csv", &text, &"time=1,accel=9".parse().unwrap()).unwrap_err());
    assert_eq!(e.code, InputErrorCode::Columns);
    let e = input_error(parse("g.csv", "t,ax\n0,1\n0.001,x\n", &by_position).unwrap_err());
    assert_eq!(located(&e), (InputErrorCode::Number, Some(3), Some(7)));
    // A generic spectrum, used as written.
    let spectrum_columns: Columns = "freq=1,psd=3".parse().unwrap();
    let InputFile::Spectrum(s) = parse(
        "s.csv",
        "# from a scope\nf,x,p\n10,0,1.5\n20,0,2.5\n",
        &spectrum_columns,
    )
    .unwrap() else {
        panic!()
    };
    assert_eq!(s.layout, SpectrumLayout::Generic);
    assert!(s.normalised);
    assert_eq!(s.columns[0].values, vec![1.5, 2.5]);
    let e =
        input_error(parse("s.csv", "f,x,p\n20,0,1.5\n10,0,2.5\n", &spectrum_columns).unwrap_err());
    assert_eq!((e.code, e.line), (InputErrorCode::Order, Some(3)));
    let e = input_error(parse("s.csv", "", &spectrum_columns).unwrap_err());
    assert_eq!(located(&e), (InputErrorCode::Empty, Some(1), Some(1)));
    let e = input_error(parse("s.csv", "f,x,p\n", &spectrum_columns).unwrap_err());
    assert_eq!(located(&e), (InputErrorCode::NoData, Some(2), Some(1)));
}

/// A temporary directory for files `load` reads, removed when it drops
/// (also when the test fails).
fn temp_dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("inshape-tune-input-{name}-"))
        .tempdir()
        .unwrap()
}

fn write_recording(dir: &Path, name: &str, seed: u64, gzip: bool) -> PathBuf {
    let plant = Plant::single(PlantMode::from_hertz(50.0, 0.05).unwrap());
    let synthesis = Synthesis {
        test: ResonanceTest {
            freq_start_hz: 35.0,
            freq_end_hz: 65.0,
            ..ResonanceTest::default()
        },
        ..Synthesis::new(Axis::X, seed)
    };
    let r = record(&plant, &synthesis).unwrap();
    let path = dir.join(name);
    let file = std::fs::File::create(&path).unwrap();
    if gzip {
        let mut gz = flate2::write::GzEncoder::new(file, flate2::Compression::fast());
        write_klipper_raw(&r, &mut gz).unwrap();
        gz.finish().unwrap();
    } else {
        let mut file = file;
        write_klipper_raw(&r, &mut file).unwrap();
    }
    path
}

#[test]
fn load_combines_datasets_of_one_axis_and_refuses_mixtures() {
    let dir = temp_dir("load");
    let x1 = write_recording(dir.path(), "raw_data_x_adxl345_1.csv", 1, false);
    let x2 = write_recording(dir.path(), "raw_data_x_adxl345_2.csv.gz", 2, true);
    let y = write_recording(dir.path(), "raw_data_y_adxl345_3.csv", 3, false);
    let measured = load(&[x1.clone(), x2.clone()], None, None, &Columns::Klipper).unwrap();
    assert_eq!(measured.datasets.len(), 2);
    assert_eq!(measured.axis, Some(Axis::X));
    assert_eq!(measured.psd, PsdChoice::Xyz);
    assert!(measured.warnings.is_empty(), "{:?}", measured.warnings);
    for d in 0..2 {
        let peaks: Vec<_> = measured.peaks.iter().filter(|p| p.dataset == d).collect();
        assert_eq!(peaks.len(), 1);
        assert_abs_diff_eq!(peaks[0].frequency_hz / 50.0, 1.0, epsilon = 0.01);
        assert!(
            abs_diff_eq!(peaks[0].damping / 0.05, 1.0, epsilon = 0.15),
            "{}",
            peaks[0].damping
        );
    }
    // Different axes are refused, even with --axis.
    for axis in [None, Some(Axis::X)] {
        let e =
            input_error(load(&[x1.clone(), y.clone()], None, axis, &Columns::Klipper).unwrap_err());
        assert_eq!(e.code, InputErrorCode::AxisConflict, "{e}");
    }
    // An override that contradicts the names is obeyed with a warning.
    let m = load(
        std::slice::from_ref(&y),
        Some(PsdChoice::Y),
        Some(Axis::X),
        &Columns::Klipper,
    )
    .unwrap();
    assert_eq!(m.axis, Some(Axis::X));
    assert_eq!(m.warnings[0].code, "inshape::tune::axis");
    // A recording and a spectrum together are refused.
    let spectrum = dir.path().join("resonances_x_1.csv");
    std::fs::write(
        &spectrum,
        format!("{SPECTRUM_HEADER}\n1.6,1,2,3,6\n3.1,1,2,3,6\n4.7,1,2,3,6\n"),
    )
    .unwrap();
    let e = input_error(
        load(
            &[x1.clone(), spectrum.clone()],
            None,
            None,
            &Columns::Klipper,
        )
        .unwrap_err(),
    );
    assert_eq!(e.code, InputErrorCode::MixedKinds);
    // No files; a missing file.
    assert_eq!(
        input_error(load(&[], None, None, &Columns::Klipper).unwrap_err()).code,
        InputErrorCode::NoFiles
    );
    let e = input_error(
        load(
            &[dir.path().join("raw_data_x_missing.csv")],
            None,
            None,
            &Columns::Klipper,
        )
        .unwrap_err(),
    );
    assert_eq!(e.code, InputErrorCode::Unreadable);
    // Damaged gzip.
    let bad = dir.path().join("raw_data_x_bad.csv.gz");
    std::fs::write(&bad, [0x1f, 0x8b, 8, 0, 1, 2, 3]).unwrap();
    let e = input_error(read_file(&bad, &Columns::Klipper).unwrap_err());
    assert_eq!(e.code, InputErrorCode::Unreadable);
}

#[test]
fn spectrum_files_are_normalised_unless_they_carry_shapers() {
    let dir = temp_dir("normalise");
    let rows: String = (1..40)
        .map(|k| format!("{:.1},1.0e+00,1.0e+00,1.0e+00,3.0e+00\n", k as f64 * 1.5625))
        .collect();
    let raw = dir.path().join("resonances_y_1.csv");
    std::fs::write(&raw, format!("{SPECTRUM_HEADER}\n{rows}")).unwrap();
    let m = load(&[raw], Some(PsdChoice::Xyz), None, &Columns::Klipper).unwrap();
    let f = m.datasets[0].frequency_hz[20];
    assert_abs_diff_eq!(m.datasets[0].psd[20], 3.0 / (f + 0.1), epsilon = 1e-12);
    let shaped_rows: String = rows.lines().map(|l| format!("{l},,0.5\n")).collect();
    let done = dir.path().join("calibration_data_y_1.csv");
    std::fs::write(
        &done,
        format!("{SPECTRUM_HEADER},shapers:,zv(40.0)\n{shaped_rows}"),
    )
    .unwrap();
    let m = load(&[done], Some(PsdChoice::X), None, &Columns::Klipper).unwrap();
    assert_eq!(m.datasets[0].psd[20], 1.0);
    assert_eq!(m.axis, Some(Axis::Y));
}

#[test]
fn spectrum_writer_matches_klipper_formatting() {
    let file = SpectrumFile {
        source: "w".into(),
        layout: SpectrumLayout::Axes,
        frequency_hz: vec![0.0, 1.5625],
        columns: ["psd_x", "psd_y", "psd_z", "psd_xyz"]
            .iter()
            .map(|n| inshape::tune::input::Channel {
                name: (*n).into(),
                values: vec![0.0, 123456.0],
            })
            .collect(),
        normalised: true,
        shapers: vec![inshape::tune::input::ShaperColumn {
            name: "zv".into(),
            frequency_hz: 59.84,
            values: vec![1.0, 0.99951],
        }],
    };
    let mut out = Vec::new();
    write_klipper_spectrum(&file, &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert_eq!(
        text,
        "freq,psd_x,psd_y,psd_z,psd_xyz,shapers:,zv(59.8)\n\
         0.0,0.000e+00,0.000e+00,0.000e+00,0.000e+00,,1.000\n\
         1.6,1.235e+05,1.235e+05,1.235e+05,1.235e+05,,1.000\n"
    );
    let back = spectrum(&text);
    assert_eq!(back.columns[3].values[1], 123500.0);
}

/// The modified Bessel function I0 by its integral `(1/pi) int_0^pi exp(x cos t) dt`
/// (Simpson's rule), independent of the series the crate sums.
fn bessel_i0_by_integral(x: f64) -> f64 {
    let n = 2000;
    let h = std::f64::consts::PI / n as f64;
    let f = |t: f64| (x * t.cos()).exp();
    let mut sum = f(0.0) + f(std::f64::consts::PI);
    for k in 1..n {
        sum += if k % 2 == 1 { 4.0 } else { 2.0 } * f(k as f64 * h);
    }
    sum * h / 3.0 / std::f64::consts::PI
}

/// Welch by the definitions with an O(M^2) DFT per segment.
fn welch_by_dft(x: &[f64], fs: f64, m: usize) -> Vec<f64> {
    let i0 = bessel_i0_by_integral(6.0);
    let w: Vec<f64> = (0..m)
        .map(|n| {
            let r = 2.0 * n as f64 / (m - 1) as f64 - 1.0;
            bessel_i0_by_integral(6.0 * (1.0 - r * r).max(0.0).sqrt()) / i0
        })
        .collect();
    let energy: f64 = w.iter().map(|v| v * v).sum();
    let hop = m / 2;
    let segments = (x.len() - m) / hop + 1;
    let mut psd = vec![0.0; m / 2 + 1];
    for s in 0..segments {
        let seg = &x[s * hop..s * hop + m];
        let mean = seg.iter().sum::<f64>() / m as f64;
        for (k, p) in psd.iter_mut().enumerate() {
            let (mut re, mut im) = (0.0, 0.0);
            for n in 0..m {
                let phase = -2.0 * std::f64::consts::PI * (k * n % m) as f64 / m as f64;
                let v = w[n] * (seg[n] - mean);
                re += v * phase.cos();
                im += v * phase.sin();
            }
            let one_sided = if k == 0 || k == m / 2 { 1.0 } else { 2.0 };
            *p += one_sided * (re * re + im * im) / (fs * energy) / segments as f64;
        }
    }
    psd
}

#[test]
fn welch_matches_a_direct_dft() {
    let fs = 400.0; // M = 256
    let x: Vec<f64> = (0..1000)
        .map(|n| {
            let t = n as f64 / fs;
            (2.0 * std::f64::consts::PI * 31.7 * t).sin()
                + 0.3 * (2.0 * std::f64::consts::PI * 97.0 * t).cos()
                + 5.0
                + 0.01 * (n % 11) as f64
        })
        .collect();
    let ours = welch_psd(&x, fs).unwrap();
    assert_eq!(ours.psd.len(), 129);
    assert_eq!(ours.frequency_hz[1], fs / 256.0);
    let reference = welch_by_dft(&x, fs, 256);
    let top = reference.iter().copied().fold(0.0, f64::max);
    for (a, b) in ours.psd.iter().zip(&reference) {
        assert!(
            abs_diff_eq!(a, b, epsilon = 1e-9 * top + 1e-9 * b.abs()),
            "{a} {b}"
        );
    }
}

#[test]
fn welch_keeps_a_sinusoids_power() {
    // Parseval: the PSD integrates to the signal's power, A^2 / 2 for a sinusoid.
    let fs = 3200.0;
    let amplitude = 250.0;
    let x: Vec<f64> = (0..64_000)
        .map(|n| {
            amplitude * (2.0 * std::f64::consts::PI * 61.3 * n as f64 / fs + 0.4).sin() + 9806.65
        })
        .collect();
    let s = welch_psd(&x, fs).unwrap();
    let bin = s.frequency_hz[1];
    assert_eq!(s.psd.len(), 1025);
    let power: f64 = s.psd.iter().sum::<f64>() * bin;
    assert!(
        abs_diff_eq!(power / (0.5 * amplitude * amplitude), 1.0, epsilon = 1e-3),
        "{power}"
    );
    let peak = s
        .psd
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap()
        .0;
    assert_abs_diff_eq!(s.frequency_hz[peak], 61.3, epsilon = bin);
}

#[test]
fn welch_matches_scipy() {
    // scipy.signal.welch with np.kaiser(2048, 6), nperseg 2048, noverlap 1024,
    // detrend 'constant', scaling 'density': tests/data/welch_reference.py.
    let reference = [
        (0, 5.363770027133747e-06),
        (1, 3.288903173984335e-06),
        (10, 5.971548184216875e-08),
        (23, 0.07338692419387396),
        (24, 0.21321478892642814),
        (25, 0.03308069212569728),
        (79, 0.05447412250415022),
        (300, 5.431799199548337e-09),
        (1023, 3.856538903313989e-11),
        (1024, 1.928172597403622e-11),
    ];
    let fs = 3200.0;
    let x: Vec<f64> = (0..10_000)
        .map(|n| {
            let n_ = n as f64;
            (2.0 * std::f64::consts::PI * 37.3 * n_ / fs).sin()
                + 0.5 * (2.0 * std::f64::consts::PI * 123.4 * n_ / fs + 0.3).sin()
                + 0.1 * (n % 7) as f64
                + 9806.65
        })
        .collect();
    let welch = Welch::new(fs, 2048);
    let ours = welch.psd(&[&x]).unwrap();
    for (k, value) in reference {
        assert!(
            abs_diff_eq!(ours[k] / value, 1.0, epsilon = 1e-6),
            "bin {k}: {} vs {value}",
            ours[k]
        );
    }
}

#[test]
fn recording_spectrum_sums_axes_and_normalises() {
    let plant = Plant::single(PlantMode::from_hertz(40.0, 0.1).unwrap());
    let synthesis = Synthesis {
        test: ResonanceTest {
            freq_start_hz: 30.0,
            freq_end_hz: 50.0,
            ..ResonanceTest::default()
        },
        ..Synthesis::new(Axis::X, 9)
    };
    let r = record(&plant, &synthesis).unwrap();
    let s = RecordingSpectrum::of(&r).unwrap();
    assert_eq!(s.segment_length, 2048);
    assert_eq!(s.segments, (r.len() - 2048) / 1024 + 1);
    let (x, y, z, xyz) = (
        s.raw(PsdChoice::X),
        s.raw(PsdChoice::Y),
        s.raw(PsdChoice::Z),
        s.raw(PsdChoice::Xyz),
    );
    let n = s.normalised(PsdChoice::Xyz);
    for k in [5, 26, 100] {
        assert_abs_diff_eq!(
            xyz.psd[k],
            x.psd[k] + y.psd[k] + z.psd[k],
            epsilon = 1e-12 * xyz.psd[k]
        );
        assert!(
            (n.psd[k]
                - xyz.psd[k]
                    * inshape::__bench::tune::spectrum::normalisation(xyz.frequency_hz[k]))
            .abs()
                <= 1e-12 * xyz.psd[k]
        );
    }
    // Too short for one segment.
    let short = format!("{RAW_HEADER}\n{}", raw_rows(2000, "\n"));
    let e = input_error(RecordingSpectrum::of(&recording(&short)).unwrap_err());
    assert_eq!(e.code, InputErrorCode::TooShort);
}

/// Every public reader and constructor fails with an `inshape::Error` whose
/// `code()` is the documented `inshape::tune::*` code (and whose detail,
/// for a located error, keeps file, line and column).
#[test]
fn every_input_function_fails_with_the_crate_error() {
    let dir = temp_dir("boundary");
    let missing = dir.path().join("raw_data_x_missing.csv");
    let spectrum_path = dir.path().join("resonances_x.csv");
    std::fs::write(
        &spectrum_path,
        "freq,psd_x,psd_y,psd_z,psd_xyz\n10,1,1,1,3\n",
    )
    .unwrap();
    let raw_path = dir.path().join("raw_data_x.csv");
    std::fs::write(&raw_path, format!("{RAW_HEADER}\n{}", raw_rows(2000, "\n"))).unwrap();
    let k = &Columns::Klipper;
    let short = match read_file(&raw_path, k).unwrap() {
        InputFile::Recording(r) => r,
        other => panic!("expected a recording, got {other:?}"),
    };
    let cases: Vec<(&str, Error)> = vec![
        ("read_text", read_text(&missing).unwrap_err()),
        ("read_file", read_file(&missing, k).unwrap_err()),
        (
            "read_recording",
            read_recording(&spectrum_path, k).unwrap_err(),
        ),
        ("read_spectrum", read_spectrum(&raw_path, k).unwrap_err()),
        ("parse", parse("f.csv", "1,2\n", k).unwrap_err()),
        ("load", load(&[], None, None, k).unwrap_err()),
        ("measure", measure(&[], None, None).unwrap_err()),
        (
            "RecordingSpectrum::of",
            RecordingSpectrum::of(&short).unwrap_err(),
        ),
        (
            "Recording::new",
            Recording::new("r", RecordingFormat::Generic, vec![0.0], vec![], &[]).unwrap_err(),
        ),
        (
            "SpectrumFile::new",
            SpectrumFile::new("s", SpectrumLayout::Generic, vec![], vec![], true).unwrap_err(),
        ),
        ("Axis", "z".parse::<Axis>().unwrap_err()),
        ("Columns", "time=1".parse::<Columns>().unwrap_err()),
        ("PsdChoice", "w".parse::<PsdChoice>().unwrap_err()),
    ];
    let codes: Vec<(&str, &str)> = cases.iter().map(|(f, e)| (*f, e.code())).collect();
    assert_eq!(
        codes,
        [
            ("read_text", "inshape::tune::unreadable"),
            ("read_file", "inshape::tune::unreadable"),
            ("read_recording", "inshape::tune::mixed_kinds"),
            ("read_spectrum", "inshape::tune::mixed_kinds"),
            ("parse", "inshape::tune::header"),
            ("load", "inshape::tune::no_files"),
            ("measure", "inshape::tune::no_files"),
            ("RecordingSpectrum::of", "inshape::tune::too_short"),
            ("Recording::new", "inshape::tune::too_short"),
            ("SpectrumFile::new", "inshape::tune::no_data"),
            ("Axis", "inshape::tune::columns"),
            ("Columns", "inshape::tune::columns"),
            ("PsdChoice", "inshape::tune::columns"),
        ]
    );
    // The located detail survives the boundary: the header error is at line 1,
    // column 1 of the named file.
    let (_, header) = cases.into_iter().nth(4).unwrap();
    let detail = input_error(header);
    assert_eq!(
        (detail.file.as_deref(), detail.line, detail.column),
        (Some("f.csv"), Some(1), Some(1))
    );
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]

    /// No text makes a parser panic; every error is located at line 1 or later.
    #[test]
    fn parsers_are_total(
        prefix in proptest::sample::select(vec!["", "#time,accel_x,accel_y,accel_z\n", "freq,psd_x,psd_y,psd_z,psd_xyz,shapers:,zv(50)\n", "freq,\"a, b\",c\n", "t,a\n"]),
        body in "[#a-z0-9,.:()\"\\- \\r\\neE+]{0,300}",
    ) {
        let text = format!("{prefix}{body}");
        for columns in [Columns::Klipper, "time=1,accel=2".parse().unwrap(), "freq=t,psd=a".parse().unwrap()] {
            match parse("p.csv", &text, &columns) {
                Ok(InputFile::Recording(r)) => {
                    proptest::prop_assert!(r.time.windows(2).all(|w| w[1] > w[0]));
                    if let Ok(s) = RecordingSpectrum::of(&r) {
                        proptest::prop_assert!(s.channels.iter().flatten().all(|p| p.is_finite()));
                    }
                }
                Ok(InputFile::Spectrum(s)) => {
                    proptest::prop_assert!(s.columns.iter().all(|c| c.values.iter().all(|v| v.is_finite() && *v >= 0.0)));
                    for c in &s.columns {
                        let spectrum = inshape::tune::Spectrum { frequency_hz: s.frequency_hz.clone(), psd: c.values.clone() };
                        let found = inshape::__bench::tune::peaks::identify(&spectrum, &Default::default());
                        proptest::prop_assert!(found.peaks.iter().all(|p| p.damping.is_finite() && p.frequency_hz.is_finite()));
                    }
                }
                Err(e) => {
                    let e = input_error(e);
                    proptest::prop_assert!(e.line.is_none_or(|l| l >= 1));
                    proptest::prop_assert!(e.column.is_none_or(|c| c >= 1));
                }
            }
        }
    }
}

#[test]
fn gaps_in_a_file_are_found_and_located() {
    // Samples 1000..1099 dropped: one gap, after line 1001 (header on line 1).
    let rows: String = (0..4000)
        .filter(|k| !(1000..1100).contains(k))
        .map(|k| format!("{:.6},1.0,2.0,9806.65\n", 100.0 + k as f64 / 3200.0))
        .collect();
    let r = recording(&format!("{RAW_HEADER}\n{rows}"));
    assert_eq!(r.gaps.len(), 1);
    let gap = r.gaps[0];
    assert_eq!((gap.line, gap.index), (Some(1002), 1000));
    assert_abs_diff_eq!(gap.duration_s, 101.0 / 3200.0, epsilon = 2e-6);
    // fs over the two runs, not over the span with the hole.
    assert_abs_diff_eq!(r.sample_rate() / 3200.0, 1.0, epsilon = 1e-3);
    let w = r.warnings();
    assert_eq!(w.len(), 1);
    assert!(w[0].message.contains("line 1002"), "{}", w[0].message);
    assert_eq!(r.runs(), vec![0..1000, 1000..3900]);
}
