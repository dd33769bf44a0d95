//! Drawing any [`Figure`] as SVG with plotters' SVG backend: axes, ticks,
//! clipping, legends. Text is SVG `<text>` in the generic `sans-serif` family.

use super::figure::Figure;
use super::figure::LegendPosition;
use super::figure::LineStyle;
use super::figure::MarkerShape;
use super::figure::PALETTE;
use super::sensitivity::trim;
use super::PlotError;
use crate::Error;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

// Layout in pixels (the naive text metrics of plotters without `ttf` are
// estimates, so the areas are generous).
pub(super) const MARGIN: u32 = 18;

pub(super) const CAPTION: u32 = 22;

pub(super) const X_LABEL_AREA: u32 = 52;

pub(super) const Y_LABEL_AREA: u32 = 72;

pub(super) fn backend<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Backend(format!("{e:?}"))
}

/// Draws `figure` as a standalone SVG document.
pub fn render_svg(figure: &Figure) -> Result<String, Error> {
    let (x_range, y_range) = ranges(figure)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, figure.size).into_drawing_area();
        draw(&root, figure, x_range, y_range)?;
        root.present().map_err(backend)?;
    }
    Ok(svg)
}

pub(super) fn draw(
    root: &DrawingArea<SVGBackend, Shift>,
    figure: &Figure,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(backend)?;
    let mut chart = ChartBuilder::on(root)
        .caption(&figure.title, ("sans-serif", CAPTION))
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(backend)?;
    chart
        .configure_mesh()
        .x_desc(figure.x_label.as_str())
        .y_desc(figure.y_label.as_str())
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&|v| tick(*v, x1 - x0))
        .y_label_formatter(&|v| tick(*v, y1 - y0))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .draw()
        .map_err(backend)?;

    let mut legend = false;
    for r in &figure.regions {
        let c = r.color.color();
        let rect = Rectangle::new([(r.x.0, r.y.0), (r.x.1, r.y.1)], c.mix(0.18).filled());
        let anno = chart.draw_series(std::iter::once(rect)).map_err(backend)?;
        if !r.label.is_empty() {
            legend = true;
            anno.label(r.label.as_str()).legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 18, y + 6)], c.mix(0.35).filled())
            });
        }
    }
    let mut next_color = 0;
    for s in &figure.series {
        let c = s
            .color
            .unwrap_or_else(|| {
                let c = PALETTE[next_color % PALETTE.len()];
                next_color += 1;
                c
            })
            .color();
        let style = match s.style {
            LineStyle::Thin => c.stroke_width(1),
            _ => c.stroke_width(2),
        };
        let pieces = clip_polyline(&s.points, (x0, x1), (y0, y1));
        let dashed = s.style == LineStyle::Dashed;
        let mut first = true;
        for piece in pieces {
            let anno = if dashed {
                chart
                    .draw_series(std::iter::once(DashedPathElement::new(piece, 9, 6, style)))
                    .map_err(backend)?
            } else {
                chart
                    .draw_series(std::iter::once(PathElement::new(piece, style)))
                    .map_err(backend)?
            };
            if first && !s.label.is_empty() {
                legend = true;
                anno.label(s.label.as_str()).legend(move |(x, y)| {
                    if dashed {
                        PathElement::new(vec![(x, y), (x + 8, y)], style)
                    } else {
                        PathElement::new(vec![(x, y), (x + 18, y)], style)
                    }
                });
            }
            first = false;
        }
    }
    for m in &figure.markers {
        let c = m.color.color();
        let inside: Vec<(f64, f64)> = m
            .points
            .iter()
            .copied()
            .filter(|&(x, y)| x >= x0 && x <= x1 && y >= y0 && y <= y1)
            .collect();
        if inside.is_empty() {
            continue;
        }
        let anno = match m.shape {
            MarkerShape::Circle => chart.draw_series(
                inside
                    .into_iter()
                    .map(|p| Circle::new(p, 5, c.stroke_width(2))),
            ),
            MarkerShape::Triangle => chart.draw_series(
                inside
                    .into_iter()
                    .map(|p| TriangleMarker::new(p, 6, c.filled())),
            ),
            MarkerShape::Cross => chart.draw_series(
                inside
                    .into_iter()
                    .map(|p| Cross::new(p, 6, c.stroke_width(2))),
            ),
        }
        .map_err(backend)?;
        if !m.label.is_empty() {
            legend = true;
            let anno = anno.label(m.label.as_str());
            match m.shape {
                MarkerShape::Circle => {
                    anno.legend(move |(x, y)| Circle::new((x + 9, y), 5, c.stroke_width(2)))
                }
                MarkerShape::Triangle => {
                    anno.legend(move |(x, y)| TriangleMarker::new((x + 9, y), 6, c.filled()))
                }
                MarkerShape::Cross => {
                    anno.legend(move |(x, y)| Cross::new((x + 9, y), 6, c.stroke_width(2)))
                }
            };
        }
    }
    for a in &figure.arrows {
        let c = a.color.color();
        let mut lines = vec![vec![a.from, a.to]];
        lines.extend(arrow_head(a.from, a.to, (x1 - x0, y1 - y0)));
        let anno = chart
            .draw_series(
                lines
                    .into_iter()
                    .map(move |l| PathElement::new(l, c.stroke_width(2))),
            )
            .map_err(backend)?;
        if !a.legend.is_empty() {
            legend = true;
            anno.label(a.legend.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            });
        }
        if !a.label.is_empty() {
            // Beyond the head, anchored away from the shaft.
            let (dx, dy) = (
                (a.to.0 - a.from.0) / (x1 - x0),
                (a.to.1 - a.from.1) / (y1 - y0),
            );
            let h = if dx < -1e-9 {
                HPos::Right
            } else if dx > 1e-9 {
                HPos::Left
            } else {
                HPos::Center
            };
            let v = if dy > 1e-9 {
                VPos::Bottom
            } else if dy < -1e-9 {
                VPos::Top
            } else {
                VPos::Center
            };
            let len = dx.hypot(dy).max(1e-12);
            let at = (
                a.to.0 + 0.012 * (x1 - x0) * dx / len,
                a.to.1 + 0.012 * (y1 - y0) * dy / len,
            );
            let style = ("sans-serif", 14).into_font().color(&c).pos(Pos::new(h, v));
            chart
                .draw_series(std::iter::once(Text::new(a.label.clone(), at, style)))
                .map_err(backend)?;
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .position(match figure.legend {
                LegendPosition::UpperRight => SeriesLabelPosition::UpperRight,
                LegendPosition::UpperLeft => SeriesLabelPosition::UpperLeft,
                LegendPosition::UpperMiddle => SeriesLabelPosition::UpperMiddle,
                LegendPosition::LowerRight => SeriesLabelPosition::LowerRight,
            })
            .margin(12)
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(160, 160, 160))
            .draw()
            .map_err(backend)?;
    }
    Ok(())
}

/// An axis tick label with as many decimals as the span needs, no "-0".
pub(super) fn tick(v: f64, span: f64) -> String {
    let decimals = (1.0 - (span / 10.0).log10().floor()).clamp(0.0, 8.0) as usize;
    let v = if v.abs() < 1e-9 * span.abs().max(1e-300) {
        0.0
    } else {
        v
    };
    trim(&format!("{v:.decimals$}"))
}

/// The two strokes of an arrow head, sized relative to the plotted span.
pub(super) fn arrow_head(
    from: (f64, f64),
    to: (f64, f64),
    span: (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    // Work in span-normalised coordinates so the head looks the same on any axes.
    let (dx, dy) = ((to.0 - from.0) / span.0, (to.1 - from.1) / span.1);
    let len = dx.hypot(dy);
    if len < 1e-9 {
        return Vec::new();
    }
    let size = 0.025_f64.min(0.4 * len);
    let (ux, uy) = (dx / len, dy / len);
    [0.45_f64, -0.45]
        .iter()
        .map(|&turn| {
            let (s, c) = (turn.sin(), turn.cos());
            let bx = -(ux * c - uy * s) * size;
            let by = -(ux * s + uy * c) * size;
            vec![to, (to.0 + bx * span.0, to.1 + by * span.1)]
        })
        .collect()
}

/// The figure's ranges: given, or the extent of its data, padded; widened for
/// an equal aspect ratio.
/// An x range and a y range.
pub(super) type Ranges = ((f64, f64), (f64, f64));

pub(super) fn ranges(figure: &Figure) -> Result<Ranges, PlotError> {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    let mut add = |p: (f64, f64)| {
        if p.0.is_finite() && p.1.is_finite() {
            xs.push(p.0);
            ys.push(p.1);
        }
    };
    figure
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .chain(figure.markers.iter().flat_map(|m| m.points.iter()))
        .for_each(|&p| add(p));
    for r in &figure.regions {
        add((r.x.0, r.y.0));
        add((r.x.1, r.y.1));
    }
    for a in &figure.arrows {
        add(a.from);
        add(a.to);
    }
    let extent =
        |v: &[f64], given: Option<(f64, f64)>, what: &str| -> Result<(f64, f64), PlotError> {
            if let Some((lo, hi)) = given {
                return if lo.is_finite() && hi.is_finite() && hi > lo {
                    Ok((lo, hi))
                } else {
                    Err(PlotError::Empty(format!(
                        "the {what} range [{lo}, {hi}] is empty"
                    )))
                };
            }
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if !lo.is_finite() {
                return Err(PlotError::Empty(format!("no finite {what} values")));
            }
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5 * lo.abs().max(1.0)
            };
            Ok((lo - pad, hi + pad))
        };
    let x = extent(&xs, figure.x_range, "x")?;
    let y = extent(&ys, figure.y_range, "y")?;
    Ok(if figure.equal_aspect {
        equalize(x, y, figure.size)
    } else {
        (x, y)
    })
}

/// Widens one range so a data unit has the same length in pixels on both axes.
pub(super) fn equalize(x: (f64, f64), y: (f64, f64), size: (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let w = size.0.saturating_sub(2 * MARGIN + Y_LABEL_AREA).max(1) as f64;
    let h = size
        .1
        .saturating_sub(2 * MARGIN + CAPTION + X_LABEL_AREA + 10)
        .max(1) as f64;
    let (sx, sy) = ((x.1 - x.0) / w, (y.1 - y.0) / h);
    let widen = |r: (f64, f64), new: f64| {
        let mid = 0.5 * (r.0 + r.1);
        (mid - 0.5 * new, mid + 0.5 * new)
    };
    if sx > sy {
        (x, widen(y, sx * h))
    } else {
        (widen(x, sy * w), y)
    }
}

/// Splits a polyline into the pieces inside the box (Liang-Barsky per segment),
/// so that nothing is drawn over the axes.
pub fn clip_polyline(points: &[(f64, f64)], x: (f64, f64), y: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    for w in points.windows(2) {
        let Some((a, b)) = clip_segment(w[0], w[1], x, y) else {
            if current.len() > 1 {
                pieces.push(std::mem::take(&mut current));
            }
            current.clear();
            continue;
        };
        if current.last() != Some(&a) {
            if current.len() > 1 {
                pieces.push(std::mem::take(&mut current));
            }
            current = vec![a];
        }
        current.push(b);
        if b != w[1] {
            pieces.push(std::mem::take(&mut current));
        }
    }
    if current.len() > 1 {
        pieces.push(current);
    }
    pieces
}

pub(super) fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    x: (f64, f64),
    y: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    if !(a.0.is_finite() && a.1.is_finite() && b.0.is_finite() && b.1.is_finite()) {
        return None;
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - x.0),
        (dx, x.1 - a.0),
        (-dy, a.1 - y.0),
        (dy, y.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}
