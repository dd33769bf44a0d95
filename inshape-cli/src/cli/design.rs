//! `inshape design`: a spec file or a built-in, in any output format.

use std::path::PathBuf;

use clap::builder::PossibleValue;
use clap::{Args, ValueEnum};

use inshape::builtin::{self, Family};
use inshape::export::{self, Format};
use inshape::firmware::klipper as mainline;
use inshape::firmware::Axis;
use inshape::spec::Spec;
use inshape::{sampled, Design, Error, RunOptions};

use super::args;
use super::budget::Budget;
use super::output::{Output, Verdict};
use super::source::{self, SourceArgs};
use super::{EXIT_OK, EXIT_USAGE};

/// `--format` of `design`: every one of the library's [`Format`]s, under the
/// library's names and summaries (`klipper`, alias `klipper-mainline`,
/// compares the design with mainline Klipper's fixed families: the command's
/// own, not a rendering of the design alone).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FormatArg(pub Format);

/// Every `--format` value, in the library's order.
const FORMATS: [FormatArg; Format::ALL.len()] = {
    let mut out = [FormatArg(Format::Table); Format::ALL.len()];
    let mut i = 0;
    while i < out.len() {
        out[i] = FormatArg(Format::ALL[i]);
        i += 1;
    }
    out
};

impl ValueEnum for FormatArg {
    fn value_variants<'a>() -> &'a [Self] {
        &FORMATS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        let value = PossibleValue::new(self.0.as_str()).help(self.0.summary());
        Some(if self.0 == Format::Klipper {
            value.alias(Format::KLIPPER_ALIAS)
        } else {
            value
        })
    }
}

/// The axis of the Klipper and Marlin lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AxisArg {
    /// X.
    X,
    /// Y.
    Y,
}

impl FormatArg {
    /// The library format that renders a design alone (`None` for
    /// `klipper` (mainline), which compares the design with its spec).
    fn library(self) -> Option<Format> {
        Some(self.0).filter(|f| f.writes())
    }

    /// The value's name on the command line.
    fn name(self) -> &'static str {
        self.0.as_str()
    }
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:
  inshape design specs/two-hump-ei.toml
  inshape design specs/two-hump-ei.toml --format json -o shaper.json
  inshape design specs/two-hump-ei.toml --format rrf        # RepRapFirmware 3.6+ M593 line
  inshape design specs/two-hump-ei.toml --format klipper    # mainline Klipper's closest family, compared
  inshape design specs/two-hump-ei.toml --format klipper-fork   # the fork's custom shaper lines
  inshape design specs/two-hump-ei.toml --format klipper-fork --axis y
  inshape design specs/two-hump-ei.toml --format rrf35      # RepRapFirmware 3.4/3.5 M593 line
  inshape design --builtin zv --frequency 40 --damping 0.1 --format marlin
  inshape design --builtin ei2 --frequency 50 --damping 0.1 --sample-rate 1000 --format c
  inshape design --builtin ei2 --frequency 50 --damping 0.1 --format c -o ei2.h
  inshape design --builtin ei --humps 4 --frequency 40 --limit 0.03
  inshape design --builtin ei3 --frequency 50 --damping 0.1 --fit paper   # exits 1: the fit's V exceeds 5 %
  inshape design specs/second-mode-zero.toml --branches   # every certified branch
  inshape design specs/second-mode-zero.toml --branch 2 --format klipper-fork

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
    /// List every certified branch of the spec's exact system, shortest
    /// first (table, or JSON `{"branches": [...]}` with --format json).
    #[arg(long, conflicts_with_all = ["builtin", "branch"])]
    pub branches: bool,
    /// Export branch K (1 = shortest) of the --branches list, in any format.
    #[arg(long, value_name = "K", conflicts_with = "builtin")]
    pub branch: Option<usize>,
    /// Design for a control loop of HZ: impulse times on its sample grid (a
    /// [curve] or built-in becomes its equivalent band on the grid); `--format c`
    /// adds sample delays and float/Q15/Q31 coefficients, each re-certified.
    #[arg(long, value_name = "HZ", allow_hyphen_values = true, value_parser = args::finite)]
    pub sample_rate: Option<f64>,
    /// The axis whose keys the klipper, klipper-fork and marlin formats write.
    #[arg(long, value_enum, default_value = "x")]
    pub axis: AxisArg,
}

impl DesignArgs {
    /// A built-in family's exact design, which the library stops by itself
    /// at its deadline or at Ctrl-C (see `Command::stops_itself`).
    pub fn stops_itself(&self) -> bool {
        self.source.builtin.is_some() && self.sample_rate.is_none()
    }

    fn axis(&self) -> Axis {
        match self.axis {
            AxisArg::X => Axis::X,
            AxisArg::Y => Axis::Y,
        }
    }
}

/// Writes `design` in the chosen format; a format the shaper does not fit is
/// a usage error.
fn emit(design: &Design, args: &DesignArgs, out: &Output, budget: &Budget) -> Result<(), i32> {
    let verdict = if design.certificate.passed {
        Verdict::Passed
    } else {
        Verdict::Failed
    };
    let text = match args.format.library() {
        Some(format) => export::render_for_axis(design, format, args.axis()).map_err(|e| {
            out.error(&Error::Usage {
                message: e.to_string(),
                help: e.help(),
            })
        })?,
        None => mainline(design, args, out, budget).map_err(|e| out.error(&e))?,
    };
    out.save(&text, args.output.as_deref(), verdict)
}

/// `klipper` (mainline): every mainline family held to the design's spec, and
/// the closest one's lines.
fn mainline(
    design: &Design,
    args: &DesignArgs,
    out: &Output,
    budget: &Budget,
) -> Result<String, Error> {
    let spec = source_spec(&args.source)?;
    let comparison = mainline::MainlineComparison::of(&spec, design, &budget.options(out))?;
    if !comparison.is_close() {
        out.warn(&format!(
            "no mainline Klipper family is close to this design (the nearest, {}, is {:.0} % of the limit away from its curve); its lines are written commented out, use --format klipper-fork for the Klipper fork",
            comparison.closest().family,
            100.0 * comparison.closest().distance / comparison.limit
        ));
    }
    Ok(export::klipper_mainline(design, &comparison, args.axis()))
}

/// For `--fit paper`: Table 1's printed amplitudes do not sum to 1; say by
/// how much, since the output is normalised.
fn fit_note(args: &DesignArgs) -> Option<String> {
    let request = args.source.request(None).ok()??;
    let Family::Ei(humps) = request.resolve().ok()? else {
        return None;
    };
    request.fit?;
    let fit = builtin::PaperFit::table1(humps, request.damping).ok()?;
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

/// `--branches`: the list as a table or JSON (firmware formats take one
/// shaper: a usage error).
fn run_branches(args: &DesignArgs, out: &Output, budget: &Budget) -> i32 {
    let text = match args.format {
        f if f.0.takes_one_shaper() => {
            return out.error(&Error::Usage {
                message: format!(
                    "--branches lists several shapers; --format {} takes one",
                    args.format.name()
                ),
                help: "list them with --branches (table or --format json), then export one with --branch K".into(),
            })
        }
        FormatArg(Format::Json) => branches(args, budget.options(out))
            .map(|b| export::render_branches(&b, Format::Json).unwrap_or_default()),
        _ => branches(args, budget.options(out)).map(|b| {
            super::output::flags(&export::render_branches(&b, Format::Table).unwrap_or_default())
        }),
    };
    match text {
        // Only certified branches are listed.
        Ok(text) => match out.save(&text, args.output.as_deref(), Verdict::Passed) {
            Ok(()) => EXIT_OK,
            Err(code) => code,
        },
        Err(e) => out.error(&e),
    }
}

/// The certified branches of the spec file.
fn branches(
    args: &DesignArgs,
    options: RunOptions,
) -> Result<Vec<inshape::branches::Branch>, Error> {
    let Some(path) = &args.source.spec else {
        return Err(Error::Usage {
            message: "--branches and --branch need a spec file".into(),
            help: "e.g. inshape design specs/second-mode-zero.toml --branches".into(),
        });
    };
    let spec = inshape::spec::load(path)?;
    let all = inshape::branches::branches(&spec, &options)?;
    // When none certifies, the list is the shortest alone: the failure.
    if let Some(b) = all.first() {
        b.design.clone().certified()?;
    }
    Ok(all)
}

/// `--branch K`: branch K of the list, as a design.
fn chosen_branch(args: &DesignArgs, k: usize, options: RunOptions) -> Result<Design, Error> {
    let mut all = branches(args, options)?;
    let n = all.len();
    if k == 0 || k > n {
        return Err(Error::Usage {
            message: format!("--branch {k}: the spec has {n} certified branch(es)"),
            help: format!("give K from 1 to {n} (see --branches)"),
        });
    }
    Ok(all.swap_remove(k - 1).design)
}

/// The spec of the source: the file, or the built-in's own spec (the exact
/// family's, also for `--fit paper`).
fn source_spec(source: &SourceArgs) -> Result<Spec, Error> {
    match source.request(None)? {
        Some(req) => {
            let family = req.resolve()?;
            Ok(family.spec(req.frequency, req.damping, req.limit))
        }
        None => match &source.spec {
            Some(path) => Ok(inshape::spec::load(path)?),
            None => Err(Error::Usage {
                message: "give a spec file or --builtin NAME".into(),
                help: "e.g. inshape design specs/two-hump-ei.toml --sample-rate 1000".into(),
            }),
        },
    }
}

/// `--sample-rate`: the design on the loop's grid, quantised and re-certified.
fn run_sampled(args: &DesignArgs, sample_rate: f64, out: &Output, budget: &Budget) -> i32 {
    if args.source.fit.is_some() {
        return out.error(&Error::Usage {
            message: "--fit paper cannot be put on a sample grid".into(),
            help: "drop --fit: on a sample grid the family becomes its equivalent band design"
                .into(),
        });
    }
    let Some(library_format) = args.format.library() else {
        return out.error(&Error::Usage {
            message: "--format klipper takes no --sample-rate: Klipper's fixed families are not on a sample grid".into(),
            help: "drop --sample-rate (or use --format c for a fixed-rate loop)".into(),
        });
    };
    let prepared = source_spec(&args.source).and_then(|spec| {
        let options = budget.options(out);
        let (gridded, notes) = sampled::on_sample_grid(&spec, sample_rate)?;
        Ok((gridded, notes, options))
    });
    let (gridded, notes, options) = match prepared {
        Ok(p) => p,
        Err(e) => return out.error(&e),
    };
    for note in &notes {
        out.note(note);
    }
    let (design, failure) =
        match source::shown(inshape::design_with(&gridded, &options).and_then(Design::certified)) {
            Ok(d) => d,
            Err(e) => return out.error(&e),
        };
    for note in &design.notes {
        out.note(note);
    }
    let q = match sampled::quantise(&design, &gridded, sample_rate, &options) {
        Ok(q) => q,
        Err(e) => return out.error(&e),
    };
    let text = match library_format {
        Format::C => Ok(export::c_header_sampled(&design, &q)),
        format => {
            for (name, fp) in [
                ("Q15", (&q.q15.certificate, q.q15.gain, q.q15.saturated)),
                ("Q31", (&q.q31.certificate, q.q31.gain, q.q31.saturated)),
            ] {
                out.note(&export::quantisation_effect(
                    name, &design, fp.0, fp.1, fp.2,
                ));
            }
            export::render_for_axis(&design, format, args.axis())
        }
    };
    let verdict = if failure.is_none() {
        Verdict::Passed
    } else {
        Verdict::Failed
    };
    let written = match text {
        Ok(text) => out.save(&text, args.output.as_deref(), verdict),
        Err(e) => Err(out.error(&Error::Usage {
            message: e.to_string(),
            help: e.help(),
        })),
    };
    match (written, failure) {
        (Err(code), _) => code,
        (Ok(()), Some(failure)) => out.error(&failure),
        (Ok(()), None) => EXIT_OK,
    }
}

pub fn run(args: &DesignArgs, out: &Output, budget: &Budget) -> i32 {
    if args.branches {
        return run_branches(args, out, budget);
    }
    if let Some(rate) = args.sample_rate {
        return run_sampled(args, rate, out, budget);
    }
    let result = match args.branch {
        Some(k) => chosen_branch(args, k, budget.options(out)),
        None => args.source.design(budget.options(out), None).result,
    };
    match result {
        Ok(design) => {
            if let Some(r) = &design.report {
                out.detail(&format!("solver {}: {}", r.method.as_str(), r.summary()));
            }
            if let Some(note) = fit_note(args) {
                out.note(&note);
            }
            for note in &design.notes {
                out.note(note);
            }
            if let Some(warning) = amplitude_warning(&design) {
                out.warn(&warning);
            }
            match emit(&design, args, out, budget) {
                Ok(()) => EXIT_OK,
                Err(code) => code,
            }
        }
        Err(Error::NotCertified(design)) => {
            // Shown for inspection, with the failure on stderr and status 1.
            let _ = emit(&design, args, out, budget);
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
