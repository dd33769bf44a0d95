//! Drawing any [`Figure`] as SVG with plotters' SVG backend: axes (with
//! secondary top and right axes), ticks, clipping, and a legend placed where
//! it covers nothing. Text is SVG `<text>` in the generic `sans-serif`
//! family.

use super::clip::{clip_polyline, within};
use super::figure::palette;
use super::figure::AxisScale;
use super::figure::Figure;
use super::figure::LegendPosition;
use super::figure::LineStyle;
use super::figure::MarkerShape;
use super::figure::Rgb;
use super::figure::YAxis;
use super::labels::{place_notes, PlacedNote, NOTE_FONT};
use super::legend::{
    free_corner, legend_box, occupied, LegendBox, Placement, PlotRect, Shape, LEGEND_GAP,
    LEGEND_PAD, LEGEND_ROW, LEGEND_SAMPLE,
};
use super::sensitivity::trim;
use super::PlotError;

use plotters::chart::DualCoordChartContext;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::{CoordTranslate, Shift};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

// Layout in pixels (the naive text metrics of plotters without `ttf` are
// estimates, so the areas are generous).
pub(super) const MARGIN: u32 = 18;

pub(super) const CAPTION: u32 = 22;

pub(super) const X_LABEL_AREA: u32 = 52;

pub(super) const Y_LABEL_AREA: u32 = 72;

/// Legend text size, px.
const LEGEND_FONT: u32 = 14;
/// Colour of the legend frame (tests find the legend by it).
pub(crate) const LEGEND_FRAME: Rgb = Rgb(160, 160, 160);

pub(super) fn backend<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Backend(format!("{e:?}"))
}

/// Draws `figure` as a standalone SVG document.
pub fn render_svg(figure: &Figure) -> Result<String, PlotError> {
    render_svg_panels(std::slice::from_ref(figure))
}

/// Draws figures one above the other (the panels of one figure) as one SVG
/// document, each at its own size.
pub fn render_svg_panels(figures: &[Figure]) -> Result<String, PlotError> {
    if figures.is_empty() {
        return Err(PlotError::Empty("no panels".into()));
    }
    let prepared = figures
        .iter()
        .map(Prepared::of)
        .collect::<Result<Vec<_>, _>>()?;
    let width = prepared.iter().map(Prepared::width).max().unwrap_or(1);
    let height = figures.iter().map(|f| f.size.1).sum::<u32>();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(backend)?;
        let mut rest = root.clone();
        for p in &prepared {
            let (row, below) = rest.split_vertically(p.figure.size.1);
            // Each panel at its own width (its plot area is the one laid out).
            let (panel, _) = row.split_horizontally(p.width());
            draw(&panel, p)?;
            rest = below;
        }
        root.present().map_err(backend)?;
    }
    Ok(svg)
}

/// A series ready to draw: pieces clipped to the plot, in left-axis data
/// coordinates, with its colour.
struct Line {
    pieces: Vec<Vec<(f64, f64)>>,
    color: RGBColor,
    style: LineStyle,
}

/// A legend entry.
struct Entry {
    label: String,
    sample: Sample,
}

/// What an entry's sample shows.
enum Sample {
    Line(RGBColor, LineStyle),
    Region(RGBColor),
    Marker(MarkerShape, RGBColor),
}

/// A figure with its ranges, lines, legend and legend placement worked out.
struct Prepared<'f> {
    figure: &'f Figure,
    x: (f64, f64),
    y: (f64, f64),
    /// Top axis range (the x range when there is no top axis).
    x2: (f64, f64),
    /// Right axis range (the y range when there is no right axis).
    y2: (f64, f64),
    lines: Vec<Line>,
    entries: Vec<Entry>,
    legend: LegendBox,
    placement: Placement,
    /// Where each note goes (None: outside the ranges, not drawn).
    notes: Vec<Option<PlacedNote>>,
}

impl<'f> Prepared<'f> {
    fn of(figure: &'f Figure) -> Result<Self, PlotError> {
        let (x, y) = ranges(figure)?;
        let y2 = match &figure.y2 {
            Some(a) => secondary(&a.scale, y, "right axis")?,
            None => y,
        };
        let x2 = match &figure.x2 {
            Some(a) => secondary(&a.scale, x, "top axis")?,
            None => x,
        };
        let auto = figure.series.iter().filter(|s| s.color.is_none()).count();
        let mut colors = palette(auto).into_iter();
        let mut lines = Vec::new();
        let mut entries = Vec::new();
        for r in &figure.regions {
            if !r.label.is_empty() {
                entries.push(Entry {
                    label: r.label.clone(),
                    sample: Sample::Region(r.color.color()),
                });
            }
        }
        for s in &figure.series {
            let color = s
                .color
                .or_else(|| colors.next())
                .unwrap_or(Rgb::BLACK)
                .color();
            // Right-axis values mapped onto the left axis's coordinates.
            let to_left = |(px, py): (f64, f64)| match s.axis {
                YAxis::Left => (px, py),
                YAxis::Right => (px, y.0 + (py - y2.0) / (y2.1 - y2.0) * (y.1 - y.0)),
            };
            let points: Vec<(f64, f64)> = s.points.iter().copied().map(to_left).collect();
            let pieces = clip_polyline(&points, x, y);
            if !s.label.is_empty() && !pieces.is_empty() {
                entries.push(Entry {
                    label: s.label.clone(),
                    sample: Sample::Line(color, s.style),
                });
            }
            lines.push(Line {
                pieces,
                color,
                style: s.style,
            });
        }
        for m in &figure.markers {
            let inside = m.points.iter().any(|&p| within(p, x, y));
            if inside && !m.label.is_empty() {
                entries.push(Entry {
                    label: m.label.clone(),
                    sample: Sample::Marker(m.shape, m.color.color()),
                });
            }
        }
        for a in &figure.arrows {
            if !a.legend.is_empty() {
                entries.push(Entry {
                    label: a.legend.clone(),
                    sample: Sample::Line(a.color.color(), LineStyle::Solid),
                });
            }
        }
        let mut p = Prepared {
            figure,
            x,
            y,
            x2,
            y2,
            lines,
            entries,
            legend: LegendBox {
                width: 0,
                height: 0,
                rows: 1,
                column: 0,
            },
            placement: Placement::Outside(0),
            notes: Vec::new(),
        };
        (p.placement, p.legend, p.notes) = p.place()?;
        Ok(p)
    }

    /// Width of the panel, the legend strip included.
    fn width(&self) -> u32 {
        match self.placement {
            Placement::Outside(w) => self.figure.size.0 + w,
            Placement::Inside(..) => self.figure.size.0,
        }
    }

    /// The characters of every entry's label.
    fn labels(&self) -> Vec<usize> {
        self.entries
            .iter()
            .map(|e| e.label.chars().count())
            .collect()
    }

    /// The notes' places, clear of what is drawn and of each other; then
    /// the legend's: the preferred corner if it is free, else the first free
    /// corner, else outside, with its layout there.
    fn place(&self) -> Result<(Placement, LegendBox, Vec<Option<PlacedNote>>), PlotError> {
        let f = self.figure;
        let labels = self.labels();
        let plot = plot_rect(self)?;
        let mut occupied = occupied(f, self.lines.iter().flat_map(|l| &l.pieces), &plot);
        let notes = place_notes(f, &plot, &occupied);
        occupied.extend(notes.iter().flatten().map(|n| {
            let (l, t, r, b) = n.frame;
            Shape::Box(l, t, r, b)
        }));
        let outside = || {
            let height = f.size.1 as i32 - 2 * MARGIN as i32 - CAPTION as i32;
            let legend = legend_box(&labels, height);
            (
                Placement::Outside((legend.width + LEGEND_GAP) as u32),
                legend,
            )
        };
        if self.entries.is_empty() {
            return Ok((Placement::Inside(0, 0), legend_box(&labels, 0), notes));
        }
        if f.legend == LegendPosition::Outside {
            let (p, l) = outside();
            return Ok((p, l, notes));
        }
        let (_, t, _, b) = plot.bounds;
        let legend = legend_box(&labels, b - t - 2 * LEGEND_GAP);
        let (placement, legend) = match free_corner(f.legend, &plot, legend, &occupied) {
            Some((x, y)) => (Placement::Inside(x, y), legend),
            None => outside(),
        };
        Ok((placement, legend, notes))
    }
}

/// The range of a secondary axis.
fn secondary(scale: &AxisScale, primary: (f64, f64), what: &str) -> Result<(f64, f64), PlotError> {
    let (lo, hi) = match *scale {
        AxisScale::Linked(k) => (k * primary.0, k * primary.1),
        AxisScale::Range(a, b) => (a, b),
    };
    if lo.is_finite() && hi.is_finite() && hi > lo {
        Ok((lo, hi))
    } else {
        Err(PlotError::Empty(format!(
            "the {what} range [{lo}, {hi}] is empty"
        )))
    }
}

/// Both coordinate systems of a chart: data on the left and bottom axes,
/// and on the top and right ones.
type Chart<'a, 'b> = DualCoordChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<RangedCoordf64, RangedCoordf64>,
    Cartesian2d<RangedCoordf64, RangedCoordf64>,
>;

/// Builds the chart of `p` on `area`: caption, label areas, both coordinate
/// systems.
fn chart<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    p: &Prepared,
) -> Result<Chart<'a, 'b>, PlotError> {
    let f = p.figure;
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&f.title, ("sans-serif", CAPTION))
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    if f.x2.is_some() {
        builder.top_x_label_area_size(X_LABEL_AREA);
    }
    if f.y2.is_some() {
        builder.right_y_label_area_size(Y_LABEL_AREA);
    }
    let chart = builder
        .build_cartesian_2d(p.x.0..p.x.1, p.y.0..p.y.1)
        .map_err(backend)?;
    Ok(chart.set_secondary_coord(p.x2.0..p.x2.1, p.y2.0..p.y2.1))
}

/// The plot area `p` gets on a panel of its size (a dry run of the chart).
fn plot_rect(p: &Prepared) -> Result<PlotRect, PlotError> {
    let mut scratch = String::new();
    let area = SVGBackend::with_string(&mut scratch, p.figure.size).into_drawing_area();
    let chart = chart(&area, p)?;
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    Ok(PlotRect {
        bounds: (xs.start, ys.start, xs.end, ys.end),
        x: p.x,
        y: p.y,
    })
}

fn draw(panel: &DrawingArea<SVGBackend, Shift>, p: &Prepared) -> Result<(), PlotError> {
    let f = p.figure;
    let (area, strip) = match p.placement {
        Placement::Outside(_) => {
            let (a, s) = panel.split_horizontally(f.size.0);
            (a, Some(s))
        }
        Placement::Inside(..) => (panel.clone(), None),
    };
    let (x0, x1) = p.x;
    let (y0, y1) = p.y;
    let mut chart = chart(&area, p)?;
    chart
        .configure_mesh()
        .x_desc(f.x_label.as_str())
        .y_desc(f.y_label.as_str())
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&|v| tick(*v, x1 - x0))
        .y_label_formatter(&|v| tick(*v, y1 - y0))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .draw()
        .map_err(backend)?;
    if f.x2.is_some() || f.y2.is_some() {
        let (sx, sy) = (p.x2.1 - p.x2.0, p.y2.1 - p.y2.0);
        chart
            .configure_secondary_axes()
            .x_desc(f.x2.as_ref().map_or("", |a| a.label.as_str()))
            .y_desc(f.y2.as_ref().map_or("", |a| a.label.as_str()))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .x_label_formatter(&|v| tick(*v, sx))
            .y_label_formatter(&|v| tick(*v, sy))
            .draw()
            .map_err(backend)?;
    }

    for r in &f.regions {
        let c = r.color.color();
        let rect = Rectangle::new([(r.x.0, r.y.0), (r.x.1, r.y.1)], c.mix(0.18).filled());
        chart.draw_series(std::iter::once(rect)).map_err(backend)?;
    }
    for line in &p.lines {
        let style = match line.style {
            LineStyle::Thin => line.color.stroke_width(1),
            _ => line.color.stroke_width(2),
        };
        for piece in &line.pieces {
            if line.style == LineStyle::Dashed {
                chart
                    .draw_series(std::iter::once(DashedPathElement::new(
                        piece.clone(),
                        9,
                        6,
                        style,
                    )))
                    .map_err(backend)?;
            } else {
                chart
                    .draw_series(std::iter::once(PathElement::new(piece.clone(), style)))
                    .map_err(backend)?;
            }
        }
    }
    for m in &f.markers {
        let c = m.color.color();
        for &q in m.points.iter().filter(|&&q| within(q, p.x, p.y)) {
            draw_marker(chart.plotting_area(), q, m.shape, c)?;
        }
    }
    for a in &f.arrows {
        draw_arrow(&mut chart, a, (x1 - x0, y1 - y0))?;
    }
    for (n, placed) in f.notes.iter().zip(&p.notes) {
        let Some(placed) = placed else {
            continue;
        };
        let style = ("sans-serif", NOTE_FONT)
            .into_font()
            .color(&n.color.color())
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        if let Some(end) = placed.leader {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(n.at)
                        + PathElement::new(vec![(0, 0), end], n.color.color().stroke_width(1)),
                ))
                .map_err(backend)?;
        }
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(n.at) + Text::new(n.text.clone(), placed.offset, style),
            ))
            .map_err(backend)?;
    }
    match (p.placement, strip) {
        (Placement::Inside(x, y), _) => draw_legend(&area, p, (x, y)),
        (Placement::Outside(_), Some(strip)) => {
            let plot = plot_rect(p)?;
            draw_legend(&strip, p, (0, plot.bounds.1))
        }
        (Placement::Outside(_), None) => Ok(()),
    }
}

/// Draws one marker at `at` on `area`, in the area's coordinates.
fn draw_marker<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
    shape: MarkerShape,
    c: RGBColor,
) -> Result<(), PlotError>
where
    CT::From: Clone,
{
    match shape {
        MarkerShape::Ring => area.draw(&Circle::new(at, 11, c.stroke_width(3))),
        MarkerShape::Circle => area.draw(&Circle::new(at, 5, c.stroke_width(2))),
        MarkerShape::Triangle => area.draw(&TriangleMarker::new(at, 6, c.filled())),
        MarkerShape::Cross => area.draw(&Cross::new(at, 6, c.stroke_width(2))),
        MarkerShape::Dot => area.draw(&Circle::new(at, 7, c.filled())),
    }
    .map_err(backend)
}

fn draw_arrow(
    chart: &mut ChartContext<SVGBackend, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    a: &super::figure::Arrow,
    span: (f64, f64),
) -> Result<(), PlotError> {
    let c = a.color.color();
    let mut lines = vec![vec![a.from, a.to]];
    lines.extend(arrow_head(a.from, a.to, span));
    chart
        .draw_series(
            lines
                .into_iter()
                .map(move |l| PathElement::new(l, c.stroke_width(2))),
        )
        .map_err(backend)?;
    if a.label.is_empty() {
        return Ok(());
    }
    // Beyond the head, anchored away from the shaft.
    let (dx, dy) = ((a.to.0 - a.from.0) / span.0, (a.to.1 - a.from.1) / span.1);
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
        a.to.0 + 0.012 * span.0 * dx / len,
        a.to.1 + 0.012 * span.1 * dy / len,
    );
    let style = ("sans-serif", 14).into_font().color(&c).pos(Pos::new(h, v));
    chart
        .draw_series(std::iter::once(Text::new(a.label.clone(), at, style)))
        .map_err(backend)?;
    Ok(())
}

/// Draws the legend box with its top-left corner at `at` (pixels of `area`).
/// Samples are boxes and markers, never polylines, so every polyline of a
/// figure is data.
fn draw_legend(
    area: &DrawingArea<SVGBackend, Shift>,
    p: &Prepared,
    (x, y): (i32, i32),
) -> Result<(), PlotError> {
    if p.entries.is_empty() {
        return Ok(());
    }
    let LegendBox {
        width: w,
        height: h,
        rows,
        column,
    } = p.legend;
    area.draw(&Rectangle::new(
        [(x, y), (x + w, y + h)],
        WHITE.mix(0.92).filled(),
    ))
    .map_err(backend)?;
    area.draw(&Rectangle::new(
        [(x, y), (x + w, y + h)],
        LEGEND_FRAME.color().stroke_width(1),
    ))
    .map_err(backend)?;
    let font = ("sans-serif", LEGEND_FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (k, e) in p.entries.iter().enumerate() {
        let (col, row) = (k as i32 / rows, k as i32 % rows);
        let sx = x + LEGEND_PAD + col * column;
        let cy = y + LEGEND_PAD + row * LEGEND_ROW + LEGEND_ROW / 2 - 2;
        match e.sample {
            Sample::Line(c, style) => {
                // As thick as the stroke: 1 px for thin lines, else 2 px.
                let below = if style == LineStyle::Thin { 0 } else { 1 };
                let dash = |a: i32, b: i32| {
                    Rectangle::new([(sx + a, cy - 1), (sx + b, cy + below)], c.filled())
                };
                if style == LineStyle::Dashed {
                    area.draw(&dash(0, 9)).map_err(backend)?;
                    area.draw(&dash(15, LEGEND_SAMPLE)).map_err(backend)?;
                } else {
                    area.draw(&dash(0, LEGEND_SAMPLE)).map_err(backend)?;
                }
            }
            Sample::Region(c) => area
                .draw(&Rectangle::new(
                    [(sx, cy - 6), (sx + LEGEND_SAMPLE, cy + 6)],
                    c.mix(0.35).filled(),
                ))
                .map_err(backend)?,
            Sample::Marker(shape, c) => draw_marker(area, (sx + LEGEND_SAMPLE / 2, cy), shape, c)?,
        }
        area.draw(&Text::new(
            e.label.clone(),
            (sx + LEGEND_SAMPLE + 8, cy),
            font.clone(),
        ))
        .map_err(backend)?;
    }
    Ok(())
}

/// An axis tick label with as many decimals as the span needs, no "-0";
/// large or tiny values in scientific notation.
pub(super) fn tick(v: f64, span: f64) -> String {
    let v = if v.abs() < 1e-9 * span.abs().max(1e-300) {
        0.0
    } else {
        v
    };
    if v != 0.0 && !(1e-4..1e5).contains(&span) {
        // Two significant digits beyond the span's own.
        let digits = ((v.abs() / span).log10().ceil().max(0.0) as usize + 1).min(6);
        let s = format!("{v:.digits$e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        return format!("{}e{exponent}", trim(mantissa));
    }
    let decimals = (1.0 - (span / 10.0).log10().floor()).clamp(0.0, 8.0) as usize;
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

/// An x range and a y range.
pub(super) type Ranges = ((f64, f64), (f64, f64));

/// The figure's ranges: given, or the extent of its left-axis data, padded;
/// widened for an equal aspect ratio.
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
        .filter(|s| s.axis == YAxis::Left)
        .flat_map(|s| s.points.iter())
        .chain(figure.markers.iter().flat_map(|m| m.points.iter()))
        .chain(figure.notes.iter().map(|n| &n.at))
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
        equalize(x, y, figure)
    } else {
        (x, y)
    })
}

/// Widens one range so a data unit has the same length in pixels on both axes.
pub(super) fn equalize(x: (f64, f64), y: (f64, f64), figure: &Figure) -> Ranges {
    let right = if figure.y2.is_some() { Y_LABEL_AREA } else { 0 };
    let top = if figure.x2.is_some() { X_LABEL_AREA } else { 0 };
    let w = figure
        .size
        .0
        .saturating_sub(2 * MARGIN + Y_LABEL_AREA + right)
        .max(1) as f64;
    let h = figure
        .size
        .1
        .saturating_sub(2 * MARGIN + CAPTION + X_LABEL_AREA + top + 10)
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
