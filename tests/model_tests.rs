//! `test` items, `pelv test` and `pelv diff` end to end: expectations
//! checked by the library, the command's lines, summary, exit codes and
//! report formats, snapshots that fail by name until accepted, and a diff
//! of a model against a copy with one muscle moved.

#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use std::path::{Path, PathBuf};
use std::process::Command;

const BEAM: &str = include_str!("../examples/worked_beam.pelv");

fn dir(tag: &str) -> PathBuf {
    // Under target/tmp, emptied by the next run (not left in /tmp).
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("pelv-modeltest-{tag}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn pelv(cwd: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_pelv"))
        .current_dir(cwd)
        .args(["--color", "never"])
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const TESTS: &str = r#"import "beam.pelv"
test numbers {
  expect endurance == 2 MPa within 1e-6 MPa
  expect m2.force == 220 N within 1e-4 N
}
test too_strong {
  expect m1.force <= 150 N
}
"#;

#[test]
fn the_library_checks_each_expectation_with_the_value_found() {
    let mut l = pelv::resolve::MemLoader::default();
    l.files.insert("beam.pelv".into(), BEAM.into());
    l.files.insert("t.pelv".into(), TESTS.into());
    let c = pelv::compile("t.pelv", &mut l);
    assert!(!c.has_errors(), "{:?}", c.diags);
    let res = pelv::modeltest::run_tests(&c.model, c.layout.as_ref().unwrap(), None);
    assert_eq!(res.len(), 2);
    assert!(res[0].passed(), "{:?}", res[0].failures);
    assert!(!res[1].passed());
    // synergy: m1 at 160 N (worked example), above the 150 N expected
    assert_eq!(res[1].failures[0].found, "found 160 N > 150 N");
    let d = res[1].diagnostics();
    assert_eq!(d[0].code, "E0603");
}

#[test]
fn pelv_test_prints_lines_a_summary_and_exits_1_on_failure() {
    let d = dir("lines");
    std::fs::write(d.join("beam.pelv"), BEAM).unwrap();
    std::fs::write(d.join("t.pelv"), TESTS).unwrap();
    let (code, out, err) = pelv(&d, &["test", "."]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(out.contains("test numbers (t.pelv:2) ... ok"), "{out}");
    assert!(
        out.contains("test too_strong (t.pelv:6) ... FAILED"),
        "{out}"
    );
    assert!(out.contains("expect m1.force <= 150 N (t.pelv:7): found 160 N > 150 N"));
    assert!(out.ends_with("1 passed, 1 failed\n"), "{out}");
    assert!(
        err.contains("[E0603] Error: test `too_strong` failed"),
        "{err}"
    );
    // beam.pelv has no test of its own: it is not run alone.
    assert!(!out.contains("beam.pelv"));

    let (_, json, _) = pelv(&d, &["test", "--format", "json", "t.pelv"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["passed"], 1);
    assert_eq!(v["failed"], 1);
    assert_eq!(v["tests"][1]["ok"], false);

    let (_, xml, _) = pelv(&d, &["test", "--format", "junit", "t.pelv"]);
    assert!(xml.starts_with("<?xml"), "{xml}");
    assert!(xml.contains(r#"<testsuites name="pelv" tests="2" failures="1">"#));
    assert!(xml.contains(r#"<testcase name="test too_strong" classname="t.pelv" file="t.pelv:6">"#));
    assert!(xml.contains("<failure message=\"expect m1.force &lt;= 150 N"));

    let (code, _, err) = pelv(&d, &["test", "missing_dir"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn a_changed_coefficient_fails_as_a_named_diff_until_accepted() {
    let d = dir("snap");
    std::fs::write(d.join("beam.pelv"), BEAM).unwrap();
    std::fs::write(
        d.join("t.pelv"),
        "import \"beam.pelv\"\ntest t {\n  expect endurance <= 2 MPa\n}\n",
    )
    .unwrap();
    let (code, out, _) = pelv(&d, &["test", "--snapshots", "t.pelv"]);
    assert_eq!(code, 1, "a missing snapshot fails: {out}");
    assert!(out.contains("run with --accept"), "{out}");
    let (code, out, _) = pelv(&d, &["test", "--accept", "t.pelv"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("... written"), "{out}");
    let snap = d.join("__snapshots__/t.pelv.endurance.snap");
    let text = std::fs::read_to_string(&snap).unwrap();
    assert!(
        text.contains("row `beam.Mz`, column `m1` = 0.5\n"),
        "{text}"
    );
    let (code, out, _) = pelv(&d, &["test", "--snapshots", "t.pelv"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.ends_with("3 passed, 0 failed\n"), "{out}");

    // m1's pcsa 100 -> 120 mm2: its scaled column grows by 1.2, and the
    // endurance optimum drops to 2 * 100 / 110 MPa.
    let moved = BEAM.replacen("pcsa 100 mm2", "pcsa 120 mm2", 1);
    std::fs::write(d.join("beam.pelv"), moved).unwrap();
    let (code, out, _) = pelv(&d, &["test", "--snapshots", "t.pelv"]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("snapshot endurance"), "{out}");
    assert!(
        out.contains("    row `beam.Fy`, column `m1`: 1 -> 1.2\n"),
        "{out}"
    );
    assert!(
        out.contains("    row `beam.Mz`, column `m1`: 0.5 -> 0.6\n"),
        "{out}"
    );
    assert!(!out.contains("column `m2`:"), "m2 did not change: {out}");
    let (code, _, _) = pelv(&d, &["test", "--accept", "t.pelv"]);
    assert_eq!(code, 0);
    let (code, out, _) = pelv(&d, &["test", "--snapshots", "t.pelv"]);
    assert_eq!(code, 0, "{out}");
}

#[test]
fn pelv_diff_names_the_moved_muscle_its_rows_and_the_forces_that_changed() {
    let d = dir("diff");
    std::fs::write(d.join("old.pelv"), BEAM).unwrap();
    // m1's insertion moves from 0.05 m to 0.08 m along the beam.
    let moved = BEAM.replacen("beam (0.05, 0, 0) m", "beam (0.08, 0, 0) m", 1);
    assert_ne!(moved, BEAM);
    std::fs::write(d.join("new.pelv"), &moved).unwrap();
    let (code, out, err) = pelv(&d, &["diff", "old.pelv", "new.pelv"]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        out.contains("muscle `m1` path: ground (50, 200, 0) mm; beam (50, 0, 0) mm -> ground (50, 200, 0) mm; beam (80, 0, 0) mm"),
        "{out}"
    );
    assert!(!out.contains("muscle `m2`"), "{out}");
    // the line of action tilts: (-0.03, 0.2) m from the insertion, so the
    // moment arm about the hinge is 0.08 m * 0.988936 (l0 = 0.1 m)
    assert!(
        out.contains("row `beam.Fx`, column `m1`: 0 -> -0.14834"),
        "{out}"
    );
    assert!(
        out.contains("row `beam.Mz`, column `m1`: 0.5 -> 0.791149"),
        "{out}"
    );
    assert!(!out.contains("column `m2`:"), "{out}");
    let sol = out.split("solution:\n").nth(1).unwrap();
    // the forces that changed most come first; the changes are the exact
    // optima's (184.2392703 and 146.3197421 N, as Clarabel finds them at a
    // gap of 1e-12, where its default 1e-8 gives 184.2391033 and 146.3199532)
    let lines: Vec<&str> = sol.lines().collect();
    assert_eq!(
        lines,
        [
            "  force `m2`: 220 -> 184.239 N (-35.7607), stress 2.2 -> 1.84239 MPa",
            "  force `m1`: 160 -> 146.32 N (-13.6803), stress 1.6 -> 1.4632 MPa",
        ],
        "{sol}"
    );
    let (code, out, _) = pelv(&d, &["diff", "old.pelv", "old.pelv"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("(no change)"));
}

#[test]
fn a_model_error_is_exit_1_with_its_diagnostic() {
    let d = dir("error");
    std::fs::write(d.join("beam.pelv"), BEAM).unwrap();
    std::fs::write(
        d.join("t.pelv"),
        "import \"beam.pelv\"\ntest t {\n  expect m9.force <= 1 N\n}\n",
    )
    .unwrap();
    let (code, out, err) = pelv(&d, &["test", "t.pelv"]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        err.contains("[E0101] Error: unknown muscle, ligament or joint `m9`"),
        "{err}"
    );
    assert!(out.contains("model (t.pelv) ... FAILED"), "{out}");
    assert!(out.ends_with("0 passed, 1 failed\n"), "{out}");
}

#[test]
fn a_test_reads_a_hinge_moment() {
    // The hinge carries the sideways load's moment about y: r x F =
    // (0.3, 0, 0) m x (0, 0, 10) N = (0, -3, 0) on the forearm, so the
    // joint gives +3 N*m; nothing about its own axis.
    let text = "link forearm { origin (0, 0, 0) m }
joint elbow between ground and forearm at forearm (0, 0, 0) m { hinge (0, 0, 1) }
muscle flexor { path ground (0.03, 0.3, 0) m -> forearm (0.03, 0, 0) m  pcsa 500 mm2 }
load hand { on forearm at forearm (0.3, 0, 0) m  force (0, -20, 10) N }
stage s { minimize sum(force(muscles)^2) }
test moments {
  expect elbow.my == 3 N*m within 1e-6 N*m
  expect elbow.mz == 0 N*m within 1e-9 N*m
  expect elbow.mx <= -1 N*m
}
";
    let c = pelv::compile_str("hinge.pelv", text);
    assert!(!c.has_errors(), "{:?}", c.diags);
    let res = pelv::modeltest::run_tests(&c.model, c.layout.as_ref().unwrap(), None);
    assert_eq!(res.len(), 1);
    // The first two hold; the third is false by construction (mx is 0).
    assert_eq!(res[0].failures.len(), 1, "{:?}", res[0].failures);
    assert!(
        res[0].failures[0].found.contains("> -1 N*m"),
        "{:?}",
        res[0].failures[0]
    );

    // A ball joint has no moment to read.
    let ball = text.replace(" { hinge (0, 0, 1) }", "");
    let c = pelv::compile_str("ball.pelv", &ball);
    assert!(c.diags.iter().any(|d| d.code == "E0313"), "{:?}", c.diags);
}
