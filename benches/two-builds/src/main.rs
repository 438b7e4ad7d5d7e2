//! `pelv::compile_str` of this checkout (`new`) and of an older commit
//! (`old`, see run.sh) on the generated models, in alternation within each
//! round: the medians of the rounds and the growth per tenfold muscles.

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

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(9);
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
