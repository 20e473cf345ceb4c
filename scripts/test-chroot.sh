#!/usr/bin/env bash
# The add-on on the other Blenders it supports, each in a Debian chroot made by debootstrap and
# kept in /var/cache/tetdeform/SUITE (TETDEFORM_CHROOT_DIR overrides the parent folder;
# TETDEFORM_MIRROR, a Debian mirror URL for debootstrap, defaults to debootstrap's own):
#   trixie   Debian 13: Blender 4.3.2, Python 3.13
#   sid      Debian unstable: Blender 5.2 LTS, Python 3.14 (slotted actions, no Action.fcurves)
#
#   scripts/test-chroot.sh SUITE --prepare   makes the chroot and installs its packages (test.sh
#                                            runs it in the background while the host tests run)
#   scripts/test-chroot.sh SUITE ZIP         the tests, on the add-on of ZIP (scripts/package.sh
#                                            with the chroots' Pythons: one zip for every Blender)
#
# Nothing is compiled in the chroot: the chroot's Python and pybind11 headers are what the host
# builds that Python's module against (scripts/package.sh), so every module links the host's
# (Debian 12's) glibc, TetGen 1.5 and SuiteSparse, bundled in the zip. The tests run on the zip's
# add-on folder, unpacked into build-chroot/SUITE/addon/tetdeform and mounted over
# addon/tetdeform: pytest, every tests/blender/test_*.py, the GUI suite under Xvfb (sid), and
# the extension: validated by `blender --command extension validate`, installed and enabled with
# `extension install-file`, and bending the bar.
#
# Needs root (chroot, mounts) and debootstrap while the chroot does not exist yet; otherwise it
# says why it is skipped. Every mount is made in a private mount namespace (unshare -m), so they
# all vanish when the script ends, however it ends, and none is left under the chroot folder.
set -euo pipefail
cd "$(dirname "$0")/.."

SUITE="${1:-}"
# python3-dev, pybind11-dev: the headers the host builds this Python's module against.
PACKAGES=(blender python3-numpy python3-pytest python3-dev pybind11-dev zip)
APT_OPTIONS=()
GUI=0
case "$SUITE" in
  trixie) LABEL="Blender 4.3 (Debian 13)" ;;
  sid)
    LABEL="Blender 5.2 (Debian unstable)"
    # Blender's Extensions add-on imports these, and Debian's blender there does not pull them in
    # (every start printed its traceback). xvfb, xauth: the GUI suite.
    PACKAGES+=(python3-cattr python3-requests xvfb xauth)
    # Unstable's Release file can be past its Valid-Until between archive updates.
    APT_OPTIONS=(-o Acquire::Check-Valid-Until=false)
    GUI=1 ;;
  *) echo "usage: scripts/test-chroot.sh trixie|sid --prepare|ZIP" >&2; exit 1 ;;
esac
ACTION="${2:-}"
[ -n "$ACTION" ] || { echo "test-chroot: say --prepare or the zip to test" >&2; exit 1; }

phase_start=""
phase() {  # prints how long the last phase took, then the next one's title
  [ -z "$phase_start" ] || echo "   ($((SECONDS - phase_start)) s)"
  phase_start=$SECONDS
  [ -z "$*" ] || echo "== $LABEL: $* =="
}

# ---- inside the chroot: the tests on the zip's add-on --------------------------------------
if [ "$ACTION" = "--in-chroot" ]; then
  cd /repo
  export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}" PYTHONDONTWRITEBYTECODE=1
  echo "   $(blender --version 2>/dev/null | head -n1), $(python3 --version)"
  phase "Python API tests (pytest)"
  TETDEFORM_MORPH_REPORT="/repo/build-chroot/$SUITE/morph_peers.md" \
    TETDEFORM_MORPH_MOTION_REPORT="/repo/build-chroot/$SUITE/morph_motion.md" PYTHONPATH=/repo/addon \
    python3 -m pytest -q -p no:cacheprovider tests/python

  phase "Blender tests (blender -b)"
  bash scripts/blender-suites.sh

  if [ "$GUI" = 1 ]; then
    phase "GUI tests (Blender's window under Xvfb)"
    bash tests/gui/run.sh
  fi

  phase "extension: validate, install-file, solve"
  ext="/repo/build-chroot/$SUITE/tetdeform-extension.zip"
  rm -f "$ext"
  blender -b --factory-startup --command extension build --source-dir /repo/addon/tetdeform \
    --output-filepath "$ext" >/dev/null
  blender -b --factory-startup --command extension validate "$ext"
  # A fresh HOME is a fresh set of Blender user folders; without --factory-startup the second
  # Blender loads the preferences in which install-file -e enabled the extension.
  home="$(mktemp -d)"
  HOME="$home" blender -b --factory-startup --command extension install-file -r user_default -e \
    "$ext"
  HOME="$home" blender -b --python-exit-code 1 --python tests/install/install_and_solve.py -- \
    --extension
  rm -rf "$home"
  phase
  exit 0
fi

# ---- on the host: the chroot, the mounts ---------------------------------------------------
CHROOT="$(realpath -m "${TETDEFORM_CHROOT_DIR:-/var/cache/tetdeform}/$SUITE")"
MARKER="$CHROOT/.tetdeform-packages"  # written once the chroot has every package
if [ "$(id -u)" -ne 0 ] || ! command -v unshare >/dev/null; then
  echo "$LABEL tests: SKIPPED (they need root and unshare, for chroot and mounts)"
  exit 0
fi
if [ ! -f "$MARKER" ] && ! command -v debootstrap >/dev/null; then
  echo "$LABEL tests: SKIPPED (no chroot in $CHROOT and no debootstrap to make one;" \
       "scripts/setup.sh installs it)"
  exit 0
fi

if [ "${TETDEFORM_IN_NAMESPACE:-}" != 1 ]; then
  start=$SECONDS
  TETDEFORM_IN_NAMESPACE=1 unshare -m --propagation private bash "$0" "$@"
  if [ "$ACTION" = --prepare ]; then
    echo "$LABEL chroot: ready in $((SECONDS - start)) s"
  else
    echo "$LABEL tests: passed in $((SECONDS - start)) s"
  fi
  exit 0
fi

# Made and filled once; a later run finds the marker and goes straight on.
prepare() {
  # debootstrap deletes its own $CHROOT/debootstrap folder when it has finished: a folder left
  # with it is a broken first stage, started over. (In this namespace nothing is mounted there.)
  if [ ! -x "$CHROOT/usr/bin/apt-get" ] || [ -d "$CHROOT/debootstrap" ]; then
    rm -rf "$CHROOT"
    mkdir -p "$CHROOT"
    debootstrap --variant=minbase "$SUITE" "$CHROOT" ${TETDEFORM_MIRROR:+"$TETDEFORM_MIRROR"} \
      >"$CHROOT.debootstrap.log" 2>&1 || { tail -n 30 "$CHROOT.debootstrap.log"; exit 1; }
  fi
  # The chroot's / a mount point of its own, so that unshare -m works inside it too
  # (tests/python/test_load_errors.py); Blender, apt and the loader need /proc, /dev and /sys.
  mount --bind "$CHROOT" "$CHROOT"
  for fs in proc dev sys; do mount --rbind "/$fs" "$CHROOT/$fs"; done
  # minbase has no /etc/mtab, which Blender reads for its file browser's list of volumes.
  [ -e "$CHROOT/etc/mtab" ] || ln -s ../proc/self/mounts "$CHROOT/etc/mtab"
  if [ "$(cat "$MARKER" 2>/dev/null)" != "${PACKAGES[*]}" ]; then
    chroot "$CHROOT" dpkg --configure -a  # an install cut short before
    chroot "$CHROOT" apt-get "${APT_OPTIONS[@]}" update -qq
    # policy-rc.d: no service is started in the chroot.
    printf '#!/bin/sh\nexit 101\n' >"$CHROOT/usr/sbin/policy-rc.d"
    chmod +x "$CHROOT/usr/sbin/policy-rc.d"
    chroot "$CHROOT" env DEBIAN_FRONTEND=noninteractive apt-get "${APT_OPTIONS[@]}" \
      install -y -qq --no-install-recommends "${PACKAGES[@]}" >/dev/null
    chroot "$CHROOT" apt-get clean
    echo "${PACKAGES[*]}" >"$MARKER"
  fi
}

phase "the $SUITE chroot in $CHROOT"
prepare
phase
[ "$ACTION" != --prepare ] || exit 0

ZIP="$(realpath "$ACTION")"
[ -f "$ZIP" ] || { echo "test-chroot: $ACTION is not a file" >&2; exit 1; }
# The checkout is read-only, build-chroot/SUITE writable, and the add-on folder the zip's.
work="build-chroot/$SUITE"
rm -rf "$work/addon"
mkdir -p "$work/addon" "$CHROOT/repo"
unzip -q "$ZIP" -d "$work/addon"
[ -d "$work/addon/tetdeform" ] || { echo "test-chroot: $ZIP holds no tetdeform/" >&2; exit 1; }
mount --bind "$PWD" "$CHROOT/repo"
mount -o remount,bind,ro "$CHROOT/repo"
mount --bind "$PWD/$work" "$CHROOT/repo/$work"
mount --bind "$PWD/$work/addon/tetdeform" "$CHROOT/repo/addon/tetdeform"
chroot "$CHROOT" /usr/bin/env -i HOME=/root PATH=/usr/bin:/bin:/usr/sbin:/sbin LANG=C.UTF-8 \
  bash /repo/scripts/test-chroot.sh "$SUITE" --in-chroot
