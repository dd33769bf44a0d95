//! `csv`: `time,amplitude` rows, and sweep rows.

use super::row_shaper;

use crate::shaper::Shaper;
use crate::sweep::{Fit, Sweep};
use std::fmt::Write;

/// `time,amplitude` and one row per impulse, full precision.
pub(crate) fn csv(shaper: &Shaper) -> String {
    let mut out = String::from("time,amplitude\n");
    for i in shaper.impulses() {
        let _ = writeln!(out, "{:?},{:?}", i.time, i.amplitude);
    }
    out
}

/// Sweeps as CSV: `limit,damping,t1..tn,A1..An,passed`.
pub(crate) fn sweep_csv(sweeps: &[(Sweep, Option<Fit>)], frequency: Option<f64>) -> String {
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
    // A stopped sweep says so after its rows (a comment line, as `#` lines
    // are skipped by CSV readers that take comments).
    for (s, _) in sweeps {
        if let Some(reason) = &s.stopped {
            let at = s.limit.map_or(String::new(), |v| format!(" at V = {v}"));
            let _ = writeln!(out, "# STOPPED{at} {}", reason.replace(['\n', '\r'], " "));
        }
    }
    out
}
