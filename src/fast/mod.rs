//! The certified fast path for the LP and QP stages of a sweep.
//!
//! A sweep's postures change smoothly, so the set of inequality rows that
//! hold with equality at the optimum (the active set) rarely changes from
//! one posture to the next. This module takes the previous posture's
//! active set and answer ([`Guess`]), solves the one equality-constrained
//! system it implies ([`kkt`]: the active rows that fix a single column are
//! eliminated with their columns; a regularised KKT matrix with iterative
//! refinement, so a degenerate LP's optimal face or a dependent row does
//! not make it singular), repairs the guess a few times where rows are
//! violated or multipliers have the wrong sign ([`active_set`]), takes a
//! QP still wrong after a few repairs (a regime change) to its dual where
//! it has the shape for it ([`dual`]), and accepts the answer only if
//! [`certify`] proves it optimal: primal residual, bound feasibility,
//! dual feasibility and complementarity, each to [`certify::TOL`].
//! Anything else is a rejection, and `solve.rs` then solves the stage
//! with Clarabel as before: the fast path can make a study faster, never
//! less exact.
//!
//! The library's single decision point is `solve::solve_posture`; this
//! module knows nothing of models, only of a lowered [`StageProblem`].

pub mod active_set;
pub mod certify;
pub mod dense;
pub mod dual;
pub mod kkt;

pub use active_set::Guess;
pub use certify::{Certificate, TOL};

use crate::lower::StageProblem;

/// A certified answer: the primal `x` and the multipliers `z` of every
/// row (0 off the active set), in Clarabel's convention
/// (`Px + q + Aᵀz = 0`, `z >= 0` on the `<=` rows), and its certificate.
#[derive(Clone, Debug)]
pub struct Certified {
    pub x: Vec<f64>,
    pub z: Vec<f64>,
    pub certificate: Certificate,
    /// Active-set repairs it took (0: the guess was right).
    pub repairs: usize,
    /// The active set of the answer, the guess for the next posture.
    pub next: Guess,
}

/// Why a guess was not certified (the posture goes to Clarabel).
#[derive(Clone, Debug, PartialEq)]
pub enum Rejected {
    /// A cone other than zero and nonnegative rows.
    NotPolyhedral,
    /// The guess belongs to a problem of another size.
    Shape,
    /// The reduced system could not be solved to its residual.
    Singular,
    /// The answer failed its certificate after the repairs allowed.
    Certificate(Certificate),
}

/// How many times a wrong guess is repaired (one violated row added, or
/// one row with a negative multiplier dropped, each time) before the
/// posture falls back.
pub const MAX_REPAIRS: usize = 40;

/// A QP's first repairs join every violated row and drop every negative
/// multiplier at once ([`active_set::repair`]); 3, 6, 12 and 40 were
/// measured, and 6 alone made no QP of the BENCHMARKS sweeps fall back.
pub const BATCH_REPAIRS: usize = 6;

/// After how many repairs a QP whose guess is still wrong goes to its dual
/// ([`dual::solve`]), where it has the dual's shape. One or two rows
/// changing (a smooth sweep) are repaired faster than the dual's setup
/// (a Householder factorisation and `Nᵀ a_i` for every weighted column,
/// about 20 µs on the pelvis); a guess wrong after several repairs is a
/// regime change, where the dual's few Newton steps replace dozens of
/// repairs. Measured on the three BENCHMARKS sweeps (QP stage time,
/// one thread, 7 interleaved runs, minimum): after 0 repairs, 50.1 /
/// 9.2 / 9.2 ms on the fine hip, axial and coarse hip sweeps; after 2,
/// 40.3 / 6.2 / 7.7; after 4, 36.0 / 6.3 / 7.4; the repairs alone, 38.1 /
/// 10.0 / 7.5.
pub const DUAL_AFTER: usize = 4;

/// Solves stage problem `p` from `guess`, repairing it at most
/// `max_repairs` times, or says why not.
pub fn solve(p: &StageProblem, guess: &Guess, max_repairs: usize) -> Result<Certified, Rejected> {
    if !p.is_polyhedral() || p.n_zero + p.n_nonneg != p.b.len() {
        return Err(Rejected::NotPolyhedral);
    }
    if guess.active.len() != p.n_nonneg || guess.x.len() != p.q.len() {
        return Err(Rejected::Shape);
    }
    let Some(prep) = kkt::Prepared::with(p, guess.order.as_ref()) else {
        return Err(Rejected::Shape);
    };
    let mut active = guess.active.clone();
    let mut x0 = guess.x.clone();
    // A QP starts from the previous multipliers as well. An LP does not:
    // at its degenerate vertices the regularised step from them moved the
    // answer off the vertex (4,449 failed certificates on the 1,001 hip
    // postures instead of 330, and repairs for most postures).
    let mut z0 = if prep.is_lp() {
        Vec::new()
    } else {
        guess.z.clone()
    };
    let mut last = Rejected::Singular;
    // An LP's way from the last posture's vertex (active_set::Path), set
    // out on at its first repair.
    let mut path: Option<active_set::Path> = None;
    // A QP of the dual's shape goes to its dual, from the multipliers of
    // the last guess: where its guess is still wrong after the first
    // repairs, and where the repairs cannot go on (the reduced system is
    // singular, or nothing is left to repair).
    let dual = |active: &[bool], x: &[f64], z: &[f64], repairs: usize| {
        if prep.is_lp() {
            return None;
        }
        let from = Guess {
            active: active.to_vec(),
            x: x.to_vec(),
            z: z.to_vec(),
            order: Some(prep.order()),
            reduced: None,
        };
        dual::solve(p, &from, max_repairs).map(|c| Certified {
            repairs: repairs + 1,
            ..c
        })
    };
    for repairs in 0..=max_repairs {
        // The first try is the last posture's active set: in the same
        // matrices (a load swept), its factors are the last posture's.
        let earlier = guess.reduced.as_deref().filter(|_| repairs == 0);
        let Some((f, (x, z))) = kkt::factor_reusing(&prep, &active, earlier)
            .and_then(|f| f.solve_from(&x0, &z0).map(|xz| (f, xz)))
        else {
            return dual(&active, &x0, &z0, repairs).ok_or(Rejected::Singular);
        };
        let cert = certify::check(p, &x, &z);
        if cert.passed() {
            return Ok(Certified {
                next: Guess {
                    active: active.clone(),
                    x: x.clone(),
                    z: z.clone(),
                    order: Some(prep.order()),
                    reduced: Some(std::sync::Arc::new(f.reusable(&active))),
                },
                x,
                z,
                certificate: cert,
                repairs,
            });
        }
        if repairs == DUAL_AFTER {
            if let Some(c) = dual(&active, &x, &z, repairs) {
                return Ok(c);
            }
        }
        let batch = !prep.is_lp() && repairs < BATCH_REPAIRS;
        let way = prep
            .is_lp()
            .then(|| &mut *path.get_or_insert_with(|| active_set::Path::start(&prep, &guess.x)));
        if !active_set::repair(&f, &mut active, &x, &z, batch, way) {
            return dual(&active, &x, &z, repairs).ok_or(Rejected::Certificate(cert));
        }
        x0 = x;
        if !prep.is_lp() {
            z0 = z;
        }
        last = Rejected::Certificate(cert);
    }
    Err(last)
}

/// How many repairs a QP with no guess ([`cold`]) may take before it goes
/// to Clarabel.
pub const COLD_REPAIRS: usize = 12;

/// A QP stage's answer with no guess to start from (a chunk's first
/// posture), or `None` (an LP, a cone, or no certificate within
/// `max_repairs`): from no `<=` row held, the minimum of the objective on
/// the equality rows alone, repaired as any wrong guess is. The first
/// repairs join every violated row and drop every negative multiplier at
/// once ([`active_set::repair`]), which is what a start with nothing held
/// needs. Measured over every study in examples/ and the BENCHMARKS
/// sweeps: 28 of 34 chunk starts certified, most after 1 or 9 repairs
/// (0.2-0.9 ms, against 1.2 ms for Clarabel's QP and 0.3-0.5 ms more to
/// read its active set); the 6 others needed 15-35 and go to Clarabel
/// after 12. An LP has no such start: with nothing held its reduced
/// problem is unbounded.
pub fn cold(p: &StageProblem, max_repairs: usize) -> Option<Certified> {
    if p.kind != crate::lower::ProblemKind::QP {
        return None;
    }
    let start = Guess {
        active: vec![false; p.n_nonneg],
        x: vec![0.0; p.q.len()],
        z: Vec::new(),
        order: None,
        reduced: None,
    };
    solve(p, &start, max_repairs).ok()
}

/// How many rows [`vertex`] holds at most on its way to a vertex.
pub const VERTEX_TRIES: usize = 512;

/// Moves a certified LP answer to a vertex of its optimal face, for a
/// better guess at the next posture. An interior-point answer (Clarabel's,
/// polished) sits inside a degenerate LP's optimal face: on the pelvis hip
/// sweep 56-82 root columns against 30 held rows, so every later posture
/// solved the larger regularised system and needed repairs. Here the
/// answer moves along a direction of the face (the null space of the held
/// rows, [`kkt::Factor::face_directions`], on which the objective is
/// constant since the answer is dual feasible) until a row not held
/// becomes tight (the ratio test); that row is held, and so on, at most
/// `tries` times, until no direction is left: a vertex. The directions
/// are found once and updated as rows are held ([`Face`]): on the hip
/// sweep this took a chunk's first LP from 10 ms to 3 ms, against one
/// echelon form of the held rows per step before. A nondegenerate
/// vertex's system is square (one LU of the held rows, [`kkt`]); the
/// pelvis's are degenerate (25-27 roots on 30 kept rows) and go through the
/// regularised KKT matrix, which stays consistent when the next posture
/// moves the dependent rows apart. Only the vertex reached is solved and
/// certified; where that fails the answer is returned as it came. A QP's
/// answer is returned as it is.
pub fn vertex(p: &StageProblem, c: Certified, tries: usize) -> Certified {
    let Some(prep) = kkt::Prepared::with(p, c.next.order.as_ref()) else {
        return c;
    };
    if !prep.is_lp() {
        return c;
    }
    // Each step keeps the held rows and meets one more exactly, and the
    // multipliers stay valid (the new row's is 0): the answer stays
    // optimal, so only the vertex reached is solved and certified.
    let Some((active, x)) = walk(&prep, &c.next.active, &c.x, tries) else {
        return c;
    };
    let Some((f, (x, z))) = kkt::factor(&prep, &active).and_then(|f| f.solve(&x).map(|xz| (f, xz)))
    else {
        return c;
    };
    let cert = certify::check(p, &x, &z);
    if !cert.passed() {
        return c;
    }
    let reduced = Some(std::sync::Arc::new(f.reusable(&active)));
    Certified {
        next: Guess {
            active,
            x: x.clone(),
            z: z.clone(),
            order: Some(prep.order()),
            reduced,
        },
        x,
        z,
        certificate: cert,
        repairs: c.repairs,
    }
}

/// From `x`, holding the rows of `active`, along the face they leave to a
/// vertex (at most `tries` rows met): the rows then held and the point
/// reached; `None` when no row was met.
fn walk(
    prep: &kkt::Prepared,
    active: &[bool],
    x: &[f64],
    tries: usize,
) -> Option<(Vec<bool>, Vec<f64>)> {
    let mut face = kkt::reduce(prep, active, false).map(|f| Face::new(prep, &f))?;
    let mut active = active.to_vec();
    let mut x = x.to_vec();
    let mut held = 0;
    for _ in 0..tries {
        let Some(k) = face.step(prep, &active, &mut x) else {
            break;
        };
        if let Some(on) = active.get_mut(k) {
            *on = true;
        }
        held += 1;
    }
    (held > 0).then_some((active, x))
}

/// The next posture's guess from an interior-point answer `(x, s, z)` of
/// `p` (Clarabel's, at a chunk's first posture): the guess [`polish`]'s
/// certified answer leaves, or where there is none the active set read
/// from the point ([`active_set::from_interior`]).
pub fn from_interior(p: &StageProblem, x: &[f64], s: &[f64], z: &[f64], tries: usize) -> Guess {
    match polish(p, x, s, z, tries) {
        Ok(c) => c.next,
        Err(g) => g,
    }
}

/// An interior-point answer `(x, s, z)` of `p` (Clarabel's) made exact:
/// its active set ([`active_set::from_interior`]) certified at this
/// posture where that works, an LP's at a vertex ([`vertex`]); where it
/// does not, the active set read from the point, as a guess.
///
/// An LP's answer is first walked to a vertex from where it is, holding
/// the rows it guesses active, and solved and repaired there: a vertex's
/// system is the small one (blocks of the order of the held rows), while
/// the face Clarabel's answer lies in takes the LU of the whole KKT matrix
/// (order 113 on the pelvis, 3 repairs on most hip chunks: 6 ms, against
/// Clarabel's own 1.2 ms). The walk's point is only a start; the
/// certificate decides, and where the vertex fails the face is solved as
/// before.
pub fn polish(
    p: &StageProblem,
    x: &[f64],
    s: &[f64],
    z: &[f64],
    tries: usize,
) -> Result<Certified, Guess> {
    let g = active_set::from_interior(p, x, s, z);
    let at_vertex = kkt::Prepared::new(p)
        .filter(kkt::Prepared::is_lp)
        .and_then(|prep| {
            let (active, x) = walk(&prep, &g.active, &g.x, tries)?;
            let start = Guess {
                active,
                x,
                z: Vec::new(),
                order: Some(prep.order()),
                reduced: None,
            };
            solve(p, &start, MAX_REPAIRS).ok()
        });
    let certified = at_vertex.or_else(|| solve(p, &g, MAX_REPAIRS).ok());
    match certified {
        Some(c) => Ok(vertex(p, c, tries)),
        None => Err(g),
    }
}

/// The optimal face [`vertex`] walks on: a basis of the directions that
/// keep the held rows (their null space, from one echelon form of the
/// rows at the start) and what each does to every row, `A d`. When a step
/// meets a new row, the direction taken leaves the basis and is
/// subtracted from the others so that they keep the new row too (one
/// update of the basis, not a new echelon form per row held).
struct Face {
    dirs: Vec<(Vec<f64>, Vec<f64>)>,
    /// Below this, a direction's `A d` is rounding: it moves no row.
    tiny: f64,
}

impl Face {
    fn new(prep: &kkt::Prepared, f: &kkt::Factor) -> Face {
        let dirs: Vec<(Vec<f64>, Vec<f64>)> = f
            .face_directions()
            .map(|d| {
                let ad = prep.a_times(&d);
                (d, ad)
            })
            .collect();
        let big = dirs
            .iter()
            .flat_map(|(_, ad)| ad.iter())
            .fold(0.0f64, |a, v| a.max(v.abs()));
        Face {
            dirs,
            tiny: 1e-12 * big,
        }
    }

    /// One step along the face from `x`: the first direction (either
    /// sign) that meets a row not held, moved along until it does; `x`
    /// moves there and the row (`k` among the `<=` rows) is returned.
    fn step(&mut self, prep: &kkt::Prepared, active: &[bool], x: &mut [f64]) -> Option<usize> {
        let p = prep.p;
        let ax = prep.a_times(x);
        let (j, k, sign, t) = self.dirs.iter().enumerate().find_map(|(j, (_, adx))| {
            let amax = adx.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if amax <= self.tiny {
                return None;
            }
            let mut step: Option<(usize, f64, f64)> = None;
            for sign in [1.0, -1.0] {
                for (k, on) in active.iter().enumerate() {
                    let i = p.n_zero + k;
                    let rate = sign * adx.get(i).copied().unwrap_or(0.0);
                    if *on || rate <= 1e-9 * amax {
                        continue;
                    }
                    let slack =
                        p.b.get(i).copied().unwrap_or(0.0) - ax.get(i).copied().unwrap_or(0.0);
                    let t = slack.max(0.0) / rate;
                    if step.is_none_or(|(_, _, best)| t < best) {
                        step = Some((k, sign, t));
                    }
                }
            }
            step.map(|(k, sign, t)| (j, k, sign, t))
        })?;
        let (dx, adx) = self.dirs.remove(j);
        for (e, d) in x.iter_mut().zip(&dx) {
            *e += sign * t * d;
        }
        // The other directions keep row k from now on.
        let i = p.n_zero + k;
        let pivot = adx.get(i).copied().unwrap_or(0.0);
        for (d, ad) in &mut self.dirs {
            let r = ad.get(i).copied().unwrap_or(0.0) / pivot;
            if r != 0.0 && r.is_finite() {
                d.iter_mut().zip(&dx).for_each(|(e, v)| *e -= r * v);
                ad.iter_mut().zip(&adx).for_each(|(e, v)| *e -= r * v);
            }
            if let Some(e) = ad.get_mut(i) {
                *e = 0.0;
            }
        }
        Some(k)
    }
}
