//! Lowering in place (`lower::lower_stage_in`, issue 10): a stage lowered
//! at one posture and refilled with the numbers of the next is the problem
//! a fresh `lower_stage` gives at that posture, to the bit and the name,
//! for every study of the shipped examples and models; a refill really
//! happens (it is counted); rows whose names carry a value (a swept bound,
//! a swept couple) are named again; and a problem that does not fit the
//! kept pattern is lowered afresh.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

mod common;

use pelv::check::Compiled;
use pelv::lower::{lower_stage, lower_stage_in, posture, Lowered};
use pelv::model::{Bound, Study};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

struct Repo;

impl pelv::resolve::Loader for Repo {
    fn load(&mut self, path: &str) -> Result<String, String> {
        std::fs::read_to_string(root().join(path)).map_err(|e| e.to_string())
    }
}

/// `{:?}` prints every f64 so that it reads back to the same bits (and
/// `-0.0` as itself), and every name, span and cone: equal text is an
/// equal problem.
/// The same problem, number for number and name for name (the pattern's
/// identity aside: every fresh lowering has a new one).
fn same(a: &pelv::lower::StageProblem, b: &pelv::lower::StageProblem) -> bool {
    let (mut a, mut b) = (a.clone(), b.clone());
    a.pattern = 0;
    b.pattern = 0;
    format!("{a:?}") == format!("{b:?}")
}

/// Walks `postures` of `study` in order with one kept lowering per stage;
/// at each posture every stage's refill must equal a fresh lowering.
/// Earlier stages' values are set to a number that changes with the
/// posture (the lowering takes any). Returns the refills counted.
fn walk(c: &Compiled, study: &Study, postures: &[pelv::study::Posture], what: &str) -> usize {
    let lay = c.layout.as_ref().unwrap();
    let mut kept: Vec<Option<Lowered>> = vec![None; c.model.stages.len()];
    let mut refills = 0;
    for (i, p) in postures.iter().enumerate() {
        let mut d = Vec::new();
        let env = pelv::study::posture_env(&c.model, Some(study), p, &mut d);
        let (mut nums, scaled) = posture(&c.model, lay, env, &mut d);
        let lay = scaled.as_ref().unwrap_or(lay);
        for (k, v) in nums.env.stages.iter_mut().enumerate() {
            *v = 1.0 + 0.1 * k as f64 + 0.01 * i as f64;
        }
        for (k, s) in c.model.stages.ids().enumerate() {
            let mut d1 = Vec::new();
            let want = lower_stage(&c.model, lay, &nums, s, &study.bounds, &mut d1);
            let mut d2 = Vec::new();
            let slot = &mut kept[k];
            let before = slot.as_ref().map_or(0, |l| l.refills);
            let old_pattern = slot.as_ref().map(|l| l.problem.pattern);
            let got = lower_stage_in(&c.model, lay, &nums, s, &study.bounds, &mut d2, slot);
            assert_ne!(
                got.pattern, want.pattern,
                "each fresh lowering has its own pattern"
            );
            assert!(
                same(&want, got),
                "{what}, posture {i}, stage {k}: the refilled problem differs from a fresh one"
            );
            assert_eq!(
                format!("{d1:?}"),
                format!("{d2:?}"),
                "{what}, posture {i}: diagnostics differ"
            );
            let after = slot.as_ref().map_or(0, |l| l.refills);
            let pattern = slot.as_ref().map(|l| l.problem.pattern);
            if after > before {
                refills += 1;
                assert_eq!(pattern, old_pattern, "a refill keeps the pattern");
            } else {
                assert_ne!(pattern, old_pattern, "a fresh lowering has a new pattern");
            }
        }
    }
    refills
}

#[test]
fn every_shipped_study_refills_to_the_fresh_problem() {
    let files = common::shipped_models();
    let (mut studies, mut refills, mut postures) = (0, 0, 0);
    for f in &files {
        let c = pelv::compile(f, &mut Repo);
        if c.diags.iter().any(|d| d.is_error()) {
            // The pelvis's parts are imported, not compiled alone.
            assert!(f.starts_with("lib-models/"), "{f}: {:#?}", c.diags);
            continue;
        }
        for study in c.model.studies.iter() {
            let all = pelv::study::postures(study, &[]);
            // The first dozen and the last: a debug build is slow.
            let mut ps: Vec<_> = all.iter().take(12).cloned().collect();
            if all.len() > 12 {
                ps.extend(all.last().cloned());
            }
            postures += ps.len() * c.model.stages.len();
            refills += walk(&c, study, &ps, &format!("{f} study {}", study.name));
            studies += 1;
        }
    }
    assert!(studies >= 20, "{studies} studies");
    // Every stage solve after a study's first posture is a refill, but
    // for the few postures whose loads change the scales.
    assert!(
        refills * 10 >= postures * 8,
        "{refills} refills of {postures} stage lowerings"
    );
}

/// A model whose bound, couple and criteria values are swept: those rows'
/// names carry the value, so each refill names them again.
const SWEPT_VALUES: &str = "\
param cap = 150 N
param k = 1
link beam { origin (0, 0, 0) m }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
muscle m2 { path ground (0.10, 0.2, 0) m -> beam (0.10, 0, 0) m  pcsa 100 mm2 }
muscle m3 { path ground (0.15, 0.2, 0) m -> beam (0.15, 0, 0) m  pcsa 100 mm2 }
load weight { on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }
bound m1 <= cap
bound norm(hinge) <= 4 * cap
couple m2 = k * m3
stage endurance { minimize max(stress(muscles)) }
stage synergy {
  minimize sum(stress(muscles)^2)
  subject to
    max(stress(muscles)) <= 1.1 * endurance
    sum(force(muscles)) <= 20 * cap
}
study s { sweep (cap, k) in [(150 N, 1), (180 N, 1.5), (210 N, 0.5)] }
";

#[test]
fn rows_named_by_a_swept_value_are_named_again() {
    let c = pelv::compile_str("swept.pelv", SWEPT_VALUES);
    assert!(!c.has_errors(), "{:#?}", c.diags);
    let study = c.model.study_by_name("s").unwrap();
    let ps = pelv::study::postures(study, &[]);
    assert_eq!(ps.len(), 3);
    let refills = walk(&c, study, &ps, "swept values");
    assert_eq!(
        refills,
        2 * c.model.stages.len(),
        "every later posture refills"
    );
    // The names did change: the bound's row at the last posture says 210.
    let lay = c.layout.as_ref().unwrap();
    let mut d = Vec::new();
    let env = pelv::study::posture_env(&c.model, Some(study), &ps[2], &mut d);
    let (nums, _) = posture(&c.model, lay, env, &mut d);
    let p = lower_stage(
        &c.model,
        lay,
        &nums,
        c.model.stages.ids().next().unwrap(),
        &[],
        &mut d,
    );
    assert!(
        p.rows.iter().any(|r| r.name == "bound m1.force <= 210 N"),
        "{:?}",
        p.rows.iter().map(|r| &r.name).collect::<Vec<_>>()
    );
}

#[test]
fn a_problem_that_does_not_fit_the_kept_one_is_lowered_afresh() {
    let c = pelv::compile_str("swept.pelv", SWEPT_VALUES);
    assert!(!c.has_errors(), "{:#?}", c.diags);
    let lay = c.layout.as_ref().unwrap();
    let mut d = Vec::new();
    let env = pelv::eval::env_for(&c.model, &[], &mut d);
    let (nums, _) = posture(&c.model, lay, env, &mut d);
    let s = c.model.stages.ids().next().unwrap();
    let mut slot = None;
    lower_stage_in(&c.model, lay, &nums, s, &[], &mut d, &mut slot);
    // One more bound (a study's) is one more row: the kept pattern does
    // not fit, and the answer is the fresh lowering with that row.
    let extra: Vec<Bound> = c.model.bounds.iter().take(1).cloned().collect();
    let want = lower_stage(&c.model, lay, &nums, s, &extra, &mut d);
    let got = lower_stage_in(&c.model, lay, &nums, s, &extra, &mut d, &mut slot);
    assert!(same(&want, got));
    assert_eq!(got.rows.len(), want.rows.len());
    assert_eq!(
        slot.as_ref().unwrap().refills,
        0,
        "lowered afresh, not refilled"
    );
    // The same bounds again: now it refills.
    lower_stage_in(&c.model, lay, &nums, s, &extra, &mut d, &mut slot);
    assert_eq!(slot.as_ref().unwrap().refills, 1);
    // Another stage in the slot: lowered afresh too.
    let s2 = c.model.stages.ids().nth(1).unwrap();
    let want = lower_stage(&c.model, lay, &nums, s2, &extra, &mut d);
    let got = lower_stage_in(&c.model, lay, &nums, s2, &extra, &mut d, &mut slot);
    assert!(same(&want, got));
    assert_eq!(slot.as_ref().unwrap().refills, 0);
}
