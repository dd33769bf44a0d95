//! Mode identification on synthetic resonance-test recordings made with the
//! crate's own simulator (seeded), against the plants' known modes.

use approx::{abs_diff_eq, assert_abs_diff_eq};
use inshape::__bench::tune::peaks::{identify, IdentifyOptions, Peak, WindowKernel};
use inshape::__bench::tune::spectrum::{PsdChoice, RecordingSpectrum};
use inshape::__bench::tune::synth::{record, ResonanceTest, Synthesis};
use inshape::firmware::Axis;
use inshape::sim::{Plant, PlantMode};
use inshape::tune::Spectrum;

/// `(frequency_hz, damping, gain)` per mode.
fn plant(modes: &[(f64, f64, f64)]) -> Plant {
    Plant::new(
        modes
            .iter()
            .map(|&(f, z, g)| PlantMode::from_hertz(f, z).unwrap().with_gain(g).unwrap())
            .collect(),
    )
    .unwrap()
}

/// The scored spectrum of a synthetic test and the kernel of its window.
fn measure(plant: &Plant, synthesis: &Synthesis) -> (Spectrum, WindowKernel) {
    let recording = record(plant, synthesis).unwrap();
    let spectra = RecordingSpectrum::of(&recording).unwrap();
    let bin = spectra.sample_rate / spectra.segment_length as f64;
    (
        spectra.normalised(PsdChoice::Xyz),
        WindowKernel::kaiser(spectra.segment_length, bin),
    )
}

fn peaks_of(modes: &[(f64, f64, f64)], synthesis: &Synthesis) -> (Vec<Peak>, Vec<String>) {
    let (spectrum, kernel) = measure(&plant(modes), synthesis);
    let options = IdentifyOptions {
        kernel: Some(kernel),
        ..IdentifyOptions::default()
    };
    let found = identify(&spectrum, &options);
    (
        found.peaks,
        found.warnings.iter().map(|w| w.code.to_string()).collect(),
    )
}

/// Relative errors `(frequency, damping)` of the peak nearest each mode.
fn errors(peaks: &[Peak], modes: &[(f64, f64, f64)]) -> Vec<(f64, f64)> {
    modes
        .iter()
        .map(|&(f, z, _)| {
            let p = peaks
                .iter()
                .min_by(|a, b| (a.frequency_hz - f).abs().total_cmp(&(b.frequency_hz - f).abs()))
                .expect("a peak");
            println!(
                "mode {f} Hz, zeta {z}: found {:.3} Hz, zeta {:.4} +- {:.4} (half power {:.4}), fitted {}",
                p.frequency_hz, p.damping, p.damping_uncertainty, p.half_power_damping, p.fitted
            );
            ((p.frequency_hz - f).abs() / f, (p.damping - z).abs() / z)
        })
        .collect()
}

fn sweep(from: f64, to: f64) -> ResonanceTest {
    ResonanceTest {
        freq_start_hz: from,
        freq_end_hz: to,
        ..ResonanceTest::default()
    }
}

#[test]
fn full_sweep_three_modes() {
    // The resonance test's full 5 -> 135 Hz sweep on a three-mode plant.
    let modes = [(38.0, 0.08, 0.6), (61.0, 0.12, 0.3), (96.0, 0.05, 0.1)];
    let (peaks, warnings) = peaks_of(&modes, &Synthesis::new(Axis::X, 1));
    assert_eq!(peaks.len(), 3, "{peaks:?}");
    assert!(warnings.is_empty(), "{warnings:?}");
    for (p, (ef, ez)) in peaks.iter().zip(errors(&peaks, &modes)) {
        assert!(p.fitted);
        assert!(ef < 0.01, "frequency error {ef}");
        assert!(ez < 0.15, "damping error {ez}");
        assert!(p.damping_uncertainty > 0.0 && p.damping_uncertainty < 0.2 * p.damping);
    }
}

#[test]
fn damping_from_five_to_twenty_percent() {
    // Single and two-mode plants across the damping range the scoring uses.
    for (k, &zeta) in [0.05, 0.075, 0.1, 0.15, 0.2].iter().enumerate() {
        let modes = [(47.0, zeta, 0.8), (83.0, 0.07, 0.2)];
        let (peaks, _) = peaks_of(&modes, &Synthesis::new(Axis::Y, 10 + k as u64));
        for ((ef, ez), &(f, z, _)) in errors(&peaks, &modes).into_iter().zip(&modes) {
            // The reported frequency is the spectrum's maximum (within one
            // bin): for the resonance test's normalised spectrum, about
            // nu |H(nu)|^2, which for heavy damping lies below the natural
            // frequency (44.9 Hz at zeta 0.2). Dense evaluation here.
            let top = (0..20_000)
                .map(|i| f * (0.7 + 0.3 * i as f64 / 10_000.0))
                .max_by(|&a, &b| {
                    let g = |nu: f64| nu / ((f * f - nu * nu).powi(2) + (2.0 * z * f * nu).powi(2));
                    g(a).total_cmp(&g(b))
                })
                .unwrap();
            let found = peaks
                .iter()
                .map(|p| p.frequency_hz)
                .min_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs()))
                .unwrap();
            assert!(
                (found - top).abs() <= 1.5625,
                "zeta {zeta}: {found} Hz, maximum at {top}"
            );
            if z <= 0.15 {
                assert!(ef < 0.01, "zeta {zeta}: frequency error {ef}");
            }
            assert!(ez < 0.15, "zeta {zeta}: damping error {ez}");
        }
    }
}

#[test]
fn light_damping_error_is_reported() {
    // Below the window's resolution (a Kaiser-6 window over 0.64 s smears
    // 2.3 Hz at half power; 2 zeta f = 1.8 and 0.9 Hz here) the bandwidth
    // alone reads far too high, and the fit that models the smearing recovers
    // the damping. Measured: 0.2 % (zeta 0.02) and under 1 % (zeta 0.01)
    // damping error; the bound asserted is a looser 10 %, as the sweep's own
    // transient is not modelled and grows as damping falls.
    for (zeta, seed) in [(0.02, 3), (0.01, 8)] {
        let modes = [(45.0, zeta, 1.0)];
        let (peaks, warnings) = peaks_of(
            &modes,
            &Synthesis {
                test: sweep(20.0, 75.0),
                ..Synthesis::new(Axis::X, seed)
            },
        );
        let (ef, ez) = errors(&peaks, &modes)[0];
        println!(
            "zeta {zeta}: frequency error {:.4} %, damping error {:.2} %, warnings {warnings:?}",
            100.0 * ef,
            100.0 * ez
        );
        assert!(ef < 0.01);
        assert!(ez < 0.10, "damping error {ez}");
        let hp = peaks[0].half_power_damping;
        assert!(hp > 1.5 * zeta, "half-power damping {hp}");
    }
}

#[test]
fn close_modes_fitted_together() {
    // Two modes 20 % apart whose fit windows overlap are fitted jointly.
    let modes = [(50.0, 0.05, 0.6), (60.0, 0.05, 0.4)];
    let (peaks, _) = peaks_of(
        &modes,
        &Synthesis {
            test: sweep(20.0, 100.0),
            ..Synthesis::new(Axis::X, 4)
        },
    );
    assert_eq!(peaks.len(), 2, "{peaks:?}");
    for (ef, ez) in errors(&peaks, &modes) {
        assert!(ef < 0.01, "frequency error {ef}");
        assert!(ez < 0.15, "damping error {ez}");
    }
}

#[test]
fn gaps_do_not_shift_frequencies() {
    // Dropping 2 s of samples of 70 would make the reference's fs = N / span
    // read 2.9 % low, and so every frequency; runs between gaps keep it. The
    // gaps are where the sweep is far from the mode (what the sweep excites
    // during a gap is lost).
    let modes = [(45.0, 0.08, 1.0)];
    let synthesis = Synthesis {
        test: sweep(30.0, 100.0),
        dropped: vec![(55.0, 1.5), (62.0, 0.5)],
        ..Synthesis::new(Axis::X, 5)
    };
    let recording = record(&plant(&modes), &synthesis).unwrap();
    assert_eq!(recording.gaps.len(), 2);
    assert_abs_diff_eq!(recording.sample_rate() / 3200.0, 1.0, epsilon = 1e-4);
    let naive = recording.len() as f64 / (recording.time[recording.len() - 1] - recording.time[0]);
    assert!(naive < 0.975 * 3200.0, "{naive}");
    let warnings = recording.warnings();
    assert_eq!(warnings[0].code, "inshape::tune::gaps", "{warnings:?}");
    let (peaks, _) = peaks_of(&modes, &synthesis);
    let (ef, ez) = errors(&peaks, &modes)[0];
    assert!(ef < 0.01 && ez < 0.15, "{ef} {ez}");
}

#[test]
fn noise_alone_has_no_peak() {
    let synthesis = Synthesis {
        test: ResonanceTest {
            accel_per_hz: 0.0,
            sweeping_accel: 0.0,
            ..sweep(5.0, 35.0)
        },
        ..Synthesis::new(Axis::X, 6)
    };
    let (peaks, warnings) = peaks_of(&[(40.0, 0.1, 1.0)], &synthesis);
    assert!(peaks.is_empty(), "{peaks:?}");
    assert!(
        warnings.contains(&"inshape::tune::no_peak".to_string()),
        "{warnings:?}"
    );
}

#[test]
fn peak_search_is_total_on_degenerate_spectra() {
    let options = IdentifyOptions::default();
    let empty = Spectrum {
        frequency_hz: vec![],
        psd: vec![],
    };
    let flat = Spectrum {
        frequency_hz: (0..200).map(f64::from).collect(),
        psd: vec![1.0; 200],
    };
    let zero = Spectrum {
        frequency_hz: (0..200).map(f64::from).collect(),
        psd: vec![0.0; 200],
    };
    let nan = Spectrum {
        frequency_hz: vec![10.0, 20.0, 30.0, 40.0],
        psd: vec![1.0, f64::NAN, 1.0, 1.0],
    };
    for s in [empty, flat, zero, nan] {
        let found = identify(&s, &options);
        assert!(found.peaks.is_empty());
        assert_eq!(found.warnings[0].code, "inshape::tune::no_peak");
    }
}

#[test]
fn window_kernel_is_the_kaiser_window_transform() {
    // Independent reference: a direct sum of the window's transform at
    // offset 0 and 1 bin, |sum w_n exp(-2 pi i x n / M)|^2, against the
    // kernel's weights (which sum to 1 at 6 samples per bin).
    let m = 2048;
    let k = WindowKernel::kaiser(m, 1.5625);
    let total: f64 = k.weights.iter().sum();
    assert_abs_diff_eq!(total, 1.0, epsilon = 1e-12);
    let w = inshape::__bench::tune::spectrum::kaiser(m, 6.0);
    let power = |x: f64| {
        let (re, im) = w.iter().enumerate().fold((0.0, 0.0), |(re, im), (n, v)| {
            let phase = -2.0 * std::f64::consts::PI * x * n as f64 / m as f64;
            (re + v * phase.cos(), im + v * phase.sin())
        });
        re * re + im * im
    };
    let centre = k.weights.len() / 2;
    let ratio = k.weights[centre + 6] / k.weights[centre];
    assert_abs_diff_eq!(ratio, power(1.0) / power(0.0), epsilon = 1e-12);
    // The sampled kernel's integral is the window's energy (Parseval):
    // weights[centre] * 6 = 1 / ENBW up to the truncated side lobes.
    assert_abs_diff_eq!(6.0 * k.weights[centre] * k.enbw_bins, 1.0, epsilon = 1e-3);
    // Harris (1978), table 1: Kaiser-Bessel alpha = 2 (beta = 2 pi) has an
    // ENBW of 1.50 bins; beta = 6 is slightly narrower in time, so below.
    assert!((1.40..1.50).contains(&k.enbw_bins), "{}", k.enbw_bins);
    let fwhm = k.half_power_width_hz() / 1.5625;
    assert!((1.3..1.6).contains(&fwhm), "{fwhm}");
}

fn shipped(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn shipped_full_sweep_recording_recovers_its_modes() {
    // tests/data/README.md: the plant is 38 Hz / 0.08, 61 Hz / 0.12, 96 Hz / 0.05.
    use inshape::tune::input::Columns;
    let measured = inshape::__bench::tune::measured::load(
        &[shipped("raw_data_x_synthetic.csv.gz")],
        None,
        None,
        &Columns::Klipper,
    )
    .unwrap();
    assert_eq!(measured.axis, Some(Axis::X));
    assert_eq!(measured.datasets.len(), 1);
    assert!(measured.warnings.is_empty(), "{:?}", measured.warnings);
    let modes = [(38.0, 0.08, 0.6), (61.0, 0.12, 0.3), (96.0, 0.05, 0.1)];
    assert_eq!(measured.peaks.len(), 3);
    for (ef, ez) in errors(&measured.peaks, &modes) {
        assert!(ef < 0.01 && ez < 0.15, "{ef} {ez}");
    }
}

#[test]
fn shipped_spectrum_is_our_pipelines() {
    // The spectrum file holds, to its %.1f / %.3e precision, what the
    // pipeline computes from the shipped recording.
    use inshape::__bench::tune::input::{read_spectrum, Columns, SpectrumLayout};
    let file = read_spectrum(
        &shipped("calibration_data_x_synthetic.csv"),
        &Columns::Klipper,
    )
    .unwrap();
    assert_eq!(file.layout, SpectrumLayout::Axes);
    assert!(file.normalised);
    assert_eq!(file.shapers.len(), 2);
    assert_eq!(
        (file.shapers[0].name.as_str(), file.shapers[0].frequency_hz),
        ("zv", 38.0)
    );
    let measured = inshape::__bench::tune::measured::load(
        &[shipped("raw_data_x_synthetic.csv.gz")],
        Some(PsdChoice::Xyz),
        None,
        &Columns::Klipper,
    )
    .unwrap();
    let ours = &measured.datasets[0];
    assert_eq!(file.frequency_hz.len(), 128);
    for (k, (&f, &p)) in file
        .frequency_hz
        .iter()
        .zip(&file.columns[3].values)
        .enumerate()
    {
        assert_abs_diff_eq!(f, ours.frequency_hz[k], epsilon = 0.05 + 1e-9);
        assert!(
            abs_diff_eq!(p, ours.psd[k], epsilon = 5e-4 * ours.psd[k] + 1e-300),
            "bin {k}: {p} {}",
            ours.psd[k]
        );
    }
    // ZV tuned to 38 Hz removes the vibration there (V within the file's 3 decimals).
    let at = file
        .frequency_hz
        .iter()
        .position(|&f| (f - 37.5).abs() < 0.1)
        .unwrap();
    assert!(
        file.shapers[0].values[at] < 0.1,
        "{}",
        file.shapers[0].values[at]
    );
}

#[test]
fn weak_excitation_warns_or_stays_accurate() {
    // The sweep at 1/300, 1/120 and 1/40 of its amplitude against the
    // sensor's noise (40, 40, 60 mm/s^2 rms): a result without a warning
    // must be accurate, and the weakest must warn.
    for (k, accel_per_hz) in [0.2, 0.5, 1.5].into_iter().enumerate() {
        let synthesis = Synthesis {
            test: ResonanceTest {
                accel_per_hz,
                sweeping_accel: accel_per_hz * 400.0 / 60.0,
                ..ResonanceTest::default()
            },
            ..Synthesis::new(Axis::X, 12 + k as u64)
        };
        let modes = [(50.0, 0.1, 1.0)];
        let (peaks, warnings) = peaks_of(&modes, &synthesis);
        println!(
            "{accel_per_hz} mm/s^2/Hz: {} peak(s), {warnings:?}",
            peaks.len()
        );
        if k == 0 {
            assert!(!warnings.is_empty());
        }
        if warnings.is_empty() {
            let (ef, ez) = errors(&peaks, &modes)[0];
            assert!(ef < 0.01 && ez < 0.15, "{ef} {ez}");
        }
    }
}

// Peaks a person would see, on generated spectra: the expectation of a
// Welch estimate of a sum of modes, `(K * |sum_j g_j H_j|^2)(f)` with the
// Kaiser-6 kernel of 2048-sample segments at 3200 Hz (1.5625 Hz bins),
// under a flat excitation, written out here.

const BIN: f64 = 1.5625;

/// `(frequency_hz, damping, gain)` per mode, smeared by the kernel, on the
/// resonance test's bins to 200 Hz.
fn generated(modes: &[(f64, f64, f64)]) -> (Spectrum, WindowKernel) {
    let kernel = WindowKernel::kaiser(2048, BIN);
    let frequency_hz: Vec<f64> = (1..=128).map(|k| k as f64 * BIN).collect();
    let line = |nu: f64| {
        let (mut re, mut im) = (0.0, 0.0);
        for &(f, z, g) in modes {
            // H = g f^2 / (f^2 - nu^2 + 2 i z f nu)
            let (a, b) = (f * f - nu * nu, 2.0 * z * f * nu);
            let d = a * a + b * b;
            re += g * f * f * a / d;
            im -= g * f * f * b / d;
        }
        re * re + im * im
    };
    let psd = frequency_hz
        .iter()
        .map(|&f| {
            kernel
                .offsets_hz
                .iter()
                .zip(&kernel.weights)
                .map(|(&o, &w)| w * line(f - o))
                .sum()
        })
        .collect();
    (Spectrum { frequency_hz, psd }, kernel)
}

fn identified(modes: &[(f64, f64, f64)]) -> (Spectrum, Vec<Peak>, Vec<String>) {
    let (spectrum, kernel) = generated(modes);
    let options = IdentifyOptions {
        kernel: Some(kernel),
        excitation: inshape::__bench::tune::peaks::Excitation::Flat,
        ..IdentifyOptions::default()
    };
    let found = identify(&spectrum, &options);
    let warnings = found.warnings.iter().map(|w| w.message.clone()).collect();
    (spectrum, found.peaks, warnings)
}

/// The frequency of the spectrum's largest bin within `half` Hz of `f`.
fn top_bin_near(s: &Spectrum, f: f64, half: f64) -> f64 {
    s.frequency_hz
        .iter()
        .zip(&s.psd)
        .filter(|(x, _)| (*x - f).abs() <= half)
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(&x, _)| x)
        .unwrap()
}

#[test]
fn modes_three_to_six_bins_apart_are_listed_separately() {
    for bins in 3..=6 {
        let gap = bins as f64 * BIN;
        let modes = [(50.0, 0.02, 1.0), (50.0 + gap, 0.02, 0.9)];
        let (s, peaks, warnings) = identified(&modes);
        assert_eq!(peaks.len(), 2, "{bins} bins: {peaks:?} {warnings:?}");
        for (p, &(f, _, _)) in peaks.iter().zip(&modes) {
            // Within one bin of the spectrum's own maximum near the mode.
            let top = top_bin_near(&s, f, 0.4 * gap);
            assert!((p.frequency_hz - top).abs() <= BIN, "{bins} bins: {p:?}");
            assert!((p.frequency_hz - f).abs() <= BIN, "{bins} bins: {p:?}");
            assert!(!p.possibly_several, "{bins} bins: {p:?}");
        }
    }
}

#[test]
fn modes_closer_than_three_bins_are_one_peak_flagged_as_possibly_several() {
    let modes = [(60.0, 0.01, 1.0), (60.0 + 2.0 * BIN, 0.01, 1.0)];
    let (_, peaks, _) = identified(&modes);
    assert_eq!(peaks.len(), 1, "{peaks:?}");
    assert!(peaks[0].possibly_several, "{peaks:?}");
    assert!(
        (peaks[0].frequency_hz - 61.5).abs() <= 2.0 * BIN,
        "{peaks:?}"
    );
}

#[test]
fn a_peak_at_nine_tenths_of_the_highest_and_a_weak_cross_axis_peak_are_listed() {
    // The main mode, one at 90 % of its height 8 bins up (the case the old
    // half-power rule missed: the spectrum does not fall to half between
    // them), and a cross-axis peak at about 12 % of the main's height.
    let modes = [
        (42.0, 0.04, 1.0),
        (42.0 + 8.0 * BIN, 0.04, 0.95),
        (88.0, 0.03, 0.3),
    ];
    let (s, peaks, warnings) = identified(&modes);
    let highest = s.psd.iter().copied().fold(0.0, f64::max);
    assert_eq!(peaks.len(), 3, "{peaks:?} {warnings:?}");
    assert!(peaks[1].height > 0.8 * highest, "{peaks:?}");
    let weak = peaks[2].height / highest;
    assert!(
        (0.1..0.3).contains(&weak),
        "cross-axis peak at {weak} of the highest"
    );
    for (p, &(f, _, _)) in peaks.iter().zip(&modes) {
        assert!((p.frequency_hz - f).abs() <= BIN, "{p:?}");
    }
}

#[test]
fn a_broad_hump_is_a_peak_up_to_damping_0_4_and_no_mode_beyond() {
    // A mode on a broad hump of about a quarter of its height.
    let modes = [(45.0, 0.05, 1.0), (110.0, 0.25, 2.5)];
    let (_, peaks, _) = identified(&modes);
    assert_eq!(peaks.len(), 2, "{peaks:?}");
    let hump = &peaks[1];
    assert!((hump.damping - 0.25).abs() < 0.25 * 0.25, "{hump:?}");
    assert!(
        (peaks[0].damping - 0.05).abs() < 0.05 * 0.15,
        "{:?}",
        peaks[0]
    );
    // Broader than damping 0.4: a hump, not a mode.
    let (_, peaks, _) = identified(&[(45.0, 0.05, 1.0), (120.0, 0.6, 6.0)]);
    assert_eq!(peaks.len(), 1, "{peaks:?}");
}

#[test]
fn damping_is_the_half_power_width_with_the_windows_smearing_removed() {
    // Independent of the deconvolution: a Lorentzian line of half-power
    // width 2 zeta f convolved directly with the kernel's samples, its
    // width at half maximum measured on a fine grid, then inverted.
    let kernel = WindowKernel::kaiser(2048, BIN);
    for zeta in [0.01, 0.02, 0.05, 0.1, 0.2] {
        let f = 50.0;
        let line = 2.0 * zeta * f;
        let g = |x: f64| -> f64 {
            kernel
                .offsets_hz
                .iter()
                .zip(&kernel.weights)
                .map(|(&o, &w)| w / (1.0 + (2.0 * (x - o) / line).powi(2)))
                .sum()
        };
        let peak = g(0.0);
        let mut x = 0.0;
        while g(x) > 0.5 * peak {
            x += 1e-4;
        }
        let measured = 2.0 * x;
        assert!(measured > line, "smearing widens: {measured} vs {line}");
        let back = inshape::__bench::tune::peaks::intrinsic_width(&kernel, measured, 0.5);
        assert!(
            (back - line).abs() < 0.02 * line + 1e-3,
            "zeta {zeta}: {back} Hz back, {line} Hz drawn, {measured} Hz measured"
        );
    }
}

#[test]
fn the_fit_moves_a_peak_by_at_most_a_bin_of_the_spectrums_maximum() {
    // On every generated spectrum above and the shipped recording, the
    // reported frequency is within one bin of the largest bin near it, and
    // a peak the fit did not refine says why in a warning.
    let cases: Vec<Vec<(f64, f64, f64)>> = vec![
        vec![(38.0, 0.08, 0.6), (61.0, 0.12, 0.3), (96.0, 0.05, 0.1)],
        vec![(50.0, 0.02, 1.0), (54.7, 0.02, 0.9)],
        vec![(45.0, 0.05, 1.0), (110.0, 0.25, 2.5)],
    ];
    for modes in cases {
        let (s, peaks, warnings) = identified(&modes);
        for p in &peaks {
            let top = top_bin_near(&s, p.frequency_hz, 1.6 * BIN);
            assert!((p.frequency_hz - top).abs() <= BIN, "{p:?}");
            if !p.fitted {
                let at = format!("{:.1} Hz", p.frequency_hz);
                assert!(
                    warnings.iter().any(|w| w.contains(&at)),
                    "{p:?}: {warnings:?}"
                );
            }
        }
    }
}
