//! Helpers shared by the tests that run the `inshape` binary.
#![allow(dead_code, unused_imports)] // each test file uses its own subset

#[path = "../../../tests/common/eq1.rs"]
mod eq1;
#[path = "../../../tests/common/smoothing.rs"]
mod smoothing;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

pub use eq1::eq1;
pub use smoothing::smoothing;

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

/// The environment the binary runs in under test: diagnostics neither
/// wrapped (a message naming a file under a long checkout path would wrap
/// inside the words a test looks for) nor coloured, whatever the terminal.
pub const PLAIN_DIAGNOSTICS: [(&str, &str); 2] = [("COLUMNS", "100000"), ("NO_COLOR", "1")];

/// The built `inshape` binary, run from the repository root with no stdin
/// and [`PLAIN_DIAGNOSTICS`].
pub fn command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_inshape"));
    c.current_dir(root())
        .stdin(Stdio::null())
        .envs(PLAIN_DIAGNOSTICS);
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

/// A fresh directory under the system's temporary directory, named for
/// `name`, that is removed with everything in it when the guard drops,
/// also when the test fails: a test run leaves nothing behind. It derefs to
/// its path, padded to a deep checkout's length (see [`long`]).
pub fn temp_dir(name: &str) -> TempDir {
    let guard = tempfile::Builder::new()
        .prefix(&format!("inshape-{name}-"))
        .tempdir()
        .expect("the temporary directory is writable");
    let path = long(guard.path().to_path_buf());
    std::fs::create_dir_all(&path).expect("the temporary directory is writable");
    TempDir {
        path,
        _guard: guard,
    }
}

/// A test's scratch directory (see [`temp_dir`]).
pub struct TempDir {
    path: PathBuf,
    _guard: tempfile::TempDir,
}

impl std::ops::Deref for TempDir {
    type Target = Path;

    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

/// A shipped test data file, by name (`raw_data_x_synthetic.csv.gz`).
pub fn data_path(name: &str) -> PathBuf {
    root().join("tests").join("data").join(name)
}

/// Runs the binary with `args` and asserts that its exit status is `code`,
/// showing standard error when it is not.
pub fn run_expect(code: i32, args: &[&str]) -> Output {
    let o = inshape(args);
    assert_eq!(o.status.code(), Some(code), "{}", stderr(&o));
    o
}

/// Standard output parsed as JSON.
pub fn stdout_json(o: &Output) -> serde_json::Value {
    serde_json::from_str(&stdout(o)).unwrap()
}

/// [`run_expect`] with exit status 0: the command succeeds.
pub fn run_ok(args: &[&str]) -> Output {
    run_expect(0, args)
}

/// [`run_expect`] with exit status 1: a certificate or check fails.
pub fn run_failing(args: &[&str]) -> Output {
    run_expect(1, args)
}

/// [`run_expect`] with exit status 2: a usage error.
pub fn run_usage_error(args: &[&str]) -> Output {
    run_expect(2, args)
}

/// A diagnostic with miette's wrapping undone (the `│` gutter, the `×`
/// marker, line breaks): the words joined by single spaces, for matching.
pub fn unwrapped(text: &str) -> String {
    text.replace(['│', '×'], " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// A command line split at whitespace into its arguments
/// (`"list --damping 0.1"`); for arguments without spaces.
pub fn words(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// Table 1's three-hump EI fit at 50 Hz, damping 0.2: a design whose
/// certificate fails the exact spec (add the format and output flags).
pub const EI3_PAPER_FIT: [&str; 9] = [
    "design",
    "--builtin",
    "ei3",
    "--frequency",
    "50",
    "--damping",
    "0.2",
    "--fit",
    "paper",
];

/// `dir` with a folder added that makes it at least 200 characters long: the
/// tests' scratch files sit under a path as long as a deep checkout's, so a
/// test that depends on the length of a path in a message fails everywhere,
/// not only in such a checkout.
fn long(dir: PathBuf) -> PathBuf {
    let pad = 200usize.saturating_sub(dir.as_os_str().len() + 1).max(1);
    dir.join("p".repeat(pad))
}

/// Every `<text>` content of the SVG file at `path` (which must be an SVG
/// document), trimmed.
pub fn svg_texts(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("valid SVG");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect()
}

/// Writes `text` to `path` and gives the path back as text.
pub fn write_file(path: &Path, text: &str) -> String {
    std::fs::write(path, text).unwrap();
    path.to_string_lossy().into_owned()
}
