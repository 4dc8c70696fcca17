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

use super::fit::TireFit;

/// Reduced χ² above which a fit may be called a misfit.
pub const MAX_REDUCED_CHI2: f64 = 2.0;
/// Upper-tail probability of χ² below which the excess is not chance.
pub const CHI2_TAIL: f64 = 1e-3;
/// z of the one-sided normal quantile of [`CHI2_TAIL`].
const Z_TAIL: f64 = 3.090232306167813;

/// The Wilson–Hilferty z-score of χ² with ν degrees of freedom.
pub fn chi2_z(chi2: f64, dof: f64) -> f64 {
    let v = 2.0 / (9.0 * dof);
    ((chi2 / dof).cbrt() - (1.0 - v)) / v.sqrt()
}

/// Whether χ² on `n_data` rows with `n_free` inputs fails the test above.
pub fn fails_chi2(chi2: f64, n_data: usize, n_free: usize) -> bool {
    let dof = n_data.saturating_sub(n_free).max(1) as f64;
    chi2 / dof > MAX_REDUCED_CHI2 && chi2_z(chi2, dof) > Z_TAIL
}

/// The fit-quality warnings of one tire (empty when the fit describes its data).
pub fn warnings(tf: &TireFit) -> Vec<String> {
    let mut out = Vec::new();
    let Some(u) = &tf.uncertainty else {
        return out;
    };
    let dof = u.n_data.saturating_sub(u.n_free).max(1) as f64;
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
    let counts =
        tf.residuals
            .iter()
            .filter(|r| r.quantity == "fx_N")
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
    let mut why = Vec::new();
    if open.contains(&"l") {
        why.push(format!(
            "l enters the film only through h_∞ in regime 3, which holds {:.1} % of the wet cells",
            pct(counts[2])
        ));
    }
    if open.contains(&"f") {
        why.push(format!(
            "f enters only regime 1 (the floor χ₀ = f h_QLL/h_∞), {:.1} % of them",
            pct(counts[0])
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
    fn wilson_hilferty_matches_the_chi2_table() {
        // Published χ² quantiles: the 0.999 quantile of χ²(10) is 29.588 and of
        // χ²(100) is 149.449; the median of χ²(100) is 99.334 (z = 0). The
        // approximation is within 0.05 in z there.
        assert!((chi2_z(29.588, 10.0) - Z_TAIL).abs() < 0.05);
        assert!((chi2_z(149.449, 100.0) - Z_TAIL).abs() < 0.05);
        assert!(chi2_z(99.334, 100.0).abs() < 0.05);
    }
}
