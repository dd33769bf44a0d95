//! Levenberg-Marquardt for square systems, through the `levenberg-marquardt`
//! crate (a port of MINPACK's `lmder`).
//!
//! Minimising `|F(x)|^2` with a trust region is slower than Newton near a
//! solution but converges from much farther away and survives singular
//! Jacobians, so it is the fallback when Newton stalls and the workhorse of
//! multi-start seeding. Its result is polished by Newton afterwards.
//!
//! Reference: J. J. Moré, "The Levenberg-Marquardt algorithm: implementation
//! and theory", *Numerical Analysis*, Lecture Notes in Mathematics 630, 1978.

use std::cell::RefCell;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn};

use super::newton::inf_norm;
use super::Control;
use crate::model::SquareSystem;

/// Outcome of [`levenberg_marquardt()`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LmResult {
    /// The final point.
    pub x: Vec<f64>,
    /// `|F(x)|_inf`.
    pub residual: f64,
    /// Function evaluations used.
    pub evaluations: usize,
    /// Whether the run ended early, at a window's end whose best point was
    /// not admissible (or, screening, that had stalled).
    pub stopped: bool,
}

/// Evaluations (per unknown and one) of a window: at its end a run's best
/// point must be admissible, and a screening run must have reduced its
/// residual norm by [`STALL_FACTOR`], for the run to go on.
const STALL_WINDOW: usize = 2;
/// Largest ratio of the best residual norm at the end of a window to the
/// best at its start for which a screening run goes on.
const STALL_FACTOR: f64 = 0.9;
/// Residual (infinity norm) within which a run's end point is worth a
/// Newton polish (Newton converges quadratically from there to a regular
/// root).
const NEAR_ROOT: f64 = 1e-6;

impl LmResult {
    /// Whether the run ended near a root ([`NEAR_ROOT`]).
    pub(crate) fn near_root(&self) -> bool {
        self.residual <= NEAR_ROOT
    }
}

struct Adapter<'a, S: SquareSystem> {
    system: &'a S,
    x: DVector<f64>,
    control: Control<'a>,
    watch: RefCell<Watch<'a>>,
}

/// A run's progress: its best point and residual norm, and the best norm
/// when the current window began.
struct Watch<'a> {
    window: usize,
    evaluations: usize,
    best: f64,
    best_x: Vec<f64>,
    window_best: f64,
    /// Whether a point may stand for a solution (the run ends at a window's
    /// end whose best point may not).
    admissible: &'a dyn Fn(&[f64]) -> bool,
    /// The largest ratio of the best norm at a window's end to that at its
    /// start for which the run goes on (a screening's [`STALL_FACTOR`]);
    /// `None`: the run goes on however slowly it gains.
    stall: Option<f64>,
    stopped: bool,
}

impl<'a> Watch<'a> {
    fn new(unknowns: usize, admissible: &'a dyn Fn(&[f64]) -> bool, stall: Option<f64>) -> Self {
        Self {
            window: STALL_WINDOW * (unknowns + 1),
            evaluations: 0,
            best: f64::INFINITY,
            best_x: Vec::new(),
            window_best: f64::INFINITY,
            admissible,
            stall,
            stopped: false,
        }
    }

    /// Records the residual `f` at `x`; false once the run has stopped.
    fn goes_on(&mut self, x: &[f64], f: &[f64]) -> bool {
        let norm = f.iter().map(|v| v * v).sum::<f64>().sqrt();
        // The first point stands for the best until a lower norm: finite
        // residuals whose squares overflow never compare lower.
        if norm < self.best || self.best_x.is_empty() {
            self.best = norm;
            self.best_x.clear();
            self.best_x.extend_from_slice(x);
        }
        self.evaluations += 1;
        if self.evaluations.is_multiple_of(self.window) {
            let stalled = self
                .stall
                .is_some_and(|factor| self.best > factor * self.window_best);
            self.stopped = stalled || !(self.admissible)(&self.best_x);
            self.window_best = self.best;
        }
        !self.stopped
    }
}

impl<S: SquareSystem> LeastSquaresProblem<f64, Dyn, Dyn> for Adapter<'_, S> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        // Returning no residual is how the crate lets a caller stop it.
        if self.control.expired() {
            return None;
        }
        let f = self.system.residual(self.x.as_slice());
        if !self.watch.borrow_mut().goes_on(self.x.as_slice(), &f) {
            return None;
        }
        f.iter()
            .all(|v| v.is_finite())
            .then(|| DVector::from_vec(f))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let j = self.system.jacobian(self.x.as_slice());
        let n = self.x.len();
        let m = j.len();
        let ok = j
            .iter()
            .all(|r| r.len() == n && r.iter().all(|v| v.is_finite()));
        ok.then(|| DMatrix::from_fn(m, n, |r, c| j[r][c]))
    }
}

/// Minimises `|F(x)|^2` from `x0`, with at most `patience` evaluations per
/// unknown, stopping early when `control` expires, and ending, at its best
/// point, at the end of a window of [`STALL_WINDOW`] evaluations per
/// unknown whose best point is not `admissible` (a run heading for a
/// solution that would be rejected: in the runs of issue 11's rows and the
/// shipped specs, every run that reached an acceptable root was admissible
/// at each window's end).
pub(crate) fn levenberg_marquardt<'a>(
    system: &'a impl SquareSystem,
    x0: &[f64],
    patience: usize,
    admissible: &'a dyn Fn(&[f64]) -> bool,
    control: Control<'a>,
) -> LmResult {
    minimise(
        system,
        x0,
        patience,
        Watch::new(x0.len(), admissible, None),
        control,
    )
}

/// [`levenberg_marquardt()`] for screening a seed: the run also ends, at
/// its best point, once a window has not reduced the residual norm by
/// [`STALL_FACTOR`] (a run creeping along a valley floor towards a nonzero
/// minimum; on `specs/second-mode-zero.toml` the screenings that converge
/// reduce it faster).
pub(crate) fn screen<'a>(
    system: &'a impl SquareSystem,
    x0: &[f64],
    patience: usize,
    admissible: &'a dyn Fn(&[f64]) -> bool,
    control: Control<'a>,
) -> LmResult {
    let watch = Watch::new(x0.len(), admissible, Some(STALL_FACTOR));
    minimise(system, x0, patience, watch, control)
}

fn minimise<'a>(
    system: &'a impl SquareSystem,
    x0: &[f64],
    patience: usize,
    watch: Watch<'a>,
    control: Control<'a>,
) -> LmResult {
    let start = Adapter {
        system,
        x: DVector::from_column_slice(x0),
        control,
        watch: RefCell::new(watch),
    };
    let (solved, report) = LevenbergMarquardt::new()
        .with_patience(patience)
        .with_ftol(1e-15)
        .with_xtol(1e-15)
        .with_gtol(1e-15)
        .minimize(start);
    // A stopped run was stopped at a trial point: its best is the last
    // accepted one.
    let watch = solved.watch.into_inner();
    let stopped = watch.stopped;
    let x: Vec<f64> = if stopped {
        watch.best_x
    } else {
        solved.x.iter().copied().collect()
    };
    let residual = inf_norm(&system.residual(&x));
    LmResult {
        x,
        residual: if residual.is_finite() {
            residual
        } else {
            f64::INFINITY
        },
        evaluations: report.number_of_evaluations,
        stopped,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::test_systems::Circle;

    /// A narrow curved valley `y = x^2` whose floor descends slowly
    /// towards a root far away at `x = -100`: Levenberg-Marquardt creeps.
    struct Valley;
    impl SquareSystem for Valley {
        fn dimension(&self) -> usize {
            2
        }
        fn residual(&self, x: &[f64]) -> Vec<f64> {
            vec![10.0 * (x[1] - x[0] * x[0]), 1.0 + 0.01 * x[0]]
        }
        fn jacobian(&self, x: &[f64]) -> Vec<Vec<f64>> {
            vec![vec![-20.0 * x[0], 10.0], vec![0.01, 0.0]]
        }
    }

    /// Finite residuals whose squares overflow: an infinite norm
    /// everywhere near the start.
    struct Overflowing;
    impl SquareSystem for Overflowing {
        fn dimension(&self) -> usize {
            2
        }
        fn residual(&self, x: &[f64]) -> Vec<f64> {
            vec![1e200 + x[0], 1e200 * (1.0 + x[1] * x[1])]
        }
        fn jacobian(&self, x: &[f64]) -> Vec<Vec<f64>> {
            vec![vec![1.0, 0.0], vec![0.0, 2e200 * x[1]]]
        }
    }

    #[test]
    fn a_run_whose_norm_overflows_is_judged_at_a_real_point() {
        // Every norm is infinite, so none is lower than the last: the
        // window's best point is the start, never an empty one (which a
        // model's admissibility test could not unpack).
        let seen = std::sync::Mutex::new(Vec::new());
        let admissible = |x: &[f64]| {
            seen.lock().unwrap().push(x.to_vec());
            false
        };
        let start = [1.0, 2.0];
        let r = levenberg_marquardt(&Overflowing, &start, 40, &admissible, Control::unlimited());
        let seen = seen.into_inner().unwrap();
        assert_eq!(seen, vec![start.to_vec()]);
        assert!(r.stopped);
        assert_eq!(r.x, start);
        // The window is 2 evaluations per unknown and one.
        assert_eq!(r.evaluations, 6);
    }

    #[test]
    fn screening_leaves_a_converging_run_alone() {
        let control = Control::unlimited();
        let full = levenberg_marquardt(&Circle, &[3.0, 1.0], 40, &|_| true, control);
        let screened = screen(&Circle, &[3.0, 1.0], 40, &|_| true, control);
        assert_eq!(screened, full);
        assert!(screened.near_root());
        assert!((screened.x[0] - 2f64.sqrt()).abs() < 1e-9);
        assert!((screened.x[1] - 2f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn screening_ends_a_creeping_run_at_its_best_point() {
        let control = Control::unlimited();
        let start = [1.0, 1.0];
        let full = levenberg_marquardt(&Valley, &start, 40, &|_| true, control);
        let screened = screen(&Valley, &start, 40, &|_| true, control);
        // The whole run uses its patience (40 per unknown and one) creeping.
        assert!(full.evaluations >= 100, "{}", full.evaluations);
        assert!(screened.evaluations < full.evaluations);
        // Stopped where a window gained less than 10 %: still far from the
        // root at x = -100 (|F| = 1 + 0.01 x there), and at a point of the
        // valley no worse than the start.
        assert!(!screened.near_root());
        let f = Valley.residual(&screened.x);
        assert_eq!(screened.residual, inf_norm(&f));
        let f0 = Valley.residual(&start);
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        assert!(norm(&f) <= norm(&f0));
        assert!(screened.x[0] > -100.0 + 1.0);
    }

    #[test]
    fn screening_ends_a_run_heading_for_an_inadmissible_point() {
        let control = Control::unlimited();
        let start = [1.0, 1.0];
        // The run creeps from x = 1 down the valley floor towards the root
        // at x = -100; a point left of its start is not admissible, so the
        // run ends at the first window's end (2 evaluations per unknown and
        // one), where the run that admits every point cannot yet stall (a
        // stall compares two windows).
        let admissible = |x: &[f64]| x[0] >= 1.0;
        let creeping = screen(&Valley, &start, 40, &|_| true, control);
        let screened = screen(&Valley, &start, 40, &admissible, control);
        assert!(!admissible(&creeping.x), "{:?}", creeping.x);
        assert!(!admissible(&screened.x), "{:?}", screened.x);
        assert!(
            screened.evaluations < creeping.evaluations,
            "{} {}",
            screened.evaluations,
            creeping.evaluations
        );
        // Ended earlier on a path whose best norm only falls.
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        assert!(norm(&Valley.residual(&screened.x)) >= norm(&Valley.residual(&creeping.x)));
        assert_eq!(screened.residual, inf_norm(&Valley.residual(&screened.x)));
    }
}
