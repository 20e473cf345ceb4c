#!/usr/bin/env bash
# Makes dist/tetdeform-<version>.zip: the tetdeform/ add-on folder with the native module built
# for TETDEFORM_PYTHON (default /usr/bin/python3.11, Debian's Blender) and, in tetdeform/lib/,
# the shared libraries it needs that a stock system may lack (TetGen, CHOLMOD and the rest of
# SuiteSparse, METIS, BLAS/LAPACK), with their licence texts. The module finds them through its
# RPATH ($ORIGIN/lib). Blender 3.4-4.1 install the zip under Preferences > Add-ons > Install,
# 4.2+ as an extension (Install from Disk).
#
# What stays a system dependency, and why: glibc (libc, libm; the module needs glibc >= the
# version printed below), libstdc++ and libgcc_s (every desktop Linux has them, and Blender
# itself links them), and libgomp: Blender may already have an OpenMP runtime loaded, and a
# second copy of one in the same process is what OpenMP warns against.
#
# --extension: the archive Blender 4.2+'s own `blender --command extension build` makes of the
# same folder (files at the archive's root, dist/tetdeform-<version>-extension.zip), checked by
# `extension validate`; needs a Blender 4.2+ on PATH (scripts/test-blender4.sh runs it in the
# Debian 13 chroot). --no-setup packages the module already built instead of running setup.sh
# (the chroot builds its own for its Python).
set -euo pipefail
cd "$(dirname "$0")/.."
extension=0 setup=1
for arg in "$@"; do
  case "$arg" in
    --extension) extension=1 ;;
    --no-setup) setup=0 ;;
    *) echo "package: unknown argument $arg (--extension, --no-setup)" >&2; exit 1 ;;
  esac
done
[ "$setup" = 0 ] || bash scripts/setup.sh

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
module="${modules[0]}"
# TetGen runs in this executable beside the module (addon/tetdeform/mesher.py); same RPATH.
mesher=addon/tetdeform/tetdeform_mesher
[ -x "$mesher" ] || { echo "package: $mesher was not built" >&2; exit 1; }

stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
(cd addon && tar --exclude='__pycache__' --exclude='*.pyc' --exclude='lib' -cf - tetdeform) |
  tar -C "$stage" -xf -
mkdir -p "$stage/tetdeform/lib/licenses"

# Every library the loader resolves for the module or the mesher, less the system ones above.
system='^(linux-vdso|ld-linux|libc\.so|libm\.so|libpthread|libdl|librt|libstdc\+\+|libgcc_s|libgomp)'
bundled=()
while read -r name path; do
  [[ "$name" =~ $system ]] && continue
  [ -f "$path" ] || { echo "package: $name not found ($path)" >&2; exit 1; }
  cp -L "$path" "$stage/tetdeform/lib/$name"
  bundled+=("$name")
  package="$(dpkg -S "$(readlink -f "$path")" 2>/dev/null | head -n1 | cut -d: -f1)"
  if [ -n "$package" ] && [ -f "/usr/share/doc/$package/copyright" ]; then
    cp "/usr/share/doc/$package/copyright" "$stage/tetdeform/lib/licenses/$package.txt"
  fi
done < <(ldd "$module" "$mesher" | awk '$2 == "=>" && $3 ~ /^\// {print $1, $3}' | sort -u)

mkdir -p dist
ZIP="dist/tetdeform-$VERSION.zip"
rm -f "$ZIP"
(cd "$stage" && zip -qr "$OLDPWD/$ZIP" tetdeform)
echo "package: wrote $ZIP ($(basename "$module"), bundling ${bundled[*]})"
glibc="$(objdump -T "$module" "$mesher" "$stage"/tetdeform/lib/*.so* 2>/dev/null |
         grep -o 'GLIBC_[0-9.]*' | sort -V -u | tail -n1)"
glibcxx="$(objdump -T "$module" "$stage"/tetdeform/lib/*.so* 2>/dev/null |
           grep -o 'GLIBCXX_[0-9.]*' | sort -V -u | tail -n1)"
echo "package: needs $glibc or newer, libstdc++ with $glibcxx, libgcc_s and libgomp from the system"

if [ "$extension" = 1 ]; then
  EXT="dist/tetdeform-$VERSION-extension.zip"
  rm -f "$EXT"
  blender -b --factory-startup --command extension build --source-dir "$stage/tetdeform" \
    --output-filepath "$PWD/$EXT" >/dev/null
  for archive in "$ZIP" "$EXT"; do
    blender -b --factory-startup --command extension validate "$archive"
  done
  echo "package: wrote $EXT (blender --command extension build)"
fi
