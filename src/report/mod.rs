//! Results out: per-cell fields as CSV and pictures.

pub mod campaigns;
pub mod changes;
pub mod compare;
pub mod fields;
pub mod fit;
pub mod html;
pub mod page;
pub mod plan;
pub mod plot;
pub mod posterior;
pub mod predict;
pub mod provenance;
pub mod sensitivity;
pub mod table;
pub mod table2;
pub mod text;
pub mod tir;
