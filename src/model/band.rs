//! The band model: tolerance bands over a timing grid as a second-order cone
//! program (docs/mathematics.md).
//!
//! Impulses may sit at the grid times `t_k = k * step`; their amplitudes are
//! the unknowns. At one sample of a band (frequency `w`, damping `z`) the
//! scaled residual of [`crate::sensitivity`] is linear in the amplitudes,
//! `Q = sum_k A_k c_k` with `c_k = exp(-z w (t_N - t_k)) exp(i w_d t_k)` and
//! `t_N` the last column's time, so `V <= limit` is the cone
//! `|(Re Q, Im Q)| <= limit`. With trailing zero amplitudes `t_N` is later
//! than the real last impulse and the cone only a relaxation; the strategy
//! (`solve/band.rs`) cuts the grid and certifies with the real last impulse.
//!
//! Every program here is the epigraph form `minimise tau` subject to
//! `|Q| / limit <= tau` at every sample: the minimax of V/limit. A duration is
//! feasible when the optimum is at most 1, and the program is always feasible
//! (one impulse of amplitude 1 with a large tau), so an infeasible duration
//! still reports how close it came. Nothing here knows about spec files or
//! solver crates: [`ConicProgram`] is plain data that `solve/conic.rs` hands
//! to clarabel.

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::certify::AmplitudeRule;
use crate::kernel::uniform_time_terms;
use crate::sensitivity::Terms;

/// One tolerance band: `V <= limit` over a frequency range at a set of
/// damping ratios.
#[derive(Debug, Clone, PartialEq)]
pub struct BandRegion {
    /// Frequency of the band's mode as a ratio to the reference mode.
    pub mode_ratio: f64,
    /// Lower edge, ratio to the band's own mode.
    pub low: f64,
    /// Upper edge, ratio to the band's own mode.
    pub high: f64,
    /// Damping samples: what the certificate evaluates (the solver starts
    /// from a few of them and adds others where the curve is worst).
    pub dampings: Vec<f64>,
    /// The vibration limit over the band.
    pub limit: f64,
}

impl BandRegion {
    /// Angular frequency (radians per reference period) of `ratio` to the band's mode.
    pub fn angular(&self, ratio: f64) -> f64 {
        2.0 * PI * self.mode_ratio * ratio
    }
}

/// What the grid amplitudes may be (`[shaper] amplitudes` on a band spec).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BandAmplitudes {
    /// `A_k >= 0`.
    Positive,
    /// Any sign.
    Free,
    /// The convex relaxation of unity magnitude: partial sums
    /// `0 <= sum_{j<=k} A_j <= 1`, which implies `|A_k| <= 1`.
    Unity,
    /// `min <= A_k <= max` (with `min <= 0 < 1 <= max`).
    Bounded {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
}

impl BandAmplitudes {
    /// The grid's form of a requirement's amplitude rule: a curve's `unity`
    /// (+1, -1, +1, ...) is relaxed to partial sums in [0, 1] on the grid,
    /// as the band solver of a curve with bands searches it.
    pub(crate) fn from_rule(rule: AmplitudeRule) -> Self {
        match rule {
            AmplitudeRule::Positive => Self::Positive,
            AmplitudeRule::Free => Self::Free,
            AmplitudeRule::PartialSums
            | AmplitudeRule::Alternating
            | AmplitudeRule::UnitMagnitude => Self::Unity,
            AmplitudeRule::Bounded { min, max } => Self::Bounded { min, max },
        }
    }

    /// The certificate's rule a grid solution must meet.
    pub(crate) fn rule(self) -> AmplitudeRule {
        match self {
            Self::Positive => AmplitudeRule::Positive,
            Self::Free => AmplitudeRule::Free,
            Self::Unity => AmplitudeRule::PartialSums,
            Self::Bounded { min, max } => AmplitudeRule::Bounded { min, max },
        }
    }
}

/// What the band solver minimises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BandObjective {
    /// The shortest grid on which every band is met.
    Duration,
    /// The smallest worst V/limit over the bands with the last impulse at
    /// most at grid index `points` (the fixed duration).
    Peak {
        /// Grid index of the fixed duration.
        points: usize,
    },
}

/// Whether adjacent grid impulses may be merged into one impulse between
/// grid times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridUse {
    /// The grid is a design device: adjacent impulses are merged when the
    /// merged shaper still certifies (`step` in periods).
    Merge,
    /// The grid is a controller's sample grid: impulses stay on it
    /// (`step_seconds`).
    KeepOnGrid,
    /// As [`GridUse::Merge`], then the impulse times are refined off the
    /// grid (the continuous-time polish of a minimum-duration design).
    Polish,
}

/// A compiled band problem: everything the band strategy needs.
#[derive(Debug, Clone, PartialEq)]
pub struct BandProblem {
    /// The bands, all in reference periods.
    pub bands: Vec<BandRegion>,
    /// Grid step, reference periods.
    pub step: f64,
    /// Largest grid index: `max_points * step <= max_duration`.
    pub max_points: usize,
    /// Amplitude constraints.
    pub amplitudes: BandAmplitudes,
    /// What to minimise.
    pub objective: BandObjective,
    /// Whether impulses may leave the grid.
    pub grid_use: GridUse,
}

/// One point at which a band's cone is imposed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Index into [`BandProblem::bands`].
    pub band: usize,
    /// Ratio to the band's mode.
    pub ratio: f64,
    /// Damping ratio.
    pub damping: f64,
}

/// A cone of a [`ConicProgram`], covering consecutive rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cone {
    /// `s = 0` (equalities), of this many rows.
    Zero(usize),
    /// `s >= 0`, of this many rows.
    Nonnegative(usize),
    /// `s_0 >= |(s_1, ..., s_{d-1})|`, of dimension d.
    SecondOrder(usize),
}

impl Cone {
    /// Number of rows the cone covers.
    pub fn dimension(self) -> usize {
        match self {
            Cone::Zero(d) | Cone::Nonnegative(d) | Cone::SecondOrder(d) => d,
        }
    }
}

/// `minimise x' P x / 2 + objective . x` subject to `s = rhs - A x` in the
/// cones, rows in the order of `cones`. `A` is stored row by row, sparse; `P`
/// (positive semidefinite) by its upper triangle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConicProgram {
    /// Number of variables.
    pub variables: usize,
    /// Upper triangle of `P`: (row, column, value) with row <= column; empty
    /// for a linear objective.
    pub quadratic: Vec<(usize, usize, f64)>,
    /// Linear objective.
    pub objective: Vec<f64>,
    /// Rows of `A`: (column, coefficient) pairs.
    pub rows: Vec<Vec<(usize, f64)>>,
    /// Right-hand side `b`, one per row.
    pub rhs: Vec<f64>,
    /// Cones in row order.
    pub cones: Vec<Cone>,
}

/// A sparse row: `(column, coefficient)` pairs.
pub type SparseRow = Vec<(usize, f64)>;

/// An affine expression `row . x + constant`.
pub type Affine = (SparseRow, f64);

/// Builds a [`ConicProgram`] constraint by constraint, in any order: the
/// program lists the equalities first, then the inequalities, then the
/// second-order cones in the order they were added. The one way every
/// conic program of the crate (band programs, the tune's designs) is put
/// together.
#[derive(Debug, Clone, Default)]
pub struct ConicBuilder {
    objective: Vec<f64>,
    quadratic: Vec<(usize, usize, f64)>,
    equalities: Vec<(SparseRow, f64)>,
    inequalities: Vec<(SparseRow, f64)>,
    cones: Vec<Vec<(SparseRow, f64)>>,
}

impl ConicBuilder {
    /// A program over `variables` variables with a zero objective.
    pub fn new(variables: usize) -> Self {
        Self {
            objective: vec![0.0; variables],
            ..Self::default()
        }
    }

    /// Number of variables.
    pub fn variables(&self) -> usize {
        self.objective.len()
    }

    /// Appends `count` variables; the index of the first.
    pub fn add_variables(&mut self, count: usize) -> usize {
        let first = self.objective.len();
        self.objective.resize(first + count, 0.0);
        first
    }

    /// Adds `coefficient x[column]` to the objective (minimised).
    pub fn minimise(&mut self, column: usize, coefficient: f64) {
        self.objective[column] += coefficient;
    }

    /// Adds `value x[i] x[j]` (upper triangle, `i <= j`) to the quadratic
    /// part `x' P x / 2` of the objective.
    pub fn quadratic(&mut self, i: usize, j: usize, value: f64) {
        self.quadratic.push((i.min(j), i.max(j), value));
    }

    /// `row . x = rhs`.
    pub fn equal(&mut self, row: SparseRow, rhs: f64) {
        self.equalities.push((row, rhs));
    }

    /// `row . x <= rhs`.
    pub fn at_most(&mut self, row: SparseRow, rhs: f64) {
        self.inequalities.push((row, rhs));
    }

    /// `|(part_1, ..., part_k)| <= bound`, every one affine in `x`.
    pub fn norm_at_most(&mut self, bound: Affine, parts: Vec<Affine>) {
        // The program's slack is `rhs - A x`: an affine `r . x + c` is the
        // row `-r` with right-hand side `c`.
        let negated = |(row, c): Affine| -> (SparseRow, f64) {
            (row.into_iter().map(|(j, v)| (j, -v)).collect(), c)
        };
        self.cones
            .push(std::iter::once(bound).chain(parts).map(negated).collect());
    }

    /// The program.
    pub fn build(self) -> ConicProgram {
        let mut p = ConicProgram {
            variables: self.objective.len(),
            objective: self.objective,
            quadratic: self.quadratic,
            ..ConicProgram::default()
        };
        let add = |rows: Vec<(SparseRow, f64)>, cone: fn(usize) -> Cone, p: &mut ConicProgram| {
            if !rows.is_empty() {
                p.cones.push(cone(rows.len()));
                for (row, rhs) in rows {
                    p.rows.push(row);
                    p.rhs.push(rhs);
                }
            }
        };
        add(self.equalities, Cone::Zero, &mut p);
        add(self.inequalities, Cone::Nonnegative, &mut p);
        for cone in self.cones {
            add(cone, Cone::SecondOrder, &mut p);
        }
        p
    }
}

/// The epigraph program over impulses at given times, with the cone rows of
/// the samples cached so that a program is built once per set of times and
/// only new samples are evaluated when the sample set grows.
///
/// Variables: the amplitudes at `times` (in order), then `tau`.
#[derive(Debug, Clone)]
pub struct PeakProgram {
    times: Vec<f64>,
    amplitudes: BandAmplitudes,
    /// Smallest amplitude of the last column, if it is pinned.
    pin_last: Option<f64>,
    /// `(Re c_k / limit, Im c_k / limit)` per cached sample.
    rows: Vec<(Vec<f64>, Vec<f64>)>,
}

impl PeakProgram {
    /// A program for impulses at `times` (reference periods, increasing, the
    /// last one the grid end `t_N`). `pin_last` forces the last amplitude to
    /// at least that value, so that `t_N` is the real last impulse.
    pub fn new(times: Vec<f64>, amplitudes: BandAmplitudes, pin_last: Option<f64>) -> Self {
        Self {
            times,
            amplitudes,
            pin_last,
            rows: Vec::new(),
        }
    }

    /// The grid times of the columns.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Whether [`Self::reduced_costs`] applies: positive amplitudes, none pinned.
    pub fn priceable(&self) -> bool {
        self.amplitudes == BandAmplitudes::Positive && self.pin_last.is_none()
    }

    /// Number of samples whose rows are cached.
    pub fn cached(&self) -> usize {
        self.rows.len()
    }

    /// Evaluates the rows of `samples[self.cached()..]`; `samples` must
    /// extend the slice given before.
    pub fn extend(&mut self, problem: &BandProblem, samples: &[Sample]) {
        let t_ref = self.times.last().copied().unwrap_or(0.0);
        // On the full grid t_k = k dt the row is a geometric sequence in k.
        let dt = self.times.get(1).copied().unwrap_or(0.0);
        let uniform = self
            .times
            .iter()
            .enumerate()
            .all(|(k, &t)| t == k as f64 * dt);
        let mut terms = vec![Complex64::new(0.0, 0.0); self.times.len()];
        for s in &samples[self.rows.len().min(samples.len())..] {
            let band = &problem.bands[s.band];
            let w = band.angular(s.ratio);
            if uniform {
                uniform_time_terms(w, s.damping, dt, t_ref, &mut terms);
            } else {
                let direct = Terms::new(&self.times, t_ref, w, s.damping);
                for (k, c) in terms.iter_mut().enumerate() {
                    *c = direct.moment_d_amplitude(k, 0);
                }
            }
            let (re, im) = terms
                .iter()
                .map(|c| (c.re / band.limit, c.im / band.limit))
                .unzip();
            self.rows.push((re, im));
        }
    }

    /// The conic program over the cached samples.
    pub fn program(&self) -> ConicProgram {
        let all: Vec<usize> = (0..self.times.len()).collect();
        self.program_on(&all)
    }

    /// The program over the cached samples with only the amplitude columns
    /// `columns` (increasing indices into the times; every other amplitude
    /// is zero, and the reference time stays the last time). Variables:
    /// those amplitudes in order, then `tau` (then, for unity magnitude, the
    /// partial sums of [`partial_sum_variables`]). A pinned last amplitude
    /// needs the last column among `columns`.
    pub fn program_on(&self, columns: &[usize]) -> ConicProgram {
        debug_assert!(
            self.pin_last.is_none() || columns.last() == Some(&(self.times.len() - 1)),
            "a pinned program keeps its last column"
        );
        let n = columns.len();
        let tau = n;
        let mut p = ConicBuilder::new(n + 1);
        p.minimise(tau, 1.0);
        p.equal((0..n).map(|k| (k, 1.0)).collect(), 1.0);
        if self.amplitudes == BandAmplitudes::Unity {
            partial_sum_variables(n, &mut p);
        } else {
            amplitude_rows(self.amplitudes, n, &mut p);
        }
        if let Some(pin) = self.pin_last {
            // A_last >= pin.
            p.at_most(vec![(n - 1, -1.0)], -pin);
        }
        for (re, im) in &self.rows {
            // |(Re Q, Im Q)| / limit <= tau.
            let part = |c: &[f64]| -> SparseRow {
                columns
                    .iter()
                    .enumerate()
                    .map(|(j, &k)| (j, c[k]))
                    .collect()
            };
            p.norm_at_most(
                (vec![(tau, 1.0)], 0.0),
                vec![(part(re), 0.0), (part(im), 0.0)],
            );
        }
        p.build()
    }

    /// The reduced cost of every amplitude column at the dual point `z` of
    /// a [`Self::program_on`] program with positive amplitudes: the dual of
    /// the column's bound `A_k >= 0` that makes `z` dual feasible for the
    /// whole program, `z_sum - sum_j (Re c_jk z_j1 + Im c_jk z_j2) / limit_j`.
    /// If no column's is negative, `z` certifies that the restricted
    /// optimum is the whole program's (weak duality); a cost of `-e`
    /// bounds what the left-out columns can gain by `e` (the amplitudes sum
    /// to 1).
    pub fn reduced_costs(&self, z: &[f64]) -> Vec<f64> {
        let first = z.len() - 3 * self.rows.len();
        let mut costs = vec![z[0]; self.times.len()];
        for (j, (re, im)) in self.rows.iter().enumerate() {
            let (z1, z2) = (z[first + 3 * j + 1], z[first + 3 * j + 2]);
            for ((r, a), b) in costs.iter_mut().zip(re).zip(im) {
                *r -= a * z1 + b * z2;
            }
        }
        costs
    }
}

/// The inequalities of an amplitude rule on columns `0..n`.
fn amplitude_rows(rule: BandAmplitudes, n: usize, p: &mut ConicBuilder) {
    for sum in rule.bounded_sums(n) {
        let columns = || sum.columns.clone();
        if sum.low.is_finite() {
            p.at_most(columns().map(|j| (j, -1.0)).collect(), -sum.low);
        }
        if sum.high.is_finite() {
            p.at_most(columns().map(|j| (j, 1.0)).collect(), sum.high);
        }
    }
}

/// A sum of consecutive amplitudes and the bounds an amplitude rule puts
/// on it (`low` or `high` infinite when unbounded).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BoundedSum {
    /// The amplitude indices summed.
    pub(crate) columns: std::ops::RangeInclusive<usize>,
    /// Smallest value allowed.
    pub(crate) low: f64,
    /// Largest value allowed.
    pub(crate) high: f64,
}

impl BoundedSum {
    /// The sum over `amplitudes`.
    pub(crate) fn of(&self, amplitudes: &[f64]) -> f64 {
        amplitudes[self.columns.clone()].iter().sum()
    }
}

impl BandAmplitudes {
    /// Every sum of amplitudes the rule bounds on `n` impulses (beside the
    /// unit sum of all of them): each amplitude for positive and bounded
    /// amplitudes, the partial sums but the last (which is 1) for unity.
    pub(crate) fn bounded_sums(self, n: usize) -> Vec<BoundedSum> {
        let single = |low: f64, high: f64| {
            (0..n)
                .map(|k| BoundedSum {
                    columns: k..=k,
                    low,
                    high,
                })
                .collect()
        };
        match self {
            Self::Free => Vec::new(),
            Self::Positive => single(0.0, f64::INFINITY),
            Self::Bounded { min, max } => single(min, max),
            Self::Unity => (0..n.saturating_sub(1))
                .map(|k| BoundedSum {
                    columns: 0..=k,
                    low: 0.0,
                    high: 1.0,
                })
                .collect(),
        }
    }
}

/// The unity rule on columns `0..n` through partial-sum variables
/// `S_k = A_0 + ... + A_k` (after every other variable): `S_0 = A_0`,
/// `S_k = S_(k-1) + A_k`, `0 <= S_k <= 1` for `k < n - 1` (the last is 1 by
/// the sum row). The same feasible set as [`amplitude_rows`]' rows of whole
/// partial sums, whose fill makes the KKT factor of a grid program dense
/// (a grid of 58 columns: 114 rows of up to 57 terms); here every row has
/// at most three.
fn partial_sum_variables(n: usize, p: &mut ConicBuilder) {
    let sums = n.saturating_sub(1);
    let first = p.add_variables(sums);
    for k in 0..sums {
        let s = first + k;
        let mut row = vec![(s, 1.0), (k, -1.0)];
        if k > 0 {
            row.push((s - 1, -1.0));
        }
        p.equal(row, 0.0);
        p.at_most(vec![(s, -1.0)], 0.0);
        p.at_most(vec![(s, 1.0)], 1.0);
    }
}

/// One step of the continuous-time polish: the band constraints linearised
/// in the impulse times around a shaper (they are linear in the amplitudes
/// already), inside a trust region, minimising the last impulse's time.
///
/// Variables: the amplitudes `A'_0..A'_{m-1}`, then the times
/// `t'_1..t'_{m-1}` (`t'_0 = 0`: V does not change when every time moves
/// together). At a sample, with `Q(A, t) = sum_k A_k c_k(t)` and `c_k`
/// referred to the last impulse as everywhere,
/// `Q(A', t') ~ sum_k A'_k c_k(t) + sum_k dQ/dt_k (t'_k - t_k)`, and the
/// cone is `|that| / limit <= cap`. The step keeps every gap at least half
/// its size (impulses keep their order), each time within `trust` and each
/// amplitude within `amplitude_trust` of where it was, and the last
/// amplitude at least half its size (so that the reference time stays the
/// last impulse's).
#[derive(Debug, Clone)]
pub struct ShiftProgram<'a> {
    /// Impulse times (reference periods, the first 0, increasing).
    pub times: &'a [f64],
    /// Impulse amplitudes (summing to 1).
    pub amplitudes: &'a [f64],
    /// The amplitude rule.
    pub rule: BandAmplitudes,
    /// Largest change of a time (reference periods).
    pub trust: f64,
    /// Largest change of an amplitude.
    pub amplitude_trust: f64,
    /// Bound of `V / limit` at every sample in the linear model.
    pub cap: f64,
    /// The curvature of the step's objective: a positive semidefinite
    /// `(2m - 1) x (2m - 1)` matrix `H` (row-major, the variables' order),
    /// the objective becoming `t'_last + (x' - x)' H (x' - x) / 2`
    /// ([`lagrangian_curvature`]); `None` for the linear step.
    pub curvature: Option<&'a [f64]>,
    /// Smallest last time allowed (within the trust region): a step that
    /// restores feasibility without shortening sets it to the current last
    /// time; `None` leaves only the trust region.
    pub floor: Option<f64>,
}

impl ShiftProgram<'_> {
    /// The conic program over `samples` of `problem`'s bands.
    pub fn program(&self, problem: &BandProblem, samples: &[Sample]) -> ConicProgram {
        let m = self.times.len();
        let time = |k: usize| m + k - 1;
        let last = m - 1;
        let n = 2 * m - 1;
        let mut p = ConicBuilder::new(n);
        if m > 1 {
            p.minimise(time(last), 1.0);
        }
        if let Some(h) = self.curvature.filter(|h| h.len() == n * n) {
            // (x' - x)' H (x' - x) / 2 = x' H x' / 2 - (H x) . x' + const.
            let x: Vec<f64> = self
                .amplitudes
                .iter()
                .chain(&self.times[1..])
                .copied()
                .collect();
            for i in 0..n {
                let hx: f64 = (0..n).map(|j| h[i * n + j] * x[j]).sum();
                p.minimise(i, -hx);
                for j in i..n {
                    p.quadratic(i, j, h[i * n + j]);
                }
            }
        }
        p.equal((0..m).map(|k| (k, 1.0)).collect(), 1.0);
        amplitude_rows(self.rule, m, &mut p);
        for (k, &a) in self.amplitudes.iter().enumerate() {
            p.at_most(vec![(k, 1.0)], a + self.amplitude_trust);
            p.at_most(vec![(k, -1.0)], self.amplitude_trust - a);
        }
        let a_last = self.amplitudes[last];
        p.at_most(vec![(last, -a_last.signum())], -0.5 * a_last.abs());
        for k in 1..m {
            let t = self.times[k];
            p.at_most(vec![(time(k), 1.0)], t + self.trust);
            // t'_k >= t_k - trust, and t'_last >= its floor.
            let lowest = match self.floor {
                Some(floor) if k == last => floor.max(t - self.trust),
                _ => t - self.trust,
            };
            p.at_most(vec![(time(k), -1.0)], -lowest);
            // t'_k - t'_{k-1} >= half the gap.
            let half = 0.5 * (t - self.times[k - 1]);
            let mut row = vec![(time(k), -1.0)];
            if k > 1 {
                row.push((time(k - 1), 1.0));
            }
            p.at_most(row, -half);
        }
        let t_ref = self.times[last];
        for s in samples {
            let band = &problem.bands[s.band];
            let terms = Terms::new(self.times, t_ref, band.angular(s.ratio), s.damping);
            let mut re = Vec::with_capacity(2 * m - 1);
            let mut im = Vec::with_capacity(2 * m - 1);
            let (mut re0, mut im0) = (0.0, 0.0);
            for k in 0..m {
                let c = terms.moment_d_amplitude(k, 0) / band.limit;
                re.push((k, c.re));
                im.push((k, c.im));
            }
            for k in 1..m {
                let mut g = terms.moment_d_time(self.amplitudes[k], k, 0);
                if k == last {
                    g += terms.moment_d_reference_time(self.amplitudes, 0);
                }
                let g = g / band.limit;
                re.push((time(k), g.re));
                im.push((time(k), g.im));
                re0 -= g.re * self.times[k];
                im0 -= g.im * self.times[k];
            }
            p.norm_at_most((Vec::new(), self.cap), vec![(re, re0), (im, im0)]);
        }
        p.build()
    }
}

/// `Q = sum_k A_k c_k` at one frequency and damping (`c_k = exp(w (u t_k -
/// zeta t_ref))`, `t_ref` the last time) with its gradient and Hessian in
/// `x = (A_0..A_{m-1}, t_1..t_{m-1})` (the Hessian row-major, empty when not
/// asked for).
struct Local {
    q: Complex64,
    gradient: Vec<Complex64>,
    hessian: Vec<Complex64>,
}

fn local(times: &[f64], amplitudes: &[f64], w: f64, zeta: f64, second: bool) -> Local {
    let m = times.len();
    let n = 2 * m - 1;
    let last = m - 1;
    let t_ref = times[last];
    let u = crate::sensitivity::direction(zeta);
    let a = u * w;
    let alpha = Complex64::new(-w * zeta, 0.0);
    let c: Vec<Complex64> = times
        .iter()
        .map(|&t| (a * t + alpha * t_ref).exp())
        .collect();
    let q: Complex64 = c.iter().zip(amplitudes).map(|(c, &x)| c * x).sum();
    let time = |k: usize| m + k - 1;
    let mut gradient = vec![Complex64::new(0.0, 0.0); n];
    for k in 0..m {
        gradient[k] = c[k];
        if k > 0 {
            gradient[time(k)] = amplitudes[k] * a * c[k];
        }
    }
    if m > 1 {
        gradient[time(last)] += alpha * q;
    }
    let mut hessian = Vec::new();
    if second && m > 1 {
        hessian = vec![Complex64::new(0.0, 0.0); n * n];
        let mut add = |i: usize, j: usize, v: Complex64| {
            hessian[i * n + j] += v;
            if i != j {
                hessian[j * n + i] += v;
            }
        };
        for k in 0..m {
            // d2Q / dA_k dt_k, and through the reference time.
            if k > 0 {
                add(k, time(k), a * c[k]);
            }
            add(k, time(last), alpha * c[k]);
            if k > 0 {
                add(time(k), time(k), amplitudes[k] * a * a * c[k]);
                // Through the reference time: d/dt_last of A_k a c_k (on
                // the diagonal for the last impulse, from both sides).
                let both = if k == last { 2.0 } else { 1.0 };
                add(time(k), time(last), both * alpha * amplitudes[k] * a * c[k]);
            }
        }
        // d/dt_last of alpha Q (the last impulse's own terms are above).
        add(time(last), time(last), alpha * alpha * q);
    }
    Local {
        q,
        gradient,
        hessian,
    }
}

/// The curvature term of a second-order polish step at a shaper: the
/// Hessian, in `x = (A_0..A_{m-1}, t_1..t_{m-1})`, of the Lagrangian of the
/// band constraints `|Q_j(x)| / limit <= cap` at `samples`, each with its
/// conic dual `(z0, z1, z2)` from the last linearised program, projected onto
/// the positive semidefinite matrices (row-major, `(2m - 1)^2` entries).
///
/// The cone itself is exact in the program, so what the linear model misses
/// is the curvature of the map `x -> Q_j(x)`: `-(z1 Re Q_j'' + z2 Im Q_j'') /
/// limit` (with `z = lambda (1, -Q / |Q|)` at an active cone this is
/// `lambda Re(conj(Q) Q'') / (|Q| limit)`). A sample at a hump (a local
/// maximum in frequency strictly inside its band) stands for the maximum,
/// which moves with `x`: its term gains `-lambda V_xw V_wx' / (V_ww limit)`
/// (positive semidefinite, as `V_ww < 0`), by central differences in `w`.
pub fn lagrangian_curvature(
    problem: &BandProblem,
    times: &[f64],
    amplitudes: &[f64],
    samples: &[(Sample, [f64; 3])],
) -> Vec<f64> {
    let m = times.len().min(amplitudes.len());
    if m < 2 {
        return Vec::new();
    }
    let n = 2 * m - 1;
    let (times, amplitudes) = (&times[..m], &amplitudes[..m]);
    let mut h = vec![0.0; n * n];
    for (s, z) in samples {
        let lambda = z[0];
        if lambda.is_nan() || lambda <= 0.0 {
            continue;
        }
        let band = &problem.bands[s.band];
        let w = band.angular(s.ratio);
        let at = local(times, amplitudes, w, s.damping, true);
        for (hij, q2) in h.iter_mut().zip(&at.hessian) {
            *hij -= (z[1] * q2.re + z[2] * q2.im) / band.limit;
        }
        if !(s.ratio > band.low && s.ratio < band.high) {
            continue;
        }
        // V and its x-gradient at w - d, w, w + d.
        let d = 1e-4 * w;
        let value_and_gradient = |w: f64| {
            let l = local(times, amplitudes, w, s.damping, false);
            let v = l.q.norm();
            let g: Vec<f64> = l
                .gradient
                .iter()
                .map(|g| (l.q.conj() * g).re / v.max(f64::MIN_POSITIVE))
                .collect();
            (v, g)
        };
        let (v_lo, g_lo) = value_and_gradient(w - d);
        let (v_hi, g_hi) = value_and_gradient(w + d);
        let v = at.q.norm();
        let v_w = (v_hi - v_lo) / (2.0 * d);
        let v_ww = (v_hi - 2.0 * v + v_lo) / (d * d);
        // A maximum within a thousandth of the band of the sample.
        if !(v_ww < 0.0 && (v_w / v_ww).abs() < 1e-3 * w) {
            continue;
        }
        let v_xw: Vec<f64> = g_hi
            .iter()
            .zip(&g_lo)
            .map(|(a, b)| (a - b) / (2.0 * d))
            .collect();
        for i in 0..n {
            for j in 0..n {
                h[i * n + j] -= lambda * v_xw[i] * v_xw[j] / (v_ww * band.limit);
            }
        }
    }
    positive_part(h, n)
}

/// The positive semidefinite part of a symmetric matrix (negative
/// eigenvalues set to zero).
fn positive_part(h: Vec<f64>, n: usize) -> Vec<f64> {
    let matrix = nalgebra::DMatrix::from_row_slice(n, n, &h);
    let matrix = (&matrix + matrix.transpose()) * 0.5;
    let eigen = matrix.symmetric_eigen();
    let clipped = nalgebra::DVector::from_iterator(
        n,
        eigen
            .eigenvalues
            .iter()
            .map(|&l| if l.is_finite() { l.max(0.0) } else { 0.0 }),
    );
    let out = &eigen.eigenvectors
        * nalgebra::DMatrix::from_diagonal(&clipped)
        * eigen.eigenvectors.transpose();
    (0..n * n).map(|k| out[(k / n, k % n)]).collect()
}

/// Grid times `0, step, ..., points * step` (reference periods).
pub fn grid_times(step: f64, points: usize) -> Vec<f64> {
    (0..=points).map(|k| k as f64 * step).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaper::Shaper;
    use approx::abs_diff_eq;

    fn problem() -> BandProblem {
        BandProblem {
            bands: vec![BandRegion {
                mode_ratio: 1.0,
                low: 0.8,
                high: 1.2,
                dampings: vec![0.1],
                limit: 0.05,
            }],
            step: 0.25,
            max_points: 8,
            amplitudes: BandAmplitudes::Unity,
            objective: BandObjective::Duration,
            grid_use: GridUse::Merge,
        }
    }

    #[test]
    fn cone_rows_reproduce_the_scaled_residual() {
        // Independent: V of eq. 1 through the sensitivity module, with the
        // last grid time as the last impulse.
        let pb = problem();
        let times = grid_times(0.25, 4);
        let amps = [0.1, 0.2, 0.3, 0.15, 0.25];
        let mut prog = PeakProgram::new(times.clone(), pb.amplitudes, None);
        let samples = [Sample {
            band: 0,
            ratio: 0.9,
            damping: 0.1,
        }];
        prog.extend(&pb, &samples);
        let (re, im) = &prog.rows[0];
        let q = |row: &Vec<f64>| row.iter().zip(&amps).map(|(c, a)| c * a).sum::<f64>();
        let v = (q(re).powi(2) + q(im).powi(2)).sqrt() * 0.05;
        let shaper = Shaper::from_parts(&times, &amps).unwrap();
        let expect = crate::sensitivity::vibration(&shaper, 2.0 * PI * 0.9, 0.1);
        assert!(abs_diff_eq!(v, expect, epsilon = 1e-14), "{v} vs {expect}");
    }

    #[test]
    fn unity_program_has_partial_sum_variables_and_one_cone_per_sample() {
        let pb = problem();
        let mut prog = PeakProgram::new(grid_times(0.25, 3), pb.amplitudes, Some(1e-4));
        let samples: Vec<Sample> = [0.8, 1.0, 1.2]
            .iter()
            .map(|&ratio| Sample {
                band: 0,
                ratio,
                damping: 0.1,
            })
            .collect();
        prog.extend(&pb, &samples[..1]);
        prog.extend(&pb, &samples);
        let p = prog.program();
        // 4 columns, tau, 3 partial sums: the sum row and 3 definitions,
        // 2 * 3 bounds and the pin row, 3 cones of 3.
        assert_eq!(p.variables, 8);
        assert_eq!(
            p.cones,
            vec![
                Cone::Zero(4),
                Cone::Nonnegative(7),
                Cone::SecondOrder(3),
                Cone::SecondOrder(3),
                Cone::SecondOrder(3)
            ]
        );
        assert_eq!(p.rows.len(), 4 + 7 + 9);
        assert_eq!(
            p.rows.len(),
            p.cones.iter().map(|c| c.dimension()).sum::<usize>()
        );
        // S_2 = S_1 + A_2.
        assert_eq!(p.rows[3], vec![(7, 1.0), (2, -1.0), (6, -1.0)]);
    }

    /// `n` samples of band 0 evenly over `[low, high]` at one damping.
    fn band_samples(low: f64, high: f64, n: usize, damping: f64) -> Vec<Sample> {
        crate::sensitivity::grid(low, high, n)
            .map(|ratio| Sample {
                band: 0,
                ratio,
                damping,
            })
            .collect()
    }

    #[test]
    fn unity_programs_reach_the_optimum_of_whole_partial_sum_rows() {
        // The same feasible set as the rows `0 <= A_0 + ... + A_k <= 1`
        // written out (built here independently): the same minimax peak,
        // and amplitudes whose partial sums stay in [0, 1].
        use crate::solve::conic::{solve, ConicSettings};
        use crate::solve::Control;
        let pb = BandProblem {
            step: 0.05,
            max_points: 40,
            ..problem()
        };
        let samples = band_samples(0.8, 1.2, 7, 0.1);
        let n = 13;
        let mut prog = PeakProgram::new(grid_times(0.05, n - 1), pb.amplitudes, None);
        prog.extend(&pb, &samples);
        let ours = solve(
            &prog.program(),
            ConicSettings::default(),
            Control::unlimited(),
        );
        let mut whole = ConicBuilder::new(n + 1);
        whole.minimise(n, 1.0);
        whole.equal((0..n).map(|k| (k, 1.0)).collect(), 1.0);
        for k in 0..n - 1 {
            whole.at_most((0..=k).map(|j| (j, -1.0)).collect(), 0.0);
            whole.at_most((0..=k).map(|j| (j, 1.0)).collect(), 1.0);
        }
        for (re, im) in &prog.rows {
            let part = |c: &[f64]| -> SparseRow { c.iter().copied().enumerate().collect() };
            whole.norm_at_most(
                (vec![(n, 1.0)], 0.0),
                vec![(part(re), 0.0), (part(im), 0.0)],
            );
        }
        let reference = solve(
            &whole.build(),
            ConicSettings::default(),
            Control::unlimited(),
        );
        assert!(ours.solved() && reference.solved());
        let (tau, want) = (ours.x[n], reference.x[n]);
        assert!(abs_diff_eq!(tau, want, epsilon = 1e-7), "{tau} vs {want}");
        assert!(tau > 0.0, "{tau}");
        let mut sum = 0.0;
        for a in &ours.x[..n] {
            sum += a;
            assert!((-1e-7..=1.0 + 1e-7).contains(&sum), "{sum}");
        }
    }

    #[test]
    fn reduced_costs_price_the_columns_of_a_restricted_program() {
        // The SI band [0.6, 1.4] at 5 %, undamped, positive amplitudes on a
        // T/20 grid of 1.7 T, 9 samples.
        use crate::solve::conic::{solve, ConicSettings};
        use crate::solve::Control;
        let pb = BandProblem {
            bands: vec![BandRegion {
                mode_ratio: 1.0,
                low: 0.6,
                high: 1.4,
                dampings: vec![0.0],
                limit: 0.05,
            }],
            amplitudes: BandAmplitudes::Positive,
            ..problem()
        };
        let samples = band_samples(0.6, 1.4, 9, 0.0);
        let mut prog = PeakProgram::new(grid_times(0.05, 34), pb.amplitudes, None);
        prog.extend(&pb, &samples);
        assert!(prog.priceable());
        let n = prog.times().len();
        let solved = |columns: &[usize]| {
            let out = solve(
                &prog.program_on(columns),
                ConicSettings::default(),
                Control::unlimited(),
            );
            assert!(out.solved(), "{:?}", out.status);
            out
        };
        let all: Vec<usize> = (0..n).collect();
        let whole = solved(&all);
        // Over every column the reduced cost of column k is clarabel's own
        // multiplier of its bound row (row 1 + k), non-negative, and zero
        // where the amplitude is not (complementary slackness).
        let costs = prog.reduced_costs(&whole.z);
        for (k, &cost) in costs.iter().enumerate() {
            assert!(
                abs_diff_eq!(cost, whole.z[1 + k], epsilon = 1e-7),
                "column {k}"
            );
            assert!(cost > -1e-8, "column {k}: {cost}");
            if whole.x[k] > 1e-4 {
                assert!(cost < 1e-6, "column {k}: {cost}");
            }
        }
        // Restricted to the support, nothing prices in and the optimum is
        // the whole program's.
        let support: Vec<usize> = (0..n).filter(|&k| whole.x[k] > 1e-6).collect();
        assert!(support.len() < n / 2, "{support:?}");
        let restricted = solved(&support);
        assert!(abs_diff_eq!(
            restricted.x[support.len()],
            whole.x[n],
            epsilon = 1e-7
        ));
        assert!(prog.reduced_costs(&restricted.z).iter().all(|&c| c > -1e-7));
        // Without the support's columns the optimum is worse, and the
        // columns that would improve it price in with negative costs.
        let others: Vec<usize> = (0..n).filter(|k| !support.contains(k)).collect();
        let worse = solved(&others);
        assert!(worse.x[others.len()] > whole.x[n] + 1e-3);
        let costs = prog.reduced_costs(&worse.z);
        assert!(support.iter().any(|&k| costs[k] < -1e-3), "{costs:?}");
    }

    #[test]
    fn local_derivatives_match_central_differences() {
        // Independent: the scaled residual of eq. 1 through the sensitivity
        // module (referred to the last impulse), differenced twice.
        let times = [0.0, 0.31, 0.64, 1.02];
        let amps = [0.2, 0.35, 0.3, 0.15];
        let (w, zeta) = (2.0 * PI * 1.1, 0.1);
        let m = times.len();
        let n = 2 * m - 1;
        let q = |x: &[f64]| {
            let mut t = vec![0.0];
            t.extend_from_slice(&x[m..]);
            crate::sensitivity::scaled_residual(&Shaper::from_parts(&t, &x[..m]).unwrap(), w, zeta)
        };
        let x: Vec<f64> = amps.iter().chain(&times[1..]).copied().collect();
        let at = local(&times, &amps, w, zeta, true);
        assert!((at.q - q(&x)).norm() < 1e-14);
        let h = 1e-5;
        let shifted = |i: usize, d: f64| {
            let mut y = x.clone();
            y[i] += d;
            y
        };
        let analytic = |x: &[f64]| {
            let mut t = vec![0.0];
            t.extend_from_slice(&x[m..]);
            local(&t, &x[..m], w, zeta, false).gradient
        };
        for i in 0..n {
            let g = (q(&shifted(i, h)) - q(&shifted(i, -h))) / (2.0 * h);
            assert!(
                (at.gradient[i] - g).norm() < 1e-8,
                "gradient {i}: {} vs {g}",
                at.gradient[i]
            );
            // The Hessian's column i: the analytic gradient differenced (the
            // gradient itself is checked against q just above).
            let (up, down) = (analytic(&shifted(i, h)), analytic(&shifted(i, -h)));
            for j in 0..n {
                let second = (up[j] - down[j]) / (2.0 * h);
                assert!(
                    (at.hessian[j * n + i] - second).norm() < 1e-7,
                    "hessian {j} {i}: {} vs {second}",
                    at.hessian[j * n + i]
                );
            }
        }
    }

    #[test]
    fn shift_rows_are_the_residual_and_its_time_derivatives() {
        // Independent: central differences of the scaled residual of eq. 1
        // (sensitivity::scaled_residual, referred to the last impulse) in
        // each impulse time, the last one moving the reference time too.
        let pb = problem();
        let times = [0.0, 0.31, 0.64, 1.02];
        let amps = [0.2, 0.35, 0.3, 0.15];
        let sample = Sample {
            band: 0,
            ratio: 1.1,
            damping: 0.1,
        };
        let program = ShiftProgram {
            times: &times,
            amplitudes: &amps,
            rule: BandAmplitudes::Positive,
            trust: 0.01,
            amplitude_trust: 0.1,
            cap: 1.0,
            curvature: None,
            floor: None,
        }
        .program(&pb, &[sample]);
        let m = times.len();
        assert_eq!(program.variables, 2 * m - 1);
        let rows = program.rows.len();
        let (cap_row, re, im) = (
            &program.rows[rows - 3],
            &program.rows[rows - 2],
            &program.rows[rows - 1],
        );
        assert!(cap_row.is_empty() && program.rhs[rows - 3] == 1.0);
        let w = pb.bands[0].angular(sample.ratio);
        let q = |t: &[f64]| {
            crate::sensitivity::scaled_residual(&Shaper::from_parts(t, &amps).unwrap(), w, 0.1)
                / pb.bands[0].limit
        };
        let coefficient = |row: &Vec<(usize, f64)>, col: usize| {
            -row.iter().find(|e| e.0 == col).map_or(0.0, |e| e.1)
        };
        // At the current point the model is Q itself: amplitudes times c_k
        // plus the constant, whose time terms cancel.
        let at = q(&times);
        let model = |row: &Vec<(usize, f64)>, rhs: f64| {
            (0..m).map(|k| coefficient(row, k) * amps[k]).sum::<f64>()
                + (1..m)
                    .map(|k| coefficient(row, m + k - 1) * times[k])
                    .sum::<f64>()
                + rhs
        };
        assert!((model(re, program.rhs[rows - 2]) - at.re).abs() < 1e-12);
        assert!((model(im, program.rhs[rows - 1]) - at.im).abs() < 1e-12);
        let h = 1e-6;
        for k in 1..m {
            let (mut up, mut down) = (times, times);
            up[k] += h;
            down[k] -= h;
            let d = (q(&up) - q(&down)) / (2.0 * h);
            assert!((coefficient(re, m + k - 1) - d.re).abs() < 1e-6, "t_{k}");
            assert!((coefficient(im, m + k - 1) - d.im).abs() < 1e-6, "t_{k}");
        }
    }
}
