//! Lines and fields of a CSV text, with the positions errors report.

use std::borrow::Cow;

use super::error::{InputErrorCode, TuneInputError};

/// One line of the text: its 1-based number and its content without the
/// line ending (`\n` or `\r\n`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Line<'a> {
    pub(super) number: usize,
    pub(super) text: &'a str,
}

impl Line<'_> {
    /// Blank lines carry nothing and are skipped everywhere.
    pub(super) fn is_blank(&self) -> bool {
        self.text.trim().is_empty()
    }

    /// `#` starts a comment line (and the raw recording's header).
    pub(super) fn is_comment(&self) -> bool {
        self.text.trim_start().starts_with('#')
    }

    /// The 1-based character column of byte offset `at`.
    pub(super) fn column(&self, at: usize) -> usize {
        self.text.get(..at).map_or(at, |head| head.chars().count()) + 1
    }
}

/// The lines of `text`, numbered from 1.
pub(super) fn lines(text: &str) -> impl Iterator<Item = Line<'_>> {
    text.split('\n').enumerate().map(|(i, t)| Line {
        number: i + 1,
        text: t.strip_suffix('\r').unwrap_or(t),
    })
}

/// The number of the line just past the last one: where a missing row was
/// expected.
pub(super) fn line_after_end(text: &str) -> usize {
    let newlines = text.matches('\n').count();
    if text.is_empty() || text.ends_with('\n') {
        newlines + 1
    } else {
        newlines + 2
    }
}

/// One field of a line: its text (trimmed, unquoted) and its byte offset.
#[derive(Debug, Clone)]
pub(super) struct Field<'a> {
    pub(super) text: Cow<'a, str>,
    pub(super) start: usize,
}

/// Splits a line at commas into `out` (cleared first). Fields may be
/// double-quoted (RFC 4180: `""` inside quotes is one quote), as dataset names
/// in a spectrum header can be. Surrounding spaces are trimmed.
pub(super) fn split<'a>(
    file: &str,
    line: Line<'a>,
    out: &mut Vec<Field<'a>>,
) -> Result<(), TuneInputError> {
    out.clear();
    let text = line.text;
    if !text.contains('"') {
        let mut start = 0;
        for piece in text.split(',') {
            let lead = piece.len() - piece.trim_start().len();
            out.push(Field {
                text: Cow::Borrowed(piece.trim()),
                start: start + lead,
            });
            start += piece.len() + 1;
        }
        return Ok(());
    }
    let bytes = text.as_bytes();
    let mut i = 0;
    loop {
        while i < bytes.len() && bytes[i] == b' ' {
            i += 1;
        }
        let start = i;
        if i < bytes.len() && bytes[i] == b'"' {
            let mut value = String::new();
            i += 1;
            loop {
                match text[i..].find('"') {
                    None => {
                        return Err(TuneInputError::at(
                            InputErrorCode::Header,
                            file,
                            line.number,
                            line.column(start),
                            "expected a closing `\"` for the quoted field that starts here",
                            "close the quote, or remove it",
                        ))
                    }
                    Some(q) => {
                        value.push_str(&text[i..i + q]);
                        i += q + 1;
                        if bytes.get(i) == Some(&b'"') {
                            value.push('"');
                            i += 1;
                        } else {
                            break;
                        }
                    }
                }
            }
            while i < bytes.len() && bytes[i] == b' ' {
                i += 1;
            }
            out.push(Field {
                text: Cow::Owned(value),
                start,
            });
            match bytes.get(i) {
                None => return Ok(()),
                Some(b',') => i += 1,
                Some(_) => {
                    return Err(TuneInputError::at(
                        InputErrorCode::Header,
                        file,
                        line.number,
                        line.column(i),
                        "expected `,` after the quoted field",
                        "a quoted field ends at its closing quote; put a comma after it",
                    ))
                }
            }
        } else {
            let end = text[i..].find(',').map_or(text.len(), |c| i + c);
            out.push(Field {
                text: Cow::Borrowed(text[i..end].trim()),
                start,
            });
            if end == text.len() {
                return Ok(());
            }
            i = end + 1;
        }
    }
}

/// Parses `field` as a finite number; `what` names the column in the error.
pub(super) fn number(
    file: &str,
    line: Line<'_>,
    field: &Field<'_>,
    what: &str,
) -> Result<f64, TuneInputError> {
    match field.text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(TuneInputError::at(
            InputErrorCode::Number,
            file,
            line.number,
            line.column(field.start),
            format!("expected a finite number ({what}), found `{}`", field.text),
            "fix or delete the line; numbers are written like 1234.567890, without units",
        )),
    }
}

/// Whether a text field parses as a number (used to tell a header from data).
pub(super) fn is_number(text: &str) -> bool {
    text.parse::<f64>().is_ok()
}

/// The error for a row with `found` fields where `expected` were expected.
pub(super) fn field_count(
    file: &str,
    line: Line<'_>,
    fields: &[Field<'_>],
    expected: usize,
    names: &str,
) -> TuneInputError {
    let column = match fields.get(expected) {
        Some(extra) => line.column(extra.start),
        None => line.text.chars().count() + 1,
    };
    let hint = if fields.len() < expected {
        "the line is incomplete (a recording cut short?): complete or delete it"
    } else {
        "delete the extra fields; the decimal separator is `.`, not `,`"
    };
    TuneInputError::at(
        InputErrorCode::FieldCount,
        file,
        line.number,
        column,
        format!(
            "expected {expected} fields ({names}), found {}",
            fields.len()
        ),
        hint,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn split_str(text: &str) -> Vec<(String, usize)> {
        let mut out = Vec::new();
        split("f", Line { number: 1, text }, &mut out).unwrap();
        out.iter().map(|f| (f.text.to_string(), f.start)).collect()
    }

    #[test]
    fn splits_plain_and_quoted_fields() {
        assert_eq!(
            split_str("a, b ,c"),
            vec![("a".into(), 0), ("b".into(), 3), ("c".into(), 6)]
        );
        assert_eq!(
            split_str(r#"freq,"run, A",run B,"say ""hi""""#),
            vec![
                ("freq".into(), 0),
                ("run, A".into(), 5),
                ("run B".into(), 14),
                ("say \"hi\"".into(), 20)
            ]
        );
        assert_eq!(split_str("1,,2").len(), 3);
    }

    #[test]
    fn unterminated_quote_is_located() {
        let mut out = Vec::new();
        let e = split(
            "f",
            Line {
                number: 3,
                text: "freq,\"abc",
            },
            &mut out,
        )
        .unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(6)));
    }

    #[test]
    fn lines_strip_crlf_and_count_the_end() {
        let l: Vec<_> = lines("a\r\nb\n").map(|l| l.text).collect();
        assert_eq!(l, vec!["a", "b", ""]);
        assert_eq!(line_after_end("a\nb\n"), 3);
        assert_eq!(line_after_end("a\nb"), 3);
        assert_eq!(line_after_end(""), 1);
    }
}
