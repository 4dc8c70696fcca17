//! Whether a fit describes its data: the warnings every report leads with.
//!
//! - **Reduced χ² far above 1**: with ν = n − p degrees of freedom, χ² of a model
//!   that describes data with the stated σ follows a χ²(ν) distribution. The fit is
//!   flagged when χ²/ν > [`MAX_REDUCED_CHI2`] *and* the upper-tail probability is
//!   below [`CHI2_TAIL`] (Wilson–Hilferty: (χ²/ν)^⅓ is nearly normal with mean
//!   1 − 2/(9ν) and variance 2/(9ν)), so that neither a few data nor many data
//!   with a slight excess raise it.
//! - **More than half the free inputs at a bound**: the box, not the data, decides
//!   the result.
//! - **Residuals that trend with a test condition** (|s|, s, V, F_z, ice
//!   temperature): Spearman's rank correlation ρ of the force tests' weighted
//!   residuals with the variable (ties share their mean rank), tested by
//!   z = ρ √(n − 1), normal under no trend for n ≳ 10; flagged when the two-sided
//!   p < [`TREND_P`] / 5 (Bonferroni over the five variables) and n ≥ 10. A trend
//!   says the model's form, not only its inputs, misses the data. When the
//!   measured F_x/F_z rises with |s| while the prediction does not move with it,
//!   the warning adds that the direct observation predicts no slip dependence and
//!   points to `observation = "brush"` (docs/model.md §10).

use super::fit::{Observed, ResidualRow, TireFit};

/// Reduced χ² above which a fit may be called a misfit.
pub const MAX_REDUCED_CHI2: f64 = 2.0;
/// Upper-tail probability of χ² below which the excess is not chance.
pub const CHI2_TAIL: f64 = 1e-3;
/// z of the one-sided normal quantile of [`CHI2_TAIL`].
const Z_TAIL: f64 = 3.090232306167813;

/// Two-sided p below which (Bonferroni-divided by the five variables) a residual
/// trend is flagged.
pub const TREND_P: f64 = 1e-3;

/// Ranks 1..n of `x`, ties sharing their mean rank.
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// Spearman's ρ of `x` and `y` (Pearson's correlation of their ranks); None when
/// either is constant.
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    let (rx, ry) = (ranks(x), ranks(y));
    let n = rx.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// Two-sided normal tail probability of |z| (Abramowitz & Stegun 7.1.26 for erfc,
/// absolute error below 1.5e-7).
fn two_sided_p(z: f64) -> f64 {
    let x = z.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    (poly * (-x * x).exp()).clamp(0.0, 1.0)
}

/// The residual trends of one tire's force tests: (variable, ρ, p) for each
/// variable whose trend passes the test above, strongest first.
pub fn trends(tf: &TireFit) -> Vec<(&'static str, f64, f64)> {
    let rows: Vec<_> = tf
        .residuals
        .iter()
        .filter(|r| r.quantity == Observed::Force)
        .collect();
    let n = rows.len();
    if n < 10 {
        return Vec::new();
    }
    let res: Vec<f64> = rows.iter().map(|r| r.residual).collect();
    type Var = (&'static str, fn(&ResidualRow) -> f64);
    let vars: [Var; 5] = [
        ("|slip|", |r| r.slip.abs()),
        ("slip", |r| r.slip),
        ("speed", |r| r.speed),
        ("load", |r| r.load),
        ("ice temperature", |r| r.ice_temp_c),
    ];
    let mut out: Vec<(&'static str, f64, f64)> = vars
        .iter()
        .filter_map(|(name, f)| {
            let x: Vec<f64> = rows.iter().map(|r| f(r)).collect();
            let rho = spearman(&x, &res)?;
            let p = two_sided_p(rho * ((n - 1) as f64).sqrt());
            (p < TREND_P / vars.len() as f64).then_some((*name, rho, p))
        })
        .collect();
    out.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    out
}

/// The trend warning of one tire, if its residuals trend with a condition.
fn trend_warning(tf: &TireFit) -> Option<String> {
    let t = trends(tf);
    let (var, rho, p) = *t.first()?;
    let others: Vec<String> = t[1..]
        .iter()
        .map(|(v, r, _)| format!("{v} (ρ = {r:.2})"))
        .collect();
    let mut w = format!(
        "the residuals trend with {var} (Spearman ρ = {rho:.2}, p = {p:.1e} over {} force tests{}): the model's form misses how the force depends on it, not only its inputs",
        tf.residuals.iter().filter(|r| r.quantity == Observed::Force).count(),
        if others.is_empty() {
            String::new()
        } else {
            format!("; also {}", others.join(", "))
        }
    );
    // Measured friction rising with |s| while the prediction stays flat in it: the
    // direct observation (μ_total F_z at any slip) has no slip build-up.
    let rows: Vec<_> = tf
        .residuals
        .iter()
        .filter(|r| r.quantity == Observed::Force)
        .collect();
    let s: Vec<f64> = rows.iter().map(|r| r.slip.abs()).collect();
    let meas: Vec<f64> = rows.iter().map(|r| r.measured.abs() / r.load).collect();
    let pred: Vec<f64> = rows.iter().map(|r| r.predicted.abs() / r.load).collect();
    let rises = spearman(&s, &meas).is_some_and(|r| r > 0.5);
    let flat = spearman(&s, &pred).is_none_or(|r| r.abs() < 0.2);
    if (var == "|slip|" || var == "slip") && rises && flat {
        w.push_str(
            "; the measured force rises with |s| but the prediction does not change with slip: this observation predicts no slip dependence — `observation = \"brush\"` (docs/model.md §10) models the force's build-up with slip",
        );
    }
    Some(w)
}

/// The Wilson–Hilferty z-score of χ² with ν degrees of freedom.
pub fn chi2_z(chi2: f64, dof: f64) -> f64 {
    let v = 2.0 / (9.0 * dof);
    ((chi2 / dof).cbrt() - (1.0 - v)) / v.sqrt()
}

/// Whether χ² on `n_data` rows with `n_free` inputs fails the test above (it cannot
/// fail without degrees of freedom: see [`describes_data`]).
pub fn fails_chi2(chi2: f64, n_data: usize, n_free: usize) -> bool {
    if n_data <= n_free {
        return false;
    }
    let dof = (n_data - n_free) as f64;
    chi2 / dof > MAX_REDUCED_CHI2 && chi2_z(chi2, dof) > Z_TAIL
}

/// Whether the fit of one tire passes the χ² test above (a fit without an
/// uncertainty analysis, or whose data have no degrees of freedom — a one-test tire
/// made well posed by priors — has no test and is not said to describe its data).
pub fn describes_data(tf: &TireFit) -> bool {
    tf.uncertainty
        .as_ref()
        .is_some_and(|u| u.n_data > u.n_free && !fails_chi2(u.chi2, u.n_data, u.n_free))
}

/// The fit-quality warnings of one tire (empty when it converged and describes its
/// data).
pub fn warnings(tf: &TireFit) -> Vec<String> {
    let mut out = Vec::new();
    // A solver that stopped short of a convergence test left values that are not an
    // optimum: whoever takes them (params.toml, `fixed =`, a plan) is told first.
    if !tf.status.is_success() {
        out.push(format!(
            "the fit did not converge ({}): its values are where the solver stopped, not an \
             optimum, and its errors are not their uncertainty",
            tf.status.described()
        ));
    }
    let Some(u) = &tf.uncertainty else {
        return out;
    };
    let dof = u.n_data.saturating_sub(u.n_free);
    if dof == 0 {
        out.push(format!(
            "{} data for {} free inputs leave χ² no degrees of freedom: it cannot tell \
             whether the model describes the data{}",
            u.n_data,
            u.n_free,
            if u.unscaled_no_dof {
                ", and the covariance is not scaled by a reduced χ² (the stderrs are those of the stated σ)"
            } else if u.with_prior.is_some() {
                " (the prior rows make the fit well posed)"
            } else {
                ""
            }
        ));
    }
    if fails_chi2(u.chi2, u.n_data, u.n_free) {
        out.push(format!(
            "the fit does not describe the data: reduced χ² = {} on {} degrees of freedom \
             (above {MAX_REDUCED_CHI2}, chance below {CHI2_TAIL}); the residuals exceed the \
             stated σ — check units, sign conventions and the campaign's warnings before \
             using these values",
            crate::format::sig(u.reduced_chi2),
            dof
        ));
    }
    let at_bound: Vec<&str> = tf
        .free
        .iter()
        .zip(&u.params)
        .filter(|(_, p)| p.at_bound)
        .map(|(f, _)| f.param.name())
        .collect();
    out.extend(trend_warning(tf));
    if 2 * at_bound.len() > tf.free.len() {
        out.push(format!(
            "{} of {} free inputs ended at a bound ({}): the bounds, not the data, decide \
             the result",
            at_bound.len(),
            tf.free.len(),
            at_bound.join(", ")
        ));
    }
    out
}

/// Below this share of the wet cells (percent), an input's regime holds too few of
/// them to determine it ([`regime_note`]).
pub const FEW_CELLS_PCT: f64 = 10.0;

/// Why an input that enters the film in one regime (`what`: "l enters … in regime
/// 3") was not identified, from that regime's share of the wet cells (percent). Where
/// it enters few cells, that is why; where it enters many, the count is no reason (it
/// said "l enters only in regime 3, which holds 65.3 % of the wet cells" as if that
/// explained it): there the forces change too little with it.
pub fn regime_reason(what: &str, share: f64) -> String {
    if share < FEW_CELLS_PCT {
        format!("{what}, which holds {share:.1} % of the wet cells: too few to determine it")
    } else {
        format!(
            "{what}, which holds {share:.1} % of the wet cells, but there the forces change \
             too little with it to determine it"
        )
    }
}

/// Why the film inputs a fit could not identify drop out, from the film regimes of
/// the wet cells at the estimate (docs/model.md §8: in regime 1 only κ/f matters and l
/// drops out; in regime 2 only κ_x; l enters through h_∞ in regime 3). None when every
/// free f, ∇z and l is identified, or when no test has wet contact (then none of them
/// enters at all, which the wet-contact count says).
pub fn regime_note(tf: &TireFit) -> Option<String> {
    use crate::model::inputs::Param;
    let u = tf.uncertainty.as_ref()?;
    let open: Vec<&str> = tf
        .free
        .iter()
        .zip(&u.params)
        .filter(|(f, p)| {
            matches!(f.param, Param::F | Param::Gradz | Param::L) && p.not_identifiable.is_some()
        })
        .map(|(f, _)| f.param.name())
        .collect();
    let counts = tf
        .residuals
        .iter()
        .filter(|r| r.quantity == Observed::Force)
        .fold([0usize; 3], |mut acc, r| {
            for (a, c) in acc.iter_mut().zip(r.regime_counts) {
                *a += c;
            }
            acc
        });
    let wet: usize = counts.iter().sum();
    if open.is_empty() || wet == 0 {
        return None;
    }
    let pct = |c: usize| 100.0 * c as f64 / wet as f64;
    let because = regime_reason;
    let mut why = Vec::new();
    if open.contains(&"l") {
        why.push(because(
            "l enters the film only through h_∞ in regime 3",
            pct(counts[2]),
        ));
    }
    if open.contains(&"f") {
        why.push(because(
            "f enters only regime 1 (the floor χ₀ = f h_QLL/h_∞)",
            pct(counts[0]),
        ));
    }
    if open.contains(&"gradz") {
        why.push("∇z enters through κ only, with E".to_string());
    }
    Some(format!(
        "Film regimes of the {wet} wet cells over the force tests at the fitted inputs: regime 1 \
         (floor) {} ({:.1} %), regime 2 {} ({:.1} %), regime 3 {} ({:.1} %). Not identified: {}; \
         {} (docs/model.md §8).",
        counts[0],
        pct(counts[0]),
        counts[1],
        pct(counts[1]),
        counts[2],
        pct(counts[2]),
        open.join(", "),
        why.join("; ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_and_its_test_match_closed_forms() {
        // A monotone relation has ρ = ±1; ties share their mean rank.
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(spearman(&x, &[2.0, 4.0, 8.0, 16.0, 32.0]), Some(1.0));
        assert_eq!(spearman(&x, &[5.0, 4.0, 3.0, 2.0, 1.0]), Some(-1.0));
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        assert_eq!(spearman(&x, &[1.0; 5]), None);
        // ρ of (1..5) and (2,1,4,3,5): 1 − 6 Σd²/(n(n²−1)) = 1 − 6·4/120 = 0.8
        let r = spearman(&x, &[2.0, 1.0, 4.0, 3.0, 5.0]).unwrap();
        assert!((r - 0.8).abs() < 1e-12, "{r}");
        // Two-sided normal tails: p(1.959964) = 0.05, p(3.290527) = 0.001, within
        // the 1.5e-7 absolute error of the erfc approximation (A&S 7.1.26).
        assert!((two_sided_p(1.959_964) - 0.05).abs() < 1.5e-7);
        assert!((two_sided_p(3.290_527) - 0.001).abs() < 1.5e-7);
    }

    #[test]
    fn wilson_hilferty_matches_the_chi2_table() {
        // Published χ² quantiles: the 0.999 quantile of χ²(10) is 29.588 and of
        // χ²(100) is 149.449; the median of χ²(100) is 99.334 (z = 0). The
        // approximation is within 0.05 in z there.
        assert!((chi2_z(29.588, 10.0) - Z_TAIL).abs() < 0.05);
        assert!((chi2_z(149.449, 100.0) - Z_TAIL).abs() < 0.05);
        assert!(chi2_z(99.334, 100.0).abs() < 0.05);
    }
}

#[cfg(test)]
mod regime_tests {
    /// The reason follows the share: few cells are the reason, many are not.
    #[test]
    fn a_regime_holding_most_cells_is_not_given_as_the_reason() {
        let few = super::regime_reason("l enters the film only through h_∞ in regime 3", 0.0);
        assert!(
            few.ends_with("0.0 % of the wet cells: too few to determine it"),
            "{few}"
        );
        let many = super::regime_reason("l enters the film only through h_∞ in regime 3", 65.3);
        assert!(
            many.contains("65.3 % of the wet cells, but there the forces change too little"),
            "{many}"
        );
        assert!(!many.contains("too few"), "{many}");
    }
}
