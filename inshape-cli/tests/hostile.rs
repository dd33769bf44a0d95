//! Hostile inputs through the binary: each case must end with its stated
//! exit status and error code, never a crash, within 2 GB of memory. The
//! bound is enforced, not timed: every child runs under an address-space cap
//! (RLIMIT_AS, 2 GiB unless a case asks for less), which bounds its resident
//! memory, so a case that needed more would abort instead of exiting with
//! its error; and the peak resident set `wait4` reports (an upper bound: it
//! includes what the test process held when it forked) must stay below it.
//! The tests take one lock each, so no test holds large buffers while
//! another forks.

mod common;

use std::io::Read;
use std::os::unix::process::CommandExt;
use std::process::Stdio;

/// The memory no hostile input may reach: the address-space cap of every
/// child (unless a case sets a smaller one), and the bound on its peak
/// resident set.
const MEMORY: u64 = 2 << 30;

/// Held by each test for its whole run: what one test generates is not in
/// the test process when another forks its child.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// How a run ended: exit status (None: killed by a signal), standard error
/// with miette's wrapping undone, and peak resident memory in bytes.
struct Run {
    status: Option<i32>,
    stderr: String,
    peak_rss: u64,
}

/// Runs the binary with `args` under an address-space cap of `cap` bytes
/// and measures it.
// The child is reaped by wait4, which std's Child does not know of.
#[allow(clippy::zombie_processes)]
fn measured(args: &[&str], cap: u64) -> Run {
    let mut command = common::command();
    command
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between
    // fork and exec.
    unsafe {
        command.pre_exec(move || {
            let cap = libc::rlimit {
                rlim_cur: cap,
                rlim_max: cap,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &cap) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = command.spawn().expect("the binary starts");
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .expect("stderr is piped")
        .read_to_string(&mut stderr)
        .expect("stderr is text");
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value for wait4 to fill.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: the child is ours and not yet reaped (std's Child is never waited).
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t, "wait4 failed");
    Run {
        status: libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status)),
        stderr: common::unwrapped(&stderr),
        // Linux reports ru_maxrss in KiB.
        peak_rss: usage.ru_maxrss as u64 * 1024,
    }
}

/// Runs `args` and asserts the exit status, that stderr holds every one of
/// `expect`, and the memory bound; returns the run for further checks.
fn hostile(args: &[&str], status: i32, expect: &[&str]) -> Run {
    hostile_within(args, status, expect, MEMORY)
}

/// [`hostile`] under an address-space cap of `cap` bytes: the case must end
/// as stated within that much memory.
fn hostile_within(args: &[&str], status: i32, expect: &[&str], cap: u64) -> Run {
    let run = measured(args, cap);
    assert_eq!(run.status, Some(status), "{args:?}: {}", run.stderr);
    for text in expect {
        assert!(
            run.stderr.contains(text),
            "{args:?}: no {text:?} in {}",
            run.stderr
        );
    }
    assert!(
        run.peak_rss < MEMORY,
        "{args:?}: peak resident memory {} MB",
        run.peak_rss >> 20
    );
    run
}

#[test]
fn a_time_step_of_picoseconds_is_refused_before_its_samples_exist() {
    let _serial = serial();
    // The shaper lasts 24 ms: 9.7e8 samples of 2.5e-11 s (7.7 GB) would be
    // allocated before a later count was checked.
    hostile_within(
        &common::words(
            "simulate --builtin zv --frequency 20.65 --stiffness 1.3:1.3:0.25 --dt 2.5e-11",
        ),
        2,
        &["inshape::usage", "9.685e8 samples requested", "--dt"],
        256 << 20,
    );
}

#[test]
fn a_time_step_longer_than_the_simulation_says_so() {
    let _serial = serial();
    // The span: ZV at 20.65 Hz lasts 1/41.3 s, and two periods of the
    // 1.3 N/m spring on 1 kg are 4 pi / sqrt(1.3) s.
    let span = 1.0 / 41.3 + 4.0 * std::f64::consts::PI / 1.3f64.sqrt();
    assert!((span - 11.0456).abs() < 5e-5, "{span}");
    hostile(
        &common::words(
            "simulate --builtin zv --frequency 20.65 --stiffness 1.3:1.3:0.25 --dt 1e300",
        ),
        2,
        &[
            "inshape::usage",
            "the time step 1e300 s is longer than the whole simulated span of 11.0456 s",
        ],
    );
}

#[test]
fn a_time_step_coarser_than_the_plant_or_the_shaper_names_both_bounds() {
    let _serial = serial();
    // A 50 Hz plant (k = (2 pi 50)^2 on 1 kg): a tenth of its period is
    // 2 ms; ZV at 1000 Hz spaces its impulses 0.5 ms apart.
    let k = (2.0 * std::f64::consts::PI * 50.0).powi(2);
    let stiffness = format!("{k}:{k}:1");
    for dt in ["1e-3", "3e-3"] {
        hostile(
            &[
                "simulate",
                "--builtin",
                "zv",
                "--frequency",
                "1000",
                "--stiffness",
                &stiffness,
                "--dt",
                dt,
            ],
            2,
            &[
                &format!("the time step {dt} s is too coarse")
                    .replace("1e-3", "0.001")
                    .replace("3e-3", "0.003"),
                "a tenth of the shortest plant period (0.002 s)",
                "the smallest impulse spacing (0.0005 s)",
            ],
        );
    }
    // At the spacing itself the sampled shaping is exact: V(0.05) of ZV,
    // cos(pi r / 2) at r = 50/1000, times what the sampled step (a ramp over
    // one step, held linearly) leaves of a unit step: sin(x) / x at
    // x = w dt / 2.
    let out = common::run_ok(&[
        "simulate",
        "--builtin",
        "zv",
        "--frequency",
        "1000",
        "--stiffness",
        &stiffness,
        "--dt",
        "5e-4",
        "--format",
        "json",
    ]);
    let residual = common::stdout_json(&out)["runs"][0]["residual"]
        .as_f64()
        .unwrap();
    let x = 2.0 * std::f64::consts::PI * 50.0 * 5e-4 / 2.0;
    let expect = (std::f64::consts::PI * 0.05 / 2.0).cos() * x.sin() / x;
    assert!((residual - expect).abs() < 1e-6, "{residual} vs {expect}");
}

#[test]
fn sweep_refuses_too_many_humps_as_design_does() {
    let _serial = serial();
    let args = "--builtin ei --humps 17";
    let design = hostile(
        &common::words(&format!("design {args} --frequency 50")),
        2,
        &["inshape::usage", "--humps 17 is more than the 16 supported"],
    );
    let sweep = hostile(
        &common::words(&format!("sweep {args} --damping 0:0.1:0.05")),
        2,
        &["inshape::usage", "--humps 17 is more than the 16 supported"],
    );
    assert!(
        !sweep.stderr.contains("spec::out_of_range"),
        "{}",
        sweep.stderr
    );
    assert!(design.stderr.contains("help: use at most 16 humps"));
    for humps in ["0", "3"] {
        let builtin = if humps == "0" { "ei" } else { "zvd" };
        hostile(
            &common::words(&format!(
                "sweep --builtin {builtin} --humps {humps} --damping 0:0.1:0.05"
            )),
            2,
            &["inshape::usage", "--humps"],
        );
    }
}

#[test]
fn a_sample_rate_too_fine_for_the_grid_names_the_flag() {
    let _serial = serial();
    // ZVDD at 210 Hz: the default longest duration is 4 periods (19 ms),
    // 19047 samples at 1 MHz; 4000 points allow 4000 * 210 / 4 = 210 kHz.
    let run = hostile(
        &common::words("design --builtin zvdd --frequency 210 --sample-rate 1e6"),
        2,
        &[
            "inshape::usage",
            "--sample-rate 1000000 Hz is too fine",
            "19047 points, more than 4000",
            "--sample-rate 210000 or less",
        ],
    );
    assert!(!run.stderr.contains("step_seconds"), "{}", run.stderr);
    common::run_ok(&common::words(
        "design --builtin zvdd --frequency 210 --sample-rate 2e5 --format json --quiet",
    ));
}

#[test]
fn mainline_comparison_leaves_out_the_families_a_damping_is_beyond() {
    let _serial = serial();
    // Table 1's fits (mainline's 2hump_ei and 3hump_ei) cover damping 0 to 0.2.
    let out = common::run_ok(&common::words(
        "design --builtin zvd --frequency 50 --damping 0.3 --format klipper-mainline",
    ));
    let text = common::stdout(&out);
    assert!(
        text.contains(
            "# 3hump_ei  left out: the paper's 3-hump fit covers damping 0 to 0.2, not 0.3"
        ),
        "{text}"
    );
    assert!(text.contains("shaper_type_x: zvd"), "{text}");
}

#[test]
fn infeasibility_reads_the_duration_as_written() {
    let _serial = serial();
    // 0.018 s at 50 Hz is 0.9 periods; its double is 0.8999999999999999.
    let dir = common::temp_dir("hostile-infeasible");
    let spec = common::write_file(
        &dir.join("short.toml"),
        "[[mode]]\nfrequency = 50.0\n[[band]]\nratio = [0.5, 1.5]\nlimit = 0.01\n[grid]\nstep = 0.02\nmax_duration_seconds = 0.018\n",
    );
    let run = hostile(
        &["design", &spec],
        1,
        &[
            "inshape::solve::infeasible",
            "no shaper of at most 0.9 reference periods",
        ],
    );
    assert!(!run.stderr.contains("0.8999"), "{}", run.stderr);
}

/// The shipped recording's text.
fn shipped_recording() -> String {
    let bytes = std::fs::read(common::data_path("raw_data_x_synthetic.csv.gz")).unwrap();
    let mut text = String::new();
    flate2::read::GzDecoder::new(bytes.as_slice())
        .read_to_string(&mut text)
        .unwrap();
    text
}

#[test]
fn a_one_bin_spectrum_is_too_short() {
    let _serial = serial();
    let dir = common::temp_dir("hostile-one-bin");
    let path = common::write_file(
        &dir.join("resonances_x_one.csv"),
        "freq,psd_x,psd_y,psd_z,psd_xyz\n40.0,1.0,1.0,1.0,3.0\n",
    );
    let run = hostile(
        &["tune", &path],
        1,
        &[
            "inshape::tune::too_short",
            "at least 10 bins at or below 200 Hz, found 1",
        ],
    );
    assert!(!run.stderr.contains("[input_shaper]"), "{}", run.stderr);
}

#[test]
fn a_recording_cut_mid_line_is_refused_at_its_last_line() {
    let _serial = serial();
    // Cut in the middle of the file, inside accel_z of a row: four fields
    // are left on the last line, so only the missing line ending tells.
    let text = shipped_recording();
    let middle = text.len() / 2;
    let row_start = text[..middle].rfind('\n').unwrap() + 1;
    let row = &text[row_start..row_start + text[row_start..].find('\n').unwrap()];
    let cut = row_start + row.rfind(',').unwrap() + 3;
    let line = text[..row_start].matches('\n').count() + 1;
    let dir = common::temp_dir("hostile-cut");
    let path = common::write_file(&dir.join("raw_data_x_cut.csv"), &text[..cut]);
    let column = cut - row_start + 1;
    hostile(
        &["tune", &path],
        1,
        &[
            "inshape::tune::truncated",
            &format!("{path}:{line}:{column}:"),
            &format!("cut in the middle of line {line}"),
        ],
    );
}

#[test]
fn a_lone_spike_in_a_spectrum_is_refused() {
    let _serial = serial();
    // One bin of the shipped spectrum's psd_xyz set to 1e300.
    let text =
        std::fs::read_to_string(common::data_path("calibration_data_x_synthetic.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut fields: Vec<String> = lines[40].split(',').map(str::to_owned).collect();
    let frequency = fields[0].parse::<f64>().unwrap();
    fields[4] = "1e300".into();
    lines[40] = fields.join(",");
    let dir = common::temp_dir("hostile-spike");
    let path = common::write_file(
        &dir.join("calibration_data_x_spike.csv"),
        &(lines.join("\n") + "\n"),
    );
    hostile(
        &["tune", &path],
        1,
        &[
            "inshape::tune::number",
            &format!("column psd_xyz holds 1e300 at {frequency} Hz (bin 39)"),
        ],
    );
    // The file as shipped passes.
    common::run_ok(&[
        "tune",
        &common::data_path("calibration_data_x_synthetic.csv").to_string_lossy(),
        "--format",
        "json",
    ]);
}

/// A gzip file of `members` copies of one gzip member holding `block`
/// (decompressed: `members` times `block`, a few KB per member on disk),
/// after an uncompressed-into-gzip `head`.
fn gzip_bomb(path: &std::path::Path, head: &str, block: &str, members: usize) {
    use std::io::Write;
    let member = |text: &str| {
        let mut out = Vec::new();
        let mut gz = flate2::write::GzEncoder::new(&mut out, flate2::Compression::best());
        gz.write_all(text.as_bytes()).unwrap();
        gz.finish().unwrap();
        out
    };
    let mut file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    file.write_all(&member(head)).unwrap();
    let block = member(block);
    for _ in 0..members {
        file.write_all(&block).unwrap();
    }
    file.flush().unwrap();
}

#[test]
fn a_gzip_file_expanding_to_gigabytes_stops_at_the_cap() {
    let _serial = serial();
    // 3 GiB of comment lines in a file of a few MB: refused once 512 MiB
    // are read, holding none of it.
    let dir = common::temp_dir("hostile-bomb");
    let path = dir.join("raw_data_x_bomb.csv.gz");
    // Lines of 60,000 bytes (deflate packs their runs best), 16 MiB members.
    let line = format!("#{}\n", "x".repeat(59_998));
    let lines_per_member = (16 << 20) / line.len();
    let members = (3usize << 30) / (lines_per_member * line.len()) + 1;
    gzip_bomb(&path, "", &line.repeat(lines_per_member), members);
    assert!(std::fs::metadata(&path).unwrap().len() < 8 << 20);
    let path = path.to_string_lossy().into_owned();
    // The documented cap: 512 MiB of text.
    let at = (512usize << 20) / line.len() + 1;
    hostile_within(
        &["tune", &path],
        1,
        &[
            "inshape::tune::too_large",
            &format!("{path}:{at}:1:"),
            "expected at most 512 MiB of text",
        ],
        256 << 20,
    );
}

#[test]
fn a_bad_row_is_reported_before_the_rest_of_the_file_is_read() {
    let _serial = serial();
    // The header, then 3 GiB of one row repeated: time does not increase at
    // line 3, which is reported without reading (or holding) the rest.
    let dir = common::temp_dir("hostile-bad-row");
    let path = dir.join("raw_data_x_repeated.csv.gz");
    let row = "1234.500000,383.072266,-38.307227,9844.957227\n";
    gzip_bomb(
        &path,
        "#time,accel_x,accel_y,accel_z\n",
        &row.repeat(1 << 14),
        3 << 12,
    );
    let path = path.to_string_lossy().into_owned();
    hostile_within(
        &["tune", &path],
        1,
        &[
            "inshape::tune::order",
            &format!("{path}:3:1:"),
            "expected a time after 1234.500000 s, found 1234.500000 s",
        ],
        256 << 20,
    );
}

#[test]
fn a_recording_of_more_numbers_than_the_analysis_takes_is_refused_at_that_row() {
    let _serial = serial();
    // 4,000,001 rows of 4 numbers: one row past the 16 million numbers a
    // file may hand over (20 minutes at 3200 Hz; the test records about 2).
    let dir = common::temp_dir("hostile-rows");
    let path = dir.join("raw_data_x_long.csv.gz");
    // The documented cap: 16 million numbers.
    let rows = 16_000_000 / 4 + 1;
    let mut text = String::with_capacity(rows * 32 + 64);
    text.push_str("#time,accel_x,accel_y,accel_z\n");
    for k in 0..rows {
        use std::fmt::Write;
        let _ = writeln!(text, "{:.6},1,2,3", k as f64 / 3200.0);
    }
    gzip_bomb(&path, &text, "", 0);
    drop(text);
    let path = path.to_string_lossy().into_owned();
    // What is held: 4 million rows of 4 numbers and a line number.
    hostile_within(
        &["tune", &path],
        1,
        &[
            "inshape::tune::too_large",
            &format!("{path}:{}:1:", rows + 1),
            "expected at most 16000000 numbers (4000000 rows of 4)",
        ],
        1 << 30,
    );
}
