//! One experiment on two campaigns: did the new rig tests change the calibration?
//!
//! The experiment is fitted as `atiim fit` fits it, once on each campaign (its
//! `campaign` key replaced, everything else as written). For every tire both fit and
//! every input both fits left free, the shift and its standard error are
//!
//! ```text
//! Δ = θ_B − θ_A,     s_Δ = √(s_A² + s_B²),     z = Δ / s_Δ
//! ```
//!
//! (GUM: the two estimates come from independent runs, so their variances add; a
//! campaign that repeats tests of the other shares their noise, and s_Δ then
//! overstates the shift's uncertainty). The verdict reads |z| against the normal
//! distribution: below 2 the campaigns agree (a shift this size or larger happens by
//! chance in more than 5 % of repeats), from 2 to 3 a possible shift (4.6 %–0.27 %),
//! 3 and above a shift (less than 0.27 %: it is not the noise). With many inputs one
//! |z| between 2 and 3 is expected now and then; the verdict says "possible" for that
//! reason. An input that is not identified on either campaign, or a fit that did not
//! converge, has no z: its verdict says why.

use crate::calibrate::fit::{fit_experiment, ExperimentFit, TireFit};
use crate::calibrate::result::{Identifiability, ParamRow};
use crate::calibrate::Experiment;
use crate::model::inputs::Param;
use std::path::PathBuf;

use super::CompareError;

/// How shift, stderr, z and the verdict are computed, as campaigns.json and
/// campaigns.md state it.
pub const METHOD: &str = "The experiment is fitted as `atiim fit` fits it on each campaign. Per tire and free input: shift Δ = θ₂ − θ₁ (second campaign less first), its standard error s_Δ = √(s₁² + s₂²) (the campaigns are independent runs: their variances add; a campaign repeating tests of the other shares their noise, and s_Δ then overstates the uncertainty), z = Δ/s_Δ. Verdict: |z| < 2 consistent (a shift this large arises by chance in more than 5 % of repeats), 2 ≤ |z| < 3 possible shift, |z| ≥ 3 shifted (under 0.27 %: not the noise). An input not identified on a campaign, or a fit that did not converge, is not compared.";

/// |z| at and above which a shift is called possible ([`Verdict::Possible`]).
pub const Z_POSSIBLE: f64 = 2.0;
/// |z| at and above which a shift is called one ([`Verdict::Shifted`]).
pub const Z_SHIFTED: f64 = 3.0;

/// What the two estimates of one input say.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// |z| < 2
    Consistent,
    /// 2 ≤ |z| < 3
    Possible,
    /// |z| ≥ 3
    Shifted,
    /// No z, and why
    NotCompared(String),
}

impl Verdict {
    /// From z.
    pub fn of(z: f64) -> Verdict {
        let a = z.abs();
        if a >= Z_SHIFTED {
            Verdict::Shifted
        } else if a >= Z_POSSIBLE {
            Verdict::Possible
        } else {
            Verdict::Consistent
        }
    }

    /// As the report and campaigns.json write it.
    pub fn name(&self) -> &'static str {
        match self {
            Verdict::Consistent => "consistent",
            Verdict::Possible => "possible shift",
            Verdict::Shifted => "shifted",
            Verdict::NotCompared(_) => "not compared",
        }
    }

    /// The reason a pair is not compared.
    pub fn reason(&self) -> Option<&str> {
        match self {
            Verdict::NotCompared(r) => Some(r),
            _ => None,
        }
    }
}

/// One input of one tire on both campaigns.
#[derive(Debug, Clone, PartialEq)]
pub struct Shift {
    pub param: Param,
    /// Value and stderr (SI) on the first and the second campaign
    pub a: (f64, Option<f64>),
    pub b: (f64, Option<f64>),
    /// Δ = b − a, s_Δ and z (None where not compared)
    pub shift: f64,
    pub stderr: Option<f64>,
    pub z: Option<f64>,
    pub verdict: Verdict,
    /// The synthetic campaigns' true value, where both state the same one
    pub truth: Option<f64>,
}

/// One tire on both campaigns.
#[derive(Debug, Clone, PartialEq)]
pub struct TireShifts {
    pub tire: String,
    /// The fits' status names
    pub status: [String; 2],
    /// Tests fitted and reduced χ² on each campaign
    pub n_tests: [usize; 2],
    pub reduced_chi2: [Option<f64>; 2],
    pub inputs: Vec<Shift>,
}

/// The whole comparison of two campaigns.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignComparison {
    pub experiment: String,
    pub file: PathBuf,
    /// The campaign folders, as given, and their names
    pub campaigns: [PathBuf; 2],
    pub names: [String; 2],
    pub fits: [ExperimentFit; 2],
    pub tires: Vec<TireShifts>,
    pub warnings: Vec<String>,
}

/// The experiment with its campaign replaced by `campaign`.
pub fn on_campaign(exp: &Experiment, campaign: &std::path::Path) -> Experiment {
    let mut e = exp.clone();
    e.campaigns = vec![campaign.to_path_buf()];
    e
}

/// The pair of estimates of one free input ([`Shift`]).
pub fn shift(ra: &ParamRow, rb: &ParamRow, fits_ok: Option<&str>) -> Shift {
    let determined = |r: &ParamRow| {
        matches!(
            r.identifiability,
            Identifiability::Identifiable | Identifiability::PriorDetermined(_)
        )
    };
    let delta = rb.value - ra.value;
    let (stderr, z, verdict) = match (fits_ok, ra.stderr, rb.stderr) {
        (Some(why), _, _) => (None, None, Verdict::NotCompared(why.to_string())),
        _ if !determined(ra) || !determined(rb) => {
            let which = match (determined(ra), determined(rb)) {
                (false, false) => "on either campaign",
                (false, true) => "on the first campaign",
                _ => "on the second campaign",
            };
            (
                None,
                None,
                Verdict::NotCompared(format!("not identified {which}")),
            )
        }
        (None, Some(sa), Some(sb)) if (sa * sa + sb * sb).sqrt() > 0.0 => {
            let s = (sa * sa + sb * sb).sqrt();
            let z = delta / s;
            (Some(s), Some(z), Verdict::of(z))
        }
        _ => (
            None,
            None,
            Verdict::NotCompared("no standard error on one campaign".into()),
        ),
    };
    Shift {
        param: ra.param,
        a: (ra.value, ra.stderr),
        b: (rb.value, rb.stderr),
        shift: delta,
        stderr,
        z,
        verdict,
        truth: ra.truth.filter(|t| rb.truth == Some(*t)),
    }
}

fn tire_shifts(ta: &TireFit, tb: &TireFit) -> TireShifts {
    let failed = match (ta.status.is_success(), tb.status.is_success()) {
        (true, true) => None,
        (false, _) => Some(format!(
            "the fit on the first campaign stopped {}",
            ta.status.name()
        )),
        _ => Some(format!(
            "the fit on the second campaign stopped {}",
            tb.status.name()
        )),
    };
    let inputs = ta
        .rows
        .iter()
        .filter(|r| r.vary)
        .filter_map(|ra| {
            let rb = tb.rows.iter().find(|r| r.param == ra.param && r.vary)?;
            Some(shift(ra, rb, failed.as_deref()))
        })
        .collect();
    let chi = |t: &TireFit| t.uncertainty.as_ref().map(|u| u.reduced_chi2);
    let n = |t: &TireFit| {
        t.residuals
            .iter()
            .filter(|r| r.quantity == crate::calibrate::fit::Observed::Force)
            .count()
    };
    TireShifts {
        tire: ta.tire.clone(),
        status: [ta.status.name().to_string(), tb.status.name().to_string()],
        n_tests: [n(ta), n(tb)],
        reduced_chi2: [chi(ta), chi(tb)],
        inputs,
    }
}

/// Fits `exp` on each of `campaigns` and compares the estimates tire by tire.
pub fn compare_campaigns(
    exp: &Experiment,
    campaigns: &[PathBuf; 2],
    stage: &(dyn Fn(&str) + Sync),
) -> Result<CampaignComparison, CompareError> {
    if crate::io::comparable_path(&campaigns[0]) == crate::io::comparable_path(&campaigns[1]) {
        return Err(CompareError::Refused(format!(
            "--campaign {} is given twice: compare two campaigns",
            campaigns[0].display()
        )));
    }
    let mut fits = Vec::new();
    let mut warnings = Vec::new();
    for c in campaigns {
        let e = on_campaign(exp, c);
        stage(&format!("fit {} on {}", exp.name, c.display()));
        let fit = fit_experiment(&e, &|tire, s| {
            stage(&format!("fit on {}: tire {tire}: {s}", c.display()))
        })?;
        warnings.extend(fit.campaign_warnings.iter().cloned());
        fits.push(fit);
    }
    let [fa, fb]: [ExperimentFit; 2] = fits.try_into().expect("two fits");
    let mut tires = Vec::new();
    for ta in &fa.tires {
        match fb.tires.iter().find(|t| t.tire == ta.tire) {
            Some(tb) => tires.push(tire_shifts(ta, tb)),
            None => warnings.push(format!(
                "tire {} is in {} only: not compared",
                ta.tire,
                campaigns[0].display()
            )),
        }
    }
    for tb in fb
        .tires
        .iter()
        .filter(|t| !fa.tires.iter().any(|a| a.tire == t.tire))
    {
        warnings.push(format!(
            "tire {} is in {} only: not compared",
            tb.tire,
            campaigns[1].display()
        ));
    }
    if tires.is_empty() {
        return Err(CompareError::Refused(format!(
            "{} and {} have no tire in common that {} fits",
            campaigns[0].display(),
            campaigns[1].display(),
            exp.file.display()
        )));
    }
    warnings.sort();
    warnings.dedup();
    Ok(CampaignComparison {
        experiment: exp.name.clone(),
        file: exp.file.clone(),
        campaigns: campaigns.clone(),
        names: [fa.campaign.clone(), fb.campaign.clone()],
        fits: [fa, fb],
        tires,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The verdict's bands are the normal distribution's two-sided 5 % and 0.27 %
    /// points, rounded as the module states them.
    #[test]
    fn verdicts_follow_the_stated_z_bands() {
        assert_eq!(Verdict::of(1.999), Verdict::Consistent);
        assert_eq!(Verdict::of(-2.0), Verdict::Possible);
        assert_eq!(Verdict::of(2.999), Verdict::Possible);
        assert_eq!(Verdict::of(-3.0), Verdict::Shifted);
    }
}
