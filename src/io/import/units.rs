//! Unit strings of rig records to the workbench's units (docs/formats.md "Raw rig
//! records").
//!
//! Rule: a value `x` written in a unit becomes `scale·x + offset` in the target unit
//! of its [`Quantity`]. Every target is SI (N, m/s, rad/s, Pa, m, s, a plain ratio)
//! except temperature, which goes to **°C**, since the workbench stores temperatures
//! in °C (`tests.csv` `…_C` columns); K and °F are affine conversions to °C.
//!
//! Spellings are matched after trimming and dropping one pair of enclosing brackets
//! (`[N]`, `(km/h)`). They match without regard to ASCII case where that is
//! unambiguous; `m`, `mm`, `s`, `ms` and `MPa` must be written as shown, since
//! another case names another unit (Mm, S for siemens, Ms, mPa for millipascal).
//! An unknown unit is an error naming the unit and listing the accepted ones for
//! the quantity; the caller adds the channel and the file.
//!
//! [`is_angle`] knows the angle spellings (`rad`, `deg`, `°`): no quantity converts
//! them (the importer has no use for an angle channel: slip and camber angles are
//! skipped with a note), but they are units, which the TYDEX reader needs to tell
//! a unit field from a description's last word.

/// What a channel measures, which fixes the unit its values are converted to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Quantity {
    /// to N
    Force,
    /// to m/s
    Speed,
    /// to rad/s
    AngularSpeed,
    /// to °C (not K: the workbench's temperatures are in °C)
    Temperature,
    /// to Pa
    Pressure,
    /// to m
    Length,
    /// to s
    Time,
    /// a dimensionless ratio (slip, …): to a plain fraction (`%` divided by 100)
    Ratio,
}

impl Quantity {
    pub const ALL: [Quantity; 8] = [
        Quantity::Force,
        Quantity::Speed,
        Quantity::AngularSpeed,
        Quantity::Temperature,
        Quantity::Pressure,
        Quantity::Length,
        Quantity::Time,
        Quantity::Ratio,
    ];

    /// Its name in messages ("force", "angular speed", …).
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Force => "force",
            Quantity::Speed => "speed",
            Quantity::AngularSpeed => "angular speed",
            Quantity::Temperature => "temperature",
            Quantity::Pressure => "pressure",
            Quantity::Length => "length",
            Quantity::Time => "time",
            Quantity::Ratio => "ratio",
        }
    }

    /// The unit its values are converted to.
    pub fn target_unit(self) -> &'static str {
        match self {
            Quantity::Force => "N",
            Quantity::Speed => "m/s",
            Quantity::AngularSpeed => "rad/s",
            Quantity::Temperature => "°C",
            Quantity::Pressure => "Pa",
            Quantity::Length => "m",
            Quantity::Time => "s",
            Quantity::Ratio => "1",
        }
    }

    /// The spellings accepted for it, in the order of [`to_si`]'s table.
    pub fn accepted(self) -> Vec<&'static str> {
        table(self)
            .iter()
            .flat_map(|u| u.spellings.iter().copied())
            .collect()
    }
}

/// `x` in a unit ↦ `scale·x + offset` in the quantity's target unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conversion {
    pub scale: f64,
    pub offset: f64,
}

impl Conversion {
    pub const IDENTITY: Conversion = Conversion {
        scale: 1.0,
        offset: 0.0,
    };

    pub fn apply(&self, x: f64) -> f64 {
        self.scale * x + self.offset
    }
}

/// One unit: its spellings (the first is the canonical one) and its conversion.
struct Unit {
    spellings: &'static [&'static str],
    scale: f64,
    offset: f64,
    /// the spellings must match with their case
    exact_case: bool,
}

const fn unit(spellings: &'static [&'static str], scale: f64) -> Unit {
    Unit {
        spellings,
        scale,
        offset: 0.0,
        exact_case: false,
    }
}

const fn exact(spellings: &'static [&'static str], scale: f64) -> Unit {
    Unit {
        spellings,
        scale,
        offset: 0.0,
        exact_case: true,
    }
}

/// 1 lbf in N ([`crate::units`], exact by definition).
pub const LBF_N: f64 = crate::units::N_PER_LBF;
/// 1 psi = 1 lbf/in², in Pa ([`crate::units`]).
pub const PSI_PA: f64 = crate::units::PA_PER_PSI;

const FORCE: &[Unit] = &[
    unit(&["N"], 1.0),
    unit(&["kN"], crate::units::N_PER_KN),
    unit(&["daN"], 10.0),
    unit(&["lbf"], LBF_N),
];
const SPEED: &[Unit] = &[
    unit(&["m/s", "mps"], 1.0),
    unit(&["km/h", "kph", "km/hr"], 1e3 / 3600.0),
    // 1 mile = 1609.344 m exactly
    unit(&["mph"], 1609.344 / 3600.0),
];
const ANGULAR_SPEED: &[Unit] = &[
    unit(&["rad/s", "1/s"], 1.0),
    unit(
        &["rpm", "1/min", "rev/min", "r/min"],
        2.0 * std::f64::consts::PI / 60.0,
    ),
    unit(&["deg/s", "°/s"], std::f64::consts::PI / 180.0),
];
const TEMPERATURE: &[Unit] = &[
    unit(&["°C", "degC", "C"], 1.0),
    Unit {
        spellings: &["K"],
        scale: 1.0,
        offset: -crate::units::ZERO_CELSIUS_K,
        exact_case: false,
    },
    // (x − 32)·5/9
    Unit {
        spellings: &["°F", "degF"],
        scale: 5.0 / 9.0,
        offset: -160.0 / 9.0,
        exact_case: false,
    },
];
const PRESSURE: &[Unit] = &[
    unit(&["Pa"], 1.0),
    unit(&["kPa"], crate::units::PA_PER_KPA),
    exact(&["MPa"], 1e6),
    unit(&["bar"], 1e5),
    unit(&["mbar"], 1e2),
    unit(&["psi"], PSI_PA),
];
const LENGTH: &[Unit] = &[
    exact(&["m"], 1.0),
    unit(&["cm"], 1e-2),
    exact(&["mm"], 1e-3),
    // 1 in = 25.4 mm exactly
    unit(&["in", "inch"], 0.0254),
];
const TIME: &[Unit] = &[
    exact(&["s"], 1.0),
    unit(&["sec"], 1.0),
    exact(&["ms"], 1e-3),
];
const RATIO: &[Unit] = &[unit(&["-", "1"], 1.0), unit(&["%"], 0.01)];

fn table(q: Quantity) -> &'static [Unit] {
    match q {
        Quantity::Force => FORCE,
        Quantity::Speed => SPEED,
        Quantity::AngularSpeed => ANGULAR_SPEED,
        Quantity::Temperature => TEMPERATURE,
        Quantity::Pressure => PRESSURE,
        Quantity::Length => LENGTH,
        Quantity::Time => TIME,
        Quantity::Ratio => RATIO,
    }
}

/// The unit as compared: trimmed, one pair of enclosing `[]` or `()` dropped.
fn normalise(unit: &str) -> &str {
    let t = unit.trim();
    let inner = t
        .strip_prefix('[')
        .and_then(|s| s.strip_suffix(']'))
        .or_else(|| t.strip_prefix('(').and_then(|s| s.strip_suffix(')')));
    inner.map_or(t, str::trim)
}

fn find(q: Quantity, u: &str) -> Option<&'static Unit> {
    table(q).iter().find(|unit| {
        unit.spellings.iter().any(|s| {
            if unit.exact_case {
                *s == u
            } else {
                s.eq_ignore_ascii_case(u)
            }
        })
    })
}

/// The conversion of `unit` for `quantity` to its target unit (SI; °C for a
/// temperature). Err: the unit is not one of the quantity's, with the list of those
/// accepted (and the right case where only the case is wrong).
pub fn to_si(unit: &str, quantity: Quantity) -> Result<Conversion, String> {
    let u = normalise(unit);
    if let Some(found) = find(quantity, u) {
        return Ok(Conversion {
            scale: found.scale,
            offset: found.offset,
        });
    }
    let accepted = quantity.accepted().join(", ");
    let case_hint = table(quantity)
        .iter()
        .filter(|x| x.exact_case)
        .flat_map(|x| x.spellings.iter())
        .find(|s| s.eq_ignore_ascii_case(u))
        .map(|s| format!("; write `{s}` with this case, another case names another unit"))
        .unwrap_or_default();
    if u.is_empty() {
        return Err(format!(
            "no {} unit given (accepted: {accepted})",
            quantity.name()
        ));
    }
    Err(format!(
        "unknown {} unit `{u}` (accepted: {accepted}){case_hint}",
        quantity.name()
    ))
}

/// The one quantity whose units include `unit`, if exactly one does (no spelling is
/// shared between quantities, so any accepted unit names its quantity).
pub fn quantity_of(unit: &str) -> Option<Quantity> {
    let u = normalise(unit);
    let mut found = Quantity::ALL.into_iter().filter(|&q| find(q, u).is_some());
    match (found.next(), found.next()) {
        (Some(q), None) => Some(q),
        _ => None,
    }
}

/// A plane-angle unit (`rad`, `deg`, `°`, `grad`…): a unit, though no [`Quantity`]
/// converts it.
pub fn is_angle(unit: &str) -> bool {
    let u = normalise(unit);
    ["rad", "deg", "°", "degree", "degrees", "mrad"]
        .iter()
        .any(|s| s.eq_ignore_ascii_case(u))
}

/// Whether `unit` is a unit the importer knows: one of a [`Quantity`]'s, or an
/// angle ([`is_angle`]).
pub fn is_known(unit: &str) -> bool {
    quantity_of(unit).is_some() || is_angle(unit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Within a few rounding steps of the exact value.
    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(1.0)
    }

    fn si(x: f64, unit: &str, q: Quantity) -> f64 {
        to_si(unit, q).unwrap().apply(x)
    }

    #[test]
    fn exact_conversions() {
        assert!(close(si(100.0, "km/h", Quantity::Speed), 250.0 / 9.0));
        assert!(close(si(1.0, "mph", Quantity::Speed), 0.44704));
        assert!(close(si(60.0, "rpm", Quantity::AngularSpeed), 2.0 * PI));
        assert!(close(si(180.0, "deg/s", Quantity::AngularSpeed), PI));
        assert!(close(si(3.0, "1/s", Quantity::AngularSpeed), 3.0));
        assert_eq!(si(1.0, "lbf", Quantity::Force), 4.4482216152605);
        assert_eq!(si(2.5, "kN", Quantity::Force), 2500.0);
        assert_eq!(si(7.0, "daN", Quantity::Force), 70.0);
        assert_eq!(si(1.0, "psi", Quantity::Pressure), 6894.757293168);
        assert_eq!(si(2.0, "bar", Quantity::Pressure), 2e5);
        assert_eq!(si(0.25, "MPa", Quantity::Pressure), 2.5e5);
        assert_eq!(si(12.0, "ms", Quantity::Time), 0.012);
        assert_eq!(si(12.0, "mm", Quantity::Length), 0.012);
        assert!(close(si(10.0, "in", Quantity::Length), 0.254));
        assert!(close(si(1.0, "Inch", Quantity::Length), 0.0254));
        assert_eq!(si(12.5, "%", Quantity::Ratio), 0.125);
        assert_eq!(si(-0.1, "-", Quantity::Ratio), -0.1);
    }

    #[test]
    fn temperatures_go_to_celsius() {
        assert!(si(32.0, "°F", Quantity::Temperature).abs() < 1e-12);
        assert!(close(si(212.0, "degF", Quantity::Temperature), 100.0));
        assert!(close(si(-40.0, "degF", Quantity::Temperature), -40.0));
        assert_eq!(si(273.15, "K", Quantity::Temperature), 0.0);
        assert_eq!(si(-5.0, "degC", Quantity::Temperature), -5.0);
        assert_eq!(si(-5.0, "C", Quantity::Temperature), -5.0);
    }

    #[test]
    fn case_brackets_and_refusals() {
        assert_eq!(si(1.0, "KN", Quantity::Force), 1e3);
        assert_eq!(si(1.0, " [kn] ", Quantity::Force), 1e3);
        assert_eq!(si(1.0, "(RPM)", Quantity::AngularSpeed), PI / 30.0);
        let e = to_si("mpa", Quantity::Pressure).unwrap_err();
        assert!(e.contains("unknown pressure unit `mpa`") && e.contains("write `MPa`"));
        let e = to_si("kp", Quantity::Force).unwrap_err();
        assert!(
            e.contains("`kp`") && e.contains("accepted: N, kN, daN, lbf"),
            "{e}"
        );
        assert!(to_si("S", Quantity::Time).is_err());
        assert!(to_si("", Quantity::Time)
            .unwrap_err()
            .contains("no time unit"));
    }

    #[test]
    fn a_unit_names_its_quantity() {
        assert_eq!(quantity_of("kN"), Some(Quantity::Force));
        assert_eq!(quantity_of("rpm"), Some(Quantity::AngularSpeed));
        assert_eq!(quantity_of("[degC]"), Some(Quantity::Temperature));
        assert_eq!(quantity_of("%"), Some(Quantity::Ratio));
        assert_eq!(quantity_of("deg"), None);
        assert!(is_angle("[deg]") && is_angle("°") && is_known("deg") && is_known("kN"));
        assert!(!is_known("force") && !is_known("Slip"));
        // no spelling belongs to two quantities
        for q in Quantity::ALL {
            for s in q.accepted() {
                assert_eq!(quantity_of(s), Some(q), "{s}");
            }
        }
    }
}
