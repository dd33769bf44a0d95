//! The three pages of `inshape serve` in headless Chromium, driven over
//! WebDriver as a user would: no console error, the curve and certificate
//! following every edit, spec errors at their line, firmware tabs with the
//! command line's exact text, the shipped recording tuned and a Pareto point
//! chosen, both axes tuned and a point of the second chosen, and the main
//! controls by keyboard alone. Each test saves a
//! screenshot under `target/serve-screenshots/` (and, with
//! `INSHAPE_UPDATE_SCREENSHOTS=1`, the ones docs/serve.md shows under
//! `docs/img/`).
//!
//! Without chromium and chromedriver the tests pass with a loud notice,
//! unless `INSHAPE_BROWSER_TESTS=required` (CI) makes that a failure.
//!
//! The benchmarks are ignored tests, run one at a time:
//! `INSHAPE_BROWSER_TESTS=required cargo test --release -p inshape-cli --test
//! serve_browser -- --ignored --nocapture --test-threads 1`.

mod common;
mod serve_common;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use common::{command, data_path, inshape, root, spec_path, stdout};
use serve_common::webdriver::{Browser, DOWN, ENTER, RIGHT, TAB, UP};
use serve_common::Served;

const LONG: Duration = Duration::from_secs(60);

/// Saves a screenshot of the page as `name`.png.
fn shot(b: &Browser, name: &str) {
    let dir = root().join("target/serve-screenshots");
    b.screenshot(&dir.join(format!("{name}.png")));
    if std::env::var("INSHAPE_UPDATE_SCREENSHOTS").is_ok_and(|v| v == "1") {
        b.screenshot(&root().join("docs/img").join(format!("serve-{name}.png")));
    }
}

/// The browser and a server, or `None` when the browser is missing.
fn start(test: &str) -> Option<(Browser, Served)> {
    let b = Browser::start(test)?;
    Some((b, Served::start(&[])))
}

/// Waits until the designer shows a design (or an error) for the editor's text.
fn designed(b: &Browser) -> String {
    b.wait_for(
        "the designer's answer",
        "const s = document.body.dataset.state; return s && s !== 'running' ? s : null;",
        LONG,
    )
    .as_str()
    .unwrap()
    .to_string()
}

/// How many curves the designer has drawn since the page loaded.
fn drawn(b: &Browser) -> u64 {
    b.run(
        "return performance.getEntriesByName('edit-to-curve').length;",
        json!([]),
    )
    .as_u64()
    .unwrap()
}

fn wait_drawn(b: &Browser, more_than: u64) {
    let script =
        format!("return performance.getEntriesByName('edit-to-curve').length > {more_than};");
    b.wait_for("the curve to be redrawn", &script, LONG);
}

/// Selects `text` in the editor (its first occurrence) and types `with`.
fn replace_in_editor(b: &Browser, text: &str, with: &str) {
    let found = b.run(
        "const e = document.getElementById('spec'); const i = e.value.indexOf(arguments[0]);
         if (i < 0) return false; e.focus(); e.setSelectionRange(i, i + arguments[0].length); return true;",
        json!([text]),
    );
    assert_eq!(found, json!(true), "`{text}` is not in the editor");
    b.keys(with);
}

fn text_of(b: &Browser, id: &str) -> String {
    b.run(
        "return document.getElementById(arguments[0]).textContent;",
        json!([id]),
    )
    .as_str()
    .unwrap_or("")
    .to_string()
}

/// Chrome logs every answered request with a 4xx status as a console error
/// ("Failed to load resource"); an API's 400 or 422 that the page shows is
/// an answer, not an error of the page.
fn no_console_errors(b: &Browser, page: &str) {
    let errors: Vec<String> = b
        .console_errors()
        .into_iter()
        .filter(|e| {
            !(e.contains("/api/") && (e.contains("status of 400") || e.contains("status of 422")))
        })
        .collect();
    assert!(errors.is_empty(), "{page}: console errors {errors:?}");
}

#[test]
fn every_page_loads_without_a_console_error() {
    let Some((b, s)) = start("pages") else { return };
    b.open(&s.url("/"));
    assert_eq!(designed(&b), "passed");
    assert!(text_of(&b, "certificate").starts_with("certificate: PASSED"));
    no_console_errors(&b, "designer");
    shot(&b, "designer");
    b.open(&s.url("/tune"));
    b.wait_for(
        "the tuner",
        "return document.readyState === 'complete';",
        LONG,
    );
    no_console_errors(&b, "tuner");
    b.open(&s.url("/check"));
    b.wait_for(
        "the checker's spec",
        "return document.getElementById('spec').value.length > 0;",
        LONG,
    );
    let run = || {
        b.find("#run").click();
        b.wait_for(
            "the certificate",
            "return document.body.dataset.state;",
            LONG,
        );
    };
    run();
    // mainline's 2hump_ei at 50 Hz misses the designed zero at 50 Hz: the
    // binary's certificate of the same lines, exit 1.
    assert_eq!(text_of(&b, "verdict"), "FAILED");
    let spec = spec_path("two-hump-ei.toml");
    let dir = common::temp_dir("serve-browser-check");
    let checked = |lines: &str, code: i32| {
        let cfg = dir.join("printer.cfg");
        std::fs::write(&cfg, lines).unwrap();
        let o = inshape(&[
            "check",
            spec.to_str().unwrap(),
            "--shaper",
            cfg.to_str().unwrap(),
            "--format",
            "table",
        ]);
        assert_eq!(o.status.code(), Some(code), "{lines}");
        stdout(&o)
    };
    let shown = b.run("return document.getElementById('shaper').value;", json!([]));
    assert_eq!(
        text_of(&b, "certificate"),
        checked(shown.as_str().unwrap(), 1)
    );
    no_console_errors(&b, "checker");
    shot(&b, "checker");
    // The spec's own design pasted as the fork's lines passes, with the
    // binary's certificate.
    let lines = stdout(&inshape(&[
        "design",
        spec.to_str().unwrap(),
        "--format",
        "klipper-fork",
    ]));
    b.run(
        "document.body.dataset.state = '';
         document.getElementById('shaper').value = arguments[0];",
        json!([lines]),
    );
    run();
    assert_eq!(text_of(&b, "verdict"), "PASSED");
    assert_eq!(text_of(&b, "certificate"), checked(&lines, 0));
}

#[test]
fn editing_the_spec_redraws_the_curve_and_a_passed_certificate() {
    let Some((b, s)) = start("edit") else { return };
    b.open(&s.url("/"));
    assert_eq!(designed(&b), "passed");
    let before = drawn(&b);
    assert!(text_of(&b, "certificate").contains("hump 2 "));
    assert!(!text_of(&b, "certificate").contains("hump 3 "));
    replace_in_editor(&b, "humps = 2", "humps = 3");
    wait_drawn(&b, before);
    b.wait_for(
        "the three-hump certificate",
        "return document.getElementById('certificate').textContent.includes('hump 3 ');",
        LONG,
    );
    assert_eq!(designed(&b), "passed");
    assert_eq!(text_of(&b, "verdict"), "PASSED");
    // Five impulses, and the curve on screen has its three humps at 5 %:
    // read off the chart's own data at the certificate's hump ratios.
    let rows = b.run(
        "return document.querySelectorAll('#impulses tr').length;",
        json!([]),
    );
    assert_eq!(rows, json!(6));
    let humps = b.run(
        "const f = document.getElementById('chart')._figure.fig;
         const pts = f.series[0].points;
         const marks = f.markers.find(m => m.label.includes('humps'));
         return marks.points.map(([x, y]) => {
           let best = pts[0];
           for (const p of pts) if (Math.abs(p[0] - x) < Math.abs(best[0] - x)) best = p;
           return [y, best[1]];
         });",
        json!([]),
    );
    let humps = humps.as_array().unwrap();
    assert_eq!(humps.len(), 3, "{humps:?}");
    for h in humps {
        let (marked, curve) = (h[0].as_f64().unwrap(), h[1].as_f64().unwrap());
        assert!((marked - 5.0).abs() < 1e-6, "{h}");
        assert!((curve - 5.0).abs() < 0.05, "{h}");
    }
    // The link carries the spec.
    let hash = b.run("return location.hash;", json!([]));
    assert!(hash.as_str().unwrap().starts_with("#spec="), "{hash}");
    no_console_errors(&b, "designer");
    shot(&b, "designer-three-humps");
    // The link opens the same spec in a new page.
    let url = b
        .run("return location.href;", json!([]))
        .as_str()
        .unwrap()
        .to_string();
    b.open(&s.url("/check"));
    b.open(&url);
    assert_eq!(designed(&b), "passed");
    let value = b.run("return document.getElementById('spec').value;", json!([]));
    assert!(value.as_str().unwrap().contains("humps = 3"));
    // A band design shows its solver's progress (server-sent events) on the
    // status line while it runs.
    b.run(
        "window._statuses = [];
         // Each text set is a new text node: every one is seen, also several in one task.
         new MutationObserver((records) => records.forEach((r) => r.addedNodes.forEach((n) => window._statuses.push(n.textContent))))
           .observe(document.getElementById('status'), { childList: true });
         const e = document.getElementById('spec'); e.value = arguments[0]; e.dispatchEvent(new Event('input'));",
        json!([std::fs::read_to_string(spec_path("two-hump-ei-band.toml")).unwrap()]),
    );
    assert_eq!(designed(&b), "passed");
    let statuses = b.run("return window._statuses;", json!([]));
    assert!(
        statuses
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t.as_str().unwrap().starts_with("designing… a grid of ")),
        "{statuses}"
    );
}

#[test]
fn a_toml_error_is_marked_at_its_line_and_the_last_design_stays_stale() {
    let Some((b, s)) = start("errors") else {
        return;
    };
    b.open(&s.url("/"));
    assert_eq!(designed(&b), "passed");
    let cert = text_of(&b, "certificate");
    // Line 9 of two-hump-ei.toml is `damping = 0.1`.
    replace_in_editor(&b, "damping = 0.1", "damping = 1.5");
    // The answer to the whole edit, not to a text typed halfway.
    assert_eq!(designed(&b), "error");
    let line = b.run(
        "return document.getElementById('spec-error').dataset.line;",
        json!([]),
    );
    let expected = std::fs::read_to_string(spec_path("two-hump-ei.toml"))
        .unwrap()
        .lines()
        .position(|l| l.starts_with("damping = 0.1"))
        .unwrap()
        + 1;
    assert_eq!(line, json!(expected.to_string()));
    let marked = b.run(
        "return document.querySelector('#gutter .error-line').textContent;",
        json!([]),
    );
    assert_eq!(marked, json!(expected.to_string()));
    let message = text_of(&b, "spec-error");
    assert!(
        message.starts_with(&format!(
            "inshape::spec::out_of_range: spec.toml:{expected}:11: "
        )),
        "{message}"
    );
    // The last good design stays, marked stale.
    assert_eq!(
        b.run("return document.getElementById('stale').hidden;", json!([])),
        json!(false)
    );
    assert_eq!(text_of(&b, "certificate"), cert);
    // A click on the message puts the caret at the error's line and column.
    b.find("#spec-error").click();
    let caret = b.run(
        "const e = document.getElementById('spec'); const before = e.value.slice(0, e.selectionStart).split('\\n');
         return [before.length, before[before.length - 1].length + 1, document.activeElement.id];",
        json!([]),
    );
    assert_eq!(caret, json!([expected, 11, "spec"]));
    no_console_errors(&b, "designer");
    shot(&b, "designer-error");
    // A syntax error: the unclosed `[[mode]` on its line.
    replace_in_editor(&b, "damping = 1.5", "damping = 0.1");
    assert_eq!(designed(&b), "passed");
    b.wait_for(
        "the mark to go",
        "return document.getElementById('spec-error').hidden;",
        LONG,
    );
    replace_in_editor(&b, "[[mode]]", "[[mode]");
    assert_eq!(designed(&b), "error");
    b.wait_for(
        "the syntax error",
        "return document.getElementById('spec-error').textContent.includes('syntax');",
        LONG,
    );
    let mode_line = std::fs::read_to_string(spec_path("two-hump-ei.toml"))
        .unwrap()
        .lines()
        .position(|l| l == "[[mode]]")
        .unwrap()
        + 1;
    let line = b.run(
        "return document.getElementById('spec-error').dataset.line;",
        json!([]),
    );
    assert_eq!(line, json!(mode_line.to_string()));
}

#[test]
fn firmware_tabs_hold_the_command_lines_exact_text() {
    let Some((b, s)) = start("tabs") else { return };
    b.open(&s.url("/"));
    assert_eq!(designed(&b), "passed");
    let spec = spec_path("two-hump-ei.toml");
    for format in [
        "rrf",
        "rrf35",
        "klipper",
        "klipper-fork",
        "c",
        "table",
        "json",
        "toml",
        "csv",
    ] {
        b.find(&format!("#tab-{format}")).click();
        // klipper (mainline) is asked for when its tab is shown.
        b.wait_for(
            "the tab's text",
            &format!("return document.getElementById('output').dataset.format === '{format}';"),
            LONG,
        );
        let shown = text_of(&b, "output");
        let cli = inshape(&["design", spec.to_str().unwrap(), "--format", format]);
        assert_eq!(cli.status.code(), Some(0));
        assert_eq!(shown, stdout(&cli), "{format}");
    }
    // Marlin runs ZV only: the tab says why, as the command line does.
    b.find("#tab-marlin").click();
    assert!(text_of(&b, "output").starts_with("inshape::usage"));
    b.find("#tab-klipper").click();
    shot(&b, "designer-klipper-tab");
    no_console_errors(&b, "designer");
}

/// The page's tune of `files` for `firmware`, `shared` ticked or not
/// (state `tuned`).
fn tune_on_page(
    b: &Browser,
    s: &Served,
    files: &[PathBuf],
    firmware: &str,
    shared: bool,
) -> Duration {
    b.open(&s.url("/tune"));
    b.wait_for(
        "the tuner",
        "return document.readyState === 'complete';",
        LONG,
    );
    // A file input takes several files as paths on lines of their own.
    let paths: Vec<&str> = files.iter().map(|f| f.to_str().unwrap()).collect();
    b.find("#files").send_keys(&paths.join("\n"));
    b.run(
        "document.getElementById('firmware').value = arguments[0];
         document.getElementById('shared').checked = arguments[1];",
        json!([firmware, shared]),
    );
    let started = Instant::now();
    b.find("#run").click();
    b.wait_for(
        "the tune",
        "const s = document.body.dataset.state; return s === 'tuned' || s === 'error' ? s : null;",
        Duration::from_secs(300),
    );
    let elapsed = started.elapsed();
    assert_eq!(
        b.run("return document.body.dataset.state;", json!([])),
        json!("tuned"),
        "{}",
        text_of(b, "error")
    );
    // The progress bar followed the tune's events to its end.
    let progress = b.run(
        "const p = document.getElementById('progress'); return [p.value, Number(p.dataset.events)];",
        json!([]),
    );
    assert_eq!(progress[0].as_f64(), Some(1.0));
    assert!(progress[1].as_u64().unwrap() > 2, "{progress}");
    elapsed
}

/// The recommendation the page shows for the result `view` (`x`, `y`,
/// `shared`; the one result of one axis is its first row).
fn recommended_on_page(b: &Browser, view: &str) -> String {
    b.run(
        "const r = document.querySelector(`#recommendations tr[data-view='${arguments[0]}'] .rec`);
         return r ? r.textContent : null;",
        json!([view]),
    )
    .as_str()
    .unwrap_or_else(|| panic!("no recommendation shown for {view}"))
    .to_string()
}

/// Asserts that the recommendations and every warning are inside the
/// 1366 x 768 window, and that the page lists `expected` warnings.
fn summary_in_view(b: &Browser, expected: usize) {
    let bottom = b.run(
        "return Math.max(document.getElementById('summary').getBoundingClientRect().bottom,
                         document.getElementById('warnings').getBoundingClientRect().bottom);",
        json!([]),
    );
    let height = b.run("return window.innerHeight;", json!([]));
    assert!(
        bottom.as_f64().unwrap() <= height.as_f64().unwrap(),
        "{bottom} > {height}"
    );
    let warnings = b.run(
        "return document.querySelectorAll('#warnings li').length;",
        json!([]),
    );
    assert_eq!(warnings, json!(expected));
}

/// Clicks Pareto point `k` where `chart` (`chart-pareto`, `chart-zoom`)
/// draws it and waits until its lines are shown.
fn click_pareto_point(b: &Browser, chart: &str, k: usize) {
    let at = b.run(
        "const t = document.getElementById(arguments[1]);
         const u = t._figure.u;
         const m = t._figure.built.markers.find(m => m.label === '' );
         const [x, y] = m.points[arguments[0]];
         const r = u.over.getBoundingClientRect();
         return [r.left + u.valToPos(x, 'x'), r.top + u.valToPos(y, 'y')];",
        json!([k, chart]),
    );
    b.click_at(at[0].as_f64().unwrap(), at[1].as_f64().unwrap());
    b.wait_for(
        "the chosen point",
        &format!("return document.getElementById('config').dataset.point === 'pareto:{k}';"),
        LONG,
    );
}

/// Asserts that Klipper fork lines for `axis` hold the impulses of `shaper`
/// (the tune JSON's `shaper` object).
fn lines_hold(config: &str, axis: &str, shaper: &Value) {
    let amplitudes = klipper_list(config, &format!("shaper_a_{axis}:"));
    let times = klipper_list(config, &format!("shaper_t_{axis}:"));
    let impulses = shaper["impulses"].as_array().unwrap();
    assert_eq!(amplitudes.len(), impulses.len(), "{config}");
    for ((a, t), p) in amplitudes.iter().zip(&times).zip(impulses) {
        assert!(
            (a - p["amplitude"].as_f64().unwrap()).abs() < 1e-9,
            "{config}"
        );
        assert!((t - p["time"].as_f64().unwrap()).abs() < 1e-9, "{config}");
    }
}

/// The last Pareto point whose shaper is not the custom pick (so choosing
/// it changes the lines).
fn other_point(result: &Value) -> usize {
    result["pareto"]
        .as_array()
        .unwrap()
        .iter()
        .rposition(|p| p["shaper"] != result["custom"]["shaper"])
        .expect("a point besides the recommendation")
}

/// The numbers after `key:` in Klipper's lines.
fn klipper_list(text: &str, key: &str) -> Vec<f64> {
    text.lines()
        .find_map(|l| l.strip_prefix(key))
        .unwrap_or_else(|| panic!("no {key} in {text}"))
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect()
}

#[test]
fn tuning_the_shipped_recording_and_choosing_a_pareto_point() {
    let Some((b, s)) = start("tune") else { return };
    let file = data_path("raw_data_x_synthetic.csv.gz");
    tune_on_page(&b, &s, std::slice::from_ref(&file), "klipper-fork", false);
    let cli = inshape(&[
        "tune",
        file.to_str().unwrap(),
        "--firmware",
        "klipper-fork",
        "--format",
        "json",
    ]);
    assert_eq!(cli.status.code(), Some(0));
    let expected: Value = serde_json::from_str(&stdout(&cli)).unwrap();
    assert_eq!(
        recommended_on_page(&b, "x"),
        expected["recommended"].as_str().unwrap()
    );
    // The recommendation and every warning are in the 1366 x 768 viewport.
    summary_in_view(&b, expected["warnings"].as_array().unwrap().len());
    // One axis: no choice of result.
    assert_eq!(
        b.run("return document.getElementById('views').hidden;", json!([])),
        json!(true)
    );
    shot(&b, "tuner");
    // Click a Pareto point other than the recommended shaper, on the chart
    // where the chart draws it.
    let k = other_point(&expected);
    let before = text_of(&b, "config");
    click_pareto_point(&b, "chart-pareto", k);
    let config = text_of(&b, "config");
    assert_ne!(config, before);
    // Its lines are that point's shaper, as the tune's JSON has it.
    lines_hold(&config, "x", &expected["pareto"][k]["shaper"]);
    // Its curve is drawn over the spectrum.
    let labels = b.run(
        "return document.getElementById('chart-spectrum')._figure.fig.series.map(s => s.label);",
        json!([]),
    );
    let label = format!("#{}: V(f)", k + 1);
    assert!(
        labels
            .as_array()
            .unwrap()
            .iter()
            .any(|l| l.as_str().unwrap().ends_with(&label)),
        "{labels}"
    );
    shot(&b, "tuner-pareto-point");
    no_console_errors(&b, "tuner");
}

#[test]
fn both_axes_tuned_and_a_pareto_point_of_the_second_chosen() {
    let Some((b, s)) = start("tune-axes") else {
        return;
    };
    let names = [
        "calibration_data_x_synthetic.csv",
        "calibration_data_y_synthetic.csv",
    ];
    let files: Vec<PathBuf> = names.iter().map(|n| data_path(n)).collect();
    tune_on_page(&b, &s, &files, "klipper-fork", true);
    // The command line beside the files: its JSON echoes the names given.
    let cli = command()
        .current_dir(files[0].parent().unwrap())
        .args([
            "tune",
            names[0],
            names[1],
            "--firmware",
            "klipper-fork",
            "--shared",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert_eq!(cli.status.code(), Some(0), "{}", common::stderr(&cli));
    let expected: Value = serde_json::from_str(&stdout(&cli)).unwrap();
    let results = [
        ("x", &expected["axes"]["x"]),
        ("y", &expected["axes"]["y"]),
        ("shared", &expected["shared"]),
    ];
    // Every result's recommendation, and every warning, without scrolling.
    for (view, result) in results {
        assert_eq!(
            recommended_on_page(&b, view),
            result["recommended"].as_str().unwrap(),
            "{view}"
        );
    }
    summary_in_view(&b, expected["warnings"].as_array().unwrap().len());
    // The configuration at first is the command line's one paste.
    assert_eq!(text_of(&b, "config"), expected["config"].as_str().unwrap());
    // One tab per result; the first axis is shown.
    let tabs = b.run(
        "return [...document.querySelectorAll('#views [role=tab]')].map(t => t.dataset.key);",
        json!([]),
    );
    assert_eq!(tabs, json!(["x", "y", "shared"]));
    let shown = |view: &str| {
        b.wait_for(
            "the chosen result",
            &format!("return document.getElementById('view').dataset.view === '{view}';"),
            LONG,
        );
    };
    shown("x");
    // The second axis: its candidates and front, its zoomed front.
    b.find("#tab-y").click();
    shown("y");
    let y = &expected["axes"]["y"];
    let rows = b.run(
        "return [...document.querySelectorAll('#pareto tr')].length - 1;",
        json!([]),
    );
    assert_eq!(rows, json!(y["pareto"].as_array().unwrap().len()));
    let k = other_point(y);
    let before = text_of(&b, "config");
    click_pareto_point(&b, "chart-pareto", k);
    assert_eq!(
        b.run(
            "return document.getElementById('config').dataset.view;",
            json!([])
        ),
        json!("y")
    );
    let config = text_of(&b, "config");
    assert_ne!(config, before);
    lines_hold(&config, "y", &y["pareto"][k]["shaper"]);
    assert!(text_of(&b, "config-for").contains("axis y: Pareto point"));
    shot(&b, "tuner-axes");
    // The zoomed front, where the library draws one, picks points too.
    let zoomed = b.run(
        "return !document.getElementById('zoom-box').hidden;",
        json!([]),
    );
    if zoomed == json!(true) {
        // The lowest-vibration point other than the one just chosen: inside
        // the zoomed range.
        let j = b
            .run(
                "const m = document.getElementById('chart-zoom')._figure.built.markers.find(m => m.label === '');
                 let best = -1;
                 m.points.forEach(([x, y], i) => { if (i !== arguments[0] && (best < 0 || y < m.points[best][1])) best = i; });
                 return best;",
                json!([k]),
            )
            .as_u64()
            .unwrap() as usize;
        click_pareto_point(&b, "chart-zoom", j);
        lines_hold(&text_of(&b, "config"), "y", &y["pareto"][j]["shaper"]);
    }
    // The shared shaper: its measures on each axis.
    b.find("#tab-shared").click();
    shown("shared");
    let per_axis = text_of(&b, "per-axis");
    assert!(
        per_axis.contains("x ") && per_axis.contains("y "),
        "{per_axis}"
    );
    // Back to the whole paste.
    b.find("#paste").click();
    assert_eq!(text_of(&b, "config"), expected["config"].as_str().unwrap());
    no_console_errors(&b, "tuner");
}

#[test]
fn firmware_all_shows_what_each_firmware_gets() {
    let Some((b, s)) = start("tune-all") else {
        return;
    };
    let name = "calibration_data_x_synthetic.csv";
    let file = data_path(name);
    tune_on_page(&b, &s, std::slice::from_ref(&file), "all", false);
    let cli = command()
        .current_dir(file.parent().unwrap())
        .args(["tune", name, "--firmware", "all", "--format", "json"])
        .output()
        .unwrap();
    assert_eq!(cli.status.code(), Some(0), "{}", common::stderr(&cli));
    let expected: Value = serde_json::from_str(&stdout(&cli)).unwrap();
    // One row per firmware, its shaper the binary's.
    let rows = b.run(
        "return [...document.querySelectorAll('#firmwares tr[data-firmware]')]
           .map(r => [r.dataset.firmware, r.querySelector('button').textContent]);",
        json!([]),
    );
    let want: Vec<Value> = expected["recommendations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| json!([r["firmware"], r["candidate"]]))
        .collect();
    assert_eq!(rows, json!(want));
    summary_in_view(&b, expected["warnings"].as_array().unwrap().len());
    // Marlin's shaper, drawn over the spectrum.
    b.find("#firmwares tr[data-firmware=marlin] button").click();
    let marlin = expected["recommendations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["firmware"] == "marlin")
        .unwrap();
    let label = format!("{}: V(f)", marlin["candidate"].as_str().unwrap());
    b.wait_for(
        "marlin's curve",
        &format!(
            "return document.getElementById('chart-spectrum')._figure.fig.series.some(s => s.label === '{label}');"
        ),
        LONG,
    );
    shot(&b, "tuner-all");
    no_console_errors(&b, "tuner");
}

/// Presses Tab until the focused element matches `css` (at most 80 times).
fn tab_to(b: &Browser, css: &str) {
    for _ in 0..80 {
        let here = b.run(
            "return document.activeElement && document.activeElement.matches(arguments[0]);",
            json!([css]),
        );
        if here == json!(true) {
            return;
        }
        b.keys(TAB);
    }
    panic!("Tab never reached {css}");
}

#[test]
fn the_main_controls_work_from_the_keyboard_alone() {
    let Some((b, s)) = start("keyboard") else {
        return;
    };
    b.open(&s.url("/"));
    assert_eq!(designed(&b), "passed");
    // The overlay: arrow down picks the first family.
    let before = drawn(&b);
    tab_to(&b, "#overlay");
    b.keys(DOWN);
    wait_drawn(&b, before);
    b.wait_for(
        "the overlay in the legend",
        "return [...document.querySelectorAll('#legend span')].some(s => s.textContent === 'zv');",
        LONG,
    );
    // The output tabs: arrow right moves to the next tab and shows it.
    tab_to(&b, "[role=tab][aria-selected=true]");
    b.keys(RIGHT);
    b.wait_for(
        "the rrf35 tab",
        "return document.getElementById('output').dataset.format === 'rrf35';",
        LONG,
    );
    assert!(text_of(&b, "output").contains("M593 P\"custom\""));
    // A form control: the humps field, one up.
    let before = drawn(&b);
    b.find("#spec").click();
    tab_to(&b, "input[aria-label=humps]");
    b.keys(UP);
    wait_drawn(&b, before);
    b.wait_for(
        "three humps",
        "return document.getElementById('certificate').textContent.includes('hump 3 ');",
        LONG,
    );
    let text = b.run("return document.getElementById('spec').value;", json!([]));
    assert!(text.as_str().unwrap().contains("humps = 3"));
    // The editor's comments survive the form's edit.
    assert!(text.as_str().unwrap().contains("frequency = 50.0   # Hz"));
    shot(&b, "designer-keyboard");
    // The tuner with both axes: the result tabs by arrow keys, then Tab to a
    // Pareto point's button of the second axis, Enter shows it.
    let files = [
        data_path("calibration_data_x_synthetic.csv"),
        data_path("calibration_data_y_synthetic.csv"),
    ];
    tune_on_page(&b, &s, &files, "klipper-fork", false);
    tab_to(&b, "#views [role=tab][aria-selected=true]");
    b.keys(RIGHT);
    b.wait_for(
        "the second axis",
        "return document.getElementById('view').dataset.view === 'y';",
        LONG,
    );
    tab_to(&b, "button[aria-label='show Pareto point 1']");
    b.keys(ENTER);
    b.wait_for(
        "point 1 of axis y",
        "const c = document.getElementById('config');
         return c.dataset.point === 'pareto:0' && c.dataset.view === 'y';",
        LONG,
    );
    assert!(text_of(&b, "config").contains("shaper_a_y:"));
    shot(&b, "tuner-keyboard");
    no_console_errors(&b, "keyboard");
}

/// Median of `v`.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().next().unwrap_or("?").to_string())
        .unwrap_or_else(|_| "?".into())
}

/// Edit-to-redrawn-curve latency for every shipped spec against the whole
/// CLI process's design time (median of 5 each), with the load average.
#[test]
#[ignore = "a benchmark: run with --ignored --nocapture"]
fn latency_of_every_shipped_spec() {
    let Some((b, s)) = start("latency") else {
        return;
    };
    b.open(&s.url("/"));
    designed(&b);
    println!("| spec | CLI design [ms] | edit to curve [ms] | difference [ms] | of which until the answer [ms] | load |");
    println!("|---|---:|---:|---:|---:|---:|");
    for (path, text) in serve_common_specs() {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let cli: Vec<f64> = (0..5)
            .map(|_| {
                let t = Instant::now();
                let o = inshape(&["design", path.to_str().unwrap(), "--format", "json"]);
                assert_eq!(o.status.code(), Some(0));
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        b.run(
            "const e = document.getElementById('spec'); e.value = arguments[0]; e.dispatchEvent(new Event('input'));",
            json!([text]),
        );
        let (mut page, mut answer) = (Vec::new(), Vec::new());
        for k in 0..6 {
            let before = drawn(&b);
            // A real edit: the reference mode's frequency moves by 0.1 %.
            let edited = nudged(&text, k);
            b.run(
                "const e = document.getElementById('spec'); e.value = arguments[0]; e.dispatchEvent(new Event('input'));",
                json!([edited]),
            );
            wait_drawn(&b, before);
            let ms = b.run(
                "const last = (n) => { const m = performance.getEntriesByName(n); return m[m.length - 1].duration; };
                 return [last('edit-to-curve'), last('edit-to-answer')];",
                json!([]),
            );
            if k > 0 {
                page.push(ms[0].as_f64().unwrap());
                answer.push(ms[1].as_f64().unwrap());
            }
        }
        let (c, p, a) = (median(cli), median(page), median(answer));
        println!(
            "| {name} | {c:.1} | {p:.1} | {:+.1} | {a:.1} | {} |",
            p - c,
            load()
        );
    }
}

/// `text` with its first `frequency = F` (a mode's) made F (1 + 0.001 (k + 1)).
fn nudged(text: &str, k: usize) -> String {
    let mut done = false;
    text.lines()
        .map(|l| {
            let value = l
                .strip_prefix("frequency = ")
                .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok());
            match value {
                Some(f) if !done => {
                    done = true;
                    format!("frequency = {}", f * (1.0 + 0.001 * (k + 1) as f64))
                }
                _ => l.to_string(),
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn serve_common_specs() -> Vec<(PathBuf, String)> {
    let mut specs: Vec<(PathBuf, String)> = std::fs::read_dir(root().join("specs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let t = std::fs::read_to_string(&p).unwrap();
            (p, t)
        })
        .collect();
    specs.sort();
    specs
}

/// A tune through the page against the CLI's whole-process time (median
/// of 3 each), with the load average: the shipped recording for the fork,
/// and both axes' shipped spectra for mainline.
#[test]
#[ignore = "a benchmark: run with --ignored --nocapture"]
fn tune_through_the_page() {
    let Some((b, s)) = start("tune-time") else {
        return;
    };
    println!(
        "| files | firmware | CLI [s] | page [s] | ratio | of which until the answer [s] | load |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|");
    let cases: [(&[&str], &str); 2] = [
        (&["raw_data_x_synthetic.csv.gz"], "klipper-fork"),
        (
            &[
                "calibration_data_x_synthetic.csv",
                "calibration_data_y_synthetic.csv",
            ],
            "klipper",
        ),
    ];
    for (names, firmware) in cases {
        let files: Vec<PathBuf> = names.iter().map(|n| data_path(n)).collect();
        let mut args: Vec<&str> = vec!["tune"];
        args.extend(files.iter().map(|f| f.to_str().unwrap()));
        args.extend(["--firmware", firmware, "--format", "json"]);
        let (mut cli, mut page, mut answer) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..3 {
            let t = Instant::now();
            let o = inshape(&args);
            assert_eq!(o.status.code(), Some(0));
            cli.push(t.elapsed().as_secs_f64());
            tune_on_page(&b, &s, &files, firmware, false);
            let v = b.run(
                "const last = (n) => { const m = performance.getEntriesByName(n); return m[m.length - 1].duration; };
                 return [last('tune-to-result'), last('tune-to-answer')];",
                json!([]),
            );
            page.push(v[0].as_f64().unwrap() / 1e3);
            answer.push(v[1].as_f64().unwrap() / 1e3);
        }
        let (c, p, a) = (median(cli), median(page), median(answer));
        println!(
            "| {} | {firmware} | {c:.2} | {p:.2} | {:.2} | {a:.2} | {} |",
            names.join(" "),
            p / c,
            load()
        );
    }
}
