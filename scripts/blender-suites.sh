#!/usr/bin/env bash
# Every tests/blender/test_*.py in a fresh `blender -b`, with the repository's add-on found
# through tests/blender/user_scripts: run by scripts/test.sh (Blender 3.4) and, inside the
# trixie and sid chroots, by scripts/test-chroot.sh (Blender 4.3 and 5.2).
set -euo pipefail
cd "$(dirname "$0")/.."
for t in tests/blender/test_*.py; do
  echo "-- $t"
  BLENDER_USER_SCRIPTS="$PWD/tests/blender/user_scripts" \
    blender -b --factory-startup --python-exit-code 1 --python "$t" -- --repo "$PWD"
done
