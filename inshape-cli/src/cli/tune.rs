//! `inshape tune`: accelerometer recordings or spectra to a shaper and its
//! firmware configuration.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};

use inshape::firmware::Axis;
use inshape::tune::input::{read_file, Columns, InputFile};
use inshape::tune::{self, Firmware, PsdChoice, TuneOptions, TuneRequest, TuneStage};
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
    /// Mainline Klipper: its named types and the parameterised mzv(n, t), ei(v_tol) (alias klipper-mainline).
    #[value(alias = "klipper-mainline")]
    Klipper,
    /// The Klipper fork with custom shapers (dmbutyugin/klipper), at most 5 impulses.
    KlipperFork,
    /// RepRapFirmware 3.6 or later (M593 P"custom", one shaper for every axis).
    Rrf,
    /// RepRapFirmware 3.4 and 3.5 (M593 P"custom", H cumulative, T durations; one shaper for every axis).
    Rrf35,
    /// Marlin: M593 runs ZV.
    Marlin,
    /// Every firmware: the table of what each gets, and no configuration lines.
    All,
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
  inshape tune tests/data/calibration_data_x_synthetic.csv tests/data/calibration_data_y_synthetic.csv   # both axes, one section
  inshape tune tests/data/calibration_data_x_synthetic.csv --firmware klipper-fork
  inshape tune tests/data/calibration_data_x_synthetic.csv --firmware rrf
  inshape tune tests/data/calibration_data_x_synthetic.csv --firmware all   # what each firmware gets, no config lines
  inshape tune tests/data/calibration_data_x_synthetic.csv --max-smoothing 0.15
  inshape tune tests/data/calibration_data_x_synthetic.csv --firmware klipper-fork --point 3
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
    /// Klipper raw_data_*.csv recordings (gzip allowed) or resonances_*.csv spectra, of one or both axes.
    #[arg(value_name = "FILE", required = true)]
    pub files: Vec<PathBuf>,
    /// The PSD to score: one accelerometer axis or the sum of all three.
    #[arg(long, value_enum)]
    pub psd: Option<PsdArg>,
    /// The axis of every file, for the config keys (shaper_type_x or _y; default: from the file names, else no config lines).
    #[arg(long, value_enum)]
    pub axis: Option<AxisArg>,
    /// The firmware that runs the result (all: what each firmware gets, no configuration lines).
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
    /// One shaper for both axes, designed for the worst case over their spectra (always so with --firmware rrf).
    #[arg(long)]
    pub shared: bool,
    /// Print the configuration of custom front point K (the table lists the front) instead of the recommendation.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..=50))]
    pub point: Option<u32>,
    /// Largest smoothing offered, mm: the fixed scan stops where it is exceeded, no custom point above it.
    #[arg(long, value_name = "MM", value_parser = args::finite, allow_negative_numbers = true)]
    pub max_smoothing: Option<f64>,
    /// Vibrations a pick should stay below, as a fraction (0.05 = 5 %): above it, fewer vibrations win over the score.
    #[arg(long, value_name = "FRACTION", value_parser = args::finite, allow_negative_numbers = true)]
    pub max_vibrations: Option<f64>,
    /// Square-corner velocity of the smoothing measure, mm/s.
    #[arg(long, value_name = "MM_S", default_value_t = 5.0, value_parser = args::finite,
        allow_negative_numbers = true)]
    pub scv: f64,
    /// Acceleration of the smoothing measure, mm/s².
    #[arg(long, value_name = "MM_S2", default_value_t = 5000.0, value_parser = args::finite,
        allow_negative_numbers = true)]
    pub accel: f64,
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

/// The firmware chosen (`None`: every firmware).
fn firmware_of(f: FirmwareArg) -> Option<Firmware> {
    match f {
        FirmwareArg::Klipper => Some(Firmware::Klipper),
        FirmwareArg::KlipperFork => Some(Firmware::KlipperFork),
        FirmwareArg::Rrf => Some(Firmware::Rrf),
        FirmwareArg::Rrf35 => Some(Firmware::Rrf35),
        FirmwareArg::Marlin => Some(Firmware::Marlin),
        FirmwareArg::All => None,
    }
}

/// The tuning stages on the run's progress bar; the fixed scan is quick:
/// it takes the first tenth of the bar.
fn report(progress: &Progress) {
    let Progress::Tune { stage, fraction } = *progress else {
        return;
    };
    let (message, done) = match stage {
        TuneStage::FixedScan => ("fixed families", 0.05 * fraction),
        TuneStage::Mainline => ("mainline families", 0.05 + 0.1 * fraction),
        TuneStage::Custom => ("custom design", 0.15 + 0.85 * fraction),
    };
    progress::fraction(message, done);
}

/// Reads, tunes, and writes the output text (and the figure, when asked).
fn compute(args: &TuneArgs, out: &Output, budget: &Budget) -> Result<i32, Error> {
    // The global --timeout (default 120 s) bounds tuning like every command.
    let deadline = Instant::now() + budget.remaining();
    let columns: Columns = match &args.columns {
        Some(spec) => spec.parse()?,
        None => Columns::default(),
    };
    let firmware = firmware_of(args.firmware);
    let options = TuneOptions::default()
        .with_drift(args.drift)
        .with_firmware(firmware)
        .with_max_smoothing(args.max_smoothing)
        .with_max_vibrations(args.max_vibrations)
        .with_scv(args.scv)
        .with_accel(args.accel);
    let run = budget.limits().with_deadline(deadline).on_progress(report);
    let request = TuneRequest::new(options)
        .with_psd(args.psd.map(PsdChoice::from))
        .with_axis(args.axis.map(Axis::from))
        .with_shared(args.shared)
        .with_point(args.point.map(|k| k as usize));
    // Reading a long recording can take a while: the spinner says so.
    progress::phase("reading".into());
    let started = Instant::now();
    let files = args
        .files
        .iter()
        .map(|p| read_file(p, &columns))
        .collect::<Result<Vec<_>, _>>()?;
    let rows: usize = files
        .iter()
        .map(|f| match f {
            InputFile::Recording(r) => r.time.len(),
            InputFile::Spectrum(s) => s.frequency_hz.len(),
        })
        .sum();
    out.detail(&format!(
        "reading: {:.3} s, {} file(s), {rows} rows",
        started.elapsed().as_secs_f64(),
        files.len()
    ));
    let tuned = tune::run_files(files, &request, &run)?;
    for line in &tuned.stages {
        out.detail(line);
    }
    for w in &tuned.warnings {
        out.warn(&super::output::flags(w));
    }
    let text = match args.format {
        TuneFormat::Table => tune::render_table(&tuned),
        TuneFormat::Json => tuned.to_json(),
    };
    // A tune has no certificate to fail: its result may replace a file.
    if let Err(code) = out.save(&text, args.output.as_deref(), Verdict::Passed) {
        return Ok(code);
    }
    if let Some(path) = &args.plot {
        let svg = plot::tune_report_figure(&tuned)
            .and_then(|results| plot::render_svg_panels(&results.concat()))?;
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
