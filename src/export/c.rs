//! `c`: a C header with the impulse arrays, and a sweep's fit tables.

use super::provenance;
use super::row_shaper;

use crate::certify::Certificate;
use crate::sampled::Quantised;
use crate::shaper::Shaper;
use crate::sweep::{Fit, Sweep};
use crate::Design;
use std::fmt::Write;

/// A C identifier from a display name: lower case, `_` for anything else.
pub(super) fn identifier(name: &str) -> String {
    let mut id = String::from("inshape");
    for c in name.chars() {
        let c = c.to_ascii_lowercase();
        if c.is_ascii_alphanumeric() {
            id.push(c);
        } else if !id.ends_with('_') {
            id.push('_');
        }
        if id.len() >= 48 {
            break;
        }
    }
    while id.ends_with('_') {
        id.pop();
    }
    // "inshape" alone is fine; otherwise make sure the separator is there.
    if id.len() > 7 && !id[7..].starts_with('_') {
        id.insert(7, '_');
    }
    id
}

/// A C string literal body: printable ASCII, with quotes and backslashes escaped.
pub(super) fn c_string(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            '"' => "\\\"".to_string(),
            '\\' => "\\\\".to_string(),
            c if c.is_ascii() && !c.is_ascii_control() => c.to_string(),
            _ => "?".to_string(),
        })
        .collect()
}

/// A C comment body: no `*/`, ASCII only.
pub(super) fn c_comment(s: &str) -> String {
    c_string(s).replace("*/", "* /")
}

/// A self-contained C header: impulse times (seconds) and amplitudes as
/// `static const double` arrays, with the frequency, damping, duration,
/// impulse count and certificate status as macros. Identifiers are derived
/// from the design's name, so several headers can be included together.
pub(crate) fn c_header(design: &Design) -> String {
    let id = identifier(&design.name);
    let up = id.to_ascii_uppercase();
    let list = |v: Vec<f64>| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = String::new();
    let _ = writeln!(out, "/* {} */", c_comment(&provenance(design)));
    let _ = writeln!(
        out,
        "/* Convolve a command with the impulses: y(t) = sum_i amplitudes[i] * x(t - times_s[i]). */"
    );
    let _ = writeln!(out, "#ifndef {up}_H");
    let _ = writeln!(out, "#define {up}_H");
    let _ = writeln!(out);
    let _ = writeln!(out, "#define {up}_IMPULSES {}", design.shaper.len());
    let _ = writeln!(out, "#define {up}_FREQUENCY_HZ {:?}", design.frequency);
    let _ = writeln!(out, "#define {up}_DAMPING {:?}", design.damping);
    let _ = writeln!(
        out,
        "#define {up}_DURATION_S {:?}",
        design.shaper.duration()
    );
    let _ = writeln!(
        out,
        "#define {up}_CERTIFIED {}",
        u8::from(design.certificate.passed)
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "static const char {id}_name[] = \"{}\";",
        c_string(&design.name)
    );
    let _ = writeln!(
        out,
        "static const double {id}_times_s[{up}_IMPULSES] = {{ {} }};",
        list(design.shaper.times())
    );
    let _ = writeln!(
        out,
        "static const double {id}_amplitudes[{up}_IMPULSES] = {{ {} }};",
        list(design.shaper.amplitudes())
    );
    let _ = writeln!(out);
    let _ = writeln!(out, "#endif /* {up}_H */");
    out
}

/// The C header of a design made on a sample grid, with its quantisation:
/// everything the `c` format writes, plus the sample rate, the integer sample
/// delays, the coefficients as `float`, Q15 (`int16_t`) and Q31 (`int32_t`),
/// and for each fixed-point format its gain at rest, saturation count and
/// the certificate of the quantised shaper (passed, worst V per band).
pub fn c_header_sampled(design: &Design, q: &Quantised) -> String {
    let id = identifier(&design.name);
    let up = id.to_ascii_uppercase();
    let join = |v: Vec<String>| v.join(", ");
    let mut out = String::new();
    let _ = writeln!(out, "/* {} */", c_comment(&provenance(design)));
    let _ = writeln!(
        out,
        "/* On a {} Hz sample grid: y[n] = sum_i coefficient[i] * x[n - delay_samples[i]]; Q15/Q31 values are round(a * 2^15), round(a * 2^31), saturated. */",
        q.sample_rate
    );
    for note in &design.notes {
        let _ = writeln!(out, "/* {} */", c_comment(note));
    }
    for (name, fp) in [
        ("Q15", (&q.q15.certificate, q.q15.gain, q.q15.saturated)),
        ("Q31", (&q.q31.certificate, q.q31.gain, q.q31.saturated)),
    ] {
        let _ = writeln!(
            out,
            "/* {} */",
            c_comment(&quantisation_effect(name, design, fp.0, fp.1, fp.2))
        );
    }
    let _ = writeln!(out, "#ifndef {up}_H");
    let _ = writeln!(out, "#define {up}_H");
    let _ = writeln!(out);
    let _ = writeln!(out, "#include <stdint.h>");
    let _ = writeln!(out);
    let _ = writeln!(out, "#define {up}_IMPULSES {}", design.shaper.len());
    let _ = writeln!(out, "#define {up}_FREQUENCY_HZ {:?}", design.frequency);
    let _ = writeln!(out, "#define {up}_DAMPING {:?}", design.damping);
    let _ = writeln!(out, "#define {up}_SAMPLE_RATE_HZ {:?}", q.sample_rate);
    let _ = writeln!(
        out,
        "#define {up}_DURATION_SAMPLES {}",
        q.delays.last().copied().unwrap_or(0)
    );
    let _ = writeln!(
        out,
        "#define {up}_CERTIFIED {}",
        u8::from(design.certificate.passed)
    );
    let _ = writeln!(
        out,
        "#define {up}_Q15_CERTIFIED {}",
        u8::from(q.q15.certificate.passed)
    );
    let _ = writeln!(
        out,
        "#define {up}_Q31_CERTIFIED {}",
        u8::from(q.q31.certificate.passed)
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "static const char {id}_name[] = \"{}\";",
        c_string(&design.name)
    );
    let _ = writeln!(
        out,
        "static const uint32_t {id}_delay_samples[{up}_IMPULSES] = {{ {} }};",
        join(q.delays.iter().map(|d| format!("{d}u")).collect())
    );
    let _ = writeln!(
        out,
        "static const double {id}_amplitudes[{up}_IMPULSES] = {{ {} }};",
        join(q.amplitudes.iter().map(|a| format!("{a:?}")).collect())
    );
    let _ = writeln!(
        out,
        "static const float {id}_amplitudes_f32[{up}_IMPULSES] = {{ {} }};",
        join(
            q.amplitudes
                .iter()
                .map(|&a| format!("{:?}f", a as f32))
                .collect()
        )
    );
    let _ = writeln!(
        out,
        "static const int16_t {id}_q15[{up}_IMPULSES] = {{ {} }};",
        join(q.q15.coefficients.iter().map(|c| c.to_string()).collect())
    );
    // INT32_MIN has no literal of its own in C.
    let _ = writeln!(
        out,
        "static const int32_t {id}_q31[{up}_IMPULSES] = {{ {} }};",
        join(
            q.q31
                .coefficients
                .iter()
                .map(|&c| if c == i32::MIN {
                    "INT32_MIN".to_string()
                } else {
                    format!("{c}L")
                })
                .collect()
        )
    );
    let _ = writeln!(out);
    let _ = writeln!(out, "#endif /* {up}_H */");
    out
}

/// One sentence on what a fixed-point rendering does to the certificate.
pub fn quantisation_effect(
    format: &str,
    design: &Design,
    certificate: &Certificate,
    gain: f64,
    saturated: usize,
) -> String {
    let worst = |c: &Certificate| {
        c.bands
            .iter()
            .map(|b| format!("worst V {:.6} (limit {})", b.worst_value, b.limit))
            .chain(
                c.curve
                    .iter()
                    .map(|r| format!("worst V {:.6} (limit {})", r.worst_value, r.limit)),
            )
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "{format}: certificate {} ({}, was {} unquantised; max excess {:.3e}); gain at rest {gain:.9}{}{}",
        if certificate.passed { "PASSED" } else { "FAILED" },
        worst(certificate),
        worst(&design.certificate),
        certificate.max_excess,
        if saturated > 0 {
            format!("; {saturated} coefficient(s) saturated")
        } else {
            String::new()
        },
        if certificate.passed {
            String::new()
        } else {
            // What fails, since a rule (e.g. unity partial sums after
            // saturation) can fail with every V below its limit.
            format!("; fails: {}", certificate.failures.join("; ").replace("*/", "* /"))
        }
    )
}

/// Sweeps as a C header: the damping grid, the impulse tables and, for each
/// fit, its coefficients (ascending powers of zeta, times in periods) with
/// the measured errors as macros.
pub(crate) fn sweep_c(sweeps: &[(Sweep, Option<Fit>)], frequency: Option<f64>) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "/* inshape {}: shaper sweep; times in {}. */",
        env!("CARGO_PKG_VERSION"),
        if frequency.is_some() {
            "seconds"
        } else {
            "periods of the undamped mode"
        }
    );
    let _ = writeln!(out, "#ifndef INSHAPE_SWEEP_H\n#define INSHAPE_SWEEP_H\n");
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (s, fit) in sweeps {
        let name = match s.limit {
            Some(v) => format!("{} V {v}", s.family),
            None => s.family.clone(),
        };
        let id = identifier(&name);
        let up = id.to_ascii_uppercase();
        let n = s.rows.first().map_or(0, |r| r.shaper.len());
        let _ = writeln!(out, "#define {up}_ROWS {}", s.rows.len());
        let _ = writeln!(out, "#define {up}_IMPULSES {n}");
        if let Some(v) = s.limit {
            let _ = writeln!(out, "#define {up}_LIMIT {v:?}");
        }
        // 0: the sweep stopped before the end of its damping range.
        if let Some(reason) = &s.stopped {
            let _ = writeln!(out, "/* STOPPED {} */", c_comment(reason));
        }
        let _ = writeln!(
            out,
            "#define {up}_COMPLETE {}",
            u8::from(s.stopped.is_none())
        );
        let z: Vec<f64> = s.rows.iter().map(|r| r.damping).collect();
        let _ = writeln!(
            out,
            "static const double {id}_damping[{up}_ROWS] = {{ {} }};",
            list(&z)
        );
        for (what, get) in [
            ("times", Shaper::times as fn(&Shaper) -> Vec<f64>),
            ("amplitudes", Shaper::amplitudes),
        ] {
            let _ = writeln!(
                out,
                "static const double {id}_{what}[{up}_ROWS][{up}_IMPULSES] = {{"
            );
            for r in &s.rows {
                let _ = writeln!(out, "    {{ {} }},", list(&get(&row_shaper(r, frequency))));
            }
            let _ = writeln!(out, "}};");
        }
        if let Some(f) = fit {
            let _ = writeln!(out, "/* fit: t_i = T * sum_k M_k zeta^k (i = 2..n), A_i = sum_k M_k zeta^k; normalise A by its sum. */");
            let _ = writeln!(out, "#define {up}_FIT_DEGREE {}", f.degree);
            let _ = writeln!(
                out,
                "#define {up}_FIT_MAX_AMPLITUDE_ERROR {:?}",
                f.max_amplitude_error
            );
            let _ = writeln!(
                out,
                "#define {up}_FIT_MAX_TIME_ERROR {:?}",
                f.max_time_error
            );
            if let Some(e) = f.max_hump_excess {
                let _ = writeln!(out, "#define {up}_FIT_MAX_HUMP_EXCESS {e:?}");
            }
            for (what, rows) in [
                ("times", &f.coefficients.times),
                ("amplitudes", &f.coefficients.amplitudes),
            ] {
                let _ = writeln!(
                    out,
                    "static const double {id}_fit_{what}[{}][{up}_FIT_DEGREE + 1] = {{",
                    rows.len()
                );
                for c in rows.iter() {
                    let _ = writeln!(out, "    {{ {} }},", list(c));
                }
                let _ = writeln!(out, "}};");
            }
        }
        out.push('\n');
    }
    let _ = writeln!(out, "#endif /* INSHAPE_SWEEP_H */");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_are_c_identifiers() {
        assert_eq!(
            identifier("Two-hump EI, V = 5 %"),
            "inshape_two_hump_ei_v_5"
        );
        assert_eq!(identifier("zvd"), "inshape_zvd");
        assert_eq!(identifier("***"), "inshape");
    }
}
