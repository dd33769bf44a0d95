//! The clarabel backend: a [`ConicProgram`] in, a typed outcome out.
//!
//! Settings are chosen on purpose (see [`ConicSettings`] and docs/bands.md):
//! no printing, clarabel's default interior-point tolerances of 1e-8 (the
//! band strategy decides feasibility with a relative margin of 1e-5 on every
//! limit, 1000 times coarser), the QDLDL direct solver (the KKT systems are
//! small and sparse: a few hundred grid columns, three rows per sample),
//! iterative refinement off unless asked for, and an iteration cap well
//! above the 8 to 30 iterations these programs take.
//!
//! Status mapping: `Solved` is [`ConicStatus::Solved`]; `AlmostSolved`
//! (reduced tolerances met) is [`ConicStatus::AlmostSolved`], which the
//! strategy uses only after its own certification; primal infeasibility is
//! [`ConicStatus::Infeasible`] ("infeasible at this duration"); everything
//! else is [`ConicStatus::Failed`] with clarabel's status name.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::Control;
use crate::model::band::{Cone, ConicProgram};

/// Interior-point settings of the band solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConicSettings {
    /// Absolute and relative duality gap and feasibility tolerance (default 1e-8).
    pub tolerance: f64,
    /// Iteration cap (default 100).
    pub max_iterations: u32,
    /// clarabel's iterative refinement of every KKT solve (default off: it
    /// costs 40 % of the time on these small systems; the band strategy turns
    /// it on to retry a program that failed numerically).
    pub refinement: bool,
    /// The sparse LDL factorisation of the KKT systems (default QDLDL).
    pub backend: LdlBackend,
}

/// clarabel's direct solver for the KKT systems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LdlBackend {
    /// QDLDL, clarabel's default: a simplicial LDL.
    #[default]
    Qdldl,
    /// faer's supernodal LDL (the `faer` feature of this crate).
    #[cfg(feature = "faer")]
    Faer,
}

/// Above this `columns x samples^2` faer's supernodal factorisation beats
/// QDLDL on the band programs (measured: benches/ldl.rs, docs/performance.md).
#[cfg(feature = "faer")]
const FAER_WORK: f64 = 2.0e6;

impl LdlBackend {
    /// The faster backend for a band program with `columns` grid columns and
    /// `samples` cone samples: QDLDL, or faer (with the `faer` feature) for
    /// large grids with many samples, whose factor holds a dense block of
    /// about two rows per sample.
    pub fn for_size(columns: usize, samples: usize) -> Self {
        #[cfg(feature = "faer")]
        if columns as f64 * (samples as f64).powi(2) >= FAER_WORK {
            return Self::Faer;
        }
        let _ = (columns, samples);
        Self::Qdldl
    }

    fn name(self) -> &'static str {
        match self {
            Self::Qdldl => "qdldl",
            #[cfg(feature = "faer")]
            Self::Faer => "faer",
        }
    }
}

impl Default for ConicSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-8,
            max_iterations: 100,
            refinement: false,
            backend: LdlBackend::Qdldl,
        }
    }
}

/// How a conic solve ended.
#[derive(Debug, Clone, PartialEq)]
pub enum ConicStatus {
    /// Solved to the full tolerances.
    Solved,
    /// Solved to clarabel's reduced tolerances only: usable once certified.
    AlmostSolved,
    /// The constraints admit no point (for the band programs: no shaper at
    /// this duration meets the constraints).
    Infeasible,
    /// Iteration or time limit, numerical trouble, unboundedness: clarabel's
    /// status name.
    Failed(String),
}

/// The result of one conic solve.
#[derive(Debug, Clone, PartialEq)]
pub struct ConicOutcome {
    /// How it ended.
    pub status: ConicStatus,
    /// The primal point (meaningful for `Solved` and `AlmostSolved`).
    pub x: Vec<f64>,
    /// The dual point, one entry per row (`A' z = -objective`, `z` in the
    /// dual cones): what the band solver prices left-out columns with.
    pub z: Vec<f64>,
    /// Primal objective.
    pub objective: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Primal residual reported by clarabel.
    pub residual: f64,
}

impl ConicOutcome {
    /// Whether a primal point was found (to full or reduced accuracy).
    pub fn solved(&self) -> bool {
        matches!(self.status, ConicStatus::Solved | ConicStatus::AlmostSolved)
    }
}

/// Column-compressed upper triangle of `P`.
fn quadratic(program: &ConicProgram) -> CscMatrix<f64> {
    let n = program.variables;
    let mut entries: Vec<(usize, usize, f64)> = program
        .quadratic
        .iter()
        .copied()
        .filter(|&(i, j, v)| i <= j && j < n && v != 0.0)
        .collect();
    entries.sort_by_key(|&(i, j, _)| (j, i));
    let mut colptr = Vec::with_capacity(n + 1);
    let (mut rowval, mut nzval): (Vec<usize>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut next = entries.iter().peekable();
    colptr.push(0);
    for j in 0..n {
        while let Some(&(i, _, v)) = next.next_if(|e| e.1 == j) {
            if rowval.len() > colptr[j] && rowval.last() == Some(&i) {
                // A repeated entry adds up.
                *nzval.last_mut().expect("an entry of this column") += v;
            } else {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

/// Column-compressed `A` from the program's sparse rows.
fn csc(program: &ConicProgram) -> CscMatrix<f64> {
    let mut columns: Vec<Vec<(usize, f64)>> = vec![Vec::new(); program.variables];
    for (i, row) in program.rows.iter().enumerate() {
        for &(j, v) in row {
            if v != 0.0 {
                columns[j].push((i, v));
            }
        }
    }
    let mut colptr = Vec::with_capacity(program.variables + 1);
    let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
    colptr.push(0);
    for col in &columns {
        // Rows were visited in order, so each column is sorted already.
        for &(i, v) in col {
            rowval.push(i);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(program.rows.len(), program.variables, colptr, rowval, nzval)
}

fn cones(program: &ConicProgram) -> Vec<SupportedConeT<f64>> {
    program
        .cones
        .iter()
        .map(|c| match *c {
            Cone::Zero(d) => SupportedConeT::ZeroConeT(d),
            Cone::Nonnegative(d) => SupportedConeT::NonnegativeConeT(d),
            Cone::SecondOrder(d) => SupportedConeT::SecondOrderConeT(d),
        })
        .collect()
}

fn failed(status: impl Into<String>) -> ConicOutcome {
    ConicOutcome {
        status: ConicStatus::Failed(status.into()),
        x: Vec::new(),
        z: Vec::new(),
        objective: f64::NAN,
        iterations: 0,
        residual: f64::INFINITY,
    }
}

/// Solves `program` with clarabel.
pub(crate) fn solve(
    program: &ConicProgram,
    settings: ConicSettings,
    control: Control<'_>,
) -> ConicOutcome {
    if control.cancelled() {
        return failed("Cancelled");
    }
    let time_limit = match control.deadline {
        Some(d) => {
            let left = d.saturating_duration_since(Instant::now()).as_secs_f64();
            if left <= 0.0 {
                return failed("MaxTime");
            }
            left
        }
        None => f64::INFINITY,
    };
    let tol = settings.tolerance;
    let built = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(settings.max_iterations)
        .time_limit(time_limit)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .tol_infeas_abs(tol)
        .tol_infeas_rel(tol)
        .direct_solve_method(settings.backend.name().to_string())
        .iterative_refinement_enable(settings.refinement)
        .build();
    let Ok(clarabel_settings) = built else {
        return failed("invalid settings");
    };
    let p = quadratic(program);
    let a = csc(program);
    let mut solver = match DefaultSolver::new(
        &p,
        &program.objective,
        &a,
        &program.rhs,
        &cones(program),
        clarabel_settings,
    ) {
        Ok(s) => s,
        Err(e) => return failed(format!("invalid program: {e}")),
    };
    if control.cancel.is_some() || control.deadline.is_some() {
        // clarabel polls this once per interior-point iteration. Its own time
        // limit counts from its solve, not from before the setup above, so
        // the deadline is checked here too.
        let cancel = control.cancel.map(std::sync::Arc::clone);
        let deadline = control.deadline;
        solver.set_termination_callback(move |_| {
            cancel
                .as_ref()
                .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
                || deadline.is_some_and(|d| Instant::now() > d)
        });
    }
    solver.solve();
    let sol = &solver.solution;
    let status = match sol.status {
        SolverStatus::Solved => ConicStatus::Solved,
        SolverStatus::AlmostSolved => ConicStatus::AlmostSolved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            ConicStatus::Infeasible
        }
        other => ConicStatus::Failed(format!("{other:?}")),
    };
    // A primal point with NaN entries is no point at all.
    let status = if matches!(status, ConicStatus::Solved | ConicStatus::AlmostSolved)
        && sol.x.iter().any(|v| !v.is_finite())
    {
        ConicStatus::Failed("NumericalError".into())
    } else {
        status
    };
    ConicOutcome {
        status,
        x: sol.x.clone(),
        z: sol.z.clone(),
        objective: sol.obj_val,
        iterations: sol.iterations,
        residual: sol.r_prim,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::{abs_diff_eq, assert_abs_diff_eq};

    #[test]
    fn socp_matches_its_closed_form() {
        // minimise t s.t. |(x - 3, x - 1)| <= t: optimum x = 2, t = sqrt(2)
        // (the nearest point of the line to (3, 1)).
        let program = ConicProgram {
            variables: 2,
            objective: vec![0.0, 1.0],
            rows: vec![vec![(1, -1.0)], vec![(0, -1.0)], vec![(0, -1.0)]],
            rhs: vec![0.0, -3.0, -1.0],
            cones: vec![Cone::SecondOrder(3)],
            ..ConicProgram::default()
        };
        let out = solve(&program, ConicSettings::default(), Control::unlimited());
        assert_eq!(out.status, ConicStatus::Solved);
        assert!(abs_diff_eq!(out.x[0], 2.0, epsilon = 1e-7), "{:?}", out.x);
        assert_abs_diff_eq!(out.objective, 2f64.sqrt(), epsilon = 1e-7);
    }

    #[test]
    fn quadratic_objective_matches_its_closed_form() {
        // minimise (x0^2 + x0 x1 + x1^2) / 2 + x1 (P = [[1, 1/2], [1/2, 1]])
        // subject to x0 + x1 = 1 and x0 <= 2: the Lagrange conditions give
        // x0 - x1 = 2 from (x0 + x1 / 2, x0 / 2 + x1 + 1) = mu (1, 1),
        // so x = (3/2, -1/2); the bound is inactive.
        let program = ConicProgram {
            variables: 2,
            quadratic: vec![(0, 0, 1.0), (0, 1, 0.5), (1, 1, 1.0)],
            objective: vec![0.0, 1.0],
            rows: vec![vec![(0, 1.0), (1, 1.0)], vec![(0, 1.0)]],
            rhs: vec![1.0, 2.0],
            cones: vec![Cone::Zero(1), Cone::Nonnegative(1)],
        };
        let out = solve(&program, ConicSettings::default(), Control::unlimited());
        assert_eq!(out.status, ConicStatus::Solved);
        assert!(abs_diff_eq!(out.x[0], 1.5, epsilon = 1e-7), "{:?}", out.x);
        assert!(abs_diff_eq!(out.x[1], -0.5, epsilon = 1e-7), "{:?}", out.x);
    }

    #[test]
    fn contradictory_constraints_are_infeasible() {
        // x = 1 and x <= 0.
        let program = ConicProgram {
            variables: 1,
            objective: vec![0.0],
            rows: vec![vec![(0, 1.0)], vec![(0, 1.0)]],
            rhs: vec![1.0, 0.0],
            cones: vec![Cone::Zero(1), Cone::Nonnegative(1)],
            ..ConicProgram::default()
        };
        assert_eq!(
            solve(&program, ConicSettings::default(), Control::unlimited()).status,
            ConicStatus::Infeasible
        );
    }
}
