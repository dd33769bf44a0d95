//! Argument parsing and wiring; every computation is the library's.

mod args;
mod budget;
mod check;
mod design;
mod list;
mod output;
mod plot;
mod progress;
mod serve;
mod simulate;
mod source;
mod sweep;
mod tune;

use clap::{CommandFactory, Parser, Subcommand};

use args::finite;
use budget::Budget;
use output::Output;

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
  inshape design specs/two-hump-ei.toml --format json -o shaper.json
  inshape check specs/two-hump-ei.toml --shaper shaper.json
  inshape plot --builtin ei2 --compare zvdd -o ei2.svg
  inshape sweep --builtin ei2 --damping 0:0.3:0.01 --fit 3
  inshape tune tests/data/raw_data_x_synthetic.csv.gz --firmware klipper-fork
  inshape list

Exit status: 0 success; 1 invalid spec or shaper, unsolved, timed out or failed
certificate; 2 command-line misuse or unreadable file. docs/cli.md has more.")]
pub struct Cli {
    /// Print only results (no progress or notes on stderr).
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// Print more detail (solver report, progress phases) on stderr.
    #[arg(short, long, global = true, conflicts_with = "quiet")]
    pub verbose: bool,
    /// Give up after SECONDS (default 120, at most 1e6); every command stops
    /// within a second of it with a time-out error and status 1 (Ctrl-C: 130).
    #[arg(
        value_parser = finite,
        long,
        value_name = "SECONDS",
        global = true,
        allow_hyphen_values = true
    )]
    pub timeout: Option<f64>,
    /// Let a failed result (uncertified, stopped) replace an existing -o file.
    #[arg(long, global = true)]
    pub force: bool,
    #[command(subcommand)]
    pub command: Command,
}

// Each subcommand's arguments are built only when it runs (or its help is
// shown): building all of them was most of a small design's instructions.
#[derive(Debug, Subcommand)]
#[command(defer = true)]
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
    /// Serve the designer, tuner and checker as a local web application.
    Serve(serve::ServeArgs),
    /// List the built-in families (and firmware built-ins) with their impulses, duration and I(limit).
    #[command(
        after_help = "Examples:\n  inshape list\n  inshape list --damping 0.1 --limit 0.03 --frequency 40"
    )]
    List(list::ListArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    #[command(after_help = "Examples:
  inshape completions bash > inshape.bash   # then: source inshape.bash
  inshape completions zsh > _inshape         # into a directory on $fpath
  inshape completions fish > inshape.fish    # into ~/.config/fish/completions/")]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff), generated from these definitions.
    #[command(after_help = "Examples:
  inshape man > inshape.1   # then: man ./inshape.1")]
    Man,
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
    let out = Output::new(cli.quiet, cli.verbose, cli.force);
    // A server runs until Ctrl-C: --timeout bounds each of its requests.
    if let Command::Serve(args) = &cli.command {
        return serve::run(args, cli.timeout, &out);
    }
    progress::init(cli.quiet);
    let budget = match Budget::new(cli.timeout) {
        Ok(b) => b,
        Err(e) => return out.error(&e),
    };
    let stops_itself = cli.command.stops_itself();
    budget::supervise(&budget, &out, stops_itself, || {
        dispatch(cli.command, &out, &budget)
    })
}

impl Command {
    /// Whether the library alone stops the command within
    /// [`budget::GRACE`] of its deadline or of Ctrl-C, so that it needs no
    /// watchdog: a built-in design (the exact solver checks the budget
    /// between steps of milliseconds), unless `--sample-rate` makes it a
    /// band design.
    fn stops_itself(&self) -> bool {
        matches!(self, Command::Design(args) if args.stops_itself())
    }
}

fn dispatch(command: Command, out: &Output, budget: &Budget) -> i32 {
    match command {
        Command::Design(args) => design::run(&args, out, budget),
        Command::Check(args) => check::run(&args, out, budget),
        Command::Plot(args) => plot::run(&args, out, budget),
        Command::Sweep(args) => sweep::run(&args, out, budget),
        Command::Simulate(args) => simulate::run(&args, out, budget),
        Command::Tune(args) => tune::run(&args, out, budget),
        Command::List(args) => list::run(&args, out),
        Command::Serve(args) => serve::run(&args, None, out),
        Command::Completions { shell } => {
            let mut stdout = std::io::stdout();
            clap_complete::generate(shell, &mut Cli::command(), "inshape", &mut stdout);
            EXIT_OK
        }
        Command::Man => {
            let mut page = Vec::new();
            let rendered = clap_mangen::Man::new(Cli::command()).render(&mut page);
            match rendered.map(|()| String::from_utf8_lossy(&page).into_owned()) {
                Ok(text) => {
                    out.print(&text);
                    EXIT_OK
                }
                Err(e) => {
                    out.failure(
                        "inshape::io::write",
                        &format!("cannot render the manual page: {e}"),
                        "report this as a bug",
                    );
                    EXIT_FAILED
                }
            }
        }
    }
}
