//! Numbers in messages, as people write them.

/// A number as a person writes it: plain for everyday magnitudes, with an
/// exponent for tiny and huge ones (`1e-300`, not 300 zeros), and rounded to
/// 15 significant digits, so that a value computed from what the user typed
/// (0.018 s at 50 Hz) reads as typed (`0.9` periods, not `0.8999999999999999`).
pub(crate) fn number(v: f64) -> String {
    // `{:.14e}` keeps 15 significant digits (the last two of a double are
    // rounding noise); parsing it back gives the nearest double, which `{}`
    // prints in its shortest form.
    let v = format!("{v:.14e}").parse::<f64>().unwrap_or(v);
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// [`number`] rounded to `digits` significant digits, for figures the
/// program computed (a tenth of a period is `0.002`, not `0.00200000044592373`).
pub(crate) fn rounded(v: f64, digits: usize) -> String {
    let digits = digits.clamp(1, 15) - 1;
    number(format!("{v:.digits$e}").parse::<f64>().unwrap_or(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_people_write_them() {
        assert_eq!(number(0.018 * 50.0), "0.9");
        assert_eq!(number(-1.0), "-1");
        assert_eq!(number(1e-300), "1e-300");
        assert_eq!(rounded(0.002_000_000_445_923_73, 6), "0.002");
        assert_eq!(rounded(11.045_649_195_968_4, 6), "11.0456");
        assert_eq!(rounded(-2.5e-11, 3), "-2.5e-11");
    }
}
