//! Klipper's smoothing of a shaper from its definition, written out for the
//! tests: the larger of the two corner offsets around the time centroid.

/// The smoothing in mm of the shaper with times `t` (s) and amplitudes `a`
/// at acceleration `accel` mm/s² and square-corner velocity `scv` mm/s.
pub fn smoothing(t: &[f64], a: &[f64], accel: f64, scv: f64) -> f64 {
    let sum: f64 = a.iter().sum();
    let c = t.iter().zip(a).map(|(t, a)| t * a).sum::<f64>() / sum;
    let (mut o90, mut o180) = (0.0, 0.0);
    for (&t, &w) in t.iter().zip(a) {
        let d = t - c;
        if d >= 0.0 {
            o90 += w * (scv + 0.5 * accel * d) * d;
        }
        o180 += w * 0.5 * accel * d * d;
    }
    (2f64.sqrt() * o90 / sum).max(o180 / sum)
}
