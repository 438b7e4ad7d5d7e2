//! Every example of the language design (LANGUAGE.md) compiles and gives
//! its numbers.
//!
//! Each code snippet of the design is copied below as a const, verbatim
//! (without the page's four-space code indent). Snippets are fragments, so
//! each lives in a complete model in `tests/fixtures/design/`, written as a
//! researcher would around it; every test first asserts that its fixture
//! holds the snippet's exact text, then that the fixture checks without
//! any diagnostic, solves, and gives the numbers the design states or, where
//! the design states none, what the snippet means, from a hand calculation
//! written out in the test.
//!
//! The second half ("review") holds small models, inline, for the cases
//! where a compiler could give a wrong number silently: sign conventions,
//! lever arms, merges, mirrors, units, couples of mixed elements.
//!
//! Conventions of the hand calculations (LANGUAGE.md): on a segment from a
//! to b with unit vector e, the link of a gets +f e at a and the link of b
//! gets -f e at b; a joint's components are the force its first link
//! exerts on its second; moments are about the world origin.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

mod common;

use common::*;
use pelv::check::Compiled;
use pelv::lower::Numbers;
use pelv::model::{Id, ParamId};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

// ------------------------------------------------------------ the snippets

/// "param, const"
const SNIPPET_PARAM_CONST: &str = "\
param trunk_flexion = 0 deg      // posture or scenario input; --set and sweeps change it
const g_body = 75 kg             // fixed value";

/// "link"
const SNIPPET_LINK: &str = "\
link pelvis {
  parent ground                      // omitted: placed in the world frame
  origin (0, 0, 0) mm                // frame origin in the parent frame, neutral posture
  rotate z by -hip_flexion           // zero or more, applied in order, about own axes
  point hip_r (0, 0, 85) mm          // named points in this link's frame
  mass 40 kg at (0, 300, 0) mm       // weight acts at this point
  fixed                              // a support: no equilibrium equations
}";

/// The `mass` line of "link", used on a free link.
const SNIPPET_MASS_LINE: &str = "  mass 40 kg at (0, 300, 0) mm       // weight acts at this point";

/// "merge"
const SNIPPET_MERGE: &str = "merge upper_body = thorax + T12 + L1 + L2 + L3 + L4 + L5";

/// "muscle, ligament"
const SNIPPET_MUSCLE_LIGAMENT: &str = "\
muscle psoas_r {
  path L1.psoas -> hip_r.ramus_superior -> femur_r.trochanter_minor
  pcsa 7.5 cm2
}
ligament sacrotuberous_r {
  path sacrum (-80, -60, 15) mm -> hip_r.tuber_ischiadicum
}";

/// "couple"
const SNIPPET_COUPLE: &str = "\
couple glut_max_sup_a_r = glut_max_sup_b_r          // pulley: equal tension
couple adductor_a_r = 0.5 * adductor_b_r";

/// "joint", and the bound written in its text.
const SNIPPET_JOINT: &str = "\
joint hip_r between femur_r and hip_r at femur_r.head {
  axes pelvis                       // components along this link's axes (default: world)
}";
const SNIPPET_JOINT_BOUND: &str = "bound hip_r.y >= 0\n";

/// "load"
const SNIPPET_LOAD: &str = "\
load hand_weight {
  on upper_body at ground (300, 450, 0) mm
  force (0, -100, 0) N               // world frame
  moment (0, 40, 0) N*m              // optional
}";

/// "bound"
const SNIPPET_BOUND: &str = "\
bound glut_max_sup_l <= 250 N          // force of one element
bound int_obl_l.stress >= 0.05 MPa     // imposed co-contraction
bound symphysis == 0 N                 // every component of a joint
bound hip_r.y >= 0 N                   // one component";

/// "set selectors": the forms written inline.
const SNIPPET_SELECTORS: [&str; 3] = ["[a, b, glut_*]", "muscles - psoas_*", "group "];

/// "stage"
const SNIPPET_STAGE: &str = "\
stage endurance {
  minimize max(stress(muscles))
}
stage synergy {
  minimize sum(stress(muscles)^2)
  subject to max(stress(muscles)) <= 1.1 * endurance
}";

/// "stage": the objectives of v0, written inline.
const SNIPPET_OBJECTIVES: [&str; 7] = [
    "max(stress(muscles))",
    "max(force(muscles))",
    "sum(stress(muscles))",
    "sum(force(muscles))",
    "sum(stress(muscles)^2)",
    "sum(force(muscles)^2)",
    "sum(weight * stress(muscles)^2)",
];

/// "study", and the `set` written in its text.
const SNIPPET_STUDY: &str = "\
study flexion {
  sweep trunk_flexion from 0 deg to 60 deg step 2 deg
  set body_mass = 70 kg
  bound glut_max_sup_l <= 250 N      // study-local extra bounds
}";
const SNIPPET_STUDY_SET: &str = "set hip_flexion = 0.4 * trunk_flexion";

/// "import, mirror". The mirror line's `...` stands for the muscle's body,
/// which the fixture writes out between the two halves.
const SNIPPET_IMPORT: &str = "import \"../lib-models/pelvis/pelvis.pelv\"";
const SNIPPET_MIRROR: &str = "mirror z { muscle iliacus_r { ... } }";

/// "Worked example (must hold)"
const SNIPPET_WORKED: &str = "\
link beam { origin (0, 0, 0) m }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
muscle m2 { path ground (0.10, 0.2, 0) m -> beam (0.10, 0, 0) m  pcsa 100 mm2 }
load weight { on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }
stage endurance { minimize max(stress(muscles)) }
stage synergy {
  minimize sum(stress(muscles)^2)
  subject to max(stress(muscles)) <= 1.1 * endurance
}";

// ------------------------------------------------------------ tolerances

/// Forces and reactions of a single solve, N (Clarabel's default
/// tolerances; the worked example holds to this).
const TOL_N: f64 = 1e-6;
/// Stresses and objectives, MPa or MPa².
const TOL_MPA: f64 = 1e-6;
/// Geometry and known loads, computed in closed form (m, N, N*m).
const TOL_EXACT: f64 = 1e-9;
/// Forces in a swept study or at a large force: the solver's relative
/// accuracy (about 1e-8) on forces up to about 1.2 kN, with headroom
/// (measured: 2.1e-6 N on the capped 250 N of `study flexion`).
const TOL_STUDY_N: f64 = 1e-4;

// ------------------------------------------------------------ helpers

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixture_path(name: &str) -> PathBuf {
    root().join("tests/fixtures/design").join(name)
}

fn fixture(name: &str) -> String {
    std::fs::read_to_string(fixture_path(name)).unwrap_or_else(|e| panic!("fixture {name}: {e}"))
}

/// The fixture holds the snippet's text exactly, as one block.
fn assert_holds(name: &str, text: &str, snippet: &str) {
    assert!(
        text.contains(snippet),
        "fixture {name} must hold the design's snippet verbatim:\n{snippet}"
    );
}

/// Reads, checks and compiles a fixture; the design snippets must be in it.
fn compile_fixture(name: &str, snippets: &[&str]) -> Compiled {
    let text = fixture(name);
    for s in snippets {
        assert_holds(name, &text, s);
    }
    compile_clean(name, &text)
}

fn numbers_at(c: &Compiled, over: &[(ParamId, f64)]) -> Numbers {
    let lay = c.layout.as_ref().expect("a layout");
    let mut diags = Vec::new();
    let env = pelv::eval::env_for(&c.model, over, &mut diags);
    let n = pelv::lower::numbers(&c.model, lay, env, &mut diags);
    assert!(diags.is_empty(), "{diags:?}");
    n
}

fn const_value(c: &Compiled, n: &Numbers, name: &str) -> f64 {
    let (k, _) = c
        .model
        .consts
        .iter()
        .find(|(_, k)| k.name == name)
        .unwrap_or_else(|| panic!("no const {name}"));
    n.env.consts[k.idx()]
}

/// The known loads (N, N*m) on a body's six rows Fx Fy Fz Mx My Mz.
fn known(c: &Compiled, n: &Numbers, body: &str) -> [f64; 6] {
    let lay = c.layout.as_ref().unwrap();
    let (b, _) = c
        .model
        .bodies
        .iter()
        .find(|(_, b)| b.name == body)
        .unwrap_or_else(|| panic!("no body {body}"));
    let r0 = lay
        .body_row(b)
        .unwrap_or_else(|| panic!("{body} has no rows"));
    let mut w = [0.0; 6];
    w.copy_from_slice(&n.known[r0..r0 + 6]);
    w
}

/// Per unit tension of an element, its six coefficients on a body's rows.
fn elem_coef(c: &Compiled, n: &Numbers, elem: &str, body: &str) -> [f64; 6] {
    let lay = c.layout.as_ref().unwrap();
    let e = elem_idx(c, elem);
    let (b, _) = c
        .model
        .bodies
        .iter()
        .find(|(_, b)| b.name == body)
        .unwrap_or_else(|| panic!("no body {body}"));
    let i = lay.elem_bodies[e]
        .iter()
        .position(|x| *x == b)
        .unwrap_or_else(|| panic!("{elem} does not act on {body}"));
    n.elem_coef[e][i]
}

/// World coordinates (m) of the points of an element's path.
fn path_world(c: &Compiled, n: &Numbers, elem: &str) -> Vec<[f64; 3]> {
    let e = &c.model.elements[pelv::model::ElemId::new(elem_idx(c, elem))];
    let mut diags = Vec::new();
    e.path
        .iter()
        .map(|p| {
            let v = n.geo.world(p, &n.env, &mut diags);
            [v.x, v.y, v.z]
        })
        .collect()
}

fn rz(phi: f64, p: [f64; 2]) -> [f64; 2] {
    [
        p[0] * phi.cos() - p[1] * phi.sin(),
        p[0] * phi.sin() + p[1] * phi.cos(),
    ]
}

fn deg(x: f64) -> f64 {
    x * PI / 180.0
}

// ------------------------------------------------------------ snippets

#[test]
fn worked_example_holds() {
    // The design's numbers: endurance 2 MPa (both muscles 200 N); synergy
    // m2 = 2.2 MPa (220 N), m1 = 1.6 MPa (160 N), objective 7.4 MPa²; the
    // hinge carries y = -280 N on the beam (100 - 160 - 220).
    let c = compile_fixture("worked.pelv", &[SNIPPET_WORKED]);
    let sol = solve(&c);
    assert_eq!(sol.stages.len(), 2);
    assert_eq!(sol.stages[0].name, "endurance");
    assert_eq!(sol.stages[0].unit, "MPa");
    close("endurance (MPa)", sol.stages[0].objective, 2.0, TOL_MPA);
    assert_eq!(sol.stages[1].name, "synergy");
    assert_eq!(sol.stages[1].unit, "MPa2");
    close("synergy (MPa²)", sol.stages[1].objective, 7.4, TOL_MPA);
    close("m1 (N)", force(&c, &sol, "m1"), 160.0, TOL_N);
    close("m2 (N)", force(&c, &sol, "m2"), 220.0, TOL_N);
    close("m1 (MPa)", stress(&c, &sol, "m1"), 1.6, TOL_MPA);
    close("m2 (MPa)", stress(&c, &sol, "m2"), 2.2, TOL_MPA);
    close_n(
        "hinge (N)",
        &joint(&c, &sol, "hinge"),
        &[0.0, -280.0, 0.0],
        TOL_N,
    );

    // Stage endurance alone leaves both muscles at 2 MPa, 200 N.
    let text = fixture("worked.pelv");
    let one = text.split("stage synergy").next().unwrap();
    let c1 = compile_clean("worked_endurance", one);
    let s1 = solve(&c1);
    close(
        "endurance alone m1 (N)",
        force(&c1, &s1, "m1"),
        200.0,
        TOL_N,
    );
    close(
        "endurance alone m2 (N)",
        force(&c1, &s1, "m2"),
        200.0,
        TOL_N,
    );
    close("m1 (MPa)", stress(&c1, &s1, "m1"), 2.0, TOL_MPA);
}

#[test]
fn stage_snippet_gives_the_worked_numbers() {
    // The stage snippet as laid out in its section, on the worked beam:
    // the same 2 MPa, 7.4 MPa², 160 N / 220 N, hinge y -280 N.
    let c = compile_fixture("stage.pelv", &[SNIPPET_STAGE]);
    let sol = solve(&c);
    close("endurance (MPa)", sol.stages[0].objective, 2.0, TOL_MPA);
    close("synergy (MPa²)", sol.stages[1].objective, 7.4, TOL_MPA);
    close("m1 (N)", force(&c, &sol, "m1"), 160.0, TOL_N);
    close("m2 (N)", force(&c, &sol, "m2"), 220.0, TOL_N);
    close("hinge y (N)", joint(&c, &sol, "hinge")[1], -280.0, TOL_N);
    assert_eq!(format!("{:?}", sol.stages[0].kind), "LP");
    assert_eq!(format!("{:?}", sol.stages[1].kind), "QP");
}

#[test]
fn every_objective_form() {
    // Beam: 0.05 f1 + 0.1 f2 = 30 N*m; m1 100 mm2 (f1 = 100 s1 N per MPa),
    // m2 200 mm2 (f2 = 200 s2) with weight 4, so 5 s1 + 20 s2 = 30.
    // - max(stress): s1 = s2 = s, 25 s = 30, s = 1.2 MPa;
    // - max(force): f1 = f2 = f, 0.15 f = 30, f = 200 N;
    // - sum(stress): all on the better ratio, s2 = 1.5, s1 = 0: 1.5 MPa;
    // - sum(force): f2 = 300, f1 = 0: 300 N;
    // - sum(force^2): f ∝ (0.05, 0.1), f = (120, 240), 72000 N²;
    // - sum(weight * stress^2): min s1² + 4 s2²: 2 s1 = 5λ, 8 s2 = 20λ, so
    //   s1 = s2 = 1.2 and 1.44 + 4 × 1.44 = 7.2 MPa²;
    // - sum(stress^2) (last, the answer): s = 30 / 425 × (5, 20) =
    //   (0.352941, 1.411765) MPa, objective 900 / 425 MPa², forces
    //   (35.2941, 282.353) N, hinge y = 100 - 317.647 N.
    let c = compile_fixture("objectives.pelv", &SNIPPET_OBJECTIVES);
    let sol = solve(&c);
    let want = [
        ("max_stress", 1.2, "MPa"),
        ("max_force", 200.0, "N"),
        ("sum_stress", 1.5, "MPa"),
        ("sum_force", 300.0, "N"),
        ("sum_force_sq", 72000.0, "N2"),
        ("weighted", 7.2, "MPa2"),
        ("sum_stress_sq", 900.0 / 425.0, "MPa2"),
    ];
    assert_eq!(sol.stages.len(), want.len());
    for (s, (name, v, unit)) in sol.stages.iter().zip(want) {
        assert_eq!(s.name, name);
        assert_eq!(s.unit, unit, "stage {name}");
        // 72000 N² is met to the solver's relative accuracy.
        let tol = if unit == "N2" { 1e-6 * v } else { TOL_MPA };
        close(&format!("stage {name}"), s.objective, v, tol);
    }
    close("m1 (MPa)", stress(&c, &sol, "m1"), 150.0 / 425.0, TOL_MPA);
    close("m2 (MPa)", stress(&c, &sol, "m2"), 600.0 / 425.0, TOL_MPA);
    close("m1 (N)", force(&c, &sol, "m1"), 15000.0 / 425.0, TOL_N);
    close("m2 (N)", force(&c, &sol, "m2"), 120000.0 / 425.0, TOL_N);
    close(
        "hinge y (N)",
        joint(&c, &sol, "hinge")[1],
        100.0 - 135000.0 / 425.0,
        TOL_N,
    );
}

#[test]
fn param_and_const() {
    // g_body = 75 kg is a const; trunk_flexion a param, 0 by default and
    // changed like `--set trunk_flexion=30deg`. The trunk's weight
    // W = 75 × 9.81 = 735.75 N acts at Rz(-θ)(0, 0.3, 0) = (0.3 sin θ,
    // 0.3 cos θ); the erector pulls its back point Rz(-θ)(-0.1, 0, 0) =
    // (-0.1 cos θ, 0.1 sin θ) straight down, so 0.1 cos θ f = 0.3 sin θ W,
    // f = 3 W tan θ: 0 at θ = 0, 1274.3637 N at 30 deg; the lumbar joint
    // carries W + f upwards.
    let c = compile_fixture("param_const.pelv", &[SNIPPET_PARAM_CONST]);
    let n = numbers_at(&c, &[]);
    close(
        "g_body (kg)",
        const_value(&c, &n, "g_body"),
        75.0,
        TOL_EXACT,
    );
    let p = param(&c, "trunk_flexion");
    close("trunk_flexion default", n.env.params[p.idx()], 0.0, 0.0);
    let w = 75.0 * 9.81;
    let sol = solve(&c);
    close(
        "erector at 0 deg (N)",
        force(&c, &sol, "erector"),
        0.0,
        TOL_N,
    );
    close_n(
        "lumbar at 0 deg (N)",
        &joint(&c, &sol, "lumbar"),
        &[0.0, w, 0.0],
        TOL_N,
    );
    let set = pelv::study::parse_set(&c.model, "trunk_flexion=30deg").unwrap();
    let sol = solve_at(&c, &[set]);
    close(
        "trunk_flexion set (rad)",
        sol.params[p.idx()],
        deg(30.0),
        1e-15,
    );
    let f = 3.0 * w * deg(30.0).tan();
    close(
        "erector at 30 deg (N)",
        force(&c, &sol, "erector"),
        f,
        TOL_STUDY_N,
    );
    close_n(
        "lumbar at 30 deg (N)",
        &joint(&c, &sol, "lumbar"),
        &[0.0, w + f, 0.0],
        TOL_STUDY_N,
    );
}

#[test]
fn link_pose_points_and_fixed_mass() {
    // The design's pelvis: parent ground, origin 0, turned by -hip_flexion
    // (90 deg in the fixture) about z, point hip_r at (0, 0, 85) mm, a 40 kg
    // mass, fixed. Rz(-90°) maps x to -y and y to x, and keeps z, so hip_r is
    // at (0, 0, 0.085) m in the world. Being fixed, the pelvis gets no rows
    // and its 392.4 N weight acts on nothing: the only free body is hip_r.
    let c = compile_fixture("hip.pelv", &[SNIPPET_LINK]);
    let n = numbers_at(&c, &[]);
    let (pl, _) = c
        .model
        .links
        .iter()
        .find(|(_, l)| l.name == "pelvis")
        .unwrap();
    let pose = n.geo.pose(pl);
    let want_r = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    for (i, row) in want_r.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            close(&format!("pelvis R[{i}][{j}]"), pose.r[(i, j)], *v, 1e-15);
        }
    }
    let link = &c.model.links[pl];
    assert!(link.fixed);
    assert!(link.body.is_none(), "a fixed link belongs to no free body");
    let hip = &link.points.iter().find(|p| p.name == "hip_r").unwrap().pos;
    let loc = pelv::model::Loc {
        link: pl,
        pos: hip.clone(),
        name: None,
        span: pelv::Span::GENERATED,
    };
    let mut diags = Vec::new();
    let wp = n.geo.world(&loc, &n.env, &mut diags);
    close_n(
        "pelvis.hip_r in the world (m)",
        &[wp.x, wp.y, wp.z],
        &[0.0, 0.0, 0.085],
        1e-15,
    );
    let lay = c.layout.as_ref().unwrap();
    let names: Vec<&str> = lay
        .bodies
        .iter()
        .map(|b| c.model.bodies[*b].name.as_str())
        .collect();
    assert_eq!(names, ["hip_r"]);
    // hip_r's known load is the 100 N trunk load only: no trace of 392.4 N.
    close_n(
        "hip_r known (N, N*m)",
        &known(&c, &n, "hip_r"),
        &[0.0, -100.0, 0.0, 0.0, 0.0, -2.0],
        TOL_EXACT,
    );
}

#[test]
fn mass_on_a_free_link_adds_its_weight() {
    // The `mass 40 kg at (0, 300, 0) mm` line on a free pelvis turned by
    // -30 deg: W = 40 × 9.81 = 392.4 N down at Rz(-30°)(0, 0.3, 0) =
    // (0.15, 0.259808) m, so Fy = -392.4 N and Mz = 0.15 × -392.4 =
    // -58.86 N*m on the pelvis rows. The erector (straight down from
    // (-0.1 cos 30°, 0.1 sin 30°)) holds f = 3 W tan 30° = 679.6566 N and
    // the joint pushes up W + f.
    let c = compile_fixture("free_mass.pelv", &[SNIPPET_MASS_LINE]);
    let n = numbers_at(&c, &[]);
    let w = 40.0 * 9.81;
    close("W (N)", w, 392.4, 1e-12);
    close_n(
        "pelvis known (N, N*m)",
        &known(&c, &n, "pelvis"),
        &[0.0, -392.4, 0.0, 0.0, 0.0, -0.3 * deg(30.0).sin() * w],
        TOL_EXACT,
    );
    close("Mz (N*m)", known(&c, &n, "pelvis")[5], -58.86, 1e-9);
    // The erector's coefficient: (0, -1, 0) at (-0.1 cos 30°, 0.1 sin 30°).
    close_n(
        "erector on pelvis",
        &elem_coef(&c, &n, "erector", "pelvis"),
        &[0.0, -1.0, 0.0, 0.0, 0.0, 0.1 * deg(30.0).cos()],
        TOL_EXACT,
    );
    let sol = solve(&c);
    let f = 3.0 * w * deg(30.0).tan();
    close("erector (N)", force(&c, &sol, "erector"), f, TOL_STUDY_N);
    close_n(
        "sacroiliac (N)",
        &joint(&c, &sol, "sacroiliac"),
        &[0.0, w + f, 0.0],
        TOL_STUDY_N,
    );
}

#[test]
fn merge_sums_its_links_into_one_body() {
    // Seven links, one free body `upper_body` with rows upper_body.Fx ..
    // upper_body.Mz. Weights: thorax 30 kg at (0.02, 0.28, 0) m (its
    // origin is 6 × 30 mm up), L3 2 kg at (0.01, 0.06, 0) m: Fy = -32 ×
    // 9.81 = -313.92 N, Mz = -(0.02 × 294.3 + 0.01 × 19.62) = -6.0822 N*m.
    // The erector pulls (-0.05, 0.18, 0) straight down: 0.05 f = 6.0822,
    // f = 121.644 N; the joint pushes up 313.92 + 121.644 = 435.564 N.
    let c = compile_fixture("merge.pelv", &[SNIPPET_MERGE]);
    let lay = c.layout.as_ref().unwrap();
    assert_eq!(lay.bodies.len(), 1);
    let names: Vec<String> = (0..6).map(|r| lay.eq_row_name(&c.model, r)).collect();
    assert_eq!(
        names,
        [
            "upper_body.Fx",
            "upper_body.Fy",
            "upper_body.Fz",
            "upper_body.Mx",
            "upper_body.My",
            "upper_body.Mz"
        ]
    );
    let body = &c.model.bodies[lay.bodies[0]];
    let mut links: Vec<&str> = body
        .links
        .iter()
        .map(|l| c.model.links[*l].name.as_str())
        .collect();
    links.sort_unstable();
    assert_eq!(links, ["L1", "L2", "L3", "L4", "L5", "T12", "thorax"]);
    let n = numbers_at(&c, &[]);
    close_n(
        "upper_body known",
        &known(&c, &n, "upper_body"),
        &[0.0, -313.92, 0.0, 0.0, 0.0, -6.0822],
        TOL_EXACT,
    );
    let sol = solve(&c);
    close("erector (N)", force(&c, &sol, "erector"), 121.644, TOL_N);
    close_n(
        "L5_S1 (N)",
        &joint(&c, &sol, "L5_S1"),
        &[0.0, 435.564, 0.0],
        TOL_N,
    );
}

#[test]
fn load_on_a_merge_at_a_world_point() {
    // hand_weight: F = (0, -100, 0) N at (0.3, 0.45, 0) m and a moment
    // (0, 40, 0) N*m: on upper_body's rows F = (0, -100, 0) and
    // M = p × F + (0, 40, 0) = (0, 40, -30) N*m.
    // Muscles (moments about the joint at the origin, per N):
    // lat_r pulls (0, 0.18, 0.1) towards -x: (0, -0.1, 0.18);
    // erector pulls (-0.05, 0.18, 0) down: (0, 0, 0.05); rectus pulls
    // (0.05, 0.18, 0) down: (0, 0, -0.05). My: 40 = 0.1 f_lat, f_lat =
    // 400 N; Mz: -30 + 72 + 0.05 (f_e - f_r) = 0, f_r - f_e = 840, and the
    // smallest largest stress takes f_e = 0, f_r = 840 N (0.84 MPa).
    // The joint: -(F + lat + rectus) = (400, 940, 0) N.
    let c = compile_fixture("load.pelv", &[SNIPPET_LOAD, SNIPPET_MERGE]);
    let n = numbers_at(&c, &[]);
    close_n(
        "upper_body known",
        &known(&c, &n, "upper_body"),
        &[0.0, -100.0, 0.0, 0.0, 40.0, -30.0],
        TOL_EXACT,
    );
    close_n(
        "lat_r on upper_body",
        &elem_coef(&c, &n, "lat_r", "upper_body"),
        &[-1.0, 0.0, 0.0, 0.0, -0.1, 0.18],
        TOL_EXACT,
    );
    let sol = solve(&c);
    close("endurance (MPa)", sol.stages[0].objective, 0.84, TOL_MPA);
    close("lat_r (N)", force(&c, &sol, "lat_r"), 400.0, TOL_N);
    // The erector's zero is an LP zero met to the solver's accuracy on a
    // 840 N answer (measured 2.3e-6 N); the moment balance is exact.
    let (fe, fr) = (force(&c, &sol, "erector"), force(&c, &sol, "rectus"));
    close("erector (N)", fe, 0.0, TOL_STUDY_N);
    close("rectus (N)", fr, 840.0, TOL_STUDY_N);
    close("rectus - erector (N)", fr - fe, 840.0, TOL_N);
    let r = joint(&c, &sol, "L5_S1");
    close(
        "L5_S1 y - (erector + rectus) (N)",
        r[1] - fe - fr,
        100.0,
        TOL_N,
    );
    close_n(
        "L5_S1 (N)",
        &joint(&c, &sol, "L5_S1"),
        &[400.0, 940.0, 0.0],
        TOL_STUDY_N,
    );
}

#[test]
fn muscle_over_a_pulley_ligament_and_joint_axes() {
    // All points in z = 0 (world, m): L1.psoas P = (0.04, 0.3), pulley
    // R = hip_r.ramus_superior = (0.04, 0), T = femur_r.trochanter_minor =
    // (0.01, -0.04); S = sacrum point (-0.08, -0.06) (the sacrum's origin is
    // at z = -15 mm), U = hip_r.tuber_ischiadicum = (-0.05, -0.1).
    // psoas: e1 = (0, -1), e2 = (-0.6, -0.8); hip_r (the pulley's link) gets
    // -f e1 + f e2 = f (-0.6, 0.2) at R: Mz = 0.04 × 0.2 f = 0.008 f.
    // ligament S -> U: e = (0.6, -0.8); hip_r gets g (-0.6, 0.8) at U:
    // Mz = -0.05 × 0.8 g - (-0.1)(-0.6 g) = -0.1 g.
    // The 100 N load at x = load_x: Mz = -100 load_x.
    // - load_x = 20 mm: 0.008 f = 2, f = 250 N (250 / 750 mm2 = 1/3 MPa),
    //   g = 0; the reaction on hip_r (world) = -((-150, 50) + (0, -100)) =
    //   (150, 50, 0) N;
    // - load_x = -20 mm: -0.1 g = -2, g = 20 N, f = 0; reaction =
    //   -((-12, 16) + (0, -100)) = (12, 84, 0) N.
    // Along the pelvis axes (x_p = world -y, y_p = world +x, z_p = z):
    // (-50, 150, 0) and (-84, 12, 0); `bound hip_r.y >= 0` holds.
    let c = compile_fixture(
        "hip.pelv",
        &[SNIPPET_MUSCLE_LIGAMENT, SNIPPET_JOINT, SNIPPET_JOINT_BOUND],
    );
    let n = numbers_at(&c, &[]);
    close_n(
        "psoas on hip_r",
        &elem_coef(&c, &n, "psoas_r", "hip_r"),
        &[-0.6, 0.2, 0.0, 0.0, 0.0, 0.008],
        TOL_EXACT,
    );
    close_n(
        "sacrotuberous on hip_r",
        &elem_coef(&c, &n, "sacrotuberous_r", "hip_r"),
        &[-0.6, 0.8, 0.0, 0.0, 0.0, -0.1],
        TOL_EXACT,
    );
    let pts = path_world(&c, &n, "sacrotuberous_r");
    close_n("sacrum point (m)", &pts[0], &[-0.08, -0.06, 0.0], 1e-15);

    let sol = solve(&c);
    close("psoas (N)", force(&c, &sol, "psoas_r"), 250.0, TOL_N);
    close(
        "psoas (MPa)",
        stress(&c, &sol, "psoas_r"),
        1.0 / 3.0,
        TOL_MPA,
    );
    close(
        "sacrotuberous (N)",
        force(&c, &sol, "sacrotuberous_r"),
        0.0,
        TOL_N,
    );
    assert!(sol.stresses[elem_idx(&c, "sacrotuberous_r")].is_none());
    close_n(
        "hip_r along the pelvis axes (N)",
        &joint(&c, &sol, "hip_r"),
        &[-50.0, 150.0, 0.0],
        TOL_N,
    );

    let sol = solve_at(&c, &[(param(&c, "load_x"), -0.02)]);
    close("psoas (N)", force(&c, &sol, "psoas_r"), 0.0, TOL_N);
    close(
        "sacrotuberous (N)",
        force(&c, &sol, "sacrotuberous_r"),
        20.0,
        TOL_N,
    );
    close_n(
        "hip_r along the pelvis axes (N)",
        &joint(&c, &sol, "hip_r"),
        &[-84.0, 12.0, 0.0],
        TOL_N,
    );
}

#[test]
fn couples_hold_in_the_solution() {
    // Four vertical muscles of 100 mm2 at x = 0.05, 0.10, 0.15, 0.20 m:
    // with g = f(glut a) = f(glut b), f(add a) = a / 2, f(add b) = a:
    // 0.15 g + (0.075 + 0.2) a = 30. min 2 g² + 1.25 a²: 4 g = 0.15 λ,
    // 2.5 a = 0.275 λ, so g = 0.0375 λ, a = 0.11 λ and λ = 30 / 0.035875.
    let c = compile_fixture("couple.pelv", &[SNIPPET_COUPLE]);
    assert_eq!(c.model.couples.len(), 2);
    let sol = solve(&c);
    let lambda = 30.0 / 0.035875;
    let (g, a) = (0.0375 * lambda, 0.11 * lambda);
    let fa = force(&c, &sol, "glut_max_sup_a_r");
    let fb = force(&c, &sol, "glut_max_sup_b_r");
    let aa = force(&c, &sol, "adductor_a_r");
    let ab = force(&c, &sol, "adductor_b_r");
    close("glut a = glut b (N)", fa - fb, 0.0, TOL_N);
    close("adductor a = 0.5 adductor b (N)", aa - 0.5 * ab, 0.0, TOL_N);
    close("glut a (N)", fa, g, TOL_N);
    close("adductor b (N)", ab, a, TOL_N);
    close(
        "objective (MPa²)",
        sol.stages[0].objective,
        (2.0 * g * g + 1.25 * a * a) / 1e4,
        TOL_MPA,
    );
}

#[test]
fn bounds_hold_in_the_solution() {
    // A beam hinged at the origin (hip_r), symphysis at x = 0.2 m switched
    // off by `== 0 N`, an upward 100 N load at 0.3 m (Mz = +30 N*m), muscles
    // pulling down: glut_max_sup_l (300 mm2) at 0.1, glut_med_l (100 mm2) at
    // 0.05, int_obl_l (100 mm2) behind at -0.05, held at 0.05 MPa = 5 N:
    // 0.1 f_g + 0.05 f_m = 30 + 0.05 × 5 = 30.25. Unbounded, one stress
    // s = 30.25 / 35 would put the gluteus at 259.3 N > 250, so it sits at
    // 250 N and f_m = (30.25 - 25) / 0.05 = 105 N: max stress 1.05 MPa.
    // The hinge: 360 - 100 = 260 N up on the beam (y >= 0 holds).
    let c = compile_fixture("bounds.pelv", &[SNIPPET_BOUND]);
    assert_eq!(c.model.bounds.len(), 4);
    assert_eq!(c.model.bounds[2].targets.len(), 3, "symphysis: x, y, z");
    let sol = solve(&c);
    close("endurance (MPa)", sol.stages[0].objective, 1.05, TOL_MPA);
    close(
        "glut_max_sup_l (N)",
        force(&c, &sol, "glut_max_sup_l"),
        250.0,
        TOL_N,
    );
    close(
        "glut_med_l (N)",
        force(&c, &sol, "glut_med_l"),
        105.0,
        TOL_N,
    );
    close(
        "int_obl_l (MPa)",
        stress(&c, &sol, "int_obl_l"),
        0.05,
        TOL_MPA,
    );
    close_n(
        "symphysis (N)",
        &joint(&c, &sol, "symphysis"),
        &[0.0; 3],
        TOL_N,
    );
    close_n(
        "hip_r (N)",
        &joint(&c, &sol, "hip_r"),
        &[0.0, 260.0, 0.0],
        TOL_N,
    );
    // Without the symphysis bound the second joint could carry the load
    // with no muscle at all: the bound is what makes the muscles work.
    let text = fixture("bounds.pelv").replace("bound symphysis == 0 N", "");
    let free = compile_clean("bounds_free", &text);
    let s = solve(&free);
    close(
        "endurance without it (MPa)",
        s.stages[0].objective,
        0.05,
        TOL_MPA,
    );
}

#[test]
fn selectors_select() {
    // `[a, b, glut_*]` is a, b and both gluteals; `muscles - psoas_*` every
    // muscle but the two psoas; `ligaments` the ligament; `joints.z` the
    // hinge's z component. Hand calculation of the stage: the psoas and the
    // ligament cost nothing, so they sit at their caps (10 N, 10 N, 20 N)
    // and balance 0.25 × 10 + 0.3 × 10 + 0.35 × 20 = 12.5 of the 30 N*m;
    // the rest, 17.5, goes to min Σ s² over moments per MPa c = (5, 20, 45,
    // 80) (pcsa 100..400 mm2 at 0.05..0.2 m): s = 17.5 c / Σc², Σc² = 8850,
    // objective 17.5² / 8850 MPa².
    let c = compile_fixture("selectors.pelv", &SNIPPET_SELECTORS);
    let names = |ids: &mut dyn Iterator<Item = usize>| -> Vec<String> {
        let mut v: Vec<String> = ids
            .map(|i| c.model.elements[pelv::model::ElemId::new(i)].name.clone())
            .collect();
        v.sort();
        v
    };
    let of_bound = |k: usize| -> Vec<usize> {
        c.model.bounds[k]
            .targets
            .iter()
            .filter_map(|t| match t {
                pelv::model::Target::Force(e) => Some(e.idx()),
                _ => None,
            })
            .collect()
    };
    assert_eq!(
        names(&mut of_bound(0).into_iter()),
        ["a", "b", "glut_max_l", "glut_med_l"]
    );
    assert_eq!(names(&mut of_bound(1).into_iter()), ["psoas_l", "psoas_r"]);
    assert_eq!(names(&mut of_bound(2).into_iter()), ["lig"]);
    assert_eq!(
        c.model.bounds[3].targets,
        [pelv::model::Target::JointComp(pelv::model::JointId(0), 2)]
    );
    let stage = c.model.stages.values().next().unwrap();
    assert_eq!(
        names(&mut stage.objective.elems.iter().map(|e| e.idx())),
        ["a", "b", "glut_max_l", "glut_med_l"]
    );

    let sol = solve(&c);
    close(
        "objective (MPa²)",
        sol.stages[0].objective,
        17.5 * 17.5 / 8850.0,
        TOL_MPA,
    );
    for (name, ci) in [
        ("a", 5.0),
        ("b", 20.0),
        ("glut_max_l", 45.0),
        ("glut_med_l", 80.0),
    ] {
        close(
            &format!("{name} (MPa)"),
            stress(&c, &sol, name),
            17.5 * ci / 8850.0,
            TOL_MPA,
        );
    }
    close("psoas_l (N)", force(&c, &sol, "psoas_l"), 10.0, TOL_N);
    close("psoas_r (N)", force(&c, &sol, "psoas_r"), 10.0, TOL_N);
    close("lig (N)", force(&c, &sol, "lig"), 20.0, TOL_N);
}

/// The study's hand calculation at one posture: (glut, erector) in N.
/// The trunk turns by -(h + t) about the joint at the origin and the
/// pelvis by -h; a muscle from pelvis point G to trunk point T pulls T
/// along (G - T)/|G - T| with moment (T × (G - T)).z / |G - T| per N. The
/// trunk's weight W = 0.5 m × 9.81 N acts at Rz(-(h + t))(0, 0.3): both
/// muscles (500 mm2) share one stress s with s × 500 (m1 + m2) = 0.3 W
/// sin(h + t), unless the glut would pass its cap: then it holds the cap
/// and the erector the rest.
fn study_hand(t: f64, h: f64, mass: f64, cap: Option<f64>) -> (f64, f64) {
    let arm = |g: [f64; 2], tl: [f64; 2]| {
        let g = rz(-h, g);
        let tp = rz(-(h + t), tl);
        let d = [g[0] - tp[0], g[1] - tp[1]];
        let len = d[0].hypot(d[1]);
        (tp[0] * d[1] - tp[1] * d[0]) / len
    };
    let m1 = arm([-0.06, -0.1], [-0.06, 0.0]);
    let m2 = arm([-0.3, -0.05], [-0.04, 0.2]);
    assert!(m1 > 0.0 && m2 > 0.0, "both muscles extend at t = {t}");
    let need = 0.3 * (h + t).sin() * 0.5 * mass * 9.81;
    let f = need / (m1 + m2);
    match cap {
        Some(c) if f > c => (c, (need - c * m1) / m2),
        _ => (f, f),
    }
}

#[test]
fn study_flexion_runs_31_postures() {
    // sweep 0..60 deg step 2 deg: 31 postures; body_mass set to 70 kg (the
    // default is 75); the study's bound caps the gluteus at 250 N, reached
    // from 28 deg on.
    let c = compile_fixture("study.pelv", &[SNIPPET_STUDY]);
    let st = c.model.study_by_name("flexion").unwrap();
    assert_eq!(st.sweeps.len(), 1);
    assert_eq!(st.sweeps[0].values.len(), 31);
    close(
        "last posture (rad)",
        st.sweeps[0].values[30],
        deg(60.0),
        1e-12,
    );
    let lay = c.layout.as_ref().unwrap();
    let run = pelv::study::run_study(&c.model, lay, st, &[], true, &|| {});
    assert_eq!(run.solutions.len(), 31);
    let (tp, mp, hp) = (
        param(&c, "trunk_flexion"),
        param(&c, "body_mass"),
        param(&c, "hip_flexion"),
    );
    let mut capped = 0;
    for (i, r) in run.solutions.iter().enumerate() {
        let sol = r
            .as_ref()
            .unwrap_or_else(|f| panic!("posture {i}: {:?}", f.diags));
        assert_eq!(sol.stages[0].status, "solved");
        let t = deg(2.0 * i as f64);
        close("trunk_flexion (rad)", sol.params[tp.idx()], t, 1e-12);
        close("body_mass (kg)", sol.params[mp.idx()], 70.0, 0.0);
        close("hip_flexion (rad)", sol.params[hp.idx()], 0.0, 0.0);
        let (g, e) = study_hand(t, 0.0, 70.0, Some(250.0));
        let fg = force(&c, sol, "glut_max_sup_l");
        assert!(fg <= 250.0 + TOL_STUDY_N, "posture {i}: glut {fg} N");
        close(&format!("glut at {i}"), fg, g, TOL_STUDY_N);
        close(
            &format!("erector at {i}"),
            force(&c, sol, "erector_l"),
            e,
            TOL_STUDY_N,
        );
        if g >= 250.0 {
            capped += 1;
        }
        assert!(sol.residual < 1e-6, "residual {}", sol.residual);
    }
    assert_eq!(capped, 17, "the cap binds from 28 deg to 60 deg");
}

#[test]
fn study_set_of_an_expression_and_const_of_params() {
    // `set hip_flexion = 0.4 * trunk_flexion` at trunk 0, 30, 60 deg gives
    // hip 0, 12, 24 deg; the const lean = trunk + hip follows (0, 42, 84
    // deg) and trunk_mass = 0.5 × body_mass = 37.5 kg. The forces follow the
    // hand calculation with both rotations.
    let text = fixture("study.pelv");
    assert_holds("study.pelv", &text, SNIPPET_STUDY_SET);
    let c = compile_clean("study.pelv", &text);
    let st = c.model.study_by_name("flexion_hip").unwrap();
    let lay = c.layout.as_ref().unwrap();
    let run = pelv::study::run_study(&c.model, lay, st, &[], true, &|| {});
    assert_eq!(run.solutions.len(), 3);
    let (tp, hp) = (param(&c, "trunk_flexion"), param(&c, "hip_flexion"));
    for (i, r) in run.solutions.iter().enumerate() {
        let sol = r.as_ref().unwrap();
        let t = deg(30.0 * i as f64);
        close("trunk_flexion (rad)", sol.params[tp.idx()], t, 1e-12);
        close("hip_flexion (rad)", sol.params[hp.idx()], 0.4 * t, 1e-12);
        let (g, e) = study_hand(t, 0.4 * t, 75.0, None);
        close(
            &format!("glut at {i}"),
            force(&c, sol, "glut_max_sup_l"),
            g,
            TOL_STUDY_N,
        );
        close(
            &format!("erector at {i}"),
            force(&c, sol, "erector_l"),
            e,
            TOL_STUDY_N,
        );
        let post = &pelv::study::postures(st, &[])[i];
        let mut diags = Vec::new();
        let env = pelv::study::posture_env(&c.model, Some(st), post, &mut diags);
        assert!(diags.is_empty());
        let n = pelv::lower::numbers(&c.model, lay, env, &mut diags);
        close("lean (rad)", const_value(&c, &n, "lean"), 1.4 * t, 1e-12);
        close(
            "trunk_mass (kg)",
            const_value(&c, &n, "trunk_mass"),
            37.5,
            1e-12,
        );
    }
}

/// Reads imports from the fixture directory.
struct FsLoader(PathBuf);

impl pelv::resolve::Loader for FsLoader {
    fn load(&mut self, path: &str) -> Result<String, String> {
        std::fs::read_to_string(self.0.join(path)).map_err(|e| e.to_string())
    }
}

#[test]
fn import_merges_a_library_and_a_study_overrides_it() {
    // The library is the worked beam with its load as a param; the main
    // file adds the stages, so the default posture gives the worked
    // numbers. The study sweeps the imported load_n to 200 N and caps m2 at
    // 300 N: endurance then keeps m2 at its cap (3 MPa) and m1 at
    // (60 - 30) / 0.05 = 600 N (6 MPa); synergy (max <= 6.6 MPa) would put
    // m2 at 4.8 MPa, so it stays at 300 N, m1 at 600 N, 36 + 9 = 45 MPa².
    let dir = fixture_path("import");
    let main = std::fs::read_to_string(dir.join("models/main.pelv")).unwrap();
    assert_holds("import/models/main.pelv", &main, SNIPPET_IMPORT);
    let c = pelv::compile("models/main.pelv", &mut FsLoader(dir.clone()));
    assert!(c.diags.is_empty(), "{:#?}", c.diags);
    assert!(Path::new(&dir.join("lib-models/pelvis/pelvis.pelv")).exists());
    let sol = solve(&c);
    close("endurance (MPa)", sol.stages[0].objective, 2.0, TOL_MPA);
    close("synergy (MPa²)", sol.stages[1].objective, 7.4, TOL_MPA);
    close("m1 (N)", force(&c, &sol, "m1"), 160.0, TOL_N);
    close("m2 (N)", force(&c, &sol, "m2"), 220.0, TOL_N);
    close("hinge y (N)", joint(&c, &sol, "hinge")[1], -280.0, TOL_N);

    let st = c.model.study_by_name("heavier").unwrap();
    let run = pelv::study::run_study(&c.model, c.layout.as_ref().unwrap(), st, &[], true, &|| {});
    let light = run.solutions[0].as_ref().unwrap();
    close("m1 at 100 N (N)", force(&c, light, "m1"), 160.0, TOL_N);
    close("m2 at 100 N (N)", force(&c, light, "m2"), 220.0, TOL_N);
    let heavy = run.solutions[1].as_ref().unwrap();
    close(
        "endurance at 200 N",
        heavy.stages[0].objective,
        6.0,
        TOL_MPA,
    );
    close("synergy at 200 N", heavy.stages[1].objective, 45.0, 1e-5);
    close(
        "m1 at 200 N (N)",
        force(&c, heavy, "m1"),
        600.0,
        TOL_STUDY_N,
    );
    close(
        "m2 at 200 N (N)",
        force(&c, heavy, "m2"),
        300.0,
        TOL_STUDY_N,
    );

    // The same through the binary, which reads the import from disk.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pelv"))
        .args(["solve", "--format", "json"])
        .arg(dir.join("models/main.pelv"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    close(
        "synergy via the CLI",
        v["stages"][1]["objective"].as_f64().unwrap(),
        7.4,
        TOL_MPA,
    );
}

/// The mirror image through the plane z = 0 of a polar vector.
fn mirror_polar(v: [f64; 3]) -> [f64; 3] {
    [v[0], v[1], -v[2]]
}

/// The mirror image of a wrench (force, moment): the moment is axial.
fn mirror_wrench(w: [f64; 6]) -> [f64; 6] {
    [w[0], w[1], -w[2], -w[3], -w[4], w[5]]
}

#[test]
fn mirror_makes_the_left_copy() {
    // Every `_r` item has an `_l` copy: positions with z negated, rotations
    // about x and y negated, so every world point of the left side is the
    // mirror image (x, y, -z) of its right twin, every element's wrench per
    // N the mirror image (forces polar, moments axial) and the load's known
    // wrench too. The solution is then symmetric: equal tensions, and the
    // reactions (world axes) mirrored.
    let text = fixture("mirror.pelv");
    let (head, tail) = SNIPPET_MIRROR.split_once("...").unwrap();
    assert!(
        text.lines()
            .any(|l| l.starts_with(head) && l.ends_with(tail)),
        "mirror.pelv must hold `{SNIPPET_MIRROR}` with its `...` written out"
    );
    let c = compile_clean("mirror.pelv", &text);
    let n = numbers_at(&c, &[]);
    let pairs = ["iliacus", "mz_p", "mz_n", "mx_p", "mx_n", "my_p", "my_n"];
    for p in pairs {
        let (r, l) = (format!("{p}_r"), format!("{p}_l"));
        let (pr, pl) = (path_world(&c, &n, &r), path_world(&c, &n, &l));
        for (a, b) in pr.iter().zip(&pl) {
            close_n(&format!("{l} point"), b, &mirror_polar(*a), 1e-12);
        }
        // Not trivially symmetric: the right side's points are off z = 0.
        assert!(pr.iter().any(|a| a[2].abs() > 1e-3), "{r}: {pr:?}");
        close_n(
            &format!("{l} on femur_l"),
            &elem_coef(&c, &n, &l, "femur_l"),
            &mirror_wrench(elem_coef(&c, &n, &r, "femur_r")),
            1e-12,
        );
        assert_eq!(
            c.model.elements[pelv::model::ElemId::new(elem_idx(&c, &l))].pcsa,
            c.model.elements[pelv::model::ElemId::new(elem_idx(&c, &r))].pcsa
        );
    }
    let kr = known(&c, &n, "femur_r");
    // The right load as written: F = (10, -50, 20) N at Rθ(0, -0.4, 0) +
    // (0, 0, 0.085), plus (1, 2, 3) N*m; only its z-free parts are obvious,
    // so check the force and the pure-moment part through the left copy.
    close_n(
        "femur_r force (N)",
        &kr[..3],
        &[10.0, -50.0, 20.0],
        TOL_EXACT,
    );
    let kl = known(&c, &n, "femur_l");
    close_n("femur_l known", &kl, &mirror_wrench(kr), 1e-12);
    let sol = solve(&c);
    for p in pairs {
        let (fr, fl) = (
            force(&c, &sol, &format!("{p}_r")),
            force(&c, &sol, &format!("{p}_l")),
        );
        close(&format!("{p}: left = right (N)"), fl, fr, TOL_N);
    }
    assert!(force(&c, &sol, "iliacus_r") > 1.0, "the iliacus works");
    close_n(
        "hip_l = mirrored hip_r (N)",
        &joint(&c, &sol, "hip_l"),
        &mirror_polar(joint(&c, &sol, "hip_r")),
        TOL_N,
    );
    assert!(joint(&c, &sol, "hip_r")[2].abs() > 1.0);
}

/// Every fixture, as a user would run it.
const FIXTURES: [&str; 14] = [
    "worked.pelv",
    "stage.pelv",
    "objectives.pelv",
    "param_const.pelv",
    "hip.pelv",
    "free_mass.pelv",
    "merge.pelv",
    "load.pelv",
    "couple.pelv",
    "bounds.pelv",
    "selectors.pelv",
    "study.pelv",
    "mirror.pelv",
    "import/models/main.pelv",
];

fn pelv_cli(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pelv"))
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

#[test]
fn every_fixture_checks_and_solves_through_the_cli() {
    // `pelv check` exits 0 with only its summary, `pelv solve` exits 0
    // with a residual below 1e-6; `pelv run --study flexion` prints a
    // header and 31 rows, all solved.
    let mut listed: Vec<String> = std::fs::read_dir(fixture_path(""))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".pelv"))
        .collect();
    listed.push("import/models/main.pelv".into());
    listed.sort();
    let mut want: Vec<String> = FIXTURES.iter().map(|s| s.to_string()).collect();
    want.sort();
    assert_eq!(listed, want, "every fixture is in FIXTURES");
    for f in FIXTURES {
        let path = format!("tests/fixtures/design/{f}");
        // `check` prints its one-line summary on stderr, and nothing else.
        let (code, _, err) = pelv_cli(&["check", &path]);
        assert_eq!(code, 0, "pelv check {f}: {err}");
        assert!(
            err.starts_with("ok: ") && err.lines().count() == 1,
            "pelv check {f}: {err}"
        );
        let (code, out, err) = pelv_cli(&["solve", &path, "--format", "json"]);
        assert_eq!((code, err.as_str()), (0, ""), "pelv solve {f}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let r = v["equilibrium_residual_n"].as_f64().unwrap();
        assert!(r < 1e-6, "{f}: residual {r}");
    }
    let (code, out, err) = pelv_cli(&[
        "run",
        "tests/fixtures/design/study.pelv",
        "--study",
        "flexion",
        "--format",
        "csv",
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 32, "{out}");
    assert!(lines[1..].iter().all(|l| l.ends_with(",solved")), "{out}");
}

// ------------------------------------------------------------ review

/// The worked example's beam, hinge and muscles, without load or stages.
const BEAM: &str = "
link beam { origin (0, 0, 0) m }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
muscle m2 { path ground (0.10, 0.2, 0) m -> beam (0.10, 0, 0) m  pcsa 100 mm2 }
";

#[test]
fn review_element_inside_one_merge_acts_on_nothing() {
    // A muscle from L5 to the thorax, both in `upper_body`: segment e from
    // a to b gives +e at a and -e at b to the same body, whose sum is 0 and
    // whose moment is (a - b) × e = 0. Its coefficients are all zero, and
    // the other numbers are those without it: the 100 N load at 0.02 m
    // (Mz = -2 N*m) is held by the erector alone, 0.05 f = 2, f = 40 N.
    // pelv warns about it (W0005) and about nothing else.
    let c = pelv::compile_str(
        "internal",
        "
link sacrum { fixed }
link L5 { origin (0, 0, 0) mm }
link thorax { parent L5  origin (0, 200, 0) mm }
merge upper_body = thorax + L5
joint L5_S1 between sacrum and L5 at L5 (0, 0, 0) mm
muscle erector { path sacrum (-50, -50, 0) mm -> thorax (-50, 0, 0) mm  pcsa 10 cm2 }
muscle internal { path L5 (30, 0, 0) mm -> thorax (30, 50, 0) mm  pcsa 10 cm2 }
load w { on upper_body at thorax (20, 0, 0) mm  force (0, -100, 0) N }
stage s { minimize sum(stress(muscles)^2) }
",
    );
    let codes: Vec<&str> = c.diags.iter().map(|d| d.code).collect();
    assert_eq!(codes, ["W0005"], "{:#?}", c.diags);
    let n = numbers_at(&c, &[]);
    close_n(
        "internal on upper_body",
        &elem_coef(&c, &n, "internal", "upper_body"),
        &[0.0; 6],
        1e-15,
    );
    let sol = solve(&c);
    close("erector (N)", force(&c, &sol, "erector"), 40.0, TOL_N);
    // Zero only because the objective charges it; under a `max(...)`
    // objective its tension is anything in [0, max] (no row sees it) and
    // the solver reports some value there, hence W0005.
    close("internal (MPa)", stress(&c, &sol, "internal"), 0.0, 1e-3);
    close_n(
        "L5_S1 (N)",
        &joint(&c, &sol, "L5_S1"),
        &[0.0, 140.0, 0.0],
        TOL_N,
    );
}

#[test]
fn review_load_at_a_point_of_another_moving_link() {
    // The load acts on the beam at a point written in `tip`, a fixed
    // (kinematic) child of the beam at (0.3, 0, 0) m turned 90 deg about z:
    // tip (0, -0.1, 0) m is Rz(90°)(0, -0.1, 0) = (0.1, 0, 0) from the tip,
    // so (0.4, 0, 0) m in the world and Mz = 0.4 × -100 = -40 N*m. The
    // muscles share one stress: 5 s + 10 s = 40, s = 8/3 MPa.
    let c = compile_clean(
        "load_elsewhere",
        &format!(
            "{BEAM}
link tip {{ parent beam  origin (0.3, 0, 0) m  rotate z by 90 deg  fixed }}
load weight {{ on beam at tip (0, -0.1, 0) m  force (0, -100, 0) N }}
stage s {{ minimize max(stress(muscles)) }}
"
        ),
    );
    let n = numbers_at(&c, &[]);
    close_n(
        "beam known",
        &known(&c, &n, "beam"),
        &[0.0, -100.0, 0.0, 0.0, 0.0, -40.0],
        TOL_EXACT,
    );
    let sol = solve(&c);
    close("stress (MPa)", sol.stages[0].objective, 8.0 / 3.0, TOL_MPA);
    close("m1 (N)", force(&c, &sol, "m1"), 800.0 / 3.0, TOL_N);
}

#[test]
fn review_two_free_links_and_the_joint_sign() {
    // beam1 hinged to the ground at the origin; beam2 hinged to beam1 at
    // x = 0.2 m (elbow: the force beam1 exerts on beam2); a 100 N load on
    // beam2 at 0.3 m. mb runs from beam1 (0.25, 0.1) to beam2 (0.25, 0):
    // on beam2, 0.05 f = 0.1 × 100, f = 200 N, so the elbow gives beam2
    // (0, -100, 0). beam1 gets -(0, -100) at 0.2 and the muscle's other end,
    // (0, -200) at (0.25, 0.1): Mz = 20 - 50 = -30, held by m1 at 0.1 m:
    // f1 = 300 N; the hinge gives beam1 -(100 - 200 + 300) = -200 N.
    let c = compile_clean(
        "two_links",
        "
link beam1 { }
link beam2 { }
joint hinge between ground and beam1 at beam1 (0, 0, 0) m
joint elbow between beam1 and beam2 at beam2 (0.2, 0, 0) m
muscle m1 { path ground (0.1, 0.2, 0) m -> beam1 (0.1, 0, 0) m  pcsa 100 mm2 }
muscle mb { path beam1 (0.25, 0.1, 0) m -> beam2 (0.25, 0, 0) m  pcsa 100 mm2 }
load weight { on beam2 at beam2 (0.3, 0, 0) m  force (0, -100, 0) N }
stage s { minimize max(stress(muscles)) }
",
    );
    let sol = solve(&c);
    close("mb (N)", force(&c, &sol, "mb"), 200.0, TOL_N);
    close("m1 (N)", force(&c, &sol, "m1"), 300.0, TOL_N);
    close_n(
        "elbow (N)",
        &joint(&c, &sol, "elbow"),
        &[0.0, -100.0, 0.0],
        TOL_N,
    );
    close_n(
        "hinge (N)",
        &joint(&c, &sol, "hinge"),
        &[0.0, -200.0, 0.0],
        TOL_N,
    );
}

#[test]
fn review_custom_gravity_and_a_mass_on_a_fixed_link() {
    // gravity (1, -10, 2) m/s2 on 2 kg at (0.1, 0, 0) m of the free beam:
    // F = (2, -20, 4) N, M = p × F = (0, -0.1 × 4, 0.1 × -20) = (0, -0.4,
    // -2) N*m. The 50 kg on the fixed `base` has no equation and shows
    // nowhere.
    let c = compile_clean(
        "gravity",
        &format!(
            "{BEAM}
gravity (1, -10, 2) m/s2
link base {{ fixed  mass 50 kg at (0, 0, 0) mm }}
link beam_mass {{ parent base  fixed }}
link arm {{ mass 2 kg at (0.1, 0, 0) m }}
joint shoulder between ground and arm at arm (0, 0, 0) m
muscle ma {{ path ground (0.1, 0.2, 0) m -> arm (0.1, 0, 0) m  pcsa 100 mm2 }}
load weight {{ on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }}
stage s {{ minimize max(stress(muscles)) }}
"
        ),
    );
    let n = numbers_at(&c, &[]);
    close_n(
        "arm known",
        &known(&c, &n, "arm"),
        &[2.0, -20.0, 4.0, 0.0, -0.4, -2.0],
        TOL_EXACT,
    );
    close_n(
        "beam known",
        &known(&c, &n, "beam"),
        &[0.0, -100.0, 0.0, 0.0, 0.0, -30.0],
        TOL_EXACT,
    );
}

#[test]
fn review_couple_of_a_muscle_and_a_ligament() {
    // A ligament without pcsa at x = 0.2 m coupled to twice m1's tension:
    // 0.05 f1 + 0.1 f2 + 0.2 (2 f1) = 30; one stress s on both muscles
    // (100 mm2: f = 100 s): 45 s + 10 s = 30, s = 6/11 MPa, f1 = f2 =
    // 600/11 N, the ligament 1200/11 N. The couple holds in newtons
    // whatever the columns' scales (MPa for m1, N / f0 for the ligament).
    let c = compile_clean(
        "couple_mixed",
        &format!(
            "{BEAM}
ligament lig {{ path ground (0.2, 0.2, 0) m -> beam (0.2, 0, 0) m }}
couple lig = 2 * m1
load weight {{ on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }}
stage s {{ minimize max(stress(muscles)) }}
"
        ),
    );
    let sol = solve(&c);
    let (f1, g) = (force(&c, &sol, "m1"), force(&c, &sol, "lig"));
    close("lig - 2 m1 (N)", g - 2.0 * f1, 0.0, 1e-9);
    // This LP stops 1.5e-8 MPa above its optimum (measured; Clarabel's
    // relative gap tolerance is 1e-8), i.e. 1.5e-6 N on the muscles.
    close("m1 (N)", f1, 600.0 / 11.0, TOL_STUDY_N);
    close("m2 (N)", force(&c, &sol, "m2"), 600.0 / 11.0, TOL_STUDY_N);
    close("lig (N)", g, 1200.0 / 11.0, TOL_STUDY_N);
    // The other way round: m2 = 0.5 × lig (g), g <= 100 N. Moments:
    // 0.05 f1 + 0.1 (g / 2) + 0.2 g = 30, so f1 = 600 - 5 g, and the
    // largest of f1 and f2 = g / 2 falls with g up to g = 109 N: the cap.
    let c = compile_clean(
        "couple_mixed_2",
        &format!(
            "{BEAM}
ligament lig {{ path ground (0.2, 0.2, 0) m -> beam (0.2, 0, 0) m }}
couple m2 = 0.5 * lig
bound lig <= 100 N
load weight {{ on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }}
stage s {{ minimize max(stress(muscles)) }}
"
        ),
    );
    // lig at its cap 100 N (m2 = 50 N) balances 25 N*m, m1 the other 5:
    // 100 N, and the largest stress is 1 MPa.
    let sol = solve(&c);
    close("lig (N)", force(&c, &sol, "lig"), 100.0, TOL_N);
    close("m2 (N)", force(&c, &sol, "m2"), 50.0, TOL_N);
    close("m1 (N)", force(&c, &sol, "m1"), 100.0, TOL_N);
}

#[test]
fn review_rotations_are_about_the_links_own_axes_in_order() {
    // `rotate z by 90 deg` then `rotate x by 90 deg` about the moving axes:
    // R = Rz(90°) Rx(90°). Local (0, 1, 0) -> Rx: (0, 0, 1) -> Rz: (0, 0, 1);
    // about the world axes it would be (-1, 0, 0). A child's origin
    // (1, 0, 0) m is in the parent's frame: R (1, 0, 0) = (0, 1, 0).
    let c = compile_clean(
        "rotations",
        "
link a {
  rotate z by 90 deg
  rotate x by 90 deg
  point p (0, 1, 0) m
}
link b { parent a  origin (1, 0, 0) m  fixed }
joint ja between ground and a at a (0, 0, 0) m
muscle m { path b (0, 0, 0) m -> a.p  pcsa 100 mm2 }
stage s { minimize max(stress(muscles)) }
",
    );
    let n = numbers_at(&c, &[]);
    let pts = path_world(&c, &n, "m");
    close_n("b origin (m)", &pts[0], &[0.0, 1.0, 0.0], 1e-15);
    close_n("a.p (m)", &pts[1], &[0.0, 0.0, 1.0], 1e-15);
}

#[test]
fn review_units_and_expressions() {
    // Every unit of the design, in SI; precedence and associativity;
    // the functions with units.
    let c = compile_clean(
        "units",
        &format!(
            "{BEAM}
load weight {{ on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }}
stage s {{ minimize max(stress(muscles)) }}
const l1 = 12 mm
const l2 = 3 cm
const l3 = 2 m
const a1 = 90 deg
const a2 = 0.5 rad
const f1 = 2 kN
const f2 = 3 N
const m1_ = 4 N*m
const m2_ = 5 N*mm
const ar1 = 6 mm2
const ar2 = 7 cm2
const ar3 = 8 m2
const ms1 = 9 kg
const ms2 = 10 g
const s1 = 11 N/mm2
const s2 = 12 MPa
const s3 = 13 kPa
const s4 = 14 Pa
const g1 = 9.81 m/s2
const e1 = 2 + 3 * 4
const e2 = 8 - 3 - 2
const e3 = 12 / 3 / 2
const e4 = 2 * 3 ^ 2
const e5 = -2 ^ 2
const e6 = 2 ^ 3 ^ 2
const e7 = (1 + 2) * -(3 - 5)
const fn1 = sin(30 deg) + cos(60 deg) + tan(45 deg)
const fn2 = sqrt(16 mm2)
const fn3 = abs(-3 N) + min(1 N, 20 N, 5 N) + max(1 N, 20 N, 5 N)
const fn4 = (10 mm)^2
const fn5 = 1 N*m / (50 mm)
"
        ),
    );
    let n = numbers_at(&c, &[]);
    for (name, want) in [
        ("l1", 0.012),
        ("l2", 0.03),
        ("l3", 2.0),
        ("a1", PI / 2.0),
        ("a2", 0.5),
        ("f1", 2000.0),
        ("f2", 3.0),
        ("m1_", 4.0),
        ("m2_", 0.005),
        ("ar1", 6e-6),
        ("ar2", 7e-4),
        ("ar3", 8.0),
        ("ms1", 9.0),
        ("ms2", 0.01),
        ("s1", 11e6),
        ("s2", 12e6),
        ("s3", 13e3),
        ("s4", 14.0),
        ("g1", 9.81),
        ("e1", 14.0),
        ("e2", 3.0),
        ("e3", 2.0),
        ("e4", 18.0),
        ("e5", -4.0),
        ("e6", 512.0),
        ("e7", 6.0),
        ("fn1", 2.0),
        ("fn2", 0.004),
        ("fn3", 24.0),
        ("fn4", 1e-4),
        ("fn5", 20.0),
    ] {
        let got = const_value(&c, &n, name);
        close(name, got, want, 1e-12 * want.abs().max(1.0));
    }
}

#[test]
fn review_mirrored_bound_on_a_whole_joint() {
    // `bound hip_r <= 150 N` in a mirror bounds each component of hip_r
    // by 150 N; the copy for the left side must be its mirror image: x and
    // y <= 150 N, z >= -150 N (hip_l.z = -hip_r.z). Before the fix the copy
    // read `hip_l <= 150 N`, which capped hip_l.z (165.3 N in the free
    // solution) and broke the symmetry (hip_l z = 150 N, iliacus_l 216 N
    // against 188 N on the right).
    let text = fixture("mirror.pelv").replace(
        "  joint hip_r between pelvis and femur_r at femur_r.head\n",
        "  joint hip_r between pelvis and femur_r at femur_r.head\n  bound hip_r <= 150 N\n",
    );
    assert!(text.contains("bound hip_r <= 150 N"));
    let c = compile_clean("mirror_bound", &text);
    let free = solve(&compile_clean("mirror.pelv", &fixture("mirror.pelv")));
    let sol = solve(&c);
    let (r, l) = (joint(&c, &sol, "hip_r"), joint(&c, &sol, "hip_l"));
    close_n("hip_l = mirrored hip_r (N)", &l, &mirror_polar(r), TOL_N);
    // Not binding on either side: the answer is the unbounded one.
    close_n("hip_r (N)", &r, &free.joints[0], TOL_N);
    assert!(l[2] > 150.0, "hip_l.z = {}", l[2]);
    for p in ["iliacus", "mx_p", "my_n", "mz_n"] {
        close(
            p,
            force(&c, &sol, &format!("{p}_l")),
            force(&c, &sol, &format!("{p}_r")),
            TOL_N,
        );
    }
}

#[test]
fn review_mirrored_whole_joint_bound_that_binds() {
    // `bound hip_r >= -100 N` binds: the right's z is -165.3 N without it,
    // so it becomes -100 N; the copy must bound hip_l.z <= 100 N (it is
    // +165.3 N without it). Before the fix the copy read `hip_l >= -100 N`,
    // which left hip_l free and the sides unequal.
    let text = fixture("mirror.pelv").replace(
        "  joint hip_r between pelvis and femur_r at femur_r.head\n",
        "  joint hip_r between pelvis and femur_r at femur_r.head\n  bound hip_r >= -100 N\n",
    );
    let c = compile_clean("mirror_bound_binds", &text);
    let sol = solve(&c);
    let (r, l) = (joint(&c, &sol, "hip_r"), joint(&c, &sol, "hip_l"));
    close_n("hip_l = mirrored hip_r (N)", &l, &mirror_polar(r), TOL_N);
    // The bound binds on the right's z (-165 N free): z = -100 N.
    close("hip_r.z (N)", r[2], -100.0, TOL_N);
    for p in ["iliacus", "mx_p", "mx_n", "my_p", "my_n", "mz_p", "mz_n"] {
        close(
            p,
            force(&c, &sol, &format!("{p}_l")),
            force(&c, &sol, &format!("{p}_r")),
            TOL_N,
        );
    }
}

#[test]
fn review_mirrored_whole_joint_bounds_resolve_to_the_mirror_image() {
    // In the copy of a bound on a whole joint, x and y keep the comparison
    // and the value, z takes the other comparison and the negated value
    // (hip_l.z = -hip_r.z): `hip_r <= 150 N` gives hip_l.x, hip_l.y <=
    // 150 N and hip_l.z >= -150 N; `hip_r == 5 N` gives hip_l.z == -5 N.
    // The original side is as written.
    use pelv::model::{JointId, Target};
    use pelv::syntax::ast::Cmp;
    let text = fixture("mirror.pelv").replace(
        "  joint hip_r between pelvis and femur_r at femur_r.head\n",
        "  joint hip_r between pelvis and femur_r at femur_r.head\n  bound hip_r <= 150 N\n  bound hip_r == 5 N\n",
    );
    let c = compile_clean("mirror_bounds", &text);
    let env = pelv::eval::env_for(&c.model, &[], &mut Vec::new());
    let (r, l) = (JointId(0), JointId(1));
    assert_eq!(c.model.joints[l].name, "hip_l");
    let got: Vec<(Vec<Target>, Cmp, f64)> = c
        .model
        .bounds
        .iter()
        .map(|b| (b.targets.clone(), b.cmp, pelv::eval::eval(&b.rhs.e, &env)))
        .collect();
    let comps = |j: JointId, ks: &[u8]| -> Vec<Target> {
        ks.iter().map(|k| Target::JointComp(j, *k)).collect()
    };
    let want = vec![
        (comps(r, &[0, 1, 2]), Cmp::Le, 150.0),
        (comps(l, &[0, 1]), Cmp::Le, 150.0),
        (comps(l, &[2]), Cmp::Ge, -150.0),
        (comps(r, &[0, 1, 2]), Cmp::Eq, 5.0),
        (comps(l, &[0, 1]), Cmp::Eq, 5.0),
        (comps(l, &[2]), Cmp::Eq, -5.0),
    ];
    assert_eq!(got, want);
}

#[test]
fn review_equality_bound_with_a_negative_value() {
    // `bound hinge.y == -280 N` is the worked example's own answer, so the
    // model is unchanged: 160 N, 220 N, 7.4 MPa². The conflict check (E0311)
    // used to compare lower > upper × (1 + 1e-12) + 1e-12, which for a
    // negative upper bound lies below it: every `== v` with v < 0 conflicted
    // with itself. A real conflict is still found.
    let c = compile_clean(
        "eq_negative",
        &format!("{SNIPPET_WORKED}\nbound hinge.y == -280 N\n"),
    );
    let sol = solve(&c);
    close("synergy (MPa²)", sol.stages[1].objective, 7.4, TOL_MPA);
    close("m1 (N)", force(&c, &sol, "m1"), 160.0, TOL_N);
    close("hinge y (N)", joint(&c, &sol, "hinge")[1], -280.0, TOL_N);
    compile_clean(
        "eq_negative_pair",
        &format!("{SNIPPET_WORKED}\nbound hinge.y >= -280 N\nbound hinge.y <= -280 N\n"),
    );
    let bad = pelv::compile_str(
        "conflict",
        &format!("{SNIPPET_WORKED}\nbound hinge.y >= -279 N\nbound hinge.y <= -280 N\n"),
    );
    let codes: Vec<&str> = bad.diags.iter().map(|d| d.code).collect();
    assert_eq!(codes, ["E0311"], "{:#?}", bad.diags);
}

#[test]
fn review_param_default_cannot_use_a_const() {
    // Params are evaluated before consts (docs/language.md 5.1: a param's
    // default may use only params declared above it), so `param arm = k`
    // read NaN and failed later with E0204 "this evaluates to NaN" on the
    // default and on the load's vector. Now one E0101 on `k`.
    let text = "const k = 0.3 m
param arm = k
link beam { origin (0, 0, 0) m }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
load weight { on beam at beam (arm, 0, 0)  force (0, -100, 0) N }
stage s { minimize max(stress(muscles)) }
";
    let c = pelv::compile_str("param_const_default", text);
    assert_eq!(c.diags.len(), 1, "{:#?}", c.diags);
    let d = &c.diags[0];
    assert_eq!(d.code, "E0101");
    assert!(d.message.contains("const `k`"), "{}", d.message);
    let at = text.find("= k").unwrap() + 2;
    let span = d.labels[0].span;
    assert_eq!((span.start as usize, span.end as usize), (at, at + 1));
    // A const may use params and other consts in any order, as before.
    let ok = text.replace(
        "const k = 0.3 m\nparam arm = k",
        "param k = 0.3 m\nconst arm = k",
    );
    let c = compile_clean("const_of_param", &ok);
    let sol = solve(&c);
    close("m1 (N)", force(&c, &sol, "m1"), 600.0, TOL_N);
}

#[test]
fn review_sets_apply_in_order() {
    // docs/language.md (5.12): sets apply in order, each seeing the swept
    // values and the sets above it. With a swept to 10 deg, `set b = 2 * a`
    // gives b = 20 deg, and `set d = b` gives d = 20 deg. The beam turns by
    // d, so the load at (0.3, 0, 0) m on it sits at x = 0.3 cos 20 deg and
    // its moment is -100 N * 0.3 m * cos 20 deg = -28.1908 N*m.
    let c = compile_clean(
        "chained_sets",
        "
param a = 0 deg
param b = 0 deg
param d = 0 deg
link beam { rotate z by d }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
load weight { on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }
stage s { minimize max(stress(muscles)) }
study st { sweep a in [10 deg]  set b = 2 * a  set d = b }
",
    );
    let st = c.model.study_by_name("st").unwrap();
    let post = &pelv::study::postures(st, &[])[0];
    let mut diags = Vec::new();
    let env = pelv::study::posture_env(&c.model, Some(st), post, &mut diags);
    assert!(diags.is_empty(), "{diags:?}");
    close("a", env.params[param(&c, "a").idx()], deg(10.0), 1e-15);
    close("b", env.params[param(&c, "b").idx()], deg(20.0), 1e-15);
    close("d", env.params[param(&c, "d").idx()], deg(20.0), 1e-15);
    let lay = c.layout.as_ref().unwrap();
    let n = pelv::lower::numbers(&c.model, lay, env, &mut diags);
    close(
        "beam Mz (N*m)",
        known(&c, &n, "beam")[5],
        -30.0 * deg(20.0).cos(),
        TOL_EXACT,
    );
}

#[test]
fn review_stress_numbers_far_from_human_size() {
    // The worked example with the load × 1000 (100 kN): the stress columns
    // get another scale (s0), the numbers must not. Endurance 2000 MPa;
    // with `bound m2.stress <= 2100 MPa` synergy (max <= 2200 MPa) would
    // put m2 at 2400, so m2 = 2100 MPa (210 kN) and m1 = (30000 - 21000) /
    // 0.05 N = 180 kN (1800 MPa): 1800² + 2100² = 7.65e6 MPa².
    let big = SNIPPET_WORKED.replace("(0, -100, 0) N", "(0, -100, 0) kN");
    let c = compile_clean("big", &format!("{big}\nbound m2.stress <= 2100 MPa\n"));
    assert_ne!(c.layout.as_ref().unwrap().s0, 1e6, "another stress scale");
    let sol = solve(&c);
    close(
        "endurance (MPa)",
        sol.stages[0].objective,
        2000.0,
        1e-9 * 2000.0,
    );
    close(
        "synergy (MPa²)",
        sol.stages[1].objective,
        7.65e6,
        1e-8 * 7.65e6,
    );
    close("m1 (MPa)", stress(&c, &sol, "m1"), 1800.0, 1e-8 * 1800.0);
    close("m2 (MPa)", stress(&c, &sol, "m2"), 2100.0, 1e-8 * 2100.0);
    close("m2 (N)", force(&c, &sol, "m2"), 210000.0, 1e-8 * 210000.0);

    // And × 1e-5 (1 mN): endurance 2e-5 MPa, synergy 7.4e-10 MPa².
    let small = SNIPPET_WORKED.replace("(0, -100, 0) N", "(0, -0.001, 0) N");
    let c = compile_clean("small", &small);
    let sol = solve(&c);
    close(
        "endurance (MPa)",
        sol.stages[0].objective,
        2e-5,
        1e-6 * 2e-5,
    );
    close(
        "synergy (MPa²)",
        sol.stages[1].objective,
        7.4e-10,
        1e-6 * 7.4e-10,
    );
    close("m1 (N)", force(&c, &sol, "m1"), 1.6e-3, 1e-6 * 1.6e-3);
    close("m2 (N)", force(&c, &sol, "m2"), 2.2e-3, 1e-6 * 2.2e-3);
}
