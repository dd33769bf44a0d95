//! Bytes to text: gzip undone by its magic bytes, UTF-8 required (invalid
//! bytes located), a byte-order mark dropped.

use std::io::Read;
use std::path::Path;

use super::error::{InputErrorCode, TuneInputError};
use crate::Error;

/// Reads a file as text: gzip is undone (detected by its magic bytes), the
/// content must be UTF-8, a byte-order mark is dropped.
pub fn read_text(path: &Path) -> Result<String, Error> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| {
        TuneInputError::new(
            InputErrorCode::Unreadable,
            Some(&name),
            format!("cannot read the file: {e}"),
            "check the path and the file's permissions",
        )
    })?;
    text_of_bytes(&name, bytes, usize::MAX)
}

/// A file's bytes already in memory (an upload) as text, as
/// [`read_file`](super::read_file) reads a file, named `name` in errors: gzip
/// is undone, refusing more than `max_len` bytes of decompressed text (a
/// small gzip file can expand without bound), the text must be UTF-8 and a
/// byte-order mark is dropped.
pub fn text_of_bytes(name: &str, bytes: Vec<u8>, max_len: usize) -> Result<String, Error> {
    let unreadable = |message: String, help: &str| {
        TuneInputError::new(InputErrorCode::Unreadable, Some(name), message, help)
    };
    let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        let cap = u64::try_from(max_len).unwrap_or(u64::MAX).saturating_add(1);
        flate2::read::MultiGzDecoder::new(bytes.as_slice())
            .take(cap)
            .read_to_end(&mut out)
            .map_err(|e| {
                unreadable(
                    format!("the gzip data is damaged: {e}"),
                    "decompress the file with gunzip to see what is wrong, or copy it again",
                )
            })?;
        if out.len() > max_len {
            return Err(unreadable(
                format!("the gzip data expands to more than {max_len} bytes"),
                "give a shorter recording, or the spectrum calibrate_shaper.py writes",
            )
            .into());
        }
        out
    } else {
        bytes
    };
    Ok(decode(name, bytes)?)
}

/// UTF-8 text of `bytes` without a byte-order mark.
fn decode(name: &str, bytes: Vec<u8>) -> Result<String, TuneInputError> {
    match String::from_utf8(bytes) {
        Ok(mut text) => {
            if text.starts_with('\u{feff}') {
                text.drain(..'\u{feff}'.len_utf8());
            }
            Ok(text)
        }
        Err(e) => {
            let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
            let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
            let column = String::from_utf8_lossy(&valid[line_start..])
                .chars()
                .count()
                + 1;
            Err(TuneInputError::at(
                InputErrorCode::Unreadable,
                name,
                line,
                column,
                "expected UTF-8 text, found a byte that is not",
                "this does not look like a CSV file; save it as UTF-8 text",
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_utf8_is_located() {
        let e = decode("f", b"#time\n1,2\n3,\xff".to_vec()).unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(3)));
        assert_eq!(decode("f", "\u{feff}abc".into()).unwrap(), "abc");
    }
}
