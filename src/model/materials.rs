//! Rubber, ice and water properties (docs/model.md §1).
//!
//! References: Mousavi & Sandu (2020) Table 1 (rubber B, C, G at −1 °C) and §4.1
//! (ice and water at −1 °C). Ice density is not in the paper; 917 kg/m³ is the usual
//! value near 0 °C (docs/model.md §1). All values SI.

use super::spline::{NaturalSpline, Range};
use super::{positive, ModelError};

/// Tread rubber at one temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rubber {
    /// ρ_r, kg/m³
    pub density: f64,
    /// k_r, W/(m·K)
    pub conductivity: f64,
    /// c_r, J/(kg·K)
    pub specific_heat: f64,
    /// E, Pa
    pub youngs_modulus: f64,
    /// ν, –
    pub poisson: f64,
}

impl Rubber {
    /// Tread effusivity e_r = √(k_r ρ_r c_r), W·s^½/(m²·K) (docs/model.md §3).
    pub fn effusivity(&self) -> f64 {
        (self.conductivity * self.density * self.specific_heat).sqrt()
    }

    /// Plane-strain modulus E* = E / (1 − ν²) used by Eq. 12.
    pub fn reduced_modulus(&self) -> f64 {
        self.youngs_modulus / (1.0 - self.poisson * self.poisson)
    }

    /// Checks every property is finite and in its physical range.
    pub fn validate(&self) -> Result<(), ModelError> {
        positive("density_kg_m3", self.density)?;
        positive("conductivity_W_mK", self.conductivity)?;
        positive("specific_heat_J_kgK", self.specific_heat)?;
        positive("youngs_modulus_Pa", self.youngs_modulus)?;
        if !(self.poisson.is_finite() && self.poisson >= 0.0 && self.poisson < 1.0) {
            return Err(ModelError::invalid("nu", self.poisson, "must be in [0, 1)"));
        }
        Ok(())
    }
}

/// Ice and water (docs/model.md §1; paper §4.1 at −1 °C).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IceWater {
    /// ρ_i, kg/m³
    pub density: f64,
    /// λ, W/(m·K)
    pub conductivity: f64,
    /// C, J/(kg·K)
    pub specific_heat: f64,
    /// L, J/kg
    pub latent_heat: f64,
    /// η of the melt water, Pa·s
    pub viscosity: f64,
    /// T_m, K
    pub melting_point_k: f64,
}

/// 0 °C in kelvin (the one definition is in [`crate::units`]).
pub use crate::units::ZERO_CELSIUS_K;

impl Default for IceWater {
    /// The paper's values at −1 °C (§4.1), ice density 917 kg/m³, T_m = 0 °C.
    fn default() -> Self {
        IceWater {
            density: 917.0,
            conductivity: 2.22,
            specific_heat: 2027.0,
            latent_heat: 333.0e3,
            viscosity: 1.787e-3,
            melting_point_k: ZERO_CELSIUS_K,
        }
    }
}

impl IceWater {
    /// Ice effusivity e_ice = √(λ ρ_i C), W·s^½/(m²·K) (docs/model.md §10).
    pub fn effusivity(&self) -> f64 {
        (self.conductivity * self.density * self.specific_heat).sqrt()
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        positive("ice_density", self.density)?;
        positive("ice_conductivity", self.conductivity)?;
        positive("ice_specific_heat", self.specific_heat)?;
        positive("latent_heat", self.latent_heat)?;
        positive("water_viscosity", self.viscosity)?;
        positive("melting_point", self.melting_point_k)?;
        Ok(())
    }
}

/// A tread compound: rubber properties as functions of temperature.
#[derive(Debug, Clone, PartialEq)]
pub struct Compound {
    pub name: String,
    pub poisson: f64,
    density: NaturalSpline,
    conductivity: NaturalSpline,
    specific_heat: NaturalSpline,
    youngs_modulus: NaturalSpline,
    /// The table's temperature range, K.
    pub temp_range_k: (f64, f64),
}

/// One row of a compound's property table, SI, temperature in K.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PropertyRow {
    pub temp_k: f64,
    pub density: f64,
    pub conductivity: f64,
    pub specific_heat: f64,
    pub youngs_modulus: f64,
}

impl Compound {
    /// Builds the compound from rows sorted by strictly increasing temperature.
    /// The loader reports unsorted or duplicate rows with their file and line first;
    /// this returns `None` for them as a last guard.
    pub fn new(name: &str, poisson: f64, rows: &[PropertyRow]) -> Option<Self> {
        let t: Vec<f64> = rows.iter().map(|r| r.temp_k).collect();
        let col = |f: fn(&PropertyRow) -> f64| rows.iter().map(f).collect::<Vec<_>>();
        Some(Compound {
            name: name.to_string(),
            poisson,
            density: NaturalSpline::new(t.clone(), col(|r| r.density))?,
            conductivity: NaturalSpline::new(t.clone(), col(|r| r.conductivity))?,
            specific_heat: NaturalSpline::new(t.clone(), col(|r| r.specific_heat))?,
            youngs_modulus: NaturalSpline::new(t.clone(), col(|r| r.youngs_modulus))?,
            temp_range_k: (*t.first()?, *t.last()?),
        })
    }

    /// The rubber at tread temperature `temp_k`, and a warning when the temperature
    /// lies outside the table (the end values are used then, docs/model.md §1).
    pub fn at(&self, temp_k: f64) -> (Rubber, Option<String>) {
        let (density, r) = self.density.eval(temp_k);
        let rubber = Rubber {
            density,
            conductivity: self.conductivity.eval(temp_k).0,
            specific_heat: self.specific_heat.eval(temp_k).0,
            youngs_modulus: self.youngs_modulus.eval(temp_k).0,
            poisson: self.poisson,
        };
        let (lo, hi) = self.temp_range_k;
        // One row means constant properties by declaration: no warning then.
        let warning = match r {
            Range::Inside => None,
            _ if lo == hi => None,
            _ => Some(format!(
                "tire {}: tread temperature {:.2} °C is outside its property table \
                 [{:.2}, {:.2}] °C; the end values are used",
                self.name,
                temp_k - ZERO_CELSIUS_K,
                lo - ZERO_CELSIUS_K,
                hi - ZERO_CELSIUS_K
            )),
        };
        (rubber, warning)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t_c: f64, e: f64) -> PropertyRow {
        PropertyRow {
            temp_k: t_c + ZERO_CELSIUS_K,
            density: 1103.0,
            conductivity: 0.3,
            specific_heat: 1871.0,
            youngs_modulus: e,
        }
    }

    #[test]
    fn effusivity_of_table1_tire_b() {
        // √(0.3 · 1103 · 1871) = √619 113.9 = 786.838… (Table 1, tire B).
        let (r, w) = Compound::new("B", 0.5, &[row(-1.0, 3.3783e6)])
            .unwrap()
            .at(270.0);
        assert!(w.is_none(), "one row means constant properties, no warning");
        assert!((r.effusivity() - 786.8379).abs() < 1e-3);
        // E* = E/(1 − ν²) = 3.3783e6 / 0.75
        assert!((r.reduced_modulus() - 4.5044e6).abs() < 1.0);
    }

    #[test]
    fn two_rows_interpolate_linearly_and_clamp_with_warning() {
        let c = Compound::new("X", 0.5, &[row(-10.0, 8e6), row(0.0, 4e6)]).unwrap();
        let (r, w) = c.at(-5.0 + ZERO_CELSIUS_K);
        assert!((r.youngs_modulus - 6e6).abs() < 1e-6);
        assert!(w.is_none());
        let (r, w) = c.at(5.0 + ZERO_CELSIUS_K);
        assert_eq!(r.youngs_modulus, 4e6);
        assert!(w.unwrap().contains("outside its property table"));
    }
}
