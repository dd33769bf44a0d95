//! Plant simulation against analytic responses, eq. 1, and a shaped two-mode move.

use std::f64::consts::PI;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use approx::{abs_diff_eq, assert_abs_diff_eq};
use inshape::__bench::families;
use inshape::sensitivity::vibration;
use inshape::shaper::Shaper;
use inshape::sim::{self, Command, Hold, Plant, PlantMode};
use inshape::spec::{CurveSpec, Mode as SpecMode, Spec, ZeroSpec};

/// Modes spanning undamped to heavily damped (rad/s, damping ratio).
const MODES: [(f64, f64); 5] = [
    (1.0, 0.0),
    (2.3, 0.05),
    (7.1, 0.3),
    (0.4, 0.7),
    (13.0, 0.01),
];

/// Textbook unit-step response of `x'' + 2 z w x' + w^2 x = w^2 u` from rest.
fn step_response(w: f64, z: f64, t: f64) -> f64 {
    if t < 0.0 {
        return 0.0;
    }
    let (s, wd) = (z * w, w * (1.0 - z * z).sqrt());
    1.0 - (-s * t).exp() * ((wd * t).cos() + s / wd * (wd * t).sin())
}

/// Textbook response to the unit ramp `u = t` from rest:
/// `t - 2z/w + exp(-z w t) (2z/w cos(w_d t) + (2z^2 - 1)/w_d sin(w_d t))`.
fn ramp_response(w: f64, z: f64, t: f64) -> f64 {
    if t < 0.0 {
        return 0.0;
    }
    let (s, wd) = (z * w, w * (1.0 - z * z).sqrt());
    t - 2.0 * z / w
        + (-s * t).exp()
            * (2.0 * z / w * (wd * t).cos() + (2.0 * z * z - 1.0) / wd * (wd * t).sin())
}

fn plant(w: f64, z: f64) -> Plant {
    Plant::single(PlantMode::from_angular(w, z).unwrap())
}

#[test]
fn step_response_matches_the_analytic_solution() {
    for (w, z) in MODES {
        let r = plant(w, z)
            .response(&Command::step(1.0).unwrap(), 0.37 / w, 60.0 / w)
            .unwrap();
        for (&t, &y) in r.times.iter().zip(&r.output) {
            assert!(
                abs_diff_eq!(y, step_response(w, z, t), epsilon = 1e-9),
                "w {w} z {z} t {t}"
            );
        }
        // Unshaped step: free vibration exp(-s t)(-cos - s/wd sin), amplitude 1/sqrt(1 - z^2).
        assert_abs_diff_eq!(r.residual(), 1.0 / (1.0 - z * z).sqrt(), epsilon = 1e-12);
    }
}

#[test]
fn ramp_response_matches_the_analytic_solution() {
    let (distance, duration) = (3.0, 2.5);
    let slope = distance / duration;
    for (w, z) in MODES {
        let r = plant(w, z)
            .response(
                &Command::ramp(distance, duration).unwrap(),
                0.1 / w,
                duration + 40.0 / w,
            )
            .unwrap();
        for (&t, &y) in r.times.iter().zip(&r.output) {
            // Superposition: the ramp that stops is a ramp minus a delayed ramp.
            let expect = slope * (ramp_response(w, z, t) - ramp_response(w, z, t - duration));
            assert!(abs_diff_eq!(y, expect, epsilon = 1e-9), "w {w} z {z} t {t}");
        }
        assert_eq!(r.end(), duration);
    }
}

#[test]
fn held_samples_match_superposed_analytic_responses() {
    let (w, z, dt) = (3.0, 0.1, 0.2);
    let samples = [0.0, 0.5, 1.5, 1.0, 2.0];
    let horizon = 8.0;
    // Zero-order hold: a staircase, i.e. a sum of delayed steps.
    let zoh = plant(w, z)
        .response(
            &Command::from_samples(&samples, dt, Hold::Zero).unwrap(),
            0.05,
            horizon,
        )
        .unwrap();
    for (&t, &y) in zoh.times.iter().zip(&zoh.output) {
        let expect: f64 = (1..samples.len())
            .map(|k| (samples[k] - samples[k - 1]) * step_response(w, z, t - k as f64 * dt))
            .sum();
        assert!(abs_diff_eq!(y, expect, epsilon = 1e-9), "zoh t {t}");
    }
    // First-order hold: a sum of delayed ramps whose slopes change at each sample.
    let foh = plant(w, z)
        .response(
            &Command::from_samples(&samples, dt, Hold::First).unwrap(),
            0.05,
            horizon,
        )
        .unwrap();
    let slopes: Vec<f64> = samples.windows(2).map(|p| (p[1] - p[0]) / dt).collect();
    for (&t, &y) in foh.times.iter().zip(&foh.output) {
        let expect: f64 = (0..samples.len())
            .map(|k| {
                let before = if k == 0 { 0.0 } else { slopes[k - 1] };
                let after = slopes.get(k).copied().unwrap_or(0.0);
                (after - before) * ramp_response(w, z, t - k as f64 * dt)
            })
            .sum();
        assert!(abs_diff_eq!(y, expect, epsilon = 1e-9), "foh t {t}");
    }
}

fn random_shaper(rng: &mut StdRng) -> Shaper {
    let n = rng.random_range(2..=6);
    let mut times: Vec<f64> = (1..n).map(|_| rng.random_range(0.05..3.0)).collect();
    times.push(0.0);
    times.sort_by(f64::total_cmp);
    times.dedup();
    // Some negative amplitudes; the sum stays well away from zero.
    let amplitudes: Vec<f64> = (0..times.len())
        .map(|_| rng.random_range(-0.3..1.0))
        .collect();
    let shaper = Shaper::from_parts(&times, &amplitudes).unwrap();
    if shaper.amplitude_sum() < 0.3 {
        return random_shaper(rng);
    }
    shaper.normalized().unwrap()
}

#[test]
fn residual_is_v_times_the_unshaped_residual() {
    let mut rng = StdRng::seed_from_u64(6);
    for case in 0..40 {
        let shaper = random_shaper(&mut rng);
        let w = rng.random_range(0.5..6.0);
        let z = rng.random_range(0.0..0.5);
        let p = plant(w, z);
        let commands = [
            Command::step(1.0).unwrap(),
            Command::ramp(2.0, rng.random_range(0.1..3.0)).unwrap(),
            Command::trapezoid(1.0, 2.0, rng.random_range(0.1..1.0)).unwrap(),
        ];
        // Eq. 1: V is the shaped residual over that of a single impulse.
        let v = vibration(&shaper, w, z);
        for command in &commands {
            let plain = p.response(command, 0.5, 1.0).unwrap().residual();
            let shaped = p
                .response(&command.shaped(&shaper), 0.5, 1.0)
                .unwrap()
                .residual();
            assert!(
                abs_diff_eq!(shaped, v * plain, epsilon = 1e-9 * plain),
                "case {case}: shaped {shaped}, V {v} x unshaped {plain}"
            );
        }
    }
}

#[test]
fn sampled_shaping_agrees_with_exact_shaping() {
    let mut rng = StdRng::seed_from_u64(66);
    let dt = 0.01;
    for _ in 0..10 {
        let w = rng.random_range(0.5..4.0);
        let z = rng.random_range(0.0..0.3);
        let p = plant(w, z);
        let command = Command::trapezoid(1.0, 3.0, 0.7).unwrap();
        // Impulses on the sample grid: `Shaper::apply` is then an exact
        // shift, so the sampled command keeps the identity of eq. 1 exactly.
        let on_grid = random_shaper(&mut rng);
        let times: Vec<f64> = on_grid
            .times()
            .iter()
            .map(|t| (t / dt).round() * dt)
            .collect();
        let mut times_dedup = times.clone();
        times_dedup.dedup();
        if times_dedup.len() != times.len() {
            continue;
        }
        let on_grid = Shaper::from_parts(&times, &on_grid.amplitudes()).unwrap();
        let sampled = Command::from_samples(&command.sample(dt).unwrap(), dt, Hold::First).unwrap();
        let plain = p.response(&sampled, 1.0, 0.0).unwrap().residual();
        let shaped = p
            .response(&command.shaped_sampled(&on_grid, dt).unwrap(), 1.0, 0.0)
            .unwrap()
            .residual();
        let v = vibration(&on_grid, w, z);
        assert_abs_diff_eq!(shaped, v * plain, epsilon = 1e-9 * plain);
        // Off the grid, apply splits an impulse between neighbouring samples:
        // a vector error of at most (w dt)^2 / 8 of each amplitude.
        // The first-order hold of the trapezoid's samples adds about (w dt)^2 / 12.
        // Compared at a common time: the sampled command settles up to a
        // sample later than the exact one.
        let off_grid = random_shaper(&mut rng);
        let exact = p.response(&command.shaped(&off_grid), 1.0, 0.0).unwrap();
        let sampled = p
            .response(&command.shaped_sampled(&off_grid, dt).unwrap(), 1.0, 0.0)
            .unwrap();
        let t = exact.end().max(sampled.end());
        let (exact, sampled) = (exact.residuals_at(t)[0], sampled.residuals_at(t)[0]);
        let sum_abs: f64 = off_grid.amplitudes().iter().map(|a| a.abs()).sum();
        let bound = 2.0 * (w * dt).powi(2) * (sum_abs / 8.0 + 1.0 / 12.0);
        assert!(
            abs_diff_eq!(sampled, exact, epsilon = bound * plain * sum_abs),
            "{sampled} vs {exact}"
        );
    }
}

#[test]
fn undamped_envelope_is_twice_the_largest_residual() {
    // ZVDD undamped is (1/8, 3/8, 3/8, 1/8) at half periods, V(r) = |cos(pi r / 2)|^3.
    let f0 = 1.0 / (2.0 * PI);
    let zvdd = families::zvdd(0.0).unwrap().in_seconds(f0).unwrap();
    let command = Command::step(1.0).unwrap().shaped(&zvdd);
    let k: Vec<f64> = (0..=8).map(|i| 1.0 + 0.1 * i as f64).collect();
    let sweep = sim::StiffnessSweep::run(1.0, 0.0, &k, &command, 0.05).unwrap();
    let worst = k
        .iter()
        .map(|k| (PI * k.sqrt() / 2.0).cos().abs().powi(3))
        .fold(0.0, f64::max);
    assert_abs_diff_eq!(sweep.envelope.width(), 2.0 * worst, epsilon = 1e-9);
    for run in &sweep.runs {
        let v = (PI * run.stiffness.sqrt() / 2.0).cos().abs().powi(3);
        assert_abs_diff_eq!(run.response.residual(), v, epsilon = 1e-12);
    }
}

#[test]
fn frequency_response_is_the_textbook_one() {
    let m = PlantMode::from_angular(2.0, 0.1)
        .unwrap()
        .with_gain(0.5)
        .unwrap();
    for r in [0.3f64, 1.0, 2.5] {
        let expect = 0.5 / ((1.0f64 - r * r).powi(2) + (0.2f64 * r).powi(2)).sqrt();
        assert_abs_diff_eq!(
            m.frequency_response(2.0 * r).norm(),
            expect,
            epsilon = 1e-14
        );
    }
    // Through a shaper the magnitude is multiplied by V(w, 0).
    let p = Plant::single(m);
    let zv = families::zv(0.0).unwrap();
    let g = p.shaped_frequency_response(&zv, 3.0).norm();
    assert_abs_diff_eq!(
        g,
        p.frequency_response(3.0).norm() * vibration(&zv, 3.0, 0.0),
        epsilon = 1e-14
    );
}

#[test]
fn bad_inputs_are_errors() {
    assert!(PlantMode::from_angular(0.0, 0.0).is_err());
    assert!(PlantMode::from_angular(1.0, 1.0).is_err());
    assert!(PlantMode::from_angular(f64::NAN, 0.0).is_err());
    assert!(PlantMode::from_angular(1.0, 0.0)
        .unwrap()
        .with_gain(f64::INFINITY)
        .is_err());
    assert!(Plant::new(vec![]).is_err());
    assert!(Plant::mass_spring(-1.0, 1.0).is_err());
    assert!(Command::ramp(1.0, 0.0).is_err());
    assert!(Command::trapezoid(1.0, 1.0, 0.6).is_err());
    assert!(Command::from_samples(&[], 0.1, Hold::First).is_err());
    assert!(Command::from_samples(&[0.0, f64::NAN], 0.1, Hold::First).is_err());
    let p = plant(1.0, 0.0);
    let step = Command::step(1.0).unwrap();
    assert!(p.response(&step, 0.0, 1.0).is_err());
    assert!(p.response(&step, 1e-12, 1e6).is_err());
    assert!(p.response(&step, 0.1, f64::NAN).is_err());
}

/// Two modes, 2 Hz and 2.2 times higher (where the two-hump EI alone leaves 80 %
/// of the vibration), lightly damped; a trapezoidal move.
#[test]
fn two_mode_shaper_keeps_both_modes_within_the_limit() {
    let (f1, ratio, zeta, limit) = (2.0, 2.2, 0.02, 0.05);
    let spec = Spec::new(SpecMode::new(f1, zeta))
        .with_curve(CurveSpec::humps(2, limit).with_zero(ZeroSpec::ratio(ratio)));
    let two_mode = inshape::design(&spec).unwrap().shaper;
    let one_mode =
        inshape::design(&Spec::new(SpecMode::new(f1, zeta)).with_curve(CurveSpec::humps(2, limit)))
            .unwrap()
            .shaper;
    let move_ = Command::trapezoid(0.1, 0.8, 0.2).unwrap();
    // The first mode anywhere in the two-hump notch (ratio 0.8 to 1.2), the second exact.
    for shift in [0.8, 1.0, 1.2] {
        let modes = vec![
            PlantMode::from_hertz(f1 * shift, zeta).unwrap(),
            PlantMode::from_hertz(f1 * ratio, zeta)
                .unwrap()
                .with_gain(0.3)
                .unwrap(),
        ];
        let p = Plant::new(modes).unwrap();
        let plain = p.response(&move_, 0.01, 0.0).unwrap().residuals();
        let shaped = p
            .response(&move_.shaped(&two_mode), 0.01, 0.0)
            .unwrap()
            .residuals();
        let single = p
            .response(&move_.shaped(&one_mode), 0.01, 0.0)
            .unwrap()
            .residuals();
        for j in 0..2 {
            assert!(
                shaped[j] <= (limit + 1e-9) * plain[j],
                "mode {j} at shift {shift}: {} of unshaped",
                shaped[j] / plain[j]
            );
        }
        // Without the extra zero the second mode is left well above the limit.
        assert!(single[1] > 0.5 * plain[1]);
    }
}

/// Bad plant, command and shaper numbers are named in messages as people
/// write them: `1e300`, not 301 digits.
#[test]
fn bad_numbers_read_as_written_in_messages() {
    let message = |e: sim::SimError| e.to_string();
    let frequency = message(PlantMode::from_hertz(-1e300, 0.0).unwrap_err());
    assert!(frequency.ends_with("not -1e300"), "{frequency}");
    let damping = message(PlantMode::from_angular(1.0, 1e300).unwrap_err());
    assert!(damping.ends_with("not 1e300"), "{damping}");
    let spring = message(Plant::mass_spring(1e-300, 0.0).unwrap_err());
    assert!(
        spring.contains("mass (1e-300) and stiffness (0)"),
        "{spring}"
    );
    let sample = message(Command::from_samples(&[0.0, 1e300], 0.1, Hold::First).unwrap_err());
    assert!(sample.starts_with("sample = 1e300 is invalid"), "{sample}");
    let first = Shaper::from_parts(&[1e300, 2e300], &[0.5, 0.5]).unwrap_err();
    let first = first.to_string();
    assert!(first.ends_with("at time 0, not 1e300"), "{first}");
    for text in [frequency, damping, spring, sample, first] {
        assert!(text.len() < 120, "{text}");
    }
}
