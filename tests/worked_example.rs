//! The worked example of the language design (LANGUAGE.md, "Worked example
//! (must hold)"), every number to 1e-6, through the library and through the
//! `pelv` binary's JSON contract.
//!
//! Hand calculation (from the design): the beam is hinged at the origin, the
//! muscles pull straight up at x = 0.05 m and x = 0.10 m and the 100 N load
//! acts at x = 0.3 m, so the moment balance about z is
//! 0.05 f1 + 0.1 f2 = 30 N*m.
//! - endurance: with both stresses at most s, 0.05 (100 s) + 0.1 (100 s) = 30
//!   gives s = 2 MPa, f1 = f2 = 200 N;
//! - synergy: without the cap it would be f = (120, 240) N, m2 at 2.4 MPa
//!   above 1.1 × 2 = 2.2 MPa, so m2 = 2.2 MPa (220 N),
//!   m1 = (30 - 22) / 0.05 = 160 N (1.6 MPa), objective 1.6² + 2.2² = 7.4 MPa²;
//! - the hinge carries 100 - 160 - 220 = -280 N along y on the beam, nothing
//!   along x or z.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

mod common;

use common::{compile_clean, solve};
use pelv::check::Compiled;
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::Command;

/// The design's text, verbatim.
const WORKED: &str = r#"link beam { origin (0, 0, 0) m }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
muscle m2 { path ground (0.10, 0.2, 0) m -> beam (0.10, 0, 0) m  pcsa 100 mm2 }
load weight { on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }
stage endurance { minimize max(stress(muscles)) }
stage synergy {
  minimize sum(stress(muscles)^2)
  subject to max(stress(muscles)) <= 1.1 * endurance
}
"#;

/// Every number of the worked example is checked to this absolute tolerance
/// (N, MPa, MPa²).
const TOL: f64 = 1e-6;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn close(what: &str, got: f64, want: f64) {
    common::close(what, got, want, TOL);
}

/// Each stage lowered, as `compile --emit text` prints it; the synergy
/// stage with the endurance value set to 2 MPa.
fn lowered_text(c: &Compiled) -> String {
    let lay = c.layout.as_ref().expect("a layout");
    let mut diags = Vec::new();
    let env = pelv::eval::env_for(&c.model, &[], &mut diags);
    let mut nums = pelv::lower::numbers(&c.model, lay, env, &mut diags);
    nums.env.stages.iter_mut().for_each(|v| *v = 2e6);
    let mut out = String::new();
    for s in c.model.stages.ids() {
        let p = pelv::lower::lower_stage(&c.model, lay, &nums, s, &[], &mut diags);
        out.push_str(&pelv::report::problem_text(&c.model, lay, &p));
    }
    assert!(diags.is_empty(), "{diags:?}");
    out
}

#[test]
fn example_file_is_the_design_text() {
    // examples/worked_beam.pelv is the design's text with a comment header,
    // laid out by `pelv fmt`: it compiles to the same problems, row for row
    // and number for number.
    let file = std::fs::read_to_string(root().join("examples/worked_beam.pelv")).unwrap();
    let from_file = lowered_text(&compile_clean("worked_beam", &file));
    let from_design = lowered_text(&compile_clean("worked_beam", WORKED));
    assert_eq!(from_file, from_design);
    assert!(
        from_design.contains("stage endurance (LP)"),
        "{from_design}"
    );
    assert!(from_design.contains("stage synergy (QP)"), "{from_design}");
}

#[test]
fn both_stages_through_the_library() {
    let c = compile_clean("worked_beam", WORKED);
    let sol = solve(&c);
    assert_eq!(sol.stages.len(), 2);
    let (e, s) = (&sol.stages[0], &sol.stages[1]);
    assert_eq!(e.name, "endurance");
    assert_eq!(e.status, "solved");
    assert_eq!(e.unit, "MPa");
    close("endurance objective (MPa)", e.objective, 2.0);
    assert_eq!(s.name, "synergy");
    assert_eq!(s.status, "solved");
    assert_eq!(s.unit, "MPa2");
    close("synergy objective (MPa²)", s.objective, 7.4);

    // The answer is the last stage's solution.
    close("m1 force (N)", sol.forces[0], 160.0);
    close("m2 force (N)", sol.forces[1], 220.0);
    close("m1 stress (MPa)", sol.stresses[0].unwrap(), 1.6);
    close("m2 stress (MPa)", sol.stresses[1].unwrap(), 2.2);
    let h = sol.joints[0];
    close("hinge x (N)", h[0], 0.0);
    close("hinge y (N)", h[1], -280.0);
    close("hinge z (N)", h[2], 0.0);
    assert!(sol.residual < 1e-6, "residual {}", sol.residual);
    assert!(sol.warnings.is_empty(), "{:?}", sol.warnings);
}

#[test]
fn endurance_alone_puts_both_muscles_at_200_n() {
    // Stage 1 on its own: the forces it leaves are its own optimum.
    let one_stage = WORKED
        .split("stage synergy")
        .next()
        .expect("the text before the second stage");
    let c = compile_clean("worked_beam_endurance", one_stage);
    assert_eq!(c.model.stages.len(), 1);
    let sol = solve(&c);
    close("endurance objective (MPa)", sol.stages[0].objective, 2.0);
    close("m1 force (N)", sol.forces[0], 200.0);
    close("m2 force (N)", sol.forces[1], 200.0);
    close("m1 stress (MPa)", sol.stresses[0].unwrap(), 2.0);
    close("m2 stress (MPa)", sol.stresses[1].unwrap(), 2.0);
    // 100 - 200 - 200 = -300 N on the beam.
    close("hinge y (N)", sol.joints[0][1], -300.0);
    assert!(sol.residual < 1e-6, "residual {}", sol.residual);
}

fn pelv(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_pelv"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("the pelv binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn keys(v: &Value) -> BTreeSet<&str> {
    v.as_object()
        .expect("an object")
        .keys()
        .map(String::as_str)
        .collect()
}

fn set(names: &[&'static str]) -> BTreeSet<&'static str> {
    names.iter().copied().collect()
}

fn num(v: &Value, field: &str) -> f64 {
    v[field]
        .as_f64()
        .unwrap_or_else(|| panic!("`{field}` should be a number in {v}"))
}

#[test]
fn solve_json_follows_the_cli_contract() {
    let (code, stdout, stderr) = pelv(&["solve", "examples/worked_beam.pelv", "--format", "json"]);
    assert_eq!(code, 0, "exit code; stderr:\n{stderr}");
    assert_eq!(stderr, "", "a clean model solves without diagnostics");
    let v: Value = serde_json::from_str(&stdout).expect("one JSON object");

    // The design's fields: model, params, stages, forces, joints,
    // equilibrium_residual_n — and no others at the top level.
    assert_eq!(
        keys(&v),
        set(&[
            "model",
            "params",
            "stages",
            "forces",
            "joints",
            "equilibrium_residual_n"
        ])
    );
    assert_eq!(v["model"], "worked_beam");
    assert_eq!(v["params"], serde_json::json!({}));

    // stages: name, kind LP|QP, status, objective, iterations, solve_time_s;
    // pelv adds `objective_unit` (the design says synergy reports 7.4 in MPa²),
    // `certified` (the answer passed the fast path's certificate) and
    // `binding` (the constraints that decide the stage, issue 8).
    let stages = v["stages"].as_array().expect("stages is a list");
    assert_eq!(stages.len(), 2);
    for s in stages {
        assert_eq!(
            keys(s),
            set(&[
                "name",
                "kind",
                "status",
                "objective",
                "objective_unit",
                "iterations",
                "solve_time_s",
                "certified",
                "binding"
            ])
        );
        assert_eq!(s["status"], "solved");
        // A posture solved alone is polished: its answer is certified.
        assert_eq!(s["certified"], true);
        assert!(s["iterations"].as_u64().expect("an integer") > 0);
        let t = num(s, "solve_time_s");
        assert!((0.0..10.0).contains(&t), "solve time {t} s");
    }
    assert_eq!(stages[0]["name"], "endurance");
    assert_eq!(stages[0]["kind"], "LP");
    // Synergy is decided by m2 at the stage bound 1.1 x 2 MPa: relaxing it
    // by 1 MPa lowers the sum of squares by 2 MPa² (d/dv of (6-2v)² + v² at
    // v = 2.2).
    let b = &stages[1]["binding"][0];
    let name = b["constraint"].as_str().expect("a name");
    assert!(name.starts_with("stage m2.stress <= 2.2"), "{name}");
    assert!((num(b, "multiplier") + 2.0).abs() < 1e-5, "{b}");
    assert_eq!(b["unit"], "MPa2/MPa");
    assert_eq!(stages[0]["objective_unit"], "MPa");
    close("endurance objective", num(&stages[0], "objective"), 2.0);
    assert_eq!(stages[1]["name"], "synergy");
    assert_eq!(stages[1]["kind"], "QP");
    assert_eq!(stages[1]["objective_unit"], "MPa2");
    close("synergy objective", num(&stages[1], "objective"), 7.4);

    // forces: name, kind, force_n, stress_mpa (or null).
    let forces = v["forces"].as_array().expect("forces is a list");
    assert_eq!(forces.len(), 2);
    for (f, (name, force, stress)) in forces.iter().zip([("m1", 160.0, 1.6), ("m2", 220.0, 2.2)]) {
        assert_eq!(keys(f), set(&["name", "kind", "force_n", "stress_mpa"]));
        assert_eq!(f["name"], name);
        assert_eq!(f["kind"], "muscle");
        close(&format!("{name} force_n"), num(f, "force_n"), force);
        close(&format!("{name} stress_mpa"), num(f, "stress_mpa"), stress);
    }

    // joints: name, x_n, y_n, z_n, axes, and the net moment about the
    // hinge that the muscles and the joint exert on the beam: it balances
    // the load's (0.3, 0, 0) m x (0, -100, 0) N = -30 N*m about z.
    let joints = v["joints"].as_array().expect("joints is a list");
    assert_eq!(joints.len(), 1);
    let h = &joints[0];
    assert_eq!(
        keys(h),
        set(&[
            "name",
            "x_n",
            "y_n",
            "z_n",
            "axes",
            "net_mx_nm",
            "net_my_nm",
            "net_mz_nm"
        ])
    );
    close("hinge net_mx_nm", num(h, "net_mx_nm"), 0.0);
    close("hinge net_my_nm", num(h, "net_my_nm"), 0.0);
    close("hinge net_mz_nm", num(h, "net_mz_nm"), 30.0);
    assert_eq!(h["name"], "hinge");
    assert_eq!(h["axes"], "ground");
    close("hinge x_n", num(h, "x_n"), 0.0);
    close("hinge y_n", num(h, "y_n"), -280.0);
    close("hinge z_n", num(h, "z_n"), 0.0);

    let r = num(&v, "equilibrium_residual_n");
    assert!((0.0..1e-6).contains(&r), "residual {r}");
}

#[test]
fn stress_mpa_is_null_without_pcsa() {
    // A ligament without pcsa has no stress: the contract says null.
    let text = format!(
        "{WORKED}ligament lig {{ path ground (0.2, 0.2, 0) m -> beam (0.2, 0, 0) m }}\nbound lig <= 10 N\n"
    );
    let dir = std::env::temp_dir().join(format!("pelv-worked-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("worked_ligament.pelv");
    std::fs::write(&file, text).unwrap();
    let (code, stdout, stderr) = pelv(&["solve", file.to_str().unwrap(), "--format", "json"]);
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    let lig = &v["forces"][2];
    assert_eq!(lig["name"], "lig");
    assert_eq!(lig["kind"], "ligament");
    assert!(lig["stress_mpa"].is_null(), "{lig}");
    // The ligament costs nothing and is capped at 10 N, so both stages use
    // all of it: it balances 0.2 × 10 = 2 N*m, leaving 0.05 f1 + 0.1 f2 = 28.
    // Endurance: s = 28 / 15 MPa; the cap is 1.1 s = 2.05333 MPa; synergy
    // would put m2 at 2.24 MPa, so m2 = 205.333 N and
    // m1 = (28 - 20.5333) / 0.05 = 149.333 N.
    close("lig force_n", num(lig, "force_n"), 10.0);
    close("endurance", num(&v["stages"][0], "objective"), 28.0 / 15.0);
    close(
        "m1 force_n",
        num(&v["forces"][0], "force_n"),
        149.0 + 1.0 / 3.0,
    );
    close(
        "m2 force_n",
        num(&v["forces"][1], "force_n"),
        205.0 + 1.0 / 3.0,
    );
    let r = num(&v, "equilibrium_residual_n");
    assert!(r < 1e-6, "residual {r}");
}

#[test]
fn exit_codes_of_the_worked_example() {
    // ok
    assert_eq!(pelv(&["check", "examples/worked_beam.pelv"]).0, 0);
    assert_eq!(
        pelv(&["solve", "examples/worked_beam.pelv", "--format", "table"]).0,
        0
    );
    assert_eq!(
        pelv(&["solve", "examples/worked_beam.pelv", "--format", "csv"]).0,
        0
    );
    // usage: an unknown stage for --stage, an unknown format
    let (code, _, stderr) = pelv(&[
        "compile",
        "examples/worked_beam.pelv",
        "--stage",
        "synergie",
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("E0403"), "{stderr}");
    assert!(stderr.contains("did you mean `synergy`?"), "{stderr}");
    assert_eq!(
        pelv(&["solve", "examples/worked_beam.pelv", "--format", "xml"]).0,
        2
    );
}

/// A light load gives a small but real objective: the beam with 0.006 N
/// instead of 100 N scales every stress by 6e-5, so the synergy stage's
/// 7.4 MPa² becomes 7.4 · 3.6e-9 = 2.664e-8 MPa². The table printed it as
/// 0 (the force format reads anything below 1e-7 as the solver's zero).
#[test]
fn solve_table_shows_a_small_objective() {
    let text = std::fs::read_to_string(root().join("examples/worked_beam.pelv"))
        .unwrap()
        .replace("force (0, -100, 0) N", "force (0, -0.006, 0) N");
    let dir = std::env::temp_dir().join(format!("pelv-small-objective-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("light_beam.pelv");
    std::fs::write(&file, text).unwrap();
    let (code, stdout, stderr) = pelv(&["solve", file.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let line = stdout
        .lines()
        .find(|l| l.starts_with("stage synergy"))
        .unwrap_or_else(|| panic!("no synergy line in\n{stdout}"));
    let shown: f64 = line
        .split_whitespace()
        .skip_while(|w| *w != "objective")
        .nth(1)
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no objective number in `{line}`"));
    assert!(
        (shown - 2.664e-8).abs() < 1e-6 * 2.664e-8 + 1e-13,
        "synergy objective shown as {shown} in `{line}`"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
