#!/usr/bin/env bash
# The native library, its GoogleTest suites and the pytest suite under AddressSanitizer and
# UndefinedBehaviorSanitizer: a second build in build-asan/ (RelWithDebInfo), its Python module
# in build-asan/python/tetdeform beside a copy of the pure-Python package, and pytest run with
# the ASan runtime preloaded into the interpreter. Any report fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${TETDEFORM_PYTHON:-/usr/bin/python3.11}"
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
package=build-asan/python/tetdeform
mkdir -p "$package"
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPython_EXECUTABLE="$PYTHON" \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" -DTETDEFORM_BUILD_BENCH=OFF \
  -DTETDEFORM_MODULE_DIR="$PWD/$package" >/dev/null
cmake --build build-asan --parallel "$(nproc)"
cp addon/tetdeform/*.py "$package/"

export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
echo "== native tests under ASan + UBSan =="
ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" \
  ctest --test-dir build-asan --output-on-failure -j "$(nproc)"
echo "== pytest against the ASan + UBSan module =="
# CPython itself is not built with ASan: its own allocations are not checked for leaks.
ASAN_OPTIONS="detect_leaks=0:abort_on_error=1" LD_PRELOAD="$(g++ -print-file-name=libasan.so)" \
  PYTHONPATH="$PWD/build-asan/python" "$PYTHON" -m pytest -q -p no:cacheprovider tests/python
