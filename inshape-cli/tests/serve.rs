//! `inshape serve`'s API against the command line itself: on every shipped
//! spec and the shipped tune files the API returns byte for byte what the
//! binary prints; the server says where it listens and refuses a taken port.

mod common;
#[path = "../../inshape-serve/tests/common/mod.rs"]
mod http;
mod serve_common;

use common::{command, data_path, inshape, spec_path, stdout, temp_dir};
use http::{get, post, post_form, Field};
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

/// `examples/data/wide-band.toml`: a band over ratios 0.5 to 1e8 whose
/// solver stops at its deadline inside its first probe's hump scan.
fn wide_band() -> std::path::PathBuf {
    common::root().join("examples/data/wide-band.toml")
}

#[test]
fn a_504_says_how_far_it_got_in_the_binarys_words() {
    let s = Served::start(&["--timeout", "1"]);
    let text = std::fs::read_to_string(wide_band()).unwrap();
    let api = post(&s.url("/api/design"), "application/toml", text.as_bytes());
    assert_eq!(api.status, 504, "{}", api.body);
    let j = api.json();
    let (code, message) = (j["code"].as_str().unwrap(), j["message"].as_str().unwrap());
    assert_eq!(code, "inshape::solve::timed_out");
    assert!(message.ends_with(" solve(s) tried)"), "{message}");
    // The same spec and deadline on the command line: the same code, and
    // the same message, count included.
    let cli = inshape(&["design", wide_band().to_str().unwrap(), "--timeout", "1"]);
    assert_eq!(cli.status.code(), Some(1), "{}", common::stderr(&cli));
    let said = common::stderr(&cli);
    assert!(said.starts_with(code), "{said}");
    assert!(
        said.contains(&format!("{message}\n")),
        "{message:?} in {said}"
    );
}

/// An executable shell script `name` in `dir` with `body`.
fn script(dir: &std::path::Path, name: &str, body: &str) -> String {
    use std::os::unix::fs::PermissionsExt;
    let path = dir.join(name);
    std::fs::write(&path, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn open_hands_the_printed_address_to_the_browser_command() {
    let dir = temp_dir("serve-open");
    let got = dir.join("url");
    // Written whole, then renamed: the test never reads half of it.
    let browser = script(
        &dir,
        "browser",
        &format!(
            "printf '%s' \"$1\" > '{0}.part' && mv '{0}.part' '{0}'",
            got.display()
        ),
    );
    // `BROWSER` is a list: a command that cannot start is passed over.
    let list = format!("/nonexistent/browser:{browser}");
    let s = Served::start_with(&["--open"], &[("BROWSER", &list)]);
    let start = std::time::Instant::now();
    while !got.exists() && start.elapsed() < std::time::Duration::from_secs(20) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let url = std::fs::read_to_string(&got).expect("the browser command ran");
    assert_eq!(url, format!("{}/", s.base));
    let page = get(&url);
    assert_eq!(page.status, 200);
    assert!(page.body.contains("<title>"), "{}", page.body);
}

#[test]
fn a_browser_that_fails_to_open_is_a_warning_and_the_server_runs_on() {
    use std::io::BufRead;
    let dir = temp_dir("serve-open-fails");
    let browser = script(&dir, "browser", "exit 3");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_inshape"))
        .args(["serve", "--port", "0", "--open"])
        .env("BROWSER", &browser)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let mut address = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut address)
        .unwrap();
    let url = address
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("{address}"))
        .to_string();
    let health = get(&format!("{url}api/health"));
    let running = matches!(child.try_wait(), Ok(None));
    let _ = child.kill();
    let _ = child.wait();
    assert_eq!(
        line.trim_end(),
        format!(
            "warning: could not open a browser (`{browser} {url}` ended with exit status: 3); open {url} yourself"
        )
    );
    assert!(running);
    assert_eq!((health.status, health.body.as_str()), (200, "ok\n"));
}
