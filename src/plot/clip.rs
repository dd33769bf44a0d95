//! Clipping to the plot: polylines cut into the pieces inside a box, so
//! nothing is drawn over the axes (pure geometry, tested apart from drawing).

/// Whether `p` lies in the box `x` by `y` (edges included).
pub(super) fn within(p: (f64, f64), x: (f64, f64), y: (f64, f64)) -> bool {
    p.0 >= x.0 && p.0 <= x.1 && p.1 >= y.0 && p.1 <= y.1
}

/// Splits a polyline into the pieces inside the box (Liang-Barsky per segment),
/// so that nothing is drawn over the axes.
pub(super) fn clip_polyline(
    points: &[(f64, f64)],
    x: (f64, f64),
    y: (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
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

/// The part of the segment from `a` to `b` inside the box (Liang-Barsky),
/// or None; the ends that lie inside are returned bit for bit.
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The parameters `s` in [0, 1] at which the segment from `a` to `b`
    /// lies in the box, sampled densely (the reference for `clip_segment`).
    fn sampled_inside(a: (f64, f64), b: (f64, f64), x: (f64, f64), y: (f64, f64)) -> Vec<f64> {
        (0..=10_000)
            .map(|k| k as f64 / 10_000.0)
            .filter(|&s| within((a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1)), x, y))
            .collect()
    }

    #[test]
    fn clipped_segments_are_the_sampled_inside_part() {
        let (x, y) = ((-1.0, 2.0), (0.5, 3.0));
        let mut seed = 11u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 8.0 - 3.0
        };
        for _ in 0..2000 {
            let (a, b) = ((next(), next()), (next(), next()));
            let inside = sampled_inside(a, b, x, y);
            let Some((p, q)) = clip_segment(a, b, x, y) else {
                // Nothing inside, or only a sliver between samples.
                assert!(inside.len() <= 1, "{a:?} {b:?}");
                continue;
            };
            // The clipped ends are on the segment, in the box, and span the
            // sampled inside part to within a sample.
            let at = |s: f64| (a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1));
            let len = (b.0 - a.0).hypot(b.1 - a.1);
            let param = |p: (f64, f64)| (p.0 - a.0).hypot(p.1 - a.1) / len;
            for end in [p, q] {
                assert!(within(
                    end,
                    (x.0 - 1e-12, x.1 + 1e-12),
                    (y.0 - 1e-12, y.1 + 1e-12)
                ));
            }
            if let (Some(&first), Some(&last)) = (inside.first(), inside.last()) {
                assert!((param(p) - first).abs() <= 1e-4, "{a:?} {b:?}");
                assert!((param(q) - last).abs() <= 1e-4, "{a:?} {b:?}");
                let mid = at(0.5 * (first + last));
                assert!(within(mid, x, y));
            }
        }
        // Ends inside come back bit for bit.
        let (a, b) = ((0.1, 1.0), (1.9, 2.9));
        assert_eq!(clip_segment(a, b, x, y), Some((a, b)));
        assert_eq!(clip_segment((0.0, f64::NAN), b, x, y), None);
    }

    #[test]
    fn a_polyline_leaving_and_reentering_the_box_is_cut_in_two() {
        // Up through the top of [0, 4] x [0, 1] and back down.
        let points = [(0.0, 0.5), (1.0, 0.5), (2.0, 2.0), (3.0, 0.5), (4.0, 0.5)];
        let pieces = clip_polyline(&points, (0.0, 4.0), (0.0, 1.0));
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        // The cuts are where the segments cross y = 1: x = 1 + 1/3 and 3 - 1/3.
        let exit = pieces[0].last().unwrap();
        let entry = pieces[1][0];
        assert!(
            (exit.0 - 4.0 / 3.0).abs() < 1e-12 && (exit.1 - 1.0).abs() < 1e-12,
            "{exit:?}"
        );
        assert!(
            (entry.0 - 8.0 / 3.0).abs() < 1e-12 && (entry.1 - 1.0).abs() < 1e-12,
            "{entry:?}"
        );
        assert_eq!(pieces[0][..2], points[..2]);
        assert_eq!(pieces[1][1..], points[3..]);
        // Entirely outside: nothing.
        assert!(clip_polyline(&[(5.0, 0.0), (6.0, 0.0)], (0.0, 4.0), (0.0, 1.0)).is_empty());
    }
}
