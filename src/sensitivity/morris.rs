//! Morris elementary effects (Morris 1991, Technometrics 33, 161–174; μ* of
//! Campolongo, Cariboni & Saltelli 2007).
//!
//! In unit coordinates on a p-level grid with step Δ = p/(2(p − 1)), each trajectory
//! starts at a random grid point and moves one input at a time, in random order, by
//! +Δ (or −Δ where +Δ would leave the cube). The elementary effect of input j is
//! EE_j = (f(x + e_j Δ) − f(x))/Δ per unit of its normalised range; μ* = mean |EE|,
//! σ = standard deviation of EE over the trajectories.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One trajectory: its k + 1 points in unit coordinates, and at each step the input
/// moved with its signed Δ.
pub type Trajectory = (Vec<Vec<f64>>, Vec<(usize, f64)>);

/// `r` trajectories over k inputs.
pub fn trajectories(k: usize, r: usize, levels: usize, seed: u64) -> Vec<Trajectory> {
    let p = levels.max(2);
    let delta = p as f64 / (2.0 * (p - 1) as f64);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..r)
        .map(|_| {
            let mut x: Vec<f64> = (0..k)
                .map(|_| rng.random_range(0..p) as f64 / (p - 1) as f64)
                .collect();
            let mut order: Vec<usize> = (0..k).collect();
            order.shuffle(&mut rng);
            let mut points = vec![x.clone()];
            let mut moves = Vec::with_capacity(k);
            for j in order {
                let step = if x[j] + delta <= 1.0 + 1e-12 {
                    delta
                } else {
                    -delta
                };
                x[j] += step;
                points.push(x.clone());
                moves.push((j, step));
            }
            (points, moves)
        })
        .collect()
}

/// (μ*, σ, μ) per input from outputs `y` (one per point, trajectories in order).
pub fn effects(k: usize, traj: &[Trajectory], y: &[f64]) -> Vec<(f64, f64, f64)> {
    let mut ee: Vec<Vec<f64>> = vec![Vec::new(); k];
    let mut at = 0;
    for (points, moves) in traj {
        for (s, &(j, step)) in moves.iter().enumerate() {
            ee[j].push((y[at + s + 1] - y[at + s]) / step);
        }
        at += points.len();
    }
    ee.iter()
        .map(|e| {
            let n = e.len().max(1) as f64;
            let mu = e.iter().sum::<f64>() / n;
            let mu_star = e.iter().map(|v| v.abs()).sum::<f64>() / n;
            let sd = (e.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
            (mu_star, sd, mu)
        })
        .collect()
}
