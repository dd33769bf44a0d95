//! What a shaper must satisfy, derived from a validated spec alone: no
//! solver output enters here, so a solver cannot shrink what it is checked
//! against. The compiler calls [`requirements`] and builds the solvers'
//! models from its result, never the reverse.

use crate::spec::{
    Amplitudes, AtModel, CurveForm, CurveSpec, Frequency, FrequencyRange, Length, Minimize, Mode,
    Multimode, ValidSpec,
};

/// Everything a certificate checks; frequencies are ratios to the reference
/// mode unless stated otherwise, times are in reference periods.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Requirements {
    /// Damping of the reference mode (for the insensitivity).
    pub(crate) damping: f64,
    /// The limit at which the insensitivity is reported (the curve's or the
    /// first band's limit, 5 % otherwise).
    pub(crate) insensitivity_limit: f64,
    /// The `[curve]`'s humps and zeros, one per shaped mode of a curve with
    /// a limit.
    pub(crate) curves: Vec<CurveRequirement>,
    /// Residuals and derivatives that must vanish.
    pub(crate) pinned: Vec<Pinned>,
    /// Tolerance bands, each over its whole ratio and damping range.
    pub(crate) bands: Vec<BandRequirement>,
    /// What the amplitudes may be.
    pub(crate) amplitudes: AmplitudeRule,
    /// Every impulse time a multiple of this (a controller's sample
    /// period, `step_seconds`).
    pub(crate) sample_step: Option<f64>,
    /// Longest allowed duration (`[grid] max_duration` of a band spec).
    pub(crate) max_duration: Option<f64>,
    /// Longest allowed duration of a fixed-duration design
    /// (`minimize = "peak"` with `duration`).
    pub(crate) fixed_duration: Option<f64>,
    /// The impulse count the spec states (`[shaper] impulses`).
    pub(crate) impulses: Option<usize>,
}

/// A `[curve]` with humps, around one shaped mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CurveRequirement {
    /// Frequency of the shaped mode as a ratio to the reference mode (the
    /// ratios of the curve are to this mode).
    pub mode_ratio: f64,
    /// Damping of the shaped mode.
    pub damping: f64,
    /// V, the height of every hump.
    pub limit: f64,
    /// Humps below the mode's frequency.
    pub below: u32,
    /// Humps above it.
    pub above: u32,
    /// What sits at the mode's frequency.
    pub at_model: AtModel,
    /// How high the humps must be.
    pub heights: Heights,
}

/// How high a curve's humps must be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Heights {
    /// At the limit, within a relative 1e-9 (one design shapes the mode).
    AtLimit,
    /// At most the limit (`multimode = "convolve"`: the other modes'
    /// factors lower every hump of a mode's own factor).
    AtMost,
}

impl CurveRequirement {
    /// Zeros the layout puts below and above the mode (the one at the mode,
    /// if any, not counted).
    pub(crate) fn zeros_around(&self) -> (u32, u32) {
        match self.at_model {
            AtModel::Zero => (self.below, self.above),
            AtModel::Hump => (self.below + 1, self.above + 1),
        }
    }
}

/// A pinned condition: `d^order Q / dw^order = 0` at a ratio and damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pinned {
    /// Normalised frequency (to the reference mode).
    pub ratio: f64,
    /// Damping ratio of the condition.
    pub damping: f64,
    /// Derivative order (0: the residual itself).
    pub order: u32,
}

/// A tolerance band: V <= limit over a ratio range of its mode and a
/// damping range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BandRequirement {
    /// Frequency of the band's mode as a ratio to the reference mode.
    pub mode_ratio: f64,
    /// Lower edge, ratio to the band's own mode.
    pub low: f64,
    /// Upper edge, ratio to the band's own mode.
    pub high: f64,
    /// Lowest and highest damping (equal for the mode's own damping).
    pub damping: [f64; 2],
    /// The vibration limit over the band.
    pub limit: f64,
}

/// What the amplitudes may be (amplitudes normalised to unit sum).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum AmplitudeRule {
    /// Every amplitude >= 0.
    Positive,
    /// Any sign.
    Free,
    /// A band spec's `unity`: partial sums in [0, 1].
    PartialSums,
    /// A curve's `unity`: +1, -1, +1, ... in time order.
    Alternating,
    /// A convolved curve's `unity`: every amplitude +1 or -1.
    UnitMagnitude,
    /// Every amplitude in `[min, max]`.
    Bounded {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
}

impl AmplitudeRule {
    /// What the rule asks, in words.
    pub(crate) fn describe(self) -> String {
        match self {
            Self::Positive => "positive".into(),
            Self::Free => "any sign".into(),
            Self::PartialSums => "unity (partial sums in [0, 1])".into(),
            Self::Alternating => "unity (+1, -1, +1, ... in time order)".into(),
            Self::UnitMagnitude => "unity (every amplitude +1 or -1)".into(),
            Self::Bounded { min, max } => format!("in [{min}, {max}]"),
        }
    }
}

/// Everything `spec` asks of a shaper (docs/mathematics.md, "The
/// certificate"), from the spec alone.
pub(crate) fn requirements(spec: &ValidSpec) -> Requirements {
    crate::audit::derived();
    let reference = spec.reference();
    let f0 = reference.frequency;
    let curve = spec.curve.as_ref();
    let mut req = Requirements {
        damping: reference.damping,
        insensitivity_limit: curve
            .and_then(|c| c.limit)
            .or(spec.bands.first().map(|b| b.limit))
            .unwrap_or(0.05),
        curves: Vec::new(),
        pinned: Vec::new(),
        bands: spec.bands.iter().map(|b| band(spec, b)).collect(),
        amplitudes: amplitude_rule(spec),
        sample_step: None,
        max_duration: None,
        fixed_duration: None,
        impulses: spec
            .shaper
            .impulses
            .filter(|_| spec.shaper.multimode != Multimode::Convolve)
            .map(|n| n as usize),
    };
    if !spec.bands.is_empty() || spec.grid.is_some() {
        let grid = spec.grid_or_default();
        req.sample_step = matches!(grid.step, Length::Seconds(_)).then(|| grid.step.periods(f0));
        req.max_duration = Some(grid.max_duration.periods(f0));
    }
    req.fixed_duration = spec
        .objective
        .filter(|o| o.minimize == Minimize::Peak)
        .and_then(|o| o.duration)
        .map(|d| d.periods(f0));
    let Some(curve) = curve else {
        return req;
    };
    let (shaped, heights): (Vec<Mode>, Heights) = match spec.shaper.multimode {
        Multimode::Simultaneous => (vec![reference], Heights::AtLimit),
        Multimode::Convolve => (spec.modes.clone(), Heights::AtMost),
    };
    for m in shaped {
        let ratio = m.frequency / f0;
        if let (Some(limit), Some((below, above, at_model))) = (curve.limit, layout(curve.form)) {
            req.curves.push(CurveRequirement {
                mode_ratio: ratio,
                damping: m.damping,
                limit,
                below,
                above,
                at_model,
                heights,
            });
        }
        req.pinned
            .extend(pinned_conditions(curve, ratio, m.damping));
    }
    req.pinned.extend(curve.zeros.iter().map(|z| Pinned {
        ratio: match z.at {
            Frequency::Ratio(r) => r,
            Frequency::Hertz(f) => f / f0,
        },
        damping: z.damping.unwrap_or(reference.damping),
        order: 0,
    }));
    req
}

/// Humps below and above the model frequency and what sits at it: the
/// symmetric n-hump curve puts a zero at the model for even n and a hump
/// for odd n, with the rest split evenly; `None` for the derivative family.
pub(crate) fn layout(form: CurveForm) -> Option<(u32, u32, AtModel)> {
    match form {
        CurveForm::Humps(n) if n % 2 == 0 => Some((n / 2, n / 2, AtModel::Zero)),
        CurveForm::Humps(n) => Some(((n - 1) / 2, (n - 1) / 2, AtModel::Hump)),
        CurveForm::Skewed {
            below,
            above,
            at_model,
        } => Some((below, above, at_model)),
        CurveForm::Derivatives(_) => None,
    }
}

/// The curve's own pinned residuals for a mode at `ratio` (to the
/// reference): a zero at the model frequency, or the derivative family's
/// `d^j Q / dw^j = 0` for `j = 0..=k` (a hump at the model is the curve
/// rule's).
fn pinned_conditions(curve: &CurveSpec, ratio: f64, damping: f64) -> Vec<Pinned> {
    let orders = match (curve.form, layout(curve.form)) {
        (CurveForm::Derivatives(k), _) => 0..=k,
        (_, Some((_, _, AtModel::Zero))) => 0..=0,
        _ => return Vec::new(),
    };
    orders
        .map(|order| Pinned {
            ratio,
            damping,
            order,
        })
        .collect()
}

/// One `[[band]]` in ratios to its own mode.
fn band(spec: &ValidSpec, b: &crate::spec::Band) -> BandRequirement {
    let mode = spec.modes.get(b.mode).copied().unwrap_or(spec.reference());
    let [low, high] = match b.at {
        FrequencyRange::Ratio(r) => r,
        FrequencyRange::Hertz([lo, hi]) => [lo / mode.frequency, hi / mode.frequency],
    };
    BandRequirement {
        mode_ratio: mode.frequency / spec.reference().frequency,
        low,
        high,
        damping: b.damping.unwrap_or([mode.damping, mode.damping]),
        limit: b.limit,
    }
}

/// The spec's amplitude rule: `unity` means +1, -1, +1, ... with a
/// `[curve]` (every amplitude +-1 when convolved) and the convex relaxation
/// (partial sums in [0, 1]) on bands alone.
fn amplitude_rule(spec: &ValidSpec) -> AmplitudeRule {
    match spec.shaper.amplitudes {
        Amplitudes::Positive => AmplitudeRule::Positive,
        Amplitudes::Free => AmplitudeRule::Free,
        Amplitudes::Bounded { min, max } => AmplitudeRule::Bounded { min, max },
        Amplitudes::Unity if spec.curve.is_none() => AmplitudeRule::PartialSums,
        Amplitudes::Unity if spec.shaper.multimode == Multimode::Convolve => {
            AmplitudeRule::UnitMagnitude
        }
        Amplitudes::Unity => AmplitudeRule::Alternating,
    }
}
