//! Reading a file that must be of one kind (for tests and tools that know
//! what they give).

use std::path::Path;

use super::error::{InputErrorCode, TuneInputError};
use super::types::{InputFile, Recording, SpectrumFile};
use super::{read_file, Columns};
use crate::Error;

/// Reads a recording; a spectrum file is an error.
pub fn read_recording(path: &Path, columns: &Columns) -> Result<Recording, Error> {
    match read_file(path, columns)? {
        InputFile::Recording(r) => Ok(r),
        InputFile::Spectrum(s) => Err(TuneInputError::new(
            InputErrorCode::MixedKinds,
            Some(&s.source),
            "expected an accelerometer recording, found a spectrum",
            "give the raw_data_*.csv file",
        )
        .into()),
    }
}

/// Reads a spectrum; a recording is an error.
pub fn read_spectrum(path: &Path, columns: &Columns) -> Result<SpectrumFile, Error> {
    match read_file(path, columns)? {
        InputFile::Spectrum(s) => Ok(s),
        InputFile::Recording(r) => Err(TuneInputError::new(
            InputErrorCode::MixedKinds,
            Some(&r.source),
            "expected a spectrum, found an accelerometer recording",
            "give the resonances_*.csv file",
        )
        .into()),
    }
}
