//! `inshape list`: the built-in families and the firmware built-ins with
//! their impulses, duration, I(limit) and, at a frequency, Klipper's
//! smoothing and max_accel.

use clap::Args;

use inshape::builtin::{self, BuiltinRequest, Family};
use inshape::tune::KlipperMeasures;

use super::args;
use super::output::Output;
use super::EXIT_OK;

fn description(family: Family) -> &'static str {
    match family {
        Family::Zv => "zero vibration at the model frequency",
        Family::Zvd => "ZV plus zero derivative",
        Family::Zvdd => "ZV plus two zero derivatives",
        Family::Zvddd => "ZV plus three zero derivatives",
        Family::Mzv => "Klipper's MZV: zeros at 1 and 5/3, 0.75 periods",
        Family::Ei(1) => "extra-insensitive, one hump at V (eq. 3); --humps N for n humps",
        Family::Ei(2) => "two-hump EI (eqs. 14-16), Table 1 fit with --fit paper",
        Family::Ei(_) => "three-hump EI (eq. 29), Table 1 fit with --fit paper",
    }
}

// The help's examples are on `Command::List`.
#[derive(Debug, Args)]
pub struct ListArgs {
    /// Damping ratio the families are evaluated at (default 0).
    #[arg(long, value_name = "Z", default_value_t = 0.0, value_parser = args::finite,
        allow_negative_numbers = true)]
    pub damping: f64,
    /// Vibration limit of the EI family and of I(limit) (default 0.05).
    #[arg(long, value_name = "V", value_parser = args::finite,
        allow_negative_numbers = true)]
    pub limit: Option<f64>,
    /// Mode frequency in Hz: durations in milliseconds as well as periods,
    /// and Klipper's smoothing and max_accel.
    #[arg(long, value_name = "HZ", value_parser = args::finite,
        allow_negative_numbers = true)]
    pub frequency: Option<f64>,
}

/// I(limit) of the design's reference curve (at its damping).
fn insensitivity(d: &inshape::Design, limit: f64) -> f64 {
    inshape::sensitivity::Curve::new(
        &d.shaper_in_periods(),
        2.0 * std::f64::consts::PI,
        d.damping,
    )
    .insensitivity(limit)
    .width
}

/// The columns every row has: how the rows are laid out for one request.
struct Columns {
    limit: f64,
    /// `Some` with `--frequency`: milliseconds, smoothing and max_accel.
    frequency: Option<f64>,
}

impl Columns {
    fn header(&self, name_width: usize, last: &str) -> String {
        let mut h = format!(
            "{:<name_width$}  {:>8}  {:>12}",
            "name", "impulses", "duration [T]"
        );
        if self.frequency.is_some() {
            h.push_str(&format!("  {:>13}", "duration [ms]"));
        }
        h.push_str(&format!("  {:>8}", format!("I({} %)", 100.0 * self.limit)));
        if self.frequency.is_some() {
            h.push_str(&format!(
                "  {:>14}  {:>17}",
                "smoothing [mm]", "max_accel [mm/s²]"
            ));
        }
        h.push_str(&format!("  {last}\n"));
        h
    }

    fn row(&self, name: &str, name_width: usize, d: &inshape::Design, last: &str) -> String {
        let mut r = format!(
            "{name:<name_width$}  {:>8}  {:>12.6}",
            d.shaper.len(),
            d.shaper_in_periods().duration()
        );
        if self.frequency.is_some() {
            r.push_str(&format!("  {:>13.6}", 1e3 * d.shaper.duration()));
        }
        r.push_str(&format!("  {:>8.4}", insensitivity(d, self.limit)));
        if self.frequency.is_some() {
            let m = KlipperMeasures::of(&d.shaper);
            r.push_str(&format!(
                "  {:>14.4}  {:>17.0}",
                m.smoothing_mm, m.max_accel_mm_s2
            ));
        }
        r.push_str(&format!("  {last}\n"));
        r
    }

    /// What the smoothing and max_accel columns are, or how to get them.
    fn measures_note(&self) -> String {
        match self.frequency {
            Some(f) => format!(
                "smoothing: Klipper's, at {} mm/s² and square-corner velocity {} mm/s; max_accel: where smoothing reaches {} mm; at {f} Hz.\n",
                KlipperMeasures::SCORING_ACCEL,
                KlipperMeasures::SQUARE_CORNER_VELOCITY,
                KlipperMeasures::TARGET_SMOOTHING
            ),
            None => "smoothing and max_accel (Klipper's measures) depend on the frequency: add --frequency HZ to see them.\n".into(),
        }
    }
}

pub fn run(args: &ListArgs, out: &Output) -> i32 {
    let mut probe = BuiltinRequest::new(Family::Ei(1), args.frequency.unwrap_or(1.0))
        .with_damping(args.damping);
    probe.limit = args.limit;
    if let Err(e) = probe.resolve() {
        return out.error(&e);
    }
    let columns = Columns {
        limit: args.limit.unwrap_or(Family::DEFAULT_LIMIT),
        frequency: args.frequency,
    };
    let frequency = args.frequency.unwrap_or(1.0);
    let mut text = columns.header(6, "description");
    for name in Family::NAMES {
        let Ok(family) = name.parse::<Family>() else {
            continue;
        };
        let mut req = BuiltinRequest::new(family, frequency).with_damping(args.damping);
        if matches!(family, Family::Ei(_)) {
            req.limit = args.limit;
        }
        let line = match builtin::builtin(&req).and_then(inshape::Design::certified) {
            Ok(d) => columns.row(name, 6, &d, description(family)),
            Err(e) => format!("{name:<6}  (unavailable: {e})\n"),
        };
        text.push_str(&line);
    }
    text.push_str(&format!(
        "At damping {}, V = {} (EI family and I); damped EI shapers are solved exactly.\n",
        args.damping, columns.limit
    ));
    text.push_str(&format!(
        "\nFirmware built-ins (as that firmware defines them, at damping {}; --compare NAME in plot, the firmware's line in check --shaper):\n{}",
        args.damping,
        columns.header(16, "against inshape's exact family")
    ));
    for name in inshape::firmware::FIRMWARE_BUILTINS {
        let d = match inshape::firmware::firmware_design(name, frequency, args.damping) {
            Ok(d) => d,
            Err(e) => {
                text.push_str(&format!("{name:<16}  (unavailable: {e})\n"));
                continue;
            }
        };
        let verdict = if d.certificate.passed {
            "meets it".to_string()
        } else {
            format!("fails it by {:.3e}", d.certificate.max_excess)
        };
        text.push_str(&columns.row(name, 16, &d, &verdict));
    }
    text.push_str(&columns.measures_note());
    out.print(&text);
    EXIT_OK
}
