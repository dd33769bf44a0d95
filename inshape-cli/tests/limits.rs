//! The hostile cases of the "honest limits" batch, run through the binary:
//! time-outs, work bounds, certificates that must not pass, injected names,
//! located errors, safe `-o` writes.

use std::path::PathBuf;
mod common;

use common::{inshape, stderr, stdout};

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("limits");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write(name: &str, text: &str) -> String {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// stderr with miette's wrapping undone (`│` gutters, line breaks).
fn err_text(o: &std::process::Output) -> String {
    stderr(o)
        .replace(['│', '×'], " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// The `FILE:LINE:COL` of the message and the `[FILE:LINE:COL]` of miette's
/// source frame.
fn locations(err: &str, file: &str) -> (String, String) {
    let message = err
        .split(&format!("{file}:"))
        .nth(1)
        .and_then(|rest| rest.split(':').take(2).collect::<Vec<_>>().join(":").into())
        .unwrap_or_default();
    let frame = err
        .split(&format!("[{file}:"))
        .nth(1)
        .and_then(|rest| rest.split(']').next())
        .unwrap_or_default()
        .to_string();
    (message, frame)
}

#[test]
fn error_columns_count_characters_with_a_bom_and_non_ascii_text() {
    // `5` is the 8th character an editor shows on the line (the BOM is not shown).
    let bom = write("bom.toml", "\u{feff}name = 5\n[[mode]]\nfrequency = 5.0\n");
    // `=` after three two-byte letters: character 14, byte 17.
    let accents = write(
        "accents.toml",
        "name = \"ééé\" = 1\n[[mode]]\nfrequency = 5.0\n",
    );
    for (path, expected) in [(bom, "1:8"), (accents, "1:14")] {
        let o = inshape(&["design", &path]);
        assert_eq!(o.status.code(), Some(1));
        let file = path.clone();
        let (message, frame) = locations(&stderr(&o), &file);
        assert_eq!(message, expected, "{}", stderr(&o));
        assert_eq!(frame, expected, "{}", stderr(&o));
    }
    // A BOM does not change what a valid spec means.
    let plain = "[[mode]]\nfrequency = 40.0\n[curve]\nhumps = 2\nlimit = 0.05\n";
    let with_bom = write("bom-ok.toml", &format!("\u{feff}{plain}"));
    let without = write("plain-ok.toml", plain);
    let a = inshape(&["design", &with_bom, "--format", "csv"]);
    let b = inshape(&["design", &without, "--format", "csv"]);
    assert_eq!(a.status.code(), Some(0), "{}", stderr(&a));
    assert_eq!(stdout(&a), stdout(&b));
}

#[test]
fn check_holds_a_shaper_to_the_spec_amplitude_rule() {
    // 1, 0.5, -0.5 at 0, T/2, T: R = 1 - 0.5 - 0.5 = 0 at the mode, so the ZV
    // spec's pinned residual is met, but its amplitudes are not positive.
    let shaper = write(
        "negative.json",
        r#"{"impulses": [{"time": 0.0, "amplitude": 1.0}, {"time": 0.01, "amplitude": 0.5}, {"time": 0.02, "amplitude": -0.5}]}"#,
    );
    let positive = write(
        "zv.toml",
        "[[mode]]\nfrequency = 50.0\n[curve]\nderivatives = 0\n",
    );
    let o = inshape(&["check", &positive, "--shaper", &shaper]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("amplitudes    positive: VIOLATED"),
        "{}",
        stdout(&o)
    );
    assert!(
        err_text(&o).contains("outside the amplitude rule"),
        "{}",
        stderr(&o)
    );
    let free = write(
        "zv-free.toml",
        "[[mode]]\nfrequency = 50.0\n[curve]\nderivatives = 0\n[shaper]\namplitudes = \"free\"\n",
    );
    let o = inshape(&["check", &free, "--shaper", &shaper, "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(json["rules"][0]["rule"], "amplitudes");
    assert_eq!(json["rules"][0]["passed"], true);
}

#[test]
fn limits_below_1e_6_are_refused_on_every_path() {
    let spec = write(
        "tiny-limit.toml",
        "[[mode]]\nfrequency = 5.0\n[curve]\nhumps = 2\nlimit = 1e-300\n",
    );
    let band = write(
        "tiny-band.toml",
        "[[mode]]\nfrequency = 5.0\n[[band]]\nratio = [0.9, 1.1]\nlimit = 1e-10\n",
    );
    for args in [
        &[
            "design",
            "--builtin",
            "ei2",
            "--frequency",
            "5",
            "--limit",
            "1e-300",
        ][..],
        &[
            "design",
            "--builtin",
            "ei2",
            "--frequency",
            "5",
            "--limit",
            "1e-300",
            "--damping",
            "0.1",
        ],
        &[
            "sweep",
            "--builtin",
            "ei2",
            "--damping",
            "0:0.1:0.05",
            "--limit",
            "1e-7",
        ],
        &["design", &spec],
        &["check", &spec],
        &["design", &band],
        &["check", &band],
    ] {
        let o = inshape(args);
        let err = err_text(&o);
        assert!(matches!(o.status.code(), Some(1 | 2)), "{args:?}: {err}");
        assert!(stdout(&o).is_empty(), "{args:?}: {}", stdout(&o));
        assert!(err.contains("1e-6"), "{args:?}: {err}");
        // Numbers as people write them, not 300 zeros.
        assert!(!err.contains("0.0000000"), "{args:?}: {err}");
    }
}
