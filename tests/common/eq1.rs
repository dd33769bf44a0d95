/// Eq. 1 of Singhose, Porter & Singer written out directly (not through the
/// crate's sensitivity module): `V = exp(-z w t_n) |sum_i A_i exp(z w t_i)
/// (cos(w_d t_i), sin(w_d t_i))|`, `w_d = w sqrt(1 - z^2)`, `t_n` the last
/// impulse's time; `w` in radians per unit of the times.
pub fn eq1(times: &[f64], amps: &[f64], w: f64, z: f64) -> f64 {
    let wd = w * (1.0 - z * z).sqrt();
    let tn = times[times.len() - 1];
    let (c, s) = times.iter().zip(amps).fold((0.0, 0.0), |(c, s), (&t, &a)| {
        let e = (z * w * (t - tn)).exp();
        (c + a * e * (wd * t).cos(), s + a * e * (wd * t).sin())
    });
    c.hypot(s)
}
