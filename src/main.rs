//! The `pelv` command line: the only part of pelv besides the language
//! server that touches files and the terminal.

use clap::{Parser, Subcommand, ValueEnum};
use pelv::check::Compiled;
use pelv::diagnostic::Diagnostic;
use pelv::model::ParamId;
use pelv::{render, report};
use std::io::{IsTerminal, Write};
use std::process::ExitCode;

// A sweep's many small per-posture vectors (Cargo.toml says why).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

mod fsload;
mod lsp;
mod mergecmd;
mod testcmd;

pub(crate) use fsload::{read_model_file, FsLoader};

#[derive(Parser)]
#[command(
    name = "pelv",
    version,
    about = "Static musculoskeletal force models: check, compile, solve"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
    /// Colour in diagnostics: auto, always or never.
    #[arg(long, global = true, default_value = "auto")]
    color: String,
}

/// The options of the commands that run the solver.
#[derive(clap::Args, Clone, Copy)]
struct SolverArgs {
    /// Clarabel's iteration limit per stage (default 200).
    #[arg(long, value_name = "N")]
    max_iter: Option<u32>,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum Emit {
    Text,
    Json,
    Mps,
    ClarabelJson,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum Format {
    Table,
    Json,
    Csv,
    /// Apache Parquet (`run` only): one column per CSV column.
    Parquet,
    /// OpenSim storage (StaticOptimization's force file; with `-o DIR/`
    /// also its activation file).
    Sto,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum InspectFormat {
    Table,
    Json,
}

#[derive(Subcommand)]
enum Cmd {
    /// Check a model; exit 0 when it has no error.
    Check {
        /// The model's root file (.pelv).
        file: String,
    },
    /// Lower each stage (or one) at a posture and print the problem.
    Compile {
        /// The model's root file (.pelv).
        file: String,
        /// Print only this stage (the stages before it are solved first).
        #[arg(long, value_name = "NAME")]
        stage: Option<String>,
        /// The problem's form: the snapshot text, JSON, free MPS, or
        /// Clarabel's own JSON.
        #[arg(long, value_enum, default_value = "text")]
        emit: Emit,
        /// Give a param a value, with a unit: `--set trunk_flexion=30deg`
        /// (repeatable; the last wins).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        #[command(flatten)]
        solver: SolverArgs,
    },
    /// Solve the stages in order at a posture.
    Solve {
        /// The model's root file (.pelv).
        file: String,
        /// Give a param a value, with a unit: `--set trunk_flexion=30deg`
        /// (repeatable; the last wins).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// A table to read, JSON or CSV.
        #[arg(long, value_enum, default_value = "table")]
        format: Format,
        /// After the answer, say in words which constraints decide the last
        /// stage and how its objective changes with each load.
        #[arg(long)]
        explain: bool,
        #[command(flatten)]
        solver: SolverArgs,
    },
    /// Print every muscle's and ligament's length and moment arms (-dL/dq)
    /// about the params that move it, at a posture (no solve).
    Inspect {
        /// The model's root file (.pelv).
        file: String,
        /// Give a param a value, with a unit: `--set elbow_flexion=90deg`
        /// (repeatable; the last wins).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// A table to read (mm) or JSON (SI).
        #[arg(long, value_enum, default_value = "table")]
        format: InspectFormat,
    },
    /// Import an OpenSim 4.x model (.osim) as a pelv model in a folder.
    Import {
        /// The OpenSim model (.osim XML).
        file: String,
        /// The folder to write `<model name>.pelv` into (created if missing).
        #[arg(short = 'o', long = "output", value_name = "DIR")]
        output: String,
        /// Add a reserve actuator of this optimal force (N*m; N on a length
        /// coordinate) on every free coordinate no CoordinateActuator drives.
        #[arg(short = 'r', long, value_name = "F")]
        reserves: Option<f64>,
        /// The optimal force of the residual actuators on the coordinates of
        /// the joint to ground (default: the --reserves value).
        #[arg(long, value_name = "F")]
        residuals: Option<f64>,
    },
    /// Format files canonically (in place, or only check with --check).
    Fmt {
        /// Rewrite nothing; exit 1 and name each file that is not formatted.
        #[arg(long)]
        check: bool,
        /// The .pelv files to format.
        #[arg(required = true)]
        files: Vec<String>,
    },
    /// Run the language server on stdin and stdout.
    Lsp,
    /// Run a study: one row per posture of its sweeps.
    Run {
        /// The model's root file (.pelv).
        file: String,
        /// The study to run (without it, the model's studies are listed).
        #[arg(long, value_name = "NAME")]
        study: Option<String>,
        /// Solve every row of a motion (OpenSim .mot/.sto, or CSV) instead
        /// of a study: columns named after params set them, quasi-statically.
        #[arg(long, value_name = "FILE", conflicts_with = "study")]
        motion: Option<String>,
        /// CSV, an aligned table, JSON, Parquet, or OpenSim's .sto (`-o DIR/`
        /// writes the force and activation files into DIR).
        #[arg(long, value_enum, default_value = "csv")]
        format: Format,
        /// Run only slice K of N of the study's postures (1 <= K <= N), for
        /// a job array; `pelv merge` joins the N outputs.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Write the result to this file instead of stdout (never the model
        /// itself).
        #[arg(short = 'o', long = "output", value_name = "OUT")]
        output: Option<String>,
        /// Give a param the study does not sweep a value, with a unit:
        /// `--set load=200N` (repeatable; the last wins).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Rebuild the solver at every posture instead of updating it.
        #[arg(long)]
        no_reuse: bool,
        #[command(flatten)]
        plot: PlotArgs,
        #[command(flatten)]
        solver: SolverArgs,
    },
    /// Join the outputs of `pelv run --shard K/N` (CSV, JSON or Parquet)
    /// into the output of the unsharded run.
    Merge {
        /// The shard files, in any order.
        #[arg(required = true)]
        shards: Vec<String>,
        /// Write the result to this file instead of stdout.
        #[arg(short = 'o', long = "output", value_name = "OUT")]
        output: Option<String>,
    },
    /// Run the `test` items of the models in files or folders (recursively).
    Test {
        paths: Vec<String>,
        /// Also compare each model's compiled problems and solution with
        /// `__snapshots__/<file>.<stage>.snap` next to it.
        #[arg(long)]
        snapshots: bool,
        /// Write the snapshots that differ or are missing.
        #[arg(long)]
        accept: bool,
        #[arg(long, value_enum, default_value = "text")]
        format: testcmd::TestFormat,
    },
    /// Compare two models by name: items, compiled problems, solutions.
    Diff {
        old: String,
        new: String,
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
    },
    /// Draw the model at a posture as SVG: points, lines of action, joints.
    Render {
        /// The model's root file (.pelv).
        file: String,
        /// Give a param a value, with a unit: `--set trunk_flexion=30deg`
        /// (repeatable; the last wins).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// ventral: frontal plane seen from the front (the body's right on
        /// the viewer's left); lateral: sagittal plane seen from the right;
        /// superior: transverse plane seen from above (anterior up).
        #[arg(long, value_enum, default_value = "ventral")]
        view: ViewArg,
        /// Solve the posture and colour each line of action by its force.
        #[arg(long)]
        solve: bool,
        /// Write the SVG to this file instead of stdout (never the model
        /// itself).
        #[arg(short = 'o', long = "output", value_name = "OUT")]
        output: Option<String>,
        #[command(flatten)]
        solver: SolverArgs,
    },
}

#[derive(Clone, Copy)]
struct Ctx {
    color: bool,
    max_iter: Option<u32>,
}

impl Ctx {
    /// This context with a command's solver options.
    fn with(&self, solver: SolverArgs) -> Ctx {
        Ctx {
            max_iter: solver.max_iter,
            ..*self
        }
    }

    fn solvers(&self) -> pelv::solve::Solvers {
        pelv::solve::Solvers::single(self.max_iter)
    }
}

impl Ctx {
    fn diags(&self, c: &Compiled, diags: &[Diagnostic]) {
        let text = render::render(diags, &c.sources, self.color);
        let _ = std::io::stderr().write_all(text.as_bytes());
    }
}

const OK: u8 = 0;
const MODEL: u8 = 1;
const USAGE: u8 = 2;
const SOLVER: u8 = 3;

fn load(ctx: &Ctx, file: &str) -> Result<Compiled, u8> {
    let c = pelv::compile(file, &mut FsLoader);
    ctx.diags(&c, &c.diags);
    // The root file is E0103 with no place in any source: the file named on
    // the command line cannot be read, a usage error (§9.1).
    if c.diags
        .iter()
        .any(|d| d.code == "E0103" && d.span().is_generated())
    {
        return Err(USAGE);
    }
    if c.has_errors() {
        return Err(MODEL);
    }
    Ok(c)
}

fn sets(ctx: &Ctx, c: &Compiled, sets: &[String]) -> Result<Vec<(ParamId, f64)>, u8> {
    let mut out = Vec::new();
    let mut bad = Vec::new();
    for s in sets {
        match pelv::study::parse_set(&c.model, s) {
            Ok(x) => out.push(x),
            Err(d) => bad.push(d),
        }
    }
    if !bad.is_empty() {
        ctx.diags(c, &bad);
        return Err(USAGE);
    }
    Ok(out)
}

/// Compiles `file` and reads its `--set` values: the start of every
/// command that solves.
fn load_with_sets(
    ctx: &Ctx,
    file: &str,
    s: &[String],
) -> Result<(Compiled, Vec<(ParamId, f64)>), u8> {
    let c = load(ctx, file)?;
    let over = sets(ctx, &c, s)?;
    Ok((c, over))
}

/// `pelv import FILE -o DIR`: the diagnostics to stderr, the files into
/// DIR (nothing is written when the import has an error), then the written
/// model checked as `pelv check` would.
fn import_cmd(ctx: &Ctx, file: &str, dir: &str, opts: &pelv::import::Options) -> u8 {
    let text = match read_model_file(file) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read `{file}`: {e}");
            return USAGE;
        }
    };
    let imp = pelv::import::import_osim_with(file, &text, opts);
    let _ =
        std::io::stderr().write_all(render::render(&imp.diags, &imp.sources, ctx.color).as_bytes());
    if imp.has_errors() {
        return MODEL;
    }
    if let Err(e) = std::fs::create_dir_all(dir) {
        eprintln!("error: cannot create `{dir}`: {e}");
        return USAGE;
    }
    let mut written = Vec::new();
    for (name, body) in &imp.files {
        let path = std::path::Path::new(dir).join(name);
        if let Err(e) = std::fs::write(&path, body) {
            eprintln!("error: cannot write `{}`: {e}", path.display());
            return USAGE;
        }
        written.push(path.to_string_lossy().into_owned());
    }
    for w in &written {
        eprintln!("wrote {w}");
        if let Err(code) = load(ctx, w) {
            return code;
        }
        eprintln!("ok: {w} checks without errors");
    }
    OK
}

/// Writes a result to `path` or stdout. A write that fails (a full disk,
/// stdout on /dev/full, a closed pipe) is an error exit, never a silent loss.
fn write_out(path: Option<&str>, text: &str) -> u8 {
    write_bytes(path, text.as_bytes())
}

/// [`write_out`] for text in parts, written one after another through a
/// buffer (not joined first).
fn write_lines<T: AsRef<[u8]>>(path: Option<&str>, parts: &[T]) -> u8 {
    fn all<T: AsRef<[u8]>>(w: impl Write, parts: &[T]) -> std::io::Result<()> {
        let mut w = std::io::BufWriter::with_capacity(1 << 16, w);
        for part in parts {
            w.write_all(part.as_ref())?;
        }
        w.flush()
    }
    let r = match path {
        Some(p) => std::fs::File::create(p).and_then(|f| all(f, parts)),
        None => all(std::io::stdout().lock(), parts),
    };
    match (r, path) {
        (Ok(()), _) => OK,
        (Err(e), Some(p)) => {
            eprintln!("error: cannot write `{p}`: {e}");
            USAGE
        }
        (Err(e), None) => {
            eprintln!("error: cannot write to stdout: {e}");
            USAGE
        }
    }
}

/// [`write_out`] for bytes (Parquet).
fn write_bytes(path: Option<&str>, text: &[u8]) -> u8 {
    write_lines(path, &[text])
}

/// Refuses an output path that names a file the model was read from:
/// `-o model.pelv` would overwrite the model with its results.
fn refuse_overwrite(c: &Compiled, output: Option<&str>, what: &str) -> Result<(), u8> {
    let Some(out) = output else {
        return Ok(());
    };
    let Ok(out_abs) = std::fs::canonicalize(out) else {
        // It does not exist yet, so it is no input either.
        return Ok(());
    };
    for f in &c.sources.files {
        if std::fs::canonicalize(&f.name).is_ok_and(|p| p == out_abs) {
            eprintln!(
                "error: {what} `{out}` is the model file `{}`; it would be overwritten",
                f.name
            );
            return Err(USAGE);
        }
    }
    Ok(())
}

fn run(ctx: &Ctx, cmd: Cmd) -> u8 {
    match cmd {
        Cmd::Fmt { check, files } => fmt_cmd(ctx, check, &files),
        Cmd::Lsp => lsp::run(),
        Cmd::Merge { shards, output } => mergecmd::merge_cmd(ctx.color, &shards, output.as_deref()),
        Cmd::Test {
            paths,
            snapshots,
            accept,
            format,
        } => testcmd::test_cmd(
            &testcmd::Opts {
                color: ctx.color,
                max_iter: ctx.max_iter,
                snapshots: snapshots || accept,
                accept,
                format,
            },
            &paths,
        ),
        Cmd::Diff { old, new, sets: s } => testcmd::diff_cmd(
            &testcmd::Opts {
                color: ctx.color,
                max_iter: ctx.max_iter,
                snapshots: false,
                accept: false,
                format: testcmd::TestFormat::Text,
            },
            &old,
            &new,
            &s,
        ),
        Cmd::Check { file } => match load(ctx, &file) {
            Ok(c) => {
                let m = &c.model;
                let muscles = m
                    .elements
                    .values()
                    .filter(|e| e.kind == pelv::syntax::ast::ElementKind::Muscle)
                    .count();
                let nb = c.layout.as_ref().map_or(0, |l| l.bodies.len());
                eprintln!(
                    "ok: {} muscles, {} ligaments, {} joints, {} free bodies, {} stages, {} studies",
                    muscles,
                    m.elements.len() - muscles,
                    m.joints.len(),
                    nb,
                    m.stages.len(),
                    m.studies.len()
                );
                OK
            }
            Err(code) => code,
        },
        Cmd::Compile {
            file,
            stage,
            emit,
            sets: s,
            solver,
        } => {
            let ctx = &ctx.with(solver);
            let (c, over) = match load_with_sets(ctx, &file, &s) {
                Ok(x) => x,
                Err(code) => return code,
            };
            if let Err(code) = has_stages(ctx, &c) {
                return code;
            }
            compile_cmd(ctx, &c, stage.as_deref(), emit, &over)
        }
        Cmd::Import {
            file,
            output,
            reserves,
            residuals,
        } => {
            let opts = pelv::import::Options {
                reserves,
                residuals,
            };
            import_cmd(ctx, &file, &output, &opts)
        }
        Cmd::Inspect {
            file,
            sets: s,
            format,
        } => {
            let (c, over) = match load_with_sets(ctx, &file, &s) {
                Ok(x) => x,
                Err(code) => return code,
            };
            let mut diags = Vec::new();
            let ins = pelv::inspect::inspect(&c.model, &over, &mut diags);
            pelv::diagnostic::sort_dedup(&mut diags);
            if !diags.is_empty() {
                ctx.diags(&c, &diags);
                return MODEL;
            }
            let text = match format {
                InspectFormat::Table => pelv::inspect::to_table(&c.model, &ins),
                InspectFormat::Json => {
                    serde_json::to_string_pretty(&pelv::inspect::to_json(&c.model, &ins))
                        .unwrap_or_default()
                        + "\n"
                }
            };
            write_out(None, &text)
        }
        Cmd::Solve {
            file,
            sets: s,
            format,
            explain,
            solver,
        } => {
            let ctx = &ctx.with(solver);
            let (c, over) = match load_with_sets(ctx, &file, &s) {
                Ok(x) => x,
                Err(code) => return code,
            };
            if let Err(code) = has_stages(ctx, &c) {
                return code;
            }
            if format == Format::Parquet {
                return mergecmd::no_parquet(ctx, &c);
            }
            let Some(lay) = c.layout.as_ref() else {
                return MODEL;
            };
            let mut diags = Vec::new();
            let env = pelv::eval::env_for(&c.model, &over, &mut diags);
            if !diags.is_empty() {
                ctx.diags(&c, &diags);
                return MODEL;
            }
            let mut solvers = ctx.solvers();
            match pelv::solve::solve_posture(&c.model, lay, env, &[], &mut solvers, false) {
                Ok(sol) => {
                    ctx.diags(&c, &sol.warnings);
                    let text = match format {
                        Format::Table => report::solution_table(&c.model, &sol),
                        Format::Json => {
                            serde_json::to_string_pretty(&report::solution_json(&c.model, &sol))
                                .unwrap_or_default()
                                + "\n"
                        }
                        Format::Csv | Format::Parquet => report::solution_csv(&c.model, &sol),
                        Format::Sto => pelv::sto::sto(
                            &c.model,
                            pelv::sto::StoKind::Force,
                            &[Ok(sol.clone())],
                            &[0.0],
                        )
                        .unwrap_or_default(),
                    };
                    let text = if explain {
                        text + "\n" + &report::explain(&c.model, &sol)
                    } else {
                        text
                    };
                    write_out(None, &text)
                }
                Err(f) => {
                    ctx.diags(&c, &f.diags);
                    if f.solver {
                        SOLVER
                    } else {
                        MODEL
                    }
                }
            }
        }
        Cmd::Run {
            file,
            study,
            motion,
            format,
            shard,
            output,
            sets: s,
            no_reuse,
            plot,
            solver,
        } => {
            let ctx = &ctx.with(solver);
            let (c, over) = match load_with_sets(ctx, &file, &s) {
                Ok(x) => x,
                Err(code) => return code,
            };
            if let Err(code) = refuse_overwrite(&c, output.as_deref(), "the output")
                .and_then(|()| refuse_overwrite(&c, plot.plot.as_deref(), "the plot"))
            {
                return code;
            }
            let motion = match motion.as_deref().map(|m| motion_study(ctx, &c, m)) {
                Some(Ok(st)) => Some(st),
                Some(Err(code)) => return code,
                None => None,
            };
            let Some(study) = study.or_else(|| motion.as_ref().map(|m| m.name.clone())) else {
                return list_studies(ctx, &c);
            };
            if let Err(code) = has_stages(ctx, &c) {
                return code;
            }
            run_cmd(
                ctx,
                &c,
                &study,
                format,
                shard.as_deref(),
                output.as_deref(),
                &over,
                !no_reuse,
                &plot,
                motion.as_ref(),
            )
        }
        Cmd::Render {
            file,
            sets: s,
            view,
            solve,
            output,
            solver,
        } => render_cmd(&ctx.with(solver), &file, &s, view, solve, output.as_deref()),
    }
}

/// E0404 for a command that solves a model without a stage: there is
/// nothing to solve, and forces of 0 would read as an answer.
fn has_stages(ctx: &Ctx, c: &Compiled) -> Result<(), u8> {
    if !c.model.stages.is_empty() {
        return Ok(());
    }
    let d = Diagnostic::error(
        "E0404",
        "the model has no stage: there is nothing to solve",
        pelv::Span::GENERATED,
    )
    .with_help("add a stage, e.g. `stage effort { minimize sum(stress(muscles)^2) }`");
    ctx.diags(c, &[d]);
    Err(USAGE)
}

/// `pelv run FILE` without `--study`: E0403 with the model's studies.
fn list_studies(ctx: &Ctx, c: &Compiled) -> u8 {
    let names: Vec<&str> = c.model.studies.iter().map(|s| s.name.as_str()).collect();
    let mut d = Diagnostic::error(
        "E0403",
        "`pelv run` needs `--study NAME`",
        pelv::Span::GENERATED,
    );
    d = if names.is_empty() {
        d.with_help("the model has no study; declare one with `study NAME { sweep ... }`")
    } else {
        d.with_help(format!("the model's studies: {}", names.join(", ")))
    };
    ctx.diags(c, &[d]);
    USAGE
}

fn compile_cmd(
    ctx: &Ctx,
    c: &Compiled,
    stage: Option<&str>,
    emit: Emit,
    over: &[(ParamId, f64)],
) -> u8 {
    let model = &c.model;
    let Some(lay) = c.layout.as_ref() else {
        return MODEL;
    };
    let chosen: Vec<pelv::model::StageId> = match stage {
        Some(name) => match model.stages.iter().find(|(_, s)| s.name == name) {
            Some((id, _)) => vec![id],
            None => {
                let mut d = Diagnostic::error(
                    "E0403",
                    format!("the model has no stage `{name}`"),
                    pelv::Span::GENERATED,
                );
                let names: Vec<&str> = model.stages.values().map(|s| s.name.as_str()).collect();
                if let Some(s) = pelv::resolve::suggest(name, names.into_iter()) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                ctx.diags(c, &[d]);
                return USAGE;
            }
        },
        None => model.stages.ids().collect(),
    };
    let mut diags = Vec::new();
    let env = pelv::eval::env_for(model, over, &mut diags);
    let (mut nums, scaled) = pelv::lower::posture(model, lay, env.clone(), &mut diags);
    let default_lay = lay;
    let lay = scaled.as_ref().unwrap_or(lay);
    // A stage may use earlier stages' optima: solve them first.
    let needs_values = chosen.iter().any(|s| s.0 > 0);
    if needs_values {
        let mut solvers = ctx.solvers();
        match pelv::solve::solve_posture(model, default_lay, env, &[], &mut solvers, false) {
            Ok(sol) => {
                for (i, st) in sol.stages.iter().enumerate() {
                    let factor = model
                        .stages
                        .values()
                        .nth(i)
                        .map_or(1.0, |s| s.objective.report_unit().1);
                    if let Some(v) = nums.env.stages.get_mut(i) {
                        *v = st.objective * factor;
                    }
                }
            }
            Err(f) => {
                ctx.diags(c, &f.diags);
                return if f.solver { SOLVER } else { MODEL };
            }
        }
    }
    let mut out = String::new();
    let mut json = Vec::new();
    for s in chosen {
        let p = pelv::lower::lower_stage(model, lay, &nums, s, &[], &mut diags);
        match emit {
            Emit::Text => {
                out.push_str(&report::problem_text(model, lay, &p));
                out.push('\n');
            }
            Emit::Json => json.push(report::problem_json(&p)),
            Emit::Mps => match report::problem_mps(model, &p) {
                Ok(text) => out.push_str(&text),
                Err(d) => diags.push(d),
            },
            Emit::ClarabelJson => {
                out.push_str(&report::problem_clarabel_json(&p));
                out.push('\n');
            }
        }
    }
    if !diags.is_empty() {
        ctx.diags(c, &diags);
        if diags.iter().any(Diagnostic::is_error) {
            return MODEL;
        }
    }
    if emit == Emit::Json {
        out = serde_json::to_string_pretty(&json).unwrap_or_default() + "\n";
    }
    write_out(None, &out)
}

#[allow(clippy::too_many_arguments)]
fn run_cmd(
    ctx: &Ctx,
    c: &Compiled,
    name: &str,
    format: Format,
    shard: Option<&str>,
    output: Option<&str>,
    over: &[(ParamId, f64)],
    reuse: bool,
    plot: &PlotArgs,
    motion: Option<&pelv::model::Study>,
) -> u8 {
    let model = &c.model;
    let Some(lay) = c.layout.as_ref() else {
        return MODEL;
    };
    let Some(study) = motion.or_else(|| model.study_by_name(name)) else {
        let mut d = Diagnostic::error(
            "E0403",
            format!("the model has no study `{name}`"),
            pelv::Span::GENERATED,
        );
        let names: Vec<&str> = model.studies.iter().map(|s| s.name.as_str()).collect();
        if let Some(s) = pelv::resolve::suggest(name, names.iter().copied()) {
            d = d.with_help(format!("did you mean `{s}`?"));
        } else if !names.is_empty() {
            d = d.with_help(format!("studies: {}", names.join(", ")));
        }
        ctx.diags(c, &[d]);
        return USAGE;
    };
    ignored_options(ctx, c, study, over, plot);
    let all = pelv::study::postures(study, over);
    let (all, shard) = match mergecmd::shard_slice(ctx, c, all, shard, format, output) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let n = all.len();
    let bar = (std::io::stderr().is_terminal() && n > 20).then(|| {
        let b = indicatif::ProgressBar::new(n as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} postures {elapsed}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let tick = || {
        if let Some(b) = &bar {
            b.inc(1);
        }
    };
    let run = pelv::study::run_postures(model, lay, study, &all, reuse, &tick, ctx.max_iter);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let summary = pelv::report::solver_summary(&run);
    let mut code = OK;
    let mut first_failure = true;
    // A warning at one place is printed once, for the first posture that
    // has it, however many postures have it.
    let mut warned: Vec<(&'static str, pelv::Span)> = Vec::new();
    let rows: Vec<Result<pelv::solve::Solution, String>> = run
        .solutions
        .into_iter()
        .enumerate()
        .map(|(i, r)| match r {
            Ok(s) => {
                if first_failure {
                    let new: Vec<Diagnostic> = s
                        .warnings
                        .iter()
                        .filter(|w| !warned.contains(&(w.code, w.span())))
                        .cloned()
                        .collect();
                    if !new.is_empty() {
                        eprintln!(
                            "posture {} of {n}{}:",
                            i + 1,
                            all.get(i)
                                .map(|p| posture_words(model, study, p))
                                .unwrap_or_default()
                        );
                        warned.extend(new.iter().map(|w| (w.code, w.span())));
                        ctx.diags(c, &new);
                    }
                }
                Ok(s)
            }
            Err(f) => {
                if first_failure {
                    // "at this posture" in a diagnostic: say which one.
                    eprintln!(
                        "posture {} of {n}{}:",
                        i + 1,
                        all.get(i)
                            .map(|p| posture_words(model, study, p))
                            .unwrap_or_default()
                    );
                    ctx.diags(c, &f.diags);
                    first_failure = false;
                }
                code = code.max(if f.solver { SOLVER } else { MODEL });
                Err(f
                    .diags
                    .first()
                    .map_or("failed".into(), |d| format!("{} {}", d.code, d.message)))
            }
        })
        .collect();
    let shown = pelv::study::reported_params(study);
    let keys: Vec<f64> = all.iter().map(|p| p.key.unwrap_or(f64::NAN)).collect();
    let key_name = pelv::study::key_name(study);
    let key = key_name.map(|k| (k, keys.as_slice()));
    let mark = shard.map(|s| pelv::shard::csv_mark(&s, &model.name, &study.name));
    let text = match format {
        Format::Parquet => {
            match pelv::parquet_out::study_parquet(
                model,
                &study.name,
                &shown,
                &rows,
                key,
                shard.as_ref(),
            ) {
                Ok(bytes) => {
                    let w = write_bytes(output, &bytes);
                    let p = plot_cmd(ctx, c, study, &all, &rows, plot);
                    return code.max(w).max(p);
                }
                Err(e) => {
                    eprintln!("error: cannot write Parquet: {e}");
                    return USAGE;
                }
            }
        }
        Format::Csv => {
            let mut lines = report::study_csv_lines(model, &shown, &rows, key);
            if let Some(m) = mark {
                lines.insert(0, m);
            }
            let w = write_lines(output, &lines);
            let p = plot_cmd(ctx, c, study, &all, &rows, plot);
            std::mem::forget(rows);
            return code.max(w).max(p);
        }
        Format::Table => report::study_table_keyed(model, &shown, &rows, key),
        Format::Sto => {
            let times: Vec<f64> = match key {
                Some((_, k)) => k.to_vec(),
                None => (1..=rows.len()).map(|i| i as f64).collect(),
            };
            let w = write_sto(c, &rows, &times, output);
            let p = plot_cmd(ctx, c, study, &all, &rows, plot);
            return code.max(w).max(p);
        }
        Format::Json => {
            let postures: Vec<serde_json::Value> = rows
                .iter()
                .zip(&all)
                .map(|(r, p)| match r {
                    Ok(s) => keyed_json(report::solution_json(model, s), key_name, p.key),
                    Err(e) => {
                        // A failed posture says where it failed, as a
                        // solved one does.
                        let env = pelv::study::posture_env(model, Some(study), p, &mut Vec::new());
                        let params: serde_json::Map<String, serde_json::Value> = model
                            .params
                            .iter()
                            .map(|(id, par)| {
                                let v = env.params.get(id.0 as usize).copied();
                                (par.name.clone(), serde_json::json!(v))
                            })
                            .collect();
                        keyed_json(
                            serde_json::json!({ "params": params, "error": e }),
                            key_name,
                            p.key,
                        )
                    }
                })
                .collect();
            let mut o = serde_json::json!({
                "model": model.name, "study": study.name, "postures": postures,
                "solver": summary,
            });
            if let (Some(s), Some(m)) = (shard.as_ref(), o.as_object_mut()) {
                m.insert("shard".into(), pelv::shard::json_mark(s));
            }
            serde_json::to_string_pretty(&o).unwrap_or_default() + "\n"
        }
    };
    let w = write_out(output, &text);
    let p = plot_cmd(ctx, c, study, &all, &rows, plot);
    // The process ends after `pelv run`: freeing a long study's solutions
    // one vector at a time is left to the exit (it was 2 % of a
    // 1,001-posture run).
    std::mem::forget(rows);
    code.max(w).max(p)
}

/// `pelv run --motion FILE`: the motion as a study (E0701 when it cannot
/// be read; its errors and W0013 printed).
fn motion_study(ctx: &Ctx, c: &Compiled, path: &str) -> Result<pelv::model::Study, u8> {
    let text = match read_model_file(path) {
        Ok(t) => t,
        Err(e) => {
            let d = Diagnostic::error(
                "E0701",
                format!("cannot read motion `{path}`: {e}"),
                pelv::Span::GENERATED,
            );
            ctx.diags(c, &[d]);
            return Err(MODEL);
        }
    };
    let (study, diags) = pelv::table::motion_study(&c.model, path, &text);
    if !diags.is_empty() {
        ctx.diags(c, &diags);
    }
    study.ok_or(MODEL)
}

/// `--format sto`: the force file to stdout or `-o FILE`; with `-o DIR/`
/// (or an existing folder) OpenSim's two files in DIR,
/// `<model>_StaticOptimization_force.sto` and, for elements with `fmax`,
/// `..._activation.sto`.
fn write_sto(
    c: &Compiled,
    rows: &[Result<pelv::solve::Solution, String>],
    times: &[f64],
    output: Option<&str>,
) -> u8 {
    use pelv::sto::{sto, StoKind};
    let text = |k| sto(&c.model, k, rows, times);
    let Some(out) = output else {
        return write_out(None, &text(StoKind::Force).unwrap_or_default());
    };
    let is_dir = out.ends_with('/') || std::path::Path::new(out).is_dir();
    if !is_dir {
        return write_out(Some(out), &text(StoKind::Force).unwrap_or_default());
    }
    if let Err(e) = std::fs::create_dir_all(out) {
        eprintln!("error: cannot create `{out}`: {e}");
        return USAGE;
    }
    let mut code = OK;
    for k in [StoKind::Force, StoKind::Activation] {
        if let Some(t) = text(k) {
            let path =
                std::path::Path::new(out).join(format!("{}{}", c.model.name, k.file_suffix()));
            code = code.max(write_out(Some(&path.to_string_lossy()), &t));
        }
    }
    code
}

/// A posture's JSON with its table row's `time` or `row` field first.
fn keyed_json(v: serde_json::Value, key: Option<&str>, at: Option<f64>) -> serde_json::Value {
    match (key, v) {
        (Some(k), serde_json::Value::Object(m)) => {
            let mut out = serde_json::Map::new();
            out.insert(k.to_string(), serde_json::json!(at.map(report::round15)));
            out.extend(m);
            serde_json::Value::Object(out)
        }
        (_, v) => v,
    }
}

/// W0006 for options that `run` would otherwise ignore without a word: a
/// `--set` of a param the study sweeps or sets (the study's values win),
/// and `--plot-elements` or `--plot-quantity` without `--plot`.
fn ignored_options(
    ctx: &Ctx,
    c: &Compiled,
    study: &pelv::model::Study,
    over: &[(ParamId, f64)],
    plot: &PlotArgs,
) {
    let model = &c.model;
    let mut warn = Vec::new();
    let mut seen = Vec::new();
    for (pid, _) in over {
        if seen.contains(pid) {
            continue;
        }
        seen.push(*pid);
        let by = if study.sweeps.iter().any(|s| s.params().any(|q| q == *pid)) {
            "sweeps"
        } else if study.sets.iter().any(|(p, _)| p == pid) {
            "sets"
        } else {
            continue;
        };
        let name = &model.params[*pid].name;
        warn.push(Diagnostic::warning(
            "W0006",
            format!(
                "`--set {name}` has no effect: study `{}` {by} `{name}`, and its values win",
                study.name
            ),
            pelv::Span::GENERATED,
        ));
    }
    if plot.plot.is_none() {
        let given = [
            ("--plot-elements", plot.plot_elements.is_some()),
            ("--plot-quantity", plot.plot_quantity.is_some()),
            ("--plot-joints", plot.plot_joints.is_some()),
            ("--x", plot.x.is_some()),
        ];
        for (opt, _) in given.iter().filter(|g| g.1) {
            warn.push(
                Diagnostic::warning(
                    "W0006",
                    format!("`{opt}` has no effect without `--plot OUT.svg`"),
                    pelv::Span::GENERATED,
                )
                .with_help("add `--plot OUT.svg` to draw the study"),
            );
        }
    }
    if !warn.is_empty() {
        ctx.diags(c, &warn);
    }
}

#[derive(clap::Args)]
struct PlotArgs {
    /// Also draw the study as an SVG line plot (against its first sweep
    /// unless `--x` names another param).
    #[arg(long, value_name = "OUT.svg")]
    plot: Option<String>,
    /// Elements to plot: names, wildcards, `muscles`, comma lists,
    /// `muscles - psoas_*` [default: the 8 with the largest peak].
    #[arg(long, value_name = "SELECTOR")]
    plot_elements: Option<String>,
    /// Joint components to plot: `hip_r.y, si_*.norm, elbow.mz` (x y z
    /// norm in N, mx my mz mnorm in N*m; one unit per plot).
    #[arg(long, value_name = "JOINT.COMP,...")]
    plot_joints: Option<String>,
    /// What to plot of the elements [default: stress].
    #[arg(long, value_enum, value_name = "QUANTITY")]
    plot_quantity: Option<PlotQuantity>,
    /// The param on the plot's x axis [default: the study's first sweep].
    #[arg(long = "x", value_name = "PARAM")]
    x: Option<String>,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum PlotQuantity {
    /// Stress in MPa.
    Stress,
    /// Force in N.
    Force,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum ViewArg {
    Ventral,
    Lateral,
    Superior,
}

fn plot_cmd(
    ctx: &Ctx,
    c: &Compiled,
    study: &pelv::model::Study,
    postures: &[pelv::study::Posture],
    rows: &[Result<pelv::solve::Solution, String>],
    args: &PlotArgs,
) -> u8 {
    let Some(path) = args.plot.as_deref() else {
        return OK;
    };
    let usage = |msg: String| {
        ctx.diags(c, &[Diagnostic::error("E0402", msg, pelv::Span::GENERATED)]);
        USAGE
    };
    let qty = match args.plot_quantity.unwrap_or(PlotQuantity::Stress) {
        PlotQuantity::Stress => pelv::svg::Quantity::Stress,
        PlotQuantity::Force => pelv::svg::Quantity::Force,
    };
    let mut series: Option<Vec<pelv::svg::Source>> = None;
    if let Some(sel) = args.plot_elements.as_deref() {
        match pelv::svg::select_elements(&c.model, sel) {
            Ok(e) => {
                series
                    .get_or_insert_with(Vec::new)
                    .extend(e.into_iter().map(|e| pelv::svg::Source::Element(e, qty)));
            }
            Err(m) => return usage(format!("--plot-elements: {m}")),
        }
    }
    if let Some(sel) = args.plot_joints.as_deref() {
        match pelv::svg::select_joints(&c.model, sel) {
            Ok(js) => {
                series
                    .get_or_insert_with(Vec::new)
                    .extend(js.into_iter().map(|(j, k)| pelv::svg::Source::Joint(j, k)));
            }
            Err(m) => return usage(format!("--plot-joints: {m}")),
        }
    }
    let x = match args.x.as_deref() {
        None => None,
        Some(name) => match c.model.params.iter().find(|(_, p)| p.name == name) {
            Some((id, _)) => Some(id),
            None => {
                let mut m = format!("--x: the model has no param `{name}`");
                let names = c.model.params.values().map(|p| p.name.as_str());
                if let Some(s) = pelv::resolve::suggest(name, names) {
                    m.push_str(&format!("; did you mean `{s}`?"));
                }
                return usage(m);
            }
        },
    };
    let spec = pelv::svg::PlotSpec {
        x,
        series,
        quantity: qty,
    };
    let sols: Vec<Option<&pelv::solve::Solution>> = rows.iter().map(|r| r.as_ref().ok()).collect();
    match pelv::svg::plot_study(&c.model, study, postures, &sols, &spec) {
        Ok(svg) => write_out(Some(path), &svg),
        Err(m) => usage(format!("--plot: {m}")),
    }
}

fn render_cmd(
    ctx: &Ctx,
    file: &str,
    set_args: &[String],
    view: ViewArg,
    solve: bool,
    output: Option<&str>,
) -> u8 {
    let (c, over) = match load_with_sets(ctx, file, set_args) {
        Ok(x) => x,
        Err(code) => return code,
    };
    if let Err(code) = refuse_overwrite(&c, output, "the output") {
        return code;
    }
    if solve {
        if let Err(code) = has_stages(ctx, &c) {
            return code;
        }
    }
    let mut diags = Vec::new();
    let sol = if solve {
        let Some(lay) = c.layout.as_ref() else {
            return MODEL;
        };
        let env = pelv::eval::env_for(&c.model, &over, &mut diags);
        let mut solvers = ctx.solvers();
        match pelv::solve::solve_posture(&c.model, lay, env, &[], &mut solvers, false) {
            Ok(s) => {
                ctx.diags(&c, &s.warnings);
                Some(s)
            }
            Err(f) => {
                ctx.diags(&c, &f.diags);
                return if f.solver { SOLVER } else { MODEL };
            }
        }
    } else {
        None
    };
    let view = match view {
        ViewArg::Ventral => pelv::svg::View::Ventral,
        ViewArg::Lateral => pelv::svg::View::Lateral,
        ViewArg::Superior => pelv::svg::View::Superior,
    };
    let svg = pelv::svg::render_posture(&c.model, &over, sol.as_ref(), view, &mut diags);
    if !diags.is_empty() {
        ctx.diags(&c, &diags);
        if diags.iter().any(Diagnostic::is_error) {
            return MODEL;
        }
    }
    write_out(output, &svg)
}

/// `pelv fmt`: exit 1 when `--check` finds a file that is not formatted or
/// a file cannot be formatted, 2 when a file cannot be read or written.
fn fmt_cmd(ctx: &Ctx, check: bool, files: &[String]) -> u8 {
    let mut code = OK;
    for f in files {
        let text = match read_model_file(f) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error[E0103]: cannot read `{f}`: {e}");
                code = code.max(USAGE);
                continue;
            }
        };
        // Only text that parses is formatted: a syntax error is reported
        // as `pelv check` would, and the file is left alone.
        if let Err(d) = pelv::syntax::parse(0, &text) {
            let mut sources = pelv::SourceMap::default();
            sources.add(f.clone(), text.clone());
            let _ =
                std::io::stderr().write_all(render::render(&[d], &sources, ctx.color).as_bytes());
            code = code.max(MODEL);
            continue;
        }
        // A byte-order mark stays where it is; the formatter sees the text after it.
        let (bom, body) = match text.strip_prefix('\u{FEFF}') {
            Some(rest) => ("\u{FEFF}", rest),
            None => ("", text.as_str()),
        };
        match pelv::fmt::format_source(body).map(|out| format!("{bom}{out}")) {
            Ok(out) if out == text => {}
            Ok(out) => {
                if check {
                    eprintln!("{f}: not formatted");
                    code = code.max(MODEL);
                } else if let Err(e) = std::fs::write(f, out) {
                    eprintln!("error: cannot write `{f}`: {e}");
                    code = code.max(USAGE);
                }
            }
            Err(e) => {
                eprintln!(
                    "error[E0001]: {f}: cannot format: {} at byte {}",
                    e.message, e.offset
                );
                code = code.max(MODEL);
            }
        }
    }
    code
}

/// ` (flexion = 30 deg, load = 200 N)`: the swept values of a posture.
fn posture_words(
    model: &pelv::model::Model,
    study: &pelv::model::Study,
    p: &pelv::study::Posture,
) -> String {
    use pelv::units::Dim;
    let key = pelv::study::key_name(study).zip(p.key).map(|(k, v)| {
        format!(
            "{k} = {}{}",
            report::fmt_sig(v),
            if k == "time" { " s" } else { "" }
        )
    });
    let words: Vec<String> = key
        .into_iter()
        .chain(
            study
                .sweeps
                .iter()
                .flat_map(|sw| sw.params())
                .filter_map(|sp| {
                    let (pid, v) = p.overrides.iter().rev().find(|o| o.0 == sp)?;
                    let par = &model.params[*pid];
                    let (v, unit) = match par.dim {
                        d if d == Dim::ANGLE => (v.to_degrees(), " deg"),
                        d if d == Dim::LENGTH => (*v, " m"),
                        d if d == Dim::FORCE => (*v, " N"),
                        d if d == Dim::MASS => (*v, " kg"),
                        d if d == Dim::MOMENT => (*v, " N*m"),
                        d if d == Dim::NONE => (*v, ""),
                        _ => (*v, " (SI)"),
                    };
                    Some(format!("{} = {}{unit}", par.name, report::fmt_sig(v)))
                }),
        )
        .collect();
    if words.is_empty() {
        String::new()
    } else {
        format!(" ({})", words.join(", "))
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { USAGE } else { OK });
        }
    };
    let color = match cli.color.as_str() {
        "always" => true,
        "never" => false,
        _ => std::io::stderr().is_terminal(),
    };
    let ctx = Ctx {
        color,
        max_iter: None,
    };
    ExitCode::from(run(&ctx, cli.cmd))
}
