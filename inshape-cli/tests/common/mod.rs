//! Helpers shared by the tests that run the `inshape` binary.
#![allow(dead_code, unused_imports)] // each test file uses its own subset

#[path = "../../../tests/common/eq1.rs"]
mod eq1;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

pub use eq1::eq1;

/// The repository root (where `specs/` and `docs/` live).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("inshape-cli sits inside the repository")
        .to_path_buf()
}

/// A shipped spec file, by name (`two-hump-ei.toml`).
pub fn spec_path(name: &str) -> PathBuf {
    root().join("specs").join(name)
}

/// The built `inshape` binary, run from the repository root with no stdin.
pub fn command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_inshape"));
    c.current_dir(root()).stdin(Stdio::null());
    c
}

/// Runs the binary with `args` from the repository root.
pub fn inshape(args: &[&str]) -> Output {
    command().args(args).output().expect("the binary runs")
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh directory under the system's temporary directory, unique to this
/// process and `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("inshape-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the temporary directory is writable");
    dir
}

/// A shipped test data file, by name (`raw_data_x_synthetic.csv.gz`).
pub fn data_path(name: &str) -> PathBuf {
    root().join("tests").join("data").join(name)
}
