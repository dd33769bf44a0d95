//! `table`: the human-readable design, certificate, sweep and fit tables.

use super::row_shaper;
use super::time_unit;

use crate::certify::Certificate;
use crate::sensitivity::LIMIT_SLACK;
use crate::sweep::{Fit, Sweep};
use crate::Design;
use std::fmt::Write;

/// A table of impulses with the certificate.
pub(crate) fn table(design: &Design) -> String {
    let mut out = String::new();
    let period = 1.0 / design.frequency;
    let _ = writeln!(
        out,
        "{}  ({} Hz, damping {})",
        super::one_line(&design.name),
        design.frequency,
        design.damping
    );
    let _ = writeln!(
        out,
        "{:>4}  {:>18}  {:>12}  {:>18}",
        "#", "time [s]", "time [T]", "amplitude"
    );
    for (i, imp) in design.shaper.impulses().iter().enumerate() {
        let _ = writeln!(
            out,
            "{:>4}  {:>18.12}  {:>12.8}  {:>18.15}",
            i + 1,
            imp.time,
            imp.time / period,
            imp.amplitude
        );
    }
    let _ = writeln!(out, "method {}", design.method.as_str());
    if let Some(r) = &design.report {
        let _ = writeln!(out, "solver: {}", r.summary());
    }
    out.push_str(&certificate_table(&design.certificate, design.frequency));
    out
}

/// Several certificates as text: the certificate table for one; for more,
/// each under a `== NAME` line (the shaper's file), blank lines between.
pub fn certificates_table(certificates: &[(String, Certificate)], frequency: f64) -> String {
    match certificates {
        [(_, one)] => certificate_table(one, frequency),
        many => many
            .iter()
            .map(|(name, c)| format!("== {name}\n{}", certificate_table(c, frequency)))
            .collect::<Vec<_>>()
            .join("\n"),
    }
}

/// The certificate as text; `frequency` (Hz) gives the duration in seconds.
pub(crate) fn certificate_table(c: &Certificate, frequency: f64) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "certificate: {}",
        if c.passed { "PASSED" } else { "FAILED" }
    );
    let _ = writeln!(
        out,
        "  duration      {:.9} s = {:.6} periods",
        c.duration_periods / frequency,
        c.duration_periods
    );
    // Hz only where every feature is a ratio to the reference mode.
    let hz = |ratio: f64| {
        if c.curve.len() <= 1 {
            format!(" ({:.4} Hz)", ratio * frequency)
        } else {
            String::new()
        }
    };
    for (k, h) in c.humps.iter().enumerate() {
        let _ = writeln!(
            out,
            "  hump {:<2}      ratio {:.6}{}: V = {:.9}",
            k + 1,
            h.ratio,
            hz(h.ratio),
            h.value
        );
    }
    for (k, z) in c.zeros.iter().enumerate() {
        let _ = writeln!(
            out,
            "  zero {:<2}      ratio {:.6}{}: V = {:.3e}",
            k + 1,
            z.ratio,
            hz(z.ratio),
            z.value
        );
    }
    for (k, d) in c.dips.iter().enumerate() {
        let _ = writeln!(
            out,
            "  dip {:<2}       ratio {:.6}{}: V = {:.3e} (a local minimum, not a zero)",
            k + 1,
            d.ratio,
            hz(d.ratio),
            d.value
        );
    }
    for r in &c.curve {
        let _ = writeln!(
            out,
            "  curve region  ratio {:.6} to {:.6}: worst V = {:.9} at {:.6} (limit {}, margin {:.3e})",
            r.region[0],
            r.region[1],
            r.worst_value,
            r.worst_ratio,
            r.limit,
            r.limit - r.worst_value
        );
    }
    for p in &c.pinned {
        let _ = writeln!(
            out,
            "  pinned        |d^{}Q/dw^{}| at ratio {:.6}, damping {}: {:.3e}",
            p.order, p.order, p.ratio, p.damping, p.value
        );
    }
    for b in &c.bands {
        let _ = writeln!(
            out,
            "  band          ratio {} to {}: worst V = {:.9} at {:.6} (damping {}), limit {}, margin {:.3e}",
            b.ratio[0], b.ratio[1], b.worst_value, b.worst_ratio, b.worst_damping, b.limit, b.margin
        );
    }
    for r in &c.rules {
        let _ = writeln!(
            out,
            "  {:<13} {}: {}",
            r.rule,
            r.requirement,
            if r.passed { "met" } else { "VIOLATED" }
        );
    }
    let i = &c.insensitivity;
    let _ = writeln!(
        out,
        "  insensitivity I({}) = {:.6} (ratio {:.6} to {:.6})",
        i.limit, i.width, i.low, i.high
    );
    if !c.passed {
        let _ = writeln!(out, "  max excess    {:.6e}", c.max_excess);
    }
    for f in &c.failures {
        let _ = writeln!(out, "  FAIL: {f}");
    }
    out
}

/// Sweeps as tables, with each fit in Table 1's layout.
pub(crate) fn sweep_table(sweeps: &[(Sweep, Option<Fit>)], frequency: Option<f64>) -> String {
    let mut out = String::new();
    for (s, fit) in sweeps {
        let _ = match s.limit {
            Some(v) => writeln!(out, "{} at V = {v}", s.family),
            None => writeln!(out, "{}", s.family),
        };
        let n = s.rows.first().map_or(0, |r| r.shaper.len());
        let unit = time_unit(frequency);
        let mut head = format!("{:>8}", "damping");
        for i in 1..=n {
            let _ = write!(head, "  {:>12}", format!("t{i} [{unit}]"));
        }
        for i in 1..=n {
            let _ = write!(head, "  {:>10}", format!("A{i}"));
        }
        let _ = writeln!(out, "{head}  certificate");
        for r in &s.rows {
            let sh = row_shaper(r, frequency);
            let mut line = format!("{:>8.4}", r.damping);
            for t in sh.times() {
                let _ = write!(line, "  {t:>12.8}");
            }
            for a in sh.amplitudes() {
                let _ = write!(line, "  {a:>10.7}");
            }
            let status = if r.certificate.passed {
                "passed".to_string()
            } else {
                format!("FAILED (excess {:.2e})", r.certificate.max_excess)
            };
            let _ = writeln!(out, "{line}  {status}");
        }
        if let Some(reason) = &s.stopped {
            let _ = writeln!(
                out,
                "STOPPED {reason}; the rows above end before the requested damping range"
            );
        }
        if let Some(f) = fit {
            out.push_str(&fit_table(f));
        }
        out.push('\n');
    }
    out
}

/// A fit in Table 1's layout: one row per time and amplitude, columns M0..Md.
pub(super) fn fit_table(f: &Fit) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "fit of degree {}: t_i = (M0 + M1 z + ...) T, A_i = M0 + M1 z + ... (T = undamped period)",
        f.degree
    );
    let mut head = format!("{:>6}", "");
    for k in 0..=f.degree {
        let _ = write!(head, "  {:>12}", format!("M{k}"));
    }
    let _ = writeln!(out, "{head}");
    let rows = f
        .coefficients
        .times
        .iter()
        .enumerate()
        .map(|(i, c)| (format!("t{}", i + 2), c))
        .chain(
            f.coefficients
                .amplitudes
                .iter()
                .enumerate()
                .map(|(i, c)| (format!("A{}", i + 1), c)),
        );
    for (name, c) in rows {
        let mut line = format!("{name:>6}");
        for m in c {
            let _ = write!(line, "  {m:>12.6}");
        }
        let _ = writeln!(out, "{line}");
    }
    let _ = writeln!(
        out,
        "max fit error (rows and midpoints): amplitude {:.3e}, time {:.3e} T",
        f.max_amplitude_error, f.max_time_error
    );
    if let Some(e) = f.max_hump_excess {
        let _ = writeln!(
            out,
            "max hump excess of the fitted shapers: {e:+.3e} ({})",
            if e > LIMIT_SLACK {
                "above the limit"
            } else {
                "within the limit"
            }
        );
    }
    out
}
