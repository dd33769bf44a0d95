//! # inshape
//!
//! Input shapers from declarative sensitivity-curve specifications.
//!
//! An input shaper is a short sequence of impulses; convolved with a motion
//! command it cancels the residual vibration of a flexible machine. `inshape`
//! turns a spec (modes, the shape of the sensitivity curve, constraints) into
//! a shaper, solving exact curve features with Newton's method and checking
//! every result against its spec ([`certify`]).
//!
//! ```
//! use inshape::spec::{CurveSpec, Mode, Spec};
//!
//! // Two-hump EI, V = 5 %, for a 50 Hz mode with 10 % damping.
//! let spec = Spec::new(Mode::hertz(50.0).with_damping(0.1)).with_curve(CurveSpec::humps(2, 0.05));
//! let design = inshape::design(&spec).unwrap();
//! assert!(design.certificate.passed);
//! assert_eq!(design.shaper.len(), 4);
//! let sum: f64 = design.shaper.amplitudes().iter().sum();
//! assert!((sum - 1.0).abs() < 1e-12);
//! // Every designed hump reaches exactly V.
//! for hump in &design.certificate.humps {
//!     assert!((hump.value - 0.05).abs() < 1e-9);
//! }
//! ```
//!
//! The entry points:
//!
//! - [`design`] / [`design_with`]: a [`Spec`](spec::Spec) (built in Rust, or parsed from
//!   TOML with [`str::parse`] or [`spec::load`]) to a certified [`Design`];
//!   [`RunOptions`] sets the time limit, a cancel flag and a progress
//!   callback;
//! - [`certify_shaper`]: hold any [`Shaper`](shaper::Shaper) (e.g. a firmware's) to a spec;
//!   [`given_design`]: the same, as a [`Design`] (what Python's `Design.from_impulses` returns);
//! - [`builtin`] (the named families), [`sweep`] (a family over a damping
//!   range, with polynomial fits), [`export`] (table, JSON, TOML, CSV and
//!   firmware formats), [`sim`] (plants driven by shaped commands) and, with
//!   the `plot` feature, `plot` (SVG figures).
//!
//! The mathematics lives in [`sensitivity`] (eq. 1, its derivatives, the
//! curve's features) and [`builtin`] (the closed forms and Table 1's fits); every failure is an
//! [`Error`] with a stable code. `docs/architecture.md` in the repository maps
//! the modules.
//!
//! ```
//! use std::time::Duration;
//! use inshape::{spec::Spec, RunOptions};
//!
//! let spec: Spec = "[[mode]]\nfrequency = 40.0\n\n[[band]]\nratio = [0.7, 1.3]\nlimit = 0.05\n"
//!     .parse()?;
//! let options = RunOptions::default().with_timeout(Duration::from_secs(30));
//! let design = inshape::design_with(&spec, &options)?;
//! assert!(design.certificate.bands[0].worst_value <= 0.05 + 1e-9);
//! # Ok::<(), inshape::Error>(())
//! ```

#![warn(missing_docs, unreachable_pub)]

mod audit;
pub mod branches;
pub mod builtin;
pub mod certify;
mod compile;
mod error;
pub mod export;
mod families;
pub mod firmware;
mod format;
mod hybrid;
pub mod kernel;
mod model;
mod outcome;
mod pipeline;
#[cfg(feature = "plot")]
pub mod plot;
mod readable;
mod residual;
pub mod sampled;
mod search;
mod select;
pub mod sensitivity;
pub mod shaper;
pub mod sim;
pub mod solve;
pub mod spec;
pub mod sweep;
// Its module docs link the stage modules that are still being added.
#[allow(rustdoc::broken_intra_doc_links)]
pub mod tune;
mod usage;

pub use compile::CompileError;
pub use error::Error;
pub use outcome::Design;
pub use pipeline::{certify_shaper, certify_shapers, design, design_with, given_design};
pub use solve::control::{Progress, RunOptions};
pub use usage::UsageError;

/// Internals for the crate's own tests and benchmarks: not part of the API,
/// may change at any time.
#[doc(hidden)]
pub mod __bench {
    use std::time::Instant;

    /// The log of compiles and certificates (one compile per design, one
    /// certificate per shaper).
    pub mod audit {
        pub use crate::audit::{record, Log};
    }

    /// The paper's closed forms (public through `builtin`).
    pub mod families {
        pub use crate::families::*;
    }

    /// Eq. 1 and the curve helpers below the public `sensitivity`.
    pub mod sensitivity {
        pub use crate::residual::{
            direction, residual, residual_derivative, scaled_residual, vibration_gradient, Terms,
            VibrationGradient,
        };
        pub use crate::sensitivity::curve::grid;
        pub use crate::sensitivity::limit::limit_threshold;
        pub use crate::sensitivity::splane::{shaper_zeros, SZero};
    }

    /// Figure colours.
    #[cfg(feature = "plot")]
    pub mod plot {
        pub use crate::plot::figure::greys;
        pub use crate::plot::response::response_figure;
        pub use crate::plot::sensitivity::{
            sensitivity_figure, BandMark, PlotShaper, SensitivityMarks, SensitivityRange,
        };
        pub use crate::plot::splane::splane_figure;
        pub use crate::plot::tune::tune_figure;
        pub use crate::plot::vector::vector_figure;
    }

    /// RepRapFirmware's named shapers.
    pub mod firmware {
        pub use crate::firmware::rrf::{shaper as rrf_shaper, RrfShaper};

        /// Every firmware's limits.
        pub mod limits {
            pub use crate::firmware::limits::*;
        }
    }

    /// The JSON documents' shapes.
    pub mod export {
        pub use crate::export::json::{CertificateJson, DesignJson};
    }

    /// The tune's stages (public at `tune::` is only what callers need).
    pub mod tune {
        macro_rules! stages {
            ($($m:ident),*) => {$(
                #[allow(missing_docs)]
                pub mod $m {
                    pub use crate::tune::$m::*;
                }
            )*};
        }
        stages!(
            config, custom, firmware, measured, measures, peaks, report, result, run, scan,
            spectrum, table, warning
        );

        /// Synthetic recordings.
        #[cfg(feature = "synth")]
        pub mod synth {
            pub use crate::tune::synth::*;
        }

        /// The public input with the one-kind readers, `read_text` and the
        /// writers (for test recordings).
        pub mod input {
            pub use crate::tune::input::decode::read_text;
            pub use crate::tune::input::raw::write_klipper_raw;
            pub use crate::tune::input::read::{read_recording, read_spectrum};
            pub use crate::tune::input::sniff::parse;
            pub use crate::tune::input::spectrum_csv::write_klipper_spectrum;
            pub use crate::tune::input::*;
        }
    }

    /// Internal constants some tests check against.
    pub mod consts {
        /// The kernel's highest derivative order.
        pub const KERNEL_MAX_ORDER: usize = crate::kernel::MAX_ORDER;
        /// The legend frame's colour.
        #[cfg(feature = "plot")]
        pub const LEGEND_FRAME: crate::plot::Rgb = crate::plot::LEGEND_FRAME;
        /// The plot palette.
        #[cfg(feature = "plot")]
        pub const PALETTE: [crate::plot::Rgb; crate::plot::PALETTE.len()] = crate::plot::PALETTE;
        /// The limit rule's relative slack.
        pub const LIMIT_SLACK: f64 = crate::sensitivity::LIMIT_SLACK;
        /// Members per sweep chunk.
        pub const SWEEP_CHUNK: usize = crate::sweep::CHUNK;
    }

    pub use crate::compile::compile_curve;
    pub use crate::pipeline::grid_equivalent;

    /// The band rows' terms of one frequency at evenly spaced times (see
    /// the `kernel` module).
    pub fn uniform_time_terms(
        w: f64,
        zeta: f64,
        dt: f64,
        t_ref: f64,
        out: &mut [num_complex::Complex64],
    ) {
        crate::kernel::uniform_time_terms(w, zeta, dt, t_ref, out)
    }

    /// The model a spec compiles to (validated first).
    pub fn compile(spec: &crate::spec::Spec) -> Result<Model, crate::Error> {
        Ok(crate::compile::compile(&spec.validated()?)?.model)
    }

    /// The band problem of a band spec (validated first).
    pub fn compile_bands(
        spec: &crate::spec::Spec,
    ) -> Result<crate::model::band::BandProblem, crate::Error> {
        Ok(crate::compile::compile_bands(&spec.validated()?))
    }
    pub use crate::model::{
        At, Condition, ExactAmplitudes, ExactModel, ExactProblem, ModeProblem, Model, Seed,
        SquareSystem, Unpacked,
    };
    pub use crate::solve::band::BandSolution;
    pub use crate::solve::exact::ExactSolution;

    /// The band model.
    pub mod band {
        pub use crate::model::band::*;
    }

    /// The conic back end.
    pub mod conic {
        pub use crate::solve::conic::{ConicOutcome, ConicSettings, ConicStatus, LdlBackend};

        /// Solves a conic program without time limit.
        pub fn solve(
            program: &crate::model::band::ConicProgram,
            settings: ConicSettings,
        ) -> ConicOutcome {
            crate::solve::conic::solve(program, settings, crate::solve::Control::unlimited())
        }
    }

    fn control(deadline: Option<Instant>) -> crate::solve::Control<'static> {
        crate::solve::Control {
            deadline,
            ..crate::solve::Control::unlimited()
        }
    }

    /// The exact solver (band seeds as the fallback), as the pipeline runs it.
    pub fn solve_exact(
        problem: &ExactProblem,
        deadline: Option<Instant>,
    ) -> Result<ExactSolution, crate::solve::SolveError> {
        crate::hybrid::solve_exact(problem, control(deadline))
    }

    /// The band solver.
    pub fn solve_band(
        problem: &crate::model::band::BandProblem,
        deadline: Option<Instant>,
    ) -> Result<BandSolution, crate::solve::SolveError> {
        crate::solve::solve_band(problem, control(deadline))
    }
}
