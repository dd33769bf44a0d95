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
