//! `inshape check`: the certificate of a spec's own design, or of a shaper
//! from elsewhere held to the same region.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use inshape::certify::Certificate;
use inshape::export;
use inshape::firmware::read_firmware_shaper;
use inshape::shaper::ShaperFormat;
use inshape::spec::Spec;
use inshape::{DesignOptions, Error};

use super::output::Output;
use super::{EXIT_FAILED, EXIT_OK, EXIT_USAGE};

/// Output formats of `check`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CheckFormat {
    /// The certificate as text.
    Table,
    /// The certificate object (plus `duration` in seconds and `frequency`).
    Json,
}

/// Formats of a `--shaper` file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShaperFormatArg {
    /// Decided from the text.
    Auto,
    /// `{"impulses": [{"time", "amplitude"}, ...]}` or a design's JSON.
    Json,
    /// `time,amplitude` rows.
    Csv,
    /// Klipper fork `shaper_a_x`/`shaper_t_x` (config or SET_INPUT_SHAPER).
    Klipper,
    /// RepRapFirmware 3.6+ `M593 P"custom" H<amplitudes> T<delays>`.
    Rrf,
    /// RepRapFirmware 3.4/3.5 `M593 P"custom" H<cumulative> T<durations>`.
    Rrf35,
}

impl From<ShaperFormatArg> for ShaperFormat {
    fn from(f: ShaperFormatArg) -> Self {
        match f {
            ShaperFormatArg::Auto => ShaperFormat::Auto,
            ShaperFormatArg::Json => ShaperFormat::Json,
            ShaperFormatArg::Csv => ShaperFormat::Csv,
            ShaperFormatArg::Klipper => ShaperFormat::Klipper,
            ShaperFormatArg::Rrf => ShaperFormat::Rrf,
            ShaperFormatArg::Rrf35 => ShaperFormat::Rrf35,
        }
    }
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:
  inshape check specs/two-hump-ei.toml
  inshape check specs/two-hump-ei.toml --format json
  inshape design specs/two-hump-ei.toml --format json -o ei2.json
  inshape check specs/two-hump-ei.toml --shaper ei2.json
  inshape design specs/two-hump-ei.toml --format klipper -o printer.cfg
  inshape check specs/two-hump-ei.toml --shaper printer.cfg      # Klipper fork lines
  inshape design specs/two-hump-ei.toml --format rrf -o shaper.g
  inshape check specs/two-hump-ei.toml --shaper shaper.g         # M593 P\"custom\" line

A shaper given with --shaper (JSON, CSV `time,amplitude`, Klipper fork
`shaper_a_x`/`shaper_t_x` lines, an M593 line: RepRapFirmware custom or named
such as `M593 P\"zvd\" F40 S0.1`, Marlin's `M593 X F40 D0.1`; times in
seconds) is held to the region of the
spec's own exact design: V <= limit between its outermost designed zeros, every
pinned residual <= 1e-9, every band. Amplitudes that do not sum to 1 are
normalised, with a warning.

Exit status: 0 the spec is met; 1 it is not (or the spec or shaper is invalid);
2 usage error or unreadable file.")]
pub struct CheckArgs {
    /// The spec file (TOML, see docs/spec.md).
    pub spec: PathBuf,
    /// Check this shaper instead of the spec's own design: JSON, CSV
    /// (`time,amplitude`), Klipper fork lines (`shaper_a_x`, `shaper_t_x`) or an
    /// `M593` line (RepRapFirmware custom or named, Marlin ZV); times in seconds.
    #[arg(long, value_name = "FILE")]
    pub shaper: Option<PathBuf>,
    /// The --shaper file's format (default: decided from its text; an `M593
    /// P"custom"` line that reads both ways needs rrf or rrf35).
    #[arg(long, value_enum, default_value = "auto", requires = "shaper")]
    pub shaper_format: ShaperFormatArg,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: CheckFormat,
    /// Give up designing after SECONDS (default 120).
    #[arg(long, value_name = "SECONDS")]
    pub timeout: Option<f64>,
}

fn options(args: &CheckArgs) -> Result<DesignOptions, Error> {
    DesignOptions::with_timeout_seconds(args.timeout)
}

/// The certificate of the file's shaper against the spec, or the exit status.
fn check_file(
    spec: &Spec,
    path: &PathBuf,
    format: ShaperFormatArg,
    options: DesignOptions,
    out: &Output,
) -> Result<Certificate, i32> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        out.failure(
            "inshape::io::read",
            &format!("cannot read {}: {e}", path.display()),
            "check the path of the --shaper file",
        );
        EXIT_USAGE
    })?;
    let imported = read_firmware_shaper(&text, format.into()).map_err(|e| {
        out.failure(e.code(), &format!("{}: {e}", path.display()), e.help());
        EXIT_FAILED
    })?;
    out.note(&format!("{}: read as {}", path.display(), imported.read_as));
    if imported.was_normalised() {
        out.warn(&format!(
            "the amplitudes in {} sum to {}, not 1; checking them divided by their sum",
            path.display(),
            imported.given_sum
        ));
    }
    inshape::certify_shaper(spec, &imported.shaper, &options).map_err(|e| out.error(&e))
}

pub fn run(args: &CheckArgs, out: &Output) -> i32 {
    let spec = match options(args).and_then(|o| Ok((o, inshape::spec::load(&args.spec)?))) {
        Ok(s) => s,
        Err(e) => return out.error(&e),
    };
    let (options, spec) = spec;
    let f0 = spec.reference().frequency;
    let certificate = match &args.shaper {
        Some(path) => match check_file(&spec, path, args.shaper_format, options, out) {
            Ok(c) => c,
            Err(code) => return code,
        },
        None => match inshape::design_with(&spec, &options) {
            Ok(d) => d.certificate,
            Err(Error::NotCertified(d)) => d.certificate,
            Err(e) => return out.error(&e),
        },
    };
    let text = match args.format {
        CheckFormat::Table => export::certificate_table(&certificate, f0),
        CheckFormat::Json => export::certificate_json(&certificate, f0),
    };
    if let Err(code) = out.result(&text, None) {
        return code;
    }
    if certificate.passed {
        EXIT_OK
    } else {
        out.failure(
            "inshape::certify::failed",
            &format!(
                "the shaper fails the spec (max excess {:.3e}): {}",
                certificate.max_excess,
                certificate.failures.join("; ")
            ),
            "the certificate above lists every check; do not use the shaper where the spec matters",
        );
        EXIT_FAILED
    }
}
