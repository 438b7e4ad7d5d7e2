//! One equality-constrained solve for a guessed active set: the equality
//! rows and the active `<=` rows held with equality,
//!
//! ```text
//! [ P   A_Rᵀ ] [x]   [-q ]
//! [ A_R  0   ] [y] = [b_R]
//! ```
//!
//! solved in three steps, so that the dense part is small:
//!
//! 1. **Elimination.** Held rows with one or two nonzeros (a tension at 0,
//!    a stress at the stage's max `σ = t`, a couple, a bound on one column)
//!    are substitutions: each expresses one column through another
//!    (`x_j = α + β x_k`) or fixes it. Rows are taken in order and read in
//!    the columns left after the substitutions before them, so a row that
//!    became empty (both coupled muscles on a bound, SWEEP-FLOOR pitfall 4)
//!    is dropped as redundant, and the rows kept are independent.
//! 2. **Condensation.** Of the columns left, those whose Hessian is a
//!    positive diagonal entry alone (a weighted muscle of a QP stage) are
//!    condensed into a Schur complement on the kept rows. What remains
//!    dense is the other columns (joint reactions, an LP's columns) and the
//!    kept rows: for the pelvis about 50 equations instead of 110.
//! 3. **Dense solve.** That system is regularised (`+DELTA` on the primal
//!    diagonal, `-EPS` on the dual one: quasi-definite, so an LP's optimal
//!    face or a dependent row does not make it singular), factorised once,
//!    and refined against the unregularised reduced system. Started from
//!    the previous posture's answer, the regularised step is a projection
//!    of it onto the new posture's held rows, which keeps a degenerate LP on
//!    the vertex or face it was on. An LP at a vertex (as many roots left
//!    as kept rows) skips the KKT matrix: the square kept rows alone give
//!    the answer, their transpose the multipliers, with one LU
//!    ([`super::dense::Lu`]) of half the order. A QP, and an LP at a
//!    degenerate vertex, factorise the KKT matrix by its two definite
//!    blocks (two Cholesky factorisations, [`super::dense::Chol`]); only
//!    an LP's face, or a block too near singular, takes the LU of the
//!    whole matrix.
//!
//! The multipliers of the eliminated rows are read back from the
//! stationarity of their columns, one column with a single unknown
//! multiplier at a time.

use super::dense::{Chol, Lu};
use crate::lower::StageProblem;
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// Primal regularisation (scaled units of the problem).
pub const DELTA: f64 = 1e-9;
/// Dual regularisation.
pub const EPS: f64 = 1e-9;
/// Refinement steps at most.
pub const REFINE: usize = 12;

/// The row-major order of a problem's `A`: it depends on the sparsity
/// pattern alone, so it is kept from posture to posture while the pattern
/// is the same ([`StageProblem::pattern`]).
#[derive(Debug, PartialEq)]
pub struct RowOrder {
    pattern: u64,
    rowptr: Vec<usize>,
    rcol: Vec<usize>,
    /// For each row-major entry, its place in `A`'s CSC values.
    from: Vec<usize>,
}

impl RowOrder {
    fn new(p: &StageProblem) -> Option<RowOrder> {
        let (m, n) = (p.b.len(), p.q.len());
        let mut count = vec![0usize; m + 1];
        for c in 0..n.min(p.a.n) {
            let (s, e) = (*p.a.colptr.get(c)?, *p.a.colptr.get(c + 1)?);
            for k in s..e {
                *count.get_mut(*p.a.rowval.get(k)? + 1)? += 1;
            }
        }
        for i in 0..m {
            let c = *count.get(i)?;
            *count.get_mut(i + 1)? += c;
        }
        let rowptr = count.clone();
        let nnz = *rowptr.get(m)?;
        let (mut rcol, mut from) = (vec![0usize; nnz], vec![0usize; nnz]);
        let mut next = count;
        for c in 0..n.min(p.a.n) {
            let (s, e) = (*p.a.colptr.get(c)?, *p.a.colptr.get(c + 1)?);
            for k in s..e {
                let r = *p.a.rowval.get(k)?;
                let at = next.get_mut(r)?;
                *rcol.get_mut(*at)? = c;
                *from.get_mut(*at)? = k;
                *at += 1;
            }
        }
        Some(RowOrder {
            pattern: p.pattern,
            rowptr,
            rcol,
            from,
        })
    }

    /// Whether this order is `p`'s.
    fn fits(&self, p: &StageProblem) -> bool {
        p.pattern != 0
            && self.pattern == p.pattern
            && self.rowptr.len() == p.b.len() + 1
            && self.from.len() == p.a.nzval.len()
    }
}

/// A stage problem in the form the solves of one posture share: `A` row by
/// row, `P` as its full symmetric entries.
pub struct Prepared<'a> {
    pub p: &'a StageProblem,
    order: std::sync::Arc<RowOrder>,
    rval: Arc<Vec<f64>>,
    /// `(row, col, value)` of `P`, both triangles.
    pent: Arc<Vec<(usize, usize, f64)>>,
}

impl<'a> Prepared<'a> {
    /// `None` when `p`'s matrices are not well formed.
    pub fn new(p: &'a StageProblem) -> Option<Prepared<'a>> {
        Prepared::with(p, None)
    }

    /// [`Prepared::new`] with the row order of an earlier posture, where
    /// it is this problem's.
    pub fn with(
        p: &'a StageProblem,
        order: Option<&std::sync::Arc<RowOrder>>,
    ) -> Option<Prepared<'a>> {
        let n = p.q.len();
        let order = match order.filter(|o| o.fits(p)) {
            Some(o) => o.clone(),
            None => std::sync::Arc::new(RowOrder::new(p)?),
        };
        // `from` is a permutation of `A`'s places (made so, and `fits`
        // checks the count), so every place is there; were one not, its
        // NaN would fail every certificate.
        let nz = &p.a.nzval;
        let rval: Vec<f64> = order
            .from
            .iter()
            .map(|&k| nz.get(k).copied().unwrap_or(f64::NAN))
            .collect();
        let mut pent = Vec::new();
        for c in 0..n.min(p.p.n) {
            let (s, e) = (*p.p.colptr.get(c)?, *p.p.colptr.get(c + 1)?);
            for k in s..e {
                let (r, v) = (*p.p.rowval.get(k)?, *p.p.nzval.get(k)?);
                if r >= n {
                    return None;
                }
                if v != 0.0 {
                    pent.push((r, c, v));
                    if r != c {
                        pent.push((c, r, v));
                    }
                }
            }
        }
        Some(Prepared {
            p,
            order,
            rval: Arc::new(rval),
            pent: Arc::new(pent),
        })
    }

    /// The row order, for the next posture.
    pub fn order(&self) -> std::sync::Arc<RowOrder> {
        self.order.clone()
    }

    /// No Hessian: an LP.
    pub fn is_lp(&self) -> bool {
        self.pent.is_empty()
    }

    /// Row `i`'s entries `(column, value)`.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let s = self.order.rowptr.get(i).copied().unwrap_or(0);
        let e = self.order.rowptr.get(i + 1).copied().unwrap_or(s);
        let cols = self.order.rcol.get(s..e).unwrap_or(&[]);
        let vals = self.rval.get(s..e).unwrap_or(&[]);
        cols.iter().copied().zip(vals.iter().copied())
    }

    /// The value of row `i`'s entry at `place` among its entries.
    fn entry(&self, i: usize, place: usize) -> Option<f64> {
        let s = *self.order.rowptr.get(i)?;
        (place < self.row_len(i))
            .then(|| self.rval.get(s + place).copied())
            .flatten()
    }

    fn row_len(&self, i: usize) -> usize {
        let s = self.order.rowptr.get(i).copied().unwrap_or(0);
        self.order.rowptr.get(i + 1).copied().unwrap_or(s) - s
    }

    /// `A x`.
    pub fn a_times(&self, x: &[f64]) -> Vec<f64> {
        (0..self.p.b.len())
            .map(|i| {
                self.row(i)
                    .map(|(c, v)| v * x.get(c).copied().unwrap_or(0.0))
                    .sum()
            })
            .collect()
    }
}

/// How a column is expressed after the substitutions so far.
#[derive(Clone, Copy, Debug)]
enum Var {
    Root,
    Fixed(f64),
    /// `x = alpha + beta * x_parent`.
    Dep {
        alpha: f64,
        beta: f64,
        parent: usize,
    },
}

/// `x_j = alpha + beta * x_root` (`root` `None`: fixed at `alpha`),
/// shortening the chain on the way (`j` then names its root directly).
fn resolve(vars: &mut [Var], j: usize) -> (f64, f64, Option<usize>) {
    // Composed from `j` inwards: x_j = alpha + beta * x_at.
    let (mut alpha, mut beta) = (0.0, 1.0);
    let mut at = j;
    let mut steps = 0;
    let root = loop {
        match vars.get(at).copied() {
            Some(Var::Root) => break Some(at),
            Some(Var::Fixed(v)) => {
                alpha += beta * v;
                beta = 0.0;
                break None;
            }
            Some(Var::Dep {
                alpha: a,
                beta: b,
                parent,
            }) if steps <= vars.len() => {
                alpha += beta * a;
                beta *= b;
                at = parent;
                steps += 1;
            }
            _ => {
                alpha = 0.0;
                beta = 0.0;
                break None;
            }
        }
    };
    if steps > 1 {
        if let Some(v) = vars.get_mut(j) {
            *v = match root {
                Some(r) => Var::Dep {
                    alpha,
                    beta,
                    parent: r,
                },
                None => Var::Fixed(alpha),
            };
        }
    }
    (alpha, beta, root)
}

/// The answer `(x, z)` for the active set `active` (one flag per `<=`
/// row) from the start `x0`; `None` when the reduced matrix cannot be
/// factorised or the answer is not finite.
pub fn solve_active(pr: &Prepared, active: &[bool], x0: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    factor(pr, active)?.solve(x0)
}

/// The reduced system of one active set, factorised: what
/// [`Factor::solve`] and [`Factor::direction`] share. The part that
/// depends only on `A`, `P` and the active set ([`Reduced`]) is shared, so
/// that the next posture of a sweep whose matrices stay the same (a load
/// swept) solves its first try through this one's factors
/// ([`factor_reusing`]).
pub struct Factor<'a, 'p> {
    pr: &'a Prepared<'p>,
    /// Every column as `alpha + beta * root` for the problem's own `b`.
    sub: Vec<(f64, f64, Option<usize>)>,
    r: Arc<Reduced>,
}

/// The reduced system of one active set in the matrices it was made from:
/// everything of a [`Factor`] but the right side's constants.
pub struct Reduced {
    /// The substitutions in the order made, to redo them for another
    /// right side.
    steps: Vec<Step>,
    /// The root columns, and each column's index among them.
    roots: Vec<usize>,
    pos: Vec<usize>,
    kept: Vec<usize>,
    eliminated: Vec<usize>,
    /// How the eliminated rows' multipliers are read back, in `order`.
    readback: Arc<ReadBack>,
    order: Arc<RowOrder>,
    /// Roots solved densely, and those condensed (with `1 / P_uu`).
    dense: Vec<usize>,
    diag: Vec<usize>,
    inv_d: Vec<f64>,
    /// The condensed roots' columns of the kept rows.
    dcol: DiagCols,
    /// The nonzeros `(row, column, value)` of the reduced Hessian.
    p_nz: Vec<(usize, usize, f64)>,
    /// The reduced problem's kept rows (its Hessian is `p_nz`; the linear
    /// term and right side depend on the data).
    ar: DMatrix<f64>,
    lu: Solver,
    /// Every column's `beta` and root in `alpha + beta * root`.
    shape: Vec<(f64, Option<usize>)>,
}

/// A certified posture's [`Reduced`] system and what it was made from (the
/// row order and `A`'s values in it, `P`'s entries, the active set), for
/// the next posture's first try ([`factor_reusing`]).
pub struct Reusable {
    r: Arc<Reduced>,
    rval: Arc<Vec<f64>>,
    pent: Arc<Vec<(usize, usize, f64)>>,
    active: Vec<bool>,
}

impl Reusable {
    /// Whether this is the reduced system of `active` in `pr`'s matrices.
    fn fits(&self, pr: &Prepared, active: &[bool]) -> bool {
        self.made_from(&pr.order, &pr.rval, &pr.pent, active)
    }

    /// Whether it was made from these matrices (the row order and `A`'s
    /// values in it, `P`'s entries) and active set.
    fn made_from(
        &self,
        order: &Arc<RowOrder>,
        rval: &[f64],
        pent: &[(usize, usize, f64)],
        active: &[bool],
    ) -> bool {
        Arc::ptr_eq(&self.r.order, order)
            && *self.active == *active
            && **self.rval == *rval
            && **self.pent == *pent
    }
}

/// The same system: made from the same matrices and active set.
impl PartialEq for Reusable {
    fn eq(&self, other: &Reusable) -> bool {
        self.made_from(&other.r.order, &other.rval, &other.pent, &other.active)
    }
}

impl std::fmt::Debug for Reusable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reusable")
            .field("roots", &self.r.roots.len())
            .field("kept", &self.r.kept.len())
            .finish_non_exhaustive()
    }
}

impl std::ops::Deref for Factor<'_, '_> {
    type Target = Reduced;

    fn deref(&self) -> &Reduced {
        &self.r
    }
}

/// Sparse columns: column `a`'s `(row, value)` are
/// `entries[start[a]..start[a + 1]]`, by row.
struct DiagCols {
    start: Vec<usize>,
    entries: Vec<(usize, f64)>,
}

impl DiagCols {
    fn col(&self, a: usize) -> &[(usize, f64)] {
        let s = self.start.get(a).copied().unwrap_or(0);
        let e = self.start.get(a + 1).copied().unwrap_or(s);
        self.entries.get(s..e).unwrap_or(&[])
    }
}

/// How the reduced system is solved.
enum Solver {
    /// An LP whose held rows fix as many roots as are left (a vertex):
    /// the square `A_r` itself, `A_r du = ry` and `A_rᵀ dy = ru`, exact.
    Square(Lu),
    /// A QP, or an LP's degenerate vertex: the regularised, condensed KKT
    /// matrix by blocks, see [`Blocks`].
    Blocks(Blocks),
    /// The regularised, condensed KKT matrix (symmetric), where neither
    /// of the above applies.
    Kkt(Lu),
    /// Nothing left to solve.
    Empty,
}

/// The regularised, condensed KKT matrix `[H Bᵀ; B -C]`, `H = P_dd +
/// DELTA` over the dense roots, `B = A_d` and `C = A_D P_D⁻¹ A_Dᵀ + EPS`
/// over the kept rows, by block elimination: `C = L Lᵀ`, `W = L⁻¹ B`, and
/// the Schur complement `H + WᵀW = M Mᵀ`. Both blocks are positive
/// definite (the matrix is quasi-definite), so two Cholesky
/// factorisations of orders `nk` and `nd` replace an LU of order
/// `nd + nk`; it is the same matrix, solved in another order. An LP
/// condenses nothing (`C = EPS I`, `L = √EPS I`): its Schur complement is
/// `DELTA + AᵀA / EPS`, which is definite only where the rows fix every
/// root (a vertex); on a face a pivot fails [`BLOCK_TOL`].
struct Blocks {
    nd: usize,
    nk: usize,
    /// `L`; `None` where nothing is condensed (an LP): `C = EPS I`.
    c: Option<Chol>,
    /// `W` by rows: `nk` rows of `nd`.
    w: Vec<f64>,
    h: Chol,
}

/// `x / √EPS`: `L⁻¹ x` and `L⁻ᵀ x` where `C = EPS I`.
fn over_sqrt_eps(x: &mut [f64]) -> Option<()> {
    x.iter_mut().for_each(|e| *e /= EPS.sqrt());
    Some(())
}

/// Pivots of the blocks below this fraction of their largest diagonal
/// entry send the system to the LU of the whole KKT matrix.
const BLOCK_TOL: f64 = 1e-13;

impl Blocks {
    fn new(
        dense: &[usize],
        inv_d: &[f64],
        p_dd: &[(usize, usize, f64)],
        ar: &DMatrix<f64>,
        dcol: &DiagCols,
        nk: usize,
    ) -> Option<Blocks> {
        let nd = dense.len();
        let c = if inv_d.is_empty() {
            None
        } else {
            let mut c = vec![0.0; nk * nk];
            for t in 0..nk {
                *c.get_mut(t * nk + t)? = EPS;
            }
            // Its lower triangle only, which is what the factorisation
            // reads (a column's entries are in row order, so `t2 <= t1`).
            for (a, &iw) in inv_d.iter().enumerate() {
                let col = dcol.col(a);
                for (k1, &(t1, v1)) in col.iter().enumerate() {
                    for &(t2, v2) in col.get(..=k1)? {
                        *c.get_mut(t1 * nk + t2)? += v1 * v2 * iw;
                    }
                }
            }
            Some(Chol::new(nk, c, BLOCK_TOL)?)
        };
        // W = L⁻¹ B, row-major (nk rows of nd): every right side at once.
        let mut w = Vec::with_capacity(nk * nd);
        for t in 0..nk {
            w.extend(
                dense
                    .iter()
                    .map(|&u| ar.get((t, u)).copied().unwrap_or(0.0)),
            );
        }
        match &c {
            Some(c) => c.forward_rows(&mut w, nd)?,
            None => over_sqrt_eps(&mut w)?,
        }
        // H = P_dd + WᵀW + DELTA, its lower triangle as a sum of the
        // rows' outer products (contiguous updates, no chain of sums).
        let mut h = vec![0.0; nd * nd];
        for wt in w.chunks_exact(nd.max(1)) {
            for (a, &wa) in wt.iter().enumerate() {
                if wa == 0.0 {
                    continue;
                }
                let row = h.get_mut(a * nd..=a * nd + a)?;
                for (e, wb) in row.iter_mut().zip(wt) {
                    *e += wa * wb;
                }
            }
        }
        for &(a, b, v) in p_dd.iter().filter(|e| e.1 <= e.0) {
            *h.get_mut(a * nd + b)? += v;
        }
        for a in 0..nd {
            *h.get_mut(a * nd + a)? += DELTA;
        }
        let h = Chol::new(nd, h, BLOCK_TOL)?;
        Some(Blocks { nd, nk, c, w, h })
    }

    /// `L⁻¹ x`.
    fn forward(&self, x: &mut [f64]) -> Option<()> {
        match &self.c {
            Some(c) => c.forward(x),
            None => over_sqrt_eps(x),
        }
    }

    /// `L⁻ᵀ x`.
    fn backward(&self, x: &mut [f64]) -> Option<()> {
        match &self.c {
            Some(c) => c.backward(x),
            None => over_sqrt_eps(x),
        }
    }

    /// `[du_d; dy]` for `[r1; r2]`.
    fn solve(&self, r1: &[f64], r2: &[f64]) -> Option<Vec<f64>> {
        let (nd, nk) = (self.nd, self.nk);
        // t = L⁻¹ r2, then (H + WᵀW) a = r1 + Wᵀ t.
        let mut t = r2.get(..nk)?.to_vec();
        self.forward(&mut t)?;
        let mut a: Vec<f64> = r1.get(..nd)?.to_vec();
        for (wt, &tt) in self.w.chunks_exact(nd.max(1)).zip(&t) {
            for (e, x) in a.iter_mut().zip(wt) {
                *e += x * tt;
            }
        }
        self.h.solve(&mut a)?;
        // b = L⁻ᵀ (W a - t).
        let mut b: Vec<f64> = t.iter().map(|v| -v).collect();
        for (e, wt) in b.iter_mut().zip(self.w.chunks_exact(nd.max(1))) {
            *e += wt.iter().zip(&a).map(|(x, y)| x * y).sum::<f64>();
        }
        self.backward(&mut b)?;
        a.extend(b);
        a.iter().all(|v| v.is_finite()).then_some(a)
    }
}

/// One substitution: held row `row` fixes root `k` (`l` `None`) or
/// expresses it through root `l`, `g_k x_k + g_l x_l = b_row - c0`.
#[derive(Clone, Copy, Debug)]
struct Step {
    row: usize,
    k: usize,
    gk: f64,
    l: Option<(usize, f64)>,
}

/// Eliminates, condenses and factorises the system of `active`.
pub fn factor<'a, 'p>(pr: &'a Prepared<'p>, active: &[bool]) -> Option<Factor<'a, 'p>> {
    reduce(pr, active, true)
}

/// The substitutions and the reduced rows of `active`, and their
/// factorisation where `lu` (without it, [`Factor::face_directions`]
/// works and the solves refuse).
pub fn reduce<'a, 'p>(pr: &'a Prepared<'p>, active: &[bool], lu: bool) -> Option<Factor<'a, 'p>> {
    reduce_from(pr, active, lu, None)
}

/// [`reduce`], with the pieces that depend on the patterns alone taken
/// from `hint` (an earlier posture's system) where they are the same.
fn reduce_from<'a, 'p>(
    pr: &'a Prepared<'p>,
    active: &[bool],
    lu: bool,
    hint: Option<&Reduced>,
) -> Option<Factor<'a, 'p>> {
    let n = pr.p.q.len();
    // 1. Substitutions from the short held rows.
    let Substituted {
        mut vars,
        eliminated,
        kept,
        steps,
    } = substitute(pr, active)?;
    // Every column as alpha + beta * root.
    let sub: Vec<(f64, f64, Option<usize>)> = (0..n).map(|j| resolve(&mut vars, j)).collect();
    let roots: Vec<usize> = (0..n)
        .filter(|j| matches!(vars.get(*j), Some(Var::Root)))
        .collect();
    let mut pos = vec![usize::MAX; n];
    for (k, j) in roots.iter().enumerate() {
        *pos.get_mut(*j)? = k;
    }
    // The reduced problem in the roots u (x = alpha + T u): its Hessian
    // and kept rows (the linear term and right side depend on the data,
    // see [`Factor::solve_data`]).
    let tcol = |j: usize| -> Option<(usize, f64)> {
        let (_, be, r) = *sub.get(j)?;
        let r = r?;
        Some((*pos.get(r)?, be))
    };
    // The last posture's read-back where it reads the same rows.
    let readback =
        match hint.filter(|h| Arc::ptr_eq(&h.order, &pr.order) && h.eliminated == eliminated) {
            Some(h) => h.readback.clone(),
            None => Arc::new(ReadBack::new(pr, &eliminated)?),
        };
    let p_sum = reduced_hessian(pr, &tcol);
    let ar = kept_rows(pr, &kept, roots.len(), &tcol);
    // 2. Roots whose Hessian is a positive diagonal alone are condensed.
    let Condensed {
        p_nz,
        dense,
        diag,
        inv_d,
        p_dd,
    } = condense(p_sum, roots.len());
    let dcol = diag_cols(&diag, &ar);
    // 3. The dense system, factorised.
    let lu = if dense.len() + kept.len() == 0 || !lu {
        Solver::Empty
    } else {
        factorise(pr.is_lp(), &dense, &diag, &inv_d, &p_dd, &ar, &dcol)?
    };
    Some(Factor {
        r: Arc::new(Reduced {
            steps,
            roots,
            pos,
            kept,
            eliminated,
            readback,
            order: pr.order.clone(),
            dense,
            diag,
            inv_d,
            dcol,
            p_nz,
            ar,
            lu,
            shape: sub.iter().map(|&(_, be, root)| (be, root)).collect(),
        }),
        pr,
        sub,
    })
}

/// [`factor`], through `earlier`'s factors where it is the reduced system
/// of the same active set in the same matrices (only the right side's
/// constants are made again).
pub fn factor_reusing<'a, 'p>(
    pr: &'a Prepared<'p>,
    active: &[bool],
    earlier: Option<&Reusable>,
) -> Option<Factor<'a, 'p>> {
    let Some(r) = earlier.filter(|e| e.fits(pr, active)).map(|e| &e.r) else {
        return reduce_from(pr, active, true, earlier.map(|e| &*e.r));
    };
    let alpha = alphas(&r.steps, pr, &pr.p.b)?;
    let sub = alpha
        .into_iter()
        .zip(&r.shape)
        .map(|(al, &(be, root))| (al, be, root))
        .collect();
    Some(Factor {
        pr,
        sub,
        r: r.clone(),
    })
}

/// The held rows sorted, and the substitutions of the short ones.
struct Substituted {
    vars: Vec<Var>,
    /// Held rows substituted (or fixing a column), in the order made.
    eliminated: Vec<usize>,
    /// Held rows left for the dense system.
    kept: Vec<usize>,
    steps: Vec<Step>,
}

/// The held rows of `active` with one or two nonzeros as substitutions,
/// singletons first, each read in the columns left after the ones before
/// it: one live term fixes its column, two express the column with the
/// larger coefficient through the other, none is a redundant row
/// (dropped), more is a kept row.
fn substitute(pr: &Prepared, active: &[bool]) -> Option<Substituted> {
    let p = pr.p;
    let (m, n) = (p.b.len(), p.q.len());
    let held = |i: usize| i < p.n_zero || active.get(i - p.n_zero).copied().unwrap_or(false);
    let mut vars = vec![Var::Root; n];
    let mut eliminated: Vec<usize> = Vec::new();
    let mut kept: Vec<usize> = Vec::new();
    let mut short: Vec<usize> = Vec::new();
    for i in (0..m).filter(|i| held(*i)) {
        match pr.row_len(i) {
            0 | 1 => eliminated.push(i),
            2 => short.push(i),
            _ => kept.push(i),
        }
    }
    // Singleton rows: fix their column (a second row on a fixed column is
    // redundant or contradicts it; either way it is not eliminated again).
    let singles = std::mem::take(&mut eliminated);
    let mut steps: Vec<Step> = Vec::new();
    for i in singles.into_iter().chain(short) {
        let mut c0 = 0.0;
        let mut terms: [(usize, f64); 2] = [(usize::MAX, 0.0); 2];
        let mut nt = 0;
        let mut amax = 0.0f64;
        for (c, v) in pr.row(i) {
            amax = amax.max(v.abs());
            let (al, be, r) = resolve(&mut vars, c);
            c0 += v * al;
            if let Some(r) = r {
                let coef = v * be;
                match terms.iter_mut().take(nt).find(|t| t.0 == r) {
                    Some(t) => t.1 += coef,
                    None => {
                        if let Some(t) = terms.get_mut(nt) {
                            *t = (r, coef);
                            nt += 1;
                        }
                    }
                }
            }
        }
        let tiny = 1e-12 * amax;
        let mut live = [(usize::MAX, 0.0); 2];
        let mut nl = 0;
        for t in terms.iter().take(nt).filter(|t| t.1.abs() > tiny) {
            if let Some(l) = live.get_mut(nl) {
                *l = *t;
                nl += 1;
            }
        }
        let rhs = p.b.get(i)? - c0;
        match live.get(..nl).unwrap_or(&[]) {
            [] => {}
            [(k, g)] => {
                *vars.get_mut(*k)? = Var::Fixed(rhs / g);
                eliminated.push(i);
                steps.push(Step {
                    row: i,
                    k: *k,
                    gk: *g,
                    l: None,
                });
            }
            [(k, gk), (l, gl)] => {
                // Express the column with the larger coefficient through
                // the other.
                let ((k, gk), (l, gl)) = if gk.abs() >= gl.abs() {
                    ((*k, *gk), (*l, *gl))
                } else {
                    ((*l, *gl), (*k, *gk))
                };
                *vars.get_mut(k)? = Var::Dep {
                    alpha: rhs / gk,
                    beta: -gl / gk,
                    parent: l,
                };
                eliminated.push(i);
                steps.push(Step {
                    row: i,
                    k,
                    gk,
                    l: Some((l, gl)),
                });
            }
            _ => kept.push(i),
        }
    }
    Some(Substituted {
        vars,
        eliminated,
        kept,
        steps,
    })
}

/// The reduced Hessian's nonzeros in the roots (`tcol`: a column's root
/// and its factor), by row then column, an entry met twice summed in the
/// order met. (An LP has no Hessian: its reduced one is empty.)
fn reduced_hessian(
    pr: &Prepared,
    tcol: &dyn Fn(usize) -> Option<(usize, f64)>,
) -> Vec<(usize, usize, f64)> {
    let mut p_all: Vec<(usize, usize, f64)> = Vec::with_capacity(pr.pent.len());
    for &(r, c, v) in pr.pent.iter() {
        if let (Some((ur, br)), Some((uc, bc))) = (tcol(r), tcol(c)) {
            p_all.push((ur, uc, br * bc * v));
        }
    }
    p_all.sort_by_key(|e| (e.0, e.1));
    let mut p_sum: Vec<(usize, usize, f64)> = Vec::with_capacity(p_all.len());
    for (r, c, v) in p_all {
        match p_sum.last_mut() {
            Some(l) if l.0 == r && l.1 == c => l.2 += v,
            _ => p_sum.push((r, c, v)),
        }
    }
    p_sum
}

/// The kept rows in the `nr` roots.
fn kept_rows(
    pr: &Prepared,
    kept: &[usize],
    nr: usize,
    tcol: &dyn Fn(usize) -> Option<(usize, f64)>,
) -> DMatrix<f64> {
    let mut ar = DMatrix::<f64>::zeros(kept.len(), nr);
    for (t, &i) in kept.iter().enumerate() {
        for (c, v) in pr.row(i) {
            if let Some((u, b)) = tcol(c) {
                add(&mut ar, t, u, v * b);
            }
        }
    }
    ar
}

/// The roots split into condensed and dense ones.
struct Condensed {
    /// The reduced Hessian's nonzeros.
    p_nz: Vec<(usize, usize, f64)>,
    dense: Vec<usize>,
    diag: Vec<usize>,
    /// `1 / P_uu` of the condensed roots.
    inv_d: Vec<f64>,
    /// The Hessian's entries among the dense roots, in their own indices.
    p_dd: Vec<(usize, usize, f64)>,
}

/// Roots whose Hessian is a positive diagonal entry alone (only the
/// entries written can be nonzero) are condensed; the others stay dense.
fn condense(p_sum: Vec<(usize, usize, f64)>, nr: usize) -> Condensed {
    let pmax = p_sum.iter().fold(0.0f64, |a, e| a.max(e.2.abs()));
    let mut off_diag = vec![false; nr];
    let mut pdiag = vec![0.0; nr];
    for &(r, c, v) in &p_sum {
        if r == c {
            if let Some(d) = pdiag.get_mut(r) {
                *d = v;
            }
        } else if v != 0.0 {
            if let Some(o) = off_diag.get_mut(r) {
                *o = true;
            }
        }
    }
    let cond: Vec<bool> = (0..nr)
        .map(|u| {
            pdiag.get(u).copied().unwrap_or(0.0) > 1e-8 * pmax.max(1e-300)
                && !off_diag.get(u).copied().unwrap_or(true)
        })
        .collect();
    let p_nz: Vec<(usize, usize, f64)> = p_sum.into_iter().filter(|e| e.2 != 0.0).collect();
    let dense: Vec<usize> = (0..nr)
        .filter(|u| !cond.get(*u).copied().unwrap_or(false))
        .collect();
    let diag: Vec<usize> = (0..nr)
        .filter(|u| cond.get(*u).copied().unwrap_or(false))
        .collect();
    let inv_d: Vec<f64> = diag
        .iter()
        .map(|&u| 1.0 / pdiag.get(u).copied().unwrap_or(1.0))
        .collect();
    // The Hessian's entries among the dense roots, in their own indices.
    let mut in_dense = vec![usize::MAX; nr];
    for (a, &u) in dense.iter().enumerate() {
        if let Some(e) = in_dense.get_mut(u) {
            *e = a;
        }
    }
    let p_dd: Vec<(usize, usize, f64)> = p_nz
        .iter()
        .filter_map(|&(r, c, v)| {
            let (a, b) = (*in_dense.get(r)?, *in_dense.get(c)?);
            (a != usize::MAX && b != usize::MAX).then_some((a, b, v))
        })
        .collect();
    Condensed {
        p_nz,
        dense,
        diag,
        inv_d,
        p_dd,
    }
}

/// The condensed roots' columns of the kept rows `ar`, their nonzeros only.
fn diag_cols(diag: &[usize], ar: &DMatrix<f64>) -> DiagCols {
    let nk = ar.nrows();
    let mut dcols = Vec::new();
    let mut dcol_start = Vec::with_capacity(diag.len() + 1);
    dcol_start.push(0);
    for &u in diag {
        dcols.extend((0..nk).filter_map(|t| {
            let v = ar.get((t, u)).copied().unwrap_or(0.0);
            (v != 0.0).then_some((t, v))
        }));
        dcol_start.push(dcols.len());
    }
    DiagCols {
        start: dcol_start,
        entries: dcols,
    }
}
/// The reduced system's factorisation: an LP's nondegenerate vertex by its
/// square rows; a QP, and an LP's degenerate vertex (more kept rows than
/// roots), by [`Blocks`]; anything else (a face of an LP, or a block that
/// is not definite enough) by the LU of the KKT matrix.
///
/// At a degenerate vertex the multipliers are not unique, and how they are
/// chosen decides the certificate. Through the Gram matrix of the rows
/// without regularisation (`du = G⁻¹Aᵀry`, `dy = A G⁻¹ru`), 9 of the 1,001
/// hip postures and 11 of the 81 axial ones fell back: the rows of the new
/// posture's vertex no longer meet in one point, and the regularised
/// matrix carries that into the multipliers (`dy = (A du - ry) / EPS`).
/// The blocks keep the regularisation: 0 and 2 fell back, as with the LU
/// of the whole matrix (measured).
fn factorise(
    lp: bool,
    dense: &[usize],
    diag: &[usize],
    inv_d: &[f64],
    p_dd: &[(usize, usize, f64)],
    ar: &DMatrix<f64>,
    dcol: &DiagCols,
) -> Option<Solver> {
    let (nd, nk) = (dense.len(), ar.nrows());
    // An LP has no Hessian, so no condensed roots: `ar` is `A_d`.
    if lp && diag.is_empty() && nd == nk {
        if let Some(lu) = Lu::new(nk, ar.transpose().as_slice().to_vec()) {
            return Some(Solver::Square(lu));
        }
    }
    if !lp || nd < nk {
        if let Some(b) = Blocks::new(dense, inv_d, p_dd, ar, dcol, nk) {
            return Some(Solver::Blocks(b));
        }
    }
    Lu::new(nd + nk, kkt_matrix(dense, diag, inv_d, p_dd, ar, nk)).map(Solver::Kkt)
}

/// The regularised, condensed KKT matrix of the reduced system, row by
/// row (it is symmetric): `[P_dd + DELTA, A_dᵀ; A_d, -A_D P_D⁻¹ A_Dᵀ - EPS]`
/// over the dense roots `d` and the kept rows, the condensed roots `D`
/// folded into the rows' block.
fn kkt_matrix(
    dense: &[usize],
    diag: &[usize],
    inv_d: &[f64],
    p_dd: &[(usize, usize, f64)],
    ar: &DMatrix<f64>,
    nk: usize,
) -> Vec<f64> {
    let nd = dense.len();
    let dim = nd + nk;
    let mut k = DMatrix::<f64>::zeros(dim, dim);
    for &(a, b, v) in p_dd {
        add(&mut k, a, b, v);
    }
    for (a, &u) in dense.iter().enumerate() {
        add(&mut k, a, a, DELTA);
        for t in 0..nk {
            let v = ar.get((t, u)).copied().unwrap_or(0.0);
            add(&mut k, nd + t, a, v);
            add(&mut k, a, nd + t, v);
        }
    }
    let mut col = Vec::with_capacity(nk);
    for (&u, &w) in diag.iter().zip(inv_d) {
        col.clear();
        col.extend((0..nk).filter_map(|t| {
            let v = ar.get((t, u)).copied().unwrap_or(0.0);
            (v != 0.0).then_some((t, v))
        }));
        for &(t1, v1) in &col {
            for &(t2, v2) in &col {
                add(&mut k, nd + t1, nd + t2, -v1 * v2 * w);
            }
        }
    }
    for t in 0..nk {
        add(&mut k, nd + t, nd + t, -EPS);
    }
    // Symmetric: its column-major storage is its row-major one.
    k.as_slice().to_vec()
}

impl<'p> Factor<'_, 'p> {
    pub fn prepared(&self) -> &Prepared<'p> {
        self.pr
    }

    /// `[P_r A_rᵀ; A_r 0] [du; dy] = [ru; ry]` through the condensed,
    /// regularised factorisation.
    fn step(&self, ru: &[f64], ry: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let (nd, nk) = (self.dense.len(), self.kept.len());
        let mut rhs = DVector::<f64>::zeros(nd + nk);
        for (a, &w) in self.dense.iter().enumerate() {
            *rhs.get_mut(a)? = *ru.get(w)?;
        }
        for t in 0..nk {
            *rhs.get_mut(nd + t)? = *ry.get(t)?;
        }
        for (a, (&w, &iw)) in self.diag.iter().zip(&self.inv_d).enumerate() {
            let rw = *ru.get(w)?;
            for &(t, v) in self.dcol.col(a) {
                *rhs.get_mut(nd + t)? -= v * iw * rw;
            }
        }
        let d: Vec<f64> = match &self.lu {
            Solver::Empty => Vec::new(),
            Solver::Kkt(lu) => lu.solve(rhs.as_slice())?,
            Solver::Blocks(b) => {
                let (r1, r2) = rhs.as_slice().split_at(nd);
                b.solve(r1, r2)?
            }
            Solver::Square(lu) => {
                // No Hessian and no condensed roots: du from the rows,
                // dy from the columns.
                let (ru_d, ry_d) = rhs.as_slice().split_at(nd);
                let mut d = lu.solve(ry_d)?;
                d.extend(lu.solve_t(ru_d)?);
                d
            }
        };
        let mut du = vec![0.0; self.roots.len()];
        for (a, &w) in self.dense.iter().enumerate() {
            *du.get_mut(w)? = *d.get(a)?;
        }
        let dy: Vec<f64> = (0..nk)
            .map(|t| d.get(nd + t).copied().unwrap_or(0.0))
            .collect();
        for (a, (&w, &iw)) in self.diag.iter().zip(&self.inv_d).enumerate() {
            let mut v = *ru.get(w)?;
            for &(t, c) in self.dcol.col(a) {
                v -= c * dy.get(t)?;
            }
            *du.get_mut(w)? = iw * v;
        }
        Some((du, dy))
    }

    /// Whether this is `earlier`'s system, its factors reused.
    pub fn reuses(&self, earlier: &Reusable) -> bool {
        Arc::ptr_eq(&self.r, &earlier.r)
    }

    /// Whether this system reads its eliminated rows' multipliers back in
    /// the order `earlier` found (the same rows eliminated in the same
    /// row order, whatever the matrices' values).
    pub fn reads_back_as(&self, earlier: &Reusable) -> bool {
        Arc::ptr_eq(&self.r.readback, &earlier.r.readback)
    }

    /// This system's factors, the system of `active`, for the next
    /// posture ([`factor_reusing`]).
    pub fn reusable(&self, active: &[bool]) -> Reusable {
        Reusable {
            r: self.r.clone(),
            rval: self.pr.rval.clone(),
            pent: self.pr.pent.clone(),
            active: active.to_vec(),
        }
    }

    /// The answer `(x, z)` from the start `x0`, refined against the
    /// unregularised reduced system.
    pub fn solve(&self, x0: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        self.solve_from(x0, &[])
    }

    /// [`Factor::solve`] from the multipliers `z0` as well (every row's,
    /// as [`Factor::solve`] returns them; empty: from 0).
    pub fn solve_from(&self, x0: &[f64], z0: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        self.refine(&self.pr.p.q, &self.pr.p.b, x0, z0)
    }

    /// The answer of the held rows' system with the data `q` and `b` in
    /// place of the problem's (same matrices): `Px + q + Aᵀz = 0` and
    /// `A_W x = b_W`, from the start `x0`.
    pub fn solve_data(&self, q: &[f64], b: &[f64], x0: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        self.refine(q, b, x0, &[])
    }

    fn refine(&self, q: &[f64], b: &[f64], x0: &[f64], z0: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let nr = self.roots.len();
        let alpha = if std::ptr::eq(b, self.pr.p.b.as_slice()) {
            self.sub.iter().map(|s| s.0).collect()
        } else {
            alphas(&self.steps, self.pr, b)?
        };
        let mut pa = vec![0.0; q.len()];
        for &(r, c, v) in self.pr.pent.iter() {
            *pa.get_mut(r)? += v * alpha.get(c)?;
        }
        let mut qr = vec![0.0; nr];
        for (j, &(_, be, root)) in self.sub.iter().enumerate() {
            if let Some(k) = root.and_then(|rt| self.pos.get(rt)) {
                *qr.get_mut(*k)? += be * (q.get(j)? + pa.get(j)?);
            }
        }
        let br: Vec<f64> = self
            .kept
            .iter()
            .map(|&i| {
                let ax: f64 = self
                    .pr
                    .row(i)
                    .map(|(c, v)| v * alpha.get(c).copied().unwrap_or(0.0))
                    .sum();
                b.get(i).copied().unwrap_or(0.0) - ax
            })
            .collect();
        let mut u: Vec<f64> = self
            .roots
            .iter()
            .map(|&j| x0.get(j).copied().unwrap_or(0.0))
            .collect();
        let mut y: Vec<f64> = self
            .kept
            .iter()
            .map(|&i| z0.get(i).copied().unwrap_or(0.0))
            .collect();
        let qr = DVector::from_vec(qr);
        let br = DVector::from_vec(br);
        let lp = self.pr.is_lp();
        let nk = self.kept.len();
        // The residuals and their products, made once for every step.
        let (mut uv, mut yv) = (DVector::<f64>::zeros(nr), DVector::<f64>::zeros(nk));
        let (mut ru, mut ry) = (DVector::<f64>::zeros(nr), DVector::<f64>::zeros(nk));
        let (mut aty, mut au) = (DVector::<f64>::zeros(nr), DVector::<f64>::zeros(nk));
        let mut pu = vec![0.0; if lp { 0 } else { nr }];
        // `ru = -qr - P_r u - A_rᵀ y` and `ry = br - A_r u`, and the
        // largest of them.
        let mut residual = |u: &[f64], y: &[f64], ru: &mut DVector<f64>, ry: &mut DVector<f64>| {
            uv.copy_from_slice(u);
            yv.copy_from_slice(y);
            ru.copy_from(&qr);
            ru.neg_mut();
            if !lp {
                pu.iter_mut().for_each(|e| *e = 0.0);
                for &(r, c, v) in &self.p_nz {
                    if let (Some(e), Some(uc)) = (pu.get_mut(r), u.get(c)) {
                        *e += v * uc;
                    }
                }
                for (e, p) in ru.iter_mut().zip(&pu) {
                    *e -= p;
                }
            }
            self.ar.tr_mul_to(&yv, &mut aty);
            *ru -= &aty;
            self.ar.mul_to(&uv, &mut au);
            ry.copy_from(&br);
            *ry -= &au;
            ru.iter()
                .chain(ry.iter())
                .fold(0.0f64, |a, v| a.max(v.abs()))
        };
        let mut prev = f64::INFINITY;
        for _ in 0..REFINE {
            let big = residual(&u, &y, &mut ru, &mut ry);
            if !big.is_finite() {
                return None;
            }
            if big <= 1e-15 || big >= prev {
                break;
            }
            prev = big;
            let (du, dy) = self.step(ru.as_slice(), ry.as_slice())?;
            for (a, d) in u.iter_mut().zip(&du) {
                *a += d;
            }
            for (a, d) in y.iter_mut().zip(&dy) {
                *a += d;
            }
        }
        let x: Vec<f64> = self
            .sub
            .iter()
            .zip(&alpha)
            .map(|(&(_, be, r), al)| {
                al + be
                    * r.and_then(|r| self.pos.get(r))
                        .and_then(|k| u.get(*k))
                        .copied()
                        .unwrap_or(0.0)
            })
            .collect();
        let z = multipliers(self.pr, q, &x, &self.kept, &y, &self.readback)?;
        (x.iter().chain(&z).all(|v| v.is_finite())).then_some((x, z))
    }

    /// Directions of the held rows' null space, in the problem's columns:
    /// one per root column that the rows leave free (a reduced row
    /// echelon form of the held rows on the roots, pivots by the largest
    /// entry), that column moving by one and the pivot columns with it,
    /// made as they are taken. None at a vertex, where the held rows fix
    /// every root.
    pub fn face_directions(&self) -> impl Iterator<Item = Vec<f64>> + '_ {
        let (nk, nr) = (self.kept.len(), self.roots.len());
        let mut m: Vec<Vec<f64>> = (0..nk)
            .map(|t| {
                (0..nr)
                    .map(|u| self.ar.get((t, u)).copied().unwrap_or(0.0))
                    .collect()
            })
            .collect();
        let scale = self.ar.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let tol = 1e-10 * scale;
        let mut pivots: Vec<(usize, usize)> = Vec::new();
        for c in 0..nr {
            let r = pivots.len();
            if r == nk {
                break;
            }
            let best = (r..nk)
                .map(|i| {
                    (
                        i,
                        m.get(i).and_then(|row| row.get(c)).map_or(0.0, |v| v.abs()),
                    )
                })
                .fold((r, 0.0f64), |a, b| if b.1 > a.1 { b } else { a });
            if best.1 <= tol {
                continue;
            }
            m.swap(r, best.0);
            let Some(pivot_row) = m.get_mut(r) else {
                break;
            };
            let pv = pivot_row.get(c).copied().unwrap_or(1.0);
            for v in pivot_row.iter_mut() {
                *v /= pv;
            }
            let pivot_row = pivot_row.clone();
            for (i, row) in m.iter_mut().enumerate() {
                if i == r {
                    continue;
                }
                let l = row.get(c).copied().unwrap_or(0.0);
                if l != 0.0 {
                    for (e, pv) in row.iter_mut().zip(&pivot_row) {
                        *e -= l * pv;
                    }
                }
            }
            pivots.push((r, c));
        }
        let is_pivot: Vec<bool> = {
            let mut v = vec![false; nr];
            for &(_, c) in &pivots {
                if let Some(e) = v.get_mut(c) {
                    *e = true;
                }
            }
            v
        };
        // Made one at a time: the walk mostly takes the first.
        (0..nr)
            .filter(move |j| !is_pivot.get(*j).copied().unwrap_or(true))
            .map(move |j| {
                let mut du = vec![0.0; nr];
                if let Some(e) = du.get_mut(j) {
                    *e = 1.0;
                }
                for &(r, c) in &pivots {
                    let v = m.get(r).and_then(|row| row.get(j)).copied().unwrap_or(0.0);
                    if let Some(e) = du.get_mut(c) {
                        *e = -v;
                    }
                }
                self.sub
                    .iter()
                    .map(|&(_, be, root)| {
                        root.and_then(|rt| self.pos.get(rt))
                            .and_then(|k| du.get(*k))
                            .map_or(0.0, |d| be * d)
                    })
                    .collect()
            })
    }

    /// How the answer moves as the held `<=` row `i` is let go by one
    /// unit (`a_iᵀdx = -1`, the other held rows kept): `(dx, dz)`, the
    /// step of a primal active-set method (on an LP's vertex, an edge of
    /// the primal simplex).
    pub fn release(&self, i: usize) -> Option<(Vec<f64>, Vec<f64>)> {
        let p = self.pr.p;
        let mut b = vec![0.0; p.b.len()];
        *b.get_mut(i)? = -1.0;
        let q = vec![0.0; p.q.len()];
        self.solve_data(&q, &b, &q)
    }

    /// How the answer moves per unit of a multiplier on the row `r`, not
    /// held: `(dx, dz)` with `P dx + A_Wᵀ dz + a_r = 0` and `A_W dx = 0`
    /// (the step of a dual active-set method, Goldfarb and Idnani 1983; on
    /// an LP's vertex `dx` = 0 and `dz` is the dual simplex's column).
    pub fn direction(&self, r: usize) -> Option<(Vec<f64>, Vec<f64>)> {
        let p = self.pr.p;
        let mut ar_full = vec![0.0; p.q.len()];
        for (c, v) in self.pr.row(r) {
            *ar_full.get_mut(c)? += v;
        }
        let zero_b = vec![0.0; p.b.len()];
        let zero_x = vec![0.0; p.q.len()];
        self.solve_data(&ar_full, &zero_b, &zero_x)
    }
}

/// The substitutions' constants for the right side `b`: the substitutions
/// `steps`, redone in order.
fn alphas(steps: &[Step], pr: &Prepared, b: &[f64]) -> Option<Vec<f64>> {
    let n = pr.p.q.len();
    let mut vars = vec![Var::Root; n];
    for st in steps {
        let mut c0 = 0.0;
        for (c, v) in pr.row(st.row) {
            c0 += v * resolve(&mut vars, c).0;
        }
        let rhs = b.get(st.row)? - c0;
        *vars.get_mut(st.k)? = match st.l {
            None => Var::Fixed(rhs / st.gk),
            Some((l, gl)) => Var::Dep {
                alpha: rhs / st.gk,
                beta: -gl / st.gk,
                parent: l,
            },
        };
    }
    Some((0..n).map(|j| resolve(&mut vars, j).0).collect())
}

/// How the eliminated rows' multipliers are read back from the
/// stationarity `Px + q + Aᵀz = 0` of their columns: the order in which
/// a column with a single unknown multiplier resolves one row at a time.
/// It depends on the rows' patterns only (the row order and which rows are
/// eliminated), so the next posture's system, where those are the same,
/// reads back in the same order without finding it again.
struct ReadBack {
    /// `(row, column, the column's place among the row's entries)`, in
    /// the order solved.
    order: Vec<(usize, usize, usize)>,
    /// A cycle of short rows (a couple and two stresses at the max, with
    /// unequal scales): solved together by least squares, over the columns
    /// they leave unknown.
    rest: Vec<usize>,
    cols: Vec<usize>,
}

impl ReadBack {
    fn new(pr: &Prepared, eliminated: &[usize]) -> Option<ReadBack> {
        let (m, n) = (pr.p.b.len(), pr.p.q.len());
        // Column -> eliminated rows on it (unknown count and their ids).
        let mut unknown = vec![0usize; n];
        for &i in eliminated {
            for (c, _) in pr.row(i) {
                *unknown.get_mut(c)? += 1;
            }
        }
        // The rows on each column, flat: column c's are start[c]..start[c + 1].
        let mut start = vec![0usize; n + 1];
        for (c, u) in unknown.iter().enumerate() {
            *start.get_mut(c + 1)? = start.get(c)? + u;
        }
        let mut rows_on = vec![0usize; *start.get(n)?];
        let mut next = start.clone();
        for &i in eliminated {
            for (c, _) in pr.row(i) {
                let at = next.get_mut(c)?;
                *rows_on.get_mut(*at)? = i;
                *at += 1;
            }
        }
        let on_col = |c: usize| {
            rows_on
                .get(start.get(c).copied().unwrap_or(0)..start.get(c + 1).copied().unwrap_or(0))
                .unwrap_or(&[])
        };
        let mut solved = vec![false; m];
        let mut queue: Vec<usize> = (0..n).filter(|c| unknown.get(*c) == Some(&1)).collect();
        let mut order = Vec::with_capacity(eliminated.len());
        while let Some(c) = queue.pop() {
            if unknown.get(c) != Some(&1) {
                continue;
            }
            let Some(&i) = on_col(c)
                .iter()
                .find(|i| !solved.get(**i).copied().unwrap_or(true))
            else {
                continue;
            };
            order.push((i, c, pr.row(i).position(|(cc, _)| cc == c)?));
            *solved.get_mut(i)? = true;
            for (cc, _) in pr.row(i) {
                let u = unknown.get_mut(cc)?;
                *u -= 1;
                if *u == 1 {
                    queue.push(cc);
                }
            }
        }
        let rest: Vec<usize> = eliminated
            .iter()
            .copied()
            .filter(|i| !solved.get(*i).copied().unwrap_or(true))
            .collect();
        let cols: Vec<usize> = if rest.is_empty() {
            Vec::new()
        } else {
            (0..n)
                .filter(|c| unknown.get(*c).is_some_and(|u| *u > 0))
                .collect()
        };
        Some(ReadBack { order, rest, cols })
    }
}

/// Every row's multiplier: the kept rows' `y`, and the eliminated rows'
/// from the stationarity `Px + q + Aᵀz = 0` of their columns, one column
/// with a single unknown multiplier at a time, in the order of `rb`.
fn multipliers(
    pr: &Prepared,
    q: &[f64],
    x: &[f64],
    kept: &[usize],
    y: &[f64],
    rb: &ReadBack,
) -> Option<Vec<f64>> {
    let mut z = vec![0.0; pr.p.b.len()];
    let mut g: Vec<f64> = q.to_vec();
    for &(r, c, v) in pr.pent.iter() {
        *g.get_mut(r)? += v * x.get(c)?;
    }
    for (&i, &yi) in kept.iter().zip(y) {
        *z.get_mut(i)? = yi;
        for (c, v) in pr.row(i) {
            *g.get_mut(c)? += v * yi;
        }
    }
    for &(i, c, place) in &rb.order {
        let zi = -g.get(c)? / pr.entry(i, place)?;
        *z.get_mut(i)? = zi;
        for (cc, v) in pr.row(i) {
            *g.get_mut(cc)? += v * zi;
        }
    }
    if !rb.rest.is_empty() {
        let (rest, cols) = (&rb.rest, &rb.cols);
        let mut mat = DMatrix::<f64>::zeros(cols.len(), rest.len());
        let mut rhs = DVector::<f64>::zeros(cols.len());
        for (a, &c) in cols.iter().enumerate() {
            *rhs.get_mut(a)? = -*g.get(c)?;
        }
        for (t, &i) in rest.iter().enumerate() {
            for (c, v) in pr.row(i) {
                if let Ok(a) = cols.binary_search(&c) {
                    add(&mut mat, a, t, v);
                }
            }
        }
        let zr = mat.svd(true, true).solve(&rhs, 1e-14).ok()?;
        for (t, &i) in rest.iter().enumerate() {
            *z.get_mut(i)? = *zr.get(t)?;
        }
    }
    Some(z)
}

fn add(m: &mut DMatrix<f64>, r: usize, c: usize, v: f64) {
    if let Some(e) = m.get_mut((r, c)) {
        *e += v;
    }
}
