//! How well the data determine each free input, at the optimum (lmfit's reading).
//!
//! With J the Jacobian of the weighted residuals in internal coordinates, n data
//! and p free inputs:
//!
//! - χ² = Σ r², reduced χ² s² = χ²/(n − p), AIC = n ln(χ²/n) + 2p, BIC = n ln(χ²/n)
//!   + p ln n (lmfit's definitions).
//! - An input is **not identifiable**, and gets no standard error, when it is
//!   pinned at a bound (within 1e-6 of the internal range), when its column is flat
//!   (‖J_k‖ < 1e-6: moving ln θ by 1 shifts the fit by under 1e-6 σ), or when it
//!   loads (|V_jk| > 0.1) on a right singular vector of the column-normalised J
//!   whose singular value is below 1e-4 of the largest: a nearly flat combination,
//!   e.g. two inputs that enter only as a product.
//! - The others get cov = s² (JᵀJ)⁺ over the columns neither at a bound nor flat,
//!   a pseudo-inverse (SVD of the column-normalised J) with the flat directions
//!   truncated (s² = 1 when the scaling is off): standard errors, correlations, 95 %
//!   intervals: θ ± 1.96 σ for linear inputs, [θ e^(−1.96 σ_z), θ e^(1.96 σ_z)] for
//!   inputs fitted in log space (σ_z the log-space error; stderr = θ σ_z).
//! - An input with a standard error is still **not identifiable** when its relative
//!   standard error exceeds 100 % ([`MAX_REL_STDERR`]) or its 95 % interval reaches
//!   one of its bounds or is not finite: the data do not bound it, whatever the
//!   local curvature says. Its stderr and interval are kept for the report.
//! - The condition number is that of the column-normalised J over the inputs that
//!   are neither at a bound nor flat.

use crate::model::inputs::Transform;
use crate::parameters::Parameter;
use nalgebra::{DMatrix, DVector};

/// Relative singular-value threshold for a nearly flat combination.
pub const FLAT_COMBINATION_RTOL: f64 = 1e-4;
/// Column norm below which an input does not move the fit.
pub const FLAT_COLUMN_ATOL: f64 = 1e-6;
/// Loading on a flat direction that marks an input.
pub const LOADING: f64 = 0.1;
/// Normal quantile of a two-sided 95 % interval.
pub const Z95: f64 = 1.959963984540054;

/// Why an input is not identifiable.
#[derive(Debug, Clone, PartialEq)]
pub enum NotIdentifiable {
    AtBound,
    FlatColumn {
        norm: f64,
    },
    FlatCombination {
        singular_ratio: f64,
        with: Vec<usize>,
    },
    /// stderr / |value| above [`MAX_REL_STDERR`]
    Imprecise {
        rel_stderr: f64,
    },
    /// The 95 % interval reaches the lower or upper bound, or is not finite
    IntervalAtBound {
        upper: bool,
    },
}

/// Largest relative standard error of an input called identifiable.
pub const MAX_REL_STDERR: f64 = 1.0;

/// One free input's uncertainty.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamUncertainty {
    pub value: f64,
    pub stderr: Option<f64>,
    pub ci95: Option<(f64, f64)>,
    pub at_bound: bool,
    /// Why the data alone do not determine it (None: they do)
    pub not_identifiable: Option<NotIdentifiable>,
    /// The data do not determine it but its prior row does: it has a standard
    /// error (the posterior's) and is never called identifiable
    pub prior_determined: bool,
}

/// χ² and the information criteria counting the prior rows as data.
#[derive(Debug, Clone, PartialEq)]
pub struct WithPrior {
    pub n_rows: usize,
    pub chi2: f64,
    pub reduced_chi2: f64,
    pub aic: f64,
    pub bic: f64,
}

/// The whole uncertainty report.
#[derive(Debug, Clone, PartialEq)]
pub struct Uncertainty {
    /// Data rows (forces and thermocouples), without prior rows
    pub n_data: usize,
    pub n_free: usize,
    /// χ², reduced χ², AIC, BIC over the data rows
    pub chi2: f64,
    pub reduced_chi2: f64,
    pub aic: f64,
    pub bic: f64,
    /// The same with the prior rows (None without priors)
    pub with_prior: Option<WithPrior>,
    /// Whether the covariance is scaled by the reduced χ² of the rows the fit
    /// minimised: asked for (`[fit] scale_covar`) and those rows have degrees of
    /// freedom (else [`Uncertainty::unscaled_no_dof`] and s² = 1)
    pub scale_covar: bool,
    /// Scaling was asked for, but the rows the fit minimised are no more than its
    /// free inputs: the covariance is the stated σ's, unscaled
    pub unscaled_no_dof: bool,
    pub params: Vec<ParamUncertainty>,
    /// Correlations among the inputs with a standard error (None elsewhere)
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Of the data rows' column-normalised J over the inputs neither at a bound nor flat
    pub condition_number: f64,
    /// Singular values of that matrix, largest first
    pub singular_values: Vec<f64>,
    /// First-order optimality, as SciPy's `least_squares` reports it: the largest
    /// |∂C/∂z_k| of C = ½ Σ r² (all rows the fit minimised) in the fitted coordinates,
    /// over the inputs not held against a bound by the gradient (0 at an exact
    /// optimum; its size is in units of χ² per unit of z)
    pub optimality: f64,
}

impl Uncertainty {
    /// χ² of every row the fit minimised (data and prior rows).
    pub fn objective_chi2(&self) -> f64 {
        self.with_prior.as_ref().map_or(self.chi2, |w| w.chi2)
    }
    /// s², the factor on (JᵀJ)⁺: the reduced χ² over all rows the fit minimised (prior
    /// rows count as data, with their degrees of freedom) when scaled, else 1.
    pub fn covariance_scale(&self) -> f64 {
        match (self.scale_covar, &self.with_prior) {
            (false, _) => 1.0,
            (true, Some(w)) => w.reduced_chi2,
            (true, None) => self.reduced_chi2,
        }
    }
}

impl Uncertainty {
    /// One tire's view of a joint fit: its inputs (`cols`, indices into the joint
    /// vector), its data rows `r` and the prior rows of its inputs `prior` (a shared
    /// input's in every tire's view). χ², reduced χ², AIC and BIC are over its rows
    /// with its inputs counted (with and without the prior rows); values, errors,
    /// identifiability, correlations, the condition number and the singular values
    /// are the joint fit's.
    pub fn restricted(&self, cols: &[usize], r: &[f64], prior: &[f64]) -> Uncertainty {
        let (chi2, reduced_chi2, aic, bic) = statistics(r, cols.len());
        let with_prior = (!prior.is_empty()).then(|| {
            let all: Vec<f64> = r.iter().chain(prior).copied().collect();
            let (chi2, reduced_chi2, aic, bic) = statistics(&all, cols.len());
            WithPrior {
                n_rows: prior.len(),
                chi2,
                reduced_chi2,
                aic,
                bic,
            }
        });
        let params = cols
            .iter()
            .map(|&g| {
                let mut p = self.params[g].clone();
                if let Some(NotIdentifiable::FlatCombination { with, .. }) = &mut p.not_identifiable
                {
                    *with = with
                        .iter()
                        .filter_map(|w| cols.iter().position(|c| c == w))
                        .collect();
                }
                p
            })
            .collect();
        Uncertainty {
            n_data: r.len(),
            n_free: cols.len(),
            chi2,
            reduced_chi2,
            aic,
            bic,
            with_prior,
            scale_covar: self.scale_covar,
            unscaled_no_dof: self.unscaled_no_dof,
            params,
            correlation: cols
                .iter()
                .map(|&a| cols.iter().map(|&b| self.correlation[a][b]).collect())
                .collect(),
            condition_number: self.condition_number,
            singular_values: self.singular_values.clone(),
            // the joint fit's (a tire's rows alone are not at their own optimum)
            optimality: self.optimality,
        }
    }
}

/// s² (JᵀJ)⁺ and the numerical rank of J.
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance {
    pub matrix: DMatrix<f64>,
    /// Singular values of the column-normalised J kept (above max(n, p)·ε·σ_max)
    pub rank: usize,
}

/// The covariance s² (JᵀJ)⁺ of the parameters at an optimum with Jacobian `j`:
/// the pseudo-inverse through an SVD of J with its columns normalised (so the
/// result does not depend on the parameters' units), dropping only singular values
/// below the numerical rank, max(n, p)·ε·σ_max. A zero column gets zero variance.
pub fn covariance(j: &DMatrix<f64>, s2: f64) -> Covariance {
    let (n, p) = j.shape();
    if p == 0 {
        return Covariance {
            matrix: DMatrix::zeros(0, 0),
            rank: 0,
        };
    }
    let norms: Vec<f64> = (0..p).map(|k| j.column(k).norm()).collect();
    let jn = DMatrix::from_fn(n, p, |i, k| {
        if norms[k] > 0.0 {
            j[(i, k)] / norms[k]
        } else {
            0.0
        }
    });
    let svd = jn.svd(false, true);
    let v = svd.v_t.as_ref().expect("asked for V").transpose();
    let smax = svd.singular_values.max();
    let tol = n.max(p) as f64 * f64::EPSILON * smax;
    let mut rank = 0;
    let inv_sq = DVector::from_iterator(
        svd.singular_values.len(),
        svd.singular_values.iter().map(|&s| {
            if s > tol && s > 0.0 {
                rank += 1;
                1.0 / (s * s)
            } else {
                0.0
            }
        }),
    );
    let cn = &v * DMatrix::from_diagonal(&inv_sq) * v.transpose();
    let matrix = DMatrix::from_fn(p, p, |a, b| {
        if norms[a] > 0.0 && norms[b] > 0.0 {
            cn[(a, b)] * s2 / (norms[a] * norms[b])
        } else {
            0.0
        }
    });
    Covariance { matrix, rank }
}

/// χ², reduced χ², AIC and BIC of n rows with p free inputs (lmfit's definitions,
/// except that with no degrees of freedom, n ≤ p, the reduced χ² is NaN where lmfit
/// divides by 1: χ²/1 of a fit that can pass through its data says nothing of the
/// noise, and scaling a covariance by it gave stderrs of zero).
fn statistics(rows: &[f64], p: usize) -> (f64, f64, f64, f64) {
    let n = rows.len();
    let chi2: f64 = rows.iter().map(|v| v * v).sum();
    let reduced = if n > p {
        chi2 / (n - p) as f64
    } else {
        f64::NAN
    };
    let nf = n as f64;
    let ll = nf * (chi2 / nf).max(1e-300).ln();
    (chi2, reduced, ll + 2.0 * p as f64, ll + p as f64 * nf.ln())
}

/// Which inputs the rows of `j` do not determine (at a bound, flat column, nearly
/// flat combination), with the singular values and condition number of the
/// column-normalised J over the rest.
fn classify(j: &DMatrix<f64>, at_bound: &[bool]) -> (Vec<Option<NotIdentifiable>>, Vec<f64>, f64) {
    let (n, p) = (j.nrows(), j.ncols());
    let norms: Vec<f64> = (0..p).map(|k| j.column(k).norm()).collect();
    let mut why: Vec<Option<NotIdentifiable>> = (0..p)
        .map(|k| {
            if at_bound[k] {
                Some(NotIdentifiable::AtBound)
            } else if norms[k] < FLAT_COLUMN_ATOL {
                Some(NotIdentifiable::FlatColumn { norm: norms[k] })
            } else {
                None
            }
        })
        .collect();
    // Nearly flat combinations among the rest, on the column-normalised J.
    let rest: Vec<usize> = (0..p).filter(|&k| why[k].is_none()).collect();
    let (mut singular_values, mut condition_number) = (Vec::new(), f64::NAN);
    if !rest.is_empty() {
        let jn = DMatrix::from_fn(n, rest.len(), |i, c| j[(i, rest[c])] / norms[rest[c]]);
        let svd = jn.svd(false, true);
        let v_t = svd.v_t.expect("asked for V");
        let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
        order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
        singular_values = order.iter().map(|&i| svd.singular_values[i]).collect();
        let smax = singular_values.first().copied().unwrap_or(0.0);
        let smin = singular_values.last().copied().unwrap_or(0.0);
        condition_number = if smin > 0.0 {
            smax / smin
        } else {
            f64::INFINITY
        };
        for &i in &order {
            let s = svd.singular_values[i];
            if s < FLAT_COMBINATION_RTOL * smax || rest.len() > n {
                let members: Vec<usize> = (0..rest.len())
                    .filter(|&c| v_t[(i, c)].abs() > LOADING)
                    .map(|c| rest[c])
                    .collect();
                for &k in &members {
                    if why[k].is_none() {
                        why[k] = Some(NotIdentifiable::FlatCombination {
                            singular_ratio: if smax > 0.0 { s / smax } else { 0.0 },
                            with: members.iter().copied().filter(|&m| m != k).collect(),
                        });
                    }
                }
            }
        }
    }
    (why, singular_values, condition_number)
}

/// Computes the report at internal optimum `z` with residuals `r` and Jacobian `j`
/// (all rows data).
pub fn analyse(
    free: &[Parameter],
    z: &[f64],
    r: &[f64],
    j: &DMatrix<f64>,
    scale_covar: bool,
) -> Uncertainty {
    analyse_with_priors(free, z, r, j, scale_covar, r.len())
}

/// As [`analyse`], with the rows from `n_data` on prior rows: identifiability is
/// judged on the data rows, the covariance on all rows (the posterior's), and an
/// input only its prior determines is `prior_determined`.
pub fn analyse_with_priors(
    free: &[Parameter],
    z: &[f64],
    r: &[f64],
    j: &DMatrix<f64>,
    scale_covar: bool,
    n_data: usize,
) -> Uncertainty {
    let (n, p) = (r.len(), free.len());
    let (chi2, reduced, aic, bic) = statistics(&r[..n_data], p);
    let with_prior = (n > n_data).then(|| {
        let (chi2, reduced_chi2, aic, bic) = statistics(r, p);
        WithPrior {
            n_rows: n - n_data,
            chi2,
            reduced_chi2,
            aic,
            bic,
        }
    });
    // No degrees of freedom in the rows the fit minimised: nothing to scale by.
    let unscaled_no_dof = scale_covar && n <= p;
    let scale_covar = scale_covar && !unscaled_no_dof;
    let at_bound = at_bounds(free, z);
    let j_data = j.rows(0, n_data).into_owned();
    let (why_data, singular_values, condition_number) = classify(&j_data, &at_bound);
    let why = if n > n_data {
        classify(j, &at_bound).0
    } else {
        why_data.clone()
    };
    // With prior rows, whether the data alone determine an input is also a question of
    // precision: a column the data barely move (l where regime 3 is rare) passes the
    // flat-column and flat-combination tests, yet its data-only stderr is enormous. It
    // is then not identified by the data (the prior may still determine it).
    let why_data: Vec<Option<NotIdentifiable>> = if n > n_data {
        let keep: Vec<usize> = (0..p).filter(|&k| why_data[k].is_none()).collect();
        // (the data alone may have no degrees of freedom where the prior rows give
        // the fit some: their precision is then the stated σ's)
        let s2 = if scale_covar && reduced.is_finite() {
            reduced
        } else {
            1.0
        };
        let cov = covariance(
            &DMatrix::from_fn(n_data, keep.len(), |i, c| j[(i, keep[c])]),
            s2,
        )
        .matrix;
        (0..p)
            .map(|k| {
                why_data[k].clone().or_else(|| {
                    let c = keep.iter().position(|&m| m == k)?;
                    let sz = cov[(c, c)].max(0.0).sqrt();
                    let value = free[k].transform.to_param(z[k]);
                    let rel = match free[k].transform {
                        Transform::Log => sz,
                        Transform::Linear => sz / value.abs(),
                    };
                    (rel.is_nan() || rel > MAX_REL_STDERR)
                        .then_some(NotIdentifiable::Imprecise { rel_stderr: rel })
                })
            })
            .collect()
    } else {
        why_data
    };
    // (members of a nearly flat combination stay in: the pseudo-inverse handles
    // their flat direction)
    let rest: Vec<usize> = (0..p)
        .filter(|&k| {
            !matches!(
                why[k],
                Some(NotIdentifiable::AtBound | NotIdentifiable::FlatColumn { .. })
            )
        })
        .collect();
    // Covariance over the columns that are neither at a bound nor flat (the
    // identifiability classification is a separate decision: an input in a nearly
    // flat combination keeps its place here, and only reports no error), over all
    // rows (data and prior).
    let id: Vec<usize> = (0..p).filter(|&k| why[k].is_none()).collect();
    let s2 = match (scale_covar, &with_prior) {
        (false, _) => 1.0,
        (true, Some(w)) => w.reduced_chi2,
        (true, None) => reduced,
    };
    let cov_rest = covariance(&DMatrix::from_fn(n, rest.len(), |i, c| j[(i, rest[c])]), s2).matrix;
    let cov_of = |a: usize, b: usize| -> Option<f64> {
        let ia = id
            .contains(&a)
            .then(|| rest.iter().position(|&m| m == a))??;
        let ib = id
            .contains(&b)
            .then(|| rest.iter().position(|&m| m == b))??;
        Some(cov_rest[(ia, ib)])
    };
    let params: Vec<ParamUncertainty> = (0..p)
        .map(|k| {
            let f = &free[k];
            let value = f.value_at(z[k]);
            let sz = cov_of(k, k).map(|c| c.max(0.0).sqrt());
            let (stderr, ci95) = match (sz, f.transform) {
                (None, _) => (None, None),
                (Some(s), Transform::Log) => (
                    Some(value * s),
                    Some((value * (-Z95 * s).exp(), value * (Z95 * s).exp())),
                ),
                (Some(s), Transform::Linear) => (Some(s), Some((value - Z95 * s, value + Z95 * s))),
            };
            // An interval end that overflows (a log-space input with a huge stderr:
            // e^{1.96 s} = ∞) is no interval: none, rather than a record that JSON
            // writes as null and no reader takes back.
            let ci95 = ci95.filter(|(a, b)| a.is_finite() && b.is_finite());
            let (lo, hi) = (f.min, f.max);
            let vague = match (stderr, ci95) {
                _ if why[k].is_some() => None,
                (Some(s), _) if s.is_nan() || s > MAX_REL_STDERR * value.abs() => {
                    Some(NotIdentifiable::Imprecise {
                        rel_stderr: s / value.abs(),
                    })
                }
                (_, Some((a, _))) if !(a.is_finite() && a > lo) => {
                    Some(NotIdentifiable::IntervalAtBound { upper: false })
                }
                (_, Some((_, b))) if !(b.is_finite() && b < hi) => {
                    Some(NotIdentifiable::IntervalAtBound { upper: true })
                }
                _ => None,
            };
            ParamUncertainty {
                value,
                stderr,
                ci95,
                at_bound: at_bound[k],
                // Not identifiable: by the data alone (a prior does not make it
                // identifiable), or too vague where the data do speak.
                not_identifiable: why_data[k].clone().or(vague.clone()),
                prior_determined: why_data[k].is_some() && why[k].is_none() && vague.is_none(),
            }
        })
        .collect();
    let correlation = (0..p)
        .map(|a| {
            (0..p)
                .map(|b| {
                    let d = (cov_of(a, a)? * cov_of(b, b)?).sqrt();
                    (d > 0.0).then(|| cov_of(a, b).unwrap_or(0.0) / d)
                })
                .collect()
        })
        .collect();
    let optimality = optimality(free, z, r, j);
    Uncertainty {
        n_data,
        n_free: p,
        chi2,
        reduced_chi2: reduced,
        aic,
        bic,
        with_prior,
        scale_covar,
        unscaled_no_dof,
        params,
        correlation,
        condition_number,
        singular_values,
        optimality,
    }
}

/// Whether each free input's internal value `z` is at a bound (within 1e-6 of the
/// bounds' span, or of 1 where a bound is infinite).
fn at_bounds(free: &[Parameter], z: &[f64]) -> Vec<bool> {
    (0..free.len())
        .map(|k| {
            let (lower, upper) = (free[k].lower(), free[k].upper());
            let span = if lower.is_finite() && upper.is_finite() {
                upper - lower
            } else {
                1.0
            };
            (lower.is_finite() && z[k] - lower <= 1e-6 * span)
                || (upper.is_finite() && upper - z[k] <= 1e-6 * span)
        })
        .collect()
}

/// The first-order optimality at `z`: the largest |g| of g = Jᵀr, with the
/// components a bound holds (at the bound, pushed outward) dropped.
fn optimality(free: &[Parameter], z: &[f64], r: &[f64], j: &DMatrix<f64>) -> f64 {
    let n = r.len();
    (0..free.len())
        .map(|k| {
            let g: f64 = (0..n).map(|i| j[(i, k)] * r[i]).sum();
            let held = (z[k] <= free[k].lower() && g > 0.0) || (z[k] >= free[k].upper() && g < 0.0);
            if held {
                0.0
            } else {
                g.abs()
            }
        })
        .fold(0.0, f64::max)
}
