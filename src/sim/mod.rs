//! Plant simulation: linear plants made of damped second-order modes, driven by
//! a command and integrated exactly.
//!
//! Mode `j` obeys `x_j'' + 2 zeta_j w_j x_j' + w_j^2 x_j = w_j^2 u`, and the
//! plant's output is the modal sum `y = sum_j g_j x_j`. The mass on a spring of
//! the mass on a spring of docs/cli.md (`simulate`), `m x'' = k (u - x)` with the spring's other end
//! following the command `u`, is the single mode `w = sqrt(k / m)`, `zeta = 0`,
//! `g = 1` ([`Plant::mass_spring`]).
//!
//! A [`Command`] is piecewise polynomial of degree at most 2: a step or a
//! zero-order-hold signal is constant on its pieces, a ramp or a first-order
//! hold linear, a trapezoidal velocity profile quadratic. On each piece the
//! state is advanced exactly: a polynomial input `p` has the polynomial
//! particular solution `x_p = p - (2 zeta / w) p' + ((4 zeta^2 - 1) / w^2) p''`,
//! and the deviation from it is carried by the state-transition matrix
//! `exp(A h)` in closed form. There is no time-step error, only rounding.
//!
//! Shaping: [`Command::shaped`] convolves a command with a shaper exactly (in
//! continuous time); [`Command::shaped_sampled`] samples the command, shapes the
//! samples with [`Shaper::apply`] as firmware would, and holds the result
//! linearly.
//!
//! Times are in the unit of the shaper's times (seconds at the crate's edges),
//! frequencies in radians per that unit.
//!
//! ```
//! use inshape::sim::{Command, Plant};
//!
//! // ZV for a 1 rad/s mass-spring (period 2 pi): no residual vibration.
//! let half_period = std::f64::consts::PI;
//! let zv = inshape::shaper::Shaper::from_parts(&[0.0, half_period], &[0.5, 0.5]).unwrap();
//! let plant = Plant::mass_spring(1.0, 1.0).unwrap();
//! let shaped = Command::step(1.0).unwrap().shaped(&zv);
//! let response = plant.response(&shaped, 0.01, 20.0).unwrap();
//! assert!(response.residual() < 1e-12);
//! ```

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::sensitivity::{bracketed_root, scaled_residual};
use crate::shaper::Shaper;

mod command;
mod error;

pub use command::{Command, Hold, Samples};
use command::{Jet, Piece};
pub(crate) use error::require;
pub use error::SimError;
use error::{positive, sample_count, MAX_SAMPLES, MAX_SWEEP_POINTS};

/// Extremes after the command ends are located on this many points per
/// period of the fastest mode before refinement.
const EXTREMUM_SCAN_DENSITY: f64 = 64.0;

/// A damped second-order mode `x'' + 2 zeta w x' + w^2 x = w^2 u` with output gain `g`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantMode {
    omega: f64,
    zeta: f64,
    gain: f64,
}

impl PlantMode {
    /// A mode of natural angular frequency `omega` (radians per time unit) and
    /// damping ratio `zeta` in `[0, 1)`, with gain 1.
    pub fn from_angular(omega: f64, zeta: f64) -> Result<Self, SimError> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(SimError::Frequency(omega));
        }
        if !(zeta.is_finite() && (0.0..1.0).contains(&zeta)) {
            return Err(SimError::Damping(zeta));
        }
        Ok(Self {
            omega,
            zeta,
            gain: 1.0,
        })
    }

    /// A mode of natural frequency `hertz` (cycles per time unit).
    pub fn from_hertz(hertz: f64, zeta: f64) -> Result<Self, SimError> {
        if !(hertz.is_finite() && hertz > 0.0) {
            return Err(SimError::Frequency(hertz));
        }
        Self::from_angular(2.0 * PI * hertz, zeta)
    }

    /// The same mode with output gain `gain` (its share of the modal sum).
    pub fn with_gain(self, gain: f64) -> Result<Self, SimError> {
        if !gain.is_finite() {
            return Err(SimError::Gain(gain));
        }
        Ok(Self { gain, ..self })
    }

    /// Natural angular frequency.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// Damping ratio.
    pub fn zeta(&self) -> f64 {
        self.zeta
    }

    /// Output gain.
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// Damped angular frequency `w sqrt(1 - zeta^2)`.
    pub fn damped_omega(&self) -> f64 {
        self.omega * (1.0 - self.zeta * self.zeta).sqrt()
    }

    /// Damped period `2 pi / w_d`.
    pub fn damped_period(&self) -> f64 {
        2.0 * PI / self.damped_omega()
    }

    /// Frequency response `g w^2 / (w^2 - v^2 + 2 i zeta w v)` at angular frequency `v`.
    pub fn frequency_response(&self, v: f64) -> Complex64 {
        let w2 = self.omega * self.omega;
        self.gain * w2 / Complex64::new(w2 - v * v, 2.0 * self.zeta * self.omega * v)
    }

    /// Position and velocity of the polynomial particular solution for an
    /// input with value, slope and curvature `jet` at the same instant.
    fn particular(&self, jet: Jet) -> (f64, f64) {
        let a = -2.0 * self.zeta / self.omega;
        let b = (4.0 * self.zeta * self.zeta - 1.0) / (self.omega * self.omega);
        (jet.u + a * jet.du + b * jet.ddu, jet.du + a * jet.ddu)
    }

    /// State-transition matrix `exp(A h)` of the homogeneous system, row-major.
    fn transition(&self, h: f64) -> [f64; 4] {
        let sigma = self.zeta * self.omega;
        let wd = self.damped_omega();
        let (s, c) = (wd * h).sin_cos();
        let e = (-sigma * h).exp();
        [
            e * (c + sigma / wd * s),
            e * s / wd,
            -e * self.omega * self.omega / wd * s,
            e * (c - sigma / wd * s),
        ]
    }

    /// Amplitude `sqrt(C1^2 + C2^2)` of the free vibration
    /// `exp(-zeta w t) (C1 cos w_d t + C2 sin w_d t)` that starts from the
    /// deviation `(dx, dv)`.
    fn free_amplitude(&self, dx: f64, dv: f64) -> f64 {
        dx.hypot((dv + self.zeta * self.omega * dx) / self.damped_omega())
    }
}

/// A linear plant: the modal sum `y = sum_j g_j x_j` of damped second-order modes.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    modes: Vec<PlantMode>,
}

impl Plant {
    /// A plant of one or more modes.
    pub fn new(modes: Vec<PlantMode>) -> Result<Self, SimError> {
        if modes.is_empty() {
            return Err(SimError::NoModes);
        }
        Ok(Self { modes })
    }

    /// A single mode.
    pub fn single(mode: PlantMode) -> Self {
        Self { modes: vec![mode] }
    }

    /// The mass on a spring `m x'' = k (u - x)`: one undamped mode at
    /// `w = sqrt(k / m)` (the paper's simulations, figures 7 and 8).
    pub fn mass_spring(mass: f64, stiffness: f64) -> Result<Self, SimError> {
        Self::damped_mass_spring(mass, stiffness, 0.0)
    }

    /// The mass on a spring with a dashpot to ground of damping ratio `zeta`,
    /// `m x'' = k (u - x) - c x'` with `c = 2 zeta sqrt(k m)`.
    pub fn damped_mass_spring(mass: f64, stiffness: f64, zeta: f64) -> Result<Self, SimError> {
        if !(mass.is_finite() && mass > 0.0 && stiffness.is_finite() && stiffness > 0.0) {
            return Err(SimError::MassSpring { mass, stiffness });
        }
        let omega = (stiffness / mass).sqrt();
        if !(omega.is_finite() && omega > 0.0) {
            return Err(SimError::MassSpring { mass, stiffness });
        }
        PlantMode::from_angular(omega, zeta).map(Self::single)
    }

    /// The modes.
    pub fn modes(&self) -> &[PlantMode] {
        &self.modes
    }

    /// Frequency response `G(i v) = sum_j g_j w_j^2 / (w_j^2 - v^2 + 2 i zeta_j w_j v)`.
    pub fn frequency_response(&self, v: f64) -> Complex64 {
        self.modes.iter().map(|m| m.frequency_response(v)).sum()
    }

    /// Frequency response of the plant driven through `shaper`:
    /// `G(i v) sum_k A_k exp(-i v t_k)` (the shaper's factor has modulus
    /// V(v, 0) of eq. 1).
    pub fn shaped_frequency_response(&self, shaper: &Shaper, v: f64) -> Complex64 {
        self.frequency_response(v) * scaled_residual(shaper, v, 0.0).conj()
    }

    /// The longest damped period among the modes.
    pub fn slowest_period(&self) -> f64 {
        self.modes
            .iter()
            .map(PlantMode::damped_period)
            .fold(0.0, f64::max)
    }

    fn fastest_period(&self) -> f64 {
        self.modes
            .iter()
            .map(PlantMode::damped_period)
            .fold(f64::INFINITY, f64::min)
    }

    /// Simulates the plant, starting at rest in equilibrium with the command's
    /// initial value, and records the output every `step` from 0 to `horizon`
    /// (inclusive). The state is integrated on to the command's end if that is
    /// later, so the residual vibration is always known.
    pub fn response(
        &self,
        command: &Command,
        step: f64,
        horizon: f64,
    ) -> Result<Response, SimError> {
        positive("step", step)?;
        require(
            horizon.is_finite() && horizon >= 0.0,
            "horizon",
            horizon,
            "must be finite and not negative",
        )?;
        let outputs = sample_count(horizon, step, MAX_SAMPLES)?;
        Ok(Integrator::new(self, command, step, outputs).run())
    }
}

/// Exact piecewise integration of a plant driven by a command.
struct Integrator<'a> {
    plant: &'a Plant,
    command: &'a Command,
    step: f64,
    outputs: usize,
    /// `(x, v)` per mode.
    state: Vec<(f64, f64)>,
    /// Last step length and its transition matrix, per mode.
    cache: Vec<(f64, [f64; 4])>,
}

impl<'a> Integrator<'a> {
    fn new(plant: &'a Plant, command: &'a Command, step: f64, outputs: usize) -> Self {
        let n = plant.modes.len();
        Self {
            plant,
            command,
            step,
            outputs,
            state: vec![(command.initial, 0.0); n],
            cache: vec![(f64::NAN, [0.0; 4]); n],
        }
    }

    fn output(&self) -> f64 {
        self.plant
            .modes
            .iter()
            .zip(&self.state)
            .map(|(m, s)| m.gain * s.0)
            .sum()
    }

    /// Advances every mode from `t` to `t + h` under `piece`.
    fn advance(&mut self, piece: Piece, t: f64, h: f64) {
        if h <= 0.0 {
            return;
        }
        let (before, after) = (piece.jet(t), piece.jet(t + h));
        for ((mode, state), cache) in self
            .plant
            .modes
            .iter()
            .zip(self.state.iter_mut())
            .zip(self.cache.iter_mut())
        {
            if cache.0 != h {
                *cache = (h, mode.transition(h));
            }
            let phi = cache.1;
            let (xa, va) = mode.particular(before);
            let (dx, dv) = (state.0 - xa, state.1 - va);
            let (xb, vb) = mode.particular(after);
            *state = (
                xb + phi[0] * dx + phi[1] * dv,
                vb + phi[2] * dx + phi[3] * dv,
            );
        }
    }

    fn run(mut self) -> Response {
        let pieces = &self.command.pieces;
        let end = self.command.end();
        let mut times = Vec::with_capacity(self.outputs);
        let mut command = Vec::with_capacity(self.outputs);
        let mut output = Vec::with_capacity(self.outputs);
        let mut end_state = None;
        let (mut t, mut k, mut next_piece) = (0.0, 0usize, 0usize);
        let mut piece = Piece::constant(0.0, self.command.initial);
        loop {
            // Enter every piece that starts now.
            while next_piece < pieces.len() && pieces[next_piece].start <= t {
                piece = pieces[next_piece];
                next_piece += 1;
            }
            if t >= end && end_state.is_none() {
                end_state = Some((self.state.clone(), piece));
            }
            let out_time = (k < self.outputs).then_some(k as f64 * self.step);
            if out_time == Some(t) {
                times.push(t);
                command.push(piece.jet(t).u);
                output.push(self.output());
                k += 1;
            }
            let next = match (
                (k < self.outputs).then_some(k as f64 * self.step),
                pieces.get(next_piece).map(|p| p.start),
            ) {
                (Some(a), Some(b)) => a.min(b),
                (Some(a), None) => a,
                (None, Some(b)) => b,
                (None, None) => break,
            };
            self.advance(piece, t, next - t);
            t = next;
        }
        let (end_state, tail) = end_state.unwrap_or_else(|| (self.state.clone(), piece));
        Response {
            times,
            command,
            output,
            plant: self.plant.clone(),
            end,
            end_state,
            tail,
        }
    }
}

/// A simulated response: sampled output and command, and the exact state when
/// the command ended (from which the residual vibration follows analytically).
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// Output times, `k step`.
    pub times: Vec<f64>,
    /// The command at those times.
    pub command: Vec<f64>,
    /// The plant's output `y` at those times.
    pub output: Vec<f64>,
    plant: Plant,
    end: f64,
    end_state: Vec<(f64, f64)>,
    tail: Piece,
}

impl Response {
    /// When the command ended (where residual vibration is measured).
    pub fn end(&self) -> f64 {
        self.end
    }

    /// The plant simulated.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Per mode, `|g_j|` times the amplitude of the free vibration left when
    /// the command ends (the deviation from the command's particular solution,
    /// `exp(-zeta w t) (C1 cos w_d t + C2 sin w_d t)` measured at the end).
    ///
    /// A shaped command leaves `V(w, zeta)` (eq. 1) times what the unshaped
    /// command leaves, each measured when its own command ends.
    pub fn residuals(&self) -> Vec<f64> {
        self.deviations()
            .map(|(m, (dx, dv))| m.gain.abs() * m.free_amplitude(dx, dv))
            .collect()
    }

    /// Each mode with its deviation `(dx, dv)` from the command's particular
    /// solution when the command ends: the free vibration that follows.
    fn deviations(&self) -> impl Iterator<Item = (&PlantMode, (f64, f64))> {
        let jet = self.tail.jet(self.end);
        self.plant
            .modes
            .iter()
            .zip(&self.end_state)
            .map(move |(m, s)| {
                let (xp, vp) = m.particular(jet);
                (m, (s.0 - xp, s.1 - vp))
            })
    }

    /// [`residuals`](Response::residuals) as they have decayed by time `t`
    /// (after the end): `exp(-zeta_j w_j (t - end))` times each. Compares
    /// responses whose commands end at different times.
    pub fn residuals_at(&self, t: f64) -> Vec<f64> {
        let elapsed = (t - self.end).max(0.0);
        self.plant
            .modes
            .iter()
            .zip(self.residuals())
            .map(|(m, a)| a * (-m.zeta * m.omega * elapsed).exp())
            .collect()
    }

    /// The residual vibration amplitude: for one mode its
    /// [`residuals`](Response::residuals) entry, for several their sum (the
    /// most the modes can add up to).
    pub fn residual(&self) -> f64 {
        self.residuals().iter().sum()
    }

    /// Output and its time derivative at `end + tau` (`tau >= 0`), exactly.
    pub fn after_end(&self, tau: f64) -> (f64, f64) {
        let later = self.tail.jet(self.end + tau);
        self.deviations()
            .map(|(m, (dx, dv))| {
                let (xb, vb) = m.particular(later);
                let phi = m.transition(tau);
                (
                    m.gain * (xb + phi[0] * dx + phi[1] * dv),
                    m.gain * (vb + phi[2] * dx + phi[3] * dv),
                )
            })
            .fold((0.0, 0.0), |acc, (y, dy)| (acc.0 + y, acc.1 + dy))
    }

    /// Two damped periods of the slowest mode: a window after the end that
    /// holds the extremes of a single mode's free vibration (they decay).
    pub fn default_window(&self) -> f64 {
        2.0 * self.plant.slowest_period()
    }

    /// Smallest and largest output over `[end, end + window]`, from the exact
    /// free response: scanned densely, every extremum refined by Brent's method.
    pub fn extremes_after_end(&self, window: f64) -> (f64, f64) {
        let window = if window.is_finite() {
            window.max(0.0)
        } else {
            0.0
        };
        let points = ((window / self.plant.fastest_period() * EXTREMUM_SCAN_DENSITY).ceil()
            as usize)
            .clamp(2, 1_000_000);
        let slope = |tau: f64| self.after_end(tau).1;
        let mut low = self.after_end(0.0).0;
        let mut high = low;
        let mut note = |y: f64| {
            low = low.min(y);
            high = high.max(y);
        };
        note(self.after_end(window).0);
        let taus: Vec<f64> = crate::sensitivity::grid(0.0, window, points).collect();
        let slopes: Vec<f64> = taus.iter().map(|&tau| slope(tau)).collect();
        for k in 0..taus.len() - 1 {
            if slopes[k].signum() != slopes[k + 1].signum() {
                let tau = bracketed_root(slope, taus[k], taus[k + 1]);
                note(self.after_end(tau).0);
            }
        }
        (low, high)
    }
}

/// The band that the outputs of several runs stay in after their commands end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Smallest output.
    pub low: f64,
    /// Largest output.
    pub high: f64,
}

impl Envelope {
    /// The envelope's width, `high - low`.
    pub fn width(&self) -> f64 {
        self.high - self.low
    }
}

/// The envelope of the residual vibration of several runs: the smallest and
/// largest output over all runs after each command ends, over `window` (each
/// response's [`Response::default_window`] when `None`).
pub(crate) fn envelope(responses: &[Response], window: Option<f64>) -> Envelope {
    responses.iter().fold(
        Envelope {
            low: f64::INFINITY,
            high: f64::NEG_INFINITY,
        },
        |acc, r| {
            let (low, high) = r.extremes_after_end(window.unwrap_or_else(|| r.default_window()));
            Envelope {
                low: acc.low.min(low),
                high: acc.high.max(high),
            }
        },
    )
}

/// One run of a stiffness sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRun {
    /// The spring's stiffness.
    pub stiffness: f64,
    /// The simulated response.
    pub response: Response,
}

/// The mass-spring `m x'' = k (u - x)` of `inshape simulate` driven by one
/// command over several stiffnesses, as in the paper's figures 7 and 8.
#[derive(Debug, Clone, PartialEq)]
pub struct StiffnessSweep {
    /// One run per stiffness.
    pub runs: Vec<SweepRun>,
    /// Envelope of the output after the command ends, over all runs.
    pub envelope: Envelope,
}

impl StiffnessSweep {
    /// Simulates `m x'' = k (u - x) - c x'` (damping ratio `zeta`, 0 for the
    /// paper's spring) for every stiffness, output every `step` until the
    /// command's end plus two periods of the softest spring; the envelope is
    /// taken over two periods of each run after the command ends.
    pub fn run(
        mass: f64,
        zeta: f64,
        stiffnesses: &[f64],
        command: &Command,
        step: f64,
    ) -> Result<StiffnessSweep, SimError> {
        let plants = stiffnesses
            .iter()
            .map(|&k| Plant::damped_mass_spring(mass, k, zeta))
            .collect::<Result<Vec<_>, _>>()?;
        let slowest = plants.iter().map(Plant::slowest_period).fold(0.0, f64::max);
        let horizon = command.end() + 2.0 * slowest;
        let per_run = sample_count(horizon, step, MAX_SAMPLES)?;
        if per_run as f64 * stiffnesses.len() as f64 > MAX_SWEEP_POINTS {
            return Err(SimError::TooMuchWork {
                runs: stiffnesses.len(),
                per_run,
                max: MAX_SWEEP_POINTS,
            });
        }
        let runs = stiffnesses
            .iter()
            .zip(&plants)
            .map(|(&stiffness, plant)| {
                plant
                    .response(command, step, horizon)
                    .map(|response| SweepRun {
                        stiffness,
                        response,
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let responses: Vec<Response> = runs.iter().map(|r| r.response.clone()).collect();
        Ok(StiffnessSweep {
            envelope: envelope(&responses, None),
            runs,
        })
    }

    /// What `inshape simulate` runs: `command` sampled every `dt`, shaped by
    /// `shaper` ([`Command::shaped_sampled`]) and driving the mass-spring of
    /// [`StiffnessSweep::run`] at every stiffness, output every
    /// `output_step`. The step is checked first (at most a tenth of the
    /// shortest plant period and the smallest impulse spacing, shorter than
    /// the simulated span), and every size before anything is allocated.
    pub fn shaped(
        mass: f64,
        zeta: f64,
        stiffnesses: &[f64],
        command: &Command,
        shaper: &Shaper,
        dt: f64,
        output_step: f64,
    ) -> Result<StiffnessSweep, SimError> {
        let plants = stiffnesses
            .iter()
            .map(|&k| Plant::damped_mass_spring(mass, k, zeta))
            .collect::<Result<Vec<_>, _>>()?;
        check_step(dt, command, shaper, &plants)?;
        let shaped = command.shaped_sampled(shaper, dt)?;
        StiffnessSweep::run(mass, zeta, stiffnesses, &shaped, output_step)
    }
}

/// Checks the sample step `dt` of a command shaped by `shaper` and simulated
/// on `plants` (see [`StiffnessSweep::shaped`]): shorter than everything
/// simulated, at most a tenth of the shortest plant period (a coarser step
/// aliases the plant's vibration away) and at most the smallest impulse
/// spacing (a coarser step merges the impulses that cancel it).
fn check_step(
    dt: f64,
    command: &Command,
    shaper: &Shaper,
    plants: &[Plant],
) -> Result<(), SimError> {
    positive("dt", dt)?;
    let slowest = plants.iter().map(Plant::slowest_period).fold(0.0, f64::max);
    let span = command.end() + shaper.duration() + 2.0 * slowest;
    let shortest = plants
        .iter()
        .map(Plant::fastest_period)
        .fold(f64::INFINITY, f64::min);
    let spacing = shaper.min_spacing();
    if dt > 0.1 * shortest || spacing.is_some_and(|s| dt > s) {
        return Err(SimError::StepTooCoarse {
            dt,
            span,
            tenth_period: 0.1 * shortest,
            spacing,
        });
    }
    Ok(())
}
