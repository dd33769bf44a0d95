//! The certified branches a spec admits: every distinct solution of its
//! exact system that the branch search (`solve::branches`) finds, each
//! certified once against the spec's requirements, sorted by duration.
//!
//! [`design`](crate::design()) returns one of them (the shortest, or the
//! most insensitive with `prefer = "insensitivity"`); [`branches`] returns
//! them all, so a user can pick a longer one with, say, only positive
//! amplitudes or a wider insensitivity.
//!
//! ```
//! use inshape::spec::{CurveSpec, Mode, Spec, ZeroSpec};
//!
//! // Two-hump EI, V = 5 %, with an extra zero at 2.7 times the mode.
//! let curve = CurveSpec::humps(2, 0.05).with_zero(ZeroSpec::ratio(2.7));
//! let spec = Spec::new(Mode::hertz(1.0)).with_curve(curve);
//! let branches = inshape::branches::branches(&spec, &Default::default()).unwrap();
//! assert!(branches.len() >= 2);
//! assert!(branches.windows(2).all(|w| w[0].design.duration() <= w[1].design.duration()));
//! assert!(branches.iter().all(|b| b.design.certificate.passed));
//! ```

use serde::Serialize;

use crate::certify::Certificate;
use crate::compile::{self, Compiled};
use crate::error::Error;
use crate::hybrid::search_branches;
use crate::model::Model;
use crate::outcome::{Certified, Design};
use crate::pipeline::solve_compiled;
use crate::select::{certify_each, refusal};
use crate::solve::branches::Goal;
use crate::solve::{Progress, RunOptions};
use crate::spec::SpecInput;

/// One certified branch with the figures a user picks by.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Branch {
    /// The design (certified against the spec; failed only when it is the
    /// one solution listed because none certifies).
    pub design: Design,
    /// The smallest impulse amplitude.
    pub min_amplitude: f64,
    /// The certificate's worst margin: the smallest `limit - max V` over
    /// the curve region and every band (about 0 where humps touch the limit);
    /// `None` when the spec sets no limit (a `derivatives` curve alone).
    pub worst_margin: Option<f64>,
    /// The insensitivity width I(limit) of the reference curve.
    pub insensitivity: f64,
}

impl Branch {
    fn of(design: Design) -> Self {
        let min_amplitude = design
            .shaper
            .amplitudes()
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        Self {
            worst_margin: worst_margin(&design.certificate),
            insensitivity: design.certificate.insensitivity.width,
            min_amplitude,
            design,
        }
    }
}

/// The smallest `limit - worst V` over the curve regions and bands.
fn worst_margin(c: &Certificate) -> Option<f64> {
    c.curve
        .iter()
        .map(|r| r.limit - r.worst_value)
        .chain(c.bands.iter().map(|b| b.margin))
        .reduce(f64::min)
}

/// Every certified branch the search finds for `spec`, shortest first.
///
/// A spec that compiles to one exact system is searched for all its
/// branches; any other spec (bands, `multimode = "convolve"`, a `[curve]`
/// on a `[grid]`, which is designed as its equivalent band) has its one
/// design as the only branch. Every branch is certified against the spec's
/// own requirements (the same for all). When solutions exist but none
/// certifies, the list is the shortest solution alone, its certificate
/// failed (so `branches[0].design.certificate.passed` says which case it
/// is); no solution at all is the search's refusal ([`Error::Solve`]).
pub fn branches(
    spec: &(impl SpecInput + ?Sized),
    options: &RunOptions,
) -> Result<Vec<Branch>, Error> {
    let spec = spec.valid()?;
    let control = options.control();
    if spec.curve.is_some() && spec.bands.is_empty() && spec.grid.is_some() {
        return crate::design_with(&*spec, options).map(|d| vec![Branch::of(d)]);
    }
    control.report(Progress::Compiling);
    let Compiled {
        model,
        requirements,
    } = compile::compile(&spec)?;
    let Model::Exact(problem) = model else {
        let design = solve_compiled(&spec, model, &requirements, control)?.into_design(&spec)?;
        return Ok(vec![Branch::of(design)]);
    };
    let found = search_branches(&problem, control, Goal::Every);
    let all = certify_each(&found, Vec::new(), &requirements, control)?;
    let Some(shortest) = all.first() else {
        return Err(refusal(&problem, &found, control).into());
    };
    if !all.iter().any(Certified::passed) {
        // None certifies: the shortest, with its failed certificate.
        return Ok(vec![Branch::of(shortest.clone().into_design(&spec)?)]);
    }
    all.into_iter()
        .filter(Certified::passed)
        .map(|c| Ok(Branch::of(c.into_design(&spec)?)))
        .collect()
}
