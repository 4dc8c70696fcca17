//! Run-to-run scatter estimated from replicate runs (docs/model.md §7; the `[fit]
//! repeatability` key in docs/formats.md).
//!
//! A rig run's window mean has a small σ (the within-run noise averaged over
//! thousands of samples), but runs repeated at one set-point scatter by a few percent
//! (ice preparation, wear, the ice's temperature). A fit weighted by the within-run σ
//! alone reads that scatter as model error: χ² is far above its degrees of freedom
//! and every interval is scaled by how wrong the σ model is, not by the physics.
//!
//! The estimate. Replicates are tests of one tire at one operating point: the same
//! mode, loads and speeds within 5 %, ice temperatures within 0.5 K, slips within
//! max(0.002, 10 % of |s|) of each other (the set-point tolerances of the report's
//! conditions). Their raw spread mixes the scatter with the model's response to each
//! run's own set-point (a replicate at 0.2 K warmer ice melts more), so the scatter is
//! taken from the residuals around the model at each run's actual set-point, after a
//! first fit: ρ_i = (F_pred,i − F_meas,i)/S_i with the scale S_i = max(|F_pred,i|,
//! 0.01 F_z,i) (relative to the force, floored near free rolling). Within each group g
//! the deviations from the group's mean residual are pooled,
//!
//! ```text
//! s² = Σ_g Σ_{i∈g} (ρ_i − ρ̄_g)² / Σ_g (n_g − 1),   w² = mean over the same tests of (σ_i/S_i)²
//! ```
//!
//! (w² what the stated σ already explain), and the relative scatter beyond them is
//! rel = √(s² − w²). It is used only when s²/w² exceeds the 95 % point of χ²_ν/ν
//! (ν = Σ (n_g − 1), Wilson–Hilferty), so that a campaign whose σ already hold its
//! repeatability is left as it is. Each force σ then becomes √(σ_i² + (rel·S_i)²)
//! (GUM: independent contributions in quadrature) and the tire is fitted again.
//!
//! Outliers. One bad run (a slipped clutch, a wrong file, ice not yet at
//! temperature) would otherwise set the σ of every test of the tire: s² is a sum of
//! squares. Before pooling, each run is screened against its replicates, as a
//! repeatability study screens its cells (ISO 5725-2 tests cell variances and single
//! values before pooling them; the screen here is the single-value one, with a
//! robust scale). The scale is robust: σ̂ = 1.4826 · median |e_i| over every run in a
//! group, e_i = (ρ_i − ρ̄_g)·√(n_g/(n_g − 1)) (each e_i has the scatter's σ under
//! the null, and one group's runs are a minority of the median), floored at w (a
//! deviation the stated σ explain is never an outlier). A run's score is its
//! leave-one-out deviation z_i = |ρ_i − ρ̄_{g∖i}| / (σ̂ √(n_g/(n_g − 1))); the
//! largest is left out while it exceeds Φ⁻¹(1 − 0.005/N) over the N screened runs
//! (1 % family-wise under normal scatter: 3.4 for 15 runs), one at a time, worst
//! first. In a pair both runs score alike and which one is wrong cannot be told:
//! both are left out. Screening stops where it would leave fewer than 2 degrees of
//! freedom. The runs left out stay in the fit (their residuals show them); they are
//! named in the fit's warnings.

use crate::resolve::PreparedTest;

/// What the replicates said.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Repeatability {
    /// Replicate groups (two runs or more) and their degrees of freedom Σ (n_g − 1)
    pub groups: usize,
    pub dof: usize,
    /// √s²: the pooled relative spread of the residuals within groups
    pub spread_rel: f64,
    /// √w²: the part the tests' own σ explain
    pub stated_rel: f64,
    /// The scatter beyond the stated σ, relative (0 when not significant)
    pub between_rel: f64,
    /// Whether it was significant and combined into the σ
    pub applied: bool,
    /// Runs (test ids) left out of the estimate as outliers of their replicates
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outliers: Vec<String>,
}

impl Repeatability {
    /// One line for the report.
    pub fn sentence(&self) -> String {
        let pc = |v: f64| crate::format::percent(v);
        let head = if self.applied {
            format!(
                "run-to-run scatter from {} replicate groups ({} degrees of freedom): the residuals of \
                 replicates spread by {} of the force where the tests' σ explain {}, so each force σ \
                 combines a between-run {} in quadrature (the fit ran again with them)",
                self.groups,
                self.dof,
                pc(self.spread_rel),
                pc(self.stated_rel),
                pc(self.between_rel)
            )
        } else {
            format!(
                "run-to-run scatter from {} replicate groups ({} degrees of freedom): the residuals of \
                 replicates spread by {} of the force, within what the tests' σ explain ({}): σ kept",
                self.groups,
                self.dof,
                pc(self.spread_rel),
                pc(self.stated_rel)
            )
        };
        match self.outlier_warning() {
            Some(w) => format!("{head}; {w}"),
            None => head,
        }
    }

    /// The warning naming the runs left out of the estimate, if any.
    pub fn outlier_warning(&self) -> Option<String> {
        (!self.outliers.is_empty()).then(|| {
            let one = self.outliers.len() == 1;
            format!(
                "{} {}: residual{} far off {} replicates' (beyond what the other replicate \
                 groups scatter), left out of the run-to-run scatter estimate and still fitted — \
                 a bad run, or a set-point difference between the replicates that the model \
                 does not follow (docs/model.md §7)",
                if one { "run" } else { "runs" },
                self.outliers.join(", "),
                if one { "" } else { "s" },
                if one { "its" } else { "their" },
            )
        })
    }
}

/// Whether two tests are runs at one operating point (module docs).
fn same_point(a: &PreparedTest, b: &PreparedTest) -> bool {
    let rel = |x: f64, y: f64| (x - y).abs() <= 0.05 * x.abs().max(y.abs());
    let (sa, sb) = (a.op.slip, b.op.slip);
    a.mode == b.mode
        && rel(a.load, b.load)
        && rel(a.op.speed, b.op.speed)
        && (a.ice_temp_c - b.ice_temp_c).abs() <= 0.5
        && (sa - sb).abs() <= (0.1 * sa.abs().max(sb.abs())).max(0.002)
}

/// The replicate groups of a tire's tests (index lists of two or more), each test
/// joining the first group whose first test it matches.
pub fn replicate_groups(tests: &[PreparedTest]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, t) in tests.iter().enumerate() {
        match groups.iter_mut().find(|g| same_point(&tests[g[0]], t)) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups.retain(|g| g.len() > 1);
    groups
}

/// The 95 % point of χ²_ν/ν (Wilson–Hilferty: within 1 % for ν ≥ 3).
fn chi2_95_over_dof(nu: usize) -> f64 {
    let k = nu as f64;
    let a = 2.0 / (9.0 * k);
    (1.0 - a + 1.6448536269514722 * a.sqrt()).powi(3)
}

/// The estimate from the tests and their predicted forces (N, signed as the
/// residual compares them), or None without two replicate groups' worth of degrees
/// of freedom (ν < 2).
pub fn estimate(
    tests: &[PreparedTest],
    predicted: &[f64],
    measured: &[f64],
) -> Option<Repeatability> {
    let scale = |i: usize| predicted[i].abs().max(0.01 * tests[i].load);
    let rho = |i: usize| (predicted[i] - measured[i]) / scale(i);
    let stated = |g: &[Vec<usize>]| {
        let (ww, n) = g.iter().flatten().fold((0.0, 0usize), |(ww, n), &i| {
            (ww + (tests[i].fx_sigma / scale(i)).powi(2), n + 1)
        });
        ww / n as f64
    };
    let mut groups = replicate_groups(tests);
    if dof_of(&groups) < 2 {
        return None;
    }
    let floor = stated(&groups).sqrt();
    let outliers = screen(&mut groups, &rho, floor);
    let dof = dof_of(&groups);
    let ss: f64 = groups
        .iter()
        .map(|g| {
            let r: Vec<f64> = g.iter().map(|&i| rho(i)).collect();
            let mean = r.iter().sum::<f64>() / r.len() as f64;
            r.iter().map(|v| (v - mean).powi(2)).sum::<f64>()
        })
        .sum();
    let s2 = ss / dof as f64;
    let w2 = stated(&groups);
    if !(s2.is_finite() && w2.is_finite()) {
        return None;
    }
    let applied = s2 > w2 * chi2_95_over_dof(dof);
    Some(Repeatability {
        groups: groups.len(),
        dof,
        spread_rel: s2.sqrt(),
        stated_rel: w2.sqrt(),
        between_rel: if applied { (s2 - w2).sqrt() } else { 0.0 },
        applied,
        outliers: outliers.into_iter().map(|i| tests[i].id.clone()).collect(),
    })
}

/// Σ (n_g − 1) over the groups.
fn dof_of(groups: &[Vec<usize>]) -> usize {
    groups.iter().map(|g| g.len() - 1).sum()
}

/// The outlier screen of the module docs: removes the runs it leaves out from
/// `groups` (and groups left with one run) and returns them in the order found.
fn screen(groups: &mut Vec<Vec<usize>>, rho: &dyn Fn(usize) -> f64, floor: f64) -> Vec<usize> {
    let mut e: Vec<f64> = Vec::new();
    for g in groups.iter() {
        let n = g.len() as f64;
        let mean = g.iter().map(|&i| rho(i)).sum::<f64>() / n;
        e.extend(
            g.iter()
                .map(|&i| ((rho(i) - mean) * (n / (n - 1.0)).sqrt()).abs()),
        );
    }
    let n_runs = e.len();
    e.sort_by(f64::total_cmp);
    let median = if n_runs % 2 == 1 {
        e[n_runs / 2]
    } else {
        0.5 * (e[n_runs / 2 - 1] + e[n_runs / 2])
    };
    let sigma = (1.4826 * median).max(floor);
    let z_crit = normal_quantile(1.0 - 0.005 / n_runs as f64);
    let mut out = Vec::new();
    loop {
        // (group, member, score) of the worst run
        let mut worst: Option<(usize, usize, f64)> = None;
        for (k, g) in groups.iter().enumerate() {
            let n = g.len() as f64;
            let sum: f64 = g.iter().map(|&i| rho(i)).sum();
            for (m, &i) in g.iter().enumerate() {
                let others = (sum - rho(i)) / (n - 1.0);
                let z = (rho(i) - others).abs() / (sigma * (n / (n - 1.0)).sqrt());
                if z.is_finite() && z > z_crit && worst.is_none_or(|(_, _, w)| z > w) {
                    worst = Some((k, m, z));
                }
            }
        }
        let Some((k, m, _)) = worst else { break };
        // either removal costs one degree of freedom: a pair loses both runs (which
        // one is wrong cannot be told), a larger group its worst run
        if dof_of(groups) < 3 {
            break;
        }
        if groups[k].len() == 2 {
            out.extend(groups.remove(k));
        } else {
            out.push(groups[k].remove(m));
        }
    }
    out
}

/// The tests' force σ with the between-run scatter combined (module docs).
pub fn combine(tests: &mut [PreparedTest], predicted: &[f64], rel: f64) {
    for (t, &p) in tests.iter_mut().zip(predicted) {
        let s = p.abs().max(0.01 * t.load);
        t.fx_sigma = (t.fx_sigma * t.fx_sigma + (rel * s).powi(2)).sqrt();
    }
}

/// Φ⁻¹(p) for 0 < p < 1 (Acklam's rational approximation, relative error below
/// 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let lo = 0.02425;
    if p < lo {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - lo {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -normal_quantile(1.0 - p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chi2_point_is_wilson_hilferty() {
        // χ²_{0.95}(10)/10 = 18.307/10 and χ²_{0.95}(30)/30 = 43.773/30 (tables)
        assert!((chi2_95_over_dof(10) - 1.8307).abs() < 2e-3);
        assert!((chi2_95_over_dof(30) - 1.45910).abs() < 1e-3);
    }
}
