//! Shaped step responses and stiffness sweeps, simulated by [`crate::sim`].

use super::figure::greys;
use super::figure::Figure;
use super::figure::LegendPosition;
use super::figure::LineStyle;
use super::figure::Region;
use super::figure::Rgb;
use super::figure::Series;
use super::sensitivity::short;
use super::sensitivity::PlotShaper;
use super::PlotError;

use crate::shaper::Shaper;
use crate::sim::{Command, Plant, PlantMode, SimError, StiffnessSweep};
use std::f64::consts::PI;

/// Points of the unit step response of one damped mode `w^2 / (s^2 + 2 zeta w
/// s + w^2)` (w = 2 pi, times in periods) to the step shaped by `shaper`, from
/// 0 to `horizon` in `intervals` steps, simulated exactly by [`crate::sim`].
pub(super) fn step_response(
    shaper: &Shaper,
    damping: f64,
    horizon: f64,
    intervals: usize,
) -> Result<Vec<(f64, f64)>, PlotError> {
    let plant = Plant::single(PlantMode::from_angular(2.0 * PI, damping)?);
    let command = Command::step(1.0)?.shaped(shaper);
    let response = plant.response(&command, horizon / intervals.max(1) as f64, horizon)?;
    Ok(response.times.into_iter().zip(response.output).collect())
}

/// Shaped step responses of the model mode (and the unshaped one, dashed, at
/// each plant damping). `period` converts periods to the time axis's unit
/// (`Some(seconds per period)`; `None` keeps periods).
pub fn response_figure(shapers: &[PlotShaper], period: Option<f64>) -> Result<Figure, PlotError> {
    let end = shapers
        .iter()
        .map(|s| s.shaper.duration())
        .fold(0.0, f64::max)
        + 3.0;
    let n = 1500;
    let unit = period.unwrap_or(1.0);
    let scaled = |pts: Vec<(f64, f64)>| pts.into_iter().map(|(t, y)| (t * unit, y)).collect();
    let mut fig = Figure::new(
        "Step response of the model mode",
        if period.is_some() {
            "time  t  [s]"
        } else {
            "time  t / T  [periods]"
        },
        "response  y / step  [-]",
    );
    fig.legend = LegendPosition::LowerRight;
    let mut dampings: Vec<f64> = Vec::new();
    for s in shapers {
        if !dampings.contains(&s.damping) {
            dampings.push(s.damping);
        }
    }
    let step = Shaper::from_parts(&[0.0], &[1.0]).map_err(SimError::from)?;
    // Greys, lighter for each further damping.
    let shades = greys(dampings.len());
    for (&z, &shade) in dampings.iter().zip(&shades) {
        fig.series.push(
            Series::new(
                format!("unshaped, \u{3b6} = {}", short(z)),
                scaled(step_response(&step, z, end, n)?),
            )
            .styled(LineStyle::Dashed)
            .colored(shade),
        );
    }
    for s in shapers {
        fig.series.push(Series::new(
            s.label.clone(),
            scaled(step_response(&s.shaper, s.damping, end, n)?),
        ));
    }
    fig.x_range = Some((0.0, end * unit));
    Ok(fig)
}

/// The responses of a stiffness sweep (figures 7 and 8): one line per run
/// against time in the command's unit (`time_label` names it), with the
/// envelope after the command ends shaded.
pub fn sweep_figure(sweep: &StiffnessSweep, title: impl Into<String>, time_label: &str) -> Figure {
    let mut fig = Figure::new(title, time_label, "position  x  [command units]");
    fig.legend = LegendPosition::LowerRight;
    let mut end: f64 = 0.0;
    let mut last: f64 = 0.0;
    for run in &sweep.runs {
        let r = &run.response;
        end = end.max(r.end());
        last = last.max(r.times.last().copied().unwrap_or(0.0));
        fig.series.push(Series::new(
            format!("k = {}", short(run.stiffness)),
            r.times
                .iter()
                .copied()
                .zip(r.output.iter().copied())
                .collect(),
        ));
    }
    let e = &sweep.envelope;
    if e.width().is_finite() && last > end {
        fig.regions.push(Region {
            label: format!("envelope after the command, width {:.4}", e.width()),
            x: (end, last),
            y: (e.low, e.high),
            color: Rgb::GREY,
        });
    }
    fig.x_range = Some((0.0, last.max(1e-9)));
    fig
}
