#!/usr/bin/env bash
# Makes dist/tetdeform-<version>.zip: the tetdeform/ add-on folder with the native module built
# for TETDEFORM_PYTHON (default /usr/bin/python3.11, Debian's Blender 3.4), for the Python of each
# root in TETDEFORM_PYTHON_ROOTS (space-separated; scripts/test.sh passes the chroots of
# scripts/test-chroot.sh: Python 3.13 and 3.14), and, in tetdeform/lib/, the shared libraries they
# need that a stock system may lack (TetGen, CHOLMOD and the rest of SuiteSparse, METIS,
# BLAS/LAPACK), with their licence texts. Python imports the module whose suffix is its own
# (_native.cpython-311-x86_64-linux-gnu.so, -313-, -314-), so one zip serves Blender 3.4 to 5.2.
# Every module is compiled here, against the other Pythons' headers only (native/bindings/
# CMakeLists.txt): they all link this machine's glibc and libraries, and share lib/, found
# through their RPATH ($ORIGIN/lib). Blender 3.4-4.1 install the zip under Preferences > Add-ons >
# Install, 4.2+ as an extension (Install from Disk).
#
# What stays a system dependency, and why: glibc (libc, libm, libmvec; the zip needs glibc >= the
# version printed at the end), libstdc++ and libgcc_s (every desktop Linux has them, and Blender
# itself links them), and libgomp: Blender may already have an OpenMP runtime loaded, and a
# second copy of one in the same process is what OpenMP warns against.
#
# --extension: the archive Blender 4.2+'s own `blender --command extension build` makes of the
# same folder (files at the archive's root, dist/tetdeform-<version>-extension.zip), checked by
# `extension validate`; needs a Blender 4.2+ on PATH (scripts/test-chroot.sh builds it in its
# chroots instead). --no-setup packages what is already built instead of running setup.sh.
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
# The other Pythons' modules, built afresh into build/modules/ (a stale one must not be shipped).
read -r -a roots <<<"${TETDEFORM_PYTHON_ROOTS:-}"
rm -rf build/modules
if [ ${#roots[@]} -gt 0 ]; then
  list="$(IFS=';'; echo "${roots[*]}")"
  cmake -S . -B build -DTETDEFORM_PYTHON_ROOTS="$list" >/dev/null
  cmake --build build --parallel "$(nproc)"
  modules+=(build/modules/_native*.so)
  [ ${#modules[@]} -eq $((1 + ${#roots[@]})) ] ||
    { echo "package: expected a module for each of ${roots[*]}, got ${modules[*]}" >&2; exit 1; }
fi
# TetGen runs in this executable beside the module (addon/tetdeform/mesher.py); same RPATH.
mesher=addon/tetdeform/tetdeform_mesher
[ -x "$mesher" ] || { echo "package: $mesher was not built" >&2; exit 1; }

stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
(cd addon && tar --exclude='__pycache__' --exclude='*.pyc' --exclude='lib' -cf - tetdeform) |
  tar -C "$stage" -xf -
[ ${#modules[@]} -eq 1 ] || cp "${modules[@]:1}" "$stage/tetdeform/"
mkdir -p "$stage/tetdeform/lib/licenses"

# CHOLMOD is opened at run time (native/src/cholmod_library.cpp), so no ldd lists it: the one
# the build found, under its soname, and what it needs.
cholmod="$(sed -n 's/^CHOLMOD_LIBRARY:FILEPATH=//p' build/CMakeCache.txt)"
runtime=()
if [ -n "$cholmod" ] && [ -e "$cholmod" ]; then
  runtime+=("$(objdump -p "$cholmod" | awk '$1 == "SONAME" {print $2}') $(readlink -f "$cholmod")")
fi

# Every library the loader resolves for the module or the mesher, less the system ones above.
system='^(linux-vdso|ld-linux|libc\.so|libm\.so|libmvec|libpthread|libdl|librt|libstdc\+\+|libgcc_s|libgomp)'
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
done < <({ printf '%s\n' "${runtime[@]}"
           ldd "${modules[@]}" "$mesher" "${runtime[@]##* }" |
             awk '$2 == "=>" && $3 ~ /^\// {print $1, $3}'; } | grep . | sort -u)

mkdir -p dist
ZIP="dist/tetdeform-$VERSION.zip"
rm -f "$ZIP"
(cd "$stage" && zip -qr "$OLDPWD/$ZIP" tetdeform)
names=("${modules[@]##*/}")
echo "package: wrote $ZIP (${names[*]}, bundling ${bundled[*]})"
# The newest glibc and libstdc++ symbol versions that any binary in the zip needs (the modules,
# the mesher, every bundled library), and which symbols need them: the system must have those.
# docs/addon.md and README.md state the figure; tests/install/zip_install.sh checks they agree.
elves=()
while IFS= read -r -d '' file; do
  [ "$(head -c 4 "$file")" = $'\x7fELF' ] && elves+=("$file")
done < <(find "$stage" -type f -print0)
newest() {  # prefix (GLIBC or GLIBCXX): "<prefix>_<version> <symbol> in <file>, ..."
  local rows top
  rows="$(for file in "${elves[@]}"; do
            objdump -T "$file" | awk -v file="${file##*/}" -v pattern="[(]$1_[0-9.]+[)]" \
              '/[*]UND[*]/ && match($0, pattern) {print substr($0, RSTART + 1, RLENGTH - 2), $NF, file}'
          done | sort -V)"
  [ -n "$rows" ] || { echo "package: objdump -T found no $1_ symbol versions" >&2; exit 1; }
  top="${rows##*$'\n'}"
  top="${top%% *}"
  awk -v v="$top" '$1 == v {print $2, $3}' <<<"$rows" | while read -r symbol file; do
    echo "$(c++filt "$symbol") in $file"
  done | paste -sd, - | sed "s/,/, /g; s/^/$top /"
}
glibc="$(newest GLIBC)"
glibcxx="$(newest GLIBCXX)"
version="${glibc%% *}"
echo "package: the zip's ${#elves[@]} binaries need glibc ${version#GLIBC_} or newer" \
     "(${glibc/ /: }) and libstdc++ with ${glibcxx%% *} (${glibcxx#* }), libgcc_s and libgomp" \
     "from the system"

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
