//! Synthetic data with known truth: contact patches written as Tekscan exports.
//!
//! Everything here is labelled synthetic wherever it is written.

pub mod campaign;
pub mod design;
pub mod maps;
pub mod output;
pub mod patch;
pub mod records;
