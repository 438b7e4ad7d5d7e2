//! Expressions to SI: one function per construct (quantity, name, binary,
//! call, vector), the dimension of each checked with the rules of
//! `dim.rs`, and consts resolved on first use so they may refer to each
//! other in any order.

use super::dim::{self, DimError};
use super::errors::{did_you_mean, unknown_unit};
use super::state::{ConstState, Ctx, Opt, Resolver, ValueName};
use crate::diagnostic::Diagnostic;
use crate::model::*;
use crate::span::{Span, Spanned};
use crate::syntax::ast::{BinOp, Expr, ExprKind, Ident, Vector, WorldVec};
use crate::units::{parse_unit, Dim};

/// The functions an expression may call.
pub const FUNCTIONS: [&str; 9] = [
    "sin",
    "cos",
    "tan",
    "sqrt",
    "abs",
    "min",
    "max",
    "spline",
    "simm_spline",
];

impl Resolver {
    /// Reports a broken unit rule at `span` (`other`: the operand that
    /// fixed the wanted dimension).
    fn dim_error(&mut self, err: DimError, span: Span, other: Option<Span>) {
        match err {
            DimError::Mismatch { want, got } => self.dim_mismatch(span, want, got, other),
            DimError::WholePower(x) => self.err(Diagnostic::error(
                "E0201",
                format!("{x} can only be raised to a whole number written as a literal"),
                span,
            )),
            DimError::NoSqrt(d) => self.err(Diagnostic::error(
                "E0201",
                format!("the square root of {d} has no unit"),
                span,
            )),
        }
    }

    /// Resolves an expression that must have dimension `want`.
    pub(super) fn expect(&mut self, e: &Expr, want: Dim, ctx: Ctx) -> Opt<Val> {
        let (r, d) = self.expr(e, ctx)?;
        if let Some(d) = d {
            if d != want {
                self.dim_mismatch(e.span, want, d, None);
                return None;
            }
        }
        Some(Val { e: r, span: e.span })
    }

    /// An expression in SI with its dimension (`None`: a bare `0`, which
    /// fits any unit).
    pub(super) fn expr(&mut self, e: &Expr, ctx: Ctx) -> Opt<(RExpr, Option<Dim>)> {
        match &e.node {
            ExprKind::Quantity(v, unit) => self.quantity(*v, unit.as_ref()),
            ExprKind::Name(n) => self.value_name(n, e.span, ctx),
            ExprKind::Neg(a) => {
                let (r, d) = self.expr(a, ctx)?;
                Some((RExpr::Neg(Box::new(r)), d))
            }
            ExprKind::Binary(op, a, b) => self.binary(*op, a, b, ctx),
            ExprKind::Call(f, args) if f.node == "spline" || f.node == "simm_spline" => {
                self.spline(args, e.span, ctx, f.node == "simm_spline")
            }
            ExprKind::Call(f, args) => self.call(f, args, e.span, ctx),
            ExprKind::World(w, a) => self.world(w, a, e.span),
            ExprKind::Knots(..) => {
                self.err(
                    Diagnostic::error("E0322", "a list of knots is not a value", e.span)
                        .with_help("lists `[...]` are the knots of `spline(X, [x...], [y...])`"),
                );
                None
            }
        }
    }

    /// `pos(P).x`, `pos(com(B)).y`, `axis(L, x).z`, `gravity.y`: a world
    /// value, evaluated once the poses are known.
    fn world(
        &mut self,
        w: &WorldVec,
        a: &Spanned<crate::syntax::ast::Axis>,
        span: Span,
    ) -> Opt<(RExpr, Option<Dim>)> {
        use crate::syntax::ast::PointRef;
        let (what, dim) = match w {
            WorldVec::Gravity => (WorldWhat::Gravity, Dim::ACCEL),
            WorldVec::Axis(l, x) => (WorldWhat::Axis(self.link(l)?, *x), Dim::NONE),
            WorldVec::Pos(p) => match &**p {
                PointRef::Own(l) => {
                    let link = self.link(l)?;
                    let loc = Loc {
                        link,
                        pos: VecVal::zero(),
                        name: Some(l.node.clone()),
                        span: l.span,
                    };
                    (WorldWhat::Pos(loc), Dim::LENGTH)
                }
                p => {
                    let loc = self.loc(p, None)?;
                    if loc.pos.c.iter().any(|c| self.model.uses_world(c)) {
                        self.err(world_in_geometry(p.span(), "a point inside `pos(...)`"));
                        return None;
                    }
                    (WorldWhat::Pos(loc), Dim::LENGTH)
                }
            },
            WorldVec::Com(b) => {
                // A merge's links are known only after the links pass.
                if let Some(&(body, _)) = self.merges.get(&b.node) {
                    return self.push_world(WorldWhat::ComBody(body), Dim::LENGTH, a, span);
                }
                let links: Vec<LinkId> = vec![self.link(b)?];
                let links: Vec<LinkId> = links
                    .into_iter()
                    .filter(|l| self.model.links[*l].mass.is_some())
                    .collect();
                if links.is_empty() {
                    self.err(
                        Diagnostic::error(
                            "E0325",
                            format!("`{}` has no mass, so no mass centre", b.node),
                            b.span,
                        )
                        .with_help("give the link a `mass M at POINT`, or use `pos(LINK.POINT)`"),
                    );
                    return None;
                }
                (WorldWhat::Com(links), Dim::LENGTH)
            }
        };
        self.push_world(what, dim, a, span)
    }

    fn push_world(
        &mut self,
        what: WorldWhat,
        dim: Dim,
        a: &Spanned<crate::syntax::ast::Axis>,
        span: Span,
    ) -> Opt<(RExpr, Option<Dim>)> {
        use crate::syntax::ast::Axis;
        let comp = match a.node {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        };
        let k = u32::try_from(self.model.world.len()).ok()?;
        self.model.world.push(WorldRef { what, comp, span });
        Some((RExpr::World(k), Some(dim)))
    }

    /// `spline(X, [x1, x2, ...], [y1, y2, ...])`: X has the x knots' unit,
    /// the value the y knots'. The knots are numbers (no params), at least
    /// two, x strictly increasing (E0322).
    /// `simm_spline(...)` is the same with OpenSim's SimmSpline end
    /// conditions (`Spline::simm`).
    fn spline(
        &mut self,
        args: &[Expr],
        span: Span,
        ctx: Ctx,
        simm: bool,
    ) -> Opt<(RExpr, Option<Dim>)> {
        let bad = |msg: &str, at: Span| {
            Diagnostic::error("E0322", msg.to_string(), at)
                .with_help("write `spline(X, [x1, x2, ...] UNIT, [y1, y2, ...] UNIT)` with at least two knots, x strictly increasing")
        };
        let [x, xs, ys] = args else {
            self.err(bad(
                &format!("`spline` takes three arguments, found {}", args.len()),
                span,
            ));
            return None;
        };
        let arg = self.expr(x, ctx);
        let kx = self.knots(xs, "x");
        let ky = self.knots(ys, "y");
        let ((rx, dx), (vx, kdx), (vy, kdy)) = (arg?, kx?, ky?);
        if vx.len() != vy.len() {
            self.err(
                bad(
                    &format!("{} x knots but {} y knots", vx.len(), vy.len()),
                    ys.span,
                )
                .with_secondary(xs.span, "the x knots"),
            );
            return None;
        }
        if vx.len() < 2 {
            self.err(bad("a spline needs at least two knots", xs.span));
            return None;
        }
        if let Some(k) = vx.windows(2).position(|w| !matches!(w, [a, b] if a < b)) {
            self.err(bad(
                &format!(
                    "the x knots must increase strictly; knot {} does not",
                    k + 2
                ),
                xs.span,
            ));
            return None;
        }
        if let (Some(want), Some(got)) = (kdx, dx) {
            if want != got {
                self.dim_mismatch(x.span, want, got, Some(xs.span));
                return None;
            }
        }
        let made = if simm {
            Spline::simm(vx, vy)
        } else {
            Spline::natural(vx, vy)
        };
        let Some(sp) = made else {
            self.err(bad("these knots make no spline", span));
            return None;
        };
        Some((RExpr::Spline(Box::new(rx), std::sync::Arc::new(sp)), kdy))
    }

    /// The knots of a spline in SI and their dimension (`None`: all bare
    /// zeros).
    fn knots(&mut self, e: &Expr, which: &str) -> Opt<(Vec<f64>, Option<Dim>)> {
        let ExprKind::Knots(values, unit) = &e.node else {
            let _ = self.expr(e, Ctx::Plain);
            self.err(
                Diagnostic::error(
                    "E0322",
                    format!("the {which} knots of a spline are a list `[a, b, ...]`"),
                    e.span,
                )
                .with_help("write `spline(X, [x1, x2, ...] UNIT, [y1, y2, ...] UNIT)`"),
            );
            return None;
        };
        let (factor, udim) = match unit {
            Some(u) => match parse_unit(&u.node) {
                Some((f, d)) => (f, Some(d)),
                None => {
                    self.err(unknown_unit(u));
                    return None;
                }
            },
            None => (1.0, None),
        };
        let mut out = Vec::new();
        let mut dim: Option<Dim> = udim;
        for v in values {
            let (r, d) = self.expr(v, Ctx::Plain)?;
            if !super::criteria::numbers_only(&r) {
                self.err(
                    Diagnostic::error("E0322", "a knot of a spline must be a number", v.span)
                        .with_label("this depends on a param or const")
                        .with_help(
                            "knots are fixed numbers; a value that follows a param goes in X",
                        ),
                );
                return None;
            }
            let d = match (udim, d) {
                (Some(_), Some(d)) if d != Dim::NONE => {
                    self.err(
                        Diagnostic::error(
                            "E0201",
                            format!("this knot is already {d}, and the list has a unit"),
                            v.span,
                        )
                        .with_help("write the unit either after the list or on each knot"),
                    );
                    return None;
                }
                (Some(u), _) => Some(u),
                (None, d) => d,
            };
            match (dim, d) {
                (Some(a), Some(b)) if a != b => {
                    self.dim_mismatch(v.span, a, b, None);
                    return None;
                }
                (None, Some(b)) => dim = Some(b),
                _ => {}
            }
            out.push(crate::eval::eval(&r, &crate::eval::Env::default()) * factor);
        }
        Some((out, dim))
    }

    fn quantity(&mut self, v: f64, unit: Option<&Spanned<String>>) -> Opt<(RExpr, Option<Dim>)> {
        match unit {
            None => Some((RExpr::Num(v), if v == 0.0 { None } else { Some(Dim::NONE) })),
            Some(u) => match parse_unit(&u.node) {
                Some((f, d)) => Some((RExpr::Num(v * f), Some(d))),
                None => {
                    self.err(unknown_unit(u));
                    None
                }
            },
        }
    }

    fn binary(&mut self, op: BinOp, a: &Expr, b: &Expr, ctx: Ctx) -> Opt<(RExpr, Option<Dim>)> {
        let ra = self.expr(a, ctx);
        let rb = self.expr(b, ctx);
        let ((ra, da), (rb, db)) = (ra?, rb?);
        let rule = match op {
            BinOp::Add | BinOp::Sub => dim::add(da, db).map_err(|e| (e, Some(a.span))),
            BinOp::Mul => Ok(dim::mul(da, db)),
            BinOp::Div => Ok(dim::div(da, db)),
            BinOp::Pow => {
                let literal = match rb {
                    RExpr::Num(n) => Some(n),
                    _ => None,
                };
                dim::pow(da, db, literal).map_err(|e| (e, None))
            }
        };
        match rule {
            Ok(d) => Some((RExpr::Bin(op, Box::new(ra), Box::new(rb)), d)),
            Err((err, other)) => {
                self.dim_error(err, b.span, other);
                None
            }
        }
    }

    fn call(
        &mut self,
        f: &Ident,
        args: &[Expr],
        span: Span,
        ctx: Ctx,
    ) -> Opt<(RExpr, Option<Dim>)> {
        let func = match f.node.as_str() {
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "sqrt" => Func::Sqrt,
            "abs" => Func::Abs,
            "min" => Func::Min,
            "max" => Func::Max,
            other => {
                let d = Diagnostic::error("E0205", format!("unknown function `{other}`"), f.span);
                self.err(did_you_mean(self, d, other, FUNCTIONS.into_iter()));
                // still resolve the arguments: their names are used
                for a in args {
                    let _ = self.expr(a, ctx);
                }
                return None;
            }
        };
        let single = !matches!(func, Func::Min | Func::Max);
        if single && args.len() != 1 {
            self.err(Diagnostic::error(
                "E0205",
                format!("`{}` takes one argument, found {}", f.node, args.len()),
                span,
            ));
            for a in args {
                let _ = self.expr(a, ctx);
            }
            return None;
        }
        let mut rs = Vec::new();
        let mut dims: Vec<Option<Dim>> = Vec::new();
        let mut spans: Vec<Span> = Vec::new();
        let mut ok = true;
        for a in args {
            match self.expr(a, ctx) {
                Some((r, d)) => {
                    rs.push(r);
                    dims.push(d);
                    spans.push(a.span);
                }
                None => ok = false,
            }
        }
        if !ok {
            return None;
        }
        let first = dims.first().copied().flatten();
        let first_span = spans.first().copied().unwrap_or(span);
        // A broken rule: the error, the span it is about, and the operand
        // that fixed the wanted dimension.
        let rule = match func {
            Func::Sin | Func::Cos | Func::Tan => {
                dim::trig(first).map_err(|e| (e, first_span, None))
            }
            Func::Sqrt => dim::sqrt(first).map_err(|e| (e, span, None)),
            Func::Abs => Ok(first),
            Func::Min | Func::Max => dim::same(&dims).map_err(|(fixed, bad, e)| {
                (
                    e,
                    spans.get(bad).copied().unwrap_or(span),
                    spans.get(fixed).copied(),
                )
            }),
        };
        match rule {
            Ok(d) => Some((RExpr::Call(func, rs), d)),
            Err((err, at, other)) => {
                self.dim_error(err, at, other);
                None
            }
        }
    }
    /// A param, const or stage used as a value; stages only inside a later
    /// stage (`ctx`).
    fn value_name(&mut self, n: &str, span: Span, ctx: Ctx) -> Opt<(RExpr, Option<Dim>)> {
        match self.values.get(n).copied() {
            Some((ValueName::Param(p), _)) => {
                if p.idx() >= self.params_done {
                    self.err(
                        Diagnostic::error(
                            "E0101",
                            format!("param `{n}` is used before its declaration"),
                            span,
                        )
                        .with_help("a param's default may use only params declared above it"),
                    );
                    return None;
                }
                self.used_params.insert(p);
                if self.bad_params.contains(&p) {
                    return None;
                }
                Some((RExpr::Param(p), Some(self.model.params[p].dim)))
            }
            Some((ValueName::Const(c), _)) => {
                // Params are evaluated before consts (a const may use any
                // param), so a param's default cannot use a const: it would
                // read NaN.
                if self.params_done < self.model.params.len() {
                    self.err(
                        Diagnostic::error(
                            "E0101",
                            format!("const `{n}` cannot be used in a param's default"),
                            span,
                        )
                        .with_help("a param's default may use only params declared above it; write the value here, or make this param a const"),
                    );
                    return None;
                }
                let d = self.const_dim(c, span)?;
                Some((RExpr::Const(c), d))
            }
            Some((ValueName::Stage(s), def)) => match ctx {
                Ctx::Stage(k) if s.idx() < k => {
                    // A fractional power's unit is no `Dim`: `rhs_for`
                    // checks it against the constraint's own.
                    let d = self.model.stages[s].objective.unit.dim();
                    Some((RExpr::Stage(s), d))
                }
                Ctx::Stage(_) => {
                    self.err(
                        Diagnostic::error(
                            "E0202",
                            format!("stage `{n}` has not run yet at this point"),
                            span,
                        )
                        .with_label("a stage sees only the stages written before it")
                        .with_secondary(def, "defined here"),
                    );
                    None
                }
                Ctx::Plain => {
                    self.err(
                        Diagnostic::error(
                            "E0203",
                            format!("stage `{n}` has a value only inside a later stage"),
                            span,
                        )
                        .with_secondary(def, "defined here"),
                    );
                    None
                }
            },
            None => {
                let d = if self.forces.contains_key(n) || self.links.contains_key(n) {
                    Diagnostic::error(
                        "E0105",
                        format!("`{n}` is not a param, const or stage, so it has no value here"),
                        span,
                    )
                } else {
                    did_you_mean(
                        self,
                        Diagnostic::error("E0101", format!("unknown name `{n}`"), span),
                        n,
                        self.values.keys().map(String::as_str),
                    )
                };
                self.err(d);
                None
            }
        }
    }

    /// The dimension of const `c`, resolving its expression on first use.
    pub(super) fn const_dim(&mut self, c: ConstId, span: Span) -> Opt<Option<Dim>> {
        match self.const_state.get(c.idx()).copied() {
            Some(ConstState::Done(d)) => Some(d),
            Some(ConstState::Busy) => {
                let name = self.model.consts[c].name.clone();
                let def = self.model.consts[c].span;
                let mut d = Diagnostic::error(
                    "E0107",
                    format!("const `{name}` is defined in terms of itself"),
                    span,
                )
                .with_label(format!("`{name}` is needed here to compute `{name}`"));
                if def != span {
                    d = d.with_secondary(def, "defined here");
                }
                self.err(d);
                None
            }
            _ => {
                self.resolve_consts_from(c);
                match self.const_state.get(c.idx()).copied() {
                    Some(ConstState::Done(d)) => Some(d),
                    _ => None,
                }
            }
        }
    }

    /// Resolves const `root` after the consts its expression names, and
    /// those after theirs, with an explicit stack: resolving a const then
    /// finds every const it uses done (or busy: a cycle, E0107), so a
    /// chain of 100,000 consts needs no deeper recursion than one.
    fn resolve_consts_from(&mut self, root: ConstId) {
        let mut stack: Vec<(ConstId, Vec<ConstId>)> = Vec::new();
        self.set_const_state(root, ConstState::Busy);
        stack.push((root, self.const_refs(root)));
        while let Some((c, deps)) = stack.last_mut() {
            if let Some(d) = deps.pop() {
                if matches!(self.const_state.get(d.idx()), Some(ConstState::Todo)) {
                    self.set_const_state(d, ConstState::Busy);
                    let refs = self.const_refs(d);
                    stack.push((d, refs));
                }
                continue;
            }
            let c = *c;
            stack.pop();
            self.resolve_const(c);
        }
    }

    fn set_const_state(&mut self, c: ConstId, state: ConstState) {
        if let Some(s) = self.const_state.get_mut(c.idx()) {
            *s = state;
        }
    }

    /// The consts named in const `c`'s expression, last first (the stack
    /// takes them in the order written).
    fn const_refs(&self, c: ConstId) -> Vec<ConstId> {
        let mut out = Vec::new();
        let mut todo: Vec<&Expr> = self.consts_ast.get(c.idx()).into_iter().collect();
        while let Some(e) = todo.pop() {
            match &e.node {
                ExprKind::Name(n) => {
                    if let Some((ValueName::Const(d), _)) = self.values.get(n) {
                        out.push(*d);
                    }
                }
                ExprKind::Quantity(..) | ExprKind::World(..) => {}
                ExprKind::Neg(a) => todo.push(a),
                ExprKind::Binary(_, a, b) => {
                    todo.push(b);
                    todo.push(a);
                }
                ExprKind::Call(_, args) | ExprKind::Knots(args, _) => {
                    todo.extend(args.iter().rev())
                }
            }
        }
        out.reverse();
        out
    }

    /// Resolves the expression of const `c`, whose consts are done.
    fn resolve_const(&mut self, c: ConstId) {
        let Some(ast) = self.consts_ast.get(c.idx()).cloned() else {
            self.set_const_state(c, ConstState::Done(None));
            return;
        };
        let r = self.expr(&ast, Ctx::Plain);
        let d = r.as_ref().map(|x| x.1);
        if let Some((e, dim)) = r {
            if let Some(k) = self.model.consts.get_mut(c) {
                k.value = Val { e, span: ast.span };
                k.dim = dim.unwrap_or(Dim::NONE);
            }
            self.model.const_order.push(c);
        }
        self.set_const_state(c, ConstState::Done(d.flatten()));
    }

    /// A vector `(x, y, z) UNIT` of dimension `want`, in SI.
    pub(super) fn vector(&mut self, v: &Vector, want: Dim) -> Opt<VecVal> {
        let (factor, udim) = match &v.unit {
            Some(u) => match parse_unit(&u.node) {
                Some((f, d)) => {
                    if d != want {
                        self.dim_mismatch(u.span, want, d, None);
                        return None;
                    }
                    (f, Some(d))
                }
                None => {
                    self.err(unknown_unit(u));
                    return None;
                }
            },
            None => (1.0, None),
        };
        let mut out = Vec::new();
        for c in &v.comps {
            let (r, d) = self.expr(c, Ctx::Plain)?;
            match (udim, d) {
                (Some(_), Some(d)) if d != Dim::NONE => {
                    self.err(
                        Diagnostic::error(
                            "E0201",
                            format!("this component is already {d}, and the vector has a unit"),
                            c.span,
                        )
                        .with_secondary(
                            v.unit.as_ref().map_or(v.span, |u| u.span),
                            "unit of the vector",
                        )
                        .with_help(
                            "write the unit either on the vector or in its components, not both",
                        ),
                    );
                    return None;
                }
                (None, Some(d)) if d != want => {
                    self.dim_mismatch(c.span, want, d, None);
                    return None;
                }
                _ => {}
            }
            let r = match r {
                RExpr::Num(x) => RExpr::Num(x * factor),
                // A negative literal, as common in coordinates: one number
                // (`-x * f` is `-(x * f)` to the bit).
                RExpr::Neg(n) if matches!(*n, RExpr::Num(_)) => match *n {
                    RExpr::Num(x) => RExpr::Num(-x * factor),
                    other => RExpr::Neg(Box::new(other)),
                },
                other if factor != 1.0 => {
                    RExpr::Bin(BinOp::Mul, Box::new(other), Box::new(RExpr::Num(factor)))
                }
                other => other,
            };
            out.push(r);
        }
        let [a, b, c]: [RExpr; 3] = out.try_into().ok()?;
        Some(VecVal {
            c: [a, b, c],
            span: v.span,
        })
    }
}

/// E0324: a world value (it needs the poses) where the poses need it.
pub(super) fn world_in_geometry(span: Span, place: &str) -> Diagnostic {
    Diagnostic::error(
        "E0324",
        format!("{place} cannot use `pos(...)`, `axis(...)`, `com(...)` or `gravity`"),
        span,
    )
    .with_label("this needs the poses of the links, which need this value")
    .with_help("world values may be used in loads, element paths, bounds, stage constraints and test expectations, and in consts used there")
}
