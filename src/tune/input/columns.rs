//! Which columns to read: Klipper's formats or a generic CSV's named or
//! numbered columns, and the axis a file's name gives.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use super::error::{InputErrorCode, TuneInputError};
use crate::firmware::Axis;
use crate::Error;

impl Axis {
    /// The axis Klipper writes into its file names: `raw_data_x_...`,
    /// `resonances_y_...`, `calibration_data_x_...` (the letter followed by
    /// `_`, `.` or the end). None for any other name.
    pub fn from_file_name(path: &Path) -> Option<Axis> {
        let name = path.file_name()?.to_str()?.to_ascii_lowercase();
        ["raw_data_", "resonances_", "calibration_data_"]
            .iter()
            .find_map(|prefix| name.strip_prefix(prefix))
            .and_then(|rest| {
                let mut chars = rest.chars();
                let axis = match chars.next()? {
                    'x' => Axis::X,
                    'y' => Axis::Y,
                    _ => return None,
                };
                matches!(chars.next(), None | Some('_') | Some('.')).then_some(axis)
            })
    }
}

impl FromStr for Axis {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "x" => Ok(Axis::X),
            "y" => Ok(Axis::Y),
            other => Err(TuneInputError::new(
                InputErrorCode::Columns,
                None,
                format!("expected the axis `x` or `y`, found `{other}`"),
                "use `axis` = x or `axis` = y",
            )
            .into()),
        }
    }
}

/// One column of a generic CSV: by 1-based position or by header name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Column {
    /// 1-based position.
    Index(usize),
    /// Header name (matched exactly, else ignoring ASCII case if unique).
    Name(String),
}

impl fmt::Display for Column {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Column::Index(i) => write!(f, "column {i}"),
            Column::Name(n) => write!(f, "column `{n}`"),
        }
    }
}

/// How to read a file's columns.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Columns {
    /// Klipper's formats, recognised by their headers (the default).
    #[default]
    Klipper,
    /// A generic recording: time in seconds and one acceleration column.
    Recording {
        /// The time column, seconds.
        time: Column,
        /// The acceleration column (any unit: the spectrum's scale follows).
        accel: Column,
    },
    /// A generic spectrum: frequency in Hz and one PSD column, used as written.
    Spectrum {
        /// The frequency column, Hz.
        frequency: Column,
        /// The PSD column.
        psd: Column,
    },
}

impl FromStr for Columns {
    type Err = Error;

    /// `klipper`, `time=T,accel=A` or `freq=F,psd=P`, where each of `T`, `A`,
    /// `F`, `P` is a 1-based position or a header name.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |message: String| {
            Error::from(TuneInputError::new(
                InputErrorCode::Columns,
                None,
                message,
                "write `columns` = time=1,accel=2 (positions from 1 or header names), or `columns` = freq=frequency,psd=psd_x",
            ))
        };
        if s.trim().eq_ignore_ascii_case("klipper") {
            return Ok(Columns::Klipper);
        }
        let mut keys: Vec<(String, Column)> = Vec::new();
        for part in s.split(',') {
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| bad(format!("expected `key=column`, found `{}`", part.trim())))?;
            let (key, value) = (key.trim().to_ascii_lowercase(), value.trim());
            if value.is_empty() {
                return Err(bad(format!("`{key}=` names no column")));
            }
            let column = match value.parse::<usize>() {
                Ok(0) => return Err(bad("column positions count from 1".into())),
                Ok(i) => Column::Index(i),
                Err(_) => Column::Name(value.to_owned()),
            };
            if keys.iter().any(|(k, _)| *k == key) {
                return Err(bad(format!("`{key}` is given twice")));
            }
            keys.push((key, column));
        }
        let mut take = |name: &str| {
            keys.iter()
                .position(|(k, _)| k == name)
                .map(|i| keys.remove(i).1)
        };
        let result = match (take("time"), take("accel"), take("freq"), take("psd")) {
            (Some(time), Some(accel), None, None) => Columns::Recording { time, accel },
            (None, None, Some(frequency), Some(psd)) => Columns::Spectrum { frequency, psd },
            _ => {
                return Err(bad(format!(
                    "expected the keys time and accel, or freq and psd, in `{}`",
                    s.trim()
                )))
            }
        };
        match keys.first() {
            Some((k, _)) => Err(bad(format!("unknown key `{k}`"))),
            None => Ok(result),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_from_klipper_file_names() {
        let axis = |n: &str| Axis::from_file_name(Path::new(n));
        assert_eq!(
            axis("/tmp/raw_data_x_adxl345_20240101_120000.csv"),
            Some(Axis::X)
        );
        assert_eq!(axis("resonances_y_20240101_120000.csv"), Some(Axis::Y));
        assert_eq!(axis("calibration_data_x_20240101.csv.gz"), Some(Axis::X));
        assert_eq!(axis("raw_data_y.csv"), Some(Axis::Y));
        assert_eq!(axis("raw_data_xy_foo.csv"), None);
        assert_eq!(axis("raw_data_axis=1.000,-1.000_adxl345.csv"), None);
        assert_eq!(axis("my_x_data.csv"), None);
    }

    #[test]
    fn columns_from_str() {
        assert_eq!(
            "time=1,accel=accel_y".parse::<Columns>().unwrap(),
            Columns::Recording {
                time: Column::Index(1),
                accel: Column::Name("accel_y".into())
            }
        );
        assert_eq!(
            " freq = f , psd = 3 ".parse::<Columns>().unwrap(),
            Columns::Spectrum {
                frequency: Column::Name("f".into()),
                psd: Column::Index(3)
            }
        );
        assert_eq!("klipper".parse::<Columns>().unwrap(), Columns::Klipper);
        for bad in [
            "time=1",
            "time=0,accel=2",
            "time=1,accel=2,psd=3",
            "t=1,a=2",
            "time=1,time=2",
            "time=,accel=1",
            "x",
        ] {
            let e = bad.parse::<Columns>().unwrap_err();
            assert_eq!(e.code(), "inshape::tune::columns", "{bad}");
        }
    }
}
