//! Figures: the data behind each kind against independent formulas, and the
//! SVG they render to, parsed as XML.

use std::f64::consts::PI;

use approx::{abs_diff_eq, assert_abs_diff_eq};
use inshape::__bench::consts::PALETTE;
use inshape::__bench::families;
use inshape::__bench::plot::{PlotShaper, SensitivityMarks, SensitivityRange};
use inshape::builtin::{builtin, BuiltinRequest, Family};
use inshape::plot::{self, LineStyle};
use inshape::shaper::Shaper;

fn hex(c: plot::Rgb) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// Every `<text>` content of an SVG document.
fn texts(doc: &roxmltree::Document) -> Vec<String> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect()
}

/// Number of `<polyline>` elements stroked in `color`.
fn polylines(doc: &roxmltree::Document, color: &str) -> usize {
    doc.descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some(color))
        .count()
}

/// V of an undamped shaper at ratio r, written out from eq. 1 (zeta = 0).
fn undamped_v(shaper: &Shaper, r: f64) -> f64 {
    let (c, s) = shaper.impulses().iter().fold((0.0, 0.0), |(c, s), i| {
        let a = 2.0 * PI * r * i.time;
        (c + i.amplitude * a.cos(), s + i.amplitude * a.sin())
    });
    c.hypot(s)
}

#[test]
fn sensitivity_series_follow_eq_1_and_svg_has_every_entry() {
    let ei2 = families::two_hump_ei(0.05).unwrap();
    let zvdd = families::zvdd(0.0).unwrap();
    let design = builtin(&BuiltinRequest::new(Family::Ei(2), 1.0)).unwrap();
    let marks = SensitivityMarks::from_certificate(&design.certificate, &[]);
    let fig = inshape::__bench::plot::sensitivity_figure(
        &[
            PlotShaper::new("ei2", ei2.clone(), 0.0),
            PlotShaper::new("zvdd", zvdd.clone(), 0.0),
        ],
        &marks,
        &SensitivityRange::default(),
    );
    // Curve points are 100 V(r), V from eq. 1 written out independently.
    for (series, shaper) in fig.series.iter().zip([&ei2, &zvdd]) {
        assert!(series.points.len() > 1000);
        for &(r, v) in series.points.iter().step_by(97) {
            assert!(
                abs_diff_eq!(v, 100.0 * undamped_v(shaper, r), epsilon = 1e-10),
                "{r}: {v}"
            );
        }
    }
    // The limit line at 5 %, dashed; humps at 5 % (eq. 16's design).
    let limit = &fig.series[2];
    assert_eq!(limit.style, LineStyle::Dashed);
    assert!(limit
        .points
        .iter()
        .all(|p| abs_diff_eq!(p.1, 5.0, epsilon = 1e-12)));
    assert_eq!(fig.markers[0].points.len(), 2);
    assert!(fig.markers[0]
        .points
        .iter()
        .all(|p| abs_diff_eq!(p.1, 5.0, epsilon = 1e-6)));
    // Zeros at the Dolph-Chebyshev zero ratios (families::multi_hump_ei_features).
    let features = families::multi_hump_ei_features(2, 0.05).unwrap();
    let zero_ratios: Vec<f64> = fig.markers[1].points.iter().map(|p| p.0).collect();
    for (got, want) in zero_ratios.iter().zip(features.iter().step_by(2)) {
        assert!(abs_diff_eq!(got, want, epsilon = 1e-9), "{got} vs {want}");
    }

    let svg = plot::render_svg(&fig).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let t = texts(&doc);
    for label in [
        "ei2",
        "zvdd",
        "limit V = 5 %",
        "designed humps",
        "designed zeros",
    ] {
        assert!(
            t.iter().any(|x| x == label),
            "legend entry {label} missing: {t:?}"
        );
    }
    assert!(t
        .iter()
        .any(|x| x.contains("normalised frequency") && x.ends_with("[-]")));
    assert!(t
        .iter()
        .any(|x| x.contains("residual vibration") && x.ends_with("[%]")));
    // Each curve is drawn in its palette colour, and its legend sample is a
    // box of that colour (samples are never polylines).
    for c in [PALETTE[0], PALETTE[1]] {
        assert!(polylines(&doc, &hex(c)) >= 1);
        assert!(doc
            .descendants()
            .any(|n| n.has_tag_name("rect") && n.attribute("fill") == Some(hex(c).as_str())));
    }
}

#[test]
fn band_marks_become_shaded_boxes() {
    let mut fig = inshape::__bench::plot::sensitivity_figure(
        &[PlotShaper::new("zvd", families::zvd(0.0).unwrap(), 0.0)],
        &SensitivityMarks {
            limit: None,
            bands: vec![inshape::__bench::plot::BandMark {
                ratio: [0.8, 1.2],
                limit: 0.1,
                damping: None,
            }],
            ..Default::default()
        },
        &SensitivityRange::default(),
    );
    assert_eq!(fig.regions.len(), 1);
    assert_eq!(fig.regions[0].x, (0.8, 1.2));
    assert_abs_diff_eq!(fig.regions[0].y.1, 10.0, epsilon = 1e-12);
    fig.size = (400, 300);
    let svg = plot::render_svg(&fig).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    // Plot background, legend frame, box, and the box's legend sample.
    assert!(doc.descendants().filter(|n| n.has_tag_name("rect")).count() >= 3);
    assert!(texts(&doc).iter().any(|x| x == "bands"));
}

#[test]
fn splane_zeros_are_the_dolph_chebyshev_zeros_undamped() {
    // Undamped: every zero of the n-hump EI lies on the imaginary axis at the
    // ratios of families::multi_hump_ei_features (even entries).
    let ei3 = families::three_hump_ei(0.05).unwrap();
    let zeros = inshape::__bench::sensitivity::shaper_zeros(&ei3, 0.3, 1.7);
    let expected: Vec<f64> = families::multi_hump_ei_features(3, 0.05)
        .unwrap()
        .into_iter()
        .step_by(2)
        .collect();
    assert_eq!(zeros.len(), expected.len(), "{zeros:?}");
    for (z, r) in zeros.iter().zip(&expected) {
        assert!(
            abs_diff_eq!(z.re, 0.0, epsilon = 1e-8) && abs_diff_eq!(z.im, *r, epsilon = 1e-8),
            "{z:?} vs {r}"
        );
    }
    let fig = inshape::__bench::plot::splane_figure(
        &[PlotShaper::new("ei3", ei3, 0.0)],
        &[0.0, 0.1],
        (0.3, 1.7),
        None,
    );
    let svg = plot::render_svg(&fig).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let t = texts(&doc);
    assert!(t.iter().any(|x| x == "ei3 zeros") && t.iter().any(|x| x == "mode pole"));
    // Four zeros plus the legend sample.
    let circles = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .count();
    assert_eq!(circles, expected.len() + 1);
}

#[test]
fn damped_zeros_sit_where_the_residual_vanishes() {
    // The damped two-hump EI designed for zeta = 0.1 has a zero at the model
    // pole (ratio 1, damping 0.1): s = -0.1 + i sqrt(0.99).
    let d = builtin(&BuiltinRequest::new(Family::Ei(2), 1.0).with_damping(0.1)).unwrap();
    let zeros = inshape::__bench::sensitivity::shaper_zeros(&d.shaper_in_periods(), 0.4, 1.8);
    let pole = (-0.1, 0.99f64.sqrt());
    assert!(
        zeros
            .iter()
            .any(|z| (z.re - pole.0).hypot(z.im - pole.1) < 1e-7),
        "{zeros:?}"
    );
    for z in &zeros {
        let v =
            inshape::sensitivity::vibration(&d.shaper_in_periods(), 2.0 * PI * z.ratio, z.damping);
        assert!(v < 1e-9, "{z:?}: V = {v}");
    }
}

#[test]
fn vector_diagram_resultant_is_v() {
    // At 0.8 of the model frequency the resultant's length is V(0.8) (eq. 1).
    let ei2 = families::two_hump_ei(0.05).unwrap();
    let fig = inshape::__bench::plot::vector_figure(&PlotShaper::new("ei2", ei2.clone(), 0.0), 0.8);
    assert_eq!(fig.arrows.len(), 5, "four impulses and the resultant");
    let resultant = fig.arrows[4].to;
    assert_abs_diff_eq!(
        resultant.0.hypot(resultant.1),
        undamped_v(&ei2, 0.8),
        epsilon = 1e-12
    );
    // Impulse i points at angle 2 pi 0.8 t_i with length A_i.
    for (a, i) in fig.arrows.iter().zip(ei2.impulses()) {
        let (dx, dy) = (a.to.0 - a.from.0, a.to.1 - a.from.1);
        assert_abs_diff_eq!(dx.hypot(dy), i.amplitude, epsilon = 1e-12);
        let angle = (2.0 * PI * 0.8 * i.time).rem_euclid(2.0 * PI);
        let d = (dy.atan2(dx).rem_euclid(2.0 * PI) - angle).abs();
        assert!(abs_diff_eq!(d, 0.0, epsilon = 1e-9) || abs_diff_eq!(d, 2.0 * PI, epsilon = 1e-9));
    }
    let svg = plot::render_svg(&fig).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let t = texts(&doc);
    let a1 = format!("A1 = {:.4}", families::a12h(0.05));
    assert!(t.contains(&a1), "{t:?}");
    assert!(t.iter().any(|x| x.starts_with("resultant, V =")));
}

#[test]
fn step_response_settles_exactly_when_the_shaper_cancels_the_mode() {
    // Responses come from inshape::sim (exact piecewise integration).
    // Undamped two-hump EI has V = 0 at the model frequency: after its last
    // impulse (1.5 periods) the response is 1 exactly. The unshaped step
    // response is 1 - cos(2 pi t): 2 at t = 1/2.
    let ei2 = families::two_hump_ei(0.05).unwrap();
    let fig =
        inshape::__bench::plot::response_figure(&[PlotShaper::new("ei2", ei2, 0.0)], None).unwrap();
    let unshaped = &fig.series[0];
    let shaped = &fig.series[1];
    assert!(unshaped.label.starts_with("unshaped"));
    for &(t, y) in unshaped.points.iter().step_by(53) {
        assert_abs_diff_eq!(y, (1.0 - (2.0 * PI * t).cos()), epsilon = 1e-12);
    }
    for &(t, y) in shaped.points.iter().filter(|p| p.0 > 1.5) {
        assert!(abs_diff_eq!(y, 1.0, epsilon = 1e-12), "t = {t}: {y}");
    }
    let svg = plot::render_svg(&fig).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert!(texts(&doc).iter().any(|x| x.contains("[periods]")));
}

#[test]
fn empty_figures_are_errors_not_panics() {
    let fig = plot::Figure::new("t", "x", "y");
    assert!(plot::render_svg(&fig).is_err());
    let mut fig = plot::Figure::new("t", "x", "y");
    fig.series.push(plot::Series::new(
        "nan",
        vec![(f64::NAN, 1.0), (0.0, f64::INFINITY)],
    ));
    assert!(plot::render_svg(&fig).is_err());
    let mut fig = plot::Figure::new("t", "x", "y");
    fig.series
        .push(plot::Series::new("ok", vec![(0.0, 1.0), (1.0, 2.0)]));
    fig.x_range = Some((1.0, 1.0));
    assert!(plot::render_svg(&fig).is_err());
}

#[test]
fn an_empty_damping_list_is_a_usage_error_for_every_kind() {
    let zvd = builtin(&BuiltinRequest::new(Family::Zvd, 40.0)).unwrap();
    for kind in [
        plot::DesignPlotKind::Sensitivity,
        plot::DesignPlotKind::Splane,
        plot::DesignPlotKind::Vector,
        plot::DesignPlotKind::Response,
    ] {
        let mut request = plot::DesignPlot::new(kind);
        request.damping_ratios = Some(Vec::new());
        let error = plot::design_figure(&request, &zvd, &[], &[]).unwrap_err();
        assert_eq!(error.code(), "inshape::usage", "{kind:?}");
        assert!(
            error.to_string().contains("`damping_ratios` is empty"),
            "{kind:?}"
        );
        // One damping draws.
        request.damping_ratios = Some(vec![0.05]);
        assert!(
            plot::design_figure(&request, &zvd, &[], &[]).is_ok(),
            "{kind:?}"
        );
    }
}

/// A structural summary of an SVG: element counts and every text.
fn structure(svg: &str) -> String {
    let doc = roxmltree::Document::parse(svg).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    for n in doc.descendants().filter(|n| n.is_element()) {
        *counts.entry(n.tag_name().name().to_string()).or_insert(0) += 1;
    }
    let mut out = String::new();
    for (k, v) in counts {
        out.push_str(&format!("{k}: {v}\n"));
    }
    for t in texts(&doc) {
        out.push_str(&format!("text: {t}\n"));
    }
    out
}

#[test]
fn sensitivity_plot_structure_snapshot() {
    // Snapshot of the `inshape plot --builtin ei2` figure's structure; set
    // INSHAPE_UPDATE_SNAPSHOTS=1 to rewrite it after an intended change.
    let design = builtin(&BuiltinRequest::new(Family::Ei(2), 1.0)).unwrap();
    let fig = inshape::__bench::plot::sensitivity_figure(
        &[PlotShaper::new("ei2", design.shaper_in_periods(), 0.0)],
        &SensitivityMarks::from_certificate(&design.certificate, &[]),
        &SensitivityRange::default(),
    );
    let got = structure(&plot::render_svg(&fig).unwrap());
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/snapshots/sensitivity_ei2.txt"
    );
    if std::env::var_os("INSHAPE_UPDATE_SNAPSHOTS").is_some() {
        std::fs::create_dir_all(std::path::Path::new(path).parent().unwrap()).unwrap();
        std::fs::write(path, &got).unwrap();
    }
    let want = std::fs::read_to_string(path)
        .expect("snapshot file (INSHAPE_UPDATE_SNAPSHOTS=1 writes it)");
    assert_eq!(got, want);
}

// ---------------------------------------------------------------------------
// Units, legends, colours and bands, checked on the drawn SVG.

mod common;

/// A numeric attribute of an SVG element.
fn attr(n: &roxmltree::Node, name: &str) -> f64 {
    n.attribute(name)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{name} of {n:?}"))
}

/// The legend frames (left, top, right, bottom): one per panel with a legend.
fn legend_frames(doc: &roxmltree::Document) -> Vec<(f64, f64, f64, f64)> {
    let frame = hex(inshape::__bench::consts::LEGEND_FRAME);
    doc.descendants()
        .filter(|n| n.has_tag_name("rect") && n.attribute("stroke") == Some(frame.as_str()))
        .map(|n| {
            let (x, y) = (attr(&n, "x"), attr(&n, "y"));
            (x, y, x + attr(&n, "width"), y + attr(&n, "height"))
        })
        .collect()
}

/// The vertices of every `<polyline>` (every drawn curve: legend samples
/// are boxes), with its stroke colour.
fn curves(doc: &roxmltree::Document) -> Vec<(String, Vec<(f64, f64)>)> {
    doc.descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .map(|n| {
            let pts = n
                .attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .filter_map(|p| {
                    let (x, y) = p.split_once(',')?;
                    Some((x.parse().ok()?, y.parse().ok()?))
                })
                .collect();
            (n.attribute("stroke").unwrap_or("").to_string(), pts)
        })
        .collect()
}

/// A point of a drawn curve, its segments sampled every 0.25 px, inside
/// a legend frame, if any.
fn legend_covers_a_curve(svg: &str) -> Option<(f64, f64)> {
    let doc = roxmltree::Document::parse(svg).unwrap();
    let frames = legend_frames(&doc);
    let inside = |p: (f64, f64)| {
        frames
            .iter()
            .any(|&(l, t, r, b)| p.0 >= l && p.0 <= r && p.1 >= t && p.1 <= b)
    };
    for (_, pts) in curves(&doc) {
        for w in pts.windows(2) {
            let (a, c) = (w[0], w[1]);
            let n = ((c.0 - a.0).hypot(c.1 - a.1) / 0.25).ceil().max(1.0) as usize;
            for k in 0..=n {
                let s = k as f64 / n as f64;
                let p = (a.0 + s * (c.0 - a.0), a.1 + s * (c.1 - a.1));
                if inside(p) {
                    return Some(p);
                }
            }
        }
    }
    None
}

/// Numeric tick labels centred under or over an axis, as (pixel x, value),
/// grouped by their pixel y (one group per horizontal axis), top first.
fn x_ticks(doc: &roxmltree::Document) -> Vec<Vec<(f64, f64)>> {
    let mut rows: std::collections::BTreeMap<i64, Vec<(f64, f64)>> = Default::default();
    for n in doc.descendants().filter(|n| {
        n.has_tag_name("text")
            && n.attribute("text-anchor") == Some("middle")
            && n.attribute("transform").is_none()
    }) {
        if let Ok(v) = n.text().unwrap_or("").trim().parse::<f64>() {
            rows.entry(attr(&n, "y") as i64)
                .or_default()
                .push((attr(&n, "x"), v));
        }
    }
    rows.into_values().filter(|r| r.len() >= 3).collect()
}

/// Least-squares line `pixel = a + b value` through tick labels.
fn fit(ticks: &[(f64, f64)]) -> (f64, f64) {
    let n = ticks.len() as f64;
    let (sx, sy) = ticks
        .iter()
        .fold((0.0, 0.0), |(a, b), &(p, v)| (a + v, b + p));
    let (mx, my) = (sx / n, sy / n);
    let sxx: f64 = ticks.iter().map(|&(_, v)| (v - mx).powi(2)).sum();
    let sxy: f64 = ticks.iter().map(|&(p, v)| (v - mx) * (p - my)).sum();
    let b = sxy / sxx;
    (my - b * mx, b)
}

#[test]
fn with_a_frequency_the_axis_is_in_hertz_and_ratio_1_sits_at_it() {
    // ei2 designed for 48.6 Hz at damping 0.05; plotted in Hz.
    let f0 = 48.6;
    let design = builtin(&BuiltinRequest::new(Family::Ei(2), f0).with_damping(0.05)).unwrap();
    let shaper = design.shaper_in_periods();
    let fig = inshape::__bench::plot::sensitivity_figure(
        &[PlotShaper::new("ei2", shaper.clone(), 0.05)],
        &SensitivityMarks::from_certificate(&design.certificate, &[]),
        &SensitivityRange {
            frequency_hz: Some(f0),
            ..Default::default()
        },
    );
    assert!(fig.x_label.contains("[Hz]"), "{}", fig.x_label);
    let top = fig.x2.as_ref().expect("the ratio is the top axis");
    assert!(top.label.contains("normalised frequency"));
    // Points are (f in Hz, 100 V) with V from eq. 1 at ratio f / f0.
    let (times, amps) = (shaper.times(), shaper.amplitudes());
    for &(f, v) in fig.series[0].points.iter().step_by(101) {
        let want = 100.0 * common::eq1(&times, &amps, 2.0 * PI * f / f0, 0.05);
        assert!(
            abs_diff_eq!(v, want, epsilon = 1e-9),
            "{f} Hz: {v} vs {want}"
        );
    }
    // The designed zero at ratio 1 is at 48.6 Hz.
    assert!(fig.markers[1]
        .points
        .iter()
        .any(|p| (p.0 - f0).abs() < 1e-6 && p.1 < 1e-6));

    let svg = plot::render_svg(&fig).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let rows = x_ticks(&doc);
    assert_eq!(rows.len(), 2, "a top and a bottom axis: {rows:?}");
    let (ratio_ticks, hz_ticks) = (&rows[0], &rows[1]);
    // Bottom ticks are in Hz: inside the plotted range (ratios 0.5-1.5 or so).
    let range = fig.x_range.unwrap();
    assert!(hz_ticks
        .iter()
        .all(|&(_, v)| v >= range.0 - 1e-9 && v <= range.1 + 1e-9));
    assert!(hz_ticks.iter().any(|&(_, v)| v > 20.0));
    // Each ratio tick r sits where the Hz axis reads 48.6 r (within 1.5 px:
    // plotters rounds both tick positions to whole pixels).
    let (a, b) = fit(hz_ticks);
    for &(px, r) in ratio_ticks {
        let hz_px = a + b * r * f0;
        assert!(
            (px - hz_px).abs() <= 1.5,
            "ratio {r} at {px}, {} Hz at {hz_px}",
            r * f0
        );
    }
    assert!(
        ratio_ticks.iter().any(|&(_, r)| r == 1.0),
        "{ratio_ticks:?}"
    );
}

#[test]
fn legends_never_cover_a_curve() {
    let d = |f, z| builtin(&BuiltinRequest::new(f, 1.0).with_damping(z)).unwrap();
    let (ei2, zvdd, ei) = (
        d(Family::Ei(2), 0.0),
        d(Family::Zvdd, 0.0),
        d(Family::Ei(1), 0.0),
    );
    let curves: Vec<PlotShaper> = [&ei2, &zvdd, &ei]
        .iter()
        .map(|x| PlotShaper::new(x.name.clone(), x.shaper_in_periods(), 0.0))
        .collect();
    let marks = SensitivityMarks::from_certificate(&ei2.certificate, &[]);
    let mut figures = Vec::new();
    for vmax in [None, Some(0.25), Some(1.0)] {
        for ratio in [None, Some((0.0, 2.0)), Some((0.5, 1.5))] {
            figures.push(inshape::__bench::plot::sensitivity_figure(
                &curves,
                &marks,
                &SensitivityRange {
                    ratio,
                    vibration_max: vmax,
                    ..Default::default()
                },
            ));
        }
    }
    // Every preferred corner, including the one the curves fill.
    for legend in [
        plot::LegendPosition::UpperLeft,
        plot::LegendPosition::UpperRight,
        plot::LegendPosition::LowerLeft,
        plot::LegendPosition::LowerRight,
        plot::LegendPosition::UpperMiddle,
    ] {
        let mut f = figures[4].clone();
        f.legend = legend;
        figures.push(f);
    }
    figures.push(inshape::__bench::plot::response_figure(&curves, None).unwrap());
    figures.push(inshape::__bench::plot::splane_figure(
        &curves,
        &[0.0, 0.1],
        (0.3, 1.7),
        Some(30.0),
    ));
    figures.push(sweep_of(21));
    let mut outside = 0;
    for fig in &figures {
        let svg = plot::render_svg(fig).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        assert_eq!(legend_frames(&doc).len(), 1, "{}: one legend", fig.title);
        if let Some(p) = legend_covers_a_curve(&svg) {
            panic!("{}: the legend covers a curve at {p:?}", fig.title);
        }
        let width: f64 = attr(&doc.root_element(), "width");
        if width > f64::from(fig.size.0) {
            outside += 1;
        }
    }
    // Some figures have no free corner: their legend went outside.
    assert!(outside >= 1 && outside < figures.len(), "{outside}");
}

/// The stiffness sweep of the paper's figure 8 (ei3 designed for k = 1)
/// with `runs` springs from k = 1 in steps of 0.1.
fn sweep_of(runs: usize) -> plot::Figure {
    let d = builtin(&BuiltinRequest::new(Family::Ei(3), 0.5 / PI)).unwrap();
    let command = inshape::sim::Command::step(1.0).unwrap().shaped(&d.shaper);
    let ks: Vec<f64> = (0..runs).map(|i| 1.0 + 0.1 * i as f64).collect();
    let sweep = inshape::sim::StiffnessSweep::run(1.0, 0.0, &ks, &command, 0.05).unwrap();
    plot::sweep_figure(&sweep, "sweep", "time  t  [s]")
}

/// Euclidean distance of two sRGB colours.
fn distance(a: plot::Rgb, b: plot::Rgb) -> f64 {
    let d = |x: u8, y: u8| f64::from(x) - f64::from(y);
    (d(a.0, b.0).powi(2) + d(a.1, b.1).powi(2) + d(a.2, b.2).powi(2)).sqrt()
}

#[test]
fn colours_never_repeat_in_a_figure() {
    // Any count: every pair at least 30 apart in sRGB (of 441), and never
    // a grey (greys are the figures' guide lines).
    for n in 1..=40 {
        let p = plot::palette(n);
        assert_eq!(p.len(), n);
        for (i, &a) in p.iter().enumerate() {
            assert!(a.0 != a.1 || a.1 != a.2, "{n}: grey {a:?}");
            for &b in &p[i + 1..] {
                assert!(distance(a, b) >= 30.0, "{n}: {a:?} and {b:?}");
            }
        }
    }
    let g = inshape::__bench::plot::greys(5);
    assert!(g.windows(2).all(|w| w[1].0 > w[0].0 + 20));

    // The simulate figure of 21 runs draws 21 distinct curve colours (it
    // repeated after 8).
    let svg = plot::render_svg(&sweep_of(21)).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert_eq!(curve_colours(&doc).len(), 21);

    // Sensitivity curves of 3 shapers at 8 dampings: 24 colours, plus the
    // limit's red.
    let ei2 = families::two_hump_ei(0.05).unwrap();
    let zvd = families::zvd(0.0).unwrap();
    let ei = families::ei(0.05).unwrap();
    let mut shapers = Vec::new();
    for s in [&ei2, &zvd, &ei] {
        for k in 0..8 {
            shapers.push(PlotShaper::new(format!("z{k}"), s.clone(), 0.02 * k as f64));
        }
    }
    let marks = SensitivityMarks {
        limit: Some(0.05),
        ..Default::default()
    };
    let fig =
        inshape::__bench::plot::sensitivity_figure(&shapers, &marks, &SensitivityRange::default());
    let svg = plot::render_svg(&fig).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert_eq!(curve_colours(&doc).len(), 25);
}

/// The distinct stroke colours of the curves (black is the axes').
fn curve_colours(doc: &roxmltree::Document) -> Vec<String> {
    let mut colours: Vec<String> = curves(doc)
        .into_iter()
        .map(|c| c.0)
        .filter(|c| c != "#000000")
        .collect();
    colours.sort();
    colours.dedup();
    colours
}

#[test]
fn a_band_over_a_damping_range_shows_its_edges() {
    // The spec's band: V <= 5 % over ratios [0.8, 1.2] and damping [0, 0.2].
    let spec: inshape::spec::Spec = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/specs/damping-band.toml"
    ))
    .unwrap()
    .parse()
    .unwrap();
    let context = plot::BandContext::of_spec(&spec);
    assert_eq!(
        context,
        [plot::BandContext {
            mode_ratio: 1.0,
            damping: [0.0, 0.2]
        }]
    );
    // Any shaper shows the marks; the curves at the band's edges are eq. 1
    // at damping 0 and 0.2.
    let zvd = families::zvd(0.1).unwrap();
    let marks = SensitivityMarks {
        limit: Some(0.05),
        bands: vec![inshape::__bench::plot::BandMark {
            ratio: [0.8, 1.2],
            limit: 0.05,
            damping: Some(context[0].damping),
        }],
        ..Default::default()
    };
    let fig = inshape::__bench::plot::sensitivity_figure(
        &[PlotShaper::new("zvd", zvd.clone(), 0.1)],
        &marks,
        &SensitivityRange::default(),
    );
    assert_eq!(fig.regions[0].x, (0.8, 1.2));
    assert_eq!(fig.notes[0].text, "\u{3b6} 0 to 0.2");
    assert_abs_diff_eq!(fig.notes[0].at.0, 1.0, epsilon = 1e-12);
    let (times, amps) = (zvd.times(), zvd.amplitudes());
    for z in [0.0, 0.2] {
        let label = format!("zvd at \u{3b6} = {z}");
        let s = fig
            .series
            .iter()
            .find(|s| s.label == label)
            .unwrap_or_else(|| panic!("{label} missing"));
        assert_eq!(s.style, LineStyle::Dashed);
        for &(r, v) in s.points.iter().step_by(89) {
            let want = 100.0 * common::eq1(&times, &amps, 2.0 * PI * r, z);
            assert!(abs_diff_eq!(v, want, epsilon = 1e-9), "{r}: {v} vs {want}");
        }
    }
    let svg = plot::render_svg(&fig).unwrap();
    let t = texts(&roxmltree::Document::parse(&svg).unwrap());
    for want in [
        "\u{3b6} 0 to 0.2",
        "zvd at \u{3b6} = 0",
        "zvd at \u{3b6} = 0.2",
        "bands",
    ] {
        assert!(t.iter().any(|x| x == want), "{want} missing: {t:?}");
    }
}

// ---------------------------------------------------------------------------
// The tune figure, on the shipped recording.

/// The shipped recording, measured and tuned once.
fn tuned() -> &'static (
    inshape::tune::Measured,
    inshape::__bench::tune::result::TuneResult,
) {
    static T: std::sync::OnceLock<(
        inshape::tune::Measured,
        inshape::__bench::tune::result::TuneResult,
    )> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        let path = std::path::PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/raw_data_x_synthetic.csv.gz"
        ));
        let measured = inshape::__bench::tune::measured::load(
            &[path],
            None,
            None,
            &inshape::tune::input::Columns::default(),
        )
        .unwrap();
        let result = inshape::tune::tune(
            &measured.datasets,
            measured.peaks.clone(),
            &inshape::tune::TuneOptions::default(),
            &inshape::RunOptions::default(),
        )
        .unwrap();
        (measured, result)
    })
}

/// `max_zeta V(f, zeta) psd` from eq. 1 written out (`common::eq1`, the
/// last impulse's clock) over the test dampings 0.075, 0.1 and 0.15.
fn shaped_by_eq1(c: &inshape::__bench::tune::result::Candidate, f: f64, psd: f64) -> f64 {
    let times: Vec<f64> = c.shaper.impulses.iter().map(|i| i.time).collect();
    let amps: Vec<f64> = c.shaper.impulses.iter().map(|i| i.amplitude).collect();
    let sum: f64 = amps.iter().sum();
    [0.075, 0.1, 0.15]
        .iter()
        .map(|&z| common::eq1(&times, &amps, 2.0 * PI * f, z) / sum)
        .fold(0.0, f64::max)
        * psd
}

#[test]
fn tune_figure_draws_the_result() {
    let (measured, result) = tuned();
    let panels = inshape::__bench::plot::tune_figure(result, measured).unwrap();
    let (top, bottom) = (&panels[0], &panels[1]);
    let spectrum = &measured.datasets[0];
    let chosen = result.recommendation();
    // Titles name the file and the axis.
    for p in &panels {
        assert!(
            p.title.contains("raw_data_x_synthetic.csv.gz, axis x"),
            "{}",
            p.title
        );
    }

    // Top: the scored PSD as measured, in Hz up to 200 Hz.
    assert!(top.x_label.contains("[Hz]"));
    let psd = top.series.iter().find(|s| s.label == "psd_xyz").unwrap();
    for (&(f, v), (&g, &w)) in psd
        .points
        .iter()
        .zip(spectrum.frequency_hz.iter().zip(&spectrum.psd))
    {
        assert_eq!((f, v), (g, w));
    }
    assert!(psd.points.last().unwrap().0 <= 200.0);
    // The single axes, lighter (thin), sum to psd_xyz.
    let axes: Vec<&plot::Series> = ["psd_x", "psd_y", "psd_z"]
        .iter()
        .map(|l| top.series.iter().find(|s| s.label == *l).unwrap())
        .collect();
    assert!(axes.iter().all(|s| s.style == LineStyle::Thin));
    for k in (0..psd.points.len()).step_by(13) {
        let sum: f64 = axes.iter().map(|s| s.points[k].1).sum();
        assert!((sum - psd.points[k].1).abs() <= 1e-9 * psd.points[k].1.max(1.0));
    }
    // After the recommended shaper: eq. 1 times the PSD, at sample bins.
    let after = top
        .series
        .iter()
        .find(|s| s.label.starts_with("after "))
        .unwrap();
    assert!(after.label.contains(&chosen.name));
    for &(f, v) in after.points.iter().step_by(7) {
        let k = spectrum.frequency_hz.iter().position(|&g| g == f).unwrap();
        let want = shaped_by_eq1(chosen, f, spectrum.psd[k]);
        assert!(
            (v - want).abs() <= 1e-9 * want.max(1e-300),
            "{f} Hz: {v} vs {want}"
        );
    }
    // One V(f) curve per candidate on the right axis: eq. 1 with psd 1.
    let curves: Vec<&plot::Series> = top
        .series
        .iter()
        .filter(|s| s.axis == plot::YAxis::Right)
        .collect();
    assert_eq!(curves.len(), result.candidates.len());
    for (s, c) in curves.iter().zip(&result.candidates) {
        assert!(s.label.starts_with(&c.name), "{} vs {}", s.label, c.name);
        for &(f, v) in s.points.iter().step_by(50) {
            assert!(
                (v - shaped_by_eq1(c, f, 1.0)).abs() < 1e-12,
                "{}: {f}",
                c.name
            );
        }
    }
    // Peaks at the result's frequencies, labelled.
    let marks = &top.markers[0];
    assert_eq!(marks.points.len(), result.peaks.len());
    for (m, p) in marks.points.iter().zip(&result.peaks) {
        assert_eq!(m.0, p.frequency_hz);
        assert!(top
            .notes
            .iter()
            .any(|n| n.text == format!("{:.1} Hz", p.frequency_hz)));
    }
    // Colours never repeat among a panel's labelled curves.
    for panel in [top, bottom] {
        let mut colours: Vec<plot::Rgb> = panel
            .series
            .iter()
            .filter(|s| !s.label.is_empty())
            .map(|s| s.color.unwrap())
            .collect();
        let n = colours.len();
        colours.sort_by_key(|c| (c.0, c.1, c.2));
        colours.dedup();
        assert_eq!(colours.len(), n, "{}", panel.title);
    }

    // Bottom: the Pareto front as the result reports it, by smoothing.
    let front = &bottom.series[0];
    let mut want: Vec<(f64, f64)> = result
        .pareto
        .iter()
        .map(|c| (c.smoothing_mm, 100.0 * c.vibrations))
        .collect();
    want.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(front.points, want);
    let fixed: Vec<&plot::Markers> = bottom
        .markers
        .iter()
        .filter(|m| m.shape == plot::MarkerShape::Cross)
        .collect();
    assert_eq!(fixed.len(), result.candidates.len() - 1);
    // Each family's cross at its vibrations, with its max_accel, and an
    // open circle of its colour at its V_c, joined by a dashed line.
    let families: Vec<_> = result
        .candidates
        .iter()
        .filter(|c| c.frequency_hz.is_some())
        .collect();
    for (m, c) in fixed.iter().zip(&families) {
        assert_eq!(m.points, [(c.smoothing_mm, 100.0 * c.vibrations)]);
        assert!(
            m.label
                .contains(&format!("max_accel {:.0}", c.max_accel_mm_s2)),
            "{}",
            m.label
        );
        let vc = (c.smoothing_mm, 100.0 * c.vibrations_centroid);
        assert!(bottom
            .markers
            .iter()
            .any(|o| o.shape == plot::MarkerShape::Circle
                && o.color == m.color
                && o.points == [vc]));
        assert!(bottom
            .series
            .iter()
            .any(|s| s.color == Some(m.color) && s.points == [m.points[0], vc]));
    }
    // The recommendation: a ring, first, so the markers at its point are
    // drawn over it.
    let rec = &bottom.markers[0];
    assert_eq!(rec.shape, plot::MarkerShape::Ring);
    assert!(rec.label.starts_with("recommended: ") && rec.label.contains(&chosen.name));
    assert_eq!(
        rec.points,
        [(chosen.smoothing_mm, 100.0 * chosen.vibrations)]
    );
    // The zoomed panel: the same front with the vibration axis from 0 to
    // 1.5 times the larger of the fixed pick's and the recommendation's
    // vibrations (at least 2 %), drawn when the full axis reaches more than
    // three times that.
    let top_pct = (150.0 * result.fixed_pick.vibrations.max(chosen.vibrations)).max(2.0);
    let full_top = bottom.y_range.unwrap().1;
    assert_eq!(panels.len(), if full_top > 3.0 * top_pct { 3 } else { 2 });
    if let Some(zoom) = panels.get(2) {
        assert_eq!(zoom.y_range, Some((0.0, top_pct)));
        assert_eq!(zoom.series[0].points, front.points);
        let (x0, x1) = zoom.x_range.unwrap();
        for &(s, v) in &front.points {
            assert!(v > top_pct || (x0..=x1).contains(&s), "{s} mm, {v} %");
        }
    }
}

#[test]
fn tune_svg_has_hertz_ticks_peaks_and_the_front_where_the_numbers_say() {
    let (measured, result) = tuned();
    let panels = inshape::__bench::plot::tune_figure(result, measured).unwrap();
    let svg = plot::render_svg_panels(&panels).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let top_height = f64::from(panels[0].size.1);
    // The top panel's frequency axis: ticks 0, 20, ... in Hz.
    let rows = x_ticks(&doc);
    let hz = rows
        .iter()
        .find(|r| r.iter().all(|&(_, v)| v >= 0.0) && r.iter().any(|&(_, v)| v >= 100.0))
        .expect("a tick row in Hz");
    let (a, b) = fit(hz);
    // Peak triangles (polygons) centred on the reported frequencies.
    let triangles: Vec<f64> = doc
        .descendants()
        .filter(|n| n.has_tag_name("polygon"))
        .filter_map(|n| {
            let xs: Vec<f64> = n
                .attribute("points")?
                .split_whitespace()
                .filter_map(|p| p.split_once(',')?.0.parse().ok())
                .collect();
            Some(xs.iter().sum::<f64>() / xs.len() as f64)
        })
        .collect();
    for p in &result.peaks {
        let px = a + b * p.frequency_hz;
        assert!(
            triangles.iter().any(|&t| (t - px).abs() <= 1.5),
            "peak {} Hz at {px}: {triangles:?}",
            p.frequency_hz
        );
    }
    // The Pareto front's polyline, read back through the bottom panel's
    // ticks, is at the result's (smoothing, vibrations).
    let custom = panels[1].series[0].color.unwrap();
    let (_, front) = curves(&doc)
        .into_iter()
        .find(|(c, pts)| *c == hex(custom) && pts.iter().all(|p| p.1 > top_height))
        .expect("the front's polyline");
    let smoothing_row = rows
        .iter()
        .find(|r| r.iter().all(|&(px, _)| px >= 0.0) && r.iter().all(|&(_, v)| v < 1.0))
        .expect("the smoothing ticks");
    let (ax, bx) = fit(smoothing_row);
    let bottom_end = top_height + f64::from(panels[1].size.1);
    let y_ticks: Vec<(f64, f64)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text") && n.attribute("text-anchor") == Some("end"))
        .filter(|n| attr(n, "y") > top_height && attr(n, "y") < bottom_end)
        .filter_map(|n| Some((attr(&n, "y"), n.text()?.trim().parse().ok()?)))
        .collect();
    let (ay, by) = fit(&y_ticks);
    let mut want: Vec<(f64, f64)> = result
        .pareto
        .iter()
        .map(|c| (c.smoothing_mm, 100.0 * c.vibrations))
        .collect();
    want.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(front.len(), want.len());
    for (&(px, py), &(s, v)) in front.iter().zip(&want) {
        assert!((px - (ax + bx * s)).abs() <= 1.5, "smoothing {s} at {px}");
        assert!(
            (py - (ay + by * v)).abs() <= 1.5,
            "vibrations {v} % at {py}"
        );
    }
    // No legend covers a curve; the top panel's curve colours are distinct
    // (one per series).
    assert_eq!(legend_frames(&doc).len(), panels.len());
    assert!(legend_covers_a_curve(&svg).is_none());
    // Nor a marker: crosses (pairs of <line>) inside a frame are its samples,
    // at the frame's left.
    for n in doc.descendants().filter(|n| n.has_tag_name("line")) {
        let stroke = n.attribute("stroke").unwrap_or("");
        if stroke == "#000000" || n.attribute("stroke-width") != Some("2") {
            continue;
        }
        let c = (
            0.5 * (attr(&n, "x1") + attr(&n, "x2")),
            0.5 * (attr(&n, "y1") + attr(&n, "y2")),
        );
        for (l, t, r, b) in legend_frames(&doc) {
            let inside = c.0 >= l && c.0 <= r && c.1 >= t && c.1 <= b;
            assert!(
                !inside || c.0 - l <= 34.0,
                "a marker at {c:?} under a legend"
            );
        }
    }
    let top_colours: std::collections::BTreeSet<String> = curves(&doc)
        .into_iter()
        .filter(|(c, pts)| c != "#000000" && pts.iter().all(|p| p.1 < top_height))
        .map(|c| c.0)
        .collect();
    assert_eq!(top_colours.len(), panels[0].series.len());
}

/// `v` at `x` by straight lines between the bins `f` (sorted).
fn psd_at(f: &[f64], v: &[f64], x: f64) -> f64 {
    let k = f.partition_point(|&a| a < x).clamp(1, f.len() - 1);
    let t = (x - f[k - 1]) / (f[k] - f[k - 1]);
    v[k - 1] + t * (v[k] - v[k - 1])
}

#[test]
fn a_tune_of_both_axes_draws_each_axis_then_the_shared_shaper() {
    use inshape::tune::{self, Firmware, TuneOptions, TuneRequest};
    let files = ["x", "y"]
        .iter()
        .map(|a| {
            let path = std::path::PathBuf::from(format!(
                "{}/tests/data/calibration_data_{a}_synthetic.csv",
                env!("CARGO_MANIFEST_DIR")
            ));
            tune::input::read_file(&path, &Default::default()).unwrap()
        })
        .collect();
    // RepRapFirmware shapes every axis with one shaper: the report has it.
    let request = TuneRequest::new(TuneOptions::default().with_firmware(Firmware::Rrf));
    let report = tune::run_files(files, &request, &inshape::RunOptions::default()).unwrap();
    let shared = report.shared.as_ref().expect("rrf gives a shared shaper");
    let groups = plot::tune_report_figure(&report).unwrap();
    assert_eq!(groups.len(), 3);
    for (panels, axis) in groups.iter().zip(["axis x", "axis y"]) {
        assert!(panels.iter().all(|p| p.title.contains(axis)), "{axis}");
    }
    let top = &groups[2][0];
    assert!(
        top.title.contains("one shaper for every axis"),
        "{}",
        top.title
    );
    // Both axes' spectra, and the shared result's recommendation.
    let datasets = &shared.measured.datasets;
    assert_eq!(datasets.len(), 2);
    let chosen = shared.result.recommendation();
    assert!(top
        .series
        .iter()
        .any(|s| s.label.starts_with("after ") && s.label.contains(&chosen.name)));
    // Each peak sits on the spectrum of its own axis (y's peaks index the
    // second dataset), read off the bins directly.
    let marks = top
        .markers
        .iter()
        .find(|m| m.label == "identified peaks")
        .unwrap();
    assert_eq!(marks.points.len(), shared.result.peaks.len());
    assert!(shared.result.peaks.iter().any(|p| p.dataset == 1));
    for (m, p) in marks.points.iter().zip(&shared.result.peaks) {
        let d = &datasets[p.dataset];
        let want = psd_at(&d.frequency_hz, &d.psd, p.frequency_hz);
        assert_eq!(m.0, p.frequency_hz);
        assert!((m.1 - want).abs() <= 1e-9 * want, "{m:?} vs {want}");
    }
}
