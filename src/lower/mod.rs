//! Lowering: the equilibrium of every free body and each stage's objective
//! and constraints, in Clarabel's form
//! `min ½xᵀPx + qᵀx  s.t.  Ax + s = b,  s ∈ {0} × ℝ₊ × K_soc × ... × K_pow × ...`.
//!
//! The sparsity pattern comes from the model alone ([`Layout`]); a posture
//! only changes numbers ([`Numbers`]), so a sweep can update a solver in
//! place. Columns are scaled: a muscle or ligament with a pcsa is solved in
//! MPa, other forces in units of `f0` newtons (a power of ten near the
//! model's known loads), joint moments in `f0 * l0` N*m; force rows are
//! divided by `f0` and moment rows by `f0 * l0`. Everything reported is
//! unscaled.
//!
//! `layout` holds the structure, `numbers` one posture's coefficients,
//! `rows` the equilibrium, couple, hinge, bound and tension rows,
//! `criteria` objectives and criteria constraints, `builder` the cone order.

mod builder;
mod criteria;
mod layout;
mod numbers;
mod rows;

pub use builder::Cone;
pub use criteria::{criterion_value, terms_value};
pub use layout::{gravity, layout, Layout};
pub use numbers::{load_wrench, numbers, posture, Numbers};

use crate::diagnostic::Diagnostic;
use crate::model::*;
use crate::span::Span;
use builder::Builder;

/// What a row of a lowered problem says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RowKind {
    /// Component `comp` (0..6 = Fx Fy Fz Mx My Mz) of a body's equilibrium.
    Equilibrium {
        body: BodyId,
        comp: u8,
    },
    Couple,
    /// A hinge's moment has no component along its axis.
    Hinge(JointId),
    /// A joint that defines its motion does no work on coordinate `coord`;
    /// `scale` is SI (N*m or N per unit of the coordinate) per unit of the row.
    Twist {
        joint: JointId,
        coord: u8,
        scale: f64,
    },
    Bound(Target),
    StageBound(Target),
    NonNeg(ElemId),
    Epigraph(ElemId),
    /// The head of the cone `t >= |r_J|` of a `max(norm(...))`.
    EpigraphJoint(JointId),
    /// The head row of a bound's cone (`norm(J) <= v`, a friction cone), or
    /// a friction cone's `normal >= 0` row.
    ConeBound {
        target: Target,
        stage: bool,
    },
    /// The row of a criteria constraint (`sum(...) <= v`): SI per unit of
    /// the row, and SI per unit of the criteria's own unit (MPa, N2, ...).
    Criteria {
        stage: bool,
        scale: f64,
        factor: f64,
    },
    /// A row that ties an auxiliary column to what it measures.
    Aux,
}

impl RowKind {
    /// A row a user wrote (a bound, a stage constraint, a couple, a hinge).
    pub fn is_constraint(&self) -> bool {
        matches!(
            self,
            RowKind::Couple
                | RowKind::Hinge(_)
                | RowKind::Twist { .. }
                | RowKind::Bound(_)
                | RowKind::StageBound(_)
                | RowKind::ConeBound { .. }
                | RowKind::Criteria { .. }
        )
    }
}

#[derive(Clone, Debug)]
pub struct RowInfo {
    pub name: String,
    pub span: Span,
    pub kind: RowKind,
}

#[derive(Clone, Debug)]
pub struct ColInfo {
    pub name: String,
    pub span: Span,
    /// The unit of one scaled unit of the column, as `--emit text` shows it.
    pub unit: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum ProblemKind {
    LP,
    QP,
    /// With second-order or power cones.
    Conic,
}

/// One stage as a Clarabel problem, with names for every row and column.
#[derive(Clone, Debug)]
pub struct StageProblem {
    pub stage: StageId,
    pub name: String,
    pub kind: ProblemKind,
    pub cols: Vec<ColInfo>,
    pub rows: Vec<RowInfo>,
    /// The first `n_zero` rows are equalities, the next `n_nonneg` are
    /// `<=`; the rest are cone blocks, as `cones` says.
    pub n_zero: usize,
    pub n_nonneg: usize,
    pub cones: Vec<Cone>,
    pub p: clarabel::algebra::CscMatrix<f64>,
    pub q: Vec<f64>,
    pub a: clarabel::algebra::CscMatrix<f64>,
    pub b: Vec<f64>,
    /// Index of the first epigraph column, when the objective has a `max`.
    pub epigraph: Option<usize>,
    /// SI units of the objective per unit of the solver's objective.
    pub obj_scale: f64,
    /// The identity of `A`'s and `P`'s sparsity pattern: new with every
    /// fresh lowering, kept by every refill of it (0: none), so that a
    /// solver may keep what depends on the pattern alone.
    pub pattern: u64,
}

/// A new sparsity pattern identity ([`StageProblem::pattern`]).
fn new_pattern() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl StageProblem {
    /// Row `i`'s cone: `"="`, `"<="`, `"soc"` or `"pow"`.
    pub fn cone_word(&self, i: usize) -> &'static str {
        let mut start = 0;
        for c in &self.cones {
            let n = c.rows();
            if i < start + n {
                return match c {
                    Cone::Zero(_) => "=",
                    Cone::NonNeg(_) => "<=",
                    Cone::SecondOrder(_) => "soc",
                    Cone::Power(_) => "pow",
                };
            }
            start += n;
        }
        "?"
    }

    /// Only zero and nonnegative cones (an LP or QP, as MPS can hold).
    pub fn is_polyhedral(&self) -> bool {
        self.cones
            .iter()
            .all(|c| matches!(c, Cone::Zero(_) | Cone::NonNeg(_)))
    }
}

pub(crate) fn stress_unit(s0: f64) -> String {
    if s0 == 1e6 {
        "MPa".to_string()
    } else {
        format!("{} Pa", fmt_num(s0))
    }
}

/// Lowers stage `s` at the posture in `nums`. `extra` are a study's
/// bounds; `nums.env.stages` must hold the values of earlier stages.
pub fn lower_stage(
    model: &Model,
    lay: &Layout,
    nums: &Numbers,
    s: StageId,
    extra: &[Bound],
    diags: &mut Vec<Diagnostic>,
) -> StageProblem {
    fresh(model, lay, nums, s, extra, diags).0
}

/// A stage lowered once, kept to be refilled at the next posture: the
/// problem, where its numbers go, and the scales it was lowered on (a
/// column's unit is named in them).
#[derive(Clone, Debug)]
pub struct Lowered {
    pub problem: StageProblem,
    /// Postures written into this lowering in place since it was made.
    pub refills: usize,
    pattern: builder::Pattern,
    scales: [f64; 4],
}

fn scales(lay: &Layout) -> [f64; 4] {
    [lay.f0, lay.l0, lay.s0, lay.a0]
}

/// [`lower_stage`] through a kept lowering: where `slot` holds this
/// stage lowered on the same scales, only the numbers of this posture are
/// written into it (no names, no new matrices); otherwise, or if the
/// posture's problem does not fit the kept one, the stage is lowered
/// afresh and kept. Either way the problem is the one [`lower_stage`]
/// gives, number for number and name for name.
pub fn lower_stage_in<'a>(
    model: &Model,
    lay: &Layout,
    nums: &Numbers,
    s: StageId,
    extra: &[Bound],
    diags: &mut Vec<Diagnostic>,
    slot: &'a mut Option<Lowered>,
) -> &'a StageProblem {
    let kept = slot
        .take()
        .filter(|l| l.problem.stage == s && l.scales == scales(lay));
    let refilled = kept.and_then(|l| {
        let mut d = Vec::new();
        let refills = l.refills;
        let b = Builder::refill(l.problem, l.pattern);
        let (b, _, obj_scale) = fill(b, model, lay, nums, s, extra, &mut d);
        let (mut problem, pattern) = b.finish_refill()?;
        problem.obj_scale = obj_scale;
        diags.extend(d);
        Some(Lowered {
            problem,
            refills: refills + 1,
            pattern,
            scales: scales(lay),
        })
    });
    let l = match refilled {
        Some(l) => l,
        None => {
            let (problem, pattern) = fresh(model, lay, nums, s, extra, diags);
            Lowered {
                problem,
                refills: 0,
                pattern,
                scales: scales(lay),
            }
        }
    };
    &slot.insert(l).problem
}

/// The columns and rows of stage `s` given to `b`, in the one order both
/// a fresh lowering and a refill follow; the first auxiliary column and
/// the objective's scale.
fn fill(
    mut b: Builder,
    model: &Model,
    lay: &Layout,
    nums: &Numbers,
    s: StageId,
    extra: &[Bound],
    diags: &mut Vec<Diagnostic>,
) -> (Builder, usize, f64) {
    let stage = &model.stages[s];
    rows::base_columns(&mut b, model, lay);
    rows::equilibrium(&mut b, model, lay, nums);
    rows::couples(&mut b, model, lay, nums);
    rows::hinges(&mut b, model, lay, nums);
    rows::twists(&mut b, model, lay, nums);
    let bounds: Vec<(&Bound, bool)> = model
        .bounds
        .iter()
        .chain(extra.iter())
        .map(|b| (b, false))
        .chain(stage.constraints.iter().map(|b| (b, true)))
        .collect();
    rows::bounds(&mut b, model, lay, nums, &bounds, true, diags);
    rows::tension(&mut b, model);
    rows::bounds(&mut b, model, lay, nums, &bounds, false, diags);
    let first_aux = b.cols.len();
    let obj_scale = objective(&mut b, model, lay, nums, stage, diags);
    (b, first_aux, obj_scale)
}

/// Stage `s` lowered afresh, with the pattern a refill writes into.
fn fresh(
    model: &Model,
    lay: &Layout,
    nums: &Numbers,
    s: StageId,
    extra: &[Bound],
    diags: &mut Vec<Diagnostic>,
) -> (StageProblem, builder::Pattern) {
    let stage = &model.stages[s];
    let (b, first_aux, obj_scale) = fill(Builder::default(), model, lay, nums, s, extra, diags);
    let epigraph = b
        .cols
        .iter()
        .enumerate()
        .skip(first_aux)
        .find(|(_, c)| c.name == format!("{}.max", stage.name))
        .map(|(i, _)| i);
    let built = b.finish();
    let n_zero = match built.cones.first() {
        Some(Cone::Zero(n)) => *n,
        _ => 0,
    };
    let n_nonneg = built
        .cones
        .iter()
        .find_map(|c| match c {
            Cone::NonNeg(n) => Some(*n),
            _ => None,
        })
        .unwrap_or(0);
    let kind = if !built
        .cones
        .iter()
        .all(|c| matches!(c, Cone::Zero(_) | Cone::NonNeg(_)))
    {
        ProblemKind::Conic
    } else if built.p.nzval.is_empty() && !stage.objective.is_qp() {
        ProblemKind::LP
    } else {
        ProblemKind::QP
    };
    let problem = StageProblem {
        stage: s,
        name: stage.name.clone(),
        kind,
        cols: built.cols,
        rows: built.rows,
        n_zero,
        n_nonneg,
        cones: built.cones,
        p: built.p,
        q: built.q,
        a: built.a,
        b: built.b,
        epigraph,
        obj_scale,
        pattern: new_pattern(),
    };
    (problem, built.pattern)
}

/// The objective's columns, rows, `q` and `P`; returns its scale.
fn objective(
    b: &mut Builder,
    model: &Model,
    lay: &Layout,
    nums: &Numbers,
    stage: &Stage,
    diags: &mut Vec<Diagnostic>,
) -> f64 {
    let terms = &stage.objective.terms;
    let scale = criteria::terms_scale(lay, nums, terms);
    let mut cx = criteria::Ctx {
        model,
        lay,
        nums,
        prefix: stage.name.clone(),
        first_max: true,
        quad: true,
        stage: Some(stage),
    };
    let l = criteria::terms(b, &mut cx, terms, scale, diags);
    for (c, v) in l.lin {
        b.add_q(c, v);
    }
    for (c, v) in l.quad {
        b.pdiag.push((c, 2.0 * v));
    }
    scale
}

/// E0314 for a negative weight in a squared objective: the QP would not be
/// convex.
pub fn negative_weight(model: &Model, stage: &Stage, e: ElemId, w: f64) -> Diagnostic {
    let el = &model.elements[e];
    let at = el.weight.as_ref().map_or(el.span, |w| w.span);
    Diagnostic::error(
        "E0314",
        format!(
            "the weight of `{}` is {} in the squared objective of stage `{}`; it must not be negative",
            el.name,
            fmt_num(w),
            stage.name
        ),
        at,
    )
    .with_secondary(stage.objective.span, "squared objective")
    .with_help("a negative weight makes the problem non-convex, and its minimum cannot be trusted")
}

/// Stable number formatting for snapshots: ten significant digits, no
/// negative zero.
pub fn fmt_num(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    // A stage's bounds name one value many times (every muscle's stress
    // at the stage's cap): the last value's text is kept per thread.
    thread_local! {
        static LAST: std::cell::RefCell<(u64, String)> = const {
            std::cell::RefCell::new((0, String::new()))
        };
    }
    if let Some(s) = LAST.with(|l| {
        let l = l.borrow();
        (l.0 == x.to_bits() && !l.1.is_empty()).then(|| l.1.clone())
    }) {
        return s;
    }
    let r: f64 = format!("{x:.9e}").parse().unwrap_or(x);
    // Rounding noise such as cos(90 deg) = 6.1e-17 reads better, and is
    // shorter, with an exponent than as a row of zeros.
    let s = if r.abs() < 1e-6 || r.abs() >= 1e15 {
        format!("{r:e}")
    } else {
        format!("{r}")
    };
    LAST.with(|l| *l.borrow_mut() = (x.to_bits(), s.clone()));
    s
}
