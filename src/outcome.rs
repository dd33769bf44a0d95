//! The outcome of a design: the shaper, how it was found, and its
//! certificate; and [`Certified`], a solver's shaper certified once, on its
//! way to becoming one.

use serde::Serialize;

use crate::certify::{certify_until, Certificate, PeriodShaper, Requirements, Unfinished};
use crate::shaper::{Shaper, ShaperError};
use crate::solve::{Control, Progress, SolveError, SolveReport, SolverMethod};
use crate::spec::Spec;

/// A shaper with its certificate (`certificate.passed` says whether it meets
/// its spec; [`Design::certified`] makes a failure an error).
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
    /// What the design is, where it differs from the literal request (e.g. a
    /// `[curve]` on a grid designed as its equivalent band).
    pub notes: Vec<String>,
    /// The shaper in reference periods, as it was certified.
    #[serde(skip)]
    periods: PeriodShaper,
}

impl Design {
    /// The shaper with times in reference periods (the one the certificate
    /// checked).
    pub fn shaper_in_periods(&self) -> Shaper {
        self.periods.shaper().clone()
    }

    /// Duration in seconds.
    pub fn duration(&self) -> f64 {
        self.shaper.duration()
    }
}

/// A shaper (times in reference periods) with the certificate it got, the
/// one time it was certified; every solving path hands these on, and a
/// choice among them (the shortest, the most insensitive) reads the kept
/// certificate instead of certifying again.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Certified {
    /// The shaper.
    pub shaper: PeriodShaper,
    /// Which solver produced it.
    pub method: SolverMethod,
    /// The solver's report (`None` for closed forms).
    pub report: Option<SolveReport>,
    /// Its certificate.
    pub certificate: Certificate,
}

impl Certified {
    /// Certifies `shaper` against `req`, telling `control`'s progress
    /// callback ([`Progress::Certifying`], once per certificate). Past
    /// `control`'s deadline or once it is cancelled the certificate is given
    /// up and this is the time-out or cancellation error, with the solves the
    /// report counted: never a certificate that failed only for lack of time.
    pub(crate) fn new(
        shaper: PeriodShaper,
        method: SolverMethod,
        report: Option<SolveReport>,
        req: &Requirements,
        control: Control<'_>,
    ) -> Result<Self, SolveError> {
        control.report(Progress::Certifying);
        let tried = report.as_ref().map_or(0, |r| r.seeds_tried);
        let certificate = certificate(&shaper, req, control, tried)?;
        Ok(Self {
            shaper,
            method,
            report,
            certificate,
        })
    }

    /// Whether the certificate passed.
    pub(crate) fn passed(&self) -> bool {
        self.certificate.passed
    }

    /// The design of `spec` this is: times in seconds, the notes of what the
    /// solver did.
    pub(crate) fn into_design(self, spec: &Spec) -> Result<Design, ShaperError> {
        let seconds = self.shaper.in_seconds(spec.reference().frequency)?;
        Ok(self.into_design_in_seconds(spec, seconds))
    }

    /// [`Certified::into_design`] for a shaper that came in seconds
    /// (`seconds`, of which this one is the conversion to periods): the
    /// design keeps those times as they were given.
    pub(crate) fn into_design_in_seconds(self, spec: &Spec, seconds: Shaper) -> Design {
        let reference = spec.reference();
        let notes = self
            .report
            .and_then(|r| polish_note(r, self.shaper.shaper().duration()))
            .into_iter()
            .collect();
        Design {
            name: spec.display_name(),
            frequency: reference.frequency,
            damping: reference.damping,
            shaper: seconds,
            method: self.method,
            report: self.report,
            certificate: self.certificate,
            notes,
            periods: self.shaper,
        }
    }
}

/// The certificate of `shaper` against `req` under `control`: past its
/// deadline or once cancelled, the time-out or cancellation error with
/// `tried` solves, never a certificate that failed for lack of time.
pub(crate) fn certificate(
    shaper: &PeriodShaper,
    req: &Requirements,
    control: Control<'_>,
    tried: usize,
) -> Result<Certificate, SolveError> {
    certify_until(shaper, req, &|| control.expired()).map_err(|Unfinished| control.stopped(tried))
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
