//! The `pelv` command line: exit codes (0 ok, 1 model error, 2 usage, 3
//! solver failure), the diagnostics each failure prints, `--set` values with
//! units, and `run --study` output.
//!
//! Numbers are checked against the closed form of
//! examples/analytic_rotated_beam.pelv (see its header): with weight w and
//! beam angle t, the muscle force is f = 15 w √(0.05 - 0.04 sin t) N and the
//! hinge's reaction along the beam's axes is
//! (w/100) (150 - 200 sin t, -200 cos t, 0) N. Tolerance 1e-6 N.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use serde_json::Value;
use std::path::Path;

const ROTATED: &str = "examples/analytic_rotated_beam.pelv";
const WORKED: &str = "examples/worked_beam.pelv";
const TOL_N: f64 = 1e-6;

mod common;
use common::bin::{root, run, Out, Scratch};

fn pelv(args: &[&str]) -> Out {
    run(args, None)
}

/// A scratch folder for one test of this file.
fn scratch(tag: &str) -> Scratch {
    Scratch::new("cli", tag)
}

/// (f, reaction along the beam's axes) at angle `t` (rad) and weight `w` (N).
fn closed_form(t: f64, w: f64) -> (f64, [f64; 3]) {
    let k = w / 100.0;
    (
        15.0 * w * (0.05 - 0.04 * t.sin()).sqrt(),
        [k * (150.0 - 200.0 * t.sin()), -k * 200.0 * t.cos(), 0.0],
    )
}

fn close(what: &str, got: f64, want: f64) {
    assert!(
        (got - want).abs() <= TOL_N,
        "{what}: got {got}, want {want} (tolerance {TOL_N})"
    );
}

fn solve_json(args: &[&str]) -> Value {
    let mut a = vec!["solve"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--format", "json"]);
    let o = pelv(&a);
    assert_eq!(o.code, 0, "pelv {a:?}:\n{}", o.stderr);
    serde_json::from_str(&o.stdout).unwrap()
}

fn check_rotated(v: &Value, t: f64, w: f64) {
    let (f, r) = closed_form(t, w);
    close("theta", v["params"]["theta"].as_f64().unwrap(), t);
    close("w", v["params"]["w"].as_f64().unwrap(), w);
    close("m1", v["forces"][0]["force_n"].as_f64().unwrap(), f);
    let j = &v["joints"][0];
    assert_eq!(j["axes"], "beam");
    for (k, c) in ["x_n", "y_n", "z_n"].iter().enumerate() {
        close(c, j[c].as_f64().unwrap(), r[k]);
    }
}

// ------------------------------------------------------------------ exit codes

#[test]
fn ok_is_0() {
    for args in [
        vec!["check", WORKED],
        vec!["compile", WORKED],
        vec!["compile", WORKED, "--emit", "json"],
        vec!["solve", WORKED],
        vec!["run", ROTATED, "--study", "flexion"],
    ] {
        let o = pelv(&args);
        assert_eq!(o.code, 0, "pelv {args:?}:\n{}", o.stderr);
        assert!(!o.stdout.is_empty() || args[0] == "check", "{args:?}");
    }
    // `check` reports what it found on stderr.
    let o = pelv(&["check", WORKED]);
    assert!(
        o.stderr
            .contains("ok: 2 muscles, 0 ligaments, 1 joints, 1 free bodies, 2 stages"),
        "{}",
        o.stderr
    );
}

#[test]
fn missing_file_is_usage_error_2() {
    for cmd in ["check", "compile", "solve"] {
        let o = pelv(&[cmd, "no/such/model.pelv"]);
        assert_eq!(o.code, 2, "pelv {cmd}: {}", o.stderr);
        assert!(
            o.stderr.contains("cannot read `no/such/model.pelv`"),
            "{}",
            o.stderr
        );
        assert!(o.stdout.is_empty());
    }
    let o = pelv(&["run", "no/such/model.pelv", "--study", "s"]);
    assert_eq!(o.code, 2);
}

#[test]
fn syntax_error_is_model_error_1() {
    let s = scratch("syntax");
    // Line 2 is missing the closing parenthesis of the vector.
    let f = s.file("broken.pelv", "link beam {\n  origin (0, 0 m\n}\n");
    for cmd in ["check", "compile", "solve"] {
        let o = pelv(&[cmd, &f, "--color", "never"]);
        assert_eq!(o.code, 1, "pelv {cmd}: {}", o.stderr);
        assert!(o.stderr.contains("[E0001] Error"), "{}", o.stderr);
        assert!(o.stderr.contains("broken.pelv:3:1"), "{}", o.stderr);
        assert!(o.stdout.is_empty(), "nothing on stdout: {}", o.stdout);
    }
    // --color never: no escape sequences.
    let o = pelv(&["check", &f, "--color", "never"]);
    assert!(!o.stderr.contains('\u{1b}'), "{:?}", o.stderr);
}

#[test]
fn usage_errors_of_the_arguments_are_2() {
    for args in [
        vec!["solve"],
        vec!["frobnicate", WORKED],
        vec!["compile", WORKED, "--emit", "lp"],
        vec!["solve", WORKED, "--format", "xml"],
        vec!["run", WORKED],
    ] {
        let o = pelv(&args);
        assert_eq!(o.code, 2, "pelv {args:?}: {}", o.stderr);
    }
    // --help and --version are not errors.
    assert_eq!(pelv(&["--help"]).code, 0);
    assert_eq!(pelv(&["--version"]).code, 0);
}

#[test]
fn unknown_set_name_is_2_with_e0401() {
    let o = pelv(&["solve", ROTATED, "--set", "thetta=30deg"]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("E0401"), "{}", o.stderr);
    assert!(
        o.stderr
            .contains("`--set thetta`: the model declares no param `thetta`"),
        "{}",
        o.stderr
    );
    assert!(o.stderr.contains("did you mean `theta`?"), "{}", o.stderr);
    assert!(o.stdout.is_empty());
    // The same for compile and run.
    for args in [
        vec!["compile", ROTATED, "--set", "nope=1"],
        vec!["run", ROTATED, "--study", "flexion", "--set", "nope=1"],
    ] {
        let o = pelv(&args);
        assert_eq!(o.code, 2, "{args:?}: {}", o.stderr);
        assert!(o.stderr.contains("E0401"), "{}", o.stderr);
    }
}

#[test]
fn unreadable_set_value_is_2_with_e0402() {
    for (set, says) in [
        ("theta=30N", "`theta` is"),
        ("theta", "needs the form NAME=VALUE"),
        ("theta=thirty", "cannot read"),
        ("w=5 furlongs", "cannot read"),
    ] {
        let o = pelv(&["solve", ROTATED, "--set", set]);
        assert_eq!(o.code, 2, "--set {set}: {}", o.stderr);
        assert!(o.stderr.contains("E0402"), "--set {set}: {}", o.stderr);
        assert!(o.stderr.contains(says), "--set {set}: {}", o.stderr);
    }
    // The help's example has the param's own dimension.
    for (set, help) in [
        (
            "w=3N*m",
            "give a value with a unit of a force, e.g. `w=100N`",
        ),
        (
            "theta=3N",
            "give a value with a unit of an angle, e.g. `theta=30deg`",
        ),
    ] {
        let o = pelv(&["solve", ROTATED, "--set", set]);
        assert_eq!(o.code, 2, "--set {set}: {}", o.stderr);
        assert!(o.stderr.contains(help), "--set {set}: {}", o.stderr);
    }
}

#[test]
fn unknown_stage_or_study_is_2_with_e0403() {
    let o = pelv(&["run", ROTATED, "--study", "flexon"]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("E0403"), "{}", o.stderr);
    assert!(o.stderr.contains("did you mean `flexion`?"), "{}", o.stderr);
    let o = pelv(&["compile", ROTATED, "--stage", "nothing_like_it"]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("E0403"), "{}", o.stderr);
}

/// The worked example with both muscles capped at 10 N: the most they can
/// hold about the hinge is 0.05 × 10 + 0.1 × 10 = 1.5 N*m of the 30 N*m the
/// load needs, so no stage can balance the beam's moment about z.
const INFEASIBLE: &str = r#"link beam { origin (0, 0, 0) m }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
muscle m2 { path ground (0.10, 0.2, 0) m -> beam (0.10, 0, 0) m  pcsa 100 mm2 }
load weight { on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }
bound [m1, m2] <= 10 N
stage endurance { minimize max(stress(muscles)) }
"#;

#[test]
fn infeasible_model_is_3_with_e0501_in_named_rows() {
    let s = scratch("infeasible");
    let f = s.file("capped.pelv", INFEASIBLE);
    // It is a valid model: check passes.
    let o = pelv(&["check", &f]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let o = pelv(&["solve", &f, "--color", "never"]);
    assert_eq!(o.code, 3, "{}", o.stderr);
    assert!(o.stdout.is_empty(), "no answer on stdout: {}", o.stdout);
    let e = &o.stderr;
    assert!(e.contains("[E0501] Error"), "{e}");
    assert!(
        e.contains("stage `endurance` is infeasible at this posture"),
        "{e}"
    );
    // The conflict in named rows, not in solver words.
    assert!(
        e.contains("link `beam`: moment about z cannot be balanced"),
        "{e}"
    );
    assert!(e.contains("bound m1.force <="), "{e}");
    assert!(e.contains("bound m2.force <="), "{e}");
    assert!(!e.to_lowercase().contains("primalinfeasible"), "{e}");
    // A stage that needs another's value: compile solves the first and fails
    // the same way.
    let two = format!(
        "{INFEASIBLE}stage synergy {{ minimize sum(stress(muscles)^2)  subject to max(stress(muscles)) <= 1.1 * endurance }}\n"
    );
    let f2 = s.file("capped2.pelv", &two);
    let o = pelv(&["compile", &f2, "--stage", "synergy"]);
    assert_eq!(o.code, 3, "{}", o.stderr);
    assert!(o.stderr.contains("E0501"), "{}", o.stderr);
}

/// Ten muscles of 2000 mm2 in scattered directions, all capped at 0 N,
/// against a 1 N load: nothing can hold the beam. The scales make the
/// infeasibility certificate weigh each `f >= 0` row (columns of 2000 N per
/// MPa) some 30 to 110 times more than the beam's rows (f0 = 1 N), so the
/// eight strongest rows are all tensions; the explanation must still name
/// the link (it once listed only the eight tensions).
const CROWDED: &str = r#"link beam { origin (0, 0, 0) m }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m0 { path ground (0.074, 0.145, 0.177) m -> beam (0.088, 0.048, 0.084) m  pcsa 2000 mm2 }
muscle m1 { path ground (-0.283, -0.021, 0.266) m -> beam (0.03, 0.08, -0.077) m  pcsa 2000 mm2 }
muscle m2 { path ground (-0.019, -0.152, 0.026) m -> beam (0.015, -0.097, -0.057) m  pcsa 2000 mm2 }
muscle m3 { path ground (-0.132, 0.25, 0.159) m -> beam (-0.068, 0.059, -0.072) m  pcsa 2000 mm2 }
muscle m4 { path ground (0.07, -0.224, -0.299) m -> beam (0.074, -0.058, -0.057) m  pcsa 2000 mm2 }
muscle m5 { path ground (0.289, 0.223, -0.126) m -> beam (0.092, 0.008, 0.036) m  pcsa 2000 mm2 }
muscle m6 { path ground (-0.177, 0.265, 0.114) m -> beam (0.093, 0.079, -0.04) m  pcsa 2000 mm2 }
muscle m7 { path ground (-0.083, -0.2, -0.213) m -> beam (-0.087, -0.04, 0.021) m  pcsa 2000 mm2 }
muscle m8 { path ground (-0.298, 0.107, -0.097) m -> beam (-0.038, 0.064, -0.004) m  pcsa 2000 mm2 }
muscle m9 { path ground (-0.111, -0.011, 0.123) m -> beam (-0.089, 0.095, -0.095) m  pcsa 2000 mm2 }
load weight { on beam at beam (0.3, 0, 0) m  force (0, -1, 0) N }
bound muscles <= 0 N
stage endurance { minimize max(stress(muscles)) }
"#;

#[test]
fn infeasible_explanation_names_the_link_among_many_muscles() {
    let s = scratch("crowded");
    let f = s.file("crowded.pelv", CROWDED);
    let o = pelv(&["solve", &f, "--color", "never"]);
    assert_eq!(o.code, 3, "{}", o.stderr);
    assert!(o.stderr.contains("[E0501] Error"), "{}", o.stderr);
    assert!(
        o.stderr.contains("Help: link `beam`: "),
        "the help starts with the link: {}",
        o.stderr
    );
    // Once as a label on the link, once in the help.
    assert_eq!(
        o.stderr
            .matches("link `beam`: moment about z cannot be balanced")
            .count(),
        2,
        "{}",
        o.stderr
    );
}

#[test]
fn a_study_with_an_infeasible_posture_is_3_and_keeps_the_rows() {
    // A study-local cap of 300 N on m1: at theta = 0 the muscle must pull
    // 335.41 N (infeasible), at 30 deg 259.81 N (feasible).
    let s = scratch("study3");
    let text = std::fs::read_to_string(root().join(ROTATED)).unwrap()
        + "study capped {\n  sweep theta in [0 deg, 30 deg]\n  bound m1 <= 300 N\n}\n";
    let f = s.file("capped_study.pelv", &text);
    let o = pelv(&["run", &f, "--study", "capped", "--color", "never"]);
    assert_eq!(o.code, 3, "{}", o.stderr);
    assert!(o.stderr.contains("E0501"), "{}", o.stderr);
    let lines: Vec<&str> = o.stdout.lines().collect();
    assert_eq!(lines.len(), 3, "header and two rows:\n{}", o.stdout);
    let status = |l: &str| l.rsplit(',').next().unwrap().to_string();
    assert!(status(lines[1]).starts_with("E0501"), "{}", lines[1]);
    assert_eq!(status(lines[2]), "solved");
    let (f30, _) = closed_form(30f64.to_radians(), 100.0);
    let cells: Vec<&str> = lines[2].split(',').collect();
    close("m1 at 30 deg", cells[2].parse().unwrap(), f30);
}

// ------------------------------------------------------------------ --set values

#[test]
fn set_takes_values_with_units() {
    let t = 30f64.to_radians();
    for set in [
        "theta=30deg",
        "theta=30 deg",
        " theta = 30deg ",
        "theta=0.5235987755982988rad",
        "theta=5.235987755982988e-1rad",
    ] {
        let v = solve_json(&[ROTATED, "--set", set]);
        check_rotated(&v, t, 100.0);
    }
    // Negative angles, a force in kN, and two --set at once.
    let v = solve_json(&[ROTATED, "--set", "theta=-20deg", "--set", "w=0.2kN"]);
    check_rotated(&v, (-20f64).to_radians(), 200.0);
    // The last --set of a name wins.
    let v = solve_json(&[ROTATED, "--set", "theta=10deg", "--set", "theta=45deg"]);
    check_rotated(&v, 45f64.to_radians(), 100.0);
    // Without --set, the defaults (theta = 0, w = 100 N).
    let v = solve_json(&[ROTATED]);
    check_rotated(&v, 0.0, 100.0);
}

#[test]
fn set_reaches_compile() {
    // The lowered Mz coefficient of the muscle column is its moment arm
    // about z per MPa: h a cos t / L × pcsa / (f0 l0), with pcsa = 100 mm2,
    // f0 = 100 N and l0 = 0.1 m (the model's load and size); at t = 30 deg
    // that is 0.1 m × 100 N / (100 N × 0.1 m) = 1 exactly (the moment arm
    // is 0.1 m there), and at t = 0 it is 10 × 0.02 / √0.05 = 0.894427
    // (moment arm 0.0894427 m).
    let mz = |set: &str| -> f64 {
        let o = pelv(&["compile", ROTATED, "--emit", "json", "--set", set]);
        assert_eq!(o.code, 0, "{}", o.stderr);
        let v: Value = serde_json::from_str(&o.stdout).unwrap();
        let p = &v[0];
        let rows: Vec<&str> = p["rows"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_str().unwrap())
            .collect();
        let r = rows.iter().position(|r| *r == "beam.Mz").unwrap();
        let a = &p["A"];
        let (lo, hi) = (
            a["colptr"][0].as_u64().unwrap() as usize,
            a["colptr"][1].as_u64().unwrap() as usize,
        );
        (lo..hi)
            .find(|&k| a["rowval"][k].as_u64().unwrap() as usize == r)
            .map(|k| a["nzval"][k].as_f64().unwrap())
            .unwrap()
    };
    assert!((mz("theta=30deg") - 1.0).abs() < 1e-12);
    assert!((mz("theta=0deg") - 10.0 * 0.02 / 0.05f64.sqrt()).abs() < 1e-12);
}

// ------------------------------------------------------------------ run --study

#[test]
fn run_study_csv_header_and_rows() {
    let o = pelv(&["run", ROTATED, "--study", "flexion"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let lines: Vec<&str> = o.stdout.lines().collect();
    assert_eq!(
        lines[0],
        "theta,endurance.objective_mpa,m1.force_n,m1.stress_mpa,\
         hinge_beam.x_n,hinge_beam.y_n,hinge_beam.z_n,\
         hinge_beam.net_mx_nm,hinge_beam.net_my_nm,hinge_beam.net_mz_nm,\
         equilibrium_residual_n,status"
    );
    // 0 to 60 deg in steps of 15: five postures.
    assert_eq!(lines.len(), 1 + 5, "{}", o.stdout);
    for (i, line) in lines[1..].iter().enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), 12, "{line}");
        let t = (15.0 * i as f64).to_radians();
        let v = |k: usize| -> f64 { cells[k].parse().unwrap() };
        let (f, r) = closed_form(t, 100.0);
        close("theta", v(0), t);
        close("objective (MPa)", v(1), f / 100.0);
        close("m1", v(2), f);
        close("m1 stress", v(3), f / 100.0);
        close("x", v(4), r[0]);
        close("y", v(5), r[1]);
        close("z", v(6), r[2]);
        // The net moment is the load's, w b cos t, about z.
        close("net mx", v(7), 0.0);
        close("net my", v(8), 0.0);
        close("net mz", v(9), 100.0 * 0.3 * t.cos());
        assert!(v(10) < 1e-6, "residual {}", v(10));
        assert_eq!(cells[11], "solved");
    }
}

#[test]
fn run_study_with_set_to_a_file_and_as_json() {
    let s = scratch("out");
    let out = s.path("half.csv");
    let o = pelv(&[
        "run",
        ROTATED,
        "--study",
        "half",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.is_empty(), "-o writes the file, not stdout");
    let text = std::fs::read_to_string(Path::new(&out)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // The swept param heads the columns, then the params the study only
    // `set`s, in the order of their `set` lines (as the JSON has them).
    assert!(
        lines[0].starts_with("phi,theta,w,endurance.objective_mpa,"),
        "{}",
        lines[0]
    );
    assert_eq!(lines.len(), 1 + 3);
    for (line, deg) in lines[1..].iter().zip([0.0f64, 40.0, 80.0]) {
        let cells: Vec<&str> = line.split(',').collect();
        let (f, _) = closed_form(deg.to_radians() / 2.0, 200.0);
        close("phi", cells[0].parse().unwrap(), deg.to_radians());
        close("theta", cells[1].parse().unwrap(), deg.to_radians() / 2.0);
        close("w", cells[2].parse().unwrap(), 200.0);
        close("m1", cells[4].parse().unwrap(), f);
    }

    let o = pelv(&["run", ROTATED, "--study", "half", "--format", "json"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let v: Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(v["study"], "half");
    assert_eq!(v["model"], "analytic_rotated_beam");
    let postures = v["postures"].as_array().unwrap();
    assert_eq!(postures.len(), 3);
    for (p, deg) in postures.iter().zip([0.0f64, 40.0, 80.0]) {
        check_rotated(p, deg.to_radians() / 2.0, 200.0);
    }
}

#[test]
fn run_study_as_a_table() {
    // `--format table` is an aligned table (it once printed the CSV): the
    // CSV's columns, blank-separated, numbers to six significant digits.
    let o = pelv(&["run", ROTATED, "--study", "half", "--format", "table"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let lines: Vec<&str> = o.stdout.lines().collect();
    assert_eq!(lines.len(), 1 + 3, "{}", o.stdout);
    assert!(!o.stdout.contains(','), "a table, not CSV: {}", o.stdout);
    let head: Vec<&str> = lines[0].split_whitespace().collect();
    assert_eq!(&head[..4], ["phi", "theta", "w", "endurance.objective_mpa"]);
    assert_eq!(head.last(), Some(&"status"));
    for (line, deg) in lines[1..].iter().zip([0.0f64, 40.0, 80.0]) {
        let cells: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(cells.len(), head.len(), "{line}");
        let (f, _) = closed_form(deg.to_radians() / 2.0, 200.0);
        // Six significant digits: within 1e-5 relative.
        let m1: f64 = cells[4].parse().unwrap();
        assert!((m1 - f).abs() <= 1e-5 * f.abs(), "m1 {m1} vs {f}");
        assert_eq!(cells.last(), Some(&"solved"));
    }
}

#[test]
fn run_study_takes_set_for_params_it_does_not_sweep() {
    // `--set w=50N` applies to every posture of `flexion` (which sweeps only
    // theta): all forces halve.
    let o = pelv(&["run", ROTATED, "--study", "flexion", "--set", "w=50N"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let lines: Vec<&str> = o.stdout.lines().collect();
    assert_eq!(lines.len(), 6);
    for (i, line) in lines[1..].iter().enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let (f, _) = closed_form((15.0 * i as f64).to_radians(), 50.0);
        close("m1", cells[2].parse().unwrap(), f);
    }
}

#[test]
fn solve_csv_and_table() {
    let o = pelv(&["solve", WORKED, "--format", "csv"]);
    assert_eq!(o.code, 0);
    let lines: Vec<&str> = o.stdout.lines().collect();
    assert_eq!(
        lines[0],
        "name,kind,force_n,stress_mpa,x_n,y_n,z_n,mx_nm,my_nm,mz_nm,net_mx_nm,net_my_nm,net_mz_nm"
    );
    assert_eq!(lines.len(), 1 + 2 + 1, "two muscles and one joint");
    let m2: Vec<&str> = lines[2].split(',').collect();
    assert_eq!(&m2[..2], &["m2", "muscle"]);
    close("m2", m2[2].parse().unwrap(), 220.0);
    let hinge: Vec<&str> = lines[3].split(',').collect();
    assert_eq!(&hinge[..2], &["hinge", "joint"]);
    close("hinge y", hinge[5].parse().unwrap(), -280.0);

    let o = pelv(&["solve", WORKED]);
    assert_eq!(o.code, 0);
    assert!(o.stdout.contains("model worked_beam"), "{}", o.stdout);
    assert!(
        o.stdout.contains("objective          7.4 MPa2"),
        "{}",
        o.stdout
    );
}

#[test]
fn fmt_formats_checks_and_refuses_syntax_errors() {
    let s = scratch("fmt");
    // A file that parses but is not in the canonical layout.
    let messy = s.file("messy.pelv", "link beam{origin(0,0,0)m}\n");
    let r = pelv(&["fmt", "--check", &messy]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("not formatted"), "{}", r.stderr);
    let r = pelv(&["fmt", &messy]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(
        std::fs::read_to_string(&messy).unwrap(),
        "link beam {\n  origin (0, 0, 0) m\n}\n"
    );
    assert_eq!(pelv(&["fmt", "--check", &messy]).code, 0);
    // A syntax error: E0001 at its place, exit 1, the file left alone.
    let broken_text = "link a {\n  origin (0, 0, 0) m\n";
    let broken = s.file("broken.pelv", broken_text);
    let r = pelv(&["--color", "never", "fmt", &broken]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("[E0001]"), "{}", r.stderr);
    assert!(r.stderr.contains("broken.pelv:2:22"), "{}", r.stderr);
    assert_eq!(std::fs::read_to_string(&broken).unwrap(), broken_text);
}

/// `pelv solve`'s table says which stages' answers passed the certificate
/// of optimality: the worked beam's LP and QP (polished) and the elbow's
/// sum of cubes (a power cone, Clarabel's answer checked as it is; a
/// wrong answer failing it is tests/fast_solver.rs's).
#[test]
fn the_solve_table_says_certified() {
    let o = pelv(&["solve", WORKED]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let stages: Vec<&str> = o
        .stdout
        .lines()
        .filter(|l| l.starts_with("stage "))
        .collect();
    assert_eq!(stages.len(), 2, "{}", o.stdout);
    assert!(
        stages
            .iter()
            .all(|l| l.contains(" iterations, certified, ")),
        "{stages:?}"
    );
    let o = pelv(&["solve", "examples/elbow.pelv"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let stage = o.stdout.lines().find(|l| l.starts_with("stage ")).unwrap();
    assert!(
        stage.contains("Conic") && stage.contains(" iterations, certified, "),
        "{stage}"
    );
}

/// `pelv run --format json` says per posture and stage whether the answer
/// was certified, and the study's summary counts agree with those flags:
/// `answers_certified` the postures whose every stage is certified,
/// `certified` those answered on the fast path alone (no Clarabel
/// iteration in any stage).
#[test]
fn a_study_says_which_answers_are_certified() {
    let o = pelv(&[
        "run",
        "examples/pelvis_asymmetric_load.pelv",
        "--study",
        "asymmetric_load",
        "--format",
        "json",
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let v: Value = serde_json::from_str(&o.stdout).unwrap();
    let postures = v["postures"].as_array().expect("a list of postures");
    assert_eq!(postures.len(), 28);
    let stages = |p: &Value| p["stages"].as_array().cloned().unwrap_or_default();
    let all_certified = postures
        .iter()
        .filter(|p| {
            let s = stages(p);
            s.len() == 2 && s.iter().all(|st| st["certified"] == true)
        })
        .count();
    let fast_only = postures
        .iter()
        .filter(|p| {
            let s = stages(p);
            s.len() == 2 && s.iter().all(|st| st["iterations"] == 0)
        })
        .count();
    let solver = &v["solver"];
    assert_eq!(solver["postures"], 28);
    assert_eq!(solver["answers_certified"], all_certified);
    assert_eq!(solver["certified"], fast_only);
    // Every answer is certified; the chunk's first posture is Clarabel's,
    // polished, so at most 27 come from the fast path alone.
    assert_eq!(all_certified, 28, "{solver}");
    assert!(fast_only <= 27 && fast_only > 0, "{solver}");
}
