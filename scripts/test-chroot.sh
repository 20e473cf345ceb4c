#!/usr/bin/env bash
# The add-on on Blender 4.3 as well as Debian 12's 3.4: Debian 13's Blender 4.3.2 (Python 3.13)
# in a trixie chroot, made once by debootstrap and kept in TETDEFORM_CHROOT (default
# /var/cache/tetdeform/trixie, outside the repository; TETDEFORM_MIRROR, a Debian mirror URL for
# debootstrap, defaults to debootstrap's own). In it, the project is built for Python
# 3.13 into build-trixie/ (the checkout itself is mounted read-only), then pytest and every
# tests/blender/test_*.py run under Blender 4.3, the extension package is validated by
# `blender --command extension validate`, installed and enabled with `extension install-file`,
# and bends the bar.
#
# build-trixie/addon/tetdeform, a copy of the add-on's Python files with the 3.13 module, is
# mounted over addon/tetdeform inside the chroot: the tests find the add-on where they expect
# it, and the 3.11 module that scripts/setup.sh writes there is neither overwritten nor seen.
#
# Needs root (chroot, mounts) and debootstrap while the chroot does not exist yet; otherwise it
# says why it is skipped. Every mount is made in a private mount namespace (unshare -m), so they
# all vanish when the script ends, however it ends, and none is left under the chroot folder.
set -euo pipefail
cd "$(dirname "$0")/.."

# The packages the chroot needs: scripts/setup.sh's less libgtest-dev (the native suites run on
# the host; here only the module is built). libopenblas0-openmp, not the pthreads OpenBLAS that
# libopenblas-dev would pull in, for the reason setup.sh gives.
PACKAGES=(blender g++ cmake ninja-build libeigen3-dev libtet1.5-dev pybind11-dev python3-dev
          python3-numpy python3-pytest libsuitesparse-dev libopenblas-dev libopenblas0-openmp zip)

phase_start=""
phase() {  # prints how long the last phase took, then the next one's title
  [ -z "$phase_start" ] || echo "   ($((SECONDS - phase_start)) s)"
  phase_start=$SECONDS
  [ -z "$*" ] || echo "== Blender 4.3: $* =="
}

# ---- inside the chroot: build, test, package, install -------------------------------------
if [ "${1:-}" = "--in-chroot" ]; then
  cd /repo
  export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}" PYTHONDONTWRITEBYTECODE=1
  echo "   $(blender --version | head -n1), $(python3 --version)"
  phase "build for $(python3 --version) into build-trixie/"
  cmake -S . -B build-trixie/build -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DPython_EXECUTABLE=/usr/bin/python3 -DTETDEFORM_BUILD_TESTS=OFF -DTETDEFORM_BUILD_BENCH=OFF \
    -DTETDEFORM_MODULE_DIR=/repo/addon/tetdeform >/dev/null
  cmake --build build-trixie/build --parallel "$(nproc)"

  phase "Python API tests (pytest)"
  TETDEFORM_MORPH_REPORT=/repo/build-trixie/morph_peers.md PYTHONPATH=/repo/addon \
    python3 -m pytest -q -p no:cacheprovider tests/python

  phase "Blender tests (blender -b)"
  bash scripts/blender-suites.sh

  phase "extension package: build, validate, install-file, solve"
  bash scripts/package.sh --extension --no-setup
  # A fresh HOME is a fresh set of Blender user folders; without --factory-startup the second
  # Blender loads the preferences in which install-file -e enabled the extension.
  home="$(mktemp -d)"
  HOME="$home" blender -b --factory-startup --command extension install-file -r user_default -e \
    "$(ls dist/tetdeform-*-extension.zip)"
  HOME="$home" blender -b --python-exit-code 1 --python tests/install/install_and_solve.py -- \
    --extension
  rm -rf "$home"
  phase
  exit 0
fi

# ---- on the host: the chroot, the mounts ---------------------------------------------------
CHROOT="$(realpath -m "${TETDEFORM_CHROOT:-/var/cache/tetdeform/trixie}")"
[ "$CHROOT" != / ] || { echo "TETDEFORM_CHROOT must not be /" >&2; exit 1; }
MARKER="$CHROOT/.tetdeform-packages"  # written once the chroot has every package
if [ "$(id -u)" -ne 0 ] || ! command -v unshare >/dev/null; then
  echo "Blender 4.3 tests: SKIPPED (they need root and unshare, for chroot and mounts)"
  exit 0
fi
if [ ! -f "$MARKER" ] && ! command -v debootstrap >/dev/null; then
  echo "Blender 4.3 tests: SKIPPED (no chroot in $CHROOT and no debootstrap to make one;" \
       "scripts/setup.sh installs it)"
  exit 0
fi

if [ "${TETDEFORM_IN_NAMESPACE:-}" != 1 ]; then
  start=$SECONDS
  TETDEFORM_IN_NAMESPACE=1 unshare -m --propagation private bash "$0" "$@"
  echo "Blender 4.3 tests: passed in $((SECONDS - start)) s"
  exit 0
fi

phase "the trixie chroot in $CHROOT"
# debootstrap deletes its own $CHROOT/debootstrap folder when it has finished: a folder left
# with it is a broken first stage, started over. (In this namespace nothing is mounted there.)
if [ ! -x "$CHROOT/usr/bin/apt-get" ] || [ -d "$CHROOT/debootstrap" ]; then
  rm -rf "$CHROOT"
  mkdir -p "$CHROOT"
  debootstrap --variant=minbase trixie "$CHROOT" ${TETDEFORM_MIRROR:+"$TETDEFORM_MIRROR"} \
    >/tmp/tetdeform-debootstrap.log 2>&1 || { tail -n 30 /tmp/tetdeform-debootstrap.log; exit 1; }
fi
# The chroot's / a mount point of its own, so that unshare -m works inside it too
# (tests/python/test_load_errors.py); Blender, apt and the loader need /proc, /dev and /sys.
mount --bind "$CHROOT" "$CHROOT"
for fs in proc dev sys; do mount --rbind "/$fs" "$CHROOT/$fs"; done
# minbase has no /etc/mtab, which Blender reads for its file browser's list of volumes.
[ -e "$CHROOT/etc/mtab" ] || ln -s ../proc/self/mounts "$CHROOT/etc/mtab"
if [ "$(cat "$MARKER" 2>/dev/null)" != "${PACKAGES[*]}" ]; then
  chroot "$CHROOT" dpkg --configure -a  # an install cut short before
  chroot "$CHROOT" apt-get update -qq
  # policy-rc.d: no service is started in the chroot.
  printf '#!/bin/sh\nexit 101\n' >"$CHROOT/usr/sbin/policy-rc.d"
  chmod +x "$CHROOT/usr/sbin/policy-rc.d"
  chroot "$CHROOT" env DEBIAN_FRONTEND=noninteractive \
    apt-get install -y -qq --no-install-recommends "${PACKAGES[@]}" libopenblas0-pthread- >/dev/null
  chroot "$CHROOT" apt-get clean
  echo "${PACKAGES[*]}" >"$MARKER"
fi

phase
# The checkout is read-only, build-trixie/ writable, and the add-on folder and dist/ are
# build-trixie's.
mkdir -p build-trixie/addon/tetdeform build-trixie/dist dist "$CHROOT/repo"
# The add-on's source files (what git has or would add, none of the host's build products), over
# whatever an earlier run copied; the 3.13 module stays, so the build is only redone when needed.
find build-trixie/addon/tetdeform -mindepth 1 -maxdepth 1 ! -name '_native*.so' -exec rm -rf {} +
(cd addon && git ls-files -co --exclude-standard tetdeform | tar -cf - -T -) |
  tar -C build-trixie/addon -xf -
mount --bind "$PWD" "$CHROOT/repo"
mount -o remount,bind,ro "$CHROOT/repo"
mount --bind "$PWD/build-trixie" "$CHROOT/repo/build-trixie"
mount --bind "$PWD/build-trixie/addon/tetdeform" "$CHROOT/repo/addon/tetdeform"
mount --bind "$PWD/build-trixie/dist" "$CHROOT/repo/dist"
chroot "$CHROOT" /usr/bin/env -i HOME=/root PATH=/usr/bin:/bin:/usr/sbin:/sbin LANG=C.UTF-8 \
  bash /repo/scripts/test-blender4.sh --in-chroot
