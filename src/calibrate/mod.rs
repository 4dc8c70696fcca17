//! Calibration: constrained least squares of the model's free inputs per tire.
//!
//! The problem, stated once: with z the free inputs in internal coordinates (ln θ
//! for scale-type inputs, θ for fractions), and the weighted residuals
//!
//! ```text
//! r_i(z) = (μ_total,i(z) F_z,i − |F_x,i|) / σ_i          (each force test, docs/model.md §7)
//! r_j(z) = (ΔT̄_j(z) − ΔT_meas,j) / σ_T,j               (each thermocouple reading)
//! ```
//!
//! find
//!
//! ```text
//! minimise ½ Σ ρ(r_i(z)²)   subject to   z_lo ≤ z ≤ z_hi
//! ```
//!
//! with ρ the loss (identity, soft-L1 or Huber). [`lm`] solves it by a bounded
//! Levenberg–Marquardt method whose steps are box-constrained QPs (clarabel), as an
//! argmin [`Solver`](argmin::core::Solver) generic over argmin's `Operator` and
//! `Jacobian` capability traits; [`multistart`] runs it from several starts in
//! parallel; [`uncertainty`] says how well the data determine each input.
//!
//! Modules: [`problem`] (tests + free inputs → residuals and Jacobian, with the
//! temperature stage computed once per test when it does not move), [`lm`],
//! [`multistart`], [`uncertainty`], [`fit`] (one experiment, per tire, the whole
//! outcome as a value).

pub mod experiment;
pub mod fit;
pub mod interrupt;
pub mod lm;
pub mod multistart;
pub mod problem;
pub mod qp;
pub mod quality;
pub mod record;
pub mod repeatability;
pub mod result;
pub mod settings;
pub mod uncertainty;

pub use experiment::Experiment;

use crate::io::IoError;
use crate::model::ModelError;

/// What stops a calibration before it has a result to report.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error(transparent)]
    Io(#[from] IoError),
    /// The campaign has problems (listed, with file and line).
    #[error("{file}: the campaign has {} error(s):\n{}", problems.len(), problems.join("\n"))]
    Campaign { file: String, problems: Vec<String> },
    /// A tire has fewer data than free inputs, or none.
    #[error("{file}: tire {tire}: {message}")]
    Design {
        file: String,
        tire: String,
        message: String,
    },
    #[error("{context}: {source}")]
    Model { context: String, source: ModelError },
    /// The user asked the calibration to stop ([`interrupt`]).
    #[error("the calibration was interrupted")]
    Interrupted,
}
