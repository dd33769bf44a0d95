//! An independent judge of a shaper against a spec, written from the spec
//! format's definitions (docs/spec.md, docs/mathematics.md) with plain
//! complex sums of eq. 1 and dense grids refined at every local maximum. It
//! shares no code with the crate's certificate: it reads the `Spec` value
//! itself and evaluates the shaper's impulses directly.
//!
//! [`problems`] lists every way the shaper breaks the spec that this dense
//! evaluation can see; an empty list is the oracle's pass. Its maxima are
//! lower bounds of the true maxima, so any problem it reports about a limit
//! is a real violation of the certificate's rule.

use num_complex::Complex64;

use inshape::spec::{
    Amplitudes, AtModel, CurveForm, Frequency, FrequencyRange, Length, Minimize, Multimode, Spec,
};

/// The relative slack of the certificate's rule (humps touch the limit).
const SLACK: f64 = 1e-9;
/// Rounding allowance of this oracle's own sums.
const ROUNDING: f64 = 1e-14;

/// V of eq. 1 for times and amplitudes (times in the units of `1 / w`).
pub fn v(times: &[f64], amps: &[f64], w: f64, z: f64) -> f64 {
    scaled(times, amps, w, z, 0).norm()
}

/// `d^j Q / dw^j` of the scaled residual `Q = sum_i A_i exp(w b_i)`,
/// `b_i = u t_i - z t_n`, `u = z + i sqrt(1 - z^2)`, written out.
pub fn scaled(times: &[f64], amps: &[f64], w: f64, z: f64, j: u32) -> Complex64 {
    let u = Complex64::new(z, (1.0 - z * z).sqrt());
    let tn = times[times.len() - 1];
    times
        .iter()
        .zip(amps)
        .map(|(&t, &a)| {
            let b = u * t - z * tn;
            a * b.powu(j) * (b * w).exp()
        })
        .sum()
}

/// Golden-section maximum of `f` on `[a, b]`.
fn golden(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..90 {
        let (x1, x2) = (b - g * (b - a), a + g * (b - a));
        if f(x1) < f(x2) {
            a = x1;
        } else {
            b = x2;
        }
    }
    let x = 0.5 * (a + b);
    (x, f(x))
}

/// The largest V over `[r0, r1] x [z0, z1]` (ratios to a mode of angular
/// frequency `w0`): a dense 2-D grid, then every grid point that is at
/// least all of its neighbours refined by alternating golden sections in
/// ratio and damping inside the neighbouring cells. `(ratio, damping, V)`.
pub fn region_max(
    times: &[f64],
    amps: &[f64],
    w0: f64,
    [r0, r1]: [f64; 2],
    [z0, z1]: [f64; 2],
) -> (f64, f64, f64) {
    let duration = times[times.len() - 1].max(0.1);
    let nr = (((r1 - r0) * w0 * duration * 40.0).ceil() as usize).clamp(200, 20_000);
    let nz = if z1 > z0 {
        (((z1 - z0) * w0 * r1 * duration * 20.0).ceil() as usize).clamp(30, 300)
    } else {
        1
    };
    let r_at = |k: usize| r0 + (r1 - r0) * k as f64 / nr as f64;
    let z_at = |k: usize| {
        if nz == 1 {
            z0
        } else {
            z0 + (z1 - z0) * k as f64 / (nz - 1) as f64
        }
    };
    let f = |r: f64, z: f64| v(times, amps, w0 * r, z);
    let grid: Vec<Vec<f64>> = (0..nz)
        .map(|j| (0..=nr).map(|i| f(r_at(i), z_at(j))).collect())
        .collect();
    let (dr, dz) = (
        (r1 - r0) / nr as f64,
        if nz > 1 {
            (z1 - z0) / (nz - 1) as f64
        } else {
            0.0
        },
    );
    let mut best = (r0, z0, f64::MIN);
    for j in 0..nz {
        for i in 0..=nr {
            let x = grid[j][i];
            let mut is_max = true;
            for dj in [-1i64, 0, 1] {
                for di in [-1i64, 0, 1] {
                    let (jj, ii) = (j as i64 + dj, i as i64 + di);
                    if (dj, di) != (0, 0)
                        && jj >= 0
                        && ii >= 0
                        && (jj as usize) < nz
                        && (ii as usize) <= nr
                        && grid[jj as usize][ii as usize] > x
                    {
                        is_max = false;
                    }
                }
            }
            if !is_max {
                continue;
            }
            let (mut r, mut z, mut val) = (r_at(i), z_at(j), x);
            for _ in 0..6 {
                let (rr, vr) = golden(&|x| f(x, z), (r - dr).max(r0), (r + dr).min(r1));
                if vr > val {
                    (r, val) = (rr, vr);
                }
                if nz > 1 {
                    let (zz, vz) = golden(&|y| f(r, y), (z - dz).max(z0), (z + dz).min(z1));
                    if vz > val {
                        (z, val) = (zz, vz);
                    }
                }
            }
            for (rr, vv) in [(r0, f(r0, z)), (r1, f(r1, z))] {
                if vv > val {
                    (r, val) = (rr, vv);
                }
            }
            if val > best.2 {
                best = (r, z, val);
            }
        }
    }
    best
}

/// A refined extremum of V on a ratio grid: `(ratio, V, is_hump)`.
type Extremum = (f64, f64, bool);

/// The extrema of V (ratio to `w0`) at damping `z` on `[lo, hi]`, on a
/// grid of `step`, refined by golden sections (minima as maxima of -V^2).
fn extrema(times: &[f64], amps: &[f64], w0: f64, z: f64, lo: f64, hi: f64) -> Vec<Extremum> {
    let step = 1.0 / 8000.0;
    let n = ((hi - lo) / step).ceil().max(2.0) as usize;
    let r_at = |k: usize| lo + (hi - lo) * k as f64 / n as f64;
    let f = |r: f64| v(times, amps, w0 * r, z);
    let vals: Vec<f64> = (0..=n).map(|k| f(r_at(k))).collect();
    let mut out = Vec::new();
    for k in 1..n {
        let (a, b, c) = (vals[k - 1], vals[k], vals[k + 1]);
        if b >= a && b > c {
            out.push({
                let (r, val) = golden(&f, r_at(k - 1), r_at(k + 1));
                (r, val.max(b), true)
            });
        } else if b <= a && b < c {
            let (r, neg) = golden(&|x| -f(x) * f(x), r_at(k - 1), r_at(k + 1));
            out.push((r, (-neg).max(0.0).sqrt().min(b), false));
        }
    }
    out
}

/// Every way `shaper` (times in reference periods) breaks `spec`.
pub fn problems(spec: &Spec, times: &[f64], amps: &[f64]) -> Vec<String> {
    let mut out = Vec::new();
    let f0 = spec.modes[0].frequency;
    let z_ref = spec.modes[0].damping;
    let sum: f64 = amps.iter().sum();
    if (sum - 1.0).abs() > 1e-9 {
        out.push(format!("amplitudes sum to {sum}"));
    }
    if times[0] != 0.0 || times.windows(2).any(|w| w[1] <= w[0]) {
        out.push(format!("times not increasing from 0: {times:?}"));
    }
    // Bands over their whole ratio and damping ranges.
    for (k, b) in spec.bands.iter().enumerate() {
        let mode = spec.modes[b.mode];
        let [lo, hi] = match b.at {
            FrequencyRange::Ratio(r) => r,
            FrequencyRange::Hertz([a, c]) => [a / mode.frequency, c / mode.frequency],
        };
        let zr = b.damping.unwrap_or([mode.damping, mode.damping]);
        let w0 = 2.0 * std::f64::consts::PI * mode.frequency / f0;
        let (r, z, val) = region_max(times, amps, w0, [lo, hi], zr);
        if val > b.limit * (1.0 + SLACK) + ROUNDING {
            out.push(format!(
                "band {k}: V = {val:.12e} at ratio {r}, damping {z}, above {}",
                b.limit
            ));
        }
    }
    // The shaper's own rules.
    let d = times[times.len() - 1];
    let amp_ok = |a: f64, lo: f64, hi: f64| a >= lo - 1e-9 && a <= hi + 1e-9;
    match spec.shaper.amplitudes {
        Amplitudes::Positive => {
            if amps.iter().any(|&a| !amp_ok(a, 0.0, f64::INFINITY)) {
                out.push(format!("negative amplitude: {amps:?}"));
            }
        }
        Amplitudes::Bounded { min, max } => {
            if amps.iter().any(|&a| !amp_ok(a, min, max)) {
                out.push(format!("amplitude outside [{min}, {max}]: {amps:?}"));
            }
        }
        Amplitudes::Free => {}
        Amplitudes::Unity if spec.curve.is_none() => {
            let mut p = 0.0;
            for a in amps {
                p += a;
                if !amp_ok(p, 0.0, 1.0) {
                    out.push(format!("partial sum {p} outside [0, 1]"));
                }
            }
        }
        Amplitudes::Unity => {
            for (k, &a) in amps.iter().enumerate() {
                let want = if spec.shaper.multimode == Multimode::Convolve {
                    a.signum()
                } else if k % 2 == 0 {
                    1.0
                } else {
                    -1.0
                };
                if !amp_ok(a, want, want) {
                    out.push(format!("amplitude {k} is {a}, not {want}"));
                }
            }
        }
    }
    if !spec.bands.is_empty() || spec.grid.is_some() {
        let grid = spec.grid.unwrap_or_default();
        let max = match grid.max_duration {
            Length::Periods(p) => p,
            Length::Seconds(s) => s * f0,
        };
        if d > max * (1.0 + 1e-6) {
            out.push(format!("duration {d} above max_duration {max}"));
        }
        if let Length::Seconds(s) = grid.step {
            let step = s * f0;
            for &t in times {
                if ((t / step).round() - t / step).abs() > 1e-6 {
                    out.push(format!("time {t} off the sample grid of {step} periods"));
                }
            }
        }
    }
    if let Some(o) = spec.objective {
        if let (Minimize::Peak, Some(dur)) = (o.minimize, o.duration) {
            let dur = match dur {
                Length::Periods(p) => p,
                Length::Seconds(s) => s * f0,
            };
            if d > dur * (1.0 + 1e-6) {
                out.push(format!("duration {d} above the objective's {dur}"));
            }
        }
    }
    if let (Some(n), Multimode::Simultaneous) = (spec.shaper.impulses, spec.shaper.multimode) {
        if times.len() != n as usize {
            out.push(format!("{} impulses, the spec asks for {n}", times.len()));
        }
    }
    if let Some(curve) = &spec.curve {
        let modes: Vec<_> = match spec.shaper.multimode {
            Multimode::Simultaneous => vec![spec.modes[0]],
            Multimode::Convolve => spec.modes.clone(),
        };
        for m in modes {
            let ratio = m.frequency / f0;
            let w0 = 2.0 * std::f64::consts::PI * ratio;
            let pinned_orders: u32 = match curve.form {
                CurveForm::Derivatives(k) => k + 1,
                CurveForm::Humps(n) if n % 2 == 0 => 1,
                CurveForm::Skewed {
                    at_model: AtModel::Zero,
                    ..
                } => 1,
                _ => 0,
            };
            for j in 0..pinned_orders {
                let r = scaled(times, amps, w0, m.damping, j).norm();
                if r > 1e-9 {
                    out.push(format!(
                        "pinned residual of order {j} at ratio {ratio}: {r:e}"
                    ));
                }
            }
            if let Some(limit) = curve.limit {
                out.extend(curve_problems(
                    times,
                    amps,
                    w0,
                    m.damping,
                    limit,
                    curve.form,
                    spec.shaper.multimode,
                ));
            }
        }
        for zs in &curve.zeros {
            let r = match zs.at {
                Frequency::Ratio(r) => r,
                Frequency::Hertz(f) => f / f0,
            };
            let q = scaled(
                times,
                amps,
                2.0 * std::f64::consts::PI * r,
                zs.damping.unwrap_or(z_ref),
                0,
            )
            .norm();
            if q > 1e-9 {
                out.push(format!("extra zero at ratio {r}: |R| = {q:e}"));
            }
        }
    }
    out
}

/// The curve rule, from its definition: in the interval around the mode
/// where V stays at or below the limit (with its slack), the humps at the
/// limit (below, at, above the mode) are the spec's, zeros lie below,
/// between and above them, and V stays within the limit between the
/// outermost zeros.
fn curve_problems(
    times: &[f64],
    amps: &[f64],
    w0: f64,
    z: f64,
    limit: f64,
    form: CurveForm,
    multimode: Multimode,
) -> Vec<String> {
    let mut out = Vec::new();
    let (below, above, at_model) = match form {
        CurveForm::Humps(n) if n % 2 == 0 => (n / 2, n / 2, 0),
        CurveForm::Humps(n) => ((n - 1) / 2, (n - 1) / 2, 1),
        CurveForm::Skewed {
            below,
            above,
            at_model,
        } => (below, above, u32::from(at_model == AtModel::Hump)),
        CurveForm::Derivatives(_) => return out,
    };
    let thr = limit * (1.0 + SLACK);
    let f = |r: f64| v(times, amps, w0 * r, z);
    if f(1.0) > thr + ROUNDING {
        out.push(format!("V(1) = {} above the limit {limit}", f(1.0)));
        return out;
    }
    // The interval: walk out from 1 until V rises above the threshold.
    let step = 1.0 / 8000.0;
    let walk = |dir: f64| {
        let mut r = 1.0;
        loop {
            let next = r + dir * step;
            if next <= 1e-6 || next >= 50.0 || f(next) > thr {
                return r;
            }
            r = next;
        }
    };
    let (lo, hi) = (walk(-1.0), walk(1.0));
    let ex = extrema(times, amps, w0, z, lo, hi);
    let humps: Vec<(f64, f64)> = ex
        .iter()
        .filter(|e| {
            e.2 && (multimode == Multimode::Convolve
                || (e.1 - limit).abs() <= limit * SLACK * 1.001 + ROUNDING)
        })
        .map(|e| (e.0, e.1))
        .collect();
    let zeros: Vec<f64> = ex
        .iter()
        .filter(|e| !e.2 && e.1 <= 1e-6)
        .map(|e| e.0)
        .collect();
    let side = |r: f64| {
        if r < 1.0 - 1e-6 {
            0
        } else if r > 1.0 + 1e-6 {
            2
        } else {
            1
        }
    };
    if multimode == Multimode::Simultaneous {
        let count = |s| humps.iter().filter(|h| side(h.0) == s).count() as u32;
        if (count(0), count(1), count(2)) != (below, at_model, above) {
            out.push(format!(
                "humps at the limit below/at/above: {}/{}/{}, the spec asks {below}/{at_model}/{above} ({humps:?} in [{lo}, {hi}])",
                count(0),
                count(1),
                count(2)
            ));
        }
        let between = |a: f64, b: f64| zeros.iter().any(|&r| r > a && r < b);
        let mut edges = vec![f64::NEG_INFINITY];
        edges.extend(humps.iter().map(|h| h.0));
        edges.push(f64::INFINITY);
        if !humps.is_empty() && edges.windows(2).any(|w| !between(w[0], w[1])) {
            out.push(format!(
                "humps not interleaved with zeros: {humps:?}, {zeros:?}"
            ));
        }
        if at_model == 1 && (f(1.0) - limit).abs() > limit * SLACK * 1.001 + ROUNDING {
            out.push(format!("V(1) = {} is not the limit {limit}", f(1.0)));
        }
    } else {
        let (zb, za) = if at_model == 1 {
            (below + 1, above + 1)
        } else {
            (below, above)
        };
        let count = |s| zeros.iter().filter(|&&r| side(r) == s).count() as u32;
        if count(0) < zb || count(2) < za {
            out.push(format!(
                "zeros below/above {}/{}, need {zb}/{za}",
                count(0),
                count(2)
            ));
        }
    }
    if let (Some(&a), Some(&b)) = (zeros.first(), zeros.last()) {
        let (r, _, val) = region_max(times, amps, w0, [a, b], [z, z]);
        if val > thr + ROUNDING {
            out.push(format!(
                "V = {val} at ratio {r} between the zeros, above {limit}"
            ));
        }
    }
    out
}
