//! The fast path's active-set solver (src/fast, issue 10) on problems with
//! known answers: a degenerate min-max LP whose optimum is a whole face, a
//! couple whose two muscles both sit on a bound (its row becomes empty), a
//! guess that must pivot (the dual ratio test), an infeasible problem that
//! is never certified, and on the pelvis: the hip sweep's regime change and
//! an infeasible posture of a study still reported as E0501 by the
//! fallback.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use clarabel::algebra::CscMatrix;
use pelv::fast::{self, Guess, Rejected};
use pelv::lower::{Cone, ProblemKind, StageProblem};
use pelv::model::StageId;
use pelv::span::Span;
use std::path::PathBuf;

/// `min qᵀx` (or `½xᵀdiag(p)x + qᵀx`) subject to the dense rows `eq`
/// (`a x = b`) then `le` (`a x <= b`).
fn problem(p: &[f64], q: &[f64], eq: &[(&[f64], f64)], le: &[(&[f64], f64)]) -> StageProblem {
    let n = q.len();
    let rows: Vec<(&[f64], f64)> = eq.iter().chain(le).copied().collect();
    let m = rows.len();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for c in 0..n {
        for (r, (a, _)) in rows.iter().enumerate() {
            if a[c] != 0.0 {
                rowval.push(r);
                nzval.push(a[c]);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, n, colptr, rowval, nzval);
    let (mut pc, mut pr, mut pv) = (vec![0], Vec::new(), Vec::new());
    for (c, v) in p.iter().enumerate().take(n) {
        if *v != 0.0 {
            pr.push(c);
            pv.push(*v);
        }
        pc.push(pr.len());
    }
    while pc.len() <= n {
        pc.push(pr.len());
    }
    let pm = CscMatrix::new(n, n, pc, pr, pv);
    let info = |name: String| pelv::lower::ColInfo {
        name,
        span: Span::GENERATED,
        unit: String::new(),
    };
    StageProblem {
        pattern: 0,
        stage: StageId(0),
        name: "test".into(),
        kind: if p.iter().any(|v| *v != 0.0) {
            ProblemKind::QP
        } else {
            ProblemKind::LP
        },
        cols: (0..n).map(|j| info(format!("x{j}"))).collect(),
        rows: (0..m)
            .map(|i| pelv::lower::RowInfo {
                name: format!("r{i}"),
                span: Span::GENERATED,
                kind: pelv::lower::RowKind::Aux,
            })
            .collect(),
        n_zero: eq.len(),
        n_nonneg: le.len(),
        cones: vec![Cone::Zero(eq.len()), Cone::NonNeg(le.len())],
        p: pm,
        q: q.to_vec(),
        a,
        b: rows.iter().map(|r| r.1).collect(),
        epigraph: None,
        obj_scale: 1.0,
    }
}

/// Clarabel's optimum of `p`.
fn clarabel_objective(p: &StageProblem) -> f64 {
    clarabel_answer(p).3
}

fn guess(p: &StageProblem, active: &[usize], x: Vec<f64>) -> Guess {
    let mut a = vec![false; p.n_nonneg];
    for k in active {
        a[*k] = true;
    }
    Guess {
        active: a,
        x,
        z: Vec::new(),
        order: None,
        reduced: None,
    }
}

/// The `<=` rows of a three-muscle min-max LP in columns x0 x1 x2 t: each
/// muscle at most t, and none pulling below 0.
const MIN_MAX_ROWS: [(&[f64], f64); 6] = [
    (&[1.0, 0.0, 0.0, -1.0], 0.0),
    (&[0.0, 1.0, 0.0, -1.0], 0.0),
    (&[0.0, 0.0, 1.0, -1.0], 0.0),
    (&[-1.0, 0.0, 0.0, 0.0], 0.0),
    (&[0.0, -1.0, 0.0, 0.0], 0.0),
    (&[0.0, 0.0, -1.0, 0.0], 0.0),
];

/// The min-max LP of [`MIN_MAX_ROWS`] with x0 + x1 = 1 (columns x0 x1 x2
/// t): t = 0.5 at x0 = x1 = 0.5, x2 anywhere in [0, 0.5].
fn min_max_with_free_x2() -> StageProblem {
    problem(
        &[0.0; 4],
        &[0.0, 0.0, 0.0, 1.0],
        &[(&[1.0, 1.0, 0.0, 0.0], 1.0)],
        &MIN_MAX_ROWS,
    )
}

/// min max(x0, x1, x2) with x0 + x1 = 1 and x2 free in [0, t]: t = 0.5 and
/// x2 anywhere in [0, 0.5], a degenerate LP. From the wrong vertex
/// x0 = x2 = t = 1, x1 = 0 (its multiplier on x1 >= 0 is -1) the solver
/// lets x1 go along the edge until x1 = t, a primal simplex pivot, and
/// certifies the optimum 0.5.
#[test]
fn degenerate_min_max_lp_is_certified_after_pivots() {
    let p = min_max_with_free_x2();
    let g = guess(&p, &[0, 2, 4], vec![1.0, 0.0, 1.0, 1.0]);
    match fast::solve(&p, &g, 0) {
        Err(Rejected::Certificate(c)) => assert!(c.dual_sign > 1.0, "{c:?}"),
        other => panic!("the wrong vertex passed: {other:?}"),
    }
    let c = fast::solve(&p, &g, fast::MAX_REPAIRS).unwrap();
    assert!(c.certificate.passed());
    assert_eq!(c.repairs, 1, "one pivot");
    assert!((c.certificate.objective - 0.5).abs() <= 1e-12);
    assert!((c.x[0] - 0.5).abs() <= 1e-12 && (c.x[1] - 0.5).abs() <= 1e-12);
    assert!(c.x[2] >= -1e-12 && c.x[2] <= 0.5 + 1e-12, "x2 = {}", c.x[2]);
    assert!((clarabel_objective(&p) - 0.5).abs() <= 1e-7);
    // The certified active set is kept for the next posture and is right
    // at once there.
    let again = fast::solve(&p, &c.next, 0).unwrap();
    assert_eq!(again.repairs, 0);
}

/// A certified answer carries its reduced system to the next posture: where
/// only the right side moved (a load swept), the first try solves through
/// the same factors and gives the same answer, to the bit, as a fresh
/// factorisation; where a matrix entry moved, the factors are made again,
/// and the eliminated rows' read-back order is kept only while the same
/// rows are eliminated.
#[test]
fn the_next_posture_reuses_the_factors_only_in_the_same_matrices() {
    let with = |eq: &[f64], rhs: f64| {
        let mut p = problem(
            &[0.0; 4],
            &[0.0, 0.0, 0.0, 1.0],
            &[(eq, rhs)],
            &MIN_MAX_ROWS,
        );
        p.pattern = 7;
        p
    };
    let p = with(&[1.0, 1.0, 0.0, 0.0], 1.0);
    let c = fast::solve(&p, &guess(&p, &[0, 1, 5], vec![0.5, 0.5, 0.0, 0.5]), 0).unwrap();
    let earlier = c.next.reduced.clone().expect("a certified answer's system");
    let fresh = |p: &StageProblem| {
        let g = Guess {
            reduced: None,
            ..c.next.clone()
        };
        fast::solve(p, &g, 0).unwrap()
    };
    // The load doubled: the same matrices.
    let twice = with(&[1.0, 1.0, 0.0, 0.0], 2.0);
    let pr = fast::kkt::Prepared::with(&twice, c.next.order.as_ref()).unwrap();
    let f = fast::kkt::factor_reusing(&pr, &c.next.active, Some(&earlier)).unwrap();
    assert!(f.reuses(&earlier));
    let got = fast::solve(&twice, &c.next, 0).unwrap();
    assert!((got.certificate.objective - 1.0).abs() <= 1e-12);
    assert_eq!(got.x, fresh(&twice).x);
    assert_eq!(got.z, fresh(&twice).z);
    // x1 pulls twice as hard: another matrix, the factors are made again.
    let other = with(&[1.0, 2.0, 0.0, 0.0], 1.0);
    let pr = fast::kkt::Prepared::with(&other, c.next.order.as_ref()).unwrap();
    let f = fast::kkt::factor_reusing(&pr, &c.next.active, Some(&earlier)).unwrap();
    assert!(!f.reuses(&earlier));
    // ... but the same rows are eliminated: their multipliers are read
    // back in the order found before, to the same bits as a fresh system.
    assert!(f.reads_back_as(&earlier));
    let got = fast::solve(&other, &c.next, 0).unwrap();
    assert!((got.certificate.objective - 1.0 / 3.0).abs() <= 1e-12);
    assert_eq!(got.x, fresh(&other).x);
    assert_eq!(got.z, fresh(&other).z);
    // Another active set in the same matrices: made again as well, and
    // where it eliminates another row (x0 >= 0 held too), its read-back.
    let mut active = c.next.active.clone();
    active[3] = true;
    let pr = fast::kkt::Prepared::with(&p, c.next.order.as_ref()).unwrap();
    let f = fast::kkt::factor_reusing(&pr, &active, Some(&earlier)).unwrap();
    assert!(!f.reuses(&earlier));
    assert!(!f.reads_back_as(&earlier));
}

/// A couple x0 = x1 with both muscles held at 0 and x2 = 1 carrying the
/// load: the couple's row has no column left once both are fixed
/// (SWEEP-FLOOR pitfall 4); it is dropped, not made singular, and the
/// answer is certified with t = 1 at once.
#[test]
fn couple_with_both_muscles_on_a_bound_is_certified() {
    // Columns x0 x1 x2 t.
    let p = problem(
        &[0.0; 4],
        &[0.0, 0.0, 0.0, 1.0],
        &[(&[1.0, -1.0, 0.0, 0.0], 0.0), (&[0.0, 0.0, 1.0, 0.0], 1.0)],
        &MIN_MAX_ROWS,
    );
    let g = guess(&p, &[2, 3, 4], vec![0.0; 4]);
    let c = fast::solve(&p, &g, 0).unwrap();
    assert!(c.certificate.passed());
    assert_eq!(c.repairs, 0);
    assert!((c.x[3] - 1.0).abs() <= 1e-12 && c.x[0].abs() <= 1e-12 && c.x[1].abs() <= 1e-12);
    assert!((clarabel_objective(&p) - 1.0).abs() <= 1e-7);
}

/// min x0² + x1² + 4 x2² with x0 + x1 + x2 = 3 and 0 <= x <= 1.1: the
/// `<=` rows are the three caps, then the three `x >= 0`.
fn capped_qp() -> StageProblem {
    problem(
        &[2.0, 2.0, 8.0],
        &[0.0; 3],
        &[(&[1.0, 1.0, 1.0], 3.0)],
        &[
            (&[1.0, 0.0, 0.0], 1.1),
            (&[0.0, 1.0, 0.0], 1.1),
            (&[0.0, 0.0, 1.0], 1.1),
            (&[-1.0, 0.0, 0.0], 0.0),
            (&[0.0, -1.0, 0.0], 0.0),
            (&[0.0, 0.0, -1.0], 0.0),
        ],
    )
}

/// A QP with a cap (the synergy stage's shape): min x0² + x1² + 4 x2² with
/// x0 + x1 + x2 = 3, 0 <= x <= 1.1. Unconstrained by the cap the optimum
/// is (4/3, 4/3, 1/3); the cap holds x0 = x1 = 1.1 and x2 = 0.8. From a
/// guess with no row held, both violated caps join in one repair (a QP's
/// first repairs join every violated row together) and the answer is
/// certified, equal to the analytic optimum.
#[test]
fn capped_qp_joins_violated_rows_and_matches_the_analytic_optimum() {
    let p = capped_qp();
    let g = guess(&p, &[], vec![0.0; 3]);
    let c = fast::solve(&p, &g, fast::MAX_REPAIRS).unwrap();
    assert!(c.certificate.passed());
    assert_eq!(c.repairs, 1);
    let want = [1.1, 1.1, 0.8];
    for (x, w) in c.x.iter().zip(want) {
        assert!((x - w).abs() <= 1e-12, "{:?}", c.x);
    }
    let f = 1.1f64 * 1.1 * 2.0 + 4.0 * 0.64;
    assert!((c.certificate.objective - f).abs() <= 1e-12);
    assert!((clarabel_objective(&p) - f).abs() <= 1e-7 * f);
}

/// The capped QP above from a guess that holds x2 at 0: there x0 = x1 =
/// 1.5 break both caps and the multiplier of `x2 >= 0` is -3 (x2's
/// stationarity, 8 x2 + λ - z = 0 with λ = -3 from x0's). One repair
/// drops that row and joins both caps together (a primal-dual active-set
/// step; dropping first and joining next took two), and the answer is
/// the analytic optimum.
#[test]
fn a_qp_repair_drops_and_joins_rows_together() {
    let p = capped_qp();
    let g = guess(&p, &[5], vec![1.5, 1.5, 0.0]);
    let c = fast::solve(&p, &g, fast::MAX_REPAIRS).unwrap();
    assert!(c.certificate.passed());
    assert_eq!(c.repairs, 1);
    assert_eq!(c.next.active, [true, true, false, false, false, false]);
    for (x, w) in c.x.iter().zip([1.1, 1.1, 0.8]) {
        assert!((x - w).abs() <= 1e-12, "{:?}", c.x);
    }
}

/// The capped QP with no guess at all (a chunk's first posture): from no
/// row held, the equality row alone gives (4/3, 4/3, 1/3), both caps
/// join, and the answer is the analytic optimum. An LP has no such start
/// (nothing held leaves it unbounded): `cold` declines it.
#[test]
fn a_qp_with_no_guess_is_certified_from_no_row_held() {
    let p = capped_qp();
    let c = fast::cold(&p, fast::COLD_REPAIRS).unwrap();
    assert!(c.certificate.passed());
    assert_eq!(c.repairs, 1);
    for (x, w) in c.x.iter().zip([1.1, 1.1, 0.8]) {
        assert!((x - w).abs() <= 1e-12, "{:?}", c.x);
    }
    let lp = problem(
        &[0.0; 4],
        &[0.0, 0.0, 0.0, 1.0],
        &[(&[1.0, 1.0, 1.0, 0.0], 3.0)],
        &MIN_MAX_ROWS,
    );
    assert!(fast::cold(&lp, fast::COLD_REPAIRS).is_none());
}

/// x0 + x1 = 3 with 0 <= x <= 1: infeasible. No guess is certified; the
/// posture would go to Clarabel, which proves the infeasibility.
#[test]
fn an_infeasible_problem_is_never_certified() {
    let p = problem(
        &[0.0; 2],
        &[1.0, 1.0],
        &[(&[1.0, 1.0], 3.0)],
        &[
            (&[1.0, 0.0], 1.0),
            (&[0.0, 1.0], 1.0),
            (&[-1.0, 0.0], 0.0),
            (&[0.0, -1.0], 0.0),
        ],
    );
    for active in [vec![], vec![0], vec![0, 1], vec![2, 3]] {
        let g = guess(&p, &active, vec![0.0; 2]);
        match fast::solve(&p, &g, fast::MAX_REPAIRS) {
            Ok(c) => panic!("certified an infeasible problem: {:?}", c.certificate),
            Err(Rejected::Certificate(c)) => assert!(!c.passed()),
            Err(_) => {}
        }
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

struct Repo(Option<(String, String)>);

impl pelv::resolve::Loader for Repo {
    fn load(&mut self, path: &str) -> Result<String, String> {
        if let Some((name, text)) = &self.0 {
            if name == path {
                return Ok(text.clone());
            }
        }
        std::fs::read_to_string(root().join(path)).map_err(|e| e.to_string())
    }
}

fn pelvis_study(body: &str) -> pelv::check::Compiled {
    let name = "examples/__fast_solver_study.pelv".to_string();
    let text = format!("import \"../lib-models/pelvis/pelvis.pelv\"\n\nstudy s {{\n{body}\n}}\n");
    let c = pelv::compile(&name.clone(), &mut Repo(Some((name, text))));
    assert!(!c.has_errors(), "{:#?}", c.diags);
    c
}

/// Every posture of study `s` in `c`, solved in turn by `solvers` (their
/// fast path from the posture before) and afresh by Clarabel alone.
fn fast_and_fresh(
    c: &pelv::check::Compiled,
    solvers: &mut pelv::solve::Solvers,
) -> Vec<(pelv::solve::Solution, pelv::solve::Solution)> {
    let study = c.model.study_by_name("s").unwrap();
    let lay = c.layout.as_ref().unwrap();
    pelv::study::postures(study, &[])
        .iter()
        .map(|p| {
            let mut d = Vec::new();
            let env = pelv::study::posture_env(&c.model, Some(study), p, &mut d);
            let got = pelv::solve::solve_posture(&c.model, lay, env.clone(), &[], solvers, true);
            let fresh = pelv::solve::solve_posture(
                &c.model,
                lay,
                env,
                &[],
                &mut pelv::solve::Solvers::default(),
                false,
            );
            (got.unwrap(), fresh.unwrap())
        })
        .collect()
}

/// Stage `gs` of posture `i` has the objective of the fresh solve `ws`, to
/// 1e-6 relative.
fn same_objective(i: usize, gs: &pelv::solve::StageOutcome, ws: &pelv::solve::StageOutcome) {
    assert!(
        (gs.objective - ws.objective).abs() <= 1e-6 * ws.objective.abs(),
        "posture {i} {}: {} vs {}",
        gs.name,
        gs.objective,
        ws.objective
    );
}

/// The hip sweep's regime change (SWEEP-FLOOR: the stage-1 partition
/// changes between 5 and 5.5 deg, where one-row repairs wandered): the
/// min-max LP is certified at every posture after the first from the
/// posture before's active set, and every stage, certified or fallen back,
/// agrees with a fresh Clarabel solve to 1e-6 relative. (The synergy QP at
/// 5.5 deg is not certified: from 5 deg's active set it needs more than
/// `MAX_REPAIRS` one-row additions and falls back; that is reported, not
/// asserted.)
#[test]
fn the_hip_regime_change_is_certified_from_the_previous_posture() {
    let c = pelvis_study("  sweep hip_flexion in [4.5 deg, 5 deg, 5.5 deg, 6 deg]");
    let mut solvers = pelv::solve::Solvers {
        fast: true,
        ..Default::default()
    };
    let both = fast_and_fresh(&c, &mut solvers);
    let mut fell_back = 0;
    for (i, (g, w)) in both.iter().enumerate() {
        assert_eq!(g.stages.len(), 2);
        assert_eq!(g.stages.len(), w.stages.len());
        for (k, (gs, ws)) in g.stages.iter().zip(&w.stages).enumerate() {
            // The first posture's LP has no guess: Clarabel. Its QP is
            // tried from no row held and is certified or goes to
            // Clarabel, never a fallback.
            let want = match (i, k) {
                (0, 0) => Some(pelv::solve::Path::Clarabel),
                (_, 0) => Some(pelv::solve::Path::Certified),
                _ => None,
            };
            if let Some(want) = want {
                assert_eq!(gs.path, want, "posture {i} {}", gs.name);
            }
            if i == 0 {
                assert_ne!(gs.path, pelv::solve::Path::Fallback, "{}", gs.name);
            }
            if gs.path == pelv::solve::Path::Fallback {
                fell_back += 1;
            }
            same_objective(i, gs, ws);
        }
    }
    assert_eq!(solvers.fallbacks, fell_back);
    // The first posture's QP, if certified from no row held, counts too.
    let cold = both.first().map_or(0, |(g, _)| {
        g.stages
            .iter()
            .filter(|s| s.path == pelv::solve::Path::Certified)
            .count()
    });
    assert_eq!(solvers.certified, 2 * (both.len() - 1) - fell_back + cold);
    eprintln!(
        "hip 4.5-6 deg: {} stage solves certified, {fell_back} fell back",
        solvers.certified
    );
}

/// The axial sweep's regime change near zero torque: from 3 N*m's vertex,
/// 4 N*m's endurance LP needs a chain of repairs. Joining the violated row
/// met first on the way from the last vertex (`active_set::Path`) certifies
/// it; joining the one violated most took it past `MAX_REPAIRS` to
/// Clarabel. Both postures' stages agree with a fresh Clarabel solve to
/// 1e-6 relative.
#[test]
fn the_axial_regime_change_is_certified_along_the_way_from_the_last_vertex() {
    let c = pelvis_study("  sweep axial_torque in [3 N*m, 4 N*m]");
    let mut solvers = pelv::solve::Solvers {
        fast: true,
        ..Default::default()
    };
    let both = fast_and_fresh(&c, &mut solvers);
    assert_eq!(both.len(), 2);
    for (i, (got, fresh)) in both.iter().enumerate() {
        for (gs, ws) in got.stages.iter().zip(&fresh.stages) {
            same_objective(i, gs, ws);
        }
    }
    let lp = both[1].0.stages.first().unwrap();
    assert_eq!(lp.path, pelv::solve::Path::Certified, "4 N*m {}", lp.name);
    assert_eq!(solvers.fallbacks, 0);
}

/// A study whose last posture is infeasible (a 500 N*m axial torque with
/// every muscle's stress capped at 1 MPa): the fast path, guessing from the
/// posture before, is not certified there, the posture falls back, and
/// Clarabel's E0501 is what the study reports. The same postures solved
/// one by one show that the infeasible posture itself tried the fast path
/// (its first stage counts one fallback and no certificate).
#[test]
fn an_infeasible_posture_falls_back_and_reports_e0501() {
    let c = pelvis_study(
        "  sweep axial_torque in [0 N*m, 5 N*m, 500 N*m]\n  bound muscles.stress <= 1 MPa",
    );
    let study = c.model.study_by_name("s").unwrap();
    let lay = c.layout.as_ref().unwrap();
    let run = pelv::study::run_study(&c.model, lay, study, &[], true, &|| {});
    assert!(run.solutions[0].is_ok() && run.solutions[1].is_ok());
    let f = run.solutions[2]
        .as_ref()
        .expect_err("500 N*m is infeasible");
    assert!(f.solver);
    assert!(f.diags.iter().any(|d| d.code == "E0501"), "{:#?}", f.diags);
    assert!(run.fallbacks >= 1);
    let ps = pelv::study::postures(study, &[]);
    assert_eq!(ps.len(), 3);
    let mut solvers = pelv::solve::Solvers {
        fast: true,
        brief: true,
        ..Default::default()
    };
    for p in &ps[..2] {
        let mut d = Vec::new();
        let env = pelv::study::posture_env(&c.model, Some(study), p, &mut d);
        pelv::solve::solve_posture(&c.model, lay, env, &study.bounds, &mut solvers, true).unwrap();
    }
    let before = (solvers.certified, solvers.fallbacks);
    let mut d = Vec::new();
    let env = pelv::study::posture_env(&c.model, Some(study), &ps[2], &mut d);
    let f = pelv::solve::solve_posture(&c.model, lay, env, &study.bounds, &mut solvers, true)
        .expect_err("500 N*m is infeasible");
    assert!(f.solver);
    assert!(f.diags.iter().any(|d| d.code == "E0501"), "{:#?}", f.diags);
    assert_eq!(
        (solvers.certified, solvers.fallbacks),
        (before.0, before.1 + 1),
        "the infeasible posture's first stage did not fall back from the fast path"
    );
}

/// The first stage of the model in `file`, lowered at its default posture.
fn first_stage(file: &str) -> StageProblem {
    let c = pelv::compile(file, &mut Repo(None));
    assert!(!c.has_errors(), "{:#?}", c.diags);
    let lay = c.layout.as_ref().unwrap();
    let env = pelv::eval::env_for(&c.model, &[], &mut Vec::new());
    pelv::solve::stage_problem(
        &c.model,
        lay,
        env,
        StageId(0),
        &mut pelv::solve::Solvers::default(),
    )
    .unwrap()
}

/// Stage problem `prob` solved by a fresh Clarabel with pelv's settings
/// for it (`solve::stage_settings`: a conic stage's tighter gap):
/// `(x, s, z, objective)`.
fn clarabel_answer(prob: &StageProblem) -> (Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    use clarabel::solver::IPSolver;
    let mut sv = clarabel::solver::DefaultSolver::new(
        &prob.p,
        &prob.q,
        &prob.a,
        &prob.b,
        &pelv::solve::cones(prob),
        pelv::solve::stage_settings(prob, None),
    )
    .unwrap();
    sv.solve();
    assert_eq!(sv.solution.status, clarabel::solver::SolverStatus::Solved);
    let sol = &sv.solution;
    (sol.x.clone(), sol.s.clone(), sol.z.clone(), sol.obj_val)
}

/// A chunk's first posture: Clarabel's answer of the degenerate min-max
/// LP sits inside its optimal face (x2 strictly between 0 and 0.5, the
/// face's two vertices); [`fast::from_interior`] walks it to one of them
/// and certifies it there, so the next posture starts from a vertex and
/// needs no repair. Without the walk (no row may be met) the guess stays
/// inside the face.
#[test]
fn a_clarabel_answer_is_walked_to_a_vertex_of_its_face() {
    let p = min_max_with_free_x2();
    let (x, s, z, _) = clarabel_answer(&p);
    assert!(x[2] > 1e-3 && x[2] < 0.5 - 1e-3, "inside the face: {x:?}");
    let g = fast::from_interior(&p, &x, &s, &z, fast::VERTEX_TRIES);
    assert!(
        g.x[2].abs() <= 1e-12 || (g.x[2] - 0.5).abs() <= 1e-12,
        "at a vertex: {:?}",
        g.x
    );
    let c = fast::solve(&p, &g, 0).unwrap();
    assert_eq!(c.repairs, 0);
    assert!((c.certificate.objective - 0.5).abs() <= 1e-12);
    let inside = fast::from_interior(&p, &x, &s, &z, 0);
    assert!(
        inside.x[2] > 1e-3 && inside.x[2] < 0.5 - 1e-3,
        "{:?}",
        inside.x
    );
}

/// BENCHMARKS.md's two pelvis sweeps (hip flexion 0-60 deg step 0.5, 121
/// postures; axial torque -40..40 N*m step 1, 81) as one chain, each
/// stage's guess the previous posture's certified active set (or
/// Clarabel's answer polished, where it fell back): every certified
/// objective equals a fresh Clarabel solve of the same problem to 1e-6
/// relative, and at least `floor` stage solves of each sweep are
/// certified.
#[test]
fn one_chain_sweeps_certified_answers_agree_with_clarabel() {
    for (body, floor) in [
        (
            "  sweep hip_flexion from 0 deg to 60 deg step 0.5 deg",
            [100, 100],
        ),
        (
            "  sweep axial_torque from -40 N*m to 40 N*m step 1 N*m",
            [40, 45],
        ),
    ] {
        let c = pelvis_study(body);
        let study = c.model.study_by_name("s").unwrap();
        let lay = c.layout.as_ref().unwrap();
        let ps = pelv::study::postures(study, &[]);
        let mut guesses: Vec<Option<Guess>> = vec![None, None];
        let mut certified = [0usize; 2];
        for (i, p) in ps.iter().enumerate() {
            let mut d = Vec::new();
            let env = pelv::study::posture_env(&c.model, Some(study), p, &mut d);
            let (mut nums, scaled) = pelv::lower::posture(&c.model, lay, env, &mut d);
            let lay = scaled.as_ref().unwrap_or(lay);
            for (k, (s, stage)) in c.model.stages.iter().enumerate() {
                let prob = pelv::lower::lower_stage(&c.model, lay, &nums, s, &[], &mut d);
                let (cx, cs, cz, cobj) = clarabel_answer(&prob);
                let fast = guesses[k]
                    .as_ref()
                    .and_then(|g| fast::solve(&prob, g, fast::MAX_REPAIRS).ok());
                let x = match fast {
                    Some(cert) => {
                        let f = cert.certificate.objective;
                        assert!(
                            (f - cobj).abs() <= 1e-6 * cobj.abs().max(1e-12),
                            "{body}: posture {i} stage {k}: certified {f} vs Clarabel {cobj}"
                        );
                        certified[k] += 1;
                        guesses[k] = Some(cert.next);
                        cert.x
                    }
                    None => {
                        let g = fast::active_set::from_interior(&prob, &cx, &cs, &cz);
                        guesses[k] = Some(match fast::solve(&prob, &g, fast::MAX_REPAIRS) {
                            Ok(c) => c.next,
                            Err(_) => g,
                        });
                        cx
                    }
                };
                nums.env.stages[k] =
                    pelv::lower::terms_value(lay, &nums, &stage.objective.terms, &x);
            }
        }
        for k in 0..2 {
            assert!(
                certified[k] >= floor[k],
                "{body}: stage {k}: {} of {} certified",
                certified[k],
                ps.len() - 1
            );
        }
        eprintln!("{body}: certified {certified:?} of {}", ps.len() - 1);
    }
}

/// The certificate covers cone blocks too: the elbow's sum of cubed
/// activations (a power cone per muscle), solved by Clarabel at the
/// conic stages' gap of 1e-11 (`solve::stage_settings`), passes; the same
/// answer with a power cone's multipliers moved out of the dual cone, or
/// with its point moved off the equilibrium, fails.
#[test]
fn a_conic_answer_is_certified_and_a_wrong_one_is_not() {
    let p = first_stage("examples/elbow.pelv");
    assert_eq!(p.kind, ProblemKind::Conic);
    let (x, _, z, _) = clarabel_answer(&p);
    let cert = fast::certify::check(&p, &x, &z);
    assert!(cert.passed(), "{cert:?}");
    // The first power cone block: its multipliers (u, v, w) with |w| far
    // above what (u/a)^a (v/(1-a))^(1-a) allows.
    let first = p.n_zero + p.n_nonneg;
    let blocks: Vec<&Cone> = p
        .cones
        .iter()
        .filter(|k| !matches!(k, Cone::Zero(_) | Cone::NonNeg(_)))
        .collect();
    assert!(
        matches!(blocks.first(), Some(Cone::Power(_))),
        "{:?}",
        p.cones
    );
    let mut bad_z = z.clone();
    bad_z[first + 2] = 10.0 * (1.0 + bad_z[first].abs() + bad_z[first + 1].abs());
    let cert = fast::certify::check(&p, &x, &bad_z);
    assert!(cert.dual_sign > 1.0 && !cert.passed(), "{cert:?}");
    let mut bad_x = x.clone();
    bad_x[0] += 1e-3;
    assert!(!fast::certify::check(&p, &bad_x, &z).passed());
}

/// A far bound does not loosen the certificate. The worked beam's LP,
/// certified; then one row that does not bind gets a right side of 1e6
/// (a ligament's cap of 1000 N where the loads are millinewtons): the
/// answer is still certified, and a point off equilibrium by 1e-6 is
/// still refused, as it is without the far bound. Each row's allowance is
/// the loads' and its own (`fast::certify::Allowance`), not the largest
/// right side's, which would have let it pass by 1e-3.
#[test]
fn a_far_bound_does_not_loosen_the_certificate() {
    let mut p = first_stage("examples/worked_beam.pelv");
    let (x, s, z, _) = clarabel_answer(&p);
    let exact = fast::polish(&p, &x, &s, &z, fast::VERTEX_TRIES).expect("certified");
    let (x, z) = (exact.x, exact.z);
    // A `<=` row with room and no multiplier.
    let mut ax = vec![0.0; p.b.len()];
    for (j, xj) in x.iter().enumerate() {
        for k in p.a.colptr[j]..p.a.colptr[j + 1] {
            ax[p.a.rowval[k]] += p.a.nzval[k] * xj;
        }
    }
    let free = (p.n_zero..p.n_zero + p.n_nonneg)
        .find(|&i| p.b[i] - ax[i] > 0.1 && z[i] == 0.0)
        .expect("a row that does not bind");
    let mut off = x.clone();
    off[0] += 1e-6;
    assert!(!fast::certify::check(&p, &off, &z).passed());
    p.b[free] = 1e6;
    let cert = fast::certify::check(&p, &x, &z);
    assert!(cert.passed(), "{cert:?}");
    let cert = fast::certify::check(&p, &off, &z);
    assert!(!cert.passed() && cert.primal > 1.0, "{cert:?}");
}

/// A point that is not finite fails the certificate (the maxima its tests
/// take would pass over a NaN).
#[test]
fn a_point_that_is_not_finite_is_not_certified() {
    let p = min_max_with_free_x2();
    let (x, s, z, _) = clarabel_answer(&p);
    let exact = fast::polish(&p, &x, &s, &z, fast::VERTEX_TRIES).expect("certified");
    let (x, z) = (exact.x, exact.z);
    assert!(fast::certify::check(&p, &x, &z).passed());
    for k in [0, x.len() - 1] {
        let mut bad = x.clone();
        bad[k] = f64::NAN;
        assert!(!fast::certify::check(&p, &bad, &z).passed(), "x[{k}] NaN");
    }
    let mut bad = z.clone();
    bad[0] = f64::INFINITY;
    assert!(
        !fast::certify::check(&p, &x, &bad).passed(),
        "z[0] infinite"
    );
}

/// min ½(x0² + 2 x1² + 4 x2²) with a reaction `r` (no weight, no bound):
/// x0 + x1 + x2 + r = 7 and x0 - r = 1, and 0 <= x <= 3 (columns x0 x1 x2
/// r; the `<=` rows are the three caps, then the three `x >= 0`, then
/// `extra`). Eliminating r, 2 x0 + x1 + x2 = 8: unbounded, x0 = 64/19 > 3,
/// so x0 = 3 and x1 = 4/3, x2 = 2/3 share the rest in inverse proportion
/// to their weights, and r = 2.
fn reaction_qp(extra: &[(&[f64], f64)]) -> StageProblem {
    let mut le: Vec<(&[f64], f64)> = vec![
        (&[1.0, 0.0, 0.0, 0.0], 3.0),
        (&[0.0, 1.0, 0.0, 0.0], 3.0),
        (&[0.0, 0.0, 1.0, 0.0], 3.0),
        (&[-1.0, 0.0, 0.0, 0.0], 0.0),
        (&[0.0, -1.0, 0.0, 0.0], 0.0),
        (&[0.0, 0.0, -1.0, 0.0], 0.0),
    ];
    le.extend_from_slice(extra);
    problem(
        &[1.0, 2.0, 4.0, 0.0],
        &[0.0; 4],
        &[(&[1.0, 1.0, 1.0, 1.0], 7.0), (&[1.0, 0.0, 0.0, -1.0], 1.0)],
        &le,
    )
}

/// The QP above solved through its dual ([`fast::dual::solve`]) from
/// nothing (multipliers 0): the analytic answer to 1e-12, with the
/// multiplier of x0's cap the one bound row held, and Clarabel's optimum.
#[test]
fn the_dual_gives_the_analytic_answer_of_a_qp_with_a_reaction() {
    let p = reaction_qp(&[]);
    let g = guess(&p, &[], vec![0.0; 4]);
    let c = fast::dual::solve(&p, &g, fast::MAX_REPAIRS).unwrap();
    assert!(c.certificate.passed());
    for (x, w) in c.x.iter().zip([3.0, 4.0 / 3.0, 2.0 / 3.0, 2.0]) {
        assert!((x - w).abs() <= 1e-12, "{:?}", c.x);
    }
    let f = 0.5 * (9.0 + 2.0 * 16.0 / 9.0 + 4.0 * 4.0 / 9.0);
    assert!((c.certificate.objective - f).abs() <= 1e-12 * f);
    assert!((clarabel_objective(&p) - f).abs() <= 1e-7 * f);
    assert_eq!(c.next.active, [true, false, false, false, false, false]);
    // x0's stationarity, x0 + λ1 + λ2 + z = 0, with λ1 = -8/3 from x1's
    // (2 x1 + λ1 = 0) and λ2 = λ1 from r's (λ1 - λ2 = 0): the cap's
    // multiplier is 16/3 - 3 = 7/3.
    assert!((c.z[0] + 8.0 / 3.0).abs() <= 1e-12, "{:?}", c.z);
    assert!((c.z[1] + 8.0 / 3.0).abs() <= 1e-12, "{:?}", c.z);
    assert!((c.z[2] - 7.0 / 3.0).abs() <= 1e-12, "{:?}", c.z);
}

/// The same QP with the reaction bounded, r <= 1.5: the dual first leaves
/// r free (it was not on its bound), finds r = 2, holds it at 1.5 and
/// maximises again. Then x0 = 2.5 (the second row) and x1 = 2, x2 = 1
/// share x1 + x2 = 3; r's multiplier is nonnegative, and Clarabel agrees.
#[test]
fn the_dual_holds_a_reaction_that_passes_its_bound() {
    let p = reaction_qp(&[(&[0.0, 0.0, 0.0, 1.0], 1.5)]);
    let g = guess(&p, &[], vec![0.0; 4]);
    let c = fast::dual::solve(&p, &g, fast::MAX_REPAIRS).unwrap();
    assert!(c.certificate.passed());
    for (x, w) in c.x.iter().zip([2.5, 2.0, 1.0, 1.5]) {
        assert!((x - w).abs() <= 1e-12, "{:?}", c.x);
    }
    assert!(c.next.active[6], "r's bound is held");
    assert!(c.z[2 + 6] > 0.0, "{:?}", c.z);
    let f = 0.5 * (6.25 + 2.0 * 4.0 + 4.0);
    assert!((c.certificate.objective - f).abs() <= 1e-12 * f);
    assert!((clarabel_objective(&p) - f).abs() <= 1e-7 * f);
}

/// A `<=` row on two columns (x0 - x1 <= 0.5) is not a bound: the dual
/// declines the QP, and the active-set path certifies it as before.
#[test]
fn the_dual_declines_a_row_on_two_columns() {
    let p = reaction_qp(&[(&[1.0, -1.0, 0.0, 0.0], 0.5)]);
    let g = guess(&p, &[], vec![0.0; 4]);
    assert!(fast::dual::solve(&p, &g, fast::MAX_REPAIRS).is_none());
    let c = fast::solve(&p, &g, fast::MAX_REPAIRS).unwrap();
    assert!(c.certificate.passed());
    let want = clarabel_objective(&p);
    assert!((c.certificate.objective - want).abs() <= 1e-7 * want);
}

/// The pelvis's synergy QP under an axial torque of 40 N*m, from the
/// guess that -40 N*m leaves (every torque muscle on the other side): a
/// regime change. Through its dual it is certified with Clarabel's
/// optimum, where the active-set repairs alone took dozens of one-row
/// changes on such postures (BENCHMARKS, issue 10).
#[test]
fn the_synergy_qp_is_certified_through_its_dual_after_a_regime_change() {
    let file = root().join("lib-models/pelvis/pelvis.pelv");
    let c = pelv::compile(file.to_str().unwrap(), &mut Repo(None));
    assert!(!c.has_errors(), "{:#?}", c.diags);
    let lay = c.layout.as_ref().unwrap();
    let torque = c.model.param_by_name("axial_torque").unwrap();
    let env = |t: f64| pelv::eval::env_for(&c.model, &[(torque, t)], &mut Vec::new());
    let mut solvers = pelv::solve::Solvers {
        fast: true,
        ..Default::default()
    };
    pelv::solve::solve_posture(&c.model, lay, env(-40.0), &[], &mut solvers, true).unwrap();
    let from = solvers.guesses[1].clone().unwrap();
    let p = pelv::solve::stage_problem(
        &c.model,
        lay,
        env(40.0),
        StageId(1),
        &mut pelv::solve::Solvers::default(),
    )
    .unwrap();
    assert_eq!(p.kind, ProblemKind::QP);
    let d = fast::dual::solve(&p, &from, fast::MAX_REPAIRS).unwrap();
    let flipped = from
        .active
        .iter()
        .zip(&d.next.active)
        .filter(|(a, b)| a != b)
        .count();
    assert!(d.certificate.passed());
    let want = clarabel_objective(&p);
    assert!(
        (d.certificate.objective - want).abs() <= 1e-6 * want,
        "{} vs {want}",
        d.certificate.objective
    );
    // A regime change indeed: many bound rows change between the guess and
    // the answer (40 of the 207 on the pelvis today).
    assert!(flipped >= 10, "{flipped} rows changed");
}

/// Linear costs, on a weighted column and on the reaction (q = (1, 0, 0,
/// 0.5)): the reaction's dual row is then `λ1 - λ2 = -0.5`, an affine set
/// rather than a subspace. The dual's answer is certified with Clarabel's
/// optimum.
#[test]
fn the_dual_takes_linear_costs() {
    let mut p = reaction_qp(&[]);
    p.q = vec![1.0, 0.0, 0.0, 0.5];
    let g = guess(&p, &[], vec![0.0; 4]);
    let c = fast::dual::solve(&p, &g, fast::MAX_REPAIRS).unwrap();
    assert!(c.certificate.passed());
    let want = clarabel_objective(&p);
    assert!(
        (c.certificate.objective - want).abs() <= 1e-7 * want.abs(),
        "{} vs {want}",
        c.certificate.objective
    );
}
