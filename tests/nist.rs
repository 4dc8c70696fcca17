//! The bounded LM solver on the 27 NIST StRD nonlinear regression problems
//! (NIST Information Technology Laboratory, Statistical Reference Datasets; public
//! domain; the files are in tests/fixtures/nist-strd/ as NIST distributes them:
//! model, data, two starts, certified values with certified standard deviations,
//! certified residual sum of squares).
//!
//! Each problem is run from both starts with exact Jacobians (forward-mode dual
//! numbers through the model), the solver's default settings and up to 1000
//! iterations: unbounded, and again inside the box −10m … +10m per parameter with
//! m = max(|start|, |certified|). The score is NIST's log relative error, LRE =
//! −log10(|b − b_cert| / |b_cert|), of the worst parameter; 4 digits count as solved.
//!
//! Reference figures (SciPy `least_squares(method="lm")`, i.e. MINPACK, same
//! problems and budget): 50 of 54 problem-starts at LRE ≥ 4; it misses ENSO from
//! both starts (≈ 3.2 digits), MGH09 Start 2 (3.99) and BoxBOD Start 1 (stops on a
//! plateau at RSS 9771.5).
//!
//! This solver misses four in each setting, none with a false `converged`:
//! - ENSO, both starts, both settings: 3.2–3.3 digits at the certified RSS (the
//!   nine-parameter harmonic model is that ill-conditioned; MINPACK gets the same);
//! - BoxBOD Start 1, unbounded: `stalled` on the plateau where exp(−b2 x) ≈ 0 and b2
//!   no longer moves the model (MINPACK stops there too); solved inside the box;
//! - MGH09 Start 1, unbounded: `max_iterations` at 3× the certified RSS (the far start
//!   drifts along b2…b4 before it finds the valley); solved inside the box;
//! - MGH10 Start 1, boxed: `max_iterations` (the steps that reach the box slow the
//!   long descent in b1); solved unbounded to 9.9 digits;
//! - Rat43 Start 1, boxed: `stalled` on a plateau where b2…b4 no longer move the
//!   model (their columns vanish); solved unbounded.

use argmin::core::{Error, Executor, Jacobian, Operator, State};
use atiim::calibrate::lm::{BoundedLm, LmSettings, LmState, LmStatus};
use atiim::calibrate::uncertainty::covariance;
use atiim::parameters::Loss;
use nalgebra::{DMatrix, DVector};
use std::io::Write;
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::path::Path;

// ---- forward-mode dual numbers (value and gradient over up to 9 parameters) ----

const NMAX: usize = 9;

#[derive(Clone, Copy, Debug)]
struct Dual {
    v: f64,
    d: [f64; NMAX],
}

impl Dual {
    fn c(v: f64) -> Dual {
        Dual { v, d: [0.0; NMAX] }
    }
    fn var(v: f64, k: usize) -> Dual {
        let mut d = [0.0; NMAX];
        d[k] = 1.0;
        Dual { v, d }
    }
    /// f(self) with f'(self) = df.
    fn chain(self, v: f64, df: f64) -> Dual {
        let mut d = self.d;
        for x in &mut d {
            *x *= df;
        }
        Dual { v, d }
    }
}

/// What a model needs of a number: arithmetic and a few functions.
trait Num:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn c(v: f64) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn atan(self) -> Self;
    fn powf(self, e: f64) -> Self;
    /// self^e with a variable exponent (self > 0)
    fn pow(self, e: Self) -> Self {
        (self.ln() * e).exp()
    }
}

impl Num for f64 {
    fn c(v: f64) -> f64 {
        v
    }
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    fn ln(self) -> f64 {
        f64::ln(self)
    }
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    fn cos(self) -> f64 {
        f64::cos(self)
    }
    fn atan(self) -> f64 {
        f64::atan(self)
    }
    fn powf(self, e: f64) -> f64 {
        f64::powf(self, e)
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        let mut d = self.d;
        for (x, y) in d.iter_mut().zip(&o.d) {
            *x += y;
        }
        Dual { v: self.v + o.v, d }
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        self + (-o)
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        self.chain(-self.v, -1.0)
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        let mut d = [0.0; NMAX];
        for (k, x) in d.iter_mut().enumerate() {
            *x = self.d[k] * o.v + self.v * o.d[k];
        }
        Dual { v: self.v * o.v, d }
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        let mut d = [0.0; NMAX];
        for (k, x) in d.iter_mut().enumerate() {
            *x = (self.d[k] * o.v - self.v * o.d[k]) / (o.v * o.v);
        }
        Dual { v: self.v / o.v, d }
    }
}
impl Num for Dual {
    fn c(v: f64) -> Dual {
        Dual::c(v)
    }
    fn exp(self) -> Dual {
        let e = self.v.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Dual {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    fn sin(self) -> Dual {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Dual {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn atan(self) -> Dual {
        self.chain(self.v.atan(), 1.0 / (1.0 + self.v * self.v))
    }
    fn powf(self, e: f64) -> Dual {
        self.chain(self.v.powf(e), e * self.v.powf(e - 1.0))
    }
}

// ---- the 27 models, as each file states them ----

fn model<T: Num>(name: &str, b: &[T], x: &[f64]) -> T {
    let c = T::c;
    let x0 = c(x[0]);
    let one = c(1.0);
    let pi = std::f64::consts::PI;
    match name {
        "Misra1a" | "BoxBOD" => b[0] * (one - (-(b[1] * x0)).exp()),
        "Chwirut1" | "Chwirut2" => (-(b[0] * x0)).exp() / (b[1] + b[2] * x0),
        "Lanczos1" | "Lanczos2" | "Lanczos3" => {
            b[0] * (-(b[1] * x0)).exp() + b[2] * (-(b[3] * x0)).exp() + b[4] * (-(b[5] * x0)).exp()
        }
        "Gauss1" | "Gauss2" | "Gauss3" => {
            let g1 = (x0 - b[3]) / b[4];
            let g2 = (x0 - b[6]) / b[7];
            b[0] * (-(b[1] * x0)).exp() + b[2] * (-(g1 * g1)).exp() + b[5] * (-(g2 * g2)).exp()
        }
        "DanWood" => b[0] * c(x[0]).pow(b[1]),
        "Misra1b" => b[0] * (one - (one + b[1] * x0 / c(2.0)).powf(-2.0)),
        "Kirby2" => (b[0] + b[1] * x0 + b[2] * x0 * x0) / (one + b[3] * x0 + b[4] * x0 * x0),
        "Hahn1" | "Thurber" => {
            let x2 = x0 * x0;
            let x3 = x2 * x0;
            (b[0] + b[1] * x0 + b[2] * x2 + b[3] * x3) / (one + b[4] * x0 + b[5] * x2 + b[6] * x3)
        }
        "Nelson" => b[0] - b[1] * x0 * (-(b[2] * c(x[1]))).exp(),
        "MGH17" => b[0] + b[1] * (-(x0 * b[3])).exp() + b[2] * (-(x0 * b[4])).exp(),
        "Misra1c" => b[0] * (one - (one + c(2.0) * b[1] * x0).powf(-0.5)),
        "Misra1d" => b[0] * b[1] * x0 / (one + b[1] * x0),
        "Roszman1" => b[0] - b[1] * x0 - (b[2] / (x0 - b[3])).atan() / c(pi),
        "ENSO" => {
            let w = c(2.0 * pi) * x0;
            b[0] + b[1] * (w / c(12.0)).cos()
                + b[2] * (w / c(12.0)).sin()
                + b[4] * (w / b[3]).cos()
                + b[5] * (w / b[3]).sin()
                + b[7] * (w / b[6]).cos()
                + b[8] * (w / b[6]).sin()
        }
        "MGH09" => b[0] * (x0 * x0 + x0 * b[1]) / (x0 * x0 + x0 * b[2] + b[3]),
        "Eckerle4" => {
            let u = (x0 - b[2]) / b[1];
            (b[0] / b[1]) * (c(-0.5) * u * u).exp()
        }
        "Rat42" => b[0] / (one + (b[1] - b[2] * x0).exp()),
        "MGH10" => b[0] * (b[1] / (x0 + b[2])).exp(),
        "Rat43" => b[0] / (one + (b[1] - b[2] * x0).exp()).pow(one / b[3]),
        "Bennett5" => b[0] * (b[1] + x0).pow(-(one / b[2])),
        other => panic!("no model for {other}"),
    }
}

// ---- the file format ----

struct Nist {
    name: String,
    starts: [Vec<f64>; 2],
    certified: Vec<f64>,
    certified_sd: Vec<f64>,
    certified_rss: f64,
    /// (y, x…) per observation; Nelson's y is log(y), as its file states
    data: Vec<(f64, Vec<f64>)>,
}

fn parse(path: &Path) -> Nist {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let name = path.file_stem().unwrap().to_string_lossy().to_string();
    let (mut s1, mut s2, mut cert, mut sd) = (vec![], vec![], vec![], vec![]);
    let mut rss = f64::NAN;
    for l in &lines {
        let t = l.trim();
        if t.starts_with('b') && t.contains('=') {
            let (lhs, rhs) = t.split_once('=').unwrap();
            if lhs.trim()[1..].parse::<usize>().is_ok() {
                let v: Vec<f64> = rhs.split_whitespace().map(|w| w.parse().unwrap()).collect();
                assert_eq!(v.len(), 4, "{name}: {t}");
                s1.push(v[0]);
                s2.push(v[1]);
                cert.push(v[2]);
                sd.push(v[3]);
            }
        }
        if let Some(r) = t.strip_prefix("Residual Sum of Squares:") {
            rss = r.trim().parse().unwrap();
        }
    }
    // "Data   (lines a to b)" in the header says where the observations are.
    let range = lines
        .iter()
        .find(|l| l.trim_start().starts_with("Data") && l.contains("(lines"))
        .unwrap();
    let nums: Vec<usize> = range
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    let (a, b) = (nums[0], nums[1]);
    let data = lines[a - 1..b]
        .iter()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|w| w.parse().unwrap()).collect();
            let y = if name == "Nelson" { v[0].ln() } else { v[0] };
            (y, v[1..].to_vec())
        })
        .collect();
    Nist {
        name,
        starts: [s1, s2],
        certified: cert,
        certified_sd: sd,
        certified_rss: rss,
        data,
    }
}

/// The residuals r_i = model(b, x_i) − y_i and their exact Jacobian.
struct Problem<'a>(&'a Nist);

impl Operator for Problem<'_> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, b: &DVector<f64>) -> Result<DVector<f64>, Error> {
        let bs: Vec<f64> = b.iter().copied().collect();
        Ok(DVector::from_iterator(
            self.0.data.len(),
            self.0
                .data
                .iter()
                .map(|(y, x)| model(&self.0.name, &bs, x) - y),
        ))
    }
}

impl Jacobian for Problem<'_> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, b: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        let p = b.len();
        let bd: Vec<Dual> = (0..p).map(|k| Dual::var(b[k], k)).collect();
        let mut j = DMatrix::zeros(self.0.data.len(), p);
        for (i, (_, x)) in self.0.data.iter().enumerate() {
            let m = model(&self.0.name, &bd, x);
            for k in 0..p {
                j[(i, k)] = m.d[k];
            }
        }
        Ok(j)
    }
}

const FILES: [&str; 27] = [
    "Misra1a", "Chwirut2", "Chwirut1", "Lanczos3", "Gauss1", "Gauss2", "DanWood", "Misra1b",
    "Kirby2", "Hahn1", "Nelson", "MGH17", "Lanczos1", "Lanczos2", "Gauss3", "Misra1c", "Misra1d",
    "Roszman1", "ENSO", "MGH09", "Thurber", "BoxBOD", "Rat42", "MGH10", "Eckerle4", "Rat43",
    "Bennett5",
];

/// The problem-starts MINPACK does not solve to 4 digits either.
const MINPACK_MISSES: [(&str, usize); 4] = [("ENSO", 1), ("ENSO", 2), ("MGH09", 2), ("BoxBOD", 1)];

struct Run {
    problem: String,
    start: usize,
    boxed: bool,
    lre: f64,
    status: LmStatus,
    iterations: u64,
    rss: f64,
    b: Vec<f64>,
}

/// The status and, for `converged`, the test that fired (gtol, ftol, xtol, zero residual).
fn label(s: &LmStatus) -> String {
    match s {
        LmStatus::Converged(r) if r.contains("gtol") => "converged gtol".into(),
        LmStatus::Converged(r) if r.contains("ftol") => "converged ftol".into(),
        LmStatus::Converged(r) if r.contains("xtol") => "converged xtol".into(),
        s => s.name().into(),
    }
}

fn lre(b: &[f64], cert: &[f64]) -> f64 {
    b.iter()
        .zip(cert)
        .map(|(v, c)| {
            let rel = (v - c).abs() / c.abs();
            if rel == 0.0 {
                15.0
            } else {
                (-rel.log10()).clamp(0.0, 15.0)
            }
        })
        .fold(f64::INFINITY, f64::min)
}

fn solve(n: &Nist, start: usize, boxed: bool) -> Run {
    let p = n.certified.len();
    let x0 = &n.starts[start - 1];
    let (lo, hi): (Vec<f64>, Vec<f64>) = if boxed {
        (0..p)
            .map(|k| {
                let m = x0[k].abs().max(n.certified[k].abs());
                (-10.0 * m, 10.0 * m)
            })
            .unzip()
    } else {
        (vec![f64::NEG_INFINITY; p], vec![f64::INFINITY; p])
    };
    let settings = LmSettings {
        max_iterations: 1000,
        ..LmSettings::default()
    };
    let solver = BoundedLm::new(
        DVector::from_vec(lo),
        DVector::from_vec(hi),
        Loss::Linear,
        settings,
    )
    .unwrap();
    let res = Executor::new(Problem(n), solver)
        .configure(|s: LmState| s.param(DVector::from_column_slice(x0)))
        .run();
    let (b, status, iterations) = match res {
        Ok(r) => {
            let st = r.state();
            let b: Vec<f64> = st.get_best_param().unwrap().iter().copied().collect();
            (b, r.solver.status.clone(), st.get_iter())
        }
        Err(e) => (x0.clone(), LmStatus::Failed(e.to_string()), 0),
    };
    let r = Problem(n).apply(&DVector::from_column_slice(&b)).unwrap();
    Run {
        problem: n.name.clone(),
        start,
        boxed,
        lre: lre(&b, &n.certified),
        status,
        iterations,
        rss: r.norm_squared(),
        b,
    }
}

#[test]
fn nist_strd_nonlinear_regression() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/nist-strd");
    let problems: Vec<Nist> = FILES
        .iter()
        .map(|f| parse(&dir.join(format!("{f}.dat"))))
        .collect();
    let mut out = std::io::stderr().lock();
    let _ = writeln!(
        out,
        "\nNIST StRD: worst-parameter LRE (4 = solved), status, iterations; unbounded | boxed ±10m"
    );
    let _ = writeln!(
        out,
        "{:<9} {:>5} | {:>5} {:<15} {:>5} {:>9} | {:>5} {:<15} {:>5} {:>9}",
        "problem",
        "start",
        "LRE",
        "status",
        "iter",
        "RSS/cert",
        "LRE",
        "status",
        "iter",
        "RSS/cert"
    );
    let mut runs = Vec::new();
    let mut sd_checked = 0;
    for n in &problems {
        for start in [1, 2] {
            let free = solve(n, start, false);
            let boxed = solve(n, start, true);
            let _ = writeln!(
                out,
                "{:<9} {:>5} | {:>5.1} {:<15} {:>5} {:>9.3e} | {:>5.1} {:<15} {:>5} {:>9.3e}",
                n.name,
                start,
                free.lre,
                label(&free.status),
                free.iterations,
                free.rss / n.certified_rss,
                boxed.lre,
                label(&boxed.status),
                boxed.iterations,
                boxed.rss / n.certified_rss
            );
            if std::env::var_os("NIST_VERBOSE").is_some() {
                let _ = writeln!(out, "    {:?}\n    {:?}", free.status, boxed.status);
            }
            // The covariance code reproduces NIST's certified standard deviations
            // wherever the parameters are right to 6 digits: s² (JᵀJ)⁻¹, s² = RSS/(n−p).
            for run in [&free, &boxed] {
                if run.lre >= 6.0 {
                    let b = DVector::from_column_slice(&run.b);
                    let j = Problem(n).jacobian(&b).unwrap();
                    let dof = (n.data.len() - n.certified.len()) as f64;
                    // Lanczos1's residuals are at the rounding level of its data (RSS
                    // 1.4e-25): no double-precision run reproduces its RSS to 1e-3, so
                    // there s² is the certified one and (JᵀJ)⁻¹ is what is checked.
                    let rss = if n.certified_rss < 1e-20 {
                        n.certified_rss
                    } else {
                        run.rss
                    };
                    let cov = covariance(&j, rss / dof);
                    assert_eq!(cov.rank, n.certified.len(), "{}: J full rank", n.name);
                    let cov = cov.matrix;
                    for k in 0..n.certified.len() {
                        let sd = cov[(k, k)].sqrt();
                        let rel = (sd - n.certified_sd[k]).abs() / n.certified_sd[k];
                        assert!(
                            rel < 1e-3,
                            "{} start {start}: sd of b{} {sd:e} vs certified {:e} ({rel:.1e} relative)",
                            n.name,
                            k + 1,
                            n.certified_sd[k]
                        );
                    }
                    sd_checked += 1;
                }
            }
            runs.push(free);
            runs.push(boxed);
        }
    }
    for boxed in [false, true] {
        let these: Vec<&Run> = runs.iter().filter(|r| r.boxed == boxed).collect();
        let solved = these.iter().filter(|r| r.lre >= 4.0).count();
        let missed: Vec<String> = these
            .iter()
            .filter(|r| r.lre < 4.0)
            .map(|r| format!("{} start {} ({:.2})", r.problem, r.start, r.lre))
            .collect();
        let _ = writeln!(
            out,
            "{}: {solved} of {} problem-starts at LRE ≥ 4 (MINPACK: 50); missed: {}",
            if boxed { "boxed" } else { "unbounded" },
            these.len(),
            missed.join(", ")
        );
        assert!(
            solved >= 50,
            "{}: only {solved} of 54 at LRE ≥ 4; missed {missed:?}",
            if boxed { "boxed" } else { "unbounded" }
        );
    }
    let _ = writeln!(
        out,
        "standard deviations checked against NIST's on {sd_checked} runs"
    );
    // No false "converged": outside MINPACK's misses, a run that says converged is at
    // the certified minimum (RSS within 1 %; 1e-20 absolute for Lanczos1, whose
    // certified RSS of 1.4e-25 is at the rounding level of its data).
    for r in &runs {
        if MINPACK_MISSES.contains(&(r.problem.as_str(), r.start)) {
            continue;
        }
        let n = problems.iter().find(|n| n.name == r.problem).unwrap();
        if r.status.is_success() {
            assert!(
                r.rss <= 1.01 * n.certified_rss + 1e-20,
                "{} start {} ({}): converged at RSS {:e}, certified {:e}: {:?}",
                r.problem,
                r.start,
                if r.boxed { "boxed" } else { "unbounded" },
                r.rss,
                n.certified_rss,
                r.status
            );
        }
    }
}

#[test]
fn the_parser_reads_every_file_whole() {
    // Each file's header counts its observations and parameters: the parser agrees.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/nist-strd");
    for f in FILES {
        let n = parse(&dir.join(format!("{f}.dat")));
        let text = std::fs::read_to_string(dir.join(format!("{f}.dat"))).unwrap();
        let obs: usize = text
            .lines()
            .find_map(|l| l.trim().strip_prefix("Number of Observations:"))
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        assert_eq!(n.data.len(), obs, "{f}");
        assert!(n.certified.len() >= 2 && n.certified.len() <= NMAX, "{f}");
        assert_eq!(n.starts[0].len(), n.certified.len(), "{f}");
        // At the certified values the model's RSS is the certified one (to 1e-6
        // relative: the certified values carry 11 digits).
        let r = Problem(&n)
            .apply(&DVector::from_column_slice(&n.certified))
            .unwrap();
        // (Lanczos1's certified RSS, 1.4e-25, is below what 11-digit values reach.)
        let rel = (r.norm_squared() - n.certified_rss).abs() / n.certified_rss;
        assert!(
            rel < 1e-6 || r.norm_squared() < 1e-20,
            "{f}: RSS at certified {:e} vs {:e}",
            r.norm_squared(),
            n.certified_rss
        );
    }
}
