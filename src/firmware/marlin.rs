//! Marlin's input shaper (`M593 [X|Y] F<Hz> D<zeta>`, Marlin 2.1.2 and
//! later): ZV, as its `Stepper::set_shaping_frequency` and
//! `set_shaping_damping_ratio` (`src/module/stepper.cpp`) set it up:
//!
//! - the echo follows the step by half the *undamped* period of `F`
//!   (`STEPPER_TIMER_RATE / 2 / F` timer ticks): the damping ratio does not
//!   enter the delay, unlike Klipper's ZV (half a damped period);
//! - the two amplitudes are `(128 - q)/128` and `q/128`, a 1/128 fixed-point
//!   approximation of `1/(1+K)` and `K/(1+K)` (`K = exp(-zeta pi /
//!   sqrt(1 - zeta^2))`): `q` is the floor of a cubic fit in `zeta`
//!   ([`ECHO_FIT`]), 64 at `zeta <= 0` and 0 at `zeta >= 1`.
//!
//! Marlin's Fixed-Time Motion (`M493`) has more families with its own
//! definitions; they are not modelled here.

use crate::shaper::Shaper;
use crate::Error;

/// `M593` without `D`: Marlin's default damping 0.1.
pub(crate) const DEFAULT_DAMPING: f64 = 0.1;

/// Marlin's fit of `128 K/(1+K)` in `zeta`, ascending powers (its stepper
/// floors the value to an integer `q`).
const ECHO_FIT: [f64; 4] = [64.44056192, -99.02008832, -7.58095488, 43.073216];

/// The echo's amplitude, `q / 128`.
fn echo_share(damping: f64) -> f64 {
    let q = if damping <= 0.0 {
        64.0
    } else if damping >= 1.0 {
        0.0
    } else {
        ECHO_FIT
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * damping + c)
            .floor()
    };
    q / 128.0
}

/// The ZV shaper Marlin runs for `M593 F<frequency_hz> D<damping>`:
/// seconds, unit sum.
pub(crate) fn zv(frequency_hz: f64, damping: f64) -> Result<Shaper, Error> {
    if !(frequency_hz.is_finite() && frequency_hz > 0.0 && damping.is_finite()) {
        return Err(Error::Usage {
            message: format!(
                "Marlin's ZV needs a frequency above 0 Hz and a finite damping, not F{frequency_hz} D{damping}"
            ),
            help: "give `F` > 0 (F0 turns shaping off) and `D` from 0 to 1".into(),
        });
    }
    let echo = echo_share(damping);
    Ok(Shaper::from_parts(
        &[0.0, 0.5 / frequency_hz],
        &[1.0 - echo, echo],
    )?)
}
