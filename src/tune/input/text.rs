//! Lines and fields of a CSV text, with the positions errors report.

use std::borrow::Cow;
use std::io::{BufRead, Read};

use super::error::{InputErrorCode, TuneInputError};

/// Most bytes a file may hold once decompressed (512 MiB): ten times a long
/// resonance test's recording at the fastest accelerometer rate. Checked
/// while reading, so a small gzip file that expands to gigabytes is refused
/// after reading this much, not after holding it all.
pub(crate) const MAX_INPUT_BYTES: u64 = 512 << 20;
/// Longest line (64 KiB): a row of hundreds of columns fits.
pub(crate) const MAX_LINE_BYTES: usize = 64 << 10;
/// Most numbers a file may hand over (16 million, 128 MB): 4 million rows
/// of a raw recording, 20 minutes at 3200 Hz where the resonance test takes
/// about 2.
pub(crate) const MAX_VALUES: usize = 16_000_000;

/// One line of the text: its 1-based number and its content without the
/// line ending (`\n` or `\r\n`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Line<'a> {
    pub(super) number: usize,
    pub(super) text: &'a str,
    /// Whether the line ended with `\n` (only the file's last line may not).
    pub(super) complete: bool,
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

/// A line kept past the next read (a header).
#[derive(Debug, Clone)]
pub(super) struct OwnedLine {
    pub(super) number: usize,
    pub(super) text: String,
}

impl OwnedLine {
    pub(super) fn line(&self) -> Line<'_> {
        Line {
            number: self.number,
            text: &self.text,
            complete: true,
        }
    }
}

impl From<Line<'_>> for OwnedLine {
    fn from(line: Line<'_>) -> Self {
        Self {
            number: line.number,
            text: line.text.to_owned(),
        }
    }
}

/// The lines of a text read one at a time from `reader` (a file, its gzip
/// stream, or text in memory), so that an error is reported where it is and
/// nothing after it is read, and within [`MAX_INPUT_BYTES`] and
/// [`MAX_LINE_BYTES`]: each line must be UTF-8; a byte-order mark before the
/// first is dropped.
pub(super) struct Lines<'s, R> {
    source: &'s str,
    reader: R,
    /// What a read error means: the gzip stream is damaged, or the file
    /// cannot be read.
    gzip: bool,
    buffer: Vec<u8>,
    number: usize,
    bytes: u64,
}

impl<'s, R: BufRead> Lines<'s, R> {
    /// The lines of `reader`, which holds the file named `source` (`gzip`:
    /// decompressed from gzip).
    pub(super) fn new(source: &'s str, reader: R, gzip: bool) -> Self {
        Self {
            source,
            reader,
            gzip,
            buffer: Vec::with_capacity(256),
            number: 0,
            bytes: 0,
        }
    }

    /// The name errors give the file.
    pub(super) fn source(&self) -> &'s str {
        self.source
    }

    /// The next line, None at the end.
    pub(super) fn next(&mut self) -> Result<Option<Line<'_>>, TuneInputError> {
        self.buffer.clear();
        let result = (&mut self.reader)
            .take(MAX_LINE_BYTES as u64 + 1)
            .read_until(b'\n', &mut self.buffer);
        let read = result.map_err(|e| self.read_error(&e))?;
        if read == 0 {
            return Ok(None);
        }
        self.number += 1;
        self.bytes += read as u64;
        let complete = self.buffer.last() == Some(&b'\n');
        if self.bytes > MAX_INPUT_BYTES {
            return Err(self.too_large(format!(
                "expected at most {} MiB of text, found more by line {}",
                MAX_INPUT_BYTES >> 20,
                self.number
            )));
        }
        if !complete && read > MAX_LINE_BYTES {
            return Err(self.too_large(format!(
                "expected lines of at most {} KiB, found a longer one",
                MAX_LINE_BYTES >> 10
            )));
        }
        let mut bytes = &self.buffer[..];
        if complete {
            bytes = &bytes[..bytes.len() - 1];
            bytes = bytes.strip_suffix(b"\r").unwrap_or(bytes);
        }
        if self.number == 1 {
            bytes = bytes.strip_prefix("\u{feff}".as_bytes()).unwrap_or(bytes);
        }
        let text = std::str::from_utf8(bytes).map_err(|e| {
            let column = String::from_utf8_lossy(&bytes[..e.valid_up_to()])
                .chars()
                .count()
                + 1;
            TuneInputError::at(
                InputErrorCode::Unreadable,
                self.source,
                self.number,
                column,
                "expected UTF-8 text, found a byte that is not",
                "this does not look like a CSV file; save it as UTF-8 text",
            )
        })?;
        Ok(Some(Line {
            number: self.number,
            text,
            complete,
        }))
    }

    /// The number of the line just past the last one read: where a missing
    /// row was expected.
    pub(super) fn after_end(&self) -> usize {
        self.number + 1
    }

    /// An error that the file holds more than the analysis takes, at the
    /// line just read.
    pub(super) fn too_large(&self, message: String) -> TuneInputError {
        TuneInputError::at(
            InputErrorCode::TooLarge,
            self.source,
            self.number,
            1,
            message,
            "give the recording (or spectrum) of one resonance test; cut a longer file to the test",
        )
    }

    /// Refuses a file whose rows hand over more than [`MAX_VALUES`] numbers
    /// (`rows` rows of `width` so far), at the line just read.
    pub(super) fn check_values(&self, rows: usize, width: usize) -> Result<(), TuneInputError> {
        if rows.saturating_mul(width) > MAX_VALUES {
            return Err(self.too_large(format!(
                "expected at most {MAX_VALUES} numbers ({} rows of {width}), found more by line {}",
                MAX_VALUES / width.max(1),
                self.number
            )));
        }
        Ok(())
    }

    fn read_error(&self, e: &std::io::Error) -> TuneInputError {
        let (message, help) = if self.gzip {
            (
                format!("the gzip data is damaged: {e}"),
                "decompress the file with gunzip to see what is wrong, or copy it again",
            )
        } else {
            (
                format!("cannot read the file: {e}"),
                "check the path and the file's permissions",
            )
        };
        let mut error =
            TuneInputError::new(InputErrorCode::Unreadable, Some(self.source), message, help);
        // Where the damage starts, once anything was read.
        if self.number > 0 {
            error.line = Some(self.number + 1);
            error.column = Some(1);
        }
        error
    }
}

/// The error for a last line without a line ending in a Klipper file, which
/// ends every line with one: the file was cut while it was written, and the
/// line's last field may be cut too.
pub(super) fn truncated(file: &str, line: Line<'_>) -> TuneInputError {
    let mut shown: String = line.text.chars().take(40).collect();
    if line.text.chars().count() > 40 {
        shown.push_str("...");
    }
    TuneInputError::at(
        InputErrorCode::Truncated,
        file,
        line.number,
        line.text.chars().count() + 1,
        format!(
            "expected the end of the line, found the end of the file: the file was cut in the middle of line {} (`{shown}`)",
            line.number
        ),
        "the file was cut while being written or copied (part of the test is missing): record again, or delete the incomplete last line",
    )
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
        split(
            "f",
            Line {
                number: 1,
                text,
                complete: true,
            },
            &mut out,
        )
        .unwrap();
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
                complete: true,
            },
            &mut out,
        )
        .unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(6)));
    }

    /// Every line of `text` as (number, text, complete), or the error.
    fn read(text: &[u8]) -> Result<Vec<(usize, String, bool)>, TuneInputError> {
        let mut lines = Lines::new("f", text, false);
        let mut out = Vec::new();
        while let Some(l) = lines.next()? {
            out.push((l.number, l.text.to_owned(), l.complete));
        }
        Ok(out)
    }

    #[test]
    fn lines_strip_crlf_and_a_bom_and_say_whether_they_ended() {
        assert_eq!(
            read("\u{feff}a\r\nb\n".as_bytes()).unwrap(),
            vec![(1, "a".into(), true), (2, "b".into(), true)]
        );
        assert_eq!(read(b"a\nb").unwrap()[1], (2, "b".into(), false));
        assert!(read(b"").unwrap().is_empty());
        let mut lines = Lines::new("f", &b"a\nb\n"[..], false);
        while lines.next().unwrap().is_some() {}
        assert_eq!(lines.after_end(), 3);
    }

    #[test]
    fn invalid_utf8_is_located() {
        let e = read(b"#time\n1,2\n3,\xff").unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(3)));
        assert_eq!(e.code, InputErrorCode::Unreadable);
    }

    #[test]
    fn an_overlong_line_is_refused_before_it_is_held() {
        let long = vec![b'7'; MAX_LINE_BYTES + 10];
        let e = read(&long).unwrap_err();
        assert_eq!((e.code, e.line), (InputErrorCode::TooLarge, Some(1)));
        // A line of exactly the limit (plus its newline) is fine.
        let mut fits = vec![b'7'; MAX_LINE_BYTES];
        fits.push(b'\n');
        assert_eq!(read(&fits).unwrap()[0].1.len(), MAX_LINE_BYTES);
    }

    #[test]
    fn too_many_values_are_refused_at_their_line() {
        let lines = Lines::new("f", &b""[..], false);
        assert!(lines.check_values(MAX_VALUES / 4, 4).is_ok());
        let e = lines.check_values(MAX_VALUES / 4 + 1, 4).unwrap_err();
        assert_eq!(e.code, InputErrorCode::TooLarge);
    }
}
