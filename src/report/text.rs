//! Numbers as the reports' prose and tables write them, the same in every report:
//! a value as the user wrote it, an input beside its display unit, an open profile
//! interval.

use super::plot::display_unit;
use crate::format::sig;
use crate::model::inputs::Param;

/// `v` with [`sig`]'s significant digits, trailing zeros dropped: 0.06 reads
/// "0.06", not "0.060000"; 6.5e-6 reads "6.5e-6".
pub fn short(v: f64) -> String {
    let s = sig(v);
    let (mantissa, exponent) = match s.split_once('e') {
        Some((m, e)) => (m.to_string(), format!("e{e}")),
        None => (s.clone(), String::new()),
    };
    if !mantissa.contains('.') {
        return s;
    }
    let m = mantissa.trim_end_matches('0').trim_end_matches('.');
    format!("{m}{exponent}")
}

/// The fitted speeds and what lies beyond them, as a report's first paragraph says
/// it: "Fitted speed 0.06 m/s: predictions at other speeds extrapolate" for one
/// speed, "Fitted speeds 0.06–3 m/s: predictions outside that range extrapolate"
/// for several.
pub fn speeds_text(lo: f64, hi: f64) -> String {
    if short(lo) == short(hi) {
        format!(
            "Fitted speed {} m/s: predictions at other speeds extrapolate",
            short(lo)
        )
    } else {
        format!(
            "Fitted speeds {}–{} m/s: predictions outside that range extrapolate",
            short(lo),
            short(hi)
        )
    }
}

/// A value of `param` in SI, and beside it in its display unit where that differs
/// (d in mm, l in µm): "0.0075000 (7.5000 mm)".
pub fn with_display(param: Param, v: f64) -> String {
    let (scale, unit) = display_unit(param);
    if scale == 1.0 || !v.is_finite() {
        sig(v)
    } else {
        format!("{} ({} {unit})", sig(v), sig(v * scale))
    }
}

/// A profile-likelihood interval as every report writes it: "[a, b]", an end the
/// profile did not reach within its grid "open below" / "open above", "—" without
/// a profile.
pub fn profile_interval(ci: Option<(Option<f64>, Option<f64>)>) -> String {
    match ci {
        None => "—".into(),
        Some((lo, hi)) => format!(
            "[{}, {}]",
            lo.map_or("open below".into(), sig),
            hi.map_or("open above".into(), sig)
        ),
    }
}

/// The lines under a tire's pictures: how many force tests have wet contact, and
/// the film regimes with what they leave unidentified (report.md and report.html).
pub(crate) fn contact_notes(tf: &crate::calibrate::fit::TireFit) -> Vec<String> {
    let wet = tf
        .residuals
        .iter()
        .filter(|r| r.quantity == crate::calibrate::fit::Observed::Force && r.wet_fraction > 0.0)
        .count();
    let n = tf
        .residuals
        .iter()
        .filter(|r| r.quantity == crate::calibrate::fit::Observed::Force)
        .count();
    let mut out = vec![format!(
        "{wet} of {n} force tests have wet contact at the fitted inputs."
    )];
    out.extend(crate::calibrate::quality::regime_note(tf));
    out
}

/// The free inputs (by index) a tire's correlation tables show: the identifiable
/// ones (report.md and report.html alike).
pub(crate) fn identified_columns(u: &crate::calibrate::uncertainty::Uncertainty) -> Vec<usize> {
    (0..u.params.len())
        .filter(|&k| u.params[k].not_identifiable.is_none())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_as_written() {
        assert_eq!(short(0.06), "0.06");
        assert_eq!(short(3.0), "3");
        assert_eq!(short(12345.0), "12345");
        assert_eq!(short(6.5e-6), "6.5e-6");
        assert_eq!(short(0.0), "0");
        assert!(speeds_text(0.06, 0.06).starts_with("Fitted speed 0.06 m/s: "));
        assert!(speeds_text(0.06, 3.0).starts_with("Fitted speeds 0.06–3 m/s: "));
        assert_eq!(with_display(Param::D, 0.0075), "0.0075000 (7.5000 mm)");
        assert_eq!(with_display(Param::F, 0.3), "0.30000");
        assert_eq!(
            profile_interval(Some((None, Some(0.5)))),
            "[open below, 0.50000]"
        );
        assert_eq!(profile_interval(None), "—");
    }
}
