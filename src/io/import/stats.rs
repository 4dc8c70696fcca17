//! A window's mean and its standard uncertainty, and the slip of a sample
//! (docs/formats.md "Raw rig records", "Means and their σ").
//!
//! The rule, exactly. For the n samples x of a window (n ≥ 2):
//!
//! - mean x̄ and sample standard deviation s (divisor n − 1);
//! - autocorrelation ρ_k = c_k / c_0 with c_k = (1/n) Σ_{t<n−k} (x_t − x̄)(x_{t+k} − x̄)
//!   (all lags at once by FFT, O(n log n));
//! - integrated autocorrelation time τ(M) = 1 + 2 Σ_{k=1}^{M} ρ_k, summed up to
//!   Sokal's automatic window: the smallest M ≥ 1 with M ≥ 5·τ(M). If no M < n
//!   meets it (a window too short for its correlation) the largest τ(M) is taken
//!   and `converged` is false. τ is floored at 1: a sum below 1 from noise would
//!   claim more independent samples than there are;
//! - n_eff = n/τ and σ_mean = s/√n_eff = s·√(τ/n);
//! - the σ reported is σ = max(σ_mean, q/√12), q the sensor's resolution (one
//!   count). The floor is the standard deviation of a rounding error uniform over
//!   one count: it does not average away when the signal sits within one count
//!   (s ≈ 0). It is a maximum, not a sum in quadrature: when the signal dithers
//!   over many counts the rounding is already part of s.
//!
//! Slip is Eq. 30's: s = (ω R_e − V)/V with R_e an effective rolling radius, so
//! traction s > 0 and braking s < 0; [`slip_in`] gives it in a campaign's
//! convention.

use crate::io::checks::plausibility::SlipConvention;

/// Sokal's window constant: the sum stops at the first M ≥ C·τ(M).
pub const SOKAL_C: f64 = 5.0;

/// The integrated autocorrelation time of a series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tau {
    /// τ_int (≥ 1)
    pub tau: f64,
    /// the window M the sum stopped at
    pub window: usize,
    /// false: no M < n met M ≥ 5·τ(M); τ is the largest τ(M), the σ a rough one
    pub converged: bool,
}

/// A window's mean and its σ (module rule).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowMean {
    pub n: usize,
    pub mean: f64,
    /// sample standard deviation s (divisor n − 1)
    pub sd: f64,
    pub tau: Tau,
    /// n/τ
    pub n_eff: f64,
    /// s/√n_eff
    pub sigma_mean: f64,
    /// max(σ_mean, resolution/√12): the σ to report
    pub sigma: f64,
}

/// ρ_0…ρ_{n−1} of `x` (ρ_0 = 1); all zeros after ρ_0 for a constant series.
pub fn autocorrelation(x: &[f64]) -> Vec<f64> {
    use rustfft::num_complex::Complex;
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let len = (2 * n).next_power_of_two();
    let mut a: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v - mean, 0.0)).collect();
    a.resize(len, Complex::new(0.0, 0.0));
    let mut planner = rustfft::FftPlanner::<f64>::new();
    planner.plan_fft_forward(len).process(&mut a);
    for c in a.iter_mut() {
        *c = Complex::new(c.norm_sqr(), 0.0);
    }
    planner.plan_fft_inverse(len).process(&mut a);
    let c0 = a[0].re;
    if c0 <= 0.0 || !c0.is_finite() {
        let mut rho = vec![0.0; n];
        rho[0] = 1.0;
        return rho;
    }
    a[..n].iter().map(|c| c.re / c0).collect()
}

/// τ_int of `x` by Sokal's automatic window (module rule).
pub fn integrated_time(x: &[f64]) -> Tau {
    let rho = autocorrelation(x);
    let mut tau = 1.0;
    let mut largest = Tau {
        tau: 1.0,
        window: 0,
        converged: false,
    };
    for (m, r) in rho.iter().enumerate().skip(1) {
        tau += 2.0 * r;
        if tau > largest.tau {
            largest = Tau {
                tau,
                window: m,
                converged: false,
            };
        }
        if m as f64 >= SOKAL_C * tau {
            return Tau {
                tau: tau.max(1.0),
                window: m,
                converged: true,
            };
        }
    }
    largest
}

/// The mean of `x` and its σ (module rule); `resolution` is the sensor's one count
/// in the values' unit (0: no floor). Err: fewer than two samples, a value that is
/// not finite, or a resolution that is not finite and ≥ 0.
pub fn window_mean(x: &[f64], resolution: f64) -> Result<WindowMean, String> {
    let n = x.len();
    if n < 2 {
        return Err(format!(
            "a window of {n} sample(s) has no spread: at least 2 are needed"
        ));
    }
    if let Some(k) = x.iter().position(|v| !v.is_finite()) {
        return Err(format!("sample {k} of the window is not a finite number"));
    }
    if !(resolution.is_finite() && resolution >= 0.0) {
        return Err(format!("resolution {resolution} must be finite and ≥ 0"));
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let ss: f64 = x.iter().map(|v| (v - mean) * (v - mean)).sum();
    let sd = (ss / (n - 1) as f64).sqrt();
    let tau = integrated_time(x);
    let n_eff = n as f64 / tau.tau;
    let sigma_mean = sd / n_eff.sqrt();
    Ok(WindowMean {
        n,
        mean,
        sd,
        tau,
        n_eff,
        sigma_mean,
        sigma: sigma_mean.max(resolution / 12f64.sqrt()),
    })
}

/// Eq. 30's slip s = (ω R_e − V)/V: ω in rad/s, V in m/s, R_e in m. Not finite
/// when V = 0 (the steady-window rule refuses such a sample).
pub fn slip_from(omega: f64, v: f64, r_e: f64) -> f64 {
    (omega * r_e - v) / v
}

/// [`slip_from`] for each sample.
pub fn slip_series(omega: &[f64], v: &[f64], r_e: f64) -> Vec<f64> {
    omega
        .iter()
        .zip(v)
        .map(|(&w, &v)| slip_from(w, v, r_e))
        .collect()
}

/// Eq. 30's slip `s` written in `convention`: unchanged for `eq30`, negated for
/// `braking_positive` (brake slip (V − ωR_e)/V). The inverse of
/// [`SlipConvention::to_eq30`].
pub fn slip_in(convention: SlipConvention, s: f64) -> f64 {
    match convention {
        SlipConvention::Eq30 => s,
        SlipConvention::BrakingPositive => -s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fft_autocorrelation_matches_the_direct_sum() {
        let x: Vec<f64> = (0..37)
            .map(|k| ((k * k) % 11) as f64 + 0.3 * k as f64)
            .collect();
        let n = x.len();
        let m = x.iter().sum::<f64>() / n as f64;
        let c = |k: usize| (0..n - k).map(|t| (x[t] - m) * (x[t + k] - m)).sum::<f64>();
        let rho = autocorrelation(&x);
        for (k, r) in rho.iter().enumerate() {
            assert!((r - c(k) / c(0)).abs() < 1e-12, "lag {k}");
        }
    }

    #[test]
    fn white_noise_and_constant_series() {
        // alternating signs: ρ_1 ≈ −1, τ floored at 1
        let x: Vec<f64> = (0..100)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let w = window_mean(&x, 0.0).unwrap();
        assert_eq!(w.tau.tau, 1.0);
        assert!((w.sigma_mean - w.sd / 10.0).abs() < 1e-15);
        // a constant signal: s = 0, the resolution floor q/√12
        let w = window_mean(&[5.0; 20], 0.5).unwrap();
        assert_eq!((w.mean, w.sd), (5.0, 0.0));
        assert!((w.sigma - 0.5 / 12f64.sqrt()).abs() < 1e-15);
        assert!(window_mean(&[1.0], 0.0).is_err());
        assert!(window_mean(&[1.0, f64::NAN], 0.0).is_err());
        assert!(window_mean(&[1.0, 2.0], -1.0).is_err());
    }

    #[test]
    fn slip_signs() {
        // braking: the wheel turns slower than it rolls
        let s = slip_from(9.0, 3.0, 0.3);
        assert!((s + 0.1).abs() < 1e-15);
        assert!(slip_from(11.0, 3.0, 0.3) > 0.0);
        assert_eq!(slip_in(SlipConvention::BrakingPositive, s), -s);
        assert_eq!(slip_in(SlipConvention::Eq30, s), s);
        assert_eq!(
            SlipConvention::BrakingPositive.to_eq30(slip_in(SlipConvention::BrakingPositive, s)),
            s
        );
        assert_eq!(slip_series(&[9.0, 10.0], &[3.0, 3.0], 0.3).len(), 2);
    }
}
