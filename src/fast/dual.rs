//! A QP stage whose Hessian is diagonal and whose `<=` rows each bound one
//! column (the pelvis's synergy stage, and every sum of squared stresses
//! or forces under bounds), solved through its dual where its guess is
//! still wrong after [`super::DUAL_AFTER`] repairs (a regime change).
//!
//! For multipliers `λ` of the equality rows, the Lagrangian's minimum over
//! the box `lo <= x <= hi` is separable: a weighted column (`P_ii = h_i >
//! 0`) takes `x_i = clamp(-(q_i + a_iᵀλ)/h_i, lo_i, hi_i)`, and a column
//! with no weight (a joint reaction) must have `q_j + a_jᵀλ = 0` where it
//! is off its bounds. The dual `g(λ)` is then concave and piecewise
//! quadratic on the affine set those columns allow, `λ = λ_p + N μ` (`N` a
//! basis of the null space of their rows' transpose, from one Householder
//! factorisation: on the pelvis 36 equality rows and 17 or 18 free
//! reaction columns, so `μ` has 18 or 19 entries). It is maximised by a
//! semismooth Newton method (the generalised Hessian is `-Σ c_i c_iᵀ/h_i`
//! over the weighted columns inside their box, `c_i = Nᵀ a_i`), globalised
//! by an exact line search on the slope along the step, so that a regime
//! change where many muscles switch on and off together takes a few steps
//! of order 19 instead of one active-set repair per row (the primal-dual
//! active-set method, which is this Newton method without the line search,
//! circles on the pelvis).
//!
//! A reaction column with a bound (the abdominal wall's `x >= 0`, a
//! symphysis held at 0) is at a bound or free; where the answer says the
//! other (a free column beyond its bound, a multiplier of the wrong sign),
//! it changes and the dual is maximised again from where it was.
//!
//! The answer is exact where the set of weighted columns inside their box
//! is right (the last Newton step is then a linear solve), and, as every
//! answer of the fast path, it counts only when [`super::certify`] passes
//! it. Where the problem is not of this shape, this returns `None` and the
//! active-set repairs ([`super::solve`]) go on as before.

use super::dense::Chol;
use super::{certify, Certified, Guess};
use crate::lower::{ProblemKind, StageProblem};

/// How many times a bounded reaction column changes between free and
/// bound before the stage goes to the active-set path.
pub const FLIPS: usize = 8;

/// A column's bound and the row it comes from (`coef · x <= b`).
#[derive(Clone, Copy, Debug)]
struct Bound {
    v: f64,
    row: usize,
    coef: f64,
}

/// Column `c`'s bound value in `side`, `none` where it has none.
fn value(side: &[Option<Bound>], c: usize, none: f64) -> f64 {
    side.get(c).copied().flatten().map_or(none, |b| b.v)
}

/// Where a column is: inside its box (free, or `clamp` for a weighted
/// one) or held at a bound.
#[derive(Clone, Copy, Debug, PartialEq)]
enum At {
    Lo,
    Free,
    Hi,
}

/// The stage's shape: each column's equality-row entries, weight and box.
struct Separable {
    m: usize,
    ptr: Vec<usize>,
    ent: Vec<(usize, f64)>,
    h: Vec<f64>,
    lo: Vec<Option<Bound>>,
    hi: Vec<Option<Bound>>,
}

impl Separable {
    /// `None` unless `p` is a QP with a diagonal, nonnegative Hessian and
    /// `<=` rows on one column each, with every box nonempty.
    fn of(p: &StageProblem) -> Option<Separable> {
        if p.kind != ProblemKind::QP || !p.is_polyhedral() || p.n_zero + p.n_nonneg != p.b.len() {
            return None;
        }
        let n = p.q.len();
        let m = p.n_zero;
        let mut h = vec![0.0; n];
        for c in 0..p.p.n.min(n) {
            let (s, e) = (*p.p.colptr.get(c)?, *p.p.colptr.get(c + 1)?);
            for k in s..e {
                if *p.p.rowval.get(k)? != c {
                    return None;
                }
                *h.get_mut(c)? += *p.p.nzval.get(k)?;
            }
        }
        if h.iter().any(|v| v.is_nan() || *v < 0.0) {
            return None;
        }
        // Each `<=` row's one entry.
        let mut single: Vec<Option<(usize, f64)>> = vec![None; p.n_nonneg];
        let mut count = vec![0u32; p.n_nonneg];
        let mut ptr = Vec::with_capacity(n + 1);
        let mut ent = Vec::with_capacity(p.a.nzval.len());
        ptr.push(0);
        for c in 0..n {
            let (s, e) = (*p.a.colptr.get(c)?, *p.a.colptr.get(c + 1)?);
            for k in s..e {
                let (r, v) = (*p.a.rowval.get(k)?, *p.a.nzval.get(k)?);
                if r < m {
                    ent.push((r, v));
                } else {
                    let i = r - m;
                    *count.get_mut(i)? += 1;
                    *single.get_mut(i)? = Some((c, v));
                }
            }
            ptr.push(ent.len());
        }
        let mut lo: Vec<Option<Bound>> = vec![None; n];
        let mut hi: Vec<Option<Bound>> = vec![None; n];
        for (i, (one, cnt)) in single.iter().zip(&count).enumerate() {
            let row = m + i;
            let b = *p.b.get(row)?;
            match (*cnt, *one) {
                // A row with no entry (or a zero one) bounds nothing: it
                // holds or the stage is infeasible (Clarabel says which).
                (0, _) | (1, Some((_, 0.0))) => {
                    if b.is_nan() || b < 0.0 {
                        return None;
                    }
                }
                (1, Some((c, coef))) => {
                    let v = b / coef;
                    let bound = Some(Bound { v, row, coef });
                    if coef > 0.0 {
                        let slot = hi.get_mut(c)?;
                        if slot.is_none_or(|o| v < o.v) {
                            *slot = bound;
                        }
                    } else {
                        let slot = lo.get_mut(c)?;
                        if slot.is_none_or(|o| v > o.v) {
                            *slot = bound;
                        }
                    }
                }
                _ => return None,
            }
        }
        for (l, u) in lo.iter().zip(&hi) {
            let (l, u) = (
                l.map_or(f64::NEG_INFINITY, |b| b.v),
                u.map_or(f64::INFINITY, |b| b.v),
            );
            if l.is_nan() || u.is_nan() || l > u {
                return None;
            }
        }
        Some(Separable {
            m,
            ptr,
            ent,
            h,
            lo,
            hi,
        })
    }

    fn col(&self, c: usize) -> &[(usize, f64)] {
        match (self.ptr.get(c), self.ptr.get(c + 1)) {
            (Some(&s), Some(&e)) => self.ent.get(s..e).unwrap_or(&[]),
            _ => &[],
        }
    }

    fn lo_v(&self, c: usize) -> f64 {
        value(&self.lo, c, f64::NEG_INFINITY)
    }

    fn hi_v(&self, c: usize) -> f64 {
        value(&self.hi, c, f64::INFINITY)
    }

    /// A weighted column whose box is more than a point.
    fn weighted(&self, c: usize) -> bool {
        self.h.get(c).is_some_and(|h| *h > 0.0) && self.lo_v(c) < self.hi_v(c)
    }

    /// A column held at one value (a point box).
    fn fixed(&self, c: usize) -> bool {
        self.lo_v(c) == self.hi_v(c)
    }

    /// Where an unweighted column starts: at the bound whose row the
    /// guess held (`active`, one flag per `<=` row), else free; with no
    /// flags (a QP from nothing), at the bound the guess's `x` is on.
    fn start(&self, c: usize, active: &[bool], x: f64) -> At {
        let held = |b: Option<Bound>| {
            b.and_then(|b| active.get(b.row - self.m).copied())
                .unwrap_or(false)
        };
        let (lo, hi) = (
            self.lo.get(c).copied().flatten(),
            self.hi.get(c).copied().flatten(),
        );
        if !active.is_empty() {
            return if held(lo) {
                At::Lo
            } else if held(hi) {
                At::Hi
            } else {
                At::Free
            };
        }
        let (l, u) = (self.lo_v(c), self.hi_v(c));
        if l.is_finite() && x <= l {
            At::Lo
        } else if u.is_finite() && x >= u {
            At::Hi
        } else {
            At::Free
        }
    }

    /// `a_cᵀ λ`.
    fn dot(&self, c: usize, lambda: &[f64]) -> f64 {
        self.col(c)
            .iter()
            .map(|&(r, v)| v * lambda.get(r).copied().unwrap_or(0.0))
            .sum()
    }
}

/// The affine set the free unweighted columns allow, `λ = λ_p + N μ`, and
/// what the weighted columns see of it.
struct Subspace {
    m: usize,
    /// The free unweighted columns.
    free: Vec<usize>,
    /// Householder vectors (column-major, `m` each) and `R` (row-major,
    /// `f x f`) of those columns' equality rows.
    v: Vec<f64>,
    r: Vec<f64>,
    /// `N`, row-major (`m` rows of `k`).
    n: Vec<f64>,
    k: usize,
    lambda_p: Vec<f64>,
    /// The equality rows' right side less the held columns' share.
    b: Vec<f64>,
    /// `Nᵀ b`.
    nb: Vec<f64>,
    /// The weighted columns, `c_i = Nᵀ a_i` (row-major, `k` each) and
    /// `a_iᵀ λ_p`.
    quad: Vec<usize>,
    c: Vec<f64>,
    s0: Vec<f64>,
}

impl Subspace {
    fn new(sep: &Separable, p: &StageProblem, at: &[At]) -> Option<Subspace> {
        let m = sep.m;
        let n = p.q.len();
        let free: Vec<usize> = (0..n)
            .filter(|&c| !sep.weighted(c) && !sep.fixed(c) && at.get(c) == Some(&At::Free))
            .collect();
        let f = free.len();
        if f > m {
            return None;
        }
        // Householder QR of the free columns' equality rows.
        let mut a = vec![0.0; m * f];
        for (j, &c) in free.iter().enumerate() {
            for &(r, val) in sep.col(c) {
                *a.get_mut(j * m + r)? += val;
            }
        }
        let big = (0..f).fold(0.0f64, |acc, j| {
            acc.max(norm(a.get(j * m..(j + 1) * m).unwrap_or(&[])))
        });
        let mut v = vec![0.0; m * f];
        let mut r = vec![0.0; f * f];
        for j in 0..f {
            let col = a.get(j * m + j..(j + 1) * m)?;
            let nrm = norm(col);
            if nrm.is_nan() || nrm <= 1e-12 * big {
                return None;
            }
            let x0 = *col.first()?;
            let alpha = if x0 > 0.0 { -nrm } else { nrm };
            let vj = v.get_mut(j * m..(j + 1) * m)?;
            for (e, x) in vj.iter_mut().skip(j).zip(col) {
                *e = *x;
            }
            *vj.get_mut(j)? -= alpha;
            let vn = norm(vj);
            if vn.is_nan() || vn <= 0.0 {
                return None;
            }
            vj.iter_mut().for_each(|e| *e /= vn);
            let vj = v.get(j * m..(j + 1) * m)?;
            for jj in j..f {
                let cj = a.get_mut(jj * m..(jj + 1) * m)?;
                reflect(vj, cj, j);
                *r.get_mut(j * f + jj)? = *cj.get(j)?;
            }
        }
        let k = m - f;
        // N = Q [0; I].
        let mut nmat = vec![0.0; m * k];
        for c in 0..k {
            let col = nmat.get_mut(c * m..(c + 1) * m)?;
            *col.get_mut(f + c)? = 1.0;
            for j in (0..f).rev() {
                reflect(v.get(j * m..(j + 1) * m)?, col, j);
            }
        }
        // λ_p = Q [R⁻ᵀ (-q_F); 0] solves A_Fᵀ λ = -q_F.
        let mut lambda_p = vec![0.0; m];
        if free.iter().any(|&c| p.q.get(c).is_some_and(|q| *q != 0.0)) {
            for i in 0..f {
                let mut s = -p.q.get(*free.get(i)?).copied().unwrap_or(0.0);
                for j in 0..i {
                    s -= r.get(j * f + i)? * lambda_p.get(j)?;
                }
                *lambda_p.get_mut(i)? = s / r.get(i * f + i)?;
            }
            for j in (0..f).rev() {
                reflect(v.get(j * m..(j + 1) * m)?, &mut lambda_p, j);
            }
        }
        let mut b: Vec<f64> = p.b.get(..m)?.to_vec();
        for (c, st) in at.iter().enumerate() {
            if sep.weighted(c) || (*st == At::Free && !sep.fixed(c)) {
                continue;
            }
            let x = held(sep, c, *st);
            for &(r, val) in sep.col(c) {
                *b.get_mut(r)? -= val * x;
            }
        }
        // Row-major from here: row `r` of `N` is what row `r` of `A` adds.
        let mut nrow = vec![0.0; m * k];
        for (c, col) in nmat.chunks_exact(m.max(1)).enumerate() {
            for (r, v) in col.iter().enumerate() {
                *nrow.get_mut(r * k + c)? = *v;
            }
        }
        let nb = sub_t(&nrow, k, &b);
        let quad: Vec<usize> = (0..n).filter(|&c| sep.weighted(c)).collect();
        let mut cm = vec![0.0; quad.len() * k];
        let mut s0 = vec![0.0; quad.len()];
        for (i, &c) in quad.iter().enumerate() {
            let ci = cm.get_mut(i * k..(i + 1) * k)?;
            for &(row, val) in sep.col(c) {
                let nr = nrow.get(row * k..(row + 1) * k)?;
                ci.iter_mut().zip(nr).for_each(|(e, v)| *e += val * v);
            }
            *s0.get_mut(i)? = sep.dot(c, &lambda_p);
        }
        Some(Subspace {
            m,
            free,
            v,
            r,
            n: nrow,
            k,
            lambda_p,
            b,
            nb,
            quad,
            c: cm,
            s0,
        })
    }

    fn ci(&self, i: usize) -> &[f64] {
        self.c.get(i * self.k..(i + 1) * self.k).unwrap_or(&[])
    }

    /// `λ_p + N μ`.
    fn lambda(&self, mu: &[f64]) -> Vec<f64> {
        let mut l = self.lambda_p.clone();
        for (e, row) in l.iter_mut().zip(self.n.chunks_exact(self.k.max(1))) {
            *e += dotv(row, mu);
        }
        l
    }

    /// The free unweighted columns' values: the least-squares solution of
    /// `A_F x_F = b - A_Q x_Q` (exact where the dual is maximised).
    fn free_values(&self, sep: &Separable, x: &[f64]) -> Option<Vec<f64>> {
        let (m, f) = (self.m, self.free.len());
        let mut res = self.b.clone();
        for &c in &self.quad {
            let xc = *x.get(c)?;
            for &(r, val) in sep.col(c) {
                *res.get_mut(r)? -= val * xc;
            }
        }
        for j in 0..f {
            reflect(self.v.get(j * m..(j + 1) * m)?, &mut res, j);
        }
        let mut xf = vec![0.0; f];
        for i in (0..f).rev() {
            let mut s = *res.get(i)?;
            for j in i + 1..f {
                s -= self.r.get(i * f + j)? * xf.get(j)?;
            }
            *xf.get_mut(i)? = s / self.r.get(i * f + i)?;
        }
        Some(xf)
    }
}

/// The value an unweighted or fixed column is held at.
fn held(sep: &Separable, c: usize, at: At) -> f64 {
    if sep.fixed(c) || at == At::Lo {
        sep.lo_v(c)
    } else {
        sep.hi_v(c)
    }
}

/// `Nᵀ y` for row-major `N` of `k` columns.
fn sub_t(n: &[f64], k: usize, y: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; k];
    for (row, yr) in n.chunks_exact(k.max(1)).zip(y) {
        if *yr != 0.0 {
            out.iter_mut().zip(row).for_each(|(e, v)| *e += yr * v);
        }
    }
    out
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|e| e * e).sum::<f64>().sqrt()
}

fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `y -= 2 v (vᵀ y)` over entries `from..` (where `v` is nonzero).
fn reflect(v: &[f64], y: &mut [f64], from: usize) {
    let (Some(vs), Some(ys)) = (v.get(from..), y.get_mut(from..)) else {
        return;
    };
    let w = 2.0 * dotv(vs, ys);
    if w != 0.0 {
        ys.iter_mut().zip(vs).for_each(|(e, vi)| *e -= w * vi);
    }
}

/// The dual at `μ`: its gradient, and the weighted columns' values,
/// unclamped and clamped, and whether each is inside its box.
struct Point {
    grad: Vec<f64>,
    /// Each weighted column's unclamped value `-(q_i + a_iᵀλ)/h_i`.
    u: Vec<f64>,
    x: Vec<f64>,
    inside: Vec<bool>,
}

fn evaluate(sep: &Separable, p: &StageProblem, sub: &Subspace, mu: &[f64]) -> Point {
    let mut grad: Vec<f64> = sub.nb.iter().map(|v| -v).collect();
    let mut x = Vec::with_capacity(sub.quad.len());
    let mut us = Vec::with_capacity(sub.quad.len());
    let mut inside = Vec::with_capacity(sub.quad.len());
    for (i, &c) in sub.quad.iter().enumerate() {
        let ci = sub.ci(i);
        let s = sub.s0.get(i).copied().unwrap_or(0.0) + dotv(ci, mu);
        let h = sep.h.get(c).copied().unwrap_or(1.0);
        let qs = p.q.get(c).copied().unwrap_or(0.0) + s;
        let u = -qs / h;
        let (l, hi) = (sep.lo_v(c), sep.hi_v(c));
        let xi = u.max(l).min(hi);
        if xi != 0.0 {
            grad.iter_mut().zip(ci).for_each(|(e, cv)| *e += cv * xi);
        }
        x.push(xi);
        us.push(u);
        inside.push(l <= u && u <= hi);
    }
    Point {
        grad,
        u: us,
        x,
        inside,
    }
}

/// The factorised generalised Hessian `M = Σ c_i c_iᵀ / h_i` over the
/// columns inside their box (regularised where that is singular), and
/// which columns those were: a step that keeps them reuses it.
struct Hessian {
    inside: Vec<bool>,
    chol: Chol,
}

impl Hessian {
    fn new(sep: &Separable, sub: &Subspace, inside: &[bool]) -> Option<Hessian> {
        let k = sub.k;
        let mut mm = vec![0.0; k * k];
        for (i, &c) in sub.quad.iter().enumerate() {
            if !inside.get(i).copied().unwrap_or(false) {
                continue;
            }
            let w = 1.0 / sep.h.get(c).copied().unwrap_or(1.0);
            let ci = sub.ci(i);
            for (row, ca) in mm.chunks_exact_mut(k.max(1)).zip(ci) {
                if *ca != 0.0 {
                    let wa = w * ca;
                    row.iter_mut().zip(ci).for_each(|(e, cb)| *e += wa * cb);
                }
            }
        }
        let dmax = (0..k).fold(0.0f64, |a, i| {
            a.max(mm.get(i * k + i).copied().unwrap_or(0.0))
        });
        // Where too few columns are inside for `M` to be definite, a
        // multiple of the identity is added, larger until it factorises
        // (with none inside, a gradient step).
        let base = if dmax > 0.0 { dmax } else { 1.0 };
        let chol = [0.0, 1e-10, 1e-6, 1e-2, 1.0].iter().find_map(|r| {
            let mut m2 = mm.clone();
            for i in 0..k {
                if let Some(e) = m2.get_mut(i * k + i) {
                    *e += r * base;
                }
            }
            Chol::new(k, m2, if *r == 0.0 { 1e-14 } else { 0.0 })
        })?;
        Some(Hessian {
            inside: inside.to_vec(),
            chol,
        })
    }

    /// The Newton direction `M⁻¹ ∇g`.
    fn direction(&self, grad: &[f64]) -> Option<Vec<f64>> {
        let mut d = grad.to_vec();
        self.chol.solve(&mut d)?;
        Some(d)
    }
}

/// The step along `d` from `pt` that maximises the dual on that line,
/// at most 1 (the Newton step). The line's slope `φ'(t) = dᵀ∇g` is
/// piecewise linear and decreasing, with a break where a weighted column
/// meets a bound; its zero is found from the breaks in order. The slope
/// is read from the gradient, not from differences of `g`, which rounding
/// hides near the answer.
fn line_search(sep: &Separable, sub: &Subspace, pt: &Point, d: &[f64]) -> f64 {
    // e_i = c_iᵀ d: column i's unclamped value moves by -t e_i / h_i.
    let e: Vec<f64> = (0..sub.quad.len()).map(|i| dotv(sub.ci(i), d)).collect();
    let nbd = dotv(&sub.nb, d);
    let slope = |t: f64| -> f64 {
        let mut s = -nbd;
        for (i, &c) in sub.quad.iter().enumerate() {
            let (ei, ui) = (
                e.get(i).copied().unwrap_or(0.0),
                pt.u.get(i).copied().unwrap_or(0.0),
            );
            if ei != 0.0 {
                let h = sep.h.get(c).copied().unwrap_or(1.0);
                let x = (ui - t * ei / h).max(sep.lo_v(c)).min(sep.hi_v(c));
                s += ei * x;
            }
        }
        s
    };
    if slope(1.0) >= 0.0 {
        return 1.0;
    }
    let mut breaks: Vec<f64> = Vec::new();
    for (i, &c) in sub.quad.iter().enumerate() {
        let (ei, ui) = (
            e.get(i).copied().unwrap_or(0.0),
            pt.u.get(i).copied().unwrap_or(0.0),
        );
        if ei == 0.0 {
            continue;
        }
        let h = sep.h.get(c).copied().unwrap_or(1.0);
        for b in [sep.lo_v(c), sep.hi_v(c)] {
            let t = (ui - b) * h / ei;
            if t > 0.0 && t < 1.0 {
                breaks.push(t);
            }
        }
    }
    breaks.sort_by(f64::total_cmp);
    let (mut ta, mut sa) = (0.0, slope(0.0));
    for tb in breaks.into_iter().chain(std::iter::once(1.0)) {
        let sb = slope(tb);
        if sb <= 0.0 {
            // φ' is linear on [ta, tb].
            return if sa > sb {
                ta + sa * (tb - ta) / (sa - sb)
            } else {
                tb
            };
        }
        (ta, sa) = (tb, sb);
    }
    1.0
}

/// The dual maximised over `μ` from `mu`, at most `*steps` Newton steps
/// (each one taken counts): the last point reached.
fn maximise(
    sep: &Separable,
    p: &StageProblem,
    sub: &Subspace,
    mut mu: Vec<f64>,
    steps: &mut usize,
) -> Option<(Vec<f64>, Point)> {
    let mut pt = evaluate(sep, p, sub, &mu);
    let scale = 1.0 + certify::inf_norm(&sub.nb);
    let gnorm = |pt: &Point| certify::inf_norm(&pt.grad);
    let (mut settled, mut stalled) = (0, 0);
    let mut best = gnorm(&pt);
    let mut hess: Option<Hessian> = None;
    while *steps > 0 && best > 1e-15 * scale {
        if hess.as_ref().is_none_or(|h| h.inside != pt.inside) {
            hess = Some(Hessian::new(sep, sub, &pt.inside)?);
        }
        let d = hess.as_ref()?.direction(&pt.grad)?;
        let rise = dotv(&pt.grad, &d);
        if rise.is_nan() || rise <= 0.0 {
            break;
        }
        *steps -= 1;
        let t = line_search(sep, sub, &pt, &d);
        mu.iter_mut().zip(&d).for_each(|(m, dm)| *m += t * dm);
        let next = evaluate(sep, p, sub, &mu);
        // A full step that kept the same columns inside is exact: one more
        // refines its rounding, and the point is as good as it gets.
        settled = if t == 1.0 && next.inside == pt.inside {
            settled + 1
        } else {
            0
        };
        pt = next;
        let gn = gnorm(&pt);
        // Far from the answer the gradient may grow while `g` does; near
        // it, steps that no longer halve it are at the rounding floor.
        if gn < 0.5 * best {
            (best, stalled) = (gn, 0);
        } else if gn <= 1e-10 * scale {
            stalled += 1;
        }
        if settled >= 2 || stalled >= 4 {
            break;
        }
    }
    Some((mu, pt))
}

/// The stage's answer through its dual from `guess` (its equality rows'
/// multipliers and, for a bounded reaction column, whether it was on its
/// bound), at most `max_steps` Newton steps; `None` where the stage is not
/// of this shape or the answer fails its certificate.
pub fn solve(p: &StageProblem, guess: &Guess, max_steps: usize) -> Option<Certified> {
    let sep = Separable::of(p)?;
    let (m, n) = (sep.m, p.q.len());
    let active = if guess.active.len() == p.n_nonneg {
        &guess.active[..]
    } else {
        &[]
    };
    let mut at: Vec<At> = (0..n)
        .map(|c| sep.start(c, active, guess.x.get(c).copied().unwrap_or(0.0)))
        .collect();
    let mut lambda: Vec<f64> = match guess.z.get(..m) {
        Some(z) if guess.z.len() == p.b.len() => z.to_vec(),
        _ => vec![0.0; m],
    };
    for _ in 0..=FLIPS {
        let mut steps = max_steps;
        let sub = Subspace::new(&sep, p, &at)?;
        let mu0 = sub_t(&sub.n, sub.k, &lambda);
        let (mu, pt) = maximise(&sep, p, &sub, mu0, &mut steps)?;
        lambda = sub.lambda(&mu);
        let mut x = vec![0.0; n];
        for (&c, xi) in sub.quad.iter().zip(&pt.x) {
            *x.get_mut(c)? = *xi;
        }
        let xf = sub.free_values(&sep, &x)?;
        for (&c, xi) in sub.free.iter().zip(&xf) {
            *x.get_mut(c)? = *xi;
        }
        for (c, st) in at.iter().enumerate() {
            if !sep.weighted(c) && (*st != At::Free || sep.fixed(c)) {
                *x.get_mut(c)? = held(&sep, c, *st);
            }
        }
        // Each column's reduced cost `h x + q + aᵀλ`, which the bound rows'
        // multipliers balance.
        let rc: Vec<f64> = (0..n)
            .map(|c| {
                sep.h.get(c).copied().unwrap_or(0.0) * x.get(c).copied().unwrap_or(0.0)
                    + p.q.get(c).copied().unwrap_or(0.0)
                    + sep.dot(c, &lambda)
            })
            .collect();
        if let Some((c, to)) = flip(&sep, p, &at, &x, &rc, &lambda) {
            *at.get_mut(c)? = to;
            continue;
        }
        return certified(&sep, p, guess, x, &rc, lambda, &at);
    }
    None
}

/// The bounded reaction column whose state the answer contradicts most,
/// and its new state: a free one beyond a bound goes to that bound, a held
/// one whose multiplier would be negative goes free.
fn flip(
    sep: &Separable,
    p: &StageProblem,
    at: &[At],
    x: &[f64],
    rc: &[f64],
    lambda: &[f64],
) -> Option<(usize, At)> {
    let allow = certify::Allowance::of(p);
    let zscale = certify::TOL * (1.0 + certify::inf_norm(lambda));
    let mut worst: Option<(usize, At, f64)> = None;
    for (c, st) in at.iter().enumerate() {
        if sep.weighted(c) || sep.fixed(c) {
            continue;
        }
        let (xc, r) = (
            x.get(c).copied().unwrap_or(0.0),
            rc.get(c).copied().unwrap_or(0.0),
        );
        let over = |b: Option<Bound>, beyond: f64| {
            b.map_or(0.0, |b| {
                beyond / allow.row(p.b.get(b.row).copied().unwrap_or(0.0))
            })
        };
        let (to, bad) = match st {
            At::Free => {
                let below = over(sep.lo.get(c).copied().flatten(), sep.lo_v(c) - xc);
                let above = over(sep.hi.get(c).copied().flatten(), xc - sep.hi_v(c));
                if below >= above {
                    (At::Lo, below)
                } else {
                    (At::Hi, above)
                }
            }
            At::Lo => (At::Free, -r / zscale),
            At::Hi => (At::Free, r / zscale),
        };
        if bad > 1.0 && worst.is_none_or(|(_, _, w)| bad > w) {
            worst = Some((c, to, bad));
        }
    }
    worst.map(|(c, to, _)| (c, to))
}

/// The answer `(x, λ)` with its bound rows' multipliers, certified, and the
/// guess it leaves for the next posture.
fn certified(
    sep: &Separable,
    p: &StageProblem,
    guess: &Guess,
    x: Vec<f64>,
    rc: &[f64],
    lambda: Vec<f64>,
    at: &[At],
) -> Option<Certified> {
    let m = sep.m;
    let mut z = vec![0.0; p.b.len()];
    z.get_mut(..m)?.copy_from_slice(&lambda);
    let mut active = vec![false; p.n_nonneg];
    for (c, r) in rc.iter().enumerate() {
        let xc = *x.get(c)?;
        let (lo, hi) = (
            sep.lo.get(c).copied().flatten(),
            sep.hi.get(c).copied().flatten(),
        );
        let on_lo = lo.filter(|b| {
            xc == b.v || (!sep.weighted(c) && at.get(c) == Some(&At::Lo)) || sep.fixed(c)
        });
        let on_hi = hi.filter(|b| {
            xc == b.v || (!sep.weighted(c) && at.get(c) == Some(&At::Hi)) || sep.fixed(c)
        });
        for b in on_lo.iter().chain(on_hi.iter()) {
            if let Some(a) = active.get_mut(b.row - m) {
                *a = true;
            }
        }
        // The multiplier goes to the bound the reduced cost pushes against.
        let row = if *r > 0.0 { on_lo } else { on_hi };
        if let (Some(b), true) = (row, *r != 0.0) {
            *z.get_mut(b.row)? = -r / b.coef;
        }
    }
    let certificate = certify::check(p, &x, &z);
    if !certificate.passed() {
        return None;
    }
    Some(Certified {
        next: Guess {
            active,
            x: x.clone(),
            z: z.clone(),
            order: guess.order.clone(),
            reduced: None,
        },
        x,
        z,
        certificate,
        repairs: 0,
    })
}
