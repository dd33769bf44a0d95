//! Two-mode shapers for a machine with modes at 50 Hz (5 % damping) and 110 Hz
//! (2 % damping, 30 % of the motion), where the two-hump EI for the first mode
//! alone leaves most of the second mode's vibration. Two ways: one shaper with
//! an extra exact zero at the second mode (`[[curve.zero]]`), or a two-hump EI
//! for each mode, convolved (`multimode = "convolve"`). Both are simulated on a
//! trapezoidal move of the two-mode plant, as designed and with both modes
//! up to 10 % off.
//!
//! `cargo run --release --example two_mode`

use std::fmt::Write;

use inshape::shaper::Shaper;
use inshape::sim::{Command, Plant, PlantMode};
use inshape::spec::{CurveSpec, Frequency, Mode, Multimode, Spec, ZeroSpec};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// The machine: (frequency Hz, damping, share of the motion).
pub const MODES: [(f64, f64, f64); 2] = [(50.0, 0.05, 1.0), (110.0, 0.02, 0.3)];
/// The hump height of every design.
pub const LIMIT: f64 = 0.05;

/// One shaper and what it leaves of each mode's vibration.
pub struct Row {
    /// How it was designed.
    pub name: &'static str,
    /// The shaper, times in seconds.
    pub shaper: Shaper,
    /// Residual per mode as a fraction of the unshaped move's, modes as designed.
    pub residual: [f64; 2],
    /// The largest such fraction per mode with the modes 0.9 to 1.1 times
    /// their designed frequencies.
    pub worst: [f64; 2],
}

/// Frequency errors simulated: real over designed frequency.
pub const SHIFTS: [f64; 5] = [0.9, 0.95, 1.0, 1.05, 1.1];

fn spec() -> Spec {
    let (f1, z1, _) = MODES[0];
    let (f2, z2, _) = MODES[1];
    Spec::new(Mode::hertz(f1).with_damping(z1)).with_mode(Mode::hertz(f2).with_damping(z2))
}

fn plant(shift: f64) -> Result<Plant> {
    let modes = MODES
        .iter()
        .map(|&(f, z, g)| PlantMode::from_hertz(shift * f, z)?.with_gain(g))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    Ok(Plant::new(modes)?)
}

/// Designs the three shapers and simulates a 2 mm move in 40 ms with each.
pub fn run() -> Result<Vec<Row>> {
    let (f2, z2, _) = MODES[1];
    let two_hump = CurveSpec::humps(2, LIMIT);
    let designs = [
        (
            "two-hump EI for 50 Hz only",
            Spec::new(Mode::hertz(MODES[0].0).with_damping(MODES[0].1))
                .with_curve(two_hump.clone()),
        ),
        (
            "two-hump EI + zero at 110 Hz",
            spec().with_curve(two_hump.clone().with_zero(ZeroSpec {
                at: Frequency::Hertz(f2),
                damping: Some(z2),
            })),
        ),
        (
            "two-hump EI per mode, convolved",
            spec()
                .with_curve(two_hump)
                .with_multimode(Multimode::Convolve),
        ),
    ];
    let move_ = Command::trapezoid(2.0, 0.04, 0.01)?;
    designs
        .into_iter()
        .map(|(name, spec)| {
            let shaper = inshape::design(&spec)?.shaper;
            let ratios = SHIFTS
                .iter()
                .map(|&shift| residual_ratios(&plant(shift)?, &move_, &shaper))
                .collect::<Result<Vec<_>>>()?;
            let worst = |j: usize| ratios.iter().map(|r| r[j]).fold(0.0, f64::max);
            Ok(Row {
                name,
                residual: ratios[2],
                worst: [worst(0), worst(1)],
                shaper,
            })
        })
        .collect()
}

/// Residual per mode, shaped over unshaped (no output samples are needed).
fn residual_ratios(plant: &Plant, command: &Command, shaper: &Shaper) -> Result<[f64; 2]> {
    let plain = plant.response(command, 1e-4, 0.0)?.residuals();
    let shaped = plant
        .response(&command.shaped(shaper), 1e-4, 0.0)?
        .residuals();
    Ok([shaped[0] / plain[0], shaped[1] / plain[1]])
}

/// The report `main` prints.
pub fn report(rows: &[Row]) -> String {
    let mut out = format!(
        "{:<32} {:>8} {:>13} {:>9} {:>9} {:>11} {:>11}\n",
        "shaper", "impulses", "duration [ms]", "50 Hz", "110 Hz", "50 Hz ±10%", "110 Hz ±10%"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:<32} {:>8} {:>13.3} {:>7.2} % {:>7.2} % {:>9.2} % {:>9.2} %",
            r.name,
            r.shaper.len(),
            r.shaper.duration() * 1e3,
            100.0 * r.residual[0],
            100.0 * r.residual[1],
            100.0 * r.worst[0],
            100.0 * r.worst[1]
        );
    }
    out.push_str("(residual vibration after the move, % of the unshaped move's; ±10%: worst with both modes 0.9 to 1.1 times off)\n");
    out
}

fn main() {
    match run() {
        Ok(rows) => print!("{}", report(&rows)),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
