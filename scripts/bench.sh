#!/usr/bin/env bash
# Builds and runs the benchmarks; appends JSON lines to bench/results/<name>.jsonl.
# Run it on a quiet machine: timings on two shared cores are noisy, so each case reports the
# median of several runs (one run at 500k tets) and methods are compared within one run.
#   scripts/bench.sh            all cases
#   scripts/bench.sh quick      10k tets only
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p bench/results
core=build/native/tetdeform_bench_core
out=bench/results/core.jsonl

"$core" elements 100000 5 "$out"
sizes=(10000 100000 500000)
[ "${1:-}" = quick ] && sizes=(10000)
for tets in "${sizes[@]}"; do
  repeats=3; [ "$tets" -ge 500000 ] && repeats=1
  "$core" edit "$tets" newton-cg "$repeats" 600 "$out"
  "$core" edit "$tets" newton-cholmod "$repeats" 600 "$out"
  # The paper's solver gets ten minutes per run; a record with status time_limit says it was cut.
  "$core" edit "$tets" paper "$repeats" 600 "$out"
done

# The morph (Eq. 6) of the ~10k-tet bar and its 360 degree twist, 20 samples, median of 3:
# unanchored (the default) and with the bottom anchored.
apps=build/native/tetdeform_bench_apps
"$apps" morph 10000 360 20 3 0 1 bench/results/apps.jsonl
"$apps" morph 10000 360 20 3 1 1 bench/results/apps.jsonl
"$apps" morph 10000 360 20 3 0 0 bench/results/apps.jsonl  # without the predictor

if [ -x build/native/tetdeform_bench_meshing ]; then
  build/native/tetdeform_bench_meshing bench/results/meshing.jsonl
fi

# The add-on in Blender: Bake Handles of 100 frames, ~5k-tet cage, ~100k-vertex mesh.
if command -v blender >/dev/null; then
  SCRIPTS="$(mktemp -d)"
  mkdir -p "$SCRIPTS/addons"
  ln -s "$PWD/addon/tetdeform" "$SCRIPTS/addons/tetdeform"
  OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}" BLENDER_USER_SCRIPTS="$SCRIPTS" \
    blender -b --factory-startup --python-exit-code 1 --python scripts/bench_blender.py -- \
    --out bench/results/apps.jsonl --repeats 3
  rm -rf "$SCRIPTS"
fi
