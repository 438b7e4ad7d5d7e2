//! This checkout (`new`) against an older commit (`old`, see run.sh), in
//! alternation within each round, printing the medians of the rounds:
//!
//! - by default, `pelv::compile_str` on the generated models, and the
//!   growth per tenfold muscles;
//! - with `sweeps`, `pelv::study::run_study` on the pelvis sweeps of
//!   BENCHMARKS.md (hip flexion 0-60 deg in 0.06 and 0.5 deg steps, axial
//!   torque -40..40 N*m in 1 N*m steps), each build with the pelvis of its
//!   own tree, on the threads `RAYON_NUM_THREADS` gives (run.sh: 1). The
//!   compile is outside the time; everything the study does is inside.

#[path = "../../common/mod.rs"]
mod gen;

use std::time::Instant;

/// Milliseconds per compile of `text`, over `reps` compiles.
fn time(compile: &dyn Fn(&str) -> bool, text: &str, reps: usize) -> f64 {
    let start = Instant::now();
    for _ in 0..reps {
        assert!(compile(text), "the generated model has errors");
    }
    start.elapsed().as_secs_f64() * 1e3 / reps as f64
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The pelvis sweeps: a name and the study's body.
const SWEEPS: [(&str, &str); 3] = [
    (
        "hip 0.06 deg, 1,001",
        "sweep hip_flexion from 0 deg to 60 deg step 0.06 deg",
    ),
    (
        "hip 0.5 deg, 121",
        "sweep hip_flexion from 0 deg to 60 deg step 0.5 deg",
    ),
    (
        "axial 1 N*m, 81",
        "sweep axial_torque from -40 N*m to 40 N*m step 1 N*m",
    ),
];

/// Reads files, with the study's text in memory.
macro_rules! loader {
    ($name:ident, $krate:ident) => {
        struct $name(String, String);
        impl $krate::resolve::Loader for $name {
            fn load(&mut self, path: &str) -> Result<String, String> {
                if path == self.0 {
                    return Ok(self.1.clone());
                }
                std::fs::read_to_string(path).map_err(|e| e.to_string())
            }
        }
    };
}
loader!(NewLoader, pelv);
loader!(OldLoader, pelv_old);

/// The study file `s` of `body`, importing the pelvis of the tree `root`.
fn study_text(root: &str, body: &str) -> (String, String) {
    let file = format!("{root}/examples/__two_builds.pelv");
    let text = format!("import \"../lib-models/pelvis/pelvis.pelv\"\nstudy s {{ {body} }}\n");
    (file, text)
}

/// Milliseconds per posture of each sweep, both builds in turn per round.
fn sweeps(rounds: usize) {
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let canon = |p: std::path::PathBuf| {
        std::fs::canonicalize(p)
            .expect("the tree")
            .to_string_lossy()
            .into_owned()
    };
    let new_root = &canon(here.join("../.."));
    let old_root = &canon(here.join("../../target/two-builds/old"));
    println!("ms per posture of run_study, median of {rounds} rounds (both stages, one chunk start per 128 postures)");
    for (name, body) in SWEEPS {
        let (f, t) = study_text(new_root, body);
        let cn = pelv::compile(&f.clone(), &mut NewLoader(f, t));
        let (f, t) = study_text(old_root, body);
        let co = pelv_old::compile(&f.clone(), &mut OldLoader(f, t));
        assert!(!cn.has_errors(), "{:?}", cn.diags);
        assert!(!co.has_errors(), "{:?}", co.diags);
        let (sn, so) = (
            cn.model.study_by_name("s").expect("study"),
            co.model.study_by_name("s").expect("study"),
        );
        let (ln, lo) = (
            cn.layout.as_ref().expect("layout"),
            co.layout.as_ref().expect("layout"),
        );
        let n = pelv::study::postures(sn, &[]).len() as f64;
        let (mut t_old, mut t_new) = (Vec::new(), Vec::new());
        let (mut fb_old, mut fb_new) = (0, 0);
        for _ in 0..rounds {
            let start = Instant::now();
            let r = pelv_old::study::run_study(&co.model, lo, so, &[], true, &|| {});
            t_old.push(start.elapsed().as_secs_f64() * 1e3 / n);
            assert!(r.solutions.iter().all(Result::is_ok));
            fb_old = r.fallbacks;
            let start = Instant::now();
            let r = pelv::study::run_study(&cn.model, ln, sn, &[], true, &|| {});
            t_new.push(start.elapsed().as_secs_f64() * 1e3 / n);
            assert!(r.solutions.iter().all(Result::is_ok));
            fb_new = r.fallbacks;
        }
        println!(
            "{name:22} old {:.4}  new {:.4}  new/old {:.3}   stage solves fallen back: old {fb_old}, new {fb_new}",
            median(&mut t_old),
            median(&mut t_new),
            median(&mut t_new) / median(&mut t_old)
        );
    }
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(9);
    if std::env::args().nth(2).as_deref() == Some("sweeps") {
        sweeps(rounds);
        return;
    }
    let sizes = [100usize, 1_000, 10_000];
    let texts: Vec<String> = sizes.iter().map(|&n| gen::generated(n)).collect();
    let new = |t: &str| !pelv::compile_str("generated.pelv", t).has_errors();
    let old = |t: &str| !pelv_old::compile_str("generated.pelv", t).has_errors();
    let (mut t_old, mut t_new) = (vec![Vec::new(); 3], vec![Vec::new(); 3]);
    for _ in 0..rounds {
        for (k, (text, n)) in texts.iter().zip(sizes).enumerate() {
            // About as long a sample for every size.
            let reps = (2_000 / n).max(1);
            t_old[k].push(time(&old, text, reps));
            t_new[k].push(time(&new, text, reps));
        }
    }
    println!("ms per compile, median of {rounds} rounds (100 / 1,000 / 10,000 muscles), growth per decade");
    for (name, t) in [("old", &mut t_old), ("new", &mut t_new)] {
        let m: Vec<f64> = t.iter_mut().map(|v| median(v)).collect();
        if let [a, b, c] = m[..] {
            println!(
                "{name}  {a:.3} / {b:.2} / {c:.1}   x{:.1} x{:.1}",
                b / a,
                c / b
            );
        }
    }
}
