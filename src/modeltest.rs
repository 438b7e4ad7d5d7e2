//! Runs a model's `test` items: solves each test's postures (in parallel,
//! one test per task) and checks its expectations. Results are data; a
//! failed expectation becomes an E0603 diagnostic for the renderer and the
//! language server.

use crate::diagnostic::Diagnostic;
use crate::eval::{eval_val, Env};
use crate::lower::Layout;
use crate::model::*;
use crate::report::fmt_sig;
use crate::solve::{solve_posture, Failure, Solution, Solvers};
use crate::span::Span;
use crate::study::{posture_env, postures, Posture};
use crate::syntax::ast::{Agg, Cmp};
use crate::units::Dim;
use rayon::prelude::*;

/// The outcome of one test.
#[derive(Clone, Debug)]
pub struct TestResult {
    pub name: String,
    pub span: Span,
    /// Postures solved.
    pub postures: usize,
    pub failures: Vec<ExpectFailure>,
}

/// An expectation that did not hold: where it is written and what was
/// found instead (values in report units, with the posture).
#[derive(Clone, Debug)]
pub struct ExpectFailure {
    pub span: Span,
    pub found: String,
}

impl TestResult {
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }

    /// One E0603 per failed expectation.
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        self.failures
            .iter()
            .map(|f| {
                Diagnostic::error(
                    "E0603",
                    format!("test `{}` failed: {}", self.name, f.found),
                    f.span,
                )
                .with_label("this expectation does not hold")
                .with_secondary(self.span, "in this test")
            })
            .collect()
    }
}

/// Runs every test of the model, in parallel; results in the order written.
pub fn run_tests(model: &Model, lay: &Layout, max_iter: Option<u32>) -> Vec<TestResult> {
    model
        .tests
        .par_iter()
        .map(|t| run_test(model, lay, t, max_iter))
        .collect()
}

/// One posture's environment and outcome.
type Solved = (Posture, Env, Result<Solution, Failure>);

/// Runs one test: every posture of its sweeps, then every expectation.
pub fn run_test(model: &Model, lay: &Layout, t: &ModelTest, max_iter: Option<u32>) -> TestResult {
    let mut solvers = Solvers::single(max_iter);
    let solved: Vec<Solved> = postures(&t.postures, &[])
        .into_iter()
        .map(|p| {
            let mut diags = Vec::new();
            let env = posture_env(model, Some(&t.postures), &p, &mut diags);
            // Expectations may read world values (`pos(...).x`).
            let geo = crate::kinematics::poses(model, &env, &mut Vec::new());
            let env = crate::kinematics::with_world(model, env, &geo, &mut Vec::new());
            let r = if diags.iter().any(Diagnostic::is_error) {
                Err(Failure {
                    diags,
                    solver: false,
                })
            } else {
                solve_posture(
                    model,
                    lay,
                    env.clone(),
                    &t.postures.bounds,
                    &mut solvers,
                    true,
                )
            };
            (p, env, r)
        })
        .collect();
    let failures = t
        .expects
        .iter()
        .filter_map(|e| {
            check(model, t, e, &solved).map(|found| ExpectFailure {
                span: e.span,
                found,
            })
        })
        .collect();
    TestResult {
        name: t.name.clone(),
        span: t.span,
        postures: solved.len(),
        failures,
    }
}

/// `None` when the expectation holds, else what was found.
fn check(model: &Model, t: &ModelTest, e: &Expectation, solved: &[Solved]) -> Option<String> {
    let at = |p: &Posture| posture_label(model, &t.postures, p);
    if let ExpectKind::Infeasible = e.kind {
        for (p, _, r) in solved {
            let infeasible = matches!(r, Err(f) if f.diags.iter().any(|d| d.code == "E0501"));
            if !infeasible {
                let what = match r {
                    Ok(_) => "it solves".to_string(),
                    Err(f) => f
                        .diags
                        .first()
                        .map_or("it fails".into(), |d| format!("{} {}", d.code, d.message)),
                };
                return Some(format!("expected infeasible, but {what}{}", at(p)));
            }
        }
        return None;
    }
    // Every other expectation needs a solution at every posture.
    let mut sols = Vec::new();
    for (p, env, r) in solved {
        match r {
            Ok(s) => sols.push((p, env, s)),
            Err(f) => {
                let why = f.diags.first().map_or("no solution".into(), |d| {
                    format!("{} {}", d.code, d.message)
                });
                return Some(format!("no solution{}: {why}", at(p)));
            }
        }
    }
    match &e.kind {
        ExpectKind::Infeasible => None,
        ExpectKind::Compare(c) | ExpectKind::Over(true, c) => {
            for (p, env, s) in &sols {
                if let Err(m) = holds(model, c, env, s) {
                    return Some(format!("{m}{}", at(p)));
                }
            }
            None
        }
        ExpectKind::Over(false, c) => {
            let mut first = None;
            for (p, env, s) in &sols {
                match holds(model, c, env, s) {
                    Ok(()) => return None,
                    Err(m) => {
                        first.get_or_insert(format!("{m}{}", at(p)));
                    }
                }
            }
            Some(format!(
                "holds at no posture ({})",
                first.unwrap_or_else(|| "no postures".into())
            ))
        }
        ExpectKind::Trend(up, side) => {
            let dim = side_dim(model, side);
            let vals: Vec<f64> = sols
                .iter()
                .map(|(_, env, s)| value(model, side, env, s))
                .collect();
            let scale = vals.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let tol = 1e-6 * scale.max(f64::MIN_POSITIVE);
            let sign = if *up { 1.0 } else { -1.0 };
            let shown: Vec<String> = vals.iter().map(|v| show_num(*v, dim)).collect();
            let unit = unit_of(dim);
            let word = if *up { "increasing" } else { "decreasing" };
            for (i, w) in vals.windows(2).enumerate() {
                if let [a, b] = w {
                    if sign * (b - a) < -tol {
                        let (pa, pb) = (sols.get(i), sols.get(i + 1));
                        let between = match (pa, pb) {
                            (Some(x), Some(y)) => {
                                let (a, b) = (at(x.0), at(y.0));
                                let strip = |s: &str| s.trim_start_matches(" at").to_string();
                                format!(" between{} and{}", strip(&a), strip(&b))
                            }
                            _ => String::new(),
                        };
                        return Some(format!(
                            "not {word}: {} {unit}; {} -> {} {unit}{between}",
                            shown.join(", "),
                            show_num(*a, dim),
                            show_num(*b, dim)
                        ));
                    }
                }
            }
            match (vals.first(), vals.last()) {
                (Some(a), Some(b)) if sign * (b - a) > tol => None,
                _ => Some(format!(
                    "not {word}: {} {unit} (no change from first to last)",
                    shown.join(", ")
                )),
            }
        }
    }
}

/// Whether `c` holds at one posture; the values found when not.
fn holds(model: &Model, c: &Comparison, env: &Env, s: &Solution) -> Result<(), String> {
    let a = value(model, &c.lhs, env, s);
    let b = value(model, &c.rhs, env, s);
    let mut scratch = Vec::new();
    let tol = match &c.within {
        Some(w) => eval_val(w, env, &mut scratch).abs(),
        // Interior-point solutions are accurate to about 1e-8 of the
        // largest value: a bound that is active must still hold.
        None => 1e-6 * a.abs().max(b.abs()),
    };
    let ok = match c.cmp {
        Cmp::Le => a <= b + tol,
        Cmp::Ge => a >= b - tol,
        Cmp::Eq => (a - b).abs() <= tol,
    };
    if ok {
        return Ok(());
    }
    let unit = unit_of(c.dim);
    let (sa, sb) = (show_num(a, c.dim), show_num(b, c.dim));
    Err(match c.cmp {
        Cmp::Le => format!("found {sa} {unit} > {sb} {unit}"),
        Cmp::Ge => format!("found {sa} {unit} < {sb} {unit}"),
        Cmp::Eq => format!(
            "found {sa} {unit} and {sb} {unit}, {} {unit} apart (tolerance {} {unit})",
            show_num((a - b).abs(), c.dim),
            show_num(tol, c.dim)
        ),
    })
}

fn side_dim(model: &Model, s: &Side) -> Dim {
    match s {
        Side::Value(_) => Dim::NONE,
        Side::Probe(p, _) => match p {
            Probe::Stress(_) | Probe::Agg(_, Qty::Stress, _) => Dim::STRESS,
            Probe::Objective(st) => model.stages[*st].objective.unit.dim().unwrap_or(Dim::NONE),
            _ => Dim::FORCE,
        },
    }
}

/// A side's value in SI at one posture.
pub fn value(model: &Model, s: &Side, env: &Env, sol: &Solution) -> f64 {
    match s {
        Side::Value(v) => eval_val(v, env, &mut Vec::new()),
        Side::Probe(p, _) => probe(model, p, sol),
    }
}

fn probe(model: &Model, p: &Probe, sol: &Solution) -> f64 {
    let stress = |e: ElemId| sol.stress(e).map_or(f64::NAN, |s| s * 1e6);
    match p {
        Probe::Force(e) => sol.force(*e),
        Probe::Stress(e) => stress(*e),
        Probe::JointComp(j, k) => sol
            .joints
            .get(j.idx())
            .and_then(|r| r.get(*k))
            .copied()
            .unwrap_or(f64::NAN),
        Probe::JointMoment(j, k) => sol
            .moment(*j)
            .and_then(|m| m.get(*k).copied())
            .unwrap_or(f64::NAN),
        Probe::JointNet(j, k) => sol
            .net_moment(*j)
            .and_then(|m| m.get(*k).copied())
            .unwrap_or(f64::NAN),
        Probe::JointNorm(j) => sol
            .joints
            .get(j.idx())
            .map_or(f64::NAN, |r| r.iter().map(|x| x * x).sum::<f64>().sqrt()),
        Probe::Objective(st) => {
            let factor = model.stages[*st].objective.report_unit().1;
            sol.stages
                .get(st.idx())
                .map_or(f64::NAN, |o| o.objective * factor)
        }
        Probe::Agg(agg, q, elems) => {
            let vals = elems.iter().map(|e| match q {
                Qty::Stress => stress(*e),
                _ => sol.force(*e),
            });
            match agg {
                Agg::Max => vals.fold(f64::NEG_INFINITY, f64::max),
                Agg::Min => vals.fold(f64::INFINITY, f64::min),
                Agg::Sum => vals.sum(),
            }
        }
    }
}

/// The unit values of dimension `d` are shown in, and its SI factor.
pub fn display_unit(d: Dim) -> (&'static str, f64) {
    match d {
        d if d == Dim::NONE => ("", 1.0),
        d if d == Dim::STRESS => ("MPa", 1e6),
        d if d == Dim::STRESS.powi(2) => ("MPa2", 1e12),
        d if d == Dim::FORCE => ("N", 1.0),
        d if d == Dim::FORCE.powi(2) => ("N2", 1.0),
        d if d == Dim::MOMENT => ("N*m", 1.0),
        d if d == Dim::LENGTH => ("m", 1.0),
        d if d == Dim::ANGLE => ("deg", std::f64::consts::PI / 180.0),
        d if d == Dim::MASS => ("kg", 1.0),
        d if d == Dim::AREA => ("mm2", 1e-6),
        _ => ("(SI)", 1.0),
    }
}

fn unit_of(d: Dim) -> &'static str {
    display_unit(d).0
}

fn show_num(x: f64, d: Dim) -> String {
    fmt_sig(x / display_unit(d).1)
}

/// ` at hip_flexion = 30 deg, load = 200 N`: the swept values of a
/// posture (empty without sweeps).
pub fn posture_label(model: &Model, st: &Study, p: &Posture) -> String {
    let key = crate::study::key_name(st).zip(p.key).map(|(k, v)| {
        format!(
            "{k} = {}{}",
            fmt_sig(v),
            if k == "time" { " s" } else { "" }
        )
    });
    let words: Vec<String> = key
        .into_iter()
        .chain(
            st.sweeps
                .iter()
                .flat_map(|sw| sw.params())
                .filter_map(|sp| {
                    let (pid, v) = p.overrides.iter().rev().find(|o| o.0 == sp)?;
                    let par = &model.params[*pid];
                    let (unit, f) = display_unit(par.dim);
                    Some(format!("{} = {} {unit}", par.name, fmt_sig(v / f)))
                }),
        )
        .map(|s| s.trim_end().to_string())
        .collect();
    if words.is_empty() {
        String::new()
    } else {
        format!(" at {}", words.join(", "))
    }
}
