//! The named model inputs: the registry that experiments, the calibration and the
//! sensitivity analysis all refer to (docs/model.md §1, docs/formats.md "General rules").
//!
//! A model input keeps its bare symbol everywhere it is a parameter (`f`, `d`,
//! `gradz`, `l`, `mu_s`, `beta`, `nu`), in SI units. Rubber properties taken from
//! the compound table may be overridden by name too (`E`, `c_p`, `rho_r`, `k_r`),
//! which is what a sensitivity study on E and c_p needs. The brush observation's
//! tread shear stiffness `k_t` and rolling-resistance coefficient `f_rr` are inputs
//! like the others (docs/model.md §10).

use super::materials::{IceWater, Rubber, ZERO_CELSIUS_K};
use super::variant::{effusivity_partition, HeatPartition, Variant};
use super::{finite, positive, ModelError};

/// Every scalar input of one forward evaluation except the map and the operation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelParams {
    /// Tread rubber at the tread temperature (from the compound's spline).
    pub rubber: Rubber,
    pub ice: IceWater,
    /// Quasi-liquid-layer factor f of Eq. 17, –
    pub f: f64,
    /// Penetration depth d of Eqs. 24–25, m
    pub d: f64,
    /// rms gradient ∇z, –
    pub gradz: f64,
    /// roughness length l, m
    pub l: f64,
    /// μ_s, the static friction used as heat-source coefficient, –
    pub mu_s: f64,
    /// β, the fraction of frictional heat entering the tread, – (used when
    /// `variant.beta` is [`HeatPartition::Number`]; see [`ModelParams::heat_partition`])
    pub beta: f64,
    /// k_t, the tread's shear stiffness per unit area and length, N/m³ (brush
    /// observation)
    pub k_t: f64,
    /// f_rr, the rolling-resistance coefficient of free-rolling tests, – (brush
    /// observation)
    pub f_rr: f64,
    /// The model variant: observation, heat partition, Eq. 27 weighting
    pub variant: Variant,
}

/// The model's defaults for inputs that have one (docs/model.md §1).
pub mod defaults {
    pub const GRADZ: f64 = 0.35;
    pub const L_M: f64 = 6.5e-6;
    pub const MU_S: f64 = 0.1;
    pub const BETA: f64 = 1.0;
    pub const NU: f64 = 0.5;
    /// k_t, N/m³: a slip stiffness near 80 kN per unit slip on the bench patch (a
    /// stated default, not a measured value)
    pub const K_T: f64 = crate::model::brush::K_T_DEFAULT;
    /// f_rr (a stated default)
    pub const F_RR: f64 = crate::model::brush::F_RR_DEFAULT;
}

impl ModelParams {
    /// Checks every input is finite and inside the model's domain.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.rubber.validate()?;
        self.ice.validate()?;
        positive("f", self.f)?;
        positive("d", self.d)?;
        positive("gradz", self.gradz)?;
        positive("l", self.l)?;
        if finite("mu_s", self.mu_s)? < 0.0 {
            return Err(ModelError::invalid("mu_s", self.mu_s, "must be ≥ 0"));
        }
        if !(finite("beta", self.beta)? >= 0.0 && self.beta <= 1.0) {
            return Err(ModelError::invalid("beta", self.beta, "must be in [0, 1]"));
        }
        positive("k_t", self.k_t)?;
        if !(finite("f_rr", self.f_rr)? >= 0.0 && self.f_rr <= 1.0) {
            return Err(ModelError::invalid("f_rr", self.f_rr, "must be in [0, 1]"));
        }
        Ok(())
    }

    /// β as the heat source uses it: the input `beta`, or e_r/(e_r + e_ice) under
    /// `beta = "effusivity"` (docs/model.md §10).
    pub fn heat_partition(&self) -> f64 {
        match self.variant.beta {
            HeatPartition::Number => self.beta,
            HeatPartition::Effusivity => effusivity_partition(&self.rubber, &self.ice),
        }
    }
}

/// A named scalar input (the registry).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Param {
    F,
    D,
    Gradz,
    L,
    MuS,
    Beta,
    Nu,
    YoungsModulus,
    SpecificHeat,
    Density,
    Conductivity,
    /// Tread shear stiffness of the brush observation
    KT,
    /// Rolling-resistance coefficient of the brush observation
    FRr,
}

/// Which cached stage of the pipeline an input invalidates (the table in `src/model/pipeline.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    /// Temperature field and wet mask: everything downstream is recomputed.
    Thermal,
    /// Film and viscous friction per wet cell, and the dry friction.
    Friction,
    /// The observation of the rig's force from the friction (brush: k_t, f_rr).
    Observation,
}

impl Param {
    pub const ALL: [Param; 13] = [
        Param::F,
        Param::D,
        Param::Gradz,
        Param::L,
        Param::MuS,
        Param::Beta,
        Param::Nu,
        Param::YoungsModulus,
        Param::SpecificHeat,
        Param::Density,
        Param::Conductivity,
        Param::KT,
        Param::FRr,
    ];

    /// The name users write in experiment files, `fit.json` and flags.
    pub fn name(self) -> &'static str {
        match self {
            Param::F => "f",
            Param::D => "d",
            Param::Gradz => "gradz",
            Param::L => "l",
            Param::MuS => "mu_s",
            Param::Beta => "beta",
            Param::Nu => "nu",
            Param::YoungsModulus => "E",
            Param::SpecificHeat => "c_p",
            Param::Density => "rho_r",
            Param::Conductivity => "k_r",
            Param::KT => "k_t",
            Param::FRr => "f_rr",
        }
    }

    pub fn from_name(name: &str) -> Option<Param> {
        Param::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The SI unit, for reports.
    pub fn unit(self) -> &'static str {
        match self {
            Param::D | Param::L => "m",
            Param::YoungsModulus => "Pa",
            Param::SpecificHeat => "J/(kg K)",
            Param::Density => "kg/m3",
            Param::Conductivity => "W/(m K)",
            Param::KT => "N/m3",
            _ => "-",
        }
    }

    /// Scale-type inputs (positive, spanning decades) are fitted and sampled in log
    /// space; the others (fractions, ratios) linearly.
    pub fn is_scale(self) -> bool {
        !matches!(self, Param::MuS | Param::Beta | Param::Nu | Param::FRr)
    }

    /// The coordinate this input is fitted and sampled in.
    pub fn transform(self) -> Transform {
        if self.is_scale() {
            Transform::Log
        } else {
            Transform::Linear
        }
    }

    /// A property of the tread rubber (taken from the compound's spline unless
    /// overridden), rather than of the ice, the roughness or the heat source.
    pub fn is_rubber(self) -> bool {
        matches!(
            self,
            Param::Nu
                | Param::YoungsModulus
                | Param::SpecificHeat
                | Param::Density
                | Param::Conductivity
        )
    }

    /// The first stage this input enters.
    pub fn stage(self) -> Stage {
        match self {
            Param::MuS
            | Param::Beta
            | Param::SpecificHeat
            | Param::Density
            | Param::Conductivity => Stage::Thermal,
            Param::KT | Param::FRr => Stage::Observation,
            _ => Stage::Friction,
        }
    }

    pub fn get(self, p: &ModelParams) -> f64 {
        match self {
            Param::F => p.f,
            Param::D => p.d,
            Param::Gradz => p.gradz,
            Param::L => p.l,
            Param::MuS => p.mu_s,
            Param::Beta => p.beta,
            Param::Nu => p.rubber.poisson,
            Param::YoungsModulus => p.rubber.youngs_modulus,
            Param::SpecificHeat => p.rubber.specific_heat,
            Param::Density => p.rubber.density,
            Param::Conductivity => p.rubber.conductivity,
            Param::KT => p.k_t,
            Param::FRr => p.f_rr,
        }
    }

    pub fn set(self, p: &mut ModelParams, v: f64) {
        match self {
            Param::F => p.f = v,
            Param::D => p.d = v,
            Param::Gradz => p.gradz = v,
            Param::L => p.l = v,
            Param::MuS => p.mu_s = v,
            Param::Beta => p.beta = v,
            Param::Nu => p.rubber.poisson = v,
            Param::YoungsModulus => p.rubber.youngs_modulus = v,
            Param::SpecificHeat => p.rubber.specific_heat = v,
            Param::Density => p.rubber.density = v,
            Param::Conductivity => p.rubber.conductivity = v,
            Param::KT => p.k_t = v,
            Param::FRr => p.f_rr = v,
        }
    }
}

/// How an input maps to the coordinate a solver or a sampler moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transform {
    /// z = ln θ (scale-type inputs)
    Log,
    /// z = θ
    Linear,
}

impl Transform {
    pub fn to_internal(self, theta: f64) -> f64 {
        match self {
            Transform::Log => theta.ln(),
            Transform::Linear => theta,
        }
    }
    pub fn to_param(self, z: f64) -> f64 {
        match self {
            Transform::Log => z.exp(),
            Transform::Linear => z,
        }
    }
    /// dθ/dz at z: θ for z = ln θ, 1 for z = θ.
    pub fn dparam_dz(self, z: f64) -> f64 {
        match self {
            Transform::Log => z.exp(),
            Transform::Linear => 1.0,
        }
    }
}

/// The operating point of one test (docs/model.md §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Operation {
    /// Carriage speed V, m/s
    pub speed: f64,
    /// Signed slip ratio s (Eq. 30): traction > 0, braking < 0
    pub slip: f64,
    /// Ice temperature, K
    pub ice_temp_k: f64,
}

/// Speeds derived from the operation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Sliding speed v_s = |s| V, m/s
    pub v_s: f64,
    /// Tread speed through the patch V_t = V (1 + s), m/s (Eq. 30's R_e ω)
    pub v_t: f64,
    /// ΔT_m = T_m − T_ice, K
    pub dt_melt: f64,
}

impl Operation {
    pub fn from_celsius(speed_mps: f64, slip: f64, ice_temp_c: f64) -> Self {
        Operation {
            speed: speed_mps,
            slip,
            ice_temp_k: ice_temp_c + ZERO_CELSIUS_K,
        }
    }

    /// Validates the operation against the ice and returns its kinematics.
    pub fn kinematics(&self, ice: &IceWater) -> Result<Kinematics, ModelError> {
        positive("speed", self.speed)?;
        let s = finite("slip", self.slip)?;
        if s <= -1.0 {
            return Err(ModelError::invalid(
                "slip",
                s,
                "slip ≤ −1 is a locked or reversed wheel, outside this model",
            ));
        }
        if s > 1.0 {
            return Err(ModelError::invalid(
                "slip",
                s,
                "slip > 1 is outside this model",
            ));
        }
        let dt_melt = ice.melting_point_k - finite("ice_temp", self.ice_temp_k)?;
        if dt_melt <= 0.0 {
            return Err(ModelError::invalid(
                "ice_temp_C",
                self.ice_temp_k - ZERO_CELSIUS_K,
                "ice at or above its melting point: the film model needs T_m − T_ice > 0",
            ));
        }
        if dt_melt >= 41.0 {
            return Err(ModelError::invalid(
                "ice_temp_C",
                self.ice_temp_k - ZERO_CELSIUS_K,
                "T_m − T_ice ≥ 41 K, where Eq. 18 gives no positive quasi-liquid layer",
            ));
        }
        Ok(Kinematics {
            v_s: s.abs() * self.speed,
            v_t: self.speed * (1.0 + s),
            dt_melt,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for p in Param::ALL {
            assert_eq!(Param::from_name(p.name()), Some(p));
        }
        assert_eq!(Param::from_name("F"), None);
    }

    #[test]
    fn kinematics_follow_eq30() {
        let ice = IceWater::default();
        let k = Operation::from_celsius(0.06, -0.1, -1.0)
            .kinematics(&ice)
            .unwrap();
        assert!((k.v_s - 0.006).abs() < 1e-15);
        assert!((k.v_t - 0.054).abs() < 1e-15);
        assert!((k.dt_melt - 1.0).abs() < 1e-12);
        assert!(Operation::from_celsius(0.06, -1.0, -1.0)
            .kinematics(&ice)
            .is_err());
        assert!(Operation::from_celsius(0.06, 0.1, 0.0)
            .kinematics(&ice)
            .is_err());
        assert!(Operation::from_celsius(0.06, 0.1, -41.0)
            .kinematics(&ice)
            .is_err());
    }
}
