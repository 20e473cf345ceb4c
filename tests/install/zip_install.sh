#!/usr/bin/env bash
# Installs the packaged zip into a fresh Blender user folder on a "machine" without our build
# dependencies: in a mount namespace, every system library the module needs that Blender does
# not need itself (TetGen, CHOLMOD and the rest of SuiteSparse, METIS) is hidden under an empty
# file. Debian's Blender links BLAS/LAPACK itself, so those stay visible here; the zip bundles
# them for Blenders that do not. Needs root (unshare -m); skipped with a reason otherwise. First,
# with or without root: the glibc and libstdc++ versions README and docs/addon.md state are the
# ones package.sh measured the zip's binaries to need.
set -euo pipefail
cd "$(dirname "$0")/../.."
log=/tmp/tetdeform-package.log
bash scripts/package.sh >"$log" 2>&1 || { cat "$log"; exit 1; }
grep '^package:' "$log"

glibc="$(sed -n 's/^package: .* need glibc \([0-9.]*\) or newer .*/\1/p' "$log")"
glibcxx="$(sed -n 's/^package: .* libstdc++ with \(GLIBCXX_[0-9.]*\) .*/\1/p' "$log")"
[ -n "$glibc" ] && [ -n "$glibcxx" ] ||
  { echo "zip install test: package.sh printed no glibc figure" >&2; exit 1; }
for doc in README.md docs/addon.md; do
  text="$(tr '\n' ' ' <"$doc")"  # a claim may wrap across lines
  claims="$(grep -o 'glibc [0-9][0-9.]* or \(newer\|later\)' <<<"$text" || true)"
  tokens="$(grep -o 'GLIBC\(XX\)\?_[0-9][0-9.]*[0-9]' <<<"$text" || true)"
  wrong="$( (echo "$claims" | grep -vxF "glibc $glibc or newer"
             echo "$tokens" | grep -vxF -e "GLIBC_$glibc" -e "$glibcxx") | grep . | sort -u |
           paste -sd, - | sed 's/,/, /g' || true)"
  [ -n "$claims" ] || wrong="no 'glibc N or newer'"
  if [ -n "$wrong" ]; then
    echo "zip install test: $doc states $wrong, but the zip needs glibc $glibc or newer and" \
         "$glibcxx (package.sh)" >&2
    exit 1
  fi
done
echo "zip install test: README.md and docs/addon.md state glibc $glibc or newer, as measured"

if [ "$(id -u)" -ne 0 ] || ! command -v unshare >/dev/null; then
  echo "zip install test: the install skipped (needs root and unshare for a mount namespace)"
  exit 0
fi
zip_file="$(ls dist/tetdeform-*[0-9].zip | head -n1)"  # not the -extension.zip
module=(addon/tetdeform/_native*.so)

needed() { ldd "$1" | awk '$2 == "=>" && $3 ~ /^\// {print $3}'; }
# CHOLMOD is opened at run time (native/src/cholmod_library.cpp): ldd does not list it.
cholmod="$(readlink -f "$(sed -n 's/^CHOLMOD_LIBRARY:FILEPATH=//p' build/CMakeCache.txt)")"
# Blender's own libraries stay (compared as files: one library has several paths).
blender_libs="$(needed /usr/bin/blender | xargs readlink -f)"
hidden=()
for lib in $(needed "${module[0]}") "$cholmod" $(needed "$cholmod"); do
  lib="$(readlink -f "$lib")"
  grep -qxF "$lib" <<<"$blender_libs" && continue
  case "$(basename "$lib")" in libc.so*|libm.so*|libstdc++*|libgcc_s*|libgomp*) continue;; esac
  [[ " ${hidden[*]} " == *" $lib "* ]] || hidden+=("$lib")
done
echo "zip install test: hiding ${hidden[*]}"
user="$(mktemp -d)"
trap 'rm -rf "$user"' EXIT
mounts=""
for lib in "${hidden[@]}"; do mounts+="mount --bind /dev/null '$lib' && "; done
BLENDER_USER_SCRIPTS="$user" unshare -m sh -c "$mounts blender -b --factory-startup \
  --python-exit-code 1 --python tests/install/install_and_solve.py -- --zip '$zip_file'"
