//! Small dense factorisations, row by row, for the reduced systems of
//! [`super::kkt`] (a few dozen equations): an LU with partial pivoting,
//! whose one factorisation serves both `M x = b` and `Mᵀ y = c` (a square
//! LP basis needs both: the primal step and the multipliers), and a
//! Cholesky factorisation for the positive definite blocks. The rows are
//! contiguous, so each inner loop is one slice update or dot product.

/// `P M = L U`, `L` unit lower and `U` upper stored in one row-major
/// array, and the row permutation (`perm[k]`: the row of `M` that is row
/// `k` of `P M`).
#[derive(Clone, Debug)]
pub struct Lu {
    n: usize,
    lu: Vec<f64>,
    perm: Vec<usize>,
}

/// A pivot below this fraction of its column's largest entry in the
/// original matrix counts as zero (the matrix is then singular).
const PIVOT_TOL: f64 = 1e-13;

impl Lu {
    /// Factorises the `n x n` row-major matrix `m`; `None` when it is
    /// singular (a pivot below [`PIVOT_TOL`] of the matrix's largest
    /// entry) or not `n x n`.
    pub fn new(n: usize, mut m: Vec<f64>) -> Option<Lu> {
        if m.len() != n * n {
            return None;
        }
        let scale = m.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let tiny = PIVOT_TOL * scale;
        let mut perm: Vec<usize> = (0..n).collect();
        for k in 0..n {
            // The pivot: the largest entry of column k at or below row k.
            let mut best = (k, 0.0f64);
            for i in k..n {
                let v = m.get(i * n + k)?.abs();
                if v > best.1 {
                    best = (i, v);
                }
            }
            if best.1 <= tiny || !best.1.is_finite() {
                return None;
            }
            if best.0 != k {
                swap_rows(&mut m, n, k, best.0)?;
                perm.swap(k, best.0);
            }
            let (top, below) = m.split_at_mut((k + 1) * n);
            let pivot_row = top.get(k * n..)?;
            let pivot = *pivot_row.get(k)?;
            let tail = pivot_row.get(k + 1..)?;
            for row in below.chunks_exact_mut(n) {
                let Some(l) = row.get(k).map(|v| v / pivot) else {
                    continue;
                };
                if let Some(e) = row.get_mut(k) {
                    *e = l;
                }
                if l != 0.0 {
                    for (e, u) in row.get_mut(k + 1..)?.iter_mut().zip(tail) {
                        *e -= l * u;
                    }
                }
            }
        }
        Some(Lu { n, lu: m, perm })
    }

    /// The order of the system.
    pub fn dim(&self) -> usize {
        self.n
    }

    fn row(&self, i: usize) -> &[f64] {
        self.lu.get(i * self.n..(i + 1) * self.n).unwrap_or(&[])
    }

    /// `x` with `M x = b`, or `None` when `b` has the wrong length or the
    /// answer is not finite.
    pub fn solve(&self, b: &[f64]) -> Option<Vec<f64>> {
        let n = self.n;
        if b.len() != n {
            return None;
        }
        // L w = P b.
        let mut x: Vec<f64> = Vec::with_capacity(n);
        for i in 0..n {
            let r = self.row(i);
            let s: f64 = r.iter().zip(&x).map(|(l, w)| l * w).sum();
            x.push(b.get(*self.perm.get(i)?)? - s);
        }
        // U x = w, from the bottom.
        for i in (0..n).rev() {
            let r = self.row(i);
            let s: f64 = r
                .get(i + 1..)?
                .iter()
                .zip(x.get(i + 1..)?)
                .map(|(u, v)| u * v)
                .sum();
            let d = *r.get(i)?;
            let xi = x.get_mut(i)?;
            *xi = (*xi - s) / d;
        }
        x.iter().all(|v| v.is_finite()).then_some(x)
    }

    /// `y` with `Mᵀ y = c` (`Uᵀ Lᵀ P y = c`), or `None` as [`Lu::solve`].
    pub fn solve_t(&self, c: &[f64]) -> Option<Vec<f64>> {
        let n = self.n;
        if c.len() != n {
            return None;
        }
        // Uᵀ w = c: w_i known, it leaves row i of U times w_i.
        let mut w = c.to_vec();
        for i in 0..n {
            let r = self.row(i);
            let wi = *w.get(i)? / *r.get(i)?;
            *w.get_mut(i)? = wi;
            for (e, u) in w.get_mut(i + 1..)?.iter_mut().zip(r.get(i + 1..)?) {
                *e -= u * wi;
            }
        }
        // Lᵀ v = w, from the bottom: v_j known, it leaves row j of L.
        for j in (0..n).rev() {
            let vj = *w.get(j)?;
            let r = self.row(j);
            for (e, l) in w.get_mut(..j)?.iter_mut().zip(r.get(..j)?) {
                *e -= l * vj;
            }
        }
        // y = Pᵀ v.
        let mut y = vec![0.0; n];
        for (k, &i) in self.perm.iter().enumerate() {
            *y.get_mut(i)? = *w.get(k)?;
        }
        y.iter().all(|v| v.is_finite()).then_some(y)
    }
}

/// `M = L Lᵀ` of a symmetric positive definite `n x n` matrix, `L`
/// lower triangular, row-major (the upper part unused).
#[derive(Clone, Debug)]
pub struct Chol {
    n: usize,
    l: Vec<f64>,
}

impl Chol {
    /// Factorises the symmetric row-major `m` (its lower triangle is
    /// read); `None` when a pivot is at most `rel_tol` times the largest
    /// diagonal entry (not positive definite, or too near singular), or
    /// `m` is not `n x n`.
    pub fn new(n: usize, mut m: Vec<f64>, rel_tol: f64) -> Option<Chol> {
        if m.len() != n * n {
            return None;
        }
        let dmax = (0..n).fold(0.0f64, |a, i| {
            a.max(m.get(i * n + i).map_or(0.0, |v| v.abs()))
        });
        let tiny = rel_tol * dmax;
        // Right-looking: column k is finished, then subtracted from the
        // rows below it, each row's update one contiguous slice (a copy of
        // the column makes it so), with no chain of dependent sums.
        let mut col = vec![0.0; n];
        for k in 0..n {
            let v = *m.get(k * n + k)?;
            if v <= tiny || !v.is_finite() {
                return None;
            }
            let d = v.sqrt();
            *m.get_mut(k * n + k)? = d;
            for i in k + 1..n {
                let e = m.get_mut(i * n + k)?;
                *e /= d;
                *col.get_mut(i)? = *e;
            }
            for i in k + 1..n {
                let lik = *col.get(i)?;
                if lik == 0.0 {
                    continue;
                }
                let row = m.get_mut(i * n + k + 1..=i * n + i)?;
                for (e, c) in row.iter_mut().zip(col.get(k + 1..=i)?) {
                    *e -= lik * c;
                }
            }
        }
        Some(Chol { n, l: m })
    }

    /// `B` (row-major, `n` rows of `k`) becomes `L⁻¹ B`: the rows in
    /// order, each a contiguous update by the rows before it, so `k`
    /// right sides cost about one pass over `L` of `k`-long updates.
    pub fn forward_rows(&self, b: &mut [f64], k: usize) -> Option<()> {
        let n = self.n;
        if b.len() != n * k {
            return None;
        }
        for i in 0..n {
            let r = self.row(i);
            let (done, rest) = b.split_at_mut(i * k);
            let bi = rest.get_mut(..k)?;
            for (j, &l) in r.get(..i)?.iter().enumerate() {
                if l != 0.0 {
                    for (e, x) in bi.iter_mut().zip(done.get(j * k..(j + 1) * k)?) {
                        *e -= l * x;
                    }
                }
            }
            let inv = 1.0 / *r.get(i)?;
            bi.iter_mut().for_each(|e| *e *= inv);
        }
        Some(())
    }

    fn row(&self, i: usize) -> &[f64] {
        self.l.get(i * self.n..i * self.n + i + 1).unwrap_or(&[])
    }

    /// `b` becomes `L⁻¹ b`.
    pub fn forward(&self, b: &mut [f64]) -> Option<()> {
        if b.len() != self.n {
            return None;
        }
        for i in 0..self.n {
            let r = self.row(i);
            let (done, rest) = b.split_at_mut(i);
            let s: f64 = r.iter().zip(done.iter()).map(|(l, w)| l * w).sum();
            let bi = rest.first_mut()?;
            *bi = (*bi - s) / *r.get(i)?;
        }
        Some(())
    }

    /// `b` becomes `L⁻ᵀ b`.
    pub fn backward(&self, b: &mut [f64]) -> Option<()> {
        if b.len() != self.n {
            return None;
        }
        for i in (0..self.n).rev() {
            let r = self.row(i);
            let bi = *b.get(i)? / *r.get(i)?;
            *b.get_mut(i)? = bi;
            for (e, l) in b.get_mut(..i)?.iter_mut().zip(r) {
                *e -= l * bi;
            }
        }
        Some(())
    }

    /// `b` becomes `M⁻¹ b`; `None` when it is not finite.
    pub fn solve(&self, b: &mut [f64]) -> Option<()> {
        self.forward(b)?;
        self.backward(b)?;
        b.iter().all(|v| v.is_finite()).then_some(())
    }
}

fn swap_rows(m: &mut [f64], n: usize, a: usize, b: usize) -> Option<()> {
    let (lo, hi) = (a.min(b), a.max(b));
    let (top, bottom) = m.split_at_mut(hi * n);
    top.get_mut(lo * n..(lo + 1) * n)?
        .swap_with_slice(bottom.get_mut(..n)?);
    Some(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn solves_both_ways_with_pivoting() {
        // A matrix that needs a row exchange at the first step.
        let m = vec![0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let lu = Lu::new(3, m.clone()).expect("nonsingular");
        let b = [1.0, 2.0, 3.0];
        let x = lu.solve(&b).expect("x");
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| m[i * 3 + j] * x[j]).sum();
            assert!((r - b[i]).abs() < 1e-14, "row {i}: {r}");
        }
        let y = lu.solve_t(&b).expect("y");
        for j in 0..3 {
            let r: f64 = (0..3).map(|i| m[i * 3 + j] * y[i]).sum();
            assert!((r - b[j]).abs() < 1e-14, "column {j}: {r}");
        }
    }

    #[test]
    fn cholesky_solves_and_refuses_the_indefinite() {
        // M = L Lᵀ with L = [2 0 0; 1 3 0; -1 2 1].
        let m = vec![4.0, 2.0, -2.0, 2.0, 10.0, 5.0, -2.0, 5.0, 6.0];
        let c = Chol::new(3, m.clone(), 1e-14).expect("positive definite");
        let b = [1.0, -2.0, 0.5];
        let mut x = b;
        c.solve(&mut x).expect("x");
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| m[i * 3 + j] * x[j]).sum();
            assert!((r - b[i]).abs() < 1e-14, "row {i}: {r}");
        }
        // L w = b, then Lᵀ v = w, one at a time.
        let mut w = b;
        c.forward(&mut w).unwrap();
        assert!((w[0] - 0.5).abs() < 1e-15 && (w[1] + 2.5 / 3.0).abs() < 1e-15);
        assert!(Chol::new(2, vec![1.0, 2.0, 2.0, 1.0], 1e-14).is_none());
        assert!(Chol::new(2, vec![1.0, 1.0, 1.0, 1.0], 1e-12).is_none());
    }

    #[test]
    fn many_right_sides_at_once_are_each_solved() {
        let m = vec![4.0, 2.0, -2.0, 2.0, 10.0, 5.0, -2.0, 5.0, 6.0];
        let c = Chol::new(3, m, 1e-14).unwrap();
        // B row-major, 3 rows of 2: the columns (1, -2, 0.5) and (0, 3, -1).
        let mut b = vec![1.0, 0.0, -2.0, 3.0, 0.5, -1.0];
        c.forward_rows(&mut b, 2).unwrap();
        for (k, col) in [[1.0, -2.0, 0.5], [0.0, 3.0, -1.0]].iter().enumerate() {
            let mut w = *col;
            c.forward(&mut w).unwrap();
            for i in 0..3 {
                assert!((b[i * 2 + k] - w[i]).abs() < 1e-15, "{i},{k}");
            }
        }
        assert!(c.forward_rows(&mut [0.0; 5], 2).is_none());
    }

    #[test]
    fn a_singular_matrix_is_refused() {
        let m = vec![1.0, 2.0, 2.0, 4.0];
        assert!(Lu::new(2, m).is_none());
        assert!(Lu::new(2, vec![1.0; 3]).is_none());
    }
}
