//! Parsers for list- and range-valued flags (`A:B:STEP`, `Z,Z,...`, `A:B`).

/// Most values a range may expand to.
const MAX_VALUES: usize = 100_000;

fn number(s: &str, what: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` in {what} is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else if v.is_nan() {
        Err(format!("`{s}` in {what} is not a number"))
    } else {
        Err(format!(
            "`{s}` in {what} is beyond the largest number (about 1.8e308)"
        ))
    }
}

/// One finite number (every numeric flag): `1e309` and `nan` are refused
/// as typed, rather than reaching a range check as `inf` or `NaN`.
pub fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_nan() {
        Err(format!("`{s}` is not a number"))
    } else if v.is_infinite() {
        Err(format!(
            "`{s}` is beyond the largest number (about 1.8e308)"
        ))
    } else {
        Ok(v)
    }
}

/// One positive finite number (a mass, a time step): refused as typed, so
/// the message shows the user's own text (`-1e300`, not 301 digits).
pub fn positive(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("`{s}` is not positive"))
    }
}

/// [`range`] of positive values (stiffnesses): refused as typed when it
/// starts at zero or below.
pub fn positive_range(s: &str) -> Result<Vec<f64>, String> {
    let v = range(s)?;
    match v.first() {
        Some(&first) if first <= 0.0 => Err(format!(
            "`{s}` starts at `{}`: every value must be positive",
            s.split(':').next().unwrap_or(s).trim()
        )),
        _ => Ok(v),
    }
}

/// `A:B:STEP`: A, A + STEP, ..., up to B inclusive (B is included when it is
/// within 1e-9 STEP of a grid point).
pub fn range(s: &str) -> Result<Vec<f64>, String> {
    let parts: Vec<&str> = s.split(':').collect();
    let [a, b, step] = parts[..] else {
        return Err(format!("`{s}` is not A:B:STEP (e.g. 0:0.3:0.01)"));
    };
    let (a, b, step) = (number(a, s)?, number(b, s)?, number(step, s)?);
    if step <= 0.0 {
        return Err(format!("the step of `{s}` must be positive"));
    }
    if b < a {
        return Err(format!("`{s}` ends before it starts"));
    }
    let n = ((b - a) / step + 1e-9).floor();
    if n >= MAX_VALUES as f64 {
        return Err(format!("`{s}` has more than {MAX_VALUES} values"));
    }
    let n = n as usize;
    // Values as the user would write them: rounded to the decimals of A and
    // STEP (1.7, not 1.7000000000000002), when those are plain decimals.
    let scale = decimals(parts[0])
        .zip(decimals(parts[2]))
        .map(|(x, y)| 10f64.powi(x.max(y) as i32));
    let mut v: Vec<f64> = (0..=n)
        .map(|k| {
            let x = a + step * k as f64;
            scale.map_or(x, |s| (x * s).round() / s)
        })
        .collect();
    // Land exactly on B when it is a grid point (avoid 0.30000000000000004).
    if let Some(last) = v.last_mut() {
        if (*last - b).abs() <= 1e-9 * step {
            *last = b;
        }
    }
    Ok(v)
}

/// Digits after the point of a plain decimal (`None` with an exponent or
/// more than 12 digits, where rounding would change the value).
fn decimals(s: &str) -> Option<u32> {
    let s = s.trim();
    if s.contains(['e', 'E']) {
        return None;
    }
    let d = s.split_once('.').map_or(0, |(_, f)| f.len()) as u32;
    (d <= 12).then_some(d)
}

/// `Z,Z,...`: one or more numbers.
pub fn list(s: &str) -> Result<Vec<f64>, String> {
    s.split(',').map(|p| number(p, s)).collect()
}

/// `A:B` with A < B.
pub fn interval(s: &str) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(':').collect();
    let [a, b] = parts[..] else {
        return Err(format!("`{s}` is not A:B (e.g. 0.3:1.8)"));
    };
    let (a, b) = (number(a, s)?, number(b, s)?);
    if b <= a {
        return Err(format!("`{s}` is empty: A must be below B"));
    }
    Ok((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_rounded_to_their_decimals() {
        let v = range("1:1.8:0.1").unwrap();
        assert_eq!(v.len(), 9);
        assert!(v.contains(&1.7), "{v:?}");
        assert_eq!(range("0:0.3:0.01").unwrap()[29], 0.29);
    }

    #[test]
    fn ranges_include_their_end() {
        let v = range("0:0.3:0.1").unwrap();
        assert_eq!(v.len(), 4);
        assert_eq!(v[3], 0.3);
        assert_eq!(range("0.05:0.05:0.01").unwrap(), vec![0.05]);
        assert!(range("0:1:0").is_err());
        assert!(range("1:0:0.1").is_err());
        assert!(range("0:1").is_err());
        assert!(range("0:1e9:1e-9").is_err());
        assert!(list("0,0.1,x").is_err());
        assert_eq!(interval("0.3:1.8").unwrap(), (0.3, 1.8));
    }

    #[test]
    fn positive_values_are_refused_as_typed() {
        assert_eq!(positive("2.5"), Ok(2.5));
        assert_eq!(positive("-1e300"), Err("`-1e300` is not positive".into()));
        // Below the smallest double: zero, shown as typed.
        assert_eq!(positive("1e-400"), Err("`1e-400` is not positive".into()));
        assert_eq!(positive_range("1:2:0.5"), Ok(vec![1.0, 1.5, 2.0]));
        assert_eq!(
            positive_range("-1e-1:3e-1:1e-1"),
            Err("`-1e-1:3e-1:1e-1` starts at `-1e-1`: every value must be positive".into())
        );
    }
}
