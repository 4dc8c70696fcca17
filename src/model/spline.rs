//! Natural cubic spline over one variable: the paper's "spline method" (§4.3) for
//! rubber properties given at several temperatures.
//!
//! One knot gives a constant, two a straight line, three or more a natural cubic
//! (zero second derivative at both ends). Outside the knots the value is clamped to
//! the end value and the caller is told, so that it can warn (docs/model.md §1).

/// A natural cubic spline through `(x_i, y_i)`, `x` strictly increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct NaturalSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots (all zero for one or two knots).
    m: Vec<f64>,
}

/// Where an evaluation fell relative to the knots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Range {
    Inside,
    /// Below the first knot: the first value was used.
    ClampedLow,
    /// Above the last knot: the last value was used.
    ClampedHigh,
}

impl NaturalSpline {
    /// Builds the spline; `None` when the knots are empty, unequal in number, not
    /// finite or not strictly increasing (the loaders check and report these first).
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Option<Self> {
        let n = x.len();
        if n == 0 || y.len() != n || x.iter().chain(&y).any(|v| !v.is_finite()) {
            return None;
        }
        if x.windows(2).any(|w| w[1] <= w[0]) {
            return None;
        }
        let mut m = vec![0.0; n];
        if n >= 3 {
            // Tridiagonal system for interior second derivatives (Thomas algorithm).
            let k = n - 2;
            let mut diag = vec![0.0; k];
            let mut rhs = vec![0.0; k];
            let mut upper = vec![0.0; k];
            for i in 1..n - 1 {
                let h0 = x[i] - x[i - 1];
                let h1 = x[i + 1] - x[i];
                diag[i - 1] = 2.0 * (h0 + h1);
                upper[i - 1] = h1;
                rhs[i - 1] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
            }
            for i in 1..k {
                let lower = x[i + 1] - x[i];
                let w = lower / diag[i - 1];
                diag[i] -= w * upper[i - 1];
                rhs[i] -= w * rhs[i - 1];
            }
            for i in (0..k).rev() {
                let next = if i + 1 < k { m[i + 2] } else { 0.0 };
                m[i + 1] = (rhs[i] - upper[i] * next) / diag[i];
            }
        }
        Some(NaturalSpline { x, y, m })
    }

    /// The value at `t`, and whether `t` was inside the knots.
    pub fn eval(&self, t: f64) -> (f64, Range) {
        let n = self.x.len();
        if n == 1 {
            let r = if t < self.x[0] {
                Range::ClampedLow
            } else if t > self.x[0] {
                Range::ClampedHigh
            } else {
                Range::Inside
            };
            return (self.y[0], r);
        }
        if t < self.x[0] {
            return (self.y[0], Range::ClampedLow);
        }
        if t > self.x[n - 1] {
            return (self.y[n - 1], Range::ClampedHigh);
        }
        let i = match self.x.partition_point(|&xi| xi <= t) {
            0 => 0,
            p if p >= n => n - 2,
            p => p - 1,
        };
        let (x0, x1) = (self.x[i], self.x[i + 1]);
        let h = x1 - x0;
        let a = (x1 - t) / h;
        let b = (t - x0) / h;
        let v = a * self.y[i]
            + b * self.y[i + 1]
            + ((a * a * a - a) * self.m[i] + (b * b * b - b) * self.m[i + 1]) * h * h / 6.0;
        (v, Range::Inside)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_knots_and_lines() {
        // A natural spline interpolates its knots exactly and reproduces a straight
        // line exactly (its second derivative is zero everywhere).
        let s = NaturalSpline::new(vec![-10.0, -5.0, -1.0, 4.0], vec![1.0, 2.0, 2.8, 3.8]).unwrap();
        for (x, y) in [(-10.0, 1.0), (-5.0, 2.0), (-1.0, 2.8), (4.0, 3.8)] {
            assert!((s.eval(x).0 - y).abs() < 1e-12);
        }
        let line = NaturalSpline::new(vec![0.0, 1.0, 3.0], vec![1.0, 3.0, 7.0]).unwrap();
        assert!((line.eval(2.0).0 - 5.0).abs() < 1e-12);
        assert_eq!(line.eval(5.0), (7.0, Range::ClampedHigh));
        assert_eq!(line.eval(-1.0), (1.0, Range::ClampedLow));
    }

    #[test]
    fn natural_spline_matches_hand_solution() {
        // Knots (0,0), (1,1), (2,0): the single interior second derivative solves
        // 2(h0+h1) m1 = 6((0-1)/1 - (1-0)/1) → m1 = -3; at t = 0.5 the cubic gives
        // 0.5 + (0.125-0.5)(-3)/6 = 0.6875.
        let s = NaturalSpline::new(vec![0.0, 1.0, 2.0], vec![0.0, 1.0, 0.0]).unwrap();
        assert!((s.eval(0.5).0 - 0.6875).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_knots() {
        assert!(NaturalSpline::new(vec![], vec![]).is_none());
        assert!(NaturalSpline::new(vec![1.0, 1.0], vec![1.0, 2.0]).is_none());
        assert!(NaturalSpline::new(vec![1.0, f64::NAN], vec![1.0, 2.0]).is_none());
    }
}
