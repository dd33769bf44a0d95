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

/// Colours given to series without one, in order (colour-blind friendly).
pub const PALETTE: [Rgb; 8] = [
    Rgb(0, 114, 178),
    Rgb(213, 94, 0),
    Rgb(0, 158, 115),
    Rgb(204, 121, 167),
    Rgb(86, 180, 233),
    Rgb(230, 159, 0),
    Rgb(100, 100, 100),
    Rgb(240, 228, 66),
];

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

/// A polyline with a legend label (empty: no legend entry).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points in data coordinates.
    pub points: Vec<(f64, f64)>,
    /// Stroke.
    pub style: LineStyle,
    /// Colour; `None` takes the next palette colour.
    pub color: Option<Rgb>,
}

impl Series {
    /// A solid series in the next palette colour.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: LineStyle::Solid,
            color: None,
        }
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
    /// Open circle.
    Circle,
    /// Filled triangle.
    Triangle,
    /// Cross (x).
    Cross,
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

/// Where the legend goes.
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
            legend: LegendPosition::UpperRight,
            equal_aspect: false,
            size: (800, 560),
        }
    }
}
