//! The vector diagram of the impulses at one frequency (figure 4).

use super::figure::Arrow;
use super::figure::Figure;
use super::figure::MarkerShape;
use super::figure::Markers;
use super::figure::Rgb;
use super::figure::PALETTE;
use super::sensitivity::short;
use super::sensitivity::PlotShaper;

use crate::sensitivity::Terms;
use num_complex::Complex64;
use std::f64::consts::PI;

/// The vector diagram of the impulses at `ratio` times the model frequency
/// (figure 4): impulse i is the vector `A_i exp(-zeta w (t_n - t_i))` at angle
/// `w_d t_i` (the terms of the scaled residual, so the resultant's length is
/// V). Parallel vectors are drawn side by side.
pub fn vector_figure(shaper: &PlotShaper, ratio: f64) -> Figure {
    let times = shaper.shaper.times();
    let amps = shaper.shaper.amplitudes();
    let terms = Terms::new(
        &times,
        shaper.shaper.duration(),
        2.0 * PI * ratio,
        shaper.damping,
    );
    let vectors: Vec<Complex64> = amps
        .iter()
        .enumerate()
        .map(|(i, &a)| a * terms.moment_d_amplitude(i, 0))
        .collect();
    let resultant = terms.moment(&amps, 0);
    let scale = vectors
        .iter()
        .map(|v| v.norm())
        .fold(0.0, f64::max)
        .max(1e-12);
    let offsets = side_by_side(&vectors, 0.08 * scale);
    let mut fig = Figure::new(
        format!(
            "Vector diagram of {} at {} \u{d7} model frequency",
            shaper.label,
            short(ratio)
        ),
        "cos component  [-]",
        "sin component  [-]",
    );
    fig.equal_aspect = true;
    fig.size = (720, 640);
    for (i, (v, off)) in vectors.iter().zip(&offsets).enumerate() {
        let from = (off.re, off.im);
        fig.arrows.push(Arrow {
            label: format!("A{} = {:.4}", i + 1, amps[i]),
            legend: if i == 0 {
                "impulse vectors".into()
            } else {
                String::new()
            },
            from,
            to: (from.0 + v.re, from.1 + v.im),
            color: PALETTE[0],
        });
    }
    fig.arrows.push(Arrow {
        label: String::new(),
        legend: String::new(),
        from: (0.0, 0.0),
        to: (resultant.re, resultant.im),
        color: Rgb::RED,
    });
    fig.markers.push(Markers {
        label: format!("resultant, V = {:.3e}", resultant.norm()),
        points: vec![(resultant.re, resultant.im)],
        shape: MarkerShape::Cross,
        color: Rgb::RED,
    });
    let r = 1.4 * scale;
    fig.x_range = Some((-r, r));
    fig.y_range = Some((-r, r));
    fig
}

/// Perpendicular offsets that spread vectors of (nearly) the same direction.
pub(super) fn side_by_side(vectors: &[Complex64], gap: f64) -> Vec<Complex64> {
    let angles: Vec<f64> = vectors.iter().map(|v| v.arg()).collect();
    let mut offsets = vec![Complex64::new(0.0, 0.0); vectors.len()];
    let mut done = vec![false; vectors.len()];
    for i in 0..vectors.len() {
        if done[i] {
            continue;
        }
        let group: Vec<usize> = (i..vectors.len())
            .filter(|&j| {
                let d = (angles[j] - angles[i]).rem_euclid(2.0 * PI);
                !done[j] && !(1e-3..=2.0 * PI - 1e-3).contains(&d)
            })
            .collect();
        let normal = Complex64::from_polar(1.0, angles[i] + PI / 2.0);
        let k = group.len() as f64;
        for (n, &j) in group.iter().enumerate() {
            done[j] = true;
            offsets[j] = normal * (gap * (n as f64 - 0.5 * (k - 1.0)));
        }
    }
    offsets
}
