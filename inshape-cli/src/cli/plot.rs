//! `inshape plot`: sensitivity curves, s-plane zeros, vector diagrams and step
//! responses as SVG.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use inshape::builtin::{self, BuiltinRequest, Family};
use inshape::plot::{self, BandContext, Figure, PlotShaper, SensitivityMarks, SensitivityRange};
use inshape::{Design, Error};

use super::args;
use super::budget::Budget;
use super::output::{Output, Verdict};
use super::progress;
use super::source::{self, SourceArgs};
use super::EXIT_OK;

/// Highest normalised frequency an s-plane plot searches for zeros (the
/// search costs a few Newton runs per 0.04 of range and shaper).
const MAX_SPLANE_RATIO: f64 = 50.0;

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

fn usage(message: String, help: &str) -> Error {
    Error::Usage {
        message,
        help: help.into(),
    }
}

/// The built-ins of `--compare` at the primary design's frequency and damping.
fn compared(args: &PlotArgs, primary: &Design) -> Result<Vec<Design>, Error> {
    let limit = args
        .source
        .limit
        .or(primary.certificate.curve.first().map(|c| c.limit));
    args.compare
        .iter()
        .filter(|n| !n.trim().is_empty())
        .map(|name| {
            if name.contains(':') {
                // A firmware's own definition, drawn for what it is.
                return match inshape::firmware::firmware_design(
                    name,
                    primary.frequency,
                    primary.damping,
                ) {
                    Err(Error::NotCertified(d)) => Ok(*d),
                    other => other,
                };
            }
            let family: Family = name.trim().parse()?;
            let mut req =
                BuiltinRequest::new(family, primary.frequency).with_damping(primary.damping);
            if matches!(family, Family::Ei(_)) {
                req.limit = limit;
            }
            match builtin::builtin(&req) {
                Ok(d) => Ok(d),
                // A compared shaper is drawn for what it is.
                Err(Error::NotCertified(d)) => Ok(*d),
                Err(e) => Err(e),
            }
        })
        .collect()
}

fn validate(args: &PlotArgs, dampings: &[f64]) -> Result<(), Error> {
    if let Some(z) = dampings.iter().find(|z| !(0.0..1.0).contains(*z)) {
        return Err(usage(
            format!("--damping-ratios: {z} is outside [0, 1)"),
            "give damping ratios such as 0,0.05,0.1",
        ));
    }
    if let Some(v) = args.vmax {
        if !(v.is_finite() && v > 0.0 && v <= 10.0) {
            return Err(usage(
                format!("--vmax {v} is outside (0, 10]"),
                "give e.g. --vmax 0.2",
            ));
        }
    }
    if !(args.at_ratio.is_finite() && args.at_ratio > 0.0) {
        return Err(usage(
            format!("--at-ratio {} is not a positive ratio", args.at_ratio),
            "give e.g. --at-ratio 0.8",
        ));
    }
    let not_for = |flag: &str, kinds: &str| {
        usage(
            format!("{flag} does not apply to --kind {:?}", args.kind).to_lowercase(),
            kinds,
        )
    };
    match args.kind {
        PlotKind::Vector if !args.compare.is_empty() => {
            Err(not_for("--compare", "a vector diagram shows one shaper"))
        }
        PlotKind::Vector if dampings.len() > 1 => Err(not_for(
            "several --damping-ratios",
            "a vector diagram is drawn at one damping",
        )),
        k if k != PlotKind::Sensitivity && args.vmax.is_some() => {
            Err(not_for("--vmax", "--vmax is for --kind sensitivity"))
        }
        k if k != PlotKind::Vector && args.at_ratio != 1.0 => {
            Err(not_for("--at-ratio", "--at-ratio is for --kind vector"))
        }
        PlotKind::Vector | PlotKind::Response if args.ratios.is_some() => Err(not_for(
            "--ratios",
            "--ratios is for --kind sensitivity and splane",
        )),
        PlotKind::Splane
            if args
                .ratios
                .is_some_and(|Interval(a, b)| a < 0.0 || b > MAX_SPLANE_RATIO) =>
        {
            Err(usage(
                format!(
                    "--ratios of an s-plane plot must lie in [0, {MAX_SPLANE_RATIO}]: the zeros are searched from a grid of starts across the range"
                ),
                "give e.g. --ratios 0.3:3 (zeros near the mode), or draw V against frequency with --kind sensitivity",
            ))
        }
        _ => Ok(()),
    }
}

/// The figure of the chosen kind.
fn figure(
    args: &PlotArgs,
    primary: &Design,
    others: &[Design],
    bands: &[BandContext],
) -> Result<Figure, Error> {
    let known = args.source.spec.is_some() || args.source.frequency.is_some();
    let hertz = (known && !args.normalised).then_some(primary.frequency);
    let dampings = args
        .damping_ratios
        .as_ref()
        .map_or_else(|| vec![primary.damping], |f| f.0.clone());
    let many = dampings.len() > 1;
    let shapers: Vec<PlotShaper> = std::iter::once(primary)
        .chain(others)
        .flat_map(|d| {
            let dampings = &dampings;
            dampings.iter().map(move |&z| {
                let label = if many {
                    format!("{}, \u{3b6} = {z}", d.name)
                } else {
                    d.name.clone()
                };
                PlotShaper::new(label, d.shaper_in_periods(), z)
            })
        })
        .collect();
    Ok(match args.kind {
        PlotKind::Sensitivity => plot::sensitivity_figure(
            &shapers,
            &SensitivityMarks::from_certificate(&primary.certificate, bands),
            &SensitivityRange {
                ratio: args.ratios.map(|Interval(a, b)| (a, b)),
                vibration_max: args.vmax,
                frequency_hz: hertz,
            },
        ),
        PlotKind::Splane => {
            // Zeros do not depend on the plant: one entry per shaper.
            let distinct: Vec<PlotShaper> = std::iter::once(primary)
                .chain(others)
                .map(|d| PlotShaper::new(d.name.clone(), d.shaper_in_periods(), d.damping))
                .collect();
            let range = args.ratios.map_or((0.05, 2.5), |Interval(a, b)| (a, b));
            plot::splane_figure(&distinct, &dampings, range, hertz)
        }
        PlotKind::Vector => {
            let mut fig = plot::vector_figure(&shapers[0], args.at_ratio);
            if let Some(f0) = hertz {
                fig.title = format!("{} ({} Hz)", fig.title, f0 * args.at_ratio);
            }
            fig
        }
        PlotKind::Response => plot::response_figure(&shapers, hertz.map(|f0| 1.0 / f0))?,
    })
}

pub fn run(args: &PlotArgs, out: &Output, budget: &Budget) -> i32 {
    let sourced = args.source.design(budget.options(out), Some(1.0));
    let (primary, uncertified) = match source::shown(sourced.result) {
        Ok(shown) => shown,
        Err(e) => return out.error(&e),
    };
    let dampings = args
        .damping_ratios
        .as_ref()
        .map_or_else(|| vec![primary.damping], |f| f.0.clone());
    let others = match validate(args, &dampings).and_then(|()| compared(args, &primary)) {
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
    let drawn = figure(args, &primary, &others, &bands).and_then(|mut fig| {
        if args.kind != PlotKind::Vector {
            fig.title = format!(
                "{}: {} (\u{3b6} = {})",
                fig.title, primary.name, primary.damping
            );
        }
        Ok(plot::render_svg(&fig)?)
    });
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
