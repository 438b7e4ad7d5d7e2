//! Criteria — `max(...)`, `sum(...^p)`, `norm(J)` and their weighted sums —
//! as columns, rows and cones, for a stage's objective and for a criteria
//! constraint; and their values at a solution, in SI.
//!
//! A criterion's scaled value is linear in the problem's columns (plus a
//! diagonal quadratic part for `^2` in an objective):
//! - `max`: an epigraph column `t` with `v_i <= t` (rows, or a second-order
//!   cone for a joint's norm);
//! - `sum(v^1)`: the values themselves;
//! - `sum(v^2)` in an objective: `P` on the diagonal;
//! - `sum(v^p)` otherwise: a column `t_i` per item with
//!   `(t_i, 1, v_i)` in the power cone `K_pow(1/p)`, so `t_i >= |v_i|^p`;
//! - `norm(J)`: a column `u >= |r_J|` (a second-order cone of four rows).

use super::builder::{Builder, Cone};
use super::layout::Layout;
use super::numbers::Numbers;
use super::{fmt_num, ColInfo, RowInfo, RowKind};
use crate::diagnostic::Diagnostic;
use crate::eval::eval_val;
use crate::model::*;
use crate::span::Span;

/// A criterion's scaled value: `lin · x + Σ quad_i x_i²`.
#[derive(Default)]
pub(crate) struct Lin {
    pub lin: Vec<(usize, f64)>,
    pub quad: Vec<(usize, f64)>,
}

/// SI per scaled unit of one value of this quantity.
pub(crate) fn value_scale(lay: &Layout, q: Qty) -> f64 {
    match q {
        Qty::Stress => lay.s0,
        Qty::Force | Qty::Norm => lay.f0,
        Qty::Activation => lay.a0,
    }
}

/// The scaled value of element `e` in `q` per unit of its column.
pub(crate) fn elem_coef(lay: &Layout, nums: &Numbers, q: Qty, e: ElemId) -> f64 {
    let s = nums.elem_scale.get(e.idx()).copied().unwrap_or(1.0);
    match q {
        Qty::Stress => 1.0,
        Qty::Force | Qty::Norm => s / lay.f0,
        Qty::Activation => match nums.fmax.get(e.idx()).copied().flatten() {
            Some(f) if f > 0.0 => s / f / lay.a0,
            _ => 0.0,
        },
    }
}

fn unit_label(lay: &Layout, q: Qty) -> String {
    match q {
        Qty::Stress => super::stress_unit(lay.s0),
        Qty::Force | Qty::Norm => format!("{} N", fmt_num(lay.f0)),
        Qty::Activation if lay.a0 == 1.0 => "1".to_string(),
        Qty::Activation => fmt_num(lay.a0),
    }
}

/// Where new columns and rows are named and pointed at.
pub(crate) struct Ctx<'a> {
    pub model: &'a Model,
    pub lay: &'a Layout,
    pub nums: &'a Numbers,
    /// `synergy` for an objective, `synergy.c1` or `bound3` for a constraint.
    pub prefix: String,
    /// The first `max` of a stage's objective keeps the name `STAGE.max`.
    pub first_max: bool,
    /// `^2` may go into `P` (objectives only).
    pub quad: bool,
    /// The stage whose objective this is.
    pub stage: Option<&'a Stage>,
}

fn aux_row(name: String, span: Span) -> RowInfo {
    RowInfo {
        name,
        span,
        kind: RowKind::Aux,
    }
}

/// A column `u >= |r_J|` (units of f0 N).
fn norm_col(b: &mut Builder, cx: &Ctx<'_>, name: String, j: JointId, span: Span) -> usize {
    let info = ColInfo {
        name: name.clone(),
        span,
        unit: b.name(|| unit_label(cx.lay, Qty::Norm)),
    };
    let u = b.col(info);
    let jn = &cx.model.joints[j].name;
    let mut rows = vec![(
        aux_row(b.name(|| format!("{name} >= |{jn}|")), span),
        vec![(u, -1.0)],
        0.0,
    )];
    for (k, c) in ["x", "y", "z"].iter().enumerate() {
        rows.push((
            aux_row(b.name(|| format!("{name} >= |{jn}| ({jn}.{c})")), span),
            vec![(cx.lay.joint_col(j.idx(), k), -1.0)],
            0.0,
        ));
    }
    b.cone(Cone::SecondOrder(4), rows);
    u
}

/// Lowers one criterion; pushes its columns and rows into `b`.
pub(crate) fn criterion(
    b: &mut Builder,
    cx: &Ctx<'_>,
    c: &Criterion,
    term: usize,
    diags: &mut Vec<Diagnostic>,
) -> Lin {
    let mut out = Lin::default();
    let (lay, nums, model) = (cx.lay, cx.nums, cx.model);
    let p = c.power();
    let weight = |e: ElemId| {
        if c.weighted {
            nums.weight.get(e.idx()).copied().unwrap_or(1.0)
        } else {
            1.0
        }
    };
    // The items' values: (column, coefficient, weight, label).
    let mut vals: Vec<(usize, f64, f64, String)> = Vec::new();
    match (c.agg, c.qty) {
        (Agg::Max, Qty::Norm) => {
            let info = ColInfo {
                name: b.name(|| max_name(cx, term)),
                span: c.span,
                unit: b.name(|| unit_label(lay, Qty::Norm)),
            };
            let t = b.col(info);
            for &j in &c.joints {
                let jn = &model.joints[j].name;
                let mut rows = vec![(
                    RowInfo {
                        name: b.name(|| format!("{} >= |{jn}|", max_name(cx, term))),
                        span: c.span,
                        kind: RowKind::EpigraphJoint(j),
                    },
                    vec![(t, -1.0)],
                    0.0,
                )];
                for (k, comp) in ["x", "y", "z"].iter().enumerate() {
                    rows.push((
                        aux_row(
                            b.name(|| format!("{} >= |{jn}| ({jn}.{comp})", max_name(cx, term))),
                            c.span,
                        ),
                        vec![(lay.joint_col(j.idx(), k), -1.0)],
                        0.0,
                    ));
                }
                b.cone(Cone::SecondOrder(4), rows);
            }
            out.lin.push((t, 1.0));
            return out;
        }
        (Agg::Max, q) => {
            let name = b.name(|| max_name(cx, term));
            let info = ColInfo {
                name: name.clone(),
                span: c.span,
                unit: b.name(|| unit_label(lay, q)),
            };
            let t = b.col(info);
            for &e in &c.elems {
                let row = b.name(|| format!("{name} >= {}", model.elements[e].name));
                b.le(
                    RowInfo {
                        name: row,
                        span: c.span,
                        kind: RowKind::Epigraph(e),
                    },
                    &[(e.idx(), elem_coef(lay, nums, q, e)), (t, -1.0)],
                    0.0,
                );
            }
            out.lin.push((t, 1.0));
            return out;
        }
        (_, Qty::Norm) => {
            for &j in &c.joints {
                if p == 2.0 && cx.quad {
                    for k in 0..3 {
                        out.quad.push((lay.joint_col(j.idx(), k), 1.0));
                    }
                    continue;
                }
                let name =
                    b.name(|| format!("{}.norm{}[{}]", cx.prefix, term + 1, model.joints[j].name));
                let u = norm_col(b, cx, name, j, c.span);
                vals.push((u, 1.0, 1.0, b.name(|| model.joints[j].name.clone())));
            }
        }
        (_, q) => {
            for &e in &c.elems {
                let w = weight(e);
                let k = elem_coef(lay, nums, q, e);
                if p != 1.0 && w < 0.0 {
                    diags.push(match cx.stage {
                        Some(st) if p == 2.0 => super::negative_weight(model, st, e, w),
                        _ => negative_weight_in(model, c, e, w),
                    });
                }
                if p == 1.0 {
                    out.lin.push((e.idx(), w * k));
                } else if p == 2.0 && cx.quad {
                    out.quad.push((e.idx(), w * k * k));
                } else {
                    vals.push((e.idx(), k, w, b.name(|| model.elements[e].name.clone())));
                }
            }
        }
    }
    for (col, k, w, label) in vals {
        if p == 1.0 {
            out.lin.push((col, w * k));
            continue;
        }
        let name = b.name(|| format!("{}.pow{}[{label}]", cx.prefix, term + 1));
        let info = ColInfo {
            name: name.clone(),
            span: c.span,
            unit: b.name(|| format!("({})^{}", unit_label(lay, c.qty), fmt_num(p))),
        };
        let t = b.col(info);
        let rows = vec![
            (
                aux_row(
                    b.name(|| format!("{name} >= |{label}|^{}", fmt_num(p))),
                    c.span,
                ),
                vec![(t, -1.0)],
                0.0,
            ),
            (
                aux_row(b.name(|| format!("{name} (one)")), c.span),
                vec![],
                1.0,
            ),
            (
                aux_row(b.name(|| format!("{name} ({label})")), c.span),
                vec![(col, -k)],
                0.0,
            ),
        ];
        b.cone(Cone::Power(1.0 / p), rows);
        out.lin.push((t, w));
    }
    out
}

fn max_name(cx: &Ctx<'_>, term: usize) -> String {
    if cx.first_max {
        format!("{}.max", cx.prefix)
    } else {
        format!("{}.max{}", cx.prefix, term + 1)
    }
}

/// E0314 for a negative element weight under a power above 1.
fn negative_weight_in(model: &Model, c: &Criterion, e: ElemId, w: f64) -> Diagnostic {
    let el = &model.elements[e];
    let at = el.weight.as_ref().map_or(el.span, |w| w.span);
    Diagnostic::error(
        "E0314",
        format!(
            "the weight of `{}` is {} in a sum of powers; it must not be negative",
            el.name,
            fmt_num(w)
        ),
        at,
    )
    .with_secondary(c.span, "this criterion")
    .with_help("a negative weight makes the problem non-convex, and its minimum cannot be trusted")
}

/// SI per scaled unit of a sum of terms: the first term's weight times its
/// value scale to its power.
pub(crate) fn terms_scale(lay: &Layout, nums: &Numbers, terms: &[Term]) -> f64 {
    let Some(t) = terms.first() else {
        return 1.0;
    };
    let mut d = Vec::new();
    let w = eval_val(&t.weight, &nums.env, &mut d).abs();
    let vs = value_scale(lay, t.crit.qty).powf(t.crit.power());
    if w > 0.0 && w.is_finite() {
        w * vs
    } else {
        vs
    }
}

/// Lowers a sum of terms; returns its scaled value as `lin · x + quad`.
pub(crate) fn terms(
    b: &mut Builder,
    cx: &mut Ctx<'_>,
    terms: &[Term],
    scale: f64,
    diags: &mut Vec<Diagnostic>,
) -> Lin {
    let mut out = Lin::default();
    for (k, t) in terms.iter().enumerate() {
        let w = eval_val(&t.weight, &cx.nums.env, diags);
        if w < 0.0 {
            diags.push(
                Diagnostic::error(
                    "E0314",
                    format!(
                        "the weight of this term is {}; it must not be negative",
                        fmt_num(w)
                    ),
                    t.weight.span,
                )
                .with_secondary(t.span, "this term")
                .with_help(
                    "a negative weight rewards a larger value and makes the problem non-convex",
                ),
            );
        }
        let f = w * value_scale(cx.lay, t.crit.qty).powf(t.crit.power()) / scale;
        let l = criterion(b, cx, &t.crit, k, diags);
        if t.crit.agg == Agg::Max {
            cx.first_max = false;
        }
        out.lin.extend(l.lin.into_iter().map(|(c, v)| (c, f * v)));
        out.quad.extend(l.quad.into_iter().map(|(c, v)| (c, f * v)));
    }
    out
}

/// The value of one criterion at a solution, in SI.
pub fn criterion_value(lay: &Layout, nums: &Numbers, c: &Criterion, x: &[f64]) -> f64 {
    let p = c.power();
    let vals: Vec<(f64, f64)> = match c.qty {
        Qty::Norm => c
            .joints
            .iter()
            .map(|j| {
                let r: f64 = (0..3)
                    .map(|k| {
                        x.get(lay.joint_col(j.idx(), k))
                            .copied()
                            .unwrap_or(0.0)
                            .powi(2)
                    })
                    .sum();
                (r.sqrt() * lay.f0, 1.0)
            })
            .collect(),
        q => c
            .elems
            .iter()
            .map(|&e| {
                let f = x.get(e.idx()).copied().unwrap_or(0.0)
                    * nums.elem_scale.get(e.idx()).copied().unwrap_or(1.0);
                let v = match q {
                    Qty::Stress => nums
                        .pcsa
                        .get(e.idx())
                        .copied()
                        .flatten()
                        .map_or(0.0, |a| f / a),
                    Qty::Activation => nums
                        .fmax
                        .get(e.idx())
                        .copied()
                        .flatten()
                        .map_or(0.0, |m| f / m),
                    _ => f,
                };
                let w = if c.weighted {
                    nums.weight.get(e.idx()).copied().unwrap_or(1.0)
                } else {
                    1.0
                };
                (v, w)
            })
            .collect(),
    };
    match c.agg {
        Agg::Max => vals.iter().map(|v| v.0).fold(f64::NEG_INFINITY, f64::max),
        Agg::One => vals.iter().map(|v| v.0).sum(),
        Agg::Sum(_) if p == 1.0 => vals.iter().map(|(v, w)| w * v).sum(),
        Agg::Sum(_) if p == 2.0 => vals.iter().map(|(v, w)| w * v * v).sum(),
        Agg::Sum(_) => vals.iter().map(|(v, w)| w * v.abs().powf(p)).sum(),
    }
}

/// The value of a sum of terms at a solution, in SI.
pub fn terms_value(lay: &Layout, nums: &Numbers, terms: &[Term], x: &[f64]) -> f64 {
    let mut d = Vec::new();
    terms
        .iter()
        .map(|t| eval_val(&t.weight, &nums.env, &mut d) * criterion_value(lay, nums, &t.crit, x))
        .sum()
}
