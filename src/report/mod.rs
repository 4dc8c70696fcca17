//! Results out: per-cell fields as CSV and pictures.

pub mod fields;
pub mod plot;
pub mod table;
