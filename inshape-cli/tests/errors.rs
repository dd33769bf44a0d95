//! `docs/errors.md` lists exactly the codes the library and the command line
//! produce: every error variant's code (one value of each, built here), and
//! every code the CLI writes itself (its string literals), against the codes
//! in the page's tables.

mod common;

use std::collections::BTreeSet;

use inshape::builtin::FamilyError;
use inshape::export::{ExportError, Format};
use inshape::plot::PlotError;
use inshape::shaper::ImportError;
use inshape::shaper::ShaperError;
use inshape::sim::SimError;
use inshape::solve::SolveError;
use inshape::spec::SpecErrorCode;
use inshape::CompileError;
use inshape::Error;

/// One value of every library error variant.
fn library_codes() -> BTreeSet<String> {
    let solve = [
        SolveError::NotConverged {
            best_residual: 1.0,
            seeds_tried: 1,
        },
        SolveError::EndOfFamily {
            ends_at: 0.17,
            target_damping: 0.2,
            seeds_tried: 1,
            best_residual: 1.0,
        },
        SolveError::NoAcceptableSolution {
            seeds_tried: 1,
            solutions_found: 1,
            reason: String::new(),
        },
        SolveError::TimedOut { seeds_tried: 0 },
        SolveError::Cancelled { seeds_tried: 0 },
        SolveError::Infeasible {
            max_duration: 1.0,
            best_peak: 2.0,
            best_value: 0.1,
        },
        SolveError::LimitTooSmall {
            limit: 1e-9,
            smallest: 1e-6,
        },
        SolveError::ConicFailed {
            status: String::new(),
            points: 1,
        },
    ];
    let mut errors: Vec<Error> = solve.into_iter().map(Error::from).collect();
    errors.extend([
        Error::from(CompileError::Unsupported(String::new())),
        Error::from(CompileError::NotSquare {
            unknowns: 1,
            equations: 2,
            hint: String::new(),
        }),
        Error::from(FamilyError::NoHumps),
        Error::from(ShaperError::Empty),
        Error::from(ImportError::Json(String::new())),
        Error::from(ImportError::NotRead(Format::Table)),
        Error::from(ExportError::UnknownFormat(String::new())),
        Error::from(ExportError::NotWritten(Format::Klipper)),
        Error::from(ExportError::Firmware {
            firmware: "rrf",
            reason: String::new(),
        }),
        Error::from(ExportError::Serialize {
            format: "toml",
            reason: String::new(),
        }),
        Error::from(SimError::NoModes),
        Error::from(PlotError::Empty(String::new())),
        Error::Usage {
            message: String::new(),
            help: String::new(),
        },
    ]);
    let mut codes: BTreeSet<String> = errors.iter().map(|e| e.code().to_string()).collect();
    codes.extend(SpecErrorCode::ALL.iter().map(|c| c.as_str().to_string()));
    // A design that fails its certificate (`Error::NotCertified`) carries a
    // whole design; its code is fixed in `Error::code`.
    codes.insert("inshape::certify::failed".into());
    // Tune: every input code, and the orchestrator's own (a wrapped
    // measurement error has the fixed code of `TuneError::code`).
    use inshape::tune::input::InputErrorCode;
    for c in InputErrorCode::ALL {
        codes.insert(c.as_str().to_string());
    }
    use inshape::tune::TuneError;
    for e in [
        TuneError::Option(String::new()),
        TuneError::Cancelled,
        TuneError::TimedOut,
        TuneError::NoSolution(String::new()),
    ] {
        codes.insert(e.code().to_string());
    }
    codes.insert("inshape::tune::spectrum".into());
    codes
}

/// Every `"inshape::..."` literal in the command line's and the web
/// server's sources.
fn cli_codes() -> BTreeSet<String> {
    let mut codes = BTreeSet::new();
    let dirs = ["inshape-cli/src/cli", "inshape-serve/src"].map(|d| common::root().join(d));
    let files = dirs
        .iter()
        .flat_map(|d| std::fs::read_dir(d).expect("a source directory"));
    for entry in files {
        let text = std::fs::read_to_string(entry.expect("entry").path()).expect("source");
        for piece in text.split("\"inshape::").skip(1) {
            let code: String = piece
                .chars()
                .take_while(|c| c.is_ascii_lowercase() || *c == '_' || *c == ':')
                .collect();
            if piece[code.len()..].starts_with('"') {
                codes.insert(format!("inshape::{code}"));
            }
        }
    }
    codes
}

/// The codes in the first column of the page's tables.
fn documented_codes() -> BTreeSet<String> {
    let page = std::fs::read_to_string(common::root().join("docs/errors.md")).expect("page");
    page.lines()
        .filter_map(|l| l.strip_prefix("| `inshape::"))
        .map(|rest| format!("inshape::{}", &rest[..rest.find('`').expect("closing `")]))
        .collect()
}

#[test]
fn docs_errors_lists_every_code_and_nothing_else() {
    let produced: BTreeSet<String> = library_codes().union(&cli_codes()).cloned().collect();
    let documented = documented_codes();
    let missing: Vec<&String> = produced.difference(&documented).collect();
    let stale: Vec<&String> = documented.difference(&produced).collect();
    assert!(
        missing.is_empty(),
        "codes not in docs/errors.md: {missing:?}"
    );
    assert!(
        stale.is_empty(),
        "docs/errors.md lists unknown codes: {stale:?}"
    );
    assert!(produced.len() >= 30, "{produced:?}");
}
