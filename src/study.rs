//! Studies: the grid of a study's sweeps, `set` values per posture, and a
//! run that reuses one solver per stage across postures, in parallel
//! chunks.

use crate::diagnostic::Diagnostic;
use crate::eval::{env_for, eval_val, Env};
use crate::lower::Layout;
use crate::model::*;
use crate::solve::{solve_posture, Failure, Solution, Solvers};
use crate::units::parse_unit;
use rayon::prelude::*;

/// Reads `--set name=value` (`30deg`, `30 deg`, `0.5`, `-2 N*m`).
pub fn parse_set(model: &Model, text: &str) -> Result<(ParamId, f64), Diagnostic> {
    let span = crate::span::Span::GENERATED;
    let Some((name, value)) = text.split_once('=') else {
        return Err(Diagnostic::error(
            "E0402",
            format!("`--set {text}` needs the form NAME=VALUE"),
            span,
        ));
    };
    let name = name.trim();
    let konst = model.consts.values().find(|c| c.name == name);
    if let (None, Some(k)) = (model.param_by_name(name), konst) {
        let names: Vec<String> = model
            .params_of(&k.value.e)
            .iter()
            .map(|f| format!("`{}`", model.params[*f].name))
            .collect();
        let follows = if names.is_empty() {
            "is a const".to_string()
        } else {
            format!("is a const that follows {}", names.join(", "))
        };
        let mut d = Diagnostic::error(
            "E0323",
            format!("`--set {name}`: `{name}` {follows}; it cannot be set"),
            span,
        )
        .with_secondary(k.span, "defined here");
        if !names.is_empty() {
            d = d.with_help(format!("set {} instead", names.join(", ")));
        }
        return Err(d);
    }
    let Some(p) = model.param_by_name(name) else {
        let mut d = Diagnostic::error(
            "E0401",
            format!("`--set {name}`: the model declares no param `{name}`"),
            span,
        );
        let names: Vec<&str> = model.params.values().map(|p| p.name.as_str()).collect();
        if let Some(s) = crate::names::suggest(name, names.into_iter()) {
            d = d.with_help(format!("did you mean `{s}`?"));
        }
        return Err(d);
    };
    if !model.params[p].follows.is_empty() {
        return Err(crate::resolve::coupled(model, p, span));
    }
    let v = value.trim();
    let split = v
        .char_indices()
        .find(|(i, c)| {
            c.is_ascii_alphabetic()
                && !(matches!(c, 'e' | 'E')
                    && v.get(i + 1..).is_some_and(|r| {
                        r.starts_with(|d: char| d.is_ascii_digit() || d == '-' || d == '+')
                    }))
        })
        .map_or(v.len(), |(i, _)| i);
    let (num, unit) = v.split_at(split);
    let bad = || {
        Diagnostic::error(
            "E0402",
            format!("`--set {name}={v}`: cannot read `{v}` as a number with a unit"),
            span,
        )
    };
    let x: f64 = num.trim().parse().map_err(|_| bad())?;
    let unit = unit.trim();
    let (f, d) = if unit.is_empty() {
        (1.0, crate::units::Dim::NONE)
    } else {
        parse_unit(unit).ok_or_else(bad)?
    };
    let want = model.params[p].dim;
    if d != want && !(x == 0.0 && unit.is_empty()) {
        return Err(Diagnostic::error(
            "E0402",
            format!("`--set {name}={v}`: `{name}` is {want}, but this value is {d}"),
            span,
        )
        .with_help(match example_value(want) {
            Some(ex) => format!("give a value with a unit of {want}, e.g. `{name}={ex}`"),
            None => format!("give a value with a unit of {want}"),
        }));
    }
    if !x.is_finite() {
        return Err(bad());
    }
    let par = &model.params[p];
    let defaults = crate::eval::env_for(model, &[], &mut Vec::new());
    if let Some(range) = crate::eval::range_of(par, &defaults) {
        if crate::eval::outside(range, x * f) {
            let show = |v| crate::units::show_value(v, want);
            let mut d = Diagnostic::error(
                "E0332",
                format!(
                    "`--set {name}={v}` is outside the range of `{name}`, {} to {}",
                    show(range.0),
                    show(range.1)
                ),
                span,
            )
            .with_help(format!(
                "give a value from {} to {}",
                show(range.0),
                show(range.1)
            ));
            if let Some((lo, hi)) = &par.range {
                d = d.with_secondary(lo.span.to(hi.span), "the range");
            }
            return Err(d);
        }
    }
    Ok((p, x * f))
}

/// A `--set` value of dimension `d`, for help lines.
fn example_value(d: crate::units::Dim) -> Option<&'static str> {
    use crate::units::Dim;
    [
        (Dim::NONE, "0.5"),
        (Dim::ANGLE, "30deg"),
        (Dim::LENGTH, "50mm"),
        (Dim::FORCE, "100N"),
        (Dim::MOMENT, "10N*m"),
        (Dim::MASS, "70kg"),
        (Dim::AREA, "5cm2"),
        (Dim::STRESS, "0.5MPa"),
        (Dim::ACCEL, "9.81m/s2"),
    ]
    .into_iter()
    .find(|(x, _)| *x == d)
    .map(|(_, v)| v)
}

/// The params a study's report shows: those it sweeps, in order, then
/// those it only `set`s, in order, each once.
pub fn reported_params(study: &Study) -> Vec<ParamId> {
    let mut out: Vec<ParamId> = Vec::new();
    let all = study
        .sweeps
        .iter()
        .flat_map(Sweep::params)
        .chain(study.sets.iter().map(|(p, _)| *p));
    for p in all {
        if !out.contains(&p) {
            out.push(p);
        }
    }
    out
}

/// One posture of a study: the values given to params.
#[derive(Clone, Debug)]
pub struct Posture {
    pub overrides: Vec<(ParamId, f64)>,
    /// The row's time or index when a table sweep chose it (the first
    /// table's, if several).
    pub key: Option<f64>,
}

/// The name of the column that labels a study's rows (`time` or `row`),
/// when a table drives it.
pub fn key_name(study: &Study) -> Option<&str> {
    study
        .sweeps
        .iter()
        .find_map(|s| s.key.as_ref().map(|k| k.0.as_str()))
}

/// The cartesian product of the sweeps, first sweep outermost; the params
/// of a paired or table sweep move together.
pub fn postures(study: &Study, base: &[(ParamId, f64)]) -> Vec<Posture> {
    let mut out = vec![Posture {
        overrides: base.to_vec(),
        key: None,
    }];
    for sw in &study.sweeps {
        let mut next = Vec::with_capacity(out.len() * sw.values.len());
        for p in &out {
            for (i, v) in sw.values.iter().enumerate() {
                let mut o = p.overrides.clone();
                o.push((sw.param, *v));
                for (q, vs) in &sw.paired {
                    o.extend(vs.get(i).map(|x| (*q, *x)));
                }
                let key = p
                    .key
                    .or_else(|| sw.key.as_ref().and_then(|k| k.1.get(i).copied()));
                next.push(Posture { overrides: o, key });
            }
        }
        out = next;
    }
    out
}

/// The environment of a posture with the study's `set` values applied
/// (each evaluated with the swept values).
pub fn posture_env(
    model: &Model,
    study: Option<&Study>,
    p: &Posture,
    diags: &mut Vec<Diagnostic>,
) -> Env {
    let mut env = env_for(model, &p.overrides, diags);
    if let Some(st) = study {
        if !st.sets.is_empty() {
            // Each `set` sees the swept values and the sets above it.
            let mut o = p.overrides.clone();
            for (pid, v) in &st.sets {
                o.push((*pid, eval_val(v, &env, diags)));
                env = env_for(model, &o, diags);
            }
        }
    }
    env
}

pub struct StudyRun {
    pub solutions: Vec<Result<Solution, Failure>>,
    /// Clarabel solvers built and updated in place.
    pub rebuilds: usize,
    pub updates: usize,
    /// Stage solves answered by the certified fast path, and those whose
    /// guess failed its certificate and went to Clarabel.
    pub certified: usize,
    pub fallbacks: usize,
}

impl StudyRun {
    /// Postures where at least one stage fell back to Clarabel after a
    /// failed certificate.
    pub fn postures_fell_back(&self) -> usize {
        self.solutions
            .iter()
            .filter(|r| {
                r.as_ref().is_ok_and(|s| {
                    s.stages
                        .iter()
                        .any(|st| st.path == crate::solve::Path::Fallback)
                })
            })
            .count()
    }

    /// Postures whose every stage's answer passed the certificate of
    /// optimality: on the fast path, or polished from Clarabel's point at
    /// a chunk's first posture or a fallback ([`crate::fast::polish`]).
    pub fn answers_certified(&self) -> usize {
        self.solutions
            .iter()
            .filter(|r| {
                r.as_ref()
                    .is_ok_and(|s| !s.stages.is_empty() && s.stages.iter().all(|st| st.certified))
            })
            .count()
    }

    /// Postures whose every stage was certified on the fast path.
    pub fn postures_certified(&self) -> usize {
        self.solutions
            .iter()
            .filter(|r| {
                r.as_ref().is_ok_and(|s| {
                    !s.stages.is_empty()
                        && s.stages
                            .iter()
                            .all(|st| st.path == crate::solve::Path::Certified)
                })
            })
            .count()
    }
}

/// Postures per chunk of a study run: one solver per stage is built at a
/// chunk's first posture and updated for the rest.
pub const CHUNK: usize = 128;

/// Runs a study with Clarabel's default iteration limit.
pub fn run_study(
    model: &Model,
    lay: &Layout,
    study: &Study,
    base: &[(ParamId, f64)],
    reuse: bool,
    progress: &(dyn Fn() + Sync),
) -> StudyRun {
    run_study_with(model, lay, study, base, reuse, progress, None)
}

/// Runs a study. `reuse` keeps one solver per stage and chunk and updates
/// its data between postures, and tries the certified fast path
/// ([`crate::fast`]) on the LP and QP stages from the chunk's previous
/// posture; postures run in parallel chunks.
pub fn run_study_with(
    model: &Model,
    lay: &Layout,
    study: &Study,
    base: &[(ParamId, f64)],
    reuse: bool,
    progress: &(dyn Fn() + Sync),
    max_iter: Option<u32>,
) -> StudyRun {
    let ps = postures(study, base);
    run_postures(model, lay, study, &ps, reuse, progress, max_iter)
}

/// Runs given postures of a study (all of them, a shard's slice, or
/// postures made elsewhere, such as a Python caller's samples), in chunks of
/// [`CHUNK`] counted from the first: a slice that starts at a multiple of
/// `CHUNK` in the whole list gives the same numbers as the whole run.
pub fn run_postures(
    model: &Model,
    lay: &Layout,
    study: &Study,
    ps: &[Posture],
    reuse: bool,
    progress: &(dyn Fn() + Sync),
    max_iter: Option<u32>,
) -> StudyRun {
    // A solver updated in place keeps the equilibration of the posture it
    // was built for, so a posture's last digits depend on where its chunk
    // starts. Chunks of a fixed length, whatever the number of threads,
    // make the answer the same on any machine (byte-identical CSV for any
    // RAYON_NUM_THREADS); the length is long enough that reuse pays.
    let chunk = CHUNK;
    type Chunk = (Vec<Result<Solution, Failure>>, [usize; 4]);
    // Chunks are handed out in order to whichever thread is free (a
    // shared queue, `par_bridge`), not split in halves up front: chunks
    // differ in cost (a region of a sweep with more active-set changes),
    // and with halves one thread could be left with the dearer ones.
    let mut results: Vec<(usize, Chunk)> = ps
        .chunks(chunk)
        .enumerate()
        .par_bridge()
        .map(|(k, c)| {
            let mut solvers = Solvers {
                max_iter,
                brief: true,
                fast: reuse,
                ..Solvers::default()
            };
            let mut out = Vec::with_capacity(c.len());
            for p in c {
                let mut diags = Vec::new();
                let env = posture_env(model, Some(study), p, &mut diags);
                let r = if diags.iter().any(Diagnostic::is_error) {
                    Err(Failure {
                        diags,
                        solver: false,
                    })
                } else {
                    solve_posture(model, lay, env, &study.bounds, &mut solvers, reuse)
                };
                out.push(r);
                progress();
            }
            let counts = [
                solvers.rebuilds,
                solvers.updates,
                solvers.certified,
                solvers.fallbacks,
            ];
            (k, (out, counts))
        })
        .collect();
    results.sort_by_key(|r| r.0);
    let mut run = StudyRun {
        solutions: Vec::with_capacity(ps.len()),
        rebuilds: 0,
        updates: 0,
        certified: 0,
        fallbacks: 0,
    };
    for (_, (v, [r, u, c, f])) in results {
        run.solutions.extend(v);
        run.rebuilds += r;
        run.updates += u;
        run.certified += c;
        run.fallbacks += f;
    }
    // Postures are explained briefly; the first solver failure, the one
    // the command line shows, is solved again and explained in full.
    let first = run
        .solutions
        .iter()
        .position(|r| r.as_ref().is_err_and(|f| f.solver));
    if let (Some(i), Some(p)) = (first, first.and_then(|i| ps.get(i))) {
        let mut diags = Vec::new();
        let env = posture_env(model, Some(study), p, &mut diags);
        let mut solvers = Solvers {
            max_iter,
            ..Solvers::default()
        };
        if let (Err(f), Some(slot)) = (
            solve_posture(model, lay, env, &study.bounds, &mut solvers, false),
            run.solutions.get_mut(i),
        ) {
            *slot = Err(f);
        }
    }
    run
}
