//! Opening a file: gzip undone by its magic bytes, whatever its name; what
//! is read is capped (512 MiB once decompressed), UTF-8 required (invalid bytes
//! located), a byte-order mark dropped.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use super::error::{InputErrorCode, TuneInputError};
use super::text::Lines;
use crate::Error;

/// The text of the file at `path` as a stream: the file, or its gzip stream
/// decompressed as it is read; and whether it is gzip.
pub(super) fn open(path: &Path) -> Result<(Box<dyn BufRead>, bool), TuneInputError> {
    let name = path.display().to_string();
    let unreadable = |e: std::io::Error| {
        TuneInputError::new(
            InputErrorCode::Unreadable,
            Some(&name),
            format!("cannot read the file: {e}"),
            "check the path and the file's permissions",
        )
    };
    let mut file = BufReader::with_capacity(1 << 16, File::open(path).map_err(unreadable)?);
    let gzip = file
        .fill_buf()
        .map_err(unreadable)?
        .starts_with(&[0x1f, 0x8b]);
    let reader: Box<dyn BufRead> = if gzip {
        Box::new(BufReader::with_capacity(
            1 << 16,
            flate2::bufread::MultiGzDecoder::new(file),
        ))
    } else {
        Box::new(file)
    };
    Ok((reader, gzip))
}

/// Reads a file as text: gzip is undone (detected by its magic bytes), the
/// content must be UTF-8 and at most 512 MiB long, a
/// byte-order mark is dropped. (The readers of [`super::read_file`] take
/// the same stream line by line instead of holding it.)
pub fn read_text(path: &Path) -> Result<String, Error> {
    let name = path.display().to_string();
    let (reader, gzip) = open(path)?;
    collect(&name, reader, gzip, usize::MAX)
}

/// A file's bytes already in memory (an upload) as text, as
/// [`read_file`](super::read_file) reads a file, named `name` in errors: gzip
/// is undone, refusing more than `max_len` bytes of decompressed text (a
/// small gzip file can expand without bound), the text must be UTF-8 and a
/// byte-order mark is dropped.
pub(super) fn text_of_bytes(name: &str, bytes: Vec<u8>, max_len: usize) -> Result<String, Error> {
    let gzip = bytes.starts_with(&[0x1f, 0x8b]);
    let reader: Box<dyn BufRead + '_> = if gzip {
        Box::new(BufReader::new(flate2::bufread::MultiGzDecoder::new(
            &bytes[..],
        )))
    } else {
        Box::new(&bytes[..])
    };
    collect(name, reader, gzip, if gzip { max_len } else { usize::MAX })
}

/// The lines of `reader` joined again, refusing more than `max_len` bytes
/// (and the reader's own limits).
fn collect(name: &str, reader: impl BufRead, gzip: bool, max_len: usize) -> Result<String, Error> {
    let mut lines = Lines::new(name, reader, gzip);
    let mut text = String::new();
    while let Some(line) = lines.next()? {
        text.push_str(line.text);
        if line.complete {
            text.push('\n');
        }
        if text.len() > max_len {
            return Err(TuneInputError::new(
                InputErrorCode::Unreadable,
                Some(name),
                format!("the gzip data expands to more than {max_len} bytes"),
                "give a shorter recording, or the spectrum calibrate_shaper.py writes",
            )
            .into());
        }
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::super::text::MAX_INPUT_BYTES;
    use super::*;

    #[test]
    fn gzip_is_read_as_a_stream_within_the_cap() {
        // A gzip stream of MAX_INPUT_BYTES + 1 MiB of comment lines: refused
        // at the line where the cap is passed, not after holding it all.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bomb.csv.gz");
        let line = format!("#{}\n", "x".repeat(1022));
        let block: String = line.repeat(1024);
        let mut member = Vec::new();
        {
            use std::io::Write;
            let mut gz = flate2::write::GzEncoder::new(&mut member, flate2::Compression::fast());
            gz.write_all(block.as_bytes()).unwrap();
            gz.finish().unwrap();
        }
        let members = (MAX_INPUT_BYTES >> 20) as usize + 1;
        std::fs::write(&path, member.repeat(members)).unwrap();
        let (reader, gzip) = open(&path).unwrap();
        assert!(gzip);
        let mut lines = Lines::new("bomb", reader, gzip);
        let e = loop {
            match lines.next() {
                Ok(Some(_)) => {}
                Ok(None) => panic!("read past the cap"),
                Err(e) => break e,
            }
        };
        assert_eq!(e.code, InputErrorCode::TooLarge);
        // Lines of 1 KiB: the first past the cap.
        assert_eq!(e.line, Some((MAX_INPUT_BYTES / 1024) as usize + 1));
    }
}
