//! Every example in `--help` runs as written: each `  inshape ...` line of
//! every command's help is run by `sh` in a scratch directory that sees the
//! repository's `specs/` and `examples/` (the files the examples name), in
//! the order the helps list them (a later example may read an earlier one's
//! `-o` file). Each must exit 0 (or 1 where its comment says `exits 1`);
//! shell completions and the man page are
//! checked for their content.

use std::path::{Path, PathBuf};
use std::process::Command;
mod common;

use common::{inshape, root, stdout};

/// The commands whose help is read, in the order their examples run.
const COMMANDS: [&str; 9] = [
    "design",
    "check",
    "plot",
    "sweep",
    "simulate",
    "list",
    "completions",
    "man",
    "",
];

fn scratch() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("help-examples");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for shared in ["specs", "examples"] {
        std::os::unix::fs::symlink(root().join(shared), dir.join(shared)).unwrap();
    }
    dir
}

/// The example lines of one help text (`inshape ...`, comments kept: `sh`
/// drops them).
fn examples(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Examples:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .map(str::trim)
        .filter(|l| l.starts_with("inshape "))
        .map(String::from)
        .collect()
}

fn run_in(dir: &Path, line: &str) -> std::process::Output {
    let bin = env!("CARGO_BIN_EXE_inshape");
    let script = format!("{bin}{}", line.strip_prefix("inshape").unwrap());
    Command::new("sh")
        .arg("-c")
        .arg(&script)
        .current_dir(dir)
        .output()
        .expect("sh runs")
}

#[test]
fn every_help_example_runs_as_written() {
    let dir = scratch();
    let mut ran = 0;
    for cmd in COMMANDS {
        let args: Vec<&str> = if cmd.is_empty() {
            vec!["--help"]
        } else {
            vec![cmd, "--help"]
        };
        let help = stdout(&inshape(&args));
        let lines = examples(&help);
        assert!(!lines.is_empty(), "`inshape {cmd} --help` has no examples");
        for line in lines {
            let o = run_in(&dir, &line);
            // An example that shows a failure says so.
            let expected = if line.contains("# exits 1") { 1 } else { 0 };
            assert_eq!(
                o.status.code(),
                Some(expected),
                "`{line}` (from `inshape {cmd} --help`) failed:\n{}",
                String::from_utf8_lossy(&o.stderr)
            );
            ran += 1;
        }
    }
    assert!(ran >= 30, "only {ran} examples");
    // What the completion and man examples wrote.
    let bash = std::fs::read_to_string(dir.join("inshape.bash")).unwrap();
    for word in [
        "design",
        "check",
        "sweep",
        "simulate",
        "--timeout",
        "--force",
    ] {
        assert!(bash.contains(word), "bash completions lack {word}");
    }
    let fish = std::fs::read_to_string(dir.join("inshape.fish")).unwrap();
    assert!(fish.contains("complete -c inshape"), "{fish}");
    let man = std::fs::read_to_string(dir.join("inshape.1")).unwrap();
    assert!(
        man.starts_with(".ie") || man.contains(".TH inshape"),
        "{man}"
    );
    for word in ["design", "completions", "timeout"] {
        assert!(man.contains(word), "the man page lacks {word}");
    }
}

#[test]
fn completions_refuse_unknown_shells() {
    let o = inshape(&["completions", "cmd.exe"]);
    assert_eq!(o.status.code(), Some(2));
}
