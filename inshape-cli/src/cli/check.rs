//! `inshape check`: the certificate of a spec's own design, or of a shaper
//! from elsewhere held to the same region.

use std::path::PathBuf;

use clap::builder::PossibleValue;
use clap::{Args, ValueEnum};

use inshape::certify::Certificate;
use inshape::export::{self, Format};
use inshape::firmware::read_firmware_shaper;
use inshape::shaper::Shaper;
use inshape::spec::Spec;
use inshape::RunOptions;

use super::budget::Budget;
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

/// `--shaper-format`: `auto` (`None`: decided from the file's name or
/// text), or one of the library's [`Format`]s that [`Format::reads`], under
/// the library's names and reading summaries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShaperFormatArg(pub Option<Format>);

/// How many formats read.
const READ_COUNT: usize = {
    let (mut i, mut n) = (0, 0);
    while i < Format::ALL.len() {
        n += Format::ALL[i].reads() as usize;
        i += 1;
    }
    n
};

/// `auto`, then every format that reads, in the library's order.
const SHAPER_FORMATS: [ShaperFormatArg; READ_COUNT + 1] = {
    let mut out = [ShaperFormatArg(None); READ_COUNT + 1];
    let (mut i, mut k) = (0, 1);
    while i < Format::ALL.len() {
        if Format::ALL[i].reads() {
            out[k] = ShaperFormatArg(Some(Format::ALL[i]));
            k += 1;
        }
        i += 1;
    }
    out
};

impl ValueEnum for ShaperFormatArg {
    fn value_variants<'a>() -> &'a [Self] {
        &SHAPER_FORMATS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(match self.0 {
            None => PossibleValue::new("auto").help("Decided from the text"),
            Some(f) => {
                let value =
                    PossibleValue::new(f.as_str()).help(f.read_summary().unwrap_or_default());
                if f == Format::Klipper {
                    value.alias(Format::KLIPPER_ALIAS)
                } else {
                    value
                }
            }
        })
    }
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:
  inshape check specs/two-hump-ei.toml
  inshape check specs/two-hump-ei.toml --format json
  inshape design specs/two-hump-ei.toml --format json -o ei2.json
  inshape check specs/two-hump-ei.toml --shaper ei2.json
  inshape check specs/three-hump-ei.toml --shaper examples/data/firmware.json   # {\"impulses\": [{\"time\": 0.0, \"amplitude\": ...}, ...]}
  inshape design specs/two-hump-ei.toml --format klipper-fork -o printer.cfg
  inshape check specs/two-hump-ei.toml --shaper printer.cfg      # Klipper fork lines
  inshape design specs/two-hump-ei.toml --format klipper -o mainline.cfg
  inshape check specs/two-hump-ei.toml --shaper mainline.cfg     # exits 1: mainline's 2hump_ei fit misses the zero at 50 Hz
  inshape design specs/two-hump-ei.toml --format rrf -o shaper.g
  inshape check specs/two-hump-ei.toml --shaper shaper.g         # exits 1: M593's 7 decimals put V 1e-6 above the limit
  inshape check specs/two-hump-ei.toml --shaper ei2.json --shaper shaper.json --format json

A shaper given with --shaper (JSON, CSV `time,amplitude`, Klipper fork
`shaper_a_x`/`shaper_t_x` lines, mainline Klipper `shaper_type_x: ei`,
`shaper_freq_x: 48.6`, `damping_ratio_x: 0.1` lines, an M593 line:
RepRapFirmware custom or named such as `M593 P\"zvd\" F40 S0.1`, Marlin's
`M593 X F40 D0.1`; times in seconds) is held to the region of the
spec's own exact design: V <= limit between its outermost designed zeros, every
pinned residual <= 1e-9, every band. Amplitudes that do not sum to 1 are
normalised, with a warning. With several --shaper files the spec's design is
solved once and the shapers are certified in parallel; the certificates come
in the order given (table: one per file under a `== FILE` line; json: an
array), and the check passes only if every shaper passes.

Exit status: 0 the spec is met; 1 it is not (or the spec or shaper is invalid);
2 usage error or unreadable file.")]
pub struct CheckArgs {
    /// The spec file (TOML, see docs/spec.md).
    pub spec: PathBuf,
    /// Check this shaper instead of the spec's own design: JSON, CSV
    /// (`time,amplitude`), Klipper fork lines (`shaper_a_x`, `shaper_t_x`),
    /// mainline Klipper lines (`shaper_type_x`, `shaper_freq_x`,
    /// `damping_ratio_x`) or an `M593` line (RepRapFirmware custom or named,
    /// Marlin ZV); times in seconds; repeat for several.
    #[arg(long, value_name = "FILE")]
    pub shaper: Vec<PathBuf>,
    /// The --shaper files' format (default: a .json or .csv name, else decided
    /// from the text; an `M593 P"custom"` line that reads both ways needs rrf
    /// or rrf35).
    #[arg(long, value_enum, default_value = "auto")]
    pub shaper_format: ShaperFormatArg,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: CheckFormat,
}

/// The shaper of a `--shaper` file (normalised, with a warning), or the exit status.
fn read_shaper(path: &PathBuf, format: ShaperFormatArg, out: &Output) -> Result<Shaper, i32> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        out.failure(
            "inshape::io::read",
            &format!("cannot read {}: {e}", path.display()),
            "check the path of the --shaper file",
        );
        EXIT_USAGE
    })?;
    let format = Format::of_shaper_file(format.0, &path.display().to_string());
    let imported = read_firmware_shaper(&text, format).map_err(|e| {
        out.failure(
            e.code(),
            &format!("{}: {e}", path.display()),
            &e.help_text(),
        );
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
    Ok(imported.shaper)
}

/// The certificates of the files' shapers against the spec (one batch), or
/// the exit status.
fn check_files(
    spec: &Spec,
    paths: &[PathBuf],
    format: ShaperFormatArg,
    options: RunOptions,
    out: &Output,
) -> Result<Vec<Certificate>, i32> {
    let shapers = paths
        .iter()
        .map(|p| read_shaper(p, format, out))
        .collect::<Result<Vec<Shaper>, i32>>()?;
    inshape::certify_shapers(spec, &shapers, &options).map_err(|e| out.error(&e))
}

pub fn run(args: &CheckArgs, out: &Output, budget: &Budget) -> i32 {
    let spec = match inshape::spec::load(&args.spec) {
        Ok(s) => s,
        Err(e) => return out.error(&e.into()),
    };
    let options = budget.options(out);
    let f0 = spec.reference().frequency;
    let certificates = if args.shaper.is_empty() {
        match inshape::design_with(&spec, &options) {
            Ok(d) => vec![d.certificate],
            Err(e) => return out.error(&e),
        }
    } else {
        match check_files(&spec, &args.shaper, args.shaper_format, options, out) {
            Ok(c) => c,
            Err(code) => return code,
        }
    };
    let text = match args.format {
        CheckFormat::Table => {
            // The spec's own design has no file name.
            let names = args
                .shaper
                .iter()
                .map(|p| p.display().to_string())
                .chain(std::iter::repeat(String::new()));
            let named: Vec<(String, Certificate)> =
                names.zip(certificates.iter().cloned()).collect();
            export::certificates_table(&named, f0)
        }
        CheckFormat::Json => export::certificates_json(&certificates, f0),
    };
    out.print(&text);
    let failed: Vec<(usize, &Certificate)> = certificates
        .iter()
        .enumerate()
        .filter(|(_, c)| !c.passed)
        .collect();
    if failed.is_empty() {
        return EXIT_OK;
    }
    for (k, certificate) in failed {
        let which = match args.shaper.get(k) {
            Some(p) if args.shaper.len() > 1 => format!("{}: ", p.display()),
            _ => String::new(),
        };
        out.failure(
            "inshape::certify::failed",
            &format!(
                "{which}the shaper fails the spec (max excess {:.3e}): {}",
                certificate.max_excess,
                certificate.failures.join("; ")
            ),
            "the certificate above lists every check; do not use the shaper where the spec matters",
        );
    }
    EXIT_FAILED
}
