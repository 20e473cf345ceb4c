#!/usr/bin/env bash
# The native library, its GoogleTest suites and the pytest suite under AddressSanitizer and
# UndefinedBehaviorSanitizer: a second build in build-asan/ (-O1 -g1, below), its Python module
# in build-asan/python/tetdeform beside a copy of the pure-Python package, and pytest run with
# the ASan runtime preloaded into the interpreter, without the cases marked numerical (the
# slowest numerical repeats, whose code the quicker cases cross too: tests/python/conftest.py).
# Any report fails the run. Every translation
# unit is instrumented: with the tests' own code built without ASan, Eigen's aligned allocation
# no longer matched across the two (a test freed a library matrix 16 bytes inside its block:
# "attempting free on address which was not malloc()-ed").
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${TETDEFORM_PYTHON:-/usr/bin/python3.11}"
# -O1 with line tables only (-g1) rather than RelWithDebInfo's -O2 -g: the reports keep their
# files and lines, and the build, most of this script's time, is shorter (docs/hardening.md).
# (RelWithDebInfo with its flags replaced: pybind11 strips modules of other build types.)
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
package=build-asan/python/tetdeform
mkdir -p "$package"
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPython_EXECUTABLE="$PYTHON" \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" -DTETDEFORM_BUILD_BENCH=OFF \
  -DTETDEFORM_MODULE_DIR="$PWD/$package" >/dev/null
cmake --build build-asan --parallel "$(nproc)"
# The add-on's Python, its api/ package included, beside the sanitized module.
(cd addon && find tetdeform -name '*.py' -not -path '*/__pycache__/*' -exec cp --parents {} \
  "$OLDPWD/build-asan/python/" \;)

export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$PWD/tests/sanitizers/lsan.supp"
echo "== native tests under ASan + UBSan =="
ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" \
  ctest --test-dir build-asan --output-on-failure -j "$(nproc)"
echo "== pytest against the ASan + UBSan module (without the slowest numerical cases) =="
# CPython itself is not built with ASan: its own allocations are not checked for leaks. The
# interpreter does not link libstdc++, so it is preloaded too: the ASan runtime must find the real
# __cxa_throw at start-up to intercept C++ exceptions (pybind11 throws them).
preload="$(g++ -print-file-name=libasan.so) $(g++ -print-file-name=libstdc++.so)"
ASAN_OPTIONS="detect_leaks=0:abort_on_error=1" LD_PRELOAD="$preload" \
  PYTHONPATH="$PWD/build-asan/python" "$PYTHON" -m pytest -q -p no:cacheprovider -m "not numerical" \
  tests/python
