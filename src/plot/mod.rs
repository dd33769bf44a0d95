//! Figures as SVG strings: sensitivity curves, s-plane zero locations, vector
//! diagrams and shaped step responses.
//!
//! Two layers, data flowing one way:
//!
//! - [`Figure`] is plain data (line series, marker sets, shaded regions,
//!   arrows, labelled axes) and [`render_svg`] draws any figure with plotters'
//!   SVG backend. Text is written as SVG `<text>` elements in the generic
//!   `sans-serif` family, so no font file is read: the viewer picks the font.
//! - [`design_figure`] draws one design as the paper's figure kinds
//!   ([`DesignPlotKind`]: sensitivity curve, s-plane zeros, vector diagram,
//!   step response; figures 2-6, responses simulated by [`crate::sim`]),
//!   with families alongside ([`compared`]), as `inshape plot` and the web
//!   designer do. [`sweep_figure`] draws a stiffness sweep and
//!   [`tune_report_figure`] the panels of each result of a tune (spectrum
//!   and shapers, Pareto front, per axis and shared), drawn by
//!   [`render_svg_panels`].
//! - Colours come from a palette distinct for any number of series; the
//!   legend goes where it covers nothing (a free corner, else outside).
//!
//! ```
//! use inshape::builtin::{builtin, BuiltinRequest, Family};
//! use inshape::plot::{self, DesignPlot, DesignPlotKind};
//!
//! let ei2 = builtin(&BuiltinRequest::new(Family::Ei(2), 50.0))?;
//! let kind = DesignPlot::new(DesignPlotKind::Sensitivity);
//! let figure = plot::design_figure(&kind, &ei2, &[], &[])?;
//! let svg = plot::render_svg(&figure)?;
//! assert!(svg.starts_with("<svg") && svg.contains("ei2"));
//! # Ok::<(), inshape::Error>(())
//! ```

mod clip;
mod design;
pub(crate) mod figure;
mod labels;
mod legend;
pub(crate) mod response;
pub(crate) mod sensitivity;
pub(crate) mod splane;
mod svg;
pub(crate) mod tune;
pub(crate) mod vector;

pub use design::{compared, design_figure, DesignPlot, DesignPlotKind};
pub(crate) use figure::PALETTE;
pub use figure::{
    palette, Arrow, AxisScale, Figure, LegendPosition, LineStyle, MarkerShape, Markers, Note,
    Region, Rgb, SecondaryAxis, Series, YAxis,
};
pub use response::sweep_figure;
pub use sensitivity::BandContext;
pub(crate) use svg::LEGEND_FRAME;
pub use svg::{render_svg, render_svg_panels};
pub use tune::{shaper_over_spectrum, tune_report_figure, ShaperOverSpectrum};

use thiserror::Error;

use crate::sim::SimError;

/// Why a figure cannot be drawn.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The figure has nothing finite to draw, or a range is empty or not finite.
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// The drawing backend failed.
    #[error("drawing failed: {0}")]
    Backend(String),
    /// A response that cannot be simulated.
    #[error(transparent)]
    Sim(#[from] SimError),
}

impl PlotError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        match self {
            PlotError::Sim(e) => e.code(),
            _ => "inshape::plot::render",
        }
    }

    /// How to fix it.
    pub fn help(&self) -> &'static str {
        match self {
            PlotError::Sim(e) => e.help(),
            _ => "the figure has nothing finite to draw; check the ranges and the shaper",
        }
    }
}

// ---------------------------------------------------------------------------
// The paper's figures.

#[cfg(test)]
mod tests {
    use super::clip::clip_polyline;
    use super::response::step_response;
    use crate::shaper::Shaper;
    use approx::abs_diff_eq;

    #[test]
    fn clipping_splits_at_the_box() {
        // A tent from (0,0) up to (1,2) and down to (2,0), clipped at y = 1.
        let pieces = clip_polyline(
            &[(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)],
            (0.0, 2.0),
            (0.0, 1.0),
        );
        assert_eq!(
            pieces,
            vec![vec![(0.0, 0.0), (0.5, 1.0)], vec![(1.5, 1.0), (2.0, 0.0)]]
        );
    }

    #[test]
    fn zv_step_response_settles_after_half_a_period() {
        // Undamped ZV: impulses 1/2 at 0 and T/2; after T/2 the response is 1 exactly.
        let zv = Shaper::from_parts(&[0.0, 0.5], &[0.5, 0.5]).unwrap();
        let y = step_response(&zv, 0.0, 3.0, 30).unwrap();
        assert_eq!(y.len(), 31);
        for (t, v) in y.into_iter().filter(|p| p.0 > 0.5) {
            assert!(abs_diff_eq!(v, 1.0, epsilon = 1e-12), "{t}: {v}");
        }
    }
}
