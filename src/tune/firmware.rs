//! What firmware can run a tuned shaper (its configuration text is
//! `tune::config`'s). The limits are `firmware::limits`'s, from each
//! firmware's source.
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

use std::fmt;
use std::str::FromStr;

use crate::firmware::klipper::{FixedFamily, MainlineType};
use crate::firmware::limits::{CustomLimits, FORK_CUSTOM, FORK_MAX_DAMPING, RRF_CUSTOM};
use crate::shaper::Shaper;
use crate::Error;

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
    /// Every firmware, in the order errors list their names.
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

    /// Whether one shaper shapes every axis (RepRapFirmware's `M593
    /// P"custom"`), so that axes tuned together get one shared design.
    pub fn shapes_every_axis(self) -> bool {
        matches!(self, Firmware::Rrf | Firmware::Rrf35)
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

    /// How this firmware runs a shaper: `typed` (a mainline type at a
    /// frequency, or `None` for impulses) at damping ratio `damping`, with
    /// the impulses `shaper`; or why it cannot.
    pub fn runs(
        self,
        typed: Option<(MainlineType, f64)>,
        damping: f64,
        shaper: &Shaper,
    ) -> Result<Runs, String> {
        let as_type = typed.map(|(shaper_type, frequency_hz)| Runs::Type {
            shaper_type,
            frequency_hz,
            damping,
        });
        let impulses = || match self.custom_problem(shaper) {
            None => Ok(Runs::Impulses),
            Some(p) => Err(p),
        };
        match (self, typed, as_type) {
            (Firmware::Klipper, Some((t, _)), Some(runs)) => match t.problem(damping) {
                None => Ok(runs),
                Some(p) => Err(format!("mainline Klipper refuses it: {p}")),
            },
            (Firmware::Klipper, ..) => {
                Err("mainline Klipper runs only its named and parameterised families".into())
            }
            (Firmware::KlipperFork, Some((t, _)), Some(runs))
                if !t.has_arguments() && damping <= FORK_MAX_DAMPING =>
            {
                Ok(runs)
            }
            (Firmware::KlipperFork | Firmware::Rrf | Firmware::Rrf35, ..) => impulses(),
            (Firmware::Marlin, Some((t, _)), Some(runs))
                if t == (MainlineType::Named {
                    family: FixedFamily::Zv,
                }) && (0.0..1.0).contains(&damping) =>
            {
                Ok(runs)
            }
            (Firmware::Marlin, Some((t, _)), _) => {
                let family = t.family();
                let ei_note = match family {
                    FixedFamily::Ei | FixedFamily::TwoHumpEi | FixedFamily::ThreeHumpEi => {
                        "; Marlin's EI family is defined differently from Klipper's"
                    }
                    _ => "",
                };
                Err(format!(
                    "M593 runs only ZV; {t} needs Marlin's Fixed-Time Motion (M493, shaper {}), which inshape does not model{ei_note}",
                    family.name().to_ascii_uppercase()
                ))
            }
            (Firmware::Marlin, None, _) => Err("M593 runs only ZV, not custom impulses".into()),
        }
    }
}

impl Firmware {
    /// A firmware name as [`FromStr`] reads it, or `all` (`None`: every
    /// firmware, as [`TuneOptions::firmware`](crate::tune::TuneOptions::firmware)
    /// takes it).
    pub fn choice(s: &str) -> Result<Option<Firmware>, Error> {
        if s == EVERY_FIRMWARE {
            return Ok(None);
        }
        s.parse().map(Some).map_err(|_| Error::Usage {
            message: format!(
                "unknown firmware `{s}`; use one of {}, or {EVERY_FIRMWARE}",
                FIRMWARE_NAMES.join(", ")
            ),
            help: format!(
                "give `firmware` = {}, or \"{EVERY_FIRMWARE}\" for what each gets",
                FIRMWARE_NAMES.map(|n| format!("\"{n}\"")).join(", ")
            ),
        })
    }

    /// The name of a choice ([`Self::choice`]'s inverse).
    pub fn choice_name(choice: Option<Firmware>) -> &'static str {
        choice.map_or(EVERY_FIRMWARE, Firmware::name)
    }
}

/// The firmware choice that asks for every firmware: what each gets and no
/// configuration text.
const EVERY_FIRMWARE: &str = "all";

impl fmt::Display for Firmware {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Firmware {
    type Err = Error;

    /// A firmware's [`name`](Firmware::name), or `klipper-mainline` (mainline Klipper).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "klipper-mainline" {
            return Ok(Firmware::Klipper);
        }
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
