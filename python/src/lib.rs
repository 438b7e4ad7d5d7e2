//! `pelv._pelv`: the Rust half of the Python package. It compiles, solves
//! and runs studies through the pelv library and hands back what the
//! command line prints (the JSON of `pelv solve`, the CSV of `pelv run`,
//! the JSON of `pelv compile --emit json`), so Python sees the CLI's
//! numbers digit for digit; `pelv/__init__.py` turns them into DataFrames
//! and scipy matrices. The GIL is released while Rust works.

use pelv::check::Compiled;
use pelv::diagnostic::{Diagnostic, Severity};
use pelv::model::{Id, ParamId, Study, Sweep, SweepSpec};
use pelv::units::Dim;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

#[allow(dead_code)]
#[path = "../../src/fsload.rs"]
mod fsload;

create_exception!(
    _pelv,
    Failure,
    PyException,
    "Diagnostics that stop a call: args are (diagnostics, solver_failed)."
);

/// One diagnostic as Python sees it: (code, severity, message, file, line,
/// column, help, rendered text).
type Diag = (
    String,
    String,
    String,
    Option<String>,
    Option<usize>,
    Option<usize>,
    Option<String>,
    String,
);

fn diag(c: &Compiled, d: &Diagnostic) -> Diag {
    let span = d.span();
    let (file, line, col) = if span.is_generated() {
        (None, None, None)
    } else {
        let (l, k) = c.sources.line_col(span.file, span.start);
        (
            c.sources.get(span.file).map(|f| f.name.clone()),
            Some(l),
            Some(k),
        )
    };
    let sev = match d.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    };
    (
        d.code.to_string(),
        sev.to_string(),
        d.message.clone(),
        file,
        line,
        col,
        d.help.clone(),
        pelv::render::render(std::slice::from_ref(d), &c.sources, false),
    )
}

fn diags(c: &Compiled, ds: &[Diagnostic]) -> Vec<Diag> {
    ds.iter().map(|d| diag(c, d)).collect()
}

fn failure(c: &Compiled, ds: &[Diagnostic], solver: bool) -> PyErr {
    Failure::new_err((diags(c, ds), solver))
}

/// A param's value from Python: a float in SI or a text with a unit.
#[derive(FromPyObject)]
enum SetVal {
    Num(f64),
    Text(String),
}

/// The SI unit pelv uses inside for a dimension (`rad`, `m`, `N`, ...).
fn si_unit(d: Dim) -> String {
    let named = [
        (Dim::NONE, ""),
        (Dim::LENGTH, "m"),
        (Dim::MASS, "kg"),
        (Dim::ANGLE, "rad"),
        (Dim::FORCE, "N"),
        (Dim::MOMENT, "N*m"),
        (Dim::AREA, "m2"),
        (Dim::STRESS, "Pa"),
        (Dim::ACCEL, "m/s2"),
    ];
    named
        .iter()
        .find(|(x, _)| *x == d)
        .map_or_else(|| d.to_string(), |(_, u)| u.to_string())
}

/// A compiled model without errors.
#[pyclass(module = "pelv._pelv", frozen)]
struct Model {
    c: Compiled,
}

impl Model {
    fn layout(&self) -> PyResult<&pelv::lower::Layout> {
        self.c
            .layout
            .as_ref()
            .ok_or_else(|| failure(&self.c, &self.c.diags, false))
    }

    /// The params' overrides, in order (the last of a name wins).
    fn overrides(&self, sets: Vec<(String, SetVal)>) -> PyResult<Vec<(ParamId, f64)>> {
        let mut out = Vec::new();
        let mut bad = Vec::new();
        for (name, v) in sets {
            let r = match v {
                SetVal::Text(t) => pelv::study::parse_set(&self.c.model, &format!("{name}={t}")),
                SetVal::Num(x) => match pelv::study::parse_set(&self.c.model, &format!("{name}=0"))
                {
                    Ok((p, _)) if x.is_finite() => Ok((p, x)),
                    Ok(_) => Err(Diagnostic::error(
                        "E0402",
                        format!("`{name}={x}`: the value is not a finite number"),
                        pelv::Span::GENERATED,
                    )),
                    Err(d) => Err(d),
                },
            };
            match r {
                Ok(x) => out.push(x),
                Err(d) => bad.push(d),
            }
        }
        if bad.is_empty() {
            Ok(out)
        } else {
            Err(failure(&self.c, &bad, false))
        }
    }

    fn no_stage(&self) -> PyResult<()> {
        if self.c.model.stages.is_empty() {
            let d = Diagnostic::error(
                "E0404",
                "the model has no stage: there is nothing to solve",
                pelv::Span::GENERATED,
            );
            return Err(failure(&self.c, &[d], false));
        }
        Ok(())
    }

    /// Runs postures of `study` and returns (CSV, warnings of the first
    /// posture that has each, the first failure's diagnostics, the JSON of
    /// how the postures were answered), the CSV as `pelv run` writes it and
    /// the JSON its `"solver"` object.
    fn run_csv(
        &self,
        py: Python<'_>,
        study: &Study,
        ps: &[pelv::study::Posture],
        max_iter: Option<u32>,
    ) -> PyResult<(String, Vec<Diag>, Vec<Diag>, String)> {
        self.no_stage()?;
        let lay = self.layout()?;
        let model = &self.c.model;
        let (csv, warns, fail, solver) = py.allow_threads(|| {
            let run = pelv::study::run_postures(model, lay, study, ps, true, &|| {}, max_iter);
            let solver = pelv::report::solver_summary(&run).to_string();
            let mut warned: Vec<Diagnostic> = Vec::new();
            let mut first_failure: Vec<Diagnostic> = Vec::new();
            let rows: Vec<Result<pelv::solve::Solution, String>> = run
                .solutions
                .into_iter()
                .map(|r| match r {
                    Ok(s) => {
                        for w in &s.warnings {
                            if !warned
                                .iter()
                                .any(|x| x.code == w.code && x.span() == w.span())
                            {
                                warned.push(w.clone());
                            }
                        }
                        Ok(s)
                    }
                    Err(f) => {
                        if first_failure.is_empty() {
                            first_failure = f.diags.clone();
                        }
                        Err(f
                            .diags
                            .first()
                            .map_or("failed".into(), |d| format!("{} {}", d.code, d.message)))
                    }
                })
                .collect();
            let shown = pelv::study::reported_params(study);
            let keys: Vec<f64> = ps.iter().map(|p| p.key.unwrap_or(f64::NAN)).collect();
            let key = pelv::study::key_name(study).map(|k| (k, keys.as_slice()));
            (
                pelv::report::study_csv_keyed(model, &shown, &rows, key),
                warned,
                first_failure,
                solver,
            )
        });
        Ok((csv, diags(&self.c, &warns), diags(&self.c, &fail), solver))
    }
}

#[pymethods]
impl Model {
    /// The model's name (its root file's stem).
    #[getter]
    fn name(&self) -> String {
        self.c.model.name.clone()
    }

    /// (name, default in SI, SI unit, dimension in words) per param.
    fn params(&self) -> Vec<(String, f64, String, String)> {
        let env = pelv::eval::env_for(&self.c.model, &[], &mut Vec::new());
        self.c
            .model
            .params
            .iter()
            .map(|(id, p)| {
                (
                    p.name.clone(),
                    env.params.get(id.idx()).copied().unwrap_or(f64::NAN),
                    si_unit(p.dim),
                    p.dim.to_string(),
                )
            })
            .collect()
    }

    fn stages(&self) -> Vec<String> {
        self.c
            .model
            .stages
            .values()
            .map(|s| s.name.clone())
            .collect()
    }

    fn studies(&self) -> Vec<String> {
        self.c
            .model
            .studies
            .iter()
            .map(|s| s.name.clone())
            .collect()
    }

    /// A value for param `name` in SI: a float as it is, a text read with
    /// its unit as `--set` reads it.
    fn si(&self, name: String, value: SetVal) -> PyResult<f64> {
        Ok(self
            .overrides(vec![(name, value)])?
            .first()
            .map_or(f64::NAN, |x| x.1))
    }

    /// Solves the stages at a posture: (the JSON of `pelv solve --format
    /// json`, warnings).
    #[pyo3(signature = (sets, max_iter=None))]
    fn solve(
        &self,
        py: Python<'_>,
        sets: Vec<(String, SetVal)>,
        max_iter: Option<u32>,
    ) -> PyResult<(String, Vec<Diag>)> {
        let over = self.overrides(sets)?;
        self.no_stage()?;
        let lay = self.layout()?;
        let model = &self.c.model;
        let r = py.allow_threads(|| {
            let (env, mut solvers) = one_posture(model, &over, max_iter)?;
            pelv::solve::solve_posture(model, lay, env, &[], &mut solvers, false)
                .map(|sol| {
                    let text = serde_json::to_string(&pelv::report::solution_json(model, &sol))
                        .unwrap_or_default();
                    (text, sol.warnings)
                })
                .map_err(|f| (f.diags, f.solver))
        });
        match r {
            Ok((text, w)) => Ok((text, diags(&self.c, &w))),
            Err((ds, solver)) => Err(failure(&self.c, &ds, solver)),
        }
    }

    /// Runs a declared study: (CSV of `pelv run`, warnings, first failure,
    /// JSON of how the postures were answered).
    #[pyo3(signature = (study, sets, max_iter=None))]
    fn run(
        &self,
        py: Python<'_>,
        study: String,
        sets: Vec<(String, SetVal)>,
        max_iter: Option<u32>,
    ) -> PyResult<(String, Vec<Diag>, Vec<Diag>, String)> {
        let over = self.overrides(sets)?;
        let Some(st) = self.c.model.study_by_name(&study) else {
            let names: Vec<&str> = self
                .c
                .model
                .studies
                .iter()
                .map(|s| s.name.as_str())
                .collect();
            let mut d = Diagnostic::error(
                "E0403",
                format!("the model has no study `{study}`"),
                pelv::Span::GENERATED,
            );
            if let Some(s) = pelv::resolve::suggest(&study, names.iter().copied()) {
                d = d.with_help(format!("did you mean `{s}`?"));
            } else if !names.is_empty() {
                d = d.with_help(format!("studies: {}", names.join(", ")));
            }
            return Err(failure(&self.c, &[d], false));
        };
        let ps = pelv::study::postures(st, &over);
        self.run_csv(py, st, &ps, max_iter)
    }

    /// Postures made in Python: `names` and one column of SI values per
    /// name; `grid` takes their cartesian product (first name outermost, as
    /// a study's sweeps), otherwise row i of every column is posture i.
    #[pyo3(signature = (names, columns, grid, sets, max_iter=None))]
    fn sweep(
        &self,
        py: Python<'_>,
        names: Vec<String>,
        columns: Vec<Vec<f64>>,
        grid: bool,
        sets: Vec<(String, SetVal)>,
        max_iter: Option<u32>,
    ) -> PyResult<(String, Vec<Diag>, Vec<Diag>, String)> {
        let over = self.overrides(sets)?;
        let ids = self.overrides(
            names
                .iter()
                .map(|n| (n.clone(), SetVal::Num(0.0)))
                .collect(),
        )?;
        let n = columns.first().map_or(0, Vec::len);
        if !grid && columns.iter().any(|c| c.len() != n) {
            let d = Diagnostic::error(
                "E0402",
                "paired sweep columns must have the same length",
                pelv::Span::GENERATED,
            );
            return Err(failure(&self.c, &[d], false));
        }
        let sweep = |param: ParamId, values: Vec<f64>, paired| Sweep {
            param,
            spec: SweepSpec::List(Vec::new()),
            values,
            paired,
            key: None,
            span: pelv::Span::GENERATED,
        };
        // A grid is a sweep per name (the first outermost), as a study's
        // sweeps; paired columns are one sweep with the others paired, as
        // `sweep (a, b) in [...]`.
        let sweeps: Vec<Sweep> = if grid {
            ids.iter()
                .zip(columns)
                .map(|((p, _), vals)| sweep(*p, vals, Vec::new()))
                .collect()
        } else {
            let mut cols = ids.iter().map(|x| x.0).zip(columns);
            match cols.next() {
                Some((p, vals)) => vec![sweep(p, vals, cols.collect())],
                None => Vec::new(),
            }
        };
        let study = Study {
            name: "sweep".into(),
            span: pelv::Span::GENERATED,
            sweeps,
            sets: Vec::new(),
            bounds: Vec::new(),
        };
        let ps = pelv::study::postures(&study, &over);
        self.run_csv(py, &study, &ps, max_iter)
    }

    /// One stage lowered at a posture: the JSON of `pelv compile --emit
    /// json` for that stage.
    #[pyo3(signature = (stage, sets, max_iter=None))]
    fn problem(
        &self,
        py: Python<'_>,
        stage: String,
        sets: Vec<(String, SetVal)>,
        max_iter: Option<u32>,
    ) -> PyResult<String> {
        let over = self.overrides(sets)?;
        self.no_stage()?;
        let lay = self.layout()?;
        let model = &self.c.model;
        let Some((sid, _)) = model.stages.iter().find(|(_, s)| s.name == stage) else {
            let mut d = Diagnostic::error(
                "E0403",
                format!("the model has no stage `{stage}`"),
                pelv::Span::GENERATED,
            );
            let names: Vec<&str> = model.stages.values().map(|s| s.name.as_str()).collect();
            if let Some(s) = pelv::resolve::suggest(&stage, names.into_iter()) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            return Err(failure(&self.c, &[d], false));
        };
        let r = py.allow_threads(|| {
            let (env, mut solvers) = one_posture(model, &over, max_iter)?;
            pelv::solve::stage_problem(model, lay, env, sid, &mut solvers)
                .map(|p| serde_json::to_string(&pelv::report::problem_json(&p)).unwrap_or_default())
                .map_err(|f| (f.diags, f.solver))
        });
        r.map_err(|(ds, solver)| failure(&self.c, &ds, solver))
    }
}

/// Compiles the model at `path`: (the model, or None when it has errors;
/// every diagnostic).
#[pyfunction]
fn load(py: Python<'_>, path: String) -> (Option<Model>, Vec<Diag>) {
    let c = py.allow_threads(|| pelv::compile(&path, &mut fsload::FsLoader));
    let ds = diags(&c, &c.diags);
    if c.has_errors() {
        (None, ds)
    } else {
        (Some(Model { c }), ds)
    }
}

#[pymodule]
fn _pelv(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_class::<Model>()?;
    m.add("Failure", m.py().get_type::<Failure>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("CHUNK", pelv::study::CHUNK)?;
    Ok(())
}

/// The numbers of one posture (`over` given to the params) and a solver
/// set for it, or the diagnostics of an override that cannot be taken.
fn one_posture(
    model: &pelv::model::Model,
    over: &[(pelv::model::ParamId, f64)],
    max_iter: Option<u32>,
) -> Result<(pelv::eval::Env, pelv::solve::Solvers), (Vec<pelv::diagnostic::Diagnostic>, bool)> {
    let mut ds = Vec::new();
    let env = pelv::eval::env_for(model, over, &mut ds);
    if !ds.is_empty() {
        return Err((ds, false));
    }
    let solvers = pelv::solve::Solvers::single(max_iter);
    Ok((env, solvers))
}
