//! Commands: piecewise polynomials of degree at most 2 (steps, ramps,
//! trapezoidal velocity profiles, held samples), their exact and sampled
//! shaping, and sampled commands read from CSV.

use super::error::{positive, require, sample_count, SimError, MAX_COMMAND_SAMPLES};
use crate::shaper::Shaper;

/// Value, slope and curvature of a command at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Jet {
    pub(super) u: f64,
    pub(super) du: f64,
    pub(super) ddu: f64,
}

/// One piece of a command: `u(start + s) = c[0] + c[1] s + c[2] s^2` until the next piece.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Piece {
    pub(super) start: f64,
    pub(super) c: [f64; 3],
}

impl Piece {
    pub(super) fn constant(start: f64, value: f64) -> Self {
        Self {
            start,
            c: [value, 0.0, 0.0],
        }
    }

    pub(super) fn jet(&self, t: f64) -> Jet {
        let s = t - self.start;
        Jet {
            u: self.c[0] + s * (self.c[1] + s * self.c[2]),
            du: self.c[1] + 2.0 * s * self.c[2],
            ddu: 2.0 * self.c[2],
        }
    }
}

/// How a sampled command is held between samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// Zero-order hold: each sample until the next (a staircase).
    Zero,
    /// First-order hold: straight lines between samples (the interpolation
    /// [`Shaper::apply`] assumes).
    First,
}

/// A command: a piecewise polynomial of degree at most 2, constant at its
/// initial value before its first piece and continuing its last piece after it.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    pub(super) initial: f64,
    pub(super) pieces: Vec<Piece>,
}

impl Command {
    /// A step of `height` at time 0 (from rest at 0).
    pub fn step(height: f64) -> Result<Self, SimError> {
        require(height.is_finite(), "height", height, "must be finite")?;
        Ok(Self {
            initial: 0.0,
            pieces: vec![Piece::constant(0.0, height)],
        })
    }

    /// A move of `distance` at constant velocity over `duration`.
    pub fn ramp(distance: f64, duration: f64) -> Result<Self, SimError> {
        require(distance.is_finite(), "distance", distance, "must be finite")?;
        positive("duration", duration)?;
        Ok(Self {
            initial: 0.0,
            pieces: vec![
                Piece {
                    start: 0.0,
                    c: [0.0, distance / duration, 0.0],
                },
                Piece::constant(duration, distance),
            ],
        })
    }

    /// A move of `distance` in `duration` with a trapezoidal velocity profile:
    /// constant acceleration for `accel_time`, cruise, and constant
    /// deceleration for `accel_time` (`0 < accel_time <= duration / 2`).
    pub fn trapezoid(distance: f64, duration: f64, accel_time: f64) -> Result<Self, SimError> {
        require(distance.is_finite(), "distance", distance, "must be finite")?;
        positive("duration", duration)?;
        require(
            accel_time > 0.0 && accel_time <= 0.5 * duration,
            "accel_time",
            accel_time,
            "must be in (0, duration / 2]",
        )?;
        let velocity = distance / (duration - accel_time);
        let half_accel = 0.5 * velocity / accel_time;
        let accelerated = half_accel * accel_time * accel_time;
        let mut pieces = vec![Piece {
            start: 0.0,
            c: [0.0, 0.0, half_accel],
        }];
        let braking = duration - accel_time;
        if braking > accel_time {
            pieces.push(Piece {
                start: accel_time,
                c: [accelerated, velocity, 0.0],
            });
        }
        pieces.push(Piece {
            start: braking,
            c: [distance - accelerated, velocity, -half_accel],
        });
        pieces.push(Piece::constant(duration, distance));
        Ok(Self {
            initial: 0.0,
            pieces,
        })
    }

    /// A sampled command: `samples[k]` at time `k dt`, held by `hold`; at rest
    /// at `samples[0]` before, and at the last sample after.
    pub fn from_samples(samples: &[f64], dt: f64, hold: Hold) -> Result<Self, SimError> {
        positive("dt", dt)?;
        let (&initial, _) = samples.split_first().ok_or(SimError::NoSamples)?;
        if let Some(index) = samples.iter().position(|x| !x.is_finite()) {
            return Err(SimError::NonFiniteSample { index });
        }
        if let Some(&value) = samples.iter().find(|x| x.abs() > MAX_COMMAND_VALUE) {
            return Err(SimError::Parameter {
                name: "sample",
                value,
                requirement: TOO_LARGE,
            });
        }
        if samples.len() > MAX_COMMAND_SAMPLES {
            return Err(SimError::TooManySamples {
                count: samples.len() as f64,
                max: MAX_COMMAND_SAMPLES,
            });
        }
        let n = samples.len();
        let pieces = samples
            .iter()
            .enumerate()
            .map(|(k, &x)| {
                let slope = match hold {
                    Hold::First if k + 1 < n => (samples[k + 1] - x) / dt,
                    _ => 0.0,
                };
                Piece {
                    start: k as f64 * dt,
                    c: [x, slope, 0.0],
                }
            })
            .collect();
        Ok(Self { initial, pieces })
    }

    /// The command convolved with `shaper` in continuous time,
    /// `sum_i A_i u(t - t_i)`: exact, with a piece boundary wherever a shifted
    /// copy has one.
    pub fn shaped(&self, shaper: &Shaper) -> Command {
        let impulses = shaper.impulses();
        let mut starts: Vec<f64> = impulses
            .iter()
            .flat_map(|imp| self.pieces.iter().map(move |p| p.start + imp.time))
            .collect();
        starts.sort_by(f64::total_cmp);
        starts.dedup();
        // For each impulse, the index of the piece its shifted copy is in
        // (None: still before the first piece). Compared in the same
        // arithmetic the boundaries were made with, so no rounding slips.
        let mut active: Vec<Option<usize>> = vec![None; impulses.len()];
        let pieces = starts
            .iter()
            .map(|&b| {
                let mut c = [0.0; 3];
                for (imp, slot) in impulses.iter().zip(active.iter_mut()) {
                    let mut next = slot.map_or(0, |k| k + 1);
                    while next < self.pieces.len() && self.pieces[next].start + imp.time <= b {
                        *slot = Some(next);
                        next += 1;
                    }
                    let local = slot.map_or(Piece::constant(0.0, self.initial), |k| self.pieces[k]);
                    let jet = local.jet(b - imp.time);
                    c[0] += imp.amplitude * jet.u;
                    c[1] += imp.amplitude * jet.du;
                    c[2] += imp.amplitude * 0.5 * jet.ddu;
                }
                Piece { start: b, c }
            })
            .collect();
        Command {
            initial: self.initial * shaper.amplitude_sum(),
            pieces,
        }
    }

    /// The command sampled every `dt` ([`Command::sample`]), shaped by
    /// [`Shaper::apply`] (shaper times in the command's time unit), and held
    /// linearly: what a controller that shapes its sampled setpoints commands.
    /// The shaped samples are counted before any is allocated (at most 10^7).
    pub fn shaped_sampled(&self, shaper: &Shaper, dt: f64) -> Result<Command, SimError> {
        positive("dt", dt)?;
        let count = (self.end() / dt).floor() + 2.0 + (shaper.duration() / dt).ceil();
        if count.is_nan() || count > MAX_COMMAND_SAMPLES as f64 {
            return Err(SimError::TooManySamples {
                count,
                max: MAX_COMMAND_SAMPLES,
            });
        }
        let samples = self.sample(dt)?;
        let shaped = shaper.apply(&samples, dt)?;
        Self::from_samples(&shaped, dt, Hold::First)
    }

    /// Samples at `k dt` from 0 until one sample past the end, each taken just
    /// before its instant (so a step at 0 gives `[0, 1, 1, ...]`: a sampled
    /// command starts at rest).
    pub fn sample(&self, dt: f64) -> Result<Vec<f64>, SimError> {
        positive("dt", dt)?;
        let count = sample_count(self.end(), dt, MAX_COMMAND_SAMPLES)? + 1;
        Ok((0..count)
            .map(|k| self.value_before(k as f64 * dt))
            .collect())
    }

    /// The value at `t` (right-continuous at jumps).
    pub fn value(&self, t: f64) -> f64 {
        let k = self.pieces.partition_point(|p| p.start <= t);
        self.piece_before(k).jet(t).u
    }

    /// The limit of the value from the left at `t`.
    pub fn value_before(&self, t: f64) -> f64 {
        let k = self.pieces.partition_point(|p| p.start < t);
        self.piece_before(k).jet(t).u
    }

    /// The piece in force just below the `k`-th piece boundary.
    fn piece_before(&self, k: usize) -> Piece {
        match k {
            0 => Piece::constant(0.0, self.initial),
            k => self.pieces[k - 1],
        }
    }

    /// The value before the command starts.
    pub fn initial_value(&self) -> f64 {
        self.initial
    }

    /// The value the command settles at (the last piece at its start).
    pub fn final_value(&self) -> f64 {
        self.pieces.last().map_or(self.initial, |p| p.c[0])
    }

    /// When the command ends: from then on it is constant at its final value
    /// (trailing samples that repeat it do not count). For a command that does
    /// not settle, the start of its last piece; 0 for a constant.
    pub fn end(&self) -> f64 {
        let Some(last) = self.pieces.last() else {
            return 0.0;
        };
        if !self.settles() {
            return last.start;
        }
        let held = |p: &Piece| p.c == last.c;
        let first_held =
            self.pieces.len() - self.pieces.iter().rev().take_while(|p| held(p)).count();
        match first_held {
            0 if self.initial == last.c[0] => 0.0,
            k => self.pieces[k].start,
        }
    }

    /// Whether the command is constant after [`Command::end`] (a move that stops).
    pub fn settles(&self) -> bool {
        match self.pieces.last() {
            Some(p) => p.c[1] == 0.0 && p.c[2] == 0.0,
            None => true,
        }
    }

    /// Number of polynomial pieces.
    pub fn pieces(&self) -> usize {
        self.pieces.len()
    }
}

/// A sampled command: `values[k]` at time `k dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    /// The samples.
    pub values: Vec<f64>,
    /// The sample step.
    pub dt: f64,
}

/// Relative slack, in samples, within which CSV times count as evenly spaced.
const CSV_SPACING_SLACK: f64 = 1e-3;

/// Largest magnitude of a command sample or time: far beyond any physical
/// unit, and small enough that slopes and shaped sums stay finite.
const MAX_COMMAND_VALUE: f64 = 1e100;
const TOO_LARGE: &str = "at most 1e100 in magnitude (the command's slopes would overflow)";

impl Samples {
    /// Reads a sampled command from CSV text: rows `time,position` with evenly
    /// spaced increasing times (shifted to start at 0), or one `position` per
    /// row with the step `dt` given. A UTF-8 byte-order mark is skipped, and
    /// so are blank lines and lines starting with `#`; the first other line
    /// may be one header (not numeric); every other line that is not a row
    /// of finite numbers is an error naming its line (1-based) and, where one
    /// field is at fault, its column (1-based, in characters).
    pub fn from_csv(text: &str, dt: Option<f64>) -> Result<Self, SimError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
        let mut header: Option<usize> = None;
        for (index, line) in text.lines().enumerate() {
            if line.trim().is_empty() || line.trim_start().starts_with('#') {
                continue;
            }
            match csv_row(line) {
                Ok(values) => rows.push((index + 1, values)),
                Err(_) if rows.is_empty() && header.is_none() => header = Some(index + 1),
                Err((column, message)) => {
                    let after = match header {
                        Some(h) if rows.is_empty() => format!(
                            " (line {h} was taken as the header; only one header line is allowed)"
                        ),
                        _ => String::new(),
                    };
                    return Err(csv_error(
                        index + 1,
                        Some(column),
                        format!("{message}{after}"),
                    ));
                }
            }
        }
        let Some((first_line, first)) = rows.first() else {
            return Err(match header {
                Some(h) => csv_error(
                    h,
                    None,
                    "the file has a header but no rows of numbers".into(),
                ),
                None => csv_error(1, None, "the file has no rows of numbers".into()),
            });
        };
        let columns = first.len();
        if let Some((line, row)) = rows.iter().find(|(_, r)| r.len() != columns) {
            // At the first extra field, or just after the row's last one.
            let text_line = text.lines().nth(line - 1).unwrap_or_default();
            return Err(csv_error(
                *line,
                Some(field_column(text_line, columns.min(row.len()))),
                format!("{} columns, but the first row has {columns}", row.len()),
            ));
        }
        match (columns, dt) {
            (1, Some(dt)) => {
                positive("dt", dt)?;
                Ok(Self {
                    values: rows.iter().map(|(_, r)| r[0]).collect(),
                    dt,
                })
            }
            (1, None) => Err(csv_error(
                *first_line,
                None,
                "one column (positions) needs the sample step (`dt`)".into(),
            )),
            (2, None) => Self::timed(text, &rows),
            (2, Some(_)) => Err(csv_error(
                *first_line,
                None,
                "the rows give times, so the sample step follows from them; drop `dt`".into(),
            )),
            (n, _) => Err(csv_error(
                *first_line,
                None,
                format!("{n} columns; expected `time,position` or `position`"),
            )),
        }
    }

    fn timed(text: &str, rows: &[(usize, Vec<f64>)]) -> Result<Self, SimError> {
        let values: Vec<f64> = rows.iter().map(|(_, r)| r[1]).collect();
        let (t0, t_last) = (rows[0].1[0], rows[rows.len() - 1].1[0]);
        if rows.len() < 2 || t_last <= t0 {
            return Err(csv_error(
                rows[0].0,
                None,
                "at least two rows with increasing times are needed".into(),
            ));
        }
        let dt = (t_last - t0) / (rows.len() - 1) as f64;
        for (k, (line, r)) in rows.iter().enumerate() {
            if (r[0] - t0 - k as f64 * dt).abs() > CSV_SPACING_SLACK * dt {
                let text_line = text.lines().nth(line - 1).unwrap_or_default();
                return Err(csv_error(
                    *line,
                    Some(field_column(text_line, 0)),
                    format!(
                        "time {} is off the even spacing {dt} of the first and last rows",
                        r[0]
                    ),
                ));
            }
        }
        Ok(Self { values, dt })
    }

    /// The samples as a command held by `hold`.
    pub fn command(&self, hold: Hold) -> Result<Command, SimError> {
        Command::from_samples(&self.values, self.dt, hold)
    }
}

/// One CSV row of finite numbers, or the column (1-based) of the first bad
/// field and what is wrong with it.
fn csv_row(raw: &str) -> Result<Vec<f64>, (usize, String)> {
    let line = raw.trim();
    raw.split(',')
        .enumerate()
        .map(|(k, field)| {
            let f = field.trim();
            let bad = |message: String| (field_column(raw, k), message);
            match f.parse::<f64>() {
                Ok(v) if v.abs() > MAX_COMMAND_VALUE && v.is_finite() => Err(bad(format!(
                    "`{f}` is too large (in `{line}`): {TOO_LARGE}"
                ))),
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(bad(format!(
                    "`{f}` is not a finite number (in `{line}`; the largest is about 1.8e308)"
                ))),
                Err(_) => Err(bad(format!("`{f}` is not a number (in `{line}`)"))),
            }
        })
        .collect()
}

/// The 1-based column (in characters) of field `k` of a CSV line: its first
/// non-blank character, or (for a field past the last) the column after the
/// line's last non-blank character.
fn field_column(line: &str, k: usize) -> usize {
    let mut start = 0;
    for (i, field) in line.split(',').enumerate() {
        if i == k {
            let blank = field.chars().count() - field.trim_start().chars().count();
            return start + blank + 1;
        }
        start += field.chars().count() + 1;
    }
    line.trim_end().chars().count() + 1
}

fn csv_error<E: From<SimError>>(line: usize, column: Option<usize>, message: String) -> E {
    SimError::Csv {
        line,
        column,
        message,
    }
    .into()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn huge_samples_are_refused_before_their_slopes_overflow() {
        // (1 - 1e308) / 0.25 overflows to -inf.
        assert!(((1.0 - 1e308) / 0.25_f64).is_infinite());
        let e = Command::from_samples(&[0.0, 1e308, 1.0], 0.25, Hold::First).unwrap_err();
        assert!(e.to_string().contains("at most 1e100"), "{e}");
        assert!(Command::from_samples(&[0.0, 1e100, 1.0], 0.25, Hold::First).is_ok());
    }

    #[test]
    fn trapezoid_reaches_distance_with_continuous_velocity() {
        let c = Command::trapezoid(2.0, 4.0, 1.0).unwrap();
        // Independent: v = d / (D - ta) = 2/3, position after accel v ta / 2 = 1/3.
        assert_abs_diff_eq!(c.value(1.0), 1.0 / 3.0, epsilon = 1e-15);
        assert_abs_diff_eq!(c.value(3.0), 2.0 - 1.0 / 3.0, epsilon = 1e-15);
        assert_eq!(c.value(4.0), 2.0);
        assert_eq!(c.value(10.0), 2.0);
        assert!(c.settles());
    }

    #[test]
    fn shaping_a_step_gives_the_staircase() {
        let s = Shaper::from_parts(&[0.0, 0.5], &[0.25, 0.75]).unwrap();
        let c = Command::step(1.0).unwrap().shaped(&s);
        assert_eq!(c.value(-0.1), 0.0);
        assert_eq!(c.value(0.2), 0.25);
        assert_eq!(c.value(0.5), 1.0);
        assert_eq!(c.end(), 0.5);
    }

    #[test]
    fn sampled_step_starts_at_rest() {
        let c = Command::step(1.0).unwrap();
        assert_eq!(c.sample(0.5).unwrap(), vec![0.0, 1.0]);
    }

    #[test]
    fn trailing_repeats_do_not_delay_the_end() {
        let c = Command::from_samples(&[0.0, 1.0, 2.0, 2.0, 2.0], 0.5, Hold::First).unwrap();
        assert_eq!(c.end(), 1.0);
        assert_eq!(c.final_value(), 2.0);
    }

    #[test]
    fn csv_with_times_or_a_step() {
        let s =
            Samples::from_csv("time,position\n# a move\n1.0,0\n1.1,0.5\n1.2,1\n", None).unwrap();
        assert_eq!(s.values, vec![0.0, 0.5, 1.0]);
        assert_abs_diff_eq!(s.dt, 0.1, epsilon = 1e-15);
        let s = Samples::from_csv("0\n1\n1\n", Some(0.01)).unwrap();
        assert_eq!(s.values, vec![0.0, 1.0, 1.0]);
    }

    #[test]
    fn bad_csv_names_the_line_and_column() {
        // (text, line, column): columns counted by hand, 1-based characters;
        // none where no single field is at fault.
        let cases: [(&str, usize, Option<usize>); 12] = [
            ("0,0\n1,x\n", 2, Some(3)),
            ("0,0\n  1,  x\n", 2, Some(7)),
            ("0,0\n1,\u{e9}\n", 2, Some(3)),
            // Time 1 is off the spacing 1.5 of the first and last rows.
            ("0,0\n1,1\n3,2\n", 2, Some(1)),
            // One field short: just after the row; one too many: the extra.
            ("0,0\n1\n", 2, Some(2)),
            ("0,0\n1,1,5\n", 2, Some(5)),
            ("0\n1\n", 1, None),
            ("0,0,0\n", 1, None),
            // `0,inf` is taken as the header: one row is left.
            ("0,inf\n1,0\n", 2, None),
            // One header at most; every later non-numeric line is located.
            ("time,position\nunits,m\n0,0\n1,1\n", 2, Some(1)),
            ("\n# c\ntime,position\n", 3, None),
            ("", 1, None),
        ];
        for (text, line, column) in cases {
            match Samples::from_csv(text, None).unwrap_err() {
                SimError::Csv {
                    line: l, column: c, ..
                } => assert_eq!((l, c), (line, column), "{text:?}"),
                other => panic!("{text:?}: {other:?}"),
            }
        }
        let e = Samples::from_csv("0,0\n1,x\n", None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 2, column 3 of the command file: `x` is not a number (in `1,x`)"
        );
    }

    #[test]
    fn a_byte_order_mark_is_not_a_header() {
        // With the BOM taken for a header the first row would be lost.
        let plain = Samples::from_csv("0,0\n0.5,1\n1,1\n", None).unwrap();
        let bom = Samples::from_csv("\u{feff}0,0\n0.5,1\n1,1\n", None).unwrap();
        assert_eq!(bom, plain);
        assert_eq!(bom.values, vec![0.0, 1.0, 1.0]);
        let header = Samples::from_csv("\u{feff}time,position\n0,0\n0.5,1\n", None).unwrap();
        assert_eq!(header.values, vec![0.0, 1.0]);
    }
}
