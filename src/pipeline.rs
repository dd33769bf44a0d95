//! The pipeline: spec -> validate -> compile -> solve -> certify -> [`Design`],
//! and the same check for a shaper from elsewhere ([`certify_shaper`]).
//!
//! A spec is validated once, where it enters ([`SpecInput`]), and compiled
//! once (its model and its requirements together); every shaper a solver
//! proposes is certified once ([`Certified`]) and its certificate kept.

use std::borrow::Cow;

use rayon::prelude::*;

use crate::certify::{requirements, Certificate, PeriodShaper, Requirements};
use crate::compile::{self, CompileError, Compiled};
use crate::error::Error;
use crate::hybrid::{solve_bands, solve_exact};
use crate::model::Model;
use crate::outcome::{certificate, Certified, Design};
use crate::sensitivity::Curve;
use crate::shaper::{Shaper, ShaperError};
use crate::solve::RunOptions;
use crate::solve::{Control, ExactSolution, Progress, SolveError, SolveReport, SolverMethod};
use crate::spec::{Band, SolverOptions, SpecInput, ValidSpec};

/// Designs and certifies the shaper a spec asks for.
///
/// The design carries its certificate: a shaper that fails its spec comes
/// back with `certificate.passed == false` (and says why); callers that
/// want that as an error use [`Design::certified`].
///
/// ```
/// use inshape::spec::{CurveSpec, Mode, Spec};
///
/// // ZVD: V and dV/dw zero at a 40 Hz mode with 5 % damping.
/// let spec = Spec::new(Mode::hertz(40.0).with_damping(0.05)).with_curve(CurveSpec::derivatives(1));
/// let design = inshape::design(&spec)?;
/// assert!(design.certificate.passed);
/// // Three impulses spanning one damped period (Singer & Seering 1990).
/// let damped_period = 1.0 / (40.0 * (1.0_f64 - 0.05 * 0.05).sqrt());
/// assert_eq!(design.shaper.len(), 3);
/// assert!((design.duration() - damped_period).abs() < 1e-9);
/// # Ok::<(), inshape::Error>(())
/// ```
pub fn design(spec: &(impl SpecInput + ?Sized)) -> Result<Design, Error> {
    design_with(spec, &RunOptions::default())
}

/// [`design`] with options.
///
/// A `[curve]` with a `[grid]` (and no `[[band]]`) is designed as its
/// equivalent band on that grid: exact curves cannot keep their zeros with
/// impulse times fixed on a grid, so the promise is restated as V <= the
/// curve's limit (5 % for the `derivatives` forms, which have none) over the
/// frequency range where the curve's own exact design keeps V at or below
/// it, at the mode's damping. The design's `notes` say so and its
/// certificate is against that band.
pub fn design_with(
    spec: &(impl SpecInput + ?Sized),
    options: &RunOptions,
) -> Result<Design, Error> {
    let spec = spec.valid()?;
    let control = options.control();
    let (spec, note) = match equivalent_band(&spec, control)? {
        Some((band, note)) => (Cow::Owned(band), Some(note)),
        None => (spec, None),
    };
    let mut design = solve_spec(&spec, control)?.into_design(&spec)?;
    design.notes.extend(note);
    Ok(design)
}

/// For a `[curve]` on a timing grid (a `[grid]` without `[[band]]`): the
/// equivalent band spec and a sentence saying what it is; `None` for any
/// other spec.
///
/// Exact curves cannot keep their zeros with impulse times fixed on a grid,
/// so the curve's promise is restated as a band: V <= the curve's limit
/// (5 % for the `derivatives` forms, which have none) over the frequency
/// range where the curve's own exact design keeps V at or below it, at the
/// mode's damping, on the spec's grid. This solves the exact design first
/// (under `options`' time limit).
pub fn grid_equivalent(
    spec: &(impl SpecInput + ?Sized),
    options: &RunOptions,
) -> Result<Option<(ValidSpec, String)>, Error> {
    equivalent_band(&*spec.valid()?, options.control())
}

fn equivalent_band(
    spec: &ValidSpec,
    control: Control<'_>,
) -> Result<Option<(ValidSpec, String)>, Error> {
    let (Some(curve), true, Some(grid)) = (&spec.curve, spec.bands.is_empty(), spec.grid) else {
        return Ok(None);
    };
    let mut exact = crate::spec::Spec::clone(spec);
    exact.grid = None;
    let exact = exact.validated()?;
    let design = solve_spec(&exact, control)?;
    let reference = spec.reference();
    let limit = curve.limit.unwrap_or(design_limit(&exact));
    let range = Curve::new(
        design.shaper.shaper(),
        2.0 * std::f64::consts::PI,
        reference.damping,
    )
    .insensitivity(limit);
    if range.width <= 0.0 {
        return Err(CompileError::Unsupported(format!(
            "the exact design has V above {limit} at the mode itself, so no band can stand for it on a grid"
        ))
        .into());
    }
    // Edges rounded inwards to 1e-4: readable, and never more than promised.
    let (low, high) = (
        (range.low * 1e4).ceil() / 1e4,
        (range.high * 1e4).floor() / 1e4,
    );
    let band = crate::spec::Spec {
        name: Some(spec.display_name()),
        description: spec.description.clone(),
        modes: spec.modes.clone(),
        shaper: spec.shaper,
        curve: None,
        bands: vec![Band::ratio(low, high, limit)],
        grid: Some(grid),
        objective: None,
        solver: SolverOptions {
            polish: spec.solver.polish,
            ..SolverOptions::default()
        },
    }
    .validated()?;
    let note = format!(
        "a [curve] on a timing grid cannot keep its zeros: designed instead as the equivalent band V <= {limit} over ratio {} to {} ({:.4} to {:.4} Hz, where the exact design keeps V <= {limit}) at damping {}, on the grid",
        low,
        high,
        low * reference.frequency,
        high * reference.frequency,
        reference.damping
    );
    Ok(Some((band, note)))
}

/// The limit a curve without one is restated at on a grid (its
/// insensitivity limit, 5 %).
fn design_limit(spec: &ValidSpec) -> f64 {
    requirements(spec).insensitivity_limit
}

/// Holds any shaper (times in seconds) to a spec: the certificate a design
/// of the spec would get, with `passed = false` for a shaper that fails it.
///
/// What it checks comes from the spec alone; only a `[curve]` on a
/// `[grid]` is first restated as its equivalent band (see [`design_with`]),
/// which solves the exact design (under `options`' time limit, cancel flag
/// and progress callback, which bound the certificate too). An `Err` means
/// it cannot judge (an invalid spec, an unsolvable or timed-out equivalent
/// band, a certificate stopped by the time limit or cancel flag, a shaper
/// whose times cannot be converted).
///
/// ```
/// use inshape::{shaper::Shaper, spec::Spec, RunOptions};
/// let spec: Spec = "[[mode]]\nfrequency = 50.0\n\n[curve]\nderivatives = 1\n".parse().unwrap();
/// // The ZVD closed form (periods) held to the ZVD spec, in seconds.
/// // ZVD at 50 Hz: 1/4, 1/2, 1/4 half a period apart (Singer & Seering).
/// let zvd = Shaper::from_parts(&[0.0, 0.01, 0.02], &[0.25, 0.5, 0.25]).unwrap();
/// let certificate = inshape::certify_shaper(&spec, &zvd, &RunOptions::default()).unwrap();
/// assert!(certificate.passed);
/// // The ZV shaper has no zero derivative at the mode: it fails, and says so.
/// let zv = Shaper::from_parts(&[0.0, 0.01], &[0.5, 0.5]).unwrap();
/// let certificate = inshape::certify_shaper(&spec, &zv, &RunOptions::default()).unwrap();
/// assert!(!certificate.passed);
/// ```
pub fn certify_shaper(
    spec: &(impl SpecInput + ?Sized),
    shaper: &Shaper,
    options: &RunOptions,
) -> Result<Certificate, Error> {
    certifiable(shaper)?;
    let spec = spec.valid()?;
    let control = options.control();
    let requirements = requirements_for(&spec, control)?;
    control.report(Progress::Certifying);
    let periods = PeriodShaper::from_seconds(shaper, spec.reference().frequency)?;
    Ok(certificate(&periods, &requirements, control, 0)?)
}

/// A shaper of your own (times in seconds) as a [`Design`] of `spec`: held
/// to the spec exactly as [`certify_shaper`] holds it, its times kept as
/// given, its method [`SolverMethod::Given`]. A shaper that fails comes back
/// as a design whose certificate says why (not an error).
///
/// ```
/// use inshape::shaper::Shaper;
/// use inshape::spec::{CurveSpec, Mode, Spec};
/// use inshape::RunOptions;
///
/// let spec = Spec::new(Mode::hertz(50.0)).with_curve(CurveSpec::derivatives(0));
/// let zv = Shaper::from_parts(&[0.0, 0.01], &[0.5, 0.5]).unwrap();
/// let design = inshape::given_design(&spec, &zv, &RunOptions::default()).unwrap();
/// assert!(design.certificate.passed);
/// assert_eq!(design.shaper, zv);
/// ```
pub fn given_design(
    spec: &(impl SpecInput + ?Sized),
    shaper: &Shaper,
    options: &RunOptions,
) -> Result<Design, Error> {
    certifiable(shaper)?;
    let spec = spec.valid()?;
    let control = options.control();
    let requirements = requirements_for(&spec, control)?;
    let periods = PeriodShaper::from_seconds(shaper, spec.reference().frequency)?;
    let certified = Certified::new(periods, SolverMethod::Given, None, &requirements, control)?;
    Ok(certified.into_design_in_seconds(&spec, shaper.clone()))
}

/// [`certify_shaper`] for many shapers: the requirements are derived once,
/// the certificates are computed in parallel (rayon, in the current thread
/// pool) and returned in the order given, each exactly what
/// `certify_shaper` returns for that shaper; the progress callback is told
/// [`Progress::Certifying`] as each one starts (once per shaper, on the
/// thread that certifies it). The first shaper (in order) whose times
/// cannot be converted makes it an `Err`.
pub fn certify_shapers(
    spec: &(impl SpecInput + ?Sized),
    shapers: &[Shaper],
    options: &RunOptions,
) -> Result<Vec<Certificate>, Error> {
    for s in shapers {
        certifiable(s)?;
    }
    let spec = spec.valid()?;
    let control = options.control();
    let requirements = requirements_for(&spec, control)?;
    let f0 = spec.reference().frequency;
    let periods = shapers
        .iter()
        .map(|s| PeriodShaper::from_seconds(s, f0))
        .collect::<Result<Vec<PeriodShaper>, _>>()?;
    let certificates = periods
        .par_iter()
        .map(|p| {
            control.report(Progress::Certifying);
            certificate(p, &requirements, control, 0)
        })
        .collect::<Result<Vec<Certificate>, SolveError>>()?;
    Ok(certificates)
}

/// A shaper small enough to certify (at most
/// [`MAX_CERTIFIED_IMPULSES`](crate::certify::MAX_CERTIFIED_IMPULSES) impulses).
fn certifiable(shaper: &Shaper) -> Result<(), Error> {
    if shaper.len() > crate::certify::MAX_CERTIFIED_IMPULSES {
        return Err(Error::Shaper(ShaperError::TooManyImpulses {
            count: shaper.len(),
            max: crate::certify::MAX_CERTIFIED_IMPULSES,
        }));
    }
    Ok(())
}

/// What a certificate checks for `spec`: its requirements, or those of its
/// equivalent band (a `[curve]` on a `[grid]`).
pub(crate) fn requirements_for(
    spec: &ValidSpec,
    control: Control<'_>,
) -> Result<Requirements, Error> {
    Ok(match equivalent_band(spec, control)? {
        Some((band, _)) => requirements(&band),
        None => requirements(spec),
    })
}

/// A shaper from elsewhere (times in seconds, e.g. a closed form or a
/// firmware's definition) as a design of `spec`, certified against `req`.
pub(crate) fn design_of_shaper(
    spec: &ValidSpec,
    shaper: Shaper,
    req: &Requirements,
    control: Control<'_>,
) -> Result<Design, Error> {
    let periods = PeriodShaper::from_seconds(&shaper, spec.reference().frequency)?;
    let certified = Certified::new(periods, SolverMethod::ClosedForm, None, req, control)?;
    Ok(certified.into_design_in_seconds(spec, shaper))
}

/// Compiles `spec` once and solves it: the chosen shaper, certified once.
pub(crate) fn solve_spec(spec: &ValidSpec, control: Control<'_>) -> Result<Certified, Error> {
    control.report(Progress::Compiling);
    let Compiled {
        model,
        requirements,
    } = compile::compile(spec)?;
    solve_compiled(spec, model, &requirements, control)
}

/// Solves a compiled spec: every shaper proposed is certified against
/// `req` once, and the chosen one comes back with its certificate.
pub(crate) fn solve_compiled(
    spec: &ValidSpec,
    model: Model,
    req: &Requirements,
    control: Control<'_>,
) -> Result<Certified, Error> {
    match model {
        Model::Exact(problem) => Ok(crate::select::best_exact(
            &problem,
            req,
            spec.prefer(),
            control,
        )?),
        Model::Convolve(problems) => {
            let mut solutions: Vec<ExactSolution> = Vec::new();
            let mut shaper: Option<Shaper> = None;
            for mp in &problems {
                let s = solve_exact(&mp.problem, control)?;
                // Mode periods to reference periods.
                let scaled = s
                    .shaper
                    .time_scaled(1.0 / mp.ratio)
                    .map_err(|e| CompileError::Unsupported(e.to_string()))?;
                shaper = Some(match shaper {
                    None => scaled,
                    Some(acc) => acc.convolve(&scaled),
                });
                solutions.push(s);
            }
            let report = combined_report(&solutions);
            let shaper = shaper.ok_or_else(|| CompileError::Unsupported("no modes".into()))?;
            Ok(Certified::new(
                PeriodShaper::from_periods(shaper),
                report.method,
                Some(report),
                req,
                control,
            )?)
        }
        Model::Band(problem) => Ok(solve_bands(spec, &problem, None, req, control)?),
        Model::Hybrid { band, exact } => Ok(solve_bands(spec, &band, Some(exact), req, control)?),
    }
}

fn combined_report(solutions: &[ExactSolution]) -> SolveReport {
    let reports: Vec<&SolveReport> = solutions.iter().map(|s| &s.report).collect();
    SolveReport {
        method: if reports.iter().any(|r| r.method == SolverMethod::Lm) {
            SolverMethod::Lm
        } else {
            SolverMethod::Newton
        },
        iterations: reports.iter().map(|r| r.iterations).sum(),
        residual: reports.iter().map(|r| r.residual).fold(0.0, f64::max),
        continuation_steps: reports.iter().map(|r| r.continuation_steps).sum(),
        seeds_tried: reports.iter().map(|r| r.seeds_tried).sum(),
        solutions_found: reports.iter().map(|r| r.solutions_found).sum(),
        band: None,
    }
}
