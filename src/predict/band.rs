//! The 95 % band of a prediction y(z) of the free inputs z (fitted coordinates:
//! ln θ for inputs fitted in log space, θ otherwise).
//!
//! - Delta method ([`delta_band`]): Var y_i ≈ J_i Σ J_iᵀ, with J = ∂y/∂z by central
//!   differences, step h_k = 1e-5 (1 + |z_k|) (truncation ∝ h², rounding ∝ ε/h:
//!   ~1e-10 relative for a smooth y), and Σ the fit's covariance; the band is
//!   y ± 1.96 σ. Exact when y is linear in z and the estimate is Gaussian.
//! - Posterior draws ([`draws_band`]): the 2.5 % and 97.5 % quantiles of y over the
//!   draws (linear interpolation between order statistics), the centre the
//!   prediction at the estimate.
//!
//! [`covariance_z`] rebuilds Σ in the fitted coordinates from a fit's
//! [`Uncertainty`]: standard errors and correlations of the inputs that have them;
//! an input without a standard error (at a bound, not identifiable) gets no
//! variance and is named by the caller as left out of the band.

use crate::calibrate::uncertainty::{Uncertainty, Z95};
use crate::model::inputs::Transform;
use crate::parameters::Parameter;
use nalgebra::DMatrix;

/// A prediction of several outputs from the free inputs z (fitted coordinates).
pub type Predictor<'a, E> = dyn Fn(&[f64]) -> Result<Vec<f64>, E> + Sync + 'a;

/// The fit's covariance in the fitted coordinates (p × p) and, per input, whether
/// it has a variance (false: held at the estimate in the band).
pub fn covariance_z(free: &[Parameter], u: &Uncertainty) -> (DMatrix<f64>, Vec<bool>) {
    let p = free.len();
    let sz: Vec<Option<f64>> = (0..p)
        .map(|k| {
            let pu = u.params.get(k)?;
            let s = pu.stderr?;
            let v = match free[k].transform {
                Transform::Log => s / pu.value,
                Transform::Linear => s,
            };
            v.is_finite().then_some(v)
        })
        .collect();
    let cov = DMatrix::from_fn(p, p, |a, b| match (sz[a], sz[b]) {
        (Some(sa), Some(sb)) => {
            let r = if a == b {
                Some(1.0)
            } else {
                u.correlation
                    .get(a)
                    .and_then(|row| row.get(b))
                    .copied()
                    .flatten()
            };
            r.unwrap_or(0.0) * sa * sb
        }
        _ => 0.0,
    });
    (cov, sz.iter().map(Option::is_some).collect())
}

/// ∂y/∂z (rows: outputs, columns: inputs) by central differences; inputs with
/// `active[k]` false get a zero column (no evaluation).
pub fn jacobian<E>(
    f: &Predictor<E>,
    z: &[f64],
    n_out: usize,
    active: &[bool],
) -> Result<DMatrix<f64>, E> {
    let p = z.len();
    let mut j = DMatrix::zeros(n_out, p);
    let mut zz = z.to_vec();
    for k in (0..p).filter(|&k| active[k]) {
        let h = 1e-5 * (1.0 + z[k].abs());
        zz[k] = z[k] + h;
        let up = f(&zz)?;
        zz[k] = z[k] - h;
        let down = f(&zz)?;
        zz[k] = z[k];
        for i in 0..n_out {
            j[(i, k)] = (up[i] - down[i]) / (2.0 * h);
        }
    }
    Ok(j)
}

/// Per output: (value at z, σ = √(J Σ Jᵀ)_ii, half-width 1.96 σ).
pub fn delta_band<E>(
    f: &Predictor<E>,
    z: &[f64],
    cov: &DMatrix<f64>,
    active: &[bool],
) -> Result<Vec<(f64, f64, f64)>, E> {
    let y = f(z)?;
    let j = jacobian(f, z, y.len(), active)?;
    let jc = &j * cov;
    Ok((0..y.len())
        .map(|i| {
            let var: f64 = (0..z.len()).map(|k| jc[(i, k)] * j[(i, k)]).sum();
            let sd = var.max(0.0).sqrt();
            (y[i], sd, Z95 * sd)
        })
        .collect())
}

/// The q-quantile (0 ≤ q ≤ 1) of sorted values, interpolating linearly between
/// order statistics (type 7, numpy's default).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = q.clamp(0.0, 1.0) * (n - 1) as f64;
            let i = h.floor() as usize;
            let frac = h - i as f64;
            if i + 1 < n {
                sorted[i] + frac * (sorted[i + 1] - sorted[i])
            } else {
                sorted[n - 1]
            }
        }
    }
}

/// Per output over the draws' predictions `ys` (one vector per draw): (2.5 %,
/// 97.5 %, standard deviation).
pub fn draws_band(ys: &[Vec<f64>], n_out: usize) -> Vec<(f64, f64, f64)> {
    (0..n_out)
        .map(|i| {
            let mut v: Vec<f64> = ys.iter().map(|y| y[i]).filter(|x| x.is_finite()).collect();
            v.sort_by(f64::total_cmp);
            let n = v.len().max(1) as f64;
            let mean = v.iter().sum::<f64>() / n;
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            (quantile(&v, 0.025), quantile(&v, 0.975), var.sqrt())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert!((quantile(&v, 0.025) - 1.1).abs() < 1e-12);
        assert!((quantile(&v, 0.975) - 4.9).abs() < 1e-12);
    }
}
