//! What firmware can run a tuned shaper (its configuration text is
//! [`crate::tune::config`]'s).
//!
//! - **Klipper (mainline)**: the fixed families only (`shaper_type_x`,
//!   `shaper_freq_x`, `damping_ratio_x`).
//! - **Klipper fork with custom shapers** (dmbutyugin/klipper): any shaper
//!   of at most 5 impulses with every `|A| >= 0.001` and a duration of
//!   0.001 to 0.2 s (`shaper_type_x: custom`, `shaper_a_x`, `shaper_t_x`),
//!   the same lines as `inshape design --format klipper-fork`.
//! - **RepRapFirmware 3.6+**: `M593 P"custom"` with at most 5 impulses, as
//!   `--format rrf` writes it. Its named shapers are defined differently from
//!   Klipper's, so fixed families are written as custom shapers too.
//! - **Marlin**: the fixed families only: `M593` runs ZV; the Fixed-Time
//!   Motion option (`M493`) has ZV, ZVD, ZVDD, ZVDDD, EI, 2HEI, 3HEI and MZV,
//!   with its own definitions of the EI family.

use std::fmt;
use std::str::FromStr;

use crate::export::RRF_MAX_IMPULSES;
use crate::shaper::Shaper;
use crate::Error;

pub(crate) use crate::firmware::klipper::{
    FORK_MAX_DURATION, FORK_MAX_IMPULSES, FORK_MIN_AMPLITUDE, FORK_MIN_DURATION,
};

/// The firmware that runs the result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Firmware {
    /// Mainline Klipper: fixed families only.
    #[default]
    Klipper,
    /// The Klipper fork with custom shapers.
    KlipperFork,
    /// RepRapFirmware 3.6 or later.
    Rrf,
    /// Marlin: fixed families only.
    Marlin,
}

/// Firmware names on the command line.
pub const FIRMWARE_NAMES: [&str; 4] = ["klipper", "klipper-fork", "rrf", "marlin"];

impl Firmware {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Firmware::Klipper => FIRMWARE_NAMES[0],
            Firmware::KlipperFork => FIRMWARE_NAMES[1],
            Firmware::Rrf => FIRMWARE_NAMES[2],
            Firmware::Marlin => FIRMWARE_NAMES[3],
        }
    }

    /// Whether this firmware runs custom shapers at all.
    pub fn runs_custom(self) -> bool {
        matches!(self, Firmware::KlipperFork | Firmware::Rrf)
    }

    /// Why this firmware cannot run `shaper` as a custom shaper, if it cannot.
    pub fn custom_problem(self, shaper: &Shaper) -> Option<String> {
        let imps = shaper.impulses();
        match self {
            Firmware::Klipper | Firmware::Marlin => Some(format!(
                "{} runs only its fixed shaper families",
                self.name()
            )),
            Firmware::KlipperFork => {
                if imps.len() > FORK_MAX_IMPULSES {
                    return Some(format!(
                        "it has {} impulses; the fork runs at most {FORK_MAX_IMPULSES}",
                        imps.len()
                    ));
                }
                if let Some(k) = imps
                    .iter()
                    .position(|i| i.amplitude.abs() < FORK_MIN_AMPLITUDE)
                {
                    return Some(format!(
                        "impulse {} has amplitude {:.2e}, below {FORK_MIN_AMPLITUDE}",
                        k + 1,
                        imps[k].amplitude
                    ));
                }
                let d = shaper.duration();
                (imps.len() > 1 && !(FORK_MIN_DURATION..=FORK_MAX_DURATION).contains(&d)).then(|| {
                    format!("its duration {d:.4} s is outside {FORK_MIN_DURATION} to {FORK_MAX_DURATION} s")
                })
            }
            Firmware::Rrf => {
                if imps.len() > RRF_MAX_IMPULSES || imps.len() < 2 {
                    return Some(format!(
                        "it has {} impulses; RepRapFirmware takes 2 to {RRF_MAX_IMPULSES}",
                        imps.len()
                    ));
                }
                let head: f64 = imps[..imps.len() - 1].iter().map(|i| i.amplitude).sum();
                (head >= 1.0)
                    .then(|| format!("the amplitudes but the last sum to {head}, not below 1"))
            }
        }
    }

    /// `shaper` (unit sum) reduced until this firmware can run it: impulses
    /// below the fork's smallest amplitude, and for RepRapFirmware and the
    /// fork the smallest impulses beyond five, are merged into their nearer neighbour
    /// at the amplitude-weighted time (which keeps the sum and the centroid).
    /// The caller re-certifies the result.
    pub fn fit(self, shaper: &Shaper) -> Option<Shaper> {
        let mut imps: Vec<(f64, f64)> = shaper
            .impulses()
            .iter()
            .map(|i| (i.time, i.amplitude))
            .collect();
        let max_len = match self {
            Firmware::Rrf => RRF_MAX_IMPULSES,
            Firmware::KlipperFork => FORK_MAX_IMPULSES,
            _ => usize::MAX,
        };
        loop {
            let smallest = (0..imps.len()).min_by(|&a, &b| imps[a].1.total_cmp(&imps[b].1))?;
            let too_small = imps[smallest].1 < FORK_MIN_AMPLITUDE;
            if imps.len() < 2 || (!too_small && imps.len() <= max_len) {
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
}

impl fmt::Display for Firmware {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Firmware {
    type Err = Error;

    /// A name of [`FIRMWARE_NAMES`], or `klipper-mainline` (mainline Klipper).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "klipper-mainline" {
            return Ok(Firmware::Klipper);
        }
        [
            Firmware::Klipper,
            Firmware::KlipperFork,
            Firmware::Rrf,
            Firmware::Marlin,
        ]
        .into_iter()
        .find(|f| f.name() == s)
        .ok_or_else(|| Error::Usage {
            message: format!(
                "unknown firmware `{s}`; use one of {}",
                FIRMWARE_NAMES.join(", ")
            ),
            help: "give `firmware` = \"klipper\", \"klipper-fork\", \"rrf\" or \"marlin\"".into(),
        })
    }
}
