//! Adaptive sampling: where the cones of the program sit, and the dense
//! evaluation that decides which samples to add.

use std::f64::consts::PI;

use super::{same_sample, Dense, Search, MAX_NEW_SAMPLES, NEAR, SAME_SAMPLE};

use crate::certify::region::{self, Region, Verdict};

use crate::model::band::Sample;
use crate::sensitivity::{Curve, ExtremumKind};
use crate::shaper::Shaper;

/// How far (in ratio) [`Search::followed`] looks for a hump from where it
/// was: two of the hump scan's grid spacings, far more than a projection
/// moves one.
const FOLLOW: f64 = 1e-3;

/// How thoroughly [`Search::dense`] evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Evaluation {
    /// The band search's stand-in for the certificate's band check (which
    /// is the region search alone): the refined maxima, the largest of the
    /// hump scan's evenly spaced points and, over a damping range, the
    /// certificate's own search of the whole region.
    Certificate,
    /// Refined maxima and band edges only (for choosing samples).
    Maxima,
}

impl Search<'_> {
    /// Dense evaluation: per band and damping sample, every refined local
    /// maximum and the band edges, and with [`Evaluation::Certificate`] the
    /// largest of the hump scan's evenly spaced points as well (and the
    /// region search over a damping range). A deadline or cancel flag
    /// ends it (the hump scans and region searches ask before each block
    /// and cell; they take minutes on very wide bands): an evaluation cut
    /// short proves nothing, so its peak is infinite, it has no maxima, and
    /// no candidate passes on it (the solver's next check then stops). The
    /// last finished certificate-grade evaluation is kept: asked again for
    /// the same shaper, it is the same numbers without the work (after the
    /// deadline too: it was finished).
    pub(super) fn dense(&self, shaper: &Shaper, evaluation: Evaluation) -> Dense {
        let certificate = evaluation == Evaluation::Certificate;
        if certificate {
            if let Some((last, dense)) = &*self.last_certificate.borrow() {
                if last == shaper {
                    return dense.clone();
                }
            }
        }
        let Some(dense) = self.evaluated(shaper, evaluation) else {
            return Dense {
                peak: f64::INFINITY,
                maxima: Vec::new(),
            };
        };
        if certificate {
            *self.last_certificate.borrow_mut() = Some((shaper.clone(), dense.clone()));
        }
        dense
    }

    /// [`Search::dense`], `None` once the control expired.
    fn evaluated(&self, shaper: &Shaper, evaluation: Evaluation) -> Option<Dense> {
        let stop = || self.control.expired();
        let mut peak: f64 = 0.0;
        let mut maxima = Vec::new();
        for (b, band) in self.problem.bands.iter().enumerate() {
            for &damping in &band.dampings {
                let curve = Curve::new(shaper, 2.0 * PI * band.mode_ratio, damping);
                let (lo, hi, humps) = (band.low, band.high, Some(ExtremumKind::Hump));
                let (extrema, grid_max) = match evaluation {
                    Evaluation::Certificate => {
                        let scan = curve.scanned_until(lo, hi, humps, &stop)?;
                        (scan.extrema, Some(scan.grid_max))
                    }
                    Evaluation::Maxima => (curve.located_until(lo, hi, humps, &stop)?, None),
                };
                let mut points = vec![(lo, curve.value(lo)), (hi, curve.value(hi))];
                points.extend(extrema.iter().map(|h| (h.ratio, h.value)));
                if let Some((r, v)) = grid_max {
                    peak = peak.max(v / band.limit);
                    // Next to a refined hump or an edge it adds nothing but
                    // a near-duplicate cone (which the solver dislikes);
                    // elsewhere it can mark a hump, beside it, that the
                    // slope's signs missed.
                    if points.iter().all(|p| (p.0 - r).abs() > NEAR) {
                        points.push((r, v));
                    }
                }
                for (ratio, v) in points {
                    let scaled = v / band.limit;
                    peak = peak.max(scaled);
                    maxima.push((
                        Sample {
                            band: b,
                            ratio,
                            damping,
                        },
                        scaled,
                    ));
                }
            }
            // As the certificate does: the whole damping range, bounded
            // between evaluation points; every point found above the limit
            // is a new cone.
            if let (Evaluation::Certificate, [first, .., last]) =
                (evaluation, band.dampings.as_slice())
            {
                let region = Region {
                    mode_ratio: band.mode_ratio,
                    ratio: [band.low, band.high],
                    damping: [*first, *last],
                };
                let found = region::search(shaper, &region, band.limit, &stop);
                if found.verdict == Verdict::Stopped {
                    return None;
                }
                for &(ratio, damping, v) in found.violations.iter().chain([&found.worst]) {
                    peak = peak.max(v / band.limit);
                    maxima.push((
                        Sample {
                            band: b,
                            ratio,
                            damping,
                        },
                        v / band.limit,
                    ));
                }
            }
        }
        Some(Dense { peak, maxima })
    }

    /// The `maxima` of a dense evaluation followed to `shaper`, a shaper
    /// close to the one evaluated (a projection's small move): each band
    /// edge re-evaluated, each hump refined again within [`FOLLOW`] of where
    /// it was. A guide for the next projection, not a check (a maximum
    /// that rises elsewhere is not seen): `None` when a maximum is neither
    /// an edge nor a hump whose slope still turns within reach, or lies
    /// between damping samples (the caller then evaluates in full).
    pub(super) fn followed(&self, shaper: &Shaper, maxima: &[(Sample, f64)]) -> Option<Dense> {
        // A point of the damping-range search (between damping samples) is
        // a maximum over two variables: not followed along the ratio alone.
        let off_samples = maxima
            .iter()
            .any(|(s, _)| !self.problem.bands[s.band].dampings.contains(&s.damping));
        if off_samples {
            return None;
        }
        let mut peak: f64 = 0.0;
        let mut out = Vec::with_capacity(maxima.len());
        for &(s, _) in maxima {
            let band = &self.problem.bands[s.band];
            let curve = Curve::new(shaper, 2.0 * PI * band.mode_ratio, s.damping);
            let (ratio, value) = if s.ratio == band.low || s.ratio == band.high {
                (s.ratio, curve.value(s.ratio))
            } else {
                let lo = (s.ratio - FOLLOW).max(band.low);
                let hi = (s.ratio + FOLLOW).min(band.high);
                let hump = curve.hump_between(lo, hi)?;
                (hump.ratio, hump.value)
            };
            let v = value / band.limit;
            peak = peak.max(v);
            out.push((Sample { ratio, ..s }, v));
        }
        Some(Dense { peak, maxima: out })
    }

    /// Adds the maxima above `level` as samples, worst first and at most
    /// [`MAX_NEW_SAMPLES`] of them; returns how many were new.
    pub(super) fn refine(&mut self, dense: &Dense, level: f64) -> usize {
        let mut above: Vec<(Sample, f64)> = dense
            .maxima
            .iter()
            .copied()
            .filter(|&(s, v)| {
                v > level && !self.samples.iter().any(|o| same_sample(o, &s, SAME_SAMPLE))
            })
            .collect();
        above.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut distinct: Vec<(Sample, f64)> = Vec::new();
        for (s, v) in above {
            let duplicate = distinct
                .iter()
                .any(|(o, _)| same_sample(o, &s, SAME_SAMPLE));
            if !duplicate {
                distinct.push((s, v));
            }
        }
        let above = distinct;
        let added = above.len().min(MAX_NEW_SAMPLES);
        self.samples
            .extend(above.into_iter().take(MAX_NEW_SAMPLES).map(|(s, _)| s));
        added
    }
}
