//! The scan cache: the humps of one curve on one interval, kept with that
//! curve and interval so that a holder of the same ones takes them instead
//! of scanning again.

use super::curve::{Curve, Extremum};

impl Curve {
    /// The humps inside `[lo, hi]` ([`Curve::humps`]) kept with the curve
    /// and interval they were found on, to be handed on.
    pub(crate) fn scan_humps(&self, lo: f64, hi: f64) -> HumpScan {
        HumpScan {
            humps: self.humps(lo, hi),
            curve: self.clone(),
            lo,
            hi,
        }
    }

    /// [`Curve::humps`] on `[lo, hi]`, taken from `known` when one of them
    /// is a scan of this very curve and interval (bit for bit), else scanned.
    pub(crate) fn humps_reusing(&self, lo: f64, hi: f64, known: &[HumpScan]) -> Vec<Extremum> {
        match known.iter().find(|s| s.is_of(self, lo, hi)) {
            Some(scan) => scan.humps.clone(),
            None => self.humps(lo, hi),
        }
    }
}

/// The humps of one curve on one interval as [`Curve::humps`] finds them,
/// with the curve and interval they belong to. The scan is a function of
/// those alone, so a holder of the same curve and interval may take its
/// humps instead of scanning again (the exact solver's acceptance check
/// scans the region its certificate checks; [`Curve::humps_reusing`]).
/// Only [`Curve::scan_humps`] makes one.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct HumpScan {
    curve: Curve,
    lo: f64,
    hi: f64,
    humps: Vec<Extremum>,
}

impl HumpScan {
    /// The largest V on the interval ([`Curve::max_on`]).
    pub(crate) fn max(&self) -> (f64, f64) {
        self.curve.max_among(self.lo, self.hi, &self.humps)
    }

    /// Whether this is a scan of `curve` on `[lo, hi]`, bit for bit.
    pub(crate) fn is_of(&self, curve: &Curve, lo: f64, hi: f64) -> bool {
        self.lo.to_bits() == lo.to_bits()
            && self.hi.to_bits() == hi.to_bits()
            && self.curve.same_bits(curve)
    }
}

#[cfg(test)]
mod tests {
    use super::super::curve::tests::damped_ei3;
    use super::*;

    #[test]
    fn a_hump_scan_is_reused_only_for_its_own_curve_and_interval() {
        let curve = damped_ei3();
        let (lo, hi) = (0.5, 1.3);
        let scan = curve.scan_humps(lo, hi);
        assert_eq!(scan.humps, curve.humps(lo, hi));
        assert_eq!(scan.humps.len(), 2);
        assert_eq!(scan.max(), curve.max_on(lo, hi));
        let known = std::slice::from_ref(&scan);
        assert!(scan.is_of(&curve, lo, hi));
        assert_eq!(curve.humps_reusing(lo, hi, known), scan.humps);
        // Another interval, damping or amplitude (one unit in the last
        // place) is another scan: found afresh, not taken from `known`.
        let wider = curve.humps_reusing(0.2, 2.3, known);
        assert!(!scan.is_of(&curve, 0.2, 2.3));
        assert_eq!(wider, curve.humps(0.2, 2.3));
        assert!(wider.len() > scan.humps.len());
        let other = Curve {
            zeta: 0.08,
            ..curve.clone()
        };
        assert!(!scan.is_of(&other, lo, hi));
        assert_eq!(other.humps_reusing(lo, hi, known), other.humps(lo, hi));
        assert_ne!(other.humps(lo, hi), scan.humps);
        let mut nudged = curve.clone();
        nudged.amplitudes[0] = f64::from_bits(nudged.amplitudes[0].to_bits() + 1);
        assert!(!scan.is_of(&nudged, lo, hi));
    }
}
