#!/usr/bin/env bash
# The demo: sets up and builds if needed, then runs scripts/demo_scene.py in Blender headless.
# A bar bent by an Empty and Suzanne deformed in a voxel cage, and a bar morphed to a twist (its
# slider keyed over frames 1-48); writes out/demo.blend (with the result shape keys and the
# playing morph), out/rest.png, out/deformed.png, out/distortion.png, out/morph_filmstrip.png
# and out/stats.json, and prints the solver's figures. Usage: bash scripts/demo.sh [out-dir]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="$(realpath -m "${1:-out}")"

bash scripts/setup.sh  # installs only what is missing; the build is incremental

# Blender finds the add-on of this checkout through a throw-away user scripts folder.
SCRIPTS="$(mktemp -d)"
trap 'rm -rf "$SCRIPTS"' EXIT
mkdir -p "$SCRIPTS/addons"
ln -s "$PWD/addon/tetdeform" "$SCRIPTS/addons/tetdeform"

# libgomp's default busy-waiting makes solves 10-40x slower whenever another process holds a
# core (see docs/addon.md); Blender loads libgomp itself, so this must be set before it starts.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"

BLENDER_USER_SCRIPTS="$SCRIPTS" blender -b --factory-startup --python-exit-code 1 \
  --python scripts/demo_scene.py -- --out "$OUT"
