//! A property test over random models: a free link at a random pose with a
//! joint to the ground, 6 to 20 muscles with random attachments and pcsa,
//! up to two bounded ligaments, a random load, moment and mass, and the
//! design's two stages (endurance, then synergy within 1.1 × endurance).
//! Half the models add a second free link (`arm`, a child of the first at a
//! random pose, with its own load) jointed to the first, and half of those
//! merge the two into one free body (with no elbow joint then: a joint
//! inside a merge is E0306). Each
//! model is generated as .pelv text and compiled like a user's file.
//!
//! Feasibility by construction: six of the muscles come in opposing pairs
//! about the joint, one pair per axis. Muscle k pulls at I = J + d e_a
//! towards G = I + s (±e_b + p) with (a, b, k) cyclic and |p| <= 0.3 √3 <
//! 0.52, so its moment about the joint is a positive multiple of
//! ±e_k + e_a × p. For any direction w, take k with the largest |w_k|; the
//! muscle of that sign has w · m >= |w_k| (1 - √3 × 0.52) > 0, so the six
//! moments positively span R³ and any load moment can be balanced with
//! tensions >= 0 (the joint takes the net force). Their ground ends are
//! written in a fixed link `base` that has the free link's pose, so this
//! holds whatever the pose. The arm has its own six pairs about its elbow
//! (from a fixed `arm_base` with the arm's pose): they balance any moment on
//! the arm, whose elbow passes its net force to the first link.
//!
//! Every case is one of: free (only the ligaments' caps), a stress cap on
//! one of the extra muscles (still feasible by the argument above), or
//! every muscle capped at 0 N, which cannot hold a load with a moment about
//! the joint and must end in E0501 (counted), never a wrong success.
//!
//! What each solved case must satisfy:
//! - every stage "solved" and the equilibrium residual, recomputed by pelv
//!   from the unscaled rows, at most 1e-6 × S, where S bounds the known
//!   loads' row values: S = (|F| + |F_arm| + m g)(1 + 1.2 m⁻¹ · 1 m) + |M|
//!   (points lie within 1.2 m of the origin);
//! - tensions >= 0 (stress >= -1e-6 MPa), ligaments within their bound;
//! - synergy's stresses within its stage bound 1.1 × endurance (relative
//!   1e-6 plus 1e-6 MPa), so the last stage's largest stress too, and within
//!   the case's cap; the largest stress of synergy's (feasible) answer is at
//!   least the endurance optimum (less 1e-6 MPa).
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use pelv::solve::{solve_posture, Solvers};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use std::fmt::Write;
use std::sync::atomic::{AtomicUsize, Ordering};

type V3 = [f64; 3];

#[derive(Clone, Debug)]
enum Variant {
    Free,
    /// Cap the stress (MPa) of extra muscle `idx % extras` (or nothing when
    /// there are no extras).
    CapExtra(usize, f64),
    /// `bound muscles <= 0 N`.
    CapAll,
}

#[derive(Clone, Debug)]
struct Case {
    origin: V3,
    /// (axis 0..3, angle in degrees), applied in order.
    rotations: Vec<(usize, f64)>,
    joint: V3,
    joint_axes_body: bool,
    /// Per axis k and sign: (d, s, p, pcsa mm2).
    paired: Vec<(f64, f64, V3, f64)>,
    /// (insertion in the link frame, origin, origin in the world frame?, pcsa).
    extras: Vec<(V3, V3, bool, f64)>,
    /// (insertion, origin in base's frame, cap N).
    ligaments: Vec<(V3, V3, f64)>,
    load_at: V3,
    force: V3,
    moment: Option<V3>,
    mass_kg: f64,
    arm: Option<Arm>,
    variant: Variant,
}

/// A second free link, child of `body`.
#[derive(Clone, Debug)]
struct Arm {
    origin: V3,
    rotations: Vec<(usize, f64)>,
    /// The elbow, in the arm's frame.
    joint: V3,
    /// 0: world axes, 1: body's, 2: arm's.
    axes: usize,
    paired: Vec<(f64, f64, V3, f64)>,
    load_at: V3,
    force: V3,
    merged: bool,
}

fn v3(lo: f64, hi: f64) -> impl Strategy<Value = V3> {
    proptest::array::uniform3(lo..hi)
}

fn case() -> impl Strategy<Value = Case> {
    let frame = (
        v3(-0.3, 0.3),
        prop::collection::vec((0usize..3, -90.0f64..90.0), 0..=3),
        v3(-0.05, 0.05),
        any::<bool>(),
    );
    let paired = prop::collection::vec(
        (0.03f64..0.1, 0.05f64..0.2, v3(-0.3, 0.3), 50.0f64..1500.0),
        6,
    );
    let extras = prop::collection::vec(
        (v3(-0.1, 0.1), v3(-0.4, 0.4), any::<bool>(), 50.0f64..1500.0),
        0..=14,
    );
    let ligaments = prop::collection::vec((v3(-0.1, 0.1), v3(-0.3, 0.3), 10.0f64..200.0), 0..=2);
    let load = (
        v3(-0.1, 0.1),
        v3(-500.0, 500.0),
        prop::option::of(v3(-20.0, 20.0)),
        0.0f64..10.0,
    );
    let arm = prop::option::of(
        (
            v3(-0.2, 0.2),
            prop::collection::vec((0usize..3, -90.0f64..90.0), 0..=2),
            v3(-0.05, 0.05),
            0usize..3,
            prop::collection::vec(
                (0.03f64..0.1, 0.05f64..0.2, v3(-0.3, 0.3), 50.0f64..1500.0),
                6,
            ),
            (v3(-0.1, 0.1), v3(-300.0, 300.0)),
            any::<bool>(),
        )
            .prop_map(
                |(origin, rotations, joint, axes, paired, (load_at, force), merged)| Arm {
                    origin,
                    rotations,
                    joint,
                    axes,
                    paired,
                    load_at,
                    force,
                    merged,
                },
            ),
    );
    let variant = prop_oneof![
        5 => Just(Variant::Free),
        2 => (0usize..14, 0.05f64..2.0).prop_map(|(i, c)| Variant::CapExtra(i, c)),
        1 => Just(Variant::CapAll),
    ];
    (frame, paired, extras, ligaments, load, arm, variant).prop_map(
        |(
            (origin, rotations, joint, joint_axes_body),
            paired,
            mut extras,
            ligaments,
            load,
            arm,
            variant,
        )| {
            // With an arm's six pairs, at most 8 extras: 12 to 20 muscles.
            if arm.is_some() {
                extras.truncate(8);
            }
            Case {
                origin,
                rotations,
                joint,
                joint_axes_body,
                paired,
                extras,
                ligaments,
                load_at: load.0,
                force: load.1,
                moment: load.2,
                mass_kg: load.3,
                arm,
                variant,
            }
        },
    )
}

fn vec_text(v: V3) -> String {
    format!("({:.6}, {:.6}, {:.6})", v[0], v[1], v[2])
}

fn norm(v: V3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn unit(k: usize) -> V3 {
    let mut e = [0.0; 3];
    e[k] = 1.0;
    e
}

impl Case {
    /// Muscles declared before the extras: six pairs per free link.
    fn n_paired(&self) -> usize {
        if self.arm.is_some() {
            12
        } else {
            6
        }
    }
}

/// Six muscles in opposing pairs about `joint` (see the header): from
/// `fixed` (a fixed link with the pose of `link`) to `link`.
fn pairs(
    t: &mut String,
    names: &mut Vec<String>,
    prefix: &str,
    fixed: &str,
    link: &str,
    joint: V3,
    paired: &[(f64, f64, V3, f64)],
) {
    for (i, (d, s, p, pcsa)) in paired.iter().enumerate() {
        let (k, sign) = (i / 2, if i % 2 == 0 { 1.0 } else { -1.0 });
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let ins: V3 = std::array::from_fn(|n| joint[n] + d * unit(a)[n]);
        let org: V3 = std::array::from_fn(|n| ins[n] + s * (sign * unit(b)[n] + p[n]));
        let name = format!(
            "{prefix}_{}{}",
            ["x", "y", "z"][k],
            if sign > 0.0 { "p" } else { "n" }
        );
        let _ = writeln!(
            t,
            "muscle {name} {{ path {fixed} {} m -> {link} {} m  pcsa {pcsa:.3} mm2 }}",
            vec_text(org),
            vec_text(ins)
        );
        names.push(name);
    }
}

/// The case as .pelv text, and the stress cap (MPa) per muscle if any.
fn model_text(c: &Case) -> (String, Vec<Option<f64>>) {
    let mut t = String::new();
    let mut rot = String::new();
    for (axis, deg) in &c.rotations {
        let _ = writeln!(rot, "  rotate {} by {deg:.4} deg", ["x", "y", "z"][*axis]);
    }
    let _ = writeln!(
        t,
        "link body {{\n  origin {} m\n{rot}  mass {:.4} kg at (0.01, 0.02, -0.01) m\n}}",
        vec_text(c.origin),
        c.mass_kg
    );
    let _ = writeln!(
        t,
        "link base {{\n  fixed\n  origin {} m\n{rot}}}",
        vec_text(c.origin)
    );
    let axes = if c.joint_axes_body {
        " { axes body }"
    } else {
        ""
    };
    let _ = writeln!(
        t,
        "joint hinge between ground and body at body {} m{axes}",
        vec_text(c.joint)
    );
    let mut names = Vec::new();
    pairs(
        &mut t, &mut names, "pair", "base", "body", c.joint, &c.paired,
    );
    let mut on = "body";
    if let Some(arm) = &c.arm {
        let mut rot = String::new();
        for (axis, deg) in &arm.rotations {
            let _ = writeln!(rot, "  rotate {} by {deg:.4} deg", ["x", "y", "z"][*axis]);
        }
        let o = vec_text(arm.origin);
        let _ = writeln!(t, "link arm {{\n  parent body\n  origin {o} m\n{rot}}}");
        let _ = writeln!(
            t,
            "link arm_base {{\n  fixed\n  parent base\n  origin {o} m\n{rot}}}"
        );
        let axes = ["", " { axes body }", " { axes arm }"][arm.axes];
        // A merge is one rigid free body: no joint inside it (E0306).
        if !arm.merged {
            let _ = writeln!(
                t,
                "joint elbow between body and arm at arm {} m{axes}",
                vec_text(arm.joint)
            );
        }
        pairs(
            &mut t,
            &mut names,
            "arm",
            "arm_base",
            "arm",
            arm.joint,
            &arm.paired,
        );
        if arm.merged {
            let _ = writeln!(t, "merge both = body + arm");
            on = "both";
        }
        let _ = writeln!(
            t,
            "load la {{ on {} at arm {} m  force {} N }}",
            if arm.merged { "both" } else { "arm" },
            vec_text(arm.load_at),
            vec_text(arm.force)
        );
    }
    for (i, (ins, org, world, pcsa)) in c.extras.iter().enumerate() {
        let frame = if *world { "ground" } else { "base" };
        let _ = writeln!(
            t,
            "muscle extra_{i} {{ path {frame} {} m -> body {} m  pcsa {pcsa:.3} mm2 }}",
            vec_text(*org),
            vec_text(*ins)
        );
        names.push(format!("extra_{i}"));
    }
    for (i, (ins, org, cap)) in c.ligaments.iter().enumerate() {
        let _ = writeln!(
            t,
            "ligament lig_{i} {{ path base {} m -> body {} m }}\nbound lig_{i} <= {cap:.3} N",
            vec_text(*org),
            vec_text(*ins)
        );
    }
    let _ = write!(
        t,
        "load l {{ on {on} at body {} m  force {} N",
        vec_text(c.load_at),
        vec_text(c.force)
    );
    if let Some(m) = c.moment {
        let _ = write!(t, "  moment {} N*m", vec_text(m));
    }
    let _ = writeln!(t, " }}");
    let mut caps = vec![None; names.len()];
    match c.variant {
        Variant::Free => {}
        Variant::CapExtra(i, cap) => {
            if !c.extras.is_empty() {
                let e = i % c.extras.len();
                let _ = writeln!(t, "bound extra_{e}.stress <= {cap:.6} MPa");
                caps[c.n_paired() + e] = Some((cap * 1e6).round() / 1e6);
            }
        }
        Variant::CapAll => {
            let _ = writeln!(t, "bound muscles <= 0 N");
            caps.iter_mut().for_each(|c| *c = Some(0.0));
        }
    }
    t.push_str(
        "stage endurance { minimize max(stress(muscles)) }\n\
         stage synergy {\n  minimize sum(stress(muscles)^2)\n  \
         subject to max(stress(muscles)) <= 1.1 * endurance\n}\n",
    );
    (t, caps)
}

#[test]
fn random_models_solve_in_equilibrium_within_their_bounds() {
    let solved = AtomicUsize::new(0);
    let infeasible = AtomicUsize::new(0);
    let total = AtomicUsize::new(0);
    // 64 cases by default (under a second here); PELV_PROPERTY_CASES=N runs
    // more, PELV_PROPERTY_SHOW=1 prints the first model.
    let cases = std::env::var("PELV_PROPERTY_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64);
    let show = std::env::var_os("PELV_PROPERTY_SHOW").is_some();
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&case(), |c| {
        total.fetch_add(1, Ordering::Relaxed);
        let (text, caps) = model_text(&c);
        if show && total.load(Ordering::Relaxed) == 1 {
            eprintln!("{text}");
        }
        let compiled = pelv::compile_str("random", &text);
        prop_assert!(
            compiled.diags.is_empty(),
            "diagnostics {:#?}\nfor\n{text}",
            compiled.diags
        );
        let lay = compiled.layout.as_ref().unwrap();
        let model = &compiled.model;
        let mut diags = Vec::new();
        let env = pelv::eval::env_for(model, &[], &mut diags);
        prop_assert!(diags.is_empty());
        match solve_posture(model, lay, env, &[], &mut Solvers::single(None), false) {
            Err(f) => {
                let codes: Vec<&str> = f.diags.iter().map(|d| d.code).collect();
                prop_assert!(
                    matches!(c.variant, Variant::CapAll),
                    "a feasible-by-construction model failed with {codes:?}: {:#?}\n{text}",
                    f.diags
                );
                prop_assert!(f.solver, "{codes:?}");
                prop_assert_eq!(codes, vec!["E0501"], "\n{}", text);
                let d = &f.diags[0];
                let help = d.help.as_deref().unwrap_or("");
                prop_assert!(
                    ["link `body`", "link `arm`", "link `both`"]
                        .iter()
                        .any(|l| help.contains(l)),
                    "the explanation names a link: {:?}",
                    d.help
                );
                infeasible.fetch_add(1, Ordering::Relaxed);
            }
            Ok(sol) => {
                for s in &sol.stages {
                    prop_assert_eq!(&s.status, "solved", "stage {}\n{}", s.name, text);
                }
                let g = 9.81 * c.mass_kg;
                let f_arm = c.arm.as_ref().map_or(0.0, |a| norm(a.force));
                let s = (norm(c.force) + f_arm + g) * (1.0 + 1.2) + c.moment.map_or(0.0, norm);
                prop_assert!(
                    sol.residual <= 1e-6 * s,
                    "residual {} > 1e-6 × {s}\n{text}",
                    sol.residual
                );
                let endurance = sol.stages[0].objective;
                let cap = 1.1 * endurance;
                let stresses: Vec<f64> = sol.stresses.iter().flatten().copied().collect();
                prop_assert_eq!(stresses.len(), c.n_paired() + c.extras.len());
                let mut largest = f64::NEG_INFINITY;
                for (i, st) in stresses.iter().enumerate() {
                    largest = largest.max(*st);
                    prop_assert!(*st >= -1e-6, "stress {i} = {st} < 0\n{text}");
                    prop_assert!(
                        *st <= cap * (1.0 + 1e-6) + 1e-6,
                        "stress {i} = {st} above 1.1 × endurance = {cap}\n{text}"
                    );
                    if let Some(m) = caps[i] {
                        prop_assert!(*st <= m + 1e-6, "stress {i} = {st} above its cap {m}");
                    }
                }
                prop_assert!(
                    largest >= endurance - 1e-6,
                    "synergy's answer ({largest} MPa) beats the endurance optimum {endurance}\n{text}"
                );
                for (k, (_, _, lcap)) in c.ligaments.iter().enumerate() {
                    let f = sol.forces[c.n_paired() + c.extras.len() + k];
                    let lcap = (lcap * 1e3).round() / 1e3;
                    prop_assert!(f >= -1e-6 * lcap && f <= lcap * (1.0 + 1e-6), "ligament {k}: {f} N of {lcap}");
                }
                solved.fetch_add(1, Ordering::Relaxed);
            }
        }
        Ok::<(), TestCaseError>(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let (n, ok, bad) = (
        total.load(Ordering::Relaxed),
        solved.load(Ordering::Relaxed),
        infeasible.load(Ordering::Relaxed),
    );
    eprintln!("random models: {n} cases, {ok} solved, {bad} infeasible (E0501)");
    assert_eq!(ok + bad, n);
    assert!(ok * 10 >= n * 6, "most cases should solve: {ok} of {n}");
}

/// The one posture of tests/fixtures/`name`, solved as `pelv solve` does.
fn solve_fixture(name: &str) -> Result<pelv::solve::Solution, pelv::solve::Failure> {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).unwrap();
    let compiled = pelv::compile_str(name, &text);
    assert!(!compiled.has_errors(), "{:?}", compiled.diags);
    let lay = compiled.layout.as_ref().unwrap();
    let mut diags = Vec::new();
    let env = pelv::eval::env_for(&compiled.model, &[], &mut diags);
    solve_posture(
        &compiled.model,
        lay,
        env,
        &[],
        &mut Solvers::single(None),
        false,
    )
}

/// A case the property above found (CI, 2026-12-25): every muscle capped at
/// 0 N, so the load cannot be balanced, but Clarabel stalled on the LP
/// (`InsufficientProgress` after 6 iterations) instead of finding the
/// certificate, and the posture failed with E0503 "the solver stopped".
/// A stalled stage is asked again as a question of feasibility alone,
/// which finds the certificate: E0501, explained in the model's links.
#[test]
fn a_stalled_infeasible_stage_is_explained_as_infeasible() {
    let f = solve_fixture("stalled_infeasible.pelv").expect_err("infeasible");
    let codes: Vec<&str> = f.diags.iter().map(|d| d.code).collect();
    assert_eq!(codes, ["E0501"]);
    assert!(f.solver);
    let help = f.diags[0].help.as_deref().unwrap_or("");
    assert!(help.contains("link `body`"), "{help}");
}

/// Another case it found (2026-12-25): Clarabel met only its reduced
/// tolerances on the LP (`almost_solved`, warning W0003). Its point's
/// active set, solved and repaired by the fast path, is certified, so the
/// stage is solved exactly, with the same optimum, and no warning; its
/// path is still Clarabel's.
#[test]
fn a_reduced_accuracy_stage_is_certified_when_it_can_be() {
    let s = solve_fixture("almost_solved_lp.pelv").unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.stages[0].status, "solved");
    // Clarabel's path (the fast path only polished its point), exact.
    assert_eq!(s.stages[0].path, pelv::solve::Path::Clarabel);
    // Clarabel's reduced-accuracy optimum, 0.375326 MPa (pelv solve).
    assert!(
        (s.stages[0].objective - 0.375326).abs() < 1e-6,
        "{}",
        s.stages[0].objective
    );
    assert!(s.stages.iter().all(|st| st.status == "solved"));
    assert!(s.residual < 1e-6, "{}", s.residual);
}
