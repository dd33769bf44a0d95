//! The pipeline: spec -> validate -> compile -> solve -> certify -> [`Design`],
//! and the same check for a shaper from elsewhere ([`certify_shaper`]).

use crate::certify::{certify, Certificate, Requirements};
use crate::compile::{self, CompileError};
use crate::error::Error;
use crate::hybrid::{solve_bands, solve_exact};
use crate::model::{DesignedCurve, Model};
use crate::outcome::Design;
use crate::sensitivity::Curve;
use crate::shaper::{Shaper, ShaperError};
use crate::solve::RunOptions;
use crate::solve::{Control, ExactSolution, Progress, SolveReport, SolverMethod};
use crate::spec::{Band, SolverOptions, Spec};

/// Designs and certifies the shaper a spec asks for.
///
/// The result passed its certificate; a shaper that fails it comes back as
/// [`Error::NotCertified`] (which still carries it, for inspection).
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
pub fn design(spec: &Spec) -> Result<Design, Error> {
    design_with(spec, &RunOptions::default())
}

/// [`design`] with options.
///
/// A `[curve]` with a `[grid]` (and no `[[band]]`) is designed as its
/// equivalent band on that grid ([`grid_equivalent`]); the design's `notes`
/// say so and its certificate is against that band.
pub fn design_with(spec: &Spec, options: &RunOptions) -> Result<Design, Error> {
    let control = options.control();
    let equivalent = equivalent_band(spec, control)?;
    let (spec, note) = match &equivalent {
        Some((band, note)) => (band, Some(note.clone())),
        None => (spec, None),
    };
    let (shaper, method, report, requirements) = solve_spec(spec, control)?;
    control.report(Progress::Certifying);
    let mut design = finish(spec, shaper, method, Some(report), &requirements);
    design.notes.extend(note);
    Error::unless_uncertified(design)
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
pub fn grid_equivalent(spec: &Spec, options: &RunOptions) -> Result<Option<(Spec, String)>, Error> {
    equivalent_band(spec, options.control())
}

fn equivalent_band(spec: &Spec, control: Control<'_>) -> Result<Option<(Spec, String)>, Error> {
    let (Some(curve), true, Some(grid)) = (&spec.curve, spec.bands.is_empty(), spec.grid) else {
        return Ok(None);
    };
    spec.validate()?;
    let mut exact = spec.clone();
    exact.grid = None;
    let (shaper, _, _, requirements) = solve_spec(&exact, control)?;
    let reference = spec.reference();
    let periods = shaper.in_periods(reference.frequency)?;
    let limit = curve.limit.unwrap_or(requirements.insensitivity_limit);
    let range =
        Curve::new(&periods, 2.0 * std::f64::consts::PI, reference.damping).insensitivity(limit);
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
    let band = Spec {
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
    };
    band.validate()?;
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

/// Holds any shaper (times in seconds) to a spec: the certificate a design
/// of the spec would get, with `passed = false` for a shaper that fails it.
///
/// A spec with a `[curve]` is checked over the region of its own exact
/// design, so this may solve the spec first (under `options`' time limit,
/// cancel flag and progress callback); an `Err` means it cannot judge (an
/// invalid spec, an unsolvable or timed-out reference design, a shaper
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
    spec: &Spec,
    shaper: &Shaper,
    options: &RunOptions,
) -> Result<Certificate, Error> {
    certifiable(shaper)?;
    let control = options.control();
    let requirements = requirements_for(spec, control)?;
    control.report(Progress::Certifying);
    let periods = shaper.in_periods(spec.reference().frequency)?;
    Ok(certify(&periods, &requirements))
}

/// [`certify_shaper`] for many shapers: the spec's reference design is
/// solved once, the certificates are computed in parallel (rayon, in the
/// current thread pool) and returned in the order given, each exactly what
/// `certify_shaper` returns for that shaper. The first shaper (in order)
/// whose times cannot be converted makes it an `Err`.
pub fn certify_shapers(
    spec: &Spec,
    shapers: &[Shaper],
    options: &RunOptions,
) -> Result<Vec<Certificate>, Error> {
    for s in shapers {
        certifiable(s)?;
    }
    let control = options.control();
    let requirements = requirements_for(spec, control)?;
    control.report(Progress::Certifying);
    let f0 = spec.reference().frequency;
    let periods = shapers
        .iter()
        .map(|s| s.in_periods(f0))
        .collect::<Result<Vec<Shaper>, _>>()?;
    Ok(crate::certify::certify_all(&periods, &requirements))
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

/// The spec's own design and what a certificate must check, for holding any
/// shaper to the same region.
pub(crate) fn requirements_for(spec: &Spec, control: Control<'_>) -> Result<Requirements, Error> {
    if let Some((band, _)) = equivalent_band(spec, control)? {
        return requirements_for(&band, control);
    }
    if spec.curve.is_none() {
        // Bands alone: what to check does not depend on any design (and a
        // spec the band solver finds infeasible can still check a shaper).
        spec.validate()?;
        return Ok(compile::requirements(spec, &[]));
    }
    solve_spec(spec, control).map(|(_, _, _, req)| req)
}

/// Certifies `shaper` (times in seconds) against `requirements` and packages it.
pub(crate) fn finish(
    spec: &Spec,
    shaper: Shaper,
    method: SolverMethod,
    report: Option<SolveReport>,
    requirements: &Requirements,
) -> Design {
    let f0 = spec.reference().frequency;
    let periods = shaper.in_periods(f0).unwrap_or_else(|_| shaper.clone());
    let notes = report
        .and_then(|r| polish_note(r, periods.duration()))
        .into_iter()
        .collect();
    Design {
        name: spec.display_name(),
        frequency: f0,
        damping: spec.reference().damping,
        certificate: certify(&periods, requirements),
        shaper,
        method,
        report,
        notes,
    }
}

/// What the continuous-time polish did to a band design of `duration`
/// reference periods, if it shortened it.
fn polish_note(report: SolveReport, duration: f64) -> Option<String> {
    let band = report.band?;
    let grid = band.grid_duration?;
    if report.method != SolverMethod::Conic || duration >= grid {
        return None;
    }
    Some(format!(
        "impulse times refined off the grid: {grid:.6} -> {duration:.6} reference periods ({:.3} % shorter, {} linearised steps)",
        100.0 * (grid - duration) / grid,
        band.polish_steps
    ))
}

type Solved = (Shaper, SolverMethod, SolveReport, Requirements);

fn solve_spec(spec: &Spec, control: Control<'_>) -> Result<Solved, Error> {
    spec.validate()?;
    let f0 = spec.reference().frequency;
    let (periods, report, requirements) = match compile::compile(spec)? {
        Model::Exact(problem) => {
            let (solution, req) =
                crate::branches::best_exact(spec, &problem, spec.prefer(), control)?;
            (solution.shaper, solution.report, req)
        }
        Model::Convolve(problems) => {
            let mut solutions: Vec<(usize, ExactSolution)> = Vec::new();
            let mut shaper: Option<Shaper> = None;
            for mp in &problems {
                let mut s = solve_exact(&mp.problem, control)?;
                // Mode periods to reference periods; features to reference ratios
                // are kept per mode (the certificate works in the mode's ratios).
                s.shaper = s
                    .shaper
                    .time_scaled(1.0 / mp.ratio)
                    .map_err(|e| CompileError::Unsupported(e.to_string()))?;
                shaper = Some(match shaper {
                    None => s.shaper.clone(),
                    Some(acc) => acc.convolve(&s.shaper),
                });
                solutions.push((mp.mode, s));
            }
            let designed: Vec<DesignedCurve> = solutions
                .iter()
                .map(|(m, s)| s.designed_curve(*m))
                .collect();
            let req = compile::requirements(spec, &designed);
            let report = combined_report(&solutions);
            let shaper = shaper.ok_or_else(|| CompileError::Unsupported("no modes".into()))?;
            (shaper, report, req)
        }
        Model::Band(problem) => solve_bands(spec, &problem, None, control)?,
        Model::Hybrid { band, exact } => solve_bands(spec, &band, Some(exact), control)?,
    };
    let shaper = periods
        .in_seconds(f0)
        .map_err(|e| CompileError::Unsupported(e.to_string()))?;
    Ok((shaper, report.method, report, requirements))
}

fn combined_report(solutions: &[(usize, ExactSolution)]) -> SolveReport {
    let reports: Vec<&SolveReport> = solutions.iter().map(|(_, s)| &s.report).collect();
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
