#!/usr/bin/env bash
# The test command: sets up and builds, then runs the native, Python and Blender suites.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

echo "== native tests (ctest) =="
ctest --test-dir build --output-on-failure -j "$(nproc)"

# libgomp busy-waits by default, which is 10-40x slower when another process holds a core
# (docs/addon.md); Blender loads libgomp itself, so it is set before the interpreters start.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"

if compgen -G "tests/python/test_*.py" >/dev/null; then
  echo "== Python API tests (pytest) =="
  PYTHONPATH="$PWD/addon" /usr/bin/python3.11 -m pytest -q tests/python
fi

if compgen -G "tests/blender/test_*.py" >/dev/null; then
  echo "== Blender tests (blender -b) =="
  bash scripts/blender-suites.sh
fi
echo "== GUI tests (Blender's window under Xvfb, simulated input) =="
bash tests/gui/run.sh
echo "== zip install on a machine without TetGen and SuiteSparse (mount namespace) =="
bash tests/install/zip_install.sh
echo "== native and Python suites under ASan + UBSan =="
bash scripts/test-sanitizers.sh
echo "== libFuzzer targets, a few seconds each on their corpora (crash inputs replayed) =="
FUZZ_SEED=1 bash scripts/fuzz.sh 5
echo "== Blender 4.3 (Debian 13 chroot): build, pytest, blender -b suites, extension =="
bash scripts/test-blender4.sh
echo "all test suites passed"
