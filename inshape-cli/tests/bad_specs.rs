//! The bad-spec corpus: every file in `tests/bad_specs/` is run through the
//! built binary (`inshape design FILE`), which must reject it cleanly.
//!
//! A corpus file's first line is `# expect: LINE: FRAGMENT`: the line the
//! message must name (as `FILE:LINE:` or miette's `[FILE:LINE:COL]`) and a
//! fragment the message must contain. `LINE` is `-` for errors that carry no
//! position yet (the compiler's non-square errors). For every file the binary
//! must exit with status 1 (never 101, a panic, and never hang), print a
//! `help:` hint on stderr and nothing on stdout.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Stdio;

mod common;
use std::time::{Duration, Instant};

/// A case that runs longer than this counts as hung.
const TIMEOUT: Duration = Duration::from_secs(20);

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_specs")
}

fn corpus() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// What a corpus file says its error must look like.
struct Expectation {
    line: Option<usize>,
    fragment: String,
}

fn expectation(text: &str) -> Result<Expectation, String> {
    let first = text.lines().next().unwrap_or_default();
    let rest = first
        .strip_prefix("# expect:")
        .ok_or("the first line is not `# expect: LINE: FRAGMENT`")?;
    let (line, fragment) = rest
        .split_once(':')
        .ok_or("`# expect:` needs `LINE: FRAGMENT`")?;
    let line = match line.trim() {
        "-" => None,
        l => Some(l.parse().map_err(|_| format!("bad line number `{l}`"))?),
    };
    let fragment = fragment.trim().to_string();
    if fragment.is_empty() {
        return Err("empty fragment".into());
    }
    Ok(Expectation { line, fragment })
}

/// What the binary did with one file.
struct Run {
    status: Option<i32>,
    stdout: String,
    stderr: String,
    timed_out: bool,
}

/// Runs `inshape design NAME` inside the corpus directory (so messages name
/// the file exactly as given), killing it after [`TIMEOUT`].
fn run(name: &str) -> Run {
    let mut child = common::command()
        .arg("design")
        .arg(name)
        .current_dir(corpus_dir())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the inshape binary starts");
    let start = Instant::now();
    let mut timed_out = false;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > TIMEOUT {
            timed_out = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut stdout = String::new();
    let mut stderr = String::new();
    if let Some(mut out) = child.stdout.take() {
        let _ = out.read_to_string(&mut stdout);
    }
    if let Some(mut err) = child.stderr.take() {
        let _ = err.read_to_string(&mut stderr);
    }
    Run {
        status: status.code(),
        stdout,
        stderr,
        timed_out,
    }
}

/// Everything wrong with one case (empty when it passes).
fn problems(path: &Path) -> Vec<String> {
    let name = path.file_name().unwrap().to_string_lossy().to_string();
    let text = std::fs::read_to_string(path).unwrap();
    let expect = match expectation(&text) {
        Ok(e) => e,
        Err(e) => return vec![e],
    };
    let run = run(&name);
    let mut out = Vec::new();
    if run.timed_out {
        out.push(format!("did not finish within {TIMEOUT:?}"));
    }
    match run.status {
        Some(1) => {}
        Some(101) => out.push("panicked (exit status 101)".into()),
        other => out.push(format!("exit status {other:?}, expected 1")),
    }
    if run.stderr.contains("panicked") {
        out.push("stderr reports a panic".into());
    }
    if !run.stdout.is_empty() {
        out.push(format!("printed on stdout: {}", run.stdout.trim()));
    }
    if let Some(line) = expect.line {
        let plain = format!("{name}:{line}:");
        let boxed = format!("[{name}:{line}:");
        if !run.stderr.contains(&plain) && !run.stderr.contains(&boxed) {
            out.push(format!("stderr does not name `{plain}`"));
        }
    }
    if !common::unwrapped(&run.stderr).contains(&common::unwrapped(&expect.fragment)) {
        out.push(format!("stderr lacks `{}`", expect.fragment));
    }
    if !run.stderr.contains("help:") {
        out.push("stderr has no `help:` hint".into());
    }
    if !out.is_empty() {
        out.push(format!("stderr was:\n{}", run.stderr));
    }
    out
}

#[test]
fn corpus_has_enough_well_formed_cases() {
    let files = corpus();
    assert!(files.len() >= 40, "only {} bad specs", files.len());
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        if let Err(e) = expectation(&text) {
            panic!("{}: {e}", f.display());
        }
    }
    // Every spec error names a position (file-wide ones name line 1); only
    // the solver's verdict on the spec as a whole (infeasible) has none.
    let unlocated = files
        .iter()
        .filter(|f| {
            expectation(&std::fs::read_to_string(f).unwrap())
                .map(|e| e.line.is_none())
                .unwrap_or(false)
        })
        .count();
    assert!(unlocated <= 1, "{unlocated} cases expect no position");
}

#[test]
fn every_bad_spec_is_rejected_with_a_located_message() {
    let mut failures = Vec::new();
    for path in corpus() {
        let p = problems(&path);
        if !p.is_empty() {
            failures.push(format!("{}:\n  {}", path.display(), p.join("\n  ")));
        }
    }
    assert!(
        failures.is_empty(),
        "{} bad spec(s) not rejected as expected:\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

#[test]
fn unreadable_spec_is_a_usage_error() {
    // A path that does not exist is command-line misuse: status 2, not 1.
    let run = run("no-such-spec.toml");
    assert_eq!(run.status, Some(2), "{}", run.stderr);
    assert!(run.stderr.contains("no-such-spec.toml"), "{}", run.stderr);
    assert!(run.stderr.contains("help:"), "{}", run.stderr);
}
