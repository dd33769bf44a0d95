//! Where a figure's notes go: each label takes the nearest place around its
//! point (above, right, left, below, the diagonals, then rings further out)
//! that covers no label already placed and as little of the curves and
//! markers as possible; a label moved off its point gets a leader line
//! (pixel geometry, no drawing; `svg.rs` draws what this decides).

use super::clip::within;
use super::figure::Figure;
use super::legend::{PlotRect, Shape, LEGEND_CHAR};

/// Size of a note's text, px.
pub(super) const NOTE_FONT: u32 = 13;
/// Height of a note's box, px.
const NOTE_HEIGHT: f64 = 16.0;
/// Gap between a note and its point, px (clear of an 8 px marker).
const NOTE_GAP: f64 = 9.0;
/// Rings of places tried around a point; the first is next to it.
const RINGS: usize = 8;

/// A placed note: its box (left, top, right, bottom, px) and where its
/// text goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PlacedNote {
    /// Left, top, right, bottom, px.
    pub(super) frame: (f64, f64, f64, f64),
    /// Offset from the note's point of the text's bottom centre, px (the
    /// default place, above, is `(0, -9)`).
    pub(super) offset: (i32, i32),
    /// For a label placed away from its point: the offset from the point of
    /// the leader line's end, on the box's edge, px.
    pub(super) leader: Option<(i32, i32)>,
}

/// The width of a note's text, px (the legend's per-character estimate).
fn text_width(text: &str) -> f64 {
    text.chars().count() as f64 * LEGEND_CHAR
}

/// Offsets of the text centre from the point, nearest first: on each ring
/// above (the default), right, left, below, then the four diagonals; ring
/// `k` is `k` label heights (and half widths) further out than the first.
fn offsets(w: f64) -> Vec<(f64, f64)> {
    (0..RINGS)
        .flat_map(|k| {
            let k = k as f64;
            let dx = 0.5 * w + NOTE_GAP + k * (0.5 * w + NOTE_GAP);
            let dy = 0.5 * NOTE_HEIGHT + NOTE_GAP + k * (NOTE_HEIGHT + NOTE_GAP);
            [
                (0.0, -dy),
                (dx, 0.0),
                (-dx, 0.0),
                (0.0, dy),
                (dx, -dy),
                (-dx, -dy),
                (dx, dy),
                (-dx, dy),
            ]
        })
        .collect()
}

/// Whether two boxes (left, top, right, bottom) share any area.
fn overlap(a: (f64, f64, f64, f64), b: (f64, f64, f64, f64)) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// The point of `frame`'s edge on the way from its centre to `at`.
fn edge_towards(frame: (f64, f64, f64, f64), at: (f64, f64)) -> (f64, f64) {
    let c = (0.5 * (frame.0 + frame.2), 0.5 * (frame.1 + frame.3));
    let (dx, dy) = (at.0 - c.0, at.1 - c.1);
    let (hw, hh) = (0.5 * (frame.2 - frame.0), 0.5 * (frame.3 - frame.1));
    let s = [
        if dx.abs() > 1e-9 {
            hw / dx.abs()
        } else {
            f64::INFINITY
        },
        if dy.abs() > 1e-9 {
            hh / dy.abs()
        } else {
            f64::INFINITY
        },
    ]
    .into_iter()
    .fold(1.0, f64::min);
    (c.0 + s * dx, c.1 + s * dy)
}

/// Places every note of `figure` inside `plot`: the nearest place that
/// overlaps no note placed before it, and among those as few of `occupied`
/// (the curves and markers) as the nearest rings allow; a note with no such
/// place takes the one overlapping the fewest notes. Notes outside the data
/// ranges get None (they are not drawn).
pub(super) fn place_notes(
    figure: &Figure,
    plot: &PlotRect,
    occupied: &[Shape],
) -> Vec<Option<PlacedNote>> {
    let (l, t, r, b) = plot.bounds;
    let (l, t, r, b) = (f64::from(l), f64::from(t), f64::from(r), f64::from(b));
    let mut placed: Vec<Option<PlacedNote>> = Vec::new();
    for n in &figure.notes {
        if !within(n.at, plot.x, plot.y) {
            placed.push(None);
            continue;
        }
        let at = plot.map(n.at);
        let w = text_width(&n.text);
        let frame = |(ox, oy): (f64, f64)| {
            let (cx, cy) = (at.0 + ox, at.1 + oy);
            (
                cx - 0.5 * w,
                cy - 0.5 * NOTE_HEIGHT,
                cx + 0.5 * w,
                cy + 0.5 * NOTE_HEIGHT,
            )
        };
        let notes_hit = |f| {
            placed
                .iter()
                .flatten()
                .filter(|p| overlap(p.frame, f))
                .count()
        };
        let drawn_hit = |f| occupied.iter().filter(|s| s.hits(f)).count();
        let inside = |f: (f64, f64, f64, f64)| f.0 >= l && f.1 >= t && f.2 <= r && f.3 <= b;
        let tried = offsets(w);
        // Labels never overlap where a place allows; then each ring further
        // out must buy a covered curve or marker less (8 places a ring).
        let cost = |(k, &o): (usize, &(f64, f64))| {
            let f = frame(o);
            (notes_hit(f), drawn_hit(f) + k / 8)
        };
        let choice = tried
            .iter()
            .enumerate()
            .filter(|(_, &o)| inside(frame(o)))
            .min_by_key(|&c| cost(c))
            .map_or((0, tried[0]), |(k, &o)| (k, o));
        // min_by_key keeps the first of equals: the nearest such place.
        let (k, o) = choice;
        let f = frame(o);
        let leader = (k >= 8).then(|| {
            let end = edge_towards(f, at);
            ((end.0 - at.0).round() as i32, (end.1 - at.1).round() as i32)
        });
        placed.push(Some(PlacedNote {
            frame: f,
            offset: (o.0.round() as i32, (o.1 + 0.5 * NOTE_HEIGHT).round() as i32),
            leader,
        }));
    }
    placed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_leader_ends_on_the_edge_facing_the_point() {
        // A box right of and level with the point: its left edge's middle.
        let end = edge_towards((100.0, 40.0, 140.0, 56.0), (0.0, 48.0));
        assert_eq!(end, (100.0, 48.0));
        // Straight below the point: the top edge's middle.
        let end = edge_towards((-20.0, 50.0, 20.0, 66.0), (0.0, 0.0));
        assert_eq!(end, (0.0, 50.0));
    }

    #[test]
    fn every_ring_offers_eight_places_nearest_first() {
        let o = offsets(28.0);
        assert_eq!(o.len(), 8 * RINGS);
        assert_eq!(o[0], (0.0, -(8.0 + 9.0)));
        let dist = |p: (f64, f64)| p.0.hypot(p.1);
        for k in 1..RINGS {
            assert!(dist(o[8 * k]) > dist(o[8 * (k - 1)]));
        }
    }
}
