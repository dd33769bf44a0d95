//! Tolerance-band specs through the binary: the infeasible exit status and
//! `check --shaper` against band specs.

mod common;

use common::{command, spec_path, temp_dir};

#[test]
fn infeasible_spec_exits_with_status_one_and_the_best_peak() {
    let dir = temp_dir("bands");
    let path = dir.join("wide.toml");
    std::fs::write(
        &path,
        "[[mode]]\nfrequency = 10.0\n\n[[band]]\nratio = [0.2, 2.2]\nlimit = 0.05\n\n[grid]\nmax_duration = 1.0\n",
    )
    .unwrap();
    let out = command().arg("design").arg(&path).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("lowest peak reached"), "{stderr}");
    assert!(stderr.contains("inshape::solve::infeasible"), "{stderr}");
}

#[test]
fn check_holds_a_given_shaper_to_the_bands_without_designing() {
    // `check --shaper` on a band spec needs no design: the I = 0.8 shaper
    // passes its own spec and fails (status 1, naming the band) a spec the
    // band solver finds infeasible.
    let dir = temp_dir("check");
    let spec = spec_path("si-0.8.toml");
    let out = command()
        .args(["design", spec.to_str().unwrap(), "--format", "json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let shaper = dir.join("si.json");
    std::fs::write(&shaper, &out.stdout).unwrap();
    let own = command()
        .args([
            "check",
            spec.to_str().unwrap(),
            "--shaper",
            shaper.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        own.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&own.stderr)
    );
    let wide = dir.join("wide.toml");
    std::fs::write(
        &wide,
        "[[mode]]\nfrequency = 50.0\n\n[[band]]\nratio = [0.2, 2.2]\nlimit = 0.05\n\n[grid]\nmax_duration = 1.0\n",
    )
    .unwrap();
    let other = command()
        .args([
            "check",
            wide.to_str().unwrap(),
            "--shaper",
            shaper.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&other.stderr);
    assert_eq!(other.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("band [0.2, 2.2]"), "{stderr}");
    assert!(!stderr.contains("infeasible"), "{stderr}");
}
