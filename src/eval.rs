//! Evaluation of resolved expressions at one set of param values.

use crate::diagnostic::Diagnostic;
use crate::model::*;
use crate::syntax::ast::BinOp;
use nalgebra::Vector3;

/// Values of every param, const and (during a solve) stage, in SI.
#[derive(Clone, Debug, Default)]
pub struct Env {
    pub params: Vec<f64>,
    pub consts: Vec<f64>,
    pub stages: Vec<f64>,
    /// The world values (`Model::world`) once the poses are known; empty
    /// before (they then read NaN).
    pub world: Vec<f64>,
}

pub fn eval(e: &RExpr, env: &Env) -> f64 {
    match e {
        RExpr::Num(v) => *v,
        RExpr::Param(p) => env.params.get(p.idx()).copied().unwrap_or(f64::NAN),
        RExpr::Const(c) => env.consts.get(c.idx()).copied().unwrap_or(f64::NAN),
        RExpr::Stage(s) => env.stages.get(s.idx()).copied().unwrap_or(f64::NAN),
        RExpr::Neg(a) => -eval(a, env),
        RExpr::Bin(op, a, b) => {
            let (x, y) = (eval(a, env), eval(b, env));
            match op {
                BinOp::Add => x + y,
                BinOp::Sub => x - y,
                BinOp::Mul => x * y,
                BinOp::Div => x / y,
                BinOp::Pow => x.powf(y),
            }
        }
        RExpr::Spline(x, s) => s.eval(eval(x, env)).0,
        RExpr::World(k) => env.world.get(*k as usize).copied().unwrap_or(f64::NAN),
        RExpr::Call(f, args) => {
            let a = args.first().map_or(f64::NAN, |a| eval(a, env));
            match f {
                Func::Sin => a.sin(),
                Func::Cos => a.cos(),
                Func::Tan => a.tan(),
                Func::Sqrt => a.sqrt(),
                Func::Abs => a.abs(),
                Func::Min => args
                    .iter()
                    .map(|x| eval(x, env))
                    .fold(f64::INFINITY, f64::min),
                Func::Max => args
                    .iter()
                    .map(|x| eval(x, env))
                    .fold(f64::NEG_INFINITY, f64::max),
            }
        }
    }
}

/// Evaluates and reports a non-finite result at the expression.
pub fn eval_val(v: &Val, env: &Env, diags: &mut Vec<Diagnostic>) -> f64 {
    let x = eval(&v.e, env);
    if !x.is_finite() {
        diags.push(
            Diagnostic::error("E0204", format!("this evaluates to {x}"), v.span)
                .with_label("not a finite number at this posture")
                .with_help("check for a division by zero or the square root of a negative value"),
        );
    }
    x
}

pub fn eval_vec(v: &VecVal, env: &Env, diags: &mut Vec<Diagnostic>) -> Vector3<f64> {
    let [x, y, z] = &v.c;
    let out = Vector3::new(eval(x, env), eval(y, env), eval(z, env));
    if !out.iter().all(|x| x.is_finite()) {
        diags.push(
            Diagnostic::error(
                "E0204",
                "this vector has a component that is not a finite number",
                v.span,
            )
            .with_help("check for a division by zero or the square root of a negative value"),
        );
    }
    out
}

/// The points of an element's path that are on it at `env`: every point
/// without a `when`, and those whose `when X in LO to HI` holds
/// (`LO <= X <= HI`, OpenSim's ConditionalPathPoint).
pub fn active_path<'a>(e: &'a Element, env: &Env) -> Vec<&'a Loc> {
    active_path_indexed(e, env)
        .into_iter()
        .map(|(_, l)| l)
        .collect()
}

/// [`active_path`] with each point's index in the element's `path`.
pub fn active_path_indexed<'a>(e: &'a Element, env: &Env) -> Vec<(usize, &'a Loc)> {
    e.path
        .iter()
        .enumerate()
        .filter(|(i, _)| match e.when.get(*i) {
            Some(Some(w)) => {
                let x = eval(&w.value.e, env);
                eval(&w.lo.e, env) <= x && x <= eval(&w.hi.e, env)
            }
            _ => true,
        })
        .collect()
}

/// A param's `range LO to HI` in SI at `env` (`None` without one).
pub fn range_of(par: &Param, env: &Env) -> Option<(f64, f64)> {
    par.range
        .as_ref()
        .map(|(lo, hi)| (eval(&lo.e, env), eval(&hi.e, env)))
}

/// Whether `v` lies outside `range`, with a relative slack of 1e-9 so that
/// a sweep's last value reached by adding steps still counts as inside.
pub fn outside(range: (f64, f64), v: f64) -> bool {
    let (lo, hi) = range;
    let tol = 1e-9 * lo.abs().max(hi.abs()).max(1.0);
    v < lo - tol || v > hi + tol
}

/// The environment with param values: `overrides` where given, else the
/// defaults (evaluated in order, so a default may use params above it).
pub fn env_for(model: &Model, overrides: &[(ParamId, f64)], diags: &mut Vec<Diagnostic>) -> Env {
    let mut env = Env {
        params: Vec::with_capacity(model.params.len()),
        consts: vec![f64::NAN; model.consts.len()],
        stages: vec![f64::NAN; model.stages.len()],
        world: Vec::new(),
    };
    for (p, par) in model.params.iter() {
        let v = match overrides.iter().rev().find(|(q, _)| *q == p) {
            Some((_, v)) => *v,
            None => eval_val(&par.default, &env, diags),
        };
        env.params.push(v);
    }
    fill_consts(model, &mut env, diags);
    env
}

pub fn fill_consts(model: &Model, env: &mut Env, diags: &mut Vec<Diagnostic>) {
    // Before the poses, consts that use world values read NaN; they are
    // reported only once `kinematics::with_world` has filled them in.
    let early = env.world.is_empty() && !model.world.is_empty();
    for &c in &model.const_order {
        let val = &model.consts[c].value;
        let v = if early {
            eval(&val.e, env)
        } else {
            eval_val(val, env, diags)
        };
        if let Some(slot) = env.consts.get_mut(c.idx()) {
            *slot = v;
        }
    }
}

/// The value of `e` and its derivative with respect to param `p`, given
/// the derivatives `dc` of every const (forward mode, so the slope of a
/// joint's motion is exact, not a finite difference).
pub fn deriv(e: &RExpr, env: &Env, p: ParamId, dc: &[f64]) -> (f64, f64) {
    match e {
        RExpr::Num(v) => (*v, 0.0),
        RExpr::Param(q) => (
            env.params.get(q.idx()).copied().unwrap_or(f64::NAN),
            if *q == p { 1.0 } else { 0.0 },
        ),
        RExpr::Const(c) => (
            env.consts.get(c.idx()).copied().unwrap_or(f64::NAN),
            dc.get(c.idx()).copied().unwrap_or(0.0),
        ),
        RExpr::Stage(s) => (env.stages.get(s.idx()).copied().unwrap_or(f64::NAN), 0.0),
        RExpr::World(k) => (env.world.get(*k as usize).copied().unwrap_or(f64::NAN), 0.0),
        RExpr::Neg(a) => {
            let (x, dx) = deriv(a, env, p, dc);
            (-x, -dx)
        }
        RExpr::Bin(op, a, b) => {
            let (x, dx) = deriv(a, env, p, dc);
            let (y, dy) = deriv(b, env, p, dc);
            match op {
                BinOp::Add => (x + y, dx + dy),
                BinOp::Sub => (x - y, dx - dy),
                BinOp::Mul => (x * y, dx * y + x * dy),
                BinOp::Div => (x / y, (dx * y - x * dy) / (y * y)),
                BinOp::Pow => {
                    let v = x.powf(y);
                    let mut d = if dx == 0.0 {
                        0.0
                    } else {
                        y * x.powf(y - 1.0) * dx
                    };
                    if dy != 0.0 {
                        d += v * x.ln() * dy;
                    }
                    (v, d)
                }
            }
        }
        RExpr::Spline(x, s) => {
            let (t, dt) = deriv(x, env, p, dc);
            let (v, slope) = s.eval(t);
            (v, slope * dt)
        }
        RExpr::Call(f, args) => {
            let (a, da) = args
                .first()
                .map_or((f64::NAN, 0.0), |a| deriv(a, env, p, dc));
            match f {
                Func::Sin => (a.sin(), a.cos() * da),
                Func::Cos => (a.cos(), -a.sin() * da),
                Func::Tan => (a.tan(), da / (a.cos() * a.cos())),
                Func::Sqrt => (a.sqrt(), da / (2.0 * a.sqrt())),
                Func::Abs => (a.abs(), if a < 0.0 { -da } else { da }),
                Func::Min | Func::Max => {
                    let mut best = (
                        if *f == Func::Min {
                            f64::INFINITY
                        } else {
                            f64::NEG_INFINITY
                        },
                        0.0,
                    );
                    for x in args {
                        let v = deriv(x, env, p, dc);
                        let better = if *f == Func::Min {
                            v.0 < best.0
                        } else {
                            v.0 > best.0
                        };
                        if better {
                            best = v;
                        }
                    }
                    best
                }
            }
        }
    }
}

/// The derivative of every const with respect to param `p`, in dependency
/// order.
pub fn const_derivs(model: &Model, env: &Env, p: ParamId) -> Vec<f64> {
    let mut dc = vec![0.0; model.consts.len()];
    for &c in &model.const_order {
        let (_, d) = deriv(&model.consts[c].value.e, env, p, &dc);
        if let Some(slot) = dc.get_mut(c.idx()) {
            *slot = d;
        }
    }
    dc
}
