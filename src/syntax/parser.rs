//! Walks pest's pairs into the spanned AST of [`super::ast`]. The grammar
//! guarantees the shape of every pair, so a mismatch here is a bug in this
//! file, never the user's: such places return a syntax diagnostic rather
//! than panic.

use super::ast::*;
use crate::diagnostic::Diagnostic;
use crate::span::{FileId, Span, Spanned};
use pest::iterators::Pair;
use pest::Parser;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/pelv.pest"]
struct PelvParser;

type P<'a> = Pair<'a, Rule>;
type R<T> = Result<T, Diagnostic>;

struct Walker {
    file: FileId,
    /// Where the text walked starts in the file (a piece of it, see
    /// [`by_pieces`]): pest's positions are the piece's.
    offset: usize,
    /// Levels of the expression being walked (see [`MAX_DEPTH`]).
    depth: std::cell::Cell<usize>,
}

/// How deep brackets may nest and how many levels an expression may have
/// (each parenthesis, unary minus, call and operator of a chain is one).
/// Deeper text is E0002 at the place it passes the limit: every later
/// stage walks expressions recursively, so the limit keeps them within
/// any thread's stack (docs/language.md §4.1).
pub const MAX_DEPTH: usize = 256;

fn too_deep(span: Span, what: &str) -> Diagnostic {
    Diagnostic::error(
        "E0002",
        format!("{what} nested more than {MAX_DEPTH} levels deep"),
        span,
    )
    .with_label(format!("level {} starts here", MAX_DEPTH + 1))
    .with_help("split it, e.g. into consts that name its parts")
}

/// What the coarse scan of a text ([`Lexemes`]) sees: brackets, line ends,
/// words (their end) and any other character, outside comments and
/// strings, blanks left out. Enough to count brackets and find the lines
/// that start with a keyword before pest runs.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Lexeme {
    Open,
    Close,
    LineEnd,
    Word(usize),
    Other,
}

/// The [`Lexeme`]s of a text with their byte positions. Comments and
/// strings are skipped as the grammar reads them: `//` to a line feed or
/// carriage return, `/*` to `*/`, a string to its quote or the line's end.
struct Lexemes<'a> {
    bytes: &'a [u8],
    i: usize,
}

impl<'a> Lexemes<'a> {
    fn new(text: &'a str) -> Lexemes<'a> {
        Lexemes {
            bytes: text.as_bytes(),
            i: 0,
        }
    }

    /// The first position at or after `from` where `stop` holds (the end
    /// of the text if nowhere).
    fn seek(&self, from: usize, stop: impl Fn(&[u8]) -> bool) -> usize {
        (from..self.bytes.len())
            .find(|&k| self.bytes.get(k..).is_some_and(&stop))
            .unwrap_or(self.bytes.len())
    }
}

impl Iterator for Lexemes<'_> {
    type Item = (usize, Lexeme);

    fn next(&mut self) -> Option<(usize, Lexeme)> {
        let word = |c: &u8| c.is_ascii_alphanumeric() || *c == b'_';
        loop {
            let i = self.i;
            let b = *self.bytes.get(i)?;
            let next = self.bytes.get(i + 1).copied();
            self.i = i + 1;
            let l = match b {
                b' ' | b'\t' => continue,
                b'\n' | b'\r' => Lexeme::LineEnd,
                b'/' if next == Some(b'/') => {
                    self.i =
                        self.seek(i, |r| r.first().is_some_and(|c| *c == b'\n' || *c == b'\r'));
                    continue;
                }
                b'/' if next == Some(b'*') => {
                    self.i = (self.seek(i + 2, |r| r.starts_with(b"*/")) + 2).min(self.bytes.len());
                    continue;
                }
                b'"' => {
                    let end = self.seek(i + 1, |r| {
                        r.first().is_some_and(|c| *c == b'"' || *c == b'\n')
                    });
                    self.i = if self.bytes.get(end) == Some(&b'"') {
                        end + 1
                    } else {
                        end
                    };
                    Lexeme::Other
                }
                b'(' | b'[' | b'{' => Lexeme::Open,
                b')' | b']' | b'}' => Lexeme::Close,
                c if word(&c) => {
                    self.i = self.seek(i, |r| r.first().is_some_and(|c| !word(c)));
                    Lexeme::Word(self.i)
                }
                _ => Lexeme::Other,
            };
            return Some((i, l));
        }
    }
}

fn is_punct(r: Rule) -> bool {
    matches!(
        r,
        Rule::lbrace
            | Rule::rbrace
            | Rule::lparen
            | Rule::rparen
            | Rule::lbracket
            | Rule::rbracket
            | Rule::comma
            | Rule::assign
            | Rule::arrow
            | Rule::dot
            | Rule::EOI
    )
}

/// Whether `r` is a keyword rule (`kw_*`), looked up in a table made once
/// from the rules' names, not by formatting the name at every pair.
fn is_kw(r: Rule) -> bool {
    static KW: std::sync::OnceLock<Vec<bool>> = std::sync::OnceLock::new();
    let table = KW.get_or_init(|| {
        let all = Rule::all_rules();
        let mut t = vec![false; all.iter().map(|&r| r as usize + 1).max().unwrap_or(0)];
        for &r in all {
            if let Some(e) = t.get_mut(r as usize) {
                *e = format!("{r:?}").starts_with("kw_");
            }
        }
        t
    });
    table.get(r as usize).copied().unwrap_or(false)
}

/// The meaningful children of a pair: no punctuation, no keywords.
fn kids(p: P<'_>) -> Vec<P<'_>> {
    p.into_inner()
        .filter(|c| !is_punct(c.as_rule()) && !is_kw(c.as_rule()))
        .collect()
}

impl Walker {
    fn span(&self, p: &P<'_>) -> Span {
        let s = p.as_span();
        // A rule that ends in an optional or repeated part keeps the blanks
        // pest skipped before trying it; a span ends at its last token.
        let start = self.offset + s.start();
        Span::new(self.file, start, start + s.as_str().trim_end().len())
    }

    fn bug(&self, p: &P<'_>, what: &str) -> Diagnostic {
        Diagnostic::error(
            "E0001",
            format!("internal parser error: unexpected {what}"),
            self.span(p),
        )
    }

    /// A double-quoted string without its quotes; the span covers the quotes.
    fn string(&self, p: &P<'_>) -> Spanned<String> {
        let raw = p.as_str();
        let text = raw.get(1..raw.len().saturating_sub(1)).unwrap_or("");
        Spanned::new(text.to_string(), self.span(p))
    }

    fn ident(&self, p: &P<'_>) -> Ident {
        Spanned::new(p.as_str().to_string(), self.span(p))
    }

    fn take<'a>(&self, it: &mut std::vec::IntoIter<P<'a>>, parent: &P<'_>) -> R<P<'a>> {
        it.next().ok_or_else(|| self.bug(parent, "end of rule"))
    }

    fn file(&self, p: P<'_>) -> R<File> {
        let mut items = Vec::new();
        for c in kids(p) {
            items.push(self.item(c)?);
        }
        Ok(File { items })
    }

    fn item(&self, p: P<'_>) -> R<Item> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let pc = p.clone();
        let mut it = kids(p).into_iter();
        let kind = match rule {
            Rule::param | Rule::const_item => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let e = self.expr(self.take(&mut it, &pc)?)?;
                if rule == Rule::param {
                    let range = match it.next() {
                        Some(r) => {
                            let rc = r.clone();
                            let mut ri = kids(r).into_iter();
                            let lo = self.expr(self.take(&mut ri, &rc)?)?;
                            let hi = self.expr(self.take(&mut ri, &rc)?)?;
                            Some((lo, hi))
                        }
                        None => None,
                    };
                    ItemKind::Param(name, e, range)
                } else {
                    ItemKind::Const(name, e)
                }
            }
            Rule::gravity => ItemKind::Gravity(self.vector(self.take(&mut it, &pc)?)?),
            Rule::link => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let mut stmts = Vec::new();
                for s in it {
                    stmts.push(self.link_stmt(s)?);
                }
                ItemKind::Link(name, stmts)
            }
            Rule::merge => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                ItemKind::Merge(name, it.map(|c| self.ident(&c)).collect())
            }
            Rule::muscle | Rule::ligament => {
                let kind = if rule == Rule::muscle {
                    ElementKind::Muscle
                } else {
                    ElementKind::Ligament
                };
                let name = self.ident(&self.take(&mut it, &pc)?);
                let mut stmts = Vec::new();
                for s in it {
                    let sp = self.span(&s);
                    let r = s.as_rule();
                    let sc = s.clone();
                    let inner = kids(s);
                    stmts.push(match r {
                        Rule::element_path => {
                            let mut pts = Vec::new();
                            let mut whens: Vec<Option<When>> = Vec::new();
                            for q in inner {
                                if q.as_rule() == Rule::point_when {
                                    let wsp = self.span(&q);
                                    let qc = q.clone();
                                    let mut wi = kids(q).into_iter();
                                    let value = self.expr(self.take(&mut wi, &qc)?)?;
                                    let lo = self.expr(self.take(&mut wi, &qc)?)?;
                                    let hi = self.expr(self.take(&mut wi, &qc)?)?;
                                    if let Some(slot) = whens.last_mut() {
                                        *slot = Some(When {
                                            value,
                                            lo,
                                            hi,
                                            span: wsp,
                                        });
                                    }
                                    continue;
                                }
                                pts.push(self.point_ref(q)?);
                                whens.push(None);
                            }
                            ElementStmt::Path(pts, whens, sp)
                        }
                        Rule::element_pcsa | Rule::element_fmax | Rule::element_weight => {
                            let e = inner
                                .into_iter()
                                .next()
                                .ok_or_else(|| self.bug(&sc, "empty statement"))?;
                            let e = self.expr(e)?;
                            match r {
                                Rule::element_pcsa => ElementStmt::Pcsa(e, sp),
                                Rule::element_fmax => ElementStmt::Fmax(e, sp),
                                _ => ElementStmt::Weight(e, sp),
                            }
                        }
                        Rule::element_wrap => {
                            let mut wi = inner.into_iter();
                            let link = self.ident(&self.take(&mut wi, &sc)?);
                            let surf = self.ident(&self.take(&mut wi, &sc)?);
                            let range = match wi.next() {
                                Some(rg) => {
                                    let rc = rg.clone();
                                    let mut ri = kids(rg).into_iter();
                                    let a = self.take(&mut ri, &rc)?;
                                    let b = self.take(&mut ri, &rc)?;
                                    Some((
                                        Spanned::new(a.as_str().to_string(), self.span(&a)),
                                        Spanned::new(b.as_str().to_string(), self.span(&b)),
                                    ))
                                }
                                None => None,
                            };
                            ElementStmt::Wrap(link, surf, range, sp)
                        }
                        _ => return Err(self.bug(&sc, "element statement")),
                    });
                }
                ItemKind::Element(kind, name, stmts)
            }
            Rule::actuator => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let coord = self.ident(&self.take(&mut it, &pc)?);
                let mut stmts = vec![ElementStmt::On(coord)];
                for s in it {
                    let sp = self.span(&s);
                    let r = s.as_rule();
                    let sc = s.clone();
                    let mut inner = kids(s).into_iter();
                    let e = self.expr(self.take(&mut inner, &sc)?)?;
                    stmts.push(match r {
                        Rule::actuator_optimal => ElementStmt::Optimal(e, sp),
                        Rule::actuator_control => {
                            let hi = self.expr(self.take(&mut inner, &sc)?)?;
                            ElementStmt::Control(e, hi, sp)
                        }
                        Rule::element_weight => ElementStmt::Weight(e, sp),
                        _ => return Err(self.bug(&sc, "actuator statement")),
                    });
                }
                ItemKind::Element(ElementKind::Actuator, name, stmts)
            }
            Rule::couple => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let e = self.expr(self.take(&mut it, &pc)?)?;
                ItemKind::Couple(name, e)
            }
            Rule::joint => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let first = self.ident(&self.take(&mut it, &pc)?);
                let second = self.ident(&self.take(&mut it, &pc)?);
                let at = self.point_ref(self.take(&mut it, &pc)?)?;
                let (axes, rotation, motion) = self.joint_stmts(it)?;
                ItemKind::Joint {
                    name,
                    first,
                    second,
                    at,
                    axes,
                    rotation,
                    motion,
                }
            }
            Rule::load => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let mut stmts = Vec::new();
                for s in it {
                    let r = s.as_rule();
                    let sc = s.clone();
                    let mut k = kids(s).into_iter();
                    let c = self.take(&mut k, &sc)?;
                    stmts.push(match r {
                        Rule::load_on => LoadStmt::On(self.ident(&c)),
                        Rule::load_at => LoadStmt::At(self.point_ref(c)?),
                        Rule::load_force | Rule::load_moment => {
                            let v = self.vector(c)?;
                            let frame = match k.next() {
                                Some(f) => {
                                    let fc = f.clone();
                                    Some(self.ident(&self.take(&mut kids(f).into_iter(), &fc)?))
                                }
                                None => None,
                            };
                            if r == Rule::load_force {
                                LoadStmt::Force(v, frame)
                            } else {
                                LoadStmt::Moment(v, frame)
                            }
                        }
                        _ => return Err(self.bug(&sc, "load statement")),
                    });
                }
                ItemKind::Load(name, stmts)
            }
            Rule::bound => ItemKind::Bound(self.constraint(self.take(&mut it, &pc)?)?),
            Rule::group => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let sel = self.selector(self.take(&mut it, &pc)?)?;
                ItemKind::Group(name, sel)
            }
            Rule::stage => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let objective = self.objective(self.take(&mut it, &pc)?)?;
                let mut constraints = Vec::new();
                for c in it {
                    constraints.push(self.constraint(c)?);
                }
                ItemKind::Stage {
                    name,
                    objective,
                    constraints,
                }
            }
            Rule::study => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let mut stmts = Vec::new();
                for s in it {
                    stmts.push(self.study_stmt(s)?);
                }
                ItemKind::Study(name, stmts)
            }
            Rule::test => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let mut stmts = Vec::new();
                for s in it {
                    stmts.push(self.test_stmt(s)?);
                }
                ItemKind::Test(name, stmts)
            }
            Rule::import => {
                let s = self.take(&mut it, &pc)?;
                ItemKind::Import(self.string(&s))
            }
            Rule::mirror => {
                let ax = self.axis(&self.take(&mut it, &pc)?);
                let mut items = Vec::new();
                for c in it {
                    items.push(self.item(c)?);
                }
                ItemKind::Mirror(ax, items)
            }
            _ => return Err(self.bug(&pc, "item")),
        };
        Ok(Spanned::new(kind, span))
    }

    fn axis(&self, p: &P<'_>) -> Spanned<Axis> {
        let a = match p.as_str() {
            "x" => Axis::X,
            "y" => Axis::Y,
            _ => Axis::Z,
        };
        Spanned::new(a, self.span(p))
    }

    fn link_stmt(&self, p: P<'_>) -> R<LinkStmt> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let pc = p.clone();
        let mut it = kids(p).into_iter();
        Ok(match rule {
            Rule::link_parent => LinkStmt::Parent(self.ident(&self.take(&mut it, &pc)?)),
            Rule::link_origin => LinkStmt::Origin(self.vector(self.take(&mut it, &pc)?)?),
            Rule::link_rotate => {
                let ax = self.axis(&self.take(&mut it, &pc)?);
                LinkStmt::Rotate(ax, self.expr(self.take(&mut it, &pc)?)?)
            }
            Rule::link_point => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                LinkStmt::Point(name, self.vector(self.take(&mut it, &pc)?)?)
            }
            Rule::link_mass => {
                let m = self.expr(self.take(&mut it, &pc)?)?;
                let loc = self.take(&mut it, &pc)?;
                let at = if loc.as_rule() == Rule::vector {
                    PointRef::OwnVec(self.vector(loc)?)
                } else {
                    let r = self.point_ref(loc)?;
                    match r {
                        PointRef::Named(..) | PointRef::Local(..) => r,
                        PointRef::Own(i) => PointRef::Own(i),
                        PointRef::OwnVec(v) => PointRef::OwnVec(v),
                    }
                };
                LinkStmt::Mass(m, at, span)
            }
            Rule::link_fixed => LinkStmt::Fixed(span),
            Rule::link_wrap => {
                let name = self.ident(&self.take(&mut it, &pc)?);
                let sh = self.take(&mut it, &pc)?;
                let shc = sh.clone();
                let shr = sh.as_rule();
                let mut si = kids(sh).into_iter();
                let shape = match shr {
                    Rule::wrap_cylinder => WrapShape::Cylinder {
                        radius: self.expr(self.take(&mut si, &shc)?)?,
                        length: self.expr(self.take(&mut si, &shc)?)?,
                    },
                    Rule::wrap_sphere => WrapShape::Sphere {
                        radius: self.expr(self.take(&mut si, &shc)?)?,
                    },
                    Rule::wrap_ellipsoid => WrapShape::Ellipsoid {
                        radii: self.vector(self.take(&mut si, &shc)?)?,
                    },
                    _ => return Err(self.bug(&shc, "wrap shape")),
                };
                let at = self.vector(self.take(&mut it, &pc)?)?;
                let mut orient = None;
                let mut quadrant = None;
                let mut method = None;
                for q in it {
                    let qc = q.clone();
                    let qr = q.as_rule();
                    let mut qi = kids(q).into_iter();
                    let v = self.take(&mut qi, &qc)?;
                    match qr {
                        Rule::wrap_orient => orient = Some(self.vector(v)?),
                        Rule::wrap_quadrant => {
                            quadrant = Some(Spanned::new(v.as_str().to_string(), self.span(&v)))
                        }
                        Rule::wrap_method => {
                            method = Some(Spanned::new(v.as_str().to_string(), self.span(&v)))
                        }
                        _ => return Err(self.bug(&qc, "wrap statement")),
                    }
                }
                LinkStmt::Wrap(Box::new(WrapSurface {
                    name,
                    shape,
                    at,
                    orient,
                    quadrant,
                    method,
                    span,
                }))
            }
            _ => return Err(self.bug(&pc, "link statement")),
        })
    }

    fn point_ref(&self, p: P<'_>) -> R<PointRef> {
        let pc = p.clone();
        let mut it = kids(p).into_iter();
        let link = self.ident(&self.take(&mut it, &pc)?);
        Ok(match it.next() {
            None => PointRef::Own(link),
            Some(c) if c.as_rule() == Rule::vector => PointRef::Local(link, self.vector(c)?),
            Some(c) => PointRef::Named(link, self.ident(&c)),
        })
    }

    fn vector(&self, p: P<'_>) -> R<Vector> {
        let span = self.span(&p);
        let pc = p.clone();
        let mut it = kids(p).into_iter();
        let a = self.expr(self.take(&mut it, &pc)?)?;
        let b = self.expr(self.take(&mut it, &pc)?)?;
        let c = self.expr(self.take(&mut it, &pc)?)?;
        let unit = it
            .next()
            .map(|u| Spanned::new(u.as_str().to_string(), self.span(&u)));
        Ok(Vector {
            comps: [a, b, c],
            unit,
            span,
        })
    }

    /// Precedence climbing over the flat operand/operator list of `expr`.
    fn expr(&self, p: P<'_>) -> R<Expr> {
        let pc = p.clone();
        let toks = kids(p);
        let mut pos = 0usize;
        let e = self.climb(&toks, &mut pos, 0, &pc)?;
        if pos != toks.len() {
            return Err(self.bug(&pc, "trailing tokens in expression"));
        }
        Ok(e)
    }

    fn prec(r: Rule) -> Option<(u8, bool)> {
        // (precedence, right-associative)
        match r {
            Rule::op_add | Rule::op_sub => Some((1, false)),
            Rule::op_mul | Rule::op_div => Some((2, false)),
            Rule::op_pow => Some((4, true)),
            _ => None,
        }
    }

    /// One more level of expression at the token at `pos`: E0002 past
    /// [`MAX_DEPTH`].
    fn deeper(&self, toks: &[P<'_>], pos: usize, pc: &P<'_>) -> R<()> {
        let d = self.depth.get() + 1;
        if d > MAX_DEPTH {
            let span = toks
                .get(pos)
                .map_or_else(|| self.span(pc), |t| self.span(t));
            return Err(too_deep(span, "this expression is"));
        }
        self.depth.set(d);
        Ok(())
    }

    /// The levels of an expression are those of the climbs it is inside
    /// plus the operators each has applied so far, which bounds both this
    /// walker's recursion and the depth of the tree it builds.
    fn climb(&self, toks: &[P<'_>], pos: &mut usize, min: u8, pc: &P<'_>) -> R<Expr> {
        let entry = self.depth.get();
        let r = self.climb_levels(toks, pos, min, pc);
        self.depth.set(entry);
        r
    }

    fn climb_levels(&self, toks: &[P<'_>], pos: &mut usize, min: u8, pc: &P<'_>) -> R<Expr> {
        self.deeper(toks, *pos, pc)?;
        let mut lhs = self.unary(toks, pos, pc)?;
        while let Some(op) = toks.get(*pos) {
            let Some((prec, right)) = Self::prec(op.as_rule()) else {
                break;
            };
            if prec < min {
                break;
            }
            let bop = match op.as_rule() {
                Rule::op_add => BinOp::Add,
                Rule::op_sub => BinOp::Sub,
                Rule::op_mul => BinOp::Mul,
                Rule::op_div => BinOp::Div,
                _ => BinOp::Pow,
            };
            let at = *pos;
            *pos += 1;
            let next_min = if right { prec } else { prec + 1 };
            let rhs = self.climb(toks, pos, next_min, pc)?;
            // The node this operator makes is one level above both sides.
            self.deeper(toks, at, pc)?;
            let span = lhs.span.to(rhs.span);
            lhs = Spanned::new(ExprKind::Binary(bop, Box::new(lhs), Box::new(rhs)), span);
        }
        Ok(lhs)
    }

    /// Unary minus binds looser than `^` (so `-x^2` is `-(x^2)`) and
    /// tighter than `*`.
    fn unary(&self, toks: &[P<'_>], pos: &mut usize, pc: &P<'_>) -> R<Expr> {
        let t = toks
            .get(*pos)
            .ok_or_else(|| self.bug(pc, "end of expression"))?;
        if t.as_rule() == Rule::op_neg {
            let start = self.span(t);
            *pos += 1;
            let inner = self.climb(toks, pos, 3, pc)?;
            let span = start.to(inner.span);
            return Ok(Spanned::new(ExprKind::Neg(Box::new(inner)), span));
        }
        *pos += 1;
        self.operand(t.clone())
    }

    fn operand(&self, p: P<'_>) -> R<Expr> {
        let span = self.span(&p);
        let pc = p.clone();
        Ok(match p.as_rule() {
            Rule::quantity => {
                let mut it = kids(p).into_iter();
                let n = self.take(&mut it, &pc)?;
                let v: f64 = n.as_str().parse().map_err(|_| {
                    Diagnostic::error("E0001", "this number cannot be read", self.span(&n))
                })?;
                let unit = it
                    .next()
                    .map(|u| Spanned::new(u.as_str().to_string(), self.span(&u)));
                Spanned::new(ExprKind::Quantity(v, unit), span)
            }
            Rule::name_ref => Spanned::new(ExprKind::Name(p.as_str().trim().to_string()), span),
            Rule::component => {
                let mut it = kids(p).into_iter();
                let w = self.take(&mut it, &pc)?;
                let ax = self.take(&mut it, &pc)?;
                let axis = Spanned::new(
                    match ax.as_str() {
                        "x" => Axis::X,
                        "y" => Axis::Y,
                        _ => Axis::Z,
                    },
                    self.span(&ax),
                );
                let wc = w.clone();
                let mut k = kids(w).into_iter();
                let v = match k.next() {
                    None => WorldVec::Gravity,
                    Some(c) if c.as_rule() == Rule::world_com => {
                        let cc = c.clone();
                        WorldVec::Com(self.ident(&self.take(&mut kids(c).into_iter(), &cc)?))
                    }
                    Some(c) if c.as_rule() == Rule::point_ref => {
                        WorldVec::Pos(Box::new(self.point_ref(c)?))
                    }
                    Some(c) => {
                        let a = self.take(&mut k, &wc)?;
                        WorldVec::Axis(
                            self.ident(&c),
                            match a.as_str() {
                                "x" => Axis::X,
                                "y" => Axis::Y,
                                _ => Axis::Z,
                            },
                        )
                    }
                };
                Spanned::new(ExprKind::World(Box::new(v), axis), span)
            }
            Rule::call => {
                let mut it = kids(p).into_iter();
                let f = self.ident(&self.take(&mut it, &pc)?);
                let mut args = Vec::new();
                for a in it {
                    args.push(match a.as_rule() {
                        Rule::knots => self.knots(a)?,
                        _ => self.expr(a)?,
                    });
                }
                Spanned::new(ExprKind::Call(f, args), span)
            }
            Rule::expr => self.expr(p)?,
            _ => return Err(self.bug(&pc, "operand")),
        })
    }

    /// `[a, b, ...] UNIT`
    fn knots(&self, p: P<'_>) -> R<Expr> {
        let span = self.span(&p);
        let mut values = Vec::new();
        let mut unit = None;
        for c in kids(p) {
            match c.as_rule() {
                Rule::unit => unit = Some(Spanned::new(c.as_str().to_string(), self.span(&c))),
                _ => values.push(self.expr(c)?),
            }
        }
        Ok(Spanned::new(ExprKind::Knots(values, unit), span))
    }

    fn selector(&self, p: P<'_>) -> R<Selector> {
        let span = self.span(&p);
        let mut terms = Vec::new();
        let mut add = true;
        for c in kids(p) {
            match c.as_rule() {
                Rule::sel_op => add = c.as_str() == "+",
                Rule::sel_pattern => {
                    terms.push((
                        add,
                        Spanned::new(SelTerm::Pattern(c.as_str().to_string()), self.span(&c)),
                    ));
                }
                Rule::sel_list => {
                    let sp = self.span(&c);
                    let mut list = Vec::new();
                    for s in kids(c) {
                        list.push(self.selector(s)?);
                    }
                    terms.push((add, Spanned::new(SelTerm::List(list), sp)));
                }
                _ => return Err(self.bug(&c, "selector")),
            }
        }
        Ok(Selector { terms, span })
    }

    /// A joint body: `axes LINK`, `hinge (x, y, z)`, `weld`, and the
    /// statements of a joint-defined motion; a repeated statement is left
    /// for the resolver to refuse.
    #[allow(clippy::type_complexity)]
    fn joint_stmts(
        &self,
        it: std::vec::IntoIter<P<'_>>,
    ) -> R<(
        Option<Ident>,
        Option<Spanned<JointRotation>>,
        Vec<Spanned<MotionStmt>>,
    )> {
        let mut axes = None;
        let mut rotation = None;
        let mut motion = Vec::new();
        for s in it {
            let sp = self.span(&s);
            let sc = s.clone();
            let rule = s.as_rule();
            let mut k = kids(s).into_iter();
            match rule {
                Rule::joint_axes => {
                    axes = Some(self.ident(&self.take(&mut k, &sc)?));
                }
                Rule::joint_hinge => {
                    let dir = self.joint_dir(self.take(&mut k, &sc)?)?;
                    match k.next() {
                        Some(e) => {
                            motion.push(Spanned::new(MotionStmt::Rotate(dir, self.expr(e)?), sp))
                        }
                        None => {
                            rotation = Some(Spanned::new(
                                JointRotation::Hinge(Box::new(dir_vector(dir))),
                                sp,
                            ))
                        }
                    }
                }
                Rule::joint_weld => rotation = Some(Spanned::new(JointRotation::Weld, sp)),
                Rule::joint_ball => {
                    let v = self.vector(self.take(&mut k, &sc)?)?;
                    motion.push(Spanned::new(MotionStmt::Ball(Box::new(v)), sp));
                }
                Rule::joint_rotate | Rule::joint_translate => {
                    let dir = self.joint_dir(self.take(&mut k, &sc)?)?;
                    let e = self.expr(self.take(&mut k, &sc)?)?;
                    let m = if rule == Rule::joint_rotate {
                        MotionStmt::Rotate(dir, e)
                    } else {
                        MotionStmt::Translate(dir, e)
                    };
                    motion.push(Spanned::new(m, sp));
                }
                Rule::joint_orient => {
                    let v = self.vector(self.take(&mut k, &sc)?)?;
                    motion.push(Spanned::new(MotionStmt::Orient(Box::new(v)), sp));
                }
                Rule::joint_child => {
                    let c = self.take(&mut k, &sc)?;
                    let orient = sc
                        .clone()
                        .into_inner()
                        .any(|x| x.as_rule() == Rule::kw_orient);
                    let m = match c.as_rule() {
                        Rule::vector if orient => {
                            MotionStmt::ChildOrient(Box::new(self.vector(c)?))
                        }
                        Rule::vector => MotionStmt::ChildAt(PointRef::OwnVec(self.vector(c)?)),
                        _ => MotionStmt::ChildAt(self.point_ref(c)?),
                    };
                    motion.push(Spanned::new(m, sp));
                }
                _ => return Err(self.bug(&sc, "joint statement")),
            }
        }
        Ok((axes, rotation, motion))
    }

    /// `x`, `y`, `z` or a vector.
    fn joint_dir(&self, p: P<'_>) -> R<JointDir> {
        let pc = p.clone();
        let inner = kids(p)
            .into_iter()
            .next()
            .ok_or_else(|| self.bug(&pc, "joint axis"))?;
        Ok(match inner.as_rule() {
            Rule::axis => JointDir::Named(Spanned::new(
                match inner.as_str() {
                    "x" => Axis::X,
                    "y" => Axis::Y,
                    _ => Axis::Z,
                },
                self.span(&inner),
            )),
            _ => JointDir::Vector(Box::new(self.vector(inner)?)),
        })
    }

    fn measure(&self, p: P<'_>) -> R<Measure> {
        let span = self.span(&p);
        let pc = p.clone();
        let mut quantity = Quantity::Stress;
        let mut sel = None;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::kw_force => quantity = Quantity::Force,
                Rule::kw_stress => quantity = Quantity::Stress,
                Rule::kw_activation => quantity = Quantity::Activation,
                Rule::kw_norm => quantity = Quantity::Norm,
                Rule::selector => sel = Some(self.selector(c)?),
                _ => {}
            }
        }
        Ok(Measure {
            quantity,
            selector: sel.ok_or_else(|| self.bug(&pc, "measure"))?,
            span,
        })
    }

    fn objective(&self, p: P<'_>) -> R<Spanned<Objective>> {
        let span = self.span(&p);
        let pc = p.clone();
        let crit = kids(p)
            .into_iter()
            .next()
            .ok_or_else(|| self.bug(&pc, "objective"))?;
        Ok(Spanned::new(
            Objective {
                terms: self.criteria(crit)?,
            },
            span,
        ))
    }

    /// `TERM + TERM + ...`
    fn criteria(&self, p: P<'_>) -> R<Vec<Term>> {
        let mut terms = Vec::new();
        let mut minus = false;
        for c in kids(p) {
            match c.as_rule() {
                Rule::crit_term => {
                    let mut t = self.term(c)?;
                    if minus {
                        // `a - w * b` is `a + (-w) * b`: the resolver refuses
                        // the negative weight by name (E0314).
                        let sp = t.weight.as_ref().map_or(t.criterion.span, |w| w.span);
                        let w = t
                            .weight
                            .take()
                            .unwrap_or_else(|| Spanned::new(ExprKind::Quantity(1.0, None), sp));
                        t.weight = Some(Spanned::new(ExprKind::Neg(Box::new(w)), sp));
                    }
                    terms.push(t);
                }
                Rule::op_sub => minus = true,
                _ => minus = false,
            }
        }
        Ok(terms)
    }

    fn term(&self, p: P<'_>) -> R<Term> {
        let span = self.span(&p);
        let pc = p.clone();
        let mut weight = None;
        let mut criterion = None;
        for c in kids(p) {
            match c.as_rule() {
                Rule::crit_weight => {
                    let cc = c.clone();
                    let sp = self.span(&c);
                    let mut neg = false;
                    let mut w = None;
                    for k in kids(c) {
                        match k.as_rule() {
                            Rule::op_neg => neg = true,
                            Rule::lparen | Rule::rparen => {}
                            _ => w = Some(k),
                        }
                    }
                    let w = w.ok_or_else(|| self.bug(&cc, "weight"))?;
                    let e = match w.as_rule() {
                        Rule::expr => self.expr(w)?,
                        _ => self.operand(w)?,
                    };
                    weight = Some(if neg {
                        Spanned::new(ExprKind::Neg(Box::new(e)), sp)
                    } else {
                        e
                    });
                }
                Rule::op_mul => {}
                _ => criterion = Some(self.criterion(c)?),
            }
        }
        Ok(Term {
            weight,
            criterion: criterion.ok_or_else(|| self.bug(&pc, "criterion"))?,
            span,
        })
    }

    fn criterion(&self, p: P<'_>) -> R<Criterion> {
        let span = self.span(&p);
        let pc = p.clone();
        match p.as_rule() {
            Rule::measure => Ok(Criterion {
                aggregate: Aggregate::One,
                measure: self.measure(p)?,
                span,
            }),
            Rule::measure_max => {
                let m = kids(p)
                    .into_iter()
                    .next()
                    .ok_or_else(|| self.bug(&pc, "max"))?;
                Ok(Criterion {
                    aggregate: Aggregate::Max,
                    measure: self.measure(m)?,
                    span,
                })
            }
            Rule::measure_sum => {
                let mut weighted = false;
                let mut power = None;
                let mut measure = None;
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::kw_weight => weighted = true,
                        Rule::power => {
                            let cc = c.clone();
                            let v = kids(c)
                                .into_iter()
                                .next()
                                .ok_or_else(|| self.bug(&cc, "power"))?;
                            let x: f64 = v.as_str().parse().map_err(|_| self.bug(&v, "power"))?;
                            power = Some(Spanned::new(x, self.span(&v)));
                        }
                        Rule::measure => measure = Some(self.measure(c)?),
                        _ => {}
                    }
                }
                Ok(Criterion {
                    aggregate: Aggregate::Sum { weighted, power },
                    measure: measure.ok_or_else(|| self.bug(&pc, "sum"))?,
                    span,
                })
            }
            _ => Err(self.bug(&pc, "criterion")),
        }
    }

    fn constraint(&self, p: P<'_>) -> R<Constraint> {
        let span = self.span(&p);
        let pc = p.clone();
        let mut it = kids(p).into_iter();
        let l = self.take(&mut it, &pc)?;
        if l.as_rule() == Rule::friction {
            return self.friction(l, span);
        }
        let lhs = match l.as_rule() {
            Rule::criteria => {
                let mut terms = self.criteria(l)?;
                match terms.as_slice() {
                    [Term {
                        weight: None,
                        criterion:
                            Criterion {
                                aggregate: Aggregate::Max,
                                ..
                            },
                        ..
                    }] => ConstraintLhs::Max(terms.remove(0).criterion.measure),
                    [Term {
                        weight: None,
                        criterion:
                            Criterion {
                                aggregate: Aggregate::One,
                                measure:
                                    Measure {
                                        quantity: Quantity::Norm,
                                        ..
                                    },
                                ..
                            },
                        ..
                    }] => ConstraintLhs::Norm(terms.remove(0).criterion.measure),
                    _ => ConstraintLhs::Criteria(terms),
                }
            }
            _ => {
                let lc = l.clone();
                let mut tk = kids(l).into_iter();
                let sel = self.selector(self.take(&mut tk, &lc)?)?;
                let comp = tk.next().map(|c| self.ident(&c));
                ConstraintLhs::Target(sel, comp)
            }
        };
        let c = self.take(&mut it, &pc)?;
        let cmp = match c.as_str() {
            "<=" => Cmp::Le,
            ">=" => Cmp::Ge,
            _ => Cmp::Eq,
        };
        let cmp = Spanned::new(cmp, self.span(&c));
        let rhs = self.expr(self.take(&mut it, &pc)?)?;
        Ok(Constraint {
            lhs,
            cmp,
            rhs,
            span,
            mirrored: false,
        })
    }

    /// `JOINT friction MU normal (x, y, z)`: the coefficient stands where
    /// a comparison's right side does.
    fn friction(&self, p: P<'_>, span: Span) -> R<Constraint> {
        let pc = p.clone();
        let mut it = kids(p).into_iter();
        let joint = self.ident(&self.take(&mut it, &pc)?);
        let mu = self.expr(self.take(&mut it, &pc)?)?;
        let normal = self.vector(self.take(&mut it, &pc)?)?;
        Ok(Constraint {
            lhs: ConstraintLhs::Friction(joint, Box::new(normal)),
            cmp: Spanned::new(Cmp::Le, span),
            rhs: mu,
            span,
            mirrored: false,
        })
    }

    fn study_stmt(&self, p: P<'_>) -> R<StudyStmt> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let pc = p.clone();
        if rule == Rule::bound {
            let c = kids(p)
                .into_iter()
                .next()
                .ok_or_else(|| self.bug(&pc, "bound"))?;
            return Ok(StudyStmt::Bound(self.constraint(c)?));
        }
        let mut it = kids(p).into_iter();
        match rule {
            Rule::sweep_table => {
                let s = self.take(&mut it, &pc)?;
                return Ok(StudyStmt::SweepTable {
                    path: self.string(&s),
                    span,
                });
            }
            Rule::sweep_paired => {
                let mut params = Vec::new();
                let mut rows = Vec::new();
                for c in it {
                    if c.as_rule() == Rule::paired_row {
                        let row_span = self.span(&c);
                        let mut vs = Vec::new();
                        for v in kids(c) {
                            vs.push(self.expr(v)?);
                        }
                        rows.push(Spanned::new(vs, row_span));
                    } else {
                        params.push(self.ident(&c));
                    }
                }
                return Ok(StudyStmt::SweepPaired { params, rows, span });
            }
            Rule::map_column => {
                let column = self.string(&self.take(&mut it, &pc)?);
                let param = self.ident(&self.take(&mut it, &pc)?);
                let unit = it
                    .next()
                    .map(|u| Spanned::new(u.as_str().to_string(), self.span(&u)));
                return Ok(StudyStmt::MapColumn {
                    column,
                    param,
                    unit,
                    span,
                });
            }
            _ => {}
        }
        let param = self.ident(&self.take(&mut it, &pc)?);
        Ok(match rule {
            Rule::sweep_range => StudyStmt::SweepRange {
                param,
                from: self.expr(self.take(&mut it, &pc)?)?,
                to: self.expr(self.take(&mut it, &pc)?)?,
                step: self.expr(self.take(&mut it, &pc)?)?,
                span,
            },
            Rule::sweep_list => {
                let mut values = Vec::new();
                for v in it {
                    values.push(self.expr(v)?);
                }
                StudyStmt::SweepList {
                    param,
                    values,
                    span,
                }
            }
            Rule::study_set => StudyStmt::Set(param, self.expr(self.take(&mut it, &pc)?)?),
            _ => return Err(self.bug(&pc, "study statement")),
        })
    }
}

impl Walker {
    fn test_stmt(&self, p: P<'_>) -> R<TestStmt> {
        if p.as_rule() != Rule::expect {
            return Ok(TestStmt::Posture(self.study_stmt(p)?));
        }
        let span = self.span(&p);
        let pc = p.clone();
        let c = kids(p)
            .into_iter()
            .next()
            .ok_or_else(|| self.bug(&pc, "expectation"))?;
        let e = match c.as_rule() {
            Rule::expect_status => Expect::Infeasible,
            Rule::comparison => Expect::Compare(self.comparison(c)?),
            Rule::expect_trend | Rule::expect_over => {
                let rule = c.as_rule();
                let cc = c.clone();
                let mut it = kids(c).into_iter();
                let word = self.take(&mut it, &cc)?;
                let which = Spanned::new(
                    matches!(word.as_str(), "increasing" | "all"),
                    self.span(&word),
                );
                let inner = self.take(&mut it, &cc)?;
                if rule == Rule::expect_trend {
                    Expect::Trend(which, self.side(inner)?)
                } else {
                    Expect::Over(which, self.comparison(inner)?)
                }
            }
            _ => return Err(self.bug(&c, "expectation")),
        };
        Ok(TestStmt::Expect(Spanned::new(e, span)))
    }

    fn comparison(&self, p: P<'_>) -> R<Comparison> {
        let span = self.span(&p);
        let pc = p.clone();
        let mut it = kids(p).into_iter();
        let lhs = self.side(self.take(&mut it, &pc)?)?;
        let c = self.take(&mut it, &pc)?;
        let cmp = match c.as_str() {
            "<=" => Cmp::Le,
            ">=" => Cmp::Ge,
            _ => Cmp::Eq,
        };
        let cmp = Spanned::new(cmp, self.span(&c));
        let rhs = self.side(self.take(&mut it, &pc)?)?;
        let within = match it.next() {
            Some(t) => Some(self.expr(t)?),
            None => None,
        };
        Ok(Comparison {
            lhs,
            cmp,
            rhs,
            within,
            span,
        })
    }

    fn side(&self, p: P<'_>) -> R<Side> {
        let pc = p.clone();
        let c = kids(p)
            .into_iter()
            .next()
            .ok_or_else(|| self.bug(&pc, "side"))?;
        if c.as_rule() == Rule::expr {
            return Ok(Side::Expr(self.expr(c)?));
        }
        let span = self.span(&c);
        let cc = c.clone();
        let inner = kids(c)
            .into_iter()
            .next()
            .ok_or_else(|| self.bug(&cc, "probe"))?;
        let probe = match inner.as_rule() {
            Rule::probe_agg => {
                let ic = inner.clone();
                let mut agg = Agg::Max;
                let mut m = None;
                for k in inner.into_inner() {
                    match k.as_rule() {
                        Rule::kw_min => agg = Agg::Min,
                        Rule::kw_sum => agg = Agg::Sum,
                        Rule::measure => m = Some(self.measure(k)?),
                        _ => {}
                    }
                }
                Probe::Agg(agg, m.ok_or_else(|| self.bug(&ic, "aggregate"))?)
            }
            Rule::measure => Probe::One(self.measure(inner)?),
            Rule::probe_comp => {
                let ic = inner.clone();
                let mut it = kids(inner).into_iter();
                let a = self.ident(&self.take(&mut it, &ic)?);
                let b = self.ident(&self.take(&mut it, &ic)?);
                Probe::Comp(a, b)
            }
            _ => return Err(self.bug(&inner, "probe")),
        };
        Ok(Side::Probe(Spanned::new(probe, span)))
    }
}

/// A named axis as the unit vector it stands for (the old-form `hinge z`).
fn dir_vector(d: JointDir) -> Vector {
    match d {
        JointDir::Vector(v) => *v,
        JointDir::Named(a) => {
            let n = |v: f64| Spanned::new(ExprKind::Quantity(v, None), a.span);
            let (x, y, z) = match a.node {
                Axis::X => (1.0, 0.0, 0.0),
                Axis::Y => (0.0, 1.0, 0.0),
                Axis::Z => (0.0, 0.0, 1.0),
            };
            Vector {
                comps: [n(x), n(y), n(z)],
                unit: None,
                span: a.span,
            }
        }
    }
}

/// A readable name for a rule in "expected ..." messages.
fn describe(r: &Rule) -> String {
    let s = format!("{r:?}");
    if let Some(k) = s.strip_prefix("kw_") {
        return format!("`{k}`");
    }
    match r {
        Rule::lbrace => "`{`",
        Rule::rbrace => "`}`",
        Rule::lparen => "`(`",
        Rule::rparen => "`)`",
        Rule::lbracket => "`[`",
        Rule::rbracket => "`]`",
        Rule::comma => "`,`",
        Rule::assign => "`=`",
        Rule::arrow => "`->`",
        Rule::dot => "`.`",
        Rule::cmp => "a comparison `<=`, `>=` or `==`",
        Rule::sel_op => "`+`, `-`",
        Rule::power | Rule::power_value => "a power `^p`",
        Rule::constraint => "a constraint",
        Rule::expect
        | Rule::expect_status
        | Rule::expect_trend
        | Rule::expect_over
        | Rule::comparison => "an expectation",
        Rule::side | Rule::probe | Rule::probe_agg | Rule::probe_comp => "a quantity",
        Rule::trend => "`increasing` or `decreasing`",
        Rule::over => "`all` or `any`",
        Rule::ident | Rule::name_ref => "a name",
        Rule::number | Rule::quantity => "a number",
        Rule::unit => "a unit",
        Rule::string => "a quoted path",
        Rule::expr | Rule::call => "an expression",
        Rule::vector => "a vector `(x, y, z) UNIT`",
        Rule::axis => "an axis `x`, `y` or `z`",
        Rule::joint_dir => "an axis `x`, `y`, `z` or `(x, y, z)`",
        Rule::knots => "a list of knots `[a, b, ...]`",
        Rule::component | Rule::world_vec | Rule::world_com => {
            "`pos(...).x`, `axis(...).x` or `gravity.x`"
        }
        Rule::point_ref => "a point",
        Rule::selector | Rule::sel_pattern | Rule::sel_list | Rule::target => "a selector",
        Rule::objective
        | Rule::criteria
        | Rule::crit_term
        | Rule::crit_weight
        | Rule::measure_max
        | Rule::measure_sum => "an objective",
        Rule::measure => "`stress(...)`, `force(...)`, `activation(...)` or `norm(...)`",
        Rule::friction => "a friction cone",
        Rule::EOI => "end of file",
        Rule::file => "an item (`param`, `link`, `muscle`, `joint`, `load`, `stage`, ...)",
        Rule::op_add | Rule::op_sub | Rule::op_mul | Rule::op_div | Rule::op_pow => "an operator",
        Rule::op_neg => "`-`",
        Rule::param
        | Rule::const_item
        | Rule::gravity
        | Rule::link
        | Rule::merge
        | Rule::muscle
        | Rule::ligament
        | Rule::couple
        | Rule::joint
        | Rule::load
        | Rule::bound
        | Rule::group
        | Rule::stage
        | Rule::study
        | Rule::test
        | Rule::import
        | Rule::mirror => "an item",
        _ => return s.replace('_', " "),
    }
    .to_string()
}

/// The keywords among what pest expected; where an item may start, every
/// item's keyword.
fn keywords_expected(positives: &[Rule]) -> Vec<&'static str> {
    const ITEMS: [&str; 18] = [
        "param", "const", "gravity", "link", "merge", "muscle", "ligament", "actuator", "couple",
        "joint", "load", "bound", "group", "stage", "study", "test", "import", "mirror",
    ];
    let mut out = Vec::new();
    for r in positives {
        let name = format!("{r:?}");
        if let Some(k) = name.strip_prefix("kw_") {
            if let Some(k) = super::keywords().iter().find(|x| **x == k) {
                out.push(*k);
            }
        } else if matches!(r, Rule::file | Rule::EOI) {
            out.extend(ITEMS);
        } else if let Some(k) = ITEMS.iter().find(|x| **x == name.trim_end_matches("_item")) {
            out.push(*k);
        }
    }
    out
}

/// Parses one file. A syntax error stops the file: the diagnostic names
/// what was expected at the furthest point pest reached.
pub fn parse(file: FileId, text: &str) -> Result<File, Diagnostic> {
    let cuts = item_cuts(file, text)?;
    match by_pieces(file, text, &cuts, PIECE_BYTES) {
        Some(f) => Ok(f),
        None => parse_whole(file, text),
    }
}

/// The words that begin a top-level item (the grammar's `item`).
const ITEM_WORDS: [&str; 18] = [
    "param", "const", "gravity", "link", "merge", "muscle", "ligament", "actuator", "couple",
    "joint", "load", "bound", "group", "stage", "study", "test", "import", "mirror",
];

/// A piece holds whole items of at least this many bytes (the last one
/// may be shorter), so that pest's per-call work is spread over many items.
const PIECE_BYTES: usize = 4096;

/// Pieces of this many or more are parsed on several threads
/// ([`parse_pool`]).
const PARALLEL_PIECES: usize = 8;

/// Where the text may be cut between top-level items: the start of every
/// line whose first word is an item's keyword, outside brackets, comments
/// and strings. Every item ends in a bracket, an expression, a unit, a
/// name or a range, none of which a line starting with such a word can
/// continue, so the items of the pieces are the whole text's. A cut that
/// is wrong anyway (a name spelt as a keyword at the start of a line
/// inside an expression) leaves a piece that does not parse, and then the
/// whole text is parsed at once ([`by_pieces`]).
///
/// The same scan counts brackets: the first `(`, `[` or `{` that opens
/// level `MAX_DEPTH + 1` is E0002, found before pest runs, since pest's
/// parser recurses once per bracket.
fn item_cuts(file: FileId, text: &str) -> Result<Vec<usize>, Diagnostic> {
    let (mut cuts, mut depth, mut line_start) = (Vec::new(), 0usize, true);
    for (i, l) in Lexemes::new(text) {
        match l {
            Lexeme::LineEnd => {
                line_start = true;
                continue;
            }
            Lexeme::Open => {
                depth += 1;
                if depth > MAX_DEPTH {
                    return Err(too_deep(Span::new(file, i, i + 1), "brackets"));
                }
            }
            Lexeme::Close => depth = depth.saturating_sub(1),
            Lexeme::Word(end) => {
                let w = text.get(i..end).unwrap_or("");
                if line_start && depth == 0 && ITEM_WORDS.contains(&w) {
                    cuts.push(i);
                }
            }
            Lexeme::Other => {}
        }
        line_start = false;
    }
    Ok(cuts)
}

/// The text's items parsed piece by piece (at `cuts`, [`item_cuts`],
/// pieces of at least `piece_bytes`), on several threads when there are
/// many pieces: pest then holds one piece's tokens at a time instead of
/// the whole file's, which keeps a model of 10,000 muscles as fast per item as one
/// of 100. `None` when there is one piece, or when a piece does not parse
/// or walk: the whole text is then parsed at once, for the same answer
/// or the same diagnostic as before the cut.
fn by_pieces(file: FileId, text: &str, cuts: &[usize], piece_bytes: usize) -> Option<File> {
    if text.len() < 2 * piece_bytes {
        return None;
    }
    let mut bounds = vec![0usize];
    for &c in cuts {
        if c >= bounds.last().copied().unwrap_or(0) + piece_bytes {
            bounds.push(c);
        }
    }
    bounds.push(text.len());
    let pieces: Vec<(usize, &str)> = bounds
        .windows(2)
        .filter_map(|w| match w {
            [a, b] => Some((*a, text.get(*a..*b)?)),
            _ => None,
        })
        .collect();
    if pieces.len() < 2 {
        return None;
    }
    let one = |&(offset, piece): &(usize, &str)| -> Option<Vec<Item>> {
        let top = PelvParser::parse(Rule::file, piece).ok()?.next()?;
        let w = Walker {
            file,
            offset,
            depth: std::cell::Cell::new(0),
        };
        w.file(top).ok().map(|f| f.items)
    };
    let pool = (pieces.len() >= PARALLEL_PIECES).then(parse_pool).flatten();
    let parsed: Vec<Option<Vec<Item>>> = match pool {
        Some(pool) => {
            use rayon::prelude::*;
            pool.install(|| pieces.par_iter().map(one).collect())
        }
        None => pieces.iter().map(one).collect(),
    };
    let mut items = Vec::new();
    for p in parsed {
        items.extend(p?);
    }
    Some(File { items })
}

/// The threads that parse pieces: pest and the walker recurse once per
/// level of a piece (up to [`MAX_DEPTH`]), which an unoptimised build
/// does in frames too large for a worker's usual stack (2 MiB), so these
/// threads have the stack of a program's main thread and more (64 MiB,
/// reserved, not used). `None` if the threads cannot be made: the pieces
/// are then parsed on the calling thread.
fn parse_pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: std::sync::OnceLock<Option<rayon::ThreadPool>> = std::sync::OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .stack_size(64 << 20)
            .thread_name(|i| format!("pelv-parse-{i}"))
            .build()
            .ok()
    })
    .as_ref()
}

/// The whole text in one call of pest.
fn parse_whole(file: FileId, text: &str) -> Result<File, Diagnostic> {
    match PelvParser::parse(Rule::file, text) {
        Ok(mut pairs) => {
            let w = Walker {
                file,
                offset: 0,
                depth: std::cell::Cell::new(0),
            };
            let top = pairs
                .next()
                .ok_or_else(|| Diagnostic::error("E0001", "empty parse", Span::new(file, 0, 0)))?;
            w.file(top)
        }
        Err(e) => {
            let (start, end) = match e.location {
                pest::error::InputLocation::Pos(p) => (p, p),
                pest::error::InputLocation::Span((a, b)) => (a, b),
            };
            // Point at the whole offending token when there is one.
            let end = if end > start {
                end
            } else {
                let rest = text.get(start..).unwrap_or("");
                // A word (name, number, `a.b`), a run of operator signs, or
                // one other character.
                let word = |c: char| c.is_alphanumeric() || c == '_' || c == '.';
                let op = |c: char| "<>=-+*/^!".contains(c);
                let n = match rest.chars().next() {
                    // a power: `^3`
                    Some('^') => {
                        1 + rest
                            .get(1..)
                            .map_or(0, |r| r.find(|c: char| !word(c)).unwrap_or(r.len()))
                    }
                    Some(c) if word(c) => rest.find(|c: char| !word(c)).unwrap_or(rest.len()),
                    Some(c) if op(c) => rest.find(|c: char| !op(c)).unwrap_or(rest.len()),
                    Some(c) => c.len_utf8(),
                    None => 0,
                };
                start + n
            };
            let unclosed_comment = text.get(start..).is_some_and(|r| r.starts_with("/*"));
            let mut help = None;
            let msg = match &e.variant {
                _ if unclosed_comment => "this `/*` comment is never closed by `*/`".to_string(),
                pest::error::ErrorVariant::ParsingError { positives, .. } => {
                    let mut names: Vec<String> = positives.iter().map(describe).collect();
                    names.sort();
                    names.dedup();
                    let found_text = text.get(start..end).filter(|s| !s.is_empty());
                    let found = found_text.map_or("end of file".to_string(), |s| format!("`{s}`"));
                    // A misspelt keyword: suggest the one meant.
                    if let Some(w) = found_text {
                        let kws = keywords_expected(positives);
                        help = crate::names::suggest(w, kws.into_iter())
                            .map(|k| format!("did you mean `{k}`?"));
                    }
                    match names.len() {
                        0 => format!("unexpected {found}"),
                        1 => format!("expected {}, found {found}", names.join("")),
                        _ => {
                            let last = names.pop().unwrap_or_default();
                            format!("expected {} or {last}, found {found}", names.join(", "))
                        }
                    }
                }
                pest::error::ErrorVariant::CustomError { message } => message.clone(),
            };
            let d = Diagnostic::error("E0001", msg, Span::new(file, start, end)).with_label("here");
            Err(match help {
                Some(h) => d.with_help(h),
                None => d,
            })
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;

    /// Every `.pelv` file under `dir`, recursively.
    fn pelv_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                pelv_files(&p, out);
            } else if p.extension().is_some_and(|x| x == "pelv") {
                out.push(p);
            }
        }
    }

    /// Cut before every item (pieces of one byte or more), every shipped
    /// and test model parses to the same items, with the same spans, as
    /// the whole text at once; where the whole text has a syntax error, so
    /// does some piece, and the error is the whole text's.
    #[test]
    fn pieces_parse_to_the_whole_texts_items() {
        // Some test models nest 256 levels, which pest walks recursively:
        // an unoptimised build needs more than a test thread's stack.
        std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(pieces_and_whole)
            .unwrap()
            .join()
            .unwrap();
    }

    /// `text` parsed whole, and in pieces cut before every item.
    fn both_ways(text: &str) -> (Result<File, Diagnostic>, Option<File>) {
        let whole = parse_whole(0, text);
        let pieces = item_cuts(0, text)
            .ok()
            .and_then(|cuts| by_pieces(0, text, &cuts, 1));
        (whole, pieces)
    }

    fn pieces_and_whole() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut files = Vec::new();
        for d in ["lib-models", "examples", "tests"] {
            pelv_files(&root.join(d), &mut files);
        }
        assert!(files.len() > 100, "{} files", files.len());
        let (mut cut, mut errors) = (0, 0);
        for f in &files {
            let text = std::fs::read_to_string(f).unwrap();
            let (whole, pieces) = both_ways(&text);
            match (&whole, &pieces) {
                (Ok(w), Some(p)) => {
                    assert_eq!(w, p, "{}", f.display());
                    cut += 1;
                }
                (Ok(w), None) => assert!(w.items.len() < 2, "{} was not cut", f.display()),
                (Err(_), Some(_)) => panic!("{}: pieces parsed a text with an error", f.display()),
                (Err(_), None) => errors += 1,
            }
            assert_eq!(
                parse(0, &text).map_err(|d| d.code),
                whole.map_err(|d| d.code)
            );
        }
        assert!(cut > 100 && errors > 10, "cut {cut}, errors {errors}");
    }

    #[test]
    fn cuts_fall_only_at_items_that_start_a_line_outside_brackets() {
        // Cut: `param`, `link` after a comment that starts its line,
        // `joint` after a carriage return, and `study` on the line after a
        // string the line's end closes. Not cut: words in comments and in
        // a string, `muscle` inside braces, `test` after another word,
        // `muscles` (a longer word).
        let text = "param a = 1 deg\n  // muscle in a comment\n/* link\nlink */ link l {\n  muscle x\n}\r  joint j between a and b at l\n\"load\nstudy\" test t {}\nmuscles m\n";
        let cuts = item_cuts(0, text).unwrap();
        let words: Vec<&str> = cuts.iter().map(|&c| &text[c..c + 5]).collect();
        assert_eq!(words, ["param", "link ", "joint", "study"], "{cuts:?}");
    }

    /// The pelvis model's files as one text (46 KB, some 60 items at the
    /// start of a line), changed at random 120 times (brackets, quotes,
    /// comment marks, line ends and item words put in, a few bytes taken
    /// out): wherever the pieces parse, they give the whole text's items,
    /// and `parse` gives the whole text's answer or diagnostic (code and
    /// place). Seeded, so a failure repeats; 19,000 such changes (five
    /// seeds, release build) all agreed when it was written.
    #[test]
    fn changed_texts_parse_alike_in_pieces_and_whole() {
        std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(|| changed_texts(1, 120))
            .unwrap()
            .join()
            .unwrap();
    }

    fn changed_texts(seed: u64, n: usize) {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("lib-models/pelvis");
        let mut base = String::new();
        for f in [
            "links",
            "trunk_muscles",
            "hip_muscles",
            "ligaments",
            "joints",
            "criterion",
            "pelvis",
        ] {
            base += &std::fs::read_to_string(root.join(format!("{f}.pelv"))).unwrap();
            base.push('\n');
        }
        let marks = [
            "\n",
            "\"",
            "/*",
            "*/",
            "//",
            "{",
            "}",
            "(",
            ")",
            "[",
            "]",
            "\nload ",
            "\nstage ",
            "\nstudy ",
            "\nparam ",
            " * ",
            "\r",
            "\nmuscle ",
            "\ntest ",
            "\nbound ",
            " + ",
            "\n\n",
            "\t",
            "x",
            "1",
            "deg",
            "\n  stage ",
            "\nstage\n",
            "#",
            "\\",
        ];
        // xorshift64
        let mut s = seed;
        let mut rnd = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s as usize
        };
        let (mut alike, mut errors) = (0, 0);
        for it in 0..n {
            let mut t = base.clone();
            for _ in 0..1 + rnd() % 4 {
                let mut at = rnd() % t.len();
                while !t.is_char_boundary(at) {
                    at -= 1;
                }
                if rnd() % 5 == 0 {
                    let mut end = (at + 1 + rnd() % 8).min(t.len());
                    while !t.is_char_boundary(end) {
                        end -= 1;
                    }
                    t.replace_range(at..end, "");
                } else {
                    t.insert_str(at, marks[rnd() % marks.len()]);
                }
            }
            let (whole, pieces) = both_ways(&t);
            match (&whole, &pieces) {
                (Ok(w), Some(p)) => {
                    assert_eq!(w, p, "change {it}:\n{t}");
                    alike += 1;
                }
                (Err(_), Some(_)) => {
                    panic!("change {it}: the pieces parsed a text with an error:\n{t}")
                }
                (Err(_), None) => errors += 1,
                (Ok(_), None) => {}
            }
            assert_eq!(
                parse(0, &t).map_err(|d| (d.code, d.span())),
                whole.map_err(|d| (d.code, d.span())),
                "change {it}"
            );
        }
        // Both kinds were met: texts that parse in pieces, and errors.
        assert!(
            alike > n / 10 && errors > n / 10,
            "alike {alike}, errors {errors}"
        );
    }
}
