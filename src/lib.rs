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
//! let spec = Spec::new(Mode::new(50.0, 0.1)).with_curve(CurveSpec::humps(2, 0.05));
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
//! The stages, each its own module: [`spec`] (parse and validate), [`compile`]
//! (spec to [`model`]), [`solve`], [`certify`], with [`design()`] wiring them
//! together and [`builtin`] giving the named families. The mathematics lives in
//! [`sensitivity`] (eq. 1 and its derivatives) and [`families`] (closed forms).
//! [`sim`] simulates plants (sums of damped modes) driven by shaped commands.

pub mod branches;
pub mod builtin;
pub mod certify;
pub mod compile;
pub mod design;
pub mod error;
pub mod export;
pub mod families;
pub mod model;
#[cfg(feature = "plot")]
pub mod plot;
pub mod sensitivity;
pub mod shaper;
pub mod sim;
pub mod solve;
pub mod spec;
pub mod sweep;
pub mod tune;

pub use design::{design, design_with, Design, DesignOptions};
pub use error::Error;
pub use shaper::{Impulse, Shaper, ShaperError};
