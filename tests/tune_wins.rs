//! `inshape tune` against the fixed pick on spectra like users have (issue
//! 21): generated spectra with two close modes, a broad hump, a weak
//! cross-axis peak and noise, and the shipped files. Every recommended
//! shaper is re-measured here by an implementation of the measures written
//! from their definitions (nothing shared with `inshape::tune::measures`),
//! rebuilt from its firmware's text by a parser written from mainline's
//! regular expressions, and held to its firmware's limits.

#[path = "common/smoothing.rs"]
mod smoothing;

use std::f64::consts::PI;
use std::path::PathBuf;
use std::sync::OnceLock;

use inshape::__bench::tune::config::candidate_config;
use inshape::__bench::tune::measured::{load, measure};
use inshape::__bench::tune::synth::{record, Synthesis};
use inshape::firmware::klipper::MainlineType;
use inshape::firmware::Axis;
use inshape::sim::{Plant, PlantMode};
use inshape::tune::input::InputFile;
use inshape::tune::{tune, CandidateKind, Firmware, Peak, Spectrum, TuneOptions, TuneResult};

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
}

/// Welch's bin spacing at 3200 Hz with 2048-sample segments.
const BIN_HZ: f64 = 3200.0 / 2048.0;

/// The modes of a machine as printers have them, `(frequency_hz, damping,
/// gain)`: a main mode, a second one 3 to 10 bins away, a weak cross-axis
/// peak and a broad hump (a heavily damped mode). Gains are set from the
/// share of the main peak's PSD each should reach, a mode's resonant
/// amplitude being `gain / (2 damping)`.
fn machine(seed: u64) -> Vec<(f64, f64, f64)> {
    let mut r = Stream(seed.wrapping_mul(7919).wrapping_add(17));
    let f1 = r.uniform(32.0, 75.0);
    let z1 = r.uniform(0.04, 0.12);
    let gap = (3 + (r.next() % 8) as usize) as f64 * BIN_HZ;
    let f2 = if r.next().is_multiple_of(2) {
        f1 + gap
    } else {
        f1 - gap
    };
    // (frequency, damping, share of the main peak's PSD) of the others.
    let others = [
        (f2, r.uniform(0.04, 0.12), r.uniform(0.25, 0.8)),
        // The weak cross-axis peak.
        (
            r.uniform(25.0, 120.0),
            r.uniform(0.03, 0.08),
            r.uniform(0.03, 0.08),
        ),
        // The broad hump.
        (
            r.uniform(80.0, 140.0),
            r.uniform(0.25, 0.4),
            r.uniform(0.03, 0.12),
        ),
    ];
    let main = 1.0 / (2.0 * z1);
    let mut modes = vec![(f1, z1, 1.0)];
    modes.extend(
        others
            .iter()
            .map(|&(f, z, share): &(f64, f64, f64)| (f, z, 2.0 * z * main * share.sqrt())),
    );
    modes
}

/// A resonance test of [`machine`]`(seed)` recorded by the crate's
/// simulator (the firmware's sweep, an ADXL345's noise, resolution and
/// cross-axis share), read as `inshape tune` reads a recording: the scored
/// spectrum and its peaks.
fn generated(seed: u64) -> (Spectrum, Vec<Peak>) {
    let modes = machine(seed)
        .into_iter()
        .map(|(f, z, g)| PlantMode::from_hertz(f, z).unwrap().with_gain(g).unwrap())
        .collect();
    let plant = Plant::new(modes).unwrap();
    let recording = record(&plant, &Synthesis::new(Axis::X, seed)).unwrap();
    let m = measure(&[InputFile::Recording(recording)], None, Some(Axis::X)).unwrap();
    (m.datasets.into_iter().next().unwrap(), m.peaks)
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
    let last = t.iter().copied().fold(f64::MIN, f64::max);
    (
        remaining(s, t, a, last),
        remaining(s, t, a, c),
        measures_smoothing(t, a),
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
fn runs(firmware: Firmware, text: &str) -> (Vec<f64>, Vec<f64>) {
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
            // The run-time command says the same once split as the G-code
            // parser splits it (shell-style words, `KEY=VALUE` at the first
            // `=`; `#`, `;` and `*` would end the parameters).
            let line = text
                .lines()
                .find_map(|l| l.strip_prefix("# at run time: "))
                .unwrap_or_else(|| panic!("no SET_INPUT_SHAPER in\n{text}"));
            assert!(!line.contains(['#', ';', '*']), "{line}");
            let words = shell_words(line);
            assert_eq!(words[0], "SET_INPUT_SHAPER", "{line}");
            let param = |key: &str| -> String {
                words
                    .iter()
                    .find_map(|w| {
                        w.split_once('=')
                            .filter(|(k, _)| *k == key)
                            .map(|(_, v)| v.to_string())
                    })
                    .unwrap_or_else(|| panic!("no {key} in {line}"))
            };
            assert_eq!(param("SHAPER_TYPE_X"), t.replace(' ', ""), "{line}");
            assert_eq!(param("SHAPER_FREQ_X").parse::<f64>().unwrap(), f, "{line}");
            assert_eq!(
                param("DAMPING_RATIO_X").parse::<f64>().unwrap(),
                z,
                "{line}"
            );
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
            // 3.6: H the amplitudes of all impulses but the last (which is
            // 1 minus their sum), T each one's delay from the first
            // (`AxisShaper.cpp`, `MaxImpulses = 5`).
            let line = text.lines().find(|l| l.starts_with("M593")).unwrap();
            assert!(line.starts_with("M593 P\"custom\" H"), "{line}");
            let (h, d) = (m593_field(line, 'H'), m593_field(line, 'T'));
            assert!(h.len() < 5 && h.len() == d.len(), "{line}");
            let mut a = h.clone();
            a.push(1.0 - h.iter().sum::<f64>());
            assert!(*a.last().unwrap() > 0.0);
            let mut t = vec![0.0];
            t.extend(d);
            (t, a)
        }
        Firmware::Rrf35 => {
            // 3.4/3.5: H the cumulative amplitudes of all impulses but the
            // last, T the durations between consecutive impulses
            // (RepRapFirmware's `AxisShaper.cpp`, `MaxExtraImpulses = 4`).
            let line = text.lines().find(|l| l.starts_with("M593")).unwrap();
            assert!(line.starts_with("M593 P\"custom\" H"), "{line}");
            let (h, d) = (m593_field(line, 'H'), m593_field(line, 'T'));
            assert!(h.len() <= 4 && h.len() == d.len(), "{line}");
            assert!(h.windows(2).all(|w| w[1] >= w[0]) && h[h.len() - 1] < 1.0);
            let mut a = vec![h[0]];
            a.extend(h.windows(2).map(|w| w[1] - w[0]));
            a.push(1.0 - h[h.len() - 1]);
            let mut t = vec![0.0];
            for x in d {
                t.push(t[t.len() - 1] + x);
            }
            (t, a)
        }
        Firmware::Marlin => {
            // `M593 X F<freq> D<zeta>`: ZV, zeta within [0, 1]
            // (Marlin's `M593.cpp`).
            let line = text.lines().find(|l| l.starts_with("M593")).unwrap();
            let words: Vec<&str> = line.split_whitespace().collect();
            assert_eq!(words[..2], ["M593", "X"], "{line}");
            let number = |letter: char| -> f64 {
                words
                    .iter()
                    .find_map(|w| w.strip_prefix(letter))
                    .unwrap_or_else(|| panic!("no {letter} in {line}"))
                    .parse()
                    .unwrap()
            };
            let (f, z) = (number('F'), number('D'));
            assert!((0.0..=1.0).contains(&z) && f > 0.0, "{line}");
            // Marlin's `Stepper::set_shaping_frequency` delays the echo by
            // STEPPER_TIMER_RATE / 2 / F ticks: half the undamped period.
            // `set_shaping_damping_ratio` gives the echo q/128 of the step,
            // q the floor of its cubic fit of 128 K/(1+K) in zeta.
            let q = (64.44056192 - 99.02008832 * z - 7.58095488 * z * z + 43.073216 * z * z * z)
                .floor();
            // The fit stays within one step of 128 K/(1+K).
            let k = (-z * PI / (1.0 - z * z).sqrt()).exp();
            assert!((q - 128.0 * k / (1.0 + k)).abs() < 1.0, "{line}");
            (vec![0.0, 0.5 / f], vec![1.0 - q / 128.0, q / 128.0])
        }
    }
}

/// The numbers after ` <letter>` in an `M593` line, `:`-separated.
fn m593_field(line: &str, letter: char) -> Vec<f64> {
    let start = line.find(&format!(" {letter}")).unwrap() + 2;
    let rest = &line[start..];
    let end = rest.find(' ').unwrap_or(rest.len());
    rest[..end].split(':').map(|x| x.parse().unwrap()).collect()
}

/// `line` split into words as a POSIX shell splits them (double quotes
/// group, and are removed), as Klipper's G-code parser splits extended
/// parameters.
fn shell_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let (mut word, mut quoted, mut any) = (String::new(), false, false);
    for ch in line.chars() {
        match ch {
            '"' => {
                quoted = !quoted;
                any = true;
            }
            c if c.is_whitespace() && !quoted => {
                if any {
                    words.push(std::mem::take(&mut word));
                    any = false;
                }
            }
            c => {
                word.push(c);
                any = true;
            }
        }
    }
    assert!(!quoted, "unbalanced quotes in {line}");
    if any {
        words.push(word);
    }
    words
}

// ------------------------------------------------------------- the runs

/// The generated spectra with their tune results (all firmware), shared.
fn results() -> &'static Vec<(Spectrum, TuneResult)> {
    static RESULTS: OnceLock<Vec<(Spectrum, TuneResult)>> = OnceLock::new();
    RESULTS.get_or_init(|| {
        use rayon::prelude::*;
        let mut spectra: Vec<(Spectrum, Vec<Peak>)> = (0..GENERATED as u64)
            .into_par_iter()
            .map(generated)
            .collect();
        spectra.push(shipped("tests/data/calibration_data_x_synthetic.csv"));
        spectra.push(shipped("tests/data/raw_data_x_synthetic.csv.gz"));
        spectra
            .into_iter()
            .map(|(s, peaks)| {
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
fn shipped(path: &str) -> (Spectrum, Vec<Peak>) {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path);
    let m = load(&[p], None, None, &Default::default()).unwrap();
    (m.datasets.into_iter().next().unwrap(), m.peaks)
}

fn fixed_of(s: &Spectrum, r: &TuneResult) -> (f64, f64, f64) {
    let f = r.fixed_pick.to_shaper().unwrap();
    measures(s, &f.times(), &f.amplitudes())
}

#[test]
fn every_recommendation_is_rebuilt_from_its_text_and_remeasured() {
    for (k, (s, r)) in results().iter().enumerate() {
        let fixed = fixed_of(s, r);
        for firmware in Firmware::ALL {
            let rec = r.recommendation_for(firmware).unwrap();
            let c = &r.candidates[rec.index];
            // The fixed pick itself where nothing the firmware runs beats it.
            let is_pick =
                c.name == r.fixed_pick.name && c.frequency_hz == r.fixed_pick.frequency_hz;
            // Marlin runs only its own ZV (a twin of a scanned or tuned zv).
            assert!(
                rec.comparison.dominates
                    || is_pick
                    || (firmware == Firmware::Marlin && c.kind == CandidateKind::Marlin),
                "spectrum {k} {firmware}: {} neither dominates nor is the fixed pick {}",
                c.name,
                r.fixed_pick.name
            );
            let text = candidate_config(firmware, Default::default(), c)
                .unwrap_or_else(|e| panic!("spectrum {k} {firmware}: {e}"));
            let (t, a) = runs(firmware, &text);
            let m = measures(s, &t, &a);
            // The reported measures are of what the firmware builds, up to
            // the text's rounding (RepRapFirmware's 7 decimals, summed by
            // 3.4/3.5).
            let tol = |x: f64| 5e-6 + 1e-4 * x;
            assert!(
                (m.0 - c.vibrations).abs() <= tol(c.vibrations)
                    && (m.1 - c.vibrations_centroid).abs() <= tol(c.vibrations_centroid)
                    && (m.2 - c.smoothing_mm).abs() <= tol(c.smoothing_mm),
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
    // At least 80 % for each: mainline with its tuned types, the fork and
    // RepRapFirmware with custom shapers too. Where mainline loses, no
    // shaper of its space found by brute force dominates either
    // (`probe_of_mainline_design_space_where_mainline_loses`, docs/tune.md).
    for w in &wins {
        assert!(5 * w >= 4 * all.len(), "{wins:?} of {}", all.len());
    }
}

/// A descent from the fixed pick's own impulses written here: Nelder-Mead
/// over their times and amplitudes minimising `V_c` with the reference
/// vibrations and smoothing held at most the fixed pick's (an exact
/// penalty), inside the fork's limits (amplitudes of at least 0.001, at
/// most 0.2 s). The result when it dominates the fixed pick by the rule.
fn descent(s: &Spectrum, r: &TuneResult) -> Option<(f64, f64, f64)> {
    let pick = r.fixed_pick.to_shaper().unwrap();
    let (t0, a0) = (pick.times(), pick.amplitudes());
    let fixed = measures(s, &t0, &a0);
    let n = t0.len();
    let unpack = |x: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let mut t = vec![0.0];
        t.extend_from_slice(&x[..n - 1]);
        let a: Vec<f64> = x[n - 1..].to_vec();
        let sum: f64 = a.iter().sum();
        (t, a.iter().map(|v| v / sum).collect())
    };
    let cost = |x: &[f64]| -> f64 {
        let (t, a) = unpack(x);
        let ok =
            t.windows(2).all(|w| w[1] > w[0]) && t[n - 1] <= 0.2 && a.iter().all(|&v| v >= 0.001);
        if !ok {
            return f64::INFINITY;
        }
        let m = measures(s, &t, &a);
        m.1 + 10.0 * ((m.0 - fixed.0).max(0.0) + (m.2 / fixed.2 - 1.0).max(0.0))
    };
    let mut x: Vec<f64> = t0[1..].to_vec();
    x.extend_from_slice(&a0);
    let best = nelder_mead(&cost, &x, 3000);
    let (t, a) = unpack(&best);
    let m = measures(s, &t, &a);
    dominates(m, fixed).then_some(m)
}

/// Nelder-Mead (reflection, expansion, contraction, shrink) from `x0` with
/// 5 % initial steps, `iterations` at most.
fn nelder_mead(f: &dyn Fn(&[f64]) -> f64, x0: &[f64], iterations: usize) -> Vec<f64> {
    let d = x0.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = (0..=d)
        .map(|k| {
            let mut x = x0.to_vec();
            if k > 0 {
                x[k - 1] *= 1.05;
            }
            let v = f(&x);
            (x, v)
        })
        .collect();
    for _ in 0..iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let centre: Vec<f64> = (0..d)
            .map(|i| simplex[..d].iter().map(|p| p.0[i]).sum::<f64>() / d as f64)
            .collect();
        let along = |c: f64| -> Vec<f64> {
            (0..d)
                .map(|i| centre[i] + c * (simplex[d].0[i] - centre[i]))
                .collect()
        };
        let reflected = along(-1.0);
        let fr = f(&reflected);
        if fr < simplex[0].1 {
            let expanded = along(-2.0);
            let fe = f(&expanded);
            simplex[d] = if fe < fr {
                (expanded, fe)
            } else {
                (reflected, fr)
            };
        } else if fr < simplex[d - 1].1 {
            simplex[d] = (reflected, fr);
        } else {
            let contracted = along(0.5);
            let fc = f(&contracted);
            if fc < simplex[d].1 {
                simplex[d] = (contracted, fc);
            } else {
                let best = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    let x: Vec<f64> = (0..d).map(|i| best[i] + 0.5 * (p.0[i] - best[i])).collect();
                    let v = f(&x);
                    *p = (x, v);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex.swap_remove(0).0
}

#[test]
fn wherever_a_descent_from_the_fixed_pick_dominates_the_fork_and_rrf_do() {
    use rayon::prelude::*;
    let all = results();
    let found: Vec<Option<(f64, f64, f64)>> = all.par_iter().map(|(s, r)| descent(s, r)).collect();
    let mut count = 0;
    for (k, ((_, r), hit)) in all.iter().zip(&found).enumerate() {
        let Some(m) = hit else { continue };
        count += 1;
        for firmware in [Firmware::KlipperFork, Firmware::Rrf] {
            let rec = r.recommendation_for(firmware).unwrap();
            assert!(
                rec.comparison.dominates,
                "spectrum {k}: the descent found V {:.4} V_c {:.4} s {:.4}; {firmware} got {}",
                m.0, m.1, m.2, rec.candidate
            );
        }
    }
    println!("the descent dominates on {count} of {}", all.len());
    assert!(count > 0);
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

/// Smoothing (mm at 5000 mm/s² and 5 mm/s), from its definition.
fn measures_smoothing(t: &[f64], a: &[f64]) -> f64 {
    smoothing::smoothing(t, a, 5000.0, 5.0)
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

#[test]
fn no_point_of_the_custom_front_is_dominated_by_another() {
    let mut points = 0;
    for (k, (s, r)) in results().iter().enumerate() {
        // (V_c, smoothing) of every point, measured here.
        let front: Vec<(f64, f64)> = r
            .pareto
            .iter()
            .map(|c| {
                let p = c.to_shaper().unwrap();
                let m = measures(s, &p.times(), &p.amplitudes());
                (m.1, m.2)
            })
            .collect();
        assert!(r.custom.is_none() || !front.is_empty(), "spectrum {k}");
        for (i, p) in front.iter().enumerate() {
            for (j, q) in front.iter().enumerate() {
                let dominated = q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1);
                assert!(
                    i == j || !dominated,
                    "spectrum {k}: front point {} (V_c {:.5}, {:.5} mm) dominates point {} (V_c {:.5}, {:.5} mm)",
                    j + 1,
                    q.0,
                    q.1,
                    i + 1,
                    p.0,
                    p.1
                );
            }
        }
        points += front.len();
    }
    println!("{points} front points on {} spectra", results().len());
}

// ------------------------------------------- mainline's space, by brute force

/// A grid of mainline's design space: the named types, `mzv(n, t)` for
/// n = 3 to 10 with `t` every `t_step` below (n - 1) / 2, `ei(v_tol)` with
/// `v_tol` every `v_tol_step` to 0.3, each at the damping ratios up to the
/// family's maximum, at frequencies every `frequency_step` (relative) from
/// where the smoothing is the fixed pick's up to `span` times that.
struct Grid {
    t_step: f64,
    v_tol_step: f64,
    dampings: &'static [f64],
    frequency_step: f64,
    span: f64,
}

/// The brute-force probe: damping ratios every 0.02 to 0.3 and every 0.05
/// above, frequencies 0.4 % apart (6404 shapes, about 1.2 million points
/// per spectrum).
const FULL: Grid = Grid {
    t_step: 0.1,
    v_tol_step: 0.005,
    dampings: &[
        0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.22, 0.24, 0.26, 0.28, 0.3,
        0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95,
    ],
    frequency_step: 0.004,
    span: 2.2,
};

/// The probe the suite runs on every spectrum (599 shapes, about 1/50 of
/// [`FULL`]'s points).
const CHEAP: Grid = Grid {
    t_step: 0.3,
    v_tol_step: 0.02,
    dampings: &[0.05, 0.1, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9],
    frequency_step: 0.01,
    span: 1.5,
};

/// Every shape (type, damping ratio) of `grid` that mainline builds.
fn probe_shapes(grid: &Grid) -> Vec<(MainlineType, f64)> {
    use inshape::firmware::klipper::FixedFamily;
    let mut types: Vec<MainlineType> = FixedFamily::ALL
        .into_iter()
        .map(|family| MainlineType::Named { family })
        .collect();
    for n in 3..=10usize {
        let top = 0.5 * (n as f64 - 1.0);
        types.extend(
            (0..)
                .map(|k| 0.2 + k as f64 * grid.t_step)
                .take_while(|&t| t < top - 1e-6)
                .map(|t| MainlineType::Mzv {
                    n,
                    t: (t * 1000.0).round() / 1000.0,
                }),
        );
    }
    types.extend(
        (1..)
            .map(|k| k as f64 * grid.v_tol_step)
            .take_while(|&v| v <= 0.3 + 1e-9)
            .map(|v| MainlineType::Ei {
                v_tol: (v * 1000.0).round() / 1000.0,
            }),
    );
    let mut out = Vec::new();
    for ty in types {
        let max = ty.family().max_damping();
        for &z in grid.dampings.iter().filter(|&&z| z <= max) {
            if ty.shaper(1.0, z).is_ok() {
                out.push((ty, z));
            }
        }
    }
    out
}

/// What the probe found on one spectrum: the dominating shaper of least
/// V_c if any, else the point inside the bounds (V, V_c and smoothing at
/// most the fixed pick's, V and V_c within the 0.05-point slack) with the
/// largest gain, and the point with a 10 % gain whose bounds are broken
/// least.
#[derive(Debug, Default)]
struct Probe {
    tried: usize,
    /// Name, measures, impulse count.
    dominating: Option<(String, (f64, f64, f64), usize)>,
    best_inside: Option<(f64, String, (f64, f64, f64))>,
    least_violation: Option<(f64, String, (f64, f64, f64))>,
}

/// The probe of `grid` on `s` against `fixed` (frequencies written with 2
/// decimals, rounded up). Screened with the library's measures (fast);
/// every point it reports is re-measured here.
fn probe(
    s: &Spectrum,
    fixed: (f64, f64, f64),
    grid: &Grid,
    shapes: &[(MainlineType, f64)],
) -> Probe {
    use inshape::__bench::tune::measures::{Clock, Scorer};
    let scorer = Scorer::new(std::slice::from_ref(s)).unwrap();
    let motion = scorer.motion();
    let mut out = Probe::default();
    for &(ty, z) in shapes {
        let shape = ty.shaper(1.0, z).unwrap();
        let smooth = |f: f64| motion.smoothing(&shape.time_scaled(1.0 / f).unwrap());
        let (mut lo, mut hi) = (1.0f64, 1000.0f64);
        for _ in 0..60 {
            let mid = (lo * hi).sqrt();
            if smooth(mid) > fixed.2 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let mut f = hi;
        while f <= grid.span * hi && f <= 200.0 {
            let written = (f * 100.0).ceil() / 100.0;
            f *= 1.0 + grid.frequency_step;
            let shaper = ty.shaper(written, z).unwrap();
            out.tried += 1;
            let v = scorer.remaining(&shaper, Clock::LastImpulse);
            if v > fixed.0 + 0.01 {
                continue;
            }
            let vc = scorer.remaining(&shaper, Clock::Centroid);
            let sm = motion.smoothing(&shaper);
            let m = (v, vc, sm);
            let name = format!("{} @ {written} Hz, damping {z:.2}", ty.config_value());
            let gain = (1.0 - vc / fixed.1).max(1.0 - sm / fixed.2);
            let inside = v <= fixed.0 + 0.0005 && vc <= fixed.1 + 0.0005 && sm <= fixed.2;
            if inside && out.best_inside.as_ref().is_none_or(|b| gain > b.0) {
                out.best_inside = Some((gain, name.clone(), m));
            }
            if gain >= 0.1 && sm <= fixed.2 {
                let excess = (v - fixed.0 - 0.0005).max(0.0) + (vc - fixed.1 - 0.0005).max(0.0);
                if out.least_violation.as_ref().is_none_or(|b| excess < b.0) {
                    out.least_violation = Some((excess, name.clone(), m));
                }
            }
            if inside && gain >= 0.1 && out.dominating.as_ref().is_none_or(|d| vc < (d.1).1) {
                out.dominating = Some((name, m, ty.impulses()));
            }
        }
    }
    // Re-measure what is reported with the measures written here.
    let again = |name: &str| {
        let (text, rest) = name.split_once(" @ ").unwrap();
        let (f, z) = rest.split_once(" Hz, damping ").unwrap();
        let (t, a) = mainline_impulses(text, f.parse().unwrap(), z.parse().unwrap()).unwrap();
        measures(s, &t, &a)
    };
    if let Some(d) = &mut out.dominating {
        d.1 = again(&d.0);
        assert!(dominates(d.1, fixed), "{d:?} vs {fixed:?}");
    }
    for b in [&mut out.best_inside, &mut out.least_violation]
        .into_iter()
        .flatten()
    {
        b.2 = again(&b.1);
    }
    out
}

/// Mainline's design space probed by brute force where its recommendation
/// does not dominate the fixed pick (minutes: run with `cargo test
/// --release --test tune_wins -- --ignored --nocapture probe`). The
/// figures are in docs/tune.md.
#[test]
#[ignore = "expensive: a brute-force probe of mainline's design space"]
fn probe_of_mainline_design_space_where_mainline_loses() {
    use rayon::prelude::*;
    let shapes = probe_shapes(&FULL);
    let all = results();
    let losing: Vec<usize> = (0..all.len())
        .filter(|&k| {
            !all[k]
                .1
                .recommendation_for(Firmware::Klipper)
                .unwrap()
                .comparison
                .dominates
        })
        .collect();
    println!("{} shapes; mainline loses on {losing:?}", shapes.len());
    let found: Vec<Probe> = losing
        .par_iter()
        .map(|&k| probe(&all[k].0, fixed_of(&all[k].0, &all[k].1), &FULL, &shapes))
        .collect();
    let pct = |m: (f64, f64, f64)| {
        format!(
            "V {:.2} % V_c {:.2} % s {:.4} mm",
            100.0 * m.0,
            100.0 * m.1,
            m.2
        )
    };
    for (&k, p) in losing.iter().zip(&found) {
        let (s, r) = &all[k];
        let fixed = fixed_of(s, r);
        println!(
            "spectrum {k}: fixed {} @ {:?} Hz: {} ({} points tried)",
            r.fixed_pick.name,
            r.fixed_pick.frequency_hz,
            pct(fixed),
            p.tried
        );
        match &p.dominating {
            Some((name, m, _)) => println!("  DOMINATES: {name}: {}", pct(*m)),
            None => println!("  nothing dominates"),
        }
        if let Some((gain, name, m)) = &p.best_inside {
            println!(
                "  best inside the bounds: {name}: {} (gain {:.1} %)",
                pct(*m),
                100.0 * gain
            );
        }
        if let Some((excess, name, m)) = &p.least_violation {
            println!(
                "  10 % gain, least excess: {name}: {} (excess {:.2} points)",
                pct(*m),
                100.0 * excess
            );
        }
    }
    let missed: Vec<usize> = losing
        .iter()
        .zip(&found)
        .filter(|(_, p)| p.dominating.is_some())
        .map(|(&k, _)| k)
        .collect();
    assert!(
        missed.is_empty(),
        "the probe finds a dominating mainline shaper on {missed:?}, the recommendation does not"
    );
}

/// A cheap probe ([`CHEAP`]) of mainline's space on every spectrum:
/// wherever it finds a shaper that dominates the fixed pick, mainline's
/// recommendation dominates too, and the fork's and RepRapFirmware's
/// where that shaper has at most 5 impulses (they run it as impulses).
#[test]
fn wherever_a_probe_of_mainline_types_dominates_the_recommendations_do() {
    use rayon::prelude::*;
    let shapes = probe_shapes(&CHEAP);
    let all = results();
    let found: Vec<Probe> = all
        .par_iter()
        .map(|(s, r)| probe(s, fixed_of(s, r), &CHEAP, &shapes))
        .collect();
    let mut count = 0;
    for (k, ((_, r), p)) in all.iter().zip(&found).enumerate() {
        let Some((name, m, impulses)) = &p.dominating else {
            continue;
        };
        count += 1;
        let mut firmware = vec![Firmware::Klipper];
        if *impulses <= 5 {
            firmware.extend([Firmware::KlipperFork, Firmware::Rrf]);
        }
        for firmware in firmware {
            let rec = r.recommendation_for(firmware).unwrap();
            assert!(
                rec.comparison.dominates,
                "spectrum {k}: the probe found {name} (V {:.4} V_c {:.4} s {:.4}); {firmware} got {}",
                m.0,
                m.1,
                m.2,
                rec.candidate
            );
        }
    }
    println!(
        "the probe ({} shapes) dominates on {count} of {}",
        shapes.len(),
        all.len()
    );
    assert!(count > 0);
}
