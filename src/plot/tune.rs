//! The figure of a tune, after the 3D-printer field's reference graph: the
//! measured spectrum with its peaks, every candidate's vibration ratio and
//! the spectrum left after the recommended shaper (top panel), and the
//! custom Pareto front against the fixed families (bottom panel).

use super::figure::palette;
use super::figure::AxisScale;
use super::figure::Figure;
use super::figure::LegendPosition;
use super::figure::LineStyle;
use super::figure::MarkerShape;
use super::figure::Markers;
use super::figure::Note;
use super::figure::Rgb;
use super::figure::SecondaryAxis;
use super::figure::Series;
use super::PlotError;

use crate::shaper::Shaper;
use crate::tune::measured::Measured;
use crate::tune::measures::{vibration, Clock, ScoredSpectrum, MAX_FREQUENCY_HZ, TEST_DAMPINGS};
use crate::tune::report::TuneReport;
use crate::tune::result::{Candidate, TuneResult};
use crate::tune::spectrum::PsdChoice;

/// Step of the dense vibration-ratio curves, Hz (the fixed families' grid).
const CURVE_STEP_HZ: f64 = 0.2;
/// The scored spectrum (dark grey; black is the axes').
const PSD: Rgb = Rgb(40, 40, 40);
/// The spectrum after the recommended shaper, and the recommendation's mark.
const RECOMMENDED: Rgb = Rgb::RED;
/// The single axes' spectra, light.
const AXIS_TINTS: [Rgb; 3] = [Rgb(235, 160, 160), Rgb(150, 205, 150), Rgb(160, 170, 235)];

/// The two panels of a tune's figure (draw them with
/// [`render_svg_panels`](super::render_svg_panels)):
///
/// 1. the spectrum scored (`measured.datasets`, Hz against PSD) with the
///    single axes lighter when the files have them, the identified peaks
///    marked with their frequencies, the vibration ratio `V(f)` of every
///    candidate (the fixed families' picks and the custom shaper; eq. 1 at
///    the last impulse, worst over the test dampings, as the remaining
///    vibrations score it) on the right axis, and the spectrum after the
///    recommended shaper, `max_zeta V(f, zeta) psd(f)`;
/// 2. remaining vibrations against smoothing: the custom Pareto front (the
///    reference measure, and the centroid-clock `V_c` dashed), points joined,
///    the fixed families as labelled points, the recommendation highlighted.
pub fn tune_figure(result: &TuneResult, measured: &Measured) -> Result<Vec<Figure>, PlotError> {
    panels(result, measured, &source(measured))
}

/// Every dataset of `measured` scored as the tune scores it.
fn scored_datasets(measured: &Measured) -> Result<Vec<ScoredSpectrum>, PlotError> {
    measured
        .datasets
        .iter()
        .map(ScoredSpectrum::new)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| PlotError::Empty(format!("the spectrum cannot be scored: {e}")))
}

/// [`tune_figure`]'s panels, titled with `source`.
fn panels(
    result: &TuneResult,
    measured: &Measured,
    source: &str,
) -> Result<Vec<Figure>, PlotError> {
    let scored = scored_datasets(measured)?;
    let candidates: Vec<(&Candidate, Shaper)> = result
        .candidates
        .iter()
        .filter_map(|c| Some((c, c.to_shaper()?)))
        .collect();
    // One colour per candidate in both panels, one more for the V_c front.
    let colors = palette(candidates.len() + 1);
    let pareto = pareto_panel(result, &candidates, &colors, source);
    let zoom = zoomed(&pareto, result);
    let mut panels = vec![
        spectrum_panel(result, measured, &scored, &candidates, &colors, source)?,
        pareto,
    ];
    panels.extend(zoom);
    Ok(panels)
}

/// What was measured, for titles: the files' names and the axis.
fn source(measured: &Measured) -> String {
    let files = files(measured);
    match measured.axis {
        Some(a) => format!("{files}, axis {a}"),
        None => format!("{files}, axis not known"),
    }
}

/// The files' names, for titles (`a.csv`, `a.csv and 2 more`).
fn files(measured: &Measured) -> String {
    let mut names: Vec<&str> = measured
        .dataset_names
        .iter()
        .map(|n| {
            std::path::Path::new(n.split(": ").next().unwrap_or(n))
                .file_name()
                .and_then(|f| f.to_str())
                .unwrap_or(n)
        })
        .collect();
    names.dedup();
    match names.as_slice() {
        [one] => (*one).to_string(),
        [first, rest @ ..] => format!("{first} and {} more", rest.len()),
        [] => String::new(),
    }
}

/// Vibrations up to which the zoomed panel shows the front, percent: where
/// the decision is made (at least 2 %, the fixed pick's and the
/// recommendation's vibrations with room).
fn zoom_top(result: &TuneResult) -> f64 {
    let chosen = result.recommendation();
    (1.5 * 100.0 * result.fixed_pick.vibrations.max(chosen.vibrations)).max(2.0)
}

/// The front panel again, its vibration axis from 0 to [`zoom_top`], when
/// the full panel's axis reaches more than three times as far (so its low
/// end would be squashed); None otherwise.
fn zoomed(full: &Figure, result: &TuneResult) -> Option<Figure> {
    let top = zoom_top(result);
    let (_, full_top) = full.y_range?;
    if full_top <= 3.0 * top {
        return None;
    }
    let mut z = full.clone();
    z.title = format!("{} (vibrations 0 to {top:.1} %)", full.title);
    z.y_range = Some((0.0, top));
    // The x range: what lies below the zoomed top.
    let low: Vec<f64> = z
        .markers
        .iter()
        .flat_map(|m| &m.points)
        .chain(z.series.iter().flat_map(|s| &s.points))
        .filter(|p| p.1 <= top)
        .map(|p| p.0)
        .collect();
    let (a, b) = low
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if a.is_finite() && b > a {
        let pad = 0.08 * (b - a);
        z.x_range = Some(((a - pad).max(0.0), b + pad));
    }
    z.notes.retain(|n| n.at.1 <= top);
    Some(z)
}

/// The panels of every result of a tune (see [`tune_figure`]): one group
/// per axis in axis order, then the shared shaper's over every axis's
/// spectra when the report has one. Each group is the measured spectrum
/// with the shapers' remaining vibration over it, the candidates' vibration
/// against smoothing (the Pareto front), and that front zoomed when its low
/// end would be squashed.
pub fn tune_report_figure(report: &TuneReport) -> Result<Vec<Vec<Figure>>, PlotError> {
    let shared = report.shared.as_ref().map(|s| {
        let source = format!("{}, one shaper for every axis", files(&s.measured));
        (&s.result, &s.measured, source)
    });
    report
        .axes
        .iter()
        .map(|a| (&a.result, &a.measured, source(&a.measured)))
        .chain(shared)
        .map(|(result, measured, source)| panels(result, measured, &source))
        .collect()
}

/// A candidate's name with its frequency (`mzv 38.2 Hz`, `custom`).
fn title(c: &Candidate) -> String {
    match c.frequency_hz {
        Some(f) => format!("{} {f:.1} Hz", c.name),
        None => c.name.clone(),
    }
}

fn spectrum_panel(
    result: &TuneResult,
    measured: &Measured,
    scored: &[ScoredSpectrum],
    candidates: &[(&Candidate, Shaper)],
    colors: &[Rgb],
    source: &str,
) -> Result<Figure, PlotError> {
    let psd = match measured.psd {
        PsdChoice::Xyz => "psd_xyz".to_string(),
        one => format!("psd_{one}"),
    };
    let mut fig = Figure::new(
        format!("Measured spectrum and shapers: {source}"),
        "frequency  f  [Hz]",
        format!("power spectral density ({psd}, normalised)"),
    );
    fig.size = (900, 600);
    fig.legend = LegendPosition::UpperRight;
    let f_max = top_frequency(scored)?;
    let many = scored.len() > 1;
    let mut psd_max: f64 = 0.0;
    for (k, axes) in measured.axis_spectra.iter().enumerate() {
        for ((axis, s), tint) in axes.iter().zip(AXIS_TINTS) {
            let pts = bins(&s.frequency_hz, &s.psd, f_max);
            psd_max = pts.iter().map(|p| p.1).fold(psd_max, f64::max);
            let label = if k == 0 {
                format!("psd_{axis}")
            } else {
                String::new()
            };
            fig.series.push(
                Series::new(label, pts)
                    .styled(LineStyle::Thin)
                    .colored(tint),
            );
        }
    }
    for (k, s) in scored.iter().enumerate() {
        let pts = bins(s.frequency_hz(), s.psd(), f_max);
        psd_max = pts.iter().map(|p| p.1).fold(psd_max, f64::max);
        let label = match (many, measured.dataset_names.get(k)) {
            (true, Some(name)) => format!("{psd}: {name}"),
            _ => psd.clone(),
        };
        // Several datasets: lighter greys for the later ones.
        let g = (40 + 150 * k / scored.len().max(1)) as u8;
        let color = if k == 0 { PSD } else { Rgb(g, g, g) };
        fig.series.push(Series::new(label, pts).colored(color));
    }
    let chosen = result.recommendation();
    if let Some(shaper) = chosen.to_shaper() {
        for (k, s) in scored.iter().enumerate() {
            let shaped = s.shaped_psd(&shaper, Clock::LastImpulse);
            let label = if k == 0 {
                format!("after {} (V \u{b7} psd)", title(chosen))
            } else {
                String::new()
            };
            fig.series.push(
                Series::new(label, bins(s.frequency_hz(), &shaped, f_max)).colored(RECOMMENDED),
            );
        }
    }
    // Vibration ratios on the right axis, densely.
    for ((c, shaper), &color) in candidates.iter().zip(colors) {
        let pts = vibration_curve(shaper, f_max);
        let label = format!(
            "{}: vib {:.2} %, V_c {:.2} %, sm {:.3} mm, max_accel {:.0}",
            title(c),
            100.0 * c.vibrations,
            100.0 * c.vibrations_centroid,
            c.smoothing_mm,
            c.max_accel_mm_s2
        );
        fig.series.push(
            Series::new(label, pts)
                .styled(LineStyle::Dashed)
                .colored(color)
                .on_right(),
        );
    }
    let mut peaks = Vec::new();
    for p in &result.peaks {
        let Some(s) = scored.get(p.dataset) else {
            continue;
        };
        let at = (
            p.frequency_hz,
            interpolate(s.frequency_hz(), s.psd(), p.frequency_hz),
        );
        peaks.push(at);
        fig.notes.push(Note {
            text: format!("{:.1} Hz", p.frequency_hz),
            at,
            color: Rgb::BLACK,
        });
    }
    if !peaks.is_empty() {
        fig.markers.push(Markers {
            label: "identified peaks".into(),
            points: peaks,
            shape: MarkerShape::Triangle,
            color: Rgb::BLACK,
        });
    }
    fig.x_range = Some((0.0, f_max));
    // Headroom for the peaks' labels.
    fig.y_range = Some((0.0, 1.12 * psd_max.max(f64::MIN_POSITIVE)));
    fig.y2 = Some(SecondaryAxis {
        label: "vibration ratio  V  (worst of \u{3b6} 0.075-0.15)  [-]".into(),
        scale: AxisScale::Range(0.0, 1.12),
    });
    Ok(fig)
}

/// The highest frequency the spectrum panel draws: the datasets' last bin,
/// at most the measures' 200 Hz.
fn top_frequency(scored: &[ScoredSpectrum]) -> Result<f64, PlotError> {
    let top = scored
        .iter()
        .flat_map(|s| s.frequency_hz().last().copied())
        .fold(0.0, f64::max);
    if top <= 0.0 {
        return Err(PlotError::Empty(
            "the spectrum has no bins above 0 Hz".into(),
        ));
    }
    Ok(top.min(MAX_FREQUENCY_HZ))
}

/// The vibration ratio curve the spectrum panel draws for a shaper: `max_zeta
/// V(f, zeta)` over the test dampings, the reference clock, every 0.2 Hz.
fn vibration_curve(shaper: &Shaper, f_max: f64) -> Vec<(f64, f64)> {
    let steps = (f_max / CURVE_STEP_HZ).floor() as usize;
    (0..=steps)
        .map(|i| {
            let f = i as f64 * CURVE_STEP_HZ;
            (f, worst_vibration(shaper, f))
        })
        .collect()
}

/// One more shaper over a tune's spectrum, as the spectrum panel draws the
/// recommendation (for a front end that lets the user pick another): its
/// vibration ratio curve and the first dataset's spectrum left after it.
#[derive(Debug, Clone, PartialEq)]
pub struct ShaperOverSpectrum {
    /// `max_zeta V(f, zeta)` every 0.2 Hz up to the panel's top frequency.
    pub vibration: Vec<(f64, f64)>,
    /// `max_zeta V(f, zeta) psd(f)` at every bin of the first dataset.
    pub shaped: Vec<(f64, f64)>,
}

/// [`ShaperOverSpectrum`] of `shaper` on `measured`'s spectrum.
pub fn shaper_over_spectrum(
    measured: &Measured,
    shaper: &Shaper,
) -> Result<ShaperOverSpectrum, PlotError> {
    let scored = scored_datasets(measured)?;
    let f_max = top_frequency(&scored)?;
    let shaped = scored.first().map_or_else(Vec::new, |s| {
        bins(
            s.frequency_hz(),
            &s.shaped_psd(shaper, Clock::LastImpulse),
            f_max,
        )
    });
    Ok(ShaperOverSpectrum {
        vibration: vibration_curve(shaper, f_max),
        shaped,
    })
}

/// `max_zeta V(f, zeta)` at `f` Hz, the reference clock (eq. 1 at the last impulse).
fn worst_vibration(shaper: &Shaper, f: f64) -> f64 {
    TEST_DAMPINGS
        .iter()
        .map(|&z| vibration(shaper, f, z, Clock::LastImpulse))
        .fold(0.0, f64::max)
}

/// The bins at or below `f_max` as points.
fn bins(f: &[f64], v: &[f64], f_max: f64) -> Vec<(f64, f64)> {
    f.iter()
        .zip(v)
        .take_while(|p| *p.0 <= f_max)
        .map(|(&a, &b)| (a, b))
        .collect()
}

/// Linear interpolation of `v(f)` at `x` (clamped to the ends).
fn interpolate(f: &[f64], v: &[f64], x: f64) -> f64 {
    let k = f.partition_point(|&a| a < x);
    match (k, f.len()) {
        (_, 0) => 0.0,
        (0, _) => v[0],
        (k, n) if k >= n => v[n - 1],
        (k, _) => {
            let t = (x - f[k - 1]) / (f[k] - f[k - 1]);
            v[k - 1] + t * (v[k] - v[k - 1])
        }
    }
}

fn pareto_panel(
    result: &TuneResult,
    candidates: &[(&Candidate, Shaper)],
    colors: &[Rgb],
    source: &str,
) -> Figure {
    let mut fig = Figure::new(
        format!("Remaining vibrations against smoothing: {source}"),
        "smoothing at 5000 mm/s\u{b2}  [mm]",
        "remaining vibrations  [%]",
    );
    fig.size = (900, 480);
    fig.legend = LegendPosition::UpperRight;
    let custom_color = candidates
        .iter()
        .zip(colors)
        .find(|((c, _), _)| c.frequency_hz.is_none())
        .map_or(colors[0], |(_, &k)| k);
    let front = |v: fn(&Candidate) -> f64| -> Vec<(f64, f64)> {
        let mut pts: Vec<(f64, f64)> = result
            .pareto
            .iter()
            .map(|c| (c.smoothing_mm, 100.0 * v(c)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts
    };
    if !result.pareto.is_empty() {
        let reference = front(|c| c.vibrations);
        fig.series.push(
            Series::new("custom Pareto front (reference V)", reference.clone())
                .colored(custom_color),
        );
        fig.markers.push(Markers {
            label: String::new(),
            points: reference,
            shape: MarkerShape::Circle,
            color: custom_color,
        });
        fig.series.push(
            Series::new(
                "custom Pareto front (V_c, centroid clock)",
                front(|c| c.vibrations_centroid),
            )
            .styled(LineStyle::Dashed)
            .colored(colors[colors.len() - 1]),
        );
    }
    // The recommendation first, a ring, so that the family it may be is
    // drawn over it and stays visible.
    let chosen = result.recommendation();
    fig.markers.insert(
        0,
        Markers {
            label: format!(
                "recommended: {} (max_accel {:.0})",
                title(chosen),
                chosen.max_accel_mm_s2
            ),
            points: vec![(chosen.smoothing_mm, 100.0 * chosen.vibrations)],
            shape: MarkerShape::Ring,
            color: RECOMMENDED,
        },
    );
    let mut first_vc = true;
    for ((c, _), &color) in candidates.iter().zip(colors) {
        if c.frequency_hz.is_none() {
            continue;
        }
        let at = (c.smoothing_mm, 100.0 * c.vibrations);
        let vc = (c.smoothing_mm, 100.0 * c.vibrations_centroid);
        fig.markers.push(Markers {
            label: format!("{} (max_accel {:.0})", title(c), c.max_accel_mm_s2),
            points: vec![at],
            shape: MarkerShape::Cross,
            color,
        });
        // Its V_c (centroid clock) above it, joined by a dotted line: what
        // a custom shaper's V_c is compared with.
        fig.series.push(
            Series::new(String::new(), vec![at, vc])
                .styled(LineStyle::Dashed)
                .colored(color),
        );
        fig.markers.push(Markers {
            label: if first_vc {
                "fixed families' V_c (centroid clock)".into()
            } else {
                String::new()
            },
            points: vec![vc],
            shape: MarkerShape::Circle,
            color,
        });
        first_vc = false;
        fig.notes.push(Note {
            text: c.name.clone(),
            at,
            color,
        });
    }
    // From zero to what is drawn, with headroom for the labels.
    let fixed = candidates
        .iter()
        .filter(|(c, _)| c.frequency_hz.is_some())
        .map(|(c, _)| {
            (
                c.smoothing_mm,
                100.0 * c.vibrations.max(c.vibrations_centroid),
            )
        });
    let front = result.pareto.iter().map(|c| {
        (
            c.smoothing_mm,
            100.0 * c.vibrations.max(c.vibrations_centroid),
        )
    });
    let all = fixed.chain(front).chain(std::iter::once((
        chosen.smoothing_mm,
        100.0 * chosen.vibrations,
    )));
    let (sm, vib) = all.fold((0.0f64, 0.0f64), |(a, b), (x, y)| (a.max(x), b.max(y)));
    fig.x_range = Some((0.0, 1.1 * sm.max(1e-6)));
    fig.y_range = Some((0.0, 1.15 * vib.max(1e-6)));
    fig
}
