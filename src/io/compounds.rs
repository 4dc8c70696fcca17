//! `compounds.toml` → tread compounds with their temperature tables (docs/formats.md).
//!
//! ```toml
//! [tire.B]
//! description = "tread compound B (paper Table 1)"
//! nu = 0.5
//! [[tire.B.props]]
//! temp_C = -1.0
//! density_kg_m3 = 1103
//! conductivity_W_mK = 0.3
//! specific_heat_J_kgK = 1871
//! youngs_modulus_Pa = 3.3783e6
//! [tire.B.roughness]
//! gradz = 0.35
//! l_m = 6.5e-6
//! ```
//!
//! Unknown keys are errors naming the key and line; rows must have distinct
//! temperatures (they are sorted here). Each property must lie in the span of
//! [`PLAUSIBLE`]: wider than any tread compound's (the user's own data must pass),
//! narrower than the unit slips a table invites (E in MPa under a `_Pa` key, ρ in
//! g/cm³, c_p in kJ/(kg·K), a temperature in K), which the message names.

use super::{parse_toml, read_text, IoError};
use crate::model::materials::{Compound, PropertyRow, ZERO_CELSIUS_K};
use std::collections::BTreeMap;
use std::path::Path;
use toml::Spanned;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    tire: BTreeMap<String, TireToml>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct TireToml {
    description: Option<String>,
    nu: Option<Spanned<f64>>,
    props: Vec<PropsToml>,
    roughness: Option<RoughnessToml>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct PropsToml {
    temp_C: Spanned<f64>,
    density_kg_m3: Spanned<f64>,
    conductivity_W_mK: Spanned<f64>,
    specific_heat_J_kgK: Spanned<f64>,
    youngs_modulus_Pa: Spanned<f64>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RoughnessToml {
    gradz: Option<Spanned<f64>>,
    l_m: Option<Spanned<f64>>,
    f: Option<Spanned<f64>>,
    d_m: Option<Spanned<f64>>,
}

/// A property's plausible span for a tread compound (SI) and the unit slips that
/// land outside it: (key suffix, low, high, [(unit written, factor to SI)]).
type Plausible = (&'static str, f64, f64, &'static [(&'static str, f64)]);

/// The spans: ρ of filled rubbers 900–1600 kg/m³, k 0.1–0.5 W/(m·K), c_p
/// 1000–2500 J/(kg·K), E of treads 1–100 MPa (up to GPa near the glass transition),
/// tread temperatures of `io::checks` (−60…100 °C); each span a factor of a few
/// wider than these, and far from the slips (×10³, ×10⁶, +273.15).
pub const PLAUSIBLE: &[Plausible] = &[
    ("temp_C", -60.0, 100.0, &[("K", 1.0)]),
    ("density_kg_m3", 300.0, 5000.0, &[("g/cm³", 1000.0)]),
    ("conductivity_W_mK", 0.02, 10.0, &[("mW/(m·K)", 1e-3)]),
    (
        "specific_heat_J_kgK",
        200.0,
        10000.0,
        &[("kJ/(kg·K)", 1000.0)],
    ),
    (
        "youngs_modulus_Pa",
        5e4,
        2e10,
        &[("MPa", 1e6), ("kPa", 1e3), ("GPa", 1e9)],
    ),
    ("l_m", 1e-8, 1e-2, &[("µm", 1e-6), ("mm", 1e-3)]),
    ("d_m", 1e-7, 1.0, &[("mm", 1e-3)]),
];

/// Why `x` under `key` is no tread compound's, naming the unit slip that explains it
/// (None: plausible).
fn implausible(key: &str, x: f64) -> Option<String> {
    let (suffix, lo, hi, slips) = PLAUSIBLE.iter().find(|p| key.ends_with(p.0))?;
    if (*lo..=*hi).contains(&x) {
        return None;
    }
    let fits = |v: f64| (*lo..=*hi).contains(&v);
    let guess = slips.iter().find_map(|(unit, factor)| {
        if *suffix == "temp_C" {
            let c = x - ZERO_CELSIUS_K;
            fits(c).then(|| format!(": in {unit}? {x} K is {} °C", crate::format::sig(c)))
        } else {
            fits(x * factor)
                .then(|| format!(": in {unit}? ({} in SI)", crate::format::sig(x * factor)))
        }
    });
    // bounds as a user writes them: 100 and 5000, but 5e4 and 1e-8
    let bound = |v: f64| {
        if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
            format!("{v}")
        } else {
            format!("{v:e}")
        }
    };
    Some(format!(
        "outside any tread compound's [{}, {}]{}",
        bound(*lo),
        bound(*hi),
        guess.unwrap_or_default()
    ))
}

/// Defaults a compound carries for `simulate` and for fit starts (SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RoughnessDefaults {
    pub gradz: Option<f64>,
    pub l: Option<f64>,
    pub f: Option<f64>,
    pub d: Option<f64>,
}

/// One tire's compound.
#[derive(Debug, Clone, PartialEq)]
pub struct TireCompound {
    pub compound: Compound,
    pub description: String,
    pub roughness: RoughnessDefaults,
}

/// All compounds of a file, by tire name.
#[derive(Debug, Clone, PartialEq)]
pub struct Compounds {
    pub tires: BTreeMap<String, TireCompound>,
}

impl Compounds {
    /// The tire called `name`, or an error listing the known ones.
    pub fn tire(&self, name: &str, file: &Path) -> Result<&TireCompound, IoError> {
        self.tires.get(name).ok_or_else(|| {
            let known: Vec<&str> = self.tires.keys().map(String::as_str).collect();
            IoError::in_file(
                file,
                format!("unknown tire `{name}` (known: {})", known.join(", ")),
            )
        })
    }
}

/// Reads a compounds file.
pub fn read(path: &Path) -> Result<Compounds, IoError> {
    let text = read_text(path)?;
    parse(&text, path)
}

/// Parses a compounds file's text.
pub fn parse(text: &str, path: &Path) -> Result<Compounds, IoError> {
    let file: File = parse_toml(path, text)?;
    let lines = super::LineIndex::new(text);
    let at = |v: &Spanned<f64>, key: &str, cond: bool, what: &str| -> Result<f64, IoError> {
        let x = *v.get_ref();
        let fail = |what: &str| {
            IoError::at_line(
                path,
                lines.line(v.span().start),
                format!("{key} = {x}: {what}"),
            )
        };
        if !(x.is_finite() && cond) {
            return Err(fail(what));
        }
        match implausible(key, x) {
            Some(why) => Err(fail(&why)),
            None => Ok(x),
        }
    };
    let pos =
        |v: &Spanned<f64>, key: &str| at(v, key, *v.get_ref() > 0.0, "must be finite and > 0");
    let mut tires = BTreeMap::new();
    for (name, t) in file.tire {
        // A tire's name becomes part of file names and TOML keys of reports.
        crate::io::checks::name(&name).map_err(|why| {
            IoError::in_file(path, format!("[tire.{}]: {why}", super::toml_key(&name)))
        })?;
        let key = |k: &str| format!("tire.{name}.{k}");
        let nu = match &t.nu {
            Some(v) => {
                // Poisson's ratio of the physical-domain layer (an isotropic solid)
                let nu = crate::io::checks::domain(crate::model::inputs::Param::Nu);
                at(
                    v,
                    &key("nu"),
                    nu.contains(*v.get_ref()),
                    &format!("must be {}", nu.describe()),
                )?
            }
            None => crate::model::inputs::defaults::NU,
        };
        if t.props.is_empty() {
            return Err(IoError::in_file(
                path,
                format!("{}: needs at least one row", key("props")),
            ));
        }
        let mut rows = Vec::with_capacity(t.props.len());
        for r in &t.props {
            let temp_c = at(&r.temp_C, &key("props.temp_C"), true, "must be finite")?;
            rows.push((
                lines.line(r.temp_C.span().start),
                PropertyRow {
                    temp_k: temp_c + ZERO_CELSIUS_K,
                    density: pos(&r.density_kg_m3, &key("props.density_kg_m3"))?,
                    conductivity: pos(&r.conductivity_W_mK, &key("props.conductivity_W_mK"))?,
                    specific_heat: pos(&r.specific_heat_J_kgK, &key("props.specific_heat_J_kgK"))?,
                    youngs_modulus: pos(&r.youngs_modulus_Pa, &key("props.youngs_modulus_Pa"))?,
                },
            ));
        }
        rows.sort_by(|a, b| a.1.temp_k.total_cmp(&b.1.temp_k));
        if let Some(w) = rows.windows(2).find(|w| w[0].1.temp_k == w[1].1.temp_k) {
            return Err(IoError::at_line(
                path,
                w[1].0,
                format!(
                    "{}: two rows at {} °C",
                    key("props"),
                    w[1].1.temp_k - ZERO_CELSIUS_K
                ),
            ));
        }
        let table: Vec<PropertyRow> = rows.iter().map(|r| r.1).collect();
        let compound = Compound::new(&name, nu, &table).ok_or_else(|| {
            IoError::in_file(path, format!("{}: cannot build the spline", key("props")))
        })?;
        let roughness = match &t.roughness {
            None => RoughnessDefaults::default(),
            Some(r) => RoughnessDefaults {
                gradz: r
                    .gradz
                    .as_ref()
                    .map(|v| pos(v, &key("roughness.gradz")))
                    .transpose()?,
                l: r.l_m
                    .as_ref()
                    .map(|v| pos(v, &key("roughness.l_m")))
                    .transpose()?,
                f: r.f
                    .as_ref()
                    .map(|v| pos(v, &key("roughness.f")))
                    .transpose()?,
                d: r.d_m
                    .as_ref()
                    .map(|v| pos(v, &key("roughness.d_m")))
                    .transpose()?,
            },
        };
        tires.insert(
            name.clone(),
            TireCompound {
                compound,
                description: t.description.unwrap_or_default(),
                roughness,
            },
        );
    }
    Ok(Compounds { tires })
}
