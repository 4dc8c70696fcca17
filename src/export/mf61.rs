//! Magic Formula 6.1, pure longitudinal slip: the force F_x0(κ, F_z, p) and a fit of
//! its coefficients to a curve, with the project's bounded Levenberg–Marquardt
//! solver ([`crate::calibrate::lm`]).
//!
//! References: H. B. Pacejka, *Tire and Vehicle Dynamics*, 3rd ed. (2012), §4.3.2,
//! Eqs. (4.E9)–(4.E18), as docs/formats.md "A Magic Formula 6.1 export" writes them
//! out. Every scaling factor λ is 1. No camber, turn slip or combined slip: a rig
//! on ice measures none of them.
//!
//! Assumptions (a tire engineer's, where the book leaves a choice): κ is the slip
//! ratio signed as Eq. 30's s (traction > 0); the fit minimises the squared
//! difference of F_x over the grid, each load's points weighted alike and scaled by
//! that load's peak |F_x| (so that a light load counts as much as a heavy one);
//! coefficients of F_z's deviation are fitted only where the grid has the loads to
//! determine them (one load: none; two: the linear terms; three or more: the
//! quadratic ones too), the others written as 0.

use crate::calibrate::lm::{BoundedLm, LmSettings, LmState, LmStatus};
use crate::parameters::Loss;
use argmin::core::{Error, Executor, Jacobian, Operator, State};
use nalgebra::{DMatrix, DVector};

/// The longitudinal coefficients, in the order of [`Mf61::p`].
pub const NAMES: [&str; 18] = [
    "PCX1", "PDX1", "PDX2", "PEX1", "PEX2", "PEX3", "PEX4", "PKX1", "PKX2", "PKX3", "PHX1", "PHX2",
    "PVX1", "PVX2", "PPX1", "PPX2", "PPX3", "PPX4",
];

const PCX1: usize = 0;
const PDX1: usize = 1;
const PDX2: usize = 2;
const PEX1: usize = 3;
const PEX2: usize = 4;
const PEX3: usize = 5;
const PEX4: usize = 6;
const PKX1: usize = 7;
const PKX2: usize = 8;
const PKX3: usize = 9;
const PHX1: usize = 10;
const PHX2: usize = 11;
const PVX1: usize = 12;
const PVX2: usize = 13;
const PPX1: usize = 14;
const PPX2: usize = 15;
const PPX3: usize = 16;
const PPX4: usize = 17;

/// The book's ε in B_x = K_xκ / (C_x D_x + ε): keeps B finite at D = 0.
const EPS: f64 = 1e-9;

/// A pure-longitudinal Magic Formula 6.1: nominal load FNOMIN (N), nominal
/// inflation NOMPRES (Pa) and the coefficients [`NAMES`].
#[derive(Debug, Clone, PartialEq)]
pub struct Mf61 {
    pub fnomin: f64,
    pub nompres: f64,
    pub p: [f64; 18],
}

/// The shape factors of one load and inflation (for the checks on them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Factors {
    pub c: f64,
    pub d: f64,
    /// E_x for κ_x > 0 and κ_x < 0
    pub e: [f64; 2],
    pub k: f64,
    pub sh: f64,
    pub sv: f64,
}

impl Mf61 {
    /// The coefficient named `name` (one of [`NAMES`]).
    pub fn get(&self, name: &str) -> Option<f64> {
        NAMES.iter().position(|n| *n == name).map(|k| self.p[k])
    }

    /// The factors at load `fz` (N) and inflation `pressure` (Pa).
    pub fn factors(&self, fz: f64, pressure: f64) -> Factors {
        let p = &self.p;
        // (4.E1) df_z, (4.E2) dp_i
        let dfz = (fz - self.fnomin) / self.fnomin;
        let dpi = (pressure - self.nompres) / self.nompres;
        // (4.E11) C_x, (4.E12)–(4.E13) μ_x and D_x
        let c = p[PCX1];
        let mu = (p[PDX1] + p[PDX2] * dfz) * (1.0 + p[PPX3] * dpi + p[PPX4] * dpi * dpi);
        let d = mu * fz;
        // (4.E14) E_x (the sign of κ_x applied in `fx`)
        let e0 = p[PEX1] + p[PEX2] * dfz + p[PEX3] * dfz * dfz;
        // (4.E15) K_xκ
        let k = fz
            * (p[PKX1] + p[PKX2] * dfz)
            * (p[PKX3] * dfz).exp()
            * (1.0 + p[PPX1] * dpi + p[PPX2] * dpi * dpi);
        // (4.E17) S_Hx, (4.E18) S_Vx
        let sh = p[PHX1] + p[PHX2] * dfz;
        let sv = fz * (p[PVX1] + p[PVX2] * dfz);
        Factors {
            c,
            d,
            e: [e0 * (1.0 - p[PEX4]), e0 * (1.0 + p[PEX4])],
            k,
            sh,
            sv,
        }
    }

    /// F_x0 (N) at slip ratio `kappa`, load `fz` (N) and inflation `pressure` (Pa):
    /// (4.E9) F_x0 = D sin(C arctan(B κ_x − E (B κ_x − arctan(B κ_x)))) + S_Vx.
    pub fn fx(&self, kappa: f64, fz: f64, pressure: f64) -> f64 {
        let f = self.factors(fz, pressure);
        // (4.E10) κ_x
        let kx = kappa + f.sh;
        let e = if kx >= 0.0 { f.e[0] } else { f.e[1] };
        // (4.E16) B_x
        let b = f.k / (f.c * f.d + EPS);
        let bk = b * kx;
        f.d * (f.c * (bk - e * (bk - bk.atan())).atan()).sin() + f.sv
    }
}

/// One point of the curve to fit: slip ratio, load (N), inflation (Pa), F_x (N), and
/// the scale of its residual (the load's peak |F_x|).
#[derive(Debug, Clone, Copy)]
pub struct Point {
    pub kappa: f64,
    pub fz: f64,
    pub pressure: f64,
    pub fx: f64,
    pub scale: f64,
}

/// A fit's outcome: the formula, which coefficients were fitted, and the solver's
/// status for the best start.
#[derive(Debug, Clone)]
pub struct Fitted {
    pub mf: Mf61,
    pub free: Vec<&'static str>,
    pub status: LmStatus,
    /// The RMS of (MF − curve) over the points, relative to each point's scale
    pub rms_rel: f64,
}

/// The coefficients fitted for `n_loads` distinct loads (module docs).
pub fn free_for(n_loads: usize) -> Vec<usize> {
    let mut free = vec![PCX1, PDX1, PEX1, PEX4, PKX1, PHX1, PVX1];
    if n_loads >= 2 {
        free.extend([PDX2, PEX2, PKX2, PHX2, PVX2]);
    }
    if n_loads >= 3 {
        free.extend([PEX3, PKX3]);
    }
    free.sort_unstable();
    free
}

/// Bounds of each coefficient: wide, and where the book requires it (C > 0, D > 0,
/// E ≤ 1 as far as PEX1 alone sets it, |PEX4| ≤ 1).
fn bounds(k: usize) -> (f64, f64) {
    match k {
        PCX1 => (0.3, 4.0),
        PDX1 => (1e-4, 5.0),
        PDX2 | PEX2 | PEX3 => (-20.0, 20.0),
        PEX1 => (-50.0, 1.0),
        PEX4 => (-1.0, 1.0),
        PKX1 => (1e-3, 1e4),
        PKX2 => (-1e4, 1e4),
        PKX3 => (-20.0, 20.0),
        PHX1 | PHX2 => (-0.2, 0.2),
        PVX1 | PVX2 => (-2.0, 2.0),
        _ => (f64::NEG_INFINITY, f64::INFINITY),
    }
}

struct Residuals<'a> {
    base: &'a Mf61,
    free: &'a [usize],
    points: &'a [Point],
}

impl Residuals<'_> {
    fn mf(&self, x: &DVector<f64>) -> Mf61 {
        let mut m = self.base.clone();
        for (j, &k) in self.free.iter().enumerate() {
            m.p[k] = x[j];
        }
        m
    }
    fn r(&self, x: &DVector<f64>) -> DVector<f64> {
        let m = self.mf(x);
        DVector::from_iterator(
            self.points.len(),
            self.points
                .iter()
                .map(|q| (m.fx(q.kappa, q.fz, q.pressure) - q.fx) / q.scale),
        )
    }
}

impl Operator for Residuals<'_> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error> {
        Ok(self.r(x))
    }
}

impl Jacobian for Residuals<'_> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    /// Central differences, steps 1e-6 (1 + |x|): the formula is smooth away from
    /// κ_x = 0, where E's sign switches (a kink in E only, F_x stays continuous).
    fn jacobian(&self, x: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        let mut j = DMatrix::zeros(self.points.len(), x.len());
        for k in 0..x.len() {
            let h = 1e-6 * (1.0 + x[k].abs());
            let (mut a, mut b) = (x.clone(), x.clone());
            a[k] += h;
            b[k] -= h;
            let d = (self.r(&a) - self.r(&b)) / (2.0 * h);
            j.set_column(k, &d);
        }
        Ok(j)
    }
}

/// Starting coefficients from the curve: D from its peak, K from its slope through
/// the smallest slips, S_V from its value there; C and E at the book's typical
/// longitudinal values, varied over the starts.
fn starts(points: &[Point], base: &Mf61) -> Vec<[f64; 18]> {
    let near_fnomin = |q: &&Point| (q.fz - base.fnomin).abs() <= 0.05 * base.fnomin;
    let at: Vec<&Point> = points.iter().filter(near_fnomin).collect();
    let at = if at.is_empty() {
        points.iter().collect()
    } else {
        at
    };
    let fz = at[0].fz;
    let peak = at.iter().map(|q| q.fx.abs()).fold(0.0, f64::max) / fz;
    let below = at
        .iter()
        .filter(|q| q.kappa < 0.0)
        .max_by(|a, b| a.kappa.total_cmp(&b.kappa));
    let above = at
        .iter()
        .filter(|q| q.kappa > 0.0)
        .min_by(|a, b| a.kappa.total_cmp(&b.kappa));
    let (slope, offset) = match (below, above) {
        (Some(a), Some(b)) => (
            (b.fx - a.fx) / (b.kappa - a.kappa) / fz,
            0.5 * (a.fx + b.fx) / fz,
        ),
        _ => (10.0 * peak, 0.0),
    };
    let mut out = Vec::new();
    for c in [1.3, 1.65, 2.2, 2.8] {
        for e in [-3.0, -1.0, 0.0, 0.6] {
            let mut p = base.p;
            p[PCX1] = c;
            p[PDX1] = peak.max(1e-3);
            p[PEX1] = e;
            p[PKX1] = slope.abs().max(1e-2);
            p[PVX1] = offset.clamp(-1.0, 1.0);
            out.push(p);
        }
    }
    out
}

/// Fits the coefficients `free` (indices into [`NAMES`]) of `base` to `points`,
/// from several starts ([`starts`]); the others keep `base`'s values. Err: why no
/// start gave a result.
pub fn fit(points: &[Point], base: &Mf61, free: &[usize]) -> Result<Fitted, String> {
    if points.is_empty() {
        return Err("no points to fit".into());
    }
    let (lo, hi): (Vec<f64>, Vec<f64>) = free.iter().map(|&k| bounds(k)).unzip();
    let mut best: Option<(f64, Mf61, LmStatus)> = None;
    let mut last_error = String::new();
    for p0 in starts(points, base) {
        let start = Mf61 {
            p: p0,
            ..base.clone()
        };
        let x0 = DVector::from_iterator(
            free.len(),
            free.iter()
                .map(|&k| start.p[k].clamp(bounds(k).0, bounds(k).1)),
        );
        let problem = Residuals {
            base: &start,
            free,
            points,
        };
        let solver = BoundedLm::new(
            DVector::from_vec(lo.clone()),
            DVector::from_vec(hi.clone()),
            Loss::Linear,
            LmSettings {
                max_iterations: 500,
                ..LmSettings::default()
            },
        )
        .map_err(|e| e.to_string())?;
        let res = Executor::new(problem, solver)
            .configure(|s: LmState| s.param(x0).max_iters(500))
            .run();
        let res = match res {
            Ok(r) => r,
            Err(e) => {
                last_error = e.to_string();
                continue;
            }
        };
        let Some(x) = res.state().get_best_param().cloned() else {
            continue;
        };
        let check = Residuals {
            base: &start,
            free,
            points,
        };
        let cost = check.r(&x).norm_squared();
        if cost.is_finite() && best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, check.mf(&x), res.solver.status.clone()));
        }
    }
    let Some((cost, mf, status)) = best else {
        return Err(format!("no start converged ({last_error})"));
    };
    Ok(Fitted {
        mf,
        free: free.iter().map(|&k| NAMES[k]).collect(),
        status,
        rms_rel: (cost / points.len() as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn book_like() -> Mf61 {
        let mut p = [0.0; 18];
        p[PCX1] = 1.65;
        p[PDX1] = 0.25;
        p[PDX2] = -0.05;
        p[PEX1] = 0.3;
        p[PEX4] = 0.1;
        p[PKX1] = 8.0;
        p[PKX2] = 1.0;
        p[PHX1] = 0.001;
        p[PVX1] = -0.01;
        Mf61 {
            fnomin: 5000.0,
            nompres: 2e5,
            p,
        }
    }

    #[test]
    fn the_formula_holds_its_closed_forms_at_nominal_load() {
        // At F_z = FNOMIN, p = NOMPRES: the slope at κ_x = 0 is B C D = K (the book's
        // cornering stiffness), the peak is D + S_V, and F_x(−S_H) = S_V exactly.
        let m = book_like();
        let f = m.factors(5000.0, 2e5);
        let kappa0 = -f.sh;
        assert!((m.fx(kappa0, 5000.0, 2e5) - f.sv).abs() < 1e-9);
        let h = 1e-7;
        let slope = (m.fx(kappa0 + h, 5000.0, 2e5) - m.fx(kappa0 - h, 5000.0, 2e5)) / (2.0 * h);
        assert!((slope - f.k).abs() < 1e-4 * f.k, "{slope} vs {}", f.k);
        let peak = (0..20_000)
            .map(|i| m.fx(i as f64 * 5e-5, 5000.0, 2e5))
            .fold(f64::MIN, f64::max);
        assert!((peak - (f.d + f.sv)).abs() < 1e-6 * f.d, "{peak}");
    }

    #[test]
    fn a_fit_recovers_the_coefficients_of_its_own_curve() {
        // Points made by a known formula over three loads: the fit returns it to
        // 1e-6 relative in F_x (the coefficients themselves trade off a little).
        let truth = book_like();
        let mut points = Vec::new();
        for fz in [3000.0, 5000.0, 7000.0] {
            let peak = (truth.factors(fz, 2e5).d).abs();
            for i in 0..=60 {
                let kappa = -0.3 + 0.01 * i as f64;
                points.push(Point {
                    kappa,
                    fz,
                    pressure: 2e5,
                    fx: truth.fx(kappa, fz, 2e5),
                    scale: peak,
                });
            }
        }
        let base = Mf61 {
            p: [0.0; 18],
            ..truth.clone()
        };
        let got = fit(&points, &base, &free_for(3)).unwrap();
        assert!(got.rms_rel < 1e-6, "rms {}", got.rms_rel);
        assert!(got.status.is_success(), "{:?}", got.status);
    }
}
