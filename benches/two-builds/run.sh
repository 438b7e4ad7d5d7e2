#!/bin/sh
# usage: benches/two-builds/run.sh OLD_COMMIT [ROUNDS] [sweeps]
# Compiles the generated models of 100, 1,000 and 10,000 muscles
# (benches/common's generator) with this checkout and with OLD_COMMIT,
# in alternation, and prints the medians and the growth per decade.
# With `sweeps`: runs the pelvis sweeps of BENCHMARKS.md instead, on one
# thread, and prints ms per posture of each build.
set -e
root=$(git rev-parse --show-toplevel)
old="$root/target/two-builds/old"
rm -rf "$old"
git -C "$root" worktree prune
git -C "$root" worktree add --detach -f "$old" "$1" >/dev/null
# Two packages of one name and version cannot share a build.
sed -i '0,/^version = .*/s//version = "0.0.1-old"/' "$old/Cargo.toml"
cd "$root/benches/two-builds"
RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1} CARGO_TARGET_DIR="$root/target/two-builds/target" cargo run --release -q -- "${2:-9}" $3
