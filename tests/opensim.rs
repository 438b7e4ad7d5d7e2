//! Agreement with OpenSim: the three vendored models imported by
//! `pelv::import::import_osim`, their muscle lengths and moment arms
//! (`pelv::inspect`) against the values OpenSim 4.x computes for the same
//! poses (tests/fixtures/opensim/<model>.lengths.json, written by
//! tools/opensim_fixtures.py; OpenSim is not needed here).
//!
//! With every wrap object made inactive the comparison is with OpenSim's
//! "nowrap" values, to 1e-6 m for lengths and moment arms (m per rad for
//! angles). Measured on 2026-12-16: the largest differences are below
//! 1e-9 m (central differences with a 1e-5 step against OpenSim's exact
//! moment arms). With wrapping (arm26's cylinders and ellipsoids) it is
//! with OpenSim's "wrap" values, to the issue's 1e-4 m.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use pelv::model::ParamId;
use serde_json::Value;

const TOL_M: f64 = 1e-6;

fn fixture(name: &str) -> (String, Value) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/opensim/");
    let osim = std::fs::read_to_string(format!("{dir}{name}.osim")).unwrap();
    let refs = std::fs::read_to_string(format!("{dir}{name}.lengths.json")).unwrap();
    (osim, serde_json::from_str(&refs).unwrap())
}

/// Imports `name` (with its wrap objects made inactive when `wrap` is
/// false), checks the result, and compares every muscle at every pose with
/// OpenSim's "wrap" or "nowrap" values; returns per muscle the largest
/// length and moment-arm differences.
fn measure(name: &str, wrap: bool) -> Vec<(String, f64, f64)> {
    let (osim, refs) = fixture(name);
    let osim = if wrap {
        osim
    } else {
        osim.replace("<active>true</active>", "<active>false</active>")
    };
    let imp = pelv::import::import_osim(&format!("{name}.osim"), &osim);
    assert!(!imp.has_errors(), "{:#?}", imp.diags);
    let (file, text) = &imp.files[0];
    let c = pelv::compile_str(file, text);
    assert!(!c.has_errors(), "{:#?}", c.diags);
    let poses = refs["poses"].as_array().unwrap();
    assert!(poses.len() >= 20);
    let want = refs[if wrap { "wrap" } else { "nowrap" }]
        .as_object()
        .unwrap();
    assert_eq!(want.len(), c.model.elements.len(), "every muscle imported");
    let mut worst: Vec<(String, f64, f64)> = c
        .model
        .elements
        .values()
        .map(|e| (e.name.clone(), 0.0, 0.0))
        .collect();
    for (k, pose) in poses.iter().enumerate() {
        let over: Vec<(ParamId, f64)> = pose
            .as_object()
            .unwrap()
            .iter()
            .filter_map(|(n, v)| Some((c.model.param_by_name(n)?, v.as_f64().unwrap())))
            .collect();
        let mut diags = Vec::new();
        let ins = pelv::inspect::inspect(&c.model, &over, &mut diags);
        assert!(diags.is_empty(), "{diags:#?}");
        for (el, w) in ins.elements.iter().zip(worst.iter_mut()) {
            let r = &want[&el.name];
            let dl = (el.length_m - r["length"][k].as_f64().unwrap()).abs();
            w.1 = w.1.max(dl);
            for (coord, arms) in r["moment_arms"].as_object().unwrap() {
                let want = arms[k].as_f64().unwrap();
                let got = el
                    .moment_arms
                    .iter()
                    .find(|(p, _)| c.model.params[*p].name == *coord)
                    .map_or(0.0, |(_, v)| *v);
                w.2 = w.2.max((got - want).abs());
            }
        }
    }
    worst
}

/// [`measure`] asserting every muscle within `tol` m; returns the largest
/// length and moment-arm differences.
fn agree_within(name: &str, wrap: bool, tol: f64) -> (f64, f64) {
    let worst = measure(name, wrap);
    for (m, l, r) in &worst {
        assert!(
            *l < tol && *r < tol,
            "{name} {m}: length off by {l} m, moment arm by {r} m (wrap {wrap})"
        );
    }
    worst.iter().fold((0.0_f64, 0.0_f64), |(a, b), (_, l, r)| {
        (a.max(*l), b.max(*r))
    })
}

fn agree(name: &str) -> (f64, f64) {
    agree_within(name, false, TOL_M)
}

#[test]
fn arm26_lengths_and_moment_arms_equal_opensims() {
    let (l, r) = agree("arm26");
    assert!(l < 1e-9 && r < 1e-9, "{l} {r}");
}

/// arm26 with its wrapping surfaces (imported with `method opensim`):
/// every muscle at every pose against OpenSim's values with wrapping
/// active. Measured 2026-12-22: TRIlat, TRImed and BRA over the cylinder
/// `TRI` to 3e-16 m in length and 8e-12 m in moment arm, BIClong over the
/// ellipsoid `BIClonghh` to 2e-8 m and 4e-7 m; asserted to 1e-6 m.
///
/// TRIlong wraps over three surfaces at once (`TRI`, `TRIlongglen`,
/// `TRIlonghh`), where OpenSim's length uses each tangent point's place as
/// it was first read at the pose (docs/language.md 5.16,
/// tools/opensim_wrap_reads.py); without following that, poses 12-17 were
/// up to 4.6 mm short. Following it, the lengths agree to 2e-16 m at poses
/// 0-11, to 2.3e-6 m at poses 12-15 and 17-20 and to 5.9e-5 m at pose 16,
/// the moment arms to 1.6e-6 m except the shoulder's at poses 15 and 16
/// (4.9e-5 m, 2.1e-5 m): there the order of OpenSim's reads is not yet
/// reproduced exactly. TRIlong is asserted to the issue's 1e-4 m.
#[test]
fn arm26_wrapped_lengths_and_moment_arms_equal_opensims() {
    let worst = measure("arm26", true);
    for (m, l, r) in &worst {
        eprintln!("{m}: length {l:.3e} m, moment arm {r:.3e} m");
    }
    for (m, l, r) in &worst {
        let tol = if m == "TRIlong" { 1e-4 } else { TOL_M };
        assert!(
            *l < tol && *r < tol,
            "arm26 {m}: length off by {l} m, moment arm by {r} m"
        );
    }
    assert_eq!(worst.len(), 6);
}

#[test]
fn gait10dof18musc_lengths_and_moment_arms_equal_opensims() {
    agree("gait10dof18musc");
}

#[test]
fn gait2392_lengths_and_moment_arms_equal_opensims() {
    agree("gait2392_millard2012muscle");
}

/// examples/opensim/arm26.pelv is `pelv import tests/fixtures/opensim/arm26.osim
/// -o examples/opensim`, byte for byte.
#[test]
fn the_arm26_example_is_the_import() {
    let (osim, _) = fixture("arm26");
    let imp = pelv::import::import_osim("tests/fixtures/opensim/arm26.osim", &osim);
    assert_eq!(imp.files.len(), 1);
    assert_eq!(imp.files[0].0, "arm26.pelv");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/opensim/arm26.pelv");
    let have = std::fs::read_to_string(path).unwrap();
    assert!(
        have == imp.files[0].1,
        "examples/opensim/arm26.pelv is not what `pelv import tests/fixtures/opensim/arm26.osim -o examples/opensim` writes; run it again"
    );
}

/// The CLI writes the file and checks it: exit 0, and every wrap object of
/// arm26 imported (no W0016).
#[test]
fn cli_import_writes_and_checks() {
    let dir = std::env::temp_dir().join(format!("pelv-opensim-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pelv"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "--color",
            "never",
            "import",
            "tests/fixtures/opensim/arm26.osim",
            "-o",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert_eq!(stderr.matches("[W0016]").count(), 0, "{stderr}");
    assert!(stderr.contains("checks without errors"), "{stderr}");
    assert!(dir.join("arm26.pelv").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Static optimisation against OpenSim's StaticOptimization on arm26
/// (use_muscle_physiology=false, sum of squared activations, F = a * fmax,
/// static poses with gravity, wrap objects inactive, activations in the
/// Thelen muscles' [0.01, 1]; tests/fixtures/opensim/arm26.so.json). The
/// imported model's own stage with those activation bounds added gives
/// OpenSim's activations to 1e-4 (the issue's bound; measured: 1e-7, and
/// OpenSim writes 8 decimals).
/// Static optimisation of arm26 as OpenSim's StaticOptimization computes
/// it, `wrap`: with its wrap objects active or inactive; returns the
/// largest activation difference.
fn static_optimisation(wrap: bool) -> f64 {
    let (osim, _) = fixture("arm26");
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/opensim/");
    let file = if wrap {
        "arm26.so_wrap.json"
    } else {
        "arm26.so.json"
    };
    let refs: Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{dir}{file}")).unwrap()).unwrap();
    assert_eq!(refs["wrap"], if wrap { "active" } else { "inactive" });
    let osim = if wrap {
        osim
    } else {
        osim.replace("<active>true</active>", "<active>false</active>")
    };
    let imp = pelv::import::import_osim("arm26.osim", &osim);
    let mut l = pelv::resolve::MemLoader::default();
    l.files.insert(
        pelv::resolve::normalize("arm26.pelv"),
        imp.files[0].1.clone(),
    );
    l.files.insert(
        pelv::resolve::normalize("so.pelv"),
        "import \"arm26.pelv\"\nbound muscles.activation >= 0.01\nbound muscles.activation <= 1\n"
            .into(),
    );
    let c = pelv::compile("so.pelv", &mut l);
    assert!(!c.has_errors(), "{:#?}", c.diags);
    let lay = c.layout.as_ref().unwrap();
    let poses = refs["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 5);
    let mut worst = 0.0_f64;
    for pose in poses {
        let over = vec![
            (
                c.model.param_by_name("r_shoulder_elev").unwrap(),
                pose["r_shoulder_elev"].as_f64().unwrap(),
            ),
            (
                c.model.param_by_name("r_elbow_flex").unwrap(),
                pose["r_elbow_flex"].as_f64().unwrap(),
            ),
        ];
        let mut diags = Vec::new();
        let env = pelv::eval::env_for(&c.model, &over, &mut diags);
        let mut solvers = pelv::solve::Solvers::single(None);
        let sol = pelv::solve::solve_posture(&c.model, lay, env, &[], &mut solvers, false)
            .unwrap_or_else(|f| panic!("{:#?}", f.diags));
        for (i, e) in c.model.elements.values().enumerate() {
            let fmax = pelv::eval::eval(&e.fmax.as_ref().unwrap().e, &pelv::eval::Env::default());
            let a = sol.forces[i] / fmax;
            let want = pose["activations"][&e.name].as_f64().unwrap();
            let d = (a - want).abs();
            assert!(d < 1e-4, "{} at {pose}: {a} vs OpenSim {want}", e.name);
            worst = worst.max(d);
        }
    }
    worst
}

#[test]
fn arm26_static_optimisation_equals_opensims() {
    let worst = static_optimisation(false);
    eprintln!("largest activation difference: {worst:e}");
    assert!(worst < 1e-6, "largest difference {worst}");
}

/// The same with wrapping active (tests/fixtures/opensim/arm26.so_wrap.json):
/// the equilibrium's pulls at the tangent points give OpenSim's activations
/// to the issue's 1e-4.
#[test]
fn arm26_wrapped_static_optimisation_equals_opensims() {
    let worst = static_optimisation(true);
    eprintln!("largest activation difference with wrapping: {worst:e}");
    assert!(worst < 1e-4, "largest difference {worst}");
}

/// The OpenSim functions as imported, against their closed forms: a
/// CustomJoint whose child origin moves along x by a PolynomialFunction,
/// along y by a MultiplierFunction of a LinearFunction, and along z by a
/// Constant, so a ligament from the ground's origin to the child's origin
/// has length |(p(q), s (a q + b), c)| with p(q) = 0.5 q^2 - 0.1 q + 0.02.
#[test]
fn functions_against_closed_forms() {
    let axis = |name: &str, ax: &str, f: &str| {
        format!(
            "<TransformAxis name=\"{name}\"><coordinates>q</coordinates><axis>{ax}</axis>{f}</TransformAxis>"
        )
    };
    let st = [
        axis("rotation1", "0 0 1", "<Constant name=\"function\"><value>0</value></Constant>"),
        axis("translation1", "1 0 0", "<PolynomialFunction name=\"function\"><coefficients>0.5 -0.1 0.02</coefficients></PolynomialFunction>"),
        axis("translation2", "0 1 0", "<MultiplierFunction name=\"function\"><function><LinearFunction><coefficients>2 0.01</coefficients></LinearFunction></function><scale>0.5</scale></MultiplierFunction>"),
        axis("translation3", "0 0 1", "<Constant name=\"function\"><value>0.03</value></Constant>"),
    ]
    .join("");
    let osim = format!(
        r#"<OpenSimDocument Version="40000"><Model name="slide">
<BodySet><objects><Body name="block"><mass>1</mass><mass_center>0 0 0</mass_center></Body></objects></BodySet>
<JointSet><objects><CustomJoint name="j">
  <socket_parent_frame>/ground</socket_parent_frame><socket_child_frame>/bodyset/block</socket_child_frame>
  <coordinates><Coordinate name="q"><default_value>0.3</default_value><range>-1 1</range></Coordinate></coordinates>
  <SpatialTransform>{st}</SpatialTransform>
</CustomJoint></objects></JointSet>
<ForceSet><objects><Ligament name="tie"><GeometryPath><PathPointSet><objects>
  <PathPoint name="a"><socket_parent_frame>/ground</socket_parent_frame><location>0 0 0</location></PathPoint>
  <PathPoint name="b"><socket_parent_frame>/bodyset/block</socket_parent_frame><location>0 0 0</location></PathPoint>
</objects></PathPointSet></GeometryPath></Ligament></objects></ForceSet>
</Model></OpenSimDocument>"#
    );
    let imp = pelv::import::import_osim("slide.osim", &osim);
    assert!(!imp.has_errors(), "{:#?}", imp.diags);
    let text = &imp.files[0].1;
    assert!(text.contains("ligament tie"), "{text}");
    let c = pelv::compile_str("slide.pelv", text);
    assert!(!c.has_errors(), "{:#?}\n{text}", c.diags);
    let q = c.model.param_by_name("q").unwrap();
    for v in [-0.9_f64, -0.2, 0.0, 0.3, 0.8] {
        let mut diags = Vec::new();
        let ins = pelv::inspect::inspect(&c.model, &[(q, v)], &mut diags);
        let (x, y, z) = (0.5 * v * v - 0.1 * v + 0.02, 0.5 * (2.0 * v + 0.01), 0.03);
        let l = (x * x + y * y + z * z).sqrt();
        assert!(
            (ins.elements[0].length_m - l).abs() < 1e-12,
            "{v}: {} vs {l}",
            ins.elements[0].length_m
        );
        // -dL/dq = -(x x' + y y') / L with x' = v - 0.1, y' = 1. The central
        // difference's error, h^2 / 6 times the third derivative of L, is
        // near 1e-8 here, where L is only 36 mm at q = 0; asserted to 1e-7.
        let arm = -(x * (v - 0.1) + y) / l;
        let got = ins.elements[0].moment_arms[0].1;
        assert!((got - arm).abs() < 1e-7, "{v}: {got} vs {arm}");
    }
}

/// The workflow of examples/opensim/README.md: the imported arm26 driven by
/// an OpenSim motion, written as OpenSim's StaticOptimization files.
#[test]
fn arm26_runs_a_motion_to_sto() {
    let dir = std::env::temp_dir().join(format!("pelv-opensim-sto-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut out_dir = dir.to_string_lossy().into_owned();
    out_dir.push('/');
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pelv"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "--color",
            "never",
            "run",
            "examples/opensim/arm26.pelv",
            "--motion",
            "examples/opensim/arm26_flex.mot",
            "--format",
            "sto",
            "-o",
            &out_dir,
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for kind in ["force", "activation"] {
        let f = dir.join(format!("arm26_StaticOptimization_{kind}.sto"));
        let text = std::fs::read_to_string(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(text.contains("nRows=12"), "{text}");
        assert!(
            text.contains("time\tTRIlong\tTRIlat\tTRImed\tBIClong\tBICshort\tBRA"),
            "{text}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Hostile input: MultiplierFunctions nested 20 deep are E0803 (the
/// importer's limit is 16), 5,000 deep E0801 (the XML is refused before
/// it is read, so there is no stack overflow), a truncated file E0801.
#[test]
fn hostile_osim_is_a_diagnostic() {
    let deep = |n: usize| {
        let mut f = String::from("<Constant><value>0.1</value></Constant>");
        for _ in 0..n {
            f = format!(
                "<MultiplierFunction><function>{f}</function><scale>1</scale></MultiplierFunction>"
            );
        }
        format!(
            r#"<OpenSimDocument Version="40000"><Model name="deep">
<BodySet><objects><Body name="b"><mass>1</mass></Body></objects></BodySet>
<JointSet><objects><CustomJoint name="j">
  <socket_parent_frame>/ground</socket_parent_frame><socket_child_frame>/bodyset/b</socket_child_frame>
  <coordinates><Coordinate name="q"><default_value>0</default_value><range>-1 1</range></Coordinate></coordinates>
  <SpatialTransform><TransformAxis name="translation1"><coordinates>q</coordinates><axis>1 0 0</axis>{f}</TransformAxis></SpatialTransform>
</CustomJoint></objects></JointSet></Model></OpenSimDocument>"#
        )
    };
    let imp = pelv::import::import_osim("deep.osim", &deep(20));
    assert!(
        imp.diags.iter().any(|d| d.code == "E0803"),
        "{:#?}",
        imp.diags.first()
    );
    let imp = pelv::import::import_osim("deeper.osim", &deep(5000));
    assert!(
        imp.diags.iter().any(|d| d.code == "E0801"),
        "{:#?}",
        imp.diags.first()
    );
    let osim = deep(1);
    let cut = &osim[..osim.len() / 2];
    let imp = pelv::import::import_osim("cut.osim", cut);
    assert!(imp.diags.iter().any(|d| d.code == "E0801"));
}

/// Imports `name` with `--reserves 100 --residuals 1000` (as
/// tools/opensim_fixtures.py adds CoordinateActuators in OpenSim), bounds
/// the muscles' activations to the Millard muscles' [0.01, 1], solves the
/// imported stage (`sum(activation(muscles)^2) + sum(activation(actuators)^2)`)
/// at each pose of tests/fixtures/opensim/<name>.so.json and returns the
/// largest difference of any muscle activation or actuator control from
/// OpenSim's StaticOptimization, with the number of values compared.
/// Solved as `pelv solve` does (polished, certified): the largest
/// differences (2.3e-5 on gait2392, 1.5e-5 on gait10dof18musc) are muscles
/// at their 0.01 floor, where the certified answer is on the bound and
/// OpenSim's optimizer stops 2e-5 above it (Clarabel alone 2.4e-6 above it,
/// at an objective 5.5e-9 higher than the certified one).
fn static_optimisation_with_reserves(name: &str) -> (f64, usize) {
    let (osim, _) = fixture(name);
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/opensim/");
    let refs: Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{dir}{name}.so.json")).unwrap())
            .unwrap();
    let opts = pelv::import::Options {
        reserves: Some(refs["reserves"].as_f64().unwrap()),
        residuals: Some(refs["residuals"].as_f64().unwrap()),
    };
    let imp = pelv::import::import_osim_with(&format!("{name}.osim"), &osim, &opts);
    assert!(!imp.has_errors(), "{:#?}", imp.diags);
    let (file, text) = &imp.files[0];
    let mut l = pelv::resolve::MemLoader::default();
    l.files.insert(pelv::resolve::normalize(file), text.clone());
    l.files.insert(
        pelv::resolve::normalize("so.pelv"),
        format!(
            "import \"{file}\"\nbound muscles.activation >= 0.01\nbound muscles.activation <= 1\n"
        ),
    );
    let c = pelv::compile("so.pelv", &mut l);
    assert!(!c.has_errors(), "{:#?}", c.diags);
    let lay = c.layout.as_ref().unwrap();
    let poses = refs["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 5);
    let (mut worst, mut n) = (0.0_f64, 0);
    let mut off = Vec::new();
    for (k, pose) in poses.iter().enumerate() {
        let over: Vec<(ParamId, f64)> = pose["coordinates"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(p, v)| (c.model.param_by_name(p).unwrap(), v.as_f64().unwrap()))
            .collect();
        let mut diags = Vec::new();
        let env = pelv::eval::env_for(&c.model, &over, &mut diags);
        let mut solvers = pelv::solve::Solvers::single(None);
        let sol = pelv::solve::solve_posture(&c.model, lay, env, &[], &mut solvers, false)
            .unwrap_or_else(|f| panic!("{:#?}", f.diags));
        let want = pose["activations"].as_object().unwrap();
        // Every muscle and every actuator of OpenSim's, and no other.
        assert_eq!(want.len(), c.model.elements.len(), "{name} pose {k}");
        for (id, e) in c.model.elements.iter() {
            let a = sol.activation(id).unwrap();
            let w = want[&e.name].as_f64().unwrap();
            let d = (a - w).abs();
            if d >= 1e-4 {
                off.push(format!(
                    "pose {k}: {} {} {a} vs OpenSim {w}",
                    e.kind.word(),
                    e.name
                ));
            }
            worst = worst.max(d);
            n += 1;
        }
    }
    assert!(
        off.is_empty(),
        "{name}: {} of {n} values off by 1e-4 or more:\n{}",
        off.len(),
        off.join("\n")
    );
    (worst, n)
}

/// gait2392 (23 free coordinates, a 6-coordinate CustomJoint to ground, 92
/// Millard muscles) held by residual actuators on the pelvis and reserves on
/// every other coordinate: pelv's activations and controls equal OpenSim
/// StaticOptimization's to 1e-4 at five static poses with gravity.
#[test]
fn gait2392_static_optimisation_with_reserves_equals_opensims() {
    let (worst, n) = static_optimisation_with_reserves("gait2392_millard2012muscle");
    assert_eq!(n, 5 * (92 + 23));
    eprintln!("gait2392: largest difference {worst:e} over {n} values");
}

/// gait10dof18musc (a PlanarJoint to ground, 10 coordinates, 18 muscles),
/// the same way.
#[test]
fn gait10dof18musc_static_optimisation_with_reserves_equals_opensims() {
    let (worst, n) = static_optimisation_with_reserves("gait10dof18musc");
    assert_eq!(n, 5 * (18 + 10));
    eprintln!("gait10dof18musc: largest difference {worst:e} over {n} values");
}

/// The gait2392 workflow of docs/language.md §9.13: `pelv import
/// --reserves 100 --residuals 1000`, then `pelv run --motion` over three rows
/// of OpenSim's walking motion (tests/fixtures/opensim/gait2392_walk1_ik_3rows.mot,
/// degrees) to StaticOptimization's two storage files: a column per muscle
/// and per actuator, every value that of the library's study of the same
/// imported model and motion, and every row's optimum Clarabel's.
#[test]
fn gait2392_with_reserves_runs_a_walk_to_sto() {
    let dir = std::env::temp_dir().join(format!("pelv-gait-sto-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let fixtures = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/opensim/");
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_pelv"))
            .args(["--color", "never"])
            .args(args)
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let osim = format!("{fixtures}gait2392_millard2012muscle.osim");
    let model_dir = dir.join("model");
    run(&[
        "import",
        &osim,
        "-o",
        &model_dir.to_string_lossy(),
        "--reserves",
        "100",
        "--residuals",
        "1000",
    ]);
    let model = model_dir.join("_3DGaitModel2392.pelv");
    let so = format!("{}/so/", dir.to_string_lossy());
    let mot = format!("{fixtures}gait2392_walk1_ik_3rows.mot");
    run(&[
        "run",
        &model.to_string_lossy(),
        "--motion",
        &mot,
        "--format",
        "sto",
        "-o",
        &so,
    ]);
    // The library's solve of the same file at each row.
    let text = std::fs::read_to_string(&model).unwrap();
    let c = pelv::compile_str("_3DGaitModel2392.pelv", &text);
    assert!(!c.has_errors(), "{:#?}", c.diags);
    let lay = c.layout.as_ref().unwrap();
    let motion = std::fs::read_to_string(&mot).unwrap();
    let mut lines = motion.lines().skip_while(|l| *l != "endheader").skip(1);
    let labels: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    let sols: Vec<pelv::solve::Solution> = rows
        .iter()
        .map(|r| {
            let over: Vec<(ParamId, f64)> = labels
                .iter()
                .zip(r)
                .skip(1)
                .map(|(n, v)| {
                    let p = c.model.param_by_name(n).unwrap();
                    let angle = c.model.params[p].dim == pelv::units::Dim::ANGLE;
                    (p, if angle { v.to_radians() } else { *v })
                })
                .collect();
            let mut diags = Vec::new();
            let env = pelv::eval::env_for(&c.model, &over, &mut diags);
            let mut solvers = pelv::solve::Solvers::single(None);
            pelv::solve::solve_posture(&c.model, lay, env, &[], &mut solvers, false)
                .unwrap_or_else(|f| panic!("{:#?}", f.diags))
        })
        .collect();
    // The run is the library's study of the motion (the certified fast
    // path, its first row's QP from no row held), and every row's optimum
    // is Clarabel's fresh one to 1e-6. Muscle by muscle the file is
    // compared with that study, not with Clarabel: an interior point
    // leaves a muscle at rest above zero (per_brev_r at 0.0048 N of its
    // 435 N on the first row, 1.1e-5 in activation), where the certified
    // answer holds it at its bound.
    let (study, d) = pelv::table::motion_study(&c.model, &mot, &motion);
    assert!(!d.iter().any(|d| d.is_error()), "{d:#?}");
    let study = study.unwrap();
    let fresh = sols;
    let sols: Vec<pelv::solve::Solution> =
        pelv::study::run_study(&c.model, lay, &study, &[], true, &|| {})
            .solutions
            .into_iter()
            .map(|r| r.unwrap_or_else(|f| panic!("{:#?}", f.diags)))
            .collect();
    assert_eq!(sols.len(), 3);
    for (s, f) in sols.iter().zip(&fresh) {
        for (a, b) in s.stages.iter().zip(&f.stages) {
            assert!(
                (a.objective - b.objective).abs() <= 1e-6 * b.objective.abs().max(1e-12),
                "{}: {} vs {}",
                a.name,
                a.objective,
                b.objective
            );
        }
    }
    for kind in ["force", "activation"] {
        let f = dir.join(format!("so/_3DGaitModel2392_StaticOptimization_{kind}.sto"));
        let text = std::fs::read_to_string(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(text.contains("nRows=3"), "{text}");
        let mut body = text.lines().skip_while(|l| *l != "endheader").skip(1);
        let cols: Vec<&str> = body.next().unwrap().split('\t').collect();
        assert_eq!(cols.len(), 1 + 92 + 23, "time, 92 muscles, 23 actuators");
        assert!(cols.contains(&"pelvis_ty_residual") && cols.contains(&"knee_angle_r_reserve"));
        for (row, sol) in body.zip(&sols) {
            let cells: Vec<f64> = row.split('\t').map(|x| x.parse().unwrap()).collect();
            for (name, got) in cols.iter().zip(&cells).skip(1) {
                let e = c
                    .model
                    .elements
                    .iter()
                    .find(|(_, e)| e.name == *name)
                    .unwrap()
                    .0;
                // The same study: only the file's digits between them.
                let fmax = pelv::eval::eval(
                    &c.model.elements[e].fmax.as_ref().unwrap().e,
                    &pelv::eval::Env::default(),
                );
                let (want, tol) = if kind == "force" {
                    (sol.force(e), 1e-9 * fmax.abs())
                } else {
                    (sol.activation(e).unwrap(), 1e-9)
                };
                assert!((got - want).abs() <= tol, "{kind} {name}: {got} vs {want}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
