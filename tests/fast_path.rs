//! The certified fast path of sweeps (src/fast, issue 10): every posture a
//! study answers on it agrees with a fresh Clarabel solve of the same
//! posture, a wrong guess falls back to Clarabel and still gives its
//! answer, and random sweeps agree to 1e-6 relative in every stage's
//! objective.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

mod common;

use pelv::check::Compiled;
use pelv::model::Study;
use pelv::solve::{solve_posture, Path, Solution, Solvers};
use proptest::prelude::*;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Reads the repository's files; `extra` is one more file by name.
struct Repo {
    extra: Option<(String, String)>,
}

impl pelv::resolve::Loader for Repo {
    fn load(&mut self, path: &str) -> Result<String, String> {
        if let Some((name, text)) = &self.extra {
            if name == path {
                return Ok(text.clone());
            }
        }
        std::fs::read_to_string(root().join(path)).map_err(|e| e.to_string())
    }
}

fn compile(file: &str, extra: Option<(String, String)>) -> Compiled {
    let c = pelv::compile(file, &mut Repo { extra });
    let errors: Vec<_> = c.diags.iter().filter(|d| d.is_error()).collect();
    assert!(errors.is_empty(), "{file}: {errors:#?}");
    c
}

/// A pelvis study given by its statements, in a file beside the examples.
fn pelvis_study(body: &str) -> Compiled {
    let name = "examples/__fast_path_study.pelv".to_string();
    let text = format!("import \"../lib-models/pelvis/pelvis.pelv\"\n\nstudy s {{\n{body}\n}}\n");
    compile(&name.clone(), Some((name, text)))
}

/// Agreement of two objectives in their report unit: 1e-6 relative, and
/// 1e-12 absolute for an optimum of zero.
fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()) + 1e-12
}

/// A study's stage objective `got` against fresh Clarabel's `want`: they
/// agree, or `got` is a certified optimum of zero and Clarabel's is within
/// its absolute gap tolerance (`tol_gap_abs`, 1e-8) of it, which a
/// relative test cannot see (an unloaded posture: Clarabel 4e-12 MPa).
fn agree_stage(got: &pelv::solve::StageOutcome, want: f64) -> bool {
    agree(got.objective, want) || (got.certified && got.objective == 0.0 && want.abs() <= 1e-8)
}

/// The reference: Clarabel alone (no fast path, no polish), at a gap of
/// 1e-10. At its default 1e-8, stage 1's optimum can be 2e-7 high, which
/// loosens stage 2's bound and moved its optimum by 1.2e-6 at one posture
/// of a random sweep ([`a_two_stage_reference_is_solved_tightly`]).
fn fresh(c: &Compiled, study: &Study, p: &pelv::study::Posture) -> Option<Solution> {
    let lay = c.layout.as_ref().unwrap();
    let mut diags = Vec::new();
    let env = pelv::study::posture_env(&c.model, Some(study), p, &mut diags);
    let mut solvers = Solvers {
        gap: Some(1e-10),
        ..Solvers::default()
    };
    solve_posture(&c.model, lay, env, &study.bounds, &mut solvers, false).ok()
}

/// A posture of a random sweep (found by `random_pelvis_sweeps_agree_with_
/// fresh_clarabel`) where Clarabel at its default gap, both stages alone,
/// gives a synergy optimum of 0.0397119880 against the study's certified
/// 0.0397120373 (1.2e-6 relative): its endurance optimum was 0.0194502239
/// against 0.0194502205, which Clarabel at a gap of 1e-12 confirms (on
/// `--emit clarabel-json`: 0.01945022054, and 0.03971203726 for stage 2
/// with that bound). With the reference at 1e-10 they agree.
#[test]
fn a_two_stage_reference_is_solved_tightly() {
    let body = "  sweep hip_flexion in [2.5832 deg, 0.3794 deg, -1.8245 deg, -4.0283 deg, -6.2321 deg, -8.4359 deg]\n  sweep axial_torque in [4.881 N*m, -2.884 N*m]";
    let c = pelvis_study(body);
    let study = c.model.study_by_name("s").unwrap();
    check_study(&c, study, body);
    let ps = pelv::study::postures(study, &[]);
    let want = fresh(&c, study, &ps[3]).unwrap();
    let synergy = want.stages[1].objective;
    assert!((synergy - 0.0397120373).abs() <= 1e-9, "{synergy}");
}

/// Runs `study` with reuse (the fast path on) and checks every posture
/// against a fresh Clarabel solve: the same postures fail, and every
/// stage's objective agrees. Returns the run's (certified, fallbacks).
fn check_study(c: &Compiled, study: &Study, what: &str) -> (usize, usize) {
    let (certified, fallbacks, _) = check_study_run(c, study, what);
    (certified, fallbacks)
}

/// [`check_study`], and whether every posture that solved has a certified
/// answer.
fn check_study_run(c: &Compiled, study: &Study, what: &str) -> (usize, usize, bool) {
    let lay = c.layout.as_ref().unwrap();
    let run = pelv::study::run_study(&c.model, lay, study, &[], true, &|| {});
    let ps = pelv::study::postures(study, &[]);
    assert_eq!(run.solutions.len(), ps.len());
    for (i, (r, p)) in run.solutions.iter().zip(&ps).enumerate() {
        let want = fresh(c, study, p);
        match (r, want) {
            (Ok(got), Some(want)) => {
                for (g, w) in got.stages.iter().zip(&want.stages) {
                    assert!(
                        agree_stage(g, w.objective),
                        "{what} posture {i}: stage {} objective {} ({:?}) vs fresh Clarabel {}",
                        g.name,
                        g.objective,
                        g.path,
                        w.objective
                    );
                }
                assert!(got.residual <= 1e-6 * got.forces.iter().fold(1.0f64, |a, f| a.max(*f)));
            }
            (Err(_), None) => {}
            (got, want) => panic!(
                "{what} posture {i}: study {:?} but fresh {:?}",
                got.as_ref().map(|_| "solved").map_err(|f| &f.diags),
                want.map(|_| "solved")
            ),
        }
    }
    let solved = run.solutions.iter().filter(|r| r.is_ok()).count();
    (
        run.certified,
        run.fallbacks,
        run.answers_certified() == solved,
    )
}

/// Every posture of every study shipped in examples/ and lib-models/
/// agrees with a fresh Clarabel solve to 1e-6 relative in every stage's
/// objective, has a certified answer, and the fast path answers some of
/// them.
#[test]
fn every_shipped_study_agrees_with_fresh_clarabel() {
    let files = common::shipped_models();
    let mut certified = 0;
    let mut studies = 0;
    for f in &files {
        // The pelvis's parts (links, muscles, ...) are imported, not
        // compiled alone; pelvis.pelv and findings.pelv are whole models.
        let c = pelv::compile(f, &mut Repo { extra: None });
        if c.diags.iter().any(|d| d.is_error()) {
            assert!(f.starts_with("lib-models/"), "{f}: {:#?}", c.diags);
            continue;
        }
        for study in c.model.studies.iter() {
            let what = format!("{f} study {}", study.name);
            let (cert, _, all) = check_study_run(&c, study, &what);
            // Every posture that solves has a certified answer: LPs and
            // QPs on the fast path or polished, cones as Clarabel gives
            // them at their gap of 1e-11.
            assert!(all, "{what}: a posture's answer is not certified");
            certified += cert;
            studies += 1;
        }
    }
    assert!(studies >= 20, "{studies} studies");
    assert!(certified > 0, "the fast path answered no stage");
}

/// A sweep of the pelvis in 2-degree steps (both stages, hip flexion 0 to
/// 60 deg): most postures are certified, and all agree with fresh Clarabel.
#[test]
fn pelvis_hip_sweep_is_mostly_certified() {
    let c = pelvis_study("  sweep hip_flexion from 0 deg to 60 deg step 2 deg");
    let study = c.model.study_by_name("s").unwrap();
    let (certified, fallbacks) = check_study(&c, study, "hip sweep");
    // 31 postures in chunks of study::CHUNK: all but each chunk's first
    // have a previous posture, two stages each; each chunk's first QP is
    // tried from no row held (`fast::cold`), and on this sweep it is
    // certified.
    let chunks = 31usize.div_ceil(pelv::study::CHUNK);
    let with_previous = 31 - chunks;
    assert_eq!(certified + fallbacks, 2 * with_previous + chunks);
    assert!(
        certified >= with_previous,
        "{certified} certified, {fallbacks} fell back"
    );
}

/// Every posture of a pelvis sweep of two chunks has a certified answer:
/// on the fast path, or at each chunk's first posture Clarabel's answer
/// polished ([`pelv::fast::polish`]), which then has Clarabel's path and
/// iterations. Those polished answers agree with fresh Clarabel, as every
/// posture does (`check_study`).
#[test]
fn every_posture_of_a_pelvis_sweep_has_a_certified_answer() {
    let c = pelvis_study("  sweep hip_flexion from 0 deg to 60 deg step 0.4 deg");
    let study = c.model.study_by_name("s").unwrap();
    let lay = c.layout.as_ref().unwrap();
    let run = pelv::study::run_study(&c.model, lay, study, &[], true, &|| {});
    let n = run.solutions.len();
    assert_eq!(n, 151);
    assert_eq!(run.answers_certified(), n);
    for first in (0..n).step_by(pelv::study::CHUNK) {
        let sol = run.solutions[first].as_ref().unwrap();
        let endurance = &sol.stages[0];
        assert_eq!(endurance.path, Path::Clarabel, "posture {first}");
        assert!(
            endurance.iterations > 0 && endurance.certified,
            "posture {first}"
        );
    }
    check_study(&c, study, "two-chunk hip sweep");
}

/// A guess that is wrong (every `<=` row active: every muscle at rest and
/// every stress at the max) fails its certificate, and the posture,
/// falling back, gets Clarabel's answer, polished: certified, with
/// Clarabel's objectives, and the forces the fast path certifies from a
/// right guess (the posture 0.05 deg before).
#[test]
fn a_wrong_guess_falls_back_to_clarabels_answer() {
    let c = compile("examples/pelvis_hip_flexion.pelv", None);
    let lay = c.layout.as_ref().unwrap();
    let hip = c
        .model
        .params
        .iter()
        .find(|(_, p)| p.name == "hip_flexion")
        .unwrap()
        .0;
    let env_at = |deg: f64| {
        let mut d = Vec::new();
        pelv::eval::env_for(&c.model, &[(hip, deg.to_radians())], &mut d)
    };
    // The stage problems at 30 deg, to build the wrong guesses.
    let mut solvers = Solvers::default();
    let want = solve_posture(&c.model, lay, env_at(30.0), &[], &mut solvers, false).unwrap();
    let mut d = Vec::new();
    let mut nums = pelv::lower::numbers(&c.model, lay, env_at(30.0), &mut d);
    let mut wrong = Vec::new();
    for (i, (s, _)) in c.model.stages.iter().enumerate() {
        let p = pelv::lower::lower_stage(&c.model, lay, &nums, s, &[], &mut d);
        let guess = pelv::fast::Guess {
            active: vec![true; p.n_nonneg],
            x: vec![0.0; p.q.len()],
            z: Vec::new(),
            order: None,
            reduced: None,
        };
        match pelv::fast::solve(&p, &guess, 0) {
            Err(pelv::fast::Rejected::Certificate(cert)) => assert!(!cert.passed()),
            Err(pelv::fast::Rejected::Singular) => {}
            other => panic!("stage {i}: a wrong guess passed: {other:?}"),
        }
        wrong.push(Some(guess));
        nums.env.stages[i] = want.stages[i].objective * c.model.stages[s].objective.report_unit().1;
    }
    let mut solvers = Solvers {
        fast: true,
        guesses: wrong,
        max_repairs: Some(0),
        ..Solvers::default()
    };
    let got = solve_posture(&c.model, lay, env_at(30.0), &[], &mut solvers, true).unwrap();
    assert_eq!(solvers.fallbacks, 2);
    assert_eq!(solvers.certified, 0);
    for (g, w) in got.stages.iter().zip(&want.stages) {
        assert_eq!(g.path, Path::Fallback);
        assert!(
            g.certified,
            "stage {}: Clarabel's answer not polished",
            g.name
        );
        assert!(
            agree(g.objective, w.objective),
            "{} vs {}",
            g.objective,
            w.objective
        );
    }
    // The same posture from a right guess, on the fast path.
    let mut warm = Solvers {
        fast: true,
        ..Solvers::default()
    };
    solve_posture(&c.model, lay, env_at(29.95), &[], &mut warm, true).unwrap();
    let right = solve_posture(&c.model, lay, env_at(30.0), &[], &mut warm, true).unwrap();
    assert!(right.stages.iter().all(|s| s.path == Path::Certified));
    let most = want.forces.iter().fold(1.0f64, |a, f| a.max(f.abs()));
    let (mut off_right, mut off_clarabel) = (0.0f64, 0.0f64);
    for ((a, b), r) in got.forces.iter().zip(&want.forces).zip(&right.forces) {
        off_right = off_right.max((a - r).abs() / most);
        off_clarabel = off_clarabel.max((a - b).abs() / most);
    }
    // Measured: 1.4e-15 of the largest force (284 N) from the fast path's,
    // 2.0e-5 from Clarabel's, which meets its gap (1e-8) with forces
    // accurate to about 1e-4 (`solve::stage_settings`).
    assert!(
        off_right <= 1e-12,
        "{off_right:e} of the largest force from the fast path's"
    );
    assert!(
        off_clarabel <= 1e-4,
        "{off_clarabel:e} of the largest force from Clarabel's"
    );
    // The fallback leaves the next posture a guess from Clarabel's answer,
    // of the stage's shape.
    assert!(solvers
        .guesses
        .iter()
        .all(|g| g.as_ref().is_some_and(|g| !g.x.is_empty())));
}

/// A model whose first stage is a QP (the squat: minimum summed squared
/// activation) has no Clarabel answer at its first posture: the QP starts
/// from no row held ([`pelv::fast::cold`]), and its certified answer
/// leaves the guess the next posture starts from, as Clarabel's would.
/// (Before, that guess was dropped, and every posture started cold.)
#[test]
fn a_first_stage_qp_certified_cold_leaves_its_guess() {
    let c = compile("examples/squat.pelv", None);
    let lay = c.layout.as_ref().unwrap();
    let study = c.model.study_by_name("squat").unwrap();
    let ps = pelv::study::postures(study, &[]);
    assert!(ps.len() >= 2);
    let mut solvers = Solvers {
        fast: true,
        ..Solvers::default()
    };
    let mut d = Vec::new();
    let env = pelv::study::posture_env(&c.model, Some(study), &ps[0], &mut d);
    let first = solve_posture(&c.model, lay, env, &study.bounds, &mut solvers, true).unwrap();
    assert_eq!(first.stages[0].path, Path::Certified);
    assert_eq!((solvers.certified, solvers.fallbacks), (1, 0));
    let g = solvers.guesses[0].as_ref().expect("the cold start's guess");
    assert!(!g.x.is_empty() && g.active.iter().any(|a| *a));
    // The next posture starts from it and is certified.
    let env = pelv::study::posture_env(&c.model, Some(study), &ps[1], &mut d);
    let second = solve_posture(&c.model, lay, env, &study.bounds, &mut solvers, true).unwrap();
    assert_eq!(second.stages[0].path, Path::Certified);
    assert_eq!((solvers.certified, solvers.fallbacks), (2, 0));
    let want = fresh(&c, study, &ps[1]).unwrap();
    assert!(agree(second.stages[0].objective, want.stages[0].objective));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, ..ProptestConfig::default() })]

    /// Random sweeps of the pelvis (a start, a step and one or two swept
    /// params among hip flexion, axial torque and body mass; 6 postures):
    /// every posture agrees with fresh Clarabel to 1e-6 relative in both
    /// stages' objectives.
    #[test]
    fn random_pelvis_sweeps_agree_with_fresh_clarabel(
        hip0 in 0.0f64..50.0, dhip in -3.0f64..3.0,
        torque0 in -30.0f64..30.0, dtorque in -4.0f64..4.0,
        mass in 50.0f64..110.0, which in 0usize..3,
    ) {
        let hip1 = hip0 + 5.0 * dhip;
        let t1 = torque0 + 5.0 * dtorque;
        let list = |a: f64, b: f64, unit: &str| {
            let v: Vec<String> = (0..6).map(|k| format!("{:.4} {unit}", a + (b - a) * k as f64 / 5.0)).collect();
            v.join(", ")
        };
        let body = match which {
            0 => format!("  sweep hip_flexion in [{}]\n  set body_mass = {mass:.3} kg", list(hip0, hip1, "deg")),
            1 => format!("  sweep axial_torque in [{}]\n  set hip_flexion = {hip0:.3} deg", list(torque0, t1, "N*m")),
            _ => format!("  sweep hip_flexion in [{}]\n  sweep axial_torque in [{torque0:.3} N*m, {t1:.3} N*m]", list(hip0, hip1, "deg")),
        };
        let c = pelvis_study(&body);
        let study = c.model.study_by_name("s").unwrap();
        check_study(&c, study, &body);
    }
}

/// A posture solved alone (`pelv solve`, `Solvers::single`) is polished as
/// a study's first posture is: the worked beam's closed form (m1 160 N, m2
/// 220 N, docs/worked-example) to 1e-9 N, where Clarabel's own answer is
/// 1.3e-7 N off; and the pelvis at 30 deg of hip flexion gives the forces
/// of a study's first posture there.
#[test]
fn a_posture_solved_alone_is_polished() {
    let beam = compile("examples/worked_beam.pelv", None);
    let lay = beam.layout.as_ref().unwrap();
    let mut d = Vec::new();
    let env = pelv::eval::env_for(&beam.model, &[], &mut d);
    let sol = solve_posture(
        &beam.model,
        lay,
        env,
        &[],
        &mut Solvers::single(None),
        false,
    )
    .unwrap();
    assert!(sol
        .stages
        .iter()
        .all(|s| s.certified && s.path == Path::Clarabel));
    for (name, want) in [("m1", 160.0), ("m2", 220.0)] {
        let (e, _) = beam
            .model
            .elements
            .iter()
            .find(|(_, el)| el.name == name)
            .unwrap();
        let got = sol.force(e);
        assert!(
            (got - want).abs() <= 1e-9,
            "{name}: {got} N against {want} N"
        );
    }

    let c = pelvis_study("  sweep hip_flexion from 30 deg to 31 deg step 1 deg");
    let study = c.model.study_by_name("s").unwrap();
    let lay = c.layout.as_ref().unwrap();
    let run = pelv::study::run_study(&c.model, lay, study, &[], true, &|| {});
    let first = run.solutions[0].as_ref().unwrap();
    let ps = pelv::study::postures(study, &[]);
    let env = pelv::study::posture_env(&c.model, Some(study), &ps[0], &mut d);
    let alone = solve_posture(&c.model, lay, env, &[], &mut Solvers::single(None), false).unwrap();
    assert!(alone.stages.iter().all(|s| s.certified));
    let most = first.forces.iter().fold(1.0f64, |a, f| a.max(f.abs()));
    for (a, b) in alone.forces.iter().zip(&first.forces) {
        assert!(
            (a - b).abs() <= 1e-9 * most,
            "{a} N alone, {b} N in the study"
        );
    }
}
