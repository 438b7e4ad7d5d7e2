//! The Clarabel backend: runs the stages in order at one posture, maps every
//! solver status to the project's own outcome, and explains failures in
//! named rows and columns.

use crate::diagnostic::Diagnostic;
use crate::eval::Env;
use crate::lower::{
    lower_stage, lower_stage_in, posture, Layout, Lowered, ProblemKind, RowKind, StageProblem,
};
use crate::model::*;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
};
use std::time::Instant;

#[derive(Clone, Debug, serde::Serialize)]
pub struct StageOutcome {
    pub name: String,
    pub kind: ProblemKind,
    pub status: String,
    /// In the objective's report unit (MPa, MPa², N, N²).
    pub objective: f64,
    pub unit: String,
    pub iterations: u32,
    pub solve_time_s: f64,
    /// The constraints that hold with equality and have a multiplier.
    pub binding: Vec<Binding>,
    /// Which solver gave the answer.
    #[serde(skip)]
    pub path: Path,
    /// The answer passed the certificate of optimality of [`crate::fast`]
    /// (`fast::TOL`): found on the fast path, polished from Clarabel's
    /// point ([`crate::fast::polish`]: a study's first posture or fallback,
    /// a posture solved alone), or Clarabel's own (a conic stage).
    #[serde(skip)]
    pub certified: bool,
}

/// How a stage was solved at a posture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Path {
    /// By Clarabel, with no guess to try (a first posture, a conic stage).
    #[default]
    Clarabel,
    /// By the fast path ([`crate::fast`]), its answer certified.
    Certified,
    /// The fast path's certificate failed; Clarabel solved it.
    Fallback,
}

/// A constraint that decides a stage's answer: the change of the stage's
/// objective (in its report unit) per unit of relaxing the constraint.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Binding {
    pub constraint: String,
    pub multiplier: f64,
    pub unit: String,
    #[serde(skip)]
    pub kind: Option<RowKind>,
}

/// The answer at one posture: the last stage's forces and every stage's
/// outcome.
#[derive(Clone, Debug)]
pub struct Solution {
    pub params: Vec<f64>,
    pub stages: Vec<StageOutcome>,
    /// Tension of each element in N.
    pub forces: Vec<f64>,
    /// Stress of each element in MPa, where it has a pcsa.
    pub stresses: Vec<Option<f64>>,
    /// Force over `fmax` (an actuator's: its control), where it has one.
    pub activations: Vec<Option<f64>>,
    /// Reaction components of each joint along its axes, in N.
    pub joints: Vec<[f64; 3]>,
    /// Reaction moment of each hinge or weld joint about its axes, N*m.
    pub moments: Vec<Option<[f64; 3]>>,
    /// Net moment of each joint with a distal side, along its axes, N*m
    /// (see `crate::netmoment`).
    pub net_moments: Vec<Option<[f64; 3]>>,
    /// The last stage's sensitivity to each load: objective change (report
    /// unit) per newton of the load along its own force.
    pub load_sensitivity: Vec<Option<(f64, String)>>,
    /// Largest equilibrium row residual, recomputed unscaled (N, N*m).
    pub residual: f64,
    pub warnings: Vec<Diagnostic>,
}

impl Solution {
    /// Tension of element `e` in N (0 for an id outside this solution).
    pub fn force(&self, e: ElemId) -> f64 {
        self.forces.get(e.idx()).copied().unwrap_or(0.0)
    }

    /// Force over `fmax` of element `e` (an actuator's control).
    pub fn activation(&self, e: ElemId) -> Option<f64> {
        self.activations.get(e.idx()).copied().flatten()
    }

    /// Reaction moment of joint `j` in N*m; `None` for a ball joint.
    pub fn moment(&self, j: JointId) -> Option<[f64; 3]> {
        self.moments.get(j.idx()).copied().flatten()
    }

    /// Net moment of joint `j` along its axes in N*m, where it has a
    /// distal side.
    pub fn net_moment(&self, j: JointId) -> Option<[f64; 3]> {
        self.net_moments.get(j.idx()).copied().flatten()
    }

    /// Stress of element `e` in MPa; `None` without a pcsa.
    pub fn stress(&self, e: ElemId) -> Option<f64> {
        self.stresses.get(e.idx()).copied().flatten()
    }
}

/// A failure at one posture: diagnostics and the exit code class.
#[derive(Clone, Debug)]
pub struct Failure {
    pub diags: Vec<Diagnostic>,
    /// True for solver failures (exit 3), false for model errors (exit 1).
    pub solver: bool,
}

impl Solvers {
    /// The solvers of one posture (`pelv solve`, `pelv test`, `pelv diff`):
    /// Clarabel, its LP and QP answers polished, so that a posture solved
    /// alone gives a study's answer at a chunk's first posture.
    pub fn single(max_iter: Option<u32>) -> Solvers {
        Solvers {
            max_iter,
            polish: true,
            ..Solvers::default()
        }
    }
}

pub fn settings() -> DefaultSettings<f64> {
    settings_with(None)
}

/// Settings with an iteration limit other than the default 200.
pub fn settings_with(max_iter: Option<u32>) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(max_iter.unwrap_or(200))
        .build()
        .unwrap_or_default()
}

/// The settings for one stage: Clarabel's defaults, with tighter
/// tolerances where the stage has a second-order or power cone. A sum of
/// powers is flat near its minimum, so the default gap (1e-8) leaves the
/// forces accurate to only about 1e-4; 1e-11 brings them to 1e-6. Where
/// Clarabel cannot reach that (larger models), its "reduced" tolerances,
/// here Clarabel's own defaults, still hold: such an answer is as good as
/// any other stage's `solved` (see [`conic_solved`]).
pub fn stage_settings(p: &StageProblem, max_iter: Option<u32>) -> DefaultSettings<f64> {
    let mut s = settings_with(max_iter);
    if p.kind == ProblemKind::Conic {
        let d = settings_with(max_iter);
        s.tol_gap_abs = 1e-11;
        s.tol_gap_rel = 1e-11;
        s.tol_feas = 1e-11;
        s.tol_ktratio = 1e-9;
        s.reduced_tol_gap_abs = d.tol_gap_abs;
        s.reduced_tol_gap_rel = d.tol_gap_rel;
        s.reduced_tol_feas = d.tol_feas;
        s.reduced_tol_ktratio = d.tol_ktratio;
    }
    s
}

/// [`stage_settings`] with LP and QP stages solved to a gap and
/// feasibility of `gap` where given ([`Solvers::gap`]), Clarabel's own
/// tolerances kept as the "reduced" ones it may stop at.
fn solver_settings(
    p: &StageProblem,
    max_iter: Option<u32>,
    gap: Option<f64>,
) -> DefaultSettings<f64> {
    let mut s = stage_settings(p, max_iter);
    if let (Some(g), false) = (gap, p.kind == ProblemKind::Conic) {
        s.reduced_tol_gap_abs = s.tol_gap_abs;
        s.reduced_tol_gap_rel = s.tol_gap_rel;
        s.reduced_tol_feas = s.tol_feas;
        s.tol_gap_abs = g;
        s.tol_gap_rel = g;
        s.tol_feas = g;
    }
    s
}

/// A conic stage's `AlmostSolved` met Clarabel's default tolerances (the
/// reduced ones of [`stage_settings`]): it is `solved` as an LP or QP
/// stage at those tolerances would be.
fn conic_solved(p: &StageProblem, status: SolverStatus) -> SolverStatus {
    if p.kind == ProblemKind::Conic && status == SolverStatus::AlmostSolved {
        SolverStatus::Solved
    } else {
        status
    }
}

/// One reusable solver per stage, for sweeps.
#[derive(Default)]
pub struct Solvers {
    pub slots: Vec<Option<DefaultSolver<f64>>>,
    pub rebuilds: usize,
    pub updates: usize,
    /// Clarabel's iteration limit; `None` keeps pelv's default (200).
    pub max_iter: Option<u32>,
    /// Leave out of an infeasibility explanation how far each bound would
    /// have to move (one small LP per bound): a study's postures are
    /// explained briefly, and only its first failure in full.
    pub brief: bool,
    /// Try the certified fast path ([`crate::fast`]) on LP and QP stages
    /// before Clarabel (a study's sweeps).
    pub fast: bool,
    /// Polish Clarabel's answer of an LP or QP stage ([`crate::fast::polish`])
    /// and give the certified answer where there is one, as a study does
    /// at a chunk's first posture (implied by `fast`).
    pub polish: bool,
    /// Per stage: the active set and answer the fast path starts from.
    pub guesses: Vec<Option<crate::fast::Guess>>,
    /// Stage solves answered by the fast path with a passed certificate.
    pub certified: usize,
    /// Stage solves whose guess failed its certificate (Clarabel solved them).
    pub fallbacks: usize,
    /// Repairs of a wrong guess before falling back; `None` keeps
    /// [`crate::fast::MAX_REPAIRS`].
    pub max_repairs: Option<usize>,
    /// Rows [`crate::fast::vertex`] holds at most on its way from a
    /// polished Clarabel answer to a vertex; `None` keeps
    /// [`crate::fast::VERTEX_TRIES`].
    pub vertex_tries: Option<usize>,
    /// Per stage: its problem as last lowered, refilled with the numbers
    /// of the next posture ([`lower_stage_in`]).
    pub lowered: Vec<Option<Lowered>>,
    /// Clarabel's gap and feasibility tolerances for LP and QP stages
    /// ([`solver_settings`]);
    /// `None` keeps Clarabel's (1e-8). Where Clarabel cannot reach a
    /// tighter one, its answer at 1e-8 still counts (its "reduced"
    /// tolerances). A reference solve that other answers are checked
    /// against sets it: in a two-stage model, stage 1's optimum at 1e-8
    /// moves stage 2's bound, and stage 2's optimum by up to 1e-6.
    pub gap: Option<f64>,
}

fn get_solver<'a>(
    slot: &'a mut Option<DefaultSolver<f64>>,
    p: &StageProblem,
    counts: (&mut usize, &mut usize),
    reuse: bool,
    (max_iter, gap): (Option<u32>, Option<f64>),
) -> Result<&'a mut DefaultSolver<f64>, String> {
    let cones = cones(p);
    let can_update = reuse
        && slot.as_ref().is_some_and(|s| s.is_data_update_allowed())
        && slot.as_mut().is_some_and(|s| {
            s.update_P(&p.p.nzval).is_ok()
                && s.update_q(&p.q).is_ok()
                && s.update_A(&p.a.nzval).is_ok()
                && s.update_b(&p.b).is_ok()
        });
    if can_update {
        *counts.1 += 1;
    } else {
        *counts.0 += 1;
        let settings = solver_settings(p, max_iter, gap);
        let s = DefaultSolver::new(&p.p, &p.q, &p.a, &p.b, &cones, settings)
            .map_err(|e| e.to_string())?;
        *slot = Some(s);
    }
    slot.as_mut().ok_or_else(|| "no solver".to_string())
}

pub fn cones(p: &StageProblem) -> Vec<clarabel::solver::SupportedConeT<f64>> {
    p.cones.iter().map(|c| c.to_clarabel()).collect()
}

fn status_word(s: SolverStatus) -> &'static str {
    match s {
        SolverStatus::Solved => "solved",
        SolverStatus::AlmostSolved => "almost_solved",
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => "infeasible",
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => "unbounded",
        SolverStatus::MaxIterations | SolverStatus::MaxTime => "iteration_limit",
        SolverStatus::NumericalError | SolverStatus::InsufficientProgress => "stalled",
        SolverStatus::Unsolved | SolverStatus::CallbackTerminated => "not_solved",
    }
}

fn comp_words(comp: u8) -> &'static str {
    match comp {
        0 => "force along x",
        1 => "force along y",
        2 => "force along z",
        3 => "moment about x",
        4 => "moment about y",
        _ => "moment about z",
    }
}

/// How far relaxing the inequality row `row` alone goes towards
/// feasibility: the smallest `t >= 0` with row `a_i x <= b_i + t` and every
/// other row of the stage as it is, from one small LP (`min t`, the
/// stage's objective dropped). `Some(None)` when no `t` helps (another row
/// must move too), `None` when the LP gives no clear answer.
fn relax_alone(p: &StageProblem, row: usize) -> Option<Option<f64>> {
    use clarabel::algebra::CscMatrix;
    let (m, n) = (p.rows.len(), p.cols.len());
    // Only a row of the nonnegative block is a plain `<=`.
    if row < p.n_zero || row >= p.n_zero + p.n_nonneg || row >= m {
        return None;
    }
    let mut colptr = p.a.colptr.clone();
    let mut rowval = p.a.rowval.clone();
    let mut nzval = p.a.nzval.clone();
    // The column of t: -1 in `row` (the row becomes `a_i x - t <= b_i`)
    // and in a new last row `-t <= 0`.
    rowval.extend([row, m]);
    nzval.extend([-1.0, -1.0]);
    colptr.push(rowval.len());
    let a = CscMatrix::new(m + 1, n + 1, colptr, rowval, nzval);
    let pm = CscMatrix::zeros((n + 1, n + 1));
    let mut q = vec![0.0; n + 1];
    if let Some(x) = q.last_mut() {
        *x = 1.0;
    }
    let mut b = p.b.clone();
    b.push(0.0);
    // The stage's cones, then one more nonnegative row for `-t <= 0`.
    let mut cones = cones(p);
    cones.push(clarabel::solver::SupportedConeT::NonnegativeConeT(1));
    let mut solver = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings()).ok()?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved => solver.solution.x.last().map(|t| Some(t.max(0.0))),
        SolverStatus::PrimalInfeasible => Some(None),
        SolverStatus::AlmostSolved
        | SolverStatus::AlmostPrimalInfeasible
        | SolverStatus::DualInfeasible
        | SolverStatus::AlmostDualInfeasible
        | SolverStatus::MaxIterations
        | SolverStatus::MaxTime
        | SolverStatus::NumericalError
        | SolverStatus::InsufficientProgress
        | SolverStatus::Unsolved
        | SolverStatus::CallbackTerminated => None,
    }
}

/// What relaxing one bound row would take, in the bound's own unit (N, or
/// MPa for a stress). An inequality is relaxed alone by [`relax_alone`];
/// for an `==` bound the certificate gives a necessary amount: with
/// `A'z = 0` and `b'z < 0`, moving `b_i` by `d` changes `b'z` by `z_i d`,
/// so the proof holds until `|d| >= -b'z / |z_i|`.
fn relax_words(lay: &Layout, p: &StageProblem, row: usize, z_i: f64, bz: f64) -> Option<String> {
    let r = p.rows.get(row)?;
    if !matches!(r.kind, RowKind::Bound(_) | RowKind::StageBound(_)) {
        return None;
    }
    // SI per unit of the row, and SI per unit of the words (MPa, N, N*m).
    let (scale, words, factor) = row_unit(p, lay, row);
    let unit = scale / factor;
    if row >= p.n_zero {
        let how = if r.name.contains(" <= ") {
            "raising its upper limit"
        } else {
            "lowering its lower limit"
        };
        return match relax_alone(p, row)? {
            Some(t) => Some(format!(
                "{how} by {} {words} would make the stage feasible",
                crate::report::fmt_sig(t * unit)
            )),
            None => Some("relaxing it alone cannot make the stage feasible".to_string()),
        };
    }
    if z_i == 0.0 || bz >= 0.0 {
        return None;
    }
    let d = -bz / z_i.abs() * unit;
    Some(format!(
        "its value must move by at least {} {words}",
        crate::report::fmt_sig(d)
    ))
}

/// Names the rows an infeasibility certificate puts weight on: the bounds
/// and couples first, strongest first, each with what relaxing it would
/// take, then the balance rows and the rest. Rows are compared by their
/// share of the certificate's combination `A'z = 0`, `|z_i|` times the
/// row's largest coefficient, which does not depend on how a row is
/// scaled, so a bound row in MPa and a moment row in N*m compare fairly.
fn explain_infeasible(
    model: &Model,
    lay: &Layout,
    p: &StageProblem,
    z: &[f64],
    relax: bool,
) -> Diagnostic {
    // Clarabel's certificate has `b'z < 0`; take the sign that gives it.
    let bz: f64 = p.b.iter().zip(z).map(|(b, z)| b * z).sum();
    let flip = if bz > 0.0 { -1.0 } else { 1.0 };
    let bz = flip * bz;
    let mut row_max = vec![0.0f64; p.rows.len()];
    for c in 0..p.a.n {
        let a = p.a.colptr.get(c).copied().unwrap_or(0);
        let b = p.a.colptr.get(c + 1).copied().unwrap_or(a);
        for k in a..b {
            if let (Some(&r), Some(&v)) = (p.a.rowval.get(k), p.a.nzval.get(k)) {
                if let Some(m) = row_max.get_mut(r) {
                    *m = m.max(v.abs());
                }
            }
        }
    }
    let weight = |i: usize, v: f64| v.abs() * row_max.get(i).copied().unwrap_or(0.0);
    let wmax = z
        .iter()
        .enumerate()
        .fold(0.0f64, |a, (i, v)| a.max(weight(i, *v)));
    let mut rows: Vec<(usize, f64)> = z
        .iter()
        .enumerate()
        .filter(|(i, _)| p.rows.get(*i).is_some_and(|r| r.kind != RowKind::Aux))
        .map(|(i, v)| (i, weight(i, *v)))
        .filter(|(_, w)| wmax > 0.0 && *w > 1e-4 * wmax)
        .collect();
    // Bounds and couples are what a modeller can change: they go first.
    let rank = |i: usize| match p.rows.get(i).map(|r| r.kind) {
        Some(
            RowKind::Bound(_)
            | RowKind::StageBound(_)
            | RowKind::Couple
            | RowKind::ConeBound { .. }
            | RowKind::Criteria { .. },
        ) => 0,
        Some(RowKind::Equilibrium { .. }) => 1,
        _ => 2,
    };
    rows.sort_by(|a, b| rank(a.0).cmp(&rank(b.0)).then(b.1.total_cmp(&a.1)));
    let is_eq = |i: usize| rank(i) == 1;
    let n_named = rows.iter().filter(|(i, _)| rank(*i) == 0).count();
    rows.truncate(8.max(n_named.min(12)));
    // Always an equilibrium row: the link is the explanation.
    if !rows.iter().any(|(i, _)| is_eq(*i)) {
        let strongest_eq = z
            .iter()
            .enumerate()
            .filter(|(i, v)| is_eq(*i) && v.abs() > 0.0)
            .max_by(|a, b| weight(a.0, *a.1).total_cmp(&weight(b.0, *b.1)));
        if let Some((i, v)) = strongest_eq {
            if rows.len() >= 8 {
                rows.pop();
            }
            rows.push((i, weight(i, *v)));
        }
    }
    let stage = &model.stages[p.stage];
    let mut eq_words = Vec::new();
    let mut bound_words = Vec::new();
    let mut d = Diagnostic::error(
        "E0501",
        format!("stage `{}` is infeasible at this posture", p.name),
        stage.span,
    )
    .with_label("no forces satisfy all of its equations and bounds");
    // At most this many relaxation LPs, for the strongest bounds.
    let mut relax_left = if relax { 6 } else { 0 };
    for &(i, _) in &rows {
        let Some(r) = p.rows.get(i) else { continue };
        let msg = match r.kind {
            RowKind::Equilibrium { body, comp } => {
                let w = format!(
                    "link `{}`: {} cannot be balanced",
                    model.bodies[body].name,
                    comp_words(comp)
                );
                eq_words.push(w.clone());
                w
            }
            RowKind::Couple => {
                bound_words.push(format!("`{}`", r.name));
                format!("this couple ({})", r.name)
            }
            RowKind::Bound(_) | RowKind::StageBound(_) => {
                let zi = z.get(i).copied().unwrap_or(0.0) * flip;
                let words = if relax_left > 0 {
                    relax_left -= 1;
                    relax_words(lay, p, i, zi, bz)
                } else {
                    None
                };
                match words {
                    Some(w) => {
                        bound_words.push(format!("`{}`: {w}", r.name));
                        format!("this bound ({}): {w}", r.name)
                    }
                    None => {
                        bound_words.push(format!("`{}`", r.name));
                        format!("this bound ({})", r.name)
                    }
                }
            }
            RowKind::NonNeg(e) => {
                format!("`{}` can only pull (tension >= 0)", model.elements[e].name)
            }
            RowKind::Epigraph(e) => format!("the stage's max over `{}`", model.elements[e].name),
            RowKind::EpigraphJoint(j) => {
                format!("the stage's max over `{}`", model.joints[j].name)
            }
            RowKind::Hinge(j) => format!(
                "hinge `{}` carries no moment about its axis",
                model.joints[j].name
            ),
            RowKind::Twist { joint, .. } => format!(
                "joint `{}` does no work on its motion ({})",
                model.joints[joint].name, r.name
            ),
            RowKind::ConeBound { .. } | RowKind::Criteria { .. } => {
                bound_words.push(format!("`{}`", r.name));
                format!("this bound ({})", r.name)
            }
            RowKind::Aux => format!("this row ({})", r.name),
        };
        d = d.with_secondary(r.span, msg);
    }
    let conflicting: Vec<String> = rows
        .iter()
        .filter_map(|(i, _)| p.rows.get(*i).map(|r| r.name.clone()))
        .collect();
    let mut help = format!("the conflicting rows are: {}", conflicting.join(", "));
    if !bound_words.is_empty() {
        help = format!(
            "the bounds and couples in the conflict, strongest first: {}; {help}",
            bound_words.join("; ")
        );
    }
    if let Some(w) = eq_words.first() {
        help = format!("{w}; {help}");
    }
    d.with_help(help)
}

fn explain_unbounded(model: &Model, p: &StageProblem, x: &[f64]) -> Diagnostic {
    let xmax = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut d = Diagnostic::error(
        "E0502",
        format!("stage `{}` is unbounded", p.name),
        model.stages[p.stage].span,
    )
    .with_label("its objective can decrease without limit");
    let mut names = Vec::new();
    for (i, v) in x.iter().enumerate() {
        if xmax > 0.0 && v.abs() > 1e-4 * xmax {
            if let Some(c) = p.cols.get(i) {
                names.push(c.name.clone());
                if names.len() <= 8 {
                    d = d.with_secondary(c.span, format!("`{}` can grow without limit", c.name));
                }
            }
        }
    }
    d.with_help(format!("bound these columns: {}", names.join(", ")))
}

/// Runs every stage at the posture `env`, with a study's extra `bounds`.
pub fn solve_posture(
    model: &Model,
    lay: &Layout,
    env: Env,
    bounds: &[Bound],
    solvers: &mut Solvers,
    reuse: bool,
) -> Result<Solution, Failure> {
    let mut diags = Vec::new();
    let (mut nums, scaled) = posture(model, lay, env, &mut diags);
    let at = scaled.as_ref().unwrap_or(lay);
    if diags.iter().any(Diagnostic::is_error) {
        return Err(Failure {
            diags,
            solver: false,
        });
    }
    if solvers.slots.len() < model.stages.len() {
        solvers.slots.resize_with(model.stages.len(), || None);
    }
    if solvers.lowered.len() < model.stages.len() {
        solvers.lowered.resize_with(model.stages.len(), || None);
    }
    // A guess for every stage, so that a certified first posture (a QP's
    // cold start) leaves its guess as Clarabel's does.
    if solvers.guesses.len() < model.stages.len() {
        solvers.guesses.resize(model.stages.len(), None);
    }
    // The lowered problems are lent out while the stages borrow them, and
    // given back before anything else reads them.
    let mut lowered = std::mem::take(&mut solvers.lowered);
    let done = stages_at(
        model,
        at,
        &mut nums,
        bounds,
        (solvers, &mut lowered),
        reuse,
        diags,
    );
    solvers.lowered = lowered;
    match done? {
        Stages::Done {
            stages,
            warnings,
            last_x,
            load_sens,
        } => posture_solution(model, at, &nums, &last_x, stages, warnings, load_sens),
        Stages::Stalled(idx) => {
            // A fresh solver sometimes succeeds where an updated one stalled.
            if let Some(slot) = solvers.slots.get_mut(idx) {
                *slot = None;
            }
            solve_posture(model, lay, nums.env, bounds, solvers, false)
        }
    }
}

/// Where the stages of a posture got to.
enum Stages {
    Done {
        stages: Vec<StageOutcome>,
        warnings: Vec<Diagnostic>,
        last_x: Vec<f64>,
        load_sens: Vec<Option<(f64, String)>>,
    },
    /// Stage `idx`'s updated solver stalled: the posture is solved again
    /// with fresh solvers.
    Stalled(usize),
}

/// Lowers and solves every stage in order at the posture `nums` (each
/// stage's optimum goes into `nums.env` for the stages after it): the fast
/// path first, Clarabel where it has no certified answer. A failure
/// carries `diags`, the posture's own, with its own.
fn stages_at(
    model: &Model,
    lay: &Layout,
    nums: &mut crate::lower::Numbers,
    bounds: &[Bound],
    (solvers, lowered): (&mut Solvers, &mut [Option<Lowered>]),
    reuse: bool,
    mut diags: Vec<Diagnostic>,
) -> Result<Stages, Failure> {
    let mut stages = Vec::new();
    let mut warnings = Vec::new();
    let mut last_x: Vec<f64> = Vec::new();
    let mut load_sens = Vec::new();
    for (s, stage) in model.stages.iter() {
        let mut spare = None;
        let slot = lowered.get_mut(s.idx()).unwrap_or(&mut spare);
        let p = lower_stage_in(model, lay, nums, s, bounds, &mut diags, slot);
        if diags.iter().any(Diagnostic::is_error) {
            return Err(Failure {
                diags,
                solver: false,
            });
        }
        let t0 = Instant::now();
        let answer = match certified(p, s.idx(), solvers) {
            Ok(a) => a,
            Err(path) => {
                match clarabel_stage(model, lay, p, (s.idx(), stage), solvers, reuse, path) {
                    Clarabel::Answer(a, warning) => {
                        warnings.extend(warning);
                        a
                    }
                    Clarabel::Failed(f) => return Err(f),
                    Clarabel::Stalled => return Ok(Stages::Stalled(s.idx())),
                    Clarabel::NoSlot => continue,
                }
            }
        };
        let elapsed = t0.elapsed().as_secs_f64();
        let value = crate::lower::terms_value(lay, nums, &stage.objective.terms, &answer.x);
        let (unit, factor) = stage.objective.report_unit();
        if !value.is_finite() || answer.x.iter().any(|v| !v.is_finite()) {
            return Err(not_finite(&stage.name, stage.span, value / factor, unit));
        }
        let binding = binding_rows(p, lay, &answer.z, (unit, factor));
        if s.idx() + 1 == model.stages.len() {
            load_sens = load_sensitivity(model, lay, nums, p, &answer.z, factor);
        }
        if let Some(v) = nums.env.stages.get_mut(s.idx()) {
            *v = value;
        }
        stages.push(StageOutcome {
            name: stage.name.clone(),
            kind: p.kind,
            status: status_word(answer.status).to_string(),
            objective: value / factor,
            unit: unit.to_string(),
            iterations: answer.iterations,
            solve_time_s: elapsed,
            binding,
            path: answer.path,
            certified: answer.certified,
        });
        last_x = answer.x;
    }
    Ok(Stages::Done {
        stages,
        warnings,
        last_x,
        load_sens,
    })
}

/// A stage's answer at one posture, before it is reported.
struct StageAnswer {
    status: SolverStatus,
    x: Vec<f64>,
    z: Vec<f64>,
    iterations: u32,
    path: Path,
    /// The answer passed the fast path's certificate (on the fast path, or
    /// from Clarabel's point).
    certified: bool,
}

/// The certified fast path's answer for stage `idx`: from the guess the
/// previous posture left, or, with no guess, a QP's try from no row held
/// ([`crate::fast::cold`]), where only a certified answer counts. Else
/// the path Clarabel's answer will have: a fallback where a guess was
/// tried and rejected (counted here), Clarabel's first posture where there
/// was none.
fn certified(p: &StageProblem, idx: usize, solvers: &mut Solvers) -> Result<StageAnswer, Path> {
    if !solvers.fast {
        return Err(Path::Clarabel);
    }
    let c = match solvers.guesses.get(idx).and_then(Option::as_ref) {
        Some(g) => {
            let most = solvers.max_repairs.unwrap_or(crate::fast::MAX_REPAIRS);
            match crate::fast::solve(p, g, most) {
                Ok(c) => c,
                Err(_) => {
                    solvers.fallbacks += 1;
                    return Err(Path::Fallback);
                }
            }
        }
        None => {
            let most = crate::fast::COLD_REPAIRS;
            let most = solvers.max_repairs.map_or(most, |m| m.min(most));
            crate::fast::cold(p, most).ok_or(Path::Clarabel)?
        }
    };
    solvers.certified += 1;
    if let Some(g) = solvers.guesses.get_mut(idx) {
        *g = Some(c.next);
    }
    Ok(StageAnswer {
        status: SolverStatus::Solved,
        x: c.x,
        z: c.z,
        iterations: 0,
        path: Path::Certified,
        certified: true,
    })
}

/// What Clarabel's solve of a stage came to.
enum Clarabel {
    /// Solved (a warning where only to reduced accuracy).
    Answer(StageAnswer, Option<Diagnostic>),
    Failed(Failure),
    /// An updated solver stalled: the posture is solved again afresh.
    Stalled,
    /// The stage has no solver slot (not met: the slots are made first).
    NoSlot,
}

/// Stage `idx` by Clarabel (reusing its solver where `reuse`), its status
/// in the model's words, and the guess its answer leaves for the next
/// posture's fast path.
fn clarabel_stage(
    model: &Model,
    lay: &Layout,
    p: &StageProblem,
    (idx, stage): (usize, &Stage),
    solvers: &mut Solvers,
    reuse: bool,
    path: Path,
) -> Clarabel {
    let brief = solvers.brief;
    let max_iter = solvers.max_iter;
    let vertex_tries = solvers.vertex_tries;
    let gap = solvers.gap;
    let (rb, up) = (&mut solvers.rebuilds, &mut solvers.updates);
    let Some(slot) = solvers.slots.get_mut(idx) else {
        return Clarabel::NoSlot;
    };
    let solver = match get_solver(slot, p, (rb, up), reuse, (max_iter, gap)) {
        Ok(x) => x,
        Err(e) => {
            return Clarabel::Failed(Failure {
                diags: vec![Diagnostic::error(
                    "E0503",
                    format!("the solver rejected stage `{}`: {e}", stage.name),
                    stage.span,
                )],
                solver: true,
            })
        }
    };
    solver.solve();
    let sol = &solver.solution;
    let status = conic_solved(p, sol.status);
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Clarabel::Failed(Failure {
                diags: vec![explain_infeasible(model, lay, p, &sol.z, !brief)],
                solver: true,
            })
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            return Clarabel::Failed(Failure {
                diags: vec![explain_unbounded(model, p, &sol.x)],
                solver: true,
            })
        }
        SolverStatus::MaxIterations
        | SolverStatus::MaxTime
        | SolverStatus::NumericalError
        | SolverStatus::InsufficientProgress
        | SolverStatus::Unsolved
        | SolverStatus::CallbackTerminated => {
            if reuse {
                return Clarabel::Stalled;
            }
            // Where it stalled near the optimum of an LP or QP, the active
            // set its point suggests may be certified as the answer.
            if let Some(c) =
                certified_from_stall(p, (&sol.x, &sol.s, &sol.z), (max_iter, vertex_tries))
            {
                return certified_answer(c, (sol.iterations, path), idx, solvers);
            }
            // A stall can hide an infeasible stage: asked as a question of
            // feasibility alone, Clarabel then finds its certificate.
            if let Some(z) = infeasibility(p, max_iter) {
                return Clarabel::Failed(Failure {
                    diags: vec![explain_infeasible(model, lay, p, &z, !brief)],
                    solver: true,
                });
            }
            return Clarabel::Failed(Failure {
                diags: vec![Diagnostic::error(
                    "E0503",
                    format!(
                        "the solver stopped on stage `{}`: {} after {} iterations",
                        stage.name,
                        status_word(status),
                        sol.iterations
                    ),
                    stage.span,
                )
                .with_help("the model may be badly scaled or nearly infeasible; check bounds and lines of action, or raise the iteration limit with `--max-iter`")],
                solver: true,
            });
        }
    }
    // An LP or QP met only the reduced tolerances: where the active set
    // its point suggests is certified, that is the answer, exact.
    if status == SolverStatus::AlmostSolved {
        if let Some(c) = certified_from_stall(p, (&sol.x, &sol.s, &sol.z), (max_iter, vertex_tries))
        {
            return certified_answer(c, (sol.iterations, path), idx, solvers);
        }
    }
    let warning = (status == SolverStatus::AlmostSolved).then(|| {
        Diagnostic::warning(
            "W0003",
            format!("stage `{}` was solved to reduced accuracy", stage.name),
            stage.span,
        )
        .with_label("the solver met only its reduced tolerances")
        .with_help("the model may be badly scaled (very different pcsa values or lever arms), or a bound may leave no room, like `max(...) <= 1 * stage`, or `--max-iter` is low")
    });
    // Clarabel's answer is polished (in a study, and for a posture solved
    // alone): its active set certified at this posture (an LP's at a
    // vertex), which is the stage's answer, exact, and in a study the next
    // posture's guess. Where that fails, the answer is Clarabel's and the
    // guess its active set.
    let next = if (solvers.fast || solvers.polish) && p.is_polyhedral() {
        let tries = solvers.vertex_tries.unwrap_or(crate::fast::VERTEX_TRIES);
        match crate::fast::polish(p, &sol.x, &sol.s, &sol.z, tries) {
            Ok(c) if warning.is_none() => {
                return certified_answer(c, (sol.iterations, path), idx, solvers);
            }
            Ok(c) => solvers.fast.then_some(c.next),
            Err(g) => solvers.fast.then_some(g),
        }
    } else {
        None
    };
    // Clarabel's own answer, where it is not polished (a cone, or a failed
    // polish), passes the certificate only if it meets it as it is: a
    // conic stage is solved to a gap of 1e-11 (`stage_settings`).
    let certified =
        status == SolverStatus::Solved && crate::fast::certify::check(p, &sol.x, &sol.z).passed();
    let answer = StageAnswer {
        status,
        x: sol.x.clone(),
        z: sol.z.clone(),
        iterations: sol.iterations,
        path,
        certified,
    };
    if let Some(g) = solvers.guesses.get_mut(idx) {
        *g = next;
    }
    Clarabel::Answer(answer, warning)
}

/// Stage `idx`'s answer certified from where Clarabel stopped short (it
/// took `iterations`), and the guess it leaves for the next posture. Its
/// path stays Clarabel's (`path`: a first posture or a fallback), so that
/// a study's counts of certified and fallen-back postures stay apart.
fn certified_answer(
    c: crate::fast::Certified,
    (iterations, path): (u32, Path),
    idx: usize,
    solvers: &mut Solvers,
) -> Clarabel {
    if let Some(g) = solvers.guesses.get_mut(idx) {
        *g = solvers.fast.then_some(c.next);
    }
    Clarabel::Answer(
        StageAnswer {
            status: SolverStatus::Solved,
            x: c.x,
            z: c.z,
            iterations,
            path,
            certified: true,
        },
        None,
    )
}

/// An LP or QP stage's certified answer from the point where Clarabel
/// stopped short (stalled, out of iterations, or met only its reduced
/// tolerances) without a `--max-iter` of the user's: its active set read
/// as after a first posture ([`crate::fast::polish`]), then solved
/// and repaired by the fast path. `None` where that is not certified (the
/// stall stands).
fn certified_from_stall(
    p: &StageProblem,
    (x, s, z): (&[f64], &[f64], &[f64]),
    (max_iter, vertex_tries): (Option<u32>, Option<usize>),
) -> Option<crate::fast::Certified> {
    // With `--max-iter` the user asked for Clarabel's answer at that limit.
    if max_iter.is_some()
        || !p.is_polyhedral()
        || x.iter().chain(s).chain(z).any(|v| !v.is_finite())
    {
        return None;
    }
    let tries = vertex_tries.unwrap_or(crate::fast::VERTEX_TRIES);
    crate::fast::polish(p, x, s, z, tries).ok()
}

/// The certificate of infeasibility of `p`'s rows, where a solve of them
/// alone (no objective) finds one: `None` when they are feasible, or when
/// that solve does not say. Where it stops without saying, it is asked once
/// more without Clarabel's equilibration: on a random model whose muscles
/// were all capped at 0 N (tests/property.rs) the equilibrated solve
/// stopped after one iteration (insufficient progress) and the plain one
/// found the certificate in six.
fn infeasibility(p: &StageProblem, max_iter: Option<u32>) -> Option<Vec<f64>> {
    let n = p.q.len();
    let zero_p = clarabel::algebra::CscMatrix::<f64>::zeros((n, n));
    let ask = |settings: DefaultSettings<f64>| -> Option<(SolverStatus, Vec<f64>)> {
        let mut s =
            DefaultSolver::new(&zero_p, &vec![0.0; n], &p.a, &p.b, &cones(p), settings).ok()?;
        s.solve();
        Some((s.solution.status, s.solution.z.clone()))
    };
    let infeasible = |status: SolverStatus| {
        matches!(
            status,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
        )
    };
    let (status, z) = ask(stage_settings(p, max_iter))?;
    if infeasible(status) {
        return Some(z);
    }
    if matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return None;
    }
    let mut plain = stage_settings(p, max_iter);
    plain.equilibrate_enable = false;
    let (status, z) = ask(plain)?;
    infeasible(status).then_some(z)
}

/// The posture's solution from the last stage's answer `x`: forces,
/// reactions and moments in SI, the equilibrium residual, stresses,
/// activations and net moments, and the warnings they call for.
fn posture_solution(
    model: &Model,
    lay: &Layout,
    nums: &crate::lower::Numbers,
    last_x: &[f64],
    stages: Vec<StageOutcome>,
    mut warnings: Vec<Diagnostic>,
    load_sens: Vec<Option<(f64, String)>>,
) -> Result<Solution, Failure> {
    let ne = model.elements.len();
    let mut forces: Vec<f64> = (0..ne)
        .map(|e| {
            last_x.get(e).copied().unwrap_or(0.0) * nums.elem_scale.get(e).copied().unwrap_or(1.0)
        })
        .collect();
    let joints: Vec<[f64; 3]> = (0..model.joints.len())
        .map(|j| {
            let g = |k: usize| last_x.get(lay.joint_col(j, k)).copied().unwrap_or(0.0) * lay.f0;
            [g(0), g(1), g(2)]
        })
        .collect();
    let moments: Vec<Option<[f64; 3]>> = (0..model.joints.len())
        .map(|j| {
            let g = |k: usize| {
                lay.moment_col(j, k)
                    .map(|c| last_x.get(c).copied().unwrap_or(0.0) * lay.f0 * lay.l0)
            };
            Some([g(0)?, g(1)?, g(2)?])
        })
        .collect();
    // The residual is the solver's own solution's, before the clamp below.
    let residual = residual(lay, nums, &forces, &joints, &moments);
    // A tension is >= 0 by a row of every stage; an interior-point solver
    // meets that row only to its tolerance and can leave -1e-6 N on an
    // element at rest. Every output reads these values, so this one rule
    // keeps a negative tension out of the table, the JSON and the CSV.
    for (f, el) in forces.iter_mut().zip(model.elements.values()) {
        if *f <= 0.0 && !el.is_actuator() {
            *f = 0.0;
        }
    }
    let stresses: Vec<Option<f64>> = forces
        .iter()
        .zip(&nums.pcsa)
        .map(|(f, a)| a.map(|a| f / a / 1e6))
        .collect();
    let activations: Vec<Option<f64>> = forces
        .iter()
        .zip(&nums.fmax)
        .map(|(f, m)| m.filter(|m| *m > 0.0).map(|m| f / m))
        .collect();
    let largest = forces
        .iter()
        .chain(joints.iter().flatten())
        .fold(lay.f0, |a, f| a.max(f.abs()));
    let span = model
        .stages
        .values()
        .last()
        .map_or(crate::span::Span::GENERATED, |s| s.span);
    if let Some(w) = residual_warning(residual, largest, span) {
        warnings.push(w);
    }
    if !residual.is_finite() || !largest.is_finite() {
        let name = model.stages.values().last().map_or("", |s| s.name.as_str());
        return Err(not_finite(name, span, largest, "N"));
    }
    warnings.extend(stress_warnings(model, &nums.env, &stresses));
    let net_moments = crate::netmoment::net_moments(model, lay, nums, &joints, &moments);
    Ok(Solution {
        params: nums.env.params.clone(),
        stages,
        forces,
        stresses,
        activations,
        joints,
        moments,
        net_moments,
        load_sensitivity: load_sens,
        residual,
        warnings,
    })
}

/// E0503 for a stage whose optimum or forces overflow floating point: an
/// infinite objective is never reported as solved.
fn not_finite(stage: &str, span: crate::span::Span, value: f64, unit: &str) -> Failure {
    Failure {
        diags: vec![Diagnostic::error(
            "E0503",
            format!("stage `{stage}` has no finite optimum: it evaluates to {value} {unit}"),
            span,
        )
        .with_label("the optimum of this stage overflows floating point")
        .with_help("the loads (or lever arms) are too large to compute with; state them in their real size and units")],
        solver: true,
    }
}

/// Five significant digits, without trailing zeros.
fn round_sig(x: f64) -> f64 {
    format!("{x:.4e}").parse().unwrap_or(x)
}

/// W0007 for each element whose stress is above the model's `max_stress`:
/// a param or const of that name with the dimension of a stress states the
/// largest stress the model's muscles can bear (docs/language.md §8).
pub fn stress_warnings(
    model: &Model,
    env: &crate::eval::Env,
    stresses: &[Option<f64>],
) -> Vec<Diagnostic> {
    use crate::units::Dim;
    let declared = model
        .params
        .iter()
        .filter(|(_, p)| p.name == MAX_STRESS && p.dim == Dim::STRESS)
        .find_map(|(id, p)| Some((env.params.get(id.idx()).copied()?, p.span)))
        .or_else(|| {
            model
                .consts
                .iter()
                .filter(|(_, c)| c.name == MAX_STRESS && c.dim == Dim::STRESS)
                .find_map(|(id, c)| Some((env.consts.get(id.idx()).copied()?, c.span)))
        });
    let Some((limit_pa, limit_span)) = declared.filter(|(v, _)| v.is_finite()) else {
        return Vec::new();
    };
    let limit = limit_pa / 1e6;
    // The solver's own tolerance is not an excess.
    let slack = limit * 1e-6;
    model
        .elements
        .iter()
        .zip(stresses)
        .filter_map(|((_, e), s)| {
            let s = (*s)?;
            (s > limit + slack).then(|| {
                Diagnostic::warning(
                    "W0007",
                    format!(
                        "the stress of `{}` is {} MPa, {:.1} times the model's `{MAX_STRESS}` of {} MPa",
                        e.name,
                        round_sig(s),
                        s / limit,
                        round_sig(limit),
                    ),
                    e.span,
                )
                .with_label("this element")
                .with_secondary(limit_span, "the largest stress the model declares")
                .with_help("the model asks more of this muscle than it can give: check its pcsa, its lever arms and the loads")
            })
        })
        .collect()
}

/// W0004 when the equilibrium residual exceeds 1e-5 of the largest force
/// in play (the force scale, or the largest tension or reaction found).
pub fn residual_warning(
    residual: f64,
    largest_force: f64,
    span: crate::span::Span,
) -> Option<Diagnostic> {
    let tol = 1e-5 * largest_force.max(1.0);
    (residual > tol || residual.is_nan()).then(|| {
        Diagnostic::warning(
            "W0004",
            format!("equilibrium residual {residual:.3e} (N, N*m) is above the tolerance {tol:.1e}"),
            span,
        )
        .with_label("the residual of this stage's solution")
        .with_help("forces far above the loads (very short lever arms) lose precision; check lever arms and units")
    })
}

/// Largest |row| of the unscaled equilibrium at the solution.
pub fn residual(
    lay: &Layout,
    nums: &crate::lower::Numbers,
    forces: &[f64],
    joints: &[[f64; 3]],
    moments: &[Option<[f64; 3]>],
) -> f64 {
    let mut rows = nums.known.clone();
    for (e, bodies) in lay.elem_bodies.iter().enumerate() {
        let f = forces.get(e).copied().unwrap_or(0.0);
        for (i, b) in bodies.iter().enumerate() {
            let Some(r0) = lay.body_row(*b) else { continue };
            if let Some(c) = nums.elem_coef.get(e).and_then(|x| x.get(i)) {
                for (k, v) in c.iter().enumerate() {
                    if let Some(r) = rows.get_mut(r0 + k) {
                        *r += v * f;
                    }
                }
            }
        }
    }
    for (j, bodies) in lay.joint_bodies.iter().enumerate() {
        let rj = joints.get(j).copied().unwrap_or([0.0; 3]);
        for (i, b) in bodies.iter().enumerate() {
            let Some(r0) = lay.body_row(*b) else { continue };
            for (k, rk) in rj.iter().enumerate() {
                if let Some(c) = nums
                    .joint_coef
                    .get(j)
                    .and_then(|x| x.get(i))
                    .and_then(|x| x.get(k))
                {
                    for (m, v) in c.iter().enumerate() {
                        if let Some(r) = rows.get_mut(r0 + m) {
                            *r += v * rk;
                        }
                    }
                }
            }
        }
    }
    for (j, bodies) in lay.joint_bodies.iter().enumerate() {
        let Some(mj) = moments.get(j).copied().flatten() else {
            continue;
        };
        for (i, b) in bodies.iter().enumerate() {
            let Some(r0) = lay.body_row(*b) else { continue };
            for (k, mk) in mj.iter().enumerate() {
                if let Some(c) = nums
                    .moment_coef
                    .get(j)
                    .and_then(|x| x.get(i))
                    .and_then(|x| x.get(k))
                {
                    for (m, v) in c.iter().enumerate() {
                        if let Some(r) = rows.get_mut(r0 + m) {
                            *r += v * mk;
                        }
                    }
                }
            }
        }
    }
    rows.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// SI per scaled unit of row `i`'s right side, and the row's unit word
/// with its SI factor.
fn row_unit(p: &StageProblem, lay: &Layout, i: usize) -> (f64, String, f64) {
    let Some(r) = p.rows.get(i) else {
        return (1.0, String::new(), 1.0);
    };
    let (s, w, f) = match r.kind {
        RowKind::Equilibrium { comp, .. } if comp < 3 => (lay.f0, "N", 1.0),
        RowKind::Equilibrium { .. } => (lay.f0 * lay.l0, "N*m", 1.0),
        RowKind::Bound(t) | RowKind::StageBound(t) => match t {
            Target::Stress(_) => (lay.s0, "MPa", 1e6),
            Target::JointMoment(..) => (lay.f0 * lay.l0, "N*m", 1.0),
            Target::Activation(_) => (lay.a0, "", 1.0),
            _ => (lay.f0, "N", 1.0),
        },
        RowKind::ConeBound { .. } | RowKind::Couple => (lay.f0, "N", 1.0),
        RowKind::Hinge(_) => (lay.f0 * lay.l0, "N*m", 1.0),
        RowKind::Twist { scale, .. } if scale == lay.f0 => (scale, "N", 1.0),
        RowKind::Twist { scale, .. } => (scale, "N*m", 1.0),
        RowKind::Criteria { scale, factor, .. } => {
            // The row's name ends in the criteria's unit.
            let word = r.name.rsplit(' ').next().unwrap_or("");
            let word = if word == "1" { "" } else { word };
            return (scale, word.to_string(), factor);
        }
        RowKind::Epigraph(_) | RowKind::EpigraphJoint(_) => (p.obj_scale, "", 1.0),
        RowKind::NonNeg(_) | RowKind::Aux => (1.0, "", 1.0),
    };
    (s, w.to_string(), f)
}

/// The constraints a user wrote that hold with equality and carry a
/// multiplier, strongest first. A multiplier is `∂objective/∂v`, the change
/// of the stage's objective (in its report unit) per unit of the
/// constraint's right side `v` as written, with earlier stages held.
fn binding_rows(p: &StageProblem, lay: &Layout, z: &[f64], obj_unit: (&str, f64)) -> Vec<Binding> {
    let zmax = z.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let mut out: Vec<(f64, Binding)> = Vec::new();
    for (i, r) in p.rows.iter().enumerate() {
        if !r.kind.is_constraint() {
            continue;
        }
        let zi = z.get(i).copied().unwrap_or(0.0);
        if zi.abs() <= 1e-6 || zi.abs() <= 1e-7 * zmax {
            continue;
        }
        let (scale, word, factor) = row_unit(p, lay, i);
        // `>=` rows are stored negated: `-x <= -v`.
        let sign = if r.name.contains(" >= ") && !r.name.ends_with("normal >= 0") {
            1.0
        } else {
            -1.0
        };
        let m = sign * zi * p.obj_scale / scale * factor / obj_unit.1;
        let unit = match (obj_unit.0, word.as_str()) {
            ("1", "") | ("", "") => "1".to_string(),
            (o, "") => o.to_string(),
            (o, w) if w.contains('*') => format!("{o}/({w})"),
            (o, w) => format!("{o}/{w}"),
        };
        out.push((
            (m * scale / factor).abs(),
            Binding {
                constraint: r.name.clone(),
                multiplier: m,
                unit,
                kind: Some(r.kind),
            },
        ));
    }
    out.sort_by(|a, b| b.0.total_cmp(&a.0));
    out.into_iter().map(|x| x.1).collect()
}

/// Per load: the change of the stage's objective (report unit) per newton
/// of the load along its own force (per N*m of its moment for a pure
/// couple), from the equilibrium rows' multipliers.
fn load_sensitivity(
    model: &Model,
    lay: &Layout,
    nums: &crate::lower::Numbers,
    p: &StageProblem,
    z: &[f64],
    factor: f64,
) -> Vec<Option<(f64, String)>> {
    let mut d = Vec::new();
    model
        .loads
        .values()
        .map(|l| {
            let r0 = lay.body_row(l.body)?;
            let at = nums.geo.world(&l.at, &nums.env, &mut d);
            let f = l.force.as_ref().map(|f| {
                nums.geo.pose(l.force_frame).r * crate::eval::eval_vec(f, &nums.env, &mut d)
            });
            let m = l.moment.as_ref().map(|m| {
                nums.geo.pose(l.moment_frame).r * crate::eval::eval_vec(m, &nums.env, &mut d)
            });
            let (w, unit) = match (f, m) {
                (Some(f), _) if f.norm() > 0.0 => {
                    let u = f / f.norm();
                    let mm = at.cross(&u);
                    ([u.x, u.y, u.z, mm.x, mm.y, mm.z], "N")
                }
                (_, Some(m)) if m.norm() > 0.0 => {
                    let u = m / m.norm();
                    ([0.0, 0.0, 0.0, u.x, u.y, u.z], "N*m")
                }
                _ => return None,
            };
            let v: f64 = w
                .iter()
                .enumerate()
                .map(|(k, wk)| z.get(r0 + k).copied().unwrap_or(0.0) * wk / lay.row_scale(r0 + k))
                .sum();
            Some((v * p.obj_scale / factor, unit.to_string()))
        })
        .collect()
}

/// Stage `stage` lowered at the posture `env`, as `pelv compile --stage`
/// prints it: the stages before it are solved first, so that their optima
/// reach it through `Env.stages`.
pub fn stage_problem(
    model: &Model,
    lay: &Layout,
    env: Env,
    stage: StageId,
    solvers: &mut Solvers,
) -> Result<StageProblem, Failure> {
    let mut diags = Vec::new();
    let (mut nums, scaled) = posture(model, lay, env.clone(), &mut diags);
    let default_lay = lay;
    // The scales of this posture's loads (the layout's own if they agree).
    let lay = scaled.as_ref().unwrap_or(lay);
    if stage.0 > 0 {
        let sol = solve_posture(model, default_lay, env, &[], solvers, false)?;
        for ((st, v), out) in model
            .stages
            .values()
            .zip(&sol.stages)
            .zip(nums.env.stages.iter_mut())
        {
            *out = v.objective * st.objective.report_unit().1;
        }
    }
    let p = lower_stage(model, lay, &nums, stage, &[], &mut diags);
    if diags.iter().any(Diagnostic::is_error) {
        return Err(Failure {
            diags,
            solver: false,
        });
    }
    Ok(p)
}
