//! `pelv diff`: two models (or two versions of one) compared by name — the
//! items (params, elements, joints, loads) added, removed or changed, then
//! each stage's compiled problem row by row and column by column (the
//! keys of `snapshot`), then the solutions, the forces that changed most
//! first.

use crate::diagnostic::Diagnostic;
use crate::eval::{env_for, eval_val, eval_vec, Env};
use crate::lower::Layout;
use crate::model::*;
use crate::report::fmt_sig;
use crate::snapshot::{self, round_sig};
use crate::solve::{solve_posture, Solution, Solvers};
use std::collections::HashMap;
use std::fmt::Write;

/// One side of a diff: a checked model, its layout and the posture.
pub struct Side<'a> {
    pub model: &'a Model,
    pub layout: &'a Layout,
    pub overrides: &'a [(ParamId, f64)],
}

/// The three parts of a diff, each a list of lines.
#[derive(Debug, Default)]
pub struct ModelDiff {
    pub items: Vec<String>,
    /// Per stage (by name, in the new model's order): its differences.
    pub problems: Vec<(String, Vec<String>)>,
    /// Forces and stresses that changed, the largest change first.
    pub solution: Vec<String>,
    /// Diagnostics of a side that did not solve.
    pub diags: Vec<Diagnostic>,
}

impl ModelDiff {
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
            && self.problems.iter().all(|p| p.1.is_empty())
            && self.solution.is_empty()
    }
}

fn mm(v: nalgebra::Vector3<f64>) -> String {
    let c = |x: f64| round_sig(x * 1e3, 6, 1e-9);
    format!("({}, {}, {}) mm", c(v.x), c(v.y), c(v.z))
}

fn loc(m: &Model, l: &Loc, env: &Env) -> String {
    let p = eval_vec(&l.pos, env, &mut Vec::new());
    match &l.name {
        Some(n) => format!("{n} {}", mm(p)),
        None => format!("{} {}", m.links[l.link].name, mm(p)),
    }
}

/// The items of a model as `KEY = VALUE` lines at the posture `env`.
pub fn item_lines(m: &Model, env: &Env) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let val = |v: &Val| eval_val(v, env, &mut Vec::new());
    for (p, par) in m.params.iter() {
        let (unit, f) = crate::modeltest::display_unit(par.dim);
        let v = env.params.get(p.idx()).copied().unwrap_or(f64::NAN);
        out.push((
            format!("param `{}`", par.name),
            format!("{} {unit}", fmt_sig(v / f)).trim_end().to_string(),
        ));
    }
    for e in m.elements.values() {
        let kind = e.kind.word();
        let path: Vec<String> = e.path.iter().map(|l| loc(m, l, env)).collect();
        // `;` between points: `->` is the diff's own arrow.
        out.push((format!("{kind} `{}` path", e.name), path.join("; ")));
        if let Some(p) = &e.pcsa {
            out.push((
                format!("{kind} `{}` pcsa", e.name),
                format!("{} mm2", round_sig(val(p) * 1e6, 6, 0.0)),
            ));
        }
        if let Some(w) = &e.weight {
            out.push((
                format!("{kind} `{}` weight", e.name),
                round_sig(val(w), 6, 0.0),
            ));
        }
    }
    for j in m.joints.values() {
        out.push((
            format!("joint `{}`", j.name),
            format!(
                "between {} and {} at {}, axes {}",
                m.links[j.first].name,
                m.links[j.second].name,
                loc(m, &j.at, env),
                m.links[j.axes].name
            ),
        ));
    }
    for l in m.loads.values() {
        let mut v = format!("on {} at {}", m.bodies[l.body].name, loc(m, &l.at, env));
        if let Some(f) = &l.force {
            let f = eval_vec(f, env, &mut Vec::new());
            let c = |x: f64| round_sig(x, 6, 1e-9);
            let _ = write!(v, ", force ({}, {}, {}) N", c(f.x), c(f.y), c(f.z));
            if l.force_frame != Model::GROUND {
                let _ = write!(v, " in {}", m.links[l.force_frame].name);
            }
        }
        if let Some(mo) = &l.moment {
            let mo = eval_vec(mo, env, &mut Vec::new());
            let c = |x: f64| round_sig(x, 6, 1e-9);
            let _ = write!(v, ", moment ({}, {}, {}) N*m", c(mo.x), c(mo.y), c(mo.z));
            if l.moment_frame != Model::GROUND {
                let _ = write!(v, " in {}", m.links[l.moment_frame].name);
            }
        }
        out.push((format!("load `{}`", l.name), v));
    }
    out
}

fn solve(s: &Side<'_>) -> Result<Solution, Vec<Diagnostic>> {
    let mut diags = Vec::new();
    let env = env_for(s.model, s.overrides, &mut diags);
    let mut solvers = Solvers::single(None);
    solve_posture(s.model, s.layout, env, &[], &mut solvers, false).map_err(|f| f.diags)
}

/// Compares `old` with `new` by name.
pub fn diff_models(old: &Side<'_>, new: &Side<'_>) -> ModelDiff {
    let mut d = ModelDiff::default();
    let eo = env_for(old.model, old.overrides, &mut d.diags);
    let en = env_for(new.model, new.overrides, &mut d.diags);
    d.items = snapshot::diff(&item_lines(old.model, &eo), &item_lines(new.model, &en));
    let so = snapshot::snapshots(old.model, old.layout, old.overrides, None);
    let sn = snapshot::snapshots(new.model, new.layout, new.overrides, None);
    match (so, sn) {
        (Ok(so), Ok(sn)) => {
            let by_name: HashMap<&str, &snapshot::Snapshot> =
                so.iter().map(|s| (s.stage.as_str(), s)).collect();
            for s in &sn {
                let lines = match by_name.get(s.stage.as_str()) {
                    Some(o) => snapshot::diff(&o.lines, &s.lines),
                    None => vec!["stage added".into()],
                };
                d.problems.push((s.stage.clone(), lines));
            }
            for s in &so {
                if !sn.iter().any(|n| n.stage == s.stage) {
                    d.problems
                        .push((s.stage.clone(), vec!["stage removed".into()]));
                }
            }
        }
        (a, b) => {
            d.diags.extend(a.err().unwrap_or_default());
            d.diags.extend(b.err().unwrap_or_default());
            return d;
        }
    }
    if let (Ok(a), Ok(b)) = (solve(old), solve(new)) {
        d.solution = solution_changes(old.model, &a, new.model, &b);
    }
    d
}

/// Forces (and stresses) by element name, the largest change first.
fn solution_changes(mo: &Model, a: &Solution, mn: &Model, b: &Solution) -> Vec<String> {
    let old: HashMap<&str, (f64, Option<f64>)> = mo
        .elements
        .iter()
        .map(|(e, el)| (el.name.as_str(), (a.force(e), a.stress(e))))
        .collect();
    let fmax = a
        .forces
        .iter()
        .chain(&b.forces)
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let tiny = 1e-6 * fmax.max(1e-9);
    let mut changes: Vec<(f64, String)> = Vec::new();
    for (e, el) in mn.elements.iter() {
        let f = b.force(e);
        match old.get(el.name.as_str()) {
            Some((of, os)) => {
                let delta = f - of;
                if delta.abs() > tiny {
                    let stress = match (os, b.stress(e)) {
                        (Some(x), Some(y)) => {
                            format!(", stress {} -> {} MPa", fmt_sig(*x), fmt_sig(y))
                        }
                        _ => String::new(),
                    };
                    changes.push((
                        delta.abs(),
                        format!(
                            "force `{}`: {} -> {} N ({}{}){stress}",
                            el.name,
                            fmt_sig(*of),
                            fmt_sig(f),
                            if delta > 0.0 { "+" } else { "" },
                            fmt_sig(delta)
                        ),
                    ));
                }
            }
            None => changes.push((
                f.abs(),
                format!("force `{}` added: {} N", el.name, fmt_sig(f)),
            )),
        }
    }
    for (e, el) in mo.elements.iter() {
        if !mn.elements.values().any(|x| x.name == el.name) {
            let f = a.force(e);
            changes.push((
                f.abs(),
                format!("force `{}` removed (was {} N)", el.name, fmt_sig(f)),
            ));
        }
    }
    changes.sort_by(|x, y| y.0.total_cmp(&x.0));
    changes.into_iter().map(|c| c.1).collect()
}

/// The diff as text, in three sections.
pub fn render(d: &ModelDiff) -> String {
    let mut t = String::new();
    let section = |t: &mut String, title: &str, lines: &[String]| {
        let _ = writeln!(t, "{title}:");
        if lines.is_empty() {
            let _ = writeln!(t, "  (no change)");
        }
        for l in lines {
            let _ = writeln!(t, "  {l}");
        }
    };
    section(&mut t, "items", &d.items);
    for (stage, lines) in &d.problems {
        section(&mut t, &format!("stage `{stage}`"), lines);
    }
    section(&mut t, "solution", &d.solution);
    t
}
