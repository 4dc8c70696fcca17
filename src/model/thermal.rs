//! Temperature rise of the tread (Jaeger, Eqs. 1–2) and the wet/dry split
//! (Eqs. 27–28), in the two readings of Eq. 1 that docs/model.md §3 and §3b fix.
//!
//! References: Jaeger (1942); Mousavi & Sandu (2020) Eqs. 1–2, 23, 27–28.
//!
//! **Point source (§3b, `thermal = "point-source"`, the default: the paper's own
//! reading).** Eq. 1 as printed: each cell's frictional heat over the time t_j its
//! tread element spends in the patch is one instantaneous point source, and the
//! rise is read at the source point (r = 0):
//!
//! ```text
//! α_r   = k_r / (ρ_r c_r)                                   (Eq. 2)
//! t_j   = n_j Δx / V_t,  V_t = V (1 + s)                    (n_j: contact cells of column j)
//! Q_ij  = β μ_s p_ij v_s ΔA t_j                             (Eq. 23's heat, J)
//! ΔT_ij = Q_ij / (ρ_r c_r (4π α_r t_j)^{3/2})               (Eq. 1 at r = 0)
//!       = β μ_s v_s ΔA √V_t /(ρ_r c_r (4π α_r)^{3/2} √Δx) · p_ij/√n_j
//! ```
//!
//! So ΔT ∝ √(ρ_r c_r)/k_r^{3/2} and ∝ 1/√t_j. Known difference from physics: this is
//! not energy-consistent (a point source stands for a whole 8.4 mm cell, and the rise
//! does not grow along the column); it is kept because it is the system whose numbers
//! the paper's Table 2 reports.
//!
//! **Plane source (§3a, `thermal = "plane-source"`: the physically integrated
//! reading).** Eq. 1's diffusion length √(α t) is far below the 8.4 mm sensel, so
//! integrating the point source over a cell gives a plane source on a semi-infinite
//! tread; integrating over the time a tread element dwells in each upstream cell
//! gives, exactly for piecewise-constant flux,
//!
//! ```text
//! e_r   = √(k_r ρ_r c_r)
//! q_k   = β μ_s p_k v_s                 (0 in gaps)
//! τ     = Δx / V_t
//! ΔT_i  = 2/(e_r √π) Σ_{k=i0..i} q_k [√(t_c(i) − t_s(k)) − √(max(t_c(i) − t_e(k), 0))]
//!       = 2 β μ_s v_s √τ /(e_r √π) · S_i,   S_i = Σ_k p_k w(i − k)
//! ```
//!
//! Under both readings ΔT_i = v_s · K · S_i with a per-map part S_i cached in
//! [`ContactPatch`] (`point_sum` or `jaeger_sum`) and a scalar K of the tread and the
//! kinematics: the thermal stage is one scaling. Lateral conduction is left out.

use super::contact::{Cell, ContactPatch};
use super::variant::ThermalReading;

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
    /// k_r, W/(m K)
    pub conductivity: f64,
    /// ρ_r c_r, J/(m³ K)
    pub heat_capacity: f64,
    /// Which reading of Eq. 1 (docs/model.md §3, §3b)
    pub reading: ThermalReading,
}

impl HeatSource {
    /// K = ΔT_i / (v_s S_i), K·s/(m·Pa): the rise per unit sliding speed and unit
    /// map sum S_i of the reading (`point_sum` or `jaeger_sum`).
    ///
    /// point source: β μ_s ΔA √V_t /(ρ_r c_r (4π α_r)^{3/2} √Δx), α_r = k_r/(ρ_r c_r);
    /// plane source: 2 β μ_s √(Δx/V_t) /(e_r √π), e_r = √(k_r ρ_r c_r).
    pub fn rise_per_unit_slide(&self, dx: f64, dy: f64) -> f64 {
        use std::f64::consts::PI;
        match self.reading {
            ThermalReading::PointSource => {
                let alpha = self.conductivity / self.heat_capacity;
                let four_pi_alpha = 4.0 * PI * alpha;
                self.beta * self.mu_s * dx * dy * (self.v_t / dx).sqrt()
                    / (self.heat_capacity * four_pi_alpha * four_pi_alpha.sqrt())
            }
            ThermalReading::PlaneSource => {
                let effusivity = (self.conductivity * self.heat_capacity).sqrt();
                2.0 * self.beta * self.mu_s * (dx / self.v_t).sqrt() / (effusivity * PI.sqrt())
            }
        }
    }

    /// The map's part S_i of a cell's rise under this reading, Pa.
    pub fn map_sum(&self, cell: &Cell) -> f64 {
        match self.reading {
            ThermalReading::PointSource => cell.point_sum,
            ThermalReading::PlaneSource => cell.jaeger_sum,
        }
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

/// ΔT per cell (docs/model.md §3 or §3b, by `heat.reading`) and the wet/dry split at
/// ΔT_m = T_m − T_ice (§4).
pub fn thermal_field(patch: &ContactPatch, heat: &HeatSource, dt_melt: f64) -> ThermalField {
    let per_unit = heat.rise_per_unit_slide(patch.dx, patch.dy);
    let k = per_unit * heat.v_s;
    let n = patch.cells.len();
    let mut dt = Vec::with_capacity(n);
    let mut wet = Vec::with_capacity(n);
    let (mut sum_wet, mut sum_dry, mut sum_dry_s, mut sum_dry_p) = (0.0, 0.0, 0.0, 0.0);
    for (idx, cell) in patch.cells.iter().enumerate() {
        let sum = heat.map_sum(cell);
        let rise = k * sum;
        dt.push(rise);
        if rise >= dt_melt {
            wet.push(idx);
            sum_wet += rise;
        } else {
            sum_dry += rise;
            sum_dry_s += sum;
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
