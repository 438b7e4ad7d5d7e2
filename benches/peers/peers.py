#!/usr/bin/env python3
"""pelv against its peers on identical problems (issue 10).

For each posture of a sweep, `pelv compile --emit clarabel-json` writes the
stage problems pelv solves (stage 2 with the bound from pelv's own stage 1,
so every solver gets exactly the same numbers). This script times, in one
run, interleaved round by round:

- pelv: `pelv run` of the same postures as a study, one thread, as the
  per-posture slope of whole-process times (N postures minus 1 posture),
  with the fast path (default) and with `--no-reuse` (fresh Clarabel);
- Clarabel from Python with one persistent solver per stage updated in
  place (`update(P=, q=, A=, b=)`), and with a new solver per posture;
- optionally a second pelv binary (`--other PATH`, such as another branch's
  release build), fast path, timed the same way in the same rounds;
- HiGHS (simplex) on stage 1 only, one persistent model per run, each
  posture's data passed in and the previous basis kept.

It prints ms per posture (min / median over the rounds) and the ratios to
pelv; for each pelv build, the slope of its fastest whole processes (the
fastest run of all postures minus the fastest of the first, over N - 1)
with each peer's fastest over it, the steadier figure on a short sweep;
and checks that every peer's objective matches pelv's to 1e-6.

    pip install -r benches/peers/requirements.txt
    cargo build --release
    python3 benches/peers/peers.py            # the pelvis, hip flexion 0-60 deg
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import clarabel
import highspy
import numpy as np
import scipy.sparse as sp

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def emit(pelv, model, param, value):
    out = subprocess.run(
        [pelv, "compile", model, "--set", f"{param}={value}", "--emit", "clarabel-json"],
        check=True, capture_output=True, text=True, cwd=ROOT,
    ).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def csc(d):
    return sp.csc_matrix(
        (np.array(d["nzval"], float), np.array(d["rowval"], int), np.array(d["colptr"], int)),
        shape=(d["m"], d["n"]),
    )


def cones(d):
    out = []
    for c in d["cones"]:
        ((k, v),) = c.items()
        out.append({"ZeroConeT": clarabel.ZeroConeT, "NonnegativeConeT": clarabel.NonnegativeConeT}[k](v))
    return out


def n_zero(d):
    first = d["cones"][0] if d["cones"] else {}
    return first.get("ZeroConeT", 0)


def settings():
    s = clarabel.DefaultSettings()
    s.verbose = False
    return s


def clarabel_persistent(problems):
    """Per posture seconds, one solver per stage updated in place."""
    solvers, times, objs = [None, None], [], []
    for stages in problems:
        t0 = time.perf_counter()
        o = []
        for k, (P, q, A, b, cs, _) in enumerate(stages):
            if solvers[k] is None:
                solvers[k] = clarabel.DefaultSolver(P, q, A, b, cs, settings())
            else:
                solvers[k].update(P=P.data, q=q, A=A.data, b=b)
            o.append(solvers[k].solve().obj_val)
        times.append(time.perf_counter() - t0)
        objs.append(o)
    return times, objs


def clarabel_fresh(problems):
    times, objs = [], []
    for stages in problems:
        t0 = time.perf_counter()
        o = [clarabel.DefaultSolver(P, q, A, b, cs, settings()).solve().obj_val for (P, q, A, b, cs, _) in stages]
        times.append(time.perf_counter() - t0)
        objs.append(o)
    return times, objs


def highs_stage1(problems):
    """Stage 1 (an LP) by HiGHS's simplex, the previous basis kept."""
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("solver", "simplex")
    times, objs = [], []
    basis = None
    inf = highspy.kHighsInf
    for stages in problems:
        P, q, A, b, cs, nz = stages[0]
        t0 = time.perf_counter()
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = A.shape[1], A.shape[0]
        lp.col_cost_ = q
        lp.col_lower_ = np.full(A.shape[1], -inf)
        lp.col_upper_ = np.full(A.shape[1], inf)
        lower = np.full(A.shape[0], -inf)
        lower[:nz] = b[:nz]
        lp.row_lower_ = lower
        lp.row_upper_ = b
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = A.indptr
        lp.a_matrix_.index_ = A.indices
        lp.a_matrix_.value_ = A.data
        h.passModel(lp)
        if basis is not None:
            h.setBasis(basis)
        h.run()
        basis = h.getBasis()
        times.append(time.perf_counter() - t0)
        objs.append([h.getInfo().objective_function_value])
    return times, objs


def pelv_slope(pelv, model, param, values, unit, extra):
    """Seconds of `pelv run`, one thread, for all N postures and for the first
    alone (their difference over N - 1 is the per-posture slope)."""
    base = os.path.relpath(os.path.join(ROOT, model), os.path.join(ROOT, "examples"))
    lst = ", ".join(f"{v} {unit}" for v in values)
    text = f'import "{base}"\n\nstudy peers_all {{\n  sweep {param} in [{lst}]\n}}\n\nstudy peers_one {{\n  sweep {param} in [{values[0]} {unit}]\n}}\n'
    fd, path = tempfile.mkstemp(suffix=".pelv", dir=os.path.join(ROOT, "examples"))
    with os.fdopen(fd, "w") as f:
        f.write(text)
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    try:
        def t(study):
            t0 = time.perf_counter()
            subprocess.run([pelv, "run", path, "--study", study, "--format", "csv", "-o", os.devnull] + extra,
                           check=True, capture_output=True, env=env)
            return time.perf_counter() - t0
        return t("peers_all"), t("peers_one")
    finally:
        os.unlink(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pelv", default=os.path.join(ROOT, "target", "release", "pelv"))
    ap.add_argument("--model", default="lib-models/pelvis/pelvis.pelv")
    ap.add_argument("--param", default="hip_flexion")
    ap.add_argument("--unit", default="deg")
    ap.add_argument("--from", dest="lo", type=float, default=0.0)
    ap.add_argument("--to", dest="hi", type=float, default=60.0)
    ap.add_argument("--step", type=float, default=0.5)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--other", metavar="PATH",
                    help="a second pelv binary timed in the same rounds (fast path), e.g. another branch's")
    a = ap.parse_args()
    n = int(round((a.hi - a.lo) / a.step)) + 1
    values = [round(a.lo + i * a.step, 9) for i in range(n)]
    problems = []
    for v in values:
        stages = []
        for d in emit(a.pelv, a.model, a.param, f"{v}{a.unit}"):
            stages.append((sp.triu(csc(d["P"])).tocsc(), np.array(d["q"], float), csc(d["A"]),
                           np.array(d["b"], float), cones(d), n_zero(d)))
        problems.append(stages)
    print(f"{a.model}: {a.param} {a.lo}..{a.hi} {a.unit} step {a.step}, {n} postures, "
          f"{len(problems[0])} stages, {a.rounds} rounds, one thread")
    names = ["pelv", "pelv --no-reuse", "clarabel persistent", "clarabel fresh", "highs stage 1"]
    if a.other:
        names.insert(1, "pelv --other")
        print(f"pelv: {a.pelv}\npelv --other: {a.other}")
    res = {k: [] for k in names}
    # Each pelv run's whole-process times (all postures, the first alone).
    whole = {k: [] for k in names if k.startswith("pelv")}
    ref = None
    for _ in range(a.rounds):
        for k, binary, extra in [("pelv", a.pelv, []), ("pelv --other", a.other, []),
                                 ("pelv --no-reuse", a.pelv, ["--no-reuse"])]:
            if k not in whole:
                continue
            t_all, t_one = pelv_slope(binary, a.model, a.param, values, a.unit, extra)
            whole[k].append((t_all, t_one))
            res[k].append((t_all - t_one) / (n - 1))
        for name, f in [("clarabel persistent", clarabel_persistent), ("clarabel fresh", clarabel_fresh),
                        ("highs stage 1", highs_stage1)]:
            ts, objs = f(problems)
            res[name].append(statistics.mean(ts[1:]))
            if ref is None:
                ref = objs
            for o, r in zip(objs, ref):
                for x, y in zip(o, r):
                    assert abs(x - y) <= 1e-6 * max(abs(x), abs(y)) + 1e-12, (name, x, y)
    pelv_med = statistics.median(res["pelv"])
    print(f"{'who':<24} {'ms/posture min':>15} {'median':>8} {'median / pelv':>14}")
    for k, v in res.items():
        print(f"{k:<24} {min(v) * 1e3:>15.3f} {statistics.median(v) * 1e3:>8.3f} {statistics.median(v) / pelv_med:>14.2f}")
    # The slope of a few dozen postures is the difference of two processes
    # of tens of ms each, so one slow process in a round moves that round's
    # slope by more than the postures cost; the fastest of each process over
    # the rounds is the steadier figure, set against each peer's fastest.
    print("slope of the fastest whole processes (min all - min first) / (N - 1), "
          "and each peer's fastest over it:")
    for k, runs in whole.items():
        slope = (min(r[0] for r in runs) - min(r[1] for r in runs)) / (n - 1)
        ratios = "  ".join(f"{p} {min(res[p]) / slope:.2f}x" for p in ("clarabel persistent", "highs stage 1"))
        print(f"  {k:<22} {slope * 1e3:.3f} ms   {ratios}")
    print(f"objectives agree to 1e-6 on all {n} postures (Clarabel persistent, fresh; HiGHS stage 1)")


if __name__ == "__main__":
    sys.exit(main())
