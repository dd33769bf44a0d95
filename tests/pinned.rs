//! Pinned designs: every shipped spec (`specs/*.toml`) designed and compared
//! with the outcome recorded in `tests/data/pinned/<spec>.json`, so a change
//! that moves a design fails here until it is recorded on purpose.
//!
//! The exact path (Newton, Levenberg-Marquardt, band-seeded Newton) must
//! reproduce times (in reference periods) and amplitudes to 1e-12; the band
//! path (the conic solver's shaper, polished off the grid on `step` grids)
//! must keep its impulse count, with times and amplitudes within 1e-6
//! (interior-point iterates differ in the last digits between builds, and
//! the polish stops once a step promises less than 1e-8 of the duration or
//! its trust region on the times is below 1e-6 periods).
//! Failures are pinned too: their error code.
//!
//! Regenerate after an intended change (and commit the JSON with it):
//! `INSHAPE_UPDATE_PINNED=1 cargo test --release --test pinned`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use inshape::{spec, Design, Error};

#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct Pinned {
    /// `Design::method` as in the JSON output, or `error`.
    method: String,
    /// Certificate verdict (designs only).
    passed: bool,
    /// Error code (failures, including an uncertified design).
    code: Option<String>,
    /// Impulse times, reference periods.
    times: Vec<f64>,
    /// Impulse amplitudes.
    amplitudes: Vec<f64>,
}

impl Pinned {
    fn of(design: &Design, code: Option<&str>) -> Self {
        let periods = design.shaper_in_periods();
        Self {
            method: design.method.as_str().into(),
            passed: design.certificate.passed,
            code: code.map(Into::into),
            times: periods.times(),
            amplitudes: periods.amplitudes(),
        }
    }

    fn outcome(result: Result<Design, Error>) -> Self {
        match result {
            Ok(d) if d.certificate.passed => Self::of(&d, None),
            Ok(d) => Self::of(&d, Some("inshape::certify::failed")),
            Err(e) => Self {
                method: "error".into(),
                passed: false,
                code: Some(e.code().into()),
                times: Vec::new(),
                amplitudes: Vec::new(),
            },
        }
    }
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shipped_specs() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("specs"))
        .expect("specs/ exists")
        .map(|e| e.expect("readable directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

fn compare(name: &str, actual: &Pinned, pinned: &Pinned) {
    assert_eq!(
        (
            &actual.method,
            actual.passed,
            &actual.code,
            actual.times.len()
        ),
        (
            &pinned.method,
            pinned.passed,
            &pinned.code,
            pinned.times.len()
        ),
        "{name}: outcome changed"
    );
    let tol = if actual.method == "conic" {
        1e-6
    } else {
        1e-12
    };
    let pairs = actual.times.iter().zip(&pinned.times);
    for (a, p) in pairs.chain(actual.amplitudes.iter().zip(&pinned.amplitudes)) {
        assert!(
            approx::abs_diff_eq!(*a, *p, epsilon = tol),
            "{name}: {a} vs pinned {p} (tolerance {tol:e})\n{actual:?}"
        );
    }
}

#[test]
fn shipped_specs_design_as_recorded() {
    let update = std::env::var_os("INSHAPE_UPDATE_PINNED").is_some();
    let dir = root().join("tests/data/pinned");
    let specs = shipped_specs();
    assert!(specs.len() >= 20, "only {} shipped specs", specs.len());
    for path in specs {
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .expect("UTF-8 name");
        let spec = spec::load(&path).unwrap_or_else(|e| panic!("{stem}: {e}"));
        let actual = Pinned::outcome(inshape::design(&spec));
        let file = dir.join(format!("{stem}.json"));
        if update {
            let text = serde_json::to_string_pretty(&actual).expect("serialisable") + "\n";
            std::fs::write(&file, text).expect("write the pinned design");
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap_or_else(|e| {
            panic!(
                "{}: {e}; record it with INSHAPE_UPDATE_PINNED=1",
                file.display()
            )
        });
        let pinned: Pinned = serde_json::from_str(&text).expect("pinned JSON");
        compare(stem, &actual, &pinned);
    }
}
