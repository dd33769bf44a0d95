//! `inshape design`: a spec file or a built-in, in any output format.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use inshape::builtin::{self, Family};
use inshape::export::{self, Format};
use inshape::{families, Design, Error};

use super::output::Output;
use super::source::SourceArgs;
use super::{EXIT_OK, EXIT_USAGE};

/// Output formats of `design`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// Impulses and the certificate, for people.
    Table,
    /// One JSON object (the fixed contract of docs/cli.md).
    Json,
    /// The JSON object as TOML.
    Toml,
    /// `time,amplitude` rows, seconds.
    Csv,
    /// RepRapFirmware 3.6+ `M593 P"custom"` command.
    Rrf,
    /// `[input_shaper]` lines for a Klipper fork with custom shapers.
    Klipper,
    /// Self-contained C header.
    C,
}

impl From<FormatArg> for Format {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Table => Format::Table,
            FormatArg::Json => Format::Json,
            FormatArg::Toml => Format::Toml,
            FormatArg::Csv => Format::Csv,
            FormatArg::Rrf => Format::Rrf,
            FormatArg::Klipper => Format::Klipper,
            FormatArg::C => Format::C,
        }
    }
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:
  inshape design specs/two-hump-ei.toml
  inshape design specs/two-hump-ei.toml --format json -o shaper.json
  inshape design specs/two-hump-ei.toml --format rrf        # RepRapFirmware 3.6+ M593 line
  inshape design specs/two-hump-ei.toml --format klipper    # [input_shaper] custom shaper
  inshape design --builtin ei2 --frequency 50 --damping 0.1 --format c -o ei2.h
  inshape design --builtin ei --humps 4 --frequency 40 --limit 0.03
  inshape design --builtin ei3 --frequency 50 --damping 0.1 --fit paper

Exit status: 0 certified shaper; 1 invalid spec, unsolved, timed out or failed
certificate (the shaper is still printed for inspection); 2 usage error.")]
pub struct DesignArgs {
    #[command(flatten)]
    pub source: SourceArgs,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
    /// Write the result to FILE instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Writes `design` in the chosen format; a format the shaper does not fit is
/// a usage error.
fn emit(design: &Design, args: &DesignArgs, out: &Output) -> Result<(), i32> {
    match export::render(design, Format::from(args.format)) {
        Ok(text) => out.result(&text, args.output.as_deref()),
        Err(e) => Err(out.error(&Error::Usage {
            message: e.to_string(),
            help: e.help_text(),
        })),
    }
}

/// For `--fit paper`: Table 1's printed amplitudes do not sum to 1; say by
/// how much, since the output is normalised.
fn fit_note(args: &DesignArgs) -> Option<String> {
    let request = args.source.request(None).ok()??;
    let Family::Ei(humps) = builtin::resolve(&request).ok()? else {
        return None;
    };
    request.fit?;
    let fit = families::paper_fit(humps, request.damping).ok()?;
    Some(format!(
        "Table 1's amplitudes sum to {:.5} at damping {}; the shaper is normalised to unit sum",
        fit.raw_sum, request.damping
    ))
}

/// Largest impulse magnitude a physical command comfortably takes.
const LARGE_AMPLITUDE: f64 = 10.0;

/// Certified but impractical: huge alternating amplitudes (what unbounded
/// `amplitudes = "free"` gives on a grid) amplify command noise and saturate
/// actuators.
fn amplitude_warning(design: &Design) -> Option<String> {
    let largest = design
        .shaper
        .amplitudes()
        .iter()
        .fold(0.0_f64, |m, a| m.max(a.abs()));
    (largest > LARGE_AMPLITUDE).then(|| {
        format!(
            "impulse amplitudes reach {largest:.3e}: the shaper meets its spec but scales the command by that much; bound them with [shaper] amplitudes = {{ min = -0.5, max = 1.5 }} or use \"positive\""
        )
    })
}

pub fn run(args: &DesignArgs, out: &Output) -> i32 {
    match args.source.design(None).result {
        Ok(design) => {
            if let Some(r) = &design.report {
                out.detail(&format!(
                    "solver {}: {}",
                    r.method.as_str(),
                    export::report_line(r)
                ));
            }
            if let Some(note) = fit_note(args) {
                out.note(&note);
            }
            if let Some(warning) = amplitude_warning(&design) {
                out.warn(&warning);
            }
            match emit(&design, args, out) {
                Ok(()) => EXIT_OK,
                Err(code) => code,
            }
        }
        Err(Error::NotCertified(design)) => {
            // Shown for inspection, with the failure on stderr and status 1.
            let _ = emit(&design, args, out);
            if let Some(note) = fit_note(args) {
                out.note(&note);
            }
            out.error(&Error::NotCertified(design))
        }
        Err(e) => {
            let code = out.error(&e);
            if code == EXIT_USAGE {
                out.note("see `inshape design --help`");
            }
            code
        }
    }
}
