//! File-driven UI tests. Every `tests/ui/**/*.pelv` is one case; its
//! leading comment block states what must happen:
//!
//! ```text
//! // expect: error E0101, warning W0002   the exact set of codes emitted
//! // expect: ok                           checks clean (listed warnings only)
//! // expect: solved                       checks and solves every stage
//! // expect: helper                       imported by other cases; skipped
//! // run: solve --set x=1m                drive the real binary instead
//! // exit: 2                              the binary's exit code (derived
//!                                         from the codes when absent)
//! ```
//!
//! A `tests/ui/**/*.osim` file is a case of `pelv import`: the same lines
//! as XML comments (`<!-- expect: error E0803 -->`, `<!-- run: import -o
//! DIR -->`).
//!
//! Library cases compile through a `MemLoader` holding every file of
//! tests/ui (so imports resolve), compare the set of codes with the header
//! and snapshot the colour-free render. `solved` cases snapshot the
//! `compile --emit text` of every stage at the default posture, followed
//! by the solution. `run` cases execute `pelv --color never SUB FILE ARGS`
//! from tests/ui, check the exit code and the codes in stderr, and
//! snapshot stderr. Snapshots are `tests/snapshots/ui__<path>.snap` with
//! `/` in the path written as `__`.

#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use pelv::diagnostic::{Diagnostic, Severity, CODES};
use pelv::model::Id;
use pelv::resolve::MemLoader;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const UI_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/ui");
const SNAP_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/snapshots");

/// Codes that no UI file triggers, each with the reason. Keep it short:
/// the coverage test fails when a listed code does get a test.
const UNTRIGGERABLE: &[(&str, &str)] = &[
    (
        "W0004",
        "a safety net: Clarabel keeps the equality rows to ~1e-12 even at reduced \
     accuracy, and since the stress columns are scaled to the model's loads no \
     known model leaves a residual above 1e-5 of its largest force; \
     src/solve.rs unit-tests the check itself",
    ),
    (
        "E0904",
        "needs several shard files, and a UI case hands `pelv merge` only its own \
     .pelv file; tests/shard.rs merges real shards with one missing, one twice \
     and one of another study",
    ),
    (
        "E0905",
        "needs stdout to be a terminal, and the harness captures it; \
     src/mergecmd.rs checks `is_terminal` before writing Parquet",
    ),
];

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Sev {
    Error,
    Warning,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    Errors,
    Ok,
    Solved,
    Helper,
}

type Codes = BTreeSet<(Sev, String)>;

#[derive(Debug)]
struct Case {
    /// Path below tests/ui with `/` separators; also the file's name in
    /// the loader and in rendered diagnostics.
    rel: String,
    outcome: Outcome,
    codes: Codes,
    run: Option<Vec<String>>,
    exit: Option<i32>,
}

impl Case {
    fn snapshot_name(&self) -> String {
        self.rel
            .trim_end_matches(".pelv")
            .trim_end_matches(".osim")
            .replace('/', "__")
    }
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out);
        } else if p.extension().is_some_and(|x| x == "pelv" || x == "osim") {
            out.push(p);
        }
    }
}

/// Every .pelv under tests/ui as (relative path, text), sorted.
fn files() -> Vec<(String, String)> {
    let mut paths = Vec::new();
    walk(Path::new(UI_DIR), &mut paths);
    paths
        .into_iter()
        .map(|p| {
            let rel = p
                .strip_prefix(UI_DIR)
                .unwrap()
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            let text = std::fs::read_to_string(&p).unwrap();
            (rel, text)
        })
        .collect()
}

fn parse_expect(spec: &str) -> Result<(Outcome, Codes), String> {
    let mut outcome = None;
    let mut sev = None;
    let mut codes = Codes::new();
    for tok in spec
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
    {
        match tok {
            "ok" | "solved" | "helper" if outcome.is_none() && codes.is_empty() => {
                outcome = Some(match tok {
                    "ok" => Outcome::Ok,
                    "solved" => Outcome::Solved,
                    _ => Outcome::Helper,
                });
            }
            "error" => sev = Some(Sev::Error),
            "warning" => sev = Some(Sev::Warning),
            code if code.len() == 5
                && code[1..].chars().all(|c| c.is_ascii_digit())
                && (code.starts_with('E') || code.starts_with('W')) =>
            {
                let s = sev.ok_or_else(|| format!("`{code}` needs `error` or `warning`"))?;
                if (s == Sev::Error) != code.starts_with('E') {
                    return Err(format!("`{code}` listed with the wrong severity"));
                }
                codes.insert((s, code.to_string()));
            }
            other => return Err(format!("cannot read `{other}` in `// expect: {spec}`")),
        }
    }
    let outcome = outcome.unwrap_or(Outcome::Errors);
    match outcome {
        Outcome::Errors if !codes.iter().any(|c| c.0 == Sev::Error) => {
            Err("an error case must list at least one error code".into())
        }
        Outcome::Ok | Outcome::Solved if codes.iter().any(|c| c.0 == Sev::Error) => {
            Err("`ok` and `solved` may list warnings only".into())
        }
        Outcome::Helper if !codes.is_empty() => Err("a helper lists no codes".into()),
        _ => Ok((outcome, codes)),
    }
}

/// Reads the header: the comment lines before the first other line.
fn parse_case(rel: &str, text: &str) -> Result<Case, String> {
    let mut expect = None;
    let mut run = None;
    let mut exit = None;
    for line in text.lines() {
        let line = line.trim();
        // An .osim case (for `pelv import`) writes its header as XML
        // comments: `<!-- expect: ... -->`.
        let xml = line.strip_prefix("<!--").map(|r| r.trim_end_matches("-->"));
        let Some(c) = line.strip_prefix("//").or(xml) else {
            break;
        };
        let c = c.trim();
        if let Some(s) = c.strip_prefix("expect:") {
            if expect.replace(parse_expect(s.trim())?).is_some() {
                return Err("two `// expect:` lines".into());
            }
        } else if let Some(s) = c.strip_prefix("run:") {
            let args: Vec<String> = s.split_whitespace().map(String::from).collect();
            if args.is_empty() {
                return Err("`// run:` needs a subcommand".into());
            }
            run = Some(args);
        } else if let Some(s) = c.strip_prefix("exit:") {
            exit = Some(
                s.trim()
                    .parse()
                    .map_err(|_| format!("cannot read `// exit:{s}`"))?,
            );
        }
    }
    let (outcome, codes) = expect.ok_or("no `// expect:` line in the header")?;
    if outcome == Outcome::Helper && run.is_some() {
        return Err("a helper cannot have `// run:`".into());
    }
    Ok(Case {
        rel: rel.to_string(),
        outcome,
        codes,
        run,
        exit,
    })
}

fn codes_of(diags: &[Diagnostic]) -> Codes {
    diags
        .iter()
        .map(|d| {
            let s = match d.severity {
                Severity::Error => Sev::Error,
                Severity::Warning => Sev::Warning,
            };
            (s, d.code.to_string())
        })
        .collect()
}

fn show(c: &Codes) -> String {
    if c.is_empty() {
        return "nothing".into();
    }
    c.iter()
        .map(|(s, k)| format!("{} {k}", if *s == Sev::Error { "error" } else { "warning" }))
        .collect::<Vec<_>>()
        .join(", ")
}

fn loader(all: &[(String, String)]) -> MemLoader {
    let mut l = MemLoader::default();
    for (rel, text) in all.iter().chain(&data_files()) {
        l.files
            .insert(pelv::resolve::normalize(rel), text.to_string());
    }
    l
}

/// The tables under tests/ui (`.csv`, `.mot`, `.sto`) that cases read with
/// `sweep from`, as (relative path, text).
fn data_files() -> Vec<(String, String)> {
    fn walk_data(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk_data(&p, out);
            } else if p
                .extension()
                .is_some_and(|x| x == "csv" || x == "mot" || x == "sto")
            {
                out.push(p);
            }
        }
    }
    let mut paths = Vec::new();
    walk_data(Path::new(UI_DIR), &mut paths);
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let rel = p
                .strip_prefix(UI_DIR)
                .unwrap()
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            (rel, std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

fn snapshot(case: &Case, text: &str) {
    insta::with_settings!({
        snapshot_path => SNAP_DIR,
        prepend_module_to_snapshot => true,
        input_file => format!("{UI_DIR}/{}", case.rel),
        omit_expression => true,
    }, {
        insta::assert_snapshot!(case.snapshot_name(), text);
    });
}

/// The text of a solved case: `compile --emit text` of every stage (later
/// stages see earlier optima, as in the CLI), then the solution.
fn solved_text(c: &pelv::check::Compiled) -> Result<(String, Vec<Diagnostic>), String> {
    let model = &c.model;
    let lay = c.layout.as_ref().ok_or("no layout")?;
    let mut diags = Vec::new();
    let env = pelv::eval::env_for(model, &[], &mut diags);
    let mut solvers = pelv::solve::Solvers::single(None);
    let sol = pelv::solve::solve_posture(model, lay, env.clone(), &[], &mut solvers, false)
        .map_err(|f| {
            format!(
                "did not solve:\n{}",
                pelv::render::render(&f.diags, &c.sources, false)
            )
        })?;
    let mut nums = pelv::lower::numbers(model, lay, env, &mut diags);
    for ((i, st), stage) in sol.stages.iter().enumerate().zip(model.stages.values()) {
        nums.env.stages[i] = st.objective * stage.objective.report_unit().1;
    }
    let mut text = String::new();
    let mut warnings = c.diags.clone();
    warnings.extend(sol.warnings.iter().cloned());
    if !warnings.is_empty() {
        text.push_str(&pelv::render::render(&warnings, &c.sources, false));
        text.push('\n');
    }
    for s in model.stages.ids() {
        let p = pelv::lower::lower_stage(model, lay, &nums, s, &[], &mut diags);
        text.push_str(&pelv::report::problem_text(model, lay, &p));
        text.push('\n');
    }
    if !diags.is_empty() {
        return Err(format!(
            "lowering reported:\n{}",
            pelv::render::render(&diags, &c.sources, false)
        ));
    }
    let sig = pelv::report::fmt_sig;
    let _ = writeln!(text, "solution:");
    for st in &sol.stages {
        let _ = writeln!(
            text,
            "  stage {}: {}, objective {} {}",
            st.name,
            st.status,
            sig(st.objective),
            st.unit
        );
    }
    for (e, el) in model.elements.iter() {
        let f = sol.forces[e.idx()];
        if el.is_actuator() {
            let unit = pelv::report::actuator_unit(model, el);
            let a = sol.activation(e).unwrap_or(f64::NAN);
            _ = writeln!(text, "  {}: {} {unit}, control {}", el.name, sig(f), sig(a));
            continue;
        }
        match sol.stresses[e.idx()] {
            Some(s) => _ = writeln!(text, "  {}: {} N, {} MPa", el.name, sig(f), sig(s)),
            None => _ = writeln!(text, "  {}: {} N", el.name, sig(f)),
        }
    }
    for (j, jt) in model.joints.iter() {
        let r = sol.joints[j.idx()];
        let _ = writeln!(
            text,
            "  {}: ({}, {}, {}) N along {}",
            jt.name,
            sig(r[0]),
            sig(r[1]),
            sig(r[2]),
            model.links[jt.axes].name
        );
        if let Some(m) = sol.moment(j) {
            let _ = writeln!(
                text,
                "  {} moment: ({}, {}, {}) N*m",
                jt.name,
                sig(m[0]),
                sig(m[1]),
                sig(m[2])
            );
        }
    }
    let _ = writeln!(
        text,
        "  equilibrium residual below 1e-6 N: {}",
        sol.residual < 1e-6
    );
    Ok((text, warnings))
}

fn run_library(case: &Case, all: &[(String, String)]) -> Result<(), String> {
    let mut l = loader(all);
    let c = pelv::compile(&case.rel, &mut l);
    let got = codes_of(&c.diags);
    let rendered = pelv::render::render(&c.diags, &c.sources, false);
    match case.outcome {
        Outcome::Errors | Outcome::Ok => {
            if got != case.codes {
                return Err(format!(
                    "expected {}, got {}:\n{rendered}",
                    show(&case.codes),
                    show(&got)
                ));
            }
            if case.outcome == Outcome::Errors || !rendered.is_empty() {
                snapshot(case, &rendered);
            }
            // The command line reads the same files from disk and must say
            // the same, with exit 1 on an error.
            let (code, stderr) = pelv_cli(&["check", &case.rel])?;
            let want = if c.has_errors() { 1 } else { 0 };
            let same = if c.has_errors() {
                same_but_read_errors(&stderr, &rendered)
            } else {
                stderr.starts_with(&rendered) && stderr[rendered.len()..].starts_with("ok: ")
            };
            if code != Some(want) || !same {
                return Err(format!(
                    "`pelv check` exited with {code:?} (expected {want}) and printed:\n{stderr}\nwhere the library rendered:\n{rendered}"
                ));
            }
        }
        Outcome::Solved => {
            if c.has_errors() {
                return Err(format!("expected to solve, got:\n{rendered}"));
            }
            let (text, diags) = solved_text(&c)?;
            let got = codes_of(&diags);
            if got != case.codes {
                return Err(format!(
                    "expected warnings {}, got {}:\n{}",
                    show(&case.codes),
                    show(&got),
                    pelv::render::render(&diags, &c.sources, false)
                ));
            }
            snapshot(case, &text);
            let (code, stderr) = pelv_cli(&["solve", &case.rel])?;
            let rendered = pelv::render::render(&diags, &c.sources, false);
            if code != Some(0) || stderr != rendered {
                return Err(format!(
                    "`pelv solve` exited with {code:?} (expected 0) and printed:\n{stderr}\nwhere the library rendered:\n{rendered}"
                ));
            }
        }
        Outcome::Helper => {}
    }
    Ok(())
}

/// Equal texts, except that a file that cannot be read is described by the
/// loader (`no such file` in memory, the OS's words on disk).
fn same_but_read_errors(cli: &str, lib: &str) -> bool {
    let a: Vec<&str> = cli.lines().collect();
    let b: Vec<&str> = lib.lines().collect();
    let file = |l: &str| {
        l.strip_prefix("[E0103] Error: cannot read `")
            .or_else(|| l.strip_prefix("[E0701] Error: cannot read table `"))
            .and_then(|r| r.split_once("`: "))
            .map(|(f, _)| f.to_string())
    };
    a.len() == b.len()
        && a.iter()
            .zip(&b)
            .all(|(x, y)| x == y || file(x).is_some_and(|f| file(y) == Some(f)))
}

/// Runs `pelv --color never ARGS` in tests/ui: exit code and stderr.
fn pelv_cli(args: &[&str]) -> Result<(Option<i32>, String), String> {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pelv"))
        .current_dir(UI_DIR)
        .args(["--color", "never"])
        .args(args)
        .output()
        .map_err(|e| format!("cannot run pelv: {e}"))?;
    Ok((
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    ))
}

fn run_binary(case: &Case, args: &[String]) -> Result<(), String> {
    let (sub, rest) = args.split_first().ok_or("empty `// run:`")?;
    let mut argv = vec![sub.as_str(), case.rel.as_str()];
    argv.extend(rest.iter().map(String::as_str));
    let (code, stderr) = pelv_cli(&argv)?;
    let want_exit = case.exit.unwrap_or_else(|| {
        let errs: Vec<&str> = case
            .codes
            .iter()
            .filter(|c| c.0 == Sev::Error)
            .map(|c| c.1.as_str())
            .collect();
        if errs.iter().any(|c| c.starts_with("E04")) {
            2
        } else if errs.iter().any(|c| c.starts_with("E05")) {
            3
        } else if errs.is_empty() {
            0
        } else {
            1
        }
    });
    if code != Some(want_exit) {
        return Err(format!(
            "`pelv {sub} {} {}` exited with {code:?}, expected {want_exit}; stderr:\n{stderr}",
            case.rel,
            rest.join(" ")
        ));
    }
    let got = codes_in(&stderr);
    if got != case.codes {
        return Err(format!(
            "expected {} in stderr, got {}:\n{stderr}",
            show(&case.codes),
            show(&got)
        ));
    }
    snapshot(case, &stderr);
    Ok(())
}

/// The codes in rendered text: `[E0501] Error:` from ariadne, and
/// `error[E0401]:` for diagnostics without a place in a file.
fn codes_in(text: &str) -> Codes {
    let mut got = Codes::new();
    for line in text.lines() {
        for (sev, head, tail) in [
            (Sev::Error, "[", "] Error:"),
            (Sev::Warning, "[", "] Warning:"),
            (Sev::Error, "error[", "]:"),
            (Sev::Warning, "warning[", "]:"),
        ] {
            if let Some(code) = line.strip_prefix(head).and_then(|r| {
                r.get(..5)
                    .filter(|_| r.get(5..).is_some_and(|t| t.starts_with(tail)))
            }) {
                got.insert((sev, code.to_string()));
            }
        }
    }
    got
}

/// (path below tests/ui, text) of every file.
type Files = Vec<(String, String)>;
/// A case, or the file whose header could not be read and why.
type Parsed = Result<Case, (String, String)>;

fn cases() -> (Files, Vec<Parsed>) {
    let all = files();
    let cases = all
        .iter()
        .map(|(rel, text)| parse_case(rel, text).map_err(|e| (rel.clone(), e)))
        .collect();
    (all, cases)
}

#[test]
fn ui() {
    let (all, cases) = cases();
    assert!(!all.is_empty(), "no .pelv files under {UI_DIR}");
    let mut failures = Vec::new();
    let mut ran = 0;
    let mut names = BTreeSet::new();
    for case in cases {
        let case = match case {
            Ok(c) => c,
            Err((rel, e)) => {
                failures.push(format!("{rel}: bad header: {e}"));
                continue;
            }
        };
        if case.outcome == Outcome::Helper {
            continue;
        }
        ran += 1;
        names.insert(format!("ui__{}.snap", case.snapshot_name()));
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match &case.run {
            Some(args) => run_binary(&case, args),
            None => run_library(&case, &all),
        }));
        match r {
            Ok(Ok(())) => {}
            Ok(Err(e)) => failures.push(format!("{}: {e}", case.rel)),
            Err(_) => failures.push(format!("{}: snapshot mismatch (see above)", case.rel)),
        }
    }
    // A snapshot whose case is gone is stale.
    if let Ok(rd) = std::fs::read_dir(SNAP_DIR) {
        for e in rd {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            if n.starts_with("ui__") && n.ends_with(".snap") && !names.contains(&n) {
                failures.push(format!("tests/snapshots/{n}: no UI case writes it"));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {ran} UI cases failed:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

#[test]
fn every_code_has_a_ui_test() {
    let (_, cases) = cases();
    let mut covered = BTreeSet::new();
    for case in cases.into_iter().flatten() {
        covered.extend(case.codes.into_iter().map(|c| c.1));
    }
    let known: BTreeSet<&str> = CODES.iter().map(|c| c.0).collect();
    let mut problems = Vec::new();
    for c in &covered {
        if !known.contains(c.as_str()) {
            problems.push(format!("{c} is expected by a UI test but is not in CODES"));
        }
    }
    for (code, what) in CODES {
        let allowed = UNTRIGGERABLE.iter().find(|u| u.0 == *code);
        match (covered.contains(*code), allowed) {
            (false, None) => problems.push(format!("{code} ({what}) has no UI test")),
            (true, Some(_)) => problems.push(format!(
                "{code} has a UI test now; remove it from UNTRIGGERABLE"
            )),
            _ => {}
        }
    }
    for (code, _) in UNTRIGGERABLE {
        if !known.contains(code) {
            problems.push(format!("UNTRIGGERABLE lists {code}, which is not in CODES"));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Every code written in the compiler's source is listed in `CODES` (and
/// so must have a UI test above).
#[test]
fn every_emitted_code_is_listed() {
    fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                rs_files(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    rs_files(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/src")),
        &mut files,
    );
    let known: BTreeSet<&str> = CODES.iter().map(|c| c.0).collect();
    let mut unlisted = BTreeSet::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let b = text.as_bytes();
        for (i, _) in text.match_indices('"') {
            let Some(code) = text.get(i + 1..i + 6) else {
                continue;
            };
            let well_formed = (code.starts_with('E') || code.starts_with('W'))
                && code[1..].bytes().all(|c| c.is_ascii_digit())
                && b.get(i + 6) == Some(&b'"');
            if well_formed && !known.contains(code) {
                unlisted.insert(format!("{code} in {}", f.display()));
            }
        }
    }
    assert!(
        unlisted.is_empty(),
        "codes emitted but not in CODES: {unlisted:?}"
    );
}

/// docs/language.md, the reference, lists every code.
#[test]
fn every_code_is_documented() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/language.md"))
        .expect("docs/language.md");
    let missing: Vec<&str> = CODES
        .iter()
        .map(|c| c.0)
        .filter(|c| !doc.contains(c))
        .collect();
    assert!(missing.is_empty(), "not in docs/language.md: {missing:?}");
}
