//! The pressure map as a contact patch (docs/model.md §2).
//!
//! Assumptions: a cell is in contact when its pressure exceeds the threshold (0 by
//! default: the sensor's noise threshold was applied at export). Row index grows
//! along the rolling direction with row 0 at the leading edge (the loader reorients
//! a map whose campaign says otherwise). Each column's leading edge is its first
//! contact row i0(j); a cell's extent along rolling is x ∈ [(i−i0)Δx, (i−i0+1)Δx].
//! Gaps inside a column take time to cross but generate no heat.
//!
//! The Jaeger sum of Eq. 1 integrated over cells (docs/model.md §3) depends on the map
//! only through the weighted pressure sum S_i = Σ_{k=i0..i} p_k w(i−k); it is
//! computed here, once per map, so that the thermal stage is a single scaling. The
//! paper's own point-source reading (§3b) needs only p_ij / √n_j, n_j the contact
//! cells of the cell's column; it is cached beside it.

use super::{positive, ModelError};

/// A pressure map in SI: `pressure[i * cols + j]` is row i (along rolling, 0 at the
/// leading edge), column j, in Pa; 0 where there is no contact.
#[derive(Debug, Clone, PartialEq)]
pub struct PressureMap {
    pub rows: usize,
    pub cols: usize,
    /// Δx, spacing along the rolling direction (the export's ROW_SPACING), m
    pub dx: f64,
    /// Δy, spacing across it (COL_SPACING), m
    pub dy: f64,
    pub pressure: Vec<f64>,
}

impl PressureMap {
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.pressure[i * self.cols + j]
    }

    /// Σ p_ij A_c, N: the normal load the map carries.
    pub fn load(&self) -> f64 {
        self.pressure.iter().sum::<f64>() * self.dx * self.dy
    }

    /// The same map with its rows in reverse order (leading edge at the last row).
    pub fn flipped_rows(&self) -> PressureMap {
        let mut pressure = Vec::with_capacity(self.pressure.len());
        for i in (0..self.rows).rev() {
            pressure.extend_from_slice(&self.pressure[i * self.cols..(i + 1) * self.cols]);
        }
        PressureMap { pressure, ..*self }
    }

    /// The map scaled so that Σ p A_c equals `load` (the optional `scale_to_load`).
    pub fn scaled_to_load(&self, load: f64) -> PressureMap {
        let k = load / self.load();
        PressureMap {
            pressure: self.pressure.iter().map(|p| p * k).collect(),
            ..*self
        }
    }
}

/// One contact cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub row: usize,
    pub col: usize,
    /// p_ij, Pa
    pub pressure: f64,
    /// i − i0(j): cells between this one and its column's leading edge
    pub steps: usize,
    /// S_i = Σ_{k=i0..i} p_k w(i−k), Pa (the map's part of the plane-source rise, §3a)
    pub jaeger_sum: f64,
    /// p_ij / √n_j, Pa, n_j the contact cells of column j (the map's part of the
    /// point-source rise, §3b: ΔT_ij ∝ p_ij /√t_j with t_j = n_j Δx / V_t)
    pub point_sum: f64,
}

/// The contact patch of a map: its contact cells, column by column.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPatch {
    pub rows: usize,
    pub cols: usize,
    pub dx: f64,
    pub dy: f64,
    /// Contact cells ordered by column, then by row.
    pub cells: Vec<Cell>,
    /// Σ p A_c over contact cells, N
    pub load: f64,
}

/// w(m) = √(m + ½) − √(max(m − ½, 0)): the weight of the cell m steps upstream in
/// the Jaeger sum (docs/model.md §3, with t_c − t_s = (m + ½)τ, t_c − t_e = (m − ½)τ).
pub fn jaeger_weight(m: usize) -> f64 {
    let m = m as f64;
    (m + 0.5).sqrt() - (m - 0.5).max(0.0).sqrt()
}

/// w(0..n): from a table computed once for the usual map sizes, else fresh.
fn jaeger_weights(n: usize) -> std::borrow::Cow<'static, [f64]> {
    const TABLE: usize = 512;
    static WEIGHTS: std::sync::OnceLock<Vec<f64>> = std::sync::OnceLock::new();
    if n <= TABLE {
        let w = WEIGHTS.get_or_init(|| (0..TABLE).map(jaeger_weight).collect());
        std::borrow::Cow::Borrowed(&w[..n])
    } else {
        std::borrow::Cow::Owned((0..n).map(jaeger_weight).collect())
    }
}

/// Columns at least this long take the FFT path of [`jaeger_sums`]: below it the
/// direct sum is as fast and every usual map (a few hundred rows) keeps the exact
/// same bits.
pub const FFT_MIN_ROWS: usize = 2048;

/// S_m = Σ_{k ≤ m} p_k w(m − k) for every m of a column (model.md §3), into `sums`.
///
/// Direct: axpy updates over m for each upstream k (independent adds: the loop
/// vectorises), O(n²). From [`FFT_MIN_ROWS`] rows: the same causal convolution by
/// FFT, O(n log n), equal to the direct sum to rounding (every term is ≥ 0, so the
/// FFT's error, relative to the largest sum, is that of the sum itself).
pub fn jaeger_sums(col: &[f64], weights: &[f64], sums: &mut Vec<f64>) {
    let n = col.len();
    sums.clear();
    if n < FFT_MIN_ROWS {
        sums.resize(n, 0.0);
        for (k, &pk) in col.iter().enumerate() {
            if pk != 0.0 {
                for (s, w) in sums[k..].iter_mut().zip(weights.iter()) {
                    *s += pk * w;
                }
            }
        }
        return;
    }
    use rustfft::num_complex::Complex;
    let len = (2 * n).next_power_of_two();
    let fft = rustfft::FftPlanner::<f64>::new().plan_fft_forward(len);
    let ifft = rustfft::FftPlanner::<f64>::new().plan_fft_inverse(len);
    let spread = |v: &[f64]| {
        let mut c: Vec<Complex<f64>> = v.iter().map(|&x| Complex::new(x, 0.0)).collect();
        c.resize(len, Complex::new(0.0, 0.0));
        c
    };
    let (mut a, mut b) = (spread(col), spread(&weights[..n]));
    fft.process(&mut a);
    fft.process(&mut b);
    for (x, y) in a.iter_mut().zip(&b) {
        *x *= y;
    }
    ifft.process(&mut a);
    let scale = 1.0 / len as f64;
    // The sum of non-negative terms is ≥ 0: rounding may not make it negative.
    sums.extend(a[..n].iter().map(|c| (c.re * scale).max(0.0)));
}

impl ContactPatch {
    /// Builds the patch; cells with p > `threshold` (Pa) are in contact.
    pub fn new(map: &PressureMap, threshold: f64) -> Result<ContactPatch, ModelError> {
        positive("row spacing", map.dx)?;
        positive("column spacing", map.dy)?;
        if map.pressure.len() != map.rows * map.cols {
            return Err(ModelError::invalid(
                "pressure map",
                map.pressure.len() as f64,
                format!(
                    "has {} values for {} × {} cells",
                    map.pressure.len(),
                    map.rows,
                    map.cols
                ),
            ));
        }
        // One branch-free pass over the rows (it vectorises): any bad value, the
        // contact count, and each column's first and last contact row (kept as f64
        // so that min and max vectorise too).
        let (mut any_bad, mut n_contact) = (false, 0usize);
        let mut first = vec![f64::INFINITY; map.cols];
        let mut last = vec![f64::NEG_INFINITY; map.cols];
        if map.cols > 0 {
            for (i, row) in map.pressure.chunks_exact(map.cols).enumerate() {
                let at = i as f64;
                for ((&p, f), l) in row.iter().zip(first.iter_mut()).zip(last.iter_mut()) {
                    any_bad |= !(0.0..=f64::MAX).contains(&p);
                    // (a zero pressure is never contact, whatever the threshold)
                    let contact = (p > threshold) & (p > 0.0);
                    n_contact += usize::from(contact);
                    *f = f.min(if contact { at } else { f64::INFINITY });
                    *l = l.max(if contact { at } else { f64::NEG_INFINITY });
                }
            }
        }
        if let Some(bad) = any_bad
            .then(|| map.pressure.iter().find(|p| !(0.0..=f64::MAX).contains(*p)))
            .flatten()
        {
            return Err(ModelError::invalid(
                "pressure",
                *bad,
                "must be finite and ≥ 0",
            ));
        }
        let weights = jaeger_weights(map.rows);
        let mut cells = Vec::with_capacity(n_contact);
        let mut col: Vec<f64> = Vec::with_capacity(map.rows);
        let mut sums: Vec<f64> = Vec::with_capacity(map.rows);
        for (j, (&f, &l)) in first.iter().zip(&last).enumerate() {
            if f > l {
                continue;
            }
            // rows i0..i_end of column j: its leading edge to its last contact row
            let (i0, i_end) = (f as usize, l as usize + 1);
            col.clear();
            col.extend((i0..i_end).map(|i| {
                let p = map.pressure[i * map.cols + j];
                if p > threshold {
                    p
                } else {
                    0.0
                }
            }));
            jaeger_sums(&col, &weights, &mut sums);
            // n_j ≥ 1: the column's first and last rows are contact rows
            let n_j = col.iter().filter(|&&p| p != 0.0).count();
            let inv_sqrt_n = 1.0 / (n_j as f64).sqrt();
            for (m, (&p, &jaeger_sum)) in col.iter().zip(&sums).enumerate() {
                if p == 0.0 {
                    continue;
                }
                cells.push(Cell {
                    row: i0 + m,
                    col: j,
                    pressure: p,
                    steps: m,
                    jaeger_sum,
                    point_sum: p * inv_sqrt_n,
                });
            }
        }
        if cells.is_empty() {
            return Err(ModelError::invalid(
                "pressure map",
                0.0,
                "has no contact cell (no pressure above the threshold)",
            ));
        }
        let load = cells.iter().map(|c| c.pressure).sum::<f64>() * map.dx * map.dy;
        if !load.is_finite() {
            // (each pressure is finite; only their sum can overflow)
            return Err(ModelError::invalid(
                "pressure map",
                load,
                "carries a load Σ p A_c that is not a finite number (pressures near the largest float)",
            ));
        }
        Ok(ContactPatch {
            rows: map.rows,
            cols: map.cols,
            dx: map.dx,
            dy: map.dy,
            cells,
            load,
        })
    }

    /// A_c = Δx Δy, m²
    pub fn cell_area(&self) -> f64 {
        self.dx * self.dy
    }

    /// A = N_contact A_c, m²
    pub fn area(&self) -> f64 {
        self.cells.len() as f64 * self.cell_area()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_telescope_to_sqrt() {
        // Σ_{m=0..n} w(m) = √(n + ½): the uniform-column identity of docs/model.md §3.
        for n in 0..60 {
            let s: f64 = (0..=n).map(jaeger_weight).sum();
            assert!((s - (n as f64 + 0.5).sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn fft_sums_equal_the_direct_sums_to_rounding() {
        // A tall column with gaps and a wide spread of pressures, both paths.
        let n = FFT_MIN_ROWS + 517;
        let col: Vec<f64> = (0..n)
            .map(|i| {
                if i % 97 == 13 {
                    0.0
                } else {
                    1e3 + 1e5 * ((i as f64) * 0.37).sin().abs()
                }
            })
            .collect();
        let w: Vec<f64> = (0..n).map(jaeger_weight).collect();
        let mut fast = Vec::new();
        jaeger_sums(&col, &w, &mut fast);
        let mut direct = vec![0.0; n];
        for (k, &pk) in col.iter().enumerate() {
            for (s, w) in direct[k..].iter_mut().zip(&w) {
                *s += pk * w;
            }
        }
        let top = direct.iter().fold(0.0f64, |a, &b| a.max(b));
        let worst = fast
            .iter()
            .zip(&direct)
            .map(|(a, b)| (a - b).abs() / top)
            .fold(0.0f64, f64::max);
        // Rounding of an FFT of 2¹³ points: a few ε·log₂(len) of the largest sum.
        assert!(
            worst < 1e-13,
            "largest difference {worst:e} of the largest sum"
        );
    }

    #[test]
    fn leading_edge_and_gaps() {
        // Column 0: rows 1..3 with a gap at row 2; column 1: empty.
        let map = PressureMap {
            rows: 4,
            cols: 2,
            dx: 0.01,
            dy: 0.02,
            pressure: vec![0.0, 0.0, 1e5, 0.0, 0.0, 0.0, 2e5, 0.0],
        };
        let patch = ContactPatch::new(&map, 0.0).unwrap();
        assert_eq!(patch.cells.len(), 2);
        assert_eq!((patch.cells[0].row, patch.cells[0].steps), (1, 0));
        assert_eq!((patch.cells[1].row, patch.cells[1].steps), (3, 2));
        // S at row 3: 1e5·w(2) + 0·w(1) + 2e5·w(0)
        let s = 1e5 * jaeger_weight(2) + 2e5 * jaeger_weight(0);
        assert!((patch.cells[1].jaeger_sum - s).abs() < 1e-9);
        // n_0 = 2 contact cells (the gap takes no part): p /√2
        assert!((patch.cells[1].point_sum - 2e5 / 2f64.sqrt()).abs() < 1e-9);
        assert!((patch.load - 3e5 * 0.01 * 0.02).abs() < 1e-9);
        assert_eq!(map.flipped_rows().flipped_rows(), map);
    }
}
