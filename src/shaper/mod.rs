//! The input shaper itself: a short sequence of impulses.
//!
//! A [`Shaper`] is unit-agnostic: its times may be in seconds (what firmware
//! runs) or in periods of a reference mode (what the mathematics inside the
//! crate uses, with w = 2 pi at the model frequency). [`Shaper::in_seconds`] and
//! [`Shaper::in_periods`] convert between the two.

mod import;

pub(crate) use import::{klipper_keys, m593_line};
pub use import::{read_shaper, ImportError, ImportedShaper};

use std::convert::Infallible;
use std::ops::ControlFlow;

use serde::{Deserialize, Serialize};

use crate::readable::number;

/// One impulse of a shaper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Impulse {
    /// Time of the impulse, from the first impulse.
    pub time: f64,
    /// Amplitude; a shaper's amplitudes sum to 1 after [`Shaper::normalized`].
    pub amplitude: f64,
}

/// Why a list of impulses is not a shaper.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ShaperError {
    /// No impulses at all.
    #[error("a shaper needs at least one impulse")]
    Empty,
    /// A time or an amplitude is NaN or infinite.
    #[error("impulse {index} has a non-finite time or amplitude")]
    NonFinite {
        /// Position of the impulse, from 0.
        index: usize,
    },
    /// The first impulse is not at time 0.
    #[error("the first impulse must be at time 0, not {}", number(*.time))]
    FirstNotAtZero {
        /// The first impulse's time.
        time: f64,
    },
    /// Times do not strictly increase.
    #[error("impulse times must strictly increase: impulse {index} is not after impulse {}", index - 1)]
    NotIncreasing {
        /// Position of the offending impulse, from 0.
        index: usize,
    },
    /// The amplitudes sum to (nearly) zero, so the shaper cannot be normalised.
    #[error("the amplitudes sum to {}, so the shaper cannot be normalised to unit sum", number(*.sum))]
    ZeroSum {
        /// The amplitude sum.
        sum: f64,
    },
    /// More impulses than a certificate evaluates (4096).
    #[error("the shaper has {count} impulses, more than the {max} a certificate evaluates")]
    TooManyImpulses {
        /// Impulses of the shaper.
        count: usize,
        /// The most accepted.
        max: usize,
    },
    /// A shaper so many periods of its reference mode long that no phase of
    /// its curve can be computed (more than `max`, 1e15).
    #[error("the shaper lasts {} periods of its reference mode, more than {max:e}: its phases cannot be computed (a double holds the last one to worse than 0.1 rad)", number(*.periods))]
    TooLongToEvaluate {
        /// Its duration in reference periods.
        periods: f64,
        /// The most accepted.
        max: f64,
    },
    /// Applying the shaper would make a command longer than 2^30 samples.
    #[error("the shaped command would have {samples:.3e} samples, more than {MAX_APPLY_SAMPLES}; use a larger sample step")]
    TooLong {
        /// Samples the shaped command would have.
        samples: f64,
    },
    /// [`Shaper::from_parts`] got lists of different lengths.
    #[error("{times} times but {amplitudes} amplitudes: every impulse needs both")]
    LengthMismatch {
        /// Number of times.
        times: usize,
        /// Number of amplitudes.
        amplitudes: usize,
    },
    /// A scale (a frequency, a time factor, a sample step) is not positive and finite.
    #[error("`{name}` must be positive and finite, not {}", number(*.value))]
    BadScale {
        /// What the value is (`frequency`, `factor`, `dt`).
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// The shaper lasts more than 2^24 sample steps (a step in the wrong unit).
    #[error("the shaper lasts {} s, {samples:.3e} steps of `dt` = {} s, more than {MAX_APPLY_DELAY}; use a larger sample step", number(*.duration), number(*.dt))]
    DelayTooLong {
        /// The shaper's duration.
        duration: f64,
        /// The sample step.
        dt: f64,
        /// The duration in steps.
        samples: f64,
    },
}

impl ShaperError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        "inshape::shaper::invalid"
    }

    /// How to fix it.
    pub fn help(&self) -> &'static str {
        match self {
            ShaperError::ZeroSum { .. } => {
                "the amplitudes must sum to a finite, nonzero number (a shaper keeps the command's end point)"
            }
            ShaperError::TooManyImpulses { .. } => {
                "a firmware shaper has a handful of impulses; check that the file holds one shaper, not a sampled signal"
            }
            _ => "times are seconds from the first impulse (which is at 0) and must strictly increase",
        }
    }
}

/// A validated shaper: finite impulses, the first at time 0, times strictly increasing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Shaper {
    impulses: Vec<Impulse>,
}

/// Relative tolerance under which two impulse times are the same time when convolving.
const COINCIDENT: f64 = 1e-12;
/// Longest shaped command [`Shaper::apply`] builds (8 GiB of samples).
pub(crate) const MAX_APPLY_SAMPLES: usize = 1 << 30;
/// Most samples [`Shaper::apply`] adds to a command (the shaper's duration
/// over the step; 128 MiB): a longer shaper is a step in the wrong unit, and
/// its samples would be allocated before anything else could refuse them.
pub(crate) const MAX_APPLY_DELAY: usize = 1 << 24;
/// Output samples summed together by [`Shaper::apply`] (fits in L1 cache).
const APPLY_BLOCK: usize = 2048;

impl Shaper {
    /// Output samples between two calls of [`Shaper::apply_until`]'s check
    /// (a multiple of the summing block; a few milliseconds of work).
    pub const APPLY_CHECK_EVERY: usize = 64 * APPLY_BLOCK;

    /// Validates a list of impulses.
    ///
    /// ```
    /// use inshape::shaper::{Impulse, Shaper};
    /// let zv = Shaper::new(vec![
    ///     Impulse { time: 0.0, amplitude: 0.5 },
    ///     Impulse { time: 0.5, amplitude: 0.5 },
    /// ]).unwrap();
    /// assert_eq!(zv.duration(), 0.5);
    /// ```
    pub fn new(impulses: Vec<Impulse>) -> Result<Self, ShaperError> {
        validate(&impulses)?;
        Ok(Self { impulses })
    }

    /// Builds a shaper from parallel lists of times and amplitudes (of one
    /// length).
    pub fn from_parts(times: &[f64], amplitudes: &[f64]) -> Result<Self, ShaperError> {
        if times.len() != amplitudes.len() {
            return Err(ShaperError::LengthMismatch {
                times: times.len(),
                amplitudes: amplitudes.len(),
            });
        }
        Self::new(
            times
                .iter()
                .zip(amplitudes)
                .map(|(&time, &amplitude)| Impulse { time, amplitude })
                .collect(),
        )
    }

    /// The impulses, in time order.
    pub fn impulses(&self) -> &[Impulse] {
        &self.impulses
    }

    /// Impulse times, in time order.
    pub fn times(&self) -> Vec<f64> {
        self.impulses.iter().map(|i| i.time).collect()
    }

    /// Impulse amplitudes, in time order.
    pub fn amplitudes(&self) -> Vec<f64> {
        self.impulses.iter().map(|i| i.amplitude).collect()
    }

    /// Number of impulses.
    pub fn len(&self) -> usize {
        self.impulses.len()
    }

    /// Always false: a shaper has at least one impulse.
    pub fn is_empty(&self) -> bool {
        self.impulses.is_empty()
    }

    /// Time of the last impulse (the delay the shaper adds to a command).
    pub fn duration(&self) -> f64 {
        self.impulses.last().map_or(0.0, |i| i.time)
    }

    /// The shortest interval between two impulses (None for a single impulse).
    pub fn min_spacing(&self) -> Option<f64> {
        self.impulses
            .windows(2)
            .map(|w| w[1].time - w[0].time)
            .reduce(f64::min)
    }

    /// Sum of the amplitudes (1 for a shaper that keeps the command's end point).
    pub fn amplitude_sum(&self) -> f64 {
        self.impulses.iter().map(|i| i.amplitude).sum()
    }

    /// The same shaper with amplitudes divided by their sum.
    pub fn normalized(&self) -> Result<Self, ShaperError> {
        let sum = self.amplitude_sum();
        if !sum.is_finite() || sum.abs() <= 1e-12 {
            return Err(ShaperError::ZeroSum { sum });
        }
        Ok(self.map_amplitudes(|a| a / sum))
    }

    /// The same shaper with every time multiplied by `factor` (> 0); an
    /// error if a time overflows or two collapse (validated like [`Shaper::new`]).
    pub fn time_scaled(&self, factor: f64) -> Result<Self, ShaperError> {
        check_scale("factor", factor)?;
        Self::new(
            self.impulses
                .iter()
                .map(|i| Impulse {
                    time: i.time * factor,
                    amplitude: i.amplitude,
                })
                .collect(),
        )
    }

    /// A shaper whose times are in periods of a mode, converted to seconds for a
    /// mode of `frequency` Hz.
    pub fn in_seconds(&self, frequency: f64) -> Result<Self, ShaperError> {
        check_scale("frequency", frequency)?;
        self.time_scaled(1.0 / frequency)
    }

    /// A shaper whose times are in seconds, converted to periods of a mode of
    /// `frequency` Hz.
    pub fn in_periods(&self, frequency: f64) -> Result<Self, ShaperError> {
        self.time_scaled(frequency)
    }

    /// The convolution of two shapers: every pair of impulses becomes one impulse
    /// at the sum of the times with the product of the amplitudes; impulses whose
    /// times agree to a relative 1e-12 are merged. The result cancels what either
    /// factor cancels, which is the standard way to build multi-mode shapers.
    pub fn convolve(&self, other: &Shaper) -> Shaper {
        let mut products: Vec<Impulse> = self
            .impulses
            .iter()
            .flat_map(|a| {
                other.impulses.iter().map(move |b| Impulse {
                    time: a.time + b.time,
                    amplitude: a.amplitude * b.amplitude,
                })
            })
            .collect();
        products.sort_by(|a, b| a.time.total_cmp(&b.time));
        let scale = (self.duration() + other.duration()).max(f64::MIN_POSITIVE);
        let mut merged: Vec<Impulse> = Vec::with_capacity(products.len());
        for p in products {
            match merged.last_mut() {
                Some(last) if (p.time - last.time).abs() <= COINCIDENT * scale => {
                    last.amplitude += p.amplitude;
                }
                _ => merged.push(p),
            }
        }
        Shaper { impulses: merged }
    }

    /// Applies the shaper to a command sampled every `dt`:
    /// `y[k] = sum_i A_i x[k - t_i / dt]`.
    ///
    /// An impulse whose delay `t_i / dt` falls between samples `j` and `j + 1` is
    /// split between the two, with weights `1 - f` and `f` where `f` is the
    /// fractional part: this delays the linearly interpolated command, so the
    /// amplitude sum (and thus the end point) is kept exactly and an impulse on the
    /// grid is reproduced exactly. Before the first sample the command is held at
    /// `x[0]` (at rest), after the last at its final value; the output is longer
    /// than the input by the shaper's duration rounded up to whole samples.
    pub fn apply(&self, command: &[f64], dt: f64) -> Result<Vec<f64>, ShaperError> {
        let mut out = Vec::new();
        self.apply_into(command, dt, &mut out)?;
        Ok(out)
    }

    /// [`Shaper::apply`] into a buffer the caller keeps: `out` is resized to
    /// the shaped length and every sample overwritten, so a buffer reused for
    /// commands of one length is never reallocated (no page faults, no zeroing).
    pub fn apply_into(
        &self,
        command: &[f64],
        dt: f64,
        out: &mut Vec<f64>,
    ) -> Result<(), ShaperError> {
        let flow =
            self.apply_until(command, dt, out, || ControlFlow::<Infallible>::Continue(()))?;
        match flow {
            ControlFlow::Continue(()) => Ok(()),
        }
    }

    /// [`Shaper::apply_into`] with `between` called every
    /// [`Shaper::APPLY_CHECK_EVERY`] output samples (a caller's Ctrl-C or
    /// time check): a `Break` stops the shaping (`out` then holds only part
    /// of the samples) and is returned.
    pub fn apply_until<B>(
        &self,
        command: &[f64],
        dt: f64,
        out: &mut Vec<f64>,
        mut between: impl FnMut() -> ControlFlow<B>,
    ) -> Result<ControlFlow<B>, ShaperError> {
        check_scale("dt", dt)?;
        let delay = self.duration() / dt;
        if delay > MAX_APPLY_DELAY as f64 {
            return Err(ShaperError::DelayTooLong {
                duration: self.duration(),
                dt,
                samples: delay,
            });
        }
        let length = command.len() as f64 + delay + 1.0;
        if length > MAX_APPLY_SAMPLES as f64 {
            return Err(ShaperError::TooLong { samples: length });
        }
        let taps = self.taps(dt);
        let n = command.len();
        if n == 0 {
            out.clear();
            return Ok(ControlFlow::Continue(()));
        }
        let max_shift = taps.last().map_or(0, |t| t.0);
        if out.capacity() < n + max_shift {
            // Fresh zeroed memory is mapped lazily (no zeroing pass).
            *out = vec![0.0; n + max_shift];
        } else {
            out.resize(n + max_shift, 0.0);
        }
        // Where every tap reads inside the command, sum the taps block by
        // block, four taps per pass: the block and the command windows it
        // reads stay in cache, so the command is read and the output written
        // once from memory.
        let inner = max_shift..n.max(max_shift);
        for (b, start) in inner.clone().step_by(APPLY_BLOCK).enumerate() {
            if b % (Self::APPLY_CHECK_EVERY / APPLY_BLOCK) == 0 {
                if let ControlFlow::Break(stop) = between() {
                    return Ok(ControlFlow::Break(stop));
                }
            }
            let end = (start + APPLY_BLOCK).min(inner.end);
            let block = &mut out[start..end];
            let window = |shift: usize| &command[start - shift..end - shift];
            for (pass, group) in taps.chunks(4).enumerate() {
                let w: Vec<(&[f64], f64)> = group.iter().map(|&(s, w)| (window(s), w)).collect();
                let add = |y: &mut f64, sum: f64| *y = if pass == 0 { sum } else { *y + sum };
                match w[..] {
                    [(a, wa), (b, wb), (c, wc), (d, wd)] => {
                        for ((((y, a), b), c), d) in block.iter_mut().zip(a).zip(b).zip(c).zip(d) {
                            add(y, wa * a + wb * b + wc * c + wd * d);
                        }
                    }
                    [(a, wa), (b, wb), (c, wc)] => {
                        for (((y, a), b), c) in block.iter_mut().zip(a).zip(b).zip(c) {
                            add(y, wa * a + wb * b + wc * c);
                        }
                    }
                    [(a, wa), (b, wb)] => {
                        for ((y, a), b) in block.iter_mut().zip(a).zip(b) {
                            add(y, wa * a + wb * b);
                        }
                    }
                    [(a, wa)] => {
                        for (y, a) in block.iter_mut().zip(a) {
                            add(y, wa * a);
                        }
                    }
                    _ => unreachable!("chunks(4) yields 1 to 4 taps"),
                }
            }
        }
        // The edges, where some taps read the held first or last sample.
        let held = |i: isize| command[i.clamp(0, n as isize - 1) as usize];
        let edges = (0..inner.start.min(out.len())).chain(inner.end..out.len());
        for (done, k) in edges.enumerate() {
            if done % Self::APPLY_CHECK_EVERY == Self::APPLY_CHECK_EVERY - 1 {
                if let ControlFlow::Break(stop) = between() {
                    return Ok(ControlFlow::Break(stop));
                }
            }
            out[k] = taps.iter().fold(0.0, |y, &(shift, weight)| {
                y + weight * held(k as isize - shift as isize)
            });
        }
        Ok(ControlFlow::Continue(()))
    }

    /// Sample shifts and weights of [`Shaper::apply`], merged by shift.
    fn taps(&self, dt: f64) -> Vec<(usize, f64)> {
        let mut taps: Vec<(usize, f64)> = Vec::with_capacity(2 * self.len());
        let mut add = |shift: usize, weight: f64| match taps.iter_mut().find(|t| t.0 == shift) {
            Some(t) => t.1 += weight,
            None => taps.push((shift, weight)),
        };
        for imp in &self.impulses {
            let position = imp.time / dt;
            let mut whole = position.floor();
            let mut frac = position - whole;
            // Times computed as k * dt land a hair below the sample.
            if 1.0 - frac < 1e-9 {
                whole += 1.0;
                frac = 0.0;
            }
            let j = whole as usize;
            add(j, imp.amplitude * (1.0 - frac));
            if frac > 1e-9 {
                add(j + 1, imp.amplitude * frac);
            }
        }
        taps.sort_by_key(|t| t.0);
        taps
    }

    fn map_amplitudes(&self, f: impl Fn(f64) -> f64) -> Self {
        Self {
            impulses: self
                .impulses
                .iter()
                .map(|i| Impulse {
                    time: i.time,
                    amplitude: f(i.amplitude),
                })
                .collect(),
        }
    }
}

/// Why `impulses` is not a shaper, if it is not.
fn validate(impulses: &[Impulse]) -> Result<(), ShaperError> {
    let first = impulses.first().ok_or(ShaperError::Empty)?;
    if let Some(index) = impulses
        .iter()
        .position(|i| !i.time.is_finite() || !i.amplitude.is_finite())
    {
        return Err(ShaperError::NonFinite { index });
    }
    if first.time != 0.0 {
        return Err(ShaperError::FirstNotAtZero { time: first.time });
    }
    if let Some(index) = impulses.windows(2).position(|w| w[1].time <= w[0].time) {
        return Err(ShaperError::NotIncreasing { index: index + 1 });
    }
    Ok(())
}

fn check_scale(name: &'static str, value: f64) -> Result<(), ShaperError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ShaperError::BadScale { name, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::abs_diff_eq;

    #[test]
    fn scaling_times_past_f64_is_an_error() {
        // 1e308 s at 50 Hz is 5e309 periods: infinite, not a time.
        let s = Shaper::from_parts(&[0.0, 1e308], &[0.5, 0.5]).unwrap();
        assert_eq!(
            failure(s.in_periods(50.0)),
            ShaperError::NonFinite { index: 1 }
        );
        // Times that collapse onto each other are not a shaper either.
        let s = Shaper::from_parts(&[0.0, 1e-320], &[0.5, 0.5]).unwrap();
        assert_eq!(
            failure(s.time_scaled(1e-10)),
            ShaperError::NotIncreasing { index: 1 }
        );
        assert!(s.time_scaled(2.0).is_ok());
    }

    fn shaper(t: &[f64], a: &[f64]) -> Shaper {
        Shaper::from_parts(t, a).unwrap()
    }

    /// The shaper error of a failed construction.
    fn failure<T: std::fmt::Debug>(result: Result<T, ShaperError>) -> ShaperError {
        match result {
            Err(e) => e,
            other => panic!("expected a shaper error, got {other:?}"),
        }
    }

    #[test]
    fn validation_rejects_bad_impulses() {
        assert_eq!(failure(Shaper::new(vec![])), ShaperError::Empty);
        assert_eq!(
            failure(Shaper::from_parts(&[0.0, f64::NAN], &[0.5, 0.5])),
            ShaperError::NonFinite { index: 1 }
        );
        assert_eq!(
            failure(Shaper::from_parts(&[0.1, 0.5], &[0.5, 0.5])),
            ShaperError::FirstNotAtZero { time: 0.1 }
        );
        assert_eq!(
            failure(Shaper::from_parts(&[0.0, 0.5, 0.5], &[0.2, 0.3, 0.5])),
            ShaperError::NotIncreasing { index: 2 }
        );
        assert_eq!(
            failure(Shaper::from_parts(&[0.0, 0.5], &[1.0])),
            ShaperError::LengthMismatch {
                times: 2,
                amplitudes: 1
            }
        );
        assert!(matches!(
            failure(shaper(&[0.0, 1.0], &[1.0, -1.0]).normalized()),
            ShaperError::ZeroSum { .. }
        ));
    }

    #[test]
    fn convolution_merges_coincident_impulses() {
        let zv = shaper(&[0.0, 0.5], &[0.5, 0.5]);
        let zvd = zv.convolve(&zv);
        assert_eq!(zvd.times(), vec![0.0, 0.5, 1.0]);
        assert_eq!(zvd.amplitudes(), vec![0.25, 0.5, 0.25]);
    }

    #[test]
    fn apply_on_grid_is_shift_and_add() {
        let s = shaper(&[0.0, 0.2], &[0.25, 0.75]);
        let y = s.apply(&[0.0, 1.0, 1.0, 1.0], 0.1).unwrap();
        // Independent: y[k] = 0.25 x[k] + 0.75 x[k-2], x held at ends.
        assert_eq!(y, vec![0.0, 0.25, 0.25, 1.0, 1.0, 1.0]);
    }

    #[test]
    fn apply_matches_the_definition_on_long_commands() {
        // Long enough for several blocks; taps near both edges.
        let s = shaper(&[0.0, 0.0123, 0.05], &[0.3, 0.5, 0.2]);
        let dt = 1e-3;
        let x: Vec<f64> = (0..5000).map(|k| (k as f64 * 0.01).sin() + 2.0).collect();
        let y = s.apply(&x, dt).unwrap();
        // Independent: y[k] = sum_i A_i x(k dt - t_i), x linearly interpolated
        // and held at its ends.
        let at = |t: f64| {
            let p = (t / dt).clamp(0.0, (x.len() - 1) as f64);
            let j = (p.floor() as usize).min(x.len() - 2);
            x[j] + (p - j as f64) * (x[j + 1] - x[j])
        };
        assert_eq!(y.len(), 5050);
        for (k, &yk) in y.iter().enumerate() {
            let t = k as f64 * dt;
            let expect: f64 = s
                .impulses()
                .iter()
                .map(|i| i.amplitude * at(t - i.time))
                .sum();
            assert!(abs_diff_eq!(yk, expect, epsilon = 1e-12), "k {k}");
        }
        assert!(matches!(
            failure(s.apply(&x, 1e-300)),
            ShaperError::DelayTooLong { .. }
        ));
        // The shaper's own length is capped apart from the command's: 0.05 s
        // in steps of 2.5e-9 s are 2e7 samples, more than MAX_APPLY_DELAY.
        assert!(matches!(
            failure(s.apply(&x, 2.5e-9)),
            ShaperError::DelayTooLong { .. }
        ));
    }

    #[test]
    fn apply_until_checks_between_blocks_and_stops_when_asked() {
        let s = shaper(&[0.0, 0.0123, 0.05], &[0.3, 0.5, 0.2]);
        let dt = 1e-3;
        let x: Vec<f64> = (0..3 * Shaper::APPLY_CHECK_EVERY + 17)
            .map(|k| (k as f64 * 1e-4).cos())
            .collect();
        // Every check continued: the same samples as `apply`, and a check
        // for every APPLY_CHECK_EVERY output samples.
        let (mut out, mut calls) = (Vec::new(), 0);
        let flow = s
            .apply_until(&x, dt, &mut out, || {
                calls += 1;
                ControlFlow::<()>::Continue(())
            })
            .unwrap();
        assert!(flow.is_continue());
        assert_eq!(out, s.apply(&x, dt).unwrap());
        assert!(
            calls >= out.len() / Shaper::APPLY_CHECK_EVERY,
            "{calls} checks"
        );
        // A break ends it at that check, with the check's value.
        let mut calls = 0;
        let flow = s
            .apply_until(&x, dt, &mut out, || {
                calls += 1;
                if calls == 2 {
                    ControlFlow::Break(calls)
                } else {
                    ControlFlow::Continue(())
                }
            })
            .unwrap();
        assert_eq!(flow, ControlFlow::Break(2));
        assert_eq!(calls, 2);
    }

    #[test]
    fn apply_splits_off_grid_impulses() {
        let s = shaper(&[0.0, 0.15], &[0.5, 0.5]);
        let y = s.apply(&[0.0, 1.0, 1.0, 1.0], 0.1).unwrap();
        // Second impulse at 1.5 samples: half at shift 1, half at shift 2.
        let expect = [0.0, 0.5 + 0.0, 0.5 + 0.25, 1.0, 1.0, 1.0];
        for (a, b) in y.iter().zip(expect) {
            assert!(abs_diff_eq!(*a, b, epsilon = 1e-12), "{y:?}");
        }
        assert_eq!(y.len(), 6);
    }
}
