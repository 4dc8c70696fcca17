//! Sobol indices by Saltelli sampling on an Owen-scrambled Sobol sequence.
//!
//! References: Saltelli et al. (2010), "Variance based sensitivity analysis of model
//! output", Comput. Phys. Commun. 181, 259–270 (sampling, first-order estimator);
//! Jansen (1999) (total-effect estimator); Burley (2020), "Practical hash-based Owen
//! scrambling" (the sequence, crate `sobol_burley`).
//!
//! With A and B two N × k matrices of independent points in [0, 1)^k (dimensions
//! 0..k and k..2k of one scrambled sequence) and A_B^(j) = A with column j from B:
//!
//! ```text
//! V      = Var(f(A) ∪ f(B))
//! S_j    = mean( (f(B) − f̄) (f(A_B^(j)) − f(A)) ) / V    (Saltelli 2010, Eq. b;
//!          f̄ the mean over A ∪ B, which leaves the expectation unchanged)
//! S_T,j  = mean( (f(A) − f(A_B^(j)))² ) / (2 V)           (Jansen 1999)
//! ```
//!
//! N (k + 2) model runs. Confidence intervals: percentile bootstrap over the N rows.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The unit-cube point of evaluation row `r` of the Saltelli design: rows 0..N are
/// A, N..2N are B, then N rows of A_B^(j) for each j.
pub fn saltelli_point(r: usize, n: usize, k: usize, seed: u32) -> Vec<f64> {
    let (block, i) = (r / n, (r % n) as u32);
    let a = |d: usize| f64::from(sobol_burley::sample(i, d as u32, seed));
    let b = |d: usize| f64::from(sobol_burley::sample(i, (k + d) as u32, seed));
    match block {
        0 => (0..k).map(a).collect(),
        1 => (0..k).map(b).collect(),
        m => {
            let j = m - 2;
            (0..k).map(|d| if d == j { b(d) } else { a(d) }).collect()
        }
    }
}

/// Number of evaluation rows of the design.
pub fn n_rows(n: usize, k: usize) -> usize {
    n * (k + 2)
}

/// Indices of one output, with bootstrap intervals.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolIndices {
    pub first: Vec<f64>,
    pub total: Vec<f64>,
    pub first_ci: Vec<(f64, f64)>,
    pub total_ci: Vec<(f64, f64)>,
    /// Var of the output over A ∪ B
    pub variance: f64,
}

fn estimate(y: &[f64], n: usize, k: usize, rows: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let fa = |i: usize| y[i];
    let fb = |i: usize| y[n + i];
    let fab = |j: usize, i: usize| y[(2 + j) * n + i];
    let m = rows.len() as f64;
    let mean = rows.iter().map(|&i| fa(i) + fb(i)).sum::<f64>() / (2.0 * m);
    let var = rows
        .iter()
        .map(|&i| (fa(i) - mean).powi(2) + (fb(i) - mean).powi(2))
        .sum::<f64>()
        / (2.0 * m - 1.0);
    if var <= 0.0 {
        return (vec![0.0; k], vec![0.0; k]);
    }
    // f(B) centred on the sample mean: the same estimator in expectation, with far
    // less variance when the mean of the output is large against its spread.
    let first = (0..k)
        .map(|j| {
            rows.iter()
                .map(|&i| (fb(i) - mean) * (fab(j, i) - fa(i)))
                .sum::<f64>()
                / m
                / var
        })
        .collect();
    let total = (0..k)
        .map(|j| {
            rows.iter()
                .map(|&i| (fa(i) - fab(j, i)).powi(2))
                .sum::<f64>()
                / m
                / (2.0 * var)
        })
        .collect();
    (first, total)
}

/// Indices from the outputs `y` of all N (k + 2) rows, with `bootstrap` resamples.
pub fn indices(y: &[f64], n: usize, k: usize, bootstrap: usize, seed: u64) -> SobolIndices {
    let all: Vec<usize> = (0..n).collect();
    let (first, total) = estimate(y, n, k, &all);
    let mean = (0..2 * n).map(|i| y[i]).sum::<f64>() / (2 * n) as f64;
    let variance =
        (0..2 * n).map(|i| (y[i] - mean).powi(2)).sum::<f64>() / (2 * n - 1).max(1) as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut fs: Vec<Vec<f64>> = vec![Vec::with_capacity(bootstrap); k];
    let mut ts: Vec<Vec<f64>> = vec![Vec::with_capacity(bootstrap); k];
    let mut rows = vec![0usize; n];
    for _ in 0..bootstrap {
        for r in rows.iter_mut() {
            *r = rng.random_range(0..n);
        }
        let (f, t) = estimate(y, n, k, &rows);
        for j in 0..k {
            fs[j].push(f[j]);
            ts[j].push(t[j]);
        }
    }
    let ci = |v: &mut Vec<f64>| -> (f64, f64) {
        if v.is_empty() {
            return (f64::NAN, f64::NAN);
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        (at(0.025), at(0.975))
    };
    SobolIndices {
        first,
        total,
        first_ci: fs.iter_mut().map(ci).collect(),
        total_ci: ts.iter_mut().map(ci).collect(),
        variance,
    }
}
