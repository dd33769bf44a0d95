//! Issue 11's two-hump rows with extra zeros: the multi-branch specs the
//! branch-search tests share (the shipped second-mode-zero.toml first).

use inshape::spec::{CurveSpec, Mode, Spec, ZeroSpec};

/// A damped second-mode zero, an undamped zero at 2.7, and two zeros.
pub fn specs() -> [Spec; 3] {
    [
        Spec::new(Mode::new(1.0, 0.05)).with_curve(
            CurveSpec::humps(2, 0.05).with_zero(ZeroSpec::ratio(3.0).with_damping(0.02)),
        ),
        Spec::new(Mode::new(1.0, 0.0))
            .with_curve(CurveSpec::humps(2, 0.05).with_zero(ZeroSpec::ratio(2.7))),
        Spec::new(Mode::new(1.0, 0.0)).with_curve(
            CurveSpec::humps(2, 0.05)
                .with_zero(ZeroSpec::ratio(2.5))
                .with_zero(ZeroSpec::ratio(4.0)),
        ),
    ]
}
