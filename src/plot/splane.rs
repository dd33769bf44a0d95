//! Zero locations near the mode in the s-plane (figure 6).

use super::figure::palette;
use super::figure::Figure;
use super::figure::LegendPosition;
use super::figure::LineStyle;
use super::figure::MarkerShape;
use super::figure::Markers;
use super::figure::Rgb;
use super::figure::Series;
use super::sensitivity::PlotShaper;
use crate::sensitivity::splane::shaper_zeros;

/// Zero locations near the mode in the s-plane (figure 6): each shaper's
/// zeros (circles), the plant poles (crosses) at every damping of `dampings`,
/// and the lines of constant damping through them. With the model mode's
/// frequency `frequency_hz`, both axes are in Hz (`s / 2 pi`) and the
/// normalised values are the top and right axes.
pub fn splane_figure(
    shapers: &[PlotShaper],
    dampings: &[f64],
    ratio: (f64, f64),
    frequency_hz: Option<f64>,
) -> Figure {
    let mut fig = Figure::new(
        "Zero locations in the s-plane",
        "real part  \u{3c3} / \u{3c9}\u{2098}  [-]",
        "imaginary part  \u{3c9} / \u{3c9}\u{2098}  [-]",
    );
    // Zeros sit left of the imaginary axis: the legend goes right of it.
    fig.legend = LegendPosition::UpperRight;
    let mut xs = vec![0.0];
    let mut ys = vec![1.0];
    for (s, color) in shapers.iter().zip(palette(shapers.len())) {
        let zeros = shaper_zeros(&s.shaper, ratio.0, ratio.1);
        xs.extend(zeros.iter().map(|z| z.re));
        ys.extend(zeros.iter().map(|z| z.im));
        fig.markers.push(Markers {
            label: format!("{} zeros", s.label),
            points: zeros.iter().map(|z| (z.re, z.im)).collect(),
            shape: MarkerShape::Circle,
            color,
        });
    }
    let mut poles = Vec::new();
    for &z in dampings {
        let pole = (-z, (1.0 - z * z).sqrt());
        poles.push(pole);
        // Constant damping: the ray from the origin through the pole.
        let far = 1.6 * ratio.1.max(1.0);
        fig.series.push(
            Series::new(
                if poles.len() == 1 {
                    "constant damping"
                } else {
                    ""
                },
                vec![(0.0, 0.0), (pole.0 * far, pole.1 * far)],
            )
            .styled(LineStyle::Dashed)
            .colored(Rgb::GREY),
        );
        xs.push(pole.0);
    }
    fig.markers.push(Markers {
        label: "mode pole".into(),
        points: poles,
        shape: MarkerShape::Cross,
        color: Rgb::RED,
    });
    // Imaginary axis as a guide.
    fig.series.push(
        Series::new("", vec![(0.0, 0.0), (0.0, 10.0)])
            .styled(LineStyle::Thin)
            .colored(Rgb::BLACK),
    );
    let (x_lo, x_hi) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min),
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let (y_lo, y_hi) = (
        ys.iter().copied().fold(f64::INFINITY, f64::min),
        ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let xpad = 0.15 * (x_hi - x_lo).max(0.4);
    let ypad = 0.12 * (y_hi - y_lo).max(0.5);
    fig.x_range = Some((x_lo - xpad, x_hi + 4.0 * xpad));
    fig.y_range = Some(((y_lo - ypad).max(0.0), y_hi + ypad));
    match frequency_hz {
        Some(f0) if f0.is_finite() && f0 > 0.0 => fig
            .with_x_unit(f0, "real part  \u{3c3} / 2\u{3c0}  [Hz]")
            .with_y_unit(f0, "imaginary part  \u{3c9} / 2\u{3c0}  [Hz]"),
        _ => fig,
    }
}
