//! Column generation for the grid programs of positive amplitudes.
//!
//! A minimum-duration shaper has a handful of impulses on a grid of a few
//! hundred or thousand points, and the KKT factor of a grid program costs
//! about (columns) x (rows per sample x samples)^2 per interior-point
//! iteration. So the program is first solved over a few columns (evenly
//! spread, plus the neighbourhood of the last solution's impulses, scaled to
//! this grid); the dual point then prices every left-out column (its
//! reduced cost, [`PeakProgram::reduced_costs`]), the most negative ones
//! (each local minimum along the grid, with its neighbours) join, and the
//! program is solved again until no column's cost is below
//! `-PRICE_TOLERANCE`. By weak duality the restricted optimum is then within
//! that tolerance of the whole program's (the amplitudes sum to 1), far
//! inside the feasibility margin; where the optimum is unique, it is the
//! same point.

use super::amplitudes::support;
use super::Search;

use crate::model::band::PeakProgram;
use crate::solve::SolveError;

/// Grid programs with more columns than this are priced.
const PRICED_COLUMNS: usize = 48;
/// Evenly spread columns of the first restricted program.
const SPREAD_COLUMNS: usize = 24;
/// Reduced costs down to minus this count as non-negative: about ten times
/// what clarabel's dual tolerance of 1e-8 leaves in them.
const PRICE_TOLERANCE: f64 = 1e-7;
/// Pricing rounds before the whole program is solved instead.
const MAX_PRICING_ROUNDS: usize = 12;

impl Search<'_> {
    /// The grid program (its samples extended already) solved by column
    /// generation: `(tau, amplitudes on every column)`, or `None` when it
    /// does not apply (not positive amplitudes, few columns) or does not
    /// converge (too many columns or rounds, a failed solve); then the
    /// caller solves the whole program.
    pub(super) fn priced(
        &mut self,
        program: &PeakProgram,
    ) -> Result<Option<(f64, Vec<f64>)>, SolveError> {
        let n = program.times().len();
        if !program.priceable() || n <= PRICED_COLUMNS {
            return Ok(None);
        }
        let mut chosen = vec![false; n];
        for k in (0..n).step_by(n.div_ceil(SPREAD_COLUMNS)) {
            chosen[k] = true;
        }
        chosen[n - 1] = true;
        let last = (n - 1) as f64;
        for &f in &self.support {
            with_neighbours(&mut chosen, (f * last).round() as usize);
        }
        let failure = self.failure.take();
        for _ in 0..MAX_PRICING_ROUNDS {
            let columns: Vec<usize> = (0..n).filter(|&k| chosen[k]).collect();
            if 2 * columns.len() > n {
                break;
            }
            self.check_control()?;
            let restricted = program.program_on(&columns);
            let Some(out) = self.solve_conic(&restricted, columns.len(), self.samples.len())?
            else {
                break;
            };
            let costs = program.reduced_costs(&out.z);
            let mut priced_out = true;
            for k in 0..n {
                let cost = costs[k];
                if chosen[k] || cost >= -PRICE_TOLERANCE {
                    continue;
                }
                let left = k.checked_sub(1).map_or(f64::INFINITY, |j| costs[j]);
                let right = costs.get(k + 1).copied().unwrap_or(f64::INFINITY);
                if cost <= left && cost <= right {
                    priced_out = false;
                    with_neighbours(&mut chosen, k);
                }
            }
            if priced_out {
                let mut amplitudes = vec![0.0; n];
                for (&k, &a) in columns.iter().zip(&out.x) {
                    amplitudes[k] = a;
                }
                self.support = support(&amplitudes)
                    .into_iter()
                    .map(|k| k as f64 / last)
                    .collect();
                self.failure = failure;
                return Ok(Some((out.x[columns.len()], amplitudes)));
            }
        }
        // Not converged: the whole program decides (and reports any failure).
        self.failure = failure;
        Ok(None)
    }
}

/// Chooses column `k` and its neighbours on the grid.
fn with_neighbours(chosen: &mut [bool], k: usize) {
    let last = chosen.len() - 1;
    chosen[k.saturating_sub(1).min(last)..=(k + 1).min(last)].fill(true);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::band::grid_times;
    use crate::solve::band::amplitudes::support;
    use crate::solve::Control;
    use crate::spec::{Band, Mode, Spec};
    use approx::abs_diff_eq;

    #[test]
    fn priced_grid_programs_match_the_whole_programs() {
        // The SI band [0.6, 1.4] at 5 % on its T/100 grid, around the
        // minimum duration (1.71 T): column generation reaches the whole
        // program's optimum (to the pricing tolerance) and its support, on
        // far fewer columns.
        let spec = Spec::new(Mode::hertz(50.0)).with_band(Band::ratio(0.6, 1.4, 0.05));
        let problem = crate::compile::compile_bands(&spec.validated().unwrap());
        let mut search = Search::new(&problem, 1.71, Control::unlimited());
        for n in [165, 171, 180, 171] {
            let mut program =
                PeakProgram::new(grid_times(problem.step, n), problem.amplitudes, None);
            program.extend(&problem, &search.samples);
            let solves = search.report.solves;
            let (tau, amplitudes) = search.priced(&program).unwrap().expect("priced");
            let whole = crate::solve::conic::solve(
                &program.program(),
                Default::default(),
                Control::unlimited(),
            );
            assert!(
                abs_diff_eq!(tau, whole.x[n + 1], epsilon = 2.0 * PRICE_TOLERANCE),
                "{n}"
            );
            assert_eq!(support(&amplitudes), support(&whole.x[..=n]), "{n}");
            assert!(search.support.len() <= 12, "{:?}", search.support);
            // Warm-started from the last support, one or two rounds.
            assert!(search.report.solves - solves <= 3, "{n}");
        }
    }
}
