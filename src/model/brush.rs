//! The brush observation operator: the longitudinal force a rig measures, from the
//! model's friction per contact cell and the tread's shear stiffness.
//!
//! References: H. B. Pacejka, *Tire and Vehicle Dynamics* (3rd ed., 2012), §3.2
//! (the brush model, longitudinal slip); the project's docs/model.md §10 (the reading
//! implemented here). The paper's own reading of Eq. 31 compares μ_total F_z with
//! |F_x| directly (the `direct` observation); this operator is the alternative a
//! rolling tyre's drawbar pull calls for: near zero at free rolling, rising with slip
//! while the rear of the patch still adheres, then following the sliding friction.
//!
//! Assumptions:
//! - Bristles enter unstrained at each column's leading edge (the first contact row
//!   of the column, as the contact stage defines it) and are sheared by the
//!   theoretical slip σ = s / (1 + s) (Pacejka's σ_x = κ / (1 + κ), with s of Eq. 30).
//! - A cell at distance ξ = (i − i_lead + ½) Δx from its leading edge carries the
//!   longitudinal stress τ = min(k_t |σ| ξ, μ_cell p): elastic until its friction
//!   limit, then sliding; a contact cell carries the mean of τ over its length (a
//!   cell the adhesion–sliding boundary cuts is partly elastic, partly sliding), so
//!   the force has a continuous derivative in every input. μ_cell is the model's friction for that cell (viscous for a
//!   wet cell, the patch's dry value for a dry one).
//! - F_brush = Σ τ ΔA over the contact cells; the signed force is sign(s)·F_brush for
//!   traction and braking, and sign(s)·F_brush − f_rr F_z for free rolling (rolling
//!   resistance).
//!
//! Known differences from Pacejka's brush model: the pressure is the measured map,
//! not a parabola; a bristle that slides does not re-adhere further back (the same
//! as Pacejka's for a pressure that falls monotonically toward the trailing edge);
//! the carcass is rigid (no carcass compliance).

use super::contact::ContactPatch;
use super::{finite, ModelError};

/// Tread shear stiffness per unit area and length used when none is given, N/m³:
/// a slip stiffness near 80 kN per unit slip on the bench patch (a stated default,
/// not a measured value).
pub const K_T_DEFAULT: f64 = 3e7;
/// Rolling-resistance coefficient used when none is given (a stated default).
pub const F_RR_DEFAULT: f64 = 0.01;

/// σ = s / (1 + s), the theoretical slip (s > −1).
pub fn theoretical_slip(s: f64) -> Result<f64, ModelError> {
    finite("slip", s)?;
    if s <= -1.0 {
        return Err(ModelError::invalid(
            "slip",
            s,
            "must be above −1 for the brush observation (σ = s / (1 + s))",
        ));
    }
    Ok(s / (1.0 + s))
}

/// F_brush = Σ τ̄ ΔA, N (τ̄ the mean over each cell of min(k_t |σ| ξ, μ_cell p), see
/// [`brush_force_parts`]), with `mu_cell[c]` the friction of `patch.cells[c]`.
pub fn brush_force(
    patch: &ContactPatch,
    mu_cell: &[f64],
    k_t: f64,
    sigma: f64,
) -> Result<f64, ModelError> {
    Ok(brush_force_parts(patch, mu_cell, k_t, sigma, |_, _| {})?.0)
}

/// F_brush and ∂F_brush/∂ln k_t (N); `sliding(c, w)` is called for each cell `c` a
/// part `w` ∈ (0, 1] of whose length is at its friction limit, where the stress moves
/// with μ_cell instead (∂F_brush/∂μ_cell = w p ΔA).
///
/// A cell's stress is its mean over its own length (docs/model.md §10), not its
/// value at the centre: over ξ ∈ [a, b] = [(i − i0)Δx, (i − i0 + 1)Δx] the elastic
/// stress g ξ (g = k_t |σ|) meets the limit L = μ_cell p at ξ* = L/g, and
///
/// ```text
/// τ̄ = g (a + b)/2                              L ≥ g b   (elastic)
/// τ̄ = L                                         L ≤ g a   (sliding)
/// τ̄ = [g (ξ*² − a²)/2 + L (b − ξ*)] / Δx        otherwise
/// ```
///
/// which is continuous with a continuous derivative in g and L: ∂τ̄/∂L = (b − ξ*)/Δx
/// (the sliding part of the cell) and g ∂τ̄/∂g = g (ξ*² − a²)/(2Δx). Evaluated at the
/// centre, as min(g ξ_c, L), the force is continuous but its derivative jumps by a
/// whole cell's share each time a cell changes between elastic and sliding; a
/// least-squares fit then stalls at those kinks. The mean over the cell is the
/// integral the midpoint rule approximates, and where no cell is cut by ξ* the two
/// are the same.
pub fn brush_force_parts(
    patch: &ContactPatch,
    mu_cell: &[f64],
    k_t: f64,
    sigma: f64,
    mut sliding: impl FnMut(usize, f64),
) -> Result<(f64, f64), ModelError> {
    if finite("k_t", k_t)? <= 0.0 {
        return Err(ModelError::invalid("k_t", k_t, "must be > 0 (N/m³)"));
    }
    finite("theoretical slip", sigma)?;
    if mu_cell.len() != patch.cells.len() {
        return Err(ModelError::invalid(
            "friction per cell",
            mu_cell.len() as f64,
            format!("needs one value per contact cell ({})", patch.cells.len()),
        ));
    }
    // In units of Δx: ξ/Δx = u ∈ [n, n + 1] with n = i − i0, elastic stress shear·u
    let shear = k_t * sigma.abs() * patch.dx;
    let (mut sum, mut sum_elastic) = (0.0, 0.0);
    for (c, (cell, &mu)) in patch.cells.iter().zip(mu_cell).enumerate() {
        let (lo, hi) = (cell.steps as f64, cell.steps as f64 + 1.0);
        let limit = mu * cell.pressure;
        if limit >= shear * hi {
            let elastic = shear * (lo + 0.5);
            sum += elastic;
            sum_elastic += elastic;
        } else if limit <= shear * lo {
            sum += limit;
            sliding(c, 1.0);
        } else {
            // shear > 0 here: limit < shear·hi with limit ≥ 0
            let u_star = limit / shear;
            let elastic = 0.5 * shear * (u_star * u_star - lo * lo);
            sum += elastic + limit * (hi - u_star);
            sum_elastic += elastic;
            sliding(c, hi - u_star);
        }
    }
    let area = patch.cell_area();
    Ok((sum * area, sum_elastic * area))
}

/// The signed longitudinal force the rig should measure, N: sign(s)·F_brush, less
/// the rolling resistance f_rr F_z for a free-rolling test.
pub fn signed_force(s: f64, f_brush: f64, free_rolling: bool, f_rr: f64, f_z: f64) -> f64 {
    let f = if s == 0.0 { 0.0 } else { s.signum() * f_brush };
    if free_rolling {
        f - f_rr * f_z
    } else {
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::contact::PressureMap;

    /// A rectangular patch w wide and 2a long with the parabolic pressure of
    /// Pacejka §3.2, p(ξ) = p_max (ξ/a)(2 − ξ/a), carrying F_z; `rows` cells along x.
    fn parabolic(rows: usize, a: f64, w: f64, f_z: f64) -> ContactPatch {
        let cols = 8;
        let dx = 2.0 * a / rows as f64;
        let dy = w / cols as f64;
        let p_max = 3.0 * f_z / (4.0 * a * w);
        let mut pressure = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            let t = (i as f64 + 0.5) * dx / a;
            for _ in 0..cols {
                pressure.push(p_max * t * (2.0 - t));
            }
        }
        let map = PressureMap {
            rows,
            cols,
            dx,
            dy,
            pressure,
        };
        ContactPatch::new(&map, 0.0).unwrap()
    }

    #[test]
    fn the_brush_model_on_a_parabolic_patch_matches_its_closed_form() {
        // Pacejka §3.2: C_κ = 2 k_t w a², full sliding from σ_sl = 3 μ F_z / C_κ, and
        // in between F = μ F_z (1 − (1 − ψ)³), ψ = σ / σ_sl. Tolerance 0.5 %: the
        // midpoint sums over 2000 cells along x err by O(1/rows²) in the smooth parts
        // and O(1/rows) at the adhesion–sliding boundary.
        let (a, w, f_z, mu, k_t) = (0.06, 0.15, 4000.0, 0.2, 3e7);
        let patch = parabolic(2000, a, w, f_z);
        let mu_cell = vec![mu; patch.cells.len()];
        let c_kappa = 2.0 * k_t * w * a * a;
        let sigma_sl = 3.0 * mu * f_z / c_kappa;
        // the slope at σ → 0
        let s0 = 1e-6 * sigma_sl;
        let slope = brush_force(&patch, &mu_cell, k_t, s0).unwrap() / s0;
        assert!((slope / c_kappa - 1.0).abs() < 5e-3, "{slope} vs {c_kappa}");
        for psi in [0.1, 0.3, 0.5, 0.8, 0.95] {
            let f = brush_force(&patch, &mu_cell, k_t, psi * sigma_sl).unwrap();
            let closed = mu * f_z * (1.0 - (1.0 - psi).powi(3));
            assert!((f / closed - 1.0).abs() < 5e-3, "ψ {psi}: {f} vs {closed}");
        }
        // full sliding: every cell at its limit, Σ μ p ΔA = μ F_z, but for the
        // leading cell of each column, whose stress averaged over its length is
        // elastic over the first third or so of its length: a deficit of order
        // (Δx/a)² = 1e-6 (1.25e-7 here), never an excess
        let f = brush_force(&patch, &mu_cell, k_t, 1.5 * sigma_sl).unwrap();
        assert!((f / (mu * patch.load) - 1.0).abs() < 1e-6, "{f}");
        assert!(f <= mu * patch.load * (1.0 + 1e-12), "{f}");
        assert!((patch.load / f_z - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_cell_mean_has_a_continuous_derivative_that_the_parts_give() {
        // F(k_t) and F(μ) are C¹: the central difference over a step h agrees with
        // the parts' derivative (∂F/∂ln k_t, and Σ w p ΔA for ∂F/∂μ of a uniform μ)
        // to O(h²), at slips where the adhesion–sliding boundary cuts cells; a
        // derivative that jumped by a cell's share would miss by ~1/rows.
        let (a, w, f_z, mu, k_t) = (0.06, 0.15, 4000.0, 0.2, 3e7);
        let patch = parabolic(40, a, w, f_z);
        let c_kappa = 2.0 * k_t * w * a * a;
        let sigma_sl = 3.0 * mu * f_z / c_kappa;
        for psi in [0.13, 0.37, 0.61, 0.88] {
            let sigma = psi * sigma_sl;
            let mut dmu = 0.0;
            let mu_cell = vec![mu; patch.cells.len()];
            let (_, dlnk) = brush_force_parts(&patch, &mu_cell, k_t, sigma, |c, wgt| {
                dmu += wgt * patch.cells[c].pressure * patch.cell_area();
            })
            .unwrap();
            let h = 1e-5;
            let fk = |lnk: f64| brush_force(&patch, &mu_cell, lnk.exp(), sigma).unwrap();
            let fd_k = (fk(k_t.ln() + h) - fk(k_t.ln() - h)) / (2.0 * h);
            assert!(
                (fd_k / dlnk - 1.0).abs() < 1e-6,
                "ψ {psi}: {fd_k} vs {dlnk}"
            );
            let fm = |m: f64| brush_force(&patch, &vec![m; patch.cells.len()], k_t, sigma).unwrap();
            let fd_mu = (fm(mu + h * mu) - fm(mu - h * mu)) / (2.0 * h * mu);
            assert!(
                (fd_mu / dmu - 1.0).abs() < 1e-6,
                "ψ {psi}: {fd_mu} vs {dmu}"
            );
        }
    }

    #[test]
    fn the_force_is_continuous_and_monotone_in_slip() {
        // dF/dσ ≤ C_κ everywhere (the elastic slope is the steepest), so steps of
        // 1e-5 in s move F by at most C_κ·1e-5 (+ rounding); and F never falls.
        let (a, w, f_z, mu, k_t) = (0.06, 0.15, 4000.0, 0.2, 3e7);
        let patch = parabolic(400, a, w, f_z);
        let mu_cell = vec![mu; patch.cells.len()];
        let c_kappa = 2.0 * k_t * w * a * a;
        let h = 1e-5;
        let mut prev = brush_force(&patch, &mu_cell, k_t, 0.0).unwrap();
        assert_eq!(prev, 0.0);
        for i in 1..=5000 {
            let s = i as f64 * h;
            let f = brush_force(&patch, &mu_cell, k_t, theoretical_slip(s).unwrap()).unwrap();
            assert!(f >= prev - 1e-9, "falls at s = {s}");
            assert!(f - prev <= c_kappa * h * 1.001 + 1e-9, "jumps at s = {s}");
            prev = f;
        }
    }

    #[test]
    fn signs_and_rolling_resistance() {
        // Traction pulls forward, braking back (Eq. 30 signs); free rolling at zero
        // slip measures only the rolling resistance, −f_rr F_z.
        assert_eq!(signed_force(0.05, 100.0, false, 0.01, 4000.0), 100.0);
        assert_eq!(signed_force(-0.05, 100.0, false, 0.01, 4000.0), -100.0);
        assert_eq!(signed_force(0.0, 0.0, true, 0.01, 4000.0), -40.0);
        assert!((theoretical_slip(-0.5).unwrap() + 1.0).abs() < 1e-15);
        assert!(theoretical_slip(-1.0).is_err());
        let patch = parabolic(10, 0.06, 0.15, 4000.0);
        assert!(brush_force(&patch, &[0.2], 3e7, 0.1).is_err());
        assert!(brush_force(&patch, &vec![0.2; patch.cells.len()], -1.0, 0.1).is_err());
    }
}
