//! The certificate of optimality of a convex QP (an LP when `P = 0`; with
//! second-order and power cone blocks, a conic problem) in
//! Clarabel's form `min ½xᵀPx + qᵀx  s.t.  Ax + s = b`, `s` in `{0}ⁿ⁰ ×
//! ℝ₊ⁿ¹`: a point is optimal when, with multipliers `z`,
//!
//! - primal residual: `|s_i| <= TOL·(1 + ‖b_E‖∞ + |b_i|)` on the equality
//!   rows, `b_E` their right sides;
//! - bound feasibility: `s_i >= -TOL·(1 + ‖b_E‖∞ + |b_i|)` on the `<=`
//!   rows;
//! - dual feasibility: `z_i >= -TOL·(1 + ‖z‖∞)` on the `<=` rows, and
//!   stationarity `‖Px + q + Aᵀz‖∞ <= TOL·(1 + ‖q‖∞ + ‖Px‖∞ + ‖Aᵀz‖∞)`;
//! - complementarity: `|z_i s_i| <= TOL·(1 + |f|)` on every `<=` row and
//!   the duality gap `|xᵀPx + qᵀx + bᵀz| <= TOL·(1 + |f|)`, `f` the
//!   objective;
//! - each cone block: its slacks inside the cone and its multipliers
//!   inside the dual cone (the allowances of bound and dual feasibility),
//!   and `|sᵀz| <= TOL·(1 + |f|)` over the block.
//!
//! The problem is pelv's scaled one, whose loads are of order one by
//! construction, so these mixed absolute/relative tests are meaningful. A
//! bound's right side is the model's number in those units, which need not
//! be: a ligament's cap of 1000 N is 1e6 where the loads are millinewtons.
//! So a row's allowance is the loads' (the equality rows') and its own,
//! not the largest right side's: that cap would otherwise let every
//! equilibrium row miss by 1e-3 of the loads (measured on the pelvis at
//! a millionth of its body mass, a synergy objective certified 5.6e-5 off).
//! The gap bounds how far `f` is from the optimum, so a certified
//! objective agrees with any other solver's to that solver's accuracy.

use crate::lower::{Cone, StageProblem};

/// The tolerance of every test of the certificate. Right active sets pass
/// with residuals near 1e-14, wrong ones fail by 1e-6 or more (measured on
/// the pelvis sweeps), so any value between 1e-12 and 1e-7 separates them.
pub const TOL: f64 = 1e-9;

/// The measured quantities of a certificate, each divided by its allowance
/// (a test passes when its ratio is at most 1).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Certificate {
    pub primal: f64,
    pub bounds: f64,
    pub dual_sign: f64,
    pub stationarity: f64,
    pub complementarity: f64,
    pub gap: f64,
    /// The objective `½xᵀPx + qᵀx` (scaled units).
    pub objective: f64,
}

impl Certificate {
    /// A certificate that fails every test (a problem of another shape).
    fn failed(objective: f64) -> Certificate {
        Certificate {
            primal: f64::INFINITY,
            bounds: f64::INFINITY,
            dual_sign: f64::INFINITY,
            stationarity: f64::INFINITY,
            complementarity: f64::INFINITY,
            gap: f64::INFINITY,
            objective,
        }
    }

    pub fn passed(&self) -> bool {
        [
            self.primal,
            self.bounds,
            self.dual_sign,
            self.stationarity,
            self.complementarity,
            self.gap,
        ]
        .iter()
        .all(|r| *r <= 1.0)
    }
}

/// How far `v = (v0, v1, ...)` is outside the second-order cone
/// `v0 >= ‖(v1, ...)‖` (0 inside; the cone is its own dual).
fn outside_soc(v: &[f64]) -> f64 {
    let (head, rest) = v.split_first().map_or((0.0, &[][..]), |(h, r)| (*h, r));
    let norm = rest.iter().map(|x| x * x).sum::<f64>().sqrt();
    (norm - head).max(0.0)
}

/// How far `v = (x, y, w)` is outside the power cone `x^a y^(1-a) >= |w|`,
/// `x, y >= 0` (Clarabel's), or with `dual` outside its dual cone
/// `(x/a)^a (y/(1-a))^(1-a) >= |w|` (0 inside).
fn outside_power(v: &[f64], a: f64, dual: bool) -> f64 {
    let [x, y, w] = [0, 1, 2].map(|i| v.get(i).copied().unwrap_or(f64::NAN));
    let (x0, y0) = if dual { (x / a, y / (1.0 - a)) } else { (x, y) };
    let sign = (-x).max(-y).max(0.0);
    let mean = x0.max(0.0).powf(a) * y0.max(0.0).powf(1.0 - a);
    sign.max(w.abs() - mean).max(0.0)
}

/// The largest magnitude in `v` (0 for none).
pub fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// The slack allowances of `p`'s rows: row `i`'s is
/// `TOL·(1 + ‖b_E‖∞ + |b_i|)`, `b_E` the equality rows' right sides (the
/// loads), for the certificate and for the repairs that follow it
/// ([`super::active_set::repair`]).
pub struct Allowance {
    base: f64,
}

impl Allowance {
    pub fn of(p: &StageProblem) -> Allowance {
        let eq = p.b.get(..p.n_zero.min(p.b.len())).unwrap_or(&[]);
        Allowance {
            base: 1.0 + inf_norm(eq),
        }
    }

    /// Row `i`'s allowance, for its right side `b_i`.
    pub fn row(&self, b_i: f64) -> f64 {
        TOL * (self.base + b_i.abs())
    }
}

/// `ax += A x` and `atz += Aᵀ z` (CSC), in one pass over `A`.
fn both_products(
    a: &clarabel::algebra::CscMatrix<f64>,
    x: &[f64],
    z: &[f64],
    ax: &mut [f64],
    atz: &mut [f64],
) {
    for (c, (xc, yc)) in x.iter().zip(atz.iter_mut()).enumerate().take(a.n) {
        let (Some(&s), Some(&e)) = (a.colptr.get(c), a.colptr.get(c + 1)) else {
            continue;
        };
        let (Some(rows), Some(vals)) = (a.rowval.get(s..e), a.nzval.get(s..e)) else {
            continue;
        };
        for (&r, &v) in rows.iter().zip(vals) {
            if let Some(yr) = ax.get_mut(r) {
                *yr += v * xc;
            }
            *yc += v * z.get(r).copied().unwrap_or(0.0);
        }
    }
}

/// The certificate of `(x, z)` for `p`.
pub fn check(p: &StageProblem, x: &[f64], z: &[f64]) -> Certificate {
    // A maximum passes over NaN, so a point that is not finite fails here.
    if !x.iter().chain(z).all(|v| v.is_finite()) {
        return Certificate::failed(f64::NAN);
    }
    let n = p.q.len();
    // P x from the upper triangle.
    let mut px = vec![0.0; n];
    for c in 0..p.p.n {
        let (Some(&s), Some(&e)) = (p.p.colptr.get(c), p.p.colptr.get(c + 1)) else {
            continue;
        };
        for k in s..e {
            if let (Some(&r), Some(&v)) = (p.p.rowval.get(k), p.p.nzval.get(k)) {
                let (xr, xc) = (
                    x.get(r).copied().unwrap_or(0.0),
                    x.get(c).copied().unwrap_or(0.0),
                );
                if let Some(y) = px.get_mut(r) {
                    *y += v * xc;
                }
                if r != c {
                    if let Some(y) = px.get_mut(c) {
                        *y += v * xr;
                    }
                }
            }
        }
    }
    let mut ax = vec![0.0; p.b.len()];
    let mut atz = vec![0.0; n];
    both_products(&p.a, x, z, &mut ax, &mut atz);
    let s: Vec<f64> = p.b.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let xpx: f64 = x.iter().zip(&px).map(|(a, b)| a * b).sum();
    let qx: f64 = p.q.iter().zip(x).map(|(a, b)| a * b).sum();
    let bz: f64 = p.b.iter().zip(z).map(|(a, b)| a * b).sum();
    let objective = 0.5 * xpx + qx;
    let allow = Allowance::of(p);
    // Each slack over its row's allowance.
    let over = |i: usize, v: f64| v / allow.row(p.b.get(i).copied().unwrap_or(0.0));
    let (eq, rest) = s.split_at(p.n_zero.min(s.len()));
    // The `<=` rows only (the cone blocks after them are tested below).
    let ineq = rest.get(..p.n_nonneg).unwrap_or(rest);
    let z_in = z.get(p.n_zero..p.n_zero + p.n_nonneg).unwrap_or(&[]);
    let primal = eq
        .iter()
        .enumerate()
        .fold(0.0f64, |a, (i, v)| a.max(over(i, v.abs())));
    let bounds = ineq
        .iter()
        .enumerate()
        .fold(0.0f64, |a, (k, v)| a.max(over(p.n_zero + k, -v)));
    let dual_sign = z_in.iter().fold(0.0f64, |a, v| a.max(-v)) / (TOL * (1.0 + inf_norm(z)));
    let stat: Vec<f64> = (0..n)
        .map(|i| {
            px.get(i).copied().unwrap_or(0.0)
                + p.q.get(i).copied().unwrap_or(0.0)
                + atz.get(i).copied().unwrap_or(0.0)
        })
        .collect();
    let stationarity =
        inf_norm(&stat) / (TOL * (1.0 + inf_norm(&p.q) + inf_norm(&px) + inf_norm(&atz)));
    let fscale = TOL * (1.0 + objective.abs());
    let complementarity = ineq
        .iter()
        .zip(z_in)
        .fold(0.0f64, |a, (s, z)| a.max((s * z).abs()))
        / fscale;
    let gap = (xpx + qx + bz).abs() / fscale;
    // The second-order and power cone blocks after the `<=` rows: `s` in
    // the cone, `z` in its dual, `sᵀz = 0` on each block.
    let (mut bounds, mut dual_sign, mut complementarity) = (bounds, dual_sign, complementarity);
    let mut at = p.n_zero + p.n_nonneg;
    for cone in &p.cones {
        let (Cone::SecondOrder(_) | Cone::Power(_)) = cone else {
            continue;
        };
        let rows = at..at + cone.rows();
        at += cone.rows();
        let (Some(sb), Some(zb), Some(bb)) =
            (s.get(rows.clone()), z.get(rows.clone()), p.b.get(rows))
        else {
            return Certificate::failed(objective);
        };
        let (out_s, out_z) = match *cone {
            Cone::Power(a) => (outside_power(sb, a, false), outside_power(zb, a, true)),
            _ => (outside_soc(sb), outside_soc(zb)),
        };
        bounds = bounds.max(out_s / allow.row(inf_norm(bb)));
        dual_sign = dual_sign.max(out_z / (TOL * (1.0 + inf_norm(z))));
        let sz: f64 = sb.iter().zip(zb).map(|(a, b)| a * b).sum();
        complementarity = complementarity.max(sz.abs() / fscale);
    }
    let finite = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
    Certificate {
        primal: finite(primal),
        bounds: finite(bounds),
        dual_sign: finite(dual_sign),
        stationarity: finite(stationarity),
        complementarity: finite(complementarity),
        gap: finite(gap),
        objective,
    }
}
