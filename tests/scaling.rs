//! Per-posture scaling (issue 10): a posture whose known loads lie far from
//! the default posture's is lowered on its own scales (`Layout::for_posture`),
//! so `--set` with a load many decades from the file's is solved as the same
//! model with that load written in its file would be, not reported
//! infeasible or stalled.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use pelv::check::Compiled;
use pelv::solve::{solve_posture, Solution, Solvers};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Reads files of the repository, with one line of one file replaced.
struct Repo {
    edit: Option<(&'static str, &'static str, String)>,
}

impl pelv::resolve::Loader for Repo {
    fn load(&mut self, path: &str) -> Result<String, String> {
        let text = std::fs::read_to_string(root().join(path)).map_err(|e| e.to_string())?;
        match &self.edit {
            Some((file, line, new)) if path.ends_with(file) => {
                assert!(text.contains(line), "{path} has no line {line:?}");
                Ok(text.replacen(line, new, 1))
            }
            _ => Ok(text),
        }
    }
}

fn compile(file: &str, edit: Option<(&'static str, &'static str, String)>) -> Compiled {
    let c = pelv::compile(file, &mut Repo { edit });
    let errors: Vec<_> = c.diags.iter().filter(|d| d.is_error()).collect();
    assert!(errors.is_empty(), "{file}: {errors:#?}");
    c
}

fn param(c: &Compiled, name: &str) -> pelv::model::ParamId {
    c.model
        .params
        .iter()
        .find(|(_, p)| p.name == name)
        .unwrap_or_else(|| panic!("no param {name}"))
        .0
}

/// Every stage solved, the equilibrium met to 1e-9 of the largest force.
fn solve_at(c: &Compiled, over: &[(pelv::model::ParamId, f64)]) -> Solution {
    let lay = c.layout.as_ref().expect("a layout");
    let mut diags = Vec::new();
    let env = pelv::eval::env_for(&c.model, over, &mut diags);
    assert!(diags.is_empty(), "{diags:?}");
    let sol = solve_posture(&c.model, lay, env, &[], &mut Solvers::single(None), false)
        .unwrap_or_else(|f| panic!("{over:?}: solve failed: {:#?}", f.diags));
    for s in &sol.stages {
        assert_eq!(s.status, "solved", "{over:?}: stage {}", s.name);
    }
    let largest = sol.forces.iter().fold(1.0f64, |a, f| a.max(f.abs()));
    assert!(
        sol.residual < 1e-9 * largest,
        "{over:?}: residual {} of forces up to {largest}",
        sol.residual
    );
    sol
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

/// Both solutions' objectives to `tol` relative, and every force to `tol`
/// of the largest.
fn assert_same(a: &Solution, b: &Solution, tol: f64, what: &str) {
    for (x, y) in a.stages.iter().zip(&b.stages) {
        assert!(
            rel(x.objective, y.objective) < tol,
            "{what}: stage {} objective {} vs {}",
            x.name,
            x.objective,
            y.objective
        );
    }
    let largest = a.forces.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    for (i, (x, y)) in a.forces.iter().zip(&b.forces).enumerate() {
        assert!(
            (x - y).abs() <= tol * largest,
            "{what}: element {i}: {x} N vs {y} N"
        );
    }
}

/// The case: `--set hand_weight=1e7N` on the elbow used to report
/// E0501 (the activation columns were solved in units of 1 and the forces
/// in units of 100 N). Now it gives the answer of the same model with
/// 1e7 N in its file, and a cubic criterion's optimum scales as the load
/// cubed (the forearm's own weight, 1.7e-5 % of the load, aside).
#[test]
fn elbow_hand_weight_1e7_by_set_equals_in_the_file() {
    let c = compile("examples/elbow.pelv", None);
    let hw = param(&c, "hand_weight");
    let by_set = solve_at(&c, &[(hw, 1e7)]);
    let in_file = compile(
        "examples/elbow.pelv",
        Some((
            "elbow_arm.pelv",
            "param hand_weight = 50 N",
            "param hand_weight = 1e7 N".to_string(),
        )),
    );
    let file = solve_at(&in_file, &[]);
    assert_same(&by_set, &file, 1e-6, "hand_weight 1e7 N");
    let tenth = solve_at(&c, &[(hw, 1e6)]);
    // The forearm's own weight (about 15 N) is 1.5e-5 of the smaller load:
    // the ratios hold to 1e-4.
    let ratio = by_set.stages[0].objective / tenth.stages[0].objective;
    assert!(rel(ratio, 1e3) < 1e-4, "objective ratio {ratio}");
    let biceps = by_set.forces[0] / tenth.forces[0];
    assert!(rel(biceps, 10.0) < 1e-4, "force ratio {biceps}");
}

/// Loads from 1e-6 to 1e6 times the default (body_mass 7.5e-5 kg to
/// 7.5e7 kg) on the pelvis: every decade solves both stages, with a
/// certified answer, as the model with that mass in its file does. Up to
/// the default the answer is the default's scaled (stage 1 linear, stage 2
/// quadratic in the load: no bound binds); above it the ligaments' fixed
/// weight in stage 2 and the stage-1 cap change the mix, so only the
/// agreement with the file is asserted there. Below 1e-4 the ligaments'
/// caps of 1000 N are 1e6 and more in the posture's units: the
/// certificate's allowances are the loads' and each row's own, not the
/// largest right side's (at 1e-5 the synergy objective was certified
/// 5.6e-5 off when they were).
#[test]
fn pelvis_loads_six_decades_from_the_default_solve() {
    let file = "examples/pelvis_hip_flexion.pelv";
    let c = compile(file, None);
    let bm = param(&c, "body_mass");
    let default = solve_at(&c, &[]);
    for k in -6..=6 {
        let f = 10f64.powi(k);
        let mass = 75.0 * f;
        let by_set = solve_at(&c, &[(bm, mass)]);
        assert!(
            by_set.stages.iter().all(|s| s.certified),
            "body_mass {mass} kg: a stage's answer is not certified"
        );
        let in_file = compile(
            file,
            Some((
                "links.pelv",
                "param body_mass = 75 kg",
                format!("param body_mass = {mass:e} kg"),
            )),
        );
        let written = solve_at(&in_file, &[]);
        assert_same(&by_set, &written, 1e-6, &format!("body_mass {mass} kg"));
        if k <= 0 {
            let s1 = by_set.stages[0].objective / default.stages[0].objective;
            let s2 = by_set.stages[1].objective / default.stages[1].objective;
            assert!(rel(s1, f) < 1e-6, "1e{k}: stage 1 ratio {s1}");
            assert!(rel(s2, f * f) < 1e-5, "1e{k}: stage 2 ratio {s2}");
        }
    }
}

/// A posture keeps the layout's scales while its load rounds to the same
/// power of ten; beyond, `f0` (and the activation scale) follow the load.
#[test]
fn posture_scales_follow_the_load_only_far_from_the_default() {
    let c = compile("examples/elbow.pelv", None);
    let lay = c.layout.as_ref().unwrap();
    let hw = param(&c, "hand_weight");
    let at = |w: f64| {
        let mut diags = Vec::new();
        let env = pelv::eval::env_for(&c.model, &[(hw, w)], &mut diags);
        let (_, scaled) = pelv::lower::posture(&c.model, lay, env, &mut diags);
        assert!(diags.is_empty(), "{diags:?}");
        scaled.map(|l| (l.f0, l.s0, l.a0))
    };
    assert_eq!(lay.f0, 100.0);
    assert_eq!(at(50.0), None);
    assert_eq!(at(150.0), None);
    assert_eq!(at(0.0).map(|s| s.0), Some(10.0));
    let (f0, _, a0) = at(1e7).expect("rescaled");
    assert_eq!(f0, 1e7);
    assert!(a0 > 1.0, "activation scale {a0}");
}

/// A bound that does not bind gives the same answer however far it is: the
/// symphysis left free by a limit of 1e5 N or of 1e12 N (1e9 in the
/// posture's units), at 30 degrees of hip flexion. With the certificate's
/// allowances taken from the largest right side, the far limit let a wrong
/// synergy answer (0.0983 MPa² against 0.393) pass as certified.
#[test]
fn a_far_limit_that_does_not_bind_changes_nothing() {
    let c = compile("examples/pelvis_hip_flexion.pelv", None);
    let (hip, limit) = (param(&c, "hip_flexion"), param(&c, "symphysis_limit"));
    let at = |l: f64| solve_at(&c, &[(hip, 30f64.to_radians()), (limit, l)]);
    let near = at(1e5);
    for far in [1e9, 1e12] {
        let s = at(far);
        assert!(s.stages.iter().all(|st| st.certified), "limit {far} N");
        assert_same(&s, &near, 1e-9, &format!("symphysis limit {far} N"));
    }
}
