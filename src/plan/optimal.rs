//! Greedy optimal design on the Fisher information of weighted residuals.
//!
//! With J the Jacobian of the weighted residuals r = (model − data)/σ in the fitted
//! coordinates z (so W = I), the information of a set of tests is F = JᵀJ and the
//! linearised covariance of the estimate is F⁻¹. Starting from the information of
//! the data already taken (and the prior rows), each step adds the candidate test i
//! (its one or two rows Jᵢ) that gains most:
//!
//! ```text
//! D-optimal:  gain_i = log det(F + JᵢᵀJᵢ) − log det F = log det(I + Jᵢ F⁻¹ Jᵢᵀ)
//! target:     gain_i = Σ_k w_k ([F⁻¹]_kk − [(F + JᵢᵀJᵢ)⁻¹]_kk)
//! ```
//!
//! (the first by the matrix determinant lemma; the second with w_k = 1 on the
//! target's coordinates: its variance in the fitted coordinate, the relative
//! variance for inputs fitted in log space). Each candidate is taken at most once;
//! ties go to the earlier candidate. Where F is singular, a ridge R (a diagonal the
//! caller states, e.g. a prior as wide as each input's bounds) is added to F for the
//! whole selection, so that log det and F⁻¹ exist.

use nalgebra::{DMatrix, DVector};

/// What a step maximises.
#[derive(Debug, Clone, PartialEq)]
pub enum Criterion {
    /// log det F
    DOptimal,
    /// −Σ w_k [F⁻¹]_kk over (coordinate, weight)
    Target(Vec<(usize, f64)>),
    /// −Σ (w_k [F⁻¹]_kk)⁴ over (coordinate, weight): the largest relative variance
    /// dominates (settings::PlanCriterion::Weakest)
    Weakest(Vec<(usize, f64)>),
}

/// The chosen tests in order, with the information after each.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// Candidate indices in the order chosen
    pub order: Vec<usize>,
    /// The criterion's gain of each step
    pub gains: Vec<f64>,
    /// Covariance (F + R)⁻¹ before any step
    pub base_covariance: DMatrix<f64>,
    /// Covariance after each step
    pub covariances: Vec<DMatrix<f64>>,
    /// Whether the ridge was added (the starting information was singular)
    pub ridged: bool,
    /// Steps not taken because no remaining candidate adds information
    pub exhausted: bool,
}

/// The starting information is singular when its smallest eigenvalue, in the
/// coordinates where the ridge is the identity, is below this fraction of the
/// largest (or when it has no Cholesky factor).
pub const SINGULAR_RCOND: f64 = 1e-9;

/// A step adds information only when its gain exceeds this.
pub const MIN_GAIN: f64 = 1e-12;

/// Whether `f` needs the ridge `ridge` (its diagonal, > 0) to be inverted.
pub fn is_singular(f: &DMatrix<f64>, ridge: &[f64]) -> bool {
    let p = f.nrows();
    if p == 0 {
        return false;
    }
    let scaled = DMatrix::from_fn(p, p, |i, j| f[(i, j)] / (ridge[i] * ridge[j]).sqrt());
    if !scaled.iter().all(|v| v.is_finite()) {
        return true;
    }
    let eig = nalgebra::SymmetricEigen::new(scaled).eigenvalues;
    let max = eig.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = eig.iter().copied().fold(f64::INFINITY, f64::min);
    !(max > 0.0 && min > SINGULAR_RCOND * max) || f.clone().cholesky().is_none()
}

/// The inverse of a symmetric positive definite matrix (None if it is not).
pub fn spd_inverse(f: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let c = f.clone().cholesky()?;
    let inv = c.inverse();
    inv.iter().all(|v| v.is_finite()).then_some(inv)
}

/// C − C Jᵀ (I + J C Jᵀ)⁻¹ J C: the covariance after adding rows J (Woodbury), and
/// log det(I + J C Jᵀ).
fn update(c: &DMatrix<f64>, j: &DMatrix<f64>) -> Option<(DMatrix<f64>, f64)> {
    let cj = c * j.transpose();
    let mut s = j * &cj;
    for k in 0..s.nrows() {
        s[(k, k)] += 1.0;
    }
    let chol = s.cholesky()?;
    let logdet = 2.0 * chol.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
    let new = c - &cj * chol.solve(&cj.transpose());
    Some((new, logdet))
}

fn gain(criterion: &Criterion, c: &DMatrix<f64>, new: &DMatrix<f64>, logdet: f64) -> f64 {
    match criterion {
        Criterion::DOptimal => logdet,
        Criterion::Target(w) => w
            .iter()
            .map(|&(k, wk)| wk * (c[(k, k)] - new[(k, k)]))
            .sum(),
        Criterion::Weakest(w) => {
            // as a ratio to the worst relative variance before the step, so that the
            // gain is of order one whatever the scale (MIN_GAIN compares it)
            let worst = w
                .iter()
                .map(|&(k, wk)| wk * c[(k, k)])
                .fold(f64::MIN_POSITIVE, f64::max);
            w.iter()
                .map(|&(k, wk)| {
                    (wk * c[(k, k)] / worst).powi(4) - (wk * new[(k, k)] / worst).powi(4)
                })
                .sum()
        }
    }
}

/// Chooses up to `n` of `candidates` (each a block of rows with the columns of
/// `base`) greedily; `ridge` is the diagonal added where `base` is singular.
/// None when even the ridged information cannot be inverted.
pub fn greedy(
    base: &DMatrix<f64>,
    ridge: &[f64],
    candidates: &[DMatrix<f64>],
    n: usize,
    criterion: &Criterion,
) -> Option<Selection> {
    greedy_groups(
        base,
        ridge,
        candidates,
        &vec![0; candidates.len()],
        &[n],
        criterion,
    )
}

/// [`greedy`] with a quota per group: `group[i]` is candidate i's group, and
/// `quotas[g]` tests are chosen among group g's candidates, the groups in turn, each
/// step from the information of everything chosen before (a plan's per-tire
/// allocation: n tests for each tire). `exhausted` when a group ran out of
/// candidates that add information before its quota.
pub fn greedy_groups(
    base: &DMatrix<f64>,
    ridge: &[f64],
    candidates: &[DMatrix<f64>],
    group: &[usize],
    quotas: &[usize],
    criterion: &Criterion,
) -> Option<Selection> {
    let ridged = is_singular(base, ridge);
    let mut f = base.clone();
    if ridged {
        f += DMatrix::from_diagonal(&DVector::from_column_slice(ridge));
    }
    let base_covariance = spd_inverse(&f)?;
    let mut c = base_covariance.clone();
    let mut taken = vec![false; candidates.len()];
    let (mut order, mut gains, mut covariances) = (Vec::new(), Vec::new(), Vec::new());
    let mut exhausted = false;
    for (g, &quota) in quotas.iter().enumerate() {
        for _ in 0..quota {
            let mut best: Option<(usize, f64, DMatrix<f64>)> = None;
            for (i, j) in candidates.iter().enumerate() {
                if taken[i] || group[i] != g {
                    continue;
                }
                let Some((new, logdet)) = update(&c, j) else {
                    continue;
                };
                let gn = gain(criterion, &c, &new, logdet);
                if gn.is_finite() && best.as_ref().is_none_or(|b| gn > b.1) {
                    best = Some((i, gn, new));
                }
            }
            match best {
                Some((i, gn, new)) if gn > MIN_GAIN => {
                    taken[i] = true;
                    order.push(i);
                    gains.push(gn);
                    c = new;
                    covariances.push(c.clone());
                }
                _ => {
                    exhausted = true;
                    break;
                }
            }
        }
    }
    Some(Selection {
        order,
        gains,
        base_covariance,
        covariances,
        ridged,
        exhausted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(1, v.len(), v)
    }

    fn info(base: &DMatrix<f64>, rows: &[&DMatrix<f64>]) -> DMatrix<f64> {
        let mut f = base.clone();
        for j in rows {
            f += j.transpose() * *j;
        }
        f
    }

    #[test]
    fn greedy_d_optimal_equals_the_best_subset_in_closed_form() {
        // F = I and candidates along the axes: det(I + Σ aaᵀ) = Π_k (1 + Σ_{a on k} s²),
        // so the best single test is 3e₁ (det 10) and the best pair {3e₁, 2e₂}
        // (10 · 5 = 50; 3e₁ + 2.9e₁ gives 18.41, 2e₂ + 2.9e₁ 47.05, 3e₁ + e₃ 20).
        let base = DMatrix::<f64>::identity(3, 3);
        let cands = vec![
            row(&[3.0, 0.0, 0.0]),
            row(&[0.0, 2.0, 0.0]),
            row(&[2.9, 0.0, 0.0]),
            row(&[0.0, 0.0, 1.0]),
        ];
        let ridge = [1.0; 3];
        for n in [1, 2] {
            let s = greedy(&base, &ridge, &cands, n, &Criterion::DOptimal).unwrap();
            // brute force over every subset of size n
            let mut best = (f64::NEG_INFINITY, vec![]);
            for a in 0..cands.len() {
                for b in a..cands.len() {
                    let set: Vec<usize> = if n == 1 { vec![a] } else { vec![a, b] };
                    if n == 1 && b != a || n == 2 && b == a {
                        continue;
                    }
                    let rows: Vec<&DMatrix<f64>> = set.iter().map(|&k| &cands[k]).collect();
                    let d = info(&base, &rows).determinant();
                    if d > best.0 + 1e-12 {
                        best = (d, set);
                    }
                }
            }
            let mut got = s.order.clone();
            got.sort();
            assert_eq!(got, best.1, "n = {n}");
            let closed = if n == 1 { 10.0 } else { 50.0 };
            assert!((best.0 - closed).abs() < 1e-9 * closed);
            // Σ gains = log det(F_final) − log det F (determinant lemma), to rounding.
            let total: f64 = s.gains.iter().sum();
            assert!((total - closed.ln()).abs() < 1e-12, "{total}");
            assert!(!s.ridged);
        }
    }

    #[test]
    fn first_step_is_the_best_single_test_on_a_correlated_problem() {
        // A full base and oblique two-row candidates: step one must be the arg max of
        // det(F + JᵢᵀJᵢ), and the covariances (F + Σ JᵀJ)⁻¹ of the chosen set.
        let base = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, -0.7, 0.5, -0.7, 2.0]);
        let cands: Vec<DMatrix<f64>> = (0..7)
            .map(|i| {
                let t = i as f64;
                DMatrix::from_row_slice(
                    2,
                    3,
                    &[
                        t.sin(),
                        (1.3 * t).cos(),
                        0.2 * t,
                        0.5,
                        -(0.7 * t).sin(),
                        1.0 - 0.1 * t,
                    ],
                )
            })
            .collect();
        let s = greedy(&base, &[1.0; 3], &cands, 3, &Criterion::DOptimal).unwrap();
        let dets: Vec<f64> = cands
            .iter()
            .map(|j| info(&base, &[j]).determinant())
            .collect();
        let arg = (0..dets.len())
            .max_by(|&a, &b| dets[a].total_cmp(&dets[b]))
            .unwrap();
        assert_eq!(s.order[0], arg);
        for (k, cov) in s.covariances.iter().enumerate() {
            let rows: Vec<&DMatrix<f64>> = s.order[..=k].iter().map(|&i| &cands[i]).collect();
            let direct = info(&base, &rows).try_inverse().unwrap();
            // Woodbury updates against a direct inverse: agreement to 1e-12 relative
            assert!((cov - &direct).norm() <= 1e-12 * direct.norm(), "step {k}");
        }
        assert!(s.base_covariance == spd_inverse(&base).unwrap());
    }

    #[test]
    fn target_minimises_the_variance_of_one_coordinate() {
        // F = diag(1, 1): a test on coordinate 1 lowers its variance from 1 to
        // 1/(1 + s²); the D-optimal choice is the larger step on coordinate 0.
        let base = DMatrix::<f64>::identity(2, 2);
        let cands = vec![row(&[3.0, 0.0]), row(&[0.0, 1.0])];
        let d = greedy(&base, &[1.0; 2], &cands, 1, &Criterion::DOptimal).unwrap();
        assert_eq!(d.order, vec![0]);
        let t = greedy(
            &base,
            &[1.0; 2],
            &cands,
            1,
            &Criterion::Target(vec![(1, 1.0)]),
        )
        .unwrap();
        assert_eq!(t.order, vec![1]);
        assert!((t.gains[0] - 0.5).abs() < 1e-15);
        assert!((t.covariances[0][(1, 1)] - 0.5).abs() < 1e-15);
    }

    #[test]
    fn a_singular_start_takes_the_ridge_and_uninformative_candidates_stop_it() {
        // Nothing known about coordinate 1: the ridge (1/4) makes F invertible, the
        // variance starts at 4 = the ridge's; a zero row adds nothing and is not taken.
        let base = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
        let cands = vec![row(&[0.0, 2.0]), row(&[0.0, 0.0])];
        let s = greedy(&base, &[0.25, 0.25], &cands, 2, &Criterion::DOptimal).unwrap();
        assert!(s.ridged);
        assert!((s.base_covariance[(1, 1)] - 4.0).abs() < 1e-12);
        assert_eq!(s.order, vec![0]);
        assert!(s.exhausted);
        assert!((s.covariances[0][(1, 1)] - 1.0 / 4.25).abs() < 1e-12);
    }
}
