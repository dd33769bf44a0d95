//! A property test of the certificate: generated specs combining bands with
//! damping ranges, curves, grids, objectives and amplitude rules are
//! designed, and every PASSED output is judged by the independent oracle
//! (`tests/common/oracle.rs`: plain complex sums of eq. 1, a 2-D grid over
//! ratio and damping refined at every local maximum, the grid and duration
//! rules), which shares no code with the certificate. The same holds for
//! `certify_shaper` (`check --shaper`) on perturbed copies of each design.
//!
//! Seeded: the normal run designs 240 specs; the ignored long run 2000
//! (`cargo test --release --test certificate_property -- --ignored
//! --nocapture`), printing how many were certified, uncertified and refused.

mod common;

use std::sync::Mutex;
use std::time::Duration;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

use common::oracle;
use inshape::shaper::Shaper;
use inshape::spec::{
    Amplitudes, AtModel, Band, CurveForm, CurveSpec, Grid, Length, Method, Minimize, Mode,
    Objective, SolverOptions, Spec, ZeroSpec,
};
use inshape::{certify_shaper, RunOptions};

/// A band's low and high ratio, limit and damping range.
type BandParts = (f64, f64, f64, Option<(f64, f64)>);

/// One generated spec's parts.
#[derive(Debug, Clone)]
struct Parts {
    frequency: f64,
    damping: f64,
    bands: Vec<BandParts>,
    curve: Option<(u8, u32, u32, f64, bool)>,
    zero: Option<f64>,
    amplitudes: u8,
    bounds: (f64, f64),
    grid: Option<(bool, f64, f64)>,
    peak: Option<f64>,
    conic: bool,
}

fn parts() -> impl Strategy<Value = Parts> {
    let band = (
        0.45f64..1.0,
        0.05f64..0.7,
        0.005f64..0.2,
        prop::option::weighted(0.45, (0.0f64..0.35, 0.01f64..0.5)),
    )
        .prop_map(|(lo, width, limit, damping)| {
            (
                lo,
                lo + width,
                limit,
                damping.map(|(z, dz)| (z, (z + dz).min(0.9))),
            )
        });
    (
        (1.0f64..200.0, prop_oneof![Just(0.0), 0.0f64..0.3]),
        prop::collection::vec(band, 0..3),
        prop::option::weighted(
            0.55,
            (0u8..3, 0u32..4, 0u32..3, 0.01f64..0.12, any::<bool>()),
        ),
        prop::option::weighted(0.12, 1.5f64..3.5),
        (0u8..10, -0.5f64..0.0, 1.0f64..1.6),
        prop::option::weighted(0.4, (any::<bool>(), 0.004f64..0.03, 1.2f64..4.0)),
        prop::option::weighted(0.15, 0.4f64..2.5),
        prop::bool::weighted(0.06),
    )
        .prop_map(
            |((frequency, damping), bands, curve, zero, (amp, min, max), grid, peak, conic)| {
                Parts {
                    frequency,
                    damping,
                    bands,
                    curve,
                    zero,
                    amplitudes: amp,
                    bounds: (min, max),
                    grid,
                    peak,
                    conic,
                }
            },
        )
}

/// The spec the parts describe (possibly invalid: validation decides).
fn spec_of(p: &Parts) -> Spec {
    let mut spec = Spec::new(Mode::hertz(p.frequency).with_damping(p.damping));
    for &(lo, hi, limit, damping) in &p.bands {
        let mut b = Band::ratio(lo, hi, limit);
        if let Some((z0, z1)) = damping {
            b = b.with_damping(z0, z1);
        }
        spec = spec.with_band(b);
    }
    if let Some((form, a, b, limit, hump)) = p.curve {
        let mut curve = match form {
            0 => CurveSpec::humps(a.clamp(1, 3), limit),
            1 => CurveSpec::skewed(
                a.min(2),
                b.min(2),
                if hump { AtModel::Hump } else { AtModel::Zero },
                limit,
            ),
            _ => CurveSpec::derivatives(a.min(2)),
        };
        if let (Some(r), false) = (p.zero, matches!(curve.form, CurveForm::Skewed { .. })) {
            curve = curve.with_zero(ZeroSpec::ratio(r));
        }
        spec = spec.with_curve(curve);
    }
    spec = spec.with_amplitudes(match p.amplitudes {
        0..=5 => Amplitudes::Positive,
        6 | 7 => Amplitudes::Free,
        8 => Amplitudes::Unity,
        _ => Amplitudes::Bounded {
            min: p.bounds.0,
            max: p.bounds.1,
        },
    });
    if let Some((seconds, step, max)) = p.grid {
        let f = p.frequency;
        spec = spec.with_grid(Grid {
            step: if seconds {
                Length::Seconds(step / f)
            } else {
                Length::Periods(step)
            },
            max_duration: Length::Periods(max),
        });
    }
    if let Some(d) = p.peak {
        spec = spec.with_objective(Objective {
            minimize: Minimize::Peak,
            duration: Some(Length::Periods(d)),
            ..Objective::default()
        });
    }
    if p.conic {
        spec = spec.with_solver(SolverOptions {
            method: Method::Conic,
            ..SolverOptions::default()
        });
    }
    spec
}

#[derive(Debug, Default)]
struct Counts {
    cases: usize,
    certified: usize,
    uncertified: usize,
    refused: usize,
    checks_passed: usize,
    checks_failed: usize,
}

/// A small deterministic generator (xorshift64*) for the perturbations.
struct Noise(u64);

impl Noise {
    /// Uniform in [-1, 1).
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        2.0 * (x as f64 / (1u64 << 53) as f64) - 1.0
    }
}

/// Copies of `shaper` (periods) with times and amplitudes moved by a
/// relative `scale`, renormalised.
fn perturbed(shaper: &Shaper, scale: f64, rng: &mut Noise) -> Option<Shaper> {
    let t = shaper.times();
    let a = shaper.amplitudes();
    let mut times = vec![0.0];
    for w in t.windows(2) {
        let gap = (w[1] - w[0]) * (1.0 + scale * rng.next());
        times.push(times.last().unwrap() + gap.max(1e-9));
    }
    let amps: Vec<f64> = a
        .iter()
        .map(|x| x + scale * rng.next() * x.abs().max(1e-3))
        .collect();
    Shaper::from_parts(&times, &amps).ok()?.normalized().ok()
}

fn judge(spec: &Spec, counts: &Mutex<Counts>, rng: &mut Noise) -> Result<(), TestCaseError> {
    let options = RunOptions::default().with_timeout(Duration::from_secs(3));
    counts.lock().unwrap().cases += 1;
    let design = match inshape::design_with(spec, &options) {
        Ok(d) if d.certificate.passed => d,
        Ok(_) => {
            counts.lock().unwrap().uncertified += 1;
            return Ok(());
        }
        Err(_) => {
            counts.lock().unwrap().refused += 1;
            return Ok(());
        }
    };
    counts.lock().unwrap().certified += 1;
    // A curve on a grid stands for its equivalent band: the oracle judges
    // what the certificate was asked (the notes say so).
    let judged = if spec.curve.is_some() && spec.bands.is_empty() && spec.grid.is_some() {
        let (band, _) = inshape::__bench::grid_equivalent(spec, &options)
            .expect("the design solved it")
            .expect("a curve on a grid");
        band.into_inner()
    } else {
        spec.clone()
    };
    let p = design.shaper_in_periods();
    let problems = oracle::problems(&judged, &p.times(), &p.amplitudes());
    prop_assert!(
        problems.is_empty(),
        "PASSED but {problems:?}\nspec: {judged:?}\nshaper: {p:?}"
    );
    // check --shaper on perturbed copies: a PASSED one must satisfy the oracle.
    for scale in [1e-9, 1e-7, 1e-5, 1e-3] {
        let Some(q) = perturbed(&p, scale, rng) else {
            continue;
        };
        let Ok(seconds) = q.in_seconds(spec.modes[0].frequency) else {
            continue;
        };
        let Ok(c) = certify_shaper(spec, &seconds, &options) else {
            continue;
        };
        let mut n = counts.lock().unwrap();
        if !c.passed {
            n.checks_failed += 1;
            continue;
        }
        n.checks_passed += 1;
        drop(n);
        let q = seconds.in_periods(spec.modes[0].frequency).unwrap();
        let problems = oracle::problems(&judged, &q.times(), &q.amplitudes());
        prop_assert!(
            problems.is_empty(),
            "check PASSED a perturbed shaper (scale {scale:e}) but {problems:?}\nspec: {judged:?}\nshaper: {q:?}"
        );
    }
    Ok(())
}

fn run(cases: u32, seed: u8) -> Counts {
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 64,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]),
    );
    let counts = Mutex::new(Counts::default());
    let rng = Mutex::new(Noise(0x9E37_79B9_7F4A_7C15 ^ u64::from(seed)));
    let outcome = runner.run(&parts(), |p| {
        let spec = spec_of(&p);
        judge(&spec, &counts, &mut rng.lock().unwrap())
    });
    let counts = counts.into_inner().unwrap();
    println!("{counts:?}");
    if let Err(e) = outcome {
        panic!("{e}\n{counts:?}");
    }
    counts
}

#[test]
fn every_passed_design_and_check_holds_by_the_oracle() {
    let counts = run(240, 20);
    // The generator reaches every outcome, certified ones most.
    assert!(counts.certified > counts.cases / 4, "{counts:?}");
}

#[test]
#[ignore = "long run: 2000 generated specs (several minutes)"]
fn every_passed_design_and_check_holds_by_the_oracle_long() {
    let counts = run(2000, 23);
    assert!(counts.certified > 0, "{counts:?}");
}
