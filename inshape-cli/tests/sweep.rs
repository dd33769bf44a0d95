//! `inshape sweep` through the binary: the Table 1 fit and its honest error.

mod common;

use std::f64::consts::PI;

use approx::abs_diff_eq;
use inshape::__bench::families;
use inshape::builtin::Family;
use inshape::shaper::Shaper;

fn dampings(to: f64, step: f64) -> Vec<f64> {
    let n = (to / step).round() as usize;
    (0..=n).map(|k| k as f64 * step).collect()
}

/// V(r) at damping z from eq. 1, times in periods (w = 2 pi r).
fn eq1(s: &Shaper, r: f64, z: f64) -> f64 {
    common::eq1(&s.times(), &s.amplitudes(), 2.0 * PI * r, z)
}

/// `inshape sweep --builtin ei2 --damping 0:0.3:0.01 --fit 3 --format json`.
fn ei2_fit_json() -> serde_json::Value {
    let out = common::command()
        .args([
            "sweep",
            "--builtin",
            "ei2",
            "--damping",
            "0:0.3:0.01",
            "--fit",
            "3",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn poly(c: &[f64], z: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, m| acc * z + m)
}

#[test]
fn ei2_cubic_fit_is_table_1_and_honest_about_its_error() {
    let json = ei2_fit_json();
    assert_eq!(json["family"], "ei2");
    assert_eq!(json["rows"].as_array().unwrap().len(), 31);
    let fit = &json["fit"];
    assert_eq!(fit["degree"], 3);
    // The bound; Table 1's own fit errs by 0.0012 (docs/mathematics.md).
    let amp_err = fit["max_amplitude_error"].as_f64().unwrap();
    assert!(amp_err <= 0.0015, "{amp_err}");
    assert!(fit["max_time_error"].as_f64().unwrap() < 0.005);

    let times: Vec<Vec<f64>> = fit["coefficients"]["times"]
        .as_array()
        .unwrap()
        .iter()
        .map(floats)
        .collect();
    let amps: Vec<Vec<f64>> = fit["coefficients"]["amplitudes"]
        .as_array()
        .unwrap()
        .iter()
        .map(floats)
        .collect();
    assert_eq!((times.len(), amps.len()), (3, 4));
    // The JSON says the order `poly` reads (M0 + M1 z + ...); read the other
    // way round (numpy.polyval's order) t2 is off by far more than the fit's
    // error at z = 0.3.
    assert_eq!(fit["powers"], "ascending");
    let descending = |c: &[f64], z: f64| c.iter().fold(0.0, |acc, m| acc * z + m);
    let t2 = json["rows"][30]["impulses"][1]["time"].as_f64().unwrap();
    assert!((poly(&times[0], 0.3) - t2).abs() < 0.005);
    assert!((descending(&times[0], 0.3) - t2).abs() > 0.5);
    // Our cubic and Table 1's (as printed, families::PaperFit::table1) describe the
    // same curves: within 0.002 in amplitude and 0.005 T in time on [0, 0.3].
    for z in dampings(0.3, 0.01) {
        let table = families::PaperFit::table1(2, z).unwrap().raw;
        for (i, c) in times.iter().enumerate() {
            assert!(
                abs_diff_eq!(poly(c, z), table.times()[i + 1], epsilon = 0.005),
                "t{} at {z}",
                i + 2
            );
        }
        for (i, c) in amps.iter().enumerate() {
            assert!(
                abs_diff_eq!(poly(c, z), table.amplitudes()[i], epsilon = 0.002),
                "A{} at {z}",
                i + 1
            );
        }
    }

    // Independent dense evaluation of every fitted shaper the sweep checked:
    // normalise the polynomial amplitudes, evaluate eq. 1 on 20001 points over
    // the exact design's region (outermost designed zeros), take V - limit.
    let checked = fit["checked"].as_array().unwrap();
    assert_eq!(checked.len(), 61, "31 rows and 30 midpoints");
    let mut worst = f64::NEG_INFINITY;
    for c in checked {
        let z = c["damping"].as_f64().unwrap();
        let t: Vec<f64> = std::iter::once(0.0)
            .chain(times.iter().map(|m| poly(m, z)))
            .collect();
        let a: Vec<f64> = amps.iter().map(|m| poly(m, z)).collect();
        let sum: f64 = a.iter().sum();
        let a: Vec<f64> = a.iter().map(|x| x / sum).collect();
        let fitted = Shaper::from_parts(&t, &a).unwrap();
        let exact = inshape::design(&Family::Ei(2).spec(1.0, z, Some(0.05))).unwrap();
        let [lo, hi] = exact.certificate.curve[0].region;
        let n = 20_001;
        let dense = (0..n)
            .map(|k| eq1(&fitted, lo + (hi - lo) * k as f64 / (n - 1) as f64, z) - 0.05)
            .fold(f64::NEG_INFINITY, f64::max);
        let reported = c["hump_excess"].as_f64().unwrap();
        // The certificate refines maxima, so it is never below the grid.
        assert!(
            dense <= reported + 1e-12 && reported - dense < 1e-7,
            "{z}: {dense} vs {reported}"
        );
        worst = worst.max(dense);
    }
    let reported = fit["max_hump_excess"].as_f64().unwrap();
    assert!(
        abs_diff_eq!(reported, worst, epsilon = 1e-7),
        "{reported} vs {worst}"
    );
    // The fitted humps do poke above V = 5 % somewhere (the honest part).
    assert!(reported > 0.0);
}

#[test]
fn a_stopped_sweep_prints_its_rows_and_exits_one() {
    // The three-hump EI (V = 5 %) ends between damping 0.3 and 0.35 (see
    // `a_sweep_past_the_family_end_keeps_its_rows`): the CLI prints the rows
    // and exits 1 with a coded error.
    let o = common::command()
        .args(["sweep", "--builtin", "ei3", "--damping", "0:0.5:0.05"])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("0.3000"));
    assert!(String::from_utf8_lossy(&o.stderr).contains("inshape::solve::sweep_stopped"));
}

#[test]
fn a_path_ending_beside_another_branch_names_the_design_command() {
    // The library hands over the request that designs the other branch (see
    // tests/sweep.rs); the command line writes it as its own command, here as
    // the comment line that ends a stopped CSV (docs/cli.md).
    let o = common::run_expect(
        1,
        &common::words(
            "sweep --builtin ei --humps 4 --damping 0:0.2:0.02 --limits 0.03:0.07:0.02 --format csv",
        ),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        stdout.lines().last(),
        Some("# STOPPED at V = 0.07 at damping 0.2: end of this path (continued from the damping before, it folds near damping 0.1921); a certified design of 2.5154 T on another branch exists at damping 0.2: `inshape design --builtin ei --humps 4 --limit 0.07 --damping 0.2 --frequency HZ`")
    );
}
