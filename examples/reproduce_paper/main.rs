//! Regenerates docs/paper-reproduction.md and docs/figures/*.svg: every
//! result of Singhose, Porter & Singer, *Vibration Reduction Using Multi-Hump
//! Extra-Insensitive Input Shapers*, recomputed by this crate.
//!
//! `cargo run --release --example reproduce_paper`

#[allow(dead_code)] // some fields are for tests/paper.rs
mod numbers;

use std::fmt::Write;
use std::path::{Path, PathBuf};

use inshape::__bench::plot::{PlotShaper, SensitivityMarks, SensitivityRange};
use inshape::plot::{self, Figure, LegendPosition, Series};
use inshape::shaper::Shaper;

use numbers::*;

fn docs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("docs")
}

fn save(name: &str, figure: &Figure) -> Result<String> {
    let dir = docs().join("figures");
    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join(name), plot::render_svg(figure)?)?;
    Ok(format!("figures/{name}"))
}

fn impulses_table(out: &mut String, shaper: &Shaper) {
    out.push_str("| i | t_i [T] | A_i |\n|---|---|---|\n");
    for (i, imp) in shaper.impulses().iter().enumerate() {
        let _ = writeln!(
            out,
            "| {} | {:.6} | {:.6} |",
            i + 1,
            imp.time,
            imp.amplitude
        );
    }
}

fn sensitivity(name: &str, title: &str, shapers: &[(&str, Shaper)]) -> Result<String> {
    let curves: Vec<PlotShaper> = shapers
        .iter()
        .map(|(n, s)| PlotShaper::new(*n, s.clone(), 0.0))
        .collect();
    let marks = SensitivityMarks {
        limit: Some(LIMIT),
        ..Default::default()
    };
    let range = SensitivityRange {
        ratio: Some((0.0, 2.0)),
        vibration_max: Some(1.0),
        ..Default::default()
    };
    let mut fig = inshape::__bench::plot::sensitivity_figure(&curves, &marks, &range);
    fig.title = title.into();
    save(name, &fig)
}

fn section_closed_forms(out: &mut String) -> Result<()> {
    out.push_str("## Closed forms: eqs. 3, 16 and 29 at V = 5 %\n\n");
    out.push_str("Times in periods T of the model frequency. `Δ Chebyshev` is the largest amplitude difference to the (n + 2)-tap Dolph-Chebyshev window of `families::multi_hump_ei` (docs/mathematics.md); the humps and zeros are measured on the sensitivity curve (eq. 1) between 0.3 and 1.7 times the model frequency.\n\n");
    for c in closed_forms()? {
        let _ = writeln!(
            out,
            "**{} ({})**, Δ Chebyshev = {:.1e}\n",
            c.name, c.equation, c.chebyshev_difference
        );
        impulses_table(out, &c.shaper);
        let humps: Vec<String> = c
            .humps
            .iter()
            .map(|(r, v)| format!("{r:.4} ({:.4} %)", 100.0 * v))
            .collect();
        let zeros: Vec<String> = c
            .zeros
            .iter()
            .map(|(r, v)| format!("{r:.4} ({v:.0e})"))
            .collect();
        let _ = writeln!(
            out,
            "\nhumps at {}; zeros at {}.\n",
            humps.join(", "),
            zeros.join(", ")
        );
    }
    Ok(())
}

fn section_insensitivity(out: &mut String) -> Result<()> {
    out.push_str("## Insensitivity I(5 %)\n\nWidth of the contiguous band of normalised frequency around the model frequency where V <= 5 % (+1e-9), undamped.\n\n");
    out.push_str("| shaper | impulses | duration [T] | I(5 %) from | to | width | width / duration |\n|---|---|---|---|---|---|---|\n");
    let table = insensitivity_table()?;
    for r in &table {
        let _ = writeln!(
            out,
            "| {} | {} | {:.2} | {:.4} | {:.4} | {:.4} | {:.3} |",
            r.name,
            r.impulses,
            r.duration,
            r.low,
            r.high,
            r.width,
            if r.duration > 0.0 {
                r.width / r.duration
            } else {
                f64::NAN
            }
        );
    }
    let width = |n: &str| {
        table
            .iter()
            .find(|r| r.name == n)
            .map_or(f64::NAN, |r| r.width)
    };
    let _ = writeln!(
        out,
        "\nAt equal duration the EI shapers are the more insensitive (figures 2, 3, 5): EI {:.4} against ZVD {:.4} (one period), two-hump EI {:.4} against ZVDD {:.4} (1.5 periods), three-hump EI {:.4} against ZVDDD {:.4} (two periods).\n",
        width("EI"), width("ZVD"), width("two-hump EI"), width("ZVDD"), width("three-hump EI"), width("ZVDDD")
    );
    Ok(())
}

fn section_curves(out: &mut String) -> Result<()> {
    let s = undamped()?;
    let get = |n: &str| {
        s.iter()
            .find(|(m, _)| *m == n)
            .map(|(_, s)| s.clone())
            .ok_or("shaper")
    };
    let f2 = sensitivity(
        "fig2-sensitivity.svg",
        "Figure 2: ZV, ZVD and EI (V = 5 %), undamped",
        &[("ZV", get("ZV")?), ("ZVD", get("ZVD")?), ("EI", get("EI")?)],
    )?;
    let f3 = sensitivity(
        "fig3-sensitivity.svg",
        "Figure 3: ZVDD and two-hump EI (V = 5 %), undamped",
        &[("ZVDD", get("ZVDD")?), ("two-hump EI", get("two-hump EI")?)],
    )?;
    let f5 = sensitivity(
        "fig5-sensitivity.svg",
        "Figure 5: ZVDDD and three-hump EI (V = 5 %), undamped",
        &[
            ("ZVDDD", get("ZVDDD")?),
            ("three-hump EI", get("three-hump EI")?),
        ],
    )?;
    let _ = writeln!(out, "## Figures 2, 3 and 5: sensitivity curves\n\n![Figure 2]({f2})\n\n![Figure 3]({f3})\n\n![Figure 5]({f5})\n");
    Ok(())
}

fn section_vectors(out: &mut String) -> Result<()> {
    let v = vector_diagram()?;
    let shaper = PlotShaper::new("two-hump EI", v.shaper.clone(), 0.0);
    let a = save(
        "fig4-vectors-model.svg",
        &inshape::__bench::plot::vector_figure(&shaper, 1.0),
    )?;
    let b = save(
        "fig4-vectors-hump.svg",
        &inshape::__bench::plot::vector_figure(&shaper, v.hump_ratio),
    )?;
    let rotations: Vec<String> = v.rotations.iter().map(|r| format!("{r:.1}°")).collect();
    let _ = writeln!(
        out,
        "## Figure 4: vector diagram of the two-hump EI\n\nAt the model frequency the impulses point at 0°, 180°, 360°, 540° and the resultant is {:.1e} (eq. 17: zero vibration). At the upper hump, ratio {:.4}, each vector turns by φ_i = Δω t_i = {} and the resultant has length {:.6} = V (eq. 21 with the sign correction in docs/mathematics.md).\n\n![Figure 4, model frequency]({a})\n\n![Figure 4, at the hump]({b})\n",
        v.resultant_model, v.hump_ratio, rotations.join(", "), v.resultant_hump
    );
    Ok(())
}

fn section_splane(out: &mut String) -> Result<()> {
    let zeros = splane_zeros()?;
    out.push_str("## Figure 6: zeros in the s-plane\n\nZeros of `Σ A_i exp(-s t_i)` with |s| between 0.3 and 1.7 times the model frequency (normalised by it), found by Newton's method from a grid of starts (`sensitivity::shaper_zeros`, crate-private); the exact shapers are the solutions of the damped constraints.\n\n| shaper | ζ | zeros s / ω_m (damping of the zero) |\n|---|---|---|\n");
    for z in &zeros {
        let list: Vec<String> = z
            .zeros
            .iter()
            .map(|(re, im, d)| {
                format!(
                    "{re:.4} + {im:.4}i ({:.3})",
                    if d.abs() < 5e-4 { 0.0 } else { *d }
                )
            })
            .collect();
        let _ = writeln!(out, "| {} | {} | {} |", z.name, z.zeta, list.join("; "));
    }
    let damped: Vec<PlotShaper> = zeros
        .iter()
        .filter(|z| z.zeta > 0.0)
        .map(|z| {
            PlotShaper::new(
                format!("{}, ζ = {}", z.name, z.zeta),
                z.shaper.clone(),
                z.zeta,
            )
        })
        .collect();
    let mut fig = inshape::__bench::plot::splane_figure(&damped, &[0.1], (0.3, 1.7), None);
    fig.title = "Figure 6: zeros of the two- and three-hump EI (ζ = 0.1)".into();
    let f = save("fig6-splane.svg", &fig)?;
    for z in zeros.iter().filter(|z| z.zeta > 0.0) {
        let on_line = z
            .zeros
            .iter()
            .filter(|p| (p.2 - z.zeta).abs() < 1e-6)
            .count();
        let on_pole = z
            .zeros
            .iter()
            .any(|p| ((p.0 + z.zeta).hypot(p.1 - (1.0 - z.zeta * z.zeta).sqrt())) < 1e-6);
        let _ = writeln!(
            out,
            "\nThe {} at ζ = {} has {on_line} zeros on the line of constant damping through the pole, {} on the pole.",
            z.name, z.zeta, if on_pole { "one" } else { "none" }
        );
    }
    let _ = writeln!(out, "\n![Figure 6]({f})\n");
    Ok(())
}

fn section_simulation(out: &mut String) -> Result<()> {
    let cases = figures_7_and_8()?;
    out.push_str("## Figures 7 and 8: the mass-spring simulation\n\n`m x'' = k (u - x)`, m = 1, unit step, shapers designed for 1/(2π) Hz (k = 1), k from 1 in steps of 0.1. Residual: amplitude of the vibration left when the shaped step ends (equal to V(√k) of eq. 1 here, the plant being undamped). Envelope: max minus min of x over all runs after the shaper ends (docs/cli.md), from the exact free response.\n\n");
    let labels = ["7a", "7b", "8a", "8b"];
    let mut widths = Vec::new();
    for (case, label) in cases.iter().zip(labels) {
        let k_max = case.sweep.runs.last().map_or(0.0, |r| r.stiffness);
        let fig = plot::sweep_figure(
            &case.sweep,
            format!("Figure {label}: {}, 1 <= k <= {k_max}", case.name),
            "time  t  [s]",
        );
        let f = save(&format!("fig{label}-responses.svg"), &fig)?;
        let rows: Vec<String> = case
            .sweep
            .runs
            .iter()
            .map(|r| format!("{:.1}: {:.4}", r.stiffness, r.response.residual()))
            .collect();
        let _ = writeln!(
            out,
            "**Figure {label}, {}** (k up to {k_max}): envelope width **{:.4}** (exact shaping; {:.4} with the step sampled at 1000 samples per period and shaped by `Shaper::apply`). Residual per k: {}.\n\n![Figure {label}]({f})\n",
            case.name, case.sweep.envelope.width(), case.sampled_width, rows.join(", ")
        );
        widths.push(case.sweep.envelope.width());
    }
    let _ = writeln!(
        out,
        "| | paper | reproduced |\n|---|---|---|\n| ZVDD envelope, k in [1, 1.8] | 0.267 | {:.4} |\n| two-hump EI envelope | 0.10 | {:.4} |\n| ratio | about 2.7 | {:.3} |\n| ZVDDD envelope, k in [1, 2.1] | — | {:.4} |\n| three-hump EI envelope | — | {:.4} |\n| ratio | 3.5 | {:.3} |\n",
        widths[0], widths[1], widths[0] / widths[1], widths[2], widths[3], widths[2] / widths[3]
    );
    let table = insensitivity_table()?;
    let edge = |n: &str| {
        table
            .iter()
            .find(|r| r.name == n)
            .map_or(f64::NAN, |r| r.high)
    };
    let hump = vector_diagram()?.hump_ratio;
    let _ = writeln!(
        out,
        "The EI envelopes are at most 2 V = {:.2} because every run's frequency ratio √k lies inside the EI notch (I(5 %) reaches {:.4} and {:.4}, the largest √k are {:.4} and {:.4}); the two-hump EI's {:.4} is just below because no run sits exactly on its upper hump (ratio {hump:.4}; k = 1.4 gives {:.4}). The ZV-family envelopes are 2 |cos(π √k_max / 2)|^m with m = 3 and 4: {:.4} and {:.4}.\n",
        2.0 * LIMIT, edge("two-hump EI"), edge("three-hump EI"), 1.8f64.sqrt(), 2.1f64.sqrt(), widths[1], 1.4f64.sqrt(),
        2.0 * (std::f64::consts::PI * 1.8f64.sqrt() / 2.0).cos().abs().powi(3),
        2.0 * (std::f64::consts::PI * 2.1f64.sqrt() / 2.0).cos().abs().powi(4)
    );
    Ok(())
}

fn section_table1(out: &mut String) -> Result<()> {
    out.push_str("## Table 1 against the exact damped solutions\n\nThe exact shaper solves the damped constraints (docs/mathematics.md) by continuation from the closed form; Table 1 is evaluated with the cubic term in ζ³ (the seed prints ζ²). Differences use the printed (unnormalised) amplitudes; `fit max V` is the largest V of the fit normalised to unit sum (what `--fit paper` returns) between the exact design's outermost zeros, `fit V(1)` its vibration at the model frequency.\n\n");
    for (humps, max) in [(2u32, 0.3), (3u32, 0.2)] {
        let rows = table1(humps, &grid(0.0, max, 0.05))?;
        let _ = writeln!(out, "**{}-hump EI**\n\n| ζ | max ΔA | max Δt [T] | ΣA of fit | fit max V | fit V(1) |\n|---|---|---|---|---|---|", if humps == 2 { "Two" } else { "Three" });
        for r in &rows {
            let _ = writeln!(
                out,
                "| {:.2} | {:.5} | {:.5} | {:.5} | {:.4} % | {:.4} % |",
                r.zeta,
                r.amplitude_difference,
                r.time_difference,
                r.fit_sum,
                100.0 * r.fit_max,
                100.0 * r.fit_at_model
            );
        }
        let fine = table1(humps, &grid(0.0, max, 0.01))?;
        let (a, za) = worst(&fine, |r| r.amplitude_difference);
        let (t, zt) = worst(&fine, |r| r.time_difference);
        let (h, zh) = worst(&fine, |r| r.fit_max);
        let _ = writeln!(out, "\nOver ζ = 0 to {max} in steps of 0.01: largest amplitude difference {a:.5} (ζ = {za:.2}), largest time difference {t:.5} T (ζ = {zt:.2}), highest hump of the fit {:.3} % (ζ = {zh:.2}).\n", 100.0 * h);
    }
    let fit0 = inshape::__bench::families::PaperFit::table1(2, 0.0)?;
    let a = fit0.raw.amplitudes();
    let exact0 = inshape::__bench::families::two_hump_ei(LIMIT)?.amplitudes();
    let _ = writeln!(
        out,
        "The printed two-hump amplitudes sum to {:.5} at ζ = 0 (M0 column {:.5}, {:.5}, {:.5}, {:.5} against eq. 16's {:.6}, {:.6}, {:.6}, {:.6}). A3's M0 is {:.5} above eq. 16's A3; with M0 = {:.5} instead the sum would be 1, and that is also what a cubic refit of the exact solutions gives for it (`inshape sweep --builtin ei2 --damping 0:0.3:0.01 --fit 3`, docs/cli.md): the printed {:.5} looks like a slip.\n",
        fit0.raw_sum, a[0], a[1], a[2], a[3], exact0[0], exact0[1], exact0[2], exact0[3], a[2] - exact0[2], a[2] - (fit0.raw_sum - 1.0), a[2]
    );
    out.push_str("The two-hump fit stays within about a thousandth of the exact solution in amplitude and a few thousandths of a period in time, yet a thousandth in amplitude is enough to lift a hump visibly above 5 % (most at ζ = 0, where the exact shaper is eq. 16). The three-hump fit's amplitudes are as close, but its times drift from the exact solution as the damping grows and its humps rise further above 5 %: the fit is not the exact damped three-hump EI (docs/mathematics.md). `inshape design --builtin ei3 --fit paper` fails its certificate for that reason; the exact `--builtin ei3` meets it.\n\n");
    Ok(())
}

fn section_mace(out: &mut String) -> Result<()> {
    let m = mace()?;
    let db = |x: f64| 20.0 * x.log10();
    let mut fig = Figure::new(
        "Figure 9 (stand-in): frequency response with and without the two-hump EI",
        "frequency  f  [Hz]",
        "magnitude  |G|  [dB]",
    );
    fig.series.push(Series::new(
        "unshaped",
        m.response.iter().map(|p| (p.0, db(p.1))).collect(),
    ));
    fig.series.push(Series::new(
        format!("two-hump EI for {MACE_DESIGN_HZ} Hz"),
        m.response
            .iter()
            .map(|p| (p.0, db(p.2.max(1e-6))))
            .collect(),
    ));
    fig.legend = LegendPosition::UpperRight;
    fig.y_range = Some((-80.0, 40.0));
    let f = save("fig9-frequency-response.svg", &fig)?;
    let _ = writeln!(out, "## Figure 9: a structure standing in for MACE\n\nThe MACE model is not public; the stand-in has two lightly damped modes near 2 Hz and a third higher, `G(s) = Σ g_j ω_j² / (s² + 2 ζ_j ω_j s + ω_j²)`, and a two-hump EI designed for {MACE_DESIGN_HZ} Hz and ζ = 0.02 ({} impulses, {:.4} s).\n\n| mode [Hz] | ζ | gain | V of the shaper there | simulated step residual, shaped / unshaped |\n|---|---|---|---|---|", m.shaper.len(), m.shaper.duration());
    for ((f, v, r), (_, z, g)) in m.modes.iter().zip(MACE_MODES) {
        let _ = writeln!(
            out,
            "| {f} | {z} | {g} | {:.4} % | {:.4} % |",
            100.0 * v,
            100.0 * r
        );
    }
    let notch = inshape::sensitivity::Curve::new(
        &m.shaper,
        2.0 * std::f64::consts::PI * MACE_DESIGN_HZ,
        0.02,
    )
    .insensitivity(LIMIT);
    let _ = writeln!(
        out,
        "\nThe simulated residual of each mode equals V of eq. 1 there. The two modes near 2 Hz lie inside the two-hump notch, where V <= 5 % from {:.3} to {:.3} Hz, the trough of the shaped response:\n\n![Figure 9]({f})\n",
        notch.low * MACE_DESIGN_HZ, notch.high * MACE_DESIGN_HZ
    );
    Ok(())
}

fn main() -> Result<()> {
    let mut out = String::from("# Reproduction of the paper\n\nSinghose, Porter & Singer, *Vibration Reduction Using Multi-Hump Extra-Insensitive Input Shapers*, recomputed by this crate. Generated by `cargo run --release --example reproduce_paper`: every number below is computed, and tests/paper.rs checks the key ones against the paper. Figures are in docs/figures/.\n\n");
    section_closed_forms(&mut out)?;
    section_insensitivity(&mut out)?;
    section_curves(&mut out)?;
    section_vectors(&mut out)?;
    section_splane(&mut out)?;
    section_simulation(&mut out)?;
    section_table1(&mut out)?;
    section_mace(&mut out)?;
    std::fs::write(docs().join("paper-reproduction.md"), &out)?;
    println!("wrote docs/paper-reproduction.md and docs/figures/");
    Ok(())
}
