//! clarabel's two sparse LDL backends on the band programs: QDLDL (the
//! default, simplicial) against faer's supernodal LDL, and clarabel's own
//! `auto` choice between them, for grids of N = 170 to 4000 columns.
//!
//! `cargo bench --features faer --bench ldl`; figures in docs/performance.md.
//! Each program is the minimum-duration SI problem's epigraph SOCP (band
//! [0.6, 1.4], V = 5 %, undamped), its grid spanning 1.72 periods in N
//! steps, with 16 or 48 cone samples (the band solver starts with 5 to 48
//! samples per band and damping and adds up to 16 per round).

use std::time::Instant;

use inshape::__bench::band::{
    grid_times, BandAmplitudes, BandObjective, BandProblem, BandRegion, GridUse, PeakProgram,
    Sample,
};
use inshape::__bench::conic::{solve, ConicOutcome, ConicSettings, LdlBackend};

/// Grid columns of the measured programs.
const COLUMNS: [usize; 6] = [170, 400, 1000, 2000, 3000, 4000];
/// Cone samples per program.
const SAMPLES: [usize; 2] = [16, 48];

fn program(columns: usize, samples: usize) -> PeakProgram {
    let step = 1.72 / (columns - 1) as f64;
    let problem = BandProblem {
        bands: vec![BandRegion {
            mode_ratio: 1.0,
            low: 0.6,
            high: 1.4,
            dampings: vec![0.0],
            limit: 0.05,
        }],
        step,
        max_points: columns - 1,
        amplitudes: BandAmplitudes::Positive,
        objective: BandObjective::Duration,
        grid_use: GridUse::Merge,
    };
    let samples: Vec<Sample> = inshape::sensitivity::grid(0.6, 1.4, samples)
        .map(|ratio| Sample {
            band: 0,
            ratio,
            damping: 0.0,
        })
        .collect();
    let mut p = PeakProgram::new(grid_times(step, columns - 1), problem.amplitudes, None);
    p.extend(&problem, &samples);
    p
}

/// Best wall-clock time of `runs` solves, seconds, with the last outcome.
fn timed(program: &PeakProgram, settings: ConicSettings, runs: usize) -> (f64, ConicOutcome) {
    let built = program.program();
    let mut best = f64::INFINITY;
    let mut last = solve(&built, settings);
    for _ in 0..runs {
        let start = Instant::now();
        last = solve(&built, settings);
        best = best.min(start.elapsed().as_secs_f64());
    }
    (best, last)
}

fn main() {
    // `cargo bench` passes `--bench`; a bare run of the binary (as `cargo
    // test --benches` does) measures only the smallest case.
    let quick = !std::env::args().any(|a| a == "--bench");
    println!("columns samples | qdldl ms (iter) | faer ms (iter) | faer/qdldl | tau agree");
    for &columns in if quick { &COLUMNS[..1] } else { &COLUMNS[..] } {
        for &samples in &SAMPLES {
            let p = program(columns, samples);
            let runs = if columns >= 2000 { 3 } else { 10 };
            let qdldl = ConicSettings::default();
            let faer = ConicSettings {
                backend: LdlBackend::Faer,
                ..qdldl
            };
            let (tq, oq) = timed(&p, qdldl, runs);
            let (tf, of) = timed(&p, faer, runs);
            let tau = |o: &ConicOutcome| o.x.get(columns).copied().unwrap_or(f64::NAN);
            println!(
                "{columns:7} {samples:7} | {:8.2} ({:2}) | {:8.2} ({:2}) | {:10.2} | {:.1e}",
                tq * 1e3,
                oq.iterations,
                tf * 1e3,
                of.iterations,
                tf / tq,
                (tau(&oq) - tau(&of)).abs()
            );
        }
    }
}
