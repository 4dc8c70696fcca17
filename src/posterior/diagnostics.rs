//! Convergence diagnostics of a set of chains (one per walker, burn-in dropped).
//!
//! - Integrated autocorrelation time τ of the walker-averaged autocorrelation
//!   function, τ = 1 + 2 Σ_{t=1}^{M} ρ̂(t), with Sokal's automatic window: the
//!   smallest M ≥ c τ(M), c = 5 (the estimator emcee uses).
//! - Effective sample size, ESS = (walkers × steps) / τ.
//! - Rank-normalised split-R̂ (Vehtari et al. 2021, §4): each chain split in two
//!   halves, the draws replaced by the normal quantiles of their pooled ranks,
//!   z = Φ⁻¹((r − 3/8) / (S + 1/4)), then R̂ = √(((n − 1)/n W + B/n) / W) over the
//!   halves. Their thresholds: ESS ≥ 400 (bulk) and R̂ ≤ 1.01. With several
//!   independent ensembles, [`split_rhat_ensembles`] pools each ensemble's walkers
//!   into one chain (its halves in time), the setting those thresholds are made
//!   for (a few long chains), where one walker's chain alone is too short.

/// τ, with the window M it used.
pub fn autocorrelation_time(chains: &[Vec<f64>]) -> (f64, usize) {
    let n = chains.iter().map(Vec::len).min().unwrap_or(0);
    if n < 4 {
        return (f64::NAN, 0);
    }
    // The autocovariance of each chain about its own mean, averaged over chains,
    // lag by lag up to the window (O(n M), not O(n²)).
    let max_lag = n / 2;
    let centred: Vec<Vec<f64>> = chains
        .iter()
        .map(|c| {
            let c = &c[..n];
            let mean = c.iter().sum::<f64>() / n as f64;
            c.iter().map(|v| v - mean).collect()
        })
        .collect();
    let acf = |t: usize| -> f64 {
        centred
            .iter()
            .map(|d| {
                d[..n - t]
                    .iter()
                    .zip(&d[t..])
                    .map(|(x, y)| x * y)
                    .sum::<f64>()
                    / n as f64
            })
            .sum()
    };
    let c0 = acf(0);
    if c0 <= 0.0 {
        return (1.0, 0);
    }
    let mut tau = 1.0;
    for m in 1..max_lag {
        tau += 2.0 * acf(m) / c0;
        if m as f64 >= 5.0 * tau {
            return (tau.max(1.0 / n as f64), m);
        }
    }
    (tau.max(1.0 / n as f64), max_lag)
}

/// ESS over all chains.
pub fn effective_sample_size(chains: &[Vec<f64>]) -> f64 {
    let n = chains.iter().map(Vec::len).min().unwrap_or(0);
    let (tau, _) = autocorrelation_time(chains);
    (chains.len() * n) as f64 / tau
}

pub use crate::calibrate::repeatability::normal_quantile;

/// Rank-normalised split-R̂.
pub fn split_rhat(chains: &[Vec<f64>]) -> f64 {
    let n = chains.iter().map(Vec::len).min().unwrap_or(0) / 2;
    if n < 2 || chains.is_empty() {
        return f64::NAN;
    }
    let halves: Vec<Vec<f64>> = chains
        .iter()
        .flat_map(|c| [c[..n].to_vec(), c[n..2 * n].to_vec()])
        .collect();
    rank_normalised_rhat(&halves)
}

/// Rank-normalised split-R̂ over independent ensembles: walkers `e·m..(e + 1)·m`
/// (m = walkers / ensembles) form ensemble e, whose first halves (in time) pooled
/// are one sequence and second halves another — R̂ between 2 × ensembles
/// sequences, as Vehtari et al. compute it between split chains.
pub fn split_rhat_ensembles(chains: &[Vec<f64>], ensembles: usize) -> f64 {
    let e = ensembles.max(1);
    let n = chains.iter().map(Vec::len).min().unwrap_or(0) / 2;
    if n < 2 || chains.len() < e || !chains.len().is_multiple_of(e) {
        return f64::NAN;
    }
    let m = chains.len() / e;
    let halves: Vec<Vec<f64>> = (0..e)
        .flat_map(|g| {
            let walkers = &chains[g * m..(g + 1) * m];
            [
                walkers
                    .iter()
                    .flat_map(|c| c[..n].iter().copied())
                    .collect(),
                walkers
                    .iter()
                    .flat_map(|c| c[n..2 * n].iter().copied())
                    .collect(),
            ]
        })
        .collect();
    rank_normalised_rhat(&halves)
}

/// R̂ of equal-length sequences after replacing the draws by the normal scores of
/// their pooled ranks.
fn rank_normalised_rhat(halves: &[Vec<f64>]) -> f64 {
    let n = halves.iter().map(Vec::len).min().unwrap_or(0);
    if n < 2 || halves.len() < 2 {
        return f64::NAN;
    }
    // Pooled ranks (average rank for ties), then normal scores.
    let mut all: Vec<(f64, usize, usize)> = halves
        .iter()
        .enumerate()
        .flat_map(|(h, c)| c[..n].iter().enumerate().map(move |(i, &v)| (v, h, i)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let s = all.len() as f64;
    let mut z = vec![vec![0.0; n]; halves.len()];
    let mut i = 0;
    while i < all.len() {
        let mut j = i;
        while j + 1 < all.len() && all[j + 1].0 == all[i].0 {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        let score = normal_quantile((rank - 0.375) / (s + 0.25));
        for &(_, h, k) in &all[i..=j] {
            z[h][k] = score;
        }
        i = j + 1;
    }
    let m = z.len() as f64;
    let nf = n as f64;
    let means: Vec<f64> = z.iter().map(|c| c.iter().sum::<f64>() / nf).collect();
    let grand = means.iter().sum::<f64>() / m;
    let b = nf / (m - 1.0) * means.iter().map(|v| (v - grand).powi(2)).sum::<f64>();
    let w = z
        .iter()
        .zip(&means)
        .map(|(c, mu)| c.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / (nf - 1.0))
        .sum::<f64>()
        / m;
    (((nf - 1.0) / nf * w + b / nf) / w).sqrt()
}
