//! The range-check layer: what a value read from a file or a flag may be, checked
//! before the workbench computes with it or allocates for it.
//!
//! Two kinds of check live here, so that every reader (experiments, campaigns,
//! parameter files, flags) asks the same question and words the answer the same way:
//!
//! - the physical domain of each model input ([`domain`]): d > 0, 0 ≤ ν ≤ 0.5, …,
//!   applied to single values and to ranges (fit bounds, sensitivity ranges);
//! - the type of the allowed span of a count or size ([`Count`]; each table's
//!   spans live with its parser): samples, starts, bootstrap
//!   resamples, Morris trajectories and levels, curve points, checked before anything
//!   is allocated from them.
//!
//! The functions return the reason as text; the caller adds the file, line, key or
//! flag, since only it knows where the value came from. [`plausibility`] holds the
//! checks on a campaign's values that catch real rig data's mistakes (a sign
//! convention, a unit).

use crate::model::inputs::Param;

pub mod plausibility;

/// An interval of allowed values; an open end excludes its bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    pub lo: f64,
    pub lo_open: bool,
    pub hi: f64,
    pub hi_open: bool,
}

impl Domain {
    const POSITIVE: Domain = Domain {
        lo: 0.0,
        lo_open: true,
        hi: f64::INFINITY,
        hi_open: true,
    };
    const NON_NEGATIVE: Domain = Domain {
        lo_open: false,
        ..Domain::POSITIVE
    };
    const fn closed(lo: f64, hi: f64) -> Domain {
        Domain {
            lo,
            lo_open: false,
            hi,
            hi_open: false,
        }
    }

    /// Whether `v` lies in the domain (never for NaN).
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let below = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        above && below
    }

    /// The domain as a reader writes it: "> 0", "≥ 0", "in [0, 0.5]".
    pub fn describe(&self) -> String {
        if self.hi == f64::INFINITY {
            let op = if self.lo_open { ">" } else { "≥" };
            return format!("{op} {}", self.lo);
        }
        format!(
            "in {}{}, {}{}",
            if self.lo_open { "(" } else { "[" },
            self.lo,
            self.hi,
            if self.hi_open { ")" } else { "]" }
        )
    }
}

/// The physical domain of a model input (SI).
///
/// Lengths, moduli, heat capacities, densities and conductivities are positive;
/// μ_s, the heat-source friction coefficient, is ≥ 0 (0: no frictional heat);
/// β is a fraction in [0, 1]; Poisson's ratio of an isotropic solid is in [0, 0.5];
/// the tread shear stiffness k_t is positive and the rolling-resistance coefficient
/// f_rr a fraction of the load in [0, 1].
pub fn domain(p: Param) -> Domain {
    match p {
        Param::F
        | Param::D
        | Param::Gradz
        | Param::L
        | Param::YoungsModulus
        | Param::SpecificHeat
        | Param::Density
        | Param::Conductivity
        | Param::KT => Domain::POSITIVE,
        Param::MuS => Domain::NON_NEGATIVE,
        Param::Beta => Domain::closed(0.0, 1.0),
        Param::Nu => Domain::closed(0.0, 0.5),
        Param::FRr => Domain::closed(0.0, 1.0),
    }
}

/// `v` checked against `p`'s physical domain.
pub fn value(p: Param, v: f64) -> Result<f64, String> {
    let d = domain(p);
    if !v.is_finite() {
        Err(format!("{} = {v}: not a finite number", p.name()))
    } else if d.contains(v) {
        Ok(v)
    } else {
        Err(format!(
            "{} = {} is outside its physical domain ({} {})",
            p.name(),
            crate::format::written(v),
            p.name(),
            d.describe()
        ))
    }
}

/// A range [lo, hi] of `p` (fit bounds, a sensitivity range) checked: increasing,
/// not NaN, and both ends inside the physical domain; `hi` may be +∞ where the
/// domain is unbounded above (an unbounded fit).
pub fn range(p: Param, lo: f64, hi: f64) -> Result<(f64, f64), String> {
    if lo.is_nan() || hi.is_nan() || lo >= hi {
        return Err(format!(
            "{}: the range [{}, {}] must be increasing",
            p.name(),
            crate::format::written(lo),
            crate::format::written(hi)
        ));
    }
    let d = domain(p);
    let hi_ok = d.contains(hi) || (hi == f64::INFINITY && d.hi == f64::INFINITY);
    if !d.contains(lo) || !hi_ok {
        return Err(format!(
            "{}: the range [{}, {}] leaves its physical domain ({} {})",
            p.name(),
            crate::format::written(lo),
            crate::format::written(hi),
            p.name(),
            d.describe()
        ));
    }
    Ok((lo, hi))
}

/// A count or size read from a file or flag, with the span it may take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Count {
    /// The key or flag users write, for messages
    pub key: &'static str,
    pub min: u64,
    pub max: u64,
}

impl Count {
    pub const fn new(key: &'static str, min: u64, max: u64) -> Count {
        Count { key, min, max }
    }

    /// `v` checked against the span, as a `usize` ready to allocate with.
    pub fn check(&self, v: u64) -> Result<usize, String> {
        if v < self.min || v > self.max {
            return Err(format!(
                "{} = {v}: must be between {} and {}",
                self.key, self.min, self.max
            ));
        }
        usize::try_from(v).map_err(|_| format!("{} = {v}: too large for this machine", self.key))
    }
}

/// A name that becomes part of a file name or a TOML key (a tire, a test id): any
/// text but empty, a path separator (`/`, `\\`), a control character, or a leading
/// `.` (which would make `..` or a hidden file). Spaces are allowed: TOML keys are
/// quoted where needed ([`crate::io::toml_key`]).
pub fn name(s: &str) -> Result<(), String> {
    if s.trim().is_empty() {
        return Err("the name is empty".into());
    }
    if let Some(c) = s
        .chars()
        .find(|c| matches!(c, '/' | '\\') || c.is_control())
    {
        return Err(format!(
            "the name `{}` holds {c:?}, which cannot be part of a file name",
            s.escape_debug()
        ));
    }
    if s.starts_with('.') {
        return Err(format!(
            "the name `{s}` starts with `.`, which cannot start a report file name"
        ));
    }
    if s.len() > MAX_NAME_BYTES {
        return Err(format!(
            "the name `{}…` is {} bytes long: at most {MAX_NAME_BYTES} (it names files, such as maps/NAME.csv, and a file name holds at most 255 bytes)",
            s.chars().take(24).collect::<String>(),
            s.len()
        ));
    }
    Ok(())
}

/// The longest name (a test id, an experiment's name, …) in bytes: files are named
/// after it with a prefix or suffix (`maps/NAME.csv`, `chains_NAME.parquet`, report
/// folders), and a file name holds at most 255 bytes on the usual file systems.
pub const MAX_NAME_BYTES: usize = 200;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domains_hold_the_defaults_and_refuse_the_unphysical() {
        use crate::model::inputs::defaults;
        // The spec's defaults are physical values, so they must pass.
        for (p, v) in [
            (Param::Gradz, defaults::GRADZ),
            (Param::L, defaults::L_M),
            (Param::MuS, defaults::MU_S),
            (Param::Beta, defaults::BETA),
            (Param::Nu, defaults::NU),
        ] {
            assert_eq!(value(p, v), Ok(v), "{}", p.name());
        }
        // The cases: d < 0, ν > 0.5, μ_s < 0, and NaN anywhere.
        assert!(range(Param::D, -1e-3, 1e-3).is_err());
        assert!(range(Param::Nu, 0.0, 2.0).is_err());
        assert!(range(Param::MuS, -1.0, 1.0).is_err());
        assert!(value(Param::F, f64::NAN).is_err());
        assert!(value(Param::D, 0.0).is_err());
        assert_eq!(
            range(Param::YoungsModulus, 1e6, f64::INFINITY),
            Ok((1e6, f64::INFINITY))
        );
        assert!(range(Param::Beta, 0.0, f64::INFINITY).is_err());
        assert_eq!(domain(Param::Nu).describe(), "in [0, 0.5]");
        assert_eq!(domain(Param::D).describe(), "> 0");
    }

    #[test]
    fn names_refuse_paths_and_accept_spaces() {
        assert!(name("Nokian R3").is_ok());
        assert!(name("x/../../../../escaped").is_err());
        assert!(name("..").is_err());
        assert!(name("a\\b").is_err());
        assert!(name("").is_err());
    }

    #[test]
    fn counts_refuse_outside_their_span() {
        let samples = Count::new("sensitivity.samples", 2, 1 << 16);
        assert!(samples.check(4_611_686_018_427_387_904).is_err());
        assert!(samples.check(1).is_err());
        assert_eq!(samples.check(1024), Ok(1024));
        assert!(samples.check(1024).is_ok_and(|n| n == 1024));
    }
}
