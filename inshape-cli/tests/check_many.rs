//! `inshape check` with several `--shaper` files: one certificate per file,
//! in the order given, each the one a single-file check prints.

mod common;

use common::{inshape, stderr, stdout, temp_dir, write_file};

#[test]
fn several_shapers_are_checked_in_order() {
    // The spec's own design, and the same stretched by 3 % (which fails).
    let o = inshape(&["design", "specs/two-hump-ei.toml", "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let design: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let stretched = {
        let mut d = design.clone();
        for imp in d["impulses"].as_array_mut().unwrap() {
            let t = imp["time"].as_f64().unwrap();
            imp["time"] = serde_json::json!(t * 1.03);
        }
        d
    };
    let dir = temp_dir("check-many");
    let good = write_file(&dir.join("good.json"), &design.to_string());
    let bad = write_file(&dir.join("bad.json"), &stretched.to_string());
    let spec = "specs/two-hump-ei.toml";
    let single = |file: &str| {
        let o = inshape(&["check", spec, "--shaper", file, "--format", "json"]);
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let o = inshape(&[
        "check", spec, "--shaper", &good, "--shaper", &bad, "--shaper", &good, "--format", "json",
    ]);
    assert_eq!(o.status.code(), Some(1), "one shaper fails: {}", stderr(&o));
    let many: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let many = many.as_array().expect("an array of certificates");
    assert_eq!(many, &vec![single(&good), single(&bad), single(&good)]);
    assert_eq!(many[0]["passed"], true);
    assert_eq!(many[1]["passed"], false);
    // The failure names the file.
    assert!(
        stderr(&o).contains("bad.json: the shaper fails"),
        "{}",
        stderr(&o)
    );

    let o = inshape(&["check", spec, "--shaper", &good, "--shaper", &good]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    assert_eq!(text.matches("certificate: PASSED").count(), 2, "{text}");
    assert_eq!(text.matches("== ").count(), 2, "{text}");
}
