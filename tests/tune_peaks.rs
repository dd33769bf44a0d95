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
        for (ef, ez) in errors(&peaks, &modes) {
            assert!(ef < 0.01, "zeta {zeta}: frequency error {ef}");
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
    let measured = inshape::tune::load(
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
    use inshape::tune::input::{read_spectrum, Columns, SpectrumLayout};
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
    let measured = inshape::tune::load(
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
