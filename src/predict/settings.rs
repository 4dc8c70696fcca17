//! What a prediction sweeps and holds, each setting parsed by its own type with an
//! error naming the flag: `--sweep VAR=LO:HI:N` ([`Sweep`]), `--band delta|posterior`
//! ([`BandMethod`]). Values are SI inside (slip a ratio, speed m/s, load N, ice
//! temperature K); the flags take the campaign's units (slip ratio, m/s, N, °C).

use std::fmt;
use std::str::FromStr;

/// The condition a prediction sweeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variable {
    /// Slip ratio s (Eq. 30: braking < 0 < traction)
    Slip,
    /// Carriage speed V, m/s
    Speed,
    /// Normal load F_z, N
    Load,
    /// Ice temperature, K inside (°C on the command line and in the tables)
    IceTemp,
}

impl Variable {
    pub const ALL: [Variable; 4] = [
        Variable::Slip,
        Variable::Speed,
        Variable::Load,
        Variable::IceTemp,
    ];

    /// The name `--sweep` takes.
    pub fn name(self) -> &'static str {
        match self {
            Variable::Slip => "slip",
            Variable::Speed => "speed",
            Variable::Load => "load",
            Variable::IceTemp => "ice-temp",
        }
    }

    /// The unit of the command line's value.
    pub fn flag_unit(self) -> &'static str {
        match self {
            Variable::Slip => "ratio",
            Variable::Speed => "m/s",
            Variable::Load => "N",
            Variable::IceTemp => "°C",
        }
    }

    fn from_name(s: &str) -> Option<Variable> {
        match s.trim().to_ascii_lowercase().replace('_', "-").as_str() {
            "slip" | "s" => Some(Variable::Slip),
            "speed" | "v" => Some(Variable::Speed),
            "load" | "fz" => Some(Variable::Load),
            "ice-temp" | "ice" | "ice-temperature" => Some(Variable::IceTemp),
            _ => None,
        }
    }

    /// A command-line value (the flag's unit) in SI.
    pub fn to_si(self, v: f64) -> f64 {
        match self {
            Variable::IceTemp => crate::units::from_celsius(v),
            _ => v,
        }
    }

    /// An SI value in the flag's unit.
    pub fn from_si(self, v: f64) -> f64 {
        match self {
            Variable::IceTemp => crate::units::to_celsius(v),
            _ => v,
        }
    }

    /// Why an SI value is outside what the model takes (None: inside).
    pub fn out_of_domain(self, v: f64) -> Option<&'static str> {
        use crate::io::checks::plausibility::{ICE_TEMP_DOMAIN_C, MAX_SPEED_MPS};
        match self {
            Variable::Slip if !(v > -1.0 && v < 1.0) => Some("a slip ratio lies in (−1, 1)"),
            // the domains tests.csv and `atiim simulate` take (io::checks::plausibility)
            Variable::Speed if !(v > 0.0 && v <= MAX_SPEED_MPS) => {
                Some("a speed is > 0 and at most 100 m/s (360 km/h), as tests.csv takes it")
            }
            Variable::Load if !crate::io::checks::plausibility::load_in_domain(v) => Some(
                "a load is > 0 and at most 1e6 N (1000 kN, beyond any tire), as tests.csv takes it",
            ),
            Variable::IceTemp
                if !(v > ICE_TEMP_DOMAIN_C.0 + crate::units::ZERO_CELSIUS_K
                    && v < ICE_TEMP_DOMAIN_C.1 + crate::units::ZERO_CELSIUS_K) =>
            {
                Some("the model takes ice below 0 °C and above −41 °C (Eq. 18), as tests.csv does")
            }
            _ => None,
        }
    }
}

impl fmt::Display for Variable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A grid of one condition: n values from lo to hi, ends included, SI.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sweep {
    pub variable: Variable,
    pub lo: f64,
    pub hi: f64,
    pub n: usize,
}

/// Most grid points a sweep takes (each is a model evaluation per band column).
pub const MAX_POINTS: usize = 10_000;

impl Default for Sweep {
    /// slip = −0.3:0.3:121 (every half percent, 0 included).
    fn default() -> Self {
        Sweep {
            variable: Variable::Slip,
            lo: -0.3,
            hi: 0.3,
            n: 121,
        }
    }
}

impl Sweep {
    /// The grid, SI.
    pub fn values(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| self.lo + (self.hi - self.lo) * i as f64 / (self.n - 1) as f64)
            .collect()
    }
}

impl fmt::Display for Sweep {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.variable;
        // (rounded to 1e-9: −20 °C comes back from kelvins as −20.000000000000028)
        let r = |x: f64| (v.from_si(x) * 1e9).round() / 1e9;
        write!(f, "{v}={}:{}:{}", r(self.lo), r(self.hi), self.n)
    }
}

impl FromStr for Sweep {
    type Err = String;
    /// `VAR=LO:HI:N` in the flag's units; the error names `--sweep` and what is wrong.
    fn from_str(s: &str) -> Result<Sweep, String> {
        let bad = |why: String| format!("--sweep {s}: {why}");
        let known = || {
            Variable::ALL
                .iter()
                .map(|v| format!("{} ({})", v.name(), v.flag_unit()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let (name, range) = s.split_once('=').ok_or_else(|| {
            bad(format!(
                "expected VAR=LO:HI:N, e.g. slip=-0.3:0.3:121 (VAR: {})",
                known()
            ))
        })?;
        let variable = Variable::from_name(name).ok_or_else(|| {
            bad(format!(
                "unknown variable `{}` (known: {})",
                name.trim(),
                known()
            ))
        })?;
        let parts: Vec<&str> = range.split(':').collect();
        let [lo, hi, n] = parts.as_slice() else {
            return Err(bad("expected LO:HI:N after the `=`".into()));
        };
        let num = |t: &str, what: &str| -> Result<f64, String> {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("{what} `{}` is not a finite number", t.trim())))
        };
        let (lo, hi) = (num(lo, "LO")?, num(hi, "HI")?);
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad(format!("N `{}` is not a whole number", n.trim())))?;
        if !(2..=MAX_POINTS).contains(&n) {
            return Err(bad(format!(
                "N = {n}: a sweep has 2 to {MAX_POINTS} points"
            )));
        }
        if lo >= hi {
            return Err(bad(format!("LO = {lo} is not below HI = {hi}")));
        }
        let (lo_si, hi_si) = (variable.to_si(lo), variable.to_si(hi));
        for (what, v, si) in [("LO", lo, lo_si), ("HI", hi, hi_si)] {
            if let Some(why) = variable.out_of_domain(si) {
                return Err(bad(format!("{what} = {v} {}: {why}", variable.flag_unit())));
            }
        }
        Ok(Sweep {
            variable,
            lo: lo_si,
            hi: hi_si,
            n,
        })
    }
}

/// Where the 95 % band comes from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BandMethod {
    /// The fit's covariance, by the delta method (J Σ Jᵀ, ±1.96 σ)
    #[default]
    Delta,
    /// The 2.5 % and 97.5 % quantiles of the prediction over posterior draws
    Posterior,
}

impl BandMethod {
    pub fn name(self) -> &'static str {
        match self {
            BandMethod::Delta => "delta",
            BandMethod::Posterior => "posterior",
        }
    }
    /// In a sentence, for the page and the command line.
    pub fn sentence(self) -> &'static str {
        match self {
            BandMethod::Delta => {
                "delta method: the fit's covariance Σ of the free inputs (fitted coordinates), J Σ Jᵀ with J the prediction's central-difference Jacobian, ±1.96 σ"
            }
            BandMethod::Posterior => {
                "posterior draws: the 2.5 % and 97.5 % quantiles of the prediction over draws of the posterior ensemble (after burn-in)"
            }
        }
    }
}

impl FromStr for BandMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<BandMethod, String> {
        match s.trim() {
            "delta" => Ok(BandMethod::Delta),
            "posterior" => Ok(BandMethod::Posterior),
            other => Err(format!(
                "--band {other}: unknown band method (known: delta, posterior)"
            )),
        }
    }
}

/// Conditions a prediction holds instead of the tire's typical ones (SI; None: the
/// typical value).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HeldOverrides {
    pub slip: Option<f64>,
    pub speed: Option<f64>,
    pub load: Option<f64>,
    pub ice_temp_k: Option<f64>,
}

/// Everything a prediction is asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictSettings {
    pub sweep: Sweep,
    pub held: HeldOverrides,
    /// Tires to predict (empty: every fitted tire)
    pub tires: Vec<String>,
    pub band: BandMethod,
}

impl Default for PredictSettings {
    fn default() -> Self {
        PredictSettings {
            sweep: Sweep::default(),
            held: HeldOverrides::default(),
            tires: Vec::new(),
            band: BandMethod::Delta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweeps_parse_and_refuse_with_the_flag_named() {
        let s: Sweep = "slip=-0.3:0.3:121".parse().unwrap();
        assert_eq!(s, Sweep::default());
        assert_eq!(s.values()[60], 0.0);
        let t: Sweep = "ice-temp=-20:-1:20".parse().unwrap();
        assert!((t.lo - 253.15).abs() < 1e-12);
        for bad in [
            "slip=0.3:-0.3:0",
            "slip=0.3:-0.3:5",
            "grip=0:1:3",
            "slip",
            "slip=0:0.1",
            "slip=-1.5:0:3",
            "speed=0:1:3",
            "slip=a:1:3",
        ] {
            let e = bad.parse::<Sweep>().unwrap_err();
            assert!(e.starts_with("--sweep "), "{e}");
        }
    }
}
