//! `inshape tune` against the fixed pick on spectra like users have (issue
//! 21): generated spectra with two close modes, a broad hump, a weak
//! cross-axis peak and noise, and the shipped files. Every recommended
//! shaper is re-measured here by an implementation of the measures written
//! from their definitions (nothing shared with `inshape::tune::measures`),
//! rebuilt from its firmware's text by a parser written from mainline's
//! regular expressions, and held to its firmware's limits.

use std::f64::consts::PI;
use std::path::PathBuf;
use std::sync::OnceLock;

use inshape::__bench::tune::peaks::{identify, IdentifyOptions};
use inshape::tune::{
    candidate_config, tune, Candidate, Firmware, Spectrum, TuneOptions, TuneResult,
};

// ---------------------------------------------------------------- spectra

/// SplitMix64: a seeded stream of reproducible numbers (no crate needed).
struct Stream(u64);

impl Stream {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    fn normal(&mut self) -> f64 {
        let u = self.uniform(1e-12, 1.0);
        let v = self.uniform(0.0, 1.0);
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
}

/// Welch's bin spacing at 3200 Hz with 2048-sample segments.
const BIN_HZ: f64 = 3200.0 / 2048.0;

/// A normalised resonance-test spectrum as a printer gives one: a main mode
/// and a second one 3 to 10 bins away, a broad hump, a weak cross-axis
/// peak, a floor, and the scatter of a Welch estimate (about 120 averaged
/// segments: 9 % relative).
fn generated(seed: u64) -> Spectrum {
    let mut r = Stream(seed.wrapping_mul(7919).wrapping_add(17));
    let f1 = r.uniform(32.0, 75.0);
    let gap = (3 + (r.next() % 8) as usize) as f64 * BIN_HZ;
    let f2 = if r.next().is_multiple_of(2) {
        f1 + gap
    } else {
        f1 - gap
    };
    let modes = [
        (f1, r.uniform(0.04, 0.12), 1.0),
        (f2, r.uniform(0.04, 0.12), r.uniform(0.25, 0.8)),
        // The weak cross-axis peak.
        (
            r.uniform(25.0, 120.0),
            r.uniform(0.03, 0.08),
            r.uniform(0.03, 0.08),
        ),
    ];
    let (hump_f, hump_w, hump_h) = (
        r.uniform(80.0, 140.0),
        r.uniform(12.0, 30.0),
        r.uniform(0.03, 0.12),
    );
    let frequency_hz: Vec<f64> = (0..=128).map(|k| k as f64 * BIN_HZ).collect();
    let clean: Vec<f64> = frequency_hz
        .iter()
        .map(|&f| {
            let modal: f64 = modes
                .iter()
                .map(|&(fm, z, g)| {
                    let q = f / fm;
                    g / ((1.0 - q * q).powi(2) + (2.0 * z * q).powi(2))
                })
                .sum();
            modal + 0.02
        })
        .collect();
    let top = clean.iter().copied().fold(0.0, f64::max);
    let psd = frequency_hz
        .iter()
        .zip(&clean)
        .map(|(&f, &c)| {
            let hump = hump_h * top * (-0.5 * ((f - hump_f) / hump_w).powi(2)).exp();
            ((c + hump) * (1.0 + 0.09 * r.normal())).max(0.0)
        })
        .collect();
    Spectrum { frequency_hz, psd }
}

// ------------------------------------------------- independent measures

/// `|sum A_i exp(-z w (t_ref - T_i)) exp(i w sqrt(1 - z^2) T_i)| / sum A`.
fn v_eq1(t: &[f64], a: &[f64], t_ref: f64, f: f64, z: f64) -> f64 {
    let w = 2.0 * PI * f;
    let wd = w * (1.0 - z * z).sqrt();
    let (mut re, mut im) = (0.0, 0.0);
    for (&ti, &ai) in t.iter().zip(a) {
        let decay = (-z * w * (t_ref - ti)).exp();
        re += ai * decay * (wd * ti).cos();
        im += ai * decay * (wd * ti).sin();
    }
    (re * re + im * im).sqrt() / a.iter().sum::<f64>()
}

/// Remaining vibrations with the clock at `t_ref`: the hinge-sum ratio
/// over the bins up to 200 Hz, worst over damping 0.075, 0.1 and 0.15.
fn remaining(s: &Spectrum, t: &[f64], a: &[f64], t_ref: f64) -> f64 {
    let bins: Vec<(f64, f64)> = s
        .frequency_hz
        .iter()
        .zip(&s.psd)
        .filter(|(&f, _)| f <= 200.0)
        .map(|(&f, &p)| (f, p))
        .collect();
    let thr = bins.iter().map(|b| b.1).fold(0.0, f64::max) / 20.0;
    let all: f64 = bins.iter().map(|&(_, p)| (p - thr).max(0.0)).sum();
    [0.075, 0.1, 0.15]
        .iter()
        .map(|&z| {
            bins.iter()
                .map(|&(f, p)| (v_eq1(t, a, t_ref, f, z) * p - thr).max(0.0))
                .sum::<f64>()
                / all
        })
        .fold(0.0, f64::max)
}

/// (V, V_c, smoothing in mm at 5000 mm/s² and 5 mm/s).
fn measures(s: &Spectrum, t: &[f64], a: &[f64]) -> (f64, f64, f64) {
    let sum: f64 = a.iter().sum();
    let c = t.iter().zip(a).map(|(t, a)| t * a).sum::<f64>() / sum;
    let (acc, scv) = (5000.0, 5.0);
    let o90 = 2f64.sqrt()
        * t.iter()
            .zip(a)
            .filter(|(&ti, _)| ti >= c)
            .map(|(&ti, &ai)| ai * (scv + acc / 2.0 * (ti - c)) * (ti - c))
            .sum::<f64>()
        / sum;
    let o180 = t
        .iter()
        .zip(a)
        .map(|(&ti, &ai)| ai * acc / 2.0 * (ti - c).powi(2))
        .sum::<f64>()
        / sum;
    let last = t.iter().copied().fold(f64::MIN, f64::max);
    (
        remaining(s, t, a, last),
        remaining(s, t, a, c),
        o90.max(o180),
    )
}

/// The rule: vibrations and V_c at most the fixed pick's + 0.05 points,
/// smoothing at most, 10 % better in V_c or smoothing.
fn dominates(m: (f64, f64, f64), fixed: (f64, f64, f64)) -> bool {
    m.0 <= fixed.0 + 0.0005
        && m.1 <= fixed.1 + 0.0005
        && m.2 <= fixed.2
        && (m.1 <= 0.9 * fixed.1 || m.2 <= 0.9 * fixed.2)
}

// ---------------------------------- what each firmware builds from text

/// Mainline's shaper type parser, written from its regular expressions:
/// `(\w+)\s*\((.*)\)$`, then arguments `(?:(\w+)\s*=\s*)?\s*([\d.]+)`: a
/// value of digits and dots, a float when it has a dot. Returns the name
/// and the named arguments; panics on what mainline refuses (mixed
/// named and positional arguments, values it cannot read).
fn parse_type(text: &str) -> (String, Vec<(String, String)>) {
    let text = text.trim();
    let Some(open) = text.find('(') else {
        assert!(
            text.chars().all(|c| c.is_alphanumeric() || c == '_'),
            "{text}"
        );
        return (text.to_string(), Vec::new());
    };
    assert!(text.ends_with(')'), "{text}");
    let name = text[..open].trim_end().to_string();
    assert!(
        name.chars().all(|c| c.is_alphanumeric() || c == '_'),
        "{text}"
    );
    let args = &text[open + 1..text.len() - 1];
    let mut out = Vec::new();
    for part in args.split(',') {
        let (key, value) = part.split_once('=').expect("named arguments only");
        let (key, value) = (key.trim(), value.trim());
        assert!(
            key.chars().all(|c| c.is_alphanumeric() || c == '_'),
            "{part}"
        );
        // `[\d.]+` takes the whole value only if it is digits and dots.
        assert!(
            !value.is_empty() && value.chars().all(|c| c.is_ascii_digit() || c == '.'),
            "mainline would not read `{value}` in {text}"
        );
        assert!(value.matches('.').count() <= 1, "{value}");
        out.push((key.to_string(), value.to_string()));
    }
    (name, out)
}

/// The impulses mainline builds for `type` at `freq` and damping `z`
/// (seconds), from the definitions in docs/firmware.md (mzv(n, t) by least
/// squares, ei(v_tol), and the named families through the library, whose
/// definitions `tests/tune_design.rs` checks).
fn mainline_impulses(text: &str, freq: f64, z: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let (name, args) = parse_type(text);
    let get = |k: &str| args.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
    let df = (1.0 - z * z).sqrt();
    let td = 1.0 / (freq * df);
    match name.as_str() {
        "mzv" if !args.is_empty() => {
            let n_text = get("n").expect("n");
            assert!(!n_text.contains('.'), "n must be an integer: {n_text}");
            let n: usize = n_text.parse().unwrap();
            let t: f64 = get("t").expect("t").parse().unwrap();
            if n < 3 || (n as f64) <= 2.0 * t + 1.0 + 1e-7 {
                return None;
            }
            let nf = n as f64;
            let tau = t * (nf - 2.0) / (nf - 2.0 * t - 1.0);
            let tj: Vec<f64> = (0..n).map(|j| j as f64 * t / (nf - 1.0)).collect();
            let mut m = nalgebra::DMatrix::<f64>::zeros(2 * n - 1, n);
            let mut rhs = nalgebra::DVector::<f64>::zeros(2 * n - 1);
            rhs[0] = 1.0;
            for j in 0..n {
                m[(0, j)] = 1.0;
                for k in 0..n - 1 {
                    let w = 2.0 * PI * (1.0 + k as f64 / tau) * tj[j];
                    m[(1 + 2 * k, j)] = w.cos();
                    m[(2 + 2 * k, j)] = w.sin();
                }
            }
            let pinv = m.clone().pseudo_inverse(1e-12).unwrap();
            let a0 = pinv * rhs;
            if a0.iter().any(|&x| x < -1e-5) {
                return None;
            }
            let k = (-2.0 * t * z * PI / ((nf - 1.0) * df)).exp();
            let a = (0..n).map(|j| a0[j] * k.powi(j as i32)).collect();
            Some((tj.iter().map(|x| x * td).collect(), a))
        }
        "ei" if !args.is_empty() => {
            let v: f64 = get("v_tol").expect("v_tol").parse().unwrap();
            let a1 = (0.24968 + 0.24961 * v)
                + ((0.80008 + 1.23328 * v) + (0.49599 + 3.17316 * v) * z) * z;
            let a3 = (0.25149 + 0.21474 * v)
                + ((-0.83249 + 1.41498 * v) + (0.85181 - 4.90094 * v) * z) * z;
            let t2 = 0.4999
                + (((0.46159 + 8.57843 * v) * v)
                    + (((4.26169 - 108.644 * v) * v) + ((1.75601 + 336.989 * v) * v) * z) * z)
                    * z;
            Some((vec![0.0, t2 * td, td], vec![a1, 1.0 - a1 - a3, a3]))
        }
        named => {
            let family = inshape::firmware::klipper::FixedFamily::from_name(named)
                .unwrap_or_else(|| panic!("mainline has no `{named}`"));
            let s = family.shaper(freq, z).unwrap();
            Some((s.times(), s.amplitudes()))
        }
    }
}

/// The impulses `firmware` runs for `c`, rebuilt from its configuration
/// text, and whether they keep the firmware's limits (from its source).
fn runs(firmware: Firmware, c: &Candidate, text: &str) -> (Vec<f64>, Vec<f64>) {
    let value = |key: &str| -> String {
        text.lines()
            .find_map(|l| l.strip_prefix(key).map(|v| v.trim().to_string()))
            .unwrap_or_else(|| panic!("no `{key}` in\n{text}"))
    };
    match firmware {
        Firmware::Klipper => {
            let t = value("shaper_type_x:");
            let f: f64 = value("shaper_freq_x:").parse().unwrap();
            let z: f64 = value("damping_ratio_x:").parse().unwrap();
            let (family, _) = parse_type(&t);
            let max = match family.as_str() {
                "zv" | "mzv" | "zvd" => 0.99,
                "ei" => 0.4,
                "2hump_ei" => 0.3,
                "3hump_ei" => 0.2,
                other => panic!("mainline has no `{other}`"),
            };
            assert!((0.0..=max).contains(&z), "{text}");
            let (t, a) = mainline_impulses(&t, f, z).expect("mainline refuses it");
            assert!(t.len() <= 10, "mainline holds 10 impulses: {text}");
            (t, a)
        }
        Firmware::KlipperFork if text.contains("shaper_type_x: custom") => {
            let list = |k: &str| -> Vec<f64> {
                value(k)
                    .split(',')
                    .map(|x| x.trim().parse().unwrap())
                    .collect()
            };
            let (a, t) = (list("shaper_a_x:"), list("shaper_t_x:"));
            assert!(
                a.len() <= 5 && a.len() == t.len(),
                "the fork holds 5: {text}"
            );
            assert!(a.iter().all(|x| x.abs() >= 0.001) && a.iter().sum::<f64>() >= 0.001);
            assert!(t.windows(2).all(|w| w[1] >= w[0]));
            let d = t[t.len() - 1] - t[0];
            assert!((t.len() == 1 || d >= 0.001) && d <= 0.2, "{text}");
            (t, a)
        }
        Firmware::KlipperFork => {
            let t = value("shaper_type_x:");
            assert!(!t.contains('('), "the fork reads no arguments: {text}");
            let f: f64 = value("shaper_freq_x:").parse().unwrap();
            let z: f64 = value("damping_ratio_x:").parse().unwrap();
            assert!(z <= 0.25, "{text}");
            mainline_impulses(&t, f, z).expect("the fork refuses it")
        }
        Firmware::Rrf => {
            let line = text.lines().find(|l| l.starts_with("M593")).unwrap();
            let field = |letter: char| -> Vec<f64> {
                let start = line.find(&format!(" {letter}")).unwrap() + 2;
                let rest = &line[start..];
                let end = rest.find(' ').unwrap_or(rest.len());
                rest[..end].split(':').map(|x| x.parse().unwrap()).collect()
            };
            let (h, d) = (field('H'), field('T'));
            assert!(h.len() < 5 && h.len() == d.len(), "{line}");
            let mut a = h.clone();
            a.push(1.0 - h.iter().sum::<f64>());
            assert!(*a.last().unwrap() > 0.0);
            let mut t = vec![0.0];
            t.extend(d);
            (t, a)
        }
        other => panic!("not checked here: {other} ({})", c.name),
    }
}

// ------------------------------------------------------------- the runs

/// The generated spectra with their tune results (all firmware), shared.
fn results() -> &'static Vec<(Spectrum, TuneResult)> {
    static RESULTS: OnceLock<Vec<(Spectrum, TuneResult)>> = OnceLock::new();
    RESULTS.get_or_init(|| {
        let mut spectra: Vec<Spectrum> = (0..GENERATED).map(|k| generated(k as u64)).collect();
        spectra.push(shipped("tests/data/calibration_data_x_synthetic.csv"));
        spectra
            .into_iter()
            .map(|s| {
                let peaks = identify(&s, &IdentifyOptions::default()).peaks;
                let run = inshape::RunOptions::default();
                let r = tune(
                    std::slice::from_ref(&s),
                    peaks,
                    &TuneOptions::default(),
                    &run,
                )
                .unwrap();
                (s, r)
            })
            .collect()
    })
}

/// Spectra generated for the statistics.
const GENERATED: usize = 30;

/// The scored spectrum of a shipped file, as `inshape tune` reads it.
fn shipped(path: &str) -> Spectrum {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path);
    let m = inshape::tune::load(&[p], None, None, &Default::default()).unwrap();
    m.datasets.into_iter().next().unwrap()
}

fn fixed_of(s: &Spectrum, r: &TuneResult) -> (f64, f64, f64) {
    let f = r.fixed_pick.to_shaper().unwrap();
    measures(s, &f.times(), &f.amplitudes())
}

#[test]
fn every_recommendation_is_rebuilt_from_its_text_and_remeasured() {
    for (k, (s, r)) in results().iter().enumerate() {
        let fixed = fixed_of(s, r);
        for firmware in [Firmware::Klipper, Firmware::KlipperFork, Firmware::Rrf] {
            let rec = r.recommendation_for(firmware).unwrap();
            let c = &r.candidates[rec.index];
            let text = candidate_config(firmware, Default::default(), c)
                .unwrap_or_else(|e| panic!("spectrum {k} {firmware}: {e}"));
            let (t, a) = runs(firmware, c, &text);
            let m = measures(s, &t, &a);
            // The reported measures are of what the firmware builds, up to
            // the text's rounding (RepRapFirmware's 7 decimals).
            let tol = |x: f64| 5e-6 + 1e-4 * x;
            assert!(
                (m.0 - c.vibrations).abs() <= tol(c.vibrations)
                    && (m.1 - c.vibrations_centroid).abs() <= tol(c.vibrations_centroid)
                    && (m.2 - c.smoothing_mm).abs() <= 1e-5 * c.smoothing_mm,
                "spectrum {k} {firmware} {}: {m:?} vs ({}, {}, {})",
                c.name,
                c.vibrations,
                c.vibrations_centroid,
                c.smoothing_mm
            );
            assert_eq!(
                dominates(m, fixed),
                rec.comparison.dominates,
                "spectrum {k} {firmware} {}",
                c.name
            );
        }
    }
}

#[test]
fn recommendations_dominate_the_fixed_pick_on_most_spectra() {
    let mut wins = [0usize; 3];
    let all = results();
    for (k, (s, r)) in all.iter().enumerate() {
        let fixed = fixed_of(s, r);
        let mut line = format!(
            "{k:2} fixed {:9} V {:.2} Vc {:.2} s {:.4}",
            r.fixed_pick.name,
            100.0 * fixed.0,
            100.0 * fixed.1,
            fixed.2
        );
        for (j, firmware) in [Firmware::Klipper, Firmware::KlipperFork, Firmware::Rrf]
            .into_iter()
            .enumerate()
        {
            let rec = r.recommendation_for(firmware).unwrap();
            let c = &r.candidates[rec.index];
            if rec.comparison.dominates {
                wins[j] += 1;
            }
            line += &format!(
                " | {} {} Vc {:.0}% s {:.0}%",
                firmware,
                c.name,
                100.0 * rec.comparison.vibrations_centroid_ratio,
                100.0 * rec.comparison.smoothing_ratio
            );
        }
        println!("{line}");
    }
    println!("wins of {}: {wins:?}", all.len());
    for w in wins {
        assert!(5 * w >= 4 * all.len(), "{wins:?} of {}", all.len());
    }
}

/// Item 2's plain scan, written here: mainline's `mzv(n, t)` for n = 3 to
/// 8, t every 0.2 periods, design damping 0.05, 0.1 and 0.15, frequencies
/// every 0.5 Hz from where the smoothing is the fixed pick's up to 1.5
/// times that; the first shaper that dominates the fixed pick, if any.
fn plain_scan(s: &Spectrum, fixed: (f64, f64, f64)) -> Option<String> {
    for n in 3..=8usize {
        let top = 0.5 * (n as f64 - 1.0) - 0.01;
        let ts: Vec<f64> = (0..)
            .map(|k| 0.3 + 0.2 * k as f64)
            .take_while(|&t| t < top)
            .collect();
        for t in ts {
            for z in [0.05, 0.1, 0.15] {
                let text = format!("mzv(n={n}, t={t:.1})");
                // The shape at 1 Hz; smoothing falls with the frequency.
                let Some((t1, a1)) = mainline_impulses(&text, 1.0, z) else {
                    continue;
                };
                let smooth_at = |f: f64| {
                    let t: Vec<f64> = t1.iter().map(|x| x / f).collect();
                    measures_smoothing(&t, &a1)
                };
                let mut f = 5.0;
                while smooth_at(f) > fixed.2 && f < 200.0 {
                    f += 0.5;
                }
                let end = 1.5 * f;
                while f <= end {
                    let t: Vec<f64> = t1.iter().map(|x| x / f).collect();
                    let last = t[t.len() - 1];
                    let v = remaining(s, &t, &a1, last);
                    if v <= fixed.0 + 0.0005 {
                        let m = measures(s, &t, &a1);
                        if dominates(m, fixed) {
                            return Some(format!("{text} at {f} Hz, damping {z}"));
                        }
                    }
                    f += 0.5;
                }
            }
        }
    }
    None
}

/// Smoothing alone (mm at 5000 mm/s² and 5 mm/s), as in [`measures`].
fn measures_smoothing(t: &[f64], a: &[f64]) -> f64 {
    let sum: f64 = a.iter().sum();
    let c = t.iter().zip(a).map(|(t, a)| t * a).sum::<f64>() / sum;
    let (acc, scv) = (5000.0, 5.0);
    let o90 = 2f64.sqrt()
        * t.iter()
            .zip(a)
            .filter(|(&ti, _)| ti >= c)
            .map(|(&ti, &ai)| ai * (scv + acc / 2.0 * (ti - c)) * (ti - c))
            .sum::<f64>()
        / sum;
    let o180 = t
        .iter()
        .zip(a)
        .map(|(&ti, &ai)| ai * acc / 2.0 * (ti - c).powi(2))
        .sum::<f64>()
        / sum;
    o90.max(o180)
}

#[test]
fn wherever_a_plain_scan_of_mainline_types_dominates_the_recommendations_do() {
    use rayon::prelude::*;
    let all = results();
    let found: Vec<Option<String>> = all
        .par_iter()
        .map(|(s, r)| plain_scan(s, fixed_of(s, r)))
        .collect();
    let mut count = 0;
    for (k, ((_, r), hit)) in all.iter().zip(&found).enumerate() {
        let Some(hit) = hit else { continue };
        count += 1;
        // Mainline runs what the scan found; the fork and RepRapFirmware
        // run it as impulses when it has at most 5.
        let rec = r.recommendation_for(Firmware::Klipper).unwrap();
        assert!(
            rec.comparison.dominates,
            "spectrum {k}: the scan found {hit}, klipper got {}",
            rec.candidate
        );
        for firmware in [Firmware::KlipperFork, Firmware::Rrf] {
            let n: usize = hit[6..].split(',').next().unwrap().parse().unwrap();
            if n <= 5 {
                let rec = r.recommendation_for(firmware).unwrap();
                assert!(
                    rec.comparison.dominates,
                    "spectrum {k}: the scan found {hit}, {firmware} got {}",
                    rec.candidate
                );
            }
        }
    }
    println!("the plain scan dominates on {count} of {}", all.len());
    assert!(count > 0);
}
