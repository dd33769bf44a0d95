//! `inshape sweep`: a family over a damping (and limit) range, with fits.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use inshape::builtin::{BuiltinRequest, Family};
use inshape::export::{self, Format};
use inshape::sweep::{self, SweepRequest};
use inshape::{Error, Progress};

use super::args;
use super::budget::Budget;
use super::output::{Output, Verdict};
use super::progress;
use super::{EXIT_FAILED, EXIT_OK};

/// Output formats of `sweep`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SweepFormat {
    /// One table per limit, with the fit in Table 1's layout.
    Table,
    /// The sweep object of docs/cli.md (an array of them for --limits).
    Json,
    /// `limit,damping,t1..tn,A1..An,passed` rows.
    Csv,
    /// C header with the tables and the fit coefficients.
    C,
}

/// A range `A:B:STEP`.
#[derive(Debug, Clone, PartialEq)]
pub struct Range(pub Vec<f64>);

fn range(s: &str) -> Result<Range, String> {
    args::range(s).map(Range)
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:
  inshape sweep --builtin ei2 --damping 0:0.3:0.05
  inshape sweep --builtin ei2 --damping 0:0.3:0.01 --fit 3            # Table 1, measured
  inshape sweep --builtin ei3 --damping 0:0.2:0.01 --fit 3 --format c -o ei3_fit.h
  inshape sweep --builtin ei --humps 4 --damping 0:0.15:0.03 --limits 0.03:0.07:0.02 --format json
  inshape sweep --builtin zvd --damping 0:0.2:0.05 --frequency 40 --format csv

Each member is solved from the previous one and certified; --fit DEGREE fits
every impulse time and amplitude with a polynomial in the damping ratio and
measures the fitted shapers at every swept damping and every midpoint: the
largest amplitude and time errors, and the largest V - limit of the fitted
shaper (amplitudes normalised) inside the exact member's designed region.
Times are in periods of the undamped mode unless --frequency is given (fit
coefficients stay in periods, as in Table 1).

Exit status: 0 every member certified; 1 a member fails or cannot be solved;
2 usage error.")]
pub struct SweepArgs {
    /// The family: zv, zvd, zvdd, zvddd, mzv, ei, ei2, ei3.
    #[arg(long, value_name = "NAME")]
    pub builtin: String,
    /// Number of humps for `--builtin ei`.
    #[arg(long, value_name = "N")]
    pub humps: Option<u32>,
    /// Damping ratios A, A + STEP, ..., B.
    #[arg(long, value_name = "A:B:STEP", value_parser = range)]
    pub damping: Range,
    /// Vibration limit V of the EI family (default 0.05).
    #[arg(long, value_name = "V", conflicts_with = "limits", value_parser = args::finite,
        allow_negative_numbers = true)]
    pub limit: Option<f64>,
    /// Several limits A, A + STEP, ..., B (one sweep each).
    #[arg(long, value_name = "A:B:STEP", value_parser = range)]
    pub limits: Option<Range>,
    /// Give row times in seconds for a mode of HZ (default: periods).
    #[arg(long, value_name = "HZ", value_parser = args::finite,
        allow_negative_numbers = true)]
    pub frequency: Option<f64>,
    /// Fit a polynomial of DEGREE in the damping ratio (Table 1 uses 3).
    #[arg(long, value_name = "DEGREE")]
    pub fit: Option<usize>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: SweepFormat,
    /// Write the result to FILE instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

fn request(args: &SweepArgs) -> Result<SweepRequest, Error> {
    let mut family: Family = args.builtin.parse()?;
    if args.humps.is_some() {
        // `design --builtin`'s rules for --humps (at least 1, at most 16, ei
        // only), so both commands refuse the same requests the same way.
        let mut probe = BuiltinRequest::new(family, 1.0);
        probe.humps = args.humps;
        family = probe.resolve()?;
    }
    if let Some(f) = args.frequency {
        if !(f.is_finite() && f > 0.0) {
            return Err(Error::Usage {
                message: format!("--frequency {f} is not a positive frequency"),
                help: "give the mode's frequency in Hz, e.g. --frequency 50".into(),
            });
        }
    }
    let limits = match (&args.limits, args.limit) {
        (Some(r), _) => r.0.clone(),
        (None, Some(v)) => vec![v],
        (None, None) => Vec::new(),
    };
    let mut req = SweepRequest::new(family, args.damping.0.clone());
    req.limits = limits;
    // Midpoints are only needed to measure a fit.
    req.midpoints = args.fit.is_some();
    Ok(req)
}

/// `: \`inshape design ...\`` for a built-in request at the user's frequency.
fn design_command(request: &BuiltinRequest) -> String {
    let builtin = match request.family {
        Family::Ei(n) => format!("ei --humps {n}"),
        other => other.name(),
    };
    let limit = request
        .limit
        .map_or(String::new(), |v| format!(" --limit {v}"));
    format!(
        ": `inshape design --builtin {builtin}{limit} --damping {} --frequency HZ`",
        request.damping
    )
}

pub fn run(args: &SweepArgs, out: &Output, budget: &Budget) -> i32 {
    let req = match request(args) {
        Ok(r) => r,
        Err(e) => return out.error(&e),
    };
    // The members' own phases would be noise: the bar counts members.
    let run = budget.limits().on_progress(|p| {
        if let Progress::Members { done, total } = *p {
            progress::count("solving", done, total);
        }
    });
    let solved = sweep::sweep(&req, &run);
    let mut sweeps = match solved {
        Ok(s) => s,
        Err(e) => return out.error(&e),
    };
    // Where the path ended beside another certified branch, the library
    // names the request; here it is the command that designs it.
    for s in &mut sweeps {
        if let (Some(reason), Some(other)) = (&mut s.stopped, &s.other_branch) {
            reason.push_str(&design_command(other));
        }
    }
    for s in &sweeps {
        let iterations: usize = s
            .rows
            .iter()
            .filter_map(|r| r.report)
            .map(|r| r.iterations)
            .sum();
        out.detail(&format!(
            "{} at {:?}: {} rows, {} solver iterations in the rows",
            s.family,
            s.limit,
            s.rows.len(),
            iterations
        ));
    }
    let mut results = Vec::with_capacity(sweeps.len());
    for s in sweeps {
        let fit = match args.fit.map(|d| s.fit(d)).transpose() {
            Ok(f) => f,
            Err(e) => return out.error(&e),
        };
        results.push((s, fit));
    }
    let format = match args.format {
        SweepFormat::Table => Format::Table,
        SweepFormat::Json => Format::Json,
        SweepFormat::Csv => Format::Csv,
        SweepFormat::C => Format::C,
    };
    let text = export::render_sweeps(&results, args.frequency, format)
        .expect("table, JSON, CSV and C write sweeps");
    let complete = results
        .iter()
        .all(|(s, _)| s.stopped.is_none() && s.rows.iter().all(|r| r.certificate.passed));
    let verdict = if complete {
        Verdict::Passed
    } else {
        Verdict::Failed
    };
    if let Err(code) = out.save(&text, args.output.as_deref(), verdict) {
        return code;
    }
    if let Some(s) = results.iter().map(|(s, _)| s).find(|s| s.stopped.is_some()) {
        let at = s.limit.map_or(String::new(), |v| format!(" at V = {v}"));
        let reason = s.stopped.as_deref().unwrap_or_default();
        if s.timed_out {
            out.failure(
                budget.stopped().code(),
                &format!("the sweep{at} stopped {reason}"),
                "the rows above are the members solved in time; raise --timeout or use a coarser --damping step",
            );
        } else {
            out.failure(
                "inshape::solve::sweep_stopped",
                &format!("the sweep{at} stopped early {reason}"),
                "the rows above are the members solved before it; narrow the damping range to where the family exists",
            );
        }
        return EXIT_FAILED;
    }
    let failed: Vec<String> = results
        .iter()
        .flat_map(|(s, _)| s.rows.iter())
        .filter(|r| !r.certificate.passed)
        .map(|r| format!("{} (excess {:.2e})", r.damping, r.certificate.max_excess))
        .collect();
    if failed.is_empty() {
        EXIT_OK
    } else {
        out.failure(
            "inshape::certify::failed",
            &format!(
                "members fail their certificate at damping {}",
                failed.join(", ")
            ),
            "the table shows each member's certificate; narrow the damping range or change the family",
        );
        EXIT_FAILED
    }
}
