#!/usr/bin/env bash
# The GUI tests: Blender's real window on a virtual X server (Xvfb), driven by simulated input
# (--enable-event-simulate). Skipped, with the reason printed, only where Xvfb cannot start.
#   tests/gui/run.sh                  run them
#   tests/gui/run.sh --shots DIR      and write the README screenshots into DIR
set -euo pipefail
cd "$(dirname "$0")/../.."
if ! command -v xvfb-run >/dev/null; then
  echo "GUI tests skipped: xvfb-run is not installed (scripts/setup.sh installs xvfb)"
  exit 0
fi
if ! xvfb-run -a -s "-screen 0 640x480x24" true 2>/dev/null; then
  echo "GUI tests skipped: Xvfb cannot start here"
  exit 0
fi
for t in tests/gui/test_*.py; do
  echo "-- $t"
  # The window's size decides what the screenshots show: the whole sidebar at 1300 rows.
  OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}" \
    BLENDER_USER_SCRIPTS="$PWD/tests/blender/user_scripts" \
    timeout 600 xvfb-run -a -s "-screen 0 1600x1300x24" \
    blender --factory-startup --enable-event-simulate --python-exit-code 1 --python "$t" -- --repo "$PWD" "$@"
done
