//! Where a figure's legend goes: its size from its entries, and the first
//! corner of the plot where it covers nothing drawn (pixel geometry, no
//! drawing; `svg.rs` draws what this decides).

use super::clip::{clip_segment, within};
use super::figure::{Figure, LegendPosition};

/// Estimated width of one legend character, px (sans-serif averages about
/// half an em; the estimate errs wide so text stays inside its box).
pub(super) const LEGEND_CHAR: f64 = 7.0;
/// Height of one legend row, px.
pub(super) const LEGEND_ROW: i32 = 20;
/// Padding inside the legend box, px.
pub(super) const LEGEND_PAD: i32 = 8;
/// Width of an entry's sample (line, box or marker), px.
pub(super) const LEGEND_SAMPLE: i32 = 24;
/// Gap between the plot and a corner legend, px.
pub(super) const LEGEND_GAP: i32 = 10;

/// Where the legend is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Placement {
    /// Inside the plot, top-left corner at this pixel of the panel.
    Inside(i32, i32),
    /// Right of the plot in a strip this wide.
    Outside(u32),
}

/// A legend's layout, px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct LegendBox {
    pub(super) width: i32,
    pub(super) height: i32,
    /// Entries per column.
    pub(super) rows: i32,
    /// Width of one column.
    pub(super) column: i32,
}

/// The layout of a legend whose entries' labels have `labels` characters,
/// at most `max_height` px tall (more columns when one is not enough).
pub(super) fn legend_box(labels: &[usize], max_height: i32) -> LegendBox {
    let n = labels.len().max(1) as i32;
    let fit = ((max_height - 2 * LEGEND_PAD) / LEGEND_ROW).clamp(1, n);
    let columns = (n + fit - 1) / fit;
    let rows = (n + columns - 1) / columns;
    let chars = labels.iter().copied().max().unwrap_or(0);
    let column = LEGEND_SAMPLE + 8 + (chars as f64 * LEGEND_CHAR).ceil() as i32 + LEGEND_PAD;
    LegendBox {
        width: LEGEND_PAD + columns * column,
        height: 2 * LEGEND_PAD + rows * LEGEND_ROW - 4,
        rows,
        column,
    }
}

/// The plot area of a figure's chart, in pixels of its panel.
pub(super) struct PlotRect {
    /// Left, top, right, bottom.
    pub(super) bounds: (i32, i32, i32, i32),
    pub(super) x: (f64, f64),
    pub(super) y: (f64, f64),
}

impl PlotRect {
    /// The pixel of a point in left-axis data coordinates.
    pub(super) fn map(&self, (px, py): (f64, f64)) -> (f64, f64) {
        let (l, t, r, b) = self.bounds;
        (
            f64::from(l) + (px - self.x.0) / (self.x.1 - self.x.0) * f64::from(r - l),
            f64::from(b) - (py - self.y.0) / (self.y.1 - self.y.0) * f64::from(b - t),
        )
    }
}

/// Drawn geometry in pixels, for the legend's free-space test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Shape {
    /// A stroke from one point to another, this many px wide on each side.
    Segment((f64, f64), (f64, f64), f64),
    /// A marker of this radius.
    Point((f64, f64), f64),
    /// A box: left, top, right, bottom.
    Box(f64, f64, f64, f64),
}

impl Shape {
    /// Whether it reaches into `frame` (left, top, right, bottom).
    pub(super) fn hits(&self, (l, t, r, b): (f64, f64, f64, f64)) -> bool {
        match *self {
            Shape::Segment(a, c, w) => clip_segment(a, c, (l - w, r + w), (t - w, b + w)).is_some(),
            Shape::Point((x, y), rad) => {
                x + rad >= l && x - rad <= r && y + rad >= t && y - rad <= b
            }
            Shape::Box(x0, y0, x1, y1) => x1 >= l && x0 <= r && y1 >= t && y0 <= b,
        }
    }
}

/// Everything drawn inside the plot, in pixels: the clipped line `pieces`
/// (left-axis data coordinates) and the figure's markers, regions and
/// arrows (notes are placed clear of these, see `labels.rs`).
pub(super) fn occupied<'a>(
    figure: &Figure,
    pieces: impl IntoIterator<Item = &'a Vec<(f64, f64)>>,
    plot: &PlotRect,
) -> Vec<Shape> {
    let (x, y) = (plot.x, plot.y);
    let mut shapes = Vec::new();
    for piece in pieces {
        let px: Vec<(f64, f64)> = piece.iter().map(|&p| plot.map(p)).collect();
        shapes.extend(px.windows(2).map(|w| Shape::Segment(w[0], w[1], 1.5)));
    }
    for m in &figure.markers {
        for &p in m.points.iter().filter(|&&p| within(p, x, y)) {
            shapes.push(Shape::Point(plot.map(p), 8.0));
        }
    }
    for r in &figure.regions {
        let clamp = |v: f64, (lo, hi): (f64, f64)| v.clamp(lo, hi);
        let a = plot.map((clamp(r.x.0, x), clamp(r.y.0, y)));
        let b = plot.map((clamp(r.x.1, x), clamp(r.y.1, y)));
        shapes.push(Shape::Box(
            a.0.min(b.0),
            a.1.min(b.1),
            a.0.max(b.0),
            a.1.max(b.1),
        ));
    }
    for a in &figure.arrows {
        let (from, to) = (plot.map(a.from), plot.map(a.to));
        shapes.push(Shape::Segment(from, to, 2.0));
        if !a.label.is_empty() {
            let w = a.label.chars().count() as f64 * LEGEND_CHAR;
            shapes.push(Shape::Box(to.0 - w, to.1 - 20.0, to.0 + w, to.1 + 20.0));
        }
    }
    shapes
}

/// The top-left pixel of `legend` in the `preferred` corner of the plot if
/// it fits there and covers none of `occupied`, else in the first such
/// corner of upper right, upper left, lower right, lower left; None when
/// no corner is free (the legend goes outside).
pub(super) fn free_corner(
    preferred: LegendPosition,
    plot: &PlotRect,
    legend: LegendBox,
    occupied: &[Shape],
) -> Option<(i32, i32)> {
    let (l, t, r, b) = plot.bounds;
    let (w, h) = (legend.width, legend.height);
    let corner = |pos: LegendPosition| match pos {
        LegendPosition::UpperRight => (r - LEGEND_GAP - w, t + LEGEND_GAP),
        LegendPosition::UpperLeft => (l + LEGEND_GAP, t + LEGEND_GAP),
        LegendPosition::UpperMiddle => ((l + r - w) / 2, t + LEGEND_GAP),
        LegendPosition::LowerRight => (r - LEGEND_GAP - w, b - LEGEND_GAP - h),
        LegendPosition::LowerLeft | LegendPosition::Outside => (l + LEGEND_GAP, b - LEGEND_GAP - h),
    };
    let order = [
        preferred,
        LegendPosition::UpperRight,
        LegendPosition::UpperLeft,
        LegendPosition::LowerRight,
        LegendPosition::LowerLeft,
    ];
    order.into_iter().map(corner).find(|&(x, y)| {
        let fits = x >= l && y >= t && x + w <= r && y + h <= b;
        // A margin of 3 px keeps strokes and marker edges off the frame.
        let frame = (
            f64::from(x - 3),
            f64::from(y - 3),
            f64::from(x + w + 3),
            f64::from(y + h + 3),
        );
        fits && occupied.iter().all(|s| !s.hits(frame))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 600 x 400 px plot at (80, 40) over data [0, 10] x [0, 1].
    fn plot() -> PlotRect {
        PlotRect {
            bounds: (80, 40, 680, 440),
            x: (0.0, 10.0),
            y: (0.0, 1.0),
        }
    }

    /// Whether a stroke of half-width `w` from `a` to `c` reaches into
    /// `frame`, by sampling the segment densely (the reference for `hits`).
    fn sampled_hit(
        a: (f64, f64),
        c: (f64, f64),
        w: f64,
        (l, t, r, b): (f64, f64, f64, f64),
    ) -> bool {
        (0..=20_000).any(|k| {
            let s = k as f64 / 20_000.0;
            let (x, y) = (a.0 + s * (c.0 - a.0), a.1 + s * (c.1 - a.1));
            x >= l - w && x <= r + w && y >= t - w && y <= b + w
        })
    }

    #[test]
    fn the_legend_box_stays_below_its_height_with_more_columns() {
        for n in 1..40 {
            let labels = vec![12; n];
            for max_height in [0, 40, 100, 250, 1000] {
                let legend = legend_box(&labels, max_height);
                // Every entry has a cell.
                assert!(legend.rows * (legend.width - LEGEND_PAD) / legend.column >= n as i32);
                // One row always; beyond that, within the height given.
                if max_height >= 2 * LEGEND_PAD + LEGEND_ROW {
                    assert!(legend.height <= max_height, "{n} entries, {max_height} px");
                } else {
                    assert_eq!(legend.rows, 1);
                }
            }
        }
        // The widest label sets the column: 20 characters of 7 px.
        let legend = legend_box(&[3, 20, 5], 1000);
        assert_eq!(legend.column, LEGEND_SAMPLE + 8 + 140 + LEGEND_PAD);
        assert_eq!(legend.rows, 3);
    }

    #[test]
    fn segment_hits_agree_with_dense_sampling() {
        let frame = (300.0, 100.0, 400.0, 180.0);
        let mut seed = 7u64;
        let mut next = || {
            // A fixed linear congruential sequence over the panel.
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 700.0
        };
        for _ in 0..2000 {
            let (a, c) = ((next(), next() * 0.7), (next(), next() * 0.7));
            let hit = Shape::Segment(a, c, 1.5).hits(frame);
            // Sampling decides unless the stroke grazes the frame (within
            // the 0.05 px between samples).
            let (inner, outer) = (sampled_hit(a, c, 1.4, frame), sampled_hit(a, c, 1.6, frame));
            if inner == outer {
                assert_eq!(hit, inner, "{a:?} {c:?}");
            }
        }
    }

    #[test]
    fn the_legend_takes_the_first_free_corner_and_covers_nothing() {
        let plot = plot();
        let legend = legend_box(&[10, 10], 400);
        // Nothing drawn: the preferred corner.
        let upper_left = free_corner(LegendPosition::UpperLeft, &plot, legend, &[]);
        assert_eq!(upper_left, Some((90, 50)));
        // A curve across the top: both upper corners are taken, the lower
        // right is next.
        let top = [Shape::Segment(
            plot.map((0.0, 0.95)),
            plot.map((10.0, 0.95)),
            1.5,
        )];
        let (x, y) = free_corner(LegendPosition::UpperRight, &plot, legend, &top).unwrap();
        assert_eq!(
            (x, y),
            (
                680 - LEGEND_GAP - legend.width,
                440 - LEGEND_GAP - legend.height
            )
        );
        // The box it chose, with its 3 px margin, meets no sample of the curve.
        let frame = (
            f64::from(x - 3),
            f64::from(y - 3),
            f64::from(x + legend.width + 3),
            f64::from(y + legend.height + 3),
        );
        let Shape::Segment(a, c, w) = top[0] else {
            unreachable!()
        };
        assert!(!sampled_hit(a, c, w, frame));
        // A region over the whole plot: no corner is free.
        let all = [Shape::Box(80.0, 40.0, 680.0, 440.0)];
        assert_eq!(
            free_corner(LegendPosition::UpperRight, &plot, legend, &all),
            None
        );
        // A legend taller than the plot fits nowhere inside.
        let tall = LegendBox {
            height: 500,
            ..legend
        };
        assert_eq!(
            free_corner(LegendPosition::UpperRight, &plot, tall, &[]),
            None
        );
    }
}
