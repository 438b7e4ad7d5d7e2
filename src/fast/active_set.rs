//! The guessed active set: read from a Clarabel answer (rows whose slack
//! is below their multiplier), carried from a certified answer to the
//! next posture, and repaired when the certificate fails.

use super::kkt::{Factor, Prepared};
use crate::lower::StageProblem;

/// One flag per `<=` row of a stage (held with equality or not), and the
/// answer the next solve starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct Guess {
    pub active: Vec<bool>,
    pub x: Vec<f64>,
    /// The multipliers the next solve starts from (every row's; empty:
    /// from 0).
    pub z: Vec<f64>,
    /// The row order of the problem it was certified on, kept while the
    /// sparsity pattern is the same.
    pub order: Option<std::sync::Arc<super::kkt::RowOrder>>,
    /// The reduced system it was certified with, for a first try in the
    /// same matrices ([`super::kkt::factor_reusing`]).
    pub reduced: Option<std::sync::Arc<super::kkt::Reusable>>,
}

/// The active set of an interior-point answer `(x, s, z)`: a `<=` row is
/// active where its slack is below its multiplier. Clarabel's slacks and
/// multipliers are not exact (1e-12 to 1e-3 apart on the pelvis), so this
/// is only a guess; the certificate decides.
pub fn from_interior(p: &StageProblem, x: &[f64], s: &[f64], z: &[f64]) -> Guess {
    let active = (0..p.n_nonneg)
        .map(|k| {
            let i = p.n_zero + k;
            let (si, zi) = (
                s.get(i).copied().unwrap_or(0.0),
                z.get(i).copied().unwrap_or(0.0),
            );
            si < zi
        })
        .collect();
    Guess {
        active,
        x: x.to_vec(),
        z: z.to_vec(),
        order: None,
        reduced: None,
    }
}

/// Changes `active` after a failed certificate. The worst violation
/// (relative to the certificate's allowances) decides:
///
/// - a `<=` row not held but violated joins, as in a dual active-set
///   method (Goldfarb and Idnani 1983): its multiplier grows from 0 along
///   [`Factor::direction`], and where a held row's multiplier reaches 0
///   first (the ratio test), that row leaves in the same change. On an
///   LP's vertex this is a dual simplex pivot, so a degenerate LP stays on
///   a vertex instead of an overdetermined guess;
/// - otherwise the held row with the most negative multiplier leaves, as
///   in a primal active-set method: the answer moves along
///   [`Factor::release`] until the multiplier reaches 0 or a row not held
///   is met, and that row joins in the same change (on an LP's vertex, a
///   primal simplex pivot; without it, letting a row of an LP go leaves
///   the reduced problem unbounded).
///
/// With `batch` (a QP's first [`super::BATCH_REPAIRS`] repairs), every
/// held row with a negative multiplier leaves and every violated row
/// joins in the same repair, a step of the primal-dual active-set method
/// (Hintermüller, Ito and Kunisch 2003): where a regime change turns many
/// muscles on and others off together, one repair replaces as many as
/// there are rows (a synergy QP of the hip sweep took 37), and the
/// certificate still decides. That method can circle on a Hessian like
/// the pelvis's (measured: 12 such steps left a hip posture further from
/// its answer than it began), so after them a QP is made dual feasible
/// (every held row with a negative multiplier leaves at once) and then one
/// violated row joins at a time, as above, a dual active-set method from a
/// dual feasible start. Measured on the shipped studies against dropping
/// and joining in separate repairs for the first 3: 330 postures certified
/// instead of 328, 24 stage solves fell back instead of 32; on the hip
/// sweeps of 1,001 and 121 postures and the axial one of 81, 374 QP
/// repairs instead of 466, and none of them fell back (2 did).
///
/// With a [`Path`] (an LP's repairs), the row that joins is not the one
/// violated most but the one the answer crosses first on its way from the
/// last posture's vertex to this try's answer, and the path moves on to
/// where it crossed. Where only the right-hand side moves (a load swept,
/// as on the axial sweep), that way is a line and this is the parametric
/// dual simplex: each row joins where the moving vertex meets it, not a
/// row that one met earlier would have kept satisfied (at the pelvis's
/// degenerate vertices this is a guide, and the certificate decides). A held row
/// with a negative multiplier still leaves by the worst-first rule, once
/// no row is violated. Measured on the axial sweep of 81 postures: 124
/// LP repairs and every LP certified, against 137 and the 4 N*m posture
/// falling back after 40; over the 26 shipped studies and the three
/// BENCHMARKS sweeps 11 stage solves fell back instead of 19.
///
/// Returns false when nothing is violated (the posture then falls back).
pub fn repair(
    f: &Factor,
    active: &mut [bool],
    x: &[f64],
    z: &[f64],
    batch: bool,
    path: Option<&mut Path>,
) -> bool {
    let pr = f.prepared();
    let p = pr.p;
    let ax = pr.a_times(x);
    let allow = super::certify::Allowance::of(p);
    let zscale = super::TOL * (1.0 + z.iter().fold(0.0f64, |a, v| a.max(v.abs())));
    // How far `<=` row `k` is violated, in the certificate's allowances
    // (above 1: violated).
    let violation = |k: usize| {
        let i = p.n_zero + k;
        let b = p.b.get(i).copied().unwrap_or(0.0);
        (ax.get(i).copied().unwrap_or(0.0) - b) / allow.row(b)
    };
    let mut worst: Option<(usize, f64)> = None;
    for (k, on) in active.iter().enumerate() {
        let bad = if *on {
            -z.get(p.n_zero + k).copied().unwrap_or(0.0) / zscale
        } else {
            violation(k)
        };
        if bad > 1.0 && worst.is_none_or(|(_, w)| bad > w) {
            worst = Some((k, bad));
        }
    }
    let Some((mut k, _)) = worst else {
        return false;
    };
    if let Some(path) = path {
        if let Some((first, u)) = path.first(p, active, &ax, &violation) {
            k = first;
            path.advance(p, u, &ax);
        }
    }
    // A QP's answer is dual feasible first: every held row with a negative
    // multiplier leaves at once (its objective is bounded without them),
    // then violated rows join one at a time, a dual active-set method from
    // a dual feasible start.
    if !pr.is_lp() {
        let negative: Vec<usize> = active
            .iter()
            .enumerate()
            .filter(|(k2, on)| **on && -z.get(p.n_zero + k2).copied().unwrap_or(0.0) > zscale)
            .map(|(k2, _)| k2)
            .collect();
        if batch {
            // Every violated row joins and every held row with a negative
            // multiplier leaves, at once (a primal-dual active-set step):
            // a regime change turns many rows on and off together.
            let mut any = !negative.is_empty();
            for k2 in negative {
                if let Some(on) = active.get_mut(k2) {
                    *on = false;
                }
            }
            for (k2, on) in active.iter_mut().enumerate() {
                if !*on && violation(k2) > 1.0 {
                    *on = true;
                    any = true;
                }
            }
            return any;
        }
        if !negative.is_empty() {
            for k2 in negative {
                if let Some(on) = active.get_mut(k2) {
                    *on = false;
                }
            }
            return true;
        }
        let violated = active.iter().enumerate().filter(|(_, on)| !**on).fold(
            None,
            |w: Option<(usize, f64)>, (k2, _)| {
                let bad = violation(k2);
                if bad > 1.0 && w.is_none_or(|(_, wb)| bad > wb) {
                    Some((k2, bad))
                } else {
                    w
                }
            },
        );
        let Some((k, _)) = violated else {
            return false;
        };
        if let Some(leave) = blocking(f, active, k, &ax, z) {
            if let Some(on) = active.get_mut(leave) {
                *on = false;
            }
        }
        if let Some(on) = active.get_mut(k) {
            *on = true;
        }
        return true;
    }
    let joins = !active.get(k).copied().unwrap_or(true);
    if joins {
        if let Some(leave) = blocking(f, active, k, &ax, z) {
            if let Some(on) = active.get_mut(leave) {
                *on = false;
            }
        }
    } else if let Some(join) = primal_blocking(f, active, k, &ax, z) {
        if let Some(on) = active.get_mut(join) {
            *on = true;
        }
    }
    match active.get_mut(k) {
        Some(on) => {
            *on = joins;
            true
        }
        None => false,
    }
}

/// The ratio test for row `n_zero + k` joining: the held `<=` row whose
/// multiplier reaches 0 before the joining row is met, if any.
fn blocking(f: &Factor, active: &[bool], k: usize, ax: &[f64], z: &[f64]) -> Option<usize> {
    let p = f.prepared().p;
    let i = p.n_zero + k;
    let (dx, dz) = f.direction(i)?;
    let viol = ax.get(i)? - p.b.get(i)?;
    let rate: f64 = -f
        .prepared()
        .row(i)
        .map(|(c, v)| v * dx.get(c).copied().unwrap_or(0.0))
        .sum::<f64>();
    let dzmax = dz.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let full = if rate > 1e-12 * (1.0 + dzmax) {
        viol / rate
    } else {
        f64::INFINITY
    };
    let mut best: Option<(usize, f64, f64)> = None;
    for (k2, on) in active.iter().enumerate() {
        let i2 = p.n_zero + k2;
        let d = dz.get(i2).copied().unwrap_or(0.0);
        if !*on || d >= -1e-12 * (1.0 + dzmax) {
            continue;
        }
        let t = z.get(i2).copied().unwrap_or(0.0).max(0.0) / -d;
        if first_met(best, t, -d) {
            best = Some((k2, t, -d));
        }
    }
    best.filter(|(_, t, _)| *t < full).map(|(k2, _, _)| k2)
}

/// Whether a row met at step `t` at `rate` comes before `best` in a ratio
/// test: a shorter step, or on a tie (within 1e-14) the faster rate.
fn first_met(best: Option<(usize, f64, f64)>, t: f64, rate: f64) -> bool {
    best.is_none_or(|(_, bt, br)| t < bt - 1e-14 || (t <= bt + 1e-14 && rate > br))
}

/// The ratio test for the held row `n_zero + k` leaving: the row not held
/// that the answer meets first as it moves along [`Factor::release`],
/// where that comes before the leaving row's multiplier reaches 0.
fn primal_blocking(f: &Factor, active: &[bool], k: usize, ax: &[f64], z: &[f64]) -> Option<usize> {
    let p = f.prepared().p;
    let i = p.n_zero + k;
    let (dx, dz) = f.release(i)?;
    let adx = f.prepared().a_times(&dx);
    let scale = adx.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // z_i(mu) = z_i + mu dz_i reaches 0 (a QP's curvature); an LP's stays.
    let zi = z.get(i).copied().unwrap_or(0.0);
    let dzi = dz.get(i).copied().unwrap_or(0.0);
    let zmax = dz.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let stop = if dzi > 1e-12 * (1.0 + zmax) {
        -zi / dzi
    } else {
        f64::INFINITY
    };
    let mut best: Option<(usize, f64, f64)> = None;
    for (k2, on) in active.iter().enumerate() {
        let i2 = p.n_zero + k2;
        let rate = adx.get(i2).copied().unwrap_or(0.0);
        if *on || k2 == k || rate <= 1e-12 * (1.0 + scale) {
            continue;
        }
        let slack =
            (p.b.get(i2).copied().unwrap_or(0.0) - ax.get(i2).copied().unwrap_or(0.0)).max(0.0);
        let t = slack / rate;
        if first_met(best, t, rate) {
            best = Some((k2, t, rate));
        }
    }
    best.filter(|(_, t, _)| *t < stop).map(|(k2, _, _)| k2)
}

/// Where an LP's answer is on its way from the last posture's vertex to
/// this posture's: every `<=` row's slack at the start of the current
/// segment, whose end is the latest try's answer ([`repair`]).
#[derive(Clone, Debug)]
pub struct Path {
    slack: Vec<f64>,
}

/// `<=` row `k`'s slack `b_i - a_i x` in `p`, from `ax = A x`.
fn slack(p: &StageProblem, ax: &[f64], k: usize) -> f64 {
    let i = p.n_zero + k;
    p.b.get(i).copied().unwrap_or(0.0) - ax.get(i).copied().unwrap_or(0.0)
}

impl Path {
    /// The way starts at `x` (the last posture's answer), with its slacks
    /// in this posture's problem.
    pub fn start(pr: &Prepared, x: &[f64]) -> Path {
        let ax = pr.a_times(x);
        let slack = (0..pr.p.n_nonneg)
            .map(|k| slack(pr.p, &ax, k).max(0.0))
            .collect();
        Path { slack }
    }

    /// The row not held and violated at the try's answer (`ax = A x`)
    /// that the segment from the start crosses first, and how far along
    /// (0 to 1); on a tie, the one violated most.
    fn first(
        &self,
        p: &StageProblem,
        active: &[bool],
        ax: &[f64],
        violation: &dyn Fn(usize) -> f64,
    ) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64, f64)> = None;
        for (k, (on, start)) in active.iter().zip(&self.slack).enumerate() {
            let bad = violation(k);
            if *on || bad <= 1.0 {
                continue;
            }
            let u = if *start > 0.0 {
                start / (start - slack(p, ax, k))
            } else {
                0.0
            };
            if best.is_none_or(|(_, bu, bb)| u < bu || (u == bu && bad > bb)) {
                best = Some((k, u, bad));
            }
        }
        best.map(|(k, u, _)| (k, u))
    }

    /// The start moves `u` of the way to the try's answer (`ax = A x`).
    fn advance(&mut self, p: &StageProblem, u: f64, ax: &[f64]) {
        for (k, s) in self.slack.iter_mut().enumerate() {
            *s = (*s + u * (slack(p, ax, k) - *s)).max(0.0);
        }
    }
}
