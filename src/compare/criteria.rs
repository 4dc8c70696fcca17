//! Information criteria of a weighted least-squares fit, read as a Gaussian
//! likelihood with the measurement σ known (the weights are 1/σ):
//!
//! ```text
//! −2 ln L = χ² + Σ ln(2π σ_i²)          (the sum is the same for every model of the
//!                                         same data: dropped)
//! AIC  = χ² + 2k
//! AICc = AIC + 2k(k + 1)/(n − k − 1)     (defined for n > k + 1)
//! BIC  = χ² + k ln n
//! ```
//!
//! with n the data rows (forces and thermocouples, not prior rows) and k the free
//! inputs. These differ from fit.json's `aic`/`bic` (lmfit's n ln(χ²/n) + 2k, which
//! estimates σ from the residuals): with σ known, χ² itself is the misfit.

/// χ² and the criteria of one fit of n data with k free inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Criteria {
    pub n_data: usize,
    pub n_free: usize,
    pub chi2: f64,
    /// χ²/(n − k) (None for n ≤ k)
    pub reduced_chi2: Option<f64>,
    pub aic: f64,
    /// None where n ≤ k + 1
    pub aicc: Option<f64>,
    pub bic: f64,
}

impl Criteria {
    pub fn new(n_data: usize, n_free: usize, chi2: f64) -> Criteria {
        let (n, k) = (n_data as f64, n_free as f64);
        let aic = chi2 + 2.0 * k;
        Criteria {
            n_data,
            n_free,
            chi2,
            reduced_chi2: (n_data > n_free).then(|| chi2 / (n - k)),
            aic,
            aicc: (n_data > n_free + 1).then(|| aic + 2.0 * k * (k + 1.0) / (n - k - 1.0)),
            bic: chi2 + k * n.ln(),
        }
    }

    /// The criterion of that name ([`RANKED`]).
    pub fn get(&self, name: &str) -> Option<f64> {
        match name {
            "reduced_chi2" => self.reduced_chi2,
            "aic" => Some(self.aic),
            "aicc" => self.aicc,
            "bic" => Some(self.bic),
            _ => None,
        }
    }

    /// Two fits of the same data joined (independent tires): n, k and χ² add.
    pub fn add(&self, other: &Criteria) -> Criteria {
        Criteria::new(
            self.n_data + other.n_data,
            self.n_free + other.n_free,
            self.chi2 + other.chi2,
        )
    }
}

/// The criteria a comparison ranks (lowest first), with the cross-validation error.
pub const RANKED: [&str; 5] = ["reduced_chi2", "aic", "aicc", "bic", "cv_rms"];

/// Values within this relative distance of each other are a tie.
pub const TIE_RTOL: f64 = 1e-9;

/// The index of the lowest finite value; among values tied with it (within
/// [`TIE_RTOL`]) the one with the fewest free inputs `n_free`, then the first given.
/// None if no value is finite.
pub fn lowest(values: &[Option<f64>], n_free: &[usize]) -> Option<usize> {
    let finite = |i: usize| values[i].filter(|v| v.is_finite());
    let min = (0..values.len())
        .filter_map(finite)
        .fold(f64::INFINITY, f64::min);
    if !min.is_finite() {
        return None;
    }
    (0..values.len())
        .filter(|&i| finite(i).is_some_and(|v| v - min <= TIE_RTOL * min.abs().max(1e-300)))
        .min_by_key(|&i| (n_free.get(i).copied().unwrap_or(usize::MAX), i))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms() {
        // n = 20, k = 3, χ² = 25: AIC = 31, AICc = 31 + 24/16 = 32.5, BIC = 25 + 3 ln 20.
        let c = Criteria::new(20, 3, 25.0);
        assert_eq!(c.aic, 31.0);
        assert!((c.aicc.unwrap() - 32.5).abs() < 1e-12);
        assert!((c.bic - (25.0 + 3.0 * 20f64.ln())).abs() < 1e-12);
        assert!((c.reduced_chi2.unwrap() - 25.0 / 17.0).abs() < 1e-12);
        // n = k + 1: AICc undefined, reduced χ² defined.
        let c = Criteria::new(4, 3, 1.0);
        assert!(c.aicc.is_none() && c.reduced_chi2.is_some());
        assert_eq!(
            lowest(&[None, Some(2.0), Some(1.0), Some(1.0)], &[1, 1, 3, 3]),
            Some(2)
        );
        // a tie goes to fewer free inputs
        assert_eq!(lowest(&[Some(1.0), Some(1.0 + 1e-12)], &[4, 1]), Some(1));
        assert_eq!(lowest(&[Some(1.0), Some(1.0 + 1e-6)], &[4, 1]), Some(0));
        assert_eq!(lowest(&[None, Some(f64::NAN)], &[1, 1]), None);
    }
}
