//! A synthetic tire contact patch on a Tekscan grid.
//!
//! The model, chosen to match what the paper reports rather than derived from tire
//! mechanics:
//!
//! - Area: A = F_z /(k_c p_infl) with k_c = 1.06, the ratio of mean contact pressure
//!   to inflation pressure implied by Table 2 (patch areas 0.0257–0.0269 m² at 4 kN,
//!   144.8 kPa: 4000/(0.0263 · 144 800) ≈ 1.05–1.07).
//! - Outline: a super-ellipse |x/a|⁴ + |y/b|⁴ ≤ 1 (area 3.708 a b) with length/width
//!   a/b = 0.85; a cell is in contact when its centre lies inside.
//! - Pressure along rolling (ξ = x/a, −1 at the leading edge) and across (η = y/b):
//!   p ∝ (1 − |ξ|⁴)^½ (1 − α ξ)(1 + 0.15 η²), with the leading-edge bias
//!   α = 0.15 + 1.5 |s|: higher at the leading edge and more so with slip (the
//!   paper's Figs. 8–9), a little higher at the shoulders.
//! - The map is scaled so that Σ p A_c = F_z exactly, then sensor effects are added:
//!   multiplicative Gaussian noise (σ_rel), a noise threshold below which a sensel is
//!   blank, and saturation.

use crate::model::contact::PressureMap;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The Tekscan 3150 grid as we understand it: 44 rows × 52 columns at 8.4 mm.
pub const TEKSCAN_3150: (usize, usize, f64) = (44, 52, 8.4e-3);

/// Mean contact pressure over inflation pressure (Table 2, see the module docs).
pub const CONTACT_PRESSURE_RATIO: f64 = 1.06;
/// Patch length over width.
pub const ASPECT: f64 = 0.85;

/// What a synthetic patch is made from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchSpec {
    /// F_z, N
    pub load: f64,
    /// Inflation pressure, Pa
    pub inflation: f64,
    /// Signed slip ratio
    pub slip: f64,
    /// Grid (rows, cols, spacing m)
    pub grid: (usize, usize, f64),
    /// Relative sensor noise σ (0 for none)
    pub noise_rel: f64,
    /// Noise threshold, Pa: sensels at or below read blank
    pub threshold: f64,
    /// Saturation pressure, Pa
    pub saturation: f64,
    pub seed: u64,
}

impl PatchSpec {
    /// A noise-free patch on the 3150 grid.
    pub fn clean(load: f64, inflation: f64, slip: f64) -> Self {
        PatchSpec {
            load,
            inflation,
            slip,
            grid: TEKSCAN_3150,
            noise_rel: 0.0,
            threshold: 0.0,
            saturation: f64::INFINITY,
            seed: 0,
        }
    }

    /// Half-length a and half-width b of the outline, m.
    pub fn half_axes(&self) -> (f64, f64) {
        let area = self.load / (CONTACT_PRESSURE_RATIO * self.inflation);
        // super-ellipse n = 4: A = 4ab Γ(5/4)²/Γ(3/2) = 3.7081 a b, a = ASPECT · b
        let gamma_ratio = 0.906_402_477_055_477_f64.powi(2) / 0.886_226_925_452_758;
        let b = (area / (4.0 * gamma_ratio * ASPECT)).sqrt();
        (ASPECT * b, b)
    }
}

/// Builds the map: leading edge at row 0, patch centred on the grid.
pub fn synthetic_map(spec: &PatchSpec) -> PressureMap {
    let (rows, cols, h) = spec.grid;
    let (a, b) = spec.half_axes();
    let alpha = 0.15 + 1.5 * spec.slip.abs();
    let mut pressure = vec![0.0; rows * cols];
    for i in 0..rows {
        let xi = ((i as f64 + 0.5) - rows as f64 / 2.0) * h / a;
        for j in 0..cols {
            let eta = ((j as f64 + 0.5) - cols as f64 / 2.0) * h / b;
            let s = xi.powi(4) + eta.powi(4);
            if s < 1.0 {
                let longitudinal = (1.0 - xi.powi(4)).max(0.0).sqrt() * (1.0 - alpha * xi);
                pressure[i * cols + j] = longitudinal.max(0.05) * (1.0 + 0.15 * eta * eta);
            }
        }
    }
    let sum: f64 = pressure.iter().sum();
    let k = spec.load / (sum * h * h);
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let normal = Normal::new(0.0, 1.0).expect("unit normal");
    for p in pressure.iter_mut() {
        if *p == 0.0 {
            continue;
        }
        let noisy = *p * k * (1.0 + spec.noise_rel * normal.sample(&mut rng));
        *p = if noisy <= spec.threshold {
            0.0
        } else {
            noisy.min(spec.saturation)
        };
    }
    PressureMap {
        rows,
        cols,
        dx: h,
        dy: h,
        pressure,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clean_patch_carries_the_load_and_the_table2_area() {
        // Σ p A_c = F_z exactly (scaled), and the discretised area is within two
        // cell rows' worth of A = F_z/(1.06 p): Table 2 reports 0.0257–0.0269 m².
        let m = synthetic_map(&PatchSpec::clean(4000.0, 144.8e3, 0.04));
        assert!((m.load() - 4000.0).abs() < 1e-9);
        let n = m.pressure.iter().filter(|p| **p > 0.0).count();
        let area = n as f64 * 8.4e-3 * 8.4e-3;
        assert!((area - 0.02606).abs() < 0.0015, "area {area}");
        // leading-edge bias: the first contact row of the centre column is loaded
        // more than the last.
        let col: Vec<f64> = (0..44).map(|i| m.at(i, 26)).filter(|p| *p > 0.0).collect();
        assert!(col[1] > col[col.len() - 2]);
    }
}
