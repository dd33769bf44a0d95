//! The pipeline: spec -> validate -> compile -> solve -> certify -> [`Design`],
//! and the same check for a shaper from elsewhere ([`certify_shaper`]).

use crate::certify::{certify, Certificate, Requirements};
use crate::compile::{self, CompileError};
use crate::error::Error;
use crate::hybrid::{solve_bands, solve_exact};
use crate::model::{DesignedCurve, Model};
use crate::options::DesignOptions;
use crate::outcome::Design;
use crate::shaper::Shaper;
use crate::solve::{Control, ExactSolution, SolveReport, SolverMethod};
use crate::spec::Spec;

/// Designs and certifies the shaper a spec asks for.
///
/// The result passed its certificate; a shaper that fails it comes back as
/// [`Error::NotCertified`] (which still carries it, for inspection).
pub fn design(spec: &Spec) -> Result<Design, Error> {
    design_with(spec, &DesignOptions::default())
}

/// [`design`] with options.
pub fn design_with(spec: &Spec, options: &DesignOptions) -> Result<Design, Error> {
    let (shaper, method, report, requirements) = solve_spec(spec, options.control())?;
    finish(spec, shaper, method, Some(report), &requirements).certified()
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
/// use inshape::{families, spec::Spec, DesignOptions};
/// let spec: Spec = "[[mode]]\nfrequency = 50.0\n\n[curve]\nderivatives = 1\n".parse().unwrap();
/// // The ZVD closed form (periods) held to the ZVD spec, in seconds.
/// let zvd = families::zvd(0.0).unwrap().in_seconds(50.0).unwrap();
/// let certificate = inshape::certify_shaper(&spec, &zvd, &DesignOptions::default()).unwrap();
/// assert!(certificate.passed);
/// // The ZV shaper has no zero derivative at the mode: it fails, and says so.
/// let zv = families::zv(0.0).unwrap().in_seconds(50.0).unwrap();
/// let certificate = inshape::certify_shaper(&spec, &zv, &DesignOptions::default()).unwrap();
/// assert!(!certificate.passed);
/// ```
pub fn certify_shaper(
    spec: &Spec,
    shaper: &Shaper,
    options: &DesignOptions,
) -> Result<Certificate, Error> {
    let requirements = requirements_for(spec, options.control())?;
    let periods = shaper
        .in_periods(spec.reference().frequency)
        .map_err(Error::Shaper)?;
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
    options: &DesignOptions,
) -> Result<Vec<Certificate>, Error> {
    let requirements = requirements_for(spec, options.control())?;
    let f0 = spec.reference().frequency;
    let periods = shapers
        .iter()
        .map(|s| s.in_periods(f0).map_err(Error::Shaper))
        .collect::<Result<Vec<Shaper>, Error>>()?;
    Ok(crate::certify::certify_all(&periods, &requirements))
}

/// The spec's own design and what a certificate must check, for holding any
/// shaper to the same region.
pub(crate) fn requirements_for(spec: &Spec, control: Control<'_>) -> Result<Requirements, Error> {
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
    Design {
        name: spec.display_name(),
        frequency: f0,
        damping: spec.reference().damping,
        certificate: certify(&periods, requirements),
        shaper,
        method,
        report,
    }
}

type Solved = (Shaper, SolverMethod, SolveReport, Requirements);

fn solve_spec(spec: &Spec, control: Control<'_>) -> Result<Solved, Error> {
    spec.validate()?;
    let f0 = spec.reference().frequency;
    let (periods, report, requirements) = match compile::compile(spec)? {
        Model::Exact(problem) => {
            let solution = solve_exact(&problem, control)?;
            let req = compile::requirements(spec, &[solution.designed_curve(0)]);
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
