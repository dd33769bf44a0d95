//! Where results, notes and errors go, and the exit status an error maps to.

use std::io::{IsTerminal, Write};
use std::path::Path;
use std::sync::atomic::{AtomicU8, Ordering};

use miette::{Diagnostic, GraphicalReportHandler, GraphicalTheme};

use inshape::spec::SpecErrorCode;
use inshape::tune::input::InputErrorCode;
use inshape::tune::TuneError;
use inshape::Error;

use super::progress;
use super::{EXIT_FAILED, EXIT_USAGE};

/// Who has written an error on stderr: nobody yet, the command, or the
/// watchdog ending it ([`Output::ending`]). Once one of them has, the other
/// stays silent: a command that stops itself just as the watchdog fires
/// prints one error, not two.
static REPORTER: AtomicU8 = AtomicU8::new(NOBODY);
const NOBODY: u8 = 0;
const COMMAND: u8 = 1;
const WATCHDOG: u8 = 2;

/// Whether `who` may write an error: the first to ask may, and only it.
fn may_report(who: u8) -> bool {
    match REPORTER.compare_exchange(NOBODY, who, Ordering::SeqCst, Ordering::SeqCst) {
        Ok(_) => true,
        Err(first) => first == who,
    }
}

/// Whether a result met its spec (decides whether it may replace a file).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Certified, complete.
    Passed,
    /// Uncertified, or stopped before its end.
    Failed,
}

/// Verbosity, `-o` policy and the rendering of errors.
#[derive(Debug, Clone, Copy)]
pub struct Output {
    quiet: bool,
    verbose: bool,
    /// Whether a failed result may replace an existing `-o` file.
    force: bool,
}

impl Output {
    pub fn new(quiet: bool, verbose: bool, force: bool) -> Self {
        Self {
            quiet,
            verbose,
            force,
        }
    }

    /// A note on stderr, unless quiet.
    pub fn note(&self, message: &str) {
        if !self.quiet {
            progress::clear();
            eprintln!("{message}");
        }
    }

    /// A warning on stderr (shown even when quiet: it qualifies a result).
    pub fn warn(&self, message: &str) {
        progress::clear();
        eprintln!("warning: {message}");
    }

    /// A failure on stderr (always shown).
    pub fn failure(&self, code: &str, message: &str, help: &str) {
        if !may_report(COMMAND) {
            return;
        }
        let diagnostic = miette::MietteDiagnostic::new(message)
            .with_code(code)
            .with_help(help);
        progress::clear();
        eprint!("{}", render(&diagnostic));
    }

    /// Whether details and progress phases are shown.
    pub fn verbose(&self) -> bool {
        self.verbose
    }

    /// A detail on stderr, only when verbose.
    pub fn detail(&self, message: &str) {
        if self.verbose {
            progress::clear();
            eprintln!("{message}");
        }
    }

    /// A result of either verdict: a failed one (uncertified, stopped) is
    /// written like a good one, except that it never replaces an existing
    /// `-o` file unless `--force` is given (the file may hold an earlier good
    /// result).
    pub fn save(&self, text: &str, path: Option<&Path>, verdict: Verdict) -> Result<(), i32> {
        match path {
            Some(p) if verdict == Verdict::Failed && p.exists() && !self.force => {
                self.warn(&format!(
                    "kept the existing {}: this result failed and is not written over it (pass --force to overwrite, or -o another file)",
                    p.display()
                ));
                Ok(())
            }
            _ => self.write(text, path),
        }
    }

    /// A result on stdout (commands without `-o`).
    pub fn print(&self, text: &str) {
        progress::clear();
        let mut stdout = std::io::stdout().lock();
        // A closed pipe (e.g. `| head`) is not an error of ours.
        let _ = stdout.write_all(text.as_bytes());
        let _ = stdout.flush();
    }

    /// Writes a result to `path` (atomically: a temporary file in the same
    /// directory renamed over it, so that a reader never sees half a file)
    /// with a `wrote FILE` note, or to stdout; a write failure is a usage
    /// error. Only [`Output::save`] calls it, so that every `-o` write
    /// passes the refusal to replace a file with a failed result.
    fn write(&self, text: &str, path: Option<&Path>) -> Result<(), i32> {
        let Some(p) = path else {
            self.print(text);
            return Ok(());
        };
        progress::clear();
        write_atomically(p, text).map_err(|e| {
            self.failure(
                "inshape::io::write",
                &format!("cannot write {}: {e}", p.display()),
                "check that the directory exists and is writable",
            );
            EXIT_USAGE
        })?;
        self.note(&format!("wrote {}", p.display()));
        Ok(())
    }

    /// Renders an error on stderr and returns its exit status.
    pub fn error(&self, error: &Error) -> i32 {
        if may_report(COMMAND) {
            self.render_error(error);
        }
        exit_status(error)
    }

    /// The watchdog's [`Output::error`] for the command it ends: rendered
    /// unless the command has written an error already (then it is about to
    /// exit by itself); the exit status either way.
    pub fn ending(&self, error: &Error) -> (bool, i32) {
        let rendered = may_report(WATCHDOG);
        if rendered {
            self.render_error(error);
        }
        (rendered, exit_status(error))
    }

    fn render_error(&self, error: &Error) {
        progress::clear();
        match error {
            // Spec errors point into the file and name no parameters.
            Error::Spec(_) => eprint!("{}", render(error)),
            _ => {
                let help = error.help().map(|h| flags(&h.to_string()));
                let mut diagnostic = miette::MietteDiagnostic::new(flags(&error.to_string()))
                    .with_code(error.code());
                if let Some(help) = help {
                    diagnostic = diagnostic.with_help(help);
                }
                eprint!("{}", render(&diagnostic));
            }
        }
    }
}

/// Writes `text` to `path` through a temporary file in the same directory
/// and a rename. A path that exists and is not a regular file (`/dev/null`,
/// a pipe) is written in place: renaming over it would replace the device.
fn write_atomically(path: &Path, text: &str) -> std::io::Result<()> {
    if path.exists() && !path.is_file() {
        return std::fs::write(path, text);
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    // A temporary file is private (0600); the result keeps the mode of the
    // file it replaces, or gets the usual mode of a new file.
    let permissions = std::fs::metadata(path)
        .map(|m| m.permissions())
        .ok()
        .or_else(new_file_permissions);
    let mut file = tempfile::NamedTempFile::new_in(dir)?;
    file.write_all(text.as_bytes())?;
    file.as_file().sync_all()?;
    if let Some(permissions) = permissions {
        file.as_file().set_permissions(permissions)?;
    }
    file.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// The mode of a new output file: rw-r--r-- on unix; elsewhere the
/// temporary file's own.
fn new_file_permissions() -> Option<std::fs::Permissions> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        Some(std::fs::Permissions::from_mode(0o644))
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// The library's parameters that are command-line flags of the same name.
const FLAGS: [&str; 21] = [
    "axis",
    "compare",
    "kind",
    "ratios",
    "vmax",
    "branch",
    "columns",
    "drift",
    "psd",
    "builtin",
    "damping",
    "dt",
    "fit",
    "format",
    "frequency",
    "humps",
    "limit",
    "limits",
    "stiffness",
    "timeout",
    "shaper",
];

/// The library names parameters in backticks (`` `limit` ``, `` `limit` = 0.05 ``);
/// the command line shows them as its flags (`--limit`, `--limit 0.05`).
pub fn flags(text: &str) -> String {
    let named = FLAGS.iter().map(|&n| (n, n.to_string()));
    // Parameters with an underscore are flags with a dash.
    let dashed = ["sample_rate", "shaper_format", "damping_ratios", "at_ratio"]
        .into_iter()
        .map(|n| (n, n.replace('_', "-")));
    named
        .chain(dashed)
        .fold(text.to_string(), |t, (name, flag)| {
            t.replace(&format!("`{name}` = "), &format!("--{flag} "))
                .replace(&format!("`{name}`"), &format!("--{flag}"))
        })
}

/// The exit status of a library error.
pub fn exit_status(error: &Error) -> i32 {
    match error {
        Error::Usage { .. } => EXIT_USAGE,
        // An option out of range is misuse of the command.
        Error::Tune(TuneError::Option(_)) => EXIT_USAGE,
        Error::Spec(e) if e.code == SpecErrorCode::Unreadable => EXIT_USAGE,
        // Files that cannot be read, or that do not belong together, are
        // misuse of the command; a malformed file is invalid input.
        Error::TuneInput(e)
            if matches!(
                e.code,
                InputErrorCode::Unreadable
                    | InputErrorCode::NoFiles
                    | InputErrorCode::Columns
                    | InputErrorCode::AxisConflict
                    | InputErrorCode::MixedKinds
            ) =>
        {
            EXIT_USAGE
        }
        _ => EXIT_FAILED,
    }
}

/// A diagnostic rendered by miette: in colour only on a terminal and when
/// `NO_COLOR` is unset or empty (no-color.org), wrapped at `COLUMNS`
/// characters when that is a positive number, else at 100.
pub fn render(diagnostic: &dyn Diagnostic) -> String {
    let colour = std::io::stderr().is_terminal()
        && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
    let theme = if colour {
        GraphicalTheme::unicode()
    } else {
        GraphicalTheme::unicode_nocolor()
    };
    let mut text = String::new();
    let handler = GraphicalReportHandler::new_themed(theme).with_width(width());
    if handler.render_report(&mut text, diagnostic).is_err() {
        text = format!("error: {diagnostic}\n");
    }
    text
}

/// The width diagnostics wrap at: `COLUMNS` if it is a positive number, else 100.
fn width() -> usize {
    std::env::var("COLUMNS")
        .ok()
        .and_then(|c| c.trim().parse::<usize>().ok())
        .filter(|&c| c > 0)
        .unwrap_or(100)
}
