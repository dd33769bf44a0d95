//! `csv`: `time,amplitude` rows, and sweep rows.

use super::row_shaper;

use crate::shaper::Shaper;
use crate::sweep::{Fit, Sweep};
use std::fmt::Write;

/// `time,amplitude` and one row per impulse, full precision.
pub fn csv(shaper: &Shaper) -> String {
    let mut out = String::from("time,amplitude\n");
    for i in shaper.impulses() {
        let _ = writeln!(out, "{:?},{:?}", i.time, i.amplitude);
    }
    out
}

/// Sweeps as CSV: `limit,damping,t1..tn,A1..An,passed`.
pub fn sweep_csv(sweeps: &[(Sweep, Option<Fit>)], frequency: Option<f64>) -> String {
    let mut out = String::new();
    let n = sweeps
        .first()
        .and_then(|(s, _)| s.rows.first())
        .map_or(0, |r| r.shaper.len());
    let mut head = String::from("limit,damping");
    for i in 1..=n {
        let _ = write!(head, ",t{i}");
    }
    for i in 1..=n {
        let _ = write!(head, ",A{i}");
    }
    let _ = writeln!(out, "{head},passed");
    for (s, _) in sweeps {
        for r in &s.rows {
            let sh = row_shaper(r, frequency);
            let mut line = match s.limit {
                Some(v) => format!("{v:?},{:?}", r.damping),
                None => format!(",{:?}", r.damping),
            };
            for v in sh.times().into_iter().chain(sh.amplitudes()) {
                let _ = write!(line, ",{v:?}");
            }
            let _ = writeln!(out, "{line},{}", r.certificate.passed);
        }
    }
    out
}
