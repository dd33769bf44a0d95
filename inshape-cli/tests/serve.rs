//! `inshape serve`'s API against the command line itself: on every shipped
//! spec and the shipped tune files the API returns byte for byte what the
//! binary prints; the server says where it listens and refuses a taken port.

mod common;
#[path = "../../inshape-serve/tests/common/mod.rs"]
mod http;
mod serve_common;

use common::{command, data_path, inshape, spec_path, stdout, temp_dir};
use http::{post, post_form, Field};
use serve_common::Served;

#[test]
fn design_json_matches_the_binary_on_every_shipped_spec() {
    let s = Served::start(&[]);
    let specs = http::shipped_specs();
    assert!(specs.len() >= 20);
    for (path, text) in specs {
        let cli = inshape(&["design", path.to_str().unwrap(), "--format", "json"]);
        assert_eq!(cli.status.code(), Some(0), "{}", path.display());
        let api = post(
            &s.url("/api/design?format=json"),
            "application/toml",
            text.as_bytes(),
        );
        assert_eq!(api.status, 200, "{}: {}", path.display(), api.body);
        assert_eq!(api.body, stdout(&cli), "{}", path.display());
    }
}

#[test]
fn every_design_format_matches_the_binary() {
    let s = Served::start(&[]);
    for spec in ["two-hump-ei.toml", "zv.toml", "si-0.6.toml"] {
        let text = std::fs::read_to_string(spec_path(spec)).unwrap();
        for format in [
            "table",
            "json",
            "toml",
            "csv",
            "rrf",
            "rrf35",
            "klipper",
            "klipper-mainline",
            "klipper-fork",
            "marlin",
            "c",
        ] {
            for axis in ["x", "y"] {
                let cli = inshape(&[
                    "design",
                    spec_path(spec).to_str().unwrap(),
                    "--format",
                    format,
                    "--axis",
                    axis,
                ]);
                let api = post(
                    &s.url(&format!("/api/design?format={format}&axis={axis}")),
                    "application/toml",
                    text.as_bytes(),
                );
                match cli.status.code() {
                    Some(0) => {
                        assert_eq!(api.status, 200, "{spec} {format}: {}", api.body);
                        assert_eq!(api.body, stdout(&cli), "{spec} {format} {axis}");
                    }
                    // The command line's misuse (a format the shaper does not fit).
                    Some(2) => assert_eq!(api.status, 400, "{spec} {format}"),
                    other => panic!("{spec} {format}: exit {other:?}"),
                }
            }
        }
    }
}

#[test]
fn check_matches_the_binary() {
    let s = Served::start(&[]);
    let dir = temp_dir("serve-check");
    let spec = spec_path("two-hump-ei.toml");
    let text = std::fs::read_to_string(&spec).unwrap();
    let cfg = dir.join("printer.cfg");
    let lines = stdout(&inshape(&[
        "design",
        spec.to_str().unwrap(),
        "--format",
        "klipper-fork",
    ]));
    std::fs::write(&cfg, &lines).unwrap();
    for format in ["json", "table"] {
        let cli = inshape(&[
            "check",
            spec.to_str().unwrap(),
            "--shaper",
            cfg.to_str().unwrap(),
            "--format",
            format,
        ]);
        assert_eq!(cli.status.code(), Some(0));
        let api = post_form(
            &s.url("/api/check"),
            &[
                Field::text("spec", &text),
                Field::file("shaper", "printer.cfg", lines.clone().into_bytes()),
                Field::text("format", format),
            ],
        );
        assert_eq!(api.status, 200, "{}", api.body);
        assert_eq!(api.body, stdout(&cli), "{format}");
    }
    // A failing shaper: the binary exits 1, the API answers 422 with the
    // same certificate.
    let zv = dir.join("zv.cfg");
    std::fs::write(&zv, "shaper_type_x: zv\nshaper_freq_x: 50\n").unwrap();
    let cli = inshape(&[
        "check",
        spec.to_str().unwrap(),
        "--shaper",
        zv.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(cli.status.code(), Some(1));
    let api = post_form(
        &s.url("/api/check"),
        &[
            Field::text("spec", &text),
            Field::file(
                "shaper",
                "zv.cfg",
                b"shaper_type_x: zv\nshaper_freq_x: 50\n".to_vec(),
            ),
        ],
    );
    assert_eq!(api.status, 422);
    let expected: serde_json::Value = serde_json::from_str(&stdout(&cli)).unwrap();
    assert_eq!(api.json()["certificate"], expected);
}

/// A tune's options as form fields: (field, value).
type Options<'a> = &'a [(&'a str, &'a str)];

#[test]
fn tune_matches_the_binary_on_the_shipped_files() {
    let s = Served::start(&[]);
    let x = "calibration_data_x_synthetic.csv";
    let y = "calibration_data_y_synthetic.csv";
    // Files, then the command line's options as (field, value); a flag
    // without a value is the field `true`.
    let cases: [(&[&str], Options); 6] = [
        (&[x], &[("firmware", "klipper-fork")]),
        (&[x], &[("firmware", "rrf")]),
        (&["raw_data_x_synthetic.csv.gz"], &[("firmware", "klipper")]),
        // Both axes: one result each, RepRapFirmware's shared shaper.
        (&[x, y], &[("firmware", "klipper")]),
        (&[x, y], &[("firmware", "rrf")]),
        (
            &[x, y],
            &[
                ("firmware", "klipper-fork"),
                ("shared", ""),
                ("point", "2"),
                ("max_smoothing", "0.15"),
                ("max_vibrations", "0.05"),
                ("scv", "6"),
                ("accel", "4000"),
            ],
        ),
    ];
    for (files, options) in cases {
        for format in ["json", "table"] {
            let dir = data_path(files[0]).parent().unwrap().to_path_buf();
            let mut args: Vec<String> = vec!["tune".into()];
            args.extend(files.iter().map(|f| f.to_string()));
            let mut fields: Vec<Field> = files
                .iter()
                .map(|f| Field::file("file", f, std::fs::read(dir.join(f)).unwrap()))
                .collect();
            for (name, value) in options {
                args.push(format!("--{}", name.replace('_', "-")));
                if value.is_empty() {
                    fields.push(Field::text(name, "true"));
                } else {
                    args.push(value.to_string());
                    fields.push(Field::text(name, value));
                }
            }
            args.extend(["--format".into(), format.into()]);
            fields.push(Field::text("format", format));
            // Run beside the files: the output echoes the names it was
            // given, which for an upload are the bare file names.
            let cli = command().current_dir(&dir).args(&args).output().unwrap();
            assert_eq!(cli.status.code(), Some(0), "{args:?}");
            let api = post_form(&s.url("/api/tune"), &fields);
            assert_eq!(api.status, 200, "{args:?}: {}", api.body);
            assert_eq!(api.body, stdout(&cli), "{args:?}");
        }
    }
}

#[test]
fn plot_matches_the_binary() {
    let s = Served::start(&[]);
    let dir = temp_dir("serve-plot");
    for (spec, query, flags) in [
        (
            "two-hump-ei.toml",
            "compare=zvdd,klipper:ei",
            vec!["--compare", "zvdd,klipper:ei"],
        ),
        ("damping-band.toml", "", vec![]),
        ("two-hump-ei.toml", "kind=splane", vec!["--kind", "splane"]),
    ] {
        let out = dir.join("plot.svg");
        let (path, out_path) = (spec_path(spec), out.to_str().unwrap().to_string());
        let mut args = vec!["plot", path.to_str().unwrap(), "-o", &out_path, "--force"];
        args.extend(flags.iter().copied());
        let cli = inshape(&args);
        assert_eq!(cli.status.code(), Some(0), "{}", common::stderr(&cli));
        let text = std::fs::read_to_string(spec_path(spec)).unwrap();
        let api = post(
            &s.url(&format!("/api/plot?{query}")),
            "application/toml",
            text.as_bytes(),
        );
        assert_eq!(api.status, 200, "{}", api.body);
        assert_eq!(
            api.body,
            std::fs::read_to_string(&out).unwrap(),
            "{spec} {query}"
        );
    }
}

#[test]
fn a_spec_error_has_the_binary_code_and_location() {
    let s = Served::start(&[]);
    let bad = common::root().join("examples/data/bad.toml");
    let cli = inshape(&["design", bad.to_str().unwrap()]);
    assert_eq!(cli.status.code(), Some(1));
    let text = std::fs::read_to_string(&bad).unwrap();
    let api = post(&s.url("/api/design"), "application/toml", text.as_bytes());
    assert_eq!(api.status, 400);
    let j = api.json();
    let code = j["code"].as_str().unwrap();
    assert!(common::stderr(&cli).starts_with(code), "{code}");
    let at = format!(":{}:{}", j["line"], j["column"]);
    assert!(common::stderr(&cli).contains(&at), "{at}");
}

#[test]
fn the_server_says_where_it_listens_and_refuses_a_taken_port() {
    let s = Served::start(&[]);
    assert!(s.base.starts_with("http://127.0.0.1:"), "{}", s.base);
    let port = s.addr().rsplit(':').next().unwrap().to_string();
    let o = inshape(&["serve", "--port", &port]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("inshape::io::serve"));
    // Another address than loopback is announced as reachable.
    let mut open = std::process::Command::new(env!("CARGO_BIN_EXE_inshape"))
        .args(["serve", "--port", "0", "--bind", "0.0.0.0"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(open.stderr.take().unwrap()),
        &mut line,
    )
    .unwrap();
    let _ = open.kill();
    let _ = open.wait();
    assert!(
        line.contains("other machines can reach this server"),
        "{line}"
    );
}
