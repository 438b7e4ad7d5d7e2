#!/bin/sh
# usage: benches/first-stage-qp/run.sh OLD_PELV NEW_PELV [ROUNDS]
# Two models whose first (only) stage is a QP, each swept in fine steps
# on one thread by two pelv binaries in turn, ROUNDS times (default 3):
#   - examples/squat.pelv, knee 15-90 deg in 0.25 deg steps with the
#     ankle at 0.4 and the hip at 0.9 of the knee (its tests' ratios),
#     301 postures;
#   - arm26 imported from OpenSim (tests/fixtures/opensim/arm26.osim),
#     20 N at the radial styloid, elbow 0-120 deg in 0.25 deg steps,
#     481 postures (ARM_STEP=0.02 in the environment: 6,001).
# Prints each run's certified postures and its solve time per posture
# (the sum of the stages' `solve_time_s` in the JSON output, so the
# process's start, the compile and the output are left out), and the
# whole time of the same run with `--format csv -o /dev/null`.
set -e
old=$1; new=$2; rounds=${3:-3}
root=$(cd "$(dirname "$0")/../.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 - "$root" "$tmp" "${ARM_STEP:-0.25}" <<'PY'
import sys
root, tmp, arm_step = sys.argv[1], sys.argv[2], sys.argv[3]
knees = [15 + 0.25 * i for i in range(301)]
rows = ", ".join(f"({k:.2f} deg, {0.4 * k:.3f} deg, {0.9 * k:.3f} deg)" for k in knees)
open(f"{tmp}/squat_fine.pelv", "w").write(
    f'import "{root}/examples/squat.pelv"\n'
    f"study fine {{ sweep (knee_flexion, ankle_dorsiflexion, hip_flexion) in [{rows}] }}\n")
open(f"{tmp}/arm_fine.pelv", "w").write(
    'import "arm/arm26.pelv"\n'
    "load hand {\n  on r_ulna_radius_hand\n  at r_ulna_radius_hand.r_radius_styloid\n"
    "  force (0 N, -20 N, 0 N)\n}\n"
    f"study fine {{ sweep r_elbow_flex from 0 deg to 120 deg step {arm_step} deg }}\n")
PY
"$new" import "$root/tests/fixtures/opensim/arm26.osim" -o "$tmp/arm" >/dev/null 2>&1
for r in $(seq "$rounds"); do
  for model in squat_fine arm_fine; do
    for b in "$old" "$new"; do
      start=$(date +%s%N)
      RAYON_NUM_THREADS=1 "$b" run "$tmp/$model.pelv" --study fine --format csv -o /dev/null
      end=$(date +%s%N)
      RAYON_NUM_THREADS=1 "$b" run "$tmp/$model.pelv" --study fine --format json -o "$tmp/out.json"
      python3 - "$tmp/out.json" "$model" "$b" $(( (end - start) / 1000 )) <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
ps = [p for p in d["postures"] if "stages" in p]
t = sum(s["solve_time_s"] for p in ps for s in p["stages"])
print(f"{sys.argv[2]:10} {sys.argv[3]:40} certified {d['solver']['certified']}/{len(d['postures'])}"
      f"  solve {1e6 * t / len(ps):6.1f} us per posture  whole run {int(sys.argv[4]) / 1e3:7.1f} ms")
PY
    done
  done
done
