//! Marlin's input shaper (`M593 [X|Y] F<Hz> D<zeta>`, Marlin 2.1.2 and
//! later): ZV, two impulses `1/(1+K)` and `K/(1+K)` with
//! `K = exp(-zeta pi / sqrt(1 - zeta^2))`, half a damped period apart
//! ([`families::zv`]). Marlin's Fixed-Time Motion (`M493`) has more
//! families with its own definitions; they are not modelled here.

use crate::families;
use crate::shaper::Shaper;
use crate::Error;

/// `M593` without `D`: Marlin's default damping 0.1.
pub(crate) const DEFAULT_DAMPING: f64 = 0.1;

/// The ZV shaper of `M593 F<frequency_hz> D<damping>`: seconds, unit sum.
pub(super) fn zv(frequency_hz: f64, damping: f64) -> Result<Shaper, Error> {
    Ok(families::zv(damping)?.in_seconds(frequency_hz)?)
}
