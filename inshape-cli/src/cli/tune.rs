//! `inshape tune`: accelerometer recordings or spectra to a shaper and its
//! firmware configuration.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};

use inshape::firmware::Axis;
use inshape::tune::input::Columns;
use inshape::tune::{self, Firmware, PsdChoice, TuneOptions, TuneStage};
use inshape::{plot, Error, Progress};

use super::args;
use super::budget::Budget;
use super::output::{Output, Verdict};
use super::progress;
use super::{EXIT_OK, EXIT_USAGE};

/// The PSD that is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PsdArg {
    X,
    Y,
    Z,
    Xyz,
}

/// The axis the configuration is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AxisArg {
    X,
    Y,
}

/// The firmware that runs the result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FirmwareArg {
    /// Mainline Klipper: the fixed families.
    Klipper,
    /// A Klipper fork with custom shapers (dmbutyugin/klipper).
    KlipperFork,
    /// RepRapFirmware 3.6 or later (M593 P"custom").
    Rrf,
    /// Marlin: the fixed families.
    Marlin,
}

/// Output formats of `tune`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TuneFormat {
    /// Peaks, candidates, recommendation and configuration lines.
    Table,
    /// One JSON object (the contract of docs/tune.md).
    Json,
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:
  inshape tune tests/data/raw_data_x_synthetic.csv.gz
  inshape tune tests/data/calibration_data_x_synthetic.csv --firmware klipper-fork
  inshape tune tests/data/raw_data_x_synthetic.csv.gz --format json -o tune.json
  inshape tune tests/data/calibration_data_x_synthetic.csv --plot tune.svg
  inshape tune tests/data/calibration_data_x_synthetic.csv --columns freq=freq,psd=psd_x --axis x

--plot draws two panels: the spectrum in Hz (the single axes lighter) with the
identified peaks, each candidate's vibration ratio V(f) on the right axis and
the spectrum after the recommended shaper (V psd); below, remaining vibrations
against smoothing for the custom Pareto front and the fixed families, the
recommendation highlighted.

Exit status: 0 tuned (warnings on stderr); 1 a malformed file or a failed tune;
2 usage error, an unreadable file or files that do not belong together.")]
pub struct TuneArgs {
    /// Klipper raw_data_*.csv recordings (gzip allowed) or resonances_*.csv spectra, one axis.
    #[arg(value_name = "FILE", required = true)]
    pub files: Vec<PathBuf>,
    /// The PSD to score: one accelerometer axis or the sum of all three.
    #[arg(long, value_enum)]
    pub psd: Option<PsdArg>,
    /// The axis the configuration is for (default: from the file names).
    #[arg(long, value_enum)]
    pub axis: Option<AxisArg>,
    /// The firmware that runs the result.
    #[arg(long, value_enum, default_value = "klipper")]
    pub firmware: FirmwareArg,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: TuneFormat,
    /// Write the result to FILE instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Frequency drift the custom shaper is robust to, as a fraction (0 to 0.2).
    #[arg(long, value_name = "FRACTION", default_value_t = 0.03, value_parser = args::finite,
        allow_negative_numbers = true)]
    pub drift: f64,
    /// Columns of another tool's CSV: time=1,accel=2 or freq=1,psd=2 (positions or header names).
    #[arg(long, value_name = "SPEC")]
    pub columns: Option<String>,
    /// Draw the spectrum, the shapers and the Pareto front to FILE.svg.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
}

impl From<PsdArg> for PsdChoice {
    fn from(p: PsdArg) -> Self {
        match p {
            PsdArg::X => PsdChoice::X,
            PsdArg::Y => PsdChoice::Y,
            PsdArg::Z => PsdChoice::Z,
            PsdArg::Xyz => PsdChoice::Xyz,
        }
    }
}

impl From<AxisArg> for Axis {
    fn from(a: AxisArg) -> Self {
        match a {
            AxisArg::X => Axis::X,
            AxisArg::Y => Axis::Y,
        }
    }
}

impl From<FirmwareArg> for Firmware {
    fn from(f: FirmwareArg) -> Self {
        match f {
            FirmwareArg::Klipper => Firmware::Klipper,
            FirmwareArg::KlipperFork => Firmware::KlipperFork,
            FirmwareArg::Rrf => Firmware::Rrf,
            FirmwareArg::Marlin => Firmware::Marlin,
        }
    }
}

/// The tuning stages on the run's progress bar; the fixed scan is quick:
/// it takes the first tenth of the bar.
fn report(progress: &Progress) {
    let Progress::Tune { stage, fraction } = *progress else {
        return;
    };
    let (message, done) = match stage {
        TuneStage::FixedScan => ("fixed families", 0.1 * fraction),
        TuneStage::Custom => ("custom design", 0.1 + 0.9 * fraction),
    };
    progress::fraction(message, done);
}

/// Reads, tunes, and returns the output text (and the figure, when asked).
fn compute(args: &TuneArgs, out: &Output, budget: &Budget) -> Result<i32, Error> {
    // The global --timeout (default 120 s) bounds tuning like every command.
    let deadline = Instant::now() + budget.remaining();
    let columns: Columns = match &args.columns {
        Some(spec) => spec.parse()?,
        None => Columns::default(),
    };
    // Reading a long recording can take a while: the spinner says so.
    progress::phase("reading".into());
    let measured = tune::load(
        &args.files,
        args.psd.map(PsdChoice::from),
        args.axis.map(Axis::from),
        &columns,
    )?;
    let firmware = Firmware::from(args.firmware);
    let axis = measured.axis.unwrap_or_default();
    let options = TuneOptions::default()
        .with_drift(args.drift)
        .with_firmware(firmware)
        .with_axis(axis);
    let run = budget.limits().with_deadline(deadline).on_progress(report);
    let mut result = tune::tune(&measured.datasets, measured.peaks.clone(), &options, &run)?;
    // Reading and peak warnings first, as they happened.
    let mut warnings: Vec<String> = measured
        .warnings
        .iter()
        .map(|w| super::output::flags(&w.message))
        .collect();
    warnings.append(&mut result.warnings);
    result.warnings = warnings;
    for w in &result.warnings {
        out.warn(w);
    }
    let text = match args.format {
        TuneFormat::Table => tune::render_table(&result, firmware, axis),
        TuneFormat::Json => result.to_json(),
    };
    // A tune has no certificate to fail: its result may replace a file.
    if let Err(code) = out.save(&text, args.output.as_deref(), Verdict::Passed) {
        return Ok(code);
    }
    if let Some(path) = &args.plot {
        let svg =
            plot::tune_figure(&result, &measured).and_then(|f| plot::render_svg_panels(&f))?;
        if let Err(code) = out.save(&svg, Some(path), Verdict::Passed) {
            return Ok(code);
        }
    }
    Ok(EXIT_OK)
}

pub fn run(args: &TuneArgs, out: &Output, budget: &Budget) -> i32 {
    let status = compute(args, out, budget);
    match status {
        Ok(code) => code,
        Err(e) => {
            let code = out.error(&e);
            if code == EXIT_USAGE {
                out.note("see `inshape tune --help`");
            }
            code
        }
    }
}
