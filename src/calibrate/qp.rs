//! The step problem of the bounded Levenberg–Marquardt solver: a convex quadratic
//! program over a box,
//!
//! ```text
//! minimise ½ uᵀ H u + gᵀ u    subject to   lo ≤ u ≤ hi
//! ```
//!
//! with H symmetric positive definite and bounds that may be infinite. [`BoxQp`] is
//! the capability the solver needs; [`ClarabelQp`] implements it with clarabel's
//! interior-point method. The solver hands it a problem already rescaled to unit
//! curvature (H's diagonal near 1), so clarabel's tolerances mean the same thing
//! whatever the units of the user's parameters.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector};

/// Why a step QP has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// The bounds leave no feasible point (some lo > hi).
    #[error("the step QP has an empty box (lower bound above upper bound at index {index})")]
    EmptyBox { index: usize },
    /// The QP solver stopped without a solution; its status is named.
    #[error("the step QP ended with {solver} status {status}")]
    Solver {
        solver: &'static str,
        status: String,
    },
}

/// A solver for box-constrained convex QPs.
pub trait BoxQp: Sync {
    /// The minimiser u of ½ uᵀHu + gᵀu over lo ≤ u ≤ hi.
    fn solve(
        &self,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
    ) -> Result<DVector<f64>, QpError>;
}

/// clarabel's interior-point method, default settings (quiet).
#[derive(Debug, Clone, Copy, Default)]
pub struct ClarabelQp;

impl BoxQp for ClarabelQp {
    fn solve(
        &self,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
    ) -> Result<DVector<f64>, QpError> {
        let n = g.len();
        if let Some(index) = (0..n).find(|&k| lo[k] > hi[k]) {
            return Err(QpError::EmptyBox { index });
        }
        // P: upper triangle, column by column.
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
        for j in 0..n {
            for i in 0..=j {
                rowval.push(i);
                nzval.push(h[(i, j)]);
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(n, n, colptr, rowval, nzval);
        // u_k ≤ hi_k and −u_k ≤ −lo_k, rows for finite bounds only; each column of A
        // holds its variable's rows, in order.
        let mut a_colptr = vec![0usize];
        let (mut a_row, mut a_val, mut b) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..n {
            if hi[k].is_finite() {
                a_row.push(b.len());
                a_val.push(1.0);
                b.push(hi[k]);
            }
            if lo[k].is_finite() {
                a_row.push(b.len());
                a_val.push(-1.0);
                b.push(-lo[k]);
            }
            a_colptr.push(a_row.len());
        }
        let m = b.len();
        let a = CscMatrix::new(m, n, a_colptr, a_row, a_val);
        let q: Vec<f64> = g.iter().copied().collect();
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .map_err(|e| QpError::Solver {
                solver: "clarabel",
                status: format!("settings {e:?}"),
            })?;
        let cones = [NonnegativeConeT(m)];
        let mut solver =
            DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|e| QpError::Solver {
                solver: "clarabel",
                status: format!("setup {e:?}"),
            })?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                // Interior-point iterates end a hair inside or outside the box: clamp.
                Ok(DVector::from_iterator(
                    n,
                    (0..n).map(|k| solver.solution.x[k].clamp(lo[k], hi[k])),
                ))
            }
            s => Err(QpError::Solver {
                solver: "clarabel",
                status: format!("{s:?}"),
            }),
        }
    }
}
