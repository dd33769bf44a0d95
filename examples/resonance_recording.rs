//! Makes a synthetic resonance-test recording with inshape's simulator and
//! writes it in Klipper's raw accelerometer format (gzip-compressed if the
//! name ends in `.gz`); optionally also the spectrum our pipeline computes
//! from it, in Klipper's spectrum format with `shapers:` columns (ZV and MZV
//! at damping 0.1, tuned to the first peak; each column is the shaper's
//! vibration ratio of eq. 1, the worst over damping 0.075, 0.1, 0.15).
//!
//! ```text
//! cargo run --release --example resonance_recording -- \
//!     --mode 38:0.08:0.6 --mode 61:0.12:0.3 --mode 96:0.05:0.1 --axis x --seed 1 \
//!     --raw tests/data/raw_data_x_synthetic.csv.gz \
//!     --spectrum tests/data/calibration_data_x_synthetic.csv
//! ```

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Parser;
use inshape::__bench::families;
use inshape::__bench::tune::input::{
    read_recording, write_klipper_raw, write_klipper_spectrum, Channel, Columns, ShaperColumn,
    SpectrumFile, SpectrumLayout,
};
use inshape::__bench::tune::peaks::{identify, IdentifyOptions, WindowKernel};
use inshape::__bench::tune::spectrum::{PsdChoice, RecordingSpectrum};
use inshape::__bench::tune::synth::{record, ResonanceTest, Synthesis};
use inshape::firmware::Axis;
use inshape::sensitivity::vibration;
use inshape::sim::{Plant, PlantMode};

#[derive(Parser)]
struct Args {
    /// A mode `frequency_hz:damping:gain` (repeat for several).
    #[arg(long = "mode", required = true)]
    modes: Vec<String>,
    /// The tested axis.
    #[arg(long, default_value = "x")]
    axis: String,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// First sweep frequency, Hz.
    #[arg(long, default_value_t = 5.0)]
    sweep_start: f64,
    /// Last sweep frequency, Hz.
    #[arg(long, default_value_t = 135.0)]
    sweep_end: f64,
    /// Where to write the raw recording (`.gz`: compressed).
    #[arg(long)]
    raw: PathBuf,
    /// Where to write the spectrum (bins below 200 Hz), if wanted.
    #[arg(long)]
    spectrum: Option<PathBuf>,
}

fn parse_mode(text: &str) -> Result<PlantMode, Box<dyn std::error::Error>> {
    let parts: Vec<f64> = text.split(':').map(str::parse).collect::<Result<_, _>>()?;
    let [f, zeta, gain] = parts[..] else {
        return Err(format!("expected frequency:damping:gain, found `{text}`").into());
    };
    Ok(PlantMode::from_hertz(f, zeta)?.with_gain(gain)?)
}

fn create(path: &Path) -> std::io::Result<Box<dyn Write>> {
    let file = File::create(path)?;
    Ok(if path.extension().is_some_and(|e| e == "gz") {
        Box::new(flate2::write::GzEncoder::new(
            file,
            flate2::Compression::best(),
        ))
    } else {
        Box::new(file)
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let modes = args
        .modes
        .iter()
        .map(|m| parse_mode(m))
        .collect::<Result<Vec<_>, _>>()?;
    let plant = Plant::new(modes)?;
    let mut synthesis = Synthesis::new(args.axis.parse::<Axis>()?, args.seed);
    synthesis.test = ResonanceTest {
        freq_start_hz: args.sweep_start,
        freq_end_hz: args.sweep_end,
        ..ResonanceTest::default()
    };
    let recording = record(&plant, &synthesis)?;
    {
        let mut out = create(&args.raw)?;
        write_klipper_raw(&recording, &mut out)?;
        out.flush()?;
    }
    // Read back what was written, so the spectrum is the file's.
    let recording = read_recording(&args.raw, &Columns::Klipper)?;
    let spectra = RecordingSpectrum::of(&recording)?;
    let bin = spectra.sample_rate / spectra.segment_length as f64;
    let options = IdentifyOptions {
        kernel: Some(WindowKernel::kaiser(spectra.segment_length, bin)),
        ..IdentifyOptions::default()
    };
    let scored = spectra.normalised(PsdChoice::Xyz);
    let found = identify(&scored, &options);
    println!("frequency_hz  damping  damping_uncertainty  height");
    for p in &found.peaks {
        println!(
            "{:12.3}  {:7.4}  {:19.4}  {:.4e}",
            p.frequency_hz, p.damping, p.damping_uncertainty, p.height
        );
    }
    for w in &found.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(path) = &args.spectrum {
        let keep = scored
            .frequency_hz
            .iter()
            .take_while(|&&f| f < 200.0)
            .count();
        let frequency_hz = scored.frequency_hz[..keep].to_vec();
        let columns = ["psd_x", "psd_y", "psd_z", "psd_xyz"]
            .iter()
            .zip([PsdChoice::X, PsdChoice::Y, PsdChoice::Z, PsdChoice::Xyz])
            .map(|(name, c)| Channel {
                name: (*name).into(),
                values: spectra.normalised(c).psd[..keep].to_vec(),
            })
            .collect();
        let tuned = found.peaks.first().map_or(50.0, |p| p.frequency_hz);
        let mut shapers = Vec::new();
        for (name, shaper) in [("zv", families::zv(0.1)?), ("mzv", families::mzv(0.1)?)] {
            let shaper = shaper.in_seconds(tuned)?;
            let values = frequency_hz
                .iter()
                .map(|&f| {
                    [0.075, 0.1, 0.15]
                        .iter()
                        .map(|&z| vibration(&shaper, 2.0 * std::f64::consts::PI * f, z))
                        .fold(0.0, f64::max)
                })
                .collect();
            shapers.push(ShaperColumn {
                name: name.into(),
                frequency_hz: tuned,
                values,
            });
        }
        let file = SpectrumFile {
            source: path.display().to_string(),
            layout: SpectrumLayout::Axes,
            frequency_hz,
            columns,
            normalised: true,
            shapers,
        };
        write_klipper_spectrum(&file, &mut File::create(path)?)?;
    }
    Ok(())
}
