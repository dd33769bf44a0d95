//! Figures as plain data: line series, markers, shaded regions, arrows and
//! labelled axes, in any coordinates.

use plotters::prelude::*;

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Black.
    pub const BLACK: Rgb = Rgb(0, 0, 0);
    /// Mid grey, for guides.
    pub const GREY: Rgb = Rgb(120, 120, 120);
    /// Red, for limits.
    pub const RED: Rgb = Rgb(200, 30, 30);

    pub(super) fn color(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}

/// Colours given to up to eight series without one, in order (the
/// colour-blind friendly Okabe-Ito set without its black and yellow, plus
/// two of ColorBrewer's Dark2): none is a grey, black or the limit red.
pub(crate) const PALETTE: [Rgb; 8] = [
    Rgb(0, 114, 178),
    Rgb(213, 94, 0),
    Rgb(0, 158, 115),
    Rgb(204, 121, 167),
    Rgb(86, 180, 233),
    Rgb(230, 159, 0),
    Rgb(117, 112, 179),
    Rgb(166, 118, 29),
];

/// `n` distinct colours: a colour-blind friendly palette for up to eight, otherwise pairs of a
/// dark and a light shade of evenly spaced hues (`ceil(n / 2)` hues), so no
/// colour repeats in a figure of any size.
pub fn palette(n: usize) -> Vec<Rgb> {
    if n <= PALETTE.len() {
        return PALETTE[..n].to_vec();
    }
    let hues = n.div_ceil(2);
    (0..n)
        .map(|k| {
            // Start at 210° (blue, as the palette does).
            let hue = (210.0 + 360.0 * (k / 2) as f64 / hues as f64) % 360.0;
            let lightness = if k % 2 == 0 { 0.36 } else { 0.62 };
            hsl(hue, 0.80, lightness)
        })
        .collect()
}

/// `n` distinct greys from dark (90) to light (200), for guide lines.
pub fn greys(n: usize) -> Vec<Rgb> {
    (0..n)
        .map(|k| {
            let g = if n > 1 {
                90.0 + 110.0 * k as f64 / (n - 1) as f64
            } else {
                100.0
            };
            let g = g.round() as u8;
            Rgb(g, g, g)
        })
        .collect()
}

/// sRGB of hue (degrees), saturation and lightness (fractions).
fn hsl(hue: f64, s: f64, l: f64) -> Rgb {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let h = hue / 60.0;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let byte = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    Rgb(byte(r), byte(g), byte(b))
}

/// How a line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineStyle {
    /// Solid, 2 px.
    Solid,
    /// Dashed, 2 px.
    Dashed,
    /// Thin solid guide line, 1 px.
    Thin,
}

/// The y axis a series is drawn against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum YAxis {
    /// The left (primary) axis.
    #[default]
    Left,
    /// The right axis ([`Figure::y2`], which must have its own range).
    Right,
}

/// A polyline with a legend label (empty: no legend entry).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points in data coordinates.
    pub points: Vec<(f64, f64)>,
    /// Stroke.
    pub style: LineStyle,
    /// Colour; `None` takes a colour of [`palette`], distinct from every
    /// other series without one.
    pub color: Option<Rgb>,
    /// The y axis its points refer to.
    pub axis: YAxis,
}

impl Series {
    /// A solid series in the next palette colour.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: LineStyle::Solid,
            color: None,
            axis: YAxis::Left,
        }
    }

    /// The same series drawn against the right axis.
    pub fn on_right(mut self) -> Self {
        self.axis = YAxis::Right;
        self
    }

    /// The same series with another stroke.
    pub fn styled(mut self, style: LineStyle) -> Self {
        self.style = style;
        self
    }

    /// The same series in a fixed colour.
    pub fn colored(mut self, color: Rgb) -> Self {
        self.color = Some(color);
        self
    }
}

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerShape {
    /// A large open circle, drawn under the markers it may share a point
    /// with (a highlighted choice).
    Ring,
    /// Open circle.
    Circle,
    /// Filled triangle.
    Triangle,
    /// Cross (x).
    Cross,
    /// Filled circle, larger: a highlighted point.
    Dot,
}

/// A set of markers with one legend entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Markers {
    /// Legend text.
    pub label: String,
    /// Positions in data coordinates.
    pub points: Vec<(f64, f64)>,
    /// Shape.
    pub shape: MarkerShape,
    /// Colour.
    pub color: Rgb,
}

/// A shaded rectangle (e.g. a tolerance band: ratios by `[0, limit]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Legend text.
    pub label: String,
    /// x extent.
    pub x: (f64, f64),
    /// y extent.
    pub y: (f64, f64),
    /// Fill colour (drawn translucent).
    pub color: Rgb,
}

/// An arrow from `from` to `to` with a text label at its head.
#[derive(Debug, Clone, PartialEq)]
pub struct Arrow {
    /// Text next to the head (may be empty).
    pub label: String,
    /// Legend text (empty: no legend entry).
    pub legend: String,
    /// Tail.
    pub from: (f64, f64),
    /// Head.
    pub to: (f64, f64),
    /// Colour.
    pub color: Rgb,
}

/// A text at a point of the data (e.g. a peak's frequency), centred above it.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    /// The text.
    pub text: String,
    /// The point it labels, in data coordinates of the left axis.
    pub at: (f64, f64),
    /// Colour.
    pub color: Rgb,
}

/// Where the legend should go. The legend never covers what is drawn: if
/// the preferred place would cover a curve, a marker, a region, an arrow or
/// a note, the first free corner is taken instead (upper right, upper
/// left, lower right, lower left), and if none is free the legend goes
/// outside, right of the plot (the figure grows wider).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPosition {
    /// Top right corner.
    UpperRight,
    /// Top left corner.
    UpperLeft,
    /// Top centre.
    UpperMiddle,
    /// Bottom right corner.
    LowerRight,
    /// Bottom left corner.
    LowerLeft,
    /// Outside, right of the plot.
    Outside,
}

/// How a secondary axis (top for x, right for y) reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxisScale {
    /// The primary axis's values times this positive factor: the same data
    /// in another unit (e.g. Hz on the bottom, ratio to the mode on top).
    Linked(f64),
    /// Its own range; series on [`YAxis::Right`] are drawn against it.
    Range(f64, f64),
}

/// A secondary axis: its title and how it reads.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondaryAxis {
    /// Axis title, with units.
    pub label: String,
    /// Values.
    pub scale: AxisScale,
}

/// A 2-D figure: everything [`render_svg`](super::render_svg) needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Caption above the plot.
    pub title: String,
    /// x axis title, with units.
    pub x_label: String,
    /// y axis title, with units.
    pub y_label: String,
    /// x range; `None`: the data's extent.
    pub x_range: Option<(f64, f64)>,
    /// y range; `None`: the data's extent.
    pub y_range: Option<(f64, f64)>,
    /// Line series, drawn in order (clipped to the ranges).
    pub series: Vec<Series>,
    /// Marker sets, drawn over the series.
    pub markers: Vec<Markers>,
    /// Shaded regions, drawn under everything.
    pub regions: Vec<Region>,
    /// Arrows, drawn over the series.
    pub arrows: Vec<Arrow>,
    /// Texts at points, drawn over everything else.
    pub notes: Vec<Note>,
    /// The top axis, if any.
    pub x2: Option<SecondaryAxis>,
    /// The right axis, if any.
    pub y2: Option<SecondaryAxis>,
    /// Legend placement.
    pub legend: LegendPosition,
    /// Make one unit of x as long as one unit of y (widening a range).
    pub equal_aspect: bool,
    /// Width and height in pixels.
    pub size: (u32, u32),
}

impl Figure {
    /// An empty figure of 800 x 560 pixels with the given titles.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_range: None,
            y_range: None,
            series: Vec::new(),
            markers: Vec::new(),
            regions: Vec::new(),
            arrows: Vec::new(),
            notes: Vec::new(),
            x2: None,
            y2: None,
            legend: LegendPosition::UpperRight,
            equal_aspect: false,
            size: (800, 560),
        }
    }

    /// The same figure with x re-expressed in another unit, `x' = factor x`
    /// (titled `label`); the old unit becomes the top axis.
    pub fn with_x_unit(mut self, factor: f64, label: impl Into<String>) -> Self {
        self.scale(Dim::X, factor);
        self.x_range = self.x_range.map(|(a, b)| (a * factor, b * factor));
        let old = std::mem::replace(&mut self.x_label, label.into());
        self.x2 = Some(SecondaryAxis {
            label: old,
            scale: AxisScale::Linked(1.0 / factor),
        });
        self
    }

    /// The same figure with y re-expressed in another unit, `y' = factor y`
    /// (titled `label`); the old unit becomes the right axis (replacing any).
    pub fn with_y_unit(mut self, factor: f64, label: impl Into<String>) -> Self {
        self.scale(Dim::Y, factor);
        self.y_range = self.y_range.map(|(a, b)| (a * factor, b * factor));
        let old = std::mem::replace(&mut self.y_label, label.into());
        self.y2 = Some(SecondaryAxis {
            label: old,
            scale: AxisScale::Linked(1.0 / factor),
        });
        self
    }

    /// Multiplies one coordinate of all the data by `factor` (y only of
    /// what refers to the left axis).
    fn scale(&mut self, dim: Dim, factor: f64) {
        let f = |p: &mut (f64, f64)| match dim {
            Dim::X => p.0 *= factor,
            Dim::Y => p.1 *= factor,
        };
        self.series
            .iter_mut()
            .filter(|s| dim == Dim::X || s.axis == YAxis::Left)
            .flat_map(|s| s.points.iter_mut())
            .for_each(f);
        self.markers
            .iter_mut()
            .flat_map(|m| m.points.iter_mut())
            .for_each(f);
        for a in &mut self.arrows {
            f(&mut a.from);
            f(&mut a.to);
        }
        self.notes.iter_mut().for_each(|n| f(&mut n.at));
        for r in &mut self.regions {
            let (mut lo, mut hi) = ((r.x.0, r.y.0), (r.x.1, r.y.1));
            f(&mut lo);
            f(&mut hi);
            (r.x, r.y) = ((lo.0, hi.0), (lo.1, hi.1));
        }
    }
}

/// A coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dim {
    X,
    Y,
}
