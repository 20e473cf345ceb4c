#!/usr/bin/env bash
# The test command: sets up and builds, then runs the native, Python and Blender suites, on
# Debian 12's Blender 3.4 here and on Blender 4.3 and 5.2 in Debian chroots. Each section prints
# its duration; README gives the figures, cold and warm.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
section_start=""
section() {  # the last section's duration, then the next one's title
  [ -z "$section_start" ] || echo "   [section: $((SECONDS - section_start)) s]"
  section_start=$SECONDS
  [ -z "$*" ] || echo "== $* =="
}

section "setup and build (scripts/setup.sh)"
bash scripts/setup.sh

# The chroots (debootstrap and apt-get: mostly waiting on the archive) are made while the host
# suites run; their tests come last, on the zip.
mkdir -p build-chroot
suites=(trixie sid)
prepares=()
for suite in "${suites[@]}"; do
  bash scripts/test-chroot.sh "$suite" --prepare >"build-chroot/$suite.prepare.log" 2>&1 &
  prepares+=($!)
done

section "native tests (ctest)"
ctest --test-dir build --output-on-failure -j "$(nproc)"

# libgomp busy-waits by default, which is 10-40x slower when another process holds a core
# (docs/addon.md); Blender loads libgomp itself, so it is set before the interpreters start.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"

section "Python API tests (pytest)"
PYTHONPATH="$PWD/addon" /usr/bin/python3.11 -m pytest -q tests/python

section "Blender 3.4 tests (blender -b)"
bash scripts/blender-suites.sh
section "GUI tests (Blender's window under Xvfb, simulated input)"
bash tests/gui/run.sh

section "the chroots for Blender 4.3 and 5.2 (made meanwhile)"
roots=()
for i in "${!suites[@]}"; do
  log="build-chroot/${suites[$i]}.prepare.log"
  if ! wait "${prepares[$i]}"; then
    cat "$log"
    echo "test: the ${suites[$i]} chroot could not be made ($log)" >&2
    exit 1
  fi
  cat "$log"
  if grep -q SKIPPED "$log"; then continue; fi
  roots+=("${TETDEFORM_CHROOT_DIR:-/var/cache/tetdeform}/${suites[$i]}")
done

section "one zip for every Python; installed on a machine without TetGen and SuiteSparse"
# The zip_install.sh packages with these roots: a module for Python 3.11, 3.13 and 3.14.
TETDEFORM_PYTHON_ROOTS="${roots[*]}" bash tests/install/zip_install.sh
zip_file="$(ls dist/tetdeform-*[0-9].zip | head -n1)"

section "native and Python suites under ASan + UBSan"
bash scripts/test-sanitizers.sh
section "libFuzzer targets, a few seconds each on their corpora (crash inputs replayed)"
FUZZ_SEED=1 bash scripts/fuzz.sh 5

for suite in "${suites[@]}"; do
  section "$suite chroot: pytest, blender -b suites, extension, on the zip"
  bash scripts/test-chroot.sh "$suite" "$zip_file"
done
section
echo "all test suites passed in $((SECONDS - start)) s"
