//! `inshape list`: the built-in families with their impulses, duration and I(5 %).

use inshape::builtin::{self, BuiltinRequest, Family};
use inshape::Error;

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

pub fn run(out: &Output) -> i32 {
    let mut text = format!(
        "{:<6}  {:>8}  {:>16}  {:>8}  {}\n",
        "name", "impulses", "duration [T]", "I(5 %)", "description"
    );
    for name in builtin::NAMES {
        let Ok(family) = name.parse::<Family>() else {
            continue;
        };
        let line = match builtin::builtin(&BuiltinRequest::new(family, 1.0, 0.0)) {
            Ok(d) => format!(
                "{:<6}  {:>8}  {:>16.6}  {:>8.4}  {}\n",
                name,
                d.shaper.len(),
                d.shaper.duration(),
                d.certificate.insensitivity.width,
                description(family)
            ),
            Err(e) => format!("{name:<6}  (unavailable: {e})\n"),
        };
        text.push_str(&line);
    }
    text.push_str("Undamped values at V = 5 %; every family takes --damping (damped EI shapers are solved exactly).\n");
    text.push_str(&format!(
        "\nFirmware built-ins (as that firmware defines them; --compare NAME in plot, an M593 line in check --shaper):\n{:<10}  {:>8}  {:>16}  {:>8}  {}\n",
        "name", "impulses", "duration [T]", "I(5 %)", "against inshape's exact family"
    ));
    for name in inshape::firmware::FIRMWARE_BUILTINS {
        let d = match inshape::firmware::firmware_design(name, 1.0, 0.0) {
            Ok(d) => d,
            Err(Error::NotCertified(d)) => *d,
            Err(e) => {
                text.push_str(&format!("{name:<10}  (unavailable: {e})\n"));
                continue;
            }
        };
        text.push_str(&format!(
            "{:<10}  {:>8}  {:>16.6}  {:>8.4}  {}\n",
            name,
            d.shaper.len(),
            d.shaper.duration(),
            d.certificate.insensitivity.width,
            if d.certificate.passed {
                "meets it".to_string()
            } else {
                format!("fails it by {:.3e}", d.certificate.max_excess)
            }
        ));
    }
    match out.result(&text, None) {
        Ok(()) => EXIT_OK,
        Err(code) => code,
    }
}
