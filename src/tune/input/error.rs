//! Input errors: a stable code, the file, line and column where there is
//! one, what was expected and a hint how to fix it.

use std::fmt;

use miette::Diagnostic;

/// The stable kinds of input error; each renders as `inshape::tune::<name>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputErrorCode {
    /// The file cannot be read (missing, permissions, not UTF-8, bad gzip).
    Unreadable,
    /// The file holds no line at all.
    Empty,
    /// A header that is none of the known formats, or a malformed one.
    Header,
    /// A header without any data row after it.
    NoData,
    /// A row with the wrong number of fields.
    FieldCount,
    /// A field that is not a finite number, or out of its range.
    Number,
    /// Time or frequency not strictly increasing.
    Order,
    /// Too few samples (or bins) for the analysis.
    TooShort,
    /// A Klipper file that ends in the middle of a line: cut while written.
    Truncated,
    /// More text, a longer line or more numbers than an analysis takes.
    TooLarge,
    /// A sample rate the analysis cannot use.
    SampleRate,
    /// Files of different axes given together.
    AxisConflict,
    /// Recordings and spectra given together.
    MixedKinds,
    /// A `--columns` selection that is malformed or names no column.
    Columns,
    /// No file given.
    NoFiles,
}

impl InputErrorCode {
    /// Every code, in declaration order.
    pub const ALL: [Self; 15] = [
        Self::Unreadable,
        Self::Empty,
        Self::Header,
        Self::NoData,
        Self::FieldCount,
        Self::Number,
        Self::Order,
        Self::TooShort,
        Self::Truncated,
        Self::TooLarge,
        Self::SampleRate,
        Self::AxisConflict,
        Self::MixedKinds,
        Self::Columns,
        Self::NoFiles,
    ];

    /// The stable code string, e.g. `inshape::tune::number`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Unreadable => "inshape::tune::unreadable",
            Self::Empty => "inshape::tune::empty",
            Self::Header => "inshape::tune::header",
            Self::NoData => "inshape::tune::no_data",
            Self::FieldCount => "inshape::tune::field_count",
            Self::Number => "inshape::tune::number",
            Self::Order => "inshape::tune::order",
            Self::TooShort => "inshape::tune::too_short",
            Self::Truncated => "inshape::tune::truncated",
            Self::TooLarge => "inshape::tune::too_large",
            Self::SampleRate => "inshape::tune::sample_rate",
            Self::AxisConflict => "inshape::tune::axis_conflict",
            Self::MixedKinds => "inshape::tune::mixed_kinds",
            Self::Columns => "inshape::tune::columns",
            Self::NoFiles => "inshape::tune::no_files",
        }
    }
}

/// Why a measurement file (or a set of them) cannot be used.
///
/// Displays as `file:line:column: message` (as much of the location as is
/// known); [`help`](TuneInputError::help) says how to fix it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TuneInputError {
    /// The stable kind.
    pub code: InputErrorCode,
    /// The file as named by the caller (None for errors about the whole set).
    pub file: Option<String>,
    /// 1-based line, where there is one.
    pub line: Option<usize>,
    /// 1-based column in characters, where there is one.
    pub column: Option<usize>,
    /// What is wrong: what was expected and what was found.
    pub message: String,
    /// How to fix it.
    pub help: String,
}

impl TuneInputError {
    /// An error about a whole file, or (with `file` None) about the inputs.
    pub fn new(
        code: InputErrorCode,
        file: Option<&str>,
        message: impl Into<String>,
        help: impl Into<String>,
    ) -> Self {
        Self {
            code,
            file: file.map(str::to_owned),
            line: None,
            column: None,
            message: message.into(),
            help: help.into(),
        }
    }

    /// An error at a line and column of `file`.
    pub fn at(
        code: InputErrorCode,
        file: &str,
        line: usize,
        column: usize,
        message: impl Into<String>,
        help: impl Into<String>,
    ) -> Self {
        Self {
            line: Some(line),
            column: Some(column),
            ..Self::new(code, Some(file), message, help)
        }
    }

    /// The stable code string.
    pub fn code(&self) -> &'static str {
        self.code.as_str()
    }

    /// How to fix it.
    pub fn help(&self) -> &str {
        &self.help
    }
}

impl fmt::Display for TuneInputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{file}:")?;
            if let Some(line) = self.line {
                write!(f, "{line}:")?;
                if let Some(column) = self.column {
                    write!(f, "{column}:")?;
                }
            }
            f.write_str(" ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for TuneInputError {}

impl Diagnostic for TuneInputError {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.code.as_str()))
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(&self.help))
    }
}
