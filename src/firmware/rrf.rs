//! RepRapFirmware's named input shapers (3.4 and later), from the M593
//! documentation and the firmware's definitions:
//!
//! - `zvd`, `zvdd`, `zvddd`: the damped ZV^k closed forms (binomial
//!   amplitudes in `K = exp(-zeta pi / sqrt(1 - zeta^2))`, impulses half a
//!   damped period apart), i.e. [`families::zvd_family`];
//! - `mzv`: Klipper's MZV ([`families::mzv`]);
//! - `ei2`, `ei3`: the paper's Table 1 polynomials, with two differences
//!   from the paper: the times multiply the *damped* period (the paper's are
//!   in undamped periods) and the last amplitude is 1 minus the others (the
//!   table's do not sum to 1).
//!
//! There is no `zv` or `ei` in RepRapFirmware. The default damping is 0.1.

use crate::families;
use crate::shaper::{Impulse, Shaper};
use crate::Error;

/// The `M593 P"custom"` line of RepRapFirmware 3.6 and later for
/// `impulses` (times from 0, amplitudes summing to 1): `H` the amplitude of
/// every impulse but the last (the firmware sets the last to 1 minus their
/// sum), `T` the delay of every impulse but the first, 7 decimals (it
/// stores single-precision floats). The caller has checked the count.
pub(crate) fn custom_line(impulses: &[Impulse]) -> String {
    let n = impulses.len();
    let h: Vec<String> = impulses[..n.saturating_sub(1)]
        .iter()
        .map(|i| format!("{:.7}", i.amplitude))
        .collect();
    let t: Vec<String> = impulses
        .iter()
        .skip(1)
        .map(|i| format!("{:.7}", i.time))
        .collect();
    format!("M593 P\"custom\" H{} T{}", h.join(":"), t.join(":"))
}

/// The `M593 P"custom"` line of RepRapFirmware 3.4 and 3.5, which read the
/// letters differently: `H` the cumulative amplitudes `A_1 + ... + A_k` of
/// every impulse but the last (the last completes 1), `T` the durations
/// between consecutive impulses.
pub(crate) fn custom_line_35(impulses: &[Impulse]) -> String {
    let n = impulses.len();
    let mut sum = 0.0;
    let h: Vec<String> = impulses[..n.saturating_sub(1)]
        .iter()
        .map(|i| {
            sum += i.amplitude;
            format!("{sum:.7}")
        })
        .collect();
    let t: Vec<String> = impulses
        .windows(2)
        .map(|w| format!("{:.7}", w[1].time - w[0].time))
        .collect();
    format!("M593 P\"custom\" H{} T{}", h.join(":"), t.join(":"))
}

/// `M593` without `S`: damping 0.1.
pub(crate) const DEFAULT_DAMPING: f64 = 0.1;

/// A named RepRapFirmware shaper.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RrfShaper {
    /// `zvd`.
    Zvd,
    /// `zvdd`.
    Zvdd,
    /// `zvddd`.
    Zvddd,
    /// `mzv`.
    Mzv,
    /// `ei2`.
    Ei2,
    /// `ei3`.
    Ei3,
}

/// The names, as `M593 P"..."` takes them.
pub(crate) const RRF_SHAPER_NAMES: [&str; 6] = ["zvd", "zvdd", "zvddd", "mzv", "ei2", "ei3"];

impl RrfShaper {
    /// Every named shaper, in the order RepRapFirmware lists them.
    pub const ALL: [RrfShaper; 6] = [
        RrfShaper::Zvd,
        RrfShaper::Zvdd,
        RrfShaper::Zvddd,
        RrfShaper::Mzv,
        RrfShaper::Ei2,
        RrfShaper::Ei3,
    ];

    /// The firmware's name.
    pub fn name(self) -> &'static str {
        RRF_SHAPER_NAMES[Self::ALL.iter().position(|&s| s == self).unwrap_or(0)]
    }

    /// The shaper of a name (case-insensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        let lower = name.to_ascii_lowercase();
        Self::ALL.into_iter().find(|s| s.name() == lower)
    }
}

/// The shaper RepRapFirmware runs for `M593 P"<kind>" F<frequency_hz>
/// S<damping>`: times in seconds, amplitudes summing to 1.
pub fn shaper(kind: RrfShaper, frequency_hz: f64, damping: f64) -> Result<Shaper, Error> {
    let periods = match kind {
        RrfShaper::Zvd => families::zvd_family(1, damping)?,
        RrfShaper::Zvdd => families::zvd_family(2, damping)?,
        RrfShaper::Zvddd => families::zvd_family(3, damping)?,
        RrfShaper::Mzv => families::mzv(damping)?,
        RrfShaper::Ei2 => table1_on_damped_period(2, damping)?,
        RrfShaper::Ei3 => table1_on_damped_period(3, damping)?,
    };
    Ok(periods.in_seconds(frequency_hz)?)
}

/// Table 1 with times scaled by the damped period and the last amplitude
/// completing the sum to 1.
fn table1_on_damped_period(humps: u32, damping: f64) -> Result<Shaper, Error> {
    let raw = families::PaperFit::table1(humps, damping)?.raw;
    let stretch = 1.0 / (1.0 - damping * damping).sqrt();
    let times: Vec<f64> = raw.times().iter().map(|t| t * stretch).collect();
    let mut a = raw.amplitudes();
    let n = a.len();
    a[n - 1] = 1.0 - a[..n - 1].iter().sum::<f64>();
    Ok(Shaper::from_parts(&times, &a)?)
}
