//! Spec errors: a stable code, the key, a message, a hint, and where possible
//! the file, line and column.

use std::fmt;
use std::ops::Range;

use miette::{Diagnostic, LabeledSpan, NamedSource, SourceCode};

/// The stable kinds of spec error; each renders as `inshape::spec::<name>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SpecErrorCode {
    /// The file could not be read.
    Unreadable,
    /// TOML syntax error.
    Syntax,
    /// A key the format does not have.
    UnknownKey,
    /// A value of the wrong type.
    WrongType,
    /// A string value that is not one of the allowed names.
    UnknownValue,
    /// A required key is absent.
    MissingKey,
    /// A number outside its allowed range (or NaN/inf).
    OutOfRange,
    /// Two keys that exclude each other.
    Conflict,
    /// A key that does not apply to this kind of spec.
    NotApplicable,
    /// A range whose ends are reversed or equal.
    EmptyRange,
    /// A size that would make the problem absurdly large.
    TooLarge,
    /// A mode that the spec never treats, or a band around no mode.
    Unused,
    /// An impulse count that does not make the exact system square.
    NotSquare,
}

impl SpecErrorCode {
    /// The stable code string, e.g. `inshape::spec::unknown_key`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Unreadable => "inshape::spec::unreadable",
            Self::Syntax => "inshape::spec::syntax",
            Self::UnknownKey => "inshape::spec::unknown_key",
            Self::WrongType => "inshape::spec::wrong_type",
            Self::UnknownValue => "inshape::spec::unknown_value",
            Self::MissingKey => "inshape::spec::missing_key",
            Self::OutOfRange => "inshape::spec::out_of_range",
            Self::Conflict => "inshape::spec::conflict",
            Self::NotApplicable => "inshape::spec::not_applicable",
            Self::EmptyRange => "inshape::spec::empty_range",
            Self::TooLarge => "inshape::spec::too_large",
            Self::Unused => "inshape::spec::unused",
            Self::NotSquare => "inshape::spec::not_square",
        }
    }
}

/// Where in a file an error is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// File name as given.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
}

/// A spec error.
#[derive(Debug, Clone)]
pub struct SpecError {
    /// The stable kind.
    pub code: SpecErrorCode,
    /// Key path, e.g. `mode[1].damping` (None for syntax errors).
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
    /// How to fix it.
    pub help: String,
    origin: Option<Box<Origin>>,
}

/// Where the error came from in a file (boxed: errors stay small).
#[derive(Debug, Clone)]
struct Origin {
    location: Location,
    span: Option<Range<usize>>,
    source: Option<NamedSource<String>>,
}

impl SpecError {
    /// A new error about `key`.
    pub fn new(
        code: SpecErrorCode,
        key: Option<String>,
        message: impl Into<String>,
        help: impl Into<String>,
    ) -> Self {
        Self {
            code,
            key,
            message: message.into(),
            help: help.into(),
            origin: None,
        }
    }

    /// File, line and column, when the spec came from a file (line 0: the
    /// file as a whole).
    pub fn location(&self) -> Option<&Location> {
        self.origin.as_ref().map(|o| &o.location)
    }

    /// Attaches the file text and the byte span of the offending input.
    pub(crate) fn located(mut self, file: &str, text: &str, span: Range<usize>) -> Self {
        let start = span.start.min(text.len());
        let before = &text[..floor_char_boundary(text, start)];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        self.origin = Some(Box::new(Origin {
            location: Location {
                file: file.to_string(),
                line,
                column,
            },
            span: Some(span),
            source: Some(NamedSource::new(file, text.to_string())),
        }));
        self
    }

    /// Attaches the file name only (no position is known).
    pub(crate) fn in_file(mut self, file: &str) -> Self {
        if self.origin.is_none() {
            self.origin = Some(Box::new(Origin {
                location: Location {
                    file: file.to_string(),
                    line: 0,
                    column: 0,
                },
                span: None,
                source: None,
            }));
        }
        self
    }
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.location() {
            Some(l) if l.line > 0 => write!(f, "{}:{}:{}: ", l.file, l.line, l.column)?,
            Some(l) => write!(f, "{}: ", l.file)?,
            None => {}
        }
        if let Some(key) = &self.key {
            write!(f, "`{key}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for SpecError {}

impl Diagnostic for SpecError {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.code.as_str()))
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(&self.help))
    }

    fn source_code(&self) -> Option<&dyn SourceCode> {
        self.origin
            .as_ref()
            .and_then(|o| o.source.as_ref())
            .map(|s| s as &dyn SourceCode)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        let span = self.origin.as_ref()?.span.clone()?;
        let label = self.key.clone().unwrap_or_else(|| "here".into());
        Some(Box::new(std::iter::once(LabeledSpan::new(
            Some(label),
            span.start,
            span.len(),
        ))))
    }
}
