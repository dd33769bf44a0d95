//! `inshape simulate`: the mass on a spring `m x'' = k (u - x)` driven by a
//! shaped command, over a sweep of stiffnesses (the paper's figures 7 and 8).

use std::f64::consts::PI;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use serde::Serialize;

use inshape::sim::{self, Command, Hold, Samples, SimError, StiffnessSweep};
use inshape::{plot, Design, Error};

use super::args;
use super::budget::Budget;
use super::output::{Output, Verdict};
use super::progress;
use super::source::{self, SourceArgs};
use super::EXIT_OK;

/// Output formats of `simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimFormat {
    Table,
    Json,
}

/// Stiffnesses of `--stiffness A:B:STEP`.
#[derive(Debug, Clone, PartialEq)]
pub struct Stiffnesses(pub Vec<f64>);

fn stiffnesses(s: &str) -> Result<Stiffnesses, String> {
    args::positive_range(s).map(Stiffnesses)
}

/// Samples of the shaped command per period of the fastest of the design
/// mode and the stiffest spring (unless `--dt` is given).
const SAMPLES_PER_PERIOD: f64 = 1000.0;
/// Output points per period for the drawn responses.
const POINTS_PER_PERIOD: f64 = 100.0;

#[derive(Debug, Args)]
#[command(after_help = "Examples:
  inshape simulate --builtin zvdd --frequency 0.15915494 --stiffness 1:1.8:0.1
  inshape simulate --builtin ei2 --frequency 0.15915494 --stiffness 1:1.8:0.1 --format json
  inshape simulate --builtin ei3 --frequency 0.15915494 --stiffness 1:2.1:0.1 -o fig8b.svg
  inshape simulate specs/two-hump-ei.toml --mass 0.5 --stiffness 40000:60000:5000 --command trapezoid --move-time 0.05
  inshape simulate --builtin ei2 --frequency 40 --stiffness 50000:70000:5000 --mass 1 --command examples/data/move.csv

--plant-damping Z adds a dashpot to ground (damping ratio Z at every
stiffness). The command is sampled every --dt seconds, shaped by the shaper's
shift-and-add (as a controller shapes its setpoints), held linearly between
samples, and the plant is integrated exactly. step: a unit step at 0; ramp: a
unit move at constant velocity over --move-time; trapezoid: a unit move in
--move-time with a quarter of it accelerating and a quarter braking (default
--move-time: one period of the design frequency); FILE.csv: rows `time,position`
with evenly spaced times, or one position per row with --dt. `residual` is the
amplitude of the vibration left when the shaped command ends; `envelope` is
the width (max minus min of x) over all runs after the shaped command ends.")]
pub struct SimulateArgs {
    #[command(flatten)]
    pub source: SourceArgs,
    /// Spring stiffnesses, A to B inclusive in steps of STEP (absolute, e.g. N/m).
    #[arg(long, value_name = "A:B:STEP", value_parser = stiffnesses)]
    pub stiffness: Stiffnesses,
    /// The mass (e.g. kg).
    #[arg(long, value_name = "M", default_value_t = 1.0, value_parser = args::positive,
        allow_negative_numbers = true)]
    pub mass: f64,
    /// Damping ratio of the mass-spring (a dashpot to ground, c = 2 Z sqrt(k m)).
    #[arg(long, value_name = "Z", default_value_t = 0.0, value_parser = args::finite,
        allow_negative_numbers = true)]
    pub plant_damping: f64,
    /// step, ramp, trapezoid, or a CSV file of the command.
    #[arg(
        long,
        value_name = "step|ramp|trapezoid|FILE.csv",
        default_value = "step"
    )]
    pub command: String,
    /// Duration of a ramp or trapezoid move, seconds.
    #[arg(long, value_name = "SECONDS", value_parser = args::positive,
        allow_negative_numbers = true)]
    pub move_time: Option<f64>,
    /// Sample step of the shaped command, seconds (a one-column CSV's sample step).
    #[arg(long, value_name = "SECONDS", value_parser = args::positive,
        allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: SimFormat,
    /// Draw the responses (as the paper's figures 7 and 8) to FILE.svg.
    #[arg(short, long, value_name = "FILE.svg")]
    pub output: Option<PathBuf>,
}

fn usage(message: impl Into<String>, help: &str) -> Error {
    Error::Usage {
        message: message.into(),
        help: help.into(),
    }
}

fn sim_error(e: SimError) -> Error {
    let help = match e {
        SimError::Csv { .. } => {
            "give rows `time,position` with evenly spaced times, or one position per row with --dt"
        }
        SimError::TooMuchWork { .. } => {
            "use fewer stiffnesses (a larger STEP in --stiffness A:B:STEP) or a narrower range: the softest spring sets each run's length, the stiffest its time step"
        }
        SimError::TooManySamples { .. } => {
            "use a larger --dt, or a narrower --stiffness range (soft springs need long simulations)"
        }
        SimError::StepTooCoarse { .. } => {
            "give a smaller --dt (or a command file sampled more finely), or leave --dt out: the default is a thousandth of the shortest period"
        }
        _ => "check --stiffness, --mass, --plant-damping (in [0, 1)), --move-time and --dt",
    };
    usage(e.to_string(), help)
}

/// The unshaped command and the step to sample it at.
fn command(args: &SimulateArgs, design: &Design, fastest: f64) -> Result<(Command, f64), Error> {
    let period = 1.0 / design.frequency;
    // Never coarser than the impulses' spacing (a polished design's may be fine).
    let default_dt =
        (fastest / SAMPLES_PER_PERIOD).min(design.shaper.min_spacing().unwrap_or(f64::INFINITY));
    let move_time = args.move_time.unwrap_or(period);
    let analytic = match args.command.as_str() {
        "step" => Some(Command::step(1.0)),
        "ramp" => Some(Command::ramp(1.0, move_time)),
        "trapezoid" => Some(Command::trapezoid(1.0, move_time, 0.25 * move_time)),
        _ => None,
    };
    if let Some(c) = analytic {
        if args.command == "step" && args.move_time.is_some() {
            return Err(usage(
                "--move-time applies to --command ramp and trapezoid",
                "drop --move-time for a step",
            ));
        }
        return Ok((c.map_err(sim_error)?, args.dt.unwrap_or(default_dt)));
    }
    if args.move_time.is_some() {
        return Err(usage(
            "--move-time applies to --command ramp and trapezoid, not a command file",
            "drop --move-time; the file gives the move",
        ));
    }
    let text = std::fs::read_to_string(&args.command).map_err(|e| {
        usage(
            format!("cannot read the command file `{}`: {e}", args.command),
            "give step, ramp, trapezoid, or the path of a CSV file",
        )
    })?;
    let samples = Samples::from_csv(&text, args.dt).map_err(|e| match e {
        // FILE:LINE:COLUMN: as compilers and the spec errors write it.
        SimError::Csv {
            line,
            column,
            message,
        } => usage(
            format!(
                "{}:{line}:{} {message}",
                args.command,
                column.map_or(String::new(), |c| format!("{c}:"))
            ),
            "give rows `time,position` with evenly spaced times (one optional header line), or one position per row with --dt",
        ),
        e => sim_error(e),
    })?;
    let dt = samples.dt;
    Ok((samples.command(Hold::First).map_err(sim_error)?, dt))
}

/// The sweep of the shaped command over every stiffness.
fn sweep(args: &SimulateArgs, design: &Design) -> Result<StiffnessSweep, Error> {
    let k = &args.stiffness.0;
    // Mass and stiffnesses are positive (their parsers refuse the rest).
    let stiffest = k.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let fastest = (2.0 * PI * (args.mass / stiffest).sqrt()).min(1.0 / design.frequency);
    let (unshaped, dt) = command(args, design, fastest)?;
    progress::phase(format!("simulating {} stiffness(es)", k.len()));
    sim::StiffnessSweep::shaped(
        args.mass,
        args.plant_damping,
        k,
        &unshaped,
        &design.shaper,
        dt,
        fastest / POINTS_PER_PERIOD,
    )
    .map_err(sim_error)
}

#[derive(Serialize)]
struct RunJson {
    stiffness: f64,
    residual: f64,
}

#[derive(Serialize)]
struct SweepJson {
    runs: Vec<RunJson>,
    envelope: f64,
}

fn json(sweep: &StiffnessSweep) -> String {
    let doc = SweepJson {
        runs: sweep
            .runs
            .iter()
            .map(|r| RunJson {
                stiffness: r.stiffness,
                residual: r.response.residual(),
            })
            .collect(),
        envelope: sweep.envelope.width(),
    };
    // Plain numbers serialise infallibly.
    serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"
}

fn table(args: &SimulateArgs, design: &Design, sweep: &StiffnessSweep) -> String {
    let w0 = 2.0 * PI * design.frequency;
    let mut out = format!(
        "{} ({} Hz, damping {}) on m x'' = k (u - x) - c x', m = {}, plant damping {}, command {}\n",
        design.name, design.frequency, design.damping, args.mass, args.plant_damping, args.command
    );
    out.push_str(&format!(
        "{:>14}  {:>16}  {:>18}\n",
        "stiffness", "frequency ratio", "residual"
    ));
    for run in &sweep.runs {
        // Undamped natural frequency over the design frequency.
        let ratio = (run.stiffness / args.mass).sqrt() / w0;
        out.push_str(&format!(
            "{:>14.6}  {:>16.6}  {:>18.12}\n",
            run.stiffness,
            ratio,
            run.response.residual()
        ));
    }
    let e = &sweep.envelope;
    out.push_str(&format!(
        "envelope after the shaped command ends: {:.9} to {:.9}, width {:.9}\n",
        e.low,
        e.high,
        e.width()
    ));
    out
}

pub fn run(args: &SimulateArgs, out: &Output, budget: &Budget) -> i32 {
    let sourced = args.source.design(budget.options(out), None);
    let (design, uncertified) = match source::shown(sourced.result) {
        Ok(shown) => shown,
        Err(e) => return out.error(&e),
    };
    let sweep = match sweep(args, &design) {
        Ok(s) => s,
        Err(e) => return out.error(&e),
    };
    let text = match args.format {
        SimFormat::Json => json(&sweep),
        SimFormat::Table => table(args, &design, &sweep),
    };
    out.print(&text);
    if let Some(path) = &args.output {
        let title = format!(
            "{} on m x'' = k (u - x), k = {} to {}",
            design.name,
            args.stiffness.0.first().copied().unwrap_or(0.0),
            args.stiffness.0.last().copied().unwrap_or(0.0)
        );
        match plot::render_svg(&plot::sweep_figure(&sweep, title, "time  t  [s]")) {
            Ok(svg) => {
                let verdict = if uncertified.is_some() {
                    Verdict::Failed
                } else {
                    Verdict::Passed
                };
                if let Err(code) = out.save(&svg, Some(path), verdict) {
                    return code;
                }
            }
            Err(e) => return out.error(&e.into()),
        }
    }
    match uncertified {
        // Simulated for inspection; the failure is said and the status is 1.
        Some(e) => out.error(&e),
        None => EXIT_OK,
    }
}
