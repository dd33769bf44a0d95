//! A library figure as JSON for the page's chart: the same series, marks,
//! bands and axes that `inshape plot` draws as SVG, colours resolved as the
//! SVG resolves them.

use inshape::plot::{self, AxisScale, Figure, LineStyle, MarkerShape, Rgb, YAxis};
use serde_json::{json, Value};

fn color(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// `v` to 6 significant digits: far finer than a pixel, and a third of the
/// JSON of every digit.
fn plotted(v: f64) -> f64 {
    format!("{v:.5e}").parse().unwrap_or(v)
}

/// Points as `[[x, y], ...]` for a chart: finite ones only (JSON has no
/// NaN, and a gap is just a missing point), to plotting precision.
pub fn points(p: &[(f64, f64)]) -> Value {
    Value::Array(
        p.iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|&(x, y)| json!([plotted(x), plotted(y)]))
            .collect(),
    )
}

/// The figure as `{title, x_label, y_label, x_range, y_range, x2, series,
/// markers, regions, notes}`.
pub fn figure_json(figure: &Figure) -> Value {
    let auto = figure.series.iter().filter(|s| s.color.is_none()).count();
    let mut colors = plot::palette(auto).into_iter();
    let series: Vec<Value> = figure
        .series
        .iter()
        .map(|s| {
            let c = s.color.or_else(|| colors.next()).unwrap_or(Rgb::BLACK);
            json!({
                "label": s.label,
                "points": points(&s.points),
                "style": match s.style {
                    LineStyle::Solid => "solid",
                    LineStyle::Dashed => "dashed",
                    LineStyle::Thin => "thin",
                },
                "color": color(c),
                "axis": if s.axis == YAxis::Right { "right" } else { "left" },
            })
        })
        .collect();
    let markers: Vec<Value> = figure
        .markers
        .iter()
        .map(|m| {
            json!({
                "label": m.label,
                "points": points(&m.points),
                "shape": match m.shape {
                    MarkerShape::Ring => "ring",
                    MarkerShape::Circle => "circle",
                    MarkerShape::Triangle => "triangle",
                    MarkerShape::Cross => "cross",
                    MarkerShape::Dot => "dot",
                },
                "color": color(m.color),
            })
        })
        .collect();
    let regions: Vec<Value> = figure
        .regions
        .iter()
        .map(|r| json!({"label": r.label, "x": [r.x.0, r.x.1], "y": [r.y.0, r.y.1], "color": color(r.color)}))
        .collect();
    let notes: Vec<Value> = figure
        .notes
        .iter()
        .map(|n| json!({"text": n.text, "at": [n.at.0, n.at.1], "color": color(n.color)}))
        .collect();
    let secondary = |a: &Option<plot::SecondaryAxis>| match a {
        Some(a) => match a.scale {
            AxisScale::Linked(f) => json!({"label": a.label, "factor": f}),
            AxisScale::Range(lo, hi) => json!({"label": a.label, "range": [lo, hi]}),
        },
        None => Value::Null,
    };
    let range = |r: Option<(f64, f64)>| r.map_or(Value::Null, |(a, b)| json!([a, b]));
    json!({
        "title": figure.title,
        "x_label": figure.x_label,
        "y_label": figure.y_label,
        "x_range": range(figure.x_range),
        "y_range": range(figure.y_range),
        "x2": secondary(&figure.x2),
        "y2": secondary(&figure.y2),
        "series": series,
        "markers": markers,
        "regions": regions,
        "notes": notes,
    })
}
