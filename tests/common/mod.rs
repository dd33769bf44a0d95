//! Independent references shared by the library's tests.
#![allow(dead_code, unused_imports)] // each test file uses its own subset

mod eq1;

pub use eq1::{dense_max, eq1};
pub mod multistart;
pub mod oracle;
pub mod random_specs;
pub mod zero_rows;
