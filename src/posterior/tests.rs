//! The sampler against targets whose answers are known in closed form or by
//! quadrature, and its determinism.
#![allow(clippy::needless_range_loop)] // index loops over small fixed matrices read best

use super::diagnostics::{effective_sample_size, normal_quantile, split_rhat};
use super::*;

/// N(μ, Σ) in 3-D with Σ from correlations 0.9 and −0.3 and scales 1, 10, 0.01:
/// badly scaled and correlated, which the stretch move's affine invariance ignores.
struct Gaussian {
    mu: [f64; 3],
    prec: [[f64; 3]; 3],
    cov: [[f64; 3]; 3],
}

fn gaussian() -> Gaussian {
    let s = [1.0, 10.0, 0.01];
    let r = [[1.0, 0.9, 0.0], [0.9, 1.0, -0.3], [0.0, -0.3, 1.0]];
    let cov = nalgebra::Matrix3::from_fn(|i, j| r[i][j] * s[i] * s[j]);
    let prec = cov.try_inverse().unwrap();
    Gaussian {
        mu: [1.0, -20.0, 0.05],
        prec: std::array::from_fn(|i| std::array::from_fn(|j| prec[(i, j)])),
        cov: std::array::from_fn(|i| std::array::from_fn(|j| cov[(i, j)])),
    }
}

impl LogDensity for Gaussian {
    fn dim(&self) -> usize {
        3
    }
    fn log_density(&self, x: &[f64]) -> f64 {
        let d: Vec<f64> = (0..3).map(|i| x[i] - self.mu[i]).collect();
        let mut q = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                q += d[i] * self.prec[i][j] * d[j];
            }
        }
        -0.5 * q
    }
}

fn starts(dim: usize, walkers: usize, centre: &[f64], scale: &[f64], seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..walkers)
        .map(|_| {
            (0..dim)
                .map(|k| centre[k] + scale[k] * (rng.random::<f64>() - 0.5))
                .collect()
        })
        .collect()
}

fn column(c: &Chains, k: usize, burn: usize) -> Vec<Vec<f64>> {
    (0..c.walkers).map(|w| c.trace(w, k, burn)).collect()
}

#[test]
fn a_gaussian_posterior_has_the_analytic_mean_and_covariance() {
    // Mean within 4 Monte-Carlo standard errors (σ/√ESS), variances within 4·√(2/ESS)
    // relative (the standard error of a variance estimate), correlation within
    // 4·(1 − ρ²)/√ESS: checks that fail with probability ~1e-4 each when the sampler
    // is right, and certainly when it is wrong by more.
    let g = gaussian();
    let settings = EnsembleSettings {
        walkers: 32,
        steps: 6000,
        ..EnsembleSettings::default()
    };
    let c = sample(&g, &starts(3, 32, &g.mu, &[1.0, 10.0, 0.01], 7), &settings).unwrap();
    let burn = 1000;
    let acc = c.acceptance_fraction();
    assert!(acc > 0.2 && acc < 0.8, "acceptance {acc}");
    let cols: Vec<Vec<f64>> = (0..3).map(|k| column(&c, k, burn).concat()).collect();
    let n = cols[0].len() as f64;
    let mean: Vec<f64> = cols.iter().map(|v| v.iter().sum::<f64>() / n).collect();
    let cov = |a: usize, b: usize| {
        cols[a]
            .iter()
            .zip(&cols[b])
            .map(|(x, y)| (x - mean[a]) * (y - mean[b]))
            .sum::<f64>()
            / (n - 1.0)
    };
    for k in 0..3 {
        let ess = effective_sample_size(&column(&c, k, burn));
        let sd = g.cov[k][k].sqrt();
        assert!(ess > 400.0, "ESS {ess} for parameter {k}");
        assert!(
            (mean[k] - g.mu[k]).abs() < 4.0 * sd / ess.sqrt(),
            "mean {k}: {} vs {}",
            mean[k],
            g.mu[k]
        );
        let rel = cov(k, k) / g.cov[k][k] - 1.0;
        assert!(
            rel.abs() < 4.0 * (2.0 / ess).sqrt(),
            "variance {k}: {rel:+.3} relative (ESS {ess:.0})"
        );
        let rhat = split_rhat(&column(&c, k, burn));
        assert!(rhat < 1.01, "R̂ {rhat} for parameter {k}");
    }
    let rho = cov(0, 1) / (cov(0, 0) * cov(1, 1)).sqrt();
    let ess = effective_sample_size(&column(&c, 0, burn));
    assert!(
        (rho - 0.9).abs() < 4.0 * (1.0 - 0.81) / ess.sqrt() + 0.01,
        "ρ {rho}"
    );
}

/// A banana: x ~ N(0, 1), y | x ~ N(b x², 1), b = 1.
struct Banana;
impl LogDensity for Banana {
    fn dim(&self) -> usize {
        2
    }
    fn log_density(&self, v: &[f64]) -> f64 {
        let (x, y) = (v[0], v[1]);
        -0.5 * x * x - 0.5 * (y - x * x).powi(2)
    }
}

/// Φ(x) by Simpson's rule on φ over [min(−10, x − 1), x].
fn normal_cdf(x: f64) -> f64 {
    // Simpson on [−10, x] with 4000 intervals: error far below 1e-8.
    let a = (-10.0_f64).min(x - 1.0);
    let m = 4000;
    let h = (x - a) / m as f64;
    let phi = |t: f64| (-0.5 * t * t).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let mut s = phi(a) + phi(x);
    for i in 1..m {
        s += phi(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

#[test]
fn a_banana_has_the_marginal_quantiles_of_quadrature() {
    // P(Y ≤ q) = ∫ φ(x) Φ(q − x²) dx by Simpson's rule; the sampled 5, 50, 95 %
    // quantiles of y must give CDF values within 0.02 of 0.05, 0.5, 0.95 (the
    // binomial standard error of a quantile's probability at ESS ≥ 400 is below
    // 0.025/2), and x's within 0.02 of Φ at its quantiles (x is exactly N(0, 1)).
    let settings = EnsembleSettings {
        walkers: 40,
        steps: 5000,
        ..EnsembleSettings::default()
    };
    let c = sample(
        &Banana,
        &starts(2, 40, &[0.0, 1.0], &[1.0, 1.0], 3),
        &settings,
    )
    .unwrap();
    let burn = 1000;
    let cdf_y = |q: f64| {
        let m = 2000;
        let (a, b) = (-8.0, 8.0);
        let h = (b - a) / m as f64;
        let f = |x: f64| {
            (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt() * normal_cdf(q - x * x)
        };
        let mut s = f(a) + f(b);
        for i in 1..m {
            s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    };
    for (k, cdf) in [(0usize, &normal_cdf as &dyn Fn(f64) -> f64), (1, &cdf_y)] {
        let mut v = column(&c, k, burn).concat();
        v.sort_by(f64::total_cmp);
        let ess = effective_sample_size(&column(&c, k, burn));
        assert!(ess > 400.0, "ESS {ess} for {k}");
        for p in [0.05, 0.5, 0.95] {
            let q = v[(p * v.len() as f64) as usize];
            let got = cdf(q);
            assert!(
                (got - p).abs() < 0.02,
                "param {k}: quantile {p} at {q}, CDF there {got}"
            );
        }
    }
}

#[test]
fn same_seed_same_chains_at_any_thread_count() {
    let g = gaussian();
    let settings = EnsembleSettings {
        walkers: 16,
        steps: 200,
        ..EnsembleSettings::default()
    };
    let s = starts(3, 16, &g.mu, &[1.0, 10.0, 0.01], 1);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| sample(&g, &s, &settings).unwrap())
    };
    assert_eq!(run(1), run(2));
    let other = sample(
        &g,
        &s,
        &EnsembleSettings {
            seed: 2,
            ..settings.clone()
        },
    )
    .unwrap();
    assert_ne!(other.samples, run(1).samples);
}

#[test]
fn diagnostics_on_known_chains() {
    // Independent N(0,1) draws: τ ≈ 1 (within 0.2), R̂ ≈ 1; an AR(1) chain with
    // φ = 0.9 has τ = (1 + φ)/(1 − φ) = 19 (within 20 %); chains with different
    // means give R̂ far above 1.01. Φ⁻¹ at known points to 1e-8.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut gauss = || {
        // Box–Muller
        let (u, v): (f64, f64) = (rng.random(), rng.random());
        (-2.0 * (1.0 - u).ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    };
    let iid: Vec<Vec<f64>> = (0..8)
        .map(|_| (0..4000).map(|_| gauss()).collect())
        .collect();
    let (tau, _) = super::diagnostics::autocorrelation_time(&iid);
    assert!((tau - 1.0).abs() < 0.2, "τ {tau}");
    assert!((split_rhat(&iid) - 1.0).abs() < 0.01);
    let ar: Vec<Vec<f64>> = (0..8)
        .map(|_| {
            let mut x = 0.0;
            (0..20000)
                .map(|_| {
                    x = 0.9 * x + (1.0f64 - 0.81).sqrt() * gauss();
                    x
                })
                .collect()
        })
        .collect();
    let (tau, _) = super::diagnostics::autocorrelation_time(&ar);
    assert!((tau / 19.0 - 1.0).abs() < 0.2, "AR(1) τ {tau}");
    let shifted: Vec<Vec<f64>> = iid
        .iter()
        .enumerate()
        .map(|(i, c)| c.iter().map(|v| v + i as f64 * 0.5).collect())
        .collect();
    assert!(split_rhat(&shifted) > 1.1);
    assert!((normal_quantile(0.975) - 1.959963984540054).abs() < 1e-8);
    assert!((normal_quantile(0.5)).abs() < 1e-12);
    assert!((normal_quantile(0.001) + 3.090232306167814).abs() < 1e-8);
}

#[test]
fn independent_ensembles_do_not_see_each_other_and_runs_continue() {
    // With 2 ensembles, moving the second ensemble's starts leaves the first's
    // chains bit for bit (its walkers draw partners from their own ensemble only).
    let g = gaussian();
    let settings = EnsembleSettings {
        walkers: 16,
        steps: 100,
        ensembles: 2,
        ..EnsembleSettings::default()
    };
    let s = starts(3, 16, &g.mu, &[1.0, 10.0, 0.01], 4);
    let mut moved = s.clone();
    for x in &mut moved[8..] {
        x[0] += 0.5;
    }
    let (a, b) = (
        sample(&g, &s, &settings).unwrap(),
        sample(&g, &moved, &settings).unwrap(),
    );
    for t in 0..100 {
        for w in 0..8 {
            assert_eq!(a.at(t, w), b.at(t, w), "step {t} walker {w}");
        }
    }
    assert_ne!(a.at(99, 8), b.at(99, 8));
    // 60 steps then 40 more are the 100 steps of one run.
    let mut e = Ensemble::new(&g, &s, &settings, 1).unwrap();
    e.advance(&g, 60, &|_| {});
    e.advance(&g, 40, &|_| {});
    assert_eq!(e.chains, a);
    // Thinning keeps every 4th step's state.
    let mut t = Ensemble::new(&g, &s, &settings, 4).unwrap();
    t.advance(&g, 100, &|_| {});
    assert_eq!(t.chains.steps, 25);
    assert_eq!(t.chains.at(24, 3), a.at(99, 3));
    assert_eq!(t.chains.at(0, 3), a.at(3, 3));
}

#[test]
fn ensemble_rhat_is_one_for_agreeing_ensembles_and_large_for_disagreeing() {
    // 4 ensembles of 8 iid N(0,1) chains of 500: R̂ within 0.01 of 1; the same with
    // the last ensemble shifted by 0.5 sd: R̂ > 1.02 (the between-ensemble variance
    // of the halves' means, ≈ 0.054, over a within variance ≈ 1.06: R̂ ≈ 1.025).
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut gauss = || {
        let (u, v): (f64, f64) = (rng.random(), rng.random());
        (-2.0 * (1.0 - u).ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    };
    let iid: Vec<Vec<f64>> = (0..32)
        .map(|_| (0..500).map(|_| gauss()).collect())
        .collect();
    let r = super::diagnostics::split_rhat_ensembles(&iid, 4);
    assert!((r - 1.0).abs() < 0.01, "R̂ {r}");
    let shifted: Vec<Vec<f64>> = iid
        .iter()
        .enumerate()
        .map(|(i, c)| {
            c.iter()
                .map(|v| v + if i >= 24 { 0.5 } else { 0.0 })
                .collect()
        })
        .collect();
    let r = super::diagnostics::split_rhat_ensembles(&shifted, 4);
    assert!(r > 1.02, "R̂ {r}");
}
