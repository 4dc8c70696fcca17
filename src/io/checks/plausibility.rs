//! Plausibility checks of a campaign's values: the mistakes real rig data carry
//! (a sign convention, a unit) that parse as numbers and would otherwise reach a fit.
//! Each check is a pure function of the values that returns the message to report,
//! so that the campaign loader decides the file, line and severity
//! (docs/formats.md "Checks on the values").

use crate::io::tekscan::UNITS;

/// |F_x|/F_z below this at |s| ≥ [`FX_FZ_MIN_SLIP`] is implausible.
pub const FX_FZ_MIN: f64 = 0.005;
/// The slip from which [`FX_FZ_MIN`] applies (2 %).
pub const FX_FZ_MIN_SLIP: f64 = 0.02;
/// |F_x|/F_z above this is implausible at any slip.
pub const FX_FZ_MAX: f64 = 1.5;
/// Largest |s| of a free-rolling test: a free-rolling wheel slips by its rolling
/// resistance only (a few per mille); 5 % is a driven or braked wheel.
pub const FREE_ROLLING_MAX_SLIP: f64 = 0.05;
/// Largest |F_x|/F_z of a free-rolling test: a free-rolling wheel is neither driven
/// nor braked, so its F_x is the rolling resistance, one or two per cent of the load;
/// 5 % is a driven or braked wheel, or a mode written wrong.
pub const FREE_ROLLING_FX_FZ_MAX: f64 = 0.05;
/// Default relative tolerance between a map's Σp·A and the test's load_N.
pub const DEFAULT_LOAD_TOLERANCE: f64 = 0.10;
/// A temperature in °C above this is probably in Kelvin (273.15 K = 0 °C).
pub const KELVIN_SUSPECT_C: f64 = 100.0;
/// Tread temperatures accepted, °C (outside: an error).
pub const TIRE_TEMP_LIMITS_C: (f64, f64) = (-60.0, 100.0);

/// The ice temperatures the model takes, °C, both ends open: below the melting point
/// (at 0 °C every contact cell is wet from the start) and above −41 °C, where Eq. 18
/// gives no positive quasi-liquid layer (T_m − T_ice < 41 K).
pub const ICE_TEMP_DOMAIN_C: (f64, f64) = (-41.0, 0.0);
/// Tread temperatures usual on ice, °C (outside: a warning).
pub const TIRE_TEMP_USUAL_C: (f64, f64) = (-50.0, 50.0);
/// Largest carriage speed accepted, m/s (360 km/h).
pub const MAX_SPEED_MPS: f64 = 100.0;
/// Largest normal load accepted, N: above any pneumatic tire's (the largest aircraft
/// and mining tires carry a few hundred kN); a larger number is a unit slip (load in
/// mN, a pressure in Pa typed as a load) or a typo, and the map scaled to it would
/// press GPa into rubber and ice.
pub const MAX_LOAD_N: f64 = 1.0e6;
/// The load's domain in words, for every message that refuses one.
pub const LOAD_DOMAIN: &str =
    "must be > 0 and at most 1e6 N (1000 kN, beyond any tire): the value is in N (kN × 1000)";

/// Whether `v` is a load the workbench takes (N).
pub fn load_in_domain(v: f64) -> bool {
    v > 0.0 && v <= MAX_LOAD_N
}
/// How close Σp·A / load_N must be to a unit factor (relative) for it to be named.
const UNIT_MATCH: f64 = 0.2;

/// How a campaign records slip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SlipConvention {
    /// Eq. 30: s = (ωR − V)/V, braking < 0 < traction.
    #[default]
    Eq30,
    /// Brake slip (V − ωR)/V, braking > 0: the negative of Eq. 30's s.
    BrakingPositive,
}

impl SlipConvention {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "eq30" => Some(SlipConvention::Eq30),
            "braking_positive" => Some(SlipConvention::BrakingPositive),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            SlipConvention::Eq30 => "eq30",
            SlipConvention::BrakingPositive => "braking_positive",
        }
    }
    /// Eq. 30's s from the file's value.
    pub fn to_eq30(self, file_value: f64) -> f64 {
        match self {
            SlipConvention::Eq30 => file_value,
            SlipConvention::BrakingPositive => -file_value,
        }
    }
}

/// How a test drives the tire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Mode {
    FreeRolling,
    Traction,
    Braking,
}

impl Mode {
    pub const ALL: [Mode; 3] = [Mode::FreeRolling, Mode::Traction, Mode::Braking];
    pub fn name(self) -> &'static str {
        match self {
            Mode::FreeRolling => "free_rolling",
            Mode::Traction => "traction",
            Mode::Braking => "braking",
        }
    }
    pub fn parse(s: &str) -> Option<Mode> {
        Mode::ALL.into_iter().find(|m| m.name() == s)
    }
}

/// What is wrong with slip `s` (Eq. 30's sign, already converted from the file's
/// `convention`) for a test driven as `mode`, if anything.
pub fn slip_against_mode(
    mode: Mode,
    s: f64,
    file_value: f64,
    convention: SlipConvention,
) -> Option<String> {
    let hint = match convention {
        SlipConvention::Eq30 => {
            "if the rig records brake slip (V − ωR)/V (braking positive), set \
             slip_convention = \"braking_positive\" in campaign.toml"
        }
        SlipConvention::BrakingPositive => {
            "campaign.toml says slip_convention = \"braking_positive\" (braking > 0 in the \
             file); remove it if the file follows Eq. 30"
        }
    };
    let eq30 = "Eq. 30: s = (ωR − V)/V, braking < 0 < traction";
    match mode {
        Mode::FreeRolling if s.abs() > FREE_ROLLING_MAX_SLIP => Some(format!(
            "slip = {file_value}: a free_rolling test slips by at most {FREE_ROLLING_MAX_SLIP} \
             (|s|); a larger slip is a traction or braking test"
        )),
        Mode::Braking | Mode::Traction if s == 0.0 => Some(format!(
            "slip = 0 in a {} test: zero slip is free_rolling",
            mode.name()
        )),
        Mode::Braking if s > 0.0 => Some(format!(
            "slip = {file_value} in a braking test has the traction sign ({eq30}); {hint}"
        )),
        Mode::Traction if s < 0.0 => Some(format!(
            "slip = {file_value} in a traction test has the braking sign ({eq30}); {hint}"
        )),
        _ => None,
    }
}

/// What is wrong with |F̄_x|/F̄_z at slip `s` (Eq. 30), if anything: the message
/// without the file and channel, with the likely cause: above `max` anywhere, below
/// `min` at |s| ≥ `min_slip` (the import's recipe may set them; tests.csv is held to
/// [`FX_FZ_MIN`], [`FX_FZ_MIN_SLIP`] and [`FX_FZ_MAX`]).
pub fn force_ratio(fx: f64, fz: f64, s: f64, min: f64, min_slip: f64, max: f64) -> Option<String> {
    let r = fx.abs() / fz;
    if !r.is_finite() {
        return None;
    }
    if r > max {
        return Some(format!(
            "|F_x|/F_z = {r:.4} ({fx:.6} N / {fz:.6} N) is above {} (no tire on ice pulls \
             that much of its load): F_z in kN under an N header, or F_x in N under a kN \
             header?",
            max
        ));
    }
    if s.abs() >= min_slip && r < min {
        let kn = if (min..=max).contains(&(r * 1000.0)) {
            format!(" (×1000 it would be {:.3})", r * 1000.0)
        } else {
            String::new()
        };
        return Some(format!(
            "|F_x|/F_z = {r:.3e} ({fx:.6} N / {fz:.6} N) at slip {s:.4} is below {} (a \
             wheel driven or braked at |s| ≥ {} pulls more): F_x in kN under an N header{kn}?",
            min, min_slip
        ));
    }
    None
}

/// What is wrong with a free-rolling test's force `fx` (N) under load `fz` (N), if
/// anything: |F_x|/F_z above `max` ([`FREE_ROLLING_FX_FZ_MAX`] unless a recipe sets
/// it).
pub fn free_rolling_force(mode: Mode, fx: f64, fz: f64, max: f64) -> Option<String> {
    let r = fx.abs() / fz;
    (mode == Mode::FreeRolling && r.is_finite() && r > max).then(|| {
        format!(
            "|F_x|/F_z = {r:.4} ({fx} N / {fz} N) in a free_rolling test, above {max}: a \
             free-rolling wheel's F_x is its rolling resistance (one or two per cent of the \
             load); a larger one is a driven or braked wheel (mode traction or braking?)"
        )
    })
}

/// The unit mix-ups that would explain Σp·A / load_N = `ratio` for a map whose
/// header says `map_unit`: a load in kN, kgf or lbf, or the map's values in another
/// pressure unit than its UNITS. Empty when none fits within 20 %.
pub fn likely_unit_slips(ratio: f64, map_unit: &str) -> Vec<String> {
    let mut out = Vec::new();
    let near = |factor: f64| (ratio / factor).ln().abs() < (1.0 + UNIT_MATCH).ln();
    if !(ratio.is_finite() && ratio > 0.0) {
        return out;
    }
    for (name, newtons) in [
        ("kN", crate::units::N_PER_KN),
        ("kgf", crate::units::N_PER_KGF),
        ("lbf", crate::units::N_PER_LBF),
    ] {
        if near(newtons) {
            out.push(format!("load_N recorded in {name}?"));
        }
    }
    if let Some(labelled) = UNITS.iter().find(|u| u.name.eq_ignore_ascii_case(map_unit)) {
        // Values really in unit `a` but read as `labelled`: Σp·A is labelled/a too large.
        for a in UNITS.iter().filter(|u| u.name != labelled.name) {
            if near(labelled.pascal / a.pascal) {
                out.push(format!(
                    "the map's values in {} under UNITS {}?",
                    a.name, labelled.name
                ));
            }
        }
    }
    out
}

/// A temperature that looks like Kelvin, as a hint for a message.
pub fn kelvin_hint(value_c: f64) -> Option<String> {
    (value_c > KELVIN_SUSPECT_C).then(|| {
        format!(
            "looks like Kelvin ({value_c} K = {:.2} °C); the column is in °C",
            crate::units::to_celsius(value_c)
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_load_in_kn_and_a_map_in_psi_are_named() {
        // load_N = 4 for a 4000 N map: Σp·A / load_N = 1000.
        assert!(likely_unit_slips(1000.0, "kPa")
            .iter()
            .any(|s| s.contains("kN")));
        // psi values read as kPa: Σp·A is 1/6.895 of the load (577 N for 4000 N).
        let psi = likely_unit_slips(577.0 / 4000.0, "kPa");
        assert!(
            psi.iter().any(|s| s.contains("in psi under UNITS kPa")),
            "{psi:?}"
        );
        // kPa values under UNITS kgf/cm2: Σp·A is 98.07 times the load.
        let kgf = likely_unit_slips(98.0665, "kgf/cm2");
        assert!(
            kgf.iter().any(|s| s.contains("in kPa under UNITS kgf/cm2")),
            "{kgf:?}"
        );
        // A 30 % mismatch matches no unit.
        assert!(likely_unit_slips(1.3, "kPa").is_empty());
    }

    #[test]
    fn slip_signs_follow_eq30_and_the_declared_convention() {
        let c = SlipConvention::Eq30;
        assert!(slip_against_mode(Mode::Braking, 0.1, 0.1, c).is_some());
        assert!(slip_against_mode(Mode::Braking, -0.1, -0.1, c).is_none());
        assert!(slip_against_mode(Mode::Traction, -0.1, -0.1, c).is_some());
        assert!(slip_against_mode(Mode::FreeRolling, -0.5, -0.5, c).is_some());
        assert!(slip_against_mode(Mode::FreeRolling, -0.005, -0.005, c).is_none());
        let b = SlipConvention::BrakingPositive;
        assert_eq!(b.to_eq30(0.1), -0.1);
        assert!(slip_against_mode(Mode::Braking, b.to_eq30(0.1), 0.1, b).is_none());
    }

    #[test]
    fn a_free_rolling_force_above_the_bound_is_named() {
        let max = FREE_ROLLING_FX_FZ_MAX;
        // 0.06·F_z is above 0.05; 0.04·F_z and a braking test are not checked
        assert!(free_rolling_force(Mode::FreeRolling, -300.0, 5000.0, max).is_some());
        assert!(free_rolling_force(Mode::FreeRolling, -200.0, 5000.0, max).is_none());
        assert!(free_rolling_force(Mode::Braking, -3000.0, 5000.0, max).is_none());
    }
}
