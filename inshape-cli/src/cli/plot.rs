//! `inshape plot`: sensitivity curves, s-plane zeros, vector diagrams and step
//! responses as SVG.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use inshape::plot::{self, BandContext, DesignPlot, DesignPlotKind};

use super::args;
use super::budget::Budget;
use super::output::{Output, Verdict};
use super::progress;
use super::source::{self, SourceArgs};
use super::EXIT_OK;

/// What to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlotKind {
    /// V against normalised frequency, with limit, bands, humps and zeros (figures 2, 3, 5).
    Sensitivity,
    /// Zero locations near the mode in the s-plane (figure 6).
    Splane,
    /// Vector diagram of the impulses at the model frequency (figure 4).
    Vector,
    /// Shaped step response of the model mode.
    Response,
}

impl From<PlotKind> for DesignPlotKind {
    fn from(k: PlotKind) -> Self {
        match k {
            PlotKind::Sensitivity => DesignPlotKind::Sensitivity,
            PlotKind::Splane => DesignPlotKind::Splane,
            PlotKind::Vector => DesignPlotKind::Vector,
            PlotKind::Response => DesignPlotKind::Response,
        }
    }
}

/// A comma-separated list of numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Floats(pub Vec<f64>);

/// An interval `A:B`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval(pub f64, pub f64);

fn floats(s: &str) -> Result<Floats, String> {
    args::list(s).map(Floats)
}

fn interval(s: &str) -> Result<Interval, String> {
    args::interval(s).map(|(a, b)| Interval(a, b))
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:
  inshape plot specs/two-hump-ei.toml -o ei2.svg
  inshape plot --builtin ei2 --frequency 48.6 --damping 0.05 -o ei2-hz.svg
  inshape plot specs/damping-band.toml -o damping-band.svg
  inshape plot --builtin ei2 --compare zvdd,ei -o compare.svg
  inshape plot --builtin ei2 --frequency 50 --damping 0.1 --compare rrf:ei2 -o rrf.svg
  inshape plot --builtin ei --frequency 50 --damping 0.1 --compare klipper:ei,klipper:mzv -o klipper.svg
  inshape plot --builtin ei3 --damping 0.1 --damping-ratios 0,0.1,0.2 -o damping.svg
  inshape plot --builtin ei2 --kind vector -o vectors.svg
  inshape plot --builtin ei3 --damping 0.1 --kind splane --compare ei2 -o zeros.svg
  inshape plot --builtin ei2 --frequency 50 --kind response --compare zv -o step.svg

With a known frequency (a spec, or --frequency for a built-in), sensitivity
and s-plane plots are drawn in Hz with the ratio to the model frequency as the
top axis, and the response plot's time axis is in seconds (--normalised keeps
ratios and periods); without one, frequencies are ratios and times periods.
Shaded boxes are the spec's bands, their damping range written on them; a
band over a damping range adds the curves at its lowest and highest damping. The step
response is that of one damped mode w^2 / (s^2 + 2 zeta w s + w^2), simulated
exactly by inshape::sim.")]
pub struct PlotArgs {
    #[command(flatten)]
    pub source: SourceArgs,
    /// The SVG file to write.
    #[arg(short, long, value_name = "FILE.svg")]
    pub output: PathBuf,
    /// What to draw.
    #[arg(long, value_enum, default_value = "sensitivity")]
    pub kind: PlotKind,
    /// Built-ins to draw alongside, at the same frequency and damping (e.g.
    /// zvdd,ei), or firmware built-ins as that firmware defines them
    /// (klipper:zv, klipper:mzv, klipper:zvd, klipper:ei, klipper:2hump_ei,
    /// klipper:3hump_ei, rrf:zvd, rrf:zvdd, rrf:zvddd, rrf:mzv, rrf:ei2,
    /// rrf:ei3, marlin:zv; `inshape list` shows them).
    #[arg(long, value_name = "NAME,NAME", value_delimiter = ',')]
    pub compare: Vec<String>,
    /// Plant damping ratios to evaluate each shaper at (default: the design's).
    #[arg(long, value_name = "Z,Z,...", value_parser = floats)]
    pub damping_ratios: Option<Floats>,
    /// Normalised frequency range of a sensitivity plot, or the zero search range of an s-plane plot.
    #[arg(long, value_name = "A:B", value_parser = interval)]
    pub ratios: Option<Interval>,
    /// Largest V shown on a sensitivity plot (a fraction, e.g. 0.2).
    #[arg(long, value_name = "V", value_parser = args::finite,
        allow_negative_numbers = true)]
    pub vmax: Option<f64>,
    /// Frequency ratio of a vector diagram (default 1: the model frequency).
    #[arg(long, value_name = "R", default_value_t = 1.0, value_parser = args::finite,
        allow_negative_numbers = true)]
    pub at_ratio: f64,
    /// Draw frequencies as ratios to the model frequency (and times in
    /// periods) even when the frequency is known.
    #[arg(long)]
    pub normalised: bool,
}

pub fn run(args: &PlotArgs, out: &Output, budget: &Budget) -> i32 {
    let sourced = args.source.design(budget.options(out), Some(1.0));
    let (primary, uncertified) = match source::shown(sourced.result) {
        Ok(shown) => shown,
        Err(e) => return out.error(&e),
    };
    let known = args.source.spec.is_some() || args.source.frequency.is_some();
    let request = DesignPlot {
        kind: args.kind.into(),
        damping_ratios: args.damping_ratios.as_ref().map(|f| f.0.clone()),
        ratios: args.ratios.map(|Interval(a, b)| (a, b)),
        vmax: args.vmax,
        at_ratio: args.at_ratio,
        in_hertz: known && !args.normalised,
    };
    let limit = args
        .source
        .limit
        .or(primary.certificate.curve.first().map(|c| c.limit));
    let others = match request
        .validate(args.compare.len())
        .and_then(|()| plot::compared(&args.compare, &primary, limit))
    {
        Ok(o) => o,
        Err(e) => return out.error(&e),
    };
    for d in others.iter().filter(|d| !d.certificate.passed) {
        out.warn(&format!(
            "the compared `{}` fails its own certificate",
            d.name
        ));
    }
    let bands = sourced
        .spec
        .as_ref()
        .map_or_else(Vec::new, BandContext::of_spec);
    progress::phase("drawing the figure".into());
    let drawn = plot::design_figure(&request, &primary, &others, &bands)
        .and_then(|fig| Ok(plot::render_svg(&fig)?));
    let svg = match drawn {
        Ok(s) => s,
        Err(e) => return out.error(&e),
    };
    let verdict = if uncertified.is_some() {
        Verdict::Failed
    } else {
        Verdict::Passed
    };
    if let Err(code) = out.save(&svg, Some(&args.output), verdict) {
        return code;
    }
    match uncertified {
        // The plot shows the shaper, but it does not meet its spec.
        Some(e) => out.error(&e),
        None => EXIT_OK,
    }
}
