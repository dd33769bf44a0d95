//! The fixed families, the calibration's selection rules, the custom design and
//! the tune result.

#[path = "common/smoothing.rs"]
mod smoothing;

use std::f64::consts::PI;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

use inshape::__bench::families;
use inshape::__bench::firmware::limits::{FORK_CUSTOM, RRF_CUSTOM};
use inshape::__bench::tune::config::candidate_config;
use inshape::__bench::tune::custom::{self, DesignSpectrum, TimingGrid};
use inshape::__bench::tune::firmware::{fit, Firmware};
use inshape::__bench::tune::measures::{vibration, Clock, Measures, Motion, Scorer};
use inshape::__bench::tune::peaks::Peak;
use inshape::__bench::tune::result::{Candidate, CandidateKind, Comparison, TuneResult};
use inshape::__bench::tune::scan::{self, FamilyScan, Limits, ScanResult};
use inshape::firmware::klipper::FixedFamily;
use inshape::firmware::Axis;
use inshape::shaper::Shaper;
use inshape::tune::{tune, Spectrum, TuneError, TuneOptions, TuneStage};
use inshape::{Error, Progress, RunOptions};
use rand::{Rng, SeedableRng};

/// |H(f)|^2 of a sum of damped second-order modes (unit static gain each,
/// weights `w`) on 1.5625 Hz bins to 200 Hz, times (1 + noise) with seeded
/// uniform noise of the given relative size.
fn modal_spectrum(modes: &[(f64, f64, f64)], noise: f64, seed: u64) -> Spectrum {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let frequency_hz: Vec<f64> = (1..=128).map(|k| k as f64 * 1.5625).collect();
    let psd = frequency_hz
        .iter()
        .map(|&f| {
            let (mut re, mut im) = (0.0, 0.0);
            for &(fm, z, w) in modes {
                let r = f / fm;
                // H = w / (1 - r^2 + 2 i z r)
                let (a, b) = (1.0 - r * r, 2.0 * z * r);
                let d = a * a + b * b;
                re += w * a / d;
                im -= w * b / d;
            }
            (re * re + im * im) * (1.0 + noise * (rng.random::<f64>() - 0.5))
        })
        .collect();
    Spectrum { frequency_hz, psd }
}

fn peak(frequency_hz: f64, damping: f64) -> Peak {
    Peak::new(frequency_hz, damping, 0.01, 1.0)
}

/// Two modes, 42 Hz (z = 0.08) and 61 Hz (z = 0.1), 10 % noise.
fn two_peaks() -> Spectrum {
    modal_spectrum(&[(42.0, 0.08, 1.0), (61.0, 0.1, 0.7)], 0.1, 1)
}

/// One full tune of [`two_peaks`] for the Klipper fork, shared by the tests.
fn fork_tune() -> &'static TuneResult {
    static RESULT: OnceLock<TuneResult> = OnceLock::new();
    RESULT.get_or_init(|| {
        let run = RunOptions::default().on_progress(|p| {
            if let Progress::Tune { stage, fraction } = *p {
                PROGRESS.lock().unwrap().push((stage, fraction));
            }
        });
        let options = TuneOptions::default().with_firmware(Firmware::KlipperFork);
        tune(
            &[two_peaks()],
            vec![peak(42.0, 0.08), peak(61.0, 0.1)],
            &options,
            &run,
        )
        .unwrap()
    })
}

/// Progress reports of [`fork_tune`].
static PROGRESS: Mutex<Vec<(TuneStage, f64)>> = Mutex::new(Vec::new());

#[test]
fn progress_is_reported_for_both_stages() {
    let r = fork_tune();
    let reports = PROGRESS.lock().unwrap().clone();
    let custom: Vec<f64> = reports
        .iter()
        .filter(|(s, _)| *s == TuneStage::Custom)
        .map(|r| r.1)
        .collect();
    assert!(reports.contains(&(TuneStage::FixedScan, 0.0)));
    assert!(reports.contains(&(TuneStage::FixedScan, 1.0)));
    assert!(reports.contains(&(TuneStage::Mainline, 1.0)));
    // One report per conic solve (at least the centroids and the front),
    // then the final 1.
    assert!(
        custom.len() > custom::CENTROID_SAMPLES + r.pareto.len() / 2,
        "{}",
        custom.len()
    );
    assert!(custom.iter().all(|f| (0.0..=1.0).contains(f)));
    assert_eq!(custom.last(), Some(&1.0));
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    approx::abs_diff_eq!(a, b, epsilon = tol)
}

#[test]
fn zv_zvd_and_mzv_are_the_firmware_closed_forms() {
    // t_d = 1 / (f sqrt(1 - z^2)), K = exp(-z pi / sqrt(1 - z^2)).
    let (f, z) = (40.0, 0.1);
    let df = (1.0f64 - z * z).sqrt();
    let td = 1.0 / (f * df);
    let k = (-z * PI / df).exp();
    let check = |family: FixedFamily, t: &[f64], a: &[f64]| {
        let s = family.shaper(f, z).unwrap();
        let sum: f64 = a.iter().sum();
        assert_eq!(s.len(), t.len(), "{family}");
        for (i, imp) in s.impulses().iter().enumerate() {
            assert!(close(imp.time, t[i], 1e-15), "{family} t{i}");
            assert!(close(imp.amplitude, a[i] / sum, 1e-15), "{family} a{i}");
        }
    };
    check(FixedFamily::Zv, &[0.0, td / 2.0], &[1.0, k]);
    check(
        FixedFamily::Zvd,
        &[0.0, td / 2.0, td],
        &[1.0, 2.0 * k, k * k],
    );
    let k3 = (-0.75 * z * PI / df).exp();
    let a1 = 1.0 - 1.0 / 2f64.sqrt();
    check(
        FixedFamily::Mzv,
        &[0.0, 0.375 * td, 0.75 * td],
        &[a1, (2f64.sqrt() - 1.0) * k3, a1 * k3 * k3],
    );
    // ZV and ZVD cancel the design mode exactly (eq. 1 at the design damping).
    for family in [FixedFamily::Zv, FixedFamily::Zvd] {
        let s = family.shaper(f, z).unwrap();
        assert!(vibration(&s, f, z, Clock::LastImpulse) < 1e-12, "{family}");
    }
}

#[test]
fn ei_at_zero_damping_is_the_papers_ei() {
    // Eq. 3 at V = 5 %: (1 + V)/4, (1 - V)/2, (1 + V)/4 at 0, T/2, T; the fit
    // gives 0.26216, 0.47561, 0.26223 at 0, 0.4999 T, T.
    // At 1 Hz the times are in periods.
    let fit = FixedFamily::Ei.shaper(1.0, 0.0).unwrap();
    let paper = families::ei(0.05).unwrap();
    for (a, b) in fit.impulses().iter().zip(paper.impulses()) {
        assert!(close(a.amplitude, b.amplitude, 1e-3), "{a:?} vs {b:?}");
        assert!(close(a.time, b.time, 1e-4), "{a:?} vs {b:?}");
    }
    // Damped, the fit keeps the EI shape at the design damping: V at the
    // design frequency near the 5 % tolerance (the hump) and a zero on
    // either side of it.
    let s = FixedFamily::Ei.shaper(50.0, 0.1).unwrap();
    let v = |f: f64| vibration(&s, f, 0.1, Clock::LastImpulse);
    assert!(close(v(50.0), 0.05, 0.01), "{}", v(50.0));
    let low = (0..200)
        .map(|i| v(30.0 + 0.1 * i as f64))
        .fold(1.0, f64::min);
    let high = (0..250)
        .map(|i| v(50.0 + 0.1 * i as f64))
        .fold(1.0, f64::min);
    assert!(low < 2e-3 && high < 2e-3, "{low} {high}");
}

#[test]
fn hump_families_are_table_1_in_units_of_one_over_f() {
    for (family, humps) in [(FixedFamily::TwoHumpEi, 2), (FixedFamily::ThreeHumpEi, 3)] {
        let fit = families::PaperFit::table1(humps, 0.1).unwrap();
        let s = family.shaper(50.0, 0.1).unwrap();
        for (a, b) in s.impulses().iter().zip(fit.raw.impulses()) {
            assert!(close(a.time, b.time / 50.0, 1e-15));
            assert!(close(a.amplitude, b.amplitude / fit.raw_sum, 1e-15));
        }
    }
}

#[test]
fn test_frequencies_run_from_the_minimum_to_149_8_highest_first() {
    for (family, count) in [
        (FixedFamily::Zv, 645),
        (FixedFamily::Mzv, 635),
        (FixedFamily::Zvd, 605),
        (FixedFamily::Ei, 605),
        (FixedFamily::TwoHumpEi, 555),
        (FixedFamily::ThreeHumpEi, 510),
    ] {
        let f = scan::test_frequencies(family);
        assert_eq!(f.len(), count, "{family}");
        assert!(close(f[0], 149.8, 1e-9));
        assert!(close(*f.last().unwrap(), family.min_frequency(), 1e-12));
    }
}

fn result(family: FixedFamily, f: f64, vib: f64, smoothing: f64) -> ScanResult {
    ScanResult {
        family,
        frequency_hz: f,
        vibrations: vib,
        smoothing_mm: smoothing,
        score: scan::score(smoothing, vib),
    }
}

#[test]
fn within_a_family_the_lowest_frequency_near_best_result_of_least_score_wins() {
    let z = FixedFamily::Ei;
    // Scan order, highest frequency first. Best vib is 0.050 at 50 Hz; the
    // cut is 1.1 * 0.05 + 0.0005 = 0.0555. 60 Hz (vib 0.10) is out despite
    // its small smoothing; 55 Hz (0.0554, smoothing 0.08) and 40 Hz (0.0550,
    // smoothing 0.12) are in. From the lowest up: 40 Hz has a higher score
    // than 50 Hz (0.12 * 0.0667 > 0.10 * 0.0662) and is skipped; 55 Hz has
    // score 0.08 * (0.0554^1.5 + 0.01108 + 0.01) = 0.002730 < 0.006623: selected.
    let results = [
        result(z, 60.0, 0.10, 0.05),
        result(z, 55.0, 0.0554, 0.08),
        result(z, 50.0, 0.050, 0.10),
        result(z, 40.0, 0.0550, 0.12),
    ];
    assert_eq!(
        scan::select_in_family(&results, &Limits::default()),
        Some((2, 1))
    );
    // Equal vibrations: the first in scan order (the higher frequency) is best.
    let tie = [result(z, 60.0, 0.05, 0.1), result(z, 50.0, 0.05, 0.2)];
    assert_eq!(
        scan::select_in_family(&tie, &Limits::default()),
        Some((0, 0))
    );
    assert_eq!(scan::select_in_family(&[], &Limits::default()), None);
}

fn one_result_scan(r: ScanResult) -> FamilyScan {
    FamilyScan {
        family: r.family,
        results: vec![r],
        best: 0,
        selected: 0,
    }
}

/// The family `select_across` picks from `scans` with the default limits.
fn selected_family(scans: &[FamilyScan]) -> FixedFamily {
    scan::select_across(scans, &Limits::default())
        .unwrap()
        .family
}

fn scan_with_picks(picks: &[(FixedFamily, f64, f64, f64)]) -> Vec<FamilyScan> {
    picks
        .iter()
        .map(|&(family, f, vib, sm)| one_result_scan(result(family, f, vib, sm)))
        .collect()
}

#[test]
fn across_families_the_score_and_smoothing_rules_decide() {
    use FixedFamily::*;
    // mzv first: score 0.1 (0.1^1.5 + 0.02 + 0.01) = 0.006162. ei: 0.1 (0.001
    // + 0.002 + 0.01) = 0.0013, and 0.0013 * 1.2 < 0.006162: ei wins on
    // score. 2hump_ei: 0.1 (0.0000316 + 0.0002 + 0.01) = 0.001023, and
    // 0.001023 * 1.2 = 0.001228 < 0.0013: wins on score alone.
    let scans = scan_with_picks(&[
        (Mzv, 50.0, 0.1, 0.1),
        (Ei, 50.0, 0.01, 0.1),
        (TwoHumpEi, 50.0, 0.001, 0.1),
    ]);
    assert_eq!(selected_family(&scans), TwoHumpEi);
    // 5 % better score and 10 % less smoothing: ei with vib 0.1 and
    // smoothing 0.0855 scores 0.005269; 0.005269 * 1.05 = 0.005532 < 0.006162
    // and 0.0855 * 1.1 = 0.09405 < 0.1: replaces (on score alone it would
    // not: 0.005269 * 1.2 = 0.00632). 3hump_ei, smoothing 0.0964, scores
    // 0.005941, not 5 % below 0.005269: does not.
    let scans = scan_with_picks(&[
        (Mzv, 50.0, 0.1, 0.1),
        (Ei, 50.0, 0.1, 0.0855),
        (ThreeHumpEi, 50.0, 0.1, 0.0964),
    ]);
    assert_eq!(selected_family(&scans), Ei);
    // 6 % better score (0.005793 * 1.05 = 0.006082 < 0.006162) but smoothing
    // not 10 % lower (0.094 * 1.1 = 0.1034): keeps the first.
    let scans = scan_with_picks(&[(Mzv, 50.0, 0.1, 0.1), (Ei, 50.0, 0.1, 0.094)]);
    assert_eq!(selected_family(&scans), Mzv);
}

#[test]
fn a_result_better_in_vibrations_and_smoothing_replaces_the_pick() {
    use FixedFamily::*;
    let mut scans = scan_with_picks(&[(Mzv, 50.0, 0.1, 0.1), (Ei, 55.0, 0.2, 0.2)]);
    // An ei result at 60 Hz (not ei's selection) has both lower vib and
    // lower smoothing than the mzv pick.
    scans[1].results.push(result(Ei, 60.0, 0.09, 0.095));
    let pick = scan::select_across(&scans, &Limits::default()).unwrap();
    assert_eq!((pick.family, pick.frequency_hz), (Ei, 60.0));
}

#[test]
fn a_zv_pick_yields_to_a_family_with_clearly_lower_vibrations() {
    use FixedFamily::*;
    // zv has by far the least smoothing and wins on score; mzv's vib 0.045 *
    // 1.1 = 0.0495 is not below 0.049, ei's 0.040 * 1.1 = 0.044 is: ei.
    let scans = scan_with_picks(&[
        (Zv, 50.0, 0.049, 0.02),
        (Mzv, 50.0, 0.045, 0.2),
        (Ei, 50.0, 0.040, 0.3),
    ]);
    assert_eq!(selected_family(&scans), Ei);
    let scans = scan_with_picks(&[(Zv, 50.0, 0.049, 0.02), (Mzv, 50.0, 0.045, 0.2)]);
    assert_eq!(selected_family(&scans), Zv);
}

/// Smoothing from its definition (both corner offsets about the centroid),
/// written out in the tests: accel `a` mm/s², square-corner velocity `scv` mm/s.
fn smoothing_by_hand(s: &Shaper, a: f64, scv: f64) -> f64 {
    smoothing::smoothing(&s.times(), &s.amplitudes(), a, scv)
}

#[test]
fn max_smoothing_stops_each_family_scan_where_the_reference_stops() {
    let spec = two_peaks();
    let scorer = Scorer::new(std::slice::from_ref(&spec)).unwrap();
    let limit = 0.12;
    let limits = Limits {
        max_smoothing: Some(limit),
        max_vibrations: None,
    };
    let full = scan::scan(&scorer, &FixedFamily::DEFAULT_SCAN, &Limits::default())
        .unwrap()
        .unwrap();
    let cut = scan::scan(&scorer, &FixedFamily::DEFAULT_SCAN, &limits)
        .unwrap()
        .unwrap();
    for (f, c) in full.families.iter().zip(&cut.families) {
        let n = c.results.len();
        // The scan (highest frequency first) is a prefix of the full one ...
        assert_eq!(c.results[..], f.results[..n], "{}", f.family);
        // ... whose results all keep within the limit (the first is always
        // kept), up to the first frequency that exceeds it.
        for r in &c.results[1..] {
            let shaper = r.family.shaper(r.frequency_hz, 0.1).unwrap();
            assert!(smoothing_by_hand(&shaper, 5000.0, 5.0) <= limit);
        }
        if let Some(next) = f.results.get(n) {
            let shaper = next.family.shaper(next.frequency_hz, 0.1).unwrap();
            assert!(
                smoothing_by_hand(&shaper, 5000.0, 5.0) > limit,
                "{}",
                f.family
            );
        }
    }
    assert!(cut.pick.smoothing_mm <= limit && full.pick.smoothing_mm > limit);
    // The whole tune: no custom point above the limit is offered.
    let r = tune(
        std::slice::from_ref(&spec),
        vec![peak(42.0, 0.08)],
        &TuneOptions::default()
            .with_max_smoothing(Some(limit))
            .with_pareto_points(4),
        &RunOptions::default(),
    )
    .unwrap();
    assert!(r.pareto.iter().all(|c| c.smoothing_mm <= limit));
    assert_eq!(r.fixed_pick.smoothing_mm, cut.pick.smoothing_mm);
}

#[test]
fn max_vibrations_prefers_fewer_vibrations_over_the_score() {
    let spec = two_peaks();
    let scorer = Scorer::new(std::slice::from_ref(&spec)).unwrap();
    // Below every family's least vibrations: the score is ignored.
    let limits = Limits {
        max_smoothing: None,
        max_vibrations: Some(1e-6),
    };
    let fixed = scan::scan(&scorer, &FixedFamily::DEFAULT_SCAN, &limits)
        .unwrap()
        .unwrap();
    for s in &fixed.families {
        let best = s
            .results
            .iter()
            .map(|r| r.vibrations)
            .fold(f64::INFINITY, f64::min);
        assert!(best > 1e-6);
        // The highest frequency within 1.1 best + 0.0005, by brute force.
        let want = s
            .results
            .iter()
            .filter(|r| r.vibrations < 1.1 * best + 0.0005)
            .map(|r| r.frequency_hz)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(s.pick().frequency_hz, want, "{}", s.family);
    }
    // Across families, each family with fewer vibrations than the pick so
    // far replaced it: the pick's vibrations are the least of the picks'
    // (before the result-by-result improvement, which only lowers them).
    let least = fixed
        .families
        .iter()
        .map(|s| s.pick().vibrations)
        .fold(f64::INFINITY, f64::min);
    assert!(fixed.pick.vibrations <= least);
}

#[test]
fn scv_and_accel_enter_the_smoothing_measure() {
    let spec = two_peaks();
    let motion = Motion {
        accel: 3000.0,
        scv: 10.0,
    };
    let scorer = Scorer::new(std::slice::from_ref(&spec))
        .unwrap()
        .with_motion(motion);
    let shaper = FixedFamily::Ei.shaper(45.0, 0.1).unwrap();
    let m = scorer.measure(&shaper).unwrap();
    assert!((m.smoothing_mm - smoothing_by_hand(&shaper, 3000.0, 10.0)).abs() < 1e-15);
    // max_accel: where the hand-written smoothing at scv 10 reaches 0.12 mm.
    let at = |a: f64| smoothing_by_hand(&shaper, a, 10.0);
    assert!((at(m.max_accel_mm_s2) - 0.12).abs() < 1e-12);
    // The tune reports its candidates at that motion.
    let r = tune(
        std::slice::from_ref(&spec),
        vec![peak(42.0, 0.08)],
        &TuneOptions::default()
            .with_scv(10.0)
            .with_accel(3000.0)
            .with_custom(false),
        &RunOptions::default(),
    )
    .unwrap();
    for c in &r.candidates {
        let s = c.to_shaper().unwrap();
        assert!((c.smoothing_mm - smoothing_by_hand(&s, 3000.0, 10.0)).abs() < 1e-15);
    }
}

#[test]
fn the_scan_picks_are_what_the_rules_give_on_the_measured_results() {
    // Independent of the rule functions: the within-family selection
    // recomputed by brute force from the scanned results.
    let spec = two_peaks();
    let scorer = Scorer::new(std::slice::from_ref(&spec)).unwrap();
    let fixed = scan::scan(&scorer, &FixedFamily::DEFAULT_SCAN, &Limits::default())
        .unwrap()
        .unwrap();
    assert_eq!(fixed.families.len(), 5);
    for s in &fixed.families {
        let best = s
            .results
            .iter()
            .map(|r| r.vibrations)
            .fold(f64::INFINITY, f64::min);
        let pick = s.pick();
        assert!(pick.vibrations < 1.1 * best + 0.0005 || pick.vibrations == best);
        for r in &s.results {
            if r.vibrations < 1.1 * best + 0.0005 {
                assert!(r.score >= pick.score, "{} {} Hz", s.family, r.frequency_hz);
            }
        }
        // Each result is the family shaper's measures at that frequency.
        let r = &s.results[100];
        let shaper = s.family.shaper(r.frequency_hz, 0.1).unwrap();
        let m = scorer.measure(&shaper).unwrap();
        assert_eq!(r.vibrations, m.vibrations);
        assert_eq!(r.smoothing_mm, m.smoothing_mm);
    }
}

#[test]
fn the_recommendations_dominate_the_fixed_pick_and_are_certified() {
    let r = fork_tune();
    let custom = r.custom.as_ref().unwrap();
    let fixed = &r.fixed_pick;
    let fork = r.recommendation();
    assert_eq!(r.recommended, fork.name);
    assert!(r.comparison.unwrap().dominates, "{:?}", r.warnings);
    // The rule, checked here from the numbers.
    assert!(fork.vibrations <= fixed.vibrations + 0.0005);
    assert!(fork.vibrations_centroid <= fixed.vibrations_centroid + 0.0005);
    assert!(fork.smoothing_mm <= fixed.smoothing_mm);
    assert!(
        fork.vibrations_centroid <= 0.9 * fixed.vibrations_centroid
            || fork.smoothing_mm <= 0.9 * fixed.smoothing_mm
    );
    let cmp = Comparison::new(fork, fixed);
    assert!(close(
        cmp.smoothing_ratio,
        fork.smoothing_mm / fixed.smoothing_mm,
        1e-15
    ));
    // The custom shaper runs on the fork and on RepRapFirmware, and
    // dominates too (it starts from the fixed pick and never gets worse).
    for firmware in [Firmware::KlipperFork, Firmware::Rrf, Firmware::Rrf35] {
        assert!(custom.runs_on(firmware).is_ok(), "{firmware}");
    }
    assert!(custom.shaper.impulses.len() <= 5);
    assert!(Comparison::new(custom, fixed).dominates);
    // Certified: the reported measures are the shaper's, recomputed here.
    let scorer = Scorer::new(&[two_peaks()]).unwrap();
    for c in r.pareto.iter().chain(&r.candidates).chain([fixed]) {
        let m = scorer.measure(&c.to_shaper().unwrap()).unwrap();
        assert_eq!(c.vibrations, m.vibrations);
        assert_eq!(c.vibrations_centroid, m.vibrations_centroid);
        assert_eq!(c.smoothing_mm, m.smoothing_mm);
        let sum: f64 = c.shaper.impulses.iter().map(|i| i.amplitude).sum();
        assert!(close(sum, 1.0, 1e-12));
    }
    for c in r.pareto.iter().chain([custom]) {
        assert!(c.shaper.impulses.iter().all(|i| i.amplitude >= 0.001));
    }
    // Each firmware's recommendation has the least score among the
    // dominating candidates it runs; every other candidate says why not.
    for rec in &r.recommendations {
        let chosen = &r.candidates[rec.index];
        assert_eq!(rec.candidate, chosen.name);
        assert!(!chosen.left_out.contains_key(rec.firmware.name()));
        for c in &r.candidates {
            if c.runs_on(rec.firmware).is_ok() && Comparison::new(c, fixed).dominates {
                assert!(c.score() >= chosen.score(), "{} {}", rec.firmware, c.name);
            }
            if !std::ptr::eq(c, chosen) {
                assert!(c.left_out.contains_key(rec.firmware.name()), "{}", c.name);
            }
        }
    }
    assert!(
        r.pareto.len() >= 6 && r.pareto.len() <= 20,
        "{}",
        r.pareto.len()
    );
    assert!(r
        .pareto
        .windows(2)
        .all(|w| w[0].smoothing_mm <= w[1].smoothing_mm));
}

/// `custom::design` stops with `inshape::Error`: cancelled, past its
/// deadline, or with no solvable program (a reference smoothing of 0 mm,
/// which no shaper of positive duration reaches).
#[test]
fn the_custom_design_fails_with_the_crate_error() {
    let spec = two_peaks();
    let scorer = Scorer::new(std::slice::from_ref(&spec)).unwrap();
    let ds = DesignSpectrum::new(std::slice::from_ref(&spec), 0.03).unwrap();
    let grid = TimingGrid::for_lowest_peak(42.0);
    let pick = FixedFamily::Mzv.shaper(42.0, 0.1).unwrap();
    let reference = scorer.measure(&pick).unwrap();
    let design = |reference: &Measures, run: &RunOptions| {
        custom::design(&ds, &scorer, &grid, reference, 4, run).unwrap_err()
    };
    let cancel = Arc::new(AtomicBool::new(true));
    let cancelled = design(&reference, &RunOptions::default().with_cancel_flag(cancel));
    assert!(
        matches!(cancelled, Error::Tune(TuneError::Cancelled)),
        "{cancelled:?}"
    );
    assert_eq!(cancelled.code(), "inshape::tune::cancelled");
    let late = design(
        &reference,
        &RunOptions::default().with_deadline(Instant::now()),
    );
    assert_eq!(late.code(), "inshape::tune::timed_out", "{late:?}");
    let unreachable = Measures {
        smoothing_mm: 0.0,
        ..reference
    };
    let none = design(&unreachable, &RunOptions::default().without_timeout());
    assert_eq!(none.code(), "inshape::tune::no_solution", "{none:?}");
    assert_eq!(
        none.to_string(),
        "no custom shaper could be designed: no centroid gave a solvable program"
    );
}

#[test]
fn the_conic_claim_bounds_the_dense_re_evaluation() {
    let spec = two_peaks();
    let scorer = Scorer::new(std::slice::from_ref(&spec)).unwrap();
    let fixed = scan::scan(&scorer, &FixedFamily::DEFAULT_SCAN, &Limits::default())
        .unwrap()
        .unwrap();
    let pick = fixed
        .pick
        .family
        .shaper(fixed.pick.frequency_hz, 0.1)
        .unwrap();
    let reference = scorer.measure(&pick).unwrap();
    let ds = DesignSpectrum::new(std::slice::from_ref(&spec), 0.03).unwrap();
    let grid = TimingGrid::for_lowest_peak(42.0);
    let unlimited = RunOptions::default().without_timeout();
    let d = custom::design(&ds, &scorer, &grid, &reference, 10, &unlimited).unwrap();
    assert!(d.solves >= custom::CENTROID_SAMPLES + 10);
    assert_eq!(d.centroid_scan.len(), custom::CENTROID_SAMPLES);
    let mut polished_points = 0;
    for p in &d.front {
        let s = &p.solution;
        let grid_shaper = s.grid_shaper().unwrap();
        // Sum and centroid constraints hold (residuals).
        let sum: f64 = s.amplitudes.iter().sum();
        let c: f64 = s.times.iter().zip(&s.amplitudes).map(|(t, a)| t * a).sum();
        assert!(close(sum, 1.0, 1e-6) && close(c, s.centroid_s, 1e-7));
        // The claim includes the drift and the bracketing evaluation points,
        // so the drift-free design measure on the same 0.2 Hz bins is below it.
        let design_measure = ds.centroid_vibrations(&grid_shaper);
        assert!(
            design_measure <= s.claimed_vibrations_centroid + 1e-5,
            "{design_measure} > {}",
            s.claimed_vibrations_centroid
        );
        // On the user's 1.5625 Hz bins (linear interpolation in between) the
        // dense value stays within 10 % of the design measure.
        let dense = scorer.measure(&grid_shaper).unwrap();
        assert!(
            close(
                dense.vibrations_centroid,
                design_measure,
                0.1 * design_measure + 1e-4
            ),
            "{} vs {design_measure}",
            dense.vibrations_centroid
        );
        // The reported shaper (merged) is no worse than the grid shaper.
        assert!(p.measures.vibrations_centroid <= dense.vibrations_centroid * 1.001 + 1e-6);
        assert!(close(dense.smoothing_mm, s.claimed_smoothing_mm, 1e-6));
        // Re-solving the amplitudes on the merged times, where that support
        // admits the goal's bound at all, meets it (the drift-free design
        // measure is below the program's).
        if let custom::Goal::MinSmoothing { vibrations } = s.goal {
            if let Some(polished) = custom::polish(&ds, &p.shaper, s.goal) {
                assert!(polished.len() <= p.shaper.len());
                assert!(ds.centroid_vibrations(&polished) <= vibrations + 1e-5);
                polished_points += 1;
            }
        }
    }
    assert!(polished_points >= d.front.len() / 2, "{polished_points}");
}

#[test]
fn a_tiny_late_impulse_games_the_reference_measure_but_not_v_c() {
    // Modes at 40 and 70 Hz; a 2hump_ei at 70 Hz leaves about 11 %. A 0.2 %
    // impulse 40 ms after its last one cuts the reference measure by 70 %
    // (its clock moves 40 ms later, discounting every earlier impulse by
    // exp(-z w 0.04)) while V_c, clocked at the centroid that the tiny
    // impulse barely moves, stays within 2 %.
    let spec = modal_spectrum(&[(40.0, 0.1, 1.0), (70.0, 0.1, 0.6)], 0.0, 0);
    let scorer = Scorer::new(&[spec]).unwrap();
    let base = FixedFamily::TwoHumpEi.shaper(70.0, 0.1).unwrap();
    let mut imps = base.impulses().to_vec();
    imps.push(inshape::shaper::Impulse {
        time: base.duration() + 0.04,
        amplitude: 0.002,
    });
    let gamed = Shaper::new(imps).unwrap();
    let (a, b) = (
        scorer.measure(&base).unwrap(),
        scorer.measure(&gamed).unwrap(),
    );
    assert!(a.vibrations > 0.1, "{}", a.vibrations);
    assert!(
        b.vibrations < 0.4 * a.vibrations,
        "{} vs {}",
        b.vibrations,
        a.vibrations
    );
    assert!(
        close(
            b.vibrations_centroid,
            a.vibrations_centroid,
            0.02 * a.vibrations_centroid
        ),
        "{} vs {}",
        b.vibrations_centroid,
        a.vibrations_centroid
    );
    assert!(b.vibrations_centroid >= a.vibrations_centroid * 0.99);
}

#[test]
fn json_has_exactly_the_contract_keys() {
    let r = fork_tune();
    let v: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    let keys = |v: &serde_json::Value| {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(
        keys(&v),
        [
            "candidates",
            "custom",
            "fixed_pick",
            "pareto",
            "peaks",
            "recommendations",
            "recommended",
            "warnings"
        ]
    );
    let c_keys = [
        "config",
        "config_problem",
        "damping",
        "duration_s",
        "frequency_hz",
        "kind",
        "left_out",
        "max_accel_mm_s2",
        "name",
        "shaper",
        "shaper_type",
        "smoothing_mm",
        "vibrations",
        "vibrations_centroid",
        "vibrations_drift",
    ];
    for c in v["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .chain(v["pareto"].as_array().unwrap())
        .chain([&v["fixed_pick"], &v["custom"]])
    {
        assert_eq!(keys(c), c_keys);
        let imps = c["shaper"]["impulses"].as_array().unwrap();
        assert_eq!(imps[0]["time"], 0.0);
        assert!(imps.iter().all(|i| i["amplitude"].is_f64()));
    }
    assert!(v["custom"]["frequency_hz"].is_null());
    assert_eq!(v["custom"]["name"], "custom");
    assert!(v["fixed_pick"]["frequency_hz"].is_f64());
    assert_eq!(
        keys(&v["peaks"][0]),
        [
            "damping",
            "damping_uncertainty",
            "frequency_hz",
            "height",
            "possibly_several"
        ]
    );
    assert_eq!(v["peaks"][0]["frequency_hz"], 42.0);
    // Every family's pick is a candidate, in firmware order, then the tuned
    // mainline types, Marlin's twins of the zvs, then custom.
    let all = v["candidates"].as_array().unwrap();
    let names: Vec<&str> = all.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names[..5], ["zv", "mzv", "ei", "2hump_ei", "3hump_ei"]);
    assert!(all[..5].iter().all(|c| c["kind"] == "fixed"));
    let kinds: Vec<&str> = all[5..all.len() - 1]
        .iter()
        .map(|c| c["kind"].as_str().unwrap())
        .collect();
    let twins = kinds.iter().filter(|&&k| k == "marlin").count();
    assert!(kinds[..kinds.len() - twins]
        .iter()
        .all(|&k| k == "mainline"));
    // One twin per zv, fixed or tuned.
    let zvs = all
        .iter()
        .filter(|c| c["name"] == "zv" && c["kind"] != "marlin")
        .count();
    assert_eq!(twins, zvs, "{kinds:?}");
    assert_eq!(names.last(), Some(&"custom"));
    assert!(v["custom"]["shaper_type"].is_null());
    assert_eq!(v["fixed_pick"]["shaper_type"], v["fixed_pick"]["name"]);
    // One recommendation per firmware, in the order of the names.
    let firmware: Vec<&str> = v["recommendations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["firmware"].as_str().unwrap())
        .collect();
    assert_eq!(firmware, inshape::__bench::tune::firmware::FIRMWARE_NAMES);
    assert_eq!(
        keys(&v["recommendations"][0]),
        [
            "candidate",
            "candidate_index",
            "dominates",
            "firmware",
            "smoothing_ratio",
            "vibrations_centroid_ratio",
            "vibrations_ratio"
        ]
    );
}

#[test]
fn each_firmware_gets_config_lines_it_runs() {
    let r = fork_tune();
    let pick = &r.fixed_pick;
    let shaper = pick.to_shaper().unwrap();
    let lines = candidate_config(Firmware::Klipper, Axis::Y, pick).unwrap();
    assert!(lines.contains(&format!("shaper_type_y: {}\n", pick.name)));
    let freq = pick.frequency_hz.unwrap();
    assert!(
        lines.contains(&format!("shaper_freq_y: {freq}\n")),
        "{lines}"
    );
    assert!(lines.contains("damping_ratio_y: 0.1\n"));
    let custom = r.custom.as_ref().unwrap();
    // Mainline refuses a custom shaper as a design's export to it would.
    let refused = candidate_config(Firmware::Klipper, Axis::X, custom).unwrap_err();
    assert_eq!(refused.code(), "inshape::export::firmware");
    assert_eq!(
        refused.to_string(),
        "klipper cannot run this shaper: mainline Klipper runs only its named and parameterised families"
    );
    let fork = candidate_config(Firmware::KlipperFork, Axis::X, custom).unwrap();
    assert!(fork.contains("shaper_type_x: custom\n"));
    let a_line = fork
        .lines()
        .find(|l| l.starts_with("shaper_a_x: "))
        .unwrap();
    assert_eq!(a_line.split(", ").count(), custom.shaper.impulses.len());
    // RepRapFirmware runs the fixed pick as a custom shaper: H has one
    // amplitude fewer than the shaper has impulses.
    let rrf = candidate_config(Firmware::Rrf, Axis::X, pick).unwrap();
    let m593 = rrf
        .lines()
        .find(|l| l.starts_with("M593 P\"custom\" H"))
        .unwrap();
    let h = m593.split(" H").nth(1).unwrap().split(' ').next().unwrap();
    assert_eq!(h.split(':').count(), shaper.len() - 1);
    // 3.4/3.5: cumulative amplitudes, the last of them the sum of all but
    // the last impulse.
    let rrf35 = candidate_config(Firmware::Rrf35, Axis::X, pick).unwrap();
    let m593 = rrf35.lines().find(|l| l.starts_with("M593")).unwrap();
    let h: Vec<f64> = m593
        .split(" H")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .split(':')
        .map(|x| x.parse().unwrap())
        .collect();
    let a = shaper.amplitudes();
    assert!(close(h[h.len() - 1], a[..a.len() - 1].iter().sum(), 1e-7));
    // A mainline type with arguments: the quoted run-time form.
    if let Some(t) = r.candidates.iter().find(|c| c.name.contains('(')) {
        let text = candidate_config(Firmware::Klipper, Axis::X, t).unwrap();
        let gcode = t.name.replace(' ', "");
        assert!(
            text.contains(&format!("SHAPER_TYPE_X=\"{gcode}\"")),
            "{text}"
        );
        // The fork reads no arguments: it gets the impulses, if it can run them.
        if let Ok(text) = candidate_config(Firmware::KlipperFork, Axis::X, t) {
            assert!(text.contains("shaper_type_x: custom"), "{text}");
        }
    }
    // Marlin's M593 runs its own ZV only: the twin of the scan's zv, written
    // with F = f sqrt(1 - zeta^2) so that its echo (half the undamped period
    // of F later) comes when the zv's does.
    let zv = r.candidates.iter().find(|c| c.name == "zv").unwrap();
    assert!(candidate_config(Firmware::Marlin, Axis::X, zv).is_err());
    let twin = r
        .candidates
        .iter()
        .find(|c| c.kind == CandidateKind::Marlin)
        .unwrap();
    let f = zv.frequency_hz.unwrap() * (1.0 - zv.damping * zv.damping).sqrt();
    assert!((twin.frequency_hz.unwrap() - f).abs() <= 0.005 + 1e-12);
    let delay = twin.shaper.impulses[1].time;
    assert!(close(delay, 0.5 / twin.frequency_hz.unwrap(), 1e-15));
    assert!(close(delay, zv.shaper.impulses[1].time, 1e-3 * delay));
    let marlin = candidate_config(Firmware::Marlin, Axis::X, twin).unwrap();
    let line = marlin.lines().find(|l| l.starts_with("M593 X F")).unwrap();
    let words: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(
        words[2][1..].parse::<f64>().unwrap(),
        twin.frequency_hz.unwrap()
    );
    assert_eq!(words[3], "D0.1", "{line}");
    for firmware in [Firmware::Klipper, Firmware::KlipperFork, Firmware::Rrf] {
        assert!(
            candidate_config(firmware, Axis::X, twin).is_err(),
            "{firmware}"
        );
    }
    assert!(candidate_config(Firmware::Marlin, Axis::X, custom).is_err());
}

/// A custom candidate of `shaper`, measured on [`two_peaks`].
fn custom_candidate(shaper: &Shaper) -> Candidate {
    let m = Scorer::new(&[two_peaks()])
        .unwrap()
        .measure(shaper)
        .unwrap();
    Candidate::new(CandidateKind::Custom, None, 0.1, shaper, &m, [0.0, 0.0])
}

#[test]
fn custom_shapers_are_fitted_to_at_most_five_impulses() {
    // An 8-impulse shaper is merged down to 5, smallest impulse first into
    // its nearer neighbour at the amplitude-weighted time. By hand: 0.05 at
    // 3 ms joins 0.1 at 4 ms (0.15 at 11/3 ms); 0.05 at 12.5 ms joins 0.2 at
    // 10 ms (0.25 at 10.5 ms); 0.1 at 21.5 ms joins 0.2 at 20 ms (0.3 at 20.5 ms).
    let s = Shaper::from_parts(
        &[0.0, 0.003, 0.004, 0.01, 0.0125, 0.02, 0.0215, 0.03],
        &[0.2, 0.05, 0.1, 0.2, 0.05, 0.2, 0.1, 0.1],
    )
    .unwrap();
    let want_t = [0.0, 0.011 / 3.0, 0.0105, 0.0205, 0.03];
    let want_a = [0.2, 0.15, 0.25, 0.3, 0.1];
    // The fork holds 5 impulses too.
    for limits in [RRF_CUSTOM, FORK_CUSTOM] {
        let fitted = fit(&limits, &s).unwrap();
        assert_eq!(fitted.len(), 5);
        for (i, imp) in fitted.impulses().iter().enumerate() {
            assert!(
                close(imp.time, want_t[i], 1e-15) && close(imp.amplitude, want_a[i], 1e-15),
                "{imp:?}"
            );
        }
    }
    // The fork also merges impulses below 0.001.
    let tiny = Shaper::from_parts(&[0.0, 0.01, 0.0101], &[0.5, 0.4995, 0.0005]).unwrap();
    assert_eq!(fit(&FORK_CUSTOM, &tiny).unwrap().len(), 2);
    assert_eq!(fit(&RRF_CUSTOM, &tiny).unwrap().len(), 3);
    let fitted = fit(&RRF_CUSTOM, &s).unwrap();
    let m593 = candidate_config(Firmware::Rrf, Axis::X, &custom_candidate(&fitted)).unwrap();
    let line = m593.lines().find(|l| l.starts_with("M593")).unwrap();
    assert_eq!(
        line.split(" H")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .split(':')
            .count(),
        4
    );
    for firmware in [Firmware::Rrf, Firmware::KlipperFork] {
        let refused = candidate_config(firmware, Axis::X, &custom_candidate(&s)).unwrap_err();
        assert_eq!(refused.code(), "inshape::export::firmware");
        assert_eq!(
            refused.to_string(),
            format!(
                "{firmware} cannot run this shaper: it has 8 impulses; the firmware takes {} to 5",
                if firmware == Firmware::Rrf { 2 } else { 1 }
            )
        );
    }
}

#[test]
fn bad_options_cancel_and_deadline_stop_the_tune() {
    let spec = [two_peaks()];
    let peaks = || vec![peak(42.0, 0.08)];
    let err = tune(
        &spec,
        peaks(),
        &TuneOptions::default().with_drift(0.5),
        &RunOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(err, Error::Tune(TuneError::Option(_))), "{err:?}");
    let err = tune(
        &spec,
        peaks(),
        &TuneOptions::default().with_pareto_points(1),
        &RunOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(err, Error::Tune(TuneError::Option(_))), "{err:?}");
    let cancel = Arc::new(AtomicBool::new(true));
    let run = RunOptions::default().with_cancel_flag(cancel);
    let err = tune(&spec, peaks(), &TuneOptions::default(), &run).unwrap_err();
    assert!(matches!(err, Error::Tune(TuneError::Cancelled)), "{err:?}");
    // A deadline that has passed keeps what was found: the fixed pick, the
    // same as without a deadline, and a warning that says why.
    let run = RunOptions::default().with_deadline(Instant::now());
    let stopped = tune(&spec, peaks(), &TuneOptions::default(), &run).unwrap();
    let full = tune(
        &spec,
        peaks(),
        &TuneOptions::default().with_custom(false),
        &RunOptions::default(),
    )
    .unwrap();
    assert_eq!(stopped.fixed_pick, full.fixed_pick);
    assert_eq!(stopped.recommended, stopped.fixed_pick.name);
    assert!(stopped.custom.is_none() && stopped.pareto.is_empty());
    assert!(
        stopped.warnings.iter().any(|w| w.contains("time limit")),
        "{:?}",
        stopped.warnings
    );
    // Without the custom design, mainline Klipper gets the fixed pick or a
    // tuned mainline type that dominates it.
    let r = tune(
        &spec,
        peaks(),
        &TuneOptions::default().with_custom(false),
        &RunOptions::default(),
    )
    .unwrap();
    let chosen = r.recommendation();
    assert!(
        chosen.name == r.fixed_pick.name || Comparison::new(chosen, &r.fixed_pick).dominates,
        "{}",
        chosen.name
    );
    assert!(r.custom.is_none() && r.pareto.is_empty());
}

#[test]
fn several_datasets_are_designed_and_scored_worst_case() {
    // Two recordings of the same machine, the second with its modes 2 % lower.
    let a = two_peaks();
    let b = modal_spectrum(&[(41.2, 0.08, 1.0), (59.8, 0.1, 0.7)], 0.1, 2);
    let both = [a.clone(), b.clone()];
    let options = TuneOptions::default()
        .with_firmware(Firmware::Rrf)
        .with_pareto_points(4);
    let r = tune(
        &both,
        vec![peak(41.2, 0.08)],
        &options,
        &RunOptions::default(),
    )
    .unwrap();
    let (sa, sb) = (Scorer::new(&[a]).unwrap(), Scorer::new(&[b]).unwrap());
    for c in r.candidates.iter().chain(&r.pareto) {
        let s = c.to_shaper().unwrap();
        let (ma, mb) = (sa.measure(&s).unwrap(), sb.measure(&s).unwrap());
        assert_eq!(c.vibrations, ma.vibrations.max(mb.vibrations));
        assert_eq!(
            c.vibrations_centroid,
            ma.vibrations_centroid.max(mb.vibrations_centroid)
        );
    }
    // Every front point fits RepRapFirmware.
    for c in &r.pareto {
        assert!(c.shaper.impulses.len() <= 5, "{}", c.shaper.impulses.len());
    }
    let chosen = r.recommendation();
    assert!(chosen.runs_on(Firmware::Rrf).is_ok());
    if chosen.name != r.fixed_pick.name {
        assert!(r.comparison.unwrap().dominates);
    }
}

#[test]
fn cancelling_during_the_custom_design_stops_it_between_solves() {
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let reports = Arc::new(Mutex::new(0usize));
    let seen = reports.clone();
    let run = RunOptions::default()
        .with_cancel_flag(cancel)
        .on_progress(move |p| {
            if let Progress::Tune {
                stage: TuneStage::Custom,
                fraction,
            } = *p
            {
                *seen.lock().unwrap() += 1;
                if fraction > 0.1 {
                    flag.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            }
        });
    let err = tune(
        &[two_peaks()],
        vec![peak(42.0, 0.08)],
        &TuneOptions::default(),
        &run,
    )
    .unwrap_err();
    assert!(matches!(err, Error::Tune(TuneError::Cancelled)), "{err:?}");
    // Stopped early: fewer solves than a whole design (about 25).
    let n = *reports.lock().unwrap();
    assert!((2..20).contains(&n), "{n}");
}

#[test]
fn names_parse_back() {
    for family in FixedFamily::ALL {
        assert_eq!(FixedFamily::from_name(family.name()), Some(family));
    }
    assert_eq!(FixedFamily::from_name("zvdd"), None);
    for name in inshape::__bench::tune::firmware::FIRMWARE_NAMES {
        assert_eq!(name.parse::<Firmware>().unwrap().name(), name);
    }
    let err = "duet".parse::<Firmware>().unwrap_err();
    assert_eq!(err.code(), "inshape::usage");
    assert!(err.to_string().contains("klipper-fork"), "{err}");
}
