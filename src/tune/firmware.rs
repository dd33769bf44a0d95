//! What firmware can run a tuned shaper, and its configuration lines. The
//! limits are [`crate::firmware::limits`]'s, from each firmware's source.
//!
//! - **Klipper (mainline)**: its named families and, since March 2026, the
//!   parameterised `mzv(n=N, t=T)` and `ei(v_tol=V)` (`shaper_type_x`,
//!   `shaper_freq_x`, `damping_ratio_x` up to each family's maximum); at
//!   most 10 impulses; no custom impulses.
//! - **Klipper fork with custom shapers** (dmbutyugin/klipper, branch
//!   advanced-features): the named families without arguments (damping
//!   ratio up to 0.25) and custom shapers of at most 5 impulses, every
//!   `|A| >= 0.001`, a duration of 0.001 to 0.2 s (`shaper_type_x: custom`,
//!   `shaper_a_x`, `shaper_t_x`).
//! - **RepRapFirmware 3.6+** and **3.4/3.5**: `M593 P"custom"` with 2 to 5
//!   impulses (the two versions read `H` and `T` differently). Their named
//!   shapers are defined differently from Klipper's, so every candidate is
//!   written as a custom shaper.
//! - **Marlin**: `M593` runs ZV (any damping). The Fixed-Time Motion option
//!   (`M493`) has more shapers of its own definitions on a 1 ms grid, which
//!   are not modelled.

use std::fmt::{self, Write};
use std::str::FromStr;

use crate::export::ExportError;
use crate::firmware::klipper::{plain_decimal, FixedFamily, MainlineType, ARGUMENT_DECIMALS};
use crate::firmware::limits::{CustomLimits, FORK_CUSTOM, FORK_MAX_DAMPING, RRF_CUSTOM};
use crate::shaper::Shaper;
use crate::tune::result::Candidate;
use crate::Error;

pub use crate::firmware::Axis;

/// The firmware that runs the result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub enum Firmware {
    /// Mainline Klipper: named and parameterised families.
    #[default]
    Klipper,
    /// The Klipper fork with custom shapers.
    KlipperFork,
    /// RepRapFirmware 3.6 or later.
    Rrf,
    /// RepRapFirmware 3.4 and 3.5 (`H` cumulative, `T` durations).
    Rrf35,
    /// Marlin: `M593` ZV.
    Marlin,
}

/// Firmware names on the command line, in [`Firmware::ALL`] order.
pub const FIRMWARE_NAMES: [&str; 5] = ["klipper", "klipper-fork", "rrf", "rrf35", "marlin"];

/// Decimals of a written shaper frequency, Hz; the measures are of the
/// written frequency.
pub const FREQUENCY_DECIMALS: usize = 2;

/// How a firmware runs a candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Runs {
    /// As a shaper type by name (or with arguments) at a frequency and
    /// damping ratio.
    Type {
        /// The type.
        shaper_type: MainlineType,
        /// Shaper frequency, Hz.
        frequency_hz: f64,
        /// Damping ratio.
        damping: f64,
    },
    /// As its impulses, a custom shaper.
    Impulses,
}

impl Firmware {
    /// Every firmware, in the order of [`FIRMWARE_NAMES`].
    pub const ALL: [Firmware; 5] = [
        Firmware::Klipper,
        Firmware::KlipperFork,
        Firmware::Rrf,
        Firmware::Rrf35,
        Firmware::Marlin,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        FIRMWARE_NAMES[self as usize]
    }

    /// What this firmware accepts as custom impulses (`None`: no custom
    /// shapers).
    pub fn custom_limits(self) -> Option<CustomLimits> {
        match self {
            Firmware::KlipperFork => Some(FORK_CUSTOM),
            Firmware::Rrf | Firmware::Rrf35 => Some(RRF_CUSTOM),
            Firmware::Klipper | Firmware::Marlin => None,
        }
    }

    /// Whether this firmware runs custom shapers at all.
    pub fn runs_custom(self) -> bool {
        self.custom_limits().is_some()
    }

    /// Why this firmware cannot run `shaper` as a custom shaper, if it cannot.
    pub fn custom_problem(self, shaper: &Shaper) -> Option<String> {
        let Some(limits) = self.custom_limits() else {
            return Some(format!(
                "{} runs only its named shaper families, not custom impulses",
                self.name()
            ));
        };
        let (t, a) = (shaper.times(), shaper.amplitudes());
        if let Some(problem) = limits.problem(&t, &a) {
            return Some(problem);
        }
        let head: f64 = a[..a.len() - 1].iter().sum();
        (matches!(self, Firmware::Rrf | Firmware::Rrf35) && head >= 1.0)
            .then(|| format!("the amplitudes but the last sum to {head}, not below 1"))
    }

    /// How this firmware runs `candidate`, or why it cannot.
    pub fn runs(self, candidate: &Candidate) -> Result<Runs, String> {
        let typed = match (candidate.shaper_type, candidate.frequency_hz) {
            (Some(shaper_type), Some(frequency_hz)) => Some(Runs::Type {
                shaper_type,
                frequency_hz,
                damping: candidate.damping,
            }),
            _ => None,
        };
        let impulses = || {
            let shaper = candidate
                .to_shaper()
                .ok_or_else(|| "its impulses are not a valid shaper".to_string())?;
            match self.custom_problem(&shaper) {
                None => Ok(Runs::Impulses),
                Some(p) => Err(p),
            }
        };
        match (self, typed) {
            (Firmware::Klipper, Some(Runs::Type { shaper_type, .. })) => {
                match shaper_type.problem(candidate.damping) {
                    None => Ok(typed.unwrap_or(Runs::Impulses)),
                    Some(p) => Err(format!("mainline Klipper refuses it: {p}")),
                }
            }
            (Firmware::Klipper, _) => {
                Err("mainline Klipper runs only its named and parameterised families".into())
            }
            (Firmware::KlipperFork, Some(Runs::Type { shaper_type, .. }))
                if !shaper_type.has_arguments() && candidate.damping <= FORK_MAX_DAMPING =>
            {
                Ok(typed.unwrap_or(Runs::Impulses))
            }
            (Firmware::KlipperFork | Firmware::Rrf | Firmware::Rrf35, _) => impulses(),
            (Firmware::Marlin, Some(Runs::Type { shaper_type, .. }))
                if shaper_type
                    == (MainlineType::Named {
                        family: FixedFamily::Zv,
                    })
                    && (0.0..1.0).contains(&candidate.damping) =>
            {
                Ok(typed.unwrap_or(Runs::Impulses))
            }
            (Firmware::Marlin, _) => Err(
                "Marlin's M593 runs ZV only (Fixed-Time Motion's M493 shapers are not modelled)"
                    .into(),
            ),
        }
    }
}

impl fmt::Display for Firmware {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Firmware {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Firmware::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| Error::Usage {
                message: format!(
                    "unknown firmware `{s}`; use one of {}",
                    FIRMWARE_NAMES.join(", ")
                ),
                help: format!(
                    "give `firmware` = {}",
                    FIRMWARE_NAMES.map(|n| format!("\"{n}\"")).join(", ")
                ),
            })
    }
}

/// `shaper` (unit sum) reduced until `limits` allow it: impulses below the
/// smallest amplitude, and the smallest impulses beyond the most allowed,
/// are merged into their nearer neighbour at the amplitude-weighted time
/// (which keeps the sum and the centroid). `None` if nothing is left. The
/// caller re-certifies the result.
pub fn fit(limits: &CustomLimits, shaper: &Shaper) -> Option<Shaper> {
    let mut imps: Vec<(f64, f64)> = shaper
        .impulses()
        .iter()
        .map(|i| (i.time, i.amplitude))
        .collect();
    loop {
        let smallest = (0..imps.len()).min_by(|&a, &b| imps[a].1.total_cmp(&imps[b].1))?;
        let too_small = imps[smallest].1 < limits.min_amplitude;
        if imps.len() < 2 || (!too_small && imps.len() <= limits.max_impulses) {
            break;
        }
        let k = smallest;
        let j = match (k.checked_sub(1), (k + 1 < imps.len()).then_some(k + 1)) {
            (Some(l), Some(r)) if imps[r].0 - imps[k].0 < imps[k].0 - imps[l].0 => r,
            (Some(l), _) => l,
            (None, Some(r)) => r,
            (None, None) => break,
        };
        let a = imps[k].1 + imps[j].1;
        let t = (imps[k].0 * imps[k].1 + imps[j].0 * imps[j].1) / a;
        imps[j] = (t, a);
        imps.remove(k);
    }
    let start = imps.first()?.0;
    let (t, a): (Vec<f64>, Vec<f64>) = imps.iter().map(|&(t, a)| (t - start, a)).unzip();
    Shaper::from_parts(&t, &a).ok()?.normalized().ok()
}

/// `firmware` cannot run a shaper, for `reason`.
fn refused(firmware: Firmware, reason: String) -> Error {
    ExportError::Firmware {
        firmware: firmware.name(),
        reason,
    }
    .into()
}

/// The configuration lines of a tune candidate on `firmware`, for `axis`;
/// a candidate the firmware cannot run is [`ExportError::Firmware`] (as a
/// design's export in that firmware's format is).
pub fn candidate_config(
    firmware: Firmware,
    axis: Axis,
    candidate: &Candidate,
) -> Result<String, Error> {
    let runs = firmware
        .runs(candidate)
        .map_err(|reason| refused(firmware, reason))?;
    let x = axis.key();
    let up = x.to_ascii_uppercase();
    let mut out = String::new();
    let shaper = candidate
        .to_shaper()
        .ok_or_else(|| refused(firmware, "its impulses are not a valid shaper".into()))?;
    let imps = shaper.impulses();
    match (firmware, runs) {
        (
            Firmware::Klipper | Firmware::KlipperFork,
            Runs::Type {
                shaper_type,
                frequency_hz,
                damping,
            },
        ) => {
            let freq = plain_decimal(frequency_hz, FREQUENCY_DECIMALS);
            let zeta = plain_decimal(damping, ARGUMENT_DECIMALS);
            let _ = writeln!(out, "[input_shaper]");
            let _ = writeln!(out, "shaper_type_{x}: {}", shaper_type.config_value());
            let _ = writeln!(out, "shaper_freq_{x}: {freq}");
            let _ = writeln!(out, "damping_ratio_{x}: {zeta}");
            let value = shaper_type.gcode_value();
            let value = if shaper_type.has_arguments() {
                format!("\"{value}\"")
            } else {
                value
            };
            let _ = writeln!(
                out,
                "# at run time: SET_INPUT_SHAPER SHAPER_TYPE_{up}={value} SHAPER_FREQ_{up}={freq} DAMPING_RATIO_{up}={zeta}"
            );
        }
        (
            Firmware::Marlin,
            Runs::Type {
                frequency_hz,
                damping,
                ..
            },
        ) => {
            let _ = writeln!(
                out,
                "M593 {up} F{} D{}",
                plain_decimal(frequency_hz, FREQUENCY_DECIMALS),
                plain_decimal(damping, ARGUMENT_DECIMALS)
            );
        }
        (Firmware::KlipperFork, _) => {
            let a: Vec<String> = imps.iter().map(|i| format!("{:.9}", i.amplitude)).collect();
            let t: Vec<String> = imps.iter().map(|i| format!("{:.9}", i.time)).collect();
            let _ = writeln!(
                out,
                "# For a Klipper fork with custom shapers (dmbutyugin/klipper)"
            );
            let _ = writeln!(out, "[input_shaper]");
            let _ = writeln!(out, "shaper_type_{x}: custom");
            let _ = writeln!(out, "shaper_a_{x}: {}", a.join(", "));
            let _ = writeln!(out, "shaper_t_{x}: {}", t.join(", "));
        }
        (Firmware::Rrf, _) => {
            let h: Vec<String> = imps[..imps.len() - 1]
                .iter()
                .map(|i| format!("{:.7}", i.amplitude))
                .collect();
            let t: Vec<String> = imps[1..].iter().map(|i| format!("{:.7}", i.time)).collect();
            let _ = writeln!(
                out,
                "; RepRapFirmware 3.6 or later: H = amplitudes of all impulses but the last, T = delays [s] of all impulses but the first"
            );
            let _ = writeln!(out, "M593 P\"custom\" H{} T{}", h.join(":"), t.join(":"));
        }
        (Firmware::Rrf35, _) => {
            let mut sum = 0.0;
            let h: Vec<String> = imps[..imps.len() - 1]
                .iter()
                .map(|i| {
                    sum += i.amplitude;
                    format!("{sum:.7}")
                })
                .collect();
            let t: Vec<String> = imps
                .windows(2)
                .map(|w| format!("{:.7}", w[1].time - w[0].time))
                .collect();
            let _ = writeln!(
                out,
                "; RepRapFirmware 3.4/3.5: H = cumulative amplitudes of all impulses but the last, T = durations [s] between consecutive impulses"
            );
            let _ = writeln!(out, "M593 P\"custom\" H{} T{}", h.join(":"), t.join(":"));
        }
        (Firmware::Klipper | Firmware::Marlin, Runs::Impulses) => {
            return Err(refused(firmware, "it runs no custom impulses".into()))
        }
    }
    Ok(out)
}
