//! Argument parsing and wiring; every computation is the library's.

mod args;
mod check;
mod design;
mod list;
mod output;
mod plot;
mod simulate;
mod source;
mod sweep;
mod tune;

use clap::{Parser, Subcommand};

/// Exit status: success.
pub const EXIT_OK: i32 = 0;
/// Exit status: invalid, infeasible, unsolved, timed out or uncertified.
pub const EXIT_FAILED: i32 = 1;
/// Exit status: command-line misuse or unreadable file.
pub const EXIT_USAGE: i32 = 2;

/// Input shapers from declarative sensitivity-curve specifications.
#[derive(Debug, Parser)]
#[command(name = "inshape", version, about, long_about = None)]
#[command(after_help = "Examples:
  inshape design specs/two-hump-ei.toml
  inshape design --builtin ei2 --frequency 50 --damping 0.1 --format json
  inshape check specs/two-hump-ei.toml --shaper shaper.json
  inshape plot --builtin ei2 --compare zvdd -o ei2.svg
  inshape sweep --builtin ei2 --damping 0:0.3:0.01 --fit 3
  inshape tune raw_data_x_*.csv --firmware klipper-fork
  inshape list

Exit status: 0 success; 1 invalid spec or shaper, unsolved, timed out or failed
certificate; 2 command-line misuse or unreadable file. docs/cli.md has more.")]
pub struct Cli {
    /// Print only results (no progress or notes on stderr).
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// Print more detail (solver report) on stderr.
    #[arg(short, long, global = true, conflicts_with = "quiet")]
    pub verbose: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Design a shaper from a spec file or a built-in family.
    Design(design::DesignArgs),
    /// Certify a spec's design, or a given shaper, against the spec.
    Check(check::CheckArgs),
    /// Draw sensitivity curves, s-plane zeros, vector diagrams or step responses (SVG).
    Plot(plot::PlotArgs),
    /// Solve a family over a damping (and limit) range; fit polynomials like Table 1.
    Sweep(sweep::SweepArgs),
    /// Simulate a mass on a spring driven by the shaped command, over stiffnesses.
    Simulate(simulate::SimulateArgs),
    /// Tune a shaper for a measured machine: Klipper recordings or spectra to firmware lines.
    Tune(tune::TuneArgs),
    /// List the built-in families.
    #[command(
        after_help = "Examples:\n  inshape list\n  inshape design --builtin ei2 --frequency 50 --damping 0.1"
    )]
    List,
}

/// Parses the arguments, runs the command, returns the exit status.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { EXIT_USAGE } else { EXIT_OK };
        }
    };
    let out = output::Output::new(cli.quiet, cli.verbose);
    match cli.command {
        Command::Design(args) => design::run(&args, &out),
        Command::Check(args) => check::run(&args, &out),
        Command::Plot(args) => plot::run(&args, &out),
        Command::Sweep(args) => sweep::run(&args, &out),
        Command::Simulate(args) => simulate::run(&args, &out),
        Command::Tune(args) => tune::run(&args, &out),
        Command::List => list::run(&out),
    }
}
