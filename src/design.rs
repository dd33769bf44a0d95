//! The pipeline: spec -> validate -> compile -> solve -> certify -> [`Design`].

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::certify::{certify, Certificate, Requirements};
use crate::compile::{self, CompileError, DesignedCurve, Model};
use crate::error::Error;
use crate::model::band::BandProblem;
use crate::model::ExactProblem;
use crate::shaper::Shaper;
use crate::solve::band::{clustered, exact_seed};
use crate::solve::{solve_band, solve_exact, ExactSolution, SolveReport, SolverMethod};
use crate::spec::Spec;

/// A certified (or, inside [`Error::NotCertified`], uncertified) shaper.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    /// Display name.
    pub name: String,
    /// Reference frequency, Hz.
    pub frequency: f64,
    /// Reference damping.
    pub damping: f64,
    /// The shaper, times in seconds, amplitudes summing to 1.
    pub shaper: Shaper,
    /// Which solver produced it.
    pub method: SolverMethod,
    /// Solver report (`None` for closed forms).
    pub report: Option<SolveReport>,
    /// The independent check against the spec.
    pub certificate: Certificate,
}

impl Design {
    /// The shaper with times in reference periods.
    pub fn shaper_in_periods(&self) -> Shaper {
        self.shaper
            .in_periods(self.frequency)
            .unwrap_or_else(|_| self.shaper.clone())
    }

    /// Duration in seconds.
    pub fn duration(&self) -> f64 {
        self.shaper.duration()
    }

    /// `Ok(self)` if the certificate passed, [`Error::NotCertified`] otherwise.
    pub fn certified(self) -> Result<Design, Error> {
        if self.certificate.passed {
            Ok(self)
        } else {
            Err(Error::NotCertified(Box::new(self)))
        }
    }
}

/// Options of [`design_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignOptions {
    /// Give up after this long (default [`DEFAULT_TIMEOUT`]; `None`: never).
    pub timeout: Option<Duration>,
}

/// The default solve-time cap: a spec that has not solved in two minutes is
/// reported as timed out rather than left to run.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(120);

impl Default for DesignOptions {
    fn default() -> Self {
        Self {
            timeout: Some(DEFAULT_TIMEOUT),
        }
    }
}

impl DesignOptions {
    /// Options from a user-given timeout in seconds (`None`: the default);
    /// anything but a positive finite number is a usage error.
    pub fn with_timeout_seconds(seconds: Option<f64>) -> Result<Self, Error> {
        match seconds {
            None => Ok(Self::default()),
            Some(t) if t.is_finite() && t > 0.0 && t < 1e9 => Ok(Self {
                timeout: Some(Duration::from_secs_f64(t)),
            }),
            Some(t) => Err(Error::Usage {
                message: format!("--timeout {t} is not a positive number of seconds"),
                help: "give e.g. --timeout 10".into(),
            }),
        }
    }
}

/// Designs and certifies the shaper a spec asks for.
///
/// The result passed its certificate; a shaper that fails it comes back as
/// [`Error::NotCertified`] (which still carries it, for inspection).
pub fn design(spec: &Spec) -> Result<Design, Error> {
    design_with(spec, DesignOptions::default())
}

/// [`design`] with options.
pub fn design_with(spec: &Spec, options: DesignOptions) -> Result<Design, Error> {
    let (shaper, method, report, requirements) = solve_spec(spec, options)?;
    finish(spec, shaper, method, Some(report), &requirements).certified()
}

/// The spec's own design and what a certificate must check, for holding any
/// shaper to the same region (`check --shaper`).
pub fn requirements_for(spec: &Spec, options: DesignOptions) -> Result<Requirements, Error> {
    if spec.curve.is_none() {
        // Bands alone: what to check does not depend on any design (and a
        // spec the band solver finds infeasible can still check a shaper).
        spec.validate()?;
        return Ok(compile::requirements(spec, &[]));
    }
    solve_spec(spec, options).map(|(_, _, _, req)| req)
}

/// Certifies `shaper` (times in seconds) against `requirements` and packages it.
pub fn finish(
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

fn solve_spec(spec: &Spec, options: DesignOptions) -> Result<Solved, Error> {
    spec.validate()?;
    let deadline = options.timeout.map(|t| Instant::now() + t);
    let f0 = spec.reference().frequency;
    let (periods, report, requirements) = match compile::compile(spec)? {
        Model::Exact(problem) => {
            let (solution, req) =
                crate::branches::best_exact(spec, &problem, spec.prefer(), deadline)?;
            (solution.shaper, solution.report, req)
        }
        Model::Convolve(problems) => {
            let mut solutions: Vec<(usize, ExactSolution)> = Vec::new();
            let mut shaper: Option<Shaper> = None;
            for mp in &problems {
                let mut s = solve_exact(&mp.problem, deadline)?;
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
                .map(|(m, s)| DesignedCurve::of(*m, s))
                .collect();
            let req = compile::requirements(spec, &designed);
            let report = combined_report(&solutions);
            let shaper = shaper.ok_or_else(|| CompileError::Unsupported("no modes".into()))?;
            (shaper, report, req)
        }
        Model::Band(problem) => solve_bands(spec, &problem, None, deadline)?,
        Model::Hybrid { band, exact } => solve_bands(spec, &band, Some(exact), deadline)?,
    };
    let shaper = periods
        .in_seconds(f0)
        .map_err(|e| CompileError::Unsupported(e.to_string()))?;
    Ok((shaper, report.method, report, requirements))
}

/// The band path: the band shaper, or the exact shaper it seeds (the spec's
/// `[curve]`, or for `method = "auto"` a known structure with the band
/// solution's impulse count) when that one certifies against the curve and
/// every band, and, without a `[curve]`, is no longer than the band shaper.
fn solve_bands(
    spec: &Spec,
    problem: &BandProblem,
    exact: Option<ExactProblem>,
    deadline: Option<Instant>,
) -> Result<(Shaper, SolveReport, Requirements), Error> {
    let band = solve_band(problem, deadline)?;
    let structure = clustered(&band.shaper, problem.step);
    let has_curve = exact.is_some();
    let exact = exact.or_else(|| {
        structure
            .as_ref()
            .and_then(|s| compile::polish_problem(spec, s.len()))
    });
    let mut fallback = Vec::new();
    if let Some(mut exact) = exact {
        if let Some(seed) = structure.as_ref().and_then(|s| exact_seed(&exact.model, s)) {
            exact.seeds.insert(0, seed);
        }
        if let Ok(solution) = solve_exact(&exact, deadline) {
            let designed = DesignedCurve::of(0, &solution);
            let req = compile::requirements(spec, std::slice::from_ref(&designed));
            let no_longer = solution.shaper.duration() <= band.shaper.duration() + 1e-12;
            if (has_curve || no_longer) && certify(&solution.shaper, &req).passed {
                let mut report = band.report.solve_report(SolverMethod::ConicNewton);
                report.iterations += solution.report.iterations;
                report.residual = solution.report.residual;
                return Ok((solution.shaper, report, req));
            }
            if has_curve {
                fallback.push(designed);
            }
        } else if has_curve {
            // No exact design: the curve's pinned conditions still apply.
            fallback.push(DesignedCurve::default());
        }
    }
    let req = compile::requirements(spec, &fallback);
    Ok((
        band.shaper,
        band.report.solve_report(SolverMethod::Conic),
        req,
    ))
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
