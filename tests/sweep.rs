//! Sweeps and fits: warm-started members against independent designs, the
//! Table 1 fit reproduced, and the reported fit errors against an independent
//! dense evaluation of the fitted shapers.

use approx::assert_abs_diff_eq;
use inshape::__bench::families;
use inshape::builtin::{builtin, BuiltinRequest, Family};
use inshape::export;
use inshape::sweep::{self, SweepRequest};
use inshape::{Progress, RunOptions};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

fn dampings(to: f64, step: f64) -> Vec<f64> {
    let n = (to / step).round() as usize;
    (0..=n).map(|k| k as f64 * step).collect()
}

#[test]
fn warm_started_members_equal_independent_designs() {
    let req = SweepRequest::new(Family::Ei(2), dampings(0.3, 0.05));
    let sweeps = sweep::sweep(&req, &inshape::RunOptions::default()).unwrap();
    assert_eq!(sweeps.len(), 1);
    for row in &sweeps[0].rows {
        assert!(row.certificate.passed, "damping {}", row.damping);
        // Independent: the built-in's own (cold-started) exact design.
        let d =
            builtin(&BuiltinRequest::new(Family::Ei(2), 1.0).with_damping(row.damping)).unwrap();
        for (a, b) in row.shaper.impulses().iter().zip(d.shaper.impulses()) {
            assert_abs_diff_eq!(a.time, b.time, epsilon = 1e-9);
            assert_abs_diff_eq!(a.amplitude, b.amplitude, epsilon = 1e-9);
        }
    }
}

#[test]
fn closed_form_families_sweep_to_their_closed_forms() {
    let req = SweepRequest::new(Family::Zvd, vec![0.0, 0.1, 0.2]);
    let sweeps = sweep::sweep(&req, &inshape::RunOptions::default()).unwrap();
    for row in &sweeps[0].rows {
        assert_eq!(row.shaper, families::zvd(row.damping).unwrap());
    }
    assert_eq!(sweeps[0].limit, None);
}

#[test]
fn progress_counts_rows_and_midpoints() {
    let mut req = SweepRequest::new(Family::Ei(1), vec![0.0, 0.1, 0.2]);
    req.limits = vec![0.03, 0.05];
    let calls = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let seen = calls.clone();
    let run = inshape::RunOptions::default().on_progress(move |p| {
        if let inshape::Progress::Members { done, total } = *p {
            seen.lock().unwrap().push((done, total));
        }
    });
    let sweeps = sweep::sweep(&req, &run).unwrap();
    // Three rows and two midpoints per limit.
    assert_eq!(calls.lock().unwrap().last(), Some(&(10, 10)));
    assert_eq!(sweeps.len(), 2);
    assert_eq!(sweeps[1].limit, Some(0.05));
}

#[test]
fn a_stopped_sweep_keeps_the_members_solved_before_and_says_so() {
    // Cancelled when the first wave of chunks reports: a stop after a known
    // amount of work, not after a time, so it is the same on any machine. In
    // a pool of one thread a wave is 4 chunks of 16 members.
    let members = 201;
    let mut req = SweepRequest::new(Family::Ei(2), dampings(0.2, 0.001));
    req.midpoints = false;
    let cancel = Arc::new(AtomicBool::new(false));
    let first_wave = Arc::new(Mutex::new(None));
    let (flag, seen) = (Arc::clone(&cancel), Arc::clone(&first_wave));
    let run = RunOptions::default()
        .with_cancel_flag(cancel)
        .on_progress(move |p| {
            if let Progress::Members { done, total } = *p {
                assert_eq!(total, members);
                seen.lock().unwrap().get_or_insert(done);
                flag.store(true, Ordering::Relaxed);
            }
        });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let sweeps = pool.install(|| sweep::sweep(&req, &run)).unwrap();
    assert_eq!(*first_wave.lock().unwrap(), Some(64));
    let s = &sweeps[0];
    assert!(s.timed_out);
    // The first wave's members, in order and certified; none after the stop.
    let kept = s.rows.len();
    assert!((64..members).contains(&kept), "{kept} rows");
    for (row, &z) in s.rows.iter().zip(&req.dampings) {
        assert_eq!(row.damping, z);
        assert!(row.certificate.passed, "damping {z}");
    }
    let reason = s.stopped.as_deref().expect("stopped");
    let at = req.dampings[kept];
    assert!(
        reason.starts_with(&format!(
            "at damping {at} after {kept} of {members} members"
        )) && reason.contains("cancelled"),
        "{reason}"
    );
    // Written out, the rows come first and the last line says where it stopped.
    let csv = export::render_sweeps(&[(s.clone(), None)], None, export::Format::Csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines.last().copied(),
        Some(format!("# STOPPED at V = 0.05 {reason}").as_str())
    );
    let data = lines.iter().filter(|l| !l.starts_with('#')).count();
    assert_eq!(data, kept + 1, "a header and one line per row:\n{csv}");
}

#[test]
fn bad_requests_are_usage_errors() {
    let mut limit_on_zvd = SweepRequest::new(Family::Zvd, vec![0.0]);
    limit_on_zvd.limits = vec![0.05];
    limit_on_zvd.midpoints = false;
    assert!(matches!(
        sweep::sweep(&limit_on_zvd, &inshape::RunOptions::default()),
        Err(inshape::Error::Usage { .. })
    ));
    let bad_damping = SweepRequest::new(Family::Ei(2), vec![0.0, 1.2]);
    assert!(sweep::sweep(&bad_damping, &inshape::RunOptions::default()).is_err());
    let two = sweep::sweep(
        &SweepRequest::new(Family::Ei(2), vec![0.0, 0.1]),
        &inshape::RunOptions::default(),
    )
    .unwrap();
    assert!(matches!(two[0].fit(3), Err(inshape::Error::Usage { .. })));
}

#[test]
fn a_sweep_past_the_family_end_keeps_its_rows() {
    // The three-hump EI (V = 5 %) solves up to damping 0.3 when swept in steps
    // of 0.05 and ends before 0.35: the rows up to 0.3 come back, certified,
    // and the sweep says where and why it stopped (the CLI side is in
    // inshape-cli/tests/sweep.rs).
    let mut req = SweepRequest::new(Family::Ei(3), dampings(0.5, 0.05));
    req.midpoints = false;
    let sweeps =
        sweep::sweep(&req, &inshape::RunOptions::default()).expect("the first member solves");
    let s = &sweeps[0];
    assert_eq!(s.rows.len(), 7, "{:?}", s.stopped);
    assert!(s.rows.iter().all(|r| r.certificate.passed));
    let reason = s.stopped.as_deref().expect("stopped");
    assert!(
        reason.contains("0.35") && reason.contains("ends near damping"),
        "{reason}"
    );
}

#[test]
fn a_path_ending_beside_another_branch_names_the_request_that_designs_it() {
    // Four humps at V = 7 %, swept in steps of 0.02: the path folds near
    // damping 0.192, and at 0.2 the branch search finds a certified design on
    // another branch. The library says so in its own words (no command-line
    // flag) and hands over the request; designing that request independently
    // gives a certified shaper of the duration the message states.
    let mut req = SweepRequest::new(Family::Ei(4), dampings(0.2, 0.02));
    req.limits = vec![0.07];
    req.midpoints = false;
    let sweeps = sweep::sweep(&req, &inshape::RunOptions::default()).unwrap();
    let s = &sweeps[0];
    let reason = s.stopped.as_deref().expect("stopped");
    assert!(!reason.contains("--"), "{reason}");
    let last = *req.dampings.last().unwrap();
    let other = s.other_branch.expect("another branch");
    assert_eq!(
        other,
        BuiltinRequest::new(Family::Ei(4), 1.0)
            .with_damping(last)
            .with_limit(0.07)
    );
    let design = builtin(&other).unwrap();
    assert!(design.certificate.passed);
    let stated = format!(
        "a certified design of {:.4} T on another branch exists at damping {last}",
        design.shaper.duration()
    );
    assert!(reason.ends_with(&stated), "{reason}");
}

#[test]
fn limits_below_the_floor_are_refused_under_their_own_name() {
    // A range of limits reaching below 1e-6 (where the humps merge) is
    // refused as `limits`; a single limit is the built-in's `limit`.
    let mut range = SweepRequest::new(Family::Ei(2), vec![0.0, 0.05]);
    range.limits = vec![1e-7, 0.01, 0.05];
    let e = sweep::sweep(&range, &inshape::RunOptions::default()).unwrap_err();
    assert_eq!(e.code(), "inshape::usage");
    assert_eq!(
        e.to_string(),
        "`limits` reaches 1e-7, below 1e-6: the family's humps merge into one and the solvers resolve no finer"
    );
    assert_eq!(e.help_text(), "start the `limits` range at 1e-6 or more");
    let mut single = SweepRequest::new(Family::Ei(2), vec![0.0, 0.05]);
    single.limits = vec![1e-7];
    let e = sweep::sweep(&single, &inshape::RunOptions::default()).unwrap_err();
    assert_eq!(e.code(), "inshape::usage");
    assert!(
        e.to_string().starts_with("`limit` = 1e-7 is below 1e-6"),
        "{e}"
    );
}
