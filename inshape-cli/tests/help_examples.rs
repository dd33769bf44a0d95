//! Every example in `--help` and in `docs/` runs as written: each `  inshape ...` line of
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
const COMMANDS: [&str; 10] = [
    "design",
    "check",
    "plot",
    "sweep",
    "simulate",
    "tune",
    "list",
    "completions",
    "man",
    "",
];

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::create_dir_all(dir.join("tests")).unwrap();
    std::os::unix::fs::symlink(root().join("tests/data"), dir.join("tests/data")).unwrap();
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
        .envs(common::PLAIN_DIAGNOSTICS)
        .output()
        .expect("sh runs")
}

#[test]
fn every_help_example_runs_as_written() {
    let dir = scratch("help-examples");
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

/// The `$ inshape ...` commands of the docs' code blocks, each with the
/// error code its shown output names (`None`: it shows a success, or no
/// output at all).
fn doc_commands(text: &str) -> Vec<(String, Option<String>, bool)> {
    let mut out: Vec<(String, Option<String>, bool)> = Vec::new();
    let mut in_block = false;
    // Commands before this index belong to earlier blocks: a block of plain
    // text (a C header, say) is no command's output.
    let mut block_start = 0;
    for line in text.lines() {
        if line.starts_with("```") {
            in_block = !in_block;
            block_start = out.len();
            continue;
        }
        if !in_block {
            continue;
        }
        if let Some(cmd) = line.strip_prefix("$ ") {
            out.push((cmd.to_string(), None, false));
        } else if let Some(last) = out[block_start..].last_mut() {
            last.2 = true;
            let code = line.trim();
            if last.1.is_none() && code.starts_with("inshape::") && !code.contains(' ') {
                last.1 = Some(code.to_string());
            }
        }
    }
    out.into_iter()
        .filter(|(cmd, _, _)| cmd.starts_with("inshape "))
        .collect()
}

#[test]
fn every_docs_example_runs_as_written() {
    let dir = scratch("docs-examples");
    let mut ran = 0;
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    for doc in docs {
        let text = std::fs::read_to_string(&doc).unwrap();
        for (line, code, shown) in doc_commands(&text) {
            let o = run_in(&dir, &line);
            let err = String::from_utf8_lossy(&o.stderr);
            let status = o.status.code();
            let name = doc.file_name().unwrap().to_string_lossy();
            assert!(
                matches!(status, Some(0..=2 | 130)),
                "`{line}` ({name}) crashed: {status:?}\n{err}"
            );
            match (&code, shown) {
                (Some(code), _) => assert!(
                    status != Some(0) && err.contains(code.as_str()),
                    "`{line}` ({name}) should fail with {code}: {status:?}\n{err}"
                ),
                // Output shown without an error: it must succeed (a
                // command shown without output may be a failing step).
                (None, true) => {
                    assert_eq!(status, Some(0), "`{line}` ({name}) failed:\n{err}")
                }
                (None, false) => {}
            }
            ran += 1;
        }
    }
    assert!(ran >= 20, "only {ran} docs examples");
}
