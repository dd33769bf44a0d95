//! Every number of docs/paper-reproduction.md, computed from the library.
//! Shared by the `reproduce_paper` example (which writes the document) and
//! tests/paper.rs (which checks the key numbers against the paper).

use std::f64::consts::PI;

use inshape::__bench::families;
use inshape::builtin::{self, BuiltinRequest, Family};
use inshape::sensitivity::{self, Curve};
use inshape::shaper::Shaper;
use inshape::sim::{self, Command, Plant, PlantMode, StiffnessSweep};

/// Result type of the reproduction.
pub type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// The paper's vibration limit for every EI shaper.
pub const LIMIT: f64 = 0.05;
/// Model angular frequency of shapers whose times are in periods.
pub const W0: f64 = 2.0 * PI;

/// A closed-form shaper of the paper and its check against the Dolph-Chebyshev form.
pub struct ClosedForm {
    /// Which equation.
    pub equation: &'static str,
    /// Name.
    pub name: &'static str,
    /// The shaper, times in periods.
    pub shaper: Shaper,
    /// Largest amplitude difference to `families::multi_hump_ei` (same n).
    pub chebyshev_difference: f64,
    /// Measured hump heights (V at every local maximum between the outer zeros).
    pub humps: Vec<(f64, f64)>,
    /// Measured zeros (ratio, V).
    pub zeros: Vec<(f64, f64)>,
}

/// Eqs. 3, 16 and 29 at V = 5 %.
pub fn closed_forms() -> Result<Vec<ClosedForm>> {
    let forms: [(&str, &str, Shaper, u32); 3] = [
        ("eq. 3", "EI", families::ei(LIMIT)?, 1),
        ("eq. 16", "two-hump EI", families::two_hump_ei(LIMIT)?, 2),
        (
            "eq. 29",
            "three-hump EI",
            families::three_hump_ei(LIMIT)?,
            3,
        ),
    ];
    forms
        .into_iter()
        .map(|(equation, name, shaper, n)| {
            let chebyshev = families::multi_hump_ei(n, LIMIT)?;
            let chebyshev_difference = shaper
                .amplitudes()
                .iter()
                .zip(chebyshev.amplitudes())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let curve = Curve::new(&shaper, W0, 0.0);
            let (lo, hi) = (0.3, 1.7);
            Ok(ClosedForm {
                equation,
                name,
                chebyshev_difference,
                humps: curve
                    .humps(lo, hi)
                    .iter()
                    .map(|e| (e.ratio, e.value))
                    .collect(),
                zeros: curve
                    .dips(lo, hi)
                    .iter()
                    .map(|e| (e.ratio, e.value))
                    .collect(),
                shaper,
            })
        })
        .collect()
}

/// The undamped shapers the paper compares, times in periods.
pub fn undamped() -> Result<Vec<(&'static str, Shaper)>> {
    Ok(vec![
        ("ZV", families::zv(0.0)?),
        ("ZVD", families::zvd(0.0)?),
        ("ZVDD", families::zvdd(0.0)?),
        ("ZVDDD", families::zvddd(0.0)?),
        ("EI", families::ei(LIMIT)?),
        ("two-hump EI", families::two_hump_ei(LIMIT)?),
        ("three-hump EI", families::three_hump_ei(LIMIT)?),
    ])
}

/// One row of the I(5 %) table.
pub struct InsensitivityRow {
    /// Shaper name.
    pub name: &'static str,
    /// Impulse count.
    pub impulses: usize,
    /// Duration, periods.
    pub duration: f64,
    /// I(5 %): band edges and width in normalised frequency.
    pub low: f64,
    /// See `low`.
    pub high: f64,
    /// `high - low`.
    pub width: f64,
}

/// I(5 %) of every undamped shaper (docs/mathematics.md definition).
pub fn insensitivity_table() -> Result<Vec<InsensitivityRow>> {
    Ok(undamped()?
        .into_iter()
        .map(|(name, s)| {
            let i = Curve::new(&s, W0, 0.0).insensitivity(LIMIT);
            InsensitivityRow {
                name,
                impulses: s.len(),
                duration: s.duration(),
                low: i.low,
                high: i.high,
                width: i.width,
            }
        })
        .collect())
}

/// Figure 4: the two-hump EI's vectors at the model frequency and at its
/// upper hump (angle `w t_i`, length `A_i`), with their resultants.
pub struct VectorDiagram {
    /// The shaper (eq. 16).
    pub shaper: Shaper,
    /// Normalised frequency of the upper hump.
    pub hump_ratio: f64,
    /// `|sum A_i exp(i 2 pi t_i)|` at the model frequency.
    pub resultant_model: f64,
    /// The same at the hump.
    pub resultant_hump: f64,
    /// Rotation `phi_i = (r - 1) 2 pi t_i` of each vector at the hump, degrees.
    pub rotations: Vec<f64>,
}

/// Figure 4 numbers.
pub fn vector_diagram() -> Result<VectorDiagram> {
    let shaper = families::two_hump_ei(LIMIT)?;
    let curve = Curve::new(&shaper, W0, 0.0);
    let hump = curve
        .humps(1.0, 1.6)
        .first()
        .map(|e| e.ratio)
        .ok_or("the two-hump EI has a hump above the model frequency")?;
    Ok(VectorDiagram {
        resultant_model: curve.value(1.0),
        resultant_hump: curve.value(hump),
        rotations: shaper
            .times()
            .iter()
            .map(|t| ((hump - 1.0) * W0 * t).to_degrees())
            .collect(),
        hump_ratio: hump,
        shaper,
    })
}

/// Damped exact multi-hump EI at V = 5 % (times in periods: 1 Hz).
pub fn exact_ei(humps: u32, zeta: f64) -> Result<inshape::Design> {
    Ok(builtin::builtin(
        &BuiltinRequest::new(Family::Ei(humps), 1.0).with_damping(zeta),
    )?)
}

/// Figure 6: zeros of the shaper's transfer function near the mode.
pub struct SplaneZeros {
    /// Shaper name.
    pub name: String,
    /// Damping it is designed for.
    pub zeta: f64,
    /// The shaper, times in periods.
    pub shaper: Shaper,
    /// Zeros with `|s| / w_m` in [0.3, 1.7]: (re, im) normalised, and the
    /// damping of the line through the origin they lie on.
    pub zeros: Vec<(f64, f64, f64)>,
}

/// Zeros of the undamped and damped (zeta = 0.1) two- and three-hump EI.
pub fn splane_zeros() -> Result<Vec<SplaneZeros>> {
    let mut out = Vec::new();
    for humps in [2, 3] {
        for zeta in [0.0, 0.1] {
            let shaper = exact_ei(humps, zeta)?.shaper;
            let zeros = inshape::__bench::sensitivity::shaper_zeros(&shaper, 0.3, 1.7)
                .iter()
                .map(|z| (z.re, z.im, z.damping))
                .collect();
            out.push(SplaneZeros {
                name: format!("{}-hump EI", if humps == 2 { "two" } else { "three" }),
                zeta,
                shaper,
                zeros,
            });
        }
    }
    Ok(out)
}

/// Figures 7 and 8: one shaper's stiffness sweep.
pub struct SweepCase {
    /// Shaper name.
    pub name: &'static str,
    /// The shaper, times in seconds (designed for 1 / (2 pi) Hz).
    pub shaper: Shaper,
    /// The sweep, exact (continuous-time) shaping of the unit step.
    pub sweep: StiffnessSweep,
    /// The envelope width with the step sampled at 1000 samples per period
    /// and shaped by `Shaper::apply` (what `inshape simulate` does).
    pub sampled_width: f64,
}

/// The paper's simulation: m = 1, k swept, unit step, shapers for 1/(2 pi) Hz.
pub fn stiffness_case(name: &'static str, periods: Shaper, k_max: f64) -> Result<SweepCase> {
    let f0 = 1.0 / (2.0 * PI);
    let shaper = periods.in_seconds(f0)?;
    // Stiffnesses 1, 1.1, ... up to k_max (inclusive).
    let count = ((k_max - 1.0) / 0.1 + 1e-9).floor() as usize + 1;
    let k: Vec<f64> = (0..count).map(|i| 1.0 + 0.1 * i as f64).collect();
    let step = Command::step(1.0)?;
    let sweep = sim::StiffnessSweep::run(1.0, 0.0, &k, &step.shaped(&shaper), 0.05)?;
    let sampled = step.shaped_sampled(&shaper, 2.0 * PI / k_max.sqrt() / 1000.0)?;
    let sampled_width = sim::StiffnessSweep::run(1.0, 0.0, &k, &sampled, 0.5)?
        .envelope
        .width();
    Ok(SweepCase {
        name,
        shaper,
        sweep,
        sampled_width,
    })
}

/// Figure 7 (ZVDD, two-hump EI, k in [1, 1.8]) and figure 8 (ZVDDD,
/// three-hump EI, k in [1, 2.1]).
pub fn figures_7_and_8() -> Result<[SweepCase; 4]> {
    Ok([
        stiffness_case("ZVDD", families::zvdd(0.0)?, 1.8)?,
        stiffness_case("two-hump EI", families::two_hump_ei(LIMIT)?, 1.8)?,
        stiffness_case("ZVDDD", families::zvddd(0.0)?, 2.1)?,
        stiffness_case("three-hump EI", families::three_hump_ei(LIMIT)?, 2.1)?,
    ])
}

/// Table 1 against the exact damped solution at one damping.
pub struct Table1Row {
    /// Hump count (2 or 3).
    pub humps: u32,
    /// Damping ratio.
    pub zeta: f64,
    /// Exact solution, times in periods.
    pub exact: Shaper,
    /// Table 1 as printed (amplitudes not normalised).
    pub fit: Shaper,
    /// Sum of the printed amplitudes.
    pub fit_sum: f64,
    /// Largest |A_fit - A_exact| (printed amplitudes).
    pub amplitude_difference: f64,
    /// Largest |t_fit - t_exact|, periods.
    pub time_difference: f64,
    /// Highest V of the normalised fit between the exact design's outer zeros.
    pub fit_max: f64,
    /// V of the normalised fit at the model frequency.
    pub fit_at_model: f64,
}

/// Table 1 rows at `zetas`.
pub fn table1(humps: u32, zetas: &[f64]) -> Result<Vec<Table1Row>> {
    zetas
        .iter()
        .map(|&zeta| {
            let design = exact_ei(humps, zeta)?;
            let exact = design.shaper;
            let fit = families::PaperFit::table1(humps, zeta)?;
            let diff = |a: Vec<f64>, b: Vec<f64>| {
                a.iter()
                    .zip(&b)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max)
            };
            let zeros: Vec<f64> = design.certificate.zeros.iter().map(|z| z.ratio).collect();
            let lo = zeros.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = zeros.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let curve = Curve::new(&fit.shaper, W0, zeta);
            Ok(Table1Row {
                humps,
                zeta,
                amplitude_difference: diff(fit.raw.amplitudes(), exact.amplitudes()),
                time_difference: diff(fit.raw.times(), exact.times()),
                fit_max: curve.max_on(lo, hi).1,
                fit_at_model: curve.value(1.0),
                fit_sum: fit.raw_sum,
                fit: fit.raw,
                exact,
            })
        })
        .collect()
}

/// `from, from + step, ..., to`.
pub fn grid(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = ((to - from) / step + 1e-9).floor() as usize;
    // Integer multiples, divided once, so 0.3 is 0.3 and not 0.30000000000000004.
    let scale = (1.0 / step).round();
    (0..=n)
        .map(|i| ((from * scale).round() + i as f64) / scale)
        .collect()
}

/// The largest of `f` over the rows, with the damping where it occurs.
pub fn worst(rows: &[Table1Row], f: impl Fn(&Table1Row) -> f64) -> (f64, f64) {
    rows.iter()
        .map(|r| (f(r), r.zeta))
        .fold(
            (f64::NEG_INFINITY, 0.0),
            |a, b| if b.0 > a.0 { b } else { a },
        )
}

/// The MACE stand-in: modes (Hz, damping, gain).
pub const MACE_MODES: [(f64, f64, f64); 3] =
    [(1.8, 0.02, 0.55), (2.25, 0.02, 0.35), (5.2, 0.01, 0.10)];
/// The frequency the two-hump EI is designed for: between the two modes near 2 Hz.
pub const MACE_DESIGN_HZ: f64 = 2.0;

/// Figure 9: frequency responses and residuals of the stand-in.
pub struct Mace {
    /// The plant.
    pub plant: Plant,
    /// The two-hump EI for 2 Hz, 2 % damping, times in seconds.
    pub shaper: Shaper,
    /// (Hz, |G| unshaped, |G| shaped) on a grid from 0.5 to 8 Hz.
    pub response: Vec<(f64, f64, f64)>,
    /// Per mode: V of the shaper at the mode, and the residual of a simulated
    /// step per mode as a fraction of the unshaped one.
    pub modes: Vec<(f64, f64, f64)>,
}

/// Figure 9 numbers.
pub fn mace() -> Result<Mace> {
    let shaper =
        builtin::builtin(&BuiltinRequest::new(Family::Ei(2), MACE_DESIGN_HZ).with_damping(0.02))?
            .shaper;
    let plant = Plant::new(
        MACE_MODES
            .iter()
            .map(|&(f, z, g)| PlantMode::from_hertz(f, z)?.with_gain(g))
            .collect::<std::result::Result<Vec<_>, _>>()?,
    )?;
    let response = grid(0.5, 8.0, 0.005)
        .into_iter()
        .map(|f| {
            let w = 2.0 * PI * f;
            (
                f,
                plant.frequency_response(w).norm(),
                plant.shaped_frequency_response(&shaper, w).norm(),
            )
        })
        .collect();
    let step = Command::step(1.0)?;
    let plain = plant.response(&step, 0.01, 0.0)?.residuals();
    let shaped = plant
        .response(&step.shaped(&shaper), 0.01, 0.0)?
        .residuals();
    let modes = MACE_MODES
        .iter()
        .zip(plain.iter().zip(&shaped))
        .map(|(&(f, z, _), (p, s))| (f, sensitivity::vibration(&shaper, 2.0 * PI * f, z), s / p))
        .collect();
    Ok(Mace {
        plant,
        shaper,
        response,
        modes,
    })
}
