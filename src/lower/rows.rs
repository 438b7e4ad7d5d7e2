//! The rows every stage shares: the element, joint-force and joint-moment
//! columns, each free body's equilibrium, couples, hinges, bounds (rows and
//! cones) and the tension of every element.

use super::builder::{Builder, Cone};
use super::criteria::{self, Ctx};
use super::layout::Layout;
use super::numbers::{unit_or_error, Numbers};
use super::{fmt_num, stress_unit, ColInfo, RowInfo, RowKind};
use crate::diagnostic::Diagnostic;
use crate::eval::{eval_val, eval_vec};
use crate::model::*;
use crate::syntax::ast::Cmp;
use nalgebra::Vector3;

const XYZ: [&str; 3] = ["x", "y", "z"];

/// Elements, then three force columns per joint, then three moment
/// columns per hinge or weld joint.
pub(super) fn base_columns(b: &mut Builder, model: &Model, lay: &Layout) {
    for e in model.elements.values() {
        let info = ColInfo {
            name: b.name(|| e.name.clone()),
            span: e.span,
            unit: b.name(|| match e.pcsa {
                _ if e.is_actuator() => actuator_unit(model, e, lay.f0),
                Some(_) => stress_unit(lay.s0),
                None => format!("{} N", fmt_num(lay.f0)),
            }),
        };
        b.col(info);
    }
    for j in model.joints.values() {
        for c in XYZ {
            let info = ColInfo {
                name: b.name(|| format!("{}.{c}", j.name)),
                span: j.span,
                unit: b.name(|| format!("{} N", fmt_num(lay.f0))),
            };
            b.col(info);
        }
    }
    for j in model.joints.values().filter(|j| j.kind.carries_moment()) {
        for c in XYZ {
            let info = ColInfo {
                name: b.name(|| format!("{}.m{c}", j.name)),
                span: j.span,
                unit: b.name(|| format!("{} N*m", fmt_num(lay.f0 * lay.l0))),
            };
            b.col(info);
        }
    }
}

/// An actuator's column: `f0` of N*m on an angle, of N on a length.
fn actuator_unit(model: &Model, e: &Element, f0: f64) -> String {
    let angle = e
        .coord
        .is_some_and(|(p, _)| model.params[p].dim == crate::units::Dim::ANGLE);
    format!("{} {}", fmt_num(f0), if angle { "N*m" } else { "N" })
}

fn coef(c: &[Vec<[[f64; 6]; 3]>], j: usize, i: usize, k: usize, comp: usize) -> f64 {
    c.get(j)
        .and_then(|r| r.get(i))
        .and_then(|r| r.get(k))
        .and_then(|r| r.get(comp))
        .copied()
        .unwrap_or(0.0)
}

/// Per body six rows; entries in column order per row.
pub(super) fn equilibrium(b: &mut Builder, model: &Model, lay: &Layout, nums: &Numbers) {
    let mut entries = Vec::new();
    for ((bi, &body), on) in lay.bodies.iter().enumerate().zip(&lay.on_body) {
        for comp in 0..6usize {
            let row = 6 * bi + comp;
            let scale = lay.row_scale(row);
            entries.clear();
            for &(e, i) in &on.elems {
                let c = nums
                    .elem_coef
                    .get(e)
                    .and_then(|r| r.get(i))
                    .and_then(|r| r.get(comp))
                    .copied()
                    .unwrap_or(0.0);
                let s = nums.elem_scale.get(e).copied().unwrap_or(1.0);
                entries.push((e, c * s / scale));
            }
            for &(j, i) in &on.joints {
                for k in 0..3 {
                    let c = coef(&nums.joint_coef, j, i, k, comp);
                    entries.push((lay.joint_col(j, k), c * lay.f0 / scale));
                }
            }
            for &(j, i) in &on.joints {
                for k in 0..3 {
                    if let Some(col) = lay.moment_col(j, k) {
                        let c = coef(&nums.moment_coef, j, i, k, comp);
                        entries.push((col, c * lay.f0 * lay.l0 / scale));
                    }
                }
            }
            let known = nums.known.get(row).copied().unwrap_or(0.0);
            let name = b.name(|| lay.eq_row_name(model, row));
            b.eq(
                RowInfo {
                    name,
                    span: model.bodies[body].span,
                    kind: RowKind::Equilibrium {
                        body,
                        comp: comp as u8,
                    },
                },
                &entries,
                -known / scale,
            );
        }
    }
}

/// Couples: `f_a - c f_b = 0`, in units of f0.
pub(super) fn couples(b: &mut Builder, model: &Model, lay: &Layout, nums: &Numbers) {
    for (ci, c) in model.couples.iter().enumerate() {
        let k = nums.couple_coef.get(ci).copied().unwrap_or(1.0);
        let sa = nums.elem_scale.get(c.a.idx()).copied().unwrap_or(1.0) / lay.f0;
        let sb = nums.elem_scale.get(c.b.idx()).copied().unwrap_or(1.0) / lay.f0;
        let entries = if c.a == c.b {
            vec![(c.a.idx(), sa - k * sb)]
        } else {
            vec![(c.a.idx(), sa), (c.b.idx(), -k * sb)]
        };
        b.eq(
            RowInfo {
                name: format!(
                    "couple {} = {} * {}",
                    model.elements[c.a].name,
                    fmt_num(k),
                    model.elements[c.b].name
                ),
                span: c.span,
                kind: RowKind::Couple,
            },
            &entries,
            0.0,
        );
    }
}

/// A hinge carries no moment about its own axis: `axis · M = 0`.
pub(super) fn hinges(b: &mut Builder, model: &Model, lay: &Layout, nums: &Numbers) {
    for (j, jt) in model.joints.iter() {
        let JointKind::Hinge(a) = &jt.kind else {
            continue;
        };
        let n = nums
            .hinge_axis
            .get(j.idx())
            .copied()
            .flatten()
            .unwrap_or_else(Vector3::zeros);
        let entries = (0..3)
            .filter_map(|k| lay.moment_col(j.idx(), k).zip(n.get(k).copied()))
            .collect::<Vec<_>>();
        let name = b.name(|| format!("{}.hinge: no moment about its axis", jt.name));
        b.eq(
            RowInfo {
                name,
                span: a.span,
                kind: RowKind::Hinge(j),
            },
            &entries,
            0.0,
        );
    }
}

/// A joint that defines its motion does no work on the twist of each of
/// its coordinates: `F · v_i + M · ω_i = 0`, in N*m (a coordinate that
/// turns the link) or N (one that only slides it) per unit of the row.
pub(super) fn twists(b: &mut Builder, model: &Model, lay: &Layout, nums: &Numbers) {
    // A coordinate's moving path points work on the first joint it moves.
    let mut credited: Vec<ParamId> = Vec::new();
    for (j, jt) in model.joints.iter() {
        let JointKind::Motion(child) = jt.kind else {
            continue;
        };
        let Some(m) = &model.links[child].motion else {
            continue;
        };
        let tw = nums.twist_coef.get(j.idx());
        for (i, c) in m.coords.iter().enumerate() {
            let t = tw.and_then(|t| t.get(i)).copied().unwrap_or([0.0; 6]);
            let turns = t.iter().skip(3).any(|x| x.abs() > 1e-12);
            let scale = if turns { lay.f0 * lay.l0 } else { lay.f0 };
            let mut entries = Vec::with_capacity(6);
            for (k, x) in t.iter().enumerate() {
                let col = if k < 3 {
                    Some((lay.joint_col(j.idx(), k), lay.f0))
                } else {
                    lay.moment_col(j.idx(), k - 3).map(|c| (c, lay.f0 * lay.l0))
                };
                if let Some((col, unit)) = col {
                    entries.push((col, x * unit / scale));
                }
            }
            // An actuator on this coordinate does work `τ δq`: the
            // reaction's power on the twist equals its generalised force.
            // Likewise an element whose path points move within their links
            // with this coordinate: its tension times `f · R ∂p/∂q`.
            if let Coord::Param(p) = c {
                for (e, el) in model.elements.iter() {
                    if el.coord == Some((*p, j)) {
                        let s = nums.elem_scale.get(e.idx()).copied().unwrap_or(1.0);
                        entries.push((e.idx(), -s / scale));
                    }
                }
                if !credited.contains(p) {
                    credited.push(*p);
                    for (e, m) in nums.moving_coef.iter().enumerate() {
                        if let Some((_, w)) = m.iter().find(|(q, _)| q == p) {
                            let s = nums.elem_scale.get(e).copied().unwrap_or(1.0);
                            entries.push((e, -w * s / scale));
                        }
                    }
                }
            }
            let name = b.name(|| {
                let what = match c {
                    Coord::Param(p) => format!("`{}`", model.params[*p].name),
                    Coord::Rot(k) => format!("its rotation {}", k + 1),
                    Coord::Trans(k) => format!("its translation {}", k + 1),
                };
                format!("{}.twist {}: no work on {what}", jt.name, i + 1)
            });
            b.eq(
                RowInfo {
                    name,
                    span: m.span,
                    kind: RowKind::Twist {
                        joint: j,
                        coord: u8::try_from(i).unwrap_or(u8::MAX),
                        scale,
                    },
                },
                &entries,
                0.0,
            );
        }
    }
}

/// Column index and scaled-unit-per-column of a bound target's column, the
/// SI value of one unit of the row, and the target's unit word and display
/// factor (its name: [`target_label`]).
fn target_entry(nums: &Numbers, lay: &Layout, t: Target) -> (usize, f64, f64, &'static str, f64) {
    match t {
        Target::Force(e) => (
            e.idx(),
            nums.elem_scale.get(e.idx()).copied().unwrap_or(1.0) / lay.f0,
            lay.f0,
            "N",
            1.0,
        ),
        Target::Stress(e) => (e.idx(), 1.0, lay.s0, "MPa", 1e6),
        Target::Activation(e) => (
            e.idx(),
            super::criteria::elem_coef(lay, nums, Qty::Activation, e),
            lay.a0,
            "",
            1.0,
        ),
        Target::JointComp(j, k) => (lay.joint_col(j.idx(), k as usize), 1.0, lay.f0, "N", 1.0),
        Target::JointMoment(j, k) => (
            lay.moment_col(j.idx(), k as usize).unwrap_or(0),
            1.0,
            lay.f0 * lay.l0,
            "N*m",
            1.0,
        ),
        Target::Norm(j) | Target::Friction(j) => (lay.joint_col(j.idx(), 0), 1.0, lay.f0, "N", 1.0),
    }
}

/// A bound target's name in a row's name: `m.force`, `hip_r.x`, ...
fn target_label(model: &Model, t: Target) -> String {
    match t {
        Target::Force(e) => format!("{}.force", model.elements[e].name),
        Target::Stress(e) => format!("{}.stress", model.elements[e].name),
        Target::Activation(e) => format!("{}.activation", model.elements[e].name),
        Target::JointComp(j, k) => format!(
            "{}.{}",
            model.joints[j].name,
            XYZ.get(k as usize).unwrap_or(&"?")
        ),
        Target::JointMoment(j, k) => format!(
            "{}.m{}",
            model.joints[j].name,
            XYZ.get(k as usize).unwrap_or(&"?")
        ),
        Target::Norm(j) | Target::Friction(j) => model.joints[j].name.clone(),
    }
}

/// The rows of every bound of one cone class: `eq` picks the `==` rows
/// (zero cone), else the `<=` / `>=` rows and the bounds' own cones.
pub(super) fn bounds(
    b: &mut Builder,
    model: &Model,
    lay: &Layout,
    nums: &Numbers,
    all: &[(&Bound, bool)],
    eq: bool,
    diags: &mut Vec<Diagnostic>,
) {
    for (bi, &(bd, from_stage)) in all.iter().enumerate() {
        if (bd.cmp == Cmp::Eq) != eq {
            continue;
        }
        if let BoundExtra::Criteria(terms) = &bd.extra {
            // Numbered from 1 among the criteria constraints of its scope.
            let k = all
                .iter()
                .take(bi)
                .filter(|(x, s)| *s == from_stage && matches!(x.extra, BoundExtra::Criteria(_)))
                .count();
            criteria_row(b, model, lay, nums, bd, terms, from_stage, k, diags);
            continue;
        }
        let v = eval_val(&bd.rhs, &nums.env, diags);
        for &t in &bd.targets {
            match t {
                Target::Norm(j) => norm_cone(b, model, lay, bd, j, v, from_stage),
                Target::Friction(j) => {
                    friction_cone(b, model, lay, nums, bd, j, v, from_stage, diags)
                }
                _ => linear_bound(b, model, lay, nums, bd, t, v, from_stage),
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn linear_bound(
    b: &mut Builder,
    model: &Model,
    lay: &Layout,
    nums: &Numbers,
    bd: &Bound,
    t: Target,
    v: f64,
    from_stage: bool,
) {
    let (col, coef, unit, word, factor) = target_entry(nums, lay, t);
    let rhs = v / unit;
    let kind = if from_stage {
        RowKind::StageBound(t)
    } else {
        RowKind::Bound(t)
    };
    let (sign, op) = match bd.cmp {
        Cmp::Le => (1.0, "<="),
        Cmp::Ge => (-1.0, ">="),
        Cmp::Eq => (1.0, "=="),
    };
    // The name carries the value: made afresh, or on a refill where the
    // row's right side changed.
    let eq = bd.cmp == Cmp::Eq;
    let name = b.name_with_value(
        eq,
        sign * rhs,
        || fmt_num(v / factor),
        || {
            let head = format!(
                "{}{} {op} ",
                if from_stage { "stage " } else { "bound " },
                target_label(model, t),
            );
            let tail = if word.is_empty() {
                String::new()
            } else {
                format!(" {word}")
            };
            (head, tail)
        },
    );
    let info = RowInfo {
        name,
        span: bd.span,
        kind,
    };
    let entries = [(col, sign * coef)];
    if eq {
        b.eq(info, &entries, sign * rhs);
    } else {
        b.le(info, &entries, sign * rhs);
    }
}

/// `norm(J) <= v`: `(v, r_J)` in the second-order cone.
fn norm_cone(
    b: &mut Builder,
    model: &Model,
    lay: &Layout,
    bd: &Bound,
    j: JointId,
    v: f64,
    from_stage: bool,
) {
    let jn = &model.joints[j].name;
    let head = format!(
        "{}norm({jn}) <= {} N",
        if from_stage { "stage " } else { "bound " },
        fmt_num(v)
    );
    let mut rows = vec![(
        RowInfo {
            name: head.clone(),
            span: bd.span,
            kind: RowKind::ConeBound {
                target: Target::Norm(j),
                stage: from_stage,
            },
        },
        vec![],
        v / lay.f0,
    )];
    for (k, c) in XYZ.iter().enumerate() {
        rows.push((
            RowInfo {
                name: format!("{head} ({jn}.{c})"),
                span: bd.span,
                kind: RowKind::Aux,
            },
            vec![(lay.joint_col(j.idx(), k), -1.0)],
            0.0,
        ));
    }
    b.cone(Cone::SecondOrder(4), rows);
}

/// `J friction mu normal n`: `n · r >= 0` and `(mu n · r, t1 · r, t2 · r)`
/// in the second-order cone, `t1`, `t2` perpendicular to `n`.
#[allow(clippy::too_many_arguments)]
fn friction_cone(
    b: &mut Builder,
    model: &Model,
    lay: &Layout,
    nums: &Numbers,
    bd: &Bound,
    j: JointId,
    mu: f64,
    from_stage: bool,
    diags: &mut Vec<Diagnostic>,
) {
    let jn = &model.joints[j].name;
    let BoundExtra::Friction(nv) = &bd.extra else {
        return;
    };
    let what = format!("the friction normal of `{jn}`");
    let n = unit_or_error(eval_vec(nv, &nums.env, diags), nv.span, &what, diags)
        .unwrap_or_else(Vector3::x);
    if mu < 0.0 {
        diags.push(
            Diagnostic::error(
                "E0314",
                format!(
                    "the friction coefficient of `{jn}` is {}; it must not be negative",
                    fmt_num(mu)
                ),
                bd.rhs.span,
            )
            .with_help("a friction coefficient is 0 or more"),
        );
    }
    let t1 = n
        .cross(&if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let t2 = n.cross(&t1);
    let col = |k: usize| lay.joint_col(j.idx(), k);
    let prefix = if from_stage { "stage " } else { "bound " };
    let name = format!("{prefix}{jn} friction {}", fmt_num(mu));
    let kind = RowKind::ConeBound {
        target: Target::Friction(j),
        stage: from_stage,
    };
    b.le(
        RowInfo {
            name: format!("{name}: normal >= 0"),
            span: bd.span,
            kind,
        },
        &n.iter()
            .enumerate()
            .map(|(k, v)| (col(k), -v))
            .collect::<Vec<_>>(),
        0.0,
    );
    let row = |v: Vector3<f64>, s: f64| {
        v.iter()
            .enumerate()
            .map(|(k, x)| (col(k), -s * x))
            .collect::<Vec<_>>()
    };
    b.cone(
        Cone::SecondOrder(3),
        vec![
            (
                RowInfo {
                    name: name.clone(),
                    span: bd.span,
                    kind,
                },
                row(n, mu),
                0.0,
            ),
            (
                RowInfo {
                    name: format!("{name} (tangent 1)"),
                    span: bd.span,
                    kind: RowKind::Aux,
                },
                row(t1, 1.0),
                0.0,
            ),
            (
                RowInfo {
                    name: format!("{name} (tangent 2)"),
                    span: bd.span,
                    kind: RowKind::Aux,
                },
                row(t2, 1.0),
                0.0,
            ),
        ],
    );
}

/// `TERM + ... CMP v` as one row over the terms' columns.
#[allow(clippy::too_many_arguments)]
fn criteria_row(
    b: &mut Builder,
    model: &Model,
    lay: &Layout,
    nums: &Numbers,
    bd: &Bound,
    terms: &[Term],
    from_stage: bool,
    index: usize,
    diags: &mut Vec<Diagnostic>,
) {
    let v = eval_val(&bd.rhs, &nums.env, diags);
    let scale = criteria::terms_scale(lay, nums, terms);
    let mut cx = Ctx {
        model,
        lay,
        nums,
        prefix: format!(
            "{}criteria[{}]",
            if from_stage { "stage." } else { "bound." },
            index + 1
        ),
        first_max: false,
        quad: false,
        stage: None,
    };
    let l = criteria::terms(b, &mut cx, terms, scale, diags);
    let (sign, op) = match bd.cmp {
        Cmp::Le => (1.0, "<="),
        Cmp::Ge => (-1.0, ">="),
        Cmp::Eq => (1.0, "=="),
    };
    let unit = terms.first().map_or(String::new(), |t| {
        CritUnit::of(t.crit.qty, t.crit.power(), crate::units::Dim::NONE).name
    });
    let factor = terms
        .first()
        .map_or(1.0, |t| t.crit.qty.unit().1.powf(t.crit.power()));
    let info = RowInfo {
        name: format!(
            "{}criteria[{}] {op} {} {unit}",
            if from_stage { "stage " } else { "bound " },
            index + 1,
            fmt_num(v / factor)
        ),
        span: bd.span,
        kind: RowKind::Criteria {
            stage: from_stage,
            scale,
            factor,
        },
    };
    let entries = l
        .lin
        .into_iter()
        .map(|(c, x)| (c, sign * x))
        .collect::<Vec<_>>();
    if bd.cmp == Cmp::Eq {
        b.eq(info, &entries, sign * v / scale);
    } else {
        b.le(info, &entries, sign * v / scale);
    }
}

/// Tension of every element: `-x <= 0`.
pub(super) fn tension(b: &mut Builder, model: &Model) {
    for (e, el) in model.elements.iter().filter(|(_, el)| !el.is_actuator()) {
        let name = b.name(|| format!("{}.force >= 0", el.name));
        b.le(
            RowInfo {
                name,
                span: el.span,
                kind: RowKind::NonNeg(e),
            },
            &[(e.idx(), -1.0)],
            0.0,
        );
    }
}
