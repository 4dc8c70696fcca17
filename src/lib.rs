//! # atiim — a workbench for the ATIIM2.0 tire–ice friction model
//!
//! ATIIM2.0 (Mousavi & Sandu 2020, J. Terramechanics) turns a contact-pressure map,
//! the tread compound and the roughness into the temperature rise of the tread, the
//! wet and dry regions of the contact patch, the water-film height and the viscous,
//! dry and total friction. `docs/model.md` fixes one coherent reading of the
//! paper; every equation in [`model`] carries the paper's number.
//!
//! Data flows one way: files in ([`io`]), the model ([`model`]), results out
//! ([`report`]); the command line ([`cli`]) only wires them together.

pub mod calibrate;
pub mod cli;
pub mod compare;
pub mod export;
pub mod format;
pub mod io;
pub mod model;
pub mod parameters;
pub mod plan;
pub mod posterior;
pub mod predict;
pub mod report;
pub mod resolve;
pub mod sensitivity;
pub mod simulate;
pub mod synth;
pub mod table2;
pub mod units;
