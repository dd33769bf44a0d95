//! The figure of one design, with families drawn alongside: what
//! `inshape plot` writes and the web designer draws, built in one place.

use super::figure::Figure;
use super::response::response_figure;
use super::sensitivity::{
    sensitivity_figure, BandContext, PlotShaper, SensitivityMarks, SensitivityRange,
};
use super::splane::splane_figure;
use super::vector::vector_figure;

use crate::builtin::{self, BuiltinRequest, Family};
use crate::outcome::Design;
use crate::Error;

/// Highest normalised frequency an s-plane plot searches for zeros (the
/// search costs a few Newton runs per 0.04 of range and shaper).
const MAX_SPLANE_RATIO: f64 = 50.0;

/// What to draw of a design.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DesignPlotKind {
    /// V against frequency, with limit, bands, humps and zeros (figures 2, 3, 5).
    Sensitivity,
    /// Zero locations near the mode in the s-plane (figure 6).
    Splane,
    /// Vector diagram of the impulses at one frequency ratio (figure 4).
    Vector,
    /// Shaped step response of the model mode.
    Response,
}

impl DesignPlotKind {
    /// The kind's name (`sensitivity`, `splane`, `vector`, `response`).
    pub fn as_str(self) -> &'static str {
        match self {
            DesignPlotKind::Sensitivity => "sensitivity",
            DesignPlotKind::Splane => "splane",
            DesignPlotKind::Vector => "vector",
            DesignPlotKind::Response => "response",
        }
    }
}

/// How to draw a design: the kind and its ranges. Parameters are named in
/// messages as `kind`, `compare`, `damping_ratios`, `ratios`, `vmax` and
/// `at_ratio`.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignPlot {
    /// What to draw.
    pub kind: DesignPlotKind,
    /// Plant damping ratios to evaluate each shaper at (`None`: the design's).
    pub damping_ratios: Option<Vec<f64>>,
    /// Normalised frequency range of a sensitivity plot, or the zero search
    /// range of an s-plane plot.
    pub ratios: Option<(f64, f64)>,
    /// Largest V shown on a sensitivity plot (a fraction).
    pub vmax: Option<f64>,
    /// Frequency ratio of a vector diagram.
    pub at_ratio: f64,
    /// Draw frequencies in Hz (and times in seconds) with the ratio as the
    /// top axis; otherwise ratios and periods.
    pub in_hertz: bool,
}

impl DesignPlot {
    /// A plot of `kind` with every range chosen from the design.
    pub fn new(kind: DesignPlotKind) -> Self {
        Self {
            kind,
            damping_ratios: None,
            ratios: None,
            vmax: None,
            at_ratio: 1.0,
            in_hertz: false,
        }
    }

    /// The damping ratios each shaper is drawn at.
    fn dampings(&self, primary: &Design) -> Vec<f64> {
        self.damping_ratios
            .clone()
            .unwrap_or_else(|| vec![primary.damping])
    }

    /// Whether the ranges make sense for the kind; `compared` is the number
    /// of families drawn alongside.
    pub fn validate(&self, compared: usize) -> Result<(), Error> {
        let dampings = self.damping_ratios.as_deref().unwrap_or(&[]);
        if self.damping_ratios.as_ref().is_some_and(Vec::is_empty) {
            return Err(usage(
                "`damping_ratios` is empty: there is no damping to draw at".into(),
                "give at least one damping ratio, e.g. 0,0.05,0.1, or none for the design's",
            ));
        }
        if let Some(z) = dampings.iter().find(|z| !(0.0..1.0).contains(*z)) {
            return Err(usage(
                format!("`damping_ratios`: {z} is outside [0, 1)"),
                "give damping ratios such as 0,0.05,0.1",
            ));
        }
        if let Some(v) = self.vmax {
            if !(v.is_finite() && v > 0.0 && v <= 10.0) {
                return Err(usage(
                    format!("`vmax` = {v} is outside (0, 10]"),
                    "give e.g. `vmax` = 0.2",
                ));
            }
        }
        if !(self.at_ratio.is_finite() && self.at_ratio > 0.0) {
            return Err(usage(
                format!("`at_ratio` = {} is not a positive ratio", self.at_ratio),
                "give e.g. `at_ratio` = 0.8",
            ));
        }
        let not_for = |what: &str, help: &str| {
            usage(
                format!("{what} does not apply to `kind` = {}", self.kind.as_str()),
                help,
            )
        };
        match self.kind {
            DesignPlotKind::Vector if compared > 0 => {
                Err(not_for("`compare`", "a vector diagram shows one shaper"))
            }
            DesignPlotKind::Vector if dampings.len() > 1 => Err(not_for(
                "several `damping_ratios`",
                "a vector diagram is drawn at one damping",
            )),
            k if k != DesignPlotKind::Sensitivity && self.vmax.is_some() => {
                Err(not_for("`vmax`", "`vmax` is for `kind` = sensitivity"))
            }
            k if k != DesignPlotKind::Vector && self.at_ratio != 1.0 => {
                Err(not_for("`at_ratio`", "`at_ratio` is for `kind` = vector"))
            }
            DesignPlotKind::Vector | DesignPlotKind::Response if self.ratios.is_some() => {
                Err(not_for(
                    "`ratios`",
                    "`ratios` is for `kind` = sensitivity and splane",
                ))
            }
            DesignPlotKind::Splane
                if self
                    .ratios
                    .is_some_and(|(a, b)| a < 0.0 || b > MAX_SPLANE_RATIO) =>
            {
                Err(usage(
                    format!(
                        "`ratios` of an s-plane plot must lie in [0, {MAX_SPLANE_RATIO}]: the zeros are searched from a grid of starts across the range"
                    ),
                    "give e.g. `ratios` = 0.3:3 (zeros near the mode), or draw V against frequency with `kind` = sensitivity",
                ))
            }
            _ => Ok(()),
        }
    }
}

fn usage(message: String, help: &str) -> Error {
    Error::Usage {
        message,
        help: help.into(),
    }
}

/// The families named in `names` at the primary design's frequency and
/// damping: inshape's built-ins (`zvdd`, `ei`, ...; the EI family at `limit`)
/// or a firmware's own definitions (`klipper:ei`, `rrf:ei2`, `marlin:zv`),
/// each drawn for what it is, certified or not.
pub fn compared(
    names: &[String],
    primary: &Design,
    limit: Option<f64>,
) -> Result<Vec<Design>, Error> {
    names
        .iter()
        .filter(|n| !n.trim().is_empty())
        .map(|name| {
            if name.contains(':') {
                return crate::firmware::firmware_design(name, primary.frequency, primary.damping);
            }
            let family: Family = name.trim().parse()?;
            let mut req =
                BuiltinRequest::new(family, primary.frequency).with_damping(primary.damping);
            if matches!(family, Family::Ei(_)) {
                req.limit = limit;
            }
            builtin::builtin(&req)
        })
        .collect()
}

/// The figure of `primary` with `others` drawn alongside (`bands`: the
/// spec's band contexts, [`BandContext::of_spec`]), titled with the design's
/// name and damping.
pub fn design_figure(
    plot: &DesignPlot,
    primary: &Design,
    others: &[Design],
    bands: &[BandContext],
) -> Result<Figure, Error> {
    plot.validate(others.len())?;
    let hertz = plot.in_hertz.then_some(primary.frequency);
    let dampings = plot.dampings(primary);
    let many = dampings.len() > 1;
    let shapers: Vec<PlotShaper> = std::iter::once(primary)
        .chain(others)
        .flat_map(|d| {
            let dampings = &dampings;
            dampings.iter().map(move |&z| {
                let label = if many {
                    format!("{}, \u{3b6} = {z}", d.name)
                } else {
                    d.name.clone()
                };
                PlotShaper::new(label, d.shaper_in_periods(), z)
            })
        })
        .collect();
    let mut fig = match plot.kind {
        DesignPlotKind::Sensitivity => sensitivity_figure(
            &shapers,
            &SensitivityMarks::from_certificate(&primary.certificate, bands),
            &SensitivityRange {
                ratio: plot.ratios,
                vibration_max: plot.vmax,
                frequency_hz: hertz,
            },
        ),
        DesignPlotKind::Splane => {
            // Zeros do not depend on the plant: one entry per shaper.
            let distinct: Vec<PlotShaper> = std::iter::once(primary)
                .chain(others)
                .map(|d| PlotShaper::new(d.name.clone(), d.shaper_in_periods(), d.damping))
                .collect();
            let range = plot.ratios.unwrap_or((0.05, 2.5));
            splane_figure(&distinct, &dampings, range, hertz)
        }
        DesignPlotKind::Vector => {
            let mut fig = vector_figure(&shapers[0], plot.at_ratio);
            if let Some(f0) = hertz {
                fig.title = format!("{} ({} Hz)", fig.title, f0 * plot.at_ratio);
            }
            fig
        }
        DesignPlotKind::Response => response_figure(&shapers, hertz.map(|f0| 1.0 / f0))?,
    };
    if plot.kind != DesignPlotKind::Vector {
        fig.title = format!(
            "{}: {} (\u{3b6} = {})",
            fig.title, primary.name, primary.damping
        );
    }
    Ok(fig)
}
