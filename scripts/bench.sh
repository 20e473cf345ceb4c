#!/usr/bin/env bash
# Builds and runs the benchmarks; appends JSON lines to bench/results/<name>.jsonl.
# Run it on a quiet machine: timings on two shared cores are noisy, so each case reports the
# median of several runs (one run at 500k tets) and methods are compared within one run.
#   scripts/bench.sh            all cases
#   scripts/bench.sh quick      10k tets only
#   scripts/bench.sh sphere     only the dense UV sphere edits (issue 11, item 15)
#   scripts/bench.sh cage       only the voxel-cage edits with many handle points (item 16)
#   scripts/bench.sh live       only the live-editing sweeps in Blender (issue 10)
#   scripts/bench.sh volume     only the volume-stiffness pulls and bends in Blender (issue 19)
#   scripts/bench.sh surfaces   only the smooth-surface and dent figures in Blender (issue 27)
#   scripts/bench.sh bake       only the bakes pressed in the window against headless (issue 19)
#   scripts/bench.sh bind       only what a Mesh bind costs, and how long Bind blocks the window
set -euo pipefail
cd "$(dirname "$0")/.."
# As Blender is told to run the solver: libgomp's default spin-wait made 2-thread runs of the
# solver benchmark 4-12x slower on a loaded machine (issue 28).
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"
bash scripts/setup.sh
mkdir -p bench/results
core=build/native/tetdeform_bench_core
out=bench/results/core.jsonl

# UV spheres of radius 1 (Blender's primitive_uv_sphere_add), 45 and 15 degrees about y plus a
# translation; and the 25.6k-tet voxel cage of the 256 x 128 sphere with 20 to 6657 points a side.
sphere_cases() {
  "$core" sphere 128 64 45 3 600 "$out"
  "$core" sphere 256 128 45 3 600 "$out"
  "$core" sphere 256 128 15 3 600 "$out"
}
cage_cases() {
  for points in 20 100 500 6657; do "$core" cage "$points" 5 "$out"; done
}
# A command running Blender with the repository's add-on linked as a user add-on.
with_addon() {
  local scripts status=0
  scripts="$(mktemp -d)"
  mkdir -p "$scripts/addons"
  ln -s "$PWD/addon/tetdeform" "$scripts/addons/tetdeform"
  BLENDER_USER_SCRIPTS="$scripts" "$@" || status=$?
  rm -rf "$scripts"
  return "$status"
}
# A script of the add-on in `blender -b` (after it: the script's arguments).
blender_bench() {
  with_addon blender -b --factory-startup --python-exit-code 1 --python "$1" -- "${@:2}"
}
# A bake pressed in the window (Xvfb) against the same .blend baked headless (issue 19), medians
# of 3: Bake Handles of 100 frames of the 3240-tet bar and of the 100k-vertex sphere in a voxel
# cage, and Bake Morph of the demo's 48-frame Morph Bar.
bake_cases() {
  local dir name script=scripts/bench_bake_gui.py
  dir="$(mktemp -d)"
  for name in bar sphere morph; do
    blender_bench "$script" --make "$dir/$name.blend" --scene "$name"
    with_addon blender -b --factory-startup "$dir/$name.blend" --python-exit-code 1 \
      --python "$script" -- --headless "$dir/$name.json"
    with_addon xvfb-run -a -s "-screen 0 1600x900x24" blender --factory-startup \
      "$dir/$name.blend" --python-exit-code 1 --python "$script" -- \
      --window "$dir/$name.json" --out bench/results/apps.jsonl
  done
  rm -rf "$dir"
}
# Live editing: a 90 degree sweep in 60 updates, a ~5k-tet cage of ~100k vertices (Auto, Cholesky,
# CG) and a ~20k-tet mesh bind, against solving each step from scratch.
live_cases() {
  blender_bench scripts/bench_live.py --out bench/results/live.jsonl --repeats 3
}
# Volume Stiffness 0, 4, 10 on the demo bar pulled 25% and bent 90 degrees (issue 19).
volume_cases() {
  blender_bench scripts/bench_volume.py --out bench/results/volume.jsonl --repeats 5
}
# Issue 27's surfaces: the arm, a UV sphere and Suzanne in the default Voxel Cage and the arm in
# a Cage Object, Smooth Surface off and on, and the arm bound as a Mesh (the crease and dent
# figures on the evaluated mesh).
surface_cases() {
  blender_bench scripts/bench_surfaces.py --repo "$PWD" --out bench/results/surfaces.jsonl
}
# Mesh binds of UV spheres of 2k to 200k vertices (tets, seconds, memory: the panel's estimate
# is fitted to them), and the Bind button on the 80k-vertex one in the window under Xvfb.
bind_cases() {
  blender_bench scripts/bench_bind.py --out bench/results/bind.jsonl --repeats 1
  with_addon xvfb-run -a -s "-screen 0 1600x900x24" blender --factory-startup \
    --enable-event-simulate --python scripts/bench_bind_gui.py -- --out bench/results/bind.jsonl
}
case "${1:-}" in
  sphere) sphere_cases; exit 0 ;;
  bind) bind_cases; exit 0 ;;
  live) live_cases; exit 0 ;;
  volume) volume_cases; exit 0 ;;
  surfaces) surface_cases; exit 0 ;;
  bake) bake_cases; exit 0 ;;
  cage) cage_cases; exit 0 ;;
esac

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

if [ "${1:-}" != quick ]; then
  sphere_cases
  cage_cases
fi

# The morph (Eq. 6) of the ~10k-tet bar and its 360 degree twist, 20 samples, median of 3:
# unanchored (the default) and with the bottom anchored.
apps=build/native/tetdeform_bench_apps
"$apps" morph 10000 360 20 3 0 1 bench/results/apps.jsonl
"$apps" morph 10000 360 20 3 1 1 bench/results/apps.jsonl
"$apps" morph 10000 360 20 3 0 0 bench/results/apps.jsonl  # without the predictor

# Deformation learning (Eq. 9) from 2 and 4 example poses on ~10k and ~100k tets, against the
# plain edit of the same handle and against MeshIK (median of 3 and of 1).
for examples in 2 4; do
  "$apps" learn 10000 "$examples" 3 bench/results/apps.jsonl
  "$apps" learn 100000 "$examples" 1 bench/results/apps.jsonl
done

# Deformation transfer (Eq. 7) onto ~100k-tet targets, against the plain edit of the source.
PYTHONPATH="$PWD/addon" "${TETDEFORM_PYTHON:-/usr/bin/python3.11}" scripts/bench_transfer.py \
  bench/results/apps.jsonl

if [ -x build/native/tetdeform_bench_meshing ]; then
  build/native/tetdeform_bench_meshing bench/results/meshing.jsonl
fi

# The add-on in Blender: Bake Handles of 100 frames, ~5k-tet cage, ~100k-vertex mesh.
if command -v blender >/dev/null; then
  blender_bench scripts/bench_blender.py --out bench/results/apps.jsonl --repeats 3
  live_cases
  volume_cases
  surface_cases
  if command -v xvfb-run >/dev/null; then bake_cases; fi
fi
