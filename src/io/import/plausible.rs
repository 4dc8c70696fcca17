//! Plausibility of an imported run, checked before anything is written
//! (docs/formats.md "Checks of an import"): the unit and sign slips a rig's log
//! carries that parse as numbers and would otherwise become a wrong `tests.csv`.
//!
//! The rule. Over the run's window, with F̄_x, F̄_z and s̄ its means (s̄ as Eq. 30's
//! s, traction positive):
//!
//! - **force ratio**: |F̄_x|/F̄_z < `fx_fz_min` at |s̄| ≥ `fx_fz_min_slip` (a driven
//!   or braked wheel on ice pulls more than half a per cent of its load: F_x in kN
//!   under an N header?), or > `fx_fz_max` anywhere (no tire on ice pulls 1.5 times
//!   its load: F_z in kN under an N header?);
//! - **thermocouples**: each thermocouple's window mean minus the base more than
//!   `thermocouple_rise_max_K` away from 0 (a patch rises a few K: K written as °C?);
//! - **settling**: the least-squares drift of F_x over the window
//!   ([`super::window::trend`]) above `trend_sigmas` of its σ *and* above
//!   `trend_rel`·|F̄_x| (both: a drift many σ long but a per mille of the mean is a
//!   rig's slow drift, not a transient; a drift of 5 % inside the noise is not
//!   measured). For a window given by its times — never searched — F_z and V are
//!   tested the same way and the slip against `slip_trend_abs`;
//! - **sign**: braking needs F̄_x < 0 and traction F̄_x > 0 (tests.csv's `fx_N` is
//!   signed as Eq. 30's slip: traction positive, docs/model.md §1);
//! - **free rolling**: |F̄_x|/F̄_z above `free_rolling_fx_fz_max`
//!   ([`crate::io::checks::plausibility::free_rolling_force`]).
//!
//! Every bound is a constant here and may be set in the recipe's `[plausibility]`
//! table; each check's message names the record, the file's channel, the recipe's
//! line and the likely cause.

pub use crate::io::checks::plausibility::{FX_FZ_MAX, FX_FZ_MIN, FX_FZ_MIN_SLIP};
/// Largest |mean(thermocouple) − base|, K.
pub const THERMOCOUPLE_RISE_MAX_K: f64 = 50.0;
/// Largest drift of a channel over its window relative to its mean.
pub const TREND_REL: f64 = 0.01;
/// A drift is measured when it exceeds this many of its σ.
pub const TREND_SIGMAS: f64 = 5.0;
/// Largest drift of the slip over a given window (absolute).
pub const SLIP_TREND_ABS: f64 = 0.005;

/// The bounds of the checks, the constants unless the recipe sets them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub fx_fz_min: f64,
    pub fx_fz_min_slip: f64,
    pub fx_fz_max: f64,
    pub thermocouple_rise_max_k: f64,
    pub trend_rel: f64,
    pub trend_sigmas: f64,
    pub slip_trend_abs: f64,
    pub free_rolling_fx_fz_max: f64,
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            fx_fz_min: FX_FZ_MIN,
            fx_fz_min_slip: FX_FZ_MIN_SLIP,
            fx_fz_max: FX_FZ_MAX,
            thermocouple_rise_max_k: THERMOCOUPLE_RISE_MAX_K,
            trend_rel: TREND_REL,
            trend_sigmas: TREND_SIGMAS,
            slip_trend_abs: SLIP_TREND_ABS,
            free_rolling_fx_fz_max: crate::io::checks::plausibility::FREE_ROLLING_FX_FZ_MAX,
        }
    }
}

/// What is wrong with |F̄_x|/F̄_z at slip `s` (Eq. 30), if anything: the message
/// without the file and channel, with the likely cause
/// ([`crate::io::checks::plausibility::force_ratio`] with these bounds).
pub fn force_ratio(fx: f64, fz: f64, s: f64, b: &Bounds) -> Option<String> {
    crate::io::checks::plausibility::force_ratio(
        fx,
        fz,
        s,
        b.fx_fz_min,
        b.fx_fz_min_slip,
        b.fx_fz_max,
    )
}

/// What is wrong with a thermocouple's mean rise `rise` (K above the base), if
/// anything.
pub fn thermocouple_rise(mean_c: f64, base_c: f64, b: &Bounds) -> Option<String> {
    let rise = mean_c - base_c;
    if rise.abs() <= b.thermocouple_rise_max_k {
        return None;
    }
    let cause = if (rise - crate::units::ZERO_CELSIUS_K).abs() < b.thermocouple_rise_max_k {
        "the reading in K written as °C?"
    } else if (rise + crate::units::ZERO_CELSIUS_K).abs() < b.thermocouple_rise_max_k {
        "the reading in °C declared as K?"
    } else if rise > 0.0 {
        "the reading in °F declared as °C, or the wrong base?"
    } else {
        "the wrong base (thermocouple_base_C)?"
    };
    Some(format!(
        "mean reading {mean_c:.3} °C − base {base_c} °C = ΔT {rise:.3} K, beyond ±{} K \
         (a contact patch warms by a few K): {cause}",
        b.thermocouple_rise_max_k
    ))
}

/// Whether a trend means the channel is still settling, by the module's rule
/// (`abs`: an absolute bound instead of `trend_rel`·|mean|).
pub fn settling(t: &super::window::Trend, abs: Option<f64>, b: &Bounds) -> bool {
    let bound = abs.unwrap_or(b.trend_rel * t.mean.abs());
    t.z() > b.trend_sigmas && t.drift.abs() > bound
}

/// What is wrong with F̄_x's sign for `mode` (F̄_x traction positive), if anything.
pub fn fx_sign(mode: crate::io::campaign::Mode, fx: f64) -> Option<String> {
    use crate::io::campaign::Mode;
    let need = match mode {
        Mode::Braking if fx >= 0.0 => "< 0",
        Mode::Traction if fx <= 0.0 => "> 0",
        _ => return None,
    };
    Some(format!(
        "the window mean F_x = {fx:.6} N in a {} test: tests.csv signs F_x as Eq. 30's slip \
         (traction positive, braking negative), so it must be {need}: the rig logs the {} \
         force with the other sign (flip the channel's sign in the export), or the run's \
         mode is wrong?",
        mode.name(),
        if mode == Mode::Braking {
            "braking"
        } else {
            "driving"
        }
    ))
}
