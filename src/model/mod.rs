//! The physics of ATIIM2.0, as pure functions of their inputs: no files, no printing.
//!
//! The stages follow the paper's pipeline and `docs/model.md`:
//!
//! | module | stage | paper |
//! |---|---|---|
//! | [`contact`] | pressure map → contact patch (cells, columns, leading edges) | §2, Fig. 1 |
//! | [`thermal`] | Jaeger temperature rise per cell, wet/dry split | Eqs. 1–2, 27–28 |
//! | [`film`] | Wiese water film, closed form with the corrected Eq. 21 | Eqs. 5–22 |
//! | [`film_ode`] | the same film by numerical integration of Eq. 10 | Eq. 10 |
//! | [`friction`] | viscous, dry and total friction | Eqs. 4, 11, 14, 23–27 |
//! | [`pipeline`] | the stages chained, each reusable by what it depends on | — |
//! | [`brush`] | the brush observation: rig force from friction per cell (an option) | Eq. 31, §10 |
//! | [`variant`] | the model variants: observation, heat partition, Eq. 27 weighting | §10 |
//!
//! [`inputs`] names every scalar model input (the registry that experiments, the
//! calibration and the sensitivity analysis refer to) and [`materials`] holds rubber,
//! ice and water properties.

pub mod brush;
pub mod contact;
pub mod film;
pub mod film_ode;
pub mod friction;
pub mod inputs;
pub mod materials;
pub mod pipeline;
pub mod spline;
pub mod thermal;
pub mod variant;

/// What can go wrong inside the model: an input outside the model's domain, or a
/// numerical stage that could not reach its tolerance. Each variant names the input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// An input value the model cannot use (names the input as the user writes it).
    #[error("model input `{name}` = {value}: {reason}")]
    InvalidInput {
        name: &'static str,
        value: f64,
        reason: String,
    },
    /// The numerical film solver (Eq. 10) did not reach its tolerance.
    #[error("film ODE (Eq. 10) solver failed: {0}")]
    FilmSolver(String),
}

impl ModelError {
    pub(crate) fn invalid(name: &'static str, value: f64, reason: impl Into<String>) -> Self {
        ModelError::InvalidInput {
            name,
            value,
            reason: reason.into(),
        }
    }
}

/// Require a finite value; the first gate every model input passes.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::invalid(name, value, "must be a finite number"))
    }
}

/// Require a finite, strictly positive value.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, ModelError> {
    if finite(name, value)? > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::invalid(name, value, "must be > 0"))
    }
}
