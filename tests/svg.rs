//! The SVG figures of `pelv run --plot` and `pelv render`, read back with a
//! small tag scanner (it also checks that every element is closed in
//! order), through the real binary.
//!
//! The plot tests use the design's worked beam with the load's lever arm
//! `arm` and size `w` as params. By the hand calculation of
//! tests/worked_example.rs with the moment M = w * arm (N*m): endurance puts
//! both muscles at M / 15 MPa; synergy without its cap would put m2 at
//! 0.08 M MPa, above 1.1 × M / 15, so m2 sits at the cap, 1.1 M / 15 MPa
//! (110 M / 15 N), and m1 carries the rest, f1 = (M - 0.1 f2) / 0.05 =
//! 16 M / 3 N (0.16 M / 3 MPa). At arm = 0.3 m, w = 100 N: m2 2.2 MPa,
//! m1 160 N.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BEAM: &str = r#"param arm = 0.3 m
param w = 100 N
link beam { origin (0, 0, 0) m }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
muscle m2 { path ground (0.10, 0.2, 0) m -> beam (0.10, 0, 0) m  pcsa 100 mm2 }
load weight { on beam at beam (arm, 0, 0)  force (0, -w, 0) }
stage endurance { minimize max(stress(muscles)) }
stage synergy {
  minimize sum(stress(muscles)^2)
  subject to max(stress(muscles)) <= 1.1 * endurance
}
study reach { sweep arm from 150 mm to 300 mm step 50 mm }
study grid {
  sweep arm from 150 mm to 300 mm step 50 mm
  sweep w in [50 N, 100 N]
}
"#;

/// Plot values read back from pixels: coordinates are written to 0.01 px
/// on a plot 380 px high, so 2e-3 of the y range is ample.
const PLOT_TOL_FRACTION: f64 = 2e-3;

// ---------------------------------------------------------------- scanner

#[derive(Debug, Clone)]
struct El {
    name: String,
    attrs: Vec<(String, String)>,
    /// Text directly inside the element, unescaped.
    text: String,
    /// Index of the enclosing element.
    parent: Option<usize>,
}

impl El {
    fn attr(&self, k: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.as_str())
    }
    fn class(&self) -> &str {
        self.attr("class").unwrap_or("")
    }
    fn num(&self, k: &str) -> f64 {
        self.attr(k)
            .unwrap_or_else(|| panic!("<{}> has no {k}", self.name))
            .parse()
            .unwrap()
    }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// Every element in document order. Panics on a close tag that does not
/// match the open one, an unclosed element, or text after the root.
fn scan(doc: &str) -> Vec<El> {
    let mut out: Vec<El> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut rest = doc;
    let mut closed_root = false;
    while !rest.is_empty() {
        let Some(lt) = rest.find('<') else {
            assert!(rest.trim().is_empty(), "text after the root: {rest:?}");
            break;
        };
        let text = &rest[..lt];
        if let Some(&top) = stack.last() {
            out[top].text.push_str(&unescape(text));
        } else {
            assert!(text.trim().is_empty(), "text outside the root: {text:?}");
        }
        let gt = rest[lt..].find('>').expect("unterminated tag") + lt;
        let tag = &rest[lt + 1..gt];
        rest = &rest[gt + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        assert!(!closed_root, "a second root element <{tag}>");
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().expect("close tag without an open one");
            assert_eq!(out[open].name, name.trim(), "mismatched close tag");
            closed_root = stack.is_empty();
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name_end = body.find(|c: char| c.is_whitespace()).unwrap_or(body.len());
        let name = body[..name_end].to_string();
        let mut attrs = Vec::new();
        let mut a = body[name_end..].trim_start();
        while !a.is_empty() {
            let eq = a.find('=').expect("attribute without a value");
            let key = a[..eq].trim().to_string();
            let q = a[eq + 1..].trim_start();
            let quote = q.chars().next().unwrap();
            assert!(quote == '"' || quote == '\'', "unquoted attribute {key}");
            let end = q[1..].find(quote).expect("unterminated attribute") + 1;
            assert!(
                !attrs.iter().any(|(k, _)| *k == key),
                "attribute {key} twice on <{name}>"
            );
            attrs.push((key, unescape(&q[1..end])));
            a = q[end + 1..].trim_start();
        }
        out.push(El {
            name,
            attrs,
            text: String::new(),
            parent: stack.last().copied(),
        });
        if self_closing {
            closed_root = stack.is_empty();
        } else {
            stack.push(out.len() - 1);
        }
    }
    assert!(stack.is_empty(), "unclosed elements");
    assert!(closed_root, "no root element");
    out
}

/// The whole text of element `i` and its descendants.
fn text_of(els: &[El], i: usize) -> String {
    let mut s = els[i].text.clone();
    for (j, e) in els.iter().enumerate() {
        if e.parent == Some(i) {
            s.push_str(&text_of(els, j));
        }
    }
    s
}

/// The points of a path's `d` made of M and L commands.
fn path_points(d: &str) -> Vec<(f64, f64)> {
    d.split_whitespace()
        .map(|t| {
            let t = t.trim_start_matches(['M', 'L']);
            let (x, y) = t.split_once(',').expect("x,y");
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

// ---------------------------------------------------------------- helpers

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pelv"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    // Under target/tmp, overwritten by the next run (not left in /tmp).
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pelv-svg");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The beam model in a file of its own per test (tests run in parallel).
fn beam_file(test: &str) -> PathBuf {
    let p = tmp(&format!("beam_{test}.pelv"));
    std::fs::write(&p, BEAM).unwrap();
    p
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn plot(file: &Path, study: &str, extra: &[&str], name: &str) -> Vec<El> {
    let svg = tmp(name);
    let out = bin()
        .arg("run")
        .arg(file)
        .args(["--study", study, "--plot"])
        .arg(&svg)
        .args(extra)
        .output()
        .unwrap();
    ok(&out);
    let els = scan(&std::fs::read_to_string(&svg).unwrap());
    assert_eq!(els[0].name, "svg", "the root element");
    assert_eq!(els[0].attr("xmlns"), Some("http://www.w3.org/2000/svg"));
    els
}

fn render(file: &Path, args: &[&str], name: &str) -> Vec<El> {
    let svg = tmp(name);
    let out = bin()
        .arg("render")
        .arg(file)
        .args(args)
        .arg("-o")
        .arg(&svg)
        .output()
        .unwrap();
    ok(&out);
    let els = scan(&std::fs::read_to_string(&svg).unwrap());
    assert_eq!(els[0].name, "svg", "the root element");
    els
}

fn with_class<'a>(els: &'a [El], class: &str) -> Vec<&'a El> {
    els.iter().filter(|e| e.class() == class).collect()
}

fn axis_label(els: &[El], axis: &str) -> String {
    let i = els
        .iter()
        .position(|e| e.class() == format!("axis-label {axis}"))
        .unwrap_or_else(|| panic!("no {axis} axis label"));
    text_of(els, i)
}

/// The y scale from the y ticks: (pixel of 0, pixels per unit, top value).
fn y_scale(els: &[El]) -> (f64, f64, f64) {
    let group = els
        .iter()
        .position(|e| e.class() == "ticks y")
        .expect("y ticks");
    let ticks: Vec<(f64, f64)> = els
        .iter()
        .enumerate()
        .filter(|(_, e)| e.parent == Some(group) && e.class() == "tick")
        .map(|(i, e)| (text_of(els, i).parse::<f64>().unwrap(), e.num("y") - 4.0))
        .collect();
    assert!(ticks.len() >= 3, "at least three y ticks: {ticks:?}");
    let (v0, p0) = ticks[0];
    let (v1, p1) = ticks[ticks.len() - 1];
    let per = (p0 - p1) / (v1 - v0);
    (p0 + v0 * per, per, v1)
}

/// The data values of a series, read back through the y ticks.
fn series_values(els: &[El], s: &El) -> Vec<f64> {
    let (zero, per, _) = y_scale(els);
    path_points(s.attr("d").unwrap())
        .iter()
        .map(|(_, y)| (zero - y) / per)
        .collect()
}

// ---------------------------------------------------------------- plots

#[test]
fn plot_of_a_sweep_has_axes_legend_and_the_analytic_stresses() {
    let els = plot(&beam_file("reach"), "reach", &[], "reach.svg");
    assert_eq!(els[0].attr("data-kind"), Some("plot"));
    assert_eq!(axis_label(&els, "x"), "arm (mm)", "swept param in mm");
    assert_eq!(axis_label(&els, "y"), "stress (MPa)");

    // Default: the elements with the largest peak, at most 8; here both.
    let series = with_class(&els, "series");
    let names: Vec<&str> = series
        .iter()
        .map(|s| s.attr("data-element").unwrap())
        .collect();
    assert_eq!(names, ["m2", "m1"], "largest peak first");
    let legend: Vec<&str> = with_class(&els, "legend-entry")
        .iter()
        .map(|e| e.attr("data-element").unwrap())
        .collect();
    assert_eq!(legend, ["m2", "m1"]);
    for (i, e) in els.iter().enumerate() {
        if e.class() == "legend-entry" {
            assert_eq!(text_of(&els, i), e.attr("data-element").unwrap());
        }
    }

    // x ticks in mm over the sweep 150..300 mm.
    let xt: Vec<f64> = els
        .iter()
        .enumerate()
        .filter(|(_, e)| e.class() == "tick" && els[e.parent.unwrap()].class() == "ticks x")
        .map(|(i, _)| text_of(&els, i).parse().unwrap())
        .collect();
    assert_eq!(xt.first(), Some(&150.0));
    assert_eq!(xt.last(), Some(&300.0));

    // Each series has one point per posture; x pixels increase with arm.
    let (_, _, ytop) = y_scale(&els);
    let tol = PLOT_TOL_FRACTION * ytop;
    for s in &series {
        let pts = path_points(s.attr("d").unwrap());
        assert_eq!(pts.len(), 4, "four postures");
        assert!(pts.windows(2).all(|w| w[1].0 > w[0].0));
        let moments = [15.0, 20.0, 25.0, 30.0]; // w * arm in N*m
        let want: Vec<f64> = match s.attr("data-element").unwrap() {
            "m2" => moments.iter().map(|m| 1.1 * m / 15.0).collect(),
            _ => moments.iter().map(|m| 0.16 * m / 3.0).collect(),
        };
        for (got, want) in series_values(&els, s).iter().zip(&want) {
            assert!(
                (got - want).abs() < tol,
                "{}: {got} MPa, want {want} (± {tol})",
                s.attr("data-element").unwrap()
            );
        }
    }
}

#[test]
fn plot_of_forces_for_chosen_elements() {
    let els = plot(
        &beam_file("force"),
        "reach",
        &["--plot-quantity", "force", "--plot-elements", "m1"],
        "force.svg",
    );
    assert_eq!(axis_label(&els, "y"), "force (N)");
    let series = with_class(&els, "series");
    assert_eq!(series.len(), 1);
    assert_eq!(series[0].attr("data-element"), Some("m1"));
    assert_eq!(with_class(&els, "legend-entry").len(), 1);
    let v = series_values(&els, series[0]);
    let (_, _, ytop) = y_scale(&els);
    // f1 = 16 M / 3 N; at arm = 0.3 m, 160 N.
    let last = *v.last().unwrap();
    assert!(
        (last - 160.0).abs() < PLOT_TOL_FRACTION * ytop,
        "m1 at 300 mm: {last} N"
    );
}

#[test]
fn plot_of_a_grid_has_a_series_per_element_and_second_sweep_value() {
    let els = plot(&beam_file("grid"), "grid", &[], "grid.svg");
    let series = with_class(&els, "series");
    assert_eq!(series.len(), 4, "2 elements × 2 values of w");
    let mut pairs: Vec<(&str, &str)> = series
        .iter()
        .map(|s| {
            (
                s.attr("data-element").unwrap(),
                s.attr("data-group").unwrap(),
            )
        })
        .collect();
    pairs.sort();
    assert_eq!(
        pairs,
        [
            ("m1", "w = 100 N"),
            ("m1", "w = 50 N"),
            ("m2", "w = 100 N"),
            ("m2", "w = 50 N")
        ]
    );
    let legend = with_class(&els, "legend-entry");
    assert_eq!(
        legend
            .iter()
            .filter_map(|e| e.attr("data-element"))
            .collect::<Vec<_>>(),
        ["m2", "m1"]
    );
    assert_eq!(
        legend
            .iter()
            .filter_map(|e| e.attr("data-group"))
            .collect::<Vec<_>>(),
        ["w = 50 N", "w = 100 N"]
    );
    // The stress is linear in w: at every arm, w = 100 N gives twice w = 50 N.
    let get = |el: &str, g: &str| {
        let s = series
            .iter()
            .find(|s| s.attr("data-element") == Some(el) && s.attr("data-group") == Some(g))
            .unwrap();
        series_values(&els, s)
    };
    let (_, _, ytop) = y_scale(&els);
    for el in ["m1", "m2"] {
        for (a, b) in get(el, "w = 50 N").iter().zip(get(el, "w = 100 N")) {
            assert!(
                (2.0 * a - b).abs() < 3.0 * PLOT_TOL_FRACTION * ytop,
                "{el}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn plot_rejects_an_unknown_element() {
    let svg = tmp("bad.svg");
    let out = bin()
        .arg("run")
        .arg(beam_file("bad"))
        .args(["--study", "reach", "--plot-elements", "m3", "--plot"])
        .arg(&svg)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "a usage error");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("m3"), "names the element: {err}");
    assert!(!svg.exists(), "no figure written");
}

#[test]
fn pelvis_plot_selects_by_wildcard() {
    let file = root().join("examples/pelvis_hip_flexion.pelv");
    let els = plot(
        &file,
        "hip_flexion",
        &["--plot-elements", "longissimus_*, multifidus_*"],
        "pelvis_hip.svg",
    );
    assert_eq!(axis_label(&els, "x"), "hip_flexion (deg)");
    let mut names: Vec<&str> = with_class(&els, "series")
        .iter()
        .map(|s| s.attr("data-element").unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "longissimus_l",
            "longissimus_r",
            "multifidus_l",
            "multifidus_r"
        ]
    );
    // The default: eight series, eight legend entries.
    let els = plot(&file, "hip_flexion", &[], "pelvis_hip_default.svg");
    assert_eq!(with_class(&els, "series").len(), 8);
    assert_eq!(with_class(&els, "legend-entry").len(), 8);
    // By default only muscles, as the paper's figures: no ligament series.
    let ligaments = ["sacrotuberous", "sacrospinous", "posterior_sacroiliac"];
    for s in with_class(&els, "series") {
        let name = s.attr("data-element").unwrap();
        assert!(
            !ligaments.iter().any(|l| name.starts_with(l)),
            "{name} is a ligament"
        );
    }
}

// ---------------------------------------------------------------- renders

#[test]
fn render_of_the_beam_is_to_scale() {
    let file = beam_file("scale");
    for view in ["ventral", "lateral"] {
        let els = render(&file, &["--view", view], &format!("beam_{view}.svg"));
        assert_eq!(els[0].attr("data-view"), Some(view));
        let paths = with_class(&els, "element");
        assert_eq!(paths.len(), 2, "one path per line of action");
        assert!(paths.iter().all(|p| p.name == "path"));
        assert_eq!(with_class(&els, "joint").len(), 1);
        // The 100 mm scale bar gives pixels per mm.
        let bar = els
            .iter()
            .position(|e| e.class() == "scale-bar")
            .expect("scale bar");
        let line = els
            .iter()
            .find(|e| e.parent == Some(bar) && e.name == "line")
            .unwrap();
        let per_mm = (line.num("x2") - line.num("x1")) / 100.0;
        let pts = |name: &str| {
            let p = paths
                .iter()
                .find(|p| p.attr("data-element") == Some(name))
                .unwrap();
            path_points(p.attr("d").unwrap())
        };
        let (m1, m2) = (pts("m1"), pts("m2"));
        // Both lines are 200 mm long and vertical, the origin end lowest.
        for p in [&m1, &m2] {
            assert_eq!(p.len(), 2);
            assert!((p[0].0 - p[1].0).abs() < 0.2);
            assert!(((p[1].1 - p[0].1) - 200.0 * per_mm).abs() < 0.3, "{p:?}");
        }
        // Lateral: x to the right, m2 50 mm anterior of m1; ventral: both
        // at z = 0, one over the other.
        let dx = m2[0].0 - m1[0].0;
        match view {
            "lateral" => assert!((dx - 50.0 * per_mm).abs() < 0.3, "dx {dx}"),
            _ => assert!(dx.abs() < 0.2, "dx {dx}"),
        }
    }
}

#[test]
fn solved_render_colours_by_force_with_a_scale() {
    let els = render(
        &beam_file("solved"),
        &["--view", "lateral", "--solve"],
        "beam_solved.svg",
    );
    assert_eq!(els[0].attr("data-solved"), Some("true"));
    let force = |name: &str| {
        with_class(&els, "element")
            .iter()
            .find(|p| p.attr("data-element") == Some(name))
            .unwrap()
            .num("data-force")
    };
    // The worked example's synergy answer, written to 1e-3 N.
    assert!((force("m1") - 160.0).abs() < 2e-3);
    assert!((force("m2") - 220.0).abs() < 2e-3);
    let stroke = |name: &str| {
        with_class(&els, "element")
            .iter()
            .find(|p| p.attr("data-element") == Some(name))
            .unwrap()
            .attr("stroke")
            .unwrap()
            .to_string()
    };
    assert_ne!(stroke("m1"), stroke("m2"), "different forces, colours");
    assert_eq!(with_class(&els, "colour-scale").len(), 1);
    let title = els
        .iter()
        .enumerate()
        .find(|(_, e)| e.class() == "legend-title")
        .map(|(i, _)| text_of(&els, i))
        .unwrap();
    assert_eq!(title, "force (N)");
    assert!(with_class(&els, "scale-tick").len() >= 3);
}

#[test]
fn pelvis_render_has_a_path_per_line_of_action() {
    let file = root().join("lib-models/pelvis/pelvis.pelv");
    let els = render(&file, &["--view", "ventral", "--solve"], "pelvis.svg");
    let paths = with_class(&els, "element");
    assert_eq!(paths.len(), 100, "94 muscles + 6 ligaments");
    let count = |k: &str| {
        paths
            .iter()
            .filter(|p| p.attr("data-kind") == Some(k))
            .count()
    };
    assert_eq!(count("muscle"), 94);
    assert_eq!(count("ligament"), 6);
    let mut names: Vec<&str> = paths
        .iter()
        .map(|p| p.attr("data-element").unwrap())
        .collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), 100, "every element once");
    assert!(names.contains(&"gluteus_maximus_sacral_r"));
    let joints: Vec<&El> = with_class(&els, "joint");
    assert_eq!(
        joints.len(),
        7,
        "the paper's 6 joints and the abdominal wall's support"
    );
    // Ventral view: the body's right (hip_r, z > 0) on the viewer's left.
    let cx = |n: &str| {
        joints
            .iter()
            .find(|j| j.attr("data-joint") == Some(n))
            .unwrap()
            .num("cx")
    };
    assert!(cx("hip_r") < cx("hip_l"));
    assert!(cx("si_r") < cx("si_l"));
    for e in ["muscle", "ligament", "joint", "point", "inactive"] {
        assert!(
            with_class(&els, "legend-entry")
                .iter()
                .any(|l| l.attr("data-entry") == Some(e)),
            "legend entry {e}"
        );
    }
    // Lateral view: same count, hip_r and hip_l on top of each other.
    let els = render(&file, &["--view", "lateral"], "pelvis_lateral.svg");
    assert_eq!(with_class(&els, "element").len(), 100);
    let js = with_class(&els, "joint");
    let at = |n: &str| {
        let j = js.iter().find(|j| j.attr("data-joint") == Some(n)).unwrap();
        (j.num("cx"), j.num("cy"))
    };
    let (a, b) = (at("hip_r"), at("hip_l"));
    assert!((a.0 - b.0).abs() < 0.2 && (a.1 - b.1).abs() < 0.2);
}

#[test]
fn render_applies_set_to_the_posture() {
    // An arm rotating about z at the origin; the muscle's insertion at
    // (100, 0, 100) mm on the arm is at (0, 100, 100) mm when theta = 90°.
    let p = tmp("arm.pelv");
    std::fs::write(
        &p,
        r#"param theta = 0 deg
link arm { origin (0, 0, 0) m  rotate z by theta }
joint pivot between ground and arm at arm (0, 0, 0) m
muscle m { path ground (0, 0.2, 0.1) m -> arm (0.1, 0, 0.1) m  pcsa 100 mm2 }
load weight { on arm at arm (0.2, 0, 0) m  force (0, -10, 0) N }
stage e { minimize max(stress(muscles)) }
"#,
    )
    .unwrap();
    for (set, dx_mm, dy_mm) in [("theta=0deg", 100.0, -200.0), ("theta=90deg", 0.0, -100.0)] {
        let els = render(&p, &["--view", "lateral", "--set", set], "arm.svg");
        let bar = els.iter().position(|e| e.class() == "scale-bar").unwrap();
        let line = els
            .iter()
            .find(|e| e.parent == Some(bar) && e.name == "line")
            .unwrap();
        let per_mm = (line.num("x2") - line.num("x1")) / 100.0;
        let m = with_class(&els, "element");
        assert_eq!(m.len(), 1);
        let pts = path_points(m[0].attr("d").unwrap());
        let (dx, dy) = (pts[1].0 - pts[0].0, pts[0].1 - pts[1].1);
        assert!((dx - dx_mm * per_mm).abs() < 0.3, "{set}: dx {dx}");
        assert!((dy - dy_mm * per_mm).abs() < 0.3, "{set}: dy {dy}");
        let i = els.iter().position(|e| e.class() == "posture").unwrap();
        let want = format!("theta = {} deg", if set.contains("90") { 90 } else { 0 });
        assert!(text_of(&els, i).contains(&want), "{}", text_of(&els, i));
    }
}

// ------------------------------------------------- x axis, joints, arrows

/// The x scale from the x ticks: (pixel of 0, pixels per unit).
fn x_scale(els: &[El]) -> (f64, f64) {
    let group = els
        .iter()
        .position(|e| e.class() == "ticks x")
        .expect("x ticks");
    let ticks: Vec<(f64, f64)> = els
        .iter()
        .enumerate()
        .filter(|(_, e)| e.parent == Some(group) && e.class() == "tick")
        .map(|(i, e)| (text_of(els, i).parse::<f64>().unwrap(), e.num("x")))
        .collect();
    let (v0, p0) = ticks[0];
    let (v1, p1) = ticks[ticks.len() - 1];
    let per = (p1 - p0) / (v1 - v0);
    (p0 - v0 * per, per)
}

#[test]
fn plot_against_another_param_groups_by_the_first_sweep() {
    // x = w, one line per arm: m1's stress is 0.16 M / 3 MPa with M = w * arm.
    let els = plot(&beam_file("x_w"), "grid", &["--x", "w"], "grid_x_w.svg");
    assert_eq!(els[0].attr("data-x"), Some("w"));
    assert_eq!(axis_label(&els, "x"), "w (N)");
    let series = with_class(&els, "series");
    assert_eq!(series.len(), 8, "2 elements × 4 arms");
    let (x0, xper) = x_scale(&els);
    let (_, _, ytop) = y_scale(&els);
    for arm_mm in [150.0, 200.0, 250.0, 300.0] {
        let group = format!("arm = {arm_mm} mm");
        let s = series
            .iter()
            .find(|s| s.attr("data-element") == Some("m1") && s.attr("data-group") == Some(&group))
            .unwrap_or_else(|| panic!("no m1 series for {group}"));
        let xs: Vec<f64> = path_points(s.attr("d").unwrap())
            .iter()
            .map(|(x, _)| (x - x0) / xper)
            .collect();
        assert_eq!(xs.len(), 2);
        assert!(
            (xs[0] - 50.0).abs() < 0.1 && (xs[1] - 100.0).abs() < 0.1,
            "{xs:?}"
        );
        for (w, v) in xs.iter().zip(series_values(&els, s)) {
            let expect = 0.16 * w * arm_mm / 1000.0 / 3.0;
            assert!(
                (v - expect).abs() < 3.0 * PLOT_TOL_FRACTION * ytop,
                "{group} w {w}: {v} vs {expect}"
            );
        }
    }
}

#[test]
fn plot_of_a_joint_component_follows_the_equilibrium() {
    // The beam's equilibrium: r_y + f1 + f2 = w, with f1 + f2 = 38 M / 3 N,
    // so the hinge's y reaction is w (1 - 38 arm / 3) = 100 - 1266.7 arm.
    let els = plot(
        &beam_file("joint"),
        "reach",
        &["--plot-joints", "hinge.y"],
        "reach_joint.svg",
    );
    assert_eq!(axis_label(&els, "y"), "joint reaction (N)");
    let series = with_class(&els, "series");
    assert_eq!(series.len(), 1);
    assert_eq!(series[0].attr("data-joint"), Some("hinge"));
    assert_eq!(series[0].attr("data-component"), Some("y"));
    let (x0, xper) = x_scale(&els);
    let (_, _, ytop) = y_scale(&els);
    let xs: Vec<f64> = path_points(series[0].attr("d").unwrap())
        .iter()
        .map(|(x, _)| (x - x0) / xper)
        .collect();
    let ys = series_values(&els, series[0]);
    assert_eq!(ys.len(), 4);
    let span = ytop.abs().max(300.0);
    for (arm_mm, y) in xs.iter().zip(ys) {
        let expect = 100.0 * (1.0 - 38.0 * arm_mm / 1000.0 / 3.0);
        assert!(
            (y - expect).abs() < 3.0 * PLOT_TOL_FRACTION * span,
            "arm {arm_mm}: {y} vs {expect}"
        );
    }
}

#[test]
fn plot_refuses_series_of_two_units_and_unknown_joints() {
    for (args, words) in [
        (
            vec!["--plot-joints", "hinge.y", "--plot-elements", "m1"],
            "one plot has one unit",
        ),
        (vec!["--plot-joints", "hinje.y"], "did you mean `hinge`"),
        (vec!["--plot-joints", "hinge.mz"], "ball joint"),
        (vec!["--plot-joints", "hinge"], "names no component"),
        (vec!["--x", "am"], "did you mean `arm`"),
    ] {
        let svg = tmp("refused.svg");
        let out = bin()
            .arg("run")
            .arg(beam_file("refuse"))
            .args(["--study", "reach", "--plot"])
            .arg(&svg)
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("E0402") && err.contains(words),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn superior_view_puts_anterior_up_and_the_right_to_the_right() {
    let file = beam_file("superior");
    let els = render(&file, &["--view", "superior"], "beam_superior.svg");
    assert_eq!(els[0].attr("data-view"), Some("superior"));
    let bar = els.iter().position(|e| e.class() == "scale-bar").unwrap();
    let line = els
        .iter()
        .find(|e| e.parent == Some(bar) && e.name == "line")
        .unwrap();
    let per_mm = (line.num("x2") - line.num("x1")) / 100.0;
    let first = |name: &str| {
        let p = with_class(&els, "element")
            .into_iter()
            .find(|p| p.attr("data-element") == Some(name))
            .unwrap();
        path_points(p.attr("d").unwrap())[0]
    };
    // Seen from above the vertical lines are points; m2 is 50 mm anterior
    // (+x) of m1: 50 mm higher on the page, at the same z.
    let (m1, m2) = (first("m1"), first("m2"));
    assert!(((m1.1 - m2.1) - 50.0 * per_mm).abs() < 0.3, "{m1:?} {m2:?}");
    assert!((m1.0 - m2.0).abs() < 0.2);
    // A point on the body's right (+z) lies to the viewer's right.
    let model = "link a { point p (0, 0, 0) mm  point q (0, 0, 100) mm  point r (0, 100, 0) mm }\n\
                 joint j between ground and a at a.p\n\
                 muscle m { path ground (0, 0, 50) mm -> a.q  pcsa 1 cm2 }\n\
                 load w { on a at a.r force (0, 0, -10) N }\n\
                 stage s { minimize sum(force(muscles)) }\n";
    let f = tmp("right.pelv");
    std::fs::write(&f, model).unwrap();
    let els = render(&f, &["--view", "superior"], "right_superior.svg");
    let pt = |n: &str| {
        let p = with_class(&els, "point")
            .into_iter()
            .find(|p| p.attr("data-point") == Some(n))
            .unwrap();
        (p.num("cx"), p.num("cy"))
    };
    assert!(pt("a.q").0 > pt("a.p").0 + 10.0, "the right on the right");
}

#[test]
fn loads_and_weights_are_arrows_along_their_force() {
    let model = "link arm { point j (0, 0, 0) mm  point tip (300, 0, 0) mm  mass 2 kg at (150, 0, 0) mm }\n\
                 joint elbow between ground and arm at arm.j { hinge (0, 0, 1) }\n\
                 muscle m { path ground (50, 200, 0) mm -> arm (50, 0, 0) mm  pcsa 1 cm2 }\n\
                 load hand { on arm at arm.tip force (40, -30, 0) N moment (0, 0, 5) N*m }\n\
                 stage s { minimize sum(force(muscles)) }\n";
    let f = tmp("arrows.pelv");
    std::fs::write(&f, model).unwrap();
    let els = render(&f, &["--view", "lateral"], "arrows.svg");
    let arrows = with_class(&els, "arrow");
    assert_eq!(arrows.len(), 2, "the load and the arm's weight");
    let shaft = |key: &str| {
        let g = els
            .iter()
            .position(|e| e.class() == "arrow" && e.attrs.iter().any(|(k, _)| k == key))
            .unwrap();
        let l = els
            .iter()
            .find(|e| e.parent == Some(g) && e.class() == "arrow-shaft")
            .unwrap();
        (l.num("x2") - l.num("x1"), l.num("y2") - l.num("y1"), g)
    };
    // The load (40, -30) N: right and down (page y grows down), 3:4; the
    // weight straight down, shorter (19.6 N against 50 N).
    let (dx, dy, g) = shaft("data-load");
    assert!(
        dx > 0.0 && dy > 0.0 && (dy / dx - 0.75).abs() < 0.02,
        "{dx} {dy}"
    );
    assert_eq!(
        els[g].attr("data-force"),
        Some("40.000000 -30.000000 0.000000")
    );
    let sense = els
        .iter()
        .find(|e| e.parent == Some(g) && e.class() == "arrow-moment")
        .and_then(|e| e.attr("data-sense"));
    assert_eq!(
        sense,
        Some("ccw"),
        "+z toward the viewer turns counter-clockwise"
    );
    let (mx, my, _) = shaft("data-mass");
    assert!(mx.abs() < 0.1 && my > 0.0);
    let load_len = dx.hypot(dy);
    assert!(
        (my / load_len - 2.0 * 9.81 / 50.0).abs() < 0.01,
        "{my} / {load_len}"
    );
}

#[test]
fn fixed_links_are_drawn_apart() {
    let model = "link base { fixed point a (0, 0, 0) mm  point b (100, 0, 0) mm  point c (0, 100, 0) mm }\n\
                 link arm { point j (0, 0, 0) mm  point tip (300, 0, 0) mm  point up (0, 50, 0) mm }\n\
                 joint elbow between base and arm at arm.j\n\
                 muscle m { path base.c -> arm.tip  pcsa 1 cm2 }\n\
                 load hand { on arm at arm.tip force (0, -30, 0) N }\n\
                 stage s { minimize sum(force(muscles)) }\n";
    let f = tmp("fixed.pelv");
    std::fs::write(&f, model).unwrap();
    let els = render(&f, &["--view", "lateral"], "fixed.svg");
    let links: Vec<&El> = els
        .iter()
        .filter(|e| e.class().starts_with("link") && e.attr("data-link").is_some())
        .collect();
    let base = links
        .iter()
        .find(|l| l.attr("data-link") == Some("base"))
        .unwrap();
    let arm = links
        .iter()
        .find(|l| l.attr("data-link") == Some("arm"))
        .unwrap();
    assert_eq!(base.class(), "link fixed");
    assert_eq!(base.attr("fill"), Some("url(#fixed-hatch)"));
    assert_eq!(arm.class(), "link");
    assert!(with_class(&els, "legend-entry")
        .iter()
        .any(|e| e.attr("data-entry") == Some("fixed")));
}

#[test]
fn labels_stay_inside_the_page_and_apart_in_every_view() {
    let file = root().join("lib-models/pelvis/pelvis.pelv");
    for view in ["ventral", "lateral", "superior"] {
        let els = render(
            &file,
            &[
                "--view",
                view,
                "--set",
                "hand_load=100N",
                "--set",
                "hand_x=300mm",
            ],
            &format!("labels_{view}.svg"),
        );
        let (w, h) = (els[0].num("width"), els[0].num("height"));
        let boxes: Vec<[f64; 4]> = els
            .iter()
            .filter_map(|e| e.attr("data-box"))
            .map(|b| {
                let v: Vec<f64> = b.split(' ').map(|x| x.parse().unwrap()).collect();
                [v[0], v[1], v[2], v[3]]
            })
            .collect();
        assert!(boxes.len() >= 8, "{view}: the title, 7 joints and the load");
        for (i, a) in boxes.iter().enumerate() {
            assert!(
                a[0] >= 0.0 && a[1] >= 0.0 && a[2] <= w && a[3] <= h,
                "{view}: {a:?} outside {w} x {h}"
            );
            for b in boxes.iter().skip(i + 1) {
                let apart = a[2] <= b[0] || b[2] <= a[0] || a[3] <= b[1] || b[3] <= a[1];
                assert!(apart, "{view}: {a:?} overlaps {b:?}");
            }
        }
    }
}
