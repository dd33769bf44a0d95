//! Branch search: the distinct acceptable solutions of an exact system, not
//! just the one its structured seeds reach.
//!
//! A square system with extra zeros or unity amplitudes has many solution
//! branches; evenly spaced guesses and damping continuation reach some of
//! them, and often not the shortest. The search seeds the system on purpose
//! from every construction that is known to lie near a short branch, solves
//! each seed on its own (Newton, Levenberg-Marquardt as the fallback, the
//! acceptance rules of [`solve_exact`]), and keeps every distinct acceptable
//! solution, shortest first:
//!
//! - **structured seeds**: the compiler's own (closed forms continued in
//!   damping, evenly spaced multi-starts);
//! - **the base solution** (the curve without its extra zeros) with
//!   impulses split or inserted: every extra zero needs one more impulse
//!   (two with unity amplitudes), and short branches typically carry a small,
//!   closely spaced pair;
//! - **convolutions**: the base times a ZV for each extra zero, which cancels
//!   that zero exactly, with all but one pair of each factor merged back so
//!   the impulse count fits;
//! - **band relaxations**: the convex problem "V <= limit over the base
//!   notch, V ~ 0 at the extra zeros" at its minimum duration and a little
//!   above, its grid solution clustered to the system's impulse count;
//! - **past a fold**: where damping continuation of the closed form folds,
//!   the fold point perturbed along the Jacobian's null direction and
//!   stretched in time, and band relaxations at the target damping.
//!
//! Certification (each branch over its own designed zeros) is the
//! pipeline's job; this module only solves. A search for the shortest
//! certified branch alone ([`Goal::Shortest`], the default design) is handed
//! the certificate as a predicate: the seeds built from the base solution
//! are tried shortest first (in every search, so both find the same first
//! solution of a branch), and once a solution has passed, the structured
//! seeds longer than it by more than [`STRUCTURED_SLACK`] and the base
//! seeds longer by more than [`PRUNE_SLACK`] are not solved (the long
//! Levenberg-Marquardt runs of seeds that cannot win).
//!
//! The structured and base seeds form one stream, solved on every thread
//! of rayon's pool and recorded in order ([`Found::in_stream`]), so the
//! outcome is that of solving them one at a time.

use super::band::{clustered, solve_band};
use super::exact::{
    hump_limit, latest, max_damping, plausible, seeds_from_base, solve_exact, solve_seeds,
    BandSeeds, Bound, ExactSolution, NoBandSeeds, STRUCTURED_SLACK,
};
use super::lm::screen;
use super::newton::{newton, newton_while, NewtonSettings, NewtonStop};
use super::{Control, Progress, SolveError, SolverMethod};
use crate::model::band::{BandAmplitudes, BandObjective, BandProblem, BandRegion, GridUse};
use crate::model::{At, Condition, ExactAmplitudes, ExactModel, ExactProblem, Seed};
use crate::shaper::Shaper;
use std::f64::consts::PI;
use std::sync::{Condvar, Mutex, MutexGuard};

/// What a branch search found.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Branches {
    /// Distinct acceptable solutions, shortest first.
    pub solutions: Vec<ExactSolution>,
    /// Seeds tried, all generators together.
    pub seeds_tried: usize,
    /// Smallest residual reached by a seed that did not converge.
    pub best_residual: f64,
    /// Where damping continuation of the structured seeds folded, if it did.
    pub fold: Option<f64>,
    /// The structured path's own error, when it found nothing.
    pub structured_error: Option<SolveError>,
}

/// Relative difference in duration below which two solutions are one branch
/// (together with [`SAME_TIMES`]).
const SAME_DURATION: f64 = 1e-7;
/// Largest difference of impulse times (periods) within one branch.
const SAME_TIMES: f64 = 1e-6;
/// Levenberg-Marquardt evaluations per unknown when screening a generated
/// seed (the structured seeds get the exact solver's full budget).
const SCREEN_PATIENCE: usize = 40;
/// Newton iterations when screening a generated seed (Levenberg-Marquardt
/// takes over after them): on `specs/second-mode-zero.toml` the screenings
/// that converge take 7 to 17, the others wander to any limit.
const SCREEN_ITERATIONS: usize = 30;
/// Gaps (periods) of the small splits of one impulse into a close pair.
const SPLIT_GAPS: [f64; 2] = [0.04, 0.12];
/// Amplitude (fraction of the sum) of an inserted impulse.
const INSERTED: f64 = 0.05;
/// Most seeds built from the base solution per extra zero combination.
const MAX_COMBINATIONS: usize = 96;
/// Widths of the band relaxations' notch relative to the base's: the notch
/// of the solution sought is a little narrower or wider.
const NOTCH_WIDENING: [f64; 3] = [0.95, 0.85, 1.05];
/// Grid step of band-relaxation seeds (periods).
const SEED_STEP: f64 = 0.01;
/// Limit of the narrow bands standing in for zeros.
const ZERO_LIMIT: f64 = 0.002;
/// Half-width (ratio) of a narrow band standing in for an extra zero.
const ZERO_WIDTH: f64 = 0.01;
/// Steps along the fold's null direction, relative to the point's size,
/// the most productive first (0.3 reached both folds of issue 11).
const FOLD_STEPS: [f64; 4] = [0.3, 0.15, 0.6, 0.05];
/// Time stretches of the fold point.
const FOLD_STRETCHES: [f64; 4] = [1.0, 1.02, 0.97, 1.05];

/// How much longer than the shortest certified solution so far a generated
/// seed may be and still be solved in a [`Goal::Shortest`] search (a seed
/// converges near its own duration: the shipped specs' branches lie within
/// 0.01 % of the seeds that reach them).
const PRUNE_SLACK: f64 = 0.02;

/// Fewest unknowns at which [`Found::in_stream`] spreads its seeds over
/// rayon's threads. Below, a seed's solve is short (`specs/damping-robust.toml`,
/// 7 unknowns: 10 to 200 µs), and a second thread cost more than it gave:
/// 0.35 ms more CPU time per design (its worker idling between seeds) and,
/// at a load of 5, twice the wall time (a thread waits for the other's seed
/// while that one is preempted).
const PARALLEL_UNKNOWNS: usize = 10;

/// Scattered starts of the last-resort multistart (only when no other
/// generator found a branch; it stops at the first).
const MULTISTARTS: usize = 200;

/// A pseudo-random number in [0, 1) from `(k, j)`: the SplitMix64 finaliser
/// of both, so that start `k` is the same on every run and platform.
fn scatter(k: usize, j: usize) -> f64 {
    let mut z = (k as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((j as u64).wrapping_mul(0xD1B5_4A32_D192_ED03))
        .wrapping_add(0x2545_F491_4F6C_DD1D);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// The `k`-th scattered start of `model`: a random duration of 0.15 to 0.9
/// half-periods per impulse step, times uniform or evenly spaced with
/// jitter, random positive amplitudes (alternating unity ones kept), and
/// the curve's features spread evenly or geometrically about the pinned one,
/// a third of them with the top zero far out (where a damped curve past a
/// fold ends).
fn scattered_seed(model: &ExactModel, k: usize) -> Option<Seed> {
    let n = model.impulses;
    let mut next = {
        let mut j = 0;
        move || {
            j += 1;
            scatter(k, j)
        }
    };
    let span = (n.max(2) - 1) as f64;
    let d = span * (0.15 + 0.75 * next());
    let mut times: Vec<f64> = if next() < 0.5 {
        (1..n).map(|_| d * next()).collect()
    } else {
        let h = d / span;
        (1..n)
            .map(|i| (i as f64 + 0.6 * next() - 0.3) * h)
            .collect()
    };
    times.sort_by(f64::total_cmp);
    if let Some(last) = times.last_mut() {
        *last = d;
    }
    times.insert(0, 0.0);
    let amplitudes: Vec<f64> = if model.amplitudes == ExactAmplitudes::Alternating {
        (0..n)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect()
    } else {
        let a: Vec<f64> = (0..n).map(|_| 0.2 + 0.8 * next()).collect();
        let sum: f64 = a.iter().sum();
        a.iter().map(|v| v / sum).collect()
    };
    // The ordered features: where the pinned one sits, the others spread.
    let ats: Vec<At> = model
        .ordered
        .iter()
        .filter_map(|&c| model.conditions[c].at())
        .collect();
    let m = ats.len();
    let pinned = ats.iter().position(|a| matches!(a, At::Pinned(_)));
    let mut frequencies = vec![1.0; model.frequencies];
    if let Some(p) = pinned {
        let centre = match ats[p] {
            At::Pinned(r) => r,
            At::Unknown(_) => 1.0,
        };
        let half = 0.2 + 0.5 * next();
        let (below, above) = (0.1 + 0.3 * next(), 0.1 + 0.7 * next());
        let geometric = next() < 0.5;
        let mut ratios: Vec<f64> = (0..m)
            .map(|j| {
                let step = j as f64 - p as f64;
                centre
                    * match (geometric, step < 0.0) {
                        (false, _) => 1.0 + 2.0 * half * step / (m.max(2) - 1) as f64,
                        (true, true) => (below * step).exp(),
                        (true, false) => (above * step).exp(),
                    }
            })
            .collect();
        if m > p + 1 && next() < 1.0 / 3.0 {
            ratios[m - 1] = ratios[m - 2] * (1.5 + 4.5 * next());
        }
        if ratios.first().is_some_and(|&r| r <= 0.05) {
            return None;
        }
        for (at, r) in ats.iter().zip(&ratios) {
            if let At::Unknown(i) = *at {
                *frequencies.get_mut(i)? = *r;
            }
        }
    } else if model.frequencies > 0 {
        return None;
    }
    Some(Seed {
        start: None,
        x: model.pack(&times, &amplitudes, &frequencies),
    })
}

/// What a branch search is for.
#[derive(Clone, Copy)]
pub(crate) enum Goal<'a> {
    /// Every branch the generators reach (`--branches`, `--branch K`,
    /// `prefer = "insensitivity"`).
    Every,
    /// The shortest branch that passes the predicate (its certificate):
    /// generated seeds that cannot win are skipped (see the module docs).
    Shortest(&'a (dyn Fn(&ExactSolution) -> bool + Sync)),
}

/// Searches `problem` for every acceptable solution branch its seed
/// generators reach (see the module docs), or for the shortest certified
/// one (`goal`). `band` gives the problem's band seeds and turns a band
/// shaper into a seed (the band and exact solvers cooperate through it, as
/// in [`solve_exact`]).
pub(crate) fn search_branches(
    problem: &ExactProblem,
    control: Control<'_>,
    goal: Goal<'_>,
    band: &dyn BandSeeds,
) -> Branches {
    let mut found = Found::new(problem, control, goal);
    let quiet = found.quiet();
    let base = problem
        .base
        .as_deref()
        .and_then(|b| solve_exact(b, quiet, band).ok());
    let generated: Vec<Seed> = base
        .as_ref()
        .map(|base| {
            seeds_from_base(&problem.model, base)
                .into_iter()
                .chain(base_seeds(problem, base))
                .collect()
        })
        .unwrap_or_default();
    // The structured seeds in the compiler's order (the likeliest first),
    // which decides which seed's solution stands for a branch, then the
    // generated ones shortest first (stable: seeds of one duration keep
    // the generators' order).
    let mut queued: Vec<Queued<'_>> = problem
        .seeds
        .iter()
        .map(|seed| Queued::new(&problem.model, seed, Generator::Structured))
        .collect();
    let mut rest: Vec<Queued<'_>> = generated
        .iter()
        .map(|seed| Queued::new(&problem.model, seed, Generator::Base))
        .collect();
    rest.sort_by(|a, b| a.duration.total_cmp(&b.duration));
    queued.extend(rest);
    found.in_stream(&queued, &|q, bound| {
        q.generator.solve(problem, q.seed, bound, quiet)
    });
    let mut notch = base.as_ref().map(|b| b.zeros.clone());
    if let Some(fold) = found.fold {
        if let Some((point, seeds)) = fold_seeds(problem, fold, found.quiet()) {
            notch = notch.or(Some(point.zeros));
            // Reach, not a census: past a fold the first branch found ends
            // the search (each seed costs a long Levenberg-Marquardt run).
            for seed in seeds {
                if !found.solutions.is_empty() {
                    break;
                }
                found.try_generated(seed);
            }
        }
    }
    if found.solutions.is_empty() {
        // The compiler's band seeds, then relaxations of the base notch.
        for k in 0..problem.band_seeds.len() {
            if let Some(seed) = band.fallback(problem, k, found.quiet()) {
                found.try_generated(seed);
            }
        }
    }
    if found.solutions.is_empty() {
        for seed in band_seeds(problem, notch.as_deref(), found.quiet(), band) {
            found.try_generated(seed);
        }
    }
    // Last resort: scattered starts, up to the first branch.
    for k in 0..MULTISTARTS {
        if !found.solutions.is_empty() || found.timed_out() {
            break;
        }
        if let Some(seed) = scattered_seed(&problem.model, k) {
            found.try_generated(seed);
        }
    }
    found.finish()
}

/// The generator a seed comes from: how it is solved and how far its
/// solution may move from it.
#[derive(Clone, Copy)]
enum Generator {
    /// The compiler's structured seeds, solved with the full budget.
    Structured,
    /// Seeds built from the base solution, screened first.
    Base,
}

impl Generator {
    /// How much longer than the shortest certified solution so far a seed
    /// of this generator may be and still be solved.
    fn slack(self) -> f64 {
        match self {
            Generator::Structured => STRUCTURED_SLACK,
            Generator::Base => PRUNE_SLACK,
        }
    }

    /// How many seeds, per thread, a stream hands out past the last one
    /// recorded when this generator's seed is next: more keeps the threads
    /// busy past a slow seed, fewer spends less on seeds that a bound not
    /// yet recorded would skip. The structured seeds spread from 1.1 to
    /// 4.2 T on `specs/second-mode-zero.toml`, so a stale bound would let
    /// a long one through (its 2.4 T seed creeps for 130 M instructions),
    /// and they go as in waves; the generated ones come shortest first, so
    /// a stale bound lets through at most a few just past the winner.
    fn lookahead(self) -> usize {
        match self {
            Generator::Structured => 1,
            Generator::Base => 2,
        }
    }

    /// Solves `seed` as this generator's seeds are solved, giving it up
    /// once it heads out of reach of `bound` ([`Bound::within_reach`]).
    fn solve(
        self,
        problem: &ExactProblem,
        seed: &Seed,
        bound: Bound,
        control: Control<'_>,
    ) -> Outcome {
        match self {
            Generator::Structured => {
                Outcome::Solved(Box::new(solve_single(problem, seed, bound, control)))
            }
            Generator::Base => screened(problem, seed, bound, control),
        }
    }
}

/// A seed waiting in [`Found::in_stream`].
struct Queued<'s> {
    seed: &'s Seed,
    duration: f64,
    generator: Generator,
}

impl<'s> Queued<'s> {
    fn new(model: &ExactModel, seed: &'s Seed, generator: Generator) -> Self {
        Self {
            seed,
            duration: latest(model, &seed.x),
            generator,
        }
    }
}

/// The shared state of [`Found::in_stream`].
struct Stream<'f, 'a> {
    found: &'f mut Found<'a>,
    /// The next seed to hand out.
    next: usize,
    /// Seeds recorded (or skipped) so far, in order.
    recorded: usize,
    /// Per seed: not done yet (`None`), skipped (`Some(None)`), or its
    /// outcome.
    done: Vec<Option<Option<Outcome>>>,
    /// A seed's solve panicked: nothing more is handed out, and the
    /// threads waiting for its outcome stop (the panic then propagates out
    /// of the scope).
    abandoned: bool,
}

/// What a thread of [`Found::in_stream`] does next.
enum Claim {
    /// Solve this seed, under the bound recorded so far.
    Seed(usize, Bound),
    /// Wait for the seeds before to be recorded.
    Wait,
    /// Nothing is left to hand out.
    None,
}

impl Stream<'_, '_> {
    /// The next seed to solve, skipping those the recorded bound rules
    /// out (the bound only falls, so their turn would skip them too), and
    /// at most its generator's lookahead times `width` seeds past the last
    /// one recorded.
    fn claim(&mut self, queued: &[Queued<'_>], width: usize) -> Claim {
        if self.abandoned {
            return Claim::None;
        }
        while let Some(q) = queued.get(self.next) {
            if self.found.may_win(q.duration, q.generator.slack()) {
                break;
            }
            self.done[self.next] = Some(None);
            self.next += 1;
        }
        self.drain(queued);
        match queued.get(self.next) {
            None => Claim::None,
            Some(q) if self.next < self.recorded + q.generator.lookahead() * width => {
                self.next += 1;
                Claim::Seed(self.next - 1, self.found.bound)
            }
            Some(_) => Claim::Wait,
        }
    }

    /// Records, in order, the outcomes that are in, each judged against
    /// the bound the seeds before it left.
    fn drain(&mut self, queued: &[Queued<'_>]) {
        while let Some(slot) = self.done.get_mut(self.recorded) {
            let Some(outcome) = slot.take() else {
                return;
            };
            let q = &queued[self.recorded];
            if let Some(outcome) = outcome {
                if self.found.may_win(q.duration, q.generator.slack()) {
                    self.found.record(outcome);
                }
            }
            self.recorded += 1;
        }
    }
}

/// Held by each thread of [`Found::in_stream`]: if the thread panics (a
/// seed's solve, or a certificate while recording), the guard marks the
/// stream abandoned and wakes the threads waiting for an outcome it would
/// have recorded, which would otherwise wait forever and keep the scope
/// (and the panic) from ending.
struct Abandon<'s, 'f, 'a> {
    stream: &'s Mutex<Stream<'f, 'a>>,
    turn: &'s Condvar,
}

impl Drop for Abandon<'_, '_, '_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            lock(self.stream).abandoned = true;
            self.turn.notify_all();
        }
    }
}

/// The stream's state, poisoned or not (every change to it is completed
/// under the lock before anything can panic).
fn lock<'s, 'f, 'a>(stream: &'s Mutex<Stream<'f, 'a>>) -> MutexGuard<'s, Stream<'f, 'a>> {
    stream.lock().unwrap_or_else(|e| e.into_inner())
}

/// The solutions collected so far.
struct Found<'a> {
    problem: &'a ExactProblem,
    control: Control<'a>,
    goal: Goal<'a>,
    /// The shortest certified duration so far in a [`Goal::Shortest`]
    /// search (none otherwise).
    bound: Bound,
    solutions: Vec<ExactSolution>,
    seeds_tried: usize,
    best_residual: f64,
    fold: Option<f64>,
    first_error: Option<SolveError>,
}

impl<'a> Found<'a> {
    fn new(problem: &'a ExactProblem, control: Control<'a>, goal: Goal<'a>) -> Self {
        Self {
            problem,
            control,
            goal,
            bound: Bound::NONE,
            solutions: Vec::new(),
            seeds_tried: 0,
            best_residual: f64::INFINITY,
            fold: None,
            first_error: None,
        }
    }

    /// Whether a seed of `duration` may still reach a shorter certified
    /// solution than the shortest so far, `slack` being how far its
    /// generator's seeds move (always in a census: it has no bound).
    fn may_win(&self, duration: f64, slack: f64) -> bool {
        self.bound.may_win(duration, slack)
    }

    fn timed_out(&self) -> bool {
        self.control.expired()
    }

    /// The control for the inner solves: the same limits, no progress (the
    /// search reports its own seeds).
    fn quiet(&self) -> Control<'a> {
        Control {
            progress: None,
            ..self.control
        }
    }

    /// A generated seed, screened and, if that converges, solved in full
    /// ([`screened`]).
    fn try_generated(&mut self, seed: Seed) {
        if !self.timed_out() {
            let outcome = screened(self.problem, &seed, self.bound, self.quiet());
            self.record(outcome);
        }
    }

    /// Solves `queued` on as many threads as rayon's pool has (one below
    /// [`PARALLEL_UNKNOWNS`]) and records,
    /// in order, the outcomes of the seeds that may still win
    /// ([`Found::may_win`] with their generator's slack). A thread takes the
    /// next seed as soon as it is free, a few seeds at most ahead of the
    /// last one recorded ([`Generator::lookahead`]), and skips it if the bound
    /// recorded so far already rules it out; each outcome is judged again,
    /// when its turn to be recorded comes, against the bound of the seeds
    /// before it. The bound only falls, so the outcome is that of solving
    /// the seeds one at a time, for any number of threads; the other
    /// threads only spend work on seeds a bound may then discard. `solve`
    /// gives a seed's outcome under the bound recorded when it was handed
    /// out, never tighter than the one its turn sees: a seed given up was
    /// heading past it, for a solution the design would not return (the
    /// seed still counts as tried). A panic in it (or in a certificate)
    /// ends every thread's work and propagates ([`Abandon`]).
    fn in_stream(
        &mut self,
        queued: &[Queued<'_>],
        solve: &(dyn Fn(&Queued<'_>, Bound) -> Outcome + Sync),
    ) {
        let width = if self.problem.model.unknowns() < PARALLEL_UNKNOWNS {
            1
        } else {
            rayon::current_num_threads().max(1)
        };
        let control = self.control;
        let stream = Mutex::new(Stream {
            found: self,
            next: 0,
            recorded: 0,
            done: queued.iter().map(|_| None).collect(),
            abandoned: false,
        });
        let turn = Condvar::new();
        let work = || {
            let _abandon = Abandon {
                stream: &stream,
                turn: &turn,
            };
            loop {
                let (k, bound) = {
                    let mut s = lock(&stream);
                    loop {
                        if control.expired() {
                            return;
                        }
                        match s.claim(queued, width) {
                            Claim::Seed(k, bound) => break (k, bound),
                            Claim::Wait => s = turn.wait(s).unwrap_or_else(|e| e.into_inner()),
                            Claim::None => {
                                turn.notify_all();
                                return;
                            }
                        }
                    }
                };
                let outcome = solve(&queued[k], bound);
                let mut s = lock(&stream);
                s.done[k] = Some(Some(outcome));
                s.drain(queued);
                turn.notify_all();
            }
        };
        if width == 1 {
            // No pool to start or wake.
            work();
        } else {
            rayon::scope(|scope| {
                for _ in 1..width {
                    scope.spawn(|_| work());
                }
                work();
            });
        }
    }

    /// Records what one seed gave.
    fn record(&mut self, outcome: Outcome) {
        if self.timed_out() {
            return;
        }
        self.seeds_tried += 1;
        let result = match outcome {
            Outcome::Screened(residual) => {
                self.best_residual = self.best_residual.min(residual);
                return;
            }
            Outcome::Solved(result) => *result,
        };
        self.control.report(Progress::Seed {
            tried: self.seeds_tried,
            total: self.seeds_tried.max(self.problem.seeds.len()),
        });
        match result {
            Ok(s) => self.add(s),
            Err(e) => {
                match &e {
                    SolveError::NotConverged { best_residual, .. } => {
                        self.best_residual = self.best_residual.min(*best_residual);
                    }
                    SolveError::EndOfFamily {
                        ends_at,
                        best_residual,
                        ..
                    } => {
                        self.best_residual = self.best_residual.min(*best_residual);
                        self.fold = Some(self.fold.map_or(*ends_at, |f: f64| f.max(*ends_at)));
                    }
                    _ => {}
                }
                self.first_error.get_or_insert(e);
            }
        }
    }

    fn add(&mut self, s: ExactSolution) {
        let undamped = max_damping(&self.problem.model) == 0.0;
        if self.solutions.iter().any(|o| same_branch(o, &s, undamped)) {
            return;
        }
        if let Goal::Shortest(certified) = self.goal {
            let duration = s.shaper.duration();
            if duration < self.bound.0 && certified(&s) {
                self.bound = Bound(duration);
            }
        }
        self.solutions.push(s);
    }

    fn finish(mut self) -> Branches {
        self.solutions
            .sort_by(|a, b| a.shaper.duration().total_cmp(&b.shaper.duration()));
        let seeds_tried = self.seeds_tried;
        for s in &mut self.solutions {
            s.report.seeds_tried = seeds_tried;
        }
        Branches {
            solutions: self.solutions,
            seeds_tried,
            best_residual: self.best_residual,
            fold: self.fold,
            structured_error: self.first_error,
        }
    }
}

/// What one seed gave, before it is recorded.
enum Outcome {
    /// Its screening ended away from a root, at this residual.
    Screened(f64),
    /// The full solve's result (boxed: a solution is large).
    Solved(Box<Result<ExactSolution, SolveError>>),
}

/// Solves `problem` from `seed` alone, with the exact solver's full budget,
/// under `bound` ([`solve_seeds`]).
fn solve_single(
    problem: &ExactProblem,
    seed: &Seed,
    bound: Bound,
    control: Control<'_>,
) -> Result<ExactSolution, SolveError> {
    solve_seeds(
        problem,
        std::slice::from_ref(seed),
        bound,
        control,
        &NoBandSeeds,
    )
}

/// A generated seed screened by Newton and a short Levenberg-Marquardt
/// run, and solved in full ([`solve_single`]) only if that converges; the
/// solution is credited with the screening's iterations and method. Both
/// runs end where the seed heads out of reach of `bound`, as in
/// [`solve_seeds`].
fn screened(problem: &ExactProblem, seed: &Seed, bound: Bound, control: Control<'_>) -> Outcome {
    let model = &problem.model;
    let settings = NewtonSettings {
        tolerance: problem.tolerance,
        ..NewtonSettings::default()
    };
    let first = NewtonSettings {
        max_iterations: SCREEN_ITERATIONS,
        ..settings
    };
    let within_reach = |x: &[f64]| bound.within_reach(model, x);
    let mut r = newton_while(model, &seed.x, first, &within_reach);
    if r.stop == NewtonStop::Abandoned {
        return Outcome::Screened(r.residual);
    }
    let (mut iterations, mut method) = (r.iterations, SolverMethod::Newton);
    if !r.converged() {
        // A run whose best point is not plausible at a window's end is
        // heading for a solution the acceptance rules reject.
        let admissible = |x: &[f64]| plausible(model, problem.bounds, x) && within_reach(x);
        let lm = screen(model, &seed.x, SCREEN_PATIENCE, &admissible, control);
        if !lm.near_root() {
            // Ended at a nonzero minimum or stalled: no root for Newton to
            // polish (its 60 iterations would wander).
            return Outcome::Screened(lm.residual);
        }
        r = newton(model, &lm.x, settings);
        iterations += lm.evaluations + r.iterations;
        method = SolverMethod::Lm;
    }
    if !r.converged() {
        return Outcome::Screened(r.residual);
    }
    let seed = Seed {
        start: None,
        x: r.x,
    };
    Outcome::Solved(Box::new(solve_single(problem, &seed, bound, control).map(
        |mut s| {
            s.report.iterations += iterations;
            s.report.method = method;
            s
        },
    )))
}

/// Whether two solutions are the same branch: equal impulse times and
/// amplitudes to within the solver's resolution, or, when every condition
/// is undamped, mirror images (time reversal leaves an undamped curve
/// unchanged, so the mirror offers the user nothing new).
fn same_branch(a: &ExactSolution, b: &ExactSolution, undamped: bool) -> bool {
    let (da, db) = (a.shaper.duration(), b.shaper.duration());
    if a.shaper.len() != b.shaper.len() || (da - db).abs() > SAME_DURATION * da.max(db).max(1.0) {
        return false;
    }
    let close = |x: &[(f64, f64)], y: &[(f64, f64)]| {
        x.iter()
            .zip(y)
            .all(|(p, q)| (p.0 - q.0).abs() < SAME_TIMES && (p.1 - q.1).abs() < SAME_TIMES)
    };
    let pa: Impulses = a
        .shaper
        .impulses()
        .iter()
        .map(|i| (i.time, i.amplitude))
        .collect();
    let pb: Impulses = b
        .shaper
        .impulses()
        .iter()
        .map(|i| (i.time, i.amplitude))
        .collect();
    let mirror: Impulses = pb.iter().rev().map(|&(t, amp)| (db - t, amp)).collect();
    close(&pa, &pb) || (undamped && close(&pa, &mirror))
}

/// An impulse list being built: (time, amplitude) pairs in time order.
type Impulses = Vec<(f64, f64)>;

/// The extra pinned zeros of `model`: conditions not in the ordered curve
/// features, as (ratio, damping).
fn extra_zeros(model: &ExactModel) -> Vec<(f64, f64)> {
    model
        .conditions
        .iter()
        .enumerate()
        .filter(|(i, _)| !model.ordered.contains(i))
        .filter_map(|(_, c)| match *c {
            Condition::Zero {
                at: At::Pinned(r),
                damping,
                order: 0,
            } => Some((r, damping)),
            _ => None,
        })
        .filter(|&(r, _)| (r - 1.0).abs() > 1e-12 || !model.ordered.is_empty())
        .collect()
}

/// Seeds from the base solution (the curve without its extra zeros): for
/// every extra zero, one impulse split into a ZV pair for that zero (the
/// convolution with the other pairs merged back), split into a close pair,
/// or a small impulse inserted; combined over the extra zeros.
fn base_seeds(problem: &ExactProblem, base: &ExactSolution) -> Vec<Seed> {
    let model = &problem.model;
    let unity = model.amplitudes == ExactAmplitudes::Alternating;
    let zeros = extra_zeros(model);
    let start: Impulses = base
        .shaper
        .impulses()
        .iter()
        .map(|i| (i.time, i.amplitude))
        .collect();
    let per_zero = if unity { 2 } else { 1 };
    if start.len() + per_zero * zeros.len() != model.impulses
        || base.point.frequencies.len() != model.frequencies
    {
        return Vec::new();
    }
    // Every combination ranked by the sum of its choices' positions (the
    // constructions most likely to be near a branch come first in each
    // list), so the cap keeps a balanced mix across the extra zeros.
    let mut layer: Vec<(usize, Impulses)> = vec![(0, start)];
    for &zero in &zeros {
        let mut next: Vec<(usize, Impulses)> = Vec::new();
        for (rank, shape) in &layer {
            let children = if unity {
                unity_variants(shape, zero)
            } else {
                variants(shape, zero)
            };
            next.extend(children.into_iter().enumerate().map(|(k, c)| (rank + k, c)));
        }
        next.sort_by_key(|(rank, _)| *rank);
        next.truncate(MAX_COMBINATIONS);
        layer = next;
    }
    layer
        .into_iter()
        .filter_map(|(_, imps)| seed_from(model, imps, &base.point.frequencies))
        .collect()
}

/// Half the damped period (periods) at ratio `r` and damping `zeta`: the ZV
/// spacing that cancels that frequency.
fn half_period(r: f64, zeta: f64) -> f64 {
    0.5 / (r * (1.0 - zeta * zeta).sqrt())
}

/// One more impulse for the zero `(r, zeta)`: each impulse split into the
/// ZV pair for the zero (either way round) or a close pair, and a small
/// impulse inserted in every gap and past either end.
fn variants(shape: &Impulses, (r, zeta): (f64, f64)) -> Vec<Impulses> {
    let h = half_period(r, zeta);
    let k = (-zeta * PI / (1.0 - zeta * zeta).sqrt()).exp();
    let mut out = Vec::new();
    // The convolution with the zero's ZV (either way round) first, then a
    // small impulse in every gap and past either end, then close pairs.
    for (i, &(t, a)) in shape.iter().enumerate() {
        out.push(replaced(
            shape,
            i,
            &[(t, a / (1.0 + k)), (t + h, a * k / (1.0 + k))],
        ));
        out.push(replaced(
            shape,
            i,
            &[(t - h, a / (1.0 + k)), (t, a * k / (1.0 + k))],
        ));
    }
    let times: Vec<f64> = shape.iter().map(|p| p.0).collect();
    let mut slots: Vec<f64> = times.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    if let (Some(&first), Some(&last)) = (times.first(), times.last()) {
        slots.extend([first - h, last + h]);
    }
    for t in slots {
        let mut s = shape.clone();
        s.push((t, INSERTED));
        out.push(normalised(s));
    }
    for gap in SPLIT_GAPS {
        for (i, &(t, a)) in shape.iter().enumerate() {
            out.push(replaced(
                shape,
                i,
                &[(t - gap / 2.0, a / 2.0), (t + gap / 2.0, a / 2.0)],
            ));
        }
    }
    out
}

/// Two more impulses (alternating signs kept) for the zero `(r, zeta)` of a
/// unity shaper: a close opposite pair inserted after every impulse.
fn unity_variants(shape: &Impulses, (r, zeta): (f64, f64)) -> Vec<Impulses> {
    let h = half_period(r, zeta);
    let mut out = Vec::new();
    for i in 0..shape.len() {
        let (t, a) = shape[i];
        let next = shape.get(i + 1).map_or(t + 2.0 * h, |p| p.0);
        for gap in [h / 2.0, (next - t) / 3.0] {
            let mut s = shape.clone();
            s.extend([(t + gap, -a), (t + 2.0 * gap, a)]);
            out.push(s);
        }
    }
    out
}

/// `shape` with impulse `i` replaced by `pair`.
fn replaced(shape: &Impulses, i: usize, pair: &[(f64, f64)]) -> Impulses {
    let mut s = shape.clone();
    s.remove(i);
    s.extend_from_slice(pair);
    s
}

/// Amplitudes scaled to unit sum.
fn normalised(mut s: Impulses) -> Impulses {
    let sum: f64 = s.iter().map(|p| p.1).sum();
    if sum.abs() > 1e-12 {
        s.iter_mut().for_each(|p| p.1 /= sum);
    }
    s
}

/// A seed from impulses (any order, any start) and feature frequencies.
fn seed_from(model: &ExactModel, mut imps: Impulses, frequencies: &[f64]) -> Option<Seed> {
    imps.sort_by(|a, b| a.0.total_cmp(&b.0));
    let t0 = imps.first()?.0;
    let times: Vec<f64> = imps.iter().map(|p| p.0 - t0).collect();
    if times.windows(2).any(|w| w[1] - w[0] < 1e-6) {
        return None;
    }
    let amplitudes: Vec<f64> = imps.iter().map(|p| p.1).collect();
    Some(Seed {
        start: None,
        x: model.pack(&times, &amplitudes, frequencies),
    })
}

/// Seeds past a fold of the structured seeds' damping continuation: the
/// last solved point before the fold, moved along the Jacobian's null
/// direction (where the path turns) both ways and stretched in time.
fn fold_seeds(
    problem: &ExactProblem,
    fold: f64,
    control: Control<'_>,
) -> Option<(ExactSolution, Vec<Seed>)> {
    let (start, x0) = problem
        .seeds
        .iter()
        .find_map(|s| s.start.clone().map(|m| (m, s.x.clone())))?;
    let target = &problem.model;
    let full = max_damping(target);
    if full <= 0.0 {
        return None;
    }
    // The solution just before the fold, by continuation to there.
    let s_fold = (fold / full).min(1.0);
    let point = [0.999, 0.99, 0.97].iter().find_map(|f| {
        let near = start.toward(target, s_fold * f);
        let single = ExactProblem {
            model: near,
            seeds: vec![Seed {
                start: Some(start.clone()),
                x: x0.clone(),
            }],
            first_acceptable: true,
            base: None,
            band_seeds: Vec::new(),
            ..problem.clone()
        };
        solve_exact(&single, control, &NoBandSeeds).ok()
    })?;
    let x = target.pack(
        &point.point.times,
        &point.point.amplitudes,
        &point.point.frequencies,
    );
    let scale = x.iter().map(|v| v * v).sum::<f64>().sqrt().max(1.0);
    let direction = null_direction(&target.jacobian(&x));
    let mut out = Vec::new();
    for &stretch in &FOLD_STRETCHES {
        let stretched = stretch_point(target, &point, stretch);
        if let Some(v) = &direction {
            for &step in &FOLD_STEPS {
                for sign in [1.0, -1.0] {
                    out.push(Seed {
                        start: None,
                        x: stretched
                            .iter()
                            .zip(v)
                            .map(|(a, d)| a + sign * step * scale * d)
                            .collect(),
                    });
                }
            }
        }
        out.push(Seed {
            start: None,
            x: stretched,
        });
    }
    Some((point, out))
}

/// The solution point with times stretched by `s` and features moved
/// towards the model frequency in proportion.
fn stretch_point(model: &ExactModel, sol: &ExactSolution, s: f64) -> Vec<f64> {
    let t: Vec<f64> = sol.point.times.iter().map(|t| t * s).collect();
    let f: Vec<f64> = sol
        .point
        .frequencies
        .iter()
        .map(|r| 1.0 + (r - 1.0) / s)
        .collect();
    model.pack(&t, &sol.point.amplitudes, &f)
}

/// The unit vector `v` minimising `|J v|`: the right singular vector of the
/// smallest singular value (at a fold, the direction the path turns in).
fn null_direction(jacobian: &[Vec<f64>]) -> Option<Vec<f64>> {
    let n = jacobian.len();
    if n == 0 || jacobian.iter().any(|r| r.len() != n) {
        return None;
    }
    let j = nalgebra::DMatrix::from_fn(n, n, |r, c| jacobian[r][c]);
    let svd = j.svd(false, true);
    let v_t = svd.v_t?;
    let (k, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let v: Vec<f64> = v_t.row(k).iter().copied().collect();
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// Seeds from band relaxations of the spec's own features: `V <= limit`
/// over the notch `[low, high]` (the designed zeros of the base or first
/// solution) and a narrow, nearly zero band at every extra zero, solved at
/// its minimum duration with the notch a little narrowed or widened, the
/// grid solution clustered to the system's impulse count.
fn band_seeds(
    problem: &ExactProblem,
    notch: Option<&[f64]>,
    control: Control<'_>,
    band_path: &dyn BandSeeds,
) -> Vec<Seed> {
    let model = &problem.model;
    let (Some((limit, zeta)), Some(notch)) = (hump_limit(model), notch) else {
        return Vec::new();
    };
    let (Some(&low), Some(&high)) = (notch.first(), notch.last()) else {
        return Vec::new();
    };
    let amplitudes = if model.amplitudes == ExactAmplitudes::Alternating {
        BandAmplitudes::Unity
    } else if problem.bounds.min >= 0.0 {
        BandAmplitudes::Positive
    } else {
        BandAmplitudes::Free
    };
    let mut bands = vec![BandRegion {
        mode_ratio: 1.0,
        low,
        high,
        dampings: vec![zeta],
        limit,
    }];
    for (r, z) in extra_zeros(model) {
        bands.push(BandRegion {
            mode_ratio: 1.0,
            low: (r - ZERO_WIDTH).max(0.01),
            high: r + ZERO_WIDTH,
            dampings: vec![z],
            limit: ZERO_LIMIT,
        });
    }
    let max_points = (8.0 / SEED_STEP) as usize;
    let mut out = Vec::new();
    for widen in NOTCH_WIDENING {
        let mut bands = bands.clone();
        let centre = 0.5 * (low + high);
        bands[0].low = centre - widen * (centre - low);
        bands[0].high = centre + widen * (high - centre);
        let band = BandProblem {
            bands,
            step: SEED_STEP,
            max_points,
            amplitudes,
            objective: BandObjective::Duration,
            grid_use: GridUse::Merge,
        };
        let Ok(solution) = solve_band(&band, control) else {
            continue;
        };
        let Some(shaper) = clustered(&solution.shaper, SEED_STEP) else {
            continue;
        };
        if let Some(s) = fit_count(&shaper, model.impulses) {
            out.extend(band_path.shaper_seed(model, &s));
        }
    }
    out
}

/// `shaper` brought to `n` impulses: the closest adjacent pair of one sign
/// merged (amplitude-weighted time) while there are too many, the largest
/// impulse split in two while there are too few.
fn fit_count(shaper: &Shaper, n: usize) -> Option<Shaper> {
    let mut imps: Impulses = shaper
        .impulses()
        .iter()
        .map(|i| (i.time, i.amplitude))
        .collect();
    while imps.len() > n {
        let k = (0..imps.len() - 1)
            .filter(|&k| imps[k].1.signum() == imps[k + 1].1.signum())
            .min_by(|&a, &b| (imps[a + 1].0 - imps[a].0).total_cmp(&(imps[b + 1].0 - imps[b].0)))?;
        let (a, b) = (imps[k], imps[k + 1]);
        let total = a.1 + b.1;
        imps[k] = ((a.0 * a.1 + b.0 * b.1) / total, total);
        imps.remove(k + 1);
    }
    while imps.len() < n {
        let k = (0..imps.len()).max_by(|&a, &b| imps[a].1.abs().total_cmp(&imps[b].1.abs()))?;
        let (t, a) = imps[k];
        imps[k] = (t - SPLIT_GAPS[0] / 2.0, a / 2.0);
        imps.insert(k + 1, (t + SPLIT_GAPS[0] / 2.0, a / 2.0));
    }
    let t0 = imps.first()?.0;
    let (t, a): (Vec<f64>, Vec<f64>) = imps.iter().map(|p| (p.0 - t0, p.1)).unzip();
    Shaper::from_parts(&t, &a).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compile::compile_curve;
    use crate::model::Model;
    use crate::spec::{CurveSpec, Mode, Spec};
    use std::panic::{catch_unwind, AssertUnwindSafe};
    use std::sync::mpsc;
    use std::time::Duration;

    /// A problem of the branch search (its seeds are not solved here).
    fn problem() -> ExactProblem {
        let text = include_str!("../../specs/second-mode-zero.toml");
        let spec = crate::spec::parse(text, "second-mode-zero.toml").unwrap();
        match crate::compile::compile(&spec.validated().unwrap())
            .unwrap()
            .model
        {
            Model::Exact(problem) => problem,
            _ => panic!("not an exact problem"),
        }
    }

    /// The exact system of an undamped two-hump EI (limit 5 %): one root
    /// from its closed form, at 1.5 T.
    fn two_hump_ei() -> ExactProblem {
        let curve = CurveSpec::humps(2, 0.05);
        let spec = Spec::new(Mode::hertz(50.0)).with_curve(curve.clone());
        compile_curve(&spec, &curve, 0.0, &[]).unwrap()
    }

    /// `problem`'s first structured seed with its times scaled by `s`.
    fn scaled_seed(problem: &ExactProblem, s: f64) -> Seed {
        let model = &problem.model;
        let p = model.unpack(&problem.seeds[0].x);
        let times: Vec<f64> = p.times.iter().map(|t| s * t).collect();
        Seed {
            start: None,
            x: model.pack(&times, &p.amplitudes, &p.frequencies),
        }
    }

    #[test]
    fn a_screening_heading_past_the_bound_is_given_up() {
        // The closed form shrunk to 0.95 of its times (1.425 T): screened
        // Newton goes back to the 1.5 T root and the full solve keeps it.
        // Under a bound of 1.2 T the seed is within reach (1.44 T), but
        // Newton passes that on its way to 1.5 T: the screening ends there.
        let problem = two_hump_ei();
        let seed = scaled_seed(&problem, 0.95);
        let control = Control::unlimited();
        match screened(&problem, &seed, Bound::NONE, control) {
            Outcome::Solved(result) => {
                let s = (*result).unwrap();
                assert!(
                    (s.shaper.duration() - 1.5).abs() < 1e-9,
                    "{}",
                    s.shaper.duration()
                );
            }
            Outcome::Screened(r) => panic!("screened out at {r:e}"),
        }
        assert!(Bound(1.2).within_reach(&problem.model, &seed.x));
        assert!(matches!(
            screened(&problem, &seed, Bound(1.2), control),
            Outcome::Screened(_)
        ));
    }

    #[test]
    fn each_seed_is_solved_under_the_bound_recorded_before_it() {
        // On one thread: the closed form (solved in full) certifies the
        // 1.5 T root; the seed after it sees that bound, the first none.
        let problem = two_hump_ei();
        let seeds = [problem.seeds[0].clone(), scaled_seed(&problem, 0.9)];
        let queued: Vec<Queued<'_>> = seeds
            .iter()
            .map(|seed| Queued::new(&problem.model, seed, Generator::Structured))
            .collect();
        let seen = Mutex::new(Vec::new());
        let solve = |q: &Queued<'_>, bound: Bound| {
            seen.lock().unwrap().push(bound.0);
            Outcome::Solved(Box::new(solve_single(
                &problem,
                q.seed,
                Bound::NONE,
                Control::unlimited(),
            )))
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let certified = |_: &ExactSolution| true;
        pool.install(|| {
            let mut found = Found::new(&problem, Control::unlimited(), Goal::Shortest(&certified));
            found.in_stream(&queued, &solve);
            assert_eq!(found.seeds_tried, 2);
        });
        let seen = seen.into_inner().unwrap();
        assert_eq!(seen.len(), 2);
        assert_eq!(seen[0], f64::INFINITY);
        assert!((seen[1] - 1.5).abs() < 1e-9, "{seen:?}");
    }

    /// Runs a stream of four structured seeds on two threads, each seed
    /// solved by `solve(k)` (its index), under `goal`; on a spawned thread,
    /// waited for at most 60 s, so that a hang fails the test instead of
    /// stalling the suite. Whether it panicked, and how many seeds were
    /// solved.
    fn stream_on_two_threads(solve: fn(usize) -> Outcome, goal: Goal<'static>) -> (bool, usize) {
        let (sent, received) = mpsc::channel();
        std::thread::spawn(move || {
            let problem = problem();
            let seed = Seed {
                start: None,
                x: Vec::new(),
            };
            let queued: Vec<Queued<'_>> = (0..4)
                .map(|_| Queued {
                    seed: &seed,
                    duration: 1.0,
                    generator: Generator::Structured,
                })
                .collect();
            let solved = std::sync::atomic::AtomicUsize::new(0);
            let solve = |q: &Queued<'_>, _: Bound| {
                solved.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let k = queued.iter().position(|p| std::ptr::eq(p, q)).unwrap();
                solve(k)
            };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(2)
                .build()
                .unwrap();
            let outcome = catch_unwind(AssertUnwindSafe(|| {
                pool.install(|| {
                    let mut found = Found::new(&problem, Control::unlimited(), goal);
                    found.in_stream(&queued, &solve);
                })
            }));
            let _ = sent.send((outcome.is_err(), solved.into_inner()));
        });
        received
            .recv_timeout(Duration::from_secs(60))
            .expect("the stream hung after a panic")
    }

    #[test]
    fn a_panicking_seed_solve_propagates_instead_of_hanging() {
        // One thread claims seed 0, whose solve panics after a while; the
        // other solves seed 1 at once and then waits for seed 0's outcome
        // (a structured seed may run at most one per thread past the last
        // one recorded). Without the guard it would wait forever and the
        // scope would never end.
        let (panicked, solved) = stream_on_two_threads(
            |k| {
                if k == 0 {
                    std::thread::sleep(Duration::from_millis(200));
                    panic!("seed 0 failed");
                }
                Outcome::Screened(1.0)
            },
            Goal::Every,
        );
        assert!(panicked, "the panic did not propagate");
        // Seeds 0 and 1 (the second thread's, if it started before the
        // panic) at most: nothing is handed out after it.
        assert!((1..=2).contains(&solved), "{solved} seeds solved");
    }

    #[test]
    fn a_panicking_certificate_propagates_instead_of_hanging() {
        // Seed 0's solution is certified while its thread records it,
        // holding the stream's lock, and the certificate panics: the lock
        // is poisoned and the other thread waits for seed 0's turn. The
        // guard still takes the lock and wakes it.
        fn panicking(_: &ExactSolution) -> bool {
            panic!("the certificate failed")
        }
        let (panicked, solved) = stream_on_two_threads(
            |k| {
                if k > 0 {
                    return Outcome::Screened(1.0);
                }
                std::thread::sleep(Duration::from_millis(200));
                let (times, amplitudes) = (vec![0.0, 0.5], vec![0.5, 0.5]);
                Outcome::Solved(Box::new(Ok(ExactSolution {
                    shaper: Shaper::from_parts(&times, &amplitudes).unwrap(),
                    point: crate::model::Unpacked {
                        times,
                        amplitudes,
                        frequencies: Vec::new(),
                    },
                    humps: Vec::new(),
                    zeros: vec![1.0],
                    report: crate::solve::SolveReport {
                        method: SolverMethod::Newton,
                        iterations: 0,
                        residual: 0.0,
                        continuation_steps: 0,
                        seeds_tried: 1,
                        solutions_found: 1,
                        band: None,
                    },
                })))
            },
            Goal::Shortest(&panicking),
        );
        assert!(panicked, "the panic did not propagate");
        assert!((1..=2).contains(&solved), "{solved} seeds solved");
    }
}
