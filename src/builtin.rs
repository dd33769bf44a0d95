//! Built-in families by name (`inshape design --builtin NAME`): closed forms
//! where they are exact, the exact solver where they are not (damped EI
//! family), and the paper's Table 1 fits on request. Each is certified
//! against the spec it stands for.

/// Table 1's published fits and the families' errors.
pub use crate::families::{FamilyError, PaperFit};
use std::str::FromStr;

use crate::certify::{requirements, PeriodShaper};
use crate::error::Error;
use crate::families;
use crate::outcome::Certified;
use crate::pipeline;
use crate::shaper::Shaper;
use crate::solve::SolverMethod;
use crate::spec::{number, CurveSpec, Mode, Spec, MAX_FREQUENCY, MAX_HUMPS, MIN_FREQUENCY};
use crate::{Design, RunOptions};

/// A built-in family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// ZV.
    Zv,
    /// ZVD.
    Zvd,
    /// ZVDD.
    Zvdd,
    /// ZVDDD.
    Zvddd,
    /// MZV as Klipper defines it.
    Mzv,
    /// The n-hump EI (n = 1 is EI; `ei2`, `ei3` are n = 2, 3).
    Ei(u32),
}

/// Every built-in name, in the order `inshape list` shows them.
pub(crate) const NAMES: [&str; 8] = ["zv", "zvd", "zvdd", "zvddd", "mzv", "ei", "ei2", "ei3"];

impl FromStr for Family {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "zv" => Family::Zv,
            "zvd" => Family::Zvd,
            "zvdd" => Family::Zvdd,
            "zvddd" => Family::Zvddd,
            "mzv" => Family::Mzv,
            "ei" => Family::Ei(1),
            "ei2" => Family::Ei(2),
            "ei3" => Family::Ei(3),
            other => {
                return Err(usage(
                    format!("unknown built-in `{other}`"),
                    format!(
                        "use one of {}; `inshape list` describes them",
                        NAMES.join(", ")
                    ),
                ))
            }
        })
    }
}

impl Family {
    /// Every built-in name, in the order `inshape list` shows them.
    pub const NAMES: [&str; 8] = NAMES;

    /// The default vibration limit of the EI family.
    pub const DEFAULT_LIMIT: f64 = DEFAULT_LIMIT;

    /// The spec this family stands for at `frequency` Hz, `damping` (and
    /// the EI family's `limit`, `None` for its default), which its
    /// built-in design is certified against.
    pub fn spec(self, frequency: f64, damping: f64, limit: Option<f64>) -> Spec {
        spec_for(self, frequency, damping, limit)
    }

    /// The family's name.
    pub fn name(self) -> String {
        match self {
            Family::Zv => "zv".into(),
            Family::Zvd => "zvd".into(),
            Family::Zvdd => "zvdd".into(),
            Family::Zvddd => "zvddd".into(),
            Family::Mzv => "mzv".into(),
            Family::Ei(1) => "ei".into(),
            Family::Ei(n) => format!("ei{n}"),
        }
    }

    /// Derivative order of the ZV family members (and MZV's zero at the model).
    fn derivatives(self) -> Option<u32> {
        match self {
            Family::Zv | Family::Mzv => Some(0),
            Family::Zvd => Some(1),
            Family::Zvdd => Some(2),
            Family::Zvddd => Some(3),
            Family::Ei(_) => None,
        }
    }
}

/// Which fit to use instead of the exact shaper.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PublishedFit {
    /// Table 1 of the paper.
    Paper,
}

/// A request for a built-in shaper.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct BuiltinRequest {
    /// The family.
    pub family: Family,
    /// Mode frequency, Hz.
    pub frequency: f64,
    /// Mode damping.
    pub damping: f64,
    /// Vibration limit (EI family only; default 0.05).
    pub limit: Option<f64>,
    /// Hump count override (`ei` only).
    pub humps: Option<u32>,
    /// A published fit instead of the exact shaper.
    pub fit: Option<PublishedFit>,
}

impl BuiltinRequest {
    /// The family after `humps`, with the request's misuse (humps for a
    /// family without them, too many humps) rejected.
    pub fn resolve(&self) -> Result<Family, Error> {
        resolve(self)
    }

    /// A request for `family` at `frequency` Hz, undamped, with the
    /// family's defaults; the `with_` methods set the rest by name.
    ///
    /// ```
    /// use inshape::builtin::{builtin, BuiltinRequest, Family};
    /// let request = BuiltinRequest::new(Family::Ei(1), 40.0)
    ///     .with_damping(0.05)
    ///     .with_limit(0.03);
    /// let ei = builtin(&request)?;
    /// assert_eq!(ei.shaper.len(), 3);
    /// assert!(ei.certificate.passed);
    /// # Ok::<(), inshape::Error>(())
    /// ```
    pub fn new(family: Family, frequency: f64) -> Self {
        Self {
            family,
            frequency,
            damping: 0.0,
            limit: None,
            humps: None,
            fit: None,
        }
    }

    /// Sets [`Self::damping`].
    pub fn with_damping(mut self, damping: f64) -> Self {
        self.damping = damping;
        self
    }

    /// Sets [`Self::limit`].
    pub fn with_limit(mut self, limit: f64) -> Self {
        self.limit = Some(limit);
        self
    }

    /// Sets [`Self::humps`].
    pub fn with_humps(mut self, humps: u32) -> Self {
        self.humps = Some(humps);
        self
    }

    /// Sets [`Self::fit`].
    pub fn with_fit(mut self, fit: PublishedFit) -> Self {
        self.fit = Some(fit);
        self
    }
}

fn usage(message: String, help: String) -> Error {
    Error::Usage { message, help }
}

/// The default vibration limit of the EI family.
pub(crate) const DEFAULT_LIMIT: f64 = 0.05;

/// The family after `--humps`, with the request's misuse rejected.
pub(crate) fn resolve(req: &BuiltinRequest) -> Result<Family, Error> {
    let family =
        match (req.family, req.humps) {
            (Family::Ei(1), Some(n)) if n > MAX_HUMPS => return Err(usage(
                format!("`humps` = {n} is more than the {MAX_HUMPS} supported"),
                "use at most 16 humps; wider insensitivity is better described by a [[band]] spec"
                    .into(),
            )),
            (Family::Ei(1), Some(n)) if n >= 1 => Family::Ei(n),
            (Family::Ei(1), Some(_)) => {
                return Err(usage(
                    "`humps` must be at least 1".into(),
                    "use `humps` = 1 (EI), 2, 3, ...".into(),
                ))
            }
            (f, Some(_)) => {
                return Err(usage(
                    format!("`humps` applies to the `ei` built-in, not `{}`", f.name()),
                    "use `builtin` = ei with `humps` = N, or drop `humps`".into(),
                ))
            }
            (f, None) => f,
        };
    if req.limit.is_some() && !matches!(family, Family::Ei(_)) {
        return Err(usage(
            format!("`limit` applies to the EI family, not `{}`", family.name()),
            "drop `limit`: ZV-type shapers have zero vibration at the model frequency".into(),
        ));
    }
    if !(MIN_FREQUENCY..=MAX_FREQUENCY).contains(&req.frequency) {
        return Err(usage(
            format!(
                "`frequency` = {} is outside [{MIN_FREQUENCY:e}, {MAX_FREQUENCY:e}] Hz",
                number(req.frequency)
            ),
            "give the mode's natural frequency in Hz, e.g. `frequency` = 50".into(),
        ));
    }
    if !(req.damping.is_finite() && (0.0..1.0).contains(&req.damping)) {
        return Err(usage(
            format!("`damping` = {} is outside [0, 1)", number(req.damping)),
            "give a damping ratio such as 0.05".into(),
        ));
    }
    if let Some(v) = req.limit {
        if !(v.is_finite() && v > 0.0 && v < 1.0) {
            return Err(usage(
                format!("`limit` = {} is outside (0, 1)", number(v)),
                "give the hump height as a fraction, e.g. `limit` = 0.05".into(),
            ));
        }
        if v < crate::certify::MIN_LIMIT {
            return Err(usage(
                format!("`limit` = {} is below 1e-6: the family's humps merge into one and the solvers resolve no finer", number(v)),
                "give `limit` = 1e-6 or more; for exact zeros use a ZV-family built-in (zvd, zvdd)".into(),
            ));
        }
    }
    Ok(family)
}

/// The spec a built-in stands for (and is certified against).
pub(crate) fn spec_for(family: Family, frequency: f64, damping: f64, limit: Option<f64>) -> Spec {
    let curve = match family.derivatives() {
        Some(k) => CurveSpec::derivatives(k),
        None => {
            let Family::Ei(n) = family else {
                unreachable!("only the EI family has no derivative order")
            };
            CurveSpec::humps(n, limit.unwrap_or(DEFAULT_LIMIT))
        }
    };
    Spec::new(Mode::hertz(frequency).with_damping(damping))
        .with_name(family.name())
        .with_curve(curve)
}

/// Designs a built-in shaper, certified against the spec it stands for
/// ([`Family::spec`]); the design carries its certificate, passed or not
/// ([`Design::certified`] makes a failure an error).
///
/// ```
/// use inshape::builtin::{builtin, BuiltinRequest, Family};
///
/// let zv = builtin(&BuiltinRequest::new(Family::Zv, 50.0).with_damping(0.1))?;
/// // ZV: amplitudes 1 / (1 + K) and K / (1 + K), K = exp(-zeta pi / sqrt(1 - zeta^2)).
/// let k = (-0.1 * std::f64::consts::PI / (1.0_f64 - 0.01).sqrt()).exp();
/// let a = zv.shaper.amplitudes();
/// assert!((a[0] - 1.0 / (1.0 + k)).abs() < 1e-12 && (a[1] - k / (1.0 + k)).abs() < 1e-12);
/// assert!(zv.certificate.passed);
/// # Ok::<(), inshape::Error>(())
/// ```
pub fn builtin(req: &BuiltinRequest) -> Result<Design, Error> {
    builtin_with(req, RunOptions::default())
}

/// [`builtin`] with options.
pub fn builtin_with(req: &BuiltinRequest, options: RunOptions) -> Result<Design, Error> {
    let family = resolve(req)?;
    let spec = spec_for(family, req.frequency, req.damping, req.limit);
    if let Some(PublishedFit::Paper) = req.fit {
        return published_fit(&spec, family, req, options);
    }
    let zeta = req.damping;
    let closed: Option<Shaper> = match family {
        Family::Zv | Family::Zvd | Family::Zvdd | Family::Zvddd => Some(families::zvd_family(
            family.derivatives().unwrap_or(0),
            zeta,
        )?),
        Family::Mzv => Some(families::mzv(zeta)?),
        Family::Ei(_) if zeta > 0.0 => None,
        Family::Ei(n) => Some(families::multi_hump_ei(
            n,
            req.limit.unwrap_or(DEFAULT_LIMIT),
        )?),
    };
    let Some(periods) = closed else {
        // Damped EI family: the exact solution of the family's constraints.
        let mut d = pipeline::design_with(&spec, &options)?;
        d.name = family.name();
        return Ok(d);
    };
    let spec = spec.validated()?;
    let certified = Certified::new(
        PeriodShaper::from_periods(periods),
        SolverMethod::ClosedForm,
        None,
        &requirements(&spec),
        options.control(),
    )?;
    Ok(certified.into_design(&spec)?)
}

/// Table 1 at V = 5 %, normalised, certified against the exact design's region.
fn published_fit(
    spec: &Spec,
    family: Family,
    req: &BuiltinRequest,
    options: RunOptions,
) -> Result<Design, Error> {
    let humps = match family {
        Family::Ei(n @ (2 | 3)) => n,
        f => {
            return Err(usage(
                format!("`fit` = paper applies to ei2 and ei3, not `{}`", f.name()),
                "Table 1 of the paper fits the two- and three-hump EI at V = 5 %".into(),
            ))
        }
    };
    if req.limit.is_some_and(|v| v != DEFAULT_LIMIT) {
        return Err(usage(
            "`fit` = paper is fitted at V = 0.05 only".into(),
            "drop `limit`, or drop `fit` for the exact shaper at any limit".into(),
        ));
    }
    let max = if humps == 2 { 0.3 } else { 0.2 };
    if req.damping > max {
        return Err(usage(
            format!(
                "the paper fits ei{humps} for damping 0 to {max}, not {}",
                req.damping
            ),
            "drop `fit` to get the exact shaper at this damping".into(),
        ));
    }
    let fit = families::PaperFit::table1(humps, req.damping)?;
    let spec = spec.validated()?;
    let certified = Certified::new(
        PeriodShaper::from_periods(fit.shaper),
        SolverMethod::ClosedForm,
        None,
        &requirements(&spec),
        options.control(),
    )?;
    let mut d = certified.into_design(&spec)?;
    d.name = format!("{} (Table 1 fit)", family.name());
    Ok(d)
}
