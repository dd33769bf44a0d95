//! A damping-robust shaper: ZVD for a 50 Hz mode with 5 % damping plus a second
//! zero at the same frequency for 15 % damping (the paper's s-plane section:
//! place zeros at nearby damping values). Simulated against the plain ZVD on
//! plants whose real damping is anywhere from 0 to 0.2.
//!
//! `cargo run --release --example damping_robust`

use std::fmt::Write;

use inshape::shaper::Shaper;
use inshape::sim::{Command, Plant, PlantMode};
use inshape::spec::{CurveSpec, Mode, Spec, ZeroSpec};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Model frequency, Hz, and the damping the shapers are designed for.
pub const FREQUENCY: f64 = 50.0;
/// Designed damping.
pub const DAMPING: f64 = 0.05;
/// Real dampings simulated.
pub const DAMPINGS: [f64; 5] = [0.0, 0.05, 0.1, 0.15, 0.2];

/// One simulated damping: residual vibration as a fraction of the unshaped one.
pub struct Row {
    /// The plant's real damping.
    pub damping: f64,
    /// With the plain ZVD.
    pub zvd: f64,
    /// With the damping-robust shaper.
    pub robust: f64,
}

/// The two shapers and the simulated rows.
pub struct Summary {
    /// Plain ZVD (times in seconds).
    pub zvd: Shaper,
    /// ZVD plus the zero at damping 0.15.
    pub robust: Shaper,
    /// One row per damping in [`DAMPINGS`].
    pub rows: Vec<Row>,
}

fn design(curve: CurveSpec) -> Result<Shaper> {
    Ok(
        inshape::design(
            &Spec::new(Mode::hertz(FREQUENCY).with_damping(DAMPING)).with_curve(curve),
        )?
        .shaper,
    )
}

/// Residual of a shaped step over that of the unshaped step, by simulation.
fn residual_ratio(shaper: &Shaper, damping: f64) -> Result<f64> {
    let plant = Plant::single(PlantMode::from_hertz(FREQUENCY, damping)?);
    let step = Command::step(1.0)?;
    // Only the state at the end matters here: no output samples (horizon 0).
    let plain = plant.response(&step, 1e-3, 0.0)?.residual();
    let shaped = plant.response(&step.shaped(shaper), 1e-3, 0.0)?.residual();
    Ok(shaped / plain)
}

/// Designs both shapers and simulates them.
pub fn run() -> Result<Summary> {
    let zvd = design(CurveSpec::derivatives(1))?;
    let robust =
        design(CurveSpec::derivatives(1).with_zero(ZeroSpec::ratio(1.0).with_damping(0.15)))?;
    let rows = DAMPINGS
        .iter()
        .map(|&damping| {
            Ok(Row {
                damping,
                zvd: residual_ratio(&zvd, damping)?,
                robust: residual_ratio(&robust, damping)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Summary { zvd, robust, rows })
}

/// The report `main` prints.
pub fn report(s: &Summary) -> String {
    let mut out = format!(
        "ZVD: {} impulses, {:.3} ms; robust: {} impulses, {:.3} ms\n",
        s.zvd.len(),
        s.zvd.duration() * 1e3,
        s.robust.len(),
        s.robust.duration() * 1e3
    );
    let _ = writeln!(out, "{:>8}  {:>10}  {:>10}", "damping", "ZVD", "robust");
    for r in &s.rows {
        let _ = writeln!(
            out,
            "{:>8.2}  {:>9.3} %  {:>9.3} %",
            r.damping,
            100.0 * r.zvd,
            100.0 * r.robust
        );
    }
    out.push_str("(residual vibration after a step, % of the unshaped step's)\n");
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
