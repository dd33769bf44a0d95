//! The cooperation of the two solvers, in one place.
//!
//! - **Band then exact** ([`solve_bands`]): a `[[band]]` spec is solved on its
//!   timing grid; the solution's clustered impulses seed the exact system of
//!   the spec's `[curve]` (or, for `method = "auto"`, of a known structure
//!   with the band solution's impulse count, [`polish_problem`], unless the
//!   grid is a controller's sample grid), whose
//!   shaper is returned when it certifies against the spec's requirements
//!   and, without a `[curve]`, is no longer than the band shaper.
//! - **Exact seeded by bands** ([`solve_exact`]): an exact system without a
//!   closed-form start carries band problems (compiled with it); when its own
//!   seeds find nothing, their clustered solutions are tried as seeds.

use std::f64::consts::PI;

use crate::certify::{PeriodShaper, Requirements};
use crate::compile::compile_curve;
use crate::model::band::{BandProblem, GridUse};
use crate::model::{At, Condition, ExactAmplitudes, ExactModel, ExactProblem, Seed};
use crate::outcome::Certified;
use crate::sensitivity::{Curve, ExtremumKind};
use crate::shaper::Shaper;
use crate::solve::band::clustered;
use crate::solve::branches::{Branches, Goal};
use crate::solve::exact::{BandSeeds, Bound};
use crate::solve::{self, solve_band, Control, ExactSolution, SolveError, SolverMethod};
use crate::spec::{Amplitudes, CurveSpec, Method, Minimize, Spec};

/// Solves an exact problem, with its band problems as the fallback seeds.
pub(crate) fn solve_exact(
    problem: &ExactProblem,
    control: Control<'_>,
) -> Result<ExactSolution, SolveError> {
    solve::exact::solve_exact(problem, control, &BandPath)
}

/// Every acceptable branch of an exact problem the branch search reaches
/// (or the shortest certified one, `goal`), with the band solvers seeding it
/// as in [`solve_exact`].
pub(crate) fn search_branches(
    problem: &ExactProblem,
    control: Control<'_>,
    goal: Goal<'_>,
) -> Branches {
    solve::branches::search_branches(problem, control, goal, &BandPath)
}

/// The band solvers as the exact solvers' seeds.
struct BandPath;

impl BandSeeds for BandPath {
    /// The seed from the `k`-th band problem of `problem`: its solution's
    /// clustered impulses.
    fn fallback(&self, problem: &ExactProblem, k: usize, control: Control<'_>) -> Option<Seed> {
        let band: &BandProblem = problem.band_seeds.get(k)?;
        let shaper = solve_band(band, control).ok()?.shaper;
        exact_seed(&problem.model, &clustered(&shaper, band.step)?)
    }

    fn shaper_seed(&self, model: &ExactModel, shaper: &Shaper) -> Option<Seed> {
        exact_seed(model, shaper)
    }
}

/// The band path: the band shaper, or the exact shaper it seeds (the spec's
/// `[curve]`, or for `method = "auto"` a known structure with the band
/// solution's impulse count) when that one certifies against `req` (the
/// curve, every band and every rule of the spec) and, without a `[curve]`,
/// is no longer than the band shaper. Each shaper is certified once; the
/// band shaper of a spec with a `[curve]` fails the curve's requirements
/// (it cannot hold exact zeros on a grid), and its certificate says so.
pub(crate) fn solve_bands(
    spec: &Spec,
    problem: &BandProblem,
    exact: Option<ExactProblem>,
    req: &Requirements,
    control: Control<'_>,
) -> Result<Certified, SolveError> {
    let band = solve_band(problem, control)?;
    let structure = clustered(&band.shaper, problem.step);
    let has_curve = exact.is_some();
    // On a controller's sample grid an exact shaper (its times off the
    // grid) fails the grid rule, so it is not solved for.
    let exact = exact.or_else(|| {
        structure
            .as_ref()
            .filter(|_| problem.grid_use != GridUse::KeepOnGrid)
            .and_then(|s| polish_problem(spec, s.len()))
    });
    if let Some(mut exact) = exact {
        if let Some(seed) = structure.as_ref().and_then(|s| exact_seed(&exact.model, s)) {
            exact.seeds.insert(0, seed);
        }
        // Without a `[curve]`, only an exact shaper no longer than the band
        // shaper is of use: the bound ends the solves that cannot be.
        let bound = if has_curve {
            Bound::NONE
        } else {
            Bound(band.shaper.duration() * (1.0 + SAME_OPTIMUM) + 1e-12)
        };
        if let Ok(solution) = solve::exact::solve_within(&exact, bound, control, &BandPath) {
            if solution.shaper.duration() <= bound.0 {
                let mut report = band.report.solve_report(SolverMethod::ConicNewton);
                report.iterations += solution.report.iterations;
                report.residual = solution.report.residual;
                let polished = Certified::new(
                    PeriodShaper::from_periods(solution.shaper),
                    SolverMethod::ConicNewton,
                    Some(report),
                    req,
                    control,
                )?;
                if polished.passed() {
                    return Ok(polished);
                }
            }
        }
    }
    Certified::new(
        PeriodShaper::from_periods(band.shaper),
        SolverMethod::Conic,
        Some(band.report.solve_report(SolverMethod::Conic)),
        req,
        control,
    )
}

/// Relative duration within which an exact structure counts as the same
/// optimum as the band shaper: the continuous-time polish converges to
/// about this (its last steps promise gains below 1e-6 of the duration, and
/// halving the grid step moves its answer by a few 1e-5), so an exact
/// solution this close is that optimum, solved exactly.
const SAME_OPTIMUM: f64 = 1e-4;

/// Most humps of a polish structure (the spec's own limit on `humps`).
const POLISH_MAX_HUMPS: u32 = 16;

/// For `method = "auto"` on a spec with a single band around the reference
/// mode at one damping ratio (minimum duration): the exact structure with
/// `impulses` impulses that a band solution of that count may polish to:
/// the symmetric (impulses - 2)-hump EI at the band's limit, or with unity
/// amplitudes the UM-ZV (3 impulses) and UM n-hump EI (2n + 3).
fn polish_problem(spec: &Spec, impulses: usize) -> Option<ExactProblem> {
    let [band] = spec.bands.as_slice() else {
        return None;
    };
    let single_damping = band.damping.is_none_or(|[lo, hi]| hi - lo < 1e-12);
    let duration = spec
        .objective
        .is_none_or(|o| o.minimize == Minimize::Duration);
    if spec.curve.is_some()
        || spec.solver.method != Method::Auto
        || band.mode != 0
        || !single_damping
        || !duration
        || impulses < 3
    {
        return None;
    }
    let zeta = band.damping.map_or(spec.reference().damping, |[lo, _]| lo);
    let curve = if spec.shaper.amplitudes == Amplitudes::Unity {
        match impulses {
            3 => CurveSpec::derivatives(0),
            n if n % 2 == 1 => CurveSpec::humps((n as u32 - 3) / 2, band.limit),
            _ => return None,
        }
    } else {
        CurveSpec::humps(impulses as u32 - 2, band.limit)
    };
    if curve.hump_count() > POLISH_MAX_HUMPS {
        return None;
    }
    compile_curve(spec, &curve, zeta, &[]).ok()
}

/// A seed for an exact model from a (clustered) shaper with the model's
/// impulse count: its times and amplitudes, and the unknown feature
/// frequencies read off the shaper's own curve (the extrema in order around
/// the pinned feature). `None` when the count or the curve does not fit.
pub(crate) fn exact_seed(model: &ExactModel, shaper: &Shaper) -> Option<Seed> {
    if shaper.len() != model.impulses {
        return None;
    }
    let amplitudes = match model.amplitudes {
        ExactAmplitudes::Unknown => shaper.amplitudes(),
        ExactAmplitudes::Alternating => Vec::new(),
    };
    let features: Vec<(At, ExtremumKind, f64)> = model
        .ordered
        .iter()
        .filter_map(|&c| match model.conditions[c] {
            Condition::Zero { at, damping, .. } => Some((at, ExtremumKind::Dip, damping)),
            Condition::Hump { at, damping, .. } => Some((at, ExtremumKind::Hump, damping)),
            Condition::Sum => None,
        })
        .collect();
    let mut frequencies = vec![0.0; model.frequencies];
    if model.frequencies > 0 {
        let pinned = features.iter().position(|f| matches!(f.0, At::Pinned(_)))?;
        let (At::Pinned(at), kind, damping) = features[pinned] else {
            return None;
        };
        let extrema = Curve::new(shaper, 2.0 * PI, damping).extrema(0.02, 4.0);
        let centre = extrema
            .iter()
            .enumerate()
            .filter(|(_, e)| e.kind == kind)
            .min_by(|a, b| (a.1.ratio - at).abs().total_cmp(&(b.1.ratio - at).abs()))?
            .0;
        for (j, f) in features.iter().enumerate() {
            if let At::Unknown(k) = f.0 {
                let e = extrema.get((centre + j).checked_sub(pinned)?)?;
                if e.kind != f.1 {
                    return None;
                }
                frequencies[k] = e.ratio;
            }
        }
    }
    Some(Seed {
        start: None,
        x: model.pack(&shaper.times(), &amplitudes, &frequencies),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::families;
    use approx::abs_diff_eq;

    #[test]
    fn exact_seed_reads_the_features_off_the_curve() {
        // The two-hump EI (eq. 16) seeds its own exact system: the unknown
        // feature frequencies are its zeros and humps from the closed form
        // (families::multi_hump_ei_features: zero, hump, [zero at 1], hump, zero).
        use crate::spec::{CurveSpec, Mode, Spec};
        let curve = CurveSpec::humps(2, 0.05);
        let spec = Spec::new(Mode::hertz(50.0)).with_curve(curve.clone());
        let problem = crate::compile::compile_curve(&spec, &curve, 0.0, &[]).unwrap();
        let shaper = families::two_hump_ei(0.05).unwrap();
        let seed = exact_seed(&problem.model, &shaper).unwrap();
        let unpacked = problem.model.unpack(&seed.x);
        let features = families::multi_hump_ei_features(2, 0.05).unwrap();
        let expect = [features[0], features[1], features[3], features[4]];
        assert_eq!(unpacked.frequencies.len(), 4);
        for (got, want) in unpacked.frequencies.iter().zip(expect) {
            assert!(abs_diff_eq!(*got, want, epsilon = 1e-9), "{got} vs {want}");
        }
        // A shaper of another impulse count seeds nothing.
        assert!(exact_seed(&problem.model, &families::ei(0.05).unwrap()).is_none());
    }
}
