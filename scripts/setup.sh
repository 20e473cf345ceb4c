#!/usr/bin/env bash
# Installs what tetdeform needs on Debian 12 (only what is missing), then builds Release into build/.
set -euo pipefail
cd "$(dirname "$0")/.."

# libopenblas0-openmp: CHOLMOD's supernodal factorization is dense BLAS; the reference BLAS is
# several times slower, and the OpenMP build shares our OpenMP threads instead of spinning its own.
# debootstrap: scripts/test-chroot.sh makes Debian 13 and unstable chroots with it (Blender 4.3, 5.2).
# xvfb, xauth: the GUI tests (tests/gui) run Blender's real window on a virtual X server.
# ccache: the builds of a run, and of the next clone, reuse what was compiled (native/ccache.cmake).
# binutils: objdump and c++filt, with which package.sh measures the glibc the zip needs.
PACKAGES=(g++ cmake ninja-build libeigen3-dev libtet1.5-dev pybind11-dev python3-dev python3-numpy
          python3-pytest libsuitesparse-dev libopenblas0-openmp libgtest-dev blender zip
          unzip ccache binutils debootstrap clang-14 libclang-rt-14-dev libomp-14-dev xvfb xauth)  # clang: libFuzzer (fuzz.sh)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi

# Blender 3.4.1 from Debian runs the system Python 3.11: the module must be built for that one.
PYTHON="${TETDEFORM_PYTHON:-/usr/bin/python3.11}"
# A build/ copied along with the checkout names the folder it was configured in, and CMake
# refuses to use it from another: configure afresh then.
cache=build/CMakeCache.txt
if [ -f "$cache" ]; then
  configured="$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$cache")"
  if [ "$configured" != "$PWD" ]; then
    echo "setup: build/ was configured for $configured; configuring it again for $PWD"
    rm -rf build/CMakeCache.txt build/CMakeFiles
  fi
fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE="$PYTHON" >/dev/null
cmake --build build --parallel "$(nproc)"
