//! Shaping a trapezoidal move as a controller would and simulating it: a
//! 10 mm move in 100 ms (25 ms acceleration) on an axis with a 40 Hz mode and
//! 10 % damping, setpoints at 10 kHz shaped by `Shaper::apply` with the damped
//! two-hump EI (V = 5 %), for the real frequency 10 % below, at and 10 % above
//! the model.
//!
//! `cargo run --release --example trapezoid_move`

use std::fmt::Write;

use inshape::builtin::{self, BuiltinRequest, Family};
use inshape::shaper::Shaper;
use inshape::sim::{Command, Plant, PlantMode};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Model frequency, Hz, and damping.
pub const FREQUENCY: f64 = 40.0;
/// Damping of the mode.
pub const DAMPING: f64 = 0.1;
/// Setpoint period, s.
pub const DT: f64 = 1e-4;
/// Real frequency over model frequency.
pub const RATIOS: [f64; 3] = [0.9, 1.0, 1.1];

/// One simulated plant.
pub struct Row {
    /// Real frequency over model frequency.
    pub ratio: f64,
    /// Residual vibration amplitude of the unshaped move, mm.
    pub unshaped: f64,
    /// Of the move shaped with `Shaper::apply` on the setpoints, mm.
    pub shaped: f64,
    /// Of the move shaped exactly in continuous time, mm (for comparison).
    pub exact: f64,
}

/// The shaper and the rows.
pub struct Summary {
    /// The two-hump EI, times in seconds.
    pub shaper: Shaper,
    /// One row per ratio in [`RATIOS`].
    pub rows: Vec<Row>,
}

/// Shapes and simulates the move.
pub fn run() -> Result<Summary> {
    let shaper =
        builtin::builtin(&BuiltinRequest::new(Family::Ei(2), FREQUENCY).with_damping(DAMPING))?
            .shaper;
    let move_ = Command::trapezoid(10.0, 0.1, 0.025)?;
    // What the controller sends: shaped 10 kHz setpoints, held linearly.
    let setpoints = Command::from_samples(&move_.sample(DT)?, DT, inshape::sim::Hold::First)?;
    let shaped = move_.shaped_sampled(&shaper, DT)?;
    let exact = move_.shaped(&shaper);
    let rows = RATIOS
        .iter()
        .map(|&ratio| {
            let plant = Plant::single(PlantMode::from_hertz(ratio * FREQUENCY, DAMPING)?);
            let run = |c: &Command| plant.response(c, 1e-3, 0.0);
            let (shaped, exact) = (run(&shaped)?, run(&exact)?);
            // Compare at one instant: the sampled move settles up to a sample later.
            let t = shaped.end().max(exact.end());
            Ok(Row {
                ratio,
                unshaped: run(&setpoints)?.residual(),
                shaped: shaped.residuals_at(t)[0],
                exact: exact.residuals_at(t)[0],
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Summary { shaper, rows })
}

/// The report `main` prints.
pub fn report(s: &Summary) -> String {
    let mut out = format!(
        "two-hump EI for {FREQUENCY} Hz, damping {DAMPING}: {} impulses, adds {:.2} ms to the move\n",
        s.shaper.len(),
        s.shaper.duration() * 1e3
    );
    let _ = writeln!(
        out,
        "{:>14}  {:>14}  {:>14}  {:>14}",
        "real / model", "unshaped [mm]", "shaped [mm]", "exact [mm]"
    );
    for r in &s.rows {
        let _ = writeln!(
            out,
            "{:>14.2}  {:>14.6}  {:>14.6}  {:>14.6}",
            r.ratio, r.unshaped, r.shaped, r.exact
        );
    }
    out
}

fn main() {
    match run() {
        Ok(summary) => print!("{}", report(&summary)),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
