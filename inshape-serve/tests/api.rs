//! The API in-process, over loopback: every endpoint, every error status,
//! and outputs identical to the library calls the command line makes
//! (`inshape-cli/tests/serve.rs` compares with the built binary itself).

mod common;

use std::time::Duration;

use common::{get, post, post_form, root, shipped_specs, Field};
use inshape::export::{self, Format};
use inshape::firmware::Axis;
use inshape_serve::{Background, Config, Limits};

fn server(limits: Limits) -> Background {
    Background::start(&Config {
        port: 0,
        limits,
        ..Config::default()
    })
    .expect("the server starts on a free port")
}

fn default_server() -> Background {
    server(Limits::default())
}

fn spec_text(name: &str) -> String {
    std::fs::read_to_string(root().join("specs").join(name)).expect("a shipped spec")
}

/// What `inshape design SPEC --format F` prints, by the library calls it makes.
fn library_design(text: &str, format: Format, axis: Axis) -> String {
    let spec = inshape::spec::parse(text, "spec.toml").expect("a valid spec");
    let design = inshape::design(&spec).expect("a certified design");
    export::render_for_axis(&design, format, axis).expect("the format fits")
}

#[test]
fn design_json_is_the_library_rendering_of_every_shipped_spec() {
    let s = default_server();
    let specs = shipped_specs();
    assert!(specs.len() >= 20, "{} specs", specs.len());
    for (path, text) in specs {
        let a = post(
            &s.url("/api/design?format=json"),
            "application/toml",
            text.as_bytes(),
        );
        assert_eq!(a.status, 200, "{}: {}", path.display(), a.body);
        assert_eq!(a.content_type, "application/json");
        assert_eq!(
            a.body,
            library_design(&text, Format::Json, Axis::X),
            "{}",
            path.display()
        );
    }
}

#[test]
fn every_format_and_axis_is_the_library_text() {
    let s = default_server();
    let text = spec_text("two-hump-ei.toml");
    // Every format `render` writes; mainline `klipper` (read only by the
    // library, compared by the server) below.
    for format in Format::ALL.into_iter().filter(|f| f.writes()) {
        for (axis, name) in [(Axis::X, "x"), (Axis::Y, "y")] {
            let url = s.url(&format!(
                "/api/design?format={}&axis={name}",
                format.as_str()
            ));
            let a = post(&url, "application/toml", text.as_bytes());
            let spec = inshape::spec::parse(&text, "spec.toml").unwrap();
            let design = inshape::design(&spec).unwrap();
            match export::render_for_axis(&design, format, axis) {
                Ok(expected) => {
                    assert_eq!(a.status, 200, "{format:?}: {}", a.body);
                    assert_eq!(a.body, expected, "{format:?} {name}");
                }
                // Marlin runs ZV shapers only: the command line's misuse.
                Err(e) => {
                    assert_eq!(a.status, 400, "{format:?}: {}", a.body);
                    let j = a.json();
                    assert_eq!(j["code"], "inshape::usage");
                    assert_eq!(j["message"], e.to_string());
                }
            }
        }
    }
    // klipper-mainline: the closest mainline family, compared.
    let a = post(
        &s.url("/api/design?format=klipper-mainline"),
        "application/toml",
        text.as_bytes(),
    );
    assert_eq!(a.status, 200, "{}", a.body);
    let spec = inshape::spec::parse(&text, "spec.toml").unwrap();
    let design = inshape::design(&spec).unwrap();
    let comparison = inshape::firmware::klipper::MainlineComparison::of(
        &spec,
        &design,
        &inshape::RunOptions::default(),
    )
    .unwrap();
    assert_eq!(
        a.body,
        export::klipper_mainline(&design, &comparison, Axis::X)
    );
    assert!(a.body.contains("shaper_type_x"), "{}", a.body);
}

#[test]
fn a_json_spec_designs_as_its_toml() {
    let s = default_server();
    let json = r#"{"name": "Two-hump EI, V = 5 %", "mode": [{"frequency": 50.0, "damping": 0.1}],
                   "curve": {"humps": 2, "limit": 0.05}}"#;
    let a = post(&s.url("/api/design"), "application/json", json.as_bytes());
    assert_eq!(a.status, 200, "{}", a.body);
    assert_eq!(
        a.body,
        library_design(&spec_text("two-hump-ei.toml"), Format::Json, Axis::X)
    );
    // A JSON spec's error names its key, not a line of the TOML it became.
    let bad = r#"{"mode": [{"frequency": -3.0}], "curve": {"humps": 2, "limit": 0.05}}"#;
    let a = post(&s.url("/api/design"), "application/json", bad.as_bytes());
    assert_eq!(a.status, 400, "{}", a.body);
    let j = a.json();
    assert_eq!(j["code"], "inshape::spec::out_of_range");
    assert!(j["line"].is_null() && j["file"].is_null(), "{j}");
    assert!(
        j["message"]
            .as_str()
            .unwrap()
            .starts_with("`mode[0].frequency`:"),
        "{j}"
    );
    let null = r#"{"mode": [{"frequency": null}]}"#;
    let a = post(&s.url("/api/design"), "application/json", null.as_bytes());
    assert_eq!(a.status, 400, "{}", a.body);
}

#[test]
fn a_spec_error_is_400_at_its_file_line_and_column() {
    let s = default_server();
    let a = post(
        &s.url("/api/design"),
        "application/toml",
        b"[[mode]]\nfrequency = -3.0\n\n[curve]\nhumps = 2\nlimit = 0.05\n",
    );
    assert_eq!(a.status, 400, "{}", a.body);
    let j = a.json();
    assert_eq!(j["code"], "inshape::spec::out_of_range");
    assert_eq!(j["file"], "spec.toml");
    assert_eq!(j["line"], 2);
    assert_eq!(j["column"], 13);
    assert!(!j["hint"].as_str().unwrap().is_empty());
    assert!(
        j["message"]
            .as_str()
            .unwrap()
            .starts_with("spec.toml:2:13:"),
        "{j}"
    );
    // A TOML syntax error: line 3, where the unclosed table header is.
    let a = post(
        &s.url("/api/design"),
        "application/toml",
        b"[[mode]]\nfrequency = 50.0\n[curve\nhumps = 2\n",
    );
    assert_eq!(a.status, 400);
    let j = a.json();
    assert_eq!(j["code"], "inshape::spec::syntax");
    assert_eq!(j["line"], 3, "{j}");
}

#[test]
fn an_unsolvable_spec_is_422_and_misuse_is_400() {
    let s = default_server();
    // Four humps at damping 0.4: past the end of the family.
    let a = post(
        &s.url("/api/design"),
        "application/toml",
        b"[[mode]]\nfrequency = 50.0\ndamping = 0.4\n\n[curve]\nhumps = 4\nlimit = 0.05\n",
    );
    assert_eq!(a.status, 422, "{}", a.body);
    assert_eq!(a.json()["code"], "inshape::solve::end_of_family");
    let text = spec_text("two-hump-ei.toml");
    for (query, what) in [
        ("format=pdf", "unknown format"),
        ("axis=z", "unknown axis"),
        ("colour=red", "unknown query parameter"),
        ("branch=x", "is not a count"),
        ("branches=true&format=rrf", "takes one"),
        ("branch=9", "certified branch"),
    ] {
        let a = post(
            &s.url(&format!("/api/design?{query}")),
            "application/toml",
            text.as_bytes(),
        );
        assert_eq!(a.status, 400, "{query}: {}", a.body);
        let j = a.json();
        assert_eq!(j["code"], "inshape::usage", "{query}");
        assert!(
            j["message"].as_str().unwrap().contains(what),
            "{query}: {j}"
        );
    }
}

#[test]
fn branches_are_the_library_list() {
    let s = default_server();
    let text = spec_text("second-mode-zero.toml");
    let a = post(
        &s.url("/api/design?branches=true&format=json"),
        "application/toml",
        text.as_bytes(),
    );
    assert_eq!(a.status, 200, "{}", a.body);
    let spec = inshape::spec::parse(&text, "spec.toml").unwrap();
    let all = inshape::branches::branches(&spec, &inshape::RunOptions::default()).unwrap();
    assert_eq!(a.body, export::render_branches(&all, Format::Json).unwrap());
    let a = post(
        &s.url("/api/design?branch=1&format=json"),
        "application/toml",
        text.as_bytes(),
    );
    assert_eq!(a.status, 200);
    assert_eq!(
        a.body,
        export::render(&all[0].design, Format::Json).unwrap()
    );
}

#[test]
fn check_is_the_library_certificate_and_a_failing_shaper_is_422() {
    let s = default_server();
    let text = spec_text("two-hump-ei.toml");
    let spec = inshape::spec::parse(&text, "spec.toml").unwrap();
    let design = inshape::design(&spec).unwrap();
    let lines = export::render_for_axis(&design, Format::KlipperFork, Axis::X).unwrap();
    let a = post_form(
        &s.url("/api/check"),
        &[
            Field::text("spec", &text),
            Field::file("shaper", "printer.cfg", lines.clone().into_bytes()),
        ],
    );
    assert_eq!(a.status, 200, "{}", a.body);
    let shaper = inshape::firmware::read_firmware_shaper(&lines, None)
        .unwrap()
        .shaper;
    let certificates =
        inshape::certify_shapers(&spec, &[shaper], &inshape::RunOptions::default()).unwrap();
    assert_eq!(a.body, export::certificates_json(&certificates, 50.0));
    // The spec's own design, when no shaper is given.
    let a = post_form(&s.url("/api/check"), &[Field::text("spec", &text)]);
    assert_eq!(a.status, 200);
    assert_eq!(
        a.body,
        export::certificates_json(std::slice::from_ref(&design.certificate), 50.0)
    );
    // A ZV shaper does not meet a two-hump spec: 422 with its certificate.
    let a = post_form(
        &s.url("/api/check"),
        &[
            Field::text("spec", &text),
            Field::text("shaper", "shaper_type_x: zv\nshaper_freq_x: 50\n"),
        ],
    );
    assert_eq!(a.status, 422, "{}", a.body);
    let j = a.json();
    assert_eq!(j["code"], "inshape::certify::failed");
    assert_eq!(j["certificate"]["passed"], false);
    // Table format, two shapers: each under its name, as `check` prints them.
    let a = post_form(
        &s.url("/api/check"),
        &[
            Field::text("spec", &text),
            Field::file("shaper", "a.cfg", lines.clone().into_bytes()),
            Field::file("shaper", "b.cfg", lines.into_bytes()),
            Field::text("format", "table"),
        ],
    );
    assert_eq!(a.status, 200, "{}", a.body);
    assert!(
        a.body.starts_with("== a.cfg\ncertificate: PASSED"),
        "{}",
        a.body
    );
    assert!(a.body.contains("\n== b.cfg\n"));
    // Bad input: no spec, an unreadable shaper, an unknown field.
    for (fields, code) in [
        (vec![Field::text("shaper", "x")], "inshape::usage"),
        (
            vec![
                Field::text("spec", &text),
                Field::text("shaper", "not a shaper"),
            ],
            "inshape::",
        ),
        (vec![Field::text("colour", "red")], "inshape::usage"),
    ] {
        let a = post_form(&s.url("/api/check"), &fields);
        assert_eq!(a.status, 400, "{}", a.body);
        assert!(a.json()["code"].as_str().unwrap().starts_with(code));
    }
}

#[test]
fn plot_is_the_library_svg() {
    let s = default_server();
    let text = spec_text("damping-band.toml");
    let a = post(
        &s.url("/api/plot?compare=zvd"),
        "application/toml",
        text.as_bytes(),
    );
    assert_eq!(a.status, 200, "{}", a.body);
    assert_eq!(a.content_type, "image/svg+xml");
    let spec = inshape::spec::parse(&text, "spec.toml").unwrap();
    let design = inshape::design(&spec).unwrap();
    let others = inshape::plot::compared(&["zvd".to_string()], &design, None).unwrap();
    let request = inshape::plot::DesignPlot {
        in_hertz: true,
        ..inshape::plot::DesignPlot::new(inshape::plot::DesignPlotKind::Sensitivity)
    };
    let figure = inshape::plot::design_figure(
        &request,
        &design,
        &others,
        &inshape::plot::BandContext::of_spec(&spec),
    )
    .unwrap();
    assert_eq!(a.body, inshape::plot::render_svg(&figure).unwrap());
    for (query, status) in [
        ("kind=vector&compare=zv", 400),
        ("kind=bar", 400),
        ("vmax=20", 400),
        ("kind=splane&ratios=0.5:60", 400),
        ("kind=response", 200),
    ] {
        let a = post(
            &s.url(&format!("/api/plot?{query}")),
            "application/toml",
            text.as_bytes(),
        );
        assert_eq!(a.status, status, "{query}: {}", a.body);
    }
}

#[test]
fn tune_is_the_library_result_of_the_shipped_spectrum() {
    let s = default_server();
    let name = "calibration_data_x_synthetic.csv";
    let bytes = std::fs::read(root().join("tests/data").join(name)).unwrap();
    let a = post_form(
        &s.url("/api/tune"),
        &[
            Field::file("file", name, bytes.clone()),
            Field::text("firmware", "klipper-fork"),
        ],
    );
    assert_eq!(a.status, 200, "{}", a.body);
    // The library's whole tune of the same bytes under the upload's name.
    let file =
        inshape::tune::input::read_bytes(name, bytes.clone(), usize::MAX, &Default::default())
            .unwrap();
    let request = inshape::tune::TuneRequest::new(
        inshape::tune::TuneOptions::default().with_firmware(inshape::tune::Firmware::KlipperFork),
    );
    let report =
        inshape::tune::run_files(vec![file], &request, &inshape::RunOptions::default()).unwrap();
    let j = a.json();
    let expected: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
    // The reading gives no warning for this file.
    assert!(report.warnings.is_empty());
    assert_eq!(j, expected);
    // The fork's recommendation beats the fixed pick.
    assert_eq!(j["recommendations"][1]["firmware"], "klipper-fork");
    assert_eq!(j["recommended"], j["recommendations"][1]["candidate"]);
    assert_eq!(j["recommendations"][1]["dominates"], true);
    // `all`: the same recommendations, and no configuration text.
    let every = post_form(
        &s.url("/api/tune"),
        &[
            Field::file("file", name, bytes),
            Field::text("firmware", "all"),
        ],
    );
    assert_eq!(every.status, 200, "{}", every.body);
    let e = every.json();
    assert_eq!(e["options"]["firmware"], "all");
    assert_eq!(e["recommendations"], j["recommendations"]);
    assert!(e["config"].is_null() && e["config_problem"].is_string());
}

#[test]
fn tune_input_errors_are_located_and_400() {
    let s = default_server();
    let bad = b"#time,accel_x,accel_y,accel_z\n0.0,1,2,3\n0.1,abc,2,3\n".to_vec();
    let a = post_form(
        &s.url("/api/tune"),
        &[Field::file("file", "raw_data_x_bad.csv", bad)],
    );
    assert_eq!(a.status, 400, "{}", a.body);
    let j = a.json();
    assert_eq!(j["code"], "inshape::tune::number");
    assert_eq!(j["file"], "raw_data_x_bad.csv");
    assert_eq!(j["line"], 3);
    assert_eq!(j["column"], 5);
    for fields in [
        vec![],
        vec![Field::text("firmware", "octoprint")],
        vec![Field::text("drift", "x")],
        vec![Field::text("psd", "w")],
        vec![Field::text("shared", "maybe")],
        vec![Field::text("point", "0")],
        vec![Field::text("point", "x")],
        vec![Field::text("scv", "fast")],
        vec![Field::text("accel", "inf")],
        vec![Field::text("max_smoothing", "NaN")],
    ] {
        let a = post_form(&s.url("/api/tune"), &fields);
        assert_eq!(a.status, 400, "{}", a.body);
    }
    // One `axis` for files whose names say x and y does not fit (the
    // command line's exit 2).
    let spectrum =
        std::fs::read(root().join("tests/data/calibration_data_x_synthetic.csv")).unwrap();
    let a = post_form(
        &s.url("/api/tune"),
        &[
            Field::file("file", "calibration_data_x_1.csv", spectrum.clone()),
            Field::file("file", "calibration_data_y_1.csv", spectrum),
            Field::text("axis", "x"),
        ],
    );
    assert_eq!(a.status, 400, "{}", a.body);
    assert_eq!(a.json()["code"], "inshape::tune::axis_conflict");
    // Options out of the library's range are the command line's exit 2.
    let spectrum =
        std::fs::read(root().join("tests/data/calibration_data_x_synthetic.csv")).unwrap();
    for (name, value) in [("max_smoothing", "-1"), ("drift", "0.5"), ("point", "40")] {
        let a = post_form(
            &s.url("/api/tune"),
            &[
                Field::file("file", "calibration_data_x_1.csv", spectrum.clone()),
                Field::text(name, value),
            ],
        );
        assert_eq!(a.status, 400, "{name} = {value}: {}", a.body);
    }
}

#[test]
fn a_body_over_the_cap_is_413() {
    let s = server(Limits {
        body: 1024,
        ..Limits::default()
    });
    let big = format!("# {}\n{}", "x".repeat(2000), spec_text("zv.toml"));
    let a = post(&s.url("/api/design"), "application/toml", big.as_bytes());
    assert_eq!(a.status, 413, "{}", a.body);
    assert_eq!(a.json()["code"], "inshape::serve::too_large");
    let a = post_form(
        &s.url("/api/tune"),
        &[Field::file("file", "raw_data_x.csv", vec![b'0'; 4096])],
    );
    assert_eq!(a.status, 413, "{}", a.body);
}

/// A band design that runs for more than a minute (not finished within
/// `inshape design --timeout 60`; a narrower band finished in 6 s once the
/// solver got faster), whose solver checks its cancel flag often (between
/// and within its conic solves: it stops within 0.1 s of its deadline,
/// measured with `inshape design --timeout 2`).
fn slow_spec() -> String {
    "[[mode]]\nfrequency = 30.0\ndamping = 0.1\n\n[[band]]\nratio = [0.3, 3.0]\ndamping = [0.0, 0.3]\nlimit = 0.005\n\n[grid]\nstep = 0.0025\nmax_duration = 10.0\n".into()
}

#[test]
fn past_its_deadline_a_request_is_504() {
    let s = server(Limits {
        deadline: Duration::from_millis(400),
        ..Limits::default()
    });
    let started = std::time::Instant::now();
    let a = post(
        &s.url("/api/design"),
        "application/toml",
        slow_spec().as_bytes(),
    );
    assert_eq!(a.status, 504, "{}", a.body);
    assert_eq!(a.json()["code"], "inshape::solve::timed_out");
    // The deadline and its grace, not the minutes the solve would take.
    assert!(
        started.elapsed() < Duration::from_secs(20),
        "{:?}",
        started.elapsed()
    );
}

/// A band over ratios 0.5 to 1e8 (`examples/data/wide-band.toml`), whose
/// hump scan alone takes minutes: it stops at its deadline inside that scan.
fn wide_band() -> String {
    std::fs::read_to_string(root().join("examples/data/wide-band.toml")).expect("the example")
}

#[test]
fn after_a_wide_band_is_answered_504_its_solver_is_free_for_the_next_request() {
    let deadline = Duration::from_secs(1);
    let s = server(Limits {
        solvers: 1,
        deadline,
        ..Limits::default()
    });
    let started = std::time::Instant::now();
    let a = post(
        &s.url("/api/design"),
        "application/toml",
        wide_band().as_bytes(),
    );
    assert_eq!(a.status, 504, "{}", a.body);
    let j = a.json();
    assert_eq!(j["code"], "inshape::solve::timed_out");
    // How far it got, as the command line says it: the first probe's solves.
    let message = j["message"].as_str().unwrap();
    assert!(
        message.starts_with("the design did not finish within the time limit (")
            && message.ends_with(" solve(s) tried)"),
        "{message}"
    );
    // The one solver is taken again within the queue's 5 s wait only if the
    // stopped solve gave it back: a solve still scanning would hold it for
    // minutes and this request would be 503.
    let b = post(
        &s.url("/api/design"),
        "application/toml",
        spec_text("zv.toml").as_bytes(),
    );
    assert_eq!(b.status, 200, "{}", b.body);
    assert_eq!(
        b.body,
        library_design(&spec_text("zv.toml"), Format::Json, Axis::X)
    );
    assert!(started.elapsed() < 10 * deadline, "{:?}", started.elapsed());
}

#[test]
fn with_every_solver_busy_and_no_room_to_wait_a_request_is_503() {
    let s = server(Limits {
        solvers: 1,
        queue: 0,
        deadline: Duration::from_secs(6),
        ..Limits::default()
    });
    let mut slow = holding_a_solver(&s);
    let a = post(
        &s.url("/api/design"),
        "application/toml",
        spec_text("zv.toml").as_bytes(),
    );
    assert_eq!(a.status, 503, "{}", a.body);
    assert_eq!(a.json()["code"], "inshape::serve::busy");
    assert_ends_504(&mut slow);
}

/// The wide band as server-sent events, once its first progress report has
/// come: that report (its first grid probe, within milliseconds) comes from
/// its running solve, whose hump scan then holds its solver until the
/// deadline.
fn holding_a_solver(s: &Background) -> impl std::io::BufRead {
    let mut stream = event_stream(
        &s.url("/api/design"),
        "application/toml",
        wide_band().as_bytes(),
    );
    let first = next_event(&mut stream).expect("an event");
    assert_eq!(first.0, "progress", "{first:?}");
    stream
}

/// The rest of `stream` ends in the 504 of a solve stopped at its deadline.
fn assert_ends_504(stream: &mut impl std::io::BufRead) {
    let (last, data) = std::iter::from_fn(|| next_event(stream))
        .last()
        .expect("the answer");
    assert_eq!(last, "error", "{data}");
    let e: serde_json::Value = serde_json::from_str(&data).unwrap();
    assert_eq!(e["status"], 504, "{e}");
    assert_eq!(e["code"], "inshape::solve::timed_out");
}

#[test]
fn a_waiting_request_gets_503_after_the_queue_wait() {
    let s = server(Limits {
        solvers: 1,
        queue: 4,
        queue_wait: Duration::from_millis(300),
        deadline: Duration::from_secs(4),
        ..Limits::default()
    });
    let mut slow = holding_a_solver(&s);
    let started = std::time::Instant::now();
    let a = post(
        &s.url("/api/design"),
        "application/toml",
        spec_text("zv.toml").as_bytes(),
    );
    assert_eq!(a.status, 503, "{}", a.body);
    assert!(
        started.elapsed() >= Duration::from_millis(290),
        "{:?}",
        started.elapsed()
    );
    assert_ends_504(&mut slow);
}

#[test]
fn pages_assets_and_unknown_paths() {
    let s = default_server();
    let mut total = 0;
    for path in ["/", "/tune", "/check"] {
        let page = get(&s.url(path));
        assert_eq!(page.status, 200, "{path}");
        assert!(page.content_type.starts_with("text/html"));
        // Every asset a page names is served by this binary; none elsewhere.
        let mut size = page.body.len();
        for piece in page
            .body
            .split(['"', '\''])
            .filter(|p| p.starts_with("/assets/"))
        {
            let a = get(&s.url(piece));
            assert_eq!(a.status, 200, "{piece}");
            size += a.body.len();
        }
        assert!(!page.body.contains("http://") && !page.body.contains("https://"));
        // The page and everything it loads, modules and the examples included.
        for module in [
            "/assets/common.js",
            "/assets/chart.js",
            "/assets/specs.json",
        ] {
            size += get(&s.url(module)).body.len();
        }
        assert!(size < 500 * 1024, "{path}: {size} bytes");
        total = total.max(size);
    }
    assert!(total > 50 * 1024, "uPlot alone is 50 KB: {total}");
    // Every shipped spec is an example.
    let examples = get(&s.url("/assets/specs.json")).json();
    assert_eq!(examples.as_object().unwrap().len(), shipped_specs().len());
    let r = common::agent().get(&s.url("/")).call().unwrap();
    let csp = r
        .headers()
        .get("content-security-policy")
        .unwrap()
        .to_str()
        .unwrap();
    assert!(
        csp.contains("default-src 'none'") && csp.contains("script-src 'self'"),
        "{csp}"
    );
    assert_eq!(get(&s.url("/nothing")).status, 404);
    assert_eq!(get(&s.url("/assets/../Cargo.toml")).status, 404);
    let a = get(&s.url("/api/design"));
    assert_eq!(a.status, 405, "{}", a.body);
    let a = post(&s.url("/api/nothing"), "text/plain", b"");
    assert_eq!(a.status, 404);
    assert_eq!(a.json()["code"], "inshape::usage");
}

#[test]
fn a_post_from_another_site_is_403() {
    let s = default_server();
    let r = common::agent()
        .post(&s.url("/api/design"))
        .header("Origin", "http://evil.example")
        .header("Content-Type", "application/toml")
        .send(spec_text("zv.toml").as_bytes())
        .unwrap();
    assert_eq!(r.status().as_u16(), 403);
    // The page's own origin is served.
    let own = format!("http://{}", s.addr());
    let r = common::agent()
        .post(&s.url("/api/design"))
        .header("Origin", &own)
        .header("Content-Type", "application/toml")
        .send(spec_text("zv.toml").as_bytes())
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
}

#[test]
fn form_edits_keep_comments_and_order() {
    let s = default_server();
    let text = spec_text("two-hump-ei.toml");
    // Written out: the new band's keys in this order (a `json!` map sorts them).
    let edit = format!(
        r#"{{"text": {}, "changes": [
            {{"path": ["mode", 0, "frequency"], "value": 40.0}},
            {{"path": ["curve", "humps"], "value": 3}},
            {{"path": ["band"], "append": {{"ratio": [0.8, 1.2], "limit": 0.05}}}}]}}"#,
        serde_json::Value::String(text.clone())
    );
    let a = post(
        &s.url("/api/spec/edit"),
        "application/json",
        edit.as_bytes(),
    );
    assert_eq!(a.status, 200, "{}", a.body);
    let j = a.json();
    let out = j["text"].as_str().unwrap();
    // The comment after the frequency and every comment line stay.
    assert!(out.contains("frequency = 40.0   # Hz\n"), "{out}");
    assert!(
        out.starts_with("# Two-hump extra-insensitive shaper"),
        "{out}"
    );
    assert!(out.contains("humps = 3\n"));
    assert!(
        out.contains("[[band]]\nratio = [0.8, 1.2]\nlimit = 0.05\n"),
        "{out}"
    );
    // Only the three changes: every other line as it was.
    let kept = text
        .lines()
        .filter(|l| out.lines().any(|o| o == *l))
        .count();
    assert_eq!(kept, text.lines().count() - 2);
    assert_eq!(j["form"]["mode"][0]["frequency"], 40.0);
    assert_eq!(j["form"]["band"][0]["limit"], 0.05);
    let remove =
        serde_json::json!({"text": out, "changes": [{"path": ["band", 0], "remove": true}]});
    let a = post(
        &s.url("/api/spec/edit"),
        "application/json",
        remove.to_string().as_bytes(),
    );
    assert!(!a.json()["text"].as_str().unwrap().contains("[[band]]"));
    let bad = serde_json::json!({"text": "[[mode]\n", "changes": []});
    assert_eq!(
        post(
            &s.url("/api/spec/edit"),
            "application/json",
            bad.to_string().as_bytes()
        )
        .status,
        400
    );
    let nowhere =
        serde_json::json!({"text": text, "changes": [{"path": ["band", 3, "limit"], "value": 1}]});
    assert_eq!(
        post(
            &s.url("/api/spec/edit"),
            "application/json",
            nowhere.to_string().as_bytes()
        )
        .status,
        400
    );
}

#[test]
fn the_designer_bundle_holds_every_output_and_the_figure() {
    let s = default_server();
    let text = spec_text("two-hump-ei.toml");
    let a = post(
        &s.url("/api/designer?compare=klipper:2hump_ei"),
        "application/toml",
        text.as_bytes(),
    );
    assert_eq!(a.status, 200, "{}", a.body);
    let j = a.json();
    assert_eq!(j["passed"], true);
    let expected: serde_json::Value =
        serde_json::from_str(&library_design(&text, Format::Json, Axis::X)).unwrap();
    assert_eq!(j["design"], expected);
    for format in [
        Format::Rrf,
        Format::Rrf35,
        Format::KlipperFork,
        Format::C,
        Format::Table,
    ] {
        assert_eq!(
            j["outputs"][format.as_str()]["text"],
            library_design(&text, format, Axis::X),
            "{format:?}"
        );
    }
    assert_eq!(j["outputs"]["marlin"]["error"]["code"], "inshape::usage");
    let fig = &j["figure"];
    // The design and the overlay, on 1201 points in Hz, plus the limit line.
    let series = fig["series"].as_array().unwrap();
    assert_eq!(series[0]["points"].as_array().unwrap().len(), 1201);
    assert!(series.iter().any(|s| s["label"] == "klipper:2hump_ei"));
    assert!(series
        .iter()
        .any(|s| s["label"].as_str().unwrap().starts_with("limit V = 5")));
    // V at the designed hump, read off the figure, is the certificate's 5 %.
    let hump = expected["certificate"]["humps"][0]["ratio"]
        .as_f64()
        .unwrap()
        * 50.0;
    let pts = series[0]["points"].as_array().unwrap();
    let near = pts
        .iter()
        .min_by(|a, b| {
            let d = |p: &serde_json::Value| (p[0].as_f64().unwrap() - hump).abs();
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    assert!((near[1].as_f64().unwrap() - 5.0).abs() < 0.01, "{near}");
    assert_eq!(j["form"]["curve"]["humps"], 2);
}

#[test]
fn a_client_that_goes_away_cancels_its_solve_and_frees_the_solver() {
    use std::io::{BufRead, Write};
    let s = server(Limits {
        solvers: 1,
        queue: 8,
        queue_wait: Duration::from_secs(60),
        ..Limits::default()
    });
    let body = wide_band();
    let mut c = std::net::TcpStream::connect(s.addr()).unwrap();
    write!(
        c,
        "POST /api/design HTTP/1.1\r\nHost: {}\r\nAccept: text/event-stream\r\nContent-Type: application/toml\r\nContent-Length: {}\r\n\r\n{body}",
        s.addr(),
        body.len()
    )
    .unwrap();
    // The wide band holds the one solver once its first progress event has
    // come (its hump scan runs for minutes; its deadline is 120 s) ...
    let mut events = std::io::BufReader::new(&c);
    let mut line = String::new();
    while line.trim_end() != "event: progress" {
        line.clear();
        assert!(events.read_line(&mut line).unwrap() > 0, "the stream ended");
    }
    drop(events);
    drop(c);
    // ... until its client leaves: the cancel flag stops it, and the next
    // request gets the solver well within the queue's 5 s.
    let started = std::time::Instant::now();
    let a = post(
        &s.url("/api/design"),
        "application/toml",
        spec_text("zv.toml").as_bytes(),
    );
    assert_eq!(a.status, 200, "{}", a.body);
    assert!(
        started.elapsed() < Duration::from_secs(4),
        "{:?}",
        started.elapsed()
    );
}

#[test]
fn a_loopback_server_refuses_another_host_name() {
    // DNS rebinding: a page whose name resolves to 127.0.0.1 sends its own name.
    let s = default_server();
    for (host, status) in [
        ("evil.example:8731", 403),
        ("127.0.0.2.evil.example", 403),
        ("localhost:1", 200),
        ("127.0.0.1", 200),
        ("[::1]:80", 200),
    ] {
        let r = common::agent()
            .get(&s.url("/api/health"))
            .header("Host", host)
            .call()
            .unwrap();
        assert_eq!(r.status().as_u16(), status, "{host}");
    }
}

#[test]
fn tune_progress_comes_as_server_sent_events_then_the_result() {
    let s = default_server();
    let name = "calibration_data_x_synthetic.csv";
    let bytes = std::fs::read(root().join("tests/data").join(name)).unwrap();
    let fields = [
        Field::file("file", name, bytes.clone()),
        Field::text("firmware", "rrf"),
    ];
    let plain = post_form(&s.url("/api/tune"), &fields);
    assert_eq!(plain.status, 200);
    let events = events_of(
        &s.url("/api/tune"),
        &format!("multipart/form-data; boundary={}", common::BOUNDARY),
        &common::multipart(&fields),
    );
    let progress: Vec<f64> = events
        .iter()
        .filter(|(n, _)| n == "progress")
        .map(|(_, d)| {
            serde_json::from_str::<serde_json::Value>(d).unwrap()["fraction"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert!(progress.len() > 2, "{events:?}");
    assert!(progress.iter().all(|f| (0.0..=1.0).contains(f)));
    let (last, data) = events.last().unwrap();
    assert_eq!(last, "result");
    // The result is the plain answer, byte for byte (an event's data has
    // no final newline of its own).
    assert_eq!(data.trim_end(), plain.body.trim_end());
}

/// A POST with `Accept: text/event-stream`, its status 200 and its
/// content type checked: read its events with [`next_event`].
fn event_stream(url: &str, content_type: &str, body: &[u8]) -> impl std::io::BufRead {
    let r = common::agent()
        .post(url)
        .header("Accept", "text/event-stream")
        .header("Content-Type", content_type)
        .send(body)
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    assert!(r
        .headers()
        .get("content-type")
        .unwrap()
        .to_str()
        .unwrap()
        .starts_with("text/event-stream"));
    std::io::BufReader::new(r.into_body().into_reader())
}

/// The next event of a stream as (name, data), `None` at its end. An event
/// is `event: NAME` and `data: ...` lines, then a blank line; a block
/// without a name (a keep-alive comment) is skipped.
fn next_event(stream: &mut impl std::io::BufRead) -> Option<(String, String)> {
    let mut name = None;
    let mut data = Vec::new();
    loop {
        let mut line = String::new();
        if stream.read_line(&mut line).unwrap() == 0 {
            return None;
        }
        let line = line.trim_end_matches('\n');
        if line.is_empty() {
            match name.take() {
                Some(name) => return Some((name, data.join("\n"))),
                None => data.clear(),
            }
        } else if let Some(n) = line.strip_prefix("event: ") {
            name = Some(n.to_string());
        } else if let Some(d) = line.strip_prefix("data: ").or(line.strip_prefix("data:")) {
            data.push(d.to_string());
        }
    }
}

/// Every event of a POST with `Accept: text/event-stream`, as (name, data).
fn events_of(url: &str, content_type: &str, body: &[u8]) -> Vec<(String, String)> {
    let mut stream = event_stream(url, content_type, body);
    std::iter::from_fn(|| next_event(&mut stream)).collect()
}

/// The `progress` events' data.
fn progress_of(events: &[(String, String)]) -> Vec<serde_json::Value> {
    events
        .iter()
        .filter(|(n, _)| n == "progress")
        .map(|(_, d)| serde_json::from_str(d).unwrap())
        .collect()
}

/// The seeds and certificates an exact design of `text` reports to the
/// library's callback, as the events' data: `{"stage": "seed", "tried",
/// "total"}` and `{"stage": "certifying"}` (the other reports are not shown).
fn library_progress(text: &str) -> Vec<serde_json::Value> {
    use std::sync::{Arc, Mutex};
    let spec = inshape::spec::parse(text, "spec.toml").expect("a valid spec");
    let seen = Arc::new(Mutex::new(Vec::new()));
    let log = Arc::clone(&seen);
    let options = inshape::RunOptions::default().on_progress(move |p| {
        let shown = match *p {
            inshape::Progress::Seed { tried, total } => {
                serde_json::json!({ "stage": "seed", "tried": tried, "total": total })
            }
            inshape::Progress::Certifying => serde_json::json!({ "stage": "certifying" }),
            _ => return,
        };
        log.lock().unwrap().push(shown);
    });
    inshape::design_with(&spec, &options).expect("a design");
    let progress = seen.lock().unwrap().clone();
    // What the test relies on: seeds counted from 1, then the certificate.
    assert_eq!(progress[0]["tried"], 1, "{progress:?}");
    assert_eq!(
        progress.last().unwrap()["stage"],
        "certifying",
        "{progress:?}"
    );
    progress
}

#[test]
fn design_progress_comes_as_server_sent_events_then_the_answer() {
    let s = default_server();
    // The exact solver: its seeds, then the certificate.
    let text = spec_text("two-hump-ei.toml");
    let plain = post(&s.url("/api/design"), "application/toml", text.as_bytes());
    assert_eq!(plain.status, 200);
    let events = events_of(&s.url("/api/design"), "application/toml", text.as_bytes());
    // Every report the library makes for this design, in order, and each
    // before the answer (the library's reports are deterministic).
    assert_eq!(progress_of(&events), library_progress(&text), "{events:?}");
    let (last, data) = events.last().unwrap();
    assert_eq!(last, "result");
    assert_eq!(data.trim_end(), plain.body.trim_end());

    // The band solver: the grids it probed, each with its sampled peak.
    let text = spec_text("two-hump-ei-band.toml");
    let events = events_of(&s.url("/api/designer"), "application/toml", text.as_bytes());
    let grids: Vec<serde_json::Value> = progress_of(&events)
        .into_iter()
        .filter(|p| p["stage"] == "grid")
        .collect();
    assert!(!grids.is_empty(), "{events:?}");
    assert!(
        grids.iter().all(|g| g["points"].as_u64().unwrap() > 0),
        "{grids:?}"
    );
    let (last, data) = events.last().unwrap();
    assert_eq!(last, "result");
    let page: serde_json::Value = serde_json::from_str(data).unwrap();
    assert_eq!(page["passed"], true);

    // An error after the stream started is an `error` event with its status.
    let unsolvable =
        b"[[mode]]\nfrequency = 50.0\ndamping = 0.4\n\n[curve]\nhumps = 4\nlimit = 0.05\n";
    let events = events_of(&s.url("/api/design"), "application/toml", unsolvable);
    let (last, data) = events.last().unwrap();
    assert_eq!(last, "error");
    let e: serde_json::Value = serde_json::from_str(data).unwrap();
    assert_eq!(e["status"], 422);
    assert_eq!(e["code"], "inshape::solve::end_of_family");
}
