//! Temperature rise of the tread (Jaeger, Eqs. 1–2) and the wet/dry split
//! (Eqs. 27–28), as docs/model.md §3–4 reads them.
//!
//! References: Jaeger (1942); Mousavi & Sandu (2020) Eqs. 1–2, 27–28.
//!
//! Assumptions: Eq. 1's diffusion length √(α t) is far below the 8.4 mm sensel, so
//! integrating the point source over a cell gives a plane source on a semi-infinite
//! tread; integrating over the time a tread element dwells in each upstream cell
//! gives, exactly for piecewise-constant flux,
//!
//! ```text
//! e_r   = √(k_r ρ_r c_r)
//! q_k   = β μ_s p_k v_s                 (0 in gaps)
//! τ     = Δx / V_t,  V_t = V (1 + s)
//! ΔT_i  = 2/(e_r √π) Σ_{k=i0..i} q_k [√(t_c(i) − t_s(k)) − √(max(t_c(i) − t_e(k), 0))]
//!       = 2 β μ_s v_s √τ /(e_r √π) · S_i,   S_i = Σ_k p_k w(i − k)
//! ```
//!
//! S_i depends on the map alone and is cached in [`ContactPatch`]. Lateral
//! conduction is left out. Known difference from the paper: it uses Eq. 1 without
//! saying how the source is integrated; this is the integration docs/model.md fixes.

use super::contact::ContactPatch;

/// The heat source of one evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatSource {
    /// μ_s, –
    pub mu_s: f64,
    /// β, –
    pub beta: f64,
    /// v_s, m/s
    pub v_s: f64,
    /// V_t, m/s (must be > 0)
    pub v_t: f64,
    /// e_r, W s^½ /(m² K)
    pub effusivity: f64,
}

impl HeatSource {
    /// ΔT_i / (v_s S_i), K·s/(m·Pa): the rise per unit sliding speed and unit
    /// weighted pressure, 2 β μ_s √(Δx/V_t) /(e_r √π).
    pub fn rise_per_unit_slide(&self, dx: f64) -> f64 {
        2.0 * self.beta * self.mu_s * (dx / self.v_t).sqrt()
            / (self.effusivity * std::f64::consts::PI.sqrt())
    }
}

/// The temperature field over a patch and what the later stages need from it.
#[derive(Debug, Clone, PartialEq)]
pub struct ThermalField {
    /// ΔT_i at each contact cell's centre, K (same order as `patch.cells`)
    pub dt: Vec<f64>,
    /// Indices (into `patch.cells`) of the wet cells: T_ice + ΔT_i ≥ T_m
    pub wet: Vec<usize>,
    /// Mean ΔT over wet cells, K (None without wet cells)
    pub wet_mean_dt: Option<f64>,
    /// Mean ΔT over dry cells, K (None without dry cells)
    pub dry_mean_dt: Option<f64>,
    /// Mean ΔT/v_s over dry cells, K·s/m: finite as v_s → 0 (docs/model.md §6)
    pub dry_mean_dt_per_vs: Option<f64>,
    /// Mean pressure over dry cells, Pa
    pub dry_mean_p: Option<f64>,
    /// Mean ΔT over all contact cells, K (what a thermocouple reading compares to)
    pub mean_dt: f64,
}

impl ThermalField {
    pub fn n_dry(&self) -> usize {
        self.dt.len() - self.wet.len()
    }
}

/// ΔT per cell (docs/model.md §3) and the wet/dry split at ΔT_m = T_m − T_ice (§4).
pub fn thermal_field(patch: &ContactPatch, heat: &HeatSource, dt_melt: f64) -> ThermalField {
    let per_unit = heat.rise_per_unit_slide(patch.dx);
    let k = per_unit * heat.v_s;
    let n = patch.cells.len();
    let mut dt = Vec::with_capacity(n);
    let mut wet = Vec::with_capacity(n);
    let (mut sum_wet, mut sum_dry, mut sum_dry_s, mut sum_dry_p) = (0.0, 0.0, 0.0, 0.0);
    for (idx, cell) in patch.cells.iter().enumerate() {
        let rise = k * cell.jaeger_sum;
        dt.push(rise);
        if rise >= dt_melt {
            wet.push(idx);
            sum_wet += rise;
        } else {
            sum_dry += rise;
            sum_dry_s += cell.jaeger_sum;
            sum_dry_p += cell.pressure;
        }
    }
    // Kept with every cached thermal stage: no room for cells that stayed dry.
    wet.shrink_to_fit();
    let n_wet = wet.len();
    let n_dry = n - n_wet;
    let mean = |s: f64, m: usize| (m > 0).then(|| s / m as f64);
    ThermalField {
        mean_dt: (sum_wet + sum_dry) / n as f64,
        wet_mean_dt: mean(sum_wet, n_wet),
        dry_mean_dt: mean(sum_dry, n_dry),
        dry_mean_dt_per_vs: mean(sum_dry_s * per_unit, n_dry),
        dry_mean_p: mean(sum_dry_p, n_dry),
        dt,
        wet,
    }
}
