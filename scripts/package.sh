#!/usr/bin/env bash
# Makes dist/tetdeform-<version>.zip: the tetdeform/ add-on folder with the native module built
# for TETDEFORM_PYTHON (default /usr/bin/python3.11, Debian's Blender). Blender 3.4-4.1 install it
# under Preferences > Add-ons > Install, 4.2+ as an extension (Install from Disk).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

VERSION="$(sed -n 's/^version = "\(.*\)"/\1/p' addon/tetdeform/blender_manifest.toml)"
modules=(addon/tetdeform/_native*.so)
if [ ! -e "${modules[0]}" ]; then
  echo "package: addon/tetdeform/_native*.so was not built" >&2
  exit 1
fi
if [ "${#modules[@]}" -ne 1 ]; then
  echo "package: several native modules (${modules[*]}); remove the stale ones" >&2
  exit 1
fi

mkdir -p dist
ZIP="dist/tetdeform-$VERSION.zip"
rm -f "$ZIP"
(cd addon && zip -qr "../$ZIP" tetdeform -x '*/__pycache__/*' '*.pyc')
echo "package: wrote $ZIP ($(basename "${modules[0]}"))"
# The module links these shared libraries dynamically: the target machine needs them too.
echo "package: runtime libraries needed besides glibc/libstdc++:"
ldd "${modules[0]}" | awk '$1 ~ /^lib(tet|cholmod|gomp|amd|colamd|camd|ccolamd|suitesparseconfig|metis|lapack|blas|openblas)/ {print "  " $1}'
