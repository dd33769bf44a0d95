//! What each firmware accepts, in one place, each number from the firmware
//! source that enforces it (docs/firmware.md lists the same with the files).
//!
//! - **Mainline Klipper** (`Klipper3d/klipper`, master at 84104bbb,
//!   2026-08-07): `klippy/chelper/kin_shaper.c` keeps at most 10 impulses
//!   (`struct shaper_pulses { ... pulses[10]; }`, `init_shaper` refuses more);
//!   `klippy/extras/shaper_defs.py` defines the families, the parameterised
//!   `mzv(n, t)` (n >= 3, refused when `n <= 2 t + 1 + 1e-7` or an amplitude
//!   is below -1e-5) and `ei(v_tol)`, and each family's `max_damping_ratio`,
//!   which `klippy/extras/input_shaper.py` enforces on `damping_ratio_x`.
//! - **The Klipper fork with custom shapers** (`dmbutyugin/klipper`, branch
//!   `advanced-features` at 0e5f3bb5): `klippy/chelper/kin_shaper.h` keeps at
//!   most 5 impulses (`pulses[5]`); `klippy/extras/input_shaper.py` refuses
//!   any `|A| < 0.001`, an amplitude sum below 0.001, unsorted times, a
//!   duration below 0.001 s (with more than one impulse) or above 0.2 s, and a
//!   configured `damping_ratio_x` above 0.25; its named families are
//!   mainline's without arguments.
//! - **RepRapFirmware** (`Duet3D/RepRapFirmware`): 3.6
//!   (`src/Movement/AxisShaper.h`, `MaxImpulses = 5`) and 3.4/3.5 (the same
//!   file, `MaxExtraImpulses = 4` after the first impulse) both run at most
//!   5 impulses; `M593 P"custom"` reads amplitudes `H` of every impulse but
//!   the last (3.6: each amplitude, the last being 1 minus their sum; 3.4/3.5:
//!   the cumulative sums) and delays `T` in seconds. No smallest amplitude or
//!   duration is checked.
//! - **Marlin** (`MarlinFirmware/Marlin`): `M593` runs ZV only; its
//!   Fixed-Time Motion (`M493`, `src/module/ft_motion/shaping.cpp`) has its
//!   own shapers on a 1 ms grid (`FTM_FS` = 1000 Hz), which inshape does not
//!   model (docs/firmware.md).

/// Most impulses mainline Klipper's kinematic shaper holds.
pub const MAINLINE_MAX_IMPULSES: usize = 10;
/// Fewest impulses of mainline's `mzv(n, t)`.
pub const MZV_MIN_IMPULSES: usize = 3;
/// Mainline refuses `mzv(n, t)` when `n <= 2 t + 1 + MZV_T_MARGIN`.
pub const MZV_T_MARGIN: f64 = 1e-7;
/// Mainline refuses `mzv(n, t)` when an amplitude is below minus this.
pub const MZV_NEGATIVE_AMPLITUDE: f64 = 1e-5;
/// Mainline's `mzv` duration without arguments, damped periods.
pub const MZV_DEFAULT_T: f64 = 0.75;
/// Mainline's `ei` vibration tolerance without arguments.
pub const EI_DEFAULT_V_TOL: f64 = 0.05;

/// The largest `damping_ratio_x` mainline accepts for `zv`, `mzv` and `zvd`
/// (`max_damping_ratio`).
pub const MAX_DAMPING_ZV: f64 = 0.99;
/// The same for `ei`.
pub const MAX_DAMPING_EI: f64 = 0.4;
/// The same for `2hump_ei`.
pub const MAX_DAMPING_2HUMP_EI: f64 = 0.3;
/// The same for `3hump_ei`.
pub const MAX_DAMPING_3HUMP_EI: f64 = 0.2;

/// Most impulses of the fork's custom shaper.
pub const FORK_MAX_IMPULSES: usize = 5;
/// Smallest |amplitude| the fork accepts.
pub const FORK_MIN_AMPLITUDE: f64 = 0.001;
/// Smallest amplitude sum the fork accepts.
pub const FORK_MIN_SUM: f64 = 0.001;
/// Shortest custom shaper (of two or more impulses) the fork accepts, s.
pub const FORK_MIN_DURATION: f64 = 0.001;
/// Longest custom shaper the fork accepts, s.
pub const FORK_MAX_DURATION: f64 = 0.2;
/// Largest `damping_ratio_x` of a named family in the fork's configuration.
pub const FORK_MAX_DAMPING: f64 = 0.25;

/// Most impulses of RepRapFirmware's `M593 P"custom"` (3.4 to 3.6).
pub const RRF_MAX_IMPULSES: usize = 5;
/// Smallest amplitude given to RepRapFirmware. Its `H` is written with 7
/// decimals and the last amplitude is 1 minus the others: a smaller one
/// would be written as 0, or the others' rounding (up to 4 × 5e-8) could
/// leave the last at or below 0.
pub const RRF_MIN_AMPLITUDE: f64 = 1e-6;

/// What a firmware accepts as a custom shaper (impulses).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CustomLimits {
    /// Most impulses.
    pub max_impulses: usize,
    /// Fewest impulses.
    pub min_impulses: usize,
    /// Smallest |amplitude| (0: any positive amplitude).
    pub min_amplitude: f64,
    /// Shortest duration with two or more impulses, s.
    pub min_duration: f64,
    /// Longest duration, s.
    pub max_duration: f64,
}

/// The fork's custom shapers.
pub const FORK_CUSTOM: CustomLimits = CustomLimits {
    max_impulses: FORK_MAX_IMPULSES,
    min_impulses: 1,
    min_amplitude: FORK_MIN_AMPLITUDE,
    min_duration: FORK_MIN_DURATION,
    max_duration: FORK_MAX_DURATION,
};

/// RepRapFirmware's `M593 P"custom"`: at least one amplitude in `H`, none
/// below [`RRF_MIN_AMPLITUDE`].
pub const RRF_CUSTOM: CustomLimits = CustomLimits {
    max_impulses: RRF_MAX_IMPULSES,
    min_impulses: 2,
    min_amplitude: RRF_MIN_AMPLITUDE,
    min_duration: 0.0,
    max_duration: f64::INFINITY,
};

impl CustomLimits {
    /// Why these limits refuse impulses at `times` (s, increasing, the first
    /// 0) with `amplitudes` (unit sum), if they do.
    pub fn problem(&self, times: &[f64], amplitudes: &[f64]) -> Option<String> {
        let n = amplitudes.len();
        if n > self.max_impulses || n < self.min_impulses {
            return Some(format!(
                "it has {n} impulses; the firmware takes {} to {}",
                self.min_impulses, self.max_impulses
            ));
        }
        if let Some(k) = amplitudes
            .iter()
            .position(|a| !(a.abs() >= self.min_amplitude && *a != 0.0))
        {
            return Some(format!(
                "impulse {} has amplitude {:.2e}, below {}",
                k + 1,
                amplitudes[k],
                self.min_amplitude
            ));
        }
        if times.windows(2).any(|w| w[1] <= w[0]) {
            return Some("its impulse times do not increase".into());
        }
        let d = times.last().copied().unwrap_or(0.0) - times.first().copied().unwrap_or(0.0);
        if (n > 1 && d < self.min_duration) || d > self.max_duration {
            return Some(format!(
                "its duration {d:.4} s is outside {} to {} s",
                self.min_duration, self.max_duration
            ));
        }
        None
    }

    /// The limits both `self` and `other` allow (a shaper within them runs
    /// on both).
    pub fn and(&self, other: &CustomLimits) -> CustomLimits {
        CustomLimits {
            max_impulses: self.max_impulses.min(other.max_impulses),
            min_impulses: self.min_impulses.max(other.min_impulses),
            min_amplitude: self.min_amplitude.max(other.min_amplitude),
            min_duration: self.min_duration.max(other.min_duration),
            max_duration: self.max_duration.min(other.max_duration),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fork_refuses_what_its_parser_refuses() {
        let ok = FORK_CUSTOM.problem(&[0.0, 0.01, 0.02], &[0.25, 0.5, 0.25]);
        assert_eq!(ok, None);
        assert!(FORK_CUSTOM
            .problem(&[0.0, 0.01], &[0.9995, 0.0005])
            .unwrap()
            .contains("amplitude"));
        assert!(FORK_CUSTOM
            .problem(&[0.0, 0.25], &[0.5, 0.5])
            .unwrap()
            .contains("duration"));
        assert!(FORK_CUSTOM
            .problem(&[0.0, 0.0005], &[0.5, 0.5])
            .unwrap()
            .contains("duration"));
        let six: Vec<f64> = (0..6).map(|k| k as f64 * 0.01).collect();
        assert!(FORK_CUSTOM
            .problem(&six, &[1.0 / 6.0; 6])
            .unwrap()
            .contains("6 impulses"));
        // The intersection with RepRapFirmware's needs two impulses.
        let both = FORK_CUSTOM.and(&RRF_CUSTOM);
        assert!(both.problem(&[0.0], &[1.0]).is_some());
        assert_eq!(both.max_impulses, 5);
        assert_eq!(both.max_duration, 0.2);
    }

    #[test]
    fn reprapfirmware_gets_no_amplitude_its_seven_decimals_lose() {
        // A strongly damped mzv's last impulses fall below 1e-6.
        let t = [0.0, 0.01, 0.02];
        assert!(RRF_CUSTOM
            .problem(&t, &[0.9, 0.0999995, 5e-7])
            .unwrap()
            .contains("amplitude"));
        assert_eq!(RRF_CUSTOM.problem(&t, &[0.9, 0.099998, 2e-6]), None);
    }
}
