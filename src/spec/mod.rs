//! Spec format v1: the declarative description of the shaper a user wants.
//!
//! A [`Spec`] is what a spec file says, as Rust values: build it with the
//! constructors here, or parse a TOML file with [`parse`] / [`load`]. Either
//! way [`Spec::validate`] holds it to the same rules (docs/spec.md), and
//! every error is a [`SpecError`] naming the key (and, from a file, the line and
//! column) with a hint how to fix it. `docs/spec.md` documents every key.
//!
//! ```
//! use inshape::spec::{CurveSpec, Mode, Spec};
//! let spec = Spec::new(Mode::hertz(50.0).with_damping(0.1)).with_curve(CurveSpec::humps(2, 0.05));
//! spec.validate().unwrap();
//! ```

mod error;
mod parse;
mod validate;

pub(crate) use crate::readable::number;
pub use error::{SpecError, SpecErrorCode};
pub use parse::{load, parse};
pub(crate) use validate::{MAX_FREQUENCY, MAX_GRID_POINTS, MAX_HUMPS, MIN_FREQUENCY};

use serde::{Deserialize, Serialize};

/// A whole spec.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spec {
    /// Optional display name.
    pub name: Option<String>,
    /// Optional free text.
    pub description: Option<String>,
    /// One or more modes; the first is the reference mode.
    pub modes: Vec<Mode>,
    /// Impulse and amplitude options.
    pub shaper: ShaperOptions,
    /// Exact sensitivity-curve features (the Newton path).
    pub curve: Option<CurveSpec>,
    /// Tolerance bands (the conic path).
    pub bands: Vec<Band>,
    /// Timing grid for bands; `None` takes the defaults and is required to be
    /// `None` for curve-only specs.
    pub grid: Option<Grid>,
    /// Objective for bands; `None` means minimum duration.
    pub objective: Option<Objective>,
    /// Solver choice and tolerance.
    pub solver: SolverOptions,
}

/// A vibration mode: natural frequency in Hz and damping ratio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Natural (undamped) frequency, Hz, > 0.
    pub frequency: f64,
    /// Damping ratio, `0 <= damping < 1`.
    pub damping: f64,
}

impl Mode {
    /// An undamped mode of `frequency` Hz; add the damping ratio with
    /// [`Mode::with_damping`], so that the two numbers cannot trade places.
    ///
    /// ```
    /// use inshape::spec::Mode;
    /// let mode = Mode::hertz(50.0).with_damping(0.1);
    /// assert_eq!((mode.frequency, mode.damping), (50.0, 0.1));
    /// ```
    pub fn hertz(frequency: f64) -> Self {
        Self {
            frequency,
            damping: 0.0,
        }
    }

    /// The same mode with damping ratio `damping` (`0 <= damping < 1`).
    pub fn with_damping(self, damping: f64) -> Self {
        Self { damping, ..self }
    }

    /// A mode of `frequency` Hz (first) and damping ratio `damping`
    /// (second); `Mode::hertz(frequency).with_damping(damping)` reads the
    /// same without relying on the order. A swapped call fails
    /// [`Spec::validate`] unless both numbers are below 1.
    pub fn new(frequency: f64, damping: f64) -> Self {
        Self::hertz(frequency).with_damping(damping)
    }
}

/// `[shaper]`: impulse count and amplitude constraints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct ShaperOptions {
    /// Impulse count for the exact path (a check of the derived count).
    pub impulses: Option<u32>,
    /// Amplitude constraints.
    pub amplitudes: Amplitudes,
    /// How several modes are handled.
    pub multimode: Multimode,
}

/// `amplitudes`: what impulse amplitudes may be.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub enum Amplitudes {
    /// All amplitudes >= 0 (default).
    #[default]
    Positive,
    /// Any sign.
    Free,
    /// Exact path: amplitudes fixed to +1, -1, +1, ...; bands: `|A_k| <= 1`
    /// with partial sums in `[0, 1]`.
    Unity,
    /// Every amplitude in `[min, max]`.
    Bounded {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
}

/// `multimode`: how a `[curve]` treats several modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Multimode {
    /// One design: the curve shapes the reference mode; other modes are
    /// handled by `[[curve.zero]]` or bands (default).
    #[default]
    Simultaneous,
    /// The curve is designed for every mode and the shapers are convolved.
    Convolve,
}

/// `[curve]`: exact sensitivity-curve features.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurveSpec {
    /// Which family of curve.
    pub form: CurveForm,
    /// V: the height of every hump (required with humps, absent with derivatives).
    pub limit: Option<f64>,
    /// Extra pinned zeros.
    pub zeros: Vec<ZeroSpec>,
}

impl CurveSpec {
    /// Symmetric n-hump EI at vibration limit `limit`.
    pub fn humps(humps: u32, limit: f64) -> Self {
        Self {
            form: CurveForm::Humps(humps),
            limit: Some(limit),
            zeros: Vec::new(),
        }
    }

    /// Skewed EI: humps below and above the model frequency, and what sits at it.
    pub fn skewed(below: u32, above: u32, at_model: AtModel, limit: f64) -> Self {
        Self {
            form: CurveForm::Skewed {
                below,
                above,
                at_model,
            },
            limit: Some(limit),
            zeros: Vec::new(),
        }
    }

    /// The ZV/ZVD^k family: R and its first `k` frequency derivatives vanish.
    pub fn derivatives(k: u32) -> Self {
        Self {
            form: CurveForm::Derivatives(k),
            limit: None,
            zeros: Vec::new(),
        }
    }

    /// Adds a pinned zero.
    pub fn with_zero(mut self, zero: ZeroSpec) -> Self {
        self.zeros.push(zero);
        self
    }

    /// The size of the curve's exact system (docs/mathematics.md): how many
    /// impulses make it square, and its equation and unknown counts.
    pub(crate) fn counts(&self, unity: bool) -> SystemCounts {
        let (pinned_pairs, frequencies) = match self.form {
            // 2n + 1 features, one of them pinned at the model frequency.
            CurveForm::Humps(_) | CurveForm::Skewed { .. } => {
                let n = self.hump_count() as usize;
                (2 * n + 1, 2 * n)
            }
            CurveForm::Derivatives(k) => (k as usize + 1, 0),
        };
        let equations = usize::from(!unity) + 2 * (pinned_pairs + self.zeros.len());
        // Unknowns: N amplitudes (none with unity) + N - 1 times + frequencies.
        let free = equations - frequencies;
        let impulses = if unity { free + 1 } else { free.div_ceil(2) };
        SystemCounts {
            impulses,
            equations,
            frequencies,
        }
    }

    /// Number of humps of the curve (0 for the derivative family).
    pub fn hump_count(&self) -> u32 {
        match self.form {
            CurveForm::Humps(n) => n,
            CurveForm::Skewed {
                below,
                above,
                at_model,
            } => below + above + u32::from(at_model == AtModel::Hump),
            CurveForm::Derivatives(_) => 0,
        }
    }
}

/// The size of a curve's exact system.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct SystemCounts {
    /// Impulses that make the system square.
    pub impulses: usize,
    /// Scalar equations.
    pub equations: usize,
    /// Unknown feature frequencies.
    pub frequencies: usize,
}

impl SystemCounts {
    /// Unknowns of the system with `impulses` impulses.
    pub(crate) fn unknowns(&self, impulses: usize, unity: bool) -> usize {
        let amplitudes = if unity { 0 } else { impulses };
        amplitudes + impulses.saturating_sub(1) + self.frequencies
    }
}

/// The three mutually exclusive curve forms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CurveForm {
    /// `humps = n`: symmetric n-hump EI, n humps and n + 1 zeros interleaved.
    Humps(u32),
    /// `humps_below`, `humps_above`, `at_model`.
    Skewed {
        /// Humps below the model frequency.
        below: u32,
        /// Humps above the model frequency.
        above: u32,
        /// What the model frequency sits on.
        at_model: AtModel,
    },
    /// `derivatives = k`.
    Derivatives(u32),
}

/// `at_model`: the feature at the model frequency of a skewed curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AtModel {
    /// A zero at the model frequency.
    Zero,
    /// A hump at the model frequency (V = limit there).
    Hump,
}

/// A frequency given as a ratio or in Hz.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Frequency {
    /// Ratio to the reference mode (or to the band's mode for bands).
    Ratio(f64),
    /// Hz.
    Hertz(f64),
}

/// A frequency range given as ratios or in Hz.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum FrequencyRange {
    /// Ratios to the band's mode.
    Ratio([f64; 2]),
    /// Hz.
    Hertz([f64; 2]),
}

/// `[[curve.zero]]`: an extra pinned zero.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ZeroSpec {
    /// Where.
    pub at: Frequency,
    /// Damping of the zero; default the reference mode's.
    pub damping: Option<f64>,
}

impl ZeroSpec {
    /// A zero at `ratio` times the reference frequency.
    pub fn ratio(ratio: f64) -> Self {
        Self {
            at: Frequency::Ratio(ratio),
            damping: None,
        }
    }

    /// A zero at `hz`.
    pub fn hertz(hz: f64) -> Self {
        Self {
            at: Frequency::Hertz(hz),
            damping: None,
        }
    }

    /// The same zero at another damping ratio.
    pub fn with_damping(mut self, damping: f64) -> Self {
        self.damping = Some(damping);
        self
    }
}

/// `[[band]]`: V <= limit over a frequency (and damping) range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// The frequency range.
    pub at: FrequencyRange,
    /// Damping range; default the mode's damping.
    pub damping: Option<[f64; 2]>,
    /// The vibration limit over the band.
    pub limit: f64,
    /// The mode `ratio` refers to (index into `modes`).
    pub mode: usize,
}

impl Band {
    /// A band of ratios `[lo, hi]` around the reference mode.
    pub fn ratio(lo: f64, hi: f64, limit: f64) -> Self {
        Self {
            at: FrequencyRange::Ratio([lo, hi]),
            damping: None,
            limit,
            mode: 0,
        }
    }

    /// A band of `[lo, hi]` Hz.
    pub fn hertz(lo: f64, hi: f64, limit: f64) -> Self {
        Self {
            at: FrequencyRange::Hertz([lo, hi]),
            damping: None,
            limit,
            mode: 0,
        }
    }

    /// The band over a damping range.
    pub fn with_damping(mut self, lo: f64, hi: f64) -> Self {
        self.damping = Some([lo, hi]);
        self
    }

    /// The band around mode `mode`.
    pub fn around_mode(mut self, mode: usize) -> Self {
        self.mode = mode;
        self
    }
}

/// A length of time in reference periods or seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Length {
    /// Periods of the reference mode.
    Periods(f64),
    /// Seconds.
    Seconds(f64),
}

impl Length {
    /// The length in reference periods for a reference mode of `frequency` Hz.
    pub fn periods(self, frequency: f64) -> f64 {
        match self {
            Length::Periods(p) => p,
            Length::Seconds(s) => s * frequency,
        }
    }
}

/// `[grid]`: the timing grid of the band path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Grid {
    /// Grid step (default 0.01 periods).
    pub step: Length,
    /// Longest shaper considered (default 4 periods).
    pub max_duration: Length,
}

impl Default for Grid {
    fn default() -> Self {
        Self {
            step: Length::Periods(0.01),
            max_duration: Length::Periods(4.0),
        }
    }
}

/// `minimize`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Minimize {
    /// Shortest shaper that meets every band (default).
    #[default]
    Duration,
    /// Smallest worst V/limit over the bands at a fixed duration.
    Peak,
}

/// `prefer`: which certified branch of an exact system a design returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Prefer {
    /// The shortest (default).
    #[default]
    Duration,
    /// The widest insensitivity I(limit); among equal widths the shorter.
    Insensitivity,
}

/// `[objective]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Objective {
    /// What to minimise (bands).
    pub minimize: Minimize,
    /// The fixed duration for `Peak`.
    pub duration: Option<Length>,
    /// Which certified branch of an exact `[curve]` system to return.
    pub prefer: Prefer,
}

/// `method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Pick from the spec (default).
    #[default]
    Auto,
    /// Newton (with Levenberg-Marquardt as a fallback).
    Newton,
    /// Levenberg-Marquardt from the start.
    Lm,
    /// The conic band solver.
    Conic,
}

/// `[solver]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SolverOptions {
    /// Solver choice.
    pub method: Method,
    /// Exact-path residual tolerance (default 1e-12).
    pub tolerance: f64,
    /// Whether a minimum-duration band design on a `step` grid (in periods)
    /// has its impulse times refined off the grid after the grid optimum
    /// (default true; `step_seconds` grids always keep their samples).
    pub polish: bool,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            method: Method::Auto,
            tolerance: 1e-12,
            polish: true,
        }
    }
}

impl Spec {
    /// A spec with one (reference) mode and nothing else yet.
    pub fn new(mode: Mode) -> Self {
        Self {
            name: None,
            description: None,
            modes: vec![mode],
            shaper: ShaperOptions::default(),
            curve: None,
            bands: Vec::new(),
            grid: None,
            objective: None,
            solver: SolverOptions::default(),
        }
    }

    /// Sets the name.
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = Some(name.into());
        self
    }

    /// Adds a mode.
    pub fn with_mode(mut self, mode: Mode) -> Self {
        self.modes.push(mode);
        self
    }

    /// Sets the curve.
    pub fn with_curve(mut self, curve: CurveSpec) -> Self {
        self.curve = Some(curve);
        self
    }

    /// Adds a band.
    pub fn with_band(mut self, band: Band) -> Self {
        self.bands.push(band);
        self
    }

    /// Sets the amplitude constraints.
    pub fn with_amplitudes(mut self, amplitudes: Amplitudes) -> Self {
        self.shaper.amplitudes = amplitudes;
        self
    }

    /// Sets the multimode strategy.
    pub fn with_multimode(mut self, multimode: Multimode) -> Self {
        self.shaper.multimode = multimode;
        self
    }

    /// Sets the grid.
    pub fn with_grid(mut self, grid: Grid) -> Self {
        self.grid = Some(grid);
        self
    }

    /// Sets the objective.
    pub fn with_objective(mut self, objective: Objective) -> Self {
        self.objective = Some(objective);
        self
    }

    /// Sets the solver options.
    pub fn with_solver(mut self, solver: SolverOptions) -> Self {
        self.solver = solver;
        self
    }

    /// The reference (first) mode.
    pub fn reference(&self) -> Mode {
        self.modes.first().copied().unwrap_or(Mode::hertz(1.0))
    }

    /// A display name: the spec's own, or a description of its curve.
    pub fn display_name(&self) -> String {
        if let Some(name) = &self.name {
            return name.clone();
        }
        match &self.curve {
            Some(c) => match c.form {
                CurveForm::Humps(n) => format!("{n}-hump EI"),
                CurveForm::Skewed { below, above, .. } => {
                    format!("skewed EI ({below} below, {above} above)")
                }
                CurveForm::Derivatives(k) => format!("ZV{}", "D".repeat(k as usize)),
            },
            None => "band shaper".into(),
        }
    }

    /// `[objective] prefer`, or the default (the shortest branch).
    pub fn prefer(&self) -> Prefer {
        self.objective.map_or(Prefer::Duration, |o| o.prefer)
    }

    /// The grid, with defaults.
    pub fn grid_or_default(&self) -> Grid {
        self.grid.unwrap_or_default()
    }
}

impl Spec {
    /// The spec, checked once: what the pipeline's stages take.
    pub fn validated(&self) -> Result<ValidSpec, SpecError> {
        self.validate()?;
        Ok(ValidSpec(self.clone()))
    }
}

/// A spec that passed [`Spec::validate`]: the stages behind the entry points
/// take this type, so a spec is checked once per design, where it enters.
/// It reads as a [`Spec`] (`Deref`); there is no way to change it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidSpec(Spec);

impl std::ops::Deref for ValidSpec {
    type Target = Spec;
    fn deref(&self) -> &Spec {
        &self.0
    }
}

impl ValidSpec {
    /// The spec itself.
    pub fn into_inner(self) -> Spec {
        self.0
    }
}

/// What an entry point takes: a [`Spec`], validated on entry, or a
/// [`ValidSpec`], taken as it is (validated already).
pub trait SpecInput {
    /// The validated spec.
    fn valid(&self) -> Result<std::borrow::Cow<'_, ValidSpec>, SpecError>;
}

impl SpecInput for Spec {
    fn valid(&self) -> Result<std::borrow::Cow<'_, ValidSpec>, SpecError> {
        Spec::validated(self).map(std::borrow::Cow::Owned)
    }
}

impl SpecInput for ValidSpec {
    fn valid(&self) -> Result<std::borrow::Cow<'_, ValidSpec>, SpecError> {
        Ok(std::borrow::Cow::Borrowed(self))
    }
}
