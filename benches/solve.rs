//! Solve time per posture (both stages of `pelv::solve::solve_posture`:
//! numbers, lowering, Clarabel, residual) for the worked example, the pelvis
//! model and generated models; and a 61-posture trunk flexion sweep of the
//! pelvis model through `run_study`, with solver reuse and with a rebuild at
//! every posture.
//!
//!     cargo bench --bench solve

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use pelv::check::Compiled;
use pelv::eval::env_for;
use pelv::model::ParamId;
use pelv::solve::{solve_posture, Solvers};
use std::hint::black_box;
use std::time::Duration;

mod common;
use common::*;

/// The values of `param` a sweep visits: `n` evenly from `lo` to `hi` (rad).
fn angles(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Solves one posture; panics on failure (a benchmark of a failing solve
/// would time the error path).
fn solve_at(c: &Compiled, over: &[(ParamId, f64)], solvers: &mut Solvers, reuse: bool) -> f64 {
    let lay = c.layout.as_ref().expect("layout");
    let mut diags = Vec::new();
    let env = env_for(&c.model, over, &mut diags);
    assert!(diags.is_empty(), "{diags:?}");
    match solve_posture(&c.model, lay, env, &[], solvers, reuse) {
        Ok(s) => {
            assert!(s.stages.iter().all(|st| st.status == "solved"));
            s.residual
        }
        Err(f) => panic!("solve failed: {:?}", f.diags),
    }
}

struct Case {
    name: String,
    compiled: Compiled,
    /// The swept param and its 61 values, for the sweep benches.
    sweep: Option<(ParamId, Vec<f64>)>,
}

fn cases(with_10k: bool) -> Vec<Case> {
    let deg = std::f64::consts::PI / 180.0;
    let mut v = vec![Case {
        name: "worked_beam".into(),
        compiled: compile_file("examples/worked_beam.pelv"),
        sweep: None,
    }];
    let pelvis = pelvis_sweep61();
    let tf = pelvis
        .model
        .param_by_name("trunk_flexion")
        .expect("trunk_flexion");
    v.push(Case {
        name: "pelvis".into(),
        compiled: pelvis,
        sweep: Some((tf, angles(0.0, 60.0 * deg, 61))),
    });
    let mut ns = vec![100usize, 1_000];
    if with_10k {
        ns.push(10_000);
    }
    for n in ns {
        let c = compile_generated(n);
        let a = c.model.param_by_name("angle").expect("angle");
        v.push(Case {
            name: format!("generated_{n}"),
            compiled: c,
            sweep: Some((a, angles(-30.0 * deg, 30.0 * deg, 61))),
        });
    }
    v
}

/// Whether a printed (non-criterion) part runs: always without a filter
/// (`cargo bench --bench solve`), else when the filter names it
/// (`cargo bench --bench solve -- threads`).
fn wanted(name: &str) -> bool {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    filters.is_empty() || filters.iter().any(|f| name.contains(f.as_str()))
}

/// Lowering both stages of the pelvis model at a posture of its sweep:
/// afresh (`lower_stage`) and in place (`lower_stage_in`, the kept lowering
/// of the previous posture refilled), as criterion measurements.
fn lowering(c: &mut Criterion) {
    use pelv::lower::{lower_stage, lower_stage_in, posture};
    let mut g = c.benchmark_group("lower_pelvis_both_stages");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    let c = pelvis_sweep61();
    let lay = c.layout.as_ref().expect("layout");
    let tf = c.model.param_by_name("trunk_flexion").expect("param");
    let nums: Vec<_> = angles(0.0, 60f64.to_radians(), 61)
        .iter()
        .map(|v| {
            let mut d = Vec::new();
            let env = env_for(&c.model, &[(tf, *v)], &mut d);
            let (mut n, _) = posture(&c.model, lay, env, &mut d);
            for (i, x) in n.env.stages.iter_mut().enumerate() {
                *x = 1.0 + i as f64;
            }
            n
        })
        .collect();
    let mut k = 0usize;
    g.bench_function("afresh", |b| {
        b.iter(|| {
            k += 1;
            let mut d = Vec::new();
            for s in c.model.stages.ids() {
                black_box(lower_stage(&c.model, lay, &nums[k % 61], s, &[], &mut d));
            }
        })
    });
    let mut kept = vec![None; c.model.stages.len()];
    g.bench_function("in_place", |b| {
        b.iter(|| {
            k += 1;
            let mut d = Vec::new();
            for (i, s) in c.model.stages.ids().enumerate() {
                black_box(lower_stage_in(
                    &c.model,
                    lay,
                    &nums[k % 61],
                    s,
                    &[],
                    &mut d,
                    &mut kept[i],
                ));
            }
        })
    });
    g.finish();
}

/// One posture from scratch: new solvers every time (what `pelv solve` does).
fn single_posture(c: &mut Criterion) {
    let mut g = c.benchmark_group("solve_posture_fresh");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for case in cases(true) {
        let over: Vec<(ParamId, f64)> = case
            .sweep
            .as_ref()
            .map(|(p, vals)| vec![(*p, vals[vals.len() / 2])])
            .unwrap_or_default();
        g.bench_function(BenchmarkId::from_parameter(&case.name), |b| {
            b.iter(|| {
                let mut solvers = Solvers::default();
                black_box(solve_at(&case.compiled, &over, &mut solvers, false))
            })
        });
    }
    g.finish();
}

/// One posture inside a sequential sweep: the solvers persist and every
/// iteration moves to the next of the 61 postures, updating (reuse) or
/// rebuilding (rebuild) each stage's solver.
fn sweep_posture(c: &mut Criterion) {
    let mut g = c.benchmark_group("solve_posture_in_sweep");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for case in cases(false) {
        let Some((p, vals)) = case.sweep.as_ref() else {
            continue;
        };
        for reuse in [true, false] {
            let label = format!("{}/{}", case.name, if reuse { "reuse" } else { "rebuild" });
            let mut solvers = Solvers::default();
            let mut k = 0usize;
            g.bench_function(BenchmarkId::from_parameter(label), |b| {
                b.iter(|| {
                    let over = [(*p, vals[k % vals.len()])];
                    k += 1;
                    black_box(solve_at(&case.compiled, &over, &mut solvers, reuse))
                })
            });
            // Every solve after the first of each stage should be an update
            // (a stalled update falls back to a rebuild, counted too).
            eprintln!(
                "  {}: {} solver updates, {} builds",
                case.name, solvers.updates, solvers.rebuilds
            );
            if reuse && solvers.rebuilds + solvers.updates > 2 * case.compiled.model.stages.len() {
                assert!(solvers.updates > 0, "{}: reuse never updated", case.name);
            }
        }
    }
    g.finish();
}

/// The whole 61-posture study through `run_study` (rayon chunks, one
/// solver per stage and chunk), with and without reuse.
fn study(c: &mut Criterion) {
    let mut g = c.benchmark_group("study_61");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4));
    let pelvis = pelvis_sweep61();
    let gen = compile_generated(100);
    for (name, c, study) in [
        ("pelvis_flexion", &pelvis, "flexion61"),
        ("generated_100", &gen, "sweep"),
    ] {
        let st = c.model.study_by_name(study).expect("study");
        let lay = c.layout.as_ref().expect("layout");
        assert_eq!(pelv::study::postures(st, &[]).len(), 61);
        for reuse in [true, false] {
            let label = format!("{name}/{}", if reuse { "reuse" } else { "rebuild" });
            g.bench_function(BenchmarkId::from_parameter(label), |b| {
                b.iter(|| {
                    let run = pelv::study::run_study(&c.model, lay, st, &[], reuse, &|| {});
                    assert!(run.solutions.iter().all(Result::is_ok));
                    if reuse {
                        // A posture with reuse is either certified on the
                        // fast path or solved by an updated solver (a
                        // one-stage QP model is all certified: no update).
                        assert!(run.updates + run.certified > 0);
                    } else {
                        assert_eq!(run.updates + run.certified, 0);
                    }
                    run
                })
            });
        }
    }
    g.finish();
}

/// Where a posture's time goes, for the pelvis model over its 61 postures
/// as a study runs them on one thread (solver reuse and the certified fast
/// path, one chunk): kinematics (poses), the rest of the numbers
/// (coefficients, scales), the lowering of both stages afresh and in place
/// (refilled, as the study does), the stage solves (fast path or Clarabel,
/// as `StageOutcome::solve_time_s` reports them), the output (the study's
/// CSV text, per posture) and the rest of `solve_posture` (objectives,
/// residual, net moments, bindings). Printed, not a criterion measurement.
/// Then Clarabel alone on the two lowered problems with pelv's settings
/// and with iterative refinement off, to show what the solver's own options
/// are worth.
fn breakdown(_c: &mut Criterion) {
    use pelv::lower::{lower_stage, lower_stage_in, numbers, posture};
    use std::time::Instant;
    if !wanted("breakdown") {
        return;
    }
    let c = pelvis_sweep61();
    let lay = c.layout.as_ref().expect("layout");
    let tf = c.model.param_by_name("trunk_flexion").expect("param");
    let vals = angles(0.0, 60f64.to_radians(), 61);
    let rounds = 5;
    let (mut t_total, mut t_solve, mut t_kin, mut t_num) = (0.0, 0.0, 0.0, 0.0);
    let (mut t_low, mut t_refill, mut t_out) = (0.0, 0.0, 0.0);
    let mut iters = [0u32; 2];
    let mut paths = [0usize; 3];
    let mut kept = vec![None; c.model.stages.len()];
    for _ in 0..rounds {
        let mut solvers = Solvers {
            fast: true,
            brief: true,
            ..Solvers::default()
        };
        let mut rows = Vec::new();
        for v in &vals {
            let mut diags = Vec::new();
            let env = env_for(&c.model, &[(tf, *v)], &mut diags);
            let t0 = Instant::now();
            black_box(pelv::kinematics::poses(&c.model, &env, &mut diags));
            t_kin += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let (mut nums, _) = posture(&c.model, lay, env.clone(), &mut diags);
            t_num += t0.elapsed().as_secs_f64();
            for (i, x) in nums.env.stages.iter_mut().enumerate() {
                *x = 1.0 + i as f64;
            }
            let t0 = Instant::now();
            for s in c.model.stages.ids() {
                black_box(lower_stage(&c.model, lay, &nums, s, &[], &mut diags));
            }
            t_low += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            for (k, s) in c.model.stages.ids().enumerate() {
                black_box(lower_stage_in(
                    &c.model,
                    lay,
                    &nums,
                    s,
                    &[],
                    &mut diags,
                    &mut kept[k],
                ));
            }
            t_refill += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let sol = solve_posture(&c.model, lay, env, &[], &mut solvers, true).expect("solves");
            t_total += t0.elapsed().as_secs_f64();
            for (i, st) in sol.stages.iter().enumerate() {
                t_solve += st.solve_time_s;
                paths[match st.path {
                    pelv::solve::Path::Clarabel => 0,
                    pelv::solve::Path::Certified => 1,
                    pelv::solve::Path::Fallback => 2,
                }] += 1;
                if let Some(n) = iters.get_mut(i) {
                    *n += st.iterations;
                }
            }
            rows.push(Ok(sol));
        }
        let t0 = Instant::now();
        black_box(pelv::report::study_csv(&c.model, &[tf], &rows));
        t_out += t0.elapsed().as_secs_f64();
    }
    let n = (rounds * vals.len()) as f64;
    let ms = |t: f64| 1e3 * t / n;
    eprintln!(
        "breakdown pelvis, per posture over {n} postures (one thread, reuse, fast path): \
         kinematics {:.4} ms, numbers (with kinematics) {:.4} ms, lowering both stages afresh {:.4} ms / in place {:.4} ms, \
         stage solves {:.4} ms, output (CSV) {:.4} ms; solve_posture {:.4} ms = numbers + lowering in place + solves + rest {:.4} ms; \
         stage solves: {} Clarabel, {} certified, {} fell back; mean Clarabel iterations {:.1} + {:.1}",
        ms(t_kin),
        ms(t_num),
        ms(t_low),
        ms(t_refill),
        ms(t_solve),
        ms(t_out),
        ms(t_total),
        ms(t_total - t_num - t_refill - t_solve),
        paths[0],
        paths[1],
        paths[2],
        iters[0] as f64 / n,
        iters[1] as f64 / n
    );

    // Clarabel alone on the lowered problems at 30 deg.
    use clarabel::solver::{DefaultSolver, IPSolver};
    let mut diags = Vec::new();
    let env = env_for(&c.model, &[(tf, 30f64.to_radians())], &mut diags);
    let sol = solve_posture(
        &c.model,
        lay,
        env.clone(),
        &[],
        &mut Solvers::default(),
        false,
    )
    .expect("solves");
    let mut nums = numbers(&c.model, lay, env, &mut diags);
    let factors: Vec<f64> = c
        .model
        .stages
        .values()
        .map(|s| s.objective.report_unit().1)
        .collect();
    for (i, st) in sol.stages.iter().enumerate() {
        nums.env.stages[i] = st.objective * factors[i];
    }
    let problems: Vec<_> = c
        .model
        .stages
        .ids()
        .map(|s| lower_stage(&c.model, lay, &nums, s, &[], &mut diags))
        .collect();
    let base = pelv::solve::settings();
    let mut no_ir = base.clone();
    no_ir.iterative_refinement_enable = false;
    for (label, set) in [("pelv settings", base), ("no iterative refinement", no_ir)] {
        let reps = 50;
        let mut line = format!("clarabel alone ({label}):");
        for p in &problems {
            let cones = pelv::solve::cones(p);
            let t0 = Instant::now();
            let mut it = 0;
            let mut obj = 0.0;
            for _ in 0..reps {
                let mut s = DefaultSolver::new(&p.p, &p.q, &p.a, &p.b, &cones, set.clone())
                    .expect("solver");
                s.solve();
                it = s.solution.iterations;
                obj = s.solution.obj_val;
            }
            let t = t0.elapsed().as_secs_f64() / reps as f64;
            line += &format!(
                " {} {}x{} {:.3} ms ({} iterations, objective {:.9e});",
                p.name,
                p.rows.len(),
                p.cols.len(),
                1e3 * t,
                it,
                obj
            );
        }
        eprintln!("{line}");
    }

    // The same comparison over all 61 postures: both stages solved with
    // pelv's settings and without iterative refinement (stage 2 bounded by
    // the stage-1 optimum of pelv's settings in both), worst relative
    // difference of the objectives and worst time ratio.
    let mut worst = [0.0f64; 2];
    let (mut t_def, mut t_noir) = (0.0, 0.0);
    let solve_with = |p: &pelv::lower::StageProblem,
                      set: &clarabel::solver::DefaultSettings<f64>|
     -> (f64, f64, bool, Vec<f64>) {
        let cones = pelv::solve::cones(p);
        // the fastest of five, against the noise of a shared machine
        let mut best = f64::INFINITY;
        let mut last = None;
        for _ in 0..5 {
            let t0 = Instant::now();
            let mut s =
                DefaultSolver::new(&p.p, &p.q, &p.a, &p.b, &cones, set.clone()).expect("solver");
            s.solve();
            best = best.min(t0.elapsed().as_secs_f64());
            last = Some(s);
        }
        let s = last.expect("solved");
        let ok = matches!(s.solution.status, clarabel::solver::SolverStatus::Solved);
        (s.solution.obj_val, best, ok, s.solution.x.clone())
    };
    // the unscaled equilibrium residual of a stage's solution, N and N*m
    let ne = c.model.elements.len();
    let nj = c.model.joints.len();
    let residual = |nums: &pelv::lower::Numbers, x: &[f64]| {
        let forces: Vec<f64> = (0..ne).map(|e| x[e] * nums.elem_scale[e]).collect();
        let joints: Vec<[f64; 3]> = (0..nj)
            .map(|j| [0, 1, 2].map(|k| x[ne + 3 * j + k] * lay.f0))
            .collect();
        // The pelvis has ball joints only: no moment columns.
        pelv::solve::residual(lay, nums, &forces, &joints, &vec![None; nj])
    };
    let mut worst_res = [0.0f64; 2];
    let mut all_solved = true;
    for v in &vals {
        let mut diags = Vec::new();
        let env = env_for(&c.model, &[(tf, *v)], &mut diags);
        let sol = solve_posture(
            &c.model,
            lay,
            env.clone(),
            &[],
            &mut Solvers::default(),
            false,
        )
        .expect("solves");
        let mut nums = numbers(&c.model, lay, env, &mut diags);
        for (i, st) in sol.stages.iter().enumerate() {
            nums.env.stages[i] = st.objective * factors[i];
        }
        for (i, s) in c.model.stages.ids().enumerate().take(2) {
            let p = lower_stage(&c.model, lay, &nums, s, &[], &mut diags);
            let (a, ta, oka, xa) = solve_with(&p, &pelv::solve::settings());
            let mut set = pelv::solve::settings();
            set.iterative_refinement_enable = false;
            let (b, tb, okb, xb) = solve_with(&p, &set);
            worst_res[0] = worst_res[0].max(residual(&nums, &xa));
            worst_res[1] = worst_res[1].max(residual(&nums, &xb));
            all_solved &= oka && okb;
            worst[i] = worst[i].max((a - b).abs() / a.abs().max(1e-12));
            t_def += ta;
            t_noir += tb;
        }
    }
    eprintln!(
        "iterative refinement off, 61 postures: all solved {all_solved}; worst relative objective difference endurance {:.1e}, synergy {:.1e}; worst equilibrium residual {:.1e} (pelv's settings) vs {:.1e} (N, N*m); Clarabel time (fastest of 5 per solve) {:.2} of pelv's settings",
        worst[0],
        worst[1],
        worst_res[0],
        worst_res[1],
        t_noir / t_def
    );
}

/// A 1,000-posture pelvis study (trunk flexion 0 to 49.95 deg in steps of
/// 0.05 deg) through `run_study` as `pelv run` runs it (reuse, fast path),
/// on a rayon pool of one thread and of two, interleaved round by round;
/// prints each round and the ratio of the fastest runs. Printed, not a
/// criterion measurement: the ratio is what to read, on an idle machine.
fn threads(_c: &mut Criterion) {
    use std::time::Instant;
    if !wanted("threads") {
        return;
    }
    let mut l = FileLoader::default();
    let root = path("examples/__bench_sweep1000.pelv");
    l.overlay.insert(
        root.clone(),
        "import \"../lib-models/pelvis/pelvis.pelv\"\n\
         study flexion1000 { sweep trunk_flexion from 0 deg to 49.95 deg step 0.05 deg }\n"
            .to_string(),
    );
    let c = pelv::compile(&root, &mut l);
    assert!(!c.has_errors(), "{:?}", c.diags);
    let st = c.model.study_by_name("flexion1000").expect("study");
    let lay = c.layout.as_ref().expect("layout");
    assert_eq!(pelv::study::postures(st, &[]).len(), 1000);
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&k| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .expect("pool")
        })
        .collect();
    let mut best = [f64::INFINITY; 2];
    let mut csv: Vec<String> = Vec::new();
    for round in 0..3 {
        for (k, pool) in pools.iter().enumerate() {
            let t0 = Instant::now();
            let run = pool.install(|| pelv::study::run_study(&c.model, lay, st, &[], true, &|| {}));
            let t = t0.elapsed().as_secs_f64();
            best[k] = best[k].min(t);
            assert!(run.solutions.iter().all(Result::is_ok));
            let rows: Vec<_> = run
                .solutions
                .into_iter()
                .map(|r| r.map_err(|_| String::new()))
                .collect();
            csv.push(pelv::report::study_csv(
                &c.model,
                &pelv::study::reported_params(st),
                &rows,
            ));
            eprintln!(
                "threads: round {round}, {} thread(s): {:.3} s ({:.3} ms a posture)",
                k + 1,
                t,
                t
            );
        }
    }
    assert!(
        csv.windows(2).all(|w| w[0] == w[1]),
        "the CSV depends on the threads"
    );
    eprintln!(
        "threads: 1,000 pelvis postures, fastest of 3: one thread {:.3} s, two {:.3} s, speedup {:.2}",
        best[0],
        best[1],
        best[0] / best[1]
    );
}

/// Generated models of 1,000, 10,000 and 100,000 muscles (benches/common),
/// one posture each as `pelv solve` solves it: compile, `solve_posture`
/// (new solvers), and its parts: numbers, lowering, and per stage
/// Clarabel's setup (equilibration, KKT assembly, ordering, symbolic
/// factorisation) and solve, its iterations, the nonzeros of the KKT
/// matrix and of its LDLᵀ factor under Clarabel's ordering. Printed, with
/// each decade's ratio; `PELV_TIMERS=1` also prints Clarabel's own timers.
fn growth(_c: &mut Criterion) {
    use clarabel::solver::{DefaultSolver, IPSolver};
    use pelv::lower::{lower_stage, numbers};
    use std::time::Instant;
    if !wanted("growth") {
        return;
    }
    let mut last: Option<Vec<f64>> = None;
    for n in [1_000usize, 10_000, 100_000] {
        let text = generated(n);
        let t0 = Instant::now();
        let c = pelv::compile_str("generated.pelv", &text);
        let t_compile = t0.elapsed().as_secs_f64();
        assert!(!c.has_errors());
        let lay = c.layout.as_ref().expect("layout");
        let mut d = Vec::new();
        let env = env_for(&c.model, &[], &mut d);
        let t0 = Instant::now();
        let sol = solve_posture(
            &c.model,
            lay,
            env.clone(),
            &[],
            &mut Solvers::default(),
            false,
        )
        .expect("solves");
        let t_solve = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let mut nums = numbers(&c.model, lay, env, &mut d);
        let t_num = t0.elapsed().as_secs_f64();
        let (mut t_low, mut t_setup, mut t_clar) = (0.0, 0.0, 0.0);
        let (mut kkt, mut lnz, mut flops, mut iters) = (0usize, 0usize, 0usize, Vec::new());
        for (i, s) in c.model.stages.ids().enumerate() {
            let t0 = Instant::now();
            let p = lower_stage(&c.model, lay, &nums, s, &[], &mut d);
            t_low += t0.elapsed().as_secs_f64();
            let f = factor_counts(&p);
            kkt += f.kkt;
            lnz += f.factor;
            flops += f.flops;
            let cones = pelv::solve::cones(&p);
            let t0 = Instant::now();
            let mut solver = DefaultSolver::new(
                &p.p,
                &p.q,
                &p.a,
                &p.b,
                &cones,
                pelv::solve::stage_settings(&p, None),
            )
            .expect("solver");
            t_setup += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            solver.solve();
            t_clar += t0.elapsed().as_secs_f64();
            iters.push(solver.solution.iterations);
            if std::env::var_os("PELV_TIMERS").is_some() {
                println!("Clarabel's timers, {n} muscles, stage {}:", p.name);
                if let Some(t) = &solver.timers {
                    t.print();
                }
            }
            nums.env.stages[i] =
                sol.stages[i].objective * c.model.stages[s].objective.report_unit().1;
        }
        let row = vec![
            t_compile,
            t_solve,
            t_num,
            t_low,
            t_setup,
            t_clar,
            kkt as f64,
            lnz as f64,
            flops as f64,
        ];
        eprintln!(
            "growth {n} muscles: compile {:.1} ms; solve_posture {:.1} ms = numbers {:.1} + lowering {:.1} + Clarabel setup {:.1} + solve {:.1} ms (+ the rest); iterations {:?}; KKT nonzeros {kkt}, factor nonzeros {lnz} ({:.1} a muscle), factorisation multiply-adds {flops}",
            1e3 * t_compile,
            1e3 * t_solve,
            1e3 * t_num,
            1e3 * t_low,
            1e3 * t_setup,
            1e3 * t_clar,
            iters,
            lnz as f64 / n as f64
        );
        if let Some(prev) = &last {
            let r: Vec<String> = row
                .iter()
                .zip(prev)
                .map(|(a, b)| format!("{:.1}", a / b))
                .collect();
            eprintln!(
                "growth x10 muscles: compile x{}, solve_posture x{}, numbers x{}, lowering x{}, setup x{}, Clarabel solve x{}, KKT x{}, factor x{}, multiply-adds x{}",
                r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]
            );
        }
        last = Some(row);
    }
}

/// Every study of the pelvis experiments (examples/pelvis_*.pelv) as
/// `pelv run` runs it: `run_study` with reuse, compile excluded.
fn example_studies(c: &mut Criterion) {
    let mut g = c.benchmark_group("example_study");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    let mut files: Vec<String> = std::fs::read_dir(root().join("examples"))
        .expect("examples")
        .filter_map(|e| {
            let n = e.ok()?.file_name().to_string_lossy().into_owned();
            (n.starts_with("pelvis_") && n.ends_with(".pelv")).then_some(n)
        })
        .collect();
    files.sort();
    for f in files {
        let c = compile_file(&format!("examples/{f}"));
        let lay = c.layout.as_ref().expect("layout");
        for st in &c.model.studies {
            let n = pelv::study::postures(st, &[]).len();
            let label = format!("{}/{} ({n} postures)", f.trim_end_matches(".pelv"), st.name);
            g.bench_function(BenchmarkId::from_parameter(label), |b| {
                b.iter(|| {
                    let run = pelv::study::run_study(&c.model, lay, st, &[], true, &|| {});
                    assert!(run.solutions.iter().all(Result::is_ok), "{f} {}", st.name);
                    run
                })
            });
        }
    }
    g.finish();
}

criterion_group!(
    benches,
    breakdown,
    threads,
    growth,
    lowering,
    single_posture,
    sweep_posture,
    study,
    example_studies
);
criterion_main!(benches);
