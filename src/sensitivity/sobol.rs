//! Sobol indices by Saltelli sampling on Owen-scrambled Sobol sequences.
//!
//! References: Saltelli et al. (2010), "Variance based sensitivity analysis of model
//! output", Comput. Phys. Commun. 181, 259–270 (sampling, first-order estimator);
//! Jansen (1999) (total-effect estimator); Burley (2020), "Practical hash-based Owen
//! scrambling", J. Comput. Graph. Tech. 9(4) (the sequence: crate `sobol_burley`,
//! which scrambles each dimension by a seeded hash — Laine & Karras's nested
//! uniform scramble — and shuffles the index the same way, so that each seed is an
//! independent randomisation of the sequence); Owen (1997), "Monte Carlo variance
//! of scrambled net quadrature", SIAM J. Numer. Anal. 34 (replicates of
//! independent scrambles as the error estimate of randomised QMC).
//!
//! With A and B two N × k matrices of points in [0, 1)^k (dimensions 0..k and
//! k..2k of one scrambled sequence) and A_B^(j) = A with column j from B:
//!
//! ```text
//! V      = Var(f(A) ∪ f(B))
//! S_j    = mean( (f(B) − f̄) (f(A_B^(j)) − f(A)) ) / V    (Saltelli 2010, Eq. b;
//!          f̄ the mean over A ∪ B, which leaves the expectation unchanged)
//! S_T,j  = mean( (f(A) − f(A_B^(j)))² ) / (2 V)           (Jansen 1999)
//! ```
//!
//! N (k + 2) model runs per design. Intervals (95 %):
//!
//! - `replicates` (default): R designs, each an independent scramble (seed of
//!   replicate r from the study's seed and r). The estimate is the mean of the R
//!   replicate estimates Ŝ_r and the interval mean ± t_{R−1, 0.975} · sd(Ŝ_r)/√R.
//!   The replicates are independent and identically distributed, so this is an
//!   honest interval for the quasi-Monte-Carlo error whatever its convergence rate.
//! - `bootstrap`: one design (the sequence seed itself), percentile bootstrap over
//!   its N rows. Resampling rows treats the points as independent, which they are
//!   not: it states the Monte-Carlo error of N random points, far wider than the
//!   error of the scrambled net.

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

/// Number of evaluation rows of one design.
pub fn n_rows(n: usize, k: usize) -> usize {
    n * (k + 2)
}

/// Number of evaluation rows of R designs (replicate after replicate).
pub fn design_rows(n: usize, k: usize, replicates: usize) -> usize {
    replicates * n_rows(n, k)
}

/// The scramble seed of replicate `r` of a study with seed `seed`: SplitMix64's
/// finaliser (Steele, Lea & Flood 2014) of (seed, r), so that neighbouring seeds
/// and replicates get unrelated scrambles.
pub fn replicate_seed(seed: u64, r: usize) -> u32 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((r as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 32) as u32
}

/// The unit-cube point of row `row` of R designs of N base samples: replicate
/// row / (N (k + 2)), scrambled with [`replicate_seed`]. `bootstrap` designs have
/// one replicate scrambled with the sequence seed itself.
pub fn design_point(row: usize, n: usize, k: usize, seed: u64, bootstrap: bool) -> Vec<f64> {
    let m = n_rows(n, k);
    let scramble = if bootstrap {
        seed as u32
    } else {
        replicate_seed(seed, row / m)
    };
    saltelli_point(row % m, n, k, scramble)
}

/// Indices of one output, with 95 % intervals.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolIndices {
    pub first: Vec<f64>,
    pub total: Vec<f64>,
    pub first_ci: Vec<(f64, f64)>,
    pub total_ci: Vec<(f64, f64)>,
    /// Standard errors of `first` and `total`: sd/√R across replicates, or the
    /// bootstrap resamples' sd
    pub first_se: Vec<f64>,
    pub total_se: Vec<f64>,
    /// Var of the output over A ∪ B (mean over replicates)
    pub variance: f64,
}

/// Point estimates (S_j, S_T,j) of one design from its N (k + 2) outputs `y`.
pub fn estimate_design(y: &[f64], n: usize, k: usize) -> (Vec<f64>, Vec<f64>) {
    let all: Vec<usize> = (0..n).collect();
    estimate(y, n, k, &all)
}

fn variance_of(y: &[f64], n: usize) -> f64 {
    let mean = (0..2 * n).map(|i| y[i]).sum::<f64>() / (2 * n) as f64;
    (0..2 * n).map(|i| (y[i] - mean).powi(2)).sum::<f64>() / (2 * n - 1).max(1) as f64
}

/// Mean and sample standard deviation.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, var.sqrt())
}

/// Indices from the outputs `y` of R designs (R N (k + 2) rows, replicate after
/// replicate), with Student-t 95 % intervals across the R ≥ 2 replicate estimates.
pub fn indices_replicates(y: &[f64], n: usize, k: usize, replicates: usize) -> SobolIndices {
    let m = n_rows(n, k);
    let reps: Vec<(Vec<f64>, Vec<f64>)> = (0..replicates)
        .map(|r| estimate_design(&y[r * m..(r + 1) * m], n, k))
        .collect();
    let t = t_quantile_975(replicates.saturating_sub(1).max(1));
    let sqrt_r = (replicates as f64).sqrt();
    // Mean, interval and standard error of S_j (total = false) or S_T,j.
    let summarise = |total: bool| {
        let mut est = Vec::with_capacity(k);
        let mut ci = Vec::with_capacity(k);
        let mut se = Vec::with_capacity(k);
        for j in 0..k {
            let v: Vec<f64> = reps
                .iter()
                .map(|rep| if total { rep.1[j] } else { rep.0[j] })
                .collect();
            let (mean, sd) = mean_sd(&v);
            let s = sd / sqrt_r;
            est.push(mean);
            ci.push((mean - t * s, mean + t * s));
            se.push(s);
        }
        (est, ci, se)
    };
    let (first, first_ci, first_se) = summarise(false);
    let (total, total_ci, total_se) = summarise(true);
    let variance = (0..replicates)
        .map(|r| variance_of(&y[r * m..(r + 1) * m], n))
        .sum::<f64>()
        / replicates as f64;
    SobolIndices {
        first,
        total,
        first_ci,
        total_ci,
        first_se,
        total_se,
        variance,
    }
}

/// t_{ν, 0.975}, the two-sided 95 % quantile of Student's t with ν ≥ 1 degrees of
/// freedom: bisection on the closed-form distribution for integer ν (Abramowitz &
/// Stegun 26.7.3–4: with θ = atan(t/√ν), P(|T| ≤ t) = sin θ Σ_{i<ν/2} c_i cos^{2i} θ
/// for even ν, and (2/π)(θ + sin θ cos θ Σ_{i<(ν−1)/2} d_i cos^{2i} θ) for odd ν,
/// c_0 = d_0 = 1, c_i = c_{i−1} (2i − 1)/(2i), d_i = d_{i−1} (2i)/(2i + 1) — the
/// last sum empty for ν = 1).
pub fn t_quantile_975(nu: usize) -> f64 {
    let central = |t: f64| -> f64 {
        let th = (t / (nu as f64).sqrt()).atan();
        let (s, c2) = (th.sin(), th.cos().powi(2));
        let (mut term, mut sum) = (1.0, 0.0);
        if nu.is_multiple_of(2) {
            for i in 0..nu / 2 {
                if i > 0 {
                    term *= c2 * (2 * i - 1) as f64 / (2 * i) as f64;
                }
                sum += term;
            }
            s * sum
        } else {
            for i in 0..(nu - 1) / 2 {
                if i > 0 {
                    term *= c2 * (2 * i) as f64 / (2 * i + 1) as f64;
                }
                sum += term;
            }
            let cos = th.cos();
            2.0 / std::f64::consts::PI * (th + s * cos * sum)
        }
    };
    // P(|T| ≤ t) rises from 0 at t = 0; t_{1, 0.975} = 12.7 is the largest.
    let (mut lo, mut hi) = (0.0, 20.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if central(mid) < 0.95 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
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

/// Indices from the outputs `y` of all N (k + 2) rows of one design, with
/// percentile-bootstrap intervals from `bootstrap` resamples of its rows.
pub fn indices(y: &[f64], n: usize, k: usize, bootstrap: usize, seed: u64) -> SobolIndices {
    let (first, total) = estimate_design(y, n, k);
    let variance = variance_of(y, n);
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
    let sd = |v: &Vec<f64>| if v.len() < 2 { f64::NAN } else { mean_sd(v).1 };
    SobolIndices {
        first,
        total,
        first_se: fs.iter().map(sd).collect(),
        total_se: ts.iter().map(sd).collect(),
        first_ci: fs.iter_mut().map(ci).collect(),
        total_ci: ts.iter_mut().map(ci).collect(),
        variance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_published_table() {
        // Two-sided 95 % points of Student's t (Abramowitz & Stegun Table 26.10,
        // to the table's 3 decimals), and the normal limit 1.95996 for large ν.
        for (nu, want) in [
            (1, 12.706),
            (2, 4.303),
            (3, 3.182),
            (4, 2.776),
            (7, 2.365),
            (9, 2.262),
            (30, 2.042),
        ] {
            let t = t_quantile_975(nu);
            assert!((t - want).abs() < 6e-4, "ν = {nu}: {t} vs {want}");
        }
        assert!((t_quantile_975(5000) - 1.95996).abs() < 1e-3);
    }

    #[test]
    fn replicate_seeds_differ() {
        let seeds: std::collections::BTreeSet<u32> =
            (0..1000).map(|r| replicate_seed(7, r)).collect();
        assert_eq!(seeds.len(), 1000);
        assert_ne!(replicate_seed(7, 0), replicate_seed(8, 0));
    }
}
